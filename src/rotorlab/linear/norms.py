"""System norms of a stable StateSpace: H-infinity (peak gain) and H2.

H-infinity norm
---------------
``||G||_inf = sup_w sigma_max(G(jw))`` (continuous) or ``sup_theta sigma_max(G(e^{j theta}))``
(discrete), computed by the two-step algorithm of Bruinsma and Steinbuch (1990), a faster
variant of Boyd, Balakrishnan and Kabamba's bisection (1989):

1. a lower bound ``g_lo`` from sigma_max of G at a few test frequencies (0, the
   magnitudes / angles of the poles, infinity through D);
2. at ``g = (1 + 2 rtol) g_lo``, the frequencies where some singular value of G equals
   ``g`` are the imaginary-axis eigenvalues ``jw`` of the Hamiltonian (continuous)

   ``H(g) = [[A + B R^-1 D^T C, B R^-1 B^T], [-C^T (I + D R^-1 D^T) C, -(A + B R^-1 D^T C)^T]]``,
   ``R = g^2 I - D^T D``,

   or the unit-circle generalized eigenvalues ``z = e^{j theta}`` of the symplectic pencil
   (discrete) ``z L - M`` with ``M = [[A + B R^-1 D^T C, B R^-1 B^T], [0, I]]`` and
   ``L = [[I, 0], [C^T (I + D R^-1 D^T) C, (A + B R^-1 D^T C)^T]]``;
3. sigma_max of G at the midpoints of consecutive such frequencies gives a new ``g_lo``;
   repeat until the Hamiltonian (pencil) has no eigenvalue on the axis (circle): then
   ``g_lo <= ||G||_inf < (1 + 2 rtol) g_lo``. The convergence is quadratic.

The value returned is ``g_lo``, which G attains at the returned peak frequency, so the true
norm lies in ``[value, (1 + 2 rtol) value]``. An eigenvalue counts as on the axis (circle)
when ``|Re lam| <= 1e-8 max(1, |lam|, ||H||)`` (discrete: ``||z| - 1| <= 1e-6``): the
eigenvalues of a nearly double imaginary pair split by about ``sqrt(eps)`` relative under
round-off, and the QZ eigenvalues of the symplectic pencil carry more round-off still (a
closed loop of 8 states with its peak at theta = 1.3 rad had its near-double unit-circle
pair at ``||z| - 1| = 2.7e-8``; the tolerance 1e-8 missed it and stopped 2.5e-9 below the
norm, and at rtol = 1e-12 it stopped 0.6 % and 0.8 % low on 2 of 600 random 8-state
systems). A false detection is harmless: the midpoint test only ever raises ``g_lo`` to a
value G attains (spurious frequencies only split a genuine crossing interval, whose
midpoints still lie above ``g``), and the iteration stops when it no longer rises, or
rises by less than ``rtol`` relative: the midpoints between two genuine crossings of
sigma_max lie above ``g = (1 + 2 rtol) g_lo`` (the intervals at 0 and at the top frequency
cannot hold the peak, as those were tested in step 1), so such a rise comes from
frequencies detected by round-off only.

Only strictly stable systems have a finite H-infinity norm; :func:`hinf_norm` raises
:class:`~rotorlab.errors.DomainError` for any other (it never returns ``inf``), because the
peak gain along the axis of an unstable system is its L-infinity norm, not a norm of the
system as an operator on L2, and mixing the two is a classic mistake.

H2 norm
-------
``||G||_2^2 = trace(C Wc C^T)`` (continuous, needs D = 0) or ``trace(C Wc C^T + D D^T)``
(discrete), with the controllability Gramian Wc solving ``A Wc + Wc A^T + B B^T = 0``
(``A Wc A^T - Wc + B B^T = 0``). Frequencies are in rad/s in both domains (discrete:
``w = theta / dt``, in ``[0, pi / dt]``), as python-control's ``linfnorm``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.linalg

from rotorlab._arrays import as_number
from rotorlab.errors import DomainError, ParameterError
from rotorlab.linear.analysis import is_stable_eigenvalue
from rotorlab.linear.statespace import StateSpace, require_statespace

__all__ = ["HinfNorm", "frequency_response", "h2_norm", "hinf_norm"]

_AXIS_RTOL = 1e-8
_CIRCLE_TOL = 1e-6  # discrete: see the module docstring
_MAX_ITERATIONS = 100


class HinfNorm(NamedTuple):
    """The H-infinity norm of a stable system and where it is attained.

    Unpacks as a pair: ``norm, w_peak = hinf_norm(sys)``.

    Attributes
    ----------
    value : float
        ``sigma_max(G)`` at ``peak_frequency``; the true norm lies in
        ``[value, (1 + 2 rtol) value]``.
    peak_frequency : float
        Frequency in rad/s where the peak is attained (``inf`` when the peak is the
        feedthrough D at infinite frequency, continuous systems only; discrete systems
        give a value in ``[0, pi / dt]``).
    """

    value: float
    peak_frequency: float


def frequency_response(sys: StateSpace, w: float) -> np.ndarray:
    """G at one frequency ``w`` in rad/s: ``C (jw I - A)^-1 B + D`` or, discrete, at
    ``z = e^{j w dt}``; ``w = inf`` (continuous) gives D."""
    if np.isinf(w):
        if sys.dt is not None:
            raise DomainError("a discrete system has no response at infinite frequency.")
        return sys.D.astype(complex)
    s = 1j * w if sys.dt is None else np.exp(1j * w * sys.dt)
    n = sys.nstates
    if n == 0:
        return sys.D.astype(complex)
    X = np.linalg.solve(s * np.eye(n) - sys.A, sys.B.astype(complex))
    return sys.C @ X + sys.D


def _sigma_max(sys: StateSpace, ws: np.ndarray) -> np.ndarray:
    """sigma_max of G at each frequency of ``ws`` (rad/s; inf allowed if continuous), batched."""
    ws = np.asarray(ws, dtype=float)
    out = np.empty(ws.shape)
    inf = np.isinf(ws)
    if np.any(inf):
        out[inf] = float(np.linalg.norm(sys.D, 2)) if sys.D.size else 0.0
    fin = ~inf
    if np.any(fin):
        w = ws[fin]
        s = 1j * w if sys.dt is None else np.exp(1j * w * sys.dt)
        n = sys.nstates
        M = s[:, None, None] * np.eye(n) - sys.A  # (k, n, n)
        rhs = np.broadcast_to(sys.B.astype(complex), (w.size, *sys.B.shape))
        G = sys.C @ np.linalg.solve(M, rhs) + sys.D
        out[fin] = np.linalg.svd(G, compute_uv=False)[:, 0]
    return out


def _require_stable(func: str, sys: StateSpace) -> None:
    lam = np.linalg.eigvals(sys.A) if sys.nstates else np.zeros(0)
    scale = float(np.linalg.norm(sys.A, 2)) if sys.nstates else 0.0
    bad = ~is_stable_eigenvalue(lam, sys.dt, scale=scale)
    if np.any(bad):
        region = "Re < 0" if sys.dt is None else "|z| < 1"
        raise DomainError(
            f"{func} needs a strictly stable system ({region} for every pole); poles "
            f"{np.round(lam[bad], 6).tolist()} are not, so the norm is infinite. Stabilize the "
            "system first (e.g. close a loop) and take the norm of the closed loop."
        )


def _axis_frequencies(sys: StateSpace, g: float) -> np.ndarray:
    """Non-negative frequencies (rad/s) where some singular value of G equals g."""
    A, B, C, D = sys.A, sys.B, sys.C, sys.D
    n, m = B.shape
    R = g * g * np.eye(m) - D.T @ D
    RinvDtC = np.linalg.solve(R, D.T @ C)
    RinvBt = np.linalg.solve(R, B.T)
    Ad = A + B @ RinvDtC
    Qd = C.T @ C + C.T @ D @ np.linalg.solve(R, D.T @ C)  # C^T (I + D R^-1 D^T) C
    if sys.dt is None:
        H = np.block([[Ad, B @ RinvBt], [-Qd, -Ad.T]])
        lam = np.linalg.eigvals(H)
        thr = _AXIS_RTOL * max(1.0, float(np.linalg.norm(H, 1)))
        on = np.abs(lam.real) <= np.maximum(thr, _AXIS_RTOL * np.abs(lam))
        w = lam.imag[on & (lam.imag >= 0.0)]
        return np.sort(w)
    M = np.block([[Ad, B @ RinvBt], [np.zeros((n, n)), np.eye(n)]])
    L = np.block([[np.eye(n), np.zeros((n, n))], [Qd, Ad.T]])
    ab = scipy.linalg.eigvals(M, L, homogeneous_eigvals=True)
    alpha, beta = ab[0], ab[1]
    finite = np.abs(beta) > 1e-12 * np.abs(alpha)
    z = alpha[finite] / beta[finite]
    on = np.abs(np.abs(z) - 1.0) <= _CIRCLE_TOL
    theta = np.angle(z[on])
    theta = theta[theta >= -1e-12]
    return np.sort(np.clip(theta, 0.0, np.pi)) / float(sys.dt)  # type: ignore[arg-type]


def _test_frequencies(sys: StateSpace) -> list[float]:
    lam = np.linalg.eigvals(sys.A)
    if sys.dt is None:
        ws = [0.0, float(np.inf)] + [float(abs(x)) for x in lam]
        ws += [float(abs(x.imag)) for x in lam if x.imag != 0.0]
    else:
        dt = float(sys.dt)
        ws = [0.0, np.pi / dt] + [float(abs(np.angle(x))) / dt for x in lam]
    return ws


def hinf_norm(sys: StateSpace, *, rtol: float = 1e-10) -> HinfNorm:
    """H-infinity norm (peak singular value over frequency) of a strictly stable system.

    Continuous and discrete, with any feedthrough D; algorithm and tolerances in the
    module docstring.

    Parameters
    ----------
    sys : StateSpace
        Strictly stable (every pole ``Re < 0``, or ``|z| < 1`` if discrete).
    rtol : float, keyword-only
        Relative tolerance: the true norm lies in ``[value, (1 + 2 rtol) value]``; in
        ``[1e-14, 0.1]``.

    Returns
    -------
    HinfNorm
        ``(value, peak_frequency)``, the frequency in rad/s. A system with no input or
        no output, or whose transfer matrix is zero, gives ``(0.0, 0.0)``.

    Raises
    ------
    DomainError
        The system is not strictly stable (its H-infinity norm is infinite).
    ParameterError
        rtol outside ``[1e-14, 0.1]``.
    """
    sys = require_statespace("hinf_norm", sys)
    rtol = as_number("rtol", rtol, "a relative tolerance in [1e-14, 0.1]")
    if not 1e-14 <= rtol <= 0.1:
        raise ParameterError(f"rtol must lie in [1e-14, 0.1], got {rtol:g}.")
    if sys.ninputs == 0 or sys.noutputs == 0:
        return HinfNorm(0.0, 0.0)
    if sys.nstates == 0:
        return HinfNorm(float(np.linalg.norm(sys.D, 2)), 0.0)
    _require_stable("hinf_norm", sys)
    ws = np.asarray(_test_frequencies(sys))
    sig = _sigma_max(sys, ws)
    i = int(np.argmax(sig))
    best, w_best = float(sig[i]), float(ws[i])
    if best == 0.0:
        # Zero at every test frequency: zero transfer matrix iff every Markov parameter is.
        A, B, C = sys.A, sys.B, sys.C
        X = B
        for _ in range(sys.nstates):
            if np.any(C @ X):
                break
            X = A @ X
        else:
            return HinfNorm(0.0, 0.0)
        if sys.dt is None:
            ws = np.logspace(-6, 6, 13) * max(1.0, float(np.linalg.norm(A, 2)))
        else:
            ws = np.linspace(0.0, np.pi / sys.dt, 13)
        sig = _sigma_max(sys, ws)
        i = int(np.argmax(sig))
        best, w_best = float(sig[i]), float(ws[i])
    for _ in range(_MAX_ITERATIONS):
        g = (1.0 + 2.0 * rtol) * best
        w = _axis_frequencies(sys, g)
        if w.size == 0:
            break
        cand = w if w.size == 1 else 0.5 * (w[1:] + w[:-1])
        sig = _sigma_max(sys, cand)
        i = int(np.argmax(sig))
        if not sig[i] > best:
            break
        rise = float(sig[i]) - best
        best, w_best = float(sig[i]), float(cand[i])
        if rise < rtol * best:  # a genuine crossing pair lifts best by >= 2 rtol: round-off
            break
    return HinfNorm(float(best), float(w_best))


def h2_norm(sys: StateSpace) -> float:
    """H2 norm of a strictly stable system, from its controllability Gramian.

    Continuous: ``sqrt(trace(C Wc C^T))`` with ``A Wc + Wc A^T + B B^T = 0``; a nonzero D
    makes the norm infinite and raises DomainError. Discrete: ``sqrt(trace(C Wc C^T +
    D D^T))`` with ``A Wc A^T - Wc + B B^T = 0`` (the root of the sum of squared impulse
    response samples).

    Raises
    ------
    DomainError
        Not strictly stable, or continuous with D != 0.
    """
    sys = require_statespace("h2_norm", sys)
    if sys.ninputs == 0 or sys.noutputs == 0:
        return 0.0
    if sys.dt is None and np.any(sys.D):
        raise DomainError(
            "the H2 norm of a continuous system with a nonzero feedthrough D is infinite "
            "(its impulse response has a Dirac); take D = 0 or use hinf_norm."
        )
    if sys.nstates == 0:
        return float(np.linalg.norm(sys.D)) if sys.dt is not None else 0.0
    _require_stable("h2_norm", sys)
    BBt = sys.B @ sys.B.T
    if sys.dt is None:
        Wc = scipy.linalg.solve_continuous_lyapunov(sys.A, -BBt)
        val = np.trace(sys.C @ Wc @ sys.C.T)
    else:
        Wc = scipy.linalg.solve_discrete_lyapunov(sys.A, BBt)
        val = np.trace(sys.C @ Wc @ sys.C.T) + np.trace(sys.D @ sys.D.T)
    return float(np.sqrt(max(float(val), 0.0)))
