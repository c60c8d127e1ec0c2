"""Issue 15: the EAGLE navigation sensors' outputs, the sensors' freshness flag, the
auto-pilot and the ``eagle-hover`` scenario (reference 000, section X)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rotorlab.errors import CapabilityError, ParameterError
from rotorlab.laws.navigation import thrust_acceleration, thrust_regressor
from rotorlab.models import EagleQuadcopter, EagleWithIMU
from rotorlab.rotation import from_euler, qrotate, tilt_corrected_altitude
from rotorlab.scenarios import campaign_plan, flight_law, get_scenario, scenario_names
from rotorlab.sim import ConstantReference, Sensor, simulate

G = 9.81


def _state(rng: np.random.Generator) -> np.ndarray:
    m = EagleQuadcopter()
    x = m.hover_state((0.3, -0.2, 1.1))
    x[3:6] = rng.normal(0, 0.5, 3)
    q = from_euler(0.2, -0.15, 0.7)
    x[6:10] = q
    x[10:13] = rng.normal(0, 0.5, 3)
    x[13:17] += rng.normal(0, 5.0, 4)
    return x


def test_specific_force_equals_finite_differences_of_the_trajectory():
    """f_B = R(q)ᵀ (v̇ + g e3) with v̇ from central differences of an integrated flight
    (scipy's solve_ivp on f), with and without a disturbance force."""
    m = EagleQuadcopter()
    rng = np.random.default_rng(4)
    x0 = _state(rng)
    u = np.array([0.5, 0.6, 0.55, 0.58])
    d = np.array([0.4, -0.3, 0.2, 0.0, 0.0, 0.0])
    h = 1e-4
    for dist in (None, d):
        sol = solve_ivp(
            lambda t, x, dd=dist: m.f(x, u, dd),
            (0.0, 2 * h),
            x0,
            method="DOP853",
            rtol=1e-12,
            atol=1e-12,
            t_eval=[0.0, h, 2 * h],
        )
        vdot = (sol.y[3:6, 2] - sol.y[3:6, 0]) / (2 * h)
        x = sol.y[:, 1]
        q = x[6:10] / np.linalg.norm(x[6:10])
        qc = q * np.array([1, -1, -1, -1])
        expected = qrotate(qc, vdot + np.array([0, 0, G]))
        # central difference over 2e-4 s of a smooth flight: O(h²) ~ 1e-7 m/s²
        np.testing.assert_allclose(m.specific_force(x, u, dist), expected, atol=1e-6)


def test_specific_force_level_at_rest_and_in_free_fall():
    m = EagleQuadcopter()
    x = m.hover_state((0, 0, 1.0))
    np.testing.assert_allclose(m.specific_force(x, m.hover_input()), [0, 0, G], atol=1e-12)
    x[13:17] = 0.0  # rotors stopped: free fall reads nothing
    np.testing.assert_allclose(m.specific_force(x, np.zeros(4)), 0.0, atol=1e-15)
    # batch
    xs = np.stack([m.hover_state(), x])
    assert m.specific_force(xs, np.zeros((2, 4))).shape == (2, 3)


def test_eagle_with_imu_outputs():
    m = EagleWithIMU()
    assert m.outputs[:10] == EagleQuadcopter.outputs
    assert m.outputs[10:] == ("f_x", "f_y", "f_z", "n1", "n2", "n3", "n4", "sonar_range")
    assert all(o in m.units for o in m.outputs)
    rng = np.random.default_rng(1)
    x = _state(rng)
    u = np.full(4, 0.55)
    y = m.h(x, u)
    assert y.shape == (18,)
    np.testing.assert_array_equal(y[:10], EagleQuadcopter().h(x, u))
    np.testing.assert_allclose(y[10:13], m.specific_force(x, u), atol=0)
    np.testing.assert_array_equal(y[13:17], x[13:17])
    # the slant range and 000's tilt correction are inverses
    q = x[6:10] / np.linalg.norm(x[6:10])
    assert float(tilt_corrected_altitude(q, y[17])) == pytest.approx(x[2], rel=1e-12)
    # pointing above the horizon: no echo
    x2 = x.copy()
    x2[6:10] = from_euler(math.radians(100), 0.0, 0.0)
    assert np.isnan(m.h(x2, u)[17])
    assert m.h(np.stack([x, x2]), u).shape == (2, 18)
    # the compiled loop needs an h kernel: the reason, not a wrong kernel
    assert isinstance(m.compiled_kernel(None), str)


def test_thrust_acceleration_uses_the_identification_regressor():
    rng = np.random.default_rng(2)
    a = rng.normal(0, 0.3, (3, 5))
    q = from_euler(a[0], a[1], a[2])
    n = rng.uniform(50, 80, (5, 4))
    s = thrust_regressor(q, n)
    np.testing.assert_allclose(
        thrust_acceleration(q, n, thrust_gain=2e-3), 2e-3 * s - [0, 0, G], rtol=1e-14
    )
    # its norm is Σ n² (a unit thrust axis)
    np.testing.assert_allclose(np.linalg.norm(s, axis=1), np.sum(n**2, axis=1), rtol=1e-13)


class _Zero:
    """A law that reads 3 measurements and commands the hover (the recorded y is the test)."""

    nin, nref, nout = 3, 0, 4

    def init(self):
        return None

    def step(self, s, y, r):
        return np.full(4, EagleQuadcopter().hover_voltage()), s


def _fly(sensor: Sensor, **kw):
    m = EagleQuadcopter()
    return simulate(
        m,
        _Zero(),
        x0=m.hover_state((0, 0, 1.0)),
        t_final=0.1,
        dt_law=0.01,
        u0=m.hover_input(),
        sensors=[sensor],
        fast=False,
        **kw,
    )


def test_a_sensor_without_hold_is_nan_between_its_samples():
    held = _fly(Sensor(("x", "y", "z"), dt=0.03))
    fresh = _fly(Sensor(("x", "y", "z"), dt=0.03, hold=False))
    k = np.arange(11)
    new = k % 3 == 0
    assert np.all(np.isfinite(held.y))
    assert np.all(np.isfinite(fresh.y[new])) and np.all(np.isnan(fresh.y[~new]))
    np.testing.assert_array_equal(fresh.y[new], held.y[new])
    # held: the sample repeats in between
    np.testing.assert_array_equal(held.y[1], held.y[0])


def test_a_dropped_sample_without_hold_is_nan_and_a_delayed_one_is_fresh_once():
    cam = Sensor(
        ("x", "y", "z"),
        dt=0.02,
        noise_variance=4e-4,
        dropout_probability=0.5,
        delay_samples=1,
        hold=False,
    )
    res = _fly(cam, rng=np.random.default_rng(3))
    samples = np.arange(11) % 2 == 0
    y = res.y[samples]
    dropped = np.isnan(y[1:, 0])  # sample 0: still in the delay
    assert dropped.any() and not dropped.all()  # dropout 0.5: some of the five lost
    assert np.all(np.isnan(res.y[~samples]))
    res_h = _fly(dataclasses.replace(cam, hold=True), rng=np.random.default_rng(3))
    assert np.all(np.isfinite(res_h.y))
    # the same draws: where the fresh one is finite the held one has the same sample
    ok = np.isfinite(res.y[:, 0])
    np.testing.assert_array_equal(res.y[ok], res_h.y[ok])
    # the delay of one sample: held, y_0 is output at t = 0 and again at t = 0.02; fresh,
    # nothing has come through at t = 0 and y_0 comes at t = 0.02 (fused once)
    np.testing.assert_array_equal(res_h.y[0], res_h.y[2])
    no_drop = dataclasses.replace(cam, dropout_probability=0.0)
    res_d = _fly(no_drop, rng=np.random.default_rng(3))
    assert np.all(np.isnan(res_d.y[0])) and np.all(np.isfinite(res_d.y[2::2]))
    np.testing.assert_array_equal(res_d.y[2], res_h.y[0])


def test_the_compiled_loop_refuses_a_sensor_without_hold():
    from rotorlab.errors import RotorlabError
    from rotorlab.laws import StateFeedback

    m = EagleQuadcopter()
    law = StateFeedback(np.zeros((4, 3)), u_eq=m.hover_input())
    with pytest.raises(RotorlabError, match="hold=False"):
        simulate(
            m,
            law,
            x0=EagleQuadcopter().hover_state(),
            t_final=0.1,
            dt_law=0.01,
            sensors=[Sensor(("x", "y", "z"), dt=0.03, hold=False)],
            reference=ConstantReference(np.zeros(0)),
            fast=True,
        )
    with pytest.raises(ParameterError, match="hold"):
        Sensor(("x",), hold=1)  # type: ignore[arg-type]


# ---------------------------------------------------------------- the auto-pilot
def _setup(log_s: float, lags: int):
    from rotorlab.scenarios import eagle_hover as H

    cfg = H.load_config()
    cfg["log"] = {**cfg["log"], "duration": log_s, "lags": lags}
    return H.setup(cfg)


@pytest.fixture(scope="module")
def short_setup():
    """The scenario's setup with a 1.5 s hover log (enough for the mechanics)."""
    return _setup(1.5, 5)


@pytest.fixture(scope="module")
def hover_setup():
    """The scenario's setup with a 6 s hover log (the covariances within ~15 %)."""
    return _setup(6.0, 10)


def test_autopilot_fuses_each_camera_and_sonar_sample_once_and_replays_its_run(short_setup):
    S = short_setup
    law = S.law("median_gate")
    res = S.run(law, duration=0.5)
    y = np.asarray(res.y)
    n = min(len(y), len(res.r))
    tr = law.trace(y[:n], np.asarray(res.r)[:n])
    counts = tr.state.navigation
    groups = law.navigation.groups
    cam = int(np.isfinite(y[:n, 0]).sum())
    son = int(np.isfinite(y[:n, 2]).sum())
    # 0.5 s at 20 Hz and 40 Hz (+ the sample at t = 0; the camera's dropouts are NaN)
    assert son == 21 and 7 <= cam <= 11
    assert counts.arrived[groups.index("camera")] == cam
    assert counts.arrived[groups.index("sonar")] == son
    assert counts.arrived[groups.index("imu")] == n
    # the law is pure: replaying the recorded measurements gives the recorded commands
    np.testing.assert_allclose(tr.u, np.asarray(res.u_cmd)[:n], rtol=0, atol=1e-12)
    np.testing.assert_allclose(tr.x_pred, np.asarray(res.estimates)[:n], atol=1e-12)
    assert res.outcome.status == "completed"


@pytest.mark.slow
def test_noise_covariances_come_from_the_log(hover_setup):
    nz = hover_setup.noise
    # the sensors' own standard deviations (eagle_camera 2 cm, eagle_sonar 1 cm,
    # accelerometer 0.063 m/s²) within the scatter of a 6 s log (~115 frames: the
    # standard error of a standard deviation is ~1/sqrt(2 n) = 7 %; 3.5 of them)
    assert np.sqrt(np.diag(nz.Rv)[0:2]) == pytest.approx([0.02, 0.02], rel=0.25)
    assert math.sqrt(nz.Rv[2, 2]) == pytest.approx(0.01, rel=0.25)
    assert np.sqrt(np.diag(nz.Rv)[6:9]) == pytest.approx([0.063] * 3, rel=0.25)
    assert np.all(np.linalg.eigvalsh(nz.Rv) > 0)


def test_eagle_hover_is_listed_and_says_why_it_has_no_campaign_or_c():
    assert "eagle-hover" in scenario_names()
    sc = get_scenario("eagle-hover")
    with pytest.raises(CapabilityError, match="no Monte Carlo campaign"):
        campaign_plan(sc)
    with pytest.raises(CapabilityError, match="no C emitter"):
        flight_law(sc)


@pytest.mark.slow
def test_hover_goals_with_median_and_gate_and_what_raw_gives(hover_setup):
    """The issue's goals on a 6 s hover: altitude RMS under 3 cm with median + gate,
    loiter RMS under 5 cm; the raw sonar's outliers (5 %) cost an order of magnitude."""
    from rotorlab.scenarios.eagle_hover import hover_metrics

    S = hover_setup
    cfg = {**S.config, "run": {**S.config["run"], "settle": 2.0}}
    S = dataclasses.replace(S, config=cfg)
    out = {}
    for v in ("raw", "median_gate"):
        law = S.law(v)
        res = S.run(law, duration=6.0)
        n = min(len(res.y), len(res.r))
        tr = law.trace(np.asarray(res.y)[:n], np.asarray(res.r)[:n])
        out[v] = hover_metrics(S, res, tr)
    best, raw = out["median_gate"], out["raw"]
    assert best["outcome"] == "completed"
    assert best["altitude_rms_m"] < 0.03 and best["loiter_rms_m"] < 0.05
    assert raw["altitude_rms_m"] > 5 * best["altitude_rms_m"]
    son = best["sonar"]
    assert son["outliers"] > 0 and son["fused_outliers"] == 0
    assert son["removed_by_median"] + son["gate_rejected_outliers"] == son["outliers"]
    assert raw["sonar"]["fused_outliers"] == raw["sonar"]["outliers"]
    # the filter's ±3σ holds its own errors with median + gate (the raw one is fooled)
    assert best["inside_3sigma_pct"]["z"] > 95.0
    assert raw["inside_3sigma_pct"]["z"] < 50.0


@pytest.mark.slow
def test_the_report_files_and_figures(short_setup, tmp_path):
    """The scenario's report on 0.5 s runs: JSON, text, figures, trajectories."""
    import json

    from rotorlab.scenarios.eagle_hover import VARIANTS, eagle_hover

    with pytest.raises(ParameterError, match="settle"):
        eagle_hover(short_setup, duration=0.5)
    cfg = short_setup.config
    S = dataclasses.replace(short_setup, config={**cfg, "run": {**cfg["run"], "settle": 0.2}})
    rep = eagle_hover(S, outdir=tmp_path, duration=0.5)
    data = json.loads((tmp_path / "report.json").read_text())
    assert data["scenario"] == "eagle-hover" and set(VARIANTS) <= set(data)
    assert len(data["figures"]) == 4 and all((tmp_path / f).exists() for f in data["figures"])
    assert (tmp_path / "report.txt").read_text().startswith("scenario: eagle-hover")
    assert "binomial" in rep["notes"][0]
    obs = rep["analysis"]["observability"]
    assert obs["full"] and obs["rank"] == 13 and obs["rank_without_camera"] == 9
    assert rep["analysis"]["trim"]["n_h_rev_s"] == pytest.approx(65.51, abs=0.005)
