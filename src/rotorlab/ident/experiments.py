"""Identification experiments run on a rig model in simulation, producing logs.

An :class:`Experiment` is an input sequence on a time grid and an initial state: a
cosine excitation as reference 002 used (sect. 2.3.1, :func:`cosine_experiment`), any
other signal of :mod:`rotorlab.ident.signals` (:func:`input_experiment`), or an
initial-condition ("drop") test with zero input (002 sect. 2.2, :func:`drop_test`).
:func:`run_experiment` plays it open loop on a model with the project's simulator
(:func:`rotorlab.sim.simulate`) and sensors (:class:`rotorlab.sim.Sensor`: noise,
quantization, bias drift, ...) and returns the :class:`~rotorlab.ident.ExperimentLog` a
rig would record: the applied inputs and the measured outputs.

:class:`InputPlayback` is the open-loop "law" that plays the samples: ``u_k`` at
``t_k``, held over the period (zero-order hold), ignoring the measurements.

:func:`encoders_002` are sensors like 002's pendulum encoders: quantized angles with a
slow drift (002 sect. 2.3.1 saw "some drift" that its high-pass filter removes).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import frozen
from rotorlab.errors import DimensionError, ParameterError
from rotorlab.ident.logs import ExperimentLog
from rotorlab.ident.signals import cosine, time_grid
from rotorlab.sim import RK4, Sensor, simulate

__all__ = [
    "Experiment",
    "InputPlayback",
    "cosine_experiment",
    "drop_test",
    "encoders_002",
    "input_experiment",
    "measure_log",
    "run_experiment",
    "simulate_experiment",
]


@dataclasses.dataclass(frozen=True, eq=False)
class InputPlayback:
    """Open-loop law playing recorded inputs: ``u_k = samples[k]`` (the last one after).

    Follows the controller protocol (``init() -> k``, ``step(k, y, r) -> (u_k, k + 1)``)
    so :func:`rotorlab.sim.simulate` can run it; ``y`` (``nin`` values) and ``r`` (none)
    are ignored.
    """

    samples: np.ndarray
    nin: int
    nref: int = 0

    def __post_init__(self) -> None:
        s = np.array(self.samples, dtype=float)
        if s.ndim == 1:
            s = s[:, None]
        if s.ndim != 2 or s.shape[0] < 1:
            raise DimensionError(f"InputPlayback samples must be (K, m), got {s.shape}.")
        if not np.all(np.isfinite(s)):
            raise ParameterError("InputPlayback samples must be finite.")
        object.__setattr__(self, "samples", frozen(s))

    @property
    def nout(self) -> int:
        return int(self.samples.shape[1])

    def init(self) -> int:
        return 0

    def step(self, state: int, y: Any, r: Any) -> tuple[np.ndarray, int]:
        k = min(int(state), self.samples.shape[0] - 1)
        return self.samples[k].copy(), int(state) + 1


@dataclasses.dataclass(frozen=True, eq=False)
class Experiment:
    """An open-loop experiment: input samples on ``t_k = k dt`` and an initial state.

    Parameters
    ----------
    name : str
        Used as the log's name (``"cos7"``, ``"drop"``).
    dt : float
        Sample period in s (002: h = 0.01 s).
    u : (K + 1, m) array_like
        Input samples at ``t_k = k dt``, k = 0..K (``t_final = K dt``).
    x0 : (n,) array_like
        Initial state of the rig (002's experiments start at rest, its drop test with
        the second arm at about 0.5 rad).
    description : str
        What the excitation is (written into the log's metadata).
    """

    name: str
    dt: float
    u: np.ndarray
    x0: np.ndarray
    description: str = ""

    def __post_init__(self) -> None:
        u = np.array(self.u, dtype=float)
        if u.ndim == 1:
            u = u[:, None]
        if u.ndim != 2 or u.shape[0] < 2:
            raise DimensionError(f"Experiment {self.name!r}: u must be (K + 1, m), got {u.shape}.")
        time_grid((u.shape[0] - 1) * self.dt, self.dt)
        object.__setattr__(self, "u", frozen(u))
        object.__setattr__(self, "x0", frozen(np.array(self.x0, dtype=float).reshape(-1)))

    @property
    def t(self) -> np.ndarray:
        return np.arange(self.u.shape[0]) * self.dt

    @property
    def t_final(self) -> float:
        return (self.u.shape[0] - 1) * self.dt


def _rest(model: Any, x0: ArrayLike | None) -> np.ndarray:
    n = len(model.states)
    x = np.zeros(n) if x0 is None else np.array(x0, dtype=float).reshape(-1)
    if x.size != n:
        raise DimensionError(
            f"x0 must have one entry per state of {type(model).__name__} {list(model.states)}, "
            f"got {x.size}."
        )
    return x


def input_experiment(
    model: Any,
    u: ArrayLike,
    *,
    dt: float,
    name: str,
    x0: ArrayLike | None = None,
    description: str = "",
) -> Experiment:
    """An experiment playing the samples ``u`` ((K + 1,) or (K + 1, m)) from ``x0`` (rest)."""
    ua = np.array(u, dtype=float)
    if ua.ndim == 1:
        ua = ua[:, None]
    if ua.ndim != 2 or ua.shape[1] != len(model.inputs):
        raise DimensionError(
            f"u must have one column per input of {type(model).__name__} {list(model.inputs)}, "
            f"got shape {ua.shape}."
        )
    return Experiment(name, dt, ua, _rest(model, x0), description)


def cosine_experiment(
    model: Any,
    frequency: float,
    *,
    amplitude: float,
    t_final: float = 10.0,
    dt: float = 0.01,
    input_name: str | None = None,
    x0: ArrayLike | None = None,
) -> Experiment:
    """002's excitation: ``amplitude cos(frequency t)`` on one input, from rest.

    ``frequency`` in rad/s; ``input_name`` defaults to the model's only input. The other
    inputs are zero. Named ``"cos<frequency>"``.
    """
    t = time_grid(t_final, dt)
    names = tuple(model.inputs)
    if input_name is None:
        if len(names) != 1:
            raise ParameterError(
                f"{type(model).__name__} has inputs {list(names)}; say which one the cosine "
                "drives (input_name=...)."
            )
        input_name = names[0]
    if input_name not in names:
        raise ParameterError(
            f"{type(model).__name__} has no input {input_name!r}; it has {list(names)}."
        )
    u = np.zeros((t.size, len(names)))
    u[:, names.index(input_name)] = cosine(t, frequency=frequency, amplitude=amplitude)
    return Experiment(
        f"cos{frequency:g}",
        dt,
        u,
        _rest(model, x0),
        f"cosine {frequency:g} rad/s, amplitude {amplitude:g} on {input_name}",
    )


def drop_test(
    model: Any, x0: ArrayLike, *, t_final: float = 5.0, dt: float = 0.01, name: str = "drop"
) -> Experiment:
    """An initial-condition response with zero input (002 sect. 2.2: beta from ~0.5 rad)."""
    t = time_grid(t_final, dt)
    x = _rest(model, x0)
    desc = "initial-condition (drop) test from " + ", ".join(
        f"{s} = {v:g}" for s, v in zip(model.states, x, strict=True) if v != 0
    )
    return Experiment(name, dt, np.zeros((t.size, len(model.inputs))), x, desc)


def encoders_002(
    *,
    resolution: float = 2.0 * math.pi / 4096,
    noise_std: float = 1e-3,
    drift: float = 1e-5,
    outputs: Sequence[str] = ("alpha", "beta"),
) -> Sensor:
    """Angle sensors like 002's pendulum encoders (an assumption: 002 gives no data sheet).

    ``resolution`` [rad] quantization (default a 12-bit encoder, 2 pi / 4096), white
    noise of standard deviation ``noise_std`` [rad], and a random-walk drift of
    ``drift`` [rad²/s] (the drift 002's high-pass filter removes, sect. 2.3.2).
    """
    return Sensor(
        outputs=tuple(outputs),
        noise_variance=noise_std**2,
        bias_random_walk=drift if drift > 0 else None,
        quantization=resolution,
    )


def run_experiment(
    model: Any,
    experiment: Experiment,
    *,
    sensors: Sensor | Sequence[Sensor] | None = None,
    rng: np.random.Generator | None = None,
    integrator: Any = None,
    units: Mapping[str, str] | None = None,
    disturbances: Any = (),
) -> ExperimentLog:
    """Run ``experiment`` open loop on ``model`` and return the log a rig would record.

    The simulator is :func:`rotorlab.sim.simulate` (default integrator
    ``RK4(dt = experiment.dt / 10)``) with ``sensors`` (None: exact outputs; random
    sensors need ``rng``) and ``disturbances`` on the model's disturbance channels (not
    logged: what the rig does not measure, e.g. a random torque as a
    :class:`rotorlab.sim.StepDisturbance` table). The log's outputs are the measurements
    (named like the model's outputs, or as the simulator tags them), its inputs the
    applied inputs.
    """
    x0 = _rest(model, experiment.x0)
    if experiment.u.shape[1] != len(model.inputs):
        raise DimensionError(
            f"experiment {experiment.name!r} has {experiment.u.shape[1]} input columns; "
            f"{type(model).__name__} has inputs {list(model.inputs)}."
        )
    sens = () if sensors is None else (sensors,) if isinstance(sensors, Sensor) else tuple(sensors)
    nin = sum(len(s.outputs) for s in sens) if sens else len(model.outputs)
    law = InputPlayback(experiment.u, nin=nin)
    res = simulate(
        model,
        law,
        x0=x0,
        t_final=experiment.t_final,
        dt_law=experiment.dt,
        integrator=integrator if integrator is not None else RK4(dt=experiment.dt / 10),
        u0=experiment.u[0],
        sensors=list(sens) if sens else None,
        disturbances=disturbances,
        rng=rng,
        fast=False,
    )
    if not res.outcome.ok:
        raise ParameterError(
            f"experiment {experiment.name!r} did not complete: {res.outcome.reason}; lower "
            "the excitation amplitude."
        )
    all_units = {**dict(getattr(model, "units", {}) or {}), **dict(units or {})}
    return ExperimentLog(
        t=res.t,
        u=res.u,
        y=res.y,
        inputs=tuple(res.inputs),
        outputs=tuple(res.measurements),
        units={n: all_units.get(n, "?") for n in (*res.inputs, *res.measurements)},
        name=experiment.name,
        meta={"excitation": experiment.description, "rig": type(model).__name__},
    )


def simulate_experiment(
    model: Any,
    experiment: Experiment,
    *,
    substeps: int = 4,
    units: Mapping[str, str] | None = None,
) -> ExperimentLog:
    """The noise-free log of ``experiment`` by the compiled fixed-step simulation.

    :func:`rotorlab.ident.simulate_outputs` (RK4 with ``substeps`` equal steps per
    sample, input held): the same arithmetic as :func:`run_experiment` with
    ``integrator=RK4(experiment.dt / substeps)`` and no sensors, to round-off, in a
    compiled loop (about 20x faster for the pendulum). Measure it with
    :func:`measure_log` (the same draws as sensors in the loop, for an open-loop
    experiment).
    """
    from rotorlab.ident.simulation import simulate_outputs

    x0 = _rest(model, experiment.x0)
    if experiment.u.shape[1] != len(model.inputs):
        raise DimensionError(
            f"experiment {experiment.name!r} has {experiment.u.shape[1]} input columns; "
            f"{type(model).__name__} has inputs {list(model.inputs)}."
        )
    y = simulate_outputs(model, model.params, experiment.u, x0, experiment.dt, substeps=substeps)
    if not np.all(np.isfinite(y)):
        raise ParameterError(
            f"experiment {experiment.name!r} diverged; lower the excitation amplitude."
        )
    all_units = {**dict(getattr(model, "units", {}) or {}), **dict(units or {})}
    names = (*model.inputs, *model.outputs)
    return ExperimentLog(
        t=experiment.t,
        u=experiment.u,
        y=y,
        inputs=tuple(model.inputs),
        outputs=tuple(model.outputs),
        units={n: all_units.get(n, "?") for n in names},
        name=experiment.name,
        meta={"excitation": experiment.description, "rig": type(model).__name__},
    )


def measure_log(
    log: ExperimentLog, sensor: Sensor, rng: np.random.Generator | None = None
) -> ExperimentLog:
    """``log`` (exact outputs) as ``sensor`` would measure it, sample by sample.

    The sensor (:class:`rotorlab.sim.Sensor`, ``dt=None``: every sample) measures the
    outputs it names; the others are kept. For an open-loop experiment this equals
    running the experiment with the sensor in the loop (the input does not depend on
    the measurements), at the cost of one simulation for many noise draws.
    """
    if sensor.dt is not None:
        raise ParameterError("measure_log needs a Sensor sampling every sample (dt=None).")
    missing = [o for o in sensor.outputs if o not in log.outputs]
    if missing:
        raise ParameterError(f"log {log.name!r} has no output(s) {missing} for the sensor.")
    cols = [log.outputs.index(o) for o in sensor.outputs]
    state = sensor.init(rng)
    y = log.y.copy()
    for k, tk in enumerate(log.t):
        y[k, cols], state = sensor.measure(state, float(tk), log.y[k, cols])
    return log.replace(y=y, meta={**log.meta, "sensor": repr(sensor)})
