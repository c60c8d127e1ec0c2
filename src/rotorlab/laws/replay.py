"""An estimator run over recorded measurements and commands (offline filtering of a log).

:func:`replay_estimator` runs any estimator of the protocol of :mod:`rotorlab.laws.base`
over a record ``y_k``, ``u_k`` (k = 0..K-1, ``u_k`` the command applied from ``t_k``)::

    s_0 = estimator.init()
    E[k] = estimator.estimate_of(s_k)          (the Kalman filters: x̂[k|k-1])
    s_{k+1} = estimator.predict(s_k, y_k, u_k)

so row ``k`` is what the estimator knew *before* measuring ``y_k``: for the Kalman
filters (:class:`~rotorlab.laws.KalmanFilter`, :class:`~rotorlab.laws.ExtendedKalmanFilter`,
...) the one-step-ahead prediction whose output ``h(x̂[k|k-1], u_k)`` the
prediction-error method compares with ``y_k`` (:mod:`rotorlab.ident.greybox`).

Two paths, equal to round-off: the estimator's own NumPy ``predict`` (``fast=False``),
and its compiled kernel (``compiled_kernel``, roles ``estimate_of`` and ``predict``)
driven by one generated numba loop (:func:`rotorlab.sim.compiled.compile_driver`,
cached on disk like the closed loops: the estimator's parameter values are arguments,
so a new model parameter set reuses the compiled code). ``fast=None`` takes the
compiled path when the estimator has one.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError, InvalidOptionError

__all__ = ["replay_estimator"]

_DRIVER = """
def run_loop(p, S, Ys, Us, E):
    K = Ys.shape[0]
    Y = np.empty((1, Ys.shape[1]))
    U = np.empty((1, Us.shape[1]))
    Ek = np.empty((1, E.shape[1]))
    for k in range(K):
        {k.estimate_of}(p, S, Ek)
        for j in range(E.shape[1]):
            E[k, j] = Ek[0, j]
        for j in range(Ys.shape[1]):
            Y[0, j] = Ys[k, j]
        for j in range(Us.shape[1]):
            U[0, j] = Us[k, j]
        {k.predict}(p, S, Y, U)
"""


def _kernel(estimator: Any, m: int, n_est: int) -> Any:
    """The estimator's kernel for one run, or a reason string."""
    from rotorlab.sim.kernels import KernelContext, kernel_of

    make = getattr(estimator, "compiled_kernel", None)
    if make is None:
        return f"{type(estimator).__name__} has no compiled kernel"
    dt = float(getattr(estimator, "dt", 1.0))
    ctx = KernelContext(
        n_runs=1,
        dt=dt,
        u0=np.zeros((1, m)),
        x0=np.zeros((1, n_est)),
        rng=None,
        model=getattr(estimator, "model", None),
    )
    k = kernel_of(estimator, ctx, "estimator")
    if isinstance(k, str):
        return k
    missing = [r for r in ("estimate_of", "predict") if r not in k.functions]
    if missing:
        return f"its kernel has no {missing} function(s)"
    return k


def replay_estimator(
    estimator: Any, y: ArrayLike, u: ArrayLike, *, fast: bool | None = None
) -> np.ndarray:
    """``E[k] = estimate_of(s_k)`` over a record (module docstring), shape ``(K, ne)``.

    Parameters
    ----------
    estimator : estimator
        ``init``, ``estimate_of`` and ``predict`` (the protocol of :mod:`rotorlab.laws.base`);
        its ``init()`` gives the prior (construct it with the log's initial state).
    y : (K, p) array_like
        Measurements in the estimator's output order and units.
    u : (K, m) array_like
        Applied commands (``u_k`` held from ``t_k`` to ``t_{k+1}``).
    fast : bool or None
        True: the compiled kernel (InvalidOptionError if there is none); False: the NumPy
        ``predict``; None (default): compiled when available.
    """
    ya = np.ascontiguousarray(y, dtype=float)
    ua = np.ascontiguousarray(u, dtype=float)
    if ya.ndim != 2 or ua.ndim != 2 or ya.shape[0] != ua.shape[0]:
        raise DimensionError(
            f"y and u must be (K, p) and (K, m) with the same K, got {ya.shape} and {ua.shape}."
        )
    s0 = estimator.init()
    e0 = np.atleast_1d(np.asarray(estimator.estimate_of(s0), dtype=float))
    K, ne = ya.shape[0], e0.shape[0]
    if fast is not False:
        k = _kernel(estimator, ua.shape[1], ne)
        if isinstance(k, str):
            if fast:
                raise InvalidOptionError(f"no compiled replay: {k}; pass fast=False.")
        else:
            from rotorlab.sim.compiled import compile_driver

            run = compile_driver(k, _DRIVER)
            E = np.empty((K, ne))
            run(k.full_data(), k.state.copy(), ya, ua, E)
            return E
    E = np.empty((K, ne))
    s = s0
    for i in range(K):
        E[i] = estimator.estimate_of(s)
        s = estimator.predict(s, ya[i], ua[i])
    return E
