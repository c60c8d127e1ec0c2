"""The runtime MPC law: ``init() -> s``, ``step(s, x, r) -> (u, s')``.

Per step (everything else is precomputed by :func:`rotorlab.design.mpc`):

1. target (x_r, u_r) from the reference ``r`` (and the disturbance estimate), recomputed
   only when ``r`` changes or a disturbance is estimated (002 eq. 4.9; a small QP only
   when the unconstrained target violates the hard bounds);
2. the QP vectors ``[f; upper; lower] = M theta + c`` with
   ``theta = (x - x_r, x_r, u_r, u_prev)``, evaluated as ``M_xu (x, u_prev) + c_r``
   where ``c_r`` (held in the state) changes only with the target: one concatenation
   and one matrix-vector product per step;
3. the solve, warm-started from the previous step's working set (held in the state);
   the variables at active simple bounds are then set to those bounds exactly (DAQP's
   answer carries a few ulps of rounding there);
4. if the QP is infeasible: the soft-constrained QP; if that fails too, the saturated
   terminal LQR ``u = sat(u_r - K (x - x_r))``. ``state.info.fallback`` says which.

Signs and offsets: the design works in the model's (deviation) variables; the law
subtracts ``x_eq`` from the state, ``y_eq`` from the reference and adds ``u_eq`` to the
command, so ``u = u_eq + u_dev``. The input is the state (estimate) of
:attr:`MPCDesign.augmented`: with a disturbance model, ``(x, d)`` from a
bias-augmented Kalman filter (compose with :class:`~rotorlab.laws.OutputFeedback`).

Unlike the matrix laws, ``step`` takes one sample (no batch dimensions): each sample is
its own QP.

:meth:`MPC.compiled_kernel` gives the compiled loop (:mod:`rotorlab.sim.compiled`) this
step in numba (:mod:`rotorlab.laws.qp_kernels`: DAQP's dual active-set algorithm, every
branch above), for ``solver="daqp"``; its commands equal this law's to the solver's
tolerance (rounding, ~1e-13, when both end on the same working set).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import real_array
from rotorlab.design.mpc import CondensedQP, MPCDesign, SparseQP
from rotorlab.errors import ArgumentTypeError, DimensionError, InvalidOptionError, NonFiniteError
from rotorlab.laws.base import finite_number, ro, vec_or_default
from rotorlab.laws.qp_solvers import QP_INFINITY, DAQPSolver, OSQPSolver

__all__ = ["MPC", "SOLVERS", "MPCInfo", "MPCState"]

SOLVERS = ("daqp", "osqp", "osqp-sparse")
FALLBACKS = ("none", "soft", "lqr", "non-finite")


class MPCInfo(NamedTuple):
    """What one MPC step did.

    Attributes
    ----------
    status : str
        Solver status of the QP whose answer was applied (``"optimal"``, ``"solved"``,
        ...), or of the last failed one when ``fallback == "lqr"``.
    iterations : int
        Solver iterations (summed over the QPs tried).
    solve_time : float
        Solver-reported solve time in seconds (summed over the QPs tried).
    fallback : {"none", "soft", "lqr", "non-finite"}
        ``"soft"``: the hard QP was infeasible and the soft one was applied;
        ``"lqr"``: the saturated terminal LQR was applied; ``"non-finite"``: the input
        ``x`` or ``r`` held NaN, inf or a magnitude of 1e30 or more (which the solvers
        read as infinite): no QP was solved and the command is NaN (status
        ``"non-finite input"``).
    lam : ndarray
        Multipliers of the applied QP (empty when ``fallback`` is ``"lqr"`` or
        ``"non-finite"``).
    names : tuple of str
        Constraint labels matching ``lam`` (from the design's condensed QP).
    z : ndarray
        The applied QP's solution: its first ``N m`` entries are the decision moves V
        (``u_k - u_r``, or ``v_k`` when the condensed QP is prestabilized: use
        ``design.condensed.input_plan(z, x - x_r)``), in the sparse form followed by the
        planned ``x_k - x_r``; then the slacks. Empty when ``fallback`` is ``"lqr"`` or
        ``"non-finite"``.
    """

    status: str
    iterations: int
    solve_time: float
    fallback: str
    lam: np.ndarray
    names: tuple[str, ...]
    z: np.ndarray

    @property
    def active(self) -> tuple[str, ...]:
        """Labels of the active constraints (non-zero multipliers)."""
        idx = np.flatnonzero(np.abs(self.lam) > 1e-9)
        return tuple(self.names[i] for i in idx if i < len(self.names))


class MPCState(NamedTuple):
    """State of :class:`MPC`.

    ``u_prev`` (m,) last command (deviation), ``lam`` the warm start (multipliers of the
    last hard QP, or None), ``r`` the bytes of the reference the target was computed for
    (None with a disturbance model, whose target moves with the estimate), ``x_ref`` and
    ``u_ref`` the target, ``info`` the last step's :class:`MPCInfo`, ``offset`` the
    target's constant part of the QP vectors (None until the first step).
    """

    u_prev: np.ndarray
    lam: np.ndarray | None
    r: bytes | None
    x_ref: np.ndarray
    u_ref: np.ndarray
    info: MPCInfo | None
    offset: np.ndarray | None = None


def _at_bounds(
    z: np.ndarray, lam: np.ndarray, upper: np.ndarray, lower: np.ndarray, m: int
) -> None:
    """Set DAQP's first ``m`` entries of ``z`` (the applied move) exactly to their active
    simple bounds, in place (``z`` is DAQP's fresh solution array).

    DAQP computes z from the multipliers, so a variable at an active bound carries a few
    ulps of rounding either side of it; a command exactly at |u| = 1 would otherwise
    reach a plant clipping at the same bound as 1 + 4e-16, a saturation onset that
    depends on rounding. Setting the active bounds exactly changes z by rounding only,
    and the compiled solver (:func:`rotorlab.laws.qp_kernels.qp_solve`) does the same,
    so both agree on such onsets. The first constraints are the simple bounds, the first
    ``m`` variables the applied move; the later moves (a plan, never applied) keep
    DAQP's rounding: snapping them cost 7 µs a step.
    """
    for i in range(m):
        li = lam[i]
        if li > 0.0:
            z[i] = upper[i]
        elif li < 0.0:
            z[i] = lower[i]


_F64 = np.dtype(np.float64)


def _in_range(a: np.ndarray) -> bool:
    """Every entry finite and below :data:`QP_INFINITY` in magnitude (True if empty).

    On the list of a short vector: Python's min, max and sum cost about 1 µs where two
    NumPy reductions of a small array cost 3 µs. A NaN passes min and max (it compares
    False) but makes the sum NaN; an inf fails min or max.
    """
    t = a.tolist()
    if not t:
        return True
    total = sum(t)
    return -QP_INFINITY < min(t) and max(t) < QP_INFINITY and total == total


def _sample(name: str, value: Any, size: int) -> np.ndarray:
    """One sample as a float vector of ``size`` entries (RotorlabError otherwise).

    The common case (a float64 vector of the right size) costs one type and shape test.
    """
    if type(value) is np.ndarray and value.dtype is _F64 and value.shape == (size,):
        return value
    a = real_array(name, value)
    if a.shape != (size,):
        extra = (
            "; the MPC solves one QP per sample: step each run of a batch on its own, or "
            "simulate the batch with the compiled loop (simulate(..., fast=True))"
            if a.ndim > 1
            else ""
        )
        raise DimensionError(
            f"MPC.step: {name} must be one sample of {size} entries (shape ({size},)), got "
            f"shape {a.shape}{extra}."
        )
    return a


@dataclass(frozen=True, eq=False)
class MPC:
    """Linear MPC law for a :class:`~rotorlab.design.MPCDesign`.

    Parameters
    ----------
    design : MPCDesign
    solver : {"daqp", "osqp", "osqp-sparse"}
        DAQP on the dense condensed QP (default, fastest for short and medium horizons),
        OSQP on the condensed QP, or OSQP on the sparse QP. The soft fallback always uses
        DAQP on the condensed soft QP.
    x_eq, u_eq : array_like, optional
        Operating point the design's deviation model is about (default zeros);
        ``y_eq = C x_eq + D u_eq`` is subtracted from the reference.
    tol : float, optional
        Solver tolerance: DAQP's primal tolerance (default 1e-9) or OSQP's eps_abs and
        eps_rel (default 1e-6; ADMM needs many more iterations for tighter ones).

    The workspaces of the solvers are caches: a step's answer depends only on its
    state and inputs (see :mod:`rotorlab.laws.qp_solvers`).
    """

    design: MPCDesign
    solver: str = "daqp"
    x_eq: ArrayLike | None = None
    u_eq: ArrayLike | None = None
    tol: float | None = None
    _qp: Any = field(init=False, repr=False)
    _soft: Any = field(init=False, repr=False)
    _M: np.ndarray = field(init=False, repr=False)
    _c: np.ndarray = field(init=False, repr=False)
    _Ms: Any = field(init=False, repr=False)
    _cs: Any = field(init=False, repr=False)
    _cuts: tuple[int, int, int] = field(init=False, repr=False)
    _cuts_soft: tuple[int, int, int] = field(init=False, repr=False)
    _y_eq: np.ndarray = field(init=False, repr=False)
    _theta: int = field(init=False, repr=False)
    _Mxu: np.ndarray = field(init=False, repr=False)
    _Mr: np.ndarray = field(init=False, repr=False)
    _has_u_eq: bool = field(init=False, repr=False)
    _Tu0: np.ndarray | None = field(init=False, repr=False)
    _names: tuple[str, ...] = field(init=False, repr=False)
    _n: int = field(init=False, repr=False)
    _m: int = field(init=False, repr=False)
    _nin: int = field(init=False, repr=False)
    _q: int = field(init=False, repr=False)
    _nd: int = field(init=False, repr=False)
    _skip: int = field(init=False, repr=False)
    _kernel_data: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        d = self.design
        if not isinstance(d, MPCDesign):
            raise ArgumentTypeError(
                f"MPC needs an MPCDesign, got {type(d).__name__}; build one with "
                "rotorlab.design.mpc(sys, Q, R, horizon, ...)."
            )
        if not isinstance(self.solver, str) or self.solver not in SOLVERS:
            raise InvalidOptionError(f"solver must be one of {SOLVERS}, got {self.solver!r}.")
        n, m = d.nstates, d.ninputs
        x_eq = vec_or_default("x_eq", self.x_eq, n)
        u_eq = vec_or_default("u_eq", self.u_eq, m)
        tidx = d.sys.output_index(list(d.tracked))
        y_eq = d.sys.C[tidx] @ x_eq + d.sys.D[tidx] @ u_eq
        cq = d.condensed
        set_ = object.__setattr__
        if self.tol is None:
            tol = 1e-9 if self.solver == "daqp" else 1e-6
        else:
            tol = finite_number("tol", self.tol)
        if not tol > 0:
            raise InvalidOptionError(f"tol must be a positive number, got {self.tol!r}.")
        set_(self, "tol", tol)
        set_(self, "x_eq", x_eq)
        set_(self, "u_eq", u_eq)
        set_(self, "_y_eq", ro(y_eq))
        qp: CondensedQP | SparseQP
        if self.solver == "osqp-sparse":
            qp = d.sparse
            nz, nc = qp.P.shape[0], qp.A.shape[0]
            _f0, up0, lo0 = qp.data(np.zeros(2 * n + 2 * m))
            set_(self, "_qp", OSQPSolver(qp.P, qp.A, up0, lo0, eps_abs=tol, eps_rel=tol))
        else:
            nz, nc = cq.nz, cq.nz + cq.G.shape[0]
            _f0, up0, lo0 = cq.data(np.zeros(2 * n + 2 * m))
            if self.solver == "daqp":
                set_(self, "_qp", DAQPSolver(cq.H, cq.G, up0, lo0, primal_tol=tol))
            else:
                import scipy.sparse as sp

                A = sp.vstack([sp.eye(nz), sp.csr_matrix(cq.G)], format="csc")
                set_(self, "_qp", OSQPSolver(cq.H, A, up0, lo0, eps_abs=tol, eps_rel=tol))
            qp = cq
        set_(self, "_M", np.ascontiguousarray(qp.M))
        set_(self, "_c", np.ascontiguousarray(qp.c))
        set_(self, "_cuts", (nz, nz + nc, nz + 2 * nc))
        cs = d.condensed_soft
        if cs is not None:
            _fs, us, ls = cs.data(np.zeros(2 * n + 2 * m))
            set_(self, "_soft", DAQPSolver(cs.H, cs.G, us, ls, primal_tol=tol))
            set_(self, "_Ms", np.ascontiguousarray(cs.M))
            set_(self, "_cs", np.ascontiguousarray(cs.c))
            ncs = cs.nz + cs.G.shape[0]
            set_(self, "_cuts_soft", (cs.nz, cs.nz + ncs, cs.nz + 2 * ncs))
        else:
            set_(self, "_soft", None)
            set_(self, "_Ms", None)
            set_(self, "_cs", None)
            set_(self, "_cuts_soft", (0, 0, 0))
        set_(self, "_theta", 2 * n + 2 * m)
        # M theta = M_dx (x - x_eq - x_r) + M_xr x_r + M_ur u_r + M_up u_prev
        #         = [M_dx, 0_d, M_up] (x, u_prev) + c_r, c_r from the target (and x_eq)
        Mq = self._M
        nd = d.nd
        Mxu = np.hstack([Mq[:, :n], np.zeros((Mq.shape[0], nd)), Mq[:, 2 * n + m :]])
        Mr = np.hstack([Mq[:, n : 2 * n] - Mq[:, :n], Mq[:, 2 * n : 2 * n + m]])
        set_(self, "_Mxu", ro(Mxu))
        set_(self, "_Mr", ro(Mr))
        set_(self, "_has_u_eq", bool(np.any(u_eq != 0.0)))
        pre = self.solver != "osqp-sparse" and cq.prestabilized
        set_(self, "_Tu0", ro(cq.Tu[:m]) if pre else None)  # first move: u_0 = u_r + v_0 + Tu0 dx0
        names = cq.names
        if self.solver == "osqp-sparse":
            dyn = tuple(f"dynamics {i} k={k + 1}" for k in range(d.horizon) for i in range(n))
            names = dyn + names
        set_(self, "_names", cq.names)
        set_(self, "_skip", len(names) - len(cq.names))  # dynamics rows of the sparse form
        set_(self, "_n", n)
        set_(self, "_m", m)
        set_(self, "_nin", n + d.nd)
        set_(self, "_q", len(d.tracked))
        set_(self, "_nd", d.nd)
        set_(self, "_kernel_data", None)  # compiled_kernel's data, built on first use

    # ------------------------------------------------------------------ protocol
    @property
    def nin(self) -> int:
        """Size of the input state: n plus the disturbance states."""
        return self.design.nstates + self.design.nd

    @property
    def nref(self) -> int:
        """Number of tracked-output references."""
        return len(self.design.tracked)

    @property
    def nout(self) -> int:
        """Number of commands."""
        return self.design.ninputs

    def init(self, u_prev: ArrayLike | None = None) -> MPCState:
        """Initial state: last command ``u_prev`` (absolute, default ``u_eq``), cold start."""
        m, n = self.design.ninputs, self.design.nstates
        if u_prev is None:
            up = np.zeros(m)
        else:
            up = np.atleast_1d(real_array("u_prev", u_prev))
            if up.shape != (m,):
                raise DimensionError(f"u_prev must have {m} entries, got shape {up.shape}.")
            if not np.all(np.isfinite(up)):
                raise NonFiniteError(f"u_prev must be finite, got {up}.")
            up = up - np.asarray(self.u_eq, dtype=float)
        return MPCState(up, None, None, np.zeros(n), np.zeros(m), None)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled :meth:`step` (:func:`rotorlab.laws.qp_kernels.mpc_step`), or why not.

        The kernel solves the condensed QP (and the soft and the target QPs) with the
        numba dual active-set solver of :mod:`rotorlab.laws.qp_kernels` (DAQP's
        algorithm, scaling and tolerances), so its commands equal this law's to the
        solver tolerance; every branch of :meth:`step` is compiled (target cache,
        constrained target, disturbance states, prestabilized and general rows, soft
        then LQR fallback). Only ``solver="daqp"`` has a kernel: OSQP's ADMM answers
        are not reproduced. The kernel state per run is ``[u_prev | warm | working set |
        target cache]`` (:func:`~rotorlab.laws.qp_kernels.mpc_step`), from :meth:`init`.
        """
        from rotorlab.sim.kernels import Kernel, state_rows

        if self.solver != "daqp":
            return (
                f"solver={self.solver!r} has no compiled kernel (the compiled MPC reproduces "
                "DAQP's exact dual active-set answers; use solver='daqp')"
            )
        data = self._kernel_data
        if data is None:
            data = self._compiled_data()
            object.__setattr__(self, "_kernel_data", data)
        if isinstance(data, str):
            return data
        n, m = self._n, self._m
        ncon = self._cuts[1] - self._cuts[0]
        s0 = self.init()
        init = np.concatenate(
            [s0.u_prev, [0.0], np.zeros(ncon), [0.0], np.zeros(self.nref + n + m + self._cuts[2])]
        )
        return Kernel(
            functions={
                "step": "rotorlab.laws.qp_kernels:mpc_step",
                "estimate": "rotorlab.laws.qp_kernels:mpc_no_estimate",
            },
            data=data,
            state=state_rows(ctx.n_runs, init),
            label="MPC",
        )

    def _compiled_data(self) -> tuple[Any, ...] | str:
        """The data tuple of :func:`rotorlab.laws.qp_kernels.mpc_step` (its layout there)."""
        from rotorlab.laws.qp_kernels import qp_data
        from rotorlab.sim.kernels import readonly

        d = self.design
        cq, tg, cs = d.condensed, d.target, d.condensed_soft
        n, m, nd = self._n, self._m, self._nd
        tol = float(self.tol)  # type: ignore[arg-type]
        # TargetSelection.constrained's QP (daqp.solve with DAQP's default settings)
        CZ = tg.Ct @ tg.Z
        nw = tg.Z.shape[1]
        Ht = 2.0 * (CZ.T @ tg.Wy @ CZ + tg.reg * np.eye(nw))
        At = np.vstack([tg.Z, tg.Fz @ tg.Z])
        try:
            qp = qp_data(cq.H, cq.G, primal_tol=tol, iter_limit=1000)
            qpt = qp_data(Ht, At, simple=False, primal_tol=1e-6, iter_limit=10000)
            if cs is not None:
                qps = qp_data(cs.H, cs.G, primal_tol=tol, iter_limit=1000)
            else:  # a placeholder of the same types
                qps = qp_data(np.eye(1), np.zeros((0, 1)), primal_tol=tol)
        except np.linalg.LinAlgError:
            return "a QP Hessian is not numerically positive definite (no Cholesky factor)"
        target = (
            readonly(tg.Zy),
            readonly(self._y_eq),
            readonly(tg.Zd),
            readonly(tg.lo),
            readonly(tg.hi),
            readonly(tg.Fz),
            readonly(tg.fz),
            qpt,
            readonly((-2.0 * CZ.T) @ tg.Wy),  # f = this @ r, in constrained()'s order
            readonly(tg.Ep),
            readonly(tg.Bd),
            readonly(tg.Cdt),
            readonly(tg.Ct),
            readonly(tg.Z),
        )
        if cs is not None:
            soft = (
                qps,
                readonly(self._Ms),
                readonly(self._cs),
                tuple(int(c) for c in self._cuts_soft),
                bool(cs.prestabilized),
                readonly(cs.Tu[:m]),
            )
        else:
            z1 = readonly(np.zeros((1, 1)))
            soft = (qps, z1, readonly(np.zeros(1)), (1, 1, 1), False, readonly(np.zeros((m, n))))
        x_eq = np.asarray(self.x_eq, dtype=float)
        return (
            readonly(self._Mxu),
            readonly(self._Mr),
            readonly(self._c),
            readonly(self._Mxu[:, :n] @ x_eq),  # the x_eq part of _offset, as _offset has it
            target,
            qp,
            readonly(x_eq),
            readonly(np.zeros((m, n)) if self._Tu0 is None else self._Tu0),
            cs is not None,
            soft,
            (
                readonly(d.K),
                readonly(d.u_min),
                readonly(d.u_max),
                readonly(d.du_min),
                readonly(d.du_max),
            ),
            int(m),
            int(n),
            int(nd),
            self._Tu0 is not None,
            readonly(np.asarray(self.u_eq, dtype=float)),
            bool(self._has_u_eq),
            tuple(int(c) for c in self._cuts),
        )

    def target(self, r: np.ndarray, d: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Target ``(x_r, u_r)`` (deviation variables) for reference ``r`` (absolute)."""
        tg = self.design.target
        rd = r - self._y_eq
        z = tg.Zy @ rd
        if d is not None:
            z = z + tg.Zd @ d
        if not tg.admissible(z):
            zc, flag = tg.constrained(rd, d)
            if flag > 0:
                z = zc
        n = self.design.nstates
        return z[:n], z[n:]

    def step(self, state: MPCState, x: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, MPCState]:
        """Command for the (augmented) state estimate ``x`` and the reference ``r``.

        One sample: ``x`` of shape ``(nin,)`` and ``r`` of shape ``(nref,)`` (any other
        shape, or entries that are not real numbers, raise a
        :class:`~rotorlab.errors.RotorlabError`; a batch is stepped one run at a time, or
        simulated by the compiled loop, ``simulate(..., fast=True)``). A sample with a
        NaN or inf entry, or one of magnitude 1e30 or more (which both solvers read as
        infinite), solves no QP: the command is NaN, ``state.info.fallback ==
        "non-finite"``, and the rest of the state is kept (a simulator ends such a run as
        diverged).
        """
        x = _sample("x", x, self._nin)
        r = _sample("r", r, self._q)
        # NaN, inf and numbers the solvers read as infinite (1e30) never reach a QP
        w = np.concatenate((x, state.u_prev))
        if not _in_range(w):
            return self._non_finite(state)
        if self._nd:
            if not _in_range(r):
                return self._non_finite(state)
            x_r, u_r = self.target(r, x[self._n :])
            key = None
            offset = self._offset(x_r, u_r)
        else:
            key = r.tobytes()
            if key == state.r and state.offset is not None:
                x_r, u_r, offset = state.x_ref, state.u_ref, state.offset
            else:
                if not _in_range(r):
                    return self._non_finite(state)
                x_r, u_r = self.target(r, None)
                offset = self._offset(x_r, u_r)
        v = self._Mxu @ w + offset
        a, b, c = self._cuts
        res = self._qp.solve(v[:a], v[a:b], v[b:c], state.lam)
        if res.ok:
            z = res.z
            if self.solver == "daqp":
                _at_bounds(z, res.lam, v[a:b], v[b:c], self._m)
            u = z[: self._m] + u_r
            if self._Tu0 is not None:
                u = u + self._Tu0 @ (x[: self._n] - self.x_eq - x_r)
            lam = res.lam[self._skip :] if self._skip else res.lam
            info = MPCInfo(res.status, res.iterations, res.solve_time, "none", lam, self._names, z)
            warm = res.lam
        else:
            dx0 = x[: self._n] - self.x_eq - x_r
            theta = np.concatenate((dx0, x_r, u_r, state.u_prev))
            u, info = self._fallback(res, theta, dx0, u_r, state.u_prev)
            warm = None
        out = u + self.u_eq if self._has_u_eq else u
        return out, MPCState(u, warm, key, x_r, u_r, info, offset)

    def _non_finite(self, state: MPCState) -> tuple[np.ndarray, MPCState]:
        """The NaN command of a non-finite sample (:meth:`step`); the state is kept."""
        info = MPCInfo("non-finite input", 0, 0.0, "non-finite", np.zeros(0), (), np.zeros(0))
        return np.full(self._m, np.nan), state._replace(info=info)

    def _offset(self, x_r: np.ndarray, u_r: np.ndarray) -> np.ndarray:
        """Constant part ``c_r`` of the QP vectors for the target (and x_eq)."""
        n = self._n
        return self._Mr @ np.concatenate((x_r, u_r)) + self._c - self._Mxu[:, :n] @ self.x_eq

    def _fallback(self, res, theta, dx0, u_r, u_prev) -> tuple[np.ndarray, MPCInfo]:
        d = self.design
        m = d.ninputs
        its, t = res.iterations, res.solve_time
        if self._soft is not None:
            v = self._Ms @ theta + self._cs
            a, b, c = self._cuts_soft
            rs = self._soft.solve(v[:a], v[a:b], v[b:c], None)
            its, t = its + rs.iterations, t + rs.solve_time
            if rs.ok:
                cs = d.condensed_soft
                names = cs.names if cs is not None else ()
                z = rs.z
                _at_bounds(z, rs.lam, v[a:b], v[b:c], m)
                u = z[:m] + u_r
                if cs is not None and cs.prestabilized:
                    u = u + cs.Tu[:m] @ dx0
                return u, MPCInfo(rs.status, its, t, "soft", rs.lam, names, z)
            res = rs
        lo = np.maximum(d.u_min, u_prev + d.du_min)
        hi = np.minimum(d.u_max, u_prev + d.du_max)
        lo = np.minimum(lo, hi)  # contradictory rate and range bounds: the range wins below
        u = np.clip(u_r - d.K @ dx0, lo, hi)
        u = np.clip(u, d.u_min, d.u_max)
        return u, MPCInfo(res.status, its, t, "lqr", np.zeros(0), (), np.zeros(0))
