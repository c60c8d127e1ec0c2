"""Compiled kernels of the quaternion attitude laws (rotorlab.laws.attitude_kernels):
the compiled closed loop equals its NumPy loop (reference 000, sections VIII-IX).

``OutputFeedback(QuaternionAttitudeFeedback, QuaternionKalman)`` flies the nonlinear
EAGLE (its compiled right-hand side) through a roll step, a yaw-rate reference that
carries the yaw reference through ±π (where q and -q swap) and a disturbance torque,
with IMU noise and gyro biases; ``simulate(..., fast=True)`` (the compiled loop built
from the kernels) is compared with ``fast=False`` (the NumPy laws), for LQI, LQR and
LQI with conditional integration and turn-rate feedforward, a single run and a batch of
three. The kernels are also compared row by row with the laws
on random batches that cover every sign branch.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from scipy.linalg import block_diag

from rotorlab.design import kalman, lqi
from rotorlab.laws import OutputFeedback, QuaternionAttitudeFeedback, QuaternionKalman
from rotorlab.laws import attitude_kernels as ak
from rotorlab.laws.observer import EstimatorState
from rotorlab.linear import with_output_disturbance
from rotorlab.models import EagleQuadcopter
from rotorlab.rotation import from_euler, qmul, qnormalize
from rotorlab.sim import RK4, KeyframeProfile, StepDisturbance, bind, simulate
from rotorlab.sim.kernels import KernelContext
from rotorlab.sim.sensors import Sensor

# Each loop case compiles a new closed loop (10-60 s on a cold cache): make test-compiled.
pytestmark = pytest.mark.compiled

MODEL = EagleQuadcopter()
DT = 0.005
R2D = np.pi / 180.0
TQ = MODEL.attitude_model().discretize(DT)
AUG = with_output_disturbance(
    MODEL.attitude_model(inputs="voltage").discretize(DT), ["wx", "wy", "wz"]
)
DESIGN = lqi(
    TQ,
    block_diag(np.diag([400.0] * 3 + [1.0] * 3 + [1e-4] * 3), np.eye(3)),
    np.eye(3),
    outputs=["q1", "q2", "q3"],
)
KD = kalman(AUG, np.diag([1e-8] * 3 + [1e-4] * 3 + [1e-2] * 3 + [1e-8] * 3), np.diag([1e-5] * 6))
KX = np.hstack([DESIGN.Kx, np.zeros((3, 3))])
PSI0 = 3.0  # heading at take-off, 8 deg short of π: the yaw-rate stick carries it across


class TakeOffKalman(QuaternionKalman):
    """The filter with its initial estimate at the take-off heading PSI0 (simulate starts
    every law from ``init()``; the default identity would be 172 deg off the true yaw)."""

    def init(self, x0: Any = None) -> EstimatorState:
        return super().init(np.r_[from_euler(0.0, 0.0, PSI0), np.zeros(9)] if x0 is None else x0)


QK = TakeOffKalman(AUG, KD.M)
SIGNALS = ("x", "y", "y_true", "u_cmd", "u", "r", "d", "estimates")

# The kernels compile the laws' own row functions (same expressions, same order). What
# may differ: libm's cos/sin in numba against NumPy's (SIMD) versions, by an ulp, and an
# a * b + c the compiler contracts into an FMA; the stable closed loop does not amplify
# such ulps. Measured on this machine: bit-identical, every signal of every case below.
# 1e-12 (as the other kernel matrices) still flags any real difference of the arithmetic.
TOL = 1e-12


# 000's plain LQI and LQR, and the LQI with conditional integration (below 2 deg of
# error: the roll step freezes the integrators, the torque does not) and the turn-rate
# feedforward (the yaw-rate stick): every branch of the kernel
VARIANTS: dict[str, dict[str, Any]] = {
    "lqi": {"Kz": DESIGN.Kz},
    "lqr": {},
    "lqi-gated-ff": {"Kz": DESIGN.Kz, "integrate_within": 2.0 * R2D, "rate_feedforward": True},
}


def law(variant: str) -> OutputFeedback:
    ctl = QuaternionAttitudeFeedback(KX, DT, psi0=PSI0, **VARIANTS[variant])
    return OutputFeedback(ctl, QK, u_min=0.0, u_max=1.0)


def initial(batch: bool) -> np.ndarray:
    """At the take-off heading, or three runs: that one, rolled 5 deg, and across ±π."""
    x0 = MODEL.hover_state((0.0, 0.0, 10.0))
    x0[6:10] = from_euler(0.0, 0.0, PSI0)
    if not batch:
        return x0
    X0 = np.tile(x0, (3, 1))
    X0[1, 6:10] = from_euler(5.0 * R2D, 0.0, PSI0)
    X0[2, 6:10] = -from_euler(-2.0 * R2D, 3.0 * R2D, -3.1)  # q0 < 0, yaw beyond -π + 0.04
    X0[2, 10:13] = [0.2, -0.1, 0.3]  # a rate kick
    return X0


def options(x0: np.ndarray) -> dict[str, Any]:
    vh = MODEL.hover_voltage()
    prof = KeyframeProfile(
        ("roll", "pitch", "yaw_rate", "throttle"),
        (
            ((0, 0, "step"), (0.5, 10, "step")),
            ((0, 0, "step"), (0.8, -5, "step")),
            ((0, 0, "step"), (0.2, 30, "step")),  # ψ_r passes π at 0.47 s
            ((0, vh, "step"),),
        ),
        (R2D, R2D, R2D, 1.0),
    )
    sensors = [
        Sensor(("q0", "q1", "q2", "q3"), noise_variance=1e-6),
        Sensor(("wx", "wy", "wz"), noise_variance=1e-5, bias=[0.01, -0.01, 0.005]),
    ]
    return {
        "x0": x0,
        "t_final": 1.5,
        "dt_law": DT,
        "integrator": RK4(dt=DT),
        "u0": MODEL.hover_input(),
        "sensors": sensors,
        "reference": prof.reference(),
        "disturbances": [StepDisturbance(("tau_x", "tau_y"), (1.0, 1.2), (0.3, -0.2))],
    }


def assert_same(a: Any, b: Any) -> None:
    """Equal to TOL, with the same outcomes, lengths and events."""
    assert a.outcome == b.outcome and a.outcomes == b.outcomes and a.lengths == b.lengths
    assert a.events == b.events
    for name in SIGNALS:
        va, vb = getattr(a, name), getattr(b, name)
        assert (va is None) == (vb is None), name
        if va is not None:
            assert va.shape == vb.shape, name
            np.testing.assert_allclose(va, vb, rtol=TOL, atol=TOL, err_msg=name)


@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_compiled_attitude_loop_equals_the_numpy_loop(variant: str, batch: bool) -> None:
    ctl = law(variant)
    kw = options(initial(batch))
    bound = bind(MODEL, ctl, **kw, rng=np.random.default_rng(3))
    assert bound.compiled is not None, bound.compiled_note
    fast = simulate(MODEL, ctl, fast=True, **kw, rng=np.random.default_rng(3))
    slow = simulate(MODEL, ctl, fast=False, **kw, rng=np.random.default_rng(3))
    assert fast.backend == "compiled" and slow.backend == "numpy"
    assert_same(fast, slow)
    # the loop is not trivial: it completes, saturates the motors at the steps, and the
    # yaw reference did cross ±π (the attitude's q0 changes sign)
    assert [o.status for o in slow.outcomes] == ["completed"] * (3 if batch else 1)
    assert np.any(slow.u_cmd == 1.0) and np.any(slow.u_cmd == 0.0)
    q0 = slow.x[..., 6]
    assert np.any(q0 > 0.0) and np.any(q0 < 0.0)
    if variant == "lqi-gated-ff":  # the options act in the loop: it flies differently
        plain = simulate(MODEL, law("lqi"), fast=False, **kw, rng=np.random.default_rng(3))
        assert np.abs(plain.x[..., 6:13] - slow.x[..., 6:13]).max() > 1e-3
    assert slow.estimates is not None and slow.estimates.shape[-1] == 13


# ---------------------------------------------------------------- kernels row by row
def context(n_runs: int) -> KernelContext:
    return KernelContext(
        n_runs=n_runs, dt=DT, u0=np.zeros((n_runs, 4)), x0=np.zeros((n_runs, 17)), rng=None
    )


def random_rows(rng: np.random.Generator, n: int, size: int) -> np.ndarray:
    """Rows ``(unit quaternion with either sign of q0, O(1) rest)``."""
    return np.hstack([qnormalize(rng.normal(size=(n, 4))), rng.normal(0.0, 0.5, (n, size - 4))])


def test_quaternion_kalman_kernels_equal_the_filter_on_random_batches() -> None:
    rng = np.random.default_rng(31)
    N = 200
    X, Y = random_rows(rng, N, 13), random_rows(rng, N, 7)
    Y[: N // 2, :4] *= rng.uniform(0.5, 2.0, (N // 2, 1))  # not unit: normalized
    U = rng.normal(0.5, 0.1, (N, 4))
    k = QK.compiled_kernel(context(N))
    assert k.state.shape == (N, 13)
    np.testing.assert_array_equal(k.state[:, :4], np.broadcast_to(from_euler(0, 0, PSI0), (N, 4)))
    np.testing.assert_array_equal(k.state[:, 4:], 0.0)
    XH = np.empty((N, 13))
    ak.quaternion_kalman_estimate(k.data, X, Y, XH)
    # the same expressions; numba's sqrt and NumPy's are both correctly rounded, but the
    # compiler may contract a * b + c into an FMA: an ulp on O(1) values (measured: 0)
    np.testing.assert_allclose(XH, QK.estimate(EstimatorState(X), Y), rtol=0, atol=1e-15)
    S = X.copy()
    ak.quaternion_kalman_advance(k.data, S, Y, U)
    np.testing.assert_allclose(S, QK.predict(EstimatorState(X), Y, U).x, rtol=0, atol=1e-15)


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_attitude_feedback_kernel_equals_the_law_on_random_batches(variant: str) -> None:
    rng = np.random.default_rng(32)
    N = 300
    ctl = law(variant).controller
    nz = ctl.integrators
    S = np.c_[rng.uniform(-np.pi, np.pi, N), rng.normal(0.0, 0.05, (N, nz))]
    S[:3, 0] = [np.pi - 0.005, -np.pi, 0.0]  # the wrap edges (dt ψ̇ below reaches π)
    X = random_rows(rng, N, 13)
    R = np.c_[rng.uniform(-0.6, 0.6, (N, 2)), rng.normal(0.0, 1.0, N), rng.uniform(0.3, 0.7, N)]
    R[:3, 2] = [1.0, 0.0, 0.0]
    # half the estimates within 1.5 deg of the reference (either sign): the gate's open side
    h = N // 2
    small = qnormalize(np.c_[np.ones(h), rng.uniform(-0.0075, 0.0075, (h, 3))])
    near = qmul(ctl.reference_quaternion(S[h:], R[h:]), small)
    X[h:, :4] = near * rng.choice([-1.0, 1.0], (h, 1))
    k = ctl.compiled_kernel(context(N))
    assert k.state.shape == (N, 1 + nz)
    np.testing.assert_array_equal(k.state[:, 0], PSI0)
    Sk, U = S.copy(), np.empty((N, 4))
    ak.attitude_feedback_step(k.data, Sk, X, R, U)
    u, s = ctl.step(S, X, R)
    # libm's cos/sin in numba against NumPy's SIMD ones: an ulp in q_r, times gains up
    # to 36 on O(1) errors: 1e-13 on the commands, 1e-15 on the states (measured: 0)
    np.testing.assert_allclose(U, u, rtol=0, atol=1e-13)
    np.testing.assert_allclose(Sk, s, rtol=0, atol=1e-15)
    assert Sk[0, 0] == -np.pi and Sk[1, 0] == -np.pi  # π wraps to -π, -π stays
    if nz:
        moved = np.any(Sk[:, 1:] != S[:, 1:], axis=1)
        if ctl.integration_gate < 1.0:  # both sides of the gate were taken
            assert np.any(moved) and not np.all(moved)
            assert not np.any(moved[:h])  # random attitudes, 34 deg off or more: frozen
        else:
            assert np.all(moved)
