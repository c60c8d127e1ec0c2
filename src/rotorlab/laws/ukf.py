"""Unscented Kalman filter on a nonlinear model's own ``f`` and ``h``.

The model and its noise conventions are those of :mod:`rotorlab.laws.ekf`::

    x[k+1] = Φ(x[k], u[k]) + w[k],     y[k] = h_s(x[k], u[k]) + v[k]

with ``Φ`` one law period ``dt`` of ``ẋ = f(x, u, d)`` through a
:mod:`rotorlab.sim.integrators` object (default ``RK4(dt)``), additive white noise
``w ~ N(0, Qw)`` (covariance per step on the states: a variance, not a standard
deviation) and ``v ~ N(0, Rv)``.

Scaled sigma points with the weights of Wan and van der Merwe ("The unscented Kalman
filter for nonlinear estimation", 2000), for a mean ``x`` and covariance ``P = S S^T``
(``S`` the lower Cholesky factor, ``S_i`` its i-th column)::

    λ = α² (n + κ) - n,   c = sqrt(n + λ)
    χ_0 = x,   χ_i = x + c S_i,   χ_{n+i} = x - c S_i              (i = 1..n)
    Wm_0 = λ / (n + λ),   Wc_0 = Wm_0 + 1 - α² + β,   Wm_i = Wc_i = 1 / (2 (n + λ))

One step at time k, for ``y[k]`` and the applied ``u[k]`` (correct, then propagate)::

    χ from (x̂[k|k-1], P[k|k-1]);   Y_i = h_s(χ_i, u[k]);   ŷ = Σ Wm_i Y_i
    Pyy = Σ Wc_i (Y_i - ŷ)(Y_i - ŷ)^T + Rv,   Pxy = Σ Wc_i (χ_i - x̂)(Y_i - ŷ)^T
    K = Pxy Pyy^-1,   x̂[k|k] = x̂[k|k-1] + K (y[k] - ŷ),   P[k|k] = P - K Pyy K^T
    χ from (x̂[k|k], P[k|k]);   X_i = Φ(χ_i, u[k])  (all 2n + 1 in one batched integration)
    x̂[k+1|k] = Σ Wm_i X_i,     P[k+1|k] = Σ Wc_i (X_i - x̂)(X_i - x̂)^T + Qw

Both covariances are symmetrized, ``(P + P^T) / 2``. Weighted means are taken about the
central point (``X_0 + Σ_{i≥1} Wm_i (X_i - X_0)``, equal because the weights sum to
one), which avoids cancellation when ``Wm_0`` is large and negative (small α).

Defaults ``α = 1, β = 2, κ = 0``: ``β = 2`` is optimal for Gaussian priors; ``κ = 0`` as
Wan and van der Merwe; ``α = 1`` (λ = 0, spread ``sqrt(n)`` standard deviations) keeps
every covariance weight non-negative, so the sigma-point covariance is a sum of
positive semidefinite terms. The often quoted ``α = 1e-3`` gives ``Wc_0 ≈ -1/α²``; the
predicted covariance can then lose definiteness, which the next Cholesky factorization
reports as :class:`~rotorlab.errors.DomainError` (with β = 2 and κ = 0, ``Wc_0 ≥ 0`` for
0.52 ≤ α ≤ 1.93).

For a linear model (linear ``f``, ``h``) the sigma points reproduce means and
covariances exactly, and the filter equals :class:`~rotorlab.laws.KalmanFilter` on the
integrator's discrete map (tested to round-off). The estimate needs u[k] when the
measurement depends on u, exactly as for the EKF (``estimate_needs_u``).

The state is :class:`~rotorlab.laws.KalmanState` ``(x̂[k|k-1], P[k|k-1])`` and may
carry batch dimensions: the sigma points of a batch ``(..., n)`` form one array
``(..., 2n + 1, n)`` integrated at once.

Compiled form: :meth:`UnscentedKalmanFilter.compiled_kernel` (the sigma points through
the model's and the integrator's kernels, the algebra in :mod:`rotorlab.laws.ekf_kernels`),
equal to this filter to round-off.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import KW_ONLY, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DomainError, ParameterError
from rotorlab.laws.base import finite_number, ro
from rotorlab.laws.ekf import _NonlinearKalman, _symmetric
from rotorlab.laws.kalman import KalmanState
from rotorlab.sim.integrators import Integrator

__all__ = ["UnscentedKalmanFilter"]


@dataclass(frozen=True, eq=False)
class UnscentedKalmanFilter(_NonlinearKalman):
    """Unscented Kalman filter of a nonlinear model (module docstring for the equations).

    Parameters
    ----------
    model : rotorlab.models.Model
        The plant: ``f(x, u, d)`` (continuous, SI units) and ``h(x, u)``, vectorized over
        leading dimensions.
    dt : float
        Law period in s (the prediction integrates ``f`` over it).
    Qw : (n, n) array_like
        Process-noise covariance per step, on the states (a variance, state units
        squared; not a standard deviation, not a continuous intensity). Symmetric PSD.
    Rv : (p, p) array_like
        Measurement-noise covariance of the measured outputs (variance), symmetric
        positive definite.
    x0 : (n,) array_like
        Prior prediction x̂[0|-1] used by ``init``.
    P0 : (n, n) array_like
        Prior covariance P[0|-1], symmetric positive *definite* (it is factorized; give a
        known state a tiny variance rather than zero).
    outputs : sequence of str, optional
        Names of the measured outputs, in the order of ``y`` (default all of
        ``model.outputs``).
    d : (nd,) array_like, optional
        Disturbance held in the prediction (default none).
    integrator : rotorlab.sim.integrators.Integrator, optional
        How ``f`` is integrated over ``dt`` (default ``RK4(dt=dt)``).
    form : {"current", "predictor"}
        Which estimate ``estimate``/``step`` return: x̂[k|k] or x̂[k|k-1].
    alpha : float
        Spread of the sigma points, > 0 (default 1; see the module docstring).
    beta : float
        Prior-distribution parameter, >= 0 (default 2, optimal for Gaussians).
    kappa : float
        Secondary scaling, with ``n + kappa > 0`` (default 0).

    Raises
    ------
    DomainError
        From ``step``/``correct`` when a covariance is no longer positive definite (the
        Cholesky factorization fails).
    """

    model: Any
    dt: float
    Qw: ArrayLike
    Rv: ArrayLike
    x0: ArrayLike
    P0: ArrayLike
    _: KW_ONLY
    outputs: Sequence[str] | None = None
    d: ArrayLike | None = None
    integrator: Integrator | None = None
    form: str = "current"
    alpha: float = 1.0
    beta: float = 2.0
    kappa: float = 0.0
    Wm: np.ndarray = field(init=False)
    Wc: np.ndarray = field(init=False)
    _idx: np.ndarray = field(init=False, repr=False)
    _n: int = field(init=False, repr=False)
    _m: int = field(init=False, repr=False)
    _p: int = field(init=False, repr=False)
    _u0: np.ndarray = field(init=False, repr=False)
    _c: float = field(init=False, repr=False)
    _current: bool = field(init=False, repr=False)
    _needs_u: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._setup("UnscentedKalmanFilter", definite_P0=True)
        n = self._n
        alpha = finite_number("alpha", self.alpha)
        beta = finite_number("beta", self.beta)
        kappa = finite_number("kappa", self.kappa)
        if alpha <= 0.0:
            raise ParameterError(f"alpha must be > 0 (typically in (0, 1]), got {alpha}.")
        if beta < 0.0:
            raise ParameterError(f"beta must be >= 0 (2 for Gaussian priors), got {beta}.")
        if n + kappa <= 0.0:
            raise ParameterError(
                f"kappa must satisfy n + kappa > 0 (n = {n}), got kappa = {kappa}; use 0."
            )
        lam = alpha**2 * (n + kappa) - n
        Wm = np.full(2 * n + 1, 0.5 / (n + lam))
        Wc = Wm.copy()
        Wm[0] = lam / (n + lam)
        Wc[0] = Wm[0] + 1.0 - alpha**2 + beta
        set_ = object.__setattr__
        set_(self, "alpha", alpha)
        set_(self, "beta", beta)
        set_(self, "kappa", kappa)
        set_(self, "Wm", ro(Wm))
        set_(self, "Wc", ro(Wc))
        set_(self, "_c", math.sqrt(n + lam))

    # ------------------------------------------------------------ sigma points
    def sigma_points(self, x: ArrayLike, P: ArrayLike) -> np.ndarray:
        """The 2n + 1 sigma points of (x, P), shape (..., 2n + 1, n) (module docstring)."""
        return self._sigma(np.asarray(x, dtype=float), np.asarray(P, dtype=float), "P")

    def _sigma(self, x: np.ndarray, P: np.ndarray, which: str) -> np.ndarray:
        try:
            S = np.linalg.cholesky(P)
        except np.linalg.LinAlgError:
            raise DomainError(
                f"the UKF covariance {which} is not positive definite (smallest eigenvalue "
                f"{np.min(np.linalg.eigvalsh(_symmetric(P))):.3g}), so it has no Cholesky "
                "factor. Causes: a negative central weight Wc_0 (alpha outside [0.52, 1.93] "
                "with beta = 2, kappa = 0: use alpha = 1), Qw or P0 too small next to the "
                "state's scale, or a diverged filter."
            ) from None
        if not np.all(np.isfinite(S)):
            raise DomainError(f"the UKF covariance {which} is not finite (the filter diverged).")
        spread = self._c * np.swapaxes(S, -1, -2)  # row i = c S[:, i]
        xc = x[..., None, :]
        return np.concatenate([xc, xc + spread, xc - spread], axis=-2)

    def _moments(self, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Weighted mean (about the central point) and deviations of sigma images."""
        Z0 = Z[..., 0, :]
        mean = Z0 + np.einsum("i,...ij->...j", self.Wm[1:], Z[..., 1:, :] - Z0[..., None, :])
        return mean, Z - mean[..., None, :]

    def _cov(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        return np.swapaxes(A * self.Wc[:, None], -1, -2) @ B

    # ------------------------------------------------------------ the two halves
    def correct(
        self, state: KalmanState, y: np.ndarray, u: np.ndarray | None = None
    ) -> KalmanState:
        """Measurement update alone: ``(x̂[k|k], P[k|k])`` (``u`` None: zeros).

        With ``u`` None and a measurement that depends on u this raises DomainError.
        """
        if u is None and self._needs_u:
            raise DomainError(
                "the measurement depends on u (D != 0); pass the applied u to correct()."
            )
        x, P = self._check_state(state)
        ya = self._measurement(y)
        ua = self._input(u)
        X = self._sigma(x, P, "P[k|k-1]")
        yhat, dY = self._moments(self._h(X, ua[..., None, :]))
        dX = X - x[..., None, :]
        Pyy = self._cov(dY, dY) + np.asarray(self.Rv)
        Pxy = self._cov(dX, dY)
        # K = Pxy Pyy^-1; Pyy symmetric, so K^T = Pyy^-1 Pxy^T
        K = np.swapaxes(np.linalg.solve(Pyy, np.swapaxes(Pxy, -1, -2)), -1, -2)
        xkk = x + (K @ (ya - yhat)[..., None])[..., 0]
        Pkk = P - K @ Pyy @ np.swapaxes(K, -1, -2)
        return KalmanState(xkk, _symmetric(Pkk))

    def _propagate(self, filt: KalmanState, u: np.ndarray) -> KalmanState:
        X = self._sigma(filt.x, filt.P, "P[k|k]")
        X1 = self._advance(self._f(u[..., None, :]), X, "UKF")
        x1, dX = self._moments(X1)
        P1 = self._cov(dX, dX) + np.asarray(self.Qw)
        return KalmanState(x1, _symmetric(P1))

    # ------------------------------------------------------------ compiled kernel
    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled filter (estimator role of :mod:`rotorlab.laws.kernels`), state
        ``[x̂[k|k-1] | P[k|k-1] row-major]`` ``(N, n + n²)``.

        The arithmetic of :meth:`correct` and :meth:`_propagate` (templates
        :data:`_UKF_ESTIMATE`, :data:`_UKF_PREDICT`): the sigma points by LAPACK's
        Cholesky factor, their measurements by the model kernel's ``h``, each propagated
        by this filter's integrator's kernel on the model kernel (the NumPy filter
        integrates them as one batch: the same arithmetic per point), the weighted means
        and covariances in :mod:`rotorlab.laws.ekf_kernels` with the same weights and
        order of sums. Where the NumPy filter raises DomainError (a covariance without a
        Cholesky factor, a non-finite one) the compiled estimate is NaN and the loop
        ends the run. No kernel (a reason) for a model or an integrator without one
        (:class:`~rotorlab.sim.integrators.DormandPrince`).
        """
        from rotorlab.sim.kernels import Kernel, readonly

        parts = self._kernel_parts(
            ctx, ("filter_unpack", "filter_pack", "ukf_sigma", "ukf_correct", "ukf_propagate")
        )
        if isinstance(parts, str):
            return parts
        mk, helpers, fctx = parts
        make = getattr(self.integrator, "compiled_kernel", None)
        if make is None:
            return f"its integrator {type(self.integrator).__name__} has no compiled kernel"
        ik = make(fctx, mk)
        if isinstance(ik, str):
            return f"its integrator {type(self.integrator).__name__}: {ik}"
        data = (
            (readonly(self.Rv), readonly(self.Qw), self.Wm, self.Wc, float(self._c)),
            bool(self._current),
            readonly(np.zeros(self._m)),
            self._held_d(),
            readonly(self._idx, np.int64),
            len(tuple(self.model.outputs)),
        )
        n = str(self._n)
        return Kernel(
            functions={
                "estimate": _UKF_ESTIMATE.replace("@N@", n),
                "predict": _UKF_PREDICT.replace("@N@", n),
                "estimate_of": "rotorlab.laws.kernels:leading_estimate_of",
            },
            data=data,
            state=self._kernel_state(ctx.n_runs),
            children=(ik, mk, helpers),
            label="UnscentedKalmanFilter",
        )


# The compiled UKF halves: p = (own data, integrator data, model data, helpers' data);
# own data ((Rv, Qw, Wm, Wc, c), current, zeros(m), held d, measured idx, model outputs);
# S = [x̂ | P row-major]. estimate: x̂[k|k] = correct(S, y) with u = 0 (as estimate
# does), or x̂[k|k-1]; correct: the sigma points X of (x̂, P), their measurements h(X, u),
# ukf_correct.
_UKF_ESTIMATE = """
def {name}(p, S, Y, XH):
    own = p[0]
    q = own[0]
    current = own[1]
    ui = own[2]
    idx = own[4]
    N = S.shape[0]
    if not current:
        for i in range(N):
            for a in range(@N@):
                XH[i, a] = S[i, a]
        return
    pe = Y.shape[1]
    x = np.empty(@N@)
    P = np.empty((@N@, @N@))
    X = np.empty((2 * @N@ + 1, @N@))
    Yi = np.empty((2 * @N@ + 1, pe))
    yf = np.empty(own[5])
    yi = np.empty(pe)
    xkk = np.empty(@N@)
    Pkk = np.empty((@N@, @N@))
    for i in range(N):
        for c in range(pe):
            yi[c] = Y[i, c]
        {c2.filter_unpack}(S, i, x, P)
        {c2.ukf_sigma}(q[4], x, P, X)
        for r in range(2 * @N@ + 1):
            {c1.h}(p[2], X[r], ui, yf)
            for c in range(pe):
                Yi[r, c] = yf[idx[c]]
        {c2.ukf_correct}(q, x, P, X, Yi, yi, xkk, Pkk)
        for a in range(@N@):
            XH[i, a] = xkk[a]
"""

# predict: correct with the applied u, then the sigma points of (x̂, P)[k|k] each advanced
# one period by the integrator's kernel, ukf_propagate: (x̂, P)[k+1|k].
_UKF_PREDICT = """
def {name}(p, S, Y, U):
    own = p[0]
    q = own[0]
    dh = own[3]
    idx = own[4]
    N = S.shape[0]
    pe = Y.shape[1]
    m = U.shape[1]
    x = np.empty(@N@)
    P = np.empty((@N@, @N@))
    X = np.empty((2 * @N@ + 1, @N@))
    Yi = np.empty((2 * @N@ + 1, pe))
    yf = np.empty(own[5])
    yi = np.empty(pe)
    ui = np.empty(m)
    xkk = np.empty(@N@)
    Pkk = np.empty((@N@, @N@))
    X1 = np.empty((2 * @N@ + 1, @N@))
    x1 = np.empty(@N@)
    P1 = np.empty((@N@, @N@))
    W = np.empty((5, @N@))
    for i in range(N):
        for j in range(m):
            ui[j] = U[i, j]
        for c in range(pe):
            yi[c] = Y[i, c]
        {c2.filter_unpack}(S, i, x, P)
        {c2.ukf_sigma}(q[4], x, P, X)
        for r in range(2 * @N@ + 1):
            {c1.h}(p[2], X[r], ui, yf)
            for c in range(pe):
                Yi[r, c] = yf[idx[c]]
        {c2.ukf_correct}(q, x, P, X, Yi, yi, xkk, Pkk)
        {c2.ukf_sigma}(q[4], xkk, Pkk, X1)
        for r in range(2 * @N@ + 1):
            {c0.advance}(p[1], X1[r], ui, dh, W)
        {c2.ukf_propagate}(q, X1, x1, P1)
        {c2.filter_pack}(S, i, x1, P1)
"""
