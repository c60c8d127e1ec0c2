"""Quaternion attitude control and estimation of reference 000 (sections VIII-IX).

- ``EagleQuadcopter.attitude_model``: 000's reduced attitude model at hover ("Closed-loop
  system": q0 eliminated, (q1, q2, q3), ω, differential motor speeds), checked against a
  second derivation, the reduced-quaternion linearization of the full nonlinear model.
- ``QuaternionKalman``: the multiplicative steady-state Kalman filter; to first order the
  linear ``SteadyStateKalman``, and invariant under a rotation of the world frame.
- ``QuaternionAttitudeFeedback``: RC sticks to 000's reference quaternion ("Euler angles
  to quaternions", canonicalized), the body-frame error quaternion, LQR/LQI and 000's
  mixer, each checked against an independent NumPy computation with rotorlab.rotation.
- A closed loop on the nonlinear EAGLE: a 10 deg roll step and a disturbance torque.

The compiled kernels are compared with these laws in tests/test_attitude_kernels.py.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from scipy.linalg import block_diag

from rotorlab.design import kalman, lqi
from rotorlab.errors import DimensionError, DomainError, InvalidOptionError, ParameterError
from rotorlab.laws import (
    OutputFeedback,
    QuaternionAttitudeFeedback,
    QuaternionKalman,
    SteadyStateKalman,
)
from rotorlab.laws.attitude import EAGLE_MIXER, RC_REFERENCES
from rotorlab.laws.observer import EstimatorState
from rotorlab.linear import StateSpace, controllability, with_output_disturbance
from rotorlab.modeling import linearize, trim
from rotorlab.models import EagleQuadcopter
from rotorlab.rotation import from_euler, qcanonical, qconj, qmul, qnorm, qnormalize, to_euler
from rotorlab.sim import RK4, KeyframeProfile, StepDisturbance, simulate
from rotorlab.sim.sensors import Sensor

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
KX = np.hstack([DESIGN.Kx, np.zeros((3, 3))])  # zero columns for the gyro-bias states
N_EST = AUG.nstates + 1  # (q0..q3, wx, wy, wz, n_x, n_y, n_z, d_wx, d_wy, d_wz)
N_MEAS = AUG.noutputs + 1  # (q0..q3, wx, wy, wz)

# 000 "Signals to motors", written out: v1 = c + ux + uy - uz, v2 = c + ux - uy + uz,
# v3 = c - ux + uy + uz, v4 = c - ux - uy - uz. Columns: (c, u_x, u_y, u_z).
MIXER_000 = np.array(
    [
        [1.0, 1.0, 1.0, -1.0],
        [1.0, 1.0, -1.0, 1.0],
        [1.0, -1.0, 1.0, 1.0],
        [1.0, -1.0, -1.0, -1.0],
    ]
)
SIGNS = MIXER_000[:, 1:]  # s_ij: motor i's sign in the torque signal j = x, y, z


def random_quaternions(rng: np.random.Generator, n: int) -> np.ndarray:
    """Uniformly random unit quaternions (both signs of q0)."""
    return qnormalize(rng.normal(size=(n, 4)))


def kalman_state(rng: np.random.Generator, n: int) -> np.ndarray:
    """Random estimates ``(q̂ unit, rest)`` with the rest of realistic size."""
    return np.hstack([random_quaternions(rng, n), rng.normal(0.0, 0.5, (n, N_EST - 4))])


def measurement(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.hstack([random_quaternions(rng, n), rng.normal(0.0, 0.5, (n, N_MEAS - 4))])


# ============================================================================ attitude_model
def reduced_full_linearization() -> StateSpace:
    """The full 17-state model trimmed at hover and linearized with q0 eliminated."""
    fixed = ("x", "y", "z", "q0", "q1", "q2", "q3")
    guess = MODEL.hover_state()
    guess[13:17] *= 1.01  # let trim find the hover speeds itself
    op = trim(MODEL, guess, MODEL.hover_input() * 0.99, fixed_states=fixed)
    # trim's tol 1e-9 on max|f|: n_i to ~1e-9 / k2 ~ 4e-11 rev/s of 65.5 (6e-13 relative)
    np.testing.assert_allclose(op.x, MODEL.hover_state(), rtol=0, atol=1e-9)
    return linearize(MODEL, op, reduced_quaternion=True)


def attitude_maps(states: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """``P`` (9, 16) from the full reduced state to (q_v, ω, n_x, n_y, n_z) with 000's
    differential speeds ``n_j = ¼ Σ_i s_ij n_i``, and ``E`` (16, 9) embedding them back
    (``n_i = Σ_j s_ij n_j``, no common speed, no translation); ``P E = I``."""
    iq = [states.index(s) for s in ("q1", "q2", "q3")]
    iw = [states.index(s) for s in ("wx", "wy", "wz")]
    im = [states.index(s) for s in ("n1", "n2", "n3", "n4")]
    P = np.zeros((9, len(states)))
    E = np.zeros((len(states), 9))
    P[0:3, iq] = np.eye(3)
    P[3:6, iw] = np.eye(3)
    P[6:9, im] = 0.25 * SIGNS.T
    E[iq, 0:3] = np.eye(3)
    E[iw, 3:6] = np.eye(3)
    E[im, 6:9] = SIGNS
    # the mixer's columns are orthogonal with |s_j|² = 4: exactly
    np.testing.assert_array_equal(P @ E, np.eye(9))
    return P, E


@pytest.fixture(scope="module")
def full() -> StateSpace:
    return reduced_full_linearization()


def test_mixer_signs_are_000s():
    np.testing.assert_array_equal(EAGLE_MIXER, MIXER_000)
    c, u = 0.3, np.array([0.01, -0.02, 0.03])
    np.testing.assert_allclose(MODEL.mix(c, *u), MIXER_000 @ np.r_[c, u], rtol=1e-15)


@pytest.mark.parametrize("inputs", ["torque", "voltage"])
def test_attitude_model_equals_the_reduced_linearization_of_the_full_model(full, inputs):
    """000 "Closed-loop system": (q1, q2, q3, ω, n_x, n_y, n_z) at hover, linearized."""
    sys = MODEL.attitude_model(inputs=inputs)
    P, E = attitude_maps(full.states)
    A = P @ full.A @ E
    # torque signals enter the motors through the mixer: dv/du_j = s_j; voltages directly
    B = P @ full.B @ (SIGNS if inputs == "torque" else np.eye(4))
    out = [full.outputs.index(y) for y in ("q1", "q2", "q3", "wx", "wy", "wz")]
    C = full.C[out] @ E
    # Complex-step Jacobians are exact to round-off (~1e-16 relative); the entries span
    # 0.5 (q̇ = ½ ω) to k2 k1 = 3330 (ṅ per volt): 1e-12 of the largest entry of each.
    for mine, ref in ((sys.A, A), (sys.B, B), (sys.C, C)):
        np.testing.assert_allclose(mine, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    np.testing.assert_array_equal(sys.D, 0.0)
    assert sys.dt is None
    # decoupled at hover: the attitude rows do not see position, velocity or the common
    # speed (the complement of E's columns); same round-off bound as above
    np.testing.assert_allclose(
        P @ full.A @ (np.eye(16) - E @ P), 0.0, atol=1e-12 * np.abs(full.A).max()
    )
    if inputs == "voltage":  # the common signal c does not turn the quadcopter
        np.testing.assert_allclose(sys.B @ np.ones(4), 0.0, atol=1e-12 * np.abs(sys.B).max())
    assert sys.states == ("q1", "q2", "q3", "wx", "wy", "wz", "n_x", "n_y", "n_z")
    assert sys.outputs == ("q1", "q2", "q3", "wx", "wy", "wz")
    assert sys.inputs == (("u_x", "u_y", "u_z") if inputs == "torque" else MODEL.inputs)


def test_attitude_model_entries_are_000s_constants():
    """000: q̇_v = ½ ω, ω̇_j = k3_j n_j + k4_j ṅ_j, ṅ_j = k2 (k1 u_j - n_j)."""
    k = MODEL.attitude_constants()
    sys = MODEL.attitude_model()
    A, B = np.zeros((9, 9)), np.zeros((9, 3))
    A[0:3, 3:6] = 0.5 * np.eye(3)
    for j in range(3):
        A[3 + j, 6 + j] = k.k3[j] - k.k4[j] * k.k2  # k3 n + k4 k2 (k1 u - n)
        A[6 + j, 6 + j] = -k.k2
        B[3 + j, j] = k.k4[j] * k.k2 * k.k1
        B[6 + j, j] = k.k2 * k.k1
    # the same products in another order: a few ulp
    np.testing.assert_allclose(sys.A, A, rtol=1e-15, atol=0)
    np.testing.assert_allclose(sys.B, B, rtol=1e-15, atol=0)
    # 000's k4^{x,y} = 0: roll and pitch torques do not act through ṅ
    assert sys.B[3, 0] == sys.B[4, 1] == 0.0 and sys.B[5, 2] > 0.0
    # voltages: u_j = ¼ Σ_i s_ij v_i (EagleQuadcopter.unmix)
    v = np.array([0.61, 0.52, 0.57, 0.55])
    u_torque = MODEL.unmix(v)[1:]
    np.testing.assert_allclose(
        MODEL.attitude_model(inputs="voltage").B @ v, sys.B @ u_torque, rtol=1e-13, atol=1e-12
    )  # a sum of four terms of size ~2000 that cancel to ~100: 1e-13 relative round-off


@pytest.mark.parametrize(
    "sys",
    [
        MODEL.attitude_model(),
        MODEL.attitude_model(inputs="voltage"),
        MODEL.attitude_model().discretize(DT),
    ],
    ids=["continuous torque", "continuous voltage", "discrete torque"],
)
def test_attitude_model_is_controllable(sys):
    """000: "Verify that it is controllable", "Are you sure?": SVD rank and PBH."""
    rep = controllability(sys)
    assert rep.rank == 9 and rep.full, str(rep)
    if sys.dt is not None:
        # the design model is far from rank loss: sigma_min 4e-4 against the rank tolerance
        # 9 eps sigma_max ~ 2e-13; a margin of 1e6 is robust to any parameter round-off
        assert rep.smallest_singular_value > 1e6 * rep.tol
    # (The continuous Krylov matrices span ~1e15 .. 10 with a rank tolerance of ~9 (the
    # smallest singular value 1.5 times it): the SVD there is only just conclusive, so PBH
    # and the discrete SVD carry the proof.)


def test_attitude_model_rejects_unknown_inputs():
    with pytest.raises(ParameterError, match="'torque' or 'voltage'"):
        MODEL.attitude_model(inputs="volts")


# ============================================================================ QuaternionKalman
QK = QuaternionKalman(AUG, KD.M)


def test_quaternion_kalman_sizes_and_names():
    assert (QK.nstates, QK.noutputs, QK.ninputs) == (13, 7, 4)
    assert QK.states == ("q0", "q1", "q2", "q3", *AUG.states[3:])
    assert QK.measurements == ("q0", "q1", "q2", "q3", "wx", "wy", "wz")
    assert not QK.estimate_needs_u
    x = QK.init().x
    np.testing.assert_array_equal(x, np.r_[1.0, np.zeros(12)])
    Aq, Ar, Bq, Br, C, M = QK.parts()
    np.testing.assert_array_equal(Aq, AUG.A[:3, 3:])
    np.testing.assert_array_equal(Ar, AUG.A[3:, 3:])
    np.testing.assert_array_equal(Bq, AUG.B[:3])
    np.testing.assert_array_equal(Br, AUG.B[3:])
    np.testing.assert_array_equal(C, AUG.C[3:, 3:])
    np.testing.assert_array_equal(M, KD.M)
    assert not M.flags.writeable


def test_quaternion_kalman_is_the_linear_filter_to_first_order():
    """About q = (1, 0, 0, 0) the multiplicative filter is SteadyStateKalman (000's filter
    of the reduced model): with state, measurement and input of size ε the difference is
    O(ε²), i.e. it shrinks 100-fold per decade of ε."""
    # L = A M (uncorrelated noise), so predicting from x̂[k|k] is the linear predictor
    np.testing.assert_allclose(KD.L, AUG.A @ KD.M, rtol=0, atol=1e-14)
    lin = SteadyStateKalman(AUG, KD.L, KD.M)
    rng = np.random.default_rng(11)
    for _ in range(5):
        a, c, b = rng.normal(size=12), rng.normal(size=6), rng.normal(size=4)
        errs = []
        for eps in (1e-4, 1e-5, 1e-6):
            q, qm = qnormalize(np.r_[1.0, eps * a[:3]]), qnormalize(np.r_[1.0, eps * c[:3]])
            x_q, y_q = np.r_[q, eps * a[3:]], np.r_[qm, eps * c[3:]]
            x_l, y_l = np.r_[q[1:], eps * a[3:]], np.r_[qm[1:], eps * c[3:]]
            u = eps * b
            est_q, st_q = QK.step(EstimatorState(x_q), y_q, u)
            est_l, st_l = lin.step(EstimatorState(x_l), y_l, u)
            d_est = np.abs(est_q[1:] - est_l).max()
            d_pred = np.abs(st_q.x[1:] - st_l.x).max()
            errs.append(max(d_est, d_pred) / eps**2)
            assert np.abs(est_l).max() > 1e-2 * eps  # the compared signals are O(ε), not 0
        # measured: (0.112, 0.112, 0.112) for the first direction; a linear (O(ε)) term
        # would make err / ε² grow 10-fold per decade of ε. Round-off at ε = 1e-6 is
        # ~1e-16 * 1e-6 / 1e-12 = 1e-10 of err / ε², so the ratios hold to 1e-3.
        assert max(errs) < 1.0
        np.testing.assert_allclose(errs, errs[0], rtol=1e-3)


def run_filter(qk: QuaternionKalman, x0: np.ndarray, Y: np.ndarray, U: np.ndarray):
    """(estimates x̂[k|k], states x̂[k+1|k]) over the rows of Y and U."""
    st = qk.init(x0)
    est, pred = [], []
    for y, u in zip(Y, U, strict=True):
        e, st = qk.step(st, y, u)
        est.append(e)
        pred.append(st.x)
    return np.array(est), np.array(pred)


def synthetic_data(
    rng: np.random.Generator, k: int = 60, *, hover: bool = False
) -> tuple[np.ndarray, ...]:
    """A tumbling attitude (or a near-hover one) measured with noise and random signs,
    biased noisy rates, voltages about hover, and an initial estimate 17 deg off."""
    q = np.array([1.0, 0.0, 0.0, 0.0]) if hover else qnormalize(np.array([0.8, 0.3, -0.4, 0.2]))
    w = np.array([0.05, -0.03, 0.08]) if hover else np.array([0.5, -0.3, 0.8])
    Y = np.empty((k, N_MEAS))
    for i in range(k):
        q = qnormalize(qmul(q, np.r_[1.0, 0.5 * DT * w]))
        qm = qnormalize(q + rng.normal(0.0, 1e-3, 4)) * rng.choice([-1.0, 1.0])
        Y[i] = np.r_[qm, w + 0.02 + rng.normal(0.0, 3e-3, 3)]
    U = 0.56 + rng.normal(0.0, 0.02, (k, 4))
    q0 = qnormalize(qmul(Y[0, :4], np.array([0.987, 0.1, -0.1, 0.05])))
    x0 = np.r_[q0, rng.normal(0.0, 0.1, 9)]
    return x0, Y, U


@pytest.mark.parametrize("hover", [False, True], ids=["tumbling", "hover"])
@pytest.mark.parametrize("yaw_deg", [30.0, 90.0, 180.0, -179.0, 250.0])
def test_quaternion_kalman_is_invariant_under_a_rotation_of_the_world(yaw_deg, hover):
    """Left-multiplying every quaternion (estimate and measurement) by a fixed yaw p:
    q̂⁻* ⊗ q_m and all body-frame quantities are unchanged, q̂ becomes p ⊗ q̂. A yaw of
    180 deg takes hover (1, 0, 0, 0) to (0, 0, 0, 1), where the linear filter in
    (q1, q2, q3) with q0 = sqrt(1 - |q_v|²) > 0 no longer applies; this one does not care."""
    p = from_euler(0.0, 0.0, yaw_deg * R2D)
    x0, Y, U = synthetic_data(np.random.default_rng(5), hover=hover)
    est, pred = run_filter(QK, x0, Y, U)
    Yr = Y.copy()
    Yr[:, :4] = qmul(p, Y[:, :4])
    x0r = np.r_[qmul(p, x0[:4]), x0[4:]]
    est_r, pred_r = run_filter(QK, x0r, Yr, U)
    # a Hamilton product of unit quaternions costs ~4 ulp per step; the filter's error
    # dynamics are stable, so 60 steps stay within 1e-13 on O(1) signals
    np.testing.assert_allclose(est_r[:, 4:], est[:, 4:], rtol=0, atol=1e-13)
    np.testing.assert_allclose(pred_r[:, 4:], pred[:, 4:], rtol=0, atol=1e-13)
    np.testing.assert_allclose(est_r[:, :4], qmul(p, est[:, :4]), rtol=0, atol=1e-13)
    np.testing.assert_allclose(pred_r[:, :4], qmul(p, pred[:, :4]), rtol=0, atol=1e-13)
    # the filter does work on these data: its attitude converges from 17 deg off the
    # measurement to 2 deg in 60 steps (measured, both data sets)
    off = np.linalg.norm(qmul(qconj(est[:, :4]), Y[:, :4])[:, 1:], axis=1)
    assert off[-1] < 0.2 * off[0]
    if hover and yaw_deg == 180.0:
        assert np.abs(est_r[:, 0]).max() < 0.2  # the rotated estimate has q0 ~ 0


def test_quaternion_kalman_is_invariant_under_a_general_rotation_of_the_world():
    """The same for a rotation about a tilted axis (nothing singles out the yaw)."""
    p = qnormalize(np.array([0.2, -0.6, 0.5, 0.6]))
    x0, Y, U = synthetic_data(np.random.default_rng(6))
    est, pred = run_filter(QK, x0, Y, U)
    Yr = Y.copy()
    Yr[:, :4] = qmul(p, Y[:, :4])
    est_r, pred_r = run_filter(QK, np.r_[qmul(p, x0[:4]), x0[4:]], Yr, U)
    # as for the yaw (above)
    np.testing.assert_allclose(est_r[:, 4:], est[:, 4:], rtol=0, atol=1e-13)
    np.testing.assert_allclose(pred_r[:, :4], qmul(p, pred[:, :4]), rtol=0, atol=1e-13)


def test_quaternion_kalman_q_and_minus_q_measurements_give_the_same_estimate():
    rng = np.random.default_rng(7)
    X, Y, U = kalman_state(rng, 50), measurement(rng, 50), rng.normal(0.5, 0.1, (50, 4))
    Yneg, Yscaled = Y.copy(), Y.copy()
    Yneg[:, :4] *= -1.0
    Yscaled[:, :4] *= 2.5  # not unit: normalized by the filter
    e, s = QK.step(EstimatorState(X), Y, U)
    e_neg, s_neg = QK.step(EstimatorState(X), Yneg, U)
    # negating every product and the sign factor is exact in IEEE arithmetic
    np.testing.assert_array_equal(e_neg, e)
    np.testing.assert_array_equal(s_neg.x, s.x)
    e_sc, _ = QK.step(EstimatorState(X), Yscaled, U)
    # the innovation is divided by |q_m| = 2.5 instead of 1: a few ulp
    np.testing.assert_allclose(e_sc, e, rtol=0, atol=1e-15)


def test_quaternion_kalman_keeps_unit_quaternions():
    rng = np.random.default_rng(8)
    x0, Y, U = synthetic_data(rng, 200)
    Y[:, :4] *= rng.uniform(0.5, 2.0, (200, 1))  # measured quaternions not unit
    est, pred = run_filter(QK, x0 * np.r_[[1.3] * 4, [1.0] * 9], Y, U)  # x̂0 not unit either
    # each estimate is divided by its computed norm: |q̂| = 1 to a few ulp
    np.testing.assert_allclose(qnorm(est[:, :4]), 1.0, rtol=0, atol=4e-16)
    np.testing.assert_allclose(qnorm(pred[:, :4]), 1.0, rtol=0, atol=4e-16)


def test_quaternion_kalman_batches_equal_single_calls():
    rng = np.random.default_rng(9)
    N = 7
    X, Y, U = kalman_state(rng, N), measurement(rng, N), rng.normal(0.5, 0.1, (N, 4))
    est = QK.estimate(EstimatorState(X), Y)
    e2, st = QK.step(EstimatorState(X), Y, U)
    pred = QK.predict(EstimatorState(X), Y, U).x
    assert est.shape == e2.shape == st.x.shape == pred.shape == (N, N_EST)
    for i in range(N):
        ei, si = QK.step(EstimatorState(X[i]), Y[i], U[i])
        assert ei.shape == si.x.shape == (N_EST,)
        # the same elementwise IEEE operations on rows and on columns: equal to the bit
        np.testing.assert_array_equal(est[i], ei)
        np.testing.assert_array_equal(st.x[i], si.x)
        np.testing.assert_array_equal(pred[i], si.x)
    np.testing.assert_array_equal(e2, est)
    # one state broadcast against a batch of measurements, and a (2, 3) batch
    eb = QK.estimate(EstimatorState(X[0]), Y)
    np.testing.assert_array_equal(eb[3], QK.estimate(EstimatorState(X[0]), Y[3]))
    e23, s23 = QK.step(EstimatorState(X[:6].reshape(2, 3, -1)), Y[:6].reshape(2, 3, -1), U[0])
    assert e23.shape == s23.x.shape == (2, 3, N_EST)
    np.testing.assert_array_equal(e23.reshape(6, -1), est[:6])
    assert QK.estimate_of(st) is st.x


def test_quaternion_kalman_errors():
    M = KD.M
    with pytest.raises(InvalidOptionError, match="current form only"):
        QuaternionKalman(AUG, M, form="predictor")
    with pytest.raises(DimensionError, match="x0 must have 13 entries"):
        QK.init(np.r_[1.0, np.zeros(11)])
    with pytest.raises(DimensionError, match="x0 must have 13"):
        QK.init(1.0)
    with pytest.raises(DimensionError, match="M must have shape"):
        QuaternionKalman(AUG, M[:, :5])
    with pytest.raises(DomainError, match="discretize"):
        QuaternionKalman(MODEL.attitude_model(inputs="voltage"), np.zeros((9, 6)))
    # not the reduced structure: motor speeds first (A[:3, :3] = e^(-k2 dt) I), rates
    # first (their block is I too, but q then feeds them), D != 0, too few states
    for first, problem in (
        ([6, 7, 8], r"A\[:3, :3\] must be the identity"),
        ([3, 4, 5], r"A\[3:, :3\]"),
    ):
        perm = first + [i for i in range(12) if i not in first]
        swapped = StateSpace(AUG.A[np.ix_(perm, perm)], AUG.B[perm], AUG.C[:, perm], AUG.D, DT)
        with pytest.raises(DimensionError, match="not a reduced attitude model.*" + problem):
            QuaternionKalman(swapped, M)
    with_d = StateSpace(AUG.A, AUG.B, AUG.C, np.full((6, 4), 0.01), DT)
    with pytest.raises(DimensionError, match=r"D must be zero.*attitude_model"):
        QuaternionKalman(with_d, M)
    small = StateSpace(np.eye(3), np.zeros((3, 1)), np.eye(3), np.zeros((3, 1)), DT)
    with pytest.raises(DimensionError, match="at least one more state"):
        QuaternionKalman(small, np.zeros((3, 3)))
    coupled = StateSpace(AUG.A + np.eye(12, k=-3) * 1e-3, AUG.B, AUG.C, AUG.D, DT)
    with pytest.raises(DimensionError, match=r"A\[3:, :3\] must be zero"):
        QuaternionKalman(coupled, M)


# ============================================================================ feedback
def error_quaternion(r: np.ndarray, psi: np.ndarray, qhat: np.ndarray) -> np.ndarray:
    """000's q_r from the sticks, canonical; the body-frame error q_r* ⊗ q̂, canonical."""
    qr = qcanonical(from_euler(r[..., 0], r[..., 1], psi))
    return qcanonical(qmul(qconj(qr), qhat))


def feedback_inputs(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    """States (ψ_r, z), estimates (q̂, rest) and sticks covering every sign case."""
    S = np.c_[rng.uniform(-np.pi, np.pi, n), rng.normal(0.0, 0.05, (n, 3))]
    X = kalman_state(rng, n)
    R = np.c_[
        rng.uniform(-0.6, 0.6, (n, 2)),  # roll, pitch (up to 34 deg)
        rng.normal(0.0, 1.0, n),  # yaw rate
        rng.uniform(0.3, 0.7, n),  # throttle
    ]
    return S, X, R


def test_feedback_error_quaternion_is_the_canonical_body_frame_error():
    """q_e = q_r* ⊗ q̂ with both made canonical (000: q_r0 > 0 and "use the scalar part
    of q_e to regularise its vector part"); observed through z+ = z - q_e,v."""
    rng = np.random.default_rng(21)
    N = 400
    S, X, R = feedback_inputs(rng, N)
    S[:, 1:] = 0.0
    law = QuaternionAttitudeFeedback(KX, DT, Kz=DESIGN.Kz)
    _, s_new = law.step(S, X, R)
    qe = error_quaternion(R, S[:, 0], X[:, :4])
    # products of unit quaternions, in another order: a few ulp
    np.testing.assert_allclose(-s_new[:, 1:], qe[:, 1:], rtol=0, atol=1e-15)
    # the sample covers both signs of q_r0 (before canonicalizing) and of q_e0
    qr_raw = from_euler(R[:, 0], R[:, 1], S[:, 0])
    assert np.any(qr_raw[:, 0] < 0) and np.any(qr_raw[:, 0] > 0)
    raw_e0 = np.sum(qcanonical(qr_raw) * X[:, :4], axis=1)
    assert np.any(raw_e0 < 0) and np.any(raw_e0 > 0)
    np.testing.assert_allclose(
        law.reference_quaternion(S, R), qcanonical(qr_raw), rtol=0, atol=0
    )  # the same function of rotorlab.rotation


def test_feedback_command_is_the_mixer_of_the_lqi_torques():
    """u = mixer @ (c, -Kx (q_e,v, x_rest) - Kz z), computed here with NumPy."""
    rng = np.random.default_rng(22)
    N = 50
    S, X, R = feedback_inputs(rng, N)
    Kx, Kz = rng.normal(0.0, 1.0, (3, 12)), rng.normal(0.0, 1.0, (3, 3))
    law = QuaternionAttitudeFeedback(Kx, DT, Kz=Kz)
    u, s_new = law.step(S, X, R)
    qe = error_quaternion(R, S[:, 0], X[:, :4])
    e = np.hstack([qe[:, 1:], X[:, 4:]])
    torques = -e @ Kx.T - S[:, 1:] @ Kz.T
    u_ref = np.hstack([R[:, 3:4], torques]) @ MIXER_000.T
    # sums of ~15 products of O(1) terms, in another order: 1e-14 absolute
    np.testing.assert_allclose(u, u_ref, rtol=0, atol=1e-14)
    np.testing.assert_allclose(s_new[:, 1:], S[:, 1:] - qe[:, 1:], rtol=0, atol=1e-15)
    assert u.shape == (N, 4) and s_new.shape == (N, 4)


def test_feedback_at_the_reference_commands_the_throttle_only():
    """q̂ = q_r, rest 0, z = 0: no torque, every motor gets c (000's hover)."""
    law = QuaternionAttitudeFeedback(KX, DT, Kz=DESIGN.Kz, psi0=0.4)
    r = np.array([0.1, -0.2, 0.0, 0.56])
    qr = qcanonical(from_euler(0.1, -0.2, 0.4))
    for sign in (1.0, -1.0):  # -q_r is the same attitude
        u, s = law.step(law.init(), np.r_[sign * qr, np.zeros(9)], r)
        # q_e = ±(1, ~1e-17): torques of ~1e-16 Kx ~ 1e-14
        np.testing.assert_allclose(u, 0.56, rtol=0, atol=1e-13)
        np.testing.assert_allclose(s, [0.4, 0, 0, 0], rtol=0, atol=1e-15)


def test_feedback_sign_rolls_towards_the_reference():
    """A roll reference above the estimate gives +u_x (motors 1, 2 up: roll about +x)."""
    law = QuaternionAttitudeFeedback(KX, DT, Kz=DESIGN.Kz)
    u, _ = law.step(law.init(), np.r_[1.0, np.zeros(12)], np.array([0.1, 0.0, 0.0, 0.5]))
    c, ux, uy, uz = MODEL.unmix(u)
    assert ux > 0.0 and c == pytest.approx(0.5, abs=1e-15)
    assert abs(uy) < 1e-12 * ux and abs(uz) < 1e-12 * ux  # diagonal design: roll only


def test_feedback_yaw_reference_integrates_and_wraps():
    law = QuaternionAttitudeFeedback(KX, DT, Kz=DESIGN.Kz, psi0=3.0)
    x = np.r_[1.0, np.zeros(12)]
    rate = 2.0
    s = law.init()
    psis = []
    for _ in range(400):  # 2 s at 2 rad/s: through +π once
        _, s = law.step(s, x, np.array([0.0, 0.0, rate, 0.5]))
        psis.append(s[0])
    psis = np.array(psis)
    k = np.arange(1, 401)
    expect = (3.0 + k * DT * rate + np.pi) % (2 * np.pi) - np.pi
    # 400 additions of dt * rate = 0.01 rounded each time: 400 * 4e-16 < 1e-12
    np.testing.assert_allclose(psis, expect, rtol=0, atol=1e-12)
    assert np.all((psis >= -np.pi) & (psis < np.pi))
    assert np.any(psis < 0.0) and np.any(psis > 3.0)  # it did wrap
    # exact edges: ψ = π wraps to -π, -π stays
    for start, rate_, want in ((np.pi - 0.01, 2.0, -np.pi), (-np.pi, 0.0, -np.pi)):
        law_e = QuaternionAttitudeFeedback(KX, 0.005, psi0=start)
        _, s_e = law_e.step(law_e.init(), x, np.array([0.0, 0.0, rate_, 0.5]))
        # π - 0.01 + 0.005 * 2: one rounding of 4e-16
        assert s_e[0] == pytest.approx(want, abs=1e-15)
    # the yaw reference enters q_r: with ψ_r = 90 deg and a level estimate at ψ = 0,
    # q_e = q_r* is a -90 deg yaw
    law90 = QuaternionAttitudeFeedback(KX, 1.0, Kz=DESIGN.Kz, psi0=np.pi / 2)
    _, s90 = law90.step(law90.init(), x, np.array([0.0, 0.0, 0.0, 0.5]))
    np.testing.assert_allclose(-s90[1:], [0.0, 0.0, -np.sqrt(0.5)], rtol=0, atol=1e-15)


def test_feedback_integrators_accumulate_the_error():
    """z+ = z - q_e,v from nonzero z (LQI of rotorlab.design.lqi: z+ = z + r - y)."""
    law = QuaternionAttitudeFeedback(KX, DT, Kz=DESIGN.Kz)
    q = from_euler(0.05, -0.02, 0.01)
    x = np.r_[q, np.zeros(9)]
    s = np.array([0.0, 0.1, -0.2, 0.3])
    for _ in range(3):
        s_prev = s
        _, s = law.step(s, x, np.array([0.0, 0.0, 0.0, 0.5]))
        np.testing.assert_allclose(s[1:], s_prev[1:] - q[1:], rtol=0, atol=1e-16)


def test_feedback_integrate_within_gates_the_integrators():
    """Conditional integration: z+ = z - q_e,v only while the error angle is below the
    limit (|q_e,v| = sin(angle / 2)); the command is the same either way."""
    lim = 5.0 * R2D
    gated = QuaternionAttitudeFeedback(KX, DT, Kz=DESIGN.Kz, integrate_within=lim)
    plain = QuaternionAttitudeFeedback(KX, DT, Kz=DESIGN.Kz)
    assert plain.integration_gate == 2.0  # above any |q_e,v|² <= 1: always on
    assert gated.integration_gate == pytest.approx(np.sin(0.5 * lim) ** 2, rel=1e-15)
    np.testing.assert_array_equal(gated.integrator_gain, DESIGN.Kz)
    assert QuaternionAttitudeFeedback(KX, DT).integrator_gain.shape == (3, 0)
    s = np.array([0.0, 0.1, -0.2, 0.3])
    r = np.array([0.0, 0.0, 0.0, 0.5])
    for angle_deg, runs in ((3.0, True), (4.99, True), (5.01, False), (30.0, False)):
        # an error about a tilted axis, of the given angle
        axis = np.array([0.6, -0.48, 0.64])
        q = np.r_[np.cos(0.5 * angle_deg * R2D), np.sin(0.5 * angle_deg * R2D) * axis]
        x = np.r_[q, np.zeros(9)]
        u_g, s_g = gated.step(s, x, r)
        u_p, s_p = plain.step(s, x, r)
        np.testing.assert_array_equal(u_g, u_p)
        if runs:
            np.testing.assert_array_equal(s_g, s_p)
        else:
            np.testing.assert_array_equal(s_g[1:], s[1:])  # frozen, exactly
        assert s_g[0] == s_p[0] == 0.0


def test_feedback_rate_feedforward_subtracts_the_turn_rates():
    """ω_r = ψ̇_r (-sin θ_r, sin φ_r cos θ_r, cos φ_r cos θ_r), checked against the body
    rates of the reference quaternion itself: ω = 2 vec(q_r* ⊗ dq_r/dψ) ψ̇ (000's
    q̇ = ½ q ⊗ (0, ω)), by central differences."""
    rng = np.random.default_rng(25)
    N = 40
    S, X, R = feedback_inputs(rng, N)
    ff = QuaternionAttitudeFeedback(KX, DT, Kz=DESIGN.Kz, rate_feedforward=True)
    u, s_new = ff.step(S, X, R)
    phi, theta, psi, yaw_rate = R[:, 0], R[:, 1], S[:, 0], R[:, 2:3]
    h = 1e-5
    dq = (from_euler(phi, theta, psi + h) - from_euler(phi, theta, psi - h)) / (2 * h)
    w_r = 2.0 * qmul(qconj(from_euler(phi, theta, psi)), dq)[:, 1:] * yaw_rate
    c_t = np.cos(theta)
    w_closed = yaw_rate * np.c_[-np.sin(theta), np.sin(phi) * c_t, np.cos(phi) * c_t]
    # central difference: O(h²) = 1e-10 truncation, eps / h = 2e-11 round-off
    np.testing.assert_allclose(w_r, w_closed, rtol=0, atol=1e-9)
    qe = error_quaternion(R, S[:, 0], X[:, :4])
    rest = X[:, 4:].copy()
    rest[:, :3] -= w_closed
    torques = -np.hstack([qe[:, 1:], rest]) @ KX.T - S[:, 1:] @ DESIGN.Kz.T
    u_ref = np.hstack([R[:, 3:4], torques]) @ MIXER_000.T
    # as for the command without feedforward; the law's half-angle products for sin θ,
    # cos θ, ... differ from np.sin(θ) by an ulp, times gains of up to 36
    np.testing.assert_allclose(u, u_ref, rtol=0, atol=1e-13)
    # the integrators and the yaw reference do not change
    _, s_plain = QuaternionAttitudeFeedback(KX, DT, Kz=DESIGN.Kz).step(S, X, R)
    np.testing.assert_array_equal(s_new, s_plain)
    # with the estimate turning at ω_r (and no attitude error, z = 0) there is no torque
    X2 = np.zeros((N, 13))
    X2[:, :4] = qcanonical(from_euler(R[:, 0], R[:, 1], S[:, 0]))
    X2[:, 4:7] = w_closed
    u2, _ = ff.step(np.c_[S[:, :1], np.zeros((N, 3))], X2, R)
    np.testing.assert_allclose(u2, np.repeat(R[:, 3:4], 4, axis=1), rtol=0, atol=1e-13)


def test_feedback_reference_trajectory_is_what_the_steps_use():
    law = QuaternionAttitudeFeedback(KX, DT, Kz=DESIGN.Kz, psi0=3.0)
    T = 200
    t = np.arange(T) * DT
    R = np.c_[0.2 * np.sin(3 * t), -0.1 * np.ones(T), 2.0 * np.ones(T), 0.5 * np.ones(T)]
    traj = law.reference_trajectory(R)
    assert traj.shape == (T, 4)
    s = law.init()
    x = np.r_[1.0, np.zeros(12)]
    for k in range(T):
        # the reference the step at k uses: from its state before the step
        np.testing.assert_allclose(traj[k], law.reference_quaternion(s, R[k]), rtol=0, atol=1e-15)
        _, s = law.step(s, x, R[k])
    assert np.all(traj[:, 0] >= 0.0)  # canonical, through ψ_r = ±π (3 + 2 * 1 s)


def test_lqr_variant_has_the_yaw_reference_only():
    law = QuaternionAttitudeFeedback(KX, DT)
    assert law.integrators == 0 and law.Kz is None
    np.testing.assert_array_equal(law.init(), [0.0])
    rng = np.random.default_rng(23)
    S, X, R = feedback_inputs(rng, 20)
    u, s = law.step(S[:, :1], X, R)
    assert u.shape == (20, 4) and s.shape == (20, 1)
    qe = error_quaternion(R, S[:, 0], X[:, :4])
    u_ref = np.hstack([R[:, 3:4], -np.hstack([qe[:, 1:], X[:, 4:]]) @ KX.T]) @ MIXER_000.T
    # as for the LQI command (above), with gains of up to 36
    np.testing.assert_allclose(u, u_ref, rtol=0, atol=1e-13)
    # the LQI law with z = 0 commands the same
    u_lqi, _ = QuaternionAttitudeFeedback(KX, DT, Kz=DESIGN.Kz).step(
        np.c_[S[:, :1], np.zeros((20, 3))], X, R
    )
    np.testing.assert_array_equal(u_lqi, u)  # Kz z adds exact zeros


def test_feedback_batches_equal_single_calls():
    rng = np.random.default_rng(24)
    S, X, R = feedback_inputs(rng, 6)
    law = QuaternionAttitudeFeedback(KX, DT, Kz=DESIGN.Kz)
    u, s = law.step(S, X, R)
    assert u.shape == (6, 4) and s.shape == (6, 4)
    for i in range(6):
        ui, si = law.step(S[i], X[i], R[i])
        assert ui.shape == (4,) and si.shape == (4,)
        # NumPy may evaluate cos/sin of an array with SIMD code that differs from the
        # scalar libm by an ulp: 1e-15 on O(1) commands
        np.testing.assert_allclose(ui, u[i], rtol=0, atol=1e-14)
        np.testing.assert_allclose(si, s[i], rtol=0, atol=1e-15)
    # one law state broadcast against a batch of estimates
    ub, sb = law.step(S[0], X, R[0])
    assert ub.shape == (6, 4) and sb.shape == (6, 4)
    np.testing.assert_allclose(ub[2], law.step(S[0], X[2], R[0])[0], rtol=0, atol=1e-14)


def test_feedback_names_and_sizes():
    law = QuaternionAttitudeFeedback(KX, DT, Kz=DESIGN.Kz, inputs=("m1", "m2", "m3", "m4"))
    assert (law.nin, law.nref, law.nout, law.integrators) == (13, 4, 4, 3)
    assert law.references == RC_REFERENCES == ("roll", "pitch", "yaw_rate", "throttle")
    assert law.command_names == ("m1", "m2", "m3", "m4")
    assert QuaternionAttitudeFeedback(KX, DT).command_names == ("v1", "v2", "v3", "v4")
    np.testing.assert_array_equal(law.mixer, EAGLE_MIXER)
    two = QuaternionAttitudeFeedback(KX, DT, mixer=MIXER_000[:2])  # a custom mixer
    u_two, _ = two.step(two.init(), np.r_[1.0, np.zeros(12)], np.ones(4))
    assert two.nout == 2 and u_two.shape == (2,)
    # composes with the filter: nin = the filter's nstates, nout = its ninputs
    OutputFeedback(law, QK, u_min=0.0, u_max=1.0)


def test_feedback_errors():
    with pytest.raises(DimensionError, match="Kx must have shape"):
        QuaternionAttitudeFeedback(KX[:2], DT)
    with pytest.raises(
        DimensionError, match=r"Kx needs at least the columns of q_e1\.\.q_e3 and of the body"
    ):
        QuaternionAttitudeFeedback(KX[:, :5], DT)
    with pytest.raises(DimensionError, match="2-D matrix"):
        QuaternionAttitudeFeedback(KX[0], DT)
    for dt in (0.0, -0.005):
        with pytest.raises(ParameterError, match="dt must be a positive number of seconds"):
            QuaternionAttitudeFeedback(KX, dt)
    with pytest.raises(ParameterError, match="dt must be finite"):
        QuaternionAttitudeFeedback(KX, float("nan"))
    with pytest.raises(DimensionError, match="Kz must have shape"):
        QuaternionAttitudeFeedback(KX, DT, Kz=np.eye(3)[:, :2])
    with pytest.raises(DimensionError, match="mixer must have shape"):
        QuaternionAttitudeFeedback(KX, DT, mixer=MIXER_000[:, :3])
    with pytest.raises(DimensionError, match="inputs names 3 commands, the mixer has 4 rows"):
        QuaternionAttitudeFeedback(KX, DT, inputs=("a", "b", "c"))
    with pytest.raises(ParameterError, match="psi0 must be a finite angle"):
        QuaternionAttitudeFeedback(KX, DT, psi0=np.inf)
    for lim in (0.0, -0.1, 3.2, np.nan):
        with pytest.raises(
            ParameterError, match=r"integrate_within must be an error angle in \(0, π\]"
        ):
            QuaternionAttitudeFeedback(KX, DT, Kz=DESIGN.Kz, integrate_within=lim)
    with pytest.raises(ParameterError, match="rate_feedforward must be True or False"):
        QuaternionAttitudeFeedback(KX, DT, rate_feedforward=1)
    with pytest.raises(DimensionError, match=r"R must be \(T, 4\) sticks"):
        QuaternionAttitudeFeedback(KX, DT).reference_trajectory(np.zeros((5, 3)))
    # without the zero columns of the bias states: nin = 9 + 1 (the full quaternion)
    with pytest.raises(DimensionError, match="feeds back 10 states but the estimator estimates 13"):
        OutputFeedback(QuaternionAttitudeFeedback(DESIGN.Kx, DT), QK)


# ============================================================================ closed loop
def closed_loop(lqi_: bool, tau_x: float) -> Any:
    """The 000 attitude loop on the nonlinear EAGLE: a 10 deg roll step at 1 s, a body
    torque tau_x from 2 s, noisy IMU with gyro bias (the Kalman's bias states)."""
    law = OutputFeedback(
        QuaternionAttitudeFeedback(KX, DT, Kz=DESIGN.Kz if lqi_ else None),
        QK,
        u_min=0.0,
        u_max=1.0,
    )
    vh = MODEL.hover_voltage()
    prof = KeyframeProfile(
        ("roll", "pitch", "yaw_rate", "throttle"),
        (
            ((0, 0, "step"), (1, 10, "step")),
            ((0, 0, "step"),),
            ((0, 0, "step"),),
            ((0, vh, "step"),),
        ),
        (R2D, 1.0, 1.0, 1.0),
    )
    sens = [
        Sensor(("q0", "q1", "q2", "q3"), noise_variance=1e-6),
        Sensor(("wx", "wy", "wz"), noise_variance=1e-5, bias=[0.01, -0.01, 0.005]),
    ]
    return simulate(
        MODEL,
        law,
        x0=MODEL.hover_state((0, 0, 10)),
        t_final=6.0,
        dt_law=DT,
        integrator=RK4(dt=DT),
        u0=MODEL.hover_input(),
        sensors=sens,
        reference=prof.reference(),
        disturbances=[StepDisturbance(("tau_x",), (2.0,), (tau_x,))],
        rng=np.random.default_rng(0),
        fast=False,
    )


# 0.3 N m: the LQR's steady roll error is then ~0.4 deg, eight times the LQI's bound
# (with 000's smaller 0.05 N m it is ~0.05 deg, not distinguishable from noise).
TAU_X = 0.3


@pytest.fixture(scope="module")
def loops() -> dict[str, Any]:
    return {"lqi": closed_loop(True, TAU_X), "lqr": closed_loop(False, TAU_X)}


def attitude_error_deg(res: Any) -> np.ndarray:
    """2 vec(q_r* ⊗ q) in deg (small-angle rotation vector) against roll 10 deg, true q."""
    qr = from_euler(10.0 * R2D, 0.0, 0.0)
    qe = qcanonical(qmul(qconj(qr), res.x[:, 6:10]))
    return 2.0 * qe[:, 1:] / R2D


@pytest.mark.parametrize("variant", ["lqi", "lqr"])
def test_closed_loop_roll_step_settles(loops, variant):
    res = loops[variant]
    assert res.outcome.status == "completed" and res.backend == "numpy"
    err = attitude_error_deg(res)
    t = res.t
    # before the step: hover within 0.2 deg (measured 0.09 / 0.12 deg with the IMU noise)
    assert np.abs(2.0 * res.x[(t > 0.5) & (t < 1.0), 7:10] / R2D).max() < 0.2
    # settled to 2 % of the 10 deg step within 0.6 s (measured: the last sample outside
    # the band at 1.55 s with LQI, 1.25 s with LQR), until the torque arrives at 2 s
    assert np.abs(err[(t >= 1.6) & (t < 2.0)]).max() < 0.2
    # LQI overshoots (its integrator charges during the rise, no feedforward): peak roll
    # 12.3 deg measured; LQR does not (peak 9.97 deg: the noise about 10 deg)
    peak = to_euler(res.x[t < 2.0, 6:10])[:, 0].max() / R2D
    if variant == "lqi":
        assert 11.5 < peak < 13.0
    else:
        assert peak < 10.2
    # the motors saturate at the step (limits on OutputFeedback) and stay in [0, 1]
    assert res.u_cmd.max() == 1.0 and res.u_cmd.min() == 0.0
    # the gyro biases are estimated (states 10..12 of the estimate); the filter attributes
    # part of the unmodeled torque to the roll-rate bias, so only pitch and yaw are
    # compared: within 2e-3 rad/s of (-0.01, 0.005) after 6 s (measured 5e-4)
    np.testing.assert_allclose(res.estimates[-1, 11:13], [-0.01, 0.005], rtol=0, atol=2e-3)


def test_closed_loop_disturbance_torque_leaves_no_steady_error_with_lqi(loops):
    """000's reason for LQI: a constant torque leaves an attitude error under LQR only."""
    window = loops["lqi"].t >= 5.0  # last second: 3 s after the torque step
    mean = {k: attitude_error_deg(r)[window].mean(axis=0) for k, r in loops.items()}
    # LQI: measured (0.016, 0.003, -0.011) deg: the IMU noise averaged over 1 s (~0.005
    # deg), the bias estimate still converging and ~0.05 deg per N m because the integrators
    # act on the *estimated* error and the filter, which has no torque state, lets q̂ sit
    # slightly off q under the torque
    assert np.linalg.norm(mean["lqi"]) < 0.05
    # LQR: a proportional error about x, measured 0.396 deg
    assert mean["lqr"][0] > 0.3
    assert abs(mean["lqr"][1]) < 0.05 and abs(mean["lqr"][2]) < 0.05


def test_yaw_wrap_stays_in_range_one_ulp_below_pi():
    """The wrap p - 2π floor((p + π) / 2π) alone gives -π - 1 ulp for p one ulp below π
    (the quotient rounds up to 1); the step corrects it, so ψ_r stays in [-π, π)."""
    from rotorlab.laws import QuaternionAttitudeFeedback

    Kx = np.zeros((3, 12))
    psi0 = float(np.nextafter(np.pi, 0.0))
    law = QuaternionAttitudeFeedback(Kx, 0.005, psi0=psi0)
    _, s = law.step(law.init(), np.r_[1.0, np.zeros(12)], np.array([0.0, 0.0, 0.0, 0.5]))
    assert -np.pi <= s[0] < np.pi
    ref = law.reference_trajectory(np.zeros((3, 4)))
    assert np.all(np.isfinite(ref))
