"""Observer, SteadyStateKalman and KalmanFilter runtime laws.

Gains come from scipy (place_poles, solve_discrete_are) so these tests do not depend on
rotorlab.design.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import scipy.linalg as sl
from scipy.signal import place_poles
from scipy.stats import chi2

from rotorlab.errors import DimensionError, DomainError, InvalidOptionError, InvalidWeightError
from rotorlab.laws import (
    Estimator,
    EstimatorState,
    KalmanFilter,
    KalmanState,
    Observer,
    SteadyStateKalman,
)
from rotorlab.linear import StateSpace

# reference 000 ("Steady-state Kalman Filter" example), with a D term and a second input
A = np.array([[0.5, -0.9, -0.1], [0.9, 0.5, 0.1], [0.1, 0.0, 1.0]])
B = np.array([[1.0, 0.0], [0.0, 0.5], [0.0, 0.2]])
C = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, -0.5]])
D = np.array([[0.1, 0.0], [0.0, -0.2]])
SYS = StateSpace(A, B, C, D, 0.05)
SYS0 = StateSpace(A, B, C, None, 0.05)


def observer_gain(poles):
    return place_poles(A.T, C.T, poles).gain_matrix.T


def kalman_gains(Qw, Rv, G=None):
    G = np.eye(3) if G is None else G
    P = sl.solve_discrete_are(A.T, C.T, G @ Qw @ G.T, Rv)
    M = P @ C.T @ np.linalg.inv(C @ P @ C.T + Rv)
    return P, A @ M, M


def simulate_plant(x0, us):
    xs, ys = [x0], []
    for u in us:
        ys.append(C @ xs[-1] + D @ u)
        xs.append(A @ xs[-1] + B @ u)
    return np.array(xs), np.array(ys)


def test_predictor_error_follows_A_minus_LC_exactly():
    L = observer_gain([0.1, 0.2, 0.3])
    obs = Observer(SYS, L)
    assert isinstance(obs, Estimator) and obs.M is None
    rng = np.random.default_rng(2)
    us = rng.normal(size=(25, 2))
    xs, ys = simulate_plant(np.array([1.0, -2.0, 0.5]), us)
    s = obs.init()
    e = xs[0] - s.x
    for k in range(25):
        np.testing.assert_array_equal(obs.estimate(s, ys[k]), s.x)  # predictor: x̂[k|k-1]
        xhat, s1 = obs.step(s, ys[k], us[k])
        np.testing.assert_array_equal(xhat, s.x)
        np.testing.assert_array_equal(obs.predict(s, ys[k], us[k]).x, s1.x)  # step = both halves
        s = s1
        e = (A - L @ C) @ e
        # the same linear map applied in a different order: round-off relative to |x| ~ 3
        np.testing.assert_allclose(xs[k + 1] - s.x, e, atol=1e-12)
    np.testing.assert_allclose(np.sort(np.abs(np.linalg.eigvals(A - obs.L @ C))), [0.1, 0.2, 0.3])


def test_current_form_error_follows_A_minus_MCA():
    # current form with filter gain M: e[k|k] = (A - M C A) e[k-1|k-1]; D = 0 so estimate works
    M = np.linalg.solve(A, observer_gain([0.1, 0.2, 0.3]))
    obs = Observer(SYS0, M, form="current")
    np.testing.assert_allclose(obs.L, A @ M)
    rng = np.random.default_rng(3)
    us = rng.normal(size=(20, 2))
    x = np.array([1.0, -2.0, 0.5])
    s = obs.init()
    e = None
    for k in range(20):
        y = C @ x
        xhat = obs.estimate(s, y)
        xhat2, s = obs.step(s, y, us[k])
        np.testing.assert_allclose(xhat, xhat2, rtol=0, atol=1e-15)  # same formula, D = 0
        if e is not None:
            e = (A - M @ C @ A) @ e
            np.testing.assert_allclose(x - xhat, e, atol=1e-12)  # round-off, |x| ~ 3
        else:
            e = x - xhat
        x = A @ x + B @ us[k]
    assert np.linalg.norm(e) < 1e-6  # eigenvalues 0.1..0.3 over 19 steps: 0.3^19 ~ 1e-10


def test_current_form_with_feedthrough_needs_u():
    M = np.linalg.solve(A, observer_gain([0.1, 0.2, 0.3]))
    obs = Observer(SYS, M, form="current")
    assert obs.estimate_needs_u
    s = obs.init()
    with pytest.raises(DomainError, match="algebraic"):
        obs.estimate(s, np.zeros(2))
    x = np.array([0.3, 0.1, -0.2])
    u = np.array([0.5, -1.0])
    xhat, _ = obs.step(obs.init(x), C @ x + D @ u, u)
    np.testing.assert_allclose(xhat, x, atol=1e-15)  # exact prior: innovation 0


def test_estimator_batch_matches_single():
    L = observer_gain([0.1, 0.2, 0.3])
    obs = Observer(SYS, L)
    rng = np.random.default_rng(4)
    X, Y, U = rng.normal(size=(5, 3)), rng.normal(size=(5, 2)), rng.normal(size=(5, 2))
    _, S = obs.step(EstimatorState(X), Y, U)
    for i in range(5):
        _, s = obs.step(EstimatorState(X[i]), Y[i], U[i])
        np.testing.assert_allclose(S.x[i], s.x, rtol=0, atol=1e-15)  # same operations
    with pytest.raises(DimensionError):
        obs.init(np.zeros(4))


def test_estimators_reject_continuous_and_bad_gains():
    sys_c = StateSpace(A, B, C, D)
    with pytest.raises(DomainError, match="discretize"):
        Observer(sys_c, np.zeros((3, 2)))
    with pytest.raises(DomainError, match="discretize"):
        SteadyStateKalman(sys_c, np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(DomainError, match="discretize"):
        KalmanFilter(sys_c, np.eye(3), np.eye(2), np.eye(3))
    with pytest.raises(DimensionError):
        Observer(SYS, np.zeros((2, 3)))
    with pytest.raises(InvalidOptionError):
        Observer(SYS, np.zeros((3, 2)), form="filter")
    with pytest.raises(InvalidOptionError, match="M"):
        SteadyStateKalman(SYS, np.zeros((3, 2)))


def test_steady_state_kalman_forms_and_from_design():
    P, L, M = kalman_gains(10 * np.eye(3), 0.01 * np.eye(2))
    design = SimpleNamespace(L=L, M=M, P=P)
    cur = SteadyStateKalman.from_design(SYS, design)
    pre = SteadyStateKalman.from_design(SYS, design, form="predictor")
    obs = Observer(SYS, L)
    rng = np.random.default_rng(5)
    x, y, u = rng.normal(size=3), rng.normal(size=2), rng.normal(size=2)
    s = EstimatorState(x)
    xc, sc = cur.step(s, y, u)
    xp, sp = pre.step(s, y, u)
    _, so = obs.step(s, y, u)
    np.testing.assert_allclose(xc, x + M @ (y - C @ x - D @ u), rtol=1e-13, atol=1e-14)
    np.testing.assert_array_equal(xp, x)
    np.testing.assert_array_equal(sc.x, sp.x)  # both forms run the same recursion
    np.testing.assert_array_equal(sc.x, so.x)  # and it is the observer with gain L
    # with uncorrelated noise x̂[k+1|k] = A x̂[k|k] + B u: round-off of two routes
    np.testing.assert_allclose(sc.x, A @ xc + B @ u, rtol=1e-12, atol=1e-13)


def test_kalman_covariance_converges_to_dare():
    Qw, Rv = np.diag([0.5, 0.2]), np.diag([0.01, 0.04])
    G = np.array([[1.0, 0.0], [0.0, 1.0], [0.5, 0.5]])
    P, _, M = kalman_gains(Qw, Rv, G)
    kf = KalmanFilter(SYS, Qw, Rv, 100.0 * np.eye(3), G=G)
    s = kf.init()
    for _ in range(200):
        _, s = kf.step(s, np.zeros(2), np.zeros(2))
    # Riccati recursion contracts like |eig(A - L C)|^2 per step; 200 steps reach round-off
    np.testing.assert_allclose(s.P, P, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(kf._gain(s.P), M, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(s.P, s.P.T, rtol=0, atol=1e-14)  # Joseph form keeps symmetry


def test_joseph_form_equals_002_short_form():
    # 002 eq. 3.4 (corrected): P[k|k] = P - P C^T (C P C^T + R)^-1 C P for the optimal gain
    rng = np.random.default_rng(6)
    X = rng.normal(size=(3, 3))
    P = X @ X.T + np.eye(3)
    Rv = np.diag([0.3, 0.1])
    kf = KalmanFilter(SYS, np.eye(3), Rv, P)
    short = P - P @ C.T @ np.linalg.solve(C @ P @ C.T + Rv, C @ P)
    # two algebraically equal expressions; round-off relative to |P| ~ 10
    np.testing.assert_allclose(kf.covariance(kf.init()), short, rtol=1e-12, atol=1e-12)
    # time update 002 eq. 3.5: P[k+1|k] = A P[k|k] A^T + Q
    _, s = kf.step(kf.init(), np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(s.P, A @ short @ A.T + np.eye(3), rtol=1e-12, atol=1e-12)


def test_kalman_nees_is_chi_square_consistent():
    # N independent runs in one batch; at a given k, sum_i e_i^T P[k|k]^-1 e_i ~ chi2(N n)
    rng = np.random.default_rng(7)
    N, n, T = 400, 3, 60
    Qw, Rv = 0.05 * np.eye(3), np.diag([0.02, 0.05])
    P0 = np.eye(3)
    kf = KalmanFilter(SYS, Qw, Rv, P0)
    x = rng.multivariate_normal(np.zeros(3), P0, size=N)
    s = kf.init(np.zeros((N, 3)))
    wq, vr = np.linalg.cholesky(Qw), np.linalg.cholesky(Rv)
    checks = (1, 10, 30, 59)
    # two-sided bounds with probability 0.999 each; 4 checks: false alarm <= 0.4 %
    lo, hi = chi2.ppf([0.0005, 0.9995], N * n)
    for k in range(T):
        u = np.column_stack([np.sin(0.1 * k) * np.ones(N), np.zeros(N)])
        y = x @ C.T + u @ D.T + rng.normal(size=(N, 2)) @ vr.T
        Pkk = kf.covariance(s)
        xhat, s = kf.step(s, y, u)
        if k in checks:
            e = x - xhat
            nees = np.einsum("ni,nij,nj->", e, np.linalg.inv(Pkk), e)
            assert lo < nees < hi, (k, nees, lo, hi)
        x = x @ A.T + u @ B.T + rng.normal(size=(N, 3)) @ wq.T
    assert isinstance(s, KalmanState) and s.P.shape == (N, 3, 3)


def test_kalman_filter_validation():
    with pytest.raises(InvalidWeightError, match="symmetric"):
        KalmanFilter(SYS, [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]], np.eye(2), np.eye(3))
    with pytest.raises(InvalidWeightError, match="definite"):
        KalmanFilter(SYS, np.eye(3), np.zeros((2, 2)), np.eye(3))
    with pytest.raises(InvalidWeightError, match="semidefinite"):
        KalmanFilter(SYS, -np.eye(3), np.eye(2), np.eye(3))
    with pytest.raises(DimensionError):
        KalmanFilter(SYS, np.eye(3), np.eye(3), np.eye(3))
    kf = KalmanFilter(SYS, np.eye(3), np.eye(2), np.eye(3))
    assert kf.estimate_needs_u
    with pytest.raises(DomainError, match="algebraic"):
        kf.estimate(kf.init(), np.zeros(2))
    with pytest.raises(DimensionError):
        kf.init(np.zeros(3), np.eye(2))


def test_affine_form_reproduces_estimate_and_predict():
    from rotorlab.design import kalman
    from rotorlab.laws import SteadyStateKalman
    from rotorlab.linear import StateSpace

    rng = np.random.default_rng(9)
    A = np.array([[1.0, 0.1, 0.0], [0.0, 1.0, 0.1], [0.0, 0.0, 0.9]])
    sys = StateSpace(A, rng.normal(size=(3, 2)), rng.normal(size=(2, 3)), np.zeros((2, 2)), dt=0.1)
    d = kalman(sys, 0.01 * np.eye(3), 0.1 * np.eye(2))
    for form in ("predictor", "current"):
        est = SteadyStateKalman(sys, d.L, M=d.M, form=form)
        f = est.affine_form()
        s = est.init(rng.normal(size=3))
        y, u = rng.normal(size=2), rng.normal(size=2)
        xhat = s.x @ f.IMCT + y @ f.MT - u @ f.MDT if f.current else s.x
        np.testing.assert_allclose(est.estimate(s, y), xhat, rtol=0, atol=1e-14)  # round-off
        pred = s.x @ f.FT + u @ f.GT + y @ f.LT
        np.testing.assert_allclose(est.predict(s, y, u).x, pred, rtol=0, atol=1e-14)
        assert f.current == (form == "current")
