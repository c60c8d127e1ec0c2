"""Equations of motion from a Lagrangian, derived with sympy and lambdified to NumPy.

For generalized coordinates q(t), kinetic energy T(q, q_dot), potential V(q),
generalized forces Q(q, q_dot, u) and a Rayleigh dissipation function D(q, q_dot),
Lagrange's equations

    d/dt dL/dq_dot - dL/dq = Q - dD/dq_dot,     L = T - V

are expanded into ``M(q, q_dot) q_ddot = rhs(q, q_dot, u)`` with

    M_ij  = d^2 L / dq_dot_i dq_dot_j
    rhs_i = Q_i - dD/dq_dot_i + dL/dq_i - sum_j (d^2 L / dq_dot_i dq_j) q_dot_j

and turned into a model with state ``x = (q, q_dot)``, ``x' = (q_dot, M^-1 rhs)``, output
``y = q``. Its Jacobians are exact (sympy-derived, lambdified):
``d q_ddot / dz = M^-1 (d rhs/dz - (dM/dz) q_ddot)``.

sympy is imported only when :func:`lagrangian_model` is called.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError, InvalidOptionError, ParameterError
from rotorlab.models.base import Model, Params, batch_array, param

__all__ = ["LagrangianModel", "lagrangian_model"]


def lagrangian_model(
    T: Any,
    V: Any,
    q: Sequence[Any],
    *,
    forces: Sequence[Any] | None = None,
    dissipation: Any = 0,
    inputs: Sequence[Any] = (),
    params: Mapping[Any, float] | Params | None = None,
    input_bounds: tuple[ArrayLike, ArrayLike] | None = None,
    name: str = "LagrangianModel",
) -> LagrangianModel:
    """Derive a model from kinetic and potential energy with sympy.

    Parameters
    ----------
    T, V : sympy expressions
        Kinetic energy T(q, q_dot) and potential energy V(q), in terms of the
        coordinates ``q`` (functions of time) and their time derivatives.
    q : sequence of sympy functions of t
        Generalized coordinates, e.g. ``sympy.physics.mechanics.dynamicsymbols("a b")``
        or ``sympy.Function("a")(t)``. The state names are ``q_i`` then ``q_i + "_dot"``.
    forces : sequence of sympy expressions, optional
        Generalized force on each coordinate (length ``len(q)``), in terms of ``q``,
        ``q_dot``, the ``inputs`` and parameters. Zero when omitted.
    dissipation : sympy expression
        Rayleigh dissipation function D(q, q_dot); its ``-dD/dq_dot`` is added to the
        forces (e.g. ``(c1 a_dot^2 + c2 b_dot^2) / 2`` gives viscous damping).
    inputs : sequence of sympy Symbols
        The input symbols (in input order) appearing in ``forces``.
    params : mapping symbol-or-name -> float, or a Params instance
        A value for every other symbol. A mapping must not carry unused keys; a
        Params instance may (its unused fields, e.g. input limits, are ignored).
    input_bounds : (lower, upper), optional
        Input bounds; unbounded when omitted.
    name : str
        The model's name (used in reports).

    Returns
    -------
    LagrangianModel
        A :class:`~rotorlab.models.Model` usable by ``trim`` and ``linearize``
        (``method="exact"`` uses its analytic :meth:`LagrangianModel.jacobians`).
    """
    import sympy as sp

    q = list(q)
    if not q:
        raise InvalidOptionError("lagrangian_model needs at least one generalized coordinate.")
    t = _time_symbol(sp, q)
    nq = len(q)
    qd = [qi.diff(t) for qi in q]
    qnames = [_coord_name(qi) for qi in q]
    Qs = [sp.Symbol(nm, real=True) for nm in qnames]
    QDs = [sp.Symbol(nm + "_dot", real=True) for nm in qnames]
    to_plain_d = dict(zip(qd, QDs, strict=True))
    to_plain_q = dict(zip(q, Qs, strict=True))

    def plain(expr: Any) -> Any:
        e = sp.sympify(expr)
        e = e.subs(to_plain_d).subs(to_plain_q)
        if e.has(t):
            raise InvalidOptionError(
                f"expression {e} still depends on time after substituting q and q_dot "
                "(second derivatives or explicit time are not supported)."
            )
        return e

    forces_l = [0] * nq if forces is None else list(forces)
    if len(forces_l) != nq:
        raise DimensionError(
            f"forces must have one entry per coordinate ({nq}), got {len(forces_l)}."
        )
    U = list(inputs)
    for s in U:
        if not isinstance(s, sp.Symbol):
            raise InvalidOptionError(f"inputs must be sympy Symbols, got {s!r}.")
    Lg = plain(T) - plain(V)
    Dd = plain(dissipation)
    Qf = [plain(fi) for fi in forces_l]

    dL_dqd = [sp.diff(Lg, v) for v in QDs]
    M = sp.Matrix(nq, nq, lambda i, j: sp.diff(dL_dqd[i], QDs[j]))
    rhs = sp.Matrix(
        [
            Qf[i]
            - sp.diff(Dd, QDs[i])
            + sp.diff(Lg, Qs[i])
            - sum(sp.diff(dL_dqd[i], Qs[j]) * QDs[j] for j in range(nq))
            for i in range(nq)
        ]
    )

    # parameters: every remaining symbol needs a value
    known = set(Qs) | set(QDs) | set(U)
    free = sorted((M.free_symbols | rhs.free_symbols) - known, key=lambda s: s.name)
    values = _param_values(params, free)
    ptype = _params_type(name, free, values)

    z = [*Qs, *QDs, *U]
    P = list(free)
    args = [*z, *P]
    drhs = rhs.jacobian(z)  # nq x (2 nq + m)
    dM = [sp.diff(M, v) for v in z[: 2 * nq]]  # d M / d q_k, d M / d q_dot_k

    def lam(expr: Any) -> Callable[..., Any]:
        return sp.lambdify(args, expr, modules="numpy", cse=True)

    # nested lists, not Matrix: entries may be scalars or batch arrays
    funcs = {
        "M": lam(M.tolist()),
        "rhs": lam(rhs.tolist()),
        "drhs": lam(drhs.tolist()),
        "dM": lam(sp.Matrix.hstack(*dM).tolist()),
    }
    return LagrangianModel(
        name=name,
        coordinates=tuple(qnames),
        input_names=tuple(s.name for s in U),
        params=ptype(**values),
        funcs=funcs,
        input_bounds=input_bounds,
        symbolic={"M": M, "rhs": rhs, "L": Lg, "D": Dd, "q": Qs, "q_dot": QDs, "u": U, "p": P},
    )


class LagrangianModel(Model):
    """A model derived by :func:`lagrangian_model`; see there.

    States ``(q..., q_dot...)``, inputs as given, outputs the coordinates ``q``, no
    disturbances. ``f``, ``h`` and :meth:`jacobians` are vectorized over leading
    dimensions and complex-safe. ``symbolic`` holds the sympy ``M``, ``rhs``, ``L``,
    ``D`` and the symbols.
    """

    params_type: ClassVar[type[Params]] = Params

    def __init__(
        self,
        *,
        name: str,
        coordinates: tuple[str, ...],
        input_names: tuple[str, ...],
        params: Params,
        funcs: dict[str, Any],
        input_bounds: tuple[ArrayLike, ArrayLike] | None,
        symbolic: dict[str, Any],
    ) -> None:
        self.name = name
        self.coordinates = coordinates
        self.states = coordinates + tuple(c + "_dot" for c in coordinates)  # type: ignore[misc]
        self.inputs = input_names  # type: ignore[misc]
        self.outputs = coordinates  # type: ignore[misc]
        self.disturbances = ()  # type: ignore[misc]
        self.params_type = type(params)  # type: ignore[misc]
        self.params = params
        self.symbolic = symbolic
        self._funcs = funcs
        m = len(input_names)
        if input_bounds is None:
            self._bounds = (np.full(m, -np.inf), np.full(m, np.inf))
        else:
            lo = np.broadcast_to(np.asarray(input_bounds[0], dtype=float), (m,)).copy()
            hi = np.broadcast_to(np.asarray(input_bounds[1], dtype=float), (m,)).copy()
            if np.any(lo > hi):
                raise ParameterError(f"input_bounds lower {lo} exceeds upper {hi}.")
            self._bounds = (lo, hi)

    @property
    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` input bounds, shape (m,) each (copies; -inf/inf when unbounded)."""
        return self._bounds[0].copy(), self._bounds[1].copy()

    # ------------------------------------------------------------------ evaluation
    def _args(
        self, x: ArrayLike, u: ArrayLike, p: Params | None
    ) -> tuple[list[Any], tuple[int, ...], np.ndarray]:
        """Lambdify arguments (x columns, u columns, parameter values), batch shape, x."""
        prm = self.resolve_params(p)
        n, m = len(self.states), len(self.inputs)
        xa = batch_array("x", x, n)
        ua = batch_array("u", u, m)
        shape = np.broadcast_shapes(xa.shape[:-1], ua.shape[:-1])
        cols = [xa[..., i] for i in range(n)] + [ua[..., j] for j in range(m)]
        vals = [getattr(prm, f.name) for f in dataclasses.fields(prm)]
        return [*cols, *vals], shape, xa

    def _eval(self, key: str, args: list[Any], shape: tuple[int, ...]) -> np.ndarray:
        out = self._funcs[key](*args)
        return _matrix(out, shape)

    def f(
        self,
        x: ArrayLike,
        u: ArrayLike,
        d: ArrayLike | None = None,
        p: Params | None = None,
    ) -> np.ndarray:
        """``(q_dot, M^-1 rhs)``, shape ``broadcast(x[..., 0], u[..., 0]) + (2 nq,)``."""
        self.check_no_disturbance(d)
        args, shape, xa = self._args(x, u, p)
        nq = len(self.coordinates)
        M = self._eval("M", args, shape)
        rhs = self._eval("rhs", args, shape)
        qdd = np.linalg.solve(M, rhs)[..., 0]
        qdot = np.broadcast_to(xa[..., nq:], (*shape, nq))
        return np.concatenate(np.broadcast_arrays(qdot, qdd), axis=-1)

    def h(self, x: ArrayLike, u: ArrayLike, p: Params | None = None) -> np.ndarray:
        """The coordinates q, shape ``x.shape[:-1] + (nq,)``."""
        self.resolve_params(p)
        xa = batch_array("x", x, len(self.states))
        batch_array("u", u, len(self.inputs))
        return xa[..., : len(self.coordinates)].copy()

    def mass_matrix(self, x: ArrayLike, p: Params | None = None) -> np.ndarray:
        """M(q, q_dot), shape ``x.shape[:-1] + (nq, nq)``."""
        args, shape, _ = self._args(x, np.zeros(len(self.inputs)), p)
        return self._eval("M", args, shape)

    def jacobians(
        self,
        x: ArrayLike,
        u: ArrayLike,
        d: ArrayLike | None = None,
        p: Params | None = None,
    ) -> dict[str, np.ndarray]:
        """Exact A = df/dx, B = df/du, C = dh/dx, D = dh/du (and an empty B_d).

        Shapes ``batch + (n, n)``, ``batch + (n, m)``, ``(nq, n)``, ``(nq, m)``.
        """
        self.check_no_disturbance(d)
        args, shape, _ = self._args(x, u, p)
        nq = len(self.coordinates)
        n, m = 2 * nq, len(self.inputs)
        M = self._eval("M", args, shape)
        rhs = self._eval("rhs", args, shape)[..., 0]
        qdd = np.linalg.solve(M, rhs[..., None])[..., 0]
        drhs = self._eval("drhs", args, shape)  # (..., nq, n + m)
        corr = np.zeros_like(drhs, dtype=np.result_type(drhs, qdd))
        dM = self._eval("dM", args, shape).reshape((*shape, nq, n, nq))
        # (dM/dz_k) qdd for the state columns k (M does not depend on u)
        corr[..., :n] = np.einsum("...ikj,...j->...ik", dM, qdd)
        dqdd = np.linalg.solve(M, drhs - corr)
        A = np.zeros((*shape, n, n), dtype=dqdd.dtype)
        A[..., :nq, nq:] = np.eye(nq)
        A[..., nq:, :] = dqdd[..., :n]
        B = np.zeros((*shape, n, m), dtype=dqdd.dtype)
        B[..., nq:, :] = dqdd[..., n:]
        C = np.hstack([np.eye(nq), np.zeros((nq, nq))])
        return {"A": A, "B": B, "C": C, "D": np.zeros((nq, m)), "B_d": np.zeros((*shape, n, 0))}

    def __repr__(self) -> str:
        return f"{self.name}(states={list(self.states)}, inputs={list(self.inputs)})"


# ---------------------------------------------------------------------------- helpers
def _time_symbol(sp: Any, q: list[Any]) -> Any:
    from sympy.core.function import AppliedUndef

    ts = set()
    for qi in q:
        if not (isinstance(qi, AppliedUndef) and len(qi.args) == 1 and qi.args[0].is_Symbol):
            raise InvalidOptionError(
                f"generalized coordinates must be functions of time such as "
                f"dynamicsymbols('alpha') or Function('alpha')(t), got {qi!r}."
            )
        ts.add(qi.args[0])
    if len(ts) != 1:
        raise InvalidOptionError(f"all coordinates must depend on the same time symbol, got {ts}.")
    return ts.pop()


def _coord_name(qi: Any) -> str:
    nm = str(qi.func)
    if not nm.isidentifier():
        raise InvalidOptionError(f"coordinate name {nm!r} is not a valid identifier.")
    return nm


def _param_values(params: Mapping[Any, float] | Params | None, free: list[Any]) -> dict[str, float]:
    names = [s.name for s in free]
    if params is None:
        given: dict[str, Any] = {}
        strict = True
    elif isinstance(params, Params):
        given = params.to_dict()
        strict = False
    elif isinstance(params, Mapping):
        given = {str(getattr(k, "name", k)): v for k, v in params.items()}
        strict = True
    else:
        raise ParameterError(
            f"params must be a mapping symbol -> value or a Params instance, got "
            f"{type(params).__name__}."
        )
    missing = [nm for nm in names if nm not in given]
    if missing:
        raise ParameterError(
            f"no value for the symbol(s) {missing}; give them in params (or list input "
            "symbols in inputs=)."
        )
    unused = sorted(set(given) - set(names))
    if strict and unused:
        raise ParameterError(
            f"params {unused} do not appear in T, V, forces or dissipation; remove them "
            "(or check their spelling)."
        )
    out = {}
    for nm in names:
        v = given[nm]
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise ParameterError(f"parameter {nm} must be a number, got {type(v).__name__} {v!r}.")
        out[nm] = float(v)
    return out


def _params_type(name: str, free: list[Any], values: dict[str, float]) -> type[Params]:
    fields = []
    for s in free:
        if not s.name.isidentifier():
            raise ParameterError(f"parameter symbol {s.name!r} is not a valid identifier.")
        fields.append((s.name, float, param(values[s.name], unit="SI", source=f"given to {name}")))
    cls = dataclasses.make_dataclass(f"{name}Params", fields, bases=(Params,), frozen=True)
    return cls


def _matrix(out: Any, shape: tuple[int, ...]) -> np.ndarray:
    """A lambdified sympy Matrix (nested lists of scalars/arrays) -> array batch + (r, c)."""
    rows = [list(r) for r in out]
    nr, nc = len(rows), len(rows[0]) if rows else 0
    flat = [np.asarray(v) for r in rows for v in r]
    dtype = np.result_type(float, *flat) if flat else float
    res = np.empty((*shape, nr, nc), dtype=dtype)
    for k, v in enumerate(flat):
        res[..., k // nc, k % nc] = v
    return res
