"""E-SSPC of reference 003 (sect. 3.2): prediction, gain, reference vehicle, attitude map."""

from __future__ import annotations

import math

import control
import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotorlab.design import axis_error_model, predictive_gain, sspc_prediction
from rotorlab.errors import DimensionError, InvalidOptionError, InvalidWeightError, ParameterError
from rotorlab.laws import ESSPC
from rotorlab.laws.sspc import tilt_references

M, G = 1.74, 9.81  # 003 table 1


def _random_system(rng: np.random.Generator, n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    A = rng.normal(size=(n, n)) / math.sqrt(n)
    B = rng.normal(size=(n, m))
    return A, B


def _rollout(A, B, x0, moves, N2):
    """Brute force: simulate N2 steps, moves after the last one held."""
    xs, x = [], x0
    for j in range(N2):
        u = moves[min(j, len(moves) - 1)]
        x = A @ x + B @ u
        xs.append(x)
    return np.concatenate(xs)


@settings(derandomize=True, max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(1, 5),
    m=st.integers(1, 3),
    N2=st.integers(1, 7),
    data=st.data(),
)
def test_sspc_prediction_equals_a_rollout(seed, n, m, N2, data):
    Nu = data.draw(st.integers(1, N2))
    rng = np.random.default_rng(seed)
    A, B = _random_system(rng, n, m)
    x0 = rng.normal(size=n)
    moves = rng.normal(size=(Nu, m))
    pred = sspc_prediction(A, B, N2, Nu)
    got = pred.Phi @ x0 + pred.Gamma @ moves.ravel()
    # 1e-10: a few products of O(1) matrices, round-off only
    np.testing.assert_allclose(got, _rollout(A, B, x0, moves, N2), atol=1e-10)


@settings(derandomize=True, max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), N2=st.integers(1, 6), data=st.data())
def test_unconstrained_gain_equals_cvxpy_qp(seed, N2, data):
    """The closed form (003 eq. 27) against cvxpy minimising the same cost."""
    Nu = data.draw(st.integers(1, N2))
    rng = np.random.default_rng(seed)
    n, m = 3, 2
    A, B = _random_system(rng, n, m)
    Q = np.diag(rng.uniform(0.1, 5.0, n))
    R = np.diag(rng.uniform(0.1, 5.0, m))
    Lp = rng.normal(size=(n, n))
    P = Lp @ Lp.T
    x0 = rng.normal(size=n)
    K = predictive_gain(A, B, Q, R, P, N2, Nu)
    U = cp.Variable((Nu, m))
    x, cost = x0, 0
    for j in range(N2):
        x = A @ x + B @ U[min(j, Nu - 1)]
        cost += cp.quad_form(x, P if j == N2 - 1 else Q)
    cost += sum(cp.quad_form(U[i], R) for i in range(Nu))
    cp.Problem(cp.Minimize(cost)).solve(solver=cp.CLARABEL)
    # 1e-6: the interior-point solver's default tolerance on a well-conditioned QP
    np.testing.assert_allclose(-K @ x0, U.value[0], atol=1e-6 * (1 + np.abs(U.value[0]).max()))


def test_axis_error_model_is_003_eq_21():
    dt = 0.02
    np.testing.assert_array_equal(
        axis_error_model(dt), [[1.0, dt, 0.0], [0.0, 1.0, 0.0], [dt, 0.0, 1.0]]
    )


def test_003_settings_are_the_defaults():
    law = ESSPC(mass=M, dt=0.02)
    assert (law.N2z, law.Nuz, law.N2xy, law.Nuxy) == (3, 3, 5, 5)  # 003 sect. 4.2
    np.testing.assert_array_equal(np.diag(law.Qz), [1.0, 0.8, 10.0])
    assert law.Rz == 0.05
    np.testing.assert_array_equal(np.diag(law.Qxy), [25, 25, 30, 25, 25, 30])
    np.testing.assert_array_equal(np.diag(law.Rxy), [30, 30])


@pytest.mark.parametrize("terminal", ["dare", "stage"])
@pytest.mark.parametrize("tilt", [1.0, 0.9])
def test_law_gains_equal_the_closed_form_of_each_subsystem(terminal, tilt):
    """The per-sample gains (scaled Γ) equal predictive_gain on 003's Ā, B̄ (eq. 21-22)."""
    dt = 0.02
    law = ESSPC(mass=M, dt=dt, terminal=terminal)
    A = axis_error_model(dt)
    Bz = np.array([[0.0], [dt * tilt / M], [0.0]])
    Kz = predictive_gain(A, Bz, law.Qz, law.Rz, law.Pz, 3, 3)
    np.testing.assert_allclose(law.gain_z(tilt), Kz, rtol=1e-10)
    U1 = 17.0
    Axy = np.kron(np.eye(2), A)
    Bxy = np.kron(np.eye(2), np.array([[0.0], [dt * U1 / M], [0.0]]))
    Kxy = predictive_gain(Axy, Bxy, law.Qxy, law.Rxy, law.Pxy, 5, 5)
    np.testing.assert_allclose(law.gain_xy(U1), Kxy, rtol=1e-9, atol=1e-12)


def test_dare_terminal_makes_the_law_the_infinite_horizon_lqr_at_hover():
    """With P the Riccati cost-to-go, the first move of any horizon is the LQR move
    (principle of optimality); python-control's dlqr is the oracle."""
    dt = 0.02
    law = ESSPC(mass=M, dt=dt)
    A = axis_error_model(dt)
    Kz, _, _ = control.dlqr(A, np.array([[0.0], [dt / M], [0.0]]), law.Qz, law.Rz)
    np.testing.assert_allclose(law.gain_z(1.0), Kz, rtol=1e-7)
    Kx, _, _ = control.dlqr(
        A, np.array([[0.0], [dt * G], [0.0]]), law.Qz * 0 + np.diag([25, 25, 30]), 30.0
    )
    np.testing.assert_allclose(law.gain_xy(M * G)[0, :3], Kx[0], rtol=1e-7)


def test_dare_terminal_closed_error_model_is_certified_stable_with_003_weights():
    """With P the Riccati cost-to-go, ``V = xᵀ P x`` decreases along the closed error model
    by ``xᵀ (Q + Kᵀ R K) x`` (the DARE identity), and ``Q + Kᵀ R K > 0`` (003's Q are
    definite): a Lyapunov certificate, not a marginal eigenvalue. The slowest modes are
    -1.21 rad/s (altitude) and -0.89 rad/s (x), as test_scenario_robust's settling says."""
    dt = 0.02
    law = ESSPC(mass=M, dt=dt)
    A = axis_error_model(dt)
    for B, K, Q, R, P in (
        (np.array([[0.0], [dt / M], [0.0]]), law.gain_z(1.0), law.Qz, law.Rz, law.Pz),
        (
            np.array([[0.0], [dt * G], [0.0]]),
            law.gain_xy(M * G)[:1, :3],
            law.Qxy[:3, :3],
            law.Rxy[:1, :1],
            law.Pxy[:3, :3],
        ),
    ):
        R = np.atleast_2d(R)
        Acl = A - B @ K
        decrease = P - Acl.T @ P @ Acl
        # the DARE identity to the rounding of P's entries (up to ~1e4): 1e-8 relative
        np.testing.assert_allclose(
            decrease, Q + K.T @ R @ K, rtol=1e-8, atol=1e-8 * np.abs(P).max()
        )
        assert np.min(np.linalg.eigvalsh(Q + K.T @ R @ K)) > 0.0
    slow_z = (
        np.max(
            np.log(
                np.abs(np.linalg.eigvals(A - np.array([[0.0], [dt / M], [0.0]]) @ law.gain_z(1.0)))
            )
        )
        / dt
    )
    assert slow_z == pytest.approx(-1.21, rel=0.01)


def test_stage_terminal_with_003s_short_horizons_is_nearly_marginal():
    """P = Q (no cost-to-go) over 003's horizons N2 = 3 (z) and 5 (x, y) of 0.02 s: the
    optimiser sees 0.06-0.1 s ahead and barely acts on the integral states. The loop is
    stable, but its slowest modes are -0.0104 rad/s (z) and -0.0215 rad/s (x): time
    constants of 96 s and 46 s, a hundred times slower than with the Riccati terminal.
    That is why robust.toml uses terminal = "dare"."""
    dt = 0.02
    A = axis_error_model(dt)
    stage = ESSPC(mass=M, dt=dt, terminal="stage")
    dare = ESSPC(mass=M, dt=dt)
    Bz = np.array([[0.0], [dt / M], [0.0]])
    Bx = np.array([[0.0], [dt * G], [0.0]])

    def slowest(B, K):
        return np.max(np.log(np.abs(np.linalg.eigvals(A - B @ K)))) / dt  # rad/s

    sz, sx = slowest(Bz, stage.gain_z(1.0)), slowest(Bx, stage.gain_xy(M * G)[:1, :3])
    assert sz == pytest.approx(-0.0104, rel=0.01) and sx == pytest.approx(-0.0215, rel=0.01)
    assert slowest(Bz, dare.gain_z(1.0)) < 100 * sz
    assert slowest(Bx, dare.gain_xy(M * G)[:1, :3]) < 40 * sx


def test_reference_vehicle_inputs_are_003_eq_17():
    law = ESSPC(mass=M, dt=0.02)
    r = np.array([0, 0, 0, 0, 0, 0, 0.5, -0.2, 1.0, 0.0])
    U1r, uxr, uyr = law.feedforward(r)
    assert U1r == pytest.approx(M * (1.0 + G))
    assert uxr == pytest.approx(0.5 * M / U1r)
    assert uyr == pytest.approx(-0.2 * M / U1r)


def test_on_the_reference_the_law_commands_hover():
    law = ESSPC(mass=M, dt=0.02)
    y = np.zeros(12)
    y[0:3] = (0.5, 0.5, 0.2)
    y[8] = 0.3
    u, s = law.step(law.init(), y, np.r_[0.5, 0.5, 0.2, np.zeros(6), 0.7])
    np.testing.assert_allclose(u, [M * G, 0.0, 0.0, 0.7], atol=1e-12)
    np.testing.assert_array_equal(s.integral, 0.0)


def test_integrals_are_euler_of_the_position_error():
    law = ESSPC(mass=M, dt=0.02)
    y = np.zeros(12)
    y[0:3] = (0.3, 0.2, 0.0)
    _, s = law.step(law.init(), y, np.r_[0.5, 0.5, 0.2, np.zeros(7)])
    np.testing.assert_allclose(s.integral, 0.02 * np.array([-0.2, -0.3, -0.2]))


def test_a_position_error_tilts_towards_the_reference():
    """Below and behind the target: more thrust, pitch forward (+θ accelerates +x),
    roll left (-φ accelerates +y, Quadrotor6DOF's R e3 = (cφ sθ, -sφ, cθ cφ) at ψ = 0)."""
    law = ESSPC(mass=M, dt=0.02)
    u, _ = law.step(law.init(), np.zeros(12), np.r_[0.1, 0.1, 0.1, np.zeros(7)])
    assert u[0] > M * G and u[2] > 0.0 and u[1] < 0.0


@settings(derandomize=True, max_examples=40, deadline=None)
@given(
    phi=st.floats(-1.2, 1.2),
    theta=st.floats(-1.2, 1.2),
    psi=st.floats(-math.pi, math.pi),
)
def test_tilt_references_invert_003_eq_31(phi, theta, psi):
    ux = math.cos(phi) * math.sin(theta) * math.cos(psi) + math.sin(phi) * math.sin(psi)
    uy = math.cos(phi) * math.sin(theta) * math.sin(psi) - math.sin(phi) * math.cos(psi)
    p, t = tilt_references(ux, uy, psi, max_tilt=1.5)
    # 1e-9: arcsin near the ends of its range loses digits
    assert float(p) == pytest.approx(phi, abs=1e-9)
    assert float(t) == pytest.approx(theta, abs=1e-9)


def test_tilt_references_clip_the_tilt():
    p, t = tilt_references(0.9, 0.0, 0.0, max_tilt=0.3)
    tilt = math.acos(math.cos(float(p)) * math.cos(float(t)))
    assert tilt == pytest.approx(0.3, abs=1e-12) and float(p) == pytest.approx(0.0)


def test_batch_step_equals_single_steps():
    law = ESSPC(mass=M, dt=0.02)
    rng = np.random.default_rng(3)
    y = rng.normal(scale=0.1, size=(4, 12))
    r = rng.normal(scale=0.1, size=(4, 10))
    s0 = law.init()
    s = s0._replace(integral=rng.normal(scale=0.01, size=(4, 3)))
    u, s1 = law.step(s, y, r)
    for k in range(4):
        uk, sk = law.step(s0._replace(integral=s.integral[k]), y[k], r[k])
        np.testing.assert_allclose(u[k], uk, rtol=1e-12)
        np.testing.assert_allclose(s1.integral[k], sk.integral, rtol=1e-12)


def test_batch_measurement_with_one_reference_and_fresh_state():
    """The simulator's batch: y (N, 12), r (10,), the state of init() (3,)."""
    law = ESSPC(mass=M, dt=0.02)
    y = np.random.default_rng(4).normal(scale=0.1, size=(3, 12))
    r = np.r_[0.5, 0.5, 0.2, np.zeros(7)]
    u, s = law.step(law.init(), y, r)
    assert u.shape == (3, 4) and s.integral.shape == (3, 3)
    np.testing.assert_allclose(u[1], law.step(law.init(), y[1], r)[0], rtol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"mass": -1.0}, ParameterError, r"mass and g must be > 0, got mass=-1\.0"),
        ({"dt": 0.0}, ParameterError, "dt must be a positive number of seconds"),
        (
            {"N2z": 2, "Nuz": 3},
            ParameterError,
            "control horizon Nuz=3 cannot exceed the prediction horizon N2z=2",
        ),
        ({"N2xy": 0}, ParameterError, "horizon N2xy must be an integer >= 1, got 0"),
        ({"Qz": (1.0, 2.0)}, DimensionError, r"Qz \(altitude error weight\) must be .*\(3, 3\)"),
        ({"Rz": -1.0}, InvalidWeightError, "Rz .* must be positive definite"),
        ({"Qxy": (-1, 1, 1, 1, 1, 1)}, InvalidWeightError, "Qxy .* positive semidefinite"),
        ({"terminal": "lqr"}, InvalidOptionError, "terminal must be 'dare' .* got 'lqr'"),
        ({"max_tilt": 2.0}, ParameterError, r"max_tilt must be in \(0, pi/2\) rad, got 2\.0"),
        ({"thrust_max": -1.0}, ParameterError, "thrust_max must be above thrust_min"),
    ],
)
def test_bad_settings_raise_with_the_fix(kwargs, error, message):
    args = {"mass": M, "dt": 0.02, **kwargs}
    with pytest.raises(error, match=message):
        ESSPC(**args)


@pytest.mark.parametrize(
    ("y", "r", "message"),
    [
        (np.zeros(11), np.zeros(10), r"ESSPC\.step: y must have 12 entries .* got shape \(11,\)"),
        (np.zeros(12), np.zeros(3), r"ESSPC\.step: r must have 10 entries \(x_r, y_r, z_r"),
        (np.zeros((2, 13)), np.zeros(10), r"y must have 12 entries .* shape \(2, 13\)"),
        (np.float64(0.0), np.zeros(10), r"y must have 12 entries .* shape \(\)"),
    ],
)
def test_step_refuses_wrong_sizes_naming_the_argument(y, r, message):
    law = ESSPC(mass=M, dt=0.02)
    with pytest.raises(DimensionError, match=message):
        law.step(law.init(), y, r)
    # lists of numbers are accepted (converted), strings are not
    u, _ = law.step(law.init(), [0.0] * 12, [0.0] * 10)
    assert u.shape == (4,)
    with pytest.raises(ParameterError, match=r"ESSPC\.step: y must be a number"):
        law.step(law.init(), "state", np.zeros(10))


def _cvxpy_first_move(A, B, Q, R, P, N2, Nu, x0, lo, hi):
    U = cp.Variable((Nu, B.shape[1]))
    x, cost = x0, 0
    for j in range(N2):
        x = A @ x + B @ U[min(j, Nu - 1)]
        cost += cp.quad_form(x, P if j == N2 - 1 else Q)
    cost += sum(cp.quad_form(U[i], R) for i in range(Nu))
    cons = [U >= np.broadcast_to(lo, U.shape), U <= np.broadcast_to(hi, U.shape)]
    cp.Problem(cp.Minimize(cost), cons).solve(solver=cp.CLARABEL)
    return U.value[0]


@pytest.mark.parametrize(
    "target",
    [(0.5, 0.5, 0.2), (3.0, -2.0, 2.0), (-1.0, 0.3, -4.0), (0.01, -0.02, 0.01)],
)
def test_constrained_variant_equals_cvxpy_with_the_bounds(target):
    """Thrust and direction bounds over the control horizon (module docstring), solved
    by DAQP; cvxpy minimises the same cost with the same box."""
    dt, thrust_max, tilt = 0.02, 25.0, 0.4
    law = ESSPC(mass=M, dt=dt, constrained=True, thrust_max=thrust_max, max_tilt=tilt)
    y = np.zeros(12)
    y[6:8] = (0.05, -0.08)  # tilted: the altitude model's cos θ cos φ is not 1
    y[3:6] = (0.2, -0.1, 0.3)
    r = np.r_[target, np.zeros(7)]
    s = law.init()._replace(integral=np.array([0.02, -0.01, 0.03]))
    u, _ = law.step(s, y, r)
    A = axis_error_model(dt)
    e, ed, ig = y[0:3] - r[0:3], y[3:6], s.integral
    bz = dt * math.cos(y[7]) * math.cos(y[6]) / M
    U1r = M * G
    mz = _cvxpy_first_move(
        A,
        np.array([[0.0], [bz], [0.0]]),
        law.Qz,
        np.atleast_2d(law.Rz),
        law.Pz,
        3,
        3,
        np.array([e[2], ed[2], ig[2]]),
        -U1r,
        thrust_max - U1r,
    )
    # 1e-5 N: the interior-point solver's tolerance against DAQP's exact active set
    assert u[0] == pytest.approx(U1r + mz[0], abs=1e-5)
    bxy = dt * u[0] / M
    Axy = np.kron(np.eye(2), A)
    Bxy = np.kron(np.eye(2), np.array([[0.0], [bxy], [0.0]]))
    sb = math.sin(tilt) / math.sqrt(2.0)
    mxy = _cvxpy_first_move(
        Axy,
        Bxy,
        law.Qxy,
        law.Rxy,
        law.Pxy,
        5,
        5,
        np.array([e[0], ed[0], ig[0], e[1], ed[1], ig[1]]),
        -sb,
        sb,
    )
    if target == (3.0, -2.0, 2.0):  # far away: both bounds active
        assert u[0] == pytest.approx(thrust_max) and np.all(np.abs(mxy[:2]) > sb - 1e-6)
    p, t = tilt_references(mxy[0], mxy[1], 0.0, tilt)
    assert u[1] == pytest.approx(float(p), abs=1e-5) and u[2] == pytest.approx(float(t), abs=1e-5)


def test_constrained_equals_unconstrained_when_no_bound_is_active():
    y = np.zeros(12)
    r = np.r_[0.01, -0.02, 0.01, np.zeros(7)]
    a = ESSPC(mass=M, dt=0.02, constrained=True)
    b = ESSPC(mass=M, dt=0.02)
    # 1e-9: DAQP's exact solution of the unconstrained optimum against the closed form
    np.testing.assert_allclose(a.step(a.init(), y, r)[0], b.step(b.init(), y, r)[0], atol=1e-9)


def test_constrained_batch_and_non_finite_input():
    law = ESSPC(mass=M, dt=0.02, constrained=True)
    y = np.zeros((2, 12))
    y[1, 0] = np.nan
    u, _ = law.step(law.init(), y, np.r_[0.5, 0.5, 0.2, np.zeros(7)])
    assert np.all(np.isfinite(u[0])) and np.isnan(u[1, 1])
