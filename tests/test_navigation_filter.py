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
from rotorlab.laws import Estimator, MedianFilter, NavigationFilter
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
    with pytest.raises(DimensionError):
        NavigationFilter(H, R, 1e-4, bias_variance=[1e-9, 1e-9])  # 4 biases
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


def test_navigation_measurement_frames_and_tilt() -> None:
    from rotorlab.rotation import from_euler

    g, kappa = 9.81, 2e-3
    q = from_euler(*np.radians([20.0, -15.0, 30.0]))  # roll, pitch, yaw
    n = np.full(4, 40.0)
    a_true = np.array([0.3, -0.2, 0.1])  # m/s², world frame
    f_body = qrotate(qconj(q), a_true + np.array([0.0, 0.0, g]))  # what the accelerometer reads
    z = 1.0
    cos_sigma = np.cos(np.radians(20.0)) * np.cos(np.radians(15.0))  # 000: cos θ cos φ
    y = navigation_measurement(q, n, f_body, [0.4, -0.1], z / cos_sigma, thrust_gain=kappa, g=g)
    np.testing.assert_allclose(y[:3], [0.4, -0.1, z], atol=1e-12)  # the sonar tilt-corrected
    np.testing.assert_allclose(y[6:], a_true, atol=1e-12)  # a2 back in the world frame
    np.testing.assert_allclose(y[3:6], kappa * 4 * 40.0**2 * qrotate(q, [0, 0, 1.0]) - [0, 0, g])
    # channels that did not arrive stay NaN (the filter skips their groups)
    y = navigation_measurement(q, n, f_body, [np.nan, np.nan], np.nan, thrust_gain=kappa)
    assert np.all(np.isnan(y[:3])) and np.all(np.isfinite(y[3:]))


# ------------------------------------------------------------------ linear data
def _linear_data(
    f: NavigationFilter, K: int, rng: np.random.Generator, x0: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Truth and multirate measurements (NaN where absent) from the filter's own model."""
    sys = f.sys
    n = sys.nstates
    Lq = np.diag(np.sqrt(np.concatenate([f.accel_variance, f.bias_variance])))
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
    assert isinstance(f, Estimator) and f.ninputs == 0 and f.noutputs == 9
    # predictor form: the same recursion, the estimate is x̂[k|k-1]
    fp = NavigationFilter(H, _rv(), 1e-4, 1e-9, gate_probability=0.99, form="predictor")
    _, pred, _ = _run(f, Y[:50])
    est_p, _, _ = _run(fp, Y[:50])
    np.testing.assert_allclose(est_p[1:], pred[:-1], atol=1e-13)


def test_nees_and_nis_within_chi_square_bands() -> None:
    rng = np.random.default_rng(7)
    f = NavigationFilter(H, _rv(), 1e-4, bias_variance=1e-8, gate_probability=None)
    n, runs, K = f.nstates, 30, 100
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
    _, Y = _linear_data(f, 2000, rng, x0)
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
    assert counts["imu"]["arrived"] == 2000
    assert counts["camera"]["arrived"] == 500 and counts["sonar"]["arrived"] == 400


# ------------------------------------------------------------------ a simulated EAGLE hover
def _sensor_log(model, res, rng, *, sonar_outliers: float) -> dict[str, np.ndarray]:  # type: ignore[no-untyped-def]
    """000's sensors on a recorded flight, each at its own rate (NaN between samples and
    for a dropped camera frame): IMU quaternion, accelerometer (specific force, body
    frame, biased), rotor speeds at 200 Hz, camera at 50 Hz, sonar slant range at 40 Hz."""
    x, u, d, t = (np.asarray(a) for a in (res.x, res.u, res.d, res.t))
    g = model.params.g
    q = x[:, 6:10]
    vdot = model.f(x, u, d)[:, 3:6]
    cos_sigma = q[:, 0] ** 2 - q[:, 1] ** 2 - q[:, 2] ** 2 + q[:, 3] ** 2
    truth = {
        "q": q,
        "f": qrotate(qconj(q), vdot + np.array([0.0, 0.0, g])),
        "n": x[:, 13:17],
        "cam": x[:, 0:2],
        "sonar": (x[:, 2] / cos_sigma)[:, None],  # the slant range of the tilted beam
    }
    sensors = {
        "q": (eagle_attitude(), 1),
        "f": (eagle_accelerometer(bias=ACCEL_BIAS), 1),
        "n": (eagle_motor_speeds(), 1),
        "cam": (eagle_camera(), CAMERA_EVERY),
        "sonar": (eagle_sonar(outlier_probability=sonar_outliers), SONAR_EVERY),
    }
    out = {}
    for name, (sensor, every) in sensors.items():
        st = sensor.init(rng, ())
        col = np.full((len(t), len(sensor.outputs)), np.nan)
        for k in range(0, len(t), every):
            col[k], st = sensor.measure(st, t[k], truth[name][k])
            if np.any(st.dropped):
                col[k] = np.nan
        out[name] = col
    out["t"] = t
    out["a_true"] = vdot
    out["x_true"] = x
    return out


@pytest.fixture(scope="module")
def hover() -> dict:  # type: ignore[type-arg]
    """6 s of EAGLE hover at 1 m: the eagle-attitude LQI loop (its IMU noise jitters the
    attitude, hence the acceleration), throttle at the hover signal."""
    from rotorlab.scenarios import eagle

    S = eagle.setup()
    res = simulate(
        S.model,
        S.law("lqi"),
        x0=S.model.hover_state((0.0, 0.0, 1.0)),
        t_final=6.0,
        dt_law=S.dt,
        integrator=RK4(dt=S.dt),
        u0=S.model.hover_input(),
        sensors=S.sensors(),
        reference=ConstantReference([0.0, 0.0, 0.0, S.hover_signal]),
        rng=np.random.default_rng(1),
        fast=False,
    )
    assert res.outcome.ok and S.dt == H
    log = _sensor_log(S.model, res, np.random.default_rng(5), sonar_outliers=0.02)
    kappa = navigation_truth(S.model.params)["thrust_gain"]
    med = MedianFilter(5)
    ms = med.init()
    filtered = log["sonar"][:, 0].copy()
    for k in np.flatnonzero(np.isfinite(filtered)):
        o, ms = med.step(ms, filtered[k : k + 1], np.zeros(0))
        filtered[k] = o[0]

    def ynav(sonar: np.ndarray) -> np.ndarray:
        return navigation_measurement(
            log["q"], log["n"], log["f"], log["cam"], sonar, thrust_gain=kappa
        )

    return {
        "model": S.model,
        "res": res,
        "log": log,
        "raw": ynav(log["sonar"][:, 0]),
        "median": ynav(filtered),
        "kappa": kappa,
    }


def test_covariances_from_the_hover_log_match_the_sensors(hover) -> None:  # type: ignore[no-untyped-def]
    noise = navigation_noise(hover["log"]["t"], hover["raw"])
    R = noise.Rv
    g = hover["model"].params.g
    n_h = hover["model"].hover_speed()

    def first(v: object) -> float:
        return float(np.asarray(v).reshape(-1)[0])

    sq = first(eagle_attitude().noise_variance)  # per quaternion component
    sa = first(eagle_accelerometer().noise_variance)
    qa = first(eagle_accelerometer().quantization)
    sn = first(eagle_motor_speeds().noise_variance)
    # the sensors' true variances (sim/sensors.py presets), propagated to y_nav:
    # the quaternion noise tilts the thrust axis and the accelerometer alike by 2 δq
    # (small angle): (2 g)² σq² on a1 and a2 horizontally, the same as their covariance;
    # a1_z from the rotor speeds: (∂a/∂n_i)² σn² per motor with ∂a/∂n_i = g / (2 n_h)
    tilt = (2 * g) ** 2 * sq
    a1z = 4 * (g / (2 * n_h)) ** 2 * sn
    true_imu = np.diag([tilt, tilt, a1z, tilt + sa, tilt + sa, sa + qa**2 / 12])
    true_imu[0, 3] = true_imu[3, 0] = true_imu[1, 4] = true_imu[4, 1] = tilt
    # ~285 camera frames, ~240 sonar echoes, 1200 IMU samples: a variance from N samples
    # has a relative standard error of about sqrt(2/N) (8 %, 9 %, 4 %); 25 % and 15 %
    # are three of them
    np.testing.assert_allclose(np.diag(R)[:2], first(eagle_camera().noise_variance), rtol=0.25)
    son = first(eagle_sonar().noise_variance) + first(eagle_sonar().quantization) ** 2 / 12
    np.testing.assert_allclose(R[2, 2], son, rtol=0.25)
    imu = R[3:, 3:]
    np.testing.assert_allclose(np.diag(imu), np.diag(true_imu), rtol=0.15)
    np.testing.assert_allclose([imu[0, 3], imu[1, 4]], tilt, rtol=0.15)
    # the ALS imu block agrees with the rest-log difference method
    np.testing.assert_allclose(imu, noise.imu_rest, atol=0.1 * np.max(true_imu))
    # the hovering vehicle's acceleration barely moves: a small random walk per step
    # (its true increments have an RMS near 1e-3 m/s² per step horizontally)
    assert np.all(noise.accel_variance > 0) and np.all(noise.accel_variance < 1e-4)
    assert noise.samples["imu"] == 1201


def test_filter_from_the_log_tracks_the_hover_and_learns_the_bias(hover) -> None:  # type: ignore[no-untyped-def]
    log = hover["log"]
    noise = navigation_noise(log["t"], hover["raw"])
    f = NavigationFilter(H, noise.Rv, noise.accel_variance, bias_variance=1e-9)
    x_true = log["x_true"]
    s = f.init(np.r_[hover["median"][0, :3], np.zeros(f.nstates - 3)])
    est = np.empty((len(x_true), f.nstates))
    for k, y in enumerate(hover["median"]):
        est[k], s = f.step(s, y)
    after = log["t"] >= 3.0  # once the biases have settled
    err = est[after, :6] - x_true[after, :6]
    rms = np.sqrt(np.mean(err**2, axis=0))
    assert np.all(rms[:3] < 0.01), rms  # m: a third of the camera's σ and of the sonar's 1 cm
    assert np.all(rms[3:] < 0.03), rms  # m/s
    # the accelerometer bias (body frame; level hover: the same in the world frame)
    np.testing.assert_allclose(est[-1, 10:13], ACCEL_BIAS, atol=0.02)
    # the thrust model is exact here: no a1_z bias
    assert abs(est[-1, 9]) < 0.02
    c = f.counts(s)
    assert c["imu"]["arrived"] == len(x_true)
    assert c["sonar"]["rejected"] <= 2 and c["camera"]["rejected"] <= 2
    # a thrust gain 5 % high (C_T, K_v, a full battery): a1_z reads 5 % of the thrust
    # acceleration (~g) too much; the filter learns it as d_a1_z and the altitude holds
    y = hover["median"].copy()
    y[:, 3:6] = thrust_acceleration(log["q"], log["n"], thrust_gain=1.05 * hover["kappa"])
    s = f.init(np.r_[y[0, :3], np.zeros(f.nstates - 3)])
    for k, yk in enumerate(y):
        est[k], s = f.step(s, yk)
    thrust = hover["kappa"] * np.sum(x_true[-1, 13:17] ** 2)  # m/s², ≈ g at hover
    np.testing.assert_allclose(est[-1, 9], 0.05 * thrust, rtol=0.1)
    np.testing.assert_allclose(est[-1, 10:13], ACCEL_BIAS, atol=0.02)
    assert np.sqrt(np.mean((est[after, 2] - x_true[after, 2]) ** 2)) < 0.01


def test_an_outlier_that_passes_the_median_is_rejected_and_counted(hover) -> None:  # type: ignore[no-untyped-def]
    log = hover["log"]
    noise = navigation_noise(log["t"], hover["raw"])
    raw = log["sonar"][:, 0].copy()
    echoes = np.flatnonzero(np.isfinite(raw))
    burst = echoes[400 // SONAR_EVERY : 400 // SONAR_EVERY + 3]  # three 5 m echoes in a row
    raw[burst] = 5.0
    med = MedianFilter(5)
    ms = med.init()
    filtered = raw.copy()
    for k in echoes:
        o, ms = med.step(ms, raw[k : k + 1], np.zeros(0))
        filtered[k] = o[0]
    passed = [k for k in echoes if filtered[k] > 4.0]
    assert len(passed) >= 1  # the median of 5 lets a burst of 3 through
    y = navigation_measurement(
        log["q"], log["n"], log["f"], log["cam"], filtered, thrust_gain=hover["kappa"]
    )
    z_true = log["x_true"][:, 2]
    results = {}
    for label, prob in (("gate", 0.999), ("none", None)):
        f = NavigationFilter(H, noise.Rv, noise.accel_variance, 1e-9, gate_probability=prob)
        s = f.init(np.r_[y[0, :3], np.zeros(f.nstates - 3)])
        zs = np.empty(len(y))
        rejected_at = []
        for k in range(len(y)):
            before = s.rejected[1]
            xk, s = f.step(s, y[k])
            zs[k] = xk[2]
            if s.rejected[1] > before:
                rejected_at.append(k)
        results[label] = (zs, rejected_at, f.counts(s))
    zs, rejected_at, counts = results["gate"]
    assert set(passed) <= set(rejected_at)
    assert counts["sonar"]["rejected"] >= len(passed)
    window = slice(passed[0], passed[-1] + 40)
    assert np.max(np.abs(zs[window] - z_true[window])) < 0.03  # m: the 3 cm
    # without the gate the 5 m reading (4 m off) drags the altitude estimate
    zn, _, cn = results["none"]
    assert cn["sonar"]["rejected"] == 0
    assert np.max(np.abs(zn[window] - z_true[window])) > 0.1


def _median(sonar: np.ndarray) -> np.ndarray:
    """000's m = 5 moving median applied at the sonar's own samples (NaN elsewhere)."""
    med = MedianFilter(5)
    ms = med.init()
    out = sonar.copy()
    for k in np.flatnonzero(np.isfinite(sonar)):
        o, ms = med.step(ms, sonar[k : k + 1], np.zeros(0))
        out[k] = o[0]
    return out


def altitude_errors(hover, seed: int) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """Altitude-estimate RMS error (m, t >= 1 s) with 5 % sonar outliers (0 m or 5 m):
    raw readings, median-filtered, median + gate (and raw + gate), on one hover."""
    log = _sensor_log(
        hover["model"], hover["res"], np.random.default_rng(seed), sonar_outliers=0.05
    )
    noise = navigation_noise(hover["log"]["t"], hover["raw"])  # the clean-log covariances
    z_true = log["x_true"][:, 2]
    after = log["t"] >= 1.0
    out = {}
    for label, sonar, prob in (
        ("raw", log["sonar"][:, 0], None),
        ("raw_gate", log["sonar"][:, 0], 0.999),
        ("median", _median(log["sonar"][:, 0]), None),
        ("median_gate", _median(log["sonar"][:, 0]), 0.999),
    ):
        y = navigation_measurement(
            log["q"], log["n"], log["f"], log["cam"], sonar, thrust_gain=hover["kappa"]
        )
        f = NavigationFilter(H, noise.Rv, noise.accel_variance, 1e-9, gate_probability=prob)
        s = f.init(np.r_[log["cam"][0], 1.0, np.zeros(f.nstates - 3)])
        z = np.empty(len(y))
        for k in range(len(y)):
            xk, s = f.step(s, y[k])
            z[k] = xk[2]
        out[label] = float(np.sqrt(np.mean((z[after] - z_true[after]) ** 2)))
        out[label + "_rejected"] = f.counts(s)["sonar"]["rejected"]
    return out


def test_five_percent_sonar_outliers_raw_median_gate(hover) -> None:  # type: ignore[no-untyped-def]
    e = altitude_errors(hover, 21)
    # the goal is 3 cm altitude RMS in hover with median + gate (on the flown
    # altitude; here the estimate of it, with the vehicle flown by the attitude loop)
    assert e["median_gate"] < 0.03, e
    assert e["raw"] > 5 * e["median_gate"], e  # a 4 m outlier every 0.5 s wrecks the raw
    assert e["raw_gate"] < 0.03, e  # the gate alone already catches isolated outliers
    assert e["median_gate"] <= e["median"] + 1e-4, e
