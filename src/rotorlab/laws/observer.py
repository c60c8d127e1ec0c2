"""Luenberger observer, predictor and current forms.

Observer sign (docs/conventions.md): ``x̂[k+1|k] = A x̂ + B u + L (y - C x̂ - D u)``, so the
prediction error e = x - x̂ evolves as ``e[k+1] = (A - L C) e[k]``. Reference 000 writes
``+ L (ŷ - y)`` with A + L C; pass ``L = -L_000``.

Forms (see :mod:`rotorlab.laws.base` for the estimate/predict split):

- ``"predictor"`` with gain ``L``: the estimate at time k is x̂[k|k-1].
- ``"current"`` with filter gain ``M``: the estimate at time k is
  ``x̂[k|k] = x̂[k|k-1] + M (y[k] - C x̂[k|k-1] - D u[k])`` and
  ``x̂[k+1|k] = A x̂[k|k] + B u[k]``, i.e. the predictor recursion with ``L = A M``.
  The error of x̂[k|k] evolves as ``(A - M C A)``, that of x̂[k|k-1] as ``(A - A M C)``
  (same eigenvalues). With D != 0 the current estimate needs u[k]:
  ``estimate_needs_u`` is True and only ``step`` (u given) is available.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError, DomainError, InvalidOptionError
from rotorlab.laws.base import EstimatorSizes, check_form, matrix, require_discrete, ro
from rotorlab.linear.statespace import StateSpace, require_statespace

__all__ = ["AffineEstimator", "EstimatorState", "Observer"]


class EstimatorState(NamedTuple):
    """State of a constant-gain estimator: the prediction x̂[k|k-1], shape (..., n)."""

    x: np.ndarray


class AffineEstimator(NamedTuple):
    """A constant-gain estimator as arrays (row-vector form, batches on the left).

    Prediction ``x̂[k+1|k] = x̂ @ FT + u @ GT + y @ LT`` with ``FT = (A - L C)ᵀ``,
    ``GT = (B - L D)ᵀ``, ``LT = Lᵀ``; when ``current``, the estimate used at time k is
    ``x̂[k|k] = x̂ @ IMCT + y @ MT - u @ MDT`` (``IMCT = (I - M C)ᵀ``, ``MT = Mᵀ``,
    ``MDT = (M D)ᵀ``), else ``x̂[k|k-1]``. For code that evaluates the estimator outside
    Python (the compiled simulator, code generators).
    """

    FT: np.ndarray
    GT: np.ndarray
    LT: np.ndarray
    IMCT: np.ndarray
    MT: np.ndarray
    MDT: np.ndarray
    current: bool


class _GainEstimator(EstimatorSizes):
    """Shared step arithmetic of the constant-gain estimators (Observer, SteadyStateKalman).

    Subclasses set ``_FT = (A - L C)^T``, ``_GT = (B - L D)^T``, ``_LT = L^T`` and, when a
    filter gain M exists, ``_IMCT = (I - M C)^T``, ``_MT = M^T``, ``_MDT = (M D)^T``.
    """

    sys: StateSpace
    form: str
    _FT: np.ndarray
    _GT: np.ndarray
    _LT: np.ndarray
    _IMCT: np.ndarray
    _MT: np.ndarray
    _MDT: np.ndarray
    _current: bool
    _needs_u: bool

    def _set_gains(self, L: np.ndarray, M: np.ndarray | None) -> None:
        s = self.sys
        set_ = object.__setattr__
        set_(self, "_FT", ro((s.A - L @ s.C).T))
        set_(self, "_GT", ro((s.B - L @ s.D).T))
        set_(self, "_LT", ro(L.T))
        if M is None:
            M = np.zeros((s.nstates, s.noutputs))
        set_(self, "_IMCT", ro((np.eye(s.nstates) - M @ s.C).T))
        set_(self, "_MT", ro(M.T))
        set_(self, "_MDT", ro((M @ s.D).T))
        set_(self, "_current", self.form == "current")
        set_(self, "_needs_u", self.form == "current" and bool(np.any(s.D != 0.0)))

    def affine_form(self) -> AffineEstimator:
        """The estimator's arrays (:class:`AffineEstimator`, read-only)."""
        return AffineEstimator(
            self._FT, self._GT, self._LT, self._IMCT, self._MT, self._MDT, self._current
        )

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled estimator (:mod:`rotorlab.laws.kernels`: ``gain_*``), state x̂[k|k-1]."""
        from rotorlab.sim.kernels import Kernel, state_rows

        if self._needs_u:
            return "a current-form estimate with D != 0 needs u[k] (algebraic loop)"
        return Kernel(
            functions={
                "estimate": "rotorlab.laws.kernels:gain_estimate",
                "predict": "rotorlab.laws.kernels:gain_predict",
                "estimate_of": "rotorlab.laws.kernels:gain_estimate_of",
            },
            data=(self._FT, self._GT, self._LT, self._IMCT, self._MT, bool(self._current)),
            state=state_rows(ctx.n_runs, self.init().x),
            label=type(self).__name__,
        )

    def init(self, x0: ArrayLike | None = None) -> EstimatorState:
        """Initial prediction x̂[0|-1] = ``x0`` (default zeros; may carry batch dimensions)."""
        n = self.sys.nstates
        if x0 is None:
            return EstimatorState(np.zeros(n))
        x = np.array(x0, dtype=float)
        if x.ndim == 0 or x.shape[-1] != n:
            raise DimensionError(f"x0 must have shape (..., {n}), got {x.shape}.")
        return EstimatorState(x)

    def estimate(self, state: EstimatorState, y: np.ndarray) -> np.ndarray:
        """The estimate used at time k: x̂[k|k-1] (predictor) or x̂[k|k] (current, D = 0)."""
        if not self._current:
            return state.x
        if self._needs_u:
            raise DomainError(
                "the current-form estimate x̂[k|k] needs u[k] because D != 0 (algebraic "
                "loop); call step(state, y, u) with u known, or use form='predictor'."
            )
        return state.x @ self._IMCT + y @ self._MT

    def predict(self, state: EstimatorState, y: np.ndarray, u: np.ndarray) -> EstimatorState:
        """x̂[k+1|k] = (A - L C) x̂ + (B - L D) u + L y."""
        return EstimatorState(state.x @ self._FT + u @ self._GT + y @ self._LT)

    def step(
        self, state: EstimatorState, y: np.ndarray, u: np.ndarray
    ) -> tuple[np.ndarray, EstimatorState]:
        """(estimate at time k, state at k+1) for measurement y[k] and applied u[k]."""
        x = state.x
        if self._current:
            xhat = x @ self._IMCT + y @ self._MT - u @ self._MDT
        else:
            xhat = x
        return xhat, EstimatorState(x @ self._FT + u @ self._GT + y @ self._LT)


@dataclass(frozen=True, eq=False)
class Observer(_GainEstimator):
    """Luenberger observer of a discrete plant.

    Parameters
    ----------
    sys : StateSpace
        Discrete plant (a continuous one raises DomainError: discretize first).
    gain : (n, p) array_like
        ``form="predictor"``: the observer gain L (A - L C stable).
        ``form="current"``: the filter gain M (A - M C A stable); then L = A M.
    form : {"predictor", "current"}
        Which estimate ``estimate``/``step`` return (module docstring).

    Attributes
    ----------
    L : (n, p) ndarray
        Predictor gain used in x̂[k+1|k] = A x̂ + B u + L (y - C x̂ - D u).
    M : (n, p) ndarray or None
        Filter gain of the current form (None in the predictor form).
    """

    sys: StateSpace
    gain: ArrayLike
    form: str = "predictor"
    L: np.ndarray = field(init=False)
    M: np.ndarray | None = field(init=False)

    def __post_init__(self) -> None:
        s = require_discrete(require_statespace("Observer", self.sys), "Observer")
        check_form(_form(self.form))
        g = matrix("gain", self.gain, (s.nstates, s.noutputs))
        object.__setattr__(self, "gain", g)
        if self.form == "predictor":
            L, M = g, None
        else:
            L, M = ro(s.A @ g), g
        object.__setattr__(self, "L", L)
        object.__setattr__(self, "M", M)
        self._set_gains(L, M)


def _form(form: object) -> str:
    """``form`` if it is a string (check_form then validates the choice)."""
    if not isinstance(form, str):
        raise InvalidOptionError(
            f"form must be 'predictor' (estimate x̂[k|k-1]) or 'current' (x̂[k|k]), got {form!r}."
        )
    return form
