"""quad-course with reference 004's own setup (issue 18, "004 as published").

Pins 004's settings (``--settings 004``: Tustin at Ts = 0.05 s, its footnote-1 LQR and
footnote-3 LQI weights, its linear steady-state Kalman filter with sigma2_pos = 2.5e-5,
sigma2_ang = 7.57e-5 and state noise 1e-6, and its input-noise variant Q = 3e-2 I4), and
shows with evidence why 004's LQI weights cannot fly as printed and what flies instead:

- the integrator: 004 eq. 13 sums the error (x_I+ = x_I + C x + D u - r), but its
  weights are those of MATLAB's lqi, whose discrete integrator is forward Euler,
  xi+ = xi + Ts (r - y) (MATLAB's lqi documentation; a team's copy of it is in the public
  course repository github.com/KyleBringmans/OptimalControl, quadcopter/lqi_custom.m).
  w_int then weighs xi in m s, i.e. w_int Ts^2 on the sum: exactly the design of the
  Tustin-discretized continuous integrator. The sign (y - r or r - y) does not matter.
- the input units: R = w_inp I must weigh the rotor thrusts in N; on the template's motor
  commands (0.03 N each, the preset's thrust_gain) it is 1111 times heavier.

The evidence is linear (closed-loop poles, the linear closed loop's response to 004's
first step and to the payload) and one short flight; the course flights are slow tests.
"""

import dataclasses

import control
import numpy as np
import pytest
from typer.testing import CliRunner

from rotorlab.cli import app
from rotorlab.design import lqi, lqr
from rotorlab.errors import InvalidOptionError, ParameterError
from rotorlab.linear import discretize, with_integral_action
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF
from rotorlab.scenarios import get_scenario
from rotorlab.scenarios.quad_course import (
    PUBLISHED_AVERAGES_004,
    SETTINGS,
    design_course_controllers,
    load_config,
    published_comparison,
    rotor_input_matrix,
    run_course,
    weight_matrices,
)

TS = 0.05  # 004 sect. 1.2
# 004 footnote 1 (its aggressive LQR) and footnote 3 (its LQI; w_ang is w_angle)
FOOTNOTE_1 = {
    "w_z": 25.0,
    "w_pos": 9.5,
    "w_angle": 0.4,
    "w_v": 0.4,
    "w_angv": 1.1,
    "w_stab": 2.0,
    "w_inp": 0.1,
}
FOOTNOTE_3 = {
    "w_int": 2.0,
    "w_z": 1.0,
    "w_pos": 1.0,
    "w_angle": 5.0,
    "w_v": 1.0,
    "w_angv": 1.1,
    "w_stab": 10.0,
    "w_inp": 2.0,
}
MODEL = Quadrotor6DOF.preset("004")
LIN = linearize(MODEL, operating_point(MODEL, MODEL.hover_state(), MODEL.hover_input()))
TUSTIN = discretize(LIN, TS, "tustin")
ZOH = discretize(LIN, TS, "zoh")  # what the loop does: u held over each period
XYZ = ["x", "y", "z"]


def _reached(run):
    return sum(e.kind == "checkpoint reached" for e in run.result.events)


def _lqi_004(input_units, integrator):
    Q, R = weight_matrices(
        FOOTNOTE_3,
        MODEL,
        integral=True,
        input_units=input_units,
        integrator_period=TS if integrator == "euler" else None,
    )
    return lqi(TUSTIN, Q, R, XYZ), Q, R


# ---------------------------------------------------------------------------- settings
def test_settings_004_pin_004s_values():
    c = load_config(settings="004")
    assert (c.dt, c.discretization) == (0.05, "tustin")  # 004 sect. 1.2
    assert c.weights["steps.lqr"] == FOOTNOTE_1
    assert c.weights["steps.lqi"] == FOOTNOTE_3
    # 004 sect. 2.3.1: the linear filter, measurement and state noise variances
    assert c.kalman_filter == "linear" and c.process_noise == "state"
    assert (c.sigma2_pos, c.sigma2_ang, c.sigma2_state) == (2.5e-5, 7.57e-5, 1e-6)
    assert c.default_reference == "steps"  # 004 flies each checkpoint as a step
    # the corrected LQI (module docstring); the literal form is kept in "004-literal"
    assert (c.input_units, c.integrator) == ("rotor_thrust", "euler")
    lit = load_config(settings="004-literal")
    assert (lit.input_units, lit.integrator) == ("motor_command", "sum")
    assert lit.weights["steps.lqi"] == FOOTNOTE_3 and lit.dt == 0.05
    # 004 sect. 2.3.2: the manual filter, noise through the inputs, Q = 3e-2 I4
    noise = load_config(settings="004-input-noise")
    assert (noise.process_noise, noise.sigma2_input, noise.kalman_filter) == (
        "input",
        3e-2,
        "linear",
    )
    assert noise.dt == 0.05 and noise.weights["steps.lqi"] == FOOTNOTE_3  # extends 004
    # the shipped defaults are unchanged
    d = load_config()
    assert (d.dt, d.discretization, d.kalman_filter, d.default_reference) == (
        0.02,
        "zoh",
        "nonlinear",
        "planned",
    )
    assert (d.input_units, d.integrator, d.settings) == ("motor_command", "sum", None)


def test_settings_errors_name_the_fix(tmp_path):
    with pytest.raises(InvalidOptionError, match="neither a shipped settings"):
        load_config(settings="005")
    bad = tmp_path / "mine.toml"
    bad.write_text('[control]\nintegrator = "tustin"\n')
    with pytest.raises(ParameterError, match=r"control\.integrator must be one of 'sum', 'euler'"):
        load_config(settings=bad)
    bad.write_text("[control]\nTs = 0.05\n")
    with pytest.raises(ParameterError, match=r"with settings .*unknown field\(s\) \['Ts'\]"):
        load_config(settings=bad)
    bad.write_text('[kalman]\nprocess_noise = "input"\n')
    with pytest.raises(ParameterError, match=r"set kalman\.filter = 'linear'"):
        load_config(settings=bad)
    loop = tmp_path / "loop.toml"
    loop.write_text(f'extends = "{loop}"\n')
    with pytest.raises(ParameterError, match="extends itself"):
        load_config(settings=loop)
    good = tmp_path / "good.toml"
    good.write_text('extends = "004"\n[control]\ndt_s = 0.02\ndiscretization = "zoh"\n')
    c = load_config(settings=good)
    assert (c.dt, c.discretization, c.integrator) == (0.02, "zoh", "euler")


def test_scenario_takes_settings_and_resolves_the_reference():
    sc = get_scenario("quad-course")
    opts = {o.name: o for o in sc.options}
    assert opts["reference"].default == "auto" and opts["settings"].default is None
    with pytest.raises(InvalidOptionError, match="shipped settings"):
        sc.run(settings="nope")
    plan = sc.campaign(settings="004", controller="lqi")
    assert "settings-004" in plan.campaign_id and "-steps-" in plan.campaign_id
    scenario = plan.scenario_fn()  # built as a Dask worker builds it
    assert scenario.dt_law == TS
    assert set(SETTINGS) == {"004", "004-literal", "004-input-noise"}


# ---------------------------------------------------------------------------- 004's design
def test_tustin_is_004_eq_6_to_9_and_has_a_feedthrough():
    A, B, C, D = LIN.A, LIN.B, LIN.C, LIN.D
    W = np.linalg.inv(np.eye(12) - A * TS / 2)
    np.testing.assert_allclose(TUSTIN.A, W @ (np.eye(12) + A * TS / 2), atol=1e-12)
    np.testing.assert_allclose(TUSTIN.B, W @ B * TS, atol=1e-12)
    np.testing.assert_allclose(TUSTIN.C, C @ W, atol=1e-12)
    np.testing.assert_allclose(TUSTIN.D, D + C @ W @ B * TS / 2, atol=1e-12)
    # 004 says D = 0, and its eq. 16 drops D u; its own eq. 9 gives D_d != 0: the angles
    # see the torques within the sample (T^2/4 L k cm / I = 0.125 rad per N m of tau_x
    # for the roll channel here) and z the thrust (T^2/4 / m / (1 + drag T / 2m) = 1.23e-3
    # m/N with the drag). The library's filter keeps D u (predictor form: no algebraic loop).
    p = MODEL.params
    assert np.abs(TUSTIN.D).max() == pytest.approx(TS**2 / 4 / p.Ixx, rel=1e-9)
    dz = TS**2 / 4 / p.m / (1 + p.drag * TS / (2 * p.m))
    assert TUSTIN.D[2, 0] == pytest.approx(dz, rel=1e-9)


def test_004s_kalman_filters_equal_python_controls_dlqe():
    Rv = np.diag([2.5e-5] * 3 + [7.57e-5] * 3)  # 004 eq. 15 prints 5 entries for 6 sensors
    d = design_course_controllers(load_config(settings="004"), "steps")
    assert d.kalman_filter == "linear" and d.filter_model is d.plant
    L, _, _ = control.dlqe(TUSTIN.A, np.eye(12), TUSTIN.C, 1e-6 * np.eye(12), Rv)
    np.testing.assert_allclose(d.L_filter, L, rtol=1e-6, atol=1e-9)  # two Riccati solvers
    assert np.abs(np.linalg.eigvals(TUSTIN.A - d.L_filter @ TUSTIN.C)).max() < 1.0
    # 004 sect. 2.3.2: the noise enters through the four rotor inputs, G = B T (N per rotor)
    dn = design_course_controllers(load_config(settings="004-input-noise"), "steps")
    G = TUSTIN.B @ rotor_input_matrix(MODEL, "rotor_thrust")
    Ln, _, _ = control.dlqe(TUSTIN.A, G, TUSTIN.C, 3e-2 * np.eye(4), Rv)
    np.testing.assert_allclose(dn.L_filter, Ln, rtol=1e-6, atol=1e-9)


def test_input_units_scale_r_by_the_thrust_gain_squared():
    _, Rc = weight_matrices(FOOTNOTE_3, MODEL, integral=False)
    _, Rn = weight_matrices(FOOTNOTE_3, MODEL, integral=False, input_units="rotor_thrust")
    # the same w_inp on motor commands (0.03 N each) costs 1/0.03^2 = 1111 times more
    # round-off of the mixer's inverse: 1e-12 of the largest entry
    Rn_c = Rn / MODEL.params.thrust_gain**2
    np.testing.assert_allclose(Rc, Rn_c, rtol=1e-12, atol=1e-12 * np.abs(Rc).max())
    u = np.array([1.0, 0.02, -0.03, 0.01])
    F = MODEL.inputs_to_rotor_thrusts(u)
    assert u @ Rn @ u == pytest.approx(2.0 * F @ F, rel=1e-12)  # w_inp |F|^2, F in N


def test_integrator_sign_of_004_eq_13_does_not_change_the_design():
    # 004 eq. 13-14 as printed: integrators first, x_I+ = x_I + C x + D u - r (y - r),
    # u = -(K_i, K_s) (x_I, x); the library integrates r - y (z = -x_I)
    d, Q, R = _lqi_004("rotor_thrust", "euler")
    Cs, Ds = TUSTIN.C[:3], TUSTIN.D[:3]
    A13 = np.block([[np.eye(3), Cs], [np.zeros((12, 3)), TUSTIN.A]])
    B13 = np.vstack([Ds, TUSTIN.B])
    perm = np.r_[12:15, 0:12]  # Q's integrator weights moved first, as 004 orders them
    K13, _, E13 = control.dlqr(A13, B13, Q[np.ix_(perm, perm)], R)
    np.testing.assert_allclose(K13[:, 3:], d.Kx, rtol=1e-6, atol=1e-9)  # two solvers
    np.testing.assert_allclose(K13[:, :3], -d.Kz, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(np.sort(np.abs(E13)), np.sort(np.abs(d.poles)), atol=1e-9)


def test_matlab_lqi_forward_euler_integrator_is_w_int_ts_squared_on_the_sum():
    # MATLAB's discrete lqi: Aa = [A 0; -C Ts I], Ba = [B; -D Ts], xi = Ts * sum(r - y),
    # w_int on xi (lqi_custom.m, the course's copy, keeps x, y, z: C(1:3, :))
    q = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 5.0, 50.0, 5.0, 1.1, 11.0, 1.1, 2.0, 2.0, 2.0]
    Q, R = weight_matrices(FOOTNOTE_3, MODEL, integral=True, input_units="rotor_thrust")
    np.testing.assert_array_equal(np.diag(Q), q)  # 004's construction, w_int = 2 literal
    Aa = np.block([[TUSTIN.A, np.zeros((12, 3))], [-TUSTIN.C[:3] * TS, np.eye(3)]])
    Ba = np.vstack([TUSTIN.B, -TUSTIN.D[:3] * TS])
    Km, _, _ = control.dlqr(Aa, Ba, Q, R)
    d, _, _ = _lqi_004("rotor_thrust", "euler")
    np.testing.assert_allclose(d.Kx, Km[:, :12], rtol=1e-6, atol=1e-9)  # two solvers
    np.testing.assert_allclose(d.Kz, TS * Km[:, 12:], rtol=1e-6, atol=1e-9)  # z = xi / Ts
    # ... and the continuous integrator z' = y - r discretized with the plant by Tustin
    # (c2d of the augmented system) is the same design (its z is xi / Ts as well): the
    # Ts comes with any discretization of an integral; only eq. 13's plain sum lacks it
    caug = discretize(with_integral_action(LIN, XYZ).select(inputs=LIN.inputs), TS, "tustin")
    dc = lqr(caug, Q, R)
    np.testing.assert_allclose(dc.K[:, :12], d.Kx, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(-dc.K[:, 12:], d.Kz / TS, rtol=1e-9, atol=1e-12)
    d_sum, _, _ = _lqi_004("rotor_thrust", "sum")
    assert np.linalg.norm(d_sum.Kx - d.Kx) / np.linalg.norm(d.Kx) > 0.7  # another design


# Linear closed loops on the ZOH plant (the loop the simulator flies: u held, the physical
# state fed back to the gains of the Tustin design) for the four readings of 004's LQI.
# Measured (20 s at Ts): max |pole|; response to 004's first step (2 m in y, 0.5 m in z):
# peak roll/pitch angle (deg), rotor thrust range (N; the rotors give 0..2.45 N); the
# lowest altitude after the 0.1 kg payload is hung on at hover (m).
READINGS = {
    ("motor_command", "sum"): (0.97998, 80.8, (0.79, 2.10), -0.464),  # 004 literal
    ("motor_command", "euler"): (0.98640, 23.5, (1.18, 1.34), -2.964),
    ("rotor_thrust", "sum"): (0.94025, 149.0, (-2.06, 8.60), -0.052),
    ("rotor_thrust", "euler"): (0.96166, 34.1, (0.82, 2.40), -0.255),  # corrected
}


@pytest.mark.parametrize(("units", "integrator"), list(READINGS))
def test_why_004s_lqi_fails_as_printed_closed_loop_evidence(units, integrator):
    d, _, _ = _lqi_004(units, integrator)
    aug = with_integral_action(ZOH, XYZ)
    Acl = aug.A - aug.B[:, :4] @ d.K
    pole, angle, (f_lo, f_hi), sag = READINGS[(units, integrator)]
    # every reading is a stable linear design, on its Tustin model and on the ZOH loop:
    # the failures are not linear instability
    assert np.abs(d.poles).max() < 1.0
    assert np.abs(np.linalg.eigvals(Acl)).max() == pytest.approx(pole, abs=1e-5)
    T = rotor_input_matrix(MODEL, "rotor_thrust")
    x = np.zeros(15)
    x[1], x[2] = -2.0, -0.5
    peak, lo, hi = 0.0, np.inf, -np.inf
    xd, sag_min = np.zeros(15), 0.0
    kick = aug.B[:, 0] * (-0.1 * MODEL.params.g)  # the payload's weight on the thrust
    for _ in range(round(20.0 / TS)):
        F = np.linalg.solve(T, MODEL.hover_input() - d.K @ x)
        lo, hi = min(lo, F.min()), max(hi, F.max())
        peak = max(peak, np.degrees(np.abs(x[6:8]).max()))
        x = Acl @ x
        xd = Acl @ xd + kick
        sag_min = min(sag_min, xd[2])
    # tolerances: the rounding of the measured values above
    assert peak == pytest.approx(angle, abs=0.06)
    assert (lo, hi) == (pytest.approx(f_lo, abs=0.006), pytest.approx(f_hi, abs=0.006))
    assert sag_min == pytest.approx(sag, abs=6e-4)
    fmax = MODEL.params.max_rotor_thrust
    flies = peak < 45.0 and 0.0 <= lo and hi <= fmax and sag_min > -0.5
    # only the corrected reading keeps the first step within the linearization (tilt
    # below 45 deg) and the rotor limits, and the payload sag off the 1 m floor margin:
    # the sum makes the design bank past 80 deg (149 deg in newtons, rotors far past
    # their limits), the heavy R on motor commands lets the payload drop it 3 m
    assert flies == ((units, integrator) == ("rotor_thrust", "euler"))


# ---------------------------------------------------------------------------- flights
def test_004s_literal_lqi_flips_on_the_first_step():
    # "004-literal" (R on motor commands, eq. 13's sum): with the payload, the vehicle
    # banks toward a flip on the way to checkpoint 1; the loss guard's look-ahead ends it
    # at 0.30 s (6 samples of 0.05 s: its tilt could pass 90 deg before the next check;
    # without the look-ahead it passed 80 deg at 0.40 s)
    c = load_config(settings="004-literal")
    run = run_course(c, controller="lqi", reference="steps", payload_kg=0.1)
    assert _reached(run) == 0
    assert run.result.outcome.status == "diverged" and "tilt" in run.result.outcome.reason
    assert run.result.t[-1] == pytest.approx(0.30, abs=1e-9)


@pytest.fixture(scope="module")
def comparison():
    return published_comparison()


# Measured on the default course (17.95 m), noise seed 0, steps reference, Ts = 0.05 s:
# (controller, payload, settings) -> (checkpoints reached, average s per checkpoint)
MEASURED = {
    ("lqr", 0.0, "004"): (7, 1.607),
    ("lqi", 0.0, "004"): (7, 4.486),
    ("lqi", 0.1, "004"): (7, 4.736),
    ("lqg", 0.1, "004"): (0, None),
    ("lqg", 0.1, "004-input-noise"): (7, 4.571),
}


@pytest.mark.slow
def test_004s_comparison_on_our_course(comparison):
    # 004 prints (its own course): LQR "within a two second average", LQI 4.46 s without
    # and 4.6 s with the payload, an observer-based run 3.357 s with the payload. Ours, on
    # our course with the corrected LQI: LQR 1.607 s (under 004's 2 s), LQI 4.486 s
    # (+0.6 % on 004's 4.46 s) and 4.736 s with the payload (+3.0 % on 4.6 s); per metre of
    # our path 0.627, 1.749, 1.847 s/m. The courses differ, so these are not tuned to
    # match: the ratio LQI/LQR is 2.79 / 2.95 here and at least 2.23 / 2.30 in 004.
    rows = {(r["controller"], r["payload_kg"], r["settings"]): r for r in comparison["flights"]}
    assert set(rows) == set(MEASURED)
    for key, (reached, avg) in MEASURED.items():
        r = rows[key]
        assert r["checkpoints_reached"] == reached, key
        if avg is None:
            assert r["average_time_s"] is None
        else:
            assert r["average_time_s"] == pytest.approx(avg, abs=5e-4), key
            assert r["time_per_metre_s"] == pytest.approx(
                7 * avg / comparison["course_length_m"], abs=5e-4
            )
        assert r["published_average_s"] == PUBLISHED_AVERAGES_004.get(key[:2], (None,))[0]
    # 004 sect. 2.3.1's filter (noise 1e-6 on every state, no model of the payload) loses
    # the altitude: the LQI's integrators carry the extra weight with extra thrust, which
    # the filter's model turns into a climb; its z estimate is 0.3 m off at 0.75 s.
    # 004 sect. 2.3.2's input-noise filter (Q = 3e-2 I4 on the inputs) flies it 7/7, as
    # 004 says of it once its noise was rescaled for the payload.
    assert "lost the estimate" in rows[("lqg", 0.1, "004")]["outcome"]
    assert "lqg, 0.1 kg, settings 004-input-noise" in comparison["table"]


@pytest.mark.slow
def test_004s_literal_forms_do_not_fly_the_lqi():
    # the four readings of 004's LQI flown with the payload (steps, Tustin at 0.05 s):
    # only the corrected one finishes (test above: 7/7)
    base = load_config(settings="004")
    for units, integ, how in [
        ("motor_command", "sum", "tilt"),  # 004 literal
        ("motor_command", "euler", "state 'z'"),  # too soft: the payload pulls it down
        ("rotor_thrust", "sum", "tilt"),  # far too stiff
    ]:
        c = dataclasses.replace(base, input_units=units, integrator=integ)
        run = run_course(c, controller="lqi", reference="steps", payload_kg=0.1)
        assert _reached(run) == 0, (units, integ)
        assert run.result.outcome.status == "diverged" and how in run.result.outcome.reason


@pytest.mark.slow
def test_cli_runs_004_as_published():
    res = CliRunner().invoke(
        app,
        [
            *("run", "quad-course", "--settings", "004"),
            *("--controller", "lqr", "--payload", "0", "--no-plots"),
        ],
    )
    assert res.exit_code == 0, res.output
    text = res.output.splitlines()
    assert text[0].endswith("steps reference, course 'default', settings '004'")
    assert "Number of checkpoints reached: 7/7" in text  # 004's report format
    assert "Payload: 0 kg" in text
    assert "Average time: 1.607 s" in text  # as in the comparison


@pytest.mark.slow
def test_004s_lqr_with_payload_under_both_input_units():
    # 004 sect. 2.1: with 0.1 kg its LQR saturates the actuators, does not reach the
    # flight height and misses all checkpoints. R on newtons (settings 004): K_zz = 22.7
    # N/m (static sag 4.3 cm) but the rotors saturate in 28 % of the samples; it reaches
    # 3/7 and hits the floor at 4.55 s. R on motor commands (004-literal): K_zz = 0.913
    # N/m, 1.07 m of sag, no rotor ever saturated, 0/7. Neither matches 004's sentence
    # fully (saturation, all missed): the weaker part of the units finding.
    for settings, kzz, reached, how in [
        ("004", 22.72, 3, "state 'z'"),
        ("004-literal", 0.913, 0, "reached t_final"),
    ]:
        c = load_config(settings=settings)
        d = design_course_controllers(c, "steps")
        assert d.K_lqr[0, 2] == pytest.approx(kzz, abs=5e-3)
        run = run_course(c, controller="lqr", reference="steps", payload_kg=0.1, design=d)
        assert _reached(run) == reached and how in run.result.outcome.reason, settings


@pytest.mark.slow
def test_the_corrected_lqi_also_flies_at_zoh_0_02_s():
    # the issue's first try (004's weights in the shipped ZOH 0.02 s setup) reached 0/7:
    # printed, the vehicle flips at 0.22 s; corrected, 7/7 in 4.720 s per checkpoint
    base = dataclasses.replace(load_config(settings="004"), dt=0.02, discretization="zoh")
    for units, integ, reached in [("motor_command", "sum", 0), ("rotor_thrust", "euler", 7)]:
        c = dataclasses.replace(base, input_units=units, integrator=integ)
        run = run_course(c, controller="lqi", reference="steps", payload_kg=0.1)
        assert _reached(run) == reached, (units, integ)
    times = [e.t for e in run.result.events if e.kind == "checkpoint reached"]
    assert times[-1] / 7 == pytest.approx(4.720, abs=5e-4)
