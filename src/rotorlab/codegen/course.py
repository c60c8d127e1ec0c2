"""C89 code for the quad-course flight laws (:mod:`rotorlab.scenarios.quad_course`).

Two blocks the generic generator composes with :class:`~rotorlab.laws.OutputFeedback`:

- :class:`~rotorlab.laws.TrackingIntegral` (LQI about a moving
  reference): ``xi = (x - x_ref, u_ref - u_eq)``, ``p_ref = C_s x_ref``, then the inner
  :class:`~rotorlab.laws.IntegralStateFeedback` (emitted by the generator's LQI block,
  saturation and anti-windup included), integrating ``p_ref - y`` of the measured
  positions (``integrate="measurement"``) or ``p_ref - C_s x`` otherwise;
- :class:`~rotorlab.laws.NonlinearPredictionKalman`: correction
  ``(x, d)[k|k] = (x, d)[k|k-1] + M (y - C x[k|k-1])`` and the prediction by one RK4 step
  of the nonlinear 6-DOF quadrotor (:meth:`rotorlab.models.Quadrotor6DOF.f`, no
  disturbance input) with the rotor limits ``0 <= F_i <= F_max`` applied through the
  mixer and the thrust-bias estimate added, written with the Python expression order so
  the C differs from NumPy only by the rounding of ``sin``/``cos`` and of the dot products.

The generated step includes ``<math.h>`` for ``sin`` and ``cos`` (C89; link with -lm).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from rotorlab.codegen.generator import GeneratedC

__all__ = [
    "course_controller",
    "course_estimator",
    "course_safe_output",
    "course_signals",
    "generate_course_c",
]


def _classes() -> tuple[Any, Any]:
    from rotorlab.laws import NonlinearPredictionKalman, TrackingIntegral

    return TrackingIntegral, NonlinearPredictionKalman


def course_safe_output(law: Any) -> np.ndarray | None:
    """Safe output of a TrackingIntegral (its inner LQI's), None for other laws."""
    from rotorlab.codegen.generator import safe_output

    tracking, _ = _classes()
    return safe_output(law.inner) if isinstance(law, tracking) else None


def course_signals(law: Any) -> tuple[list[str], list[str], list[str]] | None:
    """(y, r, u) names of a TrackingIntegral, None for other laws."""
    tracking, _ = _classes()
    if not isinstance(law, tracking):
        return None
    m = int(law.u_eq.shape[0])
    states = list(law.states) or [f"x[{i}]" for i in range(law.n)]
    refs = list(law.references) or [f"x_ref[{i}]" for i in range(law.n)] + [
        f"u_ref[{j}]" for j in range(m)
    ]
    return states, refs, list(law.inner.inputs or ()) or [f"u[{j}]" for j in range(m)]


def course_controller(u: Any, law: Any, c: str, measured: bool) -> str | None:
    """Emit a TrackingIntegral and return its call format, None for other laws."""
    from rotorlab.codegen.generator import _func, _lqi

    tracking, _ = _classes()
    if not isinstance(law, tracking):
        return None
    S, P = f"{u.P}_scalar", u.P
    n, m = law.n, int(law.u_eq.shape[0])
    q = law.inner.nref
    inner = _lqi(u, law.inner, f"{c}i_", measured)[0]
    ueq = u.param(f"{c}ueq", law.u_eq, "u_eq (xi = (x - x_ref, u_ref - u_eq))")
    body = [
        f"for (i = 0; i < {n}; ++i) {{ xi[i] = x[i] - r[i]; }}",
        f"for (i = 0; i < {m}; ++i) {{ xi[{n} + i] = r[{n} + i] - {ueq}[i]; }}",
    ]
    if measured:
        Cs = u.param(f"{c}Cs", law.C_s, "C_s, tracked positions of x_ref")
        body.append(u.mv("=", "pr", Cs, "r", q, n))
    else:
        body.append(f"for (i = 0; i < {q}; ++i) {{ pr[i] = {u.P.upper()}_ZERO; }}")
    body.append(inner.format(x="xi", r="pr", u="u", y="y"))
    if not measured:
        body.append("(void)y;")
    _func(
        u,
        f"void {P}_{c}step({P}_state *s, const {S} *x, const {S} *r, {S} *u, const {S} *y)",
        "LQI about a moving reference: xi = (x - x_ref, u_ref - u_eq), p_ref = C_s x_ref",
        [f"{S} xi[{n + m}];", f"{S} pr[{q}];", "int i;"],
        body,
    )
    return f"{P}_{c}step(s, {{x}}, {{r}}, {{u}}, {{y}});"


def course_estimator(u: Any, est: Any, e: str) -> Any:
    """Emit a NonlinearPredictionKalman (correct and predict), None for other estimators."""
    from rotorlab.codegen.generator import _Est, _func

    _, nlkf = _classes()
    if not isinstance(est, nlkf):
        return None
    S, P = f"{u.P}_scalar", u.P
    lit = u.lit
    pp = est.model.params
    nz = 13
    out = (0, 1, 2, 6, 7, 8)
    x = u.state(f"{e}x", nz, "(x^, thrust bias d^)[k|k-1]", init=est.init().x)
    M = u.param(f"{e}M", est.M, "filter gain M (13 x 6)")
    filt = [
        *(f"innov[{j}] = y[{j}] - {x}[{k}];" for j, k in enumerate(out)),
        u.mv("=", "zf", M, "innov", nz, 6),
        f"for (i = 0; i < {nz}; ++i) {{ zf[i] = {x}[i] + zf[i]; }}",
    ]
    _func(
        u,
        f"void {P}_{e}filtered({P}_state *s, const {S} *y, {S} *zf)",
        "(x^, d^)[k|k] = (x^, d^)[k|k-1] + M (y - C x^[k|k-1])",
        [f"{S} innov[6];", "int i;"],
        filt,
    )
    _func(
        u,
        f"void {P}_{e}correct({P}_state *s, const {S} *y, const {S} *uc, {S} *xhat)",
        "the estimate x^[k|k] (12 states) used at time k",
        [f"{S} zf[{nz}];", "int i;"],
        [
            f"{P}_{e}filtered(s, y, zf);",
            "for (i = 0; i < 12; ++i) { xhat[i] = zf[i]; }",
            "(void)uc;",
        ],
    )
    inv_m = 1.0 / pp.m
    f_body = [
        "sph = sin(x[6]); cph = cos(x[6]);",
        "sth = sin(x[7]); cth = cos(x[7]);",
        "sps = sin(x[8]); cps = cos(x[8]);",
        f"a = ua[0] * {lit(inv_m)};",
        "dx[0] = x[3]; dx[1] = x[4]; dx[2] = x[5];",
        f"dx[3] = a * (cps * sth * cph + sps * sph) + (-{lit(pp.drag)} * x[3]) * {lit(inv_m)};",
        f"dx[4] = a * (sps * sth * cph - cps * sph) + (-{lit(pp.drag)} * x[4]) * {lit(inv_m)};",
        f"dx[5] = a * (cth * cph) + (-{lit(pp.drag)} * x[5]) * {lit(inv_m)} - {lit(pp.g)};",
        "t = x[10] * sph + x[11] * cph;",
        "dx[6] = x[9] + t * (sth / cth);",
        "dx[7] = x[10] * cph - x[11] * sph;",
        "dx[8] = t / cth;",
        f"dx[9] = ({lit(pp.Iyy - pp.Izz)} * x[10] * x[11] + ua[1]) / {lit(pp.Ixx)};",
        f"dx[10] = ({lit(pp.Izz - pp.Ixx)} * x[11] * x[9] + ua[2]) / {lit(pp.Iyy)};",
        f"dx[11] = ({lit(pp.Ixx - pp.Iyy)} * x[9] * x[10] + ua[3]) / {lit(pp.Izz)};",
    ]
    _func(
        u,
        f"void {P}_{e}f(const {S} *x, const {S} *ua, {S} *dx)",
        "6-DOF quadrotor x' = f(x, u) (Quadrotor6DOF.f without disturbance)",
        [
            f"{S} sph;",
            f"{S} cph;",
            f"{S} sth;",
            f"{S} cth;",
            f"{S} sps;",
            f"{S} cps;",
            f"{S} a;",
            f"{S} t;",
        ],
        f_body,
    )
    fmax, l, kap = pp.max_rotor_thrust, pp.l, pp.yaw_moment_ratio
    h = est.dt
    Z = f"{P.upper()}_ZERO"
    pbody = [
        f"{P}_{e}filtered(s, y, zf);",
        "/* rotor thrusts of the command, clipped to [0, F_max], back to the inputs */",
        f"t4 = {lit(0.25)} * uc[0];",
        f"rx = uc[1] / {lit(2.0 * l)};",
        f"ry = uc[2] / {lit(2.0 * l)};",
        f"rz = uc[3] / {lit(4.0 * kap)};",
        "fr[0] = t4 + rx + rz; fr[1] = t4 + ry - rz; fr[2] = t4 - rx + rz; fr[3] = t4 - ry - rz;",
        "for (i = 0; i < 4; ++i) {",
        f"    if (fr[i] < {Z}) {{ fr[i] = {Z}; }}",
        f"    else if (fr[i] > {lit(fmax)}) {{ fr[i] = {lit(fmax)}; }}",
        "}",
        "ua[0] = fr[0] + fr[1] + fr[2] + fr[3];",
        f"ua[1] = {lit(l)} * (fr[0] - fr[2]);",
        f"ua[2] = {lit(l)} * (fr[1] - fr[3]);",
        f"ua[3] = {lit(kap)} * (fr[0] - fr[1] + fr[2] - fr[3]);",
        "ua[0] = ua[0] + zf[12];",
        "/* one RK4 step over dt, the bias held */",
        f"{P}_{e}f(zf, ua, k1);",
        f"for (i = 0; i < 12; ++i) {{ xt[i] = zf[i] + {lit(0.5 * h)} * k1[i]; }}",
        f"{P}_{e}f(xt, ua, k2);",
        f"for (i = 0; i < 12; ++i) {{ xt[i] = zf[i] + {lit(0.5 * h)} * k2[i]; }}",
        f"{P}_{e}f(xt, ua, k3);",
        f"for (i = 0; i < 12; ++i) {{ xt[i] = zf[i] + {lit(h)} * k3[i]; }}",
        f"{P}_{e}f(xt, ua, k4);",
        "for (i = 0; i < 12; ++i) {",
        f"    {x}[i] = zf[i] + {lit(h / 6.0)} * (k1[i] + {lit(2.0)} * (k2[i] + k3[i]) + k4[i]);",
        "}",
        f"{x}[12] = zf[12];",
    ]
    _func(
        u,
        f"void {P}_{e}predict({P}_state *s, const {S} *y, const {S} *uc)",
        "x^[k+1|k]: RK4 of the nonlinear model from x^[k|k] with sat(u) + (d^, 0, 0, 0)",
        [
            f"{S} zf[{nz}];",
            f"{S} ua[4];",
            f"{S} fr[4];",
            f"{S} k1[12];",
            f"{S} k2[12];",
            f"{S} k3[12];",
            f"{S} k4[12];",
            f"{S} xt[12];",
            f"{S} t4;",
            f"{S} rx;",
            f"{S} ry;",
            f"{S} rz;",
            "int i;",
        ],
        pbody,
    )
    u.helpers.add("math")
    return _Est(False, True)


def generate_course_c(
    out_dir: str | Path,
    *,
    scalar: str = "double",
    controller: str = "lqg",
    reference: str = "planned",
    seed: int = 0,
) -> GeneratedC:
    """Generate the C of the quad-course flight law (default the LQG controller).

    The test program embeds the law's inputs and outputs over one flight of the course
    (:func:`rotorlab.scenarios.quad_course.run_course` with ``seed``), recorded from the
    Python law. The prefix of the files is ``controller`` (e.g. ``lqg.h``).
    """
    from rotorlab.codegen.generator import generate_c
    from rotorlab.codegen.harness import record
    from rotorlab.errors import InvalidOptionError
    from rotorlab.scenarios import quad_course as qc

    if controller == "lqr" and reference == "planned":
        raise InvalidOptionError(
            "the planned lqr is an LQR re-designed along the reference with rotor "
            "allocation; it has no C generator (it needs a Jacobian and Riccati step on "
            "board): generate 'lqg' or 'lqi', or 'lqr' with reference='steps'."
        )
    config = qc.load_config()
    design = qc.design_course_controllers(config, reference)
    law = qc.build_controller(config, controller=controller, reference=reference, design=design)
    flight = qc.run_course(
        config, controller=controller, reference=reference, seed=seed, design=design
    )
    rec = record(law, np.asarray(flight.result.y), np.asarray(flight.result.r))
    return generate_c(law, controller, scalar=scalar, out_dir=out_dir, recording=rec)
