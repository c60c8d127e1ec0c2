"""C emitter of :class:`~rotorlab.laws.UnscentedKalmanFilter`.

The C follows :mod:`rotorlab.laws.ukf` operation by operation (weights ``Wm``, ``Wc``
and the spread ``c = sqrt(n + λ)`` from the Python object), for a model with a C
emitter (:mod:`rotorlab.codegen.models`) whose ``h`` selects states::

    gain:     P[k|k-1] = L L^T;  χ_0 = x̂, χ_i = x̂ + c L_i, χ_{n+i} = x̂ - c L_i;
              Y_i = χ_i[idx];  ŷ = Y_0 + Σ_{i≥1} Wm_i (Y_i - Y_0);
              Pyy = Σ Wc_i dY_i dY_i^T + Rv,  Pxy = Σ Wc_i dX_i dY_i^T;
              Pyy = Ly Ly^T, row i of K solves Pyy K_i = Pxy_i;
              P[k|k] = sym(P - (K Pyy) K^T) = Lf Lf^T          (three Cholesky factorizations)
    correct:  x̂[k|k] = x̂ + K (y - ŷ)
    advance:  χ from (x̂[k|k], Lf), each through the filter's integrator (RK4 or Euler,
              the model's C f, the same substeps);  x̂[k+1|k] = X_0 + Σ_{i≥1} Wm_i (X_i - X_0),
              P[k+1|k] = sym(Σ Wc_i dX_i dX_i^T + Qw)

with ``sym(P) = (P + P^T) / 2``. Every factorization that can fail happens in the gain,
first in the step (the generator's ``gain`` hook): a covariance that is not positive
definite (the Python filter's DomainError) holds the output with fault 2 and leaves
the state unchanged. The only difference from Python in the arithmetic: the gain solves
with the Cholesky factor of Pyy where NumPy uses an LU factorization (equal to
round-off; Pyy is symmetric positive definite).
"""

from __future__ import annotations

import math

from rotorlab.codegen.emitters.ekf import (
    ModelKalmanEmitter,
    cholesky_function,
    cholesky_solve_function,
    symmetrize,
)
from rotorlab.codegen.registry import EstimatorCode, register_emitter
from rotorlab.codegen.unit import Unit
from rotorlab.laws import UnscentedKalmanFilter

__all__ = ["UnscentedKalmanFilterEmitter"]


def _sigma_points(unit: Unit, X: str, x: str, L: str, c: str, n: int) -> list[str]:
    """``X`` ((2n + 1) x n) = the sigma points of mean ``x`` and factor ``L`` (uses i, j)."""
    return [
        f"for (j = 0; j < {n}; ++j) {{ {X}[j] = {x}[j]; }}",
        f"for (i = 0; i < {n}; ++i) {{",
        f"    for (j = 0; j < {n}; ++j) {{",
        f"        {X}[({1} + i) * {n} + j] = {x}[j] + {c} * {L}[j * {n} + i];",
        f"        {X}[({1 + n} + i) * {n} + j] = {x}[j] - {c} * {L}[j * {n} + i];",
        "    }",
        "}",
    ]


def _mean(unit: Unit, mean: str, Z_: str, Wm: str, N: int, w: int) -> list[str]:
    """``mean = Z_0 + Σ_{i≥1} Wm_i (Z_i - Z_0)`` over the rows of ``Z_`` (N x w)."""
    return [
        f"for (j = 0; j < {w}; ++j) {{",
        f"    acc = {unit.Z};",
        f"    for (k = 1; k < {N}; ++k) {{ acc += {Wm}[k] * ({Z_}[k * {w} + j] - {Z_}[j]); }}",
        f"    {mean}[j] = {Z_}[j] + acc;",
        "}",
    ]


def _cov(unit: Unit, out: str, A: str, a: int, B: str, b: int, Wc: str, N: int) -> list[str]:
    """``out`` (a x b) = Σ_k (A_k Wc_k) B_k^T over the N rows of A (N x a), B (N x b)."""
    return [
        f"for (i = 0; i < {a}; ++i) {{",
        f"    for (j = 0; j < {b}; ++j) {{",
        f"        acc = {unit.Z};",
        f"        for (k = 0; k < {N}; ++k) {{",
        f"            acc += ({A}[k * {a} + i] * {Wc}[k]) * {B}[k * {b} + j];",
        "        }",
        f"        {out}[i * {b} + j] = acc;",
        "    }",
        "}",
    ]


@register_emitter(UnscentedKalmanFilter)
class UnscentedKalmanFilterEmitter(ModelKalmanEmitter):
    """Scaled-sigma-point UKF: Cholesky factors, sigma images, weighted moments."""

    law: UnscentedKalmanFilter

    def estimator(self, unit: Unit, e: str) -> EstimatorCode:
        est = self.law
        mem, sel = self.model_code()
        f = mem.rhs(unit)
        chol = cholesky_function(unit)
        solve = cholesky_solve_function(unit)
        S, P, Z, lit = unit.S, unit.P, unit.Z, unit.lit
        n, m, p = est.nstates, est.ninputs, est.noutputs
        N = 2 * n + 1
        s0 = est.init()
        c = lit(_spread(est))
        x = unit.state(
            f"{e}x", n, "prediction x^[k|k-1] (x^[k|k] between correct and advance)", init=s0.x
        )
        Pm = unit.state(f"{e}P", n * n, "covariance P[k|k-1], row-major", init=s0.P)
        K = unit.state(f"{e}K", n * p, "workspace: Kalman gain of the current step")
        yh = unit.state(f"{e}yh", p, "workspace: predicted measurement of the current step")
        Lf = unit.state(f"{e}Lf", n * n, "workspace: Cholesky factor of P[k|k]")
        Wm = unit.param(f"{e}Wm", est.Wm, "mean weights Wm")
        Wc = unit.param(f"{e}Wc", est.Wc, "covariance weights Wc")
        Rv = unit.param(f"{e}Rv", est.Rv, "measurement-noise covariance Rv")
        Qw = unit.param(f"{e}Qw", est.Qw, "process-noise covariance per step Qw")
        # ---- gain: everything that can fail, before the state changes
        gbody = [
            f"if ({chol}({Pm}, L, {n})) {{ return 1; }}",
            "/* sigma points of (x^[k|k-1], P[k|k-1]) and their measurements */",
            *_sigma_points(unit, "X", x, "L", c, n),
            f"for (k = 0; k < {N}; ++k) {{",
            *(f"    Y[k * {p} + {a}] = X[k * {n} + {ia}];" for a, ia in enumerate(sel)),
            "}",
            *_mean(unit, "yh", "Y", Wm, N, p),
            f"for (k = 0; k < {N}; ++k) {{",
            f"    for (j = 0; j < {p}; ++j) {{ Y[k * {p} + j] = Y[k * {p} + j] - yh[j]; }}",
            f"    for (j = 0; j < {n}; ++j) {{ X[k * {n} + j] = X[k * {n} + j] - {x}[j]; }}",
            "}",
            "/* Pyy = sum Wc dY dY^T + Rv, Pxy = sum Wc dX dY^T */",
            *_cov(unit, "Pyy", "Y", p, "Y", p, Wc, N),
            f"for (i = 0; i < {p * p}; ++i) {{ Pyy[i] = Pyy[i] + {Rv}[i]; }}",
            *_cov(unit, "Pxy", "X", n, "Y", p, Wc, N),
            f"if ({chol}(Pyy, Ly, {p})) {{ return 1; }}",
            "/* row i of K solves Pyy K_i = Pxy_i (Pyy symmetric) */",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    for (j = 0; j < {p}; ++j) {{ Kw[i * {p} + j] = Pxy[i * {p} + j]; }}",
            f"    {solve}(Ly, &Kw[i * {p}], {p});",
            "}",
            "/* P[k|k] = sym(P - (K Pyy) K^T) */",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    for (j = 0; j < {p}; ++j) {{",
            f"        acc = {Z};",
            f"        for (k = 0; k < {p}; ++k) {{ acc += Kw[i * {p} + k] * Pyy[k * {p} + j]; }}",
            f"        KP[i * {p} + j] = acc;",
            "    }",
            "}",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    for (j = 0; j < {n}; ++j) {{",
            f"        acc = {Z};",
            f"        for (k = 0; k < {p}; ++k) {{ acc += KP[i * {p} + k] * Kw[j * {p} + k]; }}",
            f"        W[i * {n} + j] = {Pm}[i * {n} + j] - acc;",
            "    }",
            "}",
            *symmetrize("Pk", "W", n, unit),
            f"if ({chol}(Pk, L, {n})) {{ return 1; }}",
            f"for (i = 0; i < {n * p}; ++i) {{ {K}[i] = Kw[i]; }}",
            f"for (i = 0; i < {p}; ++i) {{ {yh}[i] = yh[i]; }}",
            f"for (i = 0; i < {n * n}; ++i) {{ {Lf}[i] = L[i]; }}",
            "return 0;",
        ]
        unit.func(
            f"int {P}_{e}gain({P}_state *s)",
            "UKF gain K, predicted measurement and the factor of P[k|k]; returns 1 (state "
            "untouched) unless P[k|k-1], Pyy and P[k|k] are positive definite",
            [
                f"{S} L[{n * n}];",
                f"{S} X[{N * n}];",
                f"{S} Y[{N * p}];",
                f"{S} yh[{p}];",
                f"{S} Pyy[{p * p}];",
                f"{S} Ly[{p * p}];",
                f"{S} Pxy[{n * p}];",
                f"{S} Kw[{n * p}];",
                f"{S} KP[{n * p}];",
                f"{S} W[{n * n}];",
                f"{S} Pk[{n * n}];",
                f"{S} acc;",
                "int i;",
                "int j;",
                "int k;",
            ],
            gbody,
        )
        # ---- correct: x^[k|k]
        current = est.form == "current"
        cbody = [f"for (j = 0; j < {p}; ++j) {{ innov[j] = y[j] - {yh}[j]; }}"]
        if not current:
            cbody.append(f"for (i = 0; i < {n}; ++i) {{ xhat[i] = {x}[i]; }}")
        cbody += [
            f"for (i = 0; i < {n}; ++i) {{",
            f"    acc = {Z};",
            f"    for (j = 0; j < {p}; ++j) {{ acc += {K}[i * {p} + j] * innov[j]; }}",
            f"    {x}[i] = {x}[i] + acc;",
            "}",
        ]
        if current:
            cbody.append(f"for (i = 0; i < {n}; ++i) {{ xhat[i] = {x}[i]; }}")
        unit.func(
            f"void {P}_{e}correct({P}_state *s, const {S} *y, {S} *xhat)",
            "x^[k|k] = x^[k|k-1] + K (y - y^) with the gain of gain()",
            [f"{S} innov[{p}];", f"{S} acc;", "int i;", "int j;"],
            cbody,
        )
        # ---- advance: sigma points of (x^[k|k], P[k|k]) through the integrator
        abody = [
            "(void)y;",
            *_sigma_points(unit, "X", x, Lf, c, n),
            f"for (i = 0; i < {m}; ++i) {{ ua[i] = uc[i]; }}",
            f"for (q = 0; q < {N}; ++q) {{",
            f"    for (i = 0; i < {n}; ++i) {{ xk[i] = X[q * {n} + i]; }}",
            *(f"    {ln}" for ln in self.integration(unit, f, n)),
            f"    for (i = 0; i < {n}; ++i) {{ X[q * {n} + i] = xk[i]; }}",
            "}",
            *_mean(unit, x, "X", Wm, N, n),
            f"for (k = 0; k < {N}; ++k) {{",
            f"    for (j = 0; j < {n}; ++j) {{ X[k * {n} + j] = X[k * {n} + j] - {x}[j]; }}",
            "}",
            *_cov(unit, "W", "X", n, "X", n, Wc, N),
            f"for (i = 0; i < {n * n}; ++i) {{ W[i] = W[i] + {Qw}[i]; }}",
            *symmetrize(Pm, "W", n, unit),
        ]
        unit.func(
            f"void {P}_{e}advance({P}_state *s, const {S} *y, const {S} *uc)",
            "x^[k+1|k], P[k+1|k]: the sigma points of x^[k|k], P[k|k] through the model",
            [
                f"{S} X[{N * n}];",
                f"{S} ua[{max(m, 1)}];",
                f"{S} xk[{n}];",
                f"{S} xt[{n}];",
                *(f"{S} {k}[{n}];" for k in ("k1", "k2", "k3", "k4")),
                f"{S} W[{n * n}];",
                f"{S} acc;",
                "int i;",
                "int j;",
                "int k;",
                "int q;",
            ],
            abody,
        )
        return EstimatorCode(
            estimate=f"{P}_{e}correct(s, {{y}}, {{xhat}});",
            advance=f"{P}_{e}advance(s, {{y}}, {{u}});",
            held=[f"for (i = 0; i < {n}; ++i) {{ out[i] = {x}[i]; }}"],
            nheld=n,
            gain=f"{P}_{e}gain(s)",
            estimate_mutates=True,
        )


def _spread(est: UnscentedKalmanFilter) -> float:
    """The sigma-point spread ``c = sqrt(n + λ)``, ``λ = α² (n + κ) - n``, computed as the
    Python filter does (bit-exact)."""
    n = est.nstates
    lam = est.alpha**2 * (n + est.kappa) - n
    return math.sqrt(n + lam)
