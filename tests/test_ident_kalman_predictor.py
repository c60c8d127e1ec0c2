"""The Kalman predictor of the nonlinear rig (RigGreyBox predictor="kalman") and the
estimator replay it runs on (rotorlab.laws.replay), NumPy paths.

The compiled replay and the process-noise identification study run one numba compile
of the pendulum's EKF (20-45 s cold): tests/test_ident_kalman_compiled.py (compiled).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal
from typer.testing import CliRunner

from rotorlab.cli import app
from rotorlab.design import kalman
from rotorlab.errors import DimensionError, InvalidNamesError, ParameterError
from rotorlab.ident import (
    ExperimentLog,
    LinearGreyBox,
    RigGreyBox,
    process_noise_from_disturbance,
)
from rotorlab.ident.identify import read_noise
from rotorlab.laws import KalmanFilter
from rotorlab.laws.replay import replay_estimator
from rotorlab.modeling import linearize
from rotorlab.models import WheelPendulum

DT = 0.01


def test_replay_of_a_linear_kalman_filter_is_the_steady_state_predictor() -> None:
    """replay_estimator's rows are x̂[k|k-1]; from the steady covariance the time-varying
    filter is the steady-state predictor x̂+ = A x̂ + B u + L (y - C x̂), written by hand."""
    model = WheelPendulum()
    sys = linearize(model, model.equilibrium("down-down")).discretize(DT)
    Qw, Rv = np.diag([1e-8, 1e-8, 1e-4, 1e-4]), np.diag([1e-6, 2e-6])
    design = kalman(sys, Qw, Rv)
    kf = KalmanFilter(sys, Qw, Rv, design.P, form="predictor")
    rng = np.random.default_rng(0)
    y, u = rng.normal(size=(80, 2)) * 1e-2, rng.normal(size=(80, 1)) * 0.1
    E = replay_estimator(kf, y, u, fast=False)
    x, ref = np.zeros(4), []
    for k in range(80):
        ref.append(x)
        x = sys.A @ x + sys.B @ u[k] + design.L @ (y[k] - sys.C @ x)
    # the steady P is a fixed point of the filter's Riccati recursion to ~1e-12 relative
    np.testing.assert_allclose(E, np.array(ref), atol=1e-12)
    with pytest.raises(DimensionError):
        replay_estimator(kf, y, u[:10])


def test_process_noise_from_a_disturbance_is_the_zoh_input_covariance() -> None:
    """Qw = Gamma_d Qd Gamma_d^T against scipy.signal.cont2discrete's ZOH of (A, B_d)."""
    model = WheelPendulum()
    Qw = process_noise_from_disturbance(model, [[4e-4]], DT, channels=("tau_alpha",))
    lin = linearize(model, model.equilibrium("down-down"), disturbances=True)
    bd = lin.B[:, [1]]  # after the input u: tau_alpha
    _, G, *_ = signal.cont2discrete((lin.A, bd, np.eye(4), np.zeros((4, 1))), DT, method="zoh")
    # two matrix exponentials of the same block matrix (scipy's expm inside both):
    # round-off, scaled by the 1e-8 size of the smallest entries
    np.testing.assert_allclose(Qw, 4e-4 * G @ G.T, rtol=1e-9, atol=1e-20)
    both = process_noise_from_disturbance(model, np.diag([4e-4, 1e-4]), DT)
    assert both.shape == (4, 4) and np.all(np.linalg.eigvalsh(both) > -1e-18)
    with pytest.raises(InvalidNamesError, match="tau_gamma"):
        process_noise_from_disturbance(model, [[1.0]], DT, channels=("tau_gamma",))
    with pytest.raises(DimensionError):
        process_noise_from_disturbance(model, [[1.0]], DT)  # two channels: 2 x 2


def test_ekf_predictor_of_the_rig_is_the_linear_kalman_predictor_at_small_angles() -> None:
    """At angles of 1e-3 rad the pendulum is linear to ~1e-6 relative: the EKF one-step
    predictions of RigGreyBox(predictor="kalman") from the steady covariance equal
    LinearGreyBox's steady-state Kalman predictor (design.kalman on the ZOH
    linearization, 002 eq. 2.2) of the same parameters."""
    base = WheelPendulum()

    def build(p):
        m = WheelPendulum(base.params.replace(c1=p["c1"]))
        return linearize(m, m.equilibrium("down-down"))

    Qw = process_noise_from_disturbance(base, [[1e-4]], DT, channels=("tau_alpha",))
    Qw = Qw + 1e-10 * np.eye(4)
    Rv = np.eye(2) * 1e-6
    c1 = base.params.c1 * 1.1
    lg = LinearGreyBox(build, {"c1": c1}, noise=(Qw, Rv))
    P = kalman(build({"c1": c1}).discretize(DT), Qw, Rv).P
    rg = RigGreyBox(base, ["c1"], predictor="kalman", noise=(Qw, Rv, P), fast=False)
    rng = np.random.default_rng(3)
    t = np.arange(30) * DT  # the NumPy EKF: ~16 linearizations per sample
    log = ExperimentLog(
        t, 0.005 * np.cos(7 * t), rng.normal(size=(30, 2)) * 1e-3, ("u",), ("alpha", "beta")
    )
    a = rg.simulate([c1], log, np.zeros(4))
    b = lg.simulate([c1], log, np.zeros(4))
    # measured 3e-9 on 1.5e-3: the pendulum's cubic terms (~1e-6 relative) and RK4 against
    # the matrix exponential (~1e-10)
    np.testing.assert_allclose(a, b, atol=2e-8)
    assert np.max(np.abs(b)) > 3e-4  # the predictions are not trivially zero
    # the simulation-error predictor ignores the measurements: different
    sim = RigGreyBox(base, ["c1"]).simulate([c1], log, np.zeros(4))
    assert np.max(np.abs(sim - a)) > 1e-4


def test_kalman_predictor_options_are_checked(tmp_path) -> None:
    model = WheelPendulum()
    with pytest.raises(ParameterError, match="needs noise"):
        RigGreyBox(model, ["c1"], predictor="kalman")
    with pytest.raises(ParameterError, match="for predictor='kalman'"):
        RigGreyBox(model, ["c1"], noise=(np.eye(4), np.eye(2)))
    with pytest.raises(ParameterError, match="'simulation' or 'kalman'"):
        RigGreyBox(model, ["c1"], predictor="ekf")
    with pytest.raises(DimensionError, match="Rv must be 2 x 2"):
        RigGreyBox(model, ["c1"], predictor="kalman", noise=(np.eye(4), np.eye(3)))
    f = tmp_path / "noise.toml"
    f.write_text("Qw = [1e-8, 1e-8, 5e-4, 6e-4]\nRv = [[1.2e-6, 0.0], [0.0, 1.2e-6]]\n")
    Qw, Rv = read_noise(f, "pendulum")
    np.testing.assert_array_equal(Qw, np.diag([1e-8, 1e-8, 5e-4, 6e-4]))
    assert Rv.shape == (2, 2)
    f.write_text("Qw = [1e-8, 1e-8]\nRv = [1e-6, 1e-6]\n")
    with pytest.raises(ParameterError, match="Qw must be 4 x 4"):
        read_noise(f, "pendulum")
    f.write_text("Q = [1.0]\n")
    with pytest.raises(ParameterError, match="must hold Qw"):
        read_noise(f, "pendulum")
    log = tmp_path / "log.csv"
    log.write_text("t [s],u [N m],alpha [rad],beta [rad]\n0,0,0,0\n0.01,0,0,0\n")
    base = ["identify", "pendulum", str(log), "--free", "c1", "--out", str(tmp_path / "o")]
    r = CliRunner().invoke(app, [*base, "--predictor", "kalman"])
    assert r.exit_code == 2 and "needs --noise" in r.output
    r = CliRunner().invoke(app, [*base, "--predictor", "ukf"])
    assert r.exit_code == 2 and "--predictor must be" in r.output
