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
4. after the gain is computed, the achieved poles, i.e. the exact eigenvalues of the
   float matrix ``A - B K`` (numpy's eigenvalues of it can be off by O(1) for an
   ill-conditioned closed loop, both ways), are matched one to one with the requested
   ones. They are decided by a float eigendecomposition with eigenvalue condition
   numbers when that proves the answer, else in 256-bit arithmetic (mpmath: the
   characteristic polynomial of ``A - B K`` and its roots). With
   ``s = max(||A||_2, max|p|)`` and, for a pole requested ``k`` times,
   ``t_k = 1e-6 ** (1 / k)`` (a k-fold eigenvalue moves by about the k-th root of a
   perturbation), a pole is placed when its error is at most
   ``min(t_k * max(s, ||B K||_2), c_k * s)`` with ``c_k = 1e-3 ** (1 / k)``: never more
   than 0.1 % of the problem's scale, however large the gain. For a single input the
   gain is unique: if the first gain misses ``t_k * s``, the same gain is recomputed by
   Ackermann's formula in 256-bit arithmetic and correctly rounded (the best float
   gain there is) and the better one is kept, so :func:`place` and :func:`acker` return
   the same answer on ill-conditioned single-input problems (integrator chains, 10-18
   states). Larger errors raise: no double-precision gain places those poles.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike

from rotorlab._arrays import check_dt, real_array
from rotorlab.errors import (
    DimensionError,
    InvalidOptionError,
    NonFiniteError,
    ParameterError,
    PolePlacementError,
)
from rotorlab.linear.analysis import controllability, observability
from rotorlab.linear.statespace import StateSpace, require_statespace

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
_CAP_TOL = 1e-3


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
        0 (real poles only). For a single input the gain is unique and both agree;
        when their gain misses the poles (ill-conditioned, e.g. long integrator
        chains), the 256-bit Ackermann gain of :func:`acker` is used instead (module
        docstring, item 4), so for one input ``place`` and ``acker`` are equally good.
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
    require_statespace("place", sys)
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
    require_statespace("observer_gain", sys)
    return _place_pair(sys.A.T, sys.C.T, poles, method, _OBSERVER, sys).T


def acker(sys: StateSpace, poles: ArrayLike) -> np.ndarray:
    """Single-input state-feedback gain by Ackermann's formula.

    ``K = [0 ... 0 1] ctrb(A, B)^-1 phi(A)`` with ``phi`` the monic polynomial whose
    roots are ``poles``, so ``eig(A - B K) = poles`` for the law ``u = -K x``. Unlike
    :func:`place`, repeated poles are allowed (the closed loop gets a Jordan block).
    In double precision Ackermann's formula is numerically poor for more than a handful
    of states (it inverts the controllability matrix), so when its gain misses the
    poles (module docstring, item 4) it is recomputed in 256-bit arithmetic and
    correctly rounded. Use :func:`acker` for repeated single-input poles, :func:`place`
    otherwise; both return the best float gain for one input.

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
    require_statespace("acker", sys)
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
    with np.errstate(all="ignore"):  # overflow here is caught by the check below
        K = (last_row @ phi).reshape(1, n)
    return _best_gain(A, B, K, p, _FEEDBACK, "Ackermann's formula in double precision")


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


def _complex_array(name: str, value: ArrayLike) -> np.ndarray:
    """A complex array of numbers, or the RotorlabError of :func:`real_array` for junk."""
    try:
        a = np.asarray(value)
    except (ValueError, TypeError, OverflowError):
        a = None
    if a is not None and a.dtype.kind in "biufc":
        return np.array(a, dtype=complex)
    if a is not None and a.dtype.kind == "O":
        try:
            return np.array(a, dtype=complex)
        except (ValueError, TypeError, OverflowError):
            pass
    real_array(name, value)  # raises the RotorlabError that names the problem
    raise PolePlacementError(f"{name} must be a sequence of numbers, got {value!r}.")


def _validated_poles(poles: ArrayLike, n: int, kind: _Kind) -> np.ndarray:
    """Finite, n of them, conjugate-paired (partners snapped to exact conjugates)."""
    p = np.atleast_1d(_complex_array("poles", poles))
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
    if not isinstance(method, str) or method not in _METHODS:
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
    return _best_gain(A, B, K, p, kind, f"scipy.signal.place_poles method {method!r}")


# ---------------------------------------------------------------------------- verification
# The achieved poles are the exact eigenvalues of the float matrix A - B K (the gain as
# returned). numpy's eigenvalues of A - B K are only backward stable: for an
# ill-conditioned closed loop they can be off by O(1) for a correct gain, and look right
# for a wrong one. So: a float check with eigenvalue condition numbers decides the
# well-conditioned case; anything else is decided in 256-bit arithmetic (mpmath): the
# characteristic polynomial of A - B K (formed exactly from the float entries) and its
# roots, which are the achieved poles to far better than the tolerance.
_MP_PREC = 256
_FIRST_ORDER_FRACTION = 0.1  # the float bound must be this small a part of the tolerance


def _tolerances(A: np.ndarray, B: np.ndarray, K: np.ndarray, p: np.ndarray) -> tuple:
    """(strict, accepted) allowed |achieved - requested| per pole (module docstring, item 4)."""
    scale = max(float(np.linalg.norm(A, 2)) if A.size else 0.0, float(np.max(np.abs(p))))
    if scale == 0.0:
        scale = 1.0
    k = _multiplicities(p)
    strict = _VERIFY_TOL ** (1.0 / k) * scale
    gain = float(np.linalg.norm(B @ K, 2)) if np.all(np.isfinite(K)) else np.inf
    accepted = np.minimum(
        _VERIFY_TOL ** (1.0 / k) * max(scale, gain), _CAP_TOL ** (1.0 / k) * scale
    )
    return strict, np.maximum(strict, accepted)


def _matched_errors(achieved: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One-to-one match achieved <-> requested minimizing the total distance."""
    cost = np.abs(achieved[:, None] - p[None, :])
    rows, cols = scipy.optimize.linear_sum_assignment(cost)
    err = np.empty(p.size)
    got = np.empty(p.size, dtype=complex)
    err[cols] = cost[rows, cols]
    got[cols] = achieved[rows]
    return err, got


def _float_check(
    A: np.ndarray, B: np.ndarray, K: np.ndarray, p: np.ndarray, tol: np.ndarray
) -> bool:
    """True when float eigenvalues plus a first-order error bound prove every pole placed.

    The eigenvalues numpy returns are exact for A - B K + E with ||E|| about
    n eps (||A|| + ||B|| ||K||) (backward stability, including the rounding of B K);
    a simple eigenvalue moves by at most its condition number times ||E|| (first order).
    """
    n = A.shape[0]
    M = A - B @ K
    try:
        lam, vl, vr = scipy.linalg.eig(M, left=True, right=True)
    except (np.linalg.LinAlgError, ValueError):
        return False
    if not np.all(np.isfinite(lam)):
        return False
    with np.errstate(divide="ignore"):
        kappa = 1.0 / np.abs(np.sum(vl.conj() * vr, axis=0))  # unit vectors: 1 / |y^H x|
    eps = np.finfo(float).eps
    size = float(np.linalg.norm(A) + np.linalg.norm(B) * np.linalg.norm(K))
    err, _ = _matched_errors(lam, p)
    cost = np.abs(lam[:, None] - p[None, :])
    rows, cols = scipy.optimize.linear_sum_assignment(cost)
    bound = np.empty(p.size)
    bound[cols] = kappa[rows] * 4.0 * n * eps * size
    return bool(np.all(bound <= _FIRST_ORDER_FRACTION * tol) and np.all(err + bound <= tol))


def _mp_closed_loop(A: np.ndarray, B: np.ndarray, K: np.ndarray) -> list:
    """A - B K in mpmath (exact: products of doubles and short sums fit in 256 bits)."""
    from mpmath import mpf

    n, m = B.shape
    Am = [[mpf(float(x)) for x in row] for row in A]
    Bm = [[mpf(float(x)) for x in row] for row in B]
    Km = [[mpf(float(x)) for x in row] for row in K]
    return [
        [Am[i][j] - sum((Bm[i][k] * Km[k][j] for k in range(m)), mpf(0)) for j in range(n)]
        for i in range(n)
    ]


def _mp_charpoly(M: list) -> list:
    """Characteristic polynomial (highest degree first) of a real mpmath matrix.

    Similarity reduction to upper Hessenberg form by stabilized elimination (row and
    column swaps for the largest pivot), then the Hessenberg determinant recurrence.
    """
    from mpmath import mpf

    n = len(M)
    H = [row[:] for row in M]
    for k in range(n - 2):
        piv = max(range(k + 1, n), key=lambda i: abs(H[i][k]))
        if H[piv][k] == 0:
            continue
        if piv != k + 1:
            H[k + 1], H[piv] = H[piv], H[k + 1]
            for row in H:
                row[k + 1], row[piv] = row[piv], row[k + 1]
        for i in range(k + 2, n):
            f = H[i][k] / H[k + 1][k]
            if f == 0:
                continue
            for j in range(n):
                H[i][j] -= f * H[k + 1][j]
            for row in H:
                row[k + 1] += f * row[i]
    polys = [[mpf(1)]]  # polys[j]: char poly of the leading j x j block
    for j in range(n):
        new = polys[-1] + [mpf(0)]
        for t, c in enumerate(polys[-1]):
            new[t + 1] -= H[j][j] * c
        prod = mpf(1)
        for i in range(j - 1, -1, -1):
            prod *= H[i + 1][i]
            c = H[i][j] * prod
            off = j + 1 - i
            for t, q in enumerate(polys[i]):
                new[off + t] -= c * q
        polys.append(new)
    return polys[-1]


def _mp_roots(coeffs: list, start: np.ndarray) -> np.ndarray | None:
    """Roots of a monic polynomial by Aberth's iteration from ``start`` (None: no convergence).

    The starts are the requested poles nudged off the real axis by distinct small
    amounts (equal or real starts would stay equal or real).
    """
    from mpmath import mpc, mpf

    n = len(coeffs) - 1
    scale = max(1.0, float(np.max(np.abs(start))))
    nudge = 1e-3 * scale * np.exp(1j * (0.7 + 2.0 * np.pi * np.arange(n) / n))
    z = [mpc(complex(s)) for s in start + nudge]
    stop = mpf(2) ** (-_MP_PREC // 2) * scale
    for _ in range(300):
        worst = mpf(0)
        for i in range(n):
            v, d = mpc(coeffs[0]), mpc(0)
            for c in coeffs[1:]:
                d = d * z[i] + v
                v = v * z[i] + c
            if v == 0:
                continue
            ratio = v / d if d != 0 else mpc(scale)
            s = sum((1 / (z[i] - z[j]) for j in range(n) if j != i and z[i] != z[j]), mpc(0))
            step = ratio / (1 - ratio * s)
            z[i] -= step
            worst = max(worst, abs(step))
        if worst <= stop:
            return np.array([complex(x) for x in z])
    return None


def _mp_pole_errors(
    A: np.ndarray, B: np.ndarray, K: np.ndarray, p: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(|achieved - requested| per requested pole, achieved poles), in 256-bit arithmetic."""
    import mpmath

    with mpmath.workprec(_MP_PREC):
        coeffs = _mp_charpoly(_mp_closed_loop(A, B, K))
        roots = _mp_roots(coeffs, p)
        if roots is None:
            try:
                found = mpmath.polyroots(coeffs, maxsteps=2000, extraprec=_MP_PREC)
            except mpmath.libmp.NoConvergence:
                return np.full(p.size, np.inf), np.full(p.size, np.nan + 0j)
            roots = np.array([complex(x) for x in found])
    return _matched_errors(roots, p)


def _mp_ackermann(A: np.ndarray, b: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Ackermann's gain computed in 256-bit arithmetic, rounded to float (single input).

    ``K = e_n^T C^-1 phi(A)`` with ``C = [b, A b, ..., A^(n-1) b]``, evaluated as
    ``x^T phi(A) = sum_k c_k x^T A^(n-k)`` where ``C^T x = e_n``: the correctly rounded
    unique single-input gain, whatever the conditioning of C.
    """
    import mpmath
    from mpmath import mpc, mpf

    n = A.shape[0]
    with mpmath.workprec(_MP_PREC):
        Am = mpmath.matrix([[mpf(float(x)) for x in row] for row in A])
        col = mpmath.matrix([mpf(float(x)) for x in b[:, 0]])
        cols = [col]
        for _ in range(n - 1):
            cols.append(Am * cols[-1])
        C = mpmath.matrix(n, n)
        for j, c in enumerate(cols):
            for i in range(n):
                C[i, j] = c[i]
        e = mpmath.matrix([mpf(0)] * (n - 1) + [mpf(1)])
        x = mpmath.lu_solve(C.T, e)
        poly = [mpc(1)]
        for r in p:
            shifted = zip([*poly, mpc(0)], [mpc(0), *poly], strict=True)
            poly = [a - mpc(complex(r)) * c for a, c in shifted]
        coeffs = [mpf(c.real) for c in poly]
        row = x.T  # x^T A^k, k = 0..n
        K = row * coeffs[n]
        for k in range(1, n + 1):
            row = row * Am
            K += row * coeffs[n - k]
        return np.array([[float(K[0, j]) for j in range(n)]])


def _placement_check(A: np.ndarray, B: np.ndarray, K: np.ndarray, p: np.ndarray) -> tuple:
    """(error per pole, achieved poles or nan, strict tolerance, accepted tolerance)."""
    strict, accepted = _tolerances(A, B, K, p)
    if not np.all(np.isfinite(K)):
        return np.full(p.size, np.inf), np.full(p.size, np.nan + 0j), strict, accepted
    if _float_check(A, B, K, p, strict):
        return np.zeros(p.size), p.copy(), strict, accepted
    err, got = _mp_pole_errors(A, B, K, p)
    return err, got, strict, accepted


def _best_gain(
    A: np.ndarray, B: np.ndarray, K: np.ndarray, p: np.ndarray, kind: _Kind, first: str
) -> np.ndarray:
    """Return ``K`` if it places ``p``; for one input try the exact Ackermann gain; else raise.

    A single-input gain is unique, so the extended-precision Ackermann gain (correctly
    rounded) is the best float gain there is: when it misses too, no float gain can do
    better and the placement is refused.
    """
    err, got, strict, tol = _placement_check(A, B, K, p)
    if np.all(err <= strict):
        return K
    tried = [(first, K, err, got, tol)]
    if B.shape[1] == 1:
        K2 = _mp_ackermann(A, B, p)
        err2, got2, strict2, tol2 = _placement_check(A, B, K2, p)
        if np.all(err2 <= strict2):
            return K2
        tried.append(("Ackermann in 256-bit arithmetic", K2, err2, got2, tol2))
    _, K, err, got, tol = min(tried, key=lambda t: float(np.max(t[2] / strict)))
    if np.all(err <= tol):
        return K
    i = int(np.argmax(err / tol))
    where = "" if not np.isfinite(got[i]) else f" (achieved {got[i]:.6g})"
    methods = " and ".join(t[0] for t in tried)
    raise PolePlacementError(
        f"the computed {kind.gain} misses the requested pole {p[i]:.6g} by {err[i]:.3g}"
        f"{where}, allowed {tol[i]:.3g} (best of {methods}; achieved poles are the exact "
        f"eigenvalues of the float {kind.loop} matrix): the placement is too "
        f"ill-conditioned for double precision (nearly un{kind.prop} {kind.pair}, many "
        f"states, or poles far from those of A). Request poles closer to the open-loop "
        f"ones, spread repeated poles apart, place fewer states at once, or use "
        f"{kind.alternative}."
    )
