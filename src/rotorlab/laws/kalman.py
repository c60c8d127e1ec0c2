"""Kalman filters: steady-state (constant gains) and time-varying (covariance in the state).

Model: ``x[k+1] = A x + B u + G w``, ``y = C x + D u + v`` with ``w ~ N(0, Qw)``,
``v ~ N(0, Rv)`` white and uncorrelated. Observer sign: ``x̂[k+1|k] = A x̂ + B u + L (y -
C x̂ - D u)``; filter estimate ``x̂[k|k] = x̂[k|k-1] + M (y - C x̂[k|k-1] - D u)``.

Time-varying filter (reference 002 eq. 3.4-3.5, with its typos corrected: 002 writes
x̂[k|k] on both sides of the measurement update, where the right-hand one is x̂[k|k-1],
and ``(C P + R)^-1`` where it means ``(C P C^T + R)^-1``)::

    S = C P C^T + Rv,   K = P C^T S^-1
    x̂[k|k]   = x̂[k|k-1] + K (y - C x̂[k|k-1] - D u)
    P[k|k]   = (I - K C) P (I - K C)^T + K Rv K^T         (Joseph form)
    x̂[k+1|k] = A x̂[k|k] + B u
    P[k+1|k] = A P[k|k] A^T + G Qw G^T

002 prints the short form P - P C^T S^-1 C P, equal to the Joseph form for the optimal
K in exact arithmetic; the Joseph form stays symmetric positive semidefinite under
round-off, which is why it is used here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError, DomainError, InvalidOptionError
from rotorlab.laws.base import (
    EstimatorSizes,
    check_form,
    covariance,
    matrix,
    require_discrete,
    ro,
)
from rotorlab.laws.observer import _form, _GainEstimator
from rotorlab.linear.statespace import StateSpace, require_statespace

__all__ = ["KalmanFilter", "KalmanState", "SteadyStateKalman"]


@dataclass(frozen=True, eq=False)
class SteadyStateKalman(_GainEstimator):
    """Steady-state Kalman filter with the gains of :func:`rotorlab.design.kalman`.

    Parameters
    ----------
    sys : StateSpace
        Discrete plant (continuous raises DomainError: discretize first).
    L : (n, p) array_like
        Predictor gain, for x̂[k+1|k] = A x̂ + B u + L (y - C x̂ - D u).
    M : (n, p) array_like or None
        Filter gain, for x̂[k|k] = x̂[k|k-1] + M (y - C x̂ - D u). With uncorrelated
        noise L = A M. Required for ``form="current"``.
    form : {"current", "predictor"}
        Which estimate ``estimate``/``step`` return (see :mod:`rotorlab.laws.base`).

    The state is :class:`~rotorlab.laws.observer.EstimatorState` (x̂[k|k-1]).
    """

    sys: StateSpace
    L: ArrayLike
    M: ArrayLike | None = None
    form: str = "current"

    def __post_init__(self) -> None:
        s = require_discrete(require_statespace("SteadyStateKalman", self.sys), "SteadyStateKalman")
        check_form(_form(self.form))
        shape = (s.nstates, s.noutputs)
        L = matrix("L", self.L, shape)
        M = None if self.M is None else matrix("M", self.M, shape)
        if M is None and self.form == "current":
            raise InvalidOptionError(
                "form='current' needs the filter gain M (x̂[k|k] = x̂[k|k-1] + M (y - ŷ)); "
                "pass M=design.M or use form='predictor'."
            )
        object.__setattr__(self, "L", L)
        object.__setattr__(self, "M", M)
        self._set_gains(L, M)

    @classmethod
    def from_design(cls, sys: StateSpace, design: Any, form: str = "current") -> SteadyStateKalman:
        """Build from a Kalman design result exposing ``.L`` (predictor) and ``.M`` (filter)."""
        return cls(sys, design.L, getattr(design, "M", None), form)


class KalmanState(NamedTuple):
    """State of :class:`KalmanFilter`: x̂[k|k-1] (..., n) and P[k|k-1] (..., n, n)."""

    x: np.ndarray
    P: np.ndarray


@dataclass(frozen=True, eq=False)
class KalmanFilter(EstimatorSizes):
    """Time-varying Kalman filter with the covariance in its state (module docstring).

    Parameters
    ----------
    sys : StateSpace
        Discrete plant (continuous raises DomainError: discretize first).
    Qw : (r, r) array_like
        Process-noise covariance (variance, not standard deviation), symmetric PSD.
    Rv : (p, p) array_like
        Measurement-noise covariance, symmetric positive definite.
    P0 : (n, n) array_like
        Prior covariance P[0|-1] used by ``init`` (symmetric PSD).
    G : (n, r) array_like, optional
        Process-noise input matrix (default identity, r = n).
    form : {"current", "predictor"}
        Which estimate ``estimate``/``step`` return.

    ``step`` accepts batches: x̂ of shape (..., n) with P of shape (..., n, n).
    """

    sys: StateSpace
    Qw: ArrayLike
    Rv: ArrayLike
    P0: ArrayLike
    G: ArrayLike | None = None
    form: str = "current"
    _AT: np.ndarray = field(init=False, repr=False)
    _BT: np.ndarray = field(init=False, repr=False)
    _C: np.ndarray = field(init=False, repr=False)
    _CT: np.ndarray = field(init=False, repr=False)
    _DT: np.ndarray = field(init=False, repr=False)
    _GQG: np.ndarray = field(init=False, repr=False)
    _I: np.ndarray = field(init=False, repr=False)
    _P0: np.ndarray = field(init=False, repr=False)
    _Rv: np.ndarray = field(init=False, repr=False)
    _current: bool = field(init=False, repr=False)
    _needs_u: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        s = require_discrete(require_statespace("KalmanFilter", self.sys), "KalmanFilter")
        check_form(self.form)
        n, p = s.nstates, s.noutputs
        G = ro(np.eye(n)) if self.G is None else matrix("G", self.G, (n, None))
        Qw = covariance("Qw", self.Qw, G.shape[1], definite=False)
        Rv = covariance("Rv", self.Rv, p, definite=True)
        P0 = covariance("P0", self.P0, n, definite=False)
        set_ = object.__setattr__
        set_(self, "G", G)
        set_(self, "Qw", Qw)
        set_(self, "Rv", Rv)
        set_(self, "P0", P0)
        set_(self, "_AT", ro(s.A.T))
        set_(self, "_BT", ro(s.B.T))
        set_(self, "_C", ro(s.C))
        set_(self, "_CT", ro(s.C.T))
        set_(self, "_DT", ro(s.D.T))
        set_(self, "_GQG", ro(G @ Qw @ G.T))
        set_(self, "_I", ro(np.eye(n)))
        set_(self, "_P0", P0)
        set_(self, "_Rv", Rv)
        set_(self, "_current", self.form == "current")
        set_(self, "_needs_u", self.form == "current" and bool(np.any(s.D != 0.0)))

    def init(self, x0: ArrayLike | None = None, P0: ArrayLike | None = None) -> KalmanState:
        """Prior x̂[0|-1] = ``x0`` (default zeros) and P[0|-1] = ``P0`` (default ``self.P0``)."""
        n = self.nstates
        x = np.zeros(n) if x0 is None else np.array(x0, dtype=float)
        if x.ndim == 0 or x.shape[-1] != n:
            raise DimensionError(f"x0 must have shape (..., {n}), got {x.shape}.")
        P = self._P0 if P0 is None else np.array(P0, dtype=float)
        if P.ndim < 2 or P.shape[-2:] != (n, n):
            raise DimensionError(f"P0 must have shape (..., {n}, {n}), got {P.shape}.")
        P = np.broadcast_to(P, (*x.shape[:-1], n, n)).copy()
        return KalmanState(x, P)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled filter (:mod:`rotorlab.laws.kernels`: ``kalman_*``, Joseph form);
        state ``[x̂[k|k-1] | P[k|k-1] row-major]``, shape ``(N, n + n²)``."""
        from rotorlab.sim.kernels import Kernel, state_rows

        if self._needs_u:
            return "a current-form estimate with D != 0 needs u[k] (algebraic loop)"
        s = self.init()
        return Kernel(
            functions={
                "estimate": "rotorlab.laws.kernels:kalman_estimate",
                "predict": "rotorlab.laws.kernels:kalman_predict",
                "estimate_of": "rotorlab.laws.kernels:leading_estimate_of",
            },
            data=(
                self._AT,
                self._BT,
                self._C,
                self._CT,
                self._DT,
                self._GQG,
                self._I,
                self._Rv,
                bool(self._current),
            ),
            state=state_rows(ctx.n_runs, np.concatenate([s.x, s.P.reshape(-1)])),
            label="KalmanFilter",
        )

    def _gain(self, P: np.ndarray) -> np.ndarray:
        PCt = P @ self._CT
        S = self._C @ PCt + self._Rv
        # K = P C^T S^-1; S is symmetric, so K^T = S^-1 (C P) = S^-1 (P C^T)^T
        return np.swapaxes(np.linalg.solve(S, np.swapaxes(PCt, -1, -2)), -1, -2)

    def _correct(
        self, state: KalmanState, y: np.ndarray, u: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        x, P = state
        K = self._gain(P)
        innov = y - x @ self._CT
        if u is not None:
            innov = innov - u @ self._DT
        return x + (K @ innov[..., None])[..., 0], K

    def estimate(self, state: KalmanState, y: np.ndarray) -> np.ndarray:
        """The estimate used at time k: x̂[k|k-1] (predictor) or x̂[k|k] (current, D = 0)."""
        if not self._current:
            return state.x
        if self._needs_u:
            raise DomainError(
                "the current-form estimate x̂[k|k] needs u[k] because D != 0 (algebraic "
                "loop); call step(state, y, u) with u known, or use form='predictor'."
            )
        return self._correct(state, y, None)[0]

    def predict(self, state: KalmanState, y: np.ndarray, u: np.ndarray) -> KalmanState:
        """Measurement update with y[k], then time update with u[k]: (x̂, P)[k+1|k]."""
        return self.step(state, y, u)[1]

    def step(
        self, state: KalmanState, y: np.ndarray, u: np.ndarray
    ) -> tuple[np.ndarray, KalmanState]:
        """(estimate at time k, state at k+1) for measurement y[k] and applied u[k]."""
        xkk, K = self._correct(state, y, u)
        IKC = self._I - K @ self._C
        Pkk = IKC @ state.P @ np.swapaxes(IKC, -1, -2) + K @ self._Rv @ np.swapaxes(K, -1, -2)
        x1 = xkk @ self._AT + u @ self._BT
        P1 = self._AT.T @ Pkk @ self._AT + self._GQG
        return (xkk if self._current else state.x), KalmanState(x1, P1)

    def covariance(self, state: KalmanState) -> np.ndarray:
        """P[k|k] for the current state, given P[k|k-1] (Joseph form)."""
        K = self._gain(state.P)
        IKC = self._I - K @ self._C
        return IKC @ state.P @ np.swapaxes(IKC, -1, -2) + K @ self._Rv @ np.swapaxes(K, -1, -2)
