"""C emitter of reference 003's cascade: :class:`~rotorlab.laws.PositionAttitudeCascade` of
an :class:`~rotorlab.laws.ESSPC` and a :class:`~rotorlab.laws.NonlinearHinfAttitude`.

The C repeats the Python steps in the same order:

- every ``outer_every`` samples, the E-SSPC: the reference vehicle's inputs (003 eq. 17),
  the altitude gain at ``b = dt cosθ cosφ / m`` and the horizontal gain at
  ``b = dt U1 / m`` from :meth:`~rotorlab.laws.ESSPC.gain_arrays` (``(b² GQG + R̄) z =
  b GQP x`` solved by Gaussian elimination with partial pivoting, the first move ``-z``),
  the thrust clip, the tilt clip and the inversion of 003 eq. 31 (``asin``);
- every sample, the H∞ attitude law: ``η̇ = W_η⁻¹ ω``, the wrapped yaw error,
  ``M(η)``, ``C(η, η̇)`` (the expressions of :class:`~rotorlab.models.Quadrotor6DOF`),
  ``τ_η = C (η̇ - v) - M (a ė + b e) - v / ωu²`` with ``v = ė + a e + b ε`` and the body
  torques ``W_ηᵀ τ = τ_η`` (3 x 3 elimination).

Python solves with LAPACK and multiplies the gain afterwards; the C solves for the move
directly: the same arithmetic up to rounding (the gain systems are symmetric positive
definite, condition numbers below 1e4).
"""

from __future__ import annotations

import math

import numpy as np

from rotorlab.codegen.registry import ControllerEmitter, register_emitter
from rotorlab.codegen.unit import Unit
from rotorlab.errors import InvalidOptionError
from rotorlab.laws import ESSPC, ESSPC_REFERENCES, NonlinearHinfAttitude, PositionAttitudeCascade

__all__ = ["RobustCascadeEmitter"]

_MEASURED = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")


def _solve_text(P: str, S: str) -> str:
    return f"""/** Solve A x = b in place (A row-major n x n, overwritten; b: x), pivoting. */
static void {P}_solve({S} *A, {S} *b, int n)
{{
    int i;
    int j;
    int k;
    int p;
    {S} t;
    {S} f;
    for (k = 0; k < n; ++k) {{
        p = k;
        for (i = k + 1; i < n; ++i) {{
            if (fabs(A[i * n + k]) > fabs(A[p * n + k])) {{ p = i; }}
        }}
        if (p != k) {{
            for (j = 0; j < n; ++j) {{
                t = A[k * n + j]; A[k * n + j] = A[p * n + j]; A[p * n + j] = t;
            }}
            t = b[k]; b[k] = b[p]; b[p] = t;
        }}
        for (i = k + 1; i < n; ++i) {{
            f = A[i * n + k] / A[k * n + k];
            for (j = k; j < n; ++j) {{ A[i * n + j] = A[i * n + j] - f * A[k * n + j]; }}
            b[i] = b[i] - f * b[k];
        }}
    }}
    for (i = n - 1; i >= 0; --i) {{
        t = b[i];
        for (j = i + 1; j < n; ++j) {{ t = t - A[i * n + j] * b[j]; }}
        b[i] = t / A[i * n + i];
    }}
}}
"""


@register_emitter(PositionAttitudeCascade)
class RobustCascadeEmitter(ControllerEmitter):
    """003's E-SSPC outer loop and nonlinear H∞ inner loop (module docstring)."""

    law: PositionAttitudeCascade

    def _parts(self) -> tuple[ESSPC, NonlinearHinfAttitude]:
        o, i = self.law.outer, self.law.inner
        if not isinstance(o, ESSPC) or not isinstance(i, NonlinearHinfAttitude):
            raise InvalidOptionError(
                "C is generated for a PositionAttitudeCascade of an ESSPC and a "
                f"NonlinearHinfAttitude; got {type(o).__name__} and {type(i).__name__}."
            )
        if o.constrained:
            raise InvalidOptionError(
                "the constrained E-SSPC solves a QP with a new Hessian every sample; it has "
                "no C emitter. Generate the unconstrained law (003's closed form)."
            )
        return o, i

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        return list(_MEASURED), list(ESSPC_REFERENCES), ["thrust", "tau_x", "tau_y", "tau_z"]

    def safe_output(self) -> np.ndarray:
        return np.zeros(4)

    def describe(self) -> str:
        return "003's E-SSPC position law and nonlinear H-infinity attitude law (cascade)"

    def excitation(
        self, steps: int, rng: np.random.Generator, plant: object
    ) -> tuple[np.ndarray, np.ndarray]:
        """Random levels of states and references in the law's envelope (angles within
        ±0.6 rad, so that W_η stays far from its θ = ±π/2 singularity)."""
        from rotorlab.codegen.stimuli import levels

        amp = np.array([0.5, 0.5, 0.5, 1, 1, 1, 0.6, 0.6, 3.0, 2, 2, 2], dtype=float)
        ramp = np.array([0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 2, 2, 2, 3.0], dtype=float)
        Y = levels(rng, steps, 12, 1.0, 7) * amp
        R = levels(rng, steps, 10, 1.0, 40) * ramp
        return Y, R

    def controller(self, unit: Unit, c: str, measured: bool) -> str:
        if measured:
            raise InvalidOptionError("the E-SSPC cascade has no integrators of measured outputs.")
        outer, inner = self._parts()
        S, P = unit.S, unit.P
        unit.includes.add("math.h")

        def lit(x: float) -> str:  # parenthesized: a negative literal after '-' or '*'
            return f"({unit.lit(x)})"

        gz, gxy = outer.gain_arrays()
        GQGz = unit.param(f"{c}GQGz", gz.GQG, "altitude Gamma0' Qbar Gamma0")
        GQPz = unit.param(f"{c}GQPz", gz.GQP, "altitude Gamma0' Qbar Phi")
        Rz = unit.param(f"{c}Rz", gz.Rbar, "altitude Rbar")
        GQGx = unit.param(f"{c}GQGxy", gxy.GQG, "horizontal Gamma0' Qbar Gamma0")
        GQPx = unit.param(f"{c}GQPxy", gxy.GQP, "horizontal Gamma0' Qbar Phi")
        Rx = unit.param(f"{c}Rxy", gxy.Rbar, "horizontal Rbar")
        nz, nxy = gz.GQG.shape[0], gxy.GQG.shape[0]
        iout = unit.state(f"{c}outer_integral", 3, "E-SSPC position-error integrals (m s)")
        iin = unit.state(f"{c}inner_integral", 3, "H-inf attitude-error integral (rad s)")
        held = unit.state(f"{c}held", 4, "held outer command (thrust, phi_r, theta_r, psi_r)")
        count = unit.state(f"{c}count", 1, "samples since the outer law ran", 0, "int")
        name, new = unit.shared(("robust-solve",), "solve")
        if new:
            unit.funcs.append(_solve_text(P, S).replace(f"{P}_solve", name))
        m, g, dt = outer.mass, outer.g, outer.dt
        smax = math.sin(outer.max_tilt)
        d = inner.design
        prm = inner.model.params
        ixx, iyy, izz = prm.Ixx, prm.Iyy, prm.Izz
        lo, hi = outer.thrust_min, outer.thrust_max
        clip_hi = f"if (U1 > {lit(hi)}) {{ U1 = {lit(hi)}; }}" if math.isfinite(hi) else ""
        outer_body = [
            f"U1r = {lit(m)} * (r[8] + {lit(g)});",
            f"uxr = r[6] * {lit(m)} / U1r;",
            f"uyr = r[7] * {lit(m)} / U1r;",
            "for (i = 0; i < 3; ++i) { e[i] = y[i] - r[i]; ed[i] = y[3 + i] - r[3 + i]; }",
            f"xz[0] = e[2]; xz[1] = ed[2]; xz[2] = {iout}[2];",
            f"b = {lit(dt)} * (cos(y[7]) * cos(y[6])) / {lit(m)};",
            f"for (i = 0; i < {nz * nz}; ++i) {{ H[i] = (b * b) * {GQGz}[i] + {Rz}[i]; }}",
            unit.mv("=", "v", GQPz, "xz", nz, 3),
            f"for (i = 0; i < {nz}; ++i) {{ v[i] = b * v[i]; }}",
            f"{name}(H, v, {nz});",
            "U1 = U1r - v[0];",
            f"if (U1 < {lit(lo)}) {{ U1 = {lit(lo)}; }}",
            clip_hi,
            f"xy[0] = e[0]; xy[1] = ed[0]; xy[2] = {iout}[0];",
            f"xy[3] = e[1]; xy[4] = ed[1]; xy[5] = {iout}[1];",
            f"b = {lit(dt)} * U1 / {lit(m)};",
            f"for (i = 0; i < {nxy * nxy}; ++i) {{ H[i] = (b * b) * {GQGx}[i] + {Rx}[i]; }}",
            unit.mv("=", "v", GQPx, "xy", nxy, 6),
            f"for (i = 0; i < {nxy}; ++i) {{ v[i] = b * v[i]; }}",
            f"{name}(H, v, {nxy});",
            "ux = uxr + (-v[0]);",
            "uy = uyr + (-v[1]);",
            "nrm = sqrt(ux * ux + uy * uy);",
            f"if (nrm > {lit(smax)}) {{ sc = {lit(smax)} / nrm; ux = ux * sc; uy = uy * sc; }}",
            "sps = sin(y[8]); cps = cos(y[8]);",
            "t = ux * sps - uy * cps;",
            "if (t > 1) { t = 1; } else if (t < -1) { t = -1; }",
            "ph = asin(t);",
            "t = (ux * cps + uy * sps) / cos(ph);",
            "if (t > 1) { t = 1; } else if (t < -1) { t = -1; }",
            f"{held}[0] = U1; {held}[1] = ph; {held}[2] = asin(t); {held}[3] = r[9];",
            f"for (i = 0; i < 3; ++i) {{ {iout}[i] = {iout}[i] + {lit(dt)} * e[i]; }}",
        ]
        a, bb = d.kd_ratio, d.kp_ratio
        wu2 = d.omega_u**2
        dtin = inner.dt
        dyz = iyy - izz
        inner_body = [
            "sph = sin(y[6]); cph = cos(y[6]); sth = sin(y[7]); cth = cos(y[7]);",
            # W (rate_matrix) and eta_dot = W^-1 omega
            "W[0] = 1; W[1] = 0; W[2] = -sth;",
            "W[3] = 0; W[4] = cph; W[5] = cth * sph;",
            "W[6] = 0; W[7] = -sph; W[8] = cth * cph;",
            "for (i = 0; i < 9; ++i) { A3[i] = W[i]; }",
            "for (i = 0; i < 3; ++i) { w[i] = y[9 + i]; }",
            f"{name}(A3, w, 3);",
            f"for (i = 0; i < 3; ++i) {{ ea[i] = y[6 + i] - {held}[1 + i]; }}",
            f"ea[2] = fmod(ea[2] + {lit(math.pi)}, {lit(2 * math.pi)});",
            f"if (ea[2] != 0 && ea[2] < 0) {{ ea[2] = ea[2] + {lit(2 * math.pi)}; }}",
            f"ea[2] = ea[2] - {lit(math.pi)};",
            # M(eta)
            f"M[0] = {lit(ixx)}; M[1] = 0; M[2] = -{lit(ixx)} * sth;",
            f"M[3] = 0; M[4] = {lit(iyy)} * (cph * cph) + {lit(izz)} * (sph * sph);",
            f"M[5] = {lit(dyz)} * cph * sph * cth;",
            "M[6] = M[2]; M[7] = M[5];",
            f"M[8] = {lit(ixx)} * (sth * sth) + {lit(iyy)} * (sph * sph) * (cth * cth)"
            f" + {lit(izz)} * (cph * cph) * (cth * cth);",
            # C(eta, eta_dot), w = (dph, dth, dps)
            "s2 = sph * sph; c2 = cph * cph; cs = cph * sph;",
            "C[0] = 0;",
            f"C[1] = {lit(dyz)} * (w[1] * cs + w[2] * s2 * cth) - {lit(dyz)} * w[2] * c2 * cth"
            f" - {lit(ixx)} * w[2] * cth;",
            f"C[2] = -{lit(dyz)} * w[2] * cs * (cth * cth);",
            f"C[3] = -{lit(dyz)} * (w[1] * cs + w[2] * s2 * cth) + {lit(dyz)} * w[2] * c2 * cth"
            f" + {lit(ixx)} * w[2] * cth;",
            f"C[4] = -{lit(dyz)} * w[0] * cs;",
            f"C[5] = ((-{lit(ixx)}) + {lit(iyy)} * s2 + {lit(izz)} * c2) * w[2] * sth * cth;",
            f"C[6] = {lit(dyz)} * w[2] * (cth * cth) * cs - {lit(ixx)} * w[1] * cth;",
            f"C[7] = (-{lit(dyz)} * (w[1] * cs * sth + w[0] * s2 * cth)"
            f" + {lit(dyz)} * w[0] * c2 * cth)"
            f" + ({lit(ixx)} - {lit(iyy)} * s2 - {lit(izz)} * c2) * w[2] * sth * cth;",
            f"C[8] = {lit(dyz)} * w[0] * (cth * cth) * cs"
            f" + ({lit(ixx)} - {lit(iyy)} * s2 - {lit(izz)} * c2) * w[1] * cth * sth;",
            "for (i = 0; i < 3; ++i) {",
            f"    vv[i] = (w[i] + {lit(a)} * ea[i]) + {lit(bb)} * {iin}[i];",
            f"    pp[i] = {lit(a)} * w[i] + {lit(bb)} * ea[i];",
            "    q3[i] = w[i] - vv[i];",
            "}",
            "for (i = 0; i < 3; ++i) {",
            "    te[i] = ((C[3 * i] * q3[0] + C[3 * i + 1] * q3[1]) + C[3 * i + 2] * q3[2])",
            "        - ((M[3 * i] * pp[0] + M[3 * i + 1] * pp[1]) + M[3 * i + 2] * pp[2])",
            f"        - vv[i] / {lit(wu2)};",
            "}",
            # W^T tau = tau_eta
            "for (i = 0; i < 3; ++i) { A3[3 * i] = W[i]; A3[3 * i + 1] = W[3 + i]; "
            "A3[3 * i + 2] = W[6 + i]; }",
            f"{name}(A3, te, 3);",
            f"u[0] = {held}[0]; u[1] = te[0]; u[2] = te[1]; u[3] = te[2];",
            f"for (i = 0; i < 3; ++i) {{ {iin}[i] = {iin}[i] + {lit(dtin)} * ea[i]; }}",
            f"{count} = ({count} + 1) % {self.law.outer_every};",
        ]
        body = [f"if ({count} == 0) {{", *[f"    {ln}" for ln in outer_body if ln], "}"]
        body += inner_body
        nH = max(nz, nxy)
        locals_ = [
            f"{S} U1r;",
            f"{S} uxr;",
            f"{S} uyr;",
            f"{S} e[3];",
            f"{S} ed[3];",
            f"{S} xz[3];",
            f"{S} xy[6];",
            f"{S} b;",
            f"{S} H[{nH * nH}];",
            f"{S} v[{nH}];",
            f"{S} U1;",
            f"{S} ux;",
            f"{S} uy;",
            f"{S} nrm;",
            f"{S} sc;",
            f"{S} sps;",
            f"{S} cps;",
            f"{S} t;",
            f"{S} ph;",
            f"{S} sph;",
            f"{S} cph;",
            f"{S} sth;",
            f"{S} cth;",
            f"{S} s2;",
            f"{S} c2;",
            f"{S} cs;",
            f"{S} W[9];",
            f"{S} A3[9];",
            f"{S} w[3];",
            f"{S} ea[3];",
            f"{S} M[9];",
            f"{S} C[9];",
            f"{S} vv[3];",
            f"{S} pp[3];",
            f"{S} q3[3];",
            f"{S} te[3];",
            "int i;",
        ]
        unit.func(
            f"void {P}_{c}step({P}_state *s, const {S} *y, const {S} *r, {S} *u)",
            "003 cascade: E-SSPC every outer_every samples (held), nonlinear H-inf torques",
            locals_,
            body,
        )
        return f"{P}_{c}step(s, {{x}}, {{r}}, {{u}});"
