"""Compiled kernels of the runtime laws (rotorlab.laws.kernels): a compiled closed loop
equals its NumPy loop.

For each law and option, ``simulate(..., fast=True)`` (the compiled loop composed from
the kernels) is compared with ``fast=False`` (the NumPy law itself): states, commands,
measurements and estimates to round-off, the same events and outcomes, for a single run
and a batch. The plant is 003's quadrotor (its compiled kernel exists) linearized at
hover; the designs come from rotorlab.design.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import scipy.linalg as sl

from rotorlab.design import kalman, lqi, lqr, observer_gain
from rotorlab.laws import (
    PID,
    EncoderDifferentiator,
    IntegralStateFeedback,
    KalmanFilter,
    MedianFilter,
    Observer,
    OutputFeedback,
    ScheduledStateFeedback,
    StateFeedback,
    SteadyStateKalman,
    TiltCorrection,
    TrackingIntegral,
)
from rotorlab.laws import kernels as lk
from rotorlab.linear import discretize
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF
from rotorlab.sim import (
    RK4,
    ConstantReference,
    FullStateOutput,
    Sensor,
    StateBounds,
    bind,
    simulate,
)
from rotorlab.sim.kernels import Kernel, KernelContext

# Each case compiles a new closed loop (10-60 s on a cold cache): make test-compiled.
pytestmark = pytest.mark.compiled

# The kernels evaluate the laws' products and sums in the laws' order; BLAS may sum a
# dot product (and LAPACK a solve) in another order: ~1e-16 relative per step, grown by
# a stable closed loop over 100 steps to well below 1e-12 on signals of size <= 20.
TOL = 1e-12
DT = 0.01
MODEL = Quadrotor6DOF.preset("003")
X_EQ, U_EQ = MODEL.hover_state(), MODEL.hover_input()
Y_EQ = MODEL.h(X_EQ, U_EQ)
PLANT = FullStateOutput(MODEL)
SYSD = discretize(linearize(MODEL, operating_point(MODEL, X_EQ, U_EQ)), DT)
TRACKED = ("x", "y", "z", "psi")
T_IDX = [0, 1, 2, 8]  # the tracked outputs' states
Q_X = np.diag([1.0] * 3 + [0.1] * 3 + [1.0] * 3 + [0.1] * 3)
R_U = np.diag([1.0, 1000.0, 1000.0, 1000.0])
LQI = lqi(SYSD, sl.block_diag(Q_X, 0.05 * np.eye(4)), R_U, TRACKED)
K_LQR = lqr(SYSD, Q_X, R_U).K
DU = np.array([0.5, 0.05, 0.05, 0.01])  # command limits about hover: saturated at first
LO, HI = U_EQ - DU, U_EQ + DU
R_TRACK = X_EQ[T_IDX] + np.array([0.15, -0.1, 0.1, 0.05])
OPTS: dict[str, Any] = {"t_final": 1.0, "dt_law": DT, "integrator": RK4(dt=0.005), "u0": U_EQ}
SIGNALS = ("x", "y", "y_true", "u_cmd", "u", "r", "d", "estimates")


def initial(batch: bool) -> np.ndarray:
    """One initial state 0.17 m away from hover, or three different ones."""
    x0 = X_EQ.copy()
    x0[:3] += [0.1, -0.1, -0.1]
    if not batch:
        return x0
    X0 = np.tile(x0, (3, 1))
    X0[1, :3] = X_EQ[:3] + np.array([-0.05, 0.05, 0.1])
    X0[2, 6:9] += [0.03, -0.03, 0.05]
    X0[2, 9] = 0.3  # a roll-rate kick
    return X0


def assert_same(a: Any, b: Any) -> None:
    """Equal to round-off, with the same outcomes, lengths and events."""
    assert a.outcome == b.outcome and a.outcomes == b.outcomes and a.lengths == b.lengths
    assert a.events == b.events
    for name in SIGNALS:
        va, vb = getattr(a, name), getattr(b, name)
        assert (va is None) == (vb is None), name
        if va is not None:
            assert va.shape == vb.shape, name
            np.testing.assert_allclose(va, vb, rtol=TOL, atol=TOL, err_msg=name)


def compare(model: Any, law: Any, *, rng_seed: int | None = None, **kw: Any) -> Any:
    """Run the loop compiled and in NumPy (fresh generators of one seed); they agree."""
    kw = {**OPTS, **kw}

    def rng() -> dict[str, Any]:
        return {} if rng_seed is None else {"rng": np.random.default_rng(rng_seed)}

    bound = bind(model, law, **kw, **rng())
    assert bound.compiled is not None, bound.compiled_note
    fast = simulate(model, law, fast=True, **kw, **rng())
    slow = simulate(model, law, fast=False, **kw, **rng())
    assert_same(fast, slow)
    return slow


def saturated(res: Any, lo: np.ndarray, hi: np.ndarray) -> bool:
    u = res.u_cmd
    return bool(np.any(u <= lo) or np.any(u >= hi))


def context(n_runs: int = 1) -> KernelContext:
    return KernelContext(
        n_runs=n_runs,
        dt=DT,
        u0=np.zeros((n_runs, 4)),
        x0=np.zeros((n_runs, 12)),
        rng=None,
    )


# ---------------------------------------------------------------- IntegralStateFeedback

ISF_OPTIONS: dict[str, dict[str, Any]] = {
    "no limits": {},
    "limits, no anti-windup": {"u_min": LO, "u_max": HI},
    "clamping": {"u_min": LO, "u_max": HI, "anti_windup": "clamping"},
    "back-calculation": {"u_min": LO, "u_max": HI, "anti_windup": "back-calculation"},
    "back-calculation, Kb": {
        "u_min": LO,
        "u_max": HI,
        "anti_windup": "back-calculation",
        "Kb": -0.5 * np.linalg.pinv(LQI.Kz),
    },
    "upper limit only": {"u_max": HI, "anti_windup": "clamping"},
}


def isf(**opts: Any) -> IntegralStateFeedback:
    return IntegralStateFeedback.from_system(
        SYSD, LQI.Kx, LQI.Kz, TRACKED, x_eq=X_EQ, u_eq=U_EQ, **opts
    )


@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
@pytest.mark.parametrize("option", list(ISF_OPTIONS))
def test_integral_state_feedback(option: str, batch: bool) -> None:
    opts = ISF_OPTIONS[option]
    law = isf(**opts)
    res = compare(PLANT, law, x0=initial(batch), reference=ConstantReference(R_TRACK))
    if "u_min" in opts:
        assert saturated(res, LO, HI)


@pytest.mark.parametrize("mode", ["none", "clamping", "back-calculation"])
def test_integral_state_feedback_with_feedthrough_and_offsets(mode: str) -> None:
    """D_s != 0 (y_s uses the applied command) and an explicit y_eq (the offset cy)."""
    Cs = np.eye(12)[T_IDX]
    Ds = np.array([[0.0, 0.01, 0.0, 0.0], [0.0, 0.0, -0.01, 0.0], [0.002, 0, 0, 0], [0, 0, 0, 0.1]])
    law = IntegralStateFeedback(
        LQI.Kx,
        LQI.Kz,
        Cs,
        Ds,
        x_eq=X_EQ,
        u_eq=U_EQ,
        y_eq=Cs @ X_EQ + Ds @ U_EQ + 0.01,
        u_min=LO,
        u_max=HI,
        anti_windup=mode,
    )
    assert law._has_D and law._has_cy
    for batch in (False, True):
        compare(PLANT, law, x0=initial(batch), reference=ConstantReference(R_TRACK))


def test_integral_state_feedback_kernel_offers_step_measured_only_with_the_index() -> None:
    with_idx = isf().compiled_kernel(context())
    assert "step_measured" in with_idx.functions
    assert with_idx.state.shape == (1, 4)
    without = IntegralStateFeedback(LQI.Kx, LQI.Kz, np.eye(12)[T_IDX])
    assert "step_measured" not in without.compiled_kernel(context(3)).functions
    assert without.compiled_kernel(context(3)).state.shape == (3, 4)


@pytest.mark.parametrize("mode", ["none", "clamping", "back-calculation"])
def test_integral_kernels_equal_the_law_on_random_batches(mode: str) -> None:
    """Every branch of the anti-windup, row by row, against the NumPy law."""
    rng = np.random.default_rng(4)
    law = isf(u_min=LO, u_max=HI, anti_windup=mode)
    N = 200
    X = X_EQ + rng.normal(0.0, 1.0, (N, 12))
    R = R_TRACK + rng.normal(0.0, 1.0, (N, 4))
    Z = rng.normal(0.0, 3.0, (N, 4))
    YS = Y_EQ + rng.normal(0.0, 1.0, (N, 6))
    p = law.kernel_data()
    for measured in (False, True):
        S = Z.copy()
        U = np.empty((N, 4))
        if measured:
            lk.integral_feedback_step_measured(p, S, X, R, YS, U)
            u, s = law.step_measured(law.init(Z), X, R, YS)
        else:
            lk.integral_feedback_step(p, S, X, R, U)
            u, s = law.step(law.init(Z), X, R)
        assert np.any(U == LO) and np.any(U == HI) and np.any((U > LO) & (U < HI))
        np.testing.assert_allclose(U, u, rtol=1e-14, atol=1e-13)
        np.testing.assert_allclose(S, s.z, rtol=1e-14, atol=1e-13)
        if mode == "clamping":
            assert np.any(S == Z) and np.any(S != Z)  # frozen and updated integrators


# ---------------------------------------------------------------- TrackingIntegral

X_REF = X_EQ.copy()
X_REF[T_IDX] = R_TRACK
R_TI = np.concatenate([X_REF, U_EQ + np.array([0.1, 0.0, 0.0, 0.0])])


def tracking(anti_windup: str = "clamping", limits: bool = True) -> TrackingIntegral:
    lim = {"u_min": LO, "u_max": HI} if limits else {}
    return TrackingIntegral.from_gains(
        LQI.Kx,
        LQI.Kz,
        np.eye(12)[T_IDX],
        u_eq=U_EQ,
        anti_windup=anti_windup if limits else "none",
        measured_index=(0, 1, 2, 5),
        **lim,
    )


@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
@pytest.mark.parametrize("mode", ["no limits", "none", "clamping", "back-calculation"])
def test_tracking_integral(mode: str, batch: bool) -> None:
    law = tracking(mode, limits=mode != "no limits")
    res = compare(PLANT, law, x0=initial(batch), reference=ConstantReference(R_TI))
    if mode != "no limits":
        assert saturated(res, LO, HI)


def test_tracking_kernels_equal_the_law_on_random_batches() -> None:
    rng = np.random.default_rng(8)
    law = tracking("back-calculation")
    N = 100
    X = X_EQ + rng.normal(0.0, 1.0, (N, 12))
    R = R_TI + rng.normal(0.0, 0.5, (N, 16))
    Z = rng.normal(0.0, 2.0, (N, 4))
    Y = Y_EQ + rng.normal(0.0, 1.0, (N, 6))
    p = law.compiled_kernel(context(N)).data
    S, U = Z.copy(), np.empty((N, 4))
    lk.tracking_step(p, S, X, R, U)
    u, s = law.step(law.init()._replace(z=Z), X, R)
    np.testing.assert_allclose(U, u, rtol=1e-14, atol=1e-13)
    np.testing.assert_allclose(S, s.z, rtol=1e-14, atol=1e-13)
    S = Z.copy()
    lk.tracking_step_measured(p, S, X, R, Y, U)
    u, s = law.step_measured(law.init()._replace(z=Z), X, R, Y)
    np.testing.assert_allclose(U, u, rtol=1e-14, atol=1e-13)
    np.testing.assert_allclose(S, s.z, rtol=1e-14, atol=1e-13)


# ---------------------------------------------------------------- PID

# one loop per channel: thrust from z, the torques from the Euler angles
PID_SENSOR = Sensor(("z", "phi", "theta", "psi"))
PID_GAINS = {"Kp": [12.0, 1.2, 1.2, 0.3], "Ki": [6.0, 0.3, 0.3, 0.05], "Kd": [5.0, 0.3, 0.3, 0.1]}
R_PID = np.array([float(U_EQ[0]) / 12.0, 0.05, -0.05, 0.1])  # thrust ~ hover at z = 0
PID_LO, PID_HI = np.array([10.0, -0.2, -0.2, -0.02]), np.array([22.0, 0.2, 0.2, 0.02])
PID_OPTIONS: dict[str, dict[str, Any]] = {
    "plain": {},
    "filter Tf, weights": {"Tf": [0.05, 0.02, 0.02, 0.1], "b": 0.7, "c": [0.5, 0.0, 1.0, 0.2]},
    "filter N": {"N": 40.0},
    "limits": {"u_min": PID_LO, "u_max": PID_HI, "Tf": 0.02},
    "clamping": {"u_min": PID_LO, "u_max": PID_HI, "anti_windup": "clamping", "c": 0.3},
    "back-calculation": {"u_min": PID_LO, "u_max": PID_HI, "anti_windup": "back-calculation"},
    "back-calculation, Tt": {
        "u_min": PID_LO,
        "u_max": PID_HI,
        "anti_windup": "back-calculation",
        "Tt": [0.1, 0.05, 0.05, 0.2],
        "N": [20.0, 50.0, 50.0, 10.0],
    },
}


@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
@pytest.mark.parametrize("option", list(PID_OPTIONS))
def test_pid(option: str, batch: bool) -> None:
    opts = PID_OPTIONS[option]
    law = PID(**PID_GAINS, dt=DT, **opts)
    x0 = initial(batch)
    res = compare(
        MODEL,
        law,
        x0=x0,
        sensors=PID_SENSOR,
        reference=ConstantReference(R_PID),
        stop=StateBounds(upper={"z": 0.33}, status="stopped"),
    )
    if "u_min" in opts:
        assert saturated(res, PID_LO, PID_HI)
    if batch and option == "plain":  # runs 0 and 2 climb through the bound, run 1 does not
        assert [o.status for o in res.outcomes] == ["stopped", "completed", "stopped"]


def test_pid_kernel_equals_the_law_on_random_batches() -> None:
    rng = np.random.default_rng(2)
    N = 300
    for mode in ("none", "clamping", "back-calculation"):
        law = PID(**PID_GAINS, dt=DT, Tf=0.03, c=0.4, u_min=PID_LO, u_max=PID_HI, anti_windup=mode)
        Y = rng.normal(0.0, 1.0, (N, 4))
        R = rng.normal(0.0, 1.0, (N, 4))
        st = law.init(rng.normal(0.0, 1.0, (N, 4)), rng.normal(0.0, 1.0, (N, 4)))
        st = st._replace(
            integral=rng.normal(0.0, 10.0, (N, 4)), derivative=rng.normal(0.0, 1.0, (N, 4))
        )
        S = np.concatenate(st, axis=1)
        U = np.empty((N, 4))
        lk.pid_step(law.compiled_kernel(context(N)).data, S, Y, R, U)
        u, s = law.step(st, Y, R)
        assert np.any(U == PID_LO) and np.any(U == PID_HI)
        np.testing.assert_allclose(U, u, rtol=1e-14, atol=1e-13)
        np.testing.assert_allclose(S, np.concatenate(s, axis=1), rtol=1e-14, atol=1e-13)


# ---------------------------------------------------------------- KalmanFilter

QW = np.diag([1e-6] * 3 + [1e-4] * 3 + [1e-6] * 3 + [1e-3] * 3)
RV = np.diag([1e-4] * 3 + [1e-5] * 3)
P0 = np.diag([0.5] * 3 + [0.1] * 3 + [0.05] * 3 + [0.1] * 3)
NOISY = Sensor(tuple(MODEL.outputs), noise_variance=[1e-4] * 3 + [1e-5] * 3)


@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
@pytest.mark.parametrize("form", ["current", "predictor"])
def test_kalman_filter_with_state_feedback(form: str, batch: bool) -> None:
    law = OutputFeedback(
        StateFeedback(K_LQR, x_eq=X_EQ, u_eq=U_EQ, u_min=LO, u_max=HI),
        KalmanFilter(SYSD, QW, RV, P0, form=form),
        x_eq=X_EQ,
        u_eq=U_EQ,
        y_eq=Y_EQ,
    )
    res = compare(MODEL, law, x0=initial(batch), sensors=NOISY, rng_seed=3)
    assert res.estimates is not None and res.estimates.shape == res.x.shape


def test_kalman_kernels_equal_the_filter_on_random_batches() -> None:
    rng = np.random.default_rng(6)
    N, n = 20, 12
    for form in ("current", "predictor"):
        kf = KalmanFilter(SYSD, QW, RV, P0, form=form)
        X = rng.normal(0.0, 1.0, (N, n))
        L = rng.normal(0.0, 0.3, (N, n, n))
        P = P0 + L @ np.swapaxes(L, -1, -2)
        Y = rng.normal(0.0, 1.0, (N, 6))
        U = rng.normal(0.0, 1.0, (N, 4))
        st = kf.init(X, P)
        p = kf.compiled_kernel(context(N)).data
        S = np.concatenate([X, P.reshape(N, -1)], axis=1)
        XH = np.empty((N, n))
        lk.kalman_estimate(p, S, Y, XH)
        np.testing.assert_allclose(XH, kf.estimate(st, Y), rtol=1e-12, atol=1e-13)
        lk.kalman_predict(p, S, Y, U)
        s1 = kf.predict(st, Y, U)
        np.testing.assert_allclose(S[:, :n], s1.x, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(S[:, n:], s1.P.reshape(N, -1), rtol=1e-12, atol=1e-13)
        E = np.empty((N, n))
        lk.leading_estimate_of(p, S, E)
        np.testing.assert_array_equal(E, S[:, :n])


def test_kalman_filter_with_feedthrough() -> None:
    """D != 0: no current-form kernel (algebraic loop); the predictor subtracts D u."""
    from rotorlab.linear import StateSpace

    sys_d = StateSpace(SYSD.A, SYSD.B, SYSD.C, np.full((6, 4), 0.01), DT)
    assert isinstance(KalmanFilter(sys_d, QW, RV, P0).compiled_kernel(context()), str)
    kf = KalmanFilter(sys_d, QW, RV, P0, form="predictor")
    k = kf.compiled_kernel(context(5))
    rng = np.random.default_rng(1)
    Y, U = rng.normal(0.0, 1.0, (5, 6)), rng.normal(0.0, 1.0, (5, 4))
    S = k.state.copy()
    lk.kalman_predict(k.data, S, Y, U)
    s1 = kf.predict(kf.init(), Y, U)
    np.testing.assert_allclose(S[:, :12], s1.x, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(S[:, 12:], np.broadcast_to(s1.P.reshape(-1), (5, 144)), rtol=1e-12)


# ---------------------------------------------------------------- OutputFeedback compositions

KD = kalman(SYSD, QW, RV)
SSK = SteadyStateKalman.from_design(SYSD, KD, form="current")
OBS = Observer(SYSD, observer_gain(SYSD, np.linspace(0.8, 0.9, 12)))
NU = np.array([[0.0, 0.0, 2.0, 0.0], [0.0, 0.05, 0.0, 0.0], [-0.05, 0, 0, 0], [0, 0, 0, 0.01]])
FULL_MEASURED = (0, 1, 2, 6, 7, 8)  # the estimator's outputs in the 12 states


def composed(estimator: Any, controller: Any, **kw: Any) -> OutputFeedback:
    return OutputFeedback(controller, estimator, x_eq=X_EQ, u_eq=U_EQ, y_eq=Y_EQ, **kw)


COMPOSITIONS: dict[str, Any] = {
    "ssk + lqi, estimate": lambda: composed(SSK, isf(u_min=LO, u_max=HI, anti_windup="clamping")),
    "ssk + lqi, measurement": lambda: composed(
        SSK, isf(u_min=LO, u_max=HI, anti_windup="back-calculation"), integrate="measurement"
    ),
    "ssk + lqi, feedforward, limits, subset": lambda: composed(
        SSK,
        isf(u_min=LO, u_max=HI, anti_windup="clamping"),
        integrate="measurement",
        feedforward=NU,
        u_min=LO + 0.2 * DU,
        u_max=HI - 0.2 * DU,
        measured=FULL_MEASURED,
        ny=12,
    ),
    "kalman + lqi, measurement": lambda: composed(
        KalmanFilter(SYSD, QW, RV, P0), isf(), integrate="measurement", feedforward=NU
    ),
    "kalman predictor + lqi, subset": lambda: composed(
        KalmanFilter(SYSD, QW, RV, P0, form="predictor"),
        isf(u_min=LO, u_max=HI),
        measured=FULL_MEASURED,
        ny=12,
        u_max=HI,
    ),
    "observer + lqi, measurement, no limits": lambda: composed(OBS, isf(), integrate="measurement"),
}
TRACKING_COMPOSITIONS: dict[str, Any] = {
    "observer + tracking, estimate": lambda: composed(OBS, tracking("clamping")),
    "ssk + tracking, measurement": lambda: composed(
        SSK, tracking("back-calculation"), integrate="measurement"
    ),
    "kalman + tracking, measurement, subset": lambda: composed(
        KalmanFilter(SYSD, QW, RV, P0),
        tracking("none"),
        integrate="measurement",
        measured=FULL_MEASURED,
        ny=12,
    ),
}


@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
@pytest.mark.parametrize("name", list(COMPOSITIONS))
def test_output_feedback_with_integral_state_feedback(name: str, batch: bool) -> None:
    law = COMPOSITIONS[name]()
    model = PLANT if law.measured is not None else MODEL
    sensor = Sensor(tuple(model.outputs), noise_variance=1e-6)
    res = compare(
        model,
        law,
        x0=initial(batch),
        sensors=sensor,
        rng_seed=5,
        reference=ConstantReference(R_TRACK),
    )
    assert res.estimates is not None


@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
@pytest.mark.parametrize("name", list(TRACKING_COMPOSITIONS))
def test_output_feedback_with_tracking_integral(name: str, batch: bool) -> None:
    law = TRACKING_COMPOSITIONS[name]()
    model = PLANT if law.measured is not None else MODEL
    compare(model, law, x0=initial(batch), reference=ConstantReference(R_TI))


# ---------------------------------------------------------------- EncoderDifferentiator

# the differentiator's estimate interleaves angle and rate: (x, ẋ, y, ẏ, z, ż, φ, φ̇, ...)
PERM = [0, 3, 1, 4, 2, 5, 6, 9, 7, 10, 8, 11]


@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
def test_encoder_differentiator_with_state_feedback(batch: bool) -> None:
    x0 = initial(batch)
    dif = EncoderDifferentiator(
        DT, 0.02, nangles=6, ncommands=4, y0=Y_EQ + np.array([0.1, -0.1, -0.1, 0, 0, 0])
    )
    ctl = StateFeedback(K_LQR[:, PERM], x_eq=X_EQ[PERM], u_eq=U_EQ, u_min=LO, u_max=HI)
    law = OutputFeedback(ctl, dif)
    res = compare(
        MODEL, law, x0=x0, sensors=Sensor(tuple(MODEL.outputs), noise_variance=1e-8), rng_seed=1
    )
    assert res.estimates.shape[-1] == 12


def test_heli_scenario_law_with_the_encoder_differentiator() -> None:
    """The 001 helicopter's LQR fed by the differentiator (the scenario's law and sensor)."""
    from rotorlab.scenarios import heli

    S = heli.setup()
    law = heli.lqr_law(S, S.differentiator())
    x0 = np.radians([5.0, 0.0, 3.0, 0.0, -4.0, 0.0])
    kw: dict[str, Any] = {
        "x0": x0,
        "t_final": 1.0,
        "dt_law": S.dt,
        "integrator": RK4(dt=S.dt),
        "u0": S.u_trim,
        "sensors": S.sensor(),
        "reference": ConstantReference([0.1, 0.05]),
    }
    bound = bind(S.model, law, rng=S.rng(), **kw)
    if bound.compiled is None:
        assert "Helicopter3DOF" in bound.compiled_note, bound.compiled_note
        pytest.skip(f"the helicopter has no compiled kernel yet: {bound.compiled_note}")
    fast = simulate(S.model, law, fast=True, rng=S.rng(), **kw)
    slow = simulate(S.model, law, fast=False, rng=S.rng(), **kw)
    assert_same(fast, slow)


def test_differentiator_kernels_equal_the_estimator() -> None:
    rng = np.random.default_rng(0)
    dif = EncoderDifferentiator(DT, 0.05, nangles=3, ncommands=2, y0=[0.1, -0.2, 0.3])
    k = dif.compiled_kernel(context(4))
    S = k.state.copy()
    s = dif.init()
    XH, E = np.empty((4, 6)), np.empty((4, 6))
    for _ in range(20):
        Y = rng.normal(0.0, 1.0, (4, 3))
        lk.differentiator_estimate(k.data, S, Y, XH)
        np.testing.assert_allclose(XH, dif.estimate(s, Y), rtol=1e-15, atol=1e-15)
        lk.differentiator_predict(k.data, S, Y, np.zeros((4, 2)))
        s = dif.predict(s, Y, np.zeros(2))
        lk.differentiator_estimate_of(k.data, S, E)
        np.testing.assert_allclose(E, dif.estimate_of(s), rtol=1e-15, atol=1e-15)


# ---------------------------------------------------------------- MedianFilter, TiltCorrection


@pytest.mark.parametrize("window", [3, 5])
def test_median_filter_as_the_law(window: int) -> None:
    """u = median of the last samples (thrust from a noisy, outlier-prone 'z' shifted to hover)."""
    law = MedianFilter(window, nchannels=4)
    sensor = Sensor(
        ("z", "phi", "theta", "psi"),
        bias=[float(U_EQ[0]), 0.0, 0.0, 0.0],
        noise_variance=1e-4,
        outlier_probability=0.2,
        outlier_values=(0.0, 0.5),
    )
    x0 = initial(False)
    res = compare(MODEL, law, x0=x0, sensors=sensor, rng_seed=9, t_final=0.3)
    assert np.any(res.y == 0.5)  # outliers came, the median removed most of them
    # a batch: the compiled rows equal single NumPy runs (the NumPy filter takes one run)
    clean = Sensor(("z", "phi", "theta", "psi"), bias=[float(U_EQ[0]), 0.0, 0.0, 0.0])
    X0 = initial(True)
    kw = {**OPTS, "t_final": 0.3, "sensors": clean}
    fast = simulate(MODEL, law, fast=True, x0=X0, **kw)
    for i in range(3):
        one = simulate(MODEL, law, fast=False, x0=X0[i], **kw)
        np.testing.assert_allclose(fast.x[:, i], one.x, rtol=TOL, atol=TOL)
        np.testing.assert_allclose(fast.u_cmd[:, i], one.u_cmd, rtol=TOL, atol=TOL)


def test_median_kernel_equals_the_filter() -> None:
    rng = np.random.default_rng(1)
    law = MedianFilter(5, nchannels=3)
    k = law.compiled_kernel(context())
    S, s = k.state.copy(), law.init()
    U = np.empty((1, 3))
    for _ in range(12):
        y = rng.normal(0.0, 1.0, 3)
        lk.median_step(k.data, S, y[None, :], np.zeros((1, 0)), U)
        u, s = law.step(s, y, np.zeros(0))
        np.testing.assert_array_equal(U[0], u)
        np.testing.assert_array_equal(S[0, :15], s.window.reshape(-1))
        assert S[0, 15] == s.pos and S[0, 16] == float(s.primed)


def test_tilt_correction_kernel_equals_the_block() -> None:
    rng = np.random.default_rng(3)
    law = TiltCorrection()
    k = law.compiled_kernel(context())
    q = rng.normal(0.0, 1.0, (50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    Y = np.concatenate([q, rng.uniform(0.0, 5.0, (50, 1))], axis=1)
    U = np.empty((50, 3))
    lk.tilt_correction_step(k.data, k.state, Y, np.zeros((50, 0)), U)
    for i in range(50):
        np.testing.assert_array_equal(U[i], law.step((), Y[i], np.zeros(0))[0])
    bad = np.array([[1.0, 0.0, 0.0, 0.0, -1.0], [np.nan, 0.0, 0.0, 0.0, 1.0]])
    lk.tilt_correction_step(k.data, k.state[:0], bad, np.zeros((2, 0)), U[:2])
    assert np.all(np.isnan(U[:2]))  # where the block raises, the kernel's command is NaN


# ---------------------------------------------------------------- ScheduledStateFeedback

Q_S, R_S = np.eye(12), np.diag([1.0, 100.0, 100.0, 100.0])
X_SREF = X_EQ.copy()
X_SREF[[0, 1, 8]] += [0.2, -0.1, 0.1]
R_SCHED = np.concatenate([X_SREF, U_EQ])


@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
@pytest.mark.parametrize("limits", [False, True], ids=["no limits", "limits"])
def test_scheduled_state_feedback(limits: bool, batch: bool) -> None:
    lo, hi = U_EQ - 0.2 * DU, U_EQ + 0.2 * DU
    lim = {"u_min": lo, "u_max": hi} if limits else {}
    law = ScheduledStateFeedback(MODEL, DT, Q_S, R_S, lqr(SYSD, Q_S, R_S).P, **lim)
    res = compare(PLANT, law, x0=initial(batch), reference=ConstantReference(R_SCHED), t_final=0.5)
    if limits:
        assert saturated(res, lo, hi)


def test_scheduled_kernel_needs_a_complex_right_hand_side() -> None:
    law = ScheduledStateFeedback(MODEL, DT, Q_S, R_S, lqr(SYSD, Q_S, R_S).P)
    k = law.compiled_kernel(context(2))
    assert k.state.shape == (2, 144) and k.children[0].functions["rhs"].endswith("quadrotor_rhs")

    class RealOnly:
        """A model whose compiled rhs cannot take the complex step (a wrong signature)."""

        nstates, ninputs, ndisturbances = 12, 4, 7

        def compiled_kernel(self, ctx: Any) -> Kernel:
            rhs = {"rhs": "rotorlab.models.kernels:select_outputs"}
            return Kernel(functions=rhs, data=((), np.zeros(0, np.int64)), state=np.zeros((1, 0)))

    real = ScheduledStateFeedback(MODEL, DT, Q_S, R_S, lqr(SYSD, Q_S, R_S).P)
    object.__setattr__(real, "model", RealOnly())
    assert "complex" in real.compiled_kernel(context())


@pytest.mark.parametrize("scale", [1e-3, 0.1, 0.5, 1.5, 4.0, 40.0])
def test_expm_kernel_equals_scipy(scale: float) -> None:
    """Every Padé degree (3 to 13) and scaling of the kernel's expm, against scipy."""
    rng = np.random.default_rng(int(scale * 1000))
    for _ in range(5):
        E = rng.normal(0.0, 1.0, (16, 16))
        E *= scale / np.abs(E).sum(axis=0).max()
        a, b = lk.expm(E), sl.expm(E)
        assert np.abs(a - b).max() <= 1e-13 * max(1.0, np.abs(b).max())
