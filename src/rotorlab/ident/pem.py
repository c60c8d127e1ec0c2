"""Prediction-error estimation of a grey-box model over several experiments at once.

:func:`estimate` minimizes the simulation error (MATLAB ``greyest`` with ``K = 0``,
the output-error form of 002's criterion, sect. 2.4)::

    theta_hat = argmin sum_e sum_k || F(y_e,k) - F(y_hat_e,k(theta)) ||^2

over all logs ``e`` and samples ``k``, where ``y_hat`` is the grey box simulated from
the log's initial state with the log's inputs, and ``F`` an optional prefilter applied
to both (002's high-pass filter, :func:`rotorlab.ident.highpass_002`). The solver is
``scipy.optimize.least_squares`` (trust-region reflective, finite-difference Jacobian)
in parameters scaled by their initial values, within the grey box's bounds.

Uncertainty: with ``J`` the Jacobian of the residual at the optimum and ``s^2 = SSR /
(N - p)`` (N residuals, p parameters), ``covariance="white"`` is ``s^2 (J^T J)^-1`` (the
asymptotic covariance for white residuals of equal variance, what ``greyest`` reports).
The default ``"colored"`` is the Newey-West sandwich, which stays valid when the
residuals are correlated in time: a sensor's drift through 002's high-pass filter is
(the filtered random walk is an AR(1) with time constant 1/1.2 s), and with the white
formula the 95 % intervals then covered the truth in only 69 % of 12 seeded trials
(against 94 % with the sandwich; bench/ident.py measures 100). Standard errors are the
root diagonal and the correlations the normalized covariance. Outputs
with different noise levels can be balanced with ``output_weights`` (1/sigma per output).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import optimize, stats

from rotorlab.errors import DimensionError, InvalidNamesError, ParameterError
from rotorlab.ident.logs import ExperimentLog
from rotorlab.ident.validation import Comparison, compare

__all__ = ["Estimate", "estimate", "initial_states", "measured_outputs"]


def initial_states(greybox: Any, logs: Sequence[ExperimentLog], x0: Any) -> list[np.ndarray]:
    """The initial state of every log: ``"measured"``, ``"zero"`` or one array per log."""
    n = len(greybox.states)
    if isinstance(x0, str):
        if x0 == "measured":
            return [greybox.initial_state(log) for log in logs]
        if x0 == "zero":
            return [np.zeros(n) for _ in logs]
        raise ParameterError(f"x0 must be 'measured', 'zero' or one state per log, got {x0!r}.")
    out = [np.asarray(x, dtype=float).reshape(-1) for x in x0]
    if len(out) != len(logs) or any(x.size != n for x in out):
        raise DimensionError(f"x0 needs one state of {n} entries per log ({len(logs)} logs).")
    return out


def measured_outputs(greybox: Any, log: ExperimentLog) -> np.ndarray:
    """The log's columns of the grey box's outputs, shape (K, len(outputs))."""
    missing = [o for o in greybox.outputs if o not in log.outputs]
    if missing:
        raise InvalidNamesError(
            f"log {log.name!r} has no output column(s) {missing} the model needs; it has "
            f"{list(log.outputs)}."
        )
    for i in greybox.inputs:
        if i not in log.inputs:
            raise InvalidNamesError(
                f"log {log.name!r} has no input column {i!r}; it has {list(log.inputs)}."
            )
    return np.column_stack([log.output(o) for o in greybox.outputs])


@dataclasses.dataclass(frozen=True, eq=False)
class Estimate:
    """Result of :func:`estimate` (parameters in SI units, in the order of ``names``)."""

    names: tuple[str, ...]
    units: Mapping[str, str]
    theta: np.ndarray
    initial: np.ndarray
    std_errors: np.ndarray
    covariance: np.ndarray
    correlation: np.ndarray
    noise_std: np.ndarray  # residual standard deviation per output
    outputs: tuple[str, ...]
    n_residuals: int
    cost: float  # 0.5 * sum of squared (weighted) residuals
    nfev: int
    success: bool
    message: str
    fits: tuple[Comparison, ...]
    params: Any  # the rig's Params (RigGreyBox) or a dict (LinearGreyBox)

    def value(self, name: str) -> float:
        return float(self.theta[self._index(name)])

    def std_error(self, name: str) -> float:
        return float(self.std_errors[self._index(name)])

    def _index(self, name: str) -> int:
        if name not in self.names:
            raise InvalidNamesError(
                f"no estimated parameter {name!r}; estimated: {list(self.names)}."
            )
        return self.names.index(name)

    def interval(self, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
        """Two-sided ``level`` confidence intervals ``theta -+ t_q se`` (Student t, N - p dof)."""
        if not 0 < level < 1:
            raise ParameterError(f"level must be in (0, 1), got {level}.")
        q = float(stats.t.ppf(0.5 + level / 2, max(self.n_residuals - len(self.names), 1)))
        return self.theta - q * self.std_errors, self.theta + q * self.std_errors

    def to_dict(self) -> dict[str, Any]:
        lo, hi = self.interval()
        return {
            "parameters": {
                n: {
                    "value": float(self.theta[i]),
                    "std_error": float(self.std_errors[i]),
                    "ci95": [float(lo[i]), float(hi[i])],
                    "initial": float(self.initial[i]),
                    "unit": self.units.get(n, "?"),
                }
                for i, n in enumerate(self.names)
            },
            "correlation": self.correlation.tolist(),
            "noise_std": dict(zip(self.outputs, map(float, self.noise_std), strict=True)),
            "n_residuals": self.n_residuals,
            "cost": self.cost,
            "nfev": self.nfev,
            "success": self.success,
            "message": self.message,
            "fits": [c.to_dict() for c in self.fits],
        }


def estimate(
    greybox: Any,
    logs: Sequence[ExperimentLog],
    *,
    prefilter: Any = None,
    x0: str | Sequence[ArrayLike] = "measured",
    output_weights: ArrayLike | None = None,
    tol: float = 1e-10,
    max_nfev: int | None = None,
    covariance: str = "colored",
    max_lag: int | None = None,
) -> Estimate:
    """Fit ``greybox`` to ``logs`` by simulation-error least squares (module docstring).

    Parameters
    ----------
    greybox : RigGreyBox or LinearGreyBox
        The model with its free parameters, initial values and bounds.
    logs : sequence of ExperimentLog
        The training experiments (uniform sampling each; lengths may differ).
    prefilter : DiscreteFilter, optional
        Applied to measured and simulated outputs alike (002: its high-pass filter).
    x0 : "measured", "zero" or sequence of (n,) array_like
        Initial state per log: ``"measured"`` (default) the first sample of the outputs
        that are states, the other states zero (a drop test); ``"zero"`` the rest state
        (an excitation from rest, 002 sect. 2.3.1: a noisy first sample would start a
        spurious free oscillation); or one state per log.
    output_weights : (p,) array_like, optional
        Residual weight per output (default 1).
    tol : float
        ``ftol``, ``xtol`` and ``gtol`` of ``least_squares``.
    max_nfev : int, optional
        Most residual evaluations (default scipy's).
    covariance : {"colored", "white"}
        ``"white"``: ``s^2 (J^T J)^-1`` (white residuals, MATLAB ``greyest``);
        ``"colored"``: the sandwich ``(J^T J)^-1 (sum_l w_l G_l) (J^T J)^-1`` with the
        residual-weighted Jacobian's lag-l cross products ``G_l`` of each experiment
        and output and Bartlett weights ``w_l = 1 - l/(L + 1)`` (Newey-West), valid
        when the residuals are correlated in time (sensor drift through a high-pass
        filter, unmodelled slow dynamics).
    max_lag : int, optional
        ``L`` of ``"colored"`` (default: 2 s of samples, the correlation time of 002's
        high-pass filter's output is 1/1.2 s).

    Raises
    ------
    InvalidNamesError
        A log lacks a column the model needs.
    ParameterError
        Non-uniform sampling, fewer residuals than parameters.
    """
    logs = list(logs)
    if not logs:
        raise ParameterError("estimate needs at least one log.")
    for log in logs:
        if not log.is_uniform():
            raise ParameterError(
                f"log {log.name!r} is not uniformly sampled; resample it first "
                "(rotorlab.ident.resample)."
            )
    if covariance not in ("white", "colored"):
        raise ParameterError(f"covariance must be 'white' or 'colored', got {covariance!r}.")
    ys = [measured_outputs(greybox, log) for log in logs]
    if prefilter is not None:
        ys = [prefilter(y) for y in ys]
    x0s = initial_states(greybox, logs, x0)
    if len(x0s) != len(logs):
        raise DimensionError(f"x0 has {len(x0s)} entries for {len(logs)} logs.")
    p = len(greybox.outputs)
    w = (
        np.ones(p)
        if output_weights is None
        else np.asarray(output_weights, dtype=float).reshape(-1)
    )
    if w.size != p or np.any(w <= 0) or not np.all(np.isfinite(w)):
        raise ParameterError(f"output_weights must be {p} positive numbers, got {w}.")
    n_res = sum(y.size for y in ys)
    npar = len(greybox.names)
    if n_res <= npar:
        raise ParameterError(f"{n_res} residuals cannot determine {npar} parameters.")
    scale = np.where(greybox.initial != 0, np.abs(greybox.initial), 1.0)
    big = 1e3 * max(float(np.max(np.abs(np.concatenate([y.ravel() for y in ys])))), 1.0)

    def residual(z: np.ndarray) -> np.ndarray:
        theta = z * scale
        parts = []
        for log, y, x in zip(logs, ys, x0s, strict=True):
            try:
                yh = greybox.simulate(theta, log, x)
            except (ParameterError, ValueError):
                yh = np.full_like(y, np.nan)
            if prefilter is not None:
                yh = prefilter(yh)
            parts.append(((y - yh) * w).ravel())
        r = np.concatenate(parts)
        return np.clip(np.where(np.isfinite(r), r, big), -big, big)

    z0 = greybox.initial / scale
    res = optimize.least_squares(
        residual,
        z0,
        bounds=(greybox.lower / scale, greybox.upper / scale),
        method="trf",
        x_scale=1.0,
        ftol=tol,
        xtol=tol,
        gtol=tol,
        max_nfev=max_nfev,
    )
    theta = res.x * scale
    J = res.jac / scale  # d r / d theta = (d r / d z) / scale
    ssr = float(res.fun @ res.fun)
    s2 = ssr / (n_res - npar)
    jtj_inv = np.linalg.pinv(J.T @ J)
    if covariance == "white":
        cov = s2 * jtj_inv
    elif covariance == "colored":
        lengths = [y.size for y in ys]
        lag = max_lag if max_lag is not None else round(2.0 / logs[0].dt)
        meat = _long_run_covariance(J, res.fun, lengths, [y.shape[1] for y in ys], lag)
        cov = jtj_inv @ meat @ jtj_inv
    else:
        raise ParameterError(f"covariance must be 'white' or 'colored', got {covariance!r}.")
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(divide="ignore", invalid="ignore"):
        corr = cov / np.outer(se, se)
    corr = np.where(np.isfinite(corr), corr, 0.0)
    fits = compare(greybox, theta, logs, prefilter=prefilter, x0=x0s)
    resid = np.concatenate([c.residual for c in fits], axis=0)
    return Estimate(
        names=tuple(greybox.names),
        units=dict(greybox.units),
        theta=theta,
        initial=greybox.initial.copy(),
        std_errors=se,
        covariance=cov,
        correlation=corr,
        noise_std=np.sqrt(np.mean(resid**2, axis=0)),
        outputs=tuple(greybox.outputs),
        n_residuals=n_res,
        cost=0.5 * ssr,
        nfev=int(res.nfev),
        success=bool(res.success) and math.isfinite(ssr),
        message=str(res.message),
        fits=tuple(fits),
        params=greybox.params(theta),
    )


def _long_run_covariance(
    J: np.ndarray, r: np.ndarray, lengths: Sequence[int], widths: Sequence[int], lag: int
) -> np.ndarray:
    """Newey-West ``sum_l w_l (G_l + G_l^T)`` of ``g_k = J_k r_k`` per experiment and output.

    The residual vector stacks experiments, each row-major (sample, output), so output
    ``j`` of an experiment is every ``width``-th entry of its block.
    """
    p = J.shape[1]
    S = np.zeros((p, p))
    start = 0
    for size, width in zip(lengths, widths, strict=True):
        block = slice(start, start + size)
        Jb, rb = J[block], r[block]
        for j in range(width):
            g = Jb[j::width] * rb[j::width, None]  # (K, p)
            K = g.shape[0]
            S += g.T @ g
            for ell in range(1, min(lag, K - 1) + 1):
                w = 1.0 - ell / (lag + 1.0)
                G = g[:-ell].T @ g[ell:]
                S += w * (G + G.T)
        start += size
    return S
