"""Compiled kernels of the loop's parts in :mod:`rotorlab.sim`: sensors, actuators,
disturbances, references and stop conditions (roles of :mod:`rotorlab.sim.kernels`).

Each evaluates its part's NumPy method over the batch with the same arithmetic, and
random parts draw from the same generator in the same order (for each draw of the NumPy
part, all rows in C order), so a compiled run equals its NumPy run.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rotorlab.sim.compiled import NUMBA_CACHE

__all__ = [
    "bounds_check",
    "clip_apply",
    "clip_saturate",
    "constant_reference_step",
    "constant_sample",
    "dead_zone_apply",
    "first_order_lag_apply",
    "input_offset_apply",
    "payload_sample",
    "pulse_sample",
    "rate_limit_apply",
    "record_rows",
    "rotor_apply",
    "rotor_saturate",
    "sensor_measure",
    "step_sample",
    "wind_force_sample",
]

_jit = njit(cache=NUMBA_CACHE, error_model="numpy")


@_jit
def record_rows(rec, kr, A):  # type: ignore[no-untyped-def]
    """``rec[kr] = A`` (the compiled loop's records, (K, N, w) <- (N, w))."""
    for i in range(A.shape[0]):
        for c in range(A.shape[1]):
            rec[kr, i, c] = A[i, c]


@_jit
def constant_reference_step(p, S, t, X, R, EV):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.ConstantReference`: ``r = value`` (``p = (value,)``)."""
    value = p[0]
    for i in range(R.shape[0]):
        for j in range(value.shape[0]):
            R[i, j] = value[j]


@_jit
def bounds_check(p, t, X, U, HIT):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.StateBounds`: a state outside ``[lo, hi]`` (``p = (idx, lo, hi)``)."""
    idx, lo, hi = p
    for i in range(X.shape[0]):
        hit = False
        for c in range(idx.shape[0]):
            v = X[i, idx[c]]
            if v < lo[c] or v > hi[c]:
                hit = True
        HIT[i] = hit


@_jit
def tilt_check(p, t, X, U, HIT):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.TiltLimit`: ``cos(tilt) < cos(limit)`` (``p = (idx, cos_limit,
    ahead, rate_idx, h, margin, never)``: two Euler angles or four quaternion entries,
    scalar first; with ``ahead`` also ``tilt + hypot(rates) h + margin >= never``, rad)."""
    idx, c_lim, ahead, ridx, h, margin, never = p
    for i in range(X.shape[0]):
        if idx.shape[0] == 2:
            c = np.cos(X[i, idx[0]]) * np.cos(X[i, idx[1]])
        else:
            q0 = X[i, idx[0]]
            q1 = X[i, idx[1]]
            q2 = X[i, idx[2]]
            q3 = X[i, idx[3]]
            c = (q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3) / (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
        hit = c < c_lim
        if ahead:
            w = np.hypot(X[i, ridx[0]], X[i, ridx[1]])
            cc = min(max(c, -1.0), 1.0) if c == c else c
            hit = hit or np.arccos(cc) + w * h + margin >= never
        HIT[i] = hit


@_jit
def estimate_error_check(p, t, X, E, HIT):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.EstimateDivergence`: ``not |E[ei] - X[xi]| <= lim`` for any
    named state (``p = (xi, ei, lim)``; ``E`` is the law's estimate, NaN triggers)."""
    xi, ei, lim = p
    for i in range(X.shape[0]):
        hit = False
        for j in range(xi.shape[0]):
            if not abs(E[i, ei[j]] - X[i, xi[j]]) <= lim[j]:
                hit = True
        HIT[i] = hit


@_jit
def constant_sample(p, S, t, X, V):  # type: ignore[no-untyped-def]
    """A constant disturbance: ``p = (values (N, c),)``, one row per run."""
    vals = p[0]
    for i in range(V.shape[0]):
        for c in range(V.shape[1]):
            V[i, c] = vals[i, c]


@_jit
def clip_saturate(p, U, OUT):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.Saturation`: ``clip(u, lower, upper)`` (``p = (lower, upper)``)."""
    lo, hi = p
    for i in range(U.shape[0]):
        for j in range(U.shape[1]):
            OUT[i, j] = min(max(U[i, j], lo[j]), hi[j])


@_jit
def clip_apply(p, S, U, OUT, dt):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.Saturation` as an actuator."""
    clip_saturate(p, U, OUT)


# ---------------------------------------------------------------- sensors


@_jit
def sensor_measure(p, S, t, Y, OUT):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.Sensor`: every corruption of ``Sensor.measure``, in its order.

    Parameters
    ----------
    p : tuple
        ``(bias, has_bias, walk_rate, has_walk, std, has_noise, outlier_p, has_outliers,
        outlier_values, use_values, outlier_magnitude, quantization, has_quantization,
        dropout_p, has_dropout, delay, rngs)``: per-output ``(k,)`` arrays, the flags of
        the active corruptions, the outlier readings ``(nv,)``, ``delay`` in samples and
        the generators (one for the batch, or one per run).
    S : (N, ns) ndarray
        Per run: the random-walk bias ``[0, k)``, the time of the latest sample ``k``, the
        number of samples taken ``k + 1``, the latest output ``[k + 2, 2k + 2)``, then the
        ring buffer of the ``delay + 1`` latest corrupted samples (``k`` columns each).
    t : float
        The sample time in s.
    Y : (N, k) ndarray
        The true outputs.
    OUT : (N, k) ndarray
        The measurement.

    Notes
    -----
    Every draw of ``measure`` is one scalar draw here per row and output in C order, each
    kind of draw (walk, noise, outlier hit, outlier value or sign, dropout) for all rows
    before the next, so a shared generator gives the NumPy batch's numbers and per-run
    generators each run's own.
    """
    (
        bias,
        has_bias,
        walk_rate,
        has_walk,
        std,
        has_noise,
        outlier_p,
        has_outliers,
        values,
        use_values,
        magnitude,
        quant,
        has_quant,
        dropout_p,
        has_dropout,
        delay,
        rngs,
    ) = p
    N, k = Y.shape
    per_run = len(rngs) > 1
    tl = k
    ns = k + 1
    last = k + 2
    buf = 2 * k + 2
    # random-walk bias: advanced from the second sample on
    if has_walk:
        for i in range(N):
            if S[i, ns] > 0.0:
                g = rngs[i] if per_run else rngs[0]
                h = t - S[i, tl]
                for c in range(k):
                    S[i, c] = S[i, c] + np.sqrt(walk_rate[c] * h) * g.standard_normal()
    for i in range(N):
        for c in range(k):
            OUT[i, c] = Y[i, c]
    if has_bias:
        for i in range(N):
            for c in range(k):
                OUT[i, c] = OUT[i, c] + bias[c]
    if has_walk:
        for i in range(N):
            for c in range(k):
                OUT[i, c] = OUT[i, c] + S[i, c]
    if has_noise:
        for i in range(N):
            g = rngs[i] if per_run else rngs[0]
            for c in range(k):
                OUT[i, c] = OUT[i, c] + std[c] * g.standard_normal()
    if has_outliers:
        hit = np.empty((N, k), dtype=np.bool_)
        for i in range(N):
            g = rngs[i] if per_run else rngs[0]
            for c in range(k):
                hit[i, c] = g.random() < outlier_p[c]
        nv = values.shape[0]
        for i in range(N):
            g = rngs[i] if per_run else rngs[0]
            for c in range(k):
                if use_values:
                    pick = values[g.integers(0, nv)]
                    if hit[i, c]:
                        OUT[i, c] = pick
                else:
                    sign = -1.0 if g.random() < 0.5 else 1.0
                    if hit[i, c]:
                        OUT[i, c] = OUT[i, c] + sign * magnitude[c]
    if has_quant:
        for i in range(N):
            for c in range(k):
                q = quant[c]
                OUT[i, c] = q * np.rint(OUT[i, c] / q)  # np.round: half to even
    if delay > 0:
        for i in range(N):
            s = int(S[i, ns])
            w = buf + (s % (delay + 1)) * k
            r = buf + (max(0, s - delay) % (delay + 1)) * k
            for c in range(k):
                S[i, w + c] = OUT[i, c]
            for c in range(k):
                OUT[i, c] = S[i, r + c]
    if has_dropout:
        for i in range(N):
            if S[i, ns] > 0.0:  # the first sample is never dropped
                g = rngs[i] if per_run else rngs[0]
                draw = g.random()
                for c in range(k):
                    if draw < dropout_p[c]:
                        OUT[i, c] = S[i, last + c]
            for c in range(k):
                S[i, last + c] = OUT[i, c]
    for i in range(N):
        S[i, ns] = S[i, ns] + 1.0
        S[i, tl] = t


# ---------------------------------------------------------------- actuators


@_jit
def rotor_saturate(p, U, OUT):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.RotorSaturation` of a :class:`~rotorlab.models.Quadrotor6DOF`.

    ``u -> inputs_to_rotor_thrusts -> clip(F_i, 0, F_max) -> rotor_thrusts_to_inputs``
    with the model's arithmetic; ``p = (l, yaw_moment_ratio, max_rotor_thrust)``.
    """
    arm, kappa, fmax = p
    for i in range(U.shape[0]):
        t4 = 0.25 * U[i, 0]
        rx = U[i, 1] / (2.0 * arm)
        ry = U[i, 2] / (2.0 * arm)
        rz = U[i, 3] / (4.0 * kappa)
        f1 = min(max(t4 + rx + rz, 0.0), fmax)
        f2 = min(max(t4 + ry - rz, 0.0), fmax)
        f3 = min(max(t4 - rx + rz, 0.0), fmax)
        f4 = min(max(t4 - ry - rz, 0.0), fmax)
        OUT[i, 0] = f1 + f2 + f3 + f4
        OUT[i, 1] = arm * (f1 - f3)
        OUT[i, 2] = arm * (f2 - f4)
        OUT[i, 3] = kappa * (f1 - f2 + f3 - f4)


@_jit
def rotor_apply(p, S, U, OUT, dt):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.RotorSaturation` as an actuator (see :func:`rotor_saturate`)."""
    rotor_saturate(p, U, OUT)


@_jit
def rate_limit_apply(p, S, U, OUT, dt):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.RateLimit`: ``u = s + clip(u_cmd - s, -rate dt, rate dt)``.

    ``p = (rate (m,),)``; ``S`` (N, m) the previous output (starts at ``u0``).
    """
    rate = p[0]
    for i in range(U.shape[0]):
        for j in range(U.shape[1]):
            step = rate[j] * dt
            v = S[i, j] + min(max(U[i, j] - S[i, j], -step), step)
            OUT[i, j] = v
            S[i, j] = v


@_jit
def dead_zone_apply(p, S, U, OUT, dt):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.DeadZone`: ``center + sign(e) max(|e| - width/2, 0)``.

    ``p = (width (m,), center (m,))``, ``e = u_cmd - center``.
    """
    width, center = p
    for i in range(U.shape[0]):
        for j in range(U.shape[1]):
            e = U[i, j] - center[j]
            half = 0.5 * width[j]
            OUT[i, j] = center[j] + np.sign(e) * np.maximum(np.abs(e) - half, 0.0)


@_jit
def first_order_lag_apply(p, S, U, OUT, dt):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.FirstOrderLag`: one exact step of ``τ u̇_a = u_cmd - u_a``.

    ``p = (a, 1 - a, τ/dt, -expm1(-dt/τ), output)`` per input, computed by NumPy for the
    loop's law period (``output``: 0 average, 1 start, 2 end); ``S`` (N, m) the lag
    output ``u_a(t_k)`` (starts at ``u0``).
    """
    a, b, ratio, em1, output = p
    for i in range(U.shape[0]):
        for j in range(U.shape[1]):
            u = U[i, j]
            x0 = S[i, j]
            x1 = a[j] * x0 + b[j] * u
            if output == 0:
                OUT[i, j] = u + (x0 - u) * ratio[j] * em1[j]
            elif output == 1:
                OUT[i, j] = x0
            else:
                OUT[i, j] = x1
            S[i, j] = x1


@_jit
def delay_apply(p, S, U, OUT, dt):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.Delay`: ``u = u_cmd[k - d]`` through a shift register.

    ``p = (d,)``; ``S`` (N, d m) the ``d`` pending commands, oldest first (starts ``u0``).
    """
    d = p[0]
    m = U.shape[1]
    for i in range(U.shape[0]):
        for j in range(m):
            if d == 0:
                OUT[i, j] = U[i, j]
                continue
            OUT[i, j] = S[i, j]
            for s in range(d - 1):
                S[i, s * m + j] = S[i, (s + 1) * m + j]
            S[i, (d - 1) * m + j] = U[i, j]


@_jit
def input_offset_apply(p, S, U, OUT, dt):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.InputOffset`: ``u_cmd + offset`` (``p = (offset (m,),)``)."""
    offset = p[0]
    for i in range(U.shape[0]):
        for j in range(U.shape[1]):
            OUT[i, j] = U[i, j] + offset[j]


# ---------------------------------------------------------------- disturbances


@_jit
def step_sample(p, S, t, X, V):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.StepDisturbance` at ``t`` (``value_at``, 1e-9 s tolerance).

    ``p = (times, values, table)``: per channel (``values`` (1, c), channel ``c`` on from
    ``times[c]``) or a table (``values`` (steps, c), row ``j - 1`` after ``j`` steps).
    """
    times, values, table = p
    tt = t + 1e-9
    N, nc = V.shape
    if table:
        j = 0
        for r in range(times.shape[0]):
            if times[r] <= tt:
                j += 1
        for i in range(N):
            for c in range(nc):
                V[i, c] = 0.0 if j == 0 else values[j - 1, c]
    else:
        for i in range(N):
            for c in range(nc):
                V[i, c] = values[0, c] if times[c] <= tt else 0.0


@_jit
def payload_sample(p, S, t, X, V):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.PayloadChange`: ``mass`` from ``at_time`` on (``p = (mass, at)``)."""
    mass, at = p
    v = mass if t >= at - 1e-9 else 0.0
    for i in range(V.shape[0]):
        V[i, 0] = v


@_jit
def pulse_sample(p, S, t, X, V):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.PulseDisturbance`: ``amplitude`` inside a pulse, else 0.

    ``p = (starts, duration, amplitude (c,))`` (1e-9 s tolerance at the edges).
    """
    starts, duration, amplitude = p
    on = False
    for r in range(starts.shape[0]):
        s = starts[r]
        if t >= s - 1e-9 and t < s + duration - 1e-9:
            on = True
    f = 1.0 if on else 0.0
    for i in range(V.shape[0]):
        for c in range(V.shape[1]):
            V[i, c] = amplitude[c] * f


# ---------------------------------------------------------------- wind


@_jit
def wind_force_sample(p, S, t, X, V):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.sim.WindForce` of a :class:`~rotorlab.sim.DrydenWind` or a
    :class:`~rotorlab.sim.SteadyWind`, through quadratic or linear drag, row by row.

    Parameters
    ----------
    p : tuple
        ``(dryden (N,), stationary (N,), phi (N, 5, 5), G (N, 5, 5), G0 (N, 5, 5), mean
        (N, 3), out (N, 3, 5), quadratic (N,), coef (N, 3), vel (N, 3), relative (N,),
        rngs)``: per row the wind kind (1 Dryden, 0 steady), the stationary start, the
        exact discretization ``Φ`` and noise factor ``G`` (``G Gᵀ = Q_d``) at the law
        period, the stationary factor ``G0`` (``G0 G0ᵀ = P``), the mean (or steady) wind,
        the filter output map (world frame), the drag law (1: ``(½ ρ C_dA |v| ) v``, 0:
        ``k v``) and its coefficient, the velocity states, ``relative`` and the generators
        (one for the batch or one per run).
    S : (N, 6) ndarray
        Per row the filter state (5) and 1.0 once the first sample was taken.

    Notes
    -----
    ``DrydenWind.init`` draws the stationary start (5 normals per row) and ``sample``
    draws 5 normals per row at every later sample. Here the start is drawn at the first
    sample, which comes before any other draw of the loop after the parts' ``init`` (a
    disturbance is sampled first and the first Dryden sample draws nothing else), so the
    numbers, per generator, come in the NumPy order.
    """
    dryden, stationary, phi, G, G0, mean, out, quadratic, coef, vel, relative, rngs = p
    N = V.shape[0]
    per_run = len(rngs) > 1
    z = np.empty(5)
    xn = np.empty(5)
    w = np.empty(3)
    for i in range(N):
        if dryden[i]:
            g = rngs[i] if per_run else rngs[0]
            if S[i, 5] == 0.0:
                if stationary[i]:
                    for a in range(5):
                        z[a] = g.standard_normal()
                    for j in range(5):
                        acc = 0.0
                        for a in range(5):
                            acc += z[a] * G0[i, j, a]
                        S[i, j] = acc
                S[i, 5] = 1.0
            else:
                for a in range(5):
                    z[a] = g.standard_normal()
                for j in range(5):
                    acc = 0.0
                    for a in range(5):
                        acc += S[i, a] * phi[i, j, a]
                    noise = 0.0
                    for a in range(5):
                        noise += z[a] * G[i, j, a]
                    xn[j] = acc + noise
                for j in range(5):
                    S[i, j] = xn[j]
            for c in range(3):
                acc = 0.0
                for a in range(5):
                    acc += S[i, a] * out[i, c, a]
                w[c] = mean[i, c] + acc
        else:
            for c in range(3):
                w[c] = mean[i, c]
        if relative[i]:
            for c in range(3):
                w[c] = w[c] - X[i, vel[i, c]]
        if quadratic[i]:
            speed = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
            for c in range(3):
                V[i, c] = coef[i, c] * speed * w[c]
        else:
            for c in range(3):
                V[i, c] = coef[i, c] * w[c]
