"""ExtendedKalmanFilter and UnscentedKalmanFilter: runtime estimators on a model's f and h.

Independent checks: on a linear model both equal the linear KalmanFilter of the closed-form
RK4 discrete map (to round-off); near trim on the four rigs they agree with
SteadyStateKalman designed by rotorlab.design.kalman on linearize + discretize (to second
order in the deviation); NEES of seeded Monte Carlo runs on the 004 quadrotor lies in its
chi-square band; on large pendulum swings both beat the linear filter by far.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.stats import chi2

import rotorlab
from rotorlab.design import kalman
from rotorlab.errors import (
    DimensionError,
    DomainError,
    InvalidNamesError,
    InvalidOptionError,
    InvalidWeightError,
    ParameterError,
)
from rotorlab.laws import (
    Estimator,
    KalmanFilter,
    KalmanState,
    OutputFeedback,
    StateFeedback,
    SteadyStateKalman,
)
from rotorlab.laws.ekf import ExtendedKalmanFilter
from rotorlab.laws.ukf import UnscentedKalmanFilter
from rotorlab.linear import StateSpace, discretize
from rotorlab.modeling import linearize, operating_point, trim
from rotorlab.models import (
    EagleQuadcopter,
    Helicopter3DOF,
    Quadrotor6DOF,
    WheelPendulum,
)
from rotorlab.models.base import Model, Params
from rotorlab.sim.integrators import RK4, Euler

FILTERS = (ExtendedKalmanFilter, UnscentedKalmanFilter)

# 004's sensor noise (quad_course.toml [kalman], 004 sect. 2.3.1), read without importing
# the scenario package
_COURSE = Path(rotorlab.__file__).parent / "scenarios" / "data" / "quad_course.toml"
KALMAN_004 = tomllib.loads(_COURSE.read_text())["kalman"]


# ---------------------------------------------------------------------- a linear model
A_C = np.array([[0.0, 1.0, 0.0], [-2.0, -0.5, 0.3], [0.1, 0.0, -1.0]])
B_C = np.array([[0.0, 0.0], [1.0, 0.2], [0.0, 0.5]])
C_C = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.0]])


class LinearModel(Model):
    """x' = A x + B u, y = C x + D u written as a rotorlab model (complex-safe)."""

    states: ClassVar[tuple[str, ...]] = ("x1", "x2", "x3")
    inputs: ClassVar[tuple[str, ...]] = ("u1", "u2")
    outputs: ClassVar[tuple[str, ...]] = ("y1", "y2")
    params_type: ClassVar[type[Params]] = Params

    def __init__(self, D: np.ndarray | None = None) -> None:
        super().__init__()
        self.D = np.zeros((2, 2)) if D is None else np.asarray(D, dtype=float)

    def f(self, x, u, d=None, p=None):
        return np.asarray(x) @ A_C.T + np.asarray(u) @ B_C.T

    def h(self, x, u, p=None):
        return np.asarray(x) @ C_C.T + np.asarray(u) @ self.D.T


def rk4_map(A, B, T, substeps):
    """Closed form of ``substeps`` RK4 steps of x' = A x + B u over T, u held."""
    n = A.shape[0]
    h = T / substeps
    Z = A * h
    Z2 = Z @ Z
    Z3 = Z2 @ Z
    Phi = np.eye(n) + Z + Z2 / 2 + Z3 / 6 + Z3 @ Z / 24
    Gam = h * (np.eye(n) + Z / 2 + Z2 / 6 + Z3 / 24) @ B
    Ad, Bd = np.eye(n), np.zeros_like(B)
    for _ in range(substeps):
        Ad, Bd = Phi @ Ad, Phi @ Bd + Gam
    return Ad, Bd


@pytest.mark.parametrize("with_D", [False, True])
def test_linear_model_equals_kalman_filter_to_round_off(with_D):
    D = np.array([[0.1, 0.0], [0.0, -0.2]]) if with_D else None
    model = LinearModel(D)
    dt, sub = 0.05, 2
    Ad, Bd = rk4_map(A_C, B_C, dt, sub)
    # the RK4 map is not the zero-order hold: the two candidate Jacobians differ (by the
    # RK4 truncation, ~ (|A| dt/2)^5 / 120 per substep: 8.4e-10 measured, 1e6 x round-off),
    # so matching Ad below to 1e-13 shows the EKF uses the Jacobian of its own step
    assert np.abs(Ad - sla.expm(A_C * dt)).max() > 1e-10
    Qw = np.diag([1e-3, 2e-3, 5e-4])
    Rv = np.array([[0.04, 0.01], [0.01, 0.09]])
    P0 = np.diag([1.0, 0.5, 2.0])
    x0 = np.array([0.3, -0.2, 0.1])
    kf = KalmanFilter(StateSpace(Ad, Bd, C_C, model.D, dt), Qw, Rv, P0)
    integ = RK4(dt=dt / sub)
    ekf = ExtendedKalmanFilter(model, dt, Qw, Rv, x0, P0, integrator=integ)
    ukf = UnscentedKalmanFilter(model, dt, Qw, Rv, x0, P0, integrator=integ)
    for f in (ekf, ukf):
        assert f.estimate_needs_u is with_D
    rng = np.random.default_rng(4)
    x = np.array([1.0, -1.0, 0.5])
    sk, se, su = kf.init(x0), ekf.init(), ukf.init()
    for _ in range(40):
        u = rng.normal(size=2)
        y = C_C @ x + model.D @ u + rng.normal(size=2) * 0.2
        xk, sk = kf.step(sk, y, u)
        for f, s in ((ekf, se), (ukf, su)):
            xh, s1 = f.step(s, y, u)
            # the same linear algebra in another order on O(1) numbers, 40 steps: round-off
            # (measured 6.4e-15 on x, 1.7e-15 on P, EKF and UKF); 1e-13 is 15x that
            np.testing.assert_allclose(xh, xk, rtol=0, atol=1e-13)
            np.testing.assert_allclose(s1.x, sk.x, rtol=0, atol=1e-13)
            np.testing.assert_allclose(s1.P, sk.P, rtol=0, atol=1e-13)
            if with_D:
                with pytest.raises(DomainError, match="algebraic loop"):
                    f.estimate(s, y)
            else:
                np.testing.assert_allclose(f.estimate(s, y), xh, rtol=0, atol=1e-14)
        se, su = ekf.step(se, y, u)[1], ukf.step(su, y, u)[1]
        x = Ad @ x + Bd @ u + rng.normal(size=3) * 0.03


def test_ekf_transition_jacobian_is_that_of_the_integrator_step():
    model = Quadrotor6DOF.preset("004")
    x = model.hover_state((0.5, -0.2, 1.0), yaw=0.4)
    x[3:] = [0.5, -0.3, 0.2, 0.3, -0.25, 0.4, 1.0, -0.8, 0.6]  # tilted, turning, moving
    u = model.hover_input() + np.array([0.5, 0.01, -0.02, 0.005])
    ekf = ExtendedKalmanFilter(
        model, 0.02, np.eye(12) * 1e-6, np.eye(6) * 1e-4, x, np.eye(12), integrator=RK4(0.01)
    )
    x1, F = ekf.transition_jacobian(x, u)
    step = RK4(0.01)
    np.testing.assert_allclose(
        x1, step.advance(lambda z: model.f(z, u), x, 0.02).x, rtol=0, atol=1e-15
    )
    h = 1e-6
    Fd = np.empty((12, 12))
    for j in range(12):
        e = np.zeros(12)
        e[j] = h
        xp = step.advance(lambda z: model.f(z, u), x + e, 0.02).x
        xm = step.advance(lambda z: model.f(z, u), x - e, 0.02).x
        Fd[:, j] = (xp - xm) / (2 * h)
    # central differences: truncation ~ h^2 |Φ'''| ~ 1e-12, round-off ~ eps |x| / h ~ 2e-10
    # (measured 1.2e-10 with |F| ~ 1)
    np.testing.assert_allclose(F, Fd, rtol=0, atol=2e-9)


# ---------------------------------------------------------------------- near trim, 4 rigs
def _rig(name):
    """(model, operating point, law period) of one rig near its trim."""
    if name == "quadrotor":  # 004 hover
        q = Quadrotor6DOF.preset("004")
        return q, operating_point(q, q.hover_state((0, 0, 1)), q.hover_input()), 0.02
    if name == "helicopter":  # 001 at rest, level, the voltages that hold it
        h = Helicopter3DOF()
        return h, trim(h, np.zeros(6), [3.0, 3.0], fixed_states=h.states), 0.01
    if name == "pendulum":  # 002 balancing both arms upright (unstable)
        p = WheelPendulum()
        return p, p.equilibrium("up-up"), 0.01
    e = EagleQuadcopter.preset()  # 000 hover, all 17 states (quaternion and rotor speeds)
    return e, operating_point(e, e.hover_state((0, 0, 1)), e.hover_input()), 0.01


@pytest.mark.parametrize("name", ["quadrotor", "helicopter", "pendulum", "eagle"])
def test_near_trim_agrees_with_linear_steady_state_kalman(name):
    model, op, dt = _rig(name)
    n, p = model.nstates, model.noutputs
    assert op.residual < 1e-9
    lin = discretize(linearize(model, op), dt, "zoh")
    delta = 1e-4  # relative size of the deviations from trim
    scale = np.maximum(np.abs(op.x), 1.0)  # per-state scale (e.g. Eagle rotor speeds)
    Qw = np.diag((0.1 * delta * scale) ** 2)
    Rv = (0.1 * delta) ** 2 * np.eye(p)
    kd = kalman(lin, Qw, Rv)
    ss = SteadyStateKalman.from_design(lin, kd)
    # start all at the steady covariance; 4 RK4 substeps make the filters' own
    # discretization error ((|λ| dt / 4)^5 / 120 < 1e-8 at the Eagle's 29 1/s motor pole)
    # negligible next to the second-order terms compared below
    kw = {"integrator": RK4(dt / 4)}
    ekf = ExtendedKalmanFilter(model, dt, Qw, Rv, op.x, kd.P, **kw)
    ukf = UnscentedKalmanFilter(model, dt, Qw, Rv, op.x, kd.P, **kw)
    rng = np.random.default_rng(0)
    x = op.x + delta * scale * rng.normal(size=n)
    y_eq = model.h(op.x, op.u)
    u_scale = np.maximum(np.abs(op.u), 1.0)
    sl, se, su = ss.init(), ekf.init(), ukf.init()
    truth = RK4(dt / 10)
    dev = 0.0
    worst = {"ekf": 0.0, "ukf": 0.0}
    worst_P = {"ekf": 0.0, "ukf": 0.0}
    for k in range(50):
        u = op.u + delta * u_scale * np.sin(2 * np.pi * k * dt * np.arange(1, model.ninputs + 1))
        y = model.h(x, u) + 0.1 * delta * rng.normal(size=p)
        xl, sl = ss.step(sl, y - y_eq, u - op.u)  # deviation coordinates
        dev = max(dev, float(np.max(np.abs(xl / scale))))
        nxt = {}
        for key, f, s in (("ekf", ekf, se), ("ukf", ukf, su)):
            xh, nxt[key] = f.step(s, y, u)
            worst[key] = max(worst[key], float(np.max(np.abs((xh - op.x - xl) / scale))))
            dP = np.max(np.abs(nxt[key].P - kd.P)) / np.max(kd.P)
            worst_P[key] = max(worst_P[key], float(dP))
        se, su = nxt["ekf"], nxt["ukf"]
        x = truth.advance(lambda z, u=u: model.f(z, u), x, dt).x
        x = x + 0.1 * delta * scale * rng.normal(size=n)
    # The linear filter drops the second-order terms of f and h, so (in scaled units)
    # the estimates differ by O(dev^2) and the Jacobians, hence P, by O(dev) relative:
    # tolerance dev^2 and dev. Measured (dev, estimate, P), EKF and UKF alike: quadrotor
    # (7.0e-3, 5.2e-6, 8.4e-4), helicopter (1.2e-4, 5.9e-10, 1.8e-7), pendulum up-up
    # (3.6e-2, 2.7e-8, 7.6e-7), Eagle (4.5e-3, 3.3e-7, 2.9e-5): at least 8x inside.
    for key in ("ekf", "ukf"):
        assert worst[key] <= dev**2, (name, key, worst[key], dev)
        assert worst_P[key] <= dev, (name, key, worst_P[key], dev)


# ---------------------------------------------------------------------- NEES, 004 quadrotor
@pytest.mark.parametrize("cls", FILTERS)
def test_nees_in_chi_square_band_on_quadrotor_004(cls):
    model = Quadrotor6DOF.preset("004")
    dt, runs, steps, n = 0.02, 20, 100, 12
    # 004's sensors: position and Euler angles, white noise of its variances
    Rv = np.diag([KALMAN_004["sigma2_pos"]] * 3 + [KALMAN_004["sigma2_ang"]] * 3)
    Qw = KALMAN_004["sigma2_state"] * np.eye(n)  # per step, on every state (a variance)
    sd0 = np.array([0.05] * 6 + [0.02] * 3 + [0.05] * 3)  # prior std: m, m/s, rad, rad/s
    P0 = np.diag(sd0**2)
    xh0 = model.hover_state((0.0, 0.0, 1.0))
    f = cls(model, dt, Qw, Rv, xh0, P0)
    rng = np.random.default_rng(12)
    x = xh0 + rng.normal(size=(runs, n)) * sd0  # truth drawn from the prior
    Lw, Lv = np.linalg.cholesky(Qw), np.linalg.cholesky(Rv)
    truth = RK4(dt / 4)
    s = f.init(np.broadcast_to(xh0, (runs, n)))  # the runs as one batch
    nees = np.empty((steps, runs))
    u_hover = model.hover_input()
    for k in range(steps):
        t = k * dt
        # thrust and torque excitation: up to 0.3 rad of roll and pitch in 2 s
        u = u_hover + np.array(
            [
                0.3 * np.sin(2 * np.pi * t),
                0.002 * np.sin(2 * np.pi * 0.8 * t),
                0.002 * np.cos(2 * np.pi * 0.6 * t),
                0.0006 * np.sin(2 * np.pi * 0.5 * t),
            ]
        )
        y = model.h(x, u) + rng.normal(size=(runs, 6)) @ Lv.T
        filt = f.correct(s, y, u)
        e = x - filt.x
        nees[k] = np.einsum("ri,ri->r", e, np.linalg.solve(filt.P, e[..., None])[..., 0])
        s = f.predict(s, y, u)
        # process noise injected exactly as the filter models it: w ~ N(0, Qw) per step
        x = truth.advance(lambda z, u=u: model.f(z, u), x, dt).x
        x = x + rng.normal(size=(runs, n)) @ Lw.T
    assert np.max(np.abs(x[:, 6:8])) > 0.1  # the attitude did move
    lo, hi = chi2.ppf([0.025, 0.975], runs * n) / runs  # 95% band of a per-step average
    per_step = nees.mean(axis=1)
    # The average over the steps has at most the variance of one step's average
    # (correlated terms), so the per-step 95% band is a conservative band for it.
    # Measured 11.85 (UKF and EKF) in [9.95, 14.24]; 200 runs give 12.1 (n = 12).
    assert lo < nees.mean() < hi, (nees.mean(), lo, hi)
    # 95% of the steps expected inside; measured 0.96 (both). Neighbouring steps are
    # strongly correlated (100 steps are ~10 independent looks), so allow 0.75.
    assert np.mean((per_step > lo) & (per_step < hi)) >= 0.75


# ---------------------------------------------------------------------- large angles
def test_large_pendulum_swings_defeat_the_linear_filter():
    model = WheelPendulum()
    dt, steps = 0.01, 300
    op = model.equilibrium("down-down")  # x_e = 0, u_e = 0, y_e = 0: no offsets needed
    lin = discretize(linearize(model, op), dt, "zoh")
    sigma = 0.02  # rad, angle sensors
    Rv = sigma**2 * np.eye(2)
    Qw = np.diag([1e-8, 1e-8, 1e-4, 1e-4])  # per step: trust the model's kinematics
    P0 = np.diag([0.1, 0.1, 1.0, 1.0]) ** 2
    kd = kalman(lin, Qw, Rv)
    linear = SteadyStateKalman.from_design(lin, kd)
    ekf = ExtendedKalmanFilter(model, dt, Qw, Rv, np.zeros(4), P0)
    ukf = UnscentedKalmanFilter(model, dt, Qw, Rv, np.zeros(4), P0)
    rng = np.random.default_rng(0)
    x = np.array([2.5, 0.0, 0.0, 0.0])  # first arm released at 143° from hanging
    u = np.zeros(1)
    filters = {"linear": linear, "ekf": ekf, "ukf": ukf}
    states = {k: f.init() for k, f in filters.items()}
    errors: dict[str, list[np.ndarray]] = {k: [] for k in filters}
    truth = RK4(dt / 10)
    Lw = np.sqrt(np.diag(Qw))
    for _ in range(steps):
        y = model.h(x, u) + sigma * rng.normal(size=2)
        for k, f in filters.items():
            xh, states[k] = f.step(states[k], y, u)
            errors[k].append(xh - x)
        x = truth.advance(lambda z: model.f(z, u), x, dt).x + Lw * rng.normal(size=4)
    # RMS after the first 0.5 s (the prior's transient), per state
    rms = {k: np.sqrt(np.mean(np.array(v)[50:] ** 2, axis=0)) for k, v in errors.items()}
    # Measured RMS (alpha, beta rad; alpha_dot, beta_dot rad/s): linear (0.83, 0.010,
    # 0.60, 0.23), EKF and UKF (0.0021, 0.0048, 0.012, 0.065). The linear model's
    # restoring torque sin(alpha) ~ alpha is 4x too large at 2.5 rad and the filter,
    # trusting its model (small Qw), lags the measured angle by up to a radian.
    total = {k: float(np.sqrt(np.mean(r**2))) for k, r in rms.items()}
    assert np.all(rms["ukf"] < 0.5 * rms["linear"]), rms  # every state: >= 2x better
    assert total["ukf"] < 0.1 * total["linear"], total  # overall 10x (measured 16x)
    # the EKF does as well as the UKF here (totals 0.03297 and 0.03297, linear 0.525): the
    # estimation errors are small, so relinearizing at the estimate is accurate
    assert total["ekf"] < 1.1 * total["ukf"], total


# ---------------------------------------------------------------------- protocol
@pytest.mark.parametrize("cls", FILTERS)
def test_protocol_halves_batches_and_purity(cls):
    model = WheelPendulum()
    x0 = np.array([0.3, -0.2, 0.1, 0.0])
    f = cls(model, 0.01, 1e-4 * np.eye(4), 1e-3 * np.eye(2), x0, 0.1 * np.eye(4))
    assert isinstance(f, Estimator)
    assert (f.nstates, f.ninputs, f.noutputs) == (4, 1, 2)
    assert f.form == "current" and not f.estimate_needs_u
    assert f.outputs == ("alpha", "beta") and isinstance(f.integrator, RK4)
    s = f.init()
    assert isinstance(s, KalmanState)
    np.testing.assert_array_equal(f.estimate_of(s), x0)
    y, u = np.array([0.31, -0.18]), np.array([0.2])
    # purity: read-only inputs (an in-place write would raise) that stay unchanged
    for a in (s.x, s.P, y, u):
        a.setflags(write=False)
    before = (s.x.copy(), s.P.copy())
    xh, s1 = f.step(s, y, u)
    np.testing.assert_array_equal(s.x, before[0])
    np.testing.assert_array_equal(s.P, before[1])
    np.testing.assert_array_equal(f.estimate(s, y), xh)  # the two halves equal step
    np.testing.assert_array_equal(f.predict(s, y, u).x, s1.x)
    np.testing.assert_array_equal(f.correct(s, y).x, xh)
    np.testing.assert_allclose(s1.P, np.swapaxes(s1.P, -1, -2), rtol=0, atol=0)  # symmetric
    # a batch of 3 runs equals 3 single runs (same arithmetic per element: round-off)
    X0 = x0 + np.array([[0.0] * 4, [0.1, 0.0, -0.2, 0.3], [-0.3, 0.2, 0.0, 0.1]])
    Y = np.array([[0.3, -0.2], [0.45, -0.1], [0.0, 0.05]])
    U = np.array([[0.2], [-0.1], [0.0]])
    sb = f.init(X0)
    assert sb.P.shape == (3, 4, 4)
    xb, sb1 = f.step(sb, Y, U)
    for i in range(3):
        xi, si = f.step(f.init(X0[i]), Y[i], U[i])
        np.testing.assert_allclose(xb[i], xi, rtol=0, atol=1e-14)
        np.testing.assert_allclose(sb1.P[i], si.P, rtol=0, atol=1e-14)
    # composed with a controller: u[k] = -K x̂[k|k], the estimator advanced with that u
    K = np.array([[1.0, 0.5, 0.2, 0.1]])
    of = OutputFeedback(StateFeedback(K), f)
    u_of, s_of = of.step(of.init(), y, np.zeros(0))
    np.testing.assert_allclose(u_of, -K @ xh, rtol=1e-15)
    np.testing.assert_array_equal(of.estimate_of(s_of), f.predict(s, y, u_of).x)
    # predictor form: the estimate is the prediction held in the state
    fp = cls(model, 0.01, 1e-4 * np.eye(4), 1e-3 * np.eye(2), x0, 0.1 * np.eye(4), form="predictor")
    np.testing.assert_array_equal(fp.estimate(s, y), s.x)
    np.testing.assert_array_equal(fp.step(s, y, u)[0], s.x)


@pytest.mark.parametrize("cls", FILTERS)
def test_held_disturbance_output_selection_and_integrator(cls):
    model = WheelPendulum()
    x0 = np.array([0.3, -0.2, 0.1, 0.0])
    d = np.array([0.01, -0.002])
    f = cls(
        model, 0.01, 1e-12 * np.eye(4), [[1e-3]], x0, 1e-10 * np.eye(4),
        outputs=["beta"], d=d, integrator=Euler(0.005),
    )  # fmt: skip
    assert f.noutputs == 1 and list(f.measured_index) == [1]
    u = np.array([0.1])
    y = model.h(x0, u)[1:]  # exact measurement of beta
    s1 = f.step(f.init(), y, u)[1]
    expect = Euler(0.005).advance(lambda z: model.f(z, u, d), x0, 0.01).x
    # P0 = 1e-10: the correction moves the estimate by ~1e-10 * (innovation 0) and the UKF's
    # spread by ~sqrt(1e-10); second-order terms of the Euler step ~1e-10 * |f''| (measured:
    # EKF 0, UKF 5e-11)
    np.testing.assert_allclose(s1.x, expect, rtol=0, atol=1e-9)


def test_ukf_weights_and_sigma_points():
    model = WheelPendulum()
    f = UnscentedKalmanFilter(
        model, 0.01, np.eye(4), np.eye(2), np.zeros(4), np.eye(4), alpha=0.5, kappa=1.0
    )
    n, lam = 4, 0.25 * 5 - 4
    np.testing.assert_allclose(f.Wm.sum(), 1.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(f.Wm[0], lam / (n + lam), rtol=1e-15)
    np.testing.assert_allclose(f.Wc[0], lam / (n + lam) + 1 - 0.25 + 2, rtol=1e-15)
    P = np.array([[2.0, 0.3, 0, 0], [0.3, 1.0, 0, 0], [0, 0, 0.5, 0.1], [0, 0, 0.1, 0.2]])
    x = np.array([1.0, 2.0, 3.0, 4.0])
    X = f.sigma_points(x, P)
    assert X.shape == (9, 4)
    dX = X - x
    # the sigma points reproduce the mean and the covariance (round-off)
    np.testing.assert_allclose(f.Wm @ X, x, rtol=0, atol=1e-14)
    np.testing.assert_allclose((dX.T * f.Wc) @ dX, P, rtol=0, atol=1e-14)


# ---------------------------------------------------------------------- errors
def _make(cls, **kw):
    model = kw.pop("model", WheelPendulum())
    args = {
        "dt": 0.01,
        "Qw": 1e-4 * np.eye(4),
        "Rv": 1e-3 * np.eye(2),
        "x0": np.zeros(4),
        "P0": 0.1 * np.eye(4),
    }
    args.update(kw)
    return cls(model, **args)


@pytest.mark.parametrize("cls", FILTERS)
def test_construction_errors_say_the_fix(cls):
    with pytest.raises(DimensionError, match=r"shape \(4, 4\)"):
        _make(cls, Qw=np.eye(3))
    with pytest.raises(InvalidWeightError, match="symmetric"):
        _make(cls, Qw=np.array([[1, 0.5, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]))
    with pytest.raises(InvalidWeightError, match="semidefinite"):
        _make(cls, Qw=-np.eye(4))
    with pytest.raises(InvalidWeightError, match="positive definite"):
        _make(cls, Rv=np.diag([1e-3, 0.0]))
    with pytest.raises(DimensionError, match="Rv"):
        _make(cls, Rv=np.eye(3))
    with pytest.raises(DimensionError, match="x0"):
        _make(cls, x0=np.zeros(3))
    with pytest.raises(InvalidWeightError, match="P0"):
        _make(cls, P0=np.diag([1.0, 1.0, -1.0, 1.0]))
    with pytest.raises(ParameterError, match="dt"):
        _make(cls, dt=0.0)
    with pytest.raises(ParameterError, match="dt"):
        _make(cls, dt="0.01")
    with pytest.raises(InvalidNamesError, match="has no output 'gamma'"):
        _make(cls, outputs=["gamma"])
    with pytest.raises(InvalidNamesError, match=r"\['alpha'\]"):
        _make(cls, outputs="alpha")
    with pytest.raises(InvalidNamesError, match="each once"):
        _make(cls, outputs=["alpha", "alpha"], Rv=np.eye(2))
    with pytest.raises(DimensionError, match="d must have 2"):
        _make(cls, d=[0.1])
    with pytest.raises(DimensionError, match="no disturbance"):
        _make(
            cls, model=Helicopter3DOF(), Qw=np.eye(6), Rv=np.eye(3), x0=np.zeros(6),
            P0=np.eye(6), d=[0.0],
        )  # fmt: skip
    with pytest.raises(TypeError, match="integrator"):
        _make(cls, integrator="rk4")
    with pytest.raises(TypeError, match="needs a rotorlab model"):
        cls(object(), 0.01, np.eye(1), np.eye(1), [0.0], np.eye(1))
    with pytest.raises(InvalidOptionError, match="form"):
        _make(cls, form="filtered")


def test_filter_specific_options():
    with pytest.raises(InvalidOptionError, match="linearization"):
        _make(ExtendedKalmanFilter, linearization="forward")
    with pytest.raises(InvalidWeightError, match="P0 must be positive definite"):
        _make(UnscentedKalmanFilter, P0=np.diag([0.1, 0.1, 0.1, 0.0]))  # EKF accepts PSD
    _make(ExtendedKalmanFilter, P0=np.diag([0.1, 0.1, 0.1, 0.0]))
    with pytest.raises(ParameterError, match="alpha"):
        _make(UnscentedKalmanFilter, alpha=0.0)
    with pytest.raises(ParameterError, match="beta"):
        _make(UnscentedKalmanFilter, beta=-1.0)
    with pytest.raises(ParameterError, match="kappa"):
        _make(UnscentedKalmanFilter, kappa=-4.0)
    with pytest.raises(ParameterError, match="alpha"):
        _make(UnscentedKalmanFilter, alpha=True)


@pytest.mark.parametrize("cls", FILTERS)
def test_step_errors(cls):
    f = _make(cls)
    s = f.init()
    y, u = np.zeros(2), np.zeros(1)
    with pytest.raises(DimensionError, match=r"y must have shape \(\.\.\., 2\)"):
        f.step(s, np.zeros(3), u)
    with pytest.raises(DimensionError, match=r"u must have shape \(\.\.\., 1\)"):
        f.step(s, y, np.zeros(2))
    with pytest.raises(DimensionError, match="make it with init"):
        f.step(KalmanState(np.zeros(4), np.eye(3)), y, u)
    with pytest.raises(DimensionError, match="P0"):
        f.init(P0=np.eye(3))
    with pytest.raises(DimensionError, match="broadcast"):
        f.init(np.zeros((2, 4)), np.broadcast_to(np.eye(4), (3, 4, 4)))
    with pytest.raises(DomainError, match=r"non-finite|not finite|diverged"):
        f.step(KalmanState(np.full(4, np.nan), np.eye(4)), y, u)


def test_ukf_reports_a_covariance_that_lost_definiteness():
    f = _make(UnscentedKalmanFilter)
    bad = KalmanState(np.zeros(4), np.diag([1.0, 1.0, -1e-3, 1.0]))
    for call in (f.step, f.predict):
        with pytest.raises(DomainError, match=r"P\[k\|k-1\] is not positive definite.*alpha"):
            call(bad, np.zeros(2), np.zeros(1))
    with pytest.raises(DomainError, match="not positive definite"):
        f.sigma_points(bad.x, bad.P)
