"""Output feedback: a controller fed by a state estimator (separation principle, 000).

One step at time k, for measurement y[k] and reference r[k] (the optional parts in
brackets; each is a field of :class:`OutputFeedback`)::

    y_e  = y[measured] [- y_eq]                       (measurement subset, deviation)
    x̂    = [x_eq +] estimator.estimate(s_est, y_e)    (x̂[k|k-1] or x̂[k|k])
    v, s_ctl' = controller.step(s_ctl, x̂, r)
    u    = [sat_[u_min, u_max]] (v [+ Nu r])           (feedforward, command limits)
    u_a  = [applied.saturate] (u) [- u_eq]             (the command that reaches the plant)
    s_est' = estimator.predict(s_est, y_e, u_a)        (advance to k+1 with the applied u)

The operating point ``(x_eq, u_eq, y_eq)`` lets an estimator designed on the deviation
model of a linearization run beside a controller that acts on absolute states: the
estimator sees ``y - y_eq`` and ``u - u_eq`` and its estimate is shifted by ``x_eq``.
``applied`` (an actuator with a memoryless ``saturate``, e.g.
:class:`rotorlab.sim.actuators.Saturation` or :class:`~rotorlab.sim.actuators.RotorSaturation`)
feeds the estimator the command the plant actually receives when an actuator limits the
command downstream, without limiting the command the law returns (a saturated LQR whose
plant clips); ``u_min``/``u_max`` limit the returned command itself.

With a predictor-form estimator u[k] depends on y[k] only through the state, so there
is no algebraic loop. With a current-form estimator x̂[k|k] uses y[k]; when the
estimator's D is nonzero it would also need u[k], which needs x̂[k|k]: that loop is not
solved here, and the composition raises DomainError at construction. Use the predictor
form, or model the plant with D = 0 on the fed-back measurements (e.g. measure
y - D u).

With the predictor form, ``command(s, None, r)`` gives u[k] before y[k] is known, which a
simulator needs when the plant itself has D != 0 (y[k] = C x + D u[k]).

Sign conventions (docs/conventions.md): the controller's ``u = u_eq - K (x - x_eq)``
(A - B K closed loop), the estimator's error dynamics A - L C.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError, DomainError, InvalidOptionError
from rotorlab.laws.base import Controller, Estimator, limits, matrix, ro, vec_or_default

__all__ = ["OutputFeedback", "OutputFeedbackState"]


class OutputFeedbackState(NamedTuple):
    """State of :class:`OutputFeedback`: (estimator state, controller state)."""

    estimator: Any
    controller: Any


@dataclass(frozen=True, eq=False)
class OutputFeedback:
    """A controller acting on the estimate of an estimator; itself a Controller.

    Parameters
    ----------
    controller : Controller
        Maps (x̂, r) to u; its ``nin`` must equal the estimator's ``nstates`` and its
        ``nout`` the estimator's ``ninputs``.
    estimator : Estimator
        Maps (y, u) to x̂; ``estimate_needs_u`` must be False (module docstring).
    integrate : {"estimate", "measurement"}
        For a controller with integrators (:class:`~rotorlab.laws.IntegralStateFeedback`,
        :class:`~rotorlab.laws.TrackingIntegral`): ``"estimate"`` (default) integrates the
        tracked outputs predicted from x̂; ``"measurement"`` integrates the measured ones,
        ``z+ = z + r - y_s`` with y_s taken from y (000's separation-principle law), which
        also rejects constant disturbances the estimator does not model. Needs a
        controller with ``step_measured`` and ``measured_index``.
    x_eq, u_eq, y_eq : array_like, optional
        Operating point of an estimator built on deviations (module docstring): states
        (nstates,), commands (nout,), measurements (the estimator's noutputs,). Each
        defaults to no shift.
    feedforward : (nout, nref) array_like, optional
        ``Nu``: ``u = v + Nu r`` after the controller (e.g. 001's ``P r`` beside an LQI).
    u_min, u_max : scalar or (nout,) array_like, optional
        Limits of the returned command (after the feedforward).
    applied : actuator with ``saturate(u) -> u``, optional
        The estimator is fed ``applied.saturate(u)`` (the command the plant receives).
    measured : sequence of int, optional
        The entries of y used (estimator and measured integrators); ``ny`` is then the
        size of the full measurement (default ``max(measured) + 1``).
    """

    controller: Controller
    estimator: Estimator
    integrate: str = "estimate"
    x_eq: ArrayLike | None = None
    u_eq: ArrayLike | None = None
    y_eq: ArrayLike | None = None
    feedforward: ArrayLike | None = None
    u_min: ArrayLike | None = None
    u_max: ArrayLike | None = None
    applied: Any = None
    measured: Sequence[int] | None = None
    ny: int | None = None
    _NuT: np.ndarray | None = field(init=False, repr=False)
    _lo: np.ndarray = field(init=False, repr=False)
    _hi: np.ndarray = field(init=False, repr=False)
    _sat: bool = field(init=False, repr=False)
    _idx: list[int] | None = field(init=False, repr=False)

    def __post_init__(self) -> None:
        c, e = self.controller, self.estimator
        set_ = object.__setattr__
        if not isinstance(c, Controller):
            raise TypeError(f"controller must follow the Controller protocol, got {type(c)}.")
        if not isinstance(e, Estimator):
            raise TypeError(f"estimator must follow the Estimator protocol, got {type(e)}.")
        if c.nin != e.nstates:
            raise DimensionError(
                f"the controller feeds back {c.nin} states but the estimator estimates "
                f"{e.nstates}; give the controller a gain of matching width (pad augmented "
                "states such as bias estimates with zero columns)."
            )
        if c.nout != e.ninputs:
            raise DimensionError(
                f"the controller outputs {c.nout} commands but the estimator's model has "
                f"{e.ninputs} inputs."
            )
        self._check_integrate()
        if e.estimate_needs_u:
            raise DomainError(
                "a current-form estimator with D != 0 makes an algebraic loop (x̂[k|k] needs "
                "u[k], which needs x̂[k|k]); use form='predictor', or a model with D = 0 on "
                "the fed-back measurements."
            )
        for name, size in (("x_eq", e.nstates), ("u_eq", c.nout), ("y_eq", e.noutputs)):
            if getattr(self, name) is not None:
                set_(self, name, vec_or_default(name, getattr(self, name), size))
        if self.feedforward is None:
            set_(self, "_NuT", None)
        else:
            Nu = matrix("feedforward", self.feedforward, (c.nout, c.nref))
            set_(self, "feedforward", Nu)
            set_(self, "_NuT", ro(Nu.T))
        lo, hi, sat = limits(self.u_min, self.u_max, c.nout)
        set_(self, "_lo", lo)
        set_(self, "_hi", hi)
        set_(self, "_sat", sat)
        if self.applied is not None and not callable(getattr(self.applied, "saturate", None)):
            raise InvalidOptionError(
                f"applied must be a memoryless actuator with saturate(u) (Saturation, "
                f"RotorSaturation), got {type(self.applied).__name__}."
            )
        self._check_measured()

    def _check_integrate(self) -> None:
        c, e = self.controller, self.estimator
        if self.integrate not in ("estimate", "measurement"):
            raise InvalidOptionError(
                f"integrate must be 'estimate' or 'measurement', got {self.integrate!r}."
            )
        if self.integrate == "measurement":
            idx = getattr(c, "measured_index", None)
            if not hasattr(c, "step_measured") or idx is None:
                raise InvalidOptionError(
                    "integrate='measurement' needs a controller that integrates measured "
                    "outputs (IntegralStateFeedback with measured_index, e.g. from "
                    "IntegralStateFeedback.from_system, or TrackingIntegral)."
                )
            if max(idx) >= e.noutputs:
                raise DimensionError(
                    f"measured_index {tuple(idx)} points past the estimator's {e.noutputs} "
                    "measurements."
                )

    def _check_measured(self) -> None:
        set_ = object.__setattr__
        p = self.estimator.noutputs
        if self.measured is None:
            if self.ny is not None and int(self.ny) != p:
                raise DimensionError(
                    f"ny = {self.ny} but the estimator takes {p} measurements; give "
                    "measured=(...) to use a subset of y."
                )
            set_(self, "_idx", None)
            return
        idx = [int(i) for i in self.measured]
        if len(idx) != p:
            raise DimensionError(
                f"measured selects {len(idx)} entries of y but the estimator takes {p}."
            )
        ny = max(idx) + 1 if self.ny is None else int(self.ny)
        if min(idx) < 0 or max(idx) >= ny:
            raise DimensionError(f"measured {tuple(idx)} must index a y of {ny} entries.")
        set_(self, "measured", tuple(idx))
        set_(self, "ny", ny)
        set_(self, "_idx", idx)

    @property
    def is_plain(self) -> bool:
        """True without operating point, feedforward, limits, applied map or subset."""
        return (
            self.x_eq is None
            and self.u_eq is None
            and self.y_eq is None
            and self._NuT is None
            and not self._sat
            and self.applied is None
            and self._idx is None
        )

    @property
    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(u_min, u_max) of the returned command (±inf where none)."""
        return self._lo, self._hi

    @property
    def nin(self) -> int:
        """Number of measurements y."""
        return self.estimator.noutputs if self.ny is None else int(self.ny)

    @property
    def nref(self) -> int:
        """Number of references."""
        return self.controller.nref

    @property
    def nout(self) -> int:
        """Number of commands."""
        return self.controller.nout

    def init(
        self, estimator_state: Any = None, controller_state: Any = None
    ) -> OutputFeedbackState:
        """Initial states (defaults: each part's ``init()``)."""
        es = self.estimator.init() if estimator_state is None else estimator_state
        cs = self.controller.init() if controller_state is None else controller_state
        return OutputFeedbackState(es, cs)

    def estimate_of(self, state: OutputFeedbackState) -> np.ndarray:
        """The estimator's recorded estimate (``estimate_of``), shifted by ``x_eq``."""
        xh = np.asarray(self.estimator.estimate_of(state.estimator))
        if self.x_eq is None:
            return xh
        n = self.estimator.nstates
        x_eq = np.asarray(self.x_eq)
        if xh.shape[-1] == n:
            return x_eq + xh
        return np.concatenate([x_eq + xh[..., :n], xh[..., n:]], axis=-1)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled composition: the estimator's and the controller's kernels in the
        order of :meth:`step` (template :data:`_KERNEL`, children estimator, controller and
        the ``applied`` actuator's ``saturate``)."""
        from rotorlab.sim.kernels import Kernel, kernel_of, readonly

        kids = [
            kernel_of(self.estimator, ctx, "estimator"),
            kernel_of(self.controller, ctx, "controller"),
        ]
        if self.applied is not None:
            kids.append(kernel_of(self.applied, ctx, "applied actuator"))
        for k in kids:
            if isinstance(k, str):
                return k
        est, ctl = kids[0], kids[1]
        measured = self.integrate == "measurement"
        if measured and "step_measured" not in ctl.functions:
            return "its controller has no compiled step_measured"
        n, m, q = self.estimator.nstates, self.nout, self.nref
        pe = self.estimator.noutputs
        ne = est.n_state
        zeros = np.zeros
        data = (
            readonly(zeros(n) if self.x_eq is None else self.x_eq),
            self.x_eq is not None,
            readonly(zeros(m) if self.u_eq is None else self.u_eq),
            self.u_eq is not None,
            readonly(zeros(pe) if self.y_eq is None else self.y_eq),
            self.y_eq is not None,
            readonly(zeros((q, m)) if self._NuT is None else self._NuT),
            self._NuT is not None,
            self._lo,
            self._hi,
            bool(self._sat),
            readonly(range(pe) if self._idx is None else self._idx, np.int64),
        )
        ctl_call = (
            "{c1.step_measured}(p[2], Sc, XH, R, YS, U)"
            if measured
            else "{c1.step}(p[2], Sc, XH, R, U)"
        )
        applied = "{c2.saturate}(p[3], U, UA)" if self.applied is not None else _COPY
        template = (
            _KERNEL.replace("@NE@", str(ne))
            .replace("@NS@", str(ne + ctl.n_state))
            .replace("@N@", str(n))
            .replace("@CTL@", ctl_call)
            .replace("@APPLIED@", applied)
        )
        record = _RECORD.replace("@NE@", str(ne))
        return Kernel(
            functions={"step": template, "estimate": record},
            data=data,
            state=np.concatenate([est.state, ctl.state], axis=1),
            children=tuple(kids),  # type: ignore[arg-type]
            label="OutputFeedback",
        )

    @property
    def command_needs_y(self) -> bool:
        """False for a predictor-form estimator: u[k] does not depend on y[k]."""
        return self.estimator.form != "predictor"

    def _y(self, y: np.ndarray) -> np.ndarray:
        ys = y if self._idx is None else y[..., self._idx]
        return ys if self.y_eq is None else ys - self.y_eq

    def _xhat(self, state: OutputFeedbackState, ye: np.ndarray | None) -> np.ndarray:
        xh = self.estimator.estimate(state.estimator, ye)  # type: ignore[arg-type]
        return xh if self.x_eq is None else self.x_eq + xh

    def _shape(self, v: np.ndarray, r: np.ndarray) -> np.ndarray:
        if self._NuT is not None:
            v = v + r @ self._NuT
        return np.clip(v, self._lo, self._hi) if self._sat else v

    def command(
        self, state: OutputFeedbackState, y: np.ndarray | None, r: np.ndarray
    ) -> np.ndarray:
        """The command u[k] alone, without advancing the state.

        With a predictor-form estimator (``command_needs_y`` False) ``y`` may be None: a
        simulator whose plant has D != 0 computes ``u = law.command(s, None, r)``, then
        the measurement ``y = C x + D u``, then ``u, s = law.step(s, y, r)`` (the same u).
        """
        xhat = self._xhat(state, None if y is None else self._y(y))
        # u[k] depends on x̂ and z[k] only (not on the integrator's input), so the plain
        # step gives the same command for integrate="measurement"
        return self._shape(self.controller.step(state.controller, xhat, r)[0], r)

    def step(
        self, state: OutputFeedbackState, y: np.ndarray, r: np.ndarray
    ) -> tuple[np.ndarray, OutputFeedbackState]:
        """Command for measurement ``y`` (..., ny) and reference ``r``."""
        est, ctl = self.estimator, self.controller
        ye = self._y(y)
        xhat = self._xhat(state, ye)
        if self.integrate == "measurement":
            ys = y if self._idx is None else y[..., self._idx]
            v, cs = ctl.step_measured(state.controller, xhat, r, ys)  # type: ignore[attr-defined]
        else:
            v, cs = ctl.step(state.controller, xhat, r)
        u = self._shape(v, r)
        ua = u if self.applied is None else self.applied.saturate(u)
        if self.u_eq is not None:
            ua = ua - self.u_eq
        return u, OutputFeedbackState(est.predict(state.estimator, ye, ua), cs)

    def coast(
        self, state: OutputFeedbackState, y: np.ndarray, u_applied: np.ndarray
    ) -> OutputFeedbackState:
        """Advance the estimator on measurement ``y`` with a command ``u_applied`` that
        this law did not choose (the motors stopped, another law in charge), keeping the
        controller's state as it is: the estimate stays that of the plant, so a later
        :meth:`step` starts from it (``u_eq`` is subtracted as in :meth:`step`)."""
        ye = self._y(np.asarray(y, dtype=float))
        ua = np.asarray(u_applied, dtype=float)
        if self.u_eq is not None:
            ua = ua - self.u_eq
        return OutputFeedbackState(
            self.estimator.predict(state.estimator, ye, ua), state.controller
        )


# The compiled OutputFeedback.step (rotorlab.sim.kernels templates): p = (own data,
# estimator data, controller data[, applied data]); the state is [estimator | controller].
_KERNEL = """
def {name}(p, S, Y, R, U):
    x_eq, has_xeq, u_eq, has_ueq, y_eq, has_yeq, NuT, has_ff, lo, hi, sat, idx = p[0]
    N = Y.shape[0]
    m = U.shape[1]
    pe = idx.shape[0]
    Se = S[:, 0:@NE@]
    Sc = S[:, @NE@:@NS@]
    YE = np.empty((N, pe))
    YS = np.empty((N, pe))
    XH = np.empty((N, @N@))
    UA = np.empty((N, m))
    for i in range(N):
        for c in range(pe):
            v = Y[i, idx[c]]
            YS[i, c] = v
            YE[i, c] = v - y_eq[c] if has_yeq else v
    {c0.estimate}(p[1], Se, YE, XH)
    if has_xeq:
        for i in range(N):
            for c in range(@N@):
                XH[i, c] = x_eq[c] + XH[i, c]
    @CTL@
    for i in range(N):
        if has_ff:
            for j in range(m):
                acc = 0.0
                for a in range(NuT.shape[0]):
                    acc += R[i, a] * NuT[a, j]
                U[i, j] = U[i, j] + acc
        if sat:
            for j in range(m):
                U[i, j] = min(max(U[i, j], lo[j]), hi[j])
    @APPLIED@
    if has_ueq:
        for i in range(N):
            for j in range(m):
                UA[i, j] = UA[i, j] - u_eq[j]
    {c0.predict}(p[1], Se, YE, UA)
"""

_COPY = """for i in range(N):
        for j in range(m):
            UA[i, j] = U[i, j]"""

_RECORD = """
def {name}(p, S, E):
    x_eq, has_xeq = p[0][0], p[0][1]
    {c0.estimate_of}(p[1], S[:, 0:@NE@], E)
    if has_xeq:
        for i in range(E.shape[0]):
            for c in range(x_eq.shape[0]):
                E[i, c] = x_eq[c] + E[i, c]
"""
