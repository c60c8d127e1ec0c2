"""C emitters of 000's signal blocks: :class:`~rotorlab.laws.MedianFilter` (sonar outliers)
and :class:`~rotorlab.laws.TiltCorrection` (high-tilt altitude and horizontal error)."""

from __future__ import annotations

import numpy as np

from rotorlab.codegen.registry import Emitter, StepCode, register_emitter
from rotorlab.codegen.stimuli import levels
from rotorlab.codegen.unit import Unit
from rotorlab.laws import MedianFilter, TiltCorrection
from rotorlab.rotation import qnormalize

__all__ = ["MedianFilterEmitter", "TiltCorrectionEmitter"]


@register_emitter(MedianFilter)
class MedianFilterEmitter(Emitter):
    """Window of the last m samples per channel (primed by the first), insertion sort."""

    law: MedianFilter

    def sizes(self) -> tuple[int, int, int]:
        return self.law.nin, self.law.nref, self.law.nout

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        ch = list(self.law.channels or ())
        return ch, [], [f"{c} median" for c in ch]

    def safe_output(self) -> np.ndarray:
        return np.zeros(self.law.nout)

    def describe(self) -> str:
        return f"median filter over {self.law.window} samples"

    def step(self, unit: Unit) -> StepCode:
        S, P = unit.S, unit.P
        c, m = self.law.nchannels, self.law.window
        buf = unit.state("window", c * m, "last samples, row-major channels x window")
        pos = unit.state("pos", 1, "next slot to overwrite", 0, "int")
        primed = unit.state("primed", 1, "1 once the first sample filled the window", 0, "int")
        unit.func(
            f"void {P}_median({P}_state *s, const {S} *y, {S} *u)",
            "insert y (the first sample fills the window) and output the window medians",
            [f"{S} w[{m}];", f"{S} t;", "int ch;", "int i;", "int j;"],
            [
                f"for (ch = 0; ch < {c}; ++ch) {{",
                f"    if ({primed}) {{ {buf}[ch * {m} + {pos}] = y[ch]; }}",
                f"    else {{ for (i = 0; i < {m}; ++i) {{ {buf}[ch * {m} + i] = y[ch]; }} }}",
                f"    for (i = 0; i < {m}; ++i) {{ w[i] = {buf}[ch * {m} + i]; }}",
                "    /* insertion sort, at most m (m - 1) / 2 moves */",
                f"    for (i = 1; i < {m}; ++i) {{",
                "        t = w[i];",
                "        for (j = i; j > 0 && w[j - 1] > t; --j) { w[j] = w[j - 1]; }",
                "        w[j] = t;",
                "    }",
                f"    u[ch] = w[{m // 2}];",
                "}",
                f"{primed} = 1;",
                f"{pos} = ({pos} + 1) % {m};",
            ],
        )
        return StepCode([f"{P}_median(s, y, u);"])


@register_emitter(TiltCorrection)
class TiltCorrectionEmitter(Emitter):
    """``(q0..q3, z_bar) -> (z, e_x, e_y)``; a negative slant range is an invalid input."""

    def sizes(self) -> tuple[int, int, int]:
        return 5, 0, 3

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        return ["q0", "q1", "q2", "q3", "z_measured"], [], ["z", "e_x", "e_y"]

    def safe_output(self) -> np.ndarray:
        return np.zeros(3)

    def describe(self) -> str:
        return "tilt correction of a downward range sensor (000)"

    def input_checks(self, unit: Unit) -> list[str]:
        return [f"if (y[4] < {unit.Z}) {{ return 0; }}"]

    def input_fault(self, y: np.ndarray, r: np.ndarray) -> bool:
        return bool(y[4] < 0.0)

    def excitation(
        self, steps: int, rng: np.random.Generator, plant: object
    ) -> tuple[np.ndarray, np.ndarray]:
        """Random unit quaternions, slant ranges in [0, 3] m and two negative ones."""
        T = steps
        q = qnormalize(rng.standard_normal((T, 4)) * [4.0, 1.0, 1.0, 1.0])
        Y = np.column_stack([q, rng.uniform(0.0, 3.0, T)])
        Y[rng.choice(T, size=min(2, T), replace=False), 4] = -0.5
        return Y, levels(rng, T, 0, 1.0, 1)

    def step(self, unit: Unit) -> StepCode:
        S, P = unit.S, unit.P
        two = unit.lit(2.0)
        unit.func(
            f"void {P}_tilt(const {S} *y, {S} *u)",
            "z = (q0^2 - q1^2 - q2^2 + q3^2) zbar, e = zbar (u_x, u_y) (000, high-tilt correction)",
            [],
            [
                "u[0] = (y[0] * y[0] - y[1] * y[1] - y[2] * y[2] + y[3] * y[3]) * y[4];",
                f"u[1] = y[4] * (-{two} * (y[0] * y[2] + y[1] * y[3]));",
                f"u[2] = y[4] * ({two} * (y[0] * y[1] - y[2] * y[3]));",
            ],
        )
        return StepCode(["(void)s;", f"{P}_tilt(y, u);"])
