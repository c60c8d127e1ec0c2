"""Issue 19, robustness: the public API driven by malformed input raises a RotorlabError.

Property-based (hypothesis): every entry point of the linear / design / runtime-law /
simulation stages is fed malformed arguments (wrong shapes and dtypes, NaN/inf, huge and
negative values, wrong types, ragged and non-numeric matrices) and must either accept the
input or raise a :class:`rotorlab.errors.RotorlabError` subclass, never a bare numpy or
Python error (ValueError, TypeError, IndexError, LinAlgError, MemoryError, ...).
RotorlabError subclasses also subclass ValueError, so the tests check
``isinstance(exc, RotorlabError)``, never the builtin.

Valid random inputs (finite matrices of the right shapes, systems for which the design
exists by construction) must not raise at all.

The example counts are small (this file runs in a few seconds): the strategies are
drawn from a short list of hand-picked malformed values, so a few dozen examples per
test already cover every kind of junk for every argument.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rotorlab.design import (
    acker,
    kalman,
    lqi,
    lqr,
    observer_gain,
    place,
    tracking_gains,
)
from rotorlab.errors import RotorlabError
from rotorlab.laws import IntegralStateFeedback, Observer, StateFeedback, SteadyStateKalman
from rotorlab.linear import (
    StateSpace,
    controllability,
    ctrb,
    discretize,
    observability,
    obsv,
)
from rotorlab.models import WheelPendulum
from rotorlab.sim import FullStateOutput, simulate

# Few examples, no deadline: a design on a random system can take tens of milliseconds
# the first time (imports, numba / mpmath warm-up) and the suite must stay under 40 s.
FUZZ = settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
VALID = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


class _Opaque:
    """An object that is neither a number nor an array."""

    def __repr__(self) -> str:
        return "<opaque>"


# ------------------------------------------------------------------ malformed values

_JUNK_FIXED = [
    None,
    "abc",
    "",
    b"\x00",
    {"a": 1},
    {1, 2},
    _Opaque(),
    object,
    True,
    [[1.0, 2.0], [3.0]],  # ragged
    [[1.0, "x"], [3.0, 4.0]],  # non-numeric entry
    [["a", "b"], ["c", "d"]],
    [[None, 1.0], [2.0, 3.0]],
    [[1.0, [2.0]], [3.0, 4.0]],  # nested ragged
    [[{"a": 1}]],
    [],
    [[]],
    np.zeros((0, 0)),
    np.zeros((2, 0)),
    np.zeros((0, 3)),
    np.zeros((2, 2, 2)),
    np.zeros(3),
    np.array([[1.0, np.nan], [0.0, 1.0]]),
    np.array([[np.inf, 0.0], [0.0, 1.0]]),
    np.array([[-np.inf]]),
    np.array([[1e308, 1e308], [1e308, 1e308]]),
    np.array([[-1e308, 0.0], [0.0, -1e308]]),
    np.array([[1.0 + 1.0j, 0.0], [0.0, 1.0]]),
    np.array([[1, 2], [3, 4]], dtype=object),
    np.array([[None, None]], dtype=object),
    np.array(["1", "2"]),
    np.array([[True, False], [False, True]]),
    np.array([1, 2], dtype=np.int8),
    np.array("2.0"),
    np.datetime64("2020-01-01"),
    float("nan"),
    float("inf"),
    -1.0,
    0.0,
    -1e308,
    1e308,
    10**400,  # a Python int too large for a float
    -(10**400),
    1j,
    np.float32(np.nan),
    (1.0, 2.0, 3.0),
    range(3),
]


def _shaped(shape: tuple[int, ...], fill: float) -> np.ndarray:
    return np.full(shape, fill)


junk = st.one_of(
    st.sampled_from(_JUNK_FIXED),
    # wrong (often) shapes with finite or extreme fill values
    st.builds(
        _shaped,
        st.tuples(st.integers(0, 4), st.integers(0, 4)),
        st.sampled_from([0.0, 1.0, -1.0, 1e300, -1e300, np.nan, np.inf]),
    ),
    st.builds(
        _shaped,
        st.tuples(st.integers(0, 3), st.integers(0, 3), st.integers(1, 2)),
        st.just(1.0),
    ),
    st.lists(st.one_of(st.floats(), st.none(), st.text(max_size=2)), max_size=4),
)


def _expect_rotorlab(fn, *args, **kwargs):
    """Call ``fn``; it may succeed, or raise a RotorlabError -- nothing else."""
    try:
        return fn(*args, **kwargs)
    except RotorlabError:
        return None
    except Exception as exc:
        pytest.fail(
            f"{getattr(fn, '__name__', fn)} leaked {type(exc).__module__}."
            f"{type(exc).__name__}: {exc}"
        )


# ------------------------------------------------------------------ a small valid system

A2 = np.array([[0.0, 1.0], [-2.0, -0.5]])
B2 = np.array([[0.0], [1.0]])
C2 = np.array([[1.0, 0.0]])
SYS = StateSpace(A2, B2, C2)
DSYS = SYS.discretize(0.05)

# ------------------------------------------------------------------ linear stage


@FUZZ
@given(A=junk, B=junk, C=junk, D=junk, dt=junk)
def test_statespace_construction_refuses_junk(A, B, C, D, dt):
    _expect_rotorlab(StateSpace, A, B, C, D, dt)
    _expect_rotorlab(StateSpace, A2, B2, C, D)
    _expect_rotorlab(StateSpace, A, B2)
    _expect_rotorlab(StateSpace, A2, B)
    _expect_rotorlab(StateSpace, A2, B2, C2, None, dt)


@FUZZ
@given(names=junk, dt=junk)
def test_statespace_names_and_dt_refuse_junk(names, dt):
    _expect_rotorlab(StateSpace, A2, B2, C2, states=names)
    _expect_rotorlab(StateSpace, A2, B2, C2, inputs=names)
    _expect_rotorlab(StateSpace, A2, B2, C2, outputs=names)
    _expect_rotorlab(StateSpace, A2, B2, C2, dt=dt)


@FUZZ
@given(dt=junk, method=junk, sys=junk)
def test_discretize_refuses_junk(dt, method, sys):
    _expect_rotorlab(discretize, SYS, dt)
    _expect_rotorlab(discretize, SYS, 0.1, method)
    _expect_rotorlab(discretize, sys, 0.1)
    _expect_rotorlab(SYS.discretize, dt)


@FUZZ
@given(A=junk, B=junk, sys=junk)
def test_ctrb_obsv_refuse_junk(A, B, sys):
    _expect_rotorlab(ctrb, A, B)
    _expect_rotorlab(ctrb, A2, B)
    _expect_rotorlab(obsv, A, B)
    _expect_rotorlab(obsv, A2, B)
    _expect_rotorlab(controllability, sys)
    _expect_rotorlab(observability, sys)


@FUZZ
@given(tol=junk, pbh=junk)
def test_controllability_options_refuse_junk(tol, pbh):
    for f in (controllability, observability):
        _expect_rotorlab(f, SYS, tol=tol)
        _expect_rotorlab(f, SYS, pbh_tol=pbh)


# ------------------------------------------------------------------ design stage


@FUZZ
@given(Q=junk, R=junk, N=junk, sys=junk)
def test_lqr_lqi_refuse_junk(Q, R, N, sys):
    _expect_rotorlab(lqr, sys, np.eye(2), np.eye(1))
    _expect_rotorlab(lqr, SYS, Q, np.eye(1))
    _expect_rotorlab(lqr, SYS, np.eye(2), R)
    _expect_rotorlab(lqr, SYS, np.eye(2), np.eye(1), N)
    _expect_rotorlab(lqr, DSYS, Q, R)
    _expect_rotorlab(lqi, sys, np.eye(3), np.eye(1))
    _expect_rotorlab(lqi, SYS, Q, np.eye(1))
    _expect_rotorlab(lqi, DSYS, np.eye(3), R)
    _expect_rotorlab(lqi, SYS, np.eye(3), np.eye(1), outputs=N)


@FUZZ
@given(Qw=junk, Rv=junk, G=junk, sys=junk)
def test_kalman_refuses_junk(Qw, Rv, G, sys):
    _expect_rotorlab(kalman, sys, np.eye(2), np.eye(1))
    _expect_rotorlab(kalman, DSYS, Qw, np.eye(1))
    _expect_rotorlab(kalman, DSYS, np.eye(2), Rv)
    _expect_rotorlab(kalman, DSYS, np.eye(2), np.eye(1), G)
    _expect_rotorlab(kalman, DSYS, np.eye(2), np.eye(1), None, G)
    _expect_rotorlab(kalman, DSYS, np.eye(2), np.eye(1), None, None, G)
    _expect_rotorlab(kalman, SYS, Qw, Rv)


@FUZZ
@given(poles=junk, sys=junk, method=junk)
def test_placement_refuses_junk(poles, sys, method):
    for f in (place, acker, observer_gain):
        _expect_rotorlab(f, SYS, poles)
        _expect_rotorlab(f, DSYS, poles)
        _expect_rotorlab(f, sys, [-1.0, -2.0])
    _expect_rotorlab(place, SYS, [-1.0, -2.0], method=method)
    _expect_rotorlab(observer_gain, SYS, [-1.0, -2.0], method=method)


@FUZZ
@given(outputs=junk, sys=junk)
def test_tracking_gains_refuse_junk(outputs, sys):
    _expect_rotorlab(tracking_gains, sys)
    _expect_rotorlab(tracking_gains, SYS, outputs)


# ------------------------------------------------------------------ runtime laws


@FUZZ
@given(a=junk, b=junk, names=junk)
def test_state_feedback_refuses_junk(a, b, names):
    K = np.array([[1.0, 2.0]])
    _expect_rotorlab(StateFeedback, a)
    _expect_rotorlab(StateFeedback, K, x_eq=a)
    _expect_rotorlab(StateFeedback, K, u_eq=a)
    _expect_rotorlab(StateFeedback, K, Nx=a, Nu=b)
    _expect_rotorlab(StateFeedback, K, Nu=a)
    _expect_rotorlab(StateFeedback, K, u_min=a, u_max=b)
    _expect_rotorlab(StateFeedback, K, states=names)
    _expect_rotorlab(StateFeedback, K, inputs=names)


@FUZZ
@given(a=junk, b=junk, opt=junk)
def test_integral_state_feedback_refuses_junk(a, b, opt):
    Kx, Kz, Cs = np.array([[1.0, 2.0]]), np.array([[0.5]]), np.array([[1.0, 0.0]])
    _expect_rotorlab(IntegralStateFeedback, a, Kz, Cs)
    _expect_rotorlab(IntegralStateFeedback, Kx, a, Cs)
    _expect_rotorlab(IntegralStateFeedback, Kx, Kz, a)
    _expect_rotorlab(IntegralStateFeedback, Kx, Kz, Cs, D_s=a)
    _expect_rotorlab(IntegralStateFeedback, Kx, Kz, Cs, x_eq=a, u_eq=b)
    _expect_rotorlab(IntegralStateFeedback, Kx, Kz, Cs, y_eq=a)
    _expect_rotorlab(IntegralStateFeedback, Kx, Kz, Cs, u_min=a, u_max=b)
    _expect_rotorlab(IntegralStateFeedback, Kx, Kz, Cs, anti_windup=opt)
    _expect_rotorlab(IntegralStateFeedback, Kx, Kz, Cs, anti_windup="back-calculation", Kb=a)
    _expect_rotorlab(IntegralStateFeedback, Kx, Kz, Cs, measured_index=opt)


@FUZZ
@given(gain=junk, form=junk, sys=junk)
def test_observer_and_kalman_law_refuse_junk(gain, form, sys):
    L = np.array([[0.5], [0.1]])
    _expect_rotorlab(Observer, DSYS, gain)
    _expect_rotorlab(Observer, DSYS, L, form)
    _expect_rotorlab(Observer, sys, L)
    _expect_rotorlab(SteadyStateKalman, DSYS, gain, L)
    _expect_rotorlab(SteadyStateKalman, DSYS, L, gain)
    _expect_rotorlab(SteadyStateKalman, DSYS, L, L, form)
    _expect_rotorlab(SteadyStateKalman, sys, L, L)


# ------------------------------------------------------------------ simulation

_PLANT = FullStateOutput(WheelPendulum())
_LAW = StateFeedback(np.zeros((1, 4)), states=_PLANT.states, inputs=_PLANT.inputs)


@settings(FUZZ, max_examples=30)
@given(x0=junk, t=junk, dt=junk, u0=junk)
def test_simulate_refuses_junk(x0, t, dt, u0):
    ok = dict(x0=np.zeros(4), t_final=0.02, dt_law=0.01, fast=False)
    _expect_rotorlab(simulate, _PLANT, _LAW, **{**ok, "x0": x0})
    _expect_rotorlab(simulate, _PLANT, _LAW, **{**ok, "t_final": t})
    _expect_rotorlab(simulate, _PLANT, _LAW, **{**ok, "dt_law": dt})
    _expect_rotorlab(simulate, _PLANT, _LAW, **{**ok, "u0": u0})
    _expect_rotorlab(simulate, _PLANT, _LAW, **{**ok, "record_every": t})


# ------------------------------------------------------------------ valid input never raises

finite = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)


def _mat(n: int, m: int):
    return st.lists(finite, min_size=n * m, max_size=n * m).map(
        lambda v: np.array(v, dtype=float).reshape(n, m)
    )


@st.composite
def systems(draw):
    n = draw(st.integers(1, 4))
    m = draw(st.integers(1, 3))
    p = draw(st.integers(1, 3))
    return draw(_mat(n, n)), draw(_mat(n, m)), draw(_mat(p, n)), draw(_mat(p, m))


@VALID
@given(sysm=systems(), dt=st.floats(1e-3, 0.5), method=st.sampled_from(["zoh", "tustin", "euler"]))
def test_valid_linear_input_is_accepted(sysm, dt, method):
    A, B, C, D = sysm
    s = StateSpace(A, B, C, D)
    # tustin's (I - A T / 2) is invertible here: ||A T / 2|| <= 4 * 3 * 0.25 < ... may be
    # singular in principle, so keep T small enough that ||A|| T / 2 < 1.
    T = min(dt, 0.9 / max(1.0, 2.0 * np.linalg.norm(A, 2)))
    d = discretize(s, T, method)
    assert d.dt == T
    assert ctrb(A, B).shape == (A.shape[0], A.shape[0] * B.shape[1])
    assert obsv(A, C).shape == (A.shape[0] * C.shape[0], A.shape[0])
    controllability(s)
    observability(d)


@st.composite
def actuated(draw):
    """(A, n) with B = C = I: every design exists for any A (fully actuated and measured)."""
    n = draw(st.integers(1, 4))
    return draw(_mat(n, n)), n


@VALID
@given(an=actuated(), dt=st.floats(0.01, 0.2))
def test_valid_designs_and_laws_are_accepted(an, dt):
    A, n = an
    eye = np.eye(n)
    s = StateSpace(A, eye, eye)
    d = s.discretize(dt)
    for sys in (s, d):
        K = lqr(sys, eye, eye).K
        lqi(sys, np.eye(2 * n), eye)
        kalman(sys, eye, eye)
        p = -np.arange(1.0, n + 1) if sys.dt is None else np.linspace(0.1, 0.5, n)
        place(sys, p)
        observer_gain(sys, p)
        StateFeedback(K)
    # acker: one input, the controllable companion form of the drawn first row
    comp = np.diag(np.ones(n - 1), 1)
    comp[-1, :] = A[0, :]
    acker(StateSpace(comp, eye[:, -1:]), -np.arange(1.0, n + 1))
    # tracking: a stable A with a nonsingular static gain
    stable = -(np.abs(A).sum() + 1.0) * eye + np.triu(A, 1)
    tg = tracking_gains(StateSpace(stable, eye, eye))
    assert tg.Nx.shape == (n, n)
    L = kalman(d, eye, eye)
    SteadyStateKalman(d, L.L, L.M)
    Observer(d, observer_gain(d, np.linspace(0.1, 0.5, n)))
    IntegralStateFeedback(np.ones((n, n)), np.ones((n, n)), eye)


@VALID
@given(
    x0=st.lists(st.floats(-0.5, 0.5), min_size=4, max_size=4),
    k=st.integers(1, 20),
    dt=st.sampled_from([0.005, 0.01, 0.02]),
    u0=st.floats(-1.0, 1.0),
)
def test_valid_simulation_is_accepted(x0, k, dt, u0):
    res = simulate(_PLANT, _LAW, x0=x0, t_final=k * dt, dt_law=dt, u0=[u0], fast=False)
    assert np.all(np.isfinite(res.x))


_BAD = ["abc", {"a": 1}, [1, [2, 3]], object(), np.array(["x"]), 10**400, [np.nan], 1j]


@pytest.mark.parametrize("bad", _BAD, ids=repr)
def test_pid_ekf_ukf_refuse_malformed_arguments_with_a_rotorlab_error(bad):
    """The laws built on laws.base's shared checks (finite_number, positive_seconds,
    vec_or_default, limits, real_array) refuse every malformed argument by name (None is
    not in the list: it is the documented default of the optional ones)."""
    from rotorlab.laws import PID, ExtendedKalmanFilter, UnscentedKalmanFilter
    from rotorlab.models import WheelPendulum

    m = WheelPendulum()
    ok = {"Qw": np.eye(4), "Rv": 1e-4 * np.eye(2), "x0": np.zeros(4), "P0": np.eye(4)}
    cases = [
        *(
            lambda k=k: PID(**{**{"Kp": [1.0], "Ki": [0.0], "Kd": [0.0], "dt": 0.01}, k: bad})
            for k in ("Kp", "Ki", "Kd", "dt", "b", "c", "Tf", "u_min", "u_max")
        ),
        *(lambda k=k: ExtendedKalmanFilter(m, 0.01, **{**ok, k: bad}) for k in ok),
        lambda: ExtendedKalmanFilter(m, bad, **ok),
        lambda: UnscentedKalmanFilter(m, 0.01, **ok, alpha=bad),
    ]
    for make in cases:
        with pytest.raises(RotorlabError):
            make()


def test_weights_that_would_overflow_the_riccati_pencil_are_refused():
    """Found by the fuzzing above: Q = 1e308 everywhere (positive semidefinite) made the
    pencil's balancing overflow (a RuntimeWarning, an error under the test settings)."""
    from rotorlab.design import kalman
    from rotorlab.errors import InvalidWeightError

    huge = np.full((2, 2), 1e308)
    with pytest.raises(InvalidWeightError, match="would overflow"):
        lqr(SYS, huge, np.eye(1))
    with pytest.raises(InvalidWeightError, match="would overflow"):
        kalman(DSYS, huge, np.eye(1))


def test_a_batch_of_no_runs_is_refused():
    """Found by the fuzzing above: x0 of shape (0, n) reached the result assembly."""
    from rotorlab.errors import DimensionError
    from rotorlab.laws import StateFeedback
    from rotorlab.models import WheelPendulum
    from rotorlab.sim import simulate

    with pytest.raises(DimensionError, match="a batch of no runs"):
        simulate(WheelPendulum(), StateFeedback(np.zeros((1, 4))), x0=np.zeros((0, 4)),
                 t_final=0.1, dt_law=0.01)  # fmt: skip
