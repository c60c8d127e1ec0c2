"""C emitter of :class:`~rotorlab.laws.Allocated`: a controller followed by the rotor
allocation with priorities (:class:`~rotorlab.laws.RotorPriorityAllocation`).

The inner controller's own emitter writes its command into ``v``; ``<P>_<c>allocate``
then returns the feasible command of :mod:`rotorlab.laws.allocation` (roll/pitch torques
first, then the collective thrust, then the yaw torque), the arithmetic of the compiled
kernel (:mod:`rotorlab.laws.allocation_kernels`) in the same order: ``F = M⁻¹ v`` summed
over the four entries in order, the roll/pitch spread scaled into ``[0, f_max]``, the 30
candidate yaw fractions (``s = 0``, ``s = 1``, then the crossings of the 8 rotor limit
lines in ``np.triu_indices(8, 1)`` order), the collective clipped into the feasible
interval, the largest yaw fraction, ``u = M F``.

``min(1, f_max / max(spread, 1e-300))`` is written ``spread > f_max ? f_max / spread :
1`` (the same value; 1e-300 is zero in float). C89 has no infinity literal: the
candidate at ``s = 0`` is always feasible (step 1 fits the roll/pitch spread), so the
collective interval starts from it, and the yaw fraction starts at 1 (its clip's upper
end) instead of at ``+inf``; for finite commands this is the same arithmetic. In float
the feasibility tolerance is 1e-5 f_max instead of 1e-12 f_max (round-off). A
non-finite command is the caller's fault: the generated law's input checks refuse
non-finite inputs before the controller runs.
"""

from __future__ import annotations

import numpy as np

from rotorlab.codegen.registry import ControllerEmitter, emitter_for, register_emitter
from rotorlab.codegen.unit import Unit
from rotorlab.errors import InvalidOptionError
from rotorlab.laws import Allocated, RotorPriorityAllocation

__all__ = ["AllocatedEmitter"]


def _allocation_function(unit: Unit, alloc: RotorPriorityAllocation, c: str) -> str:
    """Emit ``<P>_<c>allocate(const S *v, S *u)`` and return its name."""
    S, P, Z = unit.S, unit.P, unit.Z
    Minv = unit.param(f"{c}Minv", alloc.inverse_mixer, "M^-1: rotor thrusts (N) of a command")
    M = unit.param(f"{c}M", alloc.mixer, "M: the command of rotor thrusts (N)")
    fm = unit.lit(alloc.f_max)
    one = unit.lit(1.0)
    # the feasibility tolerance of the Python law (1e-12 f_max) in double; in float the
    # round-off of the scaled spread alone is ~1e-7 f_max, which would make the always
    # feasible s = 0 candidate look infeasible when the spread is cut to exactly f_max
    tol = unit.lit((1e-12 if unit.scalar == "double" else 1e-5) * alloc.f_max)
    name = f"{P}_{c}allocate"
    body = [
        "/* rotor thrusts of the roll/pitch part and of the yaw part (F = M^-1 v) */",
        "for (i = 0; i < 4; ++i) {",
        f"    rp[i] = (({Z} * {Minv}[4 * i] + v[1] * {Minv}[4 * i + 1]) + v[2] * {Minv}[4 * i + 2])"
        f" + {Z} * {Minv}[4 * i + 3];",
        f"    yaw[i] = (({Z} * {Minv}[4 * i] + {Z} * {Minv}[4 * i + 1]) + {Z} * {Minv}[4 * i + 2])"
        f" + v[3] * {Minv}[4 * i + 3];",
        "}",
        "/* 1. roll/pitch: fit the spread of the rotor thrusts into [0, f_max] */",
        "hi = rp[0];",
        "lo = rp[0];",
        "for (i = 1; i < 4; ++i) {",
        "    if (rp[i] > hi) { hi = rp[i]; }",
        "    if (rp[i] < lo) { lo = rp[i]; }",
        "}",
        "spread = hi - lo;",
        f"scale = spread > {fm} ? {fm} / spread : {one};  /* min(1, f_max / spread) */",
        "for (i = 0; i < 4; ++i) {",
        "    rp[i] = rp[i] * scale;",
        "    q[i] = -rp[i];",
        f"    q[4 + i] = {fm} - rp[i];",
        "    slope[i] = -yaw[i];",
        "    slope[4 + i] = -yaw[i];",
        "}",
        "/* 2. collective: the feasible interval of the share over the candidate s */",
        "have = 0;",
        "j = 0;",
        "k = 0;",
        f"c_lo = {Z};",
        f"c_hi = {Z};",
        "for (n = 0; n < 30; ++n) {",
        f"    if (n == 0) {{ sc = {Z}; }}",
        f"    else if (n == 1) {{ sc = {one}; }}",
        "    else {",
        "        if (n == 2) { j = 0; k = 1; }",
        "        else { ++k; if (k == 8) { ++j; k = j + 1; } }",
        "        dm = slope[j] - slope[k];",
        f"        sc = dm != {Z} ? (q[k] - q[j]) / dm : {Z};",
        "    }",
        f"    if (sc < {Z}) {{ sc = {Z}; }}",
        f"    if (sc > {one}) {{ sc = {one}; }}",
        "    lower = q[0] + sc * slope[0];",
        "    for (i = 1; i < 4; ++i) {",
        "        t = q[i] + sc * slope[i];",
        "        if (t > lower) { lower = t; }",
        "    }",
        "    upper = q[4] + sc * slope[4];",
        "    for (i = 5; i < 8; ++i) {",
        "        t = q[i] + sc * slope[i];",
        "        if (t < upper) { upper = t; }",
        "    }",
        f"    if (lower <= upper + {tol}) {{",
        "        if (!have || lower < c_lo) { c_lo = lower; }",
        "        if (!have || upper > c_hi) { c_hi = upper; }",
        "        have = 1;",
        "    }",
        "}",
        f"c = {Minv}[0] * v[0];",
        "if (c < c_lo) { c = c_lo; }",
        "if (c > c_hi) { c = c_hi; }",
        "/* 3. yaw: the largest fraction s in [0, 1] that fits */",
        f"sc = {one};",
        "for (i = 0; i < 4; ++i) {",
        "    f[i] = c + rp[i];",
        f"    if (yaw[i] > {Z}) {{ t = ({fm} - f[i]) / yaw[i]; if (t < sc) {{ sc = t; }} }}",
        f"    if (yaw[i] < {Z}) {{ t = -f[i] / yaw[i]; if (t < sc) {{ sc = t; }} }}",
        "}",
        f"if (sc < {Z}) {{ sc = {Z}; }}",
        "for (i = 0; i < 4; ++i) {",
        "    t = f[i] + sc * yaw[i];",
        f"    f[i] = t < {Z} ? {Z} : (t > {fm} ? {fm} : t);",
        "}",
        "/* u = M F */",
        "for (i = 0; i < 4; ++i) {",
        f"    u[i] = ((f[0] * {M}[4 * i] + f[1] * {M}[4 * i + 1]) + f[2] * {M}[4 * i + 2])"
        f" + f[3] * {M}[4 * i + 3];",
        "}",
    ]
    unit.func(
        f"void {name}(const {S} *v, {S} *u)",
        "rotor allocation with priorities: roll/pitch, then collective thrust, then yaw",
        [
            f"{S} rp[4];",
            f"{S} yaw[4];",
            f"{S} q[8];",
            f"{S} slope[8];",
            f"{S} f[4];",
            f"{S} hi;",
            f"{S} lo;",
            f"{S} spread;",
            f"{S} scale;",
            f"{S} c_lo;",
            f"{S} c_hi;",
            f"{S} c;",
            f"{S} sc;",
            f"{S} dm;",
            f"{S} lower;",
            f"{S} upper;",
            f"{S} t;",
            "int have;",
            "int i;",
            "int j;",
            "int k;",
            "int n;",
        ],
        body,
    )
    return name


@register_emitter(Allocated)
class AllocatedEmitter(ControllerEmitter):
    """``u = allocation(inner(x, r))``: the inner controller's emitter, then the allocation."""

    law: Allocated

    def _inner(self) -> ControllerEmitter:
        em = emitter_for(self.law.inner, ControllerEmitter, "the controller of an Allocated")
        assert isinstance(em, ControllerEmitter)
        if em.fault_code is not None:
            raise InvalidOptionError(
                f"an Allocated {type(self.law.inner).__name__} can refuse its inputs (fault "
                f"{em.fault_code}); the allocation's C wraps only controllers that cannot."
            )
        return em

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        return self._inner().signals()

    def safe_output(self) -> np.ndarray:
        return np.asarray(self.law.allocation(self._inner().safe_output()), dtype=float)

    def describe(self) -> str:
        return f"{self._inner().describe()}, then rotor allocation with priorities"

    def controller(self, unit: Unit, c: str, measured: bool) -> str:
        S, P = unit.S, unit.P
        inner = self._inner().controller(unit, f"{c}a_", measured)
        alloc = _allocation_function(unit, self.law.allocation, c)
        unit.func(
            f"void {P}_{c}step({P}_state *s, const {S} *x, const {S} *r, {S} *u, const {S} *y)",
            "the controller's command, allocated to the rotors",
            [f"{S} v[4];"],
            ["(void)y;", inner.format(x="x", r="r", u="v", y="y"), f"{alloc}(v, u);"],
        )
        return f"{P}_{c}step(s, {{x}}, {{r}}, {{u}}, {{y}});"
