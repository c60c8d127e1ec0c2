"""Initial states estimated with the parameters (rotorlab.ident.estimate's ``free_x0``).

Experiments that do not start at rest: the pendulum released with unknown angles and
rates. With the initial states free the parameters are recovered; with them fixed
(at zero, or at the first measurement with zero rates) the parameters absorb the free
response and are biased by many standard errors.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from rotorlab.errors import InvalidNamesError, ParameterError
from rotorlab.ident import (
    ExperimentLog,
    RigGreyBox,
    cosine_experiment,
    drop_test_model_002,
    encoders_002,
    estimate,
    initial_state_fit,
    simulate_outputs,
)
from rotorlab.ident.experiments import measure_log
from rotorlab.ident.identify import identify
from rotorlab.ident.rigs import params_toml
from rotorlab.models import WheelPendulum
from rotorlab.models.pendulum import WheelPendulumParams

FREE = ("L2", "c1", "c2")
STATES = ("alpha", "beta", "alpha_dot", "beta_dot")
#: The unknown initial states of the two experiments (rad, rad, rad/s, rad/s).
X0_TRUE = (np.array([0.05, -0.3, 0.0, 1.0]), np.array([-0.1, 0.2, 0.5, 0.0]))


def _truth() -> WheelPendulumParams:
    d = WheelPendulumParams()
    return d.replace(L2=d.L2 * 0.97, c1=d.c1 * 1.08, c2=d.c2 * 1.25)


@pytest.fixture(scope="module")
def logs() -> list[ExperimentLog]:
    truth = _truth()
    plant = WheelPendulum(truth)
    out = []
    for w, x0 in zip((7.0, 16.0), X0_TRUE, strict=True):
        e = cosine_experiment(plant, w, amplitude=0.1, t_final=3.0)
        y = simulate_outputs(plant, truth, e.u, x0, e.dt)
        out.append(ExperimentLog(e.t, e.u, y, ("u",), ("alpha", "beta"), name=e.name))
    return out


def _want() -> np.ndarray:
    t = _truth()
    return np.array([getattr(t, n) for n in FREE])


def test_free_initial_states_recover_parameters_fixed_ones_bias_them(logs) -> None:
    gb = RigGreyBox(WheelPendulum(), FREE)
    want = _want()
    est = estimate(gb, logs, x0="zero", free_x0=STATES)
    # noise-free data from the same integrator: the optimizer's tolerance
    np.testing.assert_allclose(est.theta, want, rtol=1e-6)
    np.testing.assert_allclose(np.concatenate(X0_TRUE), est.x0_values, atol=1e-7)
    assert est.x0_names[:2] == ("x0[alpha]@cos7", "x0[beta]@cos7")
    assert est.x0_names[-1] == "x0[beta_dot]@cos16" and len(est.x0_names) == 8
    assert est.x0_units["x0[beta_dot]@cos16"] == "rad/s"
    assert est.initial_state_value("x0[alpha_dot]@cos16") == pytest.approx(0.5, abs=1e-7)
    np.testing.assert_allclose(est.initial_states[1], X0_TRUE[1], atol=1e-7)
    # the parameter table holds the physical parameters only
    assert est.names == FREE and est.covariance.shape == (3, 3)
    assert est.joint_covariance.shape == (11, 11)
    d = est.to_dict()
    assert set(d["parameters"]) == set(FREE)
    assert d["initial_states"]["x0[beta]@cos7"]["unit"] == "rad"
    # fixed at zero, the parameters are biased (measured: L2 -14 %, c1 -36 %, c2 driven
    # to its bound 0): the free response is fitted as damping and a shorter arm
    zero = estimate(gb, logs, x0="zero")
    bias = zero.theta / want - 1
    assert abs(bias[0]) > 0.10 and abs(bias[1]) > 0.30 and bias[2] < -0.9
    # fixed at the measured angles with zero rates: still biased (measured: c1 +15 %,
    # c2 +44 %)
    meas = estimate(gb, logs, x0="measured")
    assert np.max(np.abs(meas.theta / want - 1)) > 0.3
    # free rates only, from the measured angles (which are exact here): also exact
    rates = estimate(gb, logs, x0="measured", free_x0=("alpha_dot", "beta_dot"))
    np.testing.assert_allclose(rates.theta, want, rtol=1e-6)


def test_free_initial_states_with_noise_are_within_their_intervals(logs) -> None:
    """With 002-like encoder noise (no drift: white residuals, greyest's covariance)."""
    rng = np.random.default_rng(0)
    noisy = [measure_log(log, encoders_002(drift=0.0), rng) for log in logs]
    gb = RigGreyBox(WheelPendulum(), FREE)
    want = _want()
    est = estimate(gb, noisy, x0="zero", free_x0=STATES, covariance="white")
    z = (est.theta - want) / est.std_errors
    # measured z = (1.6, 0.4, -0.7); 3.5 sigma leaves room for the seed
    assert np.all(np.abs(z) < 3.5), z
    zx = (est.x0_values - np.concatenate(X0_TRUE)) / est.x0_std_errors
    assert np.all(np.abs(zx) < 3.5), zx
    fixed = estimate(gb, noisy, x0="zero", covariance="white")
    zf = (fixed.theta - want) / fixed.std_errors
    assert np.max(np.abs(zf)) > 10, zf  # measured: |z| up to 28


def test_linear_grey_box_drop_test_with_unknown_release_rate() -> None:
    """002's drop-test model released with an unknown rate: beta_dot(0) estimated."""
    true = drop_test_model_002(L2=0.0912, c2_over_m2=0.0009)
    t = np.arange(0, 3, 0.01)
    log = ExperimentLog(t, np.zeros_like(t), np.zeros_like(t), ("u",), ("beta",), name="drop")
    log = log.replace(y=true.simulate(true.initial, log, np.array([0.5, -0.8])))
    est = estimate(drop_test_model_002(), [log], free_x0=("beta_dot",))
    np.testing.assert_allclose(est.theta, [0.0912, 0.0009], rtol=1e-6)
    assert est.x0_names == ("x0[beta_dot]@drop",) and est.x0_units["x0[beta_dot]@drop"] == "rad/s"
    assert est.x0_values[0] == pytest.approx(-0.8, abs=1e-6)
    biased = estimate(drop_test_model_002(), [log])  # beta_dot(0) taken as 0
    assert abs(biased.theta[1] / 0.0009 - 1) > 0.05


def test_free_x0_errors(logs) -> None:
    gb = RigGreyBox(WheelPendulum(), FREE)
    with pytest.raises(InvalidNamesError, match=r"no state\(s\) \['gamma'\]"):
        estimate(gb, logs, free_x0=("gamma",))
    with pytest.raises(InvalidNamesError, match="string"):
        estimate(gb, logs, free_x0="alpha")
    with pytest.raises(InvalidNamesError, match="not given"):
        estimate(gb, logs, free_x0={"cos99": ("alpha",)})
    with pytest.raises(InvalidNamesError, match="not free"):
        estimate(gb, logs, free_x0=("alpha",), x0_bounds={"beta": (-1.0, 1.0)})
    with pytest.raises(ParameterError, match="x0_bounds"):
        estimate(gb, logs, free_x0=("alpha",), x0_bounds={"alpha": (0.1, 1.0)})  # 0 outside


def test_identify_estimates_training_and_validation_initial_states(logs) -> None:
    """identify(): initial states per training log, and per validation log with the
    parameters fixed (MATLAB compare's estimated initial condition)."""
    truth = _truth()
    plant = WheelPendulum(truth)
    e = cosine_experiment(plant, 12.0, amplitude=0.1, t_final=2.0)
    xv = np.array([0.02, 0.1, -0.4, 0.3])
    val = ExperimentLog(
        e.t, e.u, simulate_outputs(plant, truth, e.u, xv, e.dt), ("u",), ("alpha", "beta"),
        name="val",
    )  # fmt: skip
    start = WheelPendulumParams()
    res = identify("pendulum", logs, FREE, validate=[val], initial=start, highpass=False,
                   free_x0=STATES)  # fmt: skip
    # c2 (7e-6 N m s, the weakest determined parameter) stops 1.03e-6 relative from the
    # truth at the optimizer's tolerance from this start: 1e-5
    np.testing.assert_allclose(res.estimate.theta, _want(), rtol=1e-5)
    assert res.validation[0].fit == pytest.approx([100.0, 100.0], abs=1e-3)
    fitted = initial_state_fit(res_gb(), res.estimate.theta, val, STATES)
    np.testing.assert_allclose(fitted, xv, atol=1e-6)
    text = res.text()
    assert "x0[beta_dot]@cos16" in text and "free alpha,beta,alpha_dot,beta_dot" in text
    toml = params_toml(res.estimate, tied=res.tied)
    assert '"x0[alpha]@cos7" = ' in toml and "[identification.initial_states]" in toml
    import tomllib

    table = tomllib.loads(toml)["identification"]
    assert table["predictor"] == "simulation"
    # true 0; measured -1.4e-5 rad/s: correlated with c2, which stops 1e-6 off (above)
    assert table["initial_states"]["x0[beta_dot]@cos16"] == pytest.approx(0.0, abs=1e-4)
    assert json.dumps(res.report())  # JSON-serializable with the initial states


def res_gb() -> RigGreyBox:
    return RigGreyBox(WheelPendulum(), FREE)
