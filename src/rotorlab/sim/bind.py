"""Binding a closed loop: validate the parts once and resolve every name to an index.

:func:`bind` takes exactly the arguments of :func:`~rotorlab.sim.simulate` and returns a
:class:`BoundLoop`: the parts, the validated initial values, the law period and the
number of periods, the index maps of the sensors and disturbances, the sensors' sample
ratios, the input bounds, the signal names of the result and, when the compiled loop of
:mod:`rotorlab.sim.compiled` applies, its plan. Every error a loop can raise because of
its arguments is raised here, with the fix in the message; running a bound loop
(:func:`rotorlab.sim.loop.run_numpy`, :func:`rotorlab.sim.compiled.run_compiled`) only
runs it. The per-period order both runs follow is the loop contract in the module
docstring of :mod:`rotorlab.sim.loop`.

A bound loop holds no random state: the generator is an argument of the run, so one
bound loop runs many times (equal seeds give equal results).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import real_array
from rotorlab.errors import (
    DimensionError,
    InvalidNamesError,
    InvalidOptionError,
    InvalidTimeStepError,
    NonFiniteError,
)
from rotorlab.sim.integrators import RK4, Integrator
from rotorlab.sim.protocols import (
    Actuator,
    BoundStopCondition,
    Disturbance,
    Reference,
    SensorLike,
)
from rotorlab.sim.reference import ConstantReference
from rotorlab.sim.stop import NonFinite

if TYPE_CHECKING:
    from rotorlab.sim.compiled import CompiledPlan

__all__ = ["BoundLoop", "SignalNames", "bind", "estimate_names_of"]


@dataclass(frozen=True, eq=False)
class SignalNames:
    """The names that label a result's arrays, and the units by name.

    ``measurements`` are the sensors' outputs in order (``"<sensor>.<output>"`` when two
    sensors measure the same output); ``references`` the law's reference names (or
    ``r0..``); ``estimate_names`` the law's estimate (empty without ``estimate_of``).
    """

    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    measurements: tuple[str, ...]
    disturbances: tuple[str, ...]
    references: tuple[str, ...]
    estimate_names: tuple[str, ...]
    units: Mapping[str, str]

    def __post_init__(self) -> None:
        object.__setattr__(self, "units", MappingProxyType(dict(self.units)))

    def as_dict(self) -> dict[str, Any]:
        """The names as keyword arguments of :class:`~rotorlab.sim.SimResult`."""
        return {
            "states": self.states,
            "inputs": self.inputs,
            "outputs": self.outputs,
            "measurements": self.measurements,
            "disturbances": self.disturbances,
            "references": self.references,
            "estimate_names": self.estimate_names,
            "units": dict(self.units),
        }


@dataclass(frozen=True, eq=False)
class BoundLoop:
    """A validated closed loop, ready to run (build it with :func:`bind`).

    Attributes
    ----------
    model, law, integrator, reference
        The parts (``reference`` defaults to zeros of size ``law.nref``, ``integrator``
        to ``RK4(dt=dt_law / 10)``).
    sensors : tuple of SensorLike or None
        None: the law measures ``y = h(x, u)``.
    actuators, disturbances : tuple
        In the order they are applied (actuators) and summed (disturbances).
    stops : tuple of BoundStopCondition
        The extra stop conditions, bound to the model's names.
    nonfinite : BoundStopCondition
        The always-on check for a non-finite state.
    x0 : (n,) or (N, n) ndarray
        The initial true state (read-only).
    u0 : (m,) or (N, m) ndarray
        The applied input before the first sample, with the batch shape of ``x0``.
    dt, t_final : float
        Law period and duration in s; ``n_steps = t_final / dt`` periods.
    record_every : int
        Every ``record_every``-th law sample is recorded.
    sensor_index : tuple of tuple of int
        Per sensor, the indices of the model outputs it measures.
    sensor_ratio : tuple of int
        Per sensor, its sample period in law periods (1: every law step).
    disturbance_index : tuple of tuple of int
        Per disturbance, the indices of the model's disturbance channels it writes.
    lower, upper : (m,) ndarray
        The model's input bounds (read-only); ``clips`` is False when all are infinite.
    has_estimate : bool
        The law has ``estimate_of`` (its estimate is recorded).
    random_part : str
        The type name of the first random sensor or disturbance ("" when none).
    names : SignalNames
        The names of the result's signals.
    fast : bool or None
        The backend asked for (``simulate``'s ``fast``).
    compiled : CompiledPlan or None
        The compiled loop's plan when it runs this loop (``fast`` is not False and every
        part is one it supports), else None.
    compiled_note : str
        Why the compiled loop does not run it ("" when it does or was not considered).
    """

    model: Any
    law: Any
    integrator: Integrator
    reference: Reference
    sensors: tuple[SensorLike, ...] | None
    actuators: tuple[Actuator, ...]
    disturbances: tuple[Disturbance, ...]
    stops: tuple[BoundStopCondition, ...]
    nonfinite: BoundStopCondition
    x0: np.ndarray
    u0: np.ndarray
    dt: float
    t_final: float
    n_steps: int
    record_every: int
    sensor_index: tuple[tuple[int, ...], ...]
    sensor_ratio: tuple[int, ...]
    disturbance_index: tuple[tuple[int, ...], ...]
    lower: np.ndarray
    upper: np.ndarray
    clips: bool
    has_estimate: bool
    random_part: str
    names: SignalNames
    fast: bool | None = None
    compiled: CompiledPlan | None = None
    compiled_note: str = ""

    def __post_init__(self) -> None:
        for name in ("x0", "u0", "lower", "upper"):
            a = getattr(self, name)
            if a.flags.writeable:
                a = np.array(a, dtype=float)
                a.setflags(write=False)
                object.__setattr__(self, name, a)

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """``()`` for a single run, ``(N,)`` for a batch."""
        return tuple(self.x0.shape[:-1])

    @property
    def is_batch(self) -> bool:
        """True when ``x0`` has a batch axis."""
        return self.x0.ndim == 2

    @property
    def n_runs(self) -> int:
        """Number of runs (1 for a single run)."""
        return int(self.x0.shape[0]) if self.is_batch else 1

    @property
    def n_records(self) -> int:
        """Number of recorded samples of a completed run."""
        return self.n_steps // self.record_every + 1

    @property
    def record_times(self) -> np.ndarray:
        """The recorded sample times in s, shape ``(n_records,)``."""
        return np.arange(self.n_records) * (self.record_every * self.dt)

    @property
    def needs_rng(self) -> bool:
        """True when a sensor or a disturbance is random (the run needs an ``rng``)."""
        return bool(self.random_part)

    def require_rng(self, rng: object) -> None:
        """Raise unless ``rng`` is a Generator, or None for a loop with no random part."""
        _require_rng(self.random_part, rng)


def bind(
    model: Any,
    law: Any,
    *,
    x0: ArrayLike,
    t_final: float,
    dt_law: float,
    integrator: Integrator | None = None,
    u0: ArrayLike | None = None,
    sensors: Any = None,
    actuators: Any = None,
    disturbances: Any = (),
    reference: Any = None,
    stop: Any = (),
    rng: np.random.Generator | None = None,
    record_every: int = 1,
    fast: bool | None = None,
) -> BoundLoop:
    """Validate a closed loop and bind its names: the first half of :func:`simulate`.

    Parameters
    ----------
    model, law
        The plant and the discrete law, as for :func:`~rotorlab.sim.simulate`.
    x0, t_final, dt_law, integrator, u0
        As for ``simulate``.
    sensors, actuators, disturbances, reference, stop, record_every
        As for ``simulate``.
    fast : bool, optional
        As for ``simulate``; the backend is chosen here: the compiled plan is made when
        ``fast`` is not False and every part is one the compiled loop supports.
    rng : numpy.random.Generator, optional
        Checked as ``simulate`` checks it (required when a sensor or a disturbance is
        random). The compiled plan keeps the kernels it built with it for the first run
        given the same generator (a run always draws from the generator it is given; a
        different one, or a second run, builds the kernels again).

    Returns
    -------
    BoundLoop
        Run it with :func:`rotorlab.sim.run` (the backend chosen here),
        :func:`rotorlab.sim.run_numpy` or, when ``compiled`` is set,
        :func:`rotorlab.sim.compiled.run_compiled`.

    Raises
    ------
    TypeError, DimensionError, InvalidNamesError
        For a part that does not follow its protocol, mismatched sizes, unknown names.
    InvalidTimeStepError, NonFiniteError, InvalidOptionError
        For a duration that is not a whole number of law periods, non-finite initial
        values, a missing generator, or ``fast=True`` for a loop the compiled path
        cannot run.
    """
    states, inputs, outputs, dnames = _model_names(model)
    _check_law(law, model, inputs)
    dt, T, K, every = _timing(dt_law, t_final, record_every)
    integ = _integrator(integrator, dt)
    x, u_prev = _initial_values(x0, u0, states, inputs)
    sensor_list = None if sensors is None else _as_list(sensors)
    dist_list = _as_list(disturbances)
    act_list = _as_list(actuators)
    stop_list = _as_list(stop)
    s_idx, s_ratio, meas_names = _bind_sensors(sensor_list, outputs, dt, type(model).__name__)
    _check_measurements(law, meas_names, sensor_list is None)
    d_idx = _bind_disturbances(dist_list, dnames, type(model).__name__)
    ref = _bind_reference(reference, law)
    random_part = _random_part([*(sensor_list or []), *dist_list])
    _require_rng(random_part, rng)
    _check_actuators(act_list)
    bound_stops = tuple(c.bind(model) for c in stop_list)
    nonfinite = NonFinite().bind(model)
    lo, hi = (np.asarray(b, dtype=float) for b in model.input_bounds)
    has_est = hasattr(law, "estimate_of")
    names = _signal_names(model, law, meas_names, has_est, states, inputs, outputs, dnames)
    bound_stops = _bind_estimate_stops(bound_stops, law, has_est, names.estimate_names)
    bound = BoundLoop(
        model=model,
        law=law,
        integrator=integ,
        reference=ref,
        sensors=None if sensor_list is None else tuple(sensor_list),
        actuators=tuple(act_list),
        disturbances=tuple(dist_list),
        stops=bound_stops,
        nonfinite=nonfinite,
        x0=x,
        u0=u_prev,
        dt=dt,
        t_final=T,
        n_steps=K,
        record_every=every,
        sensor_index=s_idx,
        sensor_ratio=s_ratio,
        disturbance_index=d_idx,
        lower=lo,
        upper=hi,
        clips=bool(np.any(np.isfinite(lo)) or np.any(np.isfinite(hi))),
        has_estimate=has_est,
        random_part=random_part,
        names=names,
        fast=fast,
    )
    _check_record_size(bound)
    return _choose_backend(bound, rng)


#: The largest recorded result :func:`bind` accepts, in bytes (the arrays of a SimResult).
MAX_RECORD_BYTES = 8 * 2**30


def _check_record_size(b: BoundLoop) -> None:
    """InvalidOptionError when the recorded arrays would not fit (t_final / dt_law huge)."""
    nm = b.names
    width = 1 + len(nm.states) + 2 * len(nm.inputs) + len(nm.outputs) + len(nm.measurements)
    width += len(nm.disturbances) + len(nm.references) + len(nm.estimate_names)
    need = float(b.n_records) * width * 8.0 * max(1, b.n_runs)
    if need > MAX_RECORD_BYTES:
        raise InvalidOptionError(
            f"recording {b.n_records:.3g} samples of {width} signals "
            f"({b.n_runs} run(s)) needs {need / 2**30:.3g} GiB, more than "
            f"{MAX_RECORD_BYTES / 2**30:g} GiB: shorten t_final ({b.t_final:g} s), or record "
            f"every k-th sample (record_every, now {b.record_every})."
        )


# ---------------------------------------------------------------- the backend


def _choose_backend(bound: BoundLoop, rng: np.random.Generator | None) -> BoundLoop:
    """``bound`` with the compiled plan when ``fast`` allows it and the loop qualifies
    (its kernels built with ``rng``, for the first run with it)."""
    fast = bound.fast
    if fast is False:
        return bound
    from rotorlab.sim import compiled

    plan = compiled.compiled_plan(bound, rng)
    if isinstance(plan, str):
        if fast:
            raise InvalidOptionError(f"fast=True but {plan}; use fast=None (automatic).")
        return replace(bound, compiled_note=plan)
    if fast is None and not plan.built:
        est = compiled.numpy_estimate_s(bound)
        if est < compiled.COMPILE_WORTH_S:
            note = (
                f"the compiled loop is not built yet and this run is short (about {est:.2g} s "
                f"in NumPy, less than compiling it): fast=True compiles it once, later runs "
                "load it"
            )
            return replace(bound, compiled_note=note)
    return replace(bound, compiled=plan)


# ---------------------------------------------------------------- validation helpers


def _number(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InvalidTimeStepError(f"{name} must be a positive number of seconds, got {value!r}.")
    try:
        v = float(value)
    except OverflowError:
        v = math.inf
    if not math.isfinite(v) or v <= 0.0:
        raise InvalidTimeStepError(f"{name} must be a positive finite number of seconds, got {v}.")
    return v


def _multiple(name: str, T: float, dt: float) -> int:
    """``T / dt`` as an integer, or raise (within 1e-9 relative)."""
    ratio = T / dt
    if not math.isfinite(ratio) or ratio > 2.0**53:
        raise InvalidTimeStepError(
            f"{name} = {T:g} s is {ratio:.3g} periods of dt_law = {dt:g} s, too many to count "
            f"exactly; shorten {name} or lengthen dt_law."
        )
    k = round(ratio)
    if k < 1 or abs(ratio - k) > 1e-9 * max(1.0, ratio):
        raise InvalidTimeStepError(
            f"{name} = {T:g} s must be a whole multiple of dt_law = {dt:g} s (got {ratio:.6g} "
            f"periods); choose {name} = {max(1, k) * dt:g} s or another dt_law."
        )
    return int(k)


def _as_list(value: object) -> list[Any]:
    if value is None:
        return []
    if isinstance(value, (list, tuple)):
        return list(value)
    return [value]


def _state_array(name: str, value: ArrayLike, n: int, names: Sequence[str]) -> np.ndarray:
    a = real_array(name, value)
    if a.ndim not in (1, 2) or a.shape[-1] != n:
        raise DimensionError(
            f"{name} must have shape ({n},) or (N, {n}) for the {n} entries {list(names)}, got "
            f"{a.shape}."
        )
    if a.ndim == 2 and a.shape[0] == 0:
        raise DimensionError(
            f"{name} has shape {a.shape}: a batch of no runs; give at least one row (one "
            "initial state per run)."
        )
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise NonFiniteError(
            f"{name} has a non-finite entry ({names[int(bad[-1])]!r} at index "
            f"{tuple(int(i) for i in bad)}); give finite initial values."
        )
    return a


def _model_names(
    model: Any,
) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
    """``(states, inputs, outputs, disturbances)`` of a rotorlab Model, or TypeError."""
    for attr in ("states", "inputs", "outputs", "f", "h"):
        if not hasattr(model, attr):
            raise TypeError(
                f"model must be a rotorlab Model (states, inputs, outputs, f, h); "
                f"{type(model).__name__} has no {attr!r}."
            )
    dnames = tuple(getattr(model, "disturbances", ()))
    return tuple(model.states), tuple(model.inputs), tuple(model.outputs), dnames


def _check_law(law: Any, model: Any, inputs: tuple[str, ...]) -> None:
    """The law follows the Controller protocol and commands every model input."""
    for attr in ("init", "step", "nin", "nref", "nout"):
        if not hasattr(law, attr):
            raise TypeError(
                f"law must follow the Controller protocol (init, step, nin, nref, nout); "
                f"{type(law).__name__} has no {attr!r}."
            )
    if law.nout != len(inputs):
        raise DimensionError(
            f"{type(law).__name__} outputs {law.nout} commands but {type(model).__name__} has "
            f"{len(inputs)} inputs {list(inputs)}."
        )


def _timing(dt_law: float, t_final: float, record_every: int) -> tuple[float, float, int, int]:
    """``(dt, t_final, number of periods, record_every)`` validated."""
    dt = _number("dt_law", dt_law)
    T = _number("t_final", t_final)
    K = _multiple("t_final", T, dt)
    if isinstance(record_every, bool) or not isinstance(record_every, (int, np.integer)):
        raise InvalidOptionError(f"record_every must be a positive int, got {record_every!r}.")
    if record_every < 1:
        raise InvalidOptionError(f"record_every must be >= 1, got {record_every}.")
    every = int(record_every)
    if every > 2**53:
        # Past K every run records only its first sample, so clamping changes nothing but
        # keeps record_every * dt a float for an absurd value such as 10**400.
        every = K + 1
    return dt, T, K, every


def _integrator(integrator: Integrator | None, dt: float) -> Integrator:
    if integrator is None:
        return RK4(dt=dt / 10.0)
    if not hasattr(integrator, "advance"):
        raise TypeError(
            f"integrator must be an integrator object such as RK4(dt=...), "
            f"DormandPrince(...) or Euler(dt=...), got {integrator!r}."
        )
    return integrator


def _initial_values(
    x0: ArrayLike, u0: ArrayLike | None, states: tuple[str, ...], inputs: tuple[str, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """``(x0, u0)`` as float arrays, ``u0`` with the batch shape of ``x0`` (default 0)."""
    x = _state_array("x0", x0, len(states), states)
    batch_shape = x.shape[:-1]
    m = len(inputs)
    if u0 is None:
        return x, np.zeros((*batch_shape, m))
    u_prev = _state_array("u0", u0, m, inputs)
    u_prev = np.broadcast_to(u_prev, (*batch_shape, m)).copy() if batch_shape else u_prev
    if u_prev.shape != (*batch_shape, m):
        raise DimensionError(
            f"u0 must have shape {(*batch_shape, m)} to match x0, got {u_prev.shape}."
        )
    return x, u_prev


def _bind_sensors(
    sensor_list: list[Any] | None, outputs: tuple[str, ...], dt: float, mname: str
) -> tuple[tuple[tuple[int, ...], ...], tuple[int, ...], tuple[str, ...]]:
    """Per sensor its output indices and sample ratio; the measurement names."""
    if sensor_list is None:
        return (), (), outputs
    if not sensor_list:
        raise InvalidOptionError("sensors is an empty sequence; pass None for y = h(x, u).")
    s_idx: list[tuple[int, ...]] = []
    s_ratio: list[int] = []
    meas_names: list[str] = []
    for i, s in enumerate(sensor_list):
        outs = tuple(getattr(s, "outputs", ()))
        unknown = [o for o in outs if o not in outputs]
        if not outs or unknown:
            raise InvalidNamesError(
                f"sensor {i} ({type(s).__name__}) measures {list(outs)}; "
                + (f"{unknown} are not " if unknown else "it must name some of ")
                + f"the outputs of {mname}: {list(outputs)}."
            )
        s_idx.append(tuple(outputs.index(o) for o in outs))
        sdt = getattr(s, "dt", None)
        s_ratio.append(1 if sdt is None else _multiple(f"sensor {i} dt", float(sdt), dt))
        meas_names.extend(outs)
    if len(set(meas_names)) != len(meas_names):
        meas_names = []
        for i, s in enumerate(sensor_list):
            tag = getattr(s, "name", None) or f"sensor{i}"
            meas_names.extend(f"{tag}.{o}" for o in s.outputs)
    return tuple(s_idx), tuple(s_ratio), tuple(meas_names)


def _check_measurements(law: Any, meas_names: tuple[str, ...], from_model: bool) -> None:
    if law.nin != len(meas_names):
        raise DimensionError(
            f"{type(law).__name__} takes {law.nin} measurements but the loop gives it "
            f"{len(meas_names)}: {list(meas_names)}"
            + (" (the model outputs; pass sensors=... to select)" if from_model else "")
            + "."
        )


def _bind_disturbances(
    dist_list: list[Any], dnames: tuple[str, ...], mname: str
) -> tuple[tuple[int, ...], ...]:
    """Per disturbance, the indices of the channels it writes."""
    d_idx: list[tuple[int, ...]] = []
    for i, dist in enumerate(dist_list):
        ch = tuple(getattr(dist, "channels", ()))
        unknown = [c for c in ch if c not in dnames]
        if not ch or unknown:
            raise InvalidNamesError(
                f"disturbance {i} ({type(dist).__name__}) writes channels {list(ch)}; "
                + (f"{unknown} are not " if unknown else "it must name some of ")
                + f"the disturbances of {mname}: {list(dnames)}."
            )
        d_idx.append(tuple(dnames.index(c) for c in ch))
    return tuple(d_idx)


def _bind_reference(reference: Any, law: Any) -> Any:
    """The reference (default zeros of size ``law.nref``), checked against the law."""
    if reference is None:
        reference = ConstantReference(np.zeros(law.nref))
    for attr in ("size", "init", "step"):
        if not hasattr(reference, attr):
            raise TypeError(
                f"reference must follow the Reference protocol (size, init, step), "
                f"{type(reference).__name__} has no {attr!r}."
            )
    if reference.size != law.nref:
        raise DimensionError(
            f"the reference has {reference.size} channels but {type(law).__name__} expects "
            f"{law.nref}"
            + (f" ({list(law.references)})" if hasattr(law, "references") else "")
            + "."
        )
    return reference


def _random_part(parts: list[Any]) -> str:
    """The type name of the first part that needs a Generator ("" when none does).

    A part needs one unless it says ``needs_rng = False``.
    """
    for p in parts:
        if bool(getattr(p, "needs_rng", True)):
            return type(p).__name__
    return ""


def _require_rng(random_part: str, rng: object) -> None:
    if random_part and not isinstance(rng, np.random.Generator):
        raise InvalidOptionError(
            f"{random_part} is random: pass rng=np.random.default_rng(seed) "
            f"(got rng={rng!r}); simulate never picks a seed for you."
        )
    if rng is not None and not isinstance(rng, np.random.Generator):
        raise InvalidOptionError(f"rng must be a numpy.random.Generator, got {rng!r}.")


def _check_actuators(act_list: list[Any]) -> None:
    for i, a in enumerate(act_list):
        if not (hasattr(a, "init") and hasattr(a, "apply")):
            raise TypeError(f"actuator {i} ({type(a).__name__}) needs init(u0) and apply(...).")


def _bind_estimate_stops(
    stops: tuple[Any, ...], law: Any, has_est: bool, names: tuple[str, ...]
) -> tuple[Any, ...]:
    """The stop conditions, those that judge the estimate bound to its names."""
    out = []
    for c in stops:
        if getattr(c, "uses_estimate", False):
            if not has_est:
                raise InvalidOptionError(
                    f"{type(c).__name__} judges the law's estimate, but the law "
                    f"({type(law).__name__}) has none (no estimate_of): give a law with an "
                    "estimator, or drop the condition."
                )
            c = c.bind_estimate(names)
        out.append(c)
    return tuple(out)


def estimate_names_of(law: Any) -> tuple[str, ...]:
    """The names of a law's recorded estimate (``estimate_of``) when they fit it: the
    law's own ``estimate_names``, else its estimator's, else its estimator system's state
    names; else ``xhat0..``."""
    e0 = np.asarray(law.estimate_of(law.init()))
    est = getattr(law, "estimator", None)
    sys_ = getattr(est, "sys", None)
    cand = tuple(getattr(law, "estimate_names", ()) or getattr(est, "estimate_names", ()) or ())
    if not cand and sys_ is not None:
        cand = tuple(getattr(sys_, "states", ()))
    ne = e0.shape[-1]
    return cand if len(cand) == ne else tuple(f"xhat{i}" for i in range(ne))


def _signal_names(
    model: Any,
    law: Any,
    meas_names: tuple[str, ...],
    has_est: bool,
    states: tuple[str, ...],
    inputs: tuple[str, ...],
    outputs: tuple[str, ...],
    dnames: tuple[str, ...],
) -> SignalNames:
    units = dict(getattr(model, "units", {}) or {})
    units.setdefault("t", "s")
    q = law.nref
    law_refs = tuple(getattr(law, "references", ()))
    return SignalNames(
        states=states,
        inputs=inputs,
        outputs=outputs,
        measurements=meas_names,
        disturbances=dnames,
        references=law_refs if len(law_refs) == q else tuple(f"r{i}" for i in range(q)),
        estimate_names=estimate_names_of(law) if has_est else (),
        units=units,
    )
