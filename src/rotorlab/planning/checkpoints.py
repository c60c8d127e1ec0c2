"""The checkpoint course as a reference generator, and the stop rule "course finished".

:class:`CheckpointReference` turns a :class:`~rotorlab.planning.Course` into the stateful
reference ``r = (x_ref (12), u_ref (4))`` of a quadrotor law (the ``Reference`` protocol of
:mod:`rotorlab.sim.reference`: ``init() -> s``, ``step(s, t, x) -> (r, s', events)``):
either 004's steps to the next checkpoint or a planned path
(:func:`~rotorlab.planning.plan_smoothed`) fed forward through the flatness map
:meth:`~rotorlab.models.Quadrotor6DOF.flat_state_input`. :func:`course_finished` is the
matching stop predicate for :class:`rotorlab.sim.Predicate`.

Units: m, s, rad; the reference input in the model's units (N, N m).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from rotorlab.errors import DomainError, InvalidOptionError
from rotorlab.models import Quadrotor6DOF
from rotorlab.planning.course import Course
from rotorlab.planning.point_mass import PlannedPath
from rotorlab.sim.result import Event

__all__ = ["MODES", "CheckpointReference", "RefState", "course_finished", "smoothed_reference"]

#: The reference modes: 004's steps to the next checkpoint, or a planned path.
MODES = ("steps", "planned")


def smoothed_reference(
    plan: PlannedPath, t: float, model: Quadrotor6DOF, window: float
) -> tuple[np.ndarray, np.ndarray]:
    """Flatness reference of the plan smoothed by a triangular kernel of half-width
    ``window`` s (:meth:`PlannedPath.smoothed`, exact).

    The smoothing turns the plan's acceleration steps into C¹ ramps (an attitude
    reference with continuous body rates and bounded torques); its jerk and snap feed
    :meth:`~rotorlab.models.Quadrotor6DOF.flat_state_input`'s rates and torques.
    ``window = 0`` gives the unsmoothed map with zero rates and torques.
    """
    if window <= 0.0:
        p, v, a = plan.sample(t)
        return model.flat_state_input(p, v, a)
    p, v, a, j, s = plan.smoothed(t, window)
    return model.flat_state_input(p, v, a, j, s)


class RefState(NamedTuple):
    """State of :class:`CheckpointReference`: next checkpoint (0-based), plan clock, last t,
    plan holds so far; after a re-plan, the new plan and the checkpoint its first segment
    ends at (``plan = None``: the reference's own plan, from checkpoint 0)."""

    target: int
    clock: float
    t_last: float
    holds: int
    plan: PlannedPath | None = None
    first: int = 0


@dataclass(frozen=True, eq=False)
class CheckpointReference:
    """The course as a stateful reference ``r = (x_ref (12), u_ref (4))``.

    ``steps``: ``x_ref = Nx c_i``, ``u_ref = u_eq + Nu c_i`` for the current checkpoint
    c_i (004 eq. 10-11). ``planned``: the planned path sampled at the plan clock, through
    :meth:`~rotorlab.models.Quadrotor6DOF.flat_state_input`. The plan clock runs with t, but
    stops at the end of segment i while checkpoint i is not yet reached; the reference is
    then a step to c_i (counted in ``RefState.holds``) until the vehicle reaches it, and
    the clock resumes.
    With ``replan`` (a function ``(p, v, checkpoints, radii) -> PlannedPath``), a miss
    instead re-plans from the vehicle's position and velocity through the remaining
    checkpoints and follows the new plan from its start: a step from speed (or a plan
    resumed at its own speed from rest) saturates the rotors and can flip the vehicle.
    Once the last checkpoint is reached (the plan may pass it at speed), it re-plans a
    stop on it (``RefState.first = K``) instead of the step. Each plan is flown smoothed
    by its own ``PlannedPath.smoothing`` (:func:`smoothed_reference`) and the first
    plan's clock starts at ``-lead_in`` s (before 0 the plan rests at the start), so the
    attitude reference ramps up from hover.

    A checkpoint counts as reached when the true position is within its radius; an
    Event("checkpoint reached") is emitted and the next one becomes the target.
    """

    course: Course
    mode: str
    model: Quadrotor6DOF
    u_eq: np.ndarray
    Nx: np.ndarray
    Nu: np.ndarray
    plan: PlannedPath | None = None
    replan: Any = None
    lead_in: float = 0.0
    _ends: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise InvalidOptionError(f"reference must be one of {MODES}, got {self.mode!r}.")
        if self.mode == "planned" and self.plan is None:
            raise InvalidOptionError("the 'planned' reference needs a plan (PlannedPath).")
        ends = np.zeros(0) if self.plan is None else np.asarray(self.plan.segment_end_times, float)
        object.__setattr__(self, "_ends", ends)

    @property
    def size(self) -> int:
        return 16

    def init(self) -> RefState:
        return RefState(0, -float(self.lead_in), 0.0, 0)

    def _step_to(self, c: np.ndarray) -> np.ndarray:
        return np.concatenate([self.Nx @ c, self.u_eq + self.Nu @ c])

    def step(self, state: Any, t: float, x: np.ndarray) -> tuple[np.ndarray, Any, list]:
        """Reference at ``t`` for the true state ``x`` (n,) or a batch (N, n).

        For a batch the state is a tuple of per-run :class:`RefState` (``init`` gives one
        that every run starts from) and the events carry their run index.
        """
        xs = np.asarray(x)
        if xs.ndim == 1:
            return self._step1(state, t, xs, None)
        states = state if isinstance(state, tuple) and not isinstance(state, RefState) else None
        rs, new, events = [], [], []
        for k in range(xs.shape[0]):
            sk = state if states is None else states[k]
            r, s1, ev = self._step1(sk, t, xs[k], k)
            rs.append(r)
            new.append(s1)
            events.extend(ev)
        return np.stack(rs), tuple(new), events

    def _step1(
        self, state: RefState, t: float, x: np.ndarray, run: int | None
    ) -> tuple[np.ndarray, RefState, list]:
        cps = np.asarray(self.course.checkpoints)
        radii = np.asarray(self.course.radii)
        K = cps.shape[0]
        i, clock, t_last, holds, plan, first = state
        ends = self._ends if plan is None else np.asarray(plan.segment_end_times)
        events: list[Event] = []
        clock = clock + (t - t_last)
        while i < K and np.linalg.norm(x[:3] - cps[i]) <= radii[i]:
            events.append(Event(t, "checkpoint reached", f"checkpoint {i + 1} of {K}", run))
            if self.mode == "planned" and clock > ends[i - first]:
                clock = float(ends[i - first])  # resume the plan where it stopped
            i += 1
        if self.mode == "planned" and i >= K and self.replan is not None:
            if first < K:  # course done: brake to rest on the last checkpoint (first = K)
                try:
                    plan, first, clock = (
                        self.replan(x[:3], x[3:6], cps[K - 1 :], radii[K - 1 :]),
                        K,
                        0.0,
                    )
                except DomainError:
                    plan, first = None, K + 1  # no stopping plan: the step below
            if first == K:
                assert plan is not None  # first == K only with a stopping plan
                xr, ur = smoothed_reference(plan, clock, self.model, plan.smoothing)
                return np.concatenate([xr, ur]), RefState(i, clock, t, holds, plan, first), events
        if self.mode == "steps" or i >= K:
            c = cps[min(i, K - 1)]
            return self._step_to(c), RefState(i, clock, t, holds, plan, first), events
        if clock > ends[i - first] and self.replan is not None:
            new = None
            try:
                new = self.replan(x[:3], x[3:6], cps[i:], radii[i:])
            except DomainError:
                new = None  # no feasible re-plan: fall back to the step hold below
            if new is not None:
                holds += 1
                events.append(Event(t, "plan hold", f"checkpoint {i + 1} missed; re-planned", run))
                plan, first, clock = new, i, 0.0
                ends = np.asarray(plan.segment_end_times)
        if clock > ends[i - first]:
            if clock - (t - t_last) <= ends[i - first]:
                holds += 1
                events.append(
                    Event(
                        t,
                        "plan hold",
                        f"checkpoint {i + 1} missed by the plan; stepping to it",
                        run,
                    )
                )
            clock_hold = float(ends[i - first]) + 1e-12
            return self._step_to(cps[i]), RefState(i, clock_hold, t, holds, plan, first), events
        path = self.plan if plan is None else plan
        assert path is not None  # the planned mode always has a plan (__post_init__)
        xr, ur = smoothed_reference(path, clock, self.model, path.smoothing)
        return np.concatenate([xr, ur]), RefState(i, clock, t, holds, plan, first), events


def course_finished(course: Course, settle: float) -> Any:
    """Stop predicate ``fn(t, x, u)``: true ``settle`` s after the last checkpoint.

    The stop-condition protocol sees only (t, x, u), so this closure follows the
    checkpoints itself, with the same rule as :class:`CheckpointReference` (in order,
    within the radius); it is made fresh for each run and called once per law sample.
    """
    cps = np.asarray(course.checkpoints)
    radii = np.asarray(course.radii)
    target = [0]
    done_at: list[float] = []

    def fn(t: float, x: np.ndarray, u: np.ndarray) -> bool:
        i = target[0]
        while i < cps.shape[0] and np.linalg.norm(x[:3] - cps[i]) <= radii[i]:
            i += 1
        target[0] = i
        if i >= cps.shape[0] and not done_at:
            done_at.append(t)
        return bool(done_at) and t >= done_at[0] + settle - 1e-9

    return fn
