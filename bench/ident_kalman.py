"""Kalman-predictor against simulation-error identification of a pendulum pushed by noise.

Problem: the wheel pendulum of reference 002 with L2, c1, c2 free (a "true" rig: the
defaults scaled 0.97, 1.08, 1.25), two 5 s cosine experiments (7 and 16 rad/s, 0.1 N m,
h = 0.01 s) with a random torque on the first arm (white, held per sample, standard
deviation ``sd`` N m: the rig's unmeasured disturbance), 002-like encoders without drift
(``encoders_002(drift=0)``). Each trial (fresh noise, seeds 0..TRIALS-1) is identified
twice from the defaults: simulation error (``RigGreyBox``, Newey-West covariance) and the
rig's EKF one-step-ahead prediction error (``predictor="kalman"``, ``Qw`` from
``process_noise_from_disturbance``, ``Rv`` the encoders' variance; white covariance).
Reported per method and parameter: RMS and mean relative error against the truth, and
the coverage of the 95 % intervals.

Timed (one core): one Kalman-predictor fit (compiled EKF replay), median of 3 after a
warm-up; peer in the same run: one residual evaluation with the NumPy EKF (the same
filter, ``fast=False``) extrapolated to the fit's number of residual evaluations.

Writes bench/results/ident_kalman.json. Run alone: ``.venv/bin/python bench/ident_kalman.py
[TRIALS]`` (about 3 minutes for 30 trials; 45 s more for the first compile).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import json
import sys
import time
from pathlib import Path

import numpy as np

from _common import machine
from rotorlab.ident import (
    RigGreyBox,
    cosine_experiment,
    encoders_002,
    estimate,
    process_noise_from_disturbance,
    run_experiment,
)
from rotorlab.ident.experiments import measure_log
from rotorlab.models import WheelPendulum
from rotorlab.models.pendulum import WheelPendulumParams
from rotorlab.sim import RK4, StepDisturbance

OUT = Path(__file__).resolve().parent / "results" / "ident_kalman.json"
TRIALS = int(sys.argv[1]) if len(sys.argv) > 1 else 30
DT = 0.01
FREE = ("L2", "c1", "c2")
SDS = (0.02, 0.05)  # N m
Q = 2 * np.pi / 4096
RV = np.eye(2) * (1e-3**2 + Q**2 / 12)


def truth() -> WheelPendulumParams:
    d = WheelPendulumParams()
    return d.replace(L2=d.L2 * 0.97, c1=d.c1 * 1.08, c2=d.c2 * 1.25)


def logs_for(seed: int, sd: float) -> list:
    plant = WheelPendulum(truth())
    rng = np.random.default_rng(seed)
    out = []
    for w in (7.0, 16.0):
        e = cosine_experiment(plant, w, amplitude=0.1, t_final=5.0)
        torque = StepDisturbance(("tau_alpha",), e.t, rng.normal(size=(e.t.size, 1)) * sd)
        exact = run_experiment(plant, e, integrator=RK4(DT / 4), disturbances=[torque])
        out.append(measure_log(exact, encoders_002(drift=0.0), rng))
    return out


def kalman_box(sd: float, fast: bool | None = None) -> RigGreyBox:
    Qw = process_noise_from_disturbance(WheelPendulum(), [[sd**2]], DT, channels=("tau_alpha",))
    return RigGreyBox(WheelPendulum(), FREE, predictor="kalman", noise=(Qw, RV), fast=fast)


def study(sd: float) -> dict:
    t = truth()
    want = np.array([getattr(t, n) for n in FREE])
    rel = {"simulation": [], "kalman": []}
    cov = {"simulation": [], "kalman": []}
    for seed in range(TRIALS):
        logs = logs_for(seed, sd)
        fits = {
            "simulation": estimate(RigGreyBox(WheelPendulum(), FREE), logs, x0="zero"),
            "kalman": estimate(kalman_box(sd), logs, x0="zero", covariance="white"),
        }
        for k, e in fits.items():
            lo, hi = e.interval(0.95)
            rel[k].append(e.theta / want - 1)
            cov[k].append((lo <= want) & (want <= hi))
    out = {}
    for k in rel:
        r, c = np.array(rel[k]), np.array(cov[k])
        rms = np.sqrt(np.mean(r**2, axis=0))
        out[k] = {
            "rms_relative_error": dict(zip(FREE, map(float, rms), strict=True)),
            "mean_relative_error": dict(zip(FREE, map(float, r.mean(0)), strict=True)),
            "coverage_95": dict(zip(FREE, map(float, c.mean(0)), strict=True)),
        }
    return out


def main() -> None:
    sd = SDS[0]
    logs = logs_for(0, sd)
    t0 = time.perf_counter()
    est = estimate(kalman_box(sd), logs, x0="zero", covariance="white")
    warm = time.perf_counter() - t0
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        est = estimate(kalman_box(sd), logs, x0="zero", covariance="white")
        times.append(time.perf_counter() - t0)
    n_evals = est.nfev * (1 + len(FREE))
    slow = kalman_box(sd, fast=False)
    short = [log.replace(t=log.t[:100], u=log.u[:100], y=log.y[:100]) for log in logs]
    t0 = time.perf_counter()
    for log in short:
        slow.simulate(slow.initial, log, np.zeros(4))
    numpy_one = (time.perf_counter() - t0) * logs[0].t.size / 100
    timing = {
        "kalman_fit_median_s": float(np.median(times)),
        "first_call_s": warm,
        "nfev": est.nfev,
        "residual_evaluations_upper_bound": n_evals,
        "numpy_ekf_one_residual_s": numpy_one,
        "numpy_ekf_fit_extrapolated_s": numpy_one * n_evals,
    }
    print(json.dumps(timing, indent=2), flush=True)
    studies = {}
    for s in SDS:
        t0 = time.perf_counter()
        studies[f"sd_{s:g}_N_m"] = {**study(s), "seconds": time.perf_counter() - t0}
        print(json.dumps(studies[f"sd_{s:g}_N_m"], indent=2), flush=True)
    ours = timing["kalman_fit_median_s"] * 1e6
    peer = timing["numpy_ekf_fit_extrapolated_s"] * 1e6
    result = {
        "area": "ident_kalman",
        "machine": machine(),
        "rows": [
            {
                "name": "EKF-predictor PEM, pendulum, 3 parameters, two 5 s experiments",
                "rotorlab_us": ours,
                "peer": "same fit, NumPy EKF (fast=False, extrapolated)",
                "peer_us": peer,
                "ratio": ours / peer,
            }
        ],
        "metrics": {
            "kalman_fit_median_s": timing["kalman_fit_median_s"],
            **{
                f"rms_rel_{k}_{p}_sd{s}": studies[s][k]["rms_relative_error"][p]
                for s in studies
                for k in ("simulation", "kalman")
                for p in FREE
            },
        },
        "summary": {"trials": TRIALS, "timing": timing, "studies": studies},
    }
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
