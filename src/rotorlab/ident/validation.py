"""Model validation: MATLAB ``compare``'s NRMSE fit and the residuals' autocorrelation.

``fit = 100 (1 - ||y - y_hat|| / ||y - mean(y)||)`` per output (the percentage MATLAB's
``compare`` prints in its legend and 002 quotes, sect. 2.5 and 2.6): 100 % is a perfect
match, 0 % no better than the mean, negative worse than it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError
from rotorlab.ident.logs import ExperimentLog

__all__ = ["Comparison", "autocorrelation", "compare", "nrmse_fit"]


def nrmse_fit(y: ArrayLike, y_hat: ArrayLike) -> np.ndarray:
    """``100 (1 - ||y - y_hat|| / ||y - mean(y)||)`` per column (MATLAB ``compare``), in %.

    ``y`` and ``y_hat`` of shape (K,) or (K, p); a constant column gives -inf unless
    matched exactly (then 100).
    """
    ya = np.asarray(y, dtype=float)
    yh = np.asarray(y_hat, dtype=float)
    if ya.shape != yh.shape:
        raise DimensionError(f"y {ya.shape} and y_hat {yh.shape} differ in shape.")
    one = ya.ndim == 1
    ya, yh = ya.reshape(ya.shape[0], -1), yh.reshape(yh.shape[0], -1)
    num = np.linalg.norm(ya - yh, axis=0)
    den = np.linalg.norm(ya - ya.mean(axis=0), axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        fit = np.where(
            den > 0,
            100.0 * (1.0 - num / np.where(den > 0, den, 1.0)),
            np.where(num == 0, 100.0, -np.inf),
        )
    return fit[0] if one else fit


def autocorrelation(e: ArrayLike, max_lag: int) -> np.ndarray:
    """Normalized autocorrelation ``r(l) / r(0)``, l = 0..max_lag, of a residual (K,).

    For white residuals ``|r(l)/r(0)| < 1.96 / sqrt(K)`` at 95 % for l > 0 (the band
    MATLAB's ``resid`` draws).
    """
    ea = np.asarray(e, dtype=float).reshape(-1)
    ea = ea - ea.mean()
    K = ea.size
    if not 0 <= max_lag < K:
        raise DimensionError(f"max_lag must be in 0..{K - 1}, got {max_lag}.")
    r0 = float(ea @ ea)
    if r0 == 0:
        return np.r_[1.0, np.zeros(max_lag)]
    return np.array([float(ea[: K - lag] @ ea[lag:]) / r0 for lag in range(max_lag + 1)])


@dataclasses.dataclass(frozen=True, eq=False)
class Comparison:
    """Measured vs simulated outputs of one log (after the prefilter, if any)."""

    name: str
    t: np.ndarray
    outputs: tuple[str, ...]
    y: np.ndarray
    y_hat: np.ndarray
    fit: np.ndarray  # % per output

    @property
    def residual(self) -> np.ndarray:
        return self.y - self.y_hat

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "fit_percent": dict(zip(self.outputs, map(float, self.fit), strict=True)),
        }


def compare(
    greybox: Any,
    theta: ArrayLike,
    logs: Sequence[ExperimentLog],
    *,
    prefilter: Any = None,
    x0: str | Sequence[ArrayLike] = "measured",
) -> list[Comparison]:
    """Simulate ``greybox`` at ``theta`` on every log and report the fit per output.

    ``prefilter`` (e.g. :func:`rotorlab.ident.highpass_002`) is applied to both the
    measured and the simulated outputs, as in :func:`rotorlab.ident.estimate`.
    """
    from rotorlab.ident.pem import initial_states, measured_outputs

    out = []
    for log, x in zip(logs, initial_states(greybox, logs, x0), strict=True):
        y = measured_outputs(greybox, log)
        y_hat = greybox.simulate(theta, log, x)
        if prefilter is not None:
            y, y_hat = prefilter(y), prefilter(y_hat)
        out.append(Comparison(log.name, log.t, greybox.outputs, y, y_hat, nrmse_fit(y, y_hat)))
    return out
