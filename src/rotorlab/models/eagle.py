"""The EAGLE quadcopter of reference 000: quaternion attitude and first-order motors.

State order (17 states)::

    x = (x, y, z, vx, vy, vz, q0, q1, q2, q3, wx, wy, wz, n1, n2, n3, n4)

- ``x, y, z`` (m), ``vx, vy, vz`` (m/s): position and velocity, world frame, z up.
- ``q0..q3``: attitude quaternion, scalar first, active body -> world (000's ``q``).
- ``wx, wy, wz`` (rad/s): body angular rates (000's ``ω``).
- ``n1..n4`` (rev/s): motor/propeller speeds.

Inputs ``u = (v1, v2, v3, v4)``: 000's *relative* motor voltages, in ``[0, 1]``: ``v = 0``
is ``V_min = 10 % V_max`` and ``v = 1`` is ``V_max``. 000's motor model is first order
with gain ``k1 = (V_max - V_min) K_v / 60`` (rev/s per unit ``v``) and time constant
``τ_m`` (``k2 = 1/τ_m``): ``ṅ_i = k2 (k1 v_i - n_i)``. Build ``v`` from a common signal
and three torque signals with :meth:`EagleQuadcopter.mix` (000's mixer).

Geometry (X configuration, 000 slide "X-shaped body-fixed frame"; the motor numbering is
the one for which 000's mixer signs give right-handed torques): body x forward, y left,
z up; each motor sits at ``L/√2`` from both axes::

    motor 1: rear-left   (-L/√2, +L/√2)   spins counterclockwise (seen from above)
    motor 2: front-left  (+L/√2, +L/√2)   spins clockwise
    motor 3: rear-right  (-L/√2, -L/√2)   spins clockwise
    motor 4: front-right (+L/√2, -L/√2)   spins counterclockwise

so that ``+u_x`` (motors 1, 2 up) rolls about +x, ``+u_y`` (motors 1, 3 up) pitches
about +y (nose down) and ``+u_z`` (motors 2, 3 up) yaws about +z. (000's mnemonic
"positive pitch: tilt upward" holds for a y-right frame; with docs/conventions.md's y-left frame
a right-handed rotation about +y lowers the nose.)

Forces and torques (000): thrust per rotor ``T_i = C_T ρ n_i² D⁴`` along body z; drag
(reaction) torque ``Q_i = C_P ρ n_i² D⁵ / (2π)``; the reaction of the rotor inertia
``I_prop + I_m`` to a speed change, ``2π (I_prop + I_m) ṅ_i`` (000's ``k4^z``; its
``k4^{x,y} = 0``: rotor gyroscopic coupling is neglected)::

    τ_x = L/√2 (T1 + T2 - T3 - T4)
    τ_y = L/√2 (T1 - T2 + T3 - T4)
    τ_z = Σ s_i (Q_i + 2π (I_prop + I_m) ṅ_i),     s = (-1, +1, +1, -1)
    q̇ = ½ q ⊗ [0, ω],    ω̇ = I⁻¹ (τ + τ_d - ω × I ω)           (000 "Flight dynamics")
    v̇ = q ⊗ [0, 0, 0, ΣT_i/m] ⊗ q* + (0, 0, -g) + F_d/m      (000 navigation slides)

Linearized at hover this reproduces 000's ``ω̇_j = k3^j n_j + k4^j ṅ_j`` with
``k3^{x,y} = dT/dn|_{n_h} N_m L / (√2 I_jj)``, ``k3^z = dQ/dn|_{n_h} N_m / I_zz`` and
``k4^z = 2π N_m (I_prop + I_m) / I_zz`` (see :meth:`EagleQuadcopter.attitude_constants`).
000 shows these equations as an image; the ``+`` sign of ``k4`` follows from angular
momentum (spinning clockwise rotors up turns the body counterclockwise, the same way as
their growing drag torque) and gives ``Γ_n = k3 - k2 k4``, ``Γ_u = k2 k4 k1`` after
substituting ``ṅ = k2 (k1 u - n)``.

Disturbances ``d = (F_x, F_y, F_z, tau_x, tau_y, tau_z)``: a force in the world frame (N)
and a torque in the body frame (N m), both acting on the centre of mass.

Outputs ``y = (x, y, z, q0, q1, q2, q3, wx, wy, wz)``: camera position (x, y), sonar
altitude z, the IMU's attitude quaternion and gyro rates.

Navigation outputs (000 section X): :class:`EagleWithIMU` adds the accelerometer's
specific force ``f_B = R(q)ᵀ (v̇ + g e3)`` (body frame, m/s²; ``(0, 0, +g)`` level at
rest, :meth:`EagleQuadcopter.specific_force`) and the rotor speeds ``n1..n4`` (rev/s,
what the ESCs report), the inputs of :func:`rotorlab.laws.navigation.navigation_measurement`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from importlib import resources
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotorlab.errors import ParameterError
from rotorlab.models.base import Model, Params, batch_array, param, rig_kernel

__all__ = [
    "EagleAttitudeConstants",
    "EagleOnFloor",
    "EagleParams",
    "EagleQuadcopter",
    "EagleWithIMU",
    "eagle_derivatives",
    "estimate_eagle_inertia",
]

FloatArray = NDArray[np.float64]

#: Number of motors (000 table "General properties": N_m = 4); fixed by the state layout.
N_MOTORS = 4
#: Per motor: sign of its y position (roll), of minus its x position (pitch), and of its
#: reaction torque about +z (yaw) — 000's mixer columns for u_x, u_y, u_z.
_ROLL = np.array([1.0, 1.0, -1.0, -1.0])
_PITCH = np.array([1.0, -1.0, 1.0, -1.0])
_YAW = np.array([-1.0, 1.0, 1.0, -1.0])
#: Assumed central-body box (m): length (x), width (y), height (z).
BODY_BOX = (0.20, 0.20, 0.10)


def estimate_eagle_inertia(
    m: float,
    L: float,
    m_motor: float,
    m_prop: float,
    *,
    body_box: tuple[float, float, float] = BODY_BOX,
) -> tuple[float, float, float]:
    """Estimate (Ixx, Iyy, Izz) in kg m² of an X quadcopter from masses and geometry.

    000 lists masses but no inertias. The four motors with their propellers are point
    masses ``m_motor + m_prop`` at ``(±L/√2, ±L/√2, 0)``; everything else
    (``m - 4 (m_motor + m_prop)``: frame, arms, battery, electronics) is a uniform solid
    box of size ``body_box`` (length, width, height) centred at the centre of mass.
    """
    mp = m_motor + m_prop
    mb = m - N_MOTORS * mp
    if mb <= 0:
        raise ParameterError(
            f"the motors and propellers ({N_MOTORS} x {mp} kg) weigh more than the whole "
            f"quadcopter ({m} kg); check m, m_m and m_p."
        )
    a, b, c = body_box
    r2 = L**2 / 2.0  # squared distance of a motor from the x (or y) axis
    ixx = mb * (b**2 + c**2) / 12.0 + N_MOTORS * mp * r2
    iyy = mb * (a**2 + c**2) / 12.0 + N_MOTORS * mp * r2
    izz = mb * (a**2 + b**2) / 12.0 + N_MOTORS * mp * L**2
    return ixx, iyy, izz


_M, _L, _MM, _MP = 1.85, 0.27, 0.102, 0.020
_IXX, _IYY, _IZZ = estimate_eagle_inertia(_M, _L, _MM, _MP)
_INERTIA_SOURCE = (
    "assumed: not printed in 000; estimated from its masses (estimate_eagle_inertia): "
    "4 motors+props (0.122 kg) as point masses at (±L/√2, ±L/√2), the remaining 1.362 kg "
    "as a solid 0.20 x 0.20 x 0.10 m box; measure them with 000's bifilar pendulum "
    "(rotorlab.modeling.bifilar_inertia) and set them in eagle.toml"
)
_GEN = "000 table: General properties of the EAGLE quadcopter"
_PROP = "000 table: Parameters of the propellers (12x4.5 Thin Electric)"
_MOT = "000 table: Motor parameters (3508-700KV Turnigy Multistar)"


@dataclasses.dataclass(frozen=True)
class EagleParams(Params):
    """Parameters of :class:`EagleQuadcopter`, from 000's parameter tables."""

    m: float = param(_M, unit="kg", source=_GEN + ": total mass", positive=True)
    L: float = param(_L, unit="m", source=_GEN + ": arm length 27 cm", positive=True)
    rho: float = param(1.225, unit="kg/m^3", source=_GEN + ": air density", positive=True)
    g: float = param(9.81, unit="m/s^2", source=_GEN + ": gravitational acc.", positive=True)
    C_T: float = param(0.1, unit="1", source=_PROP + ": thrust coefficient", positive=True)
    C_P: float = param(0.04, unit="1", source=_PROP + ": power coefficient", positive=True)
    m_p: float = param(_MP, unit="kg", source=_PROP + ": propeller mass 20 g", positive=True)
    D: float = param(
        12 * 0.0254, unit="m", source=_PROP + ": propeller diameter 12 in", positive=True
    )
    K_v: float = param(700.0, unit="rpm/V", source=_MOT + ": speed constant", positive=True)
    tau_m: float = param(0.035, unit="s", source=_MOT + ": time constant 35 ms", positive=True)
    m_r: float = param(0.042, unit="kg", source=_MOT + ": rotor mass 42 g", positive=True)
    R_r: float = param(0.019, unit="m", source=_MOT + ": rotor radius 1.9 cm", positive=True)
    m_m: float = param(_MM, unit="kg", source=_MOT + ": total motor mass 102 g", positive=True)
    V_max: float = param(
        11.1, unit="V", source="000 slide k1, k2: V_max around 11.1 V", positive=True
    )
    V_min: float = param(1.11, unit="V", source="000 slide k1, k2: V_min = 10 % V_max", minimum=0.0)
    Ixx: float = param(_IXX, unit="kg m^2", source=_INERTIA_SOURCE, positive=True)
    Iyy: float = param(_IYY, unit="kg m^2", source=_INERTIA_SOURCE, positive=True)
    Izz: float = param(_IZZ, unit="kg m^2", source=_INERTIA_SOURCE, positive=True)

    def check(self) -> None:
        """Cross-field check: ``V_min < V_max`` (ParameterError otherwise)."""
        if self.V_min >= self.V_max:
            raise ParameterError(
                f"EagleParams.V_min = {self.V_min} V must be below V_max = {self.V_max} V."
            )

    @property
    def I_prop(self) -> float:
        """Propeller inertia (kg m²), assumed a thin rod of length D: ``m_p D² / 12``."""
        return self.m_p * self.D**2 / 12.0

    @property
    def I_motor(self) -> float:
        """Rotor inertia (kg m²), assumed a thin-walled cylinder (outrunner bell): ``m_r R_r²``."""
        return self.m_r * self.R_r**2

    @property
    def k1(self) -> float:
        """000's ``k1 = (V_max - V_min) K_v / 60``: rev/s per unit relative voltage."""
        return (self.V_max - self.V_min) * self.K_v / 60.0

    @property
    def k2(self) -> float:
        """000's ``k2 = 1 / τ_m`` (1/s)."""
        return 1.0 / self.tau_m


@dataclasses.dataclass(frozen=True)
class EagleAttitudeConstants:
    """000's constants of the linearized attitude model at hover.

    ``ṅ_j = k2 (k1 u_j - n_j)``, ``ω̇_j = k3_j n_j + k4_j ṅ_j`` for ``j = x, y, z``, with
    ``n_j`` the differential speed that the mixer gives each motor (``±n_j``).
    """

    n_h: float
    k1: float
    k2: float
    k3: tuple[float, float, float]
    k4: tuple[float, float, float]

    def __post_init__(self) -> None:
        for name in ("n_h", "k1", "k2"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"EagleAttitudeConstants.{name} must be > 0, got {v}.")
        if len(self.k3) != 3 or len(self.k4) != 3:
            raise ParameterError("EagleAttitudeConstants.k3 and .k4 need 3 entries (x, y, z).")


def eagle_derivatives(
    x: Sequence[Any], u: Sequence[Any], d: Sequence[Any], prm: Sequence[float]
) -> tuple[Any, ...]:
    """``ẋ`` of :meth:`EagleQuadcopter.f` as a 17-tuple: the one source of the dynamics.

    Element by element (floats, or arrays that broadcast): the NumPy ``f`` calls it with
    the columns of its arrays, the compiled kernel (:mod:`rotorlab.models.kernels`)
    compiles it for scalars, so both evaluate the same expressions in the same order.
    ``x`` the 17 states, ``u = (v1, v2, v3, v4)``, ``d = (F_x, F_y, F_z, tau_x, tau_y,
    tau_z)``, ``prm = (m, g, k_T, k_Q, k_I, k1, k2, arm, Ixx, Iyy, Izz)``
    (:meth:`EagleQuadcopter.kernel_params`). The equations of the module documentation,
    written out::

        ṅ_i = k2 (k1 v_i - n_i),   T_i = k_T n_i²,   Y_i = k_Q n_i² + k_I ṅ_i
        τ_x = arm (T1 + T2 - T3 - T4) + tau_x        (row _ROLL  = ( 1,  1, -1, -1))
        τ_y = arm (T1 - T2 + T3 - T4) + tau_y        (row _PITCH = ( 1, -1,  1, -1))
        τ_z = -Y1 + Y2 + Y3 - Y4 + tau_z             (row _YAW   = (-1,  1,  1, -1))
        v̇ = a R(q) e3 + F / m - g e3,               a = (T1 + T2 + T3 + T4) / m
        q̇ = ½ q ⊗ (0, ω),                           ω̇ = I⁻¹ (τ - ω × I ω)

    ``a R(q) e3`` is evaluated as :func:`rotorlab.rotation.qrotate` does for ``(0, 0, a)``:
    ``v' = v + q0 t + q_v × t`` with ``t = 2 q_v × v``, i.e. ``(2 a (q0 q2 + q1 q3),
    2 a (q2 q3 - q0 q1), a (1 - 2 (q1² + q2²)))``, the unit-quaternion form (a non-unit
    ``q`` is not re-normalized).
    """
    m, g, k_t, k_q, k_i, k1, k2, arm, ixx, iyy, izz = prm
    q0, q1, q2, q3 = x[6], x[7], x[8], x[9]
    wx, wy, wz = x[10], x[11], x[12]
    n1, n2, n3, n4 = x[13], x[14], x[15], x[16]
    # motors: first-order speed response, thrust and yaw reaction per rotor
    nd1 = k2 * (k1 * u[0] - n1)
    nd2 = k2 * (k1 * u[1] - n2)
    nd3 = k2 * (k1 * u[2] - n3)
    nd4 = k2 * (k1 * u[3] - n4)
    s1, s2, s3, s4 = n1 * n1, n2 * n2, n3 * n3, n4 * n4
    t1, t2, t3, t4 = k_t * s1, k_t * s2, k_t * s3, k_t * s4
    y1 = k_q * s1 + k_i * nd1
    y2 = k_q * s2 + k_i * nd2
    y3 = k_q * s3 + k_i * nd3
    y4 = k_q * s4 + k_i * nd4
    # body torques: the mixing rows _ROLL, _PITCH, _YAW, plus the disturbance torque
    tx = arm * (t1 + t2 - t3 - t4) + d[3]
    ty = arm * (t1 - t2 + t3 - t4) + d[4]
    tz = -y1 + y2 + y3 - y4 + d[5]
    # thrust acceleration (0, 0, a) in the body frame rotated to the world frame by q
    a = (t1 + t2 + t3 + t4) / m
    r1 = q2 * a * 2.0
    r2 = -q1 * a * 2.0
    return (
        x[3],
        x[4],
        x[5],
        q0 * r1 - q3 * r2 + d[0] / m,
        q0 * r2 + q3 * r1 + d[1] / m,
        a + q1 * r2 - q2 * r1 + d[2] / m - g,
        0.5 * (-q1 * wx - q2 * wy - q3 * wz),
        0.5 * (q0 * wx + q2 * wz - q3 * wy),
        0.5 * (q0 * wy - q1 * wz + q3 * wx),
        0.5 * (q0 * wz + q1 * wy - q2 * wx),
        (tx + (iyy - izz) * wy * wz) / ixx,
        (ty + (izz - ixx) * wz * wx) / iyy,
        (tz + (ixx - iyy) * wx * wy) / izz,
        nd1,
        nd2,
        nd3,
        nd4,
    )


class EagleQuadcopter(Model):
    """The EAGLE quadcopter (000); see the module documentation for the equations.

    Parameters
    ----------
    params : EagleParams, optional
        Defaults to 000's tables (inertias estimated, see :func:`estimate_eagle_inertia`).
    """

    states: ClassVar[tuple[str, ...]] = (
        "x",
        "y",
        "z",
        "vx",
        "vy",
        "vz",
        "q0",
        "q1",
        "q2",
        "q3",
        "wx",
        "wy",
        "wz",
        "n1",
        "n2",
        "n3",
        "n4",
    )
    inputs: ClassVar[tuple[str, ...]] = ("v1", "v2", "v3", "v4")
    outputs: ClassVar[tuple[str, ...]] = (
        "x",
        "y",
        "z",
        "q0",
        "q1",
        "q2",
        "q3",
        "wx",
        "wy",
        "wz",
    )
    disturbances: ClassVar[tuple[str, ...]] = ("F_x", "F_y", "F_z", "tau_x", "tau_y", "tau_z")
    params_type: ClassVar[type[Params]] = EagleParams
    units: ClassVar[dict[str, str]] = {
        **dict.fromkeys(("x", "y", "z"), "m"),
        **dict.fromkeys(("vx", "vy", "vz"), "m/s"),
        **dict.fromkeys(("q0", "q1", "q2", "q3", "v1", "v2", "v3", "v4"), "1"),
        **dict.fromkeys(("wx", "wy", "wz"), "rad/s"),
        **dict.fromkeys(("n1", "n2", "n3", "n4"), "rev/s"),
        **dict.fromkeys(("F_x", "F_y", "F_z"), "N"),
        **dict.fromkeys(("tau_x", "tau_y", "tau_z"), "N m"),
    }
    quaternion: ClassVar[tuple[str, str, str, str] | None] = ("q0", "q1", "q2", "q3")
    params: EagleParams

    @classmethod
    def preset(cls, name: str = "000") -> EagleQuadcopter:
        """The model with 000's parameters loaded from the data file ``eagle.toml``."""
        if name != "000":
            raise ParameterError(f"unknown EagleQuadcopter preset {name!r}; the only one is '000'.")
        text = resources.files("rotorlab.models").joinpath("data", "eagle.toml").read_text()
        return cls(EagleParams.from_toml(text))

    # ------------------------------------------------------------ dynamics
    def f(
        self, x: ArrayLike, u: ArrayLike, d: ArrayLike | None = None, p: Params | None = None
    ) -> FloatArray:
        """State derivative ``ẋ`` of shape ``(..., 17)`` (leading dimensions broadcast).

        Parameters
        ----------
        x : array_like, shape (..., 17)
            States in the documented order (the quaternion is used as given, not
            re-normalized).
        u : array_like, shape (..., 4)
            Relative motor voltages ``v1..v4`` (nominally in [0, 1]; not clipped here).
        d : array_like, shape (..., 6), optional
            ``(F_x, F_y, F_z [N, world], tau_x, tau_y, tau_z [N m, body])``; zeros when
            omitted.
        p : EagleParams, optional
            Defaults to the model's parameters.

        Notes
        -----
        The expressions are those of :func:`eagle_derivatives` (the compiled kernel's
        too): the thrust rotated by ``q`` as :func:`rotorlab.rotation.qrotate` does and
        ``q̇`` as :func:`rotorlab.rotation.qdot`, written out per component.
        """
        pp = self.resolve_params(p)
        xs = batch_array("x", x, 17)
        us = batch_array("u", u, 4)
        shape = np.broadcast_shapes(xs.shape[:-1], us.shape[:-1])
        if d is None:
            dc: tuple[Any, ...] = (0.0,) * 6
        else:
            ds = batch_array("d", d, 6)
            shape = np.broadcast_shapes(shape, ds.shape[:-1])
            dc = tuple(np.moveaxis(ds, -1, 0))
        parts = eagle_derivatives(
            tuple(np.moveaxis(xs, -1, 0)), tuple(np.moveaxis(us, -1, 0)), dc, self.kernel_params(pp)
        )
        out = np.empty((*shape, 17), dtype=np.result_type(xs, us, *dc))
        for i, v in enumerate(parts):
            out[..., i] = v
        return out

    def kernel_params(self, p: Params | None = None) -> tuple[float, ...]:
        """The parameters of :func:`eagle_derivatives` (the kernel's ``p[0]``).

        ``(m, g, k_T, k_Q, k_I, k1, k2, arm, Ixx, Iyy, Izz)`` with, for speeds ``n`` in
        rev/s, ``k_T = C_T ρ D⁴`` (N s², thrust per n²), ``k_Q = C_P ρ D⁵ / (2π)`` (N m
        s², drag torque per n²), ``k_I = 2π (I_prop + I_motor)`` (kg m², reaction torque
        per ``ṅ``) and ``arm = L/√2`` (m); ``m``, ``g``, ``k1``, ``k2`` and the inertias
        as :class:`EagleParams`.
        """
        pp = self.resolve_params(p)
        return (
            pp.m,
            pp.g,
            pp.C_T * pp.rho * pp.D**4,
            pp.C_P * pp.rho * pp.D**5 / (2.0 * np.pi),
            2.0 * np.pi * (pp.I_prop + pp.I_motor),
            pp.k1,
            pp.k2,
            pp.L / math.sqrt(2.0),
            pp.Ixx,
            pp.Iyy,
            pp.Izz,
        )

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled right-hand side (:mod:`rotorlab.models.kernels`), same expressions."""
        return rig_kernel(self, "eagle_rhs", self.kernel_params())

    def h(self, x: ArrayLike, u: ArrayLike, p: Params | None = None) -> FloatArray:
        """Outputs ``(x, y, z, q0, q1, q2, q3, wx, wy, wz)``, shape ``(..., 10)``."""
        self.resolve_params(p)
        xs = batch_array("x", x, 17)
        batch_array("u", u, 4)
        return xs[..., [0, 1, 2, 6, 7, 8, 9, 10, 11, 12]].copy()

    def specific_force(
        self, x: ArrayLike, u: ArrayLike, d: ArrayLike | None = None, p: Params | None = None
    ) -> FloatArray:
        """The accelerometer's specific force ``f_B = R(q)ᵀ (v̇ + g e3)`` [m/s², body frame].

        What an ideal accelerometer at the centre of mass reads: every non-gravitational
        force per unit mass, in the body frame (body x forward, y left, z up), so
        ``(0, 0, +g)`` level at rest and ``(0, 0, 0)`` in free fall. ``v̇`` is the
        velocity part of :meth:`f` at ``(x, u, d)``, so the thrust ``(0, 0, ΣT_i/m)`` and
        the disturbance force ``R(q)ᵀ F_d / m`` both appear; ``q`` is normalized for the
        rotation. Shape ``(..., 3)``.
        """
        pp = self.resolve_params(p)
        xs = batch_array("x", x, 17)
        vdot = self.f(xs, u, d, pp)[..., 3:6]
        q = xs[..., 6:10] / np.linalg.norm(xs[..., 6:10], axis=-1, keepdims=True)
        a = vdot + np.array([0.0, 0.0, pp.g])
        # R(q)ᵀ a = q* ⊗ a ⊗ q: a' = a - q0 t + q_v × t with t = 2 q_v × a
        qv = q[..., 1:]
        t = 2.0 * np.cross(qv, a)
        return a - q[..., :1] * t + np.cross(qv, t)  # type: ignore[no-any-return]

    @property
    def input_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Relative voltages in ``[0, 1]`` (``V_min`` to ``V_max``, 000)."""
        return np.zeros(4), np.ones(4)

    # ------------------------------------------------------------ mixer and geometry
    @staticmethod
    def mix(throttle: ArrayLike, ux: ArrayLike, uy: ArrayLike, uz: ArrayLike) -> FloatArray:
        """000's "Signals to motors": relative voltages from a common signal and torques.

        ``v1 = c + ux + uy - uz``, ``v2 = c + ux - uy + uz``, ``v3 = c - ux + uy + uz``,
        ``v4 = c - ux - uy - uz``; arguments broadcast, result of shape ``(..., 4)``.
        """
        c, a, b, e = np.broadcast_arrays(
            np.asarray(throttle, dtype=float),
            np.asarray(ux, dtype=float),
            np.asarray(uy, dtype=float),
            np.asarray(uz, dtype=float),
        )
        return np.stack((c + a + b - e, c + a - b + e, c - a + b + e, c - a - b - e), axis=-1)

    @staticmethod
    def unmix(v: ArrayLike) -> FloatArray:
        """Inverse of :meth:`mix`: ``(c, ux, uy, uz)`` of shape ``(..., 4)``.

        The mixer matrix has orthogonal columns of norm 2, so its inverse is its
        transpose divided by 4.
        """
        vs = batch_array("v", v, 4)
        v1, v2, v3, v4 = vs[..., 0], vs[..., 1], vs[..., 2], vs[..., 3]
        return 0.25 * np.stack(
            (v1 + v2 + v3 + v4, v1 + v2 - v3 - v4, v1 - v2 + v3 - v4, -v1 + v2 + v3 - v4),
            axis=-1,
        )

    def motor_positions(self, p: Params | None = None) -> FloatArray:
        """Body-frame positions (m) of motors 1..4, shape (4, 3) (X configuration)."""
        pp = self.resolve_params(p)
        a = pp.L / math.sqrt(2.0)
        return np.stack((-a * _PITCH, a * _ROLL, np.zeros(4)), axis=-1)

    @staticmethod
    def yaw_signs() -> FloatArray:
        """Sign of each motor's reaction torque about body +z: ``(-1, +1, +1, -1)``."""
        return _YAW.copy()

    # ------------------------------------------------------------ hover
    def hover_speed(self, p: Params | None = None) -> float:
        """000's hover speed ``n_h`` (rev/s) from ``N_m C_T ρ n_h² D⁴ = m g``."""
        pp = self.resolve_params(p)
        return math.sqrt(pp.m * pp.g / (N_MOTORS * pp.C_T * pp.rho * pp.D**4))

    def hover_voltage(self, p: Params | None = None) -> float:
        """Relative voltage holding every motor at ``n_h``: ``n_h / k1``."""
        pp = self.resolve_params(p)
        return self.hover_speed(pp) / pp.k1

    def thrust_to_weight(self, p: Params | None = None) -> float:
        """Total thrust at ``V_max`` (``v = 1``, ``n = k1``) over the weight ``m g``."""
        pp = self.resolve_params(p)
        return N_MOTORS * pp.C_T * pp.rho * pp.k1**2 * pp.D**4 / (pp.m * pp.g)

    def hover_state(self, position: ArrayLike = (0.0, 0.0, 0.0)) -> FloatArray:
        """000's hover equilibrium: ``q = (1, 0, 0, 0)``, ``ω = 0``, ``n_i = n_h``, at rest."""
        x = np.zeros(17)
        x[0:3] = np.asarray(position, dtype=float)
        x[6] = 1.0
        x[13:17] = self.hover_speed()
        return x

    def throttle_response(self, p: Params | None = None) -> tuple[float, float]:
        """``(b, τ_m)``: the vertical acceleration per unit common signal at hover.

        Linearized at hover, a change ``δc`` of the mixer's common signal (every motor's
        relative voltage) moves the rotor speeds by ``δṅ = (k1 δc - δn) / τ_m`` and the
        vertical acceleration ``a_z = k_T Σ n_i² / m - g`` by ``δa_z = (2 N_m k_T n_h /
        m) δn``, so ``δȧ_z = (b δc - δa_z) / τ_m`` with ``b = 2 N_m k_T n_h k1 / m``
        [m/s²] (the static gain) and the motor time constant ``τ_m`` [s].
        """
        pp = self.resolve_params(p)
        k_t = pp.C_T * pp.rho * pp.D**4
        b = 2.0 * N_MOTORS * k_t * self.hover_speed(pp) * pp.k1 / pp.m
        return b, pp.tau_m

    def hover_input(self) -> FloatArray:
        """The hover voltages ``v_i = n_h / k1``."""
        return np.full(4, self.hover_voltage())

    def attitude_model(self, p: Params | None = None, *, inputs: str = "torque") -> Any:
        """000's reduced attitude model, linearized at hover (continuous StateSpace).

        States ``(q1, q2, q3, wx, wy, wz, n_x, n_y, n_z)``: the quaternion's vector part
        (``q0 = sqrt(1 - |q_v|²)`` is eliminated, 000 "Closed-loop system"), the body
        rates and the differential motor speeds ``n_j = ¼ Σ_i s_ij n_i`` with the mixer's
        column signs ``s_j`` (so ``n_i = n_c + Σ_j s_ij n_j``). Outputs ``(q1, q2, q3, wx,
        wy, wz)`` (the IMU). With 000's constants (:meth:`attitude_constants`)::

            q̇_v = ½ ω,   ω̇_j = k3_j n_j + k4_j ṅ_j,   ṅ_j = k2 (k1 u_j - n_j)

        i.e. ``ω̇_j = (k3_j - k2 k4_j) n_j + k2 k4_j k1 u_j``. ``inputs="torque"`` gives
        the inputs ``(u_x, u_y, u_z)`` of the mixer; ``inputs="voltage"`` the relative
        voltages ``(v1..v4)`` themselves (``u_j = ¼ Σ_i s_ij v_i``, :meth:`unmix`), what
        an estimator fed the applied motor commands needs. The common signal ``c`` and
        ``n_c`` do not enter (they move the altitude, not the attitude).
        """
        from rotorlab.linear import StateSpace

        if inputs not in ("torque", "voltage"):
            raise ParameterError(f"inputs must be 'torque' or 'voltage', got {inputs!r}.")
        k = self.attitude_constants(p)
        A = np.zeros((9, 9))
        B = np.zeros((9, 3))
        A[0:3, 3:6] = 0.5 * np.eye(3)
        for j in range(3):
            A[3 + j, 6 + j] = k.k3[j] - k.k2 * k.k4[j]
            A[6 + j, 6 + j] = -k.k2
            B[3 + j, j] = k.k2 * k.k4[j] * k.k1
            B[6 + j, j] = k.k2 * k.k1
        names: tuple[str, ...] = ("u_x", "u_y", "u_z")
        if inputs == "voltage":
            B = B @ (0.25 * np.stack((_ROLL, _PITCH, _YAW)))
            names = self.inputs
        return StateSpace(
            A,
            B,
            np.eye(9)[:6],
            np.zeros((6, B.shape[1])),
            states=("q1", "q2", "q3", "wx", "wy", "wz", "n_x", "n_y", "n_z"),
            inputs=names,
            outputs=("q1", "q2", "q3", "wx", "wy", "wz"),
        )

    def attitude_constants(self, p: Params | None = None) -> EagleAttitudeConstants:
        """000's ``k1, k2, k3, k4`` of the linearized attitude model at hover."""
        pp = self.resolve_params(p)
        nh = self.hover_speed(pp)
        dT = 2.0 * pp.C_T * pp.rho * nh * pp.D**4  # d/dn C_T ρ n² D⁴ at n_h
        dQ = 2.0 * pp.C_P * pp.rho * nh * pp.D**5 / (2.0 * math.pi)
        arm = N_MOTORS * pp.L / math.sqrt(2.0)
        return EagleAttitudeConstants(
            n_h=nh,
            k1=pp.k1,
            k2=pp.k2,
            k3=(dT * arm / pp.Ixx, dT * arm / pp.Iyy, dQ * N_MOTORS / pp.Izz),
            k4=(0.0, 0.0, 2.0 * math.pi * N_MOTORS * (pp.I_prop + pp.I_motor) / pp.Izz),
        )


class EagleWithIMU(EagleQuadcopter):
    """:class:`EagleQuadcopter` with the navigation sensors' outputs (000 section X).

    Same states, inputs, disturbances, dynamics and parameters; the outputs are the
    EAGLE's ten followed by the accelerometer and the ESC telemetry::

        y = (x, y, z, q0, q1, q2, q3, wx, wy, wz, f_x, f_y, f_z, n1, n2, n3, n4, sonar_range)

    ``(f_x, f_y, f_z)`` [m/s², body frame] is :meth:`EagleQuadcopter.specific_force`
    with no disturbance force: the simulator's ``h(x, u)`` is not given the
    disturbance (loop contract, :mod:`rotorlab.sim.loop`), so a force disturbance ``F_d``
    moves the vehicle but is not in the reading (an accelerometer would see ``R(q)ᵀ F_d /
    m``; the navigation filter's ``a2`` bias states absorb a constant one). ``n1..n4``
    [rev/s] are the rotor-speed states (000's ``n̂_i``; the sensor
    :func:`rotorlab.sim.sensors.eagle_motor_speeds` adds the telemetry noise).
    ``sonar_range`` [m] is what a downward sonar fixed to the body reads over flat ground
    at height ``z``: the slant range ``z̄ = z / cos σ`` along the body's -z axis, with
    ``cos σ = u'v = q0² - q1² - q2² + q3²`` (000 slides on the tilt correction, the
    inverse of :func:`rotorlab.rotation.tilt_corrected_altitude`); NaN when the sonar
    points above the horizon or within 5° of it (``cos σ < sin 5°``: no echo).

    The compiled loop needs an ``h`` kernel that selects states: this model's loop runs
    in NumPy (``compiled_kernel`` says why).
    """

    outputs: ClassVar[tuple[str, ...]] = (
        *EagleQuadcopter.outputs,
        "f_x",
        "f_y",
        "f_z",
        "n1",
        "n2",
        "n3",
        "n4",
        "sonar_range",
    )
    units: ClassVar[dict[str, str]] = {
        **EagleQuadcopter.units,
        **dict.fromkeys(("f_x", "f_y", "f_z"), "m/s^2"),
        "sonar_range": "m",
    }

    def h(self, x: ArrayLike, u: ArrayLike, p: Params | None = None) -> FloatArray:
        """Outputs of the class docstring, shape ``(..., 18)``."""
        pp = self.resolve_params(p)
        xs = batch_array("x", x, 17)
        us = batch_array("u", u, 4)
        base = xs[..., [0, 1, 2, 6, 7, 8, 9, 10, 11, 12]]
        f = self.specific_force(xs, us, None, pp)
        shape = np.broadcast_shapes(base.shape[:-1], f.shape[:-1])
        q = xs[..., 6:10] / np.linalg.norm(xs[..., 6:10], axis=-1, keepdims=True)
        cos_s = q[..., 0] ** 2 - q[..., 1] ** 2 - q[..., 2] ** 2 + q[..., 3] ** 2
        ok = cos_s >= math.sin(math.radians(5.0))
        rng = np.where(ok, xs[..., 2] / np.where(ok, cos_s, 1.0), np.nan)[..., None]
        parts = (base, f, xs[..., 13:17], rng)
        return np.concatenate([np.broadcast_to(a, (*shape, a.shape[-1])) for a in parts], axis=-1)


class EagleOnFloor(EagleWithIMU):
    """:class:`EagleWithIMU` standing on a floor whose reaction its accelerometer reads.

    The floor's force is applied by the simulator as a disturbance
    (:class:`rotorlab.sim.GroundContact` on ``F_x, F_y, F_z``, sampled at the law
    steps); the simulator's ``h(x, u)`` is not given the disturbance, so without this
    class the accelerometer would read free fall on the floor (``f_B = ΣT/m``, 0 with the
    motors off). Here ``(f_x, f_y, f_z)`` add ``R(q)ᵀ F_floor(x) / m`` computed from
    the state by the same ``floor`` object: ``(0, 0, +g)`` at rest on the floor with the
    motors off, as a real accelerometer reads. Everything else is
    :class:`EagleWithIMU`'s.

    Parameters
    ----------
    floor : object with ``force(x) -> (..., 3)``
        The floor's world-frame reaction [N] (a :class:`rotorlab.sim.GroundContact`).
    params : EagleParams, optional
    """

    def __init__(self, floor: Any, params: Params | None = None) -> None:
        if not callable(getattr(floor, "force", None)):
            raise TypeError(
                "floor must have force(x) -> (..., 3) [N, world], e.g. rotorlab.sim.GroundContact."
            )
        super().__init__(params)
        self.floor = floor

    def h(self, x: ArrayLike, u: ArrayLike, p: Params | None = None) -> FloatArray:
        """:meth:`EagleWithIMU.h` with the floor's reaction in the specific force."""
        pp = self.resolve_params(p)
        y = np.array(super().h(x, u, p), dtype=float)
        xs = batch_array("x", x, 17)
        a = np.asarray(self.floor.force(xs), dtype=float) / pp.m
        q = xs[..., 6:10] / np.linalg.norm(xs[..., 6:10], axis=-1, keepdims=True)
        qv = q[..., 1:]
        t = 2.0 * np.cross(qv, a)
        y[..., 10:13] += a - q[..., :1] * t + np.cross(qv, t)
        return y  # type: ignore[no-any-return]
