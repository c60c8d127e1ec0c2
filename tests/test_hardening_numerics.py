"""Issue 19, numerical correctness: pole placement judged exactly, complex input refused,
ctrb/obsv shapes, and a Riccati stability margin relative to the problem's scale."""

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from rotorlab.design import acker, kalman, lqi, lqr, place, poles_on_arc
from rotorlab.design.placement import _mp_pole_errors
from rotorlab.errors import (
    DimensionError,
    NotStabilizableError,
    ParameterError,
    PolePlacementError,
    RiccatiError,
)
from rotorlab.linear import StateSpace, ctrb, obsv


def _chain(n):
    return np.diag(np.ones(n - 1), 1), np.eye(n)[:, -1:]


def _diag(n):
    return np.diag(np.arange(1.0, n + 1)), np.ones((n, 1))


@pytest.mark.parametrize(("family", "n"), [(_chain, 14), (_chain, 18), (_diag, 10)])
def test_ill_conditioned_single_input_is_placed_exactly(family, n):
    A, B = family(n)
    p = -np.arange(1.0, n + 1) - 0.3
    pc = p.astype(complex)
    scale = max(np.linalg.norm(A, 2), np.max(np.abs(p)))
    wrong = scipy.signal.place_poles(A, B, p).gain_matrix
    # scipy's gain really misses (exact eigenvalues of the float closed loop): more than
    # the 0.1 % of the scale that place() ever accepts.
    assert np.max(_mp_pole_errors(A, B, wrong, pc)[0]) > 1e-3 * scale
    for f in (place, acker):
        K = f(StateSpace(A, B), p)
        # Accepted: within the documented cap, 1e-3 * scale (measured 2.6e-4 for the
        # 18-chain, 5e-3 of 10.3 for diag(1..10), the best float gain there is).
        assert np.max(_mp_pole_errors(A, B, K, pc)[0]) <= 1e-3 * scale


@pytest.mark.parametrize("n", [14, 18])
def test_hopeless_placements_are_refused(n):
    A, B = _diag(n)
    p = poles_on_arc(n, 3.0, np.pi / 3)
    for f in (place, acker):
        with pytest.raises(PolePlacementError, match="misses the requested pole"):
            f(StateSpace(A, B), p)


def test_multi_input_ill_conditioned_wrong_gain_refused():
    A, b = _diag(16)
    B = np.hstack([b, 1e-9 * np.eye(16)[:, :1]])
    p = -np.arange(1.0, 17) - 0.3
    K = scipy.signal.place_poles(A, B, p).gain_matrix
    err = np.max(_mp_pole_errors(A, B, K, p.astype(complex))[0])
    try:
        Kr = place(StateSpace(A, B), p)
    except PolePlacementError:
        assert err > 1e-6  # refused only when scipy's gain is off (1e-6: strict level)
    else:
        # accepted: exact poles within the 1e-3 * scale cap (scale = 16.3)
        assert np.max(_mp_pole_errors(A, B, Kr, p.astype(complex))[0]) <= 1e-3 * 16.3


def _complex_cases():
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    sys = StateSpace(A, B, np.array([[1.0, 0.0]]))
    return A, B, sys


def test_complex_input_is_refused_everywhere():
    A, B, sys = _complex_cases()
    with pytest.raises(ParameterError, match="A must be real"):
        StateSpace(A + 1j * np.eye(2), B)
    with pytest.raises(ParameterError, match="B must be real"):
        StateSpace(A, B * 1j)
    with pytest.raises(ParameterError, match="Q must be real"):
        lqr(sys, np.eye(2) * (1 + 1j), np.eye(1))
    with pytest.raises(ParameterError, match="R must be real"):
        lqr(sys, np.eye(2), np.eye(1) * 1j)
    with pytest.raises(ParameterError, match="Q must be real"):
        lqi(sys, np.eye(3) + 1j * np.eye(3), np.eye(1))
    with pytest.raises(ParameterError, match="Qw must be real"):
        kalman(sys, np.eye(2) * 1j, np.eye(1))
    with pytest.raises(ParameterError, match="Rv must be real"):
        kalman(sys, np.eye(2), np.eye(1) * (1 + 2j))
    with pytest.raises(ParameterError, match="A must be real"):  # place/acker take a sys
        place(StateSpace(A + 1e-3j, B), [-1.0, -2.0])
    with pytest.raises(ParameterError, match="A must be real"):
        acker(StateSpace(A + 1e-3j, B), [-1.0, -2.0])
    with pytest.raises(ParameterError, match="D must be real"):  # never zeroed
        StateSpace(A, B, np.eye(2), 1j)
    with pytest.raises(ParameterError, match="D must be real"):
        StateSpace(A, B, np.eye(2), np.ones((2, 1)) * 1j)
    # exactly zero imaginary parts lose nothing and are accepted
    assert StateSpace(A + 0j, B).A.dtype == float


def test_ctrb_obsv_shapes_name_the_matrix():
    with pytest.raises(DimensionError, match="A must be square"):
        ctrb(np.ones((1, 3)), np.ones((1, 1)))  # used to return B unchanged
    with pytest.raises(DimensionError, match="A must be square"):
        ctrb(np.ones((2, 3)), np.ones((2, 1)))
    with pytest.raises(DimensionError, match="A must be square"):
        obsv(np.ones((2, 3)), np.ones((1, 2)))
    with pytest.raises(DimensionError, match="C must have shape"):
        obsv(np.eye(2), np.ones((1, 3)))


def test_carex14_lightly_damped_closed_loop_is_accepted_like_scipy():
    # CAREX #14 (Benner, Laub, Mehrmann 1995; scipy's test case 13): the exact stabilizing
    # closed loop has eigenvalues -5.0000000000037e-13 +- 0.9999999999995j (60-digit
    # mpmath on the Hamiltonian), 530 times their round-off 100 eps ||A - B K|| kappa.
    e = 1e-6
    A = np.array([[-e, 1, 0, 0], [-1, -e, 0, 0], [0, 0, e, 1], [0, 0, -1, e]])
    B = np.ones((4, 1))
    Q = np.ones((4, 4))
    design = lqr(StateSpace(A, B), Q, np.eye(1))
    X = scipy.linalg.solve_continuous_are(A, B, Q, np.eye(1))
    np.testing.assert_allclose(design.P, X, rtol=0, atol=1e-8 * np.abs(X).max())
    slow = design.poles[np.abs(design.poles.imag) > 0.5]
    np.testing.assert_allclose(slow.real, -5e-13, rtol=1e-3)


def test_lightly_damped_uncontrollable_mode_is_stable():
    d = 5e-13  # an uncontrollable but (exactly) stable oscillator at -5e-13 +- 1j
    A = np.array([[-d, 1, 0], [-1, -d, 0], [0, 0, 0.0]])
    B = np.array([[0.0], [0.0], [1.0]])
    Q = np.diag([0.0, 0.0, 1.0])  # the oscillator unweighted: P = diag(0, 0, 1) exactly
    design = lqr(StateSpace(A, B), Q, np.eye(1))
    X = scipy.linalg.solve_continuous_are(A, B, Q, np.eye(1))
    np.testing.assert_allclose(design.P, X, rtol=0, atol=1e-12)
    assert np.all(design.poles.real < 0)


def _marginal():
    A = np.array([[0.0, 1, 0], [-1, 0.0, 0], [0, 0, 0.0]])  # undamped, uncontrollable
    B = np.array([[0.0], [0.0], [1.0]])
    return A, B


def test_marginal_mode_refused_with_consistent_message():
    A, B = _marginal()
    with pytest.raises(NotStabilizableError, match=r"Re >= -") as info:
        lqr(StateSpace(A, B), np.eye(3), np.eye(1))
    assert "margin" in str(info.value)
    # scipy returns a "solution" here without a word, but it does not stabilize: the
    # closed loop keeps the oscillator on the axis (the refusal above is right).
    X = scipy.linalg.solve_continuous_are(A, B, np.eye(3), np.eye(1))
    assert np.max(np.linalg.eigvals(A - B @ B.T @ X).real) > -1e-12


@pytest.mark.parametrize("cond", [1.0, 10.0, 100.0, 1e3, 1e4])
def test_marginal_mode_behind_similarity_is_refused(cond):
    # On-axis modes computed with round-off real parts (-1e-16 .. -1e-9, either sign):
    # the margin 100 eps ||A|| kappa, not the sign, decides, and they are not stable.
    A0, B0 = _marginal()
    rng = np.random.default_rng(int(cond))
    for _ in range(5):
        U = np.linalg.qr(rng.standard_normal((3, 3)))[0]
        V = np.linalg.qr(rng.standard_normal((3, 3)))[0]
        T = U @ np.diag([1.0, np.sqrt(cond), cond]) @ V
        A, B = T @ A0 @ np.linalg.inv(T), T @ B0
        with pytest.raises((NotStabilizableError, RiccatiError)):
            lqr(StateSpace(A, B), np.eye(3), np.eye(1))


def test_discrete_riccati_matches_scipy():
    rng = np.random.default_rng(19)
    for n, m in ((2, 1), (4, 2), (6, 3)):
        A = rng.standard_normal((n, n))
        B = rng.standard_normal((n, m))
        Q, R = np.eye(n), np.eye(m)
        design = lqr(StateSpace(A, B, dt=0.1), Q, R)
        X = scipy.linalg.solve_discrete_are(A, B, Q, R)
        np.testing.assert_allclose(design.P, X, rtol=1e-9, atol=1e-9 * np.abs(X).max())
        K = np.linalg.solve(R + B.T @ X @ B, B.T @ X @ A)
        np.testing.assert_allclose(design.K, K, rtol=1e-8, atol=1e-9 * np.abs(K).max())
        assert np.all(np.abs(design.poles) < 1)


# ---------------------------------------------------------------- library boundary
def test_definite_weight_message_says_definite():
    from rotorlab.design import lqr
    from rotorlab.errors import InvalidWeightError
    from rotorlab.linear import StateSpace

    sys = StateSpace([[0, 1], [0, 0]], [[0], [1]], [[1, 0]])
    with pytest.raises(InvalidWeightError, match="must be positive definite"):
        lqr(sys, np.eye(2), [[-1.0]])


class _ConstantLaw:
    """A law returning a fixed command (for the loop's boundary checks)."""

    nin, nref = 4, 1

    def __init__(self, u):
        self.u = np.asarray(u, dtype=float)
        self.nout = 1

    def init(self):
        return None

    def step(self, s, y, r):
        return self.u, s


def test_simulate_names_a_wrong_size_command_and_a_non_finite_one():
    from rotorlab.errors import DimensionError
    from rotorlab.models import WheelPendulum
    from rotorlab.sim import FullStateOutput, simulate

    plant = FullStateOutput(WheelPendulum())
    with pytest.raises(DimensionError, match="command of shape"):
        simulate(plant, _ConstantLaw([1.0, 2.0]), x0=np.zeros(4), t_final=0.1, dt_law=0.01)
    res = simulate(plant, _ConstantLaw([np.inf]), x0=np.zeros(4), t_final=0.1, dt_law=0.01)
    assert res.outcome.status == "diverged"
    assert "non-finite command (NaN or inf)" in res.outcome.reason


def test_simulate_refuses_a_result_that_cannot_be_recorded():
    from rotorlab.errors import InvalidOptionError
    from rotorlab.models import WheelPendulum
    from rotorlab.sim import FullStateOutput, simulate

    with pytest.raises(InvalidOptionError, match="record_every"):
        simulate(
            FullStateOutput(WheelPendulum()),
            _ConstantLaw([0.0]),
            x0=np.zeros(4),
            t_final=1e12,
            dt_law=0.01,
        )


def test_lqr_cross_weight_overflowing_the_float_range_is_refused_without_a_warning():
    # N R^-1 N^T = 1e400 for N = 1e150, R = 1e-100: not representable, so the joint weight
    # cannot be judged; a clear ParameterError, not an overflow warning and a -inf Schur
    # complement
    sys = StateSpace(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ParameterError, match="overflows the float range"):
            lqr(sys, np.eye(2), np.array([[1e-100]]), N=np.array([[1e150], [0.0]]))
    # a large but representable cross weight is still judged (indefinite: refused as such)
    from rotorlab.errors import InvalidWeightError

    with pytest.raises(InvalidWeightError, match="Schur complement"):
        lqr(sys, np.eye(2), np.array([[1.0]]), N=np.array([[1e10], [0.0]]))


@pytest.mark.parametrize("method", ["zoh", "tustin", "backward_euler"])
def test_discretize_with_an_overflowing_sample_time_says_so(method):
    import warnings

    from rotorlab.errors import InvalidTimeStepError
    from rotorlab.linear import discretize

    # the double integrator: every method's Bd grows like dt^2 and overflows at 1e308 s
    sys = StateSpace(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InvalidTimeStepError, match="too long for this system"):
            discretize(sys, 1e308, method)
    d = discretize(sys, 0.1, method)  # an ordinary dt is unchanged by the check
    assert np.all(np.isfinite(d.A)) and d.dt == 0.1
