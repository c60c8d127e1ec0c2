"""Issue 19: every run stops when its scenario is done; figures of runs that did not complete.

- :class:`~rotorlab.planning.checkpoints.CourseFinished`, the "course finished" stop
  condition, follows each run of a batch on its own, with its progress as explicit state
  (pure ``advance``; a fresh state per bind), and agrees with the single-run closure it
  replaced (kept in this file as the oracle).
- The quad-course campaign stops each run 1 s after its last checkpoint (outcome
  "completed") and its metrics equal those of the same runs flown to the time limit.
- The pendulum figures are drawn for diverged and stopped runs, the outcome in the title.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rotorlab.errors import InvalidOptionError
from rotorlab.planning import Course
from rotorlab.planning.checkpoints import CourseFinished
from rotorlab.sim import StateBounds, simulate

CPS = np.array([[1.0, 0.0, 1.0], [2.0, 0.0, 1.0], [2.0, 1.0, 1.0]])
COURSE = Course(CPS, start=[0.0, 0.0, 1.0], time_limit=10.0, radii=0.1)


def _state(p: np.ndarray) -> np.ndarray:
    """12-state vectors at positions ``p`` (..., 3), at rest."""
    p = np.asarray(p, dtype=float)
    return np.concatenate([p, np.zeros((*p.shape[:-1], 9))], axis=-1)


# ------------------------------------------------------------------ CourseFinished
def test_course_finished_follows_each_run_of_a_batch() -> None:
    cond = CourseFinished(COURSE, settle=0.5)
    bound = cond.bind(None)
    u = np.zeros((3, 4))
    start = np.array([0.0, 0.0, 1.0])
    # run 0 flies the course in order; run 1 touches checkpoint 3 first (out of order,
    # it does not count), then the course; run 2 stays at the start
    paths = [
        [start, CPS[0], CPS[1], CPS[2], CPS[2], CPS[2]],
        [CPS[2], CPS[0], CPS[1], start, CPS[2], CPS[2]],
        [start] * 6,
    ]
    masks = []
    for k in range(6):
        x = _state(np.stack([paths[j][k] for j in range(3)]))
        masks.append(bound.check(0.25 * k, x, u))
    masks = np.array(masks)
    # run 0 reached the last checkpoint at t = 0.75, run 1 at t = 1.0; settle 0.5 s
    np.testing.assert_array_equal(masks[:, 0], [0, 0, 0, 0, 0, 1])
    np.testing.assert_array_equal(masks[:, 1], [0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(masks[:, 2], [0] * 6)
    assert bound.progress is not None
    np.testing.assert_array_equal(bound.progress.target, [3, 3, 0])
    np.testing.assert_allclose(bound.progress.done_at, [0.75, 1.0, np.nan])
    assert bound.reason(1.25, x, u, 0) == "course finished at t = 1.25 s"


def test_course_finished_passes_several_checkpoints_in_one_sample() -> None:
    wide = Course(CPS, start=[0.0, 0.0, 1.0], time_limit=10.0, radii=5.0)
    cond = CourseFinished(wide, settle=0.0)
    s = cond.advance(cond.init(), 0.1, _state(CPS[0]))
    assert int(s.target) == 3 and float(s.done_at) == 0.1
    assert bool(cond.finished(s, 0.1))


def test_course_finished_advance_is_pure_and_bind_starts_fresh() -> None:
    cond = CourseFinished(COURSE, settle=0.0)
    s0 = cond.init((2,))
    s1 = cond.advance(s0, 0.0, _state(np.stack([CPS[0], CPS[0]])))
    np.testing.assert_array_equal(s0.target, [0, 0])  # unchanged
    np.testing.assert_array_equal(s1.target, [1, 1])
    a, b = cond.bind(None), cond.bind(None)
    a.check(1.0, _state(CPS[0][None]), np.zeros((1, 4)))
    assert b.progress is None  # separate binds share nothing
    # a bound condition reused for a new run (time goes back) starts from checkpoint 0
    a.check(0.0, _state(CPS[1][None]), np.zeros((1, 4)))
    assert a.progress is not None and int(a.progress.target[0]) == 0


def _old_closure(course: Course, settle: float):  # type: ignore[no-untyped-def]
    """The single-run closure ``course_finished`` was before issue 19 (the oracle)."""
    cps, radii = np.asarray(course.checkpoints), np.asarray(course.radii)
    target, done_at = [0], []

    def fn(t, x, u):  # type: ignore[no-untyped-def]
        i = target[0]
        while i < cps.shape[0] and np.linalg.norm(x[:3] - cps[i]) <= radii[i]:
            i += 1
        target[0] = i
        if i >= cps.shape[0] and not done_at:
            done_at.append(t)
        return bool(done_at) and t >= done_at[0] + settle - 1e-9

    return fn


def test_course_finished_equals_the_single_run_closure() -> None:
    rng = np.random.default_rng(3)
    wide = Course(CPS, start=[0.0, 0.0, 1.0], time_limit=10.0, radii=0.4)
    # random walks near the course: some runs finish, some do not
    steps = rng.normal(scale=0.15, size=(60, 8, 3))
    drift = np.linspace(0, 1, 60)[:, None, None] * (CPS[-1] - np.array([0.0, 0.0, 1.0]))
    pos = np.array([0.0, 0.0, 1.0]) + drift + np.cumsum(steps, axis=0) * 0.3
    pos[:20, :4] = np.linspace(CPS[0], CPS[1], 20)[:, None, :]
    pos[20:40, :4] = np.linspace(CPS[1], CPS[2], 20)[:, None, :]
    bound = CourseFinished(wide, settle=0.3).bind(None)
    closures = [_old_closure(wide, 0.3) for _ in range(8)]
    for k in range(60):
        t = 0.05 * k
        x = _state(pos[k])
        got = bound.check(t, x, np.zeros((8, 4)))
        want = [closures[j](t, x[j], np.zeros(4)) for j in range(8)]
        np.testing.assert_array_equal(got, want)
    assert got[:4].all()  # the runs that flew the course did finish


def test_course_finished_validates() -> None:
    with pytest.raises(InvalidOptionError, match="settle"):
        CourseFinished(COURSE, settle=-1.0)
    with pytest.raises(InvalidOptionError, match="status"):
        CourseFinished(COURSE, status="diverged")
    with pytest.raises(TypeError, match="bind"):
        CourseFinished(COURSE).check(0.0, _state(CPS[0]), np.zeros(4))


# ------------------------------------------------------------------ quad-course campaign
@pytest.fixture(scope="module")
def course_scenario():  # type: ignore[no-untyped-def]
    from rotorlab.scenarios.quad_course import campaign_scenario

    return campaign_scenario("lqi", "planned")


def _chunk(sc, runs):  # type: ignore[no-untyped-def]
    from rotorlab.campaign.campaign import run_chunk
    from rotorlab.scenarios import get_scenario

    plan = get_scenario("quad-course").campaign(controller="lqi", reference="planned")
    return run_chunk(lambda: sc, plan.distribution, 4, 0, runs)


def test_campaign_runs_stop_at_the_finish_with_the_same_metrics(course_scenario) -> None:  # type: ignore[no-untyped-def]
    sc = course_scenario
    assert any(isinstance(c, CourseFinished) for c in sc.stop)
    early = _chunk(sc, [0, 1])
    full = _chunk(dataclasses.replace(sc, stop=()), [0, 1])
    for e, f in zip(early, full, strict=True):
        assert e.status == f.status == "completed"
        assert e.reason.startswith("course finished at t = ")
        assert f.t_end == pytest.approx(sc.t_final)
        # 1 s after the last checkpoint, long before the course's time limit
        assert e.t_end == pytest.approx(e.metrics["total_time_s"] + 1.0, abs=1e-9)
        assert e.t_end < 0.5 * sc.t_final
        assert e.metrics == f.metrics  # same samples up to the finish: bit-identical
        assert e.metrics["finished"] == 1.0


# ------------------------------------------------------------------ pendulum figures
@pytest.fixture(scope="module")
def pend_run():  # type: ignore[no-untyped-def]
    from rotorlab.scenarios.pendulum import run_pendulum

    return run_pendulum("lqr", "down-up", "regulate", t_final=2.0, latency=False)


def _stopped(run, status: str):  # type: ignore[no-untyped-def]
    """``run`` replayed with a bound on alpha that its first push breaks."""
    from rotorlab.scenarios.pendulum import closed_loop, load_config

    loop = closed_loop(run.setup, run.task, run.estimator, load_config(), t_final=2.0)
    res = simulate(
        law=run.law,
        rng=np.random.default_rng(0),
        stop=[StateBounds(upper={"alpha": 1e-4}, status=status)],
        **loop,
    )
    assert res.outcome.status == status
    return dataclasses.replace(run, result=res, metrics={})


def _title(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    import rotorlab.report.pendulum_figures as pf

    titles: list[str] = []
    orig = pf._canvas

    def spy(rows: int, title: str):  # type: ignore[no-untyped-def]
        titles.append(title)
        return orig(rows, title)

    monkeypatch.setattr(pf, "_canvas", spy)
    return titles


@pytest.mark.parametrize("status", ["diverged", "stopped"])
def test_pendulum_figures_are_drawn_for_runs_that_did_not_complete(
    pend_run, status: str, tmp_path, monkeypatch: pytest.MonkeyPatch
) -> None:  # type: ignore[no-untyped-def]
    from rotorlab.scenarios.pendulum import _write

    titles = _title(monkeypatch)
    bad = _stopped(pend_run, status)
    report: dict = {"scenario": "pendulum-compare"}
    _write(report, tmp_path, True, {"lqr": bad, "mpc": pend_run}, None)
    files = report["files"]
    for key in ("figure_lqr", "figure_mpc", "figure_compare"):
        assert (tmp_path / files[key].split("/")[-1]).stat().st_size > 0
    run_title, ok_title, cmp_title = titles
    assert run_title.startswith("lqr: down-up, regulate\n" + status + ": state 'alpha'")
    assert ok_title == "mpc: down-up, regulate"  # completed: title unchanged
    assert f"lqr {status} at t = " in cmp_title


def test_pendulum_figure_of_a_run_that_became_non_finite(pend_run, tmp_path) -> None:  # type: ignore[no-untyped-def]
    from rotorlab.report.pendulum_figures import outcome_title, run_figure
    from rotorlab.sim.result import Outcome

    res = pend_run.result
    x = np.array(res.x)
    x[-5:] = np.nan  # a state that blew up: the last samples are not finite
    x[-6] = np.inf
    est = None if res.estimates is None else np.array(res.estimates)
    if est is not None:
        est[-5:] = np.nan
    why = "state 'alpha', 'beta' became non-finite at t = 2 s"
    blown = dataclasses.replace(
        res, x=x, estimates=est, outcome=Outcome("diverged", why, float(res.t[-1]))
    )
    run = dataclasses.replace(pend_run, result=blown, metrics={})
    run_figure(tmp_path / "blown.png", run, title="lqr")
    assert (tmp_path / "blown.png").stat().st_size > 0
    assert outcome_title("lqr", blown.outcome) == f"lqr\ndiverged: {why}"
    assert outcome_title("lqr", res.outcome) == "lqr"
