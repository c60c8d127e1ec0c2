"""Wind: Dryden turbulence (exactly discretized), mean wind, and drag turning it into force.

Dryden turbulence (MIL-F-8785C §3.7 "Atmospheric disturbances", continuous random
turbulence in the Dryden form, restated in MIL-HDBK-1797 appendix A). For a vehicle
moving at airspeed ``V`` through a frozen turbulence field, the temporal one-sided
spectra (rad/s, ``σ² = ∫_0^∞ Φ(ω) dω``) are::

    Φ_u(ω) = σ_u² (2 L_u / (π V)) / (1 + (L_u ω / V)²)
    Φ_v(ω) = σ_v² (L_v / (π V)) (1 + 3 (L_v ω / V)²) / (1 + (L_v ω / V)²)²     (w: L_w, σ_w)

Shaping filters driven by unit white noise ``η`` (two-sided density 1, ``E η(t) η(s) =
δ(t - s)``; Φ = |G|² / π), with ``T = L / V``::

    G_u(s) = σ_u √(2 T_u) / (1 + T_u s)
    G_v(s) = σ_v √T_v (1 + √3 T_v s) / (1 + T_v s)²          (G_w likewise)

realized as a 5-state system ``ẋ = A x + B η``, ``turbulence = C x`` (u: 1 state,
v and w: 2 states each, controllable canonical form). Each filter has stationary
variance exactly ``σ²`` (tested through the Lyapunov equation).

Exact discretization (no ZOH approximation of the noise): over a step ``h``,
``x_{k+1} = Φ x_k + w_k`` with ``Φ = e^{A h}`` and ``w_k ~ N(0, Q_d)``,
``Q_d = ∫_0^h e^{A s} B Bᵀ e^{Aᵀ s} ds``, computed by Van Loan's method (C. F. Van Loan,
"Computing integrals involving the matrix exponential", IEEE TAC 23(3), 1978):
``expm([[-A, B Bᵀ], [0, Aᵀ]] h) = [[·, Φ⁻¹ Q_d], [0, Φᵀ]]``; for steps longer than
twice the fastest filter time constant, where ``e^{-A h}`` would overflow that block, the
equivalent exact ``Q_d = P - Φ P Φᵀ`` (``P`` the stationary covariance). The sampled process has
the continuous process's covariance at any ``h`` (``P = Φ P Φᵀ + Q_d``, tested).

Low-altitude scales and intensities (MIL-F-8785C, altitude ``h`` in ft, valid for
10 ft < h < 1000 ft; here ``h`` is clamped to that range)::

    L_w = h,   L_u = L_v = h / (0.177 + 0.000823 h)^1.2                    (ft)
    σ_w = 0.1 W_20,   σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4

``W_20`` is the wind speed at 20 ft (MIL-F-8785C: 15 kt light, 30 kt moderate, 45 kt
severe). (MIL-HDBK-1797 writes the v and w spectra with half these length scales and
2L in the formulas: the same spectra.)

Axes: the turbulence components are along the mean wind (u, horizontal), horizontally
across it to the left (v) and up (w), then rotated into the world frame (x, y, z up);
with no mean wind, u is along +x. ``V`` defaults to the mean wind speed (a hovering
vehicle sees the frozen field advected past it at the mean wind speed, Taylor's
hypothesis) and is held constant (a time-invariant filter).

Sea states of 003 table 2 (calm 5 % / ±1 m/s, moderate 10 % / ±2, rough 15 % / ±3):
003 does not define its columns. With the standard definitions, the turbulence
intensity is ``I = σ / Ū`` (turbulence standard deviation over mean wind speed) and the
gust scale ``±g`` is the range the gust velocity stays within, taken as the 3σ bound
(99.7 % of a Gaussian process): ``σ = g / 3`` and ``Ū = σ / I``. 003's columns scale
together, so every sea state has ``Ū = 6.67 m/s`` and ``σ = 1/3, 2/3, 1 m/s``
(isotropic, σ_u = σ_v = σ_w). :class:`SeaState` holds this reading; ``peak_factor``
changes the 3.

Drag (force on the vehicle, world frame, from the air velocity relative to the
vehicle ``v_rel = w_wind - v``): :class:`QuadraticDrag` ``F = ½ ρ C_d A |v_rel| v_rel``
and :class:`LinearDrag` ``F = k v_rel``. :class:`WindForce` is the disturbance that
writes this force into a model's force channels (Quadrotor6DOF ``A_x, A_y, A_z``,
EAGLE ``F_x, F_y, F_z``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, ClassVar, NamedTuple

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError, InvalidOptionError, ParameterError

__all__ = [
    "SEA_STATES_003",
    "DrydenWind",
    "LinearDrag",
    "QuadraticDrag",
    "SeaState",
    "SteadyWind",
    "WindForce",
    "WindState",
    "low_altitude_turbulence",
]

#: One foot in metres.
FOOT = 0.3048
#: Air density at sea level, 15 °C (000 table "General properties": ρ = 1.225 kg/m³).
RHO_000 = 1.225


def _vec3(cls: str, name: str, value: ArrayLike, *, positive: bool = False) -> np.ndarray:
    a = np.array(value, dtype=float)
    if a.ndim > 1 or (a.ndim == 1 and a.shape[0] not in (1, 3)):
        raise DimensionError(f"{cls}.{name} must be a scalar or 3 values (u, v, w), got {a.shape}.")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{cls}.{name} must be finite, got {a}.")
    if positive and np.any(a <= 0):
        raise ParameterError(f"{cls}.{name} must be > 0, got {a}.")
    if not positive and np.any(a < 0):
        raise ParameterError(f"{cls}.{name} must be >= 0, got {a}.")
    out = np.broadcast_to(a, (3,)).copy()
    out.setflags(write=False)
    return out


def low_altitude_turbulence(
    altitude: float, wind_speed_20ft: float
) -> tuple[np.ndarray, np.ndarray]:
    """MIL-F-8785C low-altitude intensities and scales: ``(σ_uvw in m/s, L_uvw in m)``.

    Parameters
    ----------
    altitude : float
        Height above ground in m (clamped to the model's 10-1000 ft).
    wind_speed_20ft : float
        Wind speed at 20 ft (6.1 m) in m/s (>= 0).
    """
    if not math.isfinite(altitude) or altitude <= 0:
        raise ParameterError(f"altitude must be a positive height in m, got {altitude}.")
    if not math.isfinite(wind_speed_20ft) or wind_speed_20ft < 0:
        raise ParameterError(f"wind_speed_20ft must be >= 0 m/s, got {wind_speed_20ft}.")
    h = min(max(altitude / FOOT, 10.0), 1000.0)
    base = 0.177 + 0.000823 * h
    lu = h / base**1.2
    sw = 0.1 * wind_speed_20ft
    su = sw / base**0.4
    return np.array([su, su, sw]), np.array([lu, lu, h]) * FOOT


class WindState(NamedTuple):
    """State of :class:`DrydenWind` (``x`` of shape (*batch_shape, 5))."""

    rng: np.random.Generator | None
    batch_shape: tuple[int, ...]
    x: np.ndarray
    t_last: float | None
    h: float | None  # step of the cached discretization
    phi: np.ndarray | None
    noise_factor: np.ndarray | None  # G with G Gᵀ = Q_d


@dataclass(frozen=True, eq=False)
class DrydenWind:
    """Dryden turbulence plus a mean wind, as a world-frame wind velocity (m/s).

    ``init(rng, batch_shape) -> state``; ``sample(state, t, x=None) -> (wind, state)``
    with ``wind`` of shape ``(*batch_shape, 3)``. Sampled at increasing times; each step
    ``h = t - t_last`` uses the exact discretization for that ``h`` (cached while ``h``
    stays the same to 1e-6 relative).

    Parameters
    ----------
    sigma : scalar or (3,) array_like
        Turbulence intensities ``σ_u, σ_v, σ_w`` in m/s (>= 0), standard deviations.
    length_scale : scalar or (3,) array_like
        ``L_u, L_v, L_w`` in m (> 0).
    mean_wind : (3,) array_like
        Mean wind velocity in the world frame, m/s (default calm).
    airspeed : float, optional
        ``V`` in m/s (> 0) in the filters; default ``|mean_wind|``.
    stationary_start : bool
        Draw the initial filter state from its stationary distribution (default), so the
        turbulence is stationary from t = 0; False starts from rest.
    """

    sigma: ArrayLike
    length_scale: ArrayLike
    mean_wind: ArrayLike = (0.0, 0.0, 0.0)
    airspeed: float | None = None
    stationary_start: bool = True
    needs_rng: ClassVar[bool] = True
    _out: np.ndarray = field(init=False, repr=False)  # axes @ C: filter state -> world wind

    def __post_init__(self) -> None:
        object.__setattr__(self, "sigma", _vec3("DrydenWind", "sigma", self.sigma))
        object.__setattr__(
            self,
            "length_scale",
            _vec3("DrydenWind", "length_scale", self.length_scale, positive=True),
        )
        mw = np.array(self.mean_wind, dtype=float)
        if mw.shape != (3,) or not np.all(np.isfinite(mw)):
            raise DimensionError(
                f"DrydenWind.mean_wind must be 3 finite world-frame components (m/s), got "
                f"{self.mean_wind!r}."
            )
        mw.setflags(write=False)
        object.__setattr__(self, "mean_wind", mw)
        v = float(np.linalg.norm(mw)) if self.airspeed is None else float(self.airspeed)
        if not math.isfinite(v) or v <= 0:
            raise ParameterError(
                f"DrydenWind needs an airspeed V > 0 m/s for its filters (T = L / V), got "
                f"{v}; give a mean wind or airspeed=..."
            )
        object.__setattr__(self, "airspeed", v)
        object.__setattr__(self, "_out", self.axes @ self.continuous()[2])

    # ------------------------------------------------------------ constructors
    @classmethod
    def low_altitude(
        cls,
        altitude: float,
        wind_speed_20ft: float,
        *,
        direction: float = 0.0,
        mean_speed: float | None = None,
        airspeed: float | None = None,
        stationary_start: bool = True,
    ) -> DrydenWind:
        """MIL-F-8785C low-altitude turbulence at ``altitude`` m for ``W_20`` in m/s.

        The mean wind blows horizontally towards ``direction`` (rad, from +x towards +y)
        at ``mean_speed`` (default ``W_20``: the mean wind shear below 20 ft is not
        modelled).
        """
        sigma, length = low_altitude_turbulence(altitude, wind_speed_20ft)
        u = wind_speed_20ft if mean_speed is None else float(mean_speed)
        mw = (u * math.cos(direction), u * math.sin(direction), 0.0)
        return cls(sigma, length, mw, airspeed=airspeed, stationary_start=stationary_start)

    @classmethod
    def sea_state(
        cls,
        name: str,
        *,
        altitude: float = 10.0,
        direction: float = 0.0,
        stationary_start: bool = True,
    ) -> DrydenWind:
        """003 table 2's sea state ``"calm"``, ``"moderate"`` or ``"rough"``.

        σ and the mean wind speed from :class:`SeaState` (see the module docstring); the
        length scales are MIL-F-8785C's low-altitude scales at ``altitude`` (m, default
        10 m above the sea); the mean wind blows towards ``direction`` (rad).
        """
        try:
            s = SEA_STATES_003[name]
        except KeyError:
            raise InvalidOptionError(
                f"unknown sea state {name!r}; 003 table 2 has {list(SEA_STATES_003)}."
            ) from None
        _, length = low_altitude_turbulence(altitude, 1.0)
        u = s.mean_speed
        mw = (u * math.cos(direction), u * math.sin(direction), 0.0)
        return cls(s.sigma, length, mw, stationary_start=stationary_start)

    # ------------------------------------------------------------ linear model
    @property
    def axes(self) -> np.ndarray:
        """Columns: the u, v, w turbulence directions in the world frame, (3, 3)."""
        mw = np.asarray(self.mean_wind)
        hz = math.hypot(mw[0], mw[1])
        ux, uy = (1.0, 0.0) if hz == 0 else (mw[0] / hz, mw[1] / hz)
        return np.array([[ux, -uy, 0.0], [uy, ux, 0.0], [0.0, 0.0, 1.0]])

    @property
    def output_map(self) -> np.ndarray:
        """``axes @ C`` (3, 5): the filter state to the world-frame turbulence velocity."""
        return self._out

    def continuous(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The shaping filters ``(A (5, 5), B (5, 3), C (3, 5))`` driven by unit white noise."""
        s = np.asarray(self.sigma)
        t = np.asarray(self.length_scale) / self.airspeed
        A = np.zeros((5, 5))
        B = np.zeros((5, 3))
        C = np.zeros((3, 5))
        A[0, 0] = -1.0 / t[0]
        B[0, 0] = 1.0
        C[0, 0] = s[0] * math.sqrt(2.0 * t[0]) / t[0]
        for j, i in ((1, 1), (2, 3)):  # component j occupies states i, i+1
            a = 1.0 / t[j]
            A[i, i + 1] = 1.0
            A[i + 1, i] = -a * a
            A[i + 1, i + 1] = -2.0 * a
            B[i + 1, j] = 1.0
            k = s[j] * math.sqrt(t[j]) / t[j] ** 2
            C[j, i] = k
            C[j, i + 1] = k * math.sqrt(3.0) * t[j]
        return A, B, C

    def stationary_covariance(self) -> np.ndarray:
        """``P`` with ``A P + P Aᵀ + B Bᵀ = 0`` (5, 5); ``C P Cᵀ = diag(σ²)``."""
        A, B, _ = self.continuous()
        return scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)

    def discretize(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact ``(Φ, Q_d)`` over a step of ``h`` seconds (Van Loan)."""
        if not math.isfinite(h) or h <= 0:
            raise ParameterError(f"DrydenWind step must be > 0 s, got {h}.")
        A, B, _ = self.continuous()
        n = A.shape[0]
        if h * float(np.max(np.abs(np.diag(A)))) <= 2.0:
            # Van Loan: exact, and well conditioned while e^{-A h} stays moderate
            M = np.zeros((2 * n, 2 * n))
            M[:n, :n] = -A
            M[:n, n:] = B @ B.T
            M[n:, n:] = A.T
            E = scipy.linalg.expm(M * h)
            phi = E[n:, n:].T
            qd = phi @ E[:n, n:]
        else:
            # long steps: e^{-A h} overflows Van Loan's block; the filters are stable, so
            # Q_d = P - Φ P Φᵀ exactly (d/ds e^{As} P e^{Aᵀs} = -e^{As} B Bᵀ e^{Aᵀs})
            phi = scipy.linalg.expm(A * h)
            P = self.stationary_covariance()
            qd = P - phi @ P @ phi.T
        return phi, 0.5 * (qd + qd.T)

    def psd(self, f: ArrayLike) -> np.ndarray:
        """Analytic one-sided PSD per Hz of (u, v, w) at ``f`` Hz, shape (..., 3), (m/s)²/Hz.

        ``2 |G(j 2π f)|²`` (``∫_0^∞ psd df = σ²``), i.e. ``2π Φ(2π f)`` in MIL terms.
        """
        w = 2.0 * np.pi * np.asarray(f, dtype=float)[..., None]
        s = np.asarray(self.sigma)
        t = np.asarray(self.length_scale) / self.airspeed
        x2 = (w * t) ** 2
        first = 2.0 * s**2 * t / (1.0 + x2)  # |G_u|^2 for every column
        second = s**2 * t * (1.0 + 3.0 * x2) / (1.0 + x2) ** 2
        return 2.0 * np.where(np.arange(3) == 0, first, second)

    # ------------------------------------------------------------ protocol
    def init(self, rng: np.random.Generator | None, batch_shape: tuple[int, ...] = ()) -> WindState:
        """Fresh filter state (stationary draw or rest) for ``batch_shape`` runs."""
        if not isinstance(rng, np.random.Generator):
            raise InvalidOptionError(
                f"DrydenWind is random: pass rng=np.random.default_rng(seed), got {rng!r}."
            )
        shape = (*tuple(batch_shape), 5)
        if self.stationary_start:
            g = _sqrt_psd(self.stationary_covariance())
            x = rng.standard_normal(shape) @ g.T
        else:
            x = np.zeros(shape)
        return WindState(rng, tuple(batch_shape), x, None, None, None, None)

    def sample(self, state: WindState, t: float, x: Any = None) -> tuple[np.ndarray, WindState]:
        """Wind velocity (world frame, m/s) at ``t``, shape ``(*batch_shape, 3)``."""
        xs = state.x
        st = state
        if state.t_last is not None:
            h = float(t) - state.t_last
            if h < 0:
                raise ParameterError(
                    f"DrydenWind sampled backwards in time: t = {t} after {state.t_last}."
                )
            if h > 0:
                # k dt_law - (k-1) dt_law varies by ulps of t: reuse the cached (Φ, Q_d)
                # within 1e-6 relative (a 1e-6 relative change of the step, far below any
                # statistical resolution)
                if state.h is None or abs(h - state.h) > 1e-6 * h:
                    phi, qd = self.discretize(h)
                    st = st._replace(h=h, phi=phi, noise_factor=_sqrt_psd(qd))
                assert st.phi is not None and st.noise_factor is not None and st.rng is not None
                noise = st.rng.standard_normal(xs.shape) @ st.noise_factor.T
                xs = xs @ st.phi.T + noise
        st = st._replace(x=xs, t_last=float(t))
        return np.asarray(self.mean_wind) + xs @ self._out.T, st


def _sqrt_psd(q: np.ndarray) -> np.ndarray:
    """``G`` with ``G Gᵀ = q`` for a symmetric PSD ``q`` (eigen-decomposition, robust)."""
    lam, vec = np.linalg.eigh(0.5 * (q + q.T))
    return vec * np.sqrt(np.clip(lam, 0.0, None))


@dataclass(frozen=True, eq=False)
class SteadyWind:
    """A constant wind velocity (world frame, m/s), same protocol as :class:`DrydenWind`."""

    velocity: ArrayLike
    needs_rng: ClassVar[bool] = False

    def __post_init__(self) -> None:
        v = np.array(self.velocity, dtype=float)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise DimensionError(
                f"SteadyWind.velocity must be 3 finite values (m/s), got {self.velocity!r}."
            )
        v.setflags(write=False)
        object.__setattr__(self, "velocity", v)

    def init(self, rng: np.random.Generator | None, batch_shape: tuple[int, ...] = ()) -> Any:
        return tuple(batch_shape)

    def sample(self, state: Any, t: float, x: Any = None) -> tuple[np.ndarray, Any]:
        return np.broadcast_to(np.asarray(self.velocity), (*state, 3)).copy(), state


@dataclass(frozen=True)
class SeaState:
    """One row of 003 table 2, read as explained in the module docstring.

    Attributes
    ----------
    turbulence_intensity : float
        ``I = σ / Ū`` (003: 5 %, 10 %, 15 % -> 0.05, 0.10, 0.15).
    gust_amplitude : float
        ``g`` in m/s (003: ±1, ±2, ±3), the range the gust velocity stays within.
    peak_factor : float
        ``g = peak_factor · σ`` (3: the 3σ bound, 99.7 % of a Gaussian process).
    """

    turbulence_intensity: float
    gust_amplitude: float
    peak_factor: float = 3.0

    def __post_init__(self) -> None:
        for name in ("turbulence_intensity", "gust_amplitude", "peak_factor"):
            v = float(getattr(self, name))
            if not math.isfinite(v) or v <= 0:
                raise ParameterError(f"SeaState.{name} must be > 0, got {v}.")
            object.__setattr__(self, name, v)

    @property
    def sigma(self) -> float:
        """Turbulence standard deviation ``σ = g / peak_factor`` in m/s."""
        return self.gust_amplitude / self.peak_factor

    @property
    def mean_speed(self) -> float:
        """Mean wind speed ``Ū = σ / I`` in m/s."""
        return self.sigma / self.turbulence_intensity


#: 003 table 2: "Sea State / Turbulence Intensity (%) / Gust Scales (m/s)".
SEA_STATES_003 = MappingProxyType(
    {
        "calm": SeaState(0.05, 1.0),
        "moderate": SeaState(0.10, 2.0),
        "rough": SeaState(0.15, 3.0),
    }
)


@dataclass(frozen=True, eq=False)
class QuadraticDrag:
    """``F = ½ ρ C_dA |v_rel| v_rel`` (N, world frame), per-axis ``C_d A``.

    Parameters
    ----------
    cd_area : scalar or (3,) array_like
        Drag coefficient times reference area, m² (>= 0). Default 0.05 m², assumed: a
        bluff body (C_d ≈ 1) with the ~0.05 m² projected area of a 0.5 m quadrotor
        (003 and 000 print no drag data).
    rho : float
        Air density, kg/m³ (default 1.225, 000's table of general properties).
    """

    cd_area: ArrayLike = 0.05
    rho: float = RHO_000

    def __post_init__(self) -> None:
        object.__setattr__(self, "cd_area", _vec3("QuadraticDrag", "cd_area", self.cd_area))
        r = float(self.rho)
        if not math.isfinite(r) or r <= 0:
            raise ParameterError(f"QuadraticDrag.rho must be > 0 kg/m^3, got {r}.")
        object.__setattr__(self, "rho", r)

    def force(self, v_rel: np.ndarray) -> np.ndarray:
        """Force (N) for the air velocity relative to the vehicle ``v_rel`` (..., 3)."""
        speed = np.linalg.norm(v_rel, axis=-1, keepdims=True)
        return 0.5 * self.rho * np.asarray(self.cd_area) * speed * v_rel


@dataclass(frozen=True, eq=False)
class LinearDrag:
    """``F = k v_rel`` (N), per-axis ``k`` in kg/s (>= 0)."""

    coefficient: ArrayLike

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "coefficient", _vec3("LinearDrag", "coefficient", self.coefficient)
        )

    def force(self, v_rel: np.ndarray) -> np.ndarray:
        """Force (N) for the relative air velocity ``v_rel`` (..., 3) in m/s."""
        return np.asarray(self.coefficient) * v_rel


_FORCE_CHANNELS = (("A_x", "A_y", "A_z"), ("F_x", "F_y", "F_z"))


@dataclass(frozen=True, eq=False)
class WindForce:
    """Disturbance: the drag force of the wind on the vehicle, into force channels.

    At ``t_k``: ``w = wind.sample(t_k)``, ``v_rel = w - v(x_k)`` and ``F = drag.force(v_rel)``
    (world frame), written to ``channels``. With ``relative=False``, ``v_rel = w``: use it
    with a model that already has its own drag on ``v`` (Quadrotor6DOF's ``drag``
    parameter, ``-drag v``): ``LinearDrag(drag)`` then adds ``drag w``, and the total is
    exactly ``drag (w - v)``.

    Parameters
    ----------
    wind : DrydenWind or SteadyWind
    drag : QuadraticDrag or LinearDrag
    channels : 3 str
        The model's world-frame force channels (default Quadrotor6DOF's A_x, A_y, A_z).
    velocity_states : 3 int
        Indices of the world-frame velocity in the state vector (default (3, 4, 5):
        vx, vy, vz of Quadrotor6DOF and EagleQuadcopter).
    relative : bool
        Subtract the vehicle velocity (default True).
    """

    wind: Any
    drag: Any
    channels: tuple[str, ...] = ("A_x", "A_y", "A_z")
    velocity_states: tuple[int, int, int] = (3, 4, 5)
    relative: bool = True

    def __post_init__(self) -> None:
        for attr in ("init", "sample"):
            if not callable(getattr(self.wind, attr, None)):
                raise ParameterError(
                    f"WindForce.wind must have init() and sample(), got {self.wind!r}."
                )
        if not callable(getattr(self.drag, "force", None)):
            raise ParameterError(f"WindForce.drag must have force(v_rel), got {self.drag!r}.")
        ch = tuple(self.channels)
        if len(ch) != 3 or not all(isinstance(c, str) for c in ch):
            raise ParameterError(f"WindForce.channels must be 3 force channel names, got {ch!r}.")
        vs = tuple(int(i) for i in self.velocity_states)
        if len(vs) != 3 or min(vs) < 0:
            raise ParameterError(f"WindForce.velocity_states must be 3 state indices, got {vs!r}.")
        object.__setattr__(self, "channels", ch)
        object.__setattr__(self, "velocity_states", vs)

    @classmethod
    def for_model(cls, model: Any, wind: Any, drag: Any, *, relative: bool = True) -> WindForce:
        """Channels and velocity states looked up by name (``A_*`` or ``F_*``; vx, vy, vz)."""
        dist = tuple(model.disturbances)
        ch = next((c for c in _FORCE_CHANNELS if set(c) <= set(dist)), None)
        if ch is None:
            raise ParameterError(
                f"{type(model).__name__} has no world-frame force channels {_FORCE_CHANNELS}; "
                f"its disturbances are {list(dist)}."
            )
        states = tuple(model.states)
        try:
            vs = tuple(states.index(n) for n in ("vx", "vy", "vz"))
        except ValueError:
            raise ParameterError(
                f"{type(model).__name__} has no states vx, vy, vz; give velocity_states."
            ) from None
        return cls(wind, drag, ch, vs, relative)  # type: ignore[arg-type]

    @property
    def needs_rng(self) -> bool:
        return bool(getattr(self.wind, "needs_rng", True))

    def init(self, rng: np.random.Generator | None, batch_shape: tuple[int, ...] = ()) -> Any:
        """The wind's state."""
        return self.wind.init(rng, batch_shape)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled disturbance (:func:`rotorlab.sim.part_kernels.wind_force_sample`),
        drawing from the loop's generator in :meth:`sample`'s order."""
        return WindForce.compiled_rows([self] * ctx.n_runs, ctx, ctx.rngs())

    @staticmethod
    def compiled_rows(forces: Sequence[WindForce], ctx: Any, generators: Any) -> Any:
        """One kernel for a row per force: row ``i`` is ``forces[i]`` drawing from
        ``generators[i]`` (or all rows from a one-element list), as each force's
        :meth:`sample` would (a campaign's per-run disturbances).

        A wind other than :class:`DrydenWind` / :class:`SteadyWind`, or a drag other than
        :class:`QuadraticDrag` / :class:`LinearDrag`, has no kernel (a sentence says so).
        """
        from rotorlab.sim.kernels import Kernel, readonly

        n = len(forces)
        dryden = np.zeros(n, dtype=np.int64)
        stationary = np.zeros(n, dtype=np.int64)
        phi, G, G0 = np.zeros((n, 5, 5)), np.zeros((n, 5, 5)), np.zeros((n, 5, 5))
        mean, out = np.zeros((n, 3)), np.zeros((n, 3, 5))
        quadratic = np.zeros(n, dtype=np.int64)
        coef = np.zeros((n, 3))
        vel = np.zeros((n, 3), dtype=np.int64)
        relative = np.zeros(n, dtype=np.int64)
        cache: dict[int, tuple[np.ndarray, ...]] = {}
        for i, f in enumerate(forces):
            wind, drag = f.wind, f.drag
            if isinstance(wind, DrydenWind):
                if id(wind) not in cache:
                    ph, qd = wind.discretize(ctx.dt)
                    g0 = _sqrt_psd(wind.stationary_covariance())
                    cache[id(wind)] = (ph, _sqrt_psd(qd), g0)
                phi[i], G[i], G0[i] = cache[id(wind)]
                dryden[i] = 1
                stationary[i] = int(bool(wind.stationary_start))
                mean[i] = wind.mean_wind
                out[i] = wind.output_map
            elif isinstance(wind, SteadyWind):
                mean[i] = wind.velocity
            else:
                return f"its wind {type(wind).__name__} has no compiled kernel"
            if isinstance(drag, QuadraticDrag):
                quadratic[i] = 1
                coef[i] = 0.5 * drag.rho * np.asarray(drag.cd_area)
            elif isinstance(drag, LinearDrag):
                coef[i] = drag.coefficient
            else:
                return f"its drag {type(drag).__name__} has no compiled kernel"
            vel[i] = f.velocity_states
            relative[i] = int(bool(f.relative))
        data = (
            readonly(dryden, np.int64),
            readonly(stationary, np.int64),
            readonly(phi),
            readonly(G),
            readonly(G0),
            readonly(mean),
            readonly(out),
            readonly(quadratic, np.int64),
            readonly(coef),
            readonly(vel, np.int64),
            readonly(relative, np.int64),
            generators,
        )
        return Kernel(
            functions={"sample": "rotorlab.sim.part_kernels:wind_force_sample"},
            data=data,
            state=np.zeros((n, 6)),
            label="WindForce",
        )

    def sample(self, state: Any, t: float, x: np.ndarray) -> tuple[np.ndarray, Any]:
        """Drag force (N, world frame), shape ``(*batch_shape, 3)``."""
        w, state = self.wind.sample(state, t)
        v_rel = w - np.asarray(x)[..., list(self.velocity_states)] if self.relative else w
        return self.drag.force(v_rel), state
