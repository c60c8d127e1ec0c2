"""Issue 12: one C emitter per law type, in a registry; every OutputFeedback field in C.

Each generated law is compiled with ``gcc -std=c89 -pedantic -Wall -Wextra -Werror`` and
its test program compares every step with the Python law (the harness's tolerance:
double 1e-12 relative to ``|u| + max |u|`` of the channel, a few hundred roundings of a
different summation order amplified by stable recursions; see test_codegen_laws).

Float is not pinned for the laws about an operating point with large offsets (the
pendulum's y_eq = pi, the helicopter observers): the test program rounds the measurement
itself to float (3e-7 rad at pi), and the estimator and controller gains amplify that
input rounding past 1e-5 of the command in any implementation.
"""

import ast
import shutil
from pathlib import Path

import numpy as np
import pytest

from rotorlab.codegen import (
    CompiledLaw,
    build,
    excitation,
    generate_c,
    generate_sources,
    record,
    register_emitter,
    registered_kinds,
    run,
)
from rotorlab.codegen.registry import ControllerEmitter
from rotorlab.codegen.stimuli import levels
from rotorlab.design import kalman, lqi, lqr, mpc
from rotorlab.errors import InvalidOptionError
from rotorlab.laws import (
    MPC,
    EncoderDifferentiator,
    IntegralStateFeedback,
    KalmanFilter,
    MedianFilter,
    NonlinearPredictionKalman,
    Observer,
    OutputFeedback,
    StateFeedback,
    SteadyStateKalman,
)
from rotorlab.linear import StateSpace
from rotorlab.sim.actuators import RotorSaturation, Saturation
from rotorlab.sim.integrators import RK4, DormandPrince, Euler

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")

CODEGEN = Path(__file__).parents[1] / "src" / "rotorlab" / "codegen"
STEPS = 1500


def plant(rows=(0, 1, 2), D: bool = False) -> StateSpace:
    """Two lightly damped masses (4 states, 2 forces), dt = 0.05 s; outputs ``rows`` of
    (p1, p2, v1)."""
    Ac = np.array([[0, 1, 0, 0], [-2, -0.2, 1, 0], [0, 0, 0, 1], [1, 0, -1, -0.1]], float)
    Bc = np.array([[0, 0], [1, 0], [0, 0], [0, 1]], float)
    C = np.array([[1, 0, 0, 0], [0, 0, 1, 0], [0, 1, 0, 0]], float)[list(rows)]
    Dm = np.zeros((len(rows), 2))
    if D:
        Dm[-1, 0] = 0.1
    cont = StateSpace(Ac, Bc, C, Dm, states=["p1", "v1", "p2", "v2"], inputs=["f1", "f2"])
    return cont.discretize(0.05)


def output_feedback_laws() -> dict:
    s, sd, s2 = plant(), plant(D=True), plant(rows=(0, 1))
    K = lqr(s, np.eye(4), np.eye(2)).K
    kd = kalman(s, 0.01 * np.eye(4), 0.1 * np.eye(3))
    kdd = kalman(sd, 0.01 * np.eye(4), 0.1 * np.eye(3))
    k2 = kalman(s2, 0.01 * np.eye(4), 0.1 * np.eye(2))
    lq2 = lqi(s2, np.diag([1, 1, 1, 1, 5]), np.eye(2), outputs=["y0"])
    x_eq = np.array([0.3, 0.0, -0.2, 0.0])
    u_eq = np.array([0.4, -0.25])
    y_eq = s.C @ x_eq
    lim = {"u_min": [-0.6, -np.inf], "u_max": [0.5, 0.7]}
    return {
        # the estimator on deviations, the controller on absolute states
        "operating_point": OutputFeedback(
            StateFeedback(K, x_eq=x_eq, u_eq=u_eq, Nu=np.eye(2)),
            Observer(s, kd.L),
            x_eq=x_eq,
            u_eq=u_eq,
            y_eq=y_eq,
        ),
        "feedforward_limits": OutputFeedback(
            StateFeedback(K, Nu=np.eye(2)),
            SteadyStateKalman(s, kd.L, kd.M),
            feedforward=[[0.5, -0.2], [0.1, 0.4]],
            **lim,
        ),
        # the law's command is not limited; the estimator is fed the clipped one
        "applied_saturation": OutputFeedback(
            StateFeedback(K, Nu=2 * np.eye(2)),
            KalmanFilter(sd, 0.01 * np.eye(4), 0.1 * np.eye(3), np.eye(4), form="predictor"),
            applied=Saturation([-0.4, -0.3], [0.3, 0.5]),
        ),
        # y has 4 entries, the estimator reads y[2] and y[0]
        "measured_subset": OutputFeedback(
            IntegralStateFeedback.from_system(s2, lq2.Kx, lq2.Kz, ["y0"]),
            Observer(s2, k2.L),
            integrate="measurement",
            measured=(2, 0),
            ny=4,
        ),
        "everything": OutputFeedback(
            IntegralStateFeedback.from_system(
                s2, lq2.Kx, lq2.Kz, ["y0"], x_eq=x_eq, u_eq=u_eq, anti_windup="clamping", **lim
            ),
            KalmanFilter(s2, 0.01 * np.eye(4), 0.1 * np.eye(2), np.eye(4)),
            integrate="measurement",
            x_eq=x_eq,
            u_eq=u_eq,
            y_eq=s2.C @ x_eq,
            feedforward=[[0.3], [-0.1]],
            u_min=[-0.5, -0.8],
            u_max=[0.9, 0.3],
            applied=Saturation(-0.2, [0.7, 0.1]),
            measured=(3, 1),
            ny=5,
        ),
        "predictor_with_D": OutputFeedback(
            StateFeedback(K, Nu=np.eye(2), **lim), SteadyStateKalman(sd, kdd.L, form="predictor")
        ),
    }


OF_LAWS = output_feedback_laws()


def check(law, rec, tmp_path, scalar="double", name="law"):
    gen = generate_c(law, name, scalar=scalar, out_dir=tmp_path / scalar, recording=rec)
    res = run(build(gen))
    assert (res.passed, res.failed, res.returncode) == (len(rec.u), 0, 0), res.output
    return gen


def fraction(a, b):
    """Share of steps where a and b differ in some channel."""
    return float(np.mean(np.any(np.abs(a - b) > 1e-12, axis=1)))


@pytest.mark.parametrize("name", sorted(OF_LAWS))
def test_output_feedback_fields_match_python(name, tmp_path):
    law = OF_LAWS[name]
    rec = record(law, *excitation(law, STEPS, np.random.default_rng(11)))
    assert rec.fault.sum() >= 3
    lo, hi = law.limits
    if np.any(np.isfinite(lo) | np.isfinite(hi)):  # the command limits act
        assert 0.02 < np.mean(np.any((rec.u <= lo) | (rec.u >= hi), axis=1)) < 0.95
    if law.applied is not None:  # the estimator is fed a command the saturation changed
        assert fraction(law.applied.saturate(rec.u), rec.u) > 0.02
    check(law, rec, tmp_path)
    if name == "everything":
        check(law, rec, tmp_path, scalar="float")


def test_unused_measurements_are_not_read(tmp_path):
    """Entries of y outside ``measured`` are not inputs of the law (except for the finite check)."""
    law = OF_LAWS["measured_subset"]
    cl = CompiledLaw(law, "sub", build_dir=tmp_path)
    s_a, s_b = cl.init(), cl.init()
    rng = np.random.default_rng(0)
    for _ in range(50):
        y = rng.standard_normal(4)
        u_a, s_a = cl.step(s_a, y, np.array([0.3]))
        y[[1, 3]] = 1e6 * rng.standard_normal(2)
        u_b, s_b = cl.step(s_b, y, np.array([0.3]))
        assert np.array_equal(u_a, u_b)


def test_compiled_estimate_is_the_shifted_python_estimate(tmp_path):
    """``<P>_estimate`` (software in the loop) returns ``x_eq +`` the estimator's estimate,
    as OutputFeedback.estimate_of does."""
    law = OF_LAWS["everything"]
    Y, R = excitation(law, 200, np.random.default_rng(2), faults=0)
    cl = CompiledLaw(law, "est", build_dir=tmp_path)
    s_py, s_c = law.init(), cl.init()
    assert cl.generated.nestimate == 4
    for y, r in zip(Y, R, strict=True):
        _, s_py = law.step(s_py, y, r)
        _, s_c = cl.step(s_c, y, r)
        want = law.estimate_of(s_py)
        np.testing.assert_allclose(cl.estimate_of(s_c), want, rtol=1e-12, atol=1e-12)


# ---------------------------------------------------------------------- rotor saturation
def quadrotor_lqg():
    """LQR + steady-state Kalman on the 004 hover linearization, the estimator fed the
    command the rotors deliver (RotorSaturation through the quadrotor's mixer)."""
    from rotorlab.scenarios import quad_course as qc

    d = qc.design_course_controllers(qc.load_config(), "steps")
    kd = kalman(d.plant, 1e-4 * np.eye(12), 1e-4 * np.eye(6))
    n, m = 12, 4
    ctl = StateFeedback(
        d.K_lqr,
        Nx=np.hstack([np.eye(n), np.zeros((n, m))]),
        Nu=np.hstack([np.zeros((m, n)), np.eye(m)]),
    )
    est = SteadyStateKalman(d.plant, kd.L, kd.M)
    return d, OutputFeedback(ctl, est, u_eq=d.u_eq, applied=RotorSaturation(d.model))


def test_rotor_saturation_applied_matches_python(tmp_path):
    """In closed loop with the linearization, position steps of up to 5 m and thrust and
    torque references about hover: some rotor hits 0 or F_max on a few % of the steps."""
    d, law = quadrotor_lqg()
    rng = np.random.default_rng(5)
    T = 800
    R = np.zeros((T, 16))
    R[:, :3] = levels(rng, T, 3, 5.0, 100)
    R[:, 12:] = d.u_eq + levels(rng, T, 4, 1.0, 100) * [1.5, 0.3, 0.3, 0.02]
    x, s, Y = np.zeros(12), law.init(), np.zeros((T, 6))
    for k in range(T):
        Y[k] = d.plant.C @ x + 1e-3 * rng.standard_normal(6)
        u, s = law.step(s, Y[k], R[k])
        x = d.plant.A @ x + d.plant.B @ (law.applied.saturate(u) - d.u_eq)
    Y[[100, 400, 700], [0, 2, 4]] = (np.nan, np.inf, -np.inf)
    rec = record(law, Y, R)
    thrusts = d.model.inputs_to_rotor_thrusts(rec.u)
    fmax = d.model.params.max_rotor_thrust
    assert 0.03 < np.mean(np.any((thrusts < 0.0) | (thrusts > fmax), axis=1)) < 0.5
    check(law, rec, tmp_path)


# ---------------------------------------------------------------------- the scenarios' laws
@pytest.mark.parametrize(
    ("scenario", "float_too"),
    [
        ("heli-lqr", True),  # EncoderDifferentiator, u_eq, feedforward, limits
        ("heli-lqi", True),  # the same with an LQI
        ("heli-observer-2", False),  # Observer on the measurement subset (e, lam)
        ("pendulum-mpc", False),  # MPC on an Observer, x_eq, y_eq, applied Saturation
    ],
)
def test_scenario_flight_laws_match_python(scenario, float_too, tmp_path):
    from rotorlab.scenarios import flight_law, get_scenario

    fl = flight_law(get_scenario(scenario))
    rec = record(fl.law, fl.y, fl.r)
    check(fl.law, rec, tmp_path, name=fl.name)
    if float_too:
        check(fl.law, rec, tmp_path, scalar="float", name=fl.name)


def test_encoder_differentiator_alone(tmp_path):
    law = EncoderDifferentiator(0.01, 0.05, nangles=3, ncommands=2, y0=[0.1, -0.2, 0.3])
    rec = record(law, *excitation(law, STEPS, np.random.default_rng(4)))
    np.testing.assert_array_equal(rec.u[0, ::2], rec.y[0])  # the angles pass through
    check(law, rec, tmp_path)


# ---------------------------------------------------------------------- MPC in an OutputFeedback
def pendulum_mpc_kalman():
    from rotorlab.scenarios import pendulum as pend

    setup = pend.pendulum_setup("down-up")
    Q, R, _ = pend.weights(pend.load_config(), "mpc", "down-up", "regulate")
    d = mpc(setup.sys, Q, R, 10, u_min=-1.0, u_max=1.0, tracked=["alpha"])
    kf = KalmanFilter(setup.sys, 1e-4 * np.eye(4), 1e-4 * np.eye(2), 1e-2 * np.eye(4))
    law = OutputFeedback(
        MPC(d, x_eq=setup.x_eq),
        kf,
        x_eq=setup.x_eq,
        y_eq=setup.x_eq[:2],
        applied=Saturation(-1.0, 1.0),
    )
    return setup, law


def test_mpc_with_time_varying_kalman_matches_and_fault_3_restores_the_state(tmp_path):
    setup, law = pendulum_mpc_kalman()
    Y, R = excitation(law, 600, np.random.default_rng(8))
    rec = record(law, Y, 0.05 * R)  # targets inside |u| <= 1
    assert np.sum(np.abs(rec.u) >= 1.0 - 1e-9) >= 5
    check(law, rec, tmp_path)
    # the current-form Kalman filter updates its state before the MPC refuses the target
    # (fault 3): the whole state is restored, so the next step is the one from before
    cl = CompiledLaw(law, "mpckf", build_dir=tmp_path / "sil")
    y, r_ok, r_bad = setup.x_eq[:2] + 0.01, np.array([0.0]), np.array([10.0])
    u1, s1 = cl.step(cl.init(), y, r_ok)
    u_f, s_f = cl.step(s1, y, r_bad)
    assert cl.fault(s_f) == 3 and np.array_equal(u_f, u1)
    np.testing.assert_array_equal(cl.estimate_of(s_f), cl.estimate_of(s1))
    y2 = y + 0.003
    assert np.array_equal(cl.step(s_f, y2, r_ok)[0], cl.step(s1, y2, r_ok)[0])


# ---------------------------------------------------------------------- nonlinear prediction
def course_filter(integrator=None):
    from rotorlab.scenarios import quad_course as qc

    cfg = qc.load_config()
    d = qc.design_course_controllers(cfg, "planned")
    x0 = d.model.hover_state(cfg.course.start)
    est = NonlinearPredictionKalman(
        d.model,
        d.M,
        d.dt,
        measured=("x", "y", "z", "phi", "theta", "psi"),
        bias_inputs=("thrust",),
        x0=x0,
        integrator=integrator,
    )
    return d, x0, est


@pytest.mark.parametrize("integrator", [None, "rk4_3", "euler"])
def test_nonlinear_prediction_kalman_alone(integrator, tmp_path):
    """The filter on its own (r = the applied command): one RK4 step, three RK4 substeps
    or Euler; the C model f of Quadrotor6DOF in NumPy's order (sin/cos rounding only)."""
    d0, _, _ = course_filter()
    integ = {None: None, "rk4_3": RK4(dt=d0.dt / 3), "euler": Euler(dt=d0.dt / 10)}[integrator]
    d, x0, est = course_filter(integ)
    rng = np.random.default_rng(6)
    T = 500
    # measurements near hover, commands about the hover thrust with small torques (the
    # filter's rates stay bounded)
    Y = x0[[0, 1, 2, 6, 7, 8]] + 0.05 * rng.standard_normal((T, 6))
    U = d.u_eq + [0.3, 0.003, 0.003, 0.001] * rng.standard_normal((T, 4))
    Y[[100, 200, 300], [0, 3, 5]] = (np.nan, np.inf, -np.inf)
    rec = record(est, Y, U)
    assert np.all(np.isfinite(rec.u))
    gen = check(est, rec, tmp_path)
    assert "#include <math.h>" in gen.source.read_text()


# ---------------------------------------------------------------------- registry and errors
def test_unsupported_law_lists_the_registered_kinds(tmp_path):
    class Gain:
        nin = nref = nout = 1

        def init(self):
            return ()

        def step(self, s, y, r):
            return 2.0 * y, s

    with pytest.raises(InvalidOptionError, match="cannot generate C for Gain") as err:
        generate_sources(Gain(), "g", out_dir=tmp_path)
    msg = str(err.value)
    kinds = registered_kinds()
    assert f"registered kinds: {', '.join(kinds)}" in msg
    for k in ("OutputFeedback", "StateFeedback", "NonlinearPredictionKalman", "MPC"):
        assert k in kinds
    assert "Saturation" not in kinds  # an applied map is not a law on its own
    # the parts of an output feedback: by role
    s = plant()
    obs = Observer(s, kalman(s, 0.01 * np.eye(4), 0.1 * np.eye(3)).L)
    with pytest.raises(
        InvalidOptionError,
        match=r"law code, not controller code; registered controller kinds: .*IntegralState",
    ):
        generate_sources(
            OutputFeedback(MedianFilter(3, nchannels=2), Observer(plant2x2(), np.eye(2) * 0.1)),
            "x",
            out_dir=tmp_path,
        )

    class Clip:
        def saturate(self, u):
            return np.clip(u, -1, 1)

    K = lqr(s, np.eye(4), np.eye(2)).K
    with pytest.raises(
        InvalidOptionError, match="registered applied command kinds: RotorSaturation, Saturation"
    ):
        generate_sources(
            OutputFeedback(StateFeedback(K), obs, applied=Clip()), "x", out_dir=tmp_path
        )


def plant2x2() -> StateSpace:
    return StateSpace(0.9 * np.eye(2), np.eye(2), np.eye(2), dt=0.1)


def test_nonlinear_filter_needs_a_model_and_integrator_with_c(tmp_path):
    from rotorlab.models import WheelPendulum

    m = WheelPendulum()
    est = NonlinearPredictionKalman(m, np.zeros((4, 2)), 0.01, measured=m.states[:2])
    with pytest.raises(InvalidOptionError, match="registered models: Quadrotor6DOF"):
        generate_sources(est, "x", out_dir=tmp_path)
    _, _, est = course_filter(DormandPrince())
    with pytest.raises(InvalidOptionError, match="RK4, Euler"):
        generate_sources(est, "x", out_dir=tmp_path)


class Gain2:
    """A user's law: u = k y (a controller with a state-free step)."""

    def __init__(self, k):
        self.k = np.asarray(k, dtype=float)

    nin = nref = nout = 2

    def init(self):
        return ()

    def step(self, s, y, r):
        return self.k * (r - y), s


@register_emitter(Gain2)
class Gain2Emitter(ControllerEmitter):
    """Registered from outside rotorlab: generated alone and inside an OutputFeedback."""

    def signals(self):
        return ["y0", "y1"], ["r0", "r1"], ["u0", "u1"]

    def safe_output(self):
        return np.zeros(2)

    def controller(self, unit, c, measured):
        k = unit.param(f"{c}k", self.law.k, "gain")
        unit.func(
            f"void {unit.P}_{c}step(const {unit.S} *x, const {unit.S} *r, {unit.S} *u)",
            "u = k (r - x)",
            ["int i;"],
            [f"for (i = 0; i < 2; ++i) {{ u[i] = {k}[i] * (r[i] - x[i]); }}"],
        )
        return f"{unit.P}_{c}step({{x}}, {{r}}, {{u}});"


def test_a_registered_user_emitter_composes(tmp_path):
    law = Gain2([0.5, -0.3])
    assert "Gain2" in registered_kinds(ControllerEmitter)
    check(law, record(law, *excitation(law, 200, np.random.default_rng(0))), tmp_path / "a")
    of = OutputFeedback(law, Observer(plant2x2(), 0.5 * np.eye(2)), applied=Saturation(-0.5, 0.5))
    check(of, record(of, *excitation(of, 300, np.random.default_rng(1))), tmp_path / "b")


# ---------------------------------------------------------------------- no private reads
def test_no_codegen_module_reads_a_private_attribute():
    """Emitters read the laws' public arrays only: no ``x._name`` except on self/cls, no
    ``getattr(x, "_name")`` and no private name imported from another module."""
    found = []
    for f in sorted(CODEGEN.rglob("*.py")):
        for n in ast.walk(ast.parse(f.read_text())):
            where = f"{f.relative_to(CODEGEN)}:{getattr(n, 'lineno', 0)}"
            if (
                isinstance(n, ast.Attribute)
                and n.attr.startswith("_")
                and not n.attr.startswith("__")
                and not (isinstance(n.value, ast.Name) and n.value.id in ("self", "cls"))
            ):
                found.append(f"{where} {ast.unparse(n)}")
            if (
                isinstance(n, ast.Call)
                and isinstance(n.func, ast.Name)
                and n.func.id in ("getattr", "hasattr")
                and len(n.args) > 1
                and isinstance(n.args[1], (ast.Constant, ast.JoinedStr))
                and ast.unparse(n.args[1]).lstrip("f").strip("'\"").startswith("_")
            ):
                found.append(f"{where} {ast.unparse(n)}")
            if isinstance(n, ast.ImportFrom) and any(a.name.startswith("_") for a in n.names):
                found.append(f"{where} {ast.unparse(n)}")
    assert found == []


def test_the_generator_names_no_law_type():
    """The generic generator dispatches through the registry only (no isinstance chain,
    nothing from rotorlab.laws or rotorlab.scenarios)."""
    for name in ("generator.py", "harness.py", "sil.py", "registry.py"):
        tree = ast.parse((CODEGEN / name).read_text())
        for n in ast.walk(tree):
            if isinstance(n, (ast.Import, ast.ImportFrom)):
                mod = n.module if isinstance(n, ast.ImportFrom) else n.names[0].name
                assert not (mod or "").startswith(("rotorlab.laws", "rotorlab.scenarios")), name
            if name != "registry.py" and isinstance(n, ast.Call) and isinstance(n.func, ast.Name):
                assert n.func.id != "isinstance", f"{name}:{n.lineno}"
