"""Monte Carlo campaigns on Dask with a SQLite result store, and their statistics.

A campaign is a :class:`Scenario` (built by a picklable ``scenario_fn()`` on the workers:
model, law, simulation options and a metrics function), a distribution ``sample(rng, k)
-> RunSpec`` and a number of runs. :meth:`Campaign.run` splits the runs that are not in
the database yet into chunks, sends each chunk to a Dask worker as one task (one
vectorized :func:`~rotorlab.campaign.simulate_batch` call, so the per-task overhead of
Dask is shared by a whole chunk), and writes each chunk's rows to the
:class:`~rotorlab.campaign.ResultStore` as soon as the task finishes (``as_completed``,
one transaction per chunk). A killed worker, a failing chunk or a killed client loses at
most the chunks in flight; :meth:`Campaign.resume` (or ``run`` again) computes only the
missing runs, and because run ``k``'s generator depends only on ``(root_seed, k)`` the
resumed rows equal those of an uninterrupted campaign.

The cluster: by default a ``distributed.LocalCluster`` with 2 worker processes of one
thread each, started and closed by ``run``; or an existing cluster given its scheduler
address. Library code does not print: pass ``progress=callable(done, total)`` (the CLI
renders it as a rich progress bar).

Statistics (:meth:`Campaign.summary`): the mean of each metric with a Student-t
confidence interval, ``mean ± t_{1-α/2, n-1} s / sqrt(n)`` (:func:`mean_interval`), and the
fraction of completed runs with a Wilson score interval (:func:`wilson_interval`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import pickle
import socket
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from rotorlab.campaign.batch import RunSpec, _sampled, run_generator, simulate_batch
from rotorlab.campaign.store import ResultStore, RunRecord
from rotorlab.errors import InvalidOptionError

__all__ = [
    "MAX_CHUNK",
    "MAX_SEED",
    "SUB_BATCH",
    "Campaign",
    "CampaignReport",
    "CampaignSummary",
    "MeanInterval",
    "ProportionInterval",
    "Scenario",
    "check_scheduler",
    "describe",
    "mean_interval",
    "run_chunk",
    "wilson_interval",
]


#: Largest default chunk (runs per Dask task): small enough that progress moves and a
#: killed worker loses little; the scenario is built once per worker process and reused
#: (:func:`run_chunk`), so a chunk costs only its runs.
MAX_CHUNK = 64

#: Default chunks per worker thread (more chunks: finer progress and load balancing).
CHUNKS_PER_WORKER = 8

#: Most runs per simulate_batch call inside one chunk (:func:`run_chunk`).
SUB_BATCH = 64

#: Largest root seed: the result store keeps it as a signed 64-bit SQLite INTEGER.
MAX_SEED = 2**63 - 1

#: Names of the optional 0/1 metric that says whether a run did the scenario's task
#: (:meth:`Campaign.summary`), in order of preference.
SUCCESS_METRICS = ("success", "finished")

_SCENARIOS: dict[bytes, Scenario] = {}  # per worker process: scenarios built by run_chunk


@dataclasses.dataclass(frozen=True, eq=False)
class Scenario:
    """What every run of a campaign simulates, and what it measures.

    Attributes
    ----------
    model, law
        As for :func:`rotorlab.sim.simulate` (the law is shared by all runs).
    t_final, dt_law : float
        Seconds.
    metrics : callable ``(SimResult) -> Mapping[str, float]``
        Metric values of one completed single run (e.g. ``{"itae_z": itae(r, output="z",
        target=1.0)}``). Runs that diverge or stop are stored with their outcome and no
        metrics.
    integrator, sensors, actuators, reference, stop, record_every, fast
        Passed to :func:`rotorlab.sim.simulate` (``fast`` None: the automatic backend;
        True: the compiled loop, compiled on first use; False: the NumPy loop).
    """

    model: Any
    law: Any
    t_final: float
    dt_law: float
    metrics: Callable[[Any], Mapping[str, float]]
    integrator: Any = None
    sensors: Any = None
    actuators: Any = None
    reference: Any = None
    stop: Any = ()
    record_every: int = 1
    fast: bool | None = None

    def __post_init__(self) -> None:
        if not callable(self.metrics):
            raise InvalidOptionError(
                "Scenario.metrics must be a function SimResult -> {name: value}."
            )


def run_chunk(
    scenario_fn: Callable[[], Scenario],
    distribution: Callable[[np.random.Generator, int], RunSpec],
    n_runs: int,
    root_seed: int,
    runs: Sequence[int],
) -> list[RunRecord]:
    """Simulate some runs of a campaign as one vectorized batch; the rows to store.

    This is the task a Dask worker executes (it is also usable alone). The runs are
    simulated in batches of at most :data:`SUB_BATCH` (only the metrics are kept, so a
    batch's recorded arrays are dropped before the next: they stay small enough to be
    reused from the heap instead of being freshly mapped, which on the quadrotor loop
    costs ~40 % more per run for 500-run batches). Each run's row depends only on
    ``(root_seed, k)``, not on the batching.

    The scenario is built once per process and ``scenario_fn`` (keyed by its pickle) and
    reused by later chunks, so small chunks do not pay for the design again. Runs whose
    :attr:`RunSpec.scenario <rotorlab.campaign.RunSpec.scenario>` is not empty fly
    ``scenario_fn(**spec.scenario)`` (e.g. a course of their own): the chunk's runs are
    grouped by it, each group built once and simulated as one batch.

    ``wall_time`` of a run: the wall time of the vectorized ``simulate_batch`` call it ran
    in, metrics included, divided by the runs of that call (the runs of one call advance
    together in one loop, so a single run's own time does not exist; building the
    scenario is not counted, except for runs with a scenario of their own, whose build is
    shared by the runs that fly it).
    """
    runs = [int(k) for k in runs]
    if not runs or len(set(runs)) != len(runs):
        raise InvalidOptionError("runs must hold at least one run index, each index once.")
    groups: dict[tuple[tuple[str, Any], ...], list[int]] = {}
    for k in runs:  # a second draw of the same spec (run k's generator is fresh each time)
        spec = _sampled(distribution, run_generator(root_seed, k), k)
        groups.setdefault(spec.scenario_key(), []).append(k)
    computed = []
    for key, members in groups.items():
        fn = functools.partial(scenario_fn, **dict(key)) if key else scenario_fn
        t0 = time.perf_counter()
        sc = _scenario(fn)
        build = (time.perf_counter() - t0) / len(members) if key else 0.0
        rows = _run_group(sc, distribution, n_runs, root_seed, members)
        computed.extend((*row[:-1], row[-1] + build) for row in rows)
    order = {k: i for i, k in enumerate(runs)}
    computed.sort(key=lambda row: order[row[0]])
    return [
        RunRecord(
            run=k,
            seed=f"{root_seed}/{k}",
            params=params,
            metrics=values,
            status=outcome.status,
            reason=outcome.reason,
            t_end=outcome.t,
            wall_time=wall,
        )
        for k, outcome, values, params, wall in computed
    ]


def _run_group(
    sc: Scenario,
    distribution: Callable[[np.random.Generator, int], RunSpec],
    n_runs: int,
    root_seed: int,
    runs: list[int],
) -> list[tuple[Any, ...]]:
    """Runs of one scenario, batches of at most SUB_BATCH: (k, outcome, metrics, record,
    wall time per run)."""
    computed = []
    for start in range(0, len(runs), SUB_BATCH):
        t0 = time.perf_counter()
        batch = simulate_batch(
            sc.model,
            sc.law,
            n_runs=n_runs,
            sample=distribution,
            root_seed=root_seed,
            t_final=sc.t_final,
            dt_law=sc.dt_law,
            runs=runs[start : start + SUB_BATCH],
            integrator=sc.integrator,
            sensors=sc.sensors,
            actuators=sc.actuators,
            reference=sc.reference,
            stop=sc.stop,
            record_every=sc.record_every,
            fast=sc.fast,
        )
        part = []
        for i, k in enumerate(batch.runs):
            outcome = batch.result.outcomes[i]
            values: dict[str, float] = {}
            if outcome.status == "completed":
                values = {str(n): float(v) for n, v in sc.metrics(batch.run(i)).items()}
            part.append((k, outcome, values, batch.specs[i].record()))
        del batch
        wall = (time.perf_counter() - t0) / len(part)
        computed.extend((*p, wall) for p in part)
    return computed


def _scenario(scenario_fn: Callable[[], Scenario]) -> Scenario:
    """``scenario_fn()``, built once per process for equal (pickled) functions."""
    try:
        key: bytes | None = pickle.dumps(scenario_fn)
    except Exception:  # not picklable here (e.g. a local function in-process): no cache
        key = None
    sc = _SCENARIOS.get(key) if key is not None else None
    if sc is None:
        sc = scenario_fn()
        if not isinstance(sc, Scenario):
            raise TypeError(f"scenario_fn() must return a Scenario, got {type(sc).__name__}.")
        if key is not None:
            if len(_SCENARIOS) >= 4:  # a few studies per worker; drop the oldest
                _SCENARIOS.pop(next(iter(_SCENARIOS)))
            _SCENARIOS[key] = sc
    return sc


def check_scheduler(address: str, *, timeout: float = 5.0) -> str:
    """Check that a Dask scheduler answers at ``address``; the address, normalized.

    ``address`` is ``tcp://host:port`` (or ``host:port``; ``tls://`` is only checked to
    accept connections; other Dask transports such as ``inproc://`` are passed through
    unchecked). Fails within about ``timeout`` seconds instead of waiting for
    Dask's own connection retries.

    Raises
    ------
    InvalidOptionError
        One line: a malformed address, a refused or unreachable one, or a peer that does
        not speak the Dask protocol (a Dask scheduler greets first; silence means it is not
        one).
    """
    text = str(address).strip()
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    if scheme in ("inproc", "ucx", "ws", "wss") and rest:
        return text  # other Dask transports: left to Dask's own connection
    host, colon, port_text = rest.rpartition(":")
    host = host.strip("[]")
    if scheme not in ("tcp", "tls") or not colon or not host or not port_text.isdigit():
        raise InvalidOptionError(
            f"--scheduler {address!r} is not a scheduler address; give tcp://HOST:PORT "
            "(e.g. tcp://127.0.0.1:8786)."
        )
    port = int(port_text)
    if not 0 < port < 65536:
        raise InvalidOptionError(f"--scheduler {address!r}: the port must be in 1..65535.")
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except TimeoutError:
        raise InvalidOptionError(
            f"no Dask scheduler at {address}: no answer within {timeout:g} s."
        ) from None
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise InvalidOptionError(f"no Dask scheduler at {address}: {reason}.") from None
    try:
        if scheme == "tcp":
            sock.settimeout(timeout)
            try:
                greeting = sock.recv(1)
            except OSError:
                greeting = b""
            if not greeting:
                raise InvalidOptionError(
                    f"{address} accepts connections but does not answer as a Dask scheduler "
                    f"(nothing within {timeout:g} s)."
                )
    finally:
        sock.close()
    return f"{scheme}://{rest}"


def describe(obj: Any) -> Any:
    """A JSON-ready description of a campaign function (what the result store records).

    A ``functools.partial`` gives its function and arguments; a dataclass (e.g.
    :class:`~rotorlab.campaign.ParameterSpread`) its type and fields; a function its
    qualified name.
    """

    def name(f: Any) -> str:
        return f"{getattr(f, '__module__', '?')}.{getattr(f, '__qualname__', type(f).__name__)}"

    def value(v: Any) -> Any:
        if v is None or isinstance(v, (bool, int, float, str)):
            return v
        if isinstance(v, Mapping):
            return {str(k): value(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [value(x) for x in v]
        return describe(v) if callable(v) or dataclasses.is_dataclass(v) else repr(v)

    if isinstance(obj, functools.partial):
        return {
            "function": name(obj.func),
            "args": value(list(obj.args)),
            "keywords": value(dict(obj.keywords)),
        }
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {
            "type": name(type(obj)),
            **{f.name: value(getattr(obj, f.name)) for f in dataclasses.fields(obj)},
        }
    if callable(obj) and hasattr(obj, "__qualname__"):
        return name(obj)
    return {"type": name(type(obj)), "repr": repr(obj)}


@dataclasses.dataclass(frozen=True)
class CampaignReport:
    """What one :meth:`Campaign.run` call did.

    Attributes
    ----------
    ran : tuple[int, ...]
        Run indices computed and stored by this call.
    missing : tuple[int, ...]
        Run indices still not stored (failed chunks, e.g. a killed worker); resume them.
    errors : tuple[str, ...]
        One message per failed chunk.
    wall_time : float
        Seconds spent in the call (cluster start-up included when ``run`` started it).
    """

    ran: tuple[int, ...]
    missing: tuple[int, ...]
    errors: tuple[str, ...]
    wall_time: float

    @property
    def complete(self) -> bool:
        """True when every run of the campaign is stored."""
        return not self.missing


@dataclasses.dataclass(frozen=True)
class MeanInterval:
    """Sample mean with a Student-t confidence interval (``n`` finite values)."""

    n: int
    mean: float
    std: float
    low: float
    high: float
    confidence: float


@dataclasses.dataclass(frozen=True)
class ProportionInterval:
    """Proportion ``k / n`` with a Wilson score confidence interval."""

    k: int
    n: int
    p: float
    low: float
    high: float
    confidence: float


def _check_confidence(confidence: float) -> float:
    if not 0.0 < confidence < 1.0:
        raise InvalidOptionError(f"confidence must be in (0, 1), e.g. 0.95, got {confidence}.")
    return float(confidence)


def mean_interval(values: Sequence[float | None], *, confidence: float = 0.95) -> MeanInterval:
    """Mean of ``values`` ± ``t_{(1+c)/2, n-1} s / sqrt(n)`` (``s`` the sample std, ddof 1).

    Non-finite values are left out (``n`` counts the rest). With ``n = 1`` the interval
    is ``(-inf, inf)``; with ``n = 0`` every field is NaN.
    """
    c = _check_confidence(confidence)
    v = np.asarray([x for x in values if x is not None], dtype=float)
    v = v[np.isfinite(v)]
    n = int(v.size)
    if n == 0:
        nan = float("nan")
        return MeanInterval(0, nan, nan, nan, nan, c)
    mean = float(np.mean(v))
    if n == 1:
        return MeanInterval(1, mean, float("nan"), -math.inf, math.inf, c)
    s = float(np.std(v, ddof=1))
    half = float(stats.t.ppf(0.5 + 0.5 * c, n - 1)) * s / math.sqrt(n)
    return MeanInterval(n, mean, s, mean - half, mean + half, c)


def wilson_interval(k: int, n: int, *, confidence: float = 0.95) -> ProportionInterval:
    """Wilson score interval of the proportion ``k / n``.

    ``(p + z²/2n ± z sqrt(p (1-p)/n + z²/4n²)) / (1 + z²/n)`` with ``z`` the
    ``(1+c)/2`` normal quantile; it stays inside [0, 1] and is sensible at ``k = 0`` or
    ``k = n``, unlike the normal approximation.
    """
    c = _check_confidence(confidence)
    if n < 0 or not 0 <= k <= max(n, 0):
        raise InvalidOptionError(f"need 0 <= k <= n, got k={k}, n={n}.")
    if n == 0:
        nan = float("nan")
        return ProportionInterval(0, 0, nan, nan, nan, c)
    z = float(stats.norm.ppf(0.5 + 0.5 * c))
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / den
    return ProportionInterval(k, n, p, max(0.0, centre - half), min(1.0, centre + half), c)


@dataclasses.dataclass(frozen=True)
class CampaignSummary:
    """Statistics of the stored runs of a campaign.

    Attributes
    ----------
    n_runs, n_stored : int
        Planned runs and runs in the database.
    status_counts : Mapping[str, int]
        Runs per outcome status.
    completed : ProportionInterval
        Fraction of stored runs whose simulation completed (did not diverge, stop or
        fail), with its Wilson interval.
    metrics : Mapping[str, MeanInterval]
        Each metric's mean over the completed runs that have a finite value, with its
        t-interval (``n`` says how many; diverged runs have no metrics).
    success_metric : str or None
        Name of the scenario's 0/1 success metric (:data:`SUCCESS_METRICS`), if any.
    success : ProportionInterval or None
        Fraction of *stored* runs that succeeded (value 1 of ``success_metric``; a run
        that diverged, stopped or failed counts as a failure), with its Wilson interval.
    """

    n_runs: int
    n_stored: int
    status_counts: Mapping[str, int]
    completed: ProportionInterval
    metrics: Mapping[str, MeanInterval]
    success_metric: str | None = None
    success: ProportionInterval | None = None


class Campaign:
    """A Monte Carlo study of a scenario over a parameter distribution (module docstring).

    Parameters
    ----------
    scenario_fn : callable ``() -> Scenario``
        Builds the scenario on the worker; must be picklable (a module-level function).
    distribution : callable ``(rng, k) -> RunSpec``
        Samples run ``k`` from its own generator; picklable.
    n_runs : int
    db : str or Path
        SQLite database file (created if missing).
    campaign_id : str
        Name of the study inside the database.
    root_seed : int
        Root of the per-run seed sequences.
    scheduler : str, optional
        Address of an existing Dask scheduler (``"tcp://host:port"``); default: start a
        LocalCluster of ``n_workers`` processes with one thread each.
    n_workers : int
        Workers of the default LocalCluster (default 2).
    chunk_size : int, optional
        Runs per task; default ``min(ceil(missing / (CHUNKS_PER_WORKER workers)),
        MAX_CHUNK)``: eight chunks per worker thread, at most 64 runs each. Each chunk is
        one :func:`simulate_batch` call (one compiled call where every part has a
        compiled kernel, else the vectorized NumPy loop); many chunks make the progress
        move and let a worker slowed by other load hand work to the others, and the cap
        bounds a task's memory and what a killed worker loses. The scenario is built once
        per worker process, not per chunk.
    progress : callable ``(done, total)``, optional
        Called after each stored chunk with the number of stored runs.
    config : Mapping, optional
        What the study is, recorded in the result store beside the descriptions of
        ``scenario_fn`` and ``distribution`` and the rotorlab version (e.g. the scenario
        name, its options and what varies; the CLI passes them). Resuming needs the same
        config (the rotorlab version may differ).
    """

    def __init__(
        self,
        scenario_fn: Callable[[], Scenario],
        distribution: Callable[[np.random.Generator, int], RunSpec],
        n_runs: int,
        db: str | Path,
        *,
        campaign_id: str = "campaign",
        root_seed: int = 0,
        scheduler: str | None = None,
        n_workers: int = 2,
        chunk_size: int | None = None,
        progress: Callable[[int, int], None] | None = None,
        config: Mapping[str, Any] | None = None,
    ) -> None:
        if not callable(scenario_fn) or not callable(distribution):
            raise InvalidOptionError(
                "scenario_fn (() -> Scenario) and distribution ((rng, k) -> RunSpec) must be "
                "callables."
            )
        if isinstance(n_runs, bool) or not isinstance(n_runs, (int, np.integer)) or n_runs < 1:
            raise InvalidOptionError(f"n_runs must be a positive int, got {n_runs!r}.")
        if n_workers < 1:
            raise InvalidOptionError(f"n_workers must be >= 1, got {n_workers}.")
        if chunk_size is not None and chunk_size < 1:
            raise InvalidOptionError(f"chunk_size must be >= 1, got {chunk_size}.")
        if isinstance(root_seed, bool) or not isinstance(root_seed, (int, np.integer)):
            raise InvalidOptionError(f"root_seed must be a non-negative int, got {root_seed!r}.")
        if not 0 <= root_seed <= MAX_SEED:
            raise InvalidOptionError(f"root_seed must be in 0..2**63 - 1, got {root_seed}.")
        self.scenario_fn = scenario_fn
        self.distribution = distribution
        self.n_runs = int(n_runs)
        self.db = Path(db)
        self.campaign_id = str(campaign_id)
        self.root_seed = int(root_seed)
        self.scheduler = scheduler
        self.n_workers = int(n_workers)
        self.chunk_size = chunk_size
        self.progress = progress
        self.config = dict(config or {})

    def _config(self) -> dict[str, Any]:
        from rotorlab import __version__

        return {
            **self.config,
            "campaign_id": self.campaign_id,
            "scenario_fn": describe(self.scenario_fn),
            "distribution": describe(self.distribution),
            "rotorlab_version": __version__,
        }

    def _store(self) -> ResultStore:
        store = ResultStore(self.db)
        store.register(
            self.campaign_id, n_runs=self.n_runs, root_seed=self.root_seed, config=self._config()
        )
        return store

    def missing(self) -> list[int]:
        """Run indices not stored yet."""
        with self._store() as store:
            return store.missing_runs(self.campaign_id, self.n_runs)

    def records(self) -> list[RunRecord]:
        """Every stored run, by run index."""
        with self._store() as store:
            return store.records(self.campaign_id)

    def resume(self) -> CampaignReport:
        """Run only the missing runs of a campaign already in the database."""
        if not self.db.exists():
            raise InvalidOptionError(
                f"there is no database {self.db} to resume campaign {self.campaign_id!r} "
                "from; start it with run()."
            )
        with ResultStore(self.db, create=False) as store:
            if self.campaign_id not in store.campaigns():
                raise InvalidOptionError(
                    f"there is no campaign {self.campaign_id!r} in {self.db} to resume; "
                    "start it with run()."
                )
        return self.run()

    def run(self) -> CampaignReport:
        """Compute every missing run on the cluster and store it (module docstring)."""
        from dask.distributed import Client, LocalCluster, as_completed

        t0 = time.perf_counter()
        with self._store() as store:
            todo = store.missing_runs(self.campaign_id, self.n_runs)
            done = self.n_runs - len(todo)
            if not todo:
                return CampaignReport((), (), (), time.perf_counter() - t0)
            cluster = None
            if self.scheduler is not None:
                check_scheduler(self.scheduler)
            if self.scheduler is None:
                cluster = LocalCluster(
                    n_workers=self.n_workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=":0",
                )
                client = Client(cluster)
            else:
                client = Client(self.scheduler, timeout=10)
            try:
                workers = max(1, sum(client.nthreads().values()))
                size = self.chunk_size or min(
                    MAX_CHUNK, math.ceil(len(todo) / (CHUNKS_PER_WORKER * workers))
                )
                chunks = [todo[i : i + size] for i in range(0, len(todo), size)]
                futures = {
                    client.submit(
                        run_chunk,
                        self.scenario_fn,
                        self.distribution,
                        self.n_runs,
                        self.root_seed,
                        chunk,
                        pure=False,
                    ): chunk
                    for chunk in chunks
                }
                ran: list[int] = []
                errors: list[str] = []
                for fut in as_completed(list(futures)):
                    chunk = futures[fut]
                    try:
                        rows = fut.result()
                    except Exception as exc:  # a failed chunk: keep going, leave it missing
                        errors.append(
                            f"runs {chunk[0]}..{chunk[-1]} failed: {type(exc).__name__}: {exc}"
                        )
                        continue
                    store.add_runs(self.campaign_id, rows)
                    ran.extend(r.run for r in rows)
                    done += len(rows)
                    if self.progress is not None:
                        self.progress(done, self.n_runs)
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
            missing = store.missing_runs(self.campaign_id, self.n_runs)
        return CampaignReport(
            tuple(sorted(ran)), tuple(missing), tuple(errors), time.perf_counter() - t0
        )

    def summary(self, *, confidence: float = 0.95, success: str | None = None) -> CampaignSummary:
        """Statistics of the stored runs (module docstring).

        ``success`` names the scenario's 0/1 metric that says whether a run did its task;
        default the first of :data:`SUCCESS_METRICS` that the runs report (none: no
        success rate). A run succeeded when that metric is 1; every other stored run
        (diverged, stopped, failed, or 0) counts as a failure.
        """
        recs = self.records()
        counts = Counter(r.status for r in recs)
        done = [r for r in recs if r.status == "completed"]
        names = sorted({n for r in done for n in r.metrics})
        metrics = {
            n: mean_interval([r.metrics.get(n) for r in done], confidence=confidence) for n in names
        }
        if success is None:
            success = next((n for n in SUCCESS_METRICS if n in names), None)
        rate = None
        if success is not None:
            k = sum(1 for r in recs if r.metrics.get(success) == 1)
            rate = wilson_interval(k, len(recs), confidence=confidence)
        return CampaignSummary(
            n_runs=self.n_runs,
            n_stored=len(recs),
            status_counts=dict(counts),
            completed=wilson_interval(len(done), len(recs), confidence=confidence),
            metrics=metrics,
            success_metric=success,
            success=rate,
        )
