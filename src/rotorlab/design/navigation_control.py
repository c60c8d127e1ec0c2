"""Gains of 000's navigation controller (section X, "Controller design"): LQI per axis.

000 proposes ``u_p = u_p⁰ + K_p (x̂ - x_ref)`` (and alike for roll and throttle) and
leaves the rest "to you": "adding integrators, use the velocity estimates and a lot
more". This design keeps 000's structure, one loop per axis about the equilibrium
found by trim, and chooses the gains by LQI on 000's navigation model, the double
integrator ``ṙ = v, v̇ = a`` of each axis, extended by the lag of the loop that makes
the acceleration (the closed attitude loop for x, y; the motors for z)::

    ṗ = v,   v̇ = a,   ȧ = (b u - a) / τ          states (p, v, a), input u, output p

- horizontal (x, y alike): ``u`` is the commanded horizontal acceleration [m/s²]
  (``b = 1``), ``τ`` the attitude loop's time constant; the controller turns it into
  pitch and roll angles (:class:`rotorlab.laws.NavigationController`);
- vertical: ``u`` is the throttle deviation ``δc`` from trim (relative voltage), ``b`` the
  vertical acceleration per unit ``δc`` at hover [m/s²] and ``τ = τ_m``, the motor
  time constant (:meth:`rotorlab.models.EagleQuadcopter.throttle_response`).

Why LQI and not hand-tuned PID gains: the acceleration state is estimated by the
navigation filter (:class:`rotorlab.laws.NavigationFilter` carries ``a`` as a state),
so a full-state law on ``(p, v, a)`` plus the integral of the position error is
available, and LQI gives its four gains from weights with units, stable by
construction for the modelled lag. At hover the axes decouple (small tilt, yaw
rotated out), which is why one design per axis is exact to first order.

Discretized by zero-order hold at the law period ``dt``; integrator
``z[k+1] = z[k] + p_ref - p[k]`` (:func:`rotorlab.design.lqi`); law ``u = u⁰ - Kx (x -
x_ref) - Kz z`` (docs/conventions.md: ``A - B K`` is the closed loop). The integral
weight is given per (m s)² and scaled by ``dt²`` (the integrator sums per step), so the
design does not change with the law period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rotorlab.design.lqr import LQIDesign, lqi
from rotorlab.errors import ParameterError
from rotorlab.linear import StateSpace

__all__ = ["AxisWeights", "NavigationDesign", "axis_model", "navigation_lqi"]


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ParameterError(f"{name} must be a positive finite number, got {value!r}.")
    return v


@dataclass(frozen=True)
class AxisWeights:
    """LQI weights of one axis (diagonal ``Q`` on ``(p, v, a, ∫e)``, scalar ``R``).

    ``position`` [1/m²], ``velocity`` [1/(m/s)²], ``acceleration`` [1/(m/s²)²],
    ``integral`` [1/(m s)²] (scaled by ``dt²`` for the discrete integrator) and ``input``
    [1/u²] (u in m/s² horizontally, relative voltage vertically); all >= 0 except
    ``position``, ``integral`` and ``input`` > 0.
    """

    position: float
    velocity: float
    acceleration: float
    integral: float
    input: float

    def __post_init__(self) -> None:
        for name in ("position", "integral", "input"):
            _positive(f"AxisWeights.{name}", getattr(self, name))
        for name in ("velocity", "acceleration"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"AxisWeights.{name} must be >= 0, got {v!r}.")


def axis_model(gain: float, lag: float, dt: float | None = None) -> StateSpace:
    """One axis of the navigation model: states ``(p, v, a)``, input ``u``, output ``p``.

    ``ṗ = v, v̇ = a, ȧ = (gain u - a) / lag`` (module docstring); continuous when ``dt``
    is None, else discretized by zero-order hold at ``dt`` [s].
    """
    b = _positive("gain", gain)
    tau = _positive("lag", lag)
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0 / tau]])
    B = np.array([[0.0], [0.0], [b / tau]])
    sys = StateSpace(
        A,
        B,
        np.array([[1.0, 0.0, 0.0]]),
        np.zeros((1, 1)),
        states=("p", "v", "a"),
        inputs=("u",),
        outputs=("p",),
    )
    return sys if dt is None else sys.discretize(_positive("dt", dt), method="zoh")


@dataclass(frozen=True, eq=False)
class NavigationDesign:
    """The per-axis LQI designs of the navigation controller.

    Attributes
    ----------
    dt : float
        Law period [s].
    horizontal, vertical : LQIDesign
        ``Kx`` (1, 3) on ``(p - p_ref, v, a)``, ``Kz`` (1, 1) on the integrator; the
        horizontal input is the commanded acceleration [m/s²], the vertical one the
        throttle deviation [1].
    horizontal_model, vertical_model : StateSpace
        The discrete axis models the designs were solved on (:func:`axis_model`).
    """

    dt: float
    horizontal: LQIDesign
    vertical: LQIDesign
    horizontal_model: StateSpace
    vertical_model: StateSpace

    @property
    def poles(self) -> dict[str, np.ndarray]:
        """Closed-loop poles (z-plane) of each axis design."""
        return {"horizontal": self.horizontal.poles, "vertical": self.vertical.poles}


def _axis(model: StateSpace, w: AxisWeights, dt: float) -> LQIDesign:
    Q = np.diag([w.position, w.velocity, w.acceleration, w.integral * dt**2])
    return lqi(model, Q, np.array([[w.input]]), outputs=["p"])


def navigation_lqi(
    dt: float,
    *,
    horizontal: AxisWeights,
    vertical: AxisWeights,
    attitude_lag: float,
    throttle_gain: float,
    throttle_lag: float,
) -> NavigationDesign:
    """LQI gains of the navigation controller (module docstring).

    Parameters
    ----------
    dt : float
        Law period [s].
    horizontal, vertical : AxisWeights
        The weights of the x/y axes and of the z axis.
    attitude_lag : float
        Time constant [s] of the closed attitude loop (a commanded tilt to the
        horizontal acceleration ``g tan(tilt)``).
    throttle_gain : float
        Vertical acceleration per unit throttle deviation at hover [m/s²]
        (:meth:`rotorlab.models.EagleQuadcopter.throttle_response`).
    throttle_lag : float
        Time constant [s] from throttle to vertical acceleration (the motors' ``τ_m``).
    """
    h = _positive("dt", dt)
    mh = axis_model(1.0, attitude_lag, h)
    mv = axis_model(throttle_gain, throttle_lag, h)
    return NavigationDesign(h, _axis(mh, horizontal, h), _axis(mv, vertical, h), mh, mv)
