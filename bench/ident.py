"""Grey-box identification of reference 002's wheel pendulum: speed and interval coverage.

Problem: 002 sect. 2.6, all six parameters (L1, L2, m1, m2, c1, c2; d fixed, J1 = m1 L1^2)
of a "true" pendulum (the defaults scaled 0.92-1.25, ``pendulum-ident``'s TRUE_SCALE),
six 10 s cosine experiments at 4, 7, 12, 16, 45, 70 rad/s (h = 0.01 s, 0.1 N m), 002-like
encoders (``encoders_002``: 12-bit quantization, 1e-3 rad white noise, 1e-5 rad^2/s
drift), 002's high-pass filter on measured and simulated outputs, started from 002's
initial estimates (``WheelPendulumParams.initial_estimates``).

Timed (one core, OPENBLAS_NUM_THREADS=1): ``rotorlab.ident.estimate`` end to end, median
of 5 runs after one warm-up (the warm-up includes numba's compilation of the simulation
loop, reported separately). Goal (issue 17): < 5 s.

Peer, measured in this run: one residual evaluation (the six experiments simulated)
with scipy ``solve_ivp`` (RK45, rtol 1e-8, atol 1e-10, max_step = h, the input held per
sample) on the model's NumPy ``f``, the way a direct port of MATLAB's ``greyest`` on a
nonlinear ODE would simulate; ``total_s`` extrapolates it to the number of residual
evaluations our fit used (function + finite-difference Jacobian). MATLAB itself is not
on this machine, so greyest/nlgreyest are not measured.

Coverage: 100 seeded noise trials (seeds 0..99, same exact logs, fresh noise): how often
each parameter's 95 % interval holds the truth, with the default (Newey-West) covariance;
the first 20 trials also with ``covariance="white"`` (greyest's formula) for contrast.
Goal (issue 17): >= 90 %.

Writes bench/results/ident.json. Run alone: ``.venv/bin/python bench/ident.py``
(about 5 minutes on 2 shared cores).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from _common import machine
from rotorlab.ident import (
    TIES_002,
    ExperimentLog,
    RigGreyBox,
    cosine_experiment,
    encoders_002,
    estimate,
    highpass_002,
    simulate_outputs,
)
from rotorlab.ident.experiments import measure_log
from rotorlab.models import WheelPendulum, WheelPendulumParams
from rotorlab.scenarios.pendulum_ident import SIX, TRAIN_002, true_pendulum

OUT = Path(__file__).resolve().parent / "results" / "ident.json"
TRIALS = int(sys.argv[1]) if len(sys.argv) > 1 else 100
WHITE_TRIALS = min(20, TRIALS)


def exact_logs(truth: WheelPendulumParams) -> list[ExperimentLog]:
    plant = WheelPendulum(truth)
    logs = []
    for w in TRAIN_002:
        e = cosine_experiment(plant, w, amplitude=0.1, t_final=10.0)
        y = simulate_outputs(plant, truth, e.u, e.x0, e.dt)
        logs.append(ExperimentLog(e.t, e.u, y, ("u",), ("alpha", "beta"), name=e.name))
    return logs


def greybox() -> RigGreyBox:
    return RigGreyBox(WheelPendulum(WheelPendulumParams.initial_estimates()), SIX, ties=TIES_002)


def solve_ivp_residual(gb: RigGreyBox, logs: list[ExperimentLog]) -> float:
    """Seconds for one simulation of all logs with solve_ivp (the peer)."""
    model, p = gb.model, gb.params(gb.initial)
    t0 = time.perf_counter()
    for log in logs:
        u = log.u
        dt = log.dt

        def f(t: float, x: np.ndarray, u=u, dt=dt) -> np.ndarray:
            k = min(int(t / dt + 1e-9), u.shape[0] - 1)
            return model.f(x, u[k], None, p)

        solve_ivp(f, (0.0, log.t[-1]), np.zeros(4), t_eval=log.t, rtol=1e-8, atol=1e-10,
                  max_step=dt)  # fmt: skip
    return time.perf_counter() - t0


def _row(timing: dict) -> dict:
    """The BENCHMARKS.md row (tools/bench_table.py): the whole fit against the same fit
    with scipy's solve_ivp in the residual, extrapolated from one residual evaluation."""
    ours = timing["estimate_median_s"] * 1e6
    peer = timing["solve_ivp_total_s_extrapolated"] * 1e6
    return {
        "name": "six-parameter PEM, six 10 s experiments (002 sect. 2.6)",
        "rotorlab_us": ours,
        "peer": "same fit, scipy solve_ivp residual (extrapolated)",
        "peer_us": peer,
        "ratio": ours / peer,
    }


def _metrics(timing: dict, coverage: dict) -> dict:
    out = {
        "pem_median_s": timing["estimate_median_s"],
        "pem_first_call_s": timing["first_call_with_compilation_s"],
    }
    for k in ("all_intervals", "all_six_at_once", "white_all_intervals"):
        if isinstance(coverage.get(k), (int, float)):
            out[f"coverage_{k}"] = coverage[k]  # share of 95 % intervals holding the truth
    return out


def main() -> None:
    truth = true_pendulum()
    want = np.array([getattr(truth, n) for n in SIX])
    logs = exact_logs(truth)
    gb = greybox()
    hp = highpass_002()
    noisy0 = [measure_log(log, encoders_002(), np.random.default_rng(0)) for log in logs]

    t0 = time.perf_counter()
    est = estimate(gb, noisy0, prefilter=hp, x0="zero")
    warm = time.perf_counter() - t0
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        est = estimate(gb, noisy0, prefilter=hp, x0="zero")
        times.append(time.perf_counter() - t0)
    n_evals = est.nfev * (1 + len(SIX))  # function + 2-point Jacobian evaluations (upper bound)
    t_res = []
    for _ in range(5):
        t0 = time.perf_counter()
        for log in logs:
            gb.simulate(gb.initial, log, np.zeros(4))
        t_res.append(time.perf_counter() - t0)
    peer_one = solve_ivp_residual(gb, logs)
    timing = {
        "estimate_median_s": float(np.median(times)),
        "estimate_runs_s": times,
        "first_call_with_compilation_s": warm,
        "nfev": est.nfev,
        "residual_evaluations_upper_bound": n_evals,
        "one_residual_ours_ms": 1e3 * float(np.median(t_res)),
        "one_residual_solve_ivp_ms": 1e3 * peer_one,
        "solve_ivp_total_s_extrapolated": peer_one * n_evals,
        "speedup_per_residual": peer_one / float(np.median(t_res)),
        "goal_s": 5.0,
    }
    print(json.dumps(timing, indent=2), flush=True)

    covered = np.zeros((TRIALS, len(SIX)), dtype=bool)
    covered_white = np.zeros((WHITE_TRIALS, len(SIX)), dtype=bool)
    z = np.zeros((TRIALS, len(SIX)))
    t0 = time.perf_counter()
    for seed in range(TRIALS):
        rng = np.random.default_rng(seed)
        noisy = [measure_log(log, encoders_002(), rng) for log in logs]
        e = estimate(gb, noisy, prefilter=hp, x0="zero")
        lo, hi = e.interval(0.95)
        covered[seed] = (lo <= want) & (want <= hi)
        z[seed] = (e.theta - want) / e.std_errors
        if seed < WHITE_TRIALS:
            w = estimate(gb, noisy, prefilter=hp, x0="zero", covariance="white")
            lo, hi = w.interval(0.95)
            covered_white[seed] = (lo <= want) & (want <= hi)
        if seed % 10 == 9:
            print(f"trial {seed + 1}: coverage so far {covered[: seed + 1].mean():.3f}", flush=True)
    coverage = {
        "trials": TRIALS,
        "per_parameter": dict(zip(SIX, map(float, covered.mean(axis=0)), strict=True)),
        "all_intervals": float(covered.mean()),
        "all_six_at_once": float(covered.all(axis=1).mean()),
        "std_of_standardized_error": dict(zip(SIX, map(float, z.std(axis=0)), strict=True)),
        "white_covariance_trials": WHITE_TRIALS,
        "white_per_parameter": dict(zip(SIX, map(float, covered_white.mean(axis=0)), strict=True)),
        "white_all_intervals": float(covered_white.mean()),
        "goal": 0.90,
        "seconds": time.perf_counter() - t0,
    }
    print(json.dumps(coverage, indent=2))
    OUT.parent.mkdir(exist_ok=True)
    result = {
        "area": "ident",
        "machine": machine(),
        "rows": [_row(timing)],
        "metrics": _metrics(timing, coverage),
        "summary": {"timing": timing, "coverage": coverage},
    }
    OUT.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
