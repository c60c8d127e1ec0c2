"""pendulum-delay: 002's LQR and MPC against a computation delay (002 sect. 6).

002 prints no delay ("computational delay leading to instability" is its explanation of
its MPC's failure with longer horizons), so no number of 002 is pinned; checked against
independent references instead: python-control's interconnection of the delayed plant
and the law (its poles), the shift closed form of the delay line, and the nonlinear runs
on both sides of the linear loop's threshold.
"""

import control
import numpy as np
import pytest

from rotorlab.errors import CapabilityError, DomainError, ParameterError
from rotorlab.ident.simulation import simulate_lti
from rotorlab.linear import StateSpace, with_input_delay
from rotorlab.scenarios import campaign_plan, flight_law, get_scenario
from rotorlab.scenarios.pendulum import build_law, load_config, pendulum_setup
from rotorlab.scenarios.pendulum_delay import (
    delay_report,
    delay_settings,
    delay_study,
    first_unstable,
    loop_matrix,
)


@pytest.fixture(scope="module")
def design():
    cfg = load_config()
    setup = pendulum_setup("down-up", cfg)
    laws = {
        name: build_law(setup, name, "regulate", estimator="luenberger", cfg=cfg)
        for name in ("lqr", "mpc")
    }
    return cfg, setup, laws


def test_with_input_delay_shifts_the_response_by_whole_periods():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(3, 3)) * 0.4
    sys = StateSpace(
        A, rng.normal(size=(3, 2)), rng.normal(size=(2, 3)), rng.normal(size=(2, 2)), 0.1
    )
    u = rng.normal(size=(12, 2))
    y0 = simulate_lti(sys.A, sys.B, sys.C, sys.D, u, np.zeros(3))
    for d in (1, 3):
        P = with_input_delay(sys, d)
        assert P.nstates == 3 + 2 * d and P.states[-2:] == ("u0_delay1", "u1_delay1")
        yd = simulate_lti(P.A, P.B, P.C, P.D, u, np.zeros(P.nstates))
        np.testing.assert_allclose(yd[:d], 0.0, atol=1e-15)  # nothing has arrived yet
        np.testing.assert_allclose(yd[d:], y0[:-d], rtol=1e-12, atol=1e-12)
    assert with_input_delay(sys, 0) is sys
    with pytest.raises(DomainError, match="discretize"):
        with_input_delay(StateSpace(A, sys.B, sys.C, sys.D), 1)
    with pytest.raises(ParameterError, match="whole number"):
        with_input_delay(sys, 1.5)


@pytest.mark.parametrize("name", ["lqr", "mpc"])
@pytest.mark.parametrize("d", [0, 2, 5, 6])
def test_loop_poles_equal_python_controls_interconnection(design, name, d):
    _, setup, laws = design
    law, info = laws[name]
    K = np.atleast_2d(info["K"])
    af = law.estimator.affine_form()
    assert not af.current  # 002's observer is the predictor form: u = -K x̂[k|k-1]
    sys = setup.sys
    dt = setup.h
    # the law as an LTI system y -> u: x̂+ = (A - L C - B K) x̂ + L y, u = -K x̂
    ctrl = control.ss(af.FT.T - af.GT.T @ K, af.LT.T, -K, np.zeros((1, 2)), dt)
    plant = control.ss(sys.A, sys.B, sys.C, sys.D, dt)
    delay = control.tf([1.0], [1.0] + [0.0] * d, dt) if d else control.tf([1.0], [1.0], dt)
    loop = control.feedback(
        plant * control.ss(delay), ctrl, sign=+1
    )  # u = ctrl(y) feeds back with +
    rho_control = max(abs(control.poles(loop)))
    rho = max(abs(np.linalg.eigvals(loop_matrix(sys, K, law.estimator, d))))
    # the same loop in two realizations; eigenvalues of a 4 + 4 + d matrix: 1e-9
    assert rho == pytest.approx(rho_control, abs=1e-9)


def test_mpc_is_its_terminal_lqr_near_the_equilibrium(design):
    """The linear loop of the MPC uses its terminal LQR gain: checked on the law."""
    _, setup, laws = design
    law, info = laws["mpc"]
    K = np.atleast_2d(info["K"])
    ctl = law.controller
    rng = np.random.default_rng(4)
    for _ in range(3):
        dx = rng.normal(size=4) * 1e-3  # |u| << 1: the bound is inactive
        u, _s = ctl.step(ctl.init(), setup.x_eq + dx, np.array([setup.x_eq[0]]))
        # QP solved to daqp's tolerance: 1e-7 of a command of ~1e-2
        np.testing.assert_allclose(u, -K @ dx, atol=1e-8)


def test_linear_thresholds_lqr_6_and_mpc_5_samples(design):
    _, setup, laws = design
    for name, first in (("lqr", 6), ("mpc", 5)):
        law, info = laws[name]
        K = np.atleast_2d(info["K"])
        rho = [
            max(abs(np.linalg.eigvals(loop_matrix(setup.sys, K, law.estimator, d))))
            for d in range(9)
        ]
        assert [r >= 1 for r in rho].index(True) == first, (name, np.round(rho, 4))


@pytest.mark.slow
def test_nonlinear_runs_hold_and_lose_where_the_linear_loop_says():
    """The simulated runs on both sides of each threshold (4 runs of 4 s)."""
    cfg = load_config()
    cfg["delay"] = {**cfg["delay"], "t_final": 4.0}  # 0.987^300 = 0.02: d = 5 still settles
    rows = []
    for name, d in (("lqr", (5, 6)), ("mpc", (4, 5))):
        _, r = delay_study("down-up", laws=[name], delays=d, cfg=cfg)
        rows += r
    for name, held, lost in (("lqr", 5, 6), ("mpc", 4, 5)):
        by = {r.delay_samples: r for r in rows if r.law == name}
        assert by[held].simulated_stable and by[held].spectral_radius < 1
        assert not by[lost].simulated_stable and by[lost].spectral_radius > 1
        assert first_unstable(rows, name, linear=True) == first_unstable(rows, name, linear=False)
    setup = pendulum_setup("down-up", cfg)
    rep = delay_report(setup, rows)
    assert rep["lqr"]["first_unstable_delay_simulated_s"] == pytest.approx(0.06)


def test_delay_settings_and_refusals():
    cfg = load_config()
    assert delay_settings(cfg)["max_samples"] >= 6
    with pytest.raises(ParameterError, match=r"\[delay\]"):
        delay_settings({**cfg, "delay": {**cfg["delay"], "hold_window": 99.0}})
    sc = get_scenario("pendulum-delay")
    with pytest.raises(CapabilityError, match="sweep"):
        campaign_plan(sc)
    with pytest.raises(CapabilityError, match="codegen pendulum-lqr"):
        flight_law(sc)
    _ = delay_study  # the sweep itself runs in the slow test and `rotorlab run pendulum-delay`
