"""Issue 12: scenario files are wiring only; every scenario has a campaign and says whether
its law can be generated as C; the reports are those of the code before the library parts
moved out of the scenario files."""

from __future__ import annotations

import ast
import json
import math
from pathlib import Path

import numpy as np
import pytest

from rotorlab.campaign import ParameterSpread, run_chunk
from rotorlab.errors import CapabilityError, ParameterError
from rotorlab.scenarios import campaign_plan, flight_law, get_scenario, scenario_names

SRC = Path(__file__).parents[1] / "src" / "rotorlab"
BASELINE = Path(__file__).parent / "data" / "scenario_reports_before_issue_12.json"


def test_no_law_or_estimator_is_defined_in_a_scenario_file():
    for f in sorted((SRC / "scenarios").glob("*.py")):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ClassDef):
                methods = {b.name for b in node.body if isinstance(b, ast.FunctionDef)}
                assert not ({"step", "init"} & methods), f"{f.name}: {node.name} is a law"


def test_no_module_outside_codegen_reads_a_private_attribute_of_another_object():
    """``x._name`` only on self/cls (and NamedTuple's public ``_replace``/``_fields``)."""
    public = {"_replace", "_fields", "_asdict", "_make"}
    found = []
    for f in sorted(SRC.rglob("*.py")):
        if "codegen" in f.parts:
            continue
        for n in ast.walk(ast.parse(f.read_text())):
            if (
                isinstance(n, ast.Attribute)
                and n.attr.startswith("_")
                and not n.attr.startswith("__")
                and n.attr not in public
                and not (isinstance(n.value, ast.Name) and n.value.id in ("self", "cls"))
            ):
                found.append(f"{f.relative_to(SRC)}:{n.lineno} {ast.unparse(n)}")
    assert found == []


#: Scenarios without a Monte Carlo campaign (each refuses with its reason, tested below;
#: eagle-hover's and eagle-mission's in tests/test_eagle_hover.py and
#: tests/test_eagle_mission.py: their loops run in NumPy only; the studies quad-steps,
#: pendulum-delay, pendulum-spectrum, heli-observer-poles: their refusals are tested in
#: their own test files).
NO_CAMPAIGN = {
    "pendulum-ident",
    "eagle-hover",
    "eagle-mission",
    "quad-steps",
    "pendulum-delay",
    "pendulum-spectrum",
    "heli-observer-poles",
}


def test_pendulum_ident_says_why_it_has_no_campaign():
    with pytest.raises(CapabilityError, match=r"bench/ident\.py"):
        campaign_plan(get_scenario("pendulum-ident"))


@pytest.mark.parametrize("name", [n for n in scenario_names() if n not in NO_CAMPAIGN])
def test_every_scenario_has_a_campaign_whose_runs_complete(name):
    """Two runs of each scenario's campaign, without Dask (run_chunk is the Dask task)."""
    plan = campaign_plan(get_scenario(name))
    assert plan.campaign_id.startswith(name) and plan.varies
    rows = run_chunk(plan.scenario_fn, plan.distribution, 2, 7, [0, 1])
    assert [r.run for r in rows] == [0, 1]
    for r in rows:
        if name == "heli-observer-2" and r.status == "diverged":
            # the LQR fed by 001's observer from (e, lam) alone, started 001's initial
            # offset away, tips past the 80 deg pitch limit: on the nominal plant too (the
            # scenario's own report: diverged at t = 1.78 s); a campaign records the outcome
            assert "exceeded its upper bound" in r.reason or "lower bound" in r.reason
            continue
        assert r.status == "completed", (name, r.status, r.reason)
        assert r.metrics and all(v is not None and math.isfinite(v) for v in r.metrics.values())
    if rows[1].status != "completed" or name.startswith("robust-"):
        # the robust scenarios fly 8 s per run, in the NumPy loop here (fast=None does not
        # compile a loop for two short runs on a cold cache): run 1 again would cost a
        # third of their time; their draws are ParameterSpread's
        # and SeaStateDraw's, reproducible from (seed, k) as every other scenario's here
        return
    # distinct draws per run (parameters or payload), reproducible from (seed, k)
    again = run_chunk(plan.scenario_fn, plan.distribution, 2, 7, [1])
    # alone or in a batch of two: the vectorized products round differently (1 ulp)
    assert again[0].metrics == pytest.approx(rows[1].metrics, rel=1e-12)
    assert rows[0].metrics != rows[1].metrics


def test_swingup_says_why_it_has_no_c():
    with pytest.raises(CapabilityError, match="no C emitter for the swing-up law"):
        flight_law(get_scenario("pendulum-swingup"))


def test_planned_lqr_says_why_it_has_no_c():
    with pytest.raises(CapabilityError, match="Riccati step on board"):
        flight_law(get_scenario("quad-course"), controller="lqr", reference="planned")


def test_parameter_spread_draws_within_the_band_and_refuses_non_bodies():
    from rotorlab.models import WheelPendulum

    m = WheelPendulum()
    d = ParameterSpread.of_model(m, ["L2", "c1"], 5.0, x0=[0, 0, 0, 0])
    rng = np.random.default_rng(0)
    for k in range(200):
        spec = d(rng, k)
        for n in ("L2", "c1"):
            nom = getattr(m.params, n)
            assert abs(spec.params[n] / nom - 1.0) <= 0.05 + 1e-15
    with pytest.raises(ParameterError, match="percentage"):
        ParameterSpread.of_model(m, ["L2"], 100.0, x0=[0, 0, 0, 0])
    with pytest.raises(Exception, match="no parameter"):
        ParameterSpread.of_model(m, ["nope"], 5.0, x0=[0, 0, 0, 0])


def _numbers(obj, path=""):
    """Flatten a report to {path: value}, without timings, latencies and file names."""
    out = {}
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k in ("files", "figures", "run_seconds", "table") or "latency" in k:
                continue
            out.update(_numbers(v, f"{path}/{k}"))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out.update(_numbers(v, f"{path}[{i}]"))
    else:
        out[path] = obj
    return out


#: Report numbers that come from an optimizer's tolerance (quad-course's reference).
_OPTIMIZED = {
    "/reference_time_s",
    "/reference_lower_bound_s",
    "/reference_gap_percent",
    "/time_ratio",
}


@pytest.mark.slow
@pytest.mark.parametrize(
    "name",
    [
        "heli-pd",
        "heli-lqr",
        "heli-lqi",
        "heli-observer",
        "heli-observer-2",
        "pendulum-lqr",
        "pendulum-mpc",
        "pendulum-compare",
        "pendulum-swingup",
        "quad-course",
    ],
)
def test_reports_equal_those_before_the_parts_moved_to_the_library(name):
    """Reports recorded by the code of 3df8bb6 (scenario-defined HeliLaw, PendulumLaw,
    NonlinearPredictionKalman, ...) against today's library parts. Equal to 1e-9 relative:
    the heli and pendulum compositions are the same arithmetic (bit-equal in practice);
    the course's filter now integrates with rotorlab.sim's RK4, whose sum
    k1 + 2 (k2 + k3) + k4 rounds differently from the old k1 + 2 k2 + 2 k3 + k4
    (measured: 4e-15 relative on the maximum tilt).

    quad-course was re-recorded at issue 21, whose flight changed on purpose: the planned
    path stays inside the flight volume and ends with a velocity the vehicle can brake
    inside it, so the sixth segment takes 0.02 s longer (total 6.26 -> 6.28 s), and the
    report gained ``loss`` (null: not lost). At issue 18 its denominator changed on
    purpose (planning.time_optimal: the spheres, the drag, a refined grid): reference
    4.2183 -> 4.2446 s, ratio 1.4888 -> 1.4795, and the report gained the reference's
    lower bound and gap; those numbers come from an optimizer's tolerance (1e-9 on the
    time), so they are compared to 1e-6."""
    before = json.loads(BASELINE.read_text())[name]
    after = _numbers(get_scenario(name).run(seed=0, plots=False))
    # issue 19: a number that does not exist was NaN, it is now null with a "<key>_reason"
    after = {
        k: v
        for k, v in after.items()
        if not (k.endswith("_reason") and after.get(k.removesuffix("_reason"), 0) is None)
    }
    assert set(after) == set(before)
    for k, v in before.items():
        if isinstance(v, float) and math.isnan(v):
            assert after[k] is None, k
        elif isinstance(v, float) and k in _OPTIMIZED:
            # the gap (%) is a difference of two such times: 1e-4 % is 4e-6 s of 4.24 s
            assert after[k] == pytest.approx(v, rel=1e-6, abs=1e-4 if "gap" in k else 0.0), k
        elif isinstance(v, float):
            assert after[k] == pytest.approx(v, rel=1e-9, abs=1e-12, nan_ok=True), k
        else:
            assert after[k] == v, k
