"""The compiled MPC (rotorlab.laws.qp_kernels): the numba QP solver against DAQP, the
kernel against ``MPC.step``, and the compiled pendulum-mpc loop against the NumPy loop.

Tolerances. The solver stops on DAQP's test (scaled primal violation <= primal_tol =
1e-9, multipliers of the right sign to dual_tol = 1e-12) and computes z from the final
working set's multipliers, as DAQP does; H is positive definite, so the optimum is
unique. When both solvers end on the same working set they differ by rounding only:
cond(H) (<= 65 on the pendulum designs) times nz times eps, ~1e-13 (the comparisons
below see at most 1e-11, on the prestabilized N = 30 design whose H has cond ~ 1e4).
Were the final working sets to differ, the gap would be of the order of primal_tol
(1e-9): the direct comparisons use 1e-9. The closed loop (9 s, 900 steps) carries the
1e-13 differences of each step through a stable loop and an observer: the trajectories
agree to ~1e-12; they are compared at 1e-9, which still separates a real disagreement
(a different active set moves u by >= 1e-6 here). Saturation events are the same list:
both paths set a variable at an active simple bound exactly to the bound (DAQP's answer
carries a few ulps of rounding there, which a plant clipping at |u| = 1 would report as
a saturation onset depending on rounding; ``rotorlab.laws.mpc._at_bounds``).
"""

from __future__ import annotations

import numpy as np
import pytest

from rotorlab.design import mpc
from rotorlab.laws import MPC
from rotorlab.laws.qp_kernels import EXIT_INFEASIBLE, EXIT_OPTIMAL, qp_data, qp_solve, qp_workspace
from rotorlab.laws.qp_solvers import DAQPSolver
from rotorlab.modeling import linearize
from rotorlab.models import WheelPendulum
from rotorlab.scenarios import pendulum as pend
from rotorlab.sim import bind, simulate
from rotorlab.sim.kernels import KernelContext

# Each case compiles a new closed loop (10-60 s on a cold cache): make test-compiled.
pytestmark = pytest.mark.compiled

QP_TOL = 1e-9  # DAQP's primal_tol in the law, and the gap if the active sets differed
LOOP_TOL = 1e-9


# ---------------------------------------------------------------- the QP solver


def random_qp(rng: np.random.Generator, nz: int, rows: int, box: bool = True):
    """A strictly convex QP with a known feasible point: H, f, G, upper, lower."""
    A = rng.normal(size=(nz + 2, nz))
    H = A.T @ A + 0.1 * np.eye(nz)
    f = rng.normal(size=nz) * 10.0
    G = rng.normal(size=(rows, nz))
    zf = rng.uniform(-0.5, 0.5, size=nz)
    lo_b = np.full(nz, -1.0) if box else np.full(nz, -np.inf)
    hi_b = np.full(nz, 1.0) if box else np.full(nz, np.inf)
    gz = G @ zf
    hi_r = gz + rng.uniform(0.0, 1.0, size=rows)
    lo_r = gz - rng.uniform(0.0, 1.0, size=rows)
    lo_r[rng.uniform(size=rows) < 0.3] = -np.inf  # some one-sided rows
    return H, f, G, np.concatenate([hi_b, hi_r]), np.concatenate([lo_b, lo_r])


def solve(qp, f, upper, lower, warm=None):
    nz = qp[0].shape[0]
    ncon = qp[3].shape[0]
    act = np.zeros(ncon) if warm is None else np.array(warm, dtype=float)
    z, lam = np.empty(nz), np.empty(ncon)
    flag, its = qp_solve(qp, f, upper, lower, act, z, lam, qp_workspace(nz, ncon))
    return flag, its, z, lam, act


def kkt_residuals(H, G, f, upper, lower, z, lam):
    """(stationarity, primal violation, dual sign violation, complementarity)."""
    A = np.vstack([np.eye(H.shape[0]), G])
    az = A @ z
    stat = np.max(np.abs(H @ z + f + A.T @ lam))
    primal = max(0.0, float(np.max(az - upper)), float(np.max(lower - az)))
    up, lo = lam > 0, lam < 0
    comp = max(
        float(np.max(np.abs(az[up] - upper[up]), initial=0.0)),
        float(np.max(np.abs(az[lo] - lower[lo]), initial=0.0)),
    )
    return stat, primal, comp


@pytest.mark.parametrize("nz,rows", [(3, 0), (10, 0), (15, 0), (6, 4), (10, 20), (12, 30)])
def test_qp_solver_is_a_kkt_point_and_matches_daqp(nz: int, rows: int) -> None:
    rng = np.random.default_rng(100 * nz + rows)
    n_active = 0
    for _ in range(40):
        H, f, G, upper, lower = random_qp(rng, nz, rows)
        qp = qp_data(H, G, primal_tol=QP_TOL)
        flag, _, z, lam, act = solve(qp, f, upper, lower)
        assert flag == EXIT_OPTIMAL
        stat, primal, comp = kkt_residuals(H, G, f, upper, lower, z, lam)
        scale = 1.0 + np.max(np.abs(f))
        assert stat <= 1e-10 * scale  # stationarity exact up to rounding
        assert primal <= 1e-9 * scale  # primal_tol on the scaled rows
        assert comp <= 1e-10 * scale  # active constraints hold with equality
        assert np.all(np.sign(lam) == act)  # the working set is the multipliers' signs
        ref = DAQPSolver(H, G, upper, lower, primal_tol=QP_TOL).solve(f, upper, lower, None)
        assert ref.ok
        np.testing.assert_allclose(z, ref.z, rtol=0, atol=1e-9 * scale)
        n_active += int(np.count_nonzero(act))
    assert n_active > 40  # constraints are active in these problems


def test_qp_solver_without_simple_bounds_matches_daqp() -> None:
    # the target QP's form: all constraints general rows (daqp.solve with len(b) = rows)
    import daqp

    rng = np.random.default_rng(7)
    for _ in range(30):
        H, f, G, upper, lower = random_qp(rng, 4, 9, box=False)
        up, lo = upper[4:], lower[4:]
        qp = qp_data(H, G, simple=False, primal_tol=1e-6)
        flag, _, z, _, _ = solve(qp, f, up, lo)
        w, _, ref_flag, _ = daqp.solve(H, f, G, up, lo)
        assert flag == EXIT_OPTIMAL and ref_flag == 1
        np.testing.assert_allclose(z, w, rtol=0, atol=1e-6 * (1.0 + np.max(np.abs(f))))


def test_qp_solver_reports_infeasible_problems_as_daqp_does() -> None:
    rng = np.random.default_rng(3)
    H, f, G, upper, lower = random_qp(rng, 5, 3)
    g = rng.normal(size=5)
    cases = [
        # 2 z_0 >= 5 beside |z_0| <= 1: a row dependent on a simple bound
        (np.vstack([G, 2.0 * np.eye(5)[0]]), [np.inf], [5.0]),
        # g z <= -1 and g z >= 1: two rows dependent on each other
        (np.vstack([G, g, g]), [-1.0, np.inf], [-np.inf, 1.0]),
    ]
    for Gk, up_extra, lo_extra in cases:
        up = np.concatenate([upper, up_extra])
        lo = np.concatenate([lower, lo_extra])
        flag = solve(qp_data(H, Gk, primal_tol=QP_TOL), f, up, lo)[0]
        ref = DAQPSolver(H, Gk, up, lo, primal_tol=QP_TOL).solve(f, up, lo, None)
        assert flag == EXIT_INFEASIBLE and ref.status == "infeasible"
    # crossed bounds are refused before any iteration
    lo3 = lower.copy()
    lo3[0] = upper[0] + 1e-3
    assert solve(qp_data(H, G, primal_tol=QP_TOL), f, upper, lo3)[0] == EXIT_INFEASIBLE


def test_warm_start_gives_the_cold_answer_in_fewer_iterations() -> None:
    rng = np.random.default_rng(11)
    H, f, G, upper, lower = random_qp(rng, 10, 10)
    qp = qp_data(H, G, primal_tol=QP_TOL)
    act = np.zeros(20)
    warm_its = cold_its = 0
    for k in range(50):  # a slowly moving linear term, as in a closed loop
        fk = f * (1.0 + 0.5 * np.sin(0.1 * k))
        flag, its, z, _, act = solve(qp, fk, upper, lower, warm=act)
        flag_c, its_c, z_c, _, _ = solve(qp, fk, upper, lower)
        assert flag == flag_c == EXIT_OPTIMAL
        np.testing.assert_allclose(z, z_c, rtol=0, atol=1e-12 * (1.0 + np.max(np.abs(fk))))
        warm_its += its
        cold_its += its_c
    assert warm_its < cold_its


# ---------------------------------------------------------------- the kernel vs MPC.step

MODEL = WheelPendulum()
OP = MODEL.equilibrium("down-up")
X_EQ = np.asarray(OP.x, dtype=float)
SYS = linearize(MODEL, OP).discretize(0.01)
Q_UP = np.diag([70.0, 10.0, 1.0, 1.0])  # 002 section 5.3
R1 = np.eye(1)
ALPHA_ROWS = {"x_min": [-0.6, -np.inf, -np.inf, -np.inf], "x_max": [0.6, np.inf, np.inf, np.inf]}
TIGHT_ROWS = {"x_min": [-0.1, -np.inf, -np.inf, -np.inf], "x_max": [0.1, np.inf, np.inf, np.inf]}
BOX = {"u_min": -1.0, "u_max": 1.0, "tracked": ["alpha"]}
RATE = {"du_min": -0.3, "du_max": 0.3, "R_rate": 0.1 * R1}

DESIGNS = {
    "box": ({**BOX}, {"x_eq": X_EQ}),
    "rate": ({**BOX, **RATE}, {}),
    "state rows": ({**BOX, **ALPHA_ROWS}, {}),
    "soft fallback": ({**BOX, **TIGHT_ROWS}, {}),
    "soft rows": ({**BOX, **ALPHA_ROWS, "soft": True}, {}),
    "input disturbance": ({**BOX, "disturbance": "input"}, {}),
    "output disturbance": ({**BOX, **ALPHA_ROWS, "disturbance": "output"}, {}),
    "operating point": (
        {"u_min": -0.7, "u_max": 1.2, "tracked": ["alpha", "beta"]},
        {"x_eq": X_EQ, "u_eq": [0.3]},
    ),
    "lqr fallback": ({**BOX, "du_min": -0.1, "du_max": 0.1, **TIGHT_ROWS}, {}),
}


def kernel_of(law: MPC, n_runs: int = 1):
    ctx = KernelContext(
        n_runs=n_runs, dt=0.01, u0=np.zeros((n_runs, 1)), x0=np.zeros((n_runs, 4)), rng=None
    )
    k = law.compiled_kernel(ctx)
    assert not isinstance(k, str), k
    return k


def random_inputs(rng: np.random.Generator, law: MPC, steps: int):
    """States about x_eq (large enough that bounds bind) and references held, or jumping
    far enough that the unconstrained target leaves the input bounds."""
    d = law.design
    q = len(d.tracked)
    r = law._y_eq.copy()
    for k in range(steps):
        x = np.asarray(law.x_eq) + rng.normal(size=4) * [0.2, 0.2, 1.0, 1.0] * rng.uniform(0, 1.5)
        if d.nd:
            x = np.concatenate([x, 0.2 * rng.normal(size=d.nd)])
        if k % 3 == 0:
            r = law._y_eq + rng.normal(size=q) * (4.0 if k % 5 == 0 else 0.3)
        yield x, r.copy()


@pytest.mark.parametrize("name", list(DESIGNS))
def test_kernel_equals_mpc_step(name: str) -> None:
    from rotorlab.laws.qp_kernels import mpc_step

    kw, law_kw = DESIGNS[name]
    horizon = 10
    law = MPC(mpc(SYS, Q_UP, R1, horizon, **kw), **law_kw)
    d = law.design
    k = kernel_of(law)
    S = k.state.copy()
    s = law.init()
    if name == "lqr fallback":  # last command far outside |u| <= 1 with |du| <= 0.1
        s = law.init(u_prev=[3.0])
        S[0, 0] = s.u_prev[0]
    U = np.empty((1, d.ninputs))
    rng = np.random.default_rng(sum(map(ord, name)))
    seen = {"none": 0, "soft": 0, "lqr": 0, "active": 0, "target": 0}
    worst = 0.0
    for x, r in random_inputs(rng, law, 400):
        dv = x[4:] if d.nd else None
        seen["target"] += not d.target.admissible(d.target.unconstrained(r - law._y_eq, dv))
        u, s = law.step(s, x, r)
        mpc_step(k.data, S, x[None], r[None], U)
        seen[s.info.fallback] += 1
        seen["active"] += len(s.info.active) > 0
        worst = max(worst, float(np.max(np.abs(U[0] - u))))
        np.testing.assert_allclose(U[0], u, rtol=0, atol=QP_TOL)
        np.testing.assert_allclose(S[0, : d.ninputs], s.u_prev, rtol=0, atol=QP_TOL)
    assert worst < 1e-11  # the same working sets: rounding only (module docstring)
    assert seen["active"] > 50 and seen["target"] > 0  # bounds and constrained targets
    if name == "soft fallback":
        assert seen["soft"] > 20
    if name == "lqr fallback":
        assert seen["lqr"] >= 1


def test_kernel_equals_mpc_step_prestabilized_long_horizon() -> None:
    from rotorlab.laws.qp_kernels import mpc_step

    design = mpc(SYS, Q_UP, R1, 30, prestabilize=True, **BOX, **RATE, **ALPHA_ROWS)
    assert design.condensed.prestabilized
    law = MPC(design)
    k = kernel_of(law)
    S, s, U = k.state.copy(), law.init(), np.empty((1, 1))
    rng = np.random.default_rng(5)
    n_active = 0
    for x, r in random_inputs(rng, law, 150):
        u, s = law.step(s, x, r)
        mpc_step(k.data, S, x[None], r[None], U)
        n_active += len(s.info.active) > 0
        # H has cond ~1e4 here: rounding ~1e-11
        np.testing.assert_allclose(U[0], u, rtol=0, atol=QP_TOL)
    assert n_active > 20


def test_kernel_rows_are_independent_runs() -> None:
    from rotorlab.laws.qp_kernels import mpc_step

    law = MPC(mpc(SYS, Q_UP, R1, 10, **BOX, **RATE), x_eq=X_EQ)
    k = kernel_of(law, n_runs=3)
    S = k.state.copy()
    states = [law.init() for _ in range(3)]
    U = np.empty((3, 1))
    rng = np.random.default_rng(9)
    for _ in range(100):
        X = X_EQ + rng.normal(size=(3, 4)) * [0.2, 0.2, 1.0, 1.0]
        R = np.array([[0.0], [0.3], [-0.2]])
        mpc_step(k.data, S, X, R, U)
        for i in range(3):
            u, states[i] = law.step(states[i], X[i], R[i])
            np.testing.assert_allclose(U[i], u, rtol=0, atol=QP_TOL)


@pytest.mark.parametrize("name", ["box", "input disturbance"])
def test_kernel_non_finite_samples_follow_mpc_step(name: str) -> None:
    # NaN, inf or 1e30-sized x or r: a NaN command and the state kept, in both; the
    # finite samples between them give the same commands (warm start and target intact)
    from rotorlab.laws.qp_kernels import mpc_step

    kw, law_kw = DESIGNS[name]
    law = MPC(mpc(SYS, Q_UP, R1, 10, **kw), **law_kw)
    d = law.design
    k = kernel_of(law)
    S, s, U = k.state.copy(), law.init(), np.empty((1, 1))
    rng = np.random.default_rng(3)
    bad = {3: ("x", np.nan), 7: ("x", np.inf), 11: ("x", -1e30), 15: ("r", np.nan), 19: ("r", 1e31)}
    n_nan = 0
    for step, (x, r) in enumerate(random_inputs(rng, law, 24)):
        if step in bad:
            which, value = bad[step]
            x, r = x.copy(), r.copy()
            (x if which == "x" else r)[0] = value
        S_before = S.copy()
        u, s = law.step(s, x, r)
        mpc_step(k.data, S, x[None], r[None], U)
        if step in bad:
            assert s.info.fallback == "non-finite" and np.isnan(u).all()
            assert np.isnan(U[0]).all()
            np.testing.assert_array_equal(S, S_before)  # the row's state is kept
            n_nan += 1
        else:
            assert np.isfinite(U[0]).all()
            np.testing.assert_allclose(U[0], u, rtol=0, atol=QP_TOL)
    assert n_nan == len(bad) and d.ninputs == 1


def test_osqp_laws_have_no_kernel() -> None:
    law = MPC(mpc(SYS, Q_UP, R1, 10, **BOX), solver="osqp")
    ctx = KernelContext(n_runs=1, dt=0.01, u0=np.zeros((1, 1)), x0=np.zeros((1, 4)), rng=None)
    why = law.compiled_kernel(ctx)
    assert isinstance(why, str) and "daqp" in why


def test_a_command_at_an_active_bound_is_the_bound_exactly() -> None:
    # regulation (u_r = 0): the QP's bound on the first move is u_min - 0 = -1 exactly
    from rotorlab.laws.qp_kernels import mpc_step

    law = MPC(mpc(SYS, Q_UP, R1, 10, **BOX))
    k = kernel_of(law)
    S, s, U = k.state.copy(), law.init(), np.empty((1, 1))
    r = law._y_eq.copy()
    rng = np.random.default_rng(2)
    n_at = 0
    for _ in range(300):
        x = rng.normal(size=4) * [0.3, 0.3, 1.0, 1.0]
        u, s = law.step(s, x, r)
        mpc_step(k.data, S, x[None], r[None], U)
        assert -1.0 <= u[0] <= 1.0 and -1.0 <= U[0, 0] <= 1.0  # exactly, not to 1e-9
        n_at += abs(u[0]) == 1.0
        assert (abs(u[0]) == 1.0) == (abs(U[0, 0]) == 1.0)
    assert n_at > 10


# ---------------------------------------------------------------- the compiled loop


@pytest.fixture(scope="module")
def pendulum_mpc_runs():
    """The pendulum-mpc scenario's loop (down-up, regulate, observer), both backends."""
    cfg = pend.load_config()
    setup = pend.pendulum_setup("down-up", cfg)
    law, _ = pend.build_law(setup, "mpc", "regulate", estimator="luenberger", cfg=cfg)
    loop = pend.closed_loop(setup, "regulate", "luenberger", cfg)
    bound = bind(law=law, rng=np.random.default_rng(0), **loop)
    fast = simulate(law=law, rng=np.random.default_rng(0), fast=True, **loop)
    slow = simulate(law=law, rng=np.random.default_rng(0), fast=False, **loop)
    return bound, fast, slow


def test_pendulum_mpc_loop_binds_compiled(pendulum_mpc_runs) -> None:
    bound, fast, slow = pendulum_mpc_runs
    assert bound.compiled is not None, bound.compiled_note
    assert "MPC" not in bound.compiled_note
    assert fast.backend == "compiled" and slow.backend != "compiled"


def test_pendulum_mpc_compiled_loop_equals_numpy_loop(pendulum_mpc_runs) -> None:
    _, fast, slow = pendulum_mpc_runs
    for name in ("x", "y", "y_true", "u_cmd", "u", "r", "estimates"):
        a, b = np.asarray(getattr(fast, name)), np.asarray(getattr(slow, name))
        assert a.shape == b.shape, name
        np.testing.assert_allclose(a, b, rtol=0, atol=LOOP_TOL, err_msg=name)
    assert fast.outcome == slow.outcome
    assert fast.events == slow.events
    u = np.asarray(slow.u_cmd)[:, 0]
    assert np.sum(np.abs(u) >= 1.0 - 1e-9) > 5  # the input bound is active in the loop
    assert np.all(np.abs(u) <= 1.0)


def test_saturation_events_of_a_plant_bound_inside_the_mpc_bound_are_the_same() -> None:
    # the MPC designed for |u| <= 1.3 on the plant that clips at |u| <= 1: the plant
    # clips real excursions (not rounding), and both loops report the same onsets
    cfg = pend.load_config()
    setup = pend.pendulum_setup("down-up", cfg)
    Qd, Rd, _ = pend.weights(cfg, "mpc", "down-up", "regulate")
    design = mpc(setup.sys, Qd, Rd, 10, u_min=-1.3, u_max=1.3, tracked=["alpha"])
    est = pend._estimator(setup, cfg, "luenberger")
    law = pend.output_feedback(setup, MPC(design, x_eq=setup.x_eq), est)
    loop = pend.closed_loop(setup, "regulate", "luenberger", cfg)
    fast = simulate(law=law, rng=np.random.default_rng(1), fast=True, **loop)
    slow = simulate(law=law, rng=np.random.default_rng(1), fast=False, **loop)
    assert fast.backend == "compiled"
    onsets = [e for e in slow.events if e.kind == "saturation onset"]
    assert len(onsets) >= 2
    assert fast.events == slow.events
    for name in ("x", "u_cmd", "u", "estimates"):
        np.testing.assert_allclose(
            np.asarray(getattr(fast, name)), np.asarray(getattr(slow, name)), rtol=0, atol=LOOP_TOL
        )
