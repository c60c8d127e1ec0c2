"""Noise covariances from logs: measurement noise from a rest log, process noise by ALS.

Reference 000 asks to determine the Kalman filter's covariances from data. Two tools:

- :func:`measurement_covariance`: a log of the rig at rest (or hovering still) measures
  constant outputs plus sensor noise; half the covariance of its sample-to-sample
  differences is the measurement covariance ``Rv`` even when the sensor drifts (in the
  outputs' units squared; a quantizing sensor adds its q^2/12).
- :func:`autocovariance_least_squares`: the autocovariance least-squares method (ALS) of
  Odelson, Rajamani and Rawlings (Automatica 42, 2006). Run any stable (suboptimal)
  predictor ``x̂[k+1] = A x̂ + B u + L (y - C x̂ - D u)`` over a log; its innovations
  ``e_k = y_k - C x̂_k - D u_k`` have autocovariances ``C_j = E[e_{k+j} e_k^T]`` that are
  linear in the unknown ``Qw`` (of ``w`` entering through ``G``) and ``Rv``::

      Abar = A - L C,   P = Abar P Abar^T + G Qw G^T + L Rv L^T
      C_0 = C P C^T + Rv,   C_j = C Abar^j P C^T - C Abar^(j-1) L Rv   (j >= 1)

  Stacking the sample ``C_j``, j = 0..lags-1, gives a linear least-squares problem in
  the entries of ``Qw`` and ``Rv``; with ``diagonal=True`` (independent noise sources)
  it is solved with nonnegativity (``scipy.optimize.nnls``), so the covariances are
  positive semidefinite by construction. The result feeds
  :func:`rotorlab.design.kalman` (:func:`kalman_from_log`).

Sign and form conventions are those of :mod:`rotorlab.design.kalman` (predictor gain
``L``, ``A - L C`` the error dynamics).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import optimize
from scipy import signal as _sig

from rotorlab.errors import DimensionError, DomainError, ParameterError
from rotorlab.ident.logs import ExperimentLog
from rotorlab.linear import StateSpace

__all__ = [
    "NoiseCovariances",
    "autocovariance_least_squares",
    "innovations",
    "kalman_from_log",
    "measurement_covariance",
]


def measurement_covariance(
    log: ExperimentLog, outputs: tuple[str, ...] | None = None, *, method: str = "difference"
) -> np.ndarray:
    """Measurement covariance ``Rv`` (p x p, units squared) from the outputs of a rest log.

    ``method``:

    - ``"difference"`` (default): ``cov(y_k - y_{k-1}) / 2``. For white noise on a
      constant (or slowly drifting) reading this is ``Rv`` whatever the drift: a random
      walk of rate q adds only ``q dt / 2``;
    - ``"detrend"``: the sample covariance after removing a least-squares line per
      output (lower variance for white noise, but a drifting sensor's wander leaks in);
    - ``"robust"``: diagonal; per output, the differences farther than 5 robust standard
      deviations (1.4826 times their median absolute deviation) from their median are
      dropped, and half the variance of the rest is ``Rv``: for sensors with outliers
      (000's sonar reading 0 or 5 m), which wreck the other two. (The MAD alone is
      biased by a quantizer coarser than about a tenth of the noise; the trimmed
      variance is not.)
    """
    names = log.outputs if outputs is None else tuple(outputs)
    y = np.column_stack([log.output(n) for n in names])
    if y.shape[0] < 10 * y.shape[1] + 1:
        raise ParameterError(
            f"log {log.name!r} has {y.shape[0]} samples: too few for a {y.shape[1]}-output "
            "covariance (take at least a few seconds at rest)."
        )
    if method == "difference":
        d = np.diff(y, axis=0)
        d = d - d.mean(axis=0)
        return np.atleast_2d(d.T @ d / (d.shape[0] - 1) / 2.0)
    if method == "robust":
        d = np.diff(y, axis=0)
        var = np.empty(d.shape[1])
        for j in range(d.shape[1]):
            dj = d[:, j]
            med = np.median(dj)
            scale = 1.4826 * np.median(np.abs(dj - med))
            kept = dj[np.abs(dj - med) <= 5.0 * scale] if scale > 0 else dj
            var[j] = np.var(kept, ddof=1) / 2.0
        return np.diag(var)
    if method == "detrend":
        r = _sig.detrend(y, axis=0, type="linear")
        return np.atleast_2d(r.T @ r / (r.shape[0] - 2))
    raise ParameterError(f"method must be 'difference', 'detrend' or 'robust', got {method!r}.")


def innovations(
    sys: StateSpace, L: ArrayLike, y: ArrayLike, u: ArrayLike | None = None
) -> np.ndarray:
    """Innovations ``y_k - C x̂_k - D u_k`` of the predictor with gain ``L`` from x̂_0 = 0."""
    if sys.dt is None:
        raise DomainError("innovations need a discrete system (discretize it at the log's dt).")
    A, B, C, D = sys.A, sys.B, sys.C, sys.D
    La = np.asarray(L, dtype=float).reshape(A.shape[0], C.shape[0])
    ya = np.asarray(y, dtype=float).reshape(-1, C.shape[0])
    ua = (
        np.zeros((ya.shape[0], B.shape[1]))
        if u is None
        else np.asarray(u, float).reshape(ya.shape[0], -1)
    )
    x = np.zeros(A.shape[0])
    e = np.empty_like(ya)
    for k in range(ya.shape[0]):
        e[k] = ya[k] - C @ x - D @ ua[k]
        x = A @ x + B @ ua[k] + La @ e[k]
    return e


@dataclasses.dataclass(frozen=True, eq=False)
class NoiseCovariances:
    """ALS estimate: ``Qw`` (of ``w`` through ``G``), ``Rv``, and the fit's details."""

    Qw: np.ndarray
    Rv: np.ndarray
    G: np.ndarray
    lags: int
    residual: float  # relative residual of the stacked autocovariance equations


def _als_matrix(
    Abar: np.ndarray, C: np.ndarray, G: np.ndarray, L: np.ndarray, lags: int
) -> tuple[np.ndarray, np.ndarray]:
    """Maps vec(Qw) and vec(Rv) to the stacked vec(C_j), j = 0..lags-1 (column-major vec)."""
    n, p = Abar.shape[0], C.shape[0]
    inv = np.linalg.inv(np.eye(n * n) - np.kron(Abar, Abar))
    vecP_q = inv @ np.kron(G, G)  # vec(P) from vec(Qw)
    vecP_r = inv @ np.kron(L, L)  # vec(P) from vec(Rv)
    rows_q, rows_r = [], []
    Aj = np.eye(n)
    for j in range(lags):
        left = C @ Aj  # C Abar^j
        # vec(C Abar^j P C^T) = (C kron C Abar^j) vec(P)
        K = np.kron(C, left)
        rq = K @ vecP_q
        rr = K @ vecP_r
        if j == 0:
            rr = rr + np.eye(p * p)
        else:
            # vec(-C Abar^(j-1) L Rv) = -(I kron C Abar^(j-1) L) vec(Rv)
            rr = rr - np.kron(np.eye(p), C @ np.linalg.matrix_power(Abar, j - 1) @ L)
        rows_q.append(rq)
        rows_r.append(rr)
        Aj = Abar @ Aj
    return np.vstack(rows_q), np.vstack(rows_r)


def autocovariance_least_squares(
    sys: StateSpace,
    L: ArrayLike,
    y: ArrayLike,
    u: ArrayLike | None = None,
    *,
    G: ArrayLike | None = None,
    lags: int = 15,
    burn_in: int = 200,
    diagonal: bool = True,
) -> NoiseCovariances:
    """ALS estimate of ``Qw`` and ``Rv`` from a log (module docstring).

    Parameters
    ----------
    sys : StateSpace
        The discrete model (identified, or linearized and discretized at the log's dt).
    L : (n, p) array_like
        A stable predictor gain (``A - L C`` Schur stable), e.g. a Kalman design from
        rough guesses of the covariances.
    y, u : array_like
        Measured outputs (K, p) and applied inputs (K, m) (deviations from the operating
        point); ``u`` None for no input.
    G : (n, nw) array_like, optional
        Process-noise input matrix (default identity).
    lags : int
        Autocovariance lags used (002-size systems: 10-30).
    burn_in : int
        Innovations dropped at the start (the predictor's transient from x̂_0 = 0).
    diagonal : bool
        Estimate diagonal ``Qw`` and ``Rv`` with nonnegativity (default); else full
        symmetric matrices by least squares, projected onto the semidefinite cone.
    """
    if sys.dt is None:
        raise DomainError("ALS needs a discrete system (discretize it at the log's dt).")
    A, C = sys.A, sys.C
    n, p = A.shape[0], C.shape[0]
    La = np.asarray(L, dtype=float)
    if La.shape != (n, p):
        raise DimensionError(f"L must be ({n}, {p}), got {La.shape}.")
    Ga = np.eye(n) if G is None else np.asarray(G, dtype=float)
    if Ga.ndim != 2 or Ga.shape[0] != n:
        raise DimensionError(f"G must have {n} rows, got shape {Ga.shape}.")
    Abar = A - La @ C
    if np.max(np.abs(np.linalg.eigvals(Abar))) >= 1:
        raise ParameterError("A - L C is not Schur stable: give a stabilizing predictor gain L.")
    e = innovations(sys, La, y, u)[burn_in:]
    K = e.shape[0]
    if isinstance(lags, bool) or int(lags) != lags or not 1 <= lags < K // 10:
        raise ParameterError(f"lags must be an integer in 1..{K // 10 - 1}, got {lags!r}.")
    Cj = [e[j:].T @ e[: K - j] / (K - j) for j in range(lags)]  # E[e_{k+j} e_k^T]
    b = np.concatenate([c.reshape(-1, order="F") for c in Cj])
    Mq, Mr = _als_matrix(Abar, C, Ga, La, lags)
    nw = Ga.shape[1]
    if diagonal:
        iq = [i * nw + i for i in range(nw)]
        ir = [i * p + i for i in range(p)]
        M = np.hstack([Mq[:, iq], Mr[:, ir]])
        x, res = optimize.nnls(M, b)
        Qw, Rv = np.diag(x[:nw]), np.diag(x[nw:])
    else:
        M = np.hstack([Mq, Mr])
        x, *_ = np.linalg.lstsq(M, b, rcond=None)
        Qw = _psd(x[: nw * nw].reshape(nw, nw, order="F"))
        Rv = _psd(x[nw * nw :].reshape(p, p, order="F"))
        res = float(np.linalg.norm(M @ x - b))
    return NoiseCovariances(
        Qw, Rv, Ga, int(lags), float(res) / max(float(np.linalg.norm(b)), 1e-300)
    )


def _psd(S: np.ndarray) -> np.ndarray:
    S = 0.5 * (S + S.T)
    w, V = np.linalg.eigh(S)
    return (V * np.clip(w, 0.0, None)) @ V.T


def kalman_from_log(
    sys: StateSpace,
    L: ArrayLike,
    log: ExperimentLog,
    *,
    G: ArrayLike | None = None,
    iterations: int = 3,
    **als: Any,
) -> tuple[Any, NoiseCovariances]:
    """ALS on ``log`` (its inputs and outputs in ``sys``'s order), then
    :func:`rotorlab.design.kalman` with the estimated covariances.

    ALS's variance grows with the distance of ``L`` from the optimal gain (a very
    aggressive or sluggish start makes the innovations a poor window on ``Qw``), so the
    estimate is refined ``iterations`` times: each pass reruns ALS with the Kalman gain
    of the previous pass's covariances.
    """
    from rotorlab.design import kalman

    if isinstance(iterations, bool) or int(iterations) != iterations or iterations < 1:
        raise ParameterError(f"iterations must be an integer >= 1, got {iterations!r}.")
    y = np.column_stack([log.output(n) for n in sys.outputs])
    u = np.column_stack([log.input(n) for n in sys.inputs]) if sys.inputs else None
    gain = np.asarray(L, dtype=float)
    design = None
    cov = None
    for _ in range(int(iterations)):
        cov = autocovariance_least_squares(sys, gain, y, u, G=G, **als)
        Rv = cov.Rv + 1e-12 * np.eye(cov.Rv.shape[0]) * max(float(np.trace(cov.Rv)), 1e-300)
        design = kalman(sys, cov.Qw, Rv, G=cov.G)
        gain = design.L
    assert cov is not None
    return design, cov
