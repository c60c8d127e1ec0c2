"""Generated C89 laws compiled with gcc and compared with the Python laws step by step.

Every test program embeds thousands of recorded steps (with saturation, anti-windup and
injected NaN/inf inputs) and prints ``N passed, N failed``. Tolerances (set in the
harness, relative to ``|u| + max |u|`` of the channel): double 1e-12, a few hundred
roundings of a different summation order at 1.1e-16 each, amplified by the stable
recursions; float 1e-5, float32 parameters and state (6e-8 per rounding) through the same
recursions.
"""

import re
import shutil
import subprocess

import numpy as np
import pytest

from rotorlab.codegen import (
    QuaternionHelpers,
    Recording,
    build,
    excitation,
    generate_c,
    record,
    run,
)
from rotorlab.design import kalman, lqi, lqr
from rotorlab.laws import (
    PID,
    IntegralStateFeedback,
    KalmanFilter,
    MedianFilter,
    Observer,
    OutputFeedback,
    StateFeedback,
    SteadyStateKalman,
    TiltCorrection,
)
from rotorlab.linear import StateSpace
from rotorlab.rotation import from_euler

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")

STEPS = 2000


def plant(D: bool = False) -> StateSpace:
    """A 4-state, 2-input, 3-output discrete plant (two lightly damped masses), dt = 0.05 s."""
    dt = 0.05
    Ac = np.array([[0, 1, 0, 0], [-2, -0.2, 1, 0], [0, 0, 0, 1], [1, 0, -1, -0.1]], float)
    Bc = np.array([[0, 0], [1, 0], [0, 0], [0, 1]], float)
    C = np.array([[1, 0, 0, 0], [0, 0, 1, 0], [0, 1, 0, 0]], float)
    Dm = np.array([[0, 0], [0, 0], [0.1, 0]]) if D else np.zeros((3, 2))
    cont = StateSpace(Ac, Bc, C, Dm, states=["p1", "v1", "p2", "v2"], inputs=["f1", "f2"])
    return cont.discretize(dt)


def laws() -> dict:
    s, sd = plant(), plant(D=True)
    K = lqr(s, np.eye(4), np.eye(2)).K
    lq = lqi(s, np.diag([1, 1, 1, 1, 5, 5]), np.eye(2), outputs=["y0", "y1"])
    kd = kalman(s, 0.01 * np.eye(4), 0.1 * np.eye(3))
    kdd = kalman(sd, 0.01 * np.eye(4), 0.1 * np.eye(3))
    lim = {"u_min": [-0.6, -np.inf], "u_max": [0.5, 0.7]}

    def lqi_law(mode: str, **kw) -> IntegralStateFeedback:
        return IntegralStateFeedback.from_system(
            s, lq.Kx, lq.Kz, ["y0", "y1"], anti_windup=mode, **lim, **kw
        )

    kf = KalmanFilter(sd, 0.01 * np.eye(4), 0.1 * np.eye(3), np.eye(4))
    return {
        "sf": StateFeedback(
            K, x_eq=[0.1, 0, -0.2, 0], u_eq=[0.05, -0.1], Nu=np.eye(2), Nx=np.ones((4, 2)), **lim
        ),
        "lqi_none": lqi_law("none"),
        "lqi_clamp": lqi_law("clamping"),
        "lqi_back": IntegralStateFeedback(
            lq.Kx,
            lq.Kz,
            s.C[:2],
            [[0.1, 0], [0, 0.2]],
            y_eq=[0.3, -0.1],
            anti_windup="back-calculation",
            **lim,
        ),
        "pid_clamp": PID(
            [2, 1],
            [1, 0.5],
            [0.1, 0.2],
            0.05,
            Tf=0.02,
            b=0.8,
            c=0.5,
            u_min=-1,
            u_max=1,
            anti_windup="clamping",
        ),
        "pid_back": PID(2, 1, 0.1, 0.05, N=20, u_max=0.8, anti_windup="back-calculation", Tt=0.2),
        "obs_pred": Observer(sd, kdd.L),
        "obs_cur": Observer(sd, kdd.M, form="current"),
        "ssk_cur": SteadyStateKalman(s, kd.L, kd.M),
        "ssk_pred": SteadyStateKalman(sd, kdd.L, form="predictor"),
        "kf_cur": kf,
        "kf_pred": KalmanFilter(sd, 0.01 * np.eye(4), 0.1 * np.eye(3), np.eye(4), form="predictor"),
        "lqg": OutputFeedback(lqi_law("clamping"), SteadyStateKalman(s, kd.L, kd.M)),
        "lqg_meas": OutputFeedback(
            IntegralStateFeedback.from_system(
                sd, lq.Kx, lq.Kz, ["y0", "y1"], anti_windup="back-calculation", **lim
            ),
            KalmanFilter(sd, 0.01 * np.eye(4), 0.1 * np.eye(3), np.eye(4), form="predictor"),
            integrate="measurement",
        ),
        "sf_obs": OutputFeedback(StateFeedback(K, Nu=2 * np.eye(2), **lim), Observer(sd, kdd.L)),
        "median": MedianFilter(5, nchannels=2),
        "tilt": TiltCorrection(),
    }


LAWS = laws()
PLANT = plant()


def saturated_fraction(law, rec: Recording) -> float:
    c = getattr(law, "controller", law)
    lo, hi = c.u_min, c.u_max
    return float(np.mean(np.any((rec.u <= lo) | (rec.u >= hi), axis=1)))


FLOAT = ("lqi_clamp", "pid_back", "obs_cur", "kf_cur", "lqg", "lqg_meas", "median", "tilt")
CASES = [(n, "double") for n in sorted(LAWS)] + [(n, "float") for n in FLOAT]


@pytest.mark.parametrize(("name", "scalar"), CASES)
def test_generated_law_matches_python(name, scalar, tmp_path):
    law = LAWS[name]
    rng = np.random.default_rng(7)
    closed = isinstance(law, (StateFeedback, IntegralStateFeedback))
    rec = record(law, *excitation(law, STEPS, rng, plant=PLANT if closed else None))
    assert rec.fault.sum() >= 3  # the injected NaN/inf steps are part of every recording
    if isinstance(getattr(law, "controller", law), (StateFeedback, IntegralStateFeedback, PID)):
        assert 0.02 < saturated_fraction(law, rec) < 0.95  # limits and anti-windup exercised
    gen = generate_c(law, name, scalar=scalar, out_dir=tmp_path, recording=rec)
    res = run(build(gen))
    assert (res.passed, res.failed, res.returncode) == (STEPS, 0, 0), res.output


def test_anti_windup_modes_differ_in_the_recording():
    """The three LQI modes give different commands on the same inputs (so all are tested)."""
    Y, R = excitation(LAWS["lqi_none"], 600, np.random.default_rng(3), plant=PLANT)
    u = {m: record(LAWS[f"lqi_{m}"], Y, R).u for m in ("none", "clamp")}
    assert np.max(np.abs(u["none"] - u["clamp"])) > 0.1


def test_mismatch_is_reported_and_fails(tmp_path):
    law = LAWS["lqi_clamp"]
    rec = record(law, *excitation(law, 300, np.random.default_rng(1)))
    bad = rec.u.copy()
    bad[[10, 20, 30], 0] += 1e-9  # far above the 1e-12 relative tolerance
    gen = generate_c(
        law, "lqi", out_dir=tmp_path, recording=Recording(rec.y, rec.r, bad, rec.fault)
    )
    res = run(build(gen))
    assert (res.passed, res.failed) == (297, 3) and res.returncode == 1


def test_makefile_builds_and_runs(tmp_path):
    gen = generate_c(LAWS["sf"], "sf", out_dir=tmp_path, steps=200)
    out = subprocess.run(
        ["make", "-s", "-C", str(tmp_path), "test"], capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert re.search(r"^200 passed, 0 failed$", out.stdout, re.M)
    lib = subprocess.run(["make", "-s", "-C", str(tmp_path), "lib"], capture_output=True, text=True)
    assert lib.returncode == 0 and (tmp_path / f"lib{gen.prefix}.so").exists()


def test_sanitizers_and_valgrind(tmp_path):
    law = LAWS["lqg_meas"]
    gen = generate_c(law, "lqg", out_dir=tmp_path, steps=400)
    asan = build(
        gen,
        extra=["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g"],
        output="test_asan",
    )
    res = run(asan)
    assert (res.passed, res.failed, res.returncode) == (400, 0, 0), res.output
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed")
    res = run(build(gen), wrapper=["valgrind", "-q", "--error-exitcode=9", "--leak-check=full"])
    assert (res.passed, res.failed, res.returncode) == (400, 0, 0), res.output


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_quaternion_helpers(scalar, tmp_path):
    gen = generate_c(QuaternionHelpers(), "quat", scalar=scalar, out_dir=tmp_path)
    res = run(build(gen))
    assert (res.passed, res.failed) == (500, 0), res.output


def test_tilt_pins_000_example(tmp_path):
    """000 slide 151: z̄ = 1.101718 m at θ = 15°, φ = 20° is the altitude z = 1.000 m."""
    law = TiltCorrection()
    q = from_euler(np.deg2rad(20.0), np.deg2rad(15.0), 0.0)
    Y, R = excitation(law, 100, np.random.default_rng(0))
    Y[50] = [*q, 1.101718]
    rec = record(law, Y, R)
    assert rec.u[50, 0] == pytest.approx(1.000, abs=5e-4)  # 000 prints 3 decimals
    assert rec.fault[Y[:, 4] < 0].all()  # negative slant ranges are refused (held output)
    res = run(build(generate_c(law, "tilt", out_dir=tmp_path, recording=rec)))
    assert (res.passed, res.failed) == (100, 0), res.output


def test_median_rejects_000_sonar_outliers():
    """000: hovering at 1 m, isolated sonar readings of 0 or 5 m do not reach the output."""
    rng = np.random.default_rng(2)
    y = 1.0 + 0.01 * rng.standard_normal(300)
    y[rng.choice(300, 30, replace=False)] = rng.choice([0.0, 5.0], 30)
    y[0] = 1.0
    # isolated outliers only (no two in one window of 5) so the median is never fooled
    for k in range(1, 300):
        if y[k] in (0.0, 5.0) and np.any(np.isin(y[max(0, k - 4) : k], (0.0, 5.0))):
            y[k] = 1.0
    rec = record(MedianFilter(5), y[:, None], np.zeros((300, 0)))
    assert np.all(np.abs(rec.u - 1.0) < 0.05)


def test_kalman_numerical_fault_holds(tmp_path):
    """A non-positive-definite innovation covariance: held output, fault 2, state untouched."""
    gen = generate_c(LAWS["kf_cur"], "kf", out_dir=tmp_path, steps=10)
    main = tmp_path / "fault.c"
    main.write_text(
        '#include <stdio.h>\n#include "kf.h"\n'
        "int main(void)\n{\n    kf_state s;\n    kf_scalar y[3];\n    kf_scalar r[2];\n"
        "    kf_scalar u[4];\n    int i;\n    double p00;\n"
        "    for (i = 0; i < 3; ++i) { y[i] = 0.5; }\n    r[0] = 0.1; r[1] = 0.2;\n"
        "    kf_init(&s);\n    kf_step(&s, y, r, u);\n"
        "    for (i = 0; i < 16; ++i) { s.e_P[i] = -s.e_P[i]; }\n    p00 = s.e_P[0];\n"
        "    kf_step(&s, y, r, u);\n"
        '    printf("%d %lu %d\\n", s.fault, s.nfaults, u[0] == s.hold[0] && s.e_P[0] == p00);\n'
        "    return 0;\n}\n"
    )
    exe = tmp_path / "fault"
    cmd = [
        "gcc",
        "-std=c89",
        "-pedantic",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-o",
        str(exe),
        str(main),
        str(gen.source),
    ]
    subprocess.run(cmd, check=True)
    assert subprocess.run([str(exe)], capture_output=True, text=True).stdout.split() == [
        "2",
        "1",
        "1",
    ]


def test_generated_c_rules(tmp_path):
    """No malloc, no // comments, no mixed declaration-initializers, no recursion."""
    gen = generate_c(LAWS["lqg_meas"], "lqg", out_dir=tmp_path, steps=10)
    src = gen.source.read_text() + gen.header.read_text()
    code = re.sub(r"/\*.*?\*/", " ", src, flags=re.S)
    assert "malloc" not in code and "//" not in code
    # a declaration with "=" other than the static const parameter table
    decl_init = re.findall(r"^\s*(?:int|unsigned|double|float|\w+_scalar)\s+\w+[^;(]*=", code, re.M)
    assert decl_init == []
    defs = re.findall(r"^(?:static )?(?:void|int) (\w+)\([^;]*?\n\{(.*?)\n\}\n", code, re.M | re.S)
    assert len(defs) >= 8
    for f, body in defs:  # no function calls itself (the generator never recurses)
        assert f"{f}(" not in body
