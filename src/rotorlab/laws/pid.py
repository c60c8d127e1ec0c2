"""Discrete PID controller, one independent loop per channel.

For channel i at step k (all arrays of shape (..., p), gains per channel)::

    P[k] = Kp (b r[k] - y[k])
    I[k] = I[k-1] + Ki dt e[k-1] (+ anti-windup term),   e = r - y      (forward Euler)
    D[k] = a D[k-1] + (Kd / (Tf + dt)) (q[k] - q[k-1]),  q = c r - y,  a = Tf / (Tf + dt)
    u[k] = sat(P[k] + I[k] + D[k])

The derivative is the backward-Euler discretization of ``Kd s / (Tf s + 1)`` acting on
``c r - y``: with the default setpoint weight ``c = 0`` it differentiates the measurement
only (no derivative kick on reference steps). ``Tf = 0`` gives the plain backward
difference. The filter can be given as ``N`` instead (MATLAB's parallel form
``Kd s / (s/N + 1)``, i.e. ``Tf = 1 / N``). ``b`` is the proportional setpoint weight
(default 1).

Anti-windup when the output limits are active:

- ``"clamping"``: the integrator is not updated when the output is saturated and
  ``Ki e`` has the sign that pushes further into saturation.
- ``"back-calculation"``: ``I[k+1] = I[k] + Ki dt e[k] + (dt / Tt) (u[k] - u_unsat[k])``;
  the tracking time ``Tt`` defaults to ``dt`` (the whole excess removed in one step).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import make_names, real_array
from rotorlab.errors import DimensionError, InvalidOptionError, ParameterError
from rotorlab.laws.base import limits, positive_seconds, ro
from rotorlab.laws.state_feedback import ANTI_WINDUP

__all__ = ["PID", "PIDState"]


class PIDState(NamedTuple):
    """State of :class:`PID` (each of shape (..., p)).

    ``integral`` is I[k] (the integral part of u[k]), ``derivative`` D[k-1] and
    ``q_prev`` the previous derivative signal q[k-1] = c r[k-1] - y[k-1].
    """

    integral: np.ndarray
    derivative: np.ndarray
    q_prev: np.ndarray


def _channels(name: str, value: ArrayLike | None, p: int | None, default: float) -> np.ndarray:
    if value is None:
        return np.full(1 if p is None else p, default)
    a = np.atleast_1d(real_array(name, value))
    if a.ndim != 1:
        raise DimensionError(f"{name} must be a scalar or a 1-D per-channel array, got {a.shape}.")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} must be finite, got {a}.")
    return a


@dataclass(frozen=True, eq=False)
class PID:
    """Discrete PID with filtered derivative, setpoint weights and anti-windup.

    Parameters
    ----------
    Kp, Ki, Kd : scalar or (p,) array_like
        Proportional, integral (1/s) and derivative (s) gains per channel (parallel form).
    dt : float
        Sample time in seconds (> 0).
    Tf : scalar or (p,) array_like, optional
        Derivative filter time constant in seconds (>= 0). Give at most one of Tf, N;
        neither means Tf = 0.
    N : scalar or (p,) array_like, optional
        Derivative filter coefficient in 1/s (> 0), Tf = 1/N.
    b, c : scalar or (p,) array_like
        Setpoint weights of the proportional (default 1) and derivative (default 0) parts.
    u_min, u_max : scalar or (p,) array_like, optional
        Output limits.
    anti_windup : {"none", "clamping", "back-calculation"}
    Tt : scalar or (p,) array_like, optional
        Back-calculation tracking time in seconds (default dt).
    channels : sequence of str, optional
        Channel (command) names.

    A scalar is broadcast over the channels; the number of channels p is the longest
    per-channel argument. ``step(state, y, r)`` takes y, r of shape (..., p).
    """

    Kp: ArrayLike
    Ki: ArrayLike
    Kd: ArrayLike
    dt: float
    Tf: ArrayLike | None = None
    N: ArrayLike | None = None
    b: ArrayLike = 1.0
    c: ArrayLike = 0.0
    u_min: ArrayLike | None = None
    u_max: ArrayLike | None = None
    anti_windup: str = "none"
    Tt: ArrayLike | None = None
    channels: Sequence[str] | None = None
    _kidt: np.ndarray = field(init=False, repr=False)
    _a: np.ndarray = field(init=False, repr=False)
    _bd: np.ndarray = field(init=False, repr=False)
    _kpb: np.ndarray = field(init=False, repr=False)
    _kbc: np.ndarray = field(init=False, repr=False)
    _kp: np.ndarray = field(init=False, repr=False)
    _c: np.ndarray = field(init=False, repr=False)
    _lo: np.ndarray = field(init=False, repr=False)
    _hi: np.ndarray = field(init=False, repr=False)
    _sat: bool = field(init=False, repr=False)
    _mode: int = field(init=False, repr=False)

    def __post_init__(self) -> None:
        dt = positive_seconds("dt", self.dt)
        if self.Tf is not None and self.N is not None:
            raise ParameterError("give the derivative filter as Tf or as N (Tf = 1/N), not both.")
        raw = {
            "Kp": _channels("Kp", self.Kp, None, 0.0),
            "Ki": _channels("Ki", self.Ki, None, 0.0),
            "Kd": _channels("Kd", self.Kd, None, 0.0),
            "b": _channels("b", self.b, None, 1.0),
            "c": _channels("c", self.c, None, 0.0),
        }
        if self.N is not None:
            Nf = _channels("N", self.N, None, 1.0)
            if np.any(Nf <= 0.0):
                raise ParameterError(f"N must be > 0 (1/s), got {Nf}; use Tf=0 for no filter.")
            raw["Tf"] = 1.0 / Nf
        else:
            raw["Tf"] = _channels("Tf", self.Tf, None, 0.0)
        if self.Tt is not None:
            raw["Tt"] = _channels("Tt", self.Tt, None, dt)
        p = max(len(v) for v in raw.values())
        vals = {}
        for name, v in raw.items():
            if len(v) not in (1, p):
                raise DimensionError(
                    f"{name} has {len(v)} entries but other gains have {p}; give a scalar or "
                    f"{p} per-channel values."
                )
            vals[name] = ro(np.broadcast_to(v, (p,)))
        Tt = vals.get("Tt", ro(np.full(p, dt)))
        if np.any(vals["Tf"] < 0.0):
            raise ParameterError(f"Tf must be >= 0 seconds, got {vals['Tf']}.")
        if np.any(Tt <= 0.0):
            raise ParameterError(f"Tt must be > 0 seconds, got {Tt}.")
        if self.anti_windup not in ANTI_WINDUP:
            raise InvalidOptionError(
                f"anti_windup must be one of {ANTI_WINDUP}, got {self.anti_windup!r}."
            )
        if self.Tt is not None and self.anti_windup != "back-calculation":
            raise InvalidOptionError(
                "Tt is the back-calculation tracking time; pass it only with "
                "anti_windup='back-calculation'."
            )
        lo, hi, sat = limits(self.u_min, self.u_max, p)
        if self.anti_windup != "none" and not sat:
            raise InvalidOptionError(
                f"anti_windup={self.anti_windup!r} needs output limits: give u_min and/or "
                "u_max, or use anti_windup='none'."
            )
        set_ = object.__setattr__
        for name in ("Kp", "Ki", "Kd", "b", "c", "Tf"):
            set_(self, name, vals[name])
        set_(self, "N", None if self.N is None else ro(1.0 / vals["Tf"]))
        set_(self, "Tt", Tt)
        set_(self, "dt", dt)
        set_(self, "u_min", lo)
        set_(self, "u_max", hi)
        set_(self, "channels", make_names("channel", self.channels, p, "u"))
        Tf, Kd = vals["Tf"], vals["Kd"]
        set_(self, "_kidt", ro(vals["Ki"] * dt))
        set_(self, "_a", ro(Tf / (Tf + dt)))
        set_(self, "_bd", ro(Kd / (Tf + dt)))
        set_(self, "_kpb", ro(vals["Kp"] * vals["b"]))
        set_(self, "_kbc", ro(dt / Tt))
        set_(self, "_kp", vals["Kp"])
        set_(self, "_c", vals["c"])
        set_(self, "_lo", lo)
        set_(self, "_hi", hi)
        set_(self, "_sat", sat)
        set_(self, "_mode", ANTI_WINDUP.index(self.anti_windup))

    @property
    def nin(self) -> int:
        """Number of measured channels."""
        return len(self._a)

    @property
    def nref(self) -> int:
        """Number of references (one per channel)."""
        return len(self._a)

    @property
    def nout(self) -> int:
        """Number of commands (one per channel)."""
        return len(self._a)

    def init(
        self,
        y0: ArrayLike | None = None,
        r0: ArrayLike | None = None,
        integral0: ArrayLike | None = None,
    ) -> PIDState:
        """Initial state.

        ``y0``, ``r0`` set the previous derivative signal q[-1] = c r0 - y0 (default 0:
        pass the first measurement to avoid a derivative kick at k = 0); ``integral0``
        is I[0] (default 0, e.g. the trim command for bumpless start). Batch
        dimensions are allowed.
        """
        p = self.nin
        y = np.zeros(p) if y0 is None else np.array(y0, dtype=float)
        r = np.zeros(p) if r0 is None else np.array(r0, dtype=float)
        i0 = np.zeros(p) if integral0 is None else np.array(integral0, dtype=float)
        for name, v in (("y0", y), ("r0", r), ("integral0", i0)):
            if v.ndim == 0 or v.shape[-1] != p:
                raise DimensionError(f"{name} must have shape (..., {p}), got {v.shape}.")
        q = self._c * r - y
        shape = np.broadcast_shapes(q.shape, i0.shape)
        return PIDState(
            np.broadcast_to(i0, shape).copy(), np.zeros(shape), np.broadcast_to(q, shape).copy()
        )

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled ``step`` (:func:`rotorlab.laws.kernels.pid_step`); state
        ``[integral | derivative | q_prev]`` from ``init()``."""
        from rotorlab.sim.kernels import Kernel, state_rows

        s = self.init()
        return Kernel(
            functions={
                "step": "rotorlab.laws.kernels:pid_step",
                "estimate": "rotorlab.laws.kernels:no_state_estimate",
            },
            data=(
                self._c,
                self._a,
                self._bd,
                self._kpb,
                self._kp,
                self._kidt,
                self._kbc,
                self._lo,
                self._hi,
                bool(self._sat),
                int(self._mode),
            ),
            state=state_rows(ctx.n_runs, np.concatenate([s.integral, s.derivative, s.q_prev])),
            label="PID",
        )

    def step(self, state: PIDState, y: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, PIDState]:
        """Command for measurement ``y`` and reference ``r`` (each (..., p))."""
        integral = state.integral
        q = self._c * r - y
        d = self._a * state.derivative + self._bd * (q - state.q_prev)
        v = self._kpb * r - self._kp * y + integral + d
        e = r - y
        if not self._sat:
            return v, PIDState(integral + self._kidt * e, d, q)
        u = np.minimum(np.maximum(v, self._lo), self._hi)
        di = self._kidt * e
        if self._mode == 1:
            push = ((v > self._hi) & (di > 0.0)) | ((v < self._lo) & (di < 0.0))
            di = np.where(push, 0.0, di)
        elif self._mode == 2:
            di = di + self._kbc * (u - v)
        return u, PIDState(integral + di, d, q)
