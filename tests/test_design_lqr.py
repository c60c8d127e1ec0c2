"""Tests for rotorlab.design.lqr: lqr, lqr_finite, lqi (and the shared weight checks).

Oracles: closed forms, python-control (``control.lqr`` / ``control.dlqr``), and the
recursion of reference 000 written out independently here.
"""

from __future__ import annotations

import importlib
import itertools

import control
import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from rotorlab.design import FiniteHorizonLQR, LQIDesign, LQRDesign, lqi, lqr, lqr_finite
from rotorlab.design._checks import unstable_uncontrollable_modes
from rotorlab.errors import (
    DimensionError,
    DomainError,
    InvalidOptionError,
    InvalidWeightError,
    NonFiniteError,
    NotDetectableError,
    NotStabilizableError,
    RiccatiError,
)
from rotorlab.linear import StateSpace, controllability, is_stabilizable, is_stable_eigenvalue

# The module (the package attribute ``rotorlab.design.lqr`` is the function), for monkeypatch.
lqr_module = importlib.import_module("rotorlab.design.lqr")

SEEDS = st.integers(min_value=0, max_value=2**32 - 1)

# Reference 000, "Reference tracking" slides: the worked example.
A000 = np.array([[1.0, 1.0], [0.0, 0.5]])
B000 = np.array([[0.0], [1.0]])
C000 = np.array([[1.0, 0.1]])
D000 = np.array([[0.1]])


def sys000() -> StateSpace:
    return StateSpace(A000, B000, C000, D000, dt=1.0)


# --------------------------------------------------------------------------- closed forms
@pytest.mark.parametrize(("q", "r"), [(1.0, 1.0), (4.0, 0.25), (10.0, 3.0), (1e-3, 50.0)])
def test_scalar_continuous_lqr_closed_form(q: float, r: float) -> None:
    # x' = u (A = 0, B = 1): the CARE -P^2 / R + Q = 0 gives P = sqrt(Q R), K = sqrt(Q / R).
    d = lqr(StateSpace([[0.0]], [[1.0]]), q, r)
    # 1e-12 relative: a 1x1 Schur solve is exact up to a few roundings.
    assert d.P[0, 0] == pytest.approx(np.sqrt(q * r), rel=1e-12)
    assert d.K[0, 0] == pytest.approx(np.sqrt(q / r), rel=1e-12)
    assert d.poles[0].real == pytest.approx(-np.sqrt(q / r), rel=1e-12)


def test_double_integrator_closed_form() -> None:
    # x1' = x2, x2' = u, Q = I, R = 1: K = [1, sqrt(3)], P = [[sqrt3, 1], [1, sqrt3]].
    d = lqr(StateSpace([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]]), np.eye(2), 1.0)
    # 1e-12: the closed form is exact and the 2x2 solve loses only a few ulps.
    np.testing.assert_allclose(d.K, [[1.0, np.sqrt(3.0)]], rtol=1e-12)
    np.testing.assert_allclose(d.P, [[np.sqrt(3), 1.0], [1.0, np.sqrt(3)]], rtol=1e-12)
    np.testing.assert_allclose(
        np.sort_complex(d.poles), np.sort_complex(np.roots([1, np.sqrt(3), 1])), rtol=1e-12
    )
    assert d.riccati_residual < 1e-14  # round-off on O(1) numbers


@pytest.mark.parametrize(("a", "b", "q", "r"), [(1.2, 0.5, 1.0, 2.0), (0.3, 2.0, 5.0, 0.1)])
def test_scalar_dare_closed_form(a: float, b: float, q: float, r: float) -> None:
    # p = q + a^2 p - a^2 b^2 p^2 / (r + b^2 p)  <=>  b^2 p^2 + (r (1 - a^2) - q b^2) p - q r = 0
    c = r * (1 - a * a) - q * b * b
    p = (-c + np.sqrt(c * c + 4 * b * b * q * r)) / (2 * b * b)
    d = lqr(StateSpace([[a]], [[b]], dt=0.1), q, r)
    # 1e-12: quadratic formula (no cancellation for these values) vs a 1x1 solver.
    assert d.P[0, 0] == pytest.approx(p, rel=1e-12)
    assert d.K[0, 0] == pytest.approx(a * b * p / (r + b * b * p), rel=1e-12)
    assert abs(d.poles[0]) < 1


# --------------------------------------------------------------------------- reference 000
@pytest.mark.parametrize("r", [2.0, 20.0])
def test_reference_000_dlqr_gains(r: float) -> None:
    # 000 "Reference tracking" slides: Q = I, R = 2 (and R = 20), K = -dlqr(A, B, Q, R, 0).
    d = lqr(sys000(), np.eye(2), r)
    K_ctl, P_ctl, _ = control.dlqr(A000, B000, np.eye(2), r)
    # 1e-12: both call SciPy's DARE solver on the same data.
    np.testing.assert_allclose(d.K, K_ctl, rtol=1e-12)
    np.testing.assert_allclose(d.P, P_ctl, rtol=1e-12)
    K_000 = -d.K  # reference 000's sign: u = K x, A + B K stable
    assert np.all(np.abs(np.linalg.eigvals(A000 + B000 @ K_000)) <= 1 - 1e-7)  # 000's assert


def test_reference_000_finite_horizon_recursion() -> None:
    # 000 "Finite horizon LQR": P_k = Q + A^T (I + P_{k+1} B R^-1 B^T)^-1 P_{k+1} A, P_N = Qf,
    # K_k(000) = -R^-1 B^T (I + P_{k+1} B R^-1 B^T)^-1 P_{k+1} A, written out literally.
    Q, R, Qf, N = np.eye(2), np.array([[2.0]]), np.diag([5.0, 0.0]), 30
    d = lqr_finite(sys000(), Q, R, Qf, N)
    Rinv = np.linalg.inv(R)
    P = Qf
    for k in range(N - 1, -1, -1):
        Minv = np.linalg.inv(np.eye(2) + P @ B000 @ Rinv @ B000.T)
        K000 = -Rinv @ B000.T @ Minv @ P @ A000
        P = Q + A000.T @ Minv @ P @ A000
        # 1e-10 relative: two algebraically equal recursions, errors grow mildly over 30 steps.
        np.testing.assert_allclose(d.K[k], -K000, rtol=1e-10)
        np.testing.assert_allclose(d.P[k], P, rtol=1e-10)
    np.testing.assert_array_equal(d.P[N], Qf)
    assert d.K.shape == (N, 1, 2) and d.P.shape == (N + 1, 2, 2)
    assert isinstance(d, FiniteHorizonLQR)


def test_finite_horizon_converges_to_lqr() -> None:
    K_inf = lqr(sys000(), np.eye(2), 20.0).K
    errors = [
        np.linalg.norm(lqr_finite(sys000(), np.eye(2), 20.0, np.zeros((2, 2)), h).K[0] - K_inf)
        for h in (2, 5, 10, 20, 80)
    ]
    assert all(e1 < e0 for e0, e1 in itertools.pairwise(errors[:4]))  # strictly shrinking
    # 1e-12: the recursion contracts geometrically; by 80 steps only round-off is left.
    assert errors[-1] < 1e-12 * np.linalg.norm(K_inf)


def test_finite_horizon_cost_is_attained() -> None:
    # Simulating the time-varying law gives exactly the cost x0^T P_0 x0.
    rng = np.random.default_rng(3)
    A, B = rng.standard_normal((4, 4)), rng.standard_normal((4, 2))
    Q, R, Qf = np.eye(4), np.diag([1.0, 3.0]), 2 * np.eye(4)
    d = lqr_finite(StateSpace(A, B, dt=0.1), Q, R, Qf, 12)
    x0 = rng.standard_normal(4)
    x, J = x0, 0.0
    for k in range(12):
        u = -d.K[k] @ x
        J += x @ Q @ x + u @ R @ u
        x = A @ x + B @ u
    J += x @ Qf @ x
    # 1e-9 relative: same arithmetic along two paths, A has spectral radius ~2 over 12 steps.
    assert J == pytest.approx(x0 @ d.P[0] @ x0, rel=1e-9)


def test_finite_horizon_errors() -> None:
    with pytest.raises(DomainError, match="discrete"):
        lqr_finite(StateSpace(A000, B000), np.eye(2), 1.0, np.eye(2), 10)
    for bad in (0, -3, 2.5, True):
        with pytest.raises(InvalidOptionError, match="positive integer"):
            lqr_finite(sys000(), np.eye(2), 1.0, np.eye(2), bad)  # type: ignore[arg-type]
    with pytest.raises(InvalidWeightError, match=r"Qf .*positive semidefinite"):
        lqr_finite(sys000(), np.eye(2), 1.0, -np.eye(2), 10)


# --------------------------------------------------------------------------- cross term
@pytest.mark.parametrize("dt", [None, 0.05])
def test_cross_weight_matches_python_control(dt: float | None) -> None:
    rng = np.random.default_rng(11)
    A, B = rng.standard_normal((5, 5)), rng.standard_normal((5, 2))
    Q, R = np.eye(5) * 2, np.diag([1.0, 2.0])
    N = 0.2 * rng.standard_normal((5, 2))
    d = lqr(StateSpace(A, B, dt=dt), Q, R, N)
    K_ctl, P_ctl, _ = (control.lqr if dt is None else control.dlqr)(A, B, Q, R, N)
    # 1e-9 relative: same SciPy solver; our symmetrization of P changes ~eps * cond(P).
    np.testing.assert_allclose(d.K, K_ctl, rtol=1e-9, atol=1e-9 * np.abs(K_ctl).max())
    np.testing.assert_allclose(d.P, P_ctl, rtol=1e-9, atol=1e-9 * np.abs(P_ctl).max())


def test_cross_weight_joint_weight_must_be_semidefinite() -> None:
    with pytest.raises(InvalidWeightError, match=r"\[\[Q, N\], \[N\^T, R\]\]"):
        lqr(StateSpace(A000, B000), np.eye(2), 1.0, [[2.0], [0.0]])


def test_cross_weight_detectability_uses_effective_weight() -> None:
    # Q - N R^-1 N^T = diag(0, 1) and A - B R^-1 N^T = diag(1, -1): the unstable mode at 1
    # (state x0) is unweighted, although Q = I alone weights every state.
    sys = StateSpace([[2.0, 0.0], [0.0, -1.0]], [[1.0], [0.0]])
    with pytest.raises(NotDetectableError, match=r"Q - N R\^-1 N\^T.*\['x0'\]"):
        lqr(sys, np.diag([1.0, 1.0]), 1.0, [[1.0], [0.0]])


# --------------------------------------------------------------------------- LQI
def _augmented(A, B, C, D, dt):  # type: ignore[no-untyped-def]
    """The 000 (discrete) / 001 (continuous) augmentation, written by hand."""
    n, q = A.shape[0], C.shape[0]
    if dt is None:  # z' = y - r
        Aa = np.block([[A, np.zeros((n, q))], [C, np.zeros((q, q))]])
        Ba = np.vstack([B, D])
    else:  # z+ = z + r - y
        Aa = np.block([[A, np.zeros((n, q))], [-C, np.eye(q)]])
        Ba = np.vstack([B, -D])
    return Aa, Ba


@pytest.mark.parametrize("dt", [None, 1.0])
def test_lqi_matches_python_control_on_augmented_matrices(dt: float | None) -> None:
    sys = StateSpace(A000, B000, C000, D000, dt=dt, outputs=["y"])
    Q, R = np.diag([1.0, 1.0, 0.5]), 2.0
    d = lqi(sys, Q, R)
    Aa, Ba = _augmented(A000, B000, C000, D000, dt)
    K_ctl, P_ctl, _ = (control.lqr if dt is None else control.dlqr)(Aa, Ba, Q, R)
    # 1e-10: same SciPy solver on the same augmented matrices.
    np.testing.assert_allclose(d.K, K_ctl, rtol=1e-10)
    np.testing.assert_allclose(d.P, P_ctl, rtol=1e-10)
    np.testing.assert_array_equal(d.K, np.hstack([d.Kx, d.Kz]))
    assert d.outputs == ("y",) and d.augmented.states == ("x0", "x1", "z_y")
    assert isinstance(d, LQIDesign)


def test_lqi_discrete_rejects_constant_input_disturbance() -> None:
    # 000 "Integral action": y -> r for constant r and a constant disturbance d.
    d = lqi(sys000(), np.eye(3), 2.0)
    x, z = np.zeros(2), np.zeros(1)
    r, dist = 1.2, 0.01
    for _ in range(400):
        u = -d.Kx @ x - d.Kz @ z
        y = C000 @ x + D000 @ (u + dist)
        x, z = A000 @ x + B000 @ (u + dist), z + r - y
    u = -d.Kx @ x - d.Kz @ z
    y = C000 @ x + D000 @ (u + dist)
    # 1e-9: closed-loop spectral radius < 0.75, so 400 steps leave round-off only.
    assert abs(y[0] - r) < 1e-9


def test_lqi_continuous_rejects_constant_input_disturbance() -> None:
    # Double integrator p'' = u + d tracking p = r, simulated exactly (matrix exponential).
    A, B, C = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]])
    d = lqi(StateSpace(A, B, C, outputs=["p"]), np.eye(3), 1.0, outputs=["p"])
    Aa, Ba = _augmented(A, B, C, np.zeros((1, 1)), None)
    Acl = Aa - Ba @ d.K
    # exogenous w = [r, d]: z' gets -r, the plant gets B d
    Bw = np.hstack([np.vstack([np.zeros((2, 1)), [[-1.0]]]), np.vstack([B, [[0.0]]])])
    h = 0.2
    Phi = scipy.linalg.expm(np.block([[Acl, Bw], [np.zeros((2, 5))]]) * h)
    xi, w = np.zeros(3), np.array([0.7, -0.3])
    for _ in range(400):
        xi = Phi[:3, :3] @ xi + Phi[:3, 3:] @ w
    # 1e-8: slowest closed-loop pole ~ -0.6 rad/s over 80 s leaves ~1e-20 of the transient;
    # the expm and 400 products add round-off.
    assert abs(C @ xi[:2] - w[0])[0] < 1e-8


def test_lqi_subset_of_outputs_and_untrackable() -> None:
    sys = StateSpace(A000, B000, [[1.0, 0.0], [0.0, 1.0]], dt=1.0, outputs=["p", "v"])
    d = lqi(sys, np.eye(3), 1.0, outputs=["p"])
    assert d.Kz.shape == (1, 1) and d.outputs == ("p",)
    # Two integrators, one input: one integrator mode at z = 1 cannot be driven.
    with pytest.raises(NotStabilizableError, match="at most as many outputs as there are inputs"):
        lqi(sys, np.eye(4), 1.0)


# --------------------------------------------------------------------------- oracles
def random_lqr_problem(seed: int, discrete: bool):
    """A random stabilizable/detectable problem with 1..15 states, 1..4 inputs."""
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, 16)), int(rng.integers(1, 5))
    A = rng.standard_normal((n, n)) / np.sqrt(n)
    if discrete:
        A *= rng.uniform(0.5, 1.5) / max(np.abs(np.linalg.eigvals(A)).max(), 1e-3)
    B = rng.standard_normal((n, m))
    if rng.random() < 0.5:  # positive definite state weight
        F = rng.standard_normal((n, n))
        Q = F @ F.T / n + 0.1 * np.eye(n)
    else:  # semidefinite: output weighting C^T C, rank p
        C = rng.standard_normal((int(rng.integers(1, 5)), n))
        Q = C.T @ C
    G = rng.standard_normal((m, m))
    R = G @ G.T / m + 0.2 * np.eye(m)
    sys = StateSpace(A, B, dt=0.1 if discrete else None)
    # Reject ill-conditioned draws explicitly: modes near the stability boundary, nearly
    # uncontrollable unstable modes, nearly unobservable unstable modes (solvers lose
    # digits there, and the comparison would test conditioning, not correctness).
    lam = np.linalg.eigvals(A)
    dist = np.abs(lam.real) if not discrete else np.abs(np.abs(lam) - 1)
    assume(dist.min() > 1e-3)
    assume(controllability(sys, pbh_tol=1e-4).unstable_modes.size == 0)
    w, V = np.linalg.eigh(Q)
    Qh = np.sqrt(np.clip(w, 0, None))[:, None] * V.T
    assume(controllability(StateSpace(A.T, Qh.T, dt=sys.dt), pbh_tol=1e-4).unstable_modes.size == 0)
    return sys, Q, R


def _check_against_control(sys: StateSpace, Q: np.ndarray, R: np.ndarray) -> None:
    fn = control.lqr if sys.dt is None else control.dlqr
    K_ctl, P_ctl, _ = fn(sys.A, sys.B, Q, R)
    # Reject ill-conditioned draws: gains above 1e3 on O(1) data mean a nearly
    # uncontrollable (mostly single-input, 12+ state) pair whose Riccati solution is only
    # accurate to ~eps * ||K||^2 whichever solver is used.
    assume(np.linalg.cond(P_ctl) < 1e10 and np.abs(K_ctl).max() < 1e3)
    d = lqr(sys, Q, R)
    # 1e-8 relative (to the largest entry): both run SciPy's Schur solver on identical
    # data; we symmetrize P and solve for K from it, which moves results by ~eps * cond.
    np.testing.assert_allclose(d.K, K_ctl, rtol=1e-8, atol=1e-8 * np.abs(K_ctl).max())
    np.testing.assert_allclose(d.P, P_ctl, rtol=1e-8, atol=1e-8 * np.abs(P_ctl).max())
    assert np.all(is_stable_eigenvalue(d.poles, sys.dt))
    # 2e-9: the worst relative residual seen over 600 seeded draws that pass the filter
    # above was 3.2e-10 (typical 1e-14); the bound keeps a 6x margin.
    assert d.riccati_residual < 2e-9


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(SEEDS)
def test_lqr_matches_python_control_lqr(seed: int) -> None:
    _check_against_control(*random_lqr_problem(seed, discrete=False))


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(SEEDS)
def test_lqr_matches_python_control_dlqr(seed: int) -> None:
    _check_against_control(*random_lqr_problem(seed, discrete=True))


@settings(max_examples=80, deadline=None)
@given(SEEDS, st.booleans())
def test_stabilizability_screen_agrees_with_pbh(seed: int, discrete: bool) -> None:
    # A = T [[A11, A12], [0, A22]] T^T, B = T [B1; 0]: the modes of A22 are uncontrollable.
    rng = np.random.default_rng(seed)
    n1, n2, m = int(rng.integers(1, 7)), int(rng.integers(0, 4)), int(rng.integers(1, 3))
    A11 = rng.standard_normal((n1, n1))
    A22 = rng.standard_normal((n2, n2)) * rng.uniform(0.2, 2.0)
    if n2 and rng.random() < 0.3:  # a repeated eigenvalue shared with the controllable part
        lam = (
            float(np.real(np.linalg.eigvals(A11))[0])
            if np.isreal(np.linalg.eigvals(A11)[0])
            else 1.5
        )
        A22 = lam * np.eye(n2)
    A = np.block([[A11, rng.standard_normal((n1, n2))], [np.zeros((n2, n1)), A22]])
    B = np.vstack([rng.standard_normal((n1, m)), np.zeros((n2, m))])
    T = np.linalg.qr(rng.standard_normal((n1 + n2, n1 + n2)))[0]
    A, B = T @ A @ T.T, T @ B
    dt = 0.1 if discrete else None
    lam = np.linalg.eigvals(A)
    dist = np.abs(lam.real) if dt is None else np.abs(np.abs(lam) - 1)
    assume(dist.min() > 1e-3)  # keep eigenvalues off the boundary: the verdict is crisp
    fast = unstable_uncontrollable_modes(A, B, dt).size == 0
    assert fast == is_stabilizable(StateSpace(A, B, dt=dt))


# --------------------------------------------------------------------------- bad inputs
def test_bad_shapes() -> None:
    sys = StateSpace(A000, B000)
    with pytest.raises(DimensionError, match=r"Q \(state weight\) must have shape \(2, 2\)"):
        lqr(sys, np.eye(3), 1.0)
    with pytest.raises(DimensionError, match=r"np\.diag"):
        lqr(sys, [1.0, 1.0], 1.0)
    with pytest.raises(DimensionError, match=r"scalar is accepted only when the size is 1"):
        lqr(sys, 1.0, 1.0)
    with pytest.raises(DimensionError, match=r"R \(input weight\) must have shape \(1, 1\)"):
        lqr(sys, np.eye(2), np.eye(2))
    with pytest.raises(DimensionError, match=r"N .*must have shape \(2, 1\)"):
        lqr(sys, np.eye(2), 1.0, np.zeros((1, 2)))
    with pytest.raises(TypeError, match="StateSpace"):
        lqr((A000, B000), np.eye(2), 1.0)  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_weights(bad: float) -> None:
    with pytest.raises(NonFiniteError, match=r"Q has a non-finite entry at index \(0, 1\)"):
        lqr(StateSpace(A000, B000), [[1.0, bad], [bad, 1.0]], 1.0)


def test_non_symmetric_q() -> None:
    with pytest.raises(InvalidWeightError, match=r"Q must be symmetric: Q\[0, 1\] = 0\.5"):
        lqr(StateSpace(A000, B000), [[1.0, 0.5], [0.0, 1.0]], 1.0)


def test_round_off_asymmetry_is_accepted() -> None:
    Q = np.array([[1.0, 0.3], [0.3 * (1 + 1e-14), 1.0]])
    d = lqr(StateSpace(A000, B000), Q, 1.0)
    ref = lqr(StateSpace(A000, B000), np.array([[1.0, 0.3], [0.3, 1.0]]), 1.0)
    # 1e-12: a 1e-14 asymmetry, halved by symmetrizing, perturbs K by about that much.
    np.testing.assert_allclose(d.K, ref.K, rtol=1e-12)


def test_indefinite_q() -> None:
    with pytest.raises(
        InvalidWeightError, match=r"Q .*positive semidefinite: its smallest eigenvalue is -1"
    ):
        lqr(StateSpace(A000, B000), np.diag([1.0, -1.0]), 1.0)


def test_singular_r() -> None:
    sys = StateSpace(A000, np.eye(2))
    with pytest.raises(InvalidWeightError, match=r"R .*must be positive definite"):
        lqr(sys, np.eye(2), [[1.0, 1.0], [1.0, 1.0]])
    with pytest.raises(
        # R must be definite: the message says so for a negative eigenvalue too (issue 19)
        InvalidWeightError,
        match=r"R .*positive definite: its smallest eigenvalue is -0\.3",
    ):
        lqr(sys, np.eye(2), np.diag([1.0, -0.3]))


@pytest.mark.parametrize("dt", [None, 0.1])
def test_uncontrollable_unstable_mode(dt: float | None) -> None:
    # The mode at 2 (continuous: Re > 0; discrete: |z| > 1) is not reached by B.
    sys = StateSpace([[-0.5, 0.0], [0.0, 2.0]], [[1.0], [0.0]], dt=dt)
    with pytest.raises(NotStabilizableError, match=r"not stabilizable: the eigenvalue\(s\) \[2\]"):
        lqr(sys, np.eye(2), 1.0)


def test_uncontrollable_repeated_mode() -> None:
    # A = I, one input: the eigenvalue 1 has a two-dimensional eigenspace and one input
    # direction, so one copy is uncontrollable although no eigenvector is orthogonal to B.
    with pytest.raises(NotStabilizableError, match=r"\[1\]"):
        lqr(StateSpace(np.eye(2), [[1.0], [1.0]]), np.eye(2), 1.0)


def test_uncontrollable_stable_mode_is_fine() -> None:
    d = lqr(StateSpace([[-0.5, 0.0], [0.0, 2.0]], [[0.0], [1.0]]), np.eye(2), 1.0)
    # -0.5 stays a closed-loop pole (untouched); 1e-12: exact zero coupling.
    assert np.min(np.abs(d.poles - (-0.5))) < 1e-12


@pytest.mark.parametrize("dt", [None, 0.1])
def test_undetectable_unstable_mode(dt: float | None) -> None:
    sys = StateSpace([[2.0, 0.0], [0.0, 0.5]], np.eye(2), dt=dt, states=["tilt", "rate"])
    with pytest.raises(
        NotDetectableError, match=r"not detectable.*weight those states in Q.*'tilt'"
    ):
        lqr(sys, np.diag([0.0, 1.0]), np.eye(2))


def test_marginal_unweighted_mode_is_not_detectable() -> None:
    # Double integrator weighting only the velocity: the position mode at s = 0 is unseen.
    with pytest.raises(NotDetectableError, match=r"\['x0'\]"):
        lqr(StateSpace([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]]), np.diag([0.0, 1.0]), 1.0)


def test_result_is_frozen() -> None:
    d = lqr(sys000(), np.eye(2), 2.0)
    assert isinstance(d, LQRDesign) and d.dt == 1.0 and d.inputs == ("u0",)
    with pytest.raises(ValueError, match="read-only"):
        d.K[0, 0] = 1.0
    with pytest.raises(AttributeError):
        d.K = np.zeros((1, 2))  # type: ignore[misc]


# --------------------------------------------------------------------------- solver checks
@pytest.mark.parametrize("dt", [None, 0.1])
def test_lean_solver_matches_scipy_with_cross_term(dt: float | None) -> None:
    rng = np.random.default_rng(21)
    n, m = 9, 3
    A, B = rng.standard_normal((n, n)), 10.0 ** rng.uniform(-2, 2, size=(n, m))  # unbalanced
    Q, R = np.diag(10.0 ** rng.uniform(-2, 2, n)), np.diag([1.0, 0.1, 10.0])
    N = 0.01 * rng.standard_normal((n, m))
    P = lqr_module._solve_are(A, B, Q, R, N, dt)
    ref = (scipy.linalg.solve_continuous_are if dt is None else scipy.linalg.solve_discrete_are)(
        A, B, Q, R, None, N
    )
    # 1e-9 relative: the same algorithm (balanced extended pencil, ordered QZ); SciPy's
    # LU-based back substitution vs our solve differ by ~eps * cond(U00).
    np.testing.assert_allclose(P, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


def test_garbage_solution_raises_riccati_error(monkeypatch: pytest.MonkeyPatch) -> None:
    good = lqr(sys000(), np.eye(2), 2.0).P
    monkeypatch.setattr(lqr_module, "_solve_are", lambda *args: 1.5 * good)
    with pytest.raises(RiccatiError, match="relative residual"):
        lqr(sys000(), np.eye(2), 2.0)


def test_non_stabilizing_solution_raises_riccati_error(monkeypatch: pytest.MonkeyPatch) -> None:
    # P = 0 solves the CARE of x' = x with Q = 0 ... but Q = 0 is caught as undetectable,
    # so take the anti-stabilizing solution of x' = -x, Q = 0 (P = -2 r): residual 0, and
    # A - B K = -1 + 2 = +1 is unstable.
    sys = StateSpace([[-1.0]], [[1.0]])
    monkeypatch.setattr(lqr_module, "_solve_are", lambda *args: np.array([[-2.0]]))
    with pytest.raises(RiccatiError, match="non-stabilizing"):
        lqr(sys, 0.0, 1.0)


def test_solver_failure_raises_riccati_error(monkeypatch: pytest.MonkeyPatch) -> None:
    def fail(*args: object) -> np.ndarray:
        raise np.linalg.LinAlgError("singular basis")

    monkeypatch.setattr(lqr_module, "_solve_are", fail)
    with pytest.raises(RiccatiError, match=r"solver failed.*singular basis"):
        lqr(sys000(), np.eye(2), 2.0)
