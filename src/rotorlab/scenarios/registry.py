"""A registry of named, runnable scenarios (the documents' experiments).

A scenario is any object with::

    name: str                          # e.g. "quad-course" (what `rotorlab run NAME` takes)
    description: str                   # one line for `rotorlab list`
    options: tuple[ScenarioOption, ...]  # the options `run` accepts, with defaults
    def run(self, *, seed: int = 0, out: Path | None = None, plots: bool = True,
            progress: Callable[[str], None] | None = None, **options) -> dict

``run`` returns the report as a JSON-serializable dict (it writes files only under
``out``). A scenario may also define ``text(report) -> str``, its own text rendering of
that dict; :func:`report_text` uses it, else the generic
:func:`rotorlab.report.format_report`. Scenario modules register an instance with
:func:`register` when imported; ``rotorlab.scenarios`` imports the built-in ones.

Optional capabilities, which the command line asks for (:func:`campaign_plan`,
:func:`flight_law` raise :class:`~rotorlab.errors.CapabilityError` saying why when a
scenario lacks one)::

    def campaign(self, **options) -> CampaignPlan     # `rotorlab montecarlo NAME`
    def flight_law(self, *, seed: int = 0, **options) -> FlightLaw   # `rotorlab codegen NAME`

A scenario whose law cannot run on a flight computer defines ``flight_law`` to raise
``CapabilityError`` with the reason (the CLI prints it).

Validation, before any work
---------------------------
:func:`check_options` refuses an unknown option name and a value outside the option's
``choices`` (compared by type and value: an array or a number is never "lqr"), and runs
the option's own ``check``. Options named ``dt_law``, ``payload`` and ``course`` mean
the same in every scenario (the command line's ``--dt-law``, ``--payload``,
``--course``) and are checked by :func:`law_period`, :func:`payload_kg` and
:func:`course_file` unless the option declares its own check. :func:`check_run`
validates ``run``'s own arguments (``seed``, ``out``, ``plots``, ``progress``). Both
raise :class:`~rotorlab.errors.InvalidOptionError` naming the option and the fix
(:class:`~rotorlab.errors.ParameterError` for a physical value out of range: a law
period, a payload), and return the normalized values, so a scenario calls them first
and works only on what they return.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from rotorlab.errors import CapabilityError, InvalidOptionError, ParameterError, RotorlabError

__all__ = [
    "DT_LAW_RANGE",
    "SEED_MAX",
    "CampaignPlan",
    "FlightLaw",
    "Scenario",
    "ScenarioOption",
    "campaign_plan",
    "check_options",
    "check_run",
    "check_seed",
    "course_file",
    "flight_law",
    "get_scenario",
    "law_period",
    "law_period_dividing",
    "payload_kg",
    "register",
    "report_text",
    "scenario_names",
    "writable_dir",
]

#: Seeds every scenario (and the result store, signed 64-bit) accepts: 0..2**63 - 1.
SEED_MAX = 2**63 - 1

#: Law periods a scenario accepts, in s: 10 µs to 1 s (100 kHz to 1 Hz). The rigs' laws
#: run at 200-500 Hz; a period outside this range is a unit slip (ms for s), and a tiny
#: one would make a run of millions of samples.
DT_LAW_RANGE = (1e-5, 1.0)


@dataclass(frozen=True)
class ScenarioOption:
    """One option of a scenario: name, default, one-line help, allowed values (or None).

    ``check``, if given, validates a value other than None and returns it normalized
    (raising a :class:`~rotorlab.errors.RotorlabError`); by default the options named
    ``dt_law``, ``payload`` and ``course`` get :func:`law_period`, :func:`payload_kg`
    and :func:`course_file` (module docstring).
    """

    name: str
    default: Any
    help: str
    choices: tuple[Any, ...] | None = None
    check: Callable[[Any], Any] | None = None


def _short(value: object) -> str:
    try:
        text = repr(value)
    except Exception:
        text = f"<{type(value).__name__}>"
    return text if len(text) <= 60 else text[:57] + "..."


def _real(name: str, value: object, what: str) -> float:
    """A finite real number (bools, strings, arrays refused): ParameterError otherwise."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{name} must be {what}, got {_short(value)}.")
    try:
        v = float(value)
    except OverflowError:
        v = math.inf
    if not math.isfinite(v):
        raise ParameterError(f"{name} must be {what} (finite), got {_short(value)}.")
    return v


def law_period(value: object) -> float:
    """A law period ``dt_law`` in s within :data:`DT_LAW_RANGE`, as a float
    (ParameterError otherwise: a physical value)."""
    lo, hi = DT_LAW_RANGE
    what = f"a law period in seconds, {lo:g} to {hi:g}"
    v = _real("dt_law", value, what)
    if not lo <= v <= hi:
        raise ParameterError(
            f"dt_law must be {what} (the rigs' laws run at 0.002-0.005 s), got {v:g} s; "
            "give it in seconds (2 ms is 0.002)."
        )
    return v


#: Mantissas of the "round" law periods :func:`law_period_dividing` suggests (1, 2, 2.5,
#: 4, 5 times a power of ten: 0.002, 0.0025, 0.004, 0.005, 0.01 s, ...).
_ROUND_MANTISSAS = (1.0, 2.0, 2.5, 4.0, 5.0)


def _periods(duration: float, dt: float) -> float | None:
    """``duration / dt`` when it is a whole number (1e-9 relative, as the simulator
    judges ``t_final``), else None."""
    ratio = duration / dt
    k = round(ratio)
    return float(k) if k >= 1 and abs(ratio - k) <= 1e-9 * max(1.0, ratio) else None


def law_period_dividing(
    durations: Callable[[], Mapping[str, float]],
) -> Callable[[object], float]:
    """A ``dt_law`` check for a scenario whose runs last fixed durations.

    The returned check applies :func:`law_period`, then refuses a period that is not a
    whole fraction of every duration ``durations()`` returns (name -> s, read from the
    scenario's data when the option is checked), the rule the simulator applies to
    ``t_final``: the user learns it before the design step, with round periods that do
    divide them (ParameterError). A command-line user cannot change the durations, so
    the message offers law periods, not durations.
    """

    def check(value: object) -> float:
        v = law_period(value)
        named = {str(k): float(t) for k, t in durations().items()}
        bad = {k: t for k, t in named.items() if _periods(t, v) is None}
        if not bad:
            return v
        lo, hi = DT_LAW_RANGE
        rounds = sorted(
            m * 10.0**e
            for e in range(-6, 1)
            for m in _ROUND_MANTISSAS
            if lo <= m * 10.0**e <= hi
            and all(_periods(t, m * 10.0**e) is not None for t in named.values())
        )
        below = [c for c in rounds if c < v]
        above = [c for c in rounds if c > v]
        offer = [f"{c:g} s" for c in (below[-1:] + above[:1])]
        name, t = next(iter(bad.items()))
        raise ParameterError(
            f"dt_law = {v:g} s does not divide this scenario's {name} = {t:g} s "
            f"({t / v:.6g} periods); every run must last a whole number of law periods: "
            + (f"choose dt_law = {' or '.join(offer)}." if offer else "choose another dt_law.")
        )

    return check


def payload_kg(value: object) -> float:
    """A payload in kg: a finite number >= 0, as a float (ParameterError otherwise; the
    scenario checks the lift)."""
    v = _real("payload", value, "a payload in kg, a finite number >= 0")
    if v < 0.0:
        raise ParameterError(f"payload must be >= 0 kg, got {v:g} kg.")
    return v


def course_file(value: object) -> str:
    """A course file name (str or path, not empty, no NUL byte), as a str."""
    if not isinstance(value, (str, os.PathLike)) or isinstance(value, bytes):
        raise InvalidOptionError(
            f"course must be the path of a course TOML file (str or pathlib.Path), got "
            f"{_short(value)}."
        )
    text = os.fspath(value)
    if not isinstance(text, str) or not text or "\x00" in text:
        raise InvalidOptionError(
            f"course must name a course TOML file (a non-empty path without NUL bytes), got "
            f"{_short(value)}."
        )
    return text


_STANDARD_CHECKS: dict[str, Callable[[Any], Any]] = {
    "dt_law": law_period,
    "payload": payload_kg,
    "course": course_file,
}


def check_seed(seed: object) -> int:
    """A seed: an integer in 0..:data:`SEED_MAX` (bools, floats, None refused)."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise InvalidOptionError(
            f"seed must be an integer in 0..2**63 - 1, got {_short(seed)}; runs are "
            "reproducible only with an explicit integer seed."
        )
    v = int(seed)
    if not 0 <= v <= SEED_MAX:
        raise InvalidOptionError(f"seed must be in 0..2**63 - 1 ({SEED_MAX}), got {v}.")
    return v


def writable_dir(out: Path, option: str = "out") -> None:
    """InvalidOptionError unless ``out`` is a directory we can write in, or can be created.

    Probes by creating the missing directories and a file, then removing them again, so
    that a scenario refuses an ``out`` it could not write before it runs, not after.
    """
    if out.exists() and not out.is_dir():
        raise InvalidOptionError(f"{option} {out} exists and is not a directory.")
    created: list[Path] = []
    try:
        missing = [p for p in [out, *out.parents] if not p.exists()]
        for p in reversed(missing):
            p.mkdir()
            created.append(p)
        probe = out / ".rotorlab-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise InvalidOptionError(
            f"cannot write in {option} {out}: {exc.strerror or exc}; choose a directory you "
            "can write in."
        ) from None
    finally:
        for p in reversed(created):
            try:
                p.rmdir()
            except OSError:
                pass


def check_run(
    *, seed: object = 0, out: object = None, plots: object = True, progress: object = None
) -> tuple[int, Path | None, bool, Callable[[str], None] | None]:
    """Validate ``run``'s own arguments; returns ``(seed, out, plots, progress)`` normalized.

    ``seed`` by :func:`check_seed`; ``out`` None or a directory path (str or
    pathlib.Path, not empty, no NUL byte) that :func:`writable_dir` can write in;
    ``plots`` a bool;
    ``progress`` None or a callable. InvalidOptionError otherwise.
    """
    s = check_seed(seed)
    path: Path | None = None
    if out is not None:
        if not isinstance(out, (str, os.PathLike)) or isinstance(out, bytes):
            raise InvalidOptionError(
                f"out must be a directory path (str or pathlib.Path) or None, got {_short(out)}."
            )
        text = os.fspath(out)
        if not isinstance(text, str) or not text or "\x00" in text:
            raise InvalidOptionError(
                f"out must name a directory (a non-empty path without NUL bytes), got "
                f"{_short(out)}."
            )
        path = Path(text)
        writable_dir(path)
    if not isinstance(plots, (bool, np.bool_)):
        raise InvalidOptionError(f"plots must be True or False, got {_short(plots)}.")
    if progress is not None and not callable(progress):
        raise InvalidOptionError(
            f"progress must be None or a callable taking one str, got {_short(progress)}."
        )
    return s, path, bool(plots), progress  # type: ignore[return-value]


@runtime_checkable
class Scenario(Protocol):
    """The scenario protocol (module docstring)."""

    name: str
    description: str

    @property
    def options(self) -> tuple[ScenarioOption, ...]: ...

    def run(
        self,
        *,
        seed: int = 0,
        out: Path | None = None,
        plots: bool = True,
        progress: Callable[[str], None] | None = None,
        **options: Any,
    ) -> dict[str, Any]: ...


@dataclass(frozen=True, eq=False)
class CampaignPlan:
    """What ``rotorlab montecarlo`` runs for a scenario (its ``campaign(**options)``).

    Attributes
    ----------
    scenario_fn : callable ``() -> rotorlab.campaign.Scenario``
        Builds the closed loop on a worker; picklable (a module-level function or a
        ``functools.partial`` of one).
    distribution : callable ``(rng, k) -> rotorlab.campaign.RunSpec``
        What run k draws (parameters, disturbances; the sensor noise comes from the run's
        own generator); picklable.
    campaign_id : str
        Name of the study in the result store (the options it depends on are in it).
    varies : str
        One line saying what is drawn per run (printed by the CLI).
    success : str, optional
        The 0/1 metric that says a run did the scenario's task (e.g. "finished" for a
        course, "captured" for a swing-up), reported as a success rate; None: the
        convention of :meth:`rotorlab.campaign.Campaign.summary`.
    """

    scenario_fn: Callable[[], Any]
    distribution: Callable[..., Any]
    campaign_id: str
    varies: str
    success: str | None = None


@dataclass(frozen=True, eq=False)
class FlightLaw:
    """The law a scenario flies, to generate as C (its ``flight_law(seed=..., **options)``).

    Attributes
    ----------
    law : Controller
        The runtime law (the Python object is the reference of the C).
    name : str
        Prefix of the generated files and functions.
    y, r : ndarray
        The law's inputs recorded over one run of the scenario, shape (T, ny), (T, nr).
    report : dict
        The metrics of that run (the numbers the scenario's report shows).
    fly : callable ``(law) -> dict``
        Flies the same run (same seed and settings) with another implementation of the
        law, e.g. the compiled C through :class:`rotorlab.codegen.CompiledLaw`, and returns
        its metrics: a software-in-the-loop run to compare with ``report``.
    """

    law: Any
    name: str
    y: Any
    r: Any
    report: dict[str, Any]
    fly: Callable[[Any], dict[str, Any]]


_REGISTRY: dict[str, Scenario] = {}


def report_text(scenario: Scenario, report: Mapping[str, Any]) -> str:
    """The scenario's own ``text(report)`` if it has one, else the generic text report."""
    text = getattr(scenario, "text", None)
    if text is not None:
        return str(text(report))
    from rotorlab.report import format_report

    return format_report(report)


def register(scenario: Scenario) -> Scenario:
    """Add ``scenario`` under its name (a second one with the same name is an error)."""
    for attr in ("name", "description", "options", "run"):
        if not hasattr(scenario, attr):
            raise TypeError(f"a scenario needs {attr!r}; {type(scenario).__name__} has none.")
    name = scenario.name
    if name in _REGISTRY and _REGISTRY[name] is not scenario:
        raise InvalidOptionError(f"a scenario named {name!r} is already registered.")
    _REGISTRY[name] = scenario
    return scenario


def scenario_names() -> list[str]:
    """The registered names, sorted."""
    return sorted(_REGISTRY)


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``; InvalidOptionError listing the known ones otherwise."""
    try:
        return _REGISTRY[name]
    except KeyError:
        known = ", ".join(scenario_names()) or "none"
        raise InvalidOptionError(f"unknown scenario {name!r}; known scenarios: {known}.") from None


def check_options(scenario: Scenario, options: Mapping[str, Any]) -> dict[str, Any]:
    """Fill defaults and validate ``options`` against ``scenario.options``.

    Raises InvalidOptionError for an unknown option or a value outside its choices, and
    the error of the option's check (module docstring) for a value it refuses; returns the
    options with the defaults filled in and the checked values normalized.
    """
    spec = {o.name: o for o in scenario.options}
    unknown = sorted(set(options) - set(spec))
    if unknown:
        raise InvalidOptionError(
            f"scenario {scenario.name!r} has no option(s) {unknown}; its options are "
            f"{sorted(spec)}."
        )
    full = {name: o.default for name, o in spec.items()}
    full.update(options)
    for name, value in full.items():
        choices = spec[name].choices
        if choices is not None and not _in_choices(value, choices):
            raise InvalidOptionError(
                f"{scenario.name}: {name} must be one of {', '.join(map(str, choices))}, "
                f"got {_short(value)}."
            )
        check = spec[name].check or _STANDARD_CHECKS.get(name)
        if check is not None and value is not None:
            try:
                full[name] = check(value)
            except RotorlabError as exc:
                raise type(exc)(f"{scenario.name}: {exc}") from None
    return full


def _in_choices(value: object, choices: tuple[Any, ...]) -> bool:
    """``value`` is one of ``choices``: same kind (an instance of the choice's type) and
    equal, so that an array, a number or a NumPy string never compares ambiguously."""
    for c in choices:
        if value is c:
            return True
        # the choice's own equality (str.__eq__ for a str choice): a plain bool or
        # NotImplemented, never an array
        if isinstance(value, type(c)) and type(c).__eq__(c, value) is True:
            return True
    return False


def campaign_plan(scenario: Scenario, **options: Any) -> CampaignPlan:
    """The scenario's :class:`CampaignPlan` for ``options``; CapabilityError if it has none."""
    fn = getattr(scenario, "campaign", None)
    if fn is None:
        raise CapabilityError(f"scenario {scenario.name!r} defines no Monte Carlo campaign.")
    return fn(**options)  # type: ignore[no-any-return]


def flight_law(scenario: Scenario, *, seed: int = 0, **options: Any) -> FlightLaw:
    """The scenario's :class:`FlightLaw`; CapabilityError (with the reason) if it has none."""
    fn = getattr(scenario, "flight_law", None)
    if fn is None:
        raise CapabilityError(
            f"scenario {scenario.name!r} has no law to generate as C (no flight_law)."
        )
    return fn(seed=seed, **options)  # type: ignore[no-any-return]
