"""Issue 19, robustness (continued): MPC, allocation, the scheduled LQR, scenario options
and the command line driven by malformed input.

Same rules as :mod:`test_hardening_fuzz` (whose junk strategies and ``_expect_rotorlab``
are reused): every call either succeeds or raises a
:class:`rotorlab.errors.RotorlabError`; never a bare numpy / Python error, never a
RuntimeWarning from rotorlab code (pyproject turns those into errors).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rotorlab.design import lqr, mpc
from rotorlab.design.mpc import prediction_matrices
from rotorlab.errors import (
    ArgumentTypeError,
    DimensionError,
    InvalidNamesError,
    InvalidOptionError,
    InvalidWeightError,
    NonFiniteError,
    ParameterError,
    RotorlabError,
)
from rotorlab.laws import (
    MPC,
    Allocated,
    RotorPriorityAllocation,
    ScheduledStateFeedback,
    StateFeedback,
)
from rotorlab.linear import StateSpace
from rotorlab.modeling import linearize
from rotorlab.models import Quadrotor6DOF, WheelPendulum
from rotorlab.scenarios import scenario_names
from rotorlab.sim import FullStateOutput
from rotorlab.sim import simulate as _simulate  # the real one (no_work replaces the name)
from test_hardening_fuzz import _expect_rotorlab, _Opaque, junk

# Examples per test: each costs about a millisecond (the junk is refused at once; a CLI
# call about 35 ms), so these counts keep the file near 30 s on 2 cores.
FUZZ = settings(
    max_examples=100,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)

# ------------------------------------------------------------------ a small MPC problem
# a double integrator sampled at 0.05 s: x = (position, velocity), one input, one output
A2 = np.array([[1.0, 0.05], [0.0, 1.0]])
B2 = np.array([[0.00125], [0.05]])
DSYS = StateSpace(A2, B2, np.array([[1.0, 0.0]]), dt=0.05)
Q2, R1 = np.eye(2), np.eye(1)
BOUNDED = dict(u_min=-1.0, u_max=1.0, x_min=[-2.0, -1.0], x_max=[2.0, 1.0])


@FUZZ
@given(a=junk, b=junk)
def test_mpc_design_refuses_junk_matrices_and_weights(a, b):
    _expect_rotorlab(mpc, a, Q2, R1, 5)
    _expect_rotorlab(mpc, DSYS, a, R1, 5)
    _expect_rotorlab(mpc, DSYS, Q2, a, 5)
    _expect_rotorlab(mpc, DSYS, Q2, R1, a)
    _expect_rotorlab(mpc, DSYS, Q2, R1, 5, P=a)
    _expect_rotorlab(mpc, DSYS, Q2, R1, 5, R_rate=a)
    _expect_rotorlab(mpc, DSYS, Q2, R1, 5, output_weight=a)
    _expect_rotorlab(prediction_matrices, a, B2, 5)
    _expect_rotorlab(prediction_matrices, A2, a, 5)
    _expect_rotorlab(prediction_matrices, A2, B2, a)


@FUZZ
@given(a=junk, b=junk)
def test_mpc_design_refuses_junk_bounds(a, b):
    for lo, hi in (
        ("u_min", "u_max"),
        ("du_min", "du_max"),
        ("x_min", "x_max"),
        ("y_min", "y_max"),
    ):
        _expect_rotorlab(mpc, DSYS, Q2, R1, 5, **{lo: a})
        _expect_rotorlab(mpc, DSYS, Q2, R1, 5, **{hi: a})
        _expect_rotorlab(mpc, DSYS, Q2, R1, 5, **{lo: a, hi: b})
    _expect_rotorlab(mpc, DSYS, Q2, R1, 5, F_x=a, f=b)
    _expect_rotorlab(mpc, DSYS, Q2, R1, 5, F_u=a, f=[1.0])
    _expect_rotorlab(mpc, DSYS, Q2, R1, 5, F_x=[[1.0, 0.0]], f=a)
    _expect_rotorlab(mpc, DSYS, Q2, R1, 5, F_x=a)


@FUZZ
@given(a=junk, opt=junk)
def test_mpc_design_refuses_junk_options(a, opt):
    _expect_rotorlab(mpc, DSYS, Q2, R1, 5, soft=opt, **BOUNDED)
    _expect_rotorlab(mpc, DSYS, Q2, R1, 5, soft=True, slack_quadratic=a, **BOUNDED)
    _expect_rotorlab(mpc, DSYS, Q2, R1, 5, soft=True, slack_linear=a, **BOUNDED)
    _expect_rotorlab(mpc, DSYS, Q2, R1, 5, tracked=opt)
    _expect_rotorlab(mpc, DSYS, Q2, R1, 5, disturbance=opt)
    _expect_rotorlab(mpc, DSYS, Q2, R1, 5, disturbance="input", disturbance_channels=opt)
    _expect_rotorlab(mpc, DSYS, Q2, R1, 5, disturbance="output", disturbance_channels=opt)
    _expect_rotorlab(mpc, DSYS, Q2, R1, 5, prestabilize=opt)


_DESIGNS = {
    "plain": mpc(DSYS, Q2, R1, 5),
    "bounded": mpc(DSYS, Q2, R1, 5, **BOUNDED),
    "soft-rate": mpc(DSYS, Q2, R1, 5, soft=True, du_min=-0.5, du_max=0.5, **BOUNDED),
    "disturbance": mpc(DSYS, Q2, R1, 5, disturbance="input", **BOUNDED),
    "prestabilized": mpc(DSYS, Q2, R1, 5, prestabilize=True, **BOUNDED),
}


@FUZZ
@given(a=junk, solver=junk, design=st.sampled_from(sorted(_DESIGNS)))
def test_mpc_law_construction_refuses_junk(a, solver, design):
    d = _DESIGNS[design]
    _expect_rotorlab(MPC, a)
    _expect_rotorlab(MPC, d, solver=solver)
    _expect_rotorlab(MPC, d, x_eq=a)
    _expect_rotorlab(MPC, d, u_eq=a)
    _expect_rotorlab(MPC, d, tol=a)
    law = MPC(d)
    _expect_rotorlab(law.init, a)


_LAWS = {
    (name, solver): MPC(d, solver=solver)
    for name, d in _DESIGNS.items()
    for solver in ("daqp", "osqp", "osqp-sparse")
}


@FUZZ
@given(x=junk, r=junk, key=st.sampled_from(sorted(_LAWS)))
def test_mpc_step_refuses_junk_or_returns_a_documented_command(x, r, key):
    """``MPC.step`` takes one sample: a wrong shape or a non-number is a RotorlabError; a
    non-finite (or overflowing) sample gives a NaN command with ``fallback == "non-finite"``
    (the simulator ends such a run as diverged); anything else a finite command."""
    law = _LAWS[key]
    s = law.init()
    ok_x, ok_r = np.zeros(law.nin), np.zeros(law.nref)
    for args in ((x, ok_r), (ok_x, r), (x, r)):
        out = _expect_rotorlab(law.step, s, *args)
        if out is None:
            continue
        u, s2 = out
        assert u.shape == (law.nout,)
        if s2.info.fallback == "non-finite":
            assert np.all(np.isnan(u))
        else:
            assert np.all(np.isfinite(u)), (args, s2.info)


# ------------------------------------------------------------------ allocation

_QUAD = Quadrotor6DOF()
_ALLOC = RotorPriorityAllocation.for_model(_QUAD)
_INNER = StateFeedback(0.1 * np.ones((4, 12)))


@FUZZ
@given(a=junk, b=junk)
def test_rotor_allocation_and_allocated_refuse_junk(a, b):
    _expect_rotorlab(RotorPriorityAllocation, a, _ALLOC.f_max)
    _expect_rotorlab(RotorPriorityAllocation, _ALLOC.mixer, a)
    _expect_rotorlab(RotorPriorityAllocation, a, b)
    _expect_rotorlab(RotorPriorityAllocation.for_model, a)
    _expect_rotorlab(Allocated, a, _ALLOC)
    _expect_rotorlab(Allocated, _INNER, a)
    _expect_rotorlab(_ALLOC.rotor_thrusts, a)


def _feasible_or_nan(u_in: np.ndarray, out: np.ndarray) -> None:
    """Each allocated row is NaN (and only for a non-finite or overflowing command) or a
    command the rotors can deliver: 0 <= F <= f_max."""
    rows_in = np.asarray(u_in, dtype=float).reshape(-1, 4)
    rows = out.reshape(-1, 4)
    for ui, row in zip(rows_in, rows, strict=True):
        if np.isnan(row).any():
            assert np.isnan(row).all(), row
            # NaN only for NaN / inf, or entries so large that M^-1 u overflows
            assert not np.isfinite(ui).all() or np.abs(ui).max() > 1e300, (ui, row)
            continue
        F = _ALLOC.rotor_thrusts(row)
        # the allocation clips F to [0, f_max]; M F and back rounds by ~1e-15 f_max
        assert np.all(F >= -1e-9 * _ALLOC.f_max) and np.all(F <= (1 + 1e-9) * _ALLOC.f_max)


_command = st.lists(st.floats(width=64), min_size=4, max_size=4)


@FUZZ
@given(u=junk, us=st.lists(_command, min_size=1, max_size=3))
def test_rotor_allocation_of_junk_commands(u, us):
    """Wrong shapes and non-numbers are a RotorlabError; any float command (NaN, inf,
    1e308 included) is allocated to a feasible one, or to NaN when it is not finite."""
    out = _expect_rotorlab(_ALLOC, u)
    if out is not None:
        _feasible_or_nan(u, out)
    for batch in (np.array(us), np.array(us[0])):
        out = _ALLOC(batch)
        assert out.shape == batch.shape
        _feasible_or_nan(batch, out)


class _PassThrough:
    """A controller whose command is its input, so that the allocation sees raw float
    commands (StateFeedback.step is a bare matrix product, unvalidated by design, see
    rotorlab.laws.base: a state holding +inf and -inf makes numpy warn inside it)."""

    nin, nref, nout = 4, 0, 4

    def init(self):
        return ()

    def step(self, state, x, r):
        return np.array(x, dtype=float), state


@FUZZ
@given(u=_command, batch=st.lists(_command, min_size=1, max_size=3))
def test_allocated_law_output_is_feasible_or_nan(u, batch):
    law = Allocated(_PassThrough(), _ALLOC)
    for cmd in (np.array(u), np.array(batch)):
        out, state = law.step(law.init(), cmd, np.zeros(0))
        assert state == () and out.shape == cmd.shape
        _feasible_or_nan(cmd, out)


# ------------------------------------------------------------------ scheduled LQR

_PEND = WheelPendulum()
_OP = _PEND.equilibrium("down-up")
_X_EQ = np.asarray(_OP.x, dtype=float)
_PSYS = linearize(_PEND, _OP).discretize(0.01)
_QP, _RP = np.diag([70.0, 10.0, 1.0, 1.0]), np.eye(1)
_SCHED_OK = dict(model=_PEND, dt=0.01, Q=_QP, R=_RP, P0=lqr(_PSYS, _QP, _RP).P)
_SCHED = ScheduledStateFeedback(**_SCHED_OK, u_min=-1.0, u_max=1.0)
_R_EQ = np.concatenate([_X_EQ, [0.0]])


@FUZZ
@given(a=junk, field=st.sampled_from([*_SCHED_OK, "iterations", "u_min", "u_max", "states"]))
def test_scheduled_state_feedback_construction_refuses_junk(a, field):
    _expect_rotorlab(ScheduledStateFeedback, **{**_SCHED_OK, field: a})


@FUZZ
@given(x=junk, r=junk, P=junk)
def test_scheduled_state_feedback_step_refuses_junk(x, r, P):
    """Junk x, r or state P: a RotorlabError (NonFiniteError for NaN / inf samples, as
    the docstring says), never a numpy error or a RuntimeWarning."""
    s = _SCHED.init()
    for args in ((s, x, _R_EQ), (s, _X_EQ, r), (P, _X_EQ, _R_EQ), (s, x, r)):
        out = _expect_rotorlab(_SCHED.step, *args)
        if out is not None:
            u, _ = out
            assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= 1.0)
    _expect_rotorlab(_SCHED.discrete_model, x, [0.0])
    _expect_rotorlab(_SCHED.discrete_model, _X_EQ, r)


# ------------------------------------------------------------------ scenario options


class _WorkStarted(BaseException):
    """Raised by the stand-ins for simulate / Campaign / generate_c: work began.

    A BaseException, so that no ``except Exception`` on the way (library or CLI) can
    turn "a scenario started running on junk" into a pass.
    """


def _no_work(*args, **kwargs):
    raise _WorkStarted


@pytest.fixture(scope="module")
def no_work():
    """Every simulation, campaign and C generation raises _WorkStarted (module scope:
    hypothesis runs many examples per test; the stand-ins are stateless)."""
    import rotorlab.campaign
    import rotorlab.codegen
    import rotorlab.sim
    from rotorlab.scenarios import eagle, heli, pendulum, pendulum_delay, quad_steps, swingup

    with pytest.MonkeyPatch.context() as mp:
        # (heli-observer-poles and pendulum-spectrum simulate through heli and pendulum)
        for mod in (rotorlab.sim, eagle, heli, pendulum, pendulum_delay, quad_steps, swingup):
            mp.setattr(mod, "simulate", _no_work)
        mp.setattr(rotorlab.campaign, "Campaign", _no_work)
        mp.setattr(rotorlab.codegen, "generate_c", _no_work)
        yield


def _refused_before_work(fn, **kwargs):
    """``fn(**kwargs)`` must raise a RotorlabError before any simulation or campaign."""
    try:
        fn(**kwargs)
    except RotorlabError:
        return
    except _WorkStarted:
        pytest.fail(f"{fn.__qualname__}({kwargs!r}) started working on junk")
    except Exception as exc:
        pytest.fail(f"{fn.__qualname__}({kwargs!r}) leaked {type(exc).__name__}: {exc}")
    pytest.fail(f"{fn.__qualname__}({kwargs!r}) accepted junk")


def _max_payload() -> float:
    """The payload (kg) quad-course's rotors lift (its check_payload's bound)."""
    from rotorlab.scenarios.quad_course import load_config

    pp = Quadrotor6DOF.preset(load_config().preset).params
    return 4.0 * pp.max_rotor_thrust / pp.g - pp.m


def _valid_option(sc, name: str, value, *, lift: bool = True) -> bool:
    """Whether ``value`` is a valid value of option ``name`` of ``sc`` (the oracle that
    keeps valid draws out of the junk: a valid value would start the scenario)."""
    from rotorlab.scenarios.registry import DT_LAW_RANGE

    spec = {o.name: o for o in sc.options}
    if name not in spec:
        return False
    o = spec[name]
    if o.choices is not None:
        return isinstance(value, str) and value in o.choices
    if value is None:
        return True  # every option without choices defaults to None
    number = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )
    if number and isinstance(value, int) and abs(value) > 10**300:
        return False  # beyond a float: never a valid period or payload
    if name == "dt_law":
        return number and DT_LAW_RANGE[0] <= float(value) <= DT_LAW_RANGE[1]
    if name == "payload":  # quad-course: at most what the rotors lift
        if not lift:
            return number and float(value) >= 0.0
        # within 1e-9 kg of the bound rounding decides: counted as valid (not tested)
        return number and 0.0 <= float(value) < _max_payload() + 1e-9
    return False  # course: a junk value never names a course file


_OPTION_JUNK = st.one_of(
    junk,
    st.sampled_from(
        ["lqr ", "LQR", "up", "kalman\x00", "regulate,track", np.str_("bogus"), 1e-9, 2.0, 0.6]
    ),
    st.floats(),
)
_ENTRIES = ("run", "campaign", "flight_law")


@pytest.mark.usefixtures("no_work")
@settings(FUZZ, max_examples=300)
@given(data=st.data())
def test_scenario_options_refuse_junk_before_any_work(data):
    from rotorlab.scenarios import get_scenario, scenario_names

    sc = get_scenario(data.draw(st.sampled_from(scenario_names()), label="scenario"))
    names = [o.name for o in sc.options] + ["bogus", "seed_", "dt-law", ""]
    name = data.draw(st.sampled_from(names), label="option")
    value = data.draw(_OPTION_JUNK, label="value")
    if _valid_option(sc, name, value):
        return
    for entry in _ENTRIES:
        _refused_before_work(getattr(sc, entry), **{name: value})


@settings(FUZZ, max_examples=200)
@given(data=st.data())
def test_check_options_refuses_junk(data):
    from rotorlab.scenarios import check_options, get_scenario, scenario_names

    sc = get_scenario(data.draw(st.sampled_from(scenario_names()), label="scenario"))
    name = data.draw(st.sampled_from([o.name for o in sc.options] + ["bogus"]), label="option")
    value = data.draw(_OPTION_JUNK, label="value")
    out = _expect_rotorlab(check_options, sc, {name: value})
    if out is not None:  # accepted: only valid values (any str or path is a course name;
        # the lift of a payload is the scenario's check, before any work: tested above)
        assert _valid_option(sc, name, value, lift=False) or name == "course", (name, value)


def _valid_run_argument(name: str, value) -> bool:
    if name == "seed":
        return (
            isinstance(value, (int, np.integer))
            and not isinstance(value, (bool, np.bool_))
            and (0 <= value <= 2**63 - 1)
        )
    if name == "plots":
        return isinstance(value, (bool, np.bool_))
    if name == "progress":
        return value is None or callable(value)
    return value is None  # out: a junk value is never a directory we may write in


_RUN_JUNK = st.one_of(junk, st.sampled_from([-1, 2**63, 2**64, 1.0, 0.5, "/proc/x", "\x00"]))


@pytest.mark.usefixtures("no_work")
@pytest.mark.parametrize("scenario", scenario_names())
@settings(FUZZ, max_examples=60)
@given(arg=st.sampled_from(["seed", "out", "plots", "progress"]), value=_RUN_JUNK)
def test_scenario_run_arguments_refuse_junk_before_any_work(scenario, arg, value, tmp_path_factory):
    from rotorlab.scenarios import get_scenario

    if _valid_run_argument(arg, value):
        return
    if arg == "out" and isinstance(value, str) and value and "\x00" not in value:
        if value.startswith("/proc/"):
            value = "/proc/rotorlab-cannot-create"  # a directory no one can create
        else:  # a relative path is a valid directory: make it an existing *file* instead
            f = tmp_path_factory.mktemp("out") / "a-file"
            f.write_text("x")
            value = str(f)
    sc = get_scenario(scenario)
    _refused_before_work(sc.run, **{arg: value})
    if arg == "seed":
        _refused_before_work(sc.flight_law, seed=value)


# ------------------------------------------------------------------ command line

_JUNK_TEXT = {
    "--seed": ["-1", str(2**63), str(10**30), "1.5", "nan", "inf", "", " ", "abc", "0x10", "1e3"],
    "--payload": ["nan", "inf", "-inf", "-1", "-1e-9", "1e308", "1e400", "abc", "", "5", "50"],
    "--dt-law": ["0", "-1", "nan", "inf", "-inf", "1e308", "1e-300", "1e-7", "5", "abc", ""],
    "--runs": ["0", "-1", "abc", "1.5", "", "nan", str(10**8), str(2**63), str(10**30)],
    "--workers": ["0", "-5", "abc", "", "1.5", str(10**6), str(2**64)],
    "--scheduler": ["notanaddress", "", "tcp://", "tcp://127.0.0.1:0", "tcp://127.0.0.1:99999"],
    "choice": ["", "bogus", "LQR", "nan", "1", "lqr ", "-1", "up"],
    "--course": ["", "/nonexistent/course.toml", "@dir", "@junkfile", "@emptyfile", "a\x00b"],
    "--params": ["", "/nonexistent/params.toml", "@dir", "@junkfile", "@emptyfile", "a\x00b"],
    "--course-seed": ["-1", str(2**52), str(10**30), "1.5", "nan", "", "abc"],
    # quad-course's settings: a shipped name or a TOML file (an empty file is a valid
    # settings that changes nothing)
    "--settings": ["", "005", "/nonexistent/settings.toml", "@dir", "@junkfile", "a\x00b"],
    # a flag takes no value (the parser says so), and run / codegen refuse it
    "--random-courses": ["bogus", "1", ""],
}
#: How click / typer usage errors start (rotorlab.cli.main prints them after "error: ").
_PARSER_ERRORS = ("Invalid value", "No such option", "Missing ", "Got unexpected", "Option ")
_JUNK_SCENARIOS = ["", "nope", "quad_course", "QUAD-COURSE", "heli", "../quad-course", "1e308"]


def _main(args: list[str]) -> tuple[int, str, str]:
    """The installed entry point (rotorlab.cli:main) in this process: (code, out, err)."""
    import contextlib
    import io
    import sys
    from unittest import mock

    from rotorlab.cli import main

    out, err = io.StringIO(), io.StringIO()
    code: object = 0
    with (
        mock.patch.object(sys, "argv", ["rotorlab", *args]),
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
    ):
        try:
            main()
        except SystemExit as exc:
            code = exc.code
    return int(code or 0), out.getvalue(), err.getvalue()


@st.composite
def _cli_calls(draw, files):
    """A verb, a scenario and one junk flag value (or a junk scenario name)."""
    from rotorlab.scenarios import get_scenario, scenario_names

    verb = draw(st.sampled_from(["run", "montecarlo", "codegen"]), label="verb")
    if draw(st.integers(0, 9), label="junk scenario?") == 0:
        return [verb, draw(st.sampled_from(_JUNK_SCENARIOS))]
    name = draw(st.sampled_from(scenario_names()), label="scenario")
    sc = get_scenario(name)
    flags = ["--seed"] + ["--" + o.name.replace("_", "-") for o in sc.options]
    if verb == "montecarlo":
        flags += ["--runs", "--workers", "--scheduler"]
    flag = draw(st.sampled_from(flags), label="flag")
    choices = {"--" + o.name.replace("_", "-") for o in sc.options if o.choices}
    value = draw(st.sampled_from(_JUNK_TEXT["choice" if flag in choices else flag]), label="value")
    value = files.get(value, value)
    return [verb, name, flag, value]


@pytest.fixture(scope="module")
def course_files(tmp_path_factory):
    """Course 'files' that are not one: a directory, a non-TOML file, an empty file."""
    d = tmp_path_factory.mktemp("courses")
    (d / "junk.toml").write_text("[course\nthis is not toml = = =")
    (d / "empty.toml").write_text("")
    return {"@dir": str(d), "@junkfile": str(d / "junk.toml"), "@emptyfile": str(d / "empty.toml")}


@pytest.mark.usefixtures("no_work")
@settings(FUZZ, max_examples=250)
@given(data=st.data())
def test_cli_junk_is_one_line_exit_2_before_any_work(data, course_files, tmp_path_factory):
    """run / montecarlo / codegen with one junk value: exit 2 and one ``error:`` line
    from the installed entry point (rotorlab.cli:main), and the same line through
    CliRunner for the mistakes the commands find themselves; no traceback, no simulation
    or campaign started, and nothing left in --out / --db."""
    from typer.testing import CliRunner

    from rotorlab.cli import app

    args = data.draw(_cli_calls(course_files))
    work = tmp_path_factory.mktemp("cli")
    if args[0] == "montecarlo":
        args += ["--db", str(work / "m.sqlite")]
    if args[0] == "codegen" or data.draw(st.booleans(), label="--out"):
        args += ["--out", str(work / "out")]
    try:
        code, out, err = _main(args)
        lines = err.splitlines()  # exactly one line: no blank line from a progress bar either
        assert code == 2 and out == "", (args, code, out, err)
        assert len(lines) == 1 and lines[0].startswith("error: "), (args, err)
        if not lines[0][len("error: ") :].startswith(_PARSER_ERRORS):
            # a mistake the command itself found: the same one line through CliRunner
            # (parser mistakes are typer's multi-line usage box there; rendering it would
            # also fix typer's help width for the rest of the session)
            res = CliRunner().invoke(app, args)
            assert res.exit_code == 2, (args, res.output, res.exception)
            assert isinstance(res.exception, SystemExit), (args, res.exception)
            assert res.output == err, (args, res.output, err)
    except _WorkStarted:
        pytest.fail(f"rotorlab {args} started a simulation or campaign on junk")
    assert list(work.iterdir()) == [], (args, list(work.iterdir()))


# ------------------------------------------------------------------ regressions
# The exact inputs the fuzzing above found leaking (numpy / Python errors, RuntimeWarnings,
# silently accepted junk, or work started on junk), each now a RotorlabError with the fix.


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"u_min": "abc"}, ParameterError, "u_min must be a number"),
        ({"x_max": 10**400}, NonFiniteError, "x_max holds an integer too large"),
        ({"du_max": np.array([1.0 + 1.0j])}, ParameterError, "du_max must be real"),
        ({"u_min": np.inf}, NonFiniteError, "u_min has an entry inf"),
        ({"F_x": [[1.0, 0.0]], "f": {"a": 1}}, ParameterError, "f must be a number"),
        ({"soft": np.zeros((0, 0))}, ArgumentTypeError, "soft must be True or False"),
        ({"soft": "yes"}, ArgumentTypeError, "soft must be True or False"),
        ({"prestabilize": np.zeros((0, 0))}, ArgumentTypeError, "prestabilize must be"),
        ({"disturbance": np.zeros((0, 0))}, InvalidOptionError, "disturbance must be None"),
        ({"slack_quadratic": None}, InvalidWeightError, "slack_quadratic must be a real"),
        ({"slack_quadratic": 1e308, "soft": True, **BOUNDED}, InvalidWeightError, "overflow"),
        ({"tracked": _Opaque()}, InvalidNamesError, "tracked must be a sequence"),
        ({"tracked": "y0"}, InvalidNamesError, r"write \['y0'\]"),
        ({"disturbance": "input", "disturbance_channels": _Opaque()}, InvalidNamesError, "seq"),
    ],
    ids=repr,
)
def test_mpc_design_regressions(kwargs, error, match):
    with pytest.raises(error, match=match):
        mpc(DSYS, Q2, R1, 5, **kwargs)


@pytest.mark.parametrize("horizon", [10**6, 10**12, 10**400])
def test_mpc_horizon_too_long_for_memory_is_refused_with_the_longest_one(horizon):
    """Found: N = 1e6 asked numpy for 14.6 TiB (MemoryError), N = 10**400 for an array
    beyond numpy's dimension limit (ValueError)."""
    with pytest.raises(InvalidOptionError, match="use at most N = 3726"):
        mpc(DSYS, Q2, R1, horizon)
    with pytest.raises(InvalidOptionError, match="too long"):
        prediction_matrices(A2, B2, horizon)


def test_mpc_overflowing_predictions_and_products_are_refused():
    """Found: A^k overflowed in prediction_matrices (RuntimeWarning), and K = (R + B'PB)^-1
    B'PA overflowed for a terminal weight near the weight limit."""
    with pytest.raises(NonFiniteError, match="overflow within the horizon"):
        prediction_matrices(np.full((2, 2), 1e308), B2, 5)
    with pytest.raises(DimensionError, match="square"):
        prediction_matrices(np.zeros((2, 0)), B2, 5)
    big_a = StateSpace(np.full((2, 2), 1e100), B2, np.array([[1.0, 0.0]]), dt=0.05)
    with pytest.raises(NonFiniteError, match="overflow within the horizon N = 10"):
        mpc(big_a, Q2, R1, 10, P=np.eye(2))
    big_b = StateSpace(A2, np.full((2, 1), 1e80), np.array([[1.0, 0.0]]), dt=0.05)
    with pytest.raises(NonFiniteError, match="the MPC problem overflows floating point"):
        mpc(big_b, Q2, R1, 10, P=1e150 * np.eye(2))  # S^T P S ~ 1e310


def test_system_entries_that_would_overflow_a_design_are_refused():
    """Found through mpc: lqr's A^T P A overflowed (RuntimeWarning in design/lqr.py) for
    entries of 1e200; every design's check_system now bounds them."""
    huge = StateSpace(np.full((2, 2), -1e200), B2, np.array([[1.0, 0.0]]), dt=0.05)
    for design in (lambda: lqr(huge, Q2, R1), lambda: mpc(huge, Q2, R1, 5)):
        with pytest.raises(ParameterError, match="rescale the states"):
            design()


def test_cross_weights_that_would_overflow_are_refused():
    """Found by test_hardening_fuzz's lqr fuzzing (seed-dependent) while checking this
    file's fixes: a cross weight N of 1e300 overflowed N R^-1 N^T (RuntimeWarning in
    design/lqr.py); cross weights now have the weights' bound."""
    from rotorlab.design import kalman

    sys_c = StateSpace(np.array([[0.0, 1.0], [-2.0, -0.5]]), [[0.0], [1.0]], [[1.0, 0.0]])
    with pytest.raises(InvalidWeightError, match="would overflow"):
        lqr(sys_c, Q2, R1, np.full((2, 1), 1e300))
    with pytest.raises(InvalidWeightError, match="would overflow"):
        kalman(DSYS, Q2, R1, G=np.eye(2), N=np.full((2, 1), 1e300))


def test_mpc_law_regressions():
    d = _DESIGNS["bounded"]
    with pytest.raises(ArgumentTypeError, match="needs an MPCDesign"):
        MPC(None)  # was a bare TypeError
    with pytest.raises(InvalidOptionError, match="solver must be one of"):
        MPC(d, solver=np.zeros((0, 0)))  # was numpy's "truth value of an empty array"
    with pytest.raises(ParameterError, match="tol must be a real number"):
        MPC(d, tol="abc")  # was float()'s ValueError
    law = MPC(d)
    with pytest.raises(ParameterError, match="u_prev must"):
        law.init("abc")
    with pytest.raises(ParameterError, match="u_prev must be real"):
        law.init(np.array([1.0 + 1.0j]))  # was cast to real with a ComplexWarning
    s = law.init()
    with pytest.raises(DimensionError, match="one sample of 2 entries"):
        law.step(s, np.zeros(3), np.zeros(1))  # was numpy's matmul error
    with pytest.raises(DimensionError, match="step each run of a batch on its own"):
        law.step(s, np.zeros((2, 2)), np.zeros(1))  # was numpy's concatenate error
    u, _ = law.step(s, [0.5, 0.0], [0.0])  # lists: was AttributeError (no tobytes)
    assert np.all(np.isfinite(u))


_BAD_SAMPLES = [
    ([np.nan, 0.0], [0.0]),
    ([np.inf, 0.0], [0.0]),
    ([0.0, 0.0], [np.inf]),
    ([1e308, 1e308], [0.0]),
    ([0.0, 0.0], [1e308]),
    ([1e30, 0.0], [0.0]),  # finite, but the solvers read 1e30 as infinite
]


@pytest.mark.parametrize("solver", ["daqp", "osqp", "osqp-sparse"])
@pytest.mark.parametrize(("x", "r"), _BAD_SAMPLES, ids=repr)
def test_mpc_non_finite_sample_gives_a_nan_command_without_solving(solver, x, r):
    """Found: NaN gave a NaN command reported as status "optimal" (DAQP), inf a
    RuntimeWarning, and 1e308 with osqp-sparse made OSQP's C library print "ERROR in
    osqp_update_data_vec" and return a finite, meaningless command as "solved"."""
    law = MPC(_DESIGNS["bounded"], solver=solver)
    s0 = law.init()
    u, s = law.step(s0, np.array(x), np.array(r))
    assert np.all(np.isnan(u)) and u.shape == (1,)
    assert s.info.fallback == "non-finite" and s.info.status == "non-finite input"
    assert s.u_prev is s0.u_prev and s.lam is s0.lam  # the rest of the state is kept


def test_mpc_batch_in_the_numpy_loop_is_a_rotorlab_error():
    """Found: simulate(..., x0 of shape (N, n), fast=False) with an MPC leaked numpy's
    concatenate error from MPC.step; the message now says how to run a batch."""
    op = _PEND.equilibrium("down-up")
    x_eq = np.asarray(op.x, dtype=float)
    law = MPC(mpc(_PSYS, _QP, _RP, 10, u_min=-1.0, u_max=1.0), x_eq=x_eq)
    with pytest.raises(DimensionError, match=r"fast=True"):
        _simulate(
            FullStateOutput(_PEND),
            law,
            x0=np.array([x_eq, x_eq]),
            t_final=0.02,
            dt_law=0.01,
            fast=False,
        )


def test_allocation_regressions():
    M, fm = _ALLOC.mixer, _ALLOC.f_max
    with pytest.raises(ParameterError, match="mixer must"):
        RotorPriorityAllocation("abc", fm)  # was float()'s ValueError
    with pytest.raises(ParameterError, match="mixer must be real"):
        RotorPriorityAllocation(M + 1j * np.eye(4), fm)  # was cast with a ComplexWarning
    with pytest.raises(ParameterError, match="f_max"):
        RotorPriorityAllocation(M, None)  # was isfinite's TypeError
    with pytest.raises(ParameterError, match="f_max"):
        RotorPriorityAllocation(M, np.array([[1e300]]))  # was float()'s TypeError
    with pytest.raises(ArgumentTypeError, match="rotor_thrusts_to_inputs"):
        RotorPriorityAllocation.for_model(None)  # was AttributeError
    with pytest.raises(ArgumentTypeError, match="Controller protocol"):
        Allocated(None, _ALLOC)  # was AttributeError
    with pytest.raises(ArgumentTypeError, match="RotorPriorityAllocation"):
        Allocated(_INNER, "mixer")
    with pytest.raises(ParameterError, match="u must"):
        _ALLOC("abc")
    with pytest.raises(ParameterError, match="u must"):
        _ALLOC.rotor_thrusts(None)  # was IndexError
    # an infinite thrust was allocated to full thrust (34 N), hiding the divergence; other
    # infinite commands gave RuntimeWarnings
    for u in ([np.inf, 0, 0, 0], [0, np.inf, 0, 0], [np.inf, -np.inf, 0, 0], [0, 0, 0, np.nan]):
        assert np.all(np.isnan(_ALLOC(np.array(u, dtype=float))))
    assert np.all(np.isnan(_ALLOC(np.full(4, -1e308))))  # was an overflow RuntimeWarning
    both = _ALLOC(np.array([[np.inf, 0, 0, 0], [1.0, 0, 0, 0]]))
    assert np.all(np.isnan(both[0])) and np.all(np.isfinite(both[1]))  # per row


def test_scheduled_state_feedback_regressions():
    with pytest.raises(ArgumentTypeError, match="nonlinear model"):
        ScheduledStateFeedback(**{**_SCHED_OK, "model": None})  # was AttributeError
    with pytest.raises(ParameterError, match="dt"):
        ScheduledStateFeedback(**{**_SCHED_OK, "dt": None})  # was isfinite's TypeError
    with pytest.raises(InvalidWeightError):
        ScheduledStateFeedback(**{**_SCHED_OK, "R": -1e308})  # was an overflow warning
    s = _SCHED.init()
    with pytest.raises(ParameterError, match="x must"):
        _SCHED.step(s, "abc", _R_EQ)  # was float()'s ValueError
    with pytest.raises(ParameterError, match="Riccati matrix P"):
        _SCHED.step(None, _X_EQ, _R_EQ)  # was numpy's matmul error
    with pytest.raises(DimensionError, match="Riccati matrix P"):
        _SCHED.step(np.eye(3), _X_EQ, _R_EQ)
    with pytest.raises(NonFiniteError, match="non-finite state x"):
        _SCHED.step(s, np.full(4, np.inf), _R_EQ)  # was a RuntimeWarning
    with pytest.raises(NonFiniteError, match="non-finite reference"):
        _SCHED.step(s, _X_EQ, np.full(5, np.nan))  # was a RuntimeWarning in the model
    with pytest.raises(NonFiniteError, match="Jacobian"):
        _SCHED.step(s, _X_EQ, np.full(5, 1e308))  # was an overflow RuntimeWarning
    with pytest.raises(DimensionError, match="u_ref"):
        _SCHED.discrete_model(_X_EQ, [])  # was IndexError


@pytest.mark.usefixtures("no_work")
@pytest.mark.parametrize(
    ("scenario", "kwargs", "match"),
    [
        ("quad-course", {"controller": np.array(["lqr", "lqi"])}, "controller must be one of"),
        ("pendulum-lqr", {"task": np.array([1.0, 2.0])}, "task must be one of"),
        ("quad-course", {"payload": "abc"}, "payload must be"),
        ("quad-course", {"payload": 10**400}, "payload must be"),
        ("quad-course", {"payload": 5.0}, "too heavy"),  # was refused only after the design
        ("quad-course", {"course": 5}, "course must be the path"),
        ("quad-course", {"course": "a\x00b"}, "NUL"),
        ("heli-lqr", {"dt_law": "abc"}, "dt_law must be"),
        ("heli-lqr", {"dt_law": 1e308}, "dt_law must be"),  # was simulated
        ("heli-lqr", {"dt_law": True}, "dt_law must be"),  # was 1 s
        ("eagle-attitude", {"dt_law": 10**400}, "dt_law must be"),  # was OverflowError
        ("quad-course", {"seed": "abc"}, "seed must be an integer"),  # after 6 s of design
        ("heli-lqr", {"seed": 1.5}, "seed must be an integer"),  # was truncated to 1
        ("pendulum-mpc", {"seed": None}, "seed must be an integer"),  # was random entropy
        ("pendulum-swingup", {"seed": -1}, "seed must be in"),
        ("heli-pd", {"out": 5}, "out must be a directory path"),
        ("pendulum-lqr", {"out": "/proc/rotorlab-x"}, "cannot write in out"),
        ("quad-course", {"plots": "no"}, "plots must be True or False"),  # was truthy
        ("pendulum-compare", {"progress": "abc"}, "progress must be None or a callable"),
    ],
    ids=repr,
)
def test_scenario_regressions(scenario, kwargs, match):
    from rotorlab.scenarios import get_scenario

    physical = ("payload", "dt_law")  # ParameterError: a physical value out of range
    error = ParameterError if set(kwargs) & set(physical) else InvalidOptionError
    with pytest.raises(error, match=match):
        get_scenario(scenario).run(**kwargs)


@pytest.mark.usefixtures("no_work")
@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["montecarlo", "quad-course", "--runs", str(2**63)], "--runs must be >= 1 and at most"),
        (["montecarlo", "heli-lqr", "--workers", str(10**6)], "--workers must be >= 1 and at"),
        (["run", "heli-lqr", "--dt-law", "5"], "--dt-law must be a finite number of seconds"),
        (["run", "heli-lqr", "--dt-law", "1e308"], "from 1e-05 to 1 s"),
        (["codegen", "heli-lqi", "--dt-law", "1e-300"], "from 1e-05 to 1 s"),
        (["run", "quad-course", "--payload", "5"], "too heavy"),  # had a blank line first
    ],
)
def test_cli_regressions(args, match, tmp_path):
    """Found: --runs 2**63, --workers 10**6 and --dt-law 5 / 1e308 started the campaign or
    the simulation; an error raised inside the scenario came after a blank line (the
    transient progress bar off a terminal)."""
    args = [*args, "--db" if args[0] == "montecarlo" else "--out", str(tmp_path / "x")]
    code, out, err = _main(args)
    assert code == 2 and out == "" and err.count("\n") == 1 and err.startswith("error: ")
    assert match in err, err
    assert list(tmp_path.iterdir()) == []
