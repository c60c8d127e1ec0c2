"""Reference 004's comparison flown on our course (issue 18, "004 as published").

The flights of :data:`rotorlab.scenarios.quad_course.COMPARISON_004` with ``--settings
004`` (Tustin at 0.05 s, 004's footnote-1 LQR, footnote-3 LQI in its corrected form, its
linear steady-state Kalman filter) and ``004-input-noise`` (its manual filter, Q = 3e-2 I4
on the inputs), on 004's step references and our default course: checkpoints reached,
average time per checkpoint beside 004's printed averages, time per metre of our path
(004 prints no course), and each average over the LQR's (a ratio that depends less on
the course than the times).

Writes bench/results/quad_course_004.json. Run alone: ``.venv/bin/python
bench/quad_course_004.py [--seed 0]`` (about 15 s on one core).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from _common import machine
from rotorlab.scenarios.quad_course import published_comparison


def metrics_of(report: dict) -> dict:
    """Per flight: its average time per checkpoint (s; null if it did not finish), and
    004's printed average beside it."""
    out: dict = {}
    for f in report["flights"]:
        key = f"{f['controller']} {f['payload_kg']:g} kg {f['settings']}"
        out[f"{key}: s per checkpoint"] = (
            f["average_time_s"] if f["checkpoints_reached"] == f["checkpoints_total"] else None
        )
        out[f"{key}: 004 s per checkpoint"] = f["published_average_s"]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0, help="measurement-noise seed")
    args = parser.parse_args()
    t0 = time.perf_counter()
    report = published_comparison(seed=args.seed)
    wall = time.perf_counter() - t0
    print(f"course {report['course']!r}, {report['course_length_m']:.2f} m, steps reference")
    print(report["table"], end="")
    print(f"wall time {wall:.1f} s")
    out = Path(__file__).parent / "results" / "quad_course_004.json"
    out.parent.mkdir(exist_ok=True)
    result = {
        "area": "quad_course_004",
        "machine": machine(f"{wall:.0f} s in all"),
        "rows": [],  # no peer: 004's printed averages are in the metrics' names
        "metrics": metrics_of(report),
        "comparison": report,
    }
    out.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
