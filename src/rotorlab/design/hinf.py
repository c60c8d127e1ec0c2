"""Linear H-infinity synthesis: state feedback and output feedback (DGKF central controller).

The generalized plant (continuous time) is partitioned as python-control's ``hinfsyn``
and MATLAB's ``hinfsyn`` do: the **last** ``nu`` inputs are the controls u, the others the
exogenous inputs w; the **last** ``ny`` outputs are the measurements y, the others the
performance outputs z::

    x' = A  x + B1  w + B2  u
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

Riccati equations (``R1 = D12^T D12``, ``R2 = D21 D21^T``)
----------------------------------------------------------
Control (state-feedback game):
``A^T X + X A + C1^T C1 - (X B2 + C1^T D12) R1^-1 (B2^T X + D12^T C1)
+ gamma^-2 X B1 B1^T X = 0``, stabilizing (``A + gamma^-2 B1 B1^T X - B2 K`` stable with
``K = R1^-1 (B2^T X + D12^T C1)``) and ``X >= 0``. Filter: the dual equation for Y with
(A^T, C2^T, B1^T, D21^T). It is solved as one LQ-game Riccati equation with the
indefinite input weight ``diag(-gamma^2 I, R1)`` by the extended-pencil solver of
:mod:`rotorlab.design.lqr`.

gamma is feasible for state feedback iff X exists (as above); for output feedback iff X
and Y exist and ``rho(X Y) < gamma^2`` (Doyle, Glover, Khargonekar and Francis 1989). The
central controller, after scaling u and y so that ``R1 = I`` and ``R2 = I``, is
(Zhou, Doyle and Glover, *Robust and Optimal Control*, 1996, sections 16.4 and 17.1)::

    F = -(B2^T X + D12^T C1),   L = -(Y C2^T + B1 D21^T),   Z = (I - gamma^-2 Y X)^-1
    xk' = (A + gamma^-2 B1 B1^T X + B2 F + Z L (C2 + gamma^-2 D21 B1^T X)) xk - Z L y
    u   = F xk

Supported generalizations: D12 of full column rank with any ``D12^T D12`` (scaled) and
``D12^T C1 != 0`` (cross term); D21 of full row rank with any ``D21 D21^T`` and
``B1 D21^T != 0``; any D22 (the controller is designed for D22 = 0 and then fed
``y - D22 u``; it is strictly proper, so the loop is always well posed). Not supported:
``D11 != 0`` (refused with DimensionError; absorb it by loop shifting or take a weight
that rolls off), and discrete-time plants in output feedback (refused with DomainError;
design on the continuous plant and discretize the controller). State feedback also
accepts discrete plants (``x[k+1] = A x + B1 w + B2 u``): see :func:`hinf_state_feedback`.

Assumptions checked before solving (each raises its own error saying the fix):
(A, B2) stabilizable and (C2, A) detectable (NotStabilizableError / NotDetectableError);
D12 full column rank, D21 full row rank, and the regularity conditions
``rank [[A - jwI, B2], [C1, D12]] = n + nu`` and ``rank [[A - jwI, B1], [C2, D21]] = n + ny``
for every real w (DomainError naming the offending invariant zeros on the axis).

gamma-iteration
---------------
Without ``gamma``, the smallest feasible gamma is bracketed by doubling / halving from 1
and then bisected geometrically until ``gamma_upper / gamma_lower <= 1 + rtol``; the design
is made at ``gamma_upper`` (a feasible level), so the returned ``gamma`` is within ``rtol``
(relative) above the optimum. Each design then closes the loop, checks it is stable and
computes its norm with :func:`rotorlab.linear.hinf_norm`; that norm is always
``<= gamma``. Very close to the optimum the central controller is ill-conditioned
(``I - gamma^-2 Y X`` nearly singular) and round-off can push the computed closed-loop norm
a few 1e-8 above gamma; gamma is then raised in steps of ``(1 + rtol)`` until the check
holds (one step in the random tests), so the returned gamma is within a few ``rtol`` of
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
from rotorlab.linear.norms import hinf_norm
from rotorlab.linear.statespace import StateSpace

__all__ = [
    "HinfOutputFeedback",
    "HinfStateFeedback",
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
        (for the plant scaled so that D12^T D12 = I, D21 D21^T = I).
    gamma : float
        Level at which the design was made: ``||T_zw||_inf < gamma``.
    gamma_lower : float
        Largest level found infeasible (0.0 if none, or ``gamma`` was fixed).
    closed_loop_norm : float
        ``||T_zw||_inf`` of the actual closed loop, by :func:`rotorlab.linear.hinf_norm`.
    poles : (2 n,) complex ndarray
        Closed-loop eigenvalues (rad/s).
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


def _partition(
    func: str, plant: object, nu: object, ny: object | None, *, discrete_ok: bool = False
) -> _Blocks:
    plant = check_system(func, plant)
    if plant.dt is not None and not discrete_ok:
        raise DomainError(
            f"{func} is for continuous-time plants (dt=None); this one has dt = {plant.dt} s. "
            "Design on the continuous plant and discretize the controller, or map the plant "
            "by a bilinear (Tustin) transform."
        )
    nu_ = _count("nu", nu, plant.ninputs, "control inputs (the last inputs)")
    p = plant.noutputs
    ny_ = 0 if ny is None else _count("ny", ny, p, "measured outputs (the last outputs)")
    if ny is None and p == 0:
        raise DimensionError(f"{func} needs at least one performance output z.")
    nw, nz = plant.ninputs - nu_, p - ny_
    A, B, C, D = plant.A, plant.B, plant.C, plant.D
    return _Blocks(
        A=A,
        B1=B[:, :nw],
        B2=B[:, nw:],
        C1=C[:nz],
        C2=C[nz:],
        D11=D[:nz, :nw],
        D12=D[:nz, nw:],
        D21=D[nz:, :nw],
        D22=D[nz:, nw:],
        dt=plant.dt,
    )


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
    from ``Dperp^T C``.
    """
    Dp = np.linalg.pinv(D)
    Ar = A - B @ Dp @ C
    Cr = _orthonormal_complement(D).T @ C
    if Cr.shape[0] == 0:
        zeros = np.linalg.eigvals(Ar)
    else:
        zeros = np.asarray(observability(StateSpace(Ar, np.zeros((A.shape[0], 0)), Cr)).modes)
    if dt is not None:
        return zeros[np.abs(np.abs(zeros) - 1.0) <= _AXIS_RTOL]
    thr = _AXIS_RTOL * max(1.0, float(np.linalg.norm(A, 2)))
    return zeros[np.abs(zeros.real) <= thr]


def _check_control_side(func: str, b: _Blocks, states: tuple[str, ...]) -> None:
    if np.any(b.D11):
        raise DimensionError(
            f"{func} supports D11 = 0 only (the w -> z feedthrough); this plant has "
            f"max |D11| = {float(np.max(np.abs(b.D11))):.3g}. Use weights that roll off at high "
            "frequency (strictly proper W1), or remove the direct term by loop shifting."
        )
    _full_column_rank(
        "D12",
        b.D12,
        "column",
        "every control input must be penalized in z directly (add a weight on u, e.g. a "
        "row block rho * I in z), else the optimal gains are infinite (a singular problem).",
    )
    modes = unstable_uncontrollable_modes(b.A, b.B2, b.dt)
    if modes.size:
        raise NotStabilizableError(
            f"(A, B2) is not stabilizable: the eigenvalue(s) {format_modes(modes)} of A are "
            f"{stability_region(b.dt)} and no control input moves them, so no controller "
            "stabilizes the plant. Add an actuator that reaches them (a column of B2)."
        )
    zeros = _axis_zeros(b.A, b.B2, b.C1, b.D12, b.dt)
    if zeros.size:
        where, axis = ("s", "imaginary axis") if b.dt is None else ("z", "unit circle")
        raise DomainError(
            f"the regularity condition rank [[A - jwI, B2], [C1, D12]] = n + nu fails at "
            f"{where} = {format_modes(zeros)}: the path u -> z has invariant zeros on the "
            f"{axis} (e.g. an integrator in the plant not seen by z, or a weight with a zero "
            "at s = 0), so the control Riccati equation has no stabilizing solution for any "
            "gamma. Move the zero off the axis (shift a weight's pole/zero to -epsilon) or "
            f"penalize the states involved ({list(states)}) in z."
        )


def _check_filter_side(func: str, b: _Blocks) -> None:
    _full_column_rank(
        "D21^T",
        b.D21.T,
        "column (D21 full row)",
        "every measurement must be corrupted by some exogenous input (add a sensor-noise "
        "input eps * I to y in w), else the filter gains are infinite (a singular problem).",
    )
    modes = unstable_uncontrollable_modes(b.A.T, b.C2.T, None)
    if modes.size:
        raise NotDetectableError(
            f"(C2, A) is not detectable: the eigenvalue(s) {format_modes(modes)} of A are "
            f"{stability_region(None)} and no measurement sees them, so no controller "
            "stabilizes the plant. Measure a signal that depends on them (a row of C2)."
        )
    zeros = _axis_zeros(b.A.T, b.C2.T, b.B1.T, b.D21.T)
    if zeros.size:
        raise DomainError(
            f"the regularity condition rank [[A - jwI, B1], [C2, D21]] = n + ny fails at "
            f"s = {format_modes(zeros)}: the path w -> y has invariant zeros on the imaginary "
            "axis, so the filter Riccati equation has no stabilizing solution for any gamma. "
            "Let the disturbances w reach the modes involved (a column of B1) or move the "
            "zero off the axis."
        )


# --------------------------------------------------------------------------- Riccati
def _inv_sqrt(R: np.ndarray) -> np.ndarray:
    lam, V = np.linalg.eigh(0.5 * (R + R.T))
    return (V / np.sqrt(lam)) @ V.T


def _game_riccati(
    A: np.ndarray,
    B1: np.ndarray,
    B2: np.ndarray,
    C1: np.ndarray,
    D12: np.ndarray,
    gamma: float,
    dt: float | None = None,
) -> np.ndarray | str:
    """X of the control Riccati equation for ``D12^T D12 = I`` at gamma, or why not."""
    n, nw = B1.shape
    nu = B2.shape[1]
    B = np.hstack([B1, B2])
    R = np.zeros((nw + nu, nw + nu))
    R[:nw, :nw] = -(gamma**2) * np.eye(nw)
    R[nw:, nw:] = np.eye(nu)
    S = np.hstack([np.zeros((n, nw)), C1.T @ D12])
    Q = C1.T @ C1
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
    """The plant with u and y scaled so that D12^T D12 = I and D21 D21^T = I."""

    b: _Blocks
    Su: np.ndarray  # u = Su u_scaled  (R1^-1/2)
    Sy: np.ndarray  # y_scaled = Sy y  (R2^-1/2)


def _scale(b: _Blocks, output_feedback: bool) -> _Scaled:
    Su = _inv_sqrt(b.D12.T @ b.D12)
    if output_feedback:
        Sy = _inv_sqrt(b.D21 @ b.D21.T)
    else:
        Sy = np.zeros((0, 0))
    sb = _Blocks(
        A=b.A,
        B1=b.B1,
        B2=b.B2 @ Su,
        C1=b.C1,
        C2=Sy @ b.C2 if output_feedback else b.C2,
        D11=b.D11,
        D12=b.D12 @ Su,
        D21=Sy @ b.D21 if output_feedback else b.D21,
        D22=np.zeros_like(b.D22),
        dt=b.dt,
    )
    return _Scaled(sb, Su, Sy)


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
    g = hi
    for _ in range(20):
        norm, ok = verify(g, d_hi)
        if ok:
            return g, lo, d_hi, norm
        for _ in range(1000):  # at most a factor (1 + rtol)^1000 more
            g *= 1.0 + rtol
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
    b = _partition("hinf_state_feedback", plant, nu, None, discrete_ok=True)
    g0, r = _check_gamma_options(gamma, rtol)
    _check_control_side("hinf_state_feedback", b, plant.states)
    s = _scale(b, output_feedback=False)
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


def hinf_output_feedback(
    plant: StateSpace, *, ny: int, nu: int, gamma: float | None = None, rtol: float = 1e-4
) -> HinfOutputFeedback:
    """H-infinity output feedback: the DGKF central controller ``u = K(s) y``.

    Parameters
    ----------
    plant : StateSpace
        Continuous generalized plant with inputs ``[w, u]`` and outputs ``[z, y]``
        (partitioning and equations in the module docstring).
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
        The central controller (n states, strictly proper) from y to u with positive
        feedback, gamma, the closed loop (states ``[x, x_hat]``) and its norm (``<= gamma``).

    Raises
    ------
    InfeasibleGammaError
        ``gamma`` below the optimum (X or Y fails, or ``rho(X Y) >= gamma^2``); the message
        gives the optimum.
    DimensionError
        Wrong ``nu`` / ``ny``, or D11 != 0.
    DomainError
        Discrete plant; D12 not of full column rank or D21 not of full row rank; a
        regularity condition fails (invariant zeros on the imaginary axis).
    NotStabilizableError, NotDetectableError
        (A, B2) not stabilizable, (C2, A) not detectable.
    RiccatiError
        Numerical failure.
    """
    b = _partition("hinf_output_feedback", plant, nu, ny)
    g0, r = _check_gamma_options(gamma, rtol)
    _check_control_side("hinf_output_feedback", b, plant.states)
    _check_filter_side("hinf_output_feedback", b)
    s = _scale(b, output_feedback=True)
    sb = s.b
    n = b.A.shape[0]
    nw, nz = b.B1.shape[1], b.C1.shape[0]

    def feasible(g: float) -> tuple[np.ndarray, np.ndarray] | str:
        X = _game_riccati(sb.A, sb.B1, sb.B2, sb.C1, sb.D12, g)
        if isinstance(X, str):
            return f"control Riccati equation: {X}"
        Y = _game_riccati(sb.A.T, sb.C1.T, sb.C2.T, sb.B1.T, sb.D21.T, g)
        if isinstance(Y, str):
            return f"filter Riccati equation: {Y}"
        rho = float(np.max(np.abs(np.linalg.eigvals(X @ Y))))
        if not rho < g * g * (1.0 - 1e-12):
            return (
                f"coupling condition fails: spectral radius of X Y = {rho:.6g} >= "
                f"gamma^2 = {g * g:.6g}"
            )
        return X, Y

    def controller(g: float, XY: tuple[np.ndarray, np.ndarray]) -> StateSpace:
        X, Y = XY
        F = -(sb.B2.T @ X + sb.D12.T @ sb.C1)
        L = -(Y @ sb.C2.T + sb.B1 @ sb.D21.T)
        ZL = np.linalg.solve(np.eye(n) - (Y @ X) / g**2, L)
        Ah = (
            sb.A
            + (sb.B1 @ sb.B1.T @ X) / g**2
            + sb.B2 @ F
            + ZL @ (sb.C2 + (sb.D21 @ sb.B1.T @ X) / g**2)
        )
        Bk = -ZL @ s.Sy  # y_s = Sy y
        Ck = s.Su @ F  # u = Su u_s
        Ak = Ah - Bk @ b.D22 @ Ck  # fed y - D22 u (the D22 = 0 design)
        return StateSpace(
            Ak,
            Bk,
            Ck,
            np.zeros((Ck.shape[0], Bk.shape[1])),
            states=[f"{x}_hat" for x in plant.states],
            inputs=plant.outputs[nz:],
            outputs=plant.inputs[nw:],
        )

    def closed(K: StateSpace) -> StateSpace:
        # u = Ck xk (Dk = 0), y = C2 x + D21 w + D22 u
        Ck, Bk = K.C, K.B
        A = np.block([[b.A, b.B2 @ Ck], [Bk @ b.C2, K.A + Bk @ b.D22 @ Ck]])
        B = np.vstack([b.B1, Bk @ b.D21])
        C = np.hstack([b.C1, b.D12 @ Ck])
        return StateSpace(
            A,
            B,
            C,
            np.zeros((nz, nw)),
            states=list(plant.states) + list(K.states),
            inputs=plant.inputs[:nw],
            outputs=plant.outputs[:nz],
        )

    def verify(g: float, XY: tuple[np.ndarray, np.ndarray]) -> tuple[float, bool]:
        return _verify(closed(controller(g, XY)), g)

    g, lo, XY, norm = _design(feasible, verify, g0, r, "output feedback")
    K = controller(g, XY)
    cl = closed(K)
    return HinfOutputFeedback(
        controller=K,
        X=XY[0],
        Y=XY[1],
        gamma=float(g),
        gamma_lower=float(lo),
        closed_loop_norm=float(norm),
        poles=np.linalg.eigvals(cl.A),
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

    For :func:`hinf_output_feedback` the weights must make ``D11 = 0`` (W1 strictly
    proper) and ``D12`` of full column rank (W2 with a nonsingular D, typically), and no
    weight may have poles on the imaginary axis (an integrating W1 = 1/s violates the
    regularity conditions: use 1/(s + eps)).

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
