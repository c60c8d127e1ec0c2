"""heli-observer-poles: 001 section 5.2's observer-pole study.

001 prints the sigmas (30 and 20 on the circle with the LQR; 18 and 28 in the 45 deg
sector with the LQI) and no noise figure: the sigmas and patterns are pinned; the noise
gains are checked against a Monte Carlo run of the observer itself and the sigma^1.5 law
of a differentiating low-pass filter, and (slow) against the nonlinear closed loop.
"""

import math

import numpy as np
import pytest

from rotorlab.design import observer_gain, poles_on_arc
from rotorlab.errors import CapabilityError
from rotorlab.scenarios import campaign_plan, flight_law, get_scenario
from rotorlab.scenarios.heli import observer_from_continuous, setup
from rotorlab.scenarios.heli_observer_poles import (
    PATTERNS,
    encoder_noise_std,
    observer_noise_gain,
    observer_pole_study,
)


@pytest.fixture(scope="module")
def S():
    return setup()


def test_the_study_is_001s_sigmas_and_patterns(S):
    # 001 sect. 5.2: sigma = 30 and 20 (circle), 18 and 28 (sector of 45 deg)
    assert S.config["observer_poles"]["sigmas"] == [18.0, 20.0, 28.0, 30.0]
    assert PATTERNS == {"circle": (90.0, "lqr"), "sector": (45.0, "lqi")}
    # the circle's poles (6 on the half circle) are damped down to cos(75 deg) = 0.26,
    # the sector's to cos(45 * 5/6 deg) = 0.79
    for name, zeta in (
        ("circle", math.cos(math.radians(75))),
        ("sector", math.cos(math.radians(37.5))),
    ):
        p = poles_on_arc(6, 30.0, math.radians(PATTERNS[name][0]))
        assert np.min(-p.real / abs(p)) == pytest.approx(zeta, rel=1e-12)


def test_noise_gain_equals_a_monte_carlo_run_of_the_observer(S):
    poles = poles_on_arc(6, 30.0, math.pi / 2)
    gain = observer_noise_gain(S, poles, S.dt)
    obs = observer_from_continuous(S.lin, observer_gain(S.lin, poles), S.dt)
    rng = np.random.default_rng(0)
    n = 40_000
    v = rng.normal(size=(n, 3))  # unit white noise on the three encoders, no input
    s = obs.init()
    xs = np.empty((n, 6))
    for k in range(n):
        s = obs.predict(s, v[k], np.zeros(2))
        xs[k] = s.x
    rms = np.sqrt(np.mean(xs[2000:] ** 2, axis=0))  # after the start transient
    for i, r in ((1, "p_dot"), (3, "e_dot"), (5, "lam_dot")):
        # 38 000 correlated samples (correlation time ~ 1/(30 rad/s) = 17 samples): the
        # rms estimate has ~3 % standard error; 10 % is three of them
        assert rms[i] == pytest.approx(gain[r], rel=0.10), r


def test_rate_noise_grows_as_sigma_to_the_1_5_and_as_the_root_of_the_period(S):
    for name, (half, _) in PATTERNS.items():
        g20 = observer_noise_gain(S, poles_on_arc(6, 20.0, math.radians(half)), S.dt)
        g30 = observer_noise_gain(S, poles_on_arc(6, 30.0, math.radians(half)), S.dt)
        slow = observer_noise_gain(S, poles_on_arc(6, 30.0, math.radians(half)), 5 * S.dt)
        # white angle noise, differentiated and low-passed at sigma: rms ~ sigma^1.5
        # (1.5^1.5 = 1.84); the discrete loop and the 6th-order shape: within 10 %
        assert g30["p_dot"] / g20["p_dot"] == pytest.approx(1.5**1.5, rel=0.10), name
        # the same noise std per sample at a 5x longer period: 5x the noise density,
        # sqrt(5) the rms (within 5 %: sigma dt = 0.3 at 10 ms is not yet small)
        assert slow["p_dot"] / g30["p_dot"] == pytest.approx(math.sqrt(5), rel=0.05), name
    # the encoder: 0.03 deg white plus one of 4096 counts as uniform noise
    q = 360.0 / 4096
    assert math.degrees(encoder_noise_std(S)) == pytest.approx(math.hypot(0.03, q / math.sqrt(12)))


def test_observer_poles_refuses_campaign_and_codegen_with_the_reason():
    sc = get_scenario("heli-observer-poles")
    with pytest.raises(CapabilityError, match="sweep over the observer poles"):
        campaign_plan(sc)
    with pytest.raises(CapabilityError, match="codegen heli-observer"):
        flight_law(sc)


@pytest.mark.slow
def test_closed_loop_rate_error_is_the_predicted_noise_and_sigma_30_is_not_huge(S):
    """8 runs of 5 s: the simulated rate-estimate error is the linear noise prediction,
    and sigma = 30 on the circle is not "huge" noise in this model (001 says it was)."""
    study = observer_pole_study(S)
    rows = {(r["pattern"], r["sigma"]): r for r in study["rows"]}
    for r in rows.values():
        assert r["outcome"] == "completed"
        # the estimate error over the run is the noise (the step is tracked within
        # the noise): predicted within 25 % (quantization is not white during the
        # slow parts, the nonlinear plant, the step transient)
        assert r["rms_rate_error_deg_s"]["p_dot"] == pytest.approx(
            r["rate_noise_deg_s"]["p_dot"], rel=0.25
        )
        assert r["share_at_voltage_limit"] == 0.0
    c20, c30 = rows[("circle", 20.0)], rows[("circle", 30.0)]
    # sigma 20 -> 30 multiplies the rate noise by ~1.84 and the voltage jitter by ~2.2
    # (the gains act on the rates and on the angle estimates), to < 0.1 V on a trim sum
    # voltage of ~6 V: noise that grows, but is not "huge", with these encoders at 500 Hz
    assert 1.6 < c30["rate_noise_deg_s"]["p_dot"] / c20["rate_noise_deg_s"]["p_dot"] < 2.0
    assert 1.8 < c30["jitter_V_s"] / c20["jitter_V_s"] < 2.6
    assert c30["jitter_V_s"] < 0.1
    assert 1.3 < study["p_dot_noise_exponent"]["circle"] < 1.7
