"""Reference 000's navigation fusion filter (section X): position, velocity and
acceleration from camera, sonar, thrust model and accelerometer, with bias rejection and
chi-square innovation gating.

000's model (slides "Kinematics in continuous / discrete time", "Modelling noise")::

    x_nav = (r, v) in R^6,   d/dt x_nav = [0 I; 0 0] x_nav + [0; I] a
    y_nav = (r, a1, a2) = [I 0; 0 0; 0 0] x_nav + [0; I; I] a + v + G_d d,   d+ = d

with the step-``h`` discretization ``A_d = [I hI; 0 I]``, ``B_d = [h²/2 I; h I]``
(exact for ``a`` held over the step). All vectors are in the **world frame** (x, y
horizontal, z up; gravity ``(0, 0, -g)``):

- ``r = (x, y, z)`` [m]: the camera's ``(x, y)`` and the sonar's altitude, the sonar's
  slant range corrected for the tilt with 000's quaternion method
  (:func:`rotorlab.rotation.tilt_corrected_altitude`), after 000's median filter;
- ``a1`` [m/s²]: 000's acceleration "from the attitude module", the thrust model
  ``a1 = κ Σ n_i² R(q) e3 - g e3`` with ``κ = C_T ρ D⁴ / m`` (:func:`thrust_acceleration`;
  ``κ`` as identified by :mod:`rotorlab.ident.navigation`);
- ``a2`` [m/s²]: the accelerometer's specific force ``f_B`` (body frame; ``+g`` along
  body z when level and still) rotated to the world frame, minus gravity:
  ``a2 = R(q) f_B - g e3`` (:func:`navigation_measurement`).

000 writes ``y_nav ∈ R^12``; its own ``C_nav`` (3 + 6 rows), ``v_k ∈ R^9`` and ``G_d ∈
R^{9×?}`` make it ``R^9`` (``r``, ``a1``, ``a2``: 3 each), which is used here.

The acceleration ``a`` is the unknown input of 000's model; the filter estimates it as a
state with a random walk (``a+ = a + w_a``), i.e. the input disturbance of
:func:`rotorlab.linear.with_input_disturbance`. The augmented model keeps 000's
matrices verbatim as blocks: ``A = [A_d B_d; 0 I]``, ``C = [C_nav D_nav]``
(:func:`navigation_model`).

**Biases** (000: "is there a bias in r and/or a1 and/or a2?"): ``G_d`` selects output
channels; each chosen channel gets a constant bias state ``d_<channel>``
(:func:`rotorlab.linear.with_output_disturbance`). The default :data:`DEFAULT_BIASES`:

- ``a1_z``: the thrust model's vertical bias (a thrust-gain error ``δκ`` gives ``δκ Σ n²``
  ≈ ``g δκ/κ`` at hover: C_T, K_v, a sagging battery);
- ``a2_x, a2_y, a2_z``: the accelerometer bias (after calibration), expressed in the world
  frame (a body-frame bias ``b`` appears as ``R(q) b``: constant while the yaw is, and
  changed by the tilt only to second order near hover).

A bias on ``r`` is not observable (the position has no other measurement: a constant
offset in ``r`` is a shifted position), and biases on both ``a1`` and ``a2`` in the same
axis are observable only through ``r`` (the position pins the acceleration, which then
separates the two biases): with the camera out, ``d_a1_x`` and ``d_a2_x`` cannot be
told apart. :func:`rotorlab.linear.observability` reports this (tests).

**Sensor rates.** ``y`` always has the 9 channels; a channel that did not arrive this
step (a camera or sonar slower than the IMU, a camera dropout) is NaN. The measurement
update uses the arrived groups only. **Groups** (:data:`GROUPS`): ``camera`` (x, y),
``sonar`` (z), ``imu`` (a1 and a2 together: both are rotated by the same attitude
quaternion, so their noise is correlated and one 6 x 6 block of ``Rv`` holds it). ``Rv``
must be block diagonal across the groups (independent sensors).

**Gating.** For each arrived group ``g`` the innovation ``ν = y_g - C_g x̂[k|k-1]`` and its
covariance ``S = C_g P C_gᵀ + R_g`` give the normalized innovation squared ``NIS = νᵀ S⁻¹
ν``, a χ² variable with ``dim g`` degrees of freedom when the model holds. The group is
used only if ``NIS <= scipy.stats.chi2.ppf(gate_probability, dim g)``: a normal sample is
rejected with probability ``1 - gate_probability``, an outlier that passed the median
filter (a sonar 5 m while hovering at 1 m) is rejected and counted in the state.

The update itself is the library's time-varying Kalman filter
(:class:`~rotorlab.laws.KalmanFilter`, Joseph form) on the rows of the used groups.
Observer sign (docs/conventions.md): ``x̂[k|k] = x̂[k|k-1] + K (y - C x̂[k|k-1])``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats

from rotorlab.errors import DimensionError, InvalidNamesError, ParameterError
from rotorlab.laws.base import check_form, covariance, positive_seconds, ro
from rotorlab.laws.kalman import KalmanFilter, KalmanState
from rotorlab.linear.augment import with_input_disturbance, with_output_disturbance
from rotorlab.linear.statespace import StateSpace
from rotorlab.rotation import qrotate
from rotorlab.rotation.tilt import tilt_corrected_altitude

__all__ = [
    "DEFAULT_BIASES",
    "GROUPS",
    "NAV_OUTPUTS",
    "NavigationFilter",
    "NavigationState",
    "navigation_measurement",
    "navigation_model",
    "thrust_acceleration",
    "thrust_regressor",
]

#: The 9 measurement channels y_nav = (r, a1, a2), world frame.
NAV_OUTPUTS = ("x", "y", "z", "a1_x", "a1_y", "a1_z", "a2_x", "a2_y", "a2_z")
#: 000's x_nav and the estimated acceleration (the unknown input a).
_KINEMATIC_STATES = ("x", "y", "z", "vx", "vy", "vz")
_ACCEL = ("ax", "ay", "az")
#: Measurement groups (gated and counted separately): name -> channel indices.
GROUPS: Mapping[str, tuple[int, ...]] = {
    "camera": (0, 1),
    "sonar": (2,),
    "imu": (3, 4, 5, 6, 7, 8),
}
#: Thrust-model vertical bias and the accelerometer bias (module docstring).
DEFAULT_BIASES = ("a1_z", "a2_x", "a2_y", "a2_z")
_E3 = np.array([0.0, 0.0, 1.0])


def navigation_model(dt: float, biases: Sequence[str] = DEFAULT_BIASES) -> StateSpace:
    """000's discrete navigation model with the acceleration and the biases as states.

    States ``(x, y, z, vx, vy, vz, ax, ay, az, d_<bias>...)``, no inputs, outputs
    :data:`NAV_OUTPUTS`. Built from 000's continuous ``(A_nav, B_nav, C_nav, D_nav)``
    discretized by zero-order hold at ``dt`` (000's ``A_d = [I hI; 0 I]``, ``B_d = [h²/2
    I; h I]``), the acceleration made a random-walk state by
    :func:`~rotorlab.linear.with_input_disturbance` and one constant bias per channel of
    ``biases`` by :func:`~rotorlab.linear.with_output_disturbance` (000's ``G_d``: the
    columns of the identity for those channels).
    """
    h = positive_seconds("dt", dt)
    names = tuple(biases)
    if isinstance(biases, str) or len(set(names)) != len(names):
        raise InvalidNamesError(f"biases must be distinct channel names, got {biases!r}.")
    bad = [b for b in names if b not in NAV_OUTPUTS]
    if bad:
        raise InvalidNamesError(f"unknown bias channels {bad}; choose among {NAV_OUTPUTS}.")
    Z, I3 = np.zeros((3, 3)), np.eye(3)
    cont = StateSpace(
        np.block([[Z, I3], [Z, Z]]),
        np.vstack([Z, I3]),
        np.block([[I3, Z], [Z, Z], [Z, Z]]),
        np.vstack([Z, I3, I3]),
        states=_KINEMATIC_STATES,
        inputs=_ACCEL,
        outputs=NAV_OUTPUTS,
    )
    aug = with_input_disturbance(cont.discretize(h, method="zoh"))
    # the acceleration is estimated, never applied: drop the (now unused) input columns
    # and name the disturbance states after the acceleration
    acc = StateSpace(
        aug.A,
        np.zeros((aug.nstates, 0)),
        aug.C,
        np.zeros((aug.noutputs, 0)),
        h,
        states=(*_KINEMATIC_STATES, *_ACCEL),
        outputs=NAV_OUTPUTS,
    )
    return with_output_disturbance(acc, list(names)) if names else acc


def thrust_acceleration(
    q: ArrayLike, n: ArrayLike, *, thrust_gain: float, g: float = 9.81
) -> np.ndarray:
    """000's ``a1 = κ Σ n_i² R(q) e3 - g e3`` [m/s², world frame], shape ``(..., 3)``.

    ``q`` (..., 4): attitude (body -> world, normalized here); ``n`` (..., N_m): rotor
    speeds in rev/s; ``thrust_gain`` κ = ``C_T ρ D⁴ / m`` in m/s² per (rev/s)² (000's
    ``F = C_T ρ D⁴ Σ n_i²`` divided by the mass; :func:`rotorlab.ident.navigation_truth`
    or an identified value).
    """
    if not (np.isfinite(thrust_gain) and thrust_gain > 0 and np.isfinite(g) and g > 0):
        raise ParameterError(f"thrust_gain and g must be positive, got {thrust_gain!r}, {g!r}.")
    return thrust_gain * thrust_regressor(q, n) - g * _E3


def thrust_regressor(q: ArrayLike, n: ArrayLike) -> np.ndarray:
    """``s = Σ_i n_i² R(q) e3`` [(rev/s)², world frame], shape ``(..., 3)``.

    000's propeller thrust direction times ``Σ n_i²``: the thrust acceleration is ``κ s``
    (:func:`thrust_acceleration`) and ``s`` is the regressor of the identification log
    (:func:`rotorlab.ident.navigation_log`). ``q`` (..., 4) body -> world, normalized
    here; ``n`` (..., N_m) rotor speeds in rev/s.
    """
    qa = np.asarray(q, dtype=float)
    qa = qa / np.linalg.norm(qa, axis=-1, keepdims=True)
    s = np.sum(np.asarray(n, dtype=float) ** 2, axis=-1)[..., None]
    return s * qrotate(qa, _E3)


def navigation_measurement(
    q: ArrayLike,
    n: ArrayLike,
    specific_force: ArrayLike,
    camera_xy: ArrayLike,
    sonar_range: ArrayLike,
    *,
    thrust_gain: float,
    g: float = 9.81,
) -> np.ndarray:
    """000's ``y_nav = (x, y, z, a1, a2)`` [m, m/s²; world frame] from the raw sensors.

    Parameters
    ----------
    q : (..., 4)
        Attitude quaternion (body -> world; the IMU's or the attitude filter's).
    n : (..., N_m)
        Rotor speeds [rev/s] (000's ``n̂_i``).
    specific_force : (..., 3)
        Accelerometer reading in the body frame [m/s²] (``(0, 0, +g)`` level at rest).
    camera_xy : (..., 2)
        Camera position [m]; NaN where no frame arrived.
    sonar_range : (...)
        Sonar slant range [m] (median-filtered); NaN where no echo arrived. Corrected
        for the tilt: ``z = cos σ z̄`` (000 slides 148-151).
    thrust_gain, g
        As :func:`thrust_acceleration`.
    """
    qa = np.asarray(q, dtype=float)
    qa = qa / np.linalg.norm(qa, axis=-1, keepdims=True)
    a1 = thrust_acceleration(qa, n, thrust_gain=thrust_gain, g=g)
    a2 = qrotate(qa, np.asarray(specific_force, dtype=float)) - g * _E3
    zr = np.asarray(sonar_range, dtype=float)
    ok = np.isfinite(zr)
    z = np.full(np.broadcast_shapes(zr.shape, qa.shape[:-1]), np.nan)
    if np.any(ok):
        zq = np.broadcast_to(qa, (*z.shape, 4))
        z[ok] = tilt_corrected_altitude(zq[ok], np.broadcast_to(zr, z.shape)[ok])
    xy = np.broadcast_to(np.asarray(camera_xy, dtype=float), (*z.shape, 2))
    return np.concatenate([xy, z[..., None], a1, a2], axis=-1)


class NavigationState(NamedTuple):
    """State of :class:`NavigationFilter`.

    ``x`` x̂[k|k-1] (n,) and ``P`` P[k|k-1] (n, n); per group of :data:`GROUPS` (in
    that order): ``arrived``, ``accepted`` and ``rejected`` sample counts (int) and the
    latest ``nis`` (NaN where the group did not arrive).
    """

    x: np.ndarray
    P: np.ndarray
    arrived: np.ndarray
    accepted: np.ndarray
    rejected: np.ndarray
    nis: np.ndarray


@dataclass(frozen=True, eq=False)
class NavigationFilter:
    """000's navigation Kalman filter with bias rejection and χ² gating (module docstring).

    Parameters
    ----------
    dt : float
        The step ``h`` [s] (the IMU rate; camera and sonar arrive on some steps only).
    Rv : (9, 9) array_like
        Measurement covariance of ``y_nav`` (variances in m², (m/s²)²), block diagonal
        across :data:`GROUPS`, positive definite (e.g. from logs,
        :func:`rotorlab.ident.measurement_covariance`).
    accel_variance : float or (3,) array_like
        Random-walk variance of the acceleration state per step [(m/s²)²] (x, y, z).
    bias_variance : float or (nb,) array_like
        Random-walk variance of each bias per step [(m/s²)² or m²]; 0 for constant.
    biases : sequence of str
        Biased channels (000's ``G_d``), default :data:`DEFAULT_BIASES`.
    P0 : (n, n) array_like, optional
        Prior covariance P[0|-1]; default ``diag`` of 1 m², 1 (m/s)², 10 (m/s²)² and 1
        per bias unit².
    gate_probability : float or None
        χ² gate: a group is used when its NIS is below the ``gate_probability`` quantile
        (default 0.999: one normal sample in 1000 rejected). None: no gating.
    form : {"current", "predictor"}
        ``estimate``/``step`` return x̂[k|k] (default) or x̂[k|k-1].

    One vehicle per filter (no batch dimensions: which groups are used depends on the
    data). ``u`` is not used (``ninputs = 0``: the thrust enters through ``a1``).

    Attributes
    ----------
    sys : StateSpace
        The filter's model (:func:`navigation_model`).
    thresholds : (3,) ndarray
        The χ² gate per group of :data:`GROUPS` (``inf`` without gating).
    """

    dt: float
    Rv: ArrayLike
    accel_variance: ArrayLike
    bias_variance: ArrayLike = 0.0
    biases: Sequence[str] = DEFAULT_BIASES
    P0: ArrayLike | None = None
    gate_probability: float | None = 0.999
    form: str = "current"
    sys: StateSpace = field(init=False, repr=False)
    thresholds: np.ndarray = field(init=False, repr=False)
    _filters: tuple[KalmanFilter | None, ...] = field(init=False, repr=False)
    _rows: tuple[np.ndarray, ...] = field(init=False, repr=False)
    _GQG: np.ndarray = field(init=False, repr=False)
    _CT: np.ndarray = field(init=False, repr=False)
    _groups: tuple[tuple[slice, np.ndarray, np.ndarray], ...] = field(init=False, repr=False)
    _bits: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        check_form(self.form)
        biases = tuple(self.biases)
        sys = navigation_model(self.dt, biases)
        n, nb = sys.nstates, len(biases)
        Rv = covariance("Rv", self.Rv, 9, definite=True)
        scale = float(np.max(np.abs(Rv)))
        for g1, i1 in GROUPS.items():
            for g2, i2 in GROUPS.items():
                if g1 != g2 and np.max(np.abs(Rv[np.ix_(i1, i2)])) > 1e-12 * scale:
                    raise ParameterError(
                        f"Rv couples the groups {g1!r} and {g2!r}; the sensors are independent "
                        "and each group is gated on its own: zero the cross blocks."
                    )
        try:
            qa = np.broadcast_to(np.asarray(self.accel_variance, dtype=float), (3,))
            qb = np.broadcast_to(np.asarray(self.bias_variance, dtype=float), (nb,))
        except ValueError:
            raise DimensionError(
                f"accel_variance must be a scalar or 3 numbers (x, y, z) and bias_variance a "
                f"scalar or {nb} (one per bias {biases}), got {self.accel_variance!r}, "
                f"{self.bias_variance!r}."
            ) from None
        if (
            np.any(~np.isfinite(qa))
            or np.any(qa <= 0)
            or np.any(~np.isfinite(qb))
            or np.any(qb < 0)
        ):
            raise ParameterError(
                "accel_variance must be > 0 and bias_variance >= 0 (variances per step), got "
                f"{self.accel_variance!r}, {self.bias_variance!r}."
            )
        # process noise on the acceleration (random walk) and the biases
        G = np.zeros((n, 3 + nb))
        G[6:, :] = np.eye(3 + nb)
        Qw = np.diag(np.concatenate([qa, qb]))
        if self.P0 is None:
            P0 = np.diag([1.0] * 6 + [10.0] * 3 + [1.0] * nb)
        else:
            P0 = covariance("P0", self.P0, n, definite=False)
        p = self.gate_probability
        if p is not None and not (isinstance(p, float | int) and 0.0 < float(p) < 1.0):
            raise ParameterError(f"gate_probability must be in (0, 1) or None, got {p!r}.")
        thr = [
            np.inf if p is None else float(stats.chi2.ppf(float(p), len(i)))
            for i in GROUPS.values()
        ]
        groups = list(GROUPS.values())
        filters: list[KalmanFilter | None] = [None]
        rows: list[np.ndarray] = [np.zeros(0, dtype=int)]
        for mask in range(1, 2 ** len(groups)):
            idx = np.array([i for g, ix in enumerate(groups) if mask >> g & 1 for i in ix])
            sub = StateSpace(
                sys.A,
                sys.B,
                sys.C[idx],
                sys.D[idx],
                sys.dt,
                states=sys.states,
                outputs=[sys.outputs[i] for i in idx],
            )
            filters.append(KalmanFilter(sub, Qw, Rv[np.ix_(idx, idx)], P0, G=G, form="current"))
            rows.append(idx)
        set_(self, "sys", sys)
        set_(self, "biases", biases)
        set_(self, "Rv", Rv)
        set_(self, "P0", ro(P0))
        set_(self, "accel_variance", ro(qa))
        set_(self, "bias_variance", ro(qb))
        set_(self, "thresholds", ro(np.array(thr)))
        set_(self, "_filters", tuple(filters))
        set_(self, "_rows", tuple(rows))
        set_(self, "_GQG", ro(G @ Qw @ G.T))
        set_(self, "_CT", ro(sys.C.T))
        set_(
            self,
            "_groups",
            tuple(
                (slice(ix[0], ix[-1] + 1), ro(sys.C[list(ix)]), ro(Rv[np.ix_(ix, ix)]))
                for ix in GROUPS.values()
            ),
        )
        set_(self, "_bits", ro(2.0 ** np.arange(len(GROUPS))))

    # ------------------------------------------------------------ sizes and names
    @property
    def nstates(self) -> int:
        """Number of estimated states (9 + number of biases)."""
        return self.sys.nstates

    @property
    def ninputs(self) -> int:
        """No command input (the thrust enters through the measurement a1)."""
        return 0

    @property
    def noutputs(self) -> int:
        """The 9 channels of y_nav."""
        return 9

    @property
    def estimate_needs_u(self) -> bool:
        """False: no D u term."""
        return False

    @property
    def estimate_names(self) -> tuple[str, ...]:
        """``(x, y, z, vx, vy, vz, ax, ay, az, d_<bias>...)`` (world frame, SI)."""
        return self.sys.states

    @property
    def groups(self) -> tuple[str, ...]:
        """The measurement groups, in the order of the state's counters."""
        return tuple(GROUPS)

    # ------------------------------------------------------------ protocol
    def init(self, x0: ArrayLike | None = None, P0: ArrayLike | None = None) -> NavigationState:
        """Prior x̂[0|-1] = ``x0`` (default zeros), P[0|-1] = ``P0`` (default ``self.P0``)."""
        n, G = self.nstates, len(GROUPS)
        x = np.zeros(n) if x0 is None else np.array(x0, dtype=float)
        if x.shape != (n,):
            raise DimensionError(
                f"x0 must have shape ({n},) ({self.estimate_names}), got {x.shape}."
            )
        P = np.array(self.P0 if P0 is None else covariance("P0", P0, n, definite=False))
        z = np.zeros(G, dtype=np.int64)
        return NavigationState(x, P, z, z.copy(), z.copy(), np.full(G, np.nan))

    def gate(self, state: NavigationState, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(arrived, nis)`` per group for measurement ``y`` (9,) against x̂[k|k-1].

        A group arrived when all its channels are finite; its NIS is ``νᵀ S⁻¹ ν`` with
        ``S = C_g P C_gᵀ + R_g`` (NaN if it did not arrive). Used iff arrived and NIS <=
        :attr:`thresholds`.
        """
        ya = np.asarray(y, dtype=float)
        if ya.shape != (9,):
            raise DimensionError(
                f"NavigationFilter: y must have the 9 channels {NAV_OUTPUTS}, got {ya.shape}."
            )
        finite = np.isfinite(ya)
        arrived = np.zeros(len(GROUPS), dtype=bool)
        nis = np.full(len(GROUPS), np.nan)
        nu = ya - self.sys.C @ state.x
        PCt = state.P @ self._CT
        for g, (idx, Cg, Rg) in enumerate(self._groups):
            if not finite[idx].all():
                continue
            arrived[g] = True
            S = Cg @ PCt[:, idx] + Rg
            v = nu[idx]
            nis[g] = float(v @ np.linalg.solve(S, v)) if S.shape[0] > 1 else v[0] ** 2 / S[0, 0]
        return arrived, nis

    def _used(
        self, state: NavigationState, y: np.ndarray
    ) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        arrived, nis = self.gate(state, y)
        used = arrived.copy()
        used[arrived] = nis[arrived] <= self.thresholds[arrived]
        mask = int(used @ self._bits)
        return mask, arrived, used, nis

    def estimate(self, state: NavigationState, y: np.ndarray) -> np.ndarray:
        """x̂[k|k] from the groups that arrived and passed the gate (current form), or
        x̂[k|k-1] (predictor form)."""
        if self.form == "predictor":
            return state.x
        mask = self._used(state, y)[0]
        kf = self._filters[mask]
        if kf is None:
            return state.x
        return kf.estimate(KalmanState(state.x, state.P), np.asarray(y, float)[self._rows[mask]])

    def step(
        self, state: NavigationState, y: np.ndarray, u: np.ndarray | None = None
    ) -> tuple[np.ndarray, NavigationState]:
        """(estimate at k, state at k+1): gate, update with the used groups, predict."""
        ya = np.asarray(y, dtype=float)
        mask, arrived, used, nis = self._used(state, ya)
        kf = self._filters[mask]
        if kf is None:
            xkk = state.x
            A = self.sys.A
            x1, P1 = A @ state.x, A @ state.P @ A.T + self._GQG
        else:
            xkk, ks = kf.step(KalmanState(state.x, state.P), ya[self._rows[mask]], np.zeros(0))
            x1, P1 = ks.x, ks.P
        new = NavigationState(
            x1,
            P1,
            state.arrived + arrived,
            state.accepted + used,
            state.rejected + (arrived & ~used),
            nis,
        )
        return (xkk if self.form == "current" else state.x), new

    def predict(
        self, state: NavigationState, y: np.ndarray, u: np.ndarray | None = None
    ) -> NavigationState:
        """The state at k+1 (measurement update with ``y[k]``, then the time update)."""
        return self.step(state, y, u)[1]

    def estimate_of(self, state: NavigationState) -> np.ndarray:
        """The prediction x̂[k|k-1] held in ``state`` (what a simulator records)."""
        return state.x

    def covariance(self, state: NavigationState) -> np.ndarray:
        """P[k|k-1] held in ``state`` [SI units squared]."""
        return state.P

    def counts(self, state: NavigationState) -> dict[str, dict[str, int]]:
        """Per group: samples arrived, accepted and rejected by the gate."""
        return {
            g: {
                "arrived": int(state.arrived[i]),
                "accepted": int(state.accepted[i]),
                "rejected": int(state.rejected[i]),
            }
            for i, g in enumerate(GROUPS)
        }
