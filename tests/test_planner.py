"""Time-optimal point-mass planner: closed forms, constraint activity, feasibility."""

import math

import numpy as np
import pytest

from rotorlab.errors import DomainError, ParameterError
from rotorlab.planning import load_course, plan_time_optimal, rest_to_rest_accel
from rotorlab.scenarios.quad_course import load_config

G = 9.81
U_MAX = 2.0 * G  # thrust-to-weight 2 (the 004 preset: 4 x 2.4525 N for 0.5 kg)


def test_rest_to_rest_accel_horizontal_is_the_tilted_thrust_closed_form():
    # horizontal: |g e3 + a d| = u_max  ->  a = sqrt(u_max^2 - g^2)
    a = rest_to_rest_accel([1.0, 0.0, 0.0], U_MAX, G)
    assert a == pytest.approx(math.sqrt(U_MAX**2 - G**2), rel=1e-12)  # closed form, round-off


def test_rest_to_rest_accel_vertical_is_limited_by_no_downward_pull():
    # straight up: speeding up gives u_max - g, slowing down (u_z >= 0) at most g
    assert rest_to_rest_accel([0.0, 0.0, 1.0], U_MAX, G) == pytest.approx(min(U_MAX - G, G))


def test_single_segment_rest_to_rest_matches_bang_bang_closed_form():
    # 1-D: rest to rest over distance D with a symmetric bound a: t = 2 sqrt(D / a).
    # The pass region is the cube of half-width r / sqrt(3) inscribed in the sphere of
    # radius r, so along an axis the path stops r / sqrt(3) short: D = d - r / sqrt(3).
    d, r = 2.0, 0.1
    p = plan_time_optimal([0, 0, 1], [[d, 0, 1]], r, u_max=U_MAX, intervals=2, stop_at_end=True)
    a = math.sqrt(U_MAX**2 - G**2)
    # SLSQP ftol 1e-8 on the objective; 1e-5 relative is far above it and far below any
    # suboptimal switching structure (which would cost percent)
    assert p.total_time == pytest.approx(2.0 * math.sqrt((d - r / math.sqrt(3)) / a), rel=1e-5)
    np.testing.assert_allclose(p.v_knots[-1], 0.0, atol=1e-6)  # equality constraint tolerance


def test_single_segment_free_end_climb_is_full_thrust_all_the_way():
    # free final velocity straight up: accelerate at u_max - g throughout, t = sqrt(2 D / a),
    # D = d - r / sqrt(3) (inscribed cube, as above)
    d, r = 2.0, 0.1
    p = plan_time_optimal([0, 0, 0.5], [[0, 0, 0.5 + d]], r, u_max=U_MAX, intervals=1)
    assert p.total_time == pytest.approx(
        math.sqrt(2.0 * (d - r / math.sqrt(3)) / (U_MAX - G)), rel=1e-5
    )
    np.testing.assert_allclose(p.specific_thrust[0], [0.0, 0.0, U_MAX], atol=1e-4)


@pytest.fixture(scope="module")
def course_plan():
    course = load_config().course
    plan = plan_time_optimal(
        course.start, course.checkpoints, course.radii, u_max=U_MAX, intervals=4
    )
    return course, plan


def test_default_course_plan_is_bang_bang_and_touches_every_sphere(course_plan):
    course, plan = course_plan
    assert plan.success
    mag = np.linalg.norm(plan.specific_thrust, axis=1)
    # time-optimal: the thrust bound is active (|u| = u_max) on nearly every interval;
    # 1e-3 relative covers the SLSQP constraint tolerance
    assert np.mean(mag > (1 - 1e-3) * U_MAX) >= 0.9
    # every checkpoint is passed inside its sphere, on a face of the inscribed cube (the
    # pass constraint is active for at least one axis of every checkpoint)
    p_end = plan.sample(plan.segment_end_times)[0]
    e = np.abs(p_end - course.checkpoints).max(axis=1)
    assert np.all(plan.miss_distance <= course.radii + 1e-9)
    np.testing.assert_allclose(e, course.radii / math.sqrt(3), atol=1e-6)  # SLSQP tolerance


def test_plan_is_consistent_and_feasible_when_sampled(course_plan):
    course, plan = course_plan
    ends = plan.segment_end_times
    p, _, a = plan.sample(ends)
    np.testing.assert_allclose(np.linalg.norm(p - course.checkpoints, axis=1), plan.miss_distance)
    # the sampled path obeys the dynamics: finite differences of p give v (2nd order)
    t = np.linspace(0.01, plan.total_time - 0.01, 50)
    h = 1e-5
    dp = (plan.sample(t + h)[0] - plan.sample(t - h)[0]) / (2 * h)
    np.testing.assert_allclose(dp, plan.sample(t)[1], atol=1e-4)  # O(h^2 a) plus knots
    assert np.all(a[..., 2] >= -G - 1e-9)  # u_z >= 0: never pulled down faster than g
    p0, v0, _ = plan.sample(0.0)
    np.testing.assert_allclose(p0, course.start)
    np.testing.assert_allclose(v0, 0.0)


def test_planned_path_options_are_respected(course_plan):
    course, _ = course_plan
    tilt = math.radians(20.0)
    p = plan_time_optimal(
        course.start,
        course.checkpoints,
        0.03,
        u_max=1.2 * G,
        intervals=4,
        max_tilt=tilt,
        min_vertical=0.5 * G,
        stop_at_end=True,
    )
    u = p.specific_thrust
    ang = np.arccos(u[:, 2] / np.linalg.norm(u, axis=1))
    assert np.all(ang <= tilt + 1e-3)  # SLSQP constraint tolerance, rad
    assert np.all(u[:, 2] >= 0.5 * G - 1e-6)
    assert np.all(np.linalg.norm(u, axis=1) <= 1.2 * G * (1 + 1e-6))
    np.testing.assert_allclose(p.v_knots[-1], 0.0, atol=1e-5)


def test_planner_rejects_a_vehicle_that_cannot_hover():
    with pytest.raises(DomainError, match="cannot hover"):
        plan_time_optimal([0, 0, 1], [[1, 0, 1]], 0.1, u_max=0.9 * G)
    with pytest.raises(ParameterError, match="intervals"):
        plan_time_optimal([0, 0, 1], [[1, 0, 1]], 0.1, u_max=U_MAX, intervals=0)


def test_load_course_reads_the_course_table(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text(
        "[course]\nstart = [0, 0, 1]\ntime_limit_s = 10\nvolume_min = [-1, -1, 0]\n"
        "volume_max = [1, 1, 2]\ncheckpoints = [[0.5, 0, 1], [0.5, 0.5, 1.5]]\n"
    )
    c = load_course(f)
    assert c.n_checkpoints == 2
    np.testing.assert_allclose(c.radii, 0.1)  # the documented default radius


def test_moving_start_free_end_climb_is_the_constant_acceleration_closed_form():
    # start climbing at v0 = 1 m/s, free final velocity: full thrust straight up,
    # D = v0 t + (u_max - g) t^2 / 2 with D = d - r / sqrt(3) (inscribed cube, as above)
    d, r, v0 = 2.0, 0.1, 1.0
    p = plan_time_optimal(
        [0, 0, 0.5], [[0, 0, 0.5 + d]], r, u_max=U_MAX, intervals=1, start_velocity=[0, 0, v0]
    )
    a, dist = U_MAX - G, d - r / math.sqrt(3)
    t = (-v0 + math.sqrt(v0 * v0 + 2.0 * a * dist)) / a
    assert p.total_time == pytest.approx(t, rel=1e-5)  # SLSQP ftol 1e-8, as above
    np.testing.assert_allclose(p.v_knots[0], [0.0, 0.0, v0], atol=1e-12)  # stored exactly


def test_moving_start_replan_brakes_and_reaches_every_checkpoint():
    # a re-plan from a vehicle moving at 3 m/s away from its next checkpoint (the case
    # after a miss): feasible, starts at the given state, ends at rest on the last sphere
    course = load_config().course
    cps = course.checkpoints[2:]
    p = plan_time_optimal(
        cps[0] + [0.3, 0.0, 0.0],
        cps,
        0.03,
        u_max=1.2 * G,
        intervals=4,
        stop_at_end=True,
        max_tilt=math.radians(35.0),
        min_vertical=0.5 * G,
        start_velocity=[3.0, 0.0, 0.0],
    )
    assert p.success
    assert np.all(p.miss_distance <= 0.03 + 1e-6)  # the pass constraint, 1e-6 m tolerance
    np.testing.assert_allclose(p.v_knots[-1], 0.0, atol=1e-5)  # equality constraint
    ang = np.arccos(p.specific_thrust[:, 2] / np.linalg.norm(p.specific_thrust, axis=1))
    assert np.all(ang <= math.radians(35.0) + 1e-3)  # SLSQP constraint tolerance, rad


def test_end_speed_bounds_the_final_velocity_between_rest_and_free():
    course = load_config().course
    kw = dict(u_max=1.2 * G, intervals=2, max_tilt=math.radians(35.0), min_vertical=0.5 * G)
    args = (course.start, course.checkpoints, 0.03)
    rest = plan_time_optimal(*args, stop_at_end=True, **kw)
    bounded = plan_time_optimal(*args, end_speed=1.0, **kw)
    free = plan_time_optimal(*args, **kw)
    assert np.max(np.abs(bounded.v_knots[-1])) <= 1.0 + 1e-5  # inequality tolerance, m/s
    assert np.max(np.abs(free.v_knots[-1])) > 1.0  # the bound binds on this course
    # each relaxation can only shorten the optimum (1e-6 s: SLSQP ftol on ~7 s)
    assert free.total_time <= bounded.total_time + 1e-6 <= rest.total_time + 2e-6
    with pytest.raises(ParameterError, match="end_speed must be >= 0"):
        plan_time_optimal(*args, end_speed=-1.0, **kw)


# ---------------------------------------------------------------------------- smoothing
COURSE = load_config().course  # the default 7-checkpoint course


def _course_plan(**kw):
    return plan_time_optimal(
        COURSE.start, COURSE.checkpoints, 0.03, u_max=0.65 * U_MAX, intervals=4, **kw
    )


def _extended_position(plan, t):
    """The path extended at constant velocity beyond its ends (PlannedPath.smoothed's)."""
    p = plan.sample(np.clip(t, 0.0, plan.total_time))[0]
    after = (t - plan.total_time)[:, None]
    p = np.where(after > 0, plan.p_knots[-1] + plan.v_knots[-1] * after, p)
    return np.where(t[:, None] < 0, plan.p_knots[0] + plan.v_knots[0] * t[:, None], p)


def test_smoothed_path_is_the_triangular_convolution_by_quadrature():
    plan = _course_plan(end_speed=2.0)
    w = 0.2
    s = np.linspace(-w, w, 40001)
    kernel = (w - np.abs(s)) / w**2  # unit area
    for t in (-0.3, 0.0, 0.05, 1.234, plan.total_time - 0.05, plan.total_time + 0.3):
        num = np.trapezoid(_extended_position(plan, t + s) * kernel[:, None], s, axis=0)
        # trapezoid on 40001 points of a piecewise-quadratic integrand: error ~ 1e-10 m
        np.testing.assert_allclose(plan.smoothed(t, w)[0], num, atol=1e-9)


def test_smoothed_derivatives_are_consistent():
    plan = _course_plan(end_speed=2.0)
    w, h = 0.2, 1e-5
    t = np.linspace(0.1, plan.total_time - 0.1, 37)
    lo, mid, hi = plan.smoothed(t - h, w), plan.smoothed(t, w), plan.smoothed(t + h, w)
    # p, v, a are C1 or smoother: central differences are O(h^2) plus round-off ~1e-9/h
    for k, tol in ((0, 1e-6), (1, 1e-5), (2, 1e-3)):
        np.testing.assert_allclose((hi[k] - lo[k]) / (2 * h), mid[k + 1], atol=tol)
    # the smoothed acceleration is continuous: no jump at the plan's switching knots
    knots = plan.t_knots[1:-1]
    a_left, a_right = plan.smoothed(knots - 1e-9, w)[2], plan.smoothed(knots + 1e-9, w)[2]
    np.testing.assert_allclose(a_left, a_right, atol=1e-5)  # |da/dt| <= snap w ~ 1e3 m/s^3
    with pytest.raises(ParameterError, match="window must be > 0"):
        plan.smoothed(1.0, 0.0)


def test_plan_smoothed_puts_the_smoothed_path_on_the_checkpoints():
    from rotorlab.planning import plan_smoothed

    course = COURSE
    raw = _course_plan()
    w = 0.3
    te = raw.segment_end_times
    miss_raw = np.linalg.norm(raw.smoothed(te, w)[0] - course.checkpoints, axis=1)
    assert miss_raw.max() > 0.05  # the smoothing cuts the corners by centimetres
    plan = plan_smoothed(
        course.start, course.checkpoints, 0.03, window=w, u_max=0.65 * U_MAX, intervals=4
    )
    pw = plan.smoothed(plan.segment_end_times, w)[0]
    miss = np.linalg.norm(pw - course.checkpoints, axis=1)
    np.testing.assert_allclose(plan.miss_distance, miss, rtol=1e-12)
    # the planner's box of half-width r / sqrt(3) holds p(t_i) about the shifted target;
    # after two iterations the shift has converged to ~1 mm
    assert np.all(miss <= 0.03 + 2e-3)
    assert plan.smoothing == w and raw.smoothing == 0.0
    # the detour costs little: under 3 % of the raw plan's time
    assert raw.total_time < plan.total_time < 1.03 * raw.total_time
    with pytest.raises(ParameterError, match="window must be >= 0"):
        plan_smoothed(course.start, course.checkpoints, 0.03, window=-1.0, u_max=U_MAX)


def test_slsqp_failures_fall_back_to_other_starts():
    # random course 14 of seed 2026 (test_scenario_quad_course's generator), rounded to
    # 1 um, with lqr's plan settings: from the rest-to-rest guess and from the coarse
    # warm start SLSQP stops with "More than 3*n iterations in LSQ subproblem" (measured
    # before the fallbacks existed, both interval counts raised DomainError); the same
    # guess flown 30 % slower converges. Both interval counts must now plan.
    start = [1.4547310735320371, 0.303831495820563, 1.9534173117346942]
    cps = [
        [2.054001, -0.510175, 2.422125],
        [1.653677, -0.87768, 0.964996],
        [0.229742, -2.254015, 0.80981],
        [-1.348826, -2.150461, 2.275739],
        [-1.770726, -2.371484, 1.307107],
        [-1.746248, 0.429022, 2.137034],
        [-0.976463, -0.297559, 0.860824],
    ]
    kw = dict(u_max=0.9 * U_MAX, max_tilt=math.radians(50), min_vertical=0.5 * G, end_speed=2.1)
    coarse = plan_time_optimal(start, cps, 0.03, intervals=2, **kw)
    plan = plan_time_optimal(start, cps, 0.03, intervals=4, **kw)
    for p in (coarse, plan):
        assert np.all(p.miss_distance <= 0.03 + 1e-6)  # the feasibility check's tolerance
        assert np.all(np.linalg.norm(p.specific_thrust, axis=1) <= 0.9 * U_MAX * (1 + 1e-6))
    # 4 intervals per segment can do what 2 do (each thrust repeated), so not worse
    assert plan.total_time <= coarse.total_time + 1e-6
