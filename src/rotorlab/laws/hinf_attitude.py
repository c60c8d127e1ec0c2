"""Nonlinear H-infinity attitude control of reference 003 (sect. 3.3; Ortega et al. 2005).

The inner loop of 003's cascade: a PID-like computed-torque law on the Euler-Lagrange
rotational dynamics ``M(η) η̈ + C(η, η̇) η̇ = τ_η + τ_ηd`` whose gains come from a
closed-form solution of the Hamilton-Jacobi-Bellman-Isaacs (HJBI) inequality.

Error, storage function, control structure
    ``e = η - η_r``, ``ε = ∫ e dt`` and ``x = (ė, e, ε)``. With ``T = (T1, T2, T3)``,
    ``T1 = ρ I`` (003 eq. 50) and ``s = T x = t1 ė + t2 e + t3 ε``, 003's control
    structure (eq. 49) ``τ_η = M η̈_r + C η̇ - T1⁻¹ (M (T2 ė + T3 e) + C s) + T1⁻¹ u``
    turns the plant into ``M ṡ + C s = u + d`` with ``d = ρ τ_ηd`` (eq. 51). The storage
    function of eq. 55, ``V = ½ xᵀ T0ᵀ diag(M, [[Y, X - Y], [X - Y, Z + Y]]) T0 x`` with
    ``T0 = [[T1, T2, T3], [0, I, I], [0, 0, I]]``, expands to
    ``V = ½ sᵀ M s + ½ eᵀ Y e + eᵀ X ε + ½ εᵀ (Z + 2X) ε``; it is positive definite iff
    ``Z - X Y⁻¹ X + 2X > 0`` (003's hypothesis).

Matrix conditions and their solution (003's special case, section 4.2)
    With ``ξ = W (x, u)``, ``WᵀW = diag(Q, R)``, ``Q = diag(ω1², ω2², ω3²) ⊗ I``,
    ``S = 0``, ``R = ωu² I`` and the worst-case ``u = -R⁻¹ s`` (eq. 41 with
    ``gᵀ ∂V/∂x = T x``), ``V`` solves the HJBI equation iff (using ``Ṁ - 2C`` skew)::

        [[0, Y, X], [Y, 2X, Z + 2X], [X, Z + 2X, 0]] + Q - (1/ωu² - 1/γ²) Tᵀ T = 0

    (003's theorem; per axis, all blocks multiples of I). Entry by entry, with
    ``κ = (1/ωu² - 1/γ²)^(-1/2)`` (needs ``γ > ωu``) and ``q = sqrt(ω2² + 2 ω1 ω3)``::

        t1 = ρ = κ ω1,   t2 = κ q,   t3 = κ ω3,
        X = ω1 ω3,   Y = ω1 q,   Z = ω3 q - 2 ω1 ω3

    (003's four Riccati equations for T1, T2, T3, X.) Then ``Z - X Y⁻¹ X + 2X =
    ω3 (ω2² + ω1 ω3) / q > 0`` always.

PID-like law (003 eq. 79-82)
    ``τ_η = M η̈_r + C η̇ - M (K_D ė + K_P e + K_I ε)`` with::

        K_D = (q/ω1) I + M⁻¹ (C + I/ωu²)
        K_P = (ω3/ω1) I + (q/ω1) M⁻¹ (C + I/ωu²)
        K_I = (ω3/ω1) M⁻¹ (C + I/ωu²)

    independent of γ (only the ratios ``t2/t1 = q/ω1``, ``t3/t1 = ω3/ω1`` enter). With
    003's ω1 = 0.1, ω2 = 3, ω3 = 9, ωu = 1.5: ``q/ω1 = 32.863``, ``ω3/ω1 = 90``, and at
    hover (``M = J``, ``C = 0``) for roll (``Ixx = 0.004``): ``K_D = 143.97``,
    ``K_P = 3741.4``, ``K_I = 10000`` (1/s, 1/s², 1/s³); the error dynamics have the
    poles ``-1/(ωu² Ixx) = -111.1`` and the roots of ``λ² + 32.863 λ + 90``:
    ``-29.85`` and ``-3.015`` rad/s.

    Along any trajectory ``dV/dt - ½ (γ² |d|² - |ξ|²) = -½ γ² |d - s/γ²|² <= 0``: the
    L2 gain from ``d`` to ``ξ`` is at most γ (tested numerically).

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

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import ParameterError
from rotorlab.laws.base import finite_number, positive_seconds

__all__ = [
    "HinfAttitudeDesign",
    "HinfAttitudeState",
    "NonlinearHinfAttitude",
    "hinf_attitude_design",
]


@dataclass(frozen=True)
class HinfAttitudeDesign:
    """003's closed-form nonlinear H∞ attitude design (module docstring), per axis scalars.

    Attributes
    ----------
    omega1, omega2, omega3, omega_u : float
        003's weights (``Q = diag(ω1², ω2², ω3²)``, ``R = ωu²``).
    gamma : float
        The attenuation level the storage function certifies (``> omega_u``).
    t1, t2, t3 : float
        ``T = (T1, T2, T3)``, ``T1 = ρ I`` with ``ρ = t1``.
    X, Y, Z : float
        The storage-function matrices (multiples of I).
    """

    omega1: float
    omega2: float
    omega3: float
    omega_u: float
    gamma: float
    t1: float
    t2: float
    t3: float
    X: float
    Y: float
    Z: float

    @property
    def rho(self) -> float:
        """``ρ`` of ``T1 = ρ I``."""
        return self.t1

    @property
    def kd_ratio(self) -> float:
        """``t2 / t1 = sqrt(ω2² + 2 ω1 ω3) / ω1`` (1/s)."""
        return self.t2 / self.t1

    @property
    def kp_ratio(self) -> float:
        """``t3 / t1 = ω3 / ω1`` (1/s²)."""
        return self.t3 / self.t1

    def riccati_residual(self) -> float:
        """Largest entry of the theorem's matrix condition (zero at the solution)."""
        x, y, w = self.X, self.Y, self.Z + 2.0 * self.X
        N = np.array([[0.0, y, x], [y, 2.0 * x, w], [x, w, 0.0]])
        Q = np.diag([self.omega1**2, self.omega2**2, self.omega3**2])
        t = np.array([self.t1, self.t2, self.t3])
        r_eff = 1.0 / self.omega_u**2 - 1.0 / self.gamma**2
        return float(np.max(np.abs(N + Q - r_eff * np.outer(t, t))))

    def gains(self, M: ArrayLike, C: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(K_D, K_P, K_I)`` (..., 3, 3) at inertia ``M`` and Coriolis matrix ``C``."""
        M = np.asarray(M, dtype=float)
        C = np.asarray(C, dtype=float)
        eye = np.eye(M.shape[-1])
        G = np.linalg.solve(M, C + eye / self.omega_u**2)
        return (
            self.kd_ratio * eye + G,
            self.kp_ratio * eye + self.kd_ratio * G,
            self.kp_ratio * G,
        )

    def sliding(self, e_dot: ArrayLike, e: ArrayLike, eps: ArrayLike) -> np.ndarray:
        """``s = T x = t1 ė + t2 e + t3 ε`` (..., 3)."""
        return (
            self.t1 * np.asarray(e_dot, dtype=float)
            + self.t2 * np.asarray(e, dtype=float)
            + self.t3 * np.asarray(eps, dtype=float)
        )

    def storage(self, M: ArrayLike, e_dot: ArrayLike, e: ArrayLike, eps: ArrayLike) -> np.ndarray:
        """003's storage function ``V`` (eq. 55), shape (...)."""
        s = self.sliding(e_dot, e, eps)
        e = np.asarray(e, dtype=float)
        eps = np.asarray(eps, dtype=float)
        sMs = np.einsum("...i,...ij,...j->...", s, np.asarray(M, dtype=float), s)
        return 0.5 * sMs + np.sum(
            0.5 * self.Y * e * e + self.X * e * eps + 0.5 * (self.Z + 2.0 * self.X) * eps * eps,
            axis=-1,
        )

    def cost_rate(self, e_dot: ArrayLike, e: ArrayLike, eps: ArrayLike) -> np.ndarray:
        """``|ξ|² = xᵀ Q x + uᵀ R u`` with the law's ``u = -s/ωu²``, shape (...)."""
        s = self.sliding(e_dot, e, eps)
        q = (
            self.omega1**2 * np.asarray(e_dot, dtype=float) ** 2
            + self.omega2**2 * np.asarray(e, dtype=float) ** 2
            + self.omega3**2 * np.asarray(eps, dtype=float) ** 2
        )
        return np.sum(q + s * s / self.omega_u**2, axis=-1)


def hinf_attitude_design(
    omega1: float = 0.1,
    omega2: float = 3.0,
    omega3: float = 9.0,
    omega_u: float = 1.5,
    *,
    gamma: float = 2.0,
) -> HinfAttitudeDesign:
    """Solve 003's matrix conditions in closed form (module docstring); defaults: 003 sect. 4.2.

    ``gamma`` (> ``omega_u``) fixes ``ρ`` and the storage function; the PID-like gains do
    not depend on it. 003 gives no γ; 2 is the default here.
    """
    w1, w2, w3, wu = (
        finite_number(n, v)
        for n, v in (
            ("omega1", omega1),
            ("omega2", omega2),
            ("omega3", omega3),
            ("omega_u", omega_u),
        )
    )
    g = finite_number("gamma", gamma)
    if min(w1, w2, w3, wu) <= 0.0:
        raise ParameterError(
            f"the weights must be > 0, got omega1={w1}, omega2={w2}, omega3={w3}, omega_u={wu}."
        )
    if g <= wu:
        raise ParameterError(
            f"gamma must exceed omega_u = {wu} (1/omega_u² - 1/gamma² > 0), got gamma={g}."
        )
    kappa = 1.0 / math.sqrt(1.0 / wu**2 - 1.0 / g**2)
    q = math.sqrt(w2**2 + 2.0 * w1 * w3)
    return HinfAttitudeDesign(
        w1, w2, w3, wu, g, kappa * w1, kappa * q, kappa * w3, w1 * w3, w1 * q, w3 * q - 2 * w1 * w3
    )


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
        From :func:`hinf_attitude_design`.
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
            raise ParameterError("design must come from hinf_attitude_design().")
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
        y = np.asarray(y, dtype=float)
        eta = y[..., 6:9]
        W = self.model.rate_matrix(eta)
        eta_dot = np.linalg.solve(W, y[..., 9:12, None])[..., 0]
        e = eta - np.asarray(r, dtype=float)
        e[..., 2] = np.remainder(e[..., 2] + np.pi, 2.0 * np.pi) - np.pi
        tau_eta = self.generalized_torque(eta, eta_dot, e, eta_dot, state.integral)
        tau = np.linalg.solve(np.swapaxes(W, -1, -2), tau_eta[..., None])[..., 0]
        return tau, HinfAttitudeState(state.integral + self.dt * e)
