"""Poles, stability, controllability and observability of a StateSpace.

Rank decisions are made from singular values, never from a plain ``rank``: reference
000 ("Why using rank is a bad idea") shows A = [[1, e], [e, e]], B = [0; 1], whose
controllability matrix has rank 2 for any e != 0 but a smallest singular value of
about e, i.e. it is *nearly* uncontrollable. The reports below therefore expose all
singular values and take an explicit tolerance.

Tolerances
----------
- Krylov rank (``ctrb``/``obsv``): singular values above ``tol`` count; the default
  is numpy's ``max(rows, cols) * eps * sigma_max``.
- PBH test: an eigenvalue ``lam`` of A is uncontrollable when the smallest singular
  value of ``[lam I - A, B]`` is at most ``pbh_tol * max(1, ||[A, B]||_2)``, default
  ``pbh_tol = 1e-9``. A defective (repeated) eigenvalue is only computed to about
  sqrt(eps) accuracy, so eigenvalues that agree to 1e-6 (relative) are grouped and
  tested once at their mean, which is accurate to round-off.
- Stability: continuous ``Re(lam) < -margin``, discrete ``|lam| < 1 - margin``, with
  ``margin = 1e-10 * max(1, |lam|)`` so an integrator computed as -1e-17 is not stable.
  Given the problem's ``scale`` (``||M||_2`` of the matrix M whose eigenvalues they are,
  as the Riccati designs do) and each eigenvalue's condition number ``kappa`` (see
  :func:`eigenvalue_condition`), the margin is that eigenvalue's round-off instead:
  ``margin = 100 * eps * max(scale, |lam|) * max(1, kappa)`` (discrete:
  ``max(1, scale, |lam|)``), capped at ``sqrt(eps) * max(scale, |lam|)`` (the accuracy of
  a computed double, defective eigenvalue). ``eps * ||M|| * kappa`` is the first-order
  error of a computed eigenvalue; the factor 100 covers the dimension-dependent constant
  of LAPACK's backward error (measured: a mode exactly on the axis, behind random
  similarities of condition up to 1e4, is computed within 0.6 of that bound). So a mode
  on the imaginary axis computed as Re = -1e-16 .. -1e-13 is *not* stable, while the
  CAREX #14 closed loop (exact eigenvalues -5.0e-13 +- 1j, kappa = 1, ||A - B K|| = 4.2;
  530 times the bound, checked with 60-digit mpmath) is. The two cases are told apart
  by the margin only because their distance to the axis is resolvable in double
  precision; a mode closer to the axis than its round-off counts as not stable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import as_matrix, as_number, frozen
from rotorlab.errors import DimensionError, NonFiniteError, ParameterError
from rotorlab.linear.statespace import StateSpace, require_statespace

__all__ = [
    "ModalReport",
    "controllability",
    "ctrb",
    "eigenvalue_condition",
    "is_controllable",
    "is_detectable",
    "is_observable",
    "is_stabilizable",
    "is_stable",
    "is_stable_eigenvalue",
    "observability",
    "obsv",
    "poles",
    "stability_margin",
]

_PBH_TOL = 1e-9
_STABILITY_MARGIN = 1e-10
_EPS = float(np.finfo(float).eps)
_RELATIVE_MARGIN = 100.0 * _EPS


def _square(name: str, A: ArrayLike) -> np.ndarray:
    a = as_matrix(name, A, (None, None))
    if a.shape[0] != a.shape[1]:
        raise DimensionError(
            f"{name} must be square (n x n, one row and column per state), got shape {a.shape}."
        )
    return a


def _krylov(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    blocks = [b]
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported below
        for _ in range(a.shape[0] - 1):
            blocks.append(a @ blocks[-1])
    out = np.hstack(blocks)
    if not np.all(np.isfinite(out)):
        raise NonFiniteError(
            "the controllability/observability matrix overflows the float range (powers of "
            "A grow past 1e308); scale the states so that ||A|| is moderate."
        )
    return out


def ctrb(A: ArrayLike, B: ArrayLike) -> np.ndarray:
    """Controllability matrix [B, AB, A^2 B, ..., A^(n-1) B] of shape (n, n m).

    Raises DimensionError when A is not square or B has not n rows (the message names
    the matrix), ParameterError for complex entries.
    """
    a = _square("A", A)
    b = as_matrix("B", B, (a.shape[0], None))
    return _krylov(a, b)


def obsv(A: ArrayLike, C: ArrayLike) -> np.ndarray:
    """Observability matrix [C; CA; ...; C A^(n-1)] of shape (n p, n).

    Raises DimensionError when A is not square or C has not n columns (the message
    names the matrix), ParameterError for complex entries.
    """
    a = _square("A", A)
    c = as_matrix("C", C, (None, a.shape[0]))
    return _krylov(a.T, c.T).T


def poles(sys: StateSpace) -> np.ndarray:
    """Eigenvalues of A (continuous: rad/s; discrete: z-plane)."""
    return np.linalg.eigvals(sys.A)


def eigenvalue_condition(M: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues of a square M and their condition numbers ``||x|| ||y|| / |y^H x|``.

    ``x``, ``y``: right and left eigenvectors. A defective M (singular eigenvector
    matrix) gives ``inf`` condition numbers.
    """
    m = np.asarray(M, dtype=float)
    lam, V = np.linalg.eig(m)
    with np.errstate(all="ignore"):
        try:
            W = np.linalg.inv(V)  # rows: left eigenvectors with y^H x = 1
            kappa = np.linalg.norm(V, axis=0) * np.linalg.norm(W, axis=1)
        except np.linalg.LinAlgError:
            kappa = np.full(lam.shape, np.inf)
    kappa = np.where(np.isfinite(kappa), kappa, np.inf)
    return lam, kappa


def stability_margin(
    lam: ArrayLike,
    dt: float | None,
    scale: float | None = None,
    condition: ArrayLike | None = None,
) -> np.ndarray:
    """The margin of :func:`is_stable_eigenvalue` for each eigenvalue (module docstring)."""
    mag = np.abs(np.asarray(lam, dtype=complex))
    if scale is None:
        return np.asarray(_STABILITY_MARGIN * np.maximum(1.0, mag))
    floor = float(scale) if dt is None else max(1.0, float(scale))
    size = np.maximum(floor, mag)
    kappa = np.ones_like(mag) if condition is None else np.asarray(condition, dtype=float)
    with np.errstate(all="ignore"):
        margin = _RELATIVE_MARGIN * size * np.maximum(1.0, kappa)
    return np.asarray(np.minimum(np.where(np.isnan(margin), np.inf, margin), np.sqrt(_EPS) * size))


def is_stable_eigenvalue(
    lam: ArrayLike,
    dt: float | None,
    *,
    scale: float | None = None,
    condition: ArrayLike | None = None,
) -> np.ndarray:
    """Elementwise: is each eigenvalue strictly inside the stable region?

    Continuous (``dt is None``): ``Re < 0``; discrete: ``|lam| < 1``; both with the small
    margin documented in the module docstring (relative to ``scale`` and to each
    eigenvalue's ``condition`` number when given).
    """
    lam = np.asarray(lam, dtype=complex)
    margin = stability_margin(lam, dt, scale, condition)
    if dt is None:
        return np.asarray(lam.real < -margin)
    return np.asarray(np.abs(lam) < 1.0 - margin)


def is_stable(sys: StateSpace) -> bool:
    """True when every pole is strictly stable (continuous ``Re < 0``, discrete ``|z| < 1``)."""
    return bool(np.all(is_stable_eigenvalue(poles(sys), sys.dt)))


@dataclass(frozen=True)
class ModalReport:
    """Controllability (or observability) of a pair, by SVD and by the PBH test.

    Attributes
    ----------
    kind : "controllability" or "observability"
    n : number of states
    rank : rank of the Krylov matrix (ctrb or obsv) at tolerance ``tol``
    singular_values : all singular values of the Krylov matrix, descending
    smallest_singular_value : the n-th singular value (0 when the matrix has fewer)
    tol : the tolerance the rank used
    modes : the eigenvalues of A that the PBH test finds uncontrollable (unobservable)
    """

    kind: str
    n: int
    rank: int
    singular_values: np.ndarray
    smallest_singular_value: float
    tol: float
    modes: np.ndarray
    dt: float | None

    @property
    def full(self) -> bool:
        """No mode fails the PBH test (controllable / observable)."""
        return self.modes.size == 0

    @property
    def unstable_modes(self) -> np.ndarray:
        """The failing modes that are not strictly stable."""
        return self.modes[~is_stable_eigenvalue(self.modes, self.dt)]

    def __str__(self) -> str:
        sv = ", ".join(f"{s:.3g}" for s in self.singular_values)
        verdict = "full" if self.full else f"deficient, failing modes {np.round(self.modes, 6)}"
        return (
            f"{self.kind}: rank {self.rank}/{self.n} (tol {self.tol:.2g}); "
            f"singular values [{sv}]; smallest {self.smallest_singular_value:.3g}; "
            f"PBH: {verdict}"
        )


def _pbh_modes(A: np.ndarray, B: np.ndarray, pbh_tol: float) -> np.ndarray:
    """Eigenvalues lam of A with [lam I - A, B] rank deficient (with multiplicity)."""
    n = A.shape[0]
    if n == 0:
        return np.zeros(0, dtype=complex)
    lams = np.linalg.eigvals(A)
    scale = max(1.0, float(np.linalg.norm(np.hstack([A, B]), 2)))
    thresh = pbh_tol * scale
    # Group eigenvalues that agree to the PBH tolerance: a repeated eigenvalue is one test.
    groups: list[list[complex]] = []
    for lam in lams:
        for g in groups:
            if abs(g[0] - lam) <= 1e-6 * max(1.0, abs(lam)):
                g.append(lam)
                break
        else:
            groups.append([lam])
    out: list[complex] = []
    eye = np.eye(n)
    for g in groups:
        lam = complex(np.mean(g))
        sv = np.linalg.svd(np.hstack([lam * eye - A, B.astype(complex)]), compute_uv=False)
        deficiency = int(np.sum(sv[:n] <= thresh)) if sv.size >= n else n - sv.size
        out.extend(g[: min(deficiency, len(g))])
    return np.array(out, dtype=complex)


def _nonnegative(name: str, value: object) -> float:
    v = as_number(name, value, "a non-negative finite number (a singular-value threshold)")
    if v < 0.0:
        raise ParameterError(f"{name} must be >= 0 (a singular-value threshold), got {v}.")
    return v


def _report(
    kind: str, A: np.ndarray, B: np.ndarray, dt: float | None, tol: float | None, pbh_tol: float
) -> ModalReport:
    if tol is not None:
        tol = _nonnegative("tol", tol)
    pbh_tol = _nonnegative("pbh_tol", pbh_tol)
    n = A.shape[0]
    K = ctrb(A, B) if B.shape[1] else np.zeros((n, 0))
    sv = np.linalg.svd(K, compute_uv=False) if K.size else np.zeros(0)
    if tol is None:
        tol = float(max(K.shape) * np.finfo(float).eps * (sv[0] if sv.size else 0.0))
    rank = int(np.sum(sv > tol))
    smallest = float(sv[n - 1]) if sv.size >= n and n > 0 else 0.0
    modes = _pbh_modes(A, B, pbh_tol)
    return ModalReport(
        kind=kind,
        n=n,
        rank=rank,
        singular_values=frozen(sv),
        smallest_singular_value=smallest,
        tol=tol,
        modes=frozen(modes),
        dt=dt,
    )


def controllability(
    sys: StateSpace, tol: float | None = None, *, pbh_tol: float = _PBH_TOL
) -> ModalReport:
    """Controllability report of (A, B): Krylov rank by SVD and PBH uncontrollable modes.

    ``tol`` is the absolute singular-value threshold of the rank (default numpy's
    ``max(shape) * eps * sigma_max``); ``pbh_tol`` the relative PBH threshold.
    """
    require_statespace("controllability", sys)
    return _report("controllability", sys.A, sys.B, sys.dt, tol, pbh_tol)


def observability(
    sys: StateSpace, tol: float | None = None, *, pbh_tol: float = _PBH_TOL
) -> ModalReport:
    """Observability report of (C, A), by duality with (A^T, C^T)."""
    require_statespace("observability", sys)
    return _report("observability", sys.A.T, sys.C.T, sys.dt, tol, pbh_tol)


def is_controllable(sys: StateSpace, *, pbh_tol: float = _PBH_TOL) -> bool:
    """No eigenvalue of A fails the PBH controllability test."""
    return _pbh_modes(sys.A, sys.B, pbh_tol).size == 0


def is_observable(sys: StateSpace, *, pbh_tol: float = _PBH_TOL) -> bool:
    """No eigenvalue of A fails the PBH observability test."""
    return _pbh_modes(sys.A.T, sys.C.T, pbh_tol).size == 0


def is_stabilizable(sys: StateSpace, *, pbh_tol: float = _PBH_TOL) -> bool:
    """Every uncontrollable mode is strictly stable."""
    modes = _pbh_modes(sys.A, sys.B, pbh_tol)
    return bool(np.all(is_stable_eigenvalue(modes, sys.dt)))


def is_detectable(sys: StateSpace, *, pbh_tol: float = _PBH_TOL) -> bool:
    """Every unobservable mode is strictly stable."""
    modes = _pbh_modes(sys.A.T, sys.C.T, pbh_tol)
    return bool(np.all(is_stable_eigenvalue(modes, sys.dt)))
