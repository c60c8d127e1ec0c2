"""Actuator models against closed forms (rotorlab.sim.actuators)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotorlab.errors import DimensionError, InvalidOptionError, ParameterError
from rotorlab.models import Quadrotor6DOF
from rotorlab.sim import simulate
from rotorlab.sim.actuators import (
    ActuatorChain,
    DeadZone,
    Delay,
    FirstOrderLag,
    InputOffset,
    RateLimit,
    Saturation,
)


def run(act, u0, commands, dt):
    s = act.init(np.asarray(u0, dtype=float))
    out = []
    for u in commands:
        y, s = act.apply(s, np.asarray(u, dtype=float), dt)
        out.append(y)
    return np.array(out)


def test_saturation_clips_per_input_and_batches():
    sat = Saturation([0.0, -1.0], [1.0, 2.0])
    u = np.array([[-0.5, 3.0], [0.5, -2.0], [2.0, 0.0]])  # batch of 3, 2 inputs
    y, _ = sat.apply(sat.init(u), u, 0.01)
    np.testing.assert_array_equal(y, [[0.0, 2.0], [0.5, -1.0], [1.0, 0.0]])


def test_saturation_validation():
    with pytest.raises(ParameterError, match="lower <= upper"):
        Saturation(1.0, 0.0)
    with pytest.raises(DimensionError, match="broadcast"):
        Saturation([0.0, 0.0], [1.0, 1.0, 1.0])


def test_rate_limit_step_is_a_ramp():
    # closed form: a step of height H at rate R is u_k = min(H, R dt (k + 1))
    dt, rate, height = 0.01, 2.0, 0.5
    y = run(RateLimit(rate), [0.0], [[height]] * 40, dt)[:, 0]
    k = np.arange(40)
    np.testing.assert_allclose(y, np.minimum(height, rate * dt * (k + 1)), rtol=0, atol=1e-15)
    # steps needed: ceil(H / (R dt)) = 25
    assert int(np.argmax(y >= height - 1e-15)) + 1 == math.ceil(height / (rate * dt))


def test_rate_limit_passes_slow_ramps_and_limits_per_input():
    dt = 0.1
    cmd = [[0.05 * (k + 1), -0.5 * (k + 1)] for k in range(10)]  # 0.5/s and -5/s ramps
    y = run(RateLimit([1.0, 1.0]), [0.0, 0.0], cmd, dt)
    np.testing.assert_allclose(y[:, 0], [c[0] for c in cmd], atol=1e-15)  # slower than limit
    np.testing.assert_allclose(y[:, 1], -0.1 * np.arange(1, 11), atol=1e-14)  # clipped to 1/s
    with pytest.raises(ParameterError, match="> 0"):
        RateLimit(0.0)


@given(st.floats(-10, 10), st.floats(0, 5), st.floats(-2, 2))
@settings(max_examples=60, deadline=None)
def test_dead_zone_closed_form(u, width, center):
    y, _ = DeadZone(width, center=center).apply(None, np.array([u]), 0.01)
    e = u - center
    want = center if abs(e) <= width / 2 else center + e - math.copysign(width / 2, e)
    assert y[0] == pytest.approx(want, abs=1e-12)  # a few roundings of O(10) numbers


def test_dead_zone_validation():
    with pytest.raises(ParameterError, match=">= 0"):
        DeadZone(-1.0)


@pytest.mark.parametrize("dt", [1e-4, 0.01, 0.2, 1.5])
def test_first_order_lag_step_matches_exponential_at_any_dt(dt):
    tau, n = 0.035, 30  # 000's motor time constant tau_m = 35 ms
    lag = FirstOrderLag(tau, output="end")
    y = run(lag, [0.0], [[1.0]] * n, dt)[:, 0]
    t = dt * np.arange(1, n + 1)
    # exact discretization: equals 1 - exp(-t/tau) up to rounding of the recursion
    np.testing.assert_allclose(y, -np.expm1(-t / tau), rtol=0, atol=1e-13)


def test_first_order_lag_outputs_start_and_average():
    tau, dt = 0.2, 0.05
    start = run(FirstOrderLag(tau, output="start"), [0.0], [[1.0]] * 5, dt)[:, 0]
    avg = run(FirstOrderLag(tau), [0.0], [[1.0]] * 5, dt)[:, 0]
    t0 = dt * np.arange(5)
    np.testing.assert_allclose(start, -np.expm1(-t0 / tau), atol=1e-15)
    # mean of 1 - exp(-t/tau) over [t0, t0 + dt]: 1 - (tau/dt) e^{-t0/tau} (1 - e^{-dt/tau})
    want = 1.0 - (tau / dt) * np.exp(-t0 / tau) * (-math.expm1(-dt / tau))
    np.testing.assert_allclose(avg, want, atol=1e-15)


def test_first_order_lag_average_is_exact_for_an_integrating_plant():
    # x' = u_a, tau u_a' = 1 - u_a, x(0)=u_a(0)=0: x(t) = t - tau (1 - e^{-t/tau})
    tau, dt, n = 0.1, 0.03, 50
    u = run(FirstOrderLag(tau), [0.0], [[1.0]] * n, dt)[:, 0]
    x = dt * np.cumsum(u)
    t = dt * np.arange(1, n + 1)
    np.testing.assert_allclose(x, t - tau * (-np.expm1(-t / tau)), atol=1e-14)


def test_first_order_lag_batched_per_input_constants():
    lag = FirstOrderLag([0.1, 1.0])
    u0 = np.zeros((3, 2))
    y, s = lag.apply(lag.init(u0), np.ones((3, 2)), 0.1)
    np.testing.assert_allclose(s.value[:, 0], -math.expm1(-1.0), atol=1e-15)
    np.testing.assert_allclose(s.value[:, 1], -math.expm1(-0.1), atol=1e-15)
    assert y.shape == (3, 2)
    with pytest.raises(InvalidOptionError, match="average"):
        FirstOrderLag(0.1, output="middle")
    with pytest.raises(ParameterError, match="> 0"):
        FirstOrderLag(0.0)


def test_input_offset_and_chain_order():
    # offset then saturation: 0.95 + 0.1 clipped to 1; saturation then offset: 1.05
    a = ActuatorChain(InputOffset(0.1), Saturation(0.0, 1.0))
    b = ActuatorChain(Saturation(0.0, 1.0), InputOffset(0.1))
    ya = run(a, [0.0], [[0.95]], 0.01)[0, 0]
    yb = run(b, [0.0], [[0.95]], 0.01)[0, 0]
    assert ya == 1.0
    assert yb == pytest.approx(1.05, abs=1e-15)


def test_chain_rate_limit_then_lag_closed_form():
    # slew-limited ramp through a lag: each stage's closed form composes
    dt, tau = 0.01, 0.05
    chain = ActuatorChain(RateLimit(10.0), FirstOrderLag(tau, output="end"))
    y = run(chain, [0.0], [[1.0]] * 20, dt)[:, 0]
    ramp = np.minimum(1.0, 10.0 * dt * np.arange(1, 21))
    a = math.exp(-dt / tau)
    x, want = 0.0, []
    for r in ramp:
        x = a * x + (1 - a) * r
        want.append(x)
    np.testing.assert_allclose(y, want, atol=1e-15)
    with pytest.raises(ParameterError, match="at least one"):
        ActuatorChain()
    with pytest.raises(ParameterError, match="apply"):
        ActuatorChain(object())


# ---------------------------------------------------------------- through simulate


class StepLaw:
    """Commands hover thrust + 2 N from t = 0 (measures the 6 outputs)."""

    nin, nref, nout = 6, 0, 4

    def __init__(self, u: np.ndarray) -> None:
        self.u = u

    def init(self) -> None:
        return None

    def step(self, s, y, r):
        return np.broadcast_to(self.u, (*np.shape(y)[:-1], 4)).copy(), s


def test_rate_limited_lagged_thrust_in_the_loop():
    model = Quadrotor6DOF()
    hover = model.hover_input()
    cmd = hover + np.array([2.0, 0.0, 0.0, 0.0])
    chain = ActuatorChain(
        RateLimit([10.0, np.inf, np.inf, np.inf]), FirstOrderLag(0.05, output="end")
    )
    res = simulate(
        model,
        StepLaw(cmd),
        x0=model.hover_state(),
        u0=hover,
        t_final=0.5,
        dt_law=0.01,
        actuators=chain,
    )
    np.testing.assert_array_equal(res.u_cmd[:, 0], cmd[0])
    # closed form of the chain: ramp at 10 N/s from the hover thrust, then the exact lag
    ramp = hover[0] + np.minimum(2.0, 10.0 * 0.01 * np.arange(1, len(res.t) + 1))
    a = math.exp(-0.01 / 0.05)
    x, want = hover[0], []
    for r in ramp:
        x = a * x + (1 - a) * r
        want.append(x)
    np.testing.assert_allclose(res.u[:, 0], want, rtol=0, atol=1e-13)
    # and the plant climbs with what was applied, not what was commanded: vz' = (U - m g)/m
    m = model.params.m
    vz = 0.01 * np.cumsum(np.array(want) - hover[0]) / m
    np.testing.assert_allclose(res.x[1:, 5], vz[:-1], rtol=0, atol=1e-12)


@pytest.mark.parametrize("d", [0, 1, 3])
def test_delay_shifts_the_commands_by_whole_periods_per_input_and_batch(d):
    rng = np.random.default_rng(3)
    cmds = rng.normal(size=(8, 2, 3))  # 8 samples, a batch of 2, 3 inputs
    u0 = np.full((2, 3), 0.5)
    y = run(Delay(d), u0, cmds, 0.01)
    # closed form: u_k = u_cmd[k - d], u0 before the line has filled
    expect = np.concatenate([np.broadcast_to(u0, (d, 2, 3)), cmds[: 8 - d]])
    np.testing.assert_array_equal(y, expect)


def test_delay_in_a_chain_before_the_saturation():
    chain = ActuatorChain(Delay(2), Saturation(-1.0, 1.0))
    y = run(chain, [0.0], [[3.0], [-0.5], [-4.0], [0.2]], 0.01)
    np.testing.assert_array_equal(y[:, 0], [0.0, 0.0, 1.0, -0.5])


@pytest.mark.parametrize("bad", [-1, 1.5, True, "2", None])
def test_delay_refuses_a_non_whole_or_negative_number_of_periods(bad):
    with pytest.raises(ParameterError, match="whole number of law periods"):
        Delay(bad)


def test_delay_in_the_loop_delays_the_applied_input():
    """The loop's applied input is the command of d periods before (NumPy path)."""
    from rotorlab.laws import StateFeedback
    from rotorlab.sim import FullStateOutput

    model = Quadrotor6DOF.preset("004")
    x0 = model.hover_state()
    x0[6] = 0.05  # a roll offset: the law's command changes every sample
    law = StateFeedback(np.eye(4, 12) * 0.1, x_eq=model.hover_state(), u_eq=model.hover_input())
    kw = dict(x0=x0, t_final=0.1, dt_law=0.01, u0=model.hover_input(), fast=False)
    res = simulate(FullStateOutput(model), law, actuators=[Delay(2)], **kw)
    u, uc = np.asarray(res.u), np.asarray(res.u_cmd)
    np.testing.assert_array_equal(u[2:], uc[:-2])
    np.testing.assert_array_equal(u[:2], np.tile(model.hover_input(), (2, 1)))
