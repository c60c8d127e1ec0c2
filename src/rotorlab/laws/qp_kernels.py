"""A dense QP solver in numba, and the compiled MPC step (:class:`rotorlab.laws.MPC`).

The QP is DAQP's form (:class:`rotorlab.laws.qp_solvers.DAQPSolver`)::

    min 0.5 z' H z + f' z   s.t.   lower <= [z[:nb]; G z] <= upper

(``nb`` simple bounds, ``nb = nz`` for the MPC's condensed QP and 0 for the target QP;
then the general rows G). H, G are fixed: :func:`qp_data` precomputes everything that
depends on them only; a solve changes f and the bounds.

Algorithm: DAQP's dual active-set method (Arnström, Bemporad, Axehill, "A dual
active-set solver for embedded quadratic programming using recursive LDL' updates",
IEEE TAC 2022), i.e. a primal active-set method on the dual problem, with DAQP's
scaling, selection rules and tolerances:

- the constraint rows ``a_i`` are scaled to unit length in the metric of ``H^-1``
  (``s_i = 1 / sqrt(a_i' H^-1 a_i)``; rows of length < ``zero_tol`` are ignored, as
  DAQP does), so ``primal_tol`` bounds the scaled violation ``s_i (a_i' z - b_i)``;
- for a working set W (each member at its upper or lower bound) the constrained
  stationary point (CSP) is ``z = z0 - sum_W lam_i s_i H^-1 a_i`` with ``z0 = -H^-1 f``
  and ``M_WW lam = s_W a_W' z0 - s_W b_W``, ``M = [s_i s_j a_i' H^-1 a_j]`` (the dual
  Hessian, precomputed for all pairs), solved by an LDL' factorization of ``M_WW``
  that is extended by one row when a constraint is added and recomputed from the
  removed position on when one is removed;
- if the CSP's multipliers have a wrong sign (``lam < -dual_tol`` at an upper bound,
  ``> dual_tol`` at a lower one) the dual iterate moves toward them until the first
  one reaches zero, and that constraint leaves W; otherwise the most violated
  constraint (scaled violation above ``primal_tol``) enters W, or the CSP is optimal;
- a constraint linearly dependent on W (LDL' pivot below ``zero_tol``, or W already
  has nz members) gives a direction of the dual along which the dual objective
  decreases without bound unless a multiplier of W reaches zero first: then that one
  leaves W, else the QP is infeasible.

The answer is a KKT point to those tolerances: primal feasible to ``primal_tol``
(scaled), dual feasible to ``dual_tol``, stationarity and complementarity exact up to
round-off (z is computed from the final working set's multipliers, as DAQP computes
it; then the variables at active simple bounds are set to those bounds exactly, which
:class:`~rotorlab.laws.MPC` also does to DAQP's answer). H is positive definite, so
the optimum is unique and the solver agrees with DAQP to its tolerances whatever path
either takes. The warm start is a working set (the signs of the previous solve's
multipliers): its members enter W with unit multipliers (as DAQP's
``activate_constraints``); a member that would make W singular is left out (DAQP
reports "overdetermined initial active set"; a working set that a solve returned never
is one). Exit codes are DAQP's: 1 optimal, -1 infeasible, -4 iteration limit (-2: a
working set found numerically singular after a removal, not expected). DAQP's cycling
detection (no progress of the dual objective) is not reproduced: the iteration limit
ends such a solve.

The workspace of a solve (:func:`qp_workspace`) is allocated by the caller, once per
batch call of a kernel (the target and soft QPs allocate theirs when they are solved).
Precomputation (:func:`qp_data`) is NumPy; the solve is numba.

:func:`mpc_step` is :meth:`rotorlab.laws.MPC.step` over a batch (the role ``step(p, S,
X, R, U)`` of :mod:`rotorlab.sim.kernels`): the target (with its constrained QP), the
QP vectors, the solve warm-started from the working set held in the state, the
command, and the fallbacks (the soft QP, then the saturated terminal LQR). The data
tuple is built by :meth:`rotorlab.laws.MPC.compiled_kernel`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from rotorlab.laws.qp_solvers import QP_INFINITY
from rotorlab.sim.compiled import NUMBA_CACHE

__all__ = [
    "EXIT_INFEASIBLE",
    "EXIT_ITERLIMIT",
    "EXIT_OPTIMAL",
    "mpc_no_estimate",
    "mpc_step",
    "qp_data",
    "qp_solve",
    "qp_workspace",
]

EXIT_OPTIMAL = 1
EXIT_INFEASIBLE = -1
EXIT_ITERLIMIT = -4

_jit = njit(cache=NUMBA_CACHE, error_model="numpy")


def _frozen(a: Any, dtype: Any = float) -> np.ndarray:
    out = np.array(a, dtype=dtype, order="C")
    out.setflags(write=False)
    return out


# ---------------------------------------------------------------- the QP


def qp_data(
    H: np.ndarray,
    G: np.ndarray,
    *,
    simple: bool = True,
    primal_tol: float = 1e-9,
    dual_tol: float = 1e-12,
    zero_tol: float = 1e-11,
    iter_limit: int = 1000,
) -> tuple[Any, ...]:
    """The solver's data for ``min 0.5 z'Hz + f'z``, ``lower <= [z; G z] <= upper``.

    Parameters
    ----------
    H : (nz, nz) ndarray
        Symmetric positive definite (raises numpy.linalg.LinAlgError otherwise).
    G : (r, nz) ndarray
        General rows (may have zero rows).
    simple : bool
        True: the first nz constraints are simple bounds on z (DAQP's form with
        ``len(upper) = nz + r``); False: all constraints are the rows of G
        (``len(upper) = r``).
    primal_tol, dual_tol, zero_tol, iter_limit
        DAQP's settings of the same names.

    Returns
    -------
    tuple
        ``(L, HAs, Ms, s, G, nb, primal_tol, dual_tol, zero_tol, iter_limit)``: the
        Cholesky factor ``H = L L'``, the scaled columns ``s_i H^-1 a_i`` (nz, ncon),
        the scaled dual Hessian (ncon, ncon), the scaling ``s`` (0 for ignored rows),
        G, the number of simple bounds and the settings.
    """
    H = np.asarray(H, dtype=float)
    H = 0.5 * (H + H.T)
    nz = H.shape[0]
    G = np.asarray(G, dtype=float).reshape(-1, nz)
    nb = nz if simple else 0
    A = np.vstack([np.eye(nz), G]) if simple else G
    L = np.linalg.cholesky(H)
    HA = np.linalg.solve(L.T, np.linalg.solve(L, A.T))  # H^-1 A' (nz, ncon)
    Mg = A @ HA
    Mg = 0.5 * (Mg + Mg.T)
    diag = np.diag(Mg).copy()
    s = np.where(diag >= zero_tol, 1.0 / np.sqrt(np.maximum(diag, zero_tol)), 0.0)
    Ms = Mg * s[:, None] * s[None, :]
    HAs = HA * s[None, :]
    return (
        _frozen(L),
        _frozen(HAs),
        _frozen(Ms),
        _frozen(s),
        _frozen(G),
        int(nb),
        float(primal_tol),
        float(dual_tol),
        float(zero_tol),
        int(iter_limit),
    )


@_jit
def qp_workspace(nz, ncon):  # type: ignore[no-untyped-def]
    """Scratch arrays of a solve of a QP with nz variables and ncon constraints."""
    nmax = min(nz, ncon) + 1
    return (
        np.empty(nz),  # z0 = -H^-1 f
        np.empty(ncon),  # s_i a_i' z0
        np.zeros(ncon, dtype=np.int64),  # sense: 0 inactive, 1 upper, -1 lower
        np.empty(nmax, dtype=np.int64),  # W: the working set, in order
        np.empty(nmax),  # lam: the dual iterate on W (scaled, signed)
        np.empty(nmax),  # lam*: the CSP's multipliers (or the singular direction)
        np.zeros((nmax, nmax)),  # L of M_WW = L D L' (unit lower; row k holds l_k)
        np.empty(nmax),  # D
        np.empty(nmax),  # right-hand side / forward substitution
    )


@_jit
def _ldl_append(Ms, W, k, Lf, Df, zero_tol, nz):  # type: ignore[no-untyped-def]
    """Row k of the LDL' of M_WW (rows < k valid); False if the new pivot is singular."""
    j = W[k]
    for a in range(k):
        acc = Ms[W[a], j]
        for b in range(a):
            acc -= Lf[a, b] * Lf[k, b]
        Lf[k, a] = acc
    d = Ms[j, j]
    for a in range(k):
        la = Lf[k, a] / Df[a]
        d -= (la * Df[a]) * la
        Lf[k, a] = la
    Lf[k, k] = 1.0
    if d < zero_tol or k >= nz:
        Df[k] = 0.0
        return False
    Df[k] = d
    return True


@_jit
def _csp(Lf, Df, rhs, n, out):  # type: ignore[no-untyped-def]
    """``out = M_WW^-1 rhs`` from the LDL' factors (first n rows)."""
    for a in range(n):
        acc = rhs[a]
        for b in range(a):
            acc -= Lf[a, b] * rhs[b]
        rhs[a] = acc
    for a in range(n):
        rhs[a] = rhs[a] / Df[a]
    for a in range(n - 1, -1, -1):
        acc = rhs[a]
        for b in range(a + 1, n):
            acc -= Lf[b, a] * out[b]
        out[a] = acc


@_jit
def _remove(W, lam, nW, pos, sense, Ms, Lf, Df, zero_tol, nz):  # type: ignore[no-untyped-def]
    """Remove W[pos]; refactor from pos on. Returns (nW, index of a singular pivot or -1)."""
    sense[W[pos]] = 0
    for k in range(pos, nW - 1):
        W[k] = W[k + 1]
        lam[k] = lam[k + 1]
    nW -= 1
    for k in range(pos, nW):
        if not _ldl_append(Ms, W, k, Lf, Df, zero_tol, nz):
            return nW, k
    return nW, -1


@_jit
def qp_solve(qp, f, upper, lower, act, z, lam_out, ws):  # type: ignore[no-untyped-def]
    """Solve the QP of ``qp`` (:func:`qp_data`); returns ``(exit code, iterations)``.

    ``act`` (ncon,) the warm working set (+1 upper, -1 lower, 0 free), overwritten with
    the final one; ``z`` (nz,) the solution; ``lam_out`` (ncon,) the multipliers of the
    constraints as given (DAQP's ``lam``: > 0 at an upper bound, < 0 at a lower one).
    ``ws`` from :func:`qp_workspace`.
    """
    L, HAs, Ms, sc, G, nb, primal_tol, dual_tol, zero_tol, iter_limit = qp
    z0, q, sense, W, lam, lams, Lf, Df, rhs = ws
    nz = L.shape[0]
    ncon = sc.shape[0]
    for i in range(ncon):
        sense[i] = 0
        lam_out[i] = 0.0
    for i in range(ncon):
        if upper[i] - lower[i] < -primal_tol:  # trivially infeasible (DAQP's check)
            for a in range(nz):
                z[a] = np.nan
            return EXIT_INFEASIBLE, 0
    # z0 = -H^-1 f by the Cholesky factor
    for a in range(nz):
        acc = -f[a]
        for b in range(a):
            acc -= L[a, b] * z0[b]
        z0[a] = acc / L[a, a]
    for a in range(nz - 1, -1, -1):
        acc = z0[a]
        for b in range(a + 1, nz):
            acc -= L[b, a] * z0[b]
        z0[a] = acc / L[a, a]
    for i in range(ncon):
        if i < nb:
            v = z0[i]
        else:
            v = 0.0
            for b in range(nz):
                v += G[i - nb, b] * z0[b]
        q[i] = sc[i] * v
    # warm start: the given working set, unit multipliers, in index order
    nW = 0
    for i in range(ncon):
        sd = act[i]
        if sd == 0 or sc[i] == 0.0:
            continue
        if (sd > 0 and not math.isfinite(upper[i])) or (sd < 0 and not math.isfinite(lower[i])):
            continue
        if nW >= nz:
            break
        W[nW] = i
        if _ldl_append(Ms, W, nW, Lf, Df, zero_tol, nz):
            sense[i] = 1 if sd > 0 else -1
            lam[nW] = 1.0 if sd > 0 else -1.0
            nW += 1
    sing = -1
    status = EXIT_ITERLIMIT
    it = 0
    while it < iter_limit:
        it += 1
        if sing < 0:
            # the CSP of W
            for k in range(nW):
                i = W[k]
                b = sc[i] * (upper[i] if sense[i] > 0 else lower[i])
                rhs[k] = q[i] - b
            _csp(Lf, Df, rhs, nW, lams)
            rm = -1
            alpha = np.inf
            for k in range(nW):
                if sense[W[k]] < 0:
                    if lams[k] < dual_tol:
                        continue
                elif lams[k] > -dual_tol:
                    continue
                cand = -lam[k] / (lams[k] - lam[k])
                if cand < alpha:
                    alpha = cand
                    rm = k
            if rm >= 0:
                for k in range(nW):
                    lam[k] = lam[k] + alpha * (lams[k] - lam[k])
                nW, sing = _remove(W, lam, nW, rm, sense, Ms, Lf, Df, zero_tol, nz)
                if sing >= 0 and sing != nW - 1:
                    return -2, it  # numerically singular working set (not expected)
                continue
            for k in range(nW):
                lam[k] = lams[k]
            # the most violated constraint (scaled), DAQP's order and rule
            add = -1
            up = True
            min_val = -primal_tol
            for i in range(ncon):
                if sense[i] != 0 or sc[i] == 0.0:
                    continue
                y = q[i]
                for k in range(nW):
                    y -= Ms[i, W[k]] * lam[k]
                du = sc[i] * upper[i] - y
                dl = -(sc[i] * lower[i] - y)
                if du < min_val:
                    add = i
                    up = True
                    min_val = du
                elif dl < min_val:
                    add = i
                    up = False
                    min_val = dl
            if add < 0:
                status = EXIT_OPTIMAL
                break
            sense[add] = 1 if up else -1
            W[nW] = add
            lam[nW] = 0.0
            if not _ldl_append(Ms, W, nW, Lf, Df, zero_tol, nz):
                sing = nW
            nW += 1
        else:
            # W[sing] (the last) depends on the others: p = (-L'^-1 l, 1), flipped at a
            # lower bound; the first multiplier of W to reach zero along p leaves W
            s = sing
            for a in range(s - 1, -1, -1):
                acc = -Lf[s, a]
                for b in range(a + 1, s):
                    acc -= lams[b] * Lf[b, a]
                lams[a] = acc
            lams[s] = 1.0
            if sense[W[s]] < 0:
                for a in range(s + 1):
                    lams[a] = -lams[a]
            rm = -1
            alpha = np.inf
            for k in range(s + 1):
                if sense[W[k]] < 0:
                    if lams[k] < dual_tol:
                        continue
                elif lams[k] > -dual_tol:
                    continue
                cand = -lam[k] / lams[k]
                if cand < alpha:
                    alpha = cand
                    rm = k
            if rm < 0:
                status = EXIT_INFEASIBLE
                break
            for k in range(s + 1):
                lam[k] = lam[k] + alpha * lams[k]
            nW, sing = _remove(W, lam, nW, rm, sense, Ms, Lf, Df, zero_tol, nz)
            if sing >= 0 and sing != nW - 1:
                return -2, it
    # the primal point of the last dual iterate (the CSP when optimal), with the active
    # simple bounds exact (MPC's _at_bounds does the same to DAQP's answer)
    for a in range(nz):
        z[a] = z0[a]
    for k in range(nW):
        i = W[k]
        lk = lam[k]
        for a in range(nz):
            z[a] -= lk * HAs[a, i]
        lam_out[i] = lk * sc[i]
    if status == EXIT_OPTIMAL:
        for k in range(nW):
            i = W[k]
            if i < nb:
                z[i] = upper[i] if sense[i] > 0 else lower[i]
    for i in range(ncon):
        act[i] = sense[i] if status == EXIT_OPTIMAL else 0
    return status, it


# ---------------------------------------------------------------- the MPC step


@_jit
def _in_range(a):  # type: ignore[no-untyped-def]
    """Every entry finite and below QP_INFINITY (1e30) in magnitude (laws.mpc._in_range)."""
    for v in a:
        if not (v < QP_INFINITY and v > -QP_INFINITY):
            return False
    return True


@_jit
def _maximum(a, b):  # type: ignore[no-untyped-def]
    """``np.maximum`` of two numbers (NaN propagates)."""
    if a != a or b != b:
        return np.nan
    return a if a >= b else b


@_jit
def _minimum(a, b):  # type: ignore[no-untyped-def]
    """``np.minimum`` of two numbers (NaN propagates)."""
    if a != a or b != b:
        return np.nan
    return a if a <= b else b


@_jit
def _target(p, r, x, zt):  # type: ignore[no-untyped-def]
    """``MPC.target``: ``zt = (x_r, u_r)`` for the reference r (and d = x[n:])."""
    tg = p[4]
    Zy, y_eq, Zd, lo, hi, Fz, fz = tg[0], tg[1], tg[2], tg[3], tg[4], tg[5], tg[6]
    qpt, Ft, Ep, Bd, Cdt, Ct, Z = tg[7], tg[8], tg[9], tg[10], tg[11], tg[12], tg[13]
    n, nd = p[12], p[13]
    nt = Zy.shape[0]
    q = Zy.shape[1]
    rd = np.empty(q)
    for a in range(q):
        rd[a] = r[a] - y_eq[a]
    for j in range(nt):
        acc = 0.0
        for a in range(q):
            acc += Zy[j, a] * rd[a]
        zt[j] = acc
    if nd > 0:
        for j in range(nt):
            acc = 0.0
            for a in range(nd):
                acc += Zd[j, a] * x[n + a]
            zt[j] = zt[j] + acc
    tol = 1e-9
    ok = True
    for j in range(nt):
        if zt[j] < lo[j] - tol or zt[j] > hi[j] + tol:
            ok = False
    for j in range(fz.shape[0]):
        acc = 0.0
        for a in range(nt):
            acc += Fz[j, a] * zt[a]
        if acc > fz[j] + tol:
            ok = False
    if ok:
        return
    # TargetSelection.constrained: the small QP on the steady states zp + Z w
    zp = np.zeros(nt)
    rr = np.empty(q)
    for a in range(q):
        rr[a] = rd[a]
    if nd > 0:
        bd = np.empty(n)
        for j in range(n):
            acc = 0.0
            for a in range(nd):
                acc += Bd[j, a] * x[n + a]
            bd[j] = acc
        for j in range(nt):
            acc = 0.0
            for a in range(n):
                acc += Ep[j, a] * bd[a]
            zp[j] = acc
        for j in range(q):
            acc = 0.0
            for a in range(nd):
                acc += Cdt[j, a] * x[n + a]
            rr[j] = rr[j] - acc
        for j in range(q):
            acc = 0.0
            for a in range(nt):
                acc += Ct[j, a] * zp[a]
            rr[j] = rr[j] - acc
    nw = Z.shape[1]
    nr = fz.shape[0]
    ft = np.empty(nw)
    for j in range(nw):
        acc = 0.0
        for a in range(q):
            acc += Ft[j, a] * rr[a]
        ft[j] = acc
    upper = np.empty(nt + nr)
    lower = np.empty(nt + nr)
    for j in range(nt):
        upper[j] = hi[j] - zp[j]
        lower[j] = lo[j] - zp[j]
    for j in range(nr):
        acc = 0.0
        for a in range(nt):
            acc += Fz[j, a] * zp[a]
        upper[nt + j] = fz[j] - acc
        lower[nt + j] = -np.inf
    act = np.zeros(nt + nr)
    w = np.empty(nw)
    lam = np.empty(nt + nr)
    tws = qp_workspace(nw, nt + nr)
    flag, _ = qp_solve(qpt, ft, upper, lower, act, w, lam, tws)
    if flag > 0:
        for j in range(nt):
            acc = 0.0
            for a in range(nw):
                acc += Z[j, a] * w[a]
            zt[j] = zp[j] + acc


@_jit
def _offset(p, zt, off):  # type: ignore[no-untyped-def]
    """``MPC._offset``: ``Mr (x_r, u_r) + c - Mxu[:, :n] x_eq``."""
    Mr, c, mxeq = p[1], p[2], p[3]
    nt = zt.shape[0]
    for j in range(off.shape[0]):
        acc = 0.0
        for a in range(nt):
            acc += Mr[j, a] * zt[a]
        off[j] = (acc + c[j]) - mxeq[j]


@_jit
def _fallback(p, x, zt, up, u):  # type: ignore[no-untyped-def]
    """``MPC._fallback``: the soft QP (cold), else the saturated terminal LQR; ``u`` the move."""
    n, m = p[12], p[11]
    x_eq = p[6]
    has_soft = p[8]
    nt = n + m
    dx0 = np.empty(n)
    for a in range(n):
        dx0[a] = (x[a] - x_eq[a]) - zt[a]
    if has_soft:
        soft = p[9]
        qps, Msoft, cs, cuts, pre_s, Tus0 = soft[0], soft[1], soft[2], soft[3], soft[4], soft[5]
        ntheta = 2 * n + 2 * m
        theta = np.empty(ntheta)
        for a in range(n):
            theta[a] = dx0[a]
        for a in range(nt):
            theta[n + a] = zt[a]
        for a in range(m):
            theta[n + nt + a] = up[a]
        nv = cs.shape[0]
        v = np.empty(nv)
        for j in range(nv):
            acc = 0.0
            for a in range(ntheta):
                acc += Msoft[j, a] * theta[a]
            v[j] = acc + cs[j]
        ca, cb, cc = cuts
        nzs = ca
        ncs = cb - ca
        act = np.zeros(ncs)
        zs = np.empty(nzs)
        lam = np.empty(ncs)
        flag, _ = qp_solve(qps, v[:ca], v[ca:cb], v[cb:cc], act, zs, lam, qp_workspace(nzs, ncs))
        if flag > 0:
            for j in range(m):
                u[j] = zs[j] + zt[n + j]
            if pre_s:
                for j in range(m):
                    acc = 0.0
                    for a in range(n):
                        acc += Tus0[j, a] * dx0[a]
                    u[j] = u[j] + acc
            return
    lq = p[10]
    K, u_min, u_max, du_min, du_max = lq[0], lq[1], lq[2], lq[3], lq[4]
    for j in range(m):
        lo = _maximum(u_min[j], up[j] + du_min[j])
        hi = _minimum(u_max[j], up[j] + du_max[j])
        lo = _minimum(lo, hi)
        acc = 0.0
        for a in range(n):
            acc += K[j, a] * dx0[a]
        v1 = _minimum(_maximum(zt[n + j] - acc, lo), hi)
        u[j] = _minimum(_maximum(v1, u_min[j]), u_max[j])


@_jit
def mpc_step(p, S, X, R, U):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.MPC` ``step`` over a batch (one QP per row).

    ``p`` from :meth:`rotorlab.laws.MPC.compiled_kernel`; ``S`` (N, ns) holds per row
    ``[u_prev (m) | warm (1) | working set (ncon) | cached (1) | r (q) | x_r (n) |
    u_r (m) | offset (nv)]`` (the target cache: without a disturbance model the target
    and the offset are recomputed only when r changes).
    """
    Mxu = p[0]
    qp, Tu0, pre, u_eq, has_ueq = p[5], p[7], p[14], p[15], p[16]
    m, n, nd = p[11], p[12], p[13]
    cuts = p[17]
    ca, cb, cc = cuts
    nz = ca
    ncon = cb - ca
    nv = cc
    nt = n + m
    q = R.shape[1]
    nin = n + nd
    o_w = m
    o_act = m + 1
    o_c = o_act + ncon
    o_r = o_c + 1
    o_z = o_r + q
    o_off = o_z + nt
    ws = qp_workspace(nz, ncon)
    zt = np.empty(nt)
    off = np.empty(nv)
    w = np.empty(nin + m)
    v = np.empty(nv)
    act = np.empty(ncon)
    z = np.empty(nz)
    lam = np.empty(ncon)
    u = np.empty(m)
    for i in range(S.shape[0]):
        Si = S[i]
        x = X[i]
        r = R[i]
        # a NaN, inf or 1e30-sized x, u_prev or (new) r solves no QP: the command is NaN
        # and the row's state is kept, as MPC.step does (fallback "non-finite")
        for a in range(nin):
            w[a] = x[a]
        for a in range(m):
            w[nin + a] = Si[a]
        if not _in_range(w):
            for j in range(m):
                U[i, j] = np.nan
            continue
        cached = False
        if nd == 0 and Si[o_c] != 0.0:
            cached = True
            for a in range(q):
                if Si[o_r + a] != r[a]:
                    cached = False
        if cached:
            for a in range(nt):
                zt[a] = Si[o_z + a]
            for a in range(nv):
                off[a] = Si[o_off + a]
        else:
            if not _in_range(r):
                for j in range(m):
                    U[i, j] = np.nan
                continue
            _target(p, r, x, zt)
            _offset(p, zt, off)
            if nd == 0:
                Si[o_c] = 1.0
                for a in range(q):
                    Si[o_r + a] = r[a]
                for a in range(nt):
                    Si[o_z + a] = zt[a]
                for a in range(nv):
                    Si[o_off + a] = off[a]
        # v = Mxu (x, u_prev) + offset
        for j in range(nv):
            acc = 0.0
            for a in range(nin + m):
                acc += Mxu[j, a] * w[a]
            v[j] = acc + off[j]
        warm = Si[o_w] != 0.0
        for a in range(ncon):
            act[a] = Si[o_act + a] if warm else 0.0
        flag, _ = qp_solve(qp, v[:ca], v[ca:cb], v[cb:cc], act, z, lam, ws)
        if flag > 0:
            for j in range(m):
                u[j] = z[j] + zt[n + j]
            if pre:
                for j in range(m):
                    acc = 0.0
                    for a in range(n):
                        acc += Tu0[j, a] * ((x[a] - p[6][a]) - zt[a])
                    u[j] = u[j] + acc
            Si[o_w] = 1.0
            for a in range(ncon):
                Si[o_act + a] = act[a]
        else:
            _fallback(p, x, zt, Si[:m], u)
            Si[o_w] = 0.0
            for a in range(ncon):
                Si[o_act + a] = 0.0
        for j in range(m):
            Si[j] = u[j]
            U[i, j] = u[j] + u_eq[j] if has_ueq else u[j]


@_jit
def mpc_no_estimate(p, S, E):  # type: ignore[no-untyped-def]
    """The MPC records no estimate (width 0)."""
    return
