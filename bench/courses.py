"""The default flight on many generated courses (issue 21): success, loss causes, time ratios.

Courses: :func:`rotorlab.planning.varied_course` (seeds 0..N-1): 7 checkpoints anywhere in
the default flight volume, 0.1 m clear of its walls, floor and ceiling, with steep climbs
and descents, sharp reversals, wall-hugging, short (0.3-1 m) and long (3-6 m) segments;
start at 1 m height. Each is flown once with the default flight of ``rotorlab run
quad-course`` (planned reference, LQG, unknown 0.1 kg payload, seed 0), with the
scenario's loss-of-control guard on.

Per course: checkpoints reached, finished, course time / time-optimal reference, maximum
tilt (over the whole run), lowest altitude, the loss (kind, time) of a run that failed.
Summary: success rate; median, 90th percentile and maximum time ratio of the finished
runs; the default course's ratio from the same code; every failure listed with its cause.

Writes bench/results/courses.json. Run alone: ``.venv/bin/python bench/courses.py
[--n 1000] [--workers 2]`` (about 2-4 s per course per core).
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from _common import machine

OUT = Path(__file__).resolve().parent / "results" / "courses.json"
PARTIAL = OUT.with_suffix(".partial.jsonl")  # the courses flown so far (not committed)


def fly(seed: int | None) -> dict:
    """One course (None: the default course): the numbers of the module docstring."""
    from rotorlab.planning import varied_course
    from rotorlab.scenarios.quad_course import course_report, load_config, run_course

    config = load_config()
    if seed is not None:
        config = config.with_course(varied_course(np.random.default_rng(seed)))
    t0 = time.perf_counter()
    run = run_course(config, fast=True)
    wall = time.perf_counter() - t0
    rep = course_report(
        run, controller="lqg", estimator="kalman", reference="planned", payload_kg=0.1, seed=0
    )
    x = np.asarray(run.result.x)
    ok = np.isfinite(x).all(axis=1)
    tilt = np.degrees(np.arccos(np.clip(np.cos(x[ok, 6]) * np.cos(x[ok, 7]), -1.0, 1.0)))
    loss = rep["loss"]
    return {
        "seed": seed,
        "reached": rep["checkpoints_reached"],
        "finished": rep["total_time_s"] is not None,
        "time_ratio": rep["time_ratio"],
        "max_tilt_deg": float(tilt.max()),
        "min_z_m": float(x[ok, 2].min()),
        "plan_holds": rep["plan_holds"],
        "loss": None if loss is None else {"kind": loss["kind"], "t_s": loss["t_s"]},
        "outcome": rep["outcome"],
        "wall_s": wall,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000, help="number of generated courses")
    ap.add_argument("--workers", type=int, default=2, help="processes")
    args = ap.parse_args()
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        default = pool.submit(fly, None)
        runs = []
        with PARTIAL.open("w") as log:  # one line per course as it lands (a long run)
            for r in pool.map(fly, range(args.n), chunksize=4):
                runs.append(r)
                log.write(json.dumps(r) + "\n")
                log.flush()
        default_run = default.result()
    elapsed = time.perf_counter() - t0
    done = [r for r in runs if r["finished"]]
    ratios = np.array([r["time_ratio"] for r in done])
    failures = [r for r in runs if not r["finished"]]
    metrics = {
        "courses": len(runs),
        "success_rate": len(done) / len(runs),
        "failures": len(failures),
        "time_ratio_median": float(np.median(ratios)),
        "time_ratio_p90": float(np.percentile(ratios, 90)),
        "time_ratio_max": float(ratios.max()),
        "default_course_time_ratio": default_run["time_ratio"],
        "max_tilt_deg_any_run": max(r["max_tilt_deg"] for r in runs),
        "max_tilt_deg_p99_finished": float(np.percentile([r["max_tilt_deg"] for r in done], 99)),
        "min_z_m_any_run": min(r["min_z_m"] for r in runs),
        "median_wall_s_per_course": float(np.median([r["wall_s"] for r in runs])),
    }
    result = {
        "area": "courses",
        "machine": machine(f"{args.workers} workers, {elapsed:.0f} s in all"),
        "rows": [],
        "metrics": metrics,
        "failures": [
            {k: r[k] for k in ("seed", "reached", "loss", "outcome", "max_tilt_deg", "min_z_m")}
            for r in failures
        ],
        "default_course": default_run,
        "runs": [
            {k: r[k] for k in ("seed", "reached", "time_ratio", "max_tilt_deg", "wall_s")}
            for r in runs
        ],
    }
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(json.dumps(result, indent=2) + "\n")
    for k, v in metrics.items():
        print(f"{k}: {v:.4g}" if isinstance(v, float) else f"{k}: {v}")
    for f in result["failures"]:
        print("failed:", f)


if __name__ == "__main__":
    main()
