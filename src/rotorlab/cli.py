"""The ``rotorlab`` command: list and run the scenarios.

    rotorlab list
    rotorlab run quad-course [--out DIR] [--seed N] [--payload KG] [--controller lqr|lqi|lqg]
                             [--estimator auto|none|kalman] [--reference steps|planned]
                             [--course FILE] [--no-plots] [--json]
    rotorlab montecarlo quad-course --runs N [--workers K | --scheduler ADDRESS]
                             [--db FILE] [--resume] [--payload KG_MAX] [--seed N]
    rotorlab codegen quad-course --out DIR [--float]

User errors (unknown scenario, bad option, invalid course file, negative payload) print one
line ``error: ...`` on stderr and exit with status 2; no traceback.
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
from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

from rotorlab.errors import RotorlabError

__all__ = ["app", "main"]

app = typer.Typer(
    name="rotorlab",
    help="rotorlab: run the reference documents' experiments as scenarios.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code=2)


@app.command("list")
def list_scenarios() -> None:
    """Show the scenarios, one line each."""
    from rotorlab.scenarios import get_scenario, scenario_names

    console = Console()
    for name in scenario_names():
        console.print(
            f"[bold]{name:<16}[/] {get_scenario(name).description}", highlight=False, soft_wrap=True
        )


@app.command("run")
def run(
    scenario: Annotated[str, typer.Argument(help="scenario name (see `rotorlab list`)")],
    out: Annotated[
        Path | None, typer.Option(help="write report (text, JSON), trajectory CSV, figures here")
    ] = None,
    seed: Annotated[int, typer.Option(help="seed of the measurement noise")] = 0,
    payload: Annotated[
        float | None, typer.Option(help="payload in kg the controller does not know")
    ] = None,
    controller: Annotated[str | None, typer.Option(help="lqr, lqi or lqg")] = None,
    estimator: Annotated[str | None, typer.Option(help="auto, none or kalman")] = None,
    reference: Annotated[str | None, typer.Option(help="steps or planned")] = None,
    course: Annotated[Path | None, typer.Option(help="course TOML file ([course] table)")] = None,
    equilibrium: Annotated[
        str | None, typer.Option(help="pendulum: down-down, up-down, down-up or up-up")
    ] = None,
    task: Annotated[str | None, typer.Option(help="pendulum: regulate or track")] = None,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="do not draw figures")] = False,
    json_out: Annotated[
        bool, typer.Option("--json", help="print the machine-readable report on stdout")
    ] = False,
) -> None:
    """Run one scenario and print its report."""
    from rotorlab.scenarios import get_scenario, report_text

    given = _given(payload, controller, estimator, reference, course, equilibrium, task)
    try:
        sc = get_scenario(scenario)
        options = _scenario_options(sc, given)
        if payload is not None and payload < 0:
            _fail(f"--payload must be >= 0 kg, got {payload:g}.")
        with Progress(
            SpinnerColumn(),
            TextColumn("{task.description}"),
            TimeElapsedColumn(),
            console=Console(stderr=True),
            transient=True,
            disable=json_out,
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
    }


def _scenario_options(sc: Any, given: dict[str, Any]) -> dict[str, Any]:
    """The options given on the command line that the scenario takes (error for others)."""
    names = {o.name for o in sc.options}
    options = {k: v for k, v in given.items() if v is not None}
    unsupported = sorted(set(options) - names)
    if unsupported:
        _fail(
            f"scenario {sc.name!r} has no option(s) "
            + ", ".join(f"--{k}" for k in unsupported)
            + "."
        )
    return options


@app.command("montecarlo")
def montecarlo(
    scenario: Annotated[str, typer.Argument(help="scenario name (see `rotorlab list`)")],
    runs: Annotated[int, typer.Option(help="number of runs")] = 20,
    workers: Annotated[int, typer.Option(help="local Dask workers")] = 2,
    scheduler: Annotated[
        str | None, typer.Option(help="address of a running Dask scheduler (tcp://...)")
    ] = None,
    db: Annotated[Path, typer.Option(help="SQLite result store")] = Path("campaign.sqlite"),
    resume: Annotated[
        bool, typer.Option("--resume", help="keep stored runs, compute only the missing ones")
    ] = False,
    seed: Annotated[int, typer.Option(help="root seed of the per-run seeds")] = 0,
    payload: Annotated[
        float | None,
        typer.Option(help="quad-course: payloads are drawn uniformly in [0, PAYLOAD] kg"),
    ] = None,
    controller: Annotated[str | None, typer.Option(help="the scenario's controller")] = None,
    estimator: Annotated[str | None, typer.Option(help="the scenario's estimator")] = None,
    reference: Annotated[str | None, typer.Option(help="quad-course: steps or planned")] = None,
    course: Annotated[Path | None, typer.Option(help="course TOML file ([course] table)")] = None,
    equilibrium: Annotated[
        str | None, typer.Option(help="pendulum: down-down, up-down, down-up or up-up")
    ] = None,
    task: Annotated[str | None, typer.Option(help="pendulum: regulate or track")] = None,
) -> None:
    """Run a Monte Carlo campaign of a scenario (what varies: each scenario's TOML)."""
    from rotorlab.campaign import Campaign
    from rotorlab.scenarios import campaign_plan, get_scenario

    given = _given(payload, controller, estimator, reference, course, equilibrium, task)
    try:
        sc = get_scenario(scenario)
        options = _scenario_options(sc, given)
        if runs < 1:
            _fail(f"--runs must be >= 1, got {runs}.")
        if payload is not None and payload < 0:
            _fail(f"--payload must be >= 0 kg, got {payload:g}.")
        plan = campaign_plan(sc, **options)
        if db.exists() and not resume:
            _fail(f"{db} exists; pass --resume to continue it or choose another --db.")
        with Progress(
            SpinnerColumn(),
            TextColumn("{task.description}"),
            TimeElapsedColumn(),
            console=Console(stderr=True),
            transient=True,
        ) as bar:
            bar_task = bar.add_task(f"{scenario}: {runs} runs", total=runs)

            def progress(done: int, total: int) -> None:
                bar.update(bar_task, completed=done, description=f"{scenario}: {done}/{total} runs")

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
            )
            result = camp.resume() if resume else camp.run()
        summary = camp.summary()
    except RotorlabError as exc:
        _fail(str(exc))
        return
    for err in result.errors:
        typer.echo(f"warning: {err}", err=True)
    c = summary.completed
    typer.echo(
        f"{scenario} ({plan.campaign_id}; per run: {plan.varies}): "
        f"{summary.n_stored}/{summary.n_runs} runs stored in {db}"
    )
    typer.echo(
        "outcomes: " + ", ".join(f"{k} {v}" for k, v in sorted(summary.status_counts.items()))
    )
    pct = round(100 * c.confidence)
    typer.echo(
        f"completed: {c.k}/{c.n} ({100 * c.p:.0f} %, {pct} % interval "
        f"{100 * c.low:.0f}-{100 * c.high:.0f} %)"
    )
    for name, mi in summary.metrics.items():
        typer.echo(
            f"{name}: mean {mi.mean:.4g} (std {mi.std:.3g}, {pct} % interval "
            f"{mi.low:.4g}..{mi.high:.4g}, n = {mi.n})"
        )


@app.command("codegen")
def codegen(
    scenario: Annotated[str, typer.Argument(help="scenario name (see `rotorlab list`)")],
    out: Annotated[Path, typer.Option(help="directory for the .h, .c, Makefile and test")],
    float_: Annotated[bool, typer.Option("--float", help="float instead of double")] = False,
    seed: Annotated[int, typer.Option(help="seed of the recorded reference flight")] = 0,
    payload: Annotated[float | None, typer.Option(help="quad-course: payload in kg")] = None,
    controller: Annotated[str | None, typer.Option(help="the scenario's controller")] = None,
    estimator: Annotated[str | None, typer.Option(help="the scenario's estimator")] = None,
    reference: Annotated[str | None, typer.Option(help="quad-course: steps or planned")] = None,
    course: Annotated[Path | None, typer.Option(help="course TOML file ([course] table)")] = None,
    equilibrium: Annotated[
        str | None, typer.Option(help="pendulum: down-down, up-down, down-up or up-up")
    ] = None,
    task: Annotated[str | None, typer.Option(help="pendulum: regulate or track")] = None,
) -> None:
    """Generate the ANSI C89 code of a scenario's flight law, with its recorded test vectors."""
    from rotorlab.codegen import generate_c
    from rotorlab.codegen.harness import record
    from rotorlab.scenarios import flight_law, get_scenario

    given = _given(payload, controller, estimator, reference, course, equilibrium, task)
    try:
        sc = get_scenario(scenario)
        fl = flight_law(sc, seed=seed, **_scenario_options(sc, given))
        rec = record(fl.law, fl.y, fl.r)
        gen = generate_c(
            fl.law, fl.name, scalar="float" if float_ else "double", out_dir=out, recording=rec
        )
    except RotorlabError as exc:
        _fail(str(exc))
        return
    files = (gen.header, gen.source, gen.makefile, gen.test)
    typer.echo(f"wrote {', '.join(str(f) for f in files)} (make -C {out} test)")


def main() -> None:
    """Entry point (``python -m rotorlab.cli``)."""
    app()


if __name__ == "__main__":
    main()
