"""Steady-state Kalman filter (discrete) and Kalman-Bucy filter (continuous).

Noise model::

    discrete:    x[k+1] = A x[k] + B u[k] + G w[k],   y[k] = C x[k] + D u[k] + H w[k] + v[k]
    continuous:  x'     = A x    + B u    + G w,      y    = C x    + D u    + H w    + v

with zero-mean white w, v and ``E[w w^T] = Qw``, ``E[v v^T] = Rv``, ``E[w v^T] = N``
(continuous: these are the noise intensities). ``G`` defaults to the identity (noise
on every state), ``H`` and ``N`` to zero.

Two gains, two estimates (discrete). The names are chosen so they cannot be mixed up
(python-control issue #1173 is exactly that confusion):

- ``L``, the **predictor** gain, updates the one-step prediction::

      x̂[k+1|k] = A x̂[k|k-1] + B u[k] + L (y[k] - C x̂[k|k-1] - D u[k])

  so ``A - L C`` is the error dynamics (docs/conventions.md observer sign). This is the gain of
  MATLAB's ``kalman`` (``L``), of python-control's ``dlqe`` and of reference 000, whose
  ``x̂+ = A x̂ + L (C x̂ + D u - y) + B u`` uses ``L_000 = -L``.
- ``M``, the **filter** (current-estimate, measurement-update) gain::

      x̂[k|k] = x̂[k|k-1] + M (y[k] - C x̂[k|k-1] - D u[k])

  (MATLAB's ``kalman`` calls it ``M`` too). When ``N = 0`` and ``H = 0``, ``L = A M``.

``P`` is the steady covariance of the prediction error ``x - x̂[k|k-1]`` and
``P_filtered`` that of ``x - x̂[k|k]``. For continuous systems there is one gain, the
Kalman-Bucy ``L`` (``x̂' = A x̂ + B u + L (y - C x̂ - D u)``); ``M`` and ``P_filtered``
are None.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import as_matrix
from rotorlab.design._checks import (
    check_system,
    cross_matrix,
    format_modes,
    psd_factor,
    require_semidefinite,
    result_array,
    stability_region,
    symmetric_eig,
    unstable_uncontrollable_modes,
    weight_matrix,
)
from rotorlab.design.lqr import riccati
from rotorlab.errors import (
    DimensionError,
    InvalidWeightError,
    NonFiniteError,
    NotDetectableError,
    NotStabilizableError,
)
from rotorlab.linear.statespace import StateSpace

__all__ = ["KalmanDesign", "kalman"]


@dataclass(frozen=True, eq=False)
class KalmanDesign:
    """A steady-state Kalman (discrete) or Kalman-Bucy (continuous) filter.

    Attributes
    ----------
    L : (n, p) ndarray
        Predictor gain: ``x̂[k+1|k] = A x̂[k|k-1] + B u + L (y - C x̂[k|k-1] - D u)``
        (continuous: ``x̂' = A x̂ + B u + L (y - C x̂ - D u)``). ``A - L C`` is the error
        dynamics. Reference 000's gain is ``-L``.
    M : (n, p) ndarray or None
        Filter (measurement-update) gain: ``x̂[k|k] = x̂[k|k-1] + M (y - C x̂[k|k-1] - D u)``.
        ``L = A M`` when there is no noise correlation (N = 0, H = 0). None if continuous.
    P : (n, n) ndarray
        Steady covariance of the prediction error ``x - x̂[k|k-1]`` (continuous: of
        ``x - x̂``).
    P_filtered : (n, n) ndarray or None
        Steady covariance of the filtered error ``x - x̂[k|k]``; None if continuous.
    poles : (n,) complex ndarray
        ``eig(A - L C)``, the estimation-error dynamics.
    dt : float or None
    states, outputs : tuple of str
        Names of the rows and columns of L and M.
    riccati_residual : float
        Relative residual of the filter Riccati equation at P.
    """

    L: np.ndarray
    M: np.ndarray | None
    P: np.ndarray
    P_filtered: np.ndarray | None
    poles: np.ndarray
    dt: float | None
    states: tuple[str, ...]
    outputs: tuple[str, ...]
    riccati_residual: float

    def __post_init__(self) -> None:
        n, p = len(self.states), len(self.outputs)
        object.__setattr__(self, "L", result_array("L", self.L, (n, p)))
        object.__setattr__(self, "P", result_array("P", self.P, (n, n)))
        object.__setattr__(self, "poles", result_array("poles", self.poles, (n,), complex))
        object.__setattr__(self, "riccati_residual", float(self.riccati_residual))
        discrete = self.dt is not None
        for name in ("M", "P_filtered"):
            value = getattr(self, name)
            if discrete and value is None:
                raise DimensionError(f"a discrete Kalman design needs {name}.")
            if not discrete and value is not None:
                raise DimensionError(f"a continuous (Kalman-Bucy) design has {name} = None.")
        if self.M is not None and self.P_filtered is not None:
            object.__setattr__(self, "M", result_array("M", self.M, (n, p)))
            object.__setattr__(
                self, "P_filtered", result_array("P_filtered", self.P_filtered, (n, n))
            )


def kalman(
    sys: StateSpace,
    Qw: ArrayLike,
    Rv: ArrayLike,
    G: ArrayLike | None = None,
    H: ArrayLike | None = None,
    N: ArrayLike | None = None,
) -> KalmanDesign:
    """Steady-state Kalman filter for the noise model of the module docstring.

    Parameters
    ----------
    sys : StateSpace
        Gives A, C and dt (B and D enter the filter equations, not the gains).
    Qw : (nw, nw) array_like
        Process-noise covariance, symmetric positive semidefinite (``nw`` = columns of G).
    Rv : (p, p) array_like
        Measurement-noise covariance, symmetric positive definite.
    G : (n, nw) array_like, optional
        Process-noise input matrix; identity (nw = n) when omitted.
    H : (p, nw) array_like, optional
        Process-noise feedthrough to the outputs; zero when omitted.
    N : (nw, p) array_like, optional
        Cross covariance ``E[w v^T]``; zero when omitted.

    Returns
    -------
    KalmanDesign
        With ``Re = Rv + H Qw H^T + H N + N^T H^T`` (covariance of ``H w + v``) and
        ``S = G (Qw H^T + N)`` (cross covariance of ``G w`` and ``H w + v``):

        - discrete: P solves ``P = A P A^T + G Qw G^T - (A P C^T + S) (C P C^T + Re)^-1
          (A P C^T + S)^T``; ``L = (A P C^T + S) (C P C^T + Re)^-1``,
          ``M = P C^T (C P C^T + Re)^-1``, ``P_filtered = P - M (C P C^T + Re) M^T``;
        - continuous: P solves ``A P + P A^T - (P C^T + S) Re^-1 (P C^T + S)^T + G Qw G^T
          = 0``; ``L = (P C^T + S) Re^-1``.

        ``L`` and ``P`` equal python-control's ``dlqe``/``lqe`` (N = 0, H = 0).

    Raises
    ------
    DimensionError, NonFiniteError
    InvalidWeightError
        Qw not positive semidefinite, Rv (or Re) not positive definite, or the joint
        covariance [[Qw, N], [N^T, Rv]] indefinite.
    NotDetectableError
        (C, A) has an unobservable mode outside the stable region (or on its boundary).
    NotStabilizableError
        (A, G Qw^1/2) has such a mode that no process noise excites.
    RiccatiError
        The solver failed numerically.
    """
    sys = check_system("kalman", sys, need_inputs=False)
    A, C, dt = sys.A, sys.C, sys.dt
    n, p = sys.nstates, sys.noutputs
    if p == 0:
        raise DimensionError("kalman needs a system with at least one output (C is 0 x n).")
    g = np.eye(n) if G is None else as_matrix("G", G, (n, None))
    nw = g.shape[1]
    h = None if H is None else as_matrix("H", H, (p, nw))
    qw = weight_matrix("Qw", Qw, nw, definite=False, what="process-noise covariance")
    rv = weight_matrix("Rv", Rv, p, definite=True, what="measurement-noise covariance")
    nm = None if N is None else cross_matrix("N", N, nw, p, "process-measurement cross covariance")
    if nm is not None:
        joint = symmetric_eig("Qw - N Rv^-1 N^T", qw.matrix - nm @ np.linalg.solve(rv.matrix, nm.T))
        require_semidefinite(
            "Qw - N Rv^-1 N^T",
            joint,
            what="Schur complement of the joint covariance [[Qw, N], [N^T, Rv]]",
            fix="a covariance [[Qw, N], [N^T, Rv]] must be positive semidefinite: reduce the "
            "cross covariance N",
        )
    # Covariance of the total measurement noise e = H w + v, and cross covariance of G w and e.
    if h is None and nm is None:
        re, S = rv, None
    else:
        hq = np.zeros((p, nw)) if h is None else h
        with np.errstate(all="ignore"):  # overflow is reported just below
            WN = qw.matrix @ hq.T + (0.0 if nm is None else nm)  # E[w e^T]
            re_m = rv.matrix + hq @ qw.matrix @ hq.T
            if nm is not None:
                re_m = re_m + hq @ nm + nm.T @ hq.T
        if not (np.all(np.isfinite(WN)) and np.all(np.isfinite(re_m))):
            raise NonFiniteError(
                "the total measurement noise H w + v (Rv + H Qw H^T + H N + N^T H^T) overflows "
                "the float range; scale H, N and the covariances so that their products are "
                "moderate."
            )
        re = symmetric_eig("Rv + H Qw H^T + H N + N^T H^T", re_m)
        if not re.is_definite:
            raise InvalidWeightError(
                "the covariance of the total measurement noise H w + v, "
                "Rv + H Qw H^T + H N + N^T H^T, must be positive definite: its smallest "
                f"eigenvalue is {re.eigenvalues[0]:.3g}; the correlation N cancels the "
                "measurement noise in some direction: reduce N."
            )
        with np.errstate(all="ignore"):
            S = g @ WN
        if not np.all(np.isfinite(S)):
            raise NonFiniteError(
                "G E[w e^T] overflows the float range; scale G, H, N and the covariances."
            )
    if G is None:
        qx = qw.matrix
    else:
        with np.errstate(all="ignore"):  # overflow is reported just below
            qx = g @ qw.matrix @ g.T
            qx = 0.5 * (qx + qx.T)
        if not np.all(np.isfinite(qx)):
            raise NonFiniteError(
                "G Qw G^T (the process-noise covariance on the states) overflows the float "
                "range; scale G and Qw so that their product is moderate."
            )
    # Detectability of (C, A): stabilizability of the dual pair (A^T, C^T).
    modes = unstable_uncontrollable_modes(A.T, C.T, dt)
    if modes.size:
        raise NotDetectableError(
            f"(C, A) is not detectable: the eigenvalue(s) {format_modes(modes)} of A are "
            f"{stability_region(dt)} and no output sees them (PBH test), so no observer can "
            "make their estimation error converge. Remedy: measure a signal that depends on "
            "these modes (add a row of C), or remove them from the model."
        )
    if S is None:
        qe_m, Ae = qx, A
    else:
        ReinvC = np.linalg.solve(re.matrix, C)
        qe_m, Ae = qx - S @ np.linalg.solve(re.matrix, S.T), A - S @ ReinvC
    if S is not None:
        qe = symmetric_eig("G Qw G^T - S Re^-1 S^T", 0.5 * (qe_m + qe_m.T))
    elif G is None:
        qe = qw  # G = I: the effective process-noise covariance is Qw itself
    else:
        qe = symmetric_eig("G Qw G^T", qx)
    if not qe.is_definite:
        F = psd_factor(qe)  # F^T F = effective process-noise covariance
        modes = unstable_uncontrollable_modes(Ae, F.T, dt)
        if modes.size:
            raise NotStabilizableError(
                f"(A, G Qw^1/2) is not stabilizable: the mode(s) {format_modes(modes)} are "
                f"{stability_region(dt)} and no process noise excites them, so the filter "
                "would trust the model on them forever (the steady filter is then not "
                "stabilizing). Remedy: add process noise on those states (a column of G, "
                "or a larger Qw), even a small one."
            )
    P, Kt, poles, residual = riccati(A.T, C.T, qx, re.matrix, S, dt, "Kalman filter")
    L = Kt.T
    if dt is None:
        M = P_filtered = None
    else:
        Sigma = C @ P @ C.T + re.matrix  # innovation covariance
        M = np.linalg.solve(Sigma, C @ P).T  # Sigma symmetric: (P C^T Sigma^-1)
        P_filtered = P - M @ Sigma @ M.T
        P_filtered = 0.5 * (P_filtered + P_filtered.T)
    return KalmanDesign(
        L=L,
        M=M,
        P=P,
        P_filtered=P_filtered,
        poles=poles,
        dt=dt,
        states=sys.states,
        outputs=sys.outputs,
        riccati_residual=residual,
    )
