"""000's tilt correction of a downward range sensor as a runtime block.

Stateless law ``y = (q0, q1, q2, q3, z_bar) -> (z, e_x, e_y)`` built on
:mod:`rotorlab.rotation.tilt`; the simulator can run it and the C generator writes it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rotorlab.rotation.tilt import tilt_corrected_altitude, tilt_horizontal_error

__all__ = ["TiltCorrection"]


@dataclass(frozen=True)
class TiltCorrection:
    """000's high-tilt sonar correction as a block: ``y = (q0, q1, q2, q3, z̄) -> (z, e_x, e_y)``.

    ``z`` is :func:`rotorlab.rotation.tilt_corrected_altitude` and ``(e_x, e_y)``
    :func:`rotorlab.rotation.tilt_horizontal_error`. Stateless; ``r`` is not used.
    """

    @property
    def nin(self) -> int:
        """Attitude quaternion (4) and slant range (1)."""
        return 5

    @property
    def nref(self) -> int:
        """No reference."""
        return 0

    @property
    def nout(self) -> int:
        """Altitude and the horizontal error (x, y)."""
        return 3

    def init(self) -> tuple[()]:
        """The (empty) state."""
        return ()

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled ``step`` (:func:`rotorlab.laws.kernels.tilt_correction_step`;
        where this law raises, on a non-finite input or ``z̄ < 0``, its command is NaN)."""
        from rotorlab.sim.kernels import Kernel

        return Kernel(
            functions={
                "step": "rotorlab.laws.kernels:tilt_correction_step",
                "estimate": "rotorlab.laws.kernels:no_state_estimate",
            },
            data=(0,),
            state=np.zeros((ctx.n_runs, 0)),
            label="TiltCorrection",
        )

    def step(self, state: tuple[()], y: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, tuple[()]]:
        """(z, e_x, e_y) in metres for ``y = (q0, q1, q2, q3, z̄)``; z̄ >= 0 required."""
        q, z = y[:4], y[4]
        e = tilt_horizontal_error(q, z)
        return np.array([float(tilt_corrected_altitude(q, z)), e[0], e[1]]), state
