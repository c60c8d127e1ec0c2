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
