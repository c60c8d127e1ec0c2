"""C emitter of the discrete :class:`~rotorlab.laws.PID` (one loop per channel).

The per-channel coefficients are computed from the PID's public fields with the
expressions of its ``__post_init__`` (``Ki dt``, ``Tf / (Tf + dt)``, ``Kd / (Tf + dt)``,
``Kp b``, ``dt / Tt``), so they are the same doubles the Python step uses.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rotorlab.codegen.registry import ControllerEmitter, register_emitter
from rotorlab.codegen.unit import Unit
from rotorlab.errors import InvalidOptionError
from rotorlab.laws import PID
from rotorlab.laws.state_feedback import ANTI_WINDUP

__all__ = ["PIDEmitter"]


class _PIDCoefficients(NamedTuple):
    kpb: np.ndarray
    kp: np.ndarray
    kidt: np.ndarray
    a: np.ndarray
    bd: np.ndarray
    c: np.ndarray
    kbc: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    saturating: bool
    mode: int


def _coefficients(law: PID) -> _PIDCoefficients:
    dt = float(law.dt)
    Kp, Ki, Kd, b, c, Tf, Tt = (
        np.asarray(v, dtype=float) for v in (law.Kp, law.Ki, law.Kd, law.b, law.c, law.Tf, law.Tt)
    )
    lo, hi = np.asarray(law.u_min, dtype=float), np.asarray(law.u_max, dtype=float)
    return _PIDCoefficients(
        kpb=Kp * b,
        kp=Kp,
        kidt=Ki * dt,
        a=Tf / (Tf + dt),
        bd=Kd / (Tf + dt),
        c=c,
        kbc=dt / Tt,
        lo=lo,
        hi=hi,
        saturating=bool(np.any(np.isfinite(lo)) or np.any(np.isfinite(hi))),
        mode=ANTI_WINDUP.index(law.anti_windup),
    )


@register_emitter(PID)
class PIDEmitter(ControllerEmitter):
    """``u = sat(Kp (b r - y) + I + D)``, filtered derivative on ``c r - y``."""

    law: PID

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        ch = list(self.law.channels or ())
        return [f"{c} measured" for c in ch], [f"{c} reference" for c in ch], ch

    def safe_output(self) -> np.ndarray:
        k = _coefficients(self.law)
        return np.clip(np.zeros(self.law.nout), k.lo, k.hi)

    def describe(self) -> str:
        return f"PID (anti-windup {self.law.anti_windup})"

    def controller(self, unit: Unit, c: str, measured: bool) -> str:
        if measured:
            raise InvalidOptionError("PID has no integrators of measured outputs.")
        S, P, Z = unit.S, unit.P, unit.Z
        law = self.law
        k = _coefficients(law)
        p = law.nout
        integ = unit.state(f"{c}integral", p, "integral part I[k]")
        der = unit.state(f"{c}derivative", p, "filtered derivative D[k-1]")
        qprev = unit.state(f"{c}q_prev", p, "previous derivative signal c r - y")
        par = {
            name: unit.param(f"{c}{name}", getattr(k, name), name)
            for name in ("kpb", "kp", "kidt", "a", "bd", "c")
        }
        locals_ = [f"{S} v[{p}];", f"{S} q[{p}];", f"{S} d[{p}];", f"{S} di;", "int i;"]
        body = [
            f"for (i = 0; i < {p}; ++i) {{",
            f"    q[i] = {par['c']}[i] * r[i] - y[i];",
            f"    d[i] = {par['a']}[i] * {der}[i] + {par['bd']}[i] * (q[i] - {qprev}[i]);",
            f"    v[i] = (({par['kpb']}[i] * r[i] - {par['kp']}[i] * y[i]) + {integ}[i]) + d[i];",
            "}",
        ]
        mode = k.mode if k.saturating else 0
        if k.saturating:
            if mode == 1:
                locals_.append(f"int sg[{p}];")
            body += unit.clamp("v", "u", k.lo, k.hi, "sg" if mode == 1 else None)
        else:
            body.append(f"for (i = 0; i < {p}; ++i) {{ u[i] = v[i]; }}")
        upd = [f"    di = {par['kidt']}[i] * (r[i] - y[i]);"]
        if mode == 1:
            upd.append(
                f"    if ((sg[i] > 0 && di > {Z}) || (sg[i] < 0 && di < {Z})) {{ di = {Z}; }}"
            )
        elif mode == 2:
            kbc = unit.param(f"{c}kbc", k.kbc, "dt / Tt")
            upd.append(f"    di = di + {kbc}[i] * (u[i] - v[i]);")
        body += [f"for (i = 0; i < {p}; ++i) {{", *upd]
        body += [
            f"    {integ}[i] = {integ}[i] + di;",
            f"    {der}[i] = d[i];",
            f"    {qprev}[i] = q[i];",
            "}",
        ]
        unit.func(
            f"void {P}_{c}step({P}_state *s, const {S} *y, const {S} *r, {S} *u)",
            "PID per channel: u = sat(Kp (b r - y) + I + D), filtered derivative on c r - y",
            locals_,
            body,
        )
        return f"{P}_{c}step(s, {{x}}, {{r}}, {{u}});"
