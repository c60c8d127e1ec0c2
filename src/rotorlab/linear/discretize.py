"""Continuous-to-discrete conversion of a StateSpace.

Methods (sample time T):

- ``"zoh"``: exact for inputs held constant over each sample. Ad, Bd come from one
  matrix exponential of the augmented matrix [[A, B], [0, 0]] T; C, D unchanged.
- ``"tustin"``: bilinear transform, the formulas of reference 004 eq. 6-9 (equal to
  MATLAB's ``c2d(sys, T, 'tustin')`` and scipy's ``cont2discrete(..., 'bilinear')``)::

      Ad = (I - A T/2)^-1 (I + A T/2)     Bd = (I - A T/2)^-1 B T
      Cd = C (I - A T/2)^-1               Dd = D + C (I - A T/2)^-1 B T/2

- ``"euler"``: forward Euler, Ad = I + A T, Bd = B T (teaching; unstable for fast poles).
- ``"backward_euler"``: the implicit rule x[k+1] = x[k] + T (A x[k+1] + B u[k]), i.e. the
  generalized bilinear transform with alpha = 1 (scipy's ``"backward_diff"``)::

      Ad = (I - A T)^-1     Bd = (I - A T)^-1 B T     Cd = C Ad     Dd = D + C Bd
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import scipy.linalg as sla

from rotorlab._arrays import check_dt
from rotorlab.errors import DomainError, InvalidOptionError, InvalidTimeStepError
from rotorlab.linear.statespace import StateSpace, require_statespace

__all__ = ["METHODS", "Method", "discretize"]

Method = Literal["zoh", "tustin", "euler", "backward_euler"]
#: The discretization methods :func:`discretize` accepts (its ``method``).
METHODS: tuple[str, ...] = ("zoh", "tustin", "euler", "backward_euler")


def discretize(sys: StateSpace, dt: float, method: Method = "zoh") -> StateSpace:
    """Discretize a continuous system with sample time ``dt`` (seconds).

    Parameters
    ----------
    sys : StateSpace
        A continuous-time system (``sys.dt is None``).
    dt : float
        Sample time in seconds, > 0.
    method : {"zoh", "tustin", "euler", "backward_euler"}
        See the module docstring for the formulas.

    Returns
    -------
    StateSpace
        The discrete system with the same names and ``dt`` set.

    Raises
    ------
    DomainError
        If ``sys`` is already discrete.
    InvalidTimeStepError, InvalidOptionError
        For a bad ``dt`` or an unknown method.
    """
    require_statespace("discretize", sys)
    if not isinstance(method, str) or method not in METHODS:
        raise InvalidOptionError(f"unknown discretization method {method!r}; use one of {METHODS}.")
    if sys.dt is not None:
        raise DomainError(
            f"the system is already discrete (dt={sys.dt} s); discretize its continuous "
            "model instead, or resample explicitly."
        )
    if dt is None:
        raise InvalidTimeStepError("discretize needs a positive sample time dt in seconds.")
    T = check_dt(dt)
    assert T is not None
    A, B, C, D = sys.A, sys.B, sys.C, sys.D
    try:
        Ad, Bd, Cd, Dd = _discrete_matrices(A, B, C, D, T, method)
        finite = all(np.all(np.isfinite(a)) for a in (Ad, Bd, Cd, Dd))
    except ValueError:  # scipy's check_finite on an overflowed A dt
        finite = False
    if not finite:
        raise InvalidTimeStepError(
            f"discretize: dt = {T:g} s is too long for this system: the discrete matrices "
            f"({method}) overflow the float range (|A| dt = {np.abs(A).max() * T:.3g}). Use a "
            "sample time short beside the system's time constants."
        )
    return StateSpace(Ad, Bd, Cd, Dd, T, states=sys.states, inputs=sys.inputs, outputs=sys.outputs)


def _discrete_matrices(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, T: float, method: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(Ad, Bd, Cd, Dd) of :func:`discretize`. A dt so long that A dt or exp(A dt) leaves
    the float range gives inf/NaN entries (judged by the caller), not a warning."""
    n, m = B.shape
    eye = np.eye(n)
    with np.errstate(all="ignore"):
        if method == "zoh":
            M = np.zeros((n + m, n + m))
            M[:n, :n] = A * T
            M[:n, n:] = B * T
            E = sla.expm(M)
            return E[:n, :n], E[:n, n:], C, D
        if method == "tustin":
            lu = sla.lu_factor(eye - A * (T / 2.0))
            Ad = sla.lu_solve(lu, eye + A * (T / 2.0))
            Bd = sla.lu_solve(lu, B * T)
            # C (I - A T/2)^-1 = ((I - A T/2)^-T C^T)^T
            Cd = sla.lu_solve(lu, C.T, trans=1).T
            return Ad, Bd, Cd, D + Cd @ B * (T / 2.0)
        if method == "euler":
            return eye + A * T, B * T, C, D
        # backward_euler (the method was checked by discretize)
        lu = sla.lu_factor(eye - A * T)
        Ad = sla.lu_solve(lu, eye)
        Bd = sla.lu_solve(lu, B * T)
        return Ad, Bd, C @ Ad, D + C @ Bd
