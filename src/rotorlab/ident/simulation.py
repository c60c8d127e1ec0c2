"""Fixed-step simulation of a rig for identification: outputs of open-loop experiments.

:func:`simulate_outputs` integrates ``x' = f(x, u_k)`` with classical RK4, the input
held over each sample period (zero-order hold) and ``substeps`` equal RK4 steps per
period, and returns ``y_k = h(x_k)`` at the samples, the order of
:mod:`rotorlab.sim.loop` (the same arithmetic as :class:`rotorlab.sim.RK4` with
``dt = period / substeps``, so a log made by :func:`rotorlab.ident.run_experiment` with
that integrator is reproduced to round-off by the true parameters).

Rigs with a compiled right-hand side (``compiled_kernel`` from
:func:`rotorlab.models.base.rig_kernel`, outputs that are states) run in one compiled
loop (about 1e5 right-hand sides per millisecond); any other model runs its NumPy ``f``.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from typing import Any

import numpy as np
from numba import njit

from rotorlab.errors import DimensionError
from rotorlab.sim.compiled import NUMBA_CACHE

__all__ = ["simulate_lti", "simulate_outputs"]


@njit(cache=NUMBA_CACHE, error_model="numpy")
def _lti_loop(A, B, C, D, u, x0, y):  # type: ignore[no-untyped-def]
    """``y[k] = C x_k + D u_k``, ``x_{k+1} = A x_k + B u_k`` (compiled, in place)."""
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    x = x0.copy()
    xn = np.empty(n)
    for k in range(u.shape[0]):
        for i in range(p):
            acc = 0.0
            for j in range(n):
                acc += C[i, j] * x[j]
            for j in range(m):
                acc += D[i, j] * u[k, j]
            y[k, i] = acc
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += A[i, j] * x[j]
            for j in range(m):
                acc += B[i, j] * u[k, j]
            xn[i] = acc
        for i in range(n):
            x[i] = xn[i]


def simulate_lti(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, u: np.ndarray, x0: np.ndarray
) -> np.ndarray:
    """Outputs ``y_k = C x_k + D u_k`` of ``x_{k+1} = A x_k + B u_k`` from ``x0``, shape
    ``(K, p)`` for inputs ``u`` of shape ``(K, m)`` (a compiled loop; the discrete
    simulation of :class:`~rotorlab.ident.LinearGreyBox` and
    :func:`~rotorlab.ident.simulate_discrete`)."""
    Aa, Ba, Ca, Da = (np.ascontiguousarray(M, dtype=float) for M in (A, B, C, D))
    n, m, p = Aa.shape[0], Ba.shape[1], Ca.shape[0]
    ua = np.ascontiguousarray(u, dtype=float).reshape(-1, m) if m else np.zeros((len(u), 0))
    xa = np.ascontiguousarray(x0, dtype=float).reshape(-1)
    if Aa.shape != (n, n) or Ba.shape[0] != n or Ca.shape[1] != n or Da.shape != (p, m):
        raise DimensionError(
            f"A, B, C, D must be (n, n), (n, m), (p, n), (p, m); got {Aa.shape}, {Ba.shape}, "
            f"{Ca.shape}, {Da.shape}."
        )
    if xa.size != n:
        raise DimensionError(f"x0 must have {n} entries, got {xa.size}.")
    y = np.empty((ua.shape[0], p))
    _lti_loop(Aa, Ba, Ca, Da, ua, xa, y)
    return y


@njit(cache=NUMBA_CACHE, error_model="numpy")
def _rk4_outputs(rhs, p, x0, u, nd, h, nsub, idx, out):  # type: ignore[no-untyped-def]
    """Compiled loop: ``out[k] = x_k[idx]``; RK4 with ``nsub`` substeps of ``h`` per sample."""
    n = x0.shape[0]
    x = x0.copy()
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xt = np.empty(n)
    d = np.zeros(nd)
    K = u.shape[0]
    h2 = 0.5 * h
    h6 = h / 6.0
    for k in range(K):
        for j in range(idx.shape[0]):
            out[k, j] = x[idx[j]]
        if k == K - 1:
            break
        uk = u[k]
        for _ in range(nsub):
            rhs(p, x, uk, d, k1)
            for i in range(n):
                xt[i] = x[i] + h2 * k1[i]
            rhs(p, xt, uk, d, k2)
            for i in range(n):
                xt[i] = x[i] + h2 * k2[i]
            rhs(p, xt, uk, d, k3)
            for i in range(n):
                xt[i] = x[i] + h * k3[i]
            rhs(p, xt, uk, d, k4)
            for i in range(n):
                x[i] = x[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
        if not np.isfinite(x[0]):
            for kk in range(k + 1, K):
                for j in range(idx.shape[0]):
                    out[kk, j] = np.nan
            break


def _compiled_rhs(model: Any) -> Any:
    """The rig's compiled ``rhs`` function, or None when it has none."""
    make = getattr(model, "compiled_kernel", None)
    if make is None or not hasattr(model, "kernel_params") or model.output_index() is None:
        return None
    kern = make(None)
    if isinstance(kern, str):
        return None
    mod, _, attr = kern.functions["rhs"].partition(":")
    return getattr(importlib.import_module(mod), attr)


def simulate_outputs(
    model: Any,
    params: Any,
    u: np.ndarray,
    x0: np.ndarray,
    dt: float,
    *,
    substeps: int = 4,
    outputs: Sequence[str] | None = None,
) -> np.ndarray:
    """Outputs ``y_k`` (shape ``(K, len(outputs))``) of ``model`` with ``params``.

    Parameters
    ----------
    model : rotorlab.models.Model
        The rig (its ``params_type`` instance ``params`` is used instead of its own).
    params : Params
        The parameters to simulate with.
    u : (K, m) ndarray
        Inputs at the samples, each held over its period.
    x0 : (n,) ndarray
        State at the first sample.
    dt : float
        Sample period in s.
    substeps : int
        RK4 steps per sample period.
    outputs : sequence of str, optional
        The model outputs to return (default all).
    """
    names = tuple(model.outputs) if outputs is None else tuple(outputs)
    sel = [model.outputs.index(o) for o in names]
    u = np.ascontiguousarray(u, dtype=float)
    if u.ndim != 2 or u.shape[1] != len(model.inputs):
        raise DimensionError(f"u must be (K, {len(model.inputs)}), got {u.shape}.")
    x0 = np.ascontiguousarray(x0, dtype=float)
    rhs = _compiled_rhs(model)
    h = dt / substeps
    if rhs is not None:
        state_idx = np.array([model.output_index()[j] for j in sel], dtype=np.int64)
        prm = tuple(float(v) for v in model.kernel_params(params))
        out = np.empty((u.shape[0], len(sel)))
        _rk4_outputs(
            rhs,
            (prm, np.array(model.output_index(), dtype=np.int64)),
            x0,
            u,
            max(1, len(model.disturbances)),
            h,
            int(substeps),
            state_idx,
            out,
        )
        return out
    return _numpy_outputs(model, params, u, x0, h, int(substeps), sel)


def _numpy_outputs(
    model: Any, params: Any, u: np.ndarray, x0: np.ndarray, h: float, nsub: int, sel: list[int]
) -> np.ndarray:
    K = u.shape[0]
    out = np.full((K, len(sel)), np.nan)
    x = x0.copy()
    d = np.zeros(len(model.disturbances)) if model.disturbances else None

    def f(xx: np.ndarray, uk: np.ndarray) -> np.ndarray:
        return np.asarray(model.f(xx, uk, d, params))

    with np.errstate(all="ignore"):
        for k in range(K):
            out[k] = np.asarray(model.h(x, u[max(k - 1, 0)], params))[sel]
            if k == K - 1:
                break
            uk = u[k]
            for _ in range(nsub):
                k1 = f(x, uk)
                k2 = f(x + 0.5 * h * k1, uk)
                k3 = f(x + 0.5 * h * k2, uk)
                k4 = f(x + h * k3, uk)
                x = x + h / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
            if not np.all(np.isfinite(x)):
                break
    return out
