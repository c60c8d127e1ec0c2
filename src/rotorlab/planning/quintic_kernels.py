"""Compiled kernel of :class:`~rotorlab.planning.QuinticReference` (the reference role
``step(p, S, t, X, R, EV)`` of :mod:`rotorlab.sim.kernels`), with the arithmetic of
:meth:`QuinticTransfer.derivatives <rotorlab.planning.QuinticTransfer.derivatives>`.

``p = (start (n,), delta (n,), T, t0, tail (q,))``: ``R = (p, v, a, tail)`` for every row.
"""

from __future__ import annotations

import math

from numba import njit

from rotorlab.sim.compiled import NUMBA_CACHE

__all__ = ["quintic_reference_step"]

_jit = njit(cache=NUMBA_CACHE, error_model="numpy")


@_jit
def quintic_reference_step(p, S, t, X, R, EV):  # type: ignore[no-untyped-def]
    """``(p(t), v(t), a(t), tail)`` of the minimum-jerk move (no events)."""
    start, delta, T, t0, tail = p
    n = start.shape[0]
    tau = min(max((t - t0) / T, 0.0), 1.0)
    inside = t > t0 and t < t0 + T
    s = math.pow(tau, 3.0) * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    ds = 0.0
    dds = 0.0
    if inside:
        om = 1.0 - tau
        ds = 30.0 * (tau * tau) * (om * om) / T
        dds = 60.0 * tau * om * (1.0 - 2.0 * tau) / (T * T)
    for i in range(R.shape[0]):
        for j in range(n):
            R[i, j] = start[j] + s * delta[j]
            R[i, n + j] = ds * delta[j]
            R[i, 2 * n + j] = dds * delta[j]
        for j in range(tail.shape[0]):
            R[i, 3 * n + j] = tail[j]
