"""Compiled kernels of the references of :mod:`rotorlab.sim.reference` (the reference role
``step(p, S, t, X, R, EV)`` of :mod:`rotorlab.sim.kernels`), with the arithmetic of their
NumPy ``step``:

- :func:`step_reference_step`: :class:`~rotorlab.sim.StepReference` (state: the active
  segment, -1 before the first sample; the event code of a switch is the new segment).
- :func:`keyframe_reference_step`: the reference of a :class:`~rotorlab.sim.KeyframeProfile`
  (:meth:`KeyframeProfile.reference`), the channels' keyframes padded into rows.
"""

from __future__ import annotations

from numba import njit

from rotorlab.sim.compiled import NUMBA_CACHE

__all__ = ["keyframe_reference_step", "search_right", "step_reference_step"]

_jit = njit(cache=NUMBA_CACHE, error_model="numpy")


@_jit
def search_right(a, n, t):  # type: ignore[no-untyped-def]
    """``np.searchsorted(a[:n], t, side="right")`` of a sorted 1-D array."""
    if t != t:  # NaN sorts last
        return n
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if a[mid] <= t:
            lo = mid + 1
        else:
            hi = mid
    return lo


@_jit
def step_reference_step(p, S, t, X, R, EV):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.StepReference`: ``r = table[i]``, ``i`` the segment at ``t``.

    ``p = (times (K,), table (K + 1, q))``; ``S (N, 1)`` the segment of the last sample
    (-1: none yet). The NumPy reference emits one event per switch for the whole batch
    (without a run), so the code goes on the first row only.
    """
    times, table = p
    i = search_right(times, times.shape[0], t)
    q = table.shape[1]
    for r in range(R.shape[0]):
        prev = S[r, 0]
        if r == 0 and prev >= 0.0 and i != prev:
            EV[r] = i
        S[r, 0] = i
        for j in range(q):
            R[r, j] = table[i, j]


@_jit
def keyframe_reference_step(p, S, t, X, R, EV):  # type: ignore[no-untyped-def]
    """:meth:`KeyframeProfile.__call__` at ``t`` for every run.

    ``p = (t (C, L), before (C, L), after (C, L), lengths (C,))``: channel ``c``'s arrays
    are the first ``lengths[c]`` entries of its rows.
    """
    T, B, A, lens = p
    C = T.shape[0]
    for c in range(C):
        n = lens[c]
        k = search_right(T[c], n, t) - 1
        if k >= n - 1:
            v = A[c, n - 1]
        else:
            k0 = k if k >= 0 else n + k  # NumPy's negative index (t before the first knot)
            k1 = k + 1
            frac = (t - T[c, k0]) / (T[c, k1] - T[c, k0])
            v = A[c, k0] + (B[c, k1] - A[c, k0]) * frac
        for r in range(R.shape[0]):
            R[r, c] = v
