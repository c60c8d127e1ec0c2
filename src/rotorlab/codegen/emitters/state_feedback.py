"""C emitters of :class:`~rotorlab.laws.StateFeedback` and
:class:`~rotorlab.laws.IntegralStateFeedback` (LQI, three anti-windup modes).

StateFeedback reads its public arrays ``affine_form()``; the LQI's arrays are computed
here from its public fields with the expressions of its ``__post_init__``
(``c0 = u_eq + Kx x_eq``, ``cy = y_eq - C_s x_eq - D_s u_eq``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rotorlab.codegen.registry import ControllerEmitter, register_emitter
from rotorlab.codegen.unit import Unit
from rotorlab.errors import InvalidOptionError
from rotorlab.laws import IntegralStateFeedback, StateFeedback
from rotorlab.laws.state_feedback import ANTI_WINDUP

__all__ = ["IntegralStateFeedbackEmitter", "StateFeedbackEmitter"]


@register_emitter(StateFeedback)
class StateFeedbackEmitter(ControllerEmitter):
    """``u = sat(u_eq + (Nu + K Nx) r - K (x - x_eq))`` from ``affine_form()``."""

    law: StateFeedback

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        law = self.law
        return list(law.states or ()), list(law.references or ()), list(law.inputs or ())

    def safe_output(self) -> np.ndarray:
        af = self.law.affine_form()
        return np.clip(np.asarray(self.law.u_eq, dtype=float), af.lo, af.hi)

    def describe(self) -> str:
        return "state feedback"

    def controller(self, unit: Unit, c: str, measured: bool) -> str:
        if measured:
            raise InvalidOptionError("StateFeedback has no integrators of measured outputs.")
        S, P = unit.S, unit.P
        af = self.law.affine_form()
        n, m = af.KT.shape
        q = af.RT.shape[0]
        negK = unit.param(f"{c}negK", af.KT.T, "-K, command from state")
        body = [unit.mv("=", "v", negK, "x", m, n)]
        if np.any(af.c0 != 0.0):
            c0 = unit.param(f"{c}c0", af.c0, "u_eq + K x_eq")
            body.append(f"for (i = 0; i < {m}; ++i) {{ v[i] = v[i] + {c0}[i]; }}")
        if q:
            RT = unit.param(f"{c}Nr", af.RT.T, "Nu + K Nx, command from reference")
            body.append(unit.mv("+", "v", RT, "r", m, q))
        else:
            body.append("(void)r;")
        if af.saturating:
            body += unit.clamp("v", "u", af.lo, af.hi)
        else:
            body.append(f"for (i = 0; i < {m}; ++i) {{ u[i] = v[i]; }}")
        body.append("(void)s;")
        unit.func(
            f"void {P}_{c}step({P}_state *s, const {S} *x, const {S} *r, {S} *u)",
            "state feedback u = sat(u_eq + (Nu + K Nx) r - K (x - x_eq))",
            [f"{S} v[{m}];", "int i;"],
            body,
        )
        return f"{P}_{c}step(s, {{x}}, {{r}}, {{u}});"


class _LQIArrays(NamedTuple):
    """The LQI's step arrays (as in IntegralStateFeedback.__post_init__)."""

    c0: np.ndarray
    cy: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    saturating: bool
    mode: int


def _lqi_arrays(law: IntegralStateFeedback) -> _LQIArrays:
    Kx, Cs, Ds = (np.asarray(a, dtype=float) for a in (law.Kx, law.C_s, law.D_s))
    x_eq, u_eq, y_eq = (np.asarray(a, dtype=float) for a in (law.x_eq, law.u_eq, law.y_eq))
    lo, hi = np.asarray(law.u_min, dtype=float), np.asarray(law.u_max, dtype=float)
    sat = bool(np.any(np.isfinite(lo)) or np.any(np.isfinite(hi)))
    return _LQIArrays(
        u_eq + Kx @ x_eq,
        y_eq - Cs @ x_eq - Ds @ u_eq,
        lo,
        hi,
        sat,
        ANTI_WINDUP.index(law.anti_windup),
    )


@register_emitter(IntegralStateFeedback)
class IntegralStateFeedbackEmitter(ControllerEmitter):
    """LQI ``u = sat(u_eq - Kx (x - x_eq) - Kz z)``, ``z+ = z + r - y_s`` (with anti-windup)."""

    law: IntegralStateFeedback

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        law = self.law
        return list(law.states or ()), list(law.references or ()), list(law.inputs or ())

    def safe_output(self) -> np.ndarray:
        a = _lqi_arrays(self.law)
        return np.clip(np.asarray(self.law.u_eq, dtype=float), a.lo, a.hi)

    def describe(self) -> str:
        return f"LQI state feedback (anti-windup {self.law.anti_windup})"

    def controller(self, unit: Unit, c: str, measured: bool) -> str:
        law = self.law
        S, P = unit.S, unit.P
        m, n, q = law.nout, law.nin, law.nref
        a = _lqi_arrays(law)
        z = unit.state(f"{c}z", q, "integrators z of the tracking error r - y_s")
        negKx = unit.param(f"{c}negKx", -np.asarray(law.Kx), "-Kx")
        negKz = unit.param(f"{c}negKz", -np.asarray(law.Kz), "-Kz")
        locals_ = [f"{S} v[{m}];", f"{S} e[{q}];", f"{S} t[{max(q, m)}];", "int i;"]
        body = [unit.mv("=", "v", negKx, "x", m, n), unit.mv("+", "v", negKz, z, m, q)]
        if np.any(a.c0 != 0.0):
            c0 = unit.param(f"{c}c0", a.c0, "u_eq + Kx x_eq")
            body.append(f"for (i = 0; i < {m}; ++i) {{ v[i] = v[i] + {c0}[i]; }}")
        if measured:
            if law.measured_index is None:
                raise InvalidOptionError(
                    "integrators of measured outputs need the LQI's measured_index."
                )
            body += [f"e[{j}] = r[{j}] - y[{k}];" for j, k in enumerate(law.measured_index)]
            add_D = False
        else:
            negCs = unit.param(f"{c}negCs", -np.asarray(law.C_s), "-C_s, tracked outputs")
            body.append(unit.mv("=", "t", negCs, "x", q, n))
            body.append(f"for (i = 0; i < {q}; ++i) {{ e[i] = r[i] + t[i]; }}")
            if np.any(a.cy != 0.0):
                cy = unit.param(f"{c}cy", a.cy, "y_eq - C_s x_eq - D_s u_eq")
                body.append(f"for (i = 0; i < {q}; ++i) {{ e[i] = e[i] - {cy}[i]; }}")
            add_D = bool(np.any(np.asarray(law.D_s) != 0.0))
        Ds = unit.param(f"{c}Ds", law.D_s, "D_s") if add_D else ""
        mode = a.mode if a.saturating else 0
        if a.saturating:
            if mode == 1:
                locals_ += [f"int sg[{m}];", "int j;", "int push;"]
            body += unit.clamp("v", "u", a.lo, a.hi, "sg" if mode == 1 else None)
        else:
            body.append(f"for (i = 0; i < {m}; ++i) {{ u[i] = v[i]; }}")
        if add_D:
            body.append(unit.mv("-", "e", Ds, "u", q, m))
        if mode == 0:
            body.append(f"for (i = 0; i < {q}; ++i) {{ {z}[i] = {z}[i] + e[i]; }}")
        elif mode == 1:
            body += [
                f"for (j = 0; j < {q}; ++j) {{",
                "    push = 0;",
                f"    for (i = 0; i < {m}; ++i) {{",
                f"        if (((({S})sg[i]) * {negKz}[i * {q} + j]) * e[j] > {unit.Z}) {{",
                "            push = 1;",
                "        }",
                "    }",
                f"    if (!push) {{ {z}[j] = {z}[j] + e[j]; }}",
                "}",
            ]
        else:
            Kb = unit.param(f"{c}Kb", law.Kb, "back-calculation gain Kb")
            locals_.append(f"{S} d[{m}];")
            body += [
                f"for (i = 0; i < {m}; ++i) {{ d[i] = u[i] - v[i]; }}",
                unit.mv("=", "t", Kb, "d", q, m),
                f"for (i = 0; i < {q}; ++i) {{ {z}[i] = ({z}[i] + e[i]) + t[i]; }}",
            ]
        yarg = f", const {S} *y" if measured else ""
        unit.func(
            f"void {P}_{c}step({P}_state *s, const {S} *x, const {S} *r, {S} *u{yarg})",
            "LQI: u = sat(u_eq - Kx (x - x_eq) - Kz z), z+ = z + r - y_s (with anti-windup)",
            locals_,
            body,
        )
        return f"{P}_{c}step(s, {{x}}, {{r}}, {{u}}" + (", {y});" if measured else ");")
