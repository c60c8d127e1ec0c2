"""The closed loop of rotorlab.sim: order of operations, hold, rates, stops, faults, batches."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import pytest
from scipy.linalg import expm

from rotorlab.design import kalman, lqr
from rotorlab.errors import (
    DimensionError,
    InvalidNamesError,
    InvalidOptionError,
    InvalidTimeStepError,
    NonFiniteError,
)
from rotorlab.laws import OutputFeedback, StateFeedback, SteadyStateKalman
from rotorlab.linear import StateSpace, discretize
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Model, Params, Quadrotor6DOF, WheelPendulum
from rotorlab.sim import (
    RK4,
    ConstantReference,
    DormandPrince,
    Euler,
    FullStateOutput,
    FunctionReference,
    Predicate,
    StateBounds,
    StepReference,
    simulate,
)
from rotorlab.sim.result import Event

# ---------------------------------------------------------------- test doubles


class _NoParams(Params):
    pass


class LinearPlant(Model):
    """x' = A x + B u + E d, y = C x + D u (a Model with a fixed linear right-hand side)."""

    states: ClassVar[tuple[str, ...]] = ("pos", "vel")
    inputs: ClassVar[tuple[str, ...]] = ("force",)
    outputs: ClassVar[tuple[str, ...]] = ("pos", "vel")
    disturbances: ClassVar[tuple[str, ...]] = ("push", "drift")
    params_type: ClassVar[type[Params]] = _NoParams

    def __init__(self, A: Any, B: Any, C: Any = None, D: Any = None, bound: float = np.inf):
        super().__init__()
        self.A, self.B = np.asarray(A, float), np.asarray(B, float)
        self.C = np.eye(2) if C is None else np.asarray(C, float)
        self.D = np.zeros((2, 1)) if D is None else np.asarray(D, float)
        self.E = np.array([[0.0, 1.0], [1.0, 0.0]])
        self.bound = bound

    def f(self, x: Any, u: Any, d: Any = None, p: Any = None) -> np.ndarray:
        out = x @ self.A.T + u @ self.B.T
        return out if d is None else out + d @ self.E.T

    def h(self, x: Any, u: Any, p: Any = None) -> np.ndarray:
        return x @ self.C.T + u @ self.D.T

    @property
    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array([-self.bound]), np.array([self.bound])


A2 = np.array([[0.0, 1.0], [-2.0, -0.3]])
B2 = np.array([[0.0], [1.0]])
DT = 0.1


def plant_and_law() -> tuple[LinearPlant, StateFeedback, StateSpace]:
    plant = LinearPlant(A2, B2)
    sysd = discretize(StateSpace(A2, B2, np.eye(2), np.zeros((2, 1))), DT, "zoh")
    K = lqr(sysd, np.eye(2), np.array([[0.5]])).K
    return plant, StateFeedback(K), sysd


class Recorder:
    """A law that logs what it receives and returns a fixed command sequence."""

    nin, nref, nout = 2, 1, 1

    def __init__(self, commands: np.ndarray) -> None:
        self.commands = commands

    def init(self) -> int:
        return 0

    def step(self, s: int, y: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, int]:
        return np.atleast_1d(self.commands[min(s, len(self.commands) - 1)]), s + 1


class CountingSensor:
    """Measures some outputs exactly and adds the number of samples it has taken."""

    needs_rng = False

    def __init__(self, outputs: tuple[str, ...], dt: float | None) -> None:
        self.outputs, self.dt = outputs, dt

    def init(self, rng: Any, batch_shape: tuple[int, ...]) -> int:
        return 0

    def measure(self, s: int, t: float, y: np.ndarray) -> tuple[np.ndarray, int]:
        return y + s, s + 1


class SineDisturbance:
    """Writes sin(t) + 0 * x into one channel (sampled at the law instants)."""

    needs_rng = False
    channels = ("push",)

    def init(self, rng: Any, batch_shape: tuple[int, ...]) -> None:
        return None

    def sample(self, s: None, t: float, x: np.ndarray) -> tuple[np.ndarray, None]:
        return np.full((*x.shape[:-1], 1), np.sin(3.0 * t)), None


class HalfActuator:
    """Applies half the command."""

    def init(self, u0: np.ndarray) -> None:
        return None

    def apply(self, s: None, u: np.ndarray, dt: float) -> tuple[np.ndarray, None]:
        return 0.5 * u, None


class NoisySensor:
    """A random sensor without needs_rng = False."""

    outputs = ("pos",)
    dt = None

    def init(self, rng: np.random.Generator, batch_shape: tuple[int, ...]) -> None:
        return None

    def measure(self, s: None, t: float, y: np.ndarray) -> tuple[np.ndarray, None]:
        return y, None


# ---------------------------------------------------------------- the loop contract


@pytest.mark.parametrize(
    "integrator",
    [RK4(dt=DT / 200), DormandPrince(rtol=1e-12, atol=1e-14)],
    ids=["rk4-fine", "dopri-tight"],
)
def test_linear_plant_reproduces_the_exact_discrete_closed_loop(integrator: Any) -> None:
    plant, law, sysd = plant_and_law()
    x0 = np.array([1.0, -0.5])
    res = simulate(plant, law, x0=x0, t_final=3.0, dt_law=DT, integrator=integrator)
    assert res.outcome.status == "completed"
    x = x0.copy()
    for k in range(31):
        np.testing.assert_allclose(res.x[k], x, rtol=0, atol=1e-11)
        u = -law.K @ x
        np.testing.assert_allclose(res.u[k], u, rtol=0, atol=1e-11)
        x = sysd.A @ x + sysd.B @ u
    # RK4 with h = 5e-4 on ||A|| ~ 2: local error ~ (h ||A||)^5 / 120 per substep, far below
    # 1e-11 over 6000 substeps; Dormand-Prince at rtol 1e-12 likewise. Round-off dominates.


def test_plant_integrated_with_zoh_of_u_and_d() -> None:
    # x' = E d + B u: pos' = d_drift, vel' = u + d_push: both held over each period, so
    # the integral is exact for any integrator of order >= 1 (Euler included)
    plant = LinearPlant(np.zeros((2, 2)), B2)
    cmds = np.array([1.0, -2.0, 0.5, 3.0, 0.0])
    res = simulate(
        plant,
        Recorder(cmds),
        x0=[0.0, 0.0],
        t_final=0.5,
        dt_law=DT,
        integrator=Euler(dt=DT),
        disturbances=[SineDisturbance()],
    )
    d = np.sin(3.0 * DT * np.arange(6))
    np.testing.assert_allclose(res.disturbance("push"), d, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(res.disturbance("drift"), 0.0)
    vel = np.concatenate([[0.0], np.cumsum(DT * (cmds + d[:5]))])
    # a sum of 5 products: round-off 1e-15
    np.testing.assert_allclose(res.state("vel"), vel, rtol=0, atol=1e-14)


def test_outputs_use_the_previous_applied_input() -> None:
    # y = x + D u with u_{-1} = u0: the law at t_k sees h(x_k, u_{k-1})
    plant = LinearPlant(np.zeros((2, 2)), np.zeros((2, 1)), D=np.array([[1.0], [0.0]]))
    cmds = np.array([4.0, 5.0, 6.0])
    res = simulate(plant, Recorder(cmds), x0=[0.0, 0.0], t_final=0.2, dt_law=DT, u0=[7.0])
    np.testing.assert_array_equal(res.output("pos"), [7.0, 4.0, 5.0])
    np.testing.assert_array_equal(res.command("force"), [4.0, 5.0, 6.0])


def test_multirate_sensor_holds_between_samples() -> None:
    plant = LinearPlant(np.zeros((2, 2)), B2)
    slow = CountingSensor(("pos",), 3 * DT)
    fast = CountingSensor(("vel",), None)
    res = simulate(
        plant,
        Recorder(np.ones(10)),
        x0=[0.0, 0.0],
        t_final=0.7,
        dt_law=DT,
        sensors=[slow, fast],
        integrator=RK4(dt=DT),
    )
    assert res.measurements == ("pos", "vel")
    pos_true = res.output("pos")
    # the slow sensor samples at k = 0, 3, 6 (its j-th sample adds j) and holds
    held = np.array(
        [
            pos_true[0],
            pos_true[0],
            pos_true[0],
            pos_true[3] + 1,
            pos_true[3] + 1,
            pos_true[3] + 1,
            pos_true[6] + 2,
            pos_true[6] + 2,
        ]
    )
    np.testing.assert_array_equal(res.measurement("pos"), held)
    np.testing.assert_array_equal(res.measurement("vel"), res.output("vel") + np.arange(8))


def test_actuator_then_input_bounds_with_saturation_events() -> None:
    plant = LinearPlant(np.zeros((2, 2)), B2, bound=1.0)
    cmds = np.array([1.0, 3.0, 4.0, 0.0, -5.0])
    res = simulate(
        plant,
        Recorder(cmds),
        x0=[0.0, 0.0],
        t_final=0.4,
        dt_law=DT,
        actuators=HalfActuator(),
    )
    np.testing.assert_array_equal(res.input("force"), [0.5, 1.0, 1.0, 0.0, -1.0])
    np.testing.assert_array_equal(res.command("force"), cmds)
    sat = [e for e in res.events if e.kind == "saturation onset"]
    assert [e.t for e in sat] == pytest.approx([0.1, 0.4])  # onsets, not every clipped step
    assert "'force'" in sat[0].detail and "upper bound 1" in sat[0].detail


def test_reference_sees_the_true_state_and_steps() -> None:
    plant, law0, _ = plant_and_law()
    law = StateFeedback(law0.K, Nx=np.array([[1.0], [0.0]]))
    ref = StepReference([0.0, 1.0], [[0.0], [2.0]])
    res = simulate(plant, law, x0=[0.0, 0.0], t_final=2.0, dt_law=DT, reference=ref)
    assert np.all(res.reference("r0")[:10] == 0.0) and np.all(res.reference("r0")[10:] == 2.0)
    steps = [e for e in res.events if e.kind == "reference step"]
    assert [e.t for e in steps] == pytest.approx([1.0])
    # the law at t_k used r_k: u_k = -K (x_k - Nx r_k)
    k = 10
    np.testing.assert_allclose(
        res.u[k], -law.K @ (res.x[k] - np.array([2.0, 0.0])), rtol=0, atol=1e-14
    )


def test_function_reference_and_record_every() -> None:
    plant, law0, _ = plant_and_law()
    law = StateFeedback(law0.K, Nx=np.array([[1.0], [0.0]]))
    ref = FunctionReference(lambda t: [np.cos(t)], 1)
    full = simulate(plant, law, x0=[0.0, 0.0], t_final=1.0, dt_law=DT, reference=ref)
    thin = simulate(
        plant, law, x0=[0.0, 0.0], t_final=1.0, dt_law=DT, reference=ref, record_every=2
    )
    np.testing.assert_array_equal(thin.x, full.x[::2])
    np.testing.assert_allclose(thin.t, full.t[::2], rtol=0, atol=1e-15)
    np.testing.assert_allclose(full.reference("r0"), np.cos(full.t), rtol=0, atol=1e-15)


# ---------------------------------------------------------------- stops and faults


def test_state_bounds_stop_as_diverged_with_the_state_name() -> None:
    plant = LinearPlant(np.array([[1.0, 0.0], [0.0, 0.0]]), B2)  # pos' = pos: e^t
    res = simulate(
        plant,
        Recorder(np.zeros(1)),
        x0=[1.0, 0.0],
        t_final=5.0,
        dt_law=DT,
        stop=StateBounds(upper={"pos": 10.0}),
    )
    assert res.outcome.status == "diverged"
    # e^t > 10 first at the sample t = 2.4 s (e^2.3 = 9.97)
    assert res.outcome.t == pytest.approx(2.4)
    assert "'pos'" in res.outcome.reason and "2.4" in res.outcome.reason
    assert res.t[-1] == pytest.approx(2.4) and res.x[-1, 0] > 10.0


def test_predicate_stops_cleanly() -> None:
    plant, law, _ = plant_and_law()
    res = simulate(
        plant,
        law,
        x0=[1.0, 0.0],
        t_final=10.0,
        dt_law=DT,
        stop=Predicate(lambda t, x, u: abs(x[0]) < 0.05, "settled"),
    )
    assert res.outcome.status == "stopped"
    assert res.outcome.reason.startswith("settled at t = ")
    assert abs(res.x[-1, 0]) < 0.05 and np.all(np.abs(res.x[:-1, 0]) >= 0.05)


def test_finite_escape_diverges_without_raising() -> None:
    class Blowup(LinearPlant):
        def f(self, x: Any, u: Any, d: Any = None, p: Any = None) -> np.ndarray:
            return np.stack([x[..., 0] ** 2, 0.0 * x[..., 1]], axis=-1)

    plant = Blowup(A2, B2)
    for integ in (RK4(dt=0.01), DormandPrince()):
        res = simulate(
            plant, Recorder(np.zeros(1)), x0=[1.0, 0.0], t_final=3.0, dt_law=DT, integrator=integ
        )
        assert res.outcome.status == "diverged"
        # x' = x^2 from 1 escapes at t = 1: the run ends within a period of it
        assert 0.9 <= res.outcome.t <= 1.3, res.outcome
        assert np.all(np.isfinite(res.x))
        assert "'pos'" in res.outcome.reason or "integrator" in res.outcome.reason


def test_nan_law_stops_with_its_time() -> None:
    plant = LinearPlant(A2, B2)
    cmds = np.array([0.0] * 5 + [np.nan])
    res = simulate(plant, Recorder(cmds), x0=[1.0, 0.0], t_final=2.0, dt_law=DT)
    assert res.outcome.status == "diverged"
    assert res.outcome.reason == "law produced a non-finite command (NaN or inf) at t = 0.5 s"
    assert res.t[-1] == pytest.approx(0.5) and np.isnan(res.u_cmd[-1, 0])
    assert (
        Event(0.5, "diverged", "law produced a non-finite command (NaN or inf) at t = 0.5 s")
        in res.events
    )


# ---------------------------------------------------------------- batches


def quad_loop() -> tuple[FullStateOutput, StateFeedback, np.ndarray, np.ndarray]:
    model = Quadrotor6DOF.preset("003")
    xe, ue = model.hover_state(), model.hover_input()
    sysd = linearize(model, operating_point(model, xe, ue)).discretize(0.01)
    K = lqr(sysd, np.eye(12), np.eye(4)).K
    return FullStateOutput(model), StateFeedback(K, x_eq=xe, u_eq=ue), xe, ue


def test_batch_equals_single_runs() -> None:
    model, law, xe, ue = quad_loop()
    X0 = np.tile(xe, (3, 1))
    X0[0, 0], X0[1, 2], X0[2, 6] = 1.0, -0.5, 0.3
    kw = dict(t_final=1.0, dt_law=0.01, integrator=RK4(dt=0.002), u0=ue)
    batch = simulate(model, law, x0=X0, **kw)
    assert batch.is_batch and batch.x.shape == (101, 3, 12)
    for i in range(3):
        one = simulate(model, law, x0=X0[i], **kw)
        # same operations on a row vs a (3, 12) batch: matmul summation order differs
        # at round-off only (observed 6e-16)
        np.testing.assert_allclose(batch.run(i).x, one.x, rtol=0, atol=1e-13)
        np.testing.assert_allclose(batch.run(i).u, one.u, rtol=0, atol=1e-12)
        assert batch.run(i).outcome == one.outcome


def test_batch_with_one_diverging_run() -> None:
    plant = LinearPlant(np.array([[1.0, 0.0], [0.0, 0.0]]), B2)
    X0 = np.array([[1.0, 0.0], [0.1, 0.0], [20.0, 0.0]])
    kw = dict(t_final=3.0, dt_law=DT, stop=StateBounds(upper={"pos": 10.0}))
    law = StateFeedback(np.zeros((1, 2)))
    batch = simulate(plant, law, x0=X0, **kw)
    assert batch.outcome.status == "diverged" and "2 of 3 runs" in batch.outcome.reason
    for i in range(3):
        one = simulate(plant, law, x0=X0[i], **kw)
        assert batch.outcomes[i] == one.outcome
        np.testing.assert_array_equal(batch.run(i).x, one.x)
    assert np.isnan(batch.x[-1, 0]).all() and np.isfinite(batch.x[-1, 1]).all()


# ---------------------------------------------------------------- laws from rotorlab


def test_output_feedback_with_kalman_records_estimates() -> None:
    plant = LinearPlant(A2, B2, C=np.array([[1.0, 0.0], [0.0, 0.0]]))
    sysd = discretize(StateSpace(A2, B2, np.array([[1.0, 0.0]]), np.zeros((1, 1))), DT, "zoh")
    K = lqr(sysd, np.eye(2), np.array([[0.5]])).K
    kd = kalman(sysd, 0.01 * np.eye(2), np.array([[1e-4]]))
    est = SteadyStateKalman.from_design(sysd, kd, form="predictor")
    law = OutputFeedback(StateFeedback(K), est)

    class OnePos(CountingSensor):
        def measure(self, s: int, t: float, y: np.ndarray) -> tuple[np.ndarray, int]:
            return y, s

    res = simulate(
        plant, law, x0=[1.0, 0.0], t_final=6.0, dt_law=DT, sensors=OnePos(("pos",), None)
    )
    assert res.estimates is not None and res.estimates.shape == (61, 2)
    np.testing.assert_array_equal(res.estimates[0], 0.0)  # x̂[0|-1] = 0
    # the plant is integrated to ~1e-11 of its zoh discretization, so the estimation
    # error follows e[k+1] = (A - L C) e[k] exactly, from e[0] = x̂[0|-1] - x0 = -x0
    F = sysd.A - kd.L @ sysd.C
    e = -np.array([1.0, 0.0])
    for k in range(61):
        # RK4 at h = 0.01 on ||A|| ~ 2: 1e-10 per period, accumulated over 60 periods
        np.testing.assert_allclose(res.estimates[k] - res.x[k], e, rtol=0, atol=1e-9)
        e = F @ e


def test_wheel_pendulum_lqr_with_dormand_prince() -> None:
    model = WheelPendulum()
    x_up = np.array([np.pi, np.pi, 0.0, 0.0])
    op = operating_point(model, x_up, [0.0])
    sysd = linearize(model, op).discretize(0.01)
    K = lqr(sysd, np.diag([10.0, 10.0, 1.0, 1.0]), np.array([[1.0]])).K
    law = StateFeedback(K, x_eq=x_up, u_eq=[0.0])
    x0 = x_up + np.array([0.05, -0.03, 0.0, 0.0])
    res = simulate(
        FullStateOutput(model),
        law,
        x0=x0,
        t_final=3.0,
        dt_law=0.01,
        integrator=DormandPrince(rtol=1e-8, atol=1e-10),
    )
    assert res.outcome.status == "completed"
    # 0.06 rad off the inverted equilibrium, caught by the LQR: back within 1e-3 in 3 s
    assert np.max(np.abs(res.x[-1] - x_up)) < 1e-3
    rk4 = simulate(FullStateOutput(model), law, x0=x0, t_final=3.0, dt_law=0.01)
    # RK4 at 1 ms vs adaptive at rtol 1e-8: the same trajectory to ~1e-8
    np.testing.assert_allclose(rk4.x, res.x, rtol=0, atol=1e-7)


# ---------------------------------------------------------------- bad input


def test_bad_input_messages_name_things() -> None:
    plant, law, _ = plant_and_law()
    ok: dict[str, Any] = dict(x0=[0.0, 0.0], t_final=1.0, dt_law=DT)
    with pytest.raises(DimensionError, match=r"outputs 2 commands .* 1 inputs \['force'\]"):
        simulate(plant, StateFeedback(np.ones((2, 2))), **ok)
    with pytest.raises(DimensionError, match=r"takes 2 measurements .* \['pos'\]"):
        simulate(plant, law, sensors=CountingSensor(("pos",), None), **ok)
    with pytest.raises(
        InvalidNamesError, match=r"\['height'\] are not the outputs of LinearPlant: \['pos'"
    ):
        simulate(plant, law, sensors=CountingSensor(("height",), None), **ok)
    with pytest.raises(InvalidTimeStepError, match="sensor 0 dt"):
        simulate(plant, law, sensors=CountingSensor(("pos", "vel"), 0.25), **ok)

    class Wind(SineDisturbance):
        channels = ("gust",)

    with pytest.raises(
        InvalidNamesError, match=r"\['gust'\] are not the disturbances of LinearPlant: \['push'"
    ):
        simulate(plant, law, disturbances=Wind(), **ok)
    with pytest.raises(DimensionError, match="reference has 2 channels"):
        simulate(plant, law, reference=ConstantReference([1.0, 2.0]), **ok)
    with pytest.raises(DimensionError, match=r"x0 must have shape \(2,\) .*'pos', 'vel'"):
        simulate(plant, law, **{**ok, "x0": [1.0, 2.0, 3.0]})
    with pytest.raises(NonFiniteError, match="'vel'"):
        simulate(plant, law, **{**ok, "x0": [1.0, np.nan]})
    with pytest.raises(InvalidTimeStepError, match="whole multiple of dt_law"):
        simulate(plant, law, **{**ok, "t_final": 1.05})
    with pytest.raises(InvalidOptionError, match="NoisySensor is random: pass rng="):
        simulate(plant, StateFeedback(np.ones((1, 1))), sensors=NoisySensor(), **ok)
    with pytest.raises(TypeError, match="integrator object"):
        simulate(plant, law, integrator="rk4", **ok)
    # with a Generator the random sensor runs
    res = simulate(
        plant,
        StateFeedback(np.ones((1, 1))),
        sensors=NoisySensor(),
        rng=np.random.default_rng(1),
        **ok,
    )
    assert res.outcome.ok


def test_expm_sanity_of_the_test_plant() -> None:
    # the test double's zoh step equals expm of the augmented matrix (independent check)
    _, _, sysd = plant_and_law()
    M = expm(np.block([[A2, B2], [np.zeros((1, 3))]]) * DT)
    np.testing.assert_allclose(sysd.A, M[:2, :2], rtol=0, atol=1e-14)
    np.testing.assert_allclose(sysd.B, M[:2, 2:], rtol=0, atol=1e-14)


# ---------------------------------------------------------------- the compiled path


def quad_kalman_law(model: Quadrotor6DOF) -> OutputFeedback:
    """LQR + steady-state Kalman on the 6 outputs; gravity estimated as a thrust bias.

    The estimator works in deviations from hover at the origin (x_eq = 0, y_eq = 0) and
    sees the absolute thrust, so the hover thrust appears as a constant input
    disturbance ``d_thrust = -m g`` that the augmented estimator learns (000's bias
    estimation).
    """
    from rotorlab.linear import with_input_disturbance

    xe, ue = model.hover_state(), model.hover_input()
    sysd = linearize(model, operating_point(model, xe, ue)).discretize(0.01)
    K = lqr(sysd, np.eye(12), np.eye(4)).K
    aug = with_input_disturbance(sysd, ["thrust"])
    kd = kalman(aug, np.diag([1e-6] * 12 + [1e-2]), 1e-4 * np.eye(6))
    est = SteadyStateKalman.from_design(aug, kd, form="current")
    ctl = StateFeedback(np.hstack([K, np.zeros((4, 1))]), u_eq=ue)
    return OutputFeedback(ctl, est)


def assert_same_result(a: Any, b: Any, atol: float) -> None:
    for name in ("t", "x", "y", "y_true", "u_cmd", "u", "r", "d", "estimates"):
        va, vb = getattr(a, name), getattr(b, name)
        if va is None or vb is None:
            assert va is None and vb is None
            continue
        assert va.shape == vb.shape, name
        np.testing.assert_allclose(va, vb, rtol=0, atol=atol, err_msg=name)
    assert a.outcome == b.outcome and a.outcomes == b.outcomes and a.lengths == b.lengths
    assert len(a.events) == len(b.events)
    for ea, eb in zip(a.events, b.events, strict=True):
        assert (ea.t, ea.kind, ea.run) == (eb.t, eb.kind, eb.run)
        if ea.kind != "saturation onset":  # the value printed could differ in the last digit
            assert ea.detail == eb.detail


@pytest.mark.parametrize("integrator", [RK4(dt=0.001), Euler(dt=0.0005)], ids=["rk4", "euler"])
def test_compiled_path_equals_numpy_path_state_feedback(integrator: Any) -> None:
    model, law0, xe, ue = quad_loop()
    law = StateFeedback(law0.K, x_eq=xe, u_eq=ue, Nx=np.eye(12)[:, :3])
    x0 = xe.copy()
    x0[0], x0[6], x0[9] = 1.0, 0.2, 8.0  # a roll-rate kick saturates tau_x
    kw: dict[str, Any] = dict(
        x0=x0,
        t_final=2.0,
        dt_law=0.01,
        integrator=integrator,
        u0=ue,
        reference=ConstantReference([0.5, 0.0, 2.0]),
    )
    fast = simulate(model, law, fast=True, **kw)
    slow = simulate(model, law, fast=False, **kw)
    assert any(e.kind == "saturation onset" for e in slow.events)  # the bounds are exercised
    # same arithmetic except BLAS vs loop summation order in K x: round-off (observed 4e-15)
    assert_same_result(fast, slow, atol=1e-12)


def test_compiled_path_equals_numpy_path_kalman_batch_with_stops() -> None:
    model = Quadrotor6DOF.preset("003")
    law = quad_kalman_law(model)
    X0 = np.zeros((3, 12))
    X0[0, 2], X0[1, 6], X0[2, 0] = 0.3, 0.1, -0.4
    kw: dict[str, Any] = dict(
        x0=X0,
        t_final=3.0,
        dt_law=0.01,
        u0=model.hover_input(),
        record_every=3,
        stop=StateBounds(lower={"z": -0.255}),
    )
    fast = simulate(model, law, fast=True, **kw)
    slow = simulate(model, law, fast=False, **kw)
    assert fast.estimates is not None and fast.estimates.shape[-1] == 13
    # while the estimator learns the hover thrust the vehicle sinks 0.24-0.26 m: the
    # bound stops run 0 only (minimum -0.265 m; runs 1 and 2 reach -0.236 and -0.247 m)
    assert [o.status for o in slow.outcomes] == ["diverged", "completed", "completed"]
    # round-off in 13 x 13 estimator products, amplified by the closed loop over 300 steps
    assert_same_result(fast, slow, atol=1e-12)


def test_fast_true_says_why_not() -> None:
    plant, law, _ = plant_and_law()
    with pytest.raises(InvalidOptionError, match=r"fast=True but model .* has no compiled kernel"):
        simulate(plant, law, x0=[0.0, 0.0], t_final=1.0, dt_law=DT, fast=True)
    model, law2, xe, ue = quad_loop()
    with pytest.raises(InvalidOptionError, match="integrator DormandPrince has no compiled"):
        simulate(
            model,
            law2,
            x0=xe,
            t_final=0.1,
            dt_law=0.01,
            u0=ue,
            integrator=DormandPrince(),
            fast=True,
        )


@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
def test_compiled_path_with_noisy_sensors_equals_numpy_path(batch: bool) -> None:
    from rotorlab.sim.sensors import Sensor, sensors_004

    model = Quadrotor6DOF.preset("003")
    law = quad_kalman_law(model)
    pos, ang = sensors_004()
    if batch:  # the position sensor at a third of the law rate (held in between)
        pos = Sensor(("x", "y", "z"), dt=0.03, noise_variance=2.5e-5, name="pos")
    x0 = np.zeros((2, 12)) if batch else np.zeros(12)
    kw: dict[str, Any] = dict(
        x0=x0, t_final=1.0, dt_law=0.01, u0=model.hover_input(), sensors=[pos, ang]
    )
    fast = simulate(model, law, fast=True, rng=np.random.default_rng(7), **kw)
    slow = simulate(model, law, fast=False, rng=np.random.default_rng(7), **kw)
    # the same noise stream (the draws are bitwise equal), then round-off as above
    assert np.max(np.abs(fast.y - fast.y_true)) > 1e-3  # the noise is there
    assert_same_result(fast, slow, atol=1e-12)


class Checkpoints:
    """A stateful reference: go to each target in turn, switching when within tol of it."""

    size = 1

    def __init__(self, targets: list[float], tol: float) -> None:
        self.targets, self.tol = targets, tol

    def init(self) -> int:
        return 0

    def step(self, s: int, t: float, x: np.ndarray) -> tuple[np.ndarray, int, list[Event]]:
        events = []
        if s < len(self.targets) - 1 and abs(x[0] - self.targets[s]) < self.tol:
            events.append(Event(t, "checkpoint reached", f"checkpoint {s} at x = {x[0]:.3f}"))
            s += 1
        return np.array([self.targets[s]]), s, events


def test_stateful_reference_threads_its_state_and_reports_events() -> None:
    plant, law0, _ = plant_and_law()
    # pos = r at rest needs u = 2 r (pos'' = -2 pos - 0.3 vel + u): exact tracking
    law = StateFeedback(law0.K, Nx=np.array([[1.0], [0.0]]), Nu=np.array([[2.0]]))
    ref = Checkpoints([1.0, -1.0, 0.5], tol=0.05)
    res = simulate(plant, law, x0=[0.0, 0.0], t_final=30.0, dt_law=DT, reference=ref)
    reached = [e for e in res.events if e.kind == "checkpoint reached"]
    assert [e.detail.split(" at")[0] for e in reached] == ["checkpoint 0", "checkpoint 1"]
    k1, k2 = (round(e.t / DT) for e in reached)
    # the switch happens at the sample where the true state is first within tol, and
    # the new target is used by the law at that same sample (step 4 before step 5)
    assert abs(res.x[k1, 0] - 1.0) < 0.05 and np.all(np.abs(res.x[:k1, 0] - 1.0) >= 0.05)
    assert res.reference("r0")[k1 - 1] == 1.0 and res.reference("r0")[k1] == -1.0
    assert res.reference("r0")[k2] == 0.5 and res.reference("r0")[-1] == 0.5
    # after 30 s the closed loop (poles |z| ~ 0.9 per 0.1 s) has settled on the last one
    assert res.outcome.ok and abs(res.x[-1, 0] - 0.5) < 1e-6
