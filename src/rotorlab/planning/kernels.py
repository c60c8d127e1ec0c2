"""Compiled kernels of the checkpoint course, for the compiled loop (:mod:`rotorlab.sim.compiled`).

- :func:`checkpoint_reference_step`: :class:`~rotorlab.planning.CheckpointReference` (the
  reference role ``step(p, S, t, X, R, EV)``), row by row with the arithmetic of
  ``CheckpointReference._step1``: the checkpoint test, the plan clock and its holds,
  the planned path (:meth:`PlannedPath.sample` / :meth:`PlannedPath.smoothed`) through
  the flatness map (:meth:`Quadrotor6DOF.flat_state_input`), and the steps.
- :func:`course_finished`: :class:`~rotorlab.planning.CourseFinished` (the stop role
  ``check(p, t, X, U, HIT)``), the progress of :meth:`CourseFinished.advance` kept in
  two writable arrays of its data (the stop role has no state argument).

A re-plan (``CheckpointReference.replan``, SciPy's SLSQP) cannot be compiled: the kernel
calls it back in Python (numba's ``objmode``, :func:`replan_packed`), from the reference
object registered under the key in its data, with the arguments the NumPy reference
passes, and flies the returned plan compiled. Plans are kept as packed arrays
(:func:`pack_plan`) in two typed lists of the kernel's data (index 0: the reference's
own plan; each re-plan appends one), so a run may re-plan any number of times.

The event codes of the reference (``EV``; :func:`event_of` turns them into the NumPy
reference's events): ``i`` checkpoint ``i + 1`` reached, ``K + i`` checkpoint ``i + 1``
missed and re-planned, ``2 K + i`` checkpoint ``i + 1`` missed by the plan (a step to
it), for ``K`` checkpoints.
"""

from __future__ import annotations

import math
import weakref
from typing import Any

import numpy as np
from numba import njit, objmode

from rotorlab.sim.compiled import NUMBA_CACHE
from rotorlab.sim.result import Event

__all__ = [
    "checkpoint_reference_step",
    "course_finished",
    "event_of",
    "flat_state_input",
    "pack_plan",
    "plan_moments",
    "plan_sample",
    "plan_smoothed_at",
    "register_reference",
    "replan_packed",
]

_jit = njit(cache=NUMBA_CACHE, error_model="numpy")

# columns of a packed plan table: the knots' t, p (3), v (3), the interval's
# acceleration (3; the last row, the end knot, is zero) and the antiderivatives I1, I2 (3)
_T, _P, _V, _A, _I1, _I2 = 0, 1, 4, 7, 10, 13
#: meta of a packed plan: (total_time, smoothing, number of segments, segment end times...)
_META = 3


def pack_plan(plan: Any) -> tuple[np.ndarray, np.ndarray]:
    """A :class:`~rotorlab.planning.PlannedPath` as ``(table (L, 16), meta)`` (see above).

    The arrays are the plan's own (its knots, its ``position_integrals``, its
    ``segment_end_times``), so the kernel samples the same numbers as the NumPy methods.
    """
    tk = np.asarray(plan.t_knots, dtype=float)
    L = tk.shape[0]
    tab = np.zeros((L, 16))
    tab[:, _T] = tk
    tab[:, _P : _P + 3] = plan.p_knots
    tab[:, _V : _V + 3] = plan.v_knots
    tab[: L - 1, _A : _A + 3] = plan.accel
    I1, I2 = plan.position_integrals
    tab[:, _I1 : _I1 + 3] = I1
    tab[:, _I2 : _I2 + 3] = I2
    ends = np.asarray(plan.segment_end_times, dtype=float)
    meta = np.concatenate([[float(plan.total_time), float(plan.smoothing), ends.size], ends])
    return np.ascontiguousarray(tab), np.ascontiguousarray(meta)


# ---------------------------------------------------------------- re-plans, in Python

_REFERENCES: weakref.WeakValueDictionary[int, Any] = weakref.WeakValueDictionary()


def register_reference(ref: Any) -> int:
    """The key under which the kernel finds ``ref`` to call its ``replan`` (weakly held)."""
    key = id(ref)
    _REFERENCES[key] = ref
    return key


def replan_packed(key: int, x: np.ndarray, j: int) -> tuple[np.ndarray, np.ndarray]:
    """``ref.replan_from(x, j)`` packed (:func:`pack_plan`); empty arrays when it gives
    None (no feasible plan, or a non-finite state: the NumPy reference's fallback)."""
    ref = _REFERENCES[int(key)]
    plan = ref.replan_from(np.asarray(x, dtype=float), int(j))
    if plan is None:
        return np.zeros((0, 16)), np.zeros(0)
    return pack_plan(plan)


@_jit
def _replan(key, x, j, tables, metas):  # type: ignore[no-untyped-def]
    """Call :func:`replan_packed` in Python; the new plan's index in the lists, or -1."""
    with objmode(tab="float64[:, ::1]", meta="float64[::1]"):
        tab, meta = replan_packed(key, x, j)
    if tab.shape[0] == 0:
        return -1
    tables.append(tab)
    metas.append(meta)
    return len(tables) - 1


# ---------------------------------------------------------------- the planned path


@_jit
def _search_right(tab, t):  # type: ignore[no-untyped-def]
    """``np.searchsorted(t_knots, t, side="right")`` of the table's knots."""
    L = tab.shape[0]
    if t != t:  # NaN sorts last
        return L
    lo, hi = 0, L
    while lo < hi:
        mid = (lo + hi) // 2
        if tab[mid, _T] <= t:
            lo = mid + 1
        else:
            hi = mid
    return lo


@_jit
def plan_sample(tab, T, t, out):  # type: ignore[no-untyped-def]
    """:meth:`PlannedPath.sample` at one time: ``out`` (3, 3) rows p, v, a."""
    nint = tab.shape[0] - 1
    tc = min(max(t, 0.0), T)
    k = min(max(_search_right(tab, tc) - 1, 0), nint - 1)
    tau = tc - tab[k, _T]
    after = t > T
    for c in range(3):
        a = tab[k, _A + c]
        v0 = tab[k, _V + c]
        out[0, c] = tab[k, _P + c] + v0 * tau + 0.5 * a * tau * tau
        out[1, c] = 0.0 if after else v0 + a * tau
        out[2, c] = 0.0 if after else a


@_jit
def plan_moments(tab, T, t, out):  # type: ignore[no-untyped-def]
    """``PlannedPath._moments`` at one time: ``out`` (5, 3) rows I2, I1, p, v, a."""
    nint = tab.shape[0] - 1
    k = min(max(_search_right(tab, t) - 1, 0), nint - 1)
    before = t < 0.0
    after = t > T
    kb = 0 if before else (nint if after else k)
    tau = t - tab[kb, _T]
    tau2 = tau * tau  # NumPy's tau**2 is a square
    tau3 = tau**3.0  # pow, as NumPy's tau**3
    tau4 = tau**4.0
    for c in range(3):
        ab = 0.0 if (before or after) else tab[k, _A + c]
        p0 = tab[kb, _P + c]
        v0 = tab[kb, _V + c]
        i1 = tab[kb, _I1 + c]
        i2 = tab[kb, _I2 + c]
        out[4, c] = ab
        out[3, c] = v0 + ab * tau
        out[2, c] = p0 + v0 * tau + ab * tau2 / 2
        out[1, c] = i1 + p0 * tau + v0 * tau2 / 2 + ab * tau3 / 6
        out[0, c] = i2 + i1 * tau + p0 * tau2 / 2 + v0 * tau3 / 6 + ab * tau4 / 24


@_jit
def plan_smoothed_at(tab, T, t, w, out):  # type: ignore[no-untyped-def]
    """:meth:`PlannedPath.smoothed` at one time (``w`` > 0): ``out`` (5, 3) rows p, v, a,
    jerk, snap."""
    lo = np.empty((5, 3))
    mid = np.empty((5, 3))
    hi = np.empty((5, 3))
    plan_moments(tab, T, t - w, lo)
    plan_moments(tab, T, t, mid)
    plan_moments(tab, T, t + w, hi)
    ww = w * w
    for r in range(5):
        for c in range(3):
            out[r, c] = (hi[r, c] - 2.0 * mid[r, c] + lo[r, c]) / ww


@_jit
def flat_state_input(prm, pva, full, xr, ur):  # type: ignore[no-untyped-def]
    """:meth:`Quadrotor6DOF.flat_state_input` of one sample, same expressions.

    ``prm = (m, g, drag, Ixx, Iyy, Izz)``; ``pva`` rows p, v, a (and jerk, snap when
    ``full``); writes the state ``xr`` (12) and the input ``ur`` (4).
    """
    m, g, drag, ixx, iyy, izz = prm
    fx = m * (pva[2, 0] + 0.0) + drag * pva[1, 0]
    fy = m * (pva[2, 1] + 0.0) + drag * pva[1, 1]
    fz = m * (pva[2, 2] + g) + drag * pva[1, 2]
    thrust = math.sqrt(fx * fx + fy * fy + fz * fz)
    h = np.hypot(fx, fz)
    theta = math.atan2(fx, fz)
    phi = math.atan2(-fy, h)
    for i in range(12):
        xr[i] = 0.0
    for i in range(3):
        xr[i] = pva[0, i]
        xr[3 + i] = pva[1, i]
    xr[6] = phi
    xr[7] = theta
    for i in range(4):
        ur[i] = 0.0
    ur[0] = thrust
    if not full:
        return
    dfx = m * pva[3, 0] + drag * pva[2, 0]
    dfy = m * pva[3, 1] + drag * pva[2, 1]
    dfz = m * pva[3, 2] + drag * pva[2, 2]
    ddfx = m * pva[4, 0] + drag * pva[3, 0]
    ddfy = m * pva[4, 1] + drag * pva[3, 1]
    ddfz = m * pva[4, 2] + drag * pva[3, 2]
    h2 = h * h
    F2 = thrust * thrust
    nth = fz * dfx - fx * dfz
    dh2 = 2.0 * (fx * dfx + fz * dfz)
    dtheta = nth / h2
    ddtheta = ((fz * ddfx - fx * ddfz) * h2 - nth * dh2) / (h2 * h2)
    dh = 0.5 * dh2 / h
    ddh = (dfx * dfx + fx * ddfx + dfz * dfz + fz * ddfz) / h - dh * dh / h
    nph = fy * dh - h * dfy
    dF2 = 2.0 * (fx * dfx + fy * dfy + fz * dfz)
    dphi = nph / F2
    ddphi = ((fy * ddh - h * ddfy) * F2 - nph * dF2) / (F2 * F2)
    sph = math.sin(phi)
    cph = math.cos(phi)
    w0 = dphi
    w1 = cph * dtheta
    w2 = -sph * dtheta
    wd0 = ddphi
    wd1 = -sph * dphi * dtheta + cph * ddtheta
    wd2 = -cph * dphi * dtheta - sph * ddtheta
    xr[9] = w0
    xr[10] = w1
    xr[11] = w2
    jw0 = ixx * w0
    jw1 = iyy * w1
    jw2 = izz * w2
    ur[1] = ixx * wd0 + (w1 * jw2 - w2 * jw1)
    ur[2] = iyy * wd1 + (w2 * jw0 - w0 * jw2)
    ur[3] = izz * wd2 + (w0 * jw1 - w1 * jw0)


@_jit
def _plan_reference(tab, meta, clock, prm, r):  # type: ignore[no-untyped-def]
    """``smoothed_reference(plan, clock, model, plan.smoothing)`` into ``r`` (16)."""
    T = meta[0]
    w = meta[1]
    xr = r[0:12]
    ur = r[12:16]
    if w <= 0.0:
        pva = np.empty((3, 3))
        plan_sample(tab, T, clock, pva)
        flat_state_input(prm, pva, False, xr, ur)
    else:
        pva = np.empty((5, 3))
        plan_smoothed_at(tab, T, clock, w, pva)
        flat_state_input(prm, pva, True, xr, ur)


# ---------------------------------------------------------------- the reference


@_jit
def _step_to(Nx, u_eq, Nu, c, r):  # type: ignore[no-untyped-def]
    """``concatenate([Nx @ c, u_eq + Nu @ c])`` into ``r``."""
    n = Nx.shape[0]
    for a in range(n):
        acc = 0.0
        for b in range(c.shape[0]):
            acc += Nx[a, b] * c[b]
        r[a] = acc
    for a in range(Nu.shape[0]):
        acc = 0.0
        for b in range(c.shape[0]):
            acc += Nu[a, b] * c[b]
        r[n + a] = u_eq[a] + acc


@_jit
def _inside(x, cps, radii, i):  # type: ignore[no-untyped-def]
    """``np.linalg.norm(x[:3] - cps[i]) <= radii[i]``."""
    d0 = x[0] - cps[i, 0]
    d1 = x[1] - cps[i, 1]
    d2 = x[2] - cps[i, 2]
    return math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) <= radii[i]


@_jit
def _event(code, new):  # type: ignore[no-untyped-def]
    if code >= 0:
        raise RuntimeError(
            "CheckpointReference kernel: two events of one run in one sample (the compiled "
            "loop records one per run and sample)"
        )
    return new


@_jit
def _checkpoint_row(p, s, t, x, r):  # type: ignore[no-untyped-def]
    """``CheckpointReference._step1`` of one run; its state ``s`` updated; the event code."""
    cps, radii, planned, has_replan, Nx, u_eq, Nu, prm, tables, metas, key = p
    K = cps.shape[0]
    i = int(s[0])
    clock = s[1]
    t_last = s[2]
    holds = int(s[3])
    pi = int(s[4])  # the plan flown: -1 the reference's own (tables[0])
    first = int(s[5])
    code = -1
    clock = clock + (t - t_last)
    while i < K and _inside(x, cps, radii, i):
        code = _event(code, i)
        if planned:
            e = metas[max(pi, 0)][_META + i - first]
            if clock > e:
                clock = e  # resume the plan where it stopped
        i += 1
    done = False
    if planned and i >= K and has_replan:
        if first < K:  # course done: brake to rest on the last checkpoint (first = K)
            new = _replan(key, x, K - 1, tables, metas)
            if new >= 0:
                pi = new
                first = K
                clock = 0.0
            else:
                pi = -1
                first = K + 1  # no stopping plan: the step below
        if first == K:
            _plan_reference(tables[pi], metas[pi], clock, prm, r)
            done = True
    if not done and (not planned or i >= K):
        _step_to(Nx, u_eq, Nu, cps[min(i, K - 1)], r)
        done = True
    if not done:
        e = metas[max(pi, 0)][_META + i - first]
        if clock > e and has_replan:
            new = _replan(key, x, i, tables, metas)
            if new >= 0:
                holds += 1
                code = _event(code, K + i)
                pi = new
                first = i
                clock = 0.0
                e = metas[pi][_META + i - first]
        if clock > e:
            if clock - (t - t_last) <= e:
                holds += 1
                code = _event(code, 2 * K + i)
            clock = e + 1e-12
            _step_to(Nx, u_eq, Nu, cps[i], r)
        else:
            j = max(pi, 0)
            _plan_reference(tables[j], metas[j], clock, prm, r)
    s[0] = i
    s[1] = clock
    s[2] = t
    s[3] = holds
    s[4] = pi
    s[5] = first
    return code


@_jit
def checkpoint_reference_step(p, S, t, X, R, EV):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.planning.CheckpointReference` over the batch, run by run.

    ``p = (checkpoints (K, 3), radii (K,), planned, has_replan, Nx, u_eq, Nu, model
    parameters (m, g, drag, Ixx, Iyy, Izz), plan tables, plan metas, reference key)``;
    ``S`` rows ``(target, clock, t_last, holds, plan, first)`` (``RefState``; ``plan``
    the index of the flown plan in the lists, -1 the own one).
    """
    for i in range(X.shape[0]):
        code = _checkpoint_row(p, S[i], t, X[i], R[i])
        if code >= 0:
            EV[i] = code


def event_of(n_checkpoints: int) -> Any:
    """The ``info["event"]`` of the kernel: an event code -> the NumPy reference's Event."""
    K = int(n_checkpoints)

    def event(code: int, t: float, run: int | None) -> Event:
        kind, i = divmod(int(code), K)
        if kind == 0:
            return Event(t, "checkpoint reached", f"checkpoint {i + 1} of {K}", run)
        if kind == 1:
            return Event(t, "plan hold", f"checkpoint {i + 1} missed; re-planned", run)
        return Event(t, "plan hold", f"checkpoint {i + 1} missed by the plan; stepping to it", run)

    return event


# ---------------------------------------------------------------- the stop condition


@_jit
def course_finished(p, t, X, U, HIT):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.planning.CourseFinished`: ``advance`` then ``finished``, per run.

    ``p = (checkpoints (K, 3), radii (K,), settle, target (N,), done_at (N,))``; the last
    two are the progress (:class:`~rotorlab.planning.CourseProgress`), updated in place.
    """
    cps, radii, settle, target, done_at = p
    K = cps.shape[0]
    for i in range(X.shape[0]):
        tg = target[i]
        for _ in range(K):  # at most K checkpoints can be passed in one sample
            if tg >= K:
                break
            if not _inside(X[i], cps, radii, tg):
                break
            tg += 1
        target[i] = tg
        if tg >= K and math.isnan(done_at[i]):
            done_at[i] = t
        d = done_at[i]
        HIT[i] = (not math.isnan(d)) and t >= d + settle - 1e-9
