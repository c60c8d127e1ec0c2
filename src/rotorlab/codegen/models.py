"""C emitters of model right-hand sides ``f(x, u)``, registered per model type.

A law that predicts with a nonlinear model (:class:`~rotorlab.laws.NonlinearPredictionKalman`)
or an actuator that maps through a model's mixer (:class:`~rotorlab.sim.actuators.RotorSaturation`)
asks :func:`model_emitter_for` for the model's C. Each emitter writes the expressions of
the model's NumPy code in the same order, so the C differs from NumPy only by the rounding
of libm's ``sin``/``cos`` (the model's parameters are literals, bit-exact in double)::

    @register_model_emitter(MyModel)
    class MyModelC(ModelEmitter):
        def rhs(self, unit): ...

Functions are shared within a generated law (one copy per model and parameter set, see
:meth:`rotorlab.codegen.unit.Unit.shared`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from rotorlab.codegen.unit import Unit
from rotorlab.errors import InvalidOptionError
from rotorlab.models import Quadrotor6DOF

__all__ = [
    "ModelEmitter",
    "Quadrotor6DOFEmitter",
    "model_emitter_for",
    "register_model_emitter",
    "registered_models",
]

_MODELS: dict[type, type[ModelEmitter]] = {}

M = TypeVar("M", bound="type[ModelEmitter]")


class ModelEmitter:
    """C of one model object (``self.model``): its right-hand side, optionally its mixer."""

    def __init__(self, model: Any) -> None:
        self.model = model

    def rhs(self, unit: Unit) -> str:
        """Emit ``static void <name>(const S *x, const S *u, S *dx)``, ``dx = f(x, u)`` with
        the model's parameters and no disturbance; return ``<name>``."""
        raise NotImplementedError

    def rotor_thrusts(self, unit: Unit) -> str | None:
        """Emit ``<name>(const S *u, S *f)``: rotor thrusts of the inputs (None: no mixer)."""
        return None

    def rotor_inputs(self, unit: Unit) -> str | None:
        """Emit ``<name>(const S *f, S *u)``: inputs of the rotor thrusts (None: no mixer)."""
        return None


def register_model_emitter(*model_types: type) -> Callable[[M], M]:
    """Class decorator: the decorated ModelEmitter writes the C of ``model_types``."""

    def deco(cls: M) -> M:
        for t in model_types:
            _MODELS[t] = cls
        return cls

    return deco


def registered_models() -> tuple[str, ...]:
    """Names of the model types with a C emitter (sorted)."""
    return tuple(sorted(t.__name__ for t in _MODELS))


def model_emitter_for(model: Any, user: str) -> ModelEmitter:
    """The C emitter of ``model``; InvalidOptionError naming the registered models.

    ``user`` says who needs the model's C (for the message).
    """
    for t in type(model).__mro__:
        cls = _MODELS.get(t)
        if cls is not None:
            return cls(model)
    raise InvalidOptionError(
        f"{user} needs the C of its model's f, but {type(model).__name__} has no C model "
        f"emitter; registered models: {', '.join(registered_models())} (add one with "
        "rotorlab.codegen.register_model_emitter)."
    )


@register_model_emitter(Quadrotor6DOF)
class Quadrotor6DOFEmitter(ModelEmitter):
    """:meth:`Quadrotor6DOF.f` without disturbance, and its "+" mixer, in the NumPy order."""

    model: Quadrotor6DOF

    def rhs(self, unit: Unit) -> str:
        pp = self.model.params
        name, new = unit.shared(("Quadrotor6DOF.f", pp), "quadrotor_f")
        if not new:
            return name
        S, lit = unit.S, unit.lit
        inv_m = 1.0 / pp.m
        # out[3..5] = a (R e3) + (-drag v) / m - g e3; out[6..8] = W^-1 w; J w' = tau - w x J w
        body = [
            "sph = sin(x[6]); cph = cos(x[6]);",
            "sth = sin(x[7]); cth = cos(x[7]);",
            "sps = sin(x[8]); cps = cos(x[8]);",
            f"a = u[0] * {lit(inv_m)};",
            "dx[0] = x[3]; dx[1] = x[4]; dx[2] = x[5];",
            f"dx[3] = a * (cps * sth * cph + sps * sph) + (-{lit(pp.drag)} * x[3]) * {lit(inv_m)};",
            f"dx[4] = a * (sps * sth * cph - cps * sph) + (-{lit(pp.drag)} * x[4]) * {lit(inv_m)};",
            f"dx[5] = a * (cth * cph) + (-{lit(pp.drag)} * x[5]) * {lit(inv_m)} - {lit(pp.g)};",
            "t = x[10] * sph + x[11] * cph;",
            "dx[6] = x[9] + t * (sth / cth);",
            "dx[7] = x[10] * cph - x[11] * sph;",
            "dx[8] = t / cth;",
            f"dx[9] = ({lit(pp.Iyy - pp.Izz)} * x[10] * x[11] + u[1]) / {lit(pp.Ixx)};",
            f"dx[10] = ({lit(pp.Izz - pp.Ixx)} * x[11] * x[9] + u[2]) / {lit(pp.Iyy)};",
            f"dx[11] = ({lit(pp.Ixx - pp.Iyy)} * x[9] * x[10] + u[3]) / {lit(pp.Izz)};",
        ]
        decl = [f"{S} {v};" for v in ("sph", "cph", "sth", "cth", "sps", "cps", "a", "t")]
        unit.func(
            f"void {name}(const {S} *x, const {S} *u, {S} *dx)",
            "6-DOF quadrotor x' = f(x, u) (Quadrotor6DOF.f without disturbance)",
            decl,
            body,
        )
        unit.includes.add("math.h")
        return name

    def rotor_thrusts(self, unit: Unit) -> str:
        pp = self.model.params
        name, new = unit.shared(("Quadrotor6DOF.inputs_to_rotor_thrusts", pp), "rotor_thrusts")
        if new:
            lit = unit.lit
            unit.func(
                f"void {name}(const {unit.S} *u, {unit.S} *f)",
                "rotor thrusts F1..F4 of (thrust, tau_x, tau_y, tau_z) (inputs_to_rotor_thrusts)",
                [f"{unit.S} {v};" for v in ("t4", "rx", "ry", "rz")],
                [
                    f"t4 = {lit(0.25)} * u[0];",
                    f"rx = u[1] / {lit(2.0 * pp.l)};",
                    f"ry = u[2] / {lit(2.0 * pp.l)};",
                    f"rz = u[3] / {lit(4.0 * pp.yaw_moment_ratio)};",
                    "f[0] = t4 + rx + rz;",
                    "f[1] = t4 + ry - rz;",
                    "f[2] = t4 - rx + rz;",
                    "f[3] = t4 - ry - rz;",
                ],
            )
        return name

    def rotor_inputs(self, unit: Unit) -> str:
        pp = self.model.params
        name, new = unit.shared(("Quadrotor6DOF.rotor_thrusts_to_inputs", pp), "rotor_inputs")
        if new:
            lit = unit.lit
            unit.func(
                f"void {name}(const {unit.S} *f, {unit.S} *u)",
                "(thrust, tau_x, tau_y, tau_z) of the rotor thrusts (rotor_thrusts_to_inputs)",
                [],
                [
                    "u[0] = f[0] + f[1] + f[2] + f[3];",
                    f"u[1] = {lit(pp.l)} * (f[0] - f[2]);",
                    f"u[2] = {lit(pp.l)} * (f[1] - f[3]);",
                    f"u[3] = {lit(pp.yaw_moment_ratio)} * (f[0] - f[1] + f[2] - f[3]);",
                ],
            )
        return name
