"""Issue 18: the time-optimal point-mass reference is the optimum of its stated problem.

planning.time_optimal solves ``min Σ T`` through each checkpoint's sphere (a cone, not the
inscribed cube of planning.point_mass) with the plant's linear drag, refines the thrust
grid until the certified gap to a relaxation's lower bound is below 0.05 %, and the
quad-course report divides by it. Checked here against a closed form (one target: the
reachable set from rest is a ball), an independent transcription in cvxpy (its own
exact discretization through scipy's expm, its own variables) at the solved times, a
dense simulation of the returned path, and, in the slow tests, on the default course and
two generated ones, with the grid convergence.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from rotorlab.errors import DomainError, ParameterError
from rotorlab.planning import time_optimal as to

G = 9.81
E3 = np.array([0.0, 0.0, 1.0])
#: a small three-checkpoint course in a box whose x and y walls bind (without it the path
#: reaches x = 1.776 m, y = 1.819 m)
SMALL = dict(
    start=np.array([0.0, 0.0, 1.0]),
    checkpoints=np.array([[1.2, 0.3, 1.6], [1.8, 1.4, 2.05], [0.8, 1.8, 1.2]]),
    radii=0.1,
    u_max=16.35,  # 4 x 2.4525 N over 0.6 kg: the course's loaded vehicle
    g=G,
    drag_rate=0.25 / 0.6,
    volume=(np.array([-1.0, -1.0, 0.25]), np.array([1.75, 1.78, 2.9])),
)


@pytest.fixture(scope="module")
def small() -> to.TimeOptimalReference:
    return to.time_optimal_reference(**SMALL, grids=(4, 8, 16), bound_grid=16)


def _ball_time(target: np.ndarray, r: float, u_max: float, c: float) -> float:
    """Closed form of one target from rest (u_z >= 0 inactive: a target above the start).

    ``p(t) = p0 + ∫ φ_p(s) (u(s) - g e3) ds`` with ``φ_p >= 0``, ``∫ φ_p = γ(t)``: the reachable
    positions are the ball of centre ``p0 - g γ e3`` and radius ``u_max γ`` (a constant
    thrust direction reaches its boundary), so ``t*`` solves
    ``|target - p0 + g γ e3| = u_max γ + r``.
    """

    def gap(t: float) -> float:
        gam = float(to.interval_coefficients(np.array(t), c)[2])
        return float(np.linalg.norm(target + G * gam * E3)) - u_max * gam - r

    return brentq(gap, 1e-4, 10.0, xtol=1e-14)


@pytest.mark.parametrize("drag_rate", [0.0, 0.5])
def test_one_target_equals_the_closed_form(drag_rate):
    target = np.array([1.5, 0.5, 1.0])
    ref = to.time_optimal_reference(
        np.zeros(3), target[None, :], 0.1, u_max=19.62, g=G, drag_rate=drag_rate, grids=(2, 4)
    )
    t_star = _ball_time(target, 0.1, 19.62, drag_rate)
    # a constant thrust is piecewise constant: the restriction is exact on any grid; the
    # 1e-8 is the boundary search's (alpha to 1e-9) and the conic solver's tolerance
    assert ref.total_time == pytest.approx(t_star, rel=1e-8)
    assert ref.lower_bound <= t_star
    # the relaxation on 4 intervals is loose for one segment (1.4 % measured)
    assert ref.gap_percent < 2.0
    # with drag the same target takes longer (0.5300 s -> 0.5545 s at c = 0.5 1/s)
    assert (t_star > 0.5544) == (drag_rate > 0.0)


def test_the_fixed_time_gradient_is_the_derivative_of_the_margin(small):
    prob = to._Problem(
        SMALL["start"],
        SMALL["checkpoints"],
        np.full(3, 0.1),
        SMALL["u_max"],
        G,
        SMALL["drag_rate"],
        *SMALL["volume"],
    )
    T = 1.02 * small.segment_times
    for relaxed in (False, True):
        f = to.solve_fixed_times(prob, T, 8, relaxed=relaxed)
        for j in range(3):
            e = np.zeros(3)
            e[j] = 1e-5
            hi = to.solve_fixed_times(prob, T + e, 8, relaxed=relaxed, gradient=False).margin
            lo = to.solve_fixed_times(prob, T - e, 8, relaxed=relaxed, gradient=False).margin
            # central difference error O(e^2) plus the solver's 1e-9 on each margin / 1e-5
            assert f.gradient[j] == pytest.approx((hi - lo) / 2e-5, rel=1e-4, abs=1e-3)


def test_the_path_flies_the_stated_problem(small):
    """A dense simulation of the returned thrust (solve_ivp) reproduces the sampled path,
    reaches every sphere at its segment end, keeps |u| <= u_max, u_z >= 0 and the box."""
    ref = small
    c = SMALL["drag_rate"]
    assert ref.study[-1].intervals == ref.intervals == 16
    assert ref.lower_bound <= ref.total_time
    # measured 0.13 % on 16 intervals (the walls bind; the relaxation has them at the knots
    # only, the restriction keeps the knots a bulge inside; 0.07 % without the box)
    assert ref.gap_percent < 0.2
    u = ref.thrust
    # the conic solver's feasibility tolerance (1e-8 relative)
    assert np.all(np.linalg.norm(u, axis=1) <= ref.u_max * (1 + 1e-7))
    assert np.all(u[:, 2] >= -1e-7)

    def rhs(t, x):
        k = min(np.searchsorted(ref.t_knots, t, side="right") - 1, len(u) - 1)
        return np.concatenate([x[3:], u[k] - G * E3 - c * x[3:]])

    ts = np.linspace(0.0, ref.total_time, 2001)
    sim = solve_ivp(
        rhs,
        (0.0, ref.total_time),
        np.concatenate([SMALL["start"], np.zeros(3)]),
        t_eval=ts,
        rtol=1e-11,
        atol=1e-12,
        max_step=float(np.min(np.diff(ref.t_knots))) / 4,
    )
    p, v, _ = ref.sample(ts)
    np.testing.assert_allclose(sim.y[:3].T, p, atol=1e-7)  # RK45 at rtol 1e-11
    np.testing.assert_allclose(sim.y[3:].T, v, atol=1e-7)
    pe = ref.sample(ref.segment_end_times)[0]
    miss = np.linalg.norm(pe - SMALL["checkpoints"], axis=1)
    assert np.all(miss <= 0.1 + 1e-8)
    assert np.max(miss) == pytest.approx(0.1, abs=1e-6)  # the spheres bind
    lo, hi = SMALL["volume"]
    assert np.all(p >= lo - 1e-9) and np.all(p <= hi + 1e-9)
    # the walls bind, less the knots' margin: bulge_bound, 2 (u_max + g) h² / 8 = 3.8 mm
    margin = float(to.bulge_bound(SMALL["u_max"], G, c, np.max(np.diff(ref.t_knots))))
    assert np.max(p[:, 0]) > hi[0] - margin and np.max(p[:, 1]) > hi[1] - margin


def _cvxpy_margin(T: np.ndarray, M: int, case: dict) -> float:
    """The thrust margin V(T) of the restriction on M intervals per segment, transcribed
    independently: states as cvxpy variables, the interval map from scipy's expm of the
    augmented system [[A, B], [0, 0]], Clarabel through cvxpy. The box at the knots, each
    kept its intervals' bulge_bound inside (the stated restriction)."""
    import cvxpy as cp

    c, u_max = case["drag_rate"], case["u_max"]
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3:, 3:] = -c * np.eye(3)
    B = np.vstack([np.zeros((3, 3)), np.eye(3)])
    cps = np.atleast_2d(case["checkpoints"])
    S = cps.shape[0]
    radii = np.broadcast_to(case["radii"], (S,))
    X = cp.Variable((S * M + 1, 6))
    U = cp.Variable((S * M, 3))
    s = cp.Variable()
    cons = [X[0] == np.concatenate([case["start"], np.zeros(3)])]
    for i in range(S):
        aug = np.zeros((9, 9))
        aug[:6, :6], aug[:6, 6:] = A * T[i] / M, B * T[i] / M
        Phi = scipy.linalg.expm(aug)
        Ad, Bd = Phi[:6, :6], Phi[:6, 6:]
        a, b = i * M, (i + 1) * M
        cons.append(X[a + 1 : b + 1] == X[a:b] @ Ad.T + (U[a:b] - G * E3[None, :]) @ Bd.T)
        cons.append(cp.norm(X[b, :3] - cps[i]) <= radii[i])
    cons += [cp.norm(U, axis=1) <= u_max + s, U[:, 2] >= -s]
    if case.get("volume") is not None:
        lo, hi = case["volume"]
        bulge = np.repeat(to.bulge_bound(u_max, G, c, T / M), M)
        d = np.maximum(bulge, np.concatenate([bulge[1:], [0.0]]))[:, None]
        cons += [X[1:, :3] >= lo[None, :] + d, X[1:, :3] <= hi[None, :] - d]
    prob = cp.Problem(cp.Minimize(s), cons)
    prob.solve(solver=cp.CLARABEL)
    assert prob.status == "optimal", prob.status
    return float(s.value)


def _independent_time(ref: to.TimeOptimalReference, case: dict, M: int) -> float:
    """The shortest time along the ray of ref's segment times that cvxpy's transcription
    on M intervals per segment can fly (V(α T) = 0)."""
    T = np.asarray(ref.segment_times)
    alpha = brentq(lambda a: _cvxpy_margin(a * T, M, case), 0.995, 1.005, xtol=1e-8)
    return alpha * float(np.sum(T))


def test_an_independent_transcription_agrees_on_a_small_course(small):
    """cvxpy on the same grid (16), along the solved times: the same time to 1e-6 (the
    solvers' tolerances); on a finer grid (32) faster, within 0.1 %, above the lower
    bound."""
    same = _independent_time(small, SMALL, 16)
    assert same == pytest.approx(small.total_time, rel=1e-6)
    finer = _independent_time(small, SMALL, 32)
    assert small.lower_bound <= finer < small.total_time
    assert finer / small.total_time > 1.0 - 1e-3


def test_bad_input_says_what_to_fix():
    kw = dict(u_max=19.62, g=G)
    with pytest.raises(DomainError, match="cannot hover"):
        to.time_optimal_reference(np.zeros(3), [[1.0, 0.0, 1.0]], 0.1, u_max=9.0, g=G)
    with pytest.raises(ParameterError, match="radii"):
        to.time_optimal_reference(np.zeros(3), [[1.0, 0.0, 1.0]], 0.0, **kw)
    with pytest.raises(ParameterError, match="drag_rate"):
        to.time_optimal_reference(np.zeros(3), [[1.0, 0.0, 1.0]], 0.1, drag_rate=-1.0, **kw)
    with pytest.raises(ParameterError, match="grids"):
        to.time_optimal_reference(np.zeros(3), [[1.0, 0.0, 1.0]], 0.1, grids=(8, 4), **kw)
    with pytest.raises(ParameterError, match="checkpoints"):
        to.time_optimal_reference(np.zeros(3), [1.0, 0.0], 0.1, **kw)
    with pytest.raises(ParameterError, match="volume"):
        to.time_optimal_reference(
            np.zeros(3), [[1.0, 0.0, 1.0]], 0.1, volume=([0, 0, 0], [1, -1, 1]), **kw
        )


def test_the_cache_keeps_one_solve_per_problem(tmp_path, monkeypatch):
    monkeypatch.setenv("ROTORLAB_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(to, "_MEMORY", {})
    args = (np.zeros(3), [[0.8, 0.2, 0.9]], 0.1)
    ref = to.cached_time_optimal_reference(*args, u_max=19.62, g=G, drag_rate=0.5)
    files = list((tmp_path / "references").glob("*.json"))
    assert len(files) == 1
    assert to.cached_time_optimal_reference(*args, u_max=19.62, g=G, drag_rate=0.5) is ref
    monkeypatch.setattr(to, "_MEMORY", {})  # a new process: read from the disk
    again = to.cached_time_optimal_reference(*args, u_max=19.62, g=G, drag_rate=0.5)
    assert again is not ref and again.total_time == ref.total_time
    np.testing.assert_array_equal(again.thrust, ref.thrust)
    assert again.study == ref.study
    other = to.cached_time_optimal_reference(*args, u_max=19.62, g=G, drag_rate=0.0)
    assert other.total_time < ref.total_time  # another problem: another entry
    assert len(list((tmp_path / "references").glob("*.json"))) == 2


# ------------------------------------------------------------------------------- slow
def _course_case(seed: int | None, mass: float) -> tuple[dict, to.TimeOptimalReference]:
    from rotorlab.models import Quadrotor6DOF
    from rotorlab.scenarios.quad_course import (
        generated_course,
        load_config,
        optimum_reference,
        plan_volume,
    )

    config = load_config()
    if seed is not None:
        config = config.with_course(generated_course(config.course, seed))
    model = Quadrotor6DOF.preset(config.preset)
    pp = model.params
    c = config.course
    case = dict(
        start=np.asarray(c.start),
        checkpoints=np.asarray(c.checkpoints),
        radii=np.asarray(c.radii),
        u_max=4.0 * pp.max_rotor_thrust / mass,
        g=pp.g,
        drag_rate=pp.drag / mass,
        volume=plan_volume(c),
    )
    return case, optimum_reference(config, model, mass=mass)


@pytest.mark.slow
def test_the_default_course_reference_and_what_changed():
    """The default course, loaded vehicle (0.6 kg): 4.2446 s with the drag, certified to
    0.03 %; the old cube-and-4-intervals reference (drag-free) said 4.2183 s. Drag-free
    with the spheres it is 4.1575 s (1.44 % below the old one: the issue's "1.5 %"), so
    the drag-free time is no overestimate for this plant: the drag adds 2.1 %."""
    from rotorlab.models import Quadrotor6DOF
    from rotorlab.scenarios.quad_course import load_config, plan_for

    case, ref = _course_case(None, 0.6)
    assert ref.total_time == pytest.approx(4.2446, abs=2e-4)
    assert ref.lower_bound == pytest.approx(4.2433, abs=2e-4)
    assert 0.0 < ref.gap_percent < 0.05
    assert ref.intervals == 32
    config = load_config()
    model = Quadrotor6DOF.preset(config.preset)
    old = plan_for(
        config, model, margin=1.0, mass=0.6, radius=config.course.radii, brake_in_volume=False
    )
    assert old.total_time == pytest.approx(4.2183, abs=1e-4)
    free = to.time_optimal_reference(**{**case, "drag_rate": 0.0}, n_random_starts=0)
    assert free.total_time == pytest.approx(4.1575, abs=2e-4)
    assert free.gap_percent < 0.05
    assert (old.total_time - free.total_time) / old.total_time == pytest.approx(0.0144, abs=5e-4)
    assert free.total_time < ref.lower_bound  # drag-free is below the drag's lower bound
    # the starts (cube planner, rest to rest, one random) reach one minimum (4 intervals)
    assert max(ref.starts) - min(ref.starts) < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("seed", [None, 5, 11])
def test_an_independent_transcription_agrees_on_three_courses(seed):
    """The default course and two generated ones (quad_course.generated_course), unloaded
    vehicle (the campaign's reference; course 11 has a checkpoint on the floor): cvxpy's
    own transcription on the same grid, along the solved times, within 0.1 % (measured:
    within 1e-6), above the lower bound."""
    case, ref = _course_case(seed, 0.5)
    # measured: 0.029 % (default, 32 intervals), 0.063 % (course 5, 64: its checkpoints
    # by the walls, which both bounds see only at the knots)
    assert ref.gap_percent < 0.1
    t = _independent_time(ref, case, ref.intervals)
    assert abs(t / ref.total_time - 1.0) < 1e-3
    assert t >= ref.lower_bound


@pytest.mark.slow
def test_the_grid_converges():
    """Upper and lower bounds on 8, 16, 32 intervals per segment (default course, 0.6 kg):
    the upper falls and the lower rises toward each other, the gap shrinking about 4x per
    doubling (measured 0.38 %, 0.11 %, 0.03 %; bench/time_optimal.py goes on to 64)."""
    case, _ = _course_case(None, 0.6)
    rows = []
    T = None
    prob = to._Problem(
        case["start"],
        case["checkpoints"],
        case["radii"],
        case["u_max"],
        case["g"],
        case["drag_rate"],
        *case["volume"],
    )
    ref = to.cached_time_optimal_reference(
        case["start"],
        case["checkpoints"],
        case["radii"],
        u_max=case["u_max"],
        g=case["g"],
        drag_rate=case["drag_rate"],
        volume=case["volume"],
    )
    T = np.asarray(ref.segment_times)
    for N in (8, 16, 32):
        Tu, _ = to._min_time(prob, T, N, relaxed=False, min_segment_time=0.05, bulge=True)
        Tu, _ = to._to_boundary(prob, Tu, N, relaxed=False, bulge=True)
        Tl, _ = to._min_time(prob, Tu, N, relaxed=True, min_segment_time=0.05)
        Tl, _ = to._to_boundary(prob, Tl, N, relaxed=True)
        rows.append((N, float(np.sum(Tu)), float(np.sum(Tl))))
    ups = [r[1] for r in rows]
    los = [r[2] for r in rows]
    gaps = [u - lo for u, lo in zip(ups, los, strict=True)]
    assert ups[0] > ups[1] > ups[2] and los[0] < los[1] < los[2]
    assert all(g > 0 for g in gaps)
    assert gaps[0] / gaps[1] > 2.5 and gaps[1] / gaps[2] > 2.5
    assert ups[2] == pytest.approx(ref.total_time, rel=1e-7)
    assert math.isclose(100 * gaps[2] / los[2], ref.gap_percent, rel_tol=1e-3)
