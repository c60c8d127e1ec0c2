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

A condition with ``uses_estimate = True`` (:class:`EstimateDivergence`) judges the law's
recorded estimate instead of the command: the loop calls ``bind_estimate(names)`` after
``bind(model)`` with the estimate's names, then ``check(t, x, e)`` and
``reason(t, x, e, i)`` with the estimate ``e`` of the same sample.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np

from rotorlab.errors import InvalidNamesError, InvalidOptionError
from rotorlab.sim.result import STATUSES

__all__ = [
    "EstimateDivergence",
    "NonFinite",
    "Predicate",
    "StateBounds",
    "StopCondition",
    "TiltLimit",
]


def _check_status(kind: str, status: object) -> None:
    """A stop condition's outcome status: "diverged" or "stopped" (InvalidOptionError)."""
    if status not in ("diverged", "stopped"):
        raise InvalidOptionError(f"{kind} status must be 'diverged' or 'stopped', got {status!r}.")


def _at(a: np.ndarray, i: int | None) -> np.ndarray:
    return a if i is None else a[i]


class StopCondition(ABC):
    """Base class: ``status``, ``bind(model)``, ``check``, ``reason`` (module docstring)."""

    status: str = "stopped"
    #: True: ``check`` and ``reason`` take the law's estimate in place of the command.
    uses_estimate: ClassVar[bool] = False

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
        _check_status("StateBounds", self.status)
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
        """Boolean per run: is any bounded state outside its ``[lower, upper]``?"""
        v = x[..., list(self._idx)]
        return np.asarray(((v < self._lo) | (v > self._hi)).any(axis=-1))

    def reason(self, t: float, x: np.ndarray, u: np.ndarray, i: int | None) -> str:
        """The first state of run ``i`` out of its bounds, its value, the bound and ``t``."""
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
    never_deg : float, optional
        A tilt (deg) the vehicle must not reach before the next check, ``horizon_s``
        later (the loop checks only at its law samples). With it the condition also
        triggers when ``tilt + ω_xy h + α h² / 2 >= never_deg``, where ``ω_xy =
        sqrt(ω_x² + ω_y²)`` is the body rate about the horizontal body axes (the tilt
        changes no faster: the body z axis turns at ``|ω × e3| = ω_xy``), ``h`` is
        ``horizon_s`` and ``α`` is ``max_angular_accel``, a bound on ``|dω_xy/dt|``.
        If the bound holds, a run the condition did not stop at a check stays below
        ``never_deg`` until the next one. Needs ``rates``, ``horizon_s`` and
        ``max_angular_accel``.
    rates : tuple of str
        The state names of the body rates about body x and y (rad/s), default
        ``("p", "q")``; used with ``never_deg``.
    horizon_s : float
        Time (s) to the next check (the law period), with ``never_deg``.
    max_angular_accel : float
        Bound on the angular acceleration about the horizontal body axes (rad/s²), with
        ``never_deg`` (e.g. the rotors' largest roll torque over Ixx, with a margin for
        the gyroscopic terms).

    A NaN attitude does not trigger it (:class:`NonFinite` does).
    """

    max_tilt_deg: float = 80.0
    angles: tuple[str, ...] = _EULER
    status: str = "diverged"
    never_deg: float | None = None
    rates: tuple[str, ...] = ("p", "q")
    horizon_s: float = 0.0
    max_angular_accel: float = 0.0
    _idx: tuple[int, ...] = field(default=(), repr=False)
    _rate_idx: tuple[int, ...] = field(default=(), repr=False)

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
        _check_status("TiltLimit", self.status)
        if self.never_deg is not None:
            nv = self.never_deg
            if isinstance(nv, bool) or not isinstance(nv, (int, float, np.floating, np.integer)):
                raise InvalidOptionError(f"TiltLimit never_deg must be a number, got {nv!r}.")
            if not self.max_tilt_deg <= float(nv) <= 180.0:
                raise InvalidOptionError(
                    f"TiltLimit never_deg must lie in [max_tilt_deg, 180] = "
                    f"[{self.max_tilt_deg:g}, 180] degrees, got {float(nv):g}."
                )
            object.__setattr__(self, "never_deg", float(nv))
            for name in ("horizon_s", "max_angular_accel"):
                v = getattr(self, name)
                ok = not isinstance(v, bool) and isinstance(v, (int, float, np.floating))
                if not ok or not (math.isfinite(float(v)) and float(v) > 0.0):
                    raise InvalidOptionError(
                        f"TiltLimit {name} must be a positive number with never_deg, got {v!r}."
                    )
                object.__setattr__(self, name, float(v))
            rates = tuple(self.rates)
            if len(rates) != 2 or not all(isinstance(a, str) for a in rates):
                raise InvalidOptionError(
                    "TiltLimit rates must name the two body rates about body x and y, got "
                    f"{self.rates!r}."
                )
            object.__setattr__(self, "rates", rates)

    def bind(self, model: Any) -> TiltLimit:
        states = tuple(model.states)
        names = self.angles + (self.rates if self.never_deg is not None else ())
        unknown = [a for a in names if a not in states]
        if unknown:
            raise InvalidNamesError(
                f"TiltLimit angles or rates {unknown} are not states of "
                f"{type(model).__name__}; its states are {list(states)} (give "
                "angles=(roll, pitch) or the quaternion's four names, and rates=(about x, "
                "about y) with never_deg)."
            )
        b = replace(self)
        object.__setattr__(b, "_idx", tuple(states.index(a) for a in self.angles))
        if self.never_deg is not None:
            object.__setattr__(b, "_rate_idx", tuple(states.index(a) for a in self.rates))
        return b

    def _margin(self) -> float:
        """``α h² / 2`` (rad) of the look-ahead."""
        return 0.5 * self.max_angular_accel * self.horizon_s * self.horizon_s

    def look_ahead_deg(self, x: np.ndarray) -> np.ndarray:
        """``tilt + ω_xy h + α h² / 2`` in degrees (the bound on the tilt until the next
        check) of the state(s) ``x`` of the bound model; needs ``never_deg``."""
        if not self._rate_idx:
            raise TypeError("TiltLimit.look_ahead_deg() needs never_deg and a bound condition.")
        w = np.hypot(x[..., self._rate_idx[0]], x[..., self._rate_idx[1]])
        tilt = np.arccos(np.clip(self.cos_tilt(x), -1.0, 1.0))
        return np.degrees(tilt + w * self.horizon_s + self._margin())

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
        ahead = self.never_deg is not None
        ridx = np.array(self._rate_idx if ahead else (0, 0), dtype=np.int64)
        ridx.setflags(write=False)
        return Kernel(
            functions={"check": "rotorlab.sim.part_kernels:tilt_check"},
            data=(
                idx,
                math.cos(math.radians(self.max_tilt_deg)),
                ahead,
                ridx,
                self.horizon_s,
                self._margin(),
                math.radians(self.never_deg) if ahead else 0.0,
            ),
            state=np.zeros((ctx.n_runs, 0)),
            label="TiltLimit",
        )

    def _ahead_hit(self, x: np.ndarray) -> np.ndarray:
        w = np.hypot(x[..., self._rate_idx[0]], x[..., self._rate_idx[1]])
        tilt = np.arccos(np.clip(self.cos_tilt(x), -1.0, 1.0))
        return tilt + w * self.horizon_s + self._margin() >= math.radians(self.never_deg)  # type: ignore[arg-type]

    def check(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Boolean per run: is the tilt beyond ``max_tilt_deg`` (or, with ``never_deg``,
        could it reach ``never_deg`` before the next check)?"""
        hit = self.cos_tilt(x) < math.cos(math.radians(self.max_tilt_deg))
        if self.never_deg is not None:
            hit = hit | self._ahead_hit(x)
        return np.asarray(hit)

    def reason(self, t: float, x: np.ndarray, u: np.ndarray, i: int | None) -> str:
        """The tilt of run ``i`` (deg), the limit (or the look-ahead) and ``t``."""
        xi = _at(x, i)
        tilt = float(self.tilt_deg(xi))
        if tilt > self.max_tilt_deg or self.never_deg is None:
            return (
                f"lost control: the tilt reached {tilt:.1f} deg, beyond the "
                f"{self.max_tilt_deg:g} deg limit, at t = {t:g} s"
            )
        ahead = float(self.look_ahead_deg(xi))
        return (
            f"lost control: the tilt of {tilt:.1f} deg could reach {ahead:.1f} deg before the "
            f"next check ({self.horizon_s:g} s), beyond {self.never_deg:g} deg, at t = {t:g} s"
        )


@dataclass(frozen=True, eq=False)
class NonFinite(StopCondition):
    """Stop when the state is NaN/inf (``"diverged"``); always on in ``simulate``."""

    status: str = "diverged"
    states: tuple[str, ...] = ()

    def bind(self, model: Any) -> NonFinite:
        return NonFinite(self.status, tuple(model.states))

    def check(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Boolean per run: is any state NaN or infinite?"""
        return ~np.isfinite(x).all(axis=-1)

    def reason(self, t: float, x: np.ndarray, u: np.ndarray, i: int | None) -> str:
        """The non-finite states of run ``i`` by name, and ``t``."""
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
        """``fn(t, x, u)`` broadcast to the batch shape."""
        m = np.asarray(self.fn(t, x, u), dtype=bool)
        return np.broadcast_to(m, x.shape[:-1])

    def reason(self, t: float, x: np.ndarray, u: np.ndarray, i: int | None) -> str:
        """``reason_text`` and ``t``."""
        return f"{self.reason_text} at t = {t:g} s"


@dataclass(frozen=True, eq=False)
class EstimateDivergence(StopCondition):
    """Stop when the law's estimate of named states is off the truth by more than a bound:
    the estimate is lost, and a law that trusts it flies blind.

    Checked on the estimate the simulator records (the law's ``estimate_of``: for a
    filter, the prediction ``x̂[k|k-1]``), matched by name: the law's estimate names
    (:func:`rotorlab.sim.simulate` takes its estimator's ``estimate_names``, else its
    system's state names) must contain each name of ``limits``. A non-finite estimate
    triggers it. ``|x̂ - x| > limit`` per named state, any of them.

    Parameters
    ----------
    limits : mapping of state name to float
        Largest error ``|x̂ - x|`` of each named state, in its units (> 0), e.g. a few
        standard deviations of the filter's error beyond what a flight shows
        (:meth:`from_covariance` builds them from a covariance).
    status : {"diverged", "stopped"}
        Outcome status (default ``"diverged"``).
    """

    limits: Mapping[str, float] = field(default_factory=dict)
    status: str = "diverged"
    uses_estimate: ClassVar[bool] = True
    _names: tuple[str, ...] = field(default=(), repr=False)
    _lim: np.ndarray | None = field(default=None, repr=False)
    _xi: tuple[int, ...] = field(default=(), repr=False)
    _ei: tuple[int, ...] = field(default=(), repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.limits, Mapping) or not self.limits:
            raise InvalidOptionError(
                "EstimateDivergence limits must map at least one state name to its largest "
                f"estimate error, got {self.limits!r}."
            )
        lims = {}
        for name, v in self.limits.items():
            if not isinstance(name, str):
                raise InvalidOptionError(
                    f"EstimateDivergence limits keys must be names, got {name!r}."
                )
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise InvalidOptionError(
                    f"EstimateDivergence limit of {name!r} must be a number, got {v!r}."
                )
            if not (math.isfinite(float(v)) and float(v) > 0.0):
                raise InvalidOptionError(
                    f"EstimateDivergence limit of {name!r} must be finite and > 0, got {v!r}."
                )
            lims[name] = float(v)
        object.__setattr__(self, "limits", lims)
        _check_status("EstimateDivergence", self.status)

    @classmethod
    def from_covariance(
        cls, P: Any, names: tuple[str, ...] | list[str], n_sigma: float, **kwargs: Any
    ) -> EstimateDivergence:
        """Limits ``n_sigma sqrt(P_ii)`` for the states ``names`` (the rows of ``P``)."""
        P = np.asarray(P, dtype=float)
        names = tuple(names)
        if P.shape != (len(names), len(names)) or not np.all(np.isfinite(P)):
            raise InvalidOptionError(
                f"EstimateDivergence.from_covariance: P must be finite and {len(names)} x "
                f"{len(names)} (one row per name), got shape {P.shape}."
            )
        d = np.diag(P)
        if np.any(d <= 0.0):
            raise InvalidOptionError(
                "EstimateDivergence.from_covariance: every named variance must be > 0, got "
                f"{dict(zip(names, d.tolist(), strict=True))}."
            )
        if not (math.isfinite(n_sigma) and n_sigma > 0.0):
            raise InvalidOptionError(f"n_sigma must be finite and > 0, got {n_sigma!r}.")
        return cls(
            {n: float(n_sigma * math.sqrt(v)) for n, v in zip(names, d, strict=True)}, **kwargs
        )

    def bind(self, model: Any) -> EstimateDivergence:
        states = tuple(model.states)
        unknown = [n for n in self.limits if n not in states]
        if unknown:
            raise InvalidNamesError(
                f"EstimateDivergence names {unknown} are not states of {type(model).__name__}; "
                f"its states are {list(states)}."
            )
        b = EstimateDivergence(self.limits, self.status)
        object.__setattr__(b, "_names", tuple(self.limits))
        object.__setattr__(b, "_lim", np.array(list(self.limits.values())))
        object.__setattr__(b, "_xi", tuple(states.index(n) for n in self.limits))
        return b

    def bind_estimate(self, names: tuple[str, ...]) -> EstimateDivergence:
        """The condition bound to the law's estimate names (after :meth:`bind`)."""
        if not self._xi:
            raise TypeError("EstimateDivergence.bind_estimate() needs bind(model) first.")
        names = tuple(names)
        missing = [n for n in self._names if n not in names]
        if missing:
            raise InvalidNamesError(
                f"EstimateDivergence needs the law's estimate of {missing}; the law estimates "
                f"{list(names)} (an estimator names them with estimate_names)."
            )
        b = EstimateDivergence(self.limits, self.status)
        for f in ("_names", "_lim", "_xi"):
            object.__setattr__(b, f, getattr(self, f))
        object.__setattr__(b, "_ei", tuple(names.index(n) for n in self._names))
        return b

    def _errors(self, x: np.ndarray, e: np.ndarray) -> np.ndarray:
        if not self._ei:
            raise TypeError("EstimateDivergence needs bind(model) and bind_estimate(names).")
        with np.errstate(invalid="ignore"):
            return np.abs(e[..., list(self._ei)] - x[..., list(self._xi)])

    def check(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``u`` is the law's estimate here (``uses_estimate``)."""
        return ~np.all(self._errors(x, u) <= self._lim, axis=-1)

    def reason(self, t: float, x: np.ndarray, u: np.ndarray, i: int | None) -> str:
        """The estimate error of run ``i`` furthest beyond its limit, the limit and ``t``."""
        err = self._errors(_at(x, i), _at(u, i))
        j = int(np.argmax(np.where(np.isfinite(err), err / self._lim, np.inf)))
        name, lim = self._names[j], float(self._lim[j])  # type: ignore[index]
        return (
            f"lost the estimate: |{name} estimate - {name}| = {float(err[j]):.3g}, beyond its "
            f"{lim:.3g} limit, at t = {t:g} s"
        )

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled check (:func:`rotorlab.sim.part_kernels.estimate_error_check`)."""
        from rotorlab.sim.kernels import Kernel

        xi = np.array(self._xi, dtype=np.int64)
        ei = np.array(self._ei, dtype=np.int64)
        lim = np.array(self._lim, dtype=float)
        for a in (xi, ei, lim):
            a.setflags(write=False)
        return Kernel(
            functions={"check": "rotorlab.sim.part_kernels:estimate_error_check"},
            data=(xi, ei, lim),
            state=np.zeros((ctx.n_runs, 0)),
            label="EstimateDivergence",
        )
