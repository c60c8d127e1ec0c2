"""Excitation signals for identification experiments, sampled on a time grid.

Every function returns the input samples ``u_k = u(t_k)`` on the given grid ``t`` [s]
(shape ``(K,)``), in the unit of the input they drive (N m for the wheel pendulum's
torque); the simulator holds each sample over its period (zero-order hold), as a rig's
DAC does. Frequencies are angular, in rad/s, as reference 002 gives them (its cosine
experiments at 4 ... 72 rad/s, sect. 2.3 and 2.6).

- :func:`cosine`: ``a cos(w t) + offset``; 002 chose cosines over sines "such that the
  pendulum would oscillate symmetrically about the vertical axis" (sect. 2.3.1).
- :func:`chirp`: a linear or logarithmic frequency sweep from ``w0`` to ``w1``.
- :func:`prbs`: a maximum-length pseudo-random binary sequence (±amplitude), each bit
  held ``hold`` samples (flat spectrum up to about ``1 / (hold dt)`` Hz).
- :func:`steps`: a piecewise-constant signal (levels switched at given times).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy import signal as _sig

from rotorlab.errors import DimensionError, NonFiniteError, ParameterError

__all__ = ["chirp", "cosine", "prbs", "steps", "time_grid"]


def time_grid(t_final: float, dt: float) -> np.ndarray:
    """``t_k = k dt``, k = 0..K with ``K dt = t_final`` (the grid of :func:`rotorlab.sim.simulate`).

    Raises ParameterError unless ``t_final`` is a positive whole multiple of ``dt``.
    """
    for name, v in (("t_final", t_final), ("dt", dt)):
        if not (np.isfinite(v) and v > 0):
            raise ParameterError(f"{name} must be a positive finite number of seconds, got {v}.")
    k = round(t_final / dt)
    if k < 1 or abs(k * dt - t_final) > 1e-9 * t_final:
        raise ParameterError(
            f"t_final = {t_final} s is not a whole multiple of dt = {dt} s; choose t_final = "
            f"{max(k, 1) * dt:g} s."
        )
    return np.arange(k + 1) * dt


def _grid(t: ArrayLike) -> np.ndarray:
    ta = np.asarray(t, dtype=float)
    if ta.ndim != 1 or ta.size < 1:
        raise DimensionError(f"t must be a 1-D time grid in s, got shape {ta.shape}.")
    if not np.all(np.isfinite(ta)):
        raise NonFiniteError("t must be finite.")
    return ta


def _finite(name: str, v: float) -> float:
    v = float(v)
    if not np.isfinite(v):
        raise ParameterError(f"{name} must be finite, got {v}.")
    return v


def cosine(
    t: ArrayLike, *, frequency: float, amplitude: float = 1.0, offset: float = 0.0
) -> np.ndarray:
    """``amplitude cos(frequency t) + offset`` (frequency in rad/s; 002 sect. 2.3.1)."""
    ta = _grid(t)
    w = _finite("frequency", frequency)
    if w < 0:
        raise ParameterError(f"frequency must be >= 0 rad/s, got {w}.")
    return _finite("amplitude", amplitude) * np.cos(w * ta) + _finite("offset", offset)


def chirp(
    t: ArrayLike,
    *,
    w0: float,
    w1: float,
    amplitude: float = 1.0,
    method: str = "linear",
) -> np.ndarray:
    """A cosine sweep from ``w0`` rad/s at ``t[0]`` to ``w1`` rad/s at ``t[-1]``.

    ``method`` is ``"linear"`` (instantaneous frequency linear in t) or ``"logarithmic"``
    (geometric; both frequencies > 0). Phase zero at ``t[0]`` (a cosine, like 002's).
    """
    ta = _grid(t)
    if method not in ("linear", "logarithmic"):
        raise ParameterError(f"chirp method must be 'linear' or 'logarithmic', got {method!r}.")
    w0, w1 = _finite("w0", w0), _finite("w1", w1)
    if w0 < 0 or w1 < 0 or (method == "logarithmic" and min(w0, w1) <= 0):
        raise ParameterError(
            f"chirp frequencies must be >= 0 rad/s (> 0 for a logarithmic sweep), got {w0}, {w1}."
        )
    span = ta[-1] - ta[0]
    if span <= 0:
        raise DimensionError("chirp needs a time grid with at least two distinct times.")
    tau = ta - ta[0]
    two_pi = 2.0 * np.pi
    return _finite("amplitude", amplitude) * _sig.chirp(
        tau, f0=w0 / two_pi, t1=span, f1=w1 / two_pi, method=method
    )


def prbs(n_samples: int, *, amplitude: float = 1.0, order: int = 8, hold: int = 1) -> np.ndarray:
    """A maximum-length binary sequence of ±``amplitude``, ``n_samples`` long.

    The ``order``-bit shift register (scipy.signal.max_len_seq, deterministic) has period
    ``2**order - 1`` bits; each bit is held ``hold`` samples and the sequence repeats.
    """
    if isinstance(n_samples, bool) or int(n_samples) != n_samples or n_samples < 1:
        raise ParameterError(f"n_samples must be an integer >= 1, got {n_samples!r}.")
    if isinstance(order, bool) or int(order) != order or not 2 <= order <= 32:
        raise ParameterError(f"prbs order must be an integer in 2..32, got {order!r}.")
    if isinstance(hold, bool) or int(hold) != hold or hold < 1:
        raise ParameterError(f"prbs hold must be an integer >= 1 sample, got {hold!r}.")
    bits = _sig.max_len_seq(int(order))[0].astype(float)
    seq = np.repeat(2.0 * bits - 1.0, int(hold))
    reps = -(-int(n_samples) // seq.size)
    return _finite("amplitude", amplitude) * np.tile(seq, reps)[: int(n_samples)]


def steps(t: ArrayLike, *, times: Sequence[float], levels: Sequence[float]) -> np.ndarray:
    """Piecewise constant: ``levels[0]`` before ``times[0]``, ``levels[i+1]`` from ``times[i]``.

    ``times`` [s] strictly increasing; ``len(levels) == len(times) + 1``.
    """
    ta = _grid(t)
    tt = np.asarray(times, dtype=float).reshape(-1)
    lv = np.asarray(levels, dtype=float).reshape(-1)
    if lv.size != tt.size + 1:
        raise DimensionError(
            f"steps needs one more level than switching times, got {lv.size} levels and "
            f"{tt.size} times."
        )
    if not (np.all(np.isfinite(tt)) and np.all(np.isfinite(lv))):
        raise NonFiniteError("steps times and levels must be finite.")
    if np.any(np.diff(tt) <= 0):
        raise ParameterError(f"steps times must be strictly increasing, got {tt}.")
    return lv[np.searchsorted(tt, ta, side="right")]
