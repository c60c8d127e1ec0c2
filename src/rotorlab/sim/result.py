"""The result of a closed-loop run: named arrays, events, outcome; CSV and .npz export.

A :class:`SimResult` holds, at the recorded law samples ``t_k`` (shape ``(K,)``):

- ``x`` true state, ``y_true`` model outputs ``h(x_k, u_{k-1})``, ``y`` measurements (what
  the law saw), ``r`` reference, ``u_cmd`` law output, ``u`` applied input (after the
  actuators and the model's input bounds), ``d`` disturbance channels, and ``estimates``
  (the law's state estimate ``x̂[k|k-1]`` before its step at ``t_k``, or None);
- ``events`` (``Event(t, kind, detail, run)``) and the ``outcome`` (``Outcome(status,
  reason, t)`` with status ``"completed"``, ``"diverged"`` or ``"stopped"``);
- ``backend``: which loop ran it, ``"compiled"`` (:mod:`rotorlab.sim.compiled`) or
  ``"numpy"`` (:func:`rotorlab.sim.run_numpy`); ``backend_note`` says why a run that
  could have been compiled was not (the first part without a compiled kernel).

A batch of N runs stores arrays of shape ``(K, N, ·)``; the samples after a run stopped
are NaN, ``outcomes`` has one entry per run and :meth:`SimResult.run` extracts one run as
a single-run result (equal to simulating that run alone).

Both export formats are lossless (CSV writes every float with ``repr``, which round-trips
exactly) and carry names, units, events and the outcome. The CSV header gives every column a
unit (:meth:`SimResult.column_units`: the caller's, the model's, then
name conventions; ``?`` only when none applies) and its metadata line is plain JSON with
decimal times.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rotorlab._arrays import frozen
from rotorlab.errors import DimensionError, InvalidNamesError, InvalidOptionError

__all__ = ["STATUSES", "Event", "Outcome", "SimResult"]

#: How a run can end: the ``status`` of an :class:`Outcome`.
STATUSES = ("completed", "diverged", "stopped")

#: Array fields in export order, and the name group that labels their last axis.
_FIELDS: tuple[tuple[str, str], ...] = (
    ("x", "states"),
    ("y_true", "outputs"),
    ("y", "measurements"),
    ("r", "references"),
    ("u_cmd", "inputs"),
    ("u", "inputs"),
    ("d", "disturbances"),
    ("estimates", "estimate_names"),
)
#: Unit of a column no rule gives a unit to.
UNKNOWN_UNIT = "?"

_NAME_GROUPS = (
    "states",
    "inputs",
    "outputs",
    "measurements",
    "disturbances",
    "references",
    "estimate_names",
)


@dataclass(frozen=True)
class Event:
    """Something that happened during a run at time ``t`` (s).

    ``kind`` is a short tag (``"reference step"``, ``"saturation onset"``,
    ``"checkpoint reached"``, ``"diverged"``, ...); ``detail`` a sentence; ``run`` the batch
    index (None in a single run).
    """

    t: float
    kind: str
    detail: str = ""
    run: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", float(self.t))
        if not isinstance(self.kind, str) or not self.kind:
            raise InvalidOptionError(f"Event kind must be a non-empty string, got {self.kind!r}.")
        if self.run is not None:
            object.__setattr__(self, "run", int(self.run))


@dataclass(frozen=True)
class Outcome:
    """How a run ended: ``status`` in ``STATUSES``, a ``reason``, at time ``t`` (s)."""

    status: str
    reason: str
    t: float

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise InvalidOptionError(
                f"Outcome status must be one of {STATUSES}, got {self.status!r}."
            )
        object.__setattr__(self, "t", float(self.t))

    @property
    def ok(self) -> bool:
        """True when the run completed."""
        return self.status == "completed"


@dataclass(frozen=True, eq=False)
class SimResult:
    """Recorded closed-loop run (module docstring); build it with :func:`simulate`."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    y_true: np.ndarray
    u_cmd: np.ndarray
    u: np.ndarray
    r: np.ndarray
    d: np.ndarray
    estimates: np.ndarray | None
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    measurements: tuple[str, ...]
    disturbances: tuple[str, ...]
    references: tuple[str, ...]
    estimate_names: tuple[str, ...]
    units: Mapping[str, str]
    events: tuple[Event, ...]
    outcome: Outcome
    outcomes: tuple[Outcome, ...] = ()
    lengths: tuple[int, ...] = ()
    backend: str = "numpy"
    backend_note: str = ""
    _batch: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1:
            raise DimensionError(f"SimResult t must be 1-D, got shape {t.shape}.")
        K = t.shape[0]
        object.__setattr__(self, "t", frozen(t.copy()))
        batch: bool | None = None
        for name, group in _FIELDS:
            a = getattr(self, name)
            names = tuple(getattr(self, group))
            object.__setattr__(self, group, names)
            if a is None:
                if name != "estimates":
                    raise DimensionError(f"SimResult {name} is required.")
                continue
            a = np.array(a, dtype=float)
            if a.ndim not in (2, 3) or a.shape[0] != K or a.shape[-1] != len(names):
                raise DimensionError(
                    f"SimResult {name} must have shape ({K}, [N,] {len(names)}) for the "
                    f"{group} {list(names)}, got {a.shape}."
                )
            is_batch = a.ndim == 3
            if batch is None:
                batch = is_batch
            elif batch != is_batch:
                raise DimensionError(f"SimResult {name} mixes single-run and batch shapes.")
            object.__setattr__(self, name, frozen(a))
        object.__setattr__(self, "_batch", bool(batch))
        n_runs = self.x.shape[1] if self._batch else 1
        outcomes = tuple(self.outcomes) or (self.outcome,)
        lengths = tuple(int(v) for v in self.lengths) or (K,) * n_runs
        if len(outcomes) != n_runs or len(lengths) != n_runs:
            raise DimensionError(
                f"SimResult needs one outcome and one length per run ({n_runs}), got "
                f"{len(outcomes)} and {len(lengths)}."
            )
        object.__setattr__(self, "outcomes", outcomes)
        object.__setattr__(self, "lengths", lengths)
        object.__setattr__(self, "events", tuple(self.events))
        object.__setattr__(self, "units", dict(self.units))

    # ------------------------------------------------------------ accessors
    @property
    def is_batch(self) -> bool:
        """True for a batch result (arrays (K, N, ·))."""
        return self._batch

    @property
    def nruns(self) -> int:
        """Number of runs (1 for a single run)."""
        return self.x.shape[1] if self._batch else 1

    @staticmethod
    def _pick(a: np.ndarray | None, names: tuple[str, ...], name: str, kind: str) -> np.ndarray:
        if a is None:
            raise InvalidNamesError(f"this result has no {kind}s (the law has no estimator).")
        try:
            i = names.index(name)
        except ValueError:
            raise InvalidNamesError(
                f"no {kind} named {name!r}; the {kind}s are {list(names)}."
            ) from None
        return a[..., i]

    def state(self, name: str) -> np.ndarray:
        """True state ``name`` over time, shape (K,) (or (K, N))."""
        return self._pick(self.x, self.states, name, "state")

    def input(self, name: str) -> np.ndarray:
        """Applied input ``name`` (after actuators and input bounds)."""
        return self._pick(self.u, self.inputs, name, "input")

    def command(self, name: str) -> np.ndarray:
        """Law output ``name`` (before actuators)."""
        return self._pick(self.u_cmd, self.inputs, name, "input")

    def output(self, name: str) -> np.ndarray:
        """True model output ``name`` (noise-free)."""
        return self._pick(self.y_true, self.outputs, name, "output")

    def measurement(self, name: str) -> np.ndarray:
        """Measurement ``name`` as the law saw it."""
        return self._pick(self.y, self.measurements, name, "measurement")

    def disturbance(self, name: str) -> np.ndarray:
        """Disturbance channel ``name``."""
        return self._pick(self.d, self.disturbances, name, "disturbance")

    def reference(self, name: str) -> np.ndarray:
        """Reference channel ``name``."""
        return self._pick(self.r, self.references, name, "reference")

    def estimate(self, name: str) -> np.ndarray:
        """Law estimate ``name`` (``x̂[k|k-1]``)."""
        return self._pick(self.estimates, self.estimate_names, name, "estimate")

    def run(self, i: int) -> SimResult:
        """Run ``i`` of a batch as a single-run result (cut at its own end)."""
        if not self._batch:
            raise DimensionError("run(i) needs a batch result; this is a single run.")
        if not 0 <= i < self.nruns:
            raise DimensionError(f"run index {i} out of range 0..{self.nruns - 1}.")
        n = self.lengths[i]
        arrays: dict[str, Any] = {
            name: (None if getattr(self, name) is None else getattr(self, name)[:n, i])
            for name, _ in _FIELDS
        }
        events = tuple(
            Event(e.t, e.kind, e.detail, None) for e in self.events if e.run in (i, None)
        )
        return SimResult(
            t=self.t[:n],
            **arrays,
            **{g: getattr(self, g) for g in _NAME_GROUPS},
            units=self.units,
            events=events,
            outcome=self.outcomes[i],
            backend=self.backend,
            backend_note=self.backend_note,
        )

    # ------------------------------------------------------------ export
    def _meta(self) -> dict[str, Any]:
        return {
            "format": "rotorlab.SimResult/1",
            "batch": self._batch,
            "names": {g: list(getattr(self, g)) for g in _NAME_GROUPS},
            "units": dict(self.units),
            "events": [[e.t, e.kind, e.detail, e.run] for e in self.events],
            "outcome": _outcome_json(self.outcome),
            "outcomes": [_outcome_json(o) for o in self.outcomes],
            "lengths": list(self.lengths),
            "has_estimates": self.estimates is not None,
        }

    @classmethod
    def _from_meta(cls, meta: Mapping[str, Any], arrays: Mapping[str, Any]) -> SimResult:
        if meta.get("format") != "rotorlab.SimResult/1":
            raise InvalidOptionError(
                f"not a rotorlab SimResult file (format {meta.get('format')!r})."
            )
        names: dict[str, Any] = {g: tuple(v) for g, v in meta["names"].items()}
        return cls(
            **arrays,
            **names,
            units=meta["units"],
            events=tuple(Event(_time_load(t), k, d, r) for t, k, d, r in meta["events"]),
            outcome=_outcome_load(meta["outcome"]),
            outcomes=tuple(_outcome_load(o) for o in meta["outcomes"]),
            lengths=tuple(meta["lengths"]),
        )

    def to_npz(self, path: str | Path) -> None:
        """Write arrays and metadata (names, units, events, outcome) to a ``.npz`` file."""
        arrays = {
            name: getattr(self, name) for name, _ in _FIELDS if getattr(self, name) is not None
        }
        np.savez(path, t=self.t, meta=np.array(json.dumps(self._meta())), **arrays)

    def column_units(self, units: Mapping[str, str] | None = None) -> dict[str, str]:
        """The unit of every exported column (``"x.p"``, ``"r.r0"``, ...), first rule wins:

        1. ``units`` (the caller, e.g. a scenario naming its references), by column
           (``"r.r0"``) or by signal name (``"r0"``);
        2. the result's own ``units`` (the model's ``units`` table, e.g.
           :attr:`rotorlab.models.Quadrotor6DOF.units`), by column or signal name;
        3. position: estimates named ``xhat<i>`` / ``x<i>`` (or any names, when there are as
           many as states) take state i's unit; references ``r<i>`` when there are
           ``len(states) + len(inputs)`` of them take state i's, then input i's unit (the
           ``r = (x_ref, u_ref)`` convention of the course laws);
        4. name conventions: ``t`` s, ``*_deg`` deg, ``*_dot`` the base name's unit per s,
           ``<signal>_bias`` the signal's unit;
        5. ``?`` (:data:`UNKNOWN_UNIT`) otherwise.
        """
        given = dict(units or {})
        own = dict(self.units)

        def named(col: str, sig: str) -> str | None:
            for m in (given, own):
                for key in (col, sig):
                    if key in m:
                        return m[key]
            return None

        state_units = [named(f"x.{s}", s) for s in self.states]
        input_units = [named(f"u.{s}", s) for s in self.inputs]
        known = {
            **{k: v for k, v in zip(self.inputs, input_units, strict=True) if v},
            **{k: v for k, v in zip(self.states, state_units, strict=True) if v},
        }

        def positional(name: str, sig: str, j: int, count: int) -> str | None:
            m = _INDEXED.match(sig)
            if name == "estimates":
                i = int(m.group(1)) if m and not sig.startswith("r") else None
                if i is None and count == len(self.states):
                    i = j
                return state_units[i] if i is not None and i < len(state_units) else None
            if name == "r" and m and sig.startswith("r"):
                i = int(m.group(1))
                if count == len(self.states) + len(self.inputs):
                    return (state_units + input_units)[i]
            return None

        out: dict[str, str] = {"t": "s"}
        for name, group in _FIELDS:
            if getattr(self, name) is None:
                continue
            sigs = getattr(self, group)
            for j, sig in enumerate(sigs):
                col = f"{name}.{sig}"
                unit = (
                    named(col, sig)
                    or positional(name, sig, j, len(sigs))
                    or _convention_unit(sig, known)
                    or UNKNOWN_UNIT
                )
                out[col] = unit
        return out

    def _columns(self, units: Mapping[str, str] | None = None) -> list[tuple[str, str, np.ndarray]]:
        resolved = self.column_units(units)
        cols = []
        for name, group in _FIELDS:
            a = getattr(self, name)
            if a is None:
                continue
            for j, sig in enumerate(getattr(self, group)):
                col = f"{name}.{sig}"
                cols.append((col, resolved[col], a[..., j]))
        return cols

    def to_csv(self, path: str | Path, *, units: Mapping[str, str] | None = None) -> None:
        """Write a CSV: one ``#`` metadata line (JSON), a header ``t [s],x.z [m],...``, rows.

        Every column's unit is in the header (:meth:`column_units`; ``units`` adds or
        overrides units by column, e.g. ``{"r.r0": "rad"}``, or by signal name), and the
        metadata line also lists them under ``column_units``. Every float is written with
        ``repr`` (shortest exact round trip). A batch is written in long form with a ``run``
        column after ``t``.
        """
        cols = self._columns(units)
        head = ["t [s]"] + (["run"] if self._batch else [])
        head += [f"{c} [{u}]" for c, u, _ in cols]
        meta = {**self._meta(), "column_units": {"t": "s", **{c: u for c, u, _ in cols}}}
        lines = ["# " + json.dumps(meta), ",".join(head)]
        K = self.t.shape[0]
        for k in range(K):
            tk = repr(float(self.t[k]))
            if self._batch:
                for i in range(self.nruns):
                    vals = [repr(float(a[k, i])) for _, _, a in cols]
                    lines.append(",".join([tk, str(i), *vals]))
            else:
                lines.append(",".join([tk, *(repr(float(a[k])) for _, _, a in cols)]))
        Path(path).write_text("\n".join(lines) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> SimResult:
        """Load a result written by :meth:`to_npz` or :meth:`to_csv` (by file suffix)."""
        p = Path(path)
        if p.suffix == ".npz":
            with np.load(p, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                arrays = {name: z[name] for name, _ in _FIELDS if name in z.files}
                t = z["t"]
            arrays.setdefault("estimates", None)
            return cls._from_meta(meta, {"t": t, **arrays})
        if p.suffix == ".csv":
            return cls._load_csv(p)
        raise InvalidOptionError(f"SimResult.load reads .npz or .csv files, got {p.name!r}.")

    @classmethod
    def _load_csv(cls, p: Path) -> SimResult:
        text = p.read_text().splitlines()
        if not text or not text[0].startswith("# "):
            raise InvalidOptionError(f"{p.name} has no rotorlab metadata line.")
        meta = json.loads(text[0][2:])
        head = text[1].split(",")
        rows = np.array(
            [[float(v) for v in line.split(",")] for line in text[2:] if line], dtype=float
        ).reshape(-1, len(head))
        batch = bool(meta["batch"])
        n_runs = len(meta["lengths"]) if batch else 1
        off = 2 if batch else 1
        K = rows.shape[0] // n_runs
        t = rows[::n_runs, 0]
        arrays: dict[str, Any] = {"t": t}
        j = off
        names = meta["names"]
        for name, group in _FIELDS:
            if name == "estimates" and not meta["has_estimates"]:
                arrays[name] = None
                continue
            w = len(names[group])
            block = rows[:, j : j + w]
            arrays[name] = block.reshape(K, n_runs, w) if batch else block
            j += w
        return cls._from_meta(meta, arrays)


def _outcome_json(o: Outcome) -> list[Any]:
    return [o.status, o.reason, o.t]


def _time_load(v: Any) -> float:
    """A time of the metadata: a JSON number (``repr`` round-trips exactly), or the hex
    string of files written before the metadata became decimal."""
    return float.fromhex(v) if isinstance(v, str) else float(v)


def _outcome_load(v: list[Any]) -> Outcome:
    return Outcome(v[0], v[1], _time_load(v[2]))


_INDEXED = re.compile(r"^(?:xhat|x|r)(\d+)$")


def _convention_unit(sig: str, known: Mapping[str, str]) -> str | None:
    """Unit from a name convention: ``t`` is s, ``*_deg`` deg, ``*_dot`` the base's unit / s,
    ``<signal>_bias`` / ``bias_<signal>`` / ``b_<signal>`` (an estimated bias) the signal's."""
    if sig == "t":
        return "s"
    if sig.endswith("_deg"):
        return "deg"
    for base in (sig.removesuffix("_bias"), sig.removeprefix("bias_"), sig.removeprefix("b_")):
        if base != sig and base in known:
            return known[base]
    if sig.endswith("_dot"):
        base = known.get(sig[: -len("_dot")])
        if base:
            return "1/s" if base == "1" else f"{base}/s"
    return None
