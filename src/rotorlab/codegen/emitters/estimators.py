"""C emitters of the linear estimators: the constant-gain :class:`~rotorlab.laws.Observer`
and :class:`~rotorlab.laws.SteadyStateKalman` (their public ``affine_form()``) and the
time-varying :class:`~rotorlab.laws.KalmanFilter` (covariance in the state, Joseph form,
LDL^T of the innovation covariance; a non-positive-definite one is fault 2).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rotorlab.codegen.registry import EstimatorCode, EstimatorEmitter, register_emitter
from rotorlab.codegen.unit import Unit
from rotorlab.laws import KalmanFilter, Observer, SteadyStateKalman

__all__ = ["ConstantGainEmitter", "KalmanFilterEmitter"]


class _LinearEstimator(EstimatorEmitter):
    """Names from the estimator's ``sys``; the held estimate is the prediction ``e_x``."""

    def linear_model(self) -> Any:
        return self.law.sys

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        s = self.law.sys
        return list(s.outputs), list(s.inputs), [f"{x} estimate" for x in s.states]

    def describe(self) -> str:
        return f"{type(self.law).__name__} ({self.law.form} form)"

    @staticmethod
    def held(x: str, n: int) -> list[str]:
        return [f"for (i = 0; i < {n}; ++i) {{ out[i] = {x}[i]; }}"]


@register_emitter(Observer, SteadyStateKalman)
class ConstantGainEmitter(_LinearEstimator):
    """``x̂[k+1|k] = (A - L C) x̂ + (B - L D) u + L y``; current form ``x̂[k|k] = (I - M C) x̂
    + M y - M D u``."""

    law: Observer | SteadyStateKalman

    def estimator(self, unit: Unit, e: str) -> EstimatorCode:
        S, P = unit.S, unit.P
        est = self.law
        af = est.affine_form()
        n, m, p = est.nstates, est.ninputs, est.noutputs
        x = unit.state(f"{e}x", n, "prediction x^[k|k-1]", init=est.init().x)
        F = unit.param(f"{e}F", af.FT.T, "A - L C")
        G = unit.param(f"{e}G", af.GT.T, "B - L D") if m else ""
        L = unit.param(f"{e}L", af.LT.T, "predictor gain L")
        body: list[str] = []
        if af.current:
            IMC = unit.param(f"{e}IMC", af.IMCT.T, "I - M C")
            M = unit.param(f"{e}M", af.MT.T, "filter gain M")
            body += [unit.mv("=", "xhat", IMC, x, n, n), unit.mv("+", "xhat", M, "y", n, p)]
            if m and np.any(af.MDT != 0.0):
                MD = unit.param(f"{e}MD", af.MDT.T, "M D")
                body.append(unit.mv("-", "xhat", MD, "uc", n, m))
            else:
                body.append("(void)uc;")
        else:
            body += [f"for (i = 0; i < {n}; ++i) {{ xhat[i] = {x}[i]; }}", "(void)y;", "(void)uc;"]
        unit.func(
            f"void {P}_{e}correct(const {P}_state *s, const {S} *y, const {S} *uc, {S} *xhat)",
            "the estimate used at time k (x^[k|k-1] or x^[k|k])",
            ["int i;"],
            body,
        )
        pbody = [unit.mv("=", "xn", F, x, n, n)]
        pbody.append(unit.mv("+", "xn", G, "uc", n, m) if m else "(void)uc;")
        pbody += [
            unit.mv("+", "xn", L, "y", n, p),
            f"for (i = 0; i < {n}; ++i) {{ {x}[i] = xn[i]; }}",
        ]
        unit.func(
            f"void {P}_{e}predict({P}_state *s, const {S} *y, const {S} *uc)",
            "x^[k+1|k] = (A - L C) x^ + (B - L D) u + L y",
            [f"{S} xn[{n}];", "int i;"],
            pbody,
        )
        return EstimatorCode(
            estimate=f"{P}_{e}correct(s, {{y}}, {{u}}, {{xhat}});",
            advance=f"{P}_{e}predict(s, {{y}}, {{u}});",
            held=self.held(x, n),
            nheld=n,
        )


@register_emitter(KalmanFilter)
class KalmanFilterEmitter(_LinearEstimator):
    """Time-varying Kalman filter: gain, Joseph-form measurement update, time update."""

    law: KalmanFilter

    def estimator(self, unit: Unit, e: str) -> EstimatorCode:
        S, P, Z = unit.S, unit.P, unit.Z
        kf = self.law
        s = kf.sys
        n, m, p = kf.nstates, kf.ninputs, kf.noutputs
        G = np.asarray(kf.G, dtype=float)
        x = unit.state(f"{e}x", n, "prediction x^[k|k-1] (x^[k|k] between correct and predict)")
        Pm = unit.state(f"{e}P", n * n, "covariance P[k|k-1], row-major n x n", init=kf.P0)
        K = unit.state(f"{e}K", n * p, "workspace: Kalman gain of the current step")
        Sm = unit.state(f"{e}S", p * p, "workspace: LDL^T factors of C P C^T + Rv")
        A = unit.param(f"{e}A", s.A, "A")
        AT = unit.param(f"{e}AT", s.A.T, "A^T (for row-wise products)")
        B = unit.param(f"{e}B", s.B, "B") if m else ""
        C = unit.param(f"{e}C", s.C, "C")
        hasD = m > 0 and bool(np.any(s.D != 0.0))
        D = unit.param(f"{e}D", s.D, "D") if hasD else ""
        Rv = unit.param(f"{e}Rv", kf.Rv, "measurement-noise covariance Rv")
        GQG = unit.param(f"{e}GQG", G @ np.asarray(kf.Qw, dtype=float) @ G.T, "G Qw G^T")
        gbody = [
            "/* PCt = P C^T */",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    for (j = 0; j < {p}; ++j) {{",
            f"        acc = {Z};",
            f"        for (k = 0; k < {n}; ++k) {{ acc += {Pm}[i * {n} + k] * {C}[j * {n} + k]; }}",
            f"        PCt[i * {p} + j] = acc;",
            "    }",
            "}",
            "/* S = C PCt + Rv */",
            f"for (i = 0; i < {p}; ++i) {{",
            f"    for (j = 0; j < {p}; ++j) {{",
            f"        acc = {Z};",
            f"        for (k = 0; k < {n}; ++k) {{ acc += {C}[i * {n} + k] * PCt[k * {p} + j]; }}",
            f"        {Sm}[i * {p} + j] = acc + {Rv}[i * {p} + j];",
            "    }",
            "}",
            "/* LDL^T factorization in place: unit lower L below the diagonal, D on it */",
            f"for (j = 0; j < {p}; ++j) {{",
            f"    acc = {Sm}[j * {p} + j];",
            "    for (k = 0; k < j; ++k) {",
            f"        acc -= {Sm}[j * {p} + k] * {Sm}[j * {p} + k] * {Sm}[k * {p} + k];",
            "    }",
            f"    if (!(acc > {Z})) {{ return 1; }}",
            f"    {Sm}[j * {p} + j] = acc;",
            f"    for (i = j + 1; i < {p}; ++i) {{",
            f"        acc = {Sm}[i * {p} + j];",
            "        for (k = 0; k < j; ++k) {",
            f"            acc -= {Sm}[i * {p} + k] * {Sm}[j * {p} + k] * {Sm}[k * {p} + k];",
            "        }",
            f"        {Sm}[i * {p} + j] = acc / {Sm}[j * {p} + j];",
            "    }",
            "}",
            "/* row i of K solves S K_i = PCt_i (S symmetric) */",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    for (j = 0; j < {p}; ++j) {{",
            f"        acc = PCt[i * {p} + j];",
            f"        for (k = 0; k < j; ++k) {{ acc -= {Sm}[j * {p} + k] * {K}[i * {p} + k]; }}",
            f"        {K}[i * {p} + j] = acc;",
            "    }",
            f"    for (j = 0; j < {p}; ++j) {{",
            f"        {K}[i * {p} + j] = {K}[i * {p} + j] / {Sm}[j * {p} + j];",
            "    }",
            f"    for (jj = 0; jj < {p}; ++jj) {{",
            f"        j = {p} - 1 - jj;",
            f"        acc = {K}[i * {p} + j];",
            f"        for (k = j + 1; k < {p}; ++k) {{",
            f"            acc -= {Sm}[k * {p} + j] * {K}[i * {p} + k];",
            "        }",
            f"        {K}[i * {p} + j] = acc;",
            "    }",
            "}",
            "return 0;",
        ]
        unit.func(
            f"int {P}_{e}gain({P}_state *s)",
            "Kalman gain K = P C^T (C P C^T + Rv)^-1; returns 1 (state untouched) unless S > 0",
            [f"{S} PCt[{n * p}];", f"{S} acc;", "int i;", "int j;", "int jj;", "int k;"],
            gbody,
        )
        current = kf.form == "current"
        cbody = [
            "/* innovation y - C x - D u */",
            f"for (j = 0; j < {p}; ++j) {{",
            f"    acc = {Z};",
            f"    for (k = 0; k < {n}; ++k) {{ acc += {C}[j * {n} + k] * {x}[k]; }}",
            "    innov[j] = y[j] - acc;",
            "}",
        ]
        cbody.append(unit.mv("-", "innov", D, "uc", p, m) if hasD else "(void)uc;")
        cbody += [
            "/* W = (I - K C) P = P - K (P C^T)^T */",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    for (j = 0; j < {p}; ++j) {{",
            f"        acc = {Z};",
            f"        for (k = 0; k < {n}; ++k) {{ acc += {Pm}[i * {n} + k] * {C}[j * {n} + k]; }}",
            f"        PCt[i * {p} + j] = acc;",
            "    }",
            "}",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    for (j = 0; j < {n}; ++j) {{",
            f"        acc = {Z};",
            f"        for (k = 0; k < {p}; ++k) {{ acc += {K}[i * {p} + k] * PCt[j * {p} + k]; }}",
            f"        W[i * {n} + j] = {Pm}[i * {n} + j] - acc;",
            "    }",
            "}",
            "/* KR = K Rv - W C^T, so that P[k|k] = W + KR K^T (the Joseph form) */",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    for (j = 0; j < {p}; ++j) {{",
            f"        acc = {Z};",
            f"        for (k = 0; k < {n}; ++k) {{ acc += W[i * {n} + k] * {C}[j * {n} + k]; }}",
            f"        KR[i * {p} + j] = -acc;",
            f"        acc = {Z};",
            f"        for (k = 0; k < {p}; ++k) {{ acc += {K}[i * {p} + k] * {Rv}[k * {p} + j]; }}",
            f"        KR[i * {p} + j] = KR[i * {p} + j] + acc;",
            "    }",
            "}",
            "/* P[k|k] is symmetric: compute the upper triangle, mirror it */",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    for (j = i; j < {n}; ++j) {{",
            f"        acc = {Z};",
            f"        for (k = 0; k < {p}; ++k) {{ acc += KR[i * {p} + k] * {K}[j * {p} + k]; }}",
            f"        {Pm}[i * {n} + j] = W[i * {n} + j] + acc;",
            f"        {Pm}[j * {n} + i] = {Pm}[i * {n} + j];",
            "    }",
            "}",
        ]
        if not current:
            cbody.append(f"for (i = 0; i < {n}; ++i) {{ xhat[i] = {x}[i]; }}")
        cbody += [
            "/* x^[k|k] = x^[k|k-1] + K innov */",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    acc = {Z};",
            f"    for (k = 0; k < {p}; ++k) {{ acc += {K}[i * {p} + k] * innov[k]; }}",
            f"    {x}[i] = {x}[i] + acc;",
            "}",
        ]
        if current:
            cbody.append(f"for (i = 0; i < {n}; ++i) {{ xhat[i] = {x}[i]; }}")
        unit.func(
            f"void {P}_{e}correct({P}_state *s, const {S} *y, const {S} *uc, {S} *xhat)",
            "measurement update with the gain of gain(): x^ and P become x^[k|k], P[k|k]",
            [
                f"{S} innov[{p}];",
                f"{S} PCt[{n * p}];",
                f"{S} W[{n * n}];",
                f"{S} KR[{n * p}];",
                f"{S} acc;",
                "int i;",
                "int j;",
                "int k;",
            ],
            cbody,
        )
        pbody = [unit.mv("=", "xn", A, x, n, n)]
        pbody.append(unit.mv("+", "xn", B, "uc", n, m) if m else "(void)uc;")
        pbody += [
            "(void)y;",
            f"for (i = 0; i < {n}; ++i) {{ {x}[i] = xn[i]; }}",
            "/* P[k+1|k] = (A P[k|k]) A^T + G Qw G^T; row updates (axpy form) vectorize */",
            f"for (i = 0; i < {n * n}; ++i) {{ AP[i] = {Z}; }}",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    for (k = 0; k < {n}; ++k) {{",
            f"        acc = {A}[i * {n} + k];",
            f"        for (j = 0; j < {n}; ++j) {{ AP[i * {n} + j] += acc * {Pm}[k * {n} + j]; }}",
            "    }",
            "}",
            f"for (i = 0; i < {n * n}; ++i) {{ {Pm}[i] = {GQG}[i]; }}",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    for (k = 0; k < {n}; ++k) {{",
            f"        acc = AP[i * {n} + k];",
            f"        for (j = 0; j < {n}; ++j) {{",
            f"            {Pm}[i * {n} + j] += acc * {AT}[k * {n} + j];",
            "        }",
            "    }",
            "}",
        ]
        unit.func(
            f"void {P}_{e}predict({P}_state *s, const {S} *y, const {S} *uc)",
            "time update x^[k+1|k] = A x^[k|k] + B u, P[k+1|k] = A P[k|k] A^T + G Qw G^T",
            [f"{S} xn[{n}];", f"{S} AP[{n * n}];", f"{S} acc;", "int i;", "int j;", "int k;"],
            pbody,
        )
        if current:  # the estimate is x^[k|k]: correct first, predict after the command
            estimate = f"{P}_{e}correct(s, {{y}}, {{u}}, {{xhat}});"
            advance = f"{P}_{e}predict(s, {{y}}, {{u}});"
        else:  # the estimate is x^[k|k-1]; the update needs u[k]: both after the command
            unit.func(
                f"void {P}_{e}advance({P}_state *s, const {S} *y, const {S} *uc)",
                "measurement update with y[k], u[k], then the time update",
                [f"{S} xs[{n}];"],
                [f"{P}_{e}correct(s, y, uc, xs);", f"{P}_{e}predict(s, y, uc);"],
            )
            estimate = f"for (i = 0; i < {n}; ++i) {{{{ {{xhat}}[i] = {x}[i]; }}}}"
            advance = f"{P}_{e}advance(s, {{y}}, {{u}});"
        return EstimatorCode(
            estimate=estimate,
            advance=advance,
            held=self.held(x, n),
            nheld=n,
            gain=f"{P}_{e}gain(s)",
            estimate_mutates=current,
        )
