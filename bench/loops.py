"""Closed-loop speed of every scenario's loop: the compiled loop against the NumPy loop.

For each scenario of ``rotorlab list`` that has a campaign (its ``campaign()`` plan
builds the loop a Monte Carlo run flies: model, law, sensors, actuators, reference,
stops), measured in the same run:

- which loop runs it (``compiled``, or ``numpy`` with the first part without a kernel);
- one run: simulated seconds per wall second, compiled and NumPy (``fast=False``);
- a batch of ``BATCH`` runs (``simulate_batch``, the runs a campaign chunk simulates, one
  core): plant RK4 steps per second, compiled, beside the NumPy loop's on a smaller
  batch (``NUMPY_BATCH`` runs: it is that slow), and ``first_call_s``: compiling the
  loop (a fresh loop cache; the kernels it calls are already cached).

The peer of the reference quadrotor loop against python-control is bench/sim.py.
Rows are µs per simulated second of one run (median of repeats). Writes
bench/results/loops.json. Run alone: ``.venv/bin/python bench/loops.py``.

Goals (issue 13): every scenario without MPC >= 1,000 simulated s per wall s single run;
MPC scenarios >= 300; batches >= 5 M plant RK4 steps per s per core for the quadrotor.
"""

from __future__ import annotations

import json
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# a fresh loop cache: the first call of each scenario measures compiling its loop (the
# kernels it calls are cached beside rotorlab's sources, as after any earlier run)
os.environ.setdefault("ROTORLAB_CACHE_DIR", tempfile.mkdtemp(prefix="rotorlab-bench-"))

import numpy as np

from _common import machine
from rotorlab.campaign import simulate_batch
from rotorlab.errors import InvalidOptionError
from rotorlab.scenarios.registry import (
    CapabilityError,
    campaign_plan,
    get_scenario,
    scenario_names,
)
from rotorlab.sim import bind
from rotorlab.sim.integrators import substeps

OUT = Path(__file__).resolve().parent / "results" / "loops.json"
BATCH = 1000
NUMPY_BATCH = 20


def _batch(sc: Any, plan: Any, n: int, fast: bool | None, t_final: float) -> float:
    """Wall seconds per simulated second of a batch of ``n`` runs (simulated: each run
    until it ends, e.g. the course finished)."""
    t0 = time.perf_counter()
    b = simulate_batch(
        sc.model,
        sc.law,
        n_runs=n,
        sample=plan.distribution,
        root_seed=1,
        t_final=t_final,
        dt_law=sc.dt_law,
        integrator=sc.integrator,
        sensors=sc.sensors,
        actuators=sc.actuators,
        reference=sc.reference,
        stop=sc.stop,
        record_every=max(1, sc.record_every),
        fast=fast,
    )
    wall = time.perf_counter() - t0
    simulated = sum(o.t for o in b.result.outcomes) or t_final * n
    return wall / simulated


def _rk4_steps(sc: Any, t_final: float) -> float:
    integ = sc.integrator
    h_steps = substeps(sc.dt_law, integ.dt) if integ is not None else 10
    return (t_final / sc.dt_law) * h_steps


def measure(name: str) -> dict[str, Any] | None:
    try:
        plan = campaign_plan(get_scenario(name))
    except CapabilityError:
        return None
    sc = plan.scenario_fn()
    spec = plan.distribution(np.random.default_rng(0), 0)
    x0 = np.asarray(spec.x0, dtype=float)
    kw = {
        "t_final": sc.t_final,
        "dt_law": sc.dt_law,
        "integrator": sc.integrator,
        "sensors": sc.sensors,
        "actuators": sc.actuators,
        "reference": sc.reference,
        "stop": sc.stop,
    }
    try:
        bind(sc.model, sc.law, x0=x0, u0=spec.u0, rng=np.random.default_rng(0), fast=True, **kw)
        backend, note, fast = "compiled", "", True
    except InvalidOptionError as e:
        backend, note, fast = "numpy", str(e), False
    t_short = min(sc.t_final, 2.0)
    t0 = time.perf_counter()
    _batch(sc, plan, 2, fast, sc.dt_law * 2)  # first call: compile the loop (kernels cached)
    first = time.perf_counter() - t0
    row: dict[str, Any] = {"backend": backend, "note": note, "first_call_s": first}
    fast_t = [_batch(sc, plan, 1, fast, sc.t_final) for _ in range(3)]
    slow_t = [_batch(sc, plan, 1, False, t_short) for _ in range(2)]
    row["single_sim_s_per_s"] = 1.0 / statistics.median(fast_t)
    row["numpy_single_sim_s_per_s"] = 1.0 / statistics.median(slow_t)
    tb = min(sc.t_final, 2.0)
    per = _batch(sc, plan, BATCH, True, tb) if backend == "compiled" else float("nan")
    row["batch_rk4_steps_per_s"] = _rk4_steps(sc, 1.0) / per
    pn = _batch(sc, plan, NUMPY_BATCH, False, min(tb, 0.5))
    row["numpy_batch_rk4_steps_per_s"] = _rk4_steps(sc, 1.0) / pn
    return row


def main() -> None:
    rows, metrics, per = [], {}, {}
    for name in scenario_names():
        r = measure(name)
        if r is None:
            continue
        per[name] = r
        for key, value in r.items():
            if isinstance(value, float):
                metrics[f"{name} {key}"] = value
        us = 1e6 / r["single_sim_s_per_s"]
        peer = 1e6 / r["numpy_single_sim_s_per_s"]
        rows.append(
            {
                "name": f"{name} one run ({r['backend']}), per simulated s",
                "rotorlab_us": us,
                "peer": "NumPy loop",
                "peer_us": peer,
                "ratio": us / peer,
            }
        )
        print(name, json.dumps({k: v for k, v in r.items()}, default=str))
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(
        json.dumps(
            {
                "area": "loops",
                "machine": machine(),
                "rows": rows,
                "metrics": metrics,
                "scenarios": per,
            },
            indent=2,
        )
        + "\n"
    )


if __name__ == "__main__":
    main()
