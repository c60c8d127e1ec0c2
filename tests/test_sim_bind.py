"""rotorlab.sim.bind: a loop is validated once into a frozen BoundLoop, then run.

Binding errors name the fix; a bound loop is immutable and holds no random state (equal
seeds give equal runs); the NumPy and the compiled loop run the same bound object and
agree; ``simulate`` is ``bind`` + ``run`` bit for bit; the parts follow the protocols of
rotorlab.sim.protocols.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from rotorlab.design import kalman, lqr, observer_gain
from rotorlab.errors import (
    DimensionError,
    InvalidNamesError,
    InvalidOptionError,
    InvalidTimeStepError,
    NonFiniteError,
)
from rotorlab.laws import Observer, OutputFeedback, StateFeedback, SteadyStateKalman
from rotorlab.linear import with_input_disturbance
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF, WheelPendulum
from rotorlab.sim import (
    RK4,
    Actuator,
    BoundLoop,
    BoundStopCondition,
    ConstantDisturbance,
    ConstantReference,
    Disturbance,
    FullStateOutput,
    Reference,
    Saturation,
    Sensor,
    SensorLike,
    StateBounds,
    StopConditionLike,
    bind,
    run,
    run_numpy,
    simulate,
)
from rotorlab.sim.compiled import CompiledPlan, run_compiled
from rotorlab.sim.sensors import sensors_004

FIELDS = ("t", "x", "y", "y_true", "u_cmd", "u", "r", "d", "estimates")
# The compiled loop evaluates the same expressions, but its sin/cos may differ from
# NumPy's by 1 ulp and the law's dot products sum in another order: ~1e-16 relative per
# step, grown by a stable closed loop over <= 100 steps to well below 1e-12 on states
# and commands of size <= 10 (test_sim_compiled.py observes ~4e-15).
TOL = 1e-12

QUAD = Quadrotor6DOF.preset("003")
X_EQ, U_EQ = QUAD.hover_state(), QUAD.hover_input()
SYSD = linearize(QUAD, operating_point(QUAD, X_EQ, U_EQ)).discretize(0.01)
K_LQR = lqr(SYSD, np.eye(12), np.eye(4)).K


def assert_equal_results(a: Any, b: Any) -> None:
    """Bit-for-bit equal results (arrays, names, events, outcomes)."""
    for name in FIELDS:
        va, vb = getattr(a, name), getattr(b, name)
        assert (va is None) == (vb is None), name
        if va is not None:
            np.testing.assert_array_equal(va, vb, err_msg=name)
    assert a.events == b.events and a.outcome == b.outcome
    assert a.outcomes == b.outcomes and a.lengths == b.lengths
    assert a.measurements == b.measurements and a.estimate_names == b.estimate_names


def assert_close_results(a: Any, b: Any) -> None:
    for name in FIELDS:
        va, vb = getattr(a, name), getattr(b, name)
        assert (va is None) == (vb is None), name
        if va is not None:
            assert va.shape == vb.shape, name
            np.testing.assert_allclose(va, vb, rtol=0, atol=TOL, err_msg=name)
    assert a.outcome == b.outcome and a.outcomes == b.outcomes and a.lengths == b.lengths
    assert [(e.t, e.kind, e.run) for e in a.events] == [(e.t, e.kind, e.run) for e in b.events]


def pendulum_loop() -> tuple[FullStateOutput, StateFeedback, dict[str, Any]]:
    """LQR at the wheel pendulum's upright equilibrium, through a noisy sensor (NumPy only)."""
    model = WheelPendulum()
    x_up = np.array([np.pi, np.pi, 0.0, 0.0])
    sysd = linearize(model, operating_point(model, x_up, [0.0])).discretize(0.01)
    K = lqr(sysd, np.diag([10.0, 10.0, 1.0, 1.0]), np.array([[1.0]])).K
    law = StateFeedback(K, x_eq=x_up, u_eq=[0.0])
    plant = FullStateOutput(model)
    sensor = Sensor(tuple(plant.outputs), noise_variance=1e-6)
    x0 = x_up + np.array([0.05, -0.03, 0.0, 0.0])
    kw: dict[str, Any] = {"x0": x0, "t_final": 0.5, "dt_law": 0.01, "sensors": sensor}
    return plant, law, kw


def kalman_law(form: str = "current") -> OutputFeedback:
    """LQR + steady-state Kalman on the 6 outputs, the hover thrust learnt as a bias."""
    aug = with_input_disturbance(SYSD, ["thrust"])
    kd = kalman(aug, np.diag([1e-6] * 12 + [1e-2]), 1e-4 * np.eye(6))
    est = SteadyStateKalman.from_design(aug, kd, form=form)
    return OutputFeedback(StateFeedback(np.hstack([K_LQR, np.zeros((4, 1))]), u_eq=U_EQ), est)


def observer_law() -> OutputFeedback:
    """LQR + a pole-placement (predictor) observer of the same augmented model."""
    aug = with_input_disturbance(SYSD, ["thrust"])
    L = observer_gain(aug, np.linspace(0.55, 0.79, 13))
    est = Observer(aug, L)
    return OutputFeedback(StateFeedback(np.hstack([K_LQR, np.zeros((4, 1))]), u_eq=U_EQ), est)


# ---------------------------------------------------------------- binding errors


def test_binding_errors_say_what_to_fix() -> None:
    plant, law, kw = pendulum_loop()
    rng = np.random.default_rng(0)
    with pytest.raises(TypeError, match=r"rotorlab Model .* has no 'states'"):
        bind(object(), law, rng=rng, **kw)
    with pytest.raises(TypeError, match=r"Controller protocol .* has no 'init'"):
        bind(plant, object(), rng=rng, **kw)
    with pytest.raises(InvalidTimeStepError, match="whole multiple of dt_law"):
        bind(plant, law, rng=rng, **{**kw, "t_final": 0.505})
    with pytest.raises(InvalidTimeStepError, match="positive finite number"):
        bind(plant, law, rng=rng, **{**kw, "dt_law": -0.01})
    with pytest.raises(InvalidOptionError, match="record_every must be >= 1"):
        bind(plant, law, rng=rng, record_every=0, **kw)
    with pytest.raises(DimensionError, match=r"x0 must have shape \(4,\)"):
        bind(plant, law, rng=rng, **{**kw, "x0": np.zeros(3)})
    with pytest.raises(NonFiniteError, match="give finite initial values"):
        bind(plant, law, rng=rng, **{**kw, "x0": [np.nan, 0.0, 0.0, 0.0]})
    with pytest.raises(InvalidNamesError, match=r"\['height'\] are not the outputs"):
        bind(plant, law, rng=rng, **{**kw, "sensors": Sensor(("height",))})
    with pytest.raises(DimensionError, match="takes 4 measurements but the loop gives it 1"):
        bind(plant, law, rng=rng, **{**kw, "sensors": Sensor((plant.outputs[0],))})
    with pytest.raises(InvalidNamesError, match=r"\['gust'\] are not the disturbances"):
        bind(plant, law, rng=rng, disturbances=ConstantDisturbance(("gust",), 1.0), **kw)
    with pytest.raises(DimensionError, match="reference has 2 channels"):
        bind(plant, law, rng=rng, reference=ConstantReference([0.0, 0.0]), **kw)
    with pytest.raises(InvalidOptionError, match="Sensor is random: pass rng="):
        bind(plant, law, **kw)
    with pytest.raises(TypeError, match=r"actuator 0 \(object\) needs init\(u0\) and apply"):
        bind(plant, law, rng=rng, actuators=[object()], **kw)
    with pytest.raises(InvalidNamesError, match=r"StateBounds names .* are not states"):
        bind(plant, law, rng=rng, stop=StateBounds(upper={"height": 1.0}), **kw)
    from rotorlab.sim import DormandPrince

    slow = {**kw, "integrator": DormandPrince()}
    with pytest.raises(InvalidOptionError, match=r"fast=True but integrator DormandPrince has no"):
        bind(plant, law, rng=rng, fast=True, **slow)


def test_running_checks_the_generator_and_the_backend() -> None:
    plant, law, kw = pendulum_loop()
    bound = bind(plant, law, rng=np.random.default_rng(0), **kw)
    assert bound.needs_rng and bound.random_part == "Sensor"
    with pytest.raises(InvalidOptionError, match="Sensor is random: pass rng="):
        run_numpy(bound)
    with pytest.raises(InvalidOptionError, match=r"\(got rng=7\)"):
        run_numpy(bound, 7)  # type: ignore[arg-type]
    plain = bind(FullStateOutput(QUAD), StateFeedback(K_LQR), x0=X_EQ, t_final=0.1, dt_law=0.01)
    assert not plain.needs_rng
    run_numpy(plain)  # no random part: no generator needed
    with pytest.raises(InvalidOptionError, match=r"rng must be a numpy\.random\.Generator"):
        run_numpy(plain, 7)  # type: ignore[arg-type]
    numpy_only = bind(plant, law, rng=np.random.default_rng(0), fast=False, **kw)
    assert numpy_only.compiled is None
    with pytest.raises(InvalidOptionError, match=r"no compiled plan .*run_numpy"):
        run_compiled(numpy_only, np.random.default_rng(0))


# ---------------------------------------------------------------- the bound object


def test_bound_loop_is_frozen_and_owns_its_arrays() -> None:
    plant, law, kw = pendulum_loop()
    x0 = np.array(kw["x0"])
    bound = bind(plant, law, rng=np.random.default_rng(0), **{**kw, "x0": x0})
    assert isinstance(bound, BoundLoop)
    with pytest.raises(dataclasses.FrozenInstanceError):
        bound.dt = 0.02  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        bound.names.states = ()  # type: ignore[misc]
    for a in (bound.x0, bound.u0, bound.lower, bound.upper):
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 1.0
    with pytest.raises(TypeError):
        bound.names.units["t"] = "min"  # type: ignore[index]
    x0[0] = 99.0  # the caller's array is not the bound one
    np.testing.assert_array_equal(bound.x0, kw["x0"])


def test_bound_loop_resolves_names_rates_and_sizes() -> None:
    model = Quadrotor6DOF.preset("003")
    pos = Sensor(("x", "y", "z"), dt=0.03, noise_variance=2.5e-5, name="pos")
    ang = Sensor(("phi", "theta", "psi"), noise_variance=1e-5)
    bound = bind(
        model,
        kalman_law(),
        x0=np.zeros((2, 12)),
        t_final=0.3,
        dt_law=0.01,
        u0=U_EQ,
        sensors=[pos, ang],
        disturbances=ConstantDisturbance(("A_x", "m_payload"), (0.1, 0.05)),
        rng=np.random.default_rng(0),
        record_every=2,
        fast=True,
    )
    assert bound.batch_shape == (2,) and bound.is_batch and bound.n_runs == 2
    assert bound.n_steps == 30 and bound.n_records == 16
    np.testing.assert_allclose(bound.record_times, 0.02 * np.arange(16), rtol=0, atol=1e-15)
    assert bound.u0.shape == (2, 4)  # broadcast to the batch
    outs = tuple(model.outputs)
    assert bound.sensor_index == (
        tuple(outs.index(o) for o in ("x", "y", "z")),
        tuple(outs.index(o) for o in ("phi", "theta", "psi")),
    )
    assert bound.sensor_ratio == (3, 1)
    dn = tuple(model.disturbances)
    assert bound.disturbance_index == ((dn.index("A_x"), dn.index("m_payload")),)
    assert bound.names.measurements == ("x", "y", "z", "phi", "theta", "psi")
    assert bound.has_estimate and len(bound.names.estimate_names) == 13
    assert bound.names.units["t"] == "s"
    assert isinstance(bound.compiled, CompiledPlan)  # every part has a kernel
    assert "OutputFeedback" in bound.compiled.labels and bound.compiled_note == ""
    assert bind(model, kalman_law(), x0=X_EQ, t_final=0.1, dt_law=0.01, fast=False).compiled is None


# ---------------------------------------------------------------- running


def test_equal_seeds_give_equal_runs_of_one_bound_loop() -> None:
    plant, law, kw = pendulum_loop()
    bound = bind(plant, law, rng=np.random.default_rng(0), **kw)
    a = run_numpy(bound, np.random.default_rng(3))
    b = run_numpy(bound, np.random.default_rng(3))
    c = run_numpy(bound, np.random.default_rng(4))
    assert_equal_results(a, b)
    assert np.max(np.abs(a.y - c.y)) > 1e-5  # the noise differs with the seed
    np.testing.assert_array_equal(bound.x0, kw["x0"])  # running leaves the bound loop alone


def test_equal_seeds_give_equal_compiled_runs() -> None:
    bound = bind(
        Quadrotor6DOF.preset("003"),
        kalman_law(),
        x0=np.zeros(12),
        t_final=0.5,
        dt_law=0.01,
        u0=U_EQ,
        sensors=list(sensors_004()),
        rng=np.random.default_rng(0),
        fast=True,
    )
    assert bound.compiled is not None
    a = run(bound, np.random.default_rng(5))
    b = run(bound, np.random.default_rng(5))
    assert_equal_results(a, b)


def test_simulate_is_bind_then_run_bit_for_bit() -> None:
    plant, law, kw = pendulum_loop()
    kw = {**kw, "stop": StateBounds(upper={plant.states[0]: 0.2}), "actuators": Saturation(-1, 1)}
    a = simulate(plant, law, rng=np.random.default_rng(2), **kw)
    b = run(bind(plant, law, rng=np.random.default_rng(0), **kw), np.random.default_rng(2))
    assert_equal_results(a, b)
    quad = {"x0": X_EQ + 0.1, "t_final": 0.5, "dt_law": 0.01, "u0": U_EQ}
    law2 = StateFeedback(K_LQR, x_eq=X_EQ, u_eq=U_EQ)
    for fast in (None, False):
        a = simulate(FullStateOutput(QUAD), law2, fast=fast, **quad)
        b = run(bind(FullStateOutput(QUAD), law2, fast=fast, **quad))
        assert_equal_results(a, b)


LAWS = {
    "state feedback": lambda: StateFeedback(K_LQR, x_eq=X_EQ, u_eq=U_EQ, Nx=np.eye(12)[:, :3]),
    "kalman current": lambda: kalman_law("current"),
    "kalman predictor": lambda: kalman_law("predictor"),
    "observer": observer_law,
}


@pytest.mark.parametrize("name", list(LAWS))
def test_numpy_and_compiled_runs_of_one_bound_loop_agree(name: str) -> None:
    law = LAWS[name]()
    full = name == "state feedback"
    model = FullStateOutput(QUAD) if full else QUAD
    X0 = np.tile(X_EQ, (2, 1))
    X0[0, 0], X0[1, 6], X0[1, 9] = 0.3, 0.1, 6.0  # a roll-rate kick saturates tau_x
    bound = bind(
        model,
        law,
        x0=X0,
        t_final=1.0,
        dt_law=0.01,
        integrator=RK4(dt=0.002),
        u0=U_EQ,
        reference=ConstantReference([0.5, 0.0, 0.0]) if full else None,
        disturbances=ConstantDisturbance(("A_y",), 0.05),
        stop=StateBounds(lower={"z": -5.0}),
        record_every=2,
        fast=True,
    )
    assert bound.compiled is not None, bound.compiled_note
    fast = run(bound)  # the backend bind chose: compiled
    slow = run_numpy(bound)
    assert any(e.kind == "saturation onset" for e in slow.events) or not full
    assert_close_results(fast, slow)
    assert_equal_results(fast, run_compiled(bound))


def test_parts_without_a_kernel_fall_back_to_numpy_with_the_reason() -> None:
    from rotorlab.sim import DormandPrince, FunctionReference, Predicate

    law = StateFeedback(K_LQR, x_eq=X_EQ, u_eq=U_EQ)
    kw: dict[str, Any] = {"x0": X_EQ, "t_final": 0.1, "dt_law": 0.01, "u0": U_EQ}
    model = FullStateOutput(QUAD)
    law_r = StateFeedback(K_LQR, x_eq=X_EQ, u_eq=U_EQ, Nx=np.eye(12)[:, :1])
    ref = FunctionReference(lambda t: np.array([0.1 * t]), size=1)
    cases = {
        "stop condition Predicate has no compiled kernel": bind(
            model, law, stop=Predicate(lambda t, x, u: x[..., 2] > 100.0), **kw
        ),
        "reference FunctionReference: its function": bind(model, law_r, reference=ref, **kw),
        "integrator DormandPrince has no compiled kernel": bind(
            model, law, integrator=DormandPrince(), **kw
        ),
    }
    for why, bound in cases.items():
        assert bound.compiled is None and bound.compiled_note.startswith(why)
        result = run(bound)
        assert result.outcome.ok and result.backend == "numpy"
        assert result.backend_note == bound.compiled_note


def test_output_feedback_with_limits_runs_compiled_and_equals_numpy() -> None:
    plain = kalman_law()
    limited = OutputFeedback(plain.controller, plain.estimator, u_max=100.0, u_min=-100.0)
    assert plain.is_plain and not limited.is_plain
    kw: dict[str, Any] = {"x0": X_EQ, "t_final": 0.1, "dt_law": 0.01, "u0": U_EQ}
    bound = bind(QUAD, limited, fast=True, **kw)
    assert bound.compiled is not None
    # the limits are far outside the commands here: both laws give the same run
    np.testing.assert_allclose(run(bound).x, run_numpy(bind(QUAD, plain, **kw)).x, atol=1e-13)


# ---------------------------------------------------------------- protocols


def test_the_parts_follow_the_protocols() -> None:
    from rotorlab.sim import DrydenWind, FunctionReference, LinearDrag, Predicate, WindForce

    assert isinstance(Sensor(("x",)), SensorLike)
    assert isinstance(Saturation(-1.0, 1.0), Actuator)
    assert isinstance(ConstantDisturbance(("A_x",), 1.0), Disturbance)
    wind = WindForce.for_model(QUAD, DrydenWind.low_altitude(5.0, 10.0), LinearDrag(0.1))
    assert isinstance(wind, Disturbance)
    assert isinstance(ConstantReference([0.0]), Reference)
    assert isinstance(FunctionReference(lambda t: [t], 1), Reference)
    bounds = StateBounds(upper={"z": 1.0})
    assert isinstance(bounds, StopConditionLike)
    assert isinstance(bounds.bind(QUAD), BoundStopCondition)
    assert isinstance(Predicate(lambda t, x, u: False), StopConditionLike)
    # a part that lacks a member is not one
    assert not isinstance(object(), Actuator)
    assert not isinstance(Saturation(-1.0, 1.0), SensorLike)


def test_state_bounds_index_form() -> None:
    b = StateBounds(lower={"z": -1.0}, upper={"x": 2.0}).bind(QUAD)
    idx, lo, hi = b.index_form()
    states = tuple(QUAD.states)
    assert idx.tolist() == [states.index("x"), states.index("z")]  # sorted by name
    np.testing.assert_array_equal(lo, [-np.inf, -1.0])
    np.testing.assert_array_equal(hi, [2.0, np.inf])
    with pytest.raises(TypeError, match="call bind"):
        StateBounds(upper={"x": 1.0}).index_form()
