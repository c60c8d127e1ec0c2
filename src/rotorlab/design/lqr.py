"""Linear-quadratic regulators: infinite horizon (``lqr``), finite horizon, integral (``lqi``).

Sign convention (docs/conventions.md): the law is ``u = u_eq - K (x - x_eq)``, so ``A - B K`` is
the closed loop, as in MATLAB's ``lqr``/``dlqr`` and python-control. Reference 000
writes ``u = K x`` with ``K = -dlqr(A, B, Q, R, 0)`` and ``A + B K`` stable: its K is
the negative of the K returned here.

Costs minimized (``N`` is the state-input cross weight, zero when omitted):

- continuous: ``J = integral of x^T Q x + u^T R u + 2 x^T N u dt``;
- discrete:   ``J = sum over k of x_k^T Q x_k + u_k^T R u_k + 2 x_k^T N u_k``.

Before solving, every routine checks the weights (Q symmetric positive semidefinite,
R symmetric positive definite, the joint weight [[Q, N], [N^T, R]] semidefinite),
stabilizability of (A, B) and detectability of (Q^1/2, A) (with a cross term, of
((Q - N R^-1 N^T)^1/2, A - B R^-1 N^T)); after solving, it checks the Riccati residual
and that A - B K is stable. Each failure has its own exception (see
:mod:`rotorlab.errors`); python-control issue #252 is the complaint that these checks
are usually missing. The stabilizability / detectability checks cost one
eigendecomposition in the common case (see :mod:`rotorlab.design._checks`).

Solver: SciPy's extended-pencil (Arnold-Laub) algorithm for the stabilizing solution,
run directly on LAPACK (balancing ``dgebal``, ordered QZ ``dgges``) once the inputs are
validated here; see :func:`_solve_are`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike
from scipy.linalg import lapack

from rotorlab.design._checks import (
    Weight,
    check_system,
    cross_matrix,
    format_modes,
    mode_margin,
    mode_states,
    problem_margin,
    psd_factor,
    require_semidefinite,
    result_array,
    stability_region,
    symmetric_eig,
    unstable_uncontrollable_modes,
    weight_matrix,
)
from rotorlab.errors import (
    DimensionError,
    DomainError,
    InvalidOptionError,
    NotDetectableError,
    NotStabilizableError,
    ParameterError,
    RiccatiError,
)
from rotorlab.linear.analysis import eigenvalue_condition, is_stable_eigenvalue
from rotorlab.linear.augment import with_integral_action
from rotorlab.linear.statespace import StateSpace

__all__ = ["FiniteHorizonLQR", "LQIDesign", "LQRDesign", "lqi", "lqr", "lqr_finite"]

RESIDUAL_RTOL = 1e-6
"""Largest relative Riccati residual accepted from the solver before RiccatiError."""


# --------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class LQRDesign:
    """An infinite-horizon LQR design; the law is ``u = u_eq - K (x - x_eq)``.

    Attributes
    ----------
    K : (m, n) ndarray
        State-feedback gain; ``A - B K`` is the closed loop. Reference 000's gain
        (``u = K x``) is ``-K``.
    P : (n, n) ndarray
        Stabilizing solution of the Riccati equation (symmetric, positive semidefinite);
        the optimal cost from x0 is ``x0^T P x0``.
    poles : (n,) complex ndarray
        Closed-loop eigenvalues ``eig(A - B K)`` (rad/s if continuous, z-plane if discrete).
    dt : float or None
        Sample time of the design (None: continuous).
    states, inputs : tuple of str
        Names of the columns and rows of K.
    riccati_residual : float
        Residual of the Riccati equation at P, relative to the size of its terms.
    """

    K: np.ndarray
    P: np.ndarray
    poles: np.ndarray
    dt: float | None
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    riccati_residual: float

    def __post_init__(self) -> None:
        n, m = len(self.states), len(self.inputs)
        object.__setattr__(self, "K", result_array("K", self.K, (m, n)))
        object.__setattr__(self, "P", result_array("P", self.P, (n, n)))
        object.__setattr__(self, "poles", result_array("poles", self.poles, (n,), complex))
        object.__setattr__(self, "riccati_residual", float(self.riccati_residual))


@dataclass(frozen=True, eq=False)
class FiniteHorizonLQR:
    """Time-varying gains of the finite-horizon discrete LQR (reference 000).

    The law is ``u_k = -K[k] x_k`` for ``k = 0 .. horizon-1`` (reference 000 writes
    ``u_k = K_k x_k`` with its ``K_k = -K[k]``); the optimal cost from ``x_0`` is
    ``x_0^T P[0] x_0``.

    Attributes
    ----------
    K : (horizon, m, n) ndarray
        Gains K_0 .. K_{N-1}.
    P : (horizon + 1, n, n) ndarray
        Cost-to-go matrices P_0 .. P_N, with ``P[N] = Qf``.
    horizon : int
    dt : float
    states, inputs : tuple of str
    """

    K: np.ndarray
    P: np.ndarray
    horizon: int
    dt: float
    states: tuple[str, ...]
    inputs: tuple[str, ...]

    def __post_init__(self) -> None:
        n, m, h = len(self.states), len(self.inputs), self.horizon
        object.__setattr__(self, "K", result_array("K", self.K, (h, m, n)))
        object.__setattr__(self, "P", result_array("P", self.P, (h + 1, n, n)))


@dataclass(frozen=True, eq=False)
class LQIDesign:
    """LQR with integral action on tracked outputs; the law is ``u = -Kx x - Kz z``.

    The integrator states z follow :func:`rotorlab.linear.with_integral_action`:

    - discrete: ``z[k+1] = z[k] + r[k] - y_s[k]`` (reference 000); with ``u = -Kx x - Kz z``;
    - continuous: ``z' = y_s - r`` (reference 001 eq. 48); with ``u = -Kx x - Kz z``.

    (Reference 000 writes ``u = Kx x + Kz z`` with its gains the negatives of these.)
    With an equilibrium (x_eq, u_eq) the law is ``u = u_eq - Kx (x - x_eq) - Kz z``.

    Attributes
    ----------
    Kx : (m, n) ndarray
    Kz : (m, q) ndarray
    K : (m, n + q) ndarray
        ``[Kx, Kz]``, the LQR gain of the augmented system.
    P : (n + q, n + q) ndarray
        Riccati solution of the augmented problem.
    poles : (n + q,) complex ndarray
        ``eig(A_aug - B_aug K)``.
    augmented : StateSpace
        The augmented system (states ``[x, z]``, inputs ``[u, r]``, outputs ``[y, z]``).
    outputs : tuple of str
        Names of the tracked outputs, in the order of z.
    dt : float or None
    riccati_residual : float
    """

    Kx: np.ndarray
    Kz: np.ndarray
    K: np.ndarray
    P: np.ndarray
    poles: np.ndarray
    augmented: StateSpace
    outputs: tuple[str, ...]
    dt: float | None
    riccati_residual: float

    def __post_init__(self) -> None:
        nq = self.augmented.nstates
        q = len(self.outputs)
        n = nq - q
        m = self.augmented.ninputs - q
        object.__setattr__(self, "Kx", result_array("Kx", self.Kx, (m, n)))
        object.__setattr__(self, "Kz", result_array("Kz", self.Kz, (m, q)))
        object.__setattr__(self, "K", result_array("K", self.K, (m, nq)))
        object.__setattr__(self, "P", result_array("P", self.P, (nq, nq)))
        object.__setattr__(self, "poles", result_array("poles", self.poles, (nq,), complex))
        if not np.array_equal(self.K, np.hstack([self.Kx, self.Kz])):
            raise DimensionError("K must equal [Kx, Kz].")


# --------------------------------------------------------------------------- core
def _stable_lhp(alphar: float, alphai: float, beta: float) -> bool:
    """QZ selector: generalized eigenvalue (alphar + i alphai) / beta in Re < 0."""
    return beta != 0.0 and alphar / beta < 0.0


def _stable_iuc(alphar: float, alphai: float, beta: float) -> bool:
    """QZ selector: generalized eigenvalue strictly inside the unit circle."""
    return beta != 0.0 and alphar * alphar + alphai * alphai < beta * beta


def _solve_are(
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    S: np.ndarray | None,
    dt: float | None,
) -> np.ndarray:
    """Stabilizing Riccati solution by the extended-pencil (Arnold-Laub) method.

    This is the algorithm of :func:`scipy.linalg.solve_continuous_are` /
    :func:`scipy.linalg.solve_discrete_are` (the (2n+m)-order pencil, compressed by a QR
    of its last m columns, balanced, ordered by QZ), run on already validated float
    arrays: SciPy's own argument checks, which the callers here have done, cost about a
    third of its run time on 15-state problems. Results agree with SciPy's to round-off
    (tested against python-control, which calls SciPy). Raises LinAlgError when the
    ordered basis is singular or the pencil has eigenvalues on the stability boundary.
    """
    n, m = B.shape
    size = 2 * n + m
    H = np.zeros((size, size))
    J = np.zeros((size, size))
    H[:n, :n] = A
    H[:n, 2 * n :] = B
    H[n : 2 * n, :n] = -Q
    H[2 * n :, 2 * n :] = R
    if S is not None:
        H[n : 2 * n, 2 * n :] = -S
        H[2 * n :, :n] = S.T
    diag = np.arange(n)
    if dt is None:  # pencil [[A, 0, B], [-Q, -A^T, -S], [S^T, B^T, R]] - s diag(I, I, 0)
        H[n : 2 * n, n : 2 * n] = -A.T
        H[2 * n :, n : 2 * n] = B.T
        J[diag, diag] = 1.0
        J[diag + n, diag + n] = 1.0
    else:  # [[A, 0, B], [-Q, I, -S], [S^T, 0, R]] - z [[I, 0, 0], [0, A^T, 0], [0, -B^T, 0]]
        H[diag + n, diag + n] = 1.0
        J[diag, diag] = 1.0
        J[n : 2 * n, n : 2 * n] = A.T
        J[2 * n :, n : 2 * n] = -B.T
    # Balancing (as SciPy): symmetric powers of two on the x and costate blocks.
    Mabs = np.abs(H) + np.abs(J)
    np.fill_diagonal(Mabs, 0.0)
    sca = lapack.dgebal(Mabs, scale=1, permute=0)[3]  # = scipy.linalg.matrix_balance's scale
    balanced = bool(np.any(sca != 1.0))  # LAPACK scales are exact powers of two
    if balanced:
        lg = np.log2(sca)
        half = np.round((lg[n : 2 * n] - lg[:n]) / 2)
        sca = 2.0 ** np.concatenate([half, -half, lg[2 * n :]])
        scale = sca[:, None] / sca[None, :]
        H *= scale
        J *= scale
    q = scipy.linalg.qr(H[:, -m:], check_finite=False)[0][:, m:]
    H2 = q.T @ H[:, : 2 * n]
    J2 = q.T @ J[:, : 2 * n]
    # Ordered real QZ in one LAPACK call (dgges with an eigenvalue selector), which is what
    # scipy.linalg.ordqz computes in two (dgges, then dtgsen) plus argument checks.
    select = _stable_lhp if dt is None else _stable_iuc
    res = lapack.dgges(
        select, H2, J2, lwork=max(1, 8 * 2 * n + 16), sort_t=1, overwrite_a=1, overwrite_b=1
    )
    sdim, u, info = res[2], res[7], res[-1]
    if info != 0 or sdim != n:
        raise np.linalg.LinAlgError(
            f"the ordered QZ decomposition found {sdim} stable eigenvalues of the "
            f"{2 * n}-order pencil where {n} are needed (LAPACK dgges info {info}): "
            "eigenvalues on or too close to the stability boundary"
        )
    u00, u10 = u[:n, :n], u[n:, :n]
    sym = u00.T @ u10
    if np.linalg.norm(sym - sym.T, 1) > max(np.spacing(1000.0), 0.1 * np.linalg.norm(sym, 1)):
        raise np.linalg.LinAlgError(
            "the Hamiltonian/symplectic pencil has eigenvalues too close to the stability boundary"
        )
    X = np.linalg.solve(u00.T, u10.T).T  # u10 u00^-1
    if balanced:
        X *= sca[:n, None] * sca[:n]
    return 0.5 * (X + X.T)


def riccati(
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    S: np.ndarray | None,
    dt: float | None,
    what: str,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Solve the control-form Riccati equation and verify the answer (private core).

    Continuous: ``A^T P + P A - (P B + S) R^-1 (B^T P + S^T) + Q = 0``,
    ``K = R^-1 (B^T P + S^T)``. Discrete: ``P = A^T P A - (A^T P B + S)
    (R + B^T P B)^-1 (B^T P A + S^T) + Q``, ``K = (R + B^T P B)^-1 (B^T P A + S^T)``.
    Returns ``(P, K, eig(A - B K), relative residual)``; raises RiccatiError when the
    solver fails, the residual exceeds :data:`RESIDUAL_RTOL` or A - B K is not stable.
    """
    try:
        P = _solve_are(A, B, Q, R, S, dt)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise RiccatiError(
            f"the {what} Riccati solver failed although the weights are valid and the "
            f"stabilizability/detectability checks passed ({exc}); the problem is "
            "numerically ill-conditioned: rescale the states (similar magnitudes) and the "
            "weights, or move modes away from the stability boundary."
        ) from exc
    PB = P @ B
    cross = PB.T if S is None else PB.T + S.T  # B^T P + S^T  (m x n)
    if dt is None:
        K = np.linalg.solve(R, cross)
        AtP = A.T @ P
        res = AtP + AtP.T - (cross.T @ K) + Q
        scale = (
            np.linalg.norm(Q) + 2 * np.linalg.norm(AtP) + np.linalg.norm(cross) * np.linalg.norm(K)
        )
    else:
        cross = cross @ A if S is None else PB.T @ A + S.T  # B^T P A + S^T
        K = np.linalg.solve(R + B.T @ PB, cross)
        AtPA = A.T @ P @ A
        res = AtPA - P - cross.T @ K + Q
        scale = (
            np.linalg.norm(Q)
            + np.linalg.norm(P)
            + np.linalg.norm(AtPA)
            + np.linalg.norm(cross) * np.linalg.norm(K)
        )
    residual = float(np.linalg.norm(res) / scale) if scale > 0 else 0.0
    poles, kappa = eigenvalue_condition(A - B @ K)
    if not np.isfinite(residual) or residual > RESIDUAL_RTOL:
        raise RiccatiError(
            f"the {what} Riccati solution does not satisfy its equation: relative residual "
            f"{residual:.3g} > {RESIDUAL_RTOL:g}; the problem is numerically ill-conditioned: "
            "rescale the states and weights to similar magnitudes."
        )
    # Round-off margin of each closed-loop eigenvalue, 100 eps ||A - B K|| kappa (see
    # rotorlab.linear.analysis), not absolute: CAREX #14's -5e-13 +- 1j is stable.
    size = float(np.linalg.norm(A - B @ K, 2))
    stable = is_stable_eigenvalue(poles, dt, scale=size, condition=kappa)
    if not np.all(stable):
        margin = problem_margin(poles[~stable], dt, size, kappa[~stable])
        raise RiccatiError(
            f"the {what} Riccati solver returned a non-stabilizing solution: closed-loop "
            f"eigenvalue(s) {format_modes(poles[~stable])} are "
            f"{stability_region(dt, margin)}; the "
            "problem is numerically ill-conditioned (modes very close to the stability "
            "boundary, or weights of very different magnitudes): rescale, or move those modes."
        )
    return P, K, poles, residual


def _lqr_weights(
    sys: StateSpace, Q: ArrayLike, R: ArrayLike, N: ArrayLike | None
) -> tuple[Weight, Weight, np.ndarray | None]:
    n, m = sys.nstates, sys.ninputs
    q = weight_matrix("Q", Q, n, definite=False, what="state weight")
    r = weight_matrix("R", R, m, definite=True, what="input weight")
    nm = None if N is None else cross_matrix("N", N, n, m, "state-input cross weight")
    return q, r, nm


def _check_lqr_pair(sys: StateSpace, q: Weight, r: Weight, N: np.ndarray | None) -> None:
    """Stabilizability of (A, B) and detectability of (Q_eff^1/2, A_eff)."""
    A, B, dt = sys.A, sys.B, sys.dt
    modes = unstable_uncontrollable_modes(A, B, dt)
    if modes.size:
        margin = mode_margin(A, modes, dt)
        raise NotStabilizableError(
            f"(A, B) is not stabilizable: the eigenvalue(s) {format_modes(modes)} of A are "
            f"{stability_region(dt, margin)} and no input moves them (PBH test), so no state "
            "feedback can stabilize them and the Riccati equation has no stabilizing solution. "
            "Remedy: "
            "add an actuator that reaches these modes (a column of B), or remove the "
            "uncontrollable unstable states from the model if they are not physical."
        )
    if N is None:
        qe, Ae, label = q, A, "(Q^1/2, A)"
    else:
        with np.errstate(over="ignore", invalid="ignore"):  # judged just below
            RinvNt = np.linalg.solve(r.matrix, N.T)
            NRN = N @ RinvNt
            Ae = A - B @ RinvNt
        if not (np.all(np.isfinite(NRN)) and np.all(np.isfinite(Ae))):
            raise ParameterError(
                "N R^-1 N^T or B R^-1 N^T overflows the float range (the cross weight N is "
                "huge beside the input weight R), so the joint weight [[Q, N], [N^T, R]] cannot be "
                "checked and the Riccati equation cannot be solved in floating point. "
                "Remedy: rescale the inputs or states so that N R^-1 N^T stays below 1e300 "
                "(for instance R and N of similar scale to Q)."
            )
        qe = symmetric_eig("Q - N R^-1 N^T", q.matrix - NRN)
        require_semidefinite(
            "Q - N R^-1 N^T",
            qe,
            what="Schur complement of the joint weight [[Q, N], [N^T, R]]",
            fix="the joint weight [[Q, N], [N^T, R]] must be positive semidefinite: reduce "
            "the cross weight N or increase Q",
        )
        label = "((Q - N R^-1 N^T)^1/2, A - B R^-1 N^T)"
    if qe.is_definite:
        return  # a definite weight sees every mode
    F = psd_factor(qe)
    modes = unstable_uncontrollable_modes(Ae.T, F.T, dt)
    if modes.size:
        states = sorted({s for lam in modes for s in mode_states(Ae, F, lam, sys.states)})
        margin = mode_margin(Ae.T, modes, dt)
        raise NotDetectableError(
            f"{label} is not detectable: the mode(s) {format_modes(modes)} are "
            f"{stability_region(dt, margin)} and the state weight does not see them, so the "
            "optimal control would leave them unstable at zero cost (no stabilizing optimum). "
            f"Remedy: weight those states in Q (give positive weight to {states}, e.g. raise "
            "their diagonal entries of Q)."
        )


# --------------------------------------------------------------------------- public
def lqr(sys: StateSpace, Q: ArrayLike, R: ArrayLike, N: ArrayLike | None = None) -> LQRDesign:
    """Infinite-horizon linear-quadratic regulator, continuous or discrete by ``sys.dt``.

    Parameters
    ----------
    sys : StateSpace
        The plant ``x' = A x + B u`` (``dt=None``) or ``x[k+1] = A x[k] + B u[k]``.
    Q : (n, n) array_like
        State weight, symmetric positive semidefinite (a scalar only if n = 1; for a
        diagonal write ``np.diag([...])``).
    R : (m, m) array_like
        Input weight, symmetric positive definite.
    N : (n, m) array_like, optional
        State-input cross weight (cost term ``2 x^T N u``); zero when omitted.

    Returns
    -------
    LQRDesign
        ``K`` with the law ``u = -K x`` (``u = u_eq - K (x - x_eq)`` about an
        equilibrium), so ``A - B K`` is stable. Continuous:
        ``K = R^-1 (B^T P + N^T)`` with P solving ``A^T P + P A - (P B + N) R^-1
        (B^T P + N^T) + Q = 0``. Discrete: ``K = (R + B^T P B)^-1 (B^T P A + N^T)`` with
        ``P = A^T P A - (A^T P B + N) (R + B^T P B)^-1 (B^T P A + N^T) + Q``.
        This is MATLAB's and python-control's ``lqr``/``dlqr`` K; reference 000 uses
        ``u = K x`` with ``K = -dlqr(...)``, i.e. minus this K.

    Raises
    ------
    DimensionError, NonFiniteError
        Wrong shapes, NaN or inf.
    InvalidWeightError
        Q not symmetric positive semidefinite, R not symmetric positive definite, or the
        joint weight [[Q, N], [N^T, R]] indefinite.
    NotStabilizableError
        An eigenvalue of A outside the stable region is uncontrollable.
    NotDetectableError
        An eigenvalue of A outside the stable region (or on its boundary) is not seen by
        the weight Q (with N: by Q - N R^-1 N^T on A - B R^-1 N^T).
    RiccatiError
        The solver failed numerically (residual too large or A - B K not stable).
    """
    sys = check_system("lqr", sys)
    q, r, nm = _lqr_weights(sys, Q, R, N)
    _check_lqr_pair(sys, q, r, nm)
    P, K, poles, residual = riccati(sys.A, sys.B, q.matrix, r.matrix, nm, sys.dt, "LQR")
    return LQRDesign(
        K=K,
        P=P,
        poles=poles,
        dt=sys.dt,
        states=sys.states,
        inputs=sys.inputs,
        riccati_residual=residual,
    )


def riccati_step(
    P: np.ndarray, A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One step of the discrete Riccati recursion: ``(K, P')`` from ``P`` (no checks).

    ``K = (R + Bᵀ P B)⁻¹ Bᵀ P A`` and ``P' = Q + Kᵀ R K + (A - B K)ᵀ P (A - B K)``
    (the Joseph-like form, symmetrized: P' stays symmetric positive semidefinite in
    floating point). Iterated from any P >= 0 of a stabilizable, detectable system it
    converges to :func:`lqr`'s P; :func:`lqr_finite` runs it backwards over a horizon and
    :class:`rotorlab.laws.ScheduledStateFeedback` forwards along a reference.
    """
    PB = P @ B
    K = np.linalg.solve(R + B.T @ PB, PB.T @ A)
    Acl = A - B @ K
    Pn = Q + K.T @ R @ K + Acl.T @ P @ Acl
    return K, 0.5 * (Pn + Pn.T)


def lqr_finite(
    sys: StateSpace, Q: ArrayLike, R: ArrayLike, Qf: ArrayLike, horizon: int
) -> FiniteHorizonLQR:
    """Finite-horizon discrete LQR by the backward Riccati recursion of reference 000.

    Minimizes ``x_N^T Qf x_N + sum_{k<N} x_k^T Q x_k + u_k^T R u_k`` (000 carries a
    factor 1/2 on the whole cost, which changes nothing) over ``x_{k+1} = A x_k + B u_k``.
    With ``P_N = Qf`` and for ``k = N-1, ..., 0``:

    ``K_k = (R + B^T P_{k+1} B)^-1 B^T P_{k+1} A``,
    ``P_k = Q + K_k^T R K_k + (A - B K_k)^T P_{k+1} (A - B K_k)``,

    which equals 000's ``P_k = Q + A^T (I + P_{k+1} B R^-1 B^T)^-1 P_{k+1} A`` (the form
    used here keeps P_k symmetric positive semidefinite in floating point). The law is
    ``u_k = -K_k x_k``; 000's ``K_k = -R^-1 B^T (I + P_{k+1} B R^-1 B^T)^-1 P_{k+1} A``
    is minus this gain. As the horizon grows, K_0 tends to :func:`lqr`'s K.

    Parameters
    ----------
    sys : StateSpace
        A discrete system (``dt > 0``); a continuous one raises DomainError.
    Q, Qf : (n, n) array_like
        Stage and terminal state weights, symmetric positive semidefinite.
    R : (m, m) array_like
        Input weight, symmetric positive definite.
    horizon : int
        Number of steps N >= 1.

    Returns
    -------
    FiniteHorizonLQR
        ``K`` of shape (N, m, n) and ``P`` of shape (N + 1, n, n).
    """
    sys = check_system("lqr_finite", sys)
    if sys.dt is None:
        raise DomainError(
            "lqr_finite is the discrete-time recursion of reference 000 and needs a discrete "
            "system; discretize first, e.g. sys.discretize(dt, method='zoh')."
        )
    if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)) or horizon < 1:
        raise InvalidOptionError(
            f"horizon must be a positive integer number of steps, got {horizon!r}."
        )
    horizon = int(horizon)
    n, m = sys.nstates, sys.ninputs
    q = weight_matrix("Q", Q, n, definite=False, what="state weight").matrix
    r = weight_matrix("R", R, m, definite=True, what="input weight").matrix
    qf = weight_matrix("Qf", Qf, n, definite=False, what="terminal state weight").matrix
    A, B = sys.A, sys.B
    Ks = np.empty((horizon, m, n))
    Ps = np.empty((horizon + 1, n, n))
    Ps[horizon] = qf
    for k in range(horizon - 1, -1, -1):
        Ks[k], Ps[k] = riccati_step(Ps[k + 1], A, B, q, r)
    return FiniteHorizonLQR(
        K=Ks, P=Ps, horizon=horizon, dt=sys.dt, states=sys.states, inputs=sys.inputs
    )


def lqi(
    sys: StateSpace, Q: ArrayLike, R: ArrayLike, outputs: Sequence[str] | None = None
) -> LQIDesign:
    """LQR with integral action on the named outputs (default: all), continuous or discrete.

    The plant is augmented by :func:`rotorlab.linear.with_integral_action` (discrete
    ``z[k+1] = z[k] + r[k] - y_s[k]``, continuous ``z' = y_s - r``) and :func:`lqr` is
    solved for the augmented state ``[x, z]`` driven by the plant inputs only. The law is
    ``u = -Kx x - Kz z`` in both domains (about an equilibrium,
    ``u = u_eq - Kx (x - x_eq) - Kz z``); because the closed loop
    ``A_aug - B_aug [Kx, Kz]`` is stable, a constant reference r and constant
    disturbances give ``y_s -> r`` (z settles, so its input r - y_s vanishes).
    Reference 000 writes ``u = Kx x + Kz z`` with the negatives of these gains. MATLAB's
    ``lqi`` integrates ``r - y`` (continuous) and ``Ts (r - y)`` (discrete), so its Kz
    differs from this one by a sign (continuous) or a scaling (discrete); compare designs
    on the same augmented matrices.

    Parameters
    ----------
    sys : StateSpace
    Q : (n + q, n + q) array_like
        Weight on ``[x, z]``, symmetric positive semidefinite; it must weight the
        integrators (else they are undetectable: NotDetectableError).
    R : (m, m) array_like
        Input weight, symmetric positive definite.
    outputs : sequence of str, optional
        Names of the outputs to integrate; q = their number.

    Raises
    ------
    NotStabilizableError
        Also when an integrator cannot be driven: more tracked outputs than inputs, or
        a plant zero at s = 0 (continuous) / z = 1 (discrete) of the tracked channels.
    """
    sys = check_system("lqi", sys)
    augmented = with_integral_action(sys, outputs)
    plant = augmented.select(inputs=sys.inputs)
    n = sys.nstates
    tracked = tuple(sys.outputs) if outputs is None else tuple(outputs)
    try:
        d = lqr(plant, Q, R)
    except NotStabilizableError as exc:
        raise NotStabilizableError(
            f"{exc} For integral action this means the integrators of "
            f"{list(tracked)} cannot all be driven: track at most "
            "as many outputs as there are inputs, and none whose static gain from u is zero "
            "(a plant zero at s = 0 / z = 1)."
        ) from exc
    return LQIDesign(
        Kx=d.K[:, :n],
        Kz=d.K[:, n:],
        K=d.K,
        P=d.P,
        poles=d.poles,
        augmented=augmented,
        outputs=tracked,
        dt=sys.dt,
        riccati_residual=d.riccati_residual,
    )
