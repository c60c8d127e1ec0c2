"""Compiled kernels of reference 003's cascade: :class:`~rotorlab.laws.ESSPC` (outer),
:class:`~rotorlab.laws.NonlinearHinfAttitude` (inner) and
:class:`~rotorlab.laws.PositionAttitudeCascade` (their multi-rate composition).

Roles of :mod:`rotorlab.sim.kernels` (``step(p, S, Y, R, U)``, rows in run order). Each
function is the NumPy law's ``step`` for one row with the same expressions in the same
order; the small linear solves (``W_η`` 3x3, the E-SSPC move Hessians up to 10x10) are
Gaussian elimination with partial pivoting, as LAPACK's ``gesv`` does them, so a
compiled run equals its NumPy run to round-off. The cascade's composition is the
template :data:`CASCADE_STEP` (``{c0}`` the outer law, ``{c1}`` the inner one).

Data tuples (built by the laws' ``compiled_kernel``):

- ``hinf_attitude_step``: ``(Ixx, Iyy, Izz, kd_ratio, kp_ratio, omega_u, dt)``; state
  the attitude-error integral ε (N, 3).
- ``esspc_step``: ``(mass, g, dt, GQG_z, GQP_z, Rbar_z, GQG_xy, GQP_xy, Rbar_xy,
  thrust_min, thrust_max, max_tilt)``; state the position-error integrals (N, 3).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rotorlab.laws.kernels import _clip
from rotorlab.sim.compiled import NUMBA_CACHE

__all__ = ["CASCADE_STEP", "esspc_step", "hinf_attitude_step", "solve_small"]

_jit = njit(cache=NUMBA_CACHE, error_model="numpy")


@_jit
def solve_small(A, B, X, LU, piv):  # type: ignore[no-untyped-def]
    """``X = A⁻¹ B`` (``A`` (n, n), ``B`` and ``X`` (n, k)) by LU with partial pivoting.

    ``LU`` (n, n) and ``piv`` (n,) int64 are work space. The pivot is the entry of largest
    magnitude in the column (LAPACK's ``getrf`` rule); a NaN propagates to ``X``.
    """
    n = A.shape[0]
    k = B.shape[1]
    for i in range(n):
        piv[i] = i
        for j in range(n):
            LU[i, j] = A[i, j]
        for j in range(k):
            X[i, j] = B[i, j]
    for c in range(n):
        best = c
        big = abs(LU[c, c])
        for i in range(c + 1, n):
            v = abs(LU[i, c])
            if v > big:
                big = v
                best = i
        if best != c:
            for j in range(n):
                tmp = LU[c, j]
                LU[c, j] = LU[best, j]
                LU[best, j] = tmp
            for j in range(k):
                tmp = X[c, j]
                X[c, j] = X[best, j]
                X[best, j] = tmp
        d = LU[c, c]
        for i in range(c + 1, n):
            f = LU[i, c] / d
            LU[i, c] = f
            for j in range(c + 1, n):
                LU[i, j] = LU[i, j] - f * LU[c, j]
            for j in range(k):
                X[i, j] = X[i, j] - f * X[c, j]
    for c in range(n - 1, -1, -1):
        d = LU[c, c]
        for j in range(k):
            acc = X[c, j]
            for a in range(c + 1, n):
                acc -= LU[c, a] * X[a, j]
            X[c, j] = acc / d


# ---------------------------------------------------------------- NonlinearHinfAttitude


@_jit
def _hinf_row(p, s, y, r, u, W, M, C, B, X, LU, piv):  # type: ignore[no-untyped-def]
    """``NonlinearHinfAttitude.step`` for one row: ``u`` the body torques, ``s`` (ε) updated."""
    ixx, iyy, izz, a, b, omega_u, dt = p
    phi, theta = y[6], y[7]
    sph, cph = np.sin(phi), np.cos(phi)
    sth, cth = np.sin(theta), np.cos(theta)
    # W_η (Quadrotor6DOF.rate_matrix)
    for i in range(3):
        for j in range(3):
            W[i, j] = 0.0
    W[0, 0] = 1.0
    W[0, 2] = -sth
    W[1, 1] = cph
    W[1, 2] = cth * sph
    W[2, 1] = -sph
    W[2, 2] = cth * cph
    for i in range(3):
        B[i, 0] = y[9 + i]
    solve_small(W, B, X, LU, piv)
    dph, dth, dps = X[0, 0], X[1, 0], X[2, 0]  # η̇ = W⁻¹ ω
    e0 = y[6] - r[0]
    e1 = y[7] - r[1]
    e2 = np.remainder((y[8] - r[2]) + np.pi, 2.0 * np.pi) - np.pi
    # M(η) (Quadrotor6DOF.inertia_matrix)
    M[0, 0] = ixx
    M[0, 1] = 0.0
    M[1, 0] = 0.0
    M[0, 2] = -ixx * sth
    M[2, 0] = M[0, 2]
    M[1, 1] = iyy * cph**2 + izz * sph**2
    M[1, 2] = (iyy - izz) * cph * sph * cth
    M[2, 1] = M[1, 2]
    M[2, 2] = ixx * sth**2 + iyy * sph**2 * cth**2 + izz * cph**2 * cth**2
    # C(η, η̇) (Quadrotor6DOF.coriolis_matrix)
    dyz = iyy - izz
    s2, c2 = sph**2, cph**2
    cs = cph * sph
    C[0, 0] = 0.0
    C[0, 1] = dyz * (dth * cs + dps * s2 * cth) - dyz * dps * c2 * cth - ixx * dps * cth
    C[0, 2] = -dyz * dps * cs * cth**2
    C[1, 0] = -dyz * (dth * cs + dps * s2 * cth) + dyz * dps * c2 * cth + ixx * dps * cth
    C[1, 1] = -dyz * dph * cs
    C[1, 2] = (-ixx + iyy * s2 + izz * c2) * dps * sth * cth
    C[2, 0] = dyz * dps * cth**2 * cs - ixx * dth * cth
    C[2, 1] = (
        -dyz * (dth * cs * sth + dph * s2 * cth)
        + dyz * dph * c2 * cth
        + (ixx - iyy * s2 - izz * c2) * dps * sth * cth
    )
    C[2, 2] = dyz * dph * cth**2 * cs + (ixx - iyy * s2 - izz * c2) * dth * cth * sth
    # τ_η = C (η̇ - v) - M (a ė + b e) - v / ωu²  with ė = η̇, v = ė + a e + b ε
    ed = (dph, dth, dps)
    ee = (e0, e1, e2)
    w2 = omega_u**2
    for i in range(3):
        acc_c = 0.0
        acc_m = 0.0
        for j in range(3):
            vj = ed[j] + a * ee[j] + b * s[j]
            acc_c += C[i, j] * (ed[j] - vj)
            acc_m += M[i, j] * (a * ed[j] + b * ee[j])
        vi = ed[i] + a * ee[i] + b * s[i]
        B[i, 0] = acc_c - acc_m - vi / w2
    # τ = W⁻ᵀ τ_η
    for i in range(3):
        for j in range(3):
            M[i, j] = W[j, i]
    solve_small(M, B, X, LU, piv)
    for i in range(3):
        u[i] = X[i, 0]
    s[0] = s[0] + dt * e0
    s[1] = s[1] + dt * e1
    s[2] = s[2] + dt * e2


@_jit
def hinf_attitude_step(p, S, Y, R, U):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.NonlinearHinfAttitude` ``step`` over the batch (``S`` = ε)."""
    W = np.empty((3, 3))
    M = np.empty((3, 3))
    C = np.empty((3, 3))
    B = np.empty((3, 1))
    X = np.empty((3, 1))
    LU = np.empty((3, 3))
    piv = np.empty(3, dtype=np.int64)
    for i in range(S.shape[0]):
        _hinf_row(p, S[i], Y[i], R[i], U[i], W, M, C, B, X, LU, piv)


# ---------------------------------------------------------------- ESSPC


@_jit
def _first_move(GQG, GQP, Rbar, m, b, x, out, H, F, K, LU, piv):  # type: ignore[no-untyped-def]
    """``out = K x`` with ``K`` the first ``m`` rows of ``(b² GQG + R̄)⁻¹ b GQP`` (``_gain``)."""
    nU = GQG.shape[0]
    nx = GQP.shape[1]
    bb = b * b
    for i in range(nU):
        for j in range(nU):
            H[i, j] = bb * GQG[i, j] + Rbar[i, j]
        for j in range(nx):
            F[i, j] = b * GQP[i, j]
    solve_small(H, F, K, LU, piv)
    for i in range(m):
        acc = 0.0
        for j in range(nx):
            acc += K[i, j] * x[j]
        out[i] = acc


@_jit
def esspc_step(p, S, Y, R, U):  # type: ignore[no-untyped-def]
    """:class:`~rotorlab.laws.ESSPC` ``step`` (unconstrained) over the batch (``S`` = ∫e)."""
    mass, g, dt = p[0], p[1], p[2]
    GQGz, GQPz, Rz = p[3], p[4], p[5]
    GQGxy, GQPxy, Rxy = p[6], p[7], p[8]
    tmin, tmax, max_tilt = p[9], p[10], p[11]
    nz, nxy = GQGz.shape[0], GQGxy.shape[0]
    Hz = np.empty((nz, nz))
    Fz = np.empty((nz, 3))
    Kz = np.empty((nz, 3))
    LUz = np.empty((nz, nz))
    pz = np.empty(nz, dtype=np.int64)
    Hxy = np.empty((nxy, nxy))
    Fxy = np.empty((nxy, 6))
    Kxy = np.empty((nxy, 6))
    LUxy = np.empty((nxy, nxy))
    pxy = np.empty(nxy, dtype=np.int64)
    xz = np.empty(3)
    xxy = np.empty(6)
    vz = np.empty(1)
    vxy = np.empty(2)
    smax = math.sin(max_tilt)
    for i in range(S.shape[0]):
        y = Y[i]
        r = R[i]
        s = S[i]
        e0, e1, e2 = y[0] - r[0], y[1] - r[1], y[2] - r[2]
        d0, d1, d2 = y[3] - r[3], y[4] - r[4], y[5] - r[5]
        U1r = mass * (r[8] + g)
        uxr = r[6] * mass / U1r
        uyr = r[7] * mass / U1r
        xz[0], xz[1], xz[2] = e2, d2, s[2]
        bz = dt * (np.cos(y[7]) * np.cos(y[6])) / mass
        _first_move(GQGz, GQPz, Rz, 1, bz, xz, vz, Hz, Fz, Kz, LUz, pz)
        U1 = _clip(U1r - vz[0], tmin, tmax)
        xxy[0], xxy[1], xxy[2] = e0, d0, s[0]
        xxy[3], xxy[4], xxy[5] = e1, d1, s[1]
        bxy = dt * U1 / mass
        _first_move(GQGxy, GQPxy, Rxy, 2, bxy, xxy, vxy, Hxy, Fxy, Kxy, LUxy, pxy)
        # tilt_references(uxr + ũx, uyr + ũy, ψ, max_tilt)
        ux = uxr + -vxy[0]
        uy = uyr + -vxy[1]
        norm = math.hypot(ux, uy)
        if norm > smax:
            scale = smax / max(norm, 1e-300)
            ux = ux * scale
            uy = uy * scale
        sps, cps = np.sin(y[8]), np.cos(y[8])
        phi = np.arcsin(_clip(ux * sps - uy * cps, -1.0, 1.0))
        theta = np.arcsin(_clip((ux * cps + uy * sps) / np.cos(phi), -1.0, 1.0))
        U[i, 0] = U1
        U[i, 1] = phi
        U[i, 2] = theta
        U[i, 3] = r[9]
        s[0] = s[0] + dt * e0
        s[1] = s[1] + dt * e1
        s[2] = s[2] + dt * e2


# ---------------------------------------------------------------- PositionAttitudeCascade

#: The cascade's step (:meth:`PositionAttitudeCascade.step`): ``S = [outer | inner | held
#: (4) | phase]``; the outer law ``{c0}`` writes the held command when the phase is 0,
#: the inner law ``{c1}`` maps the held attitude references to the torques. ``@NO@``,
#: ``@NOI@``, ``@PH@`` are the column offsets (literal widths).
CASCADE_STEP = """
def {name}(p, S, Y, R, U):
    every = p[0][0]
    N = S.shape[0]
    So = S[:, 0:@NO@]
    Si = S[:, @NO@:@NOI@]
    held = S[:, @NOI@:@PH@]
    if N > 0 and S[0, @PH@] == 0.0:
        Ho = np.empty((N, 4))
        {c0.step}(p[1], So, Y, R, Ho)
        for i in range(N):
            for j in range(4):
                held[i, j] = Ho[i, j]
    Ri = np.empty((N, 3))
    for i in range(N):
        for j in range(3):
            Ri[i, j] = held[i, 1 + j]
    T = np.empty((N, 3))
    {c1.step}(p[2], Si, Y, Ri, T)
    for i in range(N):
        U[i, 0] = held[i, 0]
        for j in range(3):
            U[i, 1 + j] = T[i, j]
        S[i, @PH@] = float((int(S[i, @PH@]) + 1) % every)
"""
