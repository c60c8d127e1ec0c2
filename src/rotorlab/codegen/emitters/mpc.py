"""C emitter of the MPC law: the condensed box QP and a bounded-iteration dense solver.

The generated step is a second implementation of :meth:`rotorlab.laws.MPC.step`:

1. target ``(x_r, u_r) = Zy (r - y_eq) + Zd d`` (002 eq. 4.9, unconstrained);
2. QP vectors ``[f; upper; lower] = M_xu (x - x_eq, u_prev) + M_r (x_r, u_r) + c``;
3. ``min 0.5 z^T H z + f^T z`` s.t. ``lower <= z <= upper`` (input bounds only);
4. ``u = u_eq + u_r + z[:m]``; ``u_prev`` and the working set are kept for the next step.

The solver (written out per law, sizes fixed at generation) is an *active-set polish on
top of accelerated projected gradient*:

- first the previous step's working set (warm start) is tried: the reduced KKT system
  ``H_FF z_F = -(f_F + H_FA z_A)`` of the free variables is solved by an LDL^T
  factorization and accepted when the free variables are within their bounds to
  ``primal_tol`` and the multipliers ``g = H z + f`` have the right signs (``g_i >= 0``
  at a lower bound, ``<= 0`` at an upper one) to ``dual_tol (1 + max |f|)``: the same
  termination test as DAQP's (primal_tol, dual_tol), so an accepted point is the exact
  optimum of that working set, as DAQP's answer is;
- otherwise projected gradient steps with constant Nesterov momentum
  ``beta = (sqrt(L) - sqrt(mu)) / (sqrt(L) + sqrt(mu))`` (``L``, ``mu`` the extreme
  eigenvalues of H, step ``1/L``) run from the warm start, and whenever the set of
  clipped variables changes, that set is polished the same way. Projected gradient
  identifies the optimal active set in finitely many steps (strict complementarity),
  after which the polish is exact.
- The iteration cap ``<NAME>_QP_MAXIT`` is ``ceil(sqrt(kappa) (2 ln 1e10 + ln(1 +
  kappa)))`` (``kappa = L / mu``): after that many steps the accelerated-gradient bound
  ``|z_k - z*| <= sqrt((1 - 1/sqrt(kappa))^k (1 + kappa)) |z_0 - z*|`` is below
  1e-10 of the start error. Each iteration costs one ``nz x nz`` product and at most
  one polish (``nz^3 / 6`` flops), so the step's time is bounded. If the cap is reached
  the last projected-gradient iterate (feasible, accurate to the bound above) is used
  and ``s->qp_status = 1``; ``s->qp_iter`` holds the iterations of the step.

Supported: input bounds (``u_min``, ``u_max``, one- or two-sided), any horizon with
``nz = N m <= 100`` (the solver's workspace lives on the stack, ``nz^2`` scalars),
disturbance states, input-rate *weights*. Refused with InvalidOptionError: input-rate
bounds, state/output constraints (general polytope rows), prestabilized designs (their
input bounds are polytope rows too) and target polytope rows. A reference whose
unconstrained target violates the hard bounds (where the Python law solves a small
constrained target QP) is a fault: ``s->fault = 3``, the last valid command is held.

Inside an :class:`~rotorlab.laws.OutputFeedback` (002's wheel pendulum:
``OutputFeedback(MPC, Observer or SteadyStateKalman, x_eq=..., y_eq=...,
applied=Saturation(...))``) the MPC acts on the estimate; its state fields and functions
are prefixed ``c_`` (``s->c_qp_iter``), and a fault-3 step also restores the estimator's
state (the whole step leaves the state unchanged).

The arrays are read from the design's public condensed QP (``design.condensed.M``,
``.c``, ``.H``) with the split of :class:`~rotorlab.laws.MPC` into the part from
``(x, u_prev)`` and the part from the target.
"""

from __future__ import annotations

import math

import numpy as np

from rotorlab.codegen.registry import ControllerEmitter, register_emitter
from rotorlab.codegen.unit import Unit
from rotorlab.errors import InvalidOptionError
from rotorlab.laws import MPC

__all__ = ["MAX_NZ", "MPCEmitter", "check_mpc", "mpc_iteration_cap"]

MAX_NZ = 100


def check_mpc(law: MPC) -> None:
    """Raise InvalidOptionError if the generated solver does not handle ``law``'s QP."""
    d = law.design
    cq = d.condensed
    why = []
    if cq.G.shape[0]:
        why.append(
            f"its condensed QP has {cq.G.shape[0]} general constraint rows (input-rate bounds, "
            "state/output constraints or a prestabilized design)"
        )
    if cq.prestabilized:
        why.append("it is prestabilized (design with prestabilize=False)")
    if d.target.fz.size:
        why.append("its target selection has polytope rows")
    if cq.nz > MAX_NZ:
        why.append(f"it has nz = {cq.nz} > {MAX_NZ} decision variables (shorten the horizon)")
    if why:
        raise InvalidOptionError(
            "the generated MPC solves box-constrained condensed QPs (input bounds only); "
            "this design cannot be generated because " + "; ".join(why) + "."
        )


def mpc_iteration_cap(H: np.ndarray) -> int:
    """Iteration cap of the accelerated projected gradient for the Hessian ``H``.

    ``ceil(sqrt(kappa) (2 ln 1e10 + ln(1 + kappa)))`` with ``kappa = cond(H)``, at least 10:
    enough for the a-priori bound to shrink the start error by 1e10 (module docstring).
    """
    ev = np.linalg.eigvalsh(np.asarray(H, dtype=float))
    kappa = float(ev[-1] / ev[0])
    return max(10, math.ceil(math.sqrt(kappa) * (2.0 * math.log(1e10) + math.log1p(kappa))))


def _finite_rows(v: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(v), v, 0.0)


def _emit(unit: Unit, law: MPC, c: str) -> str:
    """Emit the MPC functions into ``unit`` (names prefixed ``c``); return the step's name."""
    check_mpc(law)
    P, S = unit.P, f"{unit.P}_scalar"
    Z = f"{P.upper()}_ZERO"
    d = law.design
    cq = d.condensed
    n, m, nd, q = d.nstates, d.ninputs, d.nd, len(d.tracked)
    nz = cq.nz
    nt = n + m
    tg = d.target
    x_eq = np.asarray(law.x_eq, dtype=float)
    # the QP vectors [f; upper; lower] = M theta + c, theta = (x - x_r, x_r, u_r, u_prev),
    # as M_xu (x - x_eq, u_prev) + M_r (x_r, u_r) + c (the split of MPC.__post_init__)
    Mq = np.asarray(cq.M, dtype=float)
    c0 = np.asarray(cq.c, dtype=float)
    W = np.hstack([Mq[:, :n], Mq[:, 2 * n + m :]])
    Mr_ = np.hstack([Mq[:, n : 2 * n] - Mq[:, :n], Mq[:, 2 * n : 2 * n + m]])
    tidx = d.sys.output_index(list(d.tracked))
    u_eq = np.asarray(law.u_eq, dtype=float)
    y_eq = d.sys.C[tidx] @ x_eq + d.sys.D[tidx] @ u_eq
    fin = np.isfinite(c0)
    hi_fin, lo_fin = fin[nz : 2 * nz], fin[2 * nz : 3 * nz]
    ev = np.linalg.eigvalsh(cq.H)
    L, mu = float(ev[-1]), float(ev[0])
    beta = (math.sqrt(L) - math.sqrt(mu)) / (math.sqrt(L) + math.sqrt(mu))
    maxit = mpc_iteration_cap(cq.H)
    eps = np.finfo(np.float64 if unit.scalar == "double" else np.float32).eps
    # DAQP's tolerances in double; in float, rounding of the reduced solve is ~ kappa eps
    tol = 1e-9 if law.tol is None else float(law.tol)  # set by MPC.__post_init__
    primal_tol = tol if unit.scalar == "double" else max(tol, 1e-5)
    dual_tol = max(1e-12, 100.0 * float(eps) * (L / mu))

    Zy = unit.param(f"{c}m_Zy", tg.Zy, "target (x_r, u_r) from r - y_eq") if q else ""
    yeq = unit.param(f"{c}m_yeq", y_eq, "y_eq of the tracked outputs") if q else ""
    Zd = unit.param(f"{c}m_Zd", tg.Zd, "target from the disturbance estimate") if nd else ""
    Wp = unit.param(f"{c}m_Mxu", W, "QP vectors from (x, u_prev), rows f, upper, lower")
    Mr = unit.param(f"{c}m_Mr", Mr_, "QP vectors from the target (x_r, u_r)")
    c0p = unit.param(f"{c}m_c0", _finite_rows(c0), "QP vectors constant part c")
    xeq = unit.param(f"{c}m_xeq", x_eq, "x_eq") if np.any(x_eq != 0.0) else ""
    H = unit.param(f"{c}m_H", cq.H, "QP Hessian H (row-major)")
    ueq = unit.param(f"{c}m_ueq", u_eq, "u_eq") if np.any(u_eq != 0.0) else ""
    flags_needed = not (np.all(hi_fin) and np.all(lo_fin))
    hlo = (
        unit.param(f"{c}m_haslo", lo_fin.astype(float), "1 where z has a lower bound")
        if flags_needed
        else ""
    )
    hhi = (
        unit.param(f"{c}m_hashi", hi_fin.astype(float), "1 where z has an upper bound")
        if flags_needed
        else ""
    )
    up = unit.state(f"{c}m_uprev", m, "last command u - u_eq (deviation)")
    zs = unit.state(f"{c}m_z", nz, "last QP solution (warm start)")
    act = unit.state(f"{c}m_act", nz, "last working set: -1 lower, +1 upper, 0 free")
    unit.state(f"{c}qp_iter", 1, "QP iterations of the last step (0: warm start exact)", 0, "int")
    unit.state(f"{c}qp_status", 1, "0 exact KKT point, 1 iteration cap reached", 0, "int")

    def has_lo(i: str) -> str:
        return f"{hlo}[{i}] != {Z} && " if flags_needed else ""

    def has_hi(i: str) -> str:
        return f"{hhi}[{i}] != {Z} && " if flags_needed else ""

    lit = unit.lit
    pol = [
        "nf = 0;",
        f"for (i = 0; i < {nz}; ++i) {{",
        "    if (act[i] < 0) { z[i] = lo[i]; } else if (act[i] > 0) { z[i] = hi[i]; }",
        "    else { fr[nf] = i; nf = nf + 1; }",
        "}",
        "/* reduced system H_FF z_F = -(f_F + H_FA z_A) */",
        "for (ii = 0; ii < nf; ++ii) {",
        "    i = fr[ii];",
        "    acc = -f[i];",
        f"    for (j = 0; j < {nz}; ++j) {{",
        f"        if (act[j] != 0) {{ acc -= {H}[i * {nz} + j] * z[j]; }}",
        "    }",
        "    b[ii] = acc;",
        f"    for (k = 0; k < nf; ++k) {{ Wm[ii * {nz} + k] = {H}[i * {nz} + fr[k]]; }}",
        "}",
        "/* LDL^T in place: unit lower factor below the diagonal, D on it */",
        "for (j = 0; j < nf; ++j) {",
        f"    acc = Wm[j * {nz} + j];",
        "    for (k = 0; k < j; ++k) {",
        f"        acc -= Wm[j * {nz} + k] * Wm[j * {nz} + k] * Wm[k * {nz} + k];",
        "    }",
        f"    if (!(acc > {Z})) {{ return 0; }}",
        f"    Wm[j * {nz} + j] = acc;",
        "    for (i = j + 1; i < nf; ++i) {",
        f"        acc = Wm[i * {nz} + j];",
        "        for (k = 0; k < j; ++k) {",
        f"            acc -= Wm[i * {nz} + k] * Wm[j * {nz} + k] * Wm[k * {nz} + k];",
        "        }",
        f"        Wm[i * {nz} + j] = acc / Wm[j * {nz} + j];",
        "    }",
        "}",
        "for (i = 0; i < nf; ++i) {",
        "    acc = b[i];",
        f"    for (k = 0; k < i; ++k) {{ acc -= Wm[i * {nz} + k] * b[k]; }}",
        "    b[i] = acc;",
        "}",
        f"for (i = 0; i < nf; ++i) {{ b[i] = b[i] / Wm[i * {nz} + i]; }}",
        "for (ii = 0; ii < nf; ++ii) {",
        "    i = nf - 1 - ii;",
        "    acc = b[i];",
        f"    for (k = i + 1; k < nf; ++k) {{ acc -= Wm[k * {nz} + i] * b[k]; }}",
        "    b[i] = acc;",
        "}",
        "/* primal feasibility of the free variables */",
        "for (ii = 0; ii < nf; ++ii) {",
        "    i = fr[ii];",
        "    z[i] = b[ii];",
        f"    if ({has_lo('i')}z[i] < lo[i] - {lit(primal_tol)}) {{ return 0; }}",
        f"    if ({has_hi('i')}z[i] > hi[i] + {lit(primal_tol)}) {{ return 0; }}",
        "}",
        "/* dual feasibility: g = H z + f >= 0 at a lower bound, <= 0 at an upper one */",
        f"fmax = {Z};",
        f"for (i = 0; i < {nz}; ++i) {{",
        "    if (f[i] > fmax) { fmax = f[i]; } else if (-f[i] > fmax) { fmax = -f[i]; }",
        "}",
        f"tol = {lit(dual_tol)} * ({lit(1.0)} + fmax);",
        f"for (i = 0; i < {nz}; ++i) {{",
        "    if (act[i] != 0) {",
        "        acc = f[i];",
        f"        for (j = 0; j < {nz}; ++j) {{ acc += {H}[i * {nz} + j] * z[j]; }}",
        "        if (act[i] < 0 && acc < -tol) { return 0; }",
        "        if (act[i] > 0 && acc > tol) { return 0; }",
        "    }",
        "}",
        "return 1;",
    ]
    unit.func(
        f"int {P}_{c}m_polish(const int *act, const {S} *f, const {S} *lo, const {S} *hi, {S} *z)",
        "exact solution on the working set act (-1 lower, +1 upper, 0 free); 1 if it is a KKT "
        "point to the tolerances, else 0 (z then undefined)",
        [
            f"{S} Wm[{nz * nz}];",
            f"{S} b[{nz}];",
            f"{S} acc;",
            f"{S} fmax;",
            f"{S} tol;",
            f"int fr[{nz}];",
            "int nf;",
            "int i;",
            "int ii;",
            "int j;",
            "int k;",
        ],
        pol,
    )
    qp = [
        f"for (i = 0; i < {nz}; ++i) {{",
        f"    act[i] = {act}[i] < {Z} ? -1 : ({act}[i] > {Z} ? 1 : 0);",
        "}",
        f"s->{c}qp_status = 0;",
        f"if ({P}_{c}m_polish(act, f, lo, hi, z)) {{ s->{c}qp_iter = 0; return; }}",
        "/* accelerated projected gradient from the clipped warm start */",
        f"for (i = 0; i < {nz}; ++i) {{",
        f"    t = {zs}[i];",
        f"    if ({has_lo('i')}t < lo[i]) {{ t = lo[i]; }}",
        f"    if ({has_hi('i')}t > hi[i]) {{ t = hi[i]; }}",
        "    z[i] = t;",
        "    yk[i] = t;",
        "}",
        f"for (it = 1; it <= {maxit}; ++it) {{  /* the iteration cap */",
        "    changed = 0;",
        f"    for (i = 0; i < {nz}; ++i) {{",
        "        acc = f[i];",
        f"        for (j = 0; j < {nz}; ++j) {{ acc += {H}[i * {nz} + j] * yk[j]; }}",
        f"        t = yk[i] - {lit(1.0 / L)} * acc;",
        "        a = 0;",
        f"        if ({has_lo('i')}t <= lo[i]) {{ t = lo[i]; a = -1; }}",
        f"        else if ({has_hi('i')}t >= hi[i]) {{ t = hi[i]; a = 1; }}",
        "        zn[i] = t;",
        "        if (a != act[i]) { act[i] = a; changed = 1; }",
        "    }",
        f"    for (i = 0; i < {nz}; ++i) {{",
        f"        yk[i] = zn[i] + {lit(beta)} * (zn[i] - z[i]);",
        "        z[i] = zn[i];",
        "    }",
        f"    if (changed && {P}_{c}m_polish(act, f, lo, hi, zn)) {{",
        f"        for (i = 0; i < {nz}; ++i) {{ z[i] = zn[i]; }}",
        f"        s->{c}qp_iter = it;",
        "        return;",
        "    }",
        "}",
        "/* cap reached: the last projected-gradient iterate (feasible) */",
        f"s->{c}qp_iter = {maxit};",
        f"s->{c}qp_status = 1;",
    ]
    unit.func(
        f"void {P}_{c}m_qp({P}_state *s, const {S} *f, const {S} *lo, const {S} *hi, "
        f"{S} *z, int *act)",
        "box QP min 0.5 z'Hz + f'z, lo <= z <= hi: warm working set, then accelerated "
        "projected gradient with a polish whenever the clipped set changes",
        [
            f"{S} yk[{nz}];",
            f"{S} zn[{nz}];",
            f"{S} acc;",
            f"{S} t;",
            "int it;",
            "int i;",
            "int j;",
            "int a;",
            "int changed;",
        ],
        qp,
    )
    tcheck = []
    for i in range(nt):
        if np.isfinite(tg.lo[i]):
            tcheck.append(f"if (zt[{i}] < {lit(tg.lo[i] - 1e-9)}) {{ return 1; }}")
        if np.isfinite(tg.hi[i]):
            tcheck.append(f"if (zt[{i}] > {lit(tg.hi[i] + 1e-9)}) {{ return 1; }}")
    if q:
        body = [
            "/* target (x_r, u_r) = Zy (r - y_eq) + Zd d */",
            f"for (i = 0; i < {q}; ++i) {{ rd[i] = r[i] - {yeq}[i]; }}",
            unit.mv("=", "zt", Zy, "rd", nt, q),
        ]
    else:
        body = ["(void)r;", f"for (i = 0; i < {nt}; ++i) {{ zt[i] = {Z}; }}"]
    if nd:
        body.append(unit.mv("+", "zt", Zd, "x + " + str(n), nt, nd))
    body += ["/* a target outside the hard bounds needs the constrained target QP */", *tcheck]
    body += [
        "/* QP vectors [f; upper; lower] = M_xu (x - x_eq, u_prev) + M_r (x_r, u_r) + c */",
        "/* (x_eq first: M_xu x and M_xu x_eq are large and nearly cancel) */",
        f"for (i = 0; i < {n}; ++i) {{ w[i] = x[i]" + (f" - {xeq}[i]; }}" if xeq else "; }"),
        f"for (i = 0; i < {m}; ++i) {{ w[{n} + i] = {up}[i]; }}",
        unit.mv("=", "v", Wp, "w", 3 * nz, n + m),
        unit.mv("+", "v", Mr, "zt", 3 * nz, nt),
        f"for (i = 0; i < {3 * nz}; ++i) {{ v[i] = v[i] + {c0p}[i]; }}",
        f"{P}_{c}m_qp(s, v, v + {2 * nz}, v + {nz}, z, act);",
        f"for (i = 0; i < {nz}; ++i) {{ {zs}[i] = z[i]; {act}[i] = ({S})act[i]; }}",
        f"for (i = 0; i < {m}; ++i) {{",
        f"    {up}[i] = z[i] + zt[{n} + i];",
        f"    u[i] = {up}[i]" + (f" + {ueq}[i];" if ueq else ";"),
        "}",
        "return 0;",
    ]
    unit.func(
        f"int {P}_{c}m_step({P}_state *s, const {S} *x, const {S} *r, {S} *u)",
        "MPC step: target, QP vectors, box QP, u = u_eq + u_r + z[0..m); 1 (state "
        "untouched) if the unconstrained target violates the hard bounds",
        [
            f"{S} rd[{max(q, 1)}];",
            f"{S} zt[{nt}];",
            f"{S} w[{n + m}];",
            f"{S} v[{3 * nz}];",
            f"{S} z[{nz}];",
            f"int act[{nz}];",
            "int i;",
        ],
        body,
    )
    return f"{P}_{c}m_step"


@register_emitter(MPC)
class MPCEmitter(ControllerEmitter):
    """The condensed box QP and its bounded-iteration solver (module docstring)."""

    law: MPC
    fault_code = 3  # the unconstrained target violates the hard bounds
    top_prefix = ""  # on its own: s->m_z, s->qp_iter, ...; in an OutputFeedback s->c_m_z, ...

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        """Names of the state (estimate), the tracked references and the commands."""
        d = self.law.design
        return list(d.augmented.states), [f"{t} reference" for t in d.tracked], list(d.sys.inputs)

    def safe_output(self) -> np.ndarray:
        """``u_eq`` plus the zero move clipped to the input bounds."""
        d = self.law.design
        return np.asarray(self.law.u_eq, dtype=float) + np.clip(
            np.zeros(d.ninputs), d.u_min, d.u_max
        )

    def describe(self) -> str:
        return f"MPC (condensed box QP, horizon {self.law.design.horizon})"

    def controller(self, unit: Unit, c: str, measured: bool) -> str:
        if measured:
            raise InvalidOptionError("MPC has no integrators of measured outputs.")
        step = _emit(unit, self.law, c)
        return "if (" + step + "(s, {x}, {r}, {u})) {{ {fail} }}"
