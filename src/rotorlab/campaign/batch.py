"""Many runs of one closed loop at once: :func:`simulate_batch`.

Each run ``k`` gets its own generator, ``np.random.default_rng(SeedSequence(root_seed,
spawn_key=(k,)))`` (the ``k``-th child of ``SeedSequence(root_seed).spawn(...)``), so run
``k`` is reproducible on its own (:func:`simulate_run`) whatever batch or chunk it ran in.
The generator first draws the run's :class:`RunSpec` (``sample(rng, k)``); the same
generator then drives the run's random sensors and disturbances.

How the batch is vectorized:

- Runs with the **same parameter overrides** (``RunSpec.params``, usually none) form one
  group, simulated by one call of :func:`rotorlab.sim.simulate` with ``x0`` of shape
  ``(N_g, n)``. Parameters are scalars of a validated :class:`~rotorlab.models.Params`
  set, so runs with different parameter values are different models and go to different
  groups (a group of one run is a plain single run). A parameter that should vary
  per run *and* stay vectorized is best given as a disturbance channel where the model
  has one (``Quadrotor6DOF``'s ``m_payload`` varies the mass): ``RunSpec.d_const``.
- ``RunSpec.d_const`` (constant disturbance values per run) is stacked into one
  ``(N_g, k)`` array: fully vectorized.
- ``RunSpec.disturbances`` (arbitrary per-run disturbance objects) and random sensors are
  evaluated run by run inside the vectorized loop (one Python call per run and law step),
  each with its run's generator: exact per-run streams at a per-run cost. Deterministic
  sensors (``needs_rng = False``) are shared and vectorized.
- When every part of the group has a compiled kernel (:mod:`rotorlab.sim.compiled`),
  the whole group runs in one compiled call (with ``fast=None``, runs that differ in
  parameters compile the loop when the NumPy loop would take long over the whole batch,
  though each group alone is short); each run's sensors draw from its own
  generator inside the compiled loop, the same draws in the same order as the
  run-by-run evaluation, so the results equal the NumPy loop's to round-off (tests) and
  run ``k`` stays reproducible on its own.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from rotorlab.errors import DimensionError, InvalidNamesError, InvalidOptionError
from rotorlab.sim import FullStateOutput, SimResult, simulate
from rotorlab.sim.result import Event, Outcome

__all__ = ["BatchResult", "RunSpec", "run_generator", "run_seed", "simulate_batch", "simulate_run"]


def _float_map(name: str, value: Mapping[str, float]) -> dict[str, float]:
    out = {}
    for key, v in dict(value).items():
        if not isinstance(key, str):
            raise InvalidOptionError(f"{name} keys must be names (str), got {key!r}.")
        f = float(v)
        if not math.isfinite(f):
            raise InvalidOptionError(f"{name}[{key!r}] must be finite, got {v!r}.")
        out[key] = f
    return out


def _scenario_args(value: Mapping[str, Any]) -> dict[str, Any]:
    """RunSpec.scenario: names to JSON scalars (they key a cache and go to the store)."""
    if not isinstance(value, Mapping):
        raise InvalidOptionError(
            f"RunSpec.scenario must map scenario_fn's keyword names to values, got {value!r}."
        )
    out = {}
    for key, v in value.items():
        if not isinstance(key, str) or not key.isidentifier():
            raise InvalidOptionError(
                f"RunSpec.scenario keys must be keyword names of scenario_fn, got {key!r}."
            )
        if not isinstance(v, (bool, int, float, str, np.integer, np.floating)) or (
            isinstance(v, (float, np.floating)) and not math.isfinite(v)
        ):
            raise InvalidOptionError(
                f"RunSpec.scenario[{key!r}] must be a finite number, a bool or a str, got {v!r}."
            )
        out[key] = v.item() if isinstance(v, (np.integer, np.floating)) else v
    return out


@dataclasses.dataclass(frozen=True, eq=False)
class RunSpec:
    """What one run of a batch samples (returned by ``sample(rng, k)``).

    Attributes
    ----------
    x0 : (n,) array_like
        Initial true state.
    params : Mapping[str, float]
        Parameter overrides (``model.params.replace(**params)``); runs with equal
        overrides are vectorized together (module docstring).
    d_const : Mapping[str, float]
        Constant values of named model disturbance channels (e.g. ``{"m_payload": 0.1}``),
        vectorized over the batch.
    disturbances : tuple
        Further disturbance objects of this run (evaluated run by run).
    u0 : (m,) array_like, optional
        Applied input before the first law sample (default zeros).
    info : Mapping[str, float]
        Extra sampled quantities to record with the run (e.g. a sea-state index).
    scenario : Mapping[str, int | float | str | bool]
        Keyword arguments of the campaign's ``scenario_fn`` for this run (e.g.
        ``{"course_seed": 17}``: a closed loop of its own, such as a generated course with
        its own plan and stop conditions). Empty (the default): the campaign's one
        scenario. Runs with equal ones share one built scenario
        (:func:`rotorlab.campaign.run_chunk`); :func:`simulate_batch` itself ignores it.
    """

    x0: Any
    params: Mapping[str, float] = dataclasses.field(default_factory=dict)
    d_const: Mapping[str, float] = dataclasses.field(default_factory=dict)
    disturbances: tuple[Any, ...] = ()
    u0: Any = None
    info: Mapping[str, float] = dataclasses.field(default_factory=dict)
    scenario: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        x0 = np.array(self.x0, dtype=float)
        if x0.ndim != 1 or not np.all(np.isfinite(x0)):
            raise DimensionError(
                f"RunSpec.x0 must be one finite state vector (n,), got shape {x0.shape}."
            )
        x0.setflags(write=False)
        object.__setattr__(self, "x0", x0)
        if self.u0 is not None:
            u0 = np.array(self.u0, dtype=float)
            if u0.ndim != 1:
                raise DimensionError(f"RunSpec.u0 must be one input vector, got {u0.shape}.")
            u0.setflags(write=False)
            object.__setattr__(self, "u0", u0)
        object.__setattr__(self, "params", _float_map("RunSpec.params", self.params))
        object.__setattr__(self, "d_const", _float_map("RunSpec.d_const", self.d_const))
        object.__setattr__(self, "info", _float_map("RunSpec.info", self.info))
        object.__setattr__(self, "scenario", _scenario_args(self.scenario))
        ds = self.disturbances
        seq = isinstance(ds, (tuple, list)) or isinstance(ds, Sequence)  # tuple: no ABC check
        object.__setattr__(self, "disturbances", tuple(ds) if seq else (ds,))

    def record(self) -> dict[str, Any]:
        """The sampled quantities as a JSON-ready dict (what the result store keeps)."""
        rec: dict[str, Any] = {"x0": self.x0.tolist()}
        if self.params:
            rec["params"] = dict(self.params)
        if self.d_const:
            rec["d_const"] = dict(self.d_const)
        if self.u0 is not None:
            rec["u0"] = self.u0.tolist()
        if self.disturbances:
            rec["disturbances"] = [repr(d) for d in self.disturbances]
        if self.scenario:
            rec["scenario"] = dict(self.scenario)
        rec.update(self.info)
        return rec

    def scenario_key(self) -> tuple[tuple[str, Any], ...]:
        """:attr:`scenario` as a sorted tuple (equal for runs that share a scenario)."""
        return tuple(sorted(self.scenario.items()))


def run_seed(root_seed: int, k: int) -> np.random.SeedSequence:
    """``SeedSequence(root_seed, spawn_key=(k,))``: child ``k`` of ``SeedSequence(root_seed)``."""
    if isinstance(root_seed, bool) or not isinstance(root_seed, (int, np.integer)):
        raise InvalidOptionError(f"root_seed must be a non-negative int, got {root_seed!r}.")
    if root_seed < 0 or k < 0:
        raise InvalidOptionError(f"root_seed and run index must be >= 0, got {root_seed}, {k}.")
    return np.random.SeedSequence(int(root_seed), spawn_key=(int(k),))


def run_generator(root_seed: int, k: int) -> np.random.Generator:
    """The generator of run ``k`` (PCG64 seeded by :func:`run_seed`)."""
    return np.random.default_rng(run_seed(root_seed, k))


@dataclasses.dataclass(frozen=True, eq=False)
class BatchResult:
    """Runs of :func:`simulate_batch`.

    Attributes
    ----------
    result : SimResult
        Batch result, arrays ``(K, N, ·)`` with run ``runs[i]`` in column ``i``
        (``result.run(i)`` is its single-run result).
    runs : tuple[int, ...]
        Run indices, in column order.
    specs : tuple[RunSpec, ...]
        The sampled specification of each run.
    root_seed : int
    """

    result: SimResult
    runs: tuple[int, ...]
    specs: tuple[RunSpec, ...]
    root_seed: int

    def __post_init__(self) -> None:
        if not (len(self.runs) == len(self.specs) == self.result.nruns):
            raise DimensionError(
                f"BatchResult needs one run index and spec per result column "
                f"({self.result.nruns}), got {len(self.runs)} and {len(self.specs)}."
            )

    def run(self, i: int) -> SimResult:
        """Column ``i`` (run index ``runs[i]``) as a single-run result."""
        return self.result.run(i)


class _ConstantChannels:
    """Constant per-run values of some disturbance channels (batched or single).

    ``constant = True`` lets the compiled loop (:mod:`rotorlab.sim.compiled`) take ``values``
    as each run's constant disturbance.
    """

    needs_rng = False
    constant = True

    def __init__(self, channels: tuple[str, ...], values: np.ndarray) -> None:
        self.channels = channels
        self.values = values

    def init(self, rng: Any, batch_shape: tuple[int, ...]) -> None:
        return None

    def sample(self, state: None, t: float, x: np.ndarray) -> tuple[np.ndarray, None]:
        return self.values, None

    def compiled_kernel(self, ctx: Any) -> Any:
        """Each run's constant values (:func:`rotorlab.sim.disturbances.constant_kernel`)."""
        from rotorlab.sim.disturbances import constant_kernel

        return constant_kernel(self.values, ctx.n_runs, "per-run constants")

    def __repr__(self) -> str:
        return f"_ConstantChannels({self.channels})"


class _PerRunSensor:
    """A random sensor evaluated run by run, each run with its own generator.

    Its compiled kernel is the sensor's kernel drawing run ``i`` from ``rngs[i]``, in the
    order ``measure`` would.
    """

    needs_rng = False
    per_run = True

    def __init__(self, sensor: Any, rngs: Sequence[np.random.Generator]) -> None:
        self.sensor = sensor
        self.rngs = rngs
        self.outputs = tuple(sensor.outputs)
        self.dt = getattr(sensor, "dt", None)
        self.hold = getattr(sensor, "hold", True)
        if hasattr(sensor, "name"):
            self.name = sensor.name

    def init(self, rng: Any, batch_shape: tuple[int, ...]) -> list[Any]:
        return [self.sensor.init(g, ()) for g in self.rngs]

    def compiled_kernel(self, ctx: Any) -> Any:
        """The sensor's kernel drawing run ``i`` from ``rngs[i]`` (as :meth:`measure`)."""
        from rotorlab.sim.kernels import kernel_of, rng_list

        make = getattr(self.sensor, "compiled_kernel", None)
        if make is None:
            return kernel_of(self.sensor, ctx, "sensor")
        return make(ctx, generators=rng_list(self.rngs))

    def measure(self, state: list[Any], t: float, y_true: np.ndarray) -> tuple[np.ndarray, Any]:
        rows = []
        new = []
        for i, s in enumerate(state):
            yi, si = self.sensor.measure(s, t, y_true[i])
            rows.append(yi)
            new.append(si)
        return np.stack(rows), new


#: The compiled sample of :class:`_PerRunDisturbances`: zeros, then each position's
#: kernel ``{cj}`` added into its channels (``@BODY@``, one block per position).
_PER_RUN_SAMPLE = """
def {name}(p, S, t, X, V):
    N = V.shape[0]
    for i in range(N):
        for c in range(V.shape[1]):
            V[i, c] = 0.0
@BODY@
"""


class _PerRunDisturbances:
    """Each run's own disturbance objects, evaluated run by run with its own generator."""

    needs_rng = False

    def __init__(
        self,
        channels: tuple[str, ...],
        per_run: Sequence[tuple[Any, ...]],
        rngs: Sequence[np.random.Generator],
    ) -> None:
        self.channels = channels
        self.per_run = per_run
        self.rngs = rngs
        self.index = [[[channels.index(c) for c in d.channels] for d in ds] for ds in per_run]

    def init(self, rng: Any, batch_shape: tuple[int, ...]) -> list[list[Any]]:
        return [[d.init(g, ()) for d in ds] for ds, g in zip(self.per_run, self.rngs, strict=True)]

    def compiled_kernel(self, ctx: Any) -> Any:
        """Position ``j`` of every run's disturbances as one kernel, summed into the
        channels in :meth:`sample`'s order (template :data:`_PER_RUN_SAMPLE`): their type's
        ``compiled_rows`` (row ``i`` drawing from ``rngs[i]``), or, for deterministic
        disturbances that are the same in every run, their own kernel (a deterministic
        part's value for run ``i`` is its batch value's row ``i``)."""
        from rotorlab.sim.kernels import Kernel, readonly, rng_list

        counts = {len(ds) for ds in self.per_run}
        if len(counts) != 1:
            return "the runs have different numbers of disturbances"
        generators = rng_list(self.rngs)
        kids, index = [], []
        for j in range(counts.pop()):
            parts = [ds[j] for ds in self.per_run]
            kind = type(parts[0])
            rows = getattr(kind, "compiled_rows", None)
            if len({tuple(d.channels) for d in parts}) != 1:
                return f"the runs' disturbances {kind.__name__} write different channels"
            if any(type(d) is not kind for d in parts):
                names = sorted({type(d).__name__ for d in parts})
                return f"the runs' disturbances at position {j} differ in type ({', '.join(names)})"
            if rows is not None:
                k = rows(parts, ctx, generators)
            elif not getattr(kind, "needs_rng", True):
                k = _shared_kernel(parts, ctx)
            else:
                return f"per-run disturbances {kind.__name__} have no compiled per-run kernel"
            if isinstance(k, str):
                return f"per-run disturbance {kind.__name__}: {k}"
            kids.append(k)
            index.append(readonly(self.index[0][j], np.int64))
        lines, col = [], 0
        for j, k in enumerate(kids):
            w, ns = len(index[j]), k.n_state
            lines += [
                f"    T{j} = np.empty((N, {w}))",
                f"    {{c{j}.sample}}(p[{j + 1}], S[:, {col}:{col + ns}], t, X, T{j})",
                f"    idx{j} = p[0][{j}]",
                "    for i in range(N):",
                f"        for c in range({w}):",
                f"            V[i, idx{j}[c]] += T{j}[i, c]",
            ]
            col += ns
        template = _PER_RUN_SAMPLE.replace("@BODY@", "\n".join(lines))
        return Kernel(
            functions={"sample": template},
            data=tuple(index),
            state=np.concatenate([k.state for k in kids], axis=1),
            children=tuple(kids),
            label="per-run disturbances",
        )

    def sample(self, state: list[list[Any]], t: float, x: np.ndarray) -> tuple[np.ndarray, Any]:
        out = np.zeros((len(self.per_run), len(self.channels)))
        for i, ds in enumerate(self.per_run):
            for j, d in enumerate(ds):
                vals, state[i][j] = d.sample(state[i][j], t, x[i])
                out[i, self.index[i][j]] += vals
        return out, state


def _shared_kernel(parts: Sequence[Any], ctx: Any) -> Any:
    """The kernel of deterministic disturbances that are the same in every run: the first
    one's, when every distinct one has the same kernel (functions, data and state of one
    row); else a sentence saying they differ."""
    from dataclasses import replace

    from rotorlab.sim.kernels import kernel_of

    what = "per-run disturbance"
    one = replace(ctx, n_runs=1, x0=ctx.x0[:1], u0=ctx.u0[:1])
    first = kernel_of(parts[0], one, what)
    if isinstance(first, str):
        return first
    seen = {id(parts[0])}
    for d in parts[1:]:
        if id(d) in seen:
            continue
        seen.add(id(d))
        k = kernel_of(d, one, what)
        if isinstance(k, str):
            return k
        if not _same_kernel(first, k):
            return (
                f"the runs' {type(d).__name__} disturbances differ (a deterministic one has a "
                "compiled per-run form only when it is the same in every run)"
            )
    return kernel_of(parts[0], ctx, what)


def _same_kernel(a: Any, b: Any) -> bool:
    """Equal functions, data (arrays, numbers, nested tuples), state and children."""

    def same(x: Any, y: Any) -> bool:
        if isinstance(x, tuple) and isinstance(y, tuple):
            return len(x) == len(y) and all(same(u, v) for u, v in zip(x, y, strict=True))
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            xa, ya = np.asarray(x), np.asarray(y)
            return xa.shape == ya.shape and xa.dtype == ya.dtype and np.array_equal(xa, ya)
        return type(x) is type(y) and x == y

    return (
        dict(a.functions) == dict(b.functions)
        and same(a.full_data(), b.full_data())
        and np.array_equal(a.state, b.state)
    )


def _needs_rng(obj: object) -> bool:
    return bool(getattr(obj, "needs_rng", True))


def _listify(value: Any) -> list[Any]:
    if value is None:
        return []
    return list(value) if isinstance(value, (list, tuple)) else [value]


def _model_for(model: Any, params: Mapping[str, float]) -> Any:
    """``model`` with parameter overrides: ``type(model)(model.params.replace(**params))``.

    A :class:`~rotorlab.sim.FullStateOutput` wrapper is rebuilt around the changed model.
    """
    if not params:
        return model
    if isinstance(model, FullStateOutput):
        return FullStateOutput(_model_for(model.model, params))
    return type(model)(model.params.replace(**params))


def _d_const_channels(model: Any, specs: Sequence[RunSpec]) -> tuple[str, ...]:
    dnames = tuple(getattr(model, "disturbances", ()))
    used: list[str] = []
    for s in specs:
        for c in s.d_const:
            if c not in dnames:
                raise InvalidNamesError(
                    f"RunSpec.d_const names {c!r}, which is not a disturbance channel of "
                    f"{type(model).__name__}: {list(dnames)}."
                )
            if c not in used:
                used.append(c)
    return tuple(c for c in dnames if c in used)


def _simulate_group(
    model: Any,
    law: Any,
    specs: Sequence[RunSpec],
    rngs: Sequence[np.random.Generator],
    options: Mapping[str, Any],
    *,
    batch: bool,
) -> SimResult:
    """One simulate call for runs sharing a model (batch=False: exactly one run, unbatched)."""
    return simulate(model, law, **_group_loop(model, specs, rngs, options, batch=batch))


def _whole_batch_fast(
    model: Any,
    law: Any,
    specs: Sequence[RunSpec],
    rngs: Sequence[np.random.Generator],
    options: Mapping[str, Any],
    n_total: int,
) -> bool | None:
    """``fast`` for every group of a batch whose runs differ in parameters (``fast=None``).

    Each group alone is a run or a few, too short to be worth compiling a new loop; the
    whole batch may be. The first group's loop decides: True when it has a compiled form
    not built yet and the NumPy loop would take over ``COMPILE_WORTH_S`` for all
    ``n_total`` runs; else None (each group decides, as ``simulate`` does).
    """
    from rotorlab.sim import bind, compiled

    kw = _group_loop(model, specs, rngs, options, batch=len(specs) > 1)
    bound = bind(model, law, **{**kw, "fast": False})
    plan = compiled.compiled_plan(bound)
    if isinstance(plan, str) or plan.built:
        return None
    per_run = compiled.numpy_estimate_s(bound) / bound.n_runs
    return True if per_run * n_total >= compiled.COMPILE_WORTH_S else None


def _group_loop(
    model: Any,
    specs: Sequence[RunSpec],
    rngs: Sequence[np.random.Generator],
    options: Mapping[str, Any],
    *,
    batch: bool,
) -> dict[str, Any]:
    """The keyword arguments of ``simulate`` (after model and law) for one group."""
    sensors = options.get("sensors")
    sensor_list = None if sensors is None else _listify(sensors)
    channels = _d_const_channels(model, specs)
    dists: list[Any] = []
    if channels:
        vals = np.array([[s.d_const.get(c, 0.0) for c in channels] for s in specs])
        dists.append(_ConstantChannels(channels, vals if batch else vals[0]))
    if batch:
        x0 = np.stack([s.x0 for s in specs])
        u0s = [s.u0 for s in specs]
        m = len(model.inputs)
        u0 = (
            None
            if all(u is None for u in u0s)
            else np.stack([np.zeros(m) if u is None else u for u in u0s])
        )
        if any(s.disturbances for s in specs):
            dnames = tuple(model.disturbances)
            dists.append(_PerRunDisturbances(dnames, [s.disturbances for s in specs], rngs))
        if sensor_list is not None:
            sensor_list = [_PerRunSensor(s, rngs) if _needs_rng(s) else s for s in sensor_list]
        rng = None
    else:
        x0 = specs[0].x0
        u0 = specs[0].u0
        dists.extend(specs[0].disturbances)
        rng = rngs[0]
    return {
        "x0": x0,
        "u0": u0,
        "sensors": sensor_list,
        "disturbances": dists,
        "rng": rng,
        **{k: v for k, v in options.items() if k != "sensors"},
    }


def _check_runs(n_runs: int, runs: Sequence[int] | None) -> tuple[int, ...]:
    if isinstance(n_runs, bool) or not isinstance(n_runs, (int, np.integer)) or n_runs < 1:
        raise InvalidOptionError(f"n_runs must be a positive int, got {n_runs!r}.")
    idx = tuple(range(int(n_runs))) if runs is None else tuple(int(k) for k in runs)
    if not idx:
        raise InvalidOptionError("runs is empty; give at least one run index.")
    bad = [k for k in idx if not 0 <= k < n_runs]
    if bad:
        raise InvalidOptionError(f"run indices {bad[:5]} are outside 0..{n_runs - 1}.")
    if len(set(idx)) != len(idx):
        raise InvalidOptionError("runs has repeated indices; each run index once.")
    return idx


def _merge(parts: list[tuple[list[int], SimResult]], n: int) -> SimResult:
    """Batch results of groups -> one batch result with columns in the original order."""
    K = max(r.t.shape[0] for _, r in parts)
    longest = max((r for _, r in parts), key=lambda r: r.t.shape[0])
    fields = ("x", "y", "y_true", "u_cmd", "u", "r", "d", "estimates")
    arrays: dict[str, np.ndarray | None] = {}
    for name in fields:
        first = getattr(parts[0][1], name)
        if first is None:
            arrays[name] = None
            continue
        out = np.full((K, n, first.shape[-1]), np.nan)
        for cols, r in parts:
            a = getattr(r, name)
            out[: a.shape[0], cols] = a
        arrays[name] = out
    outcomes: list[Outcome | None] = [None] * n
    lengths = [0] * n
    events: list[Event] = []
    for g, (cols, r) in enumerate(parts):
        for j, col in enumerate(cols):
            outcomes[col] = r.outcomes[j]
            lengths[col] = r.lengths[j]
        for e in r.events:
            if e.run is None:
                if g == 0:
                    events.append(e)
            else:
                events.append(Event(e.t, e.kind, e.detail, cols[e.run]))
    events.sort(key=lambda e: e.t)
    outs = tuple(o for o in outcomes if o is not None)
    bad = [o for o in outs if o.status != "completed"]
    if bad:
        first = min(bad, key=lambda o: o.t)
        status = "diverged" if any(o.status == "diverged" for o in bad) else "stopped"
        overall = Outcome(
            status, f"{len(bad)} of {n} runs did not complete; first: {first.reason}", first.t
        )
    else:
        overall = Outcome("completed", f"all {n} runs completed", outs[0].t)
    return SimResult(
        t=longest.t,
        **arrays,  # type: ignore[arg-type]
        states=longest.states,
        inputs=longest.inputs,
        outputs=longest.outputs,
        measurements=longest.measurements,
        disturbances=longest.disturbances,
        references=longest.references,
        estimate_names=longest.estimate_names,
        units=longest.units,
        events=tuple(events),
        outcome=overall,
        outcomes=outs,
        lengths=tuple(lengths),
        backend=longest.backend if len({r.backend for _, r in parts}) == 1 else "mixed",
        backend_note="; ".join(sorted({r.backend_note for _, r in parts if r.backend_note})),
    )


def _as_batch(r: SimResult) -> SimResult:
    """A single-run result as a batch of one."""
    fields = ("x", "y", "y_true", "u_cmd", "u", "r", "d", "estimates")
    arrays = {f: (None if getattr(r, f) is None else getattr(r, f)[:, None, :]) for f in fields}
    return SimResult(
        t=r.t,
        **arrays,  # type: ignore[arg-type]
        states=r.states,
        inputs=r.inputs,
        outputs=r.outputs,
        measurements=r.measurements,
        disturbances=r.disturbances,
        references=r.references,
        estimate_names=r.estimate_names,
        units=r.units,
        events=tuple(Event(e.t, e.kind, e.detail, 0) for e in r.events),
        outcome=r.outcome,
        outcomes=(r.outcome,),
        lengths=(r.t.shape[0],),
        backend=r.backend,
        backend_note=r.backend_note,
    )


def simulate_batch(
    model: Any,
    law: Any,
    *,
    n_runs: int,
    sample: Callable[[np.random.Generator, int], RunSpec],
    root_seed: int,
    t_final: float,
    dt_law: float,
    runs: Sequence[int] | None = None,
    integrator: Any = None,
    sensors: Any = None,
    actuators: Any = None,
    reference: Any = None,
    stop: Any = (),
    record_every: int = 1,
    fast: bool | None = None,
) -> BatchResult:
    """Simulate runs ``0 .. n_runs - 1`` (or the subset ``runs``) of a sampled closed loop.

    Parameters
    ----------
    model, law
        As for :func:`rotorlab.sim.simulate`; the law is shared by all runs.
    n_runs : int
        Size of the study (run indices ``0 .. n_runs - 1``).
    sample : callable ``(rng, k) -> RunSpec``
        Draws run ``k``'s initial state, parameter overrides and disturbances from its
        generator ``rng`` (the same generator then drives its random sensors and
        disturbances). Must use only ``rng`` for randomness.
    root_seed : int
        Root of the per-run seed sequences (:func:`run_seed`).
    t_final, dt_law, integrator, sensors, actuators, reference, stop, record_every, fast
        Passed to :func:`rotorlab.sim.simulate` (shared by all runs). With ``fast=None``
        a group whose parts the compiled loop supports (constant ``d_const`` and white-noise
        sensors included, each run's noise drawn from its own generator) runs in one
        compiled call; ``fast=False`` forces the NumPy loop (the reference).
    runs : sequence of int, optional
        Only these run indices (e.g. one chunk of a campaign), in this column order.

    Returns
    -------
    BatchResult
        Column ``i`` equals ``simulate_run(..., k=runs[i])``: with fixed-step
        integrators, to round-off of the vectorized arithmetic (the same operations on
        stacked arrays).
    """
    idx = _check_runs(n_runs, runs)
    rngs = [run_generator(root_seed, k) for k in idx]
    specs = [_sampled(sample, g, k) for k, g in zip(idx, rngs, strict=True)]
    options = {
        "t_final": t_final,
        "dt_law": dt_law,
        "integrator": integrator,
        "sensors": sensors,
        "actuators": actuators,
        "reference": reference,
        "stop": stop,
        "record_every": record_every,
        "fast": fast,
    }
    groups: dict[tuple[tuple[str, float], ...], list[int]] = {}
    for i, s in enumerate(specs):
        groups.setdefault(tuple(sorted(s.params.items())), []).append(i)
    if fast is None and len(groups) > 1:
        key, cols = next(iter(groups.items()))
        options["fast"] = _whole_batch_fast(
            _model_for(model, dict(key)),
            law,
            [specs[i] for i in cols],
            [rngs[i] for i in cols],
            options,
            len(specs),
        )
    parts = []
    for key, cols in groups.items():
        gmodel = _model_for(model, dict(key))
        gspecs = [specs[i] for i in cols]
        grngs = [rngs[i] for i in cols]
        if len(cols) == 1:
            res = _as_batch(_simulate_group(gmodel, law, gspecs, grngs, options, batch=False))
        else:
            res = _simulate_group(gmodel, law, gspecs, grngs, options, batch=True)
        parts.append((cols, res))
    result = parts[0][1] if len(parts) == 1 else _merge(parts, len(specs))
    return BatchResult(result=result, runs=idx, specs=tuple(specs), root_seed=int(root_seed))


def simulate_run(
    model: Any,
    law: Any,
    *,
    k: int,
    sample: Callable[[np.random.Generator, int], RunSpec],
    root_seed: int,
    t_final: float,
    dt_law: float,
    integrator: Any = None,
    sensors: Any = None,
    actuators: Any = None,
    reference: Any = None,
    stop: Any = (),
    record_every: int = 1,
    fast: bool | None = None,
) -> SimResult:
    """Run ``k`` of a :func:`simulate_batch` study on its own (a single-run result).

    Draws ``spec = sample(run_generator(root_seed, k), k)`` and calls
    :func:`rotorlab.sim.simulate` with that generator, the spec's initial state, inputs
    and disturbances, and the model with the spec's parameter overrides.
    """
    g = run_generator(root_seed, k)
    spec = _sampled(sample, g, k)
    options = {
        "t_final": t_final,
        "dt_law": dt_law,
        "integrator": integrator,
        "sensors": sensors,
        "actuators": actuators,
        "reference": reference,
        "stop": stop,
        "record_every": record_every,
        "fast": fast,
    }
    return _simulate_group(_model_for(model, spec.params), law, [spec], [g], options, batch=False)


def _sampled(
    sample: Callable[[np.random.Generator, int], RunSpec], g: np.random.Generator, k: int
) -> RunSpec:
    """``sample(g, k)``, checked to be a RunSpec."""
    spec = sample(g, k)
    if not isinstance(spec, RunSpec):
        raise TypeError(f"sample(rng, {k}) must return a RunSpec, got {type(spec).__name__}.")
    return spec
