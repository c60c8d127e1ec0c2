"""QP solvers behind one small interface, for the runtime MPC law.

Problem: ``min 0.5 z^T H z + f^T z`` s.t. ``lower <= [z; G z] <= upper`` (DAQP's form:
simple bounds on every variable first, then general rows) or, for the sparse form,
``lower <= A z <= upper`` (OSQP's form). The matrices are fixed at construction; a solve
changes only the vectors (``update`` then ``solve``), so no allocation or factorization
of the matrices happens per step beyond what the solver itself does.

- :class:`DAQPSolver`: DAQP, a dual active-set solver (like 002's quadprog active-set),
  on the dense condensed QP: the default, exact to its tolerances, a few microseconds.
- :class:`OSQPSolver`: OSQP (ADMM) on a sparse QP (condensed or sparse MPC form), for
  long horizons and later embedded code generation; solutions to ``eps_abs``/``eps_rel``.

Both keep a solver workspace (C memory) that holds the previous solution, which is the
warm start. The warm start also travels in the law's state (the last dual vector): when
the state passed to :meth:`solve` is not the one the workspace last produced (a replayed
or copied state), it is loaded into the workspace first, so a solve depends only on its
arguments. This module lives in ``laws`` (not ``design``) because the workspaces are
runtime objects; the designs stay plain arrays.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from rotorlab.errors import DimensionError, DomainError

__all__ = ["QP_INFINITY", "DAQPSolver", "OSQPSolver", "QPResult"]

#: Both solvers read a bound of this magnitude or more as infinite (DAQP_INF, OSQP_INFTY).
QP_INFINITY = 1e30


def _invalid(f: np.ndarray, upper: np.ndarray, lower: np.ndarray) -> str:
    """Why the solvers cannot take this data, or ``""``: a non-finite or infinite-sized
    linear term, NaN bounds, or a lower bound the solvers read as +inf (upper as -inf).

    Checked before the data reach OSQP's C library, which would print "ERROR in
    osqp_update_data_vec" and solve its previous data again, reporting "solved". Four
    reductions (NaN propagates through max and min, and compares False).
    """
    if f.size and not (f.max() < QP_INFINITY and f.min() > -QP_INFINITY):
        return "invalid data: the linear term is NaN, inf or beyond 1e30"
    if lower.size and not (lower.max() < QP_INFINITY and upper.min() > -QP_INFINITY):
        return "invalid data: a NaN bound, a lower bound of +inf or an upper bound of -inf"
    return ""


def _failed(nz: int, ncon: int, why: str) -> QPResult:
    return QPResult(np.full(nz, np.nan), np.zeros(ncon), False, why, 0, 0.0)


DAQP_STATUS = {
    1: "optimal",
    2: "soft-optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration-limit",
    -5: "nonconvex",
    -6: "overdetermined-initial-active-set",
}


class QPResult(NamedTuple):
    """One solve: primal ``z``, dual ``lam`` (the warm start), status and statistics.

    ``ok`` is True when the solver found an optimum; ``active`` is computed on demand by
    the solver's :meth:`active` from ``lam``.
    """

    z: np.ndarray
    lam: np.ndarray
    ok: bool
    status: str
    iterations: int
    solve_time: float


class DAQPSolver:
    """DAQP workspace for ``min 0.5 z^T H z + f^T z``, ``lower <= [z; G z] <= upper``.

    Parameters
    ----------
    H : (nz, nz) ndarray
        Symmetric positive definite.
    G : (r, nz) ndarray
        General rows (may have zero rows).
    upper, lower : (nz + r,) ndarray
        Initial bounds (used for the setup; each solve passes its own).
    primal_tol : float
        DAQP's primal feasibility tolerance.
    iter_limit : int
    """

    def __init__(
        self,
        H: np.ndarray,
        G: np.ndarray,
        upper: np.ndarray,
        lower: np.ndarray,
        *,
        primal_tol: float = 1e-9,
        iter_limit: int = 1000,
    ) -> None:
        import daqp

        nz = H.shape[0]
        if H.shape != (nz, nz) or G.shape[1] != nz or upper.shape != (nz + G.shape[0],):
            raise DimensionError("DAQPSolver: H (nz, nz), G (r, nz), bounds (nz + r,) needed.")
        self._model = daqp.Model()
        self._H = np.array(H, dtype=float, order="C")  # DAQP needs writable buffers
        self._G = np.array(G, dtype=float, order="C")
        self._ncon = nz + G.shape[0]
        self._model.settings = {"primal_tol": primal_tol, "iter_limit": iter_limit}
        flag = self._model.setup(
            self._H,
            np.zeros(nz),
            self._G,
            np.array(upper, dtype=float),
            np.array(lower, dtype=float),
        )[0]
        if flag < 0:
            raise DomainError(
                f"DAQP setup failed (exitflag {flag}: {DAQP_STATUS.get(flag, 'error')}): the "
                "Hessian is not numerically positive definite. For a long horizon on an "
                "unstable model design with prestabilize=True, or use solver='osqp-sparse'."
            )
        self._last_lam: np.ndarray | None = None
        self.nz = nz

    @property
    def ncon(self) -> int:
        """Number of constraints (simple bounds and rows)."""
        return self._ncon

    def solve(
        self, f: np.ndarray, upper: np.ndarray, lower: np.ndarray, warm: np.ndarray | None
    ) -> QPResult:
        """Solve with linear term ``f`` and bounds; ``warm`` is a previous ``lam`` or None.

        A NaN in the data gives DAQP's "optimal" with a NaN solution: that result is
        returned as failed (``ok`` False, status ``"invalid data: NaN"``).
        """
        if warm is not None and warm is not self._last_lam:
            sense = np.zeros(self._ncon, dtype=np.int32)
            sense[warm > 0] = 1  # active upper bound
            sense[warm < 0] = 3  # active lower bound (ACTIVE | LOWER)
            self._model.update(f=f, bupper=upper, blower=lower, sense=sense)
        elif warm is None and self._last_lam is not None:
            self._model.update(
                f=f, bupper=upper, blower=lower, sense=np.zeros(self._ncon, dtype=np.int32)
            )
        else:
            self._model.update(f=f, bupper=upper, blower=lower)
        z, _, flag, info = self._model.solve()
        lam = info["lam"]
        self._last_lam = lam
        status = DAQP_STATUS.get(flag, f"exitflag {flag}")
        ok = flag > 0
        # NaN data: DAQP says optimal (no FP flag: no warning). Python's sum of the list
        # costs 0.5 µs where a NumPy reduction of a small array costs 1.6 µs.
        if ok and math.isnan(sum(z.tolist())):
            ok, status = False, "invalid data: NaN"
        return QPResult(z, lam, ok, status, info["iterations"], info["solve_time"])

    @staticmethod
    def active(result: QPResult) -> np.ndarray:
        """Boolean mask of the active constraints (non-zero multipliers)."""
        return result.lam != 0.0


class OSQPSolver:
    """OSQP workspace for ``min 0.5 z^T P z + q^T z``, ``lower <= A z <= upper``.

    Parameters
    ----------
    P : (nz, nz) sparse or dense
        Symmetric positive semidefinite (only its upper triangle is used).
    A : (nc, nz) sparse or dense
    upper, lower : (nc,) ndarray
    eps_abs, eps_rel : float
        OSQP's tolerances (solutions agree with an exact solver to about these).
    polish : bool
        OSQP's solution polishing (an active-set refinement after ADMM); off by default
        because OSQP's C library prints to stdout when polishing finds no active set.
    max_iter : int
        OSQP's iteration limit.
    """

    def __init__(
        self,
        P: sp.spmatrix | np.ndarray,
        A: sp.spmatrix | np.ndarray,
        upper: np.ndarray,
        lower: np.ndarray,
        *,
        eps_abs: float = 1e-7,
        eps_rel: float = 1e-7,
        polish: bool = False,
        max_iter: int = 20000,
    ) -> None:
        import osqp

        Pc = sp.triu(sp.csc_matrix(P), format="csc")
        Ac = sp.csc_matrix(A)
        self._prob = osqp.OSQP()
        self._prob.setup(
            Pc,
            np.zeros(Pc.shape[0]),
            Ac,
            np.array(lower, dtype=float),
            np.array(upper, dtype=float),
            eps_abs=eps_abs,
            eps_rel=eps_rel,
            polishing=polish,
            verbose=False,
            max_iter=max_iter,
            warm_starting=True,
        )
        self._last: tuple[np.ndarray, np.ndarray] | None = None
        self._solved = "solved"
        self.nz = Pc.shape[0]
        self._ncon = Ac.shape[0]

    @property
    def ncon(self) -> int:
        """Number of constraint rows."""
        return self._ncon

    def solve(
        self, f: np.ndarray, upper: np.ndarray, lower: np.ndarray, warm: np.ndarray | None
    ) -> QPResult:
        """Solve with linear term ``f`` and bounds; ``warm`` is a previous ``lam`` or None.

        Data the solver cannot take (:func:`_invalid`) give a failed result (``ok`` False,
        the reason as ``status``) without calling OSQP.
        """
        why = _invalid(f, upper, lower)
        if why:
            return _failed(self.nz, self._ncon, why)
        self._prob.update(q=f, l=lower, u=upper)
        if warm is not None and (self._last is None or warm is not self._last[1]):
            self._prob.warm_start(y=warm)
        res = self._prob.solve(raise_error=False)
        status = str(res.info.status)
        ok = status in ("solved", "solved inaccurate")
        z = np.array(res.x)
        lam = np.array(res.y)
        self._last = (z, lam)
        return QPResult(z, lam, ok, status, int(res.info.iter), float(res.info.solve_time))

    @staticmethod
    def active(result: QPResult, tol: float = 1e-7) -> np.ndarray:
        """Constraints whose multiplier exceeds ``tol`` in size (ADMM duals are inexact)."""
        return np.abs(result.lam) > tol
