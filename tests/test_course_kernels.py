"""Compiled kernels of the 004 course flight equal their NumPy parts in a closed loop.

Each kernel runs in ``simulate(..., fast=True)`` (the compiled loop) and the same loop
runs with ``fast=False`` (NumPy): states, commands, references and estimates agree to
1e-12 and the events and outcomes are identical, for a single run and a batch.

Kernels: :class:`NonlinearPredictionKalman` (in an OutputFeedback with white-noise
sensors), :class:`StepReference`, the reference of a :class:`KeyframeProfile`,
:class:`CheckpointReference` (steps; planned with re-plans, without re-plans, with a
re-plan that fails) and the stop condition :class:`CourseFinished`.

A re-plan (SciPy's SLSQP) is sensitive to the last bits of the state it starts from
(1e-15 in the position moves a plan by up to 1e-7 in its times): a compiled run equals
its NumPy run after a re-plan only when the state is bitwise the same. The checkpoint
loops therefore fly :class:`SequentialFeedback`, a state feedback whose NumPy step sums
in its kernel's order (no BLAS), so that the whole loop is the same arithmetic.
"""

from __future__ import annotations

import functools
import math
from functools import partial

import numpy as np
import pytest

from rotorlab.design import kalman, lqr
from rotorlab.errors import DomainError
from rotorlab.laws import NonlinearPredictionKalman, OutputFeedback, StateFeedback
from rotorlab.linear import with_input_disturbance
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF
from rotorlab.planning import CheckpointReference, Course, CourseFinished
from rotorlab.scenarios.quad_course import (
    _replan,
    config_for,
    design_course_controllers,
    plan_for,
)
from rotorlab.sim import RK4, FullStateOutput, KeyframeProfile, StepReference, bind, simulate
from rotorlab.sim.actuators import Saturation
from rotorlab.sim.disturbances import ConstantDisturbance
from rotorlab.sim.reference import FunctionReference
from rotorlab.sim.sensors import sensors_004
from rotorlab.sim.stop import StateBounds

# Each case compiles a new closed loop (10-60 s on a cold cache): make test-compiled.
pytestmark = pytest.mark.compiled

TOL = 1e-12
DT = 0.01
M003 = Quadrotor6DOF.preset("003")
X_EQ = M003.hover_state()
U_EQ = M003.hover_input()
SYSD = linearize(M003, operating_point(M003, X_EQ, U_EQ)).discretize(DT, method="zoh")
K003 = lqr(SYSD, np.eye(12), np.eye(4)).K
MEASURED = ("x", "y", "z", "phi", "theta", "psi")


def assert_same(a, b, names=("x", "y", "u_cmd", "u", "r")) -> None:
    assert a.outcomes == b.outcomes and a.lengths == b.lengths
    assert a.events == b.events
    for name in names:
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=TOL, atol=TOL)


def both(model, law, rng_seed=None, **kw):
    """The compiled and the NumPy run of one loop (the compiled one must be compiled)."""
    rng = (lambda: None) if rng_seed is None else (lambda: np.random.default_rng(rng_seed))
    bound = bind(model, law, rng=rng(), **kw)
    assert bound.compiled is not None, bound.compiled_note
    a = simulate(model, law, fast=True, rng=rng(), **kw)
    b = simulate(model, law, fast=False, rng=rng(), **kw)
    return a, b


def batch_x0(x0, offsets):
    X0 = np.tile(x0, (len(offsets), 1))
    X0[:, :3] += np.asarray(offsets, dtype=float)
    return X0


# ---------------------------------------------------------------- NonlinearPredictionKalman


def nkf_law(**kw):
    filt = with_input_disturbance(SYSD, ["thrust"])
    Rv = np.diag([2.5e-5] * 3 + [7.57e-5] * 3)  # sensors_004's variances
    M = kalman(filt, np.diag([1e-4] * 12 + [1e-2]), Rv).M
    est = NonlinearPredictionKalman(
        M003, M, DT, measured=MEASURED, bias_inputs=("thrust",), x0=X_EQ, **kw
    )
    return OutputFeedback(StateFeedback(K003, x_eq=X_EQ, u_eq=U_EQ), est)


@pytest.mark.parametrize("batch", [False, True])
def test_nonlinear_prediction_kalman_compiled_equals_numpy(batch) -> None:
    x0 = X_EQ.copy()
    x0[:3] = (0.3, -0.2, 0.1)
    if batch:
        x0 = batch_x0(x0, [(0.0, 0.0, 0.0), (-0.4, 0.1, 0.2), (0.2, 0.3, -0.1)])
    # a payload the filter does not model: its thrust bias moves
    dist = ConstantDisturbance(("m_payload",), (0.05,))
    kw = {"x0": x0, "t_final": 1.0, "dt_law": DT, "u0": U_EQ, "sensors": sensors_004()}
    kw |= {"integrator": RK4(dt=0.002), "disturbances": [dist]}
    a, b = both(M003, nkf_law(), rng_seed=7, **kw)
    assert_same(a, b, ("x", "y", "u_cmd", "u", "estimates"))
    assert a.estimates.shape[-1] == 13  # the recorded estimate has the thrust bias
    assert np.max(np.abs(a.estimates[..., 12])) > 1e-3  # ... and the bias moved
    assert np.max(np.abs(a.y - a.y_true)) > 1e-3  # the noise is there


def test_nonlinear_prediction_kalman_own_model_and_substeps() -> None:
    """The filter predicts with its own model (not the plant) over its own substeps."""
    heavy = Quadrotor6DOF(M003.params.replace(m=M003.params.m * 1.1))
    filt = with_input_disturbance(SYSD, ["thrust"])
    M = kalman(filt, np.diag([1e-4] * 12 + [1e-2]), np.diag([2.5e-5] * 3 + [7.57e-5] * 3)).M
    est = NonlinearPredictionKalman(
        heavy, M, DT, measured=MEASURED, bias_inputs=("thrust",), x0=X_EQ, integrator=RK4(DT / 3)
    )
    law = OutputFeedback(StateFeedback(K003, x_eq=X_EQ, u_eq=U_EQ), est)
    x0 = batch_x0(X_EQ, [(0.1, 0.0, 0.0), (0.0, -0.2, 0.1)])
    kw = {"x0": x0, "t_final": 0.5, "dt_law": DT, "u0": U_EQ, "sensors": sensors_004()}
    a, b = both(M003, law, rng_seed=3, integrator=RK4(dt=0.002), **kw)
    assert_same(a, b, ("x", "u", "estimates"))


# ---------------------------------------------------------------- references

POS_LAW = StateFeedback(
    K003,
    x_eq=X_EQ,
    u_eq=U_EQ,
    Nx=np.vstack([np.eye(3), np.zeros((9, 3))]),
    Nu=np.zeros((4, 3)),
)
PLANT003 = FullStateOutput(M003)


@pytest.mark.parametrize("batch", [False, True])
def test_step_reference_compiled_equals_numpy(batch) -> None:
    ref = StepReference(
        [0.05, 0.2, 0.33], [[0.5, 0.0, 0.2], [0.5, -0.3, 0.2], [0.0, 0.0, -0.1]], initial=[0, 0, 0]
    )
    x0 = batch_x0(X_EQ, [(0.0, 0.0, 0.0), (0.1, 0.2, -0.1)]) if batch else X_EQ
    kw = {"x0": x0, "t_final": 0.5, "dt_law": DT, "u0": U_EQ, "reference": ref}
    a, b = both(PLANT003, POS_LAW, integrator=RK4(dt=0.002), **kw)
    assert_same(a, b)
    steps = [e for e in a.events if e.kind == "reference step"]
    assert len(steps) == 3 and all(e.run is None for e in steps)  # one per switch


@pytest.mark.parametrize("batch", [False, True])
def test_keyframe_profile_reference_compiled_equals_numpy(batch) -> None:
    prof = KeyframeProfile.from_config(
        {
            "x": [
                {"t": 0.1, "value": 30.0, "kind": "ramp"},
                {"t": 0.3, "value": -10.0, "kind": "step"},
            ],
            "z": [
                {"t": 0.0, "value": 10.0, "kind": "step"},
                {"t": 0.4, "value": 0.0, "kind": "ramp"},
            ],
        },
        ("x", "y", "z"),
        (0.01, 1.0, 0.01),
    )
    ref = prof.reference()
    assert isinstance(ref, FunctionReference)  # NumPy: the profile's own values
    for t in (0.0, 0.05, 0.1, 0.2, 0.3, 0.35, 1.0):
        np.testing.assert_array_equal(ref.step(None, t, X_EQ)[0], prof(t))
    x0 = batch_x0(X_EQ, [(0.0, 0.0, 0.0), (0.1, -0.1, 0.05)]) if batch else X_EQ
    kw = {"x0": x0, "t_final": 0.5, "dt_law": DT, "u0": U_EQ, "reference": ref}
    a, b = both(PLANT003, POS_LAW, integrator=RK4(dt=0.002), **kw)
    assert_same(a, b)
    np.testing.assert_array_equal(a.r[..., 1], 0.0)  # a channel without keyframes


def test_function_reference_of_python_function_has_no_kernel() -> None:
    ref = FunctionReference(lambda t: np.zeros(3), 3)
    bound = bind(PLANT003, POS_LAW, x0=X_EQ, t_final=0.1, dt_law=DT, reference=ref)
    assert bound.compiled is None
    assert "FunctionReference" in bound.compiled_note and "Python code" in bound.compiled_note


# ---------------------------------------------------------------- the checkpoint course


class SequentialFeedback:
    """A :class:`StateFeedback` whose NumPy step sums in its kernel's order (module doc).

    The compiled loop uses the state feedback's own kernel
    (:func:`rotorlab.laws.kernels.affine_feedback_step`).
    """

    def __init__(self, law: StateFeedback) -> None:
        self.law = law
        self.nin, self.nref, self.nout = law.nin, law.nref, law.nout

    def init(self) -> tuple[()]:
        return ()

    def compiled_kernel(self, ctx):
        return self.law.compiled_kernel(ctx)

    def step(self, state, x, r):
        KT, c0, RT, lo, hi, sat = self.law.affine_form()
        x, r = np.asarray(x, dtype=float), np.asarray(r, dtype=float)
        u = np.zeros((*x.shape[:-1], KT.shape[1]))
        for a in range(KT.shape[0]):
            u = u + x[..., a, None] * KT[a]
        if self.law._has_c0:
            u = u + c0
        if self.law._has_ref:
            acc = np.zeros_like(u)
            for a in range(RT.shape[0]):
                acc = acc + r[..., a, None] * RT[a]
            u = u + acc
        if sat:
            u = np.minimum(np.maximum(u, lo), hi)
        return u, state


COURSE = Course(
    [[-1.0, -1.0, 1.5], [0.5, -0.5, 2.0], [1.0, 1.0, 1.2]], start=[-2.0, -2.0, 1.0], time_limit=8.0
)


@functools.cache
def make_course_setup():
    """(config, designs by reference mode, model, plan, replan function, lead-in)."""
    config = config_for(None).with_course(COURSE)
    d = {mode: design_course_controllers(config, mode) for mode in ("steps", "planned")}
    model = d["planned"].model
    ps = config.plan_settings_for("lqi")
    plan = plan_for(
        config,
        model,
        margin=ps.thrust_margin,
        mass=model.params.m,
        radius=np.minimum(COURSE.radii, config.plan_radius),
        max_tilt=math.radians(ps.max_tilt_deg),
        min_vertical=ps.min_thrust_g * model.params.g,
        stop_at_end=config.end_speed == 0.0,
        end_speed=config.end_speed,
        smoothing=ps.smoothing_s,
    )
    replan = partial(_replan, config, model, config.plan_settings["lqi"])
    return config, d, model, plan, replan, ps.lead_in_s


@pytest.fixture(scope="module")
def course_setup():
    return make_course_setup()


def _failing_replan(p, v, checkpoints, radii):
    raise DomainError("no plan")


def course_loop(setup, mode: str, replan: str, x0, payload: float = 0.0):
    _, designs, model, plan, replan_fn, lead_in = setup
    d = designs["steps" if mode == "steps" else "planned"]
    fn = {"yes": replan_fn, "no": None, "fails": _failing_replan}[replan]
    ref = CheckpointReference(
        COURSE,
        mode,
        model,
        d.u_eq,
        d.Nx,
        d.Nu,
        plan,
        replan=fn if mode == "planned" else None,
        lead_in=lead_in if mode == "planned" else 0.0,
    )
    n, m = 12, 4
    law = SequentialFeedback(
        StateFeedback(
            d.K_lqr,
            Nx=np.hstack([np.eye(n), np.zeros((n, m))]),
            Nu=np.hstack([np.zeros((m, n)), np.eye(m)]),
            u_min=d.u_min,
            u_max=d.u_max,
        )
    )
    kw = {
        "x0": x0,
        "t_final": round(COURSE.time_limit / d.dt) * d.dt,
        "dt_law": d.dt,
        "u0": d.u_eq,
        "reference": ref,
        "actuators": [Saturation(*model.input_bounds)],
        "integrator": RK4(dt=d.dt),
        "disturbances": [ConstantDisturbance(("m_payload",), (payload,))],
        "stop": [CourseFinished(COURSE, 1.0)],
    }
    return FullStateOutput(model), law, kw


def kinds(result, run=None):
    return [
        (e.kind, e.detail)
        for e in result.events
        if e.kind in ("checkpoint reached", "plan hold") and e.run == run
    ]


# (mode, replan, start offset in x and -y): what each case flies through
CASES = {
    "steps": ("steps", "no", 0.0),
    "planned": ("planned", "yes", 0.0),  # re-plans only the stop after the last checkpoint
    "replanned": ("planned", "yes", 0.3),  # misses checkpoint 1, re-plans, flies on
    "stepped": ("planned", "no", 0.3),  # misses checkpoint 1, steps to it (and flips)
    "replan_fails": ("planned", "fails", 0.3),  # re-plans fail: the same steps
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_checkpoint_reference_single_run(course_setup, case) -> None:
    mode, replan, off = CASES[case]
    x0 = course_setup[2].hover_state(COURSE.start)
    x0[:3] += (off, -off, 0.0)
    model, law, kw = course_loop(course_setup, mode, replan, x0)
    a, b = both(model, law, **kw)
    assert_same(a, b)
    reached = [k for k in kinds(a) if k[0] == "checkpoint reached"]
    holds = [k for k in kinds(a) if k[0] == "plan hold"]
    if case in ("stepped", "replan_fails"):
        # the step from speed flips the vehicle (CheckpointReference's docstring)
        assert holds == [("plan hold", "checkpoint 1 missed by the plan; stepping to it")]
        return
    assert len(reached) == 3 and a.outcome.status == "stopped"  # course finished
    if case == "replanned":
        assert holds == [("plan hold", "checkpoint 1 missed; re-planned")]
    else:
        assert holds == []


@pytest.mark.parametrize("case", ["steps", "replanned"])
def test_checkpoint_reference_and_course_finished_batch(course_setup, case) -> None:
    """Runs of a batch follow the course on their own and finish at their own times."""
    mode, replan, _ = CASES[case]
    x0 = course_setup[2].hover_state(COURSE.start)
    offsets = [(0.0, 0.0, 0.0), (0.3, -0.3, 0.0), (-0.2, 0.1, 0.3)]
    model, law, kw = course_loop(course_setup, mode, replan, batch_x0(x0, offsets))
    a, b = both(model, law, **kw)
    assert_same(a, b)
    assert [o.status for o in a.outcomes] == ["stopped"] * 3
    assert len(set(a.lengths)) > 1  # finished at different samples
    for run in range(3):
        assert len([k for k in kinds(a, run) if k[0] == "checkpoint reached"]) == 3
    if case == "replanned":  # the run started 0.3 m off misses checkpoint 1 and re-plans
        assert ("plan hold", "checkpoint 1 missed; re-planned") in kinds(a, 1)


def test_course_finished_batch_with_a_run_ended_early(course_setup) -> None:
    """A run of the batch ends at once (a state bound); the others finish the course."""
    x0 = course_setup[2].hover_state(COURSE.start)
    offsets = [(0.0, 0.0, 0.0), (0.3, -0.3, 0.0), (-0.3, 0.0, 0.0)]
    model, law, kw = course_loop(course_setup, "steps", "no", batch_x0(x0, offsets))
    kw["stop"] = [*kw["stop"], StateBounds(lower={"x": -2.25}, status="stopped")]
    a, b = both(model, law, **kw)
    assert_same(a, b)
    assert [o.reason.split(" at ")[0] for o in a.outcomes] == [
        "course finished",
        "course finished",
        "state 'x' = -2.3 fell below its lower bound -2.25",
    ]


def test_overlapping_checkpoints_have_no_kernel(course_setup) -> None:
    _, designs, model, _, _, _ = course_setup
    d = designs["steps"]
    near = Course([[-1.0, -1.0, 1.5], [-1.0, -1.0, 1.65]], start=[-2.0, -2.0, 1.0], time_limit=2.0)
    ref = CheckpointReference(near, "steps", model, d.u_eq, d.Nx, d.Nu)
    law = StateFeedback(
        d.K_lqr,
        Nx=np.hstack([np.eye(12), np.zeros((12, 4))]),
        Nu=np.hstack([np.zeros((4, 12)), np.eye(4)]),
    )
    bound = bind(
        FullStateOutput(model),
        law,
        x0=model.hover_state(near.start),
        t_final=0.1,
        dt_law=d.dt,
        reference=ref,
    )
    assert bound.compiled is None and "overlap" in bound.compiled_note
