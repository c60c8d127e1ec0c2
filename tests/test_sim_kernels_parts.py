"""Compiled kernels of the sensors, actuators and deterministic disturbances.

Each part runs in a closed loop with ``fast=True`` (the compiled loop composed from the
part's kernel, :mod:`rotorlab.sim.part_kernels`) and ``fast=False`` (the part's NumPy
code, the reference), single runs and batches, with equal fresh generators: the
trajectories agree to round-off, the events and outcomes exactly. Random sensors draw
the same numbers from the same generator (shared by the batch, or one per run through
:func:`rotorlab.campaign.simulate_batch`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from rotorlab.campaign import RunSpec, simulate_batch
from rotorlab.design import kalman, lqr
from rotorlab.laws import OutputFeedback, StateFeedback, SteadyStateKalman
from rotorlab.linear import with_input_disturbance
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF
from rotorlab.sim import RK4, FullStateOutput, bind, simulate
from rotorlab.sim.actuators import (
    ActuatorChain,
    DeadZone,
    Delay,
    FirstOrderLag,
    InputOffset,
    RateLimit,
    RotorSaturation,
    Saturation,
)
from rotorlab.sim.disturbances import PayloadChange, PulseDisturbance, StepDisturbance
from rotorlab.sim.sensors import Sensor

# Each case compiles a new closed loop (10-60 s on a cold cache): make test-compiled.
pytestmark = pytest.mark.compiled

DT = 0.01
MODEL = Quadrotor6DOF.preset("003")
X_EQ = MODEL.hover_state()
U_EQ = MODEL.hover_input()  # (m g, 0, 0, 0)
PLANT = FullStateOutput(MODEL)
SYSD = linearize(MODEL, operating_point(MODEL, X_EQ, U_EQ)).discretize(DT, method="zoh")
K_LQR = lqr(SYSD, np.eye(12), np.eye(4)).K
LAW = StateFeedback(K_LQR, x_eq=X_EQ, u_eq=U_EQ)
OPTS: dict[str, Any] = {"t_final": 0.4, "dt_law": DT, "integrator": RK4(dt=0.002), "u0": U_EQ}
# Same expressions in both loops; the compiled sin/cos may differ from NumPy's by 1 ulp
# and the law's dot products sum in another order: ~1e-16 relative per step, grown by
# the stable closed loop over 40 steps to far below 1e-12.
TOL = 1e-12
SEED = 20240611

POS = ("x", "y", "z", "vx", "vy", "vz")
ANG = ("phi", "theta", "psi", "p", "q", "r")


def x0_single() -> np.ndarray:
    x0 = X_EQ.copy()
    x0[0:3] = (0.2, -0.1, 0.3)
    x0[6:9] = (0.05, -0.04, 0.1)
    return x0


def x0_batch(n: int = 3) -> np.ndarray:
    rng = np.random.default_rng(7)
    X0 = np.tile(X_EQ, (n, 1))
    X0[:, 0:3] += rng.uniform(-0.4, 0.4, (n, 3))
    X0[:, 6:9] += rng.uniform(-0.1, 0.1, (n, 3))
    X0[:, 9:12] += rng.uniform(-1.0, 1.0, (n, 3))
    return X0


def assert_same(a, b) -> None:
    assert a.outcomes == b.outcomes and a.outcome == b.outcome and a.lengths == b.lengths
    assert a.events == b.events
    for name in ("x", "y", "y_true", "u_cmd", "u", "r", "d"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=TOL, atol=TOL)


def both(x0: np.ndarray, **kw: Any):
    """The compiled and the NumPy run of one loop, each with a fresh equal generator."""
    kw = {**OPTS, "x0": x0, **kw}
    bound = bind(PLANT, LAW, rng=np.random.default_rng(SEED), **kw)
    assert bound.compiled is not None, bound.compiled_note
    a = simulate(PLANT, LAW, fast=True, rng=np.random.default_rng(SEED), **kw)
    b = simulate(PLANT, LAW, fast=False, rng=np.random.default_rng(SEED), **kw)
    assert (a.backend, b.backend) == ("compiled", "numpy")
    assert_same(a, b)
    return a, b


# ---------------------------------------------------------------- sensors

SENSOR_CASES: dict[str, dict[str, Any]] = {
    "bias": {"bias": (0.01, -0.02, 0.0, 0.03, 0.0, -0.01)},
    "random_walk": {"bias_random_walk": (1e-2, 2e-2, 1e-2, 0.0, 5e-2, 1e-1), "dt": 0.02},
    "white_noise": {"noise_variance": 1e-4},
    "noise_density": {"noise_density": 2e-3, "dt": 0.02},
    "outlier_values": {
        "noise_variance": 1e-5,
        "outlier_probability": 0.15,
        "outlier_values": (-0.05, 0.0, 0.05),
    },
    "outlier_magnitude": {"outlier_probability": (0.2, 0.0, 0.1, 0.2, 0.3, 0.1)},
    "quantization": {"noise_variance": 1e-5, "quantization": (1e-3, 1e-3, 2e-3, 0.01, 0.01, 0.01)},
    "delay": {"noise_variance": 1e-6, "delay_samples": 2},
    "delay_slow": {"delay_samples": 3, "dt": 0.03},
    "dropout": {"noise_variance": 1e-5, "dropout_probability": 0.3},
    "dropout_per_output": {"dropout_probability": (0.1, 0.5, 0.0, 0.3, 0.3, 0.8)},
    "everything": {
        "dt": 0.02,
        "bias": 0.005,
        "bias_random_walk": 1e-2,
        "noise_variance": 1e-5,
        "outlier_probability": 0.1,
        "outlier_values": (0.0, 0.1),
        "quantization": 1e-3,
        "delay_samples": 1,
        "dropout_probability": 0.2,
    },
}
SENSOR_CASES["outlier_magnitude"]["outlier_magnitude"] = (0.05, 0.05, 0.02, 0.2, 0.2, 0.1)


def sensors_for(case: str) -> tuple[Sensor, Sensor]:
    """The case's features on the positions and velocities, white noise on the rest."""
    return (
        Sensor(POS, name="pos", **SENSOR_CASES[case]),
        Sensor(ANG, noise_variance=1e-6, dt=0.02, name="ang"),
    )


@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
@pytest.mark.parametrize("case", sorted(SENSOR_CASES))
def test_sensor_features_compiled_equal_numpy(case: str, batch: bool) -> None:
    x0 = x0_batch() if batch else x0_single()
    a, _ = both(x0, sensors=sensors_for(case))
    err = np.asarray(a.y) - np.asarray(a.y_true)
    assert np.max(np.abs(err[..., :6])) > 1e-4  # the corruption is there


def test_sensor_kernel_state_tracks_the_numpy_state() -> None:
    # the kernel alone, sample by sample, against Sensor.measure on a batch
    from rotorlab.sim.kernels import KernelContext
    from rotorlab.sim.part_kernels import sensor_measure

    s = Sensor(POS[:3], name="p", **{**SENSOR_CASES["everything"], "delay_samples": 2})
    N = 4
    ctx = KernelContext(
        n_runs=N,
        dt=0.02,
        u0=np.zeros((N, 4)),
        x0=np.zeros((N, 12)),
        rng=np.random.default_rng(3),
    )
    k = s.compiled_kernel(ctx)
    S = k.state.copy()
    st = s.init(np.random.default_rng(3), (N,))
    out = np.empty((N, 3))
    truth = np.random.default_rng(9).normal(size=(30, N, 3))
    for j in range(30):
        t = 0.02 * j
        y, st = s.measure(st, t, truth[j])
        sensor_measure(k.full_data(), S, t, truth[j], out)
        np.testing.assert_array_equal(out, y)
        np.testing.assert_array_equal(S[:, :3], st.walk)
        np.testing.assert_array_equal(S[:, 5:8], st.last)


def spec(rng: np.random.Generator, k: int) -> RunSpec:
    x0 = X_EQ.copy()
    x0[0:3] = rng.uniform(-0.3, 0.3, 3)
    x0[6:9] = rng.uniform(-0.1, 0.1, 3)
    return RunSpec(x0=x0, u0=U_EQ)


@pytest.mark.parametrize("case", ["everything", "outlier_magnitude", "dropout_per_output"])
def test_per_run_sensors_through_simulate_batch(case: str) -> None:
    kw = {
        **{k: v for k, v in OPTS.items() if k != "u0"},
        "n_runs": 4,
        "sample": spec,
        "root_seed": 5,
        "sensors": sensors_for(case),
    }
    a = simulate_batch(PLANT, LAW, fast=True, **kw)
    b = simulate_batch(PLANT, LAW, fast=False, **kw)
    assert a.result.backend == "compiled", a.result.backend_note
    assert_same(a.result, b.result)
    y = np.asarray(a.result.y)
    assert not np.allclose(y[:, 0], y[:, 1])  # each run its own draws


# ---------------------------------------------------------------- actuators

LO, HI = MODEL.input_bounds


def actuator_cases() -> dict[str, list[Any]]:
    return {
        "rotor_saturation": [RotorSaturation(MODEL)],
        "rate_limit": [RateLimit((40.0, 0.5, 0.5, 0.2))],
        "rate_limit_scalar": [RateLimit(2.0)],
        "dead_zone": [DeadZone((0.5, 0.004, 0.004, 0.002), center=U_EQ)],
        "lag_average": [FirstOrderLag(0.03)],
        "lag_start": [FirstOrderLag((0.02, 0.03, 0.03, 0.05), output="start")],
        "lag_end": [FirstOrderLag(0.05, output="end")],
        "input_offset": [InputOffset((0.3, 0.002, -0.001, 0.0005))],
        "delay": [Delay(3)],
        "delay_then_rotors": [Delay(1), RotorSaturation(MODEL)],
        "chain": [
            ActuatorChain(
                RateLimit((60.0, 2.0, 2.0, 1.0)),
                FirstOrderLag(0.02),
                DeadZone(0.001),
                InputOffset((0.1, 0.0, 0.001, 0.0)),
                Saturation(LO, HI),
                RotorSaturation(MODEL),
            )
        ],
        "two_actuators": [RateLimit(5.0), RotorSaturation(MODEL)],
    }


@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
@pytest.mark.parametrize("case", sorted(actuator_cases()))
def test_actuators_compiled_equal_numpy(case: str, batch: bool) -> None:
    x0 = x0_batch() if batch else x0_single()
    if "rotor" in case:
        x0[..., 9] += 4.0  # a roll-rate kick: the rotor limits act
    a, _ = both(x0, actuators=actuator_cases()[case])
    assert np.max(np.abs(np.asarray(a.u) - np.asarray(a.u_cmd))) > 1e-6  # the actuator acts


def test_rotor_saturation_kernel_equals_the_mixer() -> None:
    from rotorlab.sim.kernels import KernelContext
    from rotorlab.sim.part_kernels import rotor_saturate

    rng = np.random.default_rng(1)
    U = U_EQ + rng.normal(0.0, [20.0, 2.0, 2.0, 0.3], (500, 4))
    act = RotorSaturation(MODEL)
    ctx = KernelContext(n_runs=500, dt=DT, u0=U, x0=np.zeros((500, 12)), rng=None)
    k = act.compiled_kernel(ctx)
    out = np.empty_like(U)
    rotor_saturate(k.full_data(), U, out)
    np.testing.assert_array_equal(out, act.saturate(U))


def test_rotor_saturation_as_the_estimators_applied_map() -> None:
    aug = with_input_disturbance(SYSD, ["thrust"])
    kd = kalman(aug, np.diag([1e-6] * 12 + [1e-2]), 1e-4 * np.eye(6))
    est = SteadyStateKalman.from_design(aug, kd)
    ctl = StateFeedback(np.hstack([K_LQR, np.zeros((4, 1))]), u_eq=U_EQ)
    law = OutputFeedback(ctl, est, applied=RotorSaturation(MODEL))
    x0 = x0_batch()
    x0[:, 9] += 4.0  # a roll-rate kick: the rotor limits act
    kw = {**OPTS, "x0": x0, "actuators": [RotorSaturation(MODEL)]}
    bound = bind(MODEL, law, **kw)
    assert bound.compiled is not None, bound.compiled_note
    a = simulate(MODEL, law, fast=True, **kw)
    b = simulate(MODEL, law, fast=False, **kw)
    assert_same(a, b)
    np.testing.assert_allclose(a.estimates, b.estimates, rtol=TOL, atol=TOL)


# ---------------------------------------------------------------- disturbances


def disturbance_cases() -> dict[str, list[Any]]:
    return {
        "steps": [StepDisturbance(("A_x", "A_y", "A_z"), (0.1, 0.2, 0.3), (0.1, -0.1, 0.2))],
        "step_table": [
            StepDisturbance(
                ("tau_dx", "A_z"), (0.05, 0.15, 0.3), [[0.01, 0.0], [-0.01, 0.3], [0.0, -0.2]]
            )
        ],
        "payload": [PayloadChange(0.1, at_time=0.2)],
        "payload_from_start": [PayloadChange(0.05)],
        "pulses": [PulseDisturbance(("tau_dx", "tau_dy"), (0.05, 0.2), 0.05, (0.01, -0.02))],
        "all": [
            StepDisturbance(("A_x",), (0.1,), (0.2,)),
            PayloadChange(0.1, at_time=0.15),
            PulseDisturbance(("tau_dz", "A_x"), 0.1, 0.1, (0.002, 0.1)),
        ],
    }


@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
@pytest.mark.parametrize("case", sorted(disturbance_cases()))
def test_disturbances_compiled_equal_numpy(case: str, batch: bool) -> None:
    x0 = x0_batch() if batch else x0_single()
    a, _ = both(x0, disturbances=disturbance_cases()[case])
    assert np.max(np.abs(np.asarray(a.d))) > 0.0


# ---------------------------------------------------------------- everything, and the notes


@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
def test_all_parts_together(batch: bool) -> None:
    x0 = x0_batch() if batch else x0_single()
    both(
        x0,
        sensors=sensors_for("everything"),
        actuators=actuator_cases()["chain"],
        disturbances=disturbance_cases()["all"],
    )


def test_all_parts_together_per_run() -> None:
    # simulate_batch: per-run sensors (each run draws from its own generator) and actuators
    kw = {
        **{k: v for k, v in OPTS.items() if k != "u0"},
        "n_runs": 3,
        "sample": spec,
        "root_seed": 2,
        "sensors": sensors_for("everything"),
        "actuators": actuator_cases()["chain"],
    }
    a = simulate_batch(PLANT, LAW, fast=True, **kw)
    b = simulate_batch(PLANT, LAW, fast=False, **kw)
    assert a.result.backend == "compiled", a.result.backend_note
    assert_same(a.result, b.result)


class _NoKernel:
    """An actuator without a compiled kernel."""

    def init(self, u0: np.ndarray) -> None:
        return None

    def apply(self, state: None, u_cmd: np.ndarray, dt: float) -> tuple[np.ndarray, None]:
        return np.asarray(u_cmd, dtype=float), None


class _OtherMixer(Quadrotor6DOF):
    """A quadrotor with another mixer: RotorSaturation's kernel does not know it."""

    def inputs_to_rotor_thrusts(self, u, p=None):  # type: ignore[no-untyped-def]
        return super().inputs_to_rotor_thrusts(u, p)


def test_parts_without_a_kernel_say_why() -> None:
    kw = {**OPTS, "x0": x0_single()}
    chain = bind(PLANT, LAW, actuators=ActuatorChain(RateLimit(5.0), _NoKernel()), **kw)
    assert chain.compiled is None
    assert "ActuatorChain" in chain.compiled_note and "_NoKernel" in chain.compiled_note
    other = _OtherMixer(MODEL.params)
    rs = bind(PLANT, LAW, actuators=RotorSaturation(other), **kw)
    assert rs.compiled is None and "mixer" in rs.compiled_note
    wrong = bind(PLANT, LAW, actuators=RateLimit((1.0, 2.0)), **kw)
    assert wrong.compiled is None and "RateLimit.rate" in wrong.compiled_note
