"""Reference 003's scenarios (robust-track, robust-disturbance, robust-seastates): the
compiled loop against the NumPy loop, the scenarios' default runs.

For each scenario, measured in the same run, back to back: the default run of the
scenario as ``rotorlab run`` does it (no files), with the compiled loop (the scenario's
choice, :func:`rotorlab.scenarios.robust.scenario_fast`) and with the NumPy loop
(``fast=False``, what the scenarios ran before the cascade and the wind had kernels);
median wall time of ``REPEATS`` runs each, simulated seconds per wall second, and
``first_call_s``: the first compiled run in a fresh loop cache (compiling its loops; the
kernels they call are cached beside rotorlab's sources). The two reports must agree to
round-off (checked here: every number to 1e-8 relative).

Rows are µs per simulated second (robust-seastates: 3 controllers x 3 sea states x 5
wind draws of 8 s = 360 simulated s). Writes bench/results/robust.json. Run alone:
``.venv/bin/python bench/robust.py``.
"""

from __future__ import annotations

import json
import math
import os
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# a fresh loop cache: the first compiled call measures compiling the scenario's loops
os.environ.setdefault("ROTORLAB_CACHE_DIR", tempfile.mkdtemp(prefix="rotorlab-bench-"))

from _common import machine
from rotorlab.scenarios.robust import load_config, run_robust, scenario_fast, seastate_study

OUT = Path(__file__).resolve().parent / "results" / "robust.json"
REPEATS = 3


def _track(kind: str) -> Callable[[bool | None], dict[str, Any]]:
    def run(fast: bool | None) -> dict[str, Any]:
        r = run_robust(kind, fast=fast)
        assert r.result.backend == ("numpy" if fast is False else "compiled"), r.result.backend
        return dict(r.metrics)

    return run


def _seastates(fast: bool | None) -> dict[str, Any]:
    return seastate_study(fast=fast)


def _simulated_s(name: str) -> float:
    c = load_config()
    if name == "robust-track":
        return float(c["track"]["t_final"])
    if name == "robust-disturbance":
        return 2.0 * float(c["disturbance"]["t_final"])  # the baseline and the steps
    s = c["seastates"]
    return 3.0 * len(s["names"]) * int(s["seeds"]) * float(s["t_final"])


def _flat(d: Any, prefix: str = "") -> dict[str, float]:
    out: dict[str, float] = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(_flat(v, f"{prefix}{k}/"))
    elif isinstance(d, (int, float)) and not isinstance(d, bool):
        out[prefix] = float(d)
    return out


def _agree(a: dict[str, Any], b: dict[str, Any]) -> float:
    """The largest relative difference of the two reports' numbers."""
    fa, fb = _flat(a), _flat(b)
    assert fa.keys() == fb.keys()
    worst = 0.0
    for k, va in fa.items():
        vb = fb[k]
        if math.isnan(va) and math.isnan(vb):
            continue
        worst = max(worst, abs(va - vb) / max(abs(vb), 1e-12))
    return worst


def _timed(fn: Callable[[], dict[str, Any]]) -> tuple[float, dict[str, Any]]:
    t0 = time.perf_counter()
    rep = fn()
    return time.perf_counter() - t0, rep


def measure(name: str, fn: Callable[[bool | None], dict[str, Any]]) -> dict[str, Any]:
    kind = name.removeprefix("robust-")
    fast = scenario_fast(kind)
    assert fast is True, f"{name} has no compiled form"
    first, _ = _timed(lambda: fn(True))
    compiled, numpy_ = [], []
    rep_c = rep_n = {}
    for _ in range(REPEATS):  # alternately, so that machine load hits both alike
        t, rep_c = _timed(lambda: fn(True))
        compiled.append(t)
        t, rep_n = _timed(lambda: fn(False))
        numpy_.append(t)
    worst = _agree(rep_c, rep_n)
    # the stable loops keep round-off at ~1e-13; the metrics (ITAE, maxima) inherit it
    assert worst < 1e-8, (name, worst)
    sim = _simulated_s(name)
    wc, wn = statistics.median(compiled), statistics.median(numpy_)
    return {
        "simulated_s": sim,
        "first_call_s": first,
        "compiled_wall_s": wc,
        "numpy_wall_s": wn,
        "compiled_wall_s_all": compiled,
        "numpy_wall_s_all": numpy_,
        "compiled_sim_s_per_s": sim / wc,
        "numpy_sim_s_per_s": sim / wn,
        "speedup": wn / wc,
        "report_max_rel_difference": worst,
    }


def main() -> None:
    cases = [
        ("robust-track", _track("track")),
        ("robust-disturbance", _track("disturbance")),
        ("robust-seastates", _seastates),
    ]
    rows, metrics, per = [], {}, {}
    for name, fn in cases:
        r = measure(name, fn)
        per[name] = r
        for key, value in r.items():
            if isinstance(value, float):
                metrics[f"{name} {key}"] = value
        us = 1e6 * r["compiled_wall_s"] / r["simulated_s"]
        peer = 1e6 * r["numpy_wall_s"] / r["simulated_s"]
        rows.append(
            {
                "name": f"{name} default run (compiled), per simulated s",
                "rotorlab_us": us,
                "peer": "NumPy loop",
                "peer_us": peer,
                "ratio": us / peer,
            }
        )
        print(name, json.dumps(r))
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(
        json.dumps(
            {
                "area": "robust",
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
