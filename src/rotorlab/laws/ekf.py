"""Extended Kalman filter on a nonlinear model's own ``f`` and ``h``.

Model (discrete in time, the plant's continuous dynamics integrated over one period)::

    x[k+1] = Φ(x[k], u[k]) + w[k],     y[k] = h_s(x[k], u[k]) + v[k]

``Φ(x, u)`` advances ``ẋ = f(x, u, d)`` over the law period ``dt`` with ``u`` and the
disturbance ``d`` held (zero-order hold), through a :mod:`rotorlab.sim.integrators`
object (default ``RK4(dt)``: one classical Runge-Kutta step); ``h_s`` is the model's
``h`` restricted to the measured outputs. ``w ~ N(0, Qw)`` and ``v ~ N(0, Rv)`` are
white, uncorrelated, additive: ``Qw`` is the covariance *per step* of the discrete
process noise on the states (a variance, in state units squared, not a standard
deviation and not a continuous intensity), ``Rv`` the covariance of one measurement.

One step at time k, for the measurement ``y[k]`` and the applied command ``u[k]``
(correct, then propagate; observer sign of docs/conventions.md, innovation ``y - ŷ``)::

    H = ∂h_s/∂x (x̂[k|k-1], u[k]),   S = H P H^T + Rv,   K = P H^T S^-1
    x̂[k|k]   = x̂[k|k-1] + K (y[k] - h_s(x̂[k|k-1], u[k]))
    P[k|k]   = (I - K H) P (I - K H)^T + K Rv K^T               (Joseph form)
    x̂[k+1|k] = Φ(x̂[k|k], u[k])
    P[k+1|k] = F P[k|k] F^T + Qw,      F = ∂Φ/∂x (x̂[k|k], u[k])

Jacobians. ``H`` and the continuous ``A(x) = ∂f/∂x`` come from
:func:`rotorlab.modeling.linearize` (complex step by default: exact to round-off). ``F``
is the *exact Jacobian of the prediction step the filter uses*, not ``expm(A dt)``: the
integrator advances the variational system ``(ẋ, Ψ̇) = (f(x), A(x) Ψ)`` from
``(x̂[k|k], I)``, and for an explicit fixed-step Runge-Kutta method (RK4, Euler) that
is the derivative of the x-part of the step (the method commutes with
differentiation), so ``A`` is evaluated at every stage point. Why: the covariance is
then the first-order propagation of the mean map actually applied, and on a linear
model the filter *is* the linear :class:`~rotorlab.laws.KalmanFilter` of the same
discrete map (tested to round-off). The zero-order-hold Jacobian ``expm(A dt)`` at
x̂[k|k] differs from it by the integrator's truncation error, O(dt^5) per step for
RK4. With an adaptive integrator (:class:`~rotorlab.sim.integrators.DormandPrince`)
the step sizes also see Ψ, so ``F`` is the flow's Jacobian to the integrator's
tolerance instead.

Measurements that depend on ``u`` (``D = ∂h/∂u ≠ 0``): the current estimate x̂[k|k]
then needs u[k] (an algebraic loop, see :mod:`rotorlab.laws.base`); ``estimate_needs_u``
is True and only ``step`` works. It is decided from ``D`` at (x0, u = 0) at
construction; when ``estimate`` is allowed it evaluates ``h(x, 0)``.

The state is :class:`~rotorlab.laws.KalmanState` ``(x̂[k|k-1], P[k|k-1])``; states of
shape ``(..., n)`` with covariances ``(..., n, n)`` run as a batch (the Jacobians are
taken per element).

Compiled form: :meth:`ExtendedKalmanFilter.compiled_kernel` (the same complex-step
Jacobians and variational step through the model's and the integrator's kernels, the
algebra in :mod:`rotorlab.laws.ekf_kernels`), equal to this filter to round-off.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import KW_ONLY, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import as_vector, frozen
from rotorlab.errors import (
    DimensionError,
    DomainError,
    InvalidNamesError,
    InvalidOptionError,
    NonFiniteError,
)
from rotorlab.laws.base import check_form, covariance, positive_seconds, ro
from rotorlab.laws.kalman import KalmanState
from rotorlab.modeling.linearize import COMPLEX_STEP, linearize
from rotorlab.modeling.trim import operating_point
from rotorlab.sim.integrators import RK4, Integrator

__all__ = ["ExtendedKalmanFilter"]

LINEARIZATIONS = ("complex-step", "central", "exact")


# ------------------------------------------------------------------ shared (ekf, ukf)
class _NonlinearKalman(ABC):
    """Validation, sizes and the protocol halves shared by the EKF and the UKF (private).

    Subclasses are frozen dataclasses with the fields below; their ``__post_init__``
    calls :meth:`_setup` and they implement ``correct`` and ``_propagate``.
    """

    model: Any
    dt: float
    Qw: Any
    Rv: Any
    x0: Any
    P0: Any
    outputs: Any
    d: Any
    integrator: Any
    form: str
    _idx: np.ndarray
    _n: int
    _m: int
    _p: int
    _u0: np.ndarray
    _current: bool
    _needs_u: bool

    def _setup(self, law: str, *, definite_P0: bool) -> None:
        set_ = object.__setattr__
        model = self.model
        for attr in ("states", "inputs", "outputs", "f", "h"):
            if not hasattr(model, attr):
                raise TypeError(
                    f"{law} needs a rotorlab model (states, inputs, outputs, f(x, u, d), "
                    f"h(x, u)); {type(model).__name__} has no {attr!r}."
                )
        states, inputs = tuple(model.states), tuple(model.inputs)
        known = tuple(model.outputs)
        dist = tuple(getattr(model, "disturbances", ()))
        n, m = len(states), len(inputs)
        check_form(self.form)
        dt = positive_seconds("dt", self.dt)
        set_(self, "dt", dt)
        # measured outputs, by name
        if self.outputs is None:
            names = known
        elif isinstance(self.outputs, str):
            raise InvalidNamesError(
                f"outputs must be a sequence of output names, got the single string "
                f"{self.outputs!r}; write [{self.outputs!r}]."
            )
        else:
            names = tuple(self.outputs)
        for nm in names:
            if nm not in known:
                raise InvalidNamesError(
                    f"{type(model).__name__} has no output {nm!r}; its outputs are {known}."
                )
        if not names or len(set(names)) != len(names):
            raise InvalidNamesError(
                f"outputs must name at least one output, each once; got {names}."
            )
        set_(self, "outputs", names)
        set_(self, "_idx", frozen(np.array([known.index(nm) for nm in names], dtype=np.intp)))
        p = len(names)
        # noise and prior
        set_(self, "Qw", ro(covariance("Qw", self.Qw, n, definite=False)))
        set_(self, "Rv", ro(covariance("Rv", self.Rv, p, definite=True)))
        set_(self, "P0", ro(covariance("P0", self.P0, n, definite=definite_P0)))
        set_(self, "x0", ro(as_vector("x0", self.x0, n)))
        # held disturbance
        if self.d is not None:
            if not dist:
                raise DimensionError(
                    f"{type(model).__name__} has no disturbance inputs; pass d=None."
                )
            set_(self, "d", ro(as_vector("d", self.d, len(dist))))
        # integrator
        if self.integrator is None:
            set_(self, "integrator", RK4(dt=dt))
        elif not isinstance(self.integrator, Integrator):
            raise TypeError(
                "integrator must be a rotorlab.sim.integrators object (RK4(dt=...), "
                f"Euler(...), DormandPrince(...)), got {type(self.integrator).__name__}."
            )
        set_(self, "_n", n)
        set_(self, "_m", m)
        set_(self, "_p", p)
        set_(self, "_u0", ro(np.zeros(m)))
        # does the measurement depend on u?  D at (x0, 0)
        # central differences: exactly 0 for an h that ignores u, and no complex-step
        # warning for models that are not complex-safe
        lin = linearize(model, operating_point(model, self.x0, self._u0, self.d), method="central")
        D = lin.D[self._idx]
        set_(self, "_current", self.form == "current")
        set_(self, "_needs_u", self.form == "current" and bool(np.any(D != 0.0)))

    # ------------------------------------------------------------ sizes
    @property
    def nstates(self) -> int:
        """Number of estimated states (the model's)."""
        return self._n

    @property
    def ninputs(self) -> int:
        """Number of applied commands u (the model's inputs)."""
        return self._m

    @property
    def noutputs(self) -> int:
        """Number of measurements y (the selected outputs)."""
        return self._p

    @property
    def estimate_needs_u(self) -> bool:
        """True for the current form when the measurement depends on u (module docstring)."""
        return self._needs_u

    @property
    def measured_index(self) -> np.ndarray:
        """Indices of the measured outputs in ``model.outputs`` (``y = h(x, u)[idx]``)."""
        return self._idx

    # ------------------------------------------------------------ protocol
    def init(self, x0: ArrayLike | None = None, P0: ArrayLike | None = None) -> KalmanState:
        """Prior ``(x̂[0|-1], P[0|-1])``: ``x0``, ``P0`` or the constructor's (batch allowed)."""
        n = self._n
        x = np.array(self.x0 if x0 is None else x0, dtype=float)
        if x.ndim == 0 or x.shape[-1] != n:
            raise DimensionError(f"x0 must have shape (..., {n}), got {x.shape}.")
        P = np.array(self.P0 if P0 is None else P0, dtype=float)
        if P.ndim < 2 or P.shape[-2:] != (n, n):
            raise DimensionError(f"P0 must have shape (..., {n}, {n}), got {P.shape}.")
        try:
            P = np.broadcast_to(P, (*x.shape[:-1], n, n)).copy()
        except ValueError:
            raise DimensionError(
                f"P0 of shape {P.shape} does not broadcast to the batch of x0 {x.shape}."
            ) from None
        return KalmanState(x, P)

    def estimate_of(self, state: KalmanState) -> np.ndarray:
        """The prediction x̂[k|k-1] held in ``state`` (what a simulator records)."""
        return state.x

    def estimate(self, state: KalmanState, y: np.ndarray) -> np.ndarray:
        """The estimate used at time k: x̂[k|k] (current form) or x̂[k|k-1] (predictor)."""
        if not self._current:
            return state.x
        if self._needs_u:
            raise DomainError(
                "the current-form estimate x̂[k|k] needs u[k] because the measurement "
                "depends on u (D != 0, an algebraic loop); call step(state, y, u) with u "
                "known, or use form='predictor'."
            )
        return self.correct(state, y).x

    def predict(self, state: KalmanState, y: np.ndarray, u: np.ndarray) -> KalmanState:
        """Correct with y[k], then propagate with the applied u[k]: (x̂, P)[k+1|k]."""
        return self.step(state, y, u)[1]

    def step(
        self, state: KalmanState, y: np.ndarray, u: np.ndarray
    ) -> tuple[np.ndarray, KalmanState]:
        """(estimate at time k, state at k+1) for the measurement y[k] and applied u[k]."""
        u = self._input(u)
        filt = self.correct(state, y, u)
        nxt = self._propagate(filt, u)
        return (filt.x if self._current else state.x), nxt

    @abstractmethod
    def correct(
        self, state: KalmanState, y: np.ndarray, u: np.ndarray | None = None
    ) -> KalmanState:
        """Measurement update alone: ``(x̂[k|k], P[k|k])`` (``u`` None: zeros)."""

    @abstractmethod
    def _propagate(self, filt: KalmanState, u: np.ndarray) -> KalmanState:
        """Time update from the filtered ``(x̂[k|k], P[k|k])`` with the applied u[k]."""

    # ------------------------------------------------------------ helpers
    def _input(self, u: np.ndarray | None) -> np.ndarray:
        if u is None:
            return self._u0
        ua = np.asarray(u, dtype=float)
        if ua.ndim == 0 or ua.shape[-1] != self._m:
            raise DimensionError(
                f"u must have shape (..., {self._m}) (the model's inputs "
                f"{tuple(self.model.inputs)}), got {ua.shape}."
            )
        return ua

    def _measurement(self, y: np.ndarray) -> np.ndarray:
        ya = np.asarray(y, dtype=float)
        if ya.ndim == 0 or ya.shape[-1] != self._p:
            raise DimensionError(
                f"y must have shape (..., {self._p}) (the measured outputs {self.outputs}), "
                f"got {ya.shape}."
            )
        return ya

    def _check_state(self, state: KalmanState) -> tuple[np.ndarray, np.ndarray]:
        x, P = np.asarray(state.x, dtype=float), np.asarray(state.P, dtype=float)
        n = self._n
        if x.ndim == 0 or x.shape[-1] != n or P.shape != (*x.shape[:-1], n, n):
            raise DimensionError(
                f"the filter state must hold x of shape (..., {n}) and P of shape (..., {n}, "
                f"{n}) with the same batch, got {x.shape} and {P.shape}; make it with init()."
            )
        return x, P

    def _h(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.asarray(self.model.h(x, u))[..., self._idx]

    def _f(self, u: np.ndarray) -> Any:
        f, d = self.model.f, self.d
        return lambda x: f(x, u, d)

    def _advance(self, f: Any, z: np.ndarray, law: str) -> np.ndarray:
        adv = self.integrator.advance(f, z, self.dt, self.integrator.init(self.dt))
        if adv.failure is not None:
            raise DomainError(
                f"the {law} prediction failed over one period: {adv.failure}. The estimate "
                "has diverged or the integrator step is too coarse: check Qw, Rv and P0, or "
                "pass a finer integrator (e.g. RK4(dt=dt / 10))."
            )
        return np.asarray(adv.x)

    # ------------------------------------------------------------ compiled kernel
    def _kernel_parts(self, ctx: Any, helpers: Sequence[str]) -> tuple[Any, Any, Any] | str:
        """What both filters' kernels share: ``(model kernel, helpers, context)``.

        The model kernel is this filter's own model (its parameters, not the plant's);
        the helpers a child kernel of the functions ``helpers`` of
        :mod:`rotorlab.laws.ekf_kernels` (a template calls them as ``{cK.<name>}``); the
        context the loop's with the filter's period and ``n`` states (the integrator's
        kernel is built from it). A reason string where there is no model kernel.
        """
        from dataclasses import replace

        from rotorlab.sim.kernels import Kernel, kernel_of

        mk = kernel_of(self.model, ctx, "model")
        if isinstance(mk, str):
            return mk
        for role in ("rhs", "h"):
            if role not in mk.functions:
                return f"its model's kernel has no {role!r} function"
        algebra = Kernel(
            functions={fn: f"rotorlab.laws.ekf_kernels:{fn}" for fn in helpers},
            data=(),
            state=np.zeros((ctx.n_runs, 0)),
            label=f"{type(self).__name__}_algebra",
        )
        fctx = replace(ctx, dt=self.dt, x0=np.zeros((ctx.n_runs, self._n)))
        return mk, algebra, fctx

    def _held_d(self) -> np.ndarray:
        """The disturbance held in the prediction (the model's zeros without ``d``)."""
        from rotorlab.sim.kernels import readonly

        nd = len(tuple(getattr(self.model, "disturbances", ())))
        return readonly(np.zeros(nd) if self.d is None else self.d)

    def _kernel_state(self, n_runs: int) -> np.ndarray:
        """The prior ``[x̂[0|-1] | P[0|-1] row-major]`` of every run."""
        from rotorlab.sim.kernels import state_rows

        s = self.init()
        return state_rows(n_runs, np.concatenate([s.x, s.P.reshape(-1)]))


def _symmetric(P: np.ndarray) -> np.ndarray:
    return 0.5 * (P + np.swapaxes(P, -1, -2))


@dataclass(frozen=True, eq=False)
class ExtendedKalmanFilter(_NonlinearKalman):
    """Extended Kalman filter of a nonlinear model (module docstring for the equations).

    Parameters
    ----------
    model : rotorlab.models.Model
        The plant: ``f(x, u, d)`` (continuous, SI units) and ``h(x, u)``, vectorized over
        leading dimensions; complex-safe for the default exact Jacobians.
    dt : float
        Law period in s (the prediction integrates ``f`` over it).
    Qw : (n, n) array_like
        Process-noise covariance per step, on the states (a variance, state units
        squared; not a standard deviation, not a continuous intensity). Symmetric PSD.
    Rv : (p, p) array_like
        Measurement-noise covariance of the measured outputs (variance, output units
        squared), symmetric positive definite.
    x0 : (n,) array_like
        Prior prediction x̂[0|-1] used by ``init``.
    P0 : (n, n) array_like
        Prior covariance P[0|-1] (symmetric PSD).
    outputs : sequence of str, optional
        Names of the measured outputs, in the order of ``y`` (a selection of
        ``model.outputs``; default all of them). ``y = h(x, u)[outputs]``.
    d : (nd,) array_like, optional
        Disturbance held in the prediction (default none: the model's zeros).
    integrator : rotorlab.sim.integrators.Integrator, optional
        How ``f`` is integrated over ``dt`` (default ``RK4(dt=dt)``: one RK4 step).
    form : {"current", "predictor"}
        Which estimate ``estimate``/``step`` return: x̂[k|k] or x̂[k|k-1].
    linearization : {"complex-step", "central", "exact"}
        The ``method`` of :func:`rotorlab.modeling.linearize` for ``A`` and ``H``.

    Notes
    -----
    The state is :class:`~rotorlab.laws.KalmanState`; ``step`` is pure and accepts
    batches ``x̂`` (..., n), ``P`` (..., n, n), ``y`` (..., p), ``u`` (..., m).
    """

    model: Any
    dt: float
    Qw: ArrayLike
    Rv: ArrayLike
    x0: ArrayLike
    P0: ArrayLike
    _: KW_ONLY
    outputs: Sequence[str] | None = None
    d: ArrayLike | None = None
    integrator: Integrator | None = None
    form: str = "current"
    linearization: str = "complex-step"
    _idx: np.ndarray = field(init=False, repr=False)
    _n: int = field(init=False, repr=False)
    _m: int = field(init=False, repr=False)
    _p: int = field(init=False, repr=False)
    _u0: np.ndarray = field(init=False, repr=False)
    _I: np.ndarray = field(init=False, repr=False)
    _current: bool = field(init=False, repr=False)
    _needs_u: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.linearization not in LINEARIZATIONS:
            raise InvalidOptionError(
                f"linearization must be one of {LINEARIZATIONS} (the method of "
                f"rotorlab.modeling.linearize), got {self.linearization!r}."
            )
        self._setup("ExtendedKalmanFilter", definite_P0=False)
        object.__setattr__(self, "_I", ro(np.eye(self._n)))

    # ------------------------------------------------------------ Jacobians
    def _linearized(
        self, x: np.ndarray, u: np.ndarray, *, want_h: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """(f or h at x, ∂f/∂x or ∂h_s/∂x) per batch element, via linearize."""
        n = self._n
        if not np.all(np.isfinite(x)):
            raise DomainError(
                "the EKF estimate became non-finite (the filter diverged); check Qw, Rv, P0 "
                "and the integrator step."
            )
        batch = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        xb = np.broadcast_to(x, (*batch, n))
        ub = np.broadcast_to(u, (*batch, self._m))
        rows = self._p if want_h else n
        val = np.empty((*batch, rows))
        jac = np.empty((*batch, rows, n))
        for i in np.ndindex(*batch):
            try:
                op = operating_point(self.model, xb[i], ub[i], self.d)
            except NonFiniteError as exc:
                raise DomainError(
                    f"the model's f is not finite at the EKF estimate: {exc}"
                ) from exc
            lin = linearize(self.model, op, method=self.linearization)  # type: ignore[arg-type]
            if want_h:
                val[i] = np.asarray(self.model.h(op.x, op.u))[self._idx]
                jac[i] = lin.C[self._idx]
            else:
                val[i] = op.x_dot
                jac[i] = lin.A
        return val, jac

    def transition_jacobian(self, x: ArrayLike, u: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``(Φ(x, u), F = ∂Φ/∂x (x, u))``: one prediction step and its exact Jacobian.

        ``x`` (..., n), ``u`` (..., m); returns arrays (..., n) and (..., n, n).
        """
        xa = np.asarray(x, dtype=float)
        if xa.ndim == 0 or xa.shape[-1] != self._n:
            raise DimensionError(f"x must have shape (..., {self._n}), got {xa.shape}.")
        return self._transition(xa, self._input(np.asarray(u)))

    def _transition(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self._n
        batch = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        z0 = np.concatenate(
            [
                np.broadcast_to(x, (*batch, n)),
                np.broadcast_to(self._I.reshape(-1), (*batch, n * n)),
            ],
            axis=-1,
        )

        def variational(z: np.ndarray) -> np.ndarray:
            fx, A = self._linearized(z[..., :n], u, want_h=False)
            Psi = z[..., n:].reshape(*z.shape[:-1], n, n)
            return np.concatenate([fx, (A @ Psi).reshape(*z.shape[:-1], n * n)], axis=-1)

        z1 = self._advance(variational, z0, "EKF")
        return z1[..., :n], z1[..., n:].reshape(*batch, n, n)

    # ------------------------------------------------------------ the two halves
    def correct(
        self, state: KalmanState, y: np.ndarray, u: np.ndarray | None = None
    ) -> KalmanState:
        """Measurement update alone: ``(x̂[k|k], P[k|k])`` (Joseph form; ``u`` None: zeros).

        With ``u`` None and a measurement that depends on u this raises DomainError
        (module docstring).
        """
        if u is None and self._needs_u:
            raise DomainError(
                "the measurement depends on u (D != 0); pass the applied u to correct()."
            )
        x, P = self._check_state(state)
        ya = self._measurement(y)
        ua = self._input(u)
        yhat, H = self._linearized(x, ua, want_h=True)
        Ht = np.swapaxes(H, -1, -2)
        PHt = P @ Ht
        S = H @ PHt + self.Rv
        # K = P H^T S^-1; S symmetric, so K^T = S^-1 (P H^T)^T
        K = np.swapaxes(np.linalg.solve(S, np.swapaxes(PHt, -1, -2)), -1, -2)
        innov = ya - yhat
        xkk = x + (K @ innov[..., None])[..., 0]
        IKH = self._I - K @ H
        Pkk = IKH @ P @ np.swapaxes(IKH, -1, -2) + K @ self.Rv @ np.swapaxes(K, -1, -2)
        return KalmanState(xkk, _symmetric(Pkk))

    def _propagate(self, filt: KalmanState, u: np.ndarray) -> KalmanState:
        x1, F = self._transition(filt.x, u)
        P1 = F @ filt.P @ np.swapaxes(F, -1, -2) + self.Qw
        return KalmanState(x1, _symmetric(P1))

    # ------------------------------------------------------------ compiled kernel
    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled filter (estimator role of :mod:`rotorlab.laws.kernels`), state
        ``[x̂[k|k-1] | P[k|k-1] row-major]`` ``(N, n + n²)``.

        The arithmetic of :meth:`correct` and :meth:`_propagate`: ``H`` by the complex
        step of the model kernel's ``h`` (template :data:`_HJAC`), ``F`` by this filter's
        integrator's kernel advancing the variational system ``(f(x), A(x) Ψ)`` from
        ``(x̂[k|k], I)`` (template :func:`_variational_template`: ``f`` and the complex
        step ``A`` by the model kernel's ``derivatives``), the Joseph form and the
        covariance products in :mod:`rotorlab.laws.ekf_kernels`. Both sides take their
        derivatives by the complex step, exact to round-off, so the compiled filter
        equals the NumPy one to round-off. Where the NumPy filter raises DomainError (a
        non-finite estimate) the compiled estimate is NaN and the loop ends the run.

        No kernel (a reason) for another ``linearization``, a model without a compiled
        ``derivatives`` or one that is not complex-safe, or an integrator without a
        compiled kernel (:class:`~rotorlab.sim.integrators.DormandPrince`).
        """
        from rotorlab.sim.kernels import Kernel, readonly

        if self.linearization != "complex-step":
            return (
                f"linearization={self.linearization!r} has no compiled form "
                "(the kernel takes complex-step Jacobians)"
            )
        parts = self._kernel_parts(
            ctx, ("filter_unpack", "filter_pack", "ekf_correct", "ekf_propagate")
        )
        if isinstance(parts, str):
            return parts
        mk, helpers, fctx = parts
        if "derivatives" not in mk.functions:
            return (
                "its model's kernel has no 'derivatives' function (the complex-step Jacobian of f)"
            )
        make = getattr(self.integrator, "compiled_kernel", None)
        if make is None:
            return f"its integrator {type(self.integrator).__name__} has no compiled kernel"
        n, m = self._n, self._m
        d = self._held_d()
        why = _complex_model(self, self._u0, (self._n, self._m), mk, d)
        if why:
            return why
        variational = Kernel(
            functions={"rhs": _variational_template(n)},
            data=(COMPLEX_STEP,),
            state=np.zeros((ctx.n_runs, 0)),
            children=(mk,),
            label="EKF_variational",
        )
        ik = make(fctx, variational)
        if isinstance(ik, str):
            return f"its integrator {type(self.integrator).__name__}: {ik}"
        measure = Kernel(
            functions={"hjac": _HJAC},
            data=(
                readonly(self._idx, np.int64),
                COMPLEX_STEP,
                len(tuple(self.model.outputs)),
            ),
            state=np.zeros((ctx.n_runs, 0)),
            children=(mk,),
            label="EKF_measurement",
        )
        data = (
            (readonly(self.Rv), readonly(self.Qw), readonly(self._I)),
            bool(self._current),
            readonly(np.zeros(m)),
            d,
        )
        sizes = {"@N@": str(n), "@NZ@": str(n + n * n)}
        return Kernel(
            functions={
                "estimate": _fill(_EKF_ESTIMATE, sizes),
                "predict": _fill(_EKF_PREDICT, sizes),
                "estimate_of": "rotorlab.laws.kernels:leading_estimate_of",
            },
            data=data,
            state=self._kernel_state(ctx.n_runs),
            children=(ik, measure, helpers),
            label="ExtendedKalmanFilter",
        )


# ------------------------------------------------------------------ compiled templates
def _fill(template: str, sizes: dict[str, str]) -> str:
    for key, value in sizes.items():
        template = template.replace(key, value)
    return template


def _complex_model(law: Any, u0: np.ndarray, sizes: tuple[int, int], mk: Any, d: np.ndarray) -> str:
    """Why the filter's model cannot take the complex step (NumPy or compiled), or ``""``.

    The NumPy side: ``linearize`` at the prior falls back to central differences (with
    NotComplexSafeWarning) for a model that is not complex-safe. The compiled side: the
    model kernel's ``derivatives`` and ``h`` are called once with complex states (numba
    compiles and caches those versions; a real-only kernel fails to type).
    """
    import importlib
    import warnings

    from rotorlab.modeling.linearize import NotComplexSafeWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NotComplexSafeWarning)
        linearize(law.model, operating_point(law.model, law.x0, u0, law.d))
    if any(issubclass(w.category, NotComplexSafeWarning) for w in caught):
        return f"its model {type(law.model).__name__} is not complex-safe (no complex step)"
    fns = []
    for role in ("derivatives", "h"):
        spec = mk.functions[role]
        module, _, attr = spec.partition(":")
        if "def {name}" in spec or not module or not attr:
            return f"its model's compiled {role!r} is a composition (no complex-step check)"
        fns.append(getattr(importlib.import_module(module), attr))
    n, m = sizes
    xc = np.zeros(n, dtype=complex)
    try:
        fns[0](tuple(complex(v) for v in xc), np.zeros(m), np.array(d), mk.data[0])
        fns[1](mk.full_data(), xc, np.zeros(m), np.zeros(len(law.model.outputs), dtype=complex))
    except Exception as exc:  # numba's typing errors: a real-only kernel
        return (
            "its model's compiled derivatives or h do not take complex numbers "
            f"(complex-step Jacobians): {type(exc).__name__}"
        )
    return ""


def _variational_template(n: int) -> str:
    """The model role ``rhs(p, z, u, d, out)`` of the variational system on
    ``z = (x, Ψ row-major)``: ``out = (f(x), A(x) Ψ)`` with ``A`` by the complex step of
    the model kernel's ``derivatives`` (child 0), column by column as
    :func:`rotorlab.modeling.linearize` (``Im f(x + i h e_j) / h``); ``p = ((h,), model
    data)``. Literal ``n``: ``derivatives`` takes the state as an ``n``-tuple."""
    xs = ", ".join(f"z[{i}]" for i in range(n))
    zs = ", ".join(f"zc[{i}]" for i in range(n))
    lines = [
        "def {{name}}(p, z, u, d, out):",
        "    pm = p[1][0]",
        "    hs = p[0][0]",
        f"    r = {{{{c0.derivatives}}}}(({xs},), u, d, pm)",
        *(f"    out[{i}] = r[{i}]" for i in range(n)),
        f"    A = np.empty(({n}, {n}))",
        f"    zc = np.empty({n}, dtype=np.complex128)",
        f"    for a in range({n}):",
        "        zc[a] = complex(z[a], 0.0)",
        f"    for j in range({n}):",
        "        zc[j] = complex(z[j], hs)",
        f"        rc = {{{{c0.derivatives}}}}(({zs},), u, d, pm)",
        *(f"        A[{i}, j] = rc[{i}].imag / hs" for i in range(n)),
        "        zc[j] = complex(z[j], 0.0)",
        f"    Psi = np.empty(({n}, {n}))",
        f"    for a in range({n}):",
        f"        for b in range({n}):",
        f"            Psi[a, b] = z[{n} + a * {n} + b]",
        "    AP = A @ Psi",
        f"    for a in range({n}):",
        f"        for b in range({n}):",
        f"            out[{n} + a * {n} + b] = AP[a, b]",
    ]
    return "\n".join(lines).replace("{{", "{").replace("}}", "}")


# The complex-step measurement Jacobian (child of the EKF): p = ((idx, h, ny), model
# data); yhat = h(x, u)[idx], H[:, j] = Im h(x + i h e_j, u)[idx] / h (linearize's C).
_HJAC = """
def {name}(p, x, u, yhat, H):
    idx = p[0][0]
    hs = p[0][1]
    ny = p[0][2]
    pm = p[1]
    n = x.shape[0]
    yf = np.empty(ny)
    {c0.h}(pm, x, u, yf)
    for c in range(idx.shape[0]):
        yhat[c] = yf[idx[c]]
    xc = np.empty(n, dtype=np.complex128)
    yc = np.empty(ny, dtype=np.complex128)
    for a in range(n):
        xc[a] = complex(x[a], 0.0)
    for j in range(n):
        xc[j] = complex(x[j], hs)
        {c0.h}(pm, xc, u, yc)
        for c in range(idx.shape[0]):
            H[c, j] = yc[idx[c]].imag / hs
        xc[j] = complex(x[j], 0.0)
"""

# The compiled EKF halves: p = (own data, integrator data, measurement data, helpers'
# data); own data ((Rv, Qw, I), current, zeros(m), held d); S = [x̂ | P row-major].
# estimate: x̂[k|k] = correct(S, y) with u = 0 (as estimate), or x̂[k|k-1].
_EKF_ESTIMATE = """
def {name}(p, S, Y, XH):
    own = p[0]
    q = own[0]
    current = own[1]
    u0 = own[2]
    N = S.shape[0]
    if not current:
        for i in range(N):
            for a in range(@N@):
                XH[i, a] = S[i, a]
        return
    pe = Y.shape[1]
    x = np.empty(@N@)
    P = np.empty((@N@, @N@))
    yhat = np.empty(pe)
    H = np.empty((pe, @N@))
    xkk = np.empty(@N@)
    Pkk = np.empty((@N@, @N@))
    yi = np.empty(pe)
    for i in range(N):
        for c in range(pe):
            yi[c] = Y[i, c]
        {c2.filter_unpack}(S, i, x, P)
        {c1.hjac}(p[2], x, u0, yhat, H)
        {c2.ekf_correct}(q, x, P, yhat, H, yi, xkk, Pkk)
        for a in range(@N@):
            XH[i, a] = xkk[a]
"""

# predict: correct with the applied u, then one period of the variational system from
# (x̂[k|k], I) by the integrator's kernel: x̂[k+1|k] and F, P[k+1|k] = sym(F P F^T + Qw).
_EKF_PREDICT = """
def {name}(p, S, Y, U):
    own = p[0]
    q = own[0]
    dh = own[3]
    N = S.shape[0]
    pe = Y.shape[1]
    m = U.shape[1]
    x = np.empty(@N@)
    P = np.empty((@N@, @N@))
    yhat = np.empty(pe)
    H = np.empty((pe, @N@))
    xkk = np.empty(@N@)
    Pkk = np.empty((@N@, @N@))
    F = np.empty((@N@, @N@))
    P1 = np.empty((@N@, @N@))
    z = np.empty(@NZ@)
    W = np.empty((5, @NZ@))
    ui = np.empty(m)
    yi = np.empty(pe)
    for i in range(N):
        for j in range(m):
            ui[j] = U[i, j]
        for c in range(pe):
            yi[c] = Y[i, c]
        {c2.filter_unpack}(S, i, x, P)
        {c1.hjac}(p[2], x, ui, yhat, H)
        {c2.ekf_correct}(q, x, P, yhat, H, yi, xkk, Pkk)
        for a in range(@N@):
            z[a] = xkk[a]
            for b in range(@N@):
                z[@N@ + a * @N@ + b] = 1.0 if a == b else 0.0
        {c0.advance}(p[1], z, ui, dh, W)
        for a in range(@N@):
            x[a] = z[a]
            for b in range(@N@):
                F[a, b] = z[@N@ + a * @N@ + b]
        {c2.ekf_propagate}(q, F, Pkk, P1)
        {c2.filter_pack}(S, i, x, P1)
"""
