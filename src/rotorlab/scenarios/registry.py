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
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from rotorlab.errors import CapabilityError, InvalidOptionError

__all__ = [
    "CampaignPlan",
    "FlightLaw",
    "Scenario",
    "ScenarioOption",
    "campaign_plan",
    "check_options",
    "flight_law",
    "get_scenario",
    "register",
    "report_text",
    "scenario_names",
]


@dataclass(frozen=True)
class ScenarioOption:
    """One option of a scenario: name, default, one-line help, allowed values (or None)."""

    name: str
    default: Any
    help: str
    choices: tuple[Any, ...] | None = None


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

    Raises InvalidOptionError for an unknown option or a value outside its choices.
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
        if choices is not None and value not in choices:
            raise InvalidOptionError(
                f"{scenario.name}: {name} must be one of {', '.join(map(str, choices))}, "
                f"got {value!r}."
            )
    return full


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
