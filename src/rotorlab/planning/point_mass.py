"""Time-optimal point-mass reference through a checkpoint course (direct transcription).

The vehicle is a point mass ``p̈ = u - g e3`` whose specific thrust ``u`` (thrust / mass,
m/s²) is bounded by ``|u| <= u_max`` (u_max = maximum total thrust / mass) and cannot pull
downward (``u_z >= 0``). It starts at rest at the course start and must pass within each
checkpoint's radius, in order; the total time is minimized. The pass region used is the
cube of half-width ``r / sqrt(3)`` inscribed in the sphere of radius r (linear
constraints, which SLSQP handles far better than the curved sphere for r of a few cm);
it is conservative by at most ``r (1 - 1/sqrt(3))`` of path length per checkpoint.

Transcription: each segment i (checkpoint i-1 -> i) has a free duration ``T_i`` split into
``N`` equal intervals of piecewise-constant ``u``. Because the dynamics are a double
integrator, the state at the end of every interval is an exact closed form of (T, u):
``p(t_i) = p0 + Σ_k a_k h_k (t_i - t_mid,k)``, ``v(t_i) = Σ_k a_k h_k`` over the intervals
k before t_i (``a_k = u_k - g e3``, ``h_k = T_seg(k) / N``). SLSQP (scipy) minimizes
``Σ T_i`` subject to ``|p(t_i) - c_i|_∞ <= r_i / sqrt(3)`` and ``|u_k|² <= u_max²``, with the bounds
``u_z >= 0`` and ``T_i >= T_min``, from a feasible start (each segment flown rest to rest
with the largest acceleration along it that the bound allows). Analytic Jacobians. When
SLSQP ends infeasible from the (coarse-to-fine) warm start, the solve is repeated from
the rest-to-rest guess and then from that guess flown 30 % slower (SLSQP's LSQ
subproblem occasionally fails next to an active thrust bound).

Units: m, s, m/s, m/s².
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import minimize

from rotorlab._arrays import frozen
from rotorlab.errors import DomainError, ParameterError

__all__ = [
    "PlannedPath",
    "interval_points",
    "plan_smoothed",
    "plan_time_optimal",
    "rest_to_rest_accel",
]

_E3 = np.array([0.0, 0.0, 1.0])


def rest_to_rest_accel(direction: ArrayLike, u_max: float, g: float) -> float:
    """Largest ``a`` with ``|g e3 ± a d| <= u_max`` and ``g ± a d_z >= 0`` (m/s²).

    The acceleration magnitude along the unit vector ``d`` available both to speed up
    and to slow down (a rest-to-rest bang-bang flight along d).
    """
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    dz = float(d[2])
    disc = g * g * dz * dz - g * g + u_max * u_max
    a = min(-s * g * dz + math.sqrt(disc) for s in (1.0, -1.0))
    if abs(dz) > 0.0:
        a = min(a, g / abs(dz))
    return a


@dataclass(frozen=True, eq=False)
class PlannedPath:
    """A piecewise-constant-acceleration point-mass path (the planner's result).

    Attributes
    ----------
    segment_times : (S,) ndarray
        Duration (s) of each segment (start -> checkpoint 1, ...).
    total_time : float
        Sum of the segment times (s).
    t_knots : (S N + 1,) ndarray
        Interval boundaries (s), from 0.
    p_knots, v_knots : (S N + 1, 3) ndarray
        Position (m) and velocity (m/s) at the knots.
    accel : (S N, 3) ndarray
        Acceleration ``u - g e3`` (m/s²) on each interval.
    specific_thrust : (S N, 3) ndarray
        ``u`` on each interval (m/s²).
    u_max : float
        The specific-thrust bound used (m/s²).
    miss_distance : (S,) ndarray
        ``|p(t_i) - c_i|`` (m) at each segment end (<= the radius); for a plan made by
        :func:`plan_smoothed`, that of the smoothed path ``p_w(t_i)``.
    success : bool
        The optimizer's flag; ``message`` its text.
    smoothing : float
        The smoothing half-width (s) the plan was made for (0: the raw path).
    """

    segment_times: np.ndarray
    total_time: float
    t_knots: np.ndarray
    p_knots: np.ndarray
    v_knots: np.ndarray
    accel: np.ndarray
    specific_thrust: np.ndarray
    u_max: float
    miss_distance: np.ndarray
    success: bool
    message: str
    smoothing: float = 0.0
    _I1: np.ndarray = field(init=False, repr=False)
    _I2: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for name in (
            "segment_times",
            "t_knots",
            "p_knots",
            "v_knots",
            "accel",
            "specific_thrust",
            "miss_distance",
        ):
            object.__setattr__(self, name, frozen(np.array(getattr(self, name), dtype=float)))
        if self.accel.shape[0] + 1 != self.t_knots.shape[0]:
            raise ParameterError("PlannedPath: accel needs one row per interval.")
        # first and second antiderivatives of the position at the knots (zero at t = 0),
        # exact for piecewise-constant acceleration (for ``smoothed``)
        pk, vk, a = self.p_knots, self.v_knots, self.accel
        h = np.diff(self.t_knots)[:, None]
        dI1 = pk[:-1] * h + vk[:-1] * h**2 / 2 + a * h**3 / 6
        I1 = np.vstack([np.zeros(3), np.cumsum(dI1, axis=0)])
        dI2 = I1[:-1] * h + pk[:-1] * h**2 / 2 + vk[:-1] * h**3 / 6 + a * h**4 / 24
        I2 = np.vstack([np.zeros(3), np.cumsum(dI2, axis=0)])
        object.__setattr__(self, "_I1", frozen(I1))
        object.__setattr__(self, "_I2", frozen(I2))

    @property
    def segment_end_times(self) -> np.ndarray:
        """Times (s) at which the path reaches each checkpoint's sphere."""
        return np.cumsum(self.segment_times)

    @property
    def position_integrals(self) -> tuple[np.ndarray, np.ndarray]:
        """``(I1, I2)`` (knots, 3): the first and second antiderivatives of the position
        at the knots (zero at t = 0; m s and m s²), read-only (for backends: the compiled
        reference samples the smoothed path from them)."""
        return self._I1, self._I2

    def sample(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at times ``t`` (s); held at rest after the end.

        Returns arrays of shape ``(*t.shape, 3)``. Before 0 the start is returned; after
        ``total_time`` the final position with zero velocity and acceleration.
        """
        ts = np.asarray(t, dtype=float)
        tc = np.clip(ts, 0.0, self.total_time)
        k = np.clip(np.searchsorted(self.t_knots, tc, side="right") - 1, 0, len(self.accel) - 1)
        tau = (tc - self.t_knots[k])[..., None]
        a = self.accel[k]
        v = self.v_knots[k] + a * tau
        p = self.p_knots[k] + self.v_knots[k] * tau + 0.5 * a * tau * tau
        after = (ts > self.total_time)[..., None]
        v = np.where(after, 0.0, v)
        a = np.where(after, 0.0, a)
        return p, v, a

    def _moments(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(I2, I1, p, v, a)`` at ``t`` of the path extended at constant velocity.

        Before 0 the path coasts backwards from the start at its start velocity, after
        ``total_time`` it coasts on at its final velocity (zero acceleration on both
        sides, so position and velocity stay continuous); ``I1`` and ``I2`` are the
        first and second antiderivatives of the position, zero at t = 0.
        """
        tk, pk, vk, a = self.t_knots, self.p_knots, self.v_knots, self.accel
        I1k, I2k = self._I1, self._I2
        T = self.total_time
        # base point and acceleration of the piece containing t (coast pieces: a = 0)
        k = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(a) - 1)
        before, after = t < 0.0, t > T
        k_end = len(a)  # index of the last knot
        kb = np.where(before, 0, np.where(after, k_end, k))
        ab = np.where((before | after)[..., None], 0.0, a[k])
        tau = (t - tk[kb])[..., None]
        p0, v0, i1, i2 = pk[kb], vk[kb], I1k[kb], I2k[kb]
        v = v0 + ab * tau
        p = p0 + v0 * tau + ab * tau**2 / 2
        I1 = i1 + p0 * tau + v0 * tau**2 / 2 + ab * tau**3 / 6
        I2 = i2 + i1 * tau + p0 * tau**2 / 2 + v0 * tau**3 / 6 + ab * tau**4 / 24
        return I2, I1, p, v, ab

    def smoothed(self, t: ArrayLike, window: float) -> tuple[np.ndarray, ...]:
        """The path averaged with a triangular kernel of half-width ``window`` (s).

        Returns position, velocity, acceleration, jerk and snap, each ``(*t.shape, 3)``,
        of ``p_w = p * k_w`` with ``k_w(s) = (window - |s|) / window²`` (the convolution
        of two boxes of width ``window``), computed exactly from central second
        differences of the path and its antiderivatives: ``p_w = Δ² I2 / w²``,
        ``v_w = Δ² I1 / w²``, ``a_w = Δ² p / w²``, ``j_w = Δ² v / w²``,
        ``s_w = Δ² a / w²`` with ``Δ² f = f(t + w) - 2 f(t) + f(t - w)``. The smoothed
        acceleration is continuous and piecewise quadratic, its jerk continuous and its
        snap bounded: a flatness reference with continuous attitude and body rates and
        bounded torque. The path is extended at constant velocity beyond its ends
        (see ``_moments``). ``window`` must be > 0.
        """
        w = float(window)
        if not w > 0.0:
            raise ParameterError(f"window must be > 0 s, got {window!r}.")
        ts = np.asarray(t, dtype=float)
        lo, mid, hi = self._moments(ts - w), self._moments(ts), self._moments(ts + w)
        out = tuple((h_ - 2.0 * m_ + l_) / (w * w) for l_, m_, h_ in zip(lo, mid, hi, strict=True))
        return out


def interval_points(
    T: np.ndarray, U: np.ndarray, p0: np.ndarray, v0: np.ndarray, g: float, N: int
) -> tuple[np.ndarray, np.ndarray]:
    """Positions at the midpoint and the end of every thrust interval, and their Jacobian.

    ``T`` (S,) segment times, ``U`` (S N, 3) specific thrusts (N intervals per segment),
    from ``p0`` moving at ``v0``. Returns ``P`` (2 S N, 3), the midpoint then the end of
    each interval in order, and ``J`` (2 S N, 3, S + 3 S N), ``dP / d(T, U.ravel())``.
    Closed form of the double integrator: the position at ``τ`` inside interval k is
    ``p0 + v0 τ + Σ_{j<k} a_j h_j (τ - tm_j) + a_k (τ - t_k)² / 2`` with ``a = U - g e3``,
    ``h_j`` the interval lengths and ``tm_j`` their midpoints.
    """
    S = T.shape[0]
    K = S * N
    seg = np.repeat(np.arange(S), N)
    loc = np.tile(np.arange(N), S) + 0.5
    q_int = np.repeat(np.arange(K), 2)  # interval of each query point
    q_f = np.tile([0.5, 1.0], K)  # fraction of its interval
    q_seg = seg[q_int]
    q_idx = (loc - 0.5)[q_int]  # index of the interval inside its segment
    before = (q_int[:, None] > np.arange(K)[None, :]).astype(float)  # (Q, K)
    segs = np.arange(S)[:, None]
    h = T[seg] / N
    t_start = np.cumsum(T) - T
    tm = t_start[seg] + loc * h
    tau = t_start[q_seg] + (q_idx + q_f) * h[q_int]
    Cq = before * h[None, :] * (tau[:, None] - tm[None, :])
    Cq[np.arange(2 * K), q_int] = 0.5 * q_f * q_f * h[q_int] ** 2
    dh = (seg[None, :] == segs).astype(float) / N  # (S, K): d h_k / d T_s
    dtau = (segs < q_seg[None, :]) + (segs == q_seg[None, :]) * ((q_idx + q_f)[None, :] / N)
    dtm = (segs < seg[None, :]) + dh * loc[None, :]  # (S, K)
    dC = dh[None, :, :] * (tau[:, None, None] - tm[None, None, :]) + h[None, None, :] * (
        dtau.T[:, :, None] - dtm[None, :, :]
    )  # (Q, S, K)
    dC = dC * before[:, None, :]
    dC[np.arange(2 * K), :, q_int] = (q_f * q_f * h[q_int])[:, None] * dh[:, q_int].T
    A = U - g * _E3
    P = p0 + tau[:, None] * v0 + Cq @ A
    jT = np.einsum("qsk,kc->qcs", dC, A) + v0[None, :, None] * dtau.T[:, None, :]
    jU = Cq[:, None, :, None] * np.eye(3)[None, :, None, :]  # (Q, c, K, c')
    return P, np.concatenate([jT, jU.reshape(2 * K, 3, 3 * K)], axis=2)


def _end_velocity_box(
    end_speed: float | None, end_velocity: tuple[ArrayLike, ArrayLike] | None
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(lo, hi) of the final velocity (m/s) from ``end_speed`` and ``end_velocity``, or
    (None, None) when neither is given."""
    if end_speed is None and end_velocity is None:
        return None, None
    lo, hi = np.full(3, -np.inf), np.full(3, np.inf)
    if end_speed is not None:
        if not end_speed >= 0.0:
            raise ParameterError(f"end_speed must be >= 0 m/s, got {end_speed:g}.")
        lo, hi = np.maximum(lo, -end_speed), np.minimum(hi, end_speed)
    if end_velocity is not None:
        try:
            elo, ehi = (np.asarray(v, dtype=float).reshape(3) for v in end_velocity)
        except (TypeError, ValueError):
            raise ParameterError(
                f"end_velocity must be a pair (lo, hi) of three numbers each (m/s), got "
                f"{end_velocity!r}."
            ) from None
        if not (np.all(elo <= 0.0) and np.all(ehi >= 0.0)):
            raise ParameterError(
                f"end_velocity needs lo <= 0 <= hi on every axis (rest must be allowed), got "
                f"lo = {elo.tolist()}, hi = {ehi.tolist()}."
            )
        lo, hi = np.maximum(lo, elo), np.minimum(hi, ehi)
    # the SLSQP rows are finite: an open side becomes a bound no path reaches
    return np.maximum(lo, -1e6), np.minimum(hi, 1e6)


def _volume_box(
    volume: tuple[ArrayLike, ArrayLike] | None,
) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """(lo, hi, (finite lower sides, finite upper sides)) of ``plan_time_optimal``'s box."""
    if volume is None:
        inf = np.full(3, np.inf)
        return -inf, inf, (np.zeros(3, bool), np.zeros(3, bool))
    try:
        lo, hi = (np.asarray(v, dtype=float).reshape(3) for v in volume)
    except (TypeError, ValueError):
        raise ParameterError(
            f"volume must be a pair (lo, hi) of three numbers each (m), got {volume!r}."
        ) from None
    if np.isnan(lo).any() or np.isnan(hi).any() or np.any(lo >= hi) or np.any(lo == np.inf):
        raise ParameterError(
            f"volume (lo, hi) must satisfy lo < hi on every axis, got lo = {lo.tolist()}, "
            f"hi = {hi.tolist()}."
        )
    return lo, hi, (np.isfinite(lo), np.isfinite(hi))


def plan_time_optimal(
    start: ArrayLike,
    checkpoints: ArrayLike,
    radii: ArrayLike,
    *,
    u_max: float,
    g: float = 9.81,
    intervals: int = 8,
    stop_at_end: bool = False,
    min_segment_time: float = 0.05,
    max_iterations: int = 500,
    warm_start: PlannedPath | None = None,
    max_tilt: float | None = None,
    min_vertical: float = 0.0,
    start_velocity: ArrayLike | None = None,
    end_speed: float | None = None,
    end_velocity: tuple[ArrayLike, ArrayLike] | None = None,
    volume: tuple[ArrayLike, ArrayLike] | None = None,
) -> PlannedPath:
    """Minimum-time point-mass path from rest through the checkpoints (module docstring).

    Parameters
    ----------
    start : (3,) array_like
        Start position (m), at rest unless ``start_velocity`` is given.
    checkpoints : (S, 3) array_like
        Checkpoints (m) in order.
    radii : float or (S,) array_like
        Pass radius (m) of each checkpoint, > 0.
    u_max : float
        Bound on the specific thrust ``|u| = |thrust| / mass`` (m/s²); must exceed g (else the
        vehicle cannot hover).
    g : float
        Gravity (m/s²).
    intervals : int
        Piecewise-constant thrust intervals per segment (N >= 1).
    stop_at_end : bool
        Also require rest at the last checkpoint (default: free final velocity).
    end_speed : float, optional
        Bound (m/s, >= 0) on each component of the final velocity, ``|v_end|_∞ <=
        end_speed``: a path that arrives at the last checkpoint fast but not flat out
        (a tracking vehicle can still catch it); ignored with ``stop_at_end``.
    end_velocity : (lo, hi), optional
        Bounds (m/s; each a (3,) array_like with ``lo <= 0 <= hi``) on the final velocity
        per axis, with ``end_speed`` if both are given (e.g. slow enough toward a near wall
        to brake before it); ignored with ``stop_at_end``.
    min_segment_time : float
        Lower bound on each segment time (s).
    max_iterations : int
        SLSQP iteration limit.
    max_tilt : float, optional
        Also bound the thrust direction to within ``max_tilt`` (rad) of vertical,
        ``u_z >= cos(max_tilt) |u|`` (a trackable path for a vehicle whose attitude
        cannot flip instantly); default none (the pure point mass).
    min_vertical : float
        Lower bound (m/s², >= 0) on the vertical specific thrust ``u_z``; 0 (default)
        allows free fall, a positive value keeps the rotors spinning (and the attitude
        defined) on a path meant to be tracked.
    start_velocity : (3,) array_like, optional
        Velocity (m/s) at the start (default rest): a plan from a moving vehicle's state
        (re-planning after a missed checkpoint). The closed forms gain ``v0 t``.
    volume : (lo, hi), optional
        A box (m; each a (3,) array_like, ``-inf``/``inf`` for an open side) the path must
        stay in: its position at the midpoint and the end of every thrust interval lies
        within ``[lo, hi]`` (between those points a path can bulge out by at most
        ``|a| h² / 32``, 2 cm for 10 m/s² at h = 0.25 s: give the box a margin). Default
        none. The start is not constrained (a re-plan may start outside it).
    warm_start : PlannedPath, optional
        A solution of the same course with ``intervals`` a multiple of its own; its
        segment times and (repeated) thrusts start the optimizer. By default a solution
        with 2 intervals per segment is computed first and used (coarse-to-fine), which
        is several times faster than starting from the rest-to-rest guess.

    Returns
    -------
    PlannedPath

    Raises
    ------
    DomainError
        If ``u_max <= g`` or the optimizer ends on an infeasible point.
    """
    p0 = np.asarray(start, dtype=float).reshape(3)
    v0 = np.zeros(3) if start_velocity is None else np.asarray(start_velocity, float).reshape(3)
    if not np.all(np.isfinite(v0)):
        raise ParameterError(f"start_velocity must be finite, got {v0}.")
    cps = np.atleast_2d(np.asarray(checkpoints, dtype=float))
    S = cps.shape[0]
    r = np.broadcast_to(np.asarray(radii, dtype=float), (S,)).copy()
    if not u_max > g:
        raise DomainError(
            f"u_max = {u_max:g} m/s^2 must exceed g = {g:g} m/s^2: the vehicle cannot hover; "
            "raise the maximum thrust or lower the mass."
        )
    if intervals < 1:
        raise ParameterError(f"intervals must be >= 1, got {intervals}.")
    N = int(intervals)
    K = S * N
    seg = np.repeat(np.arange(S), N)
    loc = np.tile(np.arange(N), S) + 0.5
    low = np.tril(np.ones((S, S)))  # low[i, j] = 1 if j <= i

    def coeffs(T: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        h = T[seg] / N
        t_end = np.cumsum(T)
        t_start = t_end - T
        tm = t_start[seg] + loc * h
        active = seg[None, :] <= np.arange(S)[:, None]
        Cp = np.where(active, h[None, :] * (t_end[:, None] - tm[None, :]), 0.0)
        # d Cp[i, k] / d T[j]
        dh = (seg[None, :] == np.arange(S)[:, None]).astype(float) / N  # (S_j, K)
        dtend = low  # dtend[i, j]
        dtm = (np.arange(S)[:, None] < seg[None, :]).astype(float) + dh * loc[None, :]  # (j, K)
        dC = (
            dh[None, :, :] * (t_end[:, None, None] - tm[None, None, :])
            + h[None, None, :] * (dtend[:, :, None] - dtm[None, :, :])
        ) * active[:, None, :]
        return Cp, dC, h

    def unpack(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return z[:S], z[S:].reshape(K, 3)

    def positions(z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        T, U = unpack(z)
        Cp, dC, _ = coeffs(T)
        A = U - g * _E3
        return p0 + np.cumsum(T)[:, None] * v0 + Cp @ A, Cp, dC, A

    box = r / math.sqrt(3.0)

    def cons_cp(z: np.ndarray) -> np.ndarray:
        e = positions(z)[0] - cps
        return np.concatenate([(box[:, None] - e).ravel(), (box[:, None] + e).ravel()])

    def jac_cp(z: np.ndarray) -> np.ndarray:
        _, Cp, dC, A = positions(z)
        jT = np.einsum("ijk,kc->icj", dC, A)  # d e[i, c] / d T[j]
        jT = jT + v0[None, :, None] * low[:, None, :]  # the v0 t_end[i] term
        jU = Cp[:, None, :, None] * np.eye(3)[None, :, None, :]  # (i, c, k, c')
        J = np.concatenate([jT, jU.reshape(S, 3, 3 * K)], axis=2).reshape(3 * S, S + 3 * K)
        return np.vstack([-J, J])

    def cons_u(z: np.ndarray) -> np.ndarray:
        U = unpack(z)[1]
        return u_max**2 - np.sum(U * U, axis=1)

    def jac_u(z: np.ndarray) -> np.ndarray:
        U = unpack(z)[1]
        J = np.zeros((K, S + 3 * K))
        rows = np.arange(K)
        for c in range(3):
            J[rows, S + 3 * rows + c] = -2.0 * U[:, c]
        return J

    def cons_v(z: np.ndarray) -> np.ndarray:
        T, U = unpack(z)
        h = T[seg] / N
        return v0 + ((U - g * _E3) * h[:, None]).sum(axis=0)

    def jac_v(z: np.ndarray) -> np.ndarray:
        T, U = unpack(z)
        h = T[seg] / N
        A = U - g * _E3
        J = np.zeros((3, S + 3 * K))
        for j in range(S):
            J[:, j] = A[seg == j].sum(axis=0) / N
        for c in range(3):
            J[c, S + 3 * np.arange(K) + c] = h
        return J

    # the volume: positions at the midpoint (f = 1/2) and end (f = 1) of every interval
    box_lo, box_hi, vol_rows = _volume_box(volume)
    v_lo, v_hi = _end_velocity_box(end_speed, end_velocity)

    def cons_vol(z: np.ndarray) -> np.ndarray:
        T, U = unpack(z)
        P = interval_points(T, U, p0, v0, g, N)[0]
        return np.concatenate(
            [(box_hi - P)[:, vol_rows[1]].ravel(), (P - box_lo)[:, vol_rows[0]].ravel()]
        )

    def jac_vol(z: np.ndarray) -> np.ndarray:
        T, U = unpack(z)
        J = interval_points(T, U, p0, v0, g, N)[1]
        return np.concatenate(
            [-J[:, vol_rows[1]].reshape(-1, S + 3 * K), J[:, vol_rows[0]].reshape(-1, S + 3 * K)]
        )

    # feasible start: each segment rest to rest, bang-bang along it, aimed at the centre
    T0 = np.empty(S)
    U0 = np.empty((K, 3))
    prev = p0
    for i in range(S):
        d = cps[i] - prev
        dist = float(np.linalg.norm(d))
        if dist < 1e-9:
            T0[i] = max(min_segment_time, 0.1)
            U0[i * N : (i + 1) * N] = g * _E3
        else:
            a = 0.999 * rest_to_rest_accel(d, u_max, g)
            T0[i] = max(2.0 * math.sqrt(dist / a), min_segment_time)
            a = 4.0 * dist / T0[i] ** 2
            half = np.arange(N) + 0.5 < N / 2.0
            mid = (np.arange(N) + 0.5 == N / 2.0).astype(float)
            sign = np.where(half, 1.0, -1.0) * (1.0 - mid)
            U0[i * N : (i + 1) * N] = g * _E3 + (sign * a)[:, None] * (d / dist)
        prev = cps[i]
    if np.any(v0 != 0.0):
        # moving start: time to brake first, then the least-norm change of the guessed
        # accelerations that puts every segment end on its checkpoint (linear in A)
        speed = float(np.linalg.norm(v0))
        T0[0] += 2.0 * speed / (0.999 * rest_to_rest_accel(v0, u_max, g))
        Cp = coeffs(T0)[0]
        A0 = U0 - g * _E3
        miss = cps - p0 - np.cumsum(T0)[:, None] * v0 - Cp @ A0
        A0 = A0 + Cp.T @ np.linalg.solve(Cp @ Cp.T, miss)
        U0 = A0 + g * _E3
    rest_guess = (T0.copy(), U0.copy())  # each segment flown rest to rest
    if warm_start is None and N > 2 and N % 2 == 0:
        try:
            warm_start = plan_time_optimal(
                p0,
                cps,
                r,
                u_max=u_max,
                g=g,
                intervals=N // 2,
                stop_at_end=stop_at_end,
                min_segment_time=min_segment_time,
                max_iterations=max_iterations,
                max_tilt=max_tilt,
                min_vertical=min_vertical,
                start_velocity=v0,
                end_speed=end_speed,
                end_velocity=end_velocity,
                volume=volume,
            )
        except DomainError:
            warm_start = None  # the coarse problem failed: start from the guess instead
    if warm_start is not None:
        n_ws = warm_start.accel.shape[0] // S
        if warm_start.segment_times.shape[0] != S or N % n_ws != 0:
            raise ParameterError(
                f"warm_start has {warm_start.segment_times.shape[0]} segments of {n_ws} "
                f"intervals; it needs {S} segments and a divisor of {N} intervals."
            )
        T0 = warm_start.segment_times.copy()
        U0 = np.repeat(warm_start.specific_thrust, N // n_ws, axis=0)
    # Scaled problem: thrusts in units of u_max and every constraint O(1) near activity
    # (SLSQP starts from an identity Hessian, so unscaled variables crawl).
    xs = np.concatenate([np.ones(S), np.full(3 * K, u_max)])
    uz_min = float(min_vertical) / u_max
    if not 0.0 <= min_vertical < g:
        raise ParameterError(f"min_vertical must be in [0, g), got {min_vertical:g} m/s^2.")
    # fallbacks: the rest-to-rest guess, then the same flown 30 % slower (further inside the
    # thrust bound: SLSQP's LSQ subproblem sometimes fails near an active bound)
    Tr, Ur = rest_guess
    slow = (1.3 * Tr, g * _E3 + (Ur - g * _E3) / 1.3**2)
    starts = ([] if warm_start is None else [(T0, U0)]) + [rest_guess, slow]
    scp = np.tile(np.repeat(1.0 / box, 3), 2)
    su = 1.0 / u_max**2
    constraints = [
        {
            "type": "ineq",
            "fun": lambda w: scp * cons_cp(w * xs),
            "jac": lambda w: scp[:, None] * jac_cp(w * xs) * xs,
        },
        {
            "type": "ineq",
            "fun": lambda w: su * cons_u(w * xs),
            "jac": lambda w: su * jac_u(w * xs) * xs,
        },
    ]
    if max_tilt is not None:
        c2 = math.cos(max_tilt) ** 2

        def cons_tilt(w: np.ndarray) -> np.ndarray:
            U = w[S:].reshape(K, 3)
            return U[:, 2] ** 2 - c2 * np.sum(U * U, axis=1)

        def jac_tilt(w: np.ndarray) -> np.ndarray:
            U = w[S:].reshape(K, 3)
            J = np.zeros((K, S + 3 * K))
            rows = np.arange(K)
            for c in range(3):
                J[rows, S + 3 * rows + c] = -2.0 * c2 * U[:, c] + (2.0 * U[:, 2] if c == 2 else 0.0)
            return J

        constraints.append({"type": "ineq", "fun": cons_tilt, "jac": jac_tilt})
    has_volume = bool(vol_rows[0].any() or vol_rows[1].any())
    if has_volume:
        sv = 10.0  # 1 / (0.1 m): a row is O(1) near activity
        constraints.append(
            {
                "type": "ineq",
                "fun": lambda w: sv * cons_vol(w * xs),
                "jac": lambda w: sv * jac_vol(w * xs) * xs,
            }
        )
    if stop_at_end:
        constraints.append(
            {"type": "eq", "fun": lambda w: cons_v(w * xs), "jac": lambda w: jac_v(w * xs) * xs}
        )
    elif v_lo is not None and v_hi is not None:
        constraints.append(
            {
                "type": "ineq",
                "fun": lambda w: np.concatenate([v_hi - cons_v(w * xs), cons_v(w * xs) - v_lo]),
                "jac": lambda w: np.vstack([-jac_v(w * xs) * xs, jac_v(w * xs) * xs]),
            }
        )
    bounds = [(min_segment_time, None)] * S + [
        b for _ in range(K) for b in ((None, None), (None, None), (uz_min, None))
    ]
    grad = np.concatenate([np.ones(S), np.zeros(3 * K)])
    tol = 1e-6 * max(1.0, float(np.max(r)) ** 2)
    # from the warm start; if SLSQP fails from there, once more from the rest-to-rest guess
    for T_start, U_start in starts:
        U_start = U_start.copy()
        U_start[:, 2] = np.maximum(U_start[:, 2], min_vertical)
        z0 = np.concatenate([T_start, U_start.ravel()])
        res = minimize(
            lambda w: float(np.sum(w[:S])),
            z0 / xs,
            jac=lambda w: grad,
            bounds=bounds,
            constraints=constraints,
            method="SLSQP",
            options={"maxiter": max_iterations, "ftol": 1e-8},
        )
        z = res.x * xs
        feasible = bool(
            np.all(cons_cp(z) >= -tol * 1e2)
            and np.all(cons_u(z) >= -1e-6 * u_max**2)
            and (not stop_at_end or np.all(np.abs(cons_v(z)) < 1e-5))
            and (
                stop_at_end
                or v_lo is None
                or bool(np.all(cons_v(z) <= v_hi + 1e-5) and np.all(cons_v(z) >= v_lo - 1e-5))
            )
            and (not has_volume or bool(np.all(cons_vol(z) >= -1e-6)))
        )
        if feasible:
            break
    if not feasible:
        raise DomainError(
            f"the time-optimal planner ended on an infeasible point ({res.message}); try more "
            "intervals or larger checkpoint radii."
        )
    T, U = unpack(z)
    h = T[seg] / N
    A = U - g * _E3
    t_knots = np.concatenate([[0.0], np.cumsum(h)])
    v_knots = v0 + np.vstack([np.zeros(3), np.cumsum(A * h[:, None], axis=0)])
    dp = v_knots[:-1] * h[:, None] + 0.5 * A * (h * h)[:, None]
    p_knots = np.vstack([p0, p0 + np.cumsum(dp, axis=0)])
    ends = p_knots[N::N]
    return PlannedPath(
        segment_times=T,
        total_time=float(np.sum(T)),
        t_knots=t_knots,
        p_knots=p_knots,
        v_knots=v_knots,
        accel=A,
        specific_thrust=U,
        u_max=float(u_max),
        miss_distance=np.linalg.norm(ends - cps, axis=1),
        success=bool(res.success),
        message=str(res.message),
    )


def plan_smoothed(
    start: ArrayLike,
    checkpoints: ArrayLike,
    radii: ArrayLike,
    *,
    window: float,
    iterations: int = 2,
    **options: object,
) -> PlannedPath:
    """A :func:`plan_time_optimal` path whose *smoothed* version passes the checkpoints.

    A reference smoothed by :meth:`PlannedPath.smoothed` (half-width ``window`` s) cuts
    the corners of the bang-bang plan: at a checkpoint where the acceleration reverses,
    ``p_w(t_i)`` lies ``≈ Δa w² / 12`` inside the turn, 5-9 cm on the default course at
    w = 0.2-0.35 s, most of a 10 cm checkpoint radius. This plans through shifted
    targets ``c_i + (p(t_i) - p_w(t_i))``, the displacement of the previous plan's
    smoothing, ``iterations`` times (the displacement changes little from one plan to
    the next; one iteration brings the misses of the default course to the radius), so
    that ``p_w(t_i)`` lands within ``radii`` of ``c_i``; each re-plan starts from the
    previous one (``warm_start``); with a ``volume``, a shifted target beyond its box is
    moved onto it (the smoothed path then passes a checkpoint at a wall as close as the
    box allows). ``options`` go to :func:`plan_time_optimal` (``u_max`` required). The
    result's ``miss_distance`` is ``|p_w(t_i) - c_i|`` and ``smoothing`` is ``window``.
    """
    w = float(window)
    if not (math.isfinite(w) and w >= 0.0):
        raise ParameterError(f"window must be >= 0 s, got {window!r}.")
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 0:
        raise ParameterError(f"iterations must be an integer >= 0, got {iterations!r}.")
    cps = np.atleast_2d(np.asarray(checkpoints, dtype=float))
    volume = options.get("volume")
    box_lo, box_hi, _ = _volume_box(volume)  # type: ignore[arg-type]
    plan = plan_time_optimal(start, cps, radii, **options)  # type: ignore[arg-type]
    if w == 0.0:
        return plan
    for _ in range(iterations):
        te = plan.segment_end_times
        shift = plan.sample(te)[0] - plan.smoothed(te, w)[0]
        targets = cps + shift
        if volume is not None:  # a shifted target beyond a wall: as close as the box allows
            targets = np.clip(targets, box_lo, box_hi)
        plan = plan_time_optimal(
            start,
            targets,
            radii,
            warm_start=plan,
            **options,  # type: ignore[arg-type]
        )
    pw = plan.smoothed(plan.segment_end_times, w)[0]
    return replace(plan, miss_distance=np.linalg.norm(pw - cps, axis=1), smoothing=w)
