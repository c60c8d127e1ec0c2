"""Actuator models between the law's command ``u_cmd`` and the input the plant receives.

Every actuator follows the protocol of ``rotorlab.sim`` (SIM_API, step 6 of the loop)::

    s = actuator.init(u0)                       # u0 (..., m): the initial applied input
    u_applied, s = actuator.apply(s, u_cmd, dt)  # u_cmd (..., m), dt in s (law period)

``u_applied`` is held (zero-order hold) over ``[t_k, t_k + dt)``. Parameters are scalars
or per-input arrays of shape ``(m,)`` that broadcast against ``u_cmd``; leading batch
dimensions pass through unchanged.

- :class:`Saturation` ``u = clip(u_cmd, lower, upper)``.
- :class:`RateLimit` ``|u_k - u_{k-1}| <= rate * dt`` (rate in input units per second).
- :class:`DeadZone` zero output inside ``center ± width/2``, shifted linear outside.
- :class:`FirstOrderLag` ``τ u̇_a = u_cmd - u_a``, discretized exactly over ``dt``.
- :class:`InputOffset` ``u = u_cmd + offset``: a constant input disturbance
  ``B (u + d)`` for models that have no input-disturbance channel (000's constant ``d``
  on the input; see :mod:`rotorlab.sim.disturbances`).
- :class:`RotorSaturation` per-rotor thrust limits of a quadrotor, through its mixer.
- :class:`Delay` ``u_k = u_cmd_{k-d}``: a computation (transport) delay of ``d`` law
  periods on the command path (``u0`` until it has filled).
- :class:`ActuatorChain` applies stages in order.

The memoryless ones (:class:`Saturation`, :class:`RotorSaturation`) also offer the pure
map ``saturate(u_cmd) -> u_applied``, which an estimator that must be fed the applied
command uses (``OutputFeedback(..., applied=...)``, :mod:`rotorlab.laws.output_feedback`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError, InvalidOptionError, ParameterError

__all__ = [
    "ActuatorChain",
    "DeadZone",
    "Delay",
    "DelayState",
    "FirstOrderLag",
    "InputOffset",
    "RateLimit",
    "RotorSaturation",
    "Saturation",
]


def _param(
    cls: str, name: str, value: ArrayLike, *, minimum: float | None = None, strict: bool = False
) -> np.ndarray:
    """A scalar or 1-D per-input parameter as a read-only float array (NaN rejected)."""
    a = np.array(value, dtype=float)
    if a.ndim > 1:
        raise DimensionError(
            f"{cls}.{name} must be a scalar or a 1-D array with one entry per input, got "
            f"shape {a.shape}."
        )
    if np.any(np.isnan(a)):
        raise ParameterError(f"{cls}.{name} must not contain NaN, got {a}.")
    if minimum is not None:
        bad = a <= minimum if strict else a < minimum
        if np.any(bad):
            rel = ">" if strict else ">="
            raise ParameterError(f"{cls}.{name} must be {rel} {minimum} everywhere, got {a}.")
    a.setflags(write=False)
    return a


def _dt(dt: float) -> float:
    d = float(dt)
    if not math.isfinite(d) or d <= 0.0:
        raise ParameterError(f"actuator dt must be a positive number of seconds, got {dt!r}.")
    return d


def _per_input(value: Any, m: int) -> np.ndarray | None:
    """A parameter broadcast to the ``m`` inputs as kernel data (None if it does not fit)."""
    from rotorlab.sim.kernels import readonly

    a = np.asarray(value, dtype=float)
    if a.ndim > 1 or (a.ndim == 1 and a.shape[0] not in (1, m)):
        return None
    return readonly(np.broadcast_to(a, (m,)))


def _stateless(ctx: Any, fn: str, data: tuple[Any, ...], label: str) -> Any:
    """The kernel of a memoryless actuator: ``apply`` (module:attribute), no state."""
    from rotorlab.sim.kernels import Kernel

    return Kernel(
        functions={"apply": f"rotorlab.sim.part_kernels:{fn}"},
        data=data,
        state=np.zeros((ctx.n_runs, 0)),
        label=label,
    )


def _mismatch(cls: str, name: str, value: Any, m: int) -> str:
    return f"{cls}.{name} of shape {np.shape(value)} does not fit the model's {m} inputs"


@dataclass(frozen=True, eq=False)
class Saturation:
    """Clip each input to ``[lower, upper]`` (stateless).

    Parameters
    ----------
    lower, upper : scalar or (m,) array_like
        Bounds in input units; ``-inf`` / ``inf`` leave a side open. ``lower <= upper``.
    """

    lower: ArrayLike
    upper: ArrayLike

    def __post_init__(self) -> None:
        lo = _param("Saturation", "lower", self.lower)
        hi = _param("Saturation", "upper", self.upper)
        try:
            bad = np.any(np.broadcast_to(lo, np.broadcast_shapes(lo.shape, hi.shape)) > hi)
        except ValueError:
            raise DimensionError(
                f"Saturation lower {lo.shape} and upper {hi.shape} do not broadcast; give "
                "one bound per input or a scalar."
            ) from None
        if bad:
            raise ParameterError(f"Saturation needs lower <= upper, got lower={lo}, upper={hi}.")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    def init(self, u0: np.ndarray) -> None:
        """No state."""
        return None

    def saturate(self, u_cmd: np.ndarray) -> np.ndarray:
        """``clip(u_cmd, lower, upper)`` (the memoryless map)."""
        return np.clip(np.asarray(u_cmd, dtype=float), self.lower, self.upper)

    def apply(self, state: None, u_cmd: np.ndarray, dt: float) -> tuple[np.ndarray, None]:
        """``clip(u_cmd, lower, upper)``."""
        return self.saturate(u_cmd), None

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled clip (:mod:`rotorlab.sim.part_kernels`), as actuator and ``saturate``."""
        from rotorlab.sim.kernels import Kernel, readonly

        m = ctx.u0.shape[1]
        return Kernel(
            functions={
                "apply": "rotorlab.sim.part_kernels:clip_apply",
                "saturate": "rotorlab.sim.part_kernels:clip_saturate",
            },
            data=(
                readonly(np.broadcast_to(self.lower, (m,))),
                readonly(np.broadcast_to(self.upper, (m,))),
            ),
            state=np.zeros((ctx.n_runs, 0)),
            label="Saturation",
        )


@dataclass(frozen=True, eq=False)
class RotorSaturation:
    """Per-rotor thrust limits of a quadrotor: ``u -> mixer⁻¹ -> clip(F_i, 0, F_max) -> mixer``.

    The physically reachable set of ``u = (thrust [N], tau_x, tau_y, tau_z [N m])`` is a
    polytope inside the model's box ``input_bounds``: each rotor thrust ``F_i`` of
    ``model.inputs_to_rotor_thrusts(u)`` is clipped to ``[0, max_rotor_thrust]`` and mapped
    back with ``model.rotor_thrusts_to_inputs``. Stateless; works on batches ``(..., 4)``.

    Parameters
    ----------
    model : Quadrotor6DOF
        Any model with ``inputs_to_rotor_thrusts``, ``rotor_thrusts_to_inputs`` and
        ``params.max_rotor_thrust`` (N).
    """

    model: Any

    def __post_init__(self) -> None:
        for attr in ("inputs_to_rotor_thrusts", "rotor_thrusts_to_inputs"):
            if not hasattr(self.model, attr):
                raise InvalidOptionError(
                    f"RotorSaturation needs a rotorcraft model with {attr}() (e.g. "
                    f"Quadrotor6DOF), got {type(self.model).__name__}."
                )

    def saturate(self, u_cmd: np.ndarray) -> np.ndarray:
        """The applied ``u`` for the command ``u_cmd`` (..., 4) (the memoryless map)."""
        f = self.model.inputs_to_rotor_thrusts(u_cmd)
        f = np.clip(f, 0.0, self.model.params.max_rotor_thrust)
        return self.model.rotor_thrusts_to_inputs(f)  # type: ignore[no-any-return]

    def init(self, u0: np.ndarray) -> None:
        """No state."""
        return None

    def apply(self, state: None, u_cmd: np.ndarray, dt: float) -> tuple[np.ndarray, None]:
        """The applied input for ``u_cmd`` (see :meth:`saturate`)."""
        return self.saturate(u_cmd), None

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled rotor limits (:func:`rotorlab.sim.part_kernels.rotor_saturate`).

        As actuator (``apply``) and as the memoryless map (``saturate``, for
        ``OutputFeedback(..., applied=...)``), with :class:`~rotorlab.models.Quadrotor6DOF`'s
        mixer arithmetic.

        Parameters
        ----------
        ctx : KernelContext
            The bound loop's context.

        Returns
        -------
        Kernel or str
            The kernel (data ``(l, yaw_moment_ratio, max_rotor_thrust)``, no state), or
            why there is none: a model whose mixer is not Quadrotor6DOF's.
        """
        from rotorlab.models.quadrotor import Quadrotor6DOF
        from rotorlab.sim.kernels import Kernel

        model = self.model
        cls = type(model)
        same_mixer = isinstance(model, Quadrotor6DOF) and all(
            getattr(cls, fn) is getattr(Quadrotor6DOF, fn)
            for fn in ("inputs_to_rotor_thrusts", "rotor_thrusts_to_inputs")
        )
        if not same_mixer:
            return f"the compiled kernel knows Quadrotor6DOF's mixer only, not {cls.__name__}'s"
        if ctx.u0.shape[1] != 4:
            return f"needs 4 inputs, the loop has {ctx.u0.shape[1]}"
        p = model.params
        return Kernel(
            functions={
                "apply": "rotorlab.sim.part_kernels:rotor_apply",
                "saturate": "rotorlab.sim.part_kernels:rotor_saturate",
            },
            data=(float(p.l), float(p.yaw_moment_ratio), float(p.max_rotor_thrust)),
            state=np.zeros((ctx.n_runs, 0)),
            label="RotorSaturation",
        )


@dataclass(frozen=True, eq=False)
class RateLimit:
    """Limit the change of the applied input to ``rate * dt`` per law period.

    ``u_k = u_{k-1} + clip(u_cmd_k - u_{k-1}, -rate dt, rate dt)`` with ``u_{-1} = u0``
    (the ``u0`` given to :meth:`init`). A ramp command slower than ``rate`` passes
    unchanged; a step of height ``H`` is reached after ``ceil(H / (rate dt))`` periods.

    Parameters
    ----------
    rate : scalar or (m,) array_like
        Maximum slew rate in input units per second (> 0; ``inf`` means no limit).
    """

    rate: ArrayLike

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "rate", _param("RateLimit", "rate", self.rate, minimum=0.0, strict=True)
        )

    def init(self, u0: np.ndarray) -> np.ndarray:
        """State: the previous applied input (starts at ``u0``)."""
        return np.array(u0, dtype=float)

    def apply(
        self, state: np.ndarray, u_cmd: np.ndarray, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Move from the previous output towards ``u_cmd`` by at most ``rate * dt``."""
        step = np.asarray(self.rate) * _dt(dt)
        u = state + np.clip(np.asarray(u_cmd, dtype=float) - state, -step, step)
        return u, u

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled rate limit (:func:`rotorlab.sim.part_kernels.rate_limit_apply`).

        Parameters
        ----------
        ctx : KernelContext
            The bound loop's context; the state (the previous output) starts at ``ctx.u0``.

        Returns
        -------
        Kernel or str
            The kernel, or why there is none (a rate that does not fit the inputs).
        """
        from rotorlab.sim.kernels import Kernel

        m = ctx.u0.shape[1]
        rate = _per_input(self.rate, m)
        if rate is None:
            return _mismatch("RateLimit", "rate", self.rate, m)
        return Kernel(
            functions={"apply": "rotorlab.sim.part_kernels:rate_limit_apply"},
            data=(rate,),
            state=np.array(ctx.u0, dtype=float),
            label="RateLimit",
        )


@dataclass(frozen=True, eq=False)
class DeadZone:
    """Dead zone of total width ``width`` around ``center`` (Simulink's Dead Zone block).

    With ``e = u_cmd - center`` and ``w = width / 2``::

        u = center                 if |e| <= w
        u = center + e - sign(e) w otherwise

    (continuous, slope 1 outside the band).

    Parameters
    ----------
    width : scalar or (m,) array_like
        Total width of the band in input units (>= 0).
    center : scalar or (m,) array_like
        Centre of the band (default 0; e.g. a motor's idle command).
    """

    width: ArrayLike
    center: ArrayLike = 0.0

    def __post_init__(self) -> None:
        w = _param("DeadZone", "width", self.width, minimum=0.0)
        if np.any(np.isinf(w)):
            raise ParameterError(f"DeadZone.width must be finite, got {w}.")
        c = _param("DeadZone", "center", self.center)
        if np.any(~np.isfinite(c)):
            raise ParameterError(f"DeadZone.center must be finite, got {c}.")
        object.__setattr__(self, "width", w)
        object.__setattr__(self, "center", c)

    def init(self, u0: np.ndarray) -> None:
        """No state."""
        return None

    def apply(self, state: None, u_cmd: np.ndarray, dt: float) -> tuple[np.ndarray, None]:
        """Remove the band ``center ± width/2`` from the command."""
        e = np.asarray(u_cmd, dtype=float) - self.center
        half = 0.5 * np.asarray(self.width)
        return self.center + np.sign(e) * np.maximum(np.abs(e) - half, 0.0), None

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled dead zone (:func:`rotorlab.sim.part_kernels.dead_zone_apply`).

        Parameters
        ----------
        ctx : KernelContext
            The bound loop's context.

        Returns
        -------
        Kernel or str
            The kernel (no state), or why there is none (parameters that do not fit).
        """
        m = ctx.u0.shape[1]
        width, center = _per_input(self.width, m), _per_input(self.center, m)
        if width is None:
            return _mismatch("DeadZone", "width", self.width, m)
        if center is None:
            return _mismatch("DeadZone", "center", self.center, m)
        return _stateless(ctx, "dead_zone_apply", (width, center), "DeadZone")


class LagState(NamedTuple):
    """State of :class:`FirstOrderLag`: the lag output ``u_a(t_k)``, shape (..., m)."""

    value: np.ndarray


_LAG_OUTPUTS = ("average", "start", "end")


@dataclass(frozen=True, eq=False)
class FirstOrderLag:
    """First-order actuator lag ``τ u̇_a = u_cmd - u_a``, discretized exactly over ``dt``.

    With ``u_cmd`` held over the period and ``a = exp(-dt / τ)`` (exact ZOH)::

        u_a(t_k + dt) = a u_a(t_k) + (1 - a) u_cmd_k

    The plant receives one value per period; ``output`` chooses which:

    - ``"average"`` (default): the mean of ``u_a`` over ``[t_k, t_k + dt]``,
      ``u_cmd + (u_a(t_k) - u_cmd) (τ/dt) (1 - a)``, so a plant that integrates its
      input (``ẋ = b u``) gets exactly the same ``x(t_k + dt)`` as with the continuous lag;
    - ``"start"``: ``u_a(t_k)`` (the lag sampled at the period start);
    - ``"end"``: ``u_a(t_k + dt)``.

    Use it when the model has no motor dynamics of its own (the EAGLE model already has
    000's first-order motors with ``τ_m = 35 ms``).

    Parameters
    ----------
    time_constant : scalar or (m,) array_like
        ``τ`` in seconds (> 0).
    output : {"average", "start", "end"}
    """

    time_constant: ArrayLike
    output: str = "average"

    def __post_init__(self) -> None:
        tc = _param("FirstOrderLag", "time_constant", self.time_constant, minimum=0.0, strict=True)
        if np.any(np.isinf(tc)):
            raise ParameterError(f"FirstOrderLag.time_constant must be finite, got {tc}.")
        object.__setattr__(self, "time_constant", tc)
        if self.output not in _LAG_OUTPUTS:
            raise InvalidOptionError(
                f"FirstOrderLag.output must be one of {_LAG_OUTPUTS}, got {self.output!r}."
            )

    def init(self, u0: np.ndarray) -> LagState:
        """The lag starts at rest at ``u0``."""
        return LagState(np.array(u0, dtype=float))

    def apply(self, state: LagState, u_cmd: np.ndarray, dt: float) -> tuple[np.ndarray, LagState]:
        """One exact step of the lag; returns the value chosen by ``output``."""
        h = _dt(dt)
        u = np.asarray(u_cmd, dtype=float)
        tc = np.asarray(self.time_constant)
        a = np.exp(-h / tc)
        x0 = state.value
        x1 = a * x0 + (1.0 - a) * u
        if self.output == "average":
            # -expm1(-h/τ) = 1 - a without cancellation for h << τ
            out = u + (x0 - u) * (tc / h) * (-np.expm1(-h / tc))
        elif self.output == "start":
            out = x0
        else:
            out = x1
        return out, LagState(x1)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled lag (:func:`rotorlab.sim.part_kernels.first_order_lag_apply`).

        The coefficients ``a = exp(-dt/τ)``, ``1 - a``, ``τ/dt`` and ``-expm1(-dt/τ)`` are
        computed here by NumPy for the loop's law period ``ctx.dt`` (the ``dt`` the loop
        passes to :meth:`apply`), with :meth:`apply`'s expressions.

        Parameters
        ----------
        ctx : KernelContext
            The bound loop's context; the state (the lag output) starts at ``ctx.u0``.

        Returns
        -------
        Kernel or str
            The kernel, or why there is none (a time constant that does not fit).
        """
        from rotorlab.sim.kernels import Kernel

        m = ctx.u0.shape[1]
        if _per_input(self.time_constant, m) is None:
            return _mismatch("FirstOrderLag", "time_constant", self.time_constant, m)
        h = _dt(ctx.dt)
        tc = np.asarray(self.time_constant)
        a = np.exp(-h / tc)
        coeffs = (a, 1.0 - a, tc / h, -np.expm1(-h / tc))
        data = (*(_per_input(c, m) for c in coeffs), _LAG_OUTPUTS.index(self.output))
        return Kernel(
            functions={"apply": "rotorlab.sim.part_kernels:first_order_lag_apply"},
            data=data,
            state=np.array(ctx.u0, dtype=float),
            label="FirstOrderLag",
        )


class DelayState(NamedTuple):
    """State of :class:`Delay`: the ``samples`` latest commands, oldest first, each (..., m)."""

    pending: tuple[np.ndarray, ...]


@dataclass(frozen=True, eq=False)
class Delay:
    """A delay of whole law periods on the command path: ``u_k = u_cmd_{k - samples}``.

    The command the law computes from the measurement at ``t_k`` reaches the plant at
    ``t_{k + samples}`` and is held one period, as on a controller whose computation (or
    bus transfer) takes ``samples`` periods; before the delay has filled the plant keeps
    the initial input ``u0``. ``samples = 0`` passes the command through. A law that feeds
    its estimator its own command (:class:`~rotorlab.laws.OutputFeedback`) does not know
    of the delay: that is the mismatch a computation delay causes on a rig. (Sensor
    transport delay is :class:`~rotorlab.sim.Sensor`'s ``delay_samples``.)

    Parameters
    ----------
    samples : int
        Delay ``d`` in law periods (>= 0); the delay in seconds is ``d * dt_law``.
    """

    samples: int

    def __post_init__(self) -> None:
        d = self.samples
        if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or d < 0:
            raise ParameterError(
                f"Delay.samples must be a whole number of law periods >= 0, got {d!r}; "
                "a delay in seconds is samples = round(delay_s / dt_law)."
            )
        object.__setattr__(self, "samples", int(d))

    def init(self, u0: np.ndarray) -> DelayState:
        """The delay line filled with ``u0``."""
        u = np.array(u0, dtype=float)
        return DelayState(tuple(u.copy() for _ in range(self.samples)))

    def apply(
        self, state: DelayState, u_cmd: np.ndarray, dt: float
    ) -> tuple[np.ndarray, DelayState]:
        """The command of ``samples`` periods ago; ``u_cmd`` joins the line."""
        _dt(dt)
        u = np.array(u_cmd, dtype=float)
        if not self.samples:
            return u, state
        return state.pending[0], DelayState((*state.pending[1:], u))

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled delay line (:func:`rotorlab.sim.part_kernels.delay_apply`).

        Parameters
        ----------
        ctx : KernelContext
            The bound loop's context; the state ``(N, samples * m)`` (oldest command
            first) starts filled with ``ctx.u0``.

        Returns
        -------
        Kernel
        """
        from rotorlab.sim.kernels import Kernel

        u0 = np.asarray(ctx.u0, dtype=float)
        return Kernel(
            functions={"apply": "rotorlab.sim.part_kernels:delay_apply"},
            data=(self.samples,),
            state=np.tile(u0, (1, self.samples)),
            label="Delay",
        )


@dataclass(frozen=True, eq=False)
class InputOffset:
    """Add a constant offset to the command: ``u = u_cmd + offset`` (stateless).

    This is a constant *input* disturbance ``ẋ = f(x, u + d)`` (000's constant ``d`` when
    it enters through ``B``) for models without an input-disturbance channel. The offset
    shows in ``SimResult.u`` (the applied input), not in ``SimResult.d``.

    Parameters
    ----------
    offset : scalar or (m,) array_like
        ``d`` in input units (finite).
    """

    offset: ArrayLike

    def __post_init__(self) -> None:
        d = _param("InputOffset", "offset", self.offset)
        if np.any(~np.isfinite(d)):
            raise ParameterError(f"InputOffset.offset must be finite, got {d}.")
        object.__setattr__(self, "offset", d)

    def init(self, u0: np.ndarray) -> None:
        """No state."""
        return None

    def apply(self, state: None, u_cmd: np.ndarray, dt: float) -> tuple[np.ndarray, None]:
        """``u_cmd + offset``."""
        return np.asarray(u_cmd, dtype=float) + self.offset, None

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled offset (:func:`rotorlab.sim.part_kernels.input_offset_apply`).

        Parameters
        ----------
        ctx : KernelContext
            The bound loop's context.

        Returns
        -------
        Kernel or str
            The kernel (no state), or why there is none (an offset that does not fit).
        """
        m = ctx.u0.shape[1]
        offset = _per_input(self.offset, m)
        if offset is None:
            return _mismatch("InputOffset", "offset", self.offset, m)
        return _stateless(ctx, "input_offset_apply", (offset,), "InputOffset")


@dataclass(frozen=True, eq=False, init=False)
class ActuatorChain:
    """Stages applied in order: ``ActuatorChain(RateLimit(5.0), Saturation(0, 1))``.

    The output of each stage is the command of the next; the state is the tuple of the
    stages' states. ``init(u0)`` starts every stage at ``u0``.
    """

    stages: tuple[Any, ...] = field()

    def __init__(self, *stages: Any) -> None:
        if not stages:
            raise ParameterError("ActuatorChain needs at least one stage, e.g. Saturation(0, 1).")
        for i, s in enumerate(stages):
            if not (callable(getattr(s, "init", None)) and callable(getattr(s, "apply", None))):
                raise ParameterError(
                    f"ActuatorChain stage {i} ({type(s).__name__}) has no init(u0) / "
                    "apply(state, u_cmd, dt) methods; pass actuator objects."
                )
        object.__setattr__(self, "stages", tuple(stages))

    def init(self, u0: np.ndarray) -> tuple[Any, ...]:
        """Each stage's state, initialized at ``u0``."""
        return tuple(s.init(u0) for s in self.stages)

    def apply(
        self, state: tuple[Any, ...], u_cmd: np.ndarray, dt: float
    ) -> tuple[np.ndarray, tuple[Any, ...]]:
        """Apply the stages in order."""
        u = np.asarray(u_cmd, dtype=float)
        new = []
        for stage, s in zip(self.stages, state, strict=True):
            u, s2 = stage.apply(s, u, dt)
            new.append(s2)
        return u, tuple(new)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The stages' kernels composed in order (a generated ``def {name}`` template).

        Parameters
        ----------
        ctx : KernelContext
            The bound loop's context (every stage starts from ``ctx.u0``).

        Returns
        -------
        Kernel or str
            The composition (children the stages; state the stages' states side by
            side), or why there is none (the first stage without a kernel).
        """
        from rotorlab.sim.kernels import Kernel, kernel_of

        kids = []
        for i, stage in enumerate(self.stages):
            k = kernel_of(stage, ctx, f"stage {i}")
            if isinstance(k, str):
                return k
            if "apply" not in k.functions:
                return f"stage {i} ({type(stage).__name__}) has no compiled apply"
            kids.append(k)
        lines = [
            "def {name}(p, S, U, OUT, dt):",
            "    N = U.shape[0]",
            "    m = U.shape[1]",
        ]
        start, cur = 0, "U"
        for i, k in enumerate(kids):
            stop = start + k.n_state
            out = "OUT" if i == len(kids) - 1 else f"T{i}"
            if out != "OUT":
                lines.append(f"    {out} = np.empty((N, m))")
            lines.append(f"    {{c{i}.apply}}(p[{i + 1}], S[:, {start}:{stop}], {cur}, {out}, dt)")
            start, cur = stop, out
        return Kernel(
            functions={"apply": "\n".join(lines)},
            data=(len(kids),),
            state=np.concatenate([k.state for k in kids], axis=1),
            children=tuple(kids),
            label="ActuatorChain",
        )
