"""Performance metrics of simulated (or measured) responses.

- :mod:`~rotorlab.metrics.errors`: ``iae``, ``ise``, ``itae``, ``rms``, ``max_error``
  (trapezoidal rule on the recorded grid), ``error_signal``, ``signal_of``.
- :mod:`~rotorlab.metrics.step`: ``step_info`` -> :class:`StepInfo` (10-90 % rise time,
  settling time to a band, overshoot, peak, steady-state error); ``recovery_time`` (time
  until an error stays inside an absolute band).
- :mod:`~rotorlab.metrics.effort`: ``control_effort`` and ``saturation_fraction``
  (zero-order-hold rule, exact for held inputs).

Every function takes plain arrays ``(t, e)`` or a :class:`~rotorlab.sim.SimResult` and a
signal name.
"""

from rotorlab.metrics.effort import control_effort, saturation_fraction
from rotorlab.metrics.errors import error_signal, iae, ise, itae, max_error, rms, signal_of
from rotorlab.metrics.step import StepInfo, recovery_time, step_info

__all__ = [
    "StepInfo",
    "control_effort",
    "error_signal",
    "iae",
    "ise",
    "itae",
    "max_error",
    "recovery_time",
    "rms",
    "saturation_fraction",
    "signal_of",
    "step_info",
]
