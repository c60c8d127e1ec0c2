"""The rotational wheel (double) pendulum of reference 002.

Model (002 eq. 1.3), a compound first arm (inertia J1 about the pivot O, centre of mass
at L1) carrying at distance d a second arm modelled as a point mass m2 at L2::

    H(q) q'' + K(q, q') q' + G(q) = B_bar u,    q = (alpha, beta)

    H = [[J1 + m2 d^2,            m2 d L2 cos(alpha - beta)],
         [m2 d L2 cos(alpha - beta), m2 L2^2              ]]
    K = [[c1,                              m2 d L2 beta_dot sin(alpha - beta)],
         [-m2 d L2 alpha_dot sin(alpha - beta), c2                          ]]
    G = [(L1 m1 + d m2) g sin(alpha), m2 g L2 sin(beta)],   B_bar = [1, 0]

alpha and beta are both measured from the downward vertical, anticlockwise positive
(002 fig. 1.1); beta is the absolute angle of the second arm, not relative to the
first. State order (002 sect. 1.2): ``x = (alpha, beta, alpha_dot, beta_dot)``; input the
motor torque ``u`` in N m with ``|u| <= u_max = 1`` (002 sect. 4.2); outputs
``y = (alpha, beta)`` (002 eq. 1.12). Disturbances ``d = (tau_alpha, tau_beta)`` [N m]:
generalized torques on the two coordinates, added to the right-hand side
(``H q'' + K q' + G = B_bar u + d``); ``tau_beta`` is a push on the second arm, 002's
"external (by human) disturbance to the second arm" (sect. 5), ``tau_alpha`` a torque
disturbance on the first arm.

Default parameters: 002 prints the final grey-box identification (sect. 2.6) only as the
matrices A0, B0 of eq. 2.3 (the linearization 1.8 at the hanging equilibrium). Solving
eq. 1.8 for the parameters that reproduce all ten printed entries (with J1 = m1 L1^2 as
in sect. 2.5, and d = 0.1 m, which a fit with d free returns as 0.10002 m) gives the
defaults below; the linearization of this model at "down-down" reproduces every entry of
eq. 2.3 to 1.3e-4 relative (its 4 printed digits plus the 5-digit defaults). The
preliminary values of sect. 2.2 and 2.5 (L1 = 0.1187 m, m1 = 0.2936 kg, c1 = 0.2377 N m s,
L2 = 0.089 m, c2/m2 = 0.0038, m2 = 0.02 kg), which 002 uses only as initial guesses, are
:meth:`WheelPendulumParams.initial_estimates`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import InvalidOptionError, ParameterError
from rotorlab.models.base import Model, Params, batch_array, param, rig_kernel

if TYPE_CHECKING:
    from rotorlab.modeling.trim import OperatingPoint

__all__ = [
    "DATA_FILE",
    "EQUILIBRIA",
    "WheelPendulum",
    "WheelPendulumParams",
    "wheel_pendulum_derivatives",
]

#: The default parameters as TOML (``Params.from_toml(DATA_FILE)`` equals the defaults).
DATA_FILE = Path(__file__).parent / "data" / "pendulum.toml"

_EQ23 = "002 eq. 2.3 (final identification, sect. 2.6) solved through eq. 1.8"

#: The four equilibria of 002 sect. 1.2: name -> (alpha, beta). "down"/"up" describe the
#: first arm, then the second; 002 calls them case 1..4 (eq. 1.8-1.11).
EQUILIBRIA: Mapping[str, tuple[float, float]] = MappingProxyType(
    {
        "down-down": (0.0, 0.0),
        "up-down": (math.pi, 0.0),
        "down-up": (0.0, math.pi),
        "up-up": (math.pi, math.pi),
    }
)
_CASES: Mapping[str, str] = MappingProxyType(
    {"case 1": "down-down", "case 2": "up-down", "case 3": "down-up", "case 4": "up-up"}
)


@dataclasses.dataclass(frozen=True)
class WheelPendulumParams(Params):
    """Parameters of the wheel pendulum (002 table 1.1 symbols, SI units).

    ``J1`` is the inertia of the first arm about its pivot; ``c1`` and ``c2`` are the
    viscous damping coefficients of the Rayleigh function D = (c1 alpha_dot^2 +
    c2 beta_dot^2)/2 (zero is allowed: the undamped pendulum).
    """

    d: float = param(
        0.1,
        unit="m",
        source="assumed: 002 prints no value; eq. 2.3 implies d/L2 = 1.0975 and fitting all "
        "its entries with d free gives d = 0.10002 m, so the identification held d = 0.1 m",
        description="distance from the pivot O to the second joint B",
        positive=True,
    )
    L1: float = param(
        0.12690,
        unit="m",
        source=_EQ23 + " with J1 = m1 L1^2 (sect. 2.5; preliminary 0.1187 m)",
        description="distance from O to the centre of mass of the first arm",
        positive=True,
    )
    L2: float = param(
        0.091120,
        unit="m",
        source=_EQ23 + " (drop test sect. 2.2: 0.089 m)",
        description="distance from B to the point mass of the second arm",
        positive=True,
    )
    m1: float = param(
        0.20782,
        unit="kg",
        source=_EQ23 + " with J1 = m1 L1^2 (sect. 2.5; preliminary 0.2936 kg)",
        description="mass of the first arm",
        positive=True,
    )
    m2: float = param(
        0.0076117,
        unit="kg",
        source=_EQ23 + " (initial guess sect. 2.6: 0.02 kg)",
        description="point mass of the second arm",
        positive=True,
    )
    J1: float = param(
        0.0033467,
        unit="kg m^2",
        source=_EQ23 + ": 1/B0[2] = 1/298.8, equal to m1 L1^2 as in sect. 2.5",
        description="inertia of the first arm about the pivot O",
        positive=True,
    )
    c1: float = param(
        0.21455,
        unit="N m s",
        source=_EQ23 + ": -A0[2,2]/B0[2] (sect. 2.5: 0.2377 N m s)",
        description="viscous damping of the first joint",
        minimum=0.0,
    )
    c2: float = param(
        5.5104e-6,
        unit="N m s",
        source=_EQ23 + " (drop test sect. 2.2: c2/m2 = 0.0038)",
        description="viscous damping of the second joint",
        minimum=0.0,
    )
    g: float = param(9.81, unit="m/s^2", source="002 table 1.1 (g)", positive=True)
    u_max: float = param(
        1.0,
        unit="N m",
        source="002 sect. 4.2: u in [-1, 1]",
        description="torque limit |u| <= u_max",
        positive=True,
    )

    def check(self) -> None:
        """Cross-field check: ``J1 >= m1 L1^2`` (parallel-axis theorem; else ParameterError)."""
        # Parallel-axis theorem: the inertia about O is at least m1 L1^2. The slack covers
        # the 5-significant-digit rounding of the defaults.
        if self.J1 < self.m1 * self.L1**2 * (1.0 - 1e-3):
            raise ParameterError(
                f"WheelPendulumParams: J1 = {self.J1} kg m^2 is below m1 L1^2 = "
                f"{self.m1 * self.L1**2:.6g} kg m^2, impossible for an arm pivoting at O "
                "(parallel-axis theorem); increase J1 or reduce m1, L1."
            )

    @classmethod
    def initial_estimates(cls) -> WheelPendulumParams:
        """The preliminary values of 002 sect. 2.2 and 2.5 (its PEM initial guesses).

        L1 = 0.1187 m, m1 = 0.2936 kg, c1 = 0.2377 N m s (sect. 2.5), L2 = 0.089 m and
        c2/m2 = 0.0038 (drop test, sect. 2.2), m2 = 0.02 kg (sect. 2.6), J1 = m1 L1^2
        (sect. 2.5), d = 0.1 m (assumed, as for the defaults).
        """
        m1, l1, m2 = 0.2936, 0.1187, 0.02
        return cls(d=0.1, L1=l1, L2=0.089, m1=m1, m2=m2, J1=m1 * l1**2, c1=0.2377, c2=0.0038 * m2)


def wheel_pendulum_derivatives(
    x: Sequence[Any], u: Sequence[Any], d: Sequence[Any], prm: Sequence[float]
) -> tuple[Any, ...]:
    """``ẋ`` of :meth:`WheelPendulum.f` as a 4-tuple: the one source of the dynamics.

    Element by element (floats, or arrays that broadcast): the NumPy ``f`` calls it with
    the columns of its arrays, the compiled kernel (:mod:`rotorlab.models.kernels`)
    compiles it for scalars, so both evaluate the same expressions in the same order.
    ``x = (alpha, beta, alpha_dot, beta_dot)`` [rad, rad/s], ``u = (u,)`` [N m],
    ``d = (tau_alpha, tau_beta)`` [N m], ``prm = (d, L1, L2, m1, m2, J1, c1, c2, g)``
    (:class:`WheelPendulumParams`; ``d`` there is the arm length). Solves 002 eq. 1.3,
    ``H(q) q'' = B_bar u + d - K(q, q') q' - G(q)``, by Cramer's rule.
    """
    arm, l1, l2, m1, m2, j1, c1, c2, g = prm
    alpha, beta, a_dot, b_dot = x[0], x[1], x[2], x[3]
    m2dl2 = m2 * arm * l2
    s = np.sin(alpha - beta)
    c = np.cos(alpha - beta)
    h11 = j1 + m2 * arm**2
    h12 = m2dl2 * c
    h22 = m2 * l2**2
    # right-hand side B_bar u + d - K q_dot - G
    r1 = u[0] - c1 * a_dot - m2dl2 * b_dot**2 * s - (l1 * m1 + arm * m2) * g * np.sin(alpha) + d[0]
    r2 = m2dl2 * a_dot**2 * s - c2 * b_dot - m2 * g * l2 * np.sin(beta) + d[1]
    det = h11 * h22 - h12 * h12
    return (
        a_dot,
        b_dot,
        (h22 * r1 - h12 * r2) / det,
        (h11 * r2 - h12 * r1) / det,
    )


class WheelPendulum(Model):
    """The rotational wheel pendulum of reference 002 (eq. 1.3 with viscous damping).

    Parameters
    ----------
    params : WheelPendulumParams, optional
        Defaults to the final identification of 002 (eq. 2.3); see the module notes.

    Notes
    -----
    States ``(alpha, beta, alpha_dot, beta_dot)`` [rad, rad/s], input ``u`` [N m] with
    ``|u| <= u_max``, outputs ``(alpha, beta)``, disturbances ``(tau_alpha, tau_beta)``
    [N m] (generalized torques on alpha and beta). ``f`` and ``h``
    accept any leading batch dimensions and complex arrays (complex-step safe).
    """

    states: ClassVar[tuple[str, ...]] = ("alpha", "beta", "alpha_dot", "beta_dot")
    inputs: ClassVar[tuple[str, ...]] = ("u",)
    outputs: ClassVar[tuple[str, ...]] = ("alpha", "beta")
    disturbances: ClassVar[tuple[str, ...]] = ("tau_alpha", "tau_beta")
    params_type: ClassVar[type[Params]] = WheelPendulumParams
    units: ClassVar[dict[str, str]] = {
        **dict.fromkeys(("alpha", "beta"), "rad"),
        **dict.fromkeys(("alpha_dot", "beta_dot"), "rad/s"),
        **dict.fromkeys(("u", "tau_alpha", "tau_beta"), "N m"),
    }
    params: WheelPendulumParams

    def __init__(self, params: WheelPendulumParams | None = None) -> None:
        super().__init__(params)

    @property
    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``-u_max <= u <= u_max`` (N m)."""
        return np.array([-self.params.u_max]), np.array([self.params.u_max])

    # ------------------------------------------------------------------ dynamics
    def f(
        self,
        x: ArrayLike,
        u: ArrayLike,
        d: ArrayLike | None = None,
        p: Params | None = None,
    ) -> np.ndarray:
        """State derivative (002 eq. 1.4): ``(q_dot, H^-1 (B_bar u + d - K q_dot - G))``.

        Parameters
        ----------
        x : array_like, shape (..., 4)
            ``(alpha, beta, alpha_dot, beta_dot)`` [rad, rad/s].
        u : array_like, shape (..., 1)
            Motor torque [N m] on the first arm (not clipped here).
        d : array_like, shape (..., 2), optional
            ``(tau_alpha, tau_beta)`` [N m], generalized torques on alpha and beta;
            zeros when omitted.
        p : WheelPendulumParams, optional
            Defaults to the model's parameters.
        """
        prm = self.resolve_params(p)
        xa = batch_array("x", x, 4)
        ua = batch_array("u", u, 1)
        shape = np.broadcast_shapes(xa.shape[:-1], ua.shape[:-1])
        if d is None:
            dc: tuple[Any, ...] = (0.0, 0.0)
        else:
            da = batch_array("d", d, 2)
            shape = np.broadcast_shapes(shape, da.shape[:-1])
            dc = tuple(np.moveaxis(da, -1, 0))
        parts = wheel_pendulum_derivatives(
            tuple(np.moveaxis(xa, -1, 0)),
            tuple(np.moveaxis(ua, -1, 0)),
            dc,
            self.kernel_params(prm),
        )
        out = np.empty((*shape, 4), dtype=np.result_type(xa, ua, *dc))
        for i, v in enumerate(parts):
            out[..., i] = v
        return out

    def kernel_params(self, p: Params | None = None) -> tuple[float, ...]:
        """The parameters of :func:`wheel_pendulum_derivatives` (the kernel's ``p[0]``).

        ``(d, L1, L2, m1, m2, J1, c1, c2, g)`` of :class:`WheelPendulumParams`, SI units.
        """
        pp = self.resolve_params(p)
        return (pp.d, pp.L1, pp.L2, pp.m1, pp.m2, pp.J1, pp.c1, pp.c2, pp.g)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled right-hand side (:mod:`rotorlab.models.kernels`), same expressions."""
        return rig_kernel(self, "wheel_pendulum_rhs", self.kernel_params())

    def h(self, x: ArrayLike, u: ArrayLike, p: Params | None = None) -> np.ndarray:
        """Measured angles ``(alpha, beta)`` (002 eq. 1.12), shape ``x.shape[:-1] + (2,)``."""
        self.resolve_params(p)
        xa = batch_array("x", x, 4)
        batch_array("u", u, 1)
        return xa[..., :2].copy()

    # ------------------------------------------------------------------ structure
    def mass_matrix(self, q: ArrayLike, p: Params | None = None) -> np.ndarray:
        """H(q) of 002 eq. 1.3, shape ``q.shape[:-1] + (2, 2)``."""
        prm = self.resolve_params(p)
        qa = batch_array("q", q, 2)
        c = np.cos(qa[..., 0] - qa[..., 1])
        h11 = np.broadcast_to(prm.J1 + prm.m2 * prm.d**2, c.shape)
        h12 = prm.m2 * prm.d * prm.L2 * c
        h22 = np.broadcast_to(prm.m2 * prm.L2**2, c.shape)
        return np.stack([np.stack([h11, h12], -1), np.stack([h12, h22], -1)], -2)

    def energy(self, x: ArrayLike, p: Params | None = None) -> np.ndarray:
        """Total mechanical energy T + V (002 sect. 1.1) in J, shape ``x.shape[:-1]``.

        ``T = J1 alpha_dot^2 / 2 + m2 |r_dot|^2 / 2`` and ``V = -m1 g L1 cos(alpha)
        - m2 g (d cos(alpha) + L2 cos(beta))``; constant along undamped, unforced motion.
        """
        prm = self.resolve_params(p)
        xa = batch_array("x", x, 4)
        alpha, beta, a_dot, b_dot = np.moveaxis(xa, -1, 0)
        rr = (
            prm.d**2 * a_dot**2
            + prm.L2**2 * b_dot**2
            + 2.0 * prm.d * prm.L2 * a_dot * b_dot * np.cos(alpha - beta)
        )
        kinetic = 0.5 * prm.J1 * a_dot**2 + 0.5 * prm.m2 * rr
        potential = -prm.m1 * prm.g * prm.L1 * np.cos(alpha) - prm.m2 * prm.g * (
            prm.d * np.cos(alpha) + prm.L2 * np.cos(beta)
        )
        return kinetic + potential

    def equilibrium(self, name: str) -> OperatingPoint:
        """One of the four equilibria of 002 sect. 1.2, with u = 0.

        Parameters
        ----------
        name : str
            ``"down-down"`` (alpha, beta) = (0, 0), ``"up-down"`` (pi, 0), ``"down-up"``
            (0, pi) or ``"up-up"`` (pi, pi) (first arm, then second); 002's names
            ``"case 1"`` ... ``"case 4"`` (eq. 1.8-1.11) are accepted too.
        """
        from rotorlab.modeling.trim import operating_point

        key = _CASES.get(name, name)
        if key not in EQUILIBRIA:
            raise InvalidOptionError(
                f"unknown wheel-pendulum equilibrium {name!r}; choose one of "
                f"{sorted(EQUILIBRIA)} or {sorted(_CASES)}."
            )
        alpha, beta = EQUILIBRIA[key]
        return operating_point(self, [alpha, beta, 0.0, 0.0], [0.0], label=key)

    # ------------------------------------------------------------------ helpers
