"""Issue 14: the EAGLE attitude loop of reference 000 (sections VIII-IX), scenario level.

The scenario flies the nonlinear 17-state EAGLE from RC sticks with the LQR and LQI laws
on a multiplicative steady-state Kalman filter; these tests pin 000's hover numbers, the
design's structure (controllability by SVD, observability with the gyro bias,
separation), the issue's goals and the parameter-mismatch study, on one shared run.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rotorlab.errors import ParameterError
from rotorlab.modeling import bifilar_inertia
from rotorlab.scenarios import campaign_plan, get_scenario
from rotorlab.scenarios.eagle import eagle_attitude, setup


@pytest.fixture(scope="module")
def S():
    return setup()


@pytest.fixture(scope="module")
def report(S, tmp_path_factory):
    out = tmp_path_factory.mktemp("eagle")
    return eagle_attitude(S, outdir=out, plots=True, campaign_runs=4), out


def test_hover_numbers_of_000(S):
    """000 "Closed-loop system": N_m C_T rho n_h^2 D^4 = m g with its tables (m = 1.85 kg,
    C_T = 0.1, rho = 1.225, D = 12 in); k1 = (V_max - V_min) K_v / 60, k2 = 1 / tau_m."""
    D = 12 * 0.0254
    n_h = math.sqrt(1.85 * 9.81 / (4 * 0.1 * 1.225 * D**4))
    k = S.model.attitude_constants()
    assert k.n_h == pytest.approx(n_h, rel=1e-14)
    assert n_h == pytest.approx(65.5077, abs=1e-4)
    assert k.k1 == pytest.approx((11.1 - 1.11) * 700 / 60, rel=1e-14)
    assert k.k2 == pytest.approx(1 / 0.035, rel=1e-14)
    assert S.hover_signal == pytest.approx(n_h / k.k1, rel=1e-14)


def test_design_structure(report):
    rep, _ = report
    a = rep["analysis"]
    assert a["controllability"]["continuous_rank"] == 9
    assert a["controllability"]["discrete_rank"] == 9
    assert a["observability_with_bias"]["full"] and a["observability_with_bias"]["rank"] == 12
    for kind in ("lqr", "lqi"):
        # separation principle: the whole loop's eigenvalues are the controller's, the
        # observer's and three at 1 (the bias states, neither controlled nor needed);
        # 1e-9: eigenvalues of a 27 x 27 non-normal matrix, distinct poles
        assert a["loops"][kind]["separation_error"] < 1e-9
    for kind in ("lqr", "lqi", "observer"):
        assert all(math.hypot(*p) < 1.0 for p in a["poles"][kind])


def test_goals_of_the_issue(report):
    """A 10 deg roll or pitch step from the sticks settles to 2 % in under 0.5 s with an
    overshoot under 10 %; the disturbance torque leaves no steady error with LQI."""
    rep, _ = report
    g = rep["goals"]
    assert all(g[k] for k in g if k.endswith(("0.5s", "10pct")))
    for kind in ("lqi", "lqr"):
        assert rep[kind]["backend"] == "compiled"
        assert rep[kind]["outcome"] == "completed"
    # measured 0.017 deg for LQI (the slow integral pole still decaying, plus the noise's
    # offset over a 3 s window) against 0.38 deg for LQR under 0.2 N m
    assert g["lqi_steady_error_deg"] < 0.05
    assert g["lqr_steady_error_deg"] > 0.2
    assert g["lqr_steady_error_deg"] > 10 * g["lqi_steady_error_deg"]


def test_filter_errors_stay_inside_their_3_sigma(report):
    rep, _ = report
    est = rep["lqi"]["estimation"]
    # the attitude, rate and bias errors are what the linear design predicts; the motor
    # speeds are not, after 18 s: the filter does not model the disturbance torque and
    # explains it by offsets of the differential speeds (-0.75 rev/s on x, outside 3σ)
    # and of the rates and gyro bias (inside 3σ, but visible in estimates.png)
    for group in ("attitude", "body_rates", "gyro_bias"):
        assert min(est[group]["inside_3sigma_pct"]) > 98.0, group


def test_mismatch_study(report):
    rep, _ = report
    st = rep["mismatch_study"]
    assert [lv["noise_scale"] for lv in st["levels"]] == [0.5, 1.0, 3.0]
    for lv in st["levels"]:
        assert lv["runs"] == 4 and 0.0 <= lv["success_rate"] <= 1.0
        q = lv["attitude_error_rms_deg_q05_q50_q95"]
        assert q[0] <= q[1] <= q[2]
    # more noise, more steady error (the medians)
    med = [lv["steady_error_deg_q05_q50_q95"][1] for lv in st["levels"]]
    assert med[0] < med[2]


def test_report_files_and_strict_json(report):
    rep, out = report
    data = json.loads((out / "report.json").read_text(), parse_constant=lambda c: 1 / 0)
    assert data["scenario"] == "eagle-attitude"
    names = {p.split("/")[-1] for p in rep["figures"]}
    assert names == {"attitude.png", "rates_motors.png", "estimates.png", "poles.png"}
    assert (out / "trajectory_lqi.csv").exists() and (out / "report.txt").exists()


def test_campaign_plan_varies_the_sourced_parameters():
    plan = campaign_plan(get_scenario("eagle-attitude"))
    for name in ("Ixx", "Iyy", "Izz", "C_T", "tau_m", "K_v", "m"):
        assert name in plan.varies
    assert plan.success == "success"


# ------------------------------------------------------------------ 000's inertia method
def test_bifilar_inertia_against_the_nonlinear_pendulum():
    """000 "Moments of inertia": I = m g d² T_n² / (16 π² L). Independent check: the exact
    bifilar geometry (the body rises by L - sqrt(L² - s²), s = d sin(θ/2)) integrated at a
    1° amplitude; its measured period fed to the formula gives I back."""
    m, d, L, g, I_true = 1.85, 0.3, 1.2, 9.81, 0.021

    def rhs(t, x):
        th, w = x
        s2 = d**2 * np.sin(th / 2) ** 2
        # dV/dθ of V = m g (L - sqrt(L² - s²)), ds²/dθ = d² sin(θ/2) cos(θ/2)
        dV = m * g * (d**2 * np.sin(th / 2) * np.cos(th / 2)) / (2 * np.sqrt(L**2 - s2))
        return [w, -dV / I_true]

    sol = solve_ivp(rhs, (0, 20), [math.radians(1.0), 0.0], rtol=1e-11, atol=1e-13,
                    dense_output=True)  # fmt: skip
    t = np.linspace(0, 20, 200001)
    th = sol.sol(t)[0]
    up = np.nonzero((th[:-1] < 0) & (th[1:] >= 0))[0]
    tc = t[up] - th[up] * (t[up + 1] - t[up]) / (th[up + 1] - th[up])
    T = float(np.mean(np.diff(tc)))
    # 2e-4: the 1° amplitude lengthens the period by θ0²/16 (2e-5) and I by twice that,
    # plus the zero-crossing interpolation (1e-7 s over 20 s)
    assert bifilar_inertia(m, d, T, L, g=g) == pytest.approx(I_true, rel=2e-4)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, True, "1"])
def test_bifilar_inertia_refuses_bad_numbers(bad):
    with pytest.raises(ParameterError):
        bifilar_inertia(1.0, bad, 1.0, 1.0)
