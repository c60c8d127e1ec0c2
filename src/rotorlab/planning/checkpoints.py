"""The checkpoint course as a reference generator, and the stop rule "course finished".

:class:`CheckpointReference` turns a :class:`~rotorlab.planning.Course` into the stateful
reference ``r = (x_ref (12), u_ref (4))`` of a quadrotor law (the ``Reference`` protocol of
:mod:`rotorlab.sim.reference`: ``init() -> s``, ``step(s, t, x) -> (r, s', events)``):
either 004's steps to the next checkpoint or a planned path
(:func:`~rotorlab.planning.plan_smoothed`) fed forward through the flatness map
:meth:`~rotorlab.models.Quadrotor6DOF.flat_state_input`. :class:`CourseFinished` is the
matching stop condition (single runs and batches).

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
from rotorlab.sim.stop import StopCondition

__all__ = [
    "MODES",
    "BoundCourseFinished",
    "CheckpointReference",
    "CourseFinished",
    "CourseProgress",
    "RefState",
    "smoothed_reference",
]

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

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled reference (:func:`rotorlab.planning.kernels.checkpoint_reference_step`).

        Same steps, plan clock, holds, planned path and flatness map as :meth:`step`, and
        the same events (run by run). A re-plan calls ``replan`` back in Python (numba's
        ``objmode``) and flies the new plan compiled. No kernel (a sentence saying why)
        when two consecutive checkpoints' spheres overlap: a run could reach both in one
        sample, two events, and the compiled loop records one reference event per run
        and sample.

        As :meth:`step`, the kernel goes on stepping (and re-planning) the runs of a batch
        that have ended; the NumPy loop keeps their later events (a plan hold of a run
        stopped before its checkpoint), the compiled loop drops a run's events after
        its end.
        """
        from numba import typed, types

        from rotorlab.planning import kernels as pk
        from rotorlab.sim.kernels import Kernel, readonly, state_rows

        cps = np.asarray(self.course.checkpoints, dtype=float)
        radii = np.asarray(self.course.radii, dtype=float)
        K = cps.shape[0]
        gaps = np.linalg.norm(np.diff(cps, axis=0), axis=-1)
        if np.any(gaps <= radii[:-1] + radii[1:]):
            return "consecutive checkpoints overlap (two events in one sample)"
        tables = typed.List.empty_list(types.float64[:, ::1])
        metas = typed.List.empty_list(types.float64[::1])
        if self.plan is not None:
            tab, meta = pk.pack_plan(self.plan)
            tables.append(tab)
            metas.append(meta)
        prm = tuple(float(v) for v in self.model.kernel_params())
        s0 = self.init()
        state = [s0.target, s0.clock, s0.t_last, s0.holds, -1.0, s0.first]
        data = (
            readonly(cps),
            readonly(radii),
            self.mode == "planned",
            self.replan is not None,
            readonly(self.Nx),
            readonly(self.u_eq),
            readonly(self.Nu),
            prm,
            tables,
            metas,
            pk.register_reference(self),
        )
        return Kernel(
            functions={"step": "rotorlab.planning.kernels:checkpoint_reference_step"},
            data=data,
            state=state_rows(ctx.n_runs, np.asarray(state, dtype=float)),
            label="CheckpointReference",
            info={"event": pk.event_of(K)},
        )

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

    def replan_from(self, x: np.ndarray, j: int) -> Any:
        """``replan`` from the state ``x`` to the checkpoints ``j..``, or None.

        None when there is no ``replan``, when it finds no feasible plan (DomainError), or
        when the position or velocity is not finite (a diverged run: its run is over, and
        a plan from NaN means nothing). The NumPy reference and its compiled kernel both
        re-plan through this method.
        """
        if self.replan is None or not np.all(np.isfinite(x[:6])):
            return None
        cps = np.asarray(self.course.checkpoints)
        radii = np.asarray(self.course.radii)
        try:
            return self.replan(x[:3], x[3:6], cps[j:], radii[j:])
        except DomainError:
            return None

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
                stopping = self.replan_from(x, K - 1)
                if stopping is None:
                    plan, first = None, K + 1  # no stopping plan: the step below
                else:
                    plan, first, clock = stopping, K, 0.0
            if first == K:
                assert plan is not None  # first == K only with a stopping plan
                xr, ur = smoothed_reference(plan, clock, self.model, plan.smoothing)
                return np.concatenate([xr, ur]), RefState(i, clock, t, holds, plan, first), events
        if self.mode == "steps" or i >= K:
            c = cps[min(i, K - 1)]
            return self._step_to(c), RefState(i, clock, t, holds, plan, first), events
        if clock > ends[i - first] and self.replan is not None:
            new = self.replan_from(x, i)  # None: fall back to the step hold below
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


class CourseProgress(NamedTuple):
    """State of :class:`CourseFinished` per run (arrays of the batch shape, ``()`` for one
    run): the next checkpoint (0-based; ``K`` once all are reached) and the time the last
    checkpoint was reached (NaN until then)."""

    target: np.ndarray
    done_at: np.ndarray


@dataclass(frozen=True, eq=False)
class CourseFinished(StopCondition):
    """Stop condition: the run ends ``settle`` s after it reached the course's last checkpoint.

    Works for a single run and for a batch (``x`` of shape ``(N, n)``): each run follows
    the checkpoints on its own, with the rule of :class:`CheckpointReference` (in order,
    within the radius, several in one sample if the vehicle is inside them all).

    The stop-condition protocol sees only ``(t, x, u)``, so progress along the course is
    state, kept explicit: :meth:`init` and the pure :meth:`advance` define it, and
    :meth:`bind` returns a :class:`BoundCourseFinished` holding a fresh
    :class:`CourseProgress` (``simulate`` binds its stop conditions once per call, so
    every simulated run or batch starts from checkpoint 0).

    Parameters
    ----------
    course : Course
    settle : float
        Seconds to keep flying after the last checkpoint (>= 0).
    status : {"stopped", "completed"}
        Outcome of a finished run. ``"stopped"`` (default) marks the early end;
        ``"completed"`` says the run did all its scenario asks (a campaign then keeps its
        metrics, which it stores for completed runs only).
    reason_text : str
        Start of the outcome reason (``"<reason_text> at t = ... s"``).
    """

    course: Course
    settle: float = 1.0
    status: str = "stopped"
    reason_text: str = "course finished"

    def __post_init__(self) -> None:
        if not isinstance(self.course, Course):
            raise InvalidOptionError(
                f"CourseFinished needs a Course, got {type(self.course).__name__}."
            )
        s = self.settle
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not s >= 0.0:
            raise InvalidOptionError(f"CourseFinished settle must be a number >= 0 s, got {s!r}.")
        if not np.isfinite(s):
            raise InvalidOptionError(f"CourseFinished settle must be finite, got {s!r}.")
        if self.status not in ("stopped", "completed"):
            raise InvalidOptionError(
                f"CourseFinished status must be 'stopped' or 'completed', got {self.status!r}."
            )

    def init(self, batch_shape: tuple[int, ...] = ()) -> CourseProgress:
        """Progress before the first sample: target checkpoint 0, not done."""
        return CourseProgress(
            np.zeros(batch_shape, dtype=np.int64), np.full(batch_shape, np.nan, dtype=float)
        )

    def advance(self, state: CourseProgress, t: float, x: np.ndarray) -> CourseProgress:
        """Progress after the sample ``(t, x)`` (pure: ``state`` is not changed)."""
        cps = np.asarray(self.course.checkpoints, dtype=float)
        radii = np.asarray(self.course.radii, dtype=float)
        K = cps.shape[0]
        pos = np.asarray(x, dtype=float)[..., :3]
        target = np.array(state.target, dtype=np.int64, copy=True)
        for _ in range(K):  # at most K checkpoints can be passed in one sample
            going = target < K
            if not going.any():
                break
            j = np.minimum(target, K - 1)
            inside = np.linalg.norm(pos - cps[j], axis=-1) <= radii[j]
            step = going & inside
            if not step.any():
                break
            target = target + step
        done_at = np.where((target >= K) & np.isnan(state.done_at), t, state.done_at)
        return CourseProgress(target, np.asarray(done_at, dtype=float))

    def finished(self, state: CourseProgress, t: float) -> np.ndarray:
        """Runs that reached the last checkpoint at least ``settle`` s before ``t``."""
        with np.errstate(invalid="ignore"):
            return np.asarray(~np.isnan(state.done_at) & (t >= state.done_at + self.settle - 1e-9))

    def bind(self, model: Any) -> BoundCourseFinished:
        return BoundCourseFinished(self)

    def check(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Refused (TypeError): the progress lives in the bound form, :meth:`bind`."""
        raise TypeError(
            "CourseFinished keeps the course progress in its bound form: call bind(model) "
            "and check the result (simulate does this)."
        )

    def reason(self, t: float, x: np.ndarray, u: np.ndarray, i: int | None) -> str:
        """``reason_text`` and ``t``."""
        return f"{self.reason_text} at t = {t:g} s"


class BoundCourseFinished(StopCondition):
    """:class:`CourseFinished` bound for one simulation: its :class:`CourseProgress`.

    ``check`` advances ``progress`` (the explicit per-run state; None before the first
    sample). A sample earlier than the last one, or a different batch shape, starts a
    new simulation from :meth:`CourseFinished.init`, so a bound condition reused for
    another run does not carry the previous run's progress.
    """

    def __init__(self, condition: CourseFinished) -> None:
        self.condition = condition
        self.status = condition.status
        self.progress: CourseProgress | None = None
        self._t_last = -np.inf

    def check(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        c = self.condition
        shape = np.shape(x)[:-1]
        state = self.progress
        if state is None or t < self._t_last or state.target.shape != shape:
            state = c.init(shape)
        self.progress = c.advance(state, t, x)
        self._t_last = t
        return c.finished(self.progress, t)

    def reason(self, t: float, x: np.ndarray, u: np.ndarray, i: int | None) -> str:
        return self.condition.reason(t, x, u, i)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled check (:func:`rotorlab.planning.kernels.course_finished`): the
        progress of a fresh :meth:`CourseFinished.init` for the batch, advanced in place."""
        from rotorlab.sim.kernels import Kernel, readonly

        c = self.condition
        return Kernel(
            functions={"check": "rotorlab.planning.kernels:course_finished"},
            data=(
                readonly(np.asarray(c.course.checkpoints, dtype=float)),
                readonly(np.asarray(c.course.radii, dtype=float)),
                float(c.settle),
                np.zeros(ctx.n_runs, dtype=np.int64),
                np.full(ctx.n_runs, np.nan),
            ),
            state=np.zeros((ctx.n_runs, 0)),
            label="CourseFinished",
        )
