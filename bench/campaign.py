"""Batch and campaign throughput on issue 4's reference loop.

The loop: the nonlinear 6-DOF quadrotor (003 parameters, ``Quadrotor6DOF.preset("003")``)
under a 12-state discrete LQR (``Q = I``, ``R = I``, ZOH at 100 Hz) about hover, RK4 at
1 kHz (10 substeps per law period), 10 s of flight, every law sample recorded; run ``k``
starts from hover offset by its own random position (±0.5 m) and attitude (±0.1 rad) and
carries a random payload (mass ±20 %, through the ``m_payload`` disturbance channel).
``simulate_batch`` runs the 1,000 runs in one compiled call (``rotorlab.sim.compiled``).

Rows (times in µs per plant RK4 step, i.e. per run and 1 ms substep; medians of
``REPEATS`` measurements, each after a warm-up that loads numba's cache):

1. ``simulate_batch`` of 1,000 runs on one core, beside the peer: the same runs one at a
   time through ``simulate_run`` (compiled single runs).
2. The same batch through the NumPy loop (``fast=False``, 100 runs), beside row 1.
3. ``run_chunk`` of all 1,000 runs in this process: the campaign's work (sub-batches of
   ``SUB_BATCH`` runs, metrics only, no recorded arrays kept) on one core, without Dask.
4. A 1,000-run :class:`~rotorlab.campaign.Campaign` on an already started and warmed
   2-worker ``LocalCluster`` (processes, one thread each; metrics and the SQLite writes
   included), beside row 1: ``ratio`` is campaign / batch time and
   ``campaign_speedup_2_workers`` its inverse (the headline, wall clock, as issue 4
   defines it); ``campaign_speedup_2_workers_vs_one_core_run_chunk`` is the speed-up
   over row 3 (the same work on one core: the parallel part alone).

The 2 cores are shared with other processes: every measurement records the load average
(``os.getloadavg``) beside it, and CPU seconds (``process_time`` of this process and of
each worker) are recorded too. ``campaign_speedup_2_workers_cpu_based`` is the batch's CPU
seconds over the busiest worker's CPU seconds in the campaign: the speed-up if each
worker had a core to itself (Dask's scheduling latency not included).

Goals (issue 4): ``batch_rk4_steps_per_s`` >= 5e6 on one core; campaign speed-up >= 1.4.
Writes bench/results/campaign.json. Run alone: ``.venv/bin/python bench/campaign.py``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core per process (workers inherit)
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json
import platform
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import numpy as np

from rotorlab.campaign import (
    Campaign,
    RunSpec,
    Scenario,
    run_chunk,
    simulate_batch,
    simulate_run,
)
from rotorlab.design import lqr
from rotorlab.laws import StateFeedback
from rotorlab.metrics import iae
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF
from rotorlab.sim import RK4, FullStateOutput

N_RUNS = 1000
T_FINAL = 10.0
DT_LAW = 0.01
DT_RK4 = 0.001
STEPS_PER_RUN = round(T_FINAL / DT_RK4)
N_PEER = 20  # compiled single runs timed for the peer (each ~2 ms)
N_NUMPY = 100  # runs of the NumPy-loop row (~1 s)
REPEATS = 5
OUT = Path(__file__).resolve().parent / "results" / "campaign.json"


def loop() -> tuple[FullStateOutput, StateFeedback, np.ndarray, np.ndarray]:
    model = Quadrotor6DOF.preset("003")
    x_eq, u_eq = model.hover_state(), model.hover_input()
    sysd = linearize(model, operating_point(model, x_eq, u_eq)).discretize(DT_LAW, method="zoh")
    law = StateFeedback(lqr(sysd, np.eye(12), np.eye(4)).K, x_eq=x_eq, u_eq=u_eq)
    return FullStateOutput(model), law, x_eq, u_eq


PLANT, LAW, X_EQ, U_EQ = loop()
MASS = PLANT.params.m


def sample(rng: np.random.Generator, k: int) -> RunSpec:
    x0 = X_EQ.copy()
    x0[0:3] = rng.uniform(-0.5, 0.5, 3)
    x0[6:9] = rng.uniform(-0.1, 0.1, 3)
    dm = rng.uniform(-0.2, 0.2) * MASS
    return RunSpec(x0=x0, u0=U_EQ, d_const={"m_payload": dm}, info={"dm": dm})


def metrics(res: object) -> dict[str, float]:
    return {"iae_z": iae(res, output="z"), "iae_x": iae(res, output="x")}


def scenario() -> Scenario:
    return Scenario(
        model=PLANT,
        law=LAW,
        t_final=T_FINAL,
        dt_law=DT_LAW,
        integrator=RK4(dt=DT_RK4),
        metrics=metrics,
    )


def machine() -> str:
    return (
        f"{platform.machine()} {platform.system()}, {os.cpu_count()} cpus, Python "
        f"{platform.python_version()}, NumPy {np.__version__}, numba {numba.__version__}, "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}, load average "
        f"{os.getloadavg()[0]:.2f} at the start (other processes share the cores)"
    )


def load() -> float:
    return round(os.getloadavg()[0], 2)


def timed(fn: Callable[[], Any]) -> dict[str, float]:
    """Wall and CPU seconds of one call of ``fn`` and the load average before it."""
    before = load()
    t0, c0 = time.perf_counter(), time.process_time()
    fn()
    return {"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0, "load": before}


def median(rows: list[dict[str, float]], key: str) -> float:
    return float(np.median([r[key] for r in rows]))


def batch(n: int, **kw: Any) -> None:
    b = simulate_batch(PLANT, LAW, n_runs=n, sample=sample, root_seed=0, **OPTS, **kw)
    if b.result.outcome.status != "completed":
        raise RuntimeError(f"benchmark batch did not complete: {b.result.outcome.reason}")


OPTS: dict[str, Any] = {"t_final": T_FINAL, "dt_law": DT_LAW, "integrator": RK4(dt=DT_RK4)}


def worker_cpu() -> float:
    return time.process_time()


def warm() -> None:
    """Load the compiled loop (compiled in the main process, so from the disk cache)."""
    batch(2, fast=True)


def main() -> None:
    from dask.distributed import Client, LocalCluster

    where = machine()
    warm()  # compile the loop (or load it from the disk cache) once
    # peer: compiled single runs, one at a time
    simulate_run(PLANT, LAW, k=0, sample=sample, root_seed=0, **OPTS)
    peer = [
        timed(
            lambda: [
                simulate_run(PLANT, LAW, k=k, sample=sample, root_seed=0, **OPTS)
                for k in range(N_PEER)
            ]
        )
        for _ in range(REPEATS)
    ]
    peer_us = median(peer, "wall_s") / (N_PEER * STEPS_PER_RUN) * 1e6
    # one-core batch of 1,000 runs (compiled), and 100 runs through the NumPy loop
    batch(10)
    runs = [timed(lambda: batch(N_RUNS)) for _ in range(REPEATS)]
    t_batch, c_batch = median(runs, "wall_s"), median(runs, "cpu_s")
    numpy_runs = [timed(lambda: batch(N_NUMPY, fast=False))]
    numpy_us = numpy_runs[0]["wall_s"] / (N_NUMPY * STEPS_PER_RUN) * 1e6
    batch_us = t_batch / (N_RUNS * STEPS_PER_RUN) * 1e6
    # the campaign's work (run_chunk: sub-batches, metrics only) on one core, no Dask
    chunk1 = [
        timed(lambda: run_chunk(scenario, sample, N_RUNS, 0, list(range(N_RUNS))))
        for _ in range(REPEATS)
    ]
    t_chunk1 = median(chunk1, "wall_s")
    chunk1_us = t_chunk1 / (N_RUNS * STEPS_PER_RUN) * 1e6
    # campaign of 1,000 runs on a 2-worker LocalCluster started and warmed beforehand
    t0 = time.perf_counter()
    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    )
    t_start = time.perf_counter() - t0
    client = Client(cluster)
    camps = []
    try:
        client.run(warm)
        with tempfile.TemporaryDirectory() as tmp:
            for rep in range(REPEATS):
                camp = Campaign(
                    scenario,
                    sample,
                    N_RUNS,
                    Path(tmp) / f"bench{rep}.sqlite",
                    root_seed=0,
                    scheduler=cluster.scheduler_address,
                )
                w0 = client.run(worker_cpu)
                m = timed(camp.run)
                w1 = client.run(worker_cpu)
                per_worker = [w1[w] - w0[w] for w in w0]
                m["worker_cpu_s"] = sum(per_worker)
                m["busiest_worker_cpu_s"] = max(per_worker)
                camps.append(m)
                if len(camp.missing()) != 0:
                    raise RuntimeError("benchmark campaign incomplete")
    finally:
        client.close()
        cluster.close()
    t_camp = median(camps, "wall_s")
    camp_us = t_camp / (N_RUNS * STEPS_PER_RUN) * 1e6
    rows = [
        {
            "name": f"simulate_batch {N_RUNS} runs x {T_FINAL:g} s, quadrotor LQR, compiled, "
            "per RK4 step",
            "rotorlab_us": batch_us,
            "peer": f"simulate_run, compiled single runs one at a time ({N_PEER} runs)",
            "peer_us": peer_us,
            "ratio": batch_us / peer_us,
        },
        {
            "name": f"simulate_batch {N_NUMPY} runs, NumPy loop (fast=False), per RK4 step",
            "rotorlab_us": numpy_us,
            "peer": "simulate_batch compiled (row 1)",
            "peer_us": batch_us,
            "ratio": numpy_us / batch_us,
        },
        {
            "name": f"run_chunk of all {N_RUNS} runs on one core (the campaign's work, "
            "sub-batches, metrics only), per RK4 step",
            "rotorlab_us": chunk1_us,
            "peer": "simulate_batch on one core (row 1)",
            "peer_us": batch_us,
            "ratio": chunk1_us / batch_us,
        },
        {
            "name": f"Campaign {N_RUNS} runs on a 2-worker LocalCluster, per RK4 step",
            "rotorlab_us": camp_us,
            "peer": "simulate_batch on one core (row 1)",
            "peer_us": batch_us,
            "ratio": camp_us / batch_us,
        },
    ]
    busiest = median(camps, "busiest_worker_cpu_s")
    result = {
        "area": "campaign",
        "machine": where,
        "rows": rows,
        "metrics": {
            "batch_rk4_steps_per_s": N_RUNS * STEPS_PER_RUN / t_batch,
            "campaign_speedup_2_workers": t_batch / t_camp,
            "campaign_speedup_2_workers_cpu_based": c_batch / busiest,
            "campaign_speedup_2_workers_vs_one_core_run_chunk": t_chunk1 / t_camp,
            "one_core_run_chunk_rk4_steps_per_s": N_RUNS * STEPS_PER_RUN / t_chunk1,
            "campaign_wall_s": t_camp,
            "batch_wall_s": t_batch,
            "batch_cpu_s": c_batch,
            "batch_rk4_steps_per_cpu_s": N_RUNS * STEPS_PER_RUN / c_batch,
            "numpy_batch_rk4_steps_per_s": N_NUMPY * STEPS_PER_RUN / numpy_runs[0]["wall_s"],
            "campaign_worker_cpu_s": median(camps, "worker_cpu_s"),
            "campaign_busiest_worker_cpu_s": busiest,
            "campaign_client_cpu_s": median(camps, "cpu_s"),
            "local_cluster_startup_s": t_start,
        },
        "measurements": {
            "peer": peer,
            "batch": runs,
            "numpy_batch": numpy_runs,
            "one_core_run_chunk": chunk1,
            "campaign": camps,
        },
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(result, indent=2) + "\n")
    for row in rows:
        print(f"{row['name']}: {row['rotorlab_us']:.4f} µs vs {row['peer']} {row['peer_us']:.4f}")
    print(json.dumps(result["metrics"], indent=2))


if __name__ == "__main__":
    main()
