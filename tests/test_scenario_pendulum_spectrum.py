"""pendulum-spectrum: 002 sect. 3.1 / fig. 3.2, the observer estimate and its low-pass.

002 prints the filter's cut-off, 15 rad/s, and its "added delay (of about 0.09
seconds)", not its order. Pinned: 15 rad/s, and that 002's 0.09 s is a second-order
filter's delay: a Butterworth of order 2 at 15 rad/s delays by sqrt(2)/15 = 0.094 s
(0.004 s from 002's number), order 1 by 1/15 = 0.067 s (0.023 s off). The discrete (ZOH,
h = 0.01 s) filters add half a sample. Closed forms are the references.
"""

import math

import numpy as np
import pytest

from rotorlab.errors import CapabilityError
from rotorlab.scenarios import campaign_plan, flight_law, get_scenario
from rotorlab.scenarios.pendulum import load_config
from rotorlab.scenarios.pendulum_spectrum import (
    amplitude_spectrum,
    butterworth,
    dc_group_delay,
    filter_signal,
    spectrum_study,
)

H = 0.01  # s, 002's sample time


def test_002s_delay_is_a_second_order_filters_at_15_rad_s():
    sc = load_config()["spectrum"]
    assert sc["cutoff"] == 15.0 and sc["delay_002"] == 0.09  # 002 sect. 3.1
    d1 = dc_group_delay(butterworth(1, 15.0, H))
    d2 = dc_group_delay(butterworth(2, 15.0, H))
    # ZOH adds half a sample to the continuous 1/wc and sqrt(2)/wc (to O((wc h)^2) h)
    assert d1 == pytest.approx(1 / 15 + H / 2, abs=2e-4)
    assert d2 == pytest.approx(math.sqrt(2) / 15 + H / 2, abs=2e-4)
    assert abs(math.sqrt(2) / 15 - 0.09) < 0.005 < abs(1 / 15 - 0.09)


def test_filters_pass_dc_and_cut_at_the_cutoff():
    for order in (1, 2):
        f = butterworth(order, 15.0, H)
        y = filter_signal(f, np.full(50, 0.7))
        np.testing.assert_allclose(y, 0.7, rtol=1e-12)  # started at rest at the input
        t = np.arange(4000) * H
        for w, gain in ((15.0, 1 / math.sqrt(2)), (150.0, (15 / 150) ** order)):
            y = filter_signal(f, np.sin(w * t))[1000:]
            # steady sine amplitude = |H(jw)| of the continuous Butterworth (ZOH-run: the
            # discrete |H| differs by (w h)^2 terms: 2 % at 15 rad/s, 40 % at 150 rad/s
            # where w h = 1.5 approaches Nyquist)
            tol = 0.03 if w == 15.0 else 0.5
            assert np.max(np.abs(y)) == pytest.approx(gain, rel=tol), (order, w)


def test_amplitude_spectrum_of_a_sine_is_its_amplitude():
    t = np.arange(2048) * H
    w0 = 2 * np.pi * 128 / (2048 * H)  # on a bin
    w, X = amplitude_spectrum(0.3 * np.sin(w0 * t) + 1.0, H)
    k = int(np.argmax(X))
    # numpy's Hann window is the symmetric one (not periodic): a 1e-8 relative leak
    assert w[k] == pytest.approx(w0) and X[k] == pytest.approx(0.3, rel=1e-6)


def test_pendulum_spectrum_refuses_campaign_and_codegen():
    sc = get_scenario("pendulum-spectrum")
    with pytest.raises(CapabilityError, match="one pendulum-lqr run"):
        campaign_plan(sc)
    with pytest.raises(CapabilityError, match="codegen pendulum-lqr"):
        flight_law(sc)


@pytest.mark.slow
def test_the_filter_removes_the_noise_and_costs_its_delay():
    """One 9 s pendulum-lqr run: the estimate error is mostly above 15 rad/s, the filter
    leaves a fraction of it, and its lag costs more than the noise it removes during
    the pushes (why 002 kept the cut-off as high as 15 rad/s)."""
    rep = spectrum_study(seed=0)
    assert rep["alpha_dot_error_power_above_cutoff"] > 0.9
    raw = rep["rms_estimate_error_raw"]["alpha_dot"]
    for name in ("order_1", "order_2"):
        f = rep["filters"][name]
        assert f["rms_noise_filtered"]["alpha_dot"] < raw / 4
        assert f["rms_lag_error"]["alpha_dot"] > raw
    o1, o2 = rep["filters"]["order_1"], rep["filters"]["order_2"]
    assert o2["rms_noise_filtered"]["alpha_dot"] < o1["rms_noise_filtered"]["alpha_dot"]
    assert o2["rms_lag_error"]["alpha_dot"] > o1["rms_lag_error"]["alpha_dot"]
