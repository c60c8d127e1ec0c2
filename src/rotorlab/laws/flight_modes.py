"""The EAGLE flight-mode machine of reference 000 (section X, "Flight modes") with the
failsafes a user of a real flight stack expects (PX4's commander is the anchor).

A runtime law in the library's protocol: ``s = machine.init()``, then each law period
``out, s = machine.step(s, inputs)``; pure (the state is an immutable tuple of scalars and
fixed-size arrays; ``step`` copies what it changes). The navigation controller
(:mod:`rotorlab.laws.navigation_control`) reads ``out.setpoint`` for the axes flagged in
``out.held`` and takes the other axes from the RC sticks; when ``out.mode_changed`` it
runs its bumpless-transfer reset.

Modes (:class:`FlightMode`, an ``IntEnum``; the int is what the state stores)
------------------------------------------------------------------------------
==================  ======================================  =========================
mode                setpoint (x, y, z, ψ), world frame      held axes
==================  ======================================  =========================
``DISARMED``        the estimate (motors off)                none
``MANUAL``          the estimate (000: sticks to attitude)   none
``ALTITUDE_HOLD``   z captured at entry; x, y, ψ estimate    z (000: "hovers at a
                                                             constant altitude while
                                                             the rudder moves it")
``LOITER``          (x, y, z, ψ) captured at entry           x, y, z, ψ (000)
``TRACKING``        the caller's reference each step          x, y, z, ψ (000)
``TAKEOFF``         x, y, ψ captured; z climbs from the      x, y, z, ψ
                    entry altitude at ``takeoff_rate_mps``
                    to ``takeoff_height_m``, then LOITER
``LAND``            x, y, ψ captured; z descends from the    x, y, z, ψ
                    entry altitude at ``land_rate_mps``;
                    touchdown then DISARMED
==================  ======================================  =========================

Units and frames (docs/conventions.md): metres and radians, world frame x, y horizontal,
z up (z is the altitude above the floor: the sonar's tilt-corrected range), ψ the yaw of
the ZYX Euler angles, wrapped to ``[-π, π)``. Every component of every setpoint (held or
not) is clamped into the geofence box shrunk by ``geofence_margin_m``; axes that are not
held carry the current estimate, so a later capture never jumps.

``out.mode_changed`` is true when the mode *or the held-axes mask* changed this step
(the camera coming back mid-landing re-holds x, y: the controller must reset then too).

Pilot input: the RC mode channel is a discrete switch position ``0 .. P-1`` mapped to
modes by ``config.switch_modes``; a position outside that range makes the frame corrupt
(treated as no fresh RC). The pilot's mode changes only when the switch *moves* (a new
position in a fresh frame), with the setpoint captured at that step: altitude hold keeps
the current altitude estimate, loiter the current position and yaw. Entry rules:
``TAKEOFF`` only on the ground (``z < touchdown_altitude_m``) with the camera fresh;
``TRACKING`` only when the reference is within ``tracking_entry_radius_m`` of the
position estimate (else the setpoint would jump); a refused request raises
``MODE_REFUSED`` and keeps the mode. Arming: a rising edge of the arm switch (the switch
found on at power-up must be cycled) in ``MANUAL`` or ``TAKEOFF``, on the ground, with the
battery above ``battery_land_v`` (and the camera fresh for ``TAKEOFF``). The arm switch
off in a fresh frame stops the motors at once (PX4's kill switch), in any mode.

Failsafes (each a named :class:`FlightEvent` with its time, in ``out.events`` and in the
state's log, :func:`flight_log`; the latched ones are the bits of ``out.failsafes``)
-------------------------------------------------------------------------------------
- **RC loss** (``RC_LOSS``): no fresh RC frame for more than ``rc_timeout_s`` → LOITER at
  the current position; if the RC stays lost ``rc_land_delay_s`` after that → LAND
  (``RC_LOSS_LAND``). PX4: ``COM_RC_LOSS_T`` then ``NAV_RCL_ACT`` = Hold, with the
  Hold-then-action delay ``COM_FAIL_ACT_T``.
- **RC regained** (``RC_REGAINED``): as PX4 (an RC-loss action clears
  ``OnModeChangeOrDisarm``), the vehicle stays in the failsafe loiter or land until the
  pilot moves the mode switch; then the switch's mode is entered (``FAILSAFE_CLEARED``).
  A switch moved while the link was down counts as moved at the first fresh frame (PX4
  sees a changed user-intended mode too). Unlike PX4, whose delayed action proceeds once
  started, the loiter does not turn into a land while the RC is back: the reason to land
  (no pilot) is gone. PX4's second way out, stick movement (``COM_RC_OVERRIDE``), is not
  modelled: the machine does not see the sticks.
- **Camera loss** (``CAMERA_LOSS``): no fresh position sample for more than
  ``camera_timeout_s`` → x, y are released (not held) in every mode; LOITER and TRACKING
  fall back to ALTITUDE_HOLD. ``out.position_drift_m`` reports the 1-σ horizontal drift
  grown since the loss, ``sqrt(max(tr P_xy - tr P_xy(loss), 0))`` from the filter's
  covariance trace (input), and ``CAMERA_REGAINED`` carries its last value (from the
  step before the sample, whose update shrinks the covariance). The fallback ends when a
  sample arrives again (PX4's mode fallback clears when the condition clears) and the
  pilot's mode is re-entered with a fresh capture (TRACKING resumes the caller's
  reference without the entry-radius check: the trajectory kept its time). MANUAL and
  ALTITUDE_HOLD do not need the camera (only the event).
- **Loiter without position** (``POSITION_LOSS_LAND``): a failsafe loiter (RC loss,
  geofence) while the camera is lost cannot run and escalates to that failsafe's land
  (PX4's fall-through Hold → RTL → Land → Descend in ``getSelectedAction``).
- **Battery sag**: the voltage below ``battery_low_v`` for ``battery_debounce_s`` →
  ``BATTERY_LOW`` (a warning); below ``battery_land_v`` for ``battery_debounce_s`` →
  LAND (``BATTERY_LAND``), latched until disarm. PX4's state of charge fuses the drawn
  charge and only falls in flight; a raw voltage recovers when the load drops, hence the
  explicit latch (and the debounce against sag during a climb).
- **Geofence** (``GEOFENCE_BREACH``): the position estimate outside the box
  ``[geofence_min_m, geofence_max_m]`` → LOITER at the breach position clamped into the
  box shrunk by the margin (at the boundary); ``geofence_land_delay_s`` after the breach
  → LAND (``GEOFENCE_LAND``) unless the pilot took over. ``GEOFENCE_RETURN`` when the
  estimate is back inside. PX4: ``GF_ACTION`` = Hold (clears ``OnModeChangeOrDisarm``).

Priorities (PX4: "actions further down take precedence"; the most severe active action
wins): any failsafe LAND (battery, RC, geofence, position loss) > failsafe LOITER (RC,
geofence) > the camera fallback to ALTITUDE_HOLD > the pilot's mode. A pilot LAND is
kept when a loiter failsafe fires (landing already is the more severe action); a
failsafe never interrupts a landing.

Leaving a failsafe (the only ways, tested): (1) disarm: touchdown or the kill switch;
(2) pilot takeover: a switch move in a fresh frame releases the RC-loss failsafe (loiter
or land) and, if the estimate is inside the fence, the geofence failsafe (loiter or
land); nothing is released while the battery land is latched (it ends at disarm only);
(3) the camera fallback ends by itself when a sample arrives.

Touchdown: in LAND, ``z < touchdown_altitude_m`` and ``|v_z| < touchdown_speed_mps``
held for ``touchdown_time_s`` → ``TOUCHDOWN`` and DISARMED (motors off). The landing
setpoint descends to ``geofence_min_m[2] + margin``, which must lie inside the touchdown
band (checked), so a landing always reaches it.

Timing: the machine takes the time ``t`` (s) of each step, so it runs at any rate; a
timeout ``T`` fires at the first step with ``t - t_last > T`` (RC, camera) and a delay or
debounce ``D`` at the first step with ``t - t_start >= D``.

State layout (for the C emitter and a numba kernel to follow; neither exists yet): every
field of :class:`FlightModeState` is an int, a float or a fixed-size float/int array;
modes and events are small ints (:class:`FlightMode`, :class:`FlightEventCode`),
failsafes and held axes are bit masks, timers are float times (``-inf`` = not running).
The per-step event list is bounded (at most one event of each code per step) and the log
is a ring of ``config.log_capacity`` entries.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from enum import IntEnum
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import finite_number, frozen
from rotorlab.errors import ArgumentTypeError, DimensionError, ParameterError

__all__ = [
    "FS_BATTERY_LAND",
    "FS_BATTERY_LOW",
    "FS_CAMERA",
    "FS_GEOFENCE",
    "FS_GEOFENCE_LAND",
    "FS_LAND",
    "FS_RC",
    "FS_RC_LAND",
    "HOLD_ALL",
    "HOLD_X",
    "HOLD_Y",
    "HOLD_YAW",
    "HOLD_Z",
    "FlightEvent",
    "FlightEventCode",
    "FlightInputs",
    "FlightMode",
    "FlightModeConfig",
    "FlightModeMachine",
    "FlightModeState",
    "FlightOutput",
    "flight_log",
    "load_flight_mode_config",
]


class FlightMode(IntEnum):
    """The modes; the int is what the state, the log and generated code store."""

    DISARMED = 0
    MANUAL = 1
    ALTITUDE_HOLD = 2
    LOITER = 3
    TRACKING = 4
    TAKEOFF = 5
    LAND = 6


class FlightEventCode(IntEnum):
    """Event names; each event also carries a value (its meaning in brackets).

    ARMED (mode armed into), DISARMED (1 touchdown, 2 kill switch), ARM_REFUSED (reason:
    1 mode not MANUAL/TAKEOFF, 2 battery below the land threshold, 3 not on the ground,
    4 no camera for TAKEOFF), MODE_CHANGED (the new mode), MODE_REFUSED (the requested
    mode), TAKEOFF_COMPLETE (z, m), TOUCHDOWN (z, m), RC_LOSS (age of the last frame, s),
    RC_LOSS_LAND (time since RC_LOSS, s), RC_REGAINED (outage, s), CAMERA_LOSS (age of
    the last sample, s), CAMERA_REGAINED (the drift σ of the step before, m), BATTERY_LOW and
    BATTERY_LAND (voltage, V), GEOFENCE_BREACH (distance outside the box, m),
    GEOFENCE_LAND (time since the breach, s), GEOFENCE_RETURN (time since the breach, s),
    FAILSAFE_CLEARED (the released ``FS_*`` bits), POSITION_LOSS_LAND (the escalated
    ``FS_*`` land bits).
    """

    ARMED = 1
    DISARMED = 2
    ARM_REFUSED = 3
    MODE_CHANGED = 4
    MODE_REFUSED = 5
    TAKEOFF_COMPLETE = 6
    TOUCHDOWN = 7
    RC_LOSS = 8
    RC_LOSS_LAND = 9
    RC_REGAINED = 10
    CAMERA_LOSS = 11
    CAMERA_REGAINED = 12
    BATTERY_LOW = 13
    BATTERY_LAND = 14
    GEOFENCE_BREACH = 15
    GEOFENCE_LAND = 16
    GEOFENCE_RETURN = 17
    FAILSAFE_CLEARED = 18
    POSITION_LOSS_LAND = 19


#: Failsafe bits of ``FlightOutput.failsafes`` / ``FlightModeState.failsafes``.
FS_RC = 1
FS_RC_LAND = 2
FS_CAMERA = 4
FS_BATTERY_LAND = 8
FS_GEOFENCE = 16
FS_GEOFENCE_LAND = 32
FS_BATTERY_LOW = 64
#: The bits that make the mode a failsafe LAND.
FS_LAND = FS_RC_LAND | FS_GEOFENCE_LAND | FS_BATTERY_LAND

#: Held-axes bits, in the order of the setpoint (x, y, z, ψ).
HOLD_X = 1
HOLD_Y = 2
HOLD_Z = 4
HOLD_YAW = 8
HOLD_ALL = HOLD_X | HOLD_Y | HOLD_Z | HOLD_YAW

_NO_TIME = -math.inf
_PILOT_MODES = (
    FlightMode.MANUAL,
    FlightMode.ALTITUDE_HOLD,
    FlightMode.LOITER,
    FlightMode.TRACKING,
    FlightMode.TAKEOFF,
    FlightMode.LAND,
)
_HELD = {
    FlightMode.DISARMED: 0,
    FlightMode.MANUAL: 0,
    FlightMode.ALTITUDE_HOLD: HOLD_Z,
    FlightMode.LOITER: HOLD_ALL,
    FlightMode.TRACKING: HOLD_ALL,
    FlightMode.TAKEOFF: HOLD_ALL,
    FlightMode.LAND: HOLD_ALL,
}
_AXES = (HOLD_X, HOLD_Y, HOLD_Z, HOLD_YAW)
_MODES = tuple(FlightMode)
_DISARM_TOUCHDOWN = 1.0
_DISARM_KILL = 2.0


# ============================================================================ config
def _mode_of(name: object, where: str) -> FlightMode:
    if isinstance(name, FlightMode):
        mode = name
    elif isinstance(name, str) and name.upper() in FlightMode.__members__:
        mode = FlightMode[name.upper()]
    else:
        allowed = ", ".join(m.name.lower() for m in _PILOT_MODES)
        raise ParameterError(f"{where}: unknown flight mode {name!r}; use one of {allowed}.")
    if mode not in _PILOT_MODES:
        raise ParameterError(f"{where}: {mode.name.lower()} cannot be on the mode switch.")
    return mode


def _box(name: str, value: object) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{name} must be three numbers (x, y, z in m), got {value!r}."
        ) from None
    if a.shape != (3,):
        raise DimensionError(f"{name} must be three numbers (x, y, z in m), got shape {a.shape}.")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} must be finite, got {value!r}.")
    return frozen(a.copy())


@dataclass(frozen=True, eq=False)
class FlightModeConfig:
    """Thresholds, timeouts and rates of :class:`FlightModeMachine` (SI units).

    The defaults fly the EAGLE of reference 000 in a lab room (assumptions, not 000's
    numbers; 000 gives none): a 3S LiPo (000's ``V_max`` ≈ 11.1 V nominal), a
    4 m x 4 m x 3 m box, and PX4's defaults where PX4 has the same quantity.

    Parameters
    ----------
    switch_modes : sequence of FlightMode or str
        Mode of each RC mode-switch position ``0 .. P-1`` (names such as
        ``"altitude_hold"`` accepted). Must contain ``MANUAL`` and at least two positions
        (a pilot takes over from a failsafe by moving the switch).
    rc_timeout_s : float
        s; RC loss after this long without a fresh frame (PX4 ``COM_RC_LOSS_T`` = 0.5 s).
    rc_land_delay_s : float
        s; the RC-loss loiter turns into a land this long after the loss (PX4
        ``COM_FAIL_ACT_T`` = 5 s).
    camera_timeout_s : float
        s; camera loss after this long without a fresh position sample.
    battery_low_v, battery_land_v : float
        V; warning and land thresholds (3.5 V and 3.4 V per cell of a 3S LiPo);
        ``battery_land_v < battery_low_v``.
    battery_debounce_s : float
        s (>= 0); how long the voltage must stay below a threshold.
    geofence_min_m, geofence_max_m : 3 floats
        m; the flight volume (world frame, z the altitude). ``geofence_min_m[2]`` is below
        the floor so that a landed vehicle is inside.
    geofence_margin_m : float
        m (>= 0); setpoints are kept this far inside the box.
    geofence_land_delay_s : float
        s; land this long after a breach unless the pilot took over.
    takeoff_height_m, takeoff_rate_mps, takeoff_tolerance_m : float
        Take-off altitude (m), climb rate of its setpoint (m/s), and how close the
        altitude estimate must come to the height to complete (m).
    land_rate_mps : float
        m/s; descent rate of the landing setpoint (PX4 ``MPC_LAND_SPEED`` is 0.7 m/s
        outdoors; 0.3 m/s indoors with a sonar).
    touchdown_altitude_m, touchdown_speed_mps, touchdown_time_s : float
        Touchdown when ``z < touchdown_altitude_m`` and ``|v_z| < touchdown_speed_mps``
        for ``touchdown_time_s``; also the "on the ground" test for arming and take-off.
    tracking_entry_radius_m : float
        m; TRACKING is entered only with the reference this close to the estimate.
    log_capacity : int
        Entries of the event ring in the state (the newest are kept).
    """

    switch_modes: Sequence[FlightMode | str] = _PILOT_MODES
    rc_timeout_s: float = 0.5
    rc_land_delay_s: float = 5.0
    camera_timeout_s: float = 0.5
    battery_low_v: float = 10.5
    battery_land_v: float = 10.2
    battery_debounce_s: float = 2.0
    geofence_min_m: ArrayLike = field(default=(-2.0, -2.0, -0.5))
    geofence_max_m: ArrayLike = field(default=(2.0, 2.0, 2.5))
    geofence_margin_m: float = 0.2
    geofence_land_delay_s: float = 5.0
    takeoff_height_m: float = 1.0
    takeoff_rate_mps: float = 0.5
    takeoff_tolerance_m: float = 0.05
    land_rate_mps: float = 0.3
    touchdown_altitude_m: float = 0.08
    touchdown_speed_mps: float = 0.1
    touchdown_time_s: float = 0.5
    tracking_entry_radius_m: float = 0.3
    log_capacity: int = 128

    def __post_init__(self) -> None:
        sw = self.switch_modes
        if isinstance(sw, (str, bytes)) or not isinstance(sw, Sequence):
            raise ArgumentTypeError(
                f"switch_modes must be a sequence of mode names, got {type(sw).__name__}."
            )
        modes = tuple(_mode_of(m, f"switch_modes[{i}]") for i, m in enumerate(sw))
        if len(modes) < 2 or FlightMode.MANUAL not in modes:
            raise ParameterError(
                "switch_modes must have at least two positions and include 'manual' (the "
                f"pilot's way out of a failsafe), got {[m.name.lower() for m in modes]}."
            )
        object.__setattr__(self, "switch_modes", modes)
        positive = (
            "rc_timeout_s",
            "rc_land_delay_s",
            "camera_timeout_s",
            "battery_low_v",
            "battery_land_v",
            "geofence_land_delay_s",
            "takeoff_height_m",
            "takeoff_rate_mps",
            "takeoff_tolerance_m",
            "land_rate_mps",
            "touchdown_altitude_m",
            "touchdown_speed_mps",
            "tracking_entry_radius_m",
        )
        for k in positive:
            v = finite_number(f"FlightModeConfig.{k}", getattr(self, k))
            if v <= 0.0:
                raise ParameterError(f"FlightModeConfig.{k} must be positive, got {v:g}.")
            object.__setattr__(self, k, v)
        for k in ("battery_debounce_s", "geofence_margin_m", "touchdown_time_s"):
            v = finite_number(f"FlightModeConfig.{k}", getattr(self, k))
            if v < 0.0:
                raise ParameterError(f"FlightModeConfig.{k} must be >= 0, got {v:g}.")
            object.__setattr__(self, k, v)
        cap = self.log_capacity
        if isinstance(cap, bool) or not isinstance(cap, (int, np.integer)) or cap < 1:
            raise ParameterError(f"FlightModeConfig.log_capacity must be an int >= 1, got {cap!r}.")
        object.__setattr__(self, "log_capacity", int(cap))
        if self.battery_land_v >= self.battery_low_v:
            raise ParameterError(
                f"battery_land_v = {self.battery_land_v} V must be below battery_low_v = "
                f"{self.battery_low_v} V (the warning comes first)."
            )
        lo = _box("geofence_min_m", self.geofence_min_m)
        hi = _box("geofence_max_m", self.geofence_max_m)
        m = self.geofence_margin_m
        if np.any(hi - lo <= 2.0 * m):
            raise ParameterError(
                f"the geofence [{lo}, {hi}] m leaves no room inside a margin of {m} m on "
                "every side; widen the box or shrink geofence_margin_m."
            )
        object.__setattr__(self, "geofence_min_m", lo)
        object.__setattr__(self, "geofence_max_m", hi)
        floor = lo[2] + m
        if not floor < self.touchdown_altitude_m:
            raise ParameterError(
                f"the landing setpoint stops at geofence_min_m[2] + margin = {floor:g} m, "
                f"not below touchdown_altitude_m = {self.touchdown_altitude_m:g} m: a landing "
                "would never touch down; lower geofence_min_m[2] below the floor."
            )
        if not (self.touchdown_altitude_m < self.takeoff_height_m <= hi[2] - m):
            raise ParameterError(
                f"takeoff_height_m = {self.takeoff_height_m:g} m must lie above "
                f"touchdown_altitude_m = {self.touchdown_altitude_m:g} m and inside the fence "
                f"(<= geofence_max_m[2] - margin = {hi[2] - m:g} m)."
            )

    @property
    def setpoint_min(self) -> np.ndarray:
        """m; the lower corner of the box every setpoint lies in (fence + margin)."""
        return np.asarray(self.geofence_min_m, dtype=float) + self.geofence_margin_m

    @property
    def setpoint_max(self) -> np.ndarray:
        """m; the upper corner of the box every setpoint lies in (fence - margin)."""
        return np.asarray(self.geofence_max_m, dtype=float) - self.geofence_margin_m

    @classmethod
    def from_table(cls, table: Mapping[str, Any], *, source: str = "table") -> FlightModeConfig:
        """From a TOML table (the field names as keys; unknown keys are an error)."""
        if not isinstance(table, Mapping):
            raise ParameterError(f"{source}: the flight-mode table must be a table, got {table!r}.")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(table) - known)
        if unknown:
            raise ParameterError(
                f"{source}: unknown flight-mode key(s) {unknown}; known: {sorted(known)}."
            )
        try:
            return cls(**dict(table))
        except ParameterError as exc:
            raise ParameterError(f"{source}: {exc}") from None


def load_flight_mode_config(path: str | Path, table: str = "flight_modes") -> FlightModeConfig:
    """Read the ``[table]`` of a TOML file (a scenario's data file) as a config."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ParameterError(f"cannot read {str(p)!r}: {exc.strerror}.") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{p}: not valid TOML: {exc}.") from None
    node: Any = data
    for part in table.split("."):
        if not isinstance(node, Mapping) or part not in node:
            raise ParameterError(f"{p}: no [{table}] table.")
        node = node[part]
    return FlightModeConfig.from_table(node, source=f"{p} [{table}]")


# ============================================================================ signals
#: A short vector: a NumPy array or a sequence of floats.
Vector = np.ndarray | Sequence[float]


class FlightInputs(NamedTuple):
    """What the machine reads each step (SI units, world frame).

    Attributes
    ----------
    t : float
        s; the time of this step (increasing).
    rc_fresh : bool
        A new RC frame arrived this step (its ``mode_switch`` and ``arm_switch`` count).
    mode_switch : int
        The mode-channel position, ``0 .. len(config.switch_modes) - 1``.
    arm_switch : bool
        The arm switch (off = motors off).
    position : (3,) array
        m; the position estimate (x, y, z).
    velocity : (3,) array
        m/s; the velocity estimate (only ``v_z`` is used: touchdown).
    yaw : float
        rad; the yaw estimate ψ.
    camera_fresh : bool
        A new camera (x, y) sample reached the estimator this step.
    position_variance : float
        m²; trace of the estimate's horizontal position covariance (P_xx + P_yy).
    battery_voltage : float
        V.
    reference : (4,) array
        The trajectory reference (x, y, z in m, ψ in rad) for TRACKING.
    """

    t: float
    rc_fresh: bool
    mode_switch: int
    arm_switch: bool
    position: Vector
    velocity: Vector
    yaw: float
    camera_fresh: bool
    position_variance: float
    battery_voltage: float
    reference: Vector


class FlightEvent(NamedTuple):
    """One event: its time (s), code and value (see :class:`FlightEventCode`)."""

    t: float
    code: FlightEventCode
    value: float

    @property
    def name(self) -> str:
        """The event's name, e.g. ``"RC_LOSS"``."""
        return self.code.name


class FlightOutput(NamedTuple):
    """What the machine gives the navigation controller and the report each step.

    Attributes
    ----------
    mode : FlightMode
    setpoint : (4,) ndarray
        (x, y, z in m, ψ in rad), world frame, inside the fence shrunk by the margin.
    held : (4,) bool ndarray
        Which setpoint axes (x, y, z, ψ) are held; the others come from the RC sticks.
    mode_changed : bool
        The mode or the held mask changed this step: run the bumpless reset.
    events : tuple of FlightEvent
        Raised this step.
    motors_on : bool
        False when DISARMED.
    sticks_valid : bool
        False during RC loss: axes not held must then take neutral sticks (level, no
        yaw rate), not the last frame's.
    failsafes : int
        The active ``FS_*`` bits.
    position_drift_m : float
        m; 1-σ horizontal drift since the camera loss (0 with the camera fresh).
    """

    mode: FlightMode
    setpoint: np.ndarray
    held: np.ndarray
    mode_changed: bool
    events: tuple[FlightEvent, ...]
    motors_on: bool
    sticks_valid: bool
    failsafes: int
    position_drift_m: float


class FlightModeState(NamedTuple):
    """State of :class:`FlightModeMachine`: scalars and fixed-size arrays only.

    ``mode`` is the active mode and ``pilot_mode`` the one the pilot selected (they
    differ under a failsafe); ``held`` and ``failsafes`` are bit masks; ``t_*`` are times
    in s (``-inf`` = none): last fresh RC frame and camera sample, RC loss, the start of
    the battery's low / land stretches, the breach, the mode's entry and the start of the
    touchdown stretch; ``variance_at_loss`` (m²) is the covariance trace at the camera
    loss and ``position_drift`` (m) the drift reported last step. ``capture`` is the
    setpoint captured at the mode's entry (x, y, z, ψ). The log is a ring: entry ``i`` of
    ``log_count`` total lives at ``i % capacity``.
    """

    mode: int
    pilot_mode: int
    held: int
    failsafes: int
    switch_pos: int
    arm_prev: bool
    rc_lost: bool
    outside: bool
    t_rc: float
    t_cam: float
    t_rc_loss: float
    variance_at_loss: float
    position_drift: float
    t_bat_low: float
    t_bat_land: float
    t_breach: float
    t_mode: float
    t_touch: float
    capture: np.ndarray
    log_code: np.ndarray
    log_time: np.ndarray
    log_value: np.ndarray
    log_count: int


def flight_log(state: FlightModeState) -> tuple[FlightEvent, ...]:
    """The events kept in ``state``'s ring, oldest first."""
    cap = state.log_code.shape[0]
    n = state.log_count
    idx = [i % cap for i in range(max(0, n - cap), n)]
    return tuple(
        FlightEvent(
            float(state.log_time[i]),
            FlightEventCode(int(state.log_code[i])),
            float(state.log_value[i]),
        )
        for i in idx
    )


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


# ============================================================================ machine
@dataclass(frozen=True, eq=False)
class FlightModeMachine:
    """000's flight modes with failsafes (module docstring): ``init() -> s``,
    ``step(s, inputs) -> (FlightOutput, s')``, pure.

    Parameters
    ----------
    config : FlightModeConfig
    """

    config: FlightModeConfig = field(default_factory=FlightModeConfig)
    _sp_min: tuple[float, ...] = field(init=False, repr=False)
    _sp_max: tuple[float, ...] = field(init=False, repr=False)
    _fence_min: tuple[float, ...] = field(init=False, repr=False)
    _fence_max: tuple[float, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.config, FlightModeConfig):
            raise ArgumentTypeError(
                f"config must be a FlightModeConfig, got {type(self.config).__name__}."
            )
        c = self.config
        # plain floats for the step (scalar arithmetic, as the C emitter will write it)
        object.__setattr__(self, "_sp_min", tuple(c.setpoint_min.tolist()))
        object.__setattr__(self, "_sp_max", tuple(c.setpoint_max.tolist()))
        object.__setattr__(self, "_fence_min", tuple(np.asarray(c.geofence_min_m).tolist()))
        object.__setattr__(self, "_fence_max", tuple(np.asarray(c.geofence_max_m).tolist()))

    def init(self) -> FlightModeState:
        """Disarmed, no RC or camera seen, the arm switch assumed on (cycle it to arm)."""
        cap = self.config.log_capacity
        return FlightModeState(
            mode=int(FlightMode.DISARMED),
            pilot_mode=int(FlightMode.DISARMED),
            held=0,
            failsafes=0,
            switch_pos=-1,
            arm_prev=True,
            rc_lost=True,
            outside=False,
            t_rc=_NO_TIME,
            t_cam=_NO_TIME,
            t_rc_loss=_NO_TIME,
            variance_at_loss=0.0,
            position_drift=0.0,
            t_bat_low=_NO_TIME,
            t_bat_land=_NO_TIME,
            t_breach=_NO_TIME,
            t_mode=_NO_TIME,
            t_touch=_NO_TIME,
            capture=np.zeros(4),
            log_code=np.zeros(cap, dtype=np.int64),
            log_time=np.zeros(cap),
            log_value=np.zeros(cap),
            log_count=0,
        )

    # ------------------------------------------------------------------ helpers
    def _clamp(self, sp: Sequence[float]) -> list[float]:
        """``sp`` with x, y, z clamped into the fence shrunk by the margin, ψ wrapped."""
        lo, hi = self._sp_min, self._sp_max
        return [min(max(sp[i], lo[i]), hi[i]) for i in range(3)] + [_wrap(sp[3])]

    def _setpoint(
        self,
        mode: int,
        held: int,
        capture: Sequence[float],
        t: float,
        t_mode: float,
        est: Sequence[float],
        ref: Sequence[float],
    ) -> list[float]:
        """The setpoint of ``mode`` at ``t`` (module docstring's table), clamped."""
        c = self.config
        if mode == FlightMode.TRACKING:
            sp = list(ref)
        elif mode in (FlightMode.LOITER, FlightMode.ALTITUDE_HOLD):
            sp = list(capture)
        elif mode == FlightMode.TAKEOFF:
            sp = list(capture)
            sp[2] = min(capture[2] + c.takeoff_rate_mps * (t - t_mode), c.takeoff_height_m)
        elif mode == FlightMode.LAND:
            sp = list(capture)
            sp[2] = capture[2] - c.land_rate_mps * (t - t_mode)
        else:
            sp = list(est)
        for i, bit in enumerate(_AXES):
            if not held & bit:
                sp[i] = est[i]
        return self._clamp(sp)

    # ------------------------------------------------------------------ step
    def step(
        self, state: FlightModeState, inputs: FlightInputs
    ) -> tuple[FlightOutput, FlightModeState]:
        """One law period: failsafe conditions, pilot switch, mode, setpoint, events."""
        c = self.config
        s = state
        t = float(inputs.t)
        px, py, pz = (float(v) for v in inputs.position)
        p = (px, py, pz)
        est = (px, py, pz, _wrap(float(inputs.yaw)))
        vz = float(inputs.velocity[2])
        ref = tuple(float(v) for v in inputs.reference)
        events: list[tuple[int, float]] = []

        n_pos = len(c.switch_modes)
        sw_in = int(inputs.mode_switch)
        frame = bool(inputs.rc_fresh) and 0 <= sw_in < n_pos
        t_rc = t if frame else s.t_rc
        t_cam = t if bool(inputs.camera_fresh) else s.t_cam
        rc_lost = t - t_rc > c.rc_timeout_s
        cam_lost = t - t_cam > c.camera_timeout_s
        moved = frame and sw_in != s.switch_pos
        switch_pos = sw_in if frame else s.switch_pos
        arm_on = bool(inputs.arm_switch) if frame else s.arm_prev
        rising = frame and arm_on and not s.arm_prev
        on_ground = pz < c.touchdown_altitude_m

        mode = s.mode
        pilot = s.pilot_mode
        fs = s.failsafes
        capture: list[float] = s.capture.tolist()
        t_mode = s.t_mode
        t_touch = s.t_touch
        t_rc_loss, var0 = s.t_rc_loss, s.variance_at_loss
        t_bat_low, t_bat_land, t_breach = s.t_bat_low, s.t_bat_land, s.t_breach
        outside = False

        if mode == FlightMode.DISARMED:
            if rising:
                requested = c.switch_modes[sw_in]
                reason = 0.0
                if requested not in (FlightMode.MANUAL, FlightMode.TAKEOFF):
                    reason = 1.0
                elif float(inputs.battery_voltage) < c.battery_land_v:
                    reason = 2.0
                elif not on_ground:
                    reason = 3.0
                elif requested == FlightMode.TAKEOFF and cam_lost:
                    reason = 4.0
                if reason:
                    events.append((FlightEventCode.ARM_REFUSED, reason))
                else:
                    mode = pilot = int(requested)
                    events.append((FlightEventCode.ARMED, float(mode)))
        elif frame and not arm_on:
            mode = int(FlightMode.DISARMED)
            events.append((FlightEventCode.DISARMED, _DISARM_KILL))
        else:
            # ---- RC loss (latched until a pilot takeover) and its land stage
            if rc_lost and not fs & FS_RC:
                fs |= FS_RC
                t_rc_loss = t
                events.append((FlightEventCode.RC_LOSS, t - t_rc))
            if s.rc_lost and not rc_lost:
                events.append((FlightEventCode.RC_REGAINED, t - s.t_rc))
            if (
                rc_lost
                and fs & FS_RC
                and not fs & FS_RC_LAND
                and t - t_rc_loss >= c.rc_land_delay_s
            ):
                fs |= FS_RC_LAND
                events.append((FlightEventCode.RC_LOSS_LAND, t - t_rc_loss))
            # ---- camera loss (clears itself)
            variance = float(inputs.position_variance)
            if cam_lost and not fs & FS_CAMERA:
                fs |= FS_CAMERA
                var0 = variance
                events.append((FlightEventCode.CAMERA_LOSS, t - t_cam))
            if not cam_lost and fs & FS_CAMERA:
                fs &= ~FS_CAMERA
                events.append((FlightEventCode.CAMERA_REGAINED, s.position_drift))
            # ---- battery: warning, then land (latched), each debounced
            volts = float(inputs.battery_voltage)
            if volts >= c.battery_low_v:
                t_bat_low = _NO_TIME
            elif t_bat_low == _NO_TIME:
                t_bat_low = t
            if volts >= c.battery_land_v:
                t_bat_land = _NO_TIME
            elif t_bat_land == _NO_TIME:
                t_bat_land = t
            low_long = t_bat_low != _NO_TIME and t - t_bat_low >= c.battery_debounce_s
            land_long = t_bat_land != _NO_TIME and t - t_bat_land >= c.battery_debounce_s
            if not fs & FS_BATTERY_LOW and low_long:
                fs |= FS_BATTERY_LOW
                events.append((FlightEventCode.BATTERY_LOW, volts))
            if not fs & FS_BATTERY_LAND and land_long:
                fs |= FS_BATTERY_LAND
                events.append((FlightEventCode.BATTERY_LAND, volts))
            # ---- geofence
            lo, hi = self._fence_min, self._fence_max
            inside_point = [min(max(p[i], lo[i]), hi[i]) for i in range(3)]
            outside = inside_point != list(p)
            if outside and not fs & FS_GEOFENCE:
                fs |= FS_GEOFENCE
                t_breach = t
                events.append((FlightEventCode.GEOFENCE_BREACH, math.dist(p, inside_point)))
            if fs & FS_GEOFENCE and s.outside and not outside:
                events.append((FlightEventCode.GEOFENCE_RETURN, t - t_breach))
            if (
                fs & FS_GEOFENCE
                and not fs & FS_GEOFENCE_LAND
                and t - t_breach >= c.geofence_land_delay_s
            ):
                fs |= FS_GEOFENCE_LAND
                events.append((FlightEventCode.GEOFENCE_LAND, t - t_breach))
            # ---- pilot: takeover and mode request on a switch move
            if moved:
                if not fs & FS_BATTERY_LAND:
                    released = fs & (FS_RC | FS_RC_LAND)
                    if not outside:
                        released |= fs & (FS_GEOFENCE | FS_GEOFENCE_LAND)
                    if released:
                        fs &= ~released
                        events.append((FlightEventCode.FAILSAFE_CLEARED, float(released)))
                requested = c.switch_modes[sw_in]
                if requested != pilot:
                    refused = (requested == FlightMode.TAKEOFF and (not on_ground or cam_lost)) or (
                        requested == FlightMode.TRACKING
                        and math.dist(ref[:3], p) > c.tracking_entry_radius_m
                    )
                    if refused:
                        events.append((FlightEventCode.MODE_REFUSED, float(requested)))
                    else:
                        pilot = int(requested)
            # ---- take-off complete
            carry = False
            if mode == FlightMode.TAKEOFF and pilot == FlightMode.TAKEOFF:
                climbed = capture[2] + c.takeoff_rate_mps * (t - t_mode) >= c.takeoff_height_m
                if climbed and abs(pz - c.takeoff_height_m) <= c.takeoff_tolerance_m:
                    pilot = int(FlightMode.LOITER)
                    carry = True
                    events.append((FlightEventCode.TAKEOFF_COMPLETE, pz))
            # ---- a failsafe loiter cannot run without position: escalate to land
            loiter_bits = fs & (FS_RC | FS_GEOFENCE)
            if loiter_bits and cam_lost and not fs & FS_LAND:
                esc = (FS_RC_LAND if fs & FS_RC else 0) | (
                    FS_GEOFENCE_LAND if fs & FS_GEOFENCE else 0
                )
                fs |= esc
                events.append((FlightEventCode.POSITION_LOSS_LAND, float(esc)))
            # ---- the active mode: most severe action wins
            if fs & FS_LAND:
                mode = int(FlightMode.LAND)
            elif loiter_bits:
                mode = int(FlightMode.LAND if pilot == FlightMode.LAND else FlightMode.LOITER)
            else:
                mode = pilot
                if cam_lost and mode in (FlightMode.LOITER, FlightMode.TRACKING):
                    mode = int(FlightMode.ALTITUDE_HOLD)
            if mode != s.mode:
                carry = carry and mode == FlightMode.LOITER
                if carry:  # take-off done: loiter at its last setpoint, no jump
                    capture = self._setpoint(s.mode, s.held, capture, t, t_mode, est, ref)
                else:
                    capture = self._clamp(est)
                t_mode = t
            # ---- touchdown
            if mode == FlightMode.LAND and on_ground and abs(vz) < c.touchdown_speed_mps:
                t_touch = t if t_touch == _NO_TIME else t_touch
                if t - t_touch >= c.touchdown_time_s:
                    events.append((FlightEventCode.TOUCHDOWN, pz))
                    events.append((FlightEventCode.DISARMED, _DISARM_TOUCHDOWN))
                    mode = int(FlightMode.DISARMED)
            else:
                t_touch = _NO_TIME

        if mode == FlightMode.DISARMED:
            pilot = int(FlightMode.DISARMED)
            fs = 0
            t_rc_loss = t_bat_low = t_bat_land = t_breach = t_touch = _NO_TIME
            var0 = 0.0
            outside = False
            if s.mode != FlightMode.DISARMED:
                capture = self._clamp(est)
                t_mode = t
        elif s.mode == FlightMode.DISARMED:  # armed this step
            capture = self._clamp(est)
            t_mode = t

        held = _HELD[_MODES[mode]]
        if cam_lost:
            held &= ~(HOLD_X | HOLD_Y)
        if mode == s.mode and held & HOLD_X and not s.held & HOLD_X:
            # the camera is back mid-mode: re-hold x, y where the vehicle is now
            capture = [*self._clamp(est)[:2], capture[2], capture[3]]
        setpoint = self._setpoint(mode, held, capture, t, t_mode, est, ref)
        mode_changed = mode != s.mode or held != s.held
        if mode != s.mode:
            events.append((FlightEventCode.MODE_CHANGED, float(mode)))
        drift = (
            math.sqrt(max(float(inputs.position_variance) - var0, 0.0)) if fs & FS_CAMERA else 0.0
        )

        log_code, log_time, log_value, count = s.log_code, s.log_time, s.log_value, s.log_count
        if events:
            log_code, log_time, log_value = log_code.copy(), log_time.copy(), log_value.copy()
            cap = log_code.shape[0]
            for code, value in events:
                i = count % cap
                log_code[i], log_time[i], log_value[i] = int(code), t, value
                count += 1
        out = FlightOutput(
            mode=_MODES[mode],
            setpoint=np.array(setpoint),
            held=np.array([bool(held & b) for b in _AXES]),
            mode_changed=bool(mode_changed),
            events=tuple(FlightEvent(t, FlightEventCode(code), value) for code, value in events),
            motors_on=mode != FlightMode.DISARMED,
            sticks_valid=not rc_lost,
            failsafes=int(fs),
            position_drift_m=drift,
        )
        new = FlightModeState(
            mode=int(mode),
            pilot_mode=int(pilot),
            held=int(held),
            failsafes=int(fs),
            switch_pos=int(switch_pos),
            arm_prev=bool(arm_on),
            rc_lost=bool(rc_lost),
            outside=bool(outside),
            t_rc=float(t_rc),
            t_cam=float(t_cam),
            t_rc_loss=float(t_rc_loss),
            variance_at_loss=float(var0),
            position_drift=drift,
            t_bat_low=float(t_bat_low),
            t_bat_land=float(t_bat_land),
            t_breach=float(t_breach),
            t_mode=float(t_mode),
            t_touch=float(t_touch),
            capture=np.array(capture, dtype=float),
            log_code=log_code,
            log_time=log_time,
            log_value=log_value,
            log_count=int(count),
        )
        return out, new
