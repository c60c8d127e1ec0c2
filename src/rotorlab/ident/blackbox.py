"""Linear black-box identification: ARX least squares and subspace N4SID.

For comparison with the grey box and for initial guesses; both take several logs at
once (uniform sampling, one period) and return discrete models at the logs' period.

- :func:`arx`: MATLAB's ``arx`` with full polynomial matrices::

      y_k + A_1 y_{k-1} + ... + A_na y_{k-na} = B_0 u_{k-nk} + ... + B_{nb-1} u_{k-nk-nb+1} + e_k

  solved by linear least squares on all logs' regressors (no regressor crosses a log
  boundary). :meth:`ArxModel.simulate` runs it in simulation mode (past outputs
  simulated, not measured: what ``compare`` shows).
- :func:`n4sid`: the subspace method of Van Overschee and De Moor (1994; "Subspace
  Identification for Linear Systems", 1996, algorithm 2, the state-sequence variant):
  block Hankel matrices of ``i`` past and ``i`` future samples, the oblique projection
  ``O_i = Y_f /_{U_f} W_p`` (future outputs along future inputs onto past data), its SVD
  for the order-``n`` extended observability matrix and the state sequences
  ``X_i = Gamma_i^+ O_i``, ``X_{i+1} = Gamma_{i-1}^+ O_{i+1}``, and ``[A B; C D]`` by least
  squares from ``[X_{i+1}; Y_i] = [A B; C D] [X_i; U_i]``. The singular values are
  returned for choosing ``n``. The states are in an arbitrary basis (compare by
  eigenvalues, Markov parameters or simulated outputs).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from rotorlab.errors import DimensionError, ParameterError
from rotorlab.ident.logs import ExperimentLog
from rotorlab.linear import StateSpace

__all__ = ["ArxModel", "N4sidResult", "arx", "n4sid", "simulate_discrete"]

#: Relative singular-value cutoff of the projections: directions of the past data weaker
#: than this (a cosine input spans only two per experiment) are dropped, not inverted.
_RCOND = 1e-8


def _check_logs(logs: Sequence[ExperimentLog]) -> tuple[list[ExperimentLog], float]:
    logs = list(logs)
    if not logs:
        raise ParameterError("give at least one log.")
    dt = logs[0].dt
    for log in logs:
        if not log.is_uniform() or abs(log.dt - dt) > 1e-9 * dt:
            raise ParameterError(
                f"log {log.name!r} is not sampled uniformly at {dt:g} s; resample it first."
            )
        if log.inputs != logs[0].inputs or log.outputs != logs[0].outputs:
            raise DimensionError("all logs must have the same input and output columns.")
    return logs, dt


def _order(name: str, v: int, low: int) -> int:
    if isinstance(v, bool) or int(v) != v or v < low:
        raise ParameterError(f"{name} must be an integer >= {low}, got {v!r}.")
    return int(v)


@dataclasses.dataclass(frozen=True, eq=False)
class ArxModel:
    """``A(q) y = B(q) u + e`` (module docstring); ``A`` (na, p, p), ``B`` (nb, p, m)."""

    A: np.ndarray
    B: np.ndarray
    nk: int
    dt: float
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]

    def simulate(self, log: ExperimentLog) -> np.ndarray:
        """Simulated outputs on ``log``'s inputs from rest (zero past), shape (K, p)."""
        u = np.column_stack([log.input(n) for n in self.inputs])
        na, nb = self.A.shape[0], self.B.shape[0]
        K, p = u.shape[0], self.A.shape[1]
        y = np.zeros((K, p))
        for k in range(K):
            acc = np.zeros(p)
            for i in range(1, na + 1):
                if k - i >= 0:
                    acc -= self.A[i - 1] @ y[k - i]
            for j in range(nb):
                kk = k - self.nk - j
                if kk >= 0:
                    acc += self.B[j] @ u[kk]
            y[k] = acc
        return y


def arx(logs: Sequence[ExperimentLog], na: int, nb: int, nk: int = 1) -> ArxModel:
    """Least-squares ARX fit over all ``logs`` (module docstring); orders na, nb >= 1, nk >= 0."""
    logs, dt = _check_logs(logs)
    na, nb, nk = _order("na", na, 1), _order("nb", nb, 1), _order("nk", nk, 0)
    start = max(na, nk + nb - 1)
    rows, targets = [], []
    for log in logs:
        y, u = log.y, log.u
        for k in range(start, y.shape[0]):
            past_y = [-y[k - i] for i in range(1, na + 1)]
            past_u = [u[k - nk - j] for j in range(nb)]
            rows.append(np.concatenate(past_y + past_u))
            targets.append(y[k])
    Phi, Y = np.array(rows), np.array(targets)
    if Phi.shape[0] <= Phi.shape[1]:
        raise ParameterError(f"{Phi.shape[0]} regressions cannot fit {Phi.shape[1]} ARX terms.")
    theta, *_ = np.linalg.lstsq(Phi, Y, rcond=None)  # (na p + nb m, p)
    p, m = logs[0].y.shape[1], logs[0].u.shape[1]
    A = np.stack([theta[i * p : (i + 1) * p].T for i in range(na)])
    off = na * p
    B = np.stack([theta[off + j * m : off + (j + 1) * m].T for j in range(nb)])
    return ArxModel(A, B, nk, dt, logs[0].inputs, logs[0].outputs)


@dataclasses.dataclass(frozen=True, eq=False)
class N4sidResult:
    """The identified model and the singular values of the oblique projection."""

    system: StateSpace
    singular_values: np.ndarray


def _hankel(a: np.ndarray, first: int, rows: int, cols: int) -> np.ndarray:
    """Block Hankel: block row r is ``a[first + r : first + r + cols].T``."""
    return np.vstack([a[first + r : first + r + cols].T for r in range(rows)])


def _perp(M: np.ndarray, U: np.ndarray) -> np.ndarray:
    """``M`` projected onto the orthogonal complement of the row space of ``U``."""
    if U.size == 0:
        return M
    coef, *_ = np.linalg.lstsq(U.T, M.T, rcond=_RCOND)
    return M - (U.T @ coef).T


def _oblique(Yf: np.ndarray, Uf: np.ndarray, Wp: np.ndarray) -> np.ndarray:
    """``Yf /_{Uf} Wp = (Yf Pi_perp) (Wp Pi_perp)^+ Wp``."""
    Yp, Wpp = _perp(Yf, Uf), _perp(Wp, Uf)
    coef, *_ = np.linalg.lstsq(Wpp.T, Yp.T, rcond=_RCOND)
    return coef.T @ Wp


def n4sid(logs: Sequence[ExperimentLog], order: int, *, block_rows: int = 10) -> N4sidResult:
    """Subspace identification of an order-``order`` discrete model (module docstring).

    ``block_rows`` ``i`` must exceed ``order / p``; each log contributes its Hankel columns.
    """
    logs, dt = _check_logs(logs)
    n = _order("order", order, 1)
    i = _order("block_rows", block_rows, 1)
    p, m = logs[0].y.shape[1], logs[0].u.shape[1]
    if i * p < n:
        raise ParameterError(f"block_rows * outputs = {i * p} must be >= order {n}.")
    parts = {k: [] for k in ("Up", "Uf", "Yp", "Yf", "Up1", "Uf1", "Yp1", "Yf1", "Ui", "Yi")}
    for log in logs:
        u, y = log.u, log.y
        j = y.shape[0] - 2 * i + 1
        if j < 2 * (i * (m + p)):
            raise ParameterError(f"log {log.name!r} is too short for {i} block rows.")
        U = _hankel(u, 0, 2 * i, j)
        Y = _hankel(y, 0, 2 * i, j)
        parts["Up"].append(U[: i * m])
        parts["Uf"].append(U[i * m :])
        parts["Yp"].append(Y[: i * p])
        parts["Yf"].append(Y[i * p :])
        parts["Up1"].append(U[: (i + 1) * m])
        parts["Uf1"].append(U[(i + 1) * m :])
        parts["Yp1"].append(Y[: (i + 1) * p])
        parts["Yf1"].append(Y[(i + 1) * p :])
        parts["Ui"].append(U[i * m : (i + 1) * m])
        parts["Yi"].append(Y[i * p : (i + 1) * p])
    H = {k: np.hstack(v) for k, v in parts.items()}
    Oi = _oblique(H["Yf"], H["Uf"], np.vstack([H["Up"], H["Yp"]]))
    Oi1 = _oblique(H["Yf1"], H["Uf1"], np.vstack([H["Up1"], H["Yp1"]]))
    Us, s, _ = np.linalg.svd(Oi, full_matrices=False)
    gamma = Us[:, :n] * np.sqrt(s[:n])
    gamma_m = gamma[:-p]
    Xi = np.linalg.pinv(gamma) @ Oi
    Xi1 = np.linalg.pinv(gamma_m) @ Oi1
    lhs = np.vstack([Xi1, H["Yi"]])
    rhs = np.vstack([Xi, H["Ui"]])
    coef, *_ = np.linalg.lstsq(rhs.T, lhs.T, rcond=None)
    M = coef.T
    sys = StateSpace(
        M[:n, :n],
        M[:n, n:],
        M[n:, :n],
        M[n:, n:],
        dt=dt,
        inputs=logs[0].inputs,
        outputs=logs[0].outputs,
    )
    return N4sidResult(sys, s)


def simulate_discrete(
    sys: StateSpace, log: ExperimentLog, x0: np.ndarray | None = None
) -> np.ndarray:
    """Outputs of the discrete ``sys`` on ``log``'s inputs from ``x0`` (default zero)."""
    if sys.dt is None:
        raise ParameterError("simulate_discrete needs a discrete system.")
    from rotorlab.ident.simulation import simulate_lti

    u = np.column_stack([log.input(nm) for nm in sys.inputs])
    x = np.zeros(sys.A.shape[0]) if x0 is None else np.asarray(x0, dtype=float)
    return simulate_lti(sys.A, sys.B, sys.C, sys.D, u, x)
