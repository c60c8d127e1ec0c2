"""quad-steps: 004 figure 2, the linear and nonlinear step responses side by side.

004 prints no numbers for its figure 2 (only "the linear model responds to a step input
like the nonlinear model"), so nothing of 004 is pinned; checked instead against
independent references: python-control's forced response of the hover linearization,
the closed form phi = tau_x t^2 / (2 Ixx), and scipy's solve_ivp of the altitude lost as
the thrust tilts (m z'' = U1 cos(phi) - m g - drag z').
"""

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rotorlab.errors import CapabilityError
from rotorlab.models import Quadrotor6DOF
from rotorlab.scenarios import campaign_plan, flight_law, get_scenario
from rotorlab.scenarios.quad_steps import load_config, step_responses, steps_report


@pytest.fixture(scope="module")
def steps():
    cfg = load_config()
    # shorter and coarser than the scenario's 1 s at 5 ms / 10 substeps: test cost (the
    # NumPy loop); RK4 at 10 ms is still exact on the polynomial responses
    cfg["t_final"], cfg["dt"], cfg["substeps"] = 0.6, 0.02, 2
    lin, responses = step_responses(cfg)
    return cfg, lin, {(r.size, r.input): r for r in responses}


def test_linear_trace_is_python_controls_forced_response(steps):
    _, lin, by = steps
    sys = control.ss(lin.A, lin.B, lin.C, lin.D)
    for (_size, name), r in by.items():
        i = ["thrust", "tau_x", "tau_y", "tau_z"].index(name)
        u = np.zeros((4, r.t.size))
        u[i] = r.amount
        resp = control.forced_response(sys, T=r.t, U=u)  # linear interpolation of a constant: exact
        dy = np.asarray(resp.outputs).T
        scale = max(np.max(np.abs(dy)), 1e-12)
        # both exact for a held input; 1e-9 relative: expm vs python-control's solver round-off
        np.testing.assert_allclose(r.y_linear - r.y_linear[0], dy, atol=1e-9 * scale)


def test_vertical_and_yaw_channels_are_exactly_linear_for_any_step(steps):
    _, _, by = steps
    for size in ("small", "large"):
        for name in ("thrust", "tau_z"):
            r = by[(size, name)]
            # at zero roll and pitch: m vz' = U1 - m g - drag vz and psi'' = tau_z / Izz;
            # only RK4 vs ZOH round-off separates them (RK4 is exact on polynomials in t
            # of degree <= 4, and the exponential drag term is resolved to ~1e-12)
            np.testing.assert_allclose(r.y_nonlinear, r.y_linear, atol=1e-10)


def test_roll_step_agrees_small_and_loses_altitude_large(steps):
    _, _, by = steps
    p = Quadrotor6DOF.preset("004").params
    for size in ("small", "large"):
        r = by[(size, "tau_x")]
        tau = r.amount
        phi = tau * r.t**2 / (2 * p.Ixx)  # single-axis roll: exact in both models
        np.testing.assert_allclose(r.y_nonlinear[:, 3], phi, atol=1e-12)
        np.testing.assert_allclose(r.y_linear[:, 3], phi, atol=1e-12)

        # the altitude the tilted thrust loses, from its own ODE (independent of the model)
        def zdd(t, s, tau=tau):
            ph = tau * t**2 / (2 * p.Ixx)
            return [s[1], (p.m * p.g * np.cos(ph) - p.m * p.g - p.drag * s[1]) / p.m]

        sol = solve_ivp(zdd, (0, r.t[-1]), [0.0, 0.0], t_eval=r.t, rtol=1e-11, atol=1e-14)
        # RK4 at 10 ms on a smooth right-hand side (cos of a t^2): ~1e-8 m
        np.testing.assert_allclose(r.y_nonlinear[:, 2], sol.y[0], atol=1e-7)
        assert np.all(r.y_linear[:, 2] == 0.0)  # the linear model loses no altitude
    rep = steps_report(list(by.values()))
    small, large = rep["small"]["tau_x"], rep["large"]["tau_x"]
    # small step (phi 0.2 deg at 0.6 s): y agrees to 1e-5 of its motion, z within 1 um
    assert small["y"]["relative_difference"] < 1e-5
    assert small["z"]["max_abs_difference"] < 1e-6
    # large step (phi 10 deg at 0.6 s): the altitude loss is the visible gap, mm-sized;
    # y's gap is third order in phi (sin phi - phi), ~ phi^2 / 20 of its motion at the end
    assert large["z"]["max_abs_difference"] > 1e-3
    assert 1e-4 < large["y"]["relative_difference"] < 1e-2
    assert large["z"]["max_abs_difference"] > 1e3 * small["z"]["max_abs_difference"]


def test_quad_steps_refuses_campaign_and_codegen_with_the_reason():
    sc = get_scenario("quad-steps")
    with pytest.raises(CapabilityError, match="nothing is random"):
        campaign_plan(sc)
    with pytest.raises(CapabilityError, match="open loop"):
        flight_law(sc)
