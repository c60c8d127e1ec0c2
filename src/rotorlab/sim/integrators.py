"""Integrators that advance the plant over one law period (objects, not strings).

Every integrator has the same pure interface::

    state = integrator.init(dt_law)
    adv = integrator.advance(f, x, T, state)      # -> Advance(x, state, failure)

``f(x) -> x_dot`` is the plant right-hand side with the input and the disturbance held
(zero-order hold), ``x`` has shape ``(..., n)`` (leading batch dimensions), ``T`` is the
law period in seconds. A failure (non-finite state, step size underflow) is reported
in ``adv.failure`` as a message, never raised, so the loop can stop the run cleanly.

- :class:`RK4`: classical fixed-step Runge-Kutta; the period is split into
  ``ceil(T / dt)`` equal substeps (so the substep never exceeds ``dt``).
- :class:`Euler`: forward Euler with the same substep rule (for teaching; order 1).
- :class:`DormandPrince`: adaptive RK5(4) of Dormand and Prince (the pair of MATLAB's
  ``ode45`` and SciPy's ``RK45``) with FSAL and a PI-free standard step controller;
  over a batch the step is accepted only when the worst element meets the tolerance.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from rotorlab.errors import InvalidOptionError, InvalidTimeStepError

__all__ = ["RK4", "Advance", "DormandPrince", "Euler", "Integrator", "substeps"]

RHS = Callable[[np.ndarray], np.ndarray]


class Advance(NamedTuple):
    """Result of one :meth:`advance`: the new state, the integrator state, a failure."""

    x: np.ndarray
    state: Any
    failure: str | None


def _positive(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InvalidTimeStepError(f"{name} must be a positive number of seconds, got {value!r}.")
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise InvalidTimeStepError(f"{name} must be a positive finite number, got {v}.")
    return v


def substeps(T: float, dt: float) -> int:
    """Number of equal substeps ``ceil(T / dt)`` of a period ``T`` with substep <= ``dt``.

    A ratio within 1e-9 of an integer counts as that integer, so ``T = 0.01``,
    ``dt = 0.001`` gives 10 substeps despite ``0.01 / 0.001 = 10.000000000000002``.
    """
    ratio = T / dt
    near = round(ratio)
    if near >= 1 and abs(ratio - near) <= 1e-9 * near:
        return int(near)
    return max(1, math.ceil(ratio))


def _nonfinite(x: np.ndarray) -> bool:
    return not np.isfinite(x).all()


class Integrator(ABC):
    """Base of the integrators: ``init(T) -> state``, ``advance(f, x, T, state)``."""

    def init(self, T: float) -> Any:
        """Integrator state at the start of a run (law period ``T``)."""
        return None

    @abstractmethod
    def advance(self, f: RHS, x: np.ndarray, T: float, state: Any = None) -> Advance:
        """Integrate ``x' = f(x)`` over one law period ``T`` from ``x`` (batch-capable)."""


@dataclass(frozen=True)
class RK4(Integrator):
    """Classical 4th-order Runge-Kutta with fixed substep at most ``dt`` seconds.

    The law period ``T`` is split into ``n = ceil(T / dt)`` equal substeps ``h = T / n``.
    """

    dt: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "dt", _positive("RK4 dt", self.dt))

    def advance(self, f: RHS, x: np.ndarray, T: float, state: Any = None) -> Advance:
        """Advance ``x`` by ``T`` seconds (``ceil(T/dt)`` RK4 substeps)."""
        n = substeps(T, self.dt)
        h = T / n
        h2 = 0.5 * h
        h6 = h / 6.0
        for _ in range(n):
            k1 = f(x)
            k2 = f(x + h2 * k1)
            k3 = f(x + h2 * k2)
            k4 = f(x + h * k3)
            x = x + h6 * (k1 + 2.0 * (k2 + k3) + k4)
        if _nonfinite(x):
            return Advance(x, state, "the state became non-finite")
        return Advance(x, state, None)

    def compiled_kernel(self, ctx: Any, model: Any) -> Any:
        """The compiled integrator (:mod:`rotorlab.sim.kernels`): ``advance(p, x, u, d, W)``
        advances one state in place over a law period with the model kernel's ``rhs``
        (the expressions of :meth:`advance`, element by element)."""
        return _fixed_step_kernel(self, ctx, model, _RK4_TEMPLATE, "rk4")


@dataclass(frozen=True)
class Euler(Integrator):
    """Forward Euler with fixed substep at most ``dt`` seconds (order 1; for teaching)."""

    dt: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "dt", _positive("Euler dt", self.dt))

    def advance(self, f: RHS, x: np.ndarray, T: float, state: Any = None) -> Advance:
        """Advance ``x`` by ``T`` seconds (``ceil(T/dt)`` Euler substeps)."""
        n = substeps(T, self.dt)
        h = T / n
        for _ in range(n):
            x = x + h * f(x)
        if _nonfinite(x):
            return Advance(x, state, "the state became non-finite")
        return Advance(x, state, None)

    def compiled_kernel(self, ctx: Any, model: Any) -> Any:
        """The compiled integrator, as :meth:`RK4.compiled_kernel` (one Euler step per substep)."""
        return _fixed_step_kernel(self, ctx, model, _EULER_TEMPLATE, "euler")


# The compiled fixed-step integrators: p = ((h, nsub), model data); W (5, n) work rows.
_RK4_TEMPLATE = """
def {name}(p, x, u, d, W):
    h = p[0][0]
    nsub = int(p[0][1])
    pm = p[1]
    n = x.shape[0]
    k1 = W[0]
    k2 = W[1]
    k3 = W[2]
    k4 = W[3]
    xt = W[4]
    h2 = 0.5 * h
    h6 = h / 6.0
    for _ in range(nsub):
        {c0.rhs}(pm, x, u, d, k1)
        for i in range(n):
            xt[i] = x[i] + h2 * k1[i]
        {c0.rhs}(pm, xt, u, d, k2)
        for i in range(n):
            xt[i] = x[i] + h2 * k2[i]
        {c0.rhs}(pm, xt, u, d, k3)
        for i in range(n):
            xt[i] = x[i] + h * k3[i]
        {c0.rhs}(pm, xt, u, d, k4)
        for i in range(n):
            x[i] = x[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
"""

_EULER_TEMPLATE = """
def {name}(p, x, u, d, W):
    h = p[0][0]
    nsub = int(p[0][1])
    pm = p[1]
    n = x.shape[0]
    k1 = W[0]
    for _ in range(nsub):
        {c0.rhs}(pm, x, u, d, k1)
        for i in range(n):
            x[i] = x[i] + h * k1[i]
"""


def _tuple_template(n: int, rk4: bool) -> str:
    """The fixed-step template on a state held as an ``n``-tuple (``derivatives`` of the
    model kernel takes and returns tuples), element by element the expressions above."""
    xs = ", ".join(f"x[{i}]" for i in range(n))

    def comb(expr: str) -> str:
        return "(" + ", ".join(expr.format(i=i) for i in range(n)) + ",)"

    lines = [
        "def {{name}}(p, x, u, d, W):",
        "    h = p[0][0]",
        "    nsub = int(p[0][1])",
        "    pm = p[1][0]",
        "    h2 = 0.5 * h",
        "    h6 = h / 6.0",
        f"    xs = ({xs},)",
        "    for _ in range(nsub):",
        "        k1 = {{c0.derivatives}}(xs, u, d, pm)",
    ]
    if rk4:
        lines += [
            "        k2 = {{c0.derivatives}}(" + comb("xs[{i}] + h2 * k1[{i}]") + ", u, d, pm)",
            "        k3 = {{c0.derivatives}}(" + comb("xs[{i}] + h2 * k2[{i}]") + ", u, d, pm)",
            "        k4 = {{c0.derivatives}}(" + comb("xs[{i}] + h * k3[{i}]") + ", u, d, pm)",
            "        xs = "
            + comb("xs[{i}] + h6 * (k1[{i}] + 2.0 * (k2[{i}] + k3[{i}]) + k4[{i}])"),
        ]
    else:
        lines.append("        xs = " + comb("xs[{i}] + h * k1[{i}]"))
    lines += [f"    for i in range({n}):", "        x[i] = xs[i]"]
    return "\n".join(lines).replace("{{", "{").replace("}}", "}")


def _fixed_step_kernel(integ: Any, ctx: Any, model: Any, template: str, label: str) -> Any:
    from rotorlab.sim.kernels import Kernel

    n = substeps(ctx.dt, integ.dt)
    if "derivatives" in model.functions:
        template = _tuple_template(int(ctx.x0.shape[1]), label == "rk4")
    return Kernel(
        functions={"advance": template},
        data=(ctx.dt / n, float(n)),
        state=np.zeros((ctx.n_runs, 0)),
        children=(model,),
        label=label,
    )


# Dormand-Prince 5(4) tableau (Dormand & Prince 1980; Hairer, Norsett, Wanner I, table 5.2)
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_A: tuple[tuple[float, ...], ...] = (
    (),
    (1 / 5,),
    (3 / 40, 9 / 40),
    (44 / 45, -56 / 15, 32 / 9),
    (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
    (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
    (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84),
)
_B5 = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0])
_B4 = np.array([5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])
_E = _B5 - _B4  # error estimate weights


class DPState(NamedTuple):
    """Carry-over of :class:`DormandPrince` between law periods: the next step size."""

    h: float


@dataclass(frozen=True)
class DormandPrince(Integrator):
    """Adaptive explicit Runge-Kutta 5(4) (Dormand-Prince) with error control.

    A step of size ``h`` is accepted when the RMS over the state of
    ``err_i / (atol + rtol * max(|x_i|, |x_new_i|))`` is at most 1; over a batch, when the
    worst element's norm is. The next step is ``h * min(10, max(0.2, 0.9 err^(-1/5)))``.
    The first stage of each step reuses the last stage of the previous one (FSAL) while
    ``f`` is unchanged (within one law period); each law period starts with a fresh
    evaluation because the held input changes there. Steps end exactly at the period end.

    Parameters
    ----------
    rtol, atol : float
        Relative and absolute tolerances (> 0).
    max_step : float
        Largest step in seconds (default: the law period).
    first_step : float, optional
        First trial step in seconds; by default the Hairer-Norsett-Wanner estimate
        (``0.01 |x| / |f(x)|`` in the scaled norm) on the first period.
    min_step : float
        Relative step floor: a step smaller than ``min_step * T`` is an underflow, which is
        reported as a failure (default 1e-12).
    """

    rtol: float = 1e-6
    atol: float = 1e-9
    max_step: float | None = None
    first_step: float | None = None
    min_step: float = 1e-12

    def __post_init__(self) -> None:
        for name in ("rtol", "atol", "min_step"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise InvalidOptionError(f"DormandPrince {name} must be a number, got {v!r}.")
            if not math.isfinite(float(v)) or float(v) <= 0.0:
                raise InvalidOptionError(f"DormandPrince {name} must be > 0, got {v}.")
            object.__setattr__(self, name, float(v))
        if self.max_step is not None:
            object.__setattr__(self, "max_step", _positive("DormandPrince max_step", self.max_step))
        if self.first_step is not None:
            object.__setattr__(
                self, "first_step", _positive("DormandPrince first_step", self.first_step)
            )

    def init(self, T: float) -> DPState:
        """No step size yet (0.0 means: estimate it on the first period)."""
        h0 = 0.0 if self.first_step is None else self.first_step
        return DPState(h0)

    def _norm(self, e: np.ndarray, x: np.ndarray, xn: np.ndarray) -> float:
        scale = self.atol + self.rtol * np.maximum(np.abs(x), np.abs(xn))
        r = e / scale
        if r.ndim == 1:
            return math.sqrt(float(np.mean(r * r)))
        return math.sqrt(float(np.max(np.mean(r * r, axis=-1))))

    def _initial_step(self, f: RHS, x: np.ndarray, k1: np.ndarray, hmax: float) -> float:
        # Hairer, Norsett, Wanner I, sect. II.4 (the estimate SciPy uses too)
        scale = self.atol + self.rtol * np.abs(x)
        d0 = _rms(x / scale)
        d1 = _rms(k1 / scale)
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        h0 = min(h0, hmax)
        k2 = f(x + h0 * k1)
        d2 = _rms((k2 - k1) / scale) / h0
        if d1 <= 1e-15 and d2 <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        else:
            h1 = (0.01 / max(d1, d2)) ** (1 / 5)
        return min(100 * h0, h1, hmax)

    def advance(self, f: RHS, x: np.ndarray, T: float, state: Any = None) -> Advance:
        """Advance ``x`` by exactly ``T`` seconds with adaptive steps."""
        hmax = T if self.max_step is None else min(self.max_step, T)
        hmin = self.min_step * T
        h = 0.0 if state is None else float(state.h)
        k1 = f(x)
        if _nonfinite(k1):
            return Advance(x, state, "the state derivative became non-finite")
        if h <= 0.0:
            h = self._initial_step(f, x, k1, hmax)
        h = min(h, hmax)
        t = 0.0
        while True:
            last = t + h >= T * (1.0 - 1e-12)
            hs = T - t if last else h
            ks = [k1]
            for i in range(1, 7):
                a = _A[i]
                dx = a[0] * ks[0]
                for j in range(1, i):
                    if a[j] != 0.0:
                        dx = dx + a[j] * ks[j]
                ks.append(f(x + hs * dx))
            xn = x + hs * (
                _B5[0] * ks[0] + _B5[2] * ks[2] + _B5[3] * ks[3] + _B5[4] * ks[4] + _B5[5] * ks[5]
            )
            err = hs * (
                _E[0] * ks[0]
                + _E[2] * ks[2]
                + _E[3] * ks[3]
                + _E[4] * ks[4]
                + _E[5] * ks[5]
                + _E[6] * ks[6]
            )
            finite = not (_nonfinite(xn) or _nonfinite(ks[6]))
            en = self._norm(err, x, xn) if finite else math.inf
            if not finite:
                x_bad = xn
            if en <= 1.0:
                fac = 10.0 if en == 0.0 else min(10.0, max(0.2, 0.9 * en ** (-0.2)))
                x = xn
                k1 = ks[6]  # FSAL: the last stage is f at the new state
                if last:
                    # a step shortened to land on T says little about the next one:
                    # keep the untruncated proposal unless the error allows more
                    carry = max(h, hs * fac) if hs < h else hs * fac
                    return Advance(x, DPState(min(carry, hmax)), None)
                t += hs
                h = min(hs * fac, hmax)
            else:
                fac = 0.2 if not finite else max(0.2, 0.9 * en ** (-0.2))
                h = hs * fac
                if h < hmin:
                    why = (
                        "the state became non-finite"
                        if not finite
                        else f"the step size underflowed ({h:.3g} s)"
                    )
                    # a non-finite failure returns the non-finite trial state, so the
                    # caller can name the states that blew up
                    return Advance(x if finite else x_bad, DPState(h), why)


def _rms(a: np.ndarray) -> float:
    a2 = a * a
    if a.ndim == 1:
        return math.sqrt(float(np.mean(a2)))
    return math.sqrt(float(np.max(np.mean(a2, axis=-1))))
