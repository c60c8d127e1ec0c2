"""The generated C MPC (condensed box QP, active-set polish on accelerated projected
gradient) against the Python MPC law (DAQP) on recorded 002 pendulum trajectories.

Tolerance (double): the harness's 1e-12 relative to ``|u| + max |u|``. Both solvers stop
on the same test: a working set is accepted when its reduced KKT solution is primal
feasible to primal_tol = 1e-9 and its multipliers have the right sign to dual_tol
(DAQP 1e-12). When both accept the same working set they solve the same linear system,
so they differ by rounding only: cond(H) <= 65 on these designs times nz = 10 times
2.2e-16 is 1.4e-13 < 1e-12. (Were the accepted sets to differ, the gap would be bounded
by primal_tol times |H_FF^-1 H_FA|, ~1e-9; the recordings below show it does not
happen.) Float: 1e-5, float32 rounding (6e-8) times cond(H) = 65 leaves a factor 2.
"""

import copy
import shutil

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotorlab.codegen import CompiledLaw, build, excitation, generate_c, record, run
from rotorlab.codegen.emitters.mpc import mpc_iteration_cap
from rotorlab.codegen.harness import write_test
from rotorlab.design import mpc
from rotorlab.errors import InvalidOptionError
from rotorlab.laws import MPC
from rotorlab.linear import StateSpace
from rotorlab.scenarios import pendulum as pend

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")

# (equilibrium, task, push amplitude N m): 002 cases at down-up and up-up with pushes on
# the second arm large enough to make |u| <= 1 active while the MPC still recovers
CASES = [("down-up", "track", 0.008), ("up-up", "regulate", 0.007), ("down-up", "regulate", 0.005)]


def pendulum_recording(eq: str, task: str, amp: float):
    c = copy.deepcopy(pend.load_config())
    c["disturbance"]["amplitudes"] = [amp, -amp]
    res = pend.run_pendulum("mpc", eq, task, estimator="none", latency=False, cfg=c)
    assert res.result.outcome.status == "completed"
    law = res.law  # without an estimator the law is the MPC itself
    y = np.array(res.result.y, dtype=float)
    for j, k in enumerate((100, 350, 600)):  # NaN, +inf, -inf in the state: held output
        y[k, j % 4] = (np.nan, np.inf, -np.inf)[j]
    return law, record(law, y, res.result.r)


@pytest.fixture(scope="module")
def recordings():
    return {case: pendulum_recording(*case) for case in CASES}


@pytest.mark.parametrize("case", CASES)
def test_pendulum_mpc_matches_python_double(case, recordings, tmp_path):
    law, rec = recordings[case]
    saturated = int(np.sum(np.abs(rec.u) >= 1.0 - 1e-12))
    assert saturated >= 10  # |u| <= 1 is active on the recording
    assert np.all(np.abs(rec.u) <= 1.0 + 1e-9)  # DAQP's primal_tol on the bound
    assert rec.fault.sum() == 3
    gen = generate_c(law, "mpc", out_dir=tmp_path, recording=rec)
    res = run(build(gen))
    assert (res.passed, res.failed, res.returncode) == (len(rec.u), 0, 0), res.output


def test_pendulum_mpc_float_and_sanitizers(recordings, tmp_path):
    law, rec = recordings[CASES[0]]
    gen = generate_c(law, "mpcf", scalar="float", out_dir=tmp_path / "f", recording=rec)
    res = run(build(gen))
    assert (res.passed, res.failed) == (len(rec.u), 0), res.output
    gen = generate_c(law, "mpc", out_dir=tmp_path / "d", recording=rec)
    asan = build(
        gen,
        extra=["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g"],
        output="test_asan",
    )
    res = run(asan)
    assert (res.passed, res.failed, res.returncode) == (len(rec.u), 0, 0), res.output
    if shutil.which("clang") is not None:
        res = run(build(gen, cc="clang", output="test_clang"))
        assert res.failed == 0, res.output
    if shutil.which("valgrind") is not None:
        res = run(build(gen), wrapper=["valgrind", "-q", "--error-exitcode=9"])
        assert (res.passed, res.failed, res.returncode) == (len(rec.u), 0, 0), res.output


def pendulum_mpc(**kw):
    setup = pend.pendulum_setup("down-up")
    Q, R, _ = pend.weights(pend.load_config(), "mpc", "down-up", "regulate")
    d = mpc(setup.sys, Q, R, 10, u_min=-1.0, u_max=1.0, tracked=["alpha"], **kw)
    return MPC(d, x_eq=setup.x_eq), setup


def test_target_outside_bounds_is_fault_3_and_holds(tmp_path):
    law, setup = pendulum_mpc()
    cl = CompiledLaw(law, "mpc", build_dir=tmp_path)
    s = cl.init()
    x = setup.x_eq + np.array([0.05, 0.01, 0.0, 0.0])
    u1, s = cl.step(s, x, np.array([0.0]))
    u_py, _ = law.step(law.init(), x, np.array([0.0]))
    # one QP from a cold start: same tolerance argument as the module docstring
    assert abs(u1[0] - u_py[0]) <= 1e-12 * (abs(u_py[0]) + 1.0)
    # u_r = 0.266 (r - alpha_eq) > 1 beyond 3.76 rad: the Python law solves its target QP
    u2, s2 = cl.step(s, x, np.array([10.0]))
    assert cl.fault(s2) == 3 and u2[0] == u1[0]


def test_unsupported_designs_are_refused(tmp_path):
    for kw in (
        {"du_min": -0.1, "du_max": 0.1},
        {"x_min": [-1.0, -np.inf, -np.inf, -np.inf]},
        {"prestabilize": True},
    ):
        law, _ = pendulum_mpc(**kw)
        with pytest.raises(InvalidOptionError, match="box-constrained"):
            generate_c(law, "mpc", out_dir=tmp_path, steps=5)


def test_one_sided_bounds_and_rate_weight(tmp_path):
    """u >= -0.1 only, an input-rate weight (u_prev enters f) and a 2-input plant."""
    rng = np.random.default_rng(3)
    A = np.array([[1.1, 0.1, 0.0], [0.0, 0.9, 0.2], [0.0, 0.0, 0.8]])
    sys_ = StateSpace(A, rng.normal(size=(3, 2)), np.eye(3), None, 0.1)
    d = mpc(
        sys_,
        np.eye(3),
        np.eye(2),
        5,
        u_min=[-0.1, -0.1],
        R_rate=0.3 * np.eye(2),
        tracked=[sys_.outputs[0]],
    )
    law = MPC(d)
    T = 400
    x, y, r = np.array([2.0, -1.0, 1.0]), np.zeros((T, 3)), np.zeros((T, 1))
    s = law.init()
    for k in range(T):
        r[k] = 2.0 * np.sign(np.sin(0.05 * k))
        y[k] = x
        u, s = law.step(s, x, r[k])
        x = A @ x + sys_.B @ u
    rec = record(law, y, r)
    assert np.sum(np.isclose(rec.u, -0.1)) >= 10  # the lower bound is active
    res = run(build(generate_c(law, "mpc2", out_dir=tmp_path, recording=rec)))
    assert (res.passed, res.failed) == (T, 0), res.output


def test_iteration_cap_formula():
    # kappa = 64: ceil(8 (2 ln 1e10 + ln 65)) = ceil(8 * 50.226) = 402
    assert mpc_iteration_cap(np.diag([1.0, 64.0])) == 402
    assert mpc_iteration_cap(np.eye(3)) == 47  # ceil(46.05 + 0.69)


@settings(max_examples=8, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(1, 5),
    m=st.integers(1, 2),
    horizon=st.integers(2, 8),
)
def test_random_box_mpc_matches(seed, n, m, horizon, tmp_path_factory):
    """Random plants (stable or mildly unstable), horizons and input bounds on random
    piecewise-constant states (cold and warm QP starts, bounds active): generate,
    compile, match."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    A *= rng.uniform(0.5, 1.1) / max(abs(np.linalg.eigvals(A)))
    sys_ = StateSpace(A, rng.normal(size=(n, m)), np.eye(n), None, 0.1)
    umax = rng.uniform(0.05, 0.5, size=m)
    d = mpc(
        sys_,
        np.eye(n),
        0.1 * np.eye(m),
        horizon,
        u_min=-umax,
        u_max=umax,
        tracked=[sys_.outputs[0]],
        prestabilize=False,
    )
    law = MPC(d)
    Y, R = excitation(law, 300, rng)  # held random state levels (warm starts) and jumps
    Y = 5.0 * Y  # large states: the bounds bind
    # references whose target input is inside the bounds (else the C holds with fault 3)
    ur = np.abs(R @ d.target.Zy[n:].T).max(axis=0)
    R = R * min(1.0, 0.8 * float(np.min(umax / np.maximum(ur, 1e-300))))
    assert all(d.target.admissible(d.target.unconstrained(r)) for r in R)
    rec = record(law, Y, R)
    assert np.mean(np.isclose(np.abs(rec.u), umax)) > 0.0  # some bound is active
    gen = generate_c(law, "rmpc", out_dir=tmp_path_factory.mktemp("rmpc"), recording=rec)
    # rounding bound of the module docstring for this design: 10 nz cond(H) eps, at
    # least the harness's 1e-12
    tol = max(1e-12, 10.0 * d.condensed.nz * np.linalg.cond(d.condensed.H) * 2.2e-16)
    write_test(gen, rec, rtol=tol)
    res = run(build(gen))
    assert (res.passed, res.failed) == (300, 0), res.output
