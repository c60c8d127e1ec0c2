"""Measuring a moment of inertia: the bifilar pendulum of reference 000.

000 ("Moments of inertia") hangs the body from two parallel wires of length ``L``, a
distance ``d`` apart and symmetric about the centre of mass, twists it about the vertical
axis and times its natural period ``T_n``; then::

    I = m g d² T_n² / (16 π² L)

Derivation (small angles): twisting by θ moves each wire's lower end sideways by
``(d/2) θ``, lifting the body by ``(d/2)² θ² / (2 L)``; the potential ``m g (d/2)² θ² /
(2 L)`` gives the stiffness ``k = m g d² / (4 L)`` and ``T_n = 2π sqrt(I / k)``.

The EAGLE's inertias in :class:`rotorlab.models.EagleParams` are *assumed* (estimated from
000's masses by :func:`rotorlab.models.estimate_eagle_inertia`) until measured this way.
"""

from __future__ import annotations

import math

from rotorlab.errors import ParameterError

__all__ = ["bifilar_inertia"]


def _positive(name: str, value: object, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{name} must be a number in {unit}, got {value!r}.")
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ParameterError(f"{name} must be a positive finite number in {unit}, got {value!r}.")
    return v


def bifilar_inertia(m: float, d: float, T_n: float, L: float, *, g: float = 9.81) -> float:
    """Moment of inertia (kg m²) about the vertical axis from a bifilar pendulum (000).

    Parameters
    ----------
    m : float
        Mass of the suspended body (kg), the fixture included.
    d : float
        Distance between the two wires (m), symmetric about the centre of mass.
    T_n : float
        Natural period of the small torsional oscillation (s); time many periods and
        divide (the formula holds for amplitudes of a few degrees: at 10° the period is
        about 0.2 % longer).
    L : float
        Length of the wires (m).
    g : float
        Gravitational acceleration (m/s²), default 9.81 (000's table).

    Returns
    -------
    float
        ``m g d² T_n² / (16 π² L)``; subtract the fixture's own inertia if it has one.
    """
    m = _positive("m", m, "kg")
    d = _positive("d", d, "m")
    T_n = _positive("T_n", T_n, "s")
    L = _positive("L", L, "m")
    g = _positive("g", g, "m/s^2")
    return m * g * d**2 * T_n**2 / (16.0 * math.pi**2 * L)
