"""The ``rotorlab`` command: list and run the scenarios.

    rotorlab list [--verbose]
    rotorlab run quad-course [--out DIR] [--seed N] [--payload KG]
                             [--controller lqr|lqi|lqg|esspc-hinf]
                             [--estimator auto|none|kalman] [--reference auto|steps|planned]
                             [--course FILE] [--settings 004|FILE] [--no-plots] [--json]
    rotorlab run heli-lqi [--dt-law S]
    rotorlab run pendulum-mpc [--params IDENTIFIED.toml]
    rotorlab montecarlo quad-course --runs N [--workers K | --scheduler ADDRESS]
                             [--db FILE] [--resume] [--payload KG_MAX] [--seed N]
    rotorlab codegen quad-course --out DIR [--float]
    rotorlab identify RIG LOG.csv [LOG2.csv ...] --free L1,m1,c1 [--validate V.csv ...]
                             --out DIR [--initial PARAMS.toml] [--x0 zero|measured]
                             [--free-x0 STATE,...] [--predictor simulation|kalman
                             --noise NOISE.toml] [--no-highpass] [--no-plots] [--json]

User errors (unknown scenario, bad option, invalid course file, a payload that is negative
or not finite, a --dt-law outside 1e-5..1 s, a seed outside 0..2**63 - 1, --runs outside
1..10**7, --workers outside 1..512, an --out or --db that cannot be written, a --resume
database that is missing or not a result store, a scheduler address that is malformed or
does not answer) print one line ``error: ...`` on stderr and exit with status 2, before
any simulation starts; no traceback, and no file or database is left behind. A campaign
none of whose runs could be stored exits with status 1 (one line).
"""

from __future__ import annotations

import os

# Small matrices: threaded BLAS only adds contention (set before NumPy is imported).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import json
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    SpinnerColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from rotorlab.errors import RotorlabError

__all__ = ["app", "main"]

app = typer.Typer(
    name="rotorlab",
    help="rotorlab: run the reference documents' experiments as scenarios.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


#: Seeds every command accepts (the result store keeps them as signed 64-bit integers).
SEED_MAX = 2**63 - 1

#: Most runs one ``montecarlo`` campaign plans (a hundred days of 1 s runs on 2 cores):
#: more is a typo, or a study to split into campaigns.
MAX_RUNS = 10_000_000

#: Most local Dask worker processes ``montecarlo --workers`` starts (each is a Python
#: process with NumPy: more than this thrashes any one machine; use --scheduler).
MAX_WORKERS = 512


class _FlagHelpCommand(typer.core.TyperCommand):
    """A command whose help shows boolean flags as flags (no ``<bool>`` value column)."""

    def get_params(self, ctx: Any) -> list[Any]:
        params = super().get_params(ctx)
        for p in params:
            if getattr(p, "is_flag", False) and p.metavar is None:
                p.metavar = ""
        return params


# Help strings are rich markup: a literal "[" is escaped (escape()), or rich swallows "[course]".
_SCENARIO_HELP = "scenario name (see `rotorlab list`; `rotorlab list --verbose` for its options)"
_COURSE_HELP = escape("quad-course: course TOML file ([course] table)")
_COURSE_SEED_HELP = (
    "quad-course: fly the course planning.varied_course draws from this seed (0..2**52-1) "
    "in the course's volume"
)
# quad-course's generated courses, the same options on run, montecarlo and codegen (run
# and codegen refuse --random-courses with the fix: it is a campaign's)
_CourseSeed = Annotated[int | None, typer.Option("--course-seed", help=_COURSE_SEED_HELP)]
_RandomCourses = Annotated[
    bool,
    typer.Option(
        "--random-courses",
        help="quad-course, montecarlo only: each run flies a generated course of its own (its "
        "course_seed is stored with the run)",
    ),
]
_SETTINGS_HELP = (
    "quad-course: settings loaded over its TOML: 004 (004 as published: Tustin at 0.05 s, "
    "its weights and linear Kalman filter), 004-literal, 004-input-noise, or a TOML file"
)
# quad-course's settings, the same option on run, montecarlo and codegen
_Settings = Annotated[str | None, typer.Option("--settings", help=_SETTINGS_HELP)]
_CONTROLLER_HELP = (
    "quad-course: lqr, lqi, lqg or esspc-hinf (003's E-SSPC + H-inf cascade); "
    "pendulum-swingup: lqr or mpc; robust-seastates: all, esspc-hinf, lqr or lqi"
)
_REFERENCE_HELP = (
    "quad-course: auto (the settings': planned; 004: steps), steps or planned; "
    "robust-track, -disturbance: step or quintic"
)
_ESTIMATOR_HELP = (
    "quad-course: auto, none or kalman (esspc-hinf: auto or none); pendulum-lqr, -mpc, "
    "-compare: luenberger, kalman or none"
)
_EQUILIBRIUM_HELP = "pendulum-lqr, -mpc, -compare, -delay: down-down, up-down, down-up or up-up"
_TASK_HELP = "pendulum-lqr, -mpc, -compare: regulate or track"
_PARAMS_HELP = (
    "pendulum-lqr, -mpc, -compare: parameter TOML (rotorlab identify's identified.toml) "
    "the laws are designed with (run, codegen; not montecarlo)"
)
_DT_LAW_HELP = (
    "heli-*, eagle-attitude: law period in s (default: the data's run.dt_law, 0.002 s for "
    "heli-*, 0.005 s for eagle-attitude)"
)


def _fail(message: str, code: int = 2) -> None:
    typer.echo(f"error: {' '.join(str(message).split())}", err=True)
    raise typer.Exit(code=code)


def _check_seed(seed: int) -> None:
    if not 0 <= seed <= SEED_MAX:
        _fail(f"--seed must be in 0..2**63 - 1 ({SEED_MAX}), got {seed}.")


def _check_payload(payload: float | None) -> None:
    import math

    if payload is not None and not (math.isfinite(payload) and payload >= 0):
        _fail(f"--payload must be a finite number >= 0 kg, got {payload:g}.")


def _check_dt_law(dt_law: float | None) -> None:
    import math

    from rotorlab.scenarios.registry import DT_LAW_RANGE

    lo, hi = DT_LAW_RANGE
    if dt_law is not None and not (math.isfinite(dt_law) and lo <= dt_law <= hi):
        _fail(
            f"--dt-law must be a finite number of seconds > 0, from {lo:g} to {hi:g} s (the "
            f"rigs' laws run at 0.002-0.005 s), got {dt_law:g}."
        )


def _check_out_dir(out: Path | None, option: str = "--out") -> None:
    """``out`` can be a directory we write in (:func:`rotorlab.scenarios.writable_dir`)."""
    from rotorlab.scenarios.registry import writable_dir

    if out is None:
        return
    try:
        writable_dir(out, option)
    except RotorlabError as exc:
        _fail(str(exc))


def _check_db(db: Path, resume: bool) -> None:
    """``db`` can be created (new campaign) or is a result store (resume)."""
    from rotorlab.campaign import ResultStore

    if db.is_dir():
        _fail(f"--db {db} is a directory; give a database file.")
    if resume:
        if not db.exists():
            _fail(f"--resume: there is no database {db}; start the campaign without --resume.")
        try:
            ResultStore(db, create=False).close()
        except RotorlabError as exc:
            _fail(f"--resume: {exc}")
        return
    if db.exists():
        _fail(f"{db} exists; pass --resume to continue it or choose another --db.")
    parent = db.parent if str(db.parent) else Path(".")
    if not parent.is_dir():
        _fail(f"--db {db}: the directory {parent} does not exist.")
    try:
        probe = parent / f".{db.name}.rotorlab-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        _fail(f"cannot create --db {db}: {exc.strerror or exc}.")


def _remove_db(db: Path) -> None:
    for p in (db, db.with_name(db.name + "-wal"), db.with_name(db.name + "-shm")):
        p.unlink(missing_ok=True)


@app.command("list", cls=_FlagHelpCommand)
def list_scenarios(
    verbose: Annotated[
        bool,
        typer.Option(
            "--verbose", "-v", help="also each scenario's options: default, accepted values, help"
        ),
    ] = False,
) -> None:
    """Show the scenarios, one line each (with --verbose, their `run` options too)."""
    from rotorlab.scenarios import get_scenario, scenario_names

    console = Console()
    for name in scenario_names():
        sc = get_scenario(name)
        console.print(
            f"[bold]{escape(name):<16}[/] {escape(sc.description)}", highlight=False, soft_wrap=True
        )
        if verbose:
            for line in _option_lines(sc):
                console.print(escape(line), highlight=False, soft_wrap=True)


def _option_lines(sc: Any) -> list[str]:
    """One line per option of ``sc``: the flag, its help, its default and accepted values."""
    if not sc.options:
        return ["    (no options)"]
    lines = []
    for o in sc.options:
        extra = []
        if o.choices is not None:
            extra.append("one of: " + ", ".join(map(str, o.choices)))
        if o.default is not None:
            extra.append(f"default: {o.default}")
        tail = f" [{'; '.join(extra)}]" if extra else ""
        lines.append(f"    --{o.name.replace('_', '-'):<13} {o.help}{tail}")
    return lines


@app.command("run", cls=_FlagHelpCommand)
def run(
    scenario: Annotated[str, typer.Argument(help=_SCENARIO_HELP)],
    out: Annotated[
        Path | None, typer.Option(help="write report (text, JSON), trajectory CSV, figures here")
    ] = None,
    seed: Annotated[int, typer.Option(help="seed of the measurement noise, 0..2**63-1")] = 0,
    payload: Annotated[
        float | None, typer.Option(help="payload in kg the controller does not know")
    ] = None,
    controller: Annotated[str | None, typer.Option(help=_CONTROLLER_HELP)] = None,
    estimator: Annotated[str | None, typer.Option(help=_ESTIMATOR_HELP)] = None,
    reference: Annotated[str | None, typer.Option(help=_REFERENCE_HELP)] = None,
    course: Annotated[Path | None, typer.Option(help=_COURSE_HELP)] = None,
    equilibrium: Annotated[str | None, typer.Option(help=_EQUILIBRIUM_HELP)] = None,
    task: Annotated[str | None, typer.Option(help=_TASK_HELP)] = None,
    dt_law: Annotated[float | None, typer.Option("--dt-law", help=_DT_LAW_HELP)] = None,
    params: Annotated[Path | None, typer.Option(help=_PARAMS_HELP)] = None,
    course_seed: _CourseSeed = None,
    random_courses: _RandomCourses = False,
    settings: _Settings = None,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="do not draw figures")] = False,
    json_out: Annotated[
        bool, typer.Option("--json", help="print the machine-readable report on stdout")
    ] = False,
) -> None:
    """Run one scenario and print its report."""
    from rotorlab.scenarios import get_scenario, report_text

    given = _given(payload, controller, estimator, reference, course, equilibrium, task, dt_law)
    given["params"] = None if params is None else str(params)
    given["course_seed"] = course_seed
    given["random_courses"] = True if random_courses else None
    given["settings"] = settings
    try:
        sc = get_scenario(scenario)
        options = _scenario_options(sc, given)
        _check_seed(seed)
        _check_payload(payload)
        _check_dt_law(dt_law)
        _check_out_dir(out)
        console = Console(stderr=True)
        with Progress(
            SpinnerColumn(),
            TextColumn("{task.description}"),
            TimeElapsedColumn(),
            console=console,
            transient=True,
            # off the terminal (a pipe, a log) a transient bar would only leave a blank
            # line before an error: the error stays the one line on stderr
            disable=json_out or not console.is_terminal,
        ) as bar:
            bar_task = bar.add_task(f"{scenario}: start", total=None)

            def progress(stage: str) -> None:
                bar.update(bar_task, description=f"{scenario}: {stage}")

            report = sc.run(seed=seed, out=out, plots=not no_plots, progress=progress, **options)
    except RotorlabError as exc:
        _fail(str(exc))
        return
    if json_out:
        typer.echo(json.dumps(report, indent=2))
    else:
        typer.echo(report_text(sc, report), nl=False)
        if out is not None:
            typer.echo(f"wrote {', '.join(sorted(report.get('files', {}).values()))}")


def _given(
    payload: float | None,
    controller: str | None,
    estimator: str | None,
    reference: str | None,
    course: Path | None,
    equilibrium: str | None,
    task: str | None,
    dt_law: float | None = None,
) -> dict[str, Any]:
    """The scenario options of the command line (None: not given)."""
    return {
        "payload": payload,
        "controller": controller,
        "estimator": estimator,
        "reference": reference,
        "course": None if course is None else str(course),
        "equilibrium": equilibrium,
        "task": task,
        "dt_law": dt_law,
    }


def _scenario_options(sc: Any, given: dict[str, Any]) -> dict[str, Any]:
    """The options given on the command line that the scenario takes (error for others)."""
    names = {o.name for o in sc.options}
    options = {k: v for k, v in given.items() if v is not None}
    unsupported = sorted(set(options) - names)
    if unsupported:
        _fail(
            f"scenario {sc.name!r} has no option(s) "
            + ", ".join(f"--{k.replace('_', '-')}" for k in unsupported)
            + "."
        )
    return options


@app.command("montecarlo", cls=_FlagHelpCommand)
def montecarlo(
    scenario: Annotated[str, typer.Argument(help=_SCENARIO_HELP)],
    runs: Annotated[int, typer.Option(help="number of runs")] = 20,
    workers: Annotated[int, typer.Option(help="local Dask workers")] = 2,
    scheduler: Annotated[
        str | None, typer.Option(help="address of a running Dask scheduler (tcp://...)")
    ] = None,
    db: Annotated[Path, typer.Option(help="SQLite result store")] = Path("campaign.sqlite"),
    resume: Annotated[
        bool, typer.Option("--resume", help="keep stored runs, compute only the missing ones")
    ] = False,
    seed: Annotated[int, typer.Option(help="root seed of the per-run seeds, 0..2**63-1")] = 0,
    payload: Annotated[
        float | None,
        typer.Option(help="quad-course: payloads are drawn uniformly in [0, PAYLOAD] kg"),
    ] = None,
    controller: Annotated[str | None, typer.Option(help=_CONTROLLER_HELP)] = None,
    estimator: Annotated[str | None, typer.Option(help=_ESTIMATOR_HELP)] = None,
    reference: Annotated[str | None, typer.Option(help=_REFERENCE_HELP)] = None,
    course: Annotated[Path | None, typer.Option(help=_COURSE_HELP)] = None,
    equilibrium: Annotated[str | None, typer.Option(help=_EQUILIBRIUM_HELP)] = None,
    task: Annotated[str | None, typer.Option(help=_TASK_HELP)] = None,
    dt_law: Annotated[float | None, typer.Option("--dt-law", help=_DT_LAW_HELP)] = None,
    params: Annotated[Path | None, typer.Option(help=_PARAMS_HELP)] = None,
    course_seed: _CourseSeed = None,
    random_courses: _RandomCourses = False,
    settings: _Settings = None,
) -> None:
    """Run a Monte Carlo campaign of a scenario (what varies: each scenario's TOML)."""
    from rotorlab.campaign import Campaign
    from rotorlab.campaign.campaign import check_scheduler
    from rotorlab.scenarios import campaign_plan, get_scenario

    given = _given(payload, controller, estimator, reference, course, equilibrium, task, dt_law)
    given["params"] = None if params is None else str(params)
    given["course_seed"] = course_seed
    given["random_courses"] = True if random_courses else None
    given["settings"] = settings
    created = False
    try:
        sc = get_scenario(scenario)
        options = _scenario_options(sc, given)
        if not 1 <= runs <= MAX_RUNS:
            _fail(f"--runs must be >= 1 and at most {MAX_RUNS}, got {runs}.")
        if not 1 <= workers <= MAX_WORKERS:
            _fail(
                f"--workers must be >= 1 and at most {MAX_WORKERS} local processes, got {workers}; "
                "for more, start a Dask cluster and pass --scheduler."
            )
        _check_seed(seed)
        _check_payload(payload)
        _check_dt_law(dt_law)
        plan = campaign_plan(sc, **options)
        _check_db(db, resume)
        if scheduler is not None:
            scheduler = check_scheduler(scheduler)
        console = Console(stderr=True)
        with Progress(
            SpinnerColumn(),
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            TextColumn("eta"),
            TimeRemainingColumn(),
            console=console,
            transient=True,
            disable=not console.is_terminal,  # as in run: no blank line in a pipe or log
        ) as bar:
            bar_task = bar.add_task(f"{scenario}: runs", total=runs)

            def progress(done: int, total: int) -> None:
                bar.update(bar_task, completed=done, total=total)

            camp = Campaign(
                plan.scenario_fn,
                plan.distribution,
                runs,
                db,
                campaign_id=plan.campaign_id,
                root_seed=seed,
                scheduler=scheduler,
                n_workers=workers,
                progress=progress,
                config={"scenario": sc.name, "options": options, "varies": plan.varies},
            )
            created = not resume
            result = camp.resume() if resume else camp.run()
        summary = camp.summary(success=plan.success)
    except RotorlabError as exc:
        if created and _stored_nothing(db):
            _remove_db(db)
        _fail(str(exc))
        return
    except BaseException:
        if created and _stored_nothing(db):
            _remove_db(db)
        raise
    for err in result.errors:
        typer.echo(f"warning: {err}", err=True)
    if summary.n_stored == 0:
        if created:
            _remove_db(db)
        first = result.errors[0] if result.errors else "no run was stored"
        _fail(f"the campaign stored no run ({len(result.errors)} failed chunk(s)): {first}", 1)
    for line in _summary_lines(scenario, plan, summary, db):
        typer.echo(line)


def _stored_nothing(db: Path) -> bool:
    """True when ``db`` holds no stored run (or is not a readable result store)."""
    import sqlite3

    if not db.is_file():
        return False
    try:
        con = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True)
        try:
            return con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 0
        finally:
            con.close()
    except sqlite3.Error:
        return False


def _summary_lines(scenario: str, plan: Any, summary: Any, db: Path) -> list[str]:
    """The montecarlo summary: outcomes, the scenario's success, metric statistics."""
    c = summary.completed
    pct = round(100 * c.confidence)
    ci = f"{pct} % confidence interval"
    counts = summary.status_counts
    lines = [
        f"{scenario} ({plan.campaign_id}; per run: {plan.varies}): "
        f"{summary.n_stored}/{summary.n_runs} runs stored in {db}",
        "outcomes: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())),
        f"simulation completed (no divergence): {c.k}/{c.n} ({100 * c.p:.0f} %, {ci} "
        f"{100 * c.low:.0f}-{100 * c.high:.0f} %)",
    ]
    s = summary.success
    if s is not None:
        lines.append(
            f"success ({summary.success_metric} = 1; other outcomes count as failures): "
            f"{s.k}/{s.n} ({100 * s.p:.0f} %, {ci} {100 * s.low:.0f}-{100 * s.high:.0f} %)"
        )
    not_completed = ", ".join(f"{v} {k}" for k, v in sorted(counts.items()) if k != "completed")
    for name, mi in summary.metrics.items():
        left = c.k - mi.n
        parts = [f"n = {mi.n} completed runs"]
        if left:
            parts.append(f"{left} completed without a finite value")
        if not_completed:
            parts.append(f"no value: {not_completed}")
        lines.append(
            f"{name}: mean {mi.mean:.4g} (std {mi.std:.3g}; {ci} of the mean "
            f"{mi.low:.4g}..{mi.high:.4g}; {'; '.join(parts)})"
        )
    return lines


@app.command("codegen", cls=_FlagHelpCommand)
def codegen(
    scenario: Annotated[str, typer.Argument(help=_SCENARIO_HELP)],
    out: Annotated[Path, typer.Option(help="directory for the .h, .c, Makefile and test")],
    float_: Annotated[bool, typer.Option("--float", help="float instead of double")] = False,
    seed: Annotated[int, typer.Option(help="seed of the recorded reference flight")] = 0,
    payload: Annotated[float | None, typer.Option(help="quad-course: payload in kg")] = None,
    controller: Annotated[str | None, typer.Option(help=_CONTROLLER_HELP)] = None,
    estimator: Annotated[str | None, typer.Option(help=_ESTIMATOR_HELP)] = None,
    reference: Annotated[str | None, typer.Option(help=_REFERENCE_HELP)] = None,
    course: Annotated[Path | None, typer.Option(help=_COURSE_HELP)] = None,
    equilibrium: Annotated[str | None, typer.Option(help=_EQUILIBRIUM_HELP)] = None,
    task: Annotated[str | None, typer.Option(help=_TASK_HELP)] = None,
    dt_law: Annotated[float | None, typer.Option("--dt-law", help=_DT_LAW_HELP)] = None,
    params: Annotated[Path | None, typer.Option(help=_PARAMS_HELP)] = None,
    course_seed: _CourseSeed = None,
    random_courses: _RandomCourses = False,
    settings: _Settings = None,
) -> None:
    """Generate the ANSI C89 code of a scenario's flight law, with its recorded test vectors."""
    from rotorlab.codegen import generate_c
    from rotorlab.codegen.harness import record
    from rotorlab.scenarios import flight_law, get_scenario

    given = _given(payload, controller, estimator, reference, course, equilibrium, task, dt_law)
    given["params"] = None if params is None else str(params)
    given["course_seed"] = course_seed
    given["random_courses"] = True if random_courses else None
    given["settings"] = settings
    try:
        sc = get_scenario(scenario)
        options = _scenario_options(sc, given)
        _check_seed(seed)
        _check_payload(payload)
        _check_dt_law(dt_law)
        _check_out_dir(out)
        fl = flight_law(sc, seed=seed, **options)
        rec = record(fl.law, fl.y, fl.r)
        gen = generate_c(
            fl.law, fl.name, scalar="float" if float_ else "double", out_dir=out, recording=rec
        )
    except RotorlabError as exc:
        _fail(str(exc))
        return
    files = (gen.header, gen.source, gen.makefile, gen.test)
    typer.echo(f"wrote {', '.join(str(f) for f in files)} (make -C {out} test)")


@app.command("identify", cls=_FlagHelpCommand)
def identify(
    rig: Annotated[str, typer.Argument(help="rig: pendulum, helicopter, eagle or quadrotor")],
    logs: Annotated[list[Path], typer.Argument(help="training logs (CSV: t [s], inputs, outputs)")],
    free: Annotated[
        str, typer.Option(help="comma-separated parameters to identify, e.g. L1,m1,c1")
    ],
    out: Annotated[Path, typer.Option(help="write identified.toml, report (text, JSON), figures")],
    validate: Annotated[
        list[Path] | None, typer.Option(help="validation log (repeat for several)")
    ] = None,
    initial: Annotated[
        Path | None, typer.Option(help="parameter TOML to start from (default: the rig's)")
    ] = None,
    x0: Annotated[
        str, typer.Option(help="initial state: zero (from rest) or measured (drop test)")
    ] = "zero",
    free_x0: Annotated[
        str,
        typer.Option(
            help="comma-separated states whose initial values are estimated per log "
            "(starting from --x0), e.g. alpha_dot,beta_dot"
        ),
    ] = "",
    predictor: Annotated[
        str,
        typer.Option(
            help="simulation (output error) or kalman (the rig's EKF one-step-ahead "
            "predictions; needs --noise)"
        ),
    ] = "simulation",
    noise: Annotated[
        Path | None,
        typer.Option(help="TOML with the Kalman predictor's Qw and Rv (matrices or diagonals)"),
    ] = None,
    no_highpass: Annotated[
        bool, typer.Option("--no-highpass", help="do not apply 002's high-pass filter")
    ] = False,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="do not draw figures")] = False,
    json_out: Annotated[
        bool, typer.Option("--json", help="print the machine-readable report on stdout")
    ] = False,
) -> None:
    """Identify a rig's parameters from logged experiments (prediction-error method, 002)."""
    from rotorlab.ident.identify import identify as run_identify
    from rotorlab.ident.identify import read_noise, read_rig_logs, write_identification
    from rotorlab.ident.rigs import load_params
    from rotorlab.ident.rigs import rig as rig_spec

    names = [n.strip() for n in free.split(",") if n.strip()]
    try:
        spec = rig_spec(rig)
        if not names:
            _fail("--free needs at least one parameter name, e.g. --free L1,m1,c1.")
        if x0 not in ("zero", "measured"):
            _fail(f"--x0 must be zero or measured, got {x0!r}.")
        if predictor not in ("simulation", "kalman"):
            _fail(f"--predictor must be simulation or kalman, got {predictor!r}.")
        if (predictor == "kalman") != (noise is not None):
            _fail("--predictor kalman needs --noise NOISE.toml (Qw, Rv), and --noise needs it.")
        cov = read_noise(noise, rig) if noise is not None else None
        _check_out_dir(out)
        start = None
        if initial is not None:
            start = load_params(initial, type(spec.factory(None).params))
        train = read_rig_logs(rig, logs)
        val = read_rig_logs(rig, validate or [])
        result = run_identify(
            rig,
            train,
            names,
            validate=val,
            initial=start,
            highpass=not no_highpass,
            x0=x0,
            free_x0=[n.strip() for n in free_x0.split(",") if n.strip()],
            predictor=predictor,
            noise=cov,
        )
        files = write_identification(result, out, plots=not no_plots, logs=[str(p) for p in logs])
    except RotorlabError as exc:
        _fail(str(exc))
        return
    if json_out:
        from rotorlab.report import jsonable

        typer.echo(json.dumps(jsonable({**result.report(), "files": files}), indent=2))
    else:
        typer.echo(result.text(), nl=False)
        typer.echo(f"wrote {', '.join(sorted(files.values()))}")


def main() -> None:
    """Entry point (the ``rotorlab`` command and ``python -m rotorlab.cli``).

    Mistakes the argument parser catches (an unknown option, ``--runs abc``) are one line
    on stderr and exit 2, like the mistakes the commands check themselves.
    """
    import sys

    from typer.exceptions import TyperException

    try:
        code = app(standalone_mode=False)
    except typer.Abort:
        typer.echo("error: aborted", err=True)
        sys.exit(1)
    except TyperException as exc:  # the parser's usage errors (exit code 2)
        fmt = getattr(exc, "format_message", None)
        message = fmt() if callable(fmt) else str(exc)
        typer.echo(f"error: {' '.join(str(message).split())}", err=True)
        sys.exit(int(getattr(exc, "exit_code", 2)))
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    main()
