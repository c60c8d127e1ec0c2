"""Deterministic disturbances written into a model's disturbance channels.

Every disturbance follows the disturbance protocol (:class:`rotorlab.sim.protocols.Disturbance`;
step 1 of the loop contract in the module docstring of :mod:`rotorlab.sim.loop`)::

    channels: tuple[str, ...]                    # names from model.disturbances
    s = dist.init(rng, batch_shape)
    values, s = dist.sample(s, t, x)             # values (..., len(channels)) at time t

These are deterministic (``needs_rng = False``). ``simulate`` samples every disturbance
at ``t_k``, adds the values into the full ``d`` vector and holds it over the law period.
Values are in the units of the channels (see each model's docstring), e.g. for
:class:`rotorlab.models.Quadrotor6DOF`
``A_x, A_y, A_z`` in N (world frame), ``m_payload`` in kg, ``tau_d*`` in N m (body).

- :class:`ConstantDisturbance` ``d = value`` for all t.
- :class:`StepDisturbance` steps at given times: per channel (``times[i]``,
  ``values[i]``), or a piecewise-constant table (``values`` of shape (k, channels)).
  :func:`steps_003` is 003's test: ``A_x = 0.1 N`` from 2 s, ``A_y`` from 4 s, ``A_z``
  from 6 s.
- :class:`PayloadChange` the payload mass (``m_payload``) jumps at a time: 004's +0.1 kg.
- :class:`PulseDisturbance` rectangular pulses, e.g. 002's "external (by human)
  disturbance to the second arm" on :class:`rotorlab.models.WheelPendulum`'s
  ``tau_beta`` channel: :func:`push_002`.

000's constant disturbance ``d`` (``x_{k+1} = A x_k + B u_k + d``, "a disturbance as
small as d = 0.01") is additive on the state equation: on a nonlinear model give it as a
:class:`ConstantDisturbance` on the channel where it acts (EAGLE: the force ``F_x, F_y,
F_z`` or torque ``tau_x, tau_y, tau_z`` channels; Quadrotor6DOF: ``A_*`` / ``tau_d*``).
No rotorlab model has an input-disturbance channel; for a disturbance on the input
itself (``f(x, u + d)``) use :class:`rotorlab.sim.actuators.InputOffset`.

Wind (Dryden turbulence and drag) is in :mod:`rotorlab.sim.wind`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import make_names
from rotorlab.errors import DimensionError, ParameterError

__all__ = [
    "ConstantDisturbance",
    "PayloadChange",
    "PulseDisturbance",
    "StepDisturbance",
    "push_002",
    "steps_003",
]


def constant_kernel(values: np.ndarray, n_runs: int, label: str) -> Any:
    """The kernel of a constant disturbance: ``values`` (c,) or one row per run (N, c)."""
    from rotorlab.sim.kernels import Kernel, readonly

    v = np.asarray(values, dtype=float)
    rows = np.broadcast_to(v, (n_runs, v.shape[-1]))
    return Kernel(
        functions={"sample": "rotorlab.sim.part_kernels:constant_sample"},
        data=(readonly(rows),),
        state=np.zeros((n_runs, 0)),
        label=label,
    )


def _channels(cls: str, channels: Sequence[str] | str) -> tuple[str, ...]:
    if isinstance(channels, str):
        channels = (channels,)
    names = make_names(f"{cls} channel", channels, len(tuple(channels)), "d")
    if not names:
        raise ParameterError(f"{cls} needs at least one channel name, e.g. ('A_x',).")
    return names


def _finite(cls: str, name: str, value: ArrayLike) -> np.ndarray:
    a = np.array(value, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{cls}.{name} must be finite, got {a}.")
    return a


def _out(value: np.ndarray, batch_shape: tuple[int, ...]) -> np.ndarray:
    return np.broadcast_to(value, (*batch_shape, value.shape[-1])).copy()


def _time_kernel(ctx: Any, fn: str, data: tuple[Any, ...], label: str) -> Any:
    """The kernel of a deterministic function of time: ``sample`` (module:attribute)."""
    from rotorlab.sim.kernels import Kernel

    return Kernel(
        functions={"sample": f"rotorlab.sim.part_kernels:{fn}"},
        data=data,
        state=np.zeros((ctx.n_runs, 0)),
        label=label,
    )


@dataclass(frozen=True, eq=False)
class ConstantDisturbance:
    """A constant value on some disturbance channels.

    Parameters
    ----------
    channels : sequence of str
        Model disturbance names (validated by ``simulate``).
    value : scalar or (len(channels),) array_like
        In the channels' units; a scalar is used for every channel.
    """

    needs_rng: ClassVar[bool] = False  # deterministic: simulate needs no rng
    channels: tuple[str, ...]
    value: ArrayLike

    def __post_init__(self) -> None:
        ch = _channels("ConstantDisturbance", self.channels)
        v = _finite("ConstantDisturbance", "value", self.value)
        if v.ndim > 1 or (v.ndim == 1 and v.shape[0] != len(ch)):
            raise DimensionError(
                f"ConstantDisturbance value must be a scalar or have one entry per channel "
                f"({len(ch)}: {ch}), got shape {v.shape}."
            )
        v = np.broadcast_to(v, (len(ch),)).copy()
        v.setflags(write=False)
        object.__setattr__(self, "channels", ch)
        object.__setattr__(self, "value", v)

    def init(self, rng: np.random.Generator | None, batch_shape: tuple[int, ...]) -> Any:
        """State: the batch shape (nothing random)."""
        return tuple(batch_shape)

    def sample(self, state: Any, t: float, x: np.ndarray) -> tuple[np.ndarray, Any]:
        """``value`` for every batch element."""
        return _out(np.asarray(self.value), state), state

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled disturbance (:func:`rotorlab.sim.part_kernels.constant_sample`)."""
        return constant_kernel(np.asarray(self.value), ctx.n_runs, "ConstantDisturbance")


@dataclass(frozen=True, eq=False)
class StepDisturbance:
    """Steps on disturbance channels at given times (each step holds until the next).

    Two forms, chosen by the shape of ``values``:

    - per channel (``values`` 1-D, one entry per channel): channel ``i`` is 0 for
      ``t < times[i]`` and ``values[i]`` from ``times[i]`` on. 003's test is
      ``StepDisturbance(("A_x", "A_y", "A_z"), (2, 4, 6), (0.1, 0.1, 0.1))``.
    - table (``values`` 2-D of shape (k, channels), ``times`` increasing of length k):
      0 before ``times[0]``, ``values[j]`` for ``times[j] <= t < times[j+1]``, the last
      row after ``times[-1]``.

    A step at ``t_s`` is seen by the loop from the first law sample ``t_k >= t_s``
    (a tolerance of 1e-9 s absorbs the rounding of ``k * dt_law``).

    Parameters
    ----------
    channels : sequence of str
    times : array_like of s
    values : array_like
        In the channels' units.
    """

    needs_rng: ClassVar[bool] = False  # deterministic: simulate needs no rng
    channels: tuple[str, ...]
    times: ArrayLike
    values: ArrayLike

    def __post_init__(self) -> None:
        ch = _channels("StepDisturbance", self.channels)
        t = _finite("StepDisturbance", "times", self.times)
        v = _finite("StepDisturbance", "values", self.values)
        t = np.atleast_1d(t)
        if t.ndim != 1:
            raise DimensionError(f"StepDisturbance times must be 1-D, got shape {t.shape}.")
        if v.ndim <= 1:
            v = np.atleast_1d(v)
            if v.shape[0] != len(ch) or t.shape[0] != len(ch):
                raise DimensionError(
                    f"per-channel StepDisturbance needs one time and one value per channel "
                    f"({len(ch)}: {ch}), got {t.shape[0]} times and {v.shape[0]} values; for "
                    "several steps give values as a (steps, channels) table."
                )
        elif v.ndim == 2:
            if v.shape != (t.shape[0], len(ch)):
                raise DimensionError(
                    f"a StepDisturbance table needs values of shape (len(times), channels) = "
                    f"({t.shape[0]}, {len(ch)}), got {v.shape}."
                )
            if np.any(np.diff(t) <= 0):
                raise ParameterError(f"StepDisturbance table times must increase, got {t}.")
        else:
            raise DimensionError(f"StepDisturbance values must be 1-D or 2-D, got {v.shape}.")
        for a in (t, v):
            a.setflags(write=False)
        object.__setattr__(self, "channels", ch)
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "values", v)

    def value_at(self, t: float) -> np.ndarray:
        """The disturbance at time ``t``, shape (len(channels),)."""
        times, values = np.asarray(self.times), np.asarray(self.values)
        on = times <= t + 1e-9
        if values.ndim == 1:
            return np.where(on, values, 0.0)
        j = int(np.count_nonzero(on))
        return np.zeros(len(self.channels)) if j == 0 else values[j - 1].copy()

    def init(self, rng: np.random.Generator | None, batch_shape: tuple[int, ...]) -> Any:
        """State: the batch shape (nothing random)."""
        return tuple(batch_shape)

    def sample(self, state: Any, t: float, x: np.ndarray) -> tuple[np.ndarray, Any]:
        """:meth:`value_at` ``(t)`` for every batch element."""
        return _out(self.value_at(t), state), state

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled steps (:func:`rotorlab.sim.part_kernels.step_sample`), as :meth:`value_at`.

        Parameters
        ----------
        ctx : KernelContext
            The bound loop's context.

        Returns
        -------
        Kernel
            Data ``(times, values as (1, c) or the (steps, c) table, table)``, no state.
        """
        from rotorlab.sim.kernels import readonly

        values = np.asarray(self.values)
        table = values.ndim == 2
        data = (
            readonly(self.times),
            readonly(values if table else values[None, :]),
            bool(table),
        )
        return _time_kernel(ctx, "step_sample", data, "StepDisturbance")


def steps_003(magnitude: float = 0.1) -> StepDisturbance:
    """003's disturbance test: ``A_x = 0.1`` from 2 s, ``A_y`` from 4 s, ``A_z`` from 6 s.

    003 (sect. 4.4) adds ``A/m`` to the world-frame accelerations (eq. 8), so ``A`` is a
    force in N on :class:`rotorlab.models.Quadrotor6DOF`'s ``A_x, A_y, A_z`` channels.
    003 does not say whether the steps end; they are held (steps, as the issue states).
    """
    return StepDisturbance(("A_x", "A_y", "A_z"), (2.0, 4.0, 6.0), (magnitude,) * 3)


@dataclass(frozen=True, eq=False)
class PayloadChange:
    """The payload mass becomes ``mass_kg`` at ``at_time`` (0 before).

    Parameters
    ----------
    mass_kg : float
        Added mass in kg (004: 0.1 kg); >= 0.
    at_time : float
        Time in s at which the payload is picked up (0: carried from the start).
    channel : str
        The model's payload-mass channel (Quadrotor6DOF: ``"m_payload"``).
    """

    needs_rng: ClassVar[bool] = False  # deterministic: simulate needs no rng
    mass_kg: float
    at_time: float = 0.0
    channel: str = "m_payload"

    def __post_init__(self) -> None:
        m = float(_finite("PayloadChange", "mass_kg", self.mass_kg))
        t = float(_finite("PayloadChange", "at_time", self.at_time))
        if m < 0:
            raise ParameterError(f"PayloadChange.mass_kg must be >= 0 kg, got {m}.")
        if not isinstance(self.channel, str) or not self.channel:
            raise ParameterError(
                f"PayloadChange.channel must be a channel name, got {self.channel!r}."
            )
        object.__setattr__(self, "mass_kg", m)
        object.__setattr__(self, "at_time", t)

    @property
    def channels(self) -> tuple[str, ...]:
        return (self.channel,)

    def init(self, rng: np.random.Generator | None, batch_shape: tuple[int, ...]) -> Any:
        """State: the batch shape (nothing random)."""
        return tuple(batch_shape)

    def sample(self, state: Any, t: float, x: np.ndarray) -> tuple[np.ndarray, Any]:
        """``mass_kg`` from ``at_time`` on (1e-9 s tolerance), 0 before."""
        m = self.mass_kg if t >= self.at_time - 1e-9 else 0.0
        return np.full((*state, 1), m), state

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled payload step (:func:`rotorlab.sim.part_kernels.payload_sample`).

        Parameters
        ----------
        ctx : KernelContext
            The bound loop's context.

        Returns
        -------
        Kernel
            Data ``(mass_kg, at_time)``, no state.
        """
        data = (float(self.mass_kg), float(self.at_time))
        return _time_kernel(ctx, "payload_sample", data, "PayloadChange")


@dataclass(frozen=True, eq=False)
class PulseDisturbance:
    """Rectangular pulses: ``amplitude`` on ``[start, start + duration)``, 0 elsewhere.

    Several pulses: give ``start`` as a 1-D array (one pulse each, same duration and
    amplitude, non-overlapping). The loop holds ``d`` over a law period, so a pulse is
    applied over the law samples ``t_k`` inside the interval: choose ``duration`` a
    multiple of ``dt_law`` for an exact impulse ``amplitude * duration``.

    Parameters
    ----------
    channels : sequence of str
    start : float or array_like of s
    duration : float
        Pulse length in s (> 0).
    amplitude : scalar or (len(channels),) array_like
        In the channels' units.
    """

    needs_rng: ClassVar[bool] = False  # deterministic: simulate needs no rng
    channels: tuple[str, ...]
    start: ArrayLike
    duration: float
    amplitude: ArrayLike

    def __post_init__(self) -> None:
        ch = _channels("PulseDisturbance", self.channels)
        s = np.atleast_1d(_finite("PulseDisturbance", "start", self.start))
        d = float(_finite("PulseDisturbance", "duration", self.duration))
        a = _finite("PulseDisturbance", "amplitude", self.amplitude)
        if s.ndim != 1:
            raise DimensionError(f"PulseDisturbance start must be 1-D, got {s.shape}.")
        if d <= 0:
            raise ParameterError(f"PulseDisturbance.duration must be > 0 s, got {d}.")
        if s.size > 1 and np.any(np.diff(s) < d):
            raise ParameterError(
                f"PulseDisturbance starts {s} overlap for duration {d} s; sort them and "
                "space them at least one duration apart."
            )
        if a.ndim > 1 or (a.ndim == 1 and a.shape[0] != len(ch)):
            raise DimensionError(
                f"PulseDisturbance amplitude must be a scalar or one per channel ({len(ch)}), "
                f"got shape {a.shape}."
            )
        a = np.broadcast_to(a, (len(ch),)).copy()
        for arr in (s, a):
            arr.setflags(write=False)
        object.__setattr__(self, "channels", ch)
        object.__setattr__(self, "start", s)
        object.__setattr__(self, "duration", d)
        object.__setattr__(self, "amplitude", a)

    def value_at(self, t: float) -> np.ndarray:
        """The disturbance at time ``t`` (1e-9 s tolerance at the edges)."""
        s = np.asarray(self.start)
        on = np.any((t >= s - 1e-9) & (t < s + self.duration - 1e-9))
        return np.asarray(self.amplitude) * float(on)

    def init(self, rng: np.random.Generator | None, batch_shape: tuple[int, ...]) -> Any:
        """State: the batch shape (nothing random)."""
        return tuple(batch_shape)

    def sample(self, state: Any, t: float, x: np.ndarray) -> tuple[np.ndarray, Any]:
        """:meth:`value_at` ``(t)`` for every batch element."""
        return _out(self.value_at(t), state), state

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled pulses (:func:`rotorlab.sim.part_kernels.pulse_sample`): :meth:`value_at`.

        Parameters
        ----------
        ctx : KernelContext
            The bound loop's context.

        Returns
        -------
        Kernel
            Data ``(start, duration, amplitude)``, no state.
        """
        from rotorlab.sim.kernels import readonly

        data = (readonly(self.start), float(self.duration), readonly(self.amplitude))
        return _time_kernel(ctx, "pulse_sample", data, "PulseDisturbance")


def push_002(
    start: ArrayLike = 1.0, *, torque: float = 0.002, duration: float = 0.03
) -> PulseDisturbance:
    """002's "external (by human) disturbance to the second arm": a push on ``tau_beta``.

    002 (sect. 5) pushes the second arm by hand and prints no magnitude. The default
    (0.002 N m for 0.03 s) is assumed: about 30 % of the identified second arm's largest
    gravity torque ``m2 g L2 = 6.8e-3 N m``, an impulse that kicks its angular velocity
    by about ``torque * duration / (m2 L2²) ≈ 1 rad/s``, a visible but recoverable push.
    """
    return PulseDisturbance(("tau_beta",), start, duration, torque)
