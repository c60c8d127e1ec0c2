"""C emitter of :class:`~rotorlab.laws.OutputFeedback`: a controller fed by an estimator.

The step follows the order of the law's docstring, each optional part emitted only when
the law has it::

    ys   = y[measured]                       (measurement subset)
    ye   = ys - y_eq                         (deviation of the estimator's model)
    x̂    = x_eq + estimate(ye)               (estimator emitter: x̂[k|k-1] or x̂[k|k])
    v    = controller(x̂, r[, ys])            (controller emitter; ys for measured integrators)
    u    = sat_[u_min, u_max](v + Nu r)      (feedforward, limits of the returned command)
    ua   = applied.saturate(u) - u_eq        (actuator emitter; the command the plant gets)
    advance(ye, ua)                          (estimator emitter: to k + 1)

The parts come from the registry (:mod:`rotorlab.codegen.registry`): any registered
controller with any registered estimator and applied actuator. A controller that can
refuse its inputs (the MPC's target, fault 3) after an estimator whose estimate writes
its state (the current-form Kalman filter) restores the whole state before reporting.
``<P>_estimate`` copies ``x_eq +`` the estimator's held estimate (the Python
``estimate_of``), for software in the loop.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rotorlab.codegen.registry import (
    ActuatorEmitter,
    ControllerEmitter,
    Emitter,
    EstimatorEmitter,
    StepCode,
    emitter_for,
    register_emitter,
)
from rotorlab.codegen.stimuli import levels
from rotorlab.codegen.unit import Unit
from rotorlab.errors import DimensionError
from rotorlab.laws import OutputFeedback

__all__ = ["OutputFeedbackEmitter"]


@register_emitter(OutputFeedback)
class OutputFeedbackEmitter(Emitter):
    """Estimator, controller, feedforward, limits, applied map, operating point, subset."""

    law: OutputFeedback

    def __init__(self, law: OutputFeedback) -> None:
        super().__init__(law)
        c = emitter_for(law.controller, ControllerEmitter, "the controller of an OutputFeedback")
        e = emitter_for(law.estimator, EstimatorEmitter, "the estimator of an OutputFeedback")
        assert isinstance(c, ControllerEmitter) and isinstance(e, EstimatorEmitter)
        self.controller, self.estimator = c, e
        self.applied: ActuatorEmitter | None = None
        if law.applied is not None:
            a = emitter_for(law.applied, ActuatorEmitter, "the applied map of an OutputFeedback")
            assert isinstance(a, ActuatorEmitter)
            self.applied = a

    # ------------------------------------------------------------------ description
    def sizes(self) -> tuple[int, int, int]:
        return self.law.nin, self.law.nref, self.law.nout

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        law = self.law
        ye = self.estimator.signals()[0]
        if law.measured is None:
            y = list(ye)
        else:
            y = [f"y{i} (not used)" for i in range(law.nin)]
            for j, i in enumerate(law.measured):
                y[i] = ye[j]
        _, r, u = self.controller.signals()
        return y, r, u

    def safe_output(self) -> np.ndarray:
        """The controller's safe output within the command limits."""
        lo, hi = self.law.limits
        return np.clip(self.controller.safe_output(), lo, hi)

    def describe(self) -> str:
        law = self.law
        lo, hi = law.limits
        extras = [
            text
            for text, on in (
                ("integrators on measured outputs", law.integrate == "measurement"),
                ("measurement subset", law.measured is not None),
                ("operating point", any(v is not None for v in (law.x_eq, law.u_eq, law.y_eq))),
                ("feedforward", law.feedforward is not None),
                ("command limits", bool(np.any(np.isfinite(lo)) or np.any(np.isfinite(hi)))),
                (
                    "applied command " + (self.applied.describe() if self.applied else ""),
                    self.applied is not None,
                ),
            )
            if on
        ]
        text = f"output feedback: {self.estimator.describe()} feeding {self.controller.describe()}"
        return text + (f" ({', '.join(extras)})" if extras else "")

    # ------------------------------------------------------------------ code
    def step(self, unit: Unit) -> StepCode:
        law = self.law
        P, S = unit.P, unit.S
        n, p = law.estimator.nstates, law.estimator.noutputs
        m, q = law.nout, law.nref
        est = self.estimator.estimator(unit, "e_")
        call = self.controller.controller(unit, "c_", law.integrate == "measurement")
        locals_ = [f"{S} xhat[{n}];", f"{S} v[{m}];"]
        body: list[str] = []
        # measured subset and deviation
        ys = "y"
        if law.measured is not None:
            locals_.append(f"{S} ys[{p}];")
            body += [f"ys[{j}] = y[{i}];" for j, i in enumerate(law.measured)]
            ys = "ys"
        ye = ys
        if law.y_eq is not None:
            yeq = unit.param("of_yeq", law.y_eq, "y_eq, the estimator's measurement offset")
            locals_.append(f"{S} ye[{p}];")
            body.append(f"for (i = 0; i < {p}; ++i) {{ ye[i] = {ys}[i] - {yeq}[i]; }}")
            ye = "ye"
        # a controller that may refuse its inputs after the estimate changed the state
        restore = ""
        if self.controller.fault_code is not None and est.estimate_mutates:
            locals_.append(f"{P}_state saved;")
            body.append("saved = *s;")
            restore = "*s = saved; "
        if est.gain is not None:
            body.append(f"if ({est.gain}) {{ {P}_fail(s, u, 2); return; }}")
        # the estimate (never needs u: OutputFeedback refuses such estimators)
        body.append(est.estimate.format(y=ye, u="0", xhat="xhat"))
        if law.x_eq is not None:
            xeq = unit.param("of_xeq", law.x_eq, "x_eq, the estimate's offset")
            body.append(f"for (i = 0; i < {n}; ++i) {{ xhat[i] = {xeq}[i] + xhat[i]; }}")
        fail = f"{restore}{P}_fail(s, u, {self.controller.fault_code}); return;"
        body.append(call.format(x="xhat", r="r", u="v", y=ys, fail=fail))
        # feedforward and limits of the returned command
        if law.feedforward is not None:
            Nu = unit.param("of_Nu", law.feedforward, "feedforward Nu, u = v + Nu r")
            body.append(unit.mv("+", "v", Nu, "r", m, q))
        lo, hi = law.limits
        if np.any(np.isfinite(lo)) or np.any(np.isfinite(hi)):
            body += unit.clamp("v", "u", lo, hi)
        else:
            body.append(f"for (i = 0; i < {m}; ++i) {{ u[i] = v[i]; }}")
        # the command the plant receives, as a deviation of the estimator's model (skipped
        # for an estimator that does not use it, e.g. the encoder differentiator)
        ua = "u"
        if est.uses_command and (self.applied is not None or law.u_eq is not None):
            locals_.append(f"{S} ua[{m}];")
            if self.applied is not None:
                body.append(self.applied.applied(unit, "a_", m).format(u="u", ua="ua"))
            else:
                body.append(f"for (i = 0; i < {m}; ++i) {{ ua[i] = u[i]; }}")
            if law.u_eq is not None:
                ueq = unit.param("of_ueq", law.u_eq, "u_eq, the estimator's command offset")
                body.append(f"for (i = 0; i < {m}; ++i) {{ ua[i] = ua[i] - {ueq}[i]; }}")
            ua = "ua"
        body.append(est.advance.format(y=ye, u=ua))
        held = list(est.held)
        if law.x_eq is not None:
            held.append(f"for (i = 0; i < {n}; ++i) {{ out[i] = {xeq}[i] + out[i]; }}")
        return StepCode(body, locals_, held, est.nheld)

    # ------------------------------------------------------------------ test inputs
    def _deviation(self, u: np.ndarray) -> np.ndarray:
        law = self.law
        ua = u if law.applied is None else law.applied.saturate(u)
        return ua if law.u_eq is None else ua - law.u_eq

    def excitation(
        self, steps: int, rng: np.random.Generator, plant: Any
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """In closed loop with the estimator's linear model (or ``plant``: a discrete
        StateSpace of the estimator's deviation variables), with small process and
        measurement noise, so the loop is stable by separation; None (random levels)
        for an estimator without a linear model and no plant."""
        law = self.law
        sys = self.estimator.linear_model()
        sys = plant if sys is None else sys
        if sys is None:
            return None
        p = law.estimator.noutputs
        if sys.noutputs != p:
            raise DimensionError(
                f"the excitation plant has {sys.noutputs} outputs, the estimator takes {p}."
            )
        T, ny = int(steps), law.nin
        idx = list(range(p)) if law.measured is None else list(law.measured)
        y_eq = 0.0 if law.y_eq is None else np.asarray(law.y_eq)
        R = levels(rng, T, law.nref, 1.0, 200)
        x = 0.1 * rng.standard_normal(sys.nstates)
        s = law.init()
        Y = np.zeros((T, ny))
        for k in range(T):
            if law.command_needs_y:
                ym = sys.C @ x + 1e-3 * rng.standard_normal(p)
            else:
                u0 = self._deviation(law.command(s, None, R[k]))
                ym = sys.C @ x + sys.D @ u0 + 1e-3 * rng.standard_normal(p)
            # entries of y outside the measured subset are noise the law must not read
            y = np.zeros(ny) if law.measured is None else rng.uniform(-1.0, 1.0, ny)
            y[idx] = ym + y_eq
            u, s = law.step(s, y, R[k])
            Y[k] = y
            x = sys.A @ x + sys.B @ self._deviation(u) + 1e-3 * rng.standard_normal(sys.nstates)
        return Y, R
