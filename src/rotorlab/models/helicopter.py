"""The 3-DOF lab helicopter of reference 001 (pitch, elevation, travel).

Model (001 eq. 9a-9c), with the constant inertias of 001 eq. 4 and the lumped
constants of 001 eq. 8::

    J_p p''   = L1 V_d
    J_e e''   = L2 cos(e) + L3 V_s cos(p)
    J_lam lam'' = L4 V_s cos(e) sin(p)

    V_s = V_f + V_b,   V_d = V_f - V_b                       (001 eq. 2)
    L1 = l_p K_f,  L2 = g (m_c l_c - 2 m_p l_h),  L3 = K_f l_h,  L4 = -K_f l_h
    J_p = 2 m_p l_p^2,  J_e = m_c l_c^2 + 2 m_p l_h^2,  J_lam = m_c l_c^2 + 2 m_p (l_h^2 + l_p^2)

State order (001's observer section): ``x = (p, p_dot, e, e_dot, lam, lam_dot)`` in rad
and rad/s; inputs ``u = (V_f, V_b)`` in volts (front and back motor); outputs
``y = (p, e, lam)`` (the three encoders). All angles are zero in 001 fig. 1 (head level,
arm horizontal); positive V_s lifts the head.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError, ParameterError
from rotorlab.linear.statespace import StateSpace
from rotorlab.models.base import Model, Params, batch_array, param, rig_kernel

__all__ = ["DATA_FILE", "Helicopter3DOF", "HelicopterParams", "helicopter_derivatives"]

#: The default parameters as TOML (``Params.from_toml(DATA_FILE)`` equals the defaults).
DATA_FILE = Path(__file__).parent / "data" / "helicopter.toml"

#: u_fb = SUM_DIFF_TO_FRONT_BACK @ (V_s, V_d): V_f = (V_s + V_d)/2, V_b = (V_s - V_d)/2.
SUM_DIFF_TO_FRONT_BACK = np.array([[0.5, 0.5], [0.5, -0.5]])
SUM_DIFF_TO_FRONT_BACK.setflags(write=False)


@dataclasses.dataclass(frozen=True)
class HelicopterParams(Params):
    """Physical parameters of the 3-DOF helicopter (001 table 2).

    The moments of inertia are not free parameters: :attr:`J_p`, :attr:`J_e` and
    :attr:`J_lambda` are computed from the masses and lengths as in 001 eq. 4 (they
    reproduce table 2's printed 0.044, 1.034 and 1.078 kg m^2 to its precision).
    """

    m_p: float = param(
        0.72, unit="kg", source="001 table 2", description="mass of each motor", positive=True
    )
    m_c: float = param(
        1.92, unit="kg", source="001 table 2", description="counterweight mass", positive=True
    )
    l_c: float = param(
        0.46,
        unit="m",
        source="001 table 2",
        description="distance from the elevation axis to the counterweight",
        positive=True,
    )
    l_h: float = param(
        0.66,
        unit="m",
        source="001 table 2",
        description="distance from the elevation axis to the helicopter head",
        positive=True,
    )
    l_p: float = param(
        0.175,
        unit="m",
        source="001 table 2",
        description="distance from the pitch axis to each motor",
        positive=True,
    )
    K_f: float = param(
        0.154,
        unit="N/V",
        source="001 table 2 and eq. 19c",
        description="motor force constant F = K_f V",
        positive=True,
    )
    g: float = param(9.81, unit="m/s^2", source="001 table 2", description="gravity", positive=True)
    V_min: float = param(
        -10.0,
        unit="V",
        source="assumed: 001 states no voltage limit; symmetric +-10 V per motor keeps the "
        "trim V_s* = 6.49 V (3.24 V per motor) well inside the range",
        description="lowest voltage of each motor",
    )
    V_max: float = param(
        10.0,
        unit="V",
        source="assumed: 001 states no voltage limit; symmetric +-10 V per motor keeps the "
        "trim V_s* = 6.49 V (3.24 V per motor) well inside the range",
        description="highest voltage of each motor",
    )

    def check(self) -> None:
        """Cross-field check: ``V_min < V_max`` (ParameterError otherwise)."""
        if not self.V_min < self.V_max:
            raise ParameterError(
                f"HelicopterParams needs V_min < V_max, got V_min = {self.V_min} V and "
                f"V_max = {self.V_max} V."
            )

    # ------------------------------------------------------------ 001 eq. 4
    @property
    def J_p(self) -> float:
        """Pitch inertia 2 m_p l_p^2 (001 eq. 4a), kg m^2."""
        return 2.0 * self.m_p * self.l_p**2

    @property
    def J_e(self) -> float:
        """Elevation inertia m_c l_c^2 + 2 m_p l_h^2 (001 eq. 4b), kg m^2."""
        return self.m_c * self.l_c**2 + 2.0 * self.m_p * self.l_h**2

    @property
    def J_lambda(self) -> float:
        """Travel inertia m_c l_c^2 + 2 m_p (l_h^2 + l_p^2) (001 eq. 4c), kg m^2."""
        return self.m_c * self.l_c**2 + 2.0 * self.m_p * (self.l_h**2 + self.l_p**2)

    # ------------------------------------------------------------ 001 eq. 8
    @property
    def L1(self) -> float:
        """l_p K_f (001 eq. 8a), N m / V."""
        return self.l_p * self.K_f

    @property
    def L2(self) -> float:
        """g (m_c l_c - 2 m_p l_h) (001 eq. 8b), N m (negative: the head outweighs)."""
        return self.g * (self.m_c * self.l_c - 2.0 * self.m_p * self.l_h)

    @property
    def L3(self) -> float:
        """K_f l_h (001 eq. 8c), N m / V."""
        return self.K_f * self.l_h

    @property
    def L4(self) -> float:
        """-K_f l_h (001 eq. 8d), N m / V."""
        return -self.K_f * self.l_h

    @property
    def V_s_trim(self) -> float:
        """Voltage sum holding the arm level at p = e = 0: V_s* = -L2 / L3 (001 eq. 11), V."""
        return -self.L2 / self.L3


def helicopter_derivatives(
    x: Sequence[Any], u: Sequence[Any], d: Sequence[Any], prm: Sequence[float]
) -> tuple[Any, ...]:
    """``ẋ`` of :meth:`Helicopter3DOF.f` as a 6-tuple: the one source of the dynamics.

    Element by element (floats, or arrays that broadcast): the NumPy ``f`` calls it with
    the columns of its arrays, the compiled kernel (:mod:`rotorlab.models.kernels`)
    compiles it for scalars, so both evaluate the same expressions in the same order.
    ``x = (p, p_dot, e, e_dot, lam, lam_dot)`` [rad, rad/s], ``u = (V_f, V_b)`` [V],
    ``d`` unused (the rig has no disturbance inputs; empty), ``prm = (L1, L2, L3, L4,
    J_p, J_e, J_lambda)`` (001 eq. 8 and 4)::

        p''   = (L1 / J_p) V_d
        e''   = (L2 cos(e) + L3 V_s cos(p)) / J_e
        lam'' = (L4 / J_lambda) V_s cos(e) sin(p),     V_s = V_f + V_b, V_d = V_f - V_b
    """
    l1, l2, l3, l4, j_p, j_e, j_lam = prm
    pitch, elev = x[0], x[2]
    v_s = u[0] + u[1]
    v_d = u[0] - u[1]
    return (
        x[1],
        (l1 / j_p) * v_d,
        x[3],
        (l2 * np.cos(elev) + l3 * v_s * np.cos(pitch)) / j_e,
        x[5],
        (l4 / j_lam) * v_s * np.cos(elev) * np.sin(pitch),
    )


class Helicopter3DOF(Model):
    """The 3-DOF lab helicopter of reference 001 (equations 9a-9c).

    Parameters
    ----------
    params : HelicopterParams, optional
        Defaults to 001 table 2.

    Notes
    -----
    States ``(p, p_dot, e, e_dot, lam, lam_dot)`` [rad, rad/s], inputs ``(V_f, V_b)`` [V]
    bounded by ``[V_min, V_max]`` each, outputs ``(p, e, lam)`` [rad]. No disturbance
    inputs. ``f`` and ``h`` accept any leading batch dimensions and complex arrays (so
    complex-step linearization is exact).
    """

    states: ClassVar[tuple[str, ...]] = ("p", "p_dot", "e", "e_dot", "lam", "lam_dot")
    inputs: ClassVar[tuple[str, ...]] = ("V_f", "V_b")
    outputs: ClassVar[tuple[str, ...]] = ("p", "e", "lam")
    disturbances: ClassVar[tuple[str, ...]] = ()
    params_type: ClassVar[type[Params]] = HelicopterParams
    units: ClassVar[dict[str, str]] = {
        **dict.fromkeys(("p", "e", "lam"), "rad"),
        **dict.fromkeys(("p_dot", "e_dot", "lam_dot"), "rad/s"),
        **dict.fromkeys(("V_f", "V_b"), "V"),
    }
    params: HelicopterParams

    def __init__(self, params: HelicopterParams | None = None) -> None:
        super().__init__(params)

    @property
    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Each motor voltage in ``[V_min, V_max]`` volts."""
        p = self.params
        return np.full(2, p.V_min), np.full(2, p.V_max)

    # ------------------------------------------------------------------ dynamics
    def f(
        self,
        x: ArrayLike,
        u: ArrayLike,
        d: ArrayLike | None = None,
        p: Params | None = None,
    ) -> np.ndarray:
        """State derivative (001 eq. 9), shape ``broadcast(x[..., 0], u[..., 0]) + (6,)``.

        Parameters
        ----------
        x : array_like, shape (..., 6)
            ``(p, p_dot, e, e_dot, lam, lam_dot)`` [rad, rad/s].
        u : array_like, shape (..., 2)
            ``(V_f, V_b)`` [V], not clipped here.
        d : None or empty array
            The model has no disturbance inputs; a non-empty ``d`` raises DimensionError.
        p : HelicopterParams, optional
            Defaults to the model's parameters.
        """
        prm = self.resolve_params(p)
        xa = batch_array("x", x, 6)
        ua = batch_array("u", u, 2)
        self.check_no_disturbance(d)
        shape = np.broadcast_shapes(xa.shape[:-1], ua.shape[:-1])
        parts = helicopter_derivatives(
            tuple(np.moveaxis(xa, -1, 0)),
            tuple(np.moveaxis(ua, -1, 0)),
            (),
            self.kernel_params(prm),
        )
        out = np.empty((*shape, 6), dtype=np.result_type(xa, ua))
        for i, v in enumerate(parts):
            out[..., i] = v
        return out

    def kernel_params(self, p: Params | None = None) -> tuple[float, ...]:
        """The parameters of :func:`helicopter_derivatives` (the kernel's ``p[0]``).

        ``(L1, L2, L3, L4, J_p, J_e, J_lambda)``: 001's lumped constants (eq. 8, N m/V and
        N m) and inertias (eq. 4, kg m²) of :class:`HelicopterParams`.
        """
        pp = self.resolve_params(p)
        return (pp.L1, pp.L2, pp.L3, pp.L4, pp.J_p, pp.J_e, pp.J_lambda)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled right-hand side (:mod:`rotorlab.models.kernels`), same expressions."""
        return rig_kernel(self, "helicopter_rhs", self.kernel_params())

    def h(self, x: ArrayLike, u: ArrayLike, p: Params | None = None) -> np.ndarray:
        """Measured angles ``(p, e, lam)``, shape ``x.shape[:-1] + (3,)``."""
        self.resolve_params(p)
        xa = batch_array("x", x, 6)
        batch_array("u", u, 2)
        return xa[..., [0, 2, 4]]

    # ------------------------------------------------------------------ voltages
    @staticmethod
    def to_sum_difference(u: ArrayLike) -> np.ndarray:
        """(V_f, V_b) -> (V_s, V_d) = (V_f + V_b, V_f - V_b) (001 eq. 2), last axis."""
        ua = batch_array("u", u, 2)
        return np.stack([ua[..., 0] + ua[..., 1], ua[..., 0] - ua[..., 1]], axis=-1)

    @staticmethod
    def from_sum_difference(v: ArrayLike) -> np.ndarray:
        """(V_s, V_d) -> (V_f, V_b) = ((V_s + V_d)/2, (V_s - V_d)/2), last axis."""
        va = batch_array("v", v, 2)
        return np.stack([0.5 * (va[..., 0] + va[..., 1]), 0.5 * (va[..., 0] - va[..., 1])], axis=-1)

    @staticmethod
    def sum_difference_inputs(sys: StateSpace) -> StateSpace:
        """Re-express a linearization with inputs (V_f, V_b) in 001's inputs (V_s, V_d).

        ``B_sd = B_fb M`` and ``D_sd = D_fb M`` with ``M = [[1/2, 1/2], [1/2, -1/2]]``
        (u_fb = M v_sd), so ``B_sd[:, 0]`` is the response to V_s and ``B_sd[:, 1]``
        to V_d, as in 001 eq. 17. The state and output names are kept.
        """
        if sys.inputs != Helicopter3DOF.inputs:
            raise DimensionError(
                f"sum_difference_inputs needs a system with inputs {Helicopter3DOF.inputs}, "
                f"got {sys.inputs}; linearize Helicopter3DOF without disturbances first."
            )
        m = SUM_DIFF_TO_FRONT_BACK
        return sys.replace(B=sys.B @ m, D=sys.D @ m, inputs=("V_s", "V_d"))

    # ------------------------------------------------------------------ helpers
