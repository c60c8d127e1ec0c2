"""ScheduledStateFeedback: the LQR re-designed about the reference at every sample.

Independent references: rotorlab.modeling.linearize + rotorlab.linear.discretize (the
library's own pipeline), central differences + scipy.signal.cont2discrete (no complex
step, no shared code), rotorlab.design.lqr and python-control's dlqr for the DARE.
The plant is 004's quadrotor (``Quadrotor6DOF.preset("004")``) at dt = 0.02 s with the
quad course's ``planned.lqr`` weights (R is not diagonal: 004 weights the motor commands).
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from scipy.signal import cont2discrete

from rotorlab.design import lqr
from rotorlab.errors import DimensionError, InvalidWeightError, NonFiniteError, ParameterError
from rotorlab.laws import ScheduledStateFeedback, StateFeedback
from rotorlab.linear import StateSpace, discretize
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF
from rotorlab.scenarios.quad_course import load_config, weight_matrices

MODEL = Quadrotor6DOF.preset("004")
DT = 0.02
Q, R = weight_matrices(load_config().weights["planned.lqr"], MODEL, integral=False)
X_HOVER, U_HOVER = MODEL.hover_state(), MODEL.hover_input()
# a tilted, non-equilibrium point: 34 deg of roll, 23 deg of pitch, all rates nonzero,
# 8 N of thrust (1.6 g) and some torque
X_TILT = np.array([0.3, -0.2, 1.0, 0.5, -0.4, 0.2, -0.6, 0.4, 0.3, 0.5, -0.8, 0.3])
U_TILT = np.array([8.0, 0.05, -0.03, 0.01])


def pipeline_plant(x, u):
    """ZOH discretization of the linearization, through the library's own pipeline."""
    return discretize(linearize(MODEL, operating_point(MODEL, x, u)), DT, "zoh")


HOVER_PLANT = pipeline_plant(X_HOVER, U_HOVER)
HOVER_LQR = lqr(HOVER_PLANT, Q, R)


def law(**kw):
    opts = {"P0": HOVER_LQR.P, **kw}
    return ScheduledStateFeedback(MODEL, DT, Q, R, **opts)


def central_difference_jacobians(x, u):
    """[A_c, B_c] of f by central differences (step cbrt(eps) max(1, |z_j|))."""
    z0 = np.concatenate([x, u])
    J = np.empty((12, 16))
    for j in range(16):
        h = np.cbrt(np.finfo(float).eps) * max(1.0, abs(z0[j]))
        zp, zm = z0.copy(), z0.copy()
        zp[j] += h
        zm[j] -= h
        J[:, j] = (MODEL.f(zp[:12], zp[12:]) - MODEL.f(zm[:12], zm[12:])) / (2.0 * h)
    return J[:, :12], J[:, 12:]


# ---------------------------------------------------------------------- discrete model
@pytest.mark.parametrize(("x", "u"), [(X_HOVER, U_HOVER), (X_TILT, U_TILT)], ids=["hover", "tilt"])
def test_discrete_model_equals_linearize_then_discretize(x, u):
    A, B = law().discrete_model(x, u)
    plant = pipeline_plant(x, u)
    # both are the complex-step Jacobian (exact to round-off) and one 16 x 16 expm:
    # round-off of entries of order 1 (the largest is 1 in A, 4 in B)
    np.testing.assert_allclose(A, plant.A, rtol=0, atol=1e-10)
    np.testing.assert_allclose(B, plant.B, rtol=0, atol=1e-10)
    # a path sharing no code: central differences (error ~ eps^(2/3) ~ 4e-11 relative,
    # times the continuous Jacobians' size, up to 200 in B_c, so 1e-8 absolute; measured
    # 5e-12) and scipy's zero-order hold
    Ac, Bc = central_difference_jacobians(x, u)
    Ad, Bd, *_ = cont2discrete((Ac, Bc, np.eye(12), np.zeros((12, 4))), DT, method="zoh")
    np.testing.assert_allclose(A, Ad, rtol=0, atol=1e-8)
    np.testing.assert_allclose(B, Bd, rtol=0, atol=1e-8)


def test_discrete_model_at_the_tilted_point_differs_from_hover():
    # the point of scheduling: the design model really changes (thrust tilted, Euler
    # kinematics coupled); the differences are O(0.01-1), far above round-off
    A_t, B_t = law().discrete_model(X_TILT, U_TILT)
    assert np.abs(A_t - HOVER_PLANT.A).max() > 1e-2
    assert np.abs(B_t - HOVER_PLANT.B).max() > 1e-3


# ---------------------------------------------------------------------- Riccati steps
def test_gain_takes_iterations_riccati_steps():
    A, B = HOVER_PLANT.A, HOVER_PLANT.B
    zero = np.zeros((12, 12))
    # from P = 0 one step gives P' = Q exactly, and K = (R + B^T Q B)^-1 B^T Q A
    K1, P1 = law(iterations=1).gain(zero, A, B)
    np.testing.assert_allclose(P1, Q, rtol=0, atol=0)  # Q + 0 - 0: exact
    want = np.linalg.solve(R + B.T @ Q @ B, B.T @ Q @ A)
    # solve with R + B^T Q B (condition ~900) on O(1) entries: 1e-10 relative is generous
    np.testing.assert_allclose(K1, want, rtol=1e-10, atol=1e-12)
    # two steps: the textbook Riccati map written with the inverse, applied twice
    K2, P2 = law(iterations=2).gain(zero, A, B)
    P = zero
    for _ in range(2):
        S = np.linalg.inv(R + B.T @ P @ B)
        P = Q + A.T @ P @ A - A.T @ P @ B @ S @ B.T @ P @ A
    scale = np.abs(P).max()
    # explicit inverse vs solve on the same matrices: 1e-12 relative of P's largest entry
    np.testing.assert_allclose(P2, P, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(K2, np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A), rtol=1e-10)


def test_the_dare_solution_is_a_fixed_point_of_gain():
    K, P = law().gain(np.array(HOVER_LQR.P), HOVER_PLANT.A, HOVER_PLANT.B)
    scale = np.abs(HOVER_LQR.P).max()  # ~2.3e3
    # P is the DARE solution to round-off (residual ~1e-12 relative); three steps keep it
    np.testing.assert_allclose(P, HOVER_LQR.P, rtol=0, atol=1e-10 * scale)
    Kc, _, _ = control.dlqr(HOVER_PLANT.A, HOVER_PLANT.B, Q, R)
    np.testing.assert_allclose(K, Kc, rtol=0, atol=1e-9 * np.abs(Kc).max())


# ---------------------------------------------------------------------- the law
def test_first_command_at_hover_equals_the_hover_lqr():
    sched = law()
    sf = StateFeedback(HOVER_LQR.K, x_eq=X_HOVER, u_eq=U_HOVER)
    rng = np.random.default_rng(4)
    r = np.concatenate([X_HOVER, U_HOVER])
    for _ in range(5):
        x = X_HOVER + rng.normal(scale=0.1, size=12)
        u, P = sched.step(sched.init(), x, r)
        u_sf, _ = sf.step(sf.init(), x, np.zeros(0))
        # P0 is the fixed point, so K is the hover LQR gain to round-off (~1e-14)
        np.testing.assert_allclose(u, u_sf, rtol=1e-9, atol=0)
        scale = np.abs(HOVER_LQR.P).max()
        # three Riccati steps from the fixed point: round-off of ~1e3-sized entries
        np.testing.assert_allclose(P, HOVER_LQR.P, rtol=0, atol=1e-10 * scale)


@pytest.mark.parametrize(
    ("x_ref", "u_ref", "P0"),
    [(X_HOVER, U_HOVER, Q), (X_TILT, U_TILT, HOVER_LQR.P)],
    ids=["hover-from-Q", "tilt-from-hover-P"],
)
def test_constant_reference_converges_to_the_points_lqr(x_ref, u_ref, P0):
    sched = law(P0=P0)
    A, B = sched.discrete_model(x_ref, u_ref)
    want = lqr(StateSpace(A, B, dt=DT), Q, R)
    Kc, Pc, _ = control.dlqr(A, B, Q, R)
    r = np.concatenate([x_ref, u_ref])
    x = x_ref + 0.05 * np.sin(np.arange(1.0, 13.0))
    P = sched.init()
    for _ in range(100):
        u, P = sched.step(P, x, r)
    # the closed loop's spectral radius is ~0.94, so the Riccati recursion contracts like
    # 0.94^2 per Riccati step: 100 samples of 3 steps leave 1e-16 of the initial error;
    # what remains is the solvers' round-off (measured 1.3e-14 relative); 1e-10 relative
    # bounds it with margin
    scale = np.abs(want.P).max()
    np.testing.assert_allclose(P, want.P, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(P, Pc, rtol=0, atol=1e-10 * scale)
    dev = Kc @ (x - x_ref)
    # the command is u_ref - K_dlqr (x - x_ref) to the same relative accuracy
    np.testing.assert_allclose(u, u_ref - dev, rtol=0, atol=1e-10 * np.abs(dev).max())


def test_saturation_clips_the_command():
    lo, hi = np.array([0.0, -0.3, -0.3, -0.1]), np.array([9.81, 0.3, 0.3, 0.1])
    free, limited = law(), law(u_min=lo, u_max=hi)
    r = np.concatenate([X_HOVER, U_HOVER])
    rng = np.random.default_rng(5)
    x = X_HOVER + rng.normal(scale=2.0, size=(20, 12))
    P = np.broadcast_to(HOVER_LQR.P, (20, 12, 12))
    u_free, P_free = free.step(P, x, r)
    u_lim, P_lim = limited.step(P, x, r)
    # clipping is the only extra operation: bit-identical to np.clip of the free command
    np.testing.assert_array_equal(u_lim, np.clip(u_free, lo, hi))
    np.testing.assert_array_equal(P_lim, P_free)  # limits do not touch the Riccati state
    assert np.any(u_free < lo) and np.any(u_free > hi)  # both limits were active
    # a scalar limit applies to every channel
    np.testing.assert_array_equal(law(u_max=1.0).step(P, x, r)[0], np.minimum(u_free, 1.0))


def test_batch_equals_single_calls():
    sched = law()
    rng = np.random.default_rng(6)
    N = 4
    x = X_TILT + rng.normal(scale=0.1, size=(N, 12))
    r = np.concatenate([X_TILT, U_TILT]) + rng.normal(scale=0.05, size=(N, 16))
    P = np.stack([HOVER_LQR.P * (1.0 + 0.1 * k) for k in range(N)])
    u, P_next = sched.step(P, x, r)
    assert u.shape == (N, 4) and P_next.shape == (N, 12, 12)
    for k in range(N):
        u_k, P_k = sched.step(P[k], x[k], r[k])
        # the batch runs the single-sample code row by row: bit-identical
        np.testing.assert_array_equal(u[k], u_k)
        np.testing.assert_array_equal(P_next[k], P_k)
    # one reference and one P for the whole batch are broadcast
    u_b, _ = sched.step(HOVER_LQR.P, x, r[0])
    for k in range(N):
        np.testing.assert_array_equal(u_b[k], sched.step(HOVER_LQR.P, x[k], r[0])[0])


def test_sizes_names_and_init():
    sched = law()
    assert (sched.nin, sched.nref, sched.nout) == (12, 16, 4)
    assert sched.states == tuple(f"x{i}" for i in range(12))
    named = law(states=MODEL.states, inputs=MODEL.inputs)
    assert named.states == MODEL.states and named.inputs == MODEL.inputs
    P = sched.init()
    P[0, 0] += 1.0  # init returns a copy: the law's P0 is untouched
    assert sched.init()[0, 0] == HOVER_LQR.P[0, 0]
    # P0 is symmetrized (the DARE solution is symmetric to round-off, so nothing changes
    # beyond 1e-12 relative)
    np.testing.assert_allclose(sched.P0, HOVER_LQR.P, rtol=1e-12, atol=0)


# ---------------------------------------------------------------------- errors
def test_bad_weights_are_refused():
    Qn = np.array(Q)
    Qn[3, 3] = -1.0
    with pytest.raises(InvalidWeightError):
        ScheduledStateFeedback(MODEL, DT, Qn, R, HOVER_LQR.P)
    Qa = np.array(Q)
    Qa[0, 1] = 1.0  # not symmetric
    with pytest.raises(InvalidWeightError):
        ScheduledStateFeedback(MODEL, DT, Qa, R, HOVER_LQR.P)
    with pytest.raises(DimensionError):
        ScheduledStateFeedback(MODEL, DT, np.eye(11), R, HOVER_LQR.P)
    Qnan = np.array(Q)
    Qnan[2, 2] = np.nan
    with pytest.raises(NonFiniteError):
        ScheduledStateFeedback(MODEL, DT, Qnan, R, HOVER_LQR.P)
    for Rbad in (np.zeros((4, 4)), np.diag([1.0, 1.0, 0.0, 1.0]), -np.eye(4)):
        with pytest.raises(InvalidWeightError):
            ScheduledStateFeedback(MODEL, DT, Q, Rbad, HOVER_LQR.P)
    with pytest.raises(DimensionError):
        ScheduledStateFeedback(MODEL, DT, Q, np.eye(3), HOVER_LQR.P)
    with pytest.raises(DimensionError):
        ScheduledStateFeedback(MODEL, DT, Q, R, np.eye(4))


@pytest.mark.parametrize("dt", [0.0, -0.02, np.nan, np.inf])
def test_bad_dt_is_refused(dt):
    with pytest.raises(ParameterError):
        ScheduledStateFeedback(MODEL, dt, Q, R, HOVER_LQR.P)


@pytest.mark.parametrize("iterations", [0, -1, 1.5, True, False, np.True_, None, float("nan")])
def test_bad_iterations_are_refused(iterations):
    with pytest.raises(ParameterError):
        law(iterations=iterations)


def test_bad_limits_are_refused():
    with pytest.raises(DimensionError):
        law(u_min=1.0, u_max=0.0)
    with pytest.raises(DimensionError):
        law(u_min=np.zeros(3))


def test_wrong_sizes_of_x_and_r_are_refused():
    sched = law()
    r = np.concatenate([X_HOVER, U_HOVER])
    with pytest.raises(DimensionError):
        sched.step(sched.init(), X_HOVER[:11], r)
    with pytest.raises(DimensionError):
        sched.step(sched.init(), X_HOVER, r[:12])
    with pytest.raises(DimensionError):
        sched.step(sched.init(), np.zeros((3, 13)), r)
    with pytest.raises(DimensionError):
        sched.step(sched.init(), np.zeros((3, 12)), np.zeros((3, 15)))
