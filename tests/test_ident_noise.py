"""rotorlab.ident.noise: measurement covariance from a rest log, process noise by ALS."""

from __future__ import annotations

import numpy as np
import pytest

from rotorlab.design import kalman
from rotorlab.errors import DomainError, ParameterError
from rotorlab.ident import ExperimentLog, encoders_002
from rotorlab.ident.experiments import measure_log
from rotorlab.ident.noise import (
    autocovariance_least_squares,
    kalman_from_log,
    measurement_covariance,
)
from rotorlab.modeling import linearize
from rotorlab.models import WheelPendulum

H = 0.01
QW = np.array([[4e-4]])  # (0.02 N m)^2 torque noise on the first arm
RV = np.diag([1e-6, 4e-6])  # rad^2


def pendulum_d():
    model = WheelPendulum()
    return linearize(model, model.equilibrium("down-down")).discretize(H)


def simulated_log(seed: int, K: int = 30000):
    """The linear pendulum at rest, driven by torque noise, measured with noise."""
    sys = pendulum_d()
    rng = np.random.default_rng(seed)
    G = sys.B
    x = np.zeros(4)
    w = rng.normal(size=(K, 1)) * np.sqrt(QW[0, 0])
    v = rng.normal(size=(K, 2)) * np.sqrt(np.diag(RV))
    y = np.empty((K, 2))
    for k in range(K):
        y[k] = sys.C @ x + v[k]
        x = sys.A @ x + G @ w[k]
    t = np.arange(K) * H
    return sys, ExperimentLog(t, np.zeros((K, 1)), y, ("u",), ("alpha", "beta"), name="rest")


def test_measurement_covariance_of_a_rest_log() -> None:
    t = np.arange(6000) * H  # a minute at rest: the exact outputs are the rest angles
    exact = ExperimentLog(t, np.zeros((6000, 1)), np.zeros((6000, 2)), ("u",), ("alpha", "beta"))
    sensor = encoders_002(noise_std=2e-3, drift=1e-7)
    log = measure_log(exact, sensor, np.random.default_rng(0))
    R = measurement_covariance(log)
    q = 2 * np.pi / 4096
    expected = 2e-3**2 + q**2 / 12  # white noise plus the quantization's q^2/12
    # 6000 differences: the estimate's sampling error is sqrt(3/6000) = 2.2 %; 7 % is 3 sigma
    np.testing.assert_allclose(np.diag(R), expected, rtol=0.07)
    assert abs(R[0, 1]) < 0.07 * expected  # independent channels
    # the detrended sample covariance lets the drift's wander in (q T / 15 ~ 4e-7 rad^2,
    # 10 % here): it is the method for a sensor that does not drift
    still = measure_log(exact, encoders_002(noise_std=2e-3, drift=0.0), np.random.default_rng(0))
    Rd = measurement_covariance(still, method="detrend")
    np.testing.assert_allclose(np.diag(Rd), expected, rtol=0.06)  # 1.8 % sampling error
    with pytest.raises(ParameterError):
        measurement_covariance(log, method="quadratic")


def test_als_recovers_known_covariances_and_the_kalman_gain() -> None:
    sys, log = simulated_log(1)
    # a deliberately wrong starting filter: process noise 100x too large, R 10x too small
    L0 = kalman(sys, QW * 100, RV / 10, G=sys.B).L
    design, cov = kalman_from_log(sys, L0, log, G=sys.B, lags=20)
    # 30000 samples, refined from the wrong start (3 passes): over seeds 0-5 the estimate
    # of Qw scatters by ~3 % near the optimal gain (45 % from this start without the
    # refinement); 15 % on Qw, 5 % on Rv (seen directly in the innovations)
    np.testing.assert_allclose(cov.Qw, QW, rtol=0.15)
    np.testing.assert_allclose(np.diag(cov.Rv), np.diag(RV), rtol=0.05)
    best = kalman(sys, QW, RV, G=sys.B)
    # the gain from the estimated covariances is close to the true optimal gain
    assert np.linalg.norm(design.L - best.L) < 0.1 * np.linalg.norm(best.L)
    # and far closer than the starting gain was
    assert np.linalg.norm(design.L - best.L) < 0.3 * np.linalg.norm(L0 - best.L)


def test_als_full_matrices_and_errors() -> None:
    sys, log = simulated_log(2, K=20000)
    L0 = kalman(sys, QW, RV, G=sys.B).L
    cov = autocovariance_least_squares(sys, L0, log.y, G=sys.B, lags=20, diagonal=False)
    assert np.all(np.linalg.eigvalsh(cov.Rv) >= 0)  # projected onto the PSD cone
    np.testing.assert_allclose(np.diag(cov.Rv), np.diag(RV), rtol=0.08)
    with pytest.raises(ParameterError, match="Schur stable"):
        autocovariance_least_squares(sys, np.zeros((4, 2)) - 10.0, log.y, G=sys.B)
    model = WheelPendulum()
    cont = linearize(model, model.equilibrium("down-down"))
    with pytest.raises(DomainError):
        autocovariance_least_squares(cont, L0, log.y)


def test_eagle_sensor_covariances_from_a_hover_log() -> None:
    """000's EAGLE at hover: every sensor's noise variance recovered from a one-minute log.

    Hover (hover_state, hover_input) is an exact equilibrium, so the true outputs are
    constant and each sensor of eagle_sensors() measures them sample by sample.
    """
    from rotorlab.models import EagleQuadcopter
    from rotorlab.sim import eagle_sensors

    model = EagleQuadcopter()
    x, u = model.hover_state((0.0, 0.0, 1.0)), model.hover_input()
    assert np.max(np.abs(model.f(x, u))) < 1e-9
    K, dt = 12000, 0.005  # one minute at the 200 Hz law rate
    y = np.tile(model.h(x, u), (K, 1))
    t = np.arange(K) * dt
    log = ExperimentLog(t, np.tile(u, (K, 1)), y, tuple(model.inputs), tuple(model.outputs))
    rng = np.random.default_rng(0)
    for sensor in eagle_sensors():
        sensed = measure_log(log, sensor, rng)
        q = 0.0 if sensor.quantization is None else float(np.max(sensor.quantization))
        want = np.asarray(sensor.variance) + q**2 / 12  # quantization's q^2/12
        method = "robust" if sensor.name == "sonar" else "difference"  # 2 % outliers
        R = measurement_covariance(sensed, sensor.outputs, method=method)
        # sampling error of 12000 differences ~ 2 %; the camera's 5 % dropouts (held
        # samples) bias the difference estimate low by ~5 %: 10 % covers all
        np.testing.assert_allclose(np.diag(R), want, rtol=0.10, err_msg=sensor.name)
    sonar = measure_log(log, eagle_sensors()[1], rng)
    bad = measurement_covariance(sonar, ("z",))  # outliers of 0 or 5 m wreck the plain one
    assert bad[0, 0] > 100 * 1e-4
