"""Scenarios of reference 001 (3-DOF lab helicopter): rotorlab.scenarios.heli.

The linear numbers of 001 (K1-K3, V_s*, table 1, K, P, observability) are derived and
pinned in tests/test_reference_001_linear.py and tests/test_models_helicopter.py; here
they are checked as the *scenarios* compute and report them (from the trimmed and
linearized nonlinear model), plus what only the closed-loop runs show: the LQR's
steady-state deviation on the nonlinear plant and its removal by the LQI, observer
convergence, and the margin between the 3- and 2-measurement observers.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rotorlab.design import observer_gain, poles_on_arc
from rotorlab.errors import NotDetectableError, ParameterError
from rotorlab.laws import EncoderDifferentiator
from rotorlab.linear import observability
from rotorlab.scenarios import heli
from rotorlab.sim import KeyframeProfile

# 001 table 1: omega0, K_pp, K_pd, double closed-loop eigenvalue.
TABLE_1 = [
    (math.pi / 3, 1.80, 3.43, -1.05),
    (math.pi / 2, 4.04, 5.14, -1.57),
    (3 * math.pi / 4, 9.08, 7.71, -2.36),
    (math.pi, 16.15, 10.28, -3.14),
]


@pytest.fixture(scope="module")
def S() -> heli.HeliSetup:
    return heli.setup()


def test_setup_reproduces_001_eq_11_and_20(S):
    # 001 eq. 20 printed K1 = 0.611, K2 = 0.0983 and K3 = 0.6117 without its sign (the
    # sign slip is explained in test_reference_001_linear.py); half a unit of the last
    # printed digit.
    assert S.K1 == pytest.approx(0.611, abs=5e-4)
    assert S.K2 == pytest.approx(0.0983, abs=5e-5)
    assert S.K3 == pytest.approx(-0.6117, abs=5e-5)
    # 001 eq. 11 / 2.4: V_s* = 6.5 V measured (two printed digits), V_d* = 0
    v_s, v_d = S.model.to_sum_difference(S.u_trim)
    assert v_s == pytest.approx(6.5, abs=0.05)
    assert abs(v_d) < 1e-12  # trim solver round-off
    # 001 eq. 33: the (p, p_dot, e_dot) model the LQR is designed on (exact structure)
    np.testing.assert_allclose(S.pe.A, [[0, 1, 0], [0, 0, 0], [0, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(S.pe.B, [[0, 0], [0, S.K1], [S.K2, 0]], atol=1e-12)


def test_pd_table_reproduces_001_table_1(S):
    table = heli.pd_table(S)
    assert len(table) == 4
    for row, (w0, kpp, kpd, eig) in zip(table, TABLE_1, strict=True):
        assert row["omega0"] == pytest.approx(w0, rel=1e-9)  # from the TOML's pi fractions
        # one unit of the last printed digit (test_reference_001_linear.py explains why no
        # single K1 reproduces all entries to half a unit)
        assert row["K_pp_001"] == pytest.approx(kpp, abs=0.01)
        assert row["K_pd_001"] == pytest.approx(kpd, abs=0.01)
        # the plant's exact K1 = 0.61111 differs from 0.611 by 2e-4 relative
        assert row["K_pp"] == pytest.approx(kpp, abs=0.01)
        # double eigenvalue at -omega0, printed to 2 decimals
        np.testing.assert_allclose(np.array(row["eigenvalues"])[:, 0], [eig, eig], atol=5e-3)


def test_lqr_and_feedforward_reproduce_001_eq_46_47(S):
    d, P = heli.lqr_design(S)
    # 001 prints K and P to 2 decimals (7.92): half a unit
    np.testing.assert_allclose(d.K, [[0, 0, 100], [10, 7.92, 0]], atol=5e-3)
    np.testing.assert_allclose(P, [[0, 100], [10, 0]], atol=5e-3)
    # 001 section 5.2: the fastest LQR eigenvalue -9.83 (2 decimals)
    assert np.min(d.poles.real) == pytest.approx(-9.83, abs=5e-3)


def test_lqi_design_is_stable_and_keeps_the_lqr_structure(S):
    d = heli.lqi_design(S)
    assert d.augmented.nstates == 5  # 001 eq. 50: (p, p_dot, e_dot, gamma, zeta)
    assert np.all(d.poles.real < 0)
    # decoupled channels (001 eq. 33): V_s acts on e_dot only, V_d on pitch only
    # (Riccati round-off 1e-9 relative to gains of order 100)
    np.testing.assert_allclose(d.Kx[0, :2], 0.0, atol=1e-9)
    np.testing.assert_allclose(d.Kx[1, 2], 0.0, atol=1e-9)
    np.testing.assert_allclose([d.Kz[0, 0], d.Kz[1, 1]], 0.0, atol=1e-9)


def test_observability_ranks_and_the_e_p_refusal(S):
    # 001 eq. 57: (p, e, lam) -> rank 6; eq. 65: (e, lam) -> rank 6; eq. 62: (e, p) -> 4
    assert observability(S.lin).rank == 6
    two = S.lin.select(outputs=("e", "lam"))
    rep = observability(two)
    assert rep.rank == 6 and rep.full
    # how weakly: the p and p_dot columns of eq. 65 are K3 (lam'' = K3 p), so the smallest
    # singular value of the observability matrix is |K3| (exact structure: round-off)
    assert rep.smallest_singular_value == pytest.approx(abs(S.K3), rel=1e-12)
    assert observability(S.lin.select(outputs=("e", "p"))).rank == 4
    with pytest.raises(NotDetectableError) as info:
        heli.build_two_measurement_observer(S, ("e", "p"), np.full(6, -5.0))
    msg = str(info.value)
    # names the failing mode, its eigenvector and the whole unobservable subspace
    assert "s = 0" in msg
    assert "['lam']" in msg
    assert "span('lam', 'lam_dot')" in msg
    dirs = heli.unobservable_directions(S.lin.select(outputs=("e", "p")))
    assert len(dirs) == 1
    assert dirs[0]["eigenvector_states"] == ["lam"]
    assert dirs[0]["unobservable_subspace"] == ["lam", "lam_dot"]
    assert heli.unobservable_directions(two) == []


def test_discrete_observer_has_the_continuous_poles_mapped(S):
    pol = poles_on_arc(6, 28.0, math.radians(45.0))
    obs = heli.observer_from_continuous(S.lin, observer_gain(S.lin, pol), S.dt)
    z = np.sort_complex(np.linalg.eigvals(obs.sys.A - obs.L @ obs.sys.C))
    # ZOH of the observer system: A - L C = expm((A_c - L_c C) dt) exactly (expm and
    # eigenvalue round-off of a 6 x 6 matrix with eigenvector conditioning ~1e3: 1e-9)
    np.testing.assert_allclose(z, np.sort_complex(np.exp(pol * S.dt)), atol=1e-9)


def test_sampled_data_error_shrinks_linearly_with_dt(S):
    d, _ = heli.lqr_design(S)
    K6 = np.zeros((2, 6))
    K6[:, [0, 1, 3]] = d.K
    L = observer_gain(S.lin_sd, poles_on_arc(6, 28.0, math.radians(45.0)))
    errs = [
        heli.sampled_data_error(S.lin_sd, K6, L, h)["max_relative_eigenvalue_shift"]
        for h in (0.0005, 0.001, 0.002)
    ]
    # the discrete law approximates the continuous one to first order in dt (the
    # predictor observer acts one sample late): halving dt halves the shift, to 5 %
    assert errs[1] / errs[0] == pytest.approx(2.0, rel=0.05)
    assert errs[2] / errs[1] == pytest.approx(2.0, rel=0.05)
    # at the 2 ms law rate the shift stays below 5 % (|s|_max dt = 0.056)
    assert errs[2] < 0.05


def test_joystick_profile_steps_and_ramps():
    prof = KeyframeProfile(
        ("a",), (((1.0, 2.0, "step"), (3.0, 4.0, "ramp"), (4.0, -1.0, "step")),), (1.0,)
    )
    # exact piecewise-linear arithmetic (round-off only)
    assert prof(0.5)[0] == 0.0
    assert prof(1.0)[0] == 2.0
    assert prof(2.0)[0] == pytest.approx(3.0, abs=1e-15)
    assert prof(3.99)[0] == pytest.approx(4.0, abs=1e-15)
    assert prof(4.0)[0] == -1.0
    assert prof(100.0)[0] == -1.0
    with pytest.raises(ParameterError, match="increase"):
        KeyframeProfile(("a",), (((2.0, 1.0, "step"), (1.0, 0.0, "step")),), (1.0,))
    with pytest.raises(ParameterError, match="kind"):
        KeyframeProfile(("a",), (((2.0, 1.0, "jump"),),), (1.0,))


def test_encoder_differentiator_tracks_a_ramp():
    dt, tau = 0.002, 0.05
    dif = EncoderDifferentiator(dt, tau, nangles=3, ncommands=2)
    s = dif.init()
    slope = np.array([0.1, -0.2, 0.3])
    for k in range(1, 500):  # 1 s = 20 tau
        xhat, s = dif.step(s, slope * k * dt, np.zeros(2))
    # after 20 time constants the filter error is e^-20 of the slope (round-off level)
    np.testing.assert_allclose(xhat[[1, 3, 5]], slope, rtol=1e-8)
    np.testing.assert_allclose(xhat[[0, 2, 4]], slope * 499 * dt, rtol=1e-12)


def test_observer_error_converges_on_the_nonlinear_plant(S):
    """001 section 5.2's circle of radius 20 with the LQR, from a wrong initial estimate."""
    pol = poles_on_arc(6, 20.0, math.pi / 2)
    obs = heli.observer_from_continuous(S.lin, observer_gain(S.lin, pol), S.dt)
    law = heli.lqr_law(S, obs)
    x0 = np.radians([5.0, 0.0, 3.0, 0.0, -4.0, 0.0])
    res = S.run(law, S.profile().reference(), 2.0, x0=x0)
    assert res.outcome.status == "completed"
    err = np.linalg.norm(res.x - res.estimates, axis=1)
    slowest = float(np.min(-pol.real))  # 20 cos 75 deg = 5.18 rad/s
    k = int(np.searchsorted(res.t, 5.0 / slowest))
    # after 5 slowest time constants the linear error is e^-5 = 0.7 % times the
    # eigenvector conditioning; the model mismatch (sin p, V_s cos p) and the encoder
    # noise leave a floor: 10 % of the initial error is a wide but meaningful bound
    assert err[k] < 0.1 * err[0]
    assert np.mean(err[-100:]) < 0.1 * err[0]


def test_lqi_removes_the_lqr_steady_state_deviation(S):
    rep = heli.heli_lqi(S)
    lqr_dev = rep["steady_state_lqr"]["elevation_rate_error_deg_s"]
    lqi_dev = rep["steady_state_lqi"]["elevation_rate_error_deg_s"]
    # the LQR leaves e_dot_c - e_dot = V_s* (cos e / cos p - 1) / 100 > 0 at p = 20 deg:
    # about 0.22 deg/s; the measured mean is within the encoder-noise scatter (15 %)
    st = rep["steady_state_lqr"]
    p, e = math.radians(st["mean_pitch_deg"]), math.radians(st["mean_elevation_deg"])
    v_s = float(np.sum(S.u_trim))
    predicted = math.degrees(v_s * (math.cos(e) / math.cos(p) - 1.0) / 100.0)
    assert lqr_dev == pytest.approx(predicted, rel=0.15)
    assert lqr_dev > 0.15  # a clear, non-noise deviation
    # the integrators remove it: at least 90 % of it is gone in the same window
    assert abs(lqi_dev) < 0.1 * abs(lqr_dev)
    assert rep["deviation_removed_percent"] > 90.0
    assert rep["summary"]["outcome"] == "completed"


def test_two_measurement_observer_is_worse_by_the_reported_margin(S):
    rep = heli.heli_observer_2(S)
    assert rep["e_p"]["refused"]
    same = rep["same_data"]
    # on identical data (the 3-measurement closed loop), the (e, lam) observer's pitch and
    # pitch-rate estimates are far worse: pitch comes from lam twice differentiated
    # (001 section 5.3.1). 10x is well below the ~600x measured here.
    assert rep["margin"]["p"] > 10.0
    assert rep["margin"]["p_dot"] > 10.0
    assert (
        same["2 measurements"]["rms_p_error_deg"] > 10 * same["3 measurements"]["rms_p_error_deg"]
    )
    # e is measured by both: no margin there (within 20 % of each other)
    assert rep["margin"]["e"] == pytest.approx(1.0, rel=0.2)
    assert rep["3 measurements"]["outcome"] == "completed"


@pytest.mark.slow
def test_heli_pd_flags_the_gains_that_hit_the_table(S):
    rep = heli.heli_pd(S)
    flags = {row["K_rp"]: row["hits_table"] for row in rep["travel_rate"]}
    # 001 section 3.2: -1 was fine, -1.5 "occasionally hit the table", -2 hit it
    assert flags == {-1.0: False, -1.5: True, -2.0: True}
    for row in rep["travel_rate"]:
        # eq. 29-30: rho = K3 K_rp > 0 (stable) for K_rp < 0 and K3 < 0
        assert row["rho"] > 0
        assert row["outcome"] == "completed"
    steps = {(r["step_deg"], round(r["omega0"], 3)): r for r in rep["pitch_steps"]}
    # faster omega0 settles faster (001 fig. 2); omega0 = pi/3 does not settle in 4.5 s
    assert steps[(25.0, 3.142)]["settling_time_2pct"] < steps[(25.0, 2.356)]["settling_time_2pct"]
    # issue 19: no settling time is null with the reason beside it (was NaN)
    assert steps[(25.0, 1.047)]["settling_time_2pct"] is None
    assert "did not settle" in steps[(25.0, 1.047)]["settling_time_2pct_reason"]
    # zeta = 1: overshoot only from noise and the sampled law (below 1 %)
    assert all(r["overshoot_percent"] < 1.0 for r in rep["pitch_steps"])


@pytest.mark.slow
def test_heli_all_writes_figures_and_reports(S, tmp_path):
    rep = heli.heli_all(S, outdir=tmp_path)
    assert len(rep["summary"]) == 6
    for name in ("heli-pd", "heli-lqr", "heli-lqi", "heli-observer", "heli-observer-2"):
        d = tmp_path / name
        data = json.loads((d / "report.json").read_text())
        assert data["scenario"] == name
        assert (d / "report.txt").read_text().startswith(f"== {name} ==")
        assert rep["reports"][name]["figures"]
        assert all((d / f).exists() for f in rep["reports"][name]["figures"])
    # the noise sweep: faster observers amplify the encoder noise into the voltages
    sweep = rep["reports"]["heli-observer"]["sigma_sweep"]
    jit = [r["jitter_V_s"] for r in sweep]
    assert jit[-1] > jit[0]
    text = heli.format_report(rep)
    assert "heli-lqi" in text and "peak_voltage" in text


def test_registered_scenarios_run_through_the_registry():
    from rotorlab.errors import InvalidOptionError
    from rotorlab.scenarios import get_scenario, scenario_names

    names = {"heli-pd", "heli-lqr", "heli-lqi", "heli-observer", "heli-observer-2", "heli-all"}
    assert names <= set(scenario_names())
    sc = get_scenario("heli-lqr")
    messages: list[str] = []
    rep = sc.run(seed=3, plots=False, progress=messages.append, dt_law=0.004)
    assert rep["dt_law"] == 0.004
    assert rep["figures"] == []
    assert len(messages) == 2
    json.dumps(rep)  # the report is JSON-serializable as the registry requires
    # K does not depend on the law rate (continuous design): 001 eq. 46 again
    np.testing.assert_allclose(rep["K"], [[0, 0, 100], [10, 7.92, 0]], atol=5e-3)
    with pytest.raises(InvalidOptionError, match="no option"):
        sc.run(plots=False, gain=2.0)
