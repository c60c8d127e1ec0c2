"""Test configuration: hypothesis runs deterministically unless asked to explore."""

import os

import pytest
from hypothesis import settings

# Every run of the suite (make test, .ci/run, a plain pytest) derives hypothesis's examples
# from the test itself, so a green main stays green on a re-run whatever the CI runner's
# environment. ROTORLAB_HYPOTHESIS=explore draws new random examples each run (to hunt for
# new failures locally; a failure prints the blob that reproduces it).
settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("explore", derandomize=False, print_blob=True)
settings.load_profile("explore" if os.environ.get("ROTORLAB_HYPOTHESIS") == "explore" else "ci")


@pytest.fixture(autouse=True)
def _compile_every_loop(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> None:
    """In the compiled-loop matrices (marker ``compiled``), ``fast=None`` compiles every
    loop that has kernels, however short the run (rotorlab.sim.compiled.COMPILE_WORTH_S)."""
    if request.node.get_closest_marker("compiled") is not None:
        monkeypatch.setattr("rotorlab.sim.compiled.COMPILE_WORTH_S", 0.0)
        return
    # Outside them no scenario compiles a new loop on purpose: the robust scenarios'
    # scenario_fast (True: compile on first use, 13-58 s each on a cold cache) falls back
    # to simulate's automatic choice (compiled once built, else NumPy). Their compiled ==
    # NumPy checks are in tests/test_cascade_wind_kernels.py's compiled cases.
    monkeypatch.setattr("rotorlab.scenarios.robust.scenario_fast", _automatic)


def _automatic(*args: object, **kwargs: object) -> None:
    return None
