"""Compiled kernels of RotorPriorityAllocation and Allocated equal their NumPy code.

- :func:`rotor_priority_allocate` equals ``RotorPriorityAllocation.__call__`` bit for bit
  on random commands of every kind (feasible, near full thrust, large roll/pitch, large
  yaw, negative thrust, non-finite): both evaluate the same operations in the same order.
  The NumPy method's two matrix products (``F = M⁻¹ u``, ``u = M F``) are summed entry
  by entry in order rather than by BLAS (whose vector and matrix products sum in other
  orders, with fused multiply-adds), so there is no round-off left to tolerate; the
  kernel's products are written in that order.
- ``Allocated.compiled_kernel`` (inner controller then allocation) in the compiled loop
  (``simulate(..., fast=True)``) equals the NumPy loop (``fast=False``) to 1e-12 with the
  same events and outcomes, single runs and batches: a 003 quadrotor under a state
  feedback pushed into the rotor limits, and the 004 quad-course LQR (scheduled LQR along
  the planned path, then the allocation).
"""

from __future__ import annotations

import numpy as np
import pytest

from rotorlab.campaign import simulate_batch, simulate_run
from rotorlab.design import lqr
from rotorlab.laws import Allocated, IntegralStateFeedback, RotorPriorityAllocation, StateFeedback
from rotorlab.laws.allocation_kernels import rotor_priority_allocate
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF
from rotorlab.scenarios.registry import campaign_plan, get_scenario
from rotorlab.sim import RK4, FullStateOutput, bind, simulate
from rotorlab.sim.kernels import KernelContext
from rotorlab.sim.stop import StateBounds

# Each case compiles a new closed loop (10-60 s on a cold cache): make test-compiled.
pytestmark = pytest.mark.compiled

TOL = 1e-12
M004 = Quadrotor6DOF.preset("004")
PLUS = RotorPriorityAllocation.for_model(M004)
FM = PLUS.f_max
_D, _KAPPA = 0.25 / np.sqrt(2.0), 1.0 / 30.0
CROSS = RotorPriorityAllocation(  # "x" layout: M⁻¹ has no exact zeros
    np.array(
        [
            [1.0, 1.0, 1.0, 1.0],
            [_D, _D, -_D, -_D],
            [-_D, _D, _D, -_D],
            [_KAPPA, -_KAPPA, _KAPPA, -_KAPPA],
        ]
    ),
    FM,
)


def kernel_allocate(alloc: RotorPriorityAllocation, U: np.ndarray) -> np.ndarray:
    k = alloc.compiled_kernel(_ctx(U.shape[0]))
    out = np.full_like(U, np.nan)
    rotor_priority_allocate(k.full_data(), np.ascontiguousarray(U), out)
    return out


def _ctx(n: int) -> KernelContext:
    return KernelContext(n_runs=n, dt=0.01, u0=np.zeros((n, 4)), x0=np.zeros((n, 12)), rng=None)


def commands(kind: str, rng: np.random.Generator, n: int = 4000) -> np.ndarray:
    """Random ``(thrust, tau_x, tau_y, tau_z)`` of one kind (4 FM is full thrust)."""
    T = {
        "feasible": rng.uniform(1.0, 3.0, n) * FM,
        "full": rng.uniform(3.6, 4.4, n) * FM,
        "roll_pitch": rng.uniform(0.0, 4.0, n) * FM,
        "yaw": rng.uniform(0.5, 3.5, n) * FM,
        "negative": -rng.uniform(0.0, 2.0, n) * FM,
        "wide": rng.uniform(-2.0, 6.0, n) * FM,
    }[kind]
    s_rp, s_y = {
        "feasible": (0.05, 0.005),
        "full": (0.1, 0.01),
        "roll_pitch": (2.0, 0.01),
        "yaw": (0.05, 0.5),
        "negative": (0.3, 0.05),
        "wide": (1.0, 0.3),
    }[kind]
    U = np.column_stack([T, rng.normal(0, s_rp, (n, 2)), rng.normal(0, s_y, n)])
    U[: n // 20, 1:] = 0.0  # pure thrust commands
    U[n // 20 : n // 10, 3] = 0.0  # no yaw
    return U


KINDS = ["feasible", "full", "roll_pitch", "yaw", "negative", "wide"]


@pytest.mark.parametrize("layout", ["plus", "cross"])
@pytest.mark.parametrize("kind", KINDS)
def test_kernel_equals_numpy_allocation(kind, layout) -> None:
    alloc = PLUS if layout == "plus" else CROSS
    rng = np.random.default_rng(KINDS.index(kind) + (0 if layout == "plus" else 100))
    U = commands(kind, rng)
    ref = alloc(U)
    np.testing.assert_array_equal(kernel_allocate(alloc, U), ref)  # bit for bit
    rows = np.array([alloc(u) for u in U[:300]])
    np.testing.assert_array_equal(rows, ref[:300])  # one command = its batch row
    changed = np.any(np.abs(ref - U) > 1e-9, axis=1)
    if kind == "feasible":
        assert not np.any(changed)
    else:  # the allocation really acted on these
        assert np.mean(changed) > 0.3


def test_kernel_in_place_and_non_finite() -> None:
    rng = np.random.default_rng(5)
    U = commands("wide", rng, 200)
    U[3, 0] = np.nan
    U[4, 1] = np.inf
    U[5, 3] = -np.inf
    U[6, 2] = np.nan
    with np.errstate(all="ignore"):  # NumPy warns about the non-finite commands
        ref = PLUS(U)
    k = PLUS.compiled_kernel(_ctx(len(U)))
    V = U.copy()
    rotor_priority_allocate(k.full_data(), V, V)  # OUT may be U
    np.testing.assert_array_equal(V, ref)  # NaN where NumPy has NaN
    assert np.isnan(ref[3:7]).all() and np.isfinite(ref[np.r_[0:3, 7:200]]).all()


def test_allocated_kernel_structure() -> None:
    ctx = _ctx(2)
    sf = Allocated(StateFeedback(np.ones((4, 12))), PLUS).compiled_kernel(ctx)
    assert set(sf.functions) == {"step", "estimate"}
    assert sf.label == "Allocated" and sf.n_state == 0
    assert [c.label for c in sf.children] == ["StateFeedback", "RotorPriorityAllocation"]
    isf = IntegralStateFeedback(
        np.ones((4, 12)), np.ones((4, 3)), np.eye(12)[:3], measured_index=(0, 1, 2)
    )
    k = Allocated(isf, PLUS).compiled_kernel(ctx)
    assert set(k.functions) == {"step", "step_measured", "estimate"}
    assert k.n_state == 3
    np.testing.assert_array_equal(k.state, isf.compiled_kernel(ctx).state)

    class NoKernel:
        nin, nref, nout = 12, 0, 4

        def init(self):
            return ()

        def step(self, s, x, r):
            return np.zeros(4), s

    why = Allocated(NoKernel(), PLUS).compiled_kernel(ctx)
    assert isinstance(why, str) and "NoKernel" in why


def test_allocated_step_measured_kernel_equals_numpy() -> None:
    """The ``step_measured`` template (a loop does not reach it: OutputFeedback's
    integrate="measurement" needs ``measured_index`` on its controller)."""
    from rotorlab.sim.compiled import _DECORATOR, _load, _Module

    rng = np.random.default_rng(12)
    isf = IntegralStateFeedback(
        rng.normal(size=(4, 12)),
        rng.normal(size=(4, 3)),
        np.eye(12)[:3],
        x_eq=M004.hover_state(),
        u_eq=M004.hover_input(),
        measured_index=(0, 1, 2),
    )
    law = Allocated(isf, PLUS)
    N = 30
    k = law.compiled_kernel(_ctx(N))
    mod = _Module()
    fns = mod.kernel(k)
    loop = (
        f"{_DECORATOR}\ndef run_loop(p, S, X, R, YS, U):\n"
        f"    {fns.step_measured}(p, S, X, R, YS, U)\n"
    )
    run = _load(mod.text(loop))
    X = M004.hover_state() + rng.normal(scale=0.3, size=(N, 12))
    R = rng.normal(size=(N, 3))
    YS = X[:, [0, 1, 2, 6, 7, 8]]
    z0 = rng.normal(size=(N, 3))
    S = z0.copy()
    U = np.empty((N, 4))
    run(k.full_data(), S, X, R, YS, U)
    u, s = law.step_measured(type(isf.init())(z0), X, R, YS)
    np.testing.assert_allclose(U, u, rtol=TOL, atol=TOL)
    np.testing.assert_allclose(S, s.z, rtol=TOL, atol=TOL)
    assert (
        np.mean(
            np.any(np.abs(u - isf.step_measured(type(isf.init())(z0), X, R, YS)[0]) > 1e-6, axis=1)
        )
        > 0.3
    )


# ---------------------------------------------------------------- closed loops


def assert_same(a, b, names=("x", "y", "u_cmd", "u", "r")) -> None:
    assert a.backend == "compiled" and b.backend == "numpy"
    assert a.outcomes == b.outcomes and a.lengths == b.lengths
    assert a.events == b.events
    for name in names:
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=TOL, atol=TOL)


M003 = Quadrotor6DOF.preset("003")
PLANT003 = FullStateOutput(M003)  # the law feeds back the full state
X_EQ, U_EQ = M003.hover_state(), M003.hover_input()
DT = 0.01
K003 = lqr(
    linearize(M003, operating_point(M003, X_EQ, U_EQ)).discretize(DT, method="zoh"),
    np.diag([30.0, 30.0, 30.0] + [1.0] * 9),
    np.eye(4) * 0.1,
).K
LAW003 = Allocated(
    StateFeedback(K003, x_eq=X_EQ, u_eq=U_EQ), RotorPriorityAllocation.for_model(M003)
)


@pytest.mark.parametrize("batch", [False, True])
def test_allocated_state_feedback_loop_compiled_equals_numpy(batch) -> None:
    offsets = [(1.5, -1.0, 0.8, 0.6), (-2.0, 0.5, -0.5, -0.9), (0.3, 1.8, 1.0, 1.2)]
    X0 = np.tile(X_EQ, (len(offsets), 1))
    for i, (dx, dy, dz, dpsi) in enumerate(offsets):
        X0[i, :3] += (dx, dy, dz)
        X0[i, 8] += dpsi
    x0 = X0 if batch else X0[0]
    stop = [StateBounds(lower={"z": -10.0}, upper={"z": 10.0})]
    kw = {"x0": x0, "t_final": 3.0, "dt_law": DT, "u0": U_EQ, "stop": stop}
    kw |= {"integrator": RK4(dt=0.002)}
    bound = bind(PLANT003, LAW003, **kw)
    assert bound.compiled is not None, bound.compiled_note
    a = simulate(PLANT003, LAW003, fast=True, **kw)
    b = simulate(PLANT003, LAW003, fast=False, **kw)
    assert_same(a, b)
    # the allocation acted: the inner law's commands along the run were infeasible
    xs = b.x.reshape(-1, 12)
    raw = LAW003.inner.step((), xs, np.zeros((len(xs), 0)))[0]
    assert np.sum(np.any(np.abs(LAW003.allocation(raw) - raw) > 1e-6, axis=1)) >= 5


@pytest.fixture(scope="module")
def course():
    plan = campaign_plan(get_scenario("quad-course"), controller="lqr")
    return plan, plan.scenario_fn()


def _course_options(sc, fast):
    # 0.7 s: before the first re-plan (0.74 s for these runs). A re-plan (SLSQP) moves
    # its plan by ~1e-7 for 1e-15 in the state it starts from, so after it the compiled
    # and NumPy runs agree only to ~1e-10 (the scheduled LQR's round-off, not bit-equal).
    return {
        "t_final": 0.7,
        "dt_law": sc.dt_law,
        "integrator": sc.integrator,
        "sensors": sc.sensors,
        "actuators": sc.actuators,
        "reference": sc.reference,
        "stop": sc.stop,
        "record_every": sc.record_every,
        "fast": fast,
    }


def test_quad_course_lqr_binds_compiled(course) -> None:
    plan, sc = course
    assert isinstance(sc.law, Allocated)
    spec = plan.distribution(np.random.default_rng(0), 0)
    o = _course_options(sc, None)
    del o["fast"]
    bound = bind(sc.model, sc.law, x0=spec.x0, **o)
    assert bound.compiled is not None, bound.compiled_note


@pytest.mark.parametrize("batch", [False, True])
def test_quad_course_lqr_compiled_equals_numpy(course, batch) -> None:
    plan, sc = course
    common = {"sample": plan.distribution, "root_seed": 1}
    if batch:
        a = simulate_batch(sc.model, sc.law, n_runs=3, **common, **_course_options(sc, True))
        b = simulate_batch(sc.model, sc.law, n_runs=3, **common, **_course_options(sc, False))
        a, b = a.result, b.result
    else:
        a = simulate_run(sc.model, sc.law, k=1, **common, **_course_options(sc, True))
        b = simulate_run(sc.model, sc.law, k=1, **common, **_course_options(sc, False))
    assert_same(a, b)
    # the plan flies at the rotor limits: the allocation holds a rotor at 0 or f_max
    F = sc.law.allocation.rotor_thrusts(b.u_cmd)
    fm = sc.law.allocation.f_max
    assert np.mean((F.min(axis=-1) < 1e-9) | (F.max(axis=-1) > fm - 1e-9)) > 0.5
