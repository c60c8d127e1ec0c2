"""A scheduled outage of a sensor: no sample inside given time windows.

:class:`~rotorlab.sim.Sensor`'s ``dropout_probability`` loses samples at random; a
scripted test (a mission's "camera dropout of 3 s") needs the loss at known times.
:class:`SensorOutage` wraps a sensor with ``hold=False`` (readings NaN when not new,
:mod:`rotorlab.sim.sensors`, "Freshness") and returns NaN for every sample taken at a
time ``t`` with ``start <= t < end`` of one of its windows [s]: the law sees no new
reading, exactly as at the steps between samples. The wrapped sensor still draws its
noise at those samples (its random stream, hence the readings after the outage, are the
same as without it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rotorlab.errors import ParameterError

__all__ = ["SensorOutage"]


@dataclass(frozen=True, eq=False)
class SensorOutage:
    """``sensor`` silent inside ``windows`` (module docstring).

    Parameters
    ----------
    sensor : Sensor
        A sensor with ``hold=False``.
    windows : sequence of (start, end)
        s; the outages, ``0 <= start < end``, in increasing order, not overlapping.
    """

    sensor: Any
    windows: Sequence[tuple[float, float]]

    def __post_init__(self) -> None:
        if getattr(self.sensor, "hold", True):
            raise ParameterError(
                "SensorOutage needs a sensor with hold=False (a held reading would repeat "
                "the last sample through the outage, not report it missing): "
                "dataclasses.replace(sensor, hold=False)."
            )
        ws: list[tuple[float, float]] = []
        last = -math.inf
        for i, w in enumerate(self.windows):
            try:
                a, b = (float(v) for v in w)
            except (TypeError, ValueError):
                raise ParameterError(
                    f"SensorOutage windows[{i}] must be (start, end) in s, got {w!r}."
                ) from None
            if not (math.isfinite(a) and math.isfinite(b) and 0.0 <= a < b):
                raise ParameterError(
                    f"SensorOutage windows[{i}] = {w!r} must satisfy 0 <= start < end (s)."
                )
            if a < last:
                raise ParameterError(
                    f"SensorOutage windows must be increasing and disjoint; windows[{i}] = "
                    f"{w!r} starts before the previous one ends ({last:g} s)."
                )
            ws.append((a, b))
            last = b
        object.__setattr__(self, "windows", tuple(ws))

    @property
    def outputs(self) -> tuple[str, ...]:
        """The wrapped sensor's outputs."""
        return tuple(self.sensor.outputs)

    @property
    def dt(self) -> float | None:
        """The wrapped sensor's sample period (s)."""
        return self.sensor.dt  # type: ignore[no-any-return]

    @property
    def hold(self) -> bool:
        """False (NaN between samples and through an outage)."""
        return False

    @property
    def name(self) -> str | None:
        """The wrapped sensor's tag."""
        return getattr(self.sensor, "name", None)

    @property
    def needs_rng(self) -> bool:
        """The wrapped sensor's need of a Generator (:mod:`rotorlab.sim.bind`)."""
        return bool(getattr(self.sensor, "needs_rng", True))

    def silent(self, t: float) -> bool:
        """True when ``t`` (s) lies in an outage window."""
        return any(a <= t < b for a, b in self.windows)

    def init(self, rng: np.random.Generator | None, batch_shape: tuple[int, ...]) -> Any:
        """The wrapped sensor's state."""
        return self.sensor.init(rng, batch_shape)

    def measure(self, state: Any, t: float, y_true: np.ndarray) -> tuple[np.ndarray, Any]:
        """The wrapped sensor's sample, NaN inside an outage."""
        y, s = self.sensor.measure(state, t, y_true)
        if self.silent(float(t)):
            y = np.full_like(np.asarray(y, dtype=float), np.nan)
        return y, s
