"""Issue 21: the estimate-divergence guard (rotorlab.sim.EstimateDivergence): a run ends
when the law's estimate leaves the truth, in the NumPy loop and the compiled loop, and
quad-course's report names the loss."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from rotorlab.errors import InvalidNamesError, InvalidOptionError
from rotorlab.models import Quadrotor6DOF
from rotorlab.sim import EstimateDivergence, simulate
from rotorlab.sim.kernels import KernelContext
from rotorlab.sim.part_kernels import estimate_error_check
from rotorlab.sim.sensors import Sensor

QUAD = Quadrotor6DOF.preset("004")
NAMES = (*QUAD.states, "thrust_bias")


def test_check_reason_and_compiled_kernel_agree():
    g = EstimateDivergence({"z": 0.3, "phi": 0.1}).bind(QUAD).bind_estimate(NAMES)
    x = np.zeros((4, 12))
    e = np.zeros((4, 13))
    e[1, 2] = 0.29  # inside
    e[2, 2] = -0.31  # beyond, below the truth
    e[3, 6] = np.nan  # a non-finite estimate is lost too
    x[3, 6] = 0.05
    hit = g.check(0.0, x, e)
    np.testing.assert_array_equal(hit, [False, False, True, True])
    assert g.reason(2.5, x, e, 2) == (
        "lost the estimate: |z estimate - z| = 0.31, beyond its 0.3 limit, at t = 2.5 s"
    )
    assert "|phi estimate - phi| = nan" in g.reason(2.5, x, e, 3)
    k = g.compiled_kernel(KernelContext(n_runs=4, dt=0.01, u0=None, x0=x, rng=None))
    out = np.zeros(4, dtype=np.bool_)
    estimate_error_check(k.data, 0.0, x, e, out)
    np.testing.assert_array_equal(out, hit)
    # the estimate's own order: its names, not the model's
    perm = EstimateDivergence({"z": 0.3}).bind(QUAD).bind_estimate(("thrust_bias", "z"))
    np.testing.assert_array_equal(
        perm.check(0.0, np.zeros((2, 12)), np.array([[9.0, 0.1], [0.0, 0.4]])), [False, True]
    )


def test_limits_from_a_covariance():
    P = np.diag([0.04, 0.01])
    g = EstimateDivergence.from_covariance(P, ("x", "z"), 5.0)
    assert g.limits == {"x": pytest.approx(1.0), "z": pytest.approx(0.5)}
    with pytest.raises(InvalidOptionError, match="2 x 2"):
        EstimateDivergence.from_covariance(np.eye(3), ("x", "z"), 5.0)
    with pytest.raises(InvalidOptionError, match="> 0"):
        EstimateDivergence.from_covariance(np.diag([1.0, 0.0]), ("x", "z"), 5.0)


def test_bad_settings_and_names_are_refused():
    for bad in ({}, {"z": 0.0}, {"z": -1.0}, {"z": math.inf}, {"z": True}, {"z": "1"}, {1: 1.0}):
        with pytest.raises(InvalidOptionError):
            EstimateDivergence(bad)
    with pytest.raises(InvalidOptionError):
        EstimateDivergence({"z": 1.0}, status="completed")
    with pytest.raises(InvalidNamesError, match="not states"):
        EstimateDivergence({"altitude": 1.0}).bind(QUAD)
    with pytest.raises(InvalidNamesError, match="the law estimates"):
        EstimateDivergence({"z": 1.0}).bind(QUAD).bind_estimate(("x", "y"))
    with pytest.raises(TypeError, match="bind"):
        EstimateDivergence({"z": 1.0}).check(0.0, np.zeros(12), np.zeros(13))


@functools.cache
def _default_loop():
    from rotorlab.scenarios.quad_course import campaign_scenario, load_config

    return load_config(), campaign_scenario()  # lqg, planned: the filter and the guard


def _course_loop(z_bias: float):
    """The default course's LQG closed loop, its position sensor biased by z_bias in z."""
    config, sc = _default_loop()
    sensors = (
        Sensor(("x", "y", "z"), noise_variance=config.sigma2_pos, bias=[0.0, 0.0, z_bias]),
        Sensor(("phi", "theta", "psi"), noise_variance=config.sigma2_ang),
    )
    x0 = QUAD.hover_state(config.course.start)
    kw = dict(
        x0=x0,
        t_final=sc.t_final,
        dt_law=sc.dt_law,
        u0=QUAD.hover_input(),
        sensors=sensors,
        actuators=sc.actuators,
        reference=sc.reference,
        integrator=sc.integrator,
        stop=sc.stop,
        rng=np.random.default_rng(0),
    )
    return sc, kw


def test_a_biased_position_sensor_ends_the_flight_at_the_estimate_guard():
    from rotorlab.scenarios.quad_course import LOSS_ESTIMATE_M, loss_of_control

    sc, kw = _course_loop(0.5)
    res = simulate(sc.model, sc.law, fast=False, **kw)
    assert res.estimate_names[:13] == NAMES  # the filter names its estimates
    assert res.outcome.status == "diverged"
    assert res.outcome.reason.startswith("lost the estimate: |z estimate - z|")
    e = np.asarray(res.estimates)[:, 2] - np.asarray(res.x)[:, 2]
    assert abs(e[-1]) > LOSS_ESTIMATE_M >= np.abs(e[:-1]).max()  # the first sample beyond
    assert res.t[-1] < 3.0  # the filter follows the 0.5 m bias within a few law periods
    loss = loss_of_control(res.outcome, 0, 7)
    assert loss["kind"] == "estimate" and loss["t_s"] == pytest.approx(res.t[-1])
    # a sound sensor flies on (the same loop, no bias): not ended by the guard
    sc0, kw0 = _course_loop(0.0)
    kw0["t_final"] = 1.0
    ok = simulate(sc0.model, sc0.law, fast=False, **kw0)
    assert ok.outcome.status == "completed", ok.outcome


@pytest.mark.compiled
def test_the_compiled_loop_ends_at_the_same_sample_with_the_same_reason():
    sc, kw = _course_loop(0.5)
    a = simulate(sc.model, sc.law, fast=False, **kw)
    kw["rng"] = np.random.default_rng(0)  # the same noise again
    b = simulate(sc.model, sc.law, fast=True, **kw)
    assert b.outcome.reason == a.outcome.reason and b.t[-1] == a.t[-1]
    np.testing.assert_allclose(b.x, a.x, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b.estimates, a.estimates, rtol=1e-9, atol=1e-9)
