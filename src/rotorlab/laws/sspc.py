"""E-SSPC: reference 003's error-model state-space predictive position controller (sect. 3.2).

The outer loop of 003's cascade. It drives the translational error of the quadrotor
with respect to a *virtual reference vehicle* to zero and hands the inner attitude loop
a thrust and roll / pitch references.

Virtual reference vehicle (003 eq. 17)
    The reference vehicle flies ``(p_r, v_r, a_r)`` without disturbance, so its inputs are
    ``U1r = m (a_zr + g)``, ``u_xr = a_xr m / U1r``, ``u_yr = a_yr m / U1r``.

Error model with integral states (003 eq. 19-20), Euler-discretized with step ``dt``
    Per axis ``i`` in (x, y, z) the error state is ``(e_i, ė_i, ∫e_i)`` with
    ``e_i = p_i - p_ir``, ``ė_i = v_i - v_ir``; Euler gives ``A_i = [[1, dt, 0], [0, 1, 0],
    [dt, 0, 1]]`` (003's Ā_z). Two subsystems:

    - altitude, input ``ũ_z = U1 - U1r`` (N): ``B̄_z = (0, dt cosθ cosφ / m, 0)`` (003 eq.
      21), with the measured roll and pitch as time-varying parameters;
    - horizontal, inputs ``ũ_x = u_x - u_xr``, ``ũ_y = u_y - u_yr`` (dimensionless
      directions of the thrust), states ``(e_x, ė_x, ∫e_x, e_y, ė_y, ∫e_y)``,
      ``B̄_xy`` with ``dt U1(k) / m`` in rows 2 and 5 (003 eq. 22), where ``U1(k)`` is
      the thrust the altitude law has just computed (003: "U1 is utilized as a
      time-varying parameter").

Prediction and the unconstrained law (003 eq. 23-30)
    Over the prediction horizon ``N2`` with ``Nu <= N2`` free moves (the moves after
    ``Nu`` are held at the last free one, move blocking), ``X̂ = Φ x_k + Γ Ũ`` with
    ``X̂ = (x̂_{k+1}, ..., x̂_{k+N2})``. The cost ``Σ_{j<N2} x̂_jᵀ Q x̂_j + x̂_{N2}ᵀ P x̂_{N2}
    + Σ_i ũ_iᵀ R ũ_i`` (terminal weight ``P``, 003's ``Ω``) is minimal at
    ``Ũ* = -(Γᵀ Q̄ Γ + R̄)⁻¹ Γᵀ Q̄ Φ x_k`` and the law applies its first move,
    ``ũ_k = -K(k) x_k``. 003 writes the targets ``x̂_r``, ``û_r`` of eq. 25-26 as
    increments of the reference; they are zero here because the error is taken with
    respect to the reference vehicle, which follows its own reference exactly (the
    error model's origin is the target). Since ``B̄`` scales with one scalar per
    subsystem (``b = dt cosθ cosφ / m`` or ``dt U1 / m``), ``Γ = b Γ₀`` and the gain is
    recomputed at every sample from the precomputed ``Γ₀ᵀ Q̄ Γ₀``, ``Γ₀ᵀ Q̄ Φ``.

Constrained variant (``constrained=True``)
    The same cost minimised over the moves with the input bounds of the whole control
    horizon: thrust ``thrust_min <= U1r + ũ_z,i <= thrust_max`` and virtual directions
    ``|u_jr + ũ_j,i| <= sin(max_tilt) / √2`` (j = x, y: the square inscribed in the
    tilt disk, so every move keeps the tilt within ``max_tilt``), solved every sample by
    the MPC law's dense active-set solver (:class:`~rotorlab.laws.DAQPSolver`; the
    Hessian changes with ``b``, so its workspace is set up per solve). The box is always
    feasible (``thrust_min < thrust_max``).

Virtual directions to attitude references (003 eq. 31-32)
    ``ū_x = cφ_r sθ_r cψ + sφ_r sψ``, ``ū_y = cφ_r sθ_r sψ - sφ_r cψ`` are inverted with
    the measured yaw ``ψ``: ``sφ_r = ū_x sψ - ū_y cψ``, ``cφ_r sθ_r = ū_x cψ + ū_y sψ``.
    The directions are clipped so that the tilt stays below ``max_tilt`` (a saturation
    of the reference, not a constraint of the optimisation).

Sign conventions: world z up, gravity ``(0, 0, -g)``; ZYX Euler angles; ``U1`` the total
thrust along body z (N). Errors are measured minus reference, so ``ũ = -K x`` (the
rotorlab sign: ``u = u_eq - K (x - x_eq)``, here with ``u_eq`` the reference vehicle's
input).

Signals
-------
Measurement ``y`` (12): Quadrotor6DOF's full state ``(x, y, z, vx, vy, vz, phi, theta,
psi, p, q, r)`` (or its estimate). Reference ``r`` (10): ``(x_r, y_r, z_r, vx_r, vy_r,
vz_r, ax_r, ay_r, az_r, psi_r)`` in m, m/s, m/s², rad. Command (4): ``(thrust [N],
phi_r, theta_r, psi_r [rad])``. State: the three position-error integrals (m s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.design.sspc import (
    ScaledGain,
    axis_error_model,
    esspc_horizons,
    esspc_weight,
    scaled_gain,
    terminal_weight,
)
from rotorlab.errors import InvalidOptionError, ParameterError
from rotorlab.laws.base import finite_number, positive_seconds, signal

__all__ = [
    "ESSPC",
    "ESSPC_REFERENCES",
    "ESSPCState",
    "esspc_reference_of",
    "tilt_references",
]

#: Reference channels of :class:`ESSPC` (m, m/s, m/s², rad).
ESSPC_REFERENCES = ("x_r", "y_r", "z_r", "vx_r", "vy_r", "vz_r", "ax_r", "ay_r", "az_r", "psi_r")
_MEASURED = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")


def tilt_references(
    ux: ArrayLike, uy: ArrayLike, psi: ArrayLike, max_tilt: float = math.pi / 2
) -> tuple[np.ndarray, np.ndarray]:
    """Roll and pitch references ``(phi_r, theta_r)`` (rad) from 003's virtual directions.

    Inverts 003 eq. 31 at the measured yaw ``psi``: ``sin φ_r = ū_x sψ - ū_y cψ``,
    ``cos φ_r sin θ_r = ū_x cψ + ū_y sψ``. The direction ``(ū_x, ū_y)`` is the horizontal
    part of the unit thrust axis; its length is clipped to ``sin(max_tilt)`` (tilt of
    the body z axis at most ``max_tilt``, radians, ``0 < max_tilt < π/2``), keeping its
    direction.
    """
    ux = np.asarray(ux, dtype=float)
    uy = np.asarray(uy, dtype=float)
    psi = np.asarray(psi, dtype=float)
    smax = math.sin(max_tilt)
    norm = np.hypot(ux, uy)
    scale = np.where(norm > smax, smax / np.maximum(norm, 1e-300), 1.0)
    ux, uy = ux * scale, uy * scale
    sps, cps = np.sin(psi), np.cos(psi)
    sphi = ux * sps - uy * cps
    phi = np.arcsin(np.clip(sphi, -1.0, 1.0))
    theta = np.arcsin(np.clip((ux * cps + uy * sps) / np.cos(phi), -1.0, 1.0))
    return phi, theta


def esspc_reference_of(r: ArrayLike, *, mass: float, g: float) -> np.ndarray:
    """:data:`ESSPC_REFERENCES` (..., 10) from a quadrotor's state-and-input reference.

    ``r = (x_ref (12), u_ref (4))`` in :class:`~rotorlab.models.Quadrotor6DOF`'s order
    (what :class:`rotorlab.planning.CheckpointReference` gives): position, velocity and
    yaw are ``x_ref``'s; the acceleration channel is the specific force of the reference
    thrust minus gravity, ``a = (U1_ref / mass) R(η_ref) e3 - g e3``, with ``R e3 =
    (cφ sθ cψ + sφ sψ, cφ sθ sψ - sφ cψ, cφ cθ)`` (003 eq. 31). For a reference from the
    flatness map (:meth:`~rotorlab.models.Quadrotor6DOF.flat_state_input`, same
    ``mass``) this is the path's acceleration plus ``drag v / mass``: the E-SSPC's
    reference vehicle (003 eq. 17, drag-free) then asks for the thrust the flatness map
    found, drag included. A hover reference (``U1_ref = mass g``, level) gives ``a = 0``.

    Parameters
    ----------
    r : (..., 16) array_like
        ``(x, y, z, vx, vy, vz, phi, theta, psi, p, q, r)`` and ``(thrust, tau_x, tau_y,
        tau_z)`` references (m, m/s, rad, rad/s, N, N m).
    mass : float
        The mass the reference's thrust was computed for, kg (> 0).
    g : float
        Gravity, m/s² (> 0).
    """
    m = finite_number("mass", mass)
    gg = finite_number("g", g)
    if m <= 0.0 or gg <= 0.0:
        raise ParameterError(f"mass and g must be > 0, got mass={m}, g={gg}.")
    rr = signal("esspc_reference_of", "r", r, 16, "x_ref (12) and u_ref (4)")
    phi, theta, psi = rr[..., 6], rr[..., 7], rr[..., 8]
    sph, cph, sth, cth = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    sps, cps = np.sin(psi), np.cos(psi)
    f = rr[..., 12] / m
    a = np.stack(
        [
            f * (cph * sth * cps + sph * sps),
            f * (cph * sth * sps - sph * cps),
            f * (cph * cth) - gg,
        ],
        axis=-1,
    )
    return np.concatenate([rr[..., 0:6], a, rr[..., 8:9]], axis=-1)


class ESSPCState(NamedTuple):
    """State of :class:`ESSPC`: the position-error integrals ``(∫e_x, ∫e_y, ∫e_z)`` (m s)."""

    integral: np.ndarray


@dataclass(frozen=True, eq=False)
class ESSPC:
    """003's E-SSPC position law (module docstring): state -> thrust and attitude references.

    Parameters
    ----------
    mass : float
        Vehicle mass the law assumes, kg (003 table 1: 1.74).
    dt : float
        Sampling time Δt of the error model and of the law, s (003 leaves it open: "small
        enough to retain all the translational errors but also large enough for
        steady-state rotation").
    g : float
        Gravity, m/s² (9.81).
    N2z, Nuz, N2xy, Nuxy : int
        Prediction and control horizons (003 sect. 4.2: 3, 3, 5, 5).
    Qz : (3, 3) array_like
        Weight of ``(e_z, ė_z, ∫e_z)`` (003: diag(1, 0.8, 10)).
    Rz : float
        Weight of ``ũ_z`` (N⁻²) (003: 0.05).
    Qxy : (6, 6) array_like
        Weight of ``(e_x, ė_x, ∫e_x, e_y, ė_y, ∫e_y)`` (003: diag(25, 25, 30, 25, 25, 30)).
    Rxy : (2, 2) array_like
        Weight of ``(ũ_x, ũ_y)`` (003: diag(30, 30)).
    Pz, Pxy : array_like, optional
        Terminal weights (003's ``Ω``: "P ≥ 0", values not given). Default: see
        ``terminal``.
    terminal : {"dare", "stage"}
        Default terminal weight when ``Pz`` / ``Pxy`` are not given: ``"dare"`` (default)
        the stabilizing solution of the discrete Riccati equation of the error model at
        hover (``cosθ cosφ = 1``, ``U1 = m g``; the cost-to-go of the infinite-horizon
        LQR, so the unconstrained E-SSPC equals that LQR at hover); ``"stage"``: the
        stage weight ``Q`` itself.
    thrust_min, thrust_max : float
        Clip of the thrust command, N (default 0 and +inf).
    max_tilt : float
        Largest tilt of the roll / pitch references, rad (default 0.5).
    constrained : bool
        Solve the QP with the thrust and direction bounds (module docstring) instead of
        the closed form (default False: 003's unconstrained law).
    """

    mass: float
    dt: float
    g: float = 9.81
    N2z: int = 3
    Nuz: int = 3
    N2xy: int = 5
    Nuxy: int = 5
    Qz: ArrayLike = (1.0, 0.8, 10.0)
    Rz: float = 0.05
    Qxy: ArrayLike = (25.0, 25.0, 30.0, 25.0, 25.0, 30.0)
    Rxy: ArrayLike = (30.0, 30.0)
    Pz: ArrayLike | None = None
    Pxy: ArrayLike | None = None
    terminal: str = "dare"
    thrust_min: float = 0.0
    thrust_max: float = math.inf
    max_tilt: float = 0.5
    constrained: bool = False
    _z: ScaledGain = field(init=False, repr=False)
    _xy: ScaledGain = field(init=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        mass = finite_number("mass", self.mass)
        g = finite_number("g", self.g)
        if mass <= 0.0 or g <= 0.0:
            raise ParameterError(f"mass and g must be > 0, got mass={mass}, g={g}.")
        dt = positive_seconds("dt", self.dt)
        N2z, Nuz = esspc_horizons(self.N2z, self.Nuz, ("N2z", "Nuz"))
        N2xy, Nuxy = esspc_horizons(self.N2xy, self.Nuxy, ("N2xy", "Nuxy"))
        Qz = esspc_weight("Qz", self.Qz, 3, definite=False, what="altitude error weight")
        Rz = esspc_weight("Rz", self.Rz, 1, definite=True, what="thrust move weight")
        Qxy = esspc_weight("Qxy", self.Qxy, 6, definite=False, what="x-y error weight")
        Rxy = esspc_weight("Rxy", self.Rxy, 2, definite=True, what="x-y move weight")
        if self.terminal not in ("dare", "stage"):
            raise InvalidOptionError(
                f"terminal must be 'dare' (Riccati cost-to-go at hover) or 'stage' (P = Q), "
                f"got {self.terminal!r}."
            )
        a1 = axis_error_model(dt)
        bz0 = np.array([[0.0], [1.0], [0.0]])  # B̄_z / (dt cosθ cosφ / m)
        axy = np.kron(np.eye(2), a1)
        bxy0 = np.kron(np.eye(2), bz0)  # B̄_xy / (dt U1 / m)
        Pz = terminal_weight("Pz", self.Pz, self.terminal, a1, bz0 * dt / mass, Qz, Rz)
        Pxy = terminal_weight("Pxy", self.Pxy, self.terminal, axy, bxy0 * dt * g, Qxy, Rxy)
        lo = finite_number("thrust_min", self.thrust_min)
        hi = float(self.thrust_max)
        if math.isnan(hi) or hi <= lo:
            raise ParameterError(
                f"thrust_max must be above thrust_min, got {self.thrust_max} <= {lo}."
            )
        if not isinstance(self.constrained, (bool, np.bool_)):
            raise ParameterError(f"constrained must be True or False, got {self.constrained!r}.")
        tilt = finite_number("max_tilt", self.max_tilt)
        if not 0.0 < tilt < math.pi / 2:
            raise ParameterError(f"max_tilt must be in (0, pi/2) rad, got {tilt}.")
        for name, v in (
            ("mass", mass),
            ("g", g),
            ("dt", dt),
            ("N2z", N2z),
            ("Nuz", Nuz),
            ("N2xy", N2xy),
            ("Nuxy", Nuxy),
            ("Qz", Qz),
            ("Rz", float(Rz[0, 0])),
            ("Qxy", Qxy),
            ("Rxy", Rxy),
            ("Pz", Pz),
            ("Pxy", Pxy),
            ("thrust_min", lo),
            ("thrust_max", hi),
            ("max_tilt", tilt),
        ):
            set_(self, name, v)
        set_(self, "_z", scaled_gain(a1, bz0, Qz, Rz, Pz, N2z, Nuz))
        set_(self, "_xy", scaled_gain(axy, bxy0, Qxy, Rxy, Pxy, N2xy, Nuxy))

    # ------------------------------------------------------------------ protocol
    @property
    def nin(self) -> int:
        """12: Quadrotor6DOF's state (or its estimate)."""
        return 12

    @property
    def nref(self) -> int:
        """10: position, velocity, acceleration references and the yaw reference."""
        return 10

    @property
    def nout(self) -> int:
        """4: thrust (N) and the roll, pitch, yaw references (rad)."""
        return 4

    @property
    def inputs(self) -> tuple[str, ...]:
        """Names of the measurements."""
        return _MEASURED

    @property
    def references(self) -> tuple[str, ...]:
        """Names of the reference channels."""
        return ESSPC_REFERENCES

    @property
    def outputs(self) -> tuple[str, ...]:
        """Names of the commands."""
        return ("thrust", "phi_r", "theta_r", "psi_r")

    def init(self) -> ESSPCState:
        """Zero integrals."""
        return ESSPCState(np.zeros(3))

    # ------------------------------------------------------------------ gains
    def gain_arrays(self) -> tuple[ScaledGain, ScaledGain]:
        """The altitude and horizontal :class:`ScaledGain` arrays (for code generators);
        ``b = dt cosθ cosφ / m`` and ``b = dt U1 / m``."""
        return self._z, self._xy

    def gain_z(self, tilt_factor: ArrayLike) -> np.ndarray:
        """Altitude gain (..., 1, 3) at ``cosθ cosφ = tilt_factor``: ``ũ_z = -K_z x_z``."""
        return _gain(self._z, self.dt * np.asarray(tilt_factor, dtype=float) / self.mass)

    def gain_xy(self, thrust: ArrayLike) -> np.ndarray:
        """Horizontal gain (..., 2, 6) at thrust ``U1`` (N): ``(ũ_x, ũ_y) = -K_xy x_xy``."""
        return _gain(self._xy, self.dt * np.asarray(thrust, dtype=float) / self.mass)

    def feedforward(self, r: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The reference vehicle's inputs ``(U1r [N], u_xr, u_yr)`` (003 eq. 17)."""
        rr = np.asarray(r, dtype=float)
        U1r = self.mass * (rr[..., 8] + self.g)
        return U1r, rr[..., 6] * self.mass / U1r, rr[..., 7] * self.mass / U1r

    # ------------------------------------------------------------------ step
    def step(
        self, state: ESSPCState, y: np.ndarray, r: np.ndarray
    ) -> tuple[np.ndarray, ESSPCState]:
        """Thrust and attitude references for state ``y`` (..., 12), reference ``r`` (..., 10)."""
        y = signal("ESSPC", "y", y, 12, "Quadrotor6DOF's state x, y, z, vx, ..., r")
        r = signal("ESSPC", "r", r, 10, ", ".join(ESSPC_REFERENCES))
        shape = np.broadcast_shapes(y.shape[:-1], r.shape[:-1], state.integral.shape[:-1])
        y = np.broadcast_to(y, (*shape, 12))
        r = np.broadcast_to(r, (*shape, 10))
        e = y[..., 0:3] - r[..., 0:3]
        ed = y[..., 3:6] - r[..., 3:6]
        ig = np.broadcast_to(state.integral, e.shape)
        U1r, uxr, uyr = self.feedforward(r)
        # altitude subsystem: ũ_z = -K_z (e_z, ė_z, ∫e_z)
        xz = np.stack([e[..., 2], ed[..., 2], ig[..., 2]], axis=-1)
        bz = self.dt * (np.cos(y[..., 7]) * np.cos(y[..., 6])) / self.mass
        if self.constrained:
            lo = self.thrust_min - U1r
            hi = self.thrust_max - U1r
            U1 = U1r + _bounded_moves(self._z, bz, xz, lo[..., None], hi[..., None])[..., 0]
        else:
            kz = _gain(self._z, bz)
            U1 = U1r - np.einsum("...j,...j->...", kz[..., 0, :], xz)
        U1 = np.clip(U1, self.thrust_min, self.thrust_max)
        # horizontal subsystem with the thrust just computed as its parameter
        xxy = np.stack(
            [e[..., 0], ed[..., 0], ig[..., 0], e[..., 1], ed[..., 1], ig[..., 1]], axis=-1
        )
        bxy = self.dt * U1 / self.mass
        if self.constrained:
            s = math.sin(self.max_tilt) / math.sqrt(2.0)
            ur = np.stack([uxr, uyr], axis=-1)
            uxy = _bounded_moves(self._xy, bxy, xxy, -s - ur, s - ur)
        else:
            kxy = _gain(self._xy, bxy)
            uxy = -np.einsum("...ij,...j->...i", kxy, xxy)
        phi_r, theta_r = tilt_references(
            uxr + uxy[..., 0], uyr + uxy[..., 1], y[..., 8], self.max_tilt
        )
        u = np.stack([U1, phi_r, theta_r, r[..., 9]], axis=-1)
        return u, ESSPCState(ig + self.dt * e)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled unconstrained step (:func:`rotorlab.laws.cascade_kernels.esspc_step`),
        the same expressions; the constrained variant has none (a sentence says why)."""
        from rotorlab.sim.kernels import Kernel, readonly, state_rows

        if self.constrained:
            return (
                "constrained=True solves a box QP whose Hessian b^2 GQG + Rbar changes every "
                "sample; the compiled QP solver (rotorlab.laws.qp_kernels) needs a fixed one"
            )
        z, xy = self._z, self._xy
        data = (
            float(self.mass),
            float(self.g),
            float(self.dt),
            readonly(z.GQG),
            readonly(z.GQP),
            readonly(z.Rbar),
            readonly(xy.GQG),
            readonly(xy.GQP),
            readonly(xy.Rbar),
            float(self.thrust_min),
            float(self.thrust_max),
            float(self.max_tilt),
        )
        return Kernel(
            functions={"step": "rotorlab.laws.cascade_kernels:esspc_step"},
            data=data,
            state=state_rows(ctx.n_runs, self.init().integral),
            label="ESSPC",
        )


# ---------------------------------------------------------------------- helpers
def _gain(parts: ScaledGain, b: np.ndarray) -> np.ndarray:
    """First-move gain ``[(b² Γ₀ᵀQ̄Γ₀ + R̄)⁻¹ b Γ₀ᵀQ̄Φ]_{:m}`` for every ``b`` of a batch."""
    b = np.asarray(b, dtype=float)
    H = (b * b)[..., None, None] * parts.GQG + parts.Rbar
    K = np.linalg.solve(H, b[..., None, None] * parts.GQP)
    return K[..., : parts.m, :]


def _bounded_moves(
    parts: ScaledGain, b: np.ndarray, x: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """First move of ``min ½ Uᵀ (b² GQG + R̄) U + (b GQP x)ᵀ U`` with ``lo <= U_i <= hi``
    for every move i (``lo``, ``hi`` of shape (..., m)), by DAQP, for each batch element."""
    from rotorlab.laws.qp_solvers import DAQPSolver

    m = parts.m
    nU = parts.GQG.shape[0]
    b = np.asarray(b, dtype=float)
    batch = np.broadcast_shapes(b.shape, x.shape[:-1], lo.shape[:-1], hi.shape[:-1])
    b = np.broadcast_to(b, batch)
    x = np.broadcast_to(x, (*batch, x.shape[-1]))
    lo = np.broadcast_to(lo, (*batch, m))
    hi = np.broadcast_to(hi, (*batch, m))
    out = np.empty((*batch, m))
    G = np.zeros((0, nU))
    for idx in np.ndindex(*batch):
        H = (b[idx] * b[idx]) * parts.GQG + parts.Rbar
        f = b[idx] * (parts.GQP @ x[idx])
        upper = np.tile(hi[idx], nU // m)
        lower = np.tile(lo[idx], nU // m)
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(H))):
            out[idx] = np.nan  # a non-finite measurement: the loop reports the NaN command
            continue
        res = DAQPSolver(H, G, upper, lower).solve(f, upper, lower, None)
        out[idx] = res.z[:m] if res.ok else np.nan
    return out
