"""The protocols of the closed loop's parts: what :func:`~rotorlab.sim.simulate` calls.

Each part is an object with the members below, used in the per-period order of
:mod:`rotorlab.sim.loop` (its module docstring is the loop contract; the step numbers
here are its steps). Every method is pure: it returns a new state instead of mutating
the old one. Shapes: ``...`` is the batch shape (empty for a single run).

The protocols, with the step of the loop that calls them::

    Disturbance         channels; init(rng, batch_shape)                    step 1
                        sample(s, t, x) -> (values (..., len(channels)), s)
    SensorLike          outputs; init(rng, batch_shape)                     step 3
                        measure(s, t, y_true) -> (y (..., len(outputs)), s)
    Reference           size; init(); step(s, t, x) -> (r, s, events)       step 4
    Actuator            init(u0); apply(s, u_cmd, dt) -> (u, s)             step 6
    StopConditionLike   status; bind(model) -> BoundStopCondition           before the run
    BoundStopCondition  status; check(t, x, u) -> mask                      after step 6
                        reason(t, x, u, i) -> str

Optional members, read with a default when absent (so they are not protocol members
and ``isinstance`` does not require them):

- ``needs_rng`` (sensors, disturbances; default True): a part that is not random says
  ``needs_rng = False``; any other one makes ``simulate`` require an ``rng``.
- ``dt`` (sensors; default None): the sample period in s, a whole multiple of the law
  period; None samples at every law step. The loop holds the output in between.
- ``hold`` (sensors; default True): False makes the loop write NaN at the law steps
  between the sensor's samples, so a law sees each reading once (the freshness flag of
  :class:`~rotorlab.sim.Sensor`).
- ``name`` (sensors): a tag for the measurement names when two sensors measure the same
  output (``"<name>.<output>"``; default ``"sensor<i>"``).

The protocols are ``runtime_checkable``: ``isinstance(part, Actuator)`` checks that the
members exist (not their signatures). :class:`~rotorlab.sim.Sensor`,
:class:`~rotorlab.sim.StopCondition` and the concrete parts of :mod:`rotorlab.sim` follow
them; units and conventions are those of ``docs/conventions.md``.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from rotorlab.sim.result import Event

__all__ = [
    "Actuator",
    "BoundStopCondition",
    "Disturbance",
    "Reference",
    "SensorLike",
    "StopConditionLike",
]


@runtime_checkable
class SensorLike(Protocol):
    """A sensor: measures some model outputs (step 3 of the loop).

    ``measure`` is called at the sensor's sample times (``dt``, optional) with the true
    outputs it names, ``y_true`` of shape ``(..., len(outputs))``, and returns the
    measurement of the same shape and its new state.
    """

    @property
    def outputs(self) -> tuple[str, ...]:
        """The model output names it measures, in the order of its measurement."""
        ...

    def init(self, rng: np.random.Generator | None, batch_shape: tuple[int, ...]) -> Any:
        """The initial state for ``batch_shape`` runs (``rng`` None when not random)."""
        ...

    def measure(self, state: Any, t: float, y_true: np.ndarray) -> tuple[np.ndarray, Any]:
        """One sample at time ``t`` (s): ``(y_meas, state')``."""
        ...


@runtime_checkable
class Disturbance(Protocol):
    """A disturbance: values on some of the model's disturbance channels (step 1).

    The loop samples every disturbance at the law instant ``t_k`` with the true state
    ``x_k``, adds the values into the model's disturbance vector and holds the sum over
    the law period.
    """

    @property
    def channels(self) -> tuple[str, ...]:
        """The disturbance channel names (of ``model.disturbances``) it writes."""
        ...

    def init(self, rng: np.random.Generator | None, batch_shape: tuple[int, ...]) -> Any:
        """The initial state for ``batch_shape`` runs (``rng`` None when not random)."""
        ...

    def sample(self, state: Any, t: float, x: np.ndarray) -> tuple[np.ndarray, Any]:
        """``(values (..., len(channels)), state')`` at time ``t`` (s) and state ``x``."""
        ...


@runtime_checkable
class Reference(Protocol):
    """A reference: the law's reference vector at each law instant (step 4).

    ``x`` is the true plant state (``(n,)`` or ``(N, n)``), so a stateful reference (a
    checkpoint course) can react to the plant and report events.
    """

    @property
    def size(self) -> int:
        """Number of reference channels (the law's ``nref``)."""
        ...

    def init(self) -> Any:
        """The initial state."""
        ...

    def step(self, state: Any, t: float, x: np.ndarray) -> tuple[np.ndarray, Any, list[Event]]:
        """``(r (q,) or (..., q), state', events)`` at time ``t`` (s)."""
        ...


@runtime_checkable
class Actuator(Protocol):
    """An actuator between the law's command and the plant input (step 6).

    The loop applies the actuators in order to the law output, then the model's input
    bounds clip the result, which is held over the law period ``dt``.
    """

    def init(self, u0: np.ndarray) -> Any:
        """The initial state from the applied input before the first sample, ``(..., m)``."""
        ...

    def apply(self, state: Any, u_cmd: np.ndarray, dt: float) -> tuple[np.ndarray, Any]:
        """``(u_applied (..., m), state')`` for the command ``u_cmd`` and period ``dt`` (s)."""
        ...


@runtime_checkable
class BoundStopCondition(Protocol):
    """A stop condition bound to one model: checked on each law sample (after step 6)."""

    @property
    def status(self) -> str:
        """The outcome status it produces (``"stopped"`` or ``"diverged"``)."""
        ...

    def check(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Boolean of the batch shape of ``x``: which runs stop at ``(t, x_k, u_cmd_k)``."""
        ...

    def reason(self, t: float, x: np.ndarray, u: np.ndarray, i: int | None) -> str:
        """Why run ``i`` (None: a single run) stops, naming the quantity and the time."""
        ...


@runtime_checkable
class StopConditionLike(Protocol):
    """A stop condition as given to ``simulate``: resolves its names once, before the run."""

    @property
    def status(self) -> str:
        """The outcome status it produces (``"stopped"`` or ``"diverged"``)."""
        ...

    def bind(self, model: Any) -> BoundStopCondition:
        """The condition bound to ``model``'s names (raises for an unknown name)."""
        ...
