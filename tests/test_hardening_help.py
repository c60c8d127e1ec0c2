"""Issue 19: the command line's help says what each option accepts, and the course report
says why a course was not finished."""

import json
from pathlib import Path

import pytest
from typer.main import get_command
from typer.testing import CliRunner

from rotorlab.cli import app
from rotorlab.report import format_report
from rotorlab.scenarios import get_scenario, scenario_names

runner = CliRunner()
README = Path(__file__).resolve().parents[1] / "README.md"
COMMANDS = ("run", "montecarlo", "codegen")


def _help(*args):
    result = runner.invoke(app, [*args, "--help"], env={"TERMINAL_WIDTH": "200"})
    assert result.exit_code == 0, result.output
    return result.output


@pytest.mark.parametrize("command", COMMANDS)
def test_help_shows_the_course_table_and_flags_as_flags(command):
    out = _help(command)
    assert "([course] table)" in out  # not swallowed as rich markup
    assert "<bool>" not in out  # --no-plots, --json, --resume, --float, --help are flags
    assert "--dt-law" in out


def test_list_help_shows_verbose_as_a_flag():
    out = _help("list")
    assert "--verbose" in out and "<bool>" not in out


@pytest.mark.parametrize("command", COMMANDS)
def test_every_scenario_option_is_a_flag_whose_help_lists_its_values(command):
    params = {p.name: p for p in get_command(app).commands[command].params}
    for name in scenario_names():
        for o in get_scenario(name).options:
            assert o.name in params, f"{command} has no --{o.name} ({name})"
            for choice in o.choices or ():
                assert str(choice) in params[o.name].help, (command, name, o.name, choice)


def test_list_verbose_prints_each_scenarios_options():
    result = runner.invoke(app, ["list", "--verbose"])
    assert result.exit_code == 0, result.output
    out = result.output
    blocks: dict[str, list[str]] = {}
    current = ""
    for line in out.splitlines():
        if line.startswith(" "):
            blocks[current].append(line.strip())
        else:
            current = line.split()[0]
            blocks[current] = []
    assert sorted(blocks) == scenario_names()
    for name, lines in blocks.items():
        assert len(lines) == max(1, len(get_scenario(name).options)), (name, lines)
    quad = "\n".join(blocks["quad-course"])
    assert "--controller" in quad and "[one of: lqr, lqi, lqg, esspc-hinf; default: lqg]" in quad
    assert "[course] table" in quad  # help text is not read as markup
    assert any(ln.startswith("--dt-law") for ln in blocks["heli-lqr"])
    assert "[one of: lqr, mpc; default: lqr]" in "\n".join(blocks["pendulum-swingup"])
    # plain `list` is unchanged: one line per scenario
    plain = runner.invoke(app, ["list"]).output.splitlines()
    assert len(plain) == len(scenario_names())


def test_dt_law_reaches_the_heli_scenario():
    result = runner.invoke(app, ["run", "heli-lqr", "--dt-law", "0.005", "--json", "--no-plots"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["dt_law"] == 0.005


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["run", "heli-lqr", "--dt-law", "0"], "--dt-law must be a finite number of seconds > 0"),
        (["run", "heli-lqr", "--dt-law", "nan"], "--dt-law must be a finite number"),
        (["run", "pendulum-lqr", "--dt-law", "0.01"], "has no option(s) --dt-law"),
        (["codegen", "heli-lqr", "--out", "x", "--dt-law", "-1"], "--dt-law must be"),
    ],
)
def test_bad_dt_law_is_one_clear_line(args, needle):
    result = runner.invoke(app, args)
    assert result.exit_code == 2
    out = result.output.strip()
    assert len(out.splitlines()) == 1 and out.startswith("error: ") and needle in out, out


def test_readme_example_reaches_no_checkpoint_and_says_why():
    line = "rotorlab run quad-course --controller lqr --reference steps --out out"
    text = README.read_text()
    assert line in text and "0/7" in text.split(line, 1)[1].split("rotorlab", 1)[0]
    result = runner.invoke(
        app, ["run", "quad-course", "--controller", "lqr", "--reference", "steps", "--no-plots"]
    )
    assert result.exit_code == 0, result.output
    assert "Number of checkpoints reached: 0/7" in result.output
    diagnosis = [ln for ln in result.output.splitlines() if ln.startswith("Diagnosis:")]
    assert len(diagnosis) == 1
    assert "no integral action" in diagnosis[0] and "0.1 kg payload" in diagnosis[0]
    assert "lqi or lqg" in diagnosis[0]


def _course_report(**changes):
    r = {
        "schema": "rotorlab.course-report/1",
        "scenario": "quad-course",
        "course": "default",
        "controller": "lqi",
        "estimator": "none",
        "reference": "steps",
        "payload_kg": 0.1,
        "seed": 0,
        "checkpoints_reached": 2,
        "checkpoints_total": 7,
        "segment_times_s": [1.0, 1.5],
        "average_time_s": 1.25,
        "total_time_s": None,
        "reference_time_s": 4.2,
        "time_ratio": None,
        "planned_time_s": None,
        "course_length_m": 18.0,
        "time_per_metre_s": None,
        "max_tilt_deg": 20.0,
        "peak_motor_command": 0.7,
        "saturation_fraction": 0.0,
        "time_in_saturation_s": 0.0,
        "rms_estimate_error_m": None,
        "plan_holds": 0,
        "outcome": "completed: reached t_final = 40 s",
    }
    r.update(changes)
    return r


def _diagnosis(report):
    return [ln for ln in format_report(report).splitlines() if ln.startswith("Diagnosis:")]


def test_unfinished_course_is_stated_plainly():
    (line,) = _diagnosis(_course_report())
    assert (
        "2/7 checkpoints" in line and "checkpoint 3 was not reached within the time limit" in line
    )
    (line,) = _diagnosis(_course_report(outcome="diverged: state not finite at t = 3 s"))
    assert "ended before checkpoint 3 (diverged: state not finite at t = 3 s)" in line
    # LQR without payload has nothing to sag under: plain statement, no payload advice
    (line,) = _diagnosis(_course_report(controller="lqr", payload_kg=0.0))
    assert "integral action" not in line and "time limit" in line


def test_finished_course_has_no_diagnosis():
    report = _course_report(checkpoints_reached=7, segment_times_s=[1.0] * 7, total_time_s=7.0,
                            time_ratio=1.66, time_per_metre_s=0.39, controller="lqr")  # fmt: skip
    assert _diagnosis(report) == []
