"""The time-optimal point-mass reference of a checkpoint course, with a lower bound.

The problem (the "stated problem" of the course report's denominator)::

    minimize  t_S = T_1 + ... + T_S      over segment times T_i > 0 and thrust u(t)
    subject to  p̈ = u - g e3 - c ṗ,      c = drag / mass (1/s), from rest at ``start``
                |u(t)| <= u_max,  u_z(t) >= 0                  (specific thrust, m/s²)
                |p(t_i) - c_i| <= r_i,  t_i = T_1 + ... + T_i  (each checkpoint's sphere)
                lo <= p(t) <= hi                                (an optional flight box)

with the final velocity free. ``u_z >= 0`` is the vehicle that does not fly upside down.
(A start outside the box, e.g. on the floor, is allowed: the box then holds from the
first knot of the thrust grid on.)
The drag is the plant's linear drag (``Quadrotor6DOF``: force ``-drag v``), so the
reference is the minimum of the plant's translational dynamics with its attitude made
instantaneous: a lower bound for any flight of the plant that keeps its tilt below 90°
and stays in the box.

Two convex programs at fixed segment times T (second-order cone programs, solved with
Clarabel, the interior-point conic solver that cvxpy ships; its dual gives the gradient
in T):

- the *restriction*: ``u`` piecewise constant on ``N`` equal intervals per segment, the
  dynamics integrated exactly over each interval (``E = e^{-c h}``, ``β = (1 - E)/c``,
  ``γ = (h - β)/c``); the box is imposed at the interval ends, each kept
  :func:`bulge_bound` inside it (how far a path strays between two knots). Every
  feasible point flies the stated problem, so its minimum over T is an upper bound of
  the true minimum.
- the *relaxation*: on each interval the two moments ``m_v = ∫ φ_v u``, ``m_p = ∫ φ_p u``
  (``φ_v(s) = e^{-c(h - s)}``, ``φ_p = (1 - φ_v)/c``: all that the interval passes on to
  the state) range over an outer bound of what *any* thrust history ``|u(s)| <= u_max``,
  ``u_z(s) >= 0`` gives: by Cauchy-Schwarz ``a·m_v + b·m_p <= u_max sqrt(h) |G^{1/2}(a, b)|``
  (``G`` the Gram matrix of φ_v, φ_p), i.e. ``|(L^{-1} ⊗ I3) (m_v, m_p)| <= u_max sqrt(h)``
  with ``G = L Lᵀ``, and ``m_{v,z}, m_{p,z} >= 0``; the box only at the interval ends.
  Every flight of the stated problem is feasible for it, so its minimum over T is a
  lower bound of the true minimum.

At fixed T, each program minimizes a thrust margin ``s`` (``|u| <= u_max + s``,
``u_z >= -s`` and the walls moved out by ``0.01 s`` m, so that every T has a finite
value): ``V(T) = s*``, and the course can be flown in the times T iff ``V(T) <= 0``.
The outer problem ``min Σ T s.t. V(T) <= 0`` is solved by SLSQP (scipy) with ``∇V``
from Clarabel's dual (envelope theorem: ``dV/dθ = zᵀ (∂A/∂θ x* - ∂b/∂θ)`` for
``A x + s = b``), from several starts on a coarse grid, then on finer grids; each
result is put on the boundary ``V(α T) = 0`` on its safe side (``V <= 0`` for the
restriction, ``>= 0`` for the relaxation). The grid is refined until the certified gap
(upper minus lower bound) is below a target (0.1 %).

Why this design: the only non-convexity is in the segment times, so at fixed T the
problem is an exact SOCP (the sphere is a cone, no inscribed cube), solved to 1e-8 by a
maintained conic solver; the outer search has S variables only. A direct NLP over
(T, u) (SLSQP) is dense in 3 S N thrusts and handles the curved sphere poorly.

What is *not* certified: that the outer search found the global minimum over T (a
non-convex problem in S variables); the starts (the cube planner's times, the
rest-to-rest times, random perturbations) reach the same minimum on the courses tested.

Units: m, s, m/s, m/s²; ``drag_rate`` in 1/s.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import sparse
from scipy.optimize import minimize

from rotorlab._arrays import frozen
from rotorlab.errors import DomainError, ParameterError

__all__ = [
    "FixedTimeSolution",
    "GridStudy",
    "TimeOptimalReference",
    "bulge_bound",
    "cached_time_optimal_reference",
    "interval_coefficients",
    "solve_fixed_times",
    "time_optimal_reference",
]

#: Bumped whenever the algorithm or its defaults change (it keys the disk cache).
SOLVER_VERSION = "2"

_E3 = np.array([0.0, 0.0, 1.0])
#: How far (m) the walls move per m/s² of thrust margin (any positive value: V <= 0 is
#: the same set of times; it only shapes V where the times cannot be flown).
_BOX_PER_MARGIN = 0.01


def interval_coefficients(h: np.ndarray, c: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(E, β, γ)`` of intervals of length ``h`` (s) under drag rate ``c`` (1/s).

    Over an interval with constant ``a = u - g e3``: ``v⁺ = E v + β a``,
    ``p⁺ = p + β v + γ a``; ``E = e^{-c h}``, ``β = (1 - E)/c``, ``γ = (h - β)/c``
    (``β = h``, ``γ = h²/2`` at ``c = 0``; a series for small ``c h``).
    """
    h = np.asarray(h, dtype=float)
    ch = c * h
    E = np.exp(-ch)
    small = ch < 1e-3
    chs = np.where(small, 1.0, ch)
    beta = np.where(small, h * (1 - ch / 2 + ch**2 / 6 - ch**3 / 24), -np.expm1(-chs) / chs * h)
    gamma = np.where(
        small,
        h * h * (0.5 - ch / 6 + ch**2 / 24 - ch**3 / 120),
        (h - beta) / np.where(small, 1.0, c),
    )
    return E, beta, gamma


def _gram(h: np.ndarray, c: float) -> np.ndarray:
    """(K, 2, 2) Gram matrices ``∫_0^h [φ_v, φ_p]ᵀ [φ_v, φ_p] ds`` (Gauss-Legendre, exact to
    rounding for these smooth integrands: 12 nodes on e^{-c s} with c h < 1)."""
    x, w = np.polynomial.legendre.leggauss(12)
    s = (x[None, :] + 1.0) / 2.0 * h[:, None]  # time to the interval's end
    ws = w[None, :] * h[:, None] / 2.0
    phv = np.exp(-c * s)
    php = s.copy() if c == 0.0 else -np.expm1(-c * s) / c
    G = np.empty((h.shape[0], 2, 2))
    G[:, 0, 0] = np.sum(ws * phv * phv, axis=1)
    G[:, 0, 1] = G[:, 1, 0] = np.sum(ws * phv * php, axis=1)
    G[:, 1, 1] = np.sum(ws * php * php, axis=1)
    return G


@dataclass(frozen=True)
class _Problem:
    """The data of the course problem (validated by :func:`time_optimal_reference`)."""

    start: np.ndarray
    checkpoints: np.ndarray
    radii: np.ndarray
    u_max: float
    g: float
    drag_rate: float
    box_lo: np.ndarray | None
    box_hi: np.ndarray | None


@dataclass(frozen=True)
class FixedTimeSolution:
    """The convex program at fixed segment times (see the module docstring).

    ``margin`` is V(T) (m/s²: the thrust beyond ``u_max`` the times need, <= 0 when they
    can be flown), ``gradient`` dV/dT (m/s³), ``controls`` (K, 3) the thrusts (restriction)
    or (K, 6) the moments (relaxation), ``states`` (K + 1, 6) ``(p, v)`` at the interval
    ends.
    """

    margin: float
    gradient: np.ndarray
    controls: np.ndarray
    states: np.ndarray
    status: str


def _build(
    prob: _Problem, h: np.ndarray, N: int, relaxed: bool, bulge: bool = False
) -> tuple[sparse.csc_matrix, np.ndarray, list, int, np.ndarray]:
    """Clarabel data ``A x + s = b``, ``s ∈ cones`` of the program for interval lengths ``h``
    (K,), ``N`` per segment, and the interval each row's data depends on (-1: none).
    With ``bulge``, each knot keeps :func:`bulge_bound` inside the box (the restriction's
    path then stays in the box between its knots).

    Variables ``x = (s, X (K+1, 6), W (K, nw))`` with ``nw = 3`` (thrust) or 6 (moments).
    """
    import clarabel

    K = h.shape[0]
    S = K // N
    c, g = prob.drag_rate, prob.g
    nw = 6 if relaxed else 3
    ix = 1  # first state variable
    iw = ix + 6 * (K + 1)
    n = iw + nw * K
    owners: list[np.ndarray] = []  # per block of rows, the interval of each row
    E, beta, gamma = interval_coefficients(h, c)
    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    vals: list[np.ndarray] = []
    b_parts: list[np.ndarray] = []
    cones: list = []
    r0 = 0

    def add(rr: np.ndarray, cc: np.ndarray, vv: np.ndarray) -> None:
        rows.append(np.asarray(rr, dtype=np.int64).ravel())
        cols.append(np.asarray(cc, dtype=np.int64).ravel())
        vals.append(np.broadcast_to(np.asarray(vv, dtype=float), np.shape(rr)).ravel())

    # --- zero cone: X_0 = (start, 0); X_{k+1} - Φ X_k - Γ W_k = gravity
    add(np.arange(6), ix + np.arange(6), np.ones(6))
    b_parts.append(np.concatenate([prob.start, np.zeros(3)]))
    owners.append(np.full(6, -1))
    r0 = 6
    k = np.arange(K)
    d3 = np.arange(3)
    xp = ix + 6 * (k[:, None] + 1) + d3[None, :]  # p_{k+1}
    xv = xp + 3  # v_{k+1}
    pp = ix + 6 * k[:, None] + d3[None, :]  # p_k
    pv = pp + 3
    rp = r0 + 6 * k[:, None] + d3[None, :]
    rv = rp + 3
    one = np.ones((K, 3))
    # p rows: p_{k+1} - p_k - β v_k - (γ u | m_p) = -γ g e3
    add(rp, xp, one)
    add(rp, pp, -one)
    add(rp, pv, -beta[:, None] * one)
    # v rows: v_{k+1} - E v_k - (β u | m_v) = -β g e3
    add(rv, xv, one)
    add(rv, pv, -E[:, None] * one)
    wu = iw + nw * k[:, None] + d3[None, :]
    if relaxed:
        add(rv, wu, -one)  # m_v
        add(rp, wu + 3, -one)  # m_p
    else:
        add(rp, wu, -gamma[:, None] * one)
        add(rv, wu, -beta[:, None] * one)
    bd = np.zeros((K, 6))
    bd[:, 2] = -gamma * g
    bd[:, 5] = -beta * g
    b_parts.append(bd.ravel())
    owners.append(np.repeat(k, 6))
    r0 += 6 * K
    n_zero = r0
    # --- nonnegative cone: u_z >= 0 (or m_{v,z}, m_{p,z} >= 0); the box at the knots
    # (the margin relaxes u_z >= 0 too, u_z >= -s: every T then has a finite V(T))
    if relaxed:
        add(r0 + 2 * k, iw + nw * k + 2, -np.ones(K))
        add(r0 + 2 * k, np.zeros(K, dtype=np.int64), -beta)
        add(r0 + 2 * k + 1, iw + nw * k + 5, -np.ones(K))
        add(r0 + 2 * k + 1, np.zeros(K, dtype=np.int64), -gamma)
        b_parts.append(np.zeros(2 * K))
        owners.append(np.repeat(k, 2))
        r0 += 2 * K
    else:
        add(r0 + k, iw + nw * k + 2, -np.ones(K))
        add(r0 + k, np.zeros(K, dtype=np.int64), -np.ones(K))
        b_parts.append(np.zeros(K))
        owners.append(k)
        r0 += K
    if prob.box_lo is not None and prob.box_hi is not None:
        lo, hi = prob.box_lo, prob.box_hi
        shrink = bulge_bound(prob.u_max, prob.g, prob.drag_rate, h) if bulge else np.zeros(K)
        if bulge:  # knot k+1 also bounds interval k+1
            shrink = np.maximum(shrink, np.concatenate([shrink[1:], [0.0]]))
        kk = np.arange(1, K + 1)
        pcols = ix + 6 * kk[:, None] + d3[None, :]
        m = 3 * K
        # p <= hi - δ + κ s and -p <= -(lo + δ) + κ s: the margin moves the walls too, so
        # that a box that excludes a sphere (a coarse grid's δ) still has a finite V
        add(r0 + np.arange(m).reshape(K, 3), pcols, np.ones((K, 3)))
        add(r0 + np.arange(m), np.zeros(m, dtype=np.int64), np.full(m, -_BOX_PER_MARGIN))
        b_parts.append((hi[None, :] - shrink[:, None]).ravel())
        owners.append(np.repeat(k, 3))
        r0 += m
        add(r0 + np.arange(m).reshape(K, 3), pcols, -np.ones((K, 3)))
        add(r0 + np.arange(m), np.zeros(m, dtype=np.int64), np.full(m, -_BOX_PER_MARGIN))
        b_parts.append((-(lo[None, :] + shrink[:, None])).ravel())
        owners.append(np.repeat(k, 3))
        r0 += m
    n_nonneg = r0 - n_zero
    cones.append(clarabel.ZeroConeT(n_zero))
    cones.append(clarabel.NonnegativeConeT(n_nonneg))
    # --- thrust cones: (u_max + s, u) or (sqrt(h)(u_max + s), (L^{-1} ⊗ I)(m_v, m_p))
    if relaxed:
        G = _gram(h, c)
        L = np.linalg.cholesky(G)
        Li = np.linalg.inv(L)  # (K, 2, 2) lower triangular
        sq = np.sqrt(h)
        base = r0 + 7 * k
        add(base, np.zeros(K, dtype=np.int64), -sq)
        b_part = np.zeros((K, 7))
        b_part[:, 0] = prob.u_max * sq
        # rows 1-3: Li[0,0] m_v ; rows 4-6: Li[1,0] m_v + Li[1,1] m_p
        for j in range(3):
            add(base + 1 + j, iw + nw * k + j, -Li[:, 0, 0])
            add(base + 4 + j, iw + nw * k + j, -Li[:, 1, 0])
            add(base + 4 + j, iw + nw * k + 3 + j, -Li[:, 1, 1])
        b_parts.append(b_part.ravel())
        owners.append(np.repeat(k, 7))
        r0 += 7 * K
        cones.extend([clarabel.SecondOrderConeT(7)] * K)
    else:
        base = r0 + 4 * k
        add(base, np.zeros(K, dtype=np.int64), -np.ones(K))
        for j in range(3):
            add(base + 1 + j, iw + nw * k + j, -np.ones(K))
        b_part = np.zeros((K, 4))
        b_part[:, 0] = prob.u_max
        b_parts.append(b_part.ravel())
        owners.append(np.repeat(k, 4))
        r0 += 4 * K
        cones.extend([clarabel.SecondOrderConeT(4)] * K)
    # --- checkpoint spheres: (r_i, p_{(i+1) N} - c_i)
    ii = np.arange(S)
    base = r0 + 4 * ii
    knot = (ii + 1) * N
    for j in range(3):
        add(base + 1 + j, ix + 6 * knot + j, -np.ones(S))
    b_part = np.zeros((S, 4))
    b_part[:, 0] = prob.radii
    b_part[:, 1:] = -prob.checkpoints
    b_parts.append(b_part.ravel())
    owners.append(np.full(4 * S, -1))
    r0 += 4 * S
    cones.extend([clarabel.SecondOrderConeT(4)] * S)
    A = sparse.csc_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(r0, n)
    )
    return A, np.concatenate(b_parts), cones, n, np.concatenate(owners)


def solve_fixed_times(
    prob: _Problem,
    T: np.ndarray,
    N: int,
    *,
    relaxed: bool,
    gradient: bool = True,
    bulge: bool = False,
) -> FixedTimeSolution:
    """V(T) and its gradient (module docstring) for intervals ``N`` per segment; with
    ``bulge``, the knots keep :func:`bulge_bound` inside the box."""
    import clarabel

    T = np.asarray(T, dtype=float)
    h = np.repeat(T / N, N)
    A, b, cones, n, owner = _build(prob, h, N, relaxed, bulge)
    q = np.zeros(n)
    q[0] = 1.0
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = 1e-10
    settings.tol_gap_rel = 1e-10
    settings.tol_feas = 1e-10
    solver = clarabel.DefaultSolver(sparse.csc_matrix((n, n)), q, A, b, cones, settings)
    sol = solver.solve()
    status = str(sol.status)
    if "Solved" not in status:
        raise DomainError(f"the fixed-time program ended {status} at T = {T.tolist()} s.")
    x = np.asarray(sol.x)
    z = np.asarray(sol.z)
    grad = np.zeros(T.shape[0])
    if gradient:
        # envelope theorem: dV/dθ = zᵀ (∂A/∂θ x - ∂b/∂θ). Each row's data depends on one
        # interval's length only, so one central difference of every h at once gives each
        # row's derivative in its own h_k; dh_k/dT_j = 1/N on segment j.
        d = 1e-6 * h
        Ap, bp, *_ = _build(prob, h + d, N, relaxed, bulge)
        Am, bm, *_ = _build(prob, h - d, N, relaxed, bulge)
        per_row = z * ((Ap - Am) @ x - (bp - bm))
        own = owner >= 0
        dh = np.zeros(h.shape[0])
        np.add.at(dh, owner[own], per_row[own] / (2.0 * d[owner[own]]))
        grad = dh.reshape(-1, N).sum(axis=1) / N
    K = T.shape[0] * N
    nw = 6 if relaxed else 3
    states = x[1 : 1 + 6 * (K + 1)].reshape(K + 1, 6)
    controls = x[1 + 6 * (K + 1) :].reshape(K, nw)
    return FixedTimeSolution(float(x[0]), grad, controls, states, status)


def _min_time(
    prob: _Problem,
    T0: np.ndarray,
    N: int,
    *,
    relaxed: bool,
    min_segment_time: float,
    bulge: bool = False,
) -> tuple[np.ndarray, int]:
    """``min Σ T s.t. V(T) <= 0`` by SLSQP from ``T0``; returns (T, SOCP solves)."""
    cache: dict[bytes, FixedTimeSolution] = {}

    def sol(T: np.ndarray) -> FixedTimeSolution:
        key = np.asarray(T, float).tobytes()
        if key not in cache:
            cache[key] = solve_fixed_times(prob, T, N, relaxed=relaxed, bulge=bulge)
        return cache[key]

    S = T0.shape[0]
    scale = 1.0 / prob.u_max  # V in units of u_max
    res = minimize(
        lambda T: float(np.sum(T)),
        T0,
        jac=lambda T: np.ones(S),
        bounds=[(min_segment_time, None)] * S,
        constraints=[
            {
                "type": "ineq",
                "fun": lambda T: -scale * sol(T).margin,
                "jac": lambda T: -scale * sol(T).gradient,
            }
        ],
        method="SLSQP",
        options={"maxiter": 100, "ftol": 1e-9},
    )
    return np.asarray(res.x, dtype=float), len(cache)


def _to_boundary(
    prob: _Problem, T: np.ndarray, N: int, *, relaxed: bool, bulge: bool = False
) -> tuple[np.ndarray, FixedTimeSolution]:
    """Scale T onto the boundary ``V(α T) = 0`` (Newton on α, ``dV/dα = ∇V · T``), ending
    on its safe side: restriction ``V <= 0`` (the times can be flown: an upper bound),
    relaxation ``V >= 0`` (the relaxation cannot fly faster along T: its bound is not
    raised by the SLSQP tolerance). |α - α*| <= 1e-9 at the end."""
    sign = -1.0 if relaxed else 1.0  # safe side: sign * V <= 0
    a = 1.0
    for _ in range(30):
        f = solve_fixed_times(prob, a * T, N, relaxed=relaxed, bulge=bulge)
        slope = float(f.gradient @ T)
        if not slope < 0.0:
            raise DomainError(
                f"the thrust margin does not fall with time along T = {T.tolist()} s."
            )
        step = -f.margin / slope
        if sign * f.margin <= 0.0 and abs(step) <= 1e-9 * a:
            return a * T, f
        a = a + step + sign * 2e-10 * a  # aim just inside the safe side
    raise DomainError(f"no boundary time along T = {T.tolist()} s (margin {f.margin:g}).")


def bulge_bound(u_max: float, g: float, drag_rate: float, h: ArrayLike) -> np.ndarray:
    """How far (m) a restriction path strays off the chord of the two knots of an
    interval of length ``h`` (s): ``A h² / 8`` with ``A`` its largest acceleration.

    Within an interval the acceleration is ``(u - g e3 - c v_k) e^{-c τ}`` (it decays), so
    ``A = |u - g e3 - c v_k| <= u_max + g + c |v_k|``, and from rest ``c |v| <= u_max + g``
    (``d|v|/dt <= u_max + g - c |v|``): ``A <= 2 (u_max + g)`` with drag, ``u_max + g``
    without.
    """
    h = np.asarray(h, dtype=float)
    A = (u_max + g) * (2.0 if drag_rate > 0.0 else 1.0)
    return A * h * h / 8.0


def _path_in_box(prob: _Problem, f: FixedTimeSolution, T: np.ndarray, N: int) -> bool:
    """Whether the restriction's path stays in the box between the knots (a check of the
    solution): every interval's bulge ``|u - g e3 - c v_k| h² / 8`` (:func:`bulge_bound`)
    fits between its chord and the walls (the chord is as far inside as the nearer knot)."""
    if prob.box_lo is None or prob.box_hi is None:
        return True
    h = np.repeat(T / N, N)
    a0 = f.controls - prob.g * _E3 - prob.drag_rate * f.states[:-1, 3:]
    need = np.linalg.norm(a0, axis=1) * h * h / 8.0
    inside = np.minimum(f.states[:, :3] - prob.box_lo, prob.box_hi - f.states[:, :3]).min(axis=1)
    room = np.minimum(inside[:-1], inside[1:])  # the chord's distance to the walls
    # from rest the first interval is the straight line p0 + γ(τ) a0 to knot 1: inside
    # whenever the start is (a start outside the box, e.g. on the floor, is allowed)
    return bool(np.all(need[1:] <= room[1:] + 1e-12))


@dataclass(frozen=True)
class GridStudy:
    """One row of the grid refinement: ``intervals`` per segment, the restriction's
    minimum ``upper_s`` and the relaxation's ``lower_s`` (s) on that grid (None: not
    computed on that grid)."""

    intervals: int
    upper_s: float
    lower_s: float | None


@dataclass(frozen=True, eq=False)
class TimeOptimalReference:
    """The certified time-optimal point-mass reference of a course (module docstring).

    Attributes
    ----------
    total_time : float
        The restriction's minimum (s), an upper bound of the true minimum: the report's
        denominator.
    lower_bound : float
        The relaxation's minimum (s), a lower bound of the true minimum (at the segment-time
        basin the starts found).
    gap_percent : float
        ``100 (total_time - lower_bound) / lower_bound``.
    segment_times : (S,) ndarray
        The restriction's segment times (s).
    intervals : int
        Thrust intervals per segment of the final grid.
    study : tuple of GridStudy
        The refinement: the time at each grid.
    starts : tuple of float
        The minimum time (s) each start reached at the coarsest grid.
    thrust : (S N, 3) ndarray
        Specific thrust (m/s²) on each interval; ``states`` (S N + 1, 6) ``(p, v)`` at the
        knots; ``t_knots`` (S N + 1,) their times (s).
    u_max, drag_rate, g : float
        The problem's data (m/s², 1/s, m/s²).
    """

    total_time: float
    lower_bound: float
    gap_percent: float
    segment_times: np.ndarray
    intervals: int
    study: tuple[GridStudy, ...]
    starts: tuple[float, ...]
    thrust: np.ndarray
    states: np.ndarray
    t_knots: np.ndarray
    u_max: float
    drag_rate: float
    g: float

    def __post_init__(self) -> None:
        for name in ("segment_times", "thrust", "states", "t_knots"):
            object.__setattr__(self, name, frozen(np.array(getattr(self, name), dtype=float)))
        object.__setattr__(
            self, "study", tuple(GridStudy(**r) if isinstance(r, dict) else r for r in self.study)
        )
        object.__setattr__(self, "starts", tuple(float(t) for t in self.starts))

    def to_dict(self) -> dict[str, Any]:
        """Plain Python values (JSON), the inverse of ``TimeOptimalReference(**d)``."""
        out: dict[str, Any] = {}
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if isinstance(v, np.ndarray):
                v = v.tolist()
            elif name == "study":
                v = [asdict(r) for r in v]
            elif name == "starts":
                v = list(v)
            out[name] = v
        return out

    @property
    def segment_end_times(self) -> np.ndarray:
        """Times (s) at which the path reaches each checkpoint's sphere."""
        return np.cumsum(self.segment_times)

    def sample(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at times ``t`` (s), exact (the drag's
        exponentials within an interval); held at the end after ``total_time``."""
        ts = np.clip(np.asarray(t, dtype=float), 0.0, self.total_time)
        k = np.clip(np.searchsorted(self.t_knots, ts, side="right") - 1, 0, len(self.thrust) - 1)
        tau = ts - self.t_knots[k]
        E, beta, gamma = interval_coefficients(tau, self.drag_rate)
        a0 = self.thrust[k] - self.g * _E3
        p0, v0 = self.states[k, :3], self.states[k, 3:]
        v = E[..., None] * v0 + beta[..., None] * a0
        p = p0 + beta[..., None] * v0 + gamma[..., None] * a0
        return p, v, a0 - self.drag_rate * v


def time_optimal_reference(
    start: ArrayLike,
    checkpoints: ArrayLike,
    radii: ArrayLike,
    *,
    u_max: float,
    g: float = 9.81,
    drag_rate: float = 0.0,
    volume: tuple[ArrayLike, ArrayLike] | None = None,
    grids: tuple[int, ...] = (4, 8, 32, 64, 128),
    bound_grid: int = 32,
    gap_target: float = 1e-3,
    n_random_starts: int = 1,
    rng: np.random.Generator | None = None,
    min_segment_time: float = 0.05,
) -> TimeOptimalReference:
    """The minimum time (s) of the stated problem (module docstring), with a lower bound.

    Parameters
    ----------
    start : (3,) array_like
        Start (m), at rest.
    checkpoints : (S, 3) array_like
        Checkpoints (m), in order.
    radii : float or (S,) array_like
        Sphere radius (m) of each checkpoint, > 0.
    u_max : float
        Largest specific thrust (m/s²), > g.
    g : float
        Gravity (m/s²).
    drag_rate : float
        Linear drag over mass (1/s), >= 0.
    volume : (lo, hi), optional
        A box (m) the path keeps inside.
    grids : tuple of int
        Thrust intervals per segment: the starts are solved on the first grid, then each
        further grid in turn from the previous one's times; grids of ``bound_grid``
        intervals or more (and the last) get their lower bound (the relaxation on that
        grid); the refinement stops at the first grid whose gap to its lower bound is at
        most ``gap_target`` (relative), or at the last grid.
    n_random_starts : int
        Starts besides the two deterministic ones (the cube planner's times and the
        rest-to-rest times), each the better start's times perturbed by ±25 %.
    rng : numpy.random.Generator, optional
        For the random starts (default: ``default_rng(0)``, so the result is reproducible).

    Raises
    ------
    ParameterError
        On malformed input.
    DomainError
        If ``u_max <= g`` or no start reaches a feasible time.
    """
    from rotorlab.planning.point_mass import plan_time_optimal, rest_to_rest_accel

    p0 = np.asarray(start, dtype=float).reshape(3)
    cps = np.atleast_2d(np.asarray(checkpoints, dtype=float))
    if cps.ndim != 2 or cps.shape[1] != 3 or cps.shape[0] < 1:
        raise ParameterError(f"checkpoints must be (S, 3) positions in m, got shape {cps.shape}.")
    S = cps.shape[0]
    r = np.broadcast_to(np.asarray(radii, dtype=float), (S,)).copy()
    if not np.all(r > 0.0):
        raise ParameterError(f"radii must be > 0 m, got {r.tolist()}.")
    if not u_max > g:
        raise DomainError(
            f"u_max = {u_max:g} m/s^2 must exceed g = {g:g} m/s^2: the vehicle cannot hover."
        )
    if not (math.isfinite(drag_rate) and drag_rate >= 0.0):
        raise ParameterError(f"drag_rate must be >= 0 1/s, got {drag_rate!r}.")
    grids = tuple(grids)
    if (
        len(grids) < 2
        or any(isinstance(v, bool) or not isinstance(v, int) or v < 1 for v in grids)
        or any(b <= a for a, b in itertools.pairwise(grids))
    ):
        raise ParameterError(
            f"grids must be at least two increasing integers >= 1 (intervals per segment), "
            f"got {grids!r}."
        )
    lo = hi = None
    if volume is not None:
        lo, hi = (np.asarray(v, dtype=float).reshape(3) for v in volume)
        if np.any(lo >= hi):
            raise ParameterError(f"volume needs lo < hi, got {lo.tolist()}, {hi.tolist()}.")
    prob = _Problem(p0, cps, r, float(u_max), float(g), float(drag_rate), lo, hi)
    rng = np.random.default_rng(0) if rng is None else rng

    # starts: the cube planner's times (drag-free, a little slow for safety), rest to rest
    starts: list[np.ndarray] = []
    try:
        cube = plan_time_optimal(p0, cps, r, u_max=u_max, g=g, intervals=4, volume=volume)
        starts.append(1.05 * np.asarray(cube.segment_times))
    except DomainError:
        pass
    prev, rest = p0, np.empty(S)
    for i in range(S):
        d = cps[i] - prev
        dist = float(np.linalg.norm(d))
        rest[i] = max(2.0 * math.sqrt(dist / (0.9 * rest_to_rest_accel(d, u_max, g))), 0.1)
        prev = cps[i]
    starts.append(rest)
    best0 = starts[0]
    for _ in range(n_random_starts):
        starts.append(best0 * rng.uniform(0.75, 1.25, size=S))

    mst = min_segment_time
    N = grids[0]
    results: list[tuple[float, np.ndarray]] = []
    for T0 in starts:
        try:
            T, _ = _min_time(prob, T0, N, relaxed=False, min_segment_time=mst)
            T, _ = _to_boundary(prob, T, N, relaxed=False)
        except DomainError:
            continue
        results.append((float(np.sum(T)), T))
    if not results:
        raise DomainError("no start reached a feasible time for the course.")
    start_times = tuple(t for t, _ in results)
    T = min(results, key=lambda tr: tr[0])[1]
    study: list[GridStudy] = []
    t_lo = None
    for N in grids[1:]:
        # from the previous grid's times, rescaled; on a grid that gets its lower bound, the
        # knots kept off the walls by the bulge (the path between them then keeps the box)
        bound = N >= bound_grid or N == grids[-1]
        T, _ = _to_boundary(prob, T, N, relaxed=False, bulge=bound)
        T, _ = _min_time(prob, T, N, relaxed=False, min_segment_time=mst, bulge=bound)
        T, fs = _to_boundary(prob, T, N, relaxed=False, bulge=bound)
        t_up = float(np.sum(T))
        t_lo: float | None = None
        if bound:
            Tl, _ = _min_time(prob, T, N, relaxed=True, min_segment_time=mst)
            Tl, _ = _to_boundary(prob, Tl, N, relaxed=True)
            t_lo = float(np.sum(Tl))
        study.append(GridStudy(N, t_up, t_lo))
        if t_lo is not None and (t_up - t_lo) <= gap_target * t_lo:
            break
    if not _path_in_box(prob, fs, T, N):  # pragma: no cover - bulge_bound guarantees it
        raise DomainError("the restriction's path leaves the box between its knots.")
    t_up = float(np.sum(T))
    assert t_lo is not None  # the last grid always gets its lower bound
    h = np.repeat(T / N, N)
    return TimeOptimalReference(
        total_time=t_up,
        lower_bound=t_lo,
        gap_percent=100.0 * (t_up - t_lo) / t_lo,
        segment_times=T,
        intervals=N,
        study=tuple(study),
        starts=start_times,
        thrust=fs.controls,
        states=fs.states,
        t_knots=np.concatenate([[0.0], np.cumsum(h)]),
        u_max=float(u_max),
        drag_rate=float(drag_rate),
        g=float(g),
    )


_MEMORY: dict[str, TimeOptimalReference] = {}


def _cache_file(key: str) -> Path | None:
    """``<rotorlab cache>/references/<key>.json`` (the directory of the compiled loops'
    cache, :func:`rotorlab.sim.compiled.cache_directory`), or None if not writable."""
    from rotorlab.sim.compiled import cache_directory

    loops = cache_directory()
    if loops is None:
        return None
    d = loops.parent / "references"
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return d / f"{key}.json"


def cached_time_optimal_reference(
    start: ArrayLike,
    checkpoints: ArrayLike,
    radii: ArrayLike,
    *,
    u_max: float,
    g: float = 9.81,
    drag_rate: float = 0.0,
    volume: tuple[ArrayLike, ArrayLike] | None = None,
) -> TimeOptimalReference:
    """:func:`time_optimal_reference` with its defaults, computed once per problem.

    Kept in memory and on disk (``references/`` beside the compiled loops' cache,
    ``ROTORLAB_CACHE_DIR``), keyed by a hash of the problem's numbers and
    :data:`SOLVER_VERSION`; a file that cannot be read is recomputed.
    """
    arrays = [
        np.asarray(start, dtype=float).ravel(),
        np.asarray(checkpoints, dtype=float).ravel(),
        np.broadcast_to(np.asarray(radii, dtype=float), (np.atleast_2d(checkpoints).shape[0],)),
        np.array([u_max, g, drag_rate], dtype=float),
    ]
    if volume is not None:
        arrays += [np.asarray(v, dtype=float).ravel() for v in volume]
    h = hashlib.sha256(f"time-optimal-reference/{SOLVER_VERSION}/{volume is None}".encode())
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    key = h.hexdigest()[:24]
    if key in _MEMORY:
        return _MEMORY[key]
    path = _cache_file(key)
    ref = None
    if path is not None and path.exists():
        try:
            ref = TimeOptimalReference(**json.loads(path.read_text()))
        except (OSError, ValueError, TypeError, KeyError):
            ref = None
    if ref is None:
        ref = time_optimal_reference(
            start, checkpoints, radii, u_max=u_max, g=g, drag_rate=drag_rate, volume=volume
        )
        if path is not None:
            try:
                with tempfile.NamedTemporaryFile(
                    "w", dir=path.parent, suffix=".tmp", delete=False
                ) as fh:
                    json.dump(ref.to_dict(), fh)
                os.replace(fh.name, path)
            except OSError:
                pass  # a read-only cache: keep the result in memory only
    _MEMORY[key] = ref
    return ref
