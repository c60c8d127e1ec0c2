"""Checkpoint courses: positions in a flight volume, read from TOML and validated.

A course (reference 004's "parcour") is a start position and an ordered list of
checkpoints; a checkpoint counts as reached when the vehicle is within its radius, and the
next one then becomes the target. All lengths are metres (world frame, z up), times
seconds.

TOML layout (a ``[course]`` table; unknown keys are rejected)::

    [course]
    name = "default"
    start = [-2.0, -2.0, 1.0]          # m, hover position at t = 0
    radius_m = 0.1                     # m, default radius of every checkpoint
    time_limit_s = 60.0                # s, the run stops after this
    volume_min = [-3.0, -3.0, 0.0]     # m, flight volume (checkpoints must lie inside)
    volume_max = [3.0, 3.0, 3.0]
    checkpoints = [[-2.0, 0.0, 1.5], ...]
    radii_m = [...]                    # optional, one radius per checkpoint

Limits (:data:`MAX_CHECKPOINTS`, :data:`MAX_TIME_LIMIT_S`, :data:`MIN_SEGMENT_M`): at most
30 checkpoints (the time-optimal planner's cost grows about as n³: measured on random
courses 0.2 s for 7, 4.3 s for 20, 16.6 s for 30 and 49 s for 40 checkpoints, per plan,
and a planned flight plans at least twice), a time limit of at most 3600 s (a run records
every law step), and each checkpoint at least 1 mm from the previous one (or from the
start): a segment of zero length has no direction to fly.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import frozen
from rotorlab.errors import ParameterError

__all__ = [
    "MAX_CHECKPOINTS",
    "MAX_TIME_LIMIT_S",
    "MIN_SEGMENT_M",
    "Course",
    "course_from_dict",
    "load_course",
    "random_course",
    "varied_course",
]

#: Most checkpoints of a course.
MAX_CHECKPOINTS = 30

#: Longest time limit of a course, s (a run's recorded arrays grow with it).
MAX_TIME_LIMIT_S = 3600.0

#: Shortest distance between consecutive points (start, checkpoints), m.
MIN_SEGMENT_M = 1e-3

_KEYS = {
    "name",
    "start",
    "radius_m",
    "time_limit_s",
    "volume_min",
    "volume_max",
    "checkpoints",
    "radii_m",
}
_REQUIRED = ("start", "time_limit_s", "volume_min", "volume_max", "checkpoints")


def _point(where: str, value: Any) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{where} must be three numbers [x, y, z] in m, got {value!r}."
        ) from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ParameterError(f"{where} must be three finite numbers [x, y, z] in m, got {value!r}.")
    return arr


@dataclass(frozen=True, eq=False)
class Course:
    """An ordered checkpoint course inside a box-shaped flight volume.

    Parameters
    ----------
    checkpoints : (K, 3) array_like
        Checkpoint positions (m), world frame, in flying order; K >= 1.
    start : (3,) array_like
        Start position (m); the vehicle hovers there at rest at t = 0.
    time_limit : float
        Time limit of a run (s), > 0.
    radii : float or (K,) array_like
        Radius (m) within which each checkpoint counts as reached (default 0.1), > 0.
    volume_min, volume_max : (3,) array_like
        Corners of the flight volume (m); start and checkpoints must lie inside.
    name : str
        A label for reports.

    Raises
    ------
    ParameterError
        On a malformed point, a non-positive radius or time limit, an empty or
        inverted volume, or a start or checkpoint outside the volume (the message names
        the point and the violated bound).
    """

    checkpoints: ArrayLike
    start: ArrayLike
    time_limit: float
    radii: ArrayLike = 0.1
    volume_min: ArrayLike = (-3.0, -3.0, 0.0)
    volume_max: ArrayLike = (3.0, 3.0, 3.0)
    name: str = "course"
    segment_lengths: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        try:
            cps = np.array(self.checkpoints, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(
                f"checkpoints must be a list of [x, y, z] positions in m, got {self.checkpoints!r}."
            ) from None
        if cps.ndim != 2 or cps.shape[0] < 1 or cps.shape[1] != 3:
            raise ParameterError(
                "checkpoints must be a non-empty list of [x, y, z] positions in m, got shape "
                f"{cps.shape}."
            )
        if cps.shape[0] > MAX_CHECKPOINTS:
            raise ParameterError(
                f"a course has at most {MAX_CHECKPOINTS} checkpoints, got {cps.shape[0]}: the "
                "time-optimal planner takes about 17 s for 30 and grows as n^3; split the "
                "course into shorter ones."
            )
        if not np.all(np.isfinite(cps)):
            raise ParameterError("checkpoint positions must be finite numbers (m).")
        start = _point("start", self.start)
        lo = _point("volume_min", self.volume_min)
        hi = _point("volume_max", self.volume_max)
        if np.any(hi <= lo):
            raise ParameterError(
                f"the flight volume is empty: volume_max {hi.tolist()} must exceed volume_min "
                f"{lo.tolist()} on every axis."
            )
        try:
            radii = np.array(self.radii, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(
                f"checkpoint radii must be numbers (m), got {self.radii!r}."
            ) from None
        if radii.ndim > 1 or (radii.ndim == 1 and radii.shape[0] != cps.shape[0]):
            raise ParameterError(
                f"radii_m must give one radius per checkpoint ({cps.shape[0]}), got "
                f"{radii.size} value(s); or give one radius_m for all."
            )
        radii = np.broadcast_to(radii, (cps.shape[0],)).copy()
        if not np.all(np.isfinite(radii)) or np.any(radii <= 0.0):
            raise ParameterError(f"checkpoint radii must be positive (m), got {radii.tolist()}.")
        tl = float(self.time_limit)
        if not (math.isfinite(tl) and tl > 0.0):
            raise ParameterError(f"time_limit_s must be a positive number of seconds, got {tl}.")
        if tl > MAX_TIME_LIMIT_S:
            raise ParameterError(
                f"time_limit_s must be at most {MAX_TIME_LIMIT_S:g} s (one hour), got {tl:g} s."
            )
        axes = "xyz"
        for label, p in [("start", start)] + [
            (f"checkpoint {i + 1}", c) for i, c in enumerate(cps)
        ]:
            for j in range(3):
                if not lo[j] <= p[j] <= hi[j]:
                    raise ParameterError(
                        f"{label} {p.tolist()} is outside the flight volume: {axes[j]} = "
                        f"{p[j]:g} m is not in [{lo[j]:g}, {hi[j]:g}] m."
                    )
        pts = np.vstack([start, cps])
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        for i, length in enumerate(seg):
            if length < MIN_SEGMENT_M:
                prev = "the start" if i == 0 else f"checkpoint {i}"
                raise ParameterError(
                    f"checkpoint {i + 1} {cps[i].tolist()} is {length:g} m from {prev}; "
                    f"consecutive points must be at least {MIN_SEGMENT_M * 1e3:g} mm apart "
                    "(remove the repeated checkpoint)."
                )
        set_ = object.__setattr__
        set_(self, "checkpoints", frozen(cps))
        set_(self, "start", frozen(start))
        set_(self, "radii", frozen(radii))
        set_(self, "volume_min", frozen(lo))
        set_(self, "volume_max", frozen(hi))
        set_(self, "time_limit", tl)
        set_(self, "name", str(self.name))
        set_(self, "segment_lengths", frozen(seg))

    @property
    def n_checkpoints(self) -> int:
        """Number of checkpoints K."""
        return int(self.checkpoints.shape[0])  # type: ignore[union-attr]

    @property
    def length(self) -> float:
        """Length (m) of the polyline start -> checkpoint 1 -> ... -> checkpoint K."""
        return float(np.sum(self.segment_lengths))

    def to_dict(self) -> dict[str, Any]:
        """The ``[course]`` table as plain Python values (inverse of course_from_dict)."""
        return {
            "name": self.name,
            "start": self.start.tolist(),  # type: ignore[union-attr]
            "time_limit_s": self.time_limit,
            "volume_min": self.volume_min.tolist(),  # type: ignore[union-attr]
            "volume_max": self.volume_max.tolist(),  # type: ignore[union-attr]
            "checkpoints": self.checkpoints.tolist(),  # type: ignore[union-attr]
            "radii_m": self.radii.tolist(),  # type: ignore[union-attr]
        }


def course_from_dict(data: dict[str, Any], *, source: str = "course") -> Course:
    """Build a :class:`Course` from a ``[course]`` table (see the module docstring).

    Raises ParameterError naming the missing or unknown field and the source.
    """
    if not isinstance(data, dict):
        raise ParameterError(f"{source}: the [course] table must be a table of fields.")
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise ParameterError(
            f"{source}: unknown course field(s) {unknown}; the known ones are {sorted(_KEYS)}."
        )
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise ParameterError(f"{source}: the course is missing the field(s) {missing}.")
    radii = data.get("radii_m", data.get("radius_m", 0.1))
    try:
        return Course(
            checkpoints=data["checkpoints"],
            start=data["start"],
            time_limit=data["time_limit_s"],
            radii=radii,  # type: ignore[arg-type]
            volume_min=data["volume_min"],
            volume_max=data["volume_max"],
            name=data.get("name", "course"),
        )
    except ParameterError as exc:
        raise ParameterError(f"{source}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{source}: malformed course field: {exc}") from None


def load_course(path: str | Path) -> Course:
    """Read the ``[course]`` table of a TOML file.

    Raises ParameterError when the file is missing, is not TOML, has no ``[course]``
    table, or the course is invalid.
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ParameterError(f"cannot read course file {str(p)!r}: {exc.strerror}.") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{p}: not valid TOML: {exc}.") from None
    if "course" not in data:
        raise ParameterError(f"{p}: no [course] table (see rotorlab.planning.course).")
    return course_from_dict(data["course"], source=str(p))


def random_course(
    rng: np.random.Generator,
    *,
    n_checkpoints: int = 7,
    segment_range: tuple[float, float] = (1.0, 4.0),
    volume_min: ArrayLike = (-3.0, -3.0, 0.0),
    volume_max: ArrayLike = (3.0, 3.0, 3.0),
    margin: float = 0.5,
    time_limit: float = 60.0,
    radius: float = 0.1,
) -> Course:
    """A random valid course: each segment's length in ``segment_range`` (m).

    Points are drawn inside the volume shrunk by ``margin`` (m) on every side (so the
    vehicle has room to overshoot); a candidate next point is a random direction and
    length from the previous one, redrawn until it lies inside.
    """
    lo = np.asarray(volume_min, dtype=float) + margin
    hi = np.asarray(volume_max, dtype=float) - margin
    if np.any(hi <= lo):
        raise ParameterError("random_course: the margin leaves no room inside the volume.")
    smin, smax = segment_range
    if not 0.0 < smin <= smax:
        raise ParameterError(f"segment_range must satisfy 0 < min <= max, got {segment_range}.")
    start = rng.uniform(lo, hi)
    pts: list[np.ndarray] = []
    prev = start
    for _ in range(n_checkpoints):
        for _attempt in range(10_000):
            d = rng.normal(size=3)
            d /= np.linalg.norm(d)
            cand = prev + rng.uniform(smin, smax) * d
            if np.all(cand >= lo) and np.all(cand <= hi):
                break
        else:  # pragma: no cover - the volume is far larger than the segments
            raise ParameterError("random_course: no valid next checkpoint found.")
        pts.append(cand)
        prev = cand
    return Course(
        checkpoints=np.array(pts),
        start=start,
        time_limit=time_limit,
        radii=radius,
        volume_min=volume_min,
        volume_max=volume_max,
        name="random",
    )


#: Segment kinds of :func:`varied_course`, drawn with equal probability.
SEGMENT_KINDS = ("random", "steep", "reversal", "wall", "short", "long")


def varied_course(
    rng: np.random.Generator,
    *,
    n_checkpoints: int = 7,
    volume_min: ArrayLike = (-3.0, -3.0, 0.0),
    volume_max: ArrayLike = (3.0, 3.0, 3.0),
    clearance: float = 0.1,
    start_height: float | None = 1.0,
    time_limit: float = 40.0,
    radius: float = 0.1,
) -> Course:
    """A random valid course that covers what users fly (tests and campaigns).

    Unlike :func:`random_course` (segments of 1-4 m well inside the volume), each segment
    is one of :data:`SEGMENT_KINDS`, drawn with equal probability:

    - ``random``: 1-4 m in a random 3-D direction;
    - ``steep``: 1-2.5 m climbing or descending within 20° of the vertical;
    - ``reversal``: 1-3 m back within 35° of the direction the previous segment came from;
    - ``wall``: to a point ``clearance`` from a random wall, the floor or the ceiling;
    - ``short``: 0.3-1 m; ``long``: 3-6 m.

    Every checkpoint lies at least ``clearance`` (m) inside the volume (so its sphere of
    ``radius`` is inside for ``radius <= clearance``); the start is at ``start_height``
    (m; None: a random height) at a random horizontal position. A kind with no valid point
    from where the course is (e.g. a long segment from the middle of a small volume) is
    redrawn.
    """
    lo = np.asarray(volume_min, dtype=float) + clearance
    hi = np.asarray(volume_max, dtype=float) - clearance
    if np.any(hi <= lo):
        raise ParameterError("varied_course: the clearance leaves no room inside the volume.")
    z0 = rng.uniform(lo[2], hi[2]) if start_height is None else float(start_height)
    if not lo[2] <= z0 <= hi[2]:
        raise ParameterError(
            f"varied_course: start_height {z0:g} m is not within the volume's clearance "
            f"[{lo[2]:g}, {hi[2]:g}] m."
        )
    start = np.array([rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1]), z0])

    def unit(v: np.ndarray) -> np.ndarray:
        return v / np.linalg.norm(v)

    def cone(axis: np.ndarray, half_angle: float) -> np.ndarray:
        """A random unit vector within ``half_angle`` (rad) of ``axis``."""
        while True:
            d = unit(rng.normal(size=3))
            if float(d @ axis) >= math.cos(half_angle):
                return d

    pts: list[np.ndarray] = []
    prev, came = start, unit(rng.normal(size=3))
    while len(pts) < n_checkpoints:
        cand = None
        for _attempt in range(200):
            kind = SEGMENT_KINDS[int(rng.integers(len(SEGMENT_KINDS)))]
            if kind == "wall":
                axis = int(rng.integers(3))
                c = rng.uniform(lo, hi)
                c[axis] = lo[axis] if rng.random() < 0.5 else hi[axis]
            else:
                if kind == "steep":
                    d = cone(np.array([0.0, 0.0, 1.0 if rng.random() < 0.5 else -1.0]), 0.35)
                elif kind == "reversal":
                    d = cone(-came, 0.6)
                else:
                    d = unit(rng.normal(size=3))
                length = {"random": (1.0, 4.0), "steep": (1.0, 2.5), "reversal": (1.0, 3.0)}.get(
                    kind, (0.3, 1.0) if kind == "short" else (3.0, 6.0)
                )
                c = prev + rng.uniform(*length) * d
            if np.all(c >= lo) and np.all(c <= hi) and np.linalg.norm(c - prev) >= 0.3:
                cand = c
                break
        if cand is None:  # pragma: no cover - the kinds cover the volume
            raise ParameterError("varied_course: no valid next checkpoint found.")
        came = unit(cand - prev)
        pts.append(cand)
        prev = cand
    return Course(
        checkpoints=np.array(pts),
        start=start,
        time_limit=time_limit,
        radii=radius,
        volume_min=volume_min,
        volume_max=volume_max,
        name="varied",
    )
