"""Scenarios: the documents' experiments as named, runnable objects (data in TOML).

``get_scenario("quad-course").run(...)`` returns a report dict; ``rotorlab run NAME`` is
the command-line face of the same call. Scenario modules register themselves on import.
"""

from rotorlab.scenarios import eagle as _eagle  # noqa: F401  (registers)
from rotorlab.scenarios import eagle_hover as _eagle_hover  # noqa: F401  (registers)
from rotorlab.scenarios import eagle_mission as _eagle_mission  # noqa: F401  (registers)
from rotorlab.scenarios import heli as _heli  # noqa: F401  (registers)
from rotorlab.scenarios import heli_observer_poles as _heli_observer_poles  # noqa: F401  (registers)
from rotorlab.scenarios import pendulum as _pendulum  # noqa: F401  (registers)
from rotorlab.scenarios import pendulum_delay as _pendulum_delay  # noqa: F401  (registers)
from rotorlab.scenarios import pendulum_ident as _pendulum_ident  # noqa: F401  (registers)
from rotorlab.scenarios import pendulum_spectrum as _pendulum_spectrum  # noqa: F401  (registers)
from rotorlab.scenarios import quad_course as _quad_course  # noqa: F401  (registers)
from rotorlab.scenarios import quad_steps as _quad_steps  # noqa: F401  (registers)
from rotorlab.scenarios import robust as _robust  # noqa: F401  (registers)
from rotorlab.scenarios import swingup as _swingup  # noqa: F401  (registers)
from rotorlab.scenarios.registry import (
    CampaignPlan,
    FlightLaw,
    Scenario,
    ScenarioOption,
    campaign_plan,
    check_options,
    flight_law,
    get_scenario,
    register,
    report_text,
    scenario_names,
)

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
