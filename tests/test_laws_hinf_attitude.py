"""Nonlinear H-infinity attitude law of reference 003 (sect. 3.3, weights of sect. 4.2)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rotorlab.design import hinf_attitude_design
from rotorlab.errors import DimensionError, ParameterError
from rotorlab.laws import NonlinearHinfAttitude
from rotorlab.models import Quadrotor6DOF
from rotorlab.sim import ConstantReference, FullStateOutput, simulate

MODEL = Quadrotor6DOF.preset("003")


def test_003_special_case_gains_pinned():
    """003 eq. 82 with ω1 = 0.1, ω2 = 3, ω3 = 9, ωu = 1.5 at hover (M = J, C = 0)."""
    d = hinf_attitude_design()
    assert d.kd_ratio == pytest.approx(math.sqrt(3.0**2 + 2 * 0.1 * 9.0) / 0.1)  # 32.863
    assert d.kd_ratio == pytest.approx(32.8634, abs=1e-4)
    assert d.kp_ratio == pytest.approx(90.0)
    KD, KP, KI = d.gains(MODEL.inertia_matrix(np.zeros(3)), np.zeros((3, 3)))
    # roll: Ixx = 0.004 kg m^2 (003 table 1); 1/(ωu² Ixx) = 111.11 1/s
    assert KD[0, 0] == pytest.approx(32.8634 + 111.1111, abs=1e-3)
    assert KP[0, 0] == pytest.approx(90.0 + 32.8634 * 111.1111, abs=1e-1)
    assert KI[0, 0] == pytest.approx(10000.0)
    # yaw: Izz = 0.0084
    assert KI[2, 2] == pytest.approx(90.0 / (1.5**2 * 0.0084))
    # error poles: -1/(ωu² Ixx) and the roots of λ² + 32.863 λ + 90 (module docstring)
    poles = np.sort(np.roots([1.0, KD[0, 0], KP[0, 0], KI[0, 0]]).real)
    np.testing.assert_allclose(poles, [-111.111, -29.848, -3.0153], atol=1e-3)


def test_gains_do_not_depend_on_gamma_but_rho_does():
    """003: 'they do not depend on the parameter γ'."""
    a, b = hinf_attitude_design(gamma=1.6), hinf_attitude_design(gamma=50.0)
    M = MODEL.inertia_matrix([0.2, -0.1, 0.4])
    C = MODEL.coriolis_matrix([0.2, -0.1, 0.4], [0.5, -1.0, 0.3])
    for ga, gb in zip(a.gains(M, C), b.gains(M, C), strict=True):
        np.testing.assert_allclose(ga, gb, rtol=1e-12)
    assert a.rho != pytest.approx(b.rho)


@pytest.mark.parametrize("gamma", [1.6, 2.0, 10.0])
def test_matrix_conditions_hold_and_storage_is_positive(gamma):
    d = hinf_attitude_design(gamma=gamma)
    assert d.riccati_residual() < 1e-12 * 81.0  # ω3² = 81: round-off of the largest entry
    assert d.Z - d.X**2 / d.Y + 2.0 * d.X > 0.0  # 003's hypothesis (eq. 65)
    rng = np.random.default_rng(0)
    for _ in range(50):
        eta = rng.uniform(-1.0, 1.0, 3)
        v = d.storage(MODEL.inertia_matrix(eta), *rng.normal(size=(3, 3)))
        assert v > 0.0


def test_storage_equals_003_eq_55_with_T0():
    """V = ½ xᵀ T0ᵀ diag(M, [[Y, X-Y], [X-Y, Z+Y]]) T0 x, built literally."""
    d = hinf_attitude_design()
    rng = np.random.default_rng(1)
    eta = rng.uniform(-0.5, 0.5, 3)
    M = MODEL.inertia_matrix(eta)
    ed, e, eps = rng.normal(size=(3, 3))
    eye, z = np.eye(3), np.zeros((3, 3))
    T0 = np.block([[d.t1 * eye, d.t2 * eye, d.t3 * eye], [z, eye, eye], [z, z, eye]])
    Y, X, Z = d.Y * eye, d.X * eye, d.Z * eye
    mid = np.block([[M, z, z], [z, Y, X - Y], [z, X - Y, Z + Y]])
    x = np.concatenate([ed, e, eps])
    assert d.storage(M, ed, e, eps) == pytest.approx(0.5 * x @ T0.T @ mid @ T0 @ x, rel=1e-12)


def test_torque_equals_the_pid_form():
    """τ_η = M η̈_r + C η̇ - M (K_D ė + K_P e + K_I ε) (003 eq. 79)."""
    d = hinf_attitude_design()
    law = NonlinearHinfAttitude(MODEL, d, 0.002)
    rng = np.random.default_rng(2)
    for _ in range(20):
        eta, eta_dot, e, e_dot, eps, acc = rng.normal(scale=0.4, size=(6, 3))
        M = MODEL.inertia_matrix(eta)
        C = MODEL.coriolis_matrix(eta, eta_dot)
        KD, KP, KI = d.gains(M, C)
        want = M @ acc + C @ eta_dot - M @ (KD @ e_dot + KP @ e + KI @ eps)
        got = law.generalized_torque(eta, eta_dot, e, e_dot, eps, acc)
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)


def _closed_loop(design, gamma_check):
    """Continuous closed loop on the Euler-Lagrange plant: a smooth attitude reference,
    a smooth torque disturbance; returns (t, V, rhs, slack) along the trajectory."""
    law = NonlinearHinfAttitude(MODEL, design, 0.002)
    w = np.array([1.3, 0.7, 0.4])

    def ref(t):
        return 0.3 * np.sin(w * t), 0.3 * w * np.cos(w * t), -0.3 * w**2 * np.sin(w * t)

    def tau_d(t):  # generalized disturbance torque, N m
        return np.array([0.02 * np.sin(3 * t), -0.015 * np.cos(2 * t), 0.01 * np.sin(5 * t + 1)])

    def rhs(t, z):
        eta, eta_dot, eps = z[0:3], z[3:6], z[6:9]
        er, er_d, er_dd = ref(t)
        e, e_dot = eta - er, eta_dot - er_d
        tau_eta = law.generalized_torque(eta, eta_dot, e, e_dot, eps, er_dd) + tau_d(t)
        W = MODEL.rate_matrix(eta)
        tau_body = np.linalg.solve(W.T, tau_eta)
        eta_dd = MODEL.euler_acceleration(eta, eta_dot, tau_body)
        return np.concatenate([eta_dot, eta_dd, e])

    z0 = np.array([0.2, -0.3, 0.5, 0.5, 0.0, -0.4, 0.0, 0.0, 0.0])
    sol = solve_ivp(rhs, (0.0, 2.0), z0, method="DOP853", rtol=1e-8, atol=1e-10, dense_output=True)
    assert sol.success

    def parts(t, z):
        eta, eta_dot, eps = z[0:3], z[3:6], z[6:9]
        er, er_d, _ = ref(t)
        e, e_dot = eta - er, eta_dot - er_d
        M = MODEL.inertia_matrix(eta)
        return design.storage(M, e_dot, e, eps), e_dot, e, eps

    h = 1e-6
    out = []
    for t in np.linspace(0.0, 2.0, 60):
        z = sol.sol(t)
        zd = rhs(t, z)
        # dV/dt along the flow: central difference in the direction (1, ż) of (t, z)
        v_dot = (parts(t + h, z + h * zd)[0] - parts(t - h, z - h * zd)[0]) / (2 * h)
        _, e_dot, e, eps = parts(t, z)
        d = gamma_check.rho * tau_d(t)  # 003 eq. 51: d = T1 τ_d = ρ τ_d
        xi2 = gamma_check.cost_rate(e_dot, e, eps)
        rhs_val = 0.5 * (gamma_check.gamma**2 * d @ d - xi2)
        s = gamma_check.sliding(e_dot, e, eps)
        slack = -0.5 * gamma_check.gamma**2 * np.sum((d - s / gamma_check.gamma**2) ** 2)
        out.append((v_dot, rhs_val, slack))
    return np.array(out)


@pytest.mark.parametrize("gamma", [1.6, 3.0])
def test_hjbi_dissipation_inequality_along_a_trajectory(gamma):
    """dV/dt <= ½ (γ² |d|² - |ξ|²) (003's theorem), and more precisely
    dV/dt - ½ (γ² |d|² - |ξ|²) = -½ γ² |d - s/γ²|² (completing the square)."""
    d = hinf_attitude_design(gamma=gamma)
    v_dot, rhs_val, slack = _closed_loop(d, d).T
    scale = np.max(np.abs(rhs_val))
    # 1e-6 relative: the central difference (h = 1e-6) of a smooth V along the flow
    assert np.all(v_dot <= rhs_val + 1e-6 * scale)
    np.testing.assert_allclose(v_dot - rhs_val, slack, atol=1e-6 * scale)


def test_hjbi_identity_fails_for_a_wrong_gain():
    """The check can fail: a law with t2 off by 10 % violates the identity."""
    d = hinf_attitude_design(gamma=2.0)
    wrong = dataclasses.replace(d, t2=1.1 * d.t2)
    v_dot, rhs_val, slack = _closed_loop(wrong, d).T
    assert np.max(np.abs(v_dot - rhs_val - slack)) > 1e-3 * np.max(np.abs(rhs_val))


def test_discrete_law_levels_the_yaw_of_003_initial_attitude():
    """003 sect. 4.2: η0 = (0, 0, 0.5) rad; hover thrust held, reference η_r = 0."""
    dt = 0.002
    inner = NonlinearHinfAttitude(MODEL, hinf_attitude_design(), dt)

    @dataclasses.dataclass(frozen=True)
    class Hover:  # thrust m g and the attitude law (the test's own wiring)
        nin: int = 12
        nref: int = 3
        nout: int = 4

        def init(self):
            return inner.init()

        def step(self, s, y, r):
            tau, s = inner.step(s, y, r)
            return np.concatenate([[MODEL.params.m * MODEL.params.g], tau]), s

    res = simulate(
        FullStateOutput(MODEL),
        Hover(),
        x0=MODEL.hover_state(yaw=0.5),
        t_final=3.0,
        dt_law=dt,
        reference=ConstantReference([0.0, 0.0, 0.0]),
    )
    eta = np.asarray(res.x)[:, 6:9]
    assert res.outcome.status == "completed"
    assert abs(eta[-1, 2]) < 0.01 and np.max(np.abs(eta[:, :2])) < 1e-9


def test_law_step_maps_generalized_to_body_torques():
    d = hinf_attitude_design()
    law = NonlinearHinfAttitude(MODEL, d, 0.002)
    y = np.zeros(12)
    y[6:9] = (0.2, -0.3, 0.1)
    y[9:12] = (0.4, -0.2, 0.3)
    r = np.array([0.0, 0.1, -0.2])
    tau, s = law.step(law.init(), y, r)
    eta_dot = law.euler_rates(y[6:9], y[9:12])
    e = y[6:9] - r
    tau_eta = law.generalized_torque(y[6:9], eta_dot, e, eta_dot, np.zeros(3))
    np.testing.assert_allclose(MODEL.generalized_torques(y[6:9], tau), tau_eta, rtol=1e-12)
    np.testing.assert_allclose(s.integral, 0.002 * e)


def test_bad_settings_raise():
    with pytest.raises(ParameterError, match="gamma must exceed"):
        hinf_attitude_design(gamma=1.5)
    with pytest.raises(ParameterError, match=r"the weights must be > 0, got omega1=0\.0"):
        hinf_attitude_design(omega1=0.0)
    with pytest.raises(ParameterError, match=r"needs a model with inertia_matrix\(\)"):
        NonlinearHinfAttitude(object(), hinf_attitude_design(), 0.002)
    with pytest.raises(ParameterError, match="dt must be a positive number of seconds"):
        NonlinearHinfAttitude(MODEL, hinf_attitude_design(), -1.0)
    with pytest.raises(ParameterError, match=r"rotorlab\.design\.hinf_attitude_design"):
        NonlinearHinfAttitude(MODEL, object(), 0.002)


def test_step_refuses_wrong_sizes_naming_the_argument():
    law = NonlinearHinfAttitude(MODEL, hinf_attitude_design(), 0.002)
    s = law.init()
    with pytest.raises(DimensionError, match=r"NonlinearHinfAttitude\.step: y must have 12"):
        law.step(s, np.zeros(9), np.zeros(3))
    with pytest.raises(
        DimensionError, match=r"r must have 3 entries \(phi_r, theta_r, psi_r\) .* \(4,\)"
    ):
        law.step(s, np.zeros(12), np.zeros(4))
    tau, _ = law.step(s, [0.0] * 12, [0.0, 0.0, 0.1])  # lists are converted
    assert tau.shape == (3,)
