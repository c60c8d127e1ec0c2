"""Compiled kernels of reference 003's cascade (E-SSPC, nonlinear H-infinity, the
multi-rate cascade) and of the Dryden / steady wind force, each equal to its NumPy part.

The default suite calls the jitted functions directly (or a small driver) on random
inputs; the closed loops (robust-track, a sea-state batch: compiled == NumPy) compile a
new loop each and are marked ``compiled`` (make test-compiled).
"""

from __future__ import annotations

import numpy as np
import pytest

from rotorlab.campaign import RunSpec, simulate_batch
from rotorlab.campaign.batch import _PerRunDisturbances
from rotorlab.errors import DimensionError
from rotorlab.laws import cascade_kernels as ck
from rotorlab.scenarios.robust import _loop, _model, _plant, cascade_law, load_config
from rotorlab.sim import (
    DrydenWind,
    LinearDrag,
    QuadraticDrag,
    SteadyWind,
    WindForce,
    bind,
    simulate,
)
from rotorlab.sim.compiled import compile_driver, compiled_plan
from rotorlab.sim.kernels import KernelContext
from rotorlab.sim.part_kernels import wind_force_sample

MODEL = _model()  # Quadrotor6DOF.preset("003")
CFG = load_config()
DT = 0.002
LAW = cascade_law(MODEL, CFG, DT)  # outer E-SSPC every 10 samples, inner H-infinity
# One step: the same expressions in the same order; the compiled sin/cos/arcsin may
# differ from NumPy's by an ulp and the dot products / the LU of the solves sum in
# another order, so a few 1e-16 relative on O(1) values.
TOL_STEP = 1e-12


def _ctx(n: int, rng: np.random.Generator | None = None, dt: float = DT) -> KernelContext:
    return KernelContext(n, dt, np.zeros((n, 4)), np.zeros((n, 12)), rng, MODEL)


def _inputs(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random states (moderate angles, rates, errors) and E-SSPC references."""
    rng = np.random.default_rng(seed)
    Y = rng.normal(size=(n, 12)) * np.r_[[0.5] * 6, [0.3, 0.3, 3.0], [1.0] * 3]
    R = rng.normal(size=(n, 10)) * np.r_[[0.5] * 6, [0.5] * 3, [3.0]]
    return Y, R


def test_esspc_kernel_equals_its_step():
    outer = LAW.outer
    n = 40
    Y, R = _inputs(n, 1)
    Y[:5, 2] -= 50.0  # far below the reference: the thrust clips at thrust_max
    Y[5:10, 0] += 20.0  # far off in x: the tilt reference clips at max_tilt
    ig = np.random.default_rng(2).normal(size=(n, 3))
    k = outer.compiled_kernel(_ctx(n))
    S = ig.copy()
    U = np.empty((n, 4))
    ck.esspc_step(k.data, S, Y, R, U)
    u_ref, s_ref = outer.step(type(outer.init())(ig), Y, R)
    assert np.any(u_ref[:5, 0] == outer.thrust_max)  # the clips are exercised
    horizontal = np.sqrt(1.0 - (np.cos(u_ref[5:10, 1]) * np.cos(u_ref[5:10, 2])) ** 2)
    assert np.allclose(horizontal, np.sin(outer.max_tilt))  # the tilt clip is exercised
    np.testing.assert_allclose(U, u_ref, rtol=TOL_STEP, atol=TOL_STEP)
    np.testing.assert_allclose(S, s_ref.integral, rtol=TOL_STEP, atol=TOL_STEP)


def test_hinf_attitude_kernel_equals_its_step():
    inner = LAW.inner
    n = 40
    Y, R = _inputs(n, 3)
    Y[:, 8] = np.random.default_rng(4).uniform(-9.0, 9.0, n)  # yaw errors beyond ±π wrap
    eps = np.random.default_rng(5).normal(size=(n, 3)) * 0.1
    k = inner.compiled_kernel(_ctx(n))
    S = eps.copy()
    U = np.empty((n, 3))
    ck.hinf_attitude_step(k.data, S, Y, R[:, :3].copy(), U)
    u_ref, s_ref = inner.step(type(inner.init())(eps), Y, R[:, :3])
    np.testing.assert_allclose(U, u_ref, rtol=TOL_STEP, atol=1e-13)
    np.testing.assert_allclose(S, s_ref.integral, rtol=TOL_STEP, atol=TOL_STEP)


def test_solve_small_equals_numpy_solve_with_pivoting():
    rng = np.random.default_rng(6)
    for n in (2, 3, 6, 10):
        A = rng.normal(size=(n, n))
        A[0, 0] = 0.0  # a zero leading pivot: the row exchange is needed
        B = rng.normal(size=(n, 4))
        X = np.empty((n, 4))
        ck.solve_small(A, B, X, np.empty((n, n)), np.empty(n, dtype=np.int64))
        np.testing.assert_allclose(X, np.linalg.solve(A, B), rtol=1e-10, atol=1e-12)


_DRIVE_LAW = """
def run_loop(p, S, Y, R, U):
    for k in range(Y.shape[0]):
        {k.step}(p, S, Y[k], R[k], U[k])
"""


def test_cascade_kernel_equals_its_step_multi_rate():
    """25 samples of a batch of 3: the outer law at samples 0, 10, 20, held in between."""
    n, K = 3, 25
    rng = np.random.default_rng(8)
    Y = rng.normal(size=(K, n, 12)) * 0.2
    R = np.broadcast_to(rng.normal(size=(n, 10)) * 0.3, (K, n, 10)).copy()
    kern = LAW.compiled_kernel(_ctx(n))
    assert kern.n_state == 3 + 3 + 4 + 1
    run = compile_driver(kern, _DRIVE_LAW)
    S = kern.state.copy()
    U = np.empty((K, n, 4))
    run(kern.full_data(), S, Y, R, U)
    s = LAW.init()
    for k in range(K):
        u, s = LAW.step(s, Y[k], R[k])
        np.testing.assert_allclose(U[k], u, rtol=TOL_STEP, atol=1e-13)
    np.testing.assert_allclose(S[:, 6:10], s.held, rtol=TOL_STEP, atol=TOL_STEP)
    assert np.all(S[:, 10] == s.phase) and s.phase == 5


def test_held_commands_replay_the_outer_law_alone():
    """The recorded run's held outer commands, the outer law at its samples only, equal
    (bit for bit) the cascade stepped at every sample (robust's attitude references)."""
    K = 35
    rng = np.random.default_rng(10)
    Y = rng.normal(size=(K, 12)) * 0.2
    R = rng.normal(size=(K, 10)) * 0.3
    s = LAW.init()
    ref = np.empty((K, 4))
    for k in range(K):
        _, s = LAW.step(s, Y[k], R[k])
        ref[k] = s.held
    assert np.array_equal(LAW.held_commands(Y, R), ref)
    with pytest.raises(DimensionError):
        LAW.held_commands(Y, R[:-1])


def test_constrained_esspc_and_other_models_say_why_they_have_no_kernel():
    cfg = {**CFG, "esspc": {**CFG["esspc"], "constrained": True}}
    law = cascade_law(MODEL, cfg, DT)
    why = law.compiled_kernel(_ctx(1))
    assert isinstance(why, str) and why.startswith("outer law ESSPC: constrained=True")
    loop = _loop(MODEL, CFG, DT, "none", 0.1)
    bound = bind(_plant(MODEL, "none"), law, **loop)
    assert "constrained=True" in bound.compiled_note
    # the unconstrained cascade, the wind and the per-run winds all have kernels
    wind = WindForce(DrydenWind.sea_state("calm"), QuadraticDrag(0.05))
    rng = np.random.default_rng(0)
    ok = bind(_plant(MODEL, "none"), LAW, disturbances=[wind], rng=rng, fast=False, **loop)
    assert not isinstance(compiled_plan(ok), str)


def test_quintic_reference_kernel_equals_the_transfer():
    """robust-track's quintic reference: (p, v, a, psi_r) before, during and after the move."""
    from rotorlab.planning import QuinticReference
    from rotorlab.planning.quintic_kernels import quintic_reference_step
    from rotorlab.scenarios.robust import esspc_reference, quintic_transfer

    tr = quintic_transfer(CFG)
    q = QuinticReference(tr, (0.3,))
    assert q.size == 10
    k = q.compiled_kernel(_ctx(2))
    R = np.empty((2, 10))
    for t in np.linspace(-0.5, 2.5, 61):
        quintic_reference_step(k.data, k.state, t, np.zeros((2, 12)), R, np.empty(2, np.int64))
        # the same expressions; pow and the products may round by an ulp
        np.testing.assert_allclose(R, np.broadcast_to(esspc_reference(tr, 0.3, t), R.shape),
                                   rtol=1e-14, atol=1e-15)  # fmt: skip


# ---------------------------------------------------------------- wind


def _winds() -> list[WindForce]:
    return [
        WindForce(DrydenWind.sea_state("rough"), QuadraticDrag(0.05)),
        WindForce(DrydenWind.sea_state("calm", direction=0.7), LinearDrag((0.1, 0.2, 0.3))),
        WindForce(
            DrydenWind(0.4, 30.0, (2.0, 1.0, 0.0), stationary_start=False),
            QuadraticDrag(0.02),
            relative=False,
        ),
        WindForce(SteadyWind((1.0, -2.0, 0.5)), QuadraticDrag((0.05, 0.04, 0.03))),
    ]


def _numpy_wind(force, rng, t, X):
    """The NumPy force at the times ``t`` for states ``X`` (K, n, 12), batch shape (n,)."""
    s = force.init(rng, (X.shape[1],))
    out = []
    for k, tk in enumerate(t):
        v, s = force.sample(s, tk, X[k])
        out.append(v)
    return np.array(out)


def test_wind_force_kernel_draws_the_numpy_numbers_shared_generator():
    """A batch of 4 rows from one generator: the stationary start and every step's draws
    come in the NumPy batch's order."""
    n, K = 4, 30
    X = np.random.default_rng(9).normal(size=(K, n, 12))
    t = np.arange(K) * DT
    for force in _winds():
        ref = _numpy_wind(force, np.random.default_rng(11), t, X)
        kern = force.compiled_kernel(_ctx(n, np.random.default_rng(11)))
        S = kern.state.copy()
        V = np.empty((n, 3))
        for k in range(K):
            wind_force_sample(kern.data, S, t[k], X[k], V)
            np.testing.assert_allclose(V, ref[k], rtol=1e-12, atol=1e-13)


_DRIVE_DIST = """
def run_loop(p, S, t, X, V):
    for k in range(X.shape[0]):
        {k.sample}(p, S, t[k], X[k], V[k])
"""


def test_per_run_winds_draw_each_runs_numbers():
    """A campaign's per-run disturbances (each run its own wind and generator, then 003's
    force steps shared by the runs), one compiled kernel: equal to the NumPy per-run
    sample, the two positions summed into the channels."""
    from rotorlab.sim import steps_003

    forces = _winds()
    steps = steps_003(0.1)
    n, K = len(forces), 20
    X = np.random.default_rng(12).normal(size=(K, n, 12))
    h = 0.25  # the loop's period: samples 0 .. 4.75 s, the steps at 2 and 4 s inside
    t = np.arange(K) * h
    channels = tuple(MODEL.disturbances)

    def per_run():
        rngs = [np.random.default_rng(100 + i) for i in range(n)]
        return _PerRunDisturbances(channels, [(f, steps) for f in forces], rngs)

    d = per_run()
    s = d.init(None, (n,))
    ref = []
    for k in range(K):
        v, s = d.sample(s, t[k], X[k])
        ref.append(v)
    kern = per_run().compiled_kernel(_ctx(n, dt=h))
    run = compile_driver(kern, _DRIVE_DIST)
    V = np.empty((K, n, len(channels)))
    run(kern.full_data(), kern.state.copy(), t, X, V)
    np.testing.assert_allclose(V, np.array(ref), rtol=1e-12, atol=1e-13)


class _RandomPush:
    """A random disturbance without a per-run kernel (for the refusal below)."""

    channels = ("A_x",)
    needs_rng = True

    def init(self, rng, batch_shape):
        return rng

    def sample(self, state, t, x):
        return state.normal(size=(1,)), state


def test_per_run_disturbances_without_a_row_kernel_say_why():
    from rotorlab.sim import steps_003

    ch = tuple(MODEL.disturbances)
    rngs = [np.random.default_rng(0)] * 2
    same = _PerRunDisturbances(ch, [(steps_003(0.1),), (steps_003(0.1),)], rngs)
    assert not isinstance(same.compiled_kernel(_ctx(2)), str)  # equal objects: one kernel
    differ = _PerRunDisturbances(ch, [(steps_003(0.1),), (steps_003(0.2),)], rngs)
    assert "differ" in differ.compiled_kernel(_ctx(2))
    random = _PerRunDisturbances(ch, [(_RandomPush(),), (_RandomPush(),)], rngs)
    assert "_RandomPush have no compiled per-run kernel" in random.compiled_kernel(_ctx(2))
    uneven = _PerRunDisturbances(ch, [(_winds()[0],), ()], rngs)
    assert "different numbers" in uneven.compiled_kernel(_ctx(2))


# ---------------------------------------------------------------- closed loops (compiled)

# A closed loop of 1 s (500 samples, 50 outer ones): the per-step round-off (above) grown
# by the stable loop stays below 1e-10 in x and u.
TOL_LOOP = 1e-10


def _same(a, b) -> None:
    assert b.backend == "numpy" and a.backend == "compiled", a.backend_note
    assert a.outcomes == b.outcomes and a.events == b.events
    for name in ("x", "u", "u_cmd", "d"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=TOL_LOOP)


@pytest.mark.compiled
@pytest.mark.parametrize(
    ("estimator", "reference"), [("none", "step"), ("kalman", "step"), ("none", "quintic")]
)
def test_robust_track_compiled_equals_numpy(estimator, reference):
    from rotorlab.scenarios.robust import robust_law

    loop = _loop(MODEL, CFG, DT, estimator, 1.0, reference=reference)
    law = robust_law(MODEL, CFG, DT, estimator, loop["x0"])
    plant = _plant(MODEL, estimator)
    runs = [
        simulate(plant, law, rng=np.random.default_rng(5), fast=fast, **loop)
        for fast in (True, False)
    ]
    _same(*runs)


@pytest.mark.compiled
def test_seastate_batch_compiled_equals_numpy():
    """The sea-state study's runs: a batch of per-run Dryden winds (each run's generator)."""
    loop = _loop(MODEL, CFG, DT, "none", 1.0)
    names = ("calm", "moderate", "rough")

    def sample(rng, k):
        wind = DrydenWind.sea_state(names[k % 3])
        return RunSpec(
            x0=loop["x0"], u0=loop["u0"], disturbances=(WindForce(wind, QuadraticDrag(0.05)),)
        )

    runs = [
        simulate_batch(
            _plant(MODEL, "none"),
            LAW,
            n_runs=3,
            sample=sample,
            root_seed=4,
            t_final=1.0,
            dt_law=DT,
            integrator=loop["integrator"],
            reference=loop["reference"],
            fast=fast,
        ).result
        for fast in (True, False)
    ]
    _same(*runs)


@pytest.mark.compiled
def test_pendulum_campaign_batch_with_its_shared_push_compiled_equals_numpy():
    """pendulum-lqr's campaign: every run gets 002's push (the same PulseDisturbance), a
    batch of per-run disturbances that now runs compiled."""
    from rotorlab.scenarios import campaign_plan, get_scenario

    plan = campaign_plan(get_scenario("pendulum-lqr"))
    sc = plan.scenario_fn()
    runs = [
        simulate_batch(
            sc.model,
            sc.law,
            n_runs=3,
            sample=plan.distribution,
            root_seed=2,
            t_final=min(sc.t_final, 2.0),
            dt_law=sc.dt_law,
            integrator=sc.integrator,
            sensors=sc.sensors,
            actuators=sc.actuators,
            reference=sc.reference,
            stop=sc.stop,
            fast=fast,
        ).result
        for fast in (True, False)
    ]
    _same(*runs)
