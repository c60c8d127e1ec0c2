"""Experiment logs: what a rig (or a simulated experiment) records, and its CSV layout.

An :class:`ExperimentLog` is a time grid ``t`` [s] (strictly increasing), the applied
inputs ``u`` (shape ``(K, m)``) and the measured outputs ``y`` (shape ``(K, p)``), each
column named and with a unit, plus free-form metadata (the experiment's name, the
excitation, the rig). Sample ``k`` holds ``y_k`` measured at ``t_k`` and the input
``u_k`` applied from ``t_k`` to ``t_{k+1}`` (zero-order hold), the order of
:mod:`rotorlab.sim.loop`.

The CSV layout (what :func:`write_log` writes and :func:`read_log` reads)::

    # rotorlab experiment log
    # name: cos7
    # excitation: cosine 7 rad/s, amplitude 0.1 N m
    t [s],u [N m],alpha [rad],beta [rad]
    0.0,0.1,0.0,0.0
    ...

Lines starting with ``#`` before the header are metadata (``key: value``); the header
names every column ``name [unit]`` (the unit may be omitted by hand-written logs: it is
then taken from the rig's model, or ``?``). The first column is the time. Which columns
are inputs and which outputs is decided by the reader's caller (the rig's model names),
so a user's logger only has to name its columns like the model's signals; extra columns
are ignored.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from rotorlab._arrays import frozen
from rotorlab.errors import DimensionError, InvalidNamesError, NonFiniteError, ParameterError

__all__ = ["ExperimentLog", "LogFormatError", "read_log", "write_log"]

_HEADER = re.compile(r"^\s*([^\[\]]+?)\s*(?:\[([^\[\]]*)\])?\s*$")


class LogFormatError(ParameterError):
    """A log file that cannot be read: missing columns, bad numbers, NaN rows, time order."""


@dataclasses.dataclass(frozen=True, eq=False)
class ExperimentLog:
    """One experiment's record (see the module docstring).

    Parameters
    ----------
    t : (K,) array_like
        Sample times in s, strictly increasing, finite.
    u : (K, m) array_like
        Applied inputs (held from t_k to t_{k+1}).
    y : (K, p) array_like
        Measured outputs at t_k.
    inputs, outputs : sequence of str
        Column names of ``u`` and ``y``.
    units : mapping, optional
        Unit of each input and output by name (``"?"`` for the missing ones).
    name : str
        The experiment's name (file stem, ``"cos7"``, ...).
    meta : mapping, optional
        Free-form ``str -> str`` metadata.
    """

    t: np.ndarray
    u: np.ndarray
    y: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    units: Mapping[str, str] = dataclasses.field(default_factory=dict)
    name: str = "experiment"
    meta: Mapping[str, str] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise DimensionError(
                f"log {self.name!r}: t must be 1-D with >= 2 samples, got {t.shape}."
            )
        u = np.array(self.u, dtype=float)
        y = np.array(self.y, dtype=float)
        for label, a in (("u", u), ("y", y)):
            if a.ndim not in (1, 2) or a.shape[0] != t.size:
                raise DimensionError(
                    f"log {self.name!r}: {label} must have one row per sample ({t.size}), got "
                    f"shape {a.shape}."
                )
        u, y = u.reshape(t.size, -1), y.reshape(t.size, -1)
        inputs, outputs = tuple(self.inputs), tuple(self.outputs)
        if u.shape[1] != len(inputs) or y.shape[1] != len(outputs):
            raise DimensionError(
                f"log {self.name!r}: u has {u.shape[1]} columns for {len(inputs)} input names "
                f"and y {y.shape[1]} for {len(outputs)} output names."
            )
        names = ("t", *inputs, *outputs)
        if len(set(names)) != len(names):
            raise InvalidNamesError(f"log {self.name!r}: column names repeat: {list(names)}.")
        _check_rows(self.name, t, np.column_stack([u, y]))
        units = {n: str(self.units.get(n, "?")) for n in (*inputs, *outputs)}
        object.__setattr__(self, "t", frozen(t))
        object.__setattr__(self, "u", frozen(u))
        object.__setattr__(self, "y", frozen(y))
        object.__setattr__(self, "inputs", inputs)
        object.__setattr__(self, "outputs", outputs)
        object.__setattr__(self, "units", MappingProxyType(units))
        object.__setattr__(
            self, "meta", MappingProxyType({str(k): str(v) for k, v in self.meta.items()})
        )

    @property
    def dt(self) -> float:
        """The mean sample period in s."""
        return float((self.t[-1] - self.t[0]) / (self.t.size - 1))

    def is_uniform(self, rtol: float = 1e-6) -> bool:
        """True when every period equals :attr:`dt` within ``rtol`` (relative)."""
        return bool(np.all(np.abs(np.diff(self.t) - self.dt) <= rtol * self.dt))

    def output(self, name: str) -> np.ndarray:
        """One measured output column by name."""
        return self.y[:, _index(self.outputs, name, "output", self.name)]

    def input(self, name: str) -> np.ndarray:
        """One input column by name."""
        return self.u[:, _index(self.inputs, name, "input", self.name)]

    def replace(self, **changes: Any) -> ExperimentLog:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


def _index(names: tuple[str, ...], name: str, kind: str, log: str) -> int:
    if name not in names:
        raise InvalidNamesError(f"log {log!r} has no {kind} {name!r}; it has {list(names)}.")
    return names.index(name)


def _check_rows(
    name: str, t: np.ndarray, data: np.ndarray, lines: Sequence[int] | None = None
) -> None:
    """Finite values and strictly increasing time; errors name the row (data row 0 = first)
    and, for a file, its line number."""

    def where(i: int) -> str:
        return f"data row {i}" + (f" (line {lines[i]})" if lines is not None else "")

    bad = ~np.isfinite(t) | ~np.all(np.isfinite(data), axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise NonFiniteError(
            f"log {name!r}: {where(i)} at t = {t[i]} s holds NaN or infinity "
            f"({int(bad.sum())} such row(s)); remove or fill those rows."
        )
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0)) + 1
        raise LogFormatError(
            f"log {name!r}: time is not strictly increasing at {where(i)}: t = {t[i]} s after "
            f"{t[i - 1]} s; sort the rows or remove the repeated samples."
        )


def write_log(log: ExperimentLog, path: str | Path) -> Path:
    """Write ``log`` in the CSV layout of the module docstring (floats as ``repr``)."""
    p = Path(path)
    lines = ["# rotorlab experiment log", f"# name: {log.name}"]
    for k, v in log.meta.items():
        if k != "name":
            lines.append(f"# {k}: {' '.join(v.split())}")
    head = ["t [s]"] + [f"{n} [{log.units[n]}]" for n in (*log.inputs, *log.outputs)]
    lines.append(",".join(head))
    data = np.column_stack([log.t, log.u, log.y])
    lines += [",".join(repr(float(v)) for v in row) for row in data]
    p.write_text("\n".join(lines) + "\n")
    return p


def read_log(
    path: str | Path,
    *,
    inputs: Sequence[str],
    outputs: Sequence[str],
    units: Mapping[str, str] | None = None,
) -> ExperimentLog:
    """Read a CSV log, taking the named input and output columns.

    Parameters
    ----------
    path : path
        The CSV file (layout of the module docstring).
    inputs, outputs : sequence of str
        The column names to read as inputs and outputs (a rig's model names them).
    units : mapping, optional
        Expected unit by column name: a header unit that differs raises (so a log in
        degrees is not read as radians); a missing header unit is taken from here.

    Raises
    ------
    LogFormatError
        No header, missing columns (all of them are named), unreadable numbers, a row
        with the wrong number of fields, a unit that differs, time not increasing (the
        row is named); :class:`~rotorlab.errors.NonFiniteError` for a NaN row (named).
    """
    p = Path(path)
    if not p.is_file():
        raise LogFormatError(f"log {str(p)!r} does not exist or is not a file.")
    lines = p.read_text().splitlines()
    meta: dict[str, str] = {}
    i = 0
    while i < len(lines) and (lines[i].startswith("#") or not lines[i].strip()):
        text = lines[i].lstrip("#").strip()
        if ":" in text:
            k, v = text.split(":", 1)
            meta[k.strip()] = v.strip()
        i += 1
    if i >= len(lines):
        raise LogFormatError(f"log {p.name}: no header line (e.g. 't [s],u [N m],alpha [rad]').")
    header_line = i + 1  # 1-based line number of the header
    cols: list[tuple[str, str | None]] = []
    for field in lines[i].split(","):
        m = _HEADER.match(field)
        if m is None or not m.group(1):
            raise LogFormatError(
                f"log {p.name} line {header_line}: header field {field!r} is not 'name [unit]'."
            )
        cols.append((m.group(1), m.group(2)))
    names = [c[0] for c in cols]
    if len(set(names)) != len(names):
        raise LogFormatError(f"log {p.name} line {header_line}: repeated column names {names}.")
    if names[0] != "t":
        raise LogFormatError(
            f"log {p.name} line {header_line}: the first column must be the time 't [s]', "
            f"got {names[0]!r}."
        )
    wanted = [*inputs, *outputs]
    missing = [n for n in wanted if n not in names]
    if missing:
        raise LogFormatError(
            f"log {p.name}: missing column(s) {missing}; the header has {names} (the rig needs "
            f"inputs {list(inputs)} and outputs {list(outputs)})."
        )
    expected = dict(units or {})
    col_units: dict[str, str] = {}
    for n, u in cols:
        if n in expected and u is not None and u.strip() != expected[n]:
            raise LogFormatError(
                f"log {p.name}: column {n!r} is in [{u}] but the rig expects [{expected[n]}]; "
                "convert it first."
            )
        col_units[n] = u.strip() if u is not None else expected.get(n, "?")
    if cols[0][1] is not None and cols[0][1].strip() != "s":
        raise LogFormatError(f"log {p.name}: time column must be in [s], got [{cols[0][1]}].")
    body = lines[i + 1 :]
    first = header_line + 1
    rows = []
    line_numbers = []
    for j, line in enumerate(body):
        if not line.strip():
            continue
        line_numbers.append(first + j)
        fields = line.split(",")
        if len(fields) != len(cols):
            raise LogFormatError(
                f"log {p.name} line {first + j}: {len(fields)} fields, the header has {len(cols)}."
            )
        try:
            rows.append([_number(v) for v in fields])
        except ValueError as exc:
            raise LogFormatError(f"log {p.name} line {first + j}: {exc}") from None
    if len(rows) < 2:
        raise LogFormatError(f"log {p.name}: needs at least 2 data rows, got {len(rows)}.")
    data = np.array(rows, dtype=float)
    idx = {n: k for k, n in enumerate(names)}
    sel = [idx[n] for n in wanted]
    name = meta.pop("name", p.stem)
    meta.pop("rotorlab experiment log", None)
    _check_rows(name, data[:, 0], data[:, sel], lines=line_numbers)
    m = len(inputs)
    return ExperimentLog(
        t=data[:, 0],
        u=data[:, sel[:m]],
        y=data[:, sel[m:]],
        inputs=tuple(inputs),
        outputs=tuple(outputs),
        units={n: col_units[n] for n in wanted},
        name=name,
        meta=meta,
    )


def _number(v: str) -> float:
    s = v.strip()
    if s == "" or s.lower() in ("nan", "na", "null"):
        return math.nan
    try:
        return float(s)
    except ValueError:
        raise ValueError(f"{s!r} is not a number") from None
