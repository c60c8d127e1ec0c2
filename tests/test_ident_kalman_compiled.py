"""The compiled EKF replay and the Kalman-predictor identification under process noise.

One numba compile of the wheel pendulum's EKF kernel and its replay driver (about 45 s
on a cold cache, 20 s after a source change, then loaded from the disk cache in ~1 s):
``make test-compiled``. The NumPy paths are tests/test_ident_kalman_predictor.py; the
seeded study (30 trials at two torque levels) is bench/ident_kalman.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from rotorlab.ident import (
    RigGreyBox,
    cosine_experiment,
    encoders_002,
    estimate,
    process_noise_from_disturbance,
    run_experiment,
)
from rotorlab.ident.experiments import measure_log
from rotorlab.laws import ExtendedKalmanFilter
from rotorlab.laws.replay import replay_estimator
from rotorlab.models import WheelPendulum
from rotorlab.models.pendulum import WheelPendulumParams
from rotorlab.sim import RK4, StepDisturbance

pytestmark = pytest.mark.compiled

DT = 0.01
FREE = ("L2", "c1", "c2")


def test_compiled_replay_equals_the_numpy_ekf() -> None:
    model = WheelPendulum()
    ekf = ExtendedKalmanFilter(
        model, DT, np.eye(4) * 1e-6, np.eye(2) * 1e-6, [0.1, -0.2, 0.0, 0.5], np.eye(4) * 1e-4,
        integrator=RK4(DT / 4), form="predictor",
    )  # fmt: skip
    rng = np.random.default_rng(0)
    y = rng.normal(size=(40, 2)) * 0.05
    u = 0.1 * np.cos(7 * np.arange(40) * DT)[:, None]
    fast = replay_estimator(ekf, y, u, fast=True)
    slow = replay_estimator(ekf, y, u, fast=False)
    # both take complex-step Jacobians; the kernels' sums in NumPy's order (see
    # tests/test_ekf_ukf_kernels.py): round-off
    np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=1e-13)


def _truth() -> WheelPendulumParams:
    d = WheelPendulumParams()
    return d.replace(L2=d.L2 * 0.97, c1=d.c1 * 1.08, c2=d.c2 * 1.25)


def test_kalman_predictor_beats_simulation_error_under_a_random_torque() -> None:
    """The pendulum pushed by a random torque on the first arm (0.02 N m standard
    deviation, held per 10 ms sample), cosines at 7 and 16 rad/s (5 s, 0.1 N m), 002-like
    encoders without drift. Over seeds 0-3 the Kalman predictor's estimates are closer
    to the truth than the simulation error's (measured RMS relative errors, simulation
    -> Kalman: L2 0.47 % -> 0.17 %, c1 1.1 % -> 1.1 %, c2 51 % -> 12 %; the simulation
    error blames the torque's random walk on c2, the weakest parameter; more trials in
    bench/ident_kalman.py)."""
    truth = _truth()
    plant = WheelPendulum(truth)
    want = np.array([getattr(truth, n) for n in FREE])
    sd = 0.02
    q = 2 * np.pi / 4096
    Rv = np.eye(2) * (1e-3**2 + q**2 / 12)  # encoders_002: white noise plus quantization
    Qw = process_noise_from_disturbance(WheelPendulum(), [[sd**2]], DT, channels=("tau_alpha",))
    err = {"simulation": [], "kalman": []}
    for seed in range(4):
        rng = np.random.default_rng(seed)
        logs = []
        for w in (7.0, 16.0):
            e = cosine_experiment(plant, w, amplitude=0.1, t_final=5.0)
            torque = StepDisturbance(("tau_alpha",), e.t, rng.normal(size=(e.t.size, 1)) * sd)
            exact = run_experiment(plant, e, integrator=RK4(DT / 4), disturbances=[torque])
            logs.append(measure_log(exact, encoders_002(drift=0.0), rng))
        sim = estimate(RigGreyBox(WheelPendulum(), FREE), logs, x0="zero")
        kal = estimate(
            RigGreyBox(WheelPendulum(), FREE, predictor="kalman", noise=(Qw, Rv)),
            logs,
            x0="zero",
            covariance="white",  # the innovations are white
        )
        assert kal.success
        err["simulation"].append(sim.theta / want - 1)
        err["kalman"].append(kal.theta / want - 1)
    rms = {k: np.sqrt(np.mean(np.array(v) ** 2, axis=0)) for k, v in err.items()}
    # L2 and c2: the Kalman predictor at least 2x closer (measured 2.8x and 4.2x); c1 alike
    assert np.all(rms["kalman"][[0, 2]] < 0.5 * rms["simulation"][[0, 2]]), rms
    assert rms["kalman"][1] < 1.5 * rms["simulation"][1], rms
    assert rms["kalman"][0] < 0.005 and rms["kalman"][2] < 0.3, rms
