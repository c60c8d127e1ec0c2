"""Issue 21: a campaign whose runs each fly a scenario of their own (RunSpec.scenario,
ScenarioSeeds, run_chunk's grouping), and quad-course's generated courses
(--course-seed, montecarlo --random-courses)."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import pytest
from typer.testing import CliRunner

from rotorlab.campaign import (
    ParameterSpread,
    RunSpec,
    Scenario,
    ScenarioSeeds,
    run_chunk,
    run_generator,
    simulate_run,
)
from rotorlab.cli import app
from rotorlab.errors import InvalidOptionError, ParameterError
from rotorlab.laws import StateFeedback
from rotorlab.models import Model, Params
from rotorlab.planning import varied_course

DT = 0.05


class _NoParams(Params):
    pass


class Integrator1(Model):
    """x' = u (a one-state Model)."""

    states: ClassVar[tuple[str, ...]] = ("x",)
    inputs: ClassVar[tuple[str, ...]] = ("u",)
    outputs: ClassVar[tuple[str, ...]] = ("x",)
    params_type: ClassVar[type[Params]] = _NoParams

    def f(self, x: Any, u: Any, d: Any = None, p: Any = None) -> np.ndarray:
        return np.asarray(u, dtype=float) + 0.0 * x

    def h(self, x: Any, u: Any, p: Any = None) -> np.ndarray:
        return np.asarray(x, dtype=float)


def decay_scenario(gain: float = 1.0) -> Scenario:
    """x' = u, u = -gain x: the final state tells which gain a run flew."""
    return Scenario(
        model=Integrator1(),
        law=StateFeedback([[gain]]),
        t_final=1.0,
        dt_law=DT,
        metrics=_x_end,
    )


def _x_end(result: Any) -> dict[str, float]:
    return {"x_end": float(np.asarray(result.x)[-1, 0])}


def _gain_of(seed: int) -> float:
    return 0.5 + (seed % 7) / 2.0


def gain_scenario(course_seed: int = 0) -> Scenario:
    return decay_scenario(_gain_of(course_seed))


def x0_of(seed: int) -> list[float]:
    return [1.0 + seed % 3]


def test_runspec_scenario_is_checked_and_recorded():
    spec = RunSpec(x0=[0.0], scenario={"course_seed": np.int64(5), "kind": "a"})
    assert spec.scenario == {"course_seed": 5, "kind": "a"}
    assert type(spec.scenario["course_seed"]) is int
    assert spec.record()["scenario"] == {"course_seed": 5, "kind": "a"}
    assert spec.scenario_key() == (("course_seed", 5), ("kind", "a"))
    for bad in ({"not a name": 1}, {"x": [1, 2]}, {"x": float("nan")}, [("x", 1)]):
        with pytest.raises(InvalidOptionError):
            RunSpec(x0=[0.0], scenario=bad)


def test_scenario_seeds_keep_the_base_draw_and_add_a_seed():
    base = ParameterSpread({}, 0.0, x0=[1.0], d_const_range={"u_dist": (0.0, 2.0)})
    dist = ScenarioSeeds(base, "course_seed", x0_of=x0_of)
    for k in range(5):
        plain, seeded = base(run_generator(3, k), k), dist(run_generator(3, k), k)
        assert seeded.d_const == plain.d_const  # the same payload-like draw first
        s = seeded.scenario["course_seed"]
        assert isinstance(s, int) and 0 <= s < 2**52
        assert seeded.info["course_seed"] == s  # exact as a float
        np.testing.assert_array_equal(seeded.x0, x0_of(s))
    with pytest.raises(ParameterError):
        ScenarioSeeds(base, "not a name")
    with pytest.raises(ParameterError):
        ScenarioSeeds("base", "course_seed")


def test_run_chunk_flies_each_run_on_its_own_scenario():
    dist = ScenarioSeeds(ParameterSpread({}, 0.0, x0=[1.0]), "course_seed", x0_of=x0_of)
    runs = [4, 0, 3, 1]
    rows = run_chunk(gain_scenario, dist, 6, 11, runs)
    assert [r.run for r in rows] == runs  # the order asked for
    for row in rows:
        seed = row.params["scenario"]["course_seed"]
        sc = gain_scenario(seed)  # the seed rebuilds the run's closed loop alone
        alone = simulate_run(
            sc.model,
            sc.law,
            k=row.run,
            sample=dist,
            root_seed=11,
            t_final=sc.t_final,
            dt_law=sc.dt_law,
        )
        assert row.metrics["x_end"] == pytest.approx(float(np.asarray(alone.x)[-1, 0]), rel=1e-12)
        # the run flew its own gain from its own start: x(1 s) = x0 exp(-gain) to RK4's
        # accuracy (the law holds u over each 0.05 s period: a zero-order hold)
        g = _gain_of(seed)
        assert row.metrics["x_end"] == pytest.approx(x0_of(seed)[0] * (1 - g * DT) ** 20, rel=1e-9)
        assert row.wall_time > 0


# ------------------------------------------------------------------ quad-course
def test_course_seed_flies_the_generated_course_in_the_course_volume():
    from rotorlab.scenarios.quad_course import config_for, course_start_state, generated_course

    config = config_for(None, 17)
    ref = varied_course(np.random.default_rng(17))
    np.testing.assert_array_equal(config.course.checkpoints, ref.checkpoints)
    np.testing.assert_array_equal(config.course.start, ref.start)
    assert config.course.time_limit == config_for(None).course.time_limit
    assert "generated course 17" in config.course.name
    np.testing.assert_allclose(course_start_state(None, 17)[:3], ref.start)
    base = config_for(None).course
    for bad in (-1, 2**52, 1.5, True, "3"):
        with pytest.raises(InvalidOptionError, match="course_seed"):
            generated_course(base, bad)


def test_random_courses_options_are_checked_before_any_work(tmp_path):
    from rotorlab.scenarios import get_scenario

    sc = get_scenario("quad-course")
    with pytest.raises(InvalidOptionError, match="montecarlo"):
        sc.run(random_courses=True)
    with pytest.raises(InvalidOptionError, match="give one of them"):
        sc.campaign(random_courses=True, course_seed=3)
    runner = CliRunner()
    for verb in ("run", "codegen"):
        res = runner.invoke(app, [verb, "quad-course", "--random-courses", "--out", str(tmp_path)])
        assert res.exit_code == 2 and "montecarlo" in res.output, res.output
    res = runner.invoke(app, ["run", "heli-lqr", "--course-seed", "3"])
    assert res.exit_code == 2 and "no option(s) --course-seed" in res.output
    plan = sc.campaign(random_courses=True, payload=0.05)
    assert plan.campaign_id.endswith("-random-courses") and plan.success == "finished"
    spec = plan.distribution(run_generator(0, 2), 2)
    seed = spec.scenario["course_seed"]
    start = varied_course(np.random.default_rng(seed)).start
    np.testing.assert_allclose(spec.x0[:3], start)
    assert 0.0 <= spec.d_const["m_payload"] <= 0.05


@pytest.mark.slow
def test_a_random_courses_run_records_its_course_and_time_ratio():
    from rotorlab.scenarios import get_scenario

    plan = get_scenario("quad-course").campaign(random_courses=True)
    (row,) = run_chunk(plan.scenario_fn, plan.distribution, 10, 0, [3])
    seed = row.params["scenario"]["course_seed"]
    assert row.params["course_seed"] == seed
    # run 3 of root seed 0 (a 0.036 kg payload) finishes its course: 8.02 s, 1.80x
    assert row.status == "completed", row.reason
    m = row.metrics
    assert m["finished"] == 1.0 and m["checkpoints_reached"] == 7.0
    # over the unloaded time-optimal reference of that course: no flight beats it
    assert 1.0 < m["time_ratio"] < 3.0
    assert m["time_ratio"] == pytest.approx(m["total_time_s"] / _unloaded_optimum(seed))


def _unloaded_optimum(seed: int) -> float:
    from rotorlab.models import Quadrotor6DOF
    from rotorlab.scenarios.quad_course import config_for, optimum_reference

    config = config_for(None, seed)
    model = Quadrotor6DOF.preset(config.preset)
    return float(optimum_reference(config, model, mass=model.params.m).total_time)
