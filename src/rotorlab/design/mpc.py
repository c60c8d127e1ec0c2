"""Linear model predictive control: prediction matrices, condensed and sparse QPs, targets.

The plant is a discrete model ``x[k+1] = A x + B u (+ Bd d)``, ``y = C x + D u (+ Cd d)``
(``d`` a constant disturbance, present with ``disturbance="input"`` or ``"output"``).
At each step the law solves, over the inputs ``u_0 .. u_{N-1}`` (reference 002 eq. 4.3-4.5)::

    min  sum_{k<N} (x_k - x_r)^T Q (x_k - x_r) + (u_k - u_r)^T R (u_k - u_r)
                   + (u_k - u_{k-1})^T R_rate (u_k - u_{k-1})          (u_{-1} = last command)
         + (x_N - x_r)^T P (x_N - x_r)  +  sum_j rho_q eps_j^2 + rho_l eps_j
    s.t. u_min <= u_k <= u_max,  du_min <= u_k - u_{k-1} <= du_max       (hard)
         G_x x_k + G_u u_k <= g + eps,  eps >= 0                          (state rows)

P defaults to the DARE solution of (A, B, Q, R) (002 section 4.2: the terminal cost is
then the infinite-horizon LQ value function, a control-Lyapunov function, and beyond the
horizon the LQR takes over). State rows come from state bounds, output bounds and the
general polytope ``F_x x + F_u u <= f``; rows that involve no input apply at k = 1..N
(x_0 is given), rows with inputs at k = 0..N-1. Each row has one slack ``eps_j`` shared
over the horizon when ``soft=True``; input and input-rate bounds always stay hard.

The target (x_r, u_r) comes from the tracked-output reference by optimal target
selection (002 eq. 4.9): ``(I - A) x_r - B u_r = Bd d`` and ``C_t x_r + D_t u_r + Cd_t d
= y_ref``, solved in the least-squares sense (weight ``W_y``, minimum norm) when the
outputs cannot all be met, and as a small QP with the hard bounds when the unconstrained
target violates them. Because x_r is a steady state, the deviations obey
``dx[k+1] = A dx + B du`` without d, so d only moves the target: that is what makes the
tracking offset-free when d is estimated (bias-augmented Kalman filter on
:attr:`MPCDesign.augmented`).

Condensed form (002 eq. 4.6): with ``X = (x_0 .. x_N)`` and ``U = (u_0 .. u_{N-1})``,
``X = T x_0 + S U``, ``T = [I; A; ..; A^N]`` and S block lower triangular with blocks
``A^{i-1-j} B``. 002 prints the last block row of S as ``[A^{N-1}, A^{N-2} B, ..]``:
the first block is ``A^{N-1} B`` (a typo; its own ``x(N) = A^N x_0 + sum A^{N-1-j} B
u_j`` gives it). The decision vector is ``z = (U - 1 u_r, eps)`` and every QP vector is
affine in the parameter ``theta = (x_0 - x_r, x_r, u_r, u_prev)``:
``[f; upper; lower] = M theta + c``, so a step is one matrix-vector product and a solve.

On an unstable model S grows like ``rho(A)^N`` and the condensed Hessian loses
definiteness in floating point for long horizons (the 002 pendulum at [0 pi 0 0]:
rho = 1.109, H indefinite near N = 400). ``prestabilize`` (default when
``rho(A)^N > 1e3``) condenses with ``u_k - u_r = -K dx_k + v_k``, K the terminal LQR
gain, so T and S are those of the stable ``A - B K``; then ``v = 0`` is the
unconstrained optimum, and the input bounds become general rows.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

from rotorlab._arrays import as_matrix, frozen, real_array
from rotorlab.design._checks import MAX_WEIGHT, check_system, weight_matrix
from rotorlab.design.lqr import lqr
from rotorlab.errors import (
    ArgumentTypeError,
    DimensionError,
    DomainError,
    InvalidNamesError,
    InvalidOptionError,
    InvalidWeightError,
    NonFiniteError,
)
from rotorlab.linear.augment import with_input_disturbance, with_output_disturbance
from rotorlab.linear.statespace import StateSpace

__all__ = [
    "CondensedQP",
    "MPCDesign",
    "SparseQP",
    "TargetSelection",
    "mpc",
    "prediction_matrices",
]

DISTURBANCES = (None, "input", "output")


def _ro(a: np.ndarray) -> np.ndarray:
    return frozen(np.ascontiguousarray(a, dtype=float).copy())


# --------------------------------------------------------------------------- pieces
def prediction_matrices(A: ArrayLike, B: ArrayLike, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """Prediction matrices T and S of reference 002 eq. 4.6: ``X = T x_0 + S U``.

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
    horizon : int
        N >= 1.

    Returns
    -------
    T : ((N + 1) n, n) ndarray
        ``[I; A; A^2; ..; A^N]``.
    S : ((N + 1) n, N m) ndarray
        Block (i, j) is ``A^{i-1-j} B`` for j < i, zero otherwise (block row 0 is zero).
        002 prints the first block of the last row as ``A^{N-1}``; it is ``A^{N-1} B``.
    """
    A = as_matrix("A", A, (None, None))
    n = A.shape[0]
    if A.shape != (n, n):
        raise DimensionError(f"A must be a square (n, n) matrix, got shape {A.shape}.")
    B = as_matrix("B", B, (n, None))
    m = B.shape[1]
    N = _horizon(horizon, n, m)
    T = np.empty(((N + 1) * n, n))
    S = np.zeros(((N + 1) * n, N * m))
    T[:n] = np.eye(n)
    with np.errstate(over="ignore", invalid="ignore"):  # overflow: refused below
        for i in range(1, N + 1):
            T[i * n : (i + 1) * n] = A @ T[(i - 1) * n : i * n]
        # column block j holds B, A B, ..., A^{N-1-j} B from block row j + 1 down
        powers_B = np.empty((N * n, m))
        powers_B[:n] = B
        for i in range(1, N):
            powers_B[i * n : (i + 1) * n] = A @ powers_B[(i - 1) * n : i * n]
    if not (np.all(np.isfinite(T)) and np.all(np.isfinite(powers_B))):
        raise NonFiniteError(
            f"the predictions A^k and A^k B overflow within the horizon N = {N} (largest "
            f"|A| entry {np.max(np.abs(A)):.3g}, |B| entry {np.max(np.abs(B), initial=0.0):.3g})"
            "; shorten the horizon, or rescale the model (units) so that A^N stays below "
            "1e308."
        )
    for j in range(N):
        S[(j + 1) * n :, j * m : (j + 1) * m] = powers_B[: (N - j) * n]
    return T, S


#: Largest number of float entries of the dense matrices a design holds at once (the
#: block-diagonal stage weights ((N + 1) n)^2, the predictions (N + 1) n x N m and the
#: input blocks (N m)^2): 1.25e8 entries are 1 GB. 002's pendulum (n = 4, m = 1) reaches
#: it at N = 2330; bench/mpc.py goes to N = 1000 (0.18 GB).
MAX_DENSE_ENTRIES = 125_000_000


def _dense_entries(N: int, n: int, m: int) -> int:
    return ((N + 1) * n) ** 2 + (N + 1) * n * N * m + 3 * (N * m) ** 2


def _horizon(horizon: object, n: int = 1, m: int = 1) -> int:
    """A positive integer horizon whose dense matrices fit (:data:`MAX_DENSE_ENTRIES`)."""
    if (
        isinstance(horizon, (bool, np.bool_))
        or not isinstance(horizon, (int, np.integer))
        or horizon < 1
    ):
        raise InvalidOptionError(
            f"horizon must be a positive integer number of steps, got {horizon!r}."
        )
    N = int(horizon)
    entries = _dense_entries(N, n, m)  # Python ints: no overflow for any N
    if entries > MAX_DENSE_ENTRIES:
        longest = N
        while longest > 1 and _dense_entries(longest, n, m) > MAX_DENSE_ENTRIES:
            longest = max(1, min(longest // 2, int((MAX_DENSE_ENTRIES**0.5) / max(n, m))))
        while _dense_entries(longest + 1, n, m) <= MAX_DENSE_ENTRIES:
            longest += 1
        shown = N if N < 10**15 else _count(N)
        raise InvalidOptionError(
            f"horizon N = {shown} is too long for {n} state(s) and {m} input(s): the "
            f"design's dense prediction and weight matrices would hold {_count(entries)} "
            f"numbers ({_count(entries * 8 // 10**6, 1e-3)} GB, limit "
            f"{MAX_DENSE_ENTRIES * 8 / 1e9:g} GB); "
            f"use at most N = {longest}, or a longer sample time for the same preview."
        )
    return N


def _count(k: int, unit: float = 1.0) -> str:
    """``k * unit`` for a possibly astronomically large integer ``k``, readably."""
    return f"{float(k) * unit:.3g}" if k < 10**300 else "more than 1e300"


def _flag(name: str, value: object, *, allow_none: bool = False) -> bool | None:
    """A bool option (``np.bool_`` accepted; None too when ``allow_none``)."""
    if value is None and allow_none:
        return None
    if not isinstance(value, (bool, np.bool_)):
        choices = "True, False or None" if allow_none else "True or False"
        raise ArgumentTypeError(f"{name} must be {choices}, got {_short(value)}.")
    return bool(value)


def _weight_number(name: str, value: object, *, positive: bool) -> float:
    """A finite real slack weight (> 0 or >= 0), at most :data:`MAX_WEIGHT`."""
    need = "positive" if positive else ">= 0"
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise InvalidWeightError(f"{name} must be a real number {need}, got {_short(value)}.")
    try:
        v = float(value)
    except OverflowError:
        v = float("inf")
    if not np.isfinite(v) or v < 0.0 or (positive and v == 0.0):
        raise InvalidWeightError(f"{name} must be a finite number {need}, got {_short(value)}.")
    if v > MAX_WEIGHT:
        raise InvalidWeightError(
            f"{name} = {v:.3g} is above {MAX_WEIGHT:.0e}: the QP would overflow; scale all "
            "the weights down together (the optimum depends only on their ratios)."
        )
    return v


def _name_list(name: str, value: object, known: Sequence[str], kind: str) -> list[str]:
    """A sequence of distinct signal names (not a single string)."""
    if isinstance(value, str):
        raise InvalidNamesError(
            f"{name} must be a sequence of {kind} names, got the string {value!r}; write "
            f"[{value!r}]."
        )
    try:
        names = list(value)  # type: ignore[call-overload]
    except TypeError:
        raise InvalidNamesError(
            f"{name} must be a sequence of {kind} names, got {_short(value)}; the {kind}s "
            f"are {list(known)}."
        ) from None
    for w in names:
        if not isinstance(w, str) or w not in known:
            raise InvalidNamesError(
                f"{name}: unknown {kind} {_short(w)}; the {kind}s are {list(known)}."
            )
    if len(set(names)) != len(names):
        raise InvalidNamesError(f"{name} names a {kind} twice: {names}; give each once.")
    return names


def _short(value: object) -> str:
    try:
        text = repr(value)
    except Exception:
        text = f"<{type(value).__name__}>"
    return text if len(text) <= 60 else text[:57] + "..."


# --------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class CondensedQP:
    """The condensed MPC QP in DAQP's form (decision ``z = (V, eps)``).

    ``V = U - 1 u_r`` (the moves) or, prestabilized, ``u_k - u_r = -Kp dx_k + v_k`` with
    the predictions of ``A - B Kp`` (Kp the terminal LQR gain): on an unstable model the
    plain S grows like ``rho(A)^N`` and H loses definiteness in floating point for long
    horizons; with Kp it does not. In both cases ``U - 1 u_r = Tu dx0 + Su V``.

    ``min 0.5 z^T H z + f^T z`` s.t. ``lower[:nz] <= z <= upper[:nz]`` (simple bounds)
    and ``lower[nz:] <= G z <= upper[nz:]``, with ``[f; upper; lower] = M theta + c`` and
    ``theta = (x_0 - x_r, x_r, u_r, u_prev)`` (sizes n, n, m, m).

    Attributes
    ----------
    H : (nz, nz) ndarray
        Hessian, symmetric positive definite.
    G : (nrows, nz) ndarray
        General constraint rows (input-rate rows, then state rows per stage).
    M : (nz + 2 (nz + nrows), 2 n + 2 m) ndarray
    c : (nz + 2 (nz + nrows),) ndarray
        Constant part (holds the +-inf of absent bounds; M is zero on those rows).
    nu : int
        N m, the number of input variables (the first ``m`` are the applied move).
    nslack : int
    names : tuple of str
        One label per constraint (simple bounds first, then the rows of G), e.g.
        ``"u[0] k=3"``, ``"eps 1"``, ``"du[0] k=0"``, ``"state row 2 k=5"``.
    soft : bool
        Whether the state rows carry slacks.
    Tu : (N m, n) ndarray
    Su : (N m, N m) ndarray
        ``U - 1 u_r = Tu (x_0 - x_r) + Su V`` (``Tu = 0``, ``Su = I`` unless prestabilized).
    m : int
        Number of inputs.
    """

    H: np.ndarray
    G: np.ndarray
    M: np.ndarray
    c: np.ndarray
    nu: int
    nslack: int
    names: tuple[str, ...]
    soft: bool
    Tu: np.ndarray
    Su: np.ndarray
    m: int

    def __post_init__(self) -> None:
        nz = self.H.shape[0]
        if self.H.shape != (nz, nz) or self.G.shape[1] != nz:
            raise DimensionError("CondensedQP: H must be (nz, nz) and G (rows, nz).")
        nc = nz + self.G.shape[0]
        if self.M.shape[0] != nz + 2 * nc or self.c.shape != (nz + 2 * nc,):
            raise DimensionError("CondensedQP: M and c must have nz + 2 (nz + rows) rows.")
        if len(self.names) != nc:
            raise DimensionError("CondensedQP: one name per constraint is needed.")
        if self.Tu.shape != (self.nu, self.Tu.shape[1]) or self.Su.shape != (self.nu, self.nu):
            raise DimensionError("CondensedQP: Tu must be (N m, n) and Su (N m, N m).")
        for k in ("H", "G", "M", "c", "Tu", "Su"):
            object.__setattr__(self, k, _ro(getattr(self, k)))

    @property
    def nz(self) -> int:
        """Number of decision variables."""
        return self.H.shape[0]

    @property
    def prestabilized(self) -> bool:
        """Whether the moves are ``-Kp dx_k + v_k`` (prediction with A - B Kp)."""
        return bool(np.any(self.Tu))

    def input_plan(self, z: ArrayLike, dx0: ArrayLike) -> np.ndarray:
        """Planned ``u_k - u_r`` (shape (N, m)) from a solution ``z`` and ``x_0 - x_r``."""
        zv = np.asarray(z, dtype=float)[: self.nu]
        dU = self.Su @ zv + self.Tu @ np.asarray(dx0, dtype=float)
        return dU.reshape(-1, self.m)

    def data(self, theta: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(f, upper, lower)`` at the parameter ``theta``."""
        v = self.M @ np.asarray(theta, dtype=float) + self.c
        nz, nc = self.nz, self.nz + self.G.shape[0]
        return v[:nz], v[nz : nz + nc], v[nz + nc :]


@dataclass(frozen=True, eq=False)
class SparseQP:
    """The sparse MPC QP in OSQP's form, for long horizons.

    Decision ``z = (U - 1 u_r, dx_1 .. dx_N, eps)`` (``dx_k = x_k - x_r``);
    ``min 0.5 z^T P z + q^T z`` s.t. ``l <= A z <= u`` with ``[q; u; l] = M theta + c``
    (same ``theta`` as :class:`CondensedQP`). The first ``N n`` rows of A are the
    dynamics equalities, then identity rows for the simple bounds, then rate and state rows.
    """

    P: sp.csc_matrix
    A: sp.csc_matrix
    M: np.ndarray
    c: np.ndarray
    nu: int

    def __post_init__(self) -> None:
        nz = self.P.shape[0]
        nc = self.A.shape[0]
        if (
            self.A.shape[1] != nz
            or self.M.shape[0] != nz + 2 * nc
            or self.c.shape != (nz + 2 * nc,)
        ):
            raise DimensionError("SparseQP: inconsistent sizes of P, A, M and c.")
        object.__setattr__(self, "M", _ro(self.M))
        object.__setattr__(self, "c", _ro(self.c))

    def data(self, theta: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, upper, lower)`` at the parameter ``theta``."""
        v = self.M @ np.asarray(theta, dtype=float) + self.c
        nz, nc = self.P.shape[0], self.A.shape[0]
        return v[:nz], v[nz : nz + nc], v[nz + nc :]


@dataclass(frozen=True, eq=False)
class TargetSelection:
    """Optimal target selection (002 eq. 4.9) for a tracked-output reference.

    Unconstrained: ``(x_r, u_r) = z = Zy y_ref + Zd d`` (exact when the references are
    reachable, weighted least squares with minimum norm otherwise). When this target
    violates ``lo <= z <= hi`` or ``Fz z <= fz``, :meth:`constrained` solves
    ``min ||C_t x_r + D_t u_r + Cd_t d - y_ref||^2_Wy + reg ||w||^2`` over the steady
    states ``z = E^+ Bd d + Z w`` (``E z = Bd d``) within those bounds.

    Attributes
    ----------
    Zy : (n + m, q) ndarray
    Zd : (n + m, nd) ndarray
    E : (n, n + m) ndarray
        ``[I - A, -B]``.
    Bd : (n, nd) ndarray
    Ct : (q, n + m) ndarray
        ``[C_t, D_t]`` of the tracked outputs.
    Cdt : (q, nd) ndarray
    Wy : (q, q) ndarray
    lo, hi : (n + m,) ndarray
        Hard bounds on ``(x_r, u_r)`` (+-inf where none).
    Fz : (r, n + m) ndarray
    fz : (r,) ndarray
        Polytope and output rows (``Fz z <= fz``).
    reg : float
        Tikhonov weight of the constrained QP (keeps its Hessian definite).
    Z : (n + m, k) ndarray
        Orthonormal basis of the steady states (null space of E).
    Ep : (n + m, n) ndarray
        Pseudo-inverse of E.
    """

    Zy: np.ndarray
    Zd: np.ndarray
    E: np.ndarray
    Bd: np.ndarray
    Ct: np.ndarray
    Cdt: np.ndarray
    Wy: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    Fz: np.ndarray
    fz: np.ndarray
    reg: float
    Z: np.ndarray
    Ep: np.ndarray

    def __post_init__(self) -> None:
        for k in ("Zy", "Zd", "E", "Bd", "Ct", "Cdt", "Wy", "lo", "hi", "Fz", "fz", "Z", "Ep"):
            object.__setattr__(self, k, _ro(getattr(self, k)))

    def unconstrained(self, y_ref: ArrayLike, d: ArrayLike | None = None) -> np.ndarray:
        """``z = (x_r, u_r)`` ignoring the bounds."""
        z = self.Zy @ np.asarray(y_ref, dtype=float)
        if d is not None and self.Zd.shape[1]:
            z = z + self.Zd @ np.asarray(d, dtype=float)
        return z

    def admissible(self, z: np.ndarray, tol: float = 1e-9) -> bool:
        """Whether ``z`` satisfies the bounds and rows (to ``tol``)."""
        if np.any(z < self.lo - tol) or np.any(z > self.hi + tol):
            return False
        return not (self.fz.size and np.any(self.Fz @ z > self.fz + tol))

    def constrained(self, y_ref: ArrayLike, d: ArrayLike | None = None) -> tuple[np.ndarray, int]:
        """Target with the hard bounds by a small DAQP QP; returns ``(z, daqp exitflag)``.

        Solved on the steady-state manifold ``z = zp + Z w`` (``zp = E^+ Bd d``, Z a basis
        of the null space of E), so the QP has no equality rows.
        """
        import daqp  # runtime dependency, imported where the QP is solved

        nd = self.Zd.shape[1]
        dv = np.zeros(nd) if d is None or nd == 0 else np.asarray(d, dtype=float)
        zp = self.Ep @ (self.Bd @ dv)
        r = np.asarray(y_ref, dtype=float) - self.Cdt @ dv - self.Ct @ zp
        CZ = self.Ct @ self.Z
        nw = self.Z.shape[1]
        H = 2.0 * (CZ.T @ self.Wy @ CZ + self.reg * np.eye(nw))
        f = -2.0 * CZ.T @ self.Wy @ r
        A = np.vstack([self.Z, self.Fz @ self.Z])
        upper = np.concatenate([self.hi - zp, self.fz - self.Fz @ zp])
        lower = np.concatenate([self.lo - zp, np.full(self.fz.size, -np.inf)])
        # DAQP's simple bounds would be on w; all rows here are general (on z)
        w, _, flag, _ = daqp.solve(H, f, A, upper, lower)
        return zp + self.Z @ np.asarray(w, dtype=float), int(flag)


@dataclass(frozen=True, eq=False)
class MPCDesign:
    """A linear MPC design (module docstring). Build it with :func:`mpc`.

    Attributes
    ----------
    sys : StateSpace
        The discrete prediction model (without the disturbance states).
    augmented : StateSpace
        ``sys`` with the disturbance states (``sys`` itself if ``disturbance=None``): the
        model to design the bias-augmented Kalman filter on; the law's input is its state.
    horizon : int
    Q, R, P : ndarray
        Stage, input and terminal weights.
    R_rate : (m, m) ndarray
        Input-rate weight (zeros if none).
    K : (m, n) ndarray
        Terminal LQR gain ``(R + B^T P B)^-1 B^T P A`` (the DARE gain when P is default);
        the last fallback is ``u = sat(u_r - K (x - x_r))``.
    T, S : ndarray
        Prediction matrices (002 eq. 4.6).
    condensed : CondensedQP
        The QP the law solves (hard or soft state rows as asked).
    condensed_soft : CondensedQP or None
        The soft version used when the hard one is infeasible (None if there are no
        state rows or they are already soft).
    sparse : SparseQP
    target : TargetSelection
    u_min, u_max, du_min, du_max : (m,) ndarray
        Input and input-rate bounds (+-inf where none).
    Gx, Gu, g : ndarray
        The one-sided state rows ``Gx x + Gu u <= g``.
    tracked : tuple of str
        Names of the tracked outputs (the law's reference, in this order).
    disturbance : str or None
    nd : int
        Number of disturbance states.
    """

    sys: StateSpace
    augmented: StateSpace
    horizon: int
    Q: np.ndarray
    R: np.ndarray
    P: np.ndarray
    R_rate: np.ndarray
    K: np.ndarray
    T: np.ndarray
    S: np.ndarray
    condensed: CondensedQP
    condensed_soft: CondensedQP | None
    sparse: SparseQP
    target: TargetSelection
    u_min: np.ndarray
    u_max: np.ndarray
    du_min: np.ndarray
    du_max: np.ndarray
    Gx: np.ndarray
    Gu: np.ndarray
    g: np.ndarray
    tracked: tuple[str, ...]
    disturbance: str | None
    nd: int

    def __post_init__(self) -> None:
        n, m = self.sys.nstates, self.sys.ninputs
        for k, shape in (
            ("Q", (n, n)),
            ("R", (m, m)),
            ("P", (n, n)),
            ("R_rate", (m, m)),
            ("K", (m, n)),
        ):
            a = np.asarray(getattr(self, k), dtype=float)
            if a.shape != shape:
                raise DimensionError(f"MPCDesign.{k} must have shape {shape}, got {a.shape}.")
            object.__setattr__(self, k, _ro(a))
        for k in ("T", "S", "u_min", "u_max", "du_min", "du_max", "Gx", "Gu", "g"):
            object.__setattr__(self, k, _ro(getattr(self, k)))

    @property
    def nstates(self) -> int:
        """n, the model states."""
        return self.sys.nstates

    @property
    def ninputs(self) -> int:
        """m."""
        return self.sys.ninputs


# --------------------------------------------------------------------------- builders
def _bounds(name_lo: str, lo: ArrayLike | None, name_hi: str, hi: ArrayLike | None, size: int):
    out = []
    for name, v, fill in ((name_lo, lo, -np.inf), (name_hi, hi, np.inf)):
        if v is None:
            out.append(np.full(size, fill))
            continue
        a = np.atleast_1d(real_array(name, v))
        if a.shape == (1,) and size != 1:
            a = np.full(size, a[0])
        if a.shape != (size,):
            raise DimensionError(
                f"{name} must be a scalar or {size} numbers (inf for none), got {_short(v)}."
            )
        if np.any(np.isnan(a)):
            raise NonFiniteError(
                f"{name} has a NaN entry ({_short(v)}); give a number, or {fill:g} for no bound."
            )
        if np.any(a == -fill):
            raise NonFiniteError(
                f"{name} has an entry {-fill:g}, which no value satisfies ({_short(v)}); use "
                f"{fill:g} for no bound."
            )
        out.append(a)
    if np.any(out[0] > out[1]):
        raise DimensionError(
            f"{name_lo} must not exceed {name_hi} in any entry, got {out[0]} and {out[1]}."
        )
    return out[0], out[1]


def _state_rows(sys, x_min, x_max, y_min, y_max, F_x, F_u, f):
    """One-sided rows Gx x + Gu u <= g from state, output and polytope bounds."""
    n, m, p = sys.nstates, sys.ninputs, sys.noutputs
    xl, xh = _bounds("x_min", x_min, "x_max", x_max, n)
    yl, yh = _bounds("y_min", y_min, "y_max", y_max, p)
    rows_x, rows_u, rhs = [], [], []
    eye = np.eye(n)
    for i in range(n):
        if np.isfinite(xh[i]):
            rows_x.append(eye[i]), rows_u.append(np.zeros(m)), rhs.append(xh[i])
        if np.isfinite(xl[i]):
            rows_x.append(-eye[i]), rows_u.append(np.zeros(m)), rhs.append(-xl[i])
    for i in range(p):
        if np.isfinite(yh[i]):
            rows_x.append(sys.C[i]), rows_u.append(sys.D[i]), rhs.append(yh[i])
        if np.isfinite(yl[i]):
            rows_x.append(-sys.C[i]), rows_u.append(-sys.D[i]), rhs.append(-yl[i])
    if F_x is not None or F_u is not None or f is not None:
        if f is None:
            raise DimensionError("a polytope F_x x + F_u u <= f needs f.")
        fv = np.atleast_1d(real_array("f", f))
        if fv.ndim != 1:
            raise DimensionError(f"f must be a vector (one entry per row of F_x), got {f!r}.")
        r = fv.shape[0]
        Fx = np.zeros((r, n)) if F_x is None else as_matrix("F_x", F_x, (r, n))
        Fu = np.zeros((r, m)) if F_u is None else as_matrix("F_u", F_u, (r, m))
        if fv.ndim != 1 or not np.all(np.isfinite(fv)):
            raise DimensionError(f"f must be a finite vector of {r} numbers, got {f!r}.")
        for i in range(r):
            rows_x.append(Fx[i]), rows_u.append(Fu[i]), rhs.append(fv[i])
    Gx = np.array(rows_x).reshape(-1, n)
    Gu = np.array(rows_u).reshape(-1, m)
    return Gx, Gu, np.array(rhs, dtype=float), xl, xh


def _diff_matrix(N: int, m: int) -> np.ndarray:
    Dm = np.eye(N * m)
    for k in range(1, N):
        Dm[k * m : (k + 1) * m, (k - 1) * m : k * m] = -np.eye(m)
    return Dm


def _condensed(
    A,
    T,
    S,
    Qbar,
    Rbar,
    Rd_bar,
    Dm,
    n,
    m,
    N,
    u_min,
    u_max,
    du_min,
    du_max,
    Gx,
    Gu,
    g,
    soft: bool,
    rho_q: float,
    rho_l: float,
    Kp: np.ndarray | None = None,
) -> CondensedQP:
    """Condensed QP; with ``Kp`` the moves are ``u_k - u_r = -Kp dx_k + v_k`` (T, S of A - B Kp)."""
    nu = N * m
    nrow_s = g.size
    ns = nrow_s if soft else 0
    nz = nu + ns
    ntheta = 2 * n + 2 * m
    jdx, jxr, jur, jup = 0, n, 2 * n, 2 * n + m  # theta offsets
    pre = Kp is not None
    # input deviations dU = Tu dx0 + Su V
    if Kp is not None:
        Kblk = np.kron(np.eye(N), Kp)
        Tu = -Kblk @ T[: N * n]
        Su = np.eye(nu) - Kblk @ S[: N * n]
    else:
        Tu = np.zeros((nu, n))
        Su = np.eye(nu)
    E1 = np.zeros((nu, m))
    E1[:m] = np.eye(m)
    DSu, DTu = Dm @ Su, Dm @ Tu
    H = np.zeros((nz, nz))
    H[:nu, :nu] = 2.0 * (S.T @ Qbar @ S + Su.T @ Rbar @ Su + DSu.T @ Rd_bar @ DSu)
    H[nu:, nu:] = 2.0 * rho_q * np.eye(ns)
    H = 0.5 * (H + H.T)
    # f = 2 (S^T Qbar T + Su^T Rbar Tu + DSu^T Rd DTu) dx0 + 2 DSu^T Rd E1 (u_r - u_prev)
    Mf = np.zeros((nz, ntheta))
    cf = np.zeros(nz)
    Mf[:nu, jdx : jdx + n] = 2.0 * (S.T @ Qbar @ T + Su.T @ Rbar @ Tu + DSu.T @ Rd_bar @ DTu)
    W = 2.0 * DSu.T @ Rd_bar @ E1
    Mf[:nu, jur : jur + m] = W
    Mf[:nu, jup : jup + m] = -W
    cf[nu:] = rho_l
    # simple bounds: u_min - u_r <= v_k <= u_max - u_r (unless prestabilized) ; eps >= 0
    Mub = np.zeros((nz, ntheta))
    Mlb = np.zeros((nz, ntheta))
    if pre:
        cub = np.concatenate([np.full(nu, np.inf), np.full(ns, np.inf)])
        clb = np.concatenate([np.full(nu, -np.inf), np.zeros(ns)])
    else:
        cub = np.concatenate([np.tile(u_max, N), np.full(ns, np.inf)])
        clb = np.concatenate([np.tile(u_min, N), np.zeros(ns)])
        for k in range(N):
            Mub[k * m : (k + 1) * m, jur : jur + m] = -np.eye(m)  # zeroed below where inf
            Mlb[k * m : (k + 1) * m, jur : jur + m] = -np.eye(m)
    var = "v" if pre else "u"
    names = [f"{var}[{i}] k={k}" for k in range(N) for i in range(m)]
    names += [f"eps {j}" for j in range(ns)]
    rows, Mu_rows, Ml_rows, cu_rows, cl_rows = [], [], [], [], []

    def add(r, mu, ml, cu, cl, name):
        rows.append(r)
        Mu_rows.append(mu)
        Ml_rows.append(ml)
        cu_rows.append(cu)
        cl_rows.append(cl)
        names.append(name)

    if pre:  # input bounds as rows: u_min - u_r <= Tu_k dx0 + Su_k V <= u_max - u_r
        for k in range(N):
            for i in range(m):
                if not (np.isfinite(u_min[i]) or np.isfinite(u_max[i])):
                    continue
                r = np.zeros(nz)
                r[:nu] = Su[k * m + i]
                mu = np.zeros(ntheta)
                mu[jdx : jdx + n] = -Tu[k * m + i]
                mu[jur + i] = -1.0
                add(r, mu, mu, u_max[i], u_min[i], f"u[{i}] k={k}")
    # rate rows: du_min - E1 w - DTu dx0 <= DSu V <= du_max - E1 w - DTu dx0
    for k in range(N):
        for i in range(m):
            if not (np.isfinite(du_min[i]) or np.isfinite(du_max[i])):
                continue
            r = np.zeros(nz)
            r[:nu] = DSu[k * m + i]
            mu = np.zeros(ntheta)
            mu[jdx : jdx + n] = -DTu[k * m + i]
            if k == 0:
                mu[jur + i] = -1.0
                mu[jup + i] = 1.0
            add(r, mu, mu, du_max[i], du_min[i], f"du[{i}] k={k}")
    # state rows: Gx (x_r + T_k dx0 + S_k V) + Gu (u_r + Tu_k dx0 + Su_k V) <= g (+ eps)
    pure = np.all(Gu == 0.0, axis=1) if nrow_s else np.zeros(0, bool)
    for j in range(nrow_s):
        ks = range(1, N + 1) if pure[j] else range(N)
        for k in ks:
            r = np.zeros(nz)
            r[:nu] = Gx[j] @ S[k * n : (k + 1) * n]
            mu = np.zeros(ntheta)
            mu[jdx : jdx + n] = -Gx[j] @ T[k * n : (k + 1) * n]
            if k < N:
                r[:nu] += Gu[j] @ Su[k * m : (k + 1) * m]
                mu[jdx : jdx + n] -= Gu[j] @ Tu[k * m : (k + 1) * m]
            if soft:
                r[nu + j] = -1.0
            mu[jxr : jxr + n] = -Gx[j]
            mu[jur : jur + m] = -Gu[j]
            add(r, mu, np.zeros(ntheta), g[j], -np.inf, f"state row {j} k={k}")
    nr = len(rows)
    G = np.array(rows).reshape(nr, nz)
    Mu = np.vstack([Mub, np.array(Mu_rows).reshape(nr, ntheta)])
    Ml = np.vstack([Mlb, np.array(Ml_rows).reshape(nr, ntheta)])
    cu = np.concatenate([cub, np.array(cu_rows, dtype=float)])
    cl = np.concatenate([clb, np.array(cl_rows, dtype=float)])
    Mu[~np.isfinite(cu)] = 0.0
    Ml[~np.isfinite(cl)] = 0.0
    M = np.vstack([Mf, Mu, Ml])
    c = np.concatenate([cf, cu, cl])
    return CondensedQP(
        H=H, G=G, M=M, c=c, nu=nu, nslack=ns, names=tuple(names), soft=soft, Tu=Tu, Su=Su, m=m
    )


def _sparse(A, B, Q, R, P, Rd, Dm, n, m, N, cq: CondensedQP, Gx, Gu, g) -> SparseQP:
    """Sparse form with the states as variables, same constraints as ``cq``."""
    nu, ns = N * m, cq.nslack
    nx = N * n
    nz = nu + nx + ns
    ntheta = 2 * n + 2 * m
    jdx, jxr, jur, jup = 0, n, 2 * n, 2 * n + m
    Rbar = np.kron(np.eye(N), R)
    Rd_bar = np.kron(np.eye(N), Rd)
    Hu = 2.0 * (Rbar + Dm.T @ Rd_bar @ Dm)
    Qx = sp.block_diag([sp.kron(sp.eye(N - 1), Q), P]) if N > 1 else sp.csc_matrix(P)
    Pm = sp.block_diag([sp.csc_matrix(Hu), 2.0 * Qx, 2.0 * cq.H[cq.nu :, cq.nu :]], format="csc")
    # q: rate part as in condensed, slack rho_l
    nzc = cq.nz
    Mq = np.zeros((nz, ntheta))
    cqv = np.zeros(nz)
    E1 = np.zeros((nu, m))
    E1[:m] = np.eye(m)
    W = 2.0 * Dm.T @ Rd_bar @ E1
    Mq[:nu, jur : jur + m] = W
    Mq[:nu, jup : jup + m] = -W
    cqv[nu + nx :] = cq.c[nu:nzc]
    # dynamics: dx_{k+1} - A dx_k - B v_k = 0 ; k = 0: dx_1 - B v_0 = A dx0
    Aeq = sp.lil_matrix((nx, nz))
    for k in range(N):
        r0 = k * n
        Aeq[r0 : r0 + n, nu + r0 : nu + r0 + n] = np.eye(n)
        Aeq[r0 : r0 + n, k * m : (k + 1) * m] = -B
        if k > 0:
            Aeq[r0 : r0 + n, nu + r0 - n : nu + r0] = -A
    Meq = np.zeros((nx, ntheta))
    Meq[:n, jdx : jdx + n] = A
    # simple bounds on v and eps (identity rows), from the condensed data
    Ib = sp.lil_matrix((nu + ns, nz))
    for i in range(nu):
        Ib[i, i] = 1.0
    for j in range(ns):
        Ib[nu + j, nu + nx + j] = 1.0
    # general rows: rate rows identical (only v); state rows in terms of dx_k, v_k
    nsimple = nzc
    Gr, Mu_r, Ml_r, cu_r, cl_r = [], [], [], [], []
    row = nsimple
    names = cq.names
    Mu_c = cq.M[nzc : nzc + cq.G.shape[0] + nzc]
    Ml_c = cq.M[nzc + cq.G.shape[0] + nzc :]
    cu_c = cq.c[nzc : 2 * nzc + cq.G.shape[0]]
    cl_c = cq.c[2 * nzc + cq.G.shape[0] :]
    for idx in range(cq.G.shape[0]):
        name = names[nsimple + idx]
        i_c = nsimple + idx
        r = np.zeros(nz)
        mu = Mu_c[i_c].copy()
        ml = Ml_c[i_c].copy()
        if name.startswith("du"):
            r[:nu] = cq.G[idx, :nu]
        else:
            j = int(name.split()[2])
            k = int(name.split("k=")[1])
            if k >= 1:
                r[nu + (k - 1) * n : nu + k * n] = Gx[j]
            if k < N:
                r[k * m : (k + 1) * m] = Gu[j]
            if ns:
                r[nu + nx + j] = -1.0
            mu = np.zeros(ntheta)
            if k == 0:
                mu[jdx : jdx + n] = -Gx[j]
            mu[jxr : jxr + n] = -Gx[j]
            mu[jur : jur + m] = -Gu[j]
        Gr.append(r)
        Mu_r.append(mu)
        Ml_r.append(ml)
        cu_r.append(cu_c[i_c])
        cl_r.append(cl_c[i_c])
        row += 1
    nr = len(Gr)
    Gs = sp.csr_matrix(np.array(Gr).reshape(nr, nz))
    Aall = sp.vstack([Aeq.tocsr(), Ib.tocsr(), Gs], format="csc")
    Mu = np.vstack([Meq, Mu_c[:nsimple], np.array(Mu_r).reshape(nr, ntheta)])
    Ml = np.vstack([Meq, Ml_c[:nsimple], np.array(Ml_r).reshape(nr, ntheta)])
    cu = np.concatenate([np.zeros(nx), cu_c[:nsimple], np.array(cu_r, dtype=float)])
    cl = np.concatenate([np.zeros(nx), cl_c[:nsimple], np.array(cl_r, dtype=float)])
    Mu[~np.isfinite(cu)] = 0.0
    Ml[~np.isfinite(cl)] = 0.0
    M = np.vstack([Mq, Mu, Ml])
    c = np.concatenate([cqv, cu, cl])
    return SparseQP(P=Pm, A=Aall, M=M, c=c, nu=nu)


def _target(sys, Bd, Cd, tracked_idx, Wy, xl, xh, u_min, u_max, Gx, Gu, g) -> TargetSelection:
    n, m = sys.nstates, sys.ninputs
    E = np.hstack([np.eye(n) - sys.A, -sys.B])
    Ct = np.hstack([sys.C[tracked_idx], sys.D[tracked_idx]])
    Cdt = Cd[tracked_idx]
    # particular solution of E z = Bd d and null-space parametrization z = zp + Z w
    Epinv = np.linalg.pinv(E)
    _U, s, Vt = np.linalg.svd(E)
    rank = int(np.sum(s > max(E.shape) * np.finfo(float).eps * (s[0] if s.size else 1.0)))
    Z = Vt[rank:].T
    Wh = np.linalg.cholesky(Wy).T  # Wy = Wh^T Wh
    CZ = Wh @ Ct @ Z
    CZp = np.linalg.pinv(CZ)
    # w = CZp Wh (y - Cdt d - Ct Epinv Bd d)
    Zy = Z @ CZp @ Wh
    Zd = Epinv @ Bd - Z @ CZp @ Wh @ (Cdt + Ct @ Epinv @ Bd)
    lo = np.concatenate([xl, u_min])
    hi = np.concatenate([xh, u_max])
    Fz = np.hstack([Gx, Gu]) if g.size else np.zeros((0, n + m))
    scale = max(1.0, float(np.linalg.norm(Ct.T @ Wy @ Ct, 2)))
    return TargetSelection(
        Z=Z,
        Ep=Epinv,
        Zy=Zy,
        Zd=Zd,
        E=E,
        Bd=Bd,
        Ct=Ct,
        Cdt=Cdt,
        Wy=Wy,
        lo=lo,
        hi=hi,
        Fz=Fz,
        fz=g,
        reg=1e-10 * scale,
    )


def _require_finite(N: int, **arrays: np.ndarray) -> None:
    """NonFiniteError with the fix when a design array left the float range."""
    for name, a in arrays.items():
        if not np.all(np.isfinite(a)):
            raise NonFiniteError(
                f"the MPC problem overflows floating point ({name} has entries beyond 1e308 "
                f"or NaN): the weights times the predictions over N = {N} steps "
                "are too large; scale the weights Q, R, P, R_rate down together, rescale the "
                "model (units), or shorten the horizon."
            )


def mpc(
    sys: StateSpace,
    Q: ArrayLike,
    R: ArrayLike,
    horizon: int,
    *,
    P: ArrayLike | None = None,
    R_rate: ArrayLike | None = None,
    u_min: ArrayLike | None = None,
    u_max: ArrayLike | None = None,
    du_min: ArrayLike | None = None,
    du_max: ArrayLike | None = None,
    x_min: ArrayLike | None = None,
    x_max: ArrayLike | None = None,
    y_min: ArrayLike | None = None,
    y_max: ArrayLike | None = None,
    F_x: ArrayLike | None = None,
    F_u: ArrayLike | None = None,
    f: ArrayLike | None = None,
    soft: bool = False,
    slack_quadratic: float = 1e4,
    slack_linear: float = 1e5,
    tracked: Sequence[str] | None = None,
    output_weight: ArrayLike | None = None,
    disturbance: str | None = None,
    disturbance_channels: Sequence[str] | None = None,
    prestabilize: bool | None = None,
) -> MPCDesign:
    """Design a linear MPC (see the module docstring for the problem solved).

    Parameters
    ----------
    sys : StateSpace
        Discrete model (dt > 0), about the operating point (deviation variables).
    Q : (n, n) array_like
        Stage state weight, symmetric positive semidefinite.
    R : (m, m) array_like
        Input weight, symmetric positive definite.
    horizon : int
        N >= 1 steps.
    P : (n, n) array_like, optional
        Terminal weight; default the DARE solution of (A, B, Q, R) (002 section 4.2).
    R_rate : (m, m) array_like, optional
        Weight on ``u_k - u_{k-1}`` (symmetric positive semidefinite).
    u_min, u_max, du_min, du_max : scalar or (m,) array_like, optional
        Hard input and input-rate bounds (per step).
    x_min, x_max : scalar or (n,) array_like, optional
        State bounds (inf entries for none).
    y_min, y_max : scalar or (p,) array_like, optional
        Bounds on ``y = C x + D u`` (the model output, without disturbance).
    F_x, F_u, f : array_like, optional
        General polytope ``F_x x + F_u u <= f`` at every stage.
    soft : bool
        Soften the state, output and polytope rows (one slack per row, shared over the
        horizon, cost ``slack_quadratic eps^2 + slack_linear eps``); inputs stay hard.
        With ``soft=False`` the law still falls back to this soft problem when the
        hard one is infeasible.
    slack_quadratic, slack_linear : float
        Slack weights (> 0 and >= 0). A linear weight above the constraint multipliers
        makes the softening exact (the hard solution whenever it exists).
    tracked : sequence of str, optional
        Outputs the reference applies to (default all outputs of ``sys``).
    output_weight : (q, q) array_like, optional
        Weight W_y of the target selection when the references cannot all be met.
    disturbance : {None, "input", "output"}
        Constant disturbance model for offset-free tracking
        (:func:`~rotorlab.linear.with_input_disturbance` /
        :func:`~rotorlab.linear.with_output_disturbance`).
    disturbance_channels : sequence of str, optional
        The inputs (or outputs) the disturbance enters (default all).
    prestabilize : bool, optional
        Condense with the moves ``u_k - u_r = -K dx_k + v_k`` (K the terminal LQR gain),
        which keeps H well conditioned on unstable models over long horizons; the input
        bounds then become general rows. Default: only when ``rho(A)^N > 1e3``.

    Returns
    -------
    MPCDesign

    Raises
    ------
    RotorlabError
        A subclass naming the argument and the fix for every malformed argument (wrong
        shapes or types, NaN, complex entries, unknown names, a lower bound of +inf, a
        horizon whose dense matrices would exceed :data:`MAX_DENSE_ENTRIES`), and
        :class:`~rotorlab.errors.NonFiniteError` when valid inputs still overflow the
        float range (predictions ``A^k`` or weighted products beyond 1e308).
    """
    sys = check_system("mpc", sys)
    if sys.dt is None:
        raise DomainError(
            "mpc needs a discrete model; discretize first, e.g. sys.discretize(0.01, method='zoh')."
        )
    n, m = sys.nstates, sys.ninputs
    N = _horizon(horizon, n, m)
    q = weight_matrix("Q", Q, n, definite=False, what="state weight").matrix
    r = weight_matrix("R", R, m, definite=True, what="input weight").matrix
    rd = (
        np.zeros((m, m))
        if R_rate is None
        else weight_matrix("R_rate", R_rate, m, definite=False, what="input-rate weight").matrix
    )
    if not (disturbance is None or isinstance(disturbance, str)) or (
        disturbance not in DISTURBANCES
    ):
        raise InvalidOptionError(
            f"disturbance must be None, 'input' or 'output', got {_short(disturbance)}."
        )
    soft = bool(_flag("soft", soft))
    prestabilize = _flag("prestabilize", prestabilize, allow_none=True)
    rq = _weight_number("slack_quadratic", slack_quadratic, positive=True)
    rl = _weight_number("slack_linear", slack_linear, positive=False)
    names = (
        list(sys.outputs)
        if tracked is None
        else _name_list("tracked", tracked, sys.outputs, "output")
    )
    if disturbance == "input":
        chans = (
            None
            if disturbance_channels is None
            else _name_list("disturbance_channels", disturbance_channels, sys.inputs, "input")
        )
        aug = with_input_disturbance(sys, chans)
    elif disturbance == "output":
        chans = (
            None
            if disturbance_channels is None
            else _name_list("disturbance_channels", disturbance_channels, sys.outputs, "output")
        )
        aug = with_output_disturbance(sys, chans)
    else:
        aug = sys
    nd = aug.nstates - n
    Bd = aug.A[:n, n:]
    Cd = aug.C[:, n:]
    umin, umax = _bounds("u_min", u_min, "u_max", u_max, m)
    dumin, dumax = _bounds("du_min", du_min, "du_max", du_max, m)
    Gx, Gu, g, xl, xh = _state_rows(sys, x_min, x_max, y_min, y_max, F_x, F_u, f)
    tidx = sys.output_index(names)
    Wy = (
        np.eye(len(tidx))
        if output_weight is None
        else weight_matrix(
            "output_weight", output_weight, len(tidx), definite=True, what="target output weight"
        ).matrix
    )
    if P is None:
        Pm = lqr(sys, q, r).P
    else:
        Pm = weight_matrix("P", P, n, definite=False, what="terminal weight").matrix
    T, S = prediction_matrices(sys.A, sys.B, N)
    # Every input is valid here, but the products below can still leave the float range
    # (weights near MAX_WEIGHT times predictions that grow over the horizon): computed
    # quietly, then refused by _require_finite with the fix.
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        K = np.linalg.solve(r + sys.B.T @ Pm @ sys.B, sys.B.T @ Pm @ sys.A)
        _require_finite(N, K=K)
        Qbar = np.kron(np.eye(N + 1), q)
        Qbar[N * n :, N * n :] = Pm
        Rbar = np.kron(np.eye(N), r)
        Rd_bar = np.kron(np.eye(N), rd)
        Dm = _diff_matrix(N, m)
        rest = (Qbar, Rbar, Rd_bar, Dm, n, m, N, umin, umax, dumin, dumax, Gx, Gu, g)
        plain = (sys.A, T, S, *rest)
        rho = float(np.max(np.abs(np.linalg.eigvals(sys.A))))
        if prestabilize is None:
            prestabilize = N * np.log10(max(rho, 1e-300)) > 3.0
        if prestabilize:
            Tk, Sk = prediction_matrices(sys.A - sys.B @ K, sys.B, N)
            args, Kp = (sys.A, Tk, Sk, *rest), K
        else:
            args, Kp = plain, None
        cq = _condensed(*args, soft=soft, rho_q=rq, rho_l=rl, Kp=Kp)
        cq_soft = None
        if g.size and not soft:
            cq_soft = _condensed(*args, soft=True, rho_q=rq, rho_l=rl, Kp=Kp)
        cq_plain = cq if Kp is None else _condensed(*plain, soft=soft, rho_q=rq, rho_l=rl)
        sq = _sparse(sys.A, sys.B, q, r, Pm, rd, Dm, n, m, N, cq_plain, Gx, Gu, g)
        for c in (cq, cq_soft, cq_plain):
            if c is not None:
                _require_finite(N, H=c.H, G=c.G, M=c.M, Tu=c.Tu, Su=c.Su)
                _require_finite(N, c=np.where(np.isinf(c.c), 0.0, c.c))
        _require_finite(N, sparse_M=sq.M, sparse_P=sq.P.data, sparse_A=sq.A.data)
        try:
            tgt = _target(sys, Bd, Cd, tidx, Wy, xl, xh, umin, umax, Gx, Gu, g)
        except np.linalg.LinAlgError as exc:
            raise NonFiniteError(
                f"the target selection (002 eq. 4.9) could not be factored ({exc}): the model "
                "is numerically too badly scaled; rescale its states and inputs (units)."
            ) from None
        _require_finite(N, Zy=tgt.Zy, Zd=tgt.Zd, Ep=tgt.Ep, Z=tgt.Z)
    return MPCDesign(
        sys=sys,
        augmented=aug,
        horizon=N,
        Q=q,
        R=r,
        P=Pm,
        R_rate=rd,
        K=K,
        T=T,
        S=S,
        condensed=cq,
        condensed_soft=cq_soft,
        sparse=sq,
        target=tgt,
        u_min=umin,
        u_max=umax,
        du_min=dumin,
        du_max=dumax,
        Gx=Gx,
        Gu=Gu,
        g=g,
        tracked=tuple(names),
        disturbance=disturbance,
        nd=nd,
    )
