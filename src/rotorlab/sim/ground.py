"""A flat floor under a free-flying rigid body: the contact force as a disturbance.

The EAGLE model (:mod:`rotorlab.models.eagle`) flies in free space; a mission that
arms on the ground, takes off, lands and disarms needs a floor to stand on. This part
writes the floor's reaction into the model's world-frame force channels
``(F_x, F_y, F_z)`` [N] (the disturbance protocol, :mod:`rotorlab.sim.protocols`), a
spring-damper below the floor plane and a viscous friction on the horizontal velocity
while in contact::

    pen   = z_floor - z                         (m, > 0 in contact)
    F_z   = m max(ω² pen - 2 ζ ω v_z, 0)        (N, pushes only, never pulls)
    F_xy  = -m c_f v_xy                          (N, only in contact)

Signs: world z up (docs/conventions.md), so the reaction is along +z. The static
deflection under the weight is ``g / ω²`` (1.1 cm at the default 30 rad/s). The
simulator samples a disturbance once per law step and holds it (zero-order hold), so
``ω dt`` must stay well under 1 (checked at 0.5 against the step given by the caller's
``dt_max``); the default ω = 30 rad/s, ζ = 1 at dt = 5 ms gives ``ω dt = 0.15``.
No torque: a level vehicle with the motors off stays level on the floor. ``floor_z`` is
where the body's reference point rests (the floor plus the landing gear): with a
downward sonar at the reference point, a vehicle on its gear reads the gear's height,
not zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from rotorlab.errors import DimensionError, ParameterError

__all__ = ["GroundContact"]


@dataclass(frozen=True, eq=False)
class GroundContact:
    """The floor's reaction force (module docstring).

    Parameters
    ----------
    mass : float
        kg; the vehicle's mass (the force is ``m`` times the spring's acceleration).
    natural_frequency : float
        rad/s; ``ω`` of the contact spring.
    damping_ratio : float
        ``ζ`` (>= 0) of the contact.
    friction_rate : float
        1/s (>= 0); the horizontal viscous friction ``c_f`` while in contact.
    floor_z : float
        m; the height of the state's position at first contact: the floor's height in
        the world frame plus that of the reference point above the landing gear's feet.
    position_index, velocity_index : int
        Index of the state ``x`` (resp. ``v_x``) in the model's state; y, z (v_y, v_z)
        follow it (the EAGLE's ``(x, y, z, vx, vy, vz, ...)``: 0 and 3).
    dt_max : float
        s; the longest law step this contact is used at (the stability check).
    channels : tuple of str
        The model's world-frame force channels.
    """

    needs_rng: ClassVar[bool] = False
    mass: float
    natural_frequency: float = 30.0
    damping_ratio: float = 1.0
    friction_rate: float = 5.0
    floor_z: float = 0.0
    position_index: int = 0
    velocity_index: int = 3
    dt_max: float = 0.005
    channels: tuple[str, ...] = ("F_x", "F_y", "F_z")

    def __post_init__(self) -> None:
        for name in ("mass", "natural_frequency", "dt_max"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"GroundContact {name} must be positive, got {v!r}.")
            object.__setattr__(self, name, v)
        for name in ("damping_ratio", "friction_rate"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"GroundContact {name} must be >= 0, got {v!r}.")
            object.__setattr__(self, name, v)
        fz = float(self.floor_z)
        if not math.isfinite(fz):
            raise ParameterError(f"GroundContact floor_z must be finite, got {fz!r}.")
        object.__setattr__(self, "floor_z", fz)
        if self.natural_frequency * self.dt_max > 0.5:
            raise ParameterError(
                f"GroundContact: omega dt = {self.natural_frequency * self.dt_max:.2f} > 0.5: "
                "the held contact force would ring or go unstable; lower natural_frequency "
                f"below {0.5 / self.dt_max:.0f} rad/s."
            )
        for name in ("position_index", "velocity_index"):
            i = getattr(self, name)
            if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or i < 0:
                raise ParameterError(f"GroundContact {name} must be an int >= 0, got {i!r}.")
        ch = tuple(self.channels)
        if len(ch) != 3:
            raise DimensionError(
                f"GroundContact channels must be the three world forces, got {ch!r}."
            )
        object.__setattr__(self, "channels", ch)

    def init(self, rng: np.random.Generator | None, batch_shape: tuple[int, ...]) -> Any:
        """No state (deterministic)."""
        return tuple(batch_shape)

    def force(self, x: np.ndarray) -> np.ndarray:
        """The reaction ``(F_x, F_y, F_z)`` [N] at the state(s) ``x`` (..., n)."""
        xa = np.asarray(x, dtype=float)
        p, v = self.position_index, self.velocity_index
        z, vz = xa[..., p + 2], xa[..., v + 2]
        pen = self.floor_z - z
        contact = pen > 0.0
        w, zeta, m = self.natural_frequency, self.damping_ratio, self.mass
        fz = np.where(contact, m * np.maximum(w * w * pen - 2.0 * zeta * w * vz, 0.0), 0.0)
        fx = np.where(contact, -m * self.friction_rate * xa[..., v], 0.0)
        fy = np.where(contact, -m * self.friction_rate * xa[..., v + 1], 0.0)
        return np.stack([fx, fy, fz], axis=-1)

    def sample(self, state: Any, t: float, x: np.ndarray) -> tuple[np.ndarray, Any]:
        """The reaction at the current state (held over the law step)."""
        return self.force(x), state
