"""Rest-to-rest minimum-jerk (quintic) transfer between two points.

The minimum-jerk move of duration ``T`` from rest at ``p0`` to rest at ``p1`` (Flash and
Hogan 1985) is the quintic with zero velocity and acceleration at both ends::

    p(t) = p0 + (p1 - p0) s(τ),   τ = (t - t0) / T clipped to [0, 1],
    s(τ) = 10 τ³ - 15 τ⁴ + 6 τ⁵,
    ṡ = (30 τ² - 60 τ³ + 30 τ⁴) / T,   s̈ = (60 τ - 180 τ² + 120 τ³) / T².

Before ``t0`` it holds ``p0``, after ``t0 + T`` it holds ``p1`` (velocity and
acceleration zero outside the move; the position and its first two derivatives are
continuous, the jerk jumps at the ends). Peak speed ``15/8 |Δp| / T`` at mid-move, peak
acceleration ``10 / √3 |Δp| / T²`` at ``τ = 1/2 ∓ √3/6``. Units: whatever the points are
in (m for positions), seconds for time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import real_array
from rotorlab.errors import DimensionError, ParameterError

__all__ = ["QuinticReference", "QuinticTransfer"]


@dataclass(frozen=True, eq=False)
class QuinticTransfer:
    """Minimum-jerk rest-to-rest move from ``start`` to ``end`` (module docstring).

    Parameters
    ----------
    start, end : (n,) array_like
        The two points (finite, same size).
    duration : float
        Length ``T`` of the move, s (> 0).
    t0 : float
        Start time of the move, s (default 0).
    """

    start: ArrayLike
    end: ArrayLike
    duration: float
    t0: float = 0.0

    def __post_init__(self) -> None:
        p0 = np.array(real_array("start", self.start), dtype=float).reshape(-1)
        p1 = np.array(real_array("end", self.end), dtype=float).reshape(-1)
        if p0.shape != p1.shape or p0.size == 0:
            raise DimensionError(
                f"start and end must be non-empty and of one size, got {p0.size} and {p1.size}."
            )
        if not (np.all(np.isfinite(p0)) and np.all(np.isfinite(p1))):
            raise ParameterError("start and end must be finite.")
        T, t0 = float(self.duration), float(self.t0)
        if not (math.isfinite(T) and T > 0.0):
            raise ParameterError(f"duration must be a positive time in s, got {self.duration!r}.")
        if not math.isfinite(t0):
            raise ParameterError(f"t0 must be a finite time in s, got {self.t0!r}.")
        p0.setflags(write=False)
        p1.setflags(write=False)
        for name, v in (("start", p0), ("end", p1), ("duration", T), ("t0", t0)):
            object.__setattr__(self, name, v)

    @property
    def size(self) -> int:
        """Number of coordinates n."""
        return int(np.shape(self.start)[0])

    @property
    def peak_speed(self) -> float:
        """``15/8 |Δp| / T`` (at mid-move), in the points' unit per s."""
        return 15.0 / 8.0 * float(np.linalg.norm(self._delta())) / float(self.duration)

    @property
    def peak_acceleration(self) -> float:
        """``10/√3 |Δp| / T²``, in the points' unit per s²."""
        T = float(self.duration)
        return 10.0 / math.sqrt(3.0) * float(np.linalg.norm(self._delta())) / (T * T)

    def _delta(self) -> np.ndarray:
        return np.asarray(self.end) - np.asarray(self.start)

    def derivatives(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at the times ``t`` (scalar or (K,)):
        arrays of shape ``(*t.shape, n)``."""
        tt = np.asarray(t, dtype=float)
        T = float(self.duration)
        tau = np.clip((tt - float(self.t0)) / T, 0.0, 1.0)[..., None]
        inside = ((tt > float(self.t0)) & (tt < float(self.t0) + T))[..., None]
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
        ds = np.where(inside, 30.0 * tau**2 * (1.0 - tau) ** 2 / T, 0.0)
        dds = np.where(inside, 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (T * T), 0.0)
        d = self._delta()
        return np.asarray(self.start) + s * d, ds * d, dds * d

    def stacked(self, t: float) -> np.ndarray:
        """``(p, v, a)`` at the time ``t`` as one (3 n,) vector (e.g. the position,
        velocity and acceleration references of :class:`~rotorlab.laws.ESSPC`)."""
        p, v, a = self.derivatives(float(t))
        return np.concatenate([p, v, a])


@dataclass(frozen=True, eq=False)
class QuinticReference:
    """``r(t) = (p, v, a, tail)``: a :class:`QuinticTransfer`'s stacked position, velocity
    and acceleration followed by constant channels (e.g. :class:`~rotorlab.laws.ESSPC`'s
    references with the yaw reference as ``tail``), as the ``fn`` of a
    :class:`~rotorlab.sim.FunctionReference` that has a compiled kernel.

    Parameters
    ----------
    transfer : QuinticTransfer
    tail : array_like
        Constant channels after the ``3 n`` of the move (default none), in their units.
    """

    transfer: QuinticTransfer
    tail: ArrayLike = ()

    def __post_init__(self) -> None:
        if not isinstance(self.transfer, QuinticTransfer):
            raise ParameterError(
                f"QuinticReference needs a QuinticTransfer, got {type(self.transfer).__name__}."
            )
        tail = np.array(real_array("tail", self.tail), dtype=float).reshape(-1)
        if not np.all(np.isfinite(tail)):
            raise ParameterError(f"tail must be finite, got {tail}.")
        tail.setflags(write=False)
        object.__setattr__(self, "tail", tail)

    @property
    def size(self) -> int:
        """``3 n + len(tail)`` channels."""
        return 3 * self.transfer.size + int(np.shape(self.tail)[0])

    def __call__(self, t: float) -> np.ndarray:
        """The reference at ``t`` s, shape (size,)."""
        return np.concatenate([self.transfer.stacked(t), np.asarray(self.tail)])

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled reference
        (:func:`rotorlab.planning.quintic_kernels.quintic_reference_step`)."""
        from rotorlab.sim.kernels import Kernel, readonly

        tr = self.transfer
        data = (
            readonly(tr.start),
            readonly(np.asarray(tr.end) - np.asarray(tr.start)),
            float(tr.duration),
            float(tr.t0),
            readonly(self.tail),
        )
        return Kernel(
            functions={"step": "rotorlab.planning.quintic_kernels:quintic_reference_step"},
            data=data,
            state=np.zeros((ctx.n_runs, 0)),
            label="QuinticReference",
        )
