"""Pole placement: state-feedback gains, observer gains and pole patterns.

Sign conventions (see ``docs/conventions.md``):

- state feedback ``u = u_eq - K (x - x_eq)``: :func:`place` and :func:`acker` return
  ``K`` (m x n) with ``eig(A - B K)`` equal to the requested poles;
- observer ``x̂⁺ = A x̂ + B u + L (y - C x̂ - D u)`` (or its continuous twin):
  :func:`observer_gain` returns ``L`` (n x p) with ``eig(A - L C)`` equal to the
  requested poles, by duality (``L = place(A^T, C^T)^T``).

Continuous poles are in rad/s (s-plane), discrete ones in the z-plane; the routines do
not care which, the pole-pattern helpers do (see :func:`faster_poles`).

Validation, in this order, each failure raising :class:`PolePlacementError` (or
:class:`InvalidOptionError` for an unknown method) with the reason and the remedy:

1. the poles are finite, there are exactly ``n`` of them, and every complex pole has
   its conjugate partner (matched to a relative tolerance of ``1e-9``; the partner is
   then snapped to the exact conjugate so the gain comes out real);
2. no pole is requested more than ``rank(B)`` times (``place`` builds a
   diagonalizable closed loop, whose eigenvalues repeat at most ``rank(B)`` times;
   ``acker`` has no such limit);
3. (A, B) is controllable (PBH test of :func:`rotorlab.linear.controllability`);
   for observers (C, A) is observable;
4. after the gain is computed, the achieved eigenvalues are matched one to one with
   the requested ones and must agree to ``tol_k * max(1, ||A||_2, ||B K||_2)`` where
   ``tol_1 = 1e-6`` for a simple pole and ``tol_k = 1e-6 ** (1 / k)`` for a pole
   requested ``k`` times (a k-fold eigenvalue is only computable to about the k-th
   root of the perturbation). Larger errors mean the placement is too ill-conditioned
   to trust.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike

from rotorlab._arrays import check_dt
from rotorlab.errors import (
    DimensionError,
    InvalidOptionError,
    NonFiniteError,
    ParameterError,
    PolePlacementError,
)
from rotorlab.linear.analysis import controllability, observability
from rotorlab.linear.statespace import StateSpace

__all__ = [
    "PlacementMethod",
    "acker",
    "faster_poles",
    "observer_gain",
    "place",
    "poles_on_arc",
]

PlacementMethod = Literal["YT", "KNV0"]
_METHODS: tuple[str, ...] = ("YT", "KNV0")

_CONJ_RTOL = 1e-9
_VERIFY_TOL = 1e-6


# ---------------------------------------------------------------------------- gains
def place(sys: StateSpace, poles: ArrayLike, *, method: PlacementMethod = "YT") -> np.ndarray:
    """State-feedback gain K with ``eig(A - B K) = poles`` (law ``u = -K x``).

    Parameters
    ----------
    sys : StateSpace
        Continuous or discrete system; only A and B are used.
    poles : (n,) array_like of complex
        Desired closed-loop eigenvalues (s-plane in rad/s, or z-plane). Complex poles
        must come in conjugate pairs; a pole may repeat at most ``rank(B)`` times.
    method : {"YT", "KNV0"}
        Robust eigenstructure assignment of :func:`scipy.signal.place_poles`: Tits-Yang
        (default, also python-control's ``place``) or Kautsky-Nichols-Van Dooren method
        0 (real poles only). For a single input the gain is unique and both agree.
        The robustness iteration may stop before its own tolerance is met; that is not
        an error (the poles are still placed) and its warning is not passed on: the
        achieved poles are verified instead.

    Returns
    -------
    K : (m, n) ndarray
        Gain for ``u = u_eq - K (x - x_eq)``.

    Raises
    ------
    PolePlacementError
        Wrong pole count, an unpaired complex pole, a pole repeated more than
        ``rank(B)`` times, an uncontrollable (A, B), or achieved poles that miss the
        request (see the module docstring for the tolerance).
    InvalidOptionError
        Unknown method, or KNV0 with complex poles.
    """
    return _place_pair(sys.A, sys.B, poles, method, _FEEDBACK, sys)


def observer_gain(
    sys: StateSpace, poles: ArrayLike, *, method: PlacementMethod = "YT"
) -> np.ndarray:
    """Observer gain L with ``eig(A - L C) = poles``.

    The observer is ``x̂⁺ = A x̂ + B u + L (y - C x̂ - D u)`` (discrete) or
    ``x̂' = A x̂ + B u + L (y - C x̂ - D u)`` (continuous), so the estimation error
    obeys ``e⁺ = (A - L C) e``. Computed by duality: ``L = place(A^T, C^T, poles)^T``.

    Parameters
    ----------
    sys : StateSpace
        Only A and C are used.
    poles : (n,) array_like of complex
        Desired error-dynamics eigenvalues (same rules as :func:`place`, with
        ``rank(C)`` in place of ``rank(B)``).
    method : {"YT", "KNV0"}
        As in :func:`place`.

    Returns
    -------
    L : (n, p) ndarray

    Raises
    ------
    PolePlacementError
        As :func:`place`, with observability of (C, A) instead of controllability.
    InvalidOptionError
        Unknown method, or KNV0 with complex poles.
    """
    return _place_pair(sys.A.T, sys.C.T, poles, method, _OBSERVER, sys).T


def acker(sys: StateSpace, poles: ArrayLike) -> np.ndarray:
    """Single-input state-feedback gain by Ackermann's formula.

    ``K = [0 ... 0 1] ctrb(A, B)^-1 phi(A)`` with ``phi`` the monic polynomial whose
    roots are ``poles``, so ``eig(A - B K) = poles`` for the law ``u = -K x``. Unlike
    :func:`place`, repeated poles are allowed (the closed loop gets a Jordan block).
    Ackermann's formula is numerically poor for more than a handful of states (it
    inverts the controllability matrix); prefer :func:`place` there.

    Parameters
    ----------
    sys : StateSpace
        A system with exactly one input.
    poles : (n,) array_like of complex
        Desired closed-loop eigenvalues, complex ones in conjugate pairs.

    Returns
    -------
    K : (1, n) ndarray

    Raises
    ------
    PolePlacementError
        More than one input, wrong pole count, an unpaired complex pole, an
        uncontrollable (A, B), or achieved poles that miss the request.
    """
    A, B = sys.A, sys.B
    n, m = B.shape
    if m != 1:
        raise PolePlacementError(
            f"acker() is for a single input, but the system has {m} inputs "
            f"{list(sys.inputs)}; use place() for several inputs."
        )
    p = _validated_poles(poles, n, _FEEDBACK)
    _check_pair_controllable(sys, _FEEDBACK)
    if n == 0:
        return np.zeros((1, 0))
    coeffs = np.real(np.poly(p))
    phi = np.zeros_like(A)
    for c in coeffs:  # Horner: phi(A) = (((A + c1 I) A + c2 I) A + ...)
        phi = phi @ A + c * np.eye(n)
    ctrb_mat = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(n)])
    last_row = np.linalg.solve(ctrb_mat.T, np.eye(n)[:, -1])
    K = (last_row @ phi).reshape(1, n)
    _verify(A, B, K, p, _FEEDBACK)
    return K


# ---------------------------------------------------------------------------- patterns
def poles_on_arc(n: int, radius: float, half_angle: float) -> np.ndarray:
    """``n`` poles evenly spread on a circular arc in the left half-plane.

    Reference 001 (section 5.2) places observer eigenvalues "evenly distributed along
    a circle in the left half plane with radius sigma", and later "evenly inside a
    sector with angle theta". This helper does both: the sector of half-angle
    ``half_angle`` (theta) about the negative real axis is cut into ``n`` equal slices
    and one pole sits on the circle of radius ``radius`` (sigma) at the middle of
    each slice::

        p_k = radius * exp(1j * (pi + half_angle * (2 k + 1 - n) / n)),  k = 0..n-1

    so the poles are conjugate symmetric, strictly inside the sector, and for odd
    ``n`` one of them is the real pole ``-radius``. ``half_angle = pi / 2`` (the whole
    left half-plane) gives the Butterworth pattern; ``half_angle = 0`` puts all ``n``
    poles at ``-radius`` (which :func:`place` accepts only up to ``rank(B)`` times).
    Every pole has real part at most ``-radius * cos(half_angle)``, i.e. decays at
    least that fast (001: "real parts smaller than -sigma" bound the convergence rate).

    Parameters
    ----------
    n : int
        Number of poles, >= 1.
    radius : float
        Circle radius sigma in rad/s, > 0.
    half_angle : float
        Sector half-angle theta in radians, 0 <= theta <= pi/2 (001's "theta = 45°"
        is ``np.deg2rad(45)``).

    Returns
    -------
    (n,) complex ndarray
        Sorted by ``np.sort_complex`` (real part, then imaginary part, ascending), so
        each conjugate pair is adjacent, negative imaginary part first.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ParameterError(f"n must be a positive integer number of poles, got {n!r}.")
    r = _positive_finite("radius", radius)
    theta = float(half_angle)
    if not np.isfinite(theta) or theta < 0.0 or theta > np.pi / 2:
        raise ParameterError(
            f"half_angle must be in [0, pi/2] radians (a sector of the left half-plane), "
            f"got {half_angle!r}; convert degrees with np.deg2rad."
        )
    k = np.arange(n)
    phi = theta * (2 * k + 1 - n) / n  # angle from the negative real axis
    # Build pairs from the same cos/sin so conjugates are exact.
    out = -r * np.cos(phi) + 1j * r * np.sin(phi)
    out[(2 * k + 1) == n] = -r  # the middle pole of an odd count is exactly real
    return np.sort_complex(out)


def faster_poles(poles: ArrayLike, factor: float, *, dt: float | None = None) -> np.ndarray:
    """Poles ``factor`` times faster than ``poles`` ("n times faster", reference 001).

    Continuous (``dt is None``): ``s -> factor * s``, every time constant and natural
    frequency scaled by ``factor`` (damping unchanged).

    Discrete (``dt > 0``): the same map taken through ``s = ln(z) / dt``, i.e.
    ``z -> exp(factor * dt * ln(z) / dt) = z ** factor`` with the principal logarithm;
    the result does not depend on the value of ``dt``, which only says the poles are
    z-plane poles. Special cases: ``z = 0`` (deadbeat) stays 0; a negative real pole
    ``z = -r`` (an oscillation at the Nyquist frequency, which cannot be made faster)
    maps to ``-(r ** factor)``, its decay rate multiplied by ``factor``. A complex pole
    whose angle times ``factor`` exceeds pi would alias past the Nyquist frequency
    and is an error.

    Parameters
    ----------
    poles : array_like of complex
        Poles to speed up (conjugate pairs stay conjugate pairs).
    factor : float
        Speed-up factor, > 0 (values below 1 slow the poles down).
    dt : float or None
        None for s-plane poles, else the sample time in seconds of z-plane poles.

    Returns
    -------
    complex ndarray
        Same length as ``poles``, sorted by ``np.sort_complex``.
    """
    f = _positive_finite("factor", factor)
    dtv = check_dt(dt)
    p = np.atleast_1d(np.asarray(poles, dtype=complex))
    if p.ndim != 1:
        raise DimensionError(f"poles must be a 1-D sequence, got shape {p.shape}.")
    if not np.all(np.isfinite(p)):
        raise NonFiniteError("poles must be finite numbers.")
    if dtv is None:
        return np.sort_complex(f * p)
    # Imaginary parts at round-off level (relative 1e-9, as in place()) count as real.
    is_real = np.abs(p.imag) <= _CONJ_RTOL * np.maximum(1.0, np.abs(p))
    p = np.where(is_real, p.real + 0j, p)
    mag = np.abs(p)
    ang = np.angle(p)
    aliased = ~is_real & (np.abs(ang) * f > np.pi)
    if np.any(aliased):
        bad = p[aliased][0]
        raise ParameterError(
            f"pole {bad:.6g} (angle {np.angle(bad):.4g} rad) made {f:g} times faster would "
            f"pass the Nyquist frequency pi/dt = {np.pi / dtv:.6g} rad/s and alias; use a "
            f"factor below {np.pi / abs(np.angle(bad)):.6g}, or redesign at a shorter sample time."
        )
    new_mag = mag**f  # 0 ** f = 0 for f > 0: deadbeat stays deadbeat
    out = np.where(is_real, np.sign(p.real) * new_mag, new_mag * np.exp(1j * f * ang))
    # Conjugates get identical magnitudes and opposite angles: the pairs stay exact.
    out = np.where(is_real, out.real + 0j, out)
    return np.sort_complex(out)


# ---------------------------------------------------------------------------- internals
@dataclass(frozen=True)
class _Kind:
    """Words for messages: feedback (A, B) or observer (A^T, C^T)."""

    gain: str
    pair: str
    matrix: str
    product: str
    loop: str
    prop: str
    fix: str
    alternative: str


_FEEDBACK = _Kind(
    "K",
    "(A, B)",
    "B",
    "B K",
    "closed loop",
    "controllable",
    "remove the uncontrollable part (Kalman decomposition) and place the rest, or use "
    "lqr(), which only needs (A, B) stabilizable",
    "lqr()",
)
_OBSERVER = _Kind(
    "L",
    "(C, A)",
    "C",
    "L C",
    "error dynamics",
    "observable",
    "measure more outputs, remove the unobservable part, or use kalman(), which only "
    "needs (C, A) detectable",
    "kalman()",
)


def _positive_finite(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a positive number, got {value!r}.") from None
    if not np.isfinite(v) or v <= 0.0:
        raise ParameterError(f"{name} must be a positive finite number, got {value!r}.")
    return v


def _validated_poles(poles: ArrayLike, n: int, kind: _Kind) -> np.ndarray:
    """Finite, n of them, conjugate-paired (partners snapped to exact conjugates)."""
    p = np.atleast_1d(np.array(poles, dtype=complex))
    if p.ndim != 1:
        raise DimensionError(f"poles must be a 1-D sequence, got shape {p.shape}.")
    if not np.all(np.isfinite(p)):
        raise NonFiniteError(f"poles must be finite, got {p.tolist()}.")
    if p.size != n:
        raise PolePlacementError(
            f"{n} poles are needed (one per state), got {p.size}; give exactly {n} "
            f"eigenvalues for A - {kind.product}."
        )
    scale = np.maximum(1.0, np.abs(p))
    real = np.abs(p.imag) <= _CONJ_RTOL * scale
    p[real] = p[real].real
    used = np.zeros(p.size, dtype=bool)
    for i in np.flatnonzero(~real):
        if used[i] or p[i].imag < 0:
            continue
        cand = np.flatnonzero(
            ~real & ~used & (p.imag < 0) & (np.abs(p - np.conj(p[i])) <= _CONJ_RTOL * scale[i])
        )
        if cand.size == 0:
            raise PolePlacementError(_unpaired_msg(p[i]))
        j = cand[np.argmin(np.abs(p[cand] - np.conj(p[i])))]
        p[j] = np.conj(p[i])
        used[i] = used[j] = True
    unpaired = np.flatnonzero(~real & ~used)
    if unpaired.size:
        raise PolePlacementError(_unpaired_msg(p[unpaired[0]]))
    return p


def _unpaired_msg(pole: complex) -> str:
    return (
        f"complex pole {pole:.6g} has no conjugate partner; a real gain can only place "
        f"complex poles in conjugate pairs: add {np.conj(pole):.6g}."
    )


def _multiplicities(p: np.ndarray) -> np.ndarray:
    """For each pole, how many requested poles coincide with it (relative 1e-9)."""
    scale = np.maximum(1.0, np.abs(p))
    close = np.abs(p[:, None] - p[None, :]) <= _CONJ_RTOL * scale[:, None]
    return close.sum(axis=1)


def _check_pair_controllable(sys: StateSpace, kind: _Kind) -> None:
    report = controllability(sys) if kind is _FEEDBACK else observability(sys)
    if report.modes.size:
        modes = np.round(report.modes, 6).tolist()
        raise PolePlacementError(
            f"{kind.pair} is not {kind.prop}: the eigenvalues {modes} of A cannot be moved "
            f"by any {kind.gain}, so the requested poles cannot all be placed; {kind.fix}."
        )


def _place_pair(
    A: np.ndarray,
    B: np.ndarray,
    poles: ArrayLike,
    method: str,
    kind: _Kind,
    sys: StateSpace,
) -> np.ndarray:
    if method not in _METHODS:
        raise InvalidOptionError(f"method must be one of {list(_METHODS)}, got {method!r}.")
    n, m = B.shape
    p = _validated_poles(poles, n, kind)
    if n == 0:
        return np.zeros((m, 0))
    if m == 0:
        raise PolePlacementError(
            f"the system has no {'inputs' if kind is _FEEDBACK else 'outputs'}, so no "
            f"{kind.gain} can move its poles."
        )
    if method == "KNV0" and np.any(p.imag != 0.0):
        raise InvalidOptionError(
            "method 'KNV0' (scipy.signal.place_poles) places real poles only; use "
            "method='YT' for complex poles."
        )
    rank = int(np.linalg.matrix_rank(B))
    mult = _multiplicities(p)
    if np.any(mult > rank):
        i = int(np.argmax(mult > rank))
        raise PolePlacementError(
            f"pole {p[i]:.6g} is requested {int(mult[i])} times but {kind.matrix} has rank "
            f"{rank}; the placement builds a diagonalizable {kind.loop} "
            f"whose eigenvalues repeat at most rank({kind.matrix}) times. Spread the poles "
            "apart (e.g. poles_on_arc) or, for a single input, use acker()."
        )
    _check_pair_controllable(sys, kind)
    import scipy.signal  # here, not at module level: importing it costs ~0.5 s

    with warnings.catch_warnings():
        # "Convergence was not reached": only the robustness optimisation stopped early;
        # the achieved poles are checked by _verify below.
        warnings.filterwarnings(
            "ignore", message="Convergence was not reached", category=UserWarning
        )
        try:
            result = scipy.signal.place_poles(A, B, p, method=method)
        except ValueError as exc:  # anything the checks above did not anticipate
            raise PolePlacementError(
                f"scipy.signal.place_poles failed for {kind.pair}: {exc}"
            ) from exc
    K = np.asarray(result.gain_matrix, dtype=float).reshape(m, n)
    _verify(A, B, K, p, kind)
    return K


def _verify(A: np.ndarray, B: np.ndarray, K: np.ndarray, p: np.ndarray, kind: _Kind) -> None:
    """Raise if eig(A - B K) misses the request (tolerance in the module docstring)."""
    achieved = np.linalg.eigvals(A - B @ K)
    cost = np.abs(achieved[:, None] - p[None, :])
    rows, cols = scipy.optimize.linear_sum_assignment(cost)
    err = cost[rows, cols]
    scale = max(1.0, float(np.linalg.norm(A, 2)), float(np.linalg.norm(B @ K, 2)))
    tol = _VERIFY_TOL ** (1.0 / _multiplicities(p)[cols]) * scale
    if np.any(err > tol):
        i = int(np.argmax(err / tol))
        raise PolePlacementError(
            f"the computed {kind.gain} misses the requested pole {p[cols[i]]:.6g} by "
            f"{err[i]:.3g} (allowed {tol[i]:.3g}): the placement is too ill-conditioned "
            f"(nearly un{kind.prop} {kind.pair}, or poles far from those of A). Request "
            f"poles closer to the open-loop ones, spread repeated poles apart, or use "
            f"{kind.alternative}."
        )
