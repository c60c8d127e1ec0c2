"""Nonlinear H-infinity attitude law of reference 003 (sect. 3.3; Ortega et al. 2005).

The inner loop of 003's cascade: the PID-like computed-torque law
``τ_η = M η̈_r + C η̇ - M (K_D ė + K_P e + K_I ε)`` on the Euler-Lagrange rotational
dynamics ``M(η) η̈ + C(η, η̇) η̇ = τ_η + τ_ηd``, ``e = η - η_r``, ``ε = ∫ e dt``, with
the gains of :func:`rotorlab.design.hinf_attitude_design` (the closed-form solution of
003's HJBI matrix conditions, derived in :mod:`rotorlab.design.hinf_attitude`).

Torques: the law computes the generalized torques ``τ_η``; the body torques are
``τ = W_η⁻ᵀ τ_η`` (003 identifies the two, true at ``η = 0`` only; see
:meth:`rotorlab.models.Quadrotor6DOF.generalized_torques`).

Signals: measurement ``y`` (12) Quadrotor6DOF's state (or estimate); reference ``r``
(3) ``(phi_r, theta_r, psi_r)`` rad, with ``η̇_r = η̈_r = 0`` (the references of 003's
outer loop are piecewise constant); command (3) body torques ``(tau_x, tau_y, tau_z)``
N m. State: ``ε`` (rad s), integrated by Euler with the law period. The yaw error is
wrapped to ``(-π, π]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.design.hinf_attitude import HinfAttitudeDesign
from rotorlab.errors import ParameterError
from rotorlab.laws.base import positive_seconds, signal

__all__ = ["HinfAttitudeState", "NonlinearHinfAttitude"]


class HinfAttitudeState(NamedTuple):
    """State of :class:`NonlinearHinfAttitude`: the attitude-error integral ε (rad s)."""

    integral: np.ndarray


@dataclass(frozen=True, eq=False)
class NonlinearHinfAttitude:
    """003's nonlinear H∞ attitude law (module docstring): state, (φr, θr, ψr) -> torques.

    Parameters
    ----------
    model : Quadrotor6DOF
        Gives ``M(η)`` and ``C(η, η̇)`` (its parameters are what the law assumes).
    design : HinfAttitudeDesign
        From :func:`rotorlab.design.hinf_attitude_design`.
    dt : float
        Law period, s (the Euler step of the integral).
    """

    model: Any
    design: HinfAttitudeDesign
    dt: float

    def __post_init__(self) -> None:
        for attr in ("inertia_matrix", "coriolis_matrix", "rate_matrix"):
            if not callable(getattr(self.model, attr, None)):
                raise ParameterError(
                    f"NonlinearHinfAttitude needs a model with {attr}() (Quadrotor6DOF), "
                    f"got {type(self.model).__name__}."
                )
        if not isinstance(self.design, HinfAttitudeDesign):
            raise ParameterError("design must come from rotorlab.design.hinf_attitude_design().")
        object.__setattr__(self, "dt", positive_seconds("dt", self.dt))

    @property
    def nin(self) -> int:
        """12: Quadrotor6DOF's state."""
        return 12

    @property
    def nref(self) -> int:
        """3: roll, pitch, yaw references."""
        return 3

    @property
    def nout(self) -> int:
        """3: body torques."""
        return 3

    def init(self) -> HinfAttitudeState:
        """Zero integral."""
        return HinfAttitudeState(np.zeros(3))

    def generalized_torque(
        self,
        eta: ArrayLike,
        eta_dot: ArrayLike,
        e: ArrayLike,
        e_dot: ArrayLike,
        eps: ArrayLike,
        eta_ddot_r: ArrayLike | None = None,
    ) -> np.ndarray:
        """``τ_η = M η̈_r + C η̇ - M (t2/t1 ė + t3/t1 e) - (C + I/ωu²)(ė + t2/t1 e + t3/t1 ε)``.

        The same as ``M η̈_r + C η̇ - M (K_D ė + K_P e + K_I ε)`` without inverting M.
        """
        d = self.design
        eta = np.asarray(eta, dtype=float)
        eta_dot = np.asarray(eta_dot, dtype=float)
        e, e_dot, eps = (np.asarray(v, dtype=float) for v in (e, e_dot, eps))
        M = self.model.inertia_matrix(eta)
        C = self.model.coriolis_matrix(eta, eta_dot)
        a, b = d.kd_ratio, d.kp_ratio
        v = e_dot + a * e + b * eps
        tau = (
            np.einsum("...ij,...j->...i", C, eta_dot - v)
            - np.einsum("...ij,...j->...i", M, a * e_dot + b * e)
            - v / d.omega_u**2
        )
        if eta_ddot_r is not None:
            tau = tau + np.einsum("...ij,...j->...i", M, np.asarray(eta_ddot_r, dtype=float))
        return tau

    def euler_rates(self, eta: ArrayLike, omega: ArrayLike) -> np.ndarray:
        """``η̇ = W_η⁻¹ ω`` (003 eq. 4), shape (..., 3)."""
        W = self.model.rate_matrix(eta)
        return np.linalg.solve(W, np.asarray(omega, dtype=float)[..., None])[..., 0]

    def step(
        self, state: HinfAttitudeState, y: np.ndarray, r: np.ndarray
    ) -> tuple[np.ndarray, HinfAttitudeState]:
        """Body torques for state ``y`` (..., 12) and attitude reference ``r`` (..., 3)."""
        y = signal("NonlinearHinfAttitude", "y", y, 12, "Quadrotor6DOF's state")
        r = signal("NonlinearHinfAttitude", "r", r, 3, "phi_r, theta_r, psi_r")
        eta = y[..., 6:9]
        W = self.model.rate_matrix(eta)
        eta_dot = np.linalg.solve(W, y[..., 9:12, None])[..., 0]
        e = eta - r
        e[..., 2] = np.remainder(e[..., 2] + np.pi, 2.0 * np.pi) - np.pi
        tau_eta = self.generalized_torque(eta, eta_dot, e, eta_dot, state.integral)
        tau = np.linalg.solve(np.swapaxes(W, -1, -2), tau_eta[..., None])[..., 0]
        return tau, HinfAttitudeState(state.integral + self.dt * e)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled step (:func:`rotorlab.laws.cascade_kernels.hinf_attitude_step`), the
        same expressions; ``M``, ``C`` and ``W_η`` of a :class:`~rotorlab.models.Quadrotor6DOF`."""
        from rotorlab.models import Quadrotor6DOF
        from rotorlab.sim.kernels import Kernel, state_rows

        if not isinstance(self.model, Quadrotor6DOF):
            return (
                f"its model {type(self.model).__name__} has no compiled M(eta), C(eta, eta_dot) "
                "(the kernel writes Quadrotor6DOF's)"
            )
        p, d = self.model.params, self.design
        data = (
            float(p.Ixx),
            float(p.Iyy),
            float(p.Izz),
            float(d.kd_ratio),
            float(d.kp_ratio),
            float(d.omega_u),
            float(self.dt),
        )
        return Kernel(
            functions={"step": "rotorlab.laws.cascade_kernels:hinf_attitude_step"},
            data=data,
            state=state_rows(ctx.n_runs, self.init().integral),
            label="NonlinearHinfAttitude",
        )
