"""Issue 19: every user mistake on the command line is one line on stderr and exit 2,
found before any work, with no file or database left behind."""

from __future__ import annotations

import socket
import sqlite3
import time

import pytest
from typer.testing import CliRunner

from rotorlab.cli import app

runner = CliRunner()


def _one_line_error(result, needle):
    assert result.exit_code == 2, result.output
    out = result.output.strip()
    assert "Traceback" not in out
    assert len(out.splitlines()) == 1, out
    assert out.startswith("error: ")
    assert needle in out, out


@pytest.mark.parametrize("seed", ["-1", str(2**63)])
@pytest.mark.parametrize("verb", ["run", "montecarlo", "codegen"])
def test_seeds_outside_the_one_range_are_refused(tmp_path, verb, seed):
    args = [verb, "quad-course", "--seed", seed]
    if verb == "codegen":
        args += ["--out", str(tmp_path / "c")]
    if verb == "montecarlo":
        args += ["--db", str(tmp_path / "m.sqlite")]
    _one_line_error(runner.invoke(app, args), "--seed must be in 0..2**63 - 1")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("verb", ["run", "codegen"])
def test_out_that_cannot_be_written_fails_first(tmp_path, verb):
    f = tmp_path / "a-file"
    f.write_text("x")
    _one_line_error(runner.invoke(app, [verb, "quad-course", "--out", str(f)]), "not a directory")
    _one_line_error(runner.invoke(app, [verb, "quad-course", "--out", "/proc/x"]), "cannot write")
    # a nested new directory is probed and removed again when a later check fails
    out = tmp_path / "new" / "dir"
    _one_line_error(
        runner.invoke(app, [verb, "quad-course", "--out", str(out), "--payload", "nan"]),
        "--payload",
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


@pytest.mark.parametrize("payload", ["nan", "inf", "-1"])
def test_montecarlo_payload_must_be_finite_and_non_negative(tmp_path, payload):
    db = tmp_path / "m.sqlite"
    _one_line_error(
        runner.invoke(app, ["montecarlo", "quad-course", "--db", str(db), "--payload", payload]),
        "--payload must be a finite number >= 0 kg",
    )
    assert list(tmp_path.iterdir()) == []


def test_resume_needs_an_existing_result_store(tmp_path):
    base = ["montecarlo", "quad-course", "--resume", "--db"]
    missing = tmp_path / "missing.sqlite"
    _one_line_error(runner.invoke(app, [*base, str(missing)]), "there is no database")
    assert not missing.exists()
    _one_line_error(runner.invoke(app, [*base, str(tmp_path)]), "is a directory")
    text = tmp_path / "notes.sqlite"
    text.write_text("not a database at all, just some text that is long enough" * 20)
    _one_line_error(runner.invoke(app, [*base, str(text)]), "not a rotorlab result database")
    other = tmp_path / "other.sqlite"
    with sqlite3.connect(other) as con:
        con.execute("CREATE TABLE t (x)")
    _one_line_error(runner.invoke(app, [*base, str(other)]), "not a rotorlab result store")
    empty = tmp_path / "empty.sqlite"
    empty.write_bytes(b"")
    _one_line_error(runner.invoke(app, [*base, str(empty)]), "not a rotorlab result store")
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "empty.sqlite",
        "notes.sqlite",
        "other.sqlite",
    ]
    with sqlite3.connect(other) as con:  # untouched: no tables of ours added
        tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master")}
    assert tables == {"t"}


def test_db_that_cannot_be_created_fails_first(tmp_path):
    _one_line_error(
        runner.invoke(app, ["montecarlo", "quad-course", "--db", str(tmp_path / "no" / "m.db")]),
        "does not exist",
    )
    _one_line_error(
        runner.invoke(app, ["montecarlo", "quad-course", "--db", "/proc/m.sqlite"]),
        "cannot create --db",
    )


def _closed_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_scheduler_addresses_that_do_not_answer_fail_fast(tmp_path):
    db = tmp_path / "m.sqlite"
    base = ["montecarlo", "quad-course", "--runs", "2", "--db", str(db), "--scheduler"]
    _one_line_error(runner.invoke(app, [*base, "notanaddress"]), "not a scheduler address")
    t0 = time.perf_counter()
    _one_line_error(
        runner.invoke(app, [*base, f"tcp://127.0.0.1:{_closed_port()}"]), "no Dask scheduler"
    )
    with socket.socket() as silent:  # accepts connections, never speaks
        silent.bind(("127.0.0.1", 0))
        silent.listen()
        port = silent.getsockname()[1]
        _one_line_error(
            runner.invoke(app, [*base, f"tcp://127.0.0.1:{port}"]),
            "does not answer as a Dask scheduler",
        )
    # refused at once; the silent peer within the 5 s greeting timeout
    assert time.perf_counter() - t0 < 10.0
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["montecarlo", "quad-course", "--runs", "abc"], "Invalid value for '--runs'"),
        (["run", "quad-course", "--bogus", "1"], "No such option: --bogus"),
        (["codegen"], "Missing argument"),
    ],
)
def test_parser_mistakes_are_one_line_and_exit_2(args, needle):
    """The installed command's entry point (rotorlab.cli:main) turns the argument parser's
    usage errors into one `error:` line too (typer would print a multi-line box)."""
    import subprocess
    import sys

    res = subprocess.run(
        [sys.executable, "-m", "rotorlab.cli", *args], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], res.stderr
    assert res.stdout == ""


@pytest.mark.parametrize(
    ("scenario", "module", "run_length"),
    [
        ("heli-pd", "heli", "pd.step_duration = 5 s"),
        ("heli-all", "heli", "pd.step_duration = 5 s"),
        ("eagle-attitude", "eagle", "run.duration = 30 s"),
        ("robust-track", "robust", "track.t_final = 8 s"),
    ],
)
@pytest.mark.parametrize("verb", ["run", "montecarlo", "codegen"])
def test_law_period_must_divide_the_runs_before_any_design(
    tmp_path, monkeypatch, verb, scenario, module, run_length
):
    """A --dt-law that is not a whole fraction of the scenario's run lengths is refused by
    the option check, naming a period that divides them (a CLI user cannot change the run
    lengths): no design is started (the scenario's setup must not be reached)."""
    import importlib
    import re

    from rotorlab.scenarios import get_scenario

    mod = importlib.import_module(f"rotorlab.scenarios.{module}")

    def no_design(*args, **kwargs):
        raise AssertionError("the design started before dt_law was checked")

    for name in ("setup", "cascade_law", "robust_law", "lqr_law"):
        if hasattr(mod, name):
            monkeypatch.setattr(mod, name, no_design)
    args = [verb, scenario, "--dt-law", "0.007"]
    if verb == "codegen":
        args += ["--out", str(tmp_path / "c")]
    if verb == "montecarlo":
        args += ["--db", str(tmp_path / "m.sqlite")]
    res = runner.invoke(app, args)
    if verb != "run" and "dt_law" not in res.output:
        # the scenario has no such capability: the capability error comes first
        assert res.exit_code == 2 and "Traceback" not in res.output
        return
    _one_line_error(res, f"does not divide this scenario's {run_length}")
    offered = [float(v) for v in re.findall(r"([0-9.e-]+) s", res.output.split("choose")[1])]
    assert offered, res.output
    opt = next(o for o in get_scenario(scenario).options if o.name == "dt_law")
    for v in offered:
        assert opt.check(v) == v  # every offered period passes the same check
    assert list(tmp_path.iterdir()) == []
