"""rotorlab.ident grey-box prediction-error estimation (reference 002 chapter 2)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from rotorlab.errors import InvalidNamesError, ParameterError
from rotorlab.ident import (
    TIES_002,
    ExperimentLog,
    LinearGreyBox,
    RigGreyBox,
    autocorrelation,
    compare,
    cosine_experiment,
    drop_test_model_002,
    encoders_002,
    estimate,
    first_arm_model_002,
    highpass_002,
    nrmse_fit,
    simulate_outputs,
)
from rotorlab.ident.experiments import measure_log
from rotorlab.linear import StateSpace
from rotorlab.models import WheelPendulum
from rotorlab.models.pendulum import WheelPendulumParams

SIX = ("L1", "L2", "m1", "m2", "c1", "c2")
TRAIN_002 = (4.0, 7.0, 12.0, 16.0, 45.0, 70.0)  # 002 sect. 2.6, rad/s


def true_pendulum() -> WheelPendulumParams:
    """A "true" rig 4-25 % away from the defaults, with J1 = m1 L1^2 (002's structure)."""
    d = WheelPendulumParams()
    v = {
        "L1": d.L1 * 1.04,
        "L2": d.L2 * 0.97,
        "m1": d.m1 * 1.06,
        "m2": d.m2 * 0.92,
        "c1": d.c1 * 1.08,
        "c2": d.c2 * 1.25,
    }
    return d.replace(**v, J1=v["m1"] * v["L1"] ** 2)


def exact_logs(params, freqs=TRAIN_002, t_final=5.0) -> list[ExperimentLog]:
    plant = WheelPendulum(params)
    logs = []
    for w in freqs:
        e = cosine_experiment(plant, w, amplitude=0.1, t_final=t_final)
        y = simulate_outputs(plant, params, e.u, e.x0, e.dt)
        logs.append(ExperimentLog(e.t, e.u, y, ("u",), ("alpha", "beta"), name=e.name))
    return logs


def test_free_names_ties_and_bounds_are_checked() -> None:
    model = WheelPendulum()
    with pytest.raises(InvalidNamesError, match=r"no parameter\(s\) \['L3'\]"):
        RigGreyBox(model, ["L1", "L3"])
    with pytest.raises(InvalidNamesError, match="tied"):
        RigGreyBox(model, ["J1", "m1"], ties=TIES_002)
    with pytest.raises(InvalidNamesError, match="not free"):
        RigGreyBox(model, ["L1"], initial={"m1": 0.3})
    with pytest.raises(InvalidNamesError, match="no output"):
        RigGreyBox(model, ["L1"], outputs=["gamma"])
    gb = RigGreyBox(model, ["L1", "c1"])
    # L1 is positive=True (strictly > 0): a floor just above 0; c1 has minimum 0
    assert 0 < gb.lower[0] < 1e-6 and gb.lower[1] == 0.0
    assert np.all(np.isinf(gb.upper))
    gb = RigGreyBox(model, ["L1"], bounds={"L1": (0.05, 0.2)})
    assert (gb.lower[0], gb.upper[0]) == (0.05, 0.2)
    with pytest.raises(ParameterError, match="inside the bounds"):
        RigGreyBox(model, ["L1"], bounds={"L1": (0.2, 0.3)})
    p = RigGreyBox(model, ["m1", "L1"], ties=TIES_002).params([0.3, 0.12])
    assert p.J1 == pytest.approx(0.3 * 0.12**2)


def test_six_parameters_recovered_from_noise_free_data() -> None:
    """002 sect. 2.6 on exact data: from 002's initial guesses to the truth, 1e-6 relative."""
    truth = true_pendulum()
    logs = exact_logs(truth)
    gb = RigGreyBox(WheelPendulum(WheelPendulumParams.initial_estimates()), SIX, ties=TIES_002)
    est = estimate(gb, logs, prefilter=highpass_002(), x0="zero")
    assert est.success
    want = np.array([getattr(truth, n) for n in SIX])
    # the data come from the same integrator: only the optimizer's tolerance (1e-10) and
    # the conditioning of the six parameters (c2 is the weakest, se/c2 ~ 6 % with noise)
    np.testing.assert_allclose(est.theta, want, rtol=1e-6)
    assert est.params.J1 == pytest.approx(truth.J1, rel=1e-6)
    for c in est.fits:
        np.testing.assert_allclose(c.fit, 100.0, atol=1e-3)
    d = est.to_dict()
    assert set(d["parameters"]) == set(SIX) and d["parameters"]["L1"]["unit"] == "m"
    assert np.allclose(np.diag(est.correlation), 1.0)


def test_linear_grey_box_simulation_matches_scipy() -> None:
    """LinearGreyBox's ZOH simulation against scipy.signal.cont2discrete + dlsim."""
    gb = first_arm_model_002()
    t = np.arange(0, 2, 0.01)
    u = 0.1 * np.cos(7 * t)
    log = ExperimentLog(t, u, np.zeros_like(t), ("u",), ("alpha",))
    x0 = np.array([0.05, -0.3])
    y = gb.simulate(gb.initial, log, x0)
    sys = gb.system(gb.initial)
    A, B, C, D, _ = signal.cont2discrete((sys.A, sys.B, sys.C, sys.D), 0.01, method="zoh")
    _, y_ref, _ = signal.dlsim((A, B, C, D, 0.01), u, x0=x0)
    np.testing.assert_allclose(y, y_ref, rtol=1e-10, atol=1e-13)


def test_drop_test_fit_002() -> None:
    """002 sect. 2.2's reduced model fitted to its own drop response: exact recovery, and
    its printed period T = 0.595 s gives L2 = g (T / 2 pi)^2 = 0.0880 m (002 prints 0.089)."""
    assert 9.81 * (0.595 / (2 * np.pi)) ** 2 == pytest.approx(0.08797, abs=1e-5)
    true = drop_test_model_002(L2=0.0912, c2_over_m2=0.0009)
    t = np.arange(0, 5, 0.01)
    log = ExperimentLog(t, np.zeros_like(t), np.zeros_like(t), ("u",), ("beta",), name="drop")
    y = true.simulate(true.initial, log, np.array([0.5, 0.0]))
    log = log.replace(y=y)
    est = estimate(drop_test_model_002(), [log])  # x0 measured: beta(0) = 0.5, at rest
    np.testing.assert_allclose(est.theta, [0.0912, 0.0009], rtol=1e-6)


def test_nrmse_fit_is_matlab_compare() -> None:
    rng = np.random.default_rng(1)
    y = rng.normal(size=(200, 2))
    yh = y + 0.1 * rng.normal(size=(200, 2))
    manual = 100 * (1 - np.linalg.norm(y - yh, axis=0) / np.linalg.norm(y - y.mean(0), axis=0))
    np.testing.assert_allclose(nrmse_fit(y, yh), manual)
    assert nrmse_fit(y[:, 0], y[:, 0]) == 100.0
    np.testing.assert_allclose(nrmse_fit(y, np.tile(y.mean(0), (200, 1))), 0.0, atol=1e-12)
    r = autocorrelation(rng.normal(size=4000), 20)
    assert r[0] == 1.0 and np.all(np.abs(r[1:]) < 4 / np.sqrt(4000))  # white: ~N(0, 1/K)


def test_compare_and_log_errors() -> None:
    gb = RigGreyBox(WheelPendulum(), ["c1"])
    t = np.arange(0, 0.5, 0.01)
    log = ExperimentLog(t, np.zeros_like(t), np.zeros_like(t), ("u",), ("alpha",), name="a")
    with pytest.raises(InvalidNamesError, match=r"no output column\(s\) \['beta'\]"):
        estimate(gb, [log])
    ok = exact_logs(WheelPendulum().params, freqs=(7.0,), t_final=1.0)
    (c,) = compare(gb, gb.initial, ok, x0="zero")
    np.testing.assert_allclose(c.fit, 100.0)
    with pytest.raises(ParameterError, match="x0 must be"):
        estimate(gb, ok, x0="rest")


def test_reduced_first_arm_model_identifies_from_alpha_only() -> None:
    """002 sect. 2.5's structure: the first-arm model (L1, m1, c1) fitted on alpha alone."""
    truth = first_arm_model_002(L1=0.12, m1=0.25, c1=0.2)
    t = np.arange(0, 5, 0.01)
    logs = []
    for w in (7.0, 34.0, 70.0):  # 002's training frequencies of sect. 2.5
        u = 0.1 * np.cos(w * t)
        log = ExperimentLog(t, u, np.zeros_like(t), ("u",), ("alpha",), name=f"cos{w:g}")
        logs.append(log.replace(y=truth.simulate(truth.initial, log, np.zeros(2))))
    est = estimate(first_arm_model_002(), logs, x0="zero")
    np.testing.assert_allclose(est.theta, [0.12, 0.25, 0.2], rtol=1e-6)


def test_custom_linear_grey_box_refuses_discrete() -> None:
    def build(p):
        return StateSpace([[-p["a"]]], [[1.0]], [[1.0]], [[0.0]], dt=0.1)

    with pytest.raises(ParameterError, match="continuous"):
        LinearGreyBox(build, {"a": 1.0})


@pytest.mark.slow
def test_intervals_cover_the_truth_with_002_like_noise() -> None:
    """95 % intervals over seeded noise trials (the bench runs 100: bench/ident.py).

    002-like noise: quantized, white and drifting encoders (encoders_002), the drift
    seen through the high-pass filter; the default covariance is the sandwich one.

    8 trials x 6 parameters = 48 intervals: with a true 95 % coverage, fewer than 42
    covered (87.5 %) has probability 1.3 % (binomial), so the threshold is 42.
    """
    truth = true_pendulum()
    logs = exact_logs(truth)
    gb = RigGreyBox(WheelPendulum(WheelPendulumParams.initial_estimates()), SIX, ties=TIES_002)
    want = np.array([getattr(truth, n) for n in SIX])
    covered, z = 0, []
    for seed in range(8):
        rng = np.random.default_rng(seed)
        noisy = [measure_log(log, encoders_002(), rng) for log in logs]
        est = estimate(gb, noisy, prefilter=highpass_002(), x0="zero")
        lo, hi = est.interval(0.95)
        covered += int(np.sum((lo <= want) & (want <= hi)))
        z.append((est.theta - want) / est.std_errors)
    assert covered >= 42
    # the reported standard errors are the spread of the estimates (within sampling error)
    spread = np.std(np.array(z), axis=0)
    assert np.all((spread > 0.4) & (spread < 2.0))


def test_newey_west_meat_against_a_direct_sum() -> None:
    """The sandwich's middle term against the double sum it stands for (one experiment)."""
    from rotorlab.ident.pem import _long_run_covariance

    rng = np.random.default_rng(2)
    K, width, p, lag = 30, 2, 3, 4
    J = rng.normal(size=(K * width, p))
    r = rng.normal(size=K * width)
    S = _long_run_covariance(J, r, [K * width], [width], lag)
    ref = np.zeros((p, p))
    for j in range(width):
        g = J[j::width] * r[j::width, None]
        for a in range(K):
            for b in range(K):
                ell = abs(a - b)
                if ell <= lag:
                    ref += (1 - ell / (lag + 1)) * np.outer(g[a], g[b])
    np.testing.assert_allclose(S, ref, rtol=1e-12)


def _first_order(p):
    return StateSpace([[-p["a"]]], [[p["b"]]], [[1.0]], [[0.0]], inputs=("u",), outputs=("y",))


def test_kalman_predictor_grey_box_matches_python_control() -> None:
    """002 eq. 2.2's predictor: the gain from python-control's dlqe, the predictions from
    a hand-written loop."""
    import control

    dt, Qw, Rv = 0.01, np.array([[0.04]]), np.array([[1e-4]])
    gb = LinearGreyBox(_first_order, {"a": 2.0, "b": 3.0}, noise=(Qw, Rv))
    rng = np.random.default_rng(4)
    t = np.arange(500) * dt
    u = np.sign(np.sin(3 * t))
    y = rng.normal(size=500) * 0.01
    log = ExperimentLog(t, u, y, ("u",), ("y",))
    phi, gam = np.exp(-2.0 * dt), 3.0 * (1 - np.exp(-2.0 * dt)) / 2.0
    L_ctrl, _, _ = control.dlqe(phi, 1.0, 1.0, Qw, Rv)  # python-control's predictor gain
    L = float(np.asarray(L_ctrl).ravel()[0])
    x, ref = 0.0, []
    for k in range(500):
        ref.append(x)
        x = phi * x + gam * u[k] + L * (y[k] - x)
    np.testing.assert_allclose(gb.simulate(gb.initial, log, np.zeros(1))[:, 0], ref, atol=1e-12)


def test_prediction_error_beats_output_error_with_process_noise() -> None:
    """With a strong process disturbance, the predictor's residuals are white and its
    estimate tight; the simulation error's residuals carry the disturbance."""
    dt, a, b = 0.01, 2.0, 3.0
    Qw, Rv = np.array([[0.02]]), np.array([[1e-6]])
    phi, gam = np.exp(-a * dt), b * (1 - np.exp(-a * dt)) / a
    rng = np.random.default_rng(8)
    K = 4000
    t = np.arange(K) * dt
    u = np.sign(np.sin(2.0 * t))
    x, y = 0.0, np.empty(K)
    for k in range(K):
        y[k] = x + rng.normal() * 1e-3
        x = phi * x + gam * u[k] + rng.normal() * np.sqrt(Qw[0, 0])
    log = ExperimentLog(t, u, y, ("u",), ("y",))
    pem = estimate(LinearGreyBox(_first_order, {"a": 1.0, "b": 1.0}, noise=(Qw, Rv)), [log])
    oe = estimate(LinearGreyBox(_first_order, {"a": 1.0, "b": 1.0}), [log])
    assert np.all(np.abs(pem.theta - [a, b]) < 3 * pem.std_errors)
    assert np.all(pem.std_errors < oe.std_errors)
    r_pem = autocorrelation(_pred_residual(pem, log), 5)
    assert np.all(np.abs(r_pem[1:]) < 4 / np.sqrt(K))  # white innovations


def _pred_residual(est, log):
    gb = LinearGreyBox(
        _first_order, dict(zip(est.names, est.theta, strict=True)),
        noise=(np.array([[0.02]]), np.array([[1e-6]])),
    )  # fmt: skip
    return log.y[:, 0] - gb.simulate(gb.initial, log, np.zeros(1))[:, 0]
