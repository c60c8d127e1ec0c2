"""C emitter of :class:`~rotorlab.laws.TrackingIntegral` (LQI about a moving reference).

``xi = (x - x_ref, u_ref - u_eq)``, then the inner
:class:`~rotorlab.laws.IntegralStateFeedback` (its own emitter: saturation and
anti-windup included), integrating ``p_ref - y`` of the measured outputs
(``integrate="measurement"``, ``p_ref = C_s x_ref``) or ``0 - C_s xi`` otherwise, as
the Python ``step``/``step_measured`` do.
"""

from __future__ import annotations

import numpy as np

from rotorlab.codegen.registry import ControllerEmitter, emitter_for, register_emitter
from rotorlab.codegen.unit import Unit
from rotorlab.laws import TrackingIntegral

__all__ = ["TrackingIntegralEmitter"]


@register_emitter(TrackingIntegral)
class TrackingIntegralEmitter(ControllerEmitter):
    """``u = u_ref - Kx (x - x_ref) - Kz z`` with ``r = (x_ref, u_ref)``."""

    law: TrackingIntegral

    def _inner(self) -> ControllerEmitter:
        em = emitter_for(self.law.inner, ControllerEmitter, "the LQI of a TrackingIntegral")
        assert isinstance(em, ControllerEmitter)
        return em

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        law = self.law
        m = int(law.u_eq.shape[0])
        states = list(law.states) or [f"x[{i}]" for i in range(law.n)]
        refs = list(law.references) or [f"x_ref[{i}]" for i in range(law.n)] + [
            f"u_ref[{j}]" for j in range(m)
        ]
        return states, refs, list(law.inner.inputs or ()) or [f"u[{j}]" for j in range(m)]

    def safe_output(self) -> np.ndarray:
        return self._inner().safe_output()

    def describe(self) -> str:
        return f"LQI about a moving reference (anti-windup {self.law.inner.anti_windup})"

    def controller(self, unit: Unit, c: str, measured: bool) -> str:
        law = self.law
        S, P = unit.S, unit.P
        n, m = law.n, int(law.u_eq.shape[0])
        q = law.inner.nref
        inner = self._inner().controller(unit, f"{c}i_", measured)
        ueq = unit.param(f"{c}ueq", law.u_eq, "u_eq (xi = (x - x_ref, u_ref - u_eq))")
        body = [
            f"for (i = 0; i < {n}; ++i) {{ xi[i] = x[i] - r[i]; }}",
            f"for (i = 0; i < {m}; ++i) {{ xi[{n} + i] = r[{n} + i] - {ueq}[i]; }}",
        ]
        if measured:
            Cs = unit.param(f"{c}Cs", law.C_s, "C_s, tracked positions of x_ref")
            body.append(unit.mv("=", "pr", Cs, "r", q, n))
        else:
            body.append(unit.zero("pr", q))
        body.append(inner.format(x="xi", r="pr", u="u", y="y"))
        if not measured:
            body.append("(void)y;")
        unit.func(
            f"void {P}_{c}step({P}_state *s, const {S} *x, const {S} *r, {S} *u, const {S} *y)",
            "LQI about a moving reference: xi = (x - x_ref, u_ref - u_eq), p_ref = C_s x_ref",
            [f"{S} xi[{n + m}];", f"{S} pr[{q}];", "int i;"],
            body,
        )
        return f"{P}_{c}step(s, {{x}}, {{r}}, {{u}}, {{y}});"
