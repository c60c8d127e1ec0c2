"""rotorlab.models.kernels: each rig's compiled right-hand side equals its NumPy ``f``.

Every rig writes its dynamics once (``<rig>_derivatives`` next to its ``f``); the NumPy
``f`` evaluates it on the columns of its arrays and :mod:`rotorlab.models.kernels`
compiles it for one state. Checked here, for the four rigs:

- the compiled ``<rig>_rhs`` (and the tuple form ``<rig>_derivatives`` the integrators
  use) equals ``f`` on random states, inputs and disturbances;
- the rewritten ``f`` equals the formula it replaced (an independent copy of the old
  code: for the EAGLE, the quaternion rotation and kinematics through
  :mod:`rotorlab.rotation` and the mixing as matrix products);
- a closed loop on the compiled backend equals the NumPy backend.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorlab.laws import StateFeedback
from rotorlab.models import EagleQuadcopter, Helicopter3DOF, Quadrotor6DOF, WheelPendulum
from rotorlab.models import kernels as mk
from rotorlab.rotation import qdot, qrotate
from rotorlab.sim import RK4, FullStateOutput, simulate
from rotorlab.sim.disturbances import ConstantDisturbance
from rotorlab.sim.kernels import KernelContext

N_SAMPLES = 300

# The compiled kernel evaluates the same expressions in the same order as NumPy (numba
# compiles without fast-math: no reassociation, no fused multiply-add), but libm's
# sin/cos (numba) and NumPy's vectorized sin/cos may differ by 1 ulp; the relative
# tolerance covers that, and the absolute part (relative to each derivative's size over
# the samples) the components where such a 1-ulp difference meets a cancellation.
RTOL_KERNEL = 1e-13
# The rewritten f against the old formula: identical expressions for the helicopter and
# the pendulum; for the EAGLE the same operations as qrotate/qdot, but the mixing sums
# were matrix products (BLAS may sum in another order): a few ulp.
RTOL_OLD = 1e-14
# Closed loops: the same per-step round-off (~1e-16 relative) grown over 100 law steps
# stays far below this (as in tests/test_sim_fast.py).
TOL_LOOP = 1e-12


def _quadrotor_samples(model, rng, n):
    x = rng.uniform(-1.0, 1.0, (n, 12))
    u = model.hover_input() + rng.uniform(-0.5, 0.5, (n, 4))
    d = rng.uniform(-0.2, 0.2, (n, 7))
    return x, u, d


def _helicopter_samples(model, rng, n):
    x = rng.uniform(-1.5, 1.5, (n, 6))
    u = rng.uniform(model.params.V_min, model.params.V_max, (n, 2))
    return x, u, np.zeros((n, 0))


def _pendulum_samples(model, rng, n):
    x = np.concatenate(
        [rng.uniform(-2.0 * math.pi, 2.0 * math.pi, (n, 2)), rng.uniform(-10.0, 10.0, (n, 2))],
        axis=1,
    )
    u = rng.uniform(-1.0, 1.0, (n, 1))
    d = rng.uniform(-0.05, 0.05, (n, 2))
    return x, u, d


def _eagle_samples(model, rng, n):
    q = rng.normal(size=(n, 4))
    q[: n // 2] /= np.linalg.norm(q[: n // 2], axis=1, keepdims=True)  # unit and not
    x = np.concatenate(
        [
            rng.uniform(-2.0, 2.0, (n, 6)),
            q,
            rng.uniform(-3.0, 3.0, (n, 3)),
            rng.uniform(0.0, model.params.k1, (n, 4)),
        ],
        axis=1,
    )
    u = rng.uniform(0.0, 1.0, (n, 4))
    d = np.concatenate([rng.uniform(-2.0, 2.0, (n, 3)), rng.uniform(-0.1, 0.1, (n, 3))], axis=1)
    return x, u, d


RIGS = {
    "quadrotor": (lambda: Quadrotor6DOF.preset("003"), _quadrotor_samples),
    "helicopter": (Helicopter3DOF, _helicopter_samples),
    "wheel_pendulum": (WheelPendulum, _pendulum_samples),
    "eagle": (EagleQuadcopter, _eagle_samples),
}


def _context(model) -> KernelContext:
    return KernelContext(
        n_runs=1,
        dt=0.01,
        u0=np.zeros((1, model.ninputs)),
        x0=np.zeros((1, model.nstates)),
        rng=None,
        model=model,
    )


def _f(model, x, u, d):
    return model.f(x, u, d if model.ndisturbances else None)


def _assert_near(got, ref, rtol: float) -> None:
    """``|got - ref| <= rtol |ref| + rtol * (size of the component over the samples)``."""
    got, ref = np.asarray(got), np.asarray(ref)
    assert got.shape == ref.shape and got.dtype == ref.dtype
    scale = np.max(np.abs(ref), axis=0)
    err = np.abs(got - ref)
    bad = err > rtol * (np.abs(ref) + scale)
    assert not np.any(bad), (
        f"{np.count_nonzero(bad)} entries differ, columns {np.unique(np.nonzero(bad)[-1])}, "
        f"largest error {err.max():.3g} (component sizes {scale})"
    )


# ---------------------------------------------------------------- compiled rhs == f
@pytest.mark.parametrize("rig", list(RIGS))
def test_compiled_rhs_equals_numpy_f(rig: str) -> None:
    make, samples = RIGS[rig]
    model = make()
    kernel = model.compiled_kernel(_context(model))
    assert kernel.functions["rhs"] == f"rotorlab.models.kernels:{rig}_rhs"
    assert kernel.functions["h"] == "rotorlab.models.kernels:select_outputs"
    rhs = getattr(mk, f"{rig}_rhs")
    derivatives = getattr(mk, f"{rig}_derivatives")
    assert f"{rig}_rhs" in mk.__all__ and f"{rig}_derivatives" in mk.__all__
    p = kernel.full_data()
    assert p[0] == model.kernel_params()
    np.testing.assert_array_equal(p[1], model.output_index())
    x, u, d = samples(model, np.random.default_rng(7), N_SAMPLES)
    ref = _f(model, x, u, d)
    out = np.empty_like(ref)
    tup = np.empty_like(ref)
    for i in range(N_SAMPLES):
        rhs(p, x[i], u[i], d[i], out[i])
        tup[i] = derivatives(tuple(x[i]), u[i], d[i], p[0])
    _assert_near(out, ref, RTOL_KERNEL)
    _assert_near(tup, ref, RTOL_KERNEL)
    # and one state at a time through NumPy (the 1-D path of f)
    for i in range(0, N_SAMPLES, 30):
        np.testing.assert_array_equal(_f(model, x[i], u[i], d[i]), ref[i])


@pytest.mark.parametrize("rig", ["quadrotor", "wheel_pendulum", "eagle"])
def test_omitted_disturbance_is_zero(rig: str) -> None:
    make, samples = RIGS[rig]
    model = make()
    x, u, d = samples(model, np.random.default_rng(8), 20)
    np.testing.assert_array_equal(model.f(x, u), model.f(x, u, np.zeros_like(d)))
    np.testing.assert_array_equal(model.f(x[0], u[0]), model.f(x[0], u[0], np.zeros_like(d[0])))


def test_helicopter_refuses_disturbances() -> None:
    from rotorlab.errors import DimensionError

    model = Helicopter3DOF()
    x, u = np.zeros(6), np.zeros(2)
    np.testing.assert_array_equal(model.f(x, u, np.zeros(0)), model.f(x, u))
    with pytest.raises(DimensionError):
        model.f(x, u, np.zeros(1))


def test_broadcasting_and_complex_inputs() -> None:
    rng = np.random.default_rng(9)
    for rig, (make, samples) in RIGS.items():
        model = make()
        x, u, d = samples(model, rng, 6)
        ref = _f(model, x, u, d)
        # one input for all states, leading dimensions kept
        got = _f(model, x.reshape(2, 3, -1), u[0], d.reshape(2, 3, -1))
        assert got.shape == (2, 3, model.nstates), rig
        np.testing.assert_array_equal(got.reshape(6, -1), _f(model, x, u[:1], d))
        # complex step: the imaginary part is the directional derivative (exact)
        h = 1e-30
        dx = rng.normal(size=x.shape)
        cs = _f(model, x + 1j * h * dx, u, d)
        assert np.iscomplexobj(cs), rig
        np.testing.assert_allclose(cs.real, ref, rtol=1e-15, atol=0, err_msg=rig)
        eps = 1e-6
        fd = (_f(model, x + eps * dx, u, d) - _f(model, x - eps * dx, u, d)) / (2 * eps)
        scale = np.max(np.abs(fd)) + 1.0
        np.testing.assert_allclose(cs.imag / h, fd, rtol=1e-5, atol=1e-6 * scale, err_msg=rig)


# ---------------------------------------------------------------- f == the old formula
def _old_helicopter_f(model, x, u):
    """Helicopter3DOF.f before it called helicopter_derivatives (001 eq. 9)."""
    prm = model.params
    pitch, p_dot, elev, e_dot, _lam, lam_dot = np.moveaxis(x, -1, 0)
    v_f, v_b = np.moveaxis(u, -1, 0)
    v_s = v_f + v_b
    v_d = v_f - v_b
    p_ddot = (prm.L1 / prm.J_p) * v_d
    e_ddot = (prm.L2 * np.cos(elev) + prm.L3 * v_s * np.cos(pitch)) / prm.J_e
    lam_ddot = (prm.L4 / prm.J_lambda) * v_s * np.cos(elev) * np.sin(pitch)
    parts = np.broadcast_arrays(p_dot, p_ddot, e_dot, e_ddot, lam_dot, lam_ddot)
    return np.stack(parts, axis=-1)


def _old_pendulum_f(model, x, u, d):
    """WheelPendulum.f before it called wheel_pendulum_derivatives (002 eq. 1.4)."""
    prm = model.params
    alpha, beta, a_dot, b_dot = np.moveaxis(x, -1, 0)
    torque = u[..., 0]
    m2dl2 = prm.m2 * prm.d * prm.L2
    s = np.sin(alpha - beta)
    c = np.cos(alpha - beta)
    h11 = prm.J1 + prm.m2 * prm.d**2
    h12 = m2dl2 * c
    h22 = prm.m2 * prm.L2**2
    r1 = (
        torque
        - prm.c1 * a_dot
        - m2dl2 * b_dot**2 * s
        - (prm.L1 * prm.m1 + prm.d * prm.m2) * prm.g * np.sin(alpha)
    )
    r2 = m2dl2 * a_dot**2 * s - prm.c2 * b_dot - prm.m2 * prm.g * prm.L2 * np.sin(beta)
    if d is not None:
        r1 = r1 + d[..., 0]
        r2 = r2 + d[..., 1]
    det = h11 * h22 - h12 * h12
    a_ddot = (h22 * r1 - h12 * r2) / det
    b_ddot = (h11 * r2 - h12 * r1) / det
    return np.stack(np.broadcast_arrays(a_dot, b_dot, a_ddot, b_ddot), axis=-1)


_ROLL = np.array([1.0, 1.0, -1.0, -1.0])
_PITCH = np.array([1.0, -1.0, 1.0, -1.0])
_YAW = np.array([-1.0, 1.0, 1.0, -1.0])


def _old_eagle_f(model, xs, us, ds):
    """EagleQuadcopter.f before it called eagle_derivatives: qrotate, qdot, mixing rows."""
    pp = model.params
    q = xs[..., 6:10]
    w = xs[..., 10:13]
    n = xs[..., 13:17]
    n2 = n * n
    thrust = (pp.C_T * pp.rho * pp.D**4) * n2
    n_dot = pp.k2 * (pp.k1 * us - n)
    yaw = (pp.C_P * pp.rho * pp.D**5 / (2.0 * np.pi)) * n2 + (
        2.0 * np.pi * (pp.I_prop + pp.I_motor)
    ) * n_dot
    arm = pp.L / math.sqrt(2.0)
    tx = arm * (thrust @ _ROLL)
    ty = arm * (thrust @ _PITCH)
    tz = yaw @ _YAW
    acc_body = np.zeros((*thrust.shape[:-1], 3), dtype=thrust.dtype)
    acc_body[..., 2] = thrust.sum(axis=-1) / pp.m
    acc = qrotate(q, acc_body)
    if ds is not None:
        acc = acc + ds[..., 0:3] / pp.m
        tx = tx + ds[..., 3]
        ty = ty + ds[..., 4]
        tz = tz + ds[..., 5]
    wx, wy, wz = w[..., 0], w[..., 1], w[..., 2]
    ixx, iyy, izz = pp.Ixx, pp.Iyy, pp.Izz
    out = np.empty((*xs.shape[:-1], 17), dtype=np.result_type(acc, n_dot, xs))
    out[..., 0:3] = xs[..., 3:6]
    out[..., 3:6] = acc
    out[..., 5] -= pp.g
    out[..., 6:10] = qdot(q, w)
    out[..., 10] = (tx + (iyy - izz) * wy * wz) / ixx
    out[..., 11] = (ty + (izz - ixx) * wz * wx) / iyy
    out[..., 12] = (tz + (ixx - iyy) * wx * wy) / izz
    out[..., 13:17] = n_dot
    return out


def _assert_close_to_old(new, old) -> None:
    # relative per component, with an absolute part relative to the component's size
    # over the samples for the mixing sums that cancel (T1 + T2 - T3 - T4 near 0)
    _assert_near(new, old, RTOL_OLD)


def test_helicopter_f_equals_old_formula() -> None:
    model = Helicopter3DOF()
    x, u, _ = _helicopter_samples(model, np.random.default_rng(11), N_SAMPLES)
    _assert_close_to_old(model.f(x, u), _old_helicopter_f(model, x, u))
    for i in range(0, N_SAMPLES, 50):
        _assert_close_to_old(model.f(x[i], u[i])[None], _old_helicopter_f(model, x[i], u[i])[None])


def test_pendulum_f_equals_old_formula() -> None:
    model = WheelPendulum()
    x, u, d = _pendulum_samples(model, np.random.default_rng(12), N_SAMPLES)
    _assert_close_to_old(model.f(x, u, d), _old_pendulum_f(model, x, u, d))
    _assert_close_to_old(model.f(x, u), _old_pendulum_f(model, x, u, None))


def test_eagle_f_equals_qrotate_qdot_formula() -> None:
    model = EagleQuadcopter()
    x, u, d = _eagle_samples(model, np.random.default_rng(13), N_SAMPLES)
    _assert_close_to_old(model.f(x, u, d), _old_eagle_f(model, x, u, d))
    _assert_close_to_old(model.f(x, u), _old_eagle_f(model, x, u, None))
    # single states (qrotate's and qmul's scalar paths)
    for i in range(0, N_SAMPLES, 25):
        new = model.f(x[i], u[i], d[i])[None]
        _assert_close_to_old(new, _old_eagle_f(model, x[i], u[i], d[i])[None])
    # at hover it is an equilibrium, exactly
    np.testing.assert_array_equal(model.f(model.hover_state(), model.hover_input())[:13], 0.0)


# ---------------------------------------------------------------- closed loop: fast == NumPy
def _assert_same(a, b) -> None:
    assert a.backend == "compiled" and b.backend == "numpy", (a.backend, a.backend_note)
    assert a.outcomes == b.outcomes and a.outcome == b.outcome and a.lengths == b.lengths
    assert a.events == b.events
    for name in ("x", "y", "y_true", "u_cmd", "u", "r", "d"):
        np.testing.assert_allclose(
            getattr(a, name), getattr(b, name), rtol=TOL_LOOP, atol=TOL_LOOP, err_msg=name
        )


def _loop_cases():
    quad = Quadrotor6DOF.preset("003")
    x_quad = (
        quad.hover_state() + np.r_[0.1, -0.1, 0.2, 0.0, 0.0, 0.0, 0.05, -0.04, 0.1, 0.1, 0.0, 0.0]
    )
    k_quad = np.zeros((4, 12))
    k_quad[0, 2], k_quad[0, 5] = 2.0, 1.5  # a little altitude hold
    heli = Helicopter3DOF()
    v_trim = 0.5 * heli.params.V_s_trim
    pend = WheelPendulum()
    eagle = EagleQuadcopter()
    x_eagle = eagle.hover_state()
    x_eagle[6:10] = (math.cos(0.05), math.sin(0.05), 0.0, 0.0)  # rolled 0.1 rad
    x_eagle[10:13] = (0.1, -0.2, 0.05)
    x_eagle[13:17] += (1.0, -1.0, 0.5, 0.0)
    return {
        "quadrotor": dict(
            model=FullStateOutput(quad),
            law=StateFeedback(k_quad, x_eq=quad.hover_state(), u_eq=quad.hover_input()),
            x0=x_quad,
            disturbances=ConstantDisturbance(("A_x", "m_payload", "tau_dz"), (0.1, 0.05, 1e-3)),
        ),
        # outputs (p, e, lam): a gain of width 3 on the unwrapped model
        "helicopter": dict(
            model=heli,
            law=StateFeedback([[0.5, 0.1, 0.0], [-0.5, 0.1, 0.0]], u_eq=(v_trim, v_trim)),
            x0=np.array([0.1, 0.0, -0.1, 0.2, 0.3, 0.0]),
            disturbances=(),
        ),
        # outputs (alpha, beta): width 2
        "wheel_pendulum": dict(
            model=pend,
            law=StateFeedback([[0.05, 0.0]]),
            x0=np.array([0.5, -0.3, 0.0, 1.0]),
            disturbances=ConstantDisturbance(("tau_beta",), 1e-3),
        ),
        # outputs (x, y, z, q0..q3, wx, wy, wz): width 10, hover voltages as u_eq
        "eagle": dict(
            model=eagle,
            law=StateFeedback(np.zeros((4, 10)), u_eq=eagle.hover_input()),
            x0=x_eagle,
            disturbances=ConstantDisturbance(("F_x", "tau_z"), (0.2, 0.01)),
        ),
    }


@pytest.mark.parametrize("rig", list(RIGS))
def test_closed_loop_compiled_equals_numpy(rig: str) -> None:
    case = _loop_cases()[rig]
    opts = dict(t_final=1.0, dt_law=0.01, integrator=RK4(dt=0.001), **case)
    fast = simulate(fast=True, **opts)
    slow = simulate(fast=False, **opts)
    _assert_same(fast, slow)
    assert fast.outcome.status == slow.outcome.status
    # the plant did move (the comparison is not of constants): most states changed
    moved = np.ptp(slow.x, axis=0) > 1e-4
    assert np.count_nonzero(moved) >= slow.x.shape[1] // 2, np.ptp(slow.x, axis=0)
