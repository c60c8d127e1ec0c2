"""Compiled arithmetic of :class:`~rotorlab.laws.ExtendedKalmanFilter` and
:class:`~rotorlab.laws.UnscentedKalmanFilter`, for the compiled loop.

The filters' kernels (``compiled_kernel`` in :mod:`rotorlab.laws.ekf` and
:mod:`rotorlab.laws.ukf`) are templates that evaluate the filter's own model through its
compiled kernel (the complex-step Jacobians, the sigma points' images, the integrator's
``advance``) and call the functions here, through a child kernel, for the linear algebra
of one run: the products, solves and sums of the NumPy methods in their order
(``@`` and ``np.linalg`` go to BLAS and LAPACK as in NumPy, so a compiled filter equals
the NumPy one to round-off).

Both filters keep the state of a run as one row ``[x̂[k|k-1] | P[k|k-1] row-major]``
(``n + n²``), as :class:`~rotorlab.laws.KalmanFilter`'s kernel; the recorded estimate is
the leading ``n`` columns (:func:`rotorlab.laws.kernels.leading_estimate_of`).

Where the NumPy filters raise (a non-finite estimate, a covariance without a Cholesky
factor) the compiled ones give NaN: the command becomes non-finite and the loop ends the
run as "diverged".
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rotorlab.laws.kernels import filter_pack, filter_unpack
from rotorlab.sim.compiled import NUMBA_CACHE

__all__ = [
    "ekf_correct",
    "ekf_propagate",
    "filter_pack",
    "filter_unpack",
    "ukf_correct",
    "ukf_moments",
    "ukf_propagate",
    "ukf_sigma",
]

_jit = njit(cache=NUMBA_CACHE, error_model="numpy")


@_jit
def _symmetrize(P, out):  # type: ignore[no-untyped-def]
    """``out = 0.5 * (P + P^T)`` (``_symmetric``)."""
    n = P.shape[0]
    for a in range(n):
        for b in range(n):
            out[a, b] = 0.5 * (P[a, b] + P[b, a])


@_jit
def _fill_nan(x, P):  # type: ignore[no-untyped-def]
    for a in range(x.shape[0]):
        x[a] = np.nan
        for b in range(x.shape[0]):
            P[a, b] = np.nan


@_jit
def _all_finite(A):  # type: ignore[no-untyped-def]
    for v in A.flat:
        if not np.isfinite(v):
            return False
    return True


@_jit
def _gain(S, PHt):  # type: ignore[no-untyped-def]
    """``K = solve(S, PHt^T)^T`` (C-contiguous); NaN where LAPACK would refuse (a
    non-finite or singular S: numba's solve raises, the filter ends the run instead)."""
    if not (_all_finite(S) and _all_finite(PHt)):
        return np.full(PHt.shape, np.nan)
    try:
        return np.ascontiguousarray(np.linalg.solve(S, np.ascontiguousarray(PHt.T)).T)
    except Exception:  # singular S: NaN gain, the loop ends the run as "diverged"
        return np.full(PHt.shape, np.nan)


# ---------------------------------------------------------------- EKF


@_jit
def ekf_correct(q, x, P, yhat, H, y, xkk, Pkk):  # type: ignore[no-untyped-def]
    """``ExtendedKalmanFilter.correct`` for one run (Joseph form), into ``xkk, Pkk``.

    ``q = (Rv, Qw, I)``; ``yhat = h_s(x, u)`` and ``H = ∂h_s/∂x`` at the prediction.
    """
    Rv, I = q[0], q[2]
    n = x.shape[0]
    finite = True
    for a in range(n):
        if not np.isfinite(x[a]):
            finite = False
    if not finite:  # the NumPy filter raises DomainError (it diverged)
        _fill_nan(xkk, Pkk)
        return
    Ht = np.ascontiguousarray(H.T)
    PHt = P @ Ht
    S = H @ PHt + Rv
    K = _gain(S, PHt)
    innov = y - yhat
    xkk[:] = x + K @ innov
    IKH = I - K @ H
    IKHt = np.ascontiguousarray(IKH.T)
    Kt = np.ascontiguousarray(K.T)
    Pj = (IKH @ P) @ IKHt + (K @ Rv) @ Kt
    _symmetrize(Pj, Pkk)


@_jit
def ekf_propagate(q, F, Pkk, P1):  # type: ignore[no-untyped-def]
    """``P[k+1|k] = sym(F P[k|k] F^T + Qw)`` (``ExtendedKalmanFilter._propagate``)."""
    Qw = q[1]
    Ft = np.ascontiguousarray(F.T)
    _symmetrize((F @ Pkk) @ Ft + Qw, P1)


# ---------------------------------------------------------------- UKF


@_jit
def ukf_sigma(c, x, P, X):  # type: ignore[no-untyped-def]
    """The 2n + 1 sigma points of ``(x, P)`` into the rows of ``X`` (``_sigma``).

    ``X[0] = x``, ``X[1 + i] = x + c S[:, i]``, ``X[1 + n + i] = x - c S[:, i]`` with ``S``
    the lower Cholesky factor; False (and NaN points) where NumPy raises DomainError.
    """
    n = x.shape[0]
    ok = _all_finite(P) and _all_finite(x)
    S = np.zeros((n, n))
    if ok:
        try:
            S = np.linalg.cholesky(P)
        except Exception:  # not positive definite
            ok = False
    if ok:
        ok = _all_finite(S)
    if not ok:
        for r in range(2 * n + 1):
            for j in range(n):
                X[r, j] = np.nan
        return False
    for j in range(n):
        X[0, j] = x[j]
    for i in range(n):
        for j in range(n):
            s = c * S[j, i]
            X[1 + i, j] = x[j] + s
            X[1 + n + i, j] = x[j] - s
    return True


@_jit
def ukf_moments(Wm, Z, mean, D):  # type: ignore[no-untyped-def]
    """Weighted mean about the central point and deviations of sigma images (``_moments``):
    ``mean = Z0 + Σ_{i≥1} Wm_i (Z_i - Z0)`` summed in ``i`` order, ``D = Z - mean``."""
    r, k = Z.shape
    acc = np.zeros(k)
    for i in range(1, r):
        w = Wm[i]
        for j in range(k):
            acc[j] += w * (Z[i, j] - Z[0, j])
    for j in range(k):
        mean[j] = Z[0, j] + acc[j]
    for i in range(r):
        for j in range(k):
            D[i, j] = Z[i, j] - mean[j]


@_jit
def _weighted(Wc, A):  # type: ignore[no-untyped-def]
    """``(A * Wc[:, None])^T`` (C-contiguous), the left factor of ``_cov``."""
    r, k = A.shape
    out = np.empty((k, r))
    for i in range(r):
        for j in range(k):
            out[j, i] = A[i, j] * Wc[i]
    return out


@_jit
def ukf_correct(q, x, P, X, Yi, y, xkk, Pkk):  # type: ignore[no-untyped-def]
    """``UnscentedKalmanFilter.correct`` for one run from the sigma points ``X`` of
    ``(x, P)`` and their measurements ``Yi`` (2n + 1, p), into ``xkk, Pkk``.

    ``q = (Rv, Qw, Wm, Wc, c)``.
    """
    Rv, Wm, Wc = q[0], q[2], q[3]
    r, p = Yi.shape
    n = x.shape[0]
    yhat = np.empty(p)
    dY = np.empty((r, p))
    ukf_moments(Wm, Yi, yhat, dY)
    dX = np.empty((r, n))
    for i in range(r):
        for j in range(n):
            dX[i, j] = X[i, j] - x[j]
    Pyy = _weighted(Wc, dY) @ dY + Rv
    Pxy = _weighted(Wc, dX) @ dY
    K = _gain(Pyy, Pxy)
    xkk[:] = x + K @ (y - yhat)
    Pj = P - (K @ Pyy) @ np.ascontiguousarray(K.T)
    _symmetrize(Pj, Pkk)


@_jit
def ukf_propagate(q, X1, x1, P1):  # type: ignore[no-untyped-def]
    """``x̂[k+1|k], P[k+1|k]`` from the propagated sigma points ``X1`` (``_propagate``)."""
    Qw, Wm, Wc = q[1], q[2], q[3]
    r, n = X1.shape
    dX = np.empty((r, n))
    ukf_moments(Wm, X1, x1, dX)
    _symmetrize(_weighted(Wc, dX) @ dX + Qw, P1)
