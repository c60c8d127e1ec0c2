"""StateFeedback and IntegralStateFeedback (LQI) runtime laws.

Gains come from scipy's DARE solver so these tests do not depend on rotorlab.design.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sl

from rotorlab.errors import DimensionError, DomainError, InvalidOptionError
from rotorlab.laws import Controller, IntegralState, IntegralStateFeedback, StateFeedback
from rotorlab.linear import StateSpace, with_integral_action

# reference 000 ("Reference tracking"): the 2-state example
A = np.array([[1.0, 1.0], [0.0, 0.5]])
B = np.array([[0.0], [1.0]])
C = np.array([[1.0, 0.1]])
D = np.array([[0.1]])


def dlqr(A, B, Q, R):
    P = sl.solve_discrete_are(A, B, Q, R)
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def test_state_feedback_formula_on_a_batch():
    rng = np.random.default_rng(0)
    K = rng.normal(size=(2, 3))
    x_eq, u_eq = rng.normal(size=3), rng.normal(size=2)
    Nx, Nu = rng.normal(size=(3, 1)), rng.normal(size=(2, 1))
    law = StateFeedback(K, x_eq, u_eq, Nx, Nu)
    x = rng.normal(size=(4, 5, 3))
    r = rng.normal(size=(4, 5, 1))
    u, s = law.step(law.init(), x, r)
    want = u_eq + r @ Nu.T - (x - x_eq - r @ Nx.T) @ K.T
    # a few float operations reordered: round-off only
    np.testing.assert_allclose(u, want, rtol=1e-13, atol=1e-13)
    assert u.shape == (4, 5, 2) and s == ()
    assert isinstance(law, Controller)
    assert (law.nin, law.nref, law.nout) == (3, 1, 2)
    with pytest.raises(ValueError):
        law.K[0, 0] = 1.0  # matrices are read-only


def test_state_feedback_saturation_and_regulator():
    law = StateFeedback([[1.0, 2.0]], u_min=-0.5, u_max=0.25)
    assert law.nref == 0
    u, _ = law.step((), np.array([[1.0, 0.0], [-3.0, 0.0], [0.1, 0.0]]), np.zeros((3, 0)))
    np.testing.assert_array_equal(u[:, 0], [-0.5, 0.25, -0.1])


def test_state_feedback_bad_shapes():
    with pytest.raises(DimensionError):
        StateFeedback(np.ones((1, 2)), x_eq=np.ones(3))
    with pytest.raises(DimensionError):
        StateFeedback(np.ones((1, 2)), Nx=np.ones((3, 1)))
    with pytest.raises(DimensionError):
        StateFeedback(np.ones((1, 2)), u_min=1.0, u_max=0.0)


def test_reference_gain_F_as_Nu_gives_unit_static_gain():
    # 000 "Reference tracking": u = F r - K x, F = ((C - D K) E + D)^+ with E = -(A-BK-I)^-1 B
    K = dlqr(A, B, np.eye(2), 2.0 * np.eye(1))
    E = -np.linalg.solve(A - B @ K - np.eye(2), B)
    F = np.linalg.pinv((C - D @ K) @ E + D)
    law = StateFeedback(K, Nu=F)
    x = np.zeros(2)
    for _ in range(200):
        u, _ = law.step((), x, np.array([0.7]))
        y = C @ x + D @ u
        x = A @ x + B @ u
    # closed-loop spectral radius ~0.5: 200 steps leave ~1e-60, round-off dominates
    np.testing.assert_allclose(y, [0.7], rtol=1e-12)


def _lqi_gains(sys, Q, R):
    aug = with_integral_action(sys)
    Ba = aug.B[:, : sys.ninputs]
    K = dlqr(aug.A, Ba, Q, R)
    return aug, K[:, : sys.nstates], K[:, sys.nstates :]


def test_lqi_unsaturated_equals_augmented_closed_loop():
    sys = StateSpace(A, B, C, D, 0.1)
    aug, Kx, Kz = _lqi_gains(sys, np.eye(3), np.eye(1))
    law = IntegralStateFeedback.from_system(sys, Kx, Kz)
    Acl = aug.A - aug.B[:, :1] @ np.hstack([Kx, Kz])
    Br = aug.B[:, 1:]
    xa = np.array([0.3, -0.2, 0.1])
    s = law.init(xa[2:])
    x = xa[:2].copy()
    r = np.array([0.4])
    for _ in range(30):
        u, s = law.step(s, x, r)
        x = A @ x + B @ u
        xa = Acl @ xa + Br @ r
    # same linear recursion evaluated in a different order: round-off growth over 30 steps
    np.testing.assert_allclose(np.r_[x, s.z], xa, rtol=1e-11, atol=1e-12)
    assert isinstance(s, IntegralState)
    assert law.references == ("y0_ref",)


def test_lqi_batch_matches_loop():
    sys = StateSpace(A, B, C, D, 0.1)
    _, Kx, Kz = _lqi_gains(sys, np.eye(3), np.eye(1))
    law = IntegralStateFeedback.from_system(
        sys, Kx, Kz, u_min=-0.2, u_max=0.2, anti_windup="clamping"
    )
    rng = np.random.default_rng(1)
    X = rng.normal(size=(6, 2))
    Z = rng.normal(size=(6, 1))
    Rr = rng.normal(size=(6, 1))
    U, S = law.step(IntegralState(Z), X, Rr)
    for i in range(6):
        u, s = law.step(IntegralState(Z[i]), X[i], Rr[i])
        np.testing.assert_array_equal(U[i], u)  # identical float operations per row
        np.testing.assert_array_equal(S.z[i], s.z)


def _windup_run(anti_windup, limit):
    # 000's A, B with C = [1, 0]: a stable pole at 0.5 and an integrator in the plant
    sys = StateSpace(A, B, [[1.0, 0.0]], None, 1.0)
    _, Kx, Kz = _lqi_gains(sys, np.diag([1.0, 1.0, 0.5]), np.eye(1))
    lim = None if limit is None else (-limit, limit)
    law = IntegralStateFeedback.from_system(
        sys,
        Kx,
        Kz,
        u_min=None if lim is None else lim[0],
        u_max=None if lim is None else lim[1],
        anti_windup=anti_windup,
    )
    s, x, ys = law.init(), np.zeros(2), []
    for _ in range(150):
        u, s = law.step(s, x, np.array([1.0]))
        if limit is not None:
            assert abs(u[0]) <= limit
        x = A @ x + B @ u
        ys.append(x[0])
    y = np.array(ys)
    overshoot = y.max() - 1.0
    settle = int(np.max(np.nonzero(np.abs(y - 1.0) > 0.02)[0])) + 1  # 2 % band
    return overshoot, settle, y[-1]


def test_anti_windup_reduces_overshoot_and_recovery_time():
    ov_lin, _, _ = _windup_run("none", None)
    ov_none, t_none, y_none = _windup_run("none", 0.05)
    ov_cl, t_cl, y_cl = _windup_run("clamping", 0.05)
    ov_bc, t_bc, y_bc = _windup_run("back-calculation", 0.05)
    assert ov_lin < 0.01  # the linear design barely overshoots (0.12 %)
    assert ov_none > 0.5  # the wound-up integrator overshoots by 64 % with |u| <= 0.05
    assert ov_cl < 0.01 and ov_bc < 0.01  # both schemes keep it below 0.03 %
    assert t_cl < t_none and t_bc < t_none  # 19 and 14 samples against 40
    for yk in (y_none, y_cl, y_bc):
        assert abs(yk - 1.0) < 1e-9  # all three are offset-free in the end (150 steps)


def test_clamping_freezes_only_the_integrator_that_pushes():
    # u = -Kz z with Kz = [[-1, 0], [0, -1]] (z1 drives u1, z2 drives u2), u in [-1, 1]
    law = IntegralStateFeedback(
        np.zeros((2, 2)), -np.eye(2), np.eye(2), u_min=-1.0, u_max=1.0, anti_windup="clamping"
    )
    z = np.array([2.0, 0.5])  # u1 = 2 saturated high, u2 = 0.5 free
    u, s = law.step(IntegralState(z), np.zeros(2), np.array([1.0, 1.0]))
    np.testing.assert_array_equal(u, [1.0, 0.5])
    np.testing.assert_array_equal(s.z, [2.0, 1.5])  # z1 frozen, z2 integrates
    # error of the other sign drives u1 out of saturation: integrate
    u, s = law.step(IntegralState(z), np.zeros(2), np.array([-1.0, -1.0]))
    np.testing.assert_array_equal(s.z, [1.0, -0.5])


def test_back_calculation_formula():
    Kb = np.array([[0.5]])
    law = IntegralStateFeedback(
        [[0.0]], [[-1.0]], [[1.0]], u_max=1.0, anti_windup="back-calculation", Kb=Kb
    )
    u, s = law.step(IntegralState(np.array([3.0])), np.array([0.0]), np.array([0.25]))
    # z+ = z + (r - y) + Kb (u - u_unsat) = 3 + 0.25 + 0.5 (1 - 3), exact in binary
    np.testing.assert_array_equal(u, [1.0])
    np.testing.assert_array_equal(s.z, [2.25])
    law2 = IntegralStateFeedback(
        [[0.0]], [[-2.0]], [[1.0]], u_max=1.0, anti_windup="back-calculation"
    )
    np.testing.assert_allclose(law2.Kb, [[0.5]])  # default -pinv(Kz), exact to round-off


def test_lqi_errors():
    sys_c = StateSpace(A, B, C, D)
    with pytest.raises(DomainError, match="discretize"):
        IntegralStateFeedback.from_system(sys_c, [[1.0, 1.0]], [[1.0]])
    with pytest.raises(InvalidOptionError):
        IntegralStateFeedback([[1.0]], [[1.0]], [[1.0]], anti_windup="clamp")
    with pytest.raises(InvalidOptionError, match="u_min"):
        IntegralStateFeedback([[1.0]], [[1.0]], [[1.0]], anti_windup="clamping")
    with pytest.raises(DimensionError):
        IntegralStateFeedback([[1.0, 2.0]], [[1.0]], [[1.0]])
    law = IntegralStateFeedback([[1.0]], [[1.0]], [[1.0]])
    with pytest.raises(DimensionError):
        law.init(np.zeros(2))
    with pytest.raises(DomainError, match="measured_index"):
        law.step_measured(law.init(), np.zeros(1), np.zeros(1), np.zeros(1))
    with pytest.raises(DimensionError, match="measured_index"):
        IntegralStateFeedback([[1.0]], [[1.0]], [[1.0]], measured_index=[0, 1])


def test_step_measured_integrates_the_given_outputs():
    sys = StateSpace(A, B, np.vstack([C, [[0.0, 1.0]]]), np.vstack([D, [[0.0]]]), 0.1)
    law = IntegralStateFeedback.from_system(sys, [[0.5, 0.2]], [[-0.3]], ["y1"])
    assert law.measured_index == (1,)
    x, z, r, y = np.array([0.4, -0.1]), np.array([0.2]), np.array([1.0]), np.array([7.0, 0.3])
    u, s = law.step_measured(IntegralState(z), x, r, y)
    u_plain, _ = law.step(IntegralState(z), x, r)
    np.testing.assert_allclose(u, u_plain, rtol=1e-15)  # same command formula
    np.testing.assert_allclose(s.z, z + r - y[1], rtol=1e-15)  # z+ = z + r - y_measured


def test_lqi_formula_with_operating_point_and_feedthrough():
    rng = np.random.default_rng(13)
    Kx, Kz = rng.normal(size=(2, 3)), rng.normal(size=(2, 2))
    Cs, Ds = rng.normal(size=(2, 3)), rng.normal(size=(2, 2))
    x_eq, u_eq, y_eq = rng.normal(size=3), rng.normal(size=2), rng.normal(size=2)
    law = IntegralStateFeedback(Kx, Kz, Cs, Ds, x_eq=x_eq, u_eq=u_eq, y_eq=y_eq)
    x, z, r = rng.normal(size=(4, 3)), rng.normal(size=(4, 2)), rng.normal(size=(4, 2))
    u, s = law.step(IntegralState(z), x, r)
    u_ref = u_eq - (x - x_eq) @ Kx.T - z @ Kz.T
    ys = y_eq + (x - x_eq) @ Cs.T + (u_ref - u_eq) @ Ds.T
    # the same affine maps, regrouped: round-off of O(1) numbers
    np.testing.assert_allclose(u, u_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(s.z, z + r - ys, rtol=1e-12, atol=1e-12)
    # default y_eq = C_s x_eq + D_s u_eq makes y_s = C_s x + D_s u
    law0 = IntegralStateFeedback(Kx, Kz, Cs, Ds, x_eq=x_eq, u_eq=u_eq)
    u0, s0 = law0.step(IntegralState(z), x, r)
    np.testing.assert_allclose(s0.z, z + r - x @ Cs.T - u0 @ Ds.T, rtol=1e-12, atol=1e-12)


def test_affine_form_reproduces_the_step():
    # the public arrays the compiled simulator and code generators read
    rng = np.random.default_rng(5)
    K, Nx, Nu = rng.normal(size=(2, 4)), rng.normal(size=(4, 3)), rng.normal(size=(2, 3))
    law = StateFeedback(
        K, x_eq=rng.normal(size=4), u_eq=[1.0, -1.0], Nx=Nx, Nu=Nu, u_min=-0.5, u_max=0.5
    )
    f = law.affine_form()
    x, r = rng.normal(size=(20, 4)), rng.normal(size=(20, 3))
    u = np.clip(f.c0 + x @ f.KT + r @ f.RT, f.lo, f.hi)
    np.testing.assert_allclose(law.step((), x, r)[0], u, rtol=0, atol=1e-14)  # same products
    assert f.saturating and not f.KT.flags.writeable
