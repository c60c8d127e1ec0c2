"""Generated C of the ExtendedKalmanFilter and UnscentedKalmanFilter (issue 12).

Setting: the 004 quadrotor (Quadrotor6DOF.preset("004")) with 004's sensors (x, y, z,
phi, theta, psi; variances of quad_course.toml [kalman], 004 sect. 2.3.1), RK4 over one
50 Hz law period. The C is compared with the Python law step by step through
CompiledLaw, stand-alone and inside an OutputFeedback with a hover LQR, and through the
generated test program. The EKF's C uses the analytic Jacobian of f derived with sympy
(rotorlab.codegen.models.quadrotor_f_symbolic), checked here against Quadrotor6DOF.f and
against the complex-step Jacobian of rotorlab.modeling.linearize that the Python EKF uses.
"""

from __future__ import annotations

import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import rotorlab
from rotorlab.codegen import CompiledLaw, build, generate_c, generate_sources, record, run
from rotorlab.codegen.models import quadrotor_f_symbolic, quadrotor_parameter_values
from rotorlab.design import lqr
from rotorlab.errors import DomainError, InvalidOptionError
from rotorlab.laws import KalmanState, OutputFeedback, StateFeedback
from rotorlab.laws.ekf import ExtendedKalmanFilter
from rotorlab.laws.ukf import UnscentedKalmanFilter
from rotorlab.linear import discretize
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF, WheelPendulum

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

_COURSE = Path(rotorlab.__file__).parent / "scenarios" / "data" / "quad_course.toml"
KALMAN_004 = tomllib.loads(_COURSE.read_text())["kalman"]
MODEL = Quadrotor6DOF.preset("004")
OUTPUTS = ("x", "y", "z", "phi", "theta", "psi")
DT = 0.02  # quad_course.toml dt_s: the 50 Hz law period
N = 12
RV = np.diag([KALMAN_004["sigma2_pos"]] * 3 + [KALMAN_004["sigma2_ang"]] * 3)
QW = KALMAN_004["sigma2_state"] * np.eye(N)
X_HOVER = MODEL.hover_state((0.5, -0.3, 1.0), yaw=0.2)
U_HOVER = MODEL.hover_input()
STEPS = 300
FILTERS = {"ekf": ExtendedKalmanFilter, "ukf": UnscentedKalmanFilter}
# C vs Python, relative to |value| + the largest |value| of the channel (the harness's
# measure): the two implementations differ by libm's sin/cos, the summation order of
# BLAS products and LU (NumPy) vs Cholesky (C) solves, all at round-off. Measured over
# 300 steps: EKF <= 2e-15, UKF <= 9e-14, the size of the Python law's own response to a
# one-ulp change of y (harness.roundoff_sensitivity: 6e-15 and 1e-13); the filters are
# contractive, so it does not accumulate
RTOL = 1e-12


def make_filter(kind: str, **kw):
    P0 = np.diag([1e-2] * 3 + [1e-2] * 3 + [1e-3] * 3 + [1e-2] * 3)
    x0 = X_HOVER + np.array([0.05, -0.04, 0.03, 0, 0, 0, 0.01, -0.02, 0.01, 0, 0, 0])
    return FILTERS[kind](MODEL, DT, QW, RV, x0, P0, outputs=OUTPUTS, **kw)


def hover_lqr() -> StateFeedback:
    sys = discretize(linearize(MODEL, operating_point(MODEL, X_HOVER, U_HOVER)), DT)
    K = lqr(sys, np.diag([10.0] * 3 + [1.0] * 9), np.diag([1.0, 10.0, 10.0, 10.0])).K
    Nx = np.zeros((N, 3))
    Nx[0:3, 0:3] = np.eye(3)  # position references
    return StateFeedback(K, x_eq=X_HOVER, u_eq=U_HOVER, Nx=Nx)


def measurements(rng: np.random.Generator, steps: int) -> np.ndarray:
    """004-like measurements of a slowly wandering hover (position, angles + noise)."""
    drift = np.cumsum(rng.standard_normal((steps, 6)), axis=0) * np.array([2e-3] * 3 + [5e-4] * 3)
    noise = rng.standard_normal((steps, 6)) * np.sqrt(np.diag(RV))
    return MODEL.h(X_HOVER, U_HOVER) + drift + noise


def commands(rng: np.random.Generator, steps: int) -> np.ndarray:
    """Applied commands near hover (the stand-alone estimator's r)."""
    return U_HOVER + rng.standard_normal((steps, 4)) * np.array([0.2, 2e-3, 2e-3, 1e-3])


def relative(c: np.ndarray, py: np.ndarray) -> float:
    scale = np.max(np.abs(py), axis=0)
    return float(np.max(np.abs(c - py) / (np.abs(py) + scale)))


def compare(law, Y: np.ndarray, R: np.ndarray, tmp_path: Path) -> float:
    """Step the Python law and its CompiledLaw side by side; the largest relative gap of
    outputs and held estimates."""
    cl = CompiledLaw(law, "kf", build_dir=tmp_path)
    s, c = law.init(), cl.init()
    up, uc, ep, ec = [], [], [], []
    for k in range(Y.shape[0]):
        u, s = law.step(s, Y[k], R[k])
        v, c = cl.step(c, Y[k], R[k])
        assert cl.fault(c) == 0, k
        up.append(np.ravel(u))
        uc.append(v)
        ep.append(np.ravel(law.estimate_of(s))[:N])
        ec.append(cl.estimate_of(c))
    return max(relative(np.array(uc), np.array(up)), relative(np.array(ec), np.array(ep)))


# ---------------------------------------------------------------- the symbolic model
def test_symbolic_f_and_jacobian_equal_the_model_and_complex_step():
    f, x, u = quadrotor_f_symbolic()
    vals = quadrotor_parameter_values(MODEL.params)
    syms = sorted(f.free_symbols - set(x) - set(u), key=lambda s: s.name)
    assert {s.name for s in syms} == set(vals)
    args = (list(x), list(u), syms)
    fn = sp.lambdify(args, f, "numpy")
    jn = sp.lambdify(args, f.jacobian(x), "numpy")
    pv = [vals[s.name] for s in syms]
    rng = np.random.default_rng(4)
    for _ in range(50):
        xs = rng.uniform(-1.0, 1.0, N) * np.array([5, 5, 5, 3, 3, 3, 1, 1.2, 3, 4, 4, 4])
        us = U_HOVER + rng.uniform(-1.0, 1.0, 4) * np.array([5.0, 0.2, 0.2, 0.1])
        fx = MODEL.f(xs, us)
        # same expressions, same order: equal to a few ulps of the largest entry
        assert np.max(np.abs(np.ravel(fn(xs, us, pv)) - fx)) <= 1e-13 * np.max(np.abs(fx))
        A = linearize(MODEL, operating_point(MODEL, xs, us)).A  # complex step (exact)
        J = np.array(jn(xs, us, pv), dtype=float)
        assert np.max(np.abs(J - A)) <= 1e-13 * np.max(np.abs(A))


# ---------------------------------------------------------------- C vs Python
@pytest.mark.parametrize("kind", sorted(FILTERS))
@pytest.mark.parametrize("form", ["current", "predictor"])
def test_standalone_filter_matches_python(kind, form, tmp_path):
    rng = np.random.default_rng(11)
    law = make_filter(kind, form=form)
    gap = compare(law, measurements(rng, STEPS), commands(rng, STEPS), tmp_path)
    assert gap <= RTOL, gap


@pytest.mark.parametrize("kind", sorted(FILTERS))
def test_filter_inside_output_feedback_matches_python(kind, tmp_path):
    rng = np.random.default_rng(12)
    lo, hi = MODEL.input_bounds
    law = OutputFeedback(hover_lqr(), make_filter(kind), u_min=lo, u_max=hi)
    R = X_HOVER[0:3] + 0.05 * rng.standard_normal((STEPS, 3))
    gap = compare(law, measurements(rng, STEPS), R, tmp_path)
    assert gap <= RTOL, gap


@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("kind", sorted(FILTERS))
def test_generated_test_program_passes(kind, scalar, tmp_path):
    rng = np.random.default_rng(13)
    law = OutputFeedback(hover_lqr(), make_filter(kind))
    T = 200
    Y = measurements(rng, T)
    Y[[40, 90], [1, 4]] = [np.nan, np.inf]  # held outputs, fault 1
    R = X_HOVER[0:3] + 0.05 * rng.standard_normal((T, 3))
    rec = record(law, Y, R)
    assert rec.fault.tolist().count(1) == 2
    # float: the harness's 1e-5 relative tolerance (single-precision round-off)
    gen = generate_c(law, f"of_{kind}", scalar=scalar, out_dir=tmp_path, recording=rec)
    res = run(build(gen))
    assert (res.passed, res.failed, res.returncode) == (T, 0, 0), res.output


# ---------------------------------------------------------------- faults and errors
@pytest.mark.parametrize("kind", sorted(FILTERS))
def test_covariance_not_positive_definite_is_fault_2(kind, tmp_path):
    """A state whose covariance lost definiteness: the C holds the last output with fault
    2 and leaves the state unchanged (no NaN). The Python UKF raises DomainError there
    (its Cholesky factorization fails); the Python EKF has no such check (NumPy's LU
    solve accepts an indefinite S), so only the C side is pinned for it."""
    law = make_filter(kind)
    rng = np.random.default_rng(14)
    Y, R = measurements(rng, 3), commands(rng, 3)
    cl = CompiledLaw(law, f"bad_{kind}", build_dir=tmp_path)
    c = cl.init()
    # layout of the generated state: e_x (12 scalars), then e_P (144), as emitted
    off = 8 * N
    P_c = np.frombuffer(c.raw, dtype=np.float64, count=N * N, offset=off).reshape(N, N)
    assert np.array_equal(P_c, law.init().P)
    v, c = cl.step(c, Y[0], R[0])
    assert cl.fault(c) == 0
    bad = np.diag(np.r_[-1.0, np.ones(N - 1)]) * 1e-2  # x variance < 0: S has no factor
    raw = bytearray(c.raw)
    raw[off : off + 8 * N * N] = bad.tobytes()
    c.raw = bytes(raw)
    x_before = cl.estimate_of(c)
    v2, c2 = cl.step(c, Y[1], R[1])
    assert cl.fault(c2) == 2
    assert np.array_equal(v2, v)  # the last valid output is held
    assert np.array_equal(cl.estimate_of(c2), x_before)
    assert c2.raw[off : off + 8 * N * N] == bad.tobytes()  # state unchanged
    if kind == "ukf":
        with pytest.raises(DomainError, match="not positive definite"):
            law.step(KalmanState(x_before, bad), Y[1], R[1])


def test_model_without_c_emitter_names_the_registered_models(tmp_path):
    m = WheelPendulum()
    law = UnscentedKalmanFilter(m, 0.01, 1e-6 * np.eye(4), 1e-4 * np.eye(2), np.zeros(4), np.eye(4))
    with pytest.raises(InvalidOptionError, match=r"registered models: .*Quadrotor6DOF"):
        generate_sources(law, "ukf", out_dir=tmp_path)


def test_central_difference_ekf_is_refused(tmp_path):
    law = make_filter("ekf", linearization="central")
    with pytest.raises(InvalidOptionError, match="complex-step"):
        generate_sources(law, "ekf", out_dir=tmp_path)
