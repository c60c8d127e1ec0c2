"""The protocols every runtime law follows, and helpers shared by the laws (private ones).

Controllers map (measurement or state estimate ``y``, reference ``r``) to a command ``u``::

    s = law.init()
    u, s = law.step(s, y, r)

Estimators map (measurement ``y``, applied command ``u``) to a state estimate. Because a
controller fed by an estimator needs the estimate *before* it computes ``u_k``, an
estimator splits its step in two pure halves::

    xhat = est.estimate(s, y)       # the estimate the controller uses at time k
    s = est.predict(s, y, u)        # advance to time k+1 once u_k is known
    xhat, s = est.step(s, y, u)     # both at once, for a stand-alone estimator
    xhat = est.estimate_of(s)       # the estimate held in a state (what a simulator records)

- ``form="predictor"``: ``estimate`` returns x̂_{k|k-1}; ``y`` is not used (it is already
  in the state), so there is never an algebraic loop.
- ``form="current"``: ``estimate`` returns the filtered x̂_{k|k} = x̂_{k|k-1} + M (y_k - C
  x̂_{k|k-1} - D u_k). It needs ``u_k`` when D != 0, and ``u_k`` needs the estimate: an
  algebraic loop. rotorlab does not solve it; such an estimator has
  ``estimate_needs_u = True``, its ``estimate`` raises :class:`~rotorlab.errors.DomainError`
  and :class:`~rotorlab.laws.OutputFeedback` refuses it. ``step`` (u given) always works.

Every array argument may carry leading batch dimensions: states of shape ``(..., n)``
give outputs of shape ``(..., m)``. Laws are frozen dataclasses whose matrices are
read-only; ``step`` is a plain sequence of matrix-vector products on fixed-size arrays
(no validation, no allocation beyond the results), which is what the C generator
reproduces.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import (  # noqa: F401  (the laws' checks)
    as_matrix,
    as_vector,
    finite_number,
    frozen,
    positive_seconds,
    real_array,
)
from rotorlab.errors import (
    DimensionError,
    DomainError,
    InvalidOptionError,
    InvalidWeightError,
)
from rotorlab.linear.statespace import StateSpace

__all__ = ["Controller", "Estimator"]


@runtime_checkable
class Controller(Protocol):
    """A discrete-time controller: ``(state, y, r) -> (u, state')``, pure.

    Attributes ``nin`` (size of ``y``), ``nref`` (size of ``r``) and ``nout`` (size of
    ``u``) let compositions check sizes once, at construction.
    """

    @property
    def nin(self) -> int: ...

    @property
    def nref(self) -> int: ...

    @property
    def nout(self) -> int: ...

    def init(self) -> Any: ...

    def step(self, state: Any, y: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, Any]: ...


@runtime_checkable
class Estimator(Protocol):
    """A discrete-time state estimator (see the module docstring for the two halves)."""

    @property
    def nstates(self) -> int: ...

    @property
    def ninputs(self) -> int: ...

    @property
    def noutputs(self) -> int: ...

    @property
    def form(self) -> str: ...

    @property
    def estimate_needs_u(self) -> bool: ...

    def init(self) -> Any: ...

    def estimate(self, state: Any, y: np.ndarray) -> np.ndarray: ...

    def predict(self, state: Any, y: np.ndarray, u: np.ndarray) -> Any: ...

    def step(self, state: Any, y: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, Any]: ...

    def estimate_of(self, state: Any) -> np.ndarray: ...


class EstimatorSizes:
    """Sizes and the algebraic-loop flag shared by the estimators (from ``sys``, ``_needs_u``)."""

    sys: StateSpace
    _needs_u: bool

    @property
    def nstates(self) -> int:
        """Number of estimated states."""
        return self.sys.nstates

    @property
    def ninputs(self) -> int:
        """Number of commands u."""
        return self.sys.ninputs

    @property
    def noutputs(self) -> int:
        """Number of measurements y."""
        return self.sys.noutputs

    @property
    def estimate_needs_u(self) -> bool:
        """True for the current form with D != 0 (``estimate`` would need u[k])."""
        return self._needs_u

    def estimate_of(self, state: Any) -> np.ndarray:
        """The prediction x̂[k|k-1] held in ``state`` (what a simulator records)."""
        return state.x  # type: ignore[no-any-return]


# ---------------------------------------------------------------------- private helpers
FORMS = ("predictor", "current")


def require_discrete(sys: object, law: str) -> StateSpace:
    """Return ``sys`` if it is a discrete StateSpace, else raise with the fix."""
    if not isinstance(sys, StateSpace):
        raise TypeError(f"{law} needs a rotorlab StateSpace, got {type(sys).__name__}.")
    if sys.dt is None:
        raise DomainError(
            f"{law} is a discrete-time law but the system is continuous (dt=None); "
            "discretize it first, e.g. sys.discretize(dt, method='zoh')."
        )
    return sys


def check_form(form: str) -> str:
    """Validate an estimator form name."""
    if form not in FORMS:
        raise InvalidOptionError(
            f"form must be 'predictor' (estimate x̂[k|k-1]) or 'current' (x̂[k|k]), got {form!r}."
        )
    return form


def ro(a: np.ndarray) -> np.ndarray:
    """A read-only, C-contiguous float copy of ``a``."""
    return frozen(np.ascontiguousarray(a, dtype=float).copy())


def vec_or_default(name: str, value: ArrayLike | None, size: int, fill: float = 0.0) -> np.ndarray:
    """A read-only vector of ``size`` entries (a scalar is broadcast; None gives ``fill``)."""
    if value is None:
        return ro(np.full(size, fill))
    a = np.atleast_1d(real_array(name, value))
    if a.ndim == 1 and a.shape[0] == 1 and size != 1:
        a = np.full(size, a[0])
    return ro(as_vector(name, a, size))


def limits(
    u_min: ArrayLike | None, u_max: ArrayLike | None, size: int
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Validate actuator limits; returns (lo, hi, saturating) with +-inf for missing ones."""
    lo = np.full(size, -np.inf)
    hi = np.full(size, np.inf)
    if u_min is not None:
        v = np.atleast_1d(real_array("u_min", u_min))
        lo = np.full(size, v[0]) if v.shape == (1,) else v
        if lo.shape != (size,) or np.any(np.isnan(lo)):
            raise DimensionError(f"u_min must be a scalar or {size} numbers, got {u_min!r}.")
    if u_max is not None:
        v = np.atleast_1d(real_array("u_max", u_max))
        hi = np.full(size, v[0]) if v.shape == (1,) else v
        if hi.shape != (size,) or np.any(np.isnan(hi)):
            raise DimensionError(f"u_max must be a scalar or {size} numbers, got {u_max!r}.")
    if np.any(lo >= hi):
        raise DimensionError(
            f"u_min must be below u_max in every channel, got u_min={lo}, u_max={hi}."
        )
    return ro(lo), ro(hi), bool(np.any(np.isfinite(lo)) or np.any(np.isfinite(hi)))


def signal(law: str, name: str, value: Any, size: int, what: str = "") -> np.ndarray:
    """A ``step`` input: a float array with ``size`` entries in its last axis (a batch
    ``(..., size)`` allowed); DimensionError naming ``law``, ``name`` and ``what`` (the
    channels) otherwise, ParameterError for entries that are not real numbers.

    The common case (a float64 array of the right size) costs one type and shape test.
    """
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape[-1:] == (size,):
        return value
    a = real_array(f"{law}.step: {name}", value)
    if a.shape[-1:] != (size,):
        channels = f" ({what})" if what else ""
        raise DimensionError(
            f"{law}.step: {name} must have {size} entries{channels} in its last axis, got "
            f"shape {a.shape}."
        )
    return a


def matrix(name: str, value: ArrayLike, shape: tuple[int | None, int | None]) -> np.ndarray:
    """A read-only validated matrix."""
    return ro(as_matrix(name, value, shape))


def covariance(name: str, value: ArrayLike, n: int, *, definite: bool) -> np.ndarray:
    """A validated symmetric (semi)definite n x n covariance (``name`` in the error messages)."""
    a = matrix(name, value, (n, n))
    scale = max(1.0, float(np.max(np.abs(a))))
    if np.max(np.abs(a - a.T)) > 1e-10 * scale:
        raise InvalidWeightError(f"{name} must be symmetric; symmetrize it as (X + X.T) / 2.")
    lam = np.linalg.eigvalsh(a)
    if (definite and lam.min() <= 1e-12 * scale) or lam.min() < -1e-10 * scale:
        need = "positive definite" if definite else "positive semidefinite"
        raise InvalidWeightError(
            f"{name} must be {need} (a covariance), smallest eigenvalue {lam.min():.3g}."
        )
    return a
