"""Compiled kernel of :class:`~rotorlab.laws.RotorPriorityAllocation` (the compiled loop).

:func:`rotor_priority_allocate` is ``RotorPriorityAllocation.__call__`` over a batch
``(N, 4)``, row by row, with the NumPy arithmetic operation for operation: the same
candidate yaw fractions in the same order (``s = 0``, ``s = 1``, then the crossings of the
pairs ``np.triu_indices(8, 1)``), the same clips, the same ``1e-12 * f_max`` tolerance,
the branches of ``np.where`` and NumPy's NaN-propagating ``minimum``/``maximum``/``clip``.
The two matrix products (``F = M⁻¹ u`` and ``u = M F``) are summed over the four entries in
order, as the NumPy method does (:meth:`RotorPriorityAllocation.rotor_thrusts`), so
the kernel's command equals the NumPy method's bit for bit.

``p = (Minv, M, f_max)`` (:meth:`RotorPriorityAllocation.compiled_kernel`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rotorlab.sim.compiled import NUMBA_CACHE

__all__ = ["rotor_priority_allocate"]

_jit = njit(cache=NUMBA_CACHE, error_model="numpy")


@_jit
def _minimum(a, b):  # type: ignore[no-untyped-def]
    """``np.minimum`` of two numbers (NaN if either is NaN)."""
    if a != a:
        return a
    if b != b:
        return b
    return a if a <= b else b


@_jit
def _maximum(a, b):  # type: ignore[no-untyped-def]
    """``np.maximum`` of two numbers (NaN if either is NaN)."""
    if a != a:
        return a
    if b != b:
        return b
    return a if a >= b else b


@_jit
def _clip(v, lo, hi):  # type: ignore[no-untyped-def]
    """``np.clip(v, lo, hi)`` = ``minimum(maximum(v, lo), hi)`` (NaN propagates)."""
    return _minimum(_maximum(v, lo), hi)


@_jit
def _allocate_row(Minv, M, fm, u, rp, yaw, q, slope, f, out):  # type: ignore[no-untyped-def]
    """One row of ``RotorPriorityAllocation.__call__`` (scratch arrays of 4 and 8)."""
    share = Minv[0, 0]
    u0, u1, u2, u3 = u[0], u[1], u[2], u[3]
    for i in range(4):
        # rotor_thrusts((0, u1, u2, 0)) and rotor_thrusts((0, 0, 0, u3)), summed in order
        rp[i] = ((0.0 * Minv[i, 0] + u1 * Minv[i, 1]) + u2 * Minv[i, 2]) + 0.0 * Minv[i, 3]
        yaw[i] = ((0.0 * Minv[i, 0] + 0.0 * Minv[i, 1]) + 0.0 * Minv[i, 2]) + u3 * Minv[i, 3]
    # 1. roll/pitch: fit the spread of the rotor thrusts into [0, f_max]
    hi = rp[0]
    lo = rp[0]
    for i in range(1, 4):
        hi = _maximum(hi, rp[i])
        lo = _minimum(lo, rp[i])
    scale = _minimum(1.0, fm / _maximum(hi - lo, 1e-300))
    for i in range(4):
        rp[i] = rp[i] * scale
    # 2. collective: intercepts and slopes of the 8 rotor limit lines
    for i in range(4):
        q[i] = -rp[i]
        q[4 + i] = fm - rp[i]
        slope[i] = -yaw[i]
        slope[4 + i] = -yaw[i]
    tol = 1e-12 * fm
    c_lo = np.inf
    c_hi = -np.inf
    j = 0
    k = 0
    for n in range(30):
        if n == 0:
            s = 0.0
        elif n == 1:
            s = 1.0
        else:
            # the crossing of lines j < k, in np.triu_indices(8, 1) order
            if n == 2:
                j = 0
                k = 1
            else:
                k += 1
                if k == 8:
                    j += 1
                    k = j + 1
            dm = slope[j] - slope[k]
            s = (q[k] - q[j]) / dm if dm != 0.0 else 0.0
        s = _clip(s, 0.0, 1.0)
        lower = q[0] + s * slope[0]
        for i in range(1, 4):
            lower = _maximum(lower, q[i] + s * slope[i])
        upper = q[4] + s * slope[4]
        for i in range(5, 8):
            upper = _minimum(upper, q[i] + s * slope[i])
        if lower <= upper + tol:
            c_lo = _minimum(c_lo, lower)
            c_hi = _maximum(c_hi, upper)
    c = _clip(share * u0, c_lo, c_hi)
    # 3. yaw: the largest fraction s in [0, 1] with base + s yaw inside the limits
    up = np.inf
    down = np.inf
    for i in range(4):
        base = c + rp[i]
        f[i] = base
        y = yaw[i]
        up = _minimum(up, (fm - base) / y if y > 0.0 else np.inf)
        down = _minimum(down, -base / y if y < 0.0 else np.inf)
    s = _clip(_minimum(up, down), 0.0, 1.0)
    for i in range(4):
        f[i] = _clip(f[i] + s * yaw[i], 0.0, fm)  # clip: round-off only
    # u = M F, summed in order
    for r in range(4):
        out[r] = ((f[0] * M[r, 0] + f[1] * M[r, 1]) + f[2] * M[r, 2]) + f[3] * M[r, 3]


@_jit
def rotor_priority_allocate(p, U, OUT):  # type: ignore[no-untyped-def]
    """``OUT (N, 4) = RotorPriorityAllocation(U)`` row by row; ``OUT`` may be ``U``.

    ``p = (Minv, M, f_max)``.
    """
    Minv, M, fm = p
    rp = np.empty(4)
    yaw = np.empty(4)
    q = np.empty(8)
    slope = np.empty(8)
    f = np.empty(4)
    u = np.empty(4)
    out = np.empty(4)
    for i in range(U.shape[0]):
        for a in range(4):
            u[a] = U[i, a]
        _allocate_row(Minv, M, fm, u, rp, yaw, q, slope, f, out)
        # a NaN or inf command (or one whose rotor thrusts overflow) is allocated as NaN
        # in all four inputs, as RotorPriorityAllocation.__call__ does
        ok = True
        for a in range(4):
            if not (math.isfinite(u[a]) and math.isfinite(out[a])):
                ok = False
        for a in range(4):
            OUT[i, a] = out[a] if ok else np.nan
