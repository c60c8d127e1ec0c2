"""000's moving-median filter for outlier-prone sensors (the sonar's 0 m / 5 m spikes).

A runtime law (``init() -> s``, ``step(s, y, r) -> (out, s')``, pure): the simulator can
run it and :func:`rotorlab.codegen.generate_c` writes it as C.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from rotorlab._arrays import make_names
from rotorlab.errors import ParameterError

__all__ = ["MedianFilter", "MedianState"]


class MedianState(NamedTuple):
    """State of :class:`MedianFilter`: window (channels, m), next slot, primed flag."""

    window: np.ndarray
    pos: int
    primed: bool


@dataclass(frozen=True)
class MedianFilter:
    """Moving median over the last ``window`` samples of each channel (000, sonar outliers).

    000: store the past m measurements (m odd, m >= 3) and output the median
    ``a_(ceil(m/2))`` of the sorted window. The first sample primes the whole window (so
    the output starts at the first measurement instead of a made-up value); afterwards
    each sample replaces the oldest one. ``r`` is not used (``nref = 0``).
    """

    window: int
    channels: Sequence[str] | None = None
    nchannels: int = 1

    def __post_init__(self) -> None:
        m = self.window
        if isinstance(m, bool) or not isinstance(m, int) or m < 3 or m % 2 == 0:
            raise ParameterError(f"window must be an odd integer >= 3 (000), got {m!r}.")
        count = self.nchannels if self.channels is None else len(tuple(self.channels))
        object.__setattr__(self, "channels", make_names("channel", self.channels, count, "y"))
        object.__setattr__(self, "nchannels", count)

    @property
    def nin(self) -> int:
        """Number of filtered channels."""
        return self.nchannels

    @property
    def nref(self) -> int:
        """No reference."""
        return 0

    @property
    def nout(self) -> int:
        """One output per channel."""
        return self.nchannels

    def init(self) -> MedianState:
        """An empty (unprimed) window."""
        return MedianState(np.zeros((self.nchannels, self.window)), 0, False)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled ``step`` (:func:`rotorlab.laws.kernels.median_step`); state
        ``[window row-major | pos | primed]`` from ``init()``."""
        from rotorlab.sim.kernels import Kernel, state_rows

        s = self.init()
        flat = np.concatenate([s.window.reshape(-1), [float(s.pos), float(s.primed)]])
        return Kernel(
            functions={
                "step": "rotorlab.laws.kernels:median_step",
                "estimate": "rotorlab.laws.kernels:no_state_estimate",
            },
            data=(int(self.window),),
            state=state_rows(ctx.n_runs, flat),
            label="MedianFilter",
        )

    def step(
        self, state: MedianState, y: np.ndarray, r: np.ndarray
    ) -> tuple[np.ndarray, MedianState]:
        """Median of the window after inserting ``y`` (shape (channels,))."""
        w = state.window.copy()
        if state.primed:
            w[:, state.pos] = y
        else:
            w[:, :] = np.asarray(y, dtype=float)[:, None]
        out = np.sort(w, axis=1)[:, self.window // 2]
        return out, MedianState(w, (state.pos + 1) % self.window, True)
