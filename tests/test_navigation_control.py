"""Issue 15: 000's navigation controller (section X) and its LQI design.

The gains are checked against python-control's ``dlqr`` on the same augmented axis model,
the law's own linear response against those gains, the signs against the EAGLE's body
frame (x forward, y left, z up), the trim against 000's printed hover speed, and the
bumpless transfer (no jump in the command when an axis becomes held).
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.signal import cont2discrete

from rotorlab.design import AxisWeights, axis_model, navigation_lqi
from rotorlab.errors import DimensionError, InvalidOptionError, ParameterError
from rotorlab.laws import NavigationController
from rotorlab.models import EagleQuadcopter, EagleWithIMU
from rotorlab.scenarios.eagle_hover import hover_trim

DT = 0.005
H = AxisWeights(4.0, 2.0, 0.0, 1.0, 1.0)
V = AxisWeights(4.0, 1.0, 0.0, 2.0, 400.0)


@pytest.fixture(scope="module")
def design():
    b, tau = EagleQuadcopter().throttle_response()
    return navigation_lqi(
        DT, horizontal=H, vertical=V, attitude_lag=0.03, throttle_gain=b, throttle_lag=tau
    )


@pytest.fixture(scope="module")
def ctl(design):
    return NavigationController(design, EagleQuadcopter().hover_voltage())


def _augmented(sys):
    """[x; z] with z+ = z + r - p (rotorlab.design.lqi's integrator), input u only."""
    A = np.block([[sys.A, np.zeros((3, 1))], [-sys.C, np.eye(1)]])
    B = np.vstack([sys.B, np.zeros((1, 1))])
    return A, B


@pytest.mark.parametrize("axis", ["horizontal", "vertical"])
def test_gains_equal_python_control_dlqr_on_the_augmented_axis_model(design, axis):
    d = getattr(design, axis)
    sys = getattr(design, f"{axis}_model")
    w = H if axis == "horizontal" else V
    A, B = _augmented(sys)
    Q = np.diag([w.position, w.velocity, w.acceleration, w.integral * DT**2])
    K, _, poles = control.dlqr(A, B, Q, np.array([[w.input]]))
    # two Riccati solvers on a well-conditioned 4-state problem: 1e-8 relative
    np.testing.assert_allclose(np.hstack([d.Kx, d.Kz]), K, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(np.sort_complex(d.poles), np.sort_complex(poles), atol=1e-9)
    assert np.all(np.abs(d.poles) < 1.0)


def test_axis_model_is_the_zoh_of_the_lagged_double_integrator():
    tau, b = 0.035, 34.9
    Ac = np.array([[0, 1, 0], [0, 0, 1], [0, 0, -1 / tau]])
    Bc = np.array([[0], [0], [b / tau]])
    Ad, Bd, *_ = cont2discrete((Ac, Bc, np.eye(3), np.zeros((3, 1))), DT, method="zoh")
    sys = axis_model(b, tau, DT)
    np.testing.assert_allclose(sys.A, Ad, atol=1e-13)  # expm vs expm: round-off
    np.testing.assert_allclose(sys.B, Bd, atol=1e-13)
    with pytest.raises(ParameterError, match="lag"):
        axis_model(1.0, 0.0)


def test_trim_gives_000s_hover_speed_and_the_throttle_slope_of_the_linearization():
    model = EagleWithIMU()
    op = hover_trim(model, (0.0, 0.0, 1.0))
    # 000 prints n_h = 65.51 rev/s (two decimals): ours 65.5077
    assert np.all(np.abs(op.x[13:17] - 65.51) < 0.005)
    assert op.residual < 1e-9
    assert np.allclose(op.u, model.hover_voltage(), rtol=1e-10)
    # throttle_response against finite differences of f at the trim: b / tau_m is
    # sum_i d(vz')/d(n_i) d(n_i')/d(v_i), tau_m = -1 / d(n1')/d(n1)
    b, tau = model.throttle_response()
    h = 1e-4
    x, u = op.x, op.u

    def f(xx, uu):
        return model.f(xx, uu)

    slope = 0.0
    for i in range(4):
        dx = np.zeros(17)
        dx[13 + i] = h
        du = np.zeros(4)
        du[i] = h
        dvz_dn = (f(x + dx, u)[5] - f(x - dx, u)[5]) / (2 * h)
        dn_dv = (f(x, u + du)[13 + i] - f(x, u - du)[13 + i]) / (2 * h)
        slope += dvz_dn * dn_dv
    dx = np.zeros(17)
    dx[13] = h
    a = (f(x + dx, u)[13] - f(x - dx, u)[13]) / (2 * h)
    # central differences of a quadratic: exact but for round-off (f ~ 1e3, h = 1e-4)
    assert tau == pytest.approx(-1.0 / a, rel=1e-8)
    assert b / tau == pytest.approx(slope, rel=1e-7)


def _est(p=(0, 0, 1.0), v=(0, 0, 0), a=(0, 0, 0), psi=0.0):
    return np.array([*p, *v, *a, psi], dtype=float)


SP = np.array([0.0, 0.0, 1.0, 0.0])


def test_at_the_setpoint_the_command_is_the_trim(ctl):
    u, _ = ctl.step(ctl.init(), _est(), SP)
    np.testing.assert_allclose(u, [0.0, 0.0, 0.0, ctl.throttle0], atol=1e-15)


def test_signs_follow_the_body_frame(ctl):
    s = ctl.init()
    # ahead of the setpoint in +x: pitch up (negative, nose up) to accelerate back
    u, _ = ctl.step(s, _est(p=(0.1, 0, 1.0)), SP)
    assert u[1] < 0 and abs(u[0]) < 1e-15
    # left of it (+y): roll right... a positive roll accelerates toward -y
    u, _ = ctl.step(s, _est(p=(0, 0.1, 1.0)), SP)
    assert u[0] > 0 and abs(u[1]) < 1e-15
    # below it: more throttle
    u, _ = ctl.step(s, _est(p=(0, 0, 0.9)), SP)
    assert u[3] > ctl.throttle0
    # heading 90 deg (nose along +y): an x error is corrected by rolling
    u, _ = ctl.step(s, _est(p=(0.1, 0, 1.0), psi=math.pi / 2), np.array([0, 0, 1.0, math.pi / 2]))
    assert u[0] < 0 and abs(u[1]) < 1e-12
    # yaw: left of the heading setpoint -> positive yaw rate (about +z)
    u, _ = ctl.step(s, _est(psi=-0.1), SP)
    assert u[2] == pytest.approx(ctl.yaw_gain * 0.1)


def test_law_gains_are_the_designs(ctl, design):
    """Small perturbations through the law give back Kx (tilt ~ alpha / g) and Kz."""
    s = ctl.init()
    eps = 1e-7
    g = ctl.g
    for j in range(3):  # position, velocity, acceleration of x
        x = _est()
        x[3 * j] += eps
        u, _ = ctl.step(s, x, SP)
        # pitch = atan(alpha / g), alpha = -Kx e: the slope at 0 is -Kx / g
        assert u[1] == pytest.approx(-design.horizontal.Kx[0, j] * eps / g, rel=1e-6)
        x = _est()
        x[3 * j + 2] += eps
        u, _ = ctl.step(s, x, SP)
        assert u[3] - ctl.throttle0 == pytest.approx(-design.vertical.Kx[0, j] * eps, rel=1e-6)
    s1 = s._replace(z=np.array([1e-3, 0.0, 2e-3]))
    u, _ = ctl.step(s1, _est(), SP)
    assert u[1] == pytest.approx(math.atan(-design.horizontal.Kz[0, 0] * 1e-3 / g), rel=1e-12)
    assert u[3] - ctl.throttle0 == pytest.approx(-design.vertical.Kz[0, 0] * 2e-3, rel=1e-12)
    # the integrators sum p_ref - p per step
    _, s2 = ctl.step(s, _est(p=(0.1, -0.2, 0.7)), SP)
    np.testing.assert_allclose(s2.z, [-0.1, 0.2, 0.3])


def test_closed_loop_on_the_axis_models_converges_like_the_design(ctl, design):
    """The law on the discrete axis models: a 0.5 m offset decays with the design's poles."""
    Ah, Bh = design.horizontal_model.A, design.horizontal_model.B
    Av, Bv = design.vertical_model.A, design.vertical_model.B
    xh = np.array([0.5, 0.0, 0.0])
    xv = np.array([0.5, 0.0, 0.0])
    s = ctl.init()
    for _ in range(int(8.0 / DT)):
        est = _est(p=(xh[0], 0.0, 1.0 + xv[0]), v=(xh[1], 0, xv[1]), a=(xh[2], 0, xv[2]))
        u, s = ctl.step(s, est, SP)
        xh = Ah @ xh + Bh[:, 0] * ctl.g * math.tan(u[1])  # the commanded acceleration
        xv = Av @ xv + Bv[:, 0] * (u[3] - ctl.throttle0)
    # slowest poles: horizontal 0.53 1/s, vertical 0.75 1/s: after 8 s under 2 %
    assert abs(xh[0]) < 0.01 and abs(xv[0]) < 0.01


def test_free_axes_pass_the_sticks_and_freeze_their_integrators(ctl):
    rc = np.array([0.05, -0.03, 0.2, 0.6])
    s = ctl.init(active=[False] * 4)
    u, s1 = ctl.step(s, _est(p=(0.3, 0.3, 0.5)), SP, [False, False, False, False], rc)
    np.testing.assert_array_equal(u, rc)
    np.testing.assert_array_equal(s1.z, 0.0)
    u, s1 = ctl.step(s, _est(p=(0.3, 0.3, 0.5)), SP, [False, False, True, False], rc)
    assert u[0] == rc[0] and u[1] == rc[1] and u[2] == rc[2]
    assert u[3] == pytest.approx(ctl.throttle0)  # z became held: transferred from the trim
    assert s1.z[0] == 0.0 and s1.z[1] == 0.0
    # held from the start (init's default): the plain LQI, integrating from zero
    u, s1 = ctl.step(ctl.init(), _est(p=(0.3, 0.3, 0.5)), SP, [False, False, True, False], rc)
    assert u[3] > ctl.throttle0 and s1.z[2] == pytest.approx(0.5) and s1.z[0] == 0.0


@pytest.mark.parametrize("psi", [0.0, 0.7, -2.5])
def test_bumpless_transfer_from_the_sticks(ctl, psi):
    """Manual for a while, then all axes held: the first held command equals the last
    stick command (no jump), then the law takes over smoothly."""
    rc = np.array([0.04, -0.06, 0.0, 0.58])
    est = _est(p=(0.2, -0.1, 0.8), v=(0.1, 0.05, -0.02), a=(0.3, -0.2, 0.1), psi=psi)
    sp = np.array([0.0, 0.0, 1.0, psi])
    s = ctl.init(active=[False] * 4)
    for _ in range(5):
        u_manual, s = ctl.step(s, est, sp, [False] * 4, rc)
    u_held, s = ctl.step(s, est, sp, [True] * 4, rc)
    # roll, pitch, throttle exactly (atan of tan; a few ulp), yaw rate from the heading
    np.testing.assert_allclose(u_held[[0, 1, 3]], u_manual[[0, 1, 3]], atol=1e-14)
    u_next, _ = ctl.step(s, est, sp, [True] * 4, rc)
    # one step later the integrators moved by one step of the error only
    assert np.max(np.abs(u_next - u_held)) < 1e-3


def test_transfer_sets_exactly_the_named_axes(ctl):
    est = _est(p=(0.2, -0.1, 0.8), psi=0.3)
    sp = np.array([0.0, 0.0, 1.0, 0.3])
    cmd = np.array([-0.05, 0.08, 0.0, 0.61])
    s = ctl.transfer(ctl.init(), est, sp, cmd, axes=("z",))
    u = ctl.command(s, est, sp)
    assert u[3] == pytest.approx(cmd[3], abs=1e-14)
    assert s.z[0] == 0.0 and s.z[1] == 0.0
    s = ctl.transfer(ctl.init(), est, sp, cmd, axes=("x", "y", "z"))
    np.testing.assert_allclose(ctl.command(s, est, sp)[[0, 1, 3]], cmd[[0, 1, 3]], atol=1e-14)
    with pytest.raises(InvalidOptionError, match="together"):
        ctl.transfer(ctl.init(), est, sp, cmd, axes=("x",))
    with pytest.raises(InvalidOptionError, match="axes"):
        ctl.transfer(ctl.init(), est, sp, cmd, axes="z")


def test_limits_and_bad_input(ctl, design):
    u, s = ctl.step(ctl.init(), _est(p=(50.0, 0, -40.0)), SP)
    assert abs(u[1]) == pytest.approx(ctl.max_tilt) and u[3] == 1.0
    np.testing.assert_array_equal(s.z, 0.0)  # saturated axes do not integrate
    with pytest.raises(InvalidOptionError, match="together"):
        ctl.step(ctl.init(), _est(), SP, [True, False, True, True])
    with pytest.raises(DimensionError, match="estimate"):
        ctl.step(ctl.init(), np.zeros(9), SP)
    with pytest.raises(ParameterError, match="throttle0"):
        NavigationController(design, 1.2)
    with pytest.raises(TypeError, match="NavigationDesign"):
        NavigationController(object(), 0.5)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"AxisWeights\.input"):
        AxisWeights(1.0, 1.0, 0.0, 1.0, 0.0)
