"""C emitters of the memoryless actuators an OutputFeedback feeds its estimator through
(``applied``): :class:`~rotorlab.sim.actuators.Saturation` (clip) and
:class:`~rotorlab.sim.actuators.RotorSaturation` (mixer⁻¹, clip each rotor thrust to
``[0, max_rotor_thrust]``, mixer; the mixer is the model's C, :mod:`rotorlab.codegen.models`).
"""

from __future__ import annotations

import numpy as np

from rotorlab.codegen.models import model_emitter_for
from rotorlab.codegen.registry import ActuatorEmitter, register_emitter
from rotorlab.codegen.unit import Unit
from rotorlab.errors import DimensionError, InvalidOptionError
from rotorlab.sim.actuators import RotorSaturation, Saturation

__all__ = ["RotorSaturationEmitter", "SaturationEmitter"]


@register_emitter(Saturation)
class SaturationEmitter(ActuatorEmitter):
    """``ua = clip(u, lower, upper)`` (NumPy's clip: min(max(u, lower), upper))."""

    law: Saturation

    def applied(self, unit: Unit, a: str, m: int) -> str:
        try:
            lo = np.broadcast_to(np.asarray(self.law.lower, dtype=float), (m,))
            hi = np.broadcast_to(np.asarray(self.law.upper, dtype=float), (m,))
        except ValueError:
            raise DimensionError(
                f"the applied Saturation has bounds of shape {np.shape(self.law.lower)} and "
                f"{np.shape(self.law.upper)} for {m} commands."
            ) from None
        S, P = unit.S, unit.P
        unit.func(
            f"void {P}_{a}saturate(const {S} *u, {S} *ua)",
            "the applied command clip(u, lower, upper)",
            [],
            unit.clamp("u", "ua", lo, hi),
        )
        return f"{P}_{a}saturate({{u}}, {{ua}});"


@register_emitter(RotorSaturation)
class RotorSaturationEmitter(ActuatorEmitter):
    """``ua = mixer(clip(mixer⁻¹(u), 0, max_rotor_thrust))`` with the model's mixer."""

    law: RotorSaturation

    def applied(self, unit: Unit, a: str, m: int) -> str:
        model = self.law.model
        mc = model_emitter_for(model, "RotorSaturation")
        thrusts, inputs = mc.rotor_thrusts(unit), mc.rotor_inputs(unit)
        if thrusts is None or inputs is None:
            raise InvalidOptionError(
                f"RotorSaturation needs the C of {type(model).__name__}'s mixer "
                "(rotor_thrusts and rotor_inputs of its model emitter)."
            )
        if m != 4:
            raise DimensionError(f"RotorSaturation maps 4 commands, the law has {m}.")
        S, P, Z = unit.S, unit.P, unit.Z
        fmax = unit.lit(model.params.max_rotor_thrust)
        unit.func(
            f"void {P}_{a}saturate(const {S} *u, {S} *ua)",
            "the applied command: rotor thrusts of u clipped to [0, F_max], back to the inputs",
            [f"{S} f[4];", "int i;"],
            [
                f"{thrusts}(u, f);",
                "for (i = 0; i < 4; ++i) {",
                f"    if (f[i] < {Z}) {{ f[i] = {Z}; }}",
                f"    else if (f[i] > {fmax}) {{ f[i] = {fmax}; }}",
                "}",
                f"{inputs}(f, ua);",
            ],
        )
        return f"{P}_{a}saturate({{u}}, {{ua}});"
