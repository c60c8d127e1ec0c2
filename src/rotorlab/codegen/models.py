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

import sympy as sp
from sympy.printing.c import C89CodePrinter

from rotorlab.codegen.unit import Unit
from rotorlab.errors import InvalidOptionError
from rotorlab.models import Quadrotor6DOF

__all__ = [
    "ModelEmitter",
    "Quadrotor6DOFEmitter",
    "model_emitter_for",
    "quadrotor_f_symbolic",
    "quadrotor_parameter_values",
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

    def jacobian(self, unit: Unit) -> str | None:
        """Emit ``static void <name>(const S *x, const S *u, S *A)``, ``A = ∂f/∂x (x, u)``
        row-major (n x n), no disturbance; return ``<name>`` (None: no Jacobian emitter)."""
        return None

    def h_states(self) -> tuple[int, ...] | None:
        """State indices ``idx`` with ``h(x, u) = x[idx]`` (None: h is not a selection)."""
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

    def jacobian(self, unit: Unit) -> str:
        return _quadrotor_jacobian(self.model, unit)

    def h_states(self) -> tuple[int, ...]:
        return (0, 1, 2, 6, 7, 8)  # Quadrotor6DOF.h: (x, y, z, phi, theta, psi)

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


# ---------------------------------------------------------------- Jacobians (sympy)
class _C89Printer(C89CodePrinter):
    """sympy's C89 printer with names mapped (states, inputs, parameter literals), integer
    powers written as products and numbers through the unit's literal helper."""

    def __init__(self, names: dict[str, str], lit: Callable[[float], str]) -> None:
        super().__init__()
        self._names = names
        self._lit = lit

    def _print_Symbol(self, expr: Any) -> str:
        return self._names.get(expr.name, expr.name)

    def _print_Integer(self, expr: Any) -> str:
        return self._lit(float(expr))

    def _print_Rational(self, expr: Any) -> str:
        return f"({self._lit(float(expr.p))} / {self._lit(float(expr.q))})"

    def _print_Float(self, expr: Any) -> str:  # pragma: no cover - no floats are built
        return self._lit(float(expr))

    def _print_Pow(self, expr: Any) -> str:
        base, ex = expr.as_base_exp()
        if not ex.is_Integer:
            raise ValueError(f"only integer powers are emitted, got {expr}.")
        k = int(ex)
        b = self.parenthesize(base, 100)  # always parenthesized (a product)
        prod = " * ".join([b] * abs(k))
        return f"({prod})" if k > 0 else f"({self._lit(1.0)} / ({prod}))"


def quadrotor_f_symbolic() -> tuple[Any, Any, Any]:
    """``(f, x, u)``: Quadrotor6DOF.f without disturbance as sympy expressions, in the
    NumPy code's terms (parameters ``invm = 1/m``, ``drag``, ``g``, ``dyz = Iyy - Izz``,
    ``dzx = Izz - Ixx``, ``dxy = Ixx - Iyy``, ``ixx``, ``iyy``, ``izz`` as symbols)."""
    x = sp.symbols("x0:12", real=True)
    u = sp.symbols("u0:4", real=True)
    invm, drag, g, dyz, dzx, dxy, ixx, iyy, izz = sp.symbols(
        "invm drag g dyz dzx dxy ixx iyy izz", real=True
    )
    sph, cph = sp.sin(x[6]), sp.cos(x[6])
    sth, cth = sp.sin(x[7]), sp.cos(x[7])
    sps, cps = sp.sin(x[8]), sp.cos(x[8])
    a = u[0] * invm
    s = x[10] * sph + x[11] * cph
    f = sp.Matrix(
        [
            x[3],
            x[4],
            x[5],
            a * (cps * sth * cph + sps * sph) + (-drag * x[3]) * invm,
            a * (sps * sth * cph - cps * sph) + (-drag * x[4]) * invm,
            a * (cth * cph) + (-drag * x[5]) * invm - g,
            x[9] + s * (sth / cth),
            x[10] * cph - x[11] * sph,
            s / cth,
            (dyz * x[10] * x[11] + u[1]) / ixx,
            (dzx * x[11] * x[9] + u[2]) / iyy,
            (dxy * x[9] * x[10] + u[3]) / izz,
        ]
    )
    return f, sp.Matrix(x), sp.Matrix(u)


def quadrotor_parameter_values(pp: Any) -> dict[str, float]:
    """Values of the parameter symbols of :func:`quadrotor_f_symbolic` (as the NumPy code)."""
    return {
        "invm": 1.0 / pp.m,
        "drag": pp.drag,
        "g": pp.g,
        "dyz": pp.Iyy - pp.Izz,
        "dzx": pp.Izz - pp.Ixx,
        "dxy": pp.Ixx - pp.Iyy,
        "ixx": pp.Ixx,
        "iyy": pp.Iyy,
        "izz": pp.Izz,
    }


_QUAD_JACOBIAN: list[Any] = []


def _quadrotor_jacobian_cse() -> tuple[list[tuple[Any, Any]], list[Any]]:
    """(common subexpressions, the 144 entries of ∂f/∂x row-major), computed once."""
    if not _QUAD_JACOBIAN:
        f, x, _ = quadrotor_f_symbolic()
        J = f.jacobian(x)
        temps = sp.numbered_symbols("t")
        _QUAD_JACOBIAN.extend(sp.cse(list(J), symbols=temps, optimizations=None))
    subs, entries = _QUAD_JACOBIAN
    return subs, entries


def _quadrotor_jacobian(model: Quadrotor6DOF, unit: Unit) -> str:
    pp = model.params
    name, new = unit.shared(("Quadrotor6DOF.jacobian", pp), "quadrotor_jacobian")
    if not new:
        return name
    S = unit.S
    names = {f"x{i}": f"x[{i}]" for i in range(12)}
    names.update({f"u{i}": f"u[{i}]" for i in range(4)})
    names.update({k: unit.lit(v) for k, v in quadrotor_parameter_values(pp).items()})
    printer = _C89Printer(names, unit.lit)
    subs, entries = _quadrotor_jacobian_cse()
    body = [f"{t} = {printer.doprint(e)};" for t, e in subs]
    for k, e in enumerate(entries):
        rhs = unit.Z if e == 0 else printer.doprint(e)
        body.append(f"A[{k}] = {rhs};")
    unit.func(
        f"void {name}(const {S} *x, const {S} *u, {S} *A)",
        "A = df/dx (x, u) of Quadrotor6DOF.f without disturbance, row-major 12 x 12 "
        "(sympy, from rotorlab.codegen.models.quadrotor_f_symbolic)",
        [f"{S} {t};" for t, _ in subs],
        body,
    )
    unit.includes.add("math.h")
    return name
