"""Compiled kernels of the runtime laws, for the compiled loop (:mod:`rotorlab.sim.compiled`).

Each function evaluates a law's ``step`` (or an estimator's halves) over a batch, row by
row, with the arithmetic of the NumPy law: the law's public arrays (``affine_form()``
and the like) in the same products and sums, so a compiled run equals its NumPy run to
round-off (BLAS may sum a dot product in another order). Roles (:mod:`rotorlab.sim.kernels`)::

    controller  step(p, S, X, R, U)           X: measurement or estimate; U: the command
                step_measured(p, S, X, R, YS, U)   integrators fed by measured outputs
    estimator   estimate(p, S, Y, XH)         the estimate used at time k
                predict(p, S, Y, U)           S advanced to k+1 with the applied U
                estimate_of(p, S, E)          the recorded estimate

A law's ``compiled_kernel(ctx)`` (in its own module) builds the data and names these
functions; compositions (:class:`~rotorlab.laws.OutputFeedback`) are templates that
call their children's functions.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rotorlab.sim.compiled import NUMBA_CACHE

__all__ = [
    "affine_feedback_step",
    "copy_estimate",
    "differentiator_estimate",
    "differentiator_estimate_of",
    "differentiator_predict",
    "filter_pack",
    "filter_unpack",
    "gain_estimate",
    "gain_estimate_of",
    "gain_predict",
    "integral_feedback_step",
    "integral_feedback_step_measured",
    "kalman_estimate",
    "kalman_predict",
    "leading_estimate_of",
    "median_step",
    "no_state_estimate",
    "pid_step",
    "tilt_correction_step",
    "tracking_step",
    "tracking_step_measured",
]

_jit = njit(cache=NUMBA_CACHE, error_model="numpy")


@_jit
def affine_feedback_step(p, S, X, R, U):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.StateFeedback`: ``u = sat(c0 + x @ KT + r @ RT)``.

    ``p = (KT, c0, RT, lo, hi, saturating, has_c0, has_ref)``.
    """
    KT, c0, RT, lo, hi, sat, has_c0, has_ref = p
    N = X.shape[0]
    n, m = KT.shape
    q = RT.shape[0]
    for i in range(N):
        for j in range(m):
            U[i, j] = 0.0
        for a in range(n):
            xa = X[i, a]
            for j in range(m):
                U[i, j] += xa * KT[a, j]
        if has_c0:
            for j in range(m):
                U[i, j] = U[i, j] + c0[j]
        if has_ref:
            for j in range(m):
                acc = 0.0
                for a in range(q):
                    acc += R[i, a] * RT[a, j]
                U[i, j] = U[i, j] + acc
        if sat:
            for j in range(m):
                U[i, j] = min(max(U[i, j], lo[j]), hi[j])


@_jit
def gain_estimate(p, S, Y, XH):  # type: ignore[no-untyped-def]
    """Constant-gain estimator: ``x̂[k|k] = x̂ @ IMCT + y @ MT`` (current), else ``x̂[k|k-1]``.

    ``p = (FT, GT, LT, IMCT, MT, current)``; ``S`` is the prediction x̂[k|k-1] (N, n).
    """
    IMCT, MT, current = p[3], p[4], p[5]
    N, n = S.shape
    for i in range(N):
        if not current:
            for j in range(n):
                XH[i, j] = S[i, j]
            continue
        for j in range(n):
            XH[i, j] = 0.0
        for a in range(n):
            sa = S[i, a]
            for j in range(n):
                XH[i, j] += sa * IMCT[a, j]
        for j in range(n):
            acc = 0.0
            for a in range(MT.shape[0]):
                acc += Y[i, a] * MT[a, j]
            XH[i, j] = XH[i, j] + acc


@_jit
def gain_predict(p, S, Y, U):  # type: ignore[no-untyped-def]
    """Constant-gain estimator: ``x̂[k+1|k] = x̂ @ FT + u @ GT + y @ LT`` (in place)."""
    FT, GT, LT = p[0], p[1], p[2]
    N, n = S.shape
    new = np.empty(n)
    for i in range(N):
        for j in range(n):
            a1 = 0.0
            for a in range(n):
                a1 += S[i, a] * FT[a, j]
            a2 = 0.0
            for a in range(GT.shape[0]):
                a2 += U[i, a] * GT[a, j]
            a3 = 0.0
            for a in range(LT.shape[0]):
                a3 += Y[i, a] * LT[a, j]
            new[j] = a1 + a2 + a3
        for j in range(n):
            S[i, j] = new[j]


@_jit
def gain_estimate_of(p, S, E):  # type: ignore[no-untyped-def]
    """The recorded estimate of a constant-gain estimator: its prediction."""
    N, n = S.shape
    for i in range(N):
        for j in range(n):
            E[i, j] = S[i, j]


copy_estimate = gain_estimate_of


@_jit
def no_state_estimate(p, S, E):  # type: ignore[no-untyped-def]
    """A law without an estimate records nothing (width 0)."""
    return


# ---------------------------------------------------------------- helpers


@_jit
def _clip(v, lo, hi):  # type: ignore[no-untyped-def]
    """``np.minimum(np.maximum(v, lo), hi)`` for one number (NaN stays NaN, as in NumPy)."""
    if v != v:
        return v
    return min(max(v, lo), hi)


@_jit
def _matmul(A, B, out):  # type: ignore[no-untyped-def]
    """``out = A @ B`` (2-D), each entry summed over the inner index in order."""
    n, k = A.shape
    m = B.shape[1]
    for i in range(n):
        for j in range(m):
            acc = 0.0
            for a in range(k):
                acc += A[i, a] * B[a, j]
            out[i, j] = acc


# ---------------------------------------------------------------- IntegralStateFeedback


@_jit
def _isf_close(p, z, v, e, add_D, u):  # type: ignore[no-untyped-def]
    """``IntegralStateFeedback._close`` for one row: ``u`` the command, ``z`` updated.

    ``v`` (m,) the unsaturated command, ``e`` (q,) the tracking error before ``- D_s u``
    (overwritten).
    """
    DsT, KbT, negKz, lo, hi = p[4], p[5], p[6], p[7], p[8]
    sat, mode = p[12], p[15]
    m = v.shape[0]
    q = z.shape[0]
    if not sat:
        for j in range(m):
            u[j] = v[j]
        if add_D:
            for j in range(q):
                acc = 0.0
                for a in range(m):
                    acc += v[a] * DsT[a, j]
                e[j] = e[j] - acc
        for j in range(q):
            z[j] = z[j] + e[j]
        return
    for j in range(m):
        u[j] = _clip(v[j], lo[j], hi[j])
    if add_D:
        for j in range(q):
            acc = 0.0
            for a in range(m):
                acc += u[a] * DsT[a, j]
            e[j] = e[j] - acc
    if mode == 0:
        for j in range(q):
            z[j] = z[j] + e[j]
    elif mode == 1:
        for j in range(q):
            push = False
            for a in range(m):
                s = (1.0 if v[a] > hi[a] else 0.0) - (1.0 if v[a] < lo[a] else 0.0)
                if (s * negKz[a, j]) * e[j] > 0.0:
                    push = True
            if not push:
                z[j] = z[j] + e[j]
    else:
        for j in range(q):
            acc = 0.0
            for a in range(m):
                acc += (u[a] - v[a]) * KbT[a, j]
            z[j] = (z[j] + e[j]) + acc


@_jit
def _isf_command(p, z, x, v):  # type: ignore[no-untyped-def]
    """``v = x @ KxT + z @ KzT [+ c0]`` (``KxT`` the first m columns of ``XT``)."""
    XT, KzT, c0, has_c0 = p[0], p[1], p[2], p[13]
    n = XT.shape[0]
    q = KzT.shape[0]
    for j in range(v.shape[0]):
        a1 = 0.0
        for a in range(n):
            a1 += x[a] * XT[a, j]
        a2 = 0.0
        for a in range(q):
            a2 += z[a] * KzT[a, j]
        v[j] = a1 + a2
        if has_c0:
            v[j] = v[j] + c0[j]


@_jit
def _isf_row(p, z, x, r, u, v, e):  # type: ignore[no-untyped-def]
    """``IntegralStateFeedback.step`` for one row (``e = r - C_s x [- cy]``, then ``- D_s u``)."""
    XT, cy, m, has_cy, has_D = p[0], p[3], p[10], p[14], p[16]
    n = XT.shape[0]
    _isf_command(p, z, x, v)
    for j in range(z.shape[0]):
        acc = 0.0
        for a in range(n):
            acc += x[a] * XT[a, m + j]
        e[j] = r[j] + acc
        if has_cy:
            e[j] = e[j] - cy[j]
    _isf_close(p, z, v, e, has_D, u)


@_jit
def _isf_row_measured(p, z, x, r, ys, u, v, e):  # type: ignore[no-untyped-def]
    """``IntegralStateFeedback.step_measured`` for one row: ``e = r - ys[measured_index]``."""
    midx = p[9]
    _isf_command(p, z, x, v)
    for j in range(z.shape[0]):
        e[j] = r[j] - ys[midx[j]]
    _isf_close(p, z, v, e, False, u)


@_jit
def integral_feedback_step(p, S, X, R, U):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.IntegralStateFeedback` ``step``; ``S`` the integrators z (N, q).

    ``p = (XT, KzT, c0, cy, DsT, KbT, negKz, lo, hi, midx, m, n, saturating, has_c0,
    has_cy, mode, has_D)``.
    """
    m = p[10]
    N, q = S.shape
    v = np.empty(m)
    e = np.empty(q)
    for i in range(N):
        _isf_row(p, S[i], X[i], R[i], U[i], v, e)


@_jit
def integral_feedback_step_measured(p, S, X, R, YS, U):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.IntegralStateFeedback` ``step_measured`` (``YS`` the measurement
    the composition selected; the law's ``measured_index`` picks the tracked outputs)."""
    m = p[10]
    N, q = S.shape
    v = np.empty(m)
    e = np.empty(q)
    for i in range(N):
        _isf_row_measured(p, S[i], X[i], R[i], YS[i], U[i], v, e)


# ---------------------------------------------------------------- TrackingIntegral


@_jit
def _tracking_xi(n, u_eq, x, r, xi):  # type: ignore[no-untyped-def]
    """``ξ = (x - x_ref, u_ref - u_eq)`` for one row."""
    for a in range(n):
        xi[a] = x[a] - r[a]
    for a in range(u_eq.shape[0]):
        xi[n + a] = r[n + a] - u_eq[a]


@_jit
def tracking_step(p, S, X, R, U):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.TrackingIntegral` ``step``: the inner LQI on ξ with ``r = 0``.

    ``p = (inner data, n, u_eq, C_sT)``; ``S`` the inner integrators (N, q).
    """
    inner, n, u_eq = p[0], p[1], p[2]
    m = u_eq.shape[0]
    N, q = S.shape
    xi = np.empty(n + m)
    zero = np.zeros(q)
    v = np.empty(m)
    e = np.empty(q)
    for i in range(N):
        _tracking_xi(n, u_eq, X[i], R[i], xi)
        _isf_row(inner, S[i], xi, zero, U[i], v, e)


@_jit
def tracking_step_measured(p, S, X, R, YS, U):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.TrackingIntegral` ``step_measured``: integrates
    ``p_ref - y[measured_index]`` with ``p_ref = x_ref @ C_sT``."""
    inner, n, u_eq, CsT = p[0], p[1], p[2], p[3]
    m = u_eq.shape[0]
    N, q = S.shape
    xi = np.empty(n + m)
    pref = np.empty(q)
    v = np.empty(m)
    e = np.empty(q)
    for i in range(N):
        _tracking_xi(n, u_eq, X[i], R[i], xi)
        for j in range(q):
            acc = 0.0
            for a in range(n):
                acc += R[i, a] * CsT[a, j]
            pref[j] = acc
        _isf_row_measured(inner, S[i], xi, pref, YS[i], U[i], v, e)


# ---------------------------------------------------------------- PID


@_jit
def pid_step(p, S, Y, R, U):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.PID` ``step``; ``S = [integral | derivative | q_prev]`` (N, 3p).

    ``p = (c, a, bd, kpb, kp, kidt, kbc, lo, hi, saturating, mode)``.
    """
    c, a, bd, kpb, kp, kidt, kbc, lo, hi, sat, mode = p
    N = S.shape[0]
    nc = c.shape[0]
    for i in range(N):
        for j in range(nc):
            r = R[i, j]
            y = Y[i, j]
            q = c[j] * r - y
            d = a[j] * S[i, nc + j] + bd[j] * (q - S[i, 2 * nc + j])
            v = kpb[j] * r - kp[j] * y + S[i, j] + d
            e = r - y
            if not sat:
                U[i, j] = v
                S[i, j] = S[i, j] + kidt[j] * e
            else:
                u = _clip(v, lo[j], hi[j])
                di = kidt[j] * e
                if mode == 1:
                    if (v > hi[j] and di > 0.0) or (v < lo[j] and di < 0.0):
                        di = 0.0
                elif mode == 2:
                    di = di + kbc[j] * (u - v)
                U[i, j] = u
                S[i, j] = S[i, j] + di
            S[i, nc + j] = d
            S[i, 2 * nc + j] = q


# ---------------------------------------------------------------- KalmanFilter


@_jit
def filter_unpack(S, i, x, P):  # type: ignore[no-untyped-def]
    """``x, P`` of run ``i`` from a filter's state row ``[x̂ | P row-major]``."""
    n = x.shape[0]
    for a in range(n):
        x[a] = S[i, a]
        for b in range(n):
            P[a, b] = S[i, n + a * n + b]


@_jit
def filter_pack(S, i, x, P):  # type: ignore[no-untyped-def]
    """Write ``x, P`` as a filter's state row ``i`` (the inverse of :func:`filter_unpack`)."""
    n = x.shape[0]
    for a in range(n):
        S[i, a] = x[a]
        for b in range(n):
            S[i, n + a * n + b] = P[a, b]


@_jit
def _kalman_gain(p, P, PCt, K):  # type: ignore[no-untyped-def]
    """``K = P C^T S^-1`` with ``S = C P C^T + Rv`` (``KalmanFilter._gain``)."""
    C, CT, Rv = p[2], p[3], p[7]
    _matmul(P, CT, PCt)
    nm = C.shape[0]
    Sm = np.empty((nm, nm))
    _matmul(C, PCt, Sm)
    for a in range(nm):
        for b in range(nm):
            Sm[a, b] = Sm[a, b] + Rv[a, b]
    Kt = np.linalg.solve(Sm, np.ascontiguousarray(PCt.T))
    for a in range(K.shape[0]):
        for b in range(nm):
            K[a, b] = Kt[b, a]


@_jit
def _kalman_correct(p, x, K, y, u, use_u, xkk):  # type: ignore[no-untyped-def]
    """``x̂[k|k] = x + K (y - x @ C^T [- u @ D^T])`` (``KalmanFilter._correct``)."""
    CT, DT = p[3], p[4]
    n, nm = CT.shape
    innov = np.empty(nm)
    for j in range(nm):
        acc = 0.0
        for a in range(n):
            acc += x[a] * CT[a, j]
        innov[j] = y[j] - acc
        if use_u:
            acc = 0.0
            for a in range(DT.shape[0]):
                acc += u[a] * DT[a, j]
            innov[j] = innov[j] - acc
    for a in range(n):
        acc = 0.0
        for b in range(nm):
            acc += K[a, b] * innov[b]
        xkk[a] = x[a] + acc


@_jit
def kalman_estimate(p, S, Y, XH):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.KalmanFilter` ``estimate``: x̂[k|k] (current) or x̂[k|k-1].

    ``p = (AT, BT, C, CT, DT, GQG, I, Rv, current)``; ``S = [x̂ | P row-major]`` (N, n + n²).
    """
    current = p[8]
    CT = p[3]
    n, nm = CT.shape
    N = S.shape[0]
    x = np.empty(n)
    P = np.empty((n, n))
    PCt = np.empty((n, nm))
    K = np.empty((n, nm))
    for i in range(N):
        if not current:
            for a in range(n):
                XH[i, a] = S[i, a]
            continue
        filter_unpack(S, i, x, P)
        _kalman_gain(p, P, PCt, K)
        _kalman_correct(p, x, K, Y[i], Y[i], False, XH[i])


@_jit
def kalman_predict(p, S, Y, U):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.KalmanFilter` ``predict``: (x̂, P)[k+1|k] in place (Joseph form)."""
    AT, BT, C, GQG, I, Rv = p[0], p[1], p[2], p[5], p[6], p[7]
    n, nm = p[3].shape
    N = S.shape[0]
    x = np.empty(n)
    P = np.empty((n, n))
    PCt = np.empty((n, nm))
    K = np.empty((n, nm))
    xkk = np.empty(n)
    IKC = np.empty((n, n))
    T1 = np.empty((n, n))
    T2 = np.empty((n, n))
    KR = np.empty((n, nm))
    T3 = np.empty((n, n))
    Pkk = np.empty((n, n))
    for i in range(N):
        filter_unpack(S, i, x, P)
        _kalman_gain(p, P, PCt, K)
        _kalman_correct(p, x, K, Y[i], U[i], True, xkk)
        _matmul(K, C, IKC)
        for a in range(n):
            for b in range(n):
                IKC[a, b] = I[a, b] - IKC[a, b]
        _matmul(IKC, P, T1)
        _matmul(T1, IKC.T, T2)
        _matmul(K, Rv, KR)
        _matmul(KR, K.T, T3)
        for a in range(n):
            for b in range(n):
                Pkk[a, b] = T2[a, b] + T3[a, b]
        for j in range(n):
            a1 = 0.0
            for a in range(n):
                a1 += xkk[a] * AT[a, j]
            a2 = 0.0
            for a in range(BT.shape[0]):
                a2 += U[i, a] * BT[a, j]
            S[i, j] = a1 + a2
        _matmul(AT.T, Pkk, T1)
        _matmul(T1, AT, T2)
        for a in range(n):
            for b in range(n):
                S[i, n + a * n + b] = T2[a, b] + GQG[a, b]


@_jit
def leading_estimate_of(p, S, E):  # type: ignore[no-untyped-def]
    """The recorded estimate held in the first ``E.shape[1]`` columns of the state."""
    N, ne = E.shape
    for i in range(N):
        for j in range(ne):
            E[i, j] = S[i, j]


# ---------------------------------------------------------------- EncoderDifferentiator


@_jit
def _differentiator_rate(p, S, i, y, c):  # type: ignore[no-untyped-def]
    tau, dt, k = p
    a = tau / (tau + dt)
    return a * S[i, k + c] + (1.0 - a) * (y - S[i, c]) / dt


@_jit
def differentiator_estimate(p, S, Y, XH):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.EncoderDifferentiator` ``estimate``: ``(y_1, w_1, y_2, ...)``.

    ``p = (tau, dt, k)``; ``S = [y_prev (k) | rate (k) | xhat (2k)]``.
    """
    k = p[2]
    for i in range(S.shape[0]):
        for c in range(k):
            y = Y[i, c]
            XH[i, 2 * c] = y
            XH[i, 2 * c + 1] = _differentiator_rate(p, S, i, y, c)


@_jit
def differentiator_predict(p, S, Y, U):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.EncoderDifferentiator` ``predict``: store y[k] and the rates."""
    k = p[2]
    for i in range(S.shape[0]):
        for c in range(k):
            y = Y[i, c]
            w = _differentiator_rate(p, S, i, y, c)
            S[i, c] = y
            S[i, k + c] = w
            S[i, 2 * k + 2 * c] = y
            S[i, 2 * k + 2 * c + 1] = w


@_jit
def differentiator_estimate_of(p, S, E):  # type: ignore[no-untyped-def]
    """The last estimate ``xhat`` held in the state."""
    k = p[2]
    for i in range(S.shape[0]):
        for j in range(2 * k):
            E[i, j] = S[i, 2 * k + j]


# ---------------------------------------------------------------- MedianFilter, TiltCorrection


@_jit
def median_step(p, S, Y, R, U):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.MedianFilter` ``step``; ``S = [window (ch, w) row-major | pos |
    primed]``; ``p = (w,)``."""
    w = p[0]
    N = S.shape[0]
    ch = Y.shape[1]
    base = ch * w
    buf = np.empty(w)
    for i in range(N):
        pos = int(S[i, base])
        primed = S[i, base + 1] != 0.0
        for c in range(ch):
            if primed:
                S[i, c * w + pos] = Y[i, c]
            else:
                for s in range(w):
                    S[i, c * w + s] = Y[i, c]
            for s in range(w):
                buf[s] = S[i, c * w + s]
            U[i, c] = np.sort(buf)[w // 2]
        S[i, base] = float((pos + 1) % w)
        S[i, base + 1] = 1.0


@_jit
def tilt_correction_step(p, S, Y, R, U):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.TiltCorrection` ``step``: ``(q, z̄) -> (z, e_x, e_y)``.

    Where the NumPy law raises (a non-finite input, ``z̄ < 0``) the command is NaN.
    """
    for i in range(Y.shape[0]):
        q0, q1, q2, q3, z = Y[i, 0], Y[i, 1], Y[i, 2], Y[i, 3], Y[i, 4]
        ok = z >= 0.0
        for c in range(5):
            if not np.isfinite(Y[i, c]):
                ok = False
        if not ok:
            for j in range(3):
                U[i, j] = np.nan
            continue
        cos_sigma = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3
        U[i, 0] = cos_sigma * z
        U[i, 1] = z * (-2.0 * (q0 * q2 + q1 * q3))
        U[i, 2] = z * (2.0 * (q0 * q1 - q2 * q3))


# ---------------------------------------------------------------- ScheduledStateFeedback

# Padé coefficients of exp (Higham 2005), degrees 3, 5, 7, 9, 13
_PADE3 = (120.0, 60.0, 12.0, 1.0)
_PADE5 = (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0)
_PADE7 = (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0)
_PADE9 = (
    17643225600.0,
    8821612800.0,
    2075673600.0,
    302702400.0,
    30270240.0,
    2162160.0,
    110880.0,
    3960.0,
    90.0,
    1.0,
)
_PADE13 = (
    64764752532480000.0,
    32382376266240000.0,
    7771770303897600.0,
    1187353796428800.0,
    129060195264000.0,
    10559470521600.0,
    670442572800.0,
    33522128640.0,
    1323241920.0,
    40840800.0,
    960960.0,
    16380.0,
    182.0,
    1.0,
)
# largest 1-norm for which the Padé approximant of each degree is exact to double precision
_THETA = (
    1.495585217958292e-2,
    2.539398330063230e-1,
    9.504178996162932e-1,
    2.097847961257068,
    5.371920351148152,
)


@_jit
def _pade_low(A, b, I):  # type: ignore[no-untyped-def]
    """``(U, V)`` of the Padé approximant of degree len(b) - 1 (3, 5, 7 or 9)."""
    A2 = A @ A
    W = b[1] * I
    V = b[0] * I
    P = I
    for j in range(1, (len(b)) // 2):
        P = P @ A2
        W = W + b[2 * j + 1] * P
        V = V + b[2 * j] * P
    return A @ W, V


@_jit
def expm(A):  # type: ignore[no-untyped-def]
    """The matrix exponential by scaling and squaring of a Padé approximant (Higham 2005).

    The degree and the scaling come from the exact 1-norm. ``scipy.linalg.expm`` (Al-Mohy
    and Higham 2009) may pick a lower degree or less scaling; every choice of either is
    accurate to double precision, so the two agree to round-off (tests: 1e-13).
    """
    n = A.shape[0]
    I = np.eye(n)
    nrm = 0.0
    for j in range(n):
        s = 0.0
        for i in range(n):
            s += abs(A[i, j])
        nrm = max(nrm, s)
    if nrm <= _THETA[0]:
        U, V = _pade_low(A, _PADE3, I)
        return np.linalg.solve(V - U, V + U)
    if nrm <= _THETA[1]:
        U, V = _pade_low(A, _PADE5, I)
        return np.linalg.solve(V - U, V + U)
    if nrm <= _THETA[2]:
        U, V = _pade_low(A, _PADE7, I)
        return np.linalg.solve(V - U, V + U)
    if nrm <= _THETA[3]:
        U, V = _pade_low(A, _PADE9, I)
        return np.linalg.solve(V - U, V + U)
    s = 0
    if nrm > _THETA[4]:
        s = max(0, int(np.ceil(np.log2(nrm / _THETA[4]))))
    As = A / 2.0**s
    b = _PADE13
    A2 = As @ As
    A4 = A2 @ A2
    A6 = A2 @ A4
    W1 = b[13] * A6 + b[11] * A4 + b[9] * A2
    W2 = b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * I
    U = As @ (A6 @ W1 + W2)
    Z1 = b[12] * A6 + b[10] * A4 + b[8] * A2
    V = A6 @ Z1 + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * I
    X = np.ascontiguousarray(np.linalg.solve(V - U, V + U))
    for _ in range(s):
        X = X @ X
    return X


@_jit
def riccati_step_kernel(P, A, B, Q, R):  # type: ignore[no-untyped-def]
    """:func:`rotorlab.design.riccati_step`: ``(K, P')`` in its products and order."""
    PB = P @ B
    K = np.linalg.solve(R + B.T @ PB, np.ascontiguousarray(PB.T) @ A)
    Acl = A - B @ K
    Pn = Q + (K.T @ R) @ K + (Acl.T @ P) @ Acl
    return K, 0.5 * (Pn + Pn.T)


@_jit
def scheduled_command(p, S, i, x, r, J, u):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.ScheduledStateFeedback` for row ``i`` from the Jacobian ``J``
    ``[A_c, B_c]`` at the reference: zero-order hold (``expm``), ``iterations`` Riccati
    steps from ``P = S[i]`` (row-major, updated), ``u = sat(u_ref - K (x - x_ref))``.

    ``p = (Q, R, dt, iterations, lo, hi, saturating)``. A non-finite command (where the
    NumPy law raises NonFiniteError) is returned as it is: the loop ends the run.
    """
    Q, R, dt, iterations, lo, hi, sat = p
    n = x.shape[0]
    m = u.shape[0]
    E = np.zeros((n + m, n + m))
    for a in range(n):
        for b in range(n + m):
            E[a, b] = J[a, b] * dt
    Phi = expm(E)
    A = np.ascontiguousarray(Phi[:n, :n])
    B = np.ascontiguousarray(Phi[:n, n:])
    P = np.empty((n, n))
    for a in range(n):
        for b in range(n):
            P[a, b] = S[i, a * n + b]
    for _ in range(iterations):
        P = riccati_step_kernel(P, A, B, Q, R)[1]
    PB = P @ B
    K = np.linalg.solve(R + B.T @ PB, np.ascontiguousarray(PB.T) @ A)
    dx = np.empty(n)
    for a in range(n):
        dx[a] = x[a] - r[a]
    Kdx = K @ dx
    for j in range(m):
        v = r[n + j] - Kdx[j]
        u[j] = _clip(v, lo[j], hi[j]) if sat else v
    for a in range(n):
        for b in range(n):
            S[i, a * n + b] = P[a, b]
