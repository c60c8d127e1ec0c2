"""Linear H-infinity synthesis: state feedback and output feedback (DGKF central controller),
continuous and discrete.

The generalized plant is partitioned as python-control's ``hinfsyn`` and MATLAB's
``hinfsyn`` do: the **last** ``nu`` inputs are the controls u, the others the exogenous
inputs w; the **last** ``ny`` outputs are the measurements y, the others the performance
outputs z::

    x' = A  x + B1  w + B2  u        (discrete: x[k+1] = ...)
    z  = C1 x + D11 w + D12 u
    y  = C2 x + D21 w + D22 u

The design makes the closed loop ``T_zw`` internally stable with ``||T_zw||_inf < gamma``.

Sign conventions
----------------
- State feedback (:func:`hinf_state_feedback`) returns K with ``u = -K x`` (rotorlab's
  convention, as :func:`rotorlab.design.lqr`): ``A - B2 K`` is the closed loop.
- Output feedback (:func:`hinf_output_feedback`) returns the controller as a StateSpace
  from y to u with **positive** feedback, ``u = K(s) y``, i.e. the closed loop is the lower
  LFT of P and K. This is the controller of python-control's and MATLAB's ``hinfsyn``.

State feedback (``R1 = D12^T D12``, D11 = 0)
--------------------------------------------
``A^T X + X A + C1^T C1 - (X B2 + C1^T D12) R1^-1 (B2^T X + D12^T C1)
+ gamma^-2 X B1 B1^T X = 0``, stabilizing (``A + gamma^-2 B1 B1^T X - B2 K`` stable with
``K = R1^-1 (B2^T X + D12^T C1)``) and ``X >= 0``, solved as one LQ-game Riccati equation
with the indefinite input weight ``diag(-gamma^2 I, R1)`` by the extended-pencil solver
of :mod:`rotorlab.design.lqr`; the discrete game is in :func:`hinf_state_feedback`.

Output feedback, continuous (the general case, D11 != 0 allowed)
----------------------------------------------------------------
u and y are scaled and z and w rotated (orthogonal U, V: norms unchanged) so that
``D12 = [0; I]`` and ``D21 = [0, I]``; D22 is set aside (below). With ``D1. = [D11, D12]``,
``D.1 = [D11; D21]``, ``R = D1.^T D1. - diag(gamma^2 I, 0)``, ``Rt = D.1 D.1^T -
diag(gamma^2 I, 0)``, X and Y are the stabilizing solutions of (Zhou, Doyle and Glover,
*Robust and Optimal Control*, 1996, chapter 17, after Glover and Doyle 1988)::

    A^T X + X A + C1^T C1 - (X B + C1^T D1.) R^-1 (B^T X + D1.^T C1) = 0,   B = [B1, B2]
    A Y + Y A^T + B1 B1^T - (Y C^T + B1 D.1^T) Rt^-1 (C Y + D.1 B1^T) = 0,   C = [C1; C2]

and gamma is achievable iff gamma > max(sigma_max([D1111, D1112]), sigma_max([D1111;
D1121])) (the part of D11 no controller feedthrough reaches), X >= 0, Y >= 0 and
``rho(X Y) < gamma^2`` (Doyle, Glover, Khargonekar and Francis 1989). With
``F = -R^-1 (D1.^T C1 + B^T X)``, ``L = -(B1 D.1^T + Y C^T) Rt^-1`` and
``Z = (I - gamma^-2 Y X)^-1``, partitioned as in the reference, the central controller is::

    Dk = -D1121 D1111^T (gamma^2 I - D1111 D1111^T)^-1 D1112 - D1122
    D12h D12h^T = I - D1121 (gamma^2 I - D1111^T D1111)^-1 D1121^T   (Cholesky)
    D21h^T D21h = I - D1112^T (gamma^2 I - D1111 D1111^T)^-1 D1112
    B2h = Z (B2 + L12) D12h,   C2h = -D21h (C2 + F12)
    Bk = -Z L2 + B2h D12h^-1 Dk,   Ck = F2 + Dk D21h^-1 C2h,   Ak = A + B F + Bk D21h^-1 C2h

With D11 = 0 this is the DGKF controller ``xk' = (A + gamma^-2 B1 B1^T X + B2 F + Z L (C2 +
gamma^-2 D21 B1^T X)) xk - Z L y``, ``u = F xk`` (strictly proper). The controller is
designed for D22 = 0 and then fed ``y - D22 u``: ``u = (I + Dk D22)^-1 (Ck xk + Dk y)``
(a level at which ``I + Dk D22`` is singular, an ill-posed loop, fails the verification
below and gamma is raised).

Output feedback, discrete: the bilinear map
-------------------------------------------
A discrete plant is mapped to the continuous plant ``Pc(s) = P(z)``,
``z = (1 + s) / (1 - s)`` (Tustin with unit "sample time" T = 2, no prewarping; MATLAB's
``hinfsyn`` documents the same route for discrete plants)::

    Ac = (A + I)^-1 (A - I),   Bc = sqrt2 (A + I)^-1 B,   Cc = sqrt2 C (A + I)^-1,
    Dc = D - C (A + I)^-1 B = P(-1)

The map sends the unit circle onto the imaginary axis (``e^{j theta}`` to ``j tan(theta /
2)``) and the open disc onto the open left half-plane; it maps proper real-rational
controllers one to one and commutes with the LFT, so it keeps internal stability and the
closed loop's H-infinity norm: the discrete optimum is the continuous one, exactly.
``Pc`` generally has D11 and D22 != 0 (handled above). Its controller is mapped back by
the inverse map (Tustin with T = 2) and given the plant's dt; the closed loop and its norm
are then computed in discrete time. The continuous assumptions on ``Pc`` are the discrete
ones on P: D12 and D21 of full rank at z = -1 (``D12 - C1 (A + I)^-1 B2`` and ``D21 - C2
(A + I)^-1 B1``; the discrete D12 itself may be 0) and the regularity conditions on the
whole unit circle. When A's eigenvalues lie closer to z = -1 than to z = +1, the plant
``P(-z)`` (realization ``(-A, -B, C, D)``) is mapped instead, so that z = +1 goes to
s = infinity, and the controller found is flipped back (``K(z) = K'(-z)``): the map's
conditioning depends on the distance of the poles to the point sent to infinity. An A
with eigenvalues at both z = 1 and z = -1 is refused.

Loop shaping
------------
:func:`hinf_loop_shaping` is Glover and McFarlane's normalized coprime factor robust
stabilization of a shaped plant ``W2 G W1``: its optimal level is known in closed form from
two Riccati equations (no gamma-iteration) and its controller is explicit; its achieved
margin is checked on the actual four-block loop, as the designs above.

Assumptions checked before solving (each raises its own error saying the fix):
(A, B2) stabilizable and (C2, A) detectable (NotStabilizableError / NotDetectableError);
D12 full column rank, D21 full row rank, and the regularity conditions
``rank [[A - jwI, B2], [C1, D12]] = n + nu`` and ``rank [[A - jwI, B1], [C2, D21]] = n + ny``
for every real w (DomainError naming the offending invariant zeros on the axis; on the
unit circle for discrete plants).

gamma-iteration
---------------
Without ``gamma``, the smallest feasible gamma is bracketed by doubling / halving from 1
and then bisected geometrically until ``gamma_upper / gamma_lower <= 1 + rtol``; the design
is made at ``gamma_upper`` (a feasible level), so the returned ``gamma`` is within ``rtol``
(relative) above the optimum. Each design then closes the loop, checks it is stable and
computes its norm with :func:`rotorlab.linear.hinf_norm`; that norm is always
``<= gamma``. Very close to the optimum the central controller is ill-conditioned
(``I - gamma^-2 Y X`` nearly singular) and round-off can push the computed closed-loop norm
a few 1e-8 above gamma; gamma is then raised by ``(1 + rtol)``, ``(1 + 2 rtol)``,
``(1 + 4 rtol)``, ... until the check holds (one step in the random tests; the four-block
loop-shaping problem of a plant with gamma_min = 211 needed 7 at rtol = 1e-6, its central
controller having entries of 1e7 there), so the returned gamma is within a few ``rtol`` of
the optimum, which lies in ``(gamma_lower, gamma]``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from rotorlab._arrays import as_number
from rotorlab.design._checks import (
    check_system,
    format_modes,
    result_array,
    stability_region,
    unstable_uncontrollable_modes,
)
from rotorlab.design.lqr import riccati
from rotorlab.errors import (
    ArgumentTypeError,
    DimensionError,
    DomainError,
    InfeasibleGammaError,
    NotDetectableError,
    NotStabilizableError,
    ParameterError,
    RiccatiError,
)
from rotorlab.linear.analysis import is_stable_eigenvalue, observability
from rotorlab.linear.discretize import discretize
from rotorlab.linear.norms import hinf_norm
from rotorlab.linear.statespace import StateSpace

__all__ = [
    "HinfLoopShaping",
    "HinfOutputFeedback",
    "HinfStateFeedback",
    "hinf_loop_shaping",
    "hinf_output_feedback",
    "hinf_state_feedback",
    "mixed_sensitivity_plant",
]

_RANK_RTOL = 1e-10  # singular values of D12 / D21 below this times the largest: rank deficient
_AXIS_RTOL = 1e-9  # an invariant zero with |Re| <= this * max(1, ||A||) is on the axis
_PSD_RTOL = 1e-8  # X, Y count as >= 0 when their smallest eigenvalue >= -this * scale
_GAMMA_STEPS = 80  # doublings / halvings from gamma = 1 when bracketing: 2^±80
_NORM_RTOL = 1e-12  # hinf_norm tolerance in the verification


# --------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class HinfStateFeedback:
    """An H-infinity state-feedback design; the law is ``u = -K x``.

    Attributes
    ----------
    K : (nu, n) ndarray
        Gain; ``A - B2 K`` is the closed loop.
    X : (n, n) ndarray
        Stabilizing solution (>= 0) of the control Riccati equation at ``gamma``.
    gamma : float
        Level at which the design was made: ``||T_zw||_inf < gamma``.
    gamma_lower : float
        Largest level found infeasible by the gamma-iteration (0.0 if none was, or the
        caller fixed ``gamma``); the optimum lies in ``(gamma_lower, gamma]``.
    closed_loop_norm : float
        ``||T_zw||_inf`` of the actual closed loop, by :func:`rotorlab.linear.hinf_norm`.
    poles : (n,) complex ndarray
        ``eig(A - B2 K)`` (rad/s; z-plane if discrete).
    closed_loop : StateSpace
        ``T_zw``: ``x' = (A - B2 K) x + B1 w``, ``z = (C1 - D12 K) x`` (same dt as the plant).
    states, inputs : tuple of str
        Names of the columns (plant states) and rows (control inputs) of K.
    """

    K: np.ndarray
    X: np.ndarray
    gamma: float
    gamma_lower: float
    closed_loop_norm: float
    poles: np.ndarray
    closed_loop: StateSpace
    states: tuple[str, ...]
    inputs: tuple[str, ...]

    def __post_init__(self) -> None:
        n, m = len(self.states), len(self.inputs)
        object.__setattr__(self, "K", result_array("K", self.K, (m, n)))
        object.__setattr__(self, "X", result_array("X", self.X, (n, n)))
        object.__setattr__(self, "poles", result_array("poles", self.poles, (n,), complex))


@dataclass(frozen=True, eq=False)
class HinfOutputFeedback:
    """An H-infinity output-feedback design (central controller); ``u = K(s) y``.

    Attributes
    ----------
    controller : StateSpace
        From the measurements y to the controls u, positive feedback (the closed loop is
        the lower LFT of the plant and the controller, as python-control's ``hinfsyn``).
        Its n states are named ``<plant state>_hat`` (it is an observer of x).
    X, Y : (n, n) ndarray
        Stabilizing solutions (>= 0) of the control and filter Riccati equations at gamma
        (for the plant scaled and rotated so that D12 = [0; I], D21 = [0, I]; for a
        discrete plant, those of its continuous bilinear equivalent).
    gamma : float
        Level at which the design was made: ``||T_zw||_inf < gamma``.
    gamma_lower : float
        Largest level found infeasible (0.0 if none, or ``gamma`` was fixed).
    closed_loop_norm : float
        ``||T_zw||_inf`` of the actual closed loop, by :func:`rotorlab.linear.hinf_norm`.
    poles : (2 n,) complex ndarray
        Closed-loop eigenvalues (rad/s; z-plane if discrete).
    closed_loop : StateSpace
        ``T_zw`` with states ``[x, x_hat]``, inputs w, outputs z.
    """

    controller: StateSpace
    X: np.ndarray
    Y: np.ndarray
    gamma: float
    gamma_lower: float
    closed_loop_norm: float
    poles: np.ndarray
    closed_loop: StateSpace

    def __post_init__(self) -> None:
        n = self.X.shape[0]
        object.__setattr__(self, "X", result_array("X", self.X, (n, n)))
        object.__setattr__(self, "Y", result_array("Y", self.Y, (n, n)))
        k = self.closed_loop.nstates
        object.__setattr__(self, "poles", result_array("poles", self.poles, (k,), complex))


# --------------------------------------------------------------------------- plant
@dataclass(frozen=True)
class _Blocks:
    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    D11: np.ndarray
    D12: np.ndarray
    D21: np.ndarray
    D22: np.ndarray
    dt: float | None

    @classmethod
    def split(
        cls,
        A: np.ndarray,
        B: np.ndarray,
        C: np.ndarray,
        D: np.ndarray,
        nw: int,
        nz: int,
        dt: float | None,
    ) -> _Blocks:
        """The blocks of ``(A, [B1 B2], [C1; C2], [[D11 D12]; [D21 D22]])`` with ``nw``
        exogenous inputs and ``nz`` performance outputs first."""
        return cls(
            A=A,
            B1=B[:, :nw],
            B2=B[:, nw:],
            C1=C[:nz],
            C2=C[nz:],
            D11=D[:nz, :nw],
            D12=D[:nz, nw:],
            D21=D[nz:, :nw],
            D22=D[nz:, nw:],
            dt=dt,
        )


def _count(name: str, value: object, total: int, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ArgumentTypeError(f"{name} must be an int (the number of {what}), got {value!r}.")
    v = int(value)
    if not 1 <= v < total:
        raise DimensionError(
            f"{name} = {v} {what}, but the plant has {total}: it must be between 1 and "
            f"{total - 1}, so that the remaining {total - v if v < total else 0} are the "
            "exogenous ones (partitioning as python-control's hinfsyn: the last ones are the "
            "controls / measurements)."
        )
    return v


def _partition(func: str, plant: object, nu: object, ny: object | None) -> _Blocks:
    plant = check_system(func, plant)
    nu_ = _count("nu", nu, plant.ninputs, "control inputs (the last inputs)")
    p = plant.noutputs
    ny_ = 0 if ny is None else _count("ny", ny, p, "measured outputs (the last outputs)")
    if ny is None and p == 0:
        raise DimensionError(f"{func} needs at least one performance output z.")
    nw, nz = plant.ninputs - nu_, p - ny_
    return _Blocks.split(plant.A, plant.B, plant.C, plant.D, nw, nz, plant.dt)


def _orthonormal_complement(M: np.ndarray) -> np.ndarray:
    """Columns spanning the orthogonal complement of range(M) (M of full column rank)."""
    U = np.linalg.svd(M)[0]
    return U[:, M.shape[1] :]


def _full_column_rank(name: str, M: np.ndarray, what: str, fix: str) -> None:
    sv = np.linalg.svd(M, compute_uv=False)
    rows, cols = M.shape
    if rows < cols or sv.size < cols or sv[-1] <= _RANK_RTOL * max(sv[0], 1e-300):
        smallest = float(sv[-1]) if sv.size == cols else 0.0
        raise DomainError(
            f"{name} ({rows} x {cols}) must have full {what} rank (its smallest singular value "
            f"is {smallest:.3g}): {fix}"
        )


def _axis_zeros(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, dt: float | None = None
) -> np.ndarray:
    """Invariant zeros of (A, B, C, D) on the imaginary axis (discrete: on the unit
    circle); D of full column rank.

    ``[[A - s I, B], [C, D]] [x; u] = 0`` gives ``u = -D^+ C x``, ``Dperp^T C x = 0`` and
    ``(A - B D^+ C - s I) x = 0``: the zeros are the modes of ``A - B D^+ C`` unobservable
    from ``Dperp^T C``. They are eigenvalues of ``A - B D^+ C``, so one ``eig`` decides the
    common case (no eigenvalue on the axis: no zero there); the full PBH test of
    :func:`rotorlab.linear.observability` runs only when some eigenvalue is on it.
    """
    Dp = np.linalg.pinv(D)
    Ar = A - B @ Dp @ C
    thr = _AXIS_RTOL * max(1.0, float(np.linalg.norm(A, 2)))

    def on_axis(z: np.ndarray) -> np.ndarray:
        if dt is not None:
            return z[np.abs(np.abs(z) - 1.0) <= _AXIS_RTOL]
        return z[np.abs(z.real) <= thr]

    zeros = on_axis(np.linalg.eigvals(Ar))
    Cr = _orthonormal_complement(D).T @ C
    if zeros.size == 0 or Cr.shape[0] == 0:
        return zeros
    return on_axis(np.asarray(observability(StateSpace(Ar, np.zeros((A.shape[0], 0)), Cr)).modes))


def _refuse_d11(func: str, b: _Blocks) -> None:
    if np.any(b.D11):
        raise DimensionError(
            f"{func} supports D11 = 0 only (the w -> z feedthrough); this plant has "
            f"max |D11| = {float(np.max(np.abs(b.D11))):.3g}. Use weights that roll off at "
            "high frequency (strictly proper W1), or hinf_output_feedback (it handles D11) "
            "with y = x plus a small measurement noise eps * I in w."
        )


@dataclass(frozen=True)
class _Bilinear:
    """The continuous equivalent ``c`` of a discrete plant and the point ``z0`` (-1 or +1)
    of the unit circle that the map sends to s = infinity (module docstring)."""

    c: _Blocks
    z0: float

    def to_z(self, s: np.ndarray) -> np.ndarray:
        """z of s: ``z = -z0 (1 + s) / (1 - s)``."""
        return -self.z0 * (1.0 + s) / (1.0 - s)

    def value_at_z0(self, D: str, C: str, B: str) -> str:
        """How ``P(z0) = D + C (z0 I - A)^-1 B`` is written in messages."""
        return f"{D} - {C} (A + I)^-1 {B}" if self.z0 < 0 else f"{D} + {C} (I - A)^-1 {B}"

    @property
    def where(self) -> str:
        return "z = -1 (the Nyquist frequency)" if self.z0 < 0 else "z = 1 (zero frequency)"


def _check_control_side(
    func: str, b: _Blocks, states: tuple[str, ...], via: _Bilinear | None = None
) -> None:
    """D12's rank, (A, B2) stabilizable, the u -> z regularity condition.

    ``via``: the continuous bilinear equivalent of a discrete plant ``b`` (output feedback);
    D12's rank and the regularity condition are then checked on it (they are the discrete
    plant's regularity conditions on the unit circle, z0 included).
    """
    cb = b if via is None else via.c
    name = "D12" if via is None else via.value_at_z0("D12", "C1", "B2")
    if via is not None:
        fix = (
            f"the discrete plant's u -> z path loses rank at {via.where}: its value there, "
            f"{name} (the D12 of the bilinear equivalent), is rank deficient, so the "
            "regularity condition fails there and no stabilizing Riccati solution exists. "
            "Penalize every control input in z directly (a row block rho * I on u) or move "
            "the plant's zero away from that point."
        )
    else:
        fix = (
            "every control input must be penalized in z directly (add a weight on u, e.g. a "
            "row block rho * I in z), else the optimal gains are infinite (a singular problem)."
        )
    _full_column_rank(name, cb.D12, "column", fix)
    modes = unstable_uncontrollable_modes(b.A, b.B2, b.dt)
    if modes.size:
        raise NotStabilizableError(
            f"(A, B2) is not stabilizable: the eigenvalue(s) {format_modes(modes)} of A are "
            f"{stability_region(b.dt)} and no control input moves them, so no controller "
            "stabilizes the plant. Add an actuator that reaches them (a column of B2)."
        )
    zeros = _axis_zeros(cb.A, cb.B2, cb.C1, cb.D12, cb.dt)
    if via is not None:
        zeros = via.to_z(zeros)
    if zeros.size:
        where, axis, lam = (
            ("s", "imaginary axis", "jw") if b.dt is None else ("z", "unit circle", "z")
        )
        raise DomainError(
            f"the regularity condition rank [[A - {lam}I, B2], [C1, D12]] = n + nu fails at "
            f"{where} = {format_modes(zeros)}: the path u -> z has invariant zeros on the "
            f"{axis} (e.g. an integrator in the plant not seen by z, or a weight with a zero "
            "at s = 0), so the control Riccati equation has no stabilizing solution for any "
            "gamma. Move the zero off the axis (shift a weight's pole/zero to -epsilon) or "
            f"penalize the states involved ({list(states)}) in z."
        )


def _check_filter_side(func: str, b: _Blocks, via: _Bilinear | None = None) -> None:
    """D21's rank, (C2, A) detectable, the w -> y regularity condition (``via`` as above)."""
    cb = b if via is None else via.c
    name = "D21" if via is None else via.value_at_z0("D21", "C2", "B1")
    if via is not None:
        fix = (
            f"the discrete plant's w -> y path loses rank at {via.where}: its value there, "
            f"{name} (the D21 of the bilinear equivalent), is rank deficient, so the filter "
            "regularity condition fails there. Corrupt every measurement by some exogenous "
            "input (a sensor-noise input eps * I to y in w)."
        )
    else:
        fix = (
            "every measurement must be corrupted by some exogenous input (add a sensor-noise "
            "input eps * I to y in w), else the filter gains are infinite (a singular problem)."
        )
    _full_column_rank(f"({name})^T", cb.D21.T, "column (D21 full row)", fix)
    modes = unstable_uncontrollable_modes(b.A.T, b.C2.T, b.dt)
    if modes.size:
        raise NotDetectableError(
            f"(C2, A) is not detectable: the eigenvalue(s) {format_modes(modes)} of A are "
            f"{stability_region(b.dt)} and no measurement sees them, so no controller "
            "stabilizes the plant. Measure a signal that depends on them (a row of C2)."
        )
    zeros = _axis_zeros(cb.A.T, cb.C2.T, cb.B1.T, cb.D21.T, cb.dt)
    if via is not None:
        zeros = via.to_z(zeros)
    if zeros.size:
        where, axis, lam = (
            ("s", "imaginary axis", "jw") if b.dt is None else ("z", "unit circle", "z")
        )
        raise DomainError(
            f"the regularity condition rank [[A - {lam}I, B1], [C2, D21]] = n + ny fails at "
            f"{where} = {format_modes(zeros)}: the path w -> y has invariant zeros on the "
            f"{axis}, so the filter Riccati equation has no stabilizing solution for any gamma. "
            "Let the disturbances w reach the modes involved (a column of B1) or move the "
            "zero off the axis."
        )


# --------------------------------------------------------------------------- Riccati
def _inv_sqrt(R: np.ndarray) -> np.ndarray:
    lam, V = np.linalg.eigh(0.5 * (R + R.T))
    return (V / np.sqrt(lam)) @ V.T


def _game_are(
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    S: np.ndarray,
    dt: float | None,
) -> np.ndarray | str:
    """Stabilizing solution X >= 0 of the LQ-game Riccati equation (indefinite R), or why
    not (the equation of :func:`rotorlab.design.lqr.riccati`)."""
    try:
        X = riccati(A, B, Q, R, S, dt, "H-infinity")[0]
    except RiccatiError:
        return "it has no stabilizing solution"
    lam = np.linalg.eigvalsh(X)
    # X >= 0 up to round-off of the larger of ||X|| and the scale ||Q|| / ||A|| of a
    # solution (X may be exactly 0: D12 square and A - B2 D12^-1 C1 stable)
    floor = float(np.linalg.norm(Q, 2)) / max(float(np.linalg.norm(A, 2)), 1.0)
    if lam.size and lam[0] < -_PSD_RTOL * max(float(np.max(np.abs(lam))), floor, 1e-300):
        return f"its stabilizing solution is not >= 0 (smallest eigenvalue {lam[0]:.3g})"
    return X


def _game_riccati(
    A: np.ndarray,
    B1: np.ndarray,
    B2: np.ndarray,
    C1: np.ndarray,
    D12: np.ndarray,
    gamma: float,
    dt: float | None = None,
) -> np.ndarray | str:
    """X of the state-feedback control Riccati equation for ``D12^T D12 = I``, D11 = 0 at
    gamma, or why not."""
    n, nw = B1.shape
    nu = B2.shape[1]
    R = np.zeros((nw + nu, nw + nu))
    R[:nw, :nw] = -(gamma**2) * np.eye(nw)
    R[nw:, nw:] = np.eye(nu)
    S = np.hstack([np.zeros((n, nw)), C1.T @ D12])
    X = _game_are(A, np.hstack([B1, B2]), C1.T @ C1, R, S, dt)
    if isinstance(X, str):
        return X
    if dt is not None:  # the disturbance's one-step problem must be concave: g^2 I > B1^T X B1
        V = gamma**2 * np.eye(nw) - B1.T @ X @ B1
        lv = np.linalg.eigvalsh(0.5 * (V + V.T))
        if lv[0] <= 1e-12 * gamma**2:
            return (
                f"gamma^2 I - B1^T X B1 is not positive definite (smallest eigenvalue {lv[0]:.3g})"
            )
    return X


@dataclass(frozen=True)
class _Scaled:
    """The plant with u scaled so that D12^T D12 = I (state feedback)."""

    b: _Blocks
    Su: np.ndarray  # u = Su u_scaled  (R1^-1/2)


def _scale(b: _Blocks) -> _Scaled:
    Su = _inv_sqrt(b.D12.T @ b.D12)
    sb = _Blocks(
        A=b.A,
        B1=b.B1,
        B2=b.B2 @ Su,
        C1=b.C1,
        C2=b.C2,
        D11=b.D11,
        D12=b.D12 @ Su,
        D21=b.D21,
        D22=np.zeros_like(b.D22),
        dt=b.dt,
    )
    return _Scaled(sb, Su)


@dataclass(frozen=True)
class _Normalized:
    """The plant in the coordinates of Zhou, Doyle and Glover's section 17.3:
    ``D12 = [0; I]``, ``D21 = [0, I]`` (D22 left out: handled by the caller).

    ``u = Su u~``, ``y~ = Sy y``, ``z~ = U^T z``, ``w = V w~`` (U, V orthogonal, so norms
    are unchanged); A, B1 = B1 V, B2 = B2 Su, C1 = U^T C1, C2 = Sy C2, D11 = U^T D11 V.
    """

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    D11: np.ndarray
    Su: np.ndarray
    Sy: np.ndarray


def _normalize(b: _Blocks) -> _Normalized:
    Su = _inv_sqrt(b.D12.T @ b.D12)
    Sy = _inv_sqrt(b.D21 @ b.D21.T)
    D12s, D21s = b.D12 @ Su, Sy @ b.D21
    U = np.hstack([_orthonormal_complement(D12s), D12s])  # U^T D12s = [0; I]
    V = np.hstack([_orthonormal_complement(D21s.T), D21s.T])  # D21s V = [0, I]
    return _Normalized(
        A=b.A,
        B1=b.B1 @ V,
        B2=b.B2 @ Su,
        C1=U.T @ b.C1,
        C2=Sy @ b.C2,
        D11=U.T @ b.D11 @ V,
        Su=Su,
        Sy=Sy,
    )


def _smax(M: np.ndarray) -> float:
    return float(np.linalg.norm(M, 2)) if M.size else 0.0


class _OutputFeedbackGame:
    """The two Riccati equations and the central controller of the general (D11 != 0)
    continuous H-infinity problem, Zhou, Doyle and Glover (1996), chapter 17 (the general
    case, after Glover and Doyle 1988), on a :class:`_Normalized` plant. Dimensions: w = [w1; w2]
    with w2 of size ny, z = [z1; z2] with z2 of size nu, D11 = [[D1111, D1112], [D1121,
    D1122]] accordingly."""

    def __init__(self, nb: _Normalized) -> None:
        self.nb = nb
        n = nb.A.shape[0]
        self.n = n
        self.nw, self.nu = nb.B1.shape[1], nb.B2.shape[1]
        self.nz, self.ny = nb.C1.shape[0], nb.C2.shape[0]
        self.p1 = self.nz - self.nu  # rows of z1
        self.m1 = self.nw - self.ny  # columns of w1
        D12 = np.vstack([np.zeros((self.p1, self.nu)), np.eye(self.nu)])
        D21 = np.hstack([np.zeros((self.ny, self.m1)), np.eye(self.ny)])
        self.D1dot = np.hstack([nb.D11, D12])  # [D11, D12]
        self.Ddot1 = np.vstack([nb.D11, D21])  # [D11; D21]
        self.B = np.hstack([nb.B1, nb.B2])
        self.C = np.vstack([nb.C1, nb.C2])
        D = nb.D11
        self.D1111, self.D1112 = D[: self.p1, : self.m1], D[: self.p1, self.m1 :]
        self.D1121, self.D1122 = D[self.p1 :, : self.m1], D[self.p1 :, self.m1 :]
        # gamma must exceed these for any controller (the feedthrough u cannot cancel)
        self.bound = max(_smax(D[: self.p1]), _smax(D[:, : self.m1]))

    def weights(self, g: float) -> tuple[np.ndarray, np.ndarray]:
        """``R = D1.^T D1. - diag(g^2 I, 0)`` and ``Rt = D.1 D.1^T - diag(g^2 I, 0)``."""
        R = self.D1dot.T @ self.D1dot
        R[: self.nw, : self.nw] -= g * g * np.eye(self.nw)
        Rt = self.Ddot1 @ self.Ddot1.T
        Rt[: self.nz, : self.nz] -= g * g * np.eye(self.nz)
        return R, Rt

    def feasible(self, g: float) -> tuple[np.ndarray, np.ndarray] | str:
        nb = self.nb
        if not g > self.bound * (1.0 + 1e-12):
            return (
                f"gamma is not above max(sigma_max([D1111, D1112]), sigma_max([D1111; D1121])) "
                f"= {self.bound:.6g}, the part of D11 no controller feedthrough can cancel"
            )
        R, Rt = self.weights(g)
        X = _game_are(nb.A, self.B, nb.C1.T @ nb.C1, R, nb.C1.T @ self.D1dot, None)
        if isinstance(X, str):
            return f"control Riccati equation: {X}"
        Y = _game_are(nb.A.T, self.C.T, nb.B1 @ nb.B1.T, Rt, nb.B1 @ self.Ddot1.T, None)
        if isinstance(Y, str):
            return f"filter Riccati equation: {Y}"
        rho = float(np.max(np.abs(np.linalg.eigvals(X @ Y)))) if self.n else 0.0
        if not rho < g * g * (1.0 - 1e-12):
            return (
                f"coupling condition fails: spectral radius of X Y = {rho:.6g} >= "
                f"gamma^2 = {g * g:.6g}"
            )
        return X, Y

    def central(
        self, g: float, X: np.ndarray, Y: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(Ak, Bk, Ck, Dk) of the central controller from y~ to u~ (positive feedback)."""
        nb, n, p1, m1, nw, nz = self.nb, self.n, self.p1, self.m1, self.nw, self.nz
        R, Rt = self.weights(g)
        F = -np.linalg.solve(R, self.D1dot.T @ nb.C1 + self.B.T @ X)
        L = -np.linalg.solve(Rt, self.Ddot1 @ nb.B1.T + self.C @ Y).T  # Rt symmetric
        F12, F2 = F[m1:nw], F[nw:]
        L12, L2 = L[:, p1:nz], L[:, nz:]
        D1111, D1112, D1121, D1122 = self.D1111, self.D1112, self.D1121, self.D1122
        G1 = g * g * np.eye(p1) - D1111 @ D1111.T
        G2 = g * g * np.eye(m1) - D1111.T @ D1111
        Dh11 = -D1121 @ D1111.T @ np.linalg.solve(G1, D1112) - D1122
        # positive definite when gamma > self.bound (Schur complements of R and Rt)
        Dh12 = np.linalg.cholesky(np.eye(self.nu) - D1121 @ np.linalg.solve(G2, D1121.T))
        Dh21 = np.linalg.cholesky(np.eye(self.ny) - D1112.T @ np.linalg.solve(G1, D1112)).T
        Z = np.linalg.inv(np.eye(n) - (Y @ X) / (g * g))
        Bh2 = Z @ (nb.B2 + L12) @ Dh12
        Ch2 = -Dh21 @ (nb.C2 + F12)
        Bh1 = -Z @ L2 + Bh2 @ np.linalg.solve(Dh12, Dh11)
        Dh21inv_Ch2 = np.linalg.solve(Dh21, Ch2)
        Ch1 = F2 + Dh11 @ Dh21inv_Ch2
        Ah = nb.A + self.B @ F + Bh1 @ Dh21inv_Ch2
        return Ah, Bh1, Ch1, Dh11


_T = TypeVar("_T")


def _gamma_iteration(
    feasible: Callable[[float], _T | str], rtol: float, what: str
) -> tuple[float, float, _T]:
    """Bracket and bisect the smallest feasible gamma; returns (upper, lower, design)."""
    g = 1.0
    d = feasible(g)
    lo, hi = 0.0, np.inf
    d_hi: _T | None = None
    if isinstance(d, str):
        lo = g
        for _ in range(_GAMMA_STEPS):
            g *= 2.0
            d = feasible(g)
            if not isinstance(d, str):
                hi, d_hi = g, d
                break
            lo = g
        else:
            raise RiccatiError(
                f"no gamma up to {g:.3g} is feasible for the {what} although the "
                f"assumptions hold ({d}); the plant is numerically ill-conditioned: "
                "rescale its states, inputs and outputs to similar magnitudes."
            )
    else:
        hi, d_hi = g, d
        for _ in range(_GAMMA_STEPS):
            g *= 0.5
            d = feasible(g)
            if isinstance(d, str):
                lo = g
                break
            hi, d_hi = g, d
    while lo > 0.0 and hi / lo > 1.0 + rtol:
        mid = float(np.sqrt(lo * hi))
        d = feasible(mid)
        if isinstance(d, str):
            lo = mid
        else:
            hi, d_hi = mid, d
    assert d_hi is not None
    return hi, lo, d_hi


def _check_gamma_options(gamma: object, rtol: object) -> tuple[float | None, float]:
    r = as_number("rtol", rtol, "a relative tolerance in [1e-9, 0.5]")
    if not 1e-9 <= r <= 0.5:
        raise ParameterError(f"rtol must lie in [1e-9, 0.5], got {r:g}.")
    if gamma is None:
        return None, r
    g = as_number("gamma", gamma, "None (iterate to the optimum) or a positive H-infinity level")
    if g <= 0.0:
        raise ParameterError(f"gamma must be > 0 (an H-infinity level), got {g:g}.")
    return g, r


def _design(
    feasible: Callable[[float], _T | str],
    verify: Callable[[float, _T], tuple[float, bool]],
    gamma: float | None,
    rtol: float,
    what: str,
) -> tuple[float, float, _T, float]:
    """Design at the given or the iterated gamma and verify the closed loop."""
    if gamma is not None:
        d = feasible(gamma)
        if isinstance(d, str):
            best, _, _ = _gamma_iteration(feasible, 1e-3, what)
            raise InfeasibleGammaError(
                f"gamma = {gamma:.6g} is not achievable by {what}: at this level the "
                f"{d}. The smallest achievable gamma is about {best:.6g} (within 0.1 %); "
                "pass a larger gamma, or gamma=None to iterate to the optimum."
            )
        norm, ok = verify(gamma, d)
        if not ok:
            raise RiccatiError(
                f"the {what} at gamma = {gamma:.6g} passed the Riccati tests but its closed "
                f"loop is not stable with norm < gamma (norm {norm:.6g}): gamma is too close "
                "to the optimum for double precision; take a slightly larger gamma."
            )
        return gamma, 0.0, d, norm
    hi, lo, d_hi = _gamma_iteration(feasible, rtol, what)
    g, step = hi, rtol
    for _ in range(40):
        norm, ok = verify(g, d_hi)
        if ok:
            return g, lo, d_hi, norm
        for _ in range(40):  # steps (1 + rtol), (1 + 2 rtol), (1 + 4 rtol), ... <= 2
            g *= 1.0 + step
            step = min(2.0 * step, 1.0)
            d = feasible(g)
            if not isinstance(d, str):
                break
        else:
            break
        d_hi = d
    raise RiccatiError(
        f"the {what} near the optimal gamma ~ {hi:.6g} could not be verified (closed-loop "
        "norm above gamma or unstable); the plant is numerically ill-conditioned: rescale it."
    )


# --------------------------------------------------------------------------- public
def hinf_state_feedback(
    plant: StateSpace, *, nu: int, gamma: float | None = None, rtol: float = 1e-4
) -> HinfStateFeedback:
    """H-infinity state feedback ``u = -K x`` making ``||T_zw||_inf < gamma``.

    Parameters
    ----------
    plant : StateSpace
        Generalized plant ``x' = A x + B1 w + B2 u`` (discrete: ``x[k+1] = ...``),
        ``z = C1 x + D12 u`` (every output is a performance output; the state is
        measured). Inputs ``[w, u]``.
    nu : int, keyword-only
        Number of control inputs u: the last ``nu`` inputs (python-control's ``ncon``).
    gamma : float, optional
        Design level. Omitted: the gamma-iteration finds the optimum to ``rtol``.
    rtol : float, keyword-only
        Relative tolerance of the gamma-iteration, in ``[1e-9, 0.5]``.

    Returns
    -------
    HinfStateFeedback
        Continuous: ``K = R1^-1 (B2^T X + D12^T C1)`` (module docstring). Discrete: X is the
        stabilizing solution (>= 0) of the game DARE ``X = A^T X A + C1^T C1 - (A^T X B + S)
        (R + B^T X B)^-1 (B^T X A + S^T)`` with ``B = [B1, B2]``, ``R = diag(-gamma^2 I, R1)``,
        ``S = [0, C1^T D12]``, with ``gamma^2 I - B1^T X B1 > 0``; the control moves before
        the disturbance, so ``K = (R1 + B2^T Xt B2)^-1 (B2^T Xt A + D12^T C1)`` with
        ``Xt = X + X B1 (gamma^2 I - B1^T X B1)^-1 B1^T X``. Also gamma, the closed loop and
        its norm (``<= gamma``, by :func:`rotorlab.linear.hinf_norm`). In continuous time
        (D11 = 0) the optimal gamma of state feedback equals that of full information (u
        may use w too); in discrete time full information can do better, as there u[k] may
        react to w[k] within the same step.
        When the optimum is reached only as the gain grows without bound (a singular
        optimum, e.g. an unstable scalar plant, see the tests), the gain within ``rtol`` of
        it is huge: pass a larger ``gamma`` (say 1.1 times the optimum) for a usable design.

    Raises
    ------
    InfeasibleGammaError
        ``gamma`` is below the optimum; the message gives the optimum.
    DimensionError
        Wrong ``nu``, or D11 != 0.
    DomainError
        D12 not of full column rank; the u -> z regularity condition fails (invariant zeros
        on the imaginary axis, or on the unit circle if discrete).
    NotStabilizableError
        (A, B2) not stabilizable.
    RiccatiError
        Numerical failure (the message says what to rescale).
    """
    b = _partition("hinf_state_feedback", plant, nu, None)
    g0, r = _check_gamma_options(gamma, rtol)
    _refuse_d11("hinf_state_feedback", b)
    _check_control_side("hinf_state_feedback", b, plant.states)
    s = _scale(b)
    sb = s.b
    n = b.A.shape[0]
    nw = b.B1.shape[1]

    def feasible(g: float) -> tuple[np.ndarray, float] | str:
        X = _game_riccati(sb.A, sb.B1, sb.B2, sb.C1, sb.D12, g, b.dt)
        return (X, g) if not isinstance(X, str) else f"control Riccati equation: {X}"

    def gain(Xg: tuple[np.ndarray, float]) -> np.ndarray:
        X, g = Xg
        if b.dt is None:
            return s.Su @ (sb.B2.T @ X + sb.D12.T @ sb.C1)  # u = Su u_s, u_s = -(...) x
        # u moves first, w answers: X~ = X + X B1 (g^2 I - B1^T X B1)^-1 B1^T X
        Xt = X + X @ sb.B1 @ np.linalg.solve(g * g * np.eye(nw) - sb.B1.T @ X @ sb.B1, sb.B1.T @ X)
        Ks = np.linalg.solve(
            np.eye(sb.B2.shape[1]) + sb.B2.T @ Xt @ sb.B2, sb.B2.T @ Xt @ sb.A + sb.D12.T @ sb.C1
        )
        return s.Su @ Ks

    def closed(Xg: tuple[np.ndarray, float]) -> StateSpace:
        K = gain(Xg)
        return StateSpace(
            b.A - b.B2 @ K,
            b.B1,
            b.C1 - b.D12 @ K,
            np.zeros((b.C1.shape[0], nw)),
            b.dt,
            states=plant.states,
            inputs=plant.inputs[:nw],
            outputs=plant.outputs,
        )

    def verify(g: float, Xg: tuple[np.ndarray, float]) -> tuple[float, bool]:
        return _verify(closed(Xg), g)

    g, lo, Xg, norm = _design(feasible, verify, g0, r, "state feedback")
    K = gain(Xg)
    cl = closed(Xg)
    return HinfStateFeedback(
        K=K,
        X=Xg[0],
        gamma=float(g),
        gamma_lower=float(lo),
        closed_loop_norm=float(norm),
        poles=np.linalg.eigvals(cl.A) if n else np.zeros(0),
        closed_loop=cl,
        states=plant.states,
        inputs=plant.inputs[nw:],
    )


def _verify(cl: StateSpace, g: float) -> tuple[float, bool]:
    lam = np.linalg.eigvals(cl.A)
    if not np.all(is_stable_eigenvalue(lam, cl.dt, scale=float(np.linalg.norm(cl.A, 2)))):
        return float("inf"), False
    norm = hinf_norm(cl, rtol=_NORM_RTOL).value
    return norm, bool(norm <= g)


def _bilinear_equivalent(func: str, b: _Blocks) -> _Bilinear:
    """The continuous plant ``Pc(s) = P(z)`` at ``z = -z0 (1 + s) / (1 - s)``.

    ``z0 = -1`` (the default): ``Ac = (A + I)^-1 (A - I)``, ``Bc = sqrt2 (A + I)^-1 B``,
    ``Cc = sqrt2 C (A + I)^-1``, ``Dc = D - C (A + I)^-1 B = P(-1)``. ``z0 = +1`` when A's
    eigenvalues are closer to -1 than to +1: the same map applied to ``P(-z)``, whose
    realization is ``(-A, -B, C, D)``. Either sends the unit circle onto the imaginary axis
    and the open disc onto the open left half-plane, so it keeps H-infinity norms,
    stability and LFTs; choosing z0 away from the poles keeps ``Pc`` well conditioned (a pole
    at z = -1 + 1e-5 mapped through z0 = -1 cost 11 % of the optimal gamma).
    """
    n = b.A.shape[0]
    lam = np.linalg.eigvals(b.A)
    d_minus = float(np.min(np.abs(lam + 1.0)))
    d_plus = float(np.min(np.abs(lam - 1.0)))
    tol = _AXIS_RTOL * max(1.0, float(np.linalg.norm(b.A, 2)))
    if max(d_minus, d_plus) <= tol:
        raise DomainError(
            f"{func}: A has eigenvalues at both z = 1 and z = -1 (a mode oscillating at the "
            "Nyquist frequency beside an integrator), where the bilinear maps to continuous "
            "time used for discrete plants are singular. Close a static output loop u = K0 y "
            "that moves one of them first (then add K0 to the controller), or resample."
        )
    z0 = -1.0 if d_minus >= d_plus else 1.0
    A = b.A if z0 < 0 else -b.A
    B = np.hstack([b.B1, b.B2]) if z0 < 0 else -np.hstack([b.B1, b.B2])
    C = np.vstack([b.C1, b.C2])
    M = A + np.eye(n)
    MiB = np.linalg.solve(M, B)
    CMi = np.linalg.solve(M.T, C.T).T
    r2 = np.sqrt(2.0)
    Ac = np.linalg.solve(M, A - np.eye(n))
    Bc, Cc = r2 * MiB, r2 * CMi
    D = np.block([[b.D11, b.D12], [b.D21, b.D22]])
    Dc = D - C @ MiB
    nw, nz = b.B1.shape[1], b.C1.shape[0]
    c = _Blocks.split(Ac, Bc, Cc, Dc, nw, nz, None)
    return _Bilinear(c, z0)


def _close_lower(
    b: _Blocks, K: StateSpace, plant: StateSpace, nw: int, nz: int
) -> StateSpace | None:
    """The lower LFT of the plant and ``u = K y`` (positive feedback), or None when the
    loop is not well posed (``I - Dk D22`` singular)."""
    Ak, Bk, Ck, Dk = K.A, K.B, K.C, K.D
    W = np.eye(Dk.shape[0]) - Dk @ b.D22
    if np.linalg.cond(W) > 1e12:
        return None
    E = np.linalg.inv(W)  # u = E (Dk C2 x + Ck xk + Dk D21 w)
    EDk = E @ Dk
    # y = C2 x + D21 w + D22 u = (I + D22 E Dk) (C2 x + D21 w) + D22 E Ck xk
    Fy = np.eye(b.D22.shape[0]) + b.D22 @ EDk
    A = np.block(
        [
            [b.A + b.B2 @ EDk @ b.C2, b.B2 @ E @ Ck],
            [Bk @ Fy @ b.C2, Ak + Bk @ b.D22 @ E @ Ck],
        ]
    )
    B = np.vstack([b.B1 + b.B2 @ EDk @ b.D21, Bk @ Fy @ b.D21])
    C = np.hstack([b.C1 + b.D12 @ EDk @ b.C2, b.D12 @ E @ Ck])
    D = b.D11 + b.D12 @ EDk @ b.D21
    return StateSpace(
        A,
        B,
        C,
        D,
        b.dt,
        states=list(plant.states) + list(K.states),
        inputs=plant.inputs[:nw],
        outputs=plant.outputs[:nz],
    )


def hinf_output_feedback(
    plant: StateSpace, *, ny: int, nu: int, gamma: float | None = None, rtol: float = 1e-4
) -> HinfOutputFeedback:
    """H-infinity output feedback: the central controller ``u = K y`` (continuous or discrete).

    Parameters
    ----------
    plant : StateSpace
        Generalized plant with inputs ``[w, u]`` and outputs ``[z, y]`` (partitioning and
        equations in the module docstring), continuous (``dt=None``) or discrete
        (``x[k+1] = A x + B1 w + B2 u``, ``dt > 0``).
    ny : int, keyword-only
        Number of measurements y: the last ``ny`` outputs (python-control's ``nmeas``).
    nu : int, keyword-only
        Number of controls u: the last ``nu`` inputs (python-control's ``ncon``).
    gamma : float, optional
        Design level; omitted: the gamma-iteration finds the optimum to ``rtol``.
    rtol : float, keyword-only
        Relative tolerance of the gamma-iteration, in ``[1e-9, 0.5]``.

    Returns
    -------
    HinfOutputFeedback
        The central controller (n states, the plant's dt) from y to u with positive
        feedback, gamma, the closed loop (states ``[x, x_hat]``) and its norm (``<= gamma``).
        The controller is strictly proper when the plant is continuous with D11 = 0; it has
        a feedthrough otherwise. A discrete plant is designed through its bilinear
        equivalent (module docstring): X and Y are then that continuous problem's.

    Raises
    ------
    InfeasibleGammaError
        ``gamma`` below the optimum (X or Y fails, ``rho(X Y) >= gamma^2``, or gamma is not
        above the part of D11 no controller can cancel); the message gives the optimum.
    DimensionError
        Wrong ``nu`` / ``ny``.
    DomainError
        D12 not of full column rank or D21 not of full row rank (discrete: at z = -1, i.e.
        ``D12 - C1 (A + I)^-1 B2`` and ``D21 - C2 (A + I)^-1 B1``, or at z = 1 when A's poles
        lie closer to -1, see the module docstring); a regularity condition
        fails (invariant zeros on the imaginary axis, or the unit circle); a discrete A
        with eigenvalues at both z = 1 and z = -1.
    NotStabilizableError, NotDetectableError
        (A, B2) not stabilizable, (C2, A) not detectable.
    RiccatiError
        Numerical failure.
    """
    func = "hinf_output_feedback"
    b = _partition(func, plant, nu, ny)
    g0, r = _check_gamma_options(gamma, rtol)
    via = None if b.dt is None else _bilinear_equivalent(func, b)
    _check_control_side(func, b, plant.states, via)
    _check_filter_side(func, b, via)
    cb = b if via is None else via.c  # the continuous problem solved
    nb = _normalize(cb)
    game = _OutputFeedbackGame(nb)
    n = b.A.shape[0]
    nw, nz = b.B1.shape[1], b.C1.shape[0]
    k_states = [f"{x}_hat" for x in plant.states]
    k_inputs, k_outputs = plant.outputs[nz:], plant.inputs[nw:]

    def controller(g: float, XY: tuple[np.ndarray, np.ndarray]) -> StateSpace | None:
        Ah, Bh, Ch, Dh = game.central(g, *XY)
        # y~ = Sy y, u = Su u~; designed for D22 = 0, i.e. fed y - D22 u:
        # u = M (Ck xk + Dk y) with M = (I + Dk D22)^-1
        Bk, Ck, Dk = Bh @ nb.Sy, nb.Su @ Ch, nb.Su @ Dh @ nb.Sy
        W = np.eye(Dk.shape[0]) + Dk @ cb.D22
        if np.linalg.cond(W) > 1e12:
            return None
        M = np.linalg.inv(W)
        Ak = Ah - Bk @ cb.D22 @ M @ Ck
        Bk, Ck, Dk = Bk @ (np.eye(Dk.shape[1]) - cb.D22 @ M @ Dk), M @ Ck, M @ Dk
        Kc = StateSpace(Ak, Bk, Ck, Dk, states=k_states, inputs=k_inputs, outputs=k_outputs)
        if via is None:
            return Kc
        # back to z: s = (z' - 1) / (z' + 1) is Tustin with T = 2 (z' = -z0 z); a
        # controller pole at s = 1 would map to z' = infinity
        lam = np.linalg.eigvals(Ak)
        if np.any(np.abs(lam - 1.0) <= 1e-10 * max(1.0, float(np.linalg.norm(Ak, 2)))):
            return None
        Kd = discretize(Kc, 2.0, "tustin")
        if via.z0 < 0:
            return Kd.replace(dt=b.dt)
        return Kd.replace(A=-Kd.A, B=-Kd.B, dt=b.dt)  # K(z) = K'(-z)

    def design(g: float, XY: tuple[np.ndarray, np.ndarray]) -> tuple[StateSpace, StateSpace] | None:
        K = controller(g, XY)
        if K is None:
            return None
        cl = _close_lower(b, K, plant, nw, nz)
        return None if cl is None else (K, cl)

    verified: dict[float, tuple[StateSpace, StateSpace]] = {}

    def verify(g: float, XY: tuple[np.ndarray, np.ndarray]) -> tuple[float, bool]:
        d = design(g, XY)
        if d is None:
            return float("inf"), False
        verified[g] = d  # _design returns the last level verified
        return _verify(d[1], g)

    g, lo, XY, norm = _design(game.feasible, verify, g0, r, "output feedback")
    K, cl = verified[g]
    return HinfOutputFeedback(
        controller=K,
        X=XY[0],
        Y=XY[1],
        gamma=float(g),
        gamma_lower=float(lo),
        closed_loop_norm=float(norm),
        poles=np.linalg.eigvals(cl.A) if n else np.zeros(0),
        closed_loop=cl,
    )


# --------------------------------------------------------------------------- mixed sensitivity
@dataclass(frozen=True)
class _Weight:
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    outputs: tuple[str, ...]


def _weight(name: str, W: object, size: int, G: StateSpace) -> _Weight | None:
    """A weight's matrices with ``size`` inputs (a number w becomes the static ``w I``)."""
    if W is None:
        return None
    if isinstance(W, StateSpace):
        if W.ninputs != size:
            raise DimensionError(
                f"{name} must have {size} inputs (one per signal it weighs), got {W.ninputs}."
            )
        if W.dt != G.dt:
            raise DomainError(
                f"{name} has dt = {W.dt} but the plant has dt = {G.dt}; weights and plant "
                "must be in the same time domain."
            )
        return _Weight(W.A, W.B, W.C, W.D, W.states, W.outputs)
    w = as_number(name, W, "None, a number (a static weight times I) or a StateSpace")
    return _Weight(
        np.zeros((0, 0)),
        np.zeros((0, size)),
        np.zeros((size, 0)),
        w * np.eye(size),
        (),
        tuple(str(k) for k in range(size)),
    )


def mixed_sensitivity_plant(
    G: StateSpace,
    *,
    W1: StateSpace | float | None = None,
    W2: StateSpace | float | None = None,
    W3: StateSpace | float | None = None,
) -> StateSpace:
    """The generalized plant of the mixed-sensitivity problem (python-control's ``augw``).

    With the reference (exogenous input) w, the control u, and ``e = w - G u``::

        z1 = W1 e          (weights the sensitivity S = (I + G K)^-1)
        z2 = W2 u          (weights K S)
        z3 = W3 G u        (weights the complementary sensitivity T = G K S)
        v  = e

    i.e. ``[z1; z2; z3; v] = [[W1, -W1 G], [0, W2], [0, W3 G], [I, -G]] [w; u]``. A weight
    left None is omitted (at least one is required); a number means that number times
    the identity. Closing ``u = K(s) v`` with :func:`hinf_output_feedback` (``ny`` = the
    outputs of G, ``nu`` = its inputs) gives the usual negative-feedback loop
    ``u = K (r - y)``, with ``||[W1 S; W2 K S; W3 T]||_inf < gamma``.

    For :func:`hinf_output_feedback` the weights must make ``D12`` of full column rank
    (W2 with a nonsingular D, typically; discrete: at z = -1), and no weight may have poles
    on the imaginary axis or the unit circle (an integrating W1 = 1/s violates the
    regularity conditions: use 1/(s + eps)). A proper W1 (D11 != 0) is fine. G and the
    weights may be discrete, all with the same dt.

    Returns
    -------
    StateSpace
        States ``[x_G, W1_*, W2_*, W3_*]``; inputs ``[<y>_ref ..., <u> ...]`` (w, then u);
        outputs ``[z1_*, z2_*, z3_*, e_<y> ...]``.
    """
    G = check_system("mixed_sensitivity_plant", G)
    ny, nu = G.noutputs, G.ninputs
    w1, w2, w3 = _weight("W1", W1, ny, G), _weight("W2", W2, nu, G), _weight("W3", W3, ny, G)
    if w1 is None and w2 is None and w3 is None:
        raise ParameterError("mixed_sensitivity_plant needs at least one of W1, W2, W3.")
    Ag, Bg, Cg, Dg = G.A, G.B, G.C, G.D
    # each weight is fed  [w; u] -> its input through (Cin x_G + Win [w; u])
    feeds: list[tuple[str, _Weight, np.ndarray, np.ndarray]] = []
    if w1 is not None:  # e = w - Cg x - Dg u
        feeds.append(("1", w1, -Cg, np.hstack([np.eye(ny), -Dg])))
    if w2 is not None:  # u
        feeds.append(
            ("2", w2, np.zeros((nu, G.nstates)), np.hstack([np.zeros((nu, ny)), np.eye(nu)]))
        )
    if w3 is not None:  # y = Cg x + Dg u
        feeds.append(("3", w3, Cg, np.hstack([np.zeros((ny, ny)), Dg])))
    nx = G.nstates + sum(W.A.shape[0] for _, W, _, _ in feeds)
    nz = sum(W.C.shape[0] for _, W, _, _ in feeds)
    A = np.zeros((nx, nx))
    B = np.zeros((nx, ny + nu))
    C = np.zeros((nz + ny, nx))
    D = np.zeros((nz + ny, ny + nu))
    n0 = G.nstates
    A[:n0, :n0] = Ag
    B[:n0, ny:] = Bg
    states = list(G.states)
    outputs: list[str] = []
    i, r = n0, 0
    for tag, W, Cin, Win in feeds:
        k, q = W.A.shape[0], W.C.shape[0]
        A[i : i + k, :n0] = W.B @ Cin
        A[i : i + k, i : i + k] = W.A
        B[i : i + k] = W.B @ Win
        C[r : r + q, :n0] = W.D @ Cin
        C[r : r + q, i : i + k] = W.C
        D[r : r + q] = W.D @ Win
        states += [f"W{tag}_{s}" for s in W.states]
        outputs += [f"z{tag}_{o}" for o in W.outputs]
        i, r = i + k, r + q
    C[nz:, :n0] = -Cg
    D[nz:] = np.hstack([np.eye(ny), -Dg])
    outputs += [f"e_{y}" for y in G.outputs]
    return StateSpace(
        A,
        B,
        C,
        D,
        G.dt,
        states=states,
        inputs=[f"{y}_ref" for y in G.outputs] + list(G.inputs),
        outputs=outputs,
    )


# --------------------------------------------------------------------------- loop shaping
@dataclass(frozen=True, eq=False)
class HinfLoopShaping:
    """A Glover-McFarlane H-infinity loop-shaping design; ``u = K(s) y``, positive feedback.

    Attributes
    ----------
    controller : StateSpace
        ``K = W1 Ks W2`` from the plant's outputs y to its inputs u, positive feedback
        (the closed loop is ``feedback(G, K, +1)``, as MATLAB's ``ncfsyn``).
    shaped_plant : StateSpace
        ``Gs = W2 G W1``.
    shaped_controller : StateSpace
        ``Ks``, designed for Gs (states ``<Gs state>_hat``).
    epsilon : float
        Achieved stability margin ``1 / ||[I; Ks] (I - Gs Ks)^-1 [I, Gs]||_inf``: the loop
        stays stable for every perturbation of Gs's normalized coprime factors of H-infinity
        size below epsilon. Always ``>= 1 / gamma``.
    epsilon_max : float
        The largest achievable margin, ``1 / gamma_min``.
    gamma, gamma_min : float
        Design level ``factor * gamma_min`` and its optimum ``sqrt(1 + rho(X Z))``.
    X, Z : (n, n) ndarray
        Stabilizing solutions of the control and filter Riccati equations of Gs's
        normalized coprime factorizations.
    closed_loop : StateSpace
        The four-block map ``[w1; w2] -> [v; u]``, ``v = (I - Gs Ks)^-1 (w1 + Gs w2)``.
    """

    controller: StateSpace
    shaped_plant: StateSpace
    shaped_controller: StateSpace
    epsilon: float
    epsilon_max: float
    gamma: float
    gamma_min: float
    X: np.ndarray
    Z: np.ndarray
    closed_loop: StateSpace

    def __post_init__(self) -> None:
        n = self.shaped_plant.nstates
        object.__setattr__(self, "X", result_array("X", self.X, (n, n)))
        object.__setattr__(self, "Z", result_array("Z", self.Z, (n, n)))


def _series(first: StateSpace, second: StateSpace) -> StateSpace:
    """``second(first(u))``: the states of first, then those of second."""
    n1, n2 = first.nstates, second.nstates
    A = np.block([[first.A, np.zeros((n1, n2))], [second.B @ first.C, second.A]])
    B = np.vstack([first.B, second.B @ first.D])
    C = np.hstack([second.D @ first.C, second.C])
    return StateSpace(
        A,
        B,
        C,
        second.D @ first.D,
        first.dt,
        states=list(first.states) + list(second.states),
        inputs=first.inputs,
        outputs=second.outputs,
    )


def _shaping_weight(
    name: str, W: object, size: int, names: tuple[str, ...]
) -> StateSpace | float | None:
    """A weight as a StateSpace (named after the signals it shapes) or a number (w I)."""
    if W is None:
        return None
    if isinstance(W, StateSpace):
        if W.ninputs != size or W.noutputs != size:
            raise DimensionError(
                f"{name} must be square with {size} inputs and outputs (one per signal it "
                f"shapes), got {W.noutputs} x {W.ninputs}."
            )
        if W.dt is not None:
            raise DomainError(
                f"{name} must be continuous (dt=None) like the plant; got dt = {W.dt}."
            )
        return W.replace(
            states=[f"{name}_{s}" for s in W.states], inputs=list(names), outputs=list(names)
        )
    w = as_number(name, W, "None, a number (a static weight times I) or a StateSpace")
    if w == 0.0:
        raise ParameterError(f"{name} = 0 removes the loop; give a nonzero weight.")
    return w


def _then(first: StateSpace, W: StateSpace | float | None) -> StateSpace:
    """``W(first(u))``."""
    if W is None:
        return first
    if isinstance(W, StateSpace):
        return _series(first, W)
    return first.replace(C=W * first.C, D=W * first.D)


def _before(W: StateSpace | float | None, second: StateSpace) -> StateSpace:
    """``second(W(u))``."""
    if W is None:
        return second
    if isinstance(W, StateSpace):
        return _series(W, second)
    return second.replace(B=second.B * W, D=second.D * W)


def hinf_loop_shaping(
    G: StateSpace,
    *,
    W1: StateSpace | float | None = None,
    W2: StateSpace | float | None = None,
    factor: float = 1.1,
) -> HinfLoopShaping:
    """Glover-McFarlane H-infinity loop shaping (normalized coprime factor robust
    stabilization) of a continuous plant.

    The loop is shaped by the weights, ``Gs = W2 G W1`` (W1 at the plant input, W2 at its
    output); Ks robustly stabilizes Gs against perturbations of its normalized left
    coprime factors, and the controller applied to G is ``K = W1 Ks W2``. Positive
    feedback: ``u = K y`` (MATLAB's ``ncfsyn``; for ``u = -K' y`` take ``K' = -K``).

    With Gs = (A, B, C, D), ``S = I + D^T D``, ``R = I + D D^T`` (McFarlane and Glover 1990;
    Zhou and Doyle, *Essentials of Robust Control*, 1998, section 16.1), X and Z are the
    stabilizing solutions of::

        (A - B S^-1 D^T C)^T X + X (A - B S^-1 D^T C) - X B S^-1 B^T X + C^T R^-1 C = 0
        (A - B S^-1 D^T C) Z + Z (A - B S^-1 D^T C)^T - Z C^T R^-1 C Z + B S^-1 B^T = 0

    (the LQR equation with Q = C^T C, R = S, N = C^T D, and its dual), the optimal level is
    ``gamma_min = sqrt(1 + rho(X Z)) = 1 / epsilon_max`` (no iteration) and, at
    ``gamma = factor * gamma_min``, with ``F = -S^-1 (D^T C + B^T X)`` and
    ``L = (1 - gamma^2) I + X Z``, the controller is::

        Ks = [[A + B F + gamma^2 L^-T Z C^T (C + D F), gamma^2 L^-T Z C^T],
              [B^T X,                                   -D^T            ]]

    which makes ``||[I; Ks] (I - Gs Ks)^-1 [I, Gs]||_inf < gamma``.

    Parameters
    ----------
    G : StateSpace
        Continuous plant from u to y.
    W1, W2 : StateSpace, float or None, keyword-only
        Pre- (input, nu x nu) and post- (output, ny x ny) compensators; a number means that
        number times I; None means I. Typically W1 holds integral action and a crossover
        gain, W2 a sensor roll-off.
    factor : float, keyword-only
        ``gamma / gamma_min``, in ``(1, 10]``; MATLAB's default 1.1. Values near 1 give a
        controller of large gain and fast poles (at 1 exactly, L is singular).

    Returns
    -------
    HinfLoopShaping
        K, Ks, Gs, the achieved margin epsilon (by :func:`rotorlab.linear.hinf_norm` on the
        actual four-block loop) and the optimum epsilon_max. A rule of thumb: epsilon > 0.25
        to 0.3 is a robust loop; epsilon << 0.1 says the shape is incompatible with robust
        stability (change W1, W2).

    Raises
    ------
    DomainError
        Discrete plant or weight.
    RiccatiError
        The loop at gamma could not be verified (numerically ill-conditioned shaped plant).
    NotStabilizableError, NotDetectableError
        Gs has an unstable mode that u does not move / y does not see.
    ParameterError
        factor outside ``(1, 10]``.
    DimensionError
        A weight of the wrong size.
    """
    func = "hinf_loop_shaping"
    G = check_system(func, G)
    if G.dt is not None:
        raise DomainError(
            f"{func} is for continuous plants (dt=None); this one has dt = {G.dt} s. Shape "
            "and design the continuous plant, then discretize the controller."
        )
    f = as_number("factor", factor, "gamma / gamma_min, a number in (1, 10]")
    if not 1.0 < f <= 10.0:
        raise ParameterError(
            f"factor must lie in (1, 10] (gamma / gamma_min; 1.1 is MATLAB's default), got {f:g}."
        )
    w1 = _shaping_weight("W1", W1, G.ninputs, G.inputs)
    w2 = _shaping_weight("W2", W2, G.noutputs, G.outputs)
    Gs = _then(_before(w1, G), w2)
    A, B, C, D = Gs.A, Gs.B, Gs.C, Gs.D
    n, nu, ny = Gs.nstates, Gs.ninputs, Gs.noutputs
    modes = unstable_uncontrollable_modes(A, B, None)
    if modes.size:
        raise NotStabilizableError(
            f"the shaped plant W2 G W1 is not stabilizable: its eigenvalue(s) "
            f"{format_modes(modes)} are {stability_region(None)} and u does not move them "
            "(an integrator in W1 that cancels a plant zero at s = 0, or a plant mode no "
            "actuator reaches)."
        )
    modes = unstable_uncontrollable_modes(A.T, C.T, None)
    if modes.size:
        raise NotDetectableError(
            f"the shaped plant W2 G W1 is not detectable: its eigenvalue(s) "
            f"{format_modes(modes)} are {stability_region(None)} and y does not see them."
        )
    S = np.eye(nu) + D.T @ D
    R = np.eye(ny) + D @ D.T
    X = riccati(A, B, C.T @ C, S, C.T @ D, None, "normalized coprime factor (control)")[0]
    Z = riccati(A.T, C.T, B @ B.T, R, B @ D.T, None, "normalized coprime factor (filter)")[0]
    rho = float(np.max(np.abs(np.linalg.eigvals(X @ Z))))
    gmin = float(np.sqrt(1.0 + rho))
    g = f * gmin
    F = -np.linalg.solve(S, D.T @ C + B.T @ X)
    L = (1.0 - g * g) * np.eye(n) + X @ Z
    LtZCt = np.linalg.solve(L.T, Z @ C.T)
    Ks = StateSpace(
        A + B @ F + g * g * LtZCt @ (C + D @ F),
        g * g * LtZCt,
        B.T @ X,
        -D.T,
        states=[f"{x}_hat" for x in Gs.states],
        inputs=Gs.outputs,
        outputs=Gs.inputs,
    )
    # the four-block loop: v = w1 + Gs (u + w2) measured, z = [v; u]
    w_names = [f"w_{y}" for y in Gs.outputs] + [f"w_{u}" for u in Gs.inputs]
    Pgen = StateSpace(
        A,
        np.hstack([np.zeros((n, ny)), B, B]),
        np.vstack([C, np.zeros((nu, n)), C]),
        np.block(
            [
                [np.eye(ny), D, D],
                [np.zeros((nu, ny)), np.zeros((nu, nu)), np.eye(nu)],
                [np.eye(ny), D, D],
            ]
        ),
        states=Gs.states,
        inputs=w_names + list(Gs.inputs),
        outputs=[f"v_{y}" for y in Gs.outputs] + [f"z_{u}" for u in Gs.inputs] + list(Gs.outputs),
    )
    b = _partition(func, Pgen, nu, ny)
    cl = _close_lower(b, Ks, Pgen, ny + nu, ny + nu)
    # well posed: I - Dk D22 = I + D^T D
    norm, ok = (float("inf"), False) if cl is None else _verify(cl, g)
    if cl is None or not ok:
        raise RiccatiError(
            f"{func}: the loop of the shaped plant with the controller at gamma = {g:.6g} "
            f"(factor {f:g}) is not stable with norm < gamma (norm {norm:.6g}); the shaped "
            "plant is numerically ill-conditioned: take a larger factor or rescale the weights."
        )
    K = _then(_before(w2, Ks), w1)
    return HinfLoopShaping(
        controller=K,
        shaped_plant=Gs,
        shaped_controller=Ks,
        epsilon=1.0 / norm,
        epsilon_max=1.0 / gmin,
        gamma=g,
        gamma_min=gmin,
        X=X,
        Z=Z,
        closed_loop=cl,
    )
