"""Reports: text and JSON from one report dict, and matplotlib figures (Agg, never shown)."""

from rotorlab.report.figures import course_figure
from rotorlab.report.text import (
    COURSE_REPORT_FIELDS,
    course_diagnosis,
    format_report,
    jsonable,
    number_or_reason,
    to_json,
    write_json,
    write_report,
)

__all__ = [
    "COURSE_REPORT_FIELDS",
    "course_diagnosis",
    "course_figure",
    "format_report",
    "jsonable",
    "number_or_reason",
    "to_json",
    "write_json",
    "write_report",
]
