"""Time generated C laws and report their code size and RAM (issue 7).

Rows: per-step time of the generated 15-state LQI (12 plant states + 3 integrators) fed
by a 12-state Kalman filter (steady-state and time-varying Joseph form), compiled with
``gcc -std=c89 -O2`` and timed inside C with clock_gettime over a loop of steps; the
peer is the Python law's ``step`` on the same law, measured in the same run. One more
row: the compiled law called from Python through ctypes (``CompiledLaw.step``, the
software-in-the-loop path) against the Python law's step (goal: at most 2x). MPC row:
the generated MPC (N = 10, |u| <= 1, 002 pendulum at down-up) replayed in C over a
recorded closed-loop pendulum trajectory on which the bound is active, against the Python
MPC law (DAQP) on the same trajectory; also its QP iterations (max observed and the cap)
and the slowest step; ``worst_case_bound_us`` is the cap times the cost per iteration of
the longest solve on the recording (an estimate of the step time at the cap).

Sizes: ``.text`` bytes of each generated law object (``size -A``), its ``.rodata``
(the parameter tables) and ``sizeof`` the state struct (the law's RAM).

Goal: the LQI + Kalman step under 1 µs. Writes bench/results/codegen.json and prints
the size table. Run alone: ``.venv/bin/python bench/codegen.py``.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from rotorlab.codegen import CompiledLaw, generate_sources
from rotorlab.design import kalman, lqi, lqr
from rotorlab.laws import (
    PID,
    IntegralStateFeedback,
    KalmanFilter,
    MedianFilter,
    OutputFeedback,
    StateFeedback,
    SteadyStateKalman,
    TiltCorrection,
)
from rotorlab.linear import StateSpace
from rotorlab.scenarios.eagle import setup as eagle_setup

N, M, P, Q = 12, 4, 6, 3  # plant states, inputs, measurements, tracked outputs
OUT = Path(__file__).resolve().parent / "results" / "codegen.json"
CFLAGS = ["-std=c89", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2"]
STEPS_C = 200_000
LOOPS, REPEATS = 2000, 15


def machine() -> str:
    cc = subprocess.run(["gcc", "--version"], capture_output=True, text=True).stdout.split("\n")[0]
    return (
        f"{platform.machine()} {platform.processor() or platform.system()}, "
        f"{os.cpu_count()} cpus, Python {platform.python_version()}, NumPy {np.__version__}, {cc}"
    )


def plant(rng: np.random.Generator) -> StateSpace:
    A = rng.normal(size=(N, N))
    A *= 0.98 / max(abs(np.linalg.eigvals(A)))
    return StateSpace(A, rng.normal(size=(N, M)), rng.normal(size=(P, N)), None, 0.01)


def laws(rng: np.random.Generator) -> dict[str, object]:
    sys_ = plant(rng)
    d = lqi(sys_, np.eye(N + Q), np.eye(M), outputs=list(sys_.outputs[:Q]))
    ctl = IntegralStateFeedback.from_system(
        sys_, d.Kx, d.Kz, list(sys_.outputs[:Q]), u_min=-5, u_max=5, anti_windup="back-calculation"
    )
    k = kalman(sys_, 0.1 * np.eye(N), np.eye(P))
    kf = KalmanFilter(sys_, 0.1 * np.eye(N), np.eye(P), np.eye(N), form="predictor")
    K = lqr(sys_, np.eye(N), np.eye(M)).K
    return {
        "lqg_ss": OutputFeedback(ctl, SteadyStateKalman(sys_, k.L, k.M)),
        "lqg_kf": OutputFeedback(ctl, kf),
        "lqi15": ctl,
        "sf12": StateFeedback(K, u_min=-5, u_max=5),
        "ssk12": SteadyStateKalman(sys_, k.L, k.M),
        "kf12": KalmanFilter(sys_, 0.1 * np.eye(N), np.eye(P), np.eye(N)),
        "pid4": PID(1.0, 0.5, 0.1, 0.01, Tf=0.02, u_min=-1, u_max=1, anti_windup="clamping"),
        "median5": MedianFilter(5, nchannels=1),
        "tilt": TiltCorrection(),
        # 000's EAGLE attitude loop as the scenario flies it (issue 14): LQI with the
        # multiplicative Kalman filter (13-entry estimate), the RC conversion and the mixer
        "eagle_attitude": eagle_setup().law("lqi"),
    }


BENCH_MAIN = """#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "{P}.h"

int main(void)
{{
    {P}_state s;
    {P}_scalar y[{U}_NY];
    {P}_scalar r[{U}_NR + 1];
    {P}_scalar u[{U}_NU];
    struct timespec t0;
    struct timespec t1;
    long k;
    int i;
    double sink;
    double ns;
    {P}_init(&s);
    sink = 0.0;
    for (i = 0; i < {U}_NR + 1; ++i) {{ r[i] = ({P}_scalar)0.1; }}
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (k = 0; k < {steps}L; ++k) {{
        /* inputs change every step so the compiler cannot hoist the law out of the loop */
        for (i = 0; i < {U}_NY; ++i) {{ y[i] = ({P}_scalar)(0.01 * (double)((k + i) % 17)); }}
        {P}_step(&s, y, r, u);
        sink += (double)u[0];
    }}
    clock_gettime(CLOCK_MONOTONIC, &t1);
    ns = ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec)) / {steps}.0;
    printf("%.3f %lu %g\\n", ns, (unsigned long)sizeof({P}_state), sink);
    return 0;
}}
"""


def c_measure(law: object, name: str, scalar: str, work: Path) -> tuple[float, int, int, int]:
    """(ns per step, sizeof state, .text bytes, .rodata bytes) of the generated law."""
    d = work / f"{name}_{scalar}"
    gen = generate_sources(law, name, scalar=scalar, out_dir=d)
    P = gen.prefix
    (d / "bench.c").write_text(BENCH_MAIN.format(P=P, U=P.upper(), steps=STEPS_C))
    obj = d / f"{P}.o"
    subprocess.run(["gcc", *CFLAGS, "-c", "-o", str(obj), str(gen.source)], check=True)
    exe = d / "bench"
    subprocess.run(
        ["gcc", *CFLAGS, "-o", str(exe), str(d / "bench.c"), str(obj), "-lm"], check=True
    )
    sections = subprocess.run(["size", "-A", str(obj)], capture_output=True, text=True).stdout
    sec = {
        ln.split()[0]: int(ln.split()[1])
        for ln in sections.splitlines()[2:]
        if len(ln.split()) >= 2 and ln.split()[1].isdigit()
    }
    text = sec.get(".text", 0)
    rodata = sum(v for k, v in sec.items() if k.startswith(".rodata"))
    times = []
    for _ in range(5):
        out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
        times.append(float(out[0]))
    return float(np.median(times)), int(out[1]), text, rodata


MPC_MAIN = """#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "{P}.h"

#define T_STEPS {T}
#define T_REPEAT {rep}
static const double t_y[T_STEPS * 4] = {{{y}}};
static const double t_r[T_STEPS] = {{{r}}};

static double t_ns(const struct timespec *a, const struct timespec *b)
{{
    return (double)(b->tv_sec - a->tv_sec) * 1e9 + (double)(b->tv_nsec - a->tv_nsec);
}}

int main(void)
{{
    {P}_state s;
    {P}_scalar y[4];
    {P}_scalar r[1];
    {P}_scalar u[1];
    struct timespec t0;
    struct timespec t1;
    int k;
    int i;
    int rep;
    int maxit;
    int capped;
    double sink;
    double worst;
    double ns;
    double per_it;
    sink = 0.0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (rep = 0; rep < T_REPEAT; ++rep) {{
        {P}_init(&s);
        for (k = 0; k < T_STEPS; ++k) {{
            for (i = 0; i < 4; ++i) {{ y[i] = ({P}_scalar)t_y[k * 4 + i]; }}
            r[0] = ({P}_scalar)t_r[k];
            {P}_step(&s, y, r, u);
            sink += (double)u[0];
        }}
    }}
    clock_gettime(CLOCK_MONOTONIC, &t1);
    ns = t_ns(&t0, &t1) / ((double)T_STEPS * T_REPEAT);
    /* one more pass, step by step: slowest step, iterations, capped solves */
    worst = 0.0;
    per_it = 0.0;
    maxit = 0;
    capped = 0;
    {P}_init(&s);
    for (k = 0; k < T_STEPS; ++k) {{
        for (i = 0; i < 4; ++i) {{ y[i] = ({P}_scalar)t_y[k * 4 + i]; }}
        r[0] = ({P}_scalar)t_r[k];
        clock_gettime(CLOCK_MONOTONIC, &t0);
        {P}_step(&s, y, r, u);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        if (t_ns(&t0, &t1) > worst) {{ worst = t_ns(&t0, &t1); }}
        if (s.qp_iter > maxit) {{  /* cost per iteration on the longest solve */
            maxit = s.qp_iter;
            per_it = t_ns(&t0, &t1) / s.qp_iter;
        }}
        capped += s.qp_status;
    }}
    printf("%.3f %.1f %d %d %.1f %lu %g\\n", ns, worst, maxit, capped, per_it,
           (unsigned long)sizeof({P}_state), sink);
    return 0;
}}
"""


def mpc_measure(work: Path) -> tuple[dict, dict]:
    """(bench row, size entry) of the generated pendulum MPC against the Python MPC."""
    import copy

    from rotorlab.codegen.emitters.mpc import mpc_iteration_cap
    from rotorlab.scenarios import pendulum as pend

    cfg = copy.deepcopy(pend.load_config())
    cfg["disturbance"]["amplitudes"] = [0.008, -0.008]  # |u| <= 1 active (tests/test_codegen_mpc)
    run = pend.run_pendulum("mpc", "down-up", "track", estimator="none", latency=False, cfg=cfg)
    law = run.law  # without an estimator the law is the MPC itself
    Y, R = np.asarray(run.result.y), np.asarray(run.result.r)
    sat = float(np.mean(np.abs(run.result.u_cmd) >= 1.0 - 1e-12))
    d = work / "mpc10"
    gen = generate_sources(law, "mpc10", scalar="double", out_dir=d)
    P = gen.prefix
    fmt = ",\n".join(", ".join(repr(float(v)) for v in row) for row in Y)
    (d / "bench.c").write_text(
        MPC_MAIN.format(P=P, T=len(Y), rep=50, y=fmt, r=", ".join(repr(float(v)) for v in R[:, 0]))
    )
    obj = d / f"{P}.o"
    subprocess.run(["gcc", *CFLAGS, "-c", "-o", str(obj), str(gen.source)], check=True)
    exe = d / "bench"
    subprocess.run(
        ["gcc", *CFLAGS, "-o", str(exe), str(d / "bench.c"), str(obj), "-lm"], check=True
    )
    outs = [
        subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
        for _ in range(5)
    ]
    ns = float(np.median([float(o[0]) for o in outs]))
    worst = float(np.median([float(o[1]) for o in outs]))
    per_it = float(np.median([float(o[4]) for o in outs]))
    maxit, capped, ram = int(outs[0][2]), int(outs[0][3]), int(outs[0][5])
    sections = subprocess.run(["size", "-A", str(obj)], capture_output=True, text=True).stdout
    sec = {
        ln.split()[0]: int(ln.split()[1])
        for ln in sections.splitlines()[2:]
        if len(ln.split()) >= 2 and ln.split()[1].isdigit()
    }
    ts = []
    for _ in range(5):
        s = law.init()
        t0 = time.perf_counter_ns()
        for k in range(len(Y)):
            _u, s = law.step(s, Y[k], R[k])
        ts.append((time.perf_counter_ns() - t0) / len(Y) / 1e3)
    py = float(np.median(ts))
    cap = mpc_iteration_cap(law.design.condensed.H)
    row = {
        "name": "C step -O2 (double): MPC N = 10, 002 pendulum, |u| <= 1 (recorded trajectory)",
        "rotorlab_us": ns / 1e3,
        "peer": "Python MPC law step (DAQP)",
        "peer_us": py,
        "ratio": ns / 1e3 / py,
        "saturated_fraction": sat,
        "qp_iterations_max": maxit,
        "qp_iteration_cap": cap,
        "qp_capped_steps": capped,
        "slowest_step_us": worst / 1e3,
        "worst_case_bound_us": cap * per_it / 1e3,
    }
    size = {
        "name": "mpc10",
        "law": "MPC",
        "scalar": "double",
        "text_bytes": sec.get(".text", 0),
        "rodata_bytes": sum(v for k, v in sec.items() if k.startswith(".rodata")),
        "state_bytes": ram,
        "step_ns": ns,
    }
    return row, size


def py_step_us(law, rng: np.random.Generator, ny: int, nr: int) -> float:
    y, r = rng.normal(size=ny), rng.normal(size=nr)
    s = law.init()
    for _ in range(200):
        law.step(s, y, r)
    ts = []
    for _ in range(REPEATS):
        t0 = time.perf_counter_ns()
        for _ in range(LOOPS):
            law.step(s, y, r)
        ts.append((time.perf_counter_ns() - t0) / LOOPS / 1e3)
    return float(np.median(ts))


def main() -> None:
    rng = np.random.default_rng(0)
    L = laws(rng)
    rows, sizes = [], []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name, law in L.items():
            for scalar in ("double", "float"):
                ns, ram, text, rodata = c_measure(law, name, scalar, work)
                sizes.append(
                    {
                        "name": name,
                        "law": type(law).__name__,
                        "scalar": scalar,
                        "text_bytes": text,
                        "rodata_bytes": rodata,
                        "state_bytes": ram,
                        "step_ns": ns,
                    }
                )
                timed = ("lqg_ss", "lqg_kf", "eagle_attitude")
                if name in timed or (name == "kf12" and scalar == "double"):
                    label = {
                        "lqg_ss": "LQI 15 (12+3) + steady-state Kalman 12",
                        "lqg_kf": "LQI 15 (12+3) + time-varying Kalman 12 (Joseph)",
                        "kf12": "time-varying Kalman 12 alone",
                        "eagle_attitude": "EAGLE attitude (000): RC, LQI, quaternion Kalman, mixer",
                    }[name]
                    nin, nref = (
                        (law.noutputs, law.ninputs) if name == "kf12" else (law.nin, law.nref)
                    )
                    py = py_step_us(law, rng, nin, nref)
                    rows.append(
                        {
                            "name": f"C step -O2 ({scalar}): {label}",
                            "rotorlab_us": ns / 1e3,
                            "peer": "Python law step",
                            "peer_us": py,
                            "ratio": ns / 1e3 / py,
                        }
                    )
        for name in ("lqg_ss", "lqg_kf"):
            law = L[name]
            cl = CompiledLaw(law, name, build_dir=work / f"sil_{name}")
            c_us = py_step_us(cl, rng, law.nin, law.nref)
            py = py_step_us(law, rng, law.nin, law.nref)
            rows.append(
                {
                    "name": f"CompiledLaw.step via ctypes (SIL): {name}",
                    "rotorlab_us": c_us,
                    "peer": "Python law step",
                    "peer_us": py,
                    "ratio": c_us / py,
                }
            )
        row, size = mpc_measure(work)
        rows.append(row)
        sizes.append(size)
    result = {"area": "codegen", "machine": machine(), "rows": rows, "sizes": sizes}
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(result, indent=2) + "\n")
    print("| law | scalar | .text B | .rodata B | state B | step ns |")
    print("|---|---|---:|---:|---:|---:|")
    for s in sizes:
        print(
            f"| {s['name']} ({s['law']}) | {s['scalar']} | {s['text_bytes']} | "
            f"{s['rodata_bytes']} | {s['state_bytes']} | {s['step_ns']:.0f} |"
        )
    print()
    for r in rows:
        print(
            f"{r['name']}: {r['rotorlab_us']:.3f} µs vs {r['peer']} {r['peer_us']:.2f} µs "
            f"(ratio {r['ratio']:.3f})"
        )
    sys.stdout.flush()


if __name__ == "__main__":
    main()
