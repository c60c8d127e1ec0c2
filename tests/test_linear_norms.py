"""H-infinity and H2 norms of a StateSpace: closed forms, python-control, frequency sweeps."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st

from rotorlab.errors import ArgumentTypeError, DomainError, ParameterError
from rotorlab.linear import HinfNorm, StateSpace, frequency_response, h2_norm, hinf_norm

pytest.importorskip("slycot")  # python-control's linfnorm needs it (test extra)


def _random_stable(rng: np.random.Generator, n: int, m: int, p: int, dt: float | None, d: bool):
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + rng.uniform(0.05, 1.0)) * np.eye(n)
    if dt is not None:
        A = np.eye(n) + dt * A
        rho = np.max(np.abs(np.linalg.eigvals(A)))
        if rho >= 0.99:
            A *= 0.98 / rho
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    D = rng.standard_normal((p, m)) if d else np.zeros((p, m))
    return StateSpace(A, B, C, D, dt)


def test_first_order_closed_form():
    # k / (s + a) peaks at w = 0 with value k / a
    for k, a in [(1.0, 1.0), (3.0, 0.2), (-2.0, 50.0)]:
        g, w = hinf_norm(StateSpace([[-a]], [[1.0]], [[k]]))
        assert g == pytest.approx(abs(k) / a, rel=1e-12)  # evaluated exactly at w = 0
        assert w == 0.0


@pytest.mark.parametrize("zeta", [0.05, 0.2, 0.5, 0.7])
@pytest.mark.parametrize("wn", [0.3, 1.0, 40.0])
def test_second_order_resonance_closed_form(zeta, wn):
    # wn^2 / (s^2 + 2 zeta wn s + wn^2): peak 1 / (2 zeta sqrt(1 - zeta^2)) at
    # w = wn sqrt(1 - 2 zeta^2) (zeta < 1/sqrt 2)
    sys = StateSpace([[0.0, 1.0], [-(wn**2), -2 * zeta * wn]], [[0.0], [wn**2]], [[1.0, 0.0]])
    g, w = hinf_norm(sys)
    assert g == pytest.approx(1.0 / (2 * zeta * np.sqrt(1 - zeta**2)), rel=1e-9)
    # the peak of a quadratic maximum is flat: the frequency is known to ~sqrt(rtol)
    assert w == pytest.approx(wn * np.sqrt(1 - 2 * zeta**2), rel=1e-4)


def test_second_order_overdamped_peak_at_dc():
    sys = StateSpace([[0.0, 1.0], [-1.0, -2.0]], [[0.0], [1.0]], [[1.0, 0.0]])  # zeta = 1
    assert hinf_norm(sys) == (pytest.approx(1.0, rel=1e-12), 0.0)


def test_feedthrough_peak_at_infinity():
    # (s + 10) / (s + 1) = 1 + 9 / (s + 1) has |G(0)| = 10 and |G(inf)| = 1: peak at DC;
    # (s + 1) / (s + 10) = 1 - 9 / (s + 10) has its peak 1 at infinity
    g, w = hinf_norm(StateSpace([[-1.0]], [[1.0]], [[9.0]], [[1.0]]))
    assert (g, w) == (pytest.approx(10.0), 0.0)
    g, w = hinf_norm(StateSpace([[-10.0]], [[1.0]], [[-9.0]], [[1.0]]))
    assert g == pytest.approx(1.0, rel=1e-12) and w == np.inf


def test_discrete_first_order_closed_form():
    # x+ = a x + u, y = x: G(z) = 1 / (z - a); peak at z = 1 (a > 0): 1 / (1 - a),
    # at z = -1 (a < 0): 1 / (1 + |a|)
    g, w = hinf_norm(StateSpace([[0.9]], [[1.0]], [[1.0]], dt=0.01))
    assert (g, w) == (pytest.approx(10.0, rel=1e-12), 0.0)
    g, w = hinf_norm(StateSpace([[-0.5]], [[1.0]], [[1.0]], dt=0.01))
    assert g == pytest.approx(2.0, rel=1e-12) and w == pytest.approx(np.pi / 0.01)


@pytest.mark.parametrize("dt", [None, 0.05])
def test_against_python_control_linfnorm_random(dt):
    rng = np.random.default_rng(16)
    for _ in range(40):
        n, m, p = (int(v) for v in rng.integers(1, 7, size=3))
        sys = _random_stable(rng, n, m, p, dt, bool(rng.integers(0, 2)))
        g, w = hinf_norm(sys)
        gc, _ = ct.linfnorm(ct.ss(sys.A, sys.B, sys.C, sys.D, 0 if dt is None else dt))
        # both iterate to ~1e-10 relative (ours: the true norm is within [g, (1+2e-10) g])
        assert g == pytest.approx(gc, rel=1e-8)
        # the returned value is attained at the returned frequency (to round-off)
        assert np.linalg.norm(frequency_response(sys, w), 2) == pytest.approx(g, rel=1e-12)


@settings(derandomize=True, max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    dt=st.sampled_from([None, 0.1]),
    d=st.booleans(),
)
def test_not_below_a_dense_frequency_sweep(seed, dt, d):
    rng = np.random.default_rng(seed)
    sys = _random_stable(rng, int(rng.integers(1, 6)), 2, 2, dt, d)
    g, _ = hinf_norm(sys, rtol=1e-9)
    if dt is None:
        ws = np.concatenate([[0.0], np.logspace(-3, 3, 3000)])
    else:
        ws = np.linspace(0.0, np.pi / dt, 3000)
    z = 1j * ws if dt is None else np.exp(1j * ws * dt)
    n = sys.nstates
    G = sys.C @ np.linalg.solve(z[:, None, None] * np.eye(n) - sys.A, sys.B.astype(complex))
    sweep = float(np.max(np.linalg.svd(G + sys.D, compute_uv=False)))
    # the sweep samples the peak: it cannot exceed the norm (beyond the 2 rtol bracket)
    assert sweep <= g * (1 + 2e-9) + 1e-12
    # and a 3000-point sweep on a fine grid lands within 2 % of a smooth peak of these
    # well-damped random systems (their poles are at least 0.05 from the axis)
    assert sweep >= 0.98 * g


def test_lightly_damped_resonance_missed_by_sweep_is_found():
    # zeta = 1e-4: the peak 5000 is only 2e-4 rad/s wide; a coarse sweep sees ~10
    zeta = 1e-4
    sys = StateSpace([[0.0, 1.0], [-1.0, -2 * zeta]], [[0.0], [1.0]], [[1.0, 0.0]])
    g, w = hinf_norm(sys)
    assert g == pytest.approx(1.0 / (2 * zeta * np.sqrt(1 - zeta**2)), rel=1e-9)
    assert w == pytest.approx(np.sqrt(1 - 2 * zeta**2), rel=1e-6)


def test_zero_system_and_empty_signals():
    assert hinf_norm(StateSpace([[-1.0]], [[0.0]], [[1.0]])) == (0.0, 0.0)
    assert hinf_norm(StateSpace([[-1.0]], np.zeros((1, 0)), [[1.0]])) == (0.0, 0.0)
    assert isinstance(hinf_norm(StateSpace([[-1.0]], [[1.0]], [[1.0]])), HinfNorm)


@pytest.mark.parametrize("dt", [None, 0.1])
def test_unstable_or_marginal_refused(dt):
    for a in ([[0.0]], [[1.0]]) if dt is None else ([[1.0]], [[1.5]]):
        sys = StateSpace(a, [[1.0]], [[1.0]], dt=dt)
        with pytest.raises(DomainError, match="strictly stable"):
            hinf_norm(sys)
        with pytest.raises(DomainError, match="strictly stable"):
            h2_norm(sys)


def test_bad_arguments():
    with pytest.raises(ArgumentTypeError):
        hinf_norm(np.eye(2))  # type: ignore[arg-type]
    with pytest.raises(ParameterError):
        hinf_norm(StateSpace([[-1.0]], [[1.0]]), rtol=0.5)


@pytest.mark.parametrize("dt", [None, 0.05])
def test_h2_norm_against_python_control(dt):
    rng = np.random.default_rng(3)
    for _ in range(20):
        n, m, p = (int(v) for v in rng.integers(1, 6, size=3))
        sys = _random_stable(rng, n, m, p, dt, dt is not None)
        ref = ct.norm(ct.ss(sys.A, sys.B, sys.C, sys.D, 0 if dt is None else dt), p=2)
        assert h2_norm(sys) == pytest.approx(ref, rel=1e-9)  # both Lyapunov solves


def test_h2_closed_form_and_feedthrough():
    # 1 / (s + a): ||G||_2^2 = 1 / (2 a)
    assert h2_norm(StateSpace([[-2.0]], [[1.0]], [[1.0]])) == pytest.approx(0.5)
    with pytest.raises(DomainError, match="feedthrough"):
        h2_norm(StateSpace([[-2.0]], [[1.0]], [[1.0]], [[1.0]]))


def test_discrete_near_the_unit_circle_against_linfnorm():
    # lightly damped discrete modes anywhere on the circle, z = -1 (Nyquist) included, and
    # several sample times: the cases where the pencil's unit-circle eigenvalues are least
    # accurate (see the module docstring)
    rng = np.random.default_rng(61)
    for k in range(30):
        n, m, p = (int(v) for v in rng.integers(1, 6, size=3))
        dt = float(rng.choice([1e-3, 0.05, 1.0]))
        sys = _random_stable(rng, n, m, p, dt, bool(rng.integers(0, 2)))
        # a pole pair at radius 0.999 - 0.9999 and angle theta (theta = pi on every 5th)
        theta = np.pi if k % 5 == 0 else rng.uniform(0.0, np.pi)
        rho = 1.0 - 10.0 ** rng.uniform(-4, -3)
        R = rho * np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
        A = sla.block_diag(sys.A, R)
        B = np.vstack([sys.B, rng.standard_normal((2, m))])
        C = np.hstack([sys.C, rng.standard_normal((p, 2))])
        sys = StateSpace(A, B, C, sys.D, dt)
        g, w = hinf_norm(sys)
        gc, _ = ct.linfnorm(ct.ss(sys.A, sys.B, sys.C, sys.D, dt))
        assert g == pytest.approx(gc, rel=1e-8)  # both iterate to ~1e-10
        assert 0.0 <= w <= np.pi / dt * (1 + 1e-12)
        assert np.linalg.norm(frequency_response(sys, w), 2) == pytest.approx(g, rel=1e-12)


def test_discrete_tight_tolerance_against_linfnorm():
    # At rtol = 1e-12 (what the H-infinity synthesis verifies with) the iteration's level
    # sits 2e-12 above a peak, where the pencil's two unit-circle eigenvalues nearly
    # coincide and QZ puts them ~3e-8 off the circle: with a 1e-8 circle tolerance systems
    # 138 and 149 of this seed stopped 0.6 % and 0.8 % below their norms (2 in 600 over
    # seeds 61-63). linfnorm at its default tolerance (~1e-10): with tol=1e-13 AB13DD
    # itself can stop at a local peak (0.5 % low on a continuous system of seed 7).
    rng = np.random.default_rng(61)
    for _ in range(150):
        n, m, p = (int(v) for v in rng.integers(1, 9, size=3))
        sys = _random_stable(rng, n, m, p, 0.05, bool(rng.integers(0, 2)))
        g = hinf_norm(sys, rtol=1e-12).value
        gc = ct.linfnorm(ct.ss(sys.A, sys.B, sys.C, sys.D, 0.05))[0]
        assert g == pytest.approx(gc, rel=1e-9)
