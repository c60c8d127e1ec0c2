"""Time rotorlab's H-infinity norm and synthesis beside python-control (slycot) on random plants.

Rows: ``hinf_norm`` vs ``control.linfnorm`` (SLICOT AB13DD) on a random stable 10-state
continuous system with 3 inputs, 3 outputs and a feedthrough, and on its ZOH
discretization; ``hinf_output_feedback`` vs ``control.hinfsyn`` (SLICOT SB10AD, gamma
iteration from 1e100) on a random 6-state generalized plant with 2 controls and 2
measurements and general D12, D21, D22. Discrete synthesis: the same plant mapped to
discrete time by python-control's Tustin map with T = 2 (so its discrete optimum is the
continuous one), given dt = 0.01 s; python-control has no discrete synthesis (its
``hinfsyn`` ignores dt and returns the continuous answer), so the peers are (a) its
``hinfsyn`` on the continuous bilinear equivalent, the route a python-control user takes,
with ours iterating gamma on the discrete plant, and (b) at one fixed level,
1.1 x the optimum, SLICOT's discrete SB10DD (``slycot.sb10dd``) vs ours with that gamma;
ours includes its closed-loop verification (stability and ``hinf_norm`` at rtol 1e-12 of
the 12-state loop), which SB10DD does not do, and the row records both loops' norms.
(ours: norm rtol 1e-10, synthesis rtol 1e-4 plus the closed-loop verification; SB10AD's
own tolerance), and the row also records the two results so a speed-up is never bought
with a different answer. Medians over REPEATS of means over LOOPS calls, alternated.
Writes bench/results/hinf.json. Run alone: ``.venv/bin/python bench/hinf.py``.

BLAS threads: set to 1 unless OPENBLAS_NUM_THREADS is set (as bench/design.py): with
multi-threaded OpenBLAS on the shared 2-core machine, SB10AD took up to 35 s per call on
4-state plants (0.1 s with one thread).

No speed goal in issue 16; these figures are for information.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before NumPy loads (see docstring)

import json
from pathlib import Path
from typing import Any

import control
import numpy as np
import slycot

from _common import machine, median_us
from rotorlab.design import hinf_output_feedback
from rotorlab.linear import StateSpace, hinf_norm

WHERE = machine(
    f"python-control {control.__version__}",
    f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'default')}",
)
OUT = Path(__file__).resolve().parent / "results" / "hinf.json"


def stable(rng: np.random.Generator, n: int, m: int, p: int) -> StateSpace:
    A = rng.normal(size=(n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.3) * np.eye(n)
    return StateSpace(A, rng.normal(size=(n, m)), rng.normal(size=(p, n)), rng.normal(size=(p, m)))


def generalized(rng: np.random.Generator, n: int, nu: int, ny: int) -> StateSpace:
    nw, nz = ny + 1, nu + 1
    B = rng.normal(size=(n, nw + nu))
    C = rng.normal(size=(nz + ny, n))
    D = np.block(
        [
            [np.zeros((nz, nw)), rng.normal(size=(nz, nu))],
            [rng.normal(size=(ny, nw)), rng.normal(size=(ny, nu))],
        ]
    )
    return StateSpace(rng.normal(size=(n, n)), B, C, D)


def main() -> None:
    rng = np.random.default_rng(16)
    rows: list[dict[str, Any]] = []
    sc = stable(rng, 10, 3, 3)
    sd = sc.discretize(0.05)
    for name, s in (("continuous", sc), ("discrete", sd)):
        cs = control.ss(s.A, s.B, s.C, s.D, 0 if s.dt is None else s.dt)
        t_o, t_p = median_us(lambda s=s: hinf_norm(s), lambda cs=cs: control.linfnorm(cs),
                             loops=50, repeats=7)  # fmt: skip
        rows.append(
            {
                "name": f"hinf_norm {name} (10 states, 3x3, D != 0)",
                "rotorlab_us": t_o,
                "peer": "control.linfnorm",
                "peer_us": t_p,
                "ratio": t_o / t_p,
                "rotorlab_value": hinf_norm(s).value,
                "peer_value": float(control.linfnorm(cs)[0]),
            }
        )
    P = generalized(rng, 6, 2, 2)
    Pc = control.ss(P.A, P.B, P.C, P.D)
    t_o, t_p = median_us(
        lambda: hinf_output_feedback(P, ny=2, nu=2),
        lambda: control.hinfsyn(Pc, 2, 2),
        loops=3,
        repeats=5,
        warmup=2,
    )
    rows.append(
        {
            "name": "hinf_output_feedback (6 states, nu = ny = 2)",
            "rotorlab_us": t_o,
            "peer": "control.hinfsyn",
            "peer_us": t_p,
            "ratio": t_o / t_p,
            "rotorlab_value": hinf_output_feedback(P, ny=2, nu=2).gamma,
            "peer_value": float(control.hinfsyn(Pc, 2, 2)[2]),
        }
    )
    # discrete: the plant above, mapped by z = (1 + s) / (1 - s)
    Pdc = control.sample_system(Pc, 2.0, method="bilinear")
    Pd = StateSpace(Pdc.A, Pdc.B, Pdc.C, Pdc.D, dt=0.01)
    t_o, t_p = median_us(
        lambda: hinf_output_feedback(Pd, ny=2, nu=2),
        lambda: control.hinfsyn(Pc, 2, 2),
        loops=3,
        repeats=5,
        warmup=2,
    )
    rows.append(
        {
            "name": "hinf_output_feedback discrete (6 states, nu = ny = 2)",
            "rotorlab_us": t_o,
            "peer": "control.hinfsyn (bilinear equivalent)",
            "peer_us": t_p,
            "ratio": t_o / t_p,
            "rotorlab_value": hinf_output_feedback(Pd, ny=2, nu=2).gamma,
            "peer_value": float(control.hinfsyn(Pc, 2, 2)[2]),
        }
    )
    g_fix = 1.1 * hinf_output_feedback(Pd, ny=2, nu=2).gamma
    n, m, p = Pd.nstates, Pd.ninputs, Pd.noutputs

    def sb10dd() -> tuple[Any, ...]:
        return slycot.sb10dd(n, m, p, 2, 2, g_fix, Pd.A, Pd.B, Pd.C, Pd.D)

    def sb10dd_norm() -> float:
        out = sb10dd()
        K = control.ss(out[1], out[2], out[3], out[4], 0.01)
        return float(control.linfnorm(control.ss(Pd.A, Pd.B, Pd.C, Pd.D, 0.01).lft(K))[0])

    t_o, t_p = median_us(
        lambda: hinf_output_feedback(Pd, ny=2, nu=2, gamma=g_fix), sb10dd, loops=5, repeats=5,
        warmup=2,
    )  # fmt: skip
    rows.append(
        {
            "name": "hinf_output_feedback discrete, fixed gamma (closed-loop norms)",
            "rotorlab_us": t_o,
            "peer": "slycot.sb10dd",
            "peer_us": t_p,
            "ratio": t_o / t_p,
            "rotorlab_value": hinf_output_feedback(Pd, ny=2, nu=2, gamma=g_fix).closed_loop_norm,
            "peer_value": sb10dd_norm(),
        }
    )
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps({"area": "hinf", "machine": WHERE, "rows": rows}, indent=2))
    width = max(len(r["name"]) for r in rows)
    pw = max(len(r["peer"]) for r in rows)
    print(f"{'benchmark':<{width}}  rotorlab µs  {'peer':<{pw}}  peer µs  ratio  values")
    for r in rows:
        print(
            f"{r['name']:<{width}}  {r['rotorlab_us']:11.1f}  {r['peer']:<{pw}}  "
            f"{r['peer_us']:8.1f}  {r['ratio']:5.2f}  {r['rotorlab_value']:.8g} / "
            f"{r['peer_value']:.8g}"
        )
    print(f"machine: {WHERE}")


if __name__ == "__main__":
    main()
