"""Preprocessing of experiment logs: 002's high-pass filter, detrending, resampling, calibration.

- :func:`highpass` / :func:`highpass_002`: the first-order high-pass ``s / (s + a)``
  discretized with zero-order hold, as Simulink's transfer-function block does:
  ``H(z) = (z - 1) / (z - exp(-a h))`` (exact: ``s/(s+a) = 1 - a/(s+a)`` and the ZOH of
  ``a/(s+a)`` is ``(1 - p)/(z - p)``). Reference 002 (sect. 2.3.2) writes the filter as
  ``s / (s + tau)`` with ``tau = 1.2`` and prints its discretization ``(z - 1)/(z -
  0.9881)`` at h = 0.01 s: ``exp(-1.2 * 0.01) = 0.98807``, so the pole is at s = -1.2
  rad/s. 002 also calls ``1/tau = 0.833 rad/s`` the cutoff, which its own discrete pole
  contradicts (a pole at -0.833 rad/s would discretize to 0.99170); we follow the
  printed discrete filter: corner 1.2 rad/s.
- :func:`detrend`: remove the mean or a least-squares line from outputs (and inputs).
- :func:`resample`: onto a uniform grid; outputs interpolated linearly, inputs held
  (zero-order hold, as the rig applied them).
- :func:`calibrate_002`: 002's sensor map (sect. 2.1): raw readings ``theta1`` (first arm,
  from the vertical) and ``theta2`` (second arm relative to the first), opposite sign
  to the model and about 5 units per revolution, become ``alpha = -s (theta1 - o1)``,
  ``beta = alpha - s (theta2 - o2)`` with ``s = 2 pi / 5`` rad per unit and the offsets
  ``o1, o2`` the readings at the calibration pose (case 1, hanging).

A filter applied to the measured outputs must be applied to the simulated ones too
(:func:`rotorlab.ident.estimate` does, given ``prefilter=``), so the model is fitted to
what the filter passes and not to the drift it removes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy import signal as _sig

from rotorlab._arrays import frozen
from rotorlab.errors import DimensionError, InvalidOptionError, ParameterError
from rotorlab.ident.logs import ExperimentLog

__all__ = [
    "TAU_002",
    "DiscreteFilter",
    "calibrate_002",
    "detrend",
    "highpass",
    "highpass_002",
    "resample",
]

#: 002 sect. 2.3.2: the high-pass filter's "tau" (the pole of s/(s + tau), rad/s).
TAU_002 = 1.2


@dataclasses.dataclass(frozen=True, eq=False)
class DiscreteFilter:
    """A discrete SISO filter ``H(z) = b(z) / a(z)`` (coefficients in descending powers of z).

    Applied to each column independently from rest (zero initial state, as a real-time
    filter block starts), along the time axis.
    """

    b: np.ndarray
    a: np.ndarray
    dt: float

    def __post_init__(self) -> None:
        b = np.array(self.b, dtype=float).reshape(-1)
        a = np.array(self.a, dtype=float).reshape(-1)
        if a.size < 1 or a[0] == 0 or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            raise ParameterError("DiscreteFilter needs finite coefficients with a[0] != 0.")
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ParameterError(f"DiscreteFilter dt must be > 0 s, got {self.dt}.")
        object.__setattr__(self, "b", frozen(b / a[0]))
        object.__setattr__(self, "a", frozen(a / a[0]))

    def __call__(self, x: ArrayLike) -> np.ndarray:
        """Filter ``x`` of shape (K,) or (K, p) along axis 0 from rest."""
        return _sig.lfilter(self.b, self.a, np.asarray(x, dtype=float), axis=0)

    def apply(self, log: ExperimentLog, outputs: Sequence[str] | None = None) -> ExperimentLog:
        """``log`` with the named outputs (default all) filtered; refuses a different dt."""
        if not log.is_uniform() or abs(log.dt - self.dt) > 1e-9 * self.dt:
            raise ParameterError(
                f"filter designed for dt = {self.dt} s, log {log.name!r} has dt = {log.dt:g} s "
                "(or a non-uniform grid); resample the log or design the filter for its dt."
            )
        names = log.outputs if outputs is None else tuple(outputs)
        y = log.y.copy()
        for n in names:
            j = log.outputs.index(n) if n in log.outputs else None
            if j is None:
                raise ParameterError(f"log {log.name!r} has no output {n!r}.")
            y[:, j] = self(y[:, j])
        return log.replace(y=y, meta={**log.meta, "filtered": f"{list(names)} by {self!r}"})

    def __repr__(self) -> str:
        b = [round(float(v), 6) for v in self.b]
        a = [round(float(v), 6) for v in self.a]
        return f"DiscreteFilter(b={b}, a={a}, dt={self.dt})"


def highpass(corner: float, dt: float) -> DiscreteFilter:
    """``s / (s + corner)`` (corner in rad/s), ZOH at ``dt``: (z - 1)/(z - e^{-corner dt})."""
    if not (math.isfinite(corner) and corner > 0):
        raise ParameterError(f"high-pass corner must be > 0 rad/s, got {corner}.")
    if not (math.isfinite(dt) and dt > 0):
        raise ParameterError(f"dt must be > 0 s, got {dt}.")
    p = math.exp(-corner * dt)
    return DiscreteFilter([1.0, -1.0], [1.0, -p], dt)


def highpass_002(dt: float = 0.01) -> DiscreteFilter:
    """002's filter s/(s + 1.2) (module docstring): (z - 1)/(z - 0.98807) at dt = 0.01 s."""
    return highpass(TAU_002, dt)


def detrend(log: ExperimentLog, kind: str = "linear", *, inputs: bool = False) -> ExperimentLog:
    """Remove the mean (``kind="constant"``) or the least-squares line (``"linear"``) from
    every output (and every input when ``inputs=True``), per column."""
    if kind not in ("linear", "constant"):
        raise InvalidOptionError(f"detrend kind must be 'linear' or 'constant', got {kind!r}.")
    y = _sig.detrend(log.y, axis=0, type=kind)
    u = _sig.detrend(log.u, axis=0, type=kind) if inputs else log.u
    return log.replace(y=y, u=u, meta={**log.meta, "detrended": kind})


def resample(log: ExperimentLog, dt: float) -> ExperimentLog:
    """``log`` on the uniform grid ``t0 + k dt`` within its span: outputs linearly
    interpolated, inputs held from the latest sample (zero-order hold)."""
    if not (math.isfinite(dt) and dt > 0):
        raise ParameterError(f"resample dt must be > 0 s, got {dt}.")
    t0, t1 = log.t[0], log.t[-1]
    n = math.floor((t1 - t0) / dt + 1e-9) + 1
    if n < 2:
        raise ParameterError(f"log {log.name!r} spans {t1 - t0:g} s, shorter than dt = {dt} s.")
    t = t0 + np.arange(n) * dt
    y = np.column_stack([np.interp(t, log.t, log.y[:, j]) for j in range(log.y.shape[1])])
    idx = np.clip(np.searchsorted(log.t, t + 1e-12 * dt, side="right") - 1, 0, log.t.size - 1)
    return log.replace(t=t, u=log.u[idx], y=y, meta={**log.meta, "resampled": f"dt = {dt:g} s"})


def calibrate_002(
    theta1: ArrayLike,
    theta2: ArrayLike,
    *,
    offsets: tuple[float, float] = (0.0, 0.0),
    units_per_revolution: float = 5.0,
) -> tuple[np.ndarray, np.ndarray]:
    """002 sect. 2.1: raw ``(theta1, theta2)`` -> model angles ``(alpha, beta)`` [rad].

    ``alpha = -s (theta1 - o1)``, ``beta = alpha - s (theta2 - o2)``, ``s = 2 pi /
    units_per_revolution`` (002: max - min over a revolution is about 5, so s = 2 pi / 5).
    """
    t1 = np.asarray(theta1, dtype=float)
    t2 = np.asarray(theta2, dtype=float)
    if t1.shape != t2.shape:
        raise DimensionError(f"theta1 and theta2 differ in shape: {t1.shape} vs {t2.shape}.")
    if not (math.isfinite(units_per_revolution) and units_per_revolution > 0):
        raise ParameterError(f"units_per_revolution must be > 0, got {units_per_revolution}.")
    s = 2.0 * math.pi / units_per_revolution
    alpha = -s * (t1 - offsets[0])
    beta = alpha - s * (t2 - offsets[1])
    return alpha, beta
