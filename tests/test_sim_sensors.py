"""Sensors (rotorlab.sim.sensors): noise is a variance, and every corruption as documented."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from rotorlab.errors import DimensionError, InvalidNamesError, InvalidOptionError, ParameterError
from rotorlab.models import EagleQuadcopter, Quadrotor6DOF
from rotorlab.sim import simulate
from rotorlab.sim.sensors import (
    SONAR_OUTLIERS_000,
    Sensor,
    eagle_attitude,
    eagle_camera,
    eagle_gyro,
    eagle_sensors,
    eagle_sonar,
    sensors_004,
)

# chi-square / binomial bounds at this two-sided level: a correct sensor fails with
# probability 1e-6 per check (and, with the fixed seeds, never changes outcome)
ALPHA = 1e-6


def chi2_bounds(n: int) -> tuple[float, float]:
    """Bounds on sum(e²)/σ² for n independent N(0, σ²) samples (known zero mean)."""
    return stats.chi2.ppf(ALPHA / 2, n), stats.chi2.ppf(1 - ALPHA / 2, n)


def binom_bounds(n: int, p: float) -> tuple[float, float]:
    return stats.binom.ppf(ALPHA / 2, n, p), stats.binom.ppf(1 - ALPHA / 2, n, p)


def sample_once(sensor, y_true, seed=0):
    rng = np.random.default_rng(seed)
    s = sensor.init(rng, y_true.shape[:-1])
    return sensor.measure(s, 0.0, y_true)


def test_004_preset_is_a_variance_not_a_std():
    # 004: sigma_pos^2 = 2.5e-5 (m^2), sigma_ang^2 = 7.57e-5 (rad^2)
    pos, ang = sensors_004()
    assert pos.outputs == ("x", "y", "z") and ang.outputs == ("phi", "theta", "psi")
    assert set(pos.outputs + ang.outputs) == set(Quadrotor6DOF.outputs)
    np.testing.assert_array_equal(pos.variance, 2.5e-5)
    np.testing.assert_array_equal(ang.variance, 7.57e-5)
    n = 20000
    for sensor, var in ((pos, 2.5e-5), (ang, 7.57e-5)):
        truth = np.full((n, 3), 0.3)
        y, _ = sample_once(sensor, truth, seed=4)
        e = y - truth
        lo, hi = chi2_bounds(n)
        for j in range(3):
            assert lo <= np.sum(e[:, j] ** 2) / var <= hi


def test_noise_density_conversion_variance_is_density_squared_over_dt():
    # N = 0.01 rad/s/sqrt(Hz) sampled at dt = 0.01 s: sigma^2 = N^2 / dt = 0.01 (rad/s)^2
    s = Sensor(("wx",), dt=0.01, noise_density=0.01)
    assert s.variance[0] == pytest.approx(0.01, rel=1e-15)
    # the same density at 4x the period averages 4x the noise away
    assert Sensor(("wx",), dt=0.04, noise_density=0.01).variance[0] == pytest.approx(0.0025)
    n = 20000
    y, _ = sample_once(s, np.zeros((n, 1)), seed=1)
    lo, hi = chi2_bounds(n)
    assert lo <= np.sum(y**2) / 0.01 <= hi
    with pytest.raises(InvalidOptionError, match="dt"):
        Sensor(("wx",), noise_density=0.01)
    with pytest.raises(InvalidOptionError, match="not both"):
        Sensor(("wx",), dt=0.01, noise_density=0.01, noise_variance=1.0)


def test_constant_and_random_walk_bias():
    n, q, dt, steps = 5000, 0.04, 0.1, 25
    s = Sensor(("z",), bias=0.5, bias_random_walk=q)
    rng = np.random.default_rng(2)
    st = s.init(rng, (n,))
    for k in range(steps + 1):
        y, st = s.measure(st, k * dt, np.zeros((n, 1)))
    # after T = 2.5 s the walk is N(0, q T): chi-square on the n independent runs
    walk = y[:, 0] - 0.5
    lo, hi = chi2_bounds(n)
    assert lo <= np.sum(walk**2) / (q * steps * dt) <= hi
    np.testing.assert_allclose(st.walk[:, 0], walk, atol=1e-15)
    # constant bias alone: exact
    y0, _ = sample_once(Sensor(("z",), bias=[0.5]), np.ones((3, 1)))
    np.testing.assert_array_equal(y0, 1.5)


def test_sonar_outliers_000():
    # 000: "altitude measurements of 0 or 5 m while hovering around 1 m"
    assert SONAR_OUTLIERS_000 == (0.0, 5.0)
    sonar = eagle_sonar(outlier_probability=0.1)
    n = 20000
    y, _ = sample_once(sonar, np.full((n, 1), 1.0), seed=3)
    out = np.abs(y[:, 0] - 1.0) > 0.5  # noise is 1 cm: only outliers leave 1 m +- 0.5
    lo, hi = binom_bounds(n, 0.1)
    assert lo <= out.sum() <= hi
    # outliers are readings, so quantized like any other (5 m -> 1667 counts of 3 mm)
    five = 3e-3 * round(5.0 / 3e-3)
    np.testing.assert_allclose(np.unique(y[out, 0]), [0.0, five], atol=1e-12)
    lo2, hi2 = binom_bounds(int(out.sum()), 0.5)  # uniform among the two readings
    assert lo2 <= np.sum(y[out, 0] > 1.0) <= hi2
    # quantized to the assumed 3 mm
    np.testing.assert_allclose(y[:, 0] / 3e-3, np.round(y[:, 0] / 3e-3), atol=1e-9)


def test_outlier_magnitude_spikes():
    s = Sensor(("z",), outlier_probability=1.0, outlier_magnitude=2.0)
    y, _ = sample_once(s, np.zeros((1000, 1)))
    assert set(np.unique(y)) == {-2.0, 2.0}
    with pytest.raises(InvalidOptionError, match="outlier_values"):
        Sensor(("z",), outlier_probability=0.1)


def test_quantization_rounds_to_multiples():
    s = Sensor(("a", "b"), quantization=[0.1, 0.25])
    y, _ = sample_once(s, np.array([[0.26, 0.26], [-0.04, -0.13]]))
    # -0.13 / 0.25 = -0.52 rounds to -1 count
    np.testing.assert_allclose(y, [[0.3, 0.25], [0.0, -0.25]], atol=1e-15)
    np.testing.assert_allclose(sample_once(s, np.array([[1.0, 0.12]]))[0], [[1.0, 0.0]], atol=1e-15)


def test_delay_in_samples():
    s = Sensor(("z",), delay_samples=2)
    st = s.init(None, ())
    out = []
    for k in range(6):
        y, st = s.measure(st, 0.1 * k, np.array([float(k)]))
        out.append(y[0])
    # out_k = y_{max(k - 2, 0)}
    assert out == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]


def test_dropout_holds_flags_and_drops_outputs_together():
    p, n, steps = 0.3, 400, 50
    s = Sensor(("x", "y"), dropout_probability=p)
    rng = np.random.default_rng(5)
    st = s.init(rng, (n,))
    y_prev, count = None, 0
    for k in range(steps):
        truth = np.full((n, 2), float(k))
        y, st = s.measure(st, 0.1 * k, truth)
        if k == 0:
            assert not st.dropped.any()  # the first sample is never dropped
            np.testing.assert_array_equal(y, truth)
        else:
            d = st.dropped
            np.testing.assert_array_equal(d[:, 0], d[:, 1])  # one draw per sensor
            np.testing.assert_array_equal(y[d], y_prev[d])  # held
            np.testing.assert_array_equal(y[~d], truth[~d])  # delivered
            count += int(d[:, 0].sum())
        y_prev = y
    lo, hi = binom_bounds(n * (steps - 1), p)
    assert lo <= count <= hi
    with pytest.raises(ParameterError, match="< 1"):
        Sensor(("x",), dropout_probability=1.0)


def test_batch_shapes_and_per_output_broadcast():
    s = Sensor(("a", "b", "c"), noise_variance=[0.0, 1.0, 4.0], bias=[1.0, 0.0, 0.0])
    y, st = sample_once(s, np.zeros((2, 3000, 3)), seed=7)
    assert y.shape == (2, 3000, 3)
    np.testing.assert_array_equal(y[..., 0], 1.0)
    n = 6000
    lo, hi = chi2_bounds(n)
    assert lo <= np.sum(y[..., 1] ** 2) / 1.0 <= hi
    assert lo <= np.sum(y[..., 2] ** 2) / 4.0 <= hi
    with pytest.raises(DimensionError, match="shape"):
        s.measure(st, 0.1, np.zeros((3,)))


def test_same_seed_same_measurements():
    s = eagle_gyro()
    a = sample_once(s, np.zeros((10, 3)), seed=11)[0]
    b = sample_once(s, np.zeros((10, 3)), seed=11)[0]
    np.testing.assert_array_equal(a, b)


def test_validation_messages():
    with pytest.raises(InvalidNamesError, match="unique"):
        Sensor(("x", "x"))
    with pytest.raises(ParameterError, match=">= 0"):
        Sensor(("x",), noise_variance=-1.0)
    with pytest.raises(DimensionError, match="one entry per output"):
        Sensor(("x", "y"), bias=[1.0, 2.0, 3.0])
    with pytest.raises(ParameterError, match="delay_samples"):
        Sensor(("x",), delay_samples=-1)
    with pytest.raises(ParameterError, match="<= 1"):
        Sensor(("x",), outlier_probability=1.5, outlier_magnitude=1.0)
    with pytest.raises(InvalidOptionError, match="rng"):
        Sensor(("x",), noise_variance=1.0).init(None, ())
    assert not Sensor(("x",), bias=1.0, quantization=0.1).needs_rng


def test_eagle_presets_match_the_model_outputs():
    sensors = eagle_sensors()
    names = sum((s.outputs for s in sensors), ())
    assert names == EagleQuadcopter.outputs
    assert eagle_camera().delay_samples == 1
    assert eagle_attitude().variance[0] == pytest.approx(1.9e-5)
    # assumed quantization: 16 bits over +-2000 deg/s = 1/16.4 deg/s per count
    assert eagle_gyro().quantization[0] == pytest.approx(math.radians(1 / 16.4))


# ---------------------------------------------------------------- through simulate


class HoverLaw:
    """Open-loop hover input of Quadrotor6DOF, whatever it measures (nin measurements)."""

    nref, nout = 0, 4

    def __init__(self, nin: int, u: np.ndarray) -> None:
        self.nin, self.u = nin, u

    def init(self) -> None:
        return None

    def step(self, s, y, r):
        return np.broadcast_to(self.u, (*np.shape(y)[:-1], 4)).copy(), s


def test_004_sensors_in_the_loop_have_the_printed_variances():
    model = Quadrotor6DOF.preset("004")
    x0 = np.tile(model.hover_state((0.0, 0.0, 1.0)), (40, 1))  # a batch of 40 hovering runs
    res = simulate(
        model,
        HoverLaw(6, model.hover_input()),
        x0=x0,
        t_final=2.0,
        dt_law=0.05,  # 004's T_s
        sensors=sensors_004(),
        rng=np.random.default_rng(8),
    )
    e = res.y - res.y_true  # (41, 40, 6): the plant hovers, so y_true is constant
    n = e.shape[0] * e.shape[1]
    lo, hi = chi2_bounds(n)
    for j, var in enumerate([2.5e-5] * 3 + [7.57e-5] * 3):
        assert lo <= np.sum(e[..., j] ** 2) / var <= hi
    with pytest.raises(InvalidOptionError, match="rng"):
        simulate(
            model,
            HoverLaw(6, model.hover_input()),
            x0=x0[0],
            t_final=0.1,
            dt_law=0.05,
            sensors=sensors_004(),
        )


def test_slow_sensor_is_held_and_delayed_in_the_loop():
    model = Quadrotor6DOF()
    x0 = model.hover_state()
    x0[5] = 1.0  # climbing at 1 m/s from z = 0 (hover thrust): z(t) = t
    sonar = Sensor(("z",), dt=0.1, delay_samples=1)
    res = simulate(
        model, HoverLaw(1, model.hover_input()), x0=x0, t_final=1.0, dt_law=0.02, sensors=sonar
    )
    z = res.y[:, 0]
    # sampled every 5 law steps, one sample (0.1 s) late: y(t_k) = z(0.1 (floor(t_k/0.1) - 1))
    k = np.arange(len(z))
    want = 0.1 * np.maximum(k // 5 - 1, 0)
    # z(t) = t up to RK4 round-off (the climb is exactly linear)
    np.testing.assert_allclose(z, want, atol=1e-12)


def test_white_noise_flags_and_std():
    white = Sensor(("x", "y"), noise_variance=[4e-4, 1e-4])
    np.testing.assert_allclose(white.noise_std, [0.02, 0.01], rtol=1e-15)  # sqrt, round-off
    assert white.is_white_noise_only and white.has_noise
    assert not Sensor(("x",)).has_noise
    for extra in (
        {"bias": 0.1},
        {"bias_random_walk": 1e-3},
        {"outlier_probability": 0.1, "outlier_values": [0.0]},
        {"dropout_probability": 0.1},
        {"quantization": 0.01},
        {"delay_samples": 2},
    ):
        assert not Sensor(("x",), noise_variance=1e-4, **extra).is_white_noise_only, extra
