"""Integral tracking about a moving reference (004 eq. 13-14 along a trajectory).

Sign convention (docs/conventions.md): ``u = u_ref - Kx (x - x_ref) - Kz z`` with the
integrators ``z+ = z + (p_ref - p)`` of the tracked outputs; ``A - B Kx`` is the
closed loop of the state part. The reference is ``r = (x_ref (n), u_ref (m))``, a
trajectory and its feedforward input (e.g. from a flatness map,
:meth:`rotorlab.models.Quadrotor6DOF.flat_state_input`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError
from rotorlab.laws.base import matrix, ro
from rotorlab.laws.state_feedback import IntegralStateFeedback

__all__ = ["TrackingIntegral"]


@dataclass(frozen=True, eq=False)
class TrackingIntegral:
    """LQI about a moving reference: ``u = u_ref - Kx (x - x_ref) - Kz z``.

    A Controller wrapping an :class:`~rotorlab.laws.IntegralStateFeedback` ``inner`` built
    on the extended state ``ξ = (x - x_ref, u_ref - u_eq)`` with gains ``[Kx, -I]`` (so
    the feedforward ``u_ref`` passes through the inner law's saturation and anti-windup)
    and tracked rows ``[C_s, 0]``; the integrators take ``p_ref - p``
    (``z+ = z + r - y_s``, 004 eq. 13). The reference is ``r = (x_ref (n), u_ref (m))``.
    ``step_measured`` integrates the measured outputs ``y[measured_index]`` instead (for
    :class:`~rotorlab.laws.OutputFeedback` with ``integrate="measurement"``).

    Build it with :meth:`from_gains`; the fields are the public array views the C
    emitter and the compiled simulator read.

    Parameters
    ----------
    inner : IntegralStateFeedback
        On ξ (n + m states), with ``q`` tracked outputs.
    n : int
        Number of plant states.
    u_eq : (m,) ndarray
        The equilibrium input of the design (N, N m, V, ...).
    C_s : (q, n) ndarray
        Tracked outputs of the plant state (``p_ref = C_s x_ref``).
    measured_index : tuple of int
        Where the tracked outputs sit in the measurement ``y``.
    states, references : tuple of str
        Names of x and r (for plots and generated code).
    """

    inner: IntegralStateFeedback
    n: int
    u_eq: np.ndarray
    C_s: np.ndarray
    measured_index: tuple[int, ...]
    states: tuple[str, ...] = ()
    references: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        m = int(np.shape(self.u_eq)[0])
        if self.inner.nin != self.n + m:
            raise DimensionError(
                f"the inner LQI must act on (x - x_ref, u_ref - u_eq), {self.n} + {m} states, "
                f"got {self.inner.nin}; build it with TrackingIntegral.from_gains."
            )
        if np.shape(self.C_s) != (self.inner.nref, self.n):
            raise DimensionError(
                f"C_s must be ({self.inner.nref}, {self.n}), got {np.shape(self.C_s)}."
            )
        if len(self.measured_index) != self.inner.nref:
            raise DimensionError(
                f"measured_index needs {self.inner.nref} entries (one per tracked output), got "
                f"{self.measured_index}."
            )

    @classmethod
    def from_gains(
        cls,
        Kx: ArrayLike,
        Kz: ArrayLike,
        C_s: ArrayLike,
        *,
        u_eq: ArrayLike,
        u_min: ArrayLike | None = None,
        u_max: ArrayLike | None = None,
        anti_windup: str = "clamping",
        measured_index: tuple[int, ...] | None = None,
        states: tuple[str, ...] = (),
        references: tuple[str, ...] = (),
    ) -> TrackingIntegral:
        """From the LQI gains ``Kx`` (m, n), ``Kz`` (m, q) and the tracked rows ``C_s`` (q, n).

        ``measured_index`` defaults to ``0..q-1`` (the tracked outputs first in y).
        """
        Kx_ = np.asarray(Kx, dtype=float)
        m, n = Kx_.shape
        Cs = matrix("C_s", C_s, (None, n))
        q = Cs.shape[0]
        idx = tuple(range(q)) if measured_index is None else tuple(int(i) for i in measured_index)
        inner = IntegralStateFeedback(
            np.hstack([Kx_, -np.eye(m)]),
            Kz,
            np.hstack([Cs, np.zeros((q, m))]),
            u_eq=u_eq,
            u_min=u_min,
            u_max=u_max,
            anti_windup=anti_windup,
            measured_index=idx,
        )
        return cls(inner, n, ro(np.asarray(u_eq, dtype=float)), Cs, idx, states, references)

    @property
    def nin(self) -> int:
        """Number of plant states fed back."""
        return self.n

    @property
    def nref(self) -> int:
        """``n + m``: the reference state and the reference input."""
        return self.n + int(self.u_eq.shape[0])

    @property
    def nout(self) -> int:
        """Number of commands."""
        return self.inner.nout

    def init(self) -> Any:
        """The inner LQI's state (integrators at zero)."""
        return self.inner.init()

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled ``step`` and ``step_measured`` (:mod:`rotorlab.laws.kernels`:
        ``tracking_*``, the inner LQI's arithmetic on ξ); state the inner integrators."""
        from rotorlab.sim.kernels import Kernel, readonly, state_rows

        functions = {
            "step": "rotorlab.laws.kernels:tracking_step",
            "estimate": "rotorlab.laws.kernels:no_state_estimate",
        }
        if self.inner.measured_index is not None:
            functions["step_measured"] = "rotorlab.laws.kernels:tracking_step_measured"
        return Kernel(
            functions=functions,
            data=(
                self.inner.kernel_data(),
                int(self.n),
                readonly(self.u_eq),
                readonly(np.asarray(self.C_s, dtype=float).T),
            ),
            state=state_rows(ctx.n_runs, self.init().z),
            label="TrackingIntegral",
        )

    def _xi(self, x: np.ndarray, r: np.ndarray) -> np.ndarray:
        n = self.n
        x, r = np.asarray(x), np.asarray(r)
        # a batch of states with one reference (or the converse): broadcast the batch axes
        lead = np.broadcast_shapes(x.shape[:-1], r.shape[:-1])
        parts = [x - r[..., :n], r[..., n:] - self.u_eq]
        return np.concatenate([np.broadcast_to(a, (*lead, a.shape[-1])) for a in parts], axis=-1)

    def step(self, state: Any, x: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, Any]:
        """Command for the state ``x`` (..., n) and ``r = (x_ref, u_ref)``."""
        xi = self._xi(x, r)
        zero = np.zeros((*xi.shape[:-1], self.inner.nref))
        return self.inner.step(state, xi, zero)

    def step_measured(
        self, state: Any, x: np.ndarray, r: np.ndarray, y: np.ndarray
    ) -> tuple[np.ndarray, Any]:
        """As :meth:`step`, integrating ``p_ref - y[measured_index]``."""
        p_ref = r[..., : self.n] @ self.C_s.T
        return self.inner.step_measured(state, self._xi(x, r), p_ref, y)
