"""Reference tracking: equilibrium gains (Nx, Nu) and static feedforward gains.

Three ways to make the output ``y = C x + D u`` follow a constant reference ``r``:

1. **Equilibrium parametrisation** (reference 000 "G", reference 004 eq. 10-11):
   :func:`tracking_gains` solves ``W [Nx; Nu] = [0; I]`` with::

       W = [[A - I, B], [C_s, D_s]]   (discrete)      W = [[A, B], [C_s, D_s]]   (continuous)

   (``C_s, D_s`` the rows of the tracked outputs), so ``(x_eq, u_eq) = (Nx r, Nu r)`` is
   an equilibrium whose output is ``r``; the law is ``u = u_eq - K (x - x_eq)`` for any
   stabilising K. When W is wide (more inputs than tracked outputs) the solutions form
   a family and the minimum-norm one (pseudo-inverse, as 004 does) is returned; when W
   is tall but of full column rank the least-squares solution is exact and unique.

2. **Reference gain** (reference 000): for the law ``u = -K x + F r``,
   :func:`reference_gain` returns ``F = ((C_s - D_s K) E + D_s)^+`` with
   ``E = (I - A + B K)^-1 B`` (discrete) or ``E = (B K - A)^-1 B`` (continuous). 000
   writes ``u = K x`` (its K is the negative of rotorlab's): ``F = ((C + D K000) E + D)^+``
   with ``E = -(A + B K000 - I)^-1 B`` is the same formula.

3. **Feedforward** (reference 001 eq. 36-44): :func:`feedforward_gain` returns
   ``P = (C (B K - A)^-1 B)^-1`` for the continuous law ``u = P r - K x`` with ``D = 0``;
   it equals :func:`reference_gain` there.

Trackability. The outputs reachable at an equilibrium are ``S z`` with
``S = [C_s, D_s] N`` and ``N`` an orthonormal basis of the null space of the top block
``[A - I, B]`` (``[A, B]`` continuous): ``S`` is the static gain from the free
equilibrium coordinates to the tracked outputs (it equals ``C_s (I - A)^-1 B + D_s``
when ``I - A`` is invertible, but also works with integrators). Every reference is
reachable exactly when ``rank S = q``; otherwise :class:`RankDeficientTrackingError`
names the outputs that take part in the unreachable output directions (the left
singular vectors of ``S`` with zero singular value), i.e. the outputs that cannot be
tracked independently. Ranks use singular values above ``max(shape) * eps * ||W||_2``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import as_matrix, as_vector, frozen
from rotorlab.errors import (
    DimensionError,
    DomainError,
    InvalidNamesError,
    RankDeficientTrackingError,
)
from rotorlab.linear.analysis import is_stable_eigenvalue
from rotorlab.linear.statespace import StateSpace, require_statespace

__all__ = [
    "TrackingGains",
    "feedforward_gain",
    "reference_gain",
    "tracking_gains",
]

_EPS = float(np.finfo(float).eps)
_DIRECTION_TOL = 1e-6  # an output "takes part" in a unit direction above this weight


@dataclass(frozen=True)
class TrackingGains:
    """Equilibrium gains: ``x_eq = Nx r``, ``u_eq = Nu r`` has output ``r``.

    Attributes
    ----------
    Nx : (n, q) ndarray
        Reference-to-equilibrium-state gain.
    Nu : (m, q) ndarray
        Reference-to-equilibrium-input gain.
    outputs : tuple of str
        Names of the q tracked outputs, in the order of the reference vector.
    """

    Nx: np.ndarray
    Nu: np.ndarray
    outputs: tuple[str, ...]

    def __post_init__(self) -> None:
        names = tuple(self.outputs)
        q = len(names)
        if not all(isinstance(s, str) and s for s in names) or len(set(names)) != q:
            raise InvalidNamesError(f"outputs must be unique non-empty strings, got {names!r}.")
        nx = as_matrix("Nx", self.Nx, (None, q))
        nu = as_matrix("Nu", self.Nu, (None, q))
        object.__setattr__(self, "Nx", frozen(nx.copy()))
        object.__setattr__(self, "Nu", frozen(nu.copy()))
        object.__setattr__(self, "outputs", names)

    def equilibrium(self, r: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``(x_eq, u_eq) = (Nx r, Nu r)`` for a reference ``r`` of the tracked outputs."""
        rv = as_vector("r", r, len(self.outputs))
        return self.Nx @ rv, self.Nu @ rv


def tracking_gains(sys: StateSpace, outputs: Sequence[str] | None = None) -> TrackingGains:
    """Solve ``W [Nx; Nu] = [0; I]`` for the equilibrium that puts the outputs at ``r``.

    Parameters
    ----------
    sys : StateSpace
        Continuous (``W = [[A, B], [C_s, D_s]]``) or discrete
        (``W = [[A - I, B], [C_s, D_s]]``).
    outputs : sequence of str, optional
        Names of the outputs to track (default: all), in reference order.

    Returns
    -------
    TrackingGains
        ``Nx`` (n x q), ``Nu`` (m x q); minimum-norm when the equilibrium is not unique.

    Raises
    ------
    RankDeficientTrackingError
        When some reference cannot be reached by any equilibrium; the message names the
        outputs that cannot be tracked independently.
    """
    require_statespace("tracking_gains", sys)
    idx = _output_indices(sys, outputs)
    names = tuple(sys.outputs[i] for i in idx)
    n, m = sys.nstates, sys.ninputs
    q = len(idx)
    Cs, Ds = sys.C[idx, :], sys.D[idx, :]
    top = np.hstack([sys.A - np.eye(n) if sys.is_discrete else sys.A, sys.B])
    W = np.vstack([top, np.hstack([Cs, Ds])])
    tol = max(W.shape) * _EPS * max(float(np.linalg.norm(W, 2)), _EPS)
    # Orthonormal basis N of the equilibria {(x, u): top @ (x, u) = 0}.
    _, sv_top, vt = np.linalg.svd(top, full_matrices=True)
    rank_top = int(np.sum(sv_top > tol))
    N = vt[rank_top:, :].T
    S = np.hstack([Cs, Ds]) @ N
    _check_static_gain(S, tol, names, sys.inputs, "the equilibria")
    rhs = np.vstack([np.zeros((n, q)), np.eye(q)])
    G, *_ = np.linalg.lstsq(W, rhs, rcond=None)
    return TrackingGains(Nx=G[:n, :], Nu=G[n : n + m, :], outputs=names)


def reference_gain(
    sys: StateSpace, K: ArrayLike, *, outputs: Sequence[str] | None = None
) -> np.ndarray:
    """Reference gain F for ``u = -K x + F r`` with unit static gain (reference 000).

    ``F = ((C_s - D_s K) E + D_s)^+`` with ``E = (I - A + B K)^-1 B`` (discrete) or
    ``E = (B K - A)^-1 B`` (continuous), so that at the closed-loop equilibrium for a
    constant ``r`` the tracked outputs equal ``r``. The pseudo-inverse gives the
    minimum-norm F when there are more inputs than tracked outputs.

    Parameters
    ----------
    sys : StateSpace
    K : (m, n) array_like
        Stabilising state-feedback gain, rotorlab sign (``u = -K x``; 000's K is ``-K``).
    outputs : sequence of str, optional
        Outputs to track (default all), in reference order.

    Returns
    -------
    F : (m, q) ndarray

    Raises
    ------
    DomainError
        If ``A - B K`` is not stable (the static gain would never be reached).
    RankDeficientTrackingError
        If the closed-loop static gain to the tracked outputs has rank < q.
    """
    idx = _output_indices(sys, outputs)
    names = tuple(sys.outputs[i] for i in idx)
    k, E, cond = _closed_loop_static(sys, K)
    Cs, Ds = sys.C[idx, :], sys.D[idx, :]
    X = (Cs - Ds @ k) @ E + Ds
    tol = max(X.shape) * _EPS * max(float(np.linalg.norm(X, 2)), _EPS) * max(1.0, cond)
    _check_static_gain(X, tol, names, sys.inputs, "the closed loop")
    return np.linalg.pinv(X)


def feedforward_gain(
    sys: StateSpace, K: ArrayLike, *, outputs: Sequence[str] | None = None
) -> np.ndarray:
    """Reference 001's feedforward ``P = (C (B K - A)^-1 B)^-1`` for ``u = P r - K x``.

    Continuous systems with no feedthrough to the tracked outputs and as many tracked
    outputs as inputs (001 eq. 44). It equals :func:`reference_gain` there; use that for
    discrete systems, feedthrough, or non-square cases.

    Parameters
    ----------
    sys : StateSpace
        Continuous-time system.
    K : (m, n) array_like
        Stabilising gain, rotorlab sign (``u = -K x``, as 001's eq. 36).
    outputs : sequence of str, optional
        Outputs to track (default all); there must be exactly m of them.

    Returns
    -------
    P : (m, m) ndarray

    Raises
    ------
    DomainError
        Discrete system, nonzero D on the tracked outputs, or unstable ``A - B K``.
    DimensionError
        Number of tracked outputs different from the number of inputs.
    RankDeficientTrackingError
        If ``C (B K - A)^-1 B`` is singular (names the outputs involved).
    """
    if sys.is_discrete:
        raise DomainError(
            "feedforward_gain() is reference 001's continuous-time formula; for a discrete "
            "system use reference_gain(), which uses E = (I - A + B K)^-1 B."
        )
    idx = _output_indices(sys, outputs)
    names = tuple(sys.outputs[i] for i in idx)
    if np.any(sys.D[idx, :] != 0.0):
        raise DomainError(
            f"feedforward_gain() assumes y = C x, but D is nonzero for the outputs {names}; "
            "use reference_gain(), which includes the feedthrough."
        )
    if len(idx) != sys.ninputs:
        raise DimensionError(
            f"P = (C (B K - A)^-1 B)^-1 needs as many tracked outputs as inputs; got "
            f"{len(idx)} outputs {names} and {sys.ninputs} inputs {sys.inputs}. Use "
            "reference_gain() (pseudo-inverse) or choose outputs=..."
        )
    _, E, cond = _closed_loop_static(sys, K)
    X = sys.C[idx, :] @ E
    tol = max(X.shape) * _EPS * max(float(np.linalg.norm(X, 2)), _EPS) * max(1.0, cond)
    _check_static_gain(X, tol, names, sys.inputs, "the closed loop")
    return np.linalg.solve(X, np.eye(len(idx)))


# ---------------------------------------------------------------------------- internals
def _output_indices(sys: StateSpace, outputs: Sequence[str] | None) -> list[int]:
    if outputs is None:
        idx = list(range(sys.noutputs))
    else:
        if isinstance(outputs, str):
            raise InvalidNamesError(
                f"outputs must be a sequence of names, got the string {outputs!r}; write "
                f"[{outputs!r}]."
            )
        try:
            outputs = list(outputs)
        except TypeError:
            raise InvalidNamesError(
                f"outputs must be a sequence of output names, got {type(outputs).__name__}; "
                f"the outputs are {list(sys.outputs)}."
            ) from None
        idx = sys.output_index(outputs)
        if len(set(idx)) != len(idx):
            raise InvalidNamesError(f"outputs must not repeat names, got {list(outputs)}.")
    if not idx:
        raise InvalidNamesError("choose at least one output to track.")
    return idx


def _closed_loop_static(sys: StateSpace, K: ArrayLike) -> tuple[np.ndarray, np.ndarray, float]:
    """K as a matrix, E (the closed-loop state static gain from u) and cond of its solve."""
    n, m = sys.nstates, sys.ninputs
    k = as_matrix("K", K, (m, n))
    acl = sys.A - sys.B @ k
    lam = np.linalg.eigvals(acl)
    if not np.all(is_stable_eigenvalue(lam, sys.dt)):
        region = "|z| < 1" if sys.is_discrete else "Re(s) < 0"
        bad = lam[~is_stable_eigenvalue(lam, sys.dt)]
        raise DomainError(
            f"A - B K has the poles {np.round(bad, 6).tolist()} outside {region}: the "
            "closed loop never settles, so no static reference gain exists. Use a "
            "stabilising K (rotorlab sign u = -K x; 000 writes u = +K x)."
        )
    M = (np.eye(n) - acl) if sys.is_discrete else -acl
    E = np.linalg.solve(M, sys.B)
    return k, E, float(np.linalg.cond(M))


def _check_static_gain(
    S: np.ndarray,
    tol: float,
    names: tuple[str, ...],
    inputs: tuple[str, ...],
    what: str,
) -> None:
    """Raise RankDeficientTrackingError if the q x k static gain S has rank < q."""
    q = S.shape[0]
    if S.shape[1] == 0:
        u_mat, sv = np.eye(q), np.zeros(0)
    else:
        u_mat, sv, _ = np.linalg.svd(S, full_matrices=True)
    rank = int(np.sum(sv > tol))
    if rank == q:
        return
    null = u_mat[:, rank:]
    weight = np.linalg.norm(null, axis=1)
    bad = [names[i] for i in range(q) if weight[i] > _DIRECTION_TOL]
    combos = []
    for j in range(null.shape[1]):
        v = null[:, j]
        v = v / v[np.argmax(np.abs(v))]
        terms = [f"{v[i]:+.3g}*{names[i]}" for i in range(q) if abs(v[i]) > _DIRECTION_TOL]
        combos.append(" ".join(terms))
    raise RankDeficientTrackingError(
        f"the outputs {bad} cannot be tracked independently: the static gain of {what} "
        f"from the inputs {list(inputs)} to the tracked outputs {list(names)} has rank "
        f"{rank} < {q} (singular values {np.array2string(sv, precision=3)}), so no "
        f"equilibrium can set the output combination(s) {combos}. Track fewer outputs "
        "(outputs=[...]) or add an input that moves them."
    )
