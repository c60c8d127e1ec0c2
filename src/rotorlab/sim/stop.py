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

__all__ = ["NonFinite", "Predicate", "StateBounds", "StopCondition", "TiltLimit"]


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


_EULER = ("phi", "theta")
_QUATERNION = ("q0", "q1", "q2", "q3")


@dataclass(frozen=True, eq=False)
class TiltLimit(StopCondition):
    """Stop when the vehicle's tilt exceeds ``max_tilt_deg``: the vehicle is lost.

    The tilt is the angle between the body z axis (the thrust direction) and the world's
    vertical (z up), from 0 (level) to 180° (upside down). Its cosine is the (3, 3) entry
    of the body-to-world rotation:

    - Euler angles (``angles = ("phi", "theta")``, roll and pitch of ``R = Rz(psi)
      Ry(theta) Rx(phi)``, rad): ``cos tilt = cos(phi) cos(theta)``;
    - a quaternion (``angles = ("q0", "q1", "q2", "q3")``, scalar first, body to world):
      ``cos tilt = (q0² - q1² - q2² + q3²) / |q|²``.

    Parameters
    ----------
    max_tilt_deg : float
        Limit in degrees, in (0, 180). Beyond 90° the thrust pulls the vehicle down; a
        multirotor whose thrust-to-weight ratio is ``T/W`` cannot hold its altitude beyond
        ``arccos(W / T)`` (60° for 004's quadrotor, T/W = 2; 53° with its 0.1 kg payload).
    angles : tuple of str
        The state names of the attitude (two Euler angles or four quaternion entries).
    status : {"diverged", "stopped"}
        Outcome status (default ``"diverged"``).

    A NaN attitude does not trigger it (:class:`NonFinite` does).
    """

    max_tilt_deg: float = 80.0
    angles: tuple[str, ...] = _EULER
    status: str = "diverged"
    _idx: tuple[int, ...] = field(default=(), repr=False)

    def __post_init__(self) -> None:
        v = self.max_tilt_deg
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise InvalidOptionError(f"TiltLimit max_tilt_deg must be a number, got {v!r}.")
        if not 0.0 < float(v) < 180.0:
            raise InvalidOptionError(
                f"TiltLimit max_tilt_deg must lie in (0, 180) degrees, got {float(v):g}."
            )
        object.__setattr__(self, "max_tilt_deg", float(v))
        angles = tuple(self.angles)
        if len(angles) not in (2, 4) or not all(isinstance(a, str) for a in angles):
            raise InvalidOptionError(
                "TiltLimit angles must name two Euler angles (roll, pitch) or four quaternion "
                f"entries (scalar first), got {self.angles!r}."
            )
        object.__setattr__(self, "angles", angles)
        if self.status not in ("diverged", "stopped"):
            raise InvalidOptionError(
                f"TiltLimit status must be 'diverged' or 'stopped', got {self.status!r}."
            )

    def bind(self, model: Any) -> TiltLimit:
        states = tuple(model.states)
        unknown = [a for a in self.angles if a not in states]
        if unknown:
            raise InvalidNamesError(
                f"TiltLimit angles {unknown} are not states of {type(model).__name__}; its "
                f"states are {list(states)} (give angles=(roll, pitch) or the quaternion's "
                "four names)."
            )
        b = TiltLimit(self.max_tilt_deg, self.angles, self.status)
        object.__setattr__(b, "_idx", tuple(states.index(a) for a in self.angles))
        return b

    def cos_tilt(self, x: np.ndarray) -> np.ndarray:
        """``cos(tilt)`` of the state(s) ``x`` (..., n) of the bound model."""
        if not self._idx:
            raise TypeError("TiltLimit.cos_tilt() needs a bound condition: call bind(model).")
        a = [x[..., i] for i in self._idx]
        if len(a) == 2:
            return np.cos(a[0]) * np.cos(a[1])
        q0, q1, q2, q3 = a
        with np.errstate(invalid="ignore", divide="ignore"):  # a zero quaternion: NaN
            return (q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3) / (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)

    def tilt_deg(self, x: np.ndarray) -> np.ndarray:
        """The tilt in degrees of the state(s) ``x`` (..., n) of the bound model."""
        return np.degrees(np.arccos(np.clip(self.cos_tilt(x), -1.0, 1.0)))

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled check (:func:`rotorlab.sim.part_kernels.tilt_check`)."""
        from rotorlab.sim.kernels import Kernel

        idx = np.array(self._idx, dtype=np.int64)
        idx.setflags(write=False)
        return Kernel(
            functions={"check": "rotorlab.sim.part_kernels:tilt_check"},
            data=(idx, math.cos(math.radians(self.max_tilt_deg))),
            state=np.zeros((ctx.n_runs, 0)),
            label="TiltLimit",
        )

    def check(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.asarray(self.cos_tilt(x) < math.cos(math.radians(self.max_tilt_deg)))

    def reason(self, t: float, x: np.ndarray, u: np.ndarray, i: int | None) -> str:
        tilt = float(self.tilt_deg(_at(x, i)))
        return (
            f"lost control: the tilt reached {tilt:.1f} deg, beyond the {self.max_tilt_deg:g} "
            f"deg limit, at t = {t:g} s"
        )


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
