"""robust-track, robust-disturbance, robust-seastates: reference 003's experiments (sect. 4).

003's printed numbers are in the reports beside ours; where ours differ the test says by
how much and why (the explanations are also in the scenario's docstring and the issue's
report). The numbers pinned here are rotorlab's, with 003's weights on 003's table 1
plant; 003's own plant and units are partly undefined (sample times, P, gamma, limits).
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from rotorlab.errors import CapabilityError, InvalidOptionError
from rotorlab.report.robust_figures import controls_figure
from rotorlab.scenarios import flight_law, get_scenario, scenario_names
from rotorlab.scenarios.robust import (
    attitude_references,
    load_config,
    quintic_transfer,
    rough_flight,
    run_robust,
    scenario_fast,
    seastate_study,
)
from rotorlab.sim import SimResult


@pytest.fixture(scope="module")
def track(tmp_path_factory):
    out = tmp_path_factory.mktemp("robust-track")
    # the scenario compiles its loop on first use (scenario_fast: True); the default suite
    # compiles no new loop (simulate's automatic choice: compiled once built, else NumPy;
    # tests/test_cascade_wind_kernels.py's compiled cases check compiled == NumPy)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("rotorlab.scenarios.robust.scenario_fast", lambda *a, **k: None)
        return get_scenario("robust-track").run(seed=0, out=out, plots=True), out


@pytest.fixture(scope="module")
def disturbance():
    return run_robust("disturbance").metrics


@pytest.fixture(scope="module")
def quintic():
    """robust-track with the minimum-jerk reference; 4 s (the move ends at 2 s)."""
    return run_robust("track", reference="quintic", t_final=4.0)


def test_registered_with_their_options():
    assert {"robust-track", "robust-disturbance", "robust-seastates"} <= set(scenario_names())
    for name in ("robust-track", "robust-disturbance"):
        opts = {o.name: o for o in get_scenario(name).options}
        assert opts["estimator"].choices == ("none", "kalman") and opts["dt_law"].default is None
        assert opts["reference"].choices == ("step", "quintic")
        assert opts["reference"].default == "step"
    with pytest.raises(InvalidOptionError):
        get_scenario("robust-track").run(estimator="ekf")
    with pytest.raises(InvalidOptionError, match="unknown reference 'ramp'"):
        run_robust("track", reference="ramp")
    plan = get_scenario("robust-track").campaign(reference="quintic")
    assert plan.campaign_id == "robust-track-none-10-quintic"


def test_flight_laws():
    """track / disturbance generate the cascade (tests/test_codegen_scenarios.py flies it
    in the loop); seastates compares two controllers and says so."""
    with pytest.raises(CapabilityError, match="compares controllers"):
        flight_law(get_scenario("robust-seastates"))
    with pytest.raises(InvalidOptionError):
        flight_law(get_scenario("robust-track"), estimator="ekf")


def test_track_report_and_files(track):
    rep, out = track
    assert rep["outcome"] == "completed"
    # every part has a kernel: the compiled loop once built, else NumPy because compiling
    # costs more than this one run (the report says which ran and why)
    assert rep["backend"] == "compiled" or "not built yet" in rep["backend_note"]
    assert json.loads((out / "report.json").read_text())["scenario"] == "robust-track"
    assert (out / "track_trajectory.csv").exists()
    assert (out / "track.png").stat().st_size > 1000 and rep["files"]["figures"].endswith(".png")
    # 003's numbers are reported beside ours
    assert [rep[f"transient_003_{a}_s"] for a in "xyz"] == [0.3, 0.2, 0.3]
    assert rep["position_error_bound_003_m"] == 0.005


def test_track_transients_are_slower_than_003s(track):
    """003 sect. 4.4 prints transient times 0.3 / 0.2 / 0.3 s (x, y, z) and no overshoot.
    With 003's own weights (Q_xy = diag(25, 25, 30, ...), R_xy = 30; Q_z = diag(1, 0.8,
    10), R_z = 0.05) on 003's table 1 plant, even the infinite-horizon limit of the E-SSPC
    (the Riccati terminal weight) has closed-loop error poles near -0.9 rad/s (x, y) and
    -1.2 rad/s (z) (test_laws_sspc), so the 2 % settling takes seconds, not 0.3 s; the heavy
    integral weights (30, 10) give 20-40 % overshoot. 003's numbers cannot come from these
    weights on this plant; rotorlab does not retune toward them."""
    rep, _ = track
    # measured with the defaults of data/robust.toml (dt 0.002 s, outer 0.02 s, P = DARE);
    # 2 % of the run's tolerance: the NumPy loop is deterministic, this guards the wiring
    assert rep["settling_time_x_s"] == pytest.approx(5.11, rel=0.02)
    assert rep["settling_time_y_s"] == pytest.approx(5.10, rel=0.02)
    assert rep["settling_time_z_s"] == pytest.approx(3.23, rel=0.02)
    assert rep["overshoot_z_pct"] == pytest.approx(38.9, rel=0.02)
    for a in "xyz":
        assert rep[f"settling_time_{a}_s"] > 10 * rep[f"transient_003_{a}_s"]
    # the yaw settles from 0.5 rad in 0.54 s (003: < 0.2 s): its torque is clipped at the
    # assumed 0.27 N m (thrust-to-weight 2) for ~0.48 s (saturated fraction x 8 s)
    assert rep["transient_psi_s"] == pytest.approx(0.54, rel=0.02)
    assert rep["saturated_tau_z_fraction"] * 8.0 == pytest.approx(0.48, rel=0.05)


def test_track_attitude_error_meets_003_but_position_error_does_not(track):
    """003: errors within ±0.005 m and ±0.05 rad. The inner H∞ loop tracks its references
    far inside 0.05 rad after 2 s; the position is still settling (slow outer loop)."""
    rep, _ = track
    assert rep["max_attitude_tracking_error_rad"] < 0.01 * rep["attitude_error_bound_003_rad"]
    assert rep["max_position_error_m"] > 10 * rep["position_error_bound_003_m"]


def test_track_attitude_tracking_transients_are_slower_than_003s(track):
    """003: angle transients < 0.2 s. Measured on the attitude tracking error (the angle
    minus the outer loop's held reference) into the 0.01 rad band: the yaw's 0.5 rad
    initial error takes 0.54 s (its torque is clipped at the assumed 0.27 N m), and the
    roll and pitch errors it couples into (the E-SSPC's references rotate with the
    measured yaw, 003 eq. 31-32) take 0.50 s and 0.66 s."""
    rep, _ = track
    assert rep["reference"] == "step"
    assert rep["attitude_tracking_transient_psi_s"] == pytest.approx(0.54, rel=0.02)
    assert rep["attitude_tracking_transient_phi_s"] == pytest.approx(0.50, rel=0.03)
    assert rep["attitude_tracking_transient_theta_s"] == pytest.approx(0.66, rel=0.03)
    for a in ("phi", "theta", "psi"):
        assert rep[f"attitude_tracking_transient_{a}_s"] > rep["angle_transient_003_s"]
    # 003: "no overshoot". The yaw error swings 0.30 rad past zero (60 % of its 0.5 rad
    # start) after the 0.48 s of clipped yaw torque
    assert rep["overshoot_psi_rad"] == pytest.approx(0.297, rel=0.02)
    # with a step the position reference jumps: the tracking error starts at the step
    assert rep["peak_position_tracking_error_m"] == pytest.approx(0.3)


def test_quintic_reference_meets_003s_error_bounds(quintic):
    """003 sect. 4.4: "position tracking errors ... within ±0.005 m", "orientation
    tracking errors ... within ±0.05 radians" while following a trajectory. With a 2 s
    minimum-jerk move from x0 to xr (its velocity and acceleration fed to the E-SSPC's
    virtual reference vehicle, 003 eq. 17) the position error peaks at 1.76 mm over the
    whole run: inside 003's bound (and near its "peak errors ... below 0.002 m"). The
    yaw's initial 0.5 rad error is the attitude's transient (0.63 s into 0.01 rad); after
    it the attitude tracking error stays below 0.0086 rad."""
    m = quintic.metrics
    assert m["outcome"] == "completed" and m["reference"] == "quintic"
    assert m["peak_position_tracking_error_m"] == pytest.approx(1.76e-3, rel=0.03)
    assert m["peak_position_tracking_error_m"] < m["position_error_bound_003_m"]
    assert m["max_attitude_tracking_error_rad"] < 0.2 * m["attitude_error_bound_003_rad"]
    assert m["attitude_tracking_transient_psi_s"] == pytest.approx(0.63, rel=0.03)
    # no overshoot of the target worth the name (003: "no overshoot"); 0.3 % in z
    for a in "xyz":
        assert m[f"overshoot_{a}_pct"] < 0.5
    # the reference the E-SSPC saw is the transfer with its derivatives (p, v, a, psi_r)
    tr = quintic_transfer(load_config())
    t = np.asarray(quintic.result.t)
    r = np.asarray(quintic.result.r)
    k = int(np.argmin(np.abs(t - 1.0)))
    assert np.allclose(r[k, 0:9], tr.stacked(t[k])) and r[k, 9] == 0.0
    assert np.linalg.norm(r[k, 3:6]) == pytest.approx(tr.peak_speed, rel=1e-9)


def test_disturbance_deviations(disturbance):
    """003's steps of 0.1 N. Measured against the undisturbed flight (same seed): a few mm
    (the integral states reject them, slowly: 003 claims recovery within 0.2 s to 0.001 m;
    here x and y are still above 1 mm 2 s later, z recovers in 2.4 s)."""
    m = disturbance
    assert m["measured_against"].startswith("the undisturbed flight")
    assert m["peak_deviation_x_m"] == pytest.approx(2.67e-3, rel=0.03)
    assert m["peak_deviation_y_m"] == pytest.approx(2.69e-3, rel=0.03)
    assert m["peak_deviation_z_m"] == pytest.approx(5.08e-3, rel=0.03)
    assert m["recovery_x_s"] is None and "outside the band" in m["recovery_x_s_reason"]
    assert m["recovery_z_s"] == pytest.approx(2.39, rel=0.03)
    # the angles change by less than 003's 0.01 rad band (a 0.1 N force needs 0.006 rad)
    for a in "xyz":
        assert m[f"peak_angle_deviation_after_A{a}_rad"] < 0.01
        assert m[f"recovery_angles_after_A{a}_s"] == 0.0


def test_kalman_estimate_flies_like_the_true_state(track):
    """003 sect. 4.3: the six measured states filtered; 3 s of the track with noise,
    against the first 3 s of the noise-free track (its trajectory CSV: the loop is
    deterministic and the CSV round-trips floats exactly)."""
    est = run_robust("track", estimator="kalman", t_final=3.0)
    assert est.result.outcome.status == "completed"
    assert est.result.backend == "compiled" or "not built yet" in est.result.backend_note
    true = SimResult.load(track[1] / "track_trajectory.csv")
    k = np.asarray(est.result.t).shape[0]
    assert np.array_equal(np.asarray(true.t)[:k], np.asarray(est.result.t))
    dx = np.asarray(est.result.x)[:, 0:3] - np.asarray(true.x)[:k, 0:3]
    # noise of 5 mm (std) filtered: the flights differ by less than 5 mm
    assert np.max(np.abs(dx)) < 5e-3


def test_seastates_integral_action_beats_lqr_and_rough_is_worse_than_calm():
    """003 sect. 4.5's comparison with the LQR, plus the LQI (the library's
    rotorlab.design.lqi on the same plant and weights, integrators on x, y, z). 4 s of
    flight (the default is 8 s): long enough for the mean wind's offset to dominate the
    LQR's ITAE (at 2 s the step transient still does, and the LQR's is the shortest)."""
    cfg = copy.deepcopy(load_config())
    cfg["seastates"]["t_final"] = 4.0
    cfg["seastates"]["bound_after"] = 2.0
    cfg["seastates"]["names"] = ["calm", "rough"]
    rep = seastate_study(seeds=2, cfg=cfg)
    table = rep["table"]
    assert rep["controllers"] == ["esspc-hinf", "lqr", "lqi"]
    assert set(table) == {f"{c}/{s}" for c in rep["controllers"] for s in ("calm", "rough")}
    for key, entry in table.items():
        assert entry["completed"] == 2, key
        for metric in ("itae", "ise", "max_position_error_m", "max_attitude_deviation_rad"):
            m = entry[metric]
            assert m["ci_low"] <= m["mean"] <= m["ci_high"], (key, metric)
    for s in ("calm", "rough"):
        # the LQR has no integral action: the 6.7 m/s mean wind leaves it off the reference
        lqr = table[f"lqr/{s}"]["itae"]["mean"]
        assert table[f"esspc-hinf/{s}"]["itae"]["mean"] < lqr
        assert table[f"lqi/{s}"]["itae"]["mean"] < lqr
    for c in rep["controllers"]:
        calm, rough = table[f"{c}/calm"], table[f"{c}/rough"]
        key = "max_attitude_deviation_rad"
        assert rough[key]["mean"] > calm[key]["mean"]
    with pytest.raises(InvalidOptionError, match="controllers must be some of"):
        seastate_study(controllers=("pid",), cfg=cfg)


@pytest.mark.parametrize("dt", [0.002, 0.004])
def test_lqi_integrator_weight_is_per_second_squared(dt):
    """[lqi] Q_int weighs the integrated position error in (m s)^2; the law's integrators
    count samples (z = integral / dt), so their weight is Q_int dt^2. Then the design does
    not depend on the law period: the integrators' closed-loop modes (the slowest three,
    Bryson's 0.2 m s on the LQR's weights) sit at -0.507 rad/s for both periods."""
    from rotorlab.linear import with_integral_action
    from rotorlab.scenarios.robust import _hover_plant, _model, lqi_law

    model, cfg = _model(), load_config()
    law = lqi_law(model, cfg, dt)
    plant = _hover_plant(model, dt)
    aug = with_integral_action(plant, ["x", "y", "z"])
    K = np.hstack([law.inner.Kx[:, :12], law.inner.Kz])
    poles = np.log(np.linalg.eigvals(aug.A - aug.B[:, :4] @ K).astype(complex)) / dt
    slow = np.sort(poles.real)[-3:]
    # ZOH at 2 or 4 ms moves modes of 0.5 rad/s by well under 0.1 %
    assert slow == pytest.approx([-0.507] * 3, rel=2e-3)
    assert np.all(poles.real < 0)


def test_seastates_options_and_campaign_choose_the_controller():
    sc = get_scenario("robust-seastates")
    opts = {o.name: o for o in sc.options}
    assert opts["controller"].choices == ("all", "esspc-hinf", "lqr", "lqi")
    assert sc.campaign().campaign_id == "robust-seastates-esspc-hinf"
    plan = sc.campaign(controller="lqi")
    assert plan.campaign_id == "robust-seastates-lqi" and plan.varies.startswith("controller lqi")
    assert type(plan.scenario_fn().law).__name__ == "TrackingIntegral"
    with pytest.raises(InvalidOptionError):
        sc.campaign(controller="pid")


def test_rough_flight_of_the_lqi_and_its_controls_figure(tmp_path):
    """003 fig. 14's input: run 0 of the rough sea state (the wind force acts); 2 s."""
    cfg = copy.deepcopy(load_config())
    cfg["seastates"]["t_final"] = 2.0
    res = rough_flight("lqi", 0, None, cfg)
    assert res.outcome.status == "completed" and float(np.asarray(res.t)[-1]) == 2.0
    d = np.asarray(res.d)
    ax = list(res.disturbances).index("A_x")
    # the 6.7 m/s mean wind through C_d A = 0.05 m^2: about 1.4 N along +x on average
    assert 0.8 < float(np.mean(d[:, ax])) < 2.0
    written = controls_figure(tmp_path / "c.png", {"lqi": res})
    assert written == [str(tmp_path / "c.png")]


def test_constrained_esspc_flies_the_track_within_its_bounds():
    """The constrained variant (thrust and direction bounds, DAQP) in the same loop."""
    cfg = copy.deepcopy(load_config())
    cfg["esspc"]["constrained"] = True
    run = run_robust("track", cfg=cfg, t_final=1.0)
    assert run.result.outcome.status == "completed"
    ref = attitude_references(run.law, run.result)
    tilt = np.arccos(np.cos(ref[:, 0]) * np.cos(ref[:, 1]))
    assert np.max(tilt) <= cfg["esspc"]["max_tilt"] + 1e-9


def test_the_scenarios_fly_compiled_when_every_part_has_a_kernel():
    """scenario_fast: the cascade, the filter, the force steps, the quintic reference and
    the Dryden wind have kernels; the constrained E-SSPC (its QP with a Hessian that
    changes every sample) does not, and flies in NumPy."""
    assert scenario_fast("track") is True
    assert scenario_fast("track", estimator="kalman") is True
    assert scenario_fast("disturbance") is True
    assert scenario_fast("seastates") is True
    assert scenario_fast("track", reference="quintic") is True
    cfg = copy.deepcopy(load_config())
    cfg["esspc"]["constrained"] = True
    assert scenario_fast("track", cfg=cfg) is None
