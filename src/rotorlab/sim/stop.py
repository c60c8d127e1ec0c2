"""Stop conditions: end a run cleanly, with a reason, when something goes out of bounds.

A stop condition is checked after each recorded law sample ``t_k`` on the true state
``x_k`` and the law output ``u_cmd_k``. Protocol (typed in :mod:`rotorlab.sim.protocols`
as ``StopConditionLike`` and ``BoundStopCondition``)::

    status: str                                   # outcome status it produces
    bind(model) -> bound                          # resolve names once, before the run
    bound.check(t, x, u) -> mask                  # bool of shape x.shape[:-1]: stop these
    bound.reason(t, x, u, i) -> str               # why run ``i`` (None: single run) stops

:class:`NonFinite` is always on in :func:`~rotorlab.sim.simulate` (a NaN or inf in the
state gives ``"diverged"``; in the command, ``"diverged"`` with the reason
``"law produced a non-finite command (NaN or inf) at t = ..."``).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rotorlab.errors import InvalidNamesError, InvalidOptionError
from rotorlab.sim.result import STATUSES

__all__ = ["NonFinite", "Predicate", "StateBounds", "StopCondition"]


def _at(a: np.ndarray, i: int | None) -> np.ndarray:
    return a if i is None else a[i]


class StopCondition(ABC):
    """Base class: ``status``, ``bind(model)``, ``check``, ``reason`` (module docstring)."""

    status: str = "stopped"

    def bind(self, model: Any) -> StopCondition:
        return self

    @abstractmethod
    def check(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Boolean per run (batch shape): has the condition triggered at (t, x, u)?"""

    @abstractmethod
    def reason(self, t: float, x: np.ndarray, u: np.ndarray, i: int | None) -> str:
        """Why run ``i`` (None for a single run) stopped, with the state and the time."""


@dataclass(frozen=True, eq=False)
class StateBounds(StopCondition):
    """Stop when a named state leaves ``[lower[name], upper[name]]``.

    Parameters
    ----------
    lower, upper : mapping of state name to float
        Bounds in the state's units (missing names are unbounded on that side).
    status : {"diverged", "stopped"}
        Outcome status (default ``"diverged"``: a state out of its physical envelope).
    """

    lower: Mapping[str, float] = field(default_factory=dict)
    upper: Mapping[str, float] = field(default_factory=dict)
    status: str = "diverged"
    _idx: tuple[int, ...] = field(default=(), repr=False)
    _lo: np.ndarray | None = field(default=None, repr=False)
    _hi: np.ndarray | None = field(default=None, repr=False)
    _names: tuple[str, ...] = field(default=(), repr=False)

    def __post_init__(self) -> None:
        if self.status not in ("diverged", "stopped"):
            raise InvalidOptionError(
                f"StateBounds status must be 'diverged' or 'stopped', got {self.status!r}."
            )
        for side in ("lower", "upper"):
            bounds = dict(getattr(self, side))
            for k, v in bounds.items():
                if not isinstance(k, str) or not isinstance(v, (int, float, np.floating)):
                    raise InvalidOptionError(
                        f"StateBounds {side} maps state names to numbers, got {k!r}: {v!r}."
                    )
                if math.isnan(float(v)):
                    raise InvalidOptionError(f"StateBounds {side}[{k!r}] is NaN.")
            object.__setattr__(self, side, bounds)
        if not self.lower and not self.upper:
            raise InvalidOptionError("StateBounds needs at least one lower or upper bound.")
        for k in self.lower:
            if k in self.upper and self.lower[k] > self.upper[k]:
                raise InvalidOptionError(
                    f"StateBounds for {k!r}: lower {self.lower[k]} > upper {self.upper[k]}."
                )

    def bind(self, model: Any) -> StateBounds:
        states = tuple(model.states)
        names = sorted(set(self.lower) | set(self.upper), key=str)
        unknown = [n for n in names if n not in states]
        if unknown:
            raise InvalidNamesError(
                f"StateBounds names {unknown} are not states of {type(model).__name__}; "
                f"its states are {list(states)}."
            )
        idx = tuple(states.index(n) for n in names)
        lo = np.array([self.lower.get(n, -np.inf) for n in names], dtype=float)
        hi = np.array([self.upper.get(n, np.inf) for n in names], dtype=float)
        b = StateBounds(self.lower, self.upper, self.status)
        object.__setattr__(b, "_idx", idx)
        object.__setattr__(b, "_lo", lo)
        object.__setattr__(b, "_hi", hi)
        object.__setattr__(b, "_names", tuple(names))
        return b

    def index_form(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(indices, lower, upper)`` of a bound condition: state ``indices[j]`` must stay
        in ``[lower[j], upper[j]]`` (±inf where a side is unbounded); arrays read-only.

        For backends (the compiled loop). Raises :class:`TypeError` before :meth:`bind`.
        """
        if self._lo is None or self._hi is None:
            raise TypeError("StateBounds.index_form() needs a bound condition: call bind(model).")
        idx = np.array(self._idx, dtype=np.int64)
        idx.setflags(write=False)
        lo, hi = self._lo.copy(), self._hi.copy()
        lo.setflags(write=False)
        hi.setflags(write=False)
        return idx, lo, hi

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled check (:func:`rotorlab.sim.part_kernels.bounds_check`)."""
        from rotorlab.sim.kernels import Kernel

        return Kernel(
            functions={"check": "rotorlab.sim.part_kernels:bounds_check"},
            data=self.index_form(),
            state=np.zeros((ctx.n_runs, 0)),
            label="StateBounds",
        )

    def check(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        v = x[..., list(self._idx)]
        return np.asarray(((v < self._lo) | (v > self._hi)).any(axis=-1))

    def reason(self, t: float, x: np.ndarray, u: np.ndarray, i: int | None) -> str:
        v = _at(x, i)[list(self._idx)]
        assert self._lo is not None and self._hi is not None
        for name, val, lo, hi in zip(self._names, v, self._lo, self._hi, strict=True):
            if val < lo:
                return (
                    f"state {name!r} = {val:.6g} fell below its lower bound {lo:g} at t = {t:g} s"
                )
            if val > hi:
                return f"state {name!r} = {val:.6g} exceeded its upper bound {hi:g} at t = {t:g} s"
        return f"state bounds violated at t = {t:g} s"


@dataclass(frozen=True, eq=False)
class NonFinite(StopCondition):
    """Stop when the state is NaN/inf (``"diverged"``); always on in ``simulate``."""

    status: str = "diverged"
    states: tuple[str, ...] = ()

    def bind(self, model: Any) -> NonFinite:
        return NonFinite(self.status, tuple(model.states))

    def check(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return ~np.isfinite(x).all(axis=-1)

    def reason(self, t: float, x: np.ndarray, u: np.ndarray, i: int | None) -> str:
        v = _at(x, i)
        bad = [n for n, ok in zip(self.states, np.isfinite(v), strict=True) if not ok]
        return f"state {', '.join(repr(b) for b in bad)} became non-finite at t = {t:g} s"


@dataclass(frozen=True, eq=False)
class Predicate(StopCondition):
    """Stop when ``fn(t, x, u)`` is true, with outcome ``status`` and ``reason``.

    ``fn`` receives the time (s), the true state (``(n,)``, or ``(N, n)`` for a batch) and
    the law output, and returns a bool (or a bool array of shape ``x.shape[:-1]``).
    """

    fn: Callable[[float, np.ndarray, np.ndarray], Any]
    reason_text: str = "stop condition met"
    status: str = "stopped"

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise TypeError(f"Predicate fn must be callable fn(t, x, u) -> bool, got {self.fn!r}.")
        if self.status not in STATUSES or self.status == "completed":
            raise InvalidOptionError(
                f"Predicate status must be 'stopped' or 'diverged', got {self.status!r}."
            )

    def check(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        m = np.asarray(self.fn(t, x, u), dtype=bool)
        return np.broadcast_to(m, x.shape[:-1])

    def reason(self, t: float, x: np.ndarray, u: np.ndarray, i: int | None) -> str:
        return f"{self.reason_text} at t = {t:g} s"
