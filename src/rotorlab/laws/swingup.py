"""Energy-based swing-up of the wheel pendulum to [0 pi 0 0] with hand-over (002 sect. 6).

The law of the ``pendulum-swingup`` scenario (:mod:`rotorlab.scenarios.swingup`).

002 names the swing-up as future work. Here the second (passive) arm is swung up from
hanging down by pumping its energy with the first (actuated) arm, and the balancing law
of ``pendulum-lqr`` / ``pendulum-mpc`` at ``down-up`` takes over near the top.

Swing-up law (mode ``SWING``). With ``E2 = m2 L2^2 beta_dot^2 / 2 - m2 g L2 cos(beta)``
the energy of the second arm about its joint, its equation of motion (002 eq. 1.3, second
row) gives ``dE2/dt = beta_dot (-h12 alpha_ddot + m2 d L2 alpha_dot^2 sin(alpha - beta)
- c2 beta_dot)`` with ``h12 = m2 d L2 cos(alpha - beta)``. Commanding the first arm's
acceleration::

    alpha_ddot* = clip(-k_E eps beta_dot cos(alpha - beta), +-a_max) - k_p alpha - k_d alpha_dot
    eps = (E2_top - E2) / (m2 g L2),    E2_top = m2 g L2   (beta = pi at rest)

makes the pumping term ``k_E m2 d L2 eps beta_dot^2 cos^2(alpha - beta)`` push E2 towards
the top energy (``eps > 0`` adds energy, ``eps < 0`` removes it); the PD keeps the first
arm near alpha = 0. The acceleration is realized by collocated partial feedback
linearization: ``alpha_ddot`` is affine in u, ``alpha_ddot = a0(x) + a1(x) u`` (from the
model's ``f`` at u = 0 and u = 1), so ``u = clip((alpha_ddot* - a0) / a1, +-u_max)``.
Velocities come from backward differences of the measured angles.

Hand-over (mode ``BALANCE``): when ``|wrap(beta - pi)| < catch_beta``, ``|beta_dot| <
catch_rate`` and ``|wrap(alpha)| < catch_alpha``, the balancing law (002's Luenberger
observer + LQR or MPC designed at down-up) starts, its observer initialized at the current
angles and difference velocities. It hands back to the swing-up only when
``|wrap(beta - pi)| > release_beta`` (> catch_beta): the gap between the two thresholds
is the hysteresis that prevents chattering between the modes. The balancing law sees the
angles wrapped to the equilibrium's branch (beta = pi + wrap(beta - pi), alpha =
wrap(alpha)), so a swing that goes over the top more than once is balanced too.

Compiled form: :meth:`SwingUpLaw.compiled_kernel`, the same arithmetic composed with the
balancing law's kernel (the swing phase equals the NumPy loop bit for bit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import ParameterError
from rotorlab.laws.output_feedback import OutputFeedback
from rotorlab.models import WheelPendulum

__all__ = ["BALANCE", "SWING", "HandoverRule", "SwingUpLaw", "SwingUpState", "wrap"]

SWING = 0
BALANCE = 1


def wrap(angle: ArrayLike) -> np.ndarray:
    """Angle wrapped to ``[-pi, pi)``."""
    a = np.asarray(angle, dtype=float)
    return (a + np.pi) % (2.0 * np.pi) - np.pi  # type: ignore[no-any-return]


@dataclass(frozen=True)
class HandoverRule:
    """When to hand over to the balancing law and when to hand back (hysteresis).

    Parameters
    ----------
    catch_beta : float
        rad; hand over when ``|wrap(beta - pi)| < catch_beta`` ...
    catch_rate : float
        rad/s; ... and ``|beta_dot| < catch_rate`` ...
    catch_alpha : float
        rad; ... and ``|wrap(alpha)| < catch_alpha``.
    release_beta : float
        rad; hand back to the swing-up only when ``|wrap(beta - pi)| > release_beta``.
        Must exceed ``catch_beta`` (the hysteresis band).
    """

    catch_beta: float
    catch_rate: float
    catch_alpha: float
    release_beta: float

    def __post_init__(self) -> None:
        for k in ("catch_beta", "catch_rate", "catch_alpha", "release_beta"):
            v = float(getattr(self, k))
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"HandoverRule.{k} must be a positive number, got {v}.")
        if self.release_beta <= self.catch_beta:
            raise ParameterError(
                f"HandoverRule: release_beta = {self.release_beta} rad must exceed catch_beta "
                f"= {self.catch_beta} rad, else the modes chatter; widen the band."
            )

    def next_mode(self, mode: int, x: ArrayLike) -> int:
        """The mode after seeing the state (estimate) ``x = (alpha, beta, ., beta_dot)``."""
        xa = np.asarray(x, dtype=float)
        db = abs(float(wrap(xa[1] - np.pi)))
        if mode == SWING:
            near = (
                db < self.catch_beta
                and abs(float(xa[3])) < self.catch_rate
                and abs(float(wrap(xa[0]))) < self.catch_alpha
            )
            return BALANCE if near else SWING
        return SWING if db > self.release_beta else BALANCE


class SwingUpState(NamedTuple):
    """State of :class:`SwingUpLaw`: mode, previous measured angles, balancing-law state."""

    mode: int
    y_prev: np.ndarray | None
    balance: Any
    switches: int


@dataclass(frozen=True, eq=False)
class SwingUpLaw:
    """Energy swing-up, hand-over to a balancing output-feedback law (module docstring).

    Parameters
    ----------
    model : WheelPendulum
        The model the partial feedback linearization and the energy use.
    balance : OutputFeedback
        Balancing law at down-up: an estimator on the deviation model with the operating
        point ``x_eq`` (its estimator is re-initialized at the hand-over).
    rule : HandoverRule
    h : float
        Sample time (s), for the difference velocities.
    k_energy, k_p, k_d, accel_max : float
        Gains of the commanded first-arm acceleration (1/s... see the module docstring).
    u_max : float
        Torque bound of the swing-up command (N m, the plant's ``|u| <= u_max``).
    """

    model: WheelPendulum
    balance: OutputFeedback
    rule: HandoverRule
    h: float
    k_energy: float
    k_p: float
    k_d: float
    accel_max: float
    u_max: float
    _e_top: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        p = self.model.params
        object.__setattr__(self, "_e_top", float(p.m2 * p.g * p.L2))
        if not isinstance(self.balance, OutputFeedback) or self.balance.x_eq is None:
            raise ParameterError(
                "the balancing law of the swing-up must be an OutputFeedback with the "
                "equilibrium's operating point x_eq (its observer is started at the hand-over)."
            )
        if not (math.isfinite(self.u_max) and self.u_max > 0.0):
            raise ParameterError(f"u_max must be > 0 N m, got {self.u_max}.")

    @property
    def nin(self) -> int:
        """The measured angles."""
        return 2

    @property
    def nref(self) -> int:
        """The balancing law's alpha reference."""
        return 1

    @property
    def nout(self) -> int:
        """The motor torque."""
        return 1

    def init(self) -> SwingUpState:
        """Swing-up mode, no previous measurement."""
        return SwingUpState(SWING, None, None, 0)

    def energy_error(self, x: ArrayLike) -> float:
        """``eps = (E2_top - E2) / (m2 g L2)``: 2 hanging at rest, 0 at the top energy."""
        p = self.model.params
        xa = np.asarray(x, dtype=float)
        e2 = 0.5 * p.m2 * p.L2**2 * xa[3] ** 2 - p.m2 * p.g * p.L2 * math.cos(xa[1])
        return float((self._e_top - e2) / self._e_top)

    def swing_command(self, x: ArrayLike) -> float:
        """The swing-up torque for the state (estimate) ``x`` (module docstring)."""
        xa = np.asarray(x, dtype=float)
        eps = self.energy_error(xa)
        pump = -self.k_energy * eps * xa[3] * math.cos(xa[0] - xa[1])
        acc = float(np.clip(pump, -self.accel_max, self.accel_max))
        acc -= self.k_p * float(wrap(xa[0])) + self.k_d * xa[2]
        f0 = self.model.f(xa, [0.0])[2]
        f1 = self.model.f(xa, [1.0])[2]
        u_max = self.u_max
        return float(np.clip((acc - f0) / (f1 - f0), -u_max, u_max))

    def step(self, state: SwingUpState, y: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, Any]:
        """Command for the measured angles ``y`` and the alpha reference ``r``."""
        yp = y if state.y_prev is None else state.y_prev
        x_fd = np.array([y[0], y[1], (y[0] - yp[0]) / self.h, (y[1] - yp[1]) / self.h])
        mode = state.mode
        if mode == BALANCE:
            xb = self.balance.estimate_of(state.balance)  # the prediction x̂[k|k-1]
            new_mode = self.rule.next_mode(mode, np.array([y[0], y[1], xb[2], xb[3]]))
        else:
            new_mode = self.rule.next_mode(mode, x_fd)
        switches = state.switches + int(new_mode != mode)
        yw = np.array([float(wrap(y[0])), np.pi + float(wrap(y[1] - np.pi))])
        if new_mode == BALANCE:
            bal = state.balance
            if mode == SWING:  # hand-over: start the observer at the measured state
                est = self.balance.estimator
                x0 = np.array([yw[0], yw[1], x_fd[2], x_fd[3]]) - self.balance.x_eq
                bal = self.balance.init(estimator_state=est.init(x0))
            u, bal = self.balance.step(bal, yw, r)
            return u, SwingUpState(BALANCE, y.copy(), bal, switches)
        u = np.array([self.swing_command(x_fd)])
        return u, SwingUpState(SWING, y.copy(), None, switches)

    def estimate_of(self, state: SwingUpState) -> np.ndarray:
        """The balancing observer's prediction while balancing, NaN while swinging."""
        if state.balance is None:
            return np.full(4, np.nan)
        return self.balance.estimate_of(state.balance)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled law (controller role of :mod:`rotorlab.laws.kernels`): template
        :data:`_KERNEL` (:meth:`step`) and :data:`_RECORD` (:meth:`estimate_of`), children
        the balancing law's kernel and the model's (``f`` at u = 0 and 1 for the partial
        feedback linearization).

        State per run ``[mode, has y_prev, y_prev (2), switches | balancing law's state]``.
        While swinging the balancing law's state is held at its initial value (NumPy:
        None); at the hand-over its estimator's x̂ (the leading ``n`` columns of the
        estimator's kernel state) is set to the measured state, as ``estimator.init(x0)``
        does. The balancing law runs only at the samples where some run balances (all
        runs of a batch then; the swinging runs' results are dropped). The NumPy law
        takes one run at a time; the kernel runs each row of a batch as that run.
        """
        from rotorlab.sim.kernels import Kernel, kernel_of, readonly

        bk = kernel_of(self.balance, ctx, "balancing law")
        if isinstance(bk, str):
            return bk
        mk = kernel_of(self.model, ctx, "model")
        if isinstance(mk, str):
            return mk
        if "rhs" not in mk.functions:
            return "its model's kernel has no 'rhs' function"
        est = self.balance.estimator
        n = int(est.nstates)
        ek = bk.children[0] if bk.children else None
        if (
            ek is None
            or ek.functions.get("estimate_of") not in _LEADING_ESTIMATE
            or ek.n_state < n
            or n != 4
        ):
            return (
                "its balancing law's estimator kernel does not hold x̂ in its leading "
                "columns (the hand-over sets it)"
            )
        p = self.model.params
        rule = self.rule
        data = (
            float(self.h),
            (
                float(rule.catch_beta),
                float(rule.catch_rate),
                float(rule.catch_alpha),
                float(rule.release_beta),
            ),
            (
                float(self.k_energy),
                float(self.k_p),
                float(self.k_d),
                float(self.accel_max),
                float(self.u_max),
            ),
            # energy_error's products in its order: (0.5 m2) L2^2, (m2 g) L2 = E2_top
            (float(0.5 * p.m2 * p.L2**2), float(p.m2 * p.g * p.L2), self._e_top),
            # the exponent of beta_dot ** 2 as a run-time number: libm's pow, as NumPy's
            # scalar power (numba folds a literal 2 into x * x, which may round otherwise)
            2.0,
            readonly(self.balance.x_eq),
            readonly(bk.state),
            len(tuple(getattr(self.model, "disturbances", ()))),
        )
        n0 = np.zeros((ctx.n_runs, _NS))
        return Kernel(
            functions={
                "step": _KERNEL.replace("@NS@", str(_NS)),
                "estimate": _RECORD.replace("@NS@", str(_NS)),
            },
            data=data,
            state=np.concatenate([n0, bk.state], axis=1),
            children=(bk, mk),
            label="SwingUpLaw",
        )


# The estimator kernels whose state leads with x̂[k|k-1] (their estimate_of copies it)
_LEADING_ESTIMATE = frozenset(
    f"rotorlab.laws.{m}"
    for m in (
        "kernels:gain_estimate_of",
        "kernels:copy_estimate",
        "kernels:leading_estimate_of",
        "nonlinear_kernels:nkf_estimate_of",
    )
)
# The kernel state's own columns: mode, has y_prev, y_prev (2), switches
_NS = 5

# The compiled SwingUpLaw.step (rotorlab.sim.kernels templates): p = (own data,
# balancing law's data, model data); own data (h, rule, gains, energy constants, 2.0,
# x_eq, the balancing law's initial state (N, nb), model disturbances); S = [mode,
# has_prev, y_prev (2), switches | balancing state]. Each row as step: the difference
# velocities, the mode (HandoverRule.next_mode), then the balancing law (reset and its
# x̂ set at a hand-over) or swing_command.
_KERNEL = """
def {name}(p, S, Y, R, U):
    own = p[0]
    h = own[0]
    catch_beta, catch_rate, catch_alpha, release_beta = own[1]
    k_energy, k_p, k_d, accel_max, u_max = own[2]
    c_kin, c_pot, e_top = own[3]
    two = own[4]
    x_eq = own[5]
    S0 = own[6]
    nd = own[7]
    N = Y.shape[0]
    nb = S0.shape[1]
    pi = np.pi
    tau = 2.0 * np.pi
    Sb = S[:, @NS@:]
    YW = np.empty((N, 2))
    UB = np.empty((N, U.shape[1]))
    xfd = np.empty((N, 4))
    new = np.empty(N, dtype=np.int64)
    any_bal = False
    for i in range(N):
        y0 = Y[i, 0]
        y1 = Y[i, 1]
        if S[i, 1] != 0.0:
            yp0 = S[i, 2]
            yp1 = S[i, 3]
        else:
            yp0 = y0
            yp1 = y1
        xfd[i, 0] = y0
        xfd[i, 1] = y1
        xfd[i, 2] = (y0 - yp0) / h
        xfd[i, 3] = (y1 - yp1) / h
        mode = int(S[i, 0])
        db = abs(((y1 - pi) + pi) % tau - pi)
        if mode == 1:
            nm = 0 if db > release_beta else 1
        else:
            wa = abs((y0 + pi) % tau - pi)
            near = db < catch_beta and abs(xfd[i, 3]) < catch_rate and wa < catch_alpha
            nm = 1 if near else 0
        new[i] = nm
        if nm != mode:
            S[i, 4] = S[i, 4] + 1.0
        YW[i, 0] = (y0 + pi) % tau - pi
        YW[i, 1] = pi + (((y1 - pi) + pi) % tau - pi)
        if nm == 1:
            any_bal = True
        if nm != 1 or mode != 1:  # swinging (NumPy: no balancing state) or a hand-over
            for c in range(nb):
                Sb[i, c] = S0[i, c]
        if nm == 1 and mode != 1:  # estimator.init(x0) at the measured state
            Sb[i, 0] = YW[i, 0] - x_eq[0]
            Sb[i, 1] = YW[i, 1] - x_eq[1]
            Sb[i, 2] = xfd[i, 2] - x_eq[2]
            Sb[i, 3] = xfd[i, 3] - x_eq[3]
    if any_bal:
        {c0.step}(p[1], Sb, YW, R, UB)
    xi = np.empty(4)
    ui = np.zeros(1)
    dz = np.zeros(nd)
    fo = np.empty(4)
    for i in range(N):
        if new[i] == 1:
            U[i, 0] = UB[i, 0]
        else:
            for c in range(4):
                xi[c] = xfd[i, c]
            e2 = c_kin * xi[3] ** two - c_pot * math.cos(xi[1])
            eps = (e_top - e2) / e_top
            pump = -k_energy * eps * xi[3] * math.cos(xi[0] - xi[1])
            acc = min(max(pump, -accel_max), accel_max)
            acc -= k_p * ((xi[0] + pi) % tau - pi) + k_d * xi[2]
            ui[0] = 0.0
            {c1.rhs}(p[2], xi, ui, dz, fo)
            f0 = fo[2]
            ui[0] = 1.0
            {c1.rhs}(p[2], xi, ui, dz, fo)
            f1 = fo[2]
            v = (acc - f0) / (f1 - f0)
            U[i, 0] = min(max(v, -u_max), u_max) if v == v else v
        S[i, 0] = float(new[i])
        S[i, 1] = 1.0
        S[i, 2] = Y[i, 0]
        S[i, 3] = Y[i, 1]
"""

# estimate_of: the balancing law's recorded estimate while balancing, NaN while swinging.
_RECORD = """
def {name}(p, S, E):
    N = E.shape[0]
    balancing = False
    for i in range(N):
        if S[i, 0] == 1.0:
            balancing = True
    if balancing:
        {c0.estimate}(p[1], S[:, @NS@:], E)
    for i in range(N):
        if S[i, 0] != 1.0:
            for c in range(E.shape[1]):
                E[i, c] = np.nan
"""
