"""Compiled kernels of :mod:`rotorlab.laws.attitude` (roles of :mod:`rotorlab.sim.kernels`).

The row arithmetic is the laws' own one-source functions (:func:`attitude_feedback_core`,
:func:`quaternion_kalman_correct`, :func:`quaternion_kalman_predict`,
:func:`quaternion_increment`) compiled for one row; these wrappers loop over the batch.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rotorlab.laws.attitude import (
    attitude_feedback_core,
    quaternion_increment,
    quaternion_kalman_correct,
    quaternion_kalman_predict,
)
from rotorlab.sim.compiled import NUMBA_CACHE

__all__ = [
    "attitude_feedback_step",
    "quaternion_kalman_advance",
    "quaternion_kalman_estimate",
]

_jit = njit(cache=NUMBA_CACHE, error_model="numpy")
_feedback = _jit(attitude_feedback_core)
_correct = _jit(quaternion_kalman_correct)
_predict = _jit(quaternion_kalman_predict)
_increment = _jit(quaternion_increment)


@_jit
def attitude_feedback_step(p, S, X, R, U):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.QuaternionAttitudeFeedback`; ``p = (Kx, Kz, mixer, dt, gate2,
    ff)``."""
    Kx, Kz, mixer, dt, gate2, ff = p
    w = np.empty(Kx.shape[1])
    for i in range(X.shape[0]):
        _feedback(Kx, Kz, mixer, dt, gate2, ff, S[i], X[i], R[i], S[i], U[i], w)


@_jit
def quaternion_kalman_estimate(p, S, Y, XH):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.QuaternionKalman`'s ``x̂[k|k]``; ``p = (Aq, Ar, Bq, Br, C, M)``."""
    C, M = p[4], p[5]
    w = np.empty(M.shape[1])
    dq = np.empty(3)
    for i in range(S.shape[0]):
        _correct(M, C, S[i], Y[i], XH[i], w, dq)
        _increment(S[i], dq, XH[i])


@_jit
def quaternion_kalman_advance(p, S, Y, U):  # type: ignore[no-untyped-def]
    """The state advanced to ``x̂[k+1|k]`` (in place) from ``Y`` and the applied ``U``."""
    Aq, Ar, Bq, Br, C, M = p
    w = np.empty(M.shape[1])
    dq = np.empty(3)
    xk = np.empty(S.shape[1])
    for i in range(S.shape[0]):
        _correct(M, C, S[i], Y[i], xk, w, dq)
        _increment(S[i], dq, xk)
        _predict(Aq, Ar, Bq, Br, xk, U[i], S[i], dq)
        _increment(xk, dq, S[i])
