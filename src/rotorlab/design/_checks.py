"""Validation shared by the Riccati designs (private).

Weights and covariances
-----------------------
:func:`weight_matrix` turns a user weight (LQR ``Q``, ``R``; Kalman ``Qw``, ``Rv``) into a
symmetric float matrix and its eigendecomposition, or raises:

- :class:`~rotorlab.errors.DimensionError` for a wrong shape. A scalar is accepted only
  for a 1 x 1 weight; a 1-D array is refused (is it a diagonal? a row?), the message
  says to write ``np.diag([...])``.
- :class:`~rotorlab.errors.NonFiniteError` for NaN / inf.
- :class:`~rotorlab.errors.ParameterError` for a complex entry (never cast to real; see
  :func:`rotorlab._arrays.real_array`).
- :class:`~rotorlab.errors.InvalidWeightError` when the matrix is not symmetric to a
  relative tolerance of ``1e-10`` (largest |M - M^T| entry over the largest |M| entry;
  below that the asymmetry is round-off and the matrix is symmetrized), not positive
  semidefinite (smallest eigenvalue below ``-1e-10 * max|eig|``), or, when definite
  is required, not positive definite (smallest eigenvalue at most
  ``10 * n * eps * max|eig|``, i.e. numerically singular).

Systems
-------
:func:`check_system` requires a :class:`~rotorlab.linear.StateSpace` with at least one
state (and input), whose matrix entries are at most :data:`MAX_SYSTEM_ENTRY` (1e150) in
magnitude: the designs multiply two entries (``A^T P A``, ``A^k B``), which then stay in
the float range; larger entries raise :class:`~rotorlab.errors.ParameterError` saying
to rescale the states and inputs.

Stabilizability and detectability, cheaply
------------------------------------------
:func:`unstable_uncontrollable_modes` returns the eigenvalues of A that are not strictly
stable and that B cannot move. It needs one eigendecomposition of A: an eigenvalue that
is strictly stable needs no test; a simple (isolated) eigenvalue with left eigenvector w
passes when ``||w^H B|| / (||w|| ||B||) > 1e-6``, far above the ``1e-9`` PBH threshold of
:mod:`rotorlab.linear.analysis`. Anything else (a repeated eigenvalue, an
ill-conditioned eigenvector matrix, a small ``w^H B``) is decided by the full SVD-based
PBH test of :func:`rotorlab.linear.controllability`, so the verdict is the one
:func:`rotorlab.linear.is_stabilizable` gives, but the common case costs one ``eig``.
Detectability of (C, A) is the same test on (A^T, C^T).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import check_finite, frozen, real_array
from rotorlab.errors import ArgumentTypeError, DimensionError, InvalidWeightError, ParameterError
from rotorlab.linear.analysis import (
    controllability,
    is_stable_eigenvalue,
    stability_margin,
)
from rotorlab.linear.statespace import StateSpace

__all__ = [
    "Weight",
    "check_system",
    "cross_matrix",
    "format_modes",
    "mode_margin",
    "mode_states",
    "problem_margin",
    "psd_factor",
    "require_semidefinite",
    "result_array",
    "stability_region",
    "symmetric_eig",
    "unstable_uncontrollable_modes",
    "weight_matrix",
]

SYMMETRY_RTOL = 1e-10
SEMIDEFINITE_RTOL = 1e-10
DEFINITE_FACTOR = 10.0  # times n * eps * max|eig|
SCREEN_RTOL = 1e-6
CLUSTER_RTOL = 1e-6
EIGVEC_COND_MAX = 1e8


class Weight(NamedTuple):
    """A validated symmetric matrix with its eigendecomposition (ascending eigenvalues)."""

    matrix: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray

    @property
    def is_definite(self) -> bool:
        """Numerically positive definite (smallest eigenvalue above the singular threshold)."""
        return bool(self.eigenvalues.size == 0 or self.eigenvalues[0] > _definite_threshold(self))


def _definite_threshold(w: Weight) -> float:
    n = w.eigenvalues.size
    scale = float(np.max(np.abs(w.eigenvalues))) if n else 0.0
    return DEFINITE_FACTOR * max(n, 1) * np.finfo(float).eps * scale


#: Largest system matrix entry a design accepts (as :data:`MAX_WEIGHT` for the weights):
#: the Riccati, placement and prediction products of two entries stay below 1.8e308.
MAX_SYSTEM_ENTRY = 1e150


def check_system(func: str, sys: object, *, need_inputs: bool = True) -> StateSpace:
    """Require a rotorlab StateSpace (with at least one input when ``need_inputs``) whose
    matrix entries are at most :data:`MAX_SYSTEM_ENTRY` in magnitude."""
    if not isinstance(sys, StateSpace):
        raise ArgumentTypeError(
            f"{func} expects a rotorlab.linear.StateSpace, got {type(sys).__name__}; build one "
            "with StateSpace(A, B, C, D, dt) or convert with rotorlab.linear.from_control(...)."
        )
    if need_inputs and sys.ninputs == 0:
        raise DimensionError(
            f"{func} needs a system with at least one input; this one has none (B is n x 0)."
        )
    if sys.nstates == 0:
        raise DimensionError(f"{func} needs a system with at least one state; this one has none.")
    for name in ("A", "B", "C", "D"):
        a = getattr(sys, name)
        big = float(np.max(np.abs(a))) if a.size else 0.0
        if big > MAX_SYSTEM_ENTRY:
            raise ParameterError(
                f"{func}: {name} has an entry of magnitude {big:.3g}, above "
                f"{MAX_SYSTEM_ENTRY:.0e}: the design multiplies system matrices and weights "
                "together and would overflow; rescale the states and inputs (change their "
                "units) so that the entries are of moderate size."
            )
    return sys


def _as_square(name: str, value: ArrayLike, n: int, what: str) -> np.ndarray:
    a = real_array(name, value)
    if a.ndim == 0:
        if n != 1:
            raise DimensionError(
                f"{name} ({what}) must be a ({n}, {n}) matrix; a scalar is accepted only when "
                f"the size is 1. For a uniform weight write {float(a):g} * np.eye({n})."
            )
        a = a.reshape(1, 1)
    elif a.ndim == 1:
        raise DimensionError(
            f"{name} ({what}) must be a 2-D ({n}, {n}) matrix, got a 1-D array of length "
            f"{a.shape[0]}; for a diagonal matrix write np.diag([...])."
        )
    elif a.ndim != 2:
        raise DimensionError(
            f"{name} ({what}) must be a 2-D ({n}, {n}) matrix, got shape {a.shape}."
        )
    if a.shape != (n, n):
        raise DimensionError(f"{name} ({what}) must have shape ({n}, {n}), got {a.shape}.")
    check_finite(name, a)
    return a


def symmetric_eig(name: str, a: np.ndarray) -> Weight:
    """Check ``a`` symmetric to :data:`SYMMETRY_RTOL`, symmetrize, and eigendecompose."""
    if np.array_equal(a, a.T):  # exactly symmetric: the common case, no tolerance needed
        w, v = np.linalg.eigh(a)
        return Weight(a, w, v)
    scale = float(np.max(np.abs(a)))
    asym = np.abs(a - a.T)
    worst = float(np.max(asym))
    if worst > SYMMETRY_RTOL * scale:
        i, j = (int(k) for k in np.unravel_index(int(np.argmax(asym)), a.shape))
        raise InvalidWeightError(
            f"{name} must be symmetric: {name}[{i}, {j}] = {a[i, j]:.6g} but "
            f"{name}[{j}, {i}] = {a[j, i]:.6g} (relative asymmetry {worst / scale:.3g} > "
            f"{SYMMETRY_RTOL:g}); pass ({name} + {name}.T) / 2 if you meant its symmetric part."
        )
    s = 0.5 * (a + a.T)
    w, v = np.linalg.eigh(s)
    return Weight(s, w, v)


#: Largest weight or covariance entry accepted: the Riccati pencil forms products of two
#: entries, which stay finite (below 1.8e308) for entries up to 1e150.
MAX_WEIGHT = 1e150


def weight_matrix(name: str, value: ArrayLike, n: int, *, definite: bool, what: str) -> Weight:
    """Validate a symmetric weight / covariance of size ``n`` (see the module docstring).

    ``definite`` demands positive definiteness (R, Rv), else semidefiniteness (Q, Qw).
    ``what`` is a short description used in messages (e.g. "input weight").
    """
    a = _as_square(name, value, n, what)
    big = float(np.max(np.abs(a))) if a.size else 0.0
    if big > MAX_WEIGHT:
        raise InvalidWeightError(
            f"{name} ({what}) has an entry of magnitude {big:.3g}, above {MAX_WEIGHT:.0e}: the "
            "Riccati pencil multiplies weights together and would overflow; scale the "
            "weights down together (LQR gains and Kalman gains depend only on the ratios "
            "of the weights and covariances)."
        )
    w = symmetric_eig(name, a)
    need = "definite" if definite else "semidefinite"
    require_semidefinite(
        name, w, what=what, fix=f"use a positive {need} {what}", need=f"positive {need}"
    )
    if definite and not w.is_definite:
        lam = w.eigenvalues
        raise InvalidWeightError(
            f"{name} ({what}) must be positive definite: its smallest eigenvalue is "
            f"{lam[0]:.3g} (largest {lam[-1]:.3g}), so it is singular; give every direction a "
            f"strictly positive {what} (e.g. a diagonal with positive entries)."
        )
    return w


def require_semidefinite(
    name: str, w: Weight, *, what: str, fix: str, need: str = "positive semidefinite"
) -> None:
    """Raise InvalidWeightError if ``w`` has an eigenvalue clearly below zero (the message
    says ``name`` must be ``need``)."""
    lam = w.eigenvalues
    if lam.size == 0:
        return
    scale = float(np.max(np.abs(lam)))
    if lam[0] < -SEMIDEFINITE_RTOL * scale:
        k = int(np.sum(lam < -SEMIDEFINITE_RTOL * scale))
        raise InvalidWeightError(
            f"{name} ({what}) must be {need}: its smallest eigenvalue is "
            f"{lam[0]:.3g} ({k} negative eigenvalue(s), largest eigenvalue {lam[-1]:.3g}); "
            f"{fix}."
        )


def cross_matrix(name: str, value: ArrayLike, rows: int, cols: int, what: str) -> np.ndarray:
    """Validate a cross weight / cross covariance of shape (rows, cols), 2-D only, with
    entries at most :data:`MAX_WEIGHT` in magnitude."""
    a = real_array(name, value)
    if a.ndim == 0 and rows == cols == 1:
        a = a.reshape(1, 1)
    if a.ndim != 2:
        raise DimensionError(
            f"{name} ({what}) must be a 2-D ({rows}, {cols}) matrix, got shape {a.shape}; "
            "write a column as [[n0], [n1], ...]."
        )
    if a.shape != (rows, cols):
        raise DimensionError(f"{name} ({what}) must have shape ({rows}, {cols}), got {a.shape}.")
    check_finite(name, a)
    big = float(np.max(np.abs(a))) if a.size else 0.0
    if big > MAX_WEIGHT:  # as for the weights: N R^-1 N^T multiplies two entries
        raise InvalidWeightError(
            f"{name} ({what}) has an entry of magnitude {big:.3g}, above {MAX_WEIGHT:.0e}: "
            "the design multiplies it with itself and would overflow; scale all the weights "
            "(or covariances) down together."
        )
    return a


def psd_factor(w: Weight) -> np.ndarray:
    """F (r x n) with F^T F = the matrix, from its eigendecomposition (r = numerical rank)."""
    lam = w.eigenvalues
    keep = lam > _definite_threshold(w)
    return np.sqrt(lam[keep])[:, None] * w.eigenvectors[:, keep].T


def result_array(
    name: str, value: ArrayLike, shape: tuple[int, ...], dtype: type = float
) -> np.ndarray:
    """A finite read-only copy of a design result with the expected shape."""
    a: np.ndarray = np.array(value, dtype=dtype)
    if a.shape != shape:
        raise DimensionError(f"{name} must have shape {shape}, got {a.shape}.")
    check_finite(name, a)
    return frozen(a)


def stability_region(dt: float | None, margin: float | None = None) -> str:
    """How the stability boundary is said in messages (with the numerical margin used)."""
    if margin is None:
        return (
            "not in the open left half-plane (Re >= 0)"
            if dt is None
            else "not strictly inside the unit circle (|z| >= 1)"
        )
    return (
        f"not in the open left half-plane by the numerical margin (Re >= -{margin:.3g})"
        if dt is None
        else f"not strictly inside the unit circle by the numerical margin "
        f"(|z| >= 1 - {margin:.3g})"
    )


def problem_margin(
    lam: np.ndarray, dt: float | None, scale: float, condition: np.ndarray | None = None
) -> float:
    """Largest stability margin used for ``lam`` at this scale (for messages)."""
    m = stability_margin(lam, dt, scale, condition)
    return float(np.max(m)) if m.size else 0.0


def mode_margin(A: np.ndarray, modes: np.ndarray, dt: float | None) -> float:
    """The margin :func:`unstable_uncontrollable_modes` used for ``modes`` of A (messages)."""
    lam, V = np.linalg.eig(A)
    kappa = _kappa(V)
    near = np.argmin(np.abs(modes[:, None] - lam[None, :]), axis=1)
    return problem_margin(modes, dt, float(np.linalg.norm(A, 2)), kappa[near])


def format_modes(modes: np.ndarray) -> str:
    """Eigenvalues as a short readable list (real ones without an imaginary part)."""
    parts = []
    for lam in np.asarray(modes, dtype=complex):
        if abs(lam.imag) <= 1e-12 * max(1.0, abs(lam)):
            parts.append(f"{lam.real:.6g}")
        else:
            parts.append(f"{lam.real:.6g}{lam.imag:+.6g}j")
    return "[" + ", ".join(parts) + "]"


def unstable_uncontrollable_modes(A: np.ndarray, B: np.ndarray, dt: float | None) -> np.ndarray:
    """Eigenvalues of A, not strictly stable, that B cannot move (PBH); empty if none.

    "Strictly stable" uses the round-off margin of
    :func:`rotorlab.linear.is_stable_eigenvalue` relative to ``||A||_2`` and to each
    eigenvalue's condition number (``100 eps ||A|| kappa``), not the absolute 1e-10: a
    lightly damped mode at Re = -5e-13 of a unit-scale A is stable, a mode on the axis
    computed as Re = -1e-16 is not.

    One ``eig`` of A decides the common case; doubtful modes go to the full PBH test of
    :func:`rotorlab.linear.controllability` (see the module docstring).
    """
    n = A.shape[0]
    lam, V = np.linalg.eig(A)
    kappa = _kappa(V)
    scale = float(np.linalg.norm(A, 2))
    bad = ~is_stable_eigenvalue(lam, dt, scale=scale, condition=kappa)
    if not np.any(bad):
        return np.zeros(0, dtype=complex)
    if B.shape[1] == 0 or not np.any(B):
        return lam[bad]
    if _screen_passes(lam, V, B, bad, n):
        return np.zeros(0, dtype=complex)
    modes = np.asarray(controllability(StateSpace(A, B, dt=dt)).modes)
    # each PBH mode takes the condition number of the nearest eigenvalue of A
    if not modes.size:
        return np.zeros(0, dtype=complex)
    near = np.argmin(np.abs(modes[:, None] - lam[None, :]), axis=1)
    return modes[~is_stable_eigenvalue(modes, dt, scale=scale, condition=kappa[near])]


def _kappa(V: np.ndarray) -> np.ndarray:
    """Eigenvalue condition numbers from eig's right eigenvectors (inf if V is singular)."""
    with np.errstate(all="ignore"):
        try:
            W = np.linalg.inv(V)  # rows: left eigenvectors with y^H x = 1
        except np.linalg.LinAlgError:
            return np.full(V.shape[1], np.inf)
        kappa = np.linalg.norm(V, axis=0) * np.linalg.norm(W, axis=1)
    return np.where(np.isfinite(kappa), kappa, np.inf)


def _screen_passes(lam: np.ndarray, V: np.ndarray, B: np.ndarray, bad: np.ndarray, n: int) -> bool:
    idx = np.flatnonzero(bad)
    li = lam[idx]
    gaps = np.abs(li[:, None] - lam)
    gaps[np.arange(idx.size), idx] = np.inf
    if np.any(gaps.min(axis=1) <= CLUSTER_RTOL * np.maximum(1.0, np.abs(li))):
        return False  # repeated eigenvalue: its eigenspace may be larger than one vector
    with np.errstate(all="ignore"):  # a defective A gives a near-singular V: rejected below
        try:
            W = np.linalg.inv(V)  # rows: left eigenvectors (W A = diag(lam) W)
        except np.linalg.LinAlgError:
            return False
        # eig returns unit columns, so ||V||_F^2 = n and cond_F(V)^2 = n ||W||_F^2.
        cond2 = n * float(np.vdot(W, W).real)
        if not cond2 <= EIGVEC_COND_MAX**2:  # also catches NaN / inf
            return False
        Wb = W[idx]
        seen2 = np.square(np.abs(Wb @ B)).sum(axis=1)
        ref2 = np.square(np.abs(Wb)).sum(axis=1) * float(np.vdot(B, B))
    return bool(np.all(seen2 > SCREEN_RTOL**2 * ref2))


def mode_states(A: np.ndarray, F: np.ndarray, lam: complex, names: tuple[str, ...]) -> list[str]:
    """Names of the states that dominate the mode ``lam`` that F does not see (null vector)."""
    n = A.shape[0]
    M = np.vstack([lam * np.eye(n) - A, F.astype(complex)])
    v = np.linalg.svd(M)[2][-1].conj()
    mag = np.abs(v)
    return [names[i] for i in np.flatnonzero(mag >= 0.3 * mag.max())]
