"""000's navigation fusion filter (section X): rotorlab.laws.NavigationFilter,
rotorlab.ident.navigation_noise.

Reference 000, slides "Kinematics in continuous / discrete time" and "Modelling noise":
x_nav = (r, v), y_nav = (r, a1, a2), A_d = [I hI; 0 I], B_d = [h²/2 I; h I],
C_d = C_nav = [I 0; 0 0; 0 0], D_d = D_nav = [0; I; I]. 000 writes y_nav ∈ R^12; its
C_nav has 3 + 6 rows and its v_k ∈ R^9, so y_nav ∈ R^9 (pinned below).
000 prints no value of h; the step is the EAGLE attitude loop's 0.005 s (200 Hz,
scenarios/data/eagle.toml).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import linalg, stats

from rotorlab.errors import DimensionError, InvalidNamesError, ParameterError
from rotorlab.ident import navigation_noise, navigation_truth
from rotorlab.laws import MedianFilter, NavigationFilter
from rotorlab.laws.navigation import (
    DEFAULT_BIASES,
    GROUPS,
    NAV_OUTPUTS,
    navigation_measurement,
    navigation_model,
    thrust_acceleration,
)
from rotorlab.linear import StateSpace, observability
from rotorlab.rotation import qconj, qrotate
from rotorlab.sim import (
    RK4,
    ConstantReference,
    eagle_accelerometer,
    eagle_attitude,
    eagle_camera,
    eagle_motor_speeds,
    eagle_sonar,
    simulate,
)

H = 0.005  # s: the EAGLE law period (000 prints no h)
CAMERA_EVERY, SONAR_EVERY = 4, 5  # 50 Hz camera, 40 Hz sonar on the 200 Hz IMU
ACCEL_BIAS = np.array([0.05, -0.04, 0.08])  # m/s², body frame (a calibration residual)


# ------------------------------------------------------------------ 000's matrices
def test_model_blocks_are_000s_discrete_matrices() -> None:
    sys = navigation_model(H)
    I3, Z = np.eye(3), np.zeros((3, 3))
    A_d = np.block([[I3, H * I3], [Z, I3]])  # 000 "Kinematics in discrete time"
    B_d = np.vstack([H**2 / 2 * I3, H * I3])
    C_nav = np.block([[I3, Z], [Z, Z], [Z, Z]])
    D_nav = np.vstack([Z, I3, I3])
    assert sys.dt == H
    assert sys.outputs == NAV_OUTPUTS and len(NAV_OUTPUTS) == 9  # 000 prints R^12: R^9
    np.testing.assert_allclose(sys.A[:6, :6], A_d, rtol=0, atol=1e-15)
    np.testing.assert_allclose(sys.A[:6, 6:9], B_d, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(sys.A[6:, 6:], np.eye(sys.nstates - 6))
    np.testing.assert_array_equal(sys.A[6:, :6], 0.0)
    np.testing.assert_array_equal(sys.C[:, :6], C_nav)
    np.testing.assert_array_equal(sys.C[:, 6:9], D_nav)
    # G_d: one identity column per biased channel
    Gd = sys.C[:, 9:]
    for j, b in enumerate(DEFAULT_BIASES):
        np.testing.assert_array_equal(Gd[:, j], np.eye(9)[NAV_OUTPUTS.index(b)])
    # independent: expm of the continuous augmented (r, v, a) generator
    F = np.zeros((9, 9))
    F[0:3, 3:6] = I3
    F[3:6, 6:9] = I3
    np.testing.assert_allclose(sys.A[:9, :9], linalg.expm(F * H), rtol=0, atol=1e-15)
    assert sys.ninputs == 0


def test_bias_choice_is_observable_and_the_unobservable_ones_are_reported() -> None:
    rep = observability(navigation_model(H))
    assert rep.full and rep.rank == 13
    # a bias on r has nothing to separate it from the position
    assert not observability(navigation_model(H, ["x"])).full
    # biases on a1_x and a2_x: observable through the camera, not without it
    both = navigation_model(H, ["a1_x", "a2_x"])
    assert observability(both).full
    keep = [i for i, n in enumerate(NAV_OUTPUTS) if n not in ("x", "y")]
    blind = StateSpace(both.A, both.B, both.C[keep], both.D[keep], H, states=both.states)
    assert not observability(blind).full


def test_bad_arguments_say_the_fix() -> None:
    R = np.diag([4e-4, 4e-4, 1e-4] + [1e-2] * 6)
    with pytest.raises(InvalidNamesError):
        navigation_model(H, ["a3_x"])
    with pytest.raises(InvalidNamesError):
        navigation_model(H, "a1_z")  # type: ignore[arg-type]
    coupled = R.copy()
    coupled[2, 3] = coupled[3, 2] = 1e-5
    with pytest.raises(ParameterError, match="couples"):
        NavigationFilter(H, coupled, 1e-4)
    with pytest.raises(ParameterError):
        NavigationFilter(H, R, 0.0)
    with pytest.raises(ParameterError):
        NavigationFilter(H, R, 1e-4, gate_probability=1.5)
    f = NavigationFilter(H, R, 1e-4)
    with pytest.raises(DimensionError):
        f.step(f.init(), np.zeros(8))


def test_thrust_acceleration_is_000s_a1() -> None:
    from rotorlab.models import EagleQuadcopter

    m = EagleQuadcopter()
    p = m.params
    kappa = navigation_truth(p)["thrust_gain"]
    # hover: all four at n_h and level: a1 = 0 (F = C_T rho D^4 sum n^2 = m g)
    a = thrust_acceleration([1, 0, 0, 0], np.full(4, m.hover_speed()), thrust_gain=kappa)
    np.testing.assert_allclose(a, 0.0, atol=1e-12)
    # a tilted thrust equals the model's own v' (eagle_derivatives) for the same state
    x = m.hover_state()
    x[6:10] = np.array([np.cos(0.2), np.sin(0.2) * 0.6, np.sin(0.2) * 0.8, 0.0])
    x[13:17] = [60.0, 62.0, 64.0, 66.0]
    a = thrust_acceleration(x[6:10], x[13:17], thrust_gain=kappa, g=p.g)
    np.testing.assert_allclose(a, m.f(x, np.zeros(4))[3:6], rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------ linear data
def _linear_data(
    f: NavigationFilter, K: int, rng: np.random.Generator, x0: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Truth and multirate measurements (NaN where absent) from the filter's own model."""
    sys = f.sys
    n = sys.nstates
    Lq = np.linalg.cholesky(f._GQG[6:, 6:])
    Lr = np.linalg.cholesky(f.Rv)
    X = np.empty((K, n))
    Y = np.empty((K, 9))
    x = x0.copy()
    for k in range(K):
        X[k] = x
        Y[k] = sys.C @ x + Lr @ rng.standard_normal(9)
        if k % CAMERA_EVERY:
            Y[k, 0:2] = np.nan
        if k % SONAR_EVERY:
            Y[k, 2] = np.nan
        x = sys.A @ x
        x[6:] += Lq @ rng.standard_normal(n - 6)
    return X, Y


def _rv() -> np.ndarray:
    R = np.zeros((9, 9))
    R[:2, :2] = 4e-4 * np.eye(2)
    R[2, 2] = 1e-4
    imu = np.diag([7e-3, 7e-3, 5e-3, 1.1e-2, 1.1e-2, 4e-3])
    imu[0, 3] = imu[3, 0] = imu[1, 4] = imu[4, 1] = 6.5e-3  # a common attitude error
    R[3:, 3:] = imu
    return R


def _reference_filter(f: NavigationFilter, Y: np.ndarray, prob: float | None) -> np.ndarray:
    """A plain NumPy Kalman recursion: per-group χ² gate, Joseph update, prediction."""
    A, C, R = f.sys.A, f.sys.C, f.Rv
    n = A.shape[0]
    Q = np.zeros((n, n))
    Q[6:9, 6:9] = np.diag(f.accel_variance)
    Q[9:, 9:] = np.diag(f.bias_variance)
    x, P = np.zeros(n), np.array(f.P0)
    out = np.empty((len(Y), n))
    for k, y in enumerate(Y):
        rows: list[int] = []
        for idx in GROUPS.values():
            ix = list(idx)
            if not np.all(np.isfinite(y[ix])):
                continue
            nu = y[ix] - C[ix] @ x
            S = C[ix] @ P @ C[ix].T + R[np.ix_(ix, ix)]
            if prob is None or nu @ np.linalg.inv(S) @ nu <= stats.chi2.ppf(prob, len(ix)):
                rows += ix
        if rows:
            Cr, Rr = C[rows], R[np.ix_(rows, rows)]
            Kg = P @ Cr.T @ np.linalg.inv(Cr @ P @ Cr.T + Rr)
            x = x + Kg @ (y[rows] - Cr @ x)
            IKC = np.eye(n) - Kg @ Cr
            P = IKC @ P @ IKC.T + Kg @ Rr @ Kg.T
        out[k] = x
        x, P = A @ x, A @ P @ A.T + Q
    return out


def _run(f: NavigationFilter, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray, list]:
    s = f.init()
    est = np.empty((len(Y), f.nstates))
    pred = np.empty((len(Y), f.nstates))
    states = []
    for k, y in enumerate(Y):
        est[k], s = f.step(s, y)
        pred[k] = f.estimate_of(s)
        states.append(s)
    return est, pred, states


def test_estimates_equal_a_plain_numpy_kalman_recursion() -> None:
    rng = np.random.default_rng(11)
    f = NavigationFilter(H, _rv(), 1e-4, bias_variance=1e-9, gate_probability=0.99)
    _, Y = _linear_data(f, 300, rng, np.zeros(f.nstates))
    Y[150, 2] = 5.0  # an outlier the gate must drop in both
    est, _, states = _run(f, Y)
    ref = _reference_filter(f, Y, 0.99)
    # the same arithmetic in another order: agreement to round-off of ~1e-12 on
    # estimates of order 1
    np.testing.assert_allclose(est, ref, rtol=0, atol=1e-9)
    assert states[150].rejected[1] - states[149].rejected[1] == 1
    # the current-form estimate alone equals the step's
    np.testing.assert_allclose(f.estimate(states[98], Y[99]), est[99], atol=1e-13)
    assert f.estimate_names[:9] == ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az")


def test_nees_and_nis_within_chi_square_bands() -> None:
    rng = np.random.default_rng(7)
    f = NavigationFilter(H, _rv(), 1e-4, bias_variance=1e-8, gate_probability=None)
    n, runs, K = f.nstates, 40, 120
    dof = np.array([len(i) for i in GROUPS.values()])
    nees = np.empty(runs)
    nis_sum, nis_dof = np.zeros(3), np.zeros(3)
    for j in range(runs):
        x0 = np.linalg.cholesky(f.P0) @ rng.standard_normal(n)  # the truth drawn from the prior
        X, Y = _linear_data(f, K, rng, x0)
        s = f.init()
        for k in range(K - 1):
            _, s = f.step(s, Y[k])
            got = np.isfinite(s.nis)
            nis_sum[got] += s.nis[got]
            nis_dof += dof * got
        e = X[K - 1] - f.estimate_of(s)  # x[K-1] - x̂[K-1|K-2]
        nees[j] = e @ np.linalg.solve(f.covariance(s), e)
    # NEES at the last step of independent runs: chi2(runs n); NIS summed over time
    # (white innovations of the optimal filter): chi2(total dof); two-sided 99.9 % bands
    total = nees.sum()
    assert stats.chi2.ppf(0.0005, runs * n) < total < stats.chi2.ppf(0.9995, runs * n), total
    lo = stats.chi2.ppf(0.0005, nis_dof)
    hi = stats.chi2.ppf(0.9995, nis_dof)
    assert np.all((lo < nis_sum) & (nis_sum < hi)), (nis_sum / nis_dof, lo / nis_dof)


def test_gate_rejects_normal_samples_at_the_documented_rate() -> None:
    rng = np.random.default_rng(3)
    p = 0.99
    f = NavigationFilter(H, _rv(), 1e-4, bias_variance=1e-8, gate_probability=p)
    x0 = np.linalg.cholesky(f.P0) @ rng.standard_normal(f.nstates)
    _, Y = _linear_data(f, 3000, rng, x0)
    s = f.init(x0)
    for y in Y:
        _, s = f.step(s, y)
    np.testing.assert_allclose(f.thresholds, stats.chi2.ppf(p, [2, 1, 6]))
    counts = f.counts(s)
    for g in GROUPS:
        c = counts[g]
        assert c["accepted"] + c["rejected"] == c["arrived"]
        # binomial(arrived, 1 - p): the count within its two-sided 99.9 % interval
        lo, hi = stats.binom.interval(0.999, c["arrived"], 1 - p)
        assert lo <= c["rejected"] <= hi, (g, c)
    assert counts["imu"]["arrived"] == 3000
    assert counts["camera"]["arrived"] == 750 and counts["sonar"]["arrived"] == 600
