"""The closed loop: a continuous plant, a discrete law, sensors, actuators, disturbances.

:func:`simulate` runs the law every ``dt_law`` seconds (``t_k = k dt_law``, k = 0..K with
``K dt_law = t_final``) and integrates the plant between samples with the input and the
disturbance held (zero-order hold). Inside one law period the order is (the loop
contract; tests pin it)::

    1. d_k, dstate = disturbances.sample(dstate, t_k, x_k)     (sum; zeros if none)
    2. y_true_k = model.h(x_k, u_{k-1})                         (u_{-1} = u0)
    3. y_k = sensors.measure(y_true_k)  at their own rates, held in between
       (NaN in between for a sensor with hold = False: only new readings are finite)
    4. r_k, rstate, events = reference.step(rstate, t_k, x_k)
    5. u_cmd_k, lstate = law.step(lstate, y_k, r_k)
    6. u_k = actuators.apply(u_cmd_k), clipped to model.input_bounds
       -> record sample k; check NaN in u_cmd_k and the stop conditions on (t_k, x_k, u_cmd_k)
    7. x_{k+1} = integrator.advance(x -> model.f(x, u_k, d_k), x_k, dt_law)
       -> a non-finite state or an integrator failure ends the run as "diverged"

At ``t_final`` steps 1-6 run once more (so every signal has a value at every sample) and
the run ends as "completed". Nothing inside the loop raises because of the plant or the
law: divergence ends the run with an :class:`~rotorlab.sim.Outcome` and a reason.

A batch is ``x0`` of shape ``(N, n)``: the same loop with every array carrying the batch
dimension; a run that stops is dropped from the integration (its later samples are NaN)
while the others go on, so each run equals its single-run simulation (with fixed-step
integrators; the adaptive one controls the worst element of the batch).

``simulate`` is two parts: :func:`~rotorlab.sim.bind` validates the parts and resolves
their names once into a :class:`~rotorlab.sim.BoundLoop` (and, when every part is one
the compiled loop supports, its plan), then :func:`run` runs it: :func:`run_numpy` here,
or :func:`rotorlab.sim.compiled.run_compiled`, both in the order above. The parts follow
the protocols of :mod:`rotorlab.sim.protocols`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError
from rotorlab.sim._assemble import assemble_result, saturation_event
from rotorlab.sim.bind import BoundLoop, bind
from rotorlab.sim.integrators import RK4, Euler, Integrator
from rotorlab.sim.result import Event, Outcome, SimResult

__all__ = ["FullStateOutput", "run", "run_numpy", "simulate"]


class FullStateOutput:
    """A model whose outputs are its states (``h(x, u) = x``), for state-feedback loops.

    Wraps ``model``: same states, inputs, disturbances, bounds, ``f`` and parameters; the
    outputs are named like the states. Use it when the law feeds back the full state
    (``simulate(FullStateOutput(model), StateFeedback(...), ...)``), possibly through
    sensors that measure some of the states.
    """

    def __init__(self, model: Any) -> None:
        for attr in ("states", "inputs", "f"):
            if not hasattr(model, attr):
                raise TypeError(
                    f"FullStateOutput wraps a rotorlab Model; {type(model).__name__} has no "
                    f"{attr!r}."
                )
        self.model = model
        self.states = tuple(model.states)
        self.inputs = tuple(model.inputs)
        self.outputs = tuple(model.states)
        self.disturbances = tuple(getattr(model, "disturbances", ()))
        self.params = getattr(model, "params", None)
        self.units = dict(getattr(model, "units", {}) or {})
        self.f = model.f

    @property
    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.model.input_bounds  # type: ignore[no-any-return]

    def compiled_kernel(self, ctx: Any) -> Any:
        """The wrapped model's kernel with ``h`` the state itself."""
        from dataclasses import replace

        from rotorlab.sim.kernels import kernel_of

        inner = kernel_of(self.model, ctx, "model")
        if isinstance(inner, str):
            return inner
        functions = {**inner.functions, "h": "rotorlab.models.kernels:full_state"}
        return replace(inner, functions=functions, label=f"FullStateOutput({inner.label})")

    def h(self, x: ArrayLike, u: ArrayLike, p: Any = None) -> np.ndarray:
        """The state itself (a copy), shape (..., n)."""
        return np.array(x, dtype=float)

    def __repr__(self) -> str:
        return f"FullStateOutput({self.model!r})"


def simulate(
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
) -> SimResult:
    """Simulate ``model`` under the discrete ``law`` from ``x0`` for ``t_final`` seconds.

    Parameters
    ----------
    model : rotorlab.models.Model
        The plant ``x' = f(x, u, d)``, ``y = h(x, u)`` (vectorized over a batch axis).
    law : controller
        ``init() -> s``, ``step(s, y, r) -> (u, s')`` with sizes ``nin`` (measurements),
        ``nref`` and ``nout`` (= the model's inputs). A law with ``estimate_of(s)`` has its
        estimate ``x̂[k|k-1]`` recorded.
    x0 : (n,) or (N, n) array_like
        Initial true state; ``(N, n)`` runs a batch of N runs.
    t_final, dt_law : float
        Duration and law period in s; ``t_final`` must be a whole multiple of ``dt_law``.
    integrator : Integrator, optional
        Default ``RK4(dt=dt_law / 10)``.
    u0 : (m,) or (N, m) array_like, optional
        Applied input before the first law sample (used by ``h`` at t = 0 and to start
        the actuators); default zeros.
    sensors : Sensor or sequence of Sensor, optional
        The measurement vector is the sensors' outputs concatenated in order; None gives
        ``y = h(x, u)``.
    actuators : Actuator or sequence of Actuator, optional
        Applied in order to the law output, then the model's input bounds clip it.
    disturbances : Disturbance or sequence of Disturbance
        Their channel values are added into the model's disturbance vector.
    reference : Reference, optional
        Default zeros of size ``law.nref``.
    stop : StopCondition or sequence of them
        Extra stop conditions (NaN/inf in the state always stops the run).
    rng : numpy.random.Generator, optional
        Required when a sensor or a disturbance is random (any without
        ``needs_rng = False``).
    record_every : int
        Record every ``record_every``-th law sample (the first one always).
    fast : bool, optional
        None (default): use the compiled loop of :mod:`rotorlab.sim.compiled` when every
        part has a compiled kernel (same trajectory to round-off) and either the loop is
        already compiled (this process or the disk cache) or the NumPy loop would take
        longer than compiling it (``COMPILE_WORTH_S``); else the NumPy loop
        (``SimResult.backend`` says which ran, ``backend_note`` why not compiled);
        False: always the NumPy loop; True: the compiled loop or an error saying why not.

    Returns
    -------
    SimResult
        Recorded signals, events and the outcome; it never raises for a diverging plant
        or a NaN law output.
    """
    bound = bind(
        model,
        law,
        x0=x0,
        t_final=t_final,
        dt_law=dt_law,
        integrator=integrator,
        u0=u0,
        sensors=sensors,
        actuators=actuators,
        disturbances=disturbances,
        reference=reference,
        stop=stop,
        rng=rng,
        record_every=record_every,
        fast=fast,
    )
    return run(bound, rng)


def run(bound: BoundLoop, rng: np.random.Generator | None = None) -> SimResult:
    """Run a bound loop on the backend chosen when it was bound.

    Parameters
    ----------
    bound : BoundLoop
        From :func:`~rotorlab.sim.bind`.
    rng : numpy.random.Generator, optional
        Required when a sensor or a disturbance is random.

    Returns
    -------
    SimResult
        From the compiled loop when ``bound.compiled`` is set, else from
        :func:`run_numpy` (the same trajectory to round-off).
    """
    if bound.compiled is not None:
        from rotorlab.sim import compiled

        return compiled.run_compiled(bound, rng)
    return run_numpy(bound, rng)


def run_numpy(bound: BoundLoop, rng: np.random.Generator | None = None) -> SimResult:
    """Run a bound loop in NumPy, in the order of the module docstring.

    Parameters
    ----------
    bound : BoundLoop
        From :func:`~rotorlab.sim.bind` (any loop; its compiled plan, if any, is unused).
    rng : numpy.random.Generator, optional
        Required when a sensor or a disturbance is random; every random draw comes from
        it, so equal seeds give equal results.

    Returns
    -------
    SimResult
        Recorded signals, events and the outcome; it never raises for a diverging plant
        or a NaN law output.
    """
    bound.require_rng(rng)
    loop = _NumpyLoop(bound, rng)
    with np.errstate(all="ignore"):
        for k in range(bound.n_steps + 1):
            if not loop.period(k):
                break
    return loop.result()


class _Endings:
    """Which runs are still going, how each one ended, and the events so far."""

    def __init__(self, bound: BoundLoop) -> None:
        N = bound.n_runs
        self.batch = bound.is_batch
        self.alive = np.ones(N, dtype=bool)
        self.outcomes: list[Outcome | None] = [None] * N
        self.lengths = [bound.n_records] * N
        self.events: list[Event] = []

    def end(self, i: int | None, status: str, reason: str, t: float, recorded: int) -> None:
        """Run ``i`` (None: the single run) ends at ``t`` after ``recorded`` samples."""
        j = 0 if i is None else i
        self.outcomes[j] = Outcome(status, reason, t)
        self.alive[j] = False
        self.lengths[j] = recorded
        self.events.append(Event(t, status, reason, i))

    def rows(self) -> list[int | None]:
        """The runs still going (``[None]`` for a single run)."""
        return [*np.flatnonzero(self.alive).tolist()] if self.batch else [None]


class _Recorder:
    """The recorded signals, NaN until written."""

    def __init__(self, bound: BoundLoop) -> None:
        names = bound.names
        shape = (bound.n_records, *bound.batch_shape)
        self.every = bound.record_every
        self.recs: dict[str, np.ndarray | None] = {
            "x": np.full((*shape, len(names.states)), np.nan),
            "y": np.full((*shape, len(names.measurements)), np.nan),
            "y_true": np.full((*shape, len(names.outputs)), np.nan),
            "u_cmd": np.full((*shape, len(names.inputs)), np.nan),
            "u": np.full((*shape, len(names.inputs)), np.nan),
            "r": np.full((*shape, len(names.references)), np.nan),
            "d": np.full((*shape, len(names.disturbances)), np.nan),
            "estimates": (
                np.full((*shape, len(names.estimate_names)), np.nan) if bound.has_estimate else None
            ),
        }

    def write(self, k: int, signals: dict[str, Any]) -> int:
        """Record sample ``k`` when it is one to record; the number of samples so far."""
        if k % self.every == 0:
            kr = k // self.every
            for name, value in signals.items():
                rec = self.recs[name]
                if rec is not None:
                    rec[kr] = value
        return k // self.every + 1


class _NumpyLoop:
    """One NumPy run of a bound loop: the parts' states, the plant state, the records."""

    def __init__(self, bound: BoundLoop, rng: np.random.Generator | None) -> None:
        b = bound
        self.b = b
        batch_shape = b.batch_shape
        self.x = b.x0.copy()
        self.u_prev = b.u0.copy()
        self.sstates = [s.init(rng, batch_shape) for s in (b.sensors or ())]
        self.dstates = [dd.init(rng, batch_shape) for dd in b.disturbances]
        self.astates = [a.init(self.u_prev) for a in b.actuators]
        self.rstate = b.reference.init()
        self.istate = b.integrator.init(b.dt)
        self.lstate = b.law.init()
        self.s_idx = [list(ix) for ix in b.sensor_index]
        self.d_idx = [list(ix) for ix in b.disturbance_index]
        self.held: list[np.ndarray | None] = [None] * len(self.s_idx)
        self.nd = len(b.names.disturbances)
        self.pass_d = self.nd > 0 and bool(b.disturbances)
        self.d_zero = np.zeros((*batch_shape, self.nd))
        self.d_model: np.ndarray | None = None
        self.sat_prev = np.zeros((*batch_shape, len(b.names.inputs)), dtype=bool)
        self.rec = _Recorder(b)
        self.ends = _Endings(b)

    def period(self, k: int) -> bool:
        """Steps 1-6 at ``t_k``, the checks, then step 7; False when the run is over."""
        b, x = self.b, self.x
        t = k * b.dt
        if self.pass_d:  # 1. disturbances
            self.d_model = self._disturbances(t, x)
        y_true = b.model.h(x, self.u_prev)  # 2. true outputs with the previous input
        y = self._measure(k, t, y_true)  # 3. sensors
        r, self.rstate, revents = b.reference.step(self.rstate, t, x)  # 4. reference
        if revents:  # the events of runs still going (an ended run's reference is moot)
            alive = self.ends.alive
            self.ends.events.extend(e for e in revents if e.run is None or alive[e.run])
        est = b.law.estimate_of(self.lstate) if b.has_estimate else None  # 5. law
        u_cmd, self.lstate = b.law.step(self.lstate, y, r)
        if np.shape(u_cmd)[-1:] != self.u_prev.shape[-1:]:
            raise DimensionError(
                f"the law returned a command of shape {np.shape(u_cmd)} at t = {t:g} s; the "
                f"model takes {self.u_prev.shape[-1]} inputs {b.names.inputs}: check the law's "
                "nout and its gains."
            )
        if b.is_batch and u_cmd.shape != self.u_prev.shape:  # a law state without batch axis
            u_cmd = np.broadcast_to(u_cmd, self.u_prev.shape)
        u_app = self._actuate(u_cmd, t)  # 6. actuators and input bounds
        signals = {"x": x, "y": y, "y_true": y_true, "u_cmd": u_cmd, "u": u_app, "r": r}
        signals["d"] = self.d_model if self.pass_d else self.d_zero
        signals["estimates"] = est
        nrec = self.rec.write(k, signals)
        self._check(t, u_cmd, est, nrec)
        if not self.ends.alive.any() or k == b.n_steps:
            return False
        self._integrate(k, u_app, nrec)  # 7. the plant over one law period
        return bool(self.ends.alive.any())

    def _disturbances(self, t: float, x: np.ndarray) -> np.ndarray:
        """Step 1: the sum of the disturbances' values in the model's channels."""
        d = np.zeros((*self.b.batch_shape, self.nd))
        for j, dist in enumerate(self.b.disturbances):
            vals, self.dstates[j] = dist.sample(self.dstates[j], t, x)
            d[..., self.d_idx[j]] += vals
        return d

    def _measure(self, k: int, t: float, y_true: np.ndarray) -> np.ndarray:
        """Step 3: the sensors at their own rates, held between their samples."""
        sensors = self.b.sensors
        if sensors is None:
            return y_true
        held = self.held
        out: list[np.ndarray] = []
        for j, s in enumerate(sensors):
            if k % self.b.sensor_ratio[j] == 0:
                held[j], self.sstates[j] = s.measure(self.sstates[j], t, y_true[..., self.s_idx[j]])
                out.append(held[j])  # type: ignore[arg-type]
            elif getattr(s, "hold", True):
                out.append(held[j])  # type: ignore[arg-type]
            else:  # a sensor with hold=False: not new at this step (sim.sensors, Freshness)
                out.append(np.full_like(held[j], np.nan))  # type: ignore[arg-type]
        return out[0] if len(out) == 1 else np.concatenate(out, axis=-1)

    def _actuate(self, u_cmd: np.ndarray, t: float) -> np.ndarray:
        """Step 6: the actuators in order, then the model's input bounds (with events)."""
        b = self.b
        u_app = u_cmd
        for j, a in enumerate(b.actuators):
            u_app, self.astates[j] = a.apply(self.astates[j], u_app, b.dt)
        if not b.clips:
            return u_app
        u_c = np.minimum(np.maximum(u_app, b.lower), b.upper)
        sat = u_c != u_app
        onset = sat & ~self.sat_prev
        if onset.any():
            self._saturation_events(onset, u_app, t)
        self.sat_prev = sat
        return u_c

    def _saturation_events(self, onset: np.ndarray, u: np.ndarray, t: float) -> None:
        b, alive = self.b, self.ends.alive
        for idx in np.argwhere(onset):
            run = int(idx[0]) if b.is_batch else None
            if run is not None and not alive[run]:
                continue
            j = int(idx[-1])
            event = saturation_event(
                float(u[tuple(idx)]), j, b.lower, b.upper, b.names.inputs, t, run
            )
            self.ends.events.append(event)

    def _check(self, t: float, u_cmd: np.ndarray, est: np.ndarray | None, nrec: int) -> None:
        """A NaN command, then the stop conditions in order, on sample ``k`` (those that
        judge the estimate get it in place of the command)."""
        x, ends = self.x, self.ends
        bad_u = ~np.isfinite(u_cmd).all(axis=-1)
        args = [est if getattr(c, "uses_estimate", False) else u_cmd for c in self.b.stops]
        stop_masks = [(c, c.check(t, x, a), a) for c, a in zip(self.b.stops, args, strict=True)]
        for row in ends.rows():
            if bad_u if row is None else bad_u[row]:
                ends.end(
                    row,
                    "diverged",
                    f"law produced a non-finite command (NaN or inf) at t = {t:g} s",
                    t,
                    nrec,
                )
                continue
            for c, mask, arg in stop_masks:
                if mask if row is None else mask[row]:
                    ends.end(row, c.status, c.reason(t, x, arg, row), t, nrec)
                    break

    def _integrate(self, k: int, u_app: np.ndarray, nrec: int) -> None:
        """Step 7: advance the runs still going; a failure ends them as "diverged"."""
        b, alive = self.b, self.ends.alive
        d_model = self.d_model
        if b.is_batch and not alive.all():
            ia = np.flatnonzero(alive)
            ua, da = u_app[ia], (d_model[ia] if self.pass_d else None)  # type: ignore[index]
            adv = b.integrator.advance(_rhs(b.model, ua, da), self.x[ia], b.dt, self.istate)
            self.x = self.x.copy()
            self.x[ia] = adv.x
        else:
            adv = b.integrator.advance(_rhs(b.model, u_app, d_model), self.x, b.dt, self.istate)
            self.x = adv.x
        self.istate = adv.state
        self.u_prev = u_app
        if adv.failure is not None:
            self._integration_failed((k + 1) * b.dt, u_app, adv.failure, nrec)

    def _integration_failed(self, t1: float, u_app: np.ndarray, failure: str, nrec: int) -> None:
        """End the runs the failed integration invalidated.

        A fixed-step integrator completed the period, so its finite rows are valid; an
        adaptive one stopped part-way, so every row of the batch ends.
        """
        b, x = self.b, self.x
        bad = b.nonfinite.check(t1, x, u_app)
        partial = not isinstance(b.integrator, (RK4, Euler))
        for row in self.ends.rows():
            if bad if row is None else bad[row]:
                why = b.nonfinite.reason(t1, x, u_app, row)
            elif not partial:
                continue
            else:
                why = f"the integrator failed: {failure} at t = {t1:g} s"
            self.ends.end(row, "diverged", why, t1, nrec)

    def result(self) -> SimResult:
        ends = self.ends
        return assemble_result(self.b, self.rec.recs, ends.outcomes, ends.lengths, ends.events)


def _rhs(model: Any, u: np.ndarray, d: np.ndarray | None) -> Any:
    f = model.f
    if d is None:
        return lambda z: f(z, u)
    return lambda z: f(z, u, d)
