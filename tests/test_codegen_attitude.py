"""Generated C89 of 000's quaternion attitude loop against the Python laws, step by step.

The laws are built as the EAGLE scenario builds them: LQI on the reduced torque model
(000's weights), the steady-state Kalman filter of the voltage model with gyro biases,
composed in an OutputFeedback limited to [0, 1]. Every recording covers the branches of
the quaternion arithmetic: the reference quaternion's canonicalization (``q_r0 < 0``
before it, with the yaw reference near ±180°), the yaw wrap, the error's and the
innovation's canonicalization (measured ``q`` and ``-q``), attitudes far from identity,
the command limits. Tolerances: the harness's (double 1e-12 relative to ``|u| + max |u|``
of the channel: a few roundings of libm's cos/sin/sqrt against NumPy's, amplified by
gains of at most ~25; float 1e-5: float32 parameters and state, 6e-8 per rounding,
through the same gains).
"""

import functools
import shutil

import numpy as np
import pytest
from scipy.linalg import block_diag

from rotorlab.codegen import (
    CompiledLaw,
    Recording,
    build,
    excitation,
    generate_c,
    record,
    run,
)
from rotorlab.codegen.harness import write_test
from rotorlab.codegen.registry import find_emitter
from rotorlab.codegen.stimuli import levels
from rotorlab.design import kalman, lqi, lqr
from rotorlab.errors import InvalidOptionError
from rotorlab.laws import OutputFeedback, QuaternionAttitudeFeedback, QuaternionKalman
from rotorlab.linear import with_output_disturbance
from rotorlab.models import EagleQuadcopter
from rotorlab.rotation import from_euler, qconj, qmul, qnormalize

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")

STEPS = 500
DT = 0.005
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g"]


def eagle_laws() -> dict:
    """The EAGLE attitude laws (the scenario's recipe), an LQR variant and the LQI with
    the integration gate and the rate feedforward (the options the scenario flies)."""
    m = EagleQuadcopter()
    tq = m.attitude_model().discretize(DT)  # inputs u_x, u_y, u_z
    aug = with_output_disturbance(
        m.attitude_model(inputs="voltage").discretize(DT), ["wx", "wy", "wz"]
    )
    Q = np.diag([400] * 3 + [1] * 3 + [1e-4] * 3)
    d = lqi(tq, block_diag(Q, np.eye(3)), np.eye(3), outputs=["q1", "q2", "q3"])
    kd = kalman(
        aug, np.diag([1e-8] * 3 + [1e-4] * 3 + [1e-2] * 3 + [1e-8] * 3), np.diag([1e-5] * 6)
    )
    pad = np.zeros((3, 3))  # no feedback of the gyro-bias estimates
    lqi_ctl = QuaternionAttitudeFeedback(np.hstack([d.Kx, pad]), DT, Kz=d.Kz)
    lqr_ctl = QuaternionAttitudeFeedback(np.hstack([lqr(tq, Q, np.eye(3)).K, pad]), DT, psi0=3.0)
    gated = QuaternionAttitudeFeedback(
        np.hstack([d.Kx, pad]),
        DT,
        Kz=d.Kz,
        integrate_within=np.deg2rad(3.0),
        rate_feedforward=True,
        psi0=-3.0,
    )
    est = QuaternionKalman(aug, kd.M)
    return {
        "loop": OutputFeedback(lqi_ctl, est, u_min=0.0, u_max=1.0),
        "loop_ff": OutputFeedback(gated, est, u_min=0.0, u_max=1.0),
        "lqi": lqi_ctl,
        "lqi_ff": gated,
        "lqr": lqr_ctl,
        "kalman": est,
    }


def kind(name: str) -> str:
    """ "loop", "controller" or "estimator"."""
    law = LAWS[name]
    if isinstance(law, OutputFeedback):
        return "loop"
    return "estimator" if isinstance(law, QuaternionKalman) else "controller"


LAWS = eagle_laws()


def closed_loop(law: OutputFeedback, T: int, rng: np.random.Generator):
    """(Y, R) of ``law`` flying the estimator's own model lifted to the full quaternion.

    The true attitude starts at roll 0.3, pitch -0.2, yaw 3.0 rad (far from the estimate's
    identity); ``q+ = q ⊗ (1, Aq x_rest + Bq u)`` normalized, ``x_rest+ = Ar x_rest + Br
    u`` plus noise 1e-4, gyro biases 0.02 rad/s. Measured: the attitude with a random
    sign (q or -q) and noise 1e-4, the gyros ``C_rest x_rest`` plus noise 1e-4. Sticks:
    roll and pitch levels of 0.3 rad, throttle 0.56 plus levels of 0.02, a yaw rate that
    keeps ψ_r near ±180° for the first half (steps of ~0.03 rad across the wrap), then
    levels of 0.5 rad/s (the loop settles: errors inside a gate of a few degrees). Near
    180° of yaw the canonical ``q_r`` changes sign as ``ψ_r`` wraps while the estimate's
    sign is continuous: both branches of the error's canonicalization.
    """
    Aq, Ar, Bq, Br, C, _ = law.estimator.parts()
    q = from_euler(0.3, -0.2, 3.0)
    xr = np.zeros(Ar.shape[0])
    xr[-3:] = 0.02
    R = np.zeros((T, 4))
    R[:, :2] = levels(rng, T, 2, 0.3, 80)
    R[:, 3] = 0.56 + levels(rng, T, 1, 0.02, 80)[:, 0]
    free = levels(rng, T, 1, 0.5, 100)[:, 0]
    Y = np.zeros((T, law.nin))
    s = law.init()
    for k in range(T):
        psi = s.controller[0]
        if k < T // 2:
            off = np.pi - psi if psi >= 0.0 else -np.pi - psi
            R[k, 2] = (0.3 * off + 0.03 * rng.standard_normal()) / DT
        else:
            R[k, 2] = free[k]
        sign = -1.0 if rng.random() < 0.4 else 1.0
        Y[k, :4] = sign * q + 1e-4 * rng.standard_normal(4)
        Y[k, 4:] = C @ xr + 1e-4 * rng.standard_normal(C.shape[0])
        u, s = law.step(s, Y[k], R[k])
        q = qnormalize(qmul(q, np.r_[1.0, Aq @ xr + Bq @ u]))
        xr = Ar @ xr + Br @ u + 1e-4 * rng.standard_normal(xr.size)
    return Y, R


@functools.cache
def inputs(name: str, T: int = STEPS) -> tuple[np.ndarray, np.ndarray]:
    """The test inputs of each law (read-only): the closed loop for the compositions, the
    emitters' own excitation for the parts; plus three inserted steps with a NaN or an
    infinity (fault 1: held, state unchanged), inserted rather than overwritten so that
    the run stays in step with the inputs drawn for it (the yaw reference integrates)."""
    law = LAWS[name]
    rng = np.random.default_rng(5)
    if kind(name) == "loop":
        Y, R = closed_loop(law, T - 3, rng)
    else:
        Y, R = excitation(law, T - 3, rng, faults=0)
    at = [T // 6, T // 2, 5 * T // 6]
    bad = Y[at].copy()
    bad[[0, 1, 2], [0, 5, 2]] = [np.nan, np.inf, -np.inf]
    Y, R = np.insert(Y, at, bad, axis=0), np.insert(R, at, R[at], axis=0)
    for a in (Y, R):
        a.setflags(write=False)
    return Y, R


@functools.cache
def recording(name: str, T: int = STEPS) -> Recording:
    return record(LAWS[name], *inputs(name, T))


def branches(name: str, Y: np.ndarray, R: np.ndarray) -> dict:
    """How often each branch of the quaternion arithmetic is taken over the inputs (the
    Python law's states along the run; faulty steps skipped as the harness skips them),
    and ``tracked``: ``|q̂ · q_m|`` at the end (1 when the estimate is the attitude)."""
    law, k = LAWS[name], kind(name)
    ctl = law.controller if k == "loop" else law
    est = law.estimator if k == "loop" else law
    s = law.init()
    keys = ("qr0<0", "qe0<0", "wrap", "gate on", "gate off", "innov<0", "innov>0", "far")
    n = dict.fromkeys(keys, 0) | {"tracked": 0.0}
    for y, r in zip(Y, R, strict=True):
        if not np.all(np.isfinite(y)) or not np.any(y[:4]):
            continue
        if k != "estimator":  # the controller's reference and error quaternions
            sc = s.controller if k == "loop" else s
            xh = est.estimate(s.estimator, y) if k == "loop" else y
            qr = from_euler(r[0], r[1], sc[0])
            qe = qmul(qconj(np.sign(qr[0]) * qr), xh[:4])
            n["qr0<0"] += int(qr[0] < 0.0)
            n["qe0<0"] += int(qe[0] < 0.0)
            n["wrap"] += int(abs(sc[0] + ctl.dt * r[2]) >= np.pi)
            on = np.sum(qe[1:] ** 2) <= ctl.integration_gate
            n["gate on"] += int(on)
            n["gate off"] += int(not on)
        if k != "controller":  # the innovation q^-* (x) q_m
            qp = (s.estimator if k == "loop" else s).x[:4]
            qm = y[:4] / np.linalg.norm(y[:4])
            n["innov<0"] += int(np.dot(qp, qm) < 0.0)
            n["innov>0"] += int(np.dot(qp, qm) > 0.0)
            n["far"] += int(abs(np.dot(qp, qm)) < np.cos(np.pi / 4))  # more than 90° apart
            n["tracked"] = abs(np.dot(qp, qm))
        _, s = law.step(s, y, r)
    return n


# Float: the loop's yaw reference is an open integrator of float32 roundings (2.4e-7 rad
# per step at |psi_r| ~ 3, a random walk over 500 steps), times Kx ~ 25 and through the
# filter's float32 state: 3.3e-4 of the command measured, as in any float implementation
# of the loop; its parts alone stay within the harness's 1e-5 (a larger command scale, or
# no integrator).
FLOAT_RTOL = {"loop": 1e-3, "kalman": None, "lqi_ff": None}
CASES = [(n, "double") for n in sorted(LAWS)] + [(n, "float") for n in sorted(FLOAT_RTOL)]
# built with the sanitizers on top of the strict flags (build() always passes CFLAGS)
SANITIZED = ("kalman", "loop", "loop_ff")


@pytest.mark.parametrize(("name", "scalar"), CASES)
def test_generated_law_matches_python(name, scalar, tmp_path):
    law = LAWS[name]
    if scalar == "float":  # inputs the float test program reads exactly (no input rounding)
        rec = record(law, *(a.astype(np.float32).astype(float) for a in inputs(name)))
    else:
        rec = recording(name)
    assert rec.fault.sum() >= 3  # the NaN/inf steps (and the estimator's zero quaternions)
    assert np.all(np.isfinite(rec.u))
    gen = generate_c(law, name, scalar=scalar, out_dir=tmp_path, recording=rec)
    if scalar == "float" and FLOAT_RTOL[name] is not None:
        write_test(gen, rec, rtol=FLOAT_RTOL[name])
    sanitize = scalar == "double" and name in SANITIZED
    res = run(build(gen, extra=SANITIZE if sanitize else ()))
    assert (res.passed, res.failed, res.returncode) == (STEPS, 0, 0), res.output


@pytest.mark.parametrize("name", sorted(LAWS))
def test_recordings_cover_the_quaternion_branches(name):
    n, k = branches(name, *inputs(name)), kind(name)
    if k != "estimator":
        assert n["qr0<0"] >= 20 and n["qe0<0"] >= 50 and n["wrap"] >= 10, n
    if LAWS[name] is LAWS["lqi_ff"] or LAWS[name] is LAWS["loop_ff"]:
        assert n["gate on"] >= 20 and n["gate off"] >= 20, n
    if k != "controller":
        assert n["innov<0"] >= 50 and n["innov>0"] >= 50, n
        assert n["far"] >= 5, n  # the estimate starts about 170° away from the attitude
    if k == "estimator":
        assert recording(name).fault.sum() == 5  # 3 NaN/inf and 2 zero quaternions
    if k == "loop":  # both command limits, and the estimate follows the attitude
        rec = recording(name)
        u = rec.u[rec.fault == 0]
        assert np.mean(np.any(u <= 0.0, axis=1)) > 0.01
        assert np.mean(np.any(u >= 1.0, axis=1)) > 0.01
        assert n["tracked"] > 0.99


@pytest.fixture(scope="module")
def compiled_loop(tmp_path_factory):
    return CompiledLaw(LAWS["loop"], "loop_sil", build_dir=tmp_path_factory.mktemp("sil"))


def test_software_in_the_loop_commands_and_estimates(compiled_loop):
    """The compiled loop equals the Python loop step after step, in the commands and in
    the estimate held in the state (the quaternion prediction included). Measured: bitwise
    equal with glibc's libm; the bound allows libm's cos/sin/sqrt to differ from NumPy's by
    an ulp or two, amplified by gains of at most ~25."""
    law, cl = LAWS["loop"], compiled_loop
    Y, R = inputs("loop")
    rec = recording("loop")
    s_c, s_py = cl.init(), law.init()
    U, E_c, E_py = [], [], []
    for k, (y, r) in enumerate(zip(Y, R, strict=True)):
        u, s_c = cl.step(s_c, y, r)
        assert cl.fault(s_c) == rec.fault[k]
        if not rec.fault[k]:
            _, s_py = law.step(s_py, y, r)
        U.append(u)
        E_c.append(cl.estimate_of(s_c))
        E_py.append(law.estimate_of(s_py))
    for c, py in ((np.array(U), rec.u), (np.array(E_c), np.array(E_py))):
        err = np.max(np.abs(c - py) / (np.abs(py) + np.max(np.abs(py), axis=0)))
        assert err < 1e-13, err


def test_zero_quaternion_is_an_invalid_input_in_c(compiled_loop):
    """A zero measured quaternion: the Python estimate is NaN (a division by zero, the
    simulation ends the run); the C holds the last command with fault 1, leaves the state
    unchanged, and the next valid step is the Python step from the unchanged state."""
    law, cl = LAWS["loop"], compiled_loop
    Y, R = closed_loop(law, 60, np.random.default_rng(3))
    s_c, s_py = cl.init(), law.init()
    for y, r in zip(Y[:40], R[:40], strict=True):
        u_c, s_c = cl.step(s_c, y, r)
        u_py, s_py = law.step(s_py, y, r)
    bad = Y[40].copy()
    bad[:4] = 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        assert np.all(np.isnan(law.estimator.estimate(s_py.estimator, bad)))
    held = cl.estimate_of(s_c)
    u_bad, s_bad = cl.step(s_c, bad, R[40])
    assert cl.fault(s_bad) == 1
    assert np.array_equal(u_bad, u_c)
    assert np.array_equal(cl.estimate_of(s_bad), held)
    u_next, s_next = cl.step(s_bad, Y[41], R[41])
    u_py, _ = law.step(s_py, Y[41], R[41])
    assert cl.fault(s_next) == 0
    np.testing.assert_allclose(u_next, u_py, rtol=1e-12, atol=1e-12)


def test_yaw_wrap_one_ulp_below_pi(tmp_path):
    """ψ_r one ulp below π: the wrap's quotient rounds up to 1, the law puts the -π - ulp
    back to π - ulp; the C does the same (its state, read from the first field of the
    struct, equals the Python state bit for bit, in [-π, π))."""
    c = LAWS["lqr"]
    law = QuaternionAttitudeFeedback(c.Kx, DT, psi0=np.nextafter(np.pi, 0.0))
    cl = CompiledLaw(law, "wrap", build_dir=tmp_path)
    s_c, s_py = cl.init(), law.init()
    x = np.r_[from_euler(0.1, -0.1, 3.0), np.zeros(law.nin - 4)]
    for r2 in (0.0, 0.0, 1e-3, -2e-3, 0.0):
        r = np.array([0.1, -0.1, r2, 0.56])
        u_c, s_c = cl.step(s_c, x, r)
        u_py, s_py = law.step(s_py, x, r)
        psi_c = np.frombuffer(s_c.raw, dtype=np.float64, count=1)[0]
        assert psi_c == s_py[0] and -np.pi <= psi_c < np.pi
        np.testing.assert_allclose(u_c, u_py, rtol=1e-12, atol=1e-12)


def test_default_excitation_of_the_composition_passes(tmp_path):
    """``generate_c`` with its default inputs (random levels: what ``rotorlab codegen``
    records for the scenario's law) compiles and matches too."""
    gen = generate_c(LAWS["loop"], "loop_default", out_dir=tmp_path, steps=300)
    res = run(build(gen))
    assert (res.passed, res.failed, res.returncode) == (300, 0, 0), res.output


def test_emitters_are_registered_and_refuse_measured_integrators():
    assert type(find_emitter(LAWS["kalman"])).__name__ == "QuaternionKalmanEmitter"
    em = find_emitter(LAWS["lqi"])
    assert type(em).__name__ == "QuaternionAttitudeFeedbackEmitter"
    from rotorlab.codegen.unit import Unit

    with pytest.raises(InvalidOptionError, match="integrate='estimate'"):
        em.controller(Unit("x", "double"), "c_", True)
    assert em.describe().startswith("quaternion attitude feedback (LQI")
    assert find_emitter(LAWS["lqr"]).describe().startswith("quaternion attitude feedback (LQR")
