"""E-SSPC design (reference 003 sect. 3.2): the error model, its predictions and gains.

The design half of :class:`rotorlab.laws.ESSPC` (its runtime law, which recomputes the
gain every sample from the :class:`ScaledGain` parts made here):

- :func:`axis_error_model`: 003's Euler-discretized error model of one axis (eq. 21),
  state ``(e, ė, ∫e)``;
- :func:`sspc_prediction`: ``X̂ = Φ x_k + Γ Ũ`` over ``N2`` steps with ``Nu`` moves, the
  moves after ``Nu`` held at the last (move blocking);
- :func:`predictive_gain`: the unconstrained first-move gain ``ũ_k = -K x_k`` of 003
  eq. 27 with terminal weight ``P`` (003's ``Ω``);
- :func:`scaled_gain`: for ``B = b B₀`` (003's ``B̄_z``, ``B̄_xy`` scale with one
  time-varying scalar), the parts ``Γ₀ᵀ Q̄ Γ₀``, ``Γ₀ᵀ Q̄ Φ``, ``R̄``;
- :func:`terminal_weight`: the given ``P``, the stage weight, or the Riccati cost-to-go.

Sign convention: errors are measured minus reference and ``ũ = -K x`` (rotorlab's
``u = u_eq - K (x - x_eq)`` with the reference vehicle's input as ``u_eq``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import as_matrix, frozen, positive_seconds, real_array
from rotorlab.design._checks import weight_matrix
from rotorlab.design.lqr import lqr
from rotorlab.errors import DimensionError, InvalidOptionError, ParameterError
from rotorlab.linear.statespace import StateSpace

__all__ = [
    "SSPCPrediction",
    "ScaledGain",
    "axis_error_model",
    "esspc_horizons",
    "esspc_weight",
    "predictive_gain",
    "scaled_gain",
    "sspc_prediction",
    "terminal_weight",
]


class SSPCPrediction(NamedTuple):
    """Prediction over ``N2`` steps: ``X̂ = Phi x_k + Gamma Ũ`` (stacked, shapes below).

    ``Phi`` (N2 n, n), ``Gamma`` (N2 n, Nu m); ``X̂ = (x̂_{k+1}, ..., x̂_{k+N2})`` and
    ``Ũ = (ũ_k, ..., ũ_{k+Nu-1})``, the moves after ``Nu`` held at ``ũ_{k+Nu-1}``.
    """

    Phi: np.ndarray
    Gamma: np.ndarray


def axis_error_model(dt: float) -> np.ndarray:
    """003's Euler-discretized error model of one axis, state ``(e, ė, ∫e)``: ``Ā_z``.

    ``[[1, dt, 0], [0, 1, 0], [dt, 0, 1]]`` (eq. 21): ``e⁺ = e + dt ė``, ``ė⁺ = ė + dt
    (accel. error)``, ``(∫e)⁺ = ∫e + dt e``.
    """
    h = positive_seconds("dt", dt)
    return np.array([[1.0, h, 0.0], [0.0, 1.0, 0.0], [h, 0.0, 1.0]])


def sspc_prediction(A: ArrayLike, B: ArrayLike, N2: int, Nu: int) -> SSPCPrediction:
    """``Phi``, ``Gamma`` of ``x_{j+1} = A x_j + B ũ_j`` over ``N2`` steps, ``Nu`` moves.

    Row block ``j`` (0-based, state ``x̂_{k+j+1}``) of ``Phi`` is ``A^{j+1}``; block
    ``(j, i)`` of ``Gamma`` is ``A^{j-i} B`` for ``i < Nu - 1``, and the last column block
    collects every later move held at ``ũ_{k+Nu-1}``: ``Σ_{l=Nu-1}^{j} A^{j-l} B``.

    Not :func:`rotorlab.design.prediction_matrices` (the MPC's ``(T, S)``, which includes
    ``x_k`` and has one move per step): here the first block is ``x̂_{k+1}`` and the moves
    are blocked after ``Nu``.
    """
    a = matrix("A", A, (None, None))
    n = a.shape[0]
    if a.shape != (n, n):
        raise DimensionError(f"A must be square, got shape {a.shape}.")
    b = matrix("B", B, (n, None))
    m = b.shape[1]
    N2, Nu = esspc_horizons(N2, Nu)
    powers = [np.eye(n)]
    for _ in range(N2):
        powers.append(a @ powers[-1])
    Phi = np.vstack(powers[1:])
    Gamma = np.zeros((N2 * n, Nu * m))
    for j in range(N2):
        for i in range(min(j + 1, Nu)):
            if i < Nu - 1:
                blk = powers[j - i] @ b
            else:
                blk = sum((powers[j - l] @ b for l in range(Nu - 1, j + 1)), np.zeros((n, m)))
            Gamma[j * n : (j + 1) * n, i * m : (i + 1) * m] = blk
    return SSPCPrediction(ro(Phi), ro(Gamma))


def predictive_gain(
    A: ArrayLike,
    B: ArrayLike,
    Q: ArrayLike,
    R: ArrayLike,
    P: ArrayLike,
    N2: int,
    Nu: int,
) -> np.ndarray:
    """The unconstrained E-SSPC gain ``K`` (m, n): the first move is ``ũ_k = -K x_k``.

    Minimises ``Σ_{j=1}^{N2-1} x̂_jᵀ Q x̂_j + x̂_{N2}ᵀ P x̂_{N2} + Σ_{i=0}^{Nu-1} ũ_iᵀ R ũ_i``
    over the predictions of :func:`sspc_prediction` (003 eq. 27 with zero targets).
    """
    a = matrix("A", A, (None, None))
    n = a.shape[0]
    b = matrix("B", B, (n, None))
    m = b.shape[1]
    N2, Nu = esspc_horizons(N2, Nu)
    q, r, p = _weights(Q, R, P, n, m)
    pred = sspc_prediction(a, b, N2, Nu)
    Qbar, Rbar = _stacked(q, r, p, N2, Nu)
    G = pred.Gamma
    H = G.T @ Qbar @ G + Rbar
    F = G.T @ Qbar @ pred.Phi
    return ro(np.linalg.solve(H, F)[:m])


def terminal_weight(
    name: str,
    value: ArrayLike | None,
    terminal: str,
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
) -> np.ndarray:
    """The terminal weight ``name``: ``value`` when given, else the stage weight ``Q``
    (``terminal="stage"``) or the Riccati cost-to-go of ``(A, B, Q, R)``
    (``terminal="dare"``: the stabilizing DARE solution, so the unconstrained E-SSPC at
    that ``B`` is the infinite-horizon LQR)."""
    if value is not None:
        return esspc_weight(name, value, Q.shape[0], definite=False, what="terminal weight")
    if terminal == "stage":
        return Q
    if terminal != "dare":
        raise InvalidOptionError(
            f"terminal must be 'dare' (Riccati cost-to-go at hover) or 'stage' (P = Q), "
            f"got {terminal!r}."
        )

    return ro(lqr(StateSpace(A, B, dt=1.0), Q, R).P)


def _horizon(name: str, v: object) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or int(v) < 1:
        raise ParameterError(f"horizon {name} must be an integer >= 1, got {v!r}.")
    return int(v)


def esspc_horizons(
    N2: object, Nu: object, names: tuple[str, str] = ("N2", "Nu")
) -> tuple[int, int]:
    """``(N2, Nu)`` checked: integers >= 1 with ``Nu <= N2`` (ParameterError naming them by
    ``names`` otherwise)."""
    n2, nu = _horizon(names[0], N2), _horizon(names[1], Nu)
    if nu > n2:
        raise ParameterError(
            f"the control horizon {names[1]}={nu} cannot exceed the prediction horizon "
            f"{names[0]}={n2}."
        )
    return n2, nu


def esspc_weight(name: str, value: ArrayLike, n: int, *, definite: bool, what: str) -> np.ndarray:
    """A weight given as its diagonal (003 prints diagonals: n numbers, or a scalar when
    n == 1) or as an (n, n) matrix, checked as every design weight is
    (:func:`rotorlab.design._checks.weight_matrix`: finite, symmetric, semidefinite or
    definite, at most 1e150)."""
    a = real_array(name, value)
    if a.ndim == 1 and a.shape[0] == n:
        a = np.diag(a)
    return ro(weight_matrix(name, a, n, definite=definite, what=what).matrix)


def _weights(
    Q: ArrayLike, R: ArrayLike, P: ArrayLike, n: int, m: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (
        esspc_weight("Q", Q, n, definite=False, what="error weight"),
        esspc_weight("R", R, m, definite=True, what="input weight"),
        esspc_weight("P", P, n, definite=False, what="terminal weight"),
    )


def _stacked(
    q: np.ndarray, r: np.ndarray, p: np.ndarray, N2: int, Nu: int
) -> tuple[np.ndarray, np.ndarray]:
    """Block-diagonal ``Q̄ = diag(Q, ..., Q, P)`` (N2 blocks) and ``R̄ = diag(R, ..., R)``."""
    n = q.shape[0]
    Qbar = np.zeros((N2 * n, N2 * n))
    for j in range(N2):
        Qbar[j * n : (j + 1) * n, j * n : (j + 1) * n] = p if j == N2 - 1 else q
    return Qbar, np.kron(np.eye(Nu), r)


class ScaledGain(NamedTuple):
    """``Γ₀ᵀ Q̄ Γ₀``, ``Γ₀ᵀ Q̄ Φ``, ``R̄`` and the input size m, for ``B = b B₀``: the gain at
    ``b`` is the first m rows of ``(b² GQG + Rbar)⁻¹ b GQP`` (read-only arrays)."""

    GQG: np.ndarray
    GQP: np.ndarray
    Rbar: np.ndarray
    m: int


def scaled_gain(
    A: np.ndarray,
    B0: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    P: np.ndarray,
    N2: int,
    Nu: int,
) -> ScaledGain:
    """The parts of the gain at any ``b`` for ``B = b B0``: ``Γ(b) = b Γ₀``, so the gain at
    run time is a small solve (:class:`~rotorlab.laws.ESSPC` does it every sample)."""
    pred = sspc_prediction(A, B0, N2, Nu)
    Qbar, Rbar = _stacked(Q, R, P, N2, Nu)
    G = pred.Gamma
    return ScaledGain(ro(G.T @ Qbar @ G), ro(G.T @ Qbar @ pred.Phi), ro(Rbar), B0.shape[1])


def ro(a: ArrayLike) -> np.ndarray:
    """A read-only, C-contiguous float copy of ``a``."""
    return frozen(np.ascontiguousarray(a, dtype=float).copy())


def matrix(name: str, value: ArrayLike, shape: tuple[int | None, int | None]) -> np.ndarray:
    """A read-only finite matrix of ``shape`` (None: any size), errors naming ``name``."""
    return ro(as_matrix(name, value, shape))
