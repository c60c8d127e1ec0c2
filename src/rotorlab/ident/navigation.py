"""Reference 000's navigation model identified from a flight log (000 section X).

000 derives the navigation dynamics from first principles and then "uses data to
identify a dynamical model": with ``x_nav = (r, v)`` (position and velocity, world
frame, z up), the thrust ``F = C_T ρ D⁴ Σ n_i²`` along the body z axis rotated by the
attitude quaternion ``q`` (000's ``a_prop = q ⊗ (0, 0, 0, F/m) ⊗ q*``) and gravity::

    ṙ = v,    v̇ = κ s(t) - g e3 - diag(c_xy, c_xy, c_z) v,
    s = Σ_i n_i² · R(q) e3    [(rev/s)²],    κ = C_T ρ D⁴ / m    [m/s² per (rev/s)²]

``κ`` is the thrust gain per unit mass, ``c_xy`` and ``c_z`` linear drag per unit
mass [1/s] (000's kinematics has none; a real frame has some: the "true" flight of
the tests adds a :class:`rotorlab.sim.LinearDrag`). The model is linear in ``x_nav``
with the known regressor ``s`` (from the logged rotor speeds and attitude) and a
constant input for gravity, so it is a :class:`~rotorlab.ident.LinearGreyBox`
(:func:`navigation_model`) fitted by :func:`rotorlab.ident.estimate` to the measured
positions (camera x, y; sonar z), with the unknown initial velocity (and position)
estimated (``free_x0``).

What the kinematics can and cannot tell: ``C_T`` and ``m`` enter only through their
ratio ``κ`` (doubling both leaves every trajectory unchanged), so the identifiable
parameters are ``κ``, ``c_xy``, ``c_z``; ``C_T`` follows given ``m``, ``ρ``, ``D`` (or
``m`` given ``C_T``), with the standard error scaled alike (:func:`thrust_coefficient`,
:func:`mass_from_thrust_gain`).

000's navigation measurements also include the accelerations ``a^(1)`` (from the
attitude module) and ``a^(2)`` (the IMU's accelerometer,
:class:`~rotorlab.models.EagleWithIMU`); the identification here uses the positions
alone (camera x, y; sonar z).

:func:`navigation_log` builds the log from a flight: inputs ``(s_x, s_y, s_z, one)``
(the rotor speeds squared along the thrust axis, and a constant 1 that carries gravity)
and outputs ``(x, y, z)``. The regressor of each sample period is the mean of its end
values (trapezoid), since the rotor speeds move within a period (000's motors: ``τ_m =
35 ms`` at a 5 ms period) and the grey box holds its input over the period.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import ndimage

from rotorlab.errors import DimensionError, ParameterError
from rotorlab.ident.greybox import LinearGreyBox
from rotorlab.ident.logs import ExperimentLog
from rotorlab.laws.navigation import thrust_regressor
from rotorlab.linear import StateSpace

__all__ = [
    "NAV_INPUTS",
    "NAV_OUTPUTS",
    "NAV_STATES",
    "NAV_UNITS",
    "despike",
    "mass_from_thrust_gain",
    "navigation_log",
    "navigation_model",
    "navigation_truth",
    "regressor_process_noise",
    "thrust_coefficient",
]

NAV_STATES = ("x", "y", "z", "vx", "vy", "vz")
NAV_INPUTS = ("s_x", "s_y", "s_z", "one")
NAV_OUTPUTS = ("x", "y", "z")
#: Units of the navigation model's parameters, states and log columns.
NAV_UNITS: Mapping[str, str] = {
    "thrust_gain": "m/s^2/(rev/s)^2",
    "drag_xy": "1/s",
    "drag_z": "1/s",
    **dict.fromkeys(("x", "y", "z"), "m"),
    **dict.fromkeys(("vx", "vy", "vz"), "m/s"),
    **dict.fromkeys(("s_x", "s_y", "s_z"), "(rev/s)^2"),
    "one": "1",
}


def navigation_model(
    *,
    thrust_gain: float,
    drag_xy: float = 0.05,
    drag_z: float = 0.05,
    g: float = 9.81,
    noise: Any = None,
) -> LinearGreyBox:
    """000's navigation model as a grey box in ``(thrust_gain, drag_xy, drag_z)``.

    States :data:`NAV_STATES`, inputs :data:`NAV_INPUTS`, outputs :data:`NAV_OUTPUTS`
    (the measured positions); ``g`` [m/s²] is fixed. The arguments are the initial
    guesses (all parameters positive: lower bounds just above 0). Signs: ``v̇_z = κ s_z
    - g - c_z v_z``, drag opposing the velocity. ``noise = (Qw, Rv)`` (per sample, on the
    six states and the three positions) makes it the steady-state Kalman predictor
    (:class:`~rotorlab.ident.LinearGreyBox`'s ``noise``), the prediction-error method
    proper when the regressor is noisy (an IMU attitude: its noise is a random
    acceleration, process noise on the velocities, see :func:`regressor_process_noise`).
    """
    if not (np.isfinite(g) and g > 0):
        raise ParameterError(f"g must be a positive acceleration in m/s^2, got {g!r}.")

    def build(p: Mapping[str, float]) -> StateSpace:
        c = np.array([p["drag_xy"], p["drag_xy"], p["drag_z"]])
        A = np.zeros((6, 6))
        A[:3, 3:] = np.eye(3)
        A[3:, 3:] = -np.diag(c)
        B = np.zeros((6, 4))
        B[3:, :3] = p["thrust_gain"] * np.eye(3)
        B[5, 3] = -g
        C = np.hstack([np.eye(3), np.zeros((3, 3))])
        return StateSpace(
            A, B, C, np.zeros((3, 4)), states=NAV_STATES, inputs=NAV_INPUTS, outputs=NAV_OUTPUTS
        )

    return LinearGreyBox(
        build,
        {"thrust_gain": thrust_gain, "drag_xy": drag_xy, "drag_z": drag_z},
        units={k: NAV_UNITS[k] for k in ("thrust_gain", "drag_xy", "drag_z")},
        state_units={s: NAV_UNITS[s] for s in NAV_STATES},
        noise=noise,
    )


def regressor_process_noise(
    quaternion_variance: float, dt: float, *, g: float = 9.81
) -> np.ndarray:
    """Per-sample process noise (6 x 6) on ``x_nav`` of a noisy attitude in the regressor.

    Near hover (thrust ``≈ m g``) a white error of variance ``σ_q²`` on each quaternion
    component tilts the thrust axis by ``2 σ_q`` rad about x and y, a horizontal random
    acceleration of variance ``(2 g σ_q)²`` (the vertical one is second order), held per
    sample: velocity variance ``(2 g σ_q dt)²`` per step and the position's ``dt/2``
    share of it (the ZOH of a double integrator: ``Γ = (dt²/2, dt)``).
    """
    if not (quaternion_variance >= 0 and dt > 0):
        raise ParameterError("quaternion_variance must be >= 0 and dt > 0.")
    sa2 = (2.0 * g) ** 2 * float(quaternion_variance)
    G = np.zeros((6, 2))
    G[0, 0] = G[1, 1] = 0.5 * dt**2
    G[3, 0] = G[4, 1] = dt
    return sa2 * G @ G.T


def navigation_log(
    t: ArrayLike,
    q: ArrayLike,
    n: ArrayLike,
    position: ArrayLike,
    *,
    name: str = "flight",
    hold: str = "average",
) -> ExperimentLog:
    """The navigation identification log of a flight (module docstring).

    Parameters
    ----------
    t : (K,) array_like
        Sample times in s (uniform).
    q : (K, 4) array_like
        Attitude quaternions (scalar first, body -> world; e.g. the IMU's), normalized
        here.
    n : (K, N_m) array_like
        Rotor speeds in rev/s (the ESCs' telemetry, or estimated from the commands).
    position : (K, 3) array_like
        Measured ``(x, y, z)`` in m (world frame, z up).
    hold : {"average", "sample"}
        The regressor held over period k: the mean of samples k and k+1 (default) or
        sample k.
    """
    ta = np.asarray(t, dtype=float).reshape(-1)
    qa = np.asarray(q, dtype=float)
    na = np.asarray(n, dtype=float)
    ra = np.asarray(position, dtype=float)
    K = ta.size
    if qa.shape != (K, 4) or na.ndim != 2 or na.shape[0] != K or ra.shape != (K, 3):
        raise DimensionError(
            f"q must be ({K}, 4), n ({K}, N_m) and position ({K}, 3); got {qa.shape}, "
            f"{na.shape}, {ra.shape}."
        )
    if hold not in ("average", "sample"):
        raise ParameterError(f"hold must be 'average' or 'sample', got {hold!r}.")
    s = thrust_regressor(qa, na)  # the filter's a1 = κ s - g e3 uses the same one
    if hold == "average":
        s = np.vstack([0.5 * (s[:-1] + s[1:]), s[-1:]])
    u = np.hstack([s, np.ones((K, 1))])
    return ExperimentLog(
        ta,
        u,
        ra,
        NAV_INPUTS,
        NAV_OUTPUTS,
        units={k: NAV_UNITS[k] for k in (*NAV_INPUTS, *NAV_OUTPUTS)},
        name=name,
        meta={"model": "000 navigation: v' = thrust_gain s - g e3 - drag v"},
    )


def despike(y: ArrayLike, window: int = 5) -> np.ndarray:
    """000's median filter applied offline: the centred running median of ``window``
    samples per column (MATLAB ``medfilt1(y, window, 'truncate')``; edges use the
    nearest sample instead of truncating, the same for a window of 5 on any reading
    that does not change sign there). Removes the sonar's outliers (0 m, 5 m) without
    the causal filter's delay of ``(window - 1) / 2`` samples."""
    if isinstance(window, bool) or int(window) != window or window < 3 or window % 2 == 0:
        raise ParameterError(f"window must be an odd integer >= 3, got {window!r}.")
    ya = np.asarray(y, dtype=float)
    size = (int(window),) + (1,) * (ya.ndim - 1)
    return ndimage.median_filter(ya, size=size, mode="nearest")


def navigation_truth(params: Any, drag: ArrayLike = (0.0, 0.0, 0.0)) -> dict[str, float]:
    """The navigation parameters of an :class:`~rotorlab.models.EagleParams` (and a linear
    drag ``(k_x, k_y, k_z)`` in kg/s with ``k_x = k_y``): ``thrust_gain = C_T ρ D⁴ / m``,
    ``drag_xy = k_x / m``, ``drag_z = k_z / m``."""
    k = np.asarray(drag, dtype=float).reshape(-1)
    if k.size != 3 or k[0] != k[1]:
        raise ParameterError(f"drag must be (k_xy, k_xy, k_z) in kg/s, got {drag!r}.")
    return {
        "thrust_gain": params.C_T * params.rho * params.D**4 / params.m,
        "drag_xy": float(k[0]) / params.m,
        "drag_z": float(k[2]) / params.m,
    }


def thrust_coefficient(estimate: Any, params: Any) -> tuple[float, float]:
    """``(C_T, std error)`` from an estimated ``thrust_gain`` given ``m``, ``ρ``, ``D`` of
    ``params`` (an :class:`~rotorlab.models.EagleParams`): ``C_T = κ m / (ρ D⁴)``."""
    scale = params.m / (params.rho * params.D**4)
    return estimate.value("thrust_gain") * scale, estimate.std_error("thrust_gain") * scale


def mass_from_thrust_gain(estimate: Any, params: Any) -> tuple[float, float]:
    """``(m [kg], std error)`` from an estimated ``thrust_gain`` given ``C_T``, ``ρ``, ``D``
    of ``params``: ``m = C_T ρ D⁴ / κ`` (first-order error ``m se_κ / κ``)."""
    k, se = estimate.value("thrust_gain"), estimate.std_error("thrust_gain")
    m = params.C_T * params.rho * params.D**4 / k
    return m, m * se / k
