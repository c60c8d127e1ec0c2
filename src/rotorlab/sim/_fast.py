"""Compiled (numba) path of :func:`rotorlab.sim.simulate` for one common loop shape.

The general loop costs a few microseconds of NumPy overhead per operation on 12-element
arrays, so a 6-DOF quadrotor at 1 kHz RK4 runs ~10 simulated seconds per wall second.
This module runs the *same* loop (the loop contract in the module docstring of
:mod:`rotorlab.sim.loop`) inside one numba function when every part is one it knows:

- model: :class:`~rotorlab.models.Quadrotor6DOF` (exactly that class, so ``f`` is the
  one mirrored here), optionally wrapped in :class:`~rotorlab.sim.FullStateOutput`;
- law: :class:`~rotorlab.laws.StateFeedback`, or a plain
  :class:`~rotorlab.laws.OutputFeedback` (``is_plain``) of a ``StateFeedback`` and a
  constant-gain estimator (``Observer`` or ``SteadyStateKalman``, predictor or current
  form, ``integrate="estimate"``);
- integrator :class:`RK4` or :class:`Euler`; reference ``ConstantReference``; white-noise
  :class:`~rotorlab.sim.Sensor` sensors (also wrapped per run by ``simulate_batch``);
  constant disturbances (``ConstantDisturbance``, ``simulate_batch``'s per-run
  ``d_const``); no actuators; stop conditions :class:`StateBounds` only.

:func:`compiled_plan` turns a :class:`~rotorlab.sim.BoundLoop` into a
:class:`CompiledPlan` (or says why it cannot; :func:`rotorlab.sim.bind` keeps the plan
in the bound loop) and :func:`run_compiled` runs the bound loop with it. One call runs
the whole batch (the loop over runs inside, one core): per run, the law period in
order, then the RK4 substeps with the state held in registers. :func:`_f` is a scalar
transcription of ``Quadrotor6DOF.f`` (same expressions in the same order; sin and cos by
fdlibm's kernels, within 1 ulp of libm) and the law arithmetic is the laws' own affine
maps, so the compiled path reproduces the NumPy path to round-off (tests: trajectories
to 1e-12). Sensor noise is drawn beforehand in the NumPy loop's order
(:func:`plan_noise`). Records are written run-major. Functions are cached on disk
(numba ``cache=True``, so later processes and campaign workers load instead of
compiling) when a cache directory is writable, else compiled in memory. Anything else
runs in the NumPy loop.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numba
import numpy as np
from numba import njit

from rotorlab.errors import InvalidOptionError
from rotorlab.sim._assemble import assemble_result, saturation_event
from rotorlab.sim.integrators import substeps
from rotorlab.sim.result import Event, Outcome, SimResult

if TYPE_CHECKING:
    from rotorlab.sim.bind import BoundLoop

__all__ = [
    "CompiledLaw",
    "CompiledPlan",
    "compiled_plan",
    "constant_d",
    "draw_noise",
    "plan_noise",
    "quad_f",
    "run_compiled",
    "run_fast",
    "sincos",
    "warm_up",
]


def _cache_writable() -> bool:
    """True when numba can keep its on-disk cache for this module.

    Numba writes next to the source (``__pycache__``), else in the user cache directory,
    or in ``NUMBA_CACHE_DIR`` when that is set; with none writable (a read-only install
    without a home directory) the functions are compiled in memory instead of failing.
    """
    cache_dir = getattr(numba.config, "CACHE_DIR", "")
    if cache_dir:
        dirs = [Path(cache_dir)]
    else:
        xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        dirs = [Path(__file__).resolve().parent / "__pycache__", Path(xdg) / "numba"]
    for d in dirs:
        try:
            d.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryFile(dir=d):
                return True
        except OSError:
            continue
    return False


_CACHE = _cache_writable()

# fdlibm's __kernel_sin / __kernel_cos coefficients (FreeBSD msun k_sin.c, k_cos.c)
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11
_PI_4 = 0.7853981633974483


@njit(cache=_CACHE, error_model="numpy", inline="always")
def _sincos(a: float) -> tuple[float, float]:
    """``(sin a, cos a)``: fdlibm's polynomial kernels on ``|a| <= pi/4``, libm outside.

    On ``|a| <= pi/4`` (where attitude angles live) the kernels need no argument
    reduction and are accurate to < 1 ulp; one polynomial pair costs less than two libm
    calls. Tests: within 1 ulp of ``math.sin`` / ``math.cos``.
    """
    if not abs(a) <= _PI_4:  # also NaN
        return math.sin(a), math.cos(a)
    z = a * a
    w = z * z
    r = _S2 + z * (_S3 + z * _S4) + z * w * (_S5 + z * _S6)
    s = a + (z * a) * (_S1 + z * r)
    rc = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    ww = 1.0 - hz
    c = ww + (((1.0 - ww) - hz) + z * rc)
    return s, c


@njit(cache=_CACHE, error_model="numpy", inline="always")
def _f(x, u, prm, d):  # type: ignore[no-untyped-def]
    """``Quadrotor6DOF.f(x, u, d)`` as a 12-tuple (same expressions in the same order).

    ``x`` and ``u`` are tuples (12 and 4 floats), ``prm = (m, g, drag, Ixx, Iyy, Izz)``,
    ``d = (A_x, A_y, A_z, m_payload, tau_dx, tau_dy, tau_dz)``.
    """
    m, g, drag, ixx, iyy, izz = prm
    inv_m = 1.0 / (m + d[3])
    fx = d[0] - drag * x[3]
    fy = d[1] - drag * x[4]
    fz = d[2] - drag * x[5]
    tx = u[1] + d[4]
    ty = u[2] + d[5]
    tz = u[3] + d[6]
    wx, wy, wz = x[9], x[10], x[11]
    sph, cph = _sincos(x[6])
    sth, cth = _sincos(x[7])
    sps, cps = _sincos(x[8])
    a = u[0] * inv_m
    s = wy * sph + wz * cph
    return (
        x[3],
        x[4],
        x[5],
        a * (cps * sth * cph + sps * sph) + fx * inv_m,
        a * (sps * sth * cph - cps * sph) + fy * inv_m,
        a * (cth * cph) + fz * inv_m - g,
        wx + s * (sth / cth),
        wy * cph - wz * sph,
        s / cth,
        ((iyy - izz) * wy * wz + tx) / ixx,
        ((izz - ixx) * wz * wx + ty) / iyy,
        ((ixx - iyy) * wx * wy + tz) / izz,
    )


@njit(cache=_CACHE, error_model="numpy", inline="always")
def _axpy(x, h, k):  # type: ignore[no-untyped-def]
    """``x + h k`` for 12-tuples."""
    return (
        x[0] + h * k[0],
        x[1] + h * k[1],
        x[2] + h * k[2],
        x[3] + h * k[3],
        x[4] + h * k[4],
        x[5] + h * k[5],
        x[6] + h * k[6],
        x[7] + h * k[7],
        x[8] + h * k[8],
        x[9] + h * k[9],
        x[10] + h * k[10],
        x[11] + h * k[11],
    )


@njit(cache=_CACHE, error_model="numpy", inline="always")
def _rk4_comb(x, h6, k1, k2, k3, k4):  # type: ignore[no-untyped-def]
    """``x + h/6 (k1 + 2 (k2 + k3) + k4)`` for 12-tuples (``RK4.advance``'s expression)."""
    return (
        x[0] + h6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
        x[1] + h6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
        x[2] + h6 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]),
        x[3] + h6 * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3]),
        x[4] + h6 * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4]),
        x[5] + h6 * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5]),
        x[6] + h6 * (k1[6] + 2.0 * (k2[6] + k3[6]) + k4[6]),
        x[7] + h6 * (k1[7] + 2.0 * (k2[7] + k3[7]) + k4[7]),
        x[8] + h6 * (k1[8] + 2.0 * (k2[8] + k3[8]) + k4[8]),
        x[9] + h6 * (k1[9] + 2.0 * (k2[9] + k3[9]) + k4[9]),
        x[10] + h6 * (k1[10] + 2.0 * (k2[10] + k3[10]) + k4[10]),
        x[11] + h6 * (k1[11] + 2.0 * (k2[11] + k3[11]) + k4[11]),
    )


@njit(cache=_CACHE, error_model="numpy")
def _advance(
    x: np.ndarray, ua: np.ndarray, prm: np.ndarray, dv: np.ndarray, h: float, nsub: int, rk4: bool
) -> None:
    """``nsub`` RK4 (or Euler) steps of ``h`` with ``u`` and ``d`` held, in place on ``x``.

    The state lives in registers (a tuple) for the whole law period.
    """
    xs = (x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10], x[11])
    u = (ua[0], ua[1], ua[2], ua[3])
    p = (prm[0], prm[1], prm[2], prm[3], prm[4], prm[5])
    d = (dv[0], dv[1], dv[2], dv[3], dv[4], dv[5], dv[6])
    h2 = 0.5 * h
    h6 = h / 6.0
    for _ in range(nsub):
        k1 = _f(xs, u, p, d)
        if rk4:
            k2 = _f(_axpy(xs, h2, k1), u, p, d)
            k3 = _f(_axpy(xs, h2, k2), u, p, d)
            k4 = _f(_axpy(xs, h, k3), u, p, d)
            xs = _rk4_comb(xs, h6, k1, k2, k3, k4)
        else:
            xs = _axpy(xs, h, k1)
    for i in range(12):
        x[i] = xs[i]


@njit(cache=_CACHE, error_model="numpy")
def _quad_f(x: np.ndarray, u: np.ndarray, prm: np.ndarray, d: np.ndarray, out: np.ndarray) -> None:
    xs = (x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10], x[11])
    r = _f(
        xs,
        (u[0], u[1], u[2], u[3]),
        (prm[0], prm[1], prm[2], prm[3], prm[4], prm[5]),
        (d[0], d[1], d[2], d[3], d[4], d[5], d[6]),
    )
    for i in range(12):
        out[i] = r[i]


def quad_f(
    x: np.ndarray, u: np.ndarray, prm: np.ndarray, d: np.ndarray | None = None
) -> np.ndarray:
    """The compiled right-hand side for one state (tests compare it to ``Quadrotor6DOF.f``)."""
    out = np.empty(12)
    dv = np.zeros(7) if d is None else np.ascontiguousarray(d, dtype=float)
    xv = np.ascontiguousarray(x, dtype=float)
    _quad_f(xv, np.ascontiguousarray(u, dtype=float), np.asarray(prm, dtype=float), dv, out)
    return out


@njit(cache=_CACHE, error_model="numpy")
def _sincos_array(a: np.ndarray) -> np.ndarray:
    out = np.empty((a.shape[0], 2))
    for i in range(a.shape[0]):
        s, c = _sincos(a[i])
        out[i, 0] = s
        out[i, 1] = c
    return out


def sincos(a: np.ndarray) -> np.ndarray:
    """``(sin, cos)`` of each entry of the 1-D ``a`` as used by the compiled loop, (n, 2)."""
    return _sincos_array(np.ascontiguousarray(a, dtype=float))


@njit(cache=_CACHE, error_model="numpy")
def _affine(v: np.ndarray, MT: np.ndarray, out: np.ndarray, tmp: np.ndarray) -> None:
    """out += v @ MT (v (a,), MT (a, b)); the product is formed in ``tmp`` first.

    Rows of MT are walked contiguously (the inner loop vectorizes).
    """
    b = MT.shape[1]
    for j in range(b):
        tmp[j] = 0.0
    for i in range(MT.shape[0]):
        vi = v[i]
        for j in range(b):
            tmp[j] += vi * MT[i, j]
    for j in range(b):
        out[j] += tmp[j]


@njit(cache=_CACHE, error_model="numpy")
def _run(
    X0: np.ndarray,
    U0: np.ndarray,
    prm: np.ndarray,
    D: np.ndarray,
    out_idx: np.ndarray,
    m_src: np.ndarray,
    m_ratio: np.ndarray,
    NZ: np.ndarray,
    K: int,
    dt: float,
    nsub: int,
    rk4: bool,
    rec_every: int,
    r: np.ndarray,
    # controller u = sat(c0 + xhat @ KT + r @ RT)
    KT: np.ndarray,
    c0: np.ndarray,
    RT: np.ndarray,
    c_lo: np.ndarray,
    c_hi: np.ndarray,
    c_sat: bool,
    # estimator (ne = 0: none): xe' = xe @ FT + u @ GT + y @ LT; current: xhat = xe @ IMCT + y @ MT
    E0: np.ndarray,
    FT: np.ndarray,
    GT: np.ndarray,
    LT: np.ndarray,
    IMCT: np.ndarray,
    MT: np.ndarray,
    current: bool,
    lo: np.ndarray,
    hi: np.ndarray,
    b_idx: np.ndarray,
    b_lo: np.ndarray,
    b_hi: np.ndarray,
    rec_x: np.ndarray,
    rec_y: np.ndarray,
    rec_yt: np.ndarray,
    rec_uc: np.ndarray,
    rec_u: np.ndarray,
    rec_e: np.ndarray,
    sat: np.ndarray,
    satv: np.ndarray,
    code: np.ndarray,
    k_end: np.ndarray,
    which: np.ndarray,
) -> None:
    """Run every row of X0, all runs in this one call (run-major records ``(N, Kr, ·)``).

    ``D`` (N, 7): each run's constant disturbance; ``NZ`` (N, K+1, P) each run's sensor
    noise (or size 0: none). Codes: 0 completed, 1 law NaN, 2 bound (``which``), 3
    non-finite state. Records after a run's end are NaN.
    """
    N, n = X0.shape
    m = U0.shape[1]
    p = out_idx.shape[0]
    P = m_src.shape[0]
    noisy = NZ.shape[0] > 0
    ne = E0.shape[1]
    Kr = rec_x.shape[1]
    h = dt / nsub
    yt = np.empty(p)
    y = np.empty(P)
    xhat = np.empty(ne if ne > 0 else n)
    xe_new = np.empty(ne)
    u = np.empty(m)
    ua = np.empty(m)
    tmp = np.empty(max(n, ne, m, P) + 1)
    for run in range(N):
        x = X0[run].copy()
        xe = E0[run].copy()
        dv = D[run]
        code[run] = 0
        k_end[run] = K
        last_rec = -1
        for k in range(K + 1):
            # 2. outputs (a selection of the state); 3. white-noise sensors at their rates
            for i in range(p):
                yt[i] = x[out_idx[i]]
            for c in range(P):
                if k % m_ratio[c] == 0:
                    if noisy:
                        y[c] = yt[m_src[c]] + NZ[run, k, c]
                    else:
                        y[c] = yt[m_src[c]]
            # 5. law
            if ne > 0:
                if current:
                    for j in range(ne):
                        xhat[j] = 0.0
                    _affine(xe, IMCT, xhat, tmp)
                    _affine(y, MT, xhat, tmp)
                else:
                    for j in range(ne):
                        xhat[j] = xe[j]
                for j in range(m):
                    u[j] = 0.0
                _affine(xhat, KT, u, tmp)
            else:
                for j in range(m):
                    u[j] = 0.0
                _affine(y, KT, u, tmp)
            for j in range(m):
                u[j] += c0[j]
            _affine(r, RT, u, tmp)
            if c_sat:
                for j in range(m):
                    u[j] = min(max(u[j], c_lo[j]), c_hi[j])
            if ne > 0:
                for j in range(ne):
                    xe_new[j] = 0.0
                _affine(xe, FT, xe_new, tmp)
                _affine(u, GT, xe_new, tmp)
                _affine(y, LT, xe_new, tmp)
            # 6. input bounds
            for j in range(m):
                ua[j] = min(max(u[j], lo[j]), hi[j])
                sat[run, k, j] = ua[j] != u[j]
            for j in range(satv.shape[2]):  # width 0: the u_cmd records hold it (run_fast)
                satv[run, k, j] = u[j]
            # record
            if k % rec_every == 0:
                kr = k // rec_every
                last_rec = kr
                for i in range(n):
                    rec_x[run, kr, i] = x[i]
                for i in range(rec_y.shape[2]):  # width 0: y is x (run_fast)
                    rec_y[run, kr, i] = y[i]
                for i in range(rec_yt.shape[2]):
                    rec_yt[run, kr, i] = yt[i]
                for j in range(m):
                    rec_uc[run, kr, j] = u[j]
                    rec_u[run, kr, j] = ua[j]
                for j in range(ne):
                    rec_e[run, kr, j] = xe[j]
            if ne > 0:
                for j in range(ne):
                    xe[j] = xe_new[j]
            # checks on sample k
            bad = False
            for j in range(m):
                if not math.isfinite(u[j]):
                    bad = True
            if bad:
                code[run] = 1
                k_end[run] = k
                break
            hit = -1
            for i in range(b_idx.shape[0]):
                v = x[b_idx[i]]
                if v < b_lo[i] or v > b_hi[i]:
                    hit = i
                    break
            if hit >= 0:
                code[run] = 2
                k_end[run] = k
                which[run] = hit
                for i in range(n):
                    X0[run, i] = x[i]  # the state at the stop, for the message
                break
            if k == K:
                break
            # 7. integrate one law period
            _advance(x, ua, prm, dv, h, nsub, rk4)
            finite = True
            for i in range(n):
                if not math.isfinite(x[i]):
                    finite = False
            if not finite:
                code[run] = 3
                k_end[run] = k + 1
                for i in range(n):
                    X0[run, i] = x[i]  # hand the non-finite state back for the message
                break
        # NaN after the run's end (the buffers are not pre-filled)
        for kr in range(last_rec + 1, Kr):
            for i in range(n):
                rec_x[run, kr, i] = np.nan
            for i in range(rec_y.shape[2]):
                rec_y[run, kr, i] = np.nan
            for i in range(rec_yt.shape[2]):
                rec_yt[run, kr, i] = np.nan
            for j in range(m):
                rec_uc[run, kr, j] = np.nan
                rec_u[run, kr, j] = np.nan
            for j in range(ne):
                rec_e[run, kr, j] = np.nan
        for k in range(k_end[run] + 1, K + 1):
            for j in range(m):
                sat[run, k, j] = False
            for j in range(satv.shape[2]):
                satv[run, k, j] = 0.0


# ---------------------------------------------------------------- the plan


def _ro(a: Any, dtype: Any = float) -> np.ndarray:
    """A read-only C-contiguous copy (the plan's arrays; one numba signature for all)."""
    out = np.array(a, dtype=dtype, order="C")
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class CompiledLaw:
    """The law as the compiled loop evaluates it (arrays read-only).

    ``u = sat(c0 + v @ KT + r @ RT)`` clipped to ``[c_lo, c_hi]`` when ``saturating``,
    with ``v`` the measurement (state feedback) or the estimate of a constant-gain
    estimator with state ``xe`` (``E0`` initially; size 0: none): ``xe' = xe @ FT + u @ GT
    + y @ LT``, and ``v = xe @ IMCT + y @ MT`` in the current form, ``v = xe`` in the
    predictor form. The laws' own affine maps (``StateFeedback.affine_form()``, the
    estimators' ``affine_form()``).
    """

    KT: np.ndarray
    c0: np.ndarray
    RT: np.ndarray
    c_lo: np.ndarray
    c_hi: np.ndarray
    saturating: bool
    E0: np.ndarray
    FT: np.ndarray
    GT: np.ndarray
    LT: np.ndarray
    IMCT: np.ndarray
    MT: np.ndarray
    current: bool

    def __post_init__(self) -> None:
        for name in ("KT", "c0", "RT", "c_lo", "c_hi", "E0", "FT", "GT", "LT", "IMCT", "MT"):
            object.__setattr__(self, name, _ro(getattr(self, name)))
        object.__setattr__(self, "saturating", bool(self.saturating))
        object.__setattr__(self, "current", bool(self.current))

    @property
    def n_estimates(self) -> int:
        """Size of the estimator state (0: state feedback)."""
        return int(self.E0.shape[-1]) if self.E0.size else 0


@dataclass(frozen=True, eq=False)
class CompiledPlan:
    """Everything the compiled loop needs, as arrays (read-only) and numbers.

    Attributes
    ----------
    prm : (6,) ndarray
        ``(m, g, drag, Ixx, Iyy, Izz)`` of the Quadrotor6DOF.
    out_idx : (p,) int ndarray
        The model outputs as state indices.
    m_src, m_ratio : (P,) int ndarray
        Per measurement channel, its model output index and its sample period in law
        periods (sensors concatenated in order; every output at every step without
        sensors).
    d_parts : tuple of (tuple of int, ndarray)
        The constant disturbances in order: channel indices and values (``(k,)`` or
        per run ``(N, k)``), summed into the 7 channels as the NumPy loop sums them.
    law : CompiledLaw
        The law's affine maps.
    r : (q,) ndarray
        The constant reference.
    lower, upper : (4,) ndarray
        The model's input bounds.
    b_idx, b_lo, b_hi : ndarray
        The StateBounds stop conditions, concatenated: state index and bounds;
        ``b_owner[i]`` is the stop condition entry ``i`` belongs to.
    n_steps, dt, nsub, rk4, record_every
        Law periods, law period in s, integrator steps per period, RK4 (else Euler),
        record every ``record_every``-th sample.
    """

    prm: np.ndarray
    out_idx: np.ndarray
    m_src: np.ndarray
    m_ratio: np.ndarray
    d_parts: tuple[tuple[tuple[int, ...], np.ndarray], ...]
    law: CompiledLaw
    r: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    b_idx: np.ndarray
    b_lo: np.ndarray
    b_hi: np.ndarray
    b_owner: tuple[int, ...]
    n_steps: int
    dt: float
    nsub: int
    rk4: bool
    record_every: int

    def __post_init__(self) -> None:
        ro = object.__setattr__
        for name in ("prm", "r", "lower", "upper", "b_lo", "b_hi"):
            ro(self, name, _ro(getattr(self, name)))
        for name in ("out_idx", "m_src", "m_ratio", "b_idx"):
            ro(self, name, _ro(getattr(self, name), np.int64))
        ro(self, "d_parts", tuple((tuple(int(i) for i in ix), _ro(v)) for ix, v in self.d_parts))
        ro(self, "b_owner", tuple(int(j) for j in self.b_owner))


def compiled_plan(bound: BoundLoop) -> CompiledPlan | str:
    """The compiled loop's plan for a bound loop, or a sentence saying why it cannot run it."""
    from rotorlab.models import Quadrotor6DOF
    from rotorlab.sim.integrators import RK4, Euler
    from rotorlab.sim.loop import FullStateOutput

    model = bound.model
    plant = model.model if isinstance(model, FullStateOutput) else model
    if type(plant) is not Quadrotor6DOF:
        return "the compiled path supports Quadrotor6DOF (optionally in FullStateOutput) only"
    if type(bound.integrator) not in (RK4, Euler):
        return "the compiled path supports the RK4 and Euler integrators only"
    if bound.actuators:
        return "the compiled path runs without actuators"
    why = _unsupported_part(bound)
    if why:
        return why
    out_idx = (
        np.arange(12)
        if isinstance(model, FullStateOutput)
        else np.array([plant.states.index(o) for o in plant.outputs])
    )
    law = _compiled_law(bound.law, len(out_idx))
    if isinstance(law, str):
        return law
    m_src, m_ratio = _measurement_channels(bound)
    b_idx, b_lo, b_hi, b_owner = _stop_arrays(bound)
    pp = plant.params
    return CompiledPlan(
        prm=np.array([pp.m, pp.g, pp.drag, pp.Ixx, pp.Iyy, pp.Izz]),
        out_idx=out_idx,
        m_src=m_src,
        m_ratio=m_ratio,
        d_parts=_constant_parts(bound),
        law=law,
        r=np.asarray(bound.reference.value, dtype=float),  # type: ignore[attr-defined]
        lower=bound.lower,
        upper=bound.upper,
        b_idx=b_idx,
        b_lo=b_lo,
        b_hi=b_hi,
        b_owner=b_owner,
        n_steps=bound.n_steps,
        dt=bound.dt,
        nsub=substeps(bound.dt, bound.integrator.dt),  # type: ignore[attr-defined]
        rk4=type(bound.integrator) is RK4,
        record_every=bound.record_every,
    )


def _unsupported_part(bound: BoundLoop) -> str:
    """Why a disturbance, sensor, the reference or a stop condition is not supported."""
    from rotorlab.sim.reference import ConstantReference
    from rotorlab.sim.stop import StateBounds

    if any(not _is_constant(d) for d in bound.disturbances):
        return "the compiled path supports constant disturbances only"
    why = _sensor_check(bound.sensors)
    if why:
        return why
    if type(bound.reference) is not ConstantReference:
        return "the compiled path needs a ConstantReference"
    if any(type(s) is not StateBounds for s in bound.stops):
        return "the compiled path supports StateBounds stop conditions only"
    return ""


def _compiled_law(law: Any, p: int) -> CompiledLaw | str:
    """The law's affine maps, or why the law is not one the compiled loop evaluates.

    :class:`~rotorlab.laws.StateFeedback`, or a plain :class:`~rotorlab.laws.OutputFeedback`
    (``is_plain``: no operating point, feedforward, limits, applied map or measurement
    subset) of one and an ``Observer`` / ``SteadyStateKalman`` with
    ``integrate="estimate"`` whose estimate does not need u.
    """
    from rotorlab.laws import Observer, OutputFeedback, StateFeedback, SteadyStateKalman

    est: Observer | SteadyStateKalman | None = None
    ctl = law
    if type(law) is OutputFeedback:
        if not getattr(law, "is_plain", True):
            return (
                "the compiled path supports OutputFeedback without operating point, "
                "feedforward, command limits, applied map or measurement subset only"
            )
        e, ctl = law.estimator, law.controller
        if type(e) not in (Observer, SteadyStateKalman) or law.integrate != "estimate":
            return "the compiled path supports Observer/SteadyStateKalman estimators only"
        est = cast(Observer | SteadyStateKalman, e)
        if est.estimate_needs_u:
            return "the compiled path needs an estimator whose estimate does not need u"
    if type(ctl) is not StateFeedback:
        return "the compiled path supports StateFeedback controllers only"
    cf = cast(StateFeedback, ctl).affine_form()
    gains = {"KT": cf.KT, "c0": cf.c0, "RT": cf.RT, "c_lo": cf.lo, "c_hi": cf.hi}
    if est is None:  # p: the number of model outputs (the unused arrays' shapes)
        return CompiledLaw(
            **gains,
            saturating=cf.saturating,
            E0=np.zeros(0),
            FT=np.zeros((0, 0)),
            GT=np.zeros((4, 0)),
            LT=np.zeros((p, 0)),
            IMCT=np.zeros((0, 0)),
            MT=np.zeros((p, 0)),
            current=False,
        )
    ef = est.affine_form()
    return CompiledLaw(
        **gains,
        saturating=cf.saturating,
        E0=np.asarray(law.init().estimator.x, dtype=float),
        FT=ef.FT,
        GT=ef.GT,
        LT=ef.LT,
        IMCT=ef.IMCT,
        MT=ef.MT,
        current=ef.current,
    )


def _measurement_channels(bound: BoundLoop) -> tuple[np.ndarray, np.ndarray]:
    """Per measurement channel: its model output index and its sample ratio."""
    outs = tuple(bound.model.outputs)
    if bound.sensors is None:
        return np.arange(len(outs)), np.ones(len(outs), dtype=np.int64)
    m_src = np.array([outs.index(o) for sn in bound.sensors for o in sn.outputs])
    widths = [len(sn.outputs) for sn in bound.sensors]
    return m_src, np.repeat(np.asarray(bound.sensor_ratio), widths)


def _stop_arrays(bound: BoundLoop) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, ...]]:
    """The StateBounds conditions concatenated: indices, bounds, owning condition."""
    forms = [s.index_form() for s in bound.stops]  # type: ignore[attr-defined]
    owner = tuple(j for j, (idx, _, _) in enumerate(forms) for _ in idx)
    if not forms:
        return np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0), owner
    idx = np.concatenate([f[0] for f in forms])
    return idx, np.concatenate([f[1] for f in forms]), np.concatenate([f[2] for f in forms]), owner


def _is_constant(dist: Any) -> bool:
    """A :class:`~rotorlab.sim.disturbances.ConstantDisturbance`, or ``constant = True``."""
    from rotorlab.sim.disturbances import ConstantDisturbance

    return type(dist) is ConstantDisturbance or getattr(type(dist), "constant", False) is True


def _constant_parts(bound: BoundLoop) -> tuple[tuple[tuple[int, ...], np.ndarray], ...]:
    """``(channel indices, values)`` of the (constant) disturbances, in order.

    Constant: :class:`~rotorlab.sim.disturbances.ConstantDisturbance` (``value``), or an
    object whose class says ``constant = True`` and holds ``values`` of shape
    ``(len(channels),)`` or ``(N, len(channels))`` (``simulate_batch``'s per-run values).
    """
    from rotorlab.sim.disturbances import ConstantDisturbance

    parts = []
    for dist, idx in zip(bound.disturbances, bound.disturbance_index, strict=True):
        value = dist.value if type(dist) is ConstantDisturbance else dist.values  # type: ignore[attr-defined]
        parts.append((idx, np.asarray(value, dtype=float)))
    return tuple(parts)


def constant_d(plan: CompiledPlan, N: int) -> np.ndarray:
    """Each run's disturbance vector (N, 7): zeros plus every part, in order (as the loop)."""
    D = np.zeros((N, 7))
    for idx, vals in plan.d_parts:
        D[:, list(idx)] += np.broadcast_to(vals, (N, len(idx)))
    return D


def _base_sensor(s: Any) -> Any:
    """The sensor inside a per-run wrapper (class attribute ``per_run = True``), else ``s``."""
    return s.sensor if getattr(type(s), "per_run", False) is True else s


def _sensor_check(sensors: Any) -> str:
    """'' if every sensor is a pure white-noise :class:`Sensor`, else why not."""
    if sensors is None:
        return ""
    from rotorlab.sim.sensors import Sensor

    for s in map(_base_sensor, sensors):
        if type(s) is not Sensor:
            return "the compiled path supports rotorlab.sim.Sensor sensors only"
        if not s.is_white_noise_only:
            return (
                "the compiled path supports white-noise sensors only (no bias, outliers, "
                "dropout, quantization or delay)"
            )
    return ""


def draw_noise(
    sensors: Any, ratios: list[int], rng: Any, batch_shape: tuple[int, ...], K: int
) -> np.ndarray:
    """Sensor noise ``std * z`` (K+1, N, P), drawn from ``rng`` in the NumPy loop's order.

    ``Sensor.measure`` draws ``rng.standard_normal((*batch_shape, p))`` once per sample of
    each noisy sensor, sensors in order within a law step. One draw of the total size
    gives the same stream (the Generator has no buffered state between calls), which is
    then cut into those blocks; tests check the result equals the NumPy loop.
    """
    N = batch_shape[0] if batch_shape else 1
    widths = [len(s.outputs) for s in sensors]
    offsets = np.concatenate([[0], np.cumsum(widths)])
    NZ = np.zeros((K + 1, N, int(offsets[-1])))
    noisy = [j for j, s in enumerate(sensors) if s.has_noise]
    if not noisy:
        return NZ
    if len({ratios[j] for j in noisy}) == 1:
        # one rate: each sampled step draws the same block sequence; cut with reshapes
        ks = np.arange(0, K + 1, ratios[noisy[0]])
        per = sum(N * widths[j] for j in noisy)
        zz = rng.standard_normal(ks.size * per).reshape(ks.size, per)
        pos = 0
        for j in noisy:
            w = N * widths[j]
            blk = zz[:, pos : pos + w].reshape(ks.size, N, widths[j])
            NZ[ks, :, offsets[j] : offsets[j + 1]] = sensors[j].noise_std * blk
            pos += w
        return NZ
    blocks = [(k, j) for k in range(K + 1) for j in noisy if k % ratios[j] == 0]
    sizes = [N * widths[j] for _, j in blocks]
    z = rng.standard_normal(int(sum(sizes)))
    pos = 0
    for (k, j), size in zip(blocks, sizes, strict=True):
        blk = z[pos : pos + size].reshape(N, widths[j])
        NZ[k, :, offsets[j] : offsets[j + 1]] = sensors[j].noise_std * blk
        pos += size
    return NZ


def plan_noise(
    sensors: Any, ratios: list[int], rng: Any, batch_shape: tuple[int, ...], K: int
) -> np.ndarray:
    """Each run's sensor noise (N, K+1, P), drawn as the NumPy loop draws it.

    Sensors wrapped per run (class attribute ``per_run = True``, with ``sensor`` and one
    generator per run in ``rngs``, as :func:`rotorlab.campaign.simulate_batch` makes
    them) draw run ``i``'s noise from ``rngs[i]`` alone, every sensor of run ``i`` from
    that generator in sensor order, as ``sensor.measure`` does run by run in the NumPy
    loop; otherwise ``rng`` draws for the whole batch (:func:`draw_noise`).
    """
    wrapped = [s for s in sensors if getattr(type(s), "per_run", False) is True]
    base = [_base_sensor(s) for s in sensors]
    if not wrapped:
        return np.ascontiguousarray(draw_noise(base, ratios, rng, batch_shape, K).swapaxes(0, 1))
    rngs = wrapped[0].rngs
    if any(w.rngs is not rngs for w in wrapped):
        raise ValueError("per-run sensors of one batch must share one list of generators.")
    N = batch_shape[0] if batch_shape else 1
    P = sum(len(s.outputs) for s in base)
    NZ = np.empty((N, K + 1, P))
    for i, g in enumerate(rngs):
        NZ[i] = draw_noise(base, ratios, g, (), K)[:, 0, :]
    return NZ


def warm_up() -> None:
    """Compile (or load from numba's cache) the compiled loop with a 1-step run.

    The plan's arrays are read-only like every plan's, so this compiles the signature the
    runs use. Campaign workers call it once so the first chunk does not pay for
    compilation.
    """
    from rotorlab.models import Quadrotor6DOF

    lo, hi = Quadrotor6DOF.preset("003").input_bounds
    law = CompiledLaw(
        KT=np.zeros((12, 4)),
        c0=np.zeros(4),
        RT=np.zeros((3, 4)),
        c_lo=np.zeros(4),
        c_hi=np.zeros(4),
        saturating=False,
        E0=np.zeros(0),
        FT=np.zeros((0, 0)),
        GT=np.zeros((4, 0)),
        LT=np.zeros((12, 0)),
        IMCT=np.zeros((0, 0)),
        MT=np.zeros((12, 0)),
        current=False,
    )
    plan = CompiledPlan(
        prm=np.array([1.0, 9.81, 0.0, 1.0, 1.0, 1.0]),
        out_idx=np.arange(12),
        m_src=np.arange(12),
        m_ratio=np.ones(12, dtype=np.int64),
        d_parts=(),
        law=law,
        r=np.zeros(3),
        lower=lo,
        upper=hi,
        b_idx=np.zeros(0, dtype=np.int64),
        b_lo=np.zeros(0),
        b_hi=np.zeros(0),
        b_owner=(),
        n_steps=1,
        dt=0.01,
        nsub=1,
        rk4=True,
        record_every=1,
    )
    run_fast(plan, np.zeros((1, 12)), np.zeros((1, 4)), np.zeros((1, 2, 12)))


# ---------------------------------------------------------------- the run


def run_compiled(bound: BoundLoop, rng: np.random.Generator | None = None) -> SimResult:
    """Run a bound loop in the compiled loop and build the NumPy loop's SimResult.

    Parameters
    ----------
    bound : BoundLoop
        From :func:`rotorlab.sim.bind` with a compiled plan (``bound.compiled``: the loop
        qualifies and ``fast`` was not False).
    rng : numpy.random.Generator, optional
        Required when a sensor is random; the sensor noise is drawn from it up front in
        the NumPy loop's order (:func:`plan_noise`).

    Returns
    -------
    SimResult
        Equal to :func:`rotorlab.sim.run_numpy` of the same bound loop to round-off.
    """
    plan = bound.compiled
    if plan is None:
        raise InvalidOptionError(
            f"this bound loop has no compiled plan ({bound.compiled_note or 'fast=False'}); "
            "run it with rotorlab.sim.run_numpy or rotorlab.sim.run."
        )
    bound.require_rng(rng)
    X0 = bound.x0 if bound.is_batch else bound.x0[None, :]
    U0 = bound.u0 if bound.is_batch else bound.u0[None, :]
    if bound.sensors is None:
        NZ = np.zeros((0, 0, 0))
    else:
        ratios = list(bound.sensor_ratio)
        NZ = plan_noise(bound.sensors, ratios, rng, bound.batch_shape, bound.n_steps)
    out = run_fast(plan, X0, U0, NZ)
    recs = _compiled_records(bound, plan, out)
    outcomes, lengths, events = _compiled_endings(bound, plan, out)
    if bound.is_batch and min(lengths) < bound.n_records:  # NaN tails: own the arrays
        recs["r"] = np.array(recs["r"])
        recs["d"] = np.array(recs["d"])
    return assemble_result(bound, recs, outcomes, lengths, events)


def _compiled_records(
    bound: BoundLoop, plan: CompiledPlan, out: dict[str, np.ndarray]
) -> dict[str, np.ndarray | None]:
    """The compiled loop's records as the NumPy loop's (single run: no batch axis)."""
    Kr, N = bound.n_records, bound.n_runs
    sel = (lambda a: a) if bound.is_batch else (lambda a: a[:, 0])
    nd = len(bound.names.disturbances)
    return {
        "x": sel(out["x"]),
        "y": sel(out["y"]),
        "y_true": sel(out["y_true"]),
        "u_cmd": sel(out["u_cmd"]),
        "u": sel(out["u"]),
        "r": sel(np.broadcast_to(plan.r, (Kr, N, plan.r.shape[0]))),
        "d": sel(np.broadcast_to(constant_d(plan, N)[:, :nd], (Kr, N, nd))),
        "estimates": sel(out["e"]) if bound.has_estimate else None,
    }


def _compiled_endings(
    bound: BoundLoop, plan: CompiledPlan, out: dict[str, np.ndarray]
) -> tuple[list[Outcome | None], list[int], list[Event]]:
    """Outcomes, recorded lengths and events, in the NumPy loop's order.

    Per step k: divergence found after the previous integration (phase 0), saturation
    onsets (1), stops at t_k (2).
    """
    N, dt, batch = bound.n_runs, bound.dt, bound.is_batch
    codes, k_ends = out["code"], out["k_end"]
    lasts = np.where(codes == 3, k_ends - 1, k_ends)
    keyed = _saturation_keyed(bound, plan, out, lasts)
    outcomes: list[Outcome | None] = [None] * N
    lengths = [bound.n_records] * N
    zero_u = np.zeros(len(bound.names.inputs))
    for i in range(N):
        code, k_end = int(codes[i]), int(k_ends[i])
        if code == 0:
            continue
        t = k_end * dt
        xe = out["x_end"][i]
        if code == 1:
            status, why, phase = (
                "diverged",
                f"law produced a non-finite command (NaN or inf) at t = {t:g} s",
                2,
            )
        elif code == 2:
            c = bound.stops[plan.b_owner[int(out["which"][i])]]
            status, why, phase = c.status, c.reason(t, xe, zero_u, None), 2
        else:
            status, why, phase = "diverged", bound.nonfinite.reason(t, xe, zero_u, None), 0
        outcomes[i] = Outcome(status, why, t)
        lengths[i] = int(lasts[i]) // bound.record_every + 1
        keyed.append((k_end, phase, i, 0, Event(t, status, why, i if batch else None)))
    keyed.sort(key=lambda e: e[:4])
    return outcomes, lengths, [e[4] for e in keyed]


def _saturation_keyed(
    bound: BoundLoop, plan: CompiledPlan, out: dict[str, np.ndarray], lasts: np.ndarray
) -> list[tuple[int, int, int, int, Event]]:
    """The saturation-onset events up to each run's last law sample, keyed for sorting."""
    sat = out["sat"]
    onset = sat.copy()
    onset[1:] &= ~sat[:-1]
    keyed: list[tuple[int, int, int, int, Event]] = []
    inputs = bound.names.inputs
    for k, i, j in np.argwhere(onset):
        if k <= lasts[i]:
            v = float(out["satv"][k, i, j])
            run = int(i) if bound.is_batch else None
            ev = saturation_event(v, j, plan.lower, plan.upper, inputs, k * bound.dt, run)
            keyed.append((int(k), 1, int(i), int(j), ev))
    return keyed


def run_fast(
    plan: CompiledPlan, X0: np.ndarray, U0: np.ndarray, NZ: np.ndarray
) -> dict[str, np.ndarray]:
    """Run the compiled loop on every row of ``X0`` (N, 12); arrays (Kr, N, ·) and codes.

    ``U0`` (N, 4) is the applied input before the first sample, ``NZ`` the sensor noise
    ``(N, K+1, P)`` (:func:`plan_noise`) or of size 0. Records are laid out run by run in
    memory (``(N, Kr, ·)``, returned as transposed views), so each run writes its records
    contiguously.
    """
    N, n = X0.shape
    m = U0.shape[1]
    K, every = plan.n_steps, plan.record_every
    Kr = K // every + 1
    law = plan.law
    ne = law.n_estimates
    E0 = np.array(np.broadcast_to(law.E0, (N, ne)) if ne else np.zeros((N, 0)))
    same = _outputs_are_state(plan, n, NZ)
    P = plan.m_src.shape[0]
    res = {
        "x": np.empty((N, Kr, n)),
        "y": np.empty((N, Kr, 0 if same else P)),
        "y_true": np.empty((N, Kr, 0 if same else plan.out_idx.shape[0])),
        "u_cmd": np.empty((N, Kr, m)),
        "u": np.empty((N, Kr, m)),
        "e": np.empty((N, Kr, ne)),
        "sat": np.empty((N, K + 1, m), dtype=np.bool_),
        "satv": np.empty((N, K + 1, 0 if every == 1 else m)),
        "code": np.zeros(N, dtype=np.int64),
        "k_end": np.zeros(N, dtype=np.int64),
        "which": np.zeros(N, dtype=np.int64),
        "x_end": np.array(X0, dtype=float, order="C"),
    }
    _run(
        res["x_end"],
        np.array(U0, dtype=float, order="C"),
        plan.prm,
        constant_d(plan, N),
        plan.out_idx,
        plan.m_src,
        plan.m_ratio,
        NZ,
        K,
        plan.dt,
        plan.nsub,
        plan.rk4,
        every,
        plan.r,
        law.KT,
        law.c0,
        law.RT,
        law.c_lo,
        law.c_hi,
        law.saturating,
        E0,
        law.FT,
        law.GT,
        law.LT,
        law.IMCT,
        law.MT,
        law.current,
        plan.lower,
        plan.upper,
        plan.b_idx,
        plan.b_lo,
        plan.b_hi,
        res["x"],
        res["y"],
        res["y_true"],
        res["u_cmd"],
        res["u"],
        res["e"],
        res["sat"],
        res["satv"],
        res["code"],
        res["k_end"],
        res["which"],
    )
    if same:
        res["y"] = res["y_true"] = res["x"]
    if every == 1:  # the law output at each sample is recorded anyway
        res["satv"] = res["u_cmd"]
    for key in ("x", "y", "y_true", "u_cmd", "u", "e", "sat", "satv"):
        res[key] = res[key].swapaxes(0, 1)
    return res


def _outputs_are_state(plan: CompiledPlan, n: int, NZ: np.ndarray) -> bool:
    """``y_true = x`` and ``y = y_true`` (every output, every step, no noise).

    Then the loop records x once and hands the same array out three times (SimResult
    copies each).
    """
    p = plan.out_idx.shape[0]
    return (
        p == n
        and plan.m_src.shape[0] == p
        and NZ.size == 0
        and bool(np.all(plan.out_idx == np.arange(n)))
        and bool(np.all(plan.m_src == np.arange(p)))
        and bool(np.all(plan.m_ratio == 1))
    )
