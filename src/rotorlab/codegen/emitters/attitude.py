"""C emitters of 000's quaternion attitude laws (:mod:`rotorlab.laws.attitude`).

- :class:`~rotorlab.laws.QuaternionKalman` (estimator): the C of
  :func:`~rotorlab.laws.attitude.quaternion_kalman_correct` (``<P>_<e>correct``, the
  estimate ``x̂[k|k]``, reads the state only) and
  :func:`~rotorlab.laws.attitude.quaternion_kalman_predict` (``<P>_<e>predict``);
  ``advance`` corrects again (same inputs, same result) and predicts into the state.
- :class:`~rotorlab.laws.QuaternionAttitudeFeedback` (controller): the C of
  :func:`~rotorlab.laws.attitude.attitude_feedback_core` (``<P>_<c>step``), with the
  rate feedforward (``rate_feedforward``) and the integration gate
  (``integrate_within``, its squared-norm ``integration_gate``) when the law has them.

Each C function evaluates the Python row function's expressions in its order: the same
accumulations (``acc = y; acc = acc - C x``, not a dot product subtracted at the end),
the same products and sums left to right, the canonicalizations as a multiplication by
``±1`` (exact), the gate as a multiplication by 1 or 0, so the double C equals the
Python law to a few roundings of ``cos``, ``sin`` and ``sqrt`` (libm against NumPy;
bitwise equal with glibc in the tests).

A zero measured quaternion: ``|q_m| = 0`` makes the Python estimate NaN (a division by
zero; the simulation ends the run as diverged). The C treats it as an invalid input
(``s->fault = 1``, as a NaN input or the tilt correction's negative range): the estimate
checks ``q_m0² + q_m1² + q_m2² + q_m3² > 0`` first and, if not, holds the last valid
output and leaves the state unchanged. On its own the estimator's :meth:`input_fault`
mirrors the check, so the recorded reference holds too; inside an OutputFeedback the
Python law has no such check (its estimate is NaN), so the C's hold is pinned by a test
of its own. A non-finite quaternion is refused by the generic input check (fault 1).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rotorlab.codegen.registry import (
    ControllerEmitter,
    EstimatorCode,
    EstimatorEmitter,
    register_emitter,
)
from rotorlab.codegen.stimuli import levels
from rotorlab.codegen.unit import Unit
from rotorlab.errors import InvalidOptionError
from rotorlab.laws import QuaternionAttitudeFeedback, QuaternionKalman
from rotorlab.rotation import from_axis_angle, from_euler, qintegrate, qmul, qnormalize

__all__ = ["QuaternionAttitudeFeedbackEmitter", "QuaternionKalmanEmitter"]


def _sign(unit: Unit, cond: str) -> str:
    """``-1`` if ``cond`` else ``1`` in the unit's scalar (Python ``1.0 - 2.0 * cond``)."""
    return f"(({cond}) ? {unit.lit(-1.0)} : {unit.lit(1.0)})"


def _error_vector(g: str, dst: str) -> list[str]:
    """``dst[0..2] = g * vec(a* ⊗ b)`` with the locals ``a0..a3``, ``b0..b3`` (the order of
    the Python row functions)."""
    return [
        f"{dst}[0] = {g} * (a0 * b1 - a1 * b0 - a2 * b3 + a3 * b2);",
        f"{dst}[1] = {g} * (a0 * b2 + a1 * b3 - a2 * b0 - a3 * b1);",
        f"{dst}[2] = {g} * (a0 * b3 - a1 * b2 + a2 * b1 - a3 * b0);",
    ]


def _rotate_normalized(d: str, out: str) -> list[str]:
    """``out[0..3] = a ⊗ (1, d) / |.|`` with the locals ``a0..a3``, ``c0..c3``, ``nc``."""
    return [
        f"c0 = a0 - a1 * {d}[0] - a2 * {d}[1] - a3 * {d}[2];",
        f"c1 = a0 * {d}[0] + a1 + a2 * {d}[2] - a3 * {d}[1];",
        f"c2 = a0 * {d}[1] - a1 * {d}[2] + a2 + a3 * {d}[0];",
        f"c3 = a0 * {d}[2] + a1 * {d}[1] - a2 * {d}[0] + a3;",
        "nc = sqrt(c0 * c0 + c1 * c1 + c2 * c2 + c3 * c3);",
        f"{out}[0] = c0 / nc;",
        f"{out}[1] = c1 / nc;",
        f"{out}[2] = c2 / nc;",
        f"{out}[3] = c3 / nc;",
    ]


def _acc_loop(A: str, cols: int, v: str, off: int, op: str = "+") -> str:
    """``acc = acc op A[i, j] v[off + j]`` over j, row i of the row-major ``A`` (one line,
    indented for a loop body over i): the accumulation order of the Python row functions."""
    idx = f"{off} + j" if off else "j"
    return (
        f"    for (j = 0; j < {cols}; ++j) {{ acc = acc {op} {A}[i * {cols} + j] * {v}[{idx}]; }}"
    )


def _scalars(S: str, names: str) -> list[str]:
    return [f"{S} {v};" for v in names.split()]


# ============================================================================ estimator
@register_emitter(QuaternionKalman)
class QuaternionKalmanEmitter(EstimatorEmitter):
    """Multiplicative steady-state Kalman filter of a reduced attitude model (000).

    State ``<e>x``: the prediction ``(q̂0..q̂3, x_rest)[k|k-1]`` (the Python
    ``EstimatorState.x``); parameters ``Aq, Ar, Bq, Br, C_rest, M`` of ``law.parts()``.
    """

    law: QuaternionKalman

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        law = self.law
        return (
            list(law.measurements),
            list(law.sys.inputs),
            [f"{x} estimate" for x in law.states],
        )

    def describe(self) -> str:
        return "multiplicative quaternion steady-state Kalman filter (current form, 000)"

    def input_fault(self, y: np.ndarray, r: np.ndarray) -> bool:
        """The C's zero-quaternion check (module docstring), for the recorded reference."""
        b0, b1, b2, b3 = (float(v) for v in y[:4])
        return not (b0 * b0 + b1 * b1 + b2 * b2 + b3 * b3 > 0.0)

    def estimator(self, unit: Unit, e: str) -> EstimatorCode:
        S, P, Z = unit.S, unit.P, unit.Z
        law = self.law
        Aq, Ar, Bq, Br, C, M = law.parts()
        n = law.nstates
        nr, m, pr = Ar.shape[0], Br.shape[1], C.shape[0]
        nw = 3 + pr
        x = unit.state(f"{e}x", n, "prediction (q0..q3, x_rest)[k|k-1]", init=law.init().x)
        pM = unit.param(f"{e}M", M, "filter gain M")
        pC = unit.param(f"{e}C", C, "output map of x_rest, C_rest") if pr else ""
        pAq = unit.param(f"{e}Aq", Aq, "body increment from x_rest, A[:3, 3:]")
        pAr = unit.param(f"{e}Ar", Ar, "A_rest, A[3:, 3:]")
        pBq = unit.param(f"{e}Bq", Bq, "body increment from u, B[:3]") if m else ""
        pBr = unit.param(f"{e}Br", Br, "B_rest, B[3:]") if m else ""
        unit.includes.add("math.h")
        cbody = [
            f"a0 = {x}[0]; a1 = {x}[1]; a2 = {x}[2]; a3 = {x}[3];",
            "b0 = y[0]; b1 = y[1]; b2 = y[2]; b3 = y[3];",
            "nb = b0 * b0 + b1 * b1 + b2 * b2 + b3 * b3;",
            "/* a zero measured quaternion has no direction: invalid input, nothing written */",
            f"if (!(nb > {Z})) {{ return 1; }}",
            "nb = sqrt(nb);",
            "/* attitude innovation: vector part of q^-* (x) q_m / |q_m|, canonical */",
            "e0 = a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3;",
            f"g = {_sign(unit, f'e0 < {Z}')} / nb;",
            *_error_vector("g", "w"),
        ]
        if pr:
            cbody += [
                "/* other outputs: y_rest - C_rest x_rest */",
                f"for (i = 0; i < {pr}; ++i) {{",
                "    acc = y[4 + i];",
                _acc_loop(pC, nr, x, 4, "-"),
                "    w[3 + i] = acc;",
                "}",
            ]
        cbody += [
            "/* correction: d = M w; q^ = q^- (x) (1, d_q) normalized, x_rest += d_rest */",
            "for (i = 0; i < 3; ++i) {",
            f"    acc = {Z};",
            f"    for (j = 0; j < {nw}; ++j) {{ acc = acc + {pM}[i * {nw} + j] * w[j]; }}",
            "    d[i] = acc;",
            "}",
            f"for (i = 0; i < {nr}; ++i) {{",
            f"    acc = {x}[4 + i];",
            f"    for (j = 0; j < {nw}; ++j) {{ acc = acc + {pM}[(3 + i) * {nw} + j] * w[j]; }}",
            "    xhat[4 + i] = acc;",
            "}",
            *_rotate_normalized("d", "xhat"),
            "return 0;",
        ]
        qlocals = _scalars(S, "a0 a1 a2 a3 c0 c1 c2 c3 nc acc")
        ij = ["int i;", "int j;"]
        unit.func(
            f"int {P}_{e}correct(const {P}_state *s, const {S} *y, {S} *xhat)",
            "the filtered estimate x^[k|k] (quaternion_kalman_correct); reads the state "
            "only; returns 1 (xhat not written) if the measured quaternion is zero",
            [*qlocals, *_scalars(S, "b0 b1 b2 b3 nb e0 g"), f"{S} w[{nw}];", f"{S} d[3];", *ij],
            cbody,
        )
        inc = [_acc_loop(pAq, nr, "xk", 4)]
        rest = [_acc_loop(pAr, nr, "xk", 4)]
        if m:
            inc.append(_acc_loop(pBq, m, "uc", 0))
            rest.append(_acc_loop(pBr, m, "uc", 0))
        pbody = [
            "a0 = xk[0]; a1 = xk[1]; a2 = xk[2]; a3 = xk[3];",
            "/* body increment d = Aq x_rest + Bq u */",
            "for (i = 0; i < 3; ++i) {",
            f"    acc = {Z};",
            *inc,
            "    d[i] = acc;",
            "}",
            "/* x_rest+ = A_rest x_rest + B_rest u */",
            f"for (i = 0; i < {nr}; ++i) {{",
            f"    acc = {Z};",
            *rest,
            f"    {x}[4 + i] = acc;",
            "}",
            "/* q^+ = q^ (x) (1, d) normalized */",
            *_rotate_normalized("d", x),
        ]
        if not m:
            pbody.append("(void)uc;")
        unit.func(
            f"void {P}_{e}predict({P}_state *s, const {S} *xk, const {S} *uc)",
            "the prediction x^[k+1|k] from x^[k|k] and the applied u (quaternion_kalman_predict)",
            [*qlocals, f"{S} d[3];", "int i;", "int j;"],
            pbody,
        )
        unit.func(
            f"void {P}_{e}advance({P}_state *s, const {S} *y, const {S} *uc)",
            "correct with y[k] (as the estimate did), then predict with the applied u[k]",
            [f"{S} xk[{n}];"],
            [f"(void){P}_{e}correct(s, y, xk);", f"{P}_{e}predict(s, xk, uc);"],
        )
        return EstimatorCode(
            estimate=(
                f"if ({P}_{e}correct(s, {{y}}, {{xhat}})) {{{{ {P}_fail(s, u, 1); return; }}}}"
            ),
            advance=f"{P}_{e}advance(s, {{y}}, {{u}});",
            held=[f"for (i = 0; i < {n}; ++i) {{ out[i] = {x}[i]; }}"],
            nheld=n,
        )

    def excitation(
        self, steps: int, rng: np.random.Generator, plant: Any
    ) -> tuple[np.ndarray, np.ndarray]:
        """A tumbling body seen by the attitude sensor, from far off the initial estimate.

        The true attitude starts at roll 0.4, pitch -0.3, yaw 3.0 rad (near 180°, far
        from the estimator's identity) and turns at body rates of piecewise-constant
        levels up to 3 rad/s (yaw crosses ±180°); the measured quaternion is it with
        noise 1e-3, a random sign (q and -q, both branches of the canonicalization)
        and a random scale in [0.5, 2] (normalized by the filter); the other outputs are
        levels of 0.5 plus the body rates on the first three (000's gyros) and a bias of
        0.02; commands are 0.56 (hover) plus levels of 0.05. Two steps measure the zero
        quaternion (fault 1). ``plant`` is not used.
        """
        law = self.law
        T = int(steps)
        dt = float(law.sys.dt or 0.0)  # discrete (QuaternionKalman checks it)
        pr = law.noutputs - 4
        omega = levels(rng, T, 3, 3.0, 40)
        q = from_euler(0.4, -0.3, 3.0)
        Y = np.zeros((T, law.noutputs))
        rest = levels(rng, T, pr, 0.5, 50)
        k3 = min(3, pr)
        rest[:, :k3] = omega[:, :k3] + 0.02 + 1e-3 * rng.standard_normal((T, k3))
        sign = np.where(rng.random(T) < 0.4, -1.0, 1.0)
        scale = rng.uniform(0.5, 2.0, T)
        for k in range(T):
            Y[k, :4] = sign[k] * scale[k] * (q + 1e-3 * rng.standard_normal(4))
            q = qintegrate(q, omega[k], dt)
        Y[:, 4:] = rest
        Y[rng.choice(np.arange(1, T), size=min(2, T - 1), replace=False), :4] = 0.0
        R = 0.56 + levels(rng, T, law.ninputs, 0.05, 50)
        return Y, R


# ============================================================================ controller
@register_emitter(QuaternionAttitudeFeedback)
class QuaternionAttitudeFeedbackEmitter(ControllerEmitter):
    """000's RC sticks -> reference quaternion, body-frame error, LQR/LQI, mixer.

    State ``<c>psi`` (the integrated yaw reference, init ``psi0``) and ``<c>z`` (the
    integrators, with Kz); parameters ``Kx``, ``Kz`` (``integrator_gain``) and the mixer;
    the rate feedforward is emitted when ``rate_feedforward`` is set (``ff = 1``: the
    Python ``yr = 1.0 * ψ̇_r`` is ``ψ̇_r`` exactly; without it ``w`` is unchanged), the
    integration gate ``integration_gate`` as a literal.
    """

    law: QuaternionAttitudeFeedback

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        law = self.law
        rest = [f"x_rest{j}" for j in range(law.nin - 4)]
        return ["q0", "q1", "q2", "q3", *rest], list(law.references), list(law.command_names)

    def safe_output(self) -> np.ndarray:
        """Zeros: every motor signal off until the first valid step."""
        return np.zeros(self.law.nout)

    def describe(self) -> str:
        kind = "LQI" if self.law.integrators else "LQR"
        return f"quaternion attitude feedback ({kind}, body-frame error, 000)"

    def controller(self, unit: Unit, c: str, measured: bool) -> str:
        if measured:
            raise InvalidOptionError(
                "QuaternionAttitudeFeedback integrates the error quaternion, not measured "
                "outputs; use integrate='estimate'."
            )
        S, P, Z = unit.S, unit.P, unit.Z
        law = self.law
        Kx = np.asarray(law.Kx, dtype=float)
        ne, nz, nu = Kx.shape[1], law.integrators, law.nout
        lit = unit.lit
        psi = unit.state(f"{c}psi", 1, "yaw reference psi_r (rad), wrapped to [-pi, pi)", law.psi0)
        z = unit.state(f"{c}z", nz, "integrators z of -q_e,v") if nz else ""
        pKx = unit.param(f"{c}Kx", Kx, "Kx, gain on (q_e,v, x_rest)")
        pKz = unit.param(f"{c}Kz", law.integrator_gain, "Kz, gain on the integrators") if nz else ""
        mix = unit.param(f"{c}mixer", law.mixer, "mixer, u = mixer (c, u_x, u_y, u_z)")
        unit.includes.add("math.h")
        half, two = lit(0.5), lit(2.0)
        body = [
            "/* reference quaternion from the Euler angles (000), canonical q_r0 >= 0 */",
            f"cf = cos({half} * r[0]); sf = sin({half} * r[0]);",
            f"ct = cos({half} * r[1]); st = sin({half} * r[1]);",
            f"cp = cos({half} * {psi}[0]); sp = sin({half} * {psi}[0]);",
            "a0 = cf * ct * cp + sf * st * sp;",
            "a1 = sf * ct * cp - cf * st * sp;",
            "a2 = cf * st * cp + sf * ct * sp;",
            "a3 = cf * ct * sp - sf * st * cp;",
            f"g = {_sign(unit, f'a0 < {Z}')};",
            "a0 = g * a0; a1 = g * a1; a2 = g * a2; a3 = g * a3;",
            "/* error quaternion q_e = q_r* (x) q^ (body frame), canonical q_e0 >= 0 */",
            "b0 = x[0]; b1 = x[1]; b2 = x[2]; b3 = x[3];",
            "e0 = a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3;",
            f"g = {_sign(unit, f'e0 < {Z}')};",
            *_error_vector("g", "w"),
            f"for (j = 3; j < {ne}; ++j) {{ w[j] = x[j + 1]; }}",
        ]
        if law.rate_feedforward:  # ff = 1: yr = 1.0 * r[2] = r[2] exactly
            body += [
                "/* minus the body rates of the commanded turn (ZYX, phi_r and theta_r held) */",
                "yr = r[2];",
                f"w[3] = w[3] + yr * ({two} * st * ct);",
                f"w[4] = w[4] - yr * ({two} * sf * cf) * (ct * ct - st * st);",
                "w[5] = w[5] - yr * (cf * cf - sf * sf) * (ct * ct - st * st);",
            ]
        body += [
            "/* torque signals u_t = -Kx (q_e,v, x_rest) - Kz z */",
            "for (i = 0; i < 3; ++i) {",
            f"    acc = {Z};",
            f"    for (j = 0; j < {ne}; ++j) {{ acc = acc - {pKx}[i * {ne} + j] * w[j]; }}",
        ]
        if nz:
            body.append(
                f"    for (j = 0; j < {nz}; ++j) {{ acc = acc - {pKz}[i * {nz} + j] * {z}[j]; }}"
            )
        body += [
            "    t[i] = acc;",
            "}",
            "/* 000's mixer */",
            f"for (i = 0; i < {nu}; ++i) {{",
            f"    u[i] = {mix}[i * 4] * r[3] + {mix}[i * 4 + 1] * t[0] + {mix}[i * 4 + 2] * t[1]"
            f" + {mix}[i * 4 + 3] * t[2];",
            "}",
        ]
        if nz:
            gate = lit(law.integration_gate)
            body += [
                f"/* integrators z+ = z - q_e,v while |q_e,v|^2 <= {gate} */",
                "n2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];",
                f"on = ((n2 <= {gate}) ? {lit(1.0)} : {lit(0.0)});",
                f"for (j = 0; j < {nz}; ++j) {{ {z}[j] = {z}[j] - on * w[j]; }}",
            ]
        two_pi, pi = lit(2.0 * np.pi), lit(np.pi)
        body += [
            "/* yaw reference psi+ = psi + dt psi_dot_r, wrapped to [-pi, pi) */",
            f"p = {psi}[0] + {lit(law.dt)} * r[2];",
            f"p = p - {two_pi} * floor((p + {pi}) / {two_pi});",
            "/* the quotient rounds up one ulp below pi: p < -pi then, back by 2 pi */",
            f"{psi}[0] = p + {two_pi} * ((p < -{pi}) ? {lit(1.0)} : {lit(0.0)});",
        ]
        decl = _scalars(S, "cf sf ct st cp sp a0 a1 a2 a3 b0 b1 b2 b3 e0 g yr acc n2 on p")
        unit.func(
            f"void {P}_{c}step({P}_state *s, const {S} *x, const {S} *r, {S} *u)",
            "000's attitude law (attitude_feedback_core): q_r from the sticks, body-frame "
            "q_e = q_r* (x) q^, u = mixer (c, -Kx (q_e,v, x_rest [- w_r]) - Kz z)",
            [*decl, f"{S} w[{ne}];", f"{S} t[3];", "int i;", "int j;"],
            body,
        )
        return f"{P}_{c}step(s, {{x}}, {{r}}, {{u}});"

    def excitation(
        self, steps: int, rng: np.random.Generator, plant: Any
    ) -> tuple[np.ndarray, np.ndarray]:
        """Estimates about the reference attitude with the yaw reference near ±180°.

        Sticks: roll and pitch levels of 0.5 rad, throttle 0.56 plus levels of 0.03, and
        a yaw rate that, for the first two thirds of the steps, keeps ``ψ_r`` within
        about 0.3 rad of ±180° and across the wrap (where ``q_r0 < 0`` before its
        canonicalization), then levels of 3 rad/s. Estimates: the reference quaternion
        turned by an error of up to about 0.6 rad, in one step of three of up to about
        0.01 rad (inside an ``integrate_within`` gate of a degree or more), in one step of
        ten a random attitude, with a random sign (q and -q: both branches of the error's
        canonicalization); the other entries levels of 0.5. ``plant`` is not used.
        """
        law = self.law
        T = int(steps)
        dt = float(law.dt)
        R = np.zeros((T, 4))
        R[:, :2] = levels(rng, T, 2, 0.5, 25)
        R[:, 3] = 0.56 + levels(rng, T, 1, 0.03, 50)[:, 0]
        free = levels(rng, T, 1, 3.0, 40)[:, 0]
        Y = np.zeros((T, law.nin))
        Y[:, 4:] = levels(rng, T, law.nin - 4, 0.5, 30)
        s = law.init()
        for k in range(T):
            if k < 2 * T // 3:  # pull psi_r towards pi, with steps of ~0.15 rad either way
                off = np.pi - s[0] if s[0] >= 0.0 else -np.pi - s[0]
                R[k, 2] = (0.3 * off + 0.15 * rng.standard_normal()) / dt
            else:
                R[k, 2] = free[k]
            qr = law.reference_quaternion(s, R[k])
            pick = rng.random()
            if pick < 0.1:
                qe = qnormalize(rng.standard_normal(4))
            else:
                size = 0.005 if pick < 0.43 else 0.3
                qe = from_axis_angle(rng.standard_normal(3), size * rng.standard_normal())
            sign = -1.0 if rng.random() < 0.4 else 1.0
            Y[k, :4] = sign * qmul(qr, qe)
            _, s = law.step(s, Y[k], R[k])
        return Y, R
