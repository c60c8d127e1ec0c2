"""C emitter of :class:`~rotorlab.laws.NonlinearPredictionKalman`.

Correction ``(x, d)[k|k] = (x, d)[k|k-1] + M (y - x[measured_index])``; prediction of the
plant states by the model's own ``f`` (its C from :mod:`rotorlab.codegen.models`) with
the applied command plus the bias estimates on their input channels (``bias_index``),
the biases held. The integration is the filter's integrator written out in the order of
:mod:`rotorlab.sim.integrators` (registered per integrator type below): RK4
``k1 = f(x); k2 = f(x + h2 k1); k3 = f(x + h2 k2); k4 = f(x + h k3);
x + h6 (k1 + 2 (k2 + k3) + k4)`` with ``h2 = 0.5 h``, ``h6 = h / 6``, or forward Euler,
over ``substeps(dt, integrator.dt)`` equal substeps ``h``.

The filter does not limit the command: an OutputFeedback feeds it ``applied.saturate(u)``.
"""

from __future__ import annotations

from collections.abc import Callable

from rotorlab.codegen.models import model_emitter_for
from rotorlab.codegen.registry import EstimatorCode, EstimatorEmitter, register_emitter
from rotorlab.codegen.unit import Unit
from rotorlab.errors import InvalidOptionError
from rotorlab.laws import NonlinearPredictionKalman
from rotorlab.sim.integrators import RK4, Euler, substeps

__all__ = ["INTEGRATOR_SUBSTEPS", "NonlinearPredictionKalmanEmitter"]

# (unit, f, n, h) -> statements advancing the local xk by one substep h (locals k1..k4, xt)
_Substep = Callable[[Unit, str, int, float], list[str]]
#: One substep of each supported integrator, in the order of rotorlab.sim.integrators
#: (shared by the nonlinear-prediction filter, the EKF and the UKF emitters).
INTEGRATOR_SUBSTEPS: dict[type, _Substep] = {}


def _register_integrator(t: type) -> Callable[[_Substep], _Substep]:
    def deco(fn: _Substep) -> _Substep:
        INTEGRATOR_SUBSTEPS[t] = fn
        return fn

    return deco


@_register_integrator(RK4)
def _rk4(unit: Unit, f: str, n: int, h: float) -> list[str]:
    lit = unit.lit
    h2, h6 = 0.5 * h, h / 6.0
    return [
        f"{f}(xk, ua, k1);",
        f"for (i = 0; i < {n}; ++i) {{ xt[i] = xk[i] + {lit(h2)} * k1[i]; }}",
        f"{f}(xt, ua, k2);",
        f"for (i = 0; i < {n}; ++i) {{ xt[i] = xk[i] + {lit(h2)} * k2[i]; }}",
        f"{f}(xt, ua, k3);",
        f"for (i = 0; i < {n}; ++i) {{ xt[i] = xk[i] + {lit(h)} * k3[i]; }}",
        f"{f}(xt, ua, k4);",
        f"for (i = 0; i < {n}; ++i) {{",
        f"    xk[i] = xk[i] + {lit(h6)} * (k1[i] + {lit(2.0)} * (k2[i] + k3[i]) + k4[i]);",
        "}",
    ]


@_register_integrator(Euler)
def _euler(unit: Unit, f: str, n: int, h: float) -> list[str]:
    return [
        f"{f}(xk, ua, k1);",
        f"for (i = 0; i < {n}; ++i) {{ xk[i] = xk[i] + {unit.lit(h)} * k1[i]; }}",
    ]


@register_emitter(NonlinearPredictionKalman)
class NonlinearPredictionKalmanEmitter(EstimatorEmitter):
    """Constant-gain correction, prediction by one law period of the model's ``f``."""

    law: NonlinearPredictionKalman

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        model = self.law.model
        return (
            list(self.law.measured),
            list(model.inputs),
            [f"{x} estimate" for x in model.states],
        )

    def describe(self) -> str:
        est = self.law
        text = f"Kalman filter predicting with {type(est.model).__name__}.f"
        text += f" ({type(est.integrator).__name__}"
        return text + (f", biases on {', '.join(est.bias_inputs)})" if est.bias_inputs else ")")

    def estimator(self, unit: Unit, e: str) -> EstimatorCode:
        est = self.law
        S, P = unit.S, unit.P
        integ = est.integrator
        substep = INTEGRATOR_SUBSTEPS.get(type(integ))
        if substep is None:
            raise InvalidOptionError(
                f"the C of NonlinearPredictionKalman integrates with "
                f"{', '.join(t.__name__ for t in INTEGRATOR_SUBSTEPS)}; its integrator is "
                f"{type(integ).__name__} (use RK4(dt=...) or Euler(dt=...))."
            )
        f = model_emitter_for(est.model, "NonlinearPredictionKalman").rhs(unit)
        n, b, p, m = est.nstates, est.nbias, est.noutputs, est.ninputs
        nz = n + b
        out = [int(i) for i in est.measured_index]
        x = unit.state(f"{e}x", nz, "(x^, input biases d^)[k|k-1]", init=est.init().x)
        M = unit.param(f"{e}M", est.M, f"filter gain M ({nz} x {p})")
        unit.func(
            f"void {P}_{e}filtered(const {P}_state *s, const {S} *y, {S} *zf)",
            "(x^, d^)[k|k] = (x^, d^)[k|k-1] + M (y - x^[measured][k|k-1])",
            [f"{S} innov[{p}];", "int i;"],
            [
                *(f"innov[{j}] = y[{j}] - {x}[{k}];" for j, k in enumerate(out)),
                unit.mv("=", "zf", M, "innov", nz, p),
                f"for (i = 0; i < {nz}; ++i) {{ zf[i] = {x}[i] + zf[i]; }}",
            ],
        )
        unit.func(
            f"void {P}_{e}estimate(const {P}_state *s, const {S} *y, {S} *xhat)",
            f"the estimate x^[k|k] ({n} plant states) used at time k",
            [f"{S} zf[{nz}];", "int i;"],
            [f"{P}_{e}filtered(s, y, zf);", f"for (i = 0; i < {n}; ++i) {{ xhat[i] = zf[i]; }}"],
        )
        nsub = substeps(est.dt, integ.dt)
        h = est.dt / nsub
        sub = substep(unit, f, n, h)
        pbody = [
            f"{P}_{e}filtered(s, y, zf);",
            "/* the applied command plus the bias estimates on their inputs */",
            f"for (i = 0; i < {m}; ++i) {{ ua[i] = uc[i]; }}",
            *(f"ua[{ch}] = ua[{ch}] + zf[{n + j}];" for j, ch in enumerate(est.bias_index)),
            f"for (i = 0; i < {n}; ++i) {{ xk[i] = zf[i]; }}",
            f"/* {type(integ).__name__}: {nsub} substep(s) of {h!r} s, the biases held */",
        ]
        if nsub == 1:
            pbody += sub
        else:
            pbody += [f"for (j = 0; j < {nsub}; ++j) {{", *(f"    {ln}" for ln in sub), "}"]
        pbody += [
            f"for (i = 0; i < {n}; ++i) {{ {x}[i] = xk[i]; }}",
            *(f"{x}[{n + j}] = zf[{n + j}];" for j in range(b)),
        ]
        unit.func(
            f"void {P}_{e}advance({P}_state *s, const {S} *y, const {S} *uc)",
            "x^[k+1|k]: integrate the model from x^[k|k] with u + E d^; d^[k+1|k] = d^[k|k]",
            [
                f"{S} zf[{nz}];",
                f"{S} ua[{m}];",
                f"{S} xk[{n}];",
                f"{S} xt[{n}];",
                *(f"{S} {k}[{n}];" for k in ("k1", "k2", "k3", "k4")),
                "int i;",
                "int j;",
            ],
            pbody,
        )
        return EstimatorCode(
            estimate=f"{P}_{e}estimate(s, {{y}}, {{xhat}});",
            advance=f"{P}_{e}advance(s, {{y}}, {{u}});",
            held=[f"for (i = 0; i < {nz}; ++i) {{ out[i] = {x}[i]; }}"],
            nheld=nz,
        )
