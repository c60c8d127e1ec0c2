"""Pole placement (place, acker, observer_gain) and the pole patterns of reference 001.

Oracles: python-control's ``place`` (Tits-Yang through scipy) and ``scipy.signal.place_poles``
(KNV0) on random controllable systems drawn by hypothesis, closed forms for small cases.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment

from rotorlab.design import acker, faster_poles, observer_gain, place, poles_on_arc
from rotorlab.design.placement import _mp_pole_errors, _tolerances
from rotorlab.errors import (
    InvalidOptionError,
    NonFiniteError,
    ParameterError,
    PolePlacementError,
)
from rotorlab.linear import StateSpace, ctrb

EPS = np.finfo(float).eps

# The oracles (python-control, scipy) warn when the robustness iteration stops early;
# that is not a placement error (the poles are still placed) and place() verifies them.
oracle_warning = pytest.mark.filterwarnings("ignore:Convergence was not reached:UserWarning")

# scipy's robust assignment computes K by a least-squares fit through the eigenvector
# matrix, so the achieved poles carry an error that grows with the eigenvector condition
# number kappa(V) of the closed loop. Over 1500 random systems of this distribution with
# kappa(V) <= 1e3 the largest relative pole error (and relative characteristic-polynomial
# coefficient error) was 6e-7; 1e-5 leaves a 15x margin. Worse-conditioned draws are only
# checked against the oracle, not against an absolute accuracy.
POLE_RTOL = 1e-5
KAPPA_MAX = 1e3


def _random_case(seed: int, n: int, m: int, pairs: int):
    """A random system with Gaussian A, B and distinct stable poles (``pairs`` complex)."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    B = rng.normal(size=(n, m))
    pairs = min(pairs, n // 2)
    real = rng.uniform(-4.0, -0.5, n - 2 * pairs)
    cplx = rng.uniform(-4.0, -0.5, pairs) + 1j * rng.uniform(0.2, 3.0, pairs)
    return A, B, np.concatenate([real, cplx, cplx.conj()])


def _matched_error(achieved: np.ndarray, wanted: np.ndarray) -> float:
    """Largest |achieved - wanted| after a one-to-one matching (robust to sort ties)."""
    cost = np.abs(achieved[:, None] - wanted[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].max())


def _check_placed(M: np.ndarray, wanted: np.ndarray) -> None:
    lam, V = np.linalg.eig(M)
    if np.linalg.cond(V) > KAPPA_MAX:
        return
    scale = np.max(np.abs(wanted))
    assert _matched_error(lam, wanted) <= POLE_RTOL * scale
    got_poly = np.real(np.poly(M))
    want_poly = np.real(np.poly(wanted))
    assert np.max(np.abs(got_poly - want_poly)) <= POLE_RTOL * np.max(np.abs(want_poly))


cases = st.tuples(
    st.integers(0, 2**32 - 1),  # seed
    st.integers(1, 10),  # states
    st.integers(1, 3),  # inputs
    st.integers(0, 5),  # complex pairs (capped at n // 2)
)


@oracle_warning
@settings(max_examples=100, deadline=None)
@given(cases)
def test_place_matches_python_control_and_places_the_poles(case):
    seed, n, m, pairs = case
    A, B, p = _random_case(seed, n, m, pairs)
    sys = StateSpace(A, B)
    K_ref = control.place(A, B, p)  # python-control: scipy place_poles, method YT
    try:
        K = place(sys, p, method="YT")
    except PolePlacementError:
        # place() refuses only when the achieved poles are really off: the oracle's K
        # (the same algorithm) must then miss by more than the documented 1e-6 * scale.
        # Issue 19: judged on the exact eigenvalues of A - B K (256-bit), not numpy's.
        err, _ = _mp_pole_errors(A, B, np.asarray(K_ref), np.asarray(p, dtype=complex))
        _, allowed = _tolerances(A, B, np.asarray(K_ref), np.asarray(p, dtype=complex))
        assert np.any(err > allowed)
        return
    assert K.shape == (m, n)
    if m == 1 and not np.allclose(K, K_ref, rtol=0, atol=1e-10 * np.linalg.norm(K_ref)):
        # Issue 19: for one input place() swaps in the 256-bit Ackermann gain when the
        # oracle's gain misses 1e-6 * scale; it must then place the poles at least as well.
        pc = np.asarray(p, dtype=complex)
        assert np.max(_mp_pole_errors(A, B, K, pc)[0]) <= np.max(
            _mp_pole_errors(A, B, np.asarray(K_ref), pc)[0]
        )
        return
    # Same algorithm on the same pole order: equal up to round-off (1e-10 relative).
    np.testing.assert_allclose(K, K_ref, rtol=0, atol=1e-10 * np.linalg.norm(K_ref))
    _check_placed(A - B @ K, p)
    if pairs == 0 or n < 2:
        K_knv = place(sys, p, method="KNV0")
        K_sp = scipy.signal.place_poles(A, B, p, method="KNV0").gain_matrix
        np.testing.assert_allclose(K_knv, K_sp, rtol=0, atol=1e-10 * np.linalg.norm(K_sp))
        _check_placed(A - B @ K_knv, p)


@oracle_warning
@settings(max_examples=60, deadline=None)
@given(cases)
def test_observer_gain_is_the_dual_placement(case):
    seed, n, p_out, pairs = case
    A, Ct, poles = _random_case(seed, n, p_out, pairs)
    C = Ct.T
    sys = StateSpace(A, np.zeros((n, 1)), C)
    try:
        L = observer_gain(sys, poles)
    except PolePlacementError:
        L_ref = control.place(A.T, C.T, poles).T
        lam = np.linalg.eigvals(A - L_ref @ C)
        scale = max(1.0, np.linalg.norm(A, 2), np.linalg.norm(L_ref @ C, 2))
        assert _matched_error(lam, poles) > 1e-6 * scale
        return
    assert L.shape == (n, p_out)
    L_ref = control.place(A.T, C.T, poles).T
    # Duality: identical computation on (A^T, C^T); 1e-10 relative for round-off.
    np.testing.assert_allclose(L, L_ref, rtol=0, atol=1e-10 * np.linalg.norm(L_ref))
    _check_placed(A - L @ C, poles)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 6), st.integers(0, 3))
def test_acker_equals_place_for_a_single_input(seed, n, pairs):
    A, B, p = _random_case(seed, n, 1, pairs)
    cond = np.linalg.cond(ctrb(A, B))
    if cond > 1e8:
        return  # Ackermann inverts ctrb(A, B): beyond 1e8 it loses more than half the digits
    sys = StateSpace(A, B)
    Ka = acker(sys, p)
    Kp = place(sys, p)
    # The single-input gain is unique. Ackermann's error grows like eps * cond(ctrb);
    # place (YT, eigenvector based) also loses digits with the eigenvector condition number
    # kappa(V) of A - B K, large when requested poles cluster (seed 4294967295, n = 6: poles
    # 2e-3 apart, relative gain gap 4e-7). The largest ratio of the gap to
    # eps * cond * kappa * |K| over 24,000 draws (seeds 0..999, all n and pairs) was 2.5,
    # so 1e3 has margin.
    kappa = np.linalg.cond(np.linalg.eig(A - B @ Ka)[1])
    np.testing.assert_allclose(Ka, Kp, rtol=0, atol=1e3 * EPS * cond * kappa * np.linalg.norm(Kp))
    Kc = np.atleast_2d(control.acker(A, B, p))
    np.testing.assert_allclose(Ka, Kc, rtol=0, atol=1e6 * EPS * cond * np.linalg.norm(Kp))


def test_closed_forms_double_integrator():
    sys = StateSpace([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]])
    # s^2 + k2 s + k1 = (s + 1)(s + 2) -> K = [2, 3]; exact integers, 1e-12 for round-off.
    np.testing.assert_allclose(place(sys, [-1.0, -2.0]), [[2.0, 3.0]], atol=1e-12)
    # Ackermann allows the repeated pole: (s + 1)^2 -> K = [1, 2].
    np.testing.assert_allclose(acker(sys, [-1.0, -1.0]), [[1.0, 2.0]], atol=1e-12)
    # Complex pair -1 +- 1j: s^2 + 2 s + 2 -> K = [2, 2].
    np.testing.assert_allclose(place(sys, [-1 + 1j, -1 - 1j]), [[2.0, 2.0]], atol=1e-12)
    obs = StateSpace([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]])
    # A - L C = [[-l1, 1], [-l2, 0]]: s^2 + l1 s + l2 = (s + 3)(s + 4) -> L = [7; 12].
    np.testing.assert_allclose(observer_gain(obs, [-3.0, -4.0]), [[7.0], [12.0]], atol=1e-12)


def test_near_conjugate_partner_is_snapped_and_gain_is_real():
    sys = StateSpace([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]])
    K = place(sys, [-1 + 1j, -1 - 1j + 1e-13j])
    assert K.dtype == float
    np.testing.assert_allclose(K, [[2.0, 2.0]], atol=1e-12)


def test_uncontrollable_system_is_refused_with_the_mode():
    sys = StateSpace([[1.0, 0.0], [0.0, 2.0]], [[1.0], [0.0]])
    with pytest.raises(PolePlacementError, match=r"not controllable.*2"):
        place(sys, [-1.0, -2.0])
    with pytest.raises(PolePlacementError, match="not controllable"):
        acker(sys, [-1.0, -2.0])


def test_unobservable_system_is_refused():
    sys = StateSpace([[1.0, 0.0], [0.0, 2.0]], [[1.0], [1.0]], [[1.0, 0.0]])
    with pytest.raises(PolePlacementError, match="not observable"):
        observer_gain(sys, [-1.0, -2.0])


def test_wrong_count_unpaired_and_repeated_poles():
    sys = StateSpace([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]])
    with pytest.raises(PolePlacementError, match="2 poles are needed"):
        place(sys, [-1.0])
    with pytest.raises(PolePlacementError, match="2 poles are needed"):
        place(sys, [-1.0, -2.0, -3.0])
    with pytest.raises(PolePlacementError, match="no conjugate partner"):
        place(sys, [-1 + 1j, -2.0])
    with pytest.raises(PolePlacementError, match="no conjugate partner"):
        place(sys, [-1 + 1j, -1 + 1j])
    with pytest.raises(PolePlacementError, match="requested 2 times but B has rank 1"):
        place(sys, [-1.0, -1.0])
    two = StateSpace(np.zeros((3, 3)), np.eye(3)[:, :2])
    with pytest.raises(PolePlacementError, match="requested 3 times but B has rank 2"):
        place(two, [-1.0, -1.0, -1.0])
    # Multiplicity up to rank(B) is fine.
    ok = StateSpace(np.diag([0.0, 0.0, -1.0]), [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    K = place(ok, [-1.0, -1.0, -2.0])
    np.testing.assert_allclose(
        np.sort(np.linalg.eigvals(ok.A - ok.B @ K).real),
        [-2.0, -1.0, -1.0],
        atol=1e-10,  # a diagonalizable double pole is computed to round-off level
    )


def test_method_and_input_errors():
    sys = StateSpace([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]])
    with pytest.raises(InvalidOptionError, match="method"):
        place(sys, [-1.0, -2.0], method="bogus")  # type: ignore[arg-type]
    with pytest.raises(InvalidOptionError, match="real poles only"):
        place(sys, [-1 + 1j, -1 - 1j], method="KNV0")
    with pytest.raises(NonFiniteError):
        place(sys, [-1.0, np.nan])
    mimo = StateSpace(np.zeros((2, 2)), np.eye(2))
    with pytest.raises(PolePlacementError, match="single input"):
        acker(mimo, [-1.0, -2.0])


# ---------------------------------------------------------------------------- patterns
@settings(max_examples=100, deadline=None)
@given(
    st.integers(1, 12),
    st.floats(0.1, 100.0),
    # 0 (all poles real and equal) or a sector wide enough that radius * sin(angle) does
    # not underflow to 0 (hypothesis found 5e-324, where "complex" poles come out real)
    st.one_of(st.just(0.0), st.floats(1e-6, np.pi / 2)),
)
def test_poles_on_arc_pattern(n, radius, half_angle):
    """001 section 5.2: poles evenly on a circle of radius sigma inside a sector theta."""
    p = poles_on_arc(n, radius, half_angle)
    assert p.shape == (n,)
    # On the circle (1e-14 relative: one rounding in cos/sin times radius).
    np.testing.assert_allclose(np.abs(p), radius, rtol=1e-14)
    # Within the sector about the negative real axis: angle from it at most theta.
    from_axis = np.abs(np.angle(-p))
    assert np.all(from_axis <= half_angle * (1 + 1e-12) + 1e-15)
    # Evenly spaced: consecutive angles differ by 2 theta / n (1e-12 rad round-off).
    if n > 1:
        ang = np.sort(np.arctan2(p.imag, -p.real))
        np.testing.assert_allclose(np.diff(ang), 2 * half_angle / n, atol=1e-12)
    # Conjugate symmetric, exactly, and sorted by np.sort_complex.
    np.testing.assert_array_equal(np.sort_complex(p.conj()), p)
    np.testing.assert_array_equal(np.sort_complex(p), p)
    # Left half-plane, decaying at least as fast as radius * cos(theta).
    assert np.all(p.real <= -radius * np.cos(half_angle) * (1 - 1e-12))
    if half_angle > 0:
        assert int(np.sum(p.imag == 0.0)) == n % 2


def test_poles_on_arc_half_plane_is_butterworth():
    for n in range(1, 9):
        _, p_ref, _ = scipy.signal.buttap(n)
        # Both are radius * exp(j angle) with the same angles; 1e-13 for round-off.
        np.testing.assert_allclose(
            poles_on_arc(n, 3.0, np.pi / 2), np.sort_complex(3.0 * p_ref), atol=1e-13
        )


def test_poles_on_arc_examples_from_001():
    # 001: "evenly distributed along a circle ... with radius sigma = 20" (6 observer poles)
    p = poles_on_arc(6, 20.0, np.pi / 2)
    np.testing.assert_allclose(np.abs(p), 20.0, rtol=1e-14)
    # 001 figure 9b: sector theta = 45 deg, sigma = 28; every pole has Re <= -28 cos 45 deg.
    q = poles_on_arc(6, 28.0, np.deg2rad(45.0))
    assert np.all(q.real <= -28.0 * np.cos(np.deg2rad(45.0)))
    # A zero-width sector stacks all poles at -sigma.
    np.testing.assert_array_equal(poles_on_arc(3, 2.0, 0.0), [-2.0, -2.0, -2.0])


def test_poles_on_arc_errors():
    with pytest.raises(ParameterError, match="positive integer"):
        poles_on_arc(0, 1.0, 0.5)
    with pytest.raises(ParameterError, match="radius"):
        poles_on_arc(2, -1.0, 0.5)
    with pytest.raises(ParameterError, match="half_angle"):
        poles_on_arc(2, 1.0, 2.0)


@settings(max_examples=100, deadline=None)
@given(
    st.floats(-20.0, -0.01),
    st.floats(0.0, 20.0),
    st.floats(1.0, 10.0),
    st.floats(1e-3, 0.1),
)
def test_faster_poles_continuous_and_discrete_agree(re, im, factor, dt):
    s = np.array([re + 1j * im, re - 1j * im]) if im > 0 else np.array([re + 0j])
    fast_s = faster_poles(s, factor)
    # Continuous: s -> factor * s (one multiplication: 1e-15 relative).
    np.testing.assert_allclose(fast_s, np.sort_complex(factor * s), rtol=1e-15)
    # Damping ratio kept, natural frequency scaled.
    np.testing.assert_allclose(np.abs(fast_s), factor * np.abs(s), rtol=1e-14)
    np.testing.assert_allclose(-fast_s.real / np.abs(fast_s), -s.real / np.abs(s), rtol=1e-14)
    if factor * im * dt >= np.pi:
        return  # the faster continuous pole would be past Nyquist: covered by an error test
    # Discrete: z = exp(s dt) -> exp(factor s dt), i.e. through s = ln(z)/dt.
    z = np.exp(s * dt)
    fast_z = faster_poles(z, factor, dt=dt)
    # exp/log/power round-off: 1e-12 absolute on |z| <= 1.
    np.testing.assert_allclose(fast_z, np.sort_complex(np.exp(fast_s * dt)), atol=1e-12)
    np.testing.assert_array_equal(np.sort_complex(fast_z.conj()), fast_z)


def test_faster_poles_discrete_special_cases():
    # z = 0 stays deadbeat; -0.5 (Nyquist oscillation) keeps its sign, decays factor times faster.
    out = faster_poles([0.0, -0.5, 0.5], 2.0, dt=0.01)
    np.testing.assert_allclose(out, [-0.25, 0.0, 0.25], atol=1e-15)
    # A round-off imaginary part (1e-15) on a negative real pole does not make it alias.
    np.testing.assert_allclose(faster_poles([-0.5 + 1e-15j], 2.0, dt=0.01), [-0.25], atol=1e-15)
    # A pole at angle 2 rad made 2x faster would alias past Nyquist.
    z = 0.9 * np.exp(2.0j)
    with pytest.raises(ParameterError, match="Nyquist"):
        faster_poles([z, np.conj(z)], 2.0, dt=0.01)
    with pytest.raises(ParameterError, match="factor"):
        faster_poles([-1.0], 0.0)
