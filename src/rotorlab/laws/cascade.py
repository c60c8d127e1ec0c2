"""Position / attitude cascade: an outer law sets thrust and attitude, an inner law the torques.

003's structure (fig. 4): the outer position law (e.g. :class:`~rotorlab.laws.ESSPC`)
maps the state and the position reference to ``(thrust, phi_r, theta_r, psi_r)``; the
inner attitude law (e.g. :class:`~rotorlab.laws.NonlinearHinfAttitude`) maps the state
and ``(phi_r, theta_r, psi_r)`` to the body torques. The cascade commands
Quadrotor6DOF's ``(thrust, tau_x, tau_y, tau_z)``.

Multi-rate: the cascade runs at the inner law's period; the outer law runs at the first
sample and then every ``outer_every`` samples, its command held in between (003: the
outer sampling time is "large enough for steady-state rotation"). Both laws see the same
measurement ``y``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from rotorlab.errors import DimensionError, ParameterError
from rotorlab.laws.base import signal

__all__ = ["CascadeState", "PositionAttitudeCascade"]


class CascadeState(NamedTuple):
    """State of :class:`PositionAttitudeCascade`.

    ``outer``, ``inner``: the two laws' states; ``held``: the outer command (..., 4) in
    force; ``phase``: samples since the outer law last ran, modulo ``outer_every`` (0
    means it runs now).
    """

    outer: Any
    inner: Any
    held: np.ndarray
    phase: int


@dataclass(frozen=True, eq=False)
class PositionAttitudeCascade:
    """Outer position law -> (thrust, attitude references) -> inner attitude law -> torques.

    Parameters
    ----------
    outer : Controller
        ``nout = 4``: ``(thrust [N], phi_r, theta_r, psi_r [rad])``.
    inner : Controller
        ``nin`` equal to the outer's, ``nref = 3`` (the attitude references), ``nout = 3``
        (body torques, N m).
    outer_every : int
        The outer law runs every ``outer_every`` samples of the cascade (>= 1). When both
        laws have a period ``dt``, ``outer.dt`` must be ``outer_every * inner.dt``.
    """

    outer: Any
    inner: Any
    outer_every: int = 1

    def __post_init__(self) -> None:
        for name, law in (("outer", self.outer), ("inner", self.inner)):
            for attr in ("init", "step", "nin", "nref", "nout"):
                if not hasattr(law, attr):
                    raise TypeError(f"{name} must follow the Controller protocol; no {attr!r}.")
        if self.outer.nout != 4:
            raise DimensionError(
                f"outer must output (thrust, phi_r, theta_r, psi_r), got nout={self.outer.nout}."
            )
        if self.inner.nref != 3 or self.inner.nout != 3 or self.inner.nin != self.outer.nin:
            raise DimensionError(
                "inner must take the outer's measurement and (phi_r, theta_r, psi_r) and "
                f"output 3 torques; got nin={self.inner.nin}, nref={self.inner.nref}, "
                f"nout={self.inner.nout}."
            )
        k = self.outer_every
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or int(k) < 1:
            raise ParameterError(f"outer_every must be an integer >= 1, got {k!r}.")
        object.__setattr__(self, "outer_every", int(k))
        do, di = getattr(self.outer, "dt", None), getattr(self.inner, "dt", None)
        if do is not None and di is not None and not math.isclose(do, k * di, rel_tol=1e-9):
            raise ParameterError(
                f"outer.dt = {do} s must be outer_every * inner.dt = {k} * {di} s; make the "
                f"outer period a whole multiple of the inner one."
            )

    @property
    def dt(self) -> float | None:
        """The cascade's period: the inner law's (None if it has none)."""
        return getattr(self.inner, "dt", None)

    @property
    def nin(self) -> int:
        """Size of the measurement (the outer law's)."""
        return int(self.outer.nin)

    @property
    def nref(self) -> int:
        """Size of the reference (the outer law's)."""
        return int(self.outer.nref)

    @property
    def nout(self) -> int:
        """4: thrust and three torques."""
        return 4

    def init(self) -> CascadeState:
        """Both laws' initial states; the outer law runs at the first sample."""
        return CascadeState(self.outer.init(), self.inner.init(), np.zeros(4), 0)

    def step(
        self, state: CascadeState, y: np.ndarray, r: np.ndarray
    ) -> tuple[np.ndarray, CascadeState]:
        """``(thrust, tau_x, tau_y, tau_z)`` for measurement ``y`` (..., nin) and reference
        ``r`` (..., nref); other sizes raise DimensionError naming the argument."""
        y = signal("PositionAttitudeCascade", "y", y, int(self.outer.nin), "the measurement")
        r = signal("PositionAttitudeCascade", "r", r, int(self.outer.nref), "the reference")
        so, held = state.outer, state.held
        if state.phase == 0:
            held, so = self.outer.step(so, y, r)
        tau, si = self.inner.step(state.inner, y, held[..., 1:4])
        u = np.concatenate([held[..., 0:1], tau], axis=-1)
        return u, CascadeState(so, si, held, (state.phase + 1) % self.outer_every)

    def attitude_references(self, state: CascadeState) -> np.ndarray:
        """The held outer command ``(thrust, phi_r, theta_r, psi_r)`` in ``state``."""
        return state.held

    def held_commands(self, y: np.ndarray, r: np.ndarray) -> np.ndarray:
        """The held outer command ``(thrust, phi_r, theta_r, psi_r)`` at every sample of a
        run whose measurements were ``y`` (K, nin) and references ``r`` (K, nref).

        The same as stepping the cascade over the samples and reading ``held`` after each
        step (the outer law does not depend on the inner one), with the outer law alone at
        its own samples: ``outer_every`` times fewer steps and no inner law.
        """
        y = np.asarray(y, dtype=float)
        r = np.asarray(r, dtype=float)
        if y.ndim != 2 or r.ndim != 2 or y.shape[0] != r.shape[0]:
            raise DimensionError(
                f"held_commands needs y (K, {self.nin}) and r (K, {self.nref}) of one run, got "
                f"{y.shape} and {r.shape}."
            )
        out = np.empty((y.shape[0], 4))
        so = self.outer.init()
        held = np.zeros(4)
        for k in range(y.shape[0]):
            if k % self.outer_every == 0:
                held, so = self.outer.step(so, y[k], r[k])
            out[k] = held
        return out

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled cascade: the outer and inner laws' kernels composed in the order of
        :meth:`step`, the outer one every ``outer_every`` samples (template
        :data:`rotorlab.laws.cascade_kernels.CASCADE_STEP`)."""
        from rotorlab.laws.cascade_kernels import CASCADE_STEP
        from rotorlab.sim.kernels import Kernel, kernel_of

        outer = kernel_of(self.outer, ctx, "outer law")
        if isinstance(outer, str):
            return outer
        inner = kernel_of(self.inner, ctx, "inner law")
        if isinstance(inner, str):
            return inner
        no, ni = outer.n_state, inner.n_state
        template = (
            CASCADE_STEP.replace("@NOI@", str(no + ni))
            .replace("@NO@", str(no))
            .replace("@PH@", str(no + ni + 4))
        )
        n = ctx.n_runs
        state = np.concatenate([outer.state, inner.state, np.zeros((n, 4)), np.zeros((n, 1))], 1)
        return Kernel(
            functions={"step": template},
            data=(self.outer_every,),
            state=state,
            children=(outer, inner),
            label="PositionAttitudeCascade",
        )
