"""rotorlab.ident.preprocess: 002's high-pass filter, detrending, resampling, calibration."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from rotorlab.errors import ParameterError
from rotorlab.ident import (
    TAU_002,
    ExperimentLog,
    calibrate_002,
    detrend,
    highpass,
    highpass_002,
    resample,
)


def test_highpass_002_is_simulinks_discretization() -> None:
    """002 sect. 2.3.2: s/(s + tau), tau = 1.2, becomes (z - 1)/(z - 0.9881) at h = 0.01 s."""
    f = highpass_002(0.01)
    np.testing.assert_allclose(f.b, [1.0, -1.0])
    assert f.a[0] == 1.0
    assert -f.a[1] == pytest.approx(0.9881, abs=5e-5)  # 002 prints 4 decimals
    assert -f.a[1] == pytest.approx(math.exp(-TAU_002 * 0.01), rel=1e-15)
    # 002 calls 1/tau = 0.833 rad/s the cutoff; a pole there would discretize to 0.99170,
    # not the printed 0.9881 (the printed discrete filter is what identification used)
    assert math.exp(-0.01 / TAU_002) == pytest.approx(0.99170, abs=1e-5)
    # independent: scipy's zero-order-hold discretization of s/(s + 1.2)
    num, den, _ = signal.cont2discrete(([1.0, 0.0], [1.0, TAU_002]), 0.01, method="zoh")
    np.testing.assert_allclose(f.b, np.ravel(num), atol=1e-14)
    np.testing.assert_allclose(f.a, den, atol=1e-14)


def test_highpass_removes_drift_and_passes_the_excitation() -> None:
    dt = 0.01
    t = np.arange(0, 60, dt)
    drift = 0.05 * t / 60  # 0.05 rad over a minute
    tone = 0.1 * np.cos(7.0 * t)
    y = highpass_002(dt)(drift + tone)
    late = t > 10  # after the filter's 1/1.2 s time constant has settled many times over
    # the drift's slope 8.3e-4 rad/s leaves an offset slope / a = 7e-4 rad; the 7 rad/s tone
    # passes with gain 7/sqrt(49 + 1.44) = 0.9855 and phase atan(1.2/7) = 9.7 deg
    gain = 7.0 / math.hypot(7.0, TAU_002)
    phase = math.atan2(TAU_002, 7.0)
    expected = gain * 0.1 * np.cos(7.0 * t + phase) + (0.05 / 60) / TAU_002
    # ZOH of a sampled signal adds an O(w dt) = 7 % phase error: the tolerance is 1 % of the
    # 0.1 rad amplitude plus that, 8e-3 rad
    assert np.max(np.abs(y[late] - expected[late])) < 8e-3
    assert abs(np.mean(y[late])) < 1e-3  # the drift is gone
    with pytest.raises(ParameterError):
        highpass(-1.0, dt)


def _log(t, u, y, names=("alpha",)):
    return ExperimentLog(t, u, y, ("u",), names, name="x")


def test_filter_refuses_another_sample_time() -> None:
    t = np.arange(0, 1, 0.02)
    log = _log(t, np.zeros_like(t), np.sin(t))
    with pytest.raises(ParameterError, match=r"dt = 0\.01 s"):
        highpass_002(0.01).apply(log)
    out = highpass_002(0.02).apply(log)
    np.testing.assert_allclose(out.y[:, 0], highpass_002(0.02)(np.sin(t)))


def test_detrend_and_resample() -> None:
    t = np.arange(0, 2, 0.01)
    y = 0.3 + 0.2 * t + 0.01 * np.sin(20 * t)
    log = _log(t, np.ones_like(t), y)
    lin = detrend(log)
    resid = y - np.polyval(np.polyfit(t, y, 1), t)
    np.testing.assert_allclose(lin.y[:, 0], resid, atol=1e-12)
    const = detrend(log, "constant")
    assert abs(const.y.mean()) < 1e-12
    # non-uniform log resampled onto 0.01 s: outputs interpolated, inputs held
    tn = np.array([0.0, 0.004, 0.013, 0.02, 0.031])
    un = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    ln = _log(tn, un, 10 * tn)
    assert not ln.is_uniform()
    r = resample(ln, 0.01)
    np.testing.assert_allclose(r.t, [0.0, 0.01, 0.02, 0.03])
    np.testing.assert_allclose(r.y[:, 0], 10 * r.t, atol=1e-12)
    np.testing.assert_array_equal(r.u[:, 0], [1.0, 2.0, 4.0, 4.0])


def test_calibrate_002() -> None:
    """002 sect. 2.1: alpha = -theta1, beta = alpha - theta2, about 2 pi / 5 rad per unit."""
    s = 2 * math.pi / 5
    alpha, beta = calibrate_002([1.0, 2.0], [0.5, 0.0], offsets=(1.0, 0.0))
    np.testing.assert_allclose(alpha, [0.0, -s])
    np.testing.assert_allclose(beta, [-0.5 * s, -s])
    # a full revolution of the first arm (5 units) is 2 pi rad
    a, _ = calibrate_002([0.0, 5.0], [0.0, 0.0])
    assert a[0] - a[1] == pytest.approx(2 * math.pi)
