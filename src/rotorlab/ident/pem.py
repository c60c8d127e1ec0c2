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

Initial states as free parameters (``free_x0``): an experiment that does not start at
rest (a drop test released by hand, a log cut from a longer record) has an unknown
initial state; fixing it at zero or at the first measurement biases the physical
parameters, which then absorb the free response. With ``free_x0`` the chosen states of
every experiment's initial state are estimated with the parameters (MATLAB's
``InitialState = 'estimate'``): the vector minimized over is ``(theta, x0_e[free] for
each experiment e)``, the starting values of the free entries are those ``x0`` gives
(zero, measured or given), their bounds ``x0_bounds`` (default unbounded). The
covariance is that of the whole vector; the physical parameters' block is what
:attr:`Estimate.covariance` reports (their uncertainty *with* the initial states
unknown), the initial states are reported separately (:attr:`Estimate.x0_names`, named
``"x0[<state>]@<experiment>"``, values, standard errors and units), never mixed into
the parameter table or the parameter TOML.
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

__all__ = [
    "Estimate",
    "estimate",
    "free_initial_states",
    "initial_state_fit",
    "initial_states",
    "measured_outputs",
]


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
    #: The initial state used for every log (estimated entries included), by log.
    initial_states: tuple[np.ndarray, ...] = ()
    #: Estimated initial-state entries ``"x0[<state>]@<log>"`` (empty: none free).
    x0_names: tuple[str, ...] = ()
    x0_values: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    x0_std_errors: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    x0_units: Mapping[str, str] = dataclasses.field(default_factory=dict)
    #: Covariance of the whole estimated vector (parameters, then the x0 entries).
    joint_covariance: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 0)))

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

    def initial_state_value(self, name: str) -> float:
        """An estimated initial-state entry by its name ``"x0[<state>]@<log>"``."""
        if name not in self.x0_names:
            raise InvalidNamesError(
                f"no estimated initial state {name!r}; estimated: {list(self.x0_names)}."
            )
        return float(self.x0_values[self.x0_names.index(name)])

    def _quantile(self, level: float) -> float:
        if not 0 < level < 1:
            raise ParameterError(f"level must be in (0, 1), got {level}.")
        dof = max(self.n_residuals - len(self.names) - len(self.x0_names), 1)
        return float(stats.t.ppf(0.5 + level / 2, dof))

    def interval(self, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
        """Two-sided ``level`` confidence intervals ``theta -+ t_q se`` (Student t, N - p dof)."""
        q = self._quantile(level)
        return self.theta - q * self.std_errors, self.theta + q * self.std_errors

    def x0_interval(self, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
        """The same intervals for the estimated initial-state entries."""
        q = self._quantile(level)
        return self.x0_values - q * self.x0_std_errors, self.x0_values + q * self.x0_std_errors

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
            "initial_states": self._x0_dict(),
        }

    def _x0_dict(self) -> dict[str, Any]:
        lo, hi = self.x0_interval()
        return {
            n: {
                "value": float(self.x0_values[i]),
                "std_error": float(self.x0_std_errors[i]),
                "ci95": [float(lo[i]), float(hi[i])],
                "unit": self.x0_units.get(n, "?"),
            }
            for i, n in enumerate(self.x0_names)
        }


def free_initial_states(
    greybox: Any, logs: Sequence[ExperimentLog], free_x0: Any
) -> list[tuple[int, ...]]:
    """Per log, the indices of the initial-state entries estimated (module docstring).

    ``free_x0``: None (none), a sequence of state names (the same for every log) or a
    mapping ``log name -> state names`` (logs not in it: none).
    """
    states = tuple(greybox.states)
    if free_x0 is None:
        return [() for _ in logs]
    if isinstance(free_x0, str):
        raise InvalidNamesError(
            f"free_x0 must be a sequence of state names, got the string {free_x0!r}; "
            f"write [{free_x0!r}]."
        )
    if isinstance(free_x0, Mapping):
        names = [log.name for log in logs]
        if len(set(names)) != len(names):
            raise InvalidNamesError(f"free_x0 by log name needs distinct log names, got {names}.")
        unknown = sorted(set(free_x0) - set(names))
        if unknown:
            raise InvalidNamesError(f"free_x0 names logs {unknown} that are not given: {names}.")
        per = [tuple(free_x0.get(n, ())) for n in names]
    else:
        per = [tuple(free_x0) for _ in logs]
    out = []
    for chosen in per:
        bad = [c for c in chosen if c not in states]
        if bad:
            raise InvalidNamesError(
                f"free_x0: the model has no state(s) {bad}; its states are {list(states)}."
            )
        if len(set(chosen)) != len(chosen):
            raise InvalidNamesError(f"free_x0 repeats a state: {list(chosen)}.")
        out.append(tuple(states.index(c) for c in chosen))
    return out


def estimate(
    greybox: Any,
    logs: Sequence[ExperimentLog],
    *,
    prefilter: Any = None,
    x0: str | Sequence[ArrayLike] = "measured",
    free_x0: Sequence[str] | Mapping[str, Sequence[str]] | None = None,
    x0_bounds: Mapping[str, tuple[float, float]] | None = None,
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
        spurious free oscillation); or one state per log. With ``free_x0`` these are
        the starting values of the estimated entries.
    free_x0 : sequence of str or mapping, optional
        States whose initial values are estimated (module docstring): the same names
        for every log, or ``{log name: names}``.
    x0_bounds : mapping, optional
        ``state -> (lower, upper)`` for the estimated initial values (default none).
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
        A log lacks a column the model needs; ``free_x0`` names an unknown state.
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
    free = free_initial_states(greybox, logs, free_x0)
    states = tuple(greybox.states)
    x0_names = tuple(
        f"x0[{states[i]}]@{log.name}" for log, idx in zip(logs, free, strict=True) for i in idx
    )
    x0_start = np.array([x0s[e][i] for e, idx in enumerate(free) for i in idx], dtype=float)
    x0_lo, x0_hi = _x0_bounds(states, free, x0_start, x0_bounds)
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
    nz = npar + x0_start.size
    if n_res <= nz:
        raise ParameterError(
            f"{n_res} residuals cannot determine {npar} parameters and {x0_start.size} "
            "initial-state entries."
        )
    start = np.concatenate([greybox.initial, x0_start])
    scale = np.where(start != 0, np.abs(start), 1.0)
    big = 1e3 * max(float(np.max(np.abs(np.concatenate([y.ravel() for y in ys])))), 1.0)

    def states_of(v: np.ndarray) -> list[np.ndarray]:
        out, j = [], npar
        for e, idx in enumerate(free):
            x = x0s[e].copy()
            for i in idx:
                x[i] = v[j]
                j += 1
            out.append(x)
        return out

    def residual(z: np.ndarray) -> np.ndarray:
        v = z * scale
        theta = v[:npar]
        parts = []
        for log, y, x in zip(logs, ys, states_of(v), strict=True):
            try:
                yh = greybox.simulate(theta, log, x)
            except (ParameterError, ValueError):
                yh = np.full_like(y, np.nan)
            if prefilter is not None:
                yh = prefilter(yh)
            parts.append(((y - yh) * w).ravel())
        r = np.concatenate(parts)
        return np.clip(np.where(np.isfinite(r), r, big), -big, big)

    lower = np.concatenate([greybox.lower, x0_lo]) / scale
    upper = np.concatenate([greybox.upper, x0_hi]) / scale
    res = optimize.least_squares(
        residual,
        start / scale,
        bounds=(lower, upper),
        method="trf",
        x_scale=1.0,
        ftol=tol,
        xtol=tol,
        gtol=tol,
        max_nfev=max_nfev,
    )
    v = res.x * scale
    theta = v[:npar]
    J = res.jac / scale  # d r / d v = (d r / d z) / scale
    ssr = float(res.fun @ res.fun)
    s2 = ssr / (n_res - nz)
    jtj_inv = np.linalg.pinv(J.T @ J)
    if covariance == "white":
        cov = s2 * jtj_inv
    else:
        lengths = [y.size for y in ys]
        lag = max_lag if max_lag is not None else round(2.0 / logs[0].dt)
        meat = _long_run_covariance(J, res.fun, lengths, [y.shape[1] for y in ys], lag)
        cov = jtj_inv @ meat @ jtj_inv
    se_all = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    cov_p = cov[:npar, :npar]
    se = se_all[:npar]
    with np.errstate(divide="ignore", invalid="ignore"):
        corr = cov_p / np.outer(se, se)
    corr = np.where(np.isfinite(corr), corr, 0.0)
    used = states_of(v)
    fits = compare(greybox, theta, logs, prefilter=prefilter, x0=used)
    resid = np.concatenate([c.residual for c in fits], axis=0)
    units = dict(getattr(greybox, "state_units", {}) or {})
    return Estimate(
        names=tuple(greybox.names),
        units=dict(greybox.units),
        theta=theta,
        initial=greybox.initial.copy(),
        std_errors=se,
        covariance=cov_p,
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
        initial_states=tuple(used),
        x0_names=x0_names,
        x0_values=v[npar:].copy(),
        x0_std_errors=se_all[npar:].copy(),
        x0_units={
            n: units.get(states[i], "?")
            for n, i in zip(x0_names, [i for idx in free for i in idx], strict=True)
        },
        joint_covariance=cov,
    )


def initial_state_fit(
    greybox: Any,
    theta: ArrayLike,
    log: ExperimentLog,
    free_x0: Sequence[str],
    *,
    prefilter: Any = None,
    x0: str | ArrayLike = "zero",
    tol: float = 1e-10,
) -> np.ndarray:
    """The initial state of one log that best fits it with the parameters fixed at ``theta``.

    The entries named in ``free_x0`` are fitted by least squares on the (prefiltered)
    simulation error, starting from ``x0`` (``"zero"``, ``"measured"`` or a state); the
    others keep ``x0``'s values. This is MATLAB ``compare``'s estimated initial
    condition, used on validation logs when the training estimated the initial states.
    """
    start = initial_states(greybox, [log], x0 if isinstance(x0, str) else [x0])[0]
    (idx,) = free_initial_states(greybox, [log], tuple(free_x0))
    if not idx:
        return start
    th = np.asarray(theta, dtype=float).reshape(-1)
    y = measured_outputs(greybox, log)
    if prefilter is not None:
        y = prefilter(y)
    sel = list(idx)
    big = 1e3 * max(float(np.max(np.abs(y))), 1.0)

    def residual(v: np.ndarray) -> np.ndarray:
        x = start.copy()
        x[sel] = v
        yh = greybox.simulate(th, log, x)
        if prefilter is not None:
            yh = prefilter(yh)
        r = (y - yh).ravel()
        return np.clip(np.where(np.isfinite(r), r, big), -big, big)

    res = optimize.least_squares(residual, start[sel], ftol=tol, xtol=tol, gtol=tol)
    out = start.copy()
    out[sel] = res.x
    return out


def _x0_bounds(
    states: tuple[str, ...],
    free: list[tuple[int, ...]],
    start: np.ndarray,
    given: Mapping[str, tuple[float, float]] | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the estimated initial-state entries (``given`` by state name)."""
    given = dict(given or {})
    unknown = sorted(set(given) - set(states))
    if unknown:
        raise InvalidNamesError(
            f"x0_bounds: the model has no state(s) {unknown}; its states are {list(states)}."
        )
    chosen = {states[i] for idx in free for i in idx}
    unused = sorted(set(given) - chosen)
    if unused:
        raise InvalidNamesError(f"x0_bounds for states whose initial value is not free: {unused}.")
    lo = np.array([given.get(states[i], (-np.inf, np.inf))[0] for idx in free for i in idx])
    hi = np.array([given.get(states[i], (-np.inf, np.inf))[1] for idx in free for i in idx])
    lo, hi = lo.astype(float).reshape(-1), hi.astype(float).reshape(-1)
    if np.any(lo >= hi) or np.any(start < lo) or np.any(start > hi):
        raise ParameterError(
            f"x0_bounds: each lower bound must be below its upper bound, with the starting "
            f"value ({start}) inside; got lower {lo}, upper {hi}."
        )
    return lo, hi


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
