"""References for the closed loop: constant, a function of time, piecewise-constant steps,
piecewise-linear keyframe profiles.

Every reference follows one protocol (stateful ones, such as a checkpoint course that
switches when the vehicle arrives, keep what they need in their state)::

    size: int                                       # number of reference channels
    state = ref.init()
    r, state, events = ref.step(state, t, x)        # r (q,) or (..., q); events: list[Event]

``x`` is the true plant state at ``t`` (shape ``(n,)`` or ``(N, n)`` for a batch), so a
stateful reference can react to the plant (e.g. "checkpoint reached" events). ``step``
must be pure: it returns a new state instead of mutating the old one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import as_vector, frozen
from rotorlab.errors import DimensionError, InvalidTimeStepError, ParameterError
from rotorlab.sim.result import Event

__all__ = [
    "ConstantReference",
    "FunctionReference",
    "KeyframeProfile",
    "MappedReference",
    "Reference",
    "StepReference",
    "ZeroReference",
]


@runtime_checkable
class Reference(Protocol):
    """The reference protocol (module docstring)."""

    @property
    def size(self) -> int: ...

    def init(self) -> Any: ...

    def step(self, state: Any, t: float, x: np.ndarray) -> tuple[np.ndarray, Any, list[Event]]: ...


@dataclass(frozen=True, eq=False)
class ConstantReference:
    """``r(t) = value`` for all t."""

    value: ArrayLike

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", frozen(as_vector("reference value", self.value)))

    @property
    def size(self) -> int:
        return int(self.value.shape[0])  # type: ignore[union-attr]

    def init(self) -> None:
        return None

    def step(self, state: None, t: float, x: np.ndarray) -> tuple[np.ndarray, None, list[Event]]:
        return self.value, None, []  # type: ignore[return-value]

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled reference (:func:`rotorlab.sim.part_kernels.constant_reference_step`)."""
        from rotorlab.sim.kernels import Kernel, readonly

        return Kernel(
            functions={"step": "rotorlab.sim.part_kernels:constant_reference_step"},
            data=(readonly(self.value),),
            state=np.zeros((ctx.n_runs, 0)),
            label="ConstantReference",
        )


def ZeroReference(size: int) -> ConstantReference:
    """``r = 0`` with ``size`` channels (the default reference of :func:`simulate`)."""
    return ConstantReference(np.zeros(size))


@dataclass(frozen=True, eq=False)
class FunctionReference:
    """``r = fn(t)``: a user function of time returning ``size`` values.

    Parameters
    ----------
    fn : callable
        ``fn(t: float) -> array_like (size,)``.
    size : int
        Number of reference channels (checked on every call).
    """

    fn: Callable[[float], ArrayLike]
    size: int

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise TypeError(f"FunctionReference fn must be callable fn(t) -> r, got {self.fn!r}.")
        if isinstance(self.size, bool) or not isinstance(self.size, (int, np.integer)):
            raise DimensionError(f"FunctionReference size must be an int, got {self.size!r}.")
        if self.size < 0:
            raise DimensionError(f"FunctionReference size must be >= 0, got {self.size}.")

    def init(self) -> None:
        return None

    def step(self, state: None, t: float, x: np.ndarray) -> tuple[np.ndarray, None, list[Event]]:
        r = np.asarray(self.fn(t), dtype=float)
        if r.ndim == 0:
            r = r.reshape(1)
        if r.shape[-1] != self.size:
            raise DimensionError(
                f"FunctionReference fn(t={t}) returned shape {r.shape}; expected "
                f"({self.size},) as declared by size."
            )
        return r, None, []

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled form of ``fn`` when it has one (``fn.compiled_kernel(ctx)``, e.g. a
        :class:`KeyframeProfile`); a plain Python function has none."""
        make = getattr(self.fn, "compiled_kernel", None)
        if make is None:
            return f"its function {_name(self.fn)} is Python code"
        size = getattr(self.fn, "size", self.size)
        if size != self.size:
            return f"its function has {size} channels, not {self.size}"
        return make(ctx)


@dataclass(frozen=True, eq=False)
class MappedReference:
    """``r = fn(r_inner)``: another reference's channels mapped to the ones a law takes.

    The state and the events are ``reference``'s (a stateful reference such as
    :class:`rotorlab.planning.CheckpointReference` keeps its checkpoints and events);
    ``fn`` maps its output ``(..., reference.size)`` to ``(..., size)`` (a batch maps
    row by row, so ``fn`` must broadcast over leading axes). Example: a quadrotor's
    ``(x_ref, u_ref)`` to the position, velocity and acceleration references of
    :class:`rotorlab.laws.ESSPC` (:func:`rotorlab.laws.esspc_reference_of`).

    Parameters
    ----------
    reference : Reference
        The reference mapped.
    fn : callable
        ``fn(r_inner) -> r``; module-level (or a ``functools.partial`` of one) for a
        campaign's workers to unpickle.
    size : int
        Number of mapped channels (checked on every call).
    """

    reference: Any
    fn: Callable[[np.ndarray], ArrayLike]
    size: int

    def __post_init__(self) -> None:
        for attr in ("size", "init", "step"):
            if not hasattr(self.reference, attr):
                raise TypeError(
                    f"MappedReference reference must follow the Reference protocol; no {attr!r}."
                )
        if not callable(self.fn):
            raise TypeError(f"MappedReference fn must be callable fn(r) -> r', got {self.fn!r}.")
        if isinstance(self.size, bool) or not isinstance(self.size, (int, np.integer)):
            raise DimensionError(f"MappedReference size must be an int, got {self.size!r}.")
        if self.size < 1:
            raise DimensionError(f"MappedReference size must be >= 1, got {self.size}.")

    def init(self) -> Any:
        return self.reference.init()

    def step(self, state: Any, t: float, x: np.ndarray) -> tuple[np.ndarray, Any, list[Event]]:
        r, state, events = self.reference.step(state, t, x)
        out = np.asarray(self.fn(np.asarray(r, dtype=float)), dtype=float)
        if out.shape[-1:] != (self.size,) or out.shape[:-1] != np.shape(r)[:-1]:
            raise DimensionError(
                f"MappedReference fn returned shape {out.shape} for a reference of shape "
                f"{np.shape(r)}; expected {(*np.shape(r)[:-1], self.size)} as declared by size."
            )
        return out, state, events

    def compiled_kernel(self, ctx: Any) -> Any:
        """No kernel (the sentence why): ``fn`` is Python code, so the NumPy loop runs."""
        return f"its map {_name(self.fn)} is Python code"


def _name(fn: Any) -> str:
    return str(getattr(fn, "__qualname__", None) or type(fn).__name__)


@dataclass(frozen=True, eq=False)
class StepReference:
    """Piecewise-constant reference: ``values[i]`` from ``times[i]`` until ``times[i+1]``.

    Before ``times[0]`` the reference is ``initial`` (default: ``values[0]``). Each
    switch after the first sample emits an ``Event(t, "reference step", ...)`` at the
    first law sample at or after the switching time.

    Parameters
    ----------
    times : (K,) array_like
        Strictly increasing switching times in s.
    values : (K, q) array_like
        The reference from each switching time on (a 1-D array means q = 1).
    initial : (q,) array_like, optional
        The value before ``times[0]``.
    """

    times: ArrayLike
    values: ArrayLike
    initial: ArrayLike | None = None
    _table: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = as_vector("StepReference times", self.times)
        if t.size and np.any(np.diff(t) <= 0.0):
            raise InvalidTimeStepError(
                f"StepReference times must be strictly increasing, got {t.tolist()}."
            )
        v = np.array(self.values, dtype=float)
        if v.ndim == 1:
            v = v[:, None]
        if v.ndim != 2 or v.shape[0] != t.size:
            raise DimensionError(
                f"StepReference values must have shape ({t.size}, q) (one row per time), got "
                f"{np.shape(self.values)}."
            )
        if not np.all(np.isfinite(v)):
            raise DimensionError("StepReference values must be finite.")
        if self.initial is None:
            init = v[0].copy()
        else:
            init = as_vector("StepReference initial", self.initial, v.shape[1])
        object.__setattr__(self, "times", frozen(t))
        object.__setattr__(self, "values", frozen(v))
        object.__setattr__(self, "initial", frozen(init))
        object.__setattr__(self, "_table", frozen(np.vstack([init[None, :], v])))

    @property
    def size(self) -> int:
        return int(self.values.shape[1])  # type: ignore[union-attr]

    def init(self) -> int | None:
        """Index of the active segment (None before the first sample)."""
        return None

    def step(
        self, state: int | None, t: float, x: np.ndarray
    ) -> tuple[np.ndarray, int, list[Event]]:
        i = int(np.searchsorted(self.times, t, side="right"))  # type: ignore[arg-type]
        events: list[Event] = []
        if state is not None and i != state:
            events.append(self._event(t, i))
        return self._table[i], i, events

    def _event(self, t: float, i: int) -> Event:
        return Event(t, "reference step", f"reference -> {self._table[i].tolist()}")

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled reference (:func:`rotorlab.sim.reference_kernels.step_reference_step`).

        Its events are the NumPy reference's: one per switch, without a run (for a batch
        too; in a batch whose first run has ended, the compiled loop drops the events of
        later switches, which the NumPy loop keeps).
        """
        from rotorlab.sim.kernels import Kernel, readonly

        return Kernel(
            functions={"step": "rotorlab.sim.reference_kernels:step_reference_step"},
            data=(readonly(self.times), readonly(self._table)),
            state=np.full((ctx.n_runs, 1), -1.0),
            label="StepReference",
            info={"event": lambda code, t, run: self._event(t, int(code))},
        )


@dataclass(frozen=True, eq=False)
class KeyframeProfile:
    """Piecewise-linear reference channels built from keyframes (steps and ramps), e.g. the
    joystick-like profiles of 001's experiments.

    Each channel is a list of keyframes ``{"t": s, "value": v, "kind": "step" | "ramp"}``
    in increasing time; a "step" holds the previous value until ``t`` and jumps to ``v``,
    a "ramp" moves linearly from the previous keyframe to reach ``v`` at ``t``. Before
    the first keyframe the channel is 0. ``scale`` converts the TOML's units (e.g.
    degrees) to SI (radians) per channel.
    """

    channels: tuple[str, ...]
    keyframes: tuple[tuple[tuple[float, float, str], ...], ...]
    scale: tuple[float, ...]
    _t: tuple[np.ndarray, ...] = field(init=False, repr=False)
    _before: tuple[np.ndarray, ...] = field(init=False, repr=False)
    _after: tuple[np.ndarray, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (len(self.channels) == len(self.keyframes) == len(self.scale)):
            raise DimensionError("KeyframeProfile needs one keyframe list and scale per channel.")
        ts, bs, afs = [], [], []
        for name, frames, sc in zip(self.channels, self.keyframes, self.scale, strict=True):
            t = [0.0]
            before = [0.0]
            after = [0.0]
            for tk, v, kind in frames:
                if tk <= t[-1] and not (tk == 0.0 and len(t) == 1):
                    raise ParameterError(
                        f"profile channel {name!r}: keyframe times must increase, got {tk} "
                        f"after {t[-1]}."
                    )
                if kind not in ("step", "ramp"):
                    raise ParameterError(
                        f"profile channel {name!r}: kind must be 'step' or 'ramp', got {kind!r}."
                    )
                val = float(v) * float(sc)
                t.append(float(tk))
                before.append(val if kind == "ramp" else after[-1])
                after.append(val)
            ts.append(np.array(t))
            bs.append(np.array(before))
            afs.append(np.array(after))
        object.__setattr__(self, "_t", tuple(ts))
        object.__setattr__(self, "_before", tuple(bs))
        object.__setattr__(self, "_after", tuple(afs))

    @classmethod
    def from_config(
        cls, profile: Mapping[str, Any], channels: Sequence[str], scale: Sequence[float]
    ) -> KeyframeProfile:
        """Build from the ``[profile]`` table of the TOML (channels missing there are 0)."""
        frames = []
        for name in channels:
            entries = profile.get(name, [])
            frames.append(
                tuple((float(e["t"]), float(e["value"]), str(e["kind"])) for e in entries)
            )
        return cls(tuple(channels), tuple(frames), tuple(float(s) for s in scale))

    @property
    def size(self) -> int:
        """Number of channels."""
        return len(self.channels)

    def __call__(self, t: float) -> np.ndarray:
        """The reference at time ``t`` (s), SI units, shape (size,)."""
        out = np.empty(self.size)
        for i in range(self.size):
            tt, b, a = self._t[i], self._before[i], self._after[i]
            k = int(np.searchsorted(tt, t, side="right")) - 1
            if k >= tt.size - 1:
                out[i] = a[-1]
            else:
                frac = (t - tt[k]) / (tt[k + 1] - tt[k])
                out[i] = a[k] + (b[k + 1] - a[k]) * frac
        return out

    def reference(self) -> FunctionReference:
        """As a :class:`rotorlab.sim.FunctionReference` for :func:`rotorlab.sim.simulate`
        (``fn`` is the profile itself, so the compiled loop uses :meth:`compiled_kernel`)."""
        return FunctionReference(self, self.size)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled reference of :meth:`__call__`
        (:func:`rotorlab.sim.reference_kernels.keyframe_reference_step`)."""
        from rotorlab.sim.kernels import Kernel, readonly

        C = self.size
        L = max([tt.size for tt in self._t], default=1)
        T, B, A = np.zeros((C, L)), np.zeros((C, L)), np.zeros((C, L))
        for c in range(C):
            n = self._t[c].size
            T[c, :n], B[c, :n], A[c, :n] = self._t[c], self._before[c], self._after[c]
        lens = [tt.size for tt in self._t]
        return Kernel(
            functions={"step": "rotorlab.sim.reference_kernels:keyframe_reference_step"},
            data=(readonly(T), readonly(B), readonly(A), readonly(lens, np.int64)),
            state=np.zeros((ctx.n_runs, 0)),
            label="KeyframeProfile",
        )
