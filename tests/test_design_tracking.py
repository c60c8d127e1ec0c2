"""Reference tracking: tracking_gains (000's G, 004's Nx/Nu), reference_gain (000's F), 001's P.

Sign: rotorlab's K is for u = -K x. Reference 000 writes u = K x and computes
``K = -dlqr(A, B, Q, R)``, so 000's K is the negative of rotorlab's K; its formulas are
rewritten below with ``K000 = -K``.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st

from rotorlab.design import (
    TrackingGains,
    feedforward_gain,
    lqr,
    reference_gain,
    tracking_gains,
)
from rotorlab.errors import (
    DimensionError,
    DomainError,
    InvalidNamesError,
    RankDeficientTrackingError,
)
from rotorlab.linear import StateSpace

# Reference 000, "reference tracking" worked example (discrete, dt = 1 sample).
A000 = np.array([[1.0, 1.0], [0.0, 0.5]])
B000 = np.array([[0.0], [1.0]])
C000 = np.array([[1.0, 0.1]])
D000 = np.array([[0.1]])
SYS000 = StateSpace(A000, B000, C000, D000, dt=1.0)


def _dlqr_scipy(A, B, Q, R):
    P = sla.solve_discrete_are(A, B, Q, R)
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def test_000_reference_gain_gives_unit_static_gain():
    """000: Q = I, R = 2, F = ((C + D K) E + D)^+ gives a static gain 1 to 1e-12."""
    Q, R = np.eye(2), 2.0 * np.eye(1)
    K = lqr(SYS000, Q, R).K
    # Oracle: scipy's DARE; Riccati solvers agree to ~1e-12 relative on this 2x2 case.
    np.testing.assert_allclose(K, _dlqr_scipy(A000, B000, Q, R), rtol=1e-10)
    F = reference_gain(SYS000, K)
    # 000's MATLAB, with K000 = -K:  E = -(A + B K000 - I) \ B;  X = (C + D K000) E + D.
    K000 = -K
    E = -np.linalg.solve(A000 + B000 @ K000 - np.eye(2), B000)
    X = (C000 + D000 @ K000) @ E + D000
    # 000 asserts norm(X F - I, Inf) < 1e-12.
    assert np.linalg.norm(X @ F - np.eye(1), np.inf) < 1e-12
    # And the closed loop u = -K x + F r settles at y = r (static gain 1, 1e-12).
    x_ss = np.linalg.solve(np.eye(2) - A000 + B000 @ K, B000 @ F)
    y_ss = (C000 - D000 @ K) @ x_ss + D000 @ F
    assert abs(y_ss[0, 0] - 1.0) < 1e-12


def test_000_G_parametrised_tracking_converges_to_each_reference():
    """000: R = 20, u = u_e - K (x - x_e) with (x_e, u_e) = G r; r = 1.2, 0.8, -0.3."""
    K = lqr(SYS000, np.eye(2), 20.0 * np.eye(1)).K
    gains = tracking_gains(SYS000)
    # 000's G = W \ [0; I] with the square W = [A - I, B; C, D].
    W = np.block([[A000 - np.eye(2), B000], [C000, D000]])
    G = np.linalg.solve(W, np.vstack([np.zeros((2, 1)), np.eye(1)]))
    np.testing.assert_allclose(np.vstack([gains.Nx, gains.Nu]), G, atol=1e-12)
    rho = np.max(np.abs(np.linalg.eigvals(A000 - B000 @ K)))
    assert rho < 0.6  # 0.578: the rate the tolerances below are built on

    x = np.array([1.0, 0.0])
    ys = []
    refs = []
    for k in range(1, 101):  # 000's loop: k = 1..100
        r = 1.2 if k < 15 else (0.8 if k < 40 else -0.3)
        x_e, u_e = gains.equilibrium([r])
        u = u_e - K @ (x - x_e)
        # 000 records C x_{k+1} + D u_k after the update; we record y_k = C x_k + D u_k.
        ys.append(float((C000 @ x + D000 @ u)[0]))
        refs.append(r)
        x = A000 @ x + B000 @ u
    ys_arr = np.array(ys)
    for first, last, r in ((1, 14, 1.2), (15, 39, 0.8), (40, 100, -0.3)):
        steps = last - first
        # Transients decay like rho^steps < 0.6^steps; 5 bounds the initial error times
        # the transient gain for these step sizes (|dr| <= 1.1 and x0 = [1, 0]); 1e-12
        # is the round-off floor once the transient is gone.
        tol = max(5.0 * 0.6**steps, 1e-12)
        assert abs(ys_arr[last - 1] - r) <= tol


def test_tracking_equilibrium_is_an_equilibrium_with_output_r():
    gains = tracking_gains(SYS000)
    for r in (1.2, 0.8, -0.3):
        x_e, u_e = gains.equilibrium([r])
        # Linear solve of a 3x3: round-off 1e-12.
        np.testing.assert_allclose(A000 @ x_e + B000 @ u_e, x_e, atol=1e-12)
        np.testing.assert_allclose(C000 @ x_e + D000 @ u_e, [r], atol=1e-12)


def test_continuous_tracking_gains():
    # First-order x' = -2 x + 3 u, y = x: equilibrium u = 2/3 r.
    g = tracking_gains(StateSpace([[-2.0]], [[3.0]]))
    np.testing.assert_allclose(g.Nx, [[1.0]], atol=1e-14)
    np.testing.assert_allclose(g.Nu, [[2.0 / 3.0]], atol=1e-14)
    # Double integrator p'' = u (A singular): W = [[A, B], [C, 0]] is still invertible.
    dbl = StateSpace([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]], outputs=["p"])
    g2 = tracking_gains(dbl)
    np.testing.assert_allclose(g2.Nx, [[1.0], [0.0]], atol=1e-14)
    np.testing.assert_allclose(g2.Nu, [[0.0]], atol=1e-14)
    assert g2.outputs == ("p",)


def test_wide_W_gives_the_minimum_norm_equilibrium():
    """More inputs than tracked outputs (004's 16 x 15 pseudo-inverse case)."""
    sys = StateSpace([[0.5]], [[1.0, 2.0]], [[1.0]], dt=0.1)
    g = tracking_gains(sys)
    W = np.array([[-0.5, 1.0, 2.0], [1.0, 0.0, 0.0]])
    rhs = np.array([[0.0], [1.0]])
    # x_e = r and u1 + 2 u2 = 0.5 r; the minimum-norm u is 0.5 r [1, 2] / 5.
    np.testing.assert_allclose(g.Nx, [[1.0]], atol=1e-14)
    np.testing.assert_allclose(g.Nu, [[0.1], [0.2]], atol=1e-14)
    np.testing.assert_allclose(np.vstack([g.Nx, g.Nu]), np.linalg.pinv(W) @ rhs, atol=1e-14)


def test_tall_W_of_full_column_rank_is_solved_exactly():
    """An uncontrolled integrator is tracked by its initial state: W is 4 x 3."""
    sys = StateSpace(np.diag([1.0, 0.5]), [[0.0], [1.0]], dt=0.1, outputs=["a", "b"])
    g = tracking_gains(sys)
    np.testing.assert_allclose(g.Nx, np.eye(2), atol=1e-14)
    np.testing.assert_allclose(g.Nu, [[0.0, 0.5]], atol=1e-14)


def test_tracking_a_subset_of_outputs():
    """004 eq. 10: C-hat, D-hat are the rows of the tracked outputs only."""
    sys = StateSpace([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], np.eye(2), outputs=["pos", "vel"])
    g = tracking_gains(sys, outputs=["pos"])
    assert g.outputs == ("pos",)
    np.testing.assert_allclose(g.Nx, [[1.0], [0.0]], atol=1e-14)
    # Both outputs: vel must be 0 at an equilibrium, so it cannot be tracked.
    with pytest.raises(RankDeficientTrackingError, match=r"\['vel'\]"):
        tracking_gains(sys)


def test_rank_deficient_tracking_names_the_outputs():
    # Two sensors of the same quantity: only their difference is out of reach.
    sys = StateSpace([[0.9]], [[1.0]], [[1.0], [1.0]], dt=0.1, outputs=["alt_baro", "alt_sonar"])
    with pytest.raises(RankDeficientTrackingError) as err:
        tracking_gains(sys)
    msg = str(err.value)
    assert "['alt_baro', 'alt_sonar']" in msg
    assert "rank 1 < 2" in msg
    # An output no input moves (a stable uncontrolled state) is named alone.
    sys2 = StateSpace(np.diag([0.5, 0.8]), [[1.0], [0.0]], dt=0.1, outputs=["moved", "stuck"])
    with pytest.raises(RankDeficientTrackingError, match=r"outputs \['stuck'\] cannot"):
        tracking_gains(sys2)
    # Tracking only the movable output works.
    g = tracking_gains(sys2, outputs=["moved"])
    np.testing.assert_allclose(g.Nu, [[0.5]], atol=1e-14)


def _random_stable_design(seed: int, n: int, m: int, dt: float | None):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    if dt is not None:
        A = A / (1.2 * np.max(np.abs(np.linalg.eigvals(A))) + 1e-9) * rng.uniform(0.5, 1.3)
    B = rng.normal(size=(n, m))
    C = rng.normal(size=(m, n))
    D = rng.normal(size=(m, m)) * 0.1 if dt is not None else np.zeros((m, m))
    sys = StateSpace(A, B, C, D, dt=dt)
    K = lqr(sys, np.eye(n), np.eye(m)).K
    return sys, K


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.integers(1, 6),
    st.integers(1, 3),
    st.sampled_from([None, 0.05]),
)
def test_reference_gain_equals_Nu_plus_K_Nx(seed, n, m, dt):
    """u = u_e - K (x - x_e) = -K x + (Nu + K Nx) r: the two parametrisations agree."""
    m = min(m, n)
    sys, K = _random_stable_design(seed, n, m, dt)
    try:
        g = tracking_gains(sys)
    except RankDeficientTrackingError:
        with pytest.raises(RankDeficientTrackingError):
            reference_gain(sys, K)
        return
    W = np.block(
        [
            [sys.A - (np.eye(n) if dt else 0.0), sys.B],
            [sys.C, sys.D],
        ]
    )
    cond = np.linalg.cond(W)
    if cond > 1e8:
        return  # nearly singular static gain: both answers lose most digits
    F = reference_gain(sys, K)
    # Two different linear solves of conditioning cond(W): 1e3 * eps * cond, relative to
    # the largest term summed: Nu + K Nx cancels when K is large (hypothesis found seed
    # 152: |K| 1270, |K Nx| 1450 against |F| 1.4, a 1e-11 difference at cond(W) = 10).
    scale = max(1.0, np.linalg.norm(F), np.linalg.norm(K) * np.linalg.norm(g.Nx))
    tol = 1e3 * np.finfo(float).eps * cond * scale
    np.testing.assert_allclose(F, g.Nu + K @ g.Nx, rtol=0, atol=tol)
    if dt is None:
        # 001's P = (C (B K - A)^-1 B)^-1 is the same gain for D = 0 continuous systems.
        np.testing.assert_allclose(feedforward_gain(sys, K), F, rtol=0, atol=tol)


def test_reference_and_feedforward_errors():
    sys = StateSpace([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]])
    with pytest.raises(DomainError, match="outside Re"):
        reference_gain(sys, [[-1.0, 1.0]])  # A - B K unstable
    with pytest.raises(DomainError, match="discrete"):
        feedforward_gain(SYS000, [[0.1, 0.3]])
    with pytest.raises(DomainError, match="D is nonzero"):
        feedforward_gain(sys.replace(D=[[1.0]]), [[1.0, 2.0]])
    two = sys.replace(C=np.eye(2), D=np.zeros((2, 1)), outputs=["p", "v"])
    with pytest.raises(DimensionError, match="as many tracked outputs as inputs"):
        feedforward_gain(two, [[1.0, 2.0]])
    with pytest.raises(RankDeficientTrackingError, match=r"\['p', 'v'\]"):
        reference_gain(two, [[1.0, 2.0]])
    with pytest.raises(InvalidNamesError):
        tracking_gains(two, outputs="p")  # type: ignore[arg-type]
    with pytest.raises(InvalidNamesError):
        tracking_gains(two, outputs=["speed"])
    with pytest.raises(DimensionError):
        reference_gain(sys, [[1.0]])  # K of the wrong shape


def test_tracking_gains_validation():
    g = TrackingGains(Nx=[[1.0], [0.0]], Nu=[[0.5]], outputs=("y",))
    assert not g.Nx.flags.writeable
    x_e, u_e = g.equilibrium([2.0])
    np.testing.assert_array_equal(x_e, [2.0, 0.0])
    np.testing.assert_array_equal(u_e, [1.0])
    with pytest.raises(DimensionError):
        TrackingGains(Nx=[[1.0, 0.0]], Nu=[[0.5]], outputs=("y",))
    with pytest.raises(InvalidNamesError):
        TrackingGains(Nx=[[1.0, 0.0]], Nu=[[0.5, 0.1]], outputs=("y", "y"))
    with pytest.raises(DimensionError):
        g.equilibrium([1.0, 2.0])
