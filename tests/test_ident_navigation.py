"""000's navigation model identified from a simulated EAGLE flight (rotorlab.ident.navigation).

The "true" EAGLE is 000's (its parameter tables) with a linear drag added (000's
kinematics has none); it flies the eagle-attitude scenario's LQI attitude loop through
roll, pitch and throttle steps (a shortened RC profile), logged with 000's sensors: the
camera's (x, y) with its one-sample delay and dropouts, the sonar's z with its outliers
(0 m, 5 m), the IMU's attitude quaternion; the rotor speeds as the ESCs report them.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from rotorlab.errors import DimensionError, ParameterError
from rotorlab.ident import ExperimentLog, estimate
from rotorlab.ident.experiments import measure_log
from rotorlab.ident.navigation import (
    NAV_STATES,
    despike,
    mass_from_thrust_gain,
    navigation_log,
    navigation_model,
    navigation_truth,
    regressor_process_noise,
    thrust_coefficient,
)
from rotorlab.models import EagleQuadcopter
from rotorlab.scenarios.eagle import load_config, setup
from rotorlab.sim import (
    RK4,
    LinearDrag,
    SteadyWind,
    WindForce,
    eagle_attitude,
    eagle_camera,
    eagle_sonar,
    simulate,
)

#: The true frame's linear drag (kg/s): horizontal, horizontal, vertical.
DRAG = (0.3, 0.3, 0.5)
T_FLIGHT = 8.0  # s
DT = 0.01  # s: the attitude loop at 100 Hz (eagle.toml: within 1 % of 200 Hz)


def _step(t, value):
    return {"t": t, "value": value, "kind": "step"}


@pytest.fixture(scope="module")
def flight():
    """The flight (NumPy loop, ~2 s) and its sensor log."""
    cfg = copy.deepcopy(load_config())
    cfg["run"]["duration"] = T_FLIGHT
    cfg["disturbance"]["start"] = 2 * T_FLIGHT  # no torque in this flight
    cfg["profile"] = {
        "roll": [_step(1.0, 10.0), _step(2.0, 0.0), _step(6.0, -8.0), _step(7.0, 0.0)],
        "pitch": [_step(3.0, 10.0), _step(4.0, 0.0)],
        "yaw_rate": [_step(0.0, 0.0)],
        "throttle": [_step(0.0, 1.0), _step(4.5, 1.05), _step(5.5, 0.97), _step(6.5, 1.0)],
    }
    S = setup(cfg, dt=DT)
    m = S.model
    drag = WindForce.for_model(m, SteadyWind((0.0, 0.0, 0.0)), LinearDrag(DRAG))
    res = simulate(
        m, S.law("lqi"), x0=S.x0(), t_final=T_FLIGHT, dt_law=DT, integrator=RK4(dt=DT / 2),
        u0=m.hover_input(), sensors=S.sensors(), reference=S.profile().reference(),
        disturbances=[S.disturbance(), drag], stop=S.stop(), rng=np.random.default_rng(0),
        fast=False,
    )  # fmt: skip
    assert res.outcome.status == "completed"
    x = res.x
    exact = ExperimentLog(
        res.t, x[:, 13:17], np.column_stack([x[:, :3], x[:, 6:10]]), ("n1", "n2", "n3", "n4"),
        ("x", "y", "z", "q0", "q1", "q2", "q3"),
    )  # fmt: skip
    rng = np.random.default_rng(1)
    meas = exact
    for sensor in (eagle_camera(), eagle_sonar(), eagle_attitude()):
        meas = measure_log(meas, sensor, rng)
    return m, res, meas


def test_navigation_model_against_its_closed_form() -> None:
    """Constant thrust axis and speeds: v(t) = a/c (1 - e^(-c t)) per axis, a = κ s - g e3."""
    gb = navigation_model(thrust_gain=5e-4, drag_xy=0.2, drag_z=0.4, g=9.81)
    t = np.arange(0, 3, 0.01)
    s = np.array([1000.0, -500.0, 20000.0])
    u = np.hstack([np.tile(s, (t.size, 1)), np.ones((t.size, 1))])
    log = ExperimentLog(t, u, np.zeros((t.size, 3)), ("s_x", "s_y", "s_z", "one"),
                        ("x", "y", "z"))  # fmt: skip
    y = gb.simulate(gb.initial, log, np.array([1.0, 2.0, 3.0, 0.0, 0.0, 0.0]))
    a = 5e-4 * s - np.array([0.0, 0.0, 9.81])
    c = np.array([0.2, 0.2, 0.4])
    want = np.array([1.0, 2.0, 3.0]) + a / c * (t[:, None] - (1 - np.exp(-c * t[:, None])) / c)
    np.testing.assert_allclose(y, want, rtol=1e-9, atol=1e-12)  # ZOH of a constant: exact


def test_000_hover_and_the_thrust_gain() -> None:
    """000: N_m C_T ρ n_h² D⁴ = m g with its tables (C_T 0.1, ρ 1.225 kg/m³, D 12 in,
    m 1.85 kg): κ = C_T ρ D⁴ / m = 5.715e-4 m/s² per (rev/s)², n_h = 65.51 rev/s."""
    m = EagleQuadcopter()
    truth = navigation_truth(m.params)
    assert truth["thrust_gain"] == pytest.approx(0.1 * 1.225 * 0.3048**4 / 1.85, rel=1e-12)
    assert truth["thrust_gain"] == pytest.approx(5.715e-4, abs=5e-8)  # to the 4 digits shown
    n_h = m.hover_speed()
    assert n_h == pytest.approx(65.51, abs=0.005)  # to the 2 decimals shown
    # the hover log's regressor: s = 4 n_h² straight up, κ s_z = g
    K = 5
    log = navigation_log(np.arange(K) * 0.01, np.tile([1.0, 0, 0, 0], (K, 1)),
                         np.full((K, 4), n_h), np.zeros((K, 3)))  # fmt: skip
    np.testing.assert_allclose(log.input("s_z"), 4 * n_h**2)
    assert truth["thrust_gain"] * log.input("s_z")[0] == pytest.approx(m.params.g, rel=1e-12)
    np.testing.assert_allclose(log.input("s_x"), 0.0, atol=1e-12)
    with pytest.raises(DimensionError):
        navigation_log(np.arange(K), np.zeros((K, 3)), np.zeros((K, 4)), np.zeros((K, 3)))
    with pytest.raises(ParameterError):
        navigation_truth(m.params, (0.1, 0.2, 0.3))  # k_x != k_y


def test_despike_removes_the_sonar_outliers(flight) -> None:
    _, res, meas = flight
    z = meas.output("z")
    raw_err = np.max(np.abs(z - res.x[:, 2]))
    err = np.max(np.abs(despike(z) - res.x[:, 2]))
    assert raw_err > 4.0  # an outlier at 5 m or 0 m, the EAGLE at 9-10 m
    assert err < 0.05  # 1 cm noise, 3 mm quantization, the median of 5 samples
    with pytest.raises(ParameterError):
        despike(z, 4)


def test_navigation_parameters_from_an_eagle_flight(flight) -> None:
    """κ, c_xy, c_z with the initial state (hover, position unknown to 2 cm) estimated."""
    m, res, meas = flight
    pos = np.column_stack([meas.output("x"), meas.output("y"), despike(meas.output("z"))])
    pos[:-1, :2] = pos[1:, :2]  # the camera's transport delay of one sample
    q = np.column_stack([meas.output(c) for c in ("q0", "q1", "q2", "q3")])
    log = navigation_log(res.t, q, res.x[:, 13:17], pos, name="eagle")
    truth = navigation_truth(m.params, DRAG)
    gb = navigation_model(
        thrust_gain=0.8 * truth["thrust_gain"], drag_xy=0.1, drag_z=0.1, g=m.params.g
    )
    est = estimate(gb, [log], x0="measured", free_x0=NAV_STATES, covariance="white")
    assert est.success
    rel = {n: est.value(n) / truth[n] - 1 for n in est.names}
    # measured: thrust_gain -2e-4, drag_xy -0.4 %, drag_z -3.7 %. The thrust gain's
    # statistical standard error (3e-5 relative) is below its error: the grey box's zero-
    # order hold of the rotor speeds and of the true loop's sampled drag force is a
    # model error of that size; the drags' errors are 0.4 and 4.9 standard errors.
    assert abs(rel["thrust_gain"]) < 1e-3
    assert abs(rel["drag_xy"]) < 0.02
    assert abs(rel["drag_z"]) < 0.10
    assert est.units["thrust_gain"] == "m/s^2/(rev/s)^2" and est.units["drag_z"] == "1/s"
    # 000's thrust coefficient given its mass (the kinematics see only C_T / m)
    ct, ct_se = thrust_coefficient(est, m.params)
    assert ct == pytest.approx(0.1, rel=1e-3) and 0 < ct_se < 1e-4
    mass, mass_se = mass_from_thrust_gain(est, m.params)  # or 000's mass given its C_T
    assert mass == pytest.approx(1.85, rel=1e-3) and 0 < mass_se < 2e-3
    # the initial state: hover at (0, 0, 10 m), at rest
    x0 = est.initial_states[0]
    np.testing.assert_allclose(x0[:3], [0.0, 0.0, 10.0], atol=0.05)
    np.testing.assert_allclose(x0[3:], 0.0, atol=0.1)
    assert est.x0_units["x0[vz]@eagle"] == "m/s"
    # the positions fit to the sensors' noise: camera 2 cm, sonar 1 cm
    np.testing.assert_array_less(est.noise_std, [0.03, 0.03, 0.012])


def test_kalman_predictor_of_the_navigation_model_has_honest_intervals(flight) -> None:
    """The IMU's attitude noise (σ_q² = 1.9e-5 per component) tilts the regressor: a random
    horizontal acceleration, i.e. process noise, which the output-error fit's white
    intervals ignore (bench/ident_navigation.py: its drag_xy standardized errors spread
    8x over 10 flights). The steady-state Kalman predictor with that process noise gives
    intervals of the right size (standardized spreads 0.8-1.0 over the same flights)."""
    m, res, meas = flight
    Qw = regressor_process_noise(1.9e-5, DT, g=m.params.g)
    sa2 = (2 * m.params.g) ** 2 * 1.9e-5  # (2 g σ_q)², horizontal random acceleration
    assert Qw[3, 3] == pytest.approx(sa2 * DT**2) and Qw[0, 0] == pytest.approx(sa2 * DT**4 / 4)
    assert Qw[0, 3] == pytest.approx(sa2 * DT**3 / 2) and Qw[2, 2] == 0.0 and Qw[5, 5] == 0.0
    Qw = Qw + np.diag([1e-10] * 3 + [1e-8] * 3)  # a little on every state (unmodelled)
    Rv = np.diag([4e-4, 4e-4, 1e-4])  # eagle_camera, eagle_sonar variances (m²)
    pos = np.column_stack([meas.output("x"), meas.output("y"), despike(meas.output("z"))])
    pos[:-1, :2] = pos[1:, :2]
    q = np.column_stack([meas.output(c) for c in ("q0", "q1", "q2", "q3")])
    log = navigation_log(res.t, q, res.x[:, 13:17], pos, name="eagle")
    truth = navigation_truth(m.params, DRAG)
    gb = navigation_model(
        thrust_gain=0.8 * truth["thrust_gain"], drag_xy=0.1, drag_z=0.1, g=m.params.g,
        noise=(Qw, Rv),
    )  # fmt: skip
    est = estimate(gb, [log], x0="measured", free_x0=NAV_STATES, covariance="white")
    want = np.array([truth[n] for n in est.names])
    z = (est.theta - want) / est.std_errors
    # this flight: relative errors (-1.6e-4, -0.22 %, -3.3 %), z = (-2.0, -0.17, -1.8)
    assert np.all(np.abs(z) < 3.0), z
    assert abs(est.value("thrust_gain") / truth["thrust_gain"] - 1) < 1e-3
