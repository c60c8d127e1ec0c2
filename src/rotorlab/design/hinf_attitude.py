"""Nonlinear H-infinity attitude design of reference 003 (sect. 3.3; Ortega et al. 2005).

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

The runtime law is :class:`rotorlab.laws.NonlinearHinfAttitude`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import finite_number
from rotorlab.errors import ParameterError

__all__ = ["HinfAttitudeDesign", "hinf_attitude_design"]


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
