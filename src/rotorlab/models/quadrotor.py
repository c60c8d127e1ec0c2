"""6-DOF quadrotor in Euler angles (references 003 and 004).

State order (004's 12-state vector; 004 lists ``x = [x, y, z, v_x, v_y, v_z, φ, θ, ψ, ...]``
and its ``B`` fills rows 10-12 with torque / inertia, i.e. angular rates)::

    x = (x, y, z, vx, vy, vz, phi, theta, psi, p, q, r)

- ``x, y, z`` (m): position of the centre of mass, world frame, z up.
- ``vx, vy, vz`` (m/s): velocity, world frame.
- ``phi, theta, psi`` (rad): roll, pitch, yaw, ZYX (yaw, then pitch, then roll), so the
  body -> world rotation is ``R = Rz(psi) Ry(theta) Rx(phi)`` (003 eq. 2).
- ``p, q, r`` (rad/s): **body** angular rates. 004 does not say whether its last three
  states are body rates or Euler rates; at its equilibrium (zero angles) the two coincide,
  so its ``A`` and ``B`` are reproduced either way. Body rates make the rotational
  dynamics Newton-Euler's ``J ω̇ = τ - ω × J ω`` and the kinematics 003's eq. 4
  ``η̇ = W_η⁻¹ ω``.

Inputs ``u = (thrust, tau_x, tau_y, tau_z)``: total rotor thrust ``U1`` (N) along body z
and the body torques (N m); positive ``tau_z`` increases ``psi``. Four rotor thrusts map
to these with :meth:`Quadrotor6DOF.rotor_thrusts_to_inputs` (004's "+" layout).

Disturbances ``d = (A_x, A_y, A_z, m_payload, tau_dx, tau_dy, tau_dz)``:

- ``A_x, A_y, A_z`` (N): 003's aerodynamic force ``α_T``. 003 gives its components "with
  axes components E_x, E_y, E_z", the earth axes, and adds ``A/m`` to the world-frame
  accelerations of eq. 8, so it is a **world-frame** force (not body axes).
- ``m_payload`` (kg): extra mass carried at the centre of mass (004's 0.1 kg payload);
  it adds to the translational mass only (a point mass at the CoM leaves ``J`` unchanged).
- ``tau_dx, tau_dy, tau_dz`` (N m): body-frame torque disturbance (003's ``τ_d``).

Outputs ``y = (x, y, z, phi, theta, psi)`` (004's ``C``).

``f`` and ``h`` accept complex arrays (they are analytic: no float casts), so
complex-step linearization gives exact Jacobians.

Equations (003 eq. 8, with the payload and an optional linear drag ``drag`` of 004's
template)::

    m_t v̇ = R(η) e3 U1 - m_t g e3 + A - drag v,       m_t = m + m_payload
    η̇ = W_η⁻¹ ω
    J ω̇ = τ + τ_d - ω × J ω,                          J = diag(Ixx, Iyy, Izz)

003's Euler-Lagrange rotational form ``M(η) η̈ + C(η, η̇) η̇ = τ_η`` is available through
:meth:`Quadrotor6DOF.inertia_matrix` and :meth:`Quadrotor6DOF.coriolis_matrix`; it is the
same dynamics with ``τ_η = W_ηᵀ τ`` (:meth:`Quadrotor6DOF.generalized_torques`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from importlib import resources
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotorlab.errors import ParameterError
from rotorlab.models.base import Model, Params, batch_array, param, rig_kernel

__all__ = [
    "QUADROTOR_PRESETS",
    "Quadrotor004Params",
    "Quadrotor6DOF",
    "QuadrotorParams",
]

FloatArray = NDArray[np.float64]

_T003 = "003 table 1"
_TEMPLATE = (
    "004 prints symbols only; value of its course template (public copy: "
    "github.com/KyleBringmans/OptimalControl, quadcopter_version1.m)"
)


@dataclasses.dataclass(frozen=True)
class QuadrotorParams(Params):
    """Parameters of :class:`Quadrotor6DOF`; the defaults are 003's table 1.

    003's inertias violate the triangle inequality of a rigid body (``Ixx + Iyy = 0.008 <
    Izz = 0.0084``); they are kept as printed, since the model does not need it.
    """

    m: float = param(1.74, unit="kg", source=_T003 + ": Mass (m)", positive=True)
    g: float = param(
        9.81, unit="m/s^2", source=_T003 + ' ("Second-level heading" 9.81 m/s2)', positive=True
    )
    l: float = param(
        0.21, unit="m", source=_T003 + ": Length from wing to center (l)", positive=True
    )
    Ixx: float = param(0.004, unit="kg m^2", source=_T003 + ": Ixx", positive=True)
    Iyy: float = param(0.004, unit="kg m^2", source=_T003 + ": Iyy", positive=True)
    Izz: float = param(0.0084, unit="kg m^2", source=_T003 + ": Izz", positive=True)
    drag: float = param(
        0.0,
        unit="kg/s",
        source="003 eq. 8: no drag term; aerodynamic forces enter only as the disturbance A",
        description="linear translational drag coefficient (force = -drag * v)",
        minimum=0.0,
    )
    yaw_moment_ratio: float = param(
        0.016,
        unit="m",
        source="assumed: typical reaction-torque / thrust ratio of 10-inch propellers "
        "(003 gives no drag coefficient)",
        description="rotor reaction torque per newton of thrust (b/k)",
        positive=True,
    )
    thrust_gain: float = param(
        1.0,
        unit="N",
        source="assumed: 003 commands rotor thrusts directly (1 N per unit command)",
        description="rotor thrust per unit motor command (004's k*cm)",
        positive=True,
    )
    max_rotor_thrust: float = param(
        8.5347,
        unit="N",
        source="assumed: thrust-to-weight ratio 2, i.e. m g / 2 per rotor (003 gives no limit)",
        positive=True,
    )


@dataclasses.dataclass(frozen=True)
class Quadrotor004Params(QuadrotorParams):
    """The 004 case-study quadcopter: 004's B structure with the template's values.

    004 prints ``B(6,:) = k cm/m``, ``B(10,1) = -B(10,3) = L k cm/Ixx``,
    ``B(11,2) = -B(11,4) = L k cm/Iyy``, ``B(12,:) = b cm/Izz (1, -1, 1, -1)`` for four
    motor commands ``u_i`` with rotor thrust ``k cm u_i``. Here ``thrust_gain = k cm`` and
    ``yaw_moment_ratio = b/k`` with the template's ``k = 3e-6 N s²``, ``b = 1e-7 N m s²``,
    ``cm = 1e4``.
    """

    m: float = param(0.5, unit="kg", source="assumed: " + _TEMPLATE, positive=True)
    g: float = param(9.81, unit="m/s^2", source="assumed: " + _TEMPLATE, positive=True)
    l: float = param(0.25, unit="m", source="assumed: " + _TEMPLATE + " (L)", positive=True)
    Ixx: float = param(5e-3, unit="kg m^2", source="assumed: " + _TEMPLATE, positive=True)
    Iyy: float = param(5e-3, unit="kg m^2", source="assumed: " + _TEMPLATE, positive=True)
    Izz: float = param(1e-2, unit="kg m^2", source="assumed: " + _TEMPLATE, positive=True)
    drag: float = param(
        0.25,
        unit="kg/s",
        source="assumed: " + _TEMPLATE + " (air friction Kd)",
        description="linear translational drag coefficient (force = -drag * v)",
        minimum=0.0,
    )
    yaw_moment_ratio: float = param(
        1.0 / 30.0,
        unit="m",
        source="assumed: b/k, b = 1e-7 N m s^2, k = 3e-6 N s^2; " + _TEMPLATE,
        description="rotor reaction torque per newton of thrust (b/k)",
        positive=True,
    )
    thrust_gain: float = param(
        0.03,
        unit="N",
        source="assumed: k cm, k = 3e-6 N s^2, cm = 1e4; " + _TEMPLATE,
        description="rotor thrust per unit motor command (004's k*cm)",
        positive=True,
    )
    max_rotor_thrust: float = param(
        2.4525,
        unit="N",
        source="assumed: thrust-to-weight ratio 2, i.e. m g / 2 per rotor (004 reports "
        "saturation but no limit)",
        positive=True,
    )


#: Preset name -> (parameter class, TOML data file in rotorlab/models/data).
QUADROTOR_PRESETS: dict[str, tuple[type[QuadrotorParams], str]] = {
    "003": (QuadrotorParams, "quadrotor_003.toml"),
    "004": (Quadrotor004Params, "quadrotor_004.toml"),
}


def quadrotor_derivatives(
    x: Sequence[Any], u: Sequence[Any], d: Sequence[Any], prm: Sequence[float]
) -> tuple[Any, ...]:
    """``ẋ`` of :meth:`Quadrotor6DOF.f` as a 12-tuple: the one source of the dynamics.

    Element by element (floats, or arrays that broadcast): the NumPy ``f`` calls it with
    the columns of its arrays, the compiled kernel (:mod:`rotorlab.models.kernels`)
    compiles it for scalars, so both evaluate the same expressions in the same order.
    ``x`` the 12 states, ``u = (thrust, tau_x, tau_y, tau_z)``, ``d = (A_x, A_y, A_z,
    m_payload, tau_dx, tau_dy, tau_dz)``, ``prm = (m, g, drag, Ixx, Iyy, Izz)``.
    """
    m, g, drag, ixx, iyy, izz = prm
    inv_m = 1.0 / (m + d[3])
    fx = d[0] - drag * x[3]
    fy = d[1] - drag * x[4]
    fz = d[2] - drag * x[5]
    tx = u[1] + d[4]
    ty = u[2] + d[5]
    tz = u[3] + d[6]
    wx, wy, wz = x[9], x[10], x[11]
    sph, cph = np.sin(x[6]), np.cos(x[6])
    sth, cth = np.sin(x[7]), np.cos(x[7])
    sps, cps = np.sin(x[8]), np.cos(x[8])
    a = u[0] * inv_m
    s = wy * sph + wz * cph
    return (
        x[3],
        x[4],
        x[5],
        a * (cps * sth * cph + sps * sph) + fx * inv_m,
        a * (sps * sth * cph - cps * sph) + fy * inv_m,
        a * (cth * cph) + fz * inv_m - g,
        wx + s * (sth / cth),
        wy * cph - wz * sph,
        s / cth,
        ((iyy - izz) * wy * wz + tx) / ixx,
        ((izz - ixx) * wz * wx + ty) / iyy,
        ((ixx - iyy) * wx * wy + tz) / izz,
    )


class Quadrotor6DOF(Model):
    """6-DOF quadrotor with Euler angles and body rates (003, 004); see the module docs.

    Parameters
    ----------
    params : QuadrotorParams, optional
        Defaults to 003's table 1 (``QuadrotorParams()``); ``Quadrotor6DOF.preset("004")``
        gives the 004 case study.

    Notes
    -----
    Sign conventions: world z up, gravity ``(0, 0, -g)``; body x forward, y left, z up;
    positive torque about a body axis is a right-handed rotation about it (positive
    ``tau_z`` increases ``psi``, positive ``tau_y`` pitches the nose down and accelerates
    towards +x). The Euler kinematics are singular at ``theta = ±π/2`` (003 restricts
    ``|theta| < π/2``).
    """

    states: ClassVar[tuple[str, ...]] = (
        "x",
        "y",
        "z",
        "vx",
        "vy",
        "vz",
        "phi",
        "theta",
        "psi",
        "p",
        "q",
        "r",
    )
    inputs: ClassVar[tuple[str, ...]] = ("thrust", "tau_x", "tau_y", "tau_z")
    outputs: ClassVar[tuple[str, ...]] = ("x", "y", "z", "phi", "theta", "psi")
    disturbances: ClassVar[tuple[str, ...]] = (
        "A_x",
        "A_y",
        "A_z",
        "m_payload",
        "tau_dx",
        "tau_dy",
        "tau_dz",
    )
    params_type: ClassVar[type[Params]] = QuadrotorParams
    units: ClassVar[dict[str, str]] = {
        **dict.fromkeys(("x", "y", "z"), "m"),
        **dict.fromkeys(("vx", "vy", "vz"), "m/s"),
        **dict.fromkeys(("phi", "theta", "psi"), "rad"),
        **dict.fromkeys(("p", "q", "r"), "rad/s"),
        "thrust": "N",
        **dict.fromkeys(("tau_x", "tau_y", "tau_z", "tau_dx", "tau_dy", "tau_dz"), "N m"),
        **dict.fromkeys(("A_x", "A_y", "A_z"), "N"),
        "m_payload": "kg",
    }
    params: QuadrotorParams

    @classmethod
    def preset(cls, name: str) -> Quadrotor6DOF:
        """The model with a named parameter set: ``"003"`` or ``"004"`` (TOML data files)."""
        try:
            ptype, filename = QUADROTOR_PRESETS[name]
        except KeyError:
            raise ParameterError(
                f"unknown Quadrotor6DOF preset {name!r}; choose one of {sorted(QUADROTOR_PRESETS)}."
            ) from None
        text = resources.files("rotorlab.models").joinpath("data", filename).read_text()
        return cls(ptype.from_toml(text))

    # ------------------------------------------------------------ dynamics
    def f(
        self, x: ArrayLike, u: ArrayLike, d: ArrayLike | None = None, p: Params | None = None
    ) -> FloatArray:
        """State derivative ``ẋ`` of shape ``(..., 12)`` (leading dimensions broadcast).

        Parameters
        ----------
        x : array_like, shape (..., 12)
            States in the documented order.
        u : array_like, shape (..., 4)
            ``(thrust [N], tau_x, tau_y, tau_z [N m])``, body frame.
        d : array_like, shape (..., 7), optional
            ``(A_x, A_y, A_z [N, world], m_payload [kg], tau_dx, tau_dy, tau_dz [N m,
            body])``; zeros when omitted.
        p : QuadrotorParams, optional
            Defaults to the model's parameters.
        """
        pp = self.resolve_params(p)
        xs = batch_array("x", x, 12)
        us = batch_array("u", u, 4)
        shape = np.broadcast_shapes(xs.shape[:-1], us.shape[:-1])
        if d is None:
            dc: tuple[Any, ...] = (0.0,) * 7
        else:
            ds = batch_array("d", d, 7)
            shape = np.broadcast_shapes(shape, ds.shape[:-1])
            dc = tuple(np.moveaxis(ds, -1, 0))
        parts = quadrotor_derivatives(
            tuple(np.moveaxis(xs, -1, 0)), tuple(np.moveaxis(us, -1, 0)), dc, self.kernel_params(pp)
        )
        dtype = np.result_type(xs, us, *dc)
        out = np.empty((*shape, 12), dtype=dtype)
        for i, v in enumerate(parts):
            out[..., i] = v
        return out

    def kernel_params(self, p: Params | None = None) -> tuple[float, ...]:
        """``(m, g, drag, Ixx, Iyy, Izz)``: the parameters of :func:`quadrotor_derivatives`."""
        pp = self.resolve_params(p)
        return (pp.m, pp.g, pp.drag, pp.Ixx, pp.Iyy, pp.Izz)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled right-hand side (:mod:`rotorlab.models.kernels`), same expressions."""
        return rig_kernel(self, "quadrotor_rhs", self.kernel_params())

    def h(self, x: ArrayLike, u: ArrayLike, p: Params | None = None) -> FloatArray:
        """Outputs ``(x, y, z, phi, theta, psi)`` of shape ``(..., 6)`` (004's C; D = 0)."""
        self.resolve_params(p)
        xs = batch_array("x", x, 12)
        batch_array("u", u, 4)
        return xs[..., [0, 1, 2, 6, 7, 8]].copy()

    @property
    def input_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Box of (thrust, tau_x, tau_y, tau_z) reachable with ``0 <= F_i <= max_rotor_thrust``.

        The exactly reachable set is a polytope inside this box; check individual rotor
        limits with :meth:`inputs_to_rotor_thrusts`.
        """
        p = self.params
        fm = p.max_rotor_thrust
        hi = np.array([4.0 * fm, p.l * fm, p.l * fm, 2.0 * p.yaw_moment_ratio * fm])
        lo = np.array([0.0, -hi[1], -hi[2], -hi[3]])
        return lo, hi

    # ------------------------------------------------------------ operating point
    def hover_state(self, position: ArrayLike = (0.0, 0.0, 0.0), yaw: float = 0.0) -> FloatArray:
        """Hover state: at ``position`` with yaw ``yaw`` (rad), level, at rest."""
        x = np.zeros(12)
        x[0:3] = np.asarray(position, dtype=float)
        x[8] = float(yaw)
        return x

    def hover_input(self, p: Params | None = None) -> FloatArray:
        """Hover input ``(m g, 0, 0, 0)``: thrust equal to the weight, no torque."""
        pp = self.resolve_params(p)
        return np.array([pp.m * pp.g, 0.0, 0.0, 0.0])

    # ------------------------------------------------------------ flatness
    def flat_state_input(
        self,
        p: ArrayLike,
        v: ArrayLike,
        a: ArrayLike,
        jerk: ArrayLike | None = None,
        snap: ArrayLike | None = None,
    ) -> tuple[FloatArray, FloatArray]:
        """State and input of the quadrotor flying ``(p, v, a)`` with zero yaw (003's map).

        The required force ``f = m (a + g e3) + drag v`` gives the thrust ``U1 = |f|`` and
        the attitude that points the body z axis along f: with ``R e3 = (cφ sθ, -sφ, cθ cφ)``
        at ψ = 0, ``θ = atan2(f_x, f_z)`` and ``φ = atan2(-f_y, sqrt(f_x² + f_z²))`` (003's
        U1r, uxr, uyr with ψ_r = 0). With the ``jerk`` and ``snap`` of the path, the exact
        derivatives ``ḟ = m j + drag a``, ``f̈ = m s + drag j`` give ``φ̇, θ̇, φ̈, θ̈``
        analytically, hence the body rates at ψ = ψ̇ = 0 (``p = φ̇``, ``q = cφ θ̇``,
        ``r = -sφ θ̇``) and the torques ``J ω̇ + ω × J ω``; without them rates and torques are
        zero (piecewise-constant a). Nominal mass: the controller does not know the payload.

        Shapes ``(..., 3)`` in, ``(..., 12)`` and ``(..., 4)`` out (m, m/s, m/s², m/s³, m/s⁴).
        """
        pp = self.params
        p, v, a = (np.asarray(w, dtype=float) for w in (p, v, a))
        f = pp.m * (a + np.array([0.0, 0.0, pp.g])) + pp.drag * v
        fx, fy, fz = f[..., 0], f[..., 1], f[..., 2]
        thrust = np.linalg.norm(f, axis=-1)
        h = np.hypot(fx, fz)
        theta = np.arctan2(fx, fz)
        phi = np.arctan2(-fy, h)
        x = np.zeros((*p.shape[:-1], 12))
        x[..., 0:3] = p
        x[..., 3:6] = v
        x[..., 6] = phi
        x[..., 7] = theta
        u = np.zeros((*p.shape[:-1], 4))
        u[..., 0] = thrust
        if jerk is None or snap is None:
            return x, u
        jerk = np.asarray(jerk, dtype=float)
        snap = np.asarray(snap, dtype=float)
        df = pp.m * jerk + pp.drag * a
        ddf = pp.m * snap + pp.drag * jerk
        dfx, dfy, dfz = df[..., 0], df[..., 1], df[..., 2]
        ddfx, ddfy, ddfz = ddf[..., 0], ddf[..., 1], ddf[..., 2]
        h2 = h * h
        F2 = thrust * thrust
        # theta = atan2(fx, fz)
        nth = fz * dfx - fx * dfz
        dh2 = 2.0 * (fx * dfx + fz * dfz)
        dtheta = nth / h2
        ddtheta = ((fz * ddfx - fx * ddfz) * h2 - nth * dh2) / (h2 * h2)
        # phi = atan2(-fy, h)
        dh = 0.5 * dh2 / h
        ddh = (dfx * dfx + fx * ddfx + dfz * dfz + fz * ddfz) / h - dh * dh / h
        nph = fy * dh - h * dfy
        dF2 = 2.0 * np.sum(f * df, axis=-1)
        dphi = nph / F2
        ddphi = ((fy * ddh - h * ddfy) * F2 - nph * dF2) / (F2 * F2)
        sph, cph = np.sin(phi), np.cos(phi)
        w = np.stack([dphi, cph * dtheta, -sph * dtheta], axis=-1)
        wdot = np.stack(
            [ddphi, -sph * dphi * dtheta + cph * ddtheta, -cph * dphi * dtheta - sph * ddtheta],
            axis=-1,
        )
        J = np.array([pp.Ixx, pp.Iyy, pp.Izz])
        x[..., 9:12] = w
        u[..., 1:4] = J * wdot + np.cross(w, J * w)
        return x, u

    # ------------------------------------------------------------ mixer
    def rotor_thrusts_to_inputs(self, thrusts: ArrayLike, p: Params | None = None) -> FloatArray:
        """Map four rotor thrusts ``F1..F4`` (N) to ``(thrust, tau_x, tau_y, tau_z)``.

        004's "+" layout (its ``B``): rotor 1 on the +y (left) arm, 2 on -x (rear), 3 on
        -y (right), 4 on +x (front), all at distance ``l``; rotors 1 and 3 spin clockwise
        seen from above (003: left and right clockwise, front and rear counterclockwise),
        so their reaction torque is +z::

            thrust = F1 + F2 + F3 + F4
            tau_x = l (F1 - F3)
            tau_y = l (F2 - F4)
            tau_z = kappa (F1 - F2 + F3 - F4),       kappa = yaw_moment_ratio
        """
        pp = self.resolve_params(p)
        f = batch_array("thrusts", thrusts, 4)
        f1, f2, f3, f4 = f[..., 0], f[..., 1], f[..., 2], f[..., 3]
        return np.stack(
            (
                f1 + f2 + f3 + f4,
                pp.l * (f1 - f3),
                pp.l * (f2 - f4),
                pp.yaw_moment_ratio * (f1 - f2 + f3 - f4),
            ),
            axis=-1,
        )

    def inputs_to_rotor_thrusts(self, u: ArrayLike, p: Params | None = None) -> FloatArray:
        """Inverse of :meth:`rotor_thrusts_to_inputs`: rotor thrusts (N) for ``u``."""
        pp = self.resolve_params(p)
        us = batch_array("u", u, 4)
        t4 = 0.25 * us[..., 0]
        rx = us[..., 1] / (2.0 * pp.l)
        ry = us[..., 2] / (2.0 * pp.l)
        rz = us[..., 3] / (4.0 * pp.yaw_moment_ratio)
        return np.stack((t4 + rx + rz, t4 + ry - rz, t4 - rx + rz, t4 - ry - rz), axis=-1)

    def motor_commands_to_inputs(self, commands: ArrayLike, p: Params | None = None) -> FloatArray:
        """004's four motor commands ``u_i`` (rotor thrust ``thrust_gain * u_i``) to inputs."""
        pp = self.resolve_params(p)
        c = batch_array("commands", commands, 4)
        return self.rotor_thrusts_to_inputs(pp.thrust_gain * c, pp)

    # ------------------------------------------------------------ Euler-Lagrange form
    @staticmethod
    def rate_matrix(eta: ArrayLike) -> FloatArray:
        """``W_η`` with body rates ``ω = W_η η̇`` (inverse of 003 eq. 4), shape (..., 3, 3)."""
        e = batch_array("eta", eta, 3)
        sph, cph = np.sin(e[..., 0]), np.cos(e[..., 0])
        sth, cth = np.sin(e[..., 1]), np.cos(e[..., 1])
        w = np.zeros((*e.shape[:-1], 3, 3))
        w[..., 0, 0] = 1.0
        w[..., 0, 2] = -sth
        w[..., 1, 1] = cph
        w[..., 1, 2] = cth * sph
        w[..., 2, 1] = -sph
        w[..., 2, 2] = cth * cph
        return w

    def inertia_matrix(self, eta: ArrayLike, p: Params | None = None) -> FloatArray:
        """003's ``M(η) = W_ηᵀ J W_η`` (eq. 10), shape (..., 3, 3), kg m².

        003 prints ``M33 = Ixx S²φ + ...``; ``W_ηᵀ J W_η`` gives ``Ixx S²θ + Iyy S²φ C²θ +
        Izz C²φ C²θ`` (the θ is a typo in 003), which is what is computed.
        """
        pp = self.resolve_params(p)
        e = batch_array("eta", eta, 3)
        sph, cph = np.sin(e[..., 0]), np.cos(e[..., 0])
        sth, cth = np.sin(e[..., 1]), np.cos(e[..., 1])
        ixx, iyy, izz = pp.Ixx, pp.Iyy, pp.Izz
        m = np.zeros((*e.shape[:-1], 3, 3))
        m[..., 0, 0] = ixx
        m[..., 0, 2] = m[..., 2, 0] = -ixx * sth
        m[..., 1, 1] = iyy * cph**2 + izz * sph**2
        m[..., 1, 2] = m[..., 2, 1] = (iyy - izz) * cph * sph * cth
        m[..., 2, 2] = ixx * sth**2 + iyy * sph**2 * cth**2 + izz * cph**2 * cth**2
        return m

    def coriolis_matrix(
        self, eta: ArrayLike, eta_dot: ArrayLike, p: Params | None = None
    ) -> FloatArray:
        """003's Coriolis matrix ``C(η, η̇)`` (eq. 11), shape (..., 3, 3), kg m²/s.

        The entries of 003 eq. 11 (signs restored from the standard derivation that 003
        follows), with two typos corrected: in ``C23`` the second ``Iyy ψ̇ S²φ CθSθ`` is
        ``Izz ψ̇ C²φ CθSθ``, and in ``C33`` the term ``Ixx ψ̇ θ̇ SθCθ`` is ``Ixx θ̇ SθCθ``
        (C must be linear in η̇). With these, ``Ṁ - 2C`` is skew-symmetric and
        ``M η̈ + C η̇ = W_ηᵀ τ`` reproduces the Newton-Euler body-rate dynamics.
        """
        pp = self.resolve_params(p)
        e = batch_array("eta", eta, 3)
        ed = batch_array("eta_dot", eta_dot, 3)
        shape = np.broadcast_shapes(e.shape[:-1], ed.shape[:-1])
        sph, cph = np.sin(e[..., 0]), np.cos(e[..., 0])
        sth, cth = np.sin(e[..., 1]), np.cos(e[..., 1])
        dph, dth, dps = ed[..., 0], ed[..., 1], ed[..., 2]
        ixx, iyy, izz = pp.Ixx, pp.Iyy, pp.Izz
        dyz = iyy - izz
        s2, c2 = sph**2, cph**2
        cs = cph * sph
        c = np.zeros((*shape, 3, 3))
        c[..., 0, 1] = dyz * (dth * cs + dps * s2 * cth) - dyz * dps * c2 * cth - ixx * dps * cth
        c[..., 0, 2] = -dyz * dps * cs * cth**2
        c[..., 1, 0] = -dyz * (dth * cs + dps * s2 * cth) + dyz * dps * c2 * cth + ixx * dps * cth
        c[..., 1, 1] = -dyz * dph * cs
        c[..., 1, 2] = (-ixx + iyy * s2 + izz * c2) * dps * sth * cth
        c[..., 2, 0] = dyz * dps * cth**2 * cs - ixx * dth * cth
        c[..., 2, 1] = (
            -dyz * (dth * cs * sth + dph * s2 * cth)
            + dyz * dph * c2 * cth
            + (ixx - iyy * s2 - izz * c2) * dps * sth * cth
        )
        c[..., 2, 2] = dyz * dph * cth**2 * cs + (ixx - iyy * s2 - izz * c2) * dth * cth * sth
        return c

    def generalized_torques(self, eta: ArrayLike, tau: ArrayLike) -> FloatArray:
        """``τ_η = W_ηᵀ τ``: the Euler-angle generalized forces of body torques ``τ``.

        003 identifies ``τ_η`` with the body torques, which holds at ``η = 0`` only
        (``W_η = I``); the exact map comes from the virtual work ``τ · ω = (W_ηᵀ τ) · η̇``.
        """
        w = self.rate_matrix(eta)
        t = batch_array("tau", tau, 3)
        return np.einsum("...ji,...j->...i", w, t)

    def euler_acceleration(
        self, eta: ArrayLike, eta_dot: ArrayLike, tau: ArrayLike, p: Params | None = None
    ) -> FloatArray:
        """``η̈ = M(η)⁻¹ (W_ηᵀ τ - C(η, η̇) η̇)`` (003 eq. 12), shape (..., 3), rad/s²."""
        m = self.inertia_matrix(eta, p)
        c = self.coriolis_matrix(eta, eta_dot, p)
        ed = batch_array("eta_dot", eta_dot, 3)
        rhs = self.generalized_torques(eta, tau) - np.einsum("...ij,...j->...i", c, ed)
        m, rhs = np.broadcast_arrays(m, rhs[..., None])
        return np.linalg.solve(m, rhs)[..., 0]
