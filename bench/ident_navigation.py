"""000's navigation model identified from simulated EAGLE flights: accuracy over seeds.

Problem (as tests/test_ident_navigation.py): 000's EAGLE with a linear drag (0.3, 0.3,
0.5 kg/s) flies the eagle-attitude LQI loop at 100 Hz through an 8 s RC profile (roll
and pitch steps of 10 deg, throttle steps +5 % / -3 %), logged with 000's camera (x, y;
one-sample delay, 5 % dropouts), sonar (z; 2 % outliers, despiked by a centred median
of 5) and IMU attitude; rotor speeds exact (ESC telemetry). Each trial draws new sensor
noise (flight seed = trial, sensor seed = 1000 + trial). Identified: ``thrust_gain``
(C_T rho D^4 / m, m/s^2 per (rev/s)^2), ``drag_xy``, ``drag_z`` (1/s) with the initial
state, from 0.8x the true thrust gain and drags of 0.1 1/s.

Two predictors: the output error (the simulation, white covariance) and the
steady-state Kalman predictor with the IMU attitude noise as process noise
(``regressor_process_noise``, plus 1e-10 m² / 1e-8 (m/s)² per step on every state) and
the sensors' variances. Reported per method and parameter: the RMS and mean relative
error against the truth, the spread of the standardized errors ``(estimate - truth) /
std error`` and the share of 95 % intervals holding the truth; the fits' time (median).

Writes bench/results/ident_navigation.json. Run alone:
``.venv/bin/python bench/ident_navigation.py [TRIALS]`` (about 1 minute for 20 trials).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import copy
import json
import sys
import time
from pathlib import Path

import numpy as np

from _common import machine
from rotorlab.ident import ExperimentLog, estimate
from rotorlab.ident.experiments import measure_log
from rotorlab.ident.navigation import (
    NAV_STATES,
    despike,
    navigation_log,
    navigation_model,
    navigation_truth,
    regressor_process_noise,
)
from rotorlab.scenarios.eagle import load_config, setup
from rotorlab.sim import (
    RK4,
    LinearDrag,
    SteadyWind,
    WindForce,
    eagle_attitude,
    eagle_camera,
    eagle_sonar,
    simulate,
)

OUT = Path(__file__).resolve().parent / "results" / "ident_navigation.json"
TRIALS = int(sys.argv[1]) if len(sys.argv) > 1 else 20
DRAG = (0.3, 0.3, 0.5)
T, DT = 8.0, 0.01


def _step(t: float, v: float) -> dict:
    return {"t": t, "value": v, "kind": "step"}


def flight(seed: int):  # type: ignore[no-untyped-def]
    cfg = copy.deepcopy(load_config())
    cfg["run"]["duration"] = T
    cfg["disturbance"]["start"] = 2 * T
    cfg["profile"] = {
        "roll": [_step(1.0, 10.0), _step(2.0, 0.0), _step(6.0, -8.0), _step(7.0, 0.0)],
        "pitch": [_step(3.0, 10.0), _step(4.0, 0.0)],
        "yaw_rate": [_step(0.0, 0.0)],
        "throttle": [_step(0.0, 1.0), _step(4.5, 1.05), _step(5.5, 0.97), _step(6.5, 1.0)],
    }
    S = setup(cfg, dt=DT)
    m = S.model
    drag = WindForce.for_model(m, SteadyWind((0.0, 0.0, 0.0)), LinearDrag(DRAG))
    res = simulate(
        m, S.law("lqi"), x0=S.x0(), t_final=T, dt_law=DT, integrator=RK4(dt=DT / 2),
        u0=m.hover_input(), sensors=S.sensors(), reference=S.profile().reference(),
        disturbances=[S.disturbance(), drag], stop=S.stop(), rng=np.random.default_rng(seed),
        fast=False,
    )  # fmt: skip
    x = res.x
    exact = ExperimentLog(
        res.t, x[:, 13:17], np.column_stack([x[:, :3], x[:, 6:10]]), ("n1", "n2", "n3", "n4"),
        ("x", "y", "z", "q0", "q1", "q2", "q3"),
    )  # fmt: skip
    rng = np.random.default_rng(1000 + seed)
    meas = exact
    for sensor in (eagle_camera(), eagle_sonar(), eagle_attitude()):
        meas = measure_log(meas, sensor, rng)
    pos = np.column_stack([meas.output("x"), meas.output("y"), despike(meas.output("z"))])
    pos[:-1, :2] = pos[1:, :2]  # the camera's one-sample delay
    q = np.column_stack([meas.output(c) for c in ("q0", "q1", "q2", "q3")])
    return m, navigation_log(res.t, q, x[:, 13:17], pos, name=f"eagle{seed}")


def main() -> None:
    names = ("thrust_gain", "drag_xy", "drag_z")
    Qw = regressor_process_noise(1.9e-5, DT) + np.diag([1e-10] * 3 + [1e-8] * 3)
    Rv = np.diag([4e-4, 4e-4, 1e-4])  # eagle_camera, eagle_sonar variances (m²)
    methods = {"output_error": None, "kalman": (Qw, Rv)}
    rel = {k: [] for k in methods}
    z = {k: [] for k in methods}
    cov = {k: [] for k in methods}
    times = {k: [] for k in methods}
    for seed in range(TRIALS):
        m, log = flight(seed)
        truth = navigation_truth(m.params, DRAG)
        want = np.array([truth[n] for n in names])
        for k, noise in methods.items():
            gb = navigation_model(
                thrust_gain=0.8 * want[0], drag_xy=0.1, drag_z=0.1, g=m.params.g, noise=noise
            )
            t0 = time.perf_counter()
            est = estimate(gb, [log], x0="measured", free_x0=NAV_STATES, covariance="white")
            times[k].append(time.perf_counter() - t0)
            lo, hi = est.interval(0.95)
            rel[k].append(est.theta / want - 1)
            z[k].append((est.theta - want) / est.std_errors)
            cov[k].append((lo <= want) & (want <= hi))
        print(f"trial {seed}: " + "; ".join(f"{k} {np.round(rel[k][-1], 5)}" for k in methods),
              flush=True)  # fmt: skip

    def per(a: np.ndarray) -> dict:
        return dict(zip(names, map(float, a), strict=True))

    summary: dict = {"trials": TRIALS}
    for k in methods:
        r, zz, c = np.array(rel[k]), np.array(z[k]), np.array(cov[k])
        summary[k] = {
            "rms_relative_error": per(np.sqrt(np.mean(r**2, axis=0))),
            "mean_relative_error": per(r.mean(axis=0)),
            "std_of_standardized_error": per(zz.std(axis=0)),
            "coverage_95": per(c.mean(axis=0)),
            "fit_median_s": float(np.median(times[k])),
        }
    print(json.dumps(summary, indent=2))
    metrics = {}
    for k in methods:
        metrics[f"{k}_fit_median_s"] = summary[k]["fit_median_s"]
        for n in names:
            metrics[f"{k}_rms_rel_{n}"] = summary[k]["rms_relative_error"][n]
            metrics[f"{k}_coverage_{n}"] = summary[k]["coverage_95"][n]
    OUT.parent.mkdir(exist_ok=True)
    result = {
        "area": "ident_navigation",
        "machine": machine(),
        "rows": [],
        "metrics": metrics,
        "summary": summary,
    }
    OUT.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
