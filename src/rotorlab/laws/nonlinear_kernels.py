"""Compiled halves of :class:`~rotorlab.laws.NonlinearPredictionKalman` (estimator roles of
:mod:`rotorlab.laws.kernels`), with the arithmetic of its NumPy methods.

The kernel's own data is ``(MT, measured, bias, n, nd)``: ``M.T`` (p, n + b), the
measured states' indices (p,), each bias's input channel (b,), the number of model
states and the model's disturbance channels (zeros in the prediction, as the NumPy
``model.f(x, u)``). Its state is the prediction ``z = (x̂, d̂)[k|k-1]`` (N, n + b). The
prediction (a template in :mod:`rotorlab.laws.nonlinear_kalman`) integrates the filter's
own model with its integrator's kernel and calls :func:`nkf_correct` through a child.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rotorlab.sim.compiled import NUMBA_CACHE

__all__ = ["nkf_correct", "nkf_estimate", "nkf_estimate_of"]

_jit = njit(cache=NUMBA_CACHE, error_model="numpy")


@_jit
def nkf_correct(q, S, Y, Z):  # type: ignore[no-untyped-def]
    """``Z = z + (y - z[measured]) @ M.T`` (``_filtered``) for every run; ``q`` own data."""
    MT, idx = q[0], q[1]
    N, nz = S.shape
    p = idx.shape[0]
    e = np.empty(p)
    for i in range(N):
        for c in range(p):
            e[c] = Y[i, c] - S[i, idx[c]]
        for j in range(nz):
            acc = 0.0
            for c in range(p):
                acc += e[c] * MT[c, j]
            Z[i, j] = S[i, j] + acc


@_jit
def nkf_estimate(p, S, Y, XH):  # type: ignore[no-untyped-def]
    """x̂[k|k]: the corrected prediction's ``n`` plant states (``estimate``)."""
    N, nz = S.shape
    Z = np.empty((N, nz))
    nkf_correct(p[0], S, Y, Z)
    n = XH.shape[1]
    for i in range(N):
        for j in range(n):
            XH[i, j] = Z[i, j]


@_jit
def nkf_estimate_of(p, S, E):  # type: ignore[no-untyped-def]
    """The recorded estimate: the prediction ``(x̂, d̂)[k|k-1]`` (``estimate_of``)."""
    N, nz = S.shape
    for i in range(N):
        for j in range(nz):
            E[i, j] = S[i, j]
