"""The time-optimal point-mass reference (issue 18): grid convergence and solve time.

On the default course (the loaded vehicle of the report, 0.6 kg, and the unloaded one
of a campaign, 0.5 kg) and on generated courses (``quad_course.generated_course``):

- "solves", one per "reference, <course>": the wall time of one cold solve of
  :func:`rotorlab.planning.time_optimal.time_optimal_reference` (its defaults, what the
  report's cached denominator computes once per course), with the certified gap;
- the convergence table of the default course (0.6 kg): on 4, 8, 16, 32 and 64 thrust
  intervals per segment, the restriction's minimum (upper bound) and the relaxation's
  (lower bound), each from the 32-interval solution's times;
- beside them, the drag-free sphere minimum and the cube planner's old reference
  (``plan_for(margin=1)``, planning.point_mass with 4 intervals).

Writes bench/results/time_optimal.json. Run alone: ``.venv/bin/python bench/time_optimal.py
[--courses 3]`` (about 10-20 s per course per core).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from _common import machine

OUT = Path(__file__).resolve().parent / "results" / "time_optimal.json"


def _problem(seed: int | None, mass: float) -> dict:
    from rotorlab.models import Quadrotor6DOF
    from rotorlab.scenarios.quad_course import generated_course, load_config, plan_volume

    config = load_config()
    if seed is not None:
        config = config.with_course(generated_course(config.course, seed))
    pp = Quadrotor6DOF.preset(config.preset).params
    c = config.course
    return dict(
        start=np.asarray(c.start),
        checkpoints=np.asarray(c.checkpoints),
        radii=np.asarray(c.radii),
        u_max=4.0 * pp.max_rotor_thrust / mass,
        g=pp.g,
        drag_rate=pp.drag / mass,
        volume=plan_volume(c),
    )


def main() -> None:
    from rotorlab.models import Quadrotor6DOF
    from rotorlab.planning import time_optimal as to
    from rotorlab.scenarios.quad_course import load_config, plan_for

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--courses", type=int, default=3, help="generated courses (seeds 0..)")
    args = ap.parse_args()
    rows = []
    refs = {}
    cases = [("default 0.6 kg", None, 0.6), ("default 0.5 kg", None, 0.5)]
    cases += [(f"generated {s} 0.5 kg", s, 0.5) for s in range(args.courses)]
    for name, seed, mass in cases:
        prob = _problem(seed, mass)
        t0 = time.perf_counter()
        ref = to.time_optimal_reference(**prob)
        wall = time.perf_counter() - t0
        refs[name] = ref
        rows.append(
            {
                "name": f"reference, {name}",
                "wall_s": wall,
                "time_s": ref.total_time,
                "lower_bound_s": ref.lower_bound,
                "gap_percent": ref.gap_percent,
                "intervals": ref.intervals,
                "starts_s": list(ref.starts),
            }
        )
        print(
            f"{name}: {ref.total_time:.5f} s (lower {ref.lower_bound:.5f} s, gap "
            f"{ref.gap_percent:.3f} %, {ref.intervals} intervals), {wall:.1f} s wall"
        )
    # convergence on the default course, loaded
    prob = _problem(None, 0.6)
    P = to._Problem(
        prob["start"],
        prob["checkpoints"],
        prob["radii"],
        prob["u_max"],
        prob["g"],
        prob["drag_rate"],
        *prob["volume"],
    )
    T = np.asarray(refs["default 0.6 kg"].segment_times)
    table = []
    for N in (4, 8, 16, 32, 64):
        Tu, _ = to._min_time(P, T, N, relaxed=False, min_segment_time=0.05, bulge=True)
        Tu, _ = to._to_boundary(P, Tu, N, relaxed=False, bulge=True)
        Tl, _ = to._min_time(P, Tu, N, relaxed=True, min_segment_time=0.05)
        Tl, _ = to._to_boundary(P, Tl, N, relaxed=True)
        up, lo = float(np.sum(Tu)), float(np.sum(Tl))
        table.append({"intervals": N, "upper_s": up, "lower_s": lo})
        print(f"N = {N:3d}: upper {up:.6f} s, lower {lo:.6f} s, gap {100 * (up - lo) / lo:.3f} %")
    free = to.time_optimal_reference(**{**prob, "drag_rate": 0.0})
    config = load_config()
    model = Quadrotor6DOF.preset(config.preset)
    old = plan_for(
        config, model, margin=1.0, mass=0.6, radius=config.course.radii, brake_in_volume=False
    )
    metrics = {
        "default_time_s": refs["default 0.6 kg"].total_time,
        "default_lower_bound_s": refs["default 0.6 kg"].lower_bound,
        "default_gap_percent": refs["default 0.6 kg"].gap_percent,
        "default_drag_free_time_s": free.total_time,
        "default_old_cube_reference_s": float(old.total_time),
        "median_solve_wall_s": float(np.median([r["wall_s"] for r in rows])),
    }
    result = {
        "area": "time_optimal",
        "machine": machine(),
        "rows": [],  # no peer measured: the solves are listed under "solves"
        "metrics": metrics,
        "solves": rows,
        "convergence": table,
    }
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(json.dumps(result, indent=2) + "\n")
    for k, v in metrics.items():
        print(f"{k}: {v:.6g}")


if __name__ == "__main__":
    main()
