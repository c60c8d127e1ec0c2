"""C emitter of :class:`~rotorlab.laws.EncoderDifferentiator` (001's rates from encoders).

Per angle: ``w = a w_prev + (1 - a) (y - y_prev) / dt`` with ``a = tau / (tau + dt)`` (the
law's ``smoothing``), the estimate interleaving angle and rate ``(y_1, w_1, y_2, ...)``.
The expression order is that of the Python ``_rate``.
"""

from __future__ import annotations

import numpy as np

from rotorlab.codegen.registry import EstimatorCode, EstimatorEmitter, register_emitter
from rotorlab.codegen.unit import Unit
from rotorlab.laws import EncoderDifferentiator

__all__ = ["EncoderDifferentiatorEmitter"]


@register_emitter(EncoderDifferentiator)
class EncoderDifferentiatorEmitter(EstimatorEmitter):
    """Filtered backward difference of each angle; the command is not used."""

    law: EncoderDifferentiator

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        k, m = self.law.noutputs, self.law.ninputs
        est = [nm for i in range(k) for nm in (f"angle {i} estimate", f"angle {i} rate estimate")]
        return [f"angle {i}" for i in range(k)], [f"command {j}" for j in range(m)], est

    def describe(self) -> str:
        return f"encoder differentiator (tau {self.law.tau:g} s)"

    def estimator(self, unit: Unit, e: str) -> EstimatorCode:
        S, P = unit.S, unit.P
        law = self.law
        k = law.noutputs
        a = law.smoothing
        yp = unit.state(f"{e}y_prev", k, "previous angles y[k-1]", init=law.y0)
        w = unit.state(f"{e}rate", k, "filtered rates w[k-1]")
        rate = (
            f"{unit.lit(a)} * {w}[i] + {unit.lit(1.0 - a)} * (y[i] - {yp}[i]) / {unit.lit(law.dt)}"
        )
        unit.func(
            f"void {P}_{e}estimate(const {P}_state *s, const {S} *y, {S} *xhat)",
            "x^[k] = (y_1, w_1, y_2, w_2, ...), w = a w[k-1] + (1 - a) (y - y[k-1]) / dt",
            ["int i;"],
            [
                f"for (i = 0; i < {k}; ++i) {{",
                "    xhat[2 * i] = y[i];",
                f"    xhat[2 * i + 1] = {rate};",
                "}",
            ],
        )
        unit.func(
            f"void {P}_{e}advance({P}_state *s, const {S} *y)",
            "store the angles y[k] and the filtered rates",
            ["int i;"],
            [
                f"for (i = 0; i < {k}; ++i) {{",
                f"    {w}[i] = {rate};",
                f"    {yp}[i] = y[i];",
                "}",
            ],
        )
        return EstimatorCode(
            estimate=f"{P}_{e}estimate(s, {{y}}, {{xhat}});",
            advance=f"{P}_{e}advance(s, {{y}});",
            held=[
                f"for (i = 0; i < {k}; ++i) {{",
                f"    out[2 * i] = {yp}[i];",
                f"    out[2 * i + 1] = {w}[i];",
                "}",
            ],
            nheld=2 * k,
            uses_command=False,
        )

    def safe_output(self) -> np.ndarray:
        return np.asarray(self.law.estimate_of(self.law.init()), dtype=float).copy()
