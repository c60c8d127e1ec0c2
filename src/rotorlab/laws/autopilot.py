"""000's auto-pilot (section X): the navigation stack around the EAGLE attitude loop.

"Think of auto-piloting as a replacement of the remote control": one law from the raw
sensors to the motor voltages, composed of library parts, each step (time k)::

    x̂_att = attitude.estimator.estimate(y_imu)            attitude (q, ω, ...), x̂[k|k]
    z̄     = median(sonar range)        [if median; fresh samples only]
    y_nav = navigation_measurement(q̂, n, f_B, camera, z̄)  tilt-corrected, world frame
    x̂_nav, s_nav = navigation.step(s_nav, y_nav)           fusion, bias, χ² gate
    rc    = controller.step(x̂_nav[r, v, a], ψ̂, setpoint)   (roll, pitch, yaw_rate, throttle)
    u     = attitude.step(y_imu, rc)                       000's attitude law and mixer

Measurements ``y`` (:data:`AUTOPILOT_MEASUREMENTS`, 17 channels, the outputs of
:class:`rotorlab.models.EagleWithIMU` measured by its sensors): camera ``(x, y)`` [m],
the sonar's slant range [m], the IMU's quaternion, the gyro [rad/s], the accelerometer's
specific force [m/s², body], the ESC rotor speeds [rev/s]. The camera and the sonar are
slower than the law: their channels are NaN at the steps without a new sample (sensors
with ``hold=False``, :mod:`rotorlab.sim.sensors`), so each sample is fused once and
pushed into the median window once. The reference ``r`` is the setpoint ``(x, y, z,
psi)`` [m, rad] of :class:`~rotorlab.laws.NavigationController`; ``active`` says which
axes are held (the flight-mode machine's choice; default all: loiter).

The camera latency (its ``delay_samples``) is not compensated: the filter fuses a
delayed frame as a current one (at hover, speed × latency is well under the camera
noise).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError, ParameterError
from rotorlab.laws.median_filter import MedianFilter
from rotorlab.laws.navigation import NavigationFilter, navigation_measurement
from rotorlab.laws.navigation_control import NavigationController
from rotorlab.laws.output_feedback import OutputFeedback
from rotorlab.rotation import to_euler

__all__ = [
    "AUTOPILOT_MEASUREMENTS",
    "Autopilot",
    "AutopilotState",
    "AutopilotTrace",
    "NavigationStep",
]

#: The measurement vector of :class:`Autopilot`, in order.
AUTOPILOT_MEASUREMENTS = (
    "x",
    "y",
    "sonar_range",
    "q0",
    "q1",
    "q2",
    "q3",
    "wx",
    "wy",
    "wz",
    "f_x",
    "f_y",
    "f_z",
    "n1",
    "n2",
    "n3",
    "n4",
)
_IMU = slice(3, 10)


class AutopilotState(NamedTuple):
    """State of :class:`Autopilot`: the parts' states (median None without a median)."""

    attitude: Any
    navigation: Any
    controller: Any
    median: Any


class NavigationStep(NamedTuple):
    """What :meth:`Autopilot.navigate` returns for one measurement.

    ``estimate`` (10,): the controller's input ``(x, y, z, vx, vy, vz, ax, ay, az, psi)``
    from x̂[k|k] and the attitude filter's yaw; ``x_nav`` (n,): the filter's x̂[k|k];
    ``y_nav`` (9,): the fused measurement (NaN where not arrived); ``sonar_median``: the
    median filter's output (the raw range without a median; NaN without a sample).
    """

    estimate: np.ndarray
    x_nav: np.ndarray
    y_nav: np.ndarray
    sonar_median: float


class AutopilotTrace(NamedTuple):
    """What :meth:`Autopilot.trace` records per step k (rows) of a recorded run.

    ``x_pred`` (K, n) and ``sigma_pred`` (K, n): the navigation filter's x̂[k|k-1] and
    the square roots of the diagonal of P[k|k-1]; ``x_filt`` (K, n) x̂[k|k]; ``y_nav``
    (K, 9) the fused measurement (NaN where not arrived); ``sonar_median`` (K,) the
    median filter's output at the sonar samples (NaN elsewhere); ``sonar_used`` (K,)
    bool: a sonar sample arrived and passed the gate; ``sonar_rejected`` (K,) bool: it
    arrived and the gate rejected it; ``u`` (K, 4) the commands; ``state`` the last
    state (its counters).
    """

    x_pred: np.ndarray
    sigma_pred: np.ndarray
    x_filt: np.ndarray
    y_nav: np.ndarray
    sonar_median: np.ndarray
    sonar_used: np.ndarray
    sonar_rejected: np.ndarray
    u: np.ndarray
    state: AutopilotState


@dataclass(frozen=True, eq=False)
class Autopilot:
    """The auto-pilot of 000 (module docstring).

    Parameters
    ----------
    attitude : OutputFeedback
        The attitude loop (a :class:`~rotorlab.laws.QuaternionKalman` on the IMU's
        quaternion and gyro, :class:`~rotorlab.laws.QuaternionAttitudeFeedback`, motor
        limits); its reference is ``(roll, pitch, yaw_rate, throttle)``; it reads the
        IMU channels 3..9 of ``y`` (give it ``measured=range(3, 10)``, ``ny=17``).
    navigation : NavigationFilter
        The fusion filter at the law period.
    controller : NavigationController
        The navigation controller (same period).
    thrust_gain : float
        ``κ = C_T ρ D⁴ / m`` [m/s² per (rev/s)²] of the a1 model.
    median : MedianFilter, optional
        Median filter of the sonar range (one channel); None: the raw range.
    active : (4,) bool
        The held axes ``(x, y, z, psi)`` (default all).
    nav_x0 : (n,) array_like, optional
        Prior of the navigation filter (default zeros).
    g : float
        Gravity [m/s²].
    """

    attitude: OutputFeedback
    navigation: NavigationFilter
    controller: NavigationController
    thrust_gain: float
    median: MedianFilter | None = None
    active: tuple[bool, bool, bool, bool] = (True, True, True, True)
    nav_x0: ArrayLike | None = None
    g: float = 9.81

    def __post_init__(self) -> None:
        if not isinstance(self.attitude, OutputFeedback) or self.attitude.nref != 4:
            raise DimensionError(
                "attitude must be an OutputFeedback with the reference (roll, pitch, "
                "yaw_rate, throttle)."
            )
        if self.attitude.nin != len(AUTOPILOT_MEASUREMENTS):
            raise DimensionError(
                f"attitude must read the full measurement ({len(AUTOPILOT_MEASUREMENTS)} "
                "channels): give it measured=range(3, 10), ny=17."
            )
        if abs(self.navigation.dt - self.controller.dt) > 1e-12 * self.controller.dt:
            raise ParameterError(
                f"the navigation filter (dt = {self.navigation.dt}) and the controller "
                f"(dt = {self.controller.dt}) must run at the same period."
            )
        if self.median is not None and self.median.nchannels != 1:
            raise DimensionError("median must filter one channel (the sonar range).")
        k = float(self.thrust_gain)
        if not (np.isfinite(k) and k > 0):
            raise ParameterError(f"thrust_gain must be positive, got {self.thrust_gain!r}.")
        object.__setattr__(self, "thrust_gain", k)
        object.__setattr__(self, "active", tuple(bool(a) for a in self.active))
        self.controller.held_axes(self.active)  # x and y held together

    # ------------------------------------------------------------ sizes and names
    @property
    def dt(self) -> float:
        """Law period [s]."""
        return self.controller.dt

    @property
    def nin(self) -> int:
        """The 17 channels of :data:`AUTOPILOT_MEASUREMENTS`."""
        return len(AUTOPILOT_MEASUREMENTS)

    @property
    def nref(self) -> int:
        """The setpoint (x, y, z, psi)."""
        return 4

    @property
    def nout(self) -> int:
        """The motor voltages."""
        return self.attitude.nout

    @property
    def estimate_names(self) -> tuple[str, ...]:
        """The navigation filter's states (what the simulator records)."""
        return self.navigation.estimate_names

    # ------------------------------------------------------------ protocol
    def init(self) -> AutopilotState:
        """Every part's initial state (the navigation prior ``nav_x0``)."""
        return AutopilotState(
            self.attitude.init(),
            self.navigation.init(self.nav_x0),
            self.controller.init(),
            None if self.median is None else self.median.init(),
        )

    def estimate_of(self, state: AutopilotState) -> np.ndarray:
        """The navigation filter's x̂[k|k-1]."""
        return self.navigation.estimate_of(state.navigation)

    def _measure(self, state: AutopilotState, y: np.ndarray) -> tuple[np.ndarray, Any, float]:
        """(y_nav, next median state, median output) for measurement ``y``."""
        att = self.attitude
        q = np.asarray(att.estimator.estimate(state.attitude.estimator, y[_IMU]))[:4]
        zr = float(y[2])
        med, zm = state.median, zr
        if self.median is not None and np.isfinite(zr):
            out, med = self.median.step(state.median, np.array([zr]), np.zeros(0))
            zm = float(out[0])
        y_nav = navigation_measurement(
            q, y[13:17], y[10:13], y[0:2], zm, thrust_gain=self.thrust_gain, g=self.g
        )
        return y_nav, (med, q), zm

    def step(
        self, state: AutopilotState, y: np.ndarray, r: np.ndarray
    ) -> tuple[np.ndarray, AutopilotState]:
        """Motor voltages for measurement ``y`` (17,) and setpoint ``r`` (4,)."""
        ya = np.asarray(y, dtype=float)
        if ya.shape != (self.nin,):
            raise DimensionError(
                f"Autopilot: y must have the {self.nin} channels {AUTOPILOT_MEASUREMENTS}, "
                f"got {ya.shape}."
            )
        u, new, _ = self._step(state, ya, np.asarray(r, dtype=float))
        return u, new

    def navigate(
        self, state: AutopilotState, y: np.ndarray
    ) -> tuple[NavigationStep, AutopilotState]:
        """First half of :meth:`step`: the sonar median, the tilt-corrected measurement and
        the fusion filter for measurement ``y`` (17,); the state with the median and the
        filter advanced (the attitude loop and the controller not yet: :meth:`control`)."""
        y_nav, (med, q), zm = self._measure(state, y)
        xn, nav = self.navigation.step(state.navigation, y_nav)
        psi = float(to_euler(q)[2])
        est = np.concatenate([xn[:9], [psi]])
        return NavigationStep(est, xn, y_nav, zm), state._replace(navigation=nav, median=med)

    def control(
        self,
        state: AutopilotState,
        y: np.ndarray,
        estimate: np.ndarray,
        setpoint: np.ndarray,
        active: ArrayLike | None = None,
        rc: ArrayLike | None = None,
    ) -> tuple[np.ndarray, AutopilotState]:
        """Second half of :meth:`step`: the navigation controller on ``estimate``
        (:data:`~rotorlab.laws.navigation_control.CONTROL_ESTIMATE`, from
        :meth:`navigate`) toward ``setpoint`` with the held axes ``active`` (default
        :attr:`active`) and the sticks ``rc`` of the free axes, then the attitude loop."""
        act = self.active if active is None else active
        cmd, ctl = self.controller.step(state.controller, estimate, setpoint, act, rc)
        u, att = self.attitude.step(state.attitude, y, cmd)
        return u, state._replace(attitude=att, controller=ctl)

    def _step(
        self, state: AutopilotState, y: np.ndarray, r: np.ndarray
    ) -> tuple[np.ndarray, AutopilotState, tuple[np.ndarray, np.ndarray, float]]:
        nv, s = self.navigate(state, y)
        u, s = self.control(s, y, nv.estimate, r)
        return u, s, (nv.x_nav, nv.y_nav, nv.sonar_median)

    def trace(self, y: ArrayLike, r: ArrayLike) -> AutopilotTrace:
        """Replay the law over recorded measurements ``y`` (K, 17) and setpoints ``r``
        (K, 4) (a run of the simulator: the law is pure, so this is the run's law) and
        record its internals (:class:`AutopilotTrace`)."""
        ys = np.asarray(y, dtype=float)
        rs = np.asarray(r, dtype=float)
        if ys.ndim != 2 or ys.shape[1] != self.nin or rs.shape != (ys.shape[0], 4):
            raise DimensionError(
                f"trace needs y (K, {self.nin}) and r (K, 4), got {ys.shape}, {rs.shape}."
            )
        K, n = ys.shape[0], self.navigation.nstates
        xp, sp, xf = np.full((K, n), np.nan), np.full((K, n), np.nan), np.full((K, n), np.nan)
        yn, zm = np.full((K, 9), np.nan), np.full(K, np.nan)
        used, rej = np.zeros(K, dtype=bool), np.zeros(K, dtype=bool)
        u = np.full((K, self.nout), np.nan)
        s = self.init()
        son = self.navigation.groups.index("sonar")
        for k in range(K):
            nav = s.navigation
            xp[k] = nav.x
            sp[k] = np.sqrt(np.maximum(np.diag(nav.P), 0.0))
            u[k], s2, (xf[k], yn[k], z) = self._step(s, ys[k], rs[k])
            if np.isfinite(ys[k, 2]):
                zm[k] = z
            acc, rj = s2.navigation.accepted[son], s2.navigation.rejected[son]
            used[k] = acc > nav.accepted[son]
            rej[k] = rj > nav.rejected[son]
            s = s2
        return AutopilotTrace(xp, sp, xf, yn, zm, used, rej, u, s)
