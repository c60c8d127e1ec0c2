"""quad-course benchmark: end-to-end wall time of the command, course vs reference times.

Rows (the bench table format, times in µs):

- wall time of ``rotorlab run quad-course --no-plots`` as a fresh process (median of 5),
  against the goal of 3 s (issue 5);
- for each (reference, controller, payload) flown: the course time against the
  time-optimal point-mass reference time (full thrust, true mass), measured in the same run;
- in ``metrics``: planned lqg with 0.1 kg and planned lqr without payload on 24 random
  courses each (finished, median ratio).

``metrics`` holds the goals of issue 5 (ratio <= 1.6 for planned lqg with 0.1 kg,
<= 1.4 for planned lqr without payload) and the comparison with 004's 2.0-4.6 s per
checkpoint. Writes bench/results/scenario.json. Run alone: ``.venv/bin/python
bench/scenario.py``.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from _common import machine
from rotorlab.scenarios.quad_course import (
    course_report,
    design_course_controllers,
    load_config,
    resolve_estimator,
    run_course,
)

WHERE = machine(f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")
OUT = Path(__file__).resolve().parent / "results" / "scenario.json"
ROTORLAB = Path(sys.executable).with_name("rotorlab")
CASES = [
    ("planned", "lqg", 0.1),
    ("planned", "lqi", 0.1),
    ("planned", "lqr", 0.0),
    ("steps", "lqg", 0.1),
    ("steps", "lqi", 0.1),
    ("steps", "lqr", 0.0),
]


def wall_time(repeats: int = 5) -> list[float]:
    cmd = [str(ROTORLAB), "run", "quad-course", "--no-plots"]
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return times


def fly_random_courses(
    config, design, controller: str, payload: float, n: int = 24, seed: int = 2026
) -> dict:
    """The planned reference on n random valid courses (the test's generator and seed)."""
    from rotorlab.scenarios import random_course

    rng = np.random.default_rng(seed)
    ratios, finished = [], 0
    for _ in range(n):
        course = random_course(rng, time_limit=20.0)
        run = run_course(
            config.with_course(course),
            controller=controller,
            reference="planned",
            payload_kg=payload,
            design=design,
        )
        rep = course_report(
            run,
            controller=controller,
            estimator=resolve_estimator(controller, "auto"),
            reference="planned",
            payload_kg=payload,
            seed=0,
        )
        if rep["total_time_s"] is not None:
            finished += 1
            ratios.append(rep["time_ratio"])
    return {
        "courses": n,
        "seed": seed,
        "finished_7_of_7": finished,
        "time_ratio_median": float(np.median(ratios)) if ratios else None,
        "time_ratio_max": float(np.max(ratios)) if ratios else None,
    }


def main() -> None:
    walls = wall_time()
    wall = statistics.median(walls)
    rows = [
        {
            "name": "rotorlab run quad-course --no-plots (end to end, fresh process)",
            "rotorlab_us": wall * 1e6,
            "peer": "goal 3 s",
            "peer_us": 3e6,
            "ratio": wall / 3.0,
        }
    ]
    config = load_config()
    designs = {ref: design_course_controllers(config, ref) for ref in ("steps", "planned")}
    flown = {}
    for ref, ctl, payload in CASES:
        t0 = time.perf_counter()
        run = run_course(
            config, controller=ctl, reference=ref, payload_kg=payload, design=designs[ref]
        )
        elapsed = time.perf_counter() - t0
        rep = course_report(
            run,
            controller=ctl,
            estimator=resolve_estimator(ctl, "auto"),
            reference=ref,
            payload_kg=payload,
            seed=0,
        )
        key = f"{ref} {ctl} {payload:g} kg"
        flown[key] = {
            "checkpoints": f"{rep['checkpoints_reached']}/{rep['checkpoints_total']}",
            "total_time_s": rep["total_time_s"],
            "reference_time_s": rep["reference_time_s"],
            "time_ratio": rep["time_ratio"],
            "average_time_s": rep["average_time_s"],
            "time_per_metre_s": rep["time_per_metre_s"],
            "max_tilt_deg": rep["max_tilt_deg"],
            "saturation_fraction": rep["saturation_fraction"],
            "run_wall_s": elapsed,
        }
        if rep["total_time_s"] is not None:
            rows.append(
                {
                    "name": f"course time, {key} (7/7)",
                    "rotorlab_us": rep["total_time_s"] * 1e6,
                    "peer": "time-optimal point mass",
                    "peer_us": rep["reference_time_s"] * 1e6,
                    "ratio": rep["time_ratio"],
                }
            )
    random_courses = fly_random_courses(config, designs["planned"], "lqg", 0.1)
    random_lqr = fly_random_courses(config, designs["planned"], "lqr", 0.0)
    metrics = {
        "random_courses_planned_lqg_0.1_kg": random_courses,
        "random_courses_planned_lqr_0_kg": random_lqr,
        "wall_time_s_median": wall,
        "wall_time_s_all": walls,
        "wall_time_goal_s": 3.0,
        "course_length_m": config.course.length,
        "runs": flown,
        "goal_planned_lqg_payload_ratio": 1.6,
        "goal_planned_lqr_ratio": 1.4,
        "004_seconds_per_checkpoint": [2.0, 4.6],
    }
    data = {"area": "scenario", "machine": WHERE, "rows": rows, "metrics": metrics}
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(data, indent=2) + "\n")
    for r in rows:
        print(f"{r['name']}: {r['rotorlab_us'] / 1e6:.3f} s vs {r['peer']} ({r['ratio']:.2f})")
    print(f"random courses, planned lqg 0.1 kg: {random_courses}")
    print(f"random courses, planned lqr 0 kg: {random_lqr}")


if __name__ == "__main__":
    main()
