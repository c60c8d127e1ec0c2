"""LQR scheduled along the reference: the gain re-designed at every sample.

A linear design made at hover is wrong in an aggressive manoeuvre: at 50° of tilt and
1.8 g the thrust no longer acts vertically and the Euler-angle rates no longer equal the
body rates. :class:`ScheduledStateFeedback` linearizes the model at the current
reference ``(x_ref, u_ref)`` each sample (complex step, exact to round-off), discretizes
it (zero-order hold, one matrix exponential) and advances the discrete Riccati
recursion ``iterations`` steps from the previous sample's ``P``
(:func:`rotorlab.design.riccati_step`)::

    P <- Q + Aᵀ P A - Aᵀ P B (R + Bᵀ P B)⁻¹ Bᵀ P A,    K = (R + Bᵀ P B)⁻¹ Bᵀ P A

so that at a reference held constant ``P`` converges to the stabilizing DARE solution of
that point (and ``K`` to :func:`rotorlab.design.lqr`'s), and along a moving reference it
tracks the frozen-time LQR with a lag of a few samples. The law is

    u = sat(u_ref - K (x - x_ref))

with the sign convention of docs/conventions.md (A - B K is the closed loop) and state ``P`` (the
Riccati matrix, ``(n, n)``; ``(N, n, n)`` for a batch).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike

from rotorlab._arrays import frozen, make_names, real_array
from rotorlab.design._checks import weight_matrix
from rotorlab.design.lqr import riccati_step
from rotorlab.errors import ArgumentTypeError, DimensionError, NonFiniteError, ParameterError
from rotorlab.laws.base import limits, positive_seconds

__all__ = ["ScheduledStateFeedback"]

_H = 1e-20  # complex step


@dataclass(frozen=True, eq=False)
class ScheduledStateFeedback:
    """Frozen-time LQR about the reference ``r = (x_ref (n), u_ref (m))`` (module docstring).

    Parameters
    ----------
    model : Model
        Continuous nonlinear model ``ẋ = f(x, u)``, complex-safe (see
        :func:`rotorlab.modeling.linearize`), vectorized over a leading axis.
    dt : float
        Sample time (s) of the law (the zero-order hold of the discretization).
    Q : (n, n) array_like
        State weight, symmetric positive semidefinite.
    R : (m, m) array_like
        Input weight, symmetric positive definite.
    P0 : (n, n) array_like
        Riccati matrix to start from, e.g. ``lqr(plant, Q, R).P`` of the design point.
    iterations : int
        Riccati steps per sample (>= 1).
    u_min, u_max : scalar or (m,) array_like, optional
        Limits of the command.
    states, inputs : sequence of str, optional
        Signal names (defaults ``x0..``, ``u0..``).
    """

    model: Any
    dt: float
    Q: ArrayLike
    R: ArrayLike
    P0: ArrayLike
    iterations: int = 3
    u_min: ArrayLike | None = None
    u_max: ArrayLike | None = None
    states: Sequence[str] | None = None
    inputs: Sequence[str] | None = None
    _lo: np.ndarray = field(init=False, repr=False)
    _hi: np.ndarray = field(init=False, repr=False)
    _sat: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n, m = _model_sizes(self.model)
        Q = weight_matrix("Q", self.Q, n, definite=False, what="state weight").matrix
        R = weight_matrix("R", self.R, m, definite=True, what="input weight").matrix
        P0 = weight_matrix("P0", self.P0, n, definite=False, what="initial Riccati matrix")
        P0 = P0.matrix
        dt = positive_seconds("dt (the law's sample time)", self.dt)
        if (
            isinstance(self.iterations, (bool, np.bool_))
            or not isinstance(self.iterations, (int, np.integer))
            or self.iterations < 1
        ):
            raise ParameterError(f"iterations must be an integer >= 1, got {self.iterations!r}.")
        lo, hi, sat = limits(self.u_min, self.u_max, m)
        set_ = object.__setattr__
        set_(self, "Q", frozen(np.array(Q)))
        set_(self, "R", frozen(np.array(R)))
        set_(self, "P0", frozen(0.5 * (P0 + P0.T)))
        set_(self, "dt", dt)
        set_(self, "iterations", int(self.iterations))
        set_(self, "u_min", lo)
        set_(self, "u_max", hi)
        set_(self, "states", make_names("state", self.states, n, "x"))
        set_(self, "inputs", make_names("input", self.inputs, m, "u"))
        set_(self, "_lo", lo)
        set_(self, "_hi", hi)
        set_(self, "_sat", sat)

    @property
    def nin(self) -> int:
        return int(self.model.nstates)

    @property
    def nref(self) -> int:
        return int(self.model.nstates) + int(self.model.ninputs)

    @property
    def nout(self) -> int:
        return int(self.model.ninputs)

    def init(self) -> np.ndarray:
        """The Riccati matrix ``P0``."""
        return np.array(self.P0)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled law: the complex-step Jacobian by the model's compiled right-hand
        side (template :data:`_KERNEL`, child the model's kernel), then
        :func:`rotorlab.laws.kernels.scheduled_command` (zero-order hold, Riccati steps,
        the command); state ``P`` row-major, ``(N, n²)``.

        Where the NumPy law raises NonFiniteError (a non-finite command) the compiled
        command is non-finite and the loop ends the run as diverged.
        """
        from rotorlab.sim.kernels import Kernel, kernel_of, readonly, state_rows

        mk = kernel_of(self.model, ctx, "model")
        if isinstance(mk, str):
            return mk
        nd = int(getattr(self.model, "ndisturbances", 0))
        why = _complex_rhs(mk, self.nin, self.nout, nd)
        if why:
            return why
        helper = Kernel(
            functions={"command": "rotorlab.laws.kernels:scheduled_command"},
            data=(
                readonly(self.Q),
                readonly(self.R),
                float(self.dt),
                int(self.iterations),
                self._lo,
                self._hi,
                bool(self._sat),
            ),
            state=np.zeros((ctx.n_runs, 0)),
            label="ScheduledStateFeedback_command",
        )
        return Kernel(
            functions={
                "step": _KERNEL.replace("@ND@", str(nd)),
                "estimate": "rotorlab.laws.kernels:no_state_estimate",
            },
            data=(),
            state=state_rows(ctx.n_runs, np.asarray(self.init()).reshape(-1)),
            children=(mk, helper),
            label="ScheduledStateFeedback",
        )

    def discrete_model(self, x_ref: ArrayLike, u_ref: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``(A, B)`` of the zero-order-hold discretization of f linearized at the point."""
        n, m = self.nin, self.nout
        xr, ur = real_array("x_ref", x_ref), real_array("u_ref", u_ref)
        if xr.shape != (n,) or ur.shape != (m,):
            raise DimensionError(
                f"discrete_model needs x_ref of shape ({n},) and u_ref of shape ({m},), got "
                f"{xr.shape} and {ur.shape}."
            )
        z = np.concatenate([xr, ur])
        if not np.all(np.isfinite(z)):
            raise NonFiniteError(f"the operating point (x_ref, u_ref) must be finite, got {z}.")
        Z = np.tile(z.astype(complex), (n + m, 1))
        Z[np.arange(n + m), np.arange(n + m)] += 1j * _H
        with np.errstate(all="ignore"):  # a model overflowing at this point: refused below
            J = (self.model.f(Z[:, :n], Z[:, n:]).imag / _H).T  # (n, n + m) = [A_c, B_c]
        if not np.all(np.isfinite(J)):
            raise NonFiniteError(
                "the model's Jacobian at the reference (x_ref, u_ref) is not finite; keep the "
                "reference within the model's range."
            )
        E = np.zeros((n + m, n + m))
        E[:n] = J * self.dt
        Phi = sla.expm(E)
        return Phi[:n, :n], Phi[:n, n:]

    def gain(self, P: np.ndarray, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``iterations`` Riccati steps (:func:`rotorlab.design.riccati_step`) from P for
        (A, B), and the gain of the last P: returns ``(K, P')``."""
        Q, R = np.asarray(self.Q), np.asarray(self.R)  # validated arrays: no copy
        for _ in range(self.iterations):
            P = riccati_step(P, A, B, Q, R)[1]
        PB = P @ B
        return np.linalg.solve(R + B.T @ PB, PB.T @ A), P

    def _step1(self, P: np.ndarray, x: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.nin
        x_ref, u_ref = r[:n], r[n:]
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(r))):
            raise NonFiniteError(
                "the scheduled LQR was given a non-finite "
                + ("state x" if not np.all(np.isfinite(x)) else "reference r = (x_ref, u_ref)")
                + f" ({x if not np.all(np.isfinite(x)) else r}); no command can be computed."
            )
        A, B = self.discrete_model(x_ref, u_ref)
        with np.errstate(all="ignore"):  # overflowing Riccati steps: refused below
            ok = bool(np.all(np.isfinite(A)) and np.all(np.isfinite(B)))
            if ok:
                K, P = self.gain(P, A, B)
                u = u_ref - K @ (x - x_ref)
                ok = bool(np.all(np.isfinite(u)) and np.all(np.isfinite(P)))
        if not ok:
            raise NonFiniteError(
                "the scheduled LQR produced a non-finite command: the model's linearization at "
                "the reference, or the Riccati steps from the state P, overflow; keep the "
                "reference within the model's range and P finite (start from init())."
            )
        if self._sat:
            u = np.minimum(np.maximum(u, self._lo), self._hi)
        return u, P

    def step(self, state: np.ndarray, x: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, Any]:
        """Command for state ``x`` (n,) and reference ``r = (x_ref, u_ref)``; batches
        ``(N, n)`` run sample by sample with a state ``P`` of shape ``(N, n, n)``.

        Wrong shapes or non-numbers raise a :class:`~rotorlab.errors.RotorlabError`; a
        non-finite ``x`` or ``r`` (or a linearization that overflows) raises
        :class:`~rotorlab.errors.NonFiniteError`.
        """
        xs, rs = real_array("x", x), real_array("r", r)
        n = self.nin
        if xs.shape[-1:] != (n,) or rs.shape[-1:] != (self.nref,) or xs.ndim > 2 or rs.ndim > 2:
            raise DimensionError(
                f"x needs {n} and r {self.nref} (x_ref, u_ref) entries in the last "
                f"axis (one sample, or a batch (N, .)); got {xs.shape} and {rs.shape}."
            )
        Ps = real_array("state (the Riccati matrix P)", state)
        if Ps.shape[-2:] != (n, n) or Ps.ndim > 3:
            raise DimensionError(
                f"the state must be the Riccati matrix P of shape ({n}, {n}) (or (N, {n}, {n}) "
                f"for a batch), from init(); got shape {Ps.shape}."
            )
        if xs.ndim == 1:
            if rs.ndim != 1 or Ps.ndim != 2:
                raise DimensionError(
                    f"one sample x {xs.shape} needs one reference ({self.nref},) and one P "
                    f"({n}, {n}); got {rs.shape} and {Ps.shape}."
                )
            return self._step1(Ps, xs, rs)
        N = xs.shape[0]
        if N == 0:
            raise DimensionError(
                f"x has shape {xs.shape}: a batch of no samples; give at least one state."
            )
        if (rs.ndim == 2 and rs.shape[0] != N) or (Ps.ndim == 3 and Ps.shape[0] != N):
            raise DimensionError(
                f"a batch of {N} states needs {N} references and Riccati matrices (or one of "
                f"each); got {rs.shape} and {Ps.shape}."
            )
        Ps = np.broadcast_to(Ps, (N, n, n))
        rs = np.broadcast_to(rs, (N, self.nref))
        out = [self._step1(Ps[k], xs[k], rs[k]) for k in range(N)]
        return np.stack([o[0] for o in out]), np.stack([o[1] for o in out])


def _model_sizes(model: Any) -> tuple[int, int]:
    """(n, m) of a model with ``nstates``, ``ninputs`` and ``f`` (ArgumentTypeError otherwise)."""
    n, m = getattr(model, "nstates", None), getattr(model, "ninputs", None)
    if (
        not callable(getattr(model, "f", None))
        or not all(isinstance(k, (int, np.integer)) and not isinstance(k, bool) for k in (n, m))
        or n < 1  # type: ignore[operator]
        or m < 1  # type: ignore[operator]
    ):
        raise ArgumentTypeError(
            "ScheduledStateFeedback needs a continuous nonlinear model (nstates, ninputs and "
            f"a complex-safe f(x, u), e.g. rotorlab.models.Quadrotor6DOF), got "
            f"{type(model).__name__}."
        )
    return int(n), int(m)  # type: ignore[arg-type]


def _complex_rhs(model_kernel: Any, n: int, m: int, nd: int) -> str:
    """Why the model kernel's ``rhs`` cannot take the complex step, or ``""`` if it can.

    Calls it once with complex states and inputs (numba compiles and caches that version).
    """
    import importlib

    spec = model_kernel.functions.get("rhs", "")
    module, _, attr = spec.partition(":")
    if "def {name}" in spec or not module or not attr:
        return "its model's compiled right-hand side is a composition (no complex step)"
    fn = getattr(importlib.import_module(module), attr)
    xc, uc = np.zeros(n, dtype=complex), np.zeros(m, dtype=complex)
    try:
        fn(model_kernel.full_data(), xc, uc, np.zeros(nd), np.zeros(n, dtype=complex))
    except Exception as exc:  # numba's typing errors: the rhs is real-only
        return (
            "its model's compiled right-hand side does not take complex numbers "
            f"(complex-step linearization): {type(exc).__name__}"
        )
    return ""


# The compiled ScheduledStateFeedback.step: p = ((), model data, command data); the
# Jacobian [A_c, B_c] at r = (x_ref, u_ref) by the complex step of the model's rhs, one
# column per perturbed state or input, as discrete_model does with model.f.
_KERNEL = """
def {name}(p, S, X, R, U):
    N = X.shape[0]
    n = X.shape[1]
    m = U.shape[1]
    H = 1e-20
    xc = np.empty(n, dtype=np.complex128)
    uc = np.empty(m, dtype=np.complex128)
    d = np.zeros(@ND@)
    fc = np.empty(n, dtype=np.complex128)
    J = np.empty((n, n + m))
    for i in range(N):
        for k in range(n + m):
            for a in range(n):
                xc[a] = complex(R[i, a], 0.0)
            for a in range(m):
                uc[a] = complex(R[i, n + a], 0.0)
            if k < n:
                xc[k] += 1j * H
            else:
                uc[k - n] += 1j * H
            {c0.rhs}(p[1], xc, uc, d, fc)
            for a in range(n):
                J[a, k] = fc[a].imag / H
        {c1.command}(p[2], S, i, X[i], R[i], J, U[i])
"""
