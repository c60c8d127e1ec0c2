"""eagle-mission (reference 000 section X, issue 15): the flight-mode machine driving the
auto-pilot through a scripted mission, and the parts it wires (PilotScript,
SensorOutage, GroundContact, EagleOnFloor, FlightStack).

The default suite has the fast checks (configuration errors, the pilot script, the
parts against closed forms, the composition stepping a few samples with bumpless
switches); the whole mission is one ``slow`` test.
"""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from rotorlab.errors import DimensionError, ParameterError
from rotorlab.laws import (
    FLIGHT_RECORD,
    PILOT_SIGNALS,
    FlightMode,
    FlightModeConfig,
    FlightModeMachine,
    FlightStack,
)
from rotorlab.models import EagleOnFloor, EagleWithIMU
from rotorlab.scenarios import eagle_mission as EM
from rotorlab.sim import GroundContact, KeyframeProfile, PilotScript, Sensor, SensorOutage

DT = 0.005


def _profile() -> KeyframeProfile:
    return KeyframeProfile(
        ("x_ref", "y_ref", "z_ref", "psi_ref"),
        tuple(((0.0, v, "step"),) for v in (0.1, 0.2, 1.0, 0.0)),
        (1.0, 1.0, 1.0, 1.0),
    )


def _script(**kw):
    base = dict(
        switch=[(0.0, 4), (1.0, 1)],
        arm=[(0.0, False), (0.1, True)],
        dt_law=DT,
        rc_period_s=0.02,
        rc_loss=[(0.5, 0.7)],
        sticks=(0.0, 0.0, 0.0, 0.55),
        battery_v=11.1,
        positions=6,
    )
    base.update(kw)
    return PilotScript(_profile(), **base)


# ---------------------------------------------------------------- configuration
def test_the_data_file_loads_and_a_missing_table_or_bad_key_is_refused(tmp_path):
    cfg = EM.load_config()
    assert cfg["run"]["dt_law"] == 0.005  # eagle-hover's table kept
    assert cfg["log"]["duration"] == 10.0  # the mission's override
    bad = tmp_path / "m.toml"
    bad.write_text("[mission]\nduration = 1.0\n", encoding="utf-8")
    with pytest.raises(ParameterError, match="missing table"):
        EM.load_config(bad)
    bad.write_text("[mission\n", encoding="utf-8")
    with pytest.raises(ParameterError, match="not valid TOML"):
        EM.load_config(bad)
    # errors come before the slow part of the setup (the hover log)
    c = EM.load_config()
    c["flight_modes"] = {**c["flight_modes"], "bogus_s": 1.0}
    with pytest.raises(ParameterError, match="bogus_s"):
        EM.setup(c)
    c = EM.load_config()
    c["mission"] = {**c["mission"], "duration": 10.0}
    with pytest.raises(ParameterError, match="square ends"):
        EM.setup(c)
    c = EM.load_config()
    c["mission"] = {**c["mission"], "start": [0.0, 0.0, 1.0]}
    with pytest.raises(ParameterError, match="on the floor"):
        EM.setup(c)
    c = EM.load_config()
    c["pilot"] = {**c["pilot"], "switch": [[0.0, 4], [3.0, 9]]}
    with pytest.raises(ParameterError, match="beyond the switch"):
        EM.setup(c)


def test_the_square_passes_its_corners_at_the_leg_times():
    cfg = EM.load_config()
    path = EM.square_path(cfg)
    t0, leg = cfg["path"]["start"], cfg["path"]["leg_s"]
    corners = np.asarray(cfg["path"]["corners"], dtype=float)
    corners[:, 3] = np.radians(corners[:, 3])
    np.testing.assert_allclose(path(0.0), corners[0], atol=1e-12)
    np.testing.assert_allclose(path(t0 - 1.0), corners[0], atol=1e-12)
    for i in range(len(corners)):
        np.testing.assert_allclose(path(t0 + i * leg), corners[i], atol=1e-12)
    # half-way along the first leg: the mean of its corners (a ramp)
    np.testing.assert_allclose(path(t0 + leg / 2), corners[:2].mean(axis=0), atol=1e-12)
    assert EM.path_end(cfg) == t0 + leg * (len(corners) - 1)


# ---------------------------------------------------------------- the pilot script
def test_the_pilot_script_sends_frames_at_its_rate_except_in_the_loss_window():
    p = _script()
    ks = np.arange(200)
    frames = np.array([p(k * DT)[4] for k in ks])
    # a frame every 4 law steps (50 Hz at 200 Hz), none in [0.5, 0.7) s
    expect = np.array([(k % 4 == 0) and not (0.5 <= k * DT < 0.7) for k in ks], dtype=float)
    np.testing.assert_array_equal(frames, expect)
    r = p(0.05)
    assert r.shape == (len(PILOT_SIGNALS),) == (12,)
    np.testing.assert_allclose(r[0:4], [0.1, 0.2, 1.0, 0.0])
    assert r[5] == 4 and r[6] == 0.0 and r[11] == 11.1 and r[10] == 0.55
    assert p(0.1)[6] == 1.0 and p(1.0)[5] == 1 and p(0.999)[5] == 4
    assert p.step(None, 0.2, np.zeros(17))[0][4] == 1.0


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"switch": [(0.5, 4)]}, "start at t = 0"),
        ({"switch": [(0.0, 4), (0.0, 1)]}, "increase"),
        ({"switch": [(0.0, 6)]}, "beyond the switch"),
        ({"switch": [(0.0, 1.5)]}, "int"),
        ({"arm": [(0.0, 1)]}, "true or false"),
        ({"rc_period_s": 0.012}, "whole multiple"),
        ({"rc_loss": [(0.5, 0.4)]}, "start < end"),
        ({"rc_loss": [(0.5, 0.7), (0.6, 0.8)]}, "disjoint"),
        ({"sticks": (0.0, 0.0)}, "4 finite"),
        ({"battery_v": -1.0}, "positive"),
        ({"dt_law": 0.0}, "positive"),
    ],
)
def test_the_pilot_script_refuses_a_bad_script(kw, match):
    with pytest.raises((ParameterError, DimensionError), match=match):
        _script(**kw)


# ---------------------------------------------------------------- parts
def test_a_sensor_outage_is_nan_inside_its_window_and_the_sensor_elsewhere():
    s = Sensor(("x",), dt=0.01, noise_variance=1e-2, hold=False)
    o = SensorOutage(s, [(0.05, 0.08)])
    assert o.outputs == ("x",) and o.dt == 0.01 and o.hold is False and o.needs_rng
    a, b = s.init(np.random.default_rng(1), ()), o.init(np.random.default_rng(1), ())
    for k in range(12):
        t = 0.01 * k
        ya, a = s.measure(a, t, np.array([1.0]))
        yb, b = o.measure(b, t, np.array([1.0]))
        if 0.05 <= t < 0.08:
            assert np.isnan(yb[0])
        else:  # the same draws as without the outage (the stream is not shifted)
            assert yb[0] == ya[0]
    with pytest.raises(ParameterError, match="hold=False"):
        SensorOutage(Sensor(("x",)), [(0.0, 1.0)])
    with pytest.raises(ParameterError, match="disjoint"):
        SensorOutage(s, [(0.0, 1.0), (0.5, 2.0)])


def test_the_floor_reaction_is_the_closed_form_spring_damper():
    m, w, z = 1.2, 30.0, 0.7
    floor = GroundContact(m, natural_frequency=w, damping_ratio=z, friction_rate=4.0, floor_z=0.1)
    x = np.zeros(17)
    x[6] = 1.0
    x[2] = 0.1 - 9.81 / w**2  # the static deflection carries the weight
    np.testing.assert_allclose(floor.force(x), [0.0, 0.0, m * 9.81], rtol=1e-12)
    x[3], x[5] = 0.5, -0.2  # sliding and sinking: friction and damping
    f = floor.force(x)
    assert f[0] == pytest.approx(-m * 4.0 * 0.5)
    assert f[2] == pytest.approx(m * (9.81 + 2 * z * w * 0.2))
    x[5] = 5.0  # leaving fast: the floor does not pull
    assert floor.force(x)[2] == 0.0
    x[2] = 0.2  # above the floor: nothing
    np.testing.assert_array_equal(floor.force(x), 0.0)
    with pytest.raises(ParameterError, match="omega dt"):
        GroundContact(m, natural_frequency=200.0, dt_max=0.005)


def test_on_the_floor_the_accelerometer_reads_plus_g_and_in_flight_as_before():
    model = EagleWithIMU()
    floor = GroundContact(model.params.m, floor_z=0.1)
    onf = EagleOnFloor(floor, model.params)
    x = np.zeros(17)
    x[6] = 1.0
    x[2] = 0.1 - model.params.g / floor.natural_frequency**2
    y = onf.h(x, np.zeros(4))
    # at rest, motors off: an ideal accelerometer reads (0, 0, +g) (free fall would be 0)
    np.testing.assert_allclose(y[10:13], [0.0, 0.0, model.params.g], atol=1e-9)
    np.testing.assert_allclose(model.h(x, np.zeros(4))[10:13], 0.0, atol=1e-12)
    x[2] = 1.0  # in flight the two models agree
    np.testing.assert_array_equal(onf.h(x, np.full(4, 0.5)), model.h(x, np.full(4, 0.5)))


# ---------------------------------------------------------------- the composition
@pytest.fixture(scope="module")
def stack_parts():
    """eagle-hover's auto-pilot without its hover log: the covariances from the sensors'
    own variances (the composition's mechanics need no identified values)."""
    from rotorlab.design import AxisWeights, navigation_lqi
    from rotorlab.scenarios import eagle as attitude_scenario
    from rotorlab.scenarios import eagle_hover as H

    cfg = EM.load_config()
    att = attitude_scenario.setup(dt=DT)
    model = EagleWithIMU()
    op = H.hover_trim(model, cfg["run"]["start"])
    b, tau = model.throttle_response()
    c = cfg["navigation"]

    def w(p):
        return AxisWeights(
            *(
                float(c[f"{p}_{k}"])
                for k in ("position", "velocity", "acceleration", "integral", "input")
            )
        )

    design = navigation_lqi(
        DT,
        horizontal=w("h"),
        vertical=w("v"),
        attitude_lag=float(c["attitude_lag"]),
        throttle_gain=b,
        throttle_lag=tau,
    )
    rv = np.diag([4e-4, 4e-4, 1e-4] + [0.05] * 6)
    noise = SimpleNamespace(Rv=rv, accel_variance=np.full(3, 1e-5))
    hs = H.HoverSetup(cfg, att, model, op, design, noise, None)  # type: ignore[arg-type]
    ap = hs.law("median_gate")
    modes = FlightModeConfig.from_table(cfg["flight_modes"])
    return hs, ap, modes


def _y(model, x):
    y = model.h(x, np.full(4, 0.5))
    keep = [0, 1, 17, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16]
    return y[keep]


def test_the_stack_arms_switches_bumplessly_and_records_its_modes(stack_parts):
    hs, ap, modes = stack_parts
    x0 = np.zeros(ap.navigation.nstates)
    x0[2] = 0.1
    stack = FlightStack(
        dataclasses.replace(ap, nav_x0=x0), FlightModeMachine(modes), u_off=np.zeros(4)
    )
    assert stack.nin == 17 and stack.nref == 12 and stack.nout == 4
    assert stack.estimate_names[-len(FLIGHT_RECORD) :] == FLIGHT_RECORD
    floor = GroundContact(hs.model.params.m, floor_z=0.1)
    plant = EagleOnFloor(floor, hs.model.params)
    x = np.array(hs.trim.x)
    x[0:3] = (0.0, 0.0, 0.1)
    y = _y(plant, x)  # the vehicle still on the floor (constant measurement)
    c0 = hs.throttle0
    ref = np.array([0.25, 0.0, 0.1, 0.0])  # TRACKING's reference, inside the 0.3 m entry radius

    def r(switch, arm):
        return np.concatenate([ref, [1.0, switch, arm], [0.0, 0.0, 0.0, c0], [11.1]])

    # positions: 0 manual, 1 altitude hold, 2 loiter, 3 tracking
    script = [(0, 0)] + [(0, 1)] * 3 + [(1, 1)] * 3 + [(2, 1)] * 3 + [(3, 1)] * 3
    s = stack.init()
    us, cmds, outs = [], [], []
    for sw, arm in script:
        u, s, out = stack.step_output(s, y, r(sw, arm))
        us.append(u)
        cmds.append(s.autopilot.controller.command)  # (roll, pitch, yaw_rate, throttle)
        outs.append(out)
        if len(outs) == 10:
            before = s  # the state before the loiter -> tracking switch
    modes_seen = [o.mode for o in outs]
    assert modes_seen[0] == FlightMode.DISARMED and modes_seen[1] == FlightMode.MANUAL
    assert modes_seen[4] == FlightMode.ALTITUDE_HOLD and modes_seen[7] == FlightMode.LOITER
    assert modes_seen[10] == FlightMode.TRACKING
    assert outs[10].mode_changed and np.allclose(outs[10].setpoint[:3], ref[:3])
    np.testing.assert_array_equal(us[0], 0.0)  # disarmed: motors off
    du = np.max(np.abs(np.diff(np.array(us), axis=0)), axis=1)
    dc = np.max(np.abs(np.diff(np.array(cmds), axis=0)), axis=1)
    # at the three switches (steps 4, 7, 10) neither the motor commands nor the
    # navigation command (the attitude loop's reference) jump
    assert np.all(du[[3, 6, 9]] < 1e-3), du
    assert np.all(dc[[3, 6, 9]] < 1e-3), dc
    # the record carries the previous step's output
    rec = stack.estimate_of(s)[-len(FLIGHT_RECORD) :]
    assert rec[FLIGHT_RECORD.index("mode")] == FlightMode.TRACKING
    assert rec[FLIGHT_RECORD.index("held")] == 15
    # without the stack's transfer the loiter -> tracking switch (the setpoint jumps by
    # 0.25 m while x stays held) would tilt the reference at once
    nav, s_ap = stack.autopilot.navigate(before.autopilot, y)
    inputs = stack._inputs(10 * DT, y, r(3, 1), nav, s_ap.navigation.P)
    out, _ = stack.modes.step(before.modes, inputs)
    assert out.mode == FlightMode.TRACKING
    raw = stack.autopilot.controller.command(s_ap.controller, nav.estimate, out.setpoint, out.held)
    assert np.max(np.abs(raw - cmds[9])) > 0.02  # rad: 100 times the bound above


def test_the_stack_refuses_bad_parts_and_signals(stack_parts):
    _, ap, modes = stack_parts
    with pytest.raises(TypeError):
        FlightStack(object(), FlightModeMachine(modes))  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        FlightStack(ap, object())  # type: ignore[arg-type]
    with pytest.raises(DimensionError, match="u_off"):
        FlightStack(ap, FlightModeMachine(modes), u_off=np.zeros(3))
    stack = FlightStack(ap, FlightModeMachine(modes))
    s = stack.init()
    with pytest.raises(DimensionError, match="pilot signals"):
        stack.step(s, np.zeros(17), np.zeros(4))
    with pytest.raises(DimensionError, match="17 channels"):
        stack.step(s, np.zeros(10), np.zeros(12))
    bad = np.zeros(12)
    bad[4] = np.nan
    with pytest.raises(ParameterError, match="finite"):
        stack.step(s, np.zeros(17), bad)


def test_eagle_mission_is_listed_and_says_why_it_has_no_campaign_or_c():
    from rotorlab.errors import CapabilityError
    from rotorlab.scenarios import get_scenario

    sc = get_scenario("eagle-mission")
    with pytest.raises(CapabilityError, match="compiled"):
        sc.campaign()
    with pytest.raises(CapabilityError, match="C emitter"):
        sc.flight_law()


# ---------------------------------------------------------------- the mission
@pytest.mark.slow
def test_the_mission_handles_every_scripted_event(tmp_path):
    S = EM.setup()
    rep = EM.eagle_mission(S, outdir=tmp_path, plots=True)
    ck = rep["checklist"]
    missed = [i["expected"] for i in ck["items"] if not i["handled"]]
    assert ck["all_handled"], (missed, ck["unexpected"])
    assert rep["outcome"] == "completed"
    assert rep["touchdown_t_s"] is not None
    g = rep["goals"]
    assert g["every_event_handled"] and g["bumpless"]
    # a switch that only holds or captures axes moves the motors by less than the median
    # step-to-step change times 20 (the one at the end of the square steps the yaw rate)
    b = rep["bumpless"]
    holding = [j for j in b["switches"] if not j["releases_axes"] and j["t_s"] != 19.0]
    assert max(j["jump_v"] for j in holding) < 20 * b["median_step_change_otherwise_v"], b
    assert g["loiter_altitude_rms_under_goal"], rep["loiter"]
    assert g["tracking_rms_under_goal"], rep["tracking"]
    # the loiter entered from hover (the RC-loss failsafe's) meets the 5 cm
    failsafe = [s for s in rep["loiter"]["segments"] if s["t_s"][0] > 25.0]
    assert failsafe and failsafe[0]["rms_m"] < 0.05, rep["loiter"]
    assert (tmp_path / "report.json").exists()
    text = (tmp_path / "report.txt").read_text(encoding="utf-8")
    assert f"{ck['expected']} of {ck['expected']} scripted events handled" in text
    assert {"figure_mission_timeline", "figure_mission_top"} <= set(rep["files"])
    # the camera's drift is reported (the filter's covariance grew while it was out)
    assert rep["camera_dropout"][0]["reported_drift_sigma_m"] > 0
    assert math.isfinite(rep["loiter"]["rms_m"])


def test_coast_advances_the_estimator_with_the_applied_command_and_keeps_the_controller(
    stack_parts,
):
    _, ap, _ = stack_parts
    law = ap.attitude
    s = law.init()
    y = np.zeros(17)
    y[3] = 1.0  # level quaternion, gyro at rest
    u_off = np.zeros(4)
    c = law.coast(s, y, u_off)
    ye = y[3:10]
    ua = u_off if law.u_eq is None else u_off - law.u_eq
    expect = law.estimator.predict(s.estimator, ye, ua)
    for a, b in zip(np.atleast_1d(c.estimator), np.atleast_1d(expect), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert c.controller is s.controller
    # the applied command is what the estimator predicts with: a yawing mix differs
    c2 = law.coast(s, y, np.array([1.0, 0.0, 1.0, 0.0]))
    assert not np.allclose(law.estimate_of(c2), law.estimate_of(c))
