"""rotorlab.laws.FlightModeMachine: reference 000's flight modes (section X, "Flight
modes": manual, altitude hold, loiter, reference tracking) plus take-off, landing and the
failsafes anchored on PX4's commander (RC loss, camera loss, battery, geofence).

000 prints no numbers for the modes (no timeouts, rates or thresholds), so nothing is
pinned to the document; the tests check each rule of the module docstring with its
timing to one law period, against hand-computed values (ramps, clamps, drift).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rotorlab.errors import ArgumentTypeError, DimensionError, ParameterError
from rotorlab.laws import (
    FlightEventCode,
    FlightInputs,
    FlightMode,
    FlightModeConfig,
    FlightModeMachine,
    flight_log,
    load_flight_mode_config,
)
from rotorlab.laws.flight_modes import (
    FS_BATTERY_LAND,
    FS_BATTERY_LOW,
    FS_CAMERA,
    FS_GEOFENCE,
    FS_GEOFENCE_LAND,
    FS_LAND,
    FS_RC,
    FS_RC_LAND,
)

DT = 0.01  # s, the law period of these tests (100 Hz)
E = FlightEventCode
M = FlightMode
# Switch positions of the default config: manual, altitude hold, loiter, tracking,
# take-off, land.
SW = {M.MANUAL: 0, M.ALTITUDE_HOLD: 1, M.LOITER: 2, M.TRACKING: 3, M.TAKEOFF: 4, M.LAND: 5}
ONE_STEP = DT + 1e-9  # "to one step": an event lies within one law period of its due time


class Flight:
    """Drives the machine with synthetic inputs; keeps every output."""

    def __init__(self, config: FlightModeConfig | None = None, **defaults: object) -> None:
        self.machine = FlightModeMachine(config or FlightModeConfig())
        self.state = self.machine.init()
        self.k = 0
        self.outputs: list = []
        self.inputs: dict[str, Any] = dict(
            rc_fresh=True,
            mode_switch=SW[M.MANUAL],
            arm_switch=True,
            position=np.zeros(3),
            velocity=np.zeros(3),
            yaw=0.0,
            camera_fresh=True,
            position_variance=1e-4,
            battery_voltage=11.5,
            reference=np.array([0.0, 0.0, 1.0, 0.0]),
        )
        self.inputs.update(defaults)

    @property
    def t(self) -> float:
        return self.k * DT

    def step(self, **kw: object):
        self.inputs.update(kw)
        inp = FlightInputs(t=self.t, **self.inputs)
        out, self.state = self.machine.step(self.state, inp)
        self.outputs.append(out)
        self.k += 1
        return out

    def run(self, duration: float, **kw: object):
        out = self.step(**kw)
        for _ in range(round(duration / DT) - 1):
            out = self.step()
        return out

    def run_until(self, predicate, limit: float = 60.0, **kw: object):
        out = self.step(**kw)
        while not predicate(out):
            assert self.t < limit, "condition never reached"
            out = self.step()
        return out

    def events(self, code=None):
        evs = [e for o in self.outputs for e in o.events]
        return [e for e in evs if code is None or e.code == code]

    def first(self, code):
        found = self.events(code)
        assert found, f"no {code.name} event"
        return found[0]


def armed_flight(config=None, position=(0.0, 0.0, 0.0), **kw) -> Flight:
    """A flight armed in MANUAL on the ground (the arm switch cycled off, then on)."""
    f = Flight(config, position=np.array(position, dtype=float), **kw)
    f.step(arm_switch=False)
    out = f.step(arm_switch=True)
    assert out.mode == M.MANUAL and out.motors_on
    return f


def airborne(mode=M.MANUAL, position=(0.5, -0.3, 1.2), config=None, **kw) -> Flight:
    """Armed on the ground, lifted by hand in MANUAL to ``position``, switched to ``mode``."""
    f = armed_flight(config, **kw)
    f.run(0.1, position=np.array(position, dtype=float))
    if mode != M.MANUAL:
        out = f.step(mode_switch=SW[mode])
        assert out.mode == mode
    return f


# ============================================================================ config
def test_config_validation_says_what_is_wrong():
    with pytest.raises(ParameterError, match="rc_timeout_s must be positive"):
        FlightModeConfig(rc_timeout_s=0.0)
    with pytest.raises(ParameterError, match="finite"):
        FlightModeConfig(camera_timeout_s=math.nan)
    with pytest.raises(ParameterError, match="battery_land_v"):
        FlightModeConfig(battery_low_v=10.0, battery_land_v=10.2)
    with pytest.raises(ParameterError, match="include 'manual'"):
        FlightModeConfig(switch_modes=("loiter", "land"))
    with pytest.raises(ParameterError, match="unknown flight mode"):
        FlightModeConfig(switch_modes=("manual", "acro"))
    with pytest.raises(ParameterError, match="cannot be on the mode switch"):
        FlightModeConfig(switch_modes=("manual", "disarmed"))
    with pytest.raises(ArgumentTypeError):
        FlightModeConfig(switch_modes="manual")
    with pytest.raises(ParameterError, match="no room inside a margin"):
        FlightModeConfig(geofence_min_m=(-0.1, -2, -0.5), geofence_max_m=(0.1, 2, 2.5))
    with pytest.raises(DimensionError):
        FlightModeConfig(geofence_min_m=(-2, -2))
    with pytest.raises(ParameterError, match="never touch down"):
        FlightModeConfig(geofence_min_m=(-2, -2, 0.0))
    with pytest.raises(ParameterError, match="takeoff_height_m"):
        FlightModeConfig(takeoff_height_m=2.4)  # above 2.5 m - 0.2 m margin
    with pytest.raises(ParameterError, match="log_capacity"):
        FlightModeConfig(log_capacity=0)
    with pytest.raises(ParameterError, match=">= 0"):
        FlightModeConfig(battery_debounce_s=-1.0)
    with pytest.raises(ArgumentTypeError):
        FlightModeMachine(config={"rc_timeout_s": 1.0})


def test_config_from_toml(tmp_path):
    path = tmp_path / "mission.toml"
    path.write_text(
        "[mission.flight_modes]\n"
        'switch_modes = ["manual", "altitude_hold", "loiter", "land"]\n'
        "rc_timeout_s = 0.3\n"
        "geofence_min_m = [-1.5, -1.5, -0.3]\n"
        "geofence_max_m = [1.5, 1.5, 2.0]\n"
    )
    cfg = load_flight_mode_config(path, table="mission.flight_modes")
    assert cfg.switch_modes == (M.MANUAL, M.ALTITUDE_HOLD, M.LOITER, M.LAND)
    assert cfg.rc_timeout_s == 0.3
    np.testing.assert_array_equal(cfg.setpoint_max, [1.3, 1.3, 1.8])
    path.write_text("[flight_modes]\nrc_timout_s = 0.3\n")
    with pytest.raises(ParameterError, match="unknown flight-mode key"):
        load_flight_mode_config(path)
    path.write_text("[flight_modes]\nland_rate_mps = -1\n")
    with pytest.raises(ParameterError, match=r"\[flight_modes\].*land_rate_mps"):
        load_flight_mode_config(path)
    with pytest.raises(ParameterError, match="no \\[other\\] table"):
        load_flight_mode_config(path, table="other")
    with pytest.raises(ParameterError, match="cannot read"):
        load_flight_mode_config(tmp_path / "missing.toml")


# ============================================================================ arming
def test_arming_needs_a_cycled_switch_and_the_rules():
    f = Flight()
    out = f.run(0.2)  # the arm switch on at power-up: no rising edge, stays disarmed
    assert out.mode == M.DISARMED and not out.motors_on and f.events() == []
    f.step(arm_switch=False)
    out = f.step(arm_switch=True)
    assert out.mode == M.MANUAL and out.mode_changed
    assert [e.code for e in out.events] == [E.ARMED, E.MODE_CHANGED]

    def refusal(**kw):
        g = Flight(**kw)
        g.step(arm_switch=False)
        out = g.step(arm_switch=True)
        assert out.mode == M.DISARMED
        (ev,) = out.events
        assert ev.code == E.ARM_REFUSED
        return ev.value

    assert refusal(mode_switch=SW[M.LOITER]) == 1.0
    assert refusal(battery_voltage=10.0) == 2.0
    assert refusal(position=np.array([0.0, 0.0, 0.5])) == 3.0
    assert refusal(mode_switch=SW[M.TAKEOFF], camera_fresh=False) == 4.0
    # a stale RC frame cannot arm, nor a corrupt switch position
    g = Flight()
    g.step(arm_switch=False)
    assert g.step(arm_switch=True, rc_fresh=False).mode == M.DISARMED
    assert g.step(arm_switch=True, rc_fresh=True, mode_switch=9).mode == M.DISARMED


def test_kill_switch_stops_the_motors_in_any_mode_even_a_failsafe_land():
    f = airborne(M.LOITER)
    f.run(3.0, battery_voltage=10.0)  # battery land
    assert f.outputs[-1].mode == M.LAND and f.outputs[-1].failsafes & FS_BATTERY_LAND
    out = f.step(arm_switch=False)
    assert out.mode == M.DISARMED and not out.motors_on and out.failsafes == 0
    assert out.events[0].code == E.DISARMED and out.events[0].value == 2.0


# ============================================================================ pilot modes
def test_switches_capture_the_setpoint_so_nothing_jumps():
    f = airborne(M.MANUAL, position=(0.5, -0.3, 1.2), yaw=0.4)
    out = f.outputs[-1]
    np.testing.assert_allclose(out.setpoint, [0.5, -0.3, 1.2, 0.4])
    assert not out.held.any()

    out = f.step(mode_switch=SW[M.ALTITUDE_HOLD])  # captures the altitude estimate
    assert out.mode == M.ALTITUDE_HOLD and out.mode_changed
    np.testing.assert_array_equal(out.held, [False, False, True, False])
    out = f.step(position=np.array([0.9, 0.1, 1.3]), yaw=0.6)
    assert not out.mode_changed
    # 000: altitude held, the rudder moves it around: x, y, psi follow the estimate
    np.testing.assert_allclose(out.setpoint, [0.9, 0.1, 1.2, 0.6])

    out = f.step(mode_switch=SW[M.LOITER])  # captures position and yaw at the switch
    assert out.mode == M.LOITER and out.mode_changed and out.held.all()
    np.testing.assert_allclose(out.setpoint, [0.9, 0.1, 1.3, 0.6])
    out = f.step(position=np.array([1.0, 0.2, 1.25]), yaw=-0.2)
    np.testing.assert_allclose(out.setpoint, [0.9, 0.1, 1.3, 0.6])

    far = np.array([-1.0, 1.0, 1.0, 0.0])
    out = f.step(mode_switch=SW[M.TRACKING], reference=far)  # 2.2 m away: refused
    assert out.mode == M.LOITER and out.events[0].code == E.MODE_REFUSED
    assert out.events[0].value == float(M.TRACKING)
    f.step(mode_switch=SW[M.LOITER])
    near = np.array([1.1, 0.1, 1.3, 3.5])
    out = f.step(mode_switch=SW[M.TRACKING], reference=near)
    assert out.mode == M.TRACKING and out.held.all()
    np.testing.assert_allclose(out.setpoint, [1.1, 0.1, 1.3, 3.5 - 2 * math.pi])  # psi wrapped
    out = f.step(reference=np.array([1.2, 0.2, 1.4, 0.1]))
    np.testing.assert_allclose(out.setpoint, [1.2, 0.2, 1.4, 0.1])

    out = f.step(mode_switch=SW[M.MANUAL])
    assert out.mode == M.MANUAL and not out.held.any()
    modes = [int(e.value) for e in f.events(E.MODE_CHANGED)]
    assert modes == [M.MANUAL, M.ALTITUDE_HOLD, M.LOITER, M.TRACKING, M.MANUAL]


AIRBORNE = (M.MANUAL, M.ALTITUDE_HOLD, M.LOITER, M.TRACKING, M.LAND)


@pytest.mark.parametrize(("a", "b"), [(a, b) for a in AIRBORNE for b in AIRBORNE if a != b])
def test_every_pilot_switch_between_airborne_modes(a, b):
    """Each pilot transition a -> b in the air: the mode, the flag, the capture of b."""
    ref = np.array([0.9, -0.1, 1.1, 0.2])  # within the tracking entry radius
    f = airborne(a, position=(0.8, -0.2, 1.0), reference=ref)
    f.run(0.2, position=np.array([0.85, -0.15, 1.05]), yaw=0.3)
    est = np.array([0.85, -0.15, 1.05, 0.3])
    out = f.step(mode_switch=SW[b])
    assert out.mode == b and out.mode_changed and not out.failsafes
    assert [e.code for e in out.events] == [E.MODE_CHANGED] and out.events[0].value == b
    want = {
        M.MANUAL: est,
        M.ALTITUDE_HOLD: est,
        M.LOITER: est,
        M.TRACKING: ref,
        M.LAND: est,  # the descent starts at the altitude estimate
    }[b]
    np.testing.assert_allclose(out.setpoint, want, atol=1e-12)
    np.testing.assert_array_equal(out.held, HELD_BY_MODE[b])
    moved = np.array([0.7, -0.3, 0.9])
    out = f.step(position=moved, yaw=-0.1)  # the estimate moves: what the mode keeps
    assert not out.mode_changed
    kept = {
        M.MANUAL: [*moved, -0.1],
        M.ALTITUDE_HOLD: [*moved[:2], 1.05, -0.1],
        M.LOITER: est,
        M.TRACKING: ref,
        M.LAND: [0.85, -0.15, 1.05 - 0.3 * DT, 0.3],
    }[b]
    np.testing.assert_allclose(out.setpoint, kept, atol=1e-12)


def test_state_is_not_mutated_and_a_replay_is_identical():
    f = airborne(M.LOITER)
    s0 = f.state
    copies = [np.array(a, copy=True) for a in (s0.capture, s0.log_code, s0.log_time)]
    inp = FlightInputs(
        f.t, True, SW[M.MANUAL], True, (1, 1, 1), (0, 0, 0), 0.0, True, 0.0, 11.0, (0, 0, 1, 0)
    )
    out1, s1 = f.machine.step(s0, inp)
    out2, s2 = f.machine.step(s0, inp)
    for a, b in zip(copies, (s0.capture, s0.log_code, s0.log_time), strict=True):
        np.testing.assert_array_equal(a, b)
    assert out1.mode == out2.mode == M.MANUAL
    np.testing.assert_array_equal(out1.setpoint, out2.setpoint)
    assert s1.log_count == s2.log_count == s0.log_count + 1


def test_takeoff_climbs_at_the_bounded_rate_then_loiters():
    cfg = FlightModeConfig()
    f = Flight(cfg, mode_switch=SW[M.TAKEOFF], position=np.array([0.3, 0.2, 0.02]), yaw=0.1)
    f.step(arm_switch=False)
    out = f.step(arm_switch=True)
    t0 = f.t - DT
    assert out.mode == M.TAKEOFF and out.held.all()
    np.testing.assert_allclose(out.setpoint, [0.3, 0.2, 0.02, 0.1])
    for _ in range(100):  # 1 s of climb; the estimate lags 5 cm behind
        out = f.step(position=np.array([0.31, 0.2, max(out.setpoint[2] - 0.05, 0.02)]))
        want = 0.02 + cfg.takeoff_rate_mps * (f.t - DT - t0)
        assert out.setpoint[2] == pytest.approx(want, abs=1e-12)
        np.testing.assert_allclose(out.setpoint[[0, 1, 3]], [0.3, 0.2, 0.1])
    # the setpoint stops at the height; completion needs the estimate within tolerance
    out = f.run(2.0, position=np.array([0.31, 0.2, 0.9]))
    assert out.mode == M.TAKEOFF and out.setpoint[2] == pytest.approx(cfg.takeoff_height_m)
    out = f.step(position=np.array([0.32, 0.2, 0.96]))
    assert out.mode == M.LOITER and out.mode_changed
    assert [e.code for e in out.events] == [E.TAKEOFF_COMPLETE, E.MODE_CHANGED]
    np.testing.assert_allclose(out.setpoint, [0.3, 0.2, 1.0, 0.1])  # carried: no jump
    # a take-off asked for in the air is refused
    g = airborne(M.LOITER)
    out = g.step(mode_switch=SW[M.TAKEOFF])
    assert out.mode == M.LOITER and out.events[0].code == E.MODE_REFUSED


def test_landing_descends_at_the_bounded_rate_and_disarms_at_touchdown():
    cfg = FlightModeConfig()
    f = airborne(M.LOITER, position=(0.4, 0.4, 1.0))
    out = f.step(mode_switch=SW[M.LAND])
    t0 = f.t - DT
    assert out.mode == M.LAND and out.held.all()
    for _ in range(500):  # 5 s: 1.3 m at 0.3 m/s down to the floor, then 0.67 s on it
        out = f.step(
            position=np.array([0.4, 0.4, max(out.setpoint[2], 0.1)]), velocity=(0, 0, -0.3)
        )
        want = max(1.0 - cfg.land_rate_mps * (f.t - DT - t0), cfg.setpoint_min[2])
        assert out.setpoint[2] == pytest.approx(want, abs=1e-12)
    assert out.setpoint[2] == pytest.approx(-0.3)  # the floor: fence z_min + margin
    # on the ground but still moving: no touchdown
    out = f.run(1.0, position=np.array([0.4, 0.4, 0.0]), velocity=(0, 0, -0.2))
    assert out.mode == M.LAND
    # still in the touchdown band for touchdown_time_s: motors off
    f.step(velocity=(0, 0, 0.01))
    t_band = f.t - DT
    out = f.run_until(lambda o: o.mode == M.DISARMED)
    ev = f.first(E.TOUCHDOWN)
    assert abs(ev.t - (t_band + cfg.touchdown_time_s)) <= ONE_STEP
    assert [e.code for e in out.events] == [E.TOUCHDOWN, E.DISARMED, E.MODE_CHANGED]
    assert not out.motors_on and out.failsafes == 0


# ============================================================================ RC loss
def test_rc_loss_or_camera_loss_during_takeoff():
    cfg = FlightModeConfig()
    f = Flight(cfg, mode_switch=SW[M.TAKEOFF], position=np.array([0.1, 0.1, 0.0]))
    f.step(arm_switch=False)
    f.step(arm_switch=True)
    out = f.run(0.6, camera_fresh=False, position=np.array([0.15, 0.1, 0.2]))
    assert out.mode == M.TAKEOFF  # climbing on, x, y released to the (neutral) sticks
    np.testing.assert_array_equal(out.held, [False, False, True, True])
    f.step(camera_fresh=True)
    t_last = f.t - DT
    out = f.run_until(
        lambda o: o.mode != M.TAKEOFF, rc_fresh=False, position=np.array([0.2, 0.1, 0.4])
    )
    assert (
        out.mode == M.LOITER and abs(f.first(E.RC_LOSS).t - t_last - cfg.rc_timeout_s) <= ONE_STEP
    )
    np.testing.assert_allclose(out.setpoint[:3], [0.2, 0.1, 0.4])


def test_a_corrupt_mode_channel_is_no_fresh_rc():
    cfg = FlightModeConfig()
    f = airborne(M.ALTITUDE_HOLD)
    t_last = f.t - DT
    out = f.run_until(lambda o: o.mode != M.ALTITUDE_HOLD, mode_switch=len(cfg.switch_modes))
    assert (
        out.mode == M.LOITER and abs(f.first(E.RC_LOSS).t - t_last - cfg.rc_timeout_s) <= ONE_STEP
    )


def test_rc_loss_loiters_then_lands_after_the_delay():
    cfg = FlightModeConfig()
    f = airborne(M.ALTITUDE_HOLD)
    t_last = f.t - DT
    out = f.run_until(
        lambda o: o.mode != M.ALTITUDE_HOLD,
        rc_fresh=False,
        position=np.array([0.6, -0.2, 1.1]),
        yaw=0.3,
    )
    ev = f.first(E.RC_LOSS)
    assert out.mode == M.LOITER and out.failsafes & FS_RC and not out.sticks_valid
    assert abs(ev.t - (t_last + cfg.rc_timeout_s)) <= ONE_STEP and ev.t - t_last > cfg.rc_timeout_s
    np.testing.assert_allclose(out.setpoint, [0.6, -0.2, 1.1, 0.3])  # loiter where it was
    out = f.run_until(lambda o: o.mode == M.LAND)
    land = f.first(E.RC_LOSS_LAND)
    assert abs(land.t - (ev.t + cfg.rc_land_delay_s)) <= ONE_STEP
    assert out.failsafes & FS_RC_LAND
    np.testing.assert_allclose(out.setpoint[[0, 1, 3]], [0.6, -0.2, 0.3])


def test_rc_regained_keeps_the_failsafe_until_the_pilot_moves_the_switch():
    cfg = FlightModeConfig()
    f = airborne(M.LOITER)
    f.run(1.0, rc_fresh=False)
    assert f.outputs[-1].mode == M.LOITER and f.outputs[-1].failsafes & FS_RC
    out = f.step(rc_fresh=True)  # same switch position: PX4 keeps the failsafe action
    assert out.events[0].code == E.RC_REGAINED and out.sticks_valid
    out = f.run(cfg.rc_land_delay_s + 1.0)  # RC back: the loiter does not turn into a land
    assert out.mode == M.LOITER and out.failsafes & FS_RC
    out = f.step(mode_switch=SW[M.ALTITUDE_HOLD])
    assert out.mode == M.ALTITUDE_HOLD and out.failsafes == 0
    assert out.events[0].code == E.FAILSAFE_CLEARED and out.events[0].value == FS_RC

    # in the land stage too: RC back, still landing, until the switch moves
    g = airborne(M.LOITER)
    g.run(cfg.rc_timeout_s + cfg.rc_land_delay_s + 0.2, rc_fresh=False)
    assert g.outputs[-1].mode == M.LAND
    out = g.run(1.0, rc_fresh=True)
    assert out.mode == M.LAND and out.failsafes & FS_RC_LAND
    out = g.step(mode_switch=SW[M.MANUAL])
    assert out.mode == M.MANUAL and out.events[0].value == FS_RC | FS_RC_LAND


def test_a_switch_moved_during_the_outage_takes_over_at_the_first_frame():
    f = airborne(M.LOITER)
    f.run(1.0, rc_fresh=False, mode_switch=SW[M.ALTITUDE_HOLD])  # moved while no frames
    assert f.outputs[-1].mode == M.LOITER
    out = f.step(rc_fresh=True)
    assert out.mode == M.ALTITUDE_HOLD
    assert [e.code for e in out.events] == [E.RC_REGAINED, E.FAILSAFE_CLEARED, E.MODE_CHANGED]


# ============================================================================ camera loss
def test_camera_loss_falls_back_to_altitude_hold_and_reports_the_drift():
    cfg = FlightModeConfig()
    f = airborne(M.LOITER, position=(0.5, 0.5, 1.0))
    t_last = f.t - DT
    out = f.run_until(lambda o: o.mode != M.LOITER, camera_fresh=False)
    ev = f.first(E.CAMERA_LOSS)
    assert abs(ev.t - (t_last + cfg.camera_timeout_s)) <= ONE_STEP
    assert out.mode == M.ALTITUDE_HOLD and out.failsafes & FS_CAMERA
    np.testing.assert_array_equal(out.held, [False, False, True, False])
    assert out.setpoint[2] == pytest.approx(1.0)
    var0 = f.inputs["position_variance"]
    for k in range(1, 50):  # the filter's covariance grows while it dead-reckons
        var = var0 + 0.002 * k
        out = f.step(position_variance=var, position=np.array([0.5 + 0.001 * k, 0.5, 1.0]))
        assert out.position_drift_m == pytest.approx(math.sqrt(var - var0), rel=1e-12)
        assert out.setpoint[0] == pytest.approx(0.5 + 0.001 * k)  # x not held: the estimate
    # the sample's update shrinks the covariance; the event keeps the last drift
    out = f.step(camera_fresh=True, position=np.array([0.6, 0.5, 1.0]), position_variance=var0)
    assert out.mode == M.LOITER and out.mode_changed and out.position_drift_m == 0.0
    regained = f.first(E.CAMERA_REGAINED)
    assert regained.value == pytest.approx(math.sqrt(0.002 * 49), rel=1e-9)
    np.testing.assert_allclose(out.setpoint[:3], [0.6, 0.5, 1.0])  # a fresh capture


def test_camera_loss_in_manual_is_an_event_and_in_landing_releases_x_y():
    f = airborne(M.MANUAL)
    out = f.run(1.0, camera_fresh=False)
    assert out.mode == M.MANUAL and f.events(E.CAMERA_LOSS)
    g = airborne(M.LOITER, position=(0.2, 0.2, 1.0))
    g.step(mode_switch=SW[M.LAND])
    out = g.run(1.0, camera_fresh=False, position=np.array([0.3, 0.25, 0.8]))
    assert out.mode == M.LAND
    np.testing.assert_array_equal(out.held, [False, False, True, True])
    out = g.step(camera_fresh=True)
    assert out.mode == M.LAND and out.mode_changed and out.held.all()
    np.testing.assert_allclose(out.setpoint[:2], [0.3, 0.25])  # re-held where it is now


# ============================================================================ battery
def test_battery_sag_warns_then_lands_latched():
    cfg = FlightModeConfig()
    f = airborne(M.LOITER)
    out = f.run(
        cfg.battery_debounce_s - 0.1, battery_voltage=10.4
    )  # a dip shorter than the debounce
    out = f.step(battery_voltage=11.0)
    assert not f.events(E.BATTERY_LOW)
    f.step(battery_voltage=10.4)
    t_low = f.t - DT
    f.run_until(lambda o: o.failsafes & FS_BATTERY_LOW)
    assert abs(f.first(E.BATTERY_LOW).t - (t_low + cfg.battery_debounce_s)) <= ONE_STEP
    assert f.outputs[-1].mode == M.LOITER  # a warning only
    f.step(battery_voltage=10.1)
    t_land = f.t - DT
    out = f.run_until(lambda o: o.mode == M.LAND)
    ev = f.first(E.BATTERY_LAND)
    assert abs(ev.t - (t_land + cfg.battery_debounce_s)) <= ONE_STEP and ev.value == 10.1
    # the voltage recovers when the load drops: the land stays; the pilot cannot leave it
    out = f.run(1.0, battery_voltage=10.8)
    assert out.mode == M.LAND
    for pos in (SW[M.MANUAL], SW[M.LOITER], SW[M.ALTITUDE_HOLD]):
        out = f.step(mode_switch=pos)
        assert out.mode == M.LAND and out.failsafes & FS_BATTERY_LAND
    assert not f.events(E.FAILSAFE_CLEARED)


# ============================================================================ geofence
def test_geofence_breach_loiters_at_the_boundary_then_lands():
    cfg = FlightModeConfig()
    f = airborne(M.MANUAL, position=(1.5, 0.0, 1.0))
    out = f.step(position=np.array([2.1, 0.3, 2.7]))  # out through the x wall and the ceiling
    assert out.mode == M.LOITER and out.failsafes & FS_GEOFENCE
    ev = out.events[0]
    assert ev.code == E.GEOFENCE_BREACH and ev.value == pytest.approx(math.hypot(0.1, 0.2))
    np.testing.assert_allclose(out.setpoint[:3], [1.8, 0.3, 2.3])  # clamped inside the margin
    t_breach = ev.t
    # outside, the pilot cannot take over
    out = f.step(mode_switch=SW[M.ALTITUDE_HOLD])
    assert out.mode == M.LOITER and not out.events
    out = f.run(1.0, position=np.array([1.8, 0.3, 2.3]))
    assert f.events(E.GEOFENCE_RETURN)
    out = f.run_until(lambda o: o.mode == M.LAND)
    assert abs(f.first(E.GEOFENCE_LAND).t - (t_breach + cfg.geofence_land_delay_s)) <= ONE_STEP
    # pushed out again while landing: no takeover from outside, in the land stage either
    out = f.step(position=np.array([2.05, 0.3, 1.5]), mode_switch=SW[M.LOITER])
    assert out.mode == M.LAND and not f.events(E.FAILSAFE_CLEARED)
    f.step(position=np.array([1.8, 0.3, 1.5]))
    # back inside, a switch move takes over from the geofence land
    out = f.step(mode_switch=SW[M.MANUAL])
    assert out.mode == M.MANUAL and out.failsafes == 0
    assert out.events[0].value == FS_GEOFENCE | FS_GEOFENCE_LAND


def test_every_setpoint_is_clamped_into_the_fence():
    f = airborne(M.LOITER, position=(1.7, 1.7, 2.2))
    out = f.step(mode_switch=SW[M.TRACKING], reference=np.array([1.9, 1.7, 2.2, 0.0]))
    assert out.mode == M.TRACKING
    np.testing.assert_allclose(out.setpoint[:3], [1.8, 1.7, 2.2])
    out = f.step(reference=np.array([5.0, -5.0, 9.0, 0.0]))
    np.testing.assert_allclose(out.setpoint[:3], [1.8, -1.8, 2.3])


# ============================================================================ priorities
def test_priorities_battery_land_beats_rc_loiter():
    f = airborne(M.LOITER)
    f.run(1.0, battery_voltage=10.0)
    out = f.run(1.5, rc_fresh=False)  # RC loss and battery land at once
    assert out.failsafes & FS_RC and out.failsafes & FS_BATTERY_LAND
    assert out.mode == M.LAND


def test_priorities_rc_loiter_needs_position_else_lands():
    f = airborne(M.LOITER)
    out = f.run(1.0, camera_fresh=False)
    assert out.mode == M.ALTITUDE_HOLD  # camera fallback beats the pilot's loiter
    out = f.run(1.0, rc_fresh=False)  # RC loss: a loiter cannot run without position
    assert out.mode == M.LAND and out.failsafes & FS_RC_LAND
    assert f.first(E.POSITION_LOSS_LAND).value == FS_RC_LAND
    assert not out.held[0] and not out.held[1] and not out.sticks_valid
    out = f.run(1.0, camera_fresh=True)  # the camera is back: the land stays (latched)
    assert out.mode == M.LAND


def test_priorities_pilot_land_is_kept_under_a_loiter_failsafe():
    f = airborne(M.LOITER)
    f.step(mode_switch=SW[M.LAND])
    out = f.run(1.0, rc_fresh=False)
    assert out.mode == M.LAND and out.failsafes & FS_RC and not out.failsafes & FS_LAND


def test_priorities_rc_loss_and_geofence_need_both_releases():
    f = airborne(M.MANUAL, position=(1.5, 0.0, 1.0))
    f.step(position=np.array([2.2, 0.0, 1.0]))
    f.run(1.0, rc_fresh=False)
    out = f.outputs[-1]
    assert out.mode == M.LOITER and out.failsafes & FS_RC and out.failsafes & FS_GEOFENCE
    out = f.step(rc_fresh=True, mode_switch=SW[M.ALTITUDE_HOLD])  # still outside
    assert out.mode == M.LOITER and out.failsafes & FS_GEOFENCE and not out.failsafes & FS_RC
    f.step(position=np.array([1.7, 0.0, 1.0]))
    out = f.step(mode_switch=SW[M.MANUAL])
    assert out.mode == M.MANUAL and out.failsafes == 0


# ============================================================================ log
def test_the_log_is_a_ring_of_the_newest_events():
    cfg = FlightModeConfig(log_capacity=4)
    f = airborne(M.MANUAL, config=cfg)
    for pos in (1, 2, 0, 1, 2):
        f.step(mode_switch=pos)
    log = flight_log(f.state)
    assert len(log) == 4 and f.state.log_count == 2 + 5
    assert [int(e.value) for e in log] == [M.LOITER, M.MANUAL, M.ALTITUDE_HOLD, M.LOITER]
    assert [e.t for e in log] == sorted(e.t for e in log)
    assert log[-1].name == "MODE_CHANGED"


# ============================================================================ mission
def follow(f: Flight, out, tau: float = 0.3) -> np.ndarray:
    """A synthetic vehicle: held axes follow the setpoint with a first-order lag."""
    p = np.array(f.inputs["position"], dtype=float)
    for i in range(3):
        if out.held[i] and out.motors_on:
            p[i] += (out.setpoint[i] - p[i]) * DT / tau
    return p


def test_scripted_mission_of_issue_15():
    """Take-off in manual, altitude hold, loiter, tracking a square, a camera dropout,
    an RC loss -> loiter -> land -> touchdown (the eagle-mission script, synthetic)."""
    cfg = FlightModeConfig()
    f = armed_flight(cfg)
    out = f.outputs[-1]
    for _ in range(200):  # the pilot climbs by hand in MANUAL at 0.5 m/s
        out = f.step(position=f.inputs["position"] + [0, 0, 0.005], velocity=(0, 0, 0.5))
    out = f.step(mode_switch=SW[M.ALTITUDE_HOLD], velocity=(0, 0, 0))
    assert out.mode == M.ALTITUDE_HOLD and out.setpoint[2] == pytest.approx(1.0, abs=0.01)
    out = f.run(1.0)
    out = f.step(mode_switch=SW[M.LOITER])
    loiter_at = out.setpoint.copy()

    def square(t):  # a 1 m square at 1.2 m, corners (0,0) -> (1,0) -> (1,1) -> (0,1)
        s = (t % 8.0) / 2.0
        side, u = int(s), s - int(s)
        pts = [(0, 0), (1, 0), (1, 1), (0, 1), (0, 0)]
        a, b = np.array(pts[side]), np.array(pts[side + 1])
        xy = a + u * (b - a)
        return np.array([xy[0], xy[1], 1.0, 0.0])

    for _ in range(100):
        out = f.step(position=follow(f, out))
    np.testing.assert_allclose(out.setpoint, loiter_at)
    t_track = f.t
    out = f.step(mode_switch=SW[M.TRACKING], reference=square(0.0))
    assert out.mode == M.TRACKING
    for _ in range(600):
        out = f.step(position=follow(f, out), reference=square(f.t - t_track))
    assert out.mode == M.TRACKING
    var0 = f.inputs["position_variance"]
    for k in range(100):  # camera dropout of 1 s: altitude hold, then tracking again
        out = f.step(
            camera_fresh=False,
            position=follow(f, out),
            reference=square(f.t - t_track),
            position_variance=var0 + 1e-4 * k,  # the filter's P_xx + P_yy grows, m²
        )
    t_loss = f.first(E.CAMERA_LOSS).t
    drift = math.sqrt(1e-4 * 99 - 1e-4 * round((t_loss - (f.t - 100 * DT)) / DT))
    assert out.mode == M.ALTITUDE_HOLD and out.position_drift_m == pytest.approx(drift)
    out = f.step(camera_fresh=True, reference=square(f.t - t_track), position_variance=var0)
    assert out.mode == M.TRACKING and out.position_drift_m == 0.0
    assert f.first(E.CAMERA_REGAINED).value == pytest.approx(drift)  # the last drift
    for _ in range(int((cfg.rc_timeout_s + cfg.rc_land_delay_s) / DT) + 10):
        out = f.step(rc_fresh=False, position=follow(f, out), reference=square(f.t - t_track))
    assert out.mode == M.LAND
    vz_prev = f.inputs["position"][2]
    while out.motors_on:
        assert f.t < 60.0
        p = follow(f, out)
        out = f.step(position=p, velocity=(0, 0, (p[2] - vz_prev) / DT))
        vz_prev = p[2]
    names = [e.name for e in f.events() if e.code != E.MODE_CHANGED]
    assert names == [
        "ARMED",
        "CAMERA_LOSS",
        "CAMERA_REGAINED",
        "RC_LOSS",
        "RC_LOSS_LAND",
        "TOUCHDOWN",
        "DISARMED",
    ]
    timeline = [M(int(e.value)) for e in f.events(E.MODE_CHANGED)]
    assert timeline == [
        M.MANUAL,
        M.ALTITUDE_HOLD,
        M.LOITER,
        M.TRACKING,
        M.ALTITUDE_HOLD,
        M.TRACKING,
        M.LOITER,
        M.LAND,
        M.DISARMED,
    ]
    assert flight_log(f.state) == tuple(f.events())


# ============================================================================ property
HELD_BY_MODE = {  # the module docstring's table: (x, y, z, psi) held
    M.DISARMED: np.array([False, False, False, False]),
    M.MANUAL: np.array([False, False, False, False]),
    M.ALTITUDE_HOLD: np.array([False, False, True, False]),
    M.LOITER: np.array([True, True, True, True]),
    M.TRACKING: np.array([True, True, True, True]),
    M.TAKEOFF: np.array([True, True, True, True]),
    M.LAND: np.array([True, True, True, True]),
}
PROP_DT = 0.05  # s; a coarse law period so that the timeouts pass in a few steps
_step = st.tuples(
    st.sampled_from([True] * 4 + [False]),  # a fresh RC frame this step (mostly)
    st.integers(-1, 6),  # switch position (-1 and 6 are corrupt frames)
    st.sampled_from([True] * 24 + [False]),  # arm switch (mostly on; off = kill)
    st.sampled_from([True] * 3 + [False]),  # a fresh camera sample this step
    st.sampled_from([11.5] * 16 + [10.4, 10.1]),  # battery, V (rarely sagging)
    st.tuples(*[st.floats(-1.2, 1.2)] * 3),  # position change over the block, m
    st.integers(0, 30),  # the block lasts that many more steps
)


@settings(
    derandomize=True, max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(st.lists(_step, min_size=5, max_size=30))
def test_random_inputs_keep_the_invariants(blocks):
    """Random RC, switch, arm, camera and battery sequences on a random walk (in and out
    of the fence): the mode is always defined, every setpoint inside the fence, and a
    failsafe land is left only by the stated rules."""
    cfg = FlightModeConfig(rc_land_delay_s=1.0, geofence_land_delay_s=1.0, battery_debounce_s=0.2)
    machine = FlightModeMachine(cfg)
    s = machine.init()
    lo, hi = cfg.geofence_min_m, cfg.geofence_max_m
    p = np.zeros(3)
    prev = None
    prev_pos = -1
    k = 0
    # arm in MANUAL on the ground first (the arm switch cycled), then the random script
    arming = [(True, 0, False, True, 11.5, (0, 0, 0), 0), (True, 0, True, True, 11.5, (0, 0, 0), 0)]
    script = arming + blocks
    for rc, sw, arm, cam, volts, dp, repeat in script:
        n = repeat + 1
        for _ in range(n):
            p = np.clip(p + np.array(dp) / n, [-3, -3, 0], [3, 3, 3.5])
            vz = dp[2] / (n * PROP_DT)
            inp = FlightInputs(
                k * PROP_DT,
                rc,
                sw,
                arm,
                p,
                (0, 0, vz),
                0.0,
                cam,
                1e-3 * k,
                volts,
                (p[0] + 0.1, p[1], p[2], 0.5 * k),
            )
            out, s = machine.step(s, inp)
            k += 1
            assert out.mode in set(FlightMode) and s.mode == int(out.mode)
            assert np.all(out.setpoint[:3] >= cfg.setpoint_min - 1e-12)
            assert np.all(out.setpoint[:3] <= cfg.setpoint_max + 1e-12)
            assert -math.pi <= out.setpoint[3] < math.pi
            assert out.motors_on == (out.mode != M.DISARMED)
            assert all(e.t == inp.t for e in out.events)
            want = HELD_BY_MODE[out.mode].copy()
            if out.failsafes & FS_CAMERA:
                want[:2] = False
            np.testing.assert_array_equal(out.held, want)
            if prev is not None:
                changed = out.mode != prev.mode or not np.array_equal(out.held, prev.held)
                assert out.mode_changed == changed
            valid = rc and 0 <= sw < len(cfg.switch_modes)
            moved = valid and sw != prev_pos
            if prev is not None and prev.mode == M.LAND and prev.failsafes & FS_LAND:
                # the only legal ways out of a failsafe land (module docstring)
                inside = bool(np.all((p >= lo) & (p <= hi)))
                legal = moved and not prev.failsafes & FS_BATTERY_LAND
                if prev.failsafes & (FS_GEOFENCE | FS_GEOFENCE_LAND):
                    legal = legal and inside
                if not legal:
                    assert out.mode in (M.LAND, M.DISARMED), (prev, out)
            if out.mode == M.DISARMED and prev is not None and prev.mode != M.DISARMED:
                codes = [e.code for e in out.events]
                assert (valid and not arm) or E.TOUCHDOWN in codes
            if valid:
                prev_pos = sw
            prev = out
