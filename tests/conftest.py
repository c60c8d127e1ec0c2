"""Test configuration: hypothesis runs deterministically in CI (CI=true)."""

import os

import pytest
from hypothesis import settings

# Locally hypothesis explores new random examples each run; in CI the examples are
# derived from the test itself, so a green main stays green on a re-run.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture(autouse=True)
def _compile_every_loop(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> None:
    """In the compiled-loop matrices (marker ``compiled``), ``fast=None`` compiles every
    loop that has kernels, however short the run (rotorlab.sim.compiled.COMPILE_WORTH_S)."""
    if request.node.get_closest_marker("compiled") is not None:
        monkeypatch.setattr("rotorlab.sim.compiled.COMPILE_WORTH_S", 0.0)
