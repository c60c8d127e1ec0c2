"""C emitter of :class:`~rotorlab.laws.ExtendedKalmanFilter` (and what it shares with the UKF's).

The C follows :mod:`rotorlab.laws.ekf` operation by operation, for a model with a C
emitter (:mod:`rotorlab.codegen.models`) that gives its ``f``, its analytic Jacobian
``A = ∂f/∂x`` (the Python filter's complex-step Jacobian, exact to round-off) and an
``h`` that selects states (``h_states``: then ``H`` is a 0/1 selection and ``H P H^T``,
``P H^T`` are exact copies of entries of ``P``, as the Python products with exact zeros)::

    gain:     S = P[idx, idx] + Rv,  S = L L^T (Cholesky; fault 2, state untouched,
              unless S > 0),  row i of K solves S K_i = (P H^T)_i
    correct:  x̂[k|k] = x̂ + K (y - x̂[idx]),  P[k|k] = sym((I - K H) P (I - K H)^T + K Rv K^T)
    advance:  (x̂, F) = the filter's integrator (RK4 or Euler, the same substeps) on the
              variational system (ẋ, Ψ̇) = (f(x, u), A(x, u) Ψ) from (x̂[k|k], I),
              P[k+1|k] = sym(F P[k|k] F^T + Qw)

with ``sym(P) = (P + P^T) / 2`` exactly where Python symmetrizes. The gain is computed
first in the step (the generator's ``gain`` hook), so a non-positive-definite innovation
covariance holds the output with fault 2 before anything changes. The model's held
disturbance ``d`` is not generated (the model C has none).
"""

from __future__ import annotations

from typing import Any

from rotorlab.codegen.emitters.nonlinear_kalman import INTEGRATOR_SUBSTEPS
from rotorlab.codegen.models import ModelEmitter, model_emitter_for
from rotorlab.codegen.registry import EstimatorCode, EstimatorEmitter, register_emitter
from rotorlab.codegen.unit import Unit
from rotorlab.errors import InvalidOptionError
from rotorlab.laws import ExtendedKalmanFilter
from rotorlab.sim.integrators import substeps

__all__ = [
    "ExtendedKalmanFilterEmitter",
    "ModelKalmanEmitter",
    "cholesky_function",
    "cholesky_solve_function",
    "symmetrize",
]


def cholesky_function(unit: Unit) -> str:
    """Emit (once per unit) ``int <P>_cholesky(const S *A, S *L, int n)``.

    ``A = L L^T`` from the lower triangle of the row-major ``A`` (``L`` lower, zeros
    above); returns 1 unless every pivot is positive and finite (``A`` is then not
    positive definite, or not finite: NumPy's ``cholesky`` raises there).
    """
    name, new = unit.shared(("cholesky",), "cholesky")
    if new:
        S, Z = unit.S, unit.Z
        unit.func(
            f"int {name}(const {S} *A, {S} *L, int n)",
            "lower Cholesky factor L of A (n x n, row-major); 1 if A is not positive definite",
            ["int i;", "int j;", "int k;", f"{S} acc;"],
            [
                f"for (i = 0; i < n * n; ++i) {{ L[i] = {Z}; }}",
                "for (j = 0; j < n; ++j) {",
                "    acc = A[j * n + j];",
                "    for (k = 0; k < j; ++k) { acc -= L[j * n + k] * L[j * n + k]; }",
                "    /* not positive, NaN or infinite */",
                f"    if (!(acc > {Z}) || !(acc - acc == {Z})) {{ return 1; }}",
                "    L[j * n + j] = sqrt(acc);",
                "    for (i = j + 1; i < n; ++i) {",
                "        acc = A[i * n + j];",
                "        for (k = 0; k < j; ++k) { acc -= L[i * n + k] * L[j * n + k]; }",
                "        L[i * n + j] = acc / L[j * n + j];",
                "    }",
                "}",
                "return 0;",
            ],
        )
        unit.includes.add("math.h")
    return name


def cholesky_solve_function(unit: Unit) -> str:
    """Emit (once per unit) ``void <P>_cholesky_solve(const S *L, S *b, int n)``:
    ``b <- (L L^T)^-1 b`` (forward, then back substitution)."""
    name, new = unit.shared(("cholesky_solve",), "cholesky_solve")
    if new:
        S = unit.S
        unit.func(
            f"void {name}(const {S} *L, {S} *b, int n)",
            "b = (L L^T)^-1 b for the lower Cholesky factor L (n x n, row-major)",
            ["int j;", "int jj;", "int k;", f"{S} acc;"],
            [
                "for (j = 0; j < n; ++j) {",
                "    acc = b[j];",
                "    for (k = 0; k < j; ++k) { acc -= L[j * n + k] * b[k]; }",
                "    b[j] = acc / L[j * n + j];",
                "}",
                "for (jj = 0; jj < n; ++jj) {",
                "    j = n - 1 - jj;",
                "    acc = b[j];",
                "    for (k = j + 1; k < n; ++k) { acc -= L[k * n + j] * b[k]; }",
                "    b[j] = acc / L[j * n + j];",
                "}",
            ],
        )
    return name


def symmetrize(dst: str, src: str, n: int, unit: Unit) -> list[str]:
    """``dst = 0.5 (src + src^T)`` (``rotorlab.laws.ekf._symmetric``; uses ``i``, ``j``)."""
    half = unit.lit(0.5)
    return [
        f"for (i = 0; i < {n}; ++i) {{",
        f"    for (j = 0; j < {n}; ++j) {{",
        f"        {dst}[i * {n} + j] = {half} * ({src}[i * {n} + j] + {src}[j * {n} + i]);",
        "    }",
        "}",
    ]


class ModelKalmanEmitter(EstimatorEmitter):
    """What the EKF and UKF emitters share: names, the model's C, the integrator, checks."""

    law: Any

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        model = self.law.model
        return (
            list(self.law.outputs),
            list(model.inputs),
            [f"{x} estimate" for x in model.states],
        )

    def describe(self) -> str:
        est = self.law
        return (
            f"{type(est).__name__} on {type(est.model).__name__}.f "
            f"({type(est.integrator).__name__}, {est.form} form)"
        )

    def model_code(self) -> tuple[ModelEmitter, list[int]]:
        """The model's C emitter and the state index of each measured output."""
        est = self.law
        law = type(est).__name__
        if est.d is not None:
            raise InvalidOptionError(
                f"the C of {law} predicts without disturbance; the held d is not generated "
                "(pass d=None, or add the disturbance to the model C emitter)."
            )
        if type(est.integrator) not in INTEGRATOR_SUBSTEPS:
            raise InvalidOptionError(
                f"the C of {law} integrates with "
                f"{', '.join(t.__name__ for t in INTEGRATOR_SUBSTEPS)}; its integrator is "
                f"{type(est.integrator).__name__} (use RK4(dt=...) or Euler(dt=...))."
            )
        mem = model_emitter_for(est.model, law)
        sel = mem.h_states()
        if sel is None:
            raise InvalidOptionError(
                f"the C of {law} needs a model whose h selects states (h_states() of its "
                f"model C emitter); {type(mem).__name__} gives none."
            )
        return mem, [int(sel[int(i)]) for i in est.measured_index]

    def integration(self, unit: Unit, f: str, n: int) -> list[str]:
        """Statements integrating the local ``xk`` (n entries) over ``dt`` with ``ua``
        (locals xk, xt, k1..k4 of n entries, i, j), in the integrator's substeps."""
        est = self.law
        integ = est.integrator
        nsub = substeps(est.dt, integ.dt)
        h = est.dt / nsub
        sub = INTEGRATOR_SUBSTEPS[type(integ)](unit, f, n, h)
        head = f"/* {type(integ).__name__}: {nsub} substep(s) of {h!r} s */"
        if nsub == 1:
            return [head, *sub]
        return [head, f"for (j = 0; j < {nsub}; ++j) {{", *(f"    {ln}" for ln in sub), "}"]


@register_emitter(ExtendedKalmanFilter)
class ExtendedKalmanFilterEmitter(ModelKalmanEmitter):
    """Time-varying EKF: Cholesky gain, Joseph-form update, variational RK4/Euler step."""

    law: ExtendedKalmanFilter

    def estimator(self, unit: Unit, e: str) -> EstimatorCode:
        est = self.law
        if est.linearization == "central":
            raise InvalidOptionError(
                "the C of ExtendedKalmanFilter uses the model's analytic Jacobian, equal to "
                "the complex-step one to round-off but not to central differences; build the "
                "filter with linearization='complex-step' (the default)."
            )
        mem, sel = self.model_code()
        f = mem.rhs(unit)
        jac = mem.jacobian(unit)
        if jac is None:
            raise InvalidOptionError(
                f"the C of ExtendedKalmanFilter needs the Jacobian of the model's f; "
                f"{type(mem).__name__} has no jacobian() (add one, e.g. with sympy as "
                "rotorlab.codegen.models does for Quadrotor6DOF)."
            )
        chol = cholesky_function(unit)
        solve = cholesky_solve_function(unit)
        S, P, Z, lit = unit.S, unit.P, unit.Z, unit.lit
        n, m, p = est.nstates, est.ninputs, est.noutputs
        nz = n + n * n
        x = unit.state(
            f"{e}x",
            n,
            "prediction x^[k|k-1] (x^[k|k] between correct and advance)",
            init=est.init().x,
        )
        Pm = unit.state(
            f"{e}P",
            n * n,
            "covariance P[k|k-1] (P[k|k] after correct), row-major",
            init=est.init().P,
        )
        K = unit.state(f"{e}K", n * p, "workspace: Kalman gain of the current step")
        Rv = unit.param(f"{e}Rv", est.Rv, "measurement-noise covariance Rv")
        Qw = unit.param(f"{e}Qw", est.Qw, "process-noise covariance per step Qw")
        # ---- gain (first in the step; state untouched on a fault)
        gbody = [f"/* S = H P H^T + Rv (H selects states {sel}) */"]
        for a, ia in enumerate(sel):
            for b, ib in enumerate(sel):
                gbody.append(f"Sm[{a * p + b}] = {Pm}[{ia * n + ib}] + {Rv}[{a * p + b}];")
        gbody += [
            f"if ({chol}(Sm, L, {p})) {{ return 1; }}",
            "/* row i of K solves S K_i = (P H^T)_i, S symmetric */",
            f"for (i = 0; i < {n}; ++i) {{",
            *(f"    Ki[{a}] = {Pm}[i * {n} + {ia}];" for a, ia in enumerate(sel)),
            f"    {solve}(L, Ki, {p});",
            f"    for (j = 0; j < {p}; ++j) {{ {K}[i * {p} + j] = Ki[j]; }}",
            "}",
            "return 0;",
        ]
        unit.func(
            f"int {P}_{e}gain({P}_state *s)",
            "EKF gain K = P H^T (H P H^T + Rv)^-1; returns 1 (state untouched) unless S > 0",
            [f"{S} Sm[{p * p}];", f"{S} L[{p * p}];", f"{S} Ki[{p}];", "int i;", "int j;"],
            gbody,
        )
        # ---- correct: x^[k|k], Joseph-form P[k|k]
        current = est.form == "current"
        cbody = [*(f"innov[{a}] = y[{a}] - {x}[{ia}];" for a, ia in enumerate(sel))]
        if not current:
            cbody.append(f"for (i = 0; i < {n}; ++i) {{ xhat[i] = {x}[i]; }}")
        cbody += [
            "/* x^[k|k] = x^ + K innov */",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    acc = {Z};",
            f"    for (k = 0; k < {p}; ++k) {{ acc += {K}[i * {p} + k] * innov[k]; }}",
            f"    {x}[i] = {x}[i] + acc;",
            "}",
            "/* IKH = I - K H (exact: H selects states) */",
            f"for (i = 0; i < {n * n}; ++i) {{ IKH[i] = {Z}; }}",
            f"for (i = 0; i < {n}; ++i) {{ IKH[i * {n} + i] = {lit(1.0)}; }}",
            f"for (i = 0; i < {n}; ++i) {{",
            *(
                f"    IKH[i * {n} + {ia}] = IKH[i * {n} + {ia}] - {K}[i * {p} + {a}];"
                for a, ia in enumerate(sel)
            ),
            "}",
            "/* T = IKH P */",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    for (j = 0; j < {n}; ++j) {{",
            f"        acc = {Z};",
            f"        for (k = 0; k < {n}; ++k) {{ acc += IKH[i * {n} + k] * {Pm}[k * {n} + j]; }}",
            f"        T[i * {n} + j] = acc;",
            "    }",
            "}",
            "/* KR = K Rv */",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    for (j = 0; j < {p}; ++j) {{",
            f"        acc = {Z};",
            f"        for (k = 0; k < {p}; ++k) {{ acc += {K}[i * {p} + k] * {Rv}[k * {p} + j]; }}",
            f"        KR[i * {p} + j] = acc;",
            "    }",
            "}",
            "/* W = T IKH^T + KR K^T */",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    for (j = 0; j < {n}; ++j) {{",
            f"        acc = {Z};",
            f"        for (k = 0; k < {n}; ++k) {{ acc += T[i * {n} + k] * IKH[j * {n} + k]; }}",
            f"        acc2 = {Z};",
            f"        for (k = 0; k < {p}; ++k) {{ acc2 += KR[i * {p} + k] * {K}[j * {p} + k]; }}",
            f"        W[i * {n} + j] = acc + acc2;",
            "    }",
            "}",
            *symmetrize(Pm, "W", n, unit),
        ]
        if current:
            cbody.append(f"for (i = 0; i < {n}; ++i) {{ xhat[i] = {x}[i]; }}")
        unit.func(
            f"void {P}_{e}correct({P}_state *s, const {S} *y, {S} *xhat)",
            "measurement update with the gain of gain(): x^, P become x^[k|k], P[k|k] (Joseph)",
            [
                f"{S} innov[{p}];",
                f"{S} IKH[{n * n}];",
                f"{S} T[{n * n}];",
                f"{S} KR[{n * p}];",
                f"{S} W[{n * n}];",
                f"{S} acc;",
                f"{S} acc2;",
                "int i;",
                "int j;",
                "int k;",
            ],
            cbody,
        )
        # ---- the variational right-hand side (f(x), A(x) Psi)
        var, new = unit.shared(("ekf_variational", f, jac, n), "ekf_variational")
        if new:
            unit.func(
                f"void {var}(const {S} *z, const {S} *u, {S} *dz)",
                "variational system (x', Psi') = (f(x, u), A(x, u) Psi), z = (x, Psi row-major)",
                [f"{S} A[{n * n}];", f"{S} acc;", "int i;", "int j;", "int k;"],
                [
                    f"{f}(z, u, dz);",
                    f"{jac}(z, u, A);",
                    f"for (i = 0; i < {n}; ++i) {{",
                    f"    for (j = 0; j < {n}; ++j) {{",
                    f"        acc = {Z};",
                    f"        for (k = 0; k < {n}; ++k) {{",
                    f"            acc += A[i * {n} + k] * z[{n} + k * {n} + j];",
                    "        }",
                    f"        dz[{n} + i * {n} + j] = acc;",
                    "    }",
                    "}",
                ],
            )
        abody = [
            "(void)y;",
            f"for (i = 0; i < {m}; ++i) {{ ua[i] = uc[i]; }}",
            "/* z = (x^[k|k], I) */",
            f"for (i = 0; i < {n}; ++i) {{ xk[i] = {x}[i]; }}",
            f"for (i = 0; i < {n * n}; ++i) {{ xk[{n} + i] = {Z}; }}",
            f"for (i = 0; i < {n}; ++i) {{ xk[{n} + i * {n} + i] = {lit(1.0)}; }}",
            *self.integration(unit, var, nz),
            f"for (i = 0; i < {n}; ++i) {{ {x}[i] = xk[i]; }}",
            "/* FP = F P[k|k]; W = FP F^T + Qw */",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    for (j = 0; j < {n}; ++j) {{",
            f"        acc = {Z};",
            f"        for (k = 0; k < {n}; ++k) {{",
            f"            acc += xk[{n} + i * {n} + k] * {Pm}[k * {n} + j];",
            "        }",
            f"        FP[i * {n} + j] = acc;",
            "    }",
            "}",
            f"for (i = 0; i < {n}; ++i) {{",
            f"    for (j = 0; j < {n}; ++j) {{",
            f"        acc = {Z};",
            f"        for (k = 0; k < {n}; ++k) {{",
            f"            acc += FP[i * {n} + k] * xk[{n} + j * {n} + k];",
            "        }",
            f"        W[i * {n} + j] = acc + {Qw}[i * {n} + j];",
            "    }",
            "}",
            *symmetrize(Pm, "W", n, unit),
        ]
        unit.func(
            f"void {P}_{e}advance({P}_state *s, const {S} *y, const {S} *uc)",
            "x^[k+1|k] and F by the variational integration, P[k+1|k] = F P F^T + Qw",
            [
                f"{S} ua[{max(m, 1)}];",
                f"{S} xk[{nz}];",
                f"{S} xt[{nz}];",
                *(f"{S} {k}[{nz}];" for k in ("k1", "k2", "k3", "k4")),
                f"{S} FP[{n * n}];",
                f"{S} W[{n * n}];",
                f"{S} acc;",
                "int i;",
                "int j;",
                "int k;",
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
