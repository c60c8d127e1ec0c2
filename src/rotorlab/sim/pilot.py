"""A scripted RC pilot and link: the reference of :class:`rotorlab.laws.FlightStack`.

What reaches the vehicle besides its sensors (:data:`rotorlab.laws.PILOT_SIGNALS`): the
trajectory reference ``(x_ref, y_ref, z_ref, psi_ref)`` [m, rad] (a
:class:`~rotorlab.sim.KeyframeProfile` of four channels), the RC frames and the
battery telemetry [V]. The RC transmitter sends a frame every ``rc_period_s`` (a whole
number of law periods, from t = 0) except inside the ``rc_loss`` windows [s]
(``start <= t < end``); at a frame step ``rc_fresh`` is 1 and the mode switch, arm
switch and sticks carry the script's values at that time, else ``rc_fresh`` is 0 (the
other RC channels then carry the last values sent, which a receiver would hold; the law
must not use them: that is what the freshness flag is for).

The script: ``switch`` is a list of ``(t, position)`` (the mode-switch position from
``t`` on, the first at t = 0) and ``arm`` a list of ``(t, on)`` likewise; the sticks
``(roll [rad], pitch [rad], yaw_rate [rad/s], throttle [1])`` are constant (neutral: the
script flies no manual segment with sticks).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError, ParameterError

__all__ = ["PilotScript"]


def _schedule(name: str, rows: Sequence[Any], cast: Any) -> tuple[tuple[float, Any], ...]:
    out: list[tuple[float, Any]] = []
    for i, row in enumerate(rows):
        try:
            t, v = row
            t = float(t)
        except (TypeError, ValueError):
            raise ParameterError(
                f"PilotScript {name}[{i}] must be (t, value), got {row!r}."
            ) from None
        if not math.isfinite(t) or t < 0.0:
            raise ParameterError(f"PilotScript {name}[{i}]: t = {t!r} must be >= 0 s.")
        if out and t <= out[-1][0]:
            raise ParameterError(
                f"PilotScript {name}: times must increase, got {t:g} s after {out[-1][0]:g} s."
            )
        out.append((t, cast(v)))
    if not out or out[0][0] != 0.0:
        raise ParameterError(f"PilotScript {name} must start at t = 0 s (the state at power-up).")
    return tuple(out)


def _position(v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
        raise ParameterError(f"PilotScript: a mode-switch position must be an int >= 0, got {v!r}.")
    return int(v)


def _on(v: Any) -> bool:
    if not isinstance(v, (bool, np.bool_)):
        raise ParameterError(f"PilotScript: the arm switch must be true or false, got {v!r}.")
    return bool(v)


def _at(schedule: tuple[tuple[float, Any], ...], t: float) -> Any:
    value = schedule[0][1]
    for tk, v in schedule:
        if tk > t:
            break
        value = v
    return value


@dataclass(frozen=True, eq=False)
class PilotScript:
    """The scripted pilot and RC link (module docstring); a simulator reference.

    Parameters
    ----------
    trajectory : callable
        ``trajectory(t) -> (4,)``: ``(x_ref, y_ref, z_ref, psi_ref)`` [m, rad], e.g. a
        :class:`~rotorlab.sim.KeyframeProfile` with ``size == 4``.
    switch : sequence of (t, int)
        Mode-switch positions from each time [s] on; the first at t = 0.
    arm : sequence of (t, bool)
        The arm switch from each time on; the first at t = 0.
    dt_law : float
        s; the law period (the reference is evaluated once per period).
    rc_period_s : float
        s; the RC frame period, a whole multiple of ``dt_law``.
    rc_loss : sequence of (start, end)
        s; windows without frames.
    sticks : (4,) array_like
        ``(roll, pitch, yaw_rate, throttle)`` sent in every frame.
    battery_v : float
        V; the battery telemetry (constant).
    positions : int
        Number of mode-switch positions (each scripted position must be below it).
    """

    trajectory: Any
    switch: Sequence[tuple[float, int]]
    arm: Sequence[tuple[float, bool]]
    dt_law: float
    rc_period_s: float
    rc_loss: Sequence[tuple[float, float]] = ()
    sticks: ArrayLike = (0.0, 0.0, 0.0, 0.0)
    battery_v: float = 11.1
    positions: int = 6
    _ratio: int = field(init=False, repr=False, default=1)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if not callable(self.trajectory):
            raise ParameterError("PilotScript trajectory must be callable: trajectory(t) -> (4,).")
        r = np.asarray(self.trajectory(0.0), dtype=float)
        if r.shape != (4,):
            raise DimensionError(
                f"PilotScript trajectory(t) must return (x, y, z, psi), got shape {r.shape}."
            )
        dt = float(self.dt_law)
        if not (math.isfinite(dt) and dt > 0):
            raise ParameterError(f"PilotScript dt_law must be positive, got {self.dt_law!r}.")
        set_(self, "dt_law", dt)
        period = float(self.rc_period_s)
        ratio = period / dt
        if not (math.isfinite(ratio) and ratio >= 1 - 1e-9 and abs(ratio - round(ratio)) < 1e-9):
            raise ParameterError(
                f"PilotScript rc_period_s = {self.rc_period_s!r} s must be a whole multiple "
                f"of dt_law = {dt:g} s."
            )
        set_(self, "rc_period_s", period)
        set_(self, "_ratio", round(ratio))
        if isinstance(self.positions, bool) or not isinstance(self.positions, int):
            raise ParameterError(f"PilotScript positions must be an int, got {self.positions!r}.")
        sw = _schedule("switch", self.switch, _position)
        bad = [p for _, p in sw if p >= self.positions]
        if bad:
            raise ParameterError(
                f"PilotScript switch position(s) {bad} beyond the switch's {self.positions} "
                f"positions (0 .. {self.positions - 1})."
            )
        set_(self, "switch", sw)
        set_(self, "arm", _schedule("arm", self.arm, _on))
        windows: list[tuple[float, float]] = []
        for i, w in enumerate(self.rc_loss):
            try:
                a, b = (float(v) for v in w)
            except (TypeError, ValueError):
                raise ParameterError(
                    f"PilotScript rc_loss[{i}] must be (start, end) in s, got {w!r}."
                ) from None
            if not (0.0 <= a < b) or (windows and a < windows[-1][1]):
                raise ParameterError(
                    f"PilotScript rc_loss[{i}] = {w!r}: windows need 0 <= start < end, "
                    "increasing and disjoint."
                )
            windows.append((a, b))
        set_(self, "rc_loss", tuple(windows))
        st = np.asarray(self.sticks, dtype=float)
        if st.shape != (4,) or not np.all(np.isfinite(st)):
            raise DimensionError(
                f"PilotScript sticks must be 4 finite numbers (roll, pitch, yaw_rate, "
                f"throttle), got {self.sticks!r}."
            )
        st.setflags(write=False)
        set_(self, "sticks", st)
        v = float(self.battery_v)
        if not (math.isfinite(v) and v > 0):
            raise ParameterError(f"PilotScript battery_v must be positive, got {self.battery_v!r}.")
        set_(self, "battery_v", v)

    @property
    def size(self) -> int:
        """The 12 :data:`rotorlab.laws.PILOT_SIGNALS`."""
        return 12

    def link_up(self, t: float) -> bool:
        """True outside the RC-loss windows."""
        return not any(a <= t < b for a, b in self.rc_loss)

    def frame_at(self, t: float) -> bool:
        """True when a frame arrives at the law step at ``t`` (s)."""
        k = round(t / self.dt_law)
        return k % self._ratio == 0 and self.link_up(t)

    def __call__(self, t: float) -> np.ndarray:
        """The pilot signals at ``t`` (s)."""
        ref = np.asarray(self.trajectory(t), dtype=float)
        return np.concatenate(
            [
                ref,
                [
                    1.0 if self.frame_at(t) else 0.0,
                    float(_at(self.switch, t)),  # type: ignore[arg-type]
                    1.0 if _at(self.arm, t) else 0.0,  # type: ignore[arg-type]
                ],
                self.sticks,
                [self.battery_v],
            ]
        )

    def init(self) -> None:
        """No state."""
        return None

    def step(self, state: None, t: float, x: np.ndarray) -> tuple[np.ndarray, None, list[Any]]:
        """The reference protocol (:mod:`rotorlab.sim.protocols`)."""
        return self(float(t)), None, []
