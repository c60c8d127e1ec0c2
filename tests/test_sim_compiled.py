"""rotorlab.sim.compiled: the compiled loop equals the NumPy loop (the reference).

Covers what the batch path needs: the right-hand side with disturbances, constant
(per-run) disturbances, per-run sensor noise drawn from each run's own generator
(simulate_batch), early-ending runs in a batch, the on-disk cache, the generated source
(structure only, no values) and the reasons a loop falls back to NumPy.
"""

from __future__ import annotations

import numpy as np
import pytest

from rotorlab.campaign import RunSpec, simulate_batch, simulate_run
from rotorlab.design import lqr
from rotorlab.laws import StateFeedback
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF
from rotorlab.sim import RK4, FullStateOutput, bind, simulate
from rotorlab.sim.compiled import cache_directory, generated_source
from rotorlab.sim.disturbances import ConstantDisturbance
from rotorlab.sim.kernels import KernelContext
from rotorlab.sim.sensors import Sensor
from rotorlab.sim.stop import StateBounds

DT_LAW = 0.01
MODEL = Quadrotor6DOF.preset("003")
X_EQ = MODEL.hover_state()
U_EQ = MODEL.hover_input()
PLANT = FullStateOutput(MODEL)
SYSD = linearize(MODEL, operating_point(MODEL, X_EQ, U_EQ)).discretize(DT_LAW, method="zoh")
LAW = StateFeedback(lqr(SYSD, np.eye(12), np.eye(4)).K, x_eq=X_EQ, u_eq=U_EQ)
OPTS = {"t_final": 0.5, "dt_law": DT_LAW, "integrator": RK4(dt=0.001)}
SENSORS = (
    Sensor(("x", "y", "z", "vx", "vy", "vz"), noise_variance=1e-4),
    Sensor(("phi", "theta", "psi", "p", "q", "r"), noise_variance=1e-5, dt=0.02),
)
# Trajectories: the compiled loop evaluates the same expressions in the same order, but
# its sin/cos may differ from NumPy's by 1 ulp and the law's dot products may sum in a
# different order: ~1e-16 relative per step, grown by a stable closed loop over 50-1000
# steps to well below 1e-12 on states of size <= 10.
TOL = 1e-12


def assert_same(a, b) -> None:
    assert a.outcomes == b.outcomes and a.outcome == b.outcome and a.lengths == b.lengths
    assert a.events == b.events
    for name in ("x", "y", "y_true", "u_cmd", "u", "r", "d"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=TOL, atol=TOL)


def quad_f(x: np.ndarray, u: np.ndarray, d: np.ndarray | None = None) -> np.ndarray:
    """The compiled right-hand side of MODEL for one state."""
    from rotorlab.models.kernels import quadrotor_rhs

    ctx = KernelContext(1, DT_LAW, U_EQ[None], X_EQ[None], None, MODEL)
    out = np.empty(12)
    quadrotor_rhs(
        MODEL.compiled_kernel(ctx).full_data(), x, u, np.zeros(7) if d is None else d, out
    )
    return out


def test_rhs_with_disturbances_equals_model() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = rng.uniform(-1.0, 1.0, 12)
        u = U_EQ + rng.uniform(-0.5, 0.5, 4)
        d = rng.uniform(-0.2, 0.2, 7)
        # the same expressions; numba's sin/cos (libm) and NumPy's may differ by 1 ulp:
        # a few ulp of derivatives of size ~10
        np.testing.assert_allclose(quad_f(x, u, d), MODEL.f(x, u, d), rtol=0, atol=1e-14)
        np.testing.assert_allclose(quad_f(x, u), MODEL.f(x, u), rtol=0, atol=1e-14)


def test_constant_disturbance_batch_equals_numpy_loop() -> None:
    rng = np.random.default_rng(5)
    X0 = np.tile(X_EQ, (4, 1))
    X0[:, :3] += rng.uniform(-0.5, 0.5, (4, 3))
    dist = ConstantDisturbance(("A_x", "m_payload", "tau_dz"), (0.1, 0.05, 1e-3))
    kw = {**OPTS, "x0": X0, "u0": U_EQ, "disturbances": [dist]}
    a = simulate(PLANT, LAW, fast=True, **kw)
    b = simulate(PLANT, LAW, fast=False, **kw)
    assert_same(a, b)
    np.testing.assert_array_equal(a.d[:, :, 3], 0.05)  # the payload, recorded as given


def spec(rng: np.random.Generator, k: int) -> RunSpec:
    x0 = X_EQ.copy()
    x0[0:3] = rng.uniform(-0.5, 0.5, 3)
    x0[6:9] = rng.uniform(-0.1, 0.1, 3)
    return RunSpec(x0=x0, u0=U_EQ, d_const={"m_payload": rng.uniform(-0.1, 0.1)})


@pytest.mark.parametrize("sensors", [None, SENSORS])
def test_batch_fast_equals_numpy_and_single_runs(sensors) -> None:
    kw = {**OPTS, "n_runs": 5, "sample": spec, "root_seed": 11, "sensors": sensors}
    a = simulate_batch(PLANT, LAW, fast=True, **kw)
    b = simulate_batch(PLANT, LAW, fast=False, **kw)
    assert_same(a.result, b.result)
    if sensors is not None:  # the noise is there, and per run
        assert np.max(np.abs(a.result.y - a.result.y_true)) > 1e-3
    for i in (0, 3):
        one = simulate_run(PLANT, LAW, k=i, **{k: v for k, v in kw.items() if k != "n_runs"})
        np.testing.assert_allclose(a.run(i).y, one.y, rtol=TOL, atol=TOL)
        np.testing.assert_allclose(a.run(i).x, one.x, rtol=TOL, atol=TOL)


def test_batch_runs_that_stop_early_equal_numpy_loop() -> None:
    def wide(rng: np.random.Generator, k: int) -> RunSpec:
        x0 = X_EQ.copy()
        x0[0] = (-1.0, 0.9, 0.2)[k]  # run 0 starts outside, run 1 leaves the bound soon
        x0[3] = (0.0, 2.0, 0.0)[k]
        return RunSpec(x0=x0, u0=U_EQ)

    stop = StateBounds(lower={"x": -0.95}, upper={"x": 0.95}, status="stopped")
    kw = {**OPTS, "n_runs": 3, "sample": wide, "root_seed": 0, "stop": stop, "record_every": 2}
    a = simulate_batch(PLANT, LAW, fast=True, **kw)
    b = simulate_batch(PLANT, LAW, fast=False, **kw)
    assert [o.status for o in a.result.outcomes] == ["stopped", "stopped", "completed"]
    assert_same(a.result, b.result)
    assert np.all(np.isnan(a.result.x[a.result.lengths[1] :, 1]))  # NaN after the end


def test_cache_directory(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("ROTORLAB_CACHE_DIR", str(tmp_path / "cache"))
    assert cache_directory() == tmp_path / "cache" / "loops"  # created and writable
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("ROTORLAB_CACHE_DIR", str(blocker / "cache"))
    assert cache_directory() is None  # cannot be created: compile in memory instead


def test_generated_source_holds_structure_not_values() -> None:
    """Two gains give the same generated loop (values are arguments, so they reuse it)."""
    kw = {**OPTS, "x0": X_EQ, "u0": U_EQ}
    other = StateFeedback(2.0 * LAW.K, x_eq=X_EQ, u_eq=U_EQ)
    a = generated_source(bind(PLANT, LAW, **kw))
    assert a == generated_source(bind(PLANT, other, **kw))
    assert "def run_loop(" in a and "affine_feedback_step" in a and "quadrotor_derivatives" in a
    rng = np.random.default_rng(0)
    with_sensors = generated_source(bind(PLANT, LAW, sensors=SENSORS, rng=rng, **kw))
    assert with_sensors != a and with_sensors.count("measure") >= 2


def test_result_says_which_backend_ran(monkeypatch) -> None:
    from rotorlab.sim import DormandPrince, compiled

    kw = {"t_final": 0.05, "dt_law": DT_LAW, "x0": X_EQ, "u0": U_EQ}
    assert simulate(PLANT, LAW, fast=True, **kw).backend == "compiled"
    assert simulate(PLANT, LAW, **kw).backend == "compiled"  # built now: fast=None takes it
    slow = simulate(PLANT, LAW, integrator=DormandPrince(), **kw)
    assert slow.backend == "numpy"
    assert slow.backend_note == "integrator DormandPrince has no compiled kernel"
    assert simulate(PLANT, LAW, fast=False, **kw).backend_note == ""  # not considered
    # a loop not compiled yet: a short run stays in NumPy and says why, a long one compiles
    monkeypatch.setattr(compiled, "is_built", lambda source: False)
    short = simulate(PLANT, LAW, **kw)
    assert short.backend == "numpy" and "not built yet and this run is short" in short.backend_note
    bound = bind(PLANT, LAW, **{**kw, "t_final": 600.0})
    assert compiled.numpy_estimate_s(bound) > compiled.COMPILE_WORTH_S
    assert bound.compiled is not None


@pytest.mark.parametrize("record_every", [1, 3])
def test_saturation_events_equal_numpy_loop(record_every) -> None:
    X0 = np.tile(X_EQ, (3, 1))
    X0[:, 2] = (-30.0, 0.0, 30.0)  # far below / at / above hover: thrust hits both bounds
    X0[:, 6] = (0.5, 0.0, -0.5)
    kw = {**OPTS, "x0": X0, "u0": U_EQ, "record_every": record_every}
    a = simulate(PLANT, LAW, fast=True, **kw)
    b = simulate(PLANT, LAW, fast=False, **kw)
    assert any(e.kind == "saturation onset" for e in a.events)
    assert_same(a, b)


# ---------------------------------------------------------------- the scenarios' loops
# One compiled loop per scenario exercises most kernels together (the quad course: the
# nonlinear-prediction filter, tracking integrators, rotor saturation, every sensor
# feature it uses, the payload, the checkpoint reference and its stop; the helicopter:
# the encoder differentiator, LQI and keyframe profile; the pendulum: the MPC with its
# QP solver, the observer and the pushes). The per-kernel matrices are in the files
# marked ``compiled`` (make test-compiled).
SCENARIOS = (
    # the quad course's and the pendulum MPC's loops take 35-45 s each to compile on a cold
    # cache: in make test-compiled (the course's loop also flies in make test's course
    # tests, compiled, against pinned reports)
    pytest.param("quad-course", marks=pytest.mark.compiled),
    "heli-lqi",
    pytest.param("pendulum-mpc", marks=pytest.mark.compiled),
)


@pytest.mark.parametrize("name", SCENARIOS)
def test_scenario_loop_compiled_equals_numpy(name: str) -> None:
    from rotorlab.scenarios.registry import campaign_plan, get_scenario

    plan = campaign_plan(get_scenario(name))
    sc = plan.scenario_fn()
    kw = {
        "n_runs": 2,
        "sample": plan.distribution,
        "root_seed": 3,
        "t_final": min(sc.t_final, 2.0),
        "dt_law": sc.dt_law,
        "integrator": sc.integrator,
        "sensors": sc.sensors,
        "actuators": sc.actuators,
        "reference": sc.reference,
        "stop": sc.stop,
    }
    a = simulate_batch(sc.model, sc.law, fast=True, **kw).result
    b = simulate_batch(sc.model, sc.law, fast=False, **kw).result
    assert a.backend == "compiled" and b.backend == "numpy"
    assert a.outcomes == b.outcomes and a.lengths == b.lengths
    assert [(e.t, e.kind, e.run) for e in a.events] == [(e.t, e.kind, e.run) for e in b.events]
    # the MPC's QP solutions agree to its solver's tolerance (1e-9, primal), which the
    # closed loop carries to ~1e-12 here; the other loops are round-off equal
    tol = 1e-9 if name.startswith("pendulum-mpc") else 1e-11
    for field in ("x", "u", "y"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=tol, atol=tol)


def test_kernels_built_at_bind_serve_only_the_first_run_with_that_generator() -> None:
    """bind builds the kernels with the run's generator and the first run with it uses
    them (a short run builds them once); a second run of the same bound loop, or one with
    another generator, builds fresh kernels: every run equals a fresh simulate."""
    from rotorlab.sim import run

    kw = {**OPTS, "x0": X_EQ, "u0": U_EQ, "sensors": SENSORS}
    ref = simulate(PLANT, LAW, fast=False, rng=np.random.default_rng(7), **kw)
    g = np.random.default_rng(7)
    b = bind(PLANT, LAW, rng=g, fast=True, **kw)
    assert b.compiled is not None and b.compiled.source
    first = run(b, g)
    assert_same(first, ref)
    again = run(b, np.random.default_rng(7))  # the kept kernels are used up: rebuilt
    assert_same(again, ref)
    other = bind(PLANT, LAW, rng=np.random.default_rng(99), fast=True, **kw)
    assert_same(run(other, np.random.default_rng(7)), ref)  # a different generator


def test_a_parameter_spread_batch_compiles_when_the_whole_batch_is_worth_it(monkeypatch) -> None:
    """Runs that differ in parameters are one group each: alone each is too short to be
    worth compiling a new loop (fast=None), but the batch as a whole may be. The first
    group decides for all: compiled when the NumPy loop would exceed COMPILE_WORTH_S over
    every run, else each group decides alone (NumPy for a loop not built yet)."""
    from rotorlab.sim import compiled

    def spread(rng: np.random.Generator, k: int) -> RunSpec:
        return RunSpec(x0=X_EQ, u0=U_EQ, params={"m": 1.0 + 0.1 * rng.uniform()})

    kw = {**OPTS, "t_final": 0.1, "n_runs": 3, "sample": spread, "root_seed": 2}
    monkeypatch.setattr(compiled, "is_built", lambda source: False)  # as on a cold cache
    monkeypatch.setattr(compiled, "COMPILE_WORTH_S", 1e9)
    assert simulate_batch(PLANT, LAW, **kw).result.backend == "numpy"
    # between one run's NumPy estimate and the three runs': no group alone is worth it
    one = bind(PLANT, LAW, x0=X_EQ, u0=U_EQ, fast=False, **{**OPTS, "t_final": 0.1})
    monkeypatch.setattr(compiled, "COMPILE_WORTH_S", 2.0 * compiled.numpy_estimate_s(one))
    fast = simulate_batch(PLANT, LAW, **kw)
    assert fast.result.backend == "compiled"
    assert_same(fast.result, simulate_batch(PLANT, LAW, fast=False, **kw).result)
