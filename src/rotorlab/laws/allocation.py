"""Rotor allocation with priorities: the flight controller's mixer stage.

A multirotor law commands ``u = (thrust, tau_x, tau_y, tau_z)``; the rotors can only
deliver ``0 <= F_i <= f_max``. Clipping each rotor on its own (what the airframe does to
an infeasible command) changes all four inputs at once: near full collective thrust it
wipes out the roll torque that was meant to stop a rotation, and the vehicle flips.
:class:`RotorPriorityAllocation` instead returns the feasible command that keeps, in
order of priority,

1. the roll and pitch torques (scaled down together, direction kept, only if no
   collective thrust can hold them),
2. the collective thrust (shifted as little as possible to make room for 1 with some
   fraction ``s`` in [0, 1] of the commanded yaw torque),
3. the yaw torque (the largest fraction ``s`` that fits with 1 and 2: on a quadrotor yaw
   costs the most rotor thrust per N m, ``1 / (4 kappa)``),

the priorities of PX4's and Betaflight's mixers. A feasible command is returned
unchanged. :class:`Allocated` puts it at the output of a controller, so that an
estimator downstream (:class:`~rotorlab.laws.OutputFeedback`) sees the command the
rotors really get.

Mixer convention: ``u = M F`` with ``F`` the rotor thrusts (N); the collective thrust
must be shared equally (``M⁻¹``'s first column constant), as in the "+" and "×"
layouts; the second and third inputs are the roll and pitch torques, the fourth yaw.
Step 1 holds the roll/pitch part when its rotor spread fits in ``[0, f_max]``; in those
layouts (opposite rotors spin the same way) a yaw torque never narrows that spread, so
a feasible command is returned unchanged.

Step 2 exactly: the pairs ``(c, s)`` (collective share per rotor, yaw fraction) with
every rotor in its limits form a convex polygon; its projection on ``c`` is an interval
whose ends are at vertices, i.e. at ``s = 0``, ``s = 1`` or where two rotor limits
cross, so it is found by evaluating those (at most 30) candidate ``s``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import as_matrix, frozen, real_array
from rotorlab.errors import ArgumentTypeError, DimensionError, ParameterError
from rotorlab.laws.base import finite_number

__all__ = ["Allocated", "RotorPriorityAllocation"]


def _times(v: np.ndarray, A: np.ndarray) -> np.ndarray:
    """``v @ A.T`` over the last axis, each entry summed over ``j = 0, 1, ...`` in order.

    Not BLAS: one command and a batch get the same bits (BLAS sums a vector and a matrix
    product in different orders, with or without fused multiply-adds), and so does the
    compiled kernel (:mod:`rotorlab.laws.allocation_kernels`).
    """
    out = v[..., 0, None] * A[:, 0]
    for j in range(1, A.shape[1]):
        out = out + v[..., j, None] * A[:, j]
    return out


def _command(u: ArrayLike) -> np.ndarray:
    """``u`` as a float array with 4 entries in its last axis (RotorlabError otherwise)."""
    us = u if type(u) is np.ndarray and u.dtype == np.float64 else real_array("u", u)
    if us.shape[-1:] != (4,):
        raise DimensionError(
            f"u must have 4 entries (thrust, tau_x, tau_y, tau_z) in its last axis, got "
            f"shape {us.shape}."
        )
    return us


@dataclass(frozen=True, eq=False)
class RotorPriorityAllocation:
    """Priority desaturation of ``u = (thrust, tau_x, tau_y, tau_z)`` (module docstring).

    Parameters
    ----------
    mixer : (4, 4) array_like
        ``M`` with ``u = M F`` (rotor thrusts F in N), invertible, with an equal share
        of the collective thrust on every rotor.
    f_max : float
        Largest rotor thrust (N), > 0; the smallest is 0.
    """

    mixer: np.ndarray
    f_max: float
    _Minv: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        M = real_array("mixer", self.mixer)
        if M.shape != (4, 4):
            raise DimensionError(f"mixer must be 4 x 4 (u = M F), got shape {M.shape}.")
        M = as_matrix("mixer", M, (4, 4))  # finite
        f_max = finite_number("f_max (the largest rotor thrust, N)", self.f_max)
        if not f_max > 0.0:
            raise ParameterError(f"f_max must be a positive rotor thrust (N), got {self.f_max!r}.")
        with np.errstate(all="ignore"):  # entries near 1e308: refused as singular below
            try:
                sv = np.linalg.svd(M, compute_uv=False)
            except np.linalg.LinAlgError:
                sv = np.array([np.inf, 0.0])
            cond = float(sv[0] / sv[-1]) if sv[-1] > 0.0 else np.inf
        Minv = np.linalg.inv(M) if cond < 1e12 else None
        if Minv is None or not np.all(np.isfinite(Minv)):
            raise ParameterError(
                "mixer is singular (or numerically so, condition number "
                f"{cond:.3g}): the rotors cannot produce every u; check its rows (thrust, "
                "roll, pitch, yaw torque per rotor thrust)."
            )
        c = Minv[:, 0]
        if not (c[0] > 0.0 and np.allclose(c, c[0], rtol=1e-9, atol=0.0)):
            raise ParameterError(
                "the mixer must share the collective thrust equally over the rotors "
                f"(first column of M^-1 constant and positive), got {c}."
            )
        object.__setattr__(self, "mixer", frozen(M.copy()))
        object.__setattr__(self, "f_max", f_max)
        object.__setattr__(self, "_Minv", frozen(Minv))

    @classmethod
    def for_model(cls, model: Any) -> RotorPriorityAllocation:
        """From a model with ``rotor_thrusts_to_inputs`` and ``params.max_rotor_thrust``
        (e.g. :class:`~rotorlab.models.Quadrotor6DOF`)."""
        to_inputs = getattr(model, "rotor_thrusts_to_inputs", None)
        params = getattr(model, "params", None)
        if not callable(to_inputs) or not hasattr(params, "max_rotor_thrust"):
            raise ArgumentTypeError(
                "RotorPriorityAllocation.for_model needs a model with rotor_thrusts_to_inputs "
                f"and params.max_rotor_thrust (e.g. Quadrotor6DOF), got {type(model).__name__}; "
                "or build RotorPriorityAllocation(mixer, f_max) directly."
            )
        M = np.asarray(to_inputs(np.eye(4))).T
        return cls(M, params.max_rotor_thrust)

    @property
    def inverse_mixer(self) -> np.ndarray:
        """``M⁻¹`` (4, 4), read-only: rotor thrusts (N) of a command (the C emitter's)."""
        return self._Minv

    def rotor_thrusts(self, u: ArrayLike) -> np.ndarray:
        """``F = M⁻¹ u`` (N), shape ``(..., 4)``, without limits."""
        us = _command(u)
        with np.errstate(over="ignore", invalid="ignore"):  # |u| near 1e308: inf thrusts
            return _times(us, self._Minv)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled allocation: ``allocate(p, U, OUT)``, ``OUT (N, 4)`` the allocated
        ``U`` (:func:`rotorlab.laws.allocation_kernels.rotor_priority_allocate`, the
        arithmetic of :meth:`__call__`; ``OUT`` may be ``U``); no state."""
        from rotorlab.sim.kernels import Kernel

        return Kernel(
            functions={"allocate": "rotorlab.laws.allocation_kernels:rotor_priority_allocate"},
            data=(self._Minv, self.mixer, float(self.f_max)),
            state=np.zeros((ctx.n_runs, 0)),
            label="RotorPriorityAllocation",
        )

    def __call__(self, u: ArrayLike) -> np.ndarray:
        """The allocated command, shape of ``u`` (``(4,)`` or ``(N, 4)``).

        A command with a NaN or inf entry, or one so large that the rotor thrusts
        overflow (entries near 1e308), is allocated as NaN in all four inputs (a
        diverging controller stays visible: the simulator ends such a run as diverged).
        """
        us = _command(u)
        with np.errstate(all="ignore"):  # non-finite commands: NaN rows, set below
            out = self._allocate(us)
            bad = ~(np.isfinite(us).all(axis=-1) & np.isfinite(out).all(axis=-1))
        if bad.any():
            out = np.where(bad[..., None], np.nan, out)
        return out

    def _allocate(self, us: np.ndarray) -> np.ndarray:
        fm = self.f_max
        share = self._Minv[0, 0]  # rotor thrust per N of collective thrust
        zero = np.zeros(us.shape[:-1])
        rp = self.rotor_thrusts(np.stack([zero, us[..., 1], us[..., 2], zero], axis=-1))
        yaw = self.rotor_thrusts(np.stack([zero, zero, zero, us[..., 3]], axis=-1))
        # 1. roll/pitch: fit the spread of the rotor thrusts into [0, f_max]
        spread = rp.max(axis=-1) - rp.min(axis=-1)
        rp = rp * np.minimum(1.0, fm / np.maximum(spread, 1e-300))[..., None]
        # 2. collective: the share closest to the command for which some yaw fraction
        # s in [0, 1] fits; lines c >= -rp_i - s y_i (lower) and c <= fm - rp_i - s y_i
        q = np.concatenate([-rp, fm - rp], axis=-1)  # intercepts of the 8 limit lines
        slope = np.concatenate([-yaw, -yaw], axis=-1)
        j, k = np.triu_indices(8, 1)
        dm = slope[..., j] - slope[..., k]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            cross = np.where(dm != 0.0, (q[..., k] - q[..., j]) / dm, 0.0)
        cand = np.concatenate(
            [np.zeros((*us.shape[:-1], 1)), np.ones((*us.shape[:-1], 1)), cross], axis=-1
        )
        cand = np.clip(cand, 0.0, 1.0)[..., None]  # (..., 30, 1)
        lines = q[..., None, :] + cand * slope[..., None, :]  # (..., 30, 8)
        lower, upper = lines[..., :4].max(axis=-1), lines[..., 4:].min(axis=-1)
        ok = lower <= upper + 1e-12 * fm  # s = 0 always is (step 1)
        c_lo = np.where(ok, lower, np.inf).min(axis=-1)
        c_hi = np.where(ok, upper, -np.inf).max(axis=-1)
        c = np.clip(share * us[..., 0], c_lo, c_hi)
        base = c[..., None] + rp
        # 3. yaw: the largest fraction s in [0, 1] with base + s yaw inside the limits
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            up = np.where(yaw > 0.0, (fm - base) / yaw, np.inf)
            down = np.where(yaw < 0.0, -base / yaw, np.inf)
        s = np.clip(np.minimum(up.min(axis=-1), down.min(axis=-1)), 0.0, 1.0)
        f = np.clip(base + s[..., None] * yaw, 0.0, fm)  # clip: round-off only
        return _times(f, self.mixer)


@dataclass(frozen=True, eq=False)
class Allocated:
    """A controller followed by a :class:`RotorPriorityAllocation` (Controller protocol).

    ``step`` (and ``step_measured``, if the inner controller has it) return
    ``allocation(u_inner)``; state, sizes and names are the inner controller's.
    """

    inner: Any
    allocation: RotorPriorityAllocation

    def __post_init__(self) -> None:
        if not isinstance(self.allocation, RotorPriorityAllocation):
            raise ArgumentTypeError(
                "Allocated needs a RotorPriorityAllocation as its allocation, got "
                f"{type(self.allocation).__name__}; build one with "
                "RotorPriorityAllocation(mixer, f_max) or RotorPriorityAllocation.for_model(m)."
            )
        missing = [a for a in ("nin", "nref", "nout", "init", "step") if not hasattr(self.inner, a)]
        nout = getattr(self.inner, "nout", None)
        if missing or isinstance(nout, bool) or not isinstance(nout, (int, np.integer)):
            raise ArgumentTypeError(
                "Allocated needs a controller (nin, nref, nout, init, step: the Controller "
                f"protocol of rotorlab.laws) as its inner law, got {type(self.inner).__name__}"
                + (f" (no {', '.join(missing)})." if missing else f" (nout = {nout!r}).")
            )
        if int(nout) != 4:
            raise DimensionError(
                f"the allocation takes 4 inputs (thrust, tau_x, tau_y, tau_z); the controller "
                f"outputs {self.inner.nout}."
            )

    @property
    def nin(self) -> int:
        return int(self.inner.nin)

    @property
    def nref(self) -> int:
        return int(self.inner.nref)

    @property
    def nout(self) -> int:
        return 4

    @property
    def measured_index(self) -> Any:
        """The inner controller's ``measured_index`` (None if it has none): where its
        integrated outputs sit in the measurement (:meth:`step_measured`)."""
        return getattr(self.inner, "measured_index", None)

    def init(self) -> Any:
        return self.inner.init()

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled composition (templates :data:`_STEP`, :data:`_STEP_MEASURED`,
        :data:`_ESTIMATE`): the inner controller's kernel (child ``c0``: ``step``, and
        ``step_measured`` / ``estimate`` when it has them), then the allocation's
        (child ``c1``) on the command in place; the state is the inner controller's."""
        from rotorlab.sim.kernels import Kernel, kernel_of

        inner = kernel_of(self.inner, ctx, "controller")
        if isinstance(inner, str):
            return inner
        if "step" not in inner.functions:
            return f"its controller's kernel ({inner.label}) has no step"
        alloc = kernel_of(self.allocation, ctx, "allocation")
        if isinstance(alloc, str):
            return alloc
        functions = {"step": _STEP}
        if "step_measured" in inner.functions:
            functions["step_measured"] = _STEP_MEASURED
        if "estimate" in inner.functions:
            functions["estimate"] = _ESTIMATE
        return Kernel(
            functions=functions,
            data=(),
            state=inner.state,
            children=(inner, alloc),
            label="Allocated",
        )

    def step(self, state: Any, x: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, Any]:
        u, s = self.inner.step(state, x, r)
        return self.allocation(u), s

    def step_measured(
        self, state: Any, x: np.ndarray, r: np.ndarray, y: np.ndarray
    ) -> tuple[np.ndarray, Any]:
        u, s = self.inner.step_measured(state, x, r, y)
        return self.allocation(u), s


# The compiled Allocated (rotorlab.sim.kernels templates): p = ((), controller data,
# allocation data); the state is the controller's.
_STEP = """
def {name}(p, S, X, R, U):
    {c0.step}(p[1], S, X, R, U)
    {c1.allocate}(p[2], U, U)
"""

_STEP_MEASURED = """
def {name}(p, S, X, R, YS, U):
    {c0.step_measured}(p[1], S, X, R, YS, U)
    {c1.allocate}(p[2], U, U)
"""

_ESTIMATE = """
def {name}(p, S, E):
    {c0.estimate}(p[1], S, E)
"""
