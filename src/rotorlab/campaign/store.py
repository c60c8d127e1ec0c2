"""SQLite result store of a campaign (standard library :mod:`sqlite3`).

One database file holds any number of campaigns. Two tables::

    campaigns(id TEXT PRIMARY KEY, n_runs INTEGER, root_seed INTEGER, created REAL,
              config TEXT)                           -- config: JSON
    runs(campaign TEXT, run INTEGER, seed TEXT, params TEXT, metrics TEXT,
         status TEXT, reason TEXT, t_end REAL, wall_time REAL, finished REAL,
         PRIMARY KEY (campaign, run))                -- params, metrics: JSON objects

``seed`` is the run's :class:`numpy.random.SeedSequence` as ``"<root_seed>/<run>"`` (the
entropy and spawn key that rebuild the run's generator). The database runs in WAL mode
and every :meth:`ResultStore.add_runs` call is one transaction, so a campaign killed at any
moment leaves every committed run intact and no half-written row; a re-run of a stored
run index is refused (``INSERT`` on the primary key), which is what makes resuming safe.
Non-finite metric values are stored as JSON ``null``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sqlite3
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from rotorlab.errors import InvalidOptionError

__all__ = ["ResultStore", "RunRecord"]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS campaigns (
    id TEXT PRIMARY KEY,
    n_runs INTEGER NOT NULL,
    root_seed INTEGER NOT NULL,
    created REAL NOT NULL,
    config TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS runs (
    campaign TEXT NOT NULL REFERENCES campaigns(id),
    run INTEGER NOT NULL,
    seed TEXT NOT NULL,
    params TEXT NOT NULL,
    metrics TEXT NOT NULL,
    status TEXT NOT NULL,
    reason TEXT NOT NULL,
    t_end REAL NOT NULL,
    wall_time REAL NOT NULL,
    finished REAL NOT NULL,
    PRIMARY KEY (campaign, run)
);
"""


def _clean(value: Any) -> Any:
    """JSON-safe copy: NaN/inf floats become None, NumPy scalars plain floats."""
    if isinstance(value, Mapping):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int):
        return value
    f = float(value)
    return f if math.isfinite(f) else None


def _comparable(config_json: str) -> str:
    """A stored config without the keys that may differ on resume (the rotorlab version)."""
    try:
        cfg = json.loads(config_json)
    except ValueError:
        return config_json
    if isinstance(cfg, dict):
        cfg.pop("rotorlab_version", None)
    return json.dumps(cfg, sort_keys=True)


@dataclasses.dataclass(frozen=True)
class RunRecord:
    """One finished run as stored.

    Attributes
    ----------
    run : int
        Run index in ``0 .. n_runs - 1``.
    seed : str
        ``"<root_seed>/<run>"``: ``SeedSequence(root_seed, spawn_key=(run,))``.
    params : Mapping[str, Any]
        The sampled quantities of the run (parameters, initial-state offsets, ...).
    metrics : Mapping[str, float | None]
        Metric values (None where the metric was not finite, e.g. a diverged run).
    status, reason : str
        The run's outcome (``"completed"``, ``"diverged"``, ``"stopped"``, or ``"failed"``
        when the scenario raised).
    t_end : float
        Simulated time reached, s.
    wall_time : float
        Wall-clock seconds attributed to the run: the time of the vectorized batch it ran
        in divided by that batch's runs (:func:`rotorlab.campaign.run_chunk`).
    """

    run: int
    seed: str
    params: Mapping[str, Any]
    metrics: Mapping[str, Any]
    status: str
    reason: str
    t_end: float
    wall_time: float

    def __post_init__(self) -> None:
        if self.run < 0:
            raise InvalidOptionError(f"run index must be >= 0, got {self.run}.")


class ResultStore:
    """A campaign result database (module docstring). Use as a context manager or close().

    Parameters
    ----------
    path : str or Path
        Database file, or ``":memory:"``.
    create : bool
        Create the file if it is missing (default). With ``create=False`` the file must
        exist and already be a result store (e.g. to resume); nothing is created.

    Raises
    ------
    InvalidOptionError
        One line: the path is a directory, cannot be opened, is not an SQLite database,
        or (``create=False``) is missing or not a rotorlab result store.
    """

    def __init__(self, path: str | Path, *, create: bool = True) -> None:
        self.path = str(path)
        memory = self.path == ":memory:"
        p = Path(self.path)
        if not memory and p.is_dir():
            raise InvalidOptionError(f"{self.path} is a directory, not a result database.")
        if not memory and not create and not p.is_file():
            raise InvalidOptionError(f"there is no result database {self.path} to open.")
        try:
            if create or memory:
                self._con = sqlite3.connect(self.path, timeout=30.0)
            else:  # mode=rw: never creates the file
                self._con = sqlite3.connect(
                    f"{p.resolve().as_uri()}?mode=rw", uri=True, timeout=30.0
                )
        except sqlite3.Error as exc:
            raise InvalidOptionError(
                f"cannot open the result database {self.path}: {exc}."
            ) from None
        try:
            tables = {
                r[0] for r in self._con.execute("SELECT name FROM sqlite_master WHERE type='table'")
            }
            if (tables and not {"campaigns", "runs"} <= tables) or (not create and not tables):
                raise InvalidOptionError(
                    f"{self.path} is an SQLite database but not a rotorlab result store "
                    "(no campaigns and runs tables)."
                )
            self._con.execute("PRAGMA journal_mode=WAL")
            self._con.execute("PRAGMA synchronous=NORMAL")
            self._con.executescript(_SCHEMA)
            self._con.commit()
        except sqlite3.Error as exc:
            self._con.close()
            raise InvalidOptionError(
                f"{self.path} is not a rotorlab result database (SQLite): {exc}."
            ) from None
        except InvalidOptionError:
            self._con.close()
            raise

    def close(self) -> None:
        """Close the connection (every write is already committed)."""
        self._con.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------ campaigns
    def register(
        self, campaign: str, *, n_runs: int, root_seed: int, config: Mapping[str, Any]
    ) -> None:
        """Create the campaign row, or check that a stored one matches (for resuming).

        Raises
        ------
        InvalidOptionError
            If a campaign of that id exists with another ``n_runs``, ``root_seed`` or
            config (resuming it would mix two different studies).
        """
        cfg = json.dumps(_clean(config), sort_keys=True)
        if not 0 <= int(root_seed) <= 2**63 - 1:
            raise InvalidOptionError(f"root_seed must be in 0..2**63 - 1, got {root_seed}.")
        row = self._con.execute(
            "SELECT n_runs, root_seed, config FROM campaigns WHERE id = ?", (campaign,)
        ).fetchone()
        if row is None:
            with self._con:
                self._con.execute(
                    "INSERT INTO campaigns VALUES (?, ?, ?, ?, ?)",
                    (campaign, int(n_runs), int(root_seed), time.time(), cfg),
                )
            return
        if (row[0], row[1], _comparable(row[2])) != (int(n_runs), int(root_seed), _comparable(cfg)):
            raise InvalidOptionError(
                f"campaign {campaign!r} already exists in {self.path} with n_runs={row[0]}, "
                f"root_seed={row[1]}, config={row[2]}; resuming needs the same settings "
                f"(got n_runs={n_runs}, root_seed={root_seed}, config={cfg}). Use another "
                "campaign id for a different study."
            )

    def campaigns(self) -> list[str]:
        """Ids of the stored campaigns."""
        return [r[0] for r in self._con.execute("SELECT id FROM campaigns ORDER BY id")]

    # ------------------------------------------------------------ runs
    def add_runs(self, campaign: str, records: Iterable[RunRecord]) -> int:
        """Insert finished runs in one transaction; returns how many were written."""
        now = time.time()
        rows = [
            (
                campaign,
                int(r.run),
                r.seed,
                json.dumps(_clean(r.params), sort_keys=True),
                json.dumps(_clean(r.metrics), sort_keys=True),
                r.status,
                r.reason,
                float(r.t_end),
                float(r.wall_time),
                now,
            )
            for r in records
        ]
        with self._con:
            self._con.executemany("INSERT INTO runs VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", rows)
        return len(rows)

    def done_runs(self, campaign: str) -> set[int]:
        """Run indices already stored."""
        cur = self._con.execute("SELECT run FROM runs WHERE campaign = ?", (campaign,))
        return {int(r[0]) for r in cur}

    def missing_runs(self, campaign: str, n_runs: int) -> list[int]:
        """Run indices in ``0 .. n_runs - 1`` not stored yet, ascending."""
        done = self.done_runs(campaign)
        return [k for k in range(n_runs) if k not in done]

    def records(self, campaign: str) -> list[RunRecord]:
        """Every stored run of a campaign, by run index."""
        cur = self._con.execute(
            "SELECT run, seed, params, metrics, status, reason, t_end, wall_time FROM runs "
            "WHERE campaign = ? ORDER BY run",
            (campaign,),
        )
        return [
            RunRecord(
                run=int(r[0]),
                seed=r[1],
                params=json.loads(r[2]),
                metrics=json.loads(r[3]),
                status=r[4],
                reason=r[5],
                t_end=float(r[6]),
                wall_time=float(r[7]),
            )
            for r in cur
        ]

    def metric(self, campaign: str, name: str, runs: Sequence[int] | None = None) -> list[Any]:
        """One metric over the stored runs (by run index; None where not finite or absent)."""
        out = []
        for rec in self.records(campaign):
            if runs is None or rec.run in runs:
                out.append(rec.metrics.get(name))
        return out
