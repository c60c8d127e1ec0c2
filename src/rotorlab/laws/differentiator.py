"""Rates from measured angles by a filtered backward difference (001's "numerical
differentiation" of the encoders).

Per measured angle ``y_i``: ``w[k] = a w[k-1] + (1 - a) (y[k] - y[k-1]) / dt`` with
``a = tau / (tau + dt)``, the backward-Euler discretization of ``s / (tau s + 1)``. The
estimate interleaves angle and rate, ``x̂ = (y_1, w_1, y_2, w_2, ...)``, the state order
of rigs whose states are (angle, rate) pairs (e.g. :class:`~rotorlab.models.Helicopter3DOF`'s
``(p, p_dot, e, e_dot, lam, lam_dot)``). Units: the angles' (rad) and per second.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError, ParameterError

__all__ = ["DifferentiatorState", "EncoderDifferentiator"]


class DifferentiatorState(NamedTuple):
    """State of :class:`EncoderDifferentiator`: previous angles and rates (..., k) each, and
    the last estimate ``xhat`` (..., 2 k)."""

    y_prev: np.ndarray
    rate: np.ndarray
    xhat: np.ndarray


def _interleave(y: np.ndarray, w: np.ndarray) -> np.ndarray:
    return np.stack([y, w], axis=-1).reshape(*np.shape(y)[:-1], 2 * np.shape(y)[-1])


@dataclass(frozen=True, eq=False)
class EncoderDifferentiator:
    """Angles measured, rates by a filtered difference (Estimator protocol, current form).

    The estimate at k uses y[k]; the command is not used (``ninputs`` only states how
    many commands the rig has, so that the differentiator composes with a controller in
    :class:`~rotorlab.laws.OutputFeedback`).

    Parameters
    ----------
    dt : float
        Sample time in s.
    tau : float
        Filter time constant in s (> 0): larger is smoother and slower.
    nangles : int
        Number of measured angles (the estimate has ``2 nangles`` states).
    ncommands : int
        Number of the rig's commands (not used by the filter).
    y0 : (nangles,) array_like, optional
        The angles before the first sample (default zeros: no derivative kick at rest).
    """

    dt: float
    tau: float
    nangles: int
    ncommands: int
    y0: ArrayLike | None = None
    form: ClassVar[str] = "current"
    estimate_needs_u: ClassVar[bool] = False

    def __post_init__(self) -> None:
        for name in ("dt", "tau"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0.0):
                raise ParameterError(f"EncoderDifferentiator {name} must be > 0 s, got {v}.")
            object.__setattr__(self, name, v)
        for name in ("nangles", "ncommands"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ParameterError(f"EncoderDifferentiator {name} must be an integer >= 1.")
        k = int(self.nangles)
        y0 = np.zeros(k) if self.y0 is None else np.array(self.y0, dtype=float)
        if y0.shape != (k,):
            raise DimensionError(f"y0 must hold the {k} angles, got shape {y0.shape}.")
        y0.setflags(write=False)
        object.__setattr__(self, "y0", y0)

    @property
    def nstates(self) -> int:
        """``2 nangles``: each angle and its rate."""
        return 2 * int(self.nangles)

    @property
    def ninputs(self) -> int:
        """The rig's commands (not used)."""
        return int(self.ncommands)

    @property
    def noutputs(self) -> int:
        """The measured angles."""
        return int(self.nangles)

    @property
    def smoothing(self) -> float:
        """The filter pole ``a = tau / (tau + dt)`` (0: plain difference)."""
        return self.tau / (self.tau + self.dt)

    def init(self) -> DifferentiatorState:
        """Angles at ``y0``, rates zero."""
        y0 = np.asarray(self.y0)
        zero = np.zeros(self.noutputs)
        return DifferentiatorState(y0.copy(), zero, _interleave(y0, zero))

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled estimator (:mod:`rotorlab.laws.kernels`: ``differentiator_*``);
        state ``[y_prev | rate | xhat]`` from ``init()``."""
        from rotorlab.sim.kernels import Kernel, state_rows

        s = self.init()
        return Kernel(
            functions={
                "estimate": "rotorlab.laws.kernels:differentiator_estimate",
                "predict": "rotorlab.laws.kernels:differentiator_predict",
                "estimate_of": "rotorlab.laws.kernels:differentiator_estimate_of",
            },
            data=(float(self.tau), float(self.dt), int(self.nangles)),
            state=state_rows(ctx.n_runs, np.concatenate([s.y_prev, s.rate, s.xhat])),
            label="EncoderDifferentiator",
        )

    def estimate_of(self, state: DifferentiatorState) -> np.ndarray:
        """The last estimate held in ``state`` (x̂[k-1])."""
        return state.xhat

    def _rate(self, state: DifferentiatorState, y: np.ndarray) -> np.ndarray:
        a = self.tau / (self.tau + self.dt)
        return a * state.rate + (1.0 - a) * (y - state.y_prev) / self.dt

    def estimate(self, state: DifferentiatorState, y: np.ndarray) -> np.ndarray:
        """x̂[k] from the angles y[k] and the filter state."""
        return _interleave(np.asarray(y, dtype=float), self._rate(state, y))

    def predict(
        self, state: DifferentiatorState, y: np.ndarray, u: np.ndarray
    ) -> DifferentiatorState:
        """Store y[k] and the filtered rates (``u`` is not used)."""
        ya = np.asarray(y, dtype=float)
        w = self._rate(state, ya)
        return DifferentiatorState(ya, w, _interleave(ya, w))

    def step(
        self, state: DifferentiatorState, y: np.ndarray, u: np.ndarray
    ) -> tuple[np.ndarray, DifferentiatorState]:
        """(estimate at k, state at k+1)."""
        s = self.predict(state, y, u)
        return s.xhat, s
