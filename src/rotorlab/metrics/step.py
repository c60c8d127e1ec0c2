"""Step-response information: rise time, settling time, overshoot, peak, steady-state error.

``step_info(t, y, target=...)`` or ``step_info(result, output="z", target=...)``. The step
goes from ``initial`` (default ``y[0]``) to ``target`` (default the last sample ``y[-1]``);
with ``A = target - initial`` the step amplitude:

- rise time: from the first crossing of ``initial + 0.1 A`` to the first crossing of
  ``initial + 0.9 A`` (10-90 %);
- settling time: the time (from ``t[0]``) after which ``|y - target| <= band |A|`` for good
  (``band = 0.02``: the 2 % band); NaN if the last sample is still outside the band;
- overshoot: ``(peak - target) / A`` as a fraction (0 when the response never passes the
  target), the peak taken in the direction of the step;
- steady-state error: ``target - y[-1]`` (0 when ``target`` is left at its default).

Crossing times are linearly interpolated between samples, so they are exact to
``O(h^2)`` for a smooth response sampled every ``h``. The peak is the largest sample (no
interpolation). Times are measured from ``t[0]``; use ``t_start`` when the step is applied
later (``t`` is then measured from the first kept sample, which should be the step time).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotorlab.errors import DimensionError, DomainError, InvalidOptionError
from rotorlab.metrics.errors import error_signal, signal_of

__all__ = ["StepInfo", "recovery_time", "step_info"]

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class StepInfo:
    """Step-response characteristics (see the module docstring for the definitions).

    Attributes
    ----------
    rise_time, settling_time, peak_time : float
        Seconds (NaN where the response never reaches the level or never settles).
    overshoot : float
        Fraction of the step amplitude (0.25 = 25 %), >= 0.
    peak : float
        Extreme value in the direction of the step, units of the signal.
    steady_state_error : float
        ``target - y[-1]``, units of the signal.
    initial, target : float
        Start and end values of the step.
    band : float
        Relative settling band used.
    """

    rise_time: float
    settling_time: float
    overshoot: float
    peak: float
    peak_time: float
    steady_state_error: float
    initial: float
    target: float
    band: float

    def __post_init__(self) -> None:
        if not (0.0 < self.band < 1.0):
            raise InvalidOptionError(f"band must be in (0, 1), got {self.band}.")
        if self.overshoot < 0.0:
            raise DomainError(f"overshoot must be >= 0, got {self.overshoot}.")


def _first_crossing(t: FloatArray, s: FloatArray, level: float) -> float:
    """First time the increasing-direction signal ``s`` reaches ``level`` (interpolated)."""
    idx = np.flatnonzero(s >= level)
    if idx.size == 0:
        return float("nan")
    i = int(idx[0])
    if i == 0:
        return float(t[0])
    s0, s1 = s[i - 1], s[i]
    return float(t[i - 1] + (level - s0) / (s1 - s0) * (t[i] - t[i - 1]))


def _one(t: FloatArray, y: FloatArray, initial: float, target: float, band: float) -> StepInfo:
    amp = target - initial
    if amp == 0.0:
        raise DomainError(
            f"the step amplitude target - initial is 0 (both {target}); give the step's "
            "target value explicitly."
        )
    s = (y - initial) / amp  # normalized: 0 -> 1 in the direction of the step
    t0 = float(t[0])
    rise = _first_crossing(t, s, 0.9) - _first_crossing(t, s, 0.1)
    dev = np.abs(s - 1.0)
    outside = np.flatnonzero(dev > band)
    if outside.size == 0:
        settle = 0.0
    elif outside[-1] == s.size - 1:
        settle = float("nan")
    else:
        i = int(outside[-1])
        d0, d1 = dev[i], dev[i + 1]
        settle = float(t[i] + (d0 - band) / (d0 - d1) * (t[i + 1] - t[i])) - t0
    k = int(np.argmax(s))
    return StepInfo(
        rise_time=float(rise),
        settling_time=settle,
        overshoot=float(max(s[k] - 1.0, 0.0)),
        peak=float(y[k]),
        peak_time=float(t[k]) - t0,
        steady_state_error=float(target - y[-1]),
        initial=float(initial),
        target=float(target),
        band=float(band),
    )


def step_info(
    source: Any,
    y: ArrayLike | None = None,
    *,
    output: str | None = None,
    target: float | None = None,
    initial: float | None = None,
    band: float = 0.02,
    signal: str = "y_true",
    t_start: float | None = None,
) -> StepInfo:
    """Step-response information of one signal.

    Parameters
    ----------
    source : (K,) array_like or SimResult
        Time vector (then ``y`` is the response) or a single-run result (then ``output``
        names the response; for a batch result pass ``result.run(k)``).
    y : (K,) array_like, optional
        The response samples.
    output : str, optional
        Output (or state) name of a result.
    target : float, optional
        Final value the step commands (default: the last sample, so the steady-state
        error is 0).
    initial : float, optional
        Value before the step (default: the first sample).
    band : float
        Relative settling band (default 0.02 = 2 %).
    signal : {"y_true", "y"}
        Output array of a result to read (true outputs by default).
    t_start : float, optional
        Use only samples with ``t >= t_start``; times are then measured from there.

    Returns
    -------
    StepInfo
    """
    if not (0.0 < band < 1.0):
        raise InvalidOptionError(f"band must be in (0, 1) (0.02 = 2 %), got {band}.")
    if y is None:
        if output is None:
            raise InvalidOptionError("give arrays (t, y) or a SimResult with output=<name>.")
        t, resp = signal_of(source, output, signal=signal)
        t, resp = error_signal(t, resp, t_start=t_start)
    else:
        t, resp = error_signal(source, y, t_start=t_start)
    if resp.ndim != 1:
        raise DimensionError(
            f"step_info takes one response of shape (K,), got {resp.shape}; call it per "
            "column (e.g. y[:, k]) for a batch."
        )
    y_init = float(resp[0]) if initial is None else float(initial)
    y_final = float(resp[-1]) if target is None else float(target)
    return _one(t, resp, y_init, y_final, float(band))


def recovery_time(
    t: ArrayLike,
    e: ArrayLike,
    tol: float,
    *,
    t_start: float | None = None,
    t_end: float | None = None,
) -> float:
    """Time from ``t_start`` after which ``|e| <= tol`` for good (until ``t_end``).

    The settling time to an absolute band: use it for an error that should return to 0
    (a disturbance rejected, an angle that leaves 0 and comes back), where
    :func:`step_info`'s band relative to a step amplitude does not apply. The exit of
    the band is linearly interpolated between samples. Returns 0 when the error is
    inside the band from ``t_start`` on, NaN when it is still outside at the last sample
    of the window.

    Parameters
    ----------
    t : (K,) array_like
        Sample times, s.
    e : (K,) array_like
        The error (signal minus its target).
    tol : float
        The band, in the error's unit (> 0).
    t_start, t_end : float, optional
        The window (default: the whole record); times are measured from ``t_start``.
    """
    tol = float(tol)
    if not (np.isfinite(tol) and tol > 0.0):
        raise InvalidOptionError(f"tol must be a positive band in the error's unit, got {tol}.")
    tt, ee = error_signal(t, e, t_start=t_start)
    if ee.ndim != 1:
        raise DimensionError(f"recovery_time takes one error of shape (K,), got {ee.shape}.")
    if t_end is not None:
        keep = tt <= float(t_end)
        tt, ee = tt[keep], ee[keep]
    if tt.size == 0:
        raise DomainError("no samples in the window [t_start, t_end].")
    dev = np.abs(ee)
    outside = np.flatnonzero(dev > tol)
    if outside.size == 0:
        return 0.0
    i = int(outside[-1])
    if i == dev.size - 1:
        return float("nan")
    d0, d1 = dev[i], dev[i + 1]
    return float(tt[i] + (d0 - tol) / (d0 - d1) * (tt[i + 1] - tt[i]) - tt[0])
