"""Random stable designs (1..20 states) all generate, compile and match the Python law.

Each example draws a discrete plant, designs LQR/LQI and a Kalman filter with
rotorlab.design, composes a law, records it in closed loop with its own model and runs
the generated C (double, tolerance 1e-12 relative to the channel size: see
test_codegen_laws). The default run compiles a handful of laws; the extended sweep is
marked slow.
"""

import shutil

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from rotorlab.codegen import build, excitation, generate_c, record, run
from rotorlab.codegen.harness import roundoff_sensitivity
from rotorlab.design import kalman, lqi, lqr
from rotorlab.errors import RotorlabError
from rotorlab.laws import (
    IntegralStateFeedback,
    KalmanFilter,
    Observer,
    OutputFeedback,
    StateFeedback,
    SteadyStateKalman,
)
from rotorlab.linear import StateSpace

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")

KINDS = ("sf+ssk_current", "lqi+kf_predictor", "sf+observer", "lqi_measured+ssk_predictor", "kf")


def random_law(n: int, m: int, p: int, kind: str, seed: int):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A *= rng.uniform(0.5, 1.02) / max(np.max(np.abs(np.linalg.eigvals(A))), 1e-9)
    sys = StateSpace(A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), dt=0.02)
    kd = kalman(sys, 0.1 * np.eye(n), np.eye(p))
    lim = {"u_min": -rng.uniform(0.5, 2.0), "u_max": rng.uniform(0.5, 2.0)}
    if kind == "kf":
        return KalmanFilter(sys, 0.1 * np.eye(n), np.eye(p), np.eye(n))
    if kind.startswith("sf"):
        K = lqr(sys, np.eye(n), np.eye(m)).K
        est = (
            SteadyStateKalman(sys, kd.L, kd.M) if kind == "sf+ssk_current" else Observer(sys, kd.L)
        )
        return OutputFeedback(StateFeedback(K, Nu=np.ones((m, 1)), **lim), est)
    d = lqi(sys, np.eye(n + 1), np.eye(m), outputs=[sys.outputs[0]])
    ctl = IntegralStateFeedback.from_system(
        sys, d.Kx, d.Kz, [sys.outputs[0]], anti_windup="back-calculation", **lim
    )
    if kind == "lqi+kf_predictor":
        est = KalmanFilter(sys, 0.1 * np.eye(n), np.eye(p), np.eye(n), form="predictor")
        return OutputFeedback(ctl, est)
    est = SteadyStateKalman(sys, kd.L, form="predictor")
    return OutputFeedback(ctl, est, integrate="measurement")


def check(data, tmp_path, steps: int) -> None:
    n = data.draw(st.integers(1, 20), label="states")
    m = data.draw(st.integers(1, min(n, 4)), label="inputs")
    p = data.draw(st.integers(1, min(n, 6)), label="outputs")
    kind = data.draw(st.sampled_from(KINDS), label="kind")
    seed = data.draw(st.integers(0, 2**31), label="seed")
    try:
        law = random_law(n, m, p, kind, seed)
    except RotorlabError:
        assume(False)  # a draw without a valid design (e.g. a tracking zero at z = 1)
    rec = record(law, *excitation(law, steps, np.random.default_rng(seed)))
    assume(np.all(np.isfinite(rec.u)) and np.max(np.abs(rec.u)) < 1e6)  # saturated unstable
    # a draw whose Python law turns a one-ulp input change into more than 1e-13 of output
    # change cannot be matched to 1e-12 by any second implementation (seen: a 13-state
    # LQI + Kalman draw, seed 1, where one ulp moves u by 1.3e-11); such draws are not
    # tests of the C (typical draws: 1e-16 to 1e-14)
    assume(roundoff_sensitivity(law, rec) < 1e-13)
    out = tmp_path / f"law_{seed}"
    res = run(build(generate_c(law, "rnd", out_dir=out, recording=rec)))
    assert (res.passed, res.failed) == (steps, 0), res.output


@settings(
    max_examples=4,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much],
)
@given(data=st.data())
def test_random_laws_generate_compile_match(data, tmp_path):
    check(data, tmp_path, 300)


@pytest.mark.slow
@settings(
    max_examples=20,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much],
)
@given(data=st.data())
def test_random_laws_extended_sweep(data, tmp_path):
    check(data, tmp_path, 2000)
