"""The wheel-pendulum experiments of reference 002 as scenarios (issue 6).

Pinned from 002: the weights of sect. 5.1-5.4, the horizon N = 10 (sect. 5.3), h = 0.01 s
(sect. 2.7), |u| <= 1 (eq. 4.10), the observer poles 0.001-0.004 (sect. 3.1). Claims of
the issue: MPC respects |u| <= 1 at every step while the saturated LQR exceeds it, and
is not worse in ITAE at [0 pi 0 0] ("down-up" in the model's names); push_002's default
push never activates the bound. Every run is a full nonlinear simulation of 9 s at
100 Hz (under a second each).
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from rotorlab.errors import InvalidOptionError
from rotorlab.scenarios import get_scenario, scenario_names
from rotorlab.scenarios.pendulum import (
    EQUILIBRIA,
    build_law,
    compare,
    load_config,
    pendulum_setup,
    recovery_times,
    run_pendulum,
    weights,
)
from rotorlab.sim import push_002

U_MAX = 1.0  # 002 eq. 4.10
# DAQP's primal tolerance is 1e-9 (the MPC law's default), so a bound-active move may
# exceed |u| = 1 by round-off of that order
QP_TOL = 1e-9


@pytest.fixture(scope="module")
def cfg() -> dict:
    return load_config()


@pytest.fixture(scope="module")
def runs(cfg: dict) -> dict:
    return compare(equilibrium="down-up", task="regulate", seed=0, cfg=cfg)


# ----------------------------------------------------------------------------- data
@pytest.mark.parametrize(
    ("controller", "task", "eq", "q"),
    [
        ("lqr", "regulate", "down-down", [80, 100, 2, 2]),  # 002 sect. 5.1
        ("lqr", "regulate", "down-up", [80, 100, 3, 7]),  # 002 sect. 5.1
        ("lqr", "regulate", "up-up", [30, 100, 20, 1]),  # 002 sect. 5.1
        ("lqr", "track", "down-down", [200, 100, 2, 2]),  # 002 sect. 5.2
        ("lqr", "track", "down-up", [140, 100, 2, 2]),  # 002 sect. 5.2
        ("mpc", "regulate", "down-down", [20, 20, 1, 2]),  # 002 sect. 5.3
        ("mpc", "regulate", "down-up", [70, 10, 1, 1]),  # 002 sect. 5.3
        ("mpc", "regulate", "up-up", [3, 5, 1, 1]),  # 002 sect. 5.3
        ("mpc", "track", "down-down", [500, 20, 1, 2]),  # 002 sect. 5.4
        ("mpc", "track", "down-up", [70, 10, 1, 1]),  # 002 sect. 5.4
    ],
)
def test_002_weights(cfg: dict, controller: str, task: str, eq: str, q: list) -> None:
    Q, R, source = weights(cfg, controller, eq, task)
    np.testing.assert_array_equal(Q, np.diag(np.asarray(q, dtype=float)))
    assert R[0, 0] == 1.0  # R = 1 everywhere in 002
    assert source.startswith("002 sect. 5.")


def test_002_sampling_horizon_bound_and_observer(cfg: dict) -> None:
    assert cfg["run"]["h"] == 0.01  # 002 sect. 2.7
    assert cfg["run"]["u_max"] == 1.0  # 002 eq. 4.10
    assert cfg["mpc"]["horizon"] == 10  # 002 sect. 5.3
    setup = pendulum_setup("down-up", cfg)
    assert setup.sys.dt == 0.01
    _law, info = build_law(setup, "mpc", "regulate", cfg=cfg)
    assert info["horizon"] == 10
    # placed poles of A - L C (002 sect. 3.1); the near-deadbeat placement is
    # ill-conditioned, so the achieved poles agree to about 1e-6 (see
    # test_reference_002_linear), far below their spacing of 1e-3
    np.testing.assert_allclose(info["estimator_poles_abs"], [0.001, 0.002, 0.003, 0.004], atol=1e-6)


@pytest.mark.parametrize("eq", EQUILIBRIA)
@pytest.mark.parametrize("controller", ["lqr", "mpc"])
@pytest.mark.parametrize("task", ["regulate", "track"])
def test_every_case_has_a_stabilizing_design(cfg: dict, eq: str, controller: str, task: str):
    setup = pendulum_setup(eq, cfg)
    _, info = build_law(setup, controller, task, cfg=cfg)
    # the (terminal) LQR closes a stable loop on the ZOH model at every equilibrium
    assert max(info["closed_loop_poles_abs"]) < 1.0


def test_unknown_case_is_refused(cfg: dict) -> None:
    with pytest.raises(InvalidOptionError, match="equilibrium must be one of"):
        pendulum_setup("sideways", cfg)
    with pytest.raises(InvalidOptionError, match="up-up"):
        get_scenario("pendulum-lqr").run(equilibrium="upside")


# ----------------------------------------------------------------------------- compare
def test_mpc_respects_the_bound_while_the_saturated_lqr_exceeds_it(runs: dict) -> None:
    mpc_u = np.abs(runs["mpc"].result.u_cmd[:, 0])
    assert np.all(mpc_u <= U_MAX + QP_TOL)  # every step
    assert runs["mpc"].metrics["clipped_fraction"] == 0.0  # nothing left for the plant to clip
    assert runs["mpc"].metrics["time_in_saturation_s"] > 0.05  # and the bound is active
    lqr = runs["lqr"].metrics
    assert lqr["max_abs_u"] > 1.5  # the LQR asks for 1.72 N m at the first push
    assert lqr["clipped_fraction"] > 0.0  # and the plant clips it
    assert lqr["max_abs_u_applied"] == U_MAX


def test_mpc_not_worse_in_itae_at_down_up(runs: dict) -> None:
    lq, mp = runs["lqr"].metrics, runs["mpc"].metrics
    # alpha: the MPC (002 weights q_alpha = 70, but constraint-aware) is clearly better
    # (1.198 vs 1.598 rad s^2)
    assert mp["itae_alpha"] < 0.8 * lq["itae_alpha"]
    # total ITAE of both angles: better
    assert mp["itae_alpha"] + mp["itae_beta"] < lq["itae_alpha"] + lq["itae_beta"]
    # beta alone: 002's MPC weights beta 10x less than its LQR (10 vs 100), so beta's
    # ITAE is 6.6 % higher (0.333 vs 0.312 rad s^2); pinned within 10 %
    assert mp["itae_beta"] < 1.10 * lq["itae_beta"]


def test_with_equal_weights_clipped_lqr_is_the_mpc_optimum(runs: dict) -> None:
    # one input, only the first move at the bound: the cost over the free later moves
    # is the LQ value function, quadratic in u_0 with its minimum at the LQR command,
    # so the clipped LQR command is the MPC's answer and the trajectories coincide.
    # Tolerance: DAQP's 1e-9 solutions, propagated through 900 samples of the closed loop
    a, b = runs["mpc"].result, runs["lqr-same-q"].result
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-7)
    np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-7)
    assert runs["lqr-same-q"].metrics["max_abs_u"] > 2.0  # its command is far beyond 1


def test_every_push_is_recovered(runs: dict) -> None:
    for name, run in runs.items():
        rec = run.metrics["recovery_s"]
        assert len(rec) == 2 and all(r is not None for r in rec), name
        assert all(0.3 < r < 2.0 for r in rec), (name, rec)  # 0.8-1.1 s here


def test_default_push_002_never_activates_the_bound(cfg: dict) -> None:
    # the issue's note: from small states |u| <= 1 never binds; push_002's default push
    # (0.002 N m for 30 ms) gives a peak LQR command of 0.54 N m at [0 pi 0 0]
    small = copy.deepcopy(cfg)
    p = push_002()
    small["disturbance"]["amplitudes"] = [float(p.amplitude[0])] * 2
    small["disturbance"]["duration"] = p.duration
    run = run_pendulum("lqr", "down-up", "regulate", cfg=small, latency=False)
    assert run.metrics["max_abs_u"] < 0.7 * U_MAX
    assert run.metrics["time_in_saturation_s"] == 0.0


def test_observer_estimate_tracks_the_state(runs: dict) -> None:
    res = runs["mpc"].result
    err = np.asarray(res.estimates)[:, :2] - res.x[:, :2]
    # the angle estimate x̂[k|k-1] is one near-deadbeat prediction behind the encoders:
    # its error is the noise (5e-4 rad) amplified by the observer plus one step of motion
    assert np.max(np.abs(err)) < 0.05


# ----------------------------------------------------------------------------- runs
@pytest.mark.parametrize(
    ("controller", "eq", "task"),
    [("lqr", "down-down", "regulate"), ("mpc", "up-up", "regulate"), ("mpc", "down-up", "track")],
)
def test_runs_complete_with_bounded_errors(cfg: dict, controller: str, eq: str, task: str):
    run = run_pendulum(controller, eq, task, cfg=cfg, latency=False)
    assert run.result.outcome.status == "completed"
    m = run.metrics
    for k in ("iae_alpha", "ise_alpha", "itae_alpha", "iae_beta", "ise_beta", "itae_beta"):
        assert np.isfinite(m[k]) and m[k] > 0.0
    assert m["max_abs_e_beta"] < 0.3  # the pushed arm swings at most ~0.2 rad
    if controller == "mpc":
        assert m["max_abs_u"] <= U_MAX + QP_TOL


@pytest.mark.slow
@pytest.mark.parametrize("eq", EQUILIBRIA)
@pytest.mark.parametrize("controller", ["lqr", "mpc"])
@pytest.mark.parametrize("task", ["regulate", "track"])
def test_all_sixteen_cases(cfg: dict, eq: str, controller: str, task: str) -> None:
    run = run_pendulum(controller, eq, task, cfg=cfg, latency=False)
    assert run.result.outcome.status == "completed"
    assert all(r is not None for r in run.metrics["recovery_s"])
    assert run.metrics["max_abs_e_beta"] < 0.3


def test_sine_tracking_follows_the_reference(cfg: dict) -> None:
    run = run_pendulum("mpc", "down-down", "track", cfg=cfg, latency=False)
    res = run.result
    amp = cfg["reference"]["amplitude"]
    ref = res.r[:, 0]
    assert np.ptp(ref) == pytest.approx(2 * amp, rel=1e-3)  # the sine is the reference
    # correlation of alpha with its reference: the arm follows the sine (lag < 1/4 period)
    c = np.corrcoef(res.x[:, 0], ref)[0, 1]
    assert c > 0.9


def test_kalman_estimator_balances_at_down_up(cfg: dict) -> None:
    # 002 sect. 3.2.1: its Kalman filter diverged at the unstable equilibria on the rig;
    # on the model it was designed from it balances (the causes 002 lists, tuning and
    # non-Gaussian noise, are absent here)
    run = run_pendulum("lqr", "down-up", "regulate", estimator="kalman", cfg=cfg, latency=False)
    assert run.result.outcome.status == "completed"
    assert all(r is not None for r in run.metrics["recovery_s"])


def test_recovery_times_on_a_synthetic_signal() -> None:
    t = np.arange(0.0, 10.0, 0.01)
    e = np.zeros_like(t)
    e[(t >= 1.0) & (t < 1.5)] = 1.0  # recovers 0.5 s after the pulse at 1 s
    e[t >= 6.0] = 1.0  # never recovers after the pulse at 5 s
    rec = recovery_times(t, e, [1.0, 5.0], 0.03, 0.1)
    assert rec[0] == pytest.approx(0.5, abs=1e-9)  # grid-exact: 1.5 s is a sample
    assert rec[1] is None
    assert recovery_times(t, 0 * e, [1.0], 0.03, 0.1) == [0.03]


# ----------------------------------------------------------------------------- registry, CLI
def test_registered_with_options() -> None:
    assert {"pendulum-lqr", "pendulum-mpc", "pendulum-compare"} <= set(scenario_names())
    sc = get_scenario("pendulum-mpc")
    names = {o.name: o for o in sc.options}
    assert names["equilibrium"].choices == ("down-down", "up-down", "down-up", "up-up")
    assert names["task"].choices == ("regulate", "track")


def test_compare_json_and_files(tmp_path) -> None:
    from typer.testing import CliRunner

    from rotorlab.cli import app

    res = CliRunner().invoke(app, ["run", "pendulum-compare", "--json", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    rep = json.loads(res.stdout)
    for ctl in ("lqr", "mpc"):
        row = rep[ctl]
        assert set(row) >= {"itae_alpha", "itae_beta", "max_abs_u", "saturation_fraction"}
        assert set(row["step_latency_us"]) == {"median", "p99"}
        assert 0 < row["step_latency_us"]["median"] <= row["step_latency_us"]["p99"]
    assert rep["mpc"]["max_abs_u"] <= U_MAX + QP_TOL < rep["lqr"]["max_abs_u"]
    for key in ("figure_lqr", "figure_mpc", "figure_compare", "report_json", "runs_json"):
        assert (tmp_path / rep["files"][key].split("/")[-1]).stat().st_size > 0


# ----------------------------------------------------------------------------- swing-up
@pytest.fixture(scope="module")
def swing(cfg: dict):
    from rotorlab.scenarios.swingup import run_swingup

    return run_swingup("lqr", seed=0, cfg=cfg)


def _rule(cfg: dict):
    from rotorlab.laws.swingup import HandoverRule

    s = cfg["swingup"]
    return HandoverRule(s["catch_beta"], s["catch_rate"], s["catch_alpha"], s["release_beta"])


def test_handover_switching_condition(cfg: dict) -> None:
    from rotorlab.laws.swingup import BALANCE, SWING

    rule = _rule(cfg)
    top = np.array([0.0, np.pi, 0.0, 0.0])
    assert rule.next_mode(SWING, top) == BALANCE
    assert (
        rule.next_mode(SWING, top + np.array([0.0, 2 * np.pi, 0.0, 0.0])) == BALANCE
    )  # over the top once
    assert rule.next_mode(SWING, top + np.array([0.0, -2 * np.pi + 0.1, 0.0, 0.0])) == BALANCE
    # each catch criterion alone keeps the swing-up
    assert rule.next_mode(SWING, top + np.array([0.0, rule.catch_beta * 1.01, 0.0, 0.0])) == SWING
    assert rule.next_mode(SWING, top + np.array([0.0, 0.0, 0.0, rule.catch_rate * 1.01])) == SWING
    assert rule.next_mode(SWING, top + np.array([rule.catch_alpha * 1.01, 0.0, 0.0, 0.0])) == SWING
    # hysteresis: between catch and release the mode is kept, whichever it is
    mid = top + np.array([0.0, 0.5 * (rule.catch_beta + rule.release_beta), 0.0, 0.0])
    assert rule.next_mode(BALANCE, mid) == BALANCE
    assert rule.next_mode(SWING, mid) == SWING
    assert (
        rule.next_mode(BALANCE, top + np.array([0.0, rule.release_beta * 1.01, 0.0, 0.0])) == SWING
    )
    # the balancing law does not let go because of speed or the first arm
    assert rule.next_mode(BALANCE, top + np.array([1.0, 0.0, 20.0, 20.0])) == BALANCE


def test_handover_rule_refuses_a_band_that_would_chatter() -> None:
    from rotorlab.errors import ParameterError
    from rotorlab.laws.swingup import HandoverRule

    with pytest.raises(ParameterError, match="chatter"):
        HandoverRule(0.3, 3.0, 0.6, 0.3)


def test_swingup_hands_over_once_and_captures(swing, cfg: dict) -> None:
    from rotorlab.laws.swingup import wrap

    assert swing.result.outcome.status == "completed"
    assert swing.switches == 1  # no chattering: one hand-over, never handed back
    assert swing.handover_time is not None and 1.0 < swing.handover_time < 4.0  # 2.26 s
    assert swing.metrics["captured"]
    x = swing.result.x
    k = int(np.searchsorted(swing.result.t, swing.handover_time))
    # at the hand-over the (true) state is inside the catch window; the law decided on
    # noisy difference velocities, so allow one sample of motion (beta_dot <= 10 rad/s)
    assert abs(wrap(x[k, 1] - np.pi)) < cfg["swingup"]["catch_beta"] + 0.1
    # 3 s after the hand-over it sits at [0 pi 0 0] (encoder noise 5e-4 rad)
    late = swing.result.t > swing.handover_time + 3.0
    assert np.max(np.abs(wrap(x[late, 1] - np.pi))) < 0.02
    assert np.max(np.abs(wrap(x[late, 0]))) < 0.05
    assert np.max(np.abs(swing.result.u[:, 0])) <= U_MAX


def test_swing_pumps_energy_to_the_top(swing) -> None:
    law, x = swing.law, swing.result.x
    eps = np.array([law.energy_error(xk) for xk in x])
    assert eps[0] == pytest.approx(2.0, abs=1e-2)  # hanging at rest: 2 m2 g L2 below the top
    k = int(np.searchsorted(swing.result.t, swing.handover_time))
    assert abs(eps[k]) < 0.3  # near the top energy when the balancing law takes over


def test_swing_command_feedback_linearizes_and_adds_energy(swing) -> None:
    law, model = swing.law, swing.law.model
    p = model.params
    rng = np.random.default_rng(1)
    for _ in range(50):
        beta, bdot = rng.uniform(-np.pi, np.pi), rng.uniform(-3.0, 3.0)
        x = np.array([0.0, beta, 0.0, bdot])  # first arm at rest at alpha = 0: no PD terms
        u = law.swing_command(x)
        xdot = model.f(x, [u])
        eps = law.energy_error(x)
        want = np.clip(-law.k_energy * eps * bdot * np.cos(-beta), -law.accel_max, law.accel_max)
        if abs(u) < U_MAX:  # unsaturated: the first arm gets the commanded acceleration
            # (a0 + a1 u is exact: f is affine in u; round-off of 1/a1 ~ 3e-3 scaling)
            assert xdot[2] == pytest.approx(want, abs=1e-9 * max(1.0, abs(want)))
        # dE2/dt = beta_dot (m2 L2^2 beta_ddot + m2 g L2 sin beta) has the sign of eps
        # (up to the second joint's damping c2 beta_dot^2, 5e-5 W at most here)
        de2 = bdot * (p.m2 * p.L2**2 * xdot[3] + p.m2 * p.g * p.L2 * np.sin(beta))
        assert np.sign(eps) * de2 >= -p.c2 * bdot**2 - 1e-15


def test_balancing_law_hands_back_when_knocked_over(swing) -> None:
    from rotorlab.laws.swingup import BALANCE, SWING

    law = swing.law
    s = law.init()
    top = np.array([0.0, np.pi])
    _, s = law.step(s, top, np.zeros(1))
    _, s = law.step(s, top, np.zeros(1))
    assert s.mode == BALANCE and s.switches == 1
    _, s = law.step(s, top + np.array([0.0, 0.5 * law.rule.release_beta]), np.zeros(1))
    assert s.mode == BALANCE  # inside the hysteresis band: kept
    _, s = law.step(s, top + np.array([0.0, 1.2 * law.rule.release_beta]), np.zeros(1))
    assert s.mode == SWING and s.switches == 2


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["lqr", "mpc"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_swingup_captures_for_other_noise_and_mpc(cfg: dict, controller: str, seed: int) -> None:
    from rotorlab.scenarios.swingup import run_swingup

    run = run_swingup(controller, seed=seed, cfg=cfg)
    assert run.switches == 1 and run.metrics["captured"]


def test_swingup_scenario_writes_its_files(tmp_path) -> None:
    rep = get_scenario("pendulum-swingup").run(out=tmp_path, controller="mpc")
    json.dumps(rep)
    assert rep["captured"] and rep["mode_switches"] == 1
    assert (tmp_path / "swingup.png").stat().st_size > 0


def test_peak_errors_per_push_window_closed_form():
    """002's peak overshoot per push: the largest error from a push to the next."""
    from rotorlab.scenarios.pendulum import peak_errors

    t = np.arange(0.0, 3.0, 0.01)
    err = np.exp(-((t - 1.2) ** 2) / 0.01) * 0.3 + np.exp(-((t - 2.4) ** 2) / 0.01) * 0.1
    peaks = peak_errors(t, err, [1.0, 2.0])
    assert peaks == pytest.approx([0.3, 0.1], rel=1e-6)  # each window's own bump
    assert peak_errors(t, err, [5.0]) == [None]  # a push after the run: no window
