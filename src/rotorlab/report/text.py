"""Text and JSON reports rendered from the same report dict.

Course report schema (``schema = "rotorlab.course-report/1"``; JSON types in brackets):

================================  ==============================================================
``scenario`` [str]                scenario name, e.g. ``"quad-course"``
``course`` [str]                  course name
``controller`` [str]              ``lqr``, ``lqi`` or ``lqg``
``estimator`` [str]               ``none`` (full state fed back) or ``kalman``
``reference`` [str]               ``steps`` or ``planned``
``settings`` [str|null]           the ``--settings`` loaded over quad_course.toml (``004``, ...
                                  or a file); null for the shipped settings
``payload_kg`` [float]            payload the controller does not know (kg)
``seed`` [int]                    measurement-noise seed
``checkpoints_reached`` [int]     checkpoints reached within the time limit
``checkpoints_total`` [int]       checkpoints on the course
``segment_times_s`` [list]        time (s) from the previous checkpoint (or the start) to each
                                  reached checkpoint
``average_time_s`` [float|null]   mean of ``segment_times_s``
``total_time_s`` [float|null]     time (s) at which the last checkpoint was reached (null if not)
``reference_time_s`` [float]      time-optimal point-mass reference time (s): the minimum of
                                  the point mass with the plant's drag through the checkpoint
                                  spheres (an upper bound, planning.time_optimal)
``reference_lower_bound_s``       its certified lower bound (s) [float]
``reference_gap_percent``         ``100 (reference - lower bound) / lower bound`` [float]
``time_ratio`` [float|null]       ``total_time_s / reference_time_s``
``planned_time_s`` [float|null]   duration of the tracked plan (``planned`` only)
``course_length_m`` [float]       polyline length start -> checkpoints (m)
``time_per_metre_s`` [float|null] ``total_time_s / course_length_m``
``max_tilt_deg`` [float]          largest tilt ``acos(cos φ cos θ)`` until the finish (deg)
``peak_motor_command`` [float]    largest commanded rotor thrust / max rotor thrust
``saturation_fraction`` [float]   fraction of law samples with a rotor command outside
                                  ``[0, max]`` (until the finish)
``time_in_saturation_s`` [float]  the same as a time (s)
``rms_estimate_error_m`` [float|null]  RMS of ``|p̂ - p|`` (m), Kalman only
``plan_holds`` [int]              times the plan clock waited for a missed checkpoint
``outcome`` [str]                 simulator outcome and reason (the text report adds a
                                  ``Diagnosis:`` line when the course was not finished,
                                  :func:`course_diagnosis`)
``loss`` [dict|null]              how the vehicle was lost (the scenario's loss-of-control
                                  guard): ``kind`` (tilt, floor, non-finite), ``t_s``,
                                  ``checkpoints_reached``, ``flying_to``, ``reason``; null
                                  when it was not (the text report's second line says it)
``files`` [dict]                  written files (name -> path), when ``--out`` is given
================================  ==============================================================

Every report is strict JSON (:func:`to_json`, ``allow_nan=False``): a number that does not
exist is ``null``, with the reason in a sibling ``<key>_reason`` string
(:func:`number_or_reason`); :func:`jsonable` turns what is left (NumPy scalars and arrays,
complex numbers, tuples, paths, a stray NaN or infinity) into JSON values.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "COURSE_REPORT_FIELDS",
    "course_diagnosis",
    "format_report",
    "jsonable",
    "number_or_reason",
    "to_json",
    "write_json",
]

#: Suffix of the sibling key that says why a number is null.
REASON_SUFFIX = "_reason"

#: The keys every course report (quad-course) has.
COURSE_REPORT_FIELDS = (
    "schema",
    "scenario",
    "course",
    "controller",
    "estimator",
    "reference",
    "payload_kg",
    "seed",
    "checkpoints_reached",
    "checkpoints_total",
    "segment_times_s",
    "average_time_s",
    "total_time_s",
    "reference_time_s",
    "reference_lower_bound_s",
    "reference_gap_percent",
    "time_ratio",
    "planned_time_s",
    "course_length_m",
    "time_per_metre_s",
    "max_tilt_deg",
    "peak_motor_command",
    "saturation_fraction",
    "time_in_saturation_s",
    "rms_estimate_error_m",
    "plan_holds",
    "outcome",
    "loss",
)

_CONTROLLER_TEXT = {
    "lqr": "LQR with tracking gains Nx, Nu (004 eq. 10-11)",
    "lqi": "LQR with integrators on x, y, z (004 eq. 13-14)",
    "lqg": "LQI with a Kalman filter (004 sect. 2.3)",
}


def _ordinal_from(i: int) -> str:
    return "initial pos." if i == 0 else f"checkpoint {i}"


def _course_text(r: Mapping[str, Any]) -> str:
    est = "estimated by a Kalman filter" if r["estimator"] == "kalman" else "measured (full state)"
    lines = [
        f"{r['scenario']}: {_CONTROLLER_TEXT.get(r['controller'], r['controller'])}, "
        f"{r['reference']} reference, course {r['course']!r}"
        + (f", settings {r['settings']!r}" if r.get("settings") else ""),
        *_loss_headline(r.get("loss")),
        "",
        f"Full state vector: {est}",
        f"Number of checkpoints reached: {r['checkpoints_reached']}/{r['checkpoints_total']}",
        f"Payload: {r['payload_kg']:g} kg",
        "Timing:",
    ]
    for i, s in enumerate(r["segment_times_s"]):
        lines.append(f"From {_ordinal_from(i)} to checkpoint {i + 1}: {s:.3f} s")
    if r["average_time_s"] is not None:
        lines.append(f"Average time: {r['average_time_s']:.3f} s")
    lines.append("")
    if r["total_time_s"] is not None:
        lines.append(
            f"Total time: {r['total_time_s']:.3f} s for {r['course_length_m']:.2f} m "
            f"({r['time_per_metre_s']:.3f} s/m)"
        )
    else:
        lines.append("Total time: not finished within the time limit")
    ratio = "" if r["time_ratio"] is None else f"; course time / reference = {r['time_ratio']:.2f}"
    bound = ""
    if r.get("reference_lower_bound_s") is not None:
        bound = (
            f" (lower bound {r['reference_lower_bound_s']:.3f} s, gap "
            f"{r['reference_gap_percent']:.3f} %)"
        )
    lines.append(f"Time-optimal reference: {r['reference_time_s']:.3f} s{bound}{ratio}")
    if r.get("planned_time_s") is not None:
        lines.append(f"Planned trajectory: {r['planned_time_s']:.3f} s")
    lines.append(f"Maximum tilt: {r['max_tilt_deg']:.1f} deg")
    lines.append(
        f"Peak motor command: {100.0 * r['peak_motor_command']:.0f} % of the maximum rotor "
        f"thrust; in saturation {r['time_in_saturation_s']:.2f} s "
        f"({100.0 * r['saturation_fraction']:.1f} % of the flight)"
    )
    if r.get("rms_estimate_error_m") is not None:
        lines.append(f"RMS position error of the estimate: {r['rms_estimate_error_m']:.4f} m")
    lines.append(f"Simulation: {r['outcome']}")
    diagnosis = course_diagnosis(r)
    if diagnosis is not None:
        lines.append(diagnosis)
    return "\n".join(lines) + "\n"


_LOSS_TEXT = {
    "tilt": "the vehicle tilted beyond the loss-of-control limit",
    "floor": "the vehicle hit the floor of the flight volume",
    "estimate": "the Kalman filter's estimate left the truth beyond the loss limit",
    "non-finite": "the state or the command became non-finite",
}


def _loss_headline(loss: Mapping[str, Any] | None) -> list[str]:
    """The report's second line when the vehicle was lost (the report's ``loss``)."""
    if not loss:
        return []
    what = _LOSS_TEXT.get(str(loss["kind"]), str(loss["kind"]))
    return [
        f"LOST at t = {float(loss['t_s']):.2f} s, flying to checkpoint {loss['flying_to']} "
        f"({loss['checkpoints_reached']} reached): {what}; the numbers below stop there"
    ]


#: Controllers of the course without integral action (they cannot reject a constant force).
_NO_INTEGRAL_ACTION = ("lqr",)


def course_diagnosis(r: Mapping[str, Any]) -> str | None:
    """One ``Diagnosis: ...`` line when the course was not finished, else None.

    A controller without integral action (``lqr``) flown with an unknown payload sags under
    it and never reaches the checkpoints (004 reports this); any other unfinished flight is
    stated plainly: the first checkpoint missed and the simulator's outcome.
    """
    reached, total = int(r["checkpoints_reached"]), int(r["checkpoints_total"])
    if reached >= total:
        return None
    head = f"Diagnosis: {reached}/{total} checkpoints reached"
    payload = float(r.get("payload_kg") or 0.0)
    if r.get("controller") in _NO_INTEGRAL_ACTION and payload > 0:
        return (
            f"{head}: {str(r['controller']).upper()} has no integral action, so it sags under "
            f"the unknown {payload:g} kg payload and settles short of checkpoint {reached + 1} "
            "(as 004 reports); fly --controller lqi or lqg (integrators on x, y, z), or "
            "--payload 0."
        )
    outcome = str(r.get("outcome", ""))
    if outcome.startswith("completed"):
        why = f"checkpoint {reached + 1} was not reached within the time limit ({outcome})"
    else:
        why = f"the flight ended before checkpoint {reached + 1} ({outcome})"
    return f"{head}: {why}."


def format_report(report: Mapping[str, Any]) -> str:
    """The text report: 004's first page for course reports, indented ``key: value`` otherwise.

    Nested mappings are indented under their key, multi-line strings (tables) are printed
    as blocks, and the ``files`` entry (paths written under ``--out``) is left out.
    """
    if report.get("schema") == "rotorlab.course-report/1":
        return _course_text(report)
    lines: list[str] = []
    _key_values(lines, {k: v for k, v in report.items() if k != "files"}, 0)
    return "\n".join(lines) + "\n"


def _key_values(lines: list[str], data: Mapping[str, Any], depth: int) -> None:
    pad = "  " * depth
    for key, value in data.items():
        if isinstance(value, Mapping):
            lines.append(f"{pad}{key}:")
            _key_values(lines, value, depth + 1)
        elif isinstance(value, str) and "\n" in value:
            lines.append(f"{pad}{key}:")
            lines.extend(f"{pad}  {row}" for row in value.rstrip("\n").split("\n"))
        else:
            lines.append(f"{pad}{key}: {value}")


def number_or_reason(report: dict[str, Any], key: str, value: Any, reason: str) -> dict[str, Any]:
    """Set ``report[key] = value`` if it is a finite number, else ``None`` and
    ``report[key + "_reason"] = reason`` (why there is no number); returns ``report``."""
    v = None if value is None else float(value)
    if v is not None and math.isfinite(v):
        report[key] = v
        report.pop(key + REASON_SUFFIX, None)
    else:
        report[key] = None
        report[key + REASON_SUFFIX] = reason
    return report


def _not_finite(v: float) -> str:
    return "not a number (nan)" if math.isnan(v) else f"not finite ({v})"


def jsonable(value: Any) -> Any:
    """A copy of ``value`` made of JSON values only, strict (no NaN, no infinity).

    Mappings (keys as str), lists and tuples are copied; NumPy scalars and arrays become
    numbers and lists, complex numbers ``[re, im]``, paths strings. A non-finite float
    becomes ``None``; inside a mapping it also gets a ``<key>_reason`` sibling (unless
    the report already says why) naming what it was, so every null says why it is null.
    """
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for k, v in value.items():
            key = str(k)
            out[key] = jsonable(v)
            f = _as_float(v)
            if f is not None and not math.isfinite(f):
                reason = key + REASON_SUFFIX
                if reason not in value:
                    out[reason] = f"{_not_finite(f)}: the computation gave no number"
        return out
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (complex, np.complexfloating)):
        return [jsonable(float(value.real)), jsonable(float(value.imag))]
    f = _as_float(value)
    if f is not None:
        return f if math.isfinite(f) else None
    if isinstance(value, Path):
        return str(value)
    if value is None or isinstance(value, str):
        return value
    raise TypeError(
        f"cannot write a {type(value).__name__} to a JSON report; convert it to numbers, "
        "strings, lists or dicts first."
    )


def _as_float(v: Any) -> float | None:
    if isinstance(v, (bool, np.bool_, int, np.integer)):
        return None
    if isinstance(v, (float, np.floating)):
        return float(v)
    return None


def to_json(report: Mapping[str, Any], *, indent: int | None = 2) -> str:
    """The report as strict JSON text (:func:`jsonable`, then ``allow_nan=False``)."""
    return json.dumps(jsonable(report), indent=indent, sort_keys=False, allow_nan=False)


def write_json(report: Mapping[str, Any], path: str | Path) -> None:
    """Write the report as indented, strict JSON (UTF-8; :func:`to_json`)."""
    Path(path).write_text(to_json(report) + "\n", encoding="utf-8")


def write_report(
    report: dict[str, Any],
    out: str | Path,
    files: Mapping[str, str],
    text: Callable[[Mapping[str, Any]], str] = format_report,
) -> dict[str, Any]:
    """Write ``report.json`` (strict, :func:`write_json`) and ``report.txt`` (``text`` of
    the report, default :func:`format_report`, ending in one newline) into ``out``;
    return the JSON-able report.

    ``report["files"]`` becomes ``files`` (the figures and trajectories already written)
    plus ``report_json`` and ``report_text``, so both files list every file of the run.
    """
    out = Path(out)
    report["files"] = {
        **files,
        "report_json": str(out / "report.json"),
        "report_text": str(out / "report.txt"),
    }
    done: dict[str, Any] = jsonable(report)
    write_json(done, out / "report.json")
    body = text(done)
    (out / "report.txt").write_text(body if body.endswith("\n") else body + "\n", encoding="utf-8")
    return done
