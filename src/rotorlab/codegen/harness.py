"""Compile-and-compare harness: record the Python law, embed the vectors, build, run.

``record(law, Y, R)`` runs the Python law over the inputs with the fault rule of the
generated C (a step with a non-finite input holds the last valid output and leaves the
state unchanged). ``write_test`` embeds inputs and expected outputs in
``test_<name>.c``, which prints exactly ``N passed, N failed`` and exits non-zero on a
mismatch. A step passes when every output satisfies
``|u_C - u_py| <= rtol * (|u_py| + scale)``, ``scale`` being the largest ``|u_py|`` of
that output over the recording (so an output crossing zero is judged against its own
size), and the C fault flag equals the expected one. ``rtol`` is 1e-12 for double and
1e-5 for float.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rotorlab.codegen.generator import GeneratedC, safe_output
from rotorlab.codegen.registry import emitter_for, find_emitter
from rotorlab.codegen.stimuli import levels
from rotorlab.errors import DimensionError
from rotorlab.linear import StateSpace
from rotorlab.rotation import qconj, qmul, qnormalize, qrotate

__all__ = [
    "CFLAGS",
    "Recording",
    "TestRun",
    "build",
    "excitation",
    "record",
    "roundoff_sensitivity",
    "run",
    "write_quaternion_test",
    "write_test",
]

CFLAGS = ("-std=c89", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2")
RTOL = {"double": 1e-12, "float": 1e-5}


@dataclass(frozen=True)
class Recording:
    """Reference run of a Python law: y (T, ny), r (T, nr), outputs u (T, nu), faults (T,)."""

    y: np.ndarray
    r: np.ndarray
    u: np.ndarray
    fault: np.ndarray

    def __post_init__(self) -> None:
        T = self.y.shape[0]
        if not (self.r.shape[0] == self.u.shape[0] == self.fault.shape[0] == T):
            raise DimensionError("y, r, u and fault of a Recording need the same number of steps.")


@dataclass(frozen=True)
class TestRun:
    """Result of running a generated test program."""

    passed: int
    failed: int
    returncode: int
    output: str


def record(law: Any, y: np.ndarray, r: np.ndarray) -> Recording:
    """Run the Python ``law`` over ``y`` (T, ny) and ``r`` (T, nr) with the C fault rule."""
    y = np.asarray(y, dtype=float)
    r = np.asarray(r, dtype=float).reshape(y.shape[0], -1)
    em = find_emitter(law)
    s = law.init()
    hold = safe_output(law)
    us, faults = [], []
    for k in range(y.shape[0]):
        finite = bool(np.all(np.isfinite(y[k])) and np.all(np.isfinite(r[k])))
        if not finite or (em is not None and em.input_fault(y[k], r[k])):
            us.append(hold.copy())
            faults.append(1)
            continue
        u, s = law.step(s, y[k], r[k])
        hold = np.array(u, dtype=float).ravel()
        us.append(hold.copy())
        faults.append(0)
    return Recording(y, r, np.array(us), np.array(faults, dtype=int))


def roundoff_sensitivity(law: Any, rec: Recording) -> float:
    """How much the Python law's outputs move when every input moves by one ulp.

    Re-runs ``law`` on ``nextafter(y, inf)`` and returns the largest
    ``|u' - u| / (|u| + scale)`` (the test programs' error measure). A law that
    amplifies a one-ulp input change to more than ``rtol`` on this recording cannot be
    matched to ``rtol`` by any second implementation (a different summation order is a
    change of the same size); compare such a law on a better-conditioned recording.
    """
    y = np.where(np.isfinite(rec.y), np.nextafter(rec.y, np.inf), rec.y)  # faults stay faults
    moved = record(law, y, rec.r)
    scale = np.max(np.abs(rec.u), axis=0) if len(rec.u) else np.zeros(rec.u.shape[1])
    den = np.abs(rec.u) + scale
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.where(den > 0, np.abs(moved.u - rec.u) / den, 0.0)
    return float(np.max(rel)) if rel.size else 0.0


def excitation(
    law: Any,
    steps: int,
    rng: np.random.Generator,
    *,
    faults: int = 3,
    plant: StateSpace | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Default reference inputs (Y, R) for ``law`` over ``steps`` steps.

    The law's emitter chooses them (:meth:`rotorlab.codegen.registry.Emitter.excitation`):
    an output feedback runs in closed loop with its estimator's linear model (or with
    ``plant``, a discrete StateSpace of the estimator's deviation variables, for an
    estimator without one), plus small process and measurement noise, so the loop is
    stable by separation; a controller given a discrete ``plant`` runs in closed loop
    with it (``y = x``); the tilt correction gets unit quaternions; other laws get
    piecewise-constant random levels with noise (an estimator is a stable filter of
    bounded inputs; a nonlinear law is better tested on a recording of its own loop).
    ``faults`` steps get a NaN or an infinity in one input.
    """
    T = int(steps)
    em = emitter_for(law)
    ny, nr, _ = em.sizes()
    got = em.excitation(T, rng, plant)
    if got is None:
        Y = levels(rng, T, ny, 1.0, 50)
        R = levels(rng, T, nr, 1.0, 300)
    else:
        Y, R = got
    for j, k in enumerate(rng.choice(np.arange(1, T), size=min(faults, T - 1), replace=False)):
        Y[k, rng.integers(ny)] = (np.nan, np.inf, -np.inf)[j % 3]
    return Y, R


def _c_rows(a: np.ndarray) -> str:
    """A C initializer of the finite entries (non-finite ones written as 0, see _bad)."""
    flat = []
    for v in np.asarray(a, dtype=float).ravel():
        t = repr(float(v)) if np.isfinite(v) else "0.0"
        flat.append(t if ("." in t or "e" in t) else t + ".0")
    flat = flat or ["0.0"]
    return "{\n" + ",\n".join(", ".join(flat[i : i + 6]) for i in range(0, len(flat), 6)) + "\n}"


def _c_ints(a: np.ndarray) -> str:
    flat = [str(int(v)) for v in np.asarray(a).ravel()] or ["0"]
    return "{\n" + ",\n".join(", ".join(flat[i : i + 20]) for i in range(0, len(flat), 20)) + "\n}"


def _bad(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices of the non-finite entries and their kind (1 NaN, 2 +inf, 3 -inf)."""
    flat = np.asarray(a, dtype=float).ravel()
    idx = np.flatnonzero(~np.isfinite(flat))
    kind = np.where(np.isnan(flat[idx]), 1, np.where(flat[idx] > 0, 2, 3))
    return idx, kind


def write_test(gen: GeneratedC, rec: Recording, *, rtol: float | None = None) -> Path:
    """Write ``test_<prefix>.c`` comparing the generated law with ``rec``."""
    P, U = gen.prefix, gen.prefix.upper()
    T = rec.y.shape[0]
    if rec.y.shape[1] != gen.ny or rec.u.shape[1] != gen.nu or rec.r.shape[1] != gen.nr:
        raise DimensionError(
            f"the recording has sizes y {rec.y.shape[1]}, r {rec.r.shape[1]}, u {rec.u.shape[1]} "
            f"but the law has {gen.ny}, {gen.nr}, {gen.nu}."
        )
    tol = RTOL[gen.scalar] if rtol is None else float(rtol)
    scale = np.max(np.abs(rec.u), axis=0) if T else np.zeros(gen.nu)
    nr = max(gen.nr, 1)
    R = rec.r if gen.nr else np.zeros((T, 1))
    if not np.all(np.isfinite(R)):
        raise DimensionError("non-finite references are not embedded; put faults in y.")
    bad_idx, bad_kind = _bad(rec.y)
    nbad = max(len(bad_idx), 1)
    if not len(bad_idx):
        bad_idx, bad_kind = np.array([-1]), np.array([0])
    text = f"""/* test_{P}.c: reference vectors recorded from the Python law (rotorlab). */
#include <stdio.h>
#include <math.h>
#include "{P}.h"

#define T_STEPS {T}
#define T_NR {nr}
#define T_RTOL {tol!r}
#define T_NBAD {nbad}

static double t_y[T_STEPS * {U}_NY];
static double t_r[T_STEPS * T_NR];
static const double t_y_ref[T_STEPS * {U}_NY] = {_c_rows(rec.y)};
static const double t_r_ref[T_STEPS * T_NR] = {_c_rows(R)};
static const double t_u_ref[T_STEPS * {U}_NU] = {_c_rows(rec.u)};
static const int t_fault[T_STEPS] = {_c_ints(rec.fault)};
static const long t_bad_idx[T_NBAD] = {_c_ints(bad_idx)};
static const int t_bad_kind[T_NBAD] = {_c_ints(bad_kind)};
static const double t_scale[{U}_NU] = {_c_rows(scale)};

int main(void)
{{
    {P}_state s;
    {P}_scalar y[{U}_NY];
    {P}_scalar r[T_NR];
    {P}_scalar u[{U}_NU];
    int k;
    int i;
    int ok;
    int passed;
    int failed;
    double err;
    double inf;
    inf = HUGE_VAL;
    for (k = 0; k < T_STEPS * {U}_NY; ++k) {{ t_y[k] = t_y_ref[k]; }}
    for (k = 0; k < T_STEPS * T_NR; ++k) {{ t_r[k] = t_r_ref[k]; }}
    /* non-finite inputs are set at run time (C89 has no NaN literal; HUGE_VAL is inf) */
    for (k = 0; k < T_NBAD; ++k) {{
        if (t_bad_idx[k] >= 0) {{
            t_y[t_bad_idx[k]] = t_bad_kind[k] == 1 ? inf - inf : (t_bad_kind[k] == 2 ? inf : -inf);
        }}
    }}
    passed = 0;
    failed = 0;
    {P}_init(&s);
    for (k = 0; k < T_STEPS; ++k) {{
        for (i = 0; i < {U}_NY; ++i) {{ y[i] = ({P}_scalar)t_y[k * {U}_NY + i]; }}
        for (i = 0; i < T_NR; ++i) {{ r[i] = ({P}_scalar)t_r[k * T_NR + i]; }}
        {P}_step(&s, y, r, u);
        ok = (s.fault == t_fault[k]);
        for (i = 0; i < {U}_NU; ++i) {{
            err = fabs((double)u[i] - t_u_ref[k * {U}_NU + i]);
            if (!(err <= T_RTOL * (fabs(t_u_ref[k * {U}_NU + i]) + t_scale[i]))) {{ ok = 0; }}
        }}
        if (ok) {{ ++passed; }} else {{
            if (failed < 5) {{
                fprintf(stderr, "step %d: fault %d (expected %d)\\n", k, s.fault, t_fault[k]);
                for (i = 0; i < {U}_NU; ++i) {{
                    fprintf(stderr, "  u[%d] = %.17g, expected %.17g\\n", i, (double)u[i],
                            t_u_ref[k * {U}_NU + i]);
                }}
            }}
            ++failed;
        }}
    }}
    printf("%d passed, %d failed\\n", passed, failed);
    return failed ? 1 : 0;
}}
"""
    path = gen.directory / f"test_{P}.c"
    path.write_text(text, encoding="ascii")
    return path


def write_quaternion_test(gen: GeneratedC, *, rng: np.random.Generator, cases: int = 500) -> Path:
    """Write ``test_<prefix>.c`` for the quaternion helpers (random cases vs rotorlab.rotation)."""
    P = gen.prefix
    p = rng.standard_normal((cases, 4))
    q = qnormalize(rng.standard_normal((cases, 4)))
    v = rng.standard_normal((cases, 3))
    p[0] = 0.0  # the zero quaternion: normalize must return the identity and 1
    nrm = np.array([qnormalize(a) if np.any(a) else [1.0, 0, 0, 0] for a in p])
    ref = np.hstack([qmul(p, q), qconj(p), qrotate(q, v), nrm])
    tol = RTOL[gen.scalar]
    text = f"""/* test_{P}.c: quaternion helpers against rotorlab.rotation (recorded). */
#include <stdio.h>
#include <math.h>
#include "{P}.h"

#define T_CASES {cases}
#define T_RTOL {tol!r}

static const double t_in[T_CASES * 11] = {_c_rows(np.hstack([p, q, v]))};
static const double t_ref[T_CASES * 15] = {_c_rows(ref)};

static int t_close(double got, double want)
{{
    return fabs(got - want) <= T_RTOL * (fabs(want) + 1.0);
}}

int main(void)
{{
    {P}_scalar p[4];
    {P}_scalar q[4];
    {P}_scalar v[3];
    {P}_scalar out[15];
    int k;
    int i;
    int ok;
    int rc;
    int passed;
    int failed;
    passed = 0;
    failed = 0;
    for (k = 0; k < T_CASES; ++k) {{
        for (i = 0; i < 4; ++i) {{
            p[i] = ({P}_scalar)t_in[k * 11 + i];
            q[i] = ({P}_scalar)t_in[k * 11 + 4 + i];
        }}
        for (i = 0; i < 3; ++i) {{ v[i] = ({P}_scalar)t_in[k * 11 + 8 + i]; }}
        {P}_qmul(p, q, out);
        {P}_qconj(p, out + 4);
        {P}_qrotate(q, v, out + 8);
        rc = {P}_qnormalize(p, out + 11);
        ok = (rc == (k == 0));
        for (i = 0; i < 15; ++i) {{
            if (!t_close((double)out[i], t_ref[k * 15 + i])) {{ ok = 0; }}
        }}
        if (ok) {{ ++passed; }} else {{ ++failed; }}
    }}
    printf("%d passed, %d failed\\n", passed, failed);
    return failed ? 1 : 0;
}}
"""
    path = gen.directory / f"test_{P}.c"
    path.write_text(text, encoding="ascii")
    return path


def build(
    gen: GeneratedC,
    *,
    cc: str = "gcc",
    flags: Sequence[str] = CFLAGS,
    extra: Sequence[str] = (),
    output: str | None = None,
) -> Path:
    """Compile the test program of ``gen``; raises RuntimeError with the compiler's output."""
    if shutil.which(cc) is None:
        raise FileNotFoundError(f"C compiler {cc!r} not found; install it or pass cc=...")
    if gen.test is None:
        raise DimensionError("this GeneratedC has no test program; use generate_c().")
    exe = gen.directory / (output or f"test_{gen.prefix}")
    cmd = [cc, *flags, *extra, "-o", str(exe), str(gen.test), str(gen.source), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise RuntimeError(f"compilation failed ({' '.join(cmd)}):\n{res.stderr}")
    return exe


_RESULT = re.compile(r"^(\d+) passed, (\d+) failed$")


def run(exe: Path, *, wrapper: Sequence[str] = (), timeout: float = 120.0) -> TestRun:
    """Run a test program (optionally under ``wrapper``, e.g. valgrind) and parse its result."""
    res = subprocess.run(
        [*wrapper, str(exe)], capture_output=True, text=True, timeout=timeout, check=False
    )
    lines = res.stdout.strip().splitlines()
    m = _RESULT.match(lines[-1]) if lines else None
    if m is None:
        raise RuntimeError(f"unexpected test output {res.stdout!r}, stderr {res.stderr[-2000:]!r}")
    return TestRun(int(m.group(1)), int(m.group(2)), res.returncode, res.stdout + res.stderr)
