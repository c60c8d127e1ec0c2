"""000's navigation controller (section X): position and heading to the RC signals of the
attitude loop, with integrators, velocity (and acceleration) feedback and bumpless
transfer.

000 replaces the remote control by an auto-pilot with "manipulated variables the pitch
command u_p, the roll command u_r, the throttle command u_t" (and a yaw command it
disregards), ``u = u⁰ + K (x̂ - x_ref)`` per axis about equilibrium values. Here, with
the gains of :func:`rotorlab.design.navigation_lqi` (LQI per axis on ``(p, v, a)``) and
docs/conventions.md's sign ``u = u⁰ - Kx (x - x_ref) - Kz z``::

    e_j   = (p_j - p_ref_j, v_j, a_j)                       j = x, y, z (world frame)
    α_j   = -Kx_h e_j - Kz_h z_j                            j = x, y  [m/s², world]
    (α_f, α_l) = Rz(ψ̂)ᵀ (α_x, α_y)                          heading frame (forward, left)
    u_p = θ_r = atan(α_f / g),   u_r = φ_r = -atan(α_l / g)  [rad], |·| <= max_tilt
    u_t = c   = c⁰ - Kx_v e_z - Kz_v z_z                    [1], within throttle_limits
    ψ̇_r = clip(yaw_gain · wrap(ψ_ref - ψ̂), ±max_yaw_rate)    [rad/s]
    z_j+  = z_j + p_ref_j - p_j                             on held, unsaturated axes

Signs (body x forward, y left, z up; :mod:`rotorlab.models.eagle`): a positive pitch
``θ`` lowers the nose and accelerates the vehicle forward (``ẍ_f = g tan θ``), a
positive roll ``φ`` accelerates it to the right (``ÿ_l = -g tan φ``), a larger throttle
``c`` climbs. The output is the reference of
:class:`~rotorlab.laws.QuaternionAttitudeFeedback`: ``(φ_r, θ_r, ψ̇_r, c)`` =
(roll, pitch, yaw_rate, throttle) in rad, rad, rad/s and relative voltage; ``c⁰`` is
the trim's common signal (000: "the equilibrium values u_p⁰, u_r⁰, u_t⁰"; ``u_p⁰ = u_r⁰
= 0`` at hover without wind, the integrators find any other).

**Held axes.** ``active = (x, y, z, psi)`` says which axes are held; a free axis passes
the RC stick ``rc = (roll, pitch, yaw_rate, throttle)`` through (the flight-mode machine
of ``laws/flight_modes.py`` chooses). ``x`` and ``y`` are held together (the
horizontal command is one tilt vector). A free axis's integrator is frozen.

**Bumpless transfer.** :meth:`NavigationController.transfer` sets the integrators of the
named axes so that the law's output on them equals a given command (the one currently
applied): at a switch from manual to hold the motors see no jump. :meth:`step` does
this by itself for an axis that becomes held, with its own previous output (the stick
it passed through). The heading has no integrator: its output is bumpless when
``ψ_ref`` is the current heading and the yaw-rate stick is near zero at the switch (the
yaw-rate command is integrated by the attitude loop, so even a jump in it moves no
motor command at once).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.design.navigation_control import NavigationDesign
from rotorlab.errors import DimensionError, InvalidOptionError, ParameterError
from rotorlab.laws.base import ro

__all__ = [
    "AXES",
    "CONTROL_ESTIMATE",
    "RC_SIGNALS",
    "NavigationControlState",
    "NavigationController",
]

#: The estimate the controller reads: the navigation filter's (r, v, a) and the yaw.
CONTROL_ESTIMATE = ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "psi")
#: The setpoint and the held-axes flags.
AXES = ("x", "y", "z", "psi")
#: The output (the attitude loop's reference) and the RC sticks passed through.
RC_SIGNALS = ("roll", "pitch", "yaw_rate", "throttle")


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class NavigationControlState(NamedTuple):
    """State of :class:`NavigationController`.

    ``z`` (3,): the integrators of x, y, z [m per step: ``Σ (p_ref - p)``]; ``command``
    (4,): the previous output ``(roll, pitch, yaw_rate, throttle)``; ``active`` (4,)
    bool: the axes held at the previous step.
    """

    z: np.ndarray
    command: np.ndarray
    active: np.ndarray


@dataclass(frozen=True, eq=False)
class NavigationController:
    """000's navigation controller (module docstring for the law and its signs).

    Parameters
    ----------
    design : NavigationDesign
        The per-axis LQI gains (:func:`rotorlab.design.navigation_lqi`); its ``dt`` is
        the law period.
    throttle0 : float
        Trimmed common signal ``c⁰`` (relative voltage, hover).
    g : float
        Gravity [m/s²] (tilt from the commanded acceleration).
    max_tilt : float
        Largest commanded roll and pitch [rad].
    max_yaw_rate : float
        Largest commanded yaw rate [rad/s].
    yaw_gain : float
        Heading gain [1/s].
    throttle_limits : (float, float)
        Range of the throttle command (relative voltage).
    """

    design: NavigationDesign
    throttle0: float
    g: float = 9.81
    max_tilt: float = math.radians(20.0)
    max_yaw_rate: float = math.radians(90.0)
    yaw_gain: float = 2.0
    throttle_limits: tuple[float, float] = (0.0, 1.0)
    _kh: np.ndarray = field(init=False, repr=False)
    _kv: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if not isinstance(self.design, NavigationDesign):
            raise TypeError(
                f"design must be a NavigationDesign (rotorlab.design.navigation_lqi), got "
                f"{type(self.design).__name__}."
            )
        for name in ("g", "max_tilt", "max_yaw_rate", "yaw_gain"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"{name} must be positive and finite, got {v!r}.")
            set_(self, name, v)
        if self.max_tilt >= math.pi / 2:
            raise ParameterError(f"max_tilt must be below pi/2 rad, got {self.max_tilt!r}.")
        lo, hi = (float(v) for v in self.throttle_limits)
        c0 = float(self.throttle0)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < c0 < hi):
            raise ParameterError(
                f"throttle0 = {self.throttle0!r} must lie inside throttle_limits "
                f"{self.throttle_limits!r} (trim the hover first)."
            )
        set_(self, "throttle0", c0)
        set_(self, "throttle_limits", (lo, hi))
        d = self.design
        set_(self, "_kh", ro(np.concatenate([d.horizontal.Kx[0], d.horizontal.Kz[0]])))
        set_(self, "_kv", ro(np.concatenate([d.vertical.Kx[0], d.vertical.Kz[0]])))

    # ------------------------------------------------------------ sizes and names
    @property
    def dt(self) -> float:
        """Law period [s]."""
        return self.design.dt

    @property
    def nin(self) -> int:
        """Entries of the estimate (:data:`CONTROL_ESTIMATE`)."""
        return len(CONTROL_ESTIMATE)

    @property
    def nref(self) -> int:
        """Entries of the setpoint (:data:`AXES`)."""
        return len(AXES)

    @property
    def nout(self) -> int:
        """Entries of the command (:data:`RC_SIGNALS`)."""
        return len(RC_SIGNALS)

    def hover_command(self) -> np.ndarray:
        """The trim's command: level, no yaw rate, throttle ``c⁰``."""
        return np.array([0.0, 0.0, 0.0, self.throttle0])

    # ------------------------------------------------------------ protocol
    def init(
        self, command: ArrayLike | None = None, active: ArrayLike | None = None
    ) -> NavigationControlState:
        """Integrators at zero; ``command`` the previous output (default
        :meth:`hover_command`); ``active`` the axes held before the first step (default
        all: the law starts holding; give ``[False] * 4`` to start in manual, so that the
        first held step is transferred from ``command``)."""
        c = self.hover_command() if command is None else self._vec("command", command, 4)
        return NavigationControlState(np.zeros(3), c, self.held_axes(active).copy())

    @staticmethod
    def _vec(name: str, value: ArrayLike, n: int) -> np.ndarray:
        a = np.asarray(value, dtype=float)
        if a.shape != (n,):
            raise DimensionError(f"{name} must have shape ({n},), got {a.shape}.")
        return a

    def held_axes(self, active: ArrayLike | None) -> np.ndarray:
        """The held-axes flags ``(x, y, z, psi)`` as a bool array (None: all held);
        DimensionError for a wrong shape, InvalidOptionError when x and y differ."""
        if active is None:
            return np.ones(4, dtype=bool)
        a = np.asarray(active)
        if a.shape != (4,) or a.dtype.kind not in "bi":
            raise DimensionError(f"active must be 4 flags {AXES}, got {active!r}.")
        a = a.astype(bool)
        if a[0] != a[1]:
            raise InvalidOptionError(
                "x and y are held together (one tilt vector): give active[0] == active[1]."
            )
        return a  # type: ignore[no-any-return]

    def _errors(self, xh: np.ndarray, sp: np.ndarray) -> np.ndarray:
        """(3, 3): per axis (p - p_ref, v, a)."""
        return np.stack([xh[0:3] - sp[0:3], xh[3:6], xh[6:9]], axis=1)

    def _outputs(
        self, z: np.ndarray, xh: np.ndarray, sp: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The held-axis command (roll, pitch, yaw_rate, throttle) and which saturated."""
        e = self._errors(xh, sp)
        kh, kv = self._kh, self._kv
        ax = -kh[:3] @ e[0] - kh[3] * z[0]
        ay = -kh[:3] @ e[1] - kh[3] * z[1]
        psi = float(xh[9])
        cs, sn = math.cos(psi), math.sin(psi)
        af, al = cs * ax + sn * ay, -sn * ax + cs * ay
        pitch, roll = math.atan(af / self.g), -math.atan(al / self.g)
        tilt = self.max_tilt
        sat_h = abs(pitch) > tilt or abs(roll) > tilt
        lo, hi = self.throttle_limits
        c = self.throttle0 - kv[:3] @ e[2] - kv[3] * z[2]
        sat_v = not lo <= c <= hi
        yr = self.yaw_gain * _wrap(float(sp[3]) - psi)
        out = np.array(
            [
                min(max(roll, -tilt), tilt),
                min(max(pitch, -tilt), tilt),
                min(max(yr, -self.max_yaw_rate), self.max_yaw_rate),
                min(max(c, lo), hi),
            ]
        )
        return out, np.array([sat_h, sat_h, sat_v])

    def command(
        self,
        state: NavigationControlState,
        estimate: ArrayLike,
        setpoint: ArrayLike,
        active: ArrayLike | None = None,
        rc: ArrayLike | None = None,
    ) -> np.ndarray:
        """The output of :meth:`step` without advancing the state (nor transferring)."""
        xh = self._vec("estimate", estimate, 10)
        sp = self._vec("setpoint", setpoint, 4)
        act = self.held_axes(active)
        stick = self.hover_command() if rc is None else self._vec("rc", rc, 4)
        held, _ = self._outputs(state.z, xh, sp)
        sel = np.array([act[0], act[0], act[3], act[2]])
        return np.where(sel, held, stick)

    def transfer(
        self,
        state: NavigationControlState,
        estimate: ArrayLike,
        setpoint: ArrayLike,
        command: ArrayLike,
        axes: Sequence[str] = ("x", "y", "z"),
    ) -> NavigationControlState:
        """Bumpless transfer: integrators of ``axes`` set so the output equals ``command``.

        ``command`` (roll, pitch, yaw_rate, throttle) is the one applied now; after the
        transfer, :meth:`command` with the same estimate and setpoint returns its roll,
        pitch (when x, y are among ``axes``) and throttle (z) exactly, as long as they are
        within the limits (``max_tilt``, ``throttle_limits``). ``psi`` has no integrator
        (module docstring) and is ignored here.
        """
        xh = self._vec("estimate", estimate, 10)
        sp = self._vec("setpoint", setpoint, 4)
        cmd = self._vec("command", command, 4)
        names = set(axes)
        bad = names - set(AXES)
        if bad or isinstance(axes, str):
            raise InvalidOptionError(f"axes must be names among {AXES}, got {axes!r}.")
        if ("x" in names) != ("y" in names):
            raise InvalidOptionError("x and y are transferred together (one tilt vector).")
        e = self._errors(xh, sp)
        z = state.z.copy()
        kh, kv = self._kh, self._kv
        if "x" in names:
            roll, pitch = float(cmd[0]), float(cmd[1])
            af, al = self.g * math.tan(pitch), -self.g * math.tan(roll)
            psi = float(xh[9])
            cs, sn = math.cos(psi), math.sin(psi)
            ax, ay = cs * af - sn * al, sn * af + cs * al
            z[0] = (-ax - kh[:3] @ e[0]) / kh[3]
            z[1] = (-ay - kh[:3] @ e[1]) / kh[3]
        if "z" in names:
            z[2] = (self.throttle0 - kv[:3] @ e[2] - float(cmd[3])) / kv[3]
        return state._replace(z=z)

    def step(
        self,
        state: NavigationControlState,
        estimate: ArrayLike,
        setpoint: ArrayLike,
        active: ArrayLike | None = None,
        rc: ArrayLike | None = None,
    ) -> tuple[np.ndarray, NavigationControlState]:
        """(command, next state) for the estimate (:data:`CONTROL_ESTIMATE`), the setpoint
        ``(x, y, z, psi)`` [m, rad], the held axes (default all) and the RC sticks
        (default :meth:`hover_command`) of the free axes.

        An axis that becomes held is first transferred (:meth:`transfer`) from the
        previous output, so its command does not jump.
        """
        xh = self._vec("estimate", estimate, 10)
        sp = self._vec("setpoint", setpoint, 4)
        act = self.held_axes(active)
        stick = self.hover_command() if rc is None else self._vec("rc", rc, 4)
        rising = act & ~state.active
        axes = [a for a, r in zip(("x", "y", "z"), rising[:3], strict=True) if r]
        if axes:
            state = self.transfer(state, xh, sp, state.command, axes)
        held, sat = self._outputs(state.z, xh, sp)
        sel = np.array([act[0], act[0], act[3], act[2]])
        out = np.where(sel, held, stick)
        run = act[:3] & ~sat
        z = state.z + np.where(run, sp[:3] - xh[:3], 0.0)
        return out, NavigationControlState(z, out, act.copy())
