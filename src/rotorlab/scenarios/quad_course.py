"""The flagship scenario ``quad-course``: reference 004's checkpoint course, end to end.

Pipeline (every gain is designed by the library, none is entered by hand):

1. Plant: :class:`~rotorlab.models.Quadrotor6DOF` with the ``"004"`` preset (004's own
   12-state model), inputs (thrust, tau_x, tau_y, tau_z) limited per rotor
   (``0 <= F_i <= max_rotor_thrust``) by :class:`RotorSaturation`; a payload the
   controller does not know enters through the model's ``m_payload`` channel.
2. Design: trim at hover -> :func:`~rotorlab.modeling.linearize` ->
   :func:`~rotorlab.linear.discretize` (``dt_s``) -> :func:`~rotorlab.design.lqr` /
   :func:`~rotorlab.design.lqi` with 004's Q/R construction (:func:`weight_matrices`),
   tracking gains Nx, Nu (004 eq. 10-11, :func:`~rotorlab.design.tracking_gains`), and a
   steady-state Kalman filter (:func:`~rotorlab.design.kalman`) with 004's noise: by
   default the gain of :class:`~rotorlab.laws.NonlinearPredictionKalman` (with a thrust
   bias), with ``[kalman] filter = "linear"`` 004's own filter of the discrete model
   (eq. 16, :class:`~rotorlab.laws.SteadyStateKalman`), its process noise on every state
   (004 sect. 2.3.1) or on the rotor inputs (sect. 2.3.2).
3. Laws: ``lqr`` = :class:`~rotorlab.laws.StateFeedback` on steps; on the planned
   reference, the LQR scheduled along the reference
   (:class:`~rotorlab.laws.ScheduledStateFeedback`: the model linearized at
   ``(x_ref, u_ref)`` every sample, three Riccati steps from the previous P) followed by
   the roll/pitch-priority rotor allocation (:class:`~rotorlab.laws.Allocated`), for its
   plan flies near the rotor limits; ``lqi`` = :class:`~rotorlab.laws.IntegralStateFeedback`
   (integrators on x, y, z, 004 eq. 13-14, clamping anti-windup) fed through
   :class:`TrackingIntegral`; ``lqg`` = the LQI fed by the Kalman estimate
   (:class:`~rotorlab.laws.OutputFeedback`, integrating the measured positions);
   ``esspc-hinf`` = reference 003's cascade (:class:`~rotorlab.laws.PositionAttitudeCascade`:
   :class:`~rotorlab.laws.ESSPC` every 0.02 s, :class:`~rotorlab.laws.NonlinearHinfAttitude`
   every 0.002 s, 003's weights, ``[esspc-hinf]``) on the true state, the loop at its
   inner period.
4. Reference (:class:`CheckpointReference`): ``steps`` (004's method: the next checkpoint
   as a step) or ``planned`` (a time-optimal point-mass path planned with a thrust margin,
   per controller (``[planner.lqr]``, ``[planner.lqi]``); smoothed by a triangular kernel
   and planned so that the smoothed path passes the checkpoints; fed forward through the
   flatness map: thrust and attitude from the acceleration, as 003's U1r, uxr, uyr, body
   rates and torques from its jerk and snap). It emits "checkpoint reached" events.

Settings (``--settings``, :data:`SETTINGS`, :func:`load_config`) are partial TOMLs loaded
over the shipped ``quad_course.toml``: ``004`` is 004 as published (Tustin at Ts = 0.05 s,
its footnote-1 LQR and footnote-3 LQI weights on step references, its linear Kalman
filter), with two slips of 004 corrected so that its LQI flies (``data/quad_course_004.toml``
and ``tests/test_quad_course_004.py`` say why); ``004-literal`` keeps them as printed and
``004-input-noise`` is 004's filter with the noise on the inputs.
:func:`published_comparison` flies 004's comparison on our course.

Every law but esspc-hinf sees the reference ``r = (x_ref (12), u_ref (4))`` and commands
``u = u_ref - K (x - x_ref)`` (plus ``- Kz z`` with integrators); sign convention
``u = u_eq - K (x - x_eq)`` (A - B K is the closed loop). esspc-hinf sees the same
reference mapped to its position, velocity, acceleration and yaw references
(:func:`~rotorlab.laws.esspc_reference_of`).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.design import kalman, lqi, lqr, tracking_gains
from rotorlab.errors import DomainError, InvalidOptionError, ParameterError
from rotorlab.laws import (
    ESSPC_REFERENCES,
    Allocated,
    NonlinearPredictionKalman,
    OutputFeedback,
    PositionAttitudeCascade,
    RotorPriorityAllocation,
    ScheduledStateFeedback,
    StateFeedback,
    SteadyStateKalman,
    TrackingIntegral,
    esspc_reference_of,
)
from rotorlab.linear import StateSpace, discretize, with_input_disturbance
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF
from rotorlab.planning import (
    MODES,
    CheckpointReference,
    Course,
    CourseFinished,
    PlannedPath,
    course_from_dict,
    load_course,
    plan_smoothed,
    varied_course,
)
from rotorlab.planning.time_optimal import TimeOptimalReference, cached_time_optimal_reference
from rotorlab.scenarios.registry import (
    CampaignPlan,
    FlightLaw,
    ScenarioOption,
    check_options,
    check_run,
    check_seed,
    register,
)
from rotorlab.sim.actuators import RotorSaturation
from rotorlab.sim.reference import MappedReference

__all__ = [
    "COMPARISON_004",
    "CONTROLLERS",
    "ESTIMATORS",
    "INPUT_UNITS",
    "INTEGRATORS",
    "KALMAN_FILTERS",
    "PROCESS_NOISE",
    "PUBLISHED_AVERAGES_004",
    "QUAD_COURSE",
    "REFERENCES",
    "SETTINGS",
    "CourseDesign",
    "CourseRun",
    "QuadCourseConfig",
    "QuadCourseScenario",
    "build_controller",
    "campaign_metrics",
    "campaign_scenario",
    "check_payload",
    "check_settings",
    "config_for",
    "course_report",
    "design_course_controllers",
    "load_config",
    "optimum_reference",
    "published_comparison",
    "resolve_estimator",
    "resolve_reference",
    "rotor_input_matrix",
    "run_course",
    "weight_matrices",
    "write_outputs",
]

CONTROLLERS = ("lqr", "lqi", "lqg", "esspc-hinf")
ESTIMATORS = ("auto", "none", "kalman")
REFERENCES = MODES
#: What ``R = w_inp I`` weighs (``[control] input_units``, :func:`weight_matrices`).
INPUT_UNITS = ("motor_command", "rotor_thrust")
#: What ``w_int`` weighs (``[control] integrator``, :func:`weight_matrices`).
INTEGRATORS = ("sum", "euler")
#: The course's Kalman filters (``[kalman] filter``) and their process noise
#: (``[kalman] process_noise``).
KALMAN_FILTERS = ("nonlinear", "linear")
PROCESS_NOISE = ("state", "input")
#: Shipped settings (``--settings NAME``): partial quad-course TOMLs in
#: ``scenarios/data`` loaded over ``quad_course.toml`` (:func:`load_config`); a file's
#: ``extends = "NAME"`` loads that settings first.
SETTINGS = {
    "004": "quad_course_004.toml",
    "004-literal": "quad_course_004-literal.toml",
    "004-input-noise": "quad_course_004-input-noise.toml",
}
_WEIGHTS = ("w_pos", "w_z", "w_angle", "w_v", "w_angv", "w_stab", "w_inp")
_SECTIONS = {
    "course": None,
    "vehicle": {"preset", "payload_kg"},
    "defaults": {"reference"},
    "control": {"dt_s", "discretization", "anti_windup", "input_units", "integrator"},
    "weights": set(REFERENCES),
    "kalman": {
        "filter",
        "process_noise",
        "sigma2_pos",
        "sigma2_ang",
        "sigma2_state",
        "sigma2_input",
        "sigma2_bias",
    },
    "planner": {"intervals", "plan_radius_m", "end_speed_mps"},
    "esspc-hinf": {"dt_s", "outer_every"},
}
#: The ``[esspc-hinf.esspc]`` and ``[esspc-hinf.hinf]`` fields (those of robust.toml's
#: ``[esspc]`` and ``[hinf]``, read by :func:`rotorlab.scenarios.robust.cascade_law`).
_CASCADE_FIELDS = {
    "esspc": {
        "N2z",
        "Nuz",
        "N2xy",
        "Nuxy",
        "Qz",
        "Rz",
        "Qxy",
        "Rxy",
        "terminal",
        "max_tilt",
        "constrained",
    },
    "hinf": {"omega1", "omega2", "omega3", "omega_u", "gamma"},
}
_PLAN_FIELDS = ("thrust_margin", "max_tilt_deg", "min_thrust_g", "smoothing_s", "lead_in_s")
_CONTROLLER_TABLES = ("lqr", "lqi", "recovery", "esspc-hinf")  # [planner.*] plan settings
#: The states 004's sensors measure (positions and Euler angles), the order of y.
MEASURED = ("x", "y", "z", "phi", "theta", "psi")

#: Loss-of-control guard (:func:`loss_guard`): a tilt beyond this (deg) ends the run. 004's
#: quadrotor (thrust-to-weight 2.0, 1.67 with the 0.1 kg payload) cannot hold its altitude
#: beyond 60° (53° loaded); flights of hard courses bank past that for a moment and
#: recover; beyond 80° the thrust's vertical share (17 %) cannot carry the weight and the
#: attitude loop, linearized at hover, no longer recovers (a flip follows).
LOSS_TILT_DEG = 80.0

#: Issue 21: no run may ever pass this tilt (deg). The guard checks only at law samples
#: (0.02 s), and a flipping vehicle turns at up to ~15 rad/s (17 deg per sample; one run of
#: 200 went from below 80 to 95.3 deg between two checks), so it also ends the run when the
#: tilt could reach LOSS_NEVER_TILT_DEG before the next check (:class:`~rotorlab.sim.TiltLimit`
#: ``never_deg``): tilt + (body rate about x, y) dt + α dt² / 2, with α the rotors' largest
#: roll or pitch torque over the inertia times ANGULAR_ACCEL_MARGIN (the gyroscopic and drag
#: torques, which the rotors' torque bound leaves out).
LOSS_NEVER_TILT_DEG = 90.0
ANGULAR_ACCEL_MARGIN = 1.5

#: Loss guard on the Kalman filter's estimate (:func:`loss_guard`): the run ends when the
#: estimated position is off by more than LOSS_ESTIMATE_M (m) on an axis, or an estimated
#: angle by more than LOSS_ESTIMATE_DEG (deg). Fixed bounds, not multiples of the filter's
#: covariance: the design's steady-state standard deviations (2.5 mm in x, y; 9.4 mm/s in
#: vx) describe hover, while sound flights of hard courses show up to 35 mm (14 sigma) and
#: 0.37 m/s (39 sigma) from the aggressive motion and the unknown payload, so a covariance
#: bound would end them. 0.3 m is three checkpoint radii (a filter that far off cannot find
#: a checkpoint) and about 8 times the largest error of a sound flight; 10 deg is 18 times
#: the largest angle error seen (0.56 deg).
LOSS_ESTIMATE_M = 0.3
LOSS_ESTIMATE_DEG = 10.0

#: Margins (m) the planned path keeps from the flight volume's walls and ceiling, and from
#: its floor (:func:`plan_volume`). The floor's is the larger: with the unknown payload
#: the vehicle sags up to 0.2 m below a steep descent's reference before its integrators
#: and the Kalman filter's thrust-bias state take the extra weight.
PLAN_VOLUME_MARGIN_M = 0.1
PLAN_FLOOR_MARGIN_M = 0.25

#: Share of the point mass's braking acceleration the plan's final velocity assumes
#: (:func:`braking_end_velocity`).
END_BRAKING_SHARE = 0.5


def _num(where: str, value: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{where} must be a number, got {value!r}.")
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0.0) or (nonneg and v < 0.0):
        need = "positive" if positive else "non-negative" if nonneg else "finite"
        raise ParameterError(f"{where} must be {need}, got {v:g}.")
    return v


@dataclass(frozen=True)
class PlanSettings:
    """One controller's planned trajectory (``[planner.lqr]``, ``[planner.lqi]``).

    ``thrust_margin``: the plan's specific thrust is at most this fraction of
    ``4 F_max / m`` (nominal mass), in (0, 1]; ``max_tilt_deg``: thrust direction within
    this angle (deg) of vertical; ``min_thrust_g``: vertical thrust at least this
    fraction of the weight (no free fall); ``smoothing_s``: half-width (s) of the
    triangular kernel the reference is smoothed with (:meth:`PlannedPath.smoothed`;
    0: the raw plan); ``lead_in_s``: the plan clock starts at ``-lead_in_s``, so the
    smoothed reference leaves hover on a ramp instead of a step in attitude.
    """

    thrust_margin: float
    max_tilt_deg: float
    min_thrust_g: float
    smoothing_s: float
    lead_in_s: float

    def __post_init__(self) -> None:
        if not 0.0 < self.thrust_margin <= 1.0:
            raise ParameterError(f"thrust_margin must be in (0, 1], got {self.thrust_margin:g}.")
        if not 0.0 < self.max_tilt_deg < 90.0:
            raise ParameterError(f"max_tilt_deg must be in (0, 90), got {self.max_tilt_deg:g}.")
        if not 0.0 <= self.min_thrust_g < 1.0:
            raise ParameterError(f"min_thrust_g must be in [0, 1), got {self.min_thrust_g:g}.")
        for name in ("smoothing_s", "lead_in_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ParameterError(f"{name} must be >= 0 s, got {v:g}.")


@dataclass(frozen=True)
class QuadCourseConfig:
    """The scenario's TOML data (``scenarios/data/quad_course.toml``), validated.

    ``weights`` maps ``"steps.lqr"``, ``"steps.lqi"``, ``"planned.lqr"``, ``"planned.lqi"``
    to 004's weights (``w_pos, w_z, w_angle, w_v, w_angv, w_stab, w_inp`` and, for
    ``lqi``, ``w_int``): 004 tuned one set per controller for its step references; a
    tracked trajectory affords stiffer gains, so each reference has its own set.
    ``plan_settings`` maps ``"lqr"`` and ``"lqi"`` (used by lqg too) to the
    :class:`PlanSettings` of their planned trajectories: lqi and lqg keep the thrust
    margin an unknown payload needs; lqr, which has no integral action and is flown
    without payload (as 004 flies its aggressive LQR), plans close to the rotor limits;
    ``"esspc-hinf"`` keeps lqi's margin with a tilt its E-SSPC's clipped feedforward can
    follow (the TOML says why), ``"recovery"`` is every re-plan's.
    ``cascade_dt`` (s) is the esspc-hinf controller's inner (loop) period and ``cascade``
    the mapping :func:`rotorlab.scenarios.robust.cascade_law` reads: ``run.outer_every``
    and the ``esspc`` and ``hinf`` tables of ``[esspc-hinf]`` (003 sect. 4.2's weights).

    ``input_units`` and ``integrator`` say what ``w_inp`` and ``w_int`` weigh
    (:func:`weight_matrices`); ``kalman_filter`` is ``"nonlinear"``
    (:class:`~rotorlab.laws.NonlinearPredictionKalman` with a thrust-bias state) or
    ``"linear"`` (004's steady-state filter of the discrete linear model, eq. 16), with
    ``process_noise`` ``"state"`` (``sigma2_state`` on every state, 004 sect. 2.3.1) or
    ``"input"`` (``sigma2_input`` on each rotor input, ``G = B``, 004 sect. 2.3.2);
    ``default_reference`` is the reference ``--reference auto`` flies; ``settings`` the
    name or file of the settings loaded over the shipped TOML (None: none).
    """

    course: Course
    preset: str
    payload_kg: float
    dt: float
    discretization: str
    anti_windup: str
    weights: dict[str, dict[str, float]]
    sigma2_pos: float
    sigma2_ang: float
    sigma2_state: float
    sigma2_bias: float
    intervals: int
    plan_radius: float
    end_speed: float
    plan_settings: dict[str, PlanSettings]
    cascade_dt: float
    cascade: dict[str, Any]
    input_units: str = "motor_command"
    integrator: str = "sum"
    kalman_filter: str = "nonlinear"
    process_noise: str = "state"
    sigma2_input: float = 3e-2
    default_reference: str = "planned"
    settings: str | None = None

    def __post_init__(self) -> None:
        if self.discretization not in ("zoh", "tustin"):
            raise ParameterError(
                f"control.discretization must be 'zoh' or 'tustin', got {self.discretization!r}."
            )
        for field_name, value, allowed in (
            ("control.input_units", self.input_units, INPUT_UNITS),
            ("control.integrator", self.integrator, INTEGRATORS),
            ("kalman.filter", self.kalman_filter, KALMAN_FILTERS),
            ("kalman.process_noise", self.process_noise, PROCESS_NOISE),
            ("defaults.reference", self.default_reference, REFERENCES),
        ):
            if value not in allowed:
                raise ParameterError(
                    f"{field_name} must be one of {', '.join(map(repr, allowed))}, got {value!r}."
                )
        if self.process_noise == "input" and self.kalman_filter != "linear":
            raise ParameterError(
                "kalman.process_noise = 'input' is 004's manual filter of the linear model "
                "(sect. 2.3.2): set kalman.filter = 'linear' (the nonlinear filter's noise "
                "is on its states and its thrust bias)."
            )
        if not (math.isfinite(self.sigma2_input) and self.sigma2_input > 0.0):
            raise ParameterError(f"kalman.sigma2_input must be > 0, got {self.sigma2_input:g}.")
        if set(self.plan_settings) != set(_CONTROLLER_TABLES):
            raise ParameterError(
                f"plan_settings needs {list(_CONTROLLER_TABLES)}, got {sorted(self.plan_settings)}."
            )
        if self.intervals < 1:
            raise ParameterError(f"planner.intervals must be >= 1, got {self.intervals}.")
        every = self.cascade.get("run", {}).get("outer_every")
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise ParameterError(f"esspc-hinf.outer_every must be an integer >= 1, got {every!r}.")
        if not (math.isfinite(self.cascade_dt) and self.cascade_dt > 0.0):
            raise ParameterError(f"esspc-hinf.dt_s must be > 0 s, got {self.cascade_dt:g}.")

    def with_course(self, course: Course) -> QuadCourseConfig:
        """The same configuration on another course."""
        return QuadCourseConfig(**{**self.__dict__, "course": course})

    def plan_settings_for(self, controller: str) -> PlanSettings:
        """The plan limits of ``controller`` (lqg flies lqi's plan)."""
        return self.plan_settings[controller if controller in ("lqr", "esspc-hinf") else "lqi"]


def _read_toml(path: str | Path | None, shipped: str = "quad_course.toml") -> tuple[dict, str]:
    """(data, name) of a TOML file, or of the shipped data file ``shipped`` when ``path``
    is None (ParameterError naming the file)."""
    if path is None:
        text = resources.files("rotorlab.scenarios").joinpath("data", shipped)
        src = shipped
        raw = text.read_text()
    else:
        src = str(path)
        try:
            raw = Path(path).read_text()
        except OSError as exc:
            raise ParameterError(f"cannot read {src!r}: {exc.strerror}.") from None
    try:
        return tomllib.loads(raw), src
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{src}: not valid TOML: {exc}.") from None


def check_settings(value: object) -> str:
    """A settings option: a name in :data:`SETTINGS` or the path of an existing TOML
    file (InvalidOptionError otherwise)."""
    if isinstance(value, Path):
        value = str(value)
    if not isinstance(value, str) or not value or "\x00" in value:
        raise InvalidOptionError(
            f"settings must be one of {', '.join(SETTINGS)} or the path of a settings TOML "
            f"file, got {value!r}."
        )
    if value not in SETTINGS and not Path(value).is_file():
        raise InvalidOptionError(
            f"settings {value!r} is neither a shipped settings ({', '.join(SETTINGS)}) nor a "
            "TOML file; give one of those names or the path of a partial quad-course TOML."
        )
    return value


def _merge(base: dict, over: dict) -> dict:
    """``base`` with ``over``'s tables merged in (recursively) and its values replacing."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _settings_data(settings: str, chain: tuple[str, ...] = ()) -> dict:
    """The settings' tables, those of its ``extends`` chain merged under them."""
    if settings in chain:
        raise ParameterError(f"settings {settings!r} extends itself (chain {list(chain)}).")
    name = check_settings(settings)
    if name in SETTINGS:
        data, src = _read_toml(None, SETTINGS[name])
    else:
        data, src = _read_toml(name)
    base = data.pop("extends", None)
    if base is None:
        return data
    if not isinstance(base, str):
        raise ParameterError(f"{src}: extends must name a settings, got {base!r}.")
    return _merge(_settings_data(base, (*chain, settings)), data)


def load_config(
    path: str | Path | None = None, *, settings: str | Path | None = None
) -> QuadCourseConfig:
    """Read a quad-course TOML (default: the shipped ``quad_course.toml``), with the
    tables of ``settings`` (a name in :data:`SETTINGS`, e.g. ``"004"``, or a partial
    quad-course TOML file) merged over it.

    Raises ParameterError naming the file and the missing, unknown or invalid field.
    """
    data, src = _read_toml(path)
    if settings is not None:
        settings = check_settings(settings)
        data = _merge(data, _settings_data(settings))
        src = f"{src} with settings {settings!r}"
    unknown = sorted(set(data) - set(_SECTIONS))
    if unknown:
        raise ParameterError(f"{src}: unknown table(s) {unknown}; known: {sorted(_SECTIONS)}.")
    for sec, keys in _SECTIONS.items():
        if sec not in data:
            raise ParameterError(f"{src}: missing table [{sec}].")
        if keys is not None:
            sub = {"planner": set(_CONTROLLER_TABLES), "esspc-hinf": set(_CASCADE_FIELDS)}.get(
                sec, set()
            )
            bad = sorted(set(data[sec]) - keys - sub)
            missing = sorted(keys - set(data[sec]))
            if bad:
                raise ParameterError(f"{src}: unknown field(s) {bad} in [{sec}].")
            if missing:
                raise ParameterError(f"{src}: missing field(s) {missing} in [{sec}].")
    course = course_from_dict(data["course"], source=src)
    weights: dict[str, dict[str, float]] = {}
    for mode in REFERENCES:
        if mode not in data["weights"]:
            raise ParameterError(
                f"{src}: missing tables [weights.{mode}.lqr], [weights.{mode}.lqi]."
            )
        for name, extra in (("lqr", ()), ("lqi", ("w_int",))):
            table = data["weights"][mode].get(name)
            if not isinstance(table, dict):
                raise ParameterError(f"{src}: missing table [weights.{mode}.{name}].")
            need = set(_WEIGHTS) | set(extra)
            bad = sorted(set(table) - need)
            missing = sorted(need - set(table))
            if bad or missing:
                raise ParameterError(
                    f"{src}: [weights.{mode}.{name}] "
                    + (f"has unknown field(s) {bad}" if bad else f"is missing {missing}")
                    + "."
                )
            weights[f"{mode}.{name}"] = {
                k: _num(f"{src}: weights.{mode}.{name}.{k}", v, nonneg=True)
                for k, v in table.items()
            }
    v, c, k, p = data["vehicle"], data["control"], data["kalman"], data["planner"]
    dflt = data["defaults"]
    plan_settings = {}
    for name in _CONTROLLER_TABLES:
        table = p.get(name)
        if not isinstance(table, dict):
            raise ParameterError(f"{src}: missing table [planner.{name}].")
        bad = sorted(set(table) - set(_PLAN_FIELDS))
        missing = sorted(set(_PLAN_FIELDS) - set(table))
        if bad or missing:
            raise ParameterError(
                f"{src}: [planner.{name}] "
                + (f"has unknown field(s) {bad}" if bad else f"is missing {missing}")
                + "."
            )
        try:
            plan_settings[name] = PlanSettings(
                **{f: _num(f"planner.{name}.{f}", table[f], nonneg=True) for f in _PLAN_FIELDS}
            )
        except ParameterError as exc:
            raise ParameterError(f"{src}: [planner.{name}] {exc}") from None
    cascade: dict[str, Any] = {"run": {"outer_every": data["esspc-hinf"]["outer_every"]}}
    for name, need in _CASCADE_FIELDS.items():
        table = data["esspc-hinf"].get(name)
        if not isinstance(table, dict):
            raise ParameterError(f"{src}: missing table [esspc-hinf.{name}].")
        bad = sorted(set(table) - need)
        missing = sorted(need - set(table))
        if bad or missing:
            raise ParameterError(
                f"{src}: [esspc-hinf.{name}] "
                + (f"has unknown field(s) {bad}" if bad else f"is missing {missing}")
                + "."
            )
        cascade[name] = dict(table)
    intervals = p["intervals"]
    if isinstance(intervals, bool) or not isinstance(intervals, int):
        raise ParameterError(f"{src}: planner.intervals must be an integer, got {intervals!r}.")
    try:
        return QuadCourseConfig(
            course=course,
            preset=str(v["preset"]),
            payload_kg=_num(f"{src}: vehicle.payload_kg", v["payload_kg"], nonneg=True),
            dt=_num(f"{src}: control.dt_s", c["dt_s"], positive=True),
            discretization=str(c["discretization"]),
            anti_windup=str(c["anti_windup"]),
            weights=weights,
            sigma2_pos=_num(f"{src}: kalman.sigma2_pos", k["sigma2_pos"], positive=True),
            sigma2_ang=_num(f"{src}: kalman.sigma2_ang", k["sigma2_ang"], positive=True),
            sigma2_state=_num(f"{src}: kalman.sigma2_state", k["sigma2_state"], positive=True),
            sigma2_bias=_num(f"{src}: kalman.sigma2_bias", k["sigma2_bias"], positive=True),
            intervals=intervals,
            plan_radius=_num(f"{src}: planner.plan_radius_m", p["plan_radius_m"], positive=True),
            end_speed=_num(f"{src}: planner.end_speed_mps", p["end_speed_mps"], nonneg=True),
            plan_settings=plan_settings,
            cascade_dt=_num(f"{src}: esspc-hinf.dt_s", data["esspc-hinf"]["dt_s"], positive=True),
            cascade=cascade,
            input_units=str(c["input_units"]),
            integrator=str(c["integrator"]),
            kalman_filter=str(k["filter"]),
            process_noise=str(k["process_noise"]),
            sigma2_input=_num(f"{src}: kalman.sigma2_input", k["sigma2_input"], positive=True),
            default_reference=str(dflt["reference"]),
            settings=None if settings is None else str(settings),
        )
    except ParameterError as exc:
        msg = str(exc)
        raise ParameterError(msg if msg.startswith(src) else f"{src}: {msg}") from None


def check_payload(model: Quadrotor6DOF, payload: float) -> None:
    """ParameterError unless ``payload`` (kg) is >= 0 and the rotors can lift it."""
    if not (math.isfinite(payload) and payload >= 0.0):
        raise ParameterError(f"the payload must be >= 0 kg, got {payload:g} kg.")
    pp = model.params
    if 4.0 * pp.max_rotor_thrust <= (pp.m + payload) * pp.g:
        raise ParameterError(
            f"a payload of {payload:g} kg is too heavy: the rotors lift at most "
            f"{4.0 * pp.max_rotor_thrust / pp.g - pp.m:.3g} kg of payload."
        )


#: Course seeds are below 2**52 (what :class:`rotorlab.campaign.ScenarioSeeds` draws and
#: the result store keeps exactly).
COURSE_SEED_MAX = 2**52 - 1


def check_course_seed(value: object) -> int:
    """A course seed: an integer in 0..:data:`COURSE_SEED_MAX` (InvalidOptionError)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidOptionError(
            f"course_seed must be an integer in 0..2**52 - 1 (it names a generated course), "
            f"got {value!r}."
        )
    if not 0 <= int(value) <= COURSE_SEED_MAX:
        raise InvalidOptionError(f"course_seed must be in 0..2**52 - 1, got {int(value)}.")
    return int(value)


def generated_course(course: Course, course_seed: int) -> Course:
    """The course :func:`rotorlab.planning.varied_course` draws from ``course_seed``, in
    ``course``'s flight volume, with its number of checkpoints, radius and time limit
    (what ``--course-seed`` and ``montecarlo --random-courses`` fly)."""
    seed = check_course_seed(course_seed)
    new = varied_course(
        np.random.default_rng(seed),
        n_checkpoints=course.n_checkpoints,
        volume_min=course.volume_min,
        volume_max=course.volume_max,
        time_limit=course.time_limit,
        radius=float(np.max(course.radii)),
        clearance=max(0.1, float(np.max(course.radii))),
    )
    return dataclasses.replace(new, name=f"generated course {seed} (planning.varied_course)")


def config_for(
    course_file: str | Path | None,
    course_seed: int | None = None,
    settings: str | Path | None = None,
) -> QuadCourseConfig:
    """The shipped configuration (with ``settings`` loaded over it, :func:`load_config`),
    flown on the course of ``course_file`` if given, or on the course
    :func:`generated_course` draws from ``course_seed`` in that course's volume."""
    config = load_config(settings=settings)
    if course_file is not None:
        config = config.with_course(load_course(course_file))
    if course_seed is not None:
        config = config.with_course(generated_course(config.course, course_seed))
    return config


def course_start_state(
    course_file: str | None, course_seed: int, settings: str | None = None
) -> np.ndarray:
    """Hover at the start of the generated course ``course_seed`` (a campaign run's x0)."""
    config = config_for(course_file, course_seed, settings)
    return Quadrotor6DOF.preset(config.preset).hover_state(config.course.start)


# ---------------------------------------------------------------------------- weights
def rotor_input_matrix(model: Quadrotor6DOF, input_units: str = "motor_command") -> np.ndarray:
    """``T`` (4, 4) with ``u = T c``: the inputs ``u = (thrust, tau_x, tau_y, tau_z)`` of
    four rotor inputs ``c`` in ``input_units`` (:data:`INPUT_UNITS`): 004's motor commands
    (rotor thrust ``thrust_gain c_i``) or the rotor thrusts in N."""
    if input_units not in INPUT_UNITS:
        raise InvalidOptionError(
            f"input_units must be one of {', '.join(INPUT_UNITS)}, got {input_units!r}."
        )
    T = model.rotor_thrusts_to_inputs(np.eye(4)).T  # u = T F, F in N
    return T * model.params.thrust_gain if input_units == "motor_command" else T


def weight_matrices(
    weights: dict[str, float],
    model: Quadrotor6DOF,
    *,
    integral: bool,
    input_units: str = "motor_command",
    integrator_period: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """004's Q and R from its named weights.

    ``Q = diag(w_pos, w_pos, w_z, w_v, w_v, w_v, w_angle, w_angle w_stab, w_angle, w_angv,
    w_angv w_stab, w_angv)`` on ``(x, y, z, vx, vy, vz, phi, theta, psi, p, q, r)``, with
    ``w_int`` on the three integrators appended when ``integral`` (the order of
    :func:`rotorlab.design.lqi`'s augmented state ``[x, z]``; 004 puts them first).
    004 prints ``q = (w_pos, w_pos, w_pos, w_z, ...)``, 13 entries for 12 states; the
    extra ``w_pos`` is a typo (x, y, z are w_pos, w_pos, w_z, as its own names say).

    ``R = w_inp I`` weights four rotor inputs ``c`` in ``input_units``: 004's motor
    commands (rotor thrust ``thrust_gain * c_i``, the default) or the rotor thrusts in N
    (``"rotor_thrust"``); with ``c = M u`` (``M`` = the inverse of
    :func:`rotor_input_matrix`) the same cost on ``u = (thrust, tau_x, tau_y, tau_z)`` is
    ``R_u = w_inp Mᵀ M``.

    ``integrator_period`` (s), when given, is MATLAB ``lqi``'s forward-Euler integrator
    ``xi+ = xi + Ts (r - y)``: ``w_int`` weighs ``xi = Ts z`` (m s), i.e. ``w_int Ts²`` on
    the library's sum ``z+ = z + r - y`` (:func:`rotorlab.linear.with_integral_action`),
    an exact change of the integrator's scale (the design's ``Kz`` is then ``Ts`` times
    MATLAB's). None: ``w_int`` weighs the sum itself (004 eq. 13 as printed).
    """
    w = weights
    q = [
        w["w_pos"],
        w["w_pos"],
        w["w_z"],
        w["w_v"],
        w["w_v"],
        w["w_v"],
        w["w_angle"],
        w["w_angle"] * w["w_stab"],
        w["w_angle"],
        w["w_angv"],
        w["w_angv"] * w["w_stab"],
        w["w_angv"],
    ]
    if integral:
        scale = 1.0
        if integrator_period is not None:
            if not (math.isfinite(integrator_period) and integrator_period > 0.0):
                raise ParameterError(
                    f"integrator_period must be a law period > 0 s, got {integrator_period!r}."
                )
            scale = integrator_period * integrator_period
        q += [w["w_int"] * scale] * 3
    if input_units not in INPUT_UNITS:
        raise InvalidOptionError(
            f"input_units must be one of {', '.join(INPUT_UNITS)}, got {input_units!r}."
        )
    # c = M u: the mixer's inverse as the model computes it (not inv(rotor_input_matrix):
    # the default steps LQI flight with the payload is sensitive to gains' last digits)
    M = model.inputs_to_rotor_thrusts(np.eye(4)).T
    if input_units == "motor_command":
        M = M / model.params.thrust_gain
    R = w["w_inp"] * (M.T @ M)
    return np.diag(q), R


# ---------------------------------------------------------------------------- actuator
# ---------------------------------------------------------------------------- laws
# ---------------------------------------------------------------------------- design
@dataclass(frozen=True, eq=False)
class CourseDesign:
    """Everything designed for the course: plant, linear model, gains, filter.

    ``kalman_filter`` is ``"nonlinear"`` (``filter_model`` is the plant with a thrust-bias
    state, ``M`` its filter gain) or ``"linear"`` (004 eq. 16: ``filter_model`` is the
    discrete plant, ``L_filter`` its predictor gain).
    """

    model: Quadrotor6DOF
    x_eq: np.ndarray
    u_eq: np.ndarray
    plant: StateSpace
    reference: str
    K_lqr: np.ndarray
    P_lqr: np.ndarray
    Q_lqr: np.ndarray
    R_lqr: np.ndarray
    Nx: np.ndarray
    Nu: np.ndarray
    Kx_lqi: np.ndarray
    Kz_lqi: np.ndarray
    filter_model: StateSpace
    M: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    dt: float
    anti_windup: str
    cascade: PositionAttitudeCascade
    cascade_dt: float
    kalman_filter: str = "nonlinear"
    L_filter: np.ndarray | None = None

    def law_period(self, controller: str) -> float:
        """The law period (s) ``controller`` flies at: the cascade's inner period for
        ``esspc-hinf``, ``dt`` for the others (the loop, its RK4 step and the course's
        sampling run at it)."""
        return self.cascade_dt if controller == "esspc-hinf" else self.dt

    def law(self, controller: str, estimator: str, x0: np.ndarray) -> Any:
        """The runtime law for ``controller`` in CONTROLLERS and ``estimator`` ('none' or
        'kalman'); every law takes r = (x_ref, u_ref).

        ``lqr`` on the planned reference is the LQR scheduled along the reference
        (:class:`~rotorlab.laws.ScheduledStateFeedback`, from the hover design's P)
        followed by the rotor allocation with roll/pitch priority
        (:class:`~rotorlab.laws.Allocated`): its plan flies near the rotor limits, at
        up to 50° of tilt, where the hover gains and per-rotor clipping flip the vehicle.
        On steps it is 004's fixed-gain LQR.

        ``lqi`` and ``lqg`` are 004's LQI about the reference
        (:class:`~rotorlab.laws.TrackingIntegral`); on the planned reference followed by
        the same rotor allocation. Near full collective thrust (a climb or a brake with
        the unknown payload) clipping each rotor on its own wipes out the roll and pitch
        torques that were to stop a rotation: on issue 21's hard courses this, not the
        hover gains, flipped the vehicle (11 of 200 varied courses lost, all 11 flown
        7/7 with the allocation). A feasible command passes unchanged, so the default
        course's flight is the same.

        ``esspc-hinf`` is 003's cascade (:class:`~rotorlab.laws.PositionAttitudeCascade`
        of :class:`~rotorlab.laws.ESSPC` and :class:`~rotorlab.laws.NonlinearHinfAttitude`)
        on the true state; it takes :data:`~rotorlab.laws.ESSPC_REFERENCES`
        (:func:`~rotorlab.laws.esspc_reference_of` of ``(x_ref, u_ref)``, as
        :func:`run_course` feeds it).
        """
        n, m = 12, 4
        if controller == "esspc-hinf":
            if estimator != "none":
                resolve_estimator(controller, estimator)  # raises, naming the reason
            return self.cascade
        if controller == "lqr" and self.reference == "planned":
            ctl: Any = Allocated(
                ScheduledStateFeedback(
                    self.model,
                    self.dt,
                    self.Q_lqr,
                    self.R_lqr,
                    self.P_lqr,
                    u_min=self.u_min,
                    u_max=self.u_max,
                    states=self.plant.states,
                    inputs=self.plant.inputs,
                ),
                RotorPriorityAllocation.for_model(self.model),
            )
        elif controller == "lqr":
            ctl = StateFeedback(
                self.K_lqr,
                Nx=np.hstack([np.eye(n), np.zeros((n, m))]),
                Nu=np.hstack([np.zeros((m, n)), np.eye(m)]),
                u_min=self.u_min,
                u_max=self.u_max,
            )
        else:
            ctl = TrackingIntegral.from_gains(
                self.Kx_lqi,
                self.Kz_lqi,
                self.plant.C[:3, :],
                u_eq=self.u_eq,
                u_min=self.u_min,
                u_max=self.u_max,
                anti_windup=self.anti_windup,
                measured_index=(0, 1, 2),
            )
            if self.reference == "planned":
                ctl = Allocated(ctl, RotorPriorityAllocation.for_model(self.model))
        if estimator == "none":
            return ctl
        integrate = "estimate" if controller == "lqr" else "measurement"
        if self.kalman_filter == "linear":
            # 004 eq. 16, the predictor x̂[k+1|k] = A x̂ + B u + L (y - C x̂ - D u) of the
            # discrete model (004 drops D u: with Tustin's D != 0 it is kept), about hover
            # at the course start (the linear model does not depend on the position), so
            # that x̂[0|-1] is the start; fed the command the rotors can deliver
            x_start = np.asarray(x0, dtype=float)
            return OutputFeedback(
                ctl,
                SteadyStateKalman(self.filter_model, self.L_filter, form="predictor"),
                integrate=integrate,
                x_eq=x_start,
                u_eq=self.u_eq,
                y_eq=self.model.h(x_start, self.u_eq),
                applied=RotorSaturation(self.model),
            )
        # the filter of the sensors of 004 (positions and angles), with the thrust bias that
        # absorbs the unknown payload's weight, fed the command the rotors can deliver
        est = NonlinearPredictionKalman(
            self.model,
            self.M,
            self.dt,
            measured=MEASURED,
            bias_inputs=("thrust",),
            x0=np.asarray(x0, dtype=float),
        )
        return OutputFeedback(ctl, est, integrate=integrate, applied=RotorSaturation(self.model))


def design_course_controllers(config: QuadCourseConfig, reference: str = "planned") -> CourseDesign:
    """Trim, linearize, discretize and design LQR, LQI and Kalman for the configuration,
    with the weights of ``reference`` ("steps" or "planned")."""
    if reference not in REFERENCES:
        raise InvalidOptionError(
            f"unknown reference {reference!r}; choose one of {', '.join(REFERENCES)}."
        )
    model = Quadrotor6DOF.preset(config.preset)
    x_eq = model.hover_state()
    u_eq = model.hover_input()
    op = operating_point(model, x_eq, u_eq, label="hover")
    if op.residual > 1e-9:
        raise DomainError(f"the hover point is not an equilibrium (residual {op.residual:g}).")
    plant = discretize(linearize(model, op), config.dt, config.discretization)  # type: ignore[arg-type]
    units = config.input_units
    Q, R = weight_matrices(
        config.weights[f"{reference}.lqr"], model, integral=False, input_units=units
    )
    dl = lqr(plant, Q, R)
    tg = tracking_gains(plant, ["x", "y", "z"])
    Qi, Ri = weight_matrices(
        config.weights[f"{reference}.lqi"],
        model,
        integral=True,
        input_units=units,
        integrator_period=config.dt if config.integrator == "euler" else None,
    )
    di = lqi(plant, Qi, Ri, ["x", "y", "z"])
    Rv = np.diag([config.sigma2_pos] * 3 + [config.sigma2_ang] * 3)
    if config.kalman_filter == "linear":
        filt = plant
        if config.process_noise == "input":  # 004 sect. 2.3.2: w on the rotor inputs, G = B
            G = plant.B @ rotor_input_matrix(model, units)
            kd = kalman(plant, config.sigma2_input * np.eye(4), Rv, G=G)
        else:  # 004 sect. 2.3.1: w on every state
            kd = kalman(plant, config.sigma2_state * np.eye(12), Rv)
    else:
        filt = with_input_disturbance(plant, ["thrust"])
        Qw = np.diag([config.sigma2_state] * 12 + [config.sigma2_bias])
        kd = kalman(filt, Qw, Rv)
    lo, hi = model.input_bounds
    # 003's cascade with the [esspc-hinf] settings (the wiring of robust-track, reused)
    from rotorlab.scenarios.robust import cascade_law

    try:
        cascade = cascade_law(model, config.cascade, config.cascade_dt)
    except (ParameterError, InvalidOptionError) as exc:
        raise type(exc)(f"quad_course.toml [esspc-hinf]: {exc}") from None
    return CourseDesign(
        model=model,
        x_eq=x_eq,
        u_eq=u_eq,
        plant=plant,
        reference=reference,
        K_lqr=dl.K,
        P_lqr=dl.P,
        Q_lqr=Q,
        R_lqr=R,
        Nx=tg.Nx,
        Nu=tg.Nu,
        Kx_lqi=di.Kx,
        Kz_lqi=di.Kz,
        filter_model=filt,
        M=np.asarray(kd.M),
        u_min=lo,
        u_max=hi,
        dt=config.dt,
        anti_windup=config.anti_windup,
        cascade=cascade,
        cascade_dt=config.cascade_dt,
        kalman_filter=config.kalman_filter,
        L_filter=np.asarray(kd.L) if config.kalman_filter == "linear" else None,
    )


def build_controller(
    config: QuadCourseConfig,
    *,
    controller: str = "lqg",
    estimator: str = "auto",
    reference: str = "planned",
    design: CourseDesign | None = None,
) -> Any:
    """The runtime law :func:`run_course` flies for these options (e.g. to generate its C).

    The estimator starts at the hover state over the course's start, as in a run; every
    law takes ``r = (x_ref, u_ref)`` (12 + 4).
    """
    est = resolve_estimator(controller, estimator)
    d = design_course_controllers(config, reference) if design is None else design
    return d.law(controller, est, d.model.hover_state(config.course.start))


# ---------------------------------------------------------------------------- reference
def plan_for(
    config: QuadCourseConfig,
    model: Quadrotor6DOF,
    *,
    margin: float,
    mass: float,
    radius: ArrayLike,
    max_tilt: float | None = None,
    min_vertical: float = 0.0,
    stop_at_end: bool = False,
    end_speed: float | None = None,
    smoothing: float = 0.0,
    brake_in_volume: bool = True,
) -> PlannedPath:
    """Time-optimal point-mass path for ``config.course``: ``u_max = margin F_max / mass``;
    with ``smoothing`` > 0, one whose smoothed path passes the checkpoints
    (:func:`~rotorlab.planning.plan_smoothed`). The path stays inside
    :func:`plan_volume`; with ``brake_in_volume`` (the default, for a path to be flown) and
    a free final velocity, that velocity lets the vehicle brake inside the volume
    (:func:`braking_end_velocity`) with the ``[planner.recovery]`` limits, those of the
    re-plan that brakes it after the last checkpoint."""
    u_max = margin * 4.0 * model.params.max_rotor_thrust / mass
    c = config.course
    g = model.params.g
    volume = plan_volume(c)
    rec = config.plan_settings["recovery"]  # the braking after the last checkpoint re-plans
    return plan_smoothed(
        c.start,
        c.checkpoints,
        radius,
        window=smoothing,
        u_max=u_max,
        g=g,
        intervals=config.intervals,
        max_tilt=max_tilt,
        min_vertical=min_vertical,
        stop_at_end=stop_at_end,
        end_speed=end_speed,
        end_velocity=(
            braking_end_velocity(
                c.checkpoints[-1],
                volume,
                u_max=rec.thrust_margin * 4.0 * model.params.max_rotor_thrust / model.params.m,
                g=g,
                max_tilt=math.radians(rec.max_tilt_deg),
                min_vertical=rec.min_thrust_g * g,
            )
            if brake_in_volume and not stop_at_end
            else None
        ),
        volume=volume,
    )


def optimum_reference(
    config: QuadCourseConfig, model: Quadrotor6DOF, *, mass: float
) -> TimeOptimalReference:
    """The report's denominator: the time-optimal point-mass reference of ``config.course``
    (:func:`~rotorlab.planning.time_optimal.time_optimal_reference`, cached per course):
    full thrust ``u_max = 4 F_max / mass``, the plant's drag ``drag / mass``, each
    checkpoint's sphere, inside :func:`plan_volume`, with its lower bound."""
    c = config.course
    pp = model.params
    return cached_time_optimal_reference(
        c.start,
        c.checkpoints,
        c.radii,
        u_max=4.0 * pp.max_rotor_thrust / mass,
        g=pp.g,
        drag_rate=pp.drag / mass,
        volume=plan_volume(c),
    )


def _optimum_time(config: QuadCourseConfig, model: Quadrotor6DOF) -> float:
    """:func:`optimum_reference`'s time (s) for the unloaded vehicle (a campaign's)."""
    return float(optimum_reference(config, model, mass=model.params.m).total_time)


def plan_volume(course: Course) -> tuple[np.ndarray, np.ndarray]:
    """The box (lo, hi) the planned path keeps inside (m): the flight volume shrunk by
    :data:`PLAN_FLOOR_MARGIN_M` above the floor and :data:`PLAN_VOLUME_MARGIN_M` on the
    other sides (tracking errors stay off the floor and the walls), widened where needed
    to take in every checkpoint (one nearer a wall than the margin is still reached)."""
    pts = np.asarray(course.checkpoints, dtype=float)
    margin = np.array([PLAN_VOLUME_MARGIN_M, PLAN_VOLUME_MARGIN_M, PLAN_FLOOR_MARGIN_M])
    lo = np.asarray(course.volume_min, dtype=float) + margin
    hi = np.asarray(course.volume_max, dtype=float) - PLAN_VOLUME_MARGIN_M
    return np.minimum(lo, pts.min(axis=0)), np.maximum(hi, pts.max(axis=0))


def braking_end_velocity(
    last: ArrayLike,
    volume: tuple[np.ndarray, np.ndarray],
    *,
    u_max: float,
    g: float,
    max_tilt: float | None,
    min_vertical: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds (lo, hi) on the plan's final velocity (m/s) so that the vehicle can brake
    to rest inside ``volume`` after the last checkpoint.

    Per axis and direction, ``|v| <= sqrt(2 s a d)`` with ``d`` the distance from the last
    checkpoint to the box side ahead, ``a`` the point mass's braking acceleration that way
    (horizontal: ``min(sqrt(u_max² - g²), g tan(max_tilt))``; braking a descent:
    ``u_max - g``; braking a climb: ``g - min_vertical``) and ``s`` =
    :data:`END_BRAKING_SHARE` (the tracking vehicle, carrying an unknown payload, brakes
    less hard than its plan).
    """
    c = np.asarray(last, dtype=float)
    lo, hi = volume
    a_h = math.sqrt(max(u_max * u_max - g * g, 0.0))
    if max_tilt is not None:
        a_h = min(a_h, g * math.tan(max_tilt))
    a_pos = np.array([a_h, a_h, g - min_vertical])  # braking a motion toward +axis
    a_neg = np.array([a_h, a_h, u_max - g])  # braking a motion toward -axis
    share = END_BRAKING_SHARE
    v_hi = np.sqrt(2.0 * share * a_pos * np.maximum(hi - c, 0.0))
    v_lo = -np.sqrt(2.0 * share * a_neg * np.maximum(c - lo, 0.0))
    return v_lo, v_hi


def loss_guard(
    course: Course,
    estimator: str = "none",
    *,
    model: Quadrotor6DOF | None = None,
    dt: float | None = None,
) -> list[Any]:
    """The stop conditions that end a run whose vehicle is lost (outcome ``"diverged"``).

    - the tilt beyond :data:`LOSS_TILT_DEG` (:class:`~rotorlab.sim.TiltLimit`); with the
      ``model`` and the law period ``dt``, also a tilt that could reach
      :data:`LOSS_NEVER_TILT_DEG` before the next check (``never_deg``: the look-ahead
      with the body rates and the rotors' largest angular acceleration);
    - the vehicle below the flight volume's floor (``z < volume_min[2]``): it hit the
      floor (:class:`~rotorlab.sim.StateBounds`);
    - with ``estimator = "kalman"``: the filter's estimate of a position beyond
      :data:`LOSS_ESTIMATE_M` or of an angle beyond :data:`LOSS_ESTIMATE_DEG` from the
      truth (:class:`~rotorlab.sim.EstimateDivergence`);
    - a NaN or inf in the state or the command (always on in
      :func:`~rotorlab.sim.simulate`).

    The run's report (:func:`course_report`) then gives the numbers up to the loss and the
    loss itself (``loss``: kind, time, checkpoint).
    """
    from rotorlab.sim import EstimateDivergence, StateBounds, TiltLimit

    floor = float(np.asarray(course.volume_min)[2])
    tilt = TiltLimit(LOSS_TILT_DEG, ("phi", "theta"))
    if model is not None and dt is not None:
        pp = model.params
        torque = pp.l * pp.max_rotor_thrust  # N m: one rotor at F_max, its opposite at 0
        tilt = TiltLimit(
            LOSS_TILT_DEG,
            ("phi", "theta"),
            never_deg=LOSS_NEVER_TILT_DEG,
            rates=("p", "q"),
            horizon_s=float(dt),
            max_angular_accel=ANGULAR_ACCEL_MARGIN * torque / min(pp.Ixx, pp.Iyy),
        )
    guard: list[Any] = [tilt, StateBounds(lower={"z": floor})]
    if estimator == "kalman":
        angle = math.radians(LOSS_ESTIMATE_DEG)
        guard.append(
            EstimateDivergence(
                {
                    **dict.fromkeys(("x", "y", "z"), LOSS_ESTIMATE_M),
                    **dict.fromkeys(("phi", "theta", "psi"), angle),
                }
            )
        )
    return guard


# ---------------------------------------------------------------------------- one run
@dataclass(frozen=True, eq=False)
class CourseRun:
    """One flight of the course: the simulation, the plans and the report data.

    ``reference`` makes the time-optimal reference (:func:`optimum_reference`) when the
    report first asks for it (:attr:`reference_path`): a flight alone does not pay its
    solve (several seconds on a new course; cached per course afterwards).
    """

    result: Any
    reference: Callable[[], TimeOptimalReference]
    planned_path: PlannedPath | None
    course: Course
    model: Quadrotor6DOF
    plan_holds: int | None = None

    @property
    def reference_path(self) -> TimeOptimalReference:
        """The time-optimal reference of the course, for the flown (loaded) mass."""
        return self.reference()


def resolve_estimator(controller: str, estimator: str) -> str:
    """'none' or 'kalman' for a controller and an estimator option (``auto`` picks)."""
    if controller not in CONTROLLERS:
        raise InvalidOptionError(
            f"unknown controller {controller!r}; choose one of {', '.join(CONTROLLERS)}."
        )
    if estimator not in ESTIMATORS:
        raise InvalidOptionError(
            f"unknown estimator {estimator!r}; choose one of {', '.join(ESTIMATORS)}."
        )
    if controller == "esspc-hinf":
        if estimator == "kalman":
            raise InvalidOptionError(
                "controller 'esspc-hinf' flies on the true state: its H-inf attitude loop "
                "runs at 0.002 s and needs the body rates every sample, while 004's sensors "
                "(positions and angles, variances per 0.02 s sample) and its Kalman design "
                "run at 0.02 s, and the library has no multi-rate filter. Use "
                "--estimator auto (or none), or --controller lqg for a Kalman flight."
            )
        return "none"
    if estimator == "auto":
        return "kalman" if controller == "lqg" else "none"
    if controller == "lqg" and estimator == "none":
        raise InvalidOptionError(
            "controller 'lqg' is LQI with a Kalman filter; use --controller lqi for full-state "
            "feedback, or --estimator kalman."
        )
    return estimator


def resolve_reference(config: QuadCourseConfig, reference: str) -> str:
    """The reference for the option ``reference``: ``"auto"`` is the configuration's
    ``[defaults] reference`` (planned; settings 004: steps)."""
    if reference == "auto":
        return config.default_reference
    if reference not in REFERENCES:
        raise InvalidOptionError(
            f"unknown reference {reference!r}; choose auto or one of {', '.join(REFERENCES)}."
        )
    return reference


def run_course(
    config: QuadCourseConfig,
    *,
    controller: str = "lqg",
    estimator: str = "auto",
    reference: str = "planned",
    payload_kg: float | None = None,
    seed: int = 0,
    design: CourseDesign | None = None,
    settle: float = 1.0,
    law: Any = None,
    fast: bool | None = None,
) -> CourseRun:
    """Fly the course once and compute the report data (see :mod:`rotorlab.report`).

    Parameters
    ----------
    config : QuadCourseConfig
    controller : {"lqr", "lqi", "lqg", "esspc-hinf"}
        ``esspc-hinf`` (003's cascade) flies at its own inner period
        (``[esspc-hinf] dt_s``, 0.002 s: the loop, the RK4 step and the checkpoint and stop
        tests), its E-SSPC every ``outer_every`` samples; the others at ``control.dt_s``.
    estimator : {"auto", "none", "kalman"}
        ``auto``: Kalman for lqg, none (full state) otherwise; esspc-hinf refuses
        ``kalman`` (:func:`resolve_estimator`).
    reference : {"steps", "planned"}
    payload_kg : float, optional
        Payload (kg) the controller does not know; default the configuration's.
    seed : int
        Seed of the measurement noise.
    design : CourseDesign, optional
        Reuse a design (default: designed from the configuration for ``reference``).
    settle : float
        The run stops ``settle`` seconds after the last checkpoint is reached (outcome
        "stopped: course finished"), or at the course's time limit.
    law : Controller, optional
        Fly this law instead of the designed one (e.g. its compiled C, software in the
        loop); it must take the same inputs.
    fast : bool, optional
        :func:`rotorlab.sim.simulate`'s backend choice (None: automatic; True: the
        compiled loop, compiled on first use, for many flights in one process).
    """
    from rotorlab.sim import RK4, simulate
    from rotorlab.sim.disturbances import PayloadChange

    est = resolve_estimator(controller, estimator)
    if reference not in REFERENCES:
        raise InvalidOptionError(
            f"unknown reference {reference!r}; choose one of {', '.join(REFERENCES)}."
        )
    payload = config.payload_kg if payload_kg is None else float(payload_kg)
    d = design_course_controllers(config, reference) if design is None else design
    model = d.model
    pp = model.params
    check_payload(model, payload)
    course = config.course
    # the time-optimal reference: full thrust, the true (loaded) mass
    ref_path = partial(optimum_reference, config, model, mass=pp.m + payload)
    sim_model, designed, ref, sensors, plan = _closed_loop(config, d, controller, est, reference)
    law = designed if law is None else law
    x0 = model.hover_state(course.start)
    rng = np.random.default_rng(seed)
    dt = d.law_period(controller)
    t_final = round(course.time_limit / dt) * dt
    result = simulate(
        sim_model,
        law,
        x0=x0,
        t_final=t_final,
        dt_law=dt,
        u0=d.u_eq,
        sensors=sensors,
        actuators=[RotorSaturation(model)],
        disturbances=[PayloadChange(payload)] if payload > 0 else (),
        reference=ref,
        rng=rng,
        integrator=RK4(dt=dt),
        stop=[CourseFinished(course, settle), *loss_guard(course, est, model=model, dt=dt)],
        fast=fast,
    )
    holds = None
    if reference == "planned":
        holds = sum(1 for e in result.events if e.kind == "plan hold")
    return CourseRun(
        result=result,
        reference=ref_path,
        planned_path=plan,
        course=course,
        model=model,
        plan_holds=holds,
    )


def _noise_sensors(config: QuadCourseConfig) -> Any:
    """004's position and angle sensors (white noise of the configured variances)."""
    from rotorlab.sim.sensors import Sensor

    return (
        Sensor(("x", "y", "z"), noise_variance=config.sigma2_pos),
        Sensor(("phi", "theta", "psi"), noise_variance=config.sigma2_ang),
    )


def _replan(
    config: QuadCourseConfig,
    model: Quadrotor6DOF,
    settings: PlanSettings,
    p: np.ndarray,
    v: np.ndarray,
    checkpoints: np.ndarray,
    radii: np.ndarray,
) -> PlannedPath:
    """The planned reference's plan (same settings) from position p, velocity v (a
    re-plan), ending at rest."""
    pp = model.params
    options: dict[str, Any] = {
        "window": settings.smoothing_s,
        "u_max": settings.thrust_margin * 4.0 * pp.max_rotor_thrust / pp.m,
        "g": pp.g,
        "intervals": config.intervals,
        "max_tilt": math.radians(settings.max_tilt_deg),
        "min_vertical": settings.min_thrust_g * pp.g,
        "stop_at_end": True,
        "start_velocity": v,
    }
    radii = np.minimum(radii, config.plan_radius)
    try:  # inside the flight volume (from a state heading out of it this may not exist)
        return plan_smoothed(p, checkpoints, radii, volume=plan_volume(config.course), **options)
    except DomainError:
        return plan_smoothed(p, checkpoints, radii, **options)


def _closed_loop(
    config: QuadCourseConfig, d: CourseDesign, controller: str, est: str, reference: str
) -> tuple[Any, Any, Any, Any, PlannedPath | None]:
    """(simulated model, law, reference, sensors, plan) for one configuration.

    The reference is the :class:`~rotorlab.planning.CheckpointReference`; for
    ``esspc-hinf`` mapped to the E-SSPC's position, velocity, acceleration and yaw
    references (:class:`~rotorlab.sim.MappedReference` of
    :func:`~rotorlab.laws.esspc_reference_of` with the nominal mass: the payload stays
    unknown): on steps the checkpoint at rest, on the plan its smoothed path with the
    thrust's acceleration (drag included) from the flatness map.
    """
    from rotorlab.sim.loop import FullStateOutput

    model, course = d.model, config.course
    pp = model.params
    plan = None
    ps = config.plan_settings_for(controller)
    if reference == "planned":
        plan = plan_for(
            config,
            model,
            margin=ps.thrust_margin,
            mass=pp.m,
            radius=np.minimum(course.radii, config.plan_radius),
            max_tilt=math.radians(ps.max_tilt_deg),
            min_vertical=ps.min_thrust_g * pp.g,
            stop_at_end=config.end_speed == 0.0,
            end_speed=config.end_speed,
            smoothing=ps.smoothing_s,
        )
    law = d.law(controller, est, model.hover_state(course.start))
    ref: Any = CheckpointReference(
        course,
        reference,
        model,
        d.u_eq,
        d.Nx,
        d.Nu,
        plan,
        # a re-plan (after a miss, or to brake after the last checkpoint) uses the
        # recovery settings: the vehicle could not follow its plan, and the new one starts
        # from a fast, tilted state, often near a wall or the floor
        replan=(
            partial(_replan, config, model, config.plan_settings["recovery"])
            if reference == "planned"
            else None
        ),
        lead_in=ps.lead_in_s if reference == "planned" else 0.0,
    )
    if controller == "esspc-hinf":
        ref = MappedReference(
            ref, partial(esspc_reference_of, mass=pp.m, g=pp.g), len(ESSPC_REFERENCES)
        )
    if est == "none":
        return FullStateOutput(model), law, ref, None, plan
    return model, law, ref, _noise_sensors(config), plan


# ---------------------------------------------------------------------------- campaigns
def campaign_scenario(
    controller: str = "lqg",
    reference: str = "planned",
    course_file: str | None = None,
    estimator: str = "auto",
    settle: float = 1.0,
    course_seed: int | None = None,
    settings: str | None = None,
) -> Any:
    """The quad-course closed loop as a :class:`rotorlab.campaign.Scenario`.

    With ``settings`` (:func:`load_config`) loaded over the shipped data, on the course
    of ``course_file`` (None: the shipped one), or on the course
    :func:`generated_course` draws from ``course_seed`` in its volume (a campaign with
    ``random_courses`` passes each run's seed: its own plan, reference and stops).
    Module-level (picklable, e.g. through functools.partial) so that Dask workers can
    build it. Each run of a batch ends ``settle`` s after it reached the last checkpoint
    (:class:`~rotorlab.planning.checkpoints.CourseFinished`, outcome ``"completed"``: the
    run did the whole course, and a campaign keeps the metrics of completed runs), or at
    the course's time limit; metrics are :func:`campaign_metrics`.
    """
    from functools import partial

    from rotorlab.campaign import Scenario as CampaignScenario
    from rotorlab.sim import RK4

    config = config_for(course_file, course_seed, settings)
    est = resolve_estimator(controller, estimator)
    reference = resolve_reference(config, reference)
    d = design_course_controllers(config, reference)
    sim_model, law, ref, sensors, _ = _closed_loop(config, d, controller, est, reference)
    # the time-optimal reference of the unloaded vehicle, computed when a run finishes
    # (only a finished run has a time ratio) and once per course (cached)
    optimum = partial(_optimum_time, config, d.model)
    dt = d.law_period(controller)
    return CampaignScenario(
        model=sim_model,
        law=law,
        t_final=round(config.course.time_limit / dt) * dt,
        dt_law=dt,
        metrics=partial(
            campaign_metrics,
            n_checkpoints=config.course.n_checkpoints,
            reference_time_s=optimum,
        ),
        integrator=RK4(dt=dt),
        sensors=sensors,
        actuators=[RotorSaturation(d.model)],
        reference=ref,
        stop=[
            CourseFinished(config.course, settle, status="completed"),
            *loss_guard(config.course, est, model=d.model, dt=dt),
        ],
    )


def _tilt_deg(x: np.ndarray) -> np.ndarray:
    """Tilt (deg) of the states ``x`` (N, 12): ``acos(cos φ cos θ)``, as TiltLimit's."""
    return np.degrees(np.arccos(np.clip(np.cos(x[:, 6]) * np.cos(x[:, 7]), -1.0, 1.0)))


def campaign_metrics(
    result: Any,
    *,
    n_checkpoints: int,
    reference_time_s: float | Callable[[], float] | None = None,
) -> dict[str, float]:
    """checkpoints_reached, finished (0/1), max_tilt_deg; total_time_s and time_ratio if
    finished.

    ``max_tilt_deg`` is over the course (up to the last checkpoint, as
    :func:`course_report`'s), or over the whole run when the course was not finished, so
    it does not depend on how long the run goes on after the finish. ``time_ratio`` is
    the course time over ``reference_time_s`` (the campaign's: the time-optimal reference
    of the unloaded vehicle, :func:`optimum_reference`, a lower bound whatever a run's
    payload, so slightly above the report's ratio, which plans for the loaded mass); a
    callable is called only when the run finished.
    """
    times = [e.t for e in result.events if e.kind == "checkpoint reached"]
    x = np.asarray(result.x)
    finished = len(times) == n_checkpoints
    if finished:
        x = x[np.asarray(result.t) <= times[-1] + 1e-9]
    tilt = _tilt_deg(x)
    out = {
        "checkpoints_reached": float(len(times)),
        "finished": float(finished),
        "max_tilt_deg": float(np.max(tilt)),
    }
    if finished:
        out["total_time_s"] = float(times[-1])
        if reference_time_s is not None:
            ref_t = reference_time_s() if callable(reference_time_s) else reference_time_s
            out["time_ratio"] = float(times[-1]) / float(ref_t)
    return out


# ---------------------------------------------------------------------------- report
def course_report(
    run: CourseRun,
    *,
    controller: str,
    estimator: str,
    reference: str,
    payload_kg: float,
    seed: int,
    settings: str | None = None,
) -> dict[str, Any]:
    """The report dict of one run (schema in :mod:`rotorlab.report.text`; ``settings``:
    the settings the configuration loaded, :func:`load_config`)."""
    res = run.result
    course = run.course
    model = run.model
    K = course.n_checkpoints
    times = [e.t for e in res.events if e.kind == "checkpoint reached"]
    n = len(times)
    seg = np.diff(np.concatenate([[0.0], times])).tolist()
    total = float(times[-1]) if n == K else None
    t = np.asarray(res.t)
    finish = total if total is not None else float(t[-1])
    # the numbers up to the finish, or up to the loss: a diverged run's last samples may
    # hold NaN (a non-finite state or command ends it), which no number below should carry
    upto = (
        (t <= finish + 1e-9) & np.isfinite(res.x).all(axis=1) & np.isfinite(res.u_cmd).all(axis=1)
    )
    x = np.asarray(res.x)[upto]
    tilt = _tilt_deg(x)
    fmax = model.params.max_rotor_thrust
    rotors = model.inputs_to_rotor_thrusts(np.asarray(res.u_cmd)[upto])
    # a rotor commanded at or beyond a limit (an allocated command sits exactly on it)
    sat = np.any((rotors <= 1e-9) | (rotors >= fmax - 1e-9), axis=1)
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    rms_est = None
    if res.estimates is not None:
        e = np.asarray(res.estimates)[upto][:, :3] - x[:, :3]
        rms_est = float(np.sqrt(np.mean(np.sum(e * e, axis=1))))
    ref_t = float(run.reference_path.total_time)
    length = course.length
    return {
        "schema": "rotorlab.course-report/1",
        "scenario": "quad-course",
        "course": course.name,
        "controller": controller,
        "estimator": estimator,
        "reference": reference,
        "payload_kg": float(payload_kg),
        "seed": int(seed),
        "checkpoints_reached": n,
        "checkpoints_total": K,
        "segment_times_s": [round(float(s), 6) for s in seg],
        "average_time_s": float(np.mean(seg)) if n else None,
        "total_time_s": total,
        "reference_time_s": ref_t,
        "reference_lower_bound_s": float(run.reference_path.lower_bound),
        "reference_gap_percent": float(run.reference_path.gap_percent),
        "time_ratio": None if total is None else total / ref_t,
        "planned_time_s": None if run.planned_path is None else run.planned_path.total_time,
        "course_length_m": length,
        "time_per_metre_s": None if total is None else total / length,
        "max_tilt_deg": float(np.max(tilt)),
        "peak_motor_command": float(np.max(rotors) / fmax),
        "saturation_fraction": float(np.mean(sat)),
        "time_in_saturation_s": float(np.sum(sat) * dt),
        "rms_estimate_error_m": rms_est,
        "plan_holds": int(run.plan_holds or 0),
        "outcome": f"{res.outcome.status}: {res.outcome.reason}",
        "loss": loss_of_control(res.outcome, n, K),
        "settings": settings,
    }


#: 004's printed average times per checkpoint (s) on its own (unprinted) course:
#: (controller, payload kg) -> (time, where 004 says it). Its LQR average is a bound.
PUBLISHED_AVERAGES_004 = {
    ("lqr", 0.0): (2.0, "sect. 2.1: 'within a two second average'"),
    ("lqi", 0.0): (4.46, "sect. 2.2"),
    ("lqi", 0.1): (4.6, "sect. 2.2"),
    ("lqg", 0.1): (3.357, "page 1, an observer-based run (sect. 2.3: 'almost no additional time')"),
}

#: The flights of :func:`published_comparison`: (controller, payload kg, settings).
COMPARISON_004 = (
    ("lqr", 0.0, "004"),
    ("lqi", 0.0, "004"),
    ("lqi", 0.1, "004"),
    ("lqg", 0.1, "004"),
    ("lqg", 0.1, "004-input-noise"),
)


def published_comparison(
    *, course_file: str | Path | None = None, seed: int = 0, flights: Any = COMPARISON_004
) -> dict[str, Any]:
    """004's comparison flown on our course: each flight of ``flights`` (controller,
    payload, settings; default :data:`COMPARISON_004`) on 004's step references, with
    its :func:`course_report` and 004's printed average beside it
    (:data:`PUBLISHED_AVERAGES_004`).

    004 prints no course, so beside the average time per checkpoint the table gives the
    time per metre of our path (course time / straight-line length) and each flight's
    average over that of 004's LQR (004: its printed averages over 2.0 s). Averages of
    unfinished flights are over the checkpoints reached. Returns a report dict (schema
    ``rotorlab.course-comparison-004/1``) with ``flights`` and a text ``table``.
    """
    rows = []
    designs: dict[str, tuple[QuadCourseConfig, CourseDesign]] = {}
    for controller, payload, settings in flights:
        if settings not in designs:
            cfg = config_for(course_file, None, settings)
            designs[settings] = (cfg, design_course_controllers(cfg, "steps"))
        cfg, d = designs[settings]
        est = resolve_estimator(controller, "auto")
        run = run_course(
            cfg,
            controller=controller,
            estimator=est,
            reference="steps",
            payload_kg=payload,
            seed=seed,
            design=d,
        )
        rep = course_report(
            run,
            controller=controller,
            estimator=est,
            reference="steps",
            payload_kg=payload,
            seed=seed,
            settings=settings,
        )
        printed = PUBLISHED_AVERAGES_004.get((controller, payload))
        rows.append(
            {
                "controller": controller,
                "payload_kg": payload,
                "settings": settings,
                "checkpoints_reached": rep["checkpoints_reached"],
                "checkpoints_total": rep["checkpoints_total"],
                "average_time_s": rep["average_time_s"],
                "time_per_metre_s": rep["time_per_metre_s"],
                "outcome": rep["outcome"],
                "published_average_s": None if printed is None else printed[0],
                "published_where": None if printed is None else printed[1],
            }
        )
    lqr = next((r for r in rows if r["controller"] == "lqr" and r["average_time_s"]), None)
    head = (
        f"{'flight':<40} {'reached':>7} {'s/checkpoint':>12} {'s/m':>6} {'/ LQR':>6}"
        f" {'004 s/checkpoint':>16} {'004 / LQR':>9}"
    )
    lines = [head]
    for r in rows:
        avg, spm, pub = r["average_time_s"], r["time_per_metre_s"], r["published_average_s"]
        name = f"{r['controller']}, {r['payload_kg']:g} kg, settings {r['settings']}"
        rel = avg / lqr["average_time_s"] if (avg and lqr) else None
        lines.append(
            f"{name:<40} {r['checkpoints_reached']:>5}/{r['checkpoints_total']}"
            + (f" {avg:>12.3f}" if avg else f" {'-':>12}")
            + (f" {spm:>6.3f}" if spm else f" {'-':>6}")
            + (f" {rel:>6.2f}" if rel else f" {'-':>6}")
            + (f" {pub:>16.3f} {pub / 2.0:>9.2f}" if pub else f" {'-':>16} {'-':>9}")
        )
    course = designs[flights[0][2]][0].course
    return {
        "schema": "rotorlab.course-comparison-004/1",
        "scenario": "quad-course",
        "course": course.name,
        "course_length_m": course.length,
        "reference": "steps",
        "seed": int(seed),
        "flights": rows,
        "table": "\n".join(lines) + "\n",
    }


def loss_of_control(outcome: Any, reached: int, total: int) -> dict[str, Any] | None:
    """How the vehicle was lost (:func:`loss_guard`), or None for a run that was not.

    ``kind`` is ``"tilt"``, ``"floor"``, ``"estimate"`` or ``"non-finite"``; ``t_s`` the
    time of the loss;
    ``checkpoints_reached`` and ``flying_to`` (1-based) where on the course it happened.
    """
    if outcome.status != "diverged":
        return None
    reason = str(outcome.reason)
    if reason.startswith("lost control: the tilt"):
        kind = "tilt"
    elif reason.startswith("state 'z'") and "lower bound" in reason:
        kind = "floor"
    elif reason.startswith("lost the estimate"):
        kind = "estimate"
    else:
        kind = "non-finite"
    return {
        "kind": kind,
        "t_s": float(outcome.t),
        "checkpoints_reached": int(reached),
        "flying_to": int(min(reached + 1, total)),
        "reason": reason,
    }


def write_outputs(run: CourseRun, report: dict[str, Any], out: Path, *, plots: bool) -> dict:
    """Write report.txt, report.json, trajectory.csv and (with plots) course.png to out."""
    from rotorlab.report import course_figure, format_report, write_json

    out.mkdir(parents=True, exist_ok=True)
    files = {
        "report_text": out / "report.txt",
        "report_json": out / "report.json",
        "trajectory_csv": out / "trajectory.csv",
    }
    # the filter's thrust_bias estimate takes the thrust's unit (N) by its name
    run.result.to_csv(files["trajectory_csv"])
    if plots:
        files["figure"] = out / "course.png"
        res = run.result
        ref_xyz = run.reference_path.sample(np.linspace(0.0, run.reference_path.total_time, 400))[0]
        paths: dict[str, Any] = {"time-optimal reference": ref_xyz}
        if run.planned_path is not None:
            paths["planned"] = run.planned_path.sample(
                np.linspace(0.0, run.planned_path.total_time, 400)
            )[0]
        x = np.asarray(res.x)
        course_figure(
            files["figure"],
            t=res.t,
            position=x[:, :3],
            angles=x[:, 6:9],
            rotor_thrusts=run.model.inputs_to_rotor_thrusts(np.asarray(res.u_cmd)),
            checkpoints=run.course.checkpoints,
            radii=run.course.radii,
            start=run.course.start,
            max_rotor_thrust=run.model.params.max_rotor_thrust,
            paths=paths,
            title=(
                f"quad-course: {report['controller']}, {report['reference']} reference, "
                f"payload {report['payload_kg']:g} kg"
            ),
        )
    report["files"] = {k: str(v) for k, v in files.items()}
    files["report_text"].write_text(format_report(report), encoding="utf-8")
    write_json(report, files["report_json"])
    return report


def _flag(name: str) -> Any:
    """The check of a boolean option (True or False; InvalidOptionError otherwise)."""

    def check(value: object) -> bool:
        if not isinstance(value, (bool, np.bool_)):
            raise InvalidOptionError(f"{name} must be True or False, got {value!r}.")
        return bool(value)

    return check


def _single_course(opts: dict[str, Any], verb: str) -> dict[str, Any]:
    """``opts``, refusing ``random_courses`` (a campaign's) for one flight."""
    if opts["random_courses"]:
        raise InvalidOptionError(
            f"random_courses draws a course per run of a campaign (montecarlo); {verb} flies "
            "one course: give --course-seed SEED to fly a generated course."
        )
    return opts


class QuadCourseScenario:
    """``quad-course``: 004's checkpoint course with lqr / lqi / lqg / esspc-hinf (module
    docstring)."""

    name = "quad-course"
    description = (
        "004's 7-checkpoint quadcopter course: LQR, LQI, LQG (Kalman) or 003's E-SSPC + "
        "H-inf cascade with an unknown payload, step or time-optimal planned reference"
    )

    @property
    def options(self) -> tuple[ScenarioOption, ...]:
        return (
            ScenarioOption(
                "controller",
                "lqg",
                "lqr, lqi, lqg (LQI + Kalman) or esspc-hinf (003's E-SSPC + H-inf cascade)",
                CONTROLLERS,
            ),
            ScenarioOption(
                "estimator",
                "auto",
                "auto, none (full state) or kalman (not for esspc-hinf)",
                ESTIMATORS,
            ),
            ScenarioOption(
                "reference",
                "auto",
                "steps (004) or planned; auto: the settings' (planned; --settings 004: steps)",
                ("auto", *REFERENCES),
            ),
            ScenarioOption(
                "settings",
                None,
                "settings loaded over the shipped TOML: 004 (004 as published: Tustin at "
                "0.05 s, its weights and linear Kalman filter, integrator and R units "
                "corrected), 004-literal (its LQI as printed), 004-input-noise (its "
                "manual filter), or a partial quad-course TOML file",
                check=check_settings,
            ),
            ScenarioOption("payload", None, "payload in kg (default from the TOML: 0.1)"),
            ScenarioOption("course", None, "course TOML file with a [course] table"),
            ScenarioOption(
                "course_seed",
                None,
                "fly the course planning.varied_course draws from this seed (0..2**52-1) "
                "in the course's volume instead of its checkpoints",
                check=check_course_seed,
            ),
            ScenarioOption(
                "random_courses",
                False,
                "montecarlo: each run draws a generated course of its own (its course_seed "
                "is stored with the run)",
                check=_flag("random_courses"),
            ),
        )

    def run(
        self,
        *,
        seed: int = 0,
        out: Path | None = None,
        plots: bool = True,
        progress: Any = None,
        **options: Any,
    ) -> dict[str, Any]:
        """Design, plan, fly and report; write files under ``out`` if given."""
        opts = _single_course(check_options(self, options), "run")
        seed, out, plots, progress = check_run(seed=seed, out=out, plots=plots, progress=progress)
        est = resolve_estimator(opts["controller"], opts["estimator"])
        note = progress if progress is not None else (lambda _msg: None)
        config = config_for(opts["course"], opts["course_seed"], opts["settings"])
        reference = resolve_reference(config, opts["reference"])
        payload = config.payload_kg if opts["payload"] is None else opts["payload"]
        check_payload(Quadrotor6DOF.preset(config.preset), payload)  # before any design
        note("design")
        design = design_course_controllers(config, reference)
        note("plan and fly")
        run = run_course(
            config,
            controller=opts["controller"],
            estimator=est,
            reference=reference,
            payload_kg=payload,
            seed=seed,
            design=design,
        )
        report = course_report(
            run,
            controller=opts["controller"],
            estimator=est,
            reference=reference,
            payload_kg=payload,
            seed=seed,
            settings=config.settings,
        )
        if out is not None:
            note("write report and figures")
            report = write_outputs(run, report, Path(out), plots=plots)
        return report

    def campaign(self, **options: Any) -> CampaignPlan:
        """Monte Carlo of the course: payload drawn in [0, payload] kg, noise per run.

        ``payload`` (default 0.1 kg) is the upper end of the uniform payload; the other
        options as for :meth:`run`. Each run ends 1 s after its last checkpoint (outcome
        "completed"), or at the course's time limit. With ``random_courses`` each run
        also draws a course seed (:class:`rotorlab.campaign.ScenarioSeeds`, after its
        payload, so the payloads equal those of the same campaign on one course) and
        flies :func:`generated_course` of it, in the course's volume: its own plan, design
        and stops, about 3-5 s per run on one core. The seed is stored with the run
        (``course_seed``); ``rotorlab run quad-course --course-seed SEED`` flies it again.
        """
        from rotorlab.campaign import ParameterSpread, ScenarioSeeds

        opts = check_options(self, options)
        if opts["random_courses"] and opts["course_seed"] is not None:
            raise InvalidOptionError(
                "random_courses draws a course per run; course_seed fixes one: give one of them."
            )
        payload = 0.1 if opts["payload"] is None else opts["payload"]
        resolve_estimator(opts["controller"], opts["estimator"])
        settings = opts["settings"]
        config = config_for(opts["course"], opts["course_seed"], settings)
        model = Quadrotor6DOF.preset(config.preset)
        check_payload(model, payload)
        c, ref = opts["controller"], resolve_reference(config, opts["reference"])
        spread = ParameterSpread(
            {},
            0.0,
            x0=model.hover_state(config.course.start).tolist(),
            u0=model.hover_input().tolist(),
            d_const_range={"m_payload": (0.0, payload)},
        )
        scenario_fn = partial(
            campaign_scenario,
            c,
            ref,
            opts["course"],
            opts["estimator"],
            course_seed=opts["course_seed"],
            settings=settings,
        )
        campaign_id = f"quad-course-{c}-{opts['estimator']}-{ref}-{payload:g}"
        if settings is not None:
            campaign_id += f"-settings-{Path(settings).stem}"
        varies = f"payload U[0, {payload:g}] kg, sensor noise per run"
        if opts["course_seed"] is not None:
            campaign_id += f"-course{opts['course_seed']}"
        if not opts["random_courses"]:
            return CampaignPlan(scenario_fn, spread, campaign_id, varies, success="finished")
        return CampaignPlan(
            scenario_fn=partial(
                campaign_scenario, c, ref, opts["course"], opts["estimator"], settings=settings
            ),
            distribution=ScenarioSeeds(
                spread,
                "course_seed",
                x0_of=partial(course_start_state, opts["course"], settings=settings),
            ),
            campaign_id=campaign_id + "-random-courses",
            varies=f"a generated course per run (planning.varied_course, its course_seed "
            f"stored), {varies}",
            success="finished",
        )

    def flight_law(self, *, seed: int = 0, **options: Any) -> FlightLaw:
        """The flight law of these options and one recorded flight (payload as for run)."""
        from rotorlab.errors import CapabilityError

        opts = _single_course(check_options(self, options), "codegen")
        seed = check_seed(seed)
        config = config_for(opts["course"], opts["course_seed"], opts["settings"])
        opts["reference"] = resolve_reference(config, opts["reference"])
        if opts["controller"] == "lqr" and opts["reference"] == "planned":
            raise CapabilityError(
                "the planned lqr is an LQR re-designed along the reference with rotor "
                "allocation; it has no C generator (it needs a Jacobian and Riccati step on "
                "board): generate 'lqg' or 'lqi', or 'lqr' with --reference steps."
            )
        est = resolve_estimator(opts["controller"], opts["estimator"])
        payload = config.payload_kg if opts["payload"] is None else opts["payload"]
        check_payload(Quadrotor6DOF.preset(config.preset), payload)  # before any design
        design = design_course_controllers(config, opts["reference"])
        fly = partial(
            _fly_report,
            config,
            controller=opts["controller"],
            estimator=est,
            reference=opts["reference"],
            payload_kg=payload,
            seed=seed,
            design=design,
        )
        run = run_course(
            config,
            controller=opts["controller"],
            estimator=est,
            reference=opts["reference"],
            payload_kg=payload,
            seed=seed,
            design=design,
        )
        law = design.law(opts["controller"], est, design.model.hover_state(config.course.start))
        return FlightLaw(
            law=law,
            name=opts["controller"],
            y=np.asarray(run.result.y),
            r=np.asarray(run.result.r),
            report=_course_metrics(run, opts["controller"], est, opts["reference"], payload, seed),
            fly=fly,
        )


def _course_metrics(
    run: CourseRun, controller: str, estimator: str, reference: str, payload: float, seed: int
) -> dict[str, Any]:
    return course_report(
        run,
        controller=controller,
        estimator=estimator,
        reference=reference,
        payload_kg=payload,
        seed=seed,
    )


def _fly_report(config: QuadCourseConfig, law: Any, **kwargs: Any) -> dict[str, Any]:
    """One flight of ``law`` with the run_course settings ``kwargs``, as its report."""
    run = run_course(config, law=law, **kwargs)
    k = kwargs
    return _course_metrics(
        run, k["controller"], k["estimator"], k["reference"], k["payload_kg"], k["seed"]
    )


QUAD_COURSE = register(QuadCourseScenario())
