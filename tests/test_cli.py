"""The rotorlab command through typer's CliRunner: list, run, --json, --out, user errors."""

import json

import pytest
from typer.testing import CliRunner

from rotorlab.cli import app

runner = CliRunner()


def _one_line_error(result, needle):
    assert result.exit_code == 2
    out = result.output.strip()
    assert "Traceback" not in out
    assert len(out.splitlines()) == 1, out
    assert out.startswith("error: ")
    assert needle in out


def test_list_shows_quad_course_with_one_line():
    result = runner.invoke(app, ["list"])
    assert result.exit_code == 0
    lines = [ln for ln in result.output.splitlines() if ln.startswith("quad-course")]
    assert len(lines) == 1
    assert "7-checkpoint" in lines[0]


def test_unknown_scenario_is_one_clear_line():
    _one_line_error(runner.invoke(app, ["run", "nope"]), "unknown scenario 'nope'")


def test_negative_payload_is_one_clear_line():
    _one_line_error(
        runner.invoke(app, ["run", "quad-course", "--payload", "-0.1"]),
        "--payload must be a finite number >= 0",
    )


def test_bad_controller_is_one_clear_line():
    _one_line_error(
        runner.invoke(app, ["run", "quad-course", "--controller", "pid"]), "controller must be"
    )


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        (
            "[course]\nstart = [0, 0, 1]\nvolume_min = [-3, -3, 0]\nvolume_max = [3, 3, 3]\n"
            "checkpoints = [[1, 0, 1]]\n",
            "missing the field(s) ['time_limit_s']",
        ),
        (
            "[course]\nstart = [0, 0, 1]\ntime_limit_s = 10\nvolume_min = [-3, -3, 0]\n"
            "volume_max = [3, 3, 3]\ncheckpoints = [[1, 0, 1], [4, 0, 1]]\n",
            "checkpoint 2 [4.0, 0.0, 1.0] is outside the flight volume",
        ),
        ("[course\n", "not valid TOML"),
    ],
)
def test_bad_course_files_are_one_clear_line(tmp_path, body, needle):
    f = tmp_path / "course.toml"
    f.write_text(body)
    result = runner.invoke(app, ["run", "quad-course", "--course", str(f), "--no-plots"])
    _one_line_error(result, needle)


def test_run_json_is_the_machine_readable_report():
    result = runner.invoke(app, ["run", "quad-course", "--json", "--no-plots"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["checkpoints_reached"] == 7
    assert report["controller"] == "lqg"


def test_run_out_writes_report_trajectory_and_figure(tmp_path):
    result = runner.invoke(
        app,
        ["run", "quad-course", "--out", str(tmp_path), "--controller", "lqr", "--payload", "0"],
    )
    assert result.exit_code == 0, result.output
    assert "Number of checkpoints reached: 7/7" in result.stdout
    for name in ("report.txt", "report.json", "trajectory.csv", "course.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert (tmp_path / "course.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_montecarlo_refuses_bad_input_without_starting_a_cluster(tmp_path):
    db = tmp_path / "c.sqlite"
    db.write_text("")
    _one_line_error(
        runner.invoke(app, ["montecarlo", "quad-course", "--db", str(db)]), "pass --resume"
    )
    _one_line_error(runner.invoke(app, ["montecarlo", "nope"]), "unknown scenario")
    _one_line_error(
        runner.invoke(app, ["montecarlo", "quad-course", "--runs", "0"]), "--runs must be >= 1"
    )


@pytest.mark.slow
def test_montecarlo_runs_a_small_campaign_and_resumes(tmp_path):
    db = tmp_path / "c.sqlite"
    args = ["montecarlo", "quad-course", "--runs", "2", "--workers", "1", "--db", str(db)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "2/2 runs stored" in result.stdout
    assert "checkpoints_reached: mean 7" in result.stdout
    again = runner.invoke(app, [*args, "--resume"])
    assert again.exit_code == 0, again.output
    assert "2/2 runs stored" in again.stdout


def test_pendulum_equilibrium_and_task_reach_the_scenario():
    result = runner.invoke(
        app, ["run", "pendulum-lqr", "--equilibrium", "up-up", "--task", "track", "--json",
              "--no-plots"],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["equilibrium"] == "up-up" and report["task"] == "track"


def test_options_a_scenario_lacks_are_one_clear_line():
    _one_line_error(
        runner.invoke(app, ["run", "heli-lqr", "--equilibrium", "up-up"]),
        "has no option(s) --equilibrium",
    )


def test_text_report_nests_sections():
    result = runner.invoke(app, ["run", "heli-lqr", "--no-plots"])
    assert result.exit_code == 0, result.output
    # the nested steady_state section is indented under its key, not a dict repr
    assert "steady_state:\n  pitch_error_deg:" in result.output
