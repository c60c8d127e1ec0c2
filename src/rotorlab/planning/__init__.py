"""Reference trajectories: checkpoint courses, time-optimal point-mass plans, the certified
time-optimal reference (with its lower bound), minimum-jerk (quintic) transfers, and the
course as a stateful reference for a quadrotor law (through its flatness map)."""

from rotorlab.planning.checkpoints import (
    MODES,
    CheckpointReference,
    CourseFinished,
    RefState,
    smoothed_reference,
)
from rotorlab.planning.course import (
    Course,
    course_from_dict,
    load_course,
    random_course,
    varied_course,
)
from rotorlab.planning.point_mass import (
    PlannedPath,
    plan_smoothed,
    plan_time_optimal,
    rest_to_rest_accel,
)
from rotorlab.planning.quintic import QuinticReference, QuinticTransfer
from rotorlab.planning.time_optimal import (
    TimeOptimalReference,
    cached_time_optimal_reference,
    time_optimal_reference,
)

__all__ = [
    "MODES",
    "CheckpointReference",
    "Course",
    "CourseFinished",
    "PlannedPath",
    "QuinticReference",
    "QuinticTransfer",
    "RefState",
    "TimeOptimalReference",
    "cached_time_optimal_reference",
    "course_from_dict",
    "load_course",
    "plan_smoothed",
    "plan_time_optimal",
    "random_course",
    "rest_to_rest_accel",
    "smoothed_reference",
    "time_optimal_reference",
    "varied_course",
]
