"""Issue 21: the loss-of-control guard (TiltLimit, the floor), the planner's flight volume
and braking end velocity, the varied course generator, and the report of a lost flight."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorlab.errors import InvalidNamesError, InvalidOptionError, ParameterError
from rotorlab.models import EagleQuadcopter, Quadrotor6DOF
from rotorlab.planning import Course, plan_time_optimal, varied_course
from rotorlab.planning.course import SEGMENT_KINDS
from rotorlab.planning.point_mass import interval_points
from rotorlab.report import format_report, to_json
from rotorlab.rotation import from_euler, to_dcm
from rotorlab.sim import TiltLimit
from rotorlab.sim.kernels import KernelContext
from rotorlab.sim.part_kernels import tilt_check

QUAD = Quadrotor6DOF.preset("004")
EAGLE = EagleQuadcopter()


# ------------------------------------------------------------------ TiltLimit
def test_tilt_is_the_angle_of_the_body_z_axis_from_vertical():
    # against the rotation matrix of rotorlab.rotation: tilt = acos(R[2, 2])
    rng = np.random.default_rng(1)
    phi, theta, psi = rng.uniform(-math.pi, math.pi, (3, 500))
    R = to_dcm(from_euler(phi, theta, psi))
    ref = np.degrees(np.arccos(np.clip(R[:, 2, 2], -1.0, 1.0)))
    x = np.zeros((500, 12))
    x[:, 6], x[:, 7], x[:, 8] = phi, theta, psi
    euler = TiltLimit(80.0).bind(QUAD)
    np.testing.assert_allclose(euler.tilt_deg(x), ref, atol=1e-9)
    # the EAGLE's quaternion states (scalar first), not normalized on purpose
    q = from_euler(phi, theta, psi) * rng.uniform(0.5, 2.0, (500, 1))
    xe = np.zeros((500, len(EAGLE.states)))
    xe[:, 6:10] = q
    quat = TiltLimit(80.0, ("q0", "q1", "q2", "q3")).bind(EAGLE)
    np.testing.assert_allclose(quat.tilt_deg(xe), ref, atol=1e-9)


def test_tilt_limit_check_reason_and_compiled_kernel_agree():
    lim = TiltLimit(60.0).bind(QUAD)
    x = np.zeros((4, 12))
    x[:, 6] = np.radians([0.0, 59.0, 61.0, 0.0])
    x[3, 7] = np.radians(170.0)  # pitched upside down
    hit = lim.check(0.0, x, np.zeros((4, 4)))
    np.testing.assert_array_equal(hit, [False, False, True, True])
    assert "61.0 deg, beyond the 60 deg limit, at t = 1.5 s" in lim.reason(1.5, x, None, 2)
    k = lim.compiled_kernel(KernelContext(n_runs=4, dt=0.01, u0=None, x0=x, rng=None))
    out = np.zeros(4, dtype=np.bool_)
    tilt_check(k.data, 0.0, x, np.zeros((4, 4)), out)
    np.testing.assert_array_equal(out, hit)
    xq = np.zeros((2, len(EAGLE.states)))
    xq[:, 6:10] = from_euler(np.radians([50.0, 70.0]), 0.0, 0.3)
    lq = TiltLimit(60.0, ("q0", "q1", "q2", "q3")).bind(EAGLE)
    kq = lq.compiled_kernel(KernelContext(n_runs=2, dt=0.01, u0=None, x0=xq, rng=None))
    out = np.zeros(2, dtype=np.bool_)
    tilt_check(kq.data, 0.0, xq, np.zeros((2, 4)), out)
    np.testing.assert_array_equal(out, [False, True])
    np.testing.assert_array_equal(lq.check(0.0, xq, None), [False, True])


def _ahead(dt=0.02, alpha=None):
    pp = QUAD.params
    a = 1.5 * pp.l * pp.max_rotor_thrust / pp.Ixx if alpha is None else alpha
    return TiltLimit(80.0, never_deg=90.0, horizon_s=dt, max_angular_accel=a).bind(QUAD)


def test_tilt_look_ahead_check_reason_and_compiled_kernel_agree():
    lim = _ahead()
    x = np.zeros((5, 12))
    x[:, 6] = np.radians([70.0, 70.0, 85.0, 20.0, 70.0])
    x[:, 9] = [5.0, 17.0, 0.0, 40.0, float("nan")]  # p (rad/s)
    hit = lim.check(0.0, x, np.zeros((5, 4)))
    # 70 + 5.7 + 2.1 < 90; 70 + 19.5 + 2.1 >= 90; 85 beyond 80; 20 + 45.8 + 2.1 < 90; NaN no
    np.testing.assert_array_equal(hit, [False, True, True, False, False])
    assert "could reach 91.6 deg before the next check" in lim.reason(2.0, x, None, 1)
    assert "85.0 deg, beyond the 80 deg limit" in lim.reason(2.0, x, None, 2)
    k = lim.compiled_kernel(KernelContext(n_runs=5, dt=0.02, u0=None, x0=x, rng=None))
    out = np.zeros(5, dtype=np.bool_)
    tilt_check(k.data, 0.0, x, np.zeros((5, 4)), out)
    np.testing.assert_array_equal(out, hit)
    with pytest.raises(InvalidOptionError, match="never_deg must lie in"):
        TiltLimit(80.0, never_deg=70.0, horizon_s=0.02, max_angular_accel=1.0)
    with pytest.raises(InvalidOptionError, match="horizon_s must be a positive"):
        TiltLimit(80.0, never_deg=90.0, max_angular_accel=1.0)
    with pytest.raises(InvalidNamesError, match="wx"):
        TiltLimit(
            80.0, never_deg=90.0, rates=("wx", "wy"), horizon_s=0.02, max_angular_accel=1.0
        ).bind(QUAD)


def test_tilt_look_ahead_is_a_bound_until_the_next_check():
    """Independent check (issue 21, "no run ever exceeds 90°"): from random attitudes and
    body rates, the nonlinear quadrotor integrated by scipy's solve_ivp (dense, rtol 1e-10)
    over one law period with any constant torque the rotors can give: whenever the
    look-ahead does not trigger at the start, the tilt stays below 90° over the period."""
    from scipy.integrate import solve_ivp

    dt = 0.02
    lim = _ahead(dt)
    pp = QUAD.params
    tmax = pp.l * pp.max_rotor_thrust
    rng = np.random.default_rng(21)
    checked = near = 0
    for _ in range(150):
        x0 = np.zeros(12)
        x0[2] = 1.5
        x0[6:9] = rng.uniform([-1.6, -1.6, -np.pi], [1.6, 1.6, np.pi])
        x0[9:12] = rng.uniform(-20.0, 20.0, 3) * [1.0, 1.0, 0.2]
        u = np.array([rng.uniform(0, 4 * pp.max_rotor_thrust), *rng.uniform(-tmax, tmax, 2), 0])
        if lim.check(0.0, x0, u):
            continue
        sol = solve_ivp(
            lambda t, x, u=u: QUAD.f(x, u), (0.0, dt), x0, rtol=1e-10, atol=1e-12, dense_output=True
        )
        xs = sol.sol(np.linspace(0.0, dt, 41)).T
        peak = float(lim.tilt_deg(xs).max())
        assert peak < 90.0, (x0, u, peak)
        checked += 1
        near += peak > 80.0
    assert checked > 60 and near > 0  # some passes came within 10 deg of the bound


def test_tilt_limit_refuses_bad_settings():
    for bad in (0.0, 180.0, -5.0, float("nan"), "80", True):
        with pytest.raises(InvalidOptionError):
            TiltLimit(bad)
    with pytest.raises(InvalidOptionError, match="two Euler angles"):
        TiltLimit(80.0, ("phi",))
    with pytest.raises(InvalidOptionError):
        TiltLimit(80.0, status="completed")
    with pytest.raises(InvalidNamesError, match="q0"):
        TiltLimit(80.0, ("q0", "q1", "q2", "q3")).bind(QUAD)
    with pytest.raises(TypeError, match="bind"):
        TiltLimit(80.0).cos_tilt(np.zeros(12))


# ------------------------------------------------------------------ planner volume
def test_interval_points_are_exact_and_their_jacobian_is_right():
    rng = np.random.default_rng(0)
    S, N, g = 3, 4, 9.81
    T = rng.uniform(0.3, 1.2, S)
    U = rng.normal(size=(S * N, 3)) * 3 + [0.0, 0.0, g]
    p0, v0 = rng.normal(size=3), rng.normal(size=3)
    P, J = interval_points(T, U, p0, v0, g, N)
    # exact integration interval by interval
    h = np.repeat(T, N) / N
    A = U - [0.0, 0.0, g]
    p, v, ref = p0.copy(), v0.copy(), []
    for k in range(S * N):
        ref.append(p + v * h[k] / 2 + A[k] * h[k] ** 2 / 8)
        p, v = p + v * h[k] + A[k] * h[k] ** 2 / 2, v + A[k] * h[k]
        ref.append(p.copy())
    np.testing.assert_allclose(P, np.array(ref), atol=1e-13)
    z = np.concatenate([T, U.ravel()])

    def pos(z):
        return interval_points(z[:S], z[S:].reshape(-1, 3), p0, v0, g, N)[0]

    Jn = np.empty_like(J)
    for i in range(z.size):
        e = np.zeros_like(z)
        e[i] = 1e-6
        Jn[:, :, i] = (pos(z + e) - pos(z - e)) / 2e-6
    np.testing.assert_allclose(J, Jn, atol=1e-7)


START = np.array([0.0, 0.0, 1.0])
LOW = np.array([[1.5, 0.5, 0.3], [2.5, -0.5, 0.25], [1.0, 1.0, 1.5]])
PLAN = {"u_max": 16.0, "intervals": 4, "max_tilt": 0.6, "min_vertical": 4.9}


def test_a_plan_through_low_checkpoints_stays_above_the_floor_box():
    free = plan_time_optimal(START, LOW, 0.1, stop_at_end=True, **PLAN)
    boxed = plan_time_optimal(
        START, LOW, 0.1, stop_at_end=True, volume=((-3, -3, 0.22), (3, 3, 3)), **PLAN
    )
    t = np.linspace(0.0, free.total_time, 20000)
    assert free.sample(t)[0][:, 2].min() < 0.2  # the free optimum dips below 0.22 m
    tb = np.linspace(0.0, boxed.total_time, 20000)
    zb = boxed.sample(tb)[0][:, 2].min()
    # inside the box at the interval points; between them by at most |a| h^2 / 32
    h = boxed.segment_times.max() / 4
    assert zb >= 0.22 - 16.0 * h * h / 32
    assert boxed.total_time >= free.total_time - 1e-6  # a constraint never shortens
    assert np.all(boxed.miss_distance <= 0.1 + 1e-6)


def test_end_velocity_bounds_are_met_and_checked():
    lo, hi = np.array([-0.5, -np.inf, -0.3]), np.array([0.4, np.inf, 0.2])
    plan = plan_time_optimal(START, LOW[:2], 0.1, end_velocity=(lo, hi), **PLAN)
    v_end = plan.v_knots[-1]
    assert np.all(v_end <= hi + 1e-5) and np.all(v_end >= lo - 1e-5)
    both = plan_time_optimal(START, LOW[:2], 0.1, end_speed=0.25, end_velocity=(lo, hi), **PLAN)
    assert np.all(np.abs(both.v_knots[-1]) <= 0.25 + 1e-5)
    with pytest.raises(ParameterError, match="lo <= 0 <= hi"):
        plan_time_optimal(START, LOW, 0.1, end_velocity=([0.1, 0, 0], [1, 1, 1]), **PLAN)
    with pytest.raises(ParameterError, match="pair"):
        plan_time_optimal(START, LOW, 0.1, end_velocity=(1.0,), **PLAN)
    with pytest.raises(ParameterError, match="lo < hi"):
        plan_time_optimal(START, LOW, 0.1, volume=((0, 0, 1), (1, 1, 1)), **PLAN)


# ------------------------------------------------------------------ course generator
def test_varied_courses_are_valid_and_cover_walls_floor_and_steep_segments():
    lo, hi = np.array([-3.0, -3.0, 0.0]), np.array([3.0, 3.0, 3.0])
    near_wall = steep = reversal = long = short = 0
    for seed in range(150):
        c = varied_course(np.random.default_rng(seed))
        assert isinstance(c, Course) and c.n_checkpoints == 7 and c.start[2] == 1.0
        pts = np.vstack([c.start, c.checkpoints])
        assert np.all(pts >= lo + 0.1 - 1e-12) and np.all(pts <= hi - 0.1 + 1e-12)
        d = np.diff(pts, axis=0)
        n = np.linalg.norm(d, axis=1)
        assert np.all(n >= 0.3 - 1e-12)
        near_wall += int(
            np.any(np.isclose(c.checkpoints, lo + 0.1) | np.isclose(c.checkpoints, hi - 0.1))
        )
        steep += int(np.any(np.abs(d[:, 2]) / n > math.cos(0.35) - 1e-9))
        cosines = np.sum(d[1:] * d[:-1], axis=1) / (n[1:] * n[:-1])
        reversal += int(np.any(cosines < -math.cos(0.6) + 1e-9))
        long += int(np.any(n > 4.0))
        short += int(np.any(n < 1.0))
    # each kind is drawn with probability 1/6 per segment: most courses have each
    assert min(near_wall, steep, reversal, long, short) > 75, (
        near_wall,
        steep,
        reversal,
        long,
        short,
    )
    assert len(SEGMENT_KINDS) == 6
    a = varied_course(np.random.default_rng(7))
    b = varied_course(np.random.default_rng(7))
    np.testing.assert_array_equal(a.checkpoints, b.checkpoints)  # seeded


def test_varied_course_refuses_bad_settings():
    with pytest.raises(ParameterError, match="clearance"):
        varied_course(np.random.default_rng(0), clearance=3.0)
    with pytest.raises(ParameterError, match="start_height"):
        varied_course(np.random.default_rng(0), start_height=2.95)


# ------------------------------------------------------------------ the lost flight's report
class _Constant:
    """A 'law' commanding a fixed (thrust, tau_x, tau_y, tau_z): the vehicle gets lost."""

    nin, nref, nout = 12, 16, 4

    def __init__(self, u):
        self.u = np.asarray(u, dtype=float)

    def init(self):
        return ()

    def step(self, s, x, r):
        return self.u.copy(), s


@pytest.mark.parametrize(
    ("u", "kind"),
    [
        ([0.0, 0.0, 0.0, 0.0], "floor"),  # no thrust: it falls from 1 m
        ([6.0, 0.05, 0.0, 0.0], "tilt"),  # a steady roll torque: it rolls over
    ],
)
def test_a_lost_flight_ends_at_the_loss_with_a_sane_report(u, kind):
    from rotorlab.scenarios.quad_course import (
        LOSS_TILT_DEG,
        course_report,
        design_course_controllers,
        load_config,
        run_course,
    )

    config = load_config()
    d = design_course_controllers(config, "planned")
    run = run_course(config, controller="lqr", payload_kg=0.0, design=d, law=_Constant(u))
    res = run.result
    rep = course_report(
        run, controller="lqr", estimator="none", reference="planned", payload_kg=0.0, seed=0
    )
    assert res.outcome.status == "diverged"
    loss = rep["loss"]
    assert loss["kind"] == kind and loss["t_s"] == pytest.approx(res.t[-1])
    assert loss["checkpoints_reached"] == 0 and loss["flying_to"] == 1
    x = np.asarray(res.x)
    tilt = np.degrees(np.arccos(np.cos(x[:, 6]) * np.cos(x[:, 7])))
    if kind == "floor":
        assert x[-1, 2] < 0.0 <= x[-2, 2]  # the first sample below the floor ends it
        assert res.t[-1] == pytest.approx(math.sqrt(2 * 1.0 / 9.81), abs=0.03)  # free fall
    else:
        assert tilt[-1] > LOSS_TILT_DEG >= tilt[-2]  # the first sample beyond the limit
    text = format_report(rep)
    assert text.splitlines()[1].startswith(f"LOST at t = {res.t[-1]:.2f} s, flying to checkpoint 1")
    assert "nan" not in text.lower()
    to_json(rep)  # strict JSON: no NaN or infinity anywhere
    assert all(
        math.isfinite(rep[k]) for k in ("max_tilt_deg", "peak_motor_command", "saturation_fraction")
    )


# ------------------------------------------------------------------ robust flight
@pytest.mark.slow
def test_the_default_flight_on_varied_courses_finishes_or_ends_at_the_guard():
    # issue 21: 50 seeded courses of the varied generator (bench/courses.py flies 1000)
    # with the default flight (planned, lqg, unknown 0.1 kg payload), on the compiled
    # loop. Measured: 50 of 50 reach 7/7 (seed 10, three checkpoints within 0.6 m of a
    # wall and each other, was lost at its first checkpoint before lqg flew through the
    # rotor allocation; the bench's four losses are seeds 251, 326, 734, 788); a run
    # that does not finish must end at the loss-of-control guard, within one law period of
    # crossing its limit or when its tilt could pass 90 deg before the next check
    from rotorlab.scenarios.quad_course import LOSS_TILT_DEG, load_config, run_course

    config = load_config()
    finished = 0
    for seed in range(50):
        course = varied_course(np.random.default_rng(seed))
        res = run_course(config.with_course(course), fast=True).result
        reached = sum(1 for e in res.events if e.kind == "checkpoint reached")
        x = np.asarray(res.x)
        tilt = np.degrees(np.arccos(np.clip(np.cos(x[:, 6]) * np.cos(x[:, 7]), -1, 1)))
        if reached == 7:
            finished += 1
            assert res.outcome.status == "stopped", (seed, res.outcome)
            assert tilt.max() < LOSS_TILT_DEG and x[:, 2].min() >= 0.0, seed
        else:
            assert res.outcome.status == "diverged", (seed, res.outcome)
            assert tilt[:-1].max() <= LOSS_TILT_DEG and x[:-1, 2].min() >= 0.0, seed
            ahead = "could reach" in res.outcome.reason
            assert tilt[-1] > LOSS_TILT_DEG or x[-1, 2] < 0.0 or ahead, seed
        assert tilt.max() < 90.0, seed
    assert finished == 50, finished
