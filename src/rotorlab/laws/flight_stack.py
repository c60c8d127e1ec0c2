"""The EAGLE flight stack of reference 000 (section X): the flight-mode machine driving
the auto-pilot, one law from the raw sensors and the RC link to the motor voltages.

Each law period k (time ``t = t0 + k dt``)::

    nav, s_ap  = autopilot.navigate(s_ap, y)                 median, tilt, fusion filter
    out, s_fm  = modes.step(s_fm, FlightInputs(t, rc, nav))  mode, setpoint, held axes, events
    [out.mode_changed]  controller.transfer(...)             bumpless: same command as before
    u, s_ap    = autopilot.control(s_ap, y, nav.estimate, out.setpoint, out.held, sticks)
    u          = u_off                    [not out.motors_on: disarmed, motors stopped]

Inputs: ``y`` the 17 channels of :data:`~rotorlab.laws.autopilot.AUTOPILOT_MEASUREMENTS`
(camera and sonar NaN when not new); the "reference" ``r`` is what reaches the vehicle
besides its sensors, :data:`PILOT_SIGNALS`: the trajectory reference of TRACKING
``(x_ref, y_ref, z_ref [m], psi_ref [rad])``, the RC frame (``rc_fresh`` 1 when a frame
arrived this period, the mode-switch position, the arm switch 0/1, the sticks ``roll,
pitch [rad], yaw_rate [rad/s], throttle [1]`` in the attitude loop's units) and the
battery voltage [V] (telemetry). The camera is fresh when both its channels are finite;
the position variance given to the machine is ``P_xx + P_yy`` of the filter's state.

On the ground the thrust model ``a1 = κ Σ n² R e3 - g`` is wrong by the floor's
reaction (the rotors spin up while the floor carries the weight): while the previous
period found the vehicle disarmed or below the machine's ``touchdown_altitude_m``, the
stack withholds the motor speeds from the filter (NaN: ``a1`` not fused), as a flight
stack's land detector does; the accelerometer, camera and sonar are fused as always.

Sticks: the free axes take the RC sticks while the link is valid, neutral sticks
(level, no yaw rate, the trimmed throttle ``c⁰``) during an RC loss (the machine's
``sticks_valid``).

Bumpless transfer at a mode switch: the navigation controller transfers an axis that
becomes held by itself; when the mode changes while an axis stays held (a new capture,
loiter → tracking, take-off → loiter) the stack transfers the held x, y, z integrators
so that the command of this step equals the previous one
(:meth:`~rotorlab.laws.NavigationController.transfer`; exact within the tilt and throttle
limits). Arming spins the motors up from ``u_off`` and a disarm stops them: these two
jumps are the point, not a transfer.

While disarmed the navigation filter and the attitude filter keep running on the
measurements, the attitude filter with the applied (stopped) motor command
(:meth:`~rotorlab.laws.OutputFeedback.coast`), so their estimates stay the plant's; the
attitude controller waits and the navigation controller is held at its hover command
with no axis held, so that the first armed step transfers from the trimmed throttle.

The recorded estimate (:meth:`estimate_of`) is the navigation filter's x̂[k|k-1]
followed by :data:`FLIGHT_RECORD`: the stack's output of the previous period (its time,
mode, held-axes bits, failsafe bits, mode_changed, setpoint, drift, number of events and
the first :data:`RECORD_EVENTS` events' codes and values), so a simulator run carries
the mode timeline and every event without a replay.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import ArgumentTypeError, DimensionError, ParameterError
from rotorlab.laws.autopilot import AUTOPILOT_MEASUREMENTS, Autopilot, AutopilotState
from rotorlab.laws.flight_modes import (
    FlightInputs,
    FlightModeMachine,
    FlightModeState,
    FlightOutput,
)

__all__ = [
    "FLIGHT_RECORD",
    "PILOT_SIGNALS",
    "RECORD_EVENTS",
    "FlightStack",
    "FlightStackState",
]

#: The stack's "reference": trajectory reference, RC frame, sticks, battery voltage.
PILOT_SIGNALS = (
    "x_ref",
    "y_ref",
    "z_ref",
    "psi_ref",
    "rc_fresh",
    "mode_switch",
    "arm_switch",
    "roll_stick",
    "pitch_stick",
    "yaw_rate_stick",
    "throttle_stick",
    "battery_v",
)
#: Events of one period kept in the record (more are counted in ``events``).
RECORD_EVENTS = 4
#: The stack's record appended to the filter's estimate (previous period's output).
FLIGHT_RECORD = (
    "t_step",
    "mode",
    "held",
    "failsafes",
    "mode_changed",
    "sp_x",
    "sp_y",
    "sp_z",
    "sp_psi",
    "drift_m",
    "events",
    *(f"ev{i}_{f}" for i in range(1, RECORD_EVENTS + 1) for f in ("code", "value")),
)
_HELD_BITS = (1, 2, 4, 8)


class FlightStackState(NamedTuple):
    """State of :class:`FlightStack`: the parts' states, the step count ``k``, the
    ``record`` (:data:`FLIGHT_RECORD`) of the last period and ``on_ground`` (the last
    period's land test: disarmed, or the altitude estimate below the machine's
    ``touchdown_altitude_m``)."""

    autopilot: AutopilotState
    modes: FlightModeState
    k: int
    record: np.ndarray
    on_ground: bool


@dataclass(frozen=True, eq=False)
class FlightStack:
    """The flight-mode machine driving the auto-pilot (module docstring).

    Parameters
    ----------
    autopilot : Autopilot
        The navigation stack and attitude loop.
    modes : FlightModeMachine
        The mode machine with its failsafes.
    u_off : (4,) array_like, optional
        Motor voltages while disarmed [V] (default the attitude loop's lower limits,
        or zeros without them).
    t0 : float
        s; the time of the first step.
    """

    autopilot: Autopilot
    modes: FlightModeMachine
    u_off: ArrayLike | None = None
    t0: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.autopilot, Autopilot):
            raise ArgumentTypeError(
                f"autopilot must be an Autopilot, got {type(self.autopilot).__name__}."
            )
        if not isinstance(self.modes, FlightModeMachine):
            raise ArgumentTypeError(
                f"modes must be a FlightModeMachine, got {type(self.modes).__name__}."
            )
        nout = self.autopilot.nout
        if self.u_off is None:
            lo = self.autopilot.attitude.u_min
            off = np.zeros(nout) if lo is None else np.broadcast_to(np.asarray(lo, float), (nout,))
            off = np.where(np.isfinite(off), off, 0.0)
        else:
            off = np.asarray(self.u_off, dtype=float)
        if off.shape != (nout,) or not np.all(np.isfinite(off)):
            raise DimensionError(f"u_off must be {nout} finite voltages, got {self.u_off!r}.")
        off = off.copy()
        off.setflags(write=False)
        object.__setattr__(self, "u_off", off)
        t0 = float(self.t0)
        if not math.isfinite(t0):
            raise ParameterError(f"t0 must be finite, got {self.t0!r}.")
        object.__setattr__(self, "t0", t0)

    # ------------------------------------------------------------ sizes and names
    @property
    def dt(self) -> float:
        """Law period [s]."""
        return self.autopilot.dt

    @property
    def nin(self) -> int:
        """The 17 channels of :data:`~rotorlab.laws.autopilot.AUTOPILOT_MEASUREMENTS`."""
        return len(AUTOPILOT_MEASUREMENTS)

    @property
    def nref(self) -> int:
        """The :data:`PILOT_SIGNALS`."""
        return len(PILOT_SIGNALS)

    @property
    def nout(self) -> int:
        """The motor voltages."""
        return self.autopilot.nout

    @property
    def estimate_names(self) -> tuple[str, ...]:
        """The filter's states, then :data:`FLIGHT_RECORD`."""
        return (*self.autopilot.estimate_names, *FLIGHT_RECORD)

    # ------------------------------------------------------------ protocol
    def _idle_controller(self) -> Any:
        c = self.autopilot.controller
        return c.init(c.hover_command(), [False] * 4)

    def init(self) -> FlightStackState:
        """Disarmed; the controller idle at its hover command, no axis held."""
        ap = self.autopilot.init()._replace(controller=self._idle_controller())
        rec = np.full(len(FLIGHT_RECORD), np.nan)
        return FlightStackState(ap, self.modes.init(), 0, rec, True)

    def estimate_of(self, state: FlightStackState) -> np.ndarray:
        """The filter's x̂[k|k-1] and the last period's record (module docstring)."""
        return np.concatenate([self.autopilot.estimate_of(state.autopilot), state.record])

    def _inputs(self, t: float, y: np.ndarray, r: np.ndarray, nav: Any, P: np.ndarray) -> Any:
        est = nav.estimate
        return FlightInputs(
            t=t,
            rc_fresh=bool(r[4] > 0.5),
            mode_switch=round(float(r[5])),
            arm_switch=bool(r[6] > 0.5),
            position=est[0:3],
            velocity=est[3:6],
            yaw=float(est[9]),
            camera_fresh=bool(np.isfinite(y[0]) and np.isfinite(y[1])),
            position_variance=float(P[0, 0] + P[1, 1]),
            battery_voltage=float(r[11]),
            reference=r[0:4],
        )

    def step(
        self, state: FlightStackState, y: ArrayLike, r: ArrayLike
    ) -> tuple[np.ndarray, FlightStackState]:
        """Motor voltages for the measurement ``y`` (17,) and the pilot signals ``r``
        (:data:`PILOT_SIGNALS`, 12,)."""
        u, new, _ = self.step_output(state, y, r)
        return u, new

    def step_output(
        self, state: FlightStackState, y: ArrayLike, r: ArrayLike
    ) -> tuple[np.ndarray, FlightStackState, FlightOutput]:
        """:meth:`step` and the mode machine's output of this period."""
        ya = np.asarray(y, dtype=float)
        ra = np.asarray(r, dtype=float)
        if ya.shape != (self.nin,):
            raise DimensionError(
                f"FlightStack: y must have the {self.nin} channels {AUTOPILOT_MEASUREMENTS}, "
                f"got shape {ya.shape}."
            )
        if ra.shape != (self.nref,):
            raise DimensionError(
                f"FlightStack: r must be the {self.nref} pilot signals {PILOT_SIGNALS}, got "
                f"shape {ra.shape}."
            )
        if not np.all(np.isfinite(ra)):
            raise ParameterError(f"FlightStack: the pilot signals must be finite, got {ra}.")
        ap = self.autopilot
        ctl = ap.controller
        t = self.t0 + state.k * self.dt
        if state.on_ground:  # the thrust model does not hold on the floor: no a1
            ya = ya.copy()
            ya[13:17] = np.nan
        nav, s_ap = ap.navigate(state.autopilot, ya)
        out, s_fm = self.modes.step(state.modes, self._inputs(t, ya, ra, nav, s_ap.navigation.P))
        if out.motors_on:
            s_ctl = s_ap.controller
            held = out.held
            if out.mode_changed and bool(held[0] or held[2]):
                axes = [a for a, h in (("x", held[0]), ("y", held[1]), ("z", held[2])) if h]
                # axes that become held are transferred by the controller itself; the ones
                # that stay held get their integrators reset here (new capture)
                stay = [a for a in axes if s_ctl.active[("x", "y", "z").index(a)]]
                if stay:
                    s_ctl = ctl.transfer(s_ctl, nav.estimate, out.setpoint, s_ctl.command, stay)
            sticks = ra[7:11] if out.sticks_valid else ctl.hover_command()
            u, s_ap = ap.control(
                s_ap._replace(controller=s_ctl), ya, nav.estimate, out.setpoint, held, sticks
            )
        else:
            # the motors are off: the attitude filter follows the plant with the applied
            # (stopped) command, the controllers wait
            s_ap = s_ap._replace(
                attitude=ap.attitude.coast(s_ap.attitude, ya, np.asarray(self.u_off)),
                controller=self._idle_controller(),
            )
            u = np.array(self.u_off, dtype=float)
        rec = [
            t,
            float(int(out.mode)),
            float(sum(b for b, h in zip(_HELD_BITS, out.held, strict=True) if h)),
            float(out.failsafes),
            float(out.mode_changed),
            *(float(v) for v in out.setpoint),
            float(out.position_drift_m),
            float(len(out.events)),
        ]
        for i in range(RECORD_EVENTS):
            if i < len(out.events):
                rec += [float(int(out.events[i].code)), float(out.events[i].value)]
            else:
                rec += [0.0, 0.0]
        landed = not out.motors_on or nav.estimate[2] < self.modes.config.touchdown_altitude_m
        new = FlightStackState(s_ap, s_fm, state.k + 1, np.array(rec), bool(landed))
        return u, new, out
