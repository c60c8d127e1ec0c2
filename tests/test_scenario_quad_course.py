"""quad-course: course data, 004's weights, the "what must hold" runs, random courses, JSON.

Runs take about 0.5-2 s each (the course is simulated at 50 Hz with RK4 until 1 s after the
finish or the 40 s time limit); designs are shared per reference through fixtures.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from rotorlab.errors import InvalidOptionError, ParameterError
from rotorlab.planning import course_from_dict, load_course, random_course
from rotorlab.report import COURSE_REPORT_FIELDS, format_report
from rotorlab.scenarios import get_scenario
from rotorlab.scenarios.quad_course import (
    course_report,
    design_course_controllers,
    load_config,
    run_course,
    weight_matrices,
)

CONFIG = load_config()


@pytest.fixture(scope="module")
def designs():
    return {ref: design_course_controllers(CONFIG, ref) for ref in ("steps", "planned")}


def _reached(run):
    return sum(e.kind == "checkpoint reached" for e in run.result.events)


# ---------------------------------------------------------------------------- course data
def test_default_course_is_the_documented_7_checkpoint_course():
    c = CONFIG.course
    assert c.n_checkpoints == 7
    np.testing.assert_allclose(c.volume_max - c.volume_min, [6.0, 6.0, 3.0])  # 6 x 6 x 3 m
    assert np.all((c.segment_lengths >= 1.0) & (c.segment_lengths <= 4.0))
    np.testing.assert_allclose(c.radii, 0.1)
    pts = np.vstack([c.start, c.checkpoints])
    dz = np.diff(pts[:, 2])
    assert np.any(dz > 0) and np.any(dz < 0)  # climbs and descents
    d = np.diff(pts, axis=0)
    # direction reversals: the x or y velocity changes sign between consecutive segments
    assert np.any(d[1:, 0] * d[:-1, 0] < 0) and np.any(d[1:, 1] * d[:-1, 1] < 0)


def _table(**changes):
    base = {
        "start": [0.0, 0.0, 1.0],
        "time_limit_s": 20.0,
        "volume_min": [-3.0, -3.0, 0.0],
        "volume_max": [3.0, 3.0, 3.0],
        "checkpoints": [[1.0, 0.0, 1.0], [1.0, 1.0, 2.0]],
    }
    base.update(changes)
    return {k: v for k, v in base.items() if v is not None}


def test_course_errors_name_the_problem():
    with pytest.raises(ParameterError, match=r"missing the field\(s\) \['time_limit_s'\]"):
        course_from_dict(_table(time_limit_s=None))
    with pytest.raises(ParameterError, match=r"checkpoint 2 .* outside the flight volume: z"):
        course_from_dict(_table(checkpoints=[[1.0, 0.0, 1.0], [1.0, 1.0, 3.5]]))
    with pytest.raises(ParameterError, match="radii must be positive"):
        course_from_dict(_table(radius_m=-0.1))
    with pytest.raises(ParameterError, match="unknown course field"):
        course_from_dict(_table(speed=3))


def test_course_file_errors(tmp_path):
    with pytest.raises(ParameterError, match="cannot read course file"):
        load_course(tmp_path / "none.toml")
    f = tmp_path / "bad.toml"
    f.write_text("[other]\nx = 1\n")
    with pytest.raises(ParameterError, match=r"no \[course\] table"):
        load_course(f)


def test_random_courses_are_valid():
    rng = np.random.default_rng(1)
    for _ in range(20):
        c = random_course(rng)
        assert c.n_checkpoints == 7
        # 1e-12: the lengths are drawn in [1, 4] and only rounded by the vector sums
        assert np.all((c.segment_lengths >= 1.0 - 1e-12) & (c.segment_lengths <= 4.0 + 1e-12))


def test_negative_payload_is_refused():
    with pytest.raises(ParameterError, match="payload must be >= 0 kg"):
        get_scenario("quad-course").run(payload=-0.1)


def test_bad_options_are_refused():
    sc = get_scenario("quad-course")
    with pytest.raises(InvalidOptionError, match="controller must be one of"):
        sc.run(controller="pid")
    with pytest.raises(InvalidOptionError, match="no option"):
        sc.run(wind=3)
    with pytest.raises(InvalidOptionError, match="lqg' is LQI with a Kalman filter"):
        sc.run(controller="lqg", estimator="none")


# ---------------------------------------------------------------------------- 004 weights
def test_weight_matrices_follow_004s_construction():
    from rotorlab.models import Quadrotor6DOF

    model = Quadrotor6DOF.preset("004")
    # 004 footnote 1 (its aggressive LQR): w_z = 25, w_pos = 9.5, w_angle = 0.4, w_v = 0.4,
    # w_angv = 1.1, w_stab = 2, w_inp = 0.1
    w = {
        "w_pos": 9.5,
        "w_z": 25,
        "w_angle": 0.4,
        "w_v": 0.4,
        "w_angv": 1.1,
        "w_stab": 2,
        "w_inp": 0.1,
        "w_int": 2.0,
    }
    Q, R = weight_matrices(w, model, integral=True)
    q = [9.5, 9.5, 25, 0.4, 0.4, 0.4, 0.4, 0.8, 0.4, 1.1, 2.2, 1.1, 2.0, 2.0, 2.0]
    np.testing.assert_allclose(np.diag(Q), q, rtol=1e-15)  # exact products of the weights
    # R = w_inp I on 004's motor commands c (rotor thrust k cm c): u^T R u = w_inp |c|^2
    u = np.array([5.0, 0.1, -0.2, 0.03])
    c = model.inputs_to_rotor_thrusts(u) / model.params.thrust_gain
    assert u @ R @ u == pytest.approx(0.1 * c @ c, rel=1e-12)  # round-off of the mixer


# ---------------------------------------------------------------------------- what must hold
CASES = [("lqr", 0.0), ("lqi", 0.1), ("lqg", 0.1)]


@pytest.mark.parametrize("reference", ["steps", "planned"])
@pytest.mark.parametrize(("controller", "payload"), CASES)
def test_default_course_is_flown_7_of_7(designs, reference, controller, payload):
    run = run_course(
        CONFIG,
        controller=controller,
        reference=reference,
        payload_kg=payload,
        seed=0,
        design=designs[reference],
    )
    assert _reached(run) == 7
    assert run.result.outcome.reason.startswith("course finished")


def test_lqr_with_payload_shows_004s_offset_on_steps(designs):
    # 004: "If a payload of 0.1 kg is added ... proper flight height is not reached and
    # consequently all checkpoints are missed". Ours: with the step reference and 004's
    # soft LQR weights the vehicle settles 1.05 m below checkpoint 1 and reaches 0/7. The
    # offset is the static balance of the thrust row, K_zz dz = -payload g.
    d = designs["steps"]
    run = run_course(CONFIG, controller="lqr", reference="steps", payload_kg=0.1, design=d)
    assert _reached(run) == 0
    x, r = run.result.x[-1], run.result.r[-1]
    dz = -0.1 * 9.81 / d.K_lqr[0, 2]
    assert dz == pytest.approx(-1.05, abs=0.01)  # K_zz = 0.934 N/m for these weights
    # noise-free full state after 40 s: settled to 1 mm (slowest pole |z| = 0.99 at 50 Hz)
    assert x[2] - r[2] == pytest.approx(dz, abs=1e-3)
    np.testing.assert_allclose(x[:2] - r[:2], 0.0, atol=1e-3)


def test_lqr_with_payload_on_the_planned_reference_falls_back_to_the_safe_plan(designs):
    # the planned weights are stiff (K_zz = 17 N/m at hover): 0.1 kg sags only 5.7 cm,
    # inside the 0.1 m radius. But lqr's plan is sized for no payload (90 % of the thrust
    # at the nominal mass, more than the loaded rotors give): measured, the vehicle falls
    # behind and misses checkpoint 1, re-plans once with lqi's payload-tolerant settings
    # and finishes 7/7 in 8.14 s (1.93x, against 1.38x without the payload)
    d = designs["planned"]
    run = run_course(CONFIG, controller="lqr", reference="planned", payload_kg=0.1, design=d)
    assert _reached(run) == 7
    assert run.plan_holds == 1
    assert -0.1 * 9.81 / d.K_lqr[0, 2] == pytest.approx(-0.057, abs=0.001)


def test_issue_5_goals_on_the_default_course(designs):
    # issue 5: planned + lqr without payload within 1.4x the time-optimal reference;
    # measured 1.370 (5.16 s against 3.768 s; 1.378 against the 3.745 s of the reference
    # before issue 18): scheduled LQR, roll/pitch-priority
    # allocation, a 0.9-thrust 50-degree plan smoothed over 0.35 s. Without the payload
    # the plan is followed without a miss.
    run = run_course(
        CONFIG, controller="lqr", reference="planned", payload_kg=0.0, design=designs["planned"]
    )
    report = course_report(
        run, controller="lqr", estimator="none", reference="planned", payload_kg=0.0, seed=0
    )
    assert report["checkpoints_reached"] == 7 and report["plan_holds"] == 0
    assert report["time_ratio"] <= 1.4
    # the allocation keeps every command feasible: the peak rotor command is the limit
    assert report["peak_motor_command"] == pytest.approx(1.0, abs=1e-9)


def test_smoothed_flatness_reference_is_a_trajectory_of_the_model(designs):
    # the reference (x_ref, u_ref) from the smoothed plan's p, v, a, jerk and snap must
    # satisfy the model exactly: d/dt x_ref = f(x_ref, u_ref) (rates and torques included)
    from rotorlab.planning import smoothed_reference
    from rotorlab.scenarios.quad_course import _closed_loop

    d = designs["planned"]
    plan = _closed_loop(CONFIG, d, "lqr", "none", "planned")[4]
    h = 1e-5
    for t in np.linspace(0.05, plan.total_time - 0.05, 23):
        xr, ur = smoothed_reference(plan, t, d.model, plan.smoothing)
        dx = (
            smoothed_reference(plan, t + h, d.model, plan.smoothing)[0]
            - smoothed_reference(plan, t - h, d.model, plan.smoothing)[0]
        ) / (2 * h)
        # central difference of a C1 reference: O(h^2) plus round-off ~1e-11 / h; the
        # jerk's kinks (snap jumps) give O(h snap) ~ 1e-4 in the body-rate rows
        np.testing.assert_allclose(d.model.f(xr, ur), dx, atol=1e-3)
    x0, u0 = smoothed_reference(plan, -0.5, d.model, plan.smoothing)  # before the lead-in
    np.testing.assert_allclose(x0, d.model.hover_state(CONFIG.course.start), atol=1e-12)
    np.testing.assert_allclose(u0, d.model.hover_input(), atol=1e-12)


def test_plan_settings_errors_name_the_table(tmp_path):
    src = (Path(__file__).parents[1] / "src/rotorlab/scenarios/data/quad_course.toml").read_text()
    f = tmp_path / "c.toml"
    f.write_text(src.replace("[planner.lqr]", "[planner.lqx]"))
    with pytest.raises(ParameterError, match=r"unknown field\(s\) \['lqx'\] in \[planner\]"):
        load_config(f)
    f.write_text(src.replace("thrust_margin = 0.9", "thrust_margin = 1.5"))
    with pytest.raises(ParameterError, match=r"\[planner.lqr\] thrust_margin must be in"):
        load_config(f)
    f.write_text(src.replace("smoothing_s = 0.35\n", ""))
    with pytest.raises(ParameterError, match=r"\[planner.lqr\] is missing \['smoothing_s'\]"):
        load_config(f)


def test_planned_lqr_without_payload_flies_most_random_courses(designs):
    # 4 random valid courses (seed 2026; the default lqg flight on harder ones is
    # test_loss_guard's varied courses and bench/courses.py): the first 8 measured 8/8
    # with no miss (24 courses: 24/24, median 1.41x, at most 1.50x; one needed the
    # planner's SLSQP fallback start); require all 4 (8 took 30 s of make test)
    rng = np.random.default_rng(2026)
    ok = 0
    for _ in range(4):
        c = random_course(rng, time_limit=20.0)
        run = run_course(
            CONFIG.with_course(c),
            controller="lqr",
            reference="planned",
            payload_kg=0.0,
            design=designs["planned"],
        )
        ok += _reached(run) == 7
    assert ok == 4


# ---------------------------------------------------------------------------- report
def test_report_schema_and_text_come_from_the_same_data(designs, tmp_path):
    report = get_scenario("quad-course").run(seed=0, out=tmp_path, plots=False)
    assert set(COURSE_REPORT_FIELDS) <= set(report)
    assert report["scenario"] == "quad-course"
    assert (report["controller"], report["estimator"], report["reference"]) == (
        "lqg",
        "kalman",
        "planned",
    )
    assert report["payload_kg"] == 0.1
    assert report["checkpoints_reached"] == report["checkpoints_total"] == 7
    seg = report["segment_times_s"]
    assert len(seg) == 7 and all(isinstance(s, float) and s > 0 for s in seg)
    # 1e-5 s: segment times are rounded to 1 us in the report
    assert sum(seg) == pytest.approx(report["total_time_s"], abs=1e-5)
    assert report["average_time_s"] == pytest.approx(report["total_time_s"] / 7, abs=1e-5)
    assert report["time_ratio"] == pytest.approx(
        report["total_time_s"] / report["reference_time_s"], rel=1e-12
    )
    # issue 5's goal is 1.6; measured 1.480 over issue 18's reference 4.2446 s (1.489 over
    # the 4.2183 s before it; 0.65-thrust 35-degree plan, smoothed and compensated for the
    # smoothing; was 1.598 with the box-smoothed raw plan)
    assert report["time_ratio"] <= 1.6
    assert 0.0 <= report["saturation_fraction"] <= 1.0
    assert 0.0 < report["max_tilt_deg"] < 90.0
    assert report["rms_estimate_error_m"] < 0.05  # a few cm: noise 5 mm, 35 deg planned tilt
    on_disk = json.loads((tmp_path / "report.json").read_text())
    assert on_disk == json.loads(json.dumps(report))
    text = (tmp_path / "report.txt").read_text()
    assert text == format_report(report)
    assert "Number of checkpoints reached: 7/7" in text
    assert f"Average time: {report['average_time_s']:.3f} s" in text
    assert (tmp_path / "trajectory.csv").exists()


def test_text_report_reproduces_004s_first_page():
    # 004 page 1: an observer-based run with 0.1 kg payload, seven segment times and
    # "Average time: 3.357 s" (their mean, 23.5 s / 7 = 3.3571...)
    seg = [3.550, 3.700, 4.150, 4.450, 4.100, 2.350, 1.200]
    report = {
        "schema": "rotorlab.course-report/1",
        "scenario": "quad-course",
        "course": "004",
        "controller": "lqg",
        "estimator": "kalman",
        "reference": "steps",
        "payload_kg": 0.1,
        "checkpoints_reached": 7,
        "checkpoints_total": 7,
        "segment_times_s": seg,
        "average_time_s": float(np.mean(seg)),
        "total_time_s": float(np.sum(seg)),
        "reference_time_s": 4.0,
        "time_ratio": float(np.sum(seg)) / 4.0,
        "planned_time_s": None,
        "course_length_m": 10.0,
        "time_per_metre_s": float(np.sum(seg)) / 10.0,
        "max_tilt_deg": 10.0,
        "peak_motor_command": 0.5,
        "saturation_fraction": 0.0,
        "time_in_saturation_s": 0.0,
        "rms_estimate_error_m": 0.01,
        "plan_holds": 0,
        "outcome": "completed",
    }
    text = format_report(report).splitlines()
    assert "Number of checkpoints reached: 7/7" in text
    assert "Payload: 0.1 kg" in text
    assert "From initial pos. to checkpoint 1: 3.550 s" in text
    assert "From checkpoint 6 to checkpoint 7: 1.200 s" in text
    assert "Average time: 3.357 s" in text  # 004's printed average
    assert math.isclose(float(np.mean(seg)), 3.357, abs_tol=5e-4)  # 004 rounds to 1 ms


def test_checkpoint_reference_batches_run_by_run(designs):
    from rotorlab.planning import CheckpointReference

    d = designs["steps"]
    c = CONFIG.course
    ref = CheckpointReference(c, "steps", d.model, d.u_eq, d.Nx, d.Nu)
    x = np.zeros((2, 12))
    x[0, :3] = c.checkpoints[0]  # run 0 sits on checkpoint 1, run 1 at the start
    x[1, :3] = c.start
    r, s, ev = ref.step(ref.init(), 0.0, x)
    r0, _, _ = ref.step(ref.init(), 0.0, x[0])
    r1, _, _ = ref.step(ref.init(), 0.0, x[1])
    np.testing.assert_array_equal(r, np.stack([r0, r1]))
    assert [(e.kind, e.run) for e in ev] == [("checkpoint reached", 0)]
    assert [si.target for si in s] == [1, 0]


def test_a_missed_checkpoint_replans_from_the_vehicles_state(designs):
    from rotorlab.planning import RefState
    from rotorlab.scenarios.quad_course import _closed_loop

    d = designs["planned"]
    ref = _closed_loop(CONFIG, d, "lqr", "none", "planned")[2]
    end1 = float(ref.plan.segment_end_times[0])
    x = d.model.hover_state(CONFIG.course.checkpoints[0] + np.array([0.3, 0.0, 0.0]))
    x[3:6] = [2.0, 0.0, 0.0]  # 0.3 m past checkpoint 1, moving away at 2 m/s
    t = end1 + 0.02
    r, s, ev = ref.step(RefState(0, end1, end1, 0), t, x)
    assert [e.kind for e in ev] == ["plan hold"] and "re-planned" in ev[0].detail
    assert s.target == 0 and s.first == 0 and s.clock == 0.0 and s.holds == 1
    # the new plan starts at the vehicle: its smoothed reference (0.2 s window) is within
    # 0.1 m and 1 m/s of the state (the window averages 0.1 s of braking at ~10 m/s^2)
    np.testing.assert_allclose(r[:3], x[:3], atol=0.1)
    np.testing.assert_allclose(r[3:6], x[3:6], atol=1.0)
    np.testing.assert_allclose(s.plan.p_knots[0], x[:3], atol=1e-12)  # exact start
    assert s.plan.segment_times.shape == (7,)  # checkpoints 1-7 remain
