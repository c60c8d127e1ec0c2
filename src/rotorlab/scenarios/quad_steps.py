"""``quad-steps``: 004 figure 2, step responses of the linear and nonlinear quadcopter.

004 checks its linearization by an open-loop step response of the nonlinear and the
linear model side by side ("The linear model responds to a step input like the nonlinear
model"); it prints neither the step sizes nor the duration. Here each of the four inputs
``(thrust, tau_x, tau_y, tau_z)`` steps away from hover, one at a time, by a "small" and
a "large" amount (``data/quad_steps.toml``), and the six outputs
``y = (x, y, z, phi, theta, psi)`` of both models are recorded:

- nonlinear: :class:`~rotorlab.models.Quadrotor6DOF` (preset ``"004"``) in
  :func:`~rotorlab.sim.simulate`, driven by a zero-gain
  :class:`~rotorlab.laws.StateFeedback` whose ``u_eq`` is the stepped input (an open
  loop: the command is constant);
- linear: :func:`~rotorlab.modeling.linearize` at the hover
  :func:`~rotorlab.modeling.operating_point`, discretized exactly for a held input
  (:func:`~rotorlab.linear.discretize`, ZOH), run by
  :func:`rotorlab.ident.simulation.simulate_lti`, plus the hover output.

What to expect (and what the tests check): the vertical and the yaw channels are exactly
linear at zero roll and pitch (``m v̇z = U1 - m g - drag vz``; ``ψ̈ = τz / Izz``), so
the two models agree to integration round-off for any thrust or yaw step. A roll (pitch)
torque step gives ``φ = τx t² / (2 Ixx)`` in both, but the nonlinear thrust tilts with
``φ``: the horizontal force is ``U1 sin φ`` (linear: ``m g φ``) and the vertical one
``U1 cos φ`` (linear: ``m g``), so the difference grows as ``φ²``: negligible for the
small step, tens of percent of the response for the large one.

Sign convention: inputs and outputs as :mod:`rotorlab.models.quadrotor` (z up, ZYX Euler
angles, positive ``tau_x`` increases ``phi``).
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from rotorlab.errors import CapabilityError, ParameterError
from rotorlab.ident.simulation import simulate_lti
from rotorlab.laws import StateFeedback
from rotorlab.linear import StateSpace, discretize
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF
from rotorlab.scenarios.registry import (
    CampaignPlan,
    FlightLaw,
    ScenarioOption,
    check_options,
    check_run,
    check_seed,
    register,
)
from rotorlab.sim import RK4, simulate

__all__ = [
    "STEP_SIZES",
    "QuadStepsScenario",
    "StepResponse",
    "load_config",
    "step_responses",
]

#: The step sizes of the data file, in the order of the report.
STEP_SIZES = ("small", "large")
_INPUT_UNITS = {"thrust": "N", "tau_x": "N m", "tau_y": "N m", "tau_z": "N m"}


def load_config(path: str | Path | None = None) -> dict[str, Any]:
    """The ``quad_steps.toml`` settings (ParameterError for a missing or bad entry)."""
    if path is None:
        text = resources.files("rotorlab.scenarios").joinpath("data/quad_steps.toml").read_text()
    else:
        text = Path(path).read_text(encoding="utf-8")
    cfg = tomllib.loads(text)
    try:
        run = cfg["run"]
        t_final, dt = float(run["t_final"]), float(run["dt"])
        substeps = int(run["substeps"])
        steps = {s: {i: float(cfg["steps"][s][i]) for i in _INPUT_UNITS} for s in STEP_SIZES}
    except (KeyError, TypeError, ValueError) as exc:
        raise ParameterError(f"quad_steps.toml: missing or bad entry {exc}.") from None
    if not (t_final > 0 and dt > 0 and abs(t_final / dt - round(t_final / dt)) < 1e-9):
        raise ParameterError(
            f"quad_steps.toml: t_final ({t_final:g} s) must be a positive whole multiple of "
            f"dt ({dt:g} s)."
        )
    if substeps < 1:
        raise ParameterError(f"quad_steps.toml: substeps must be >= 1, got {substeps}.")
    return {
        "preset": str(run["preset"]),
        "t_final": t_final,
        "dt": dt,
        "substeps": substeps,
        "steps": steps,
    }


@dataclass(frozen=True, eq=False)
class StepResponse:
    """One input step: time, the nonlinear and linear outputs (absolute), the step."""

    input: str
    size: str
    amount: float
    t: np.ndarray
    y_nonlinear: np.ndarray
    y_linear: np.ndarray
    outputs: tuple[str, ...]

    def summary(self) -> dict[str, Any]:
        """Per output that moves: final value of both models (SI), the largest difference
        over the run, and that difference relative to the largest linear deviation from
        hover (absent when the linear model does not move the output: a purely nonlinear
        effect, such as the altitude lost in a roll step)."""
        y0 = self.y_linear[0]
        dev = np.abs(self.y_linear - y0)
        gap = np.abs(self.y_nonlinear - self.y_linear)
        out: dict[str, Any] = {}
        for j, name in enumerate(self.outputs):
            scale = float(np.max(dev[:, j]))
            if scale == 0.0 and not np.any(self.y_nonlinear[:, j] != y0[j]):
                continue  # neither model moves this output
            row = {
                "final_nonlinear": float(self.y_nonlinear[-1, j]),
                "final_linear": float(self.y_linear[-1, j]),
                "max_abs_difference": float(np.max(gap[:, j])),
            }
            if scale > 1e-9:  # the output moves: the difference relative to its motion
                row["relative_difference"] = float(np.max(gap[:, j]) / scale)
            out[name] = row
        return out


def step_responses(cfg: Mapping[str, Any] | None = None) -> tuple[StateSpace, list[StepResponse]]:
    """The hover linearization and the responses to every step of the data (module
    docstring); one step per input and size, the other inputs at hover."""
    c = load_config() if cfg is None else cfg
    model = Quadrotor6DOF.preset(c["preset"])
    x_eq, u_eq = model.hover_state(), model.hover_input()
    op = operating_point(model, x_eq, u_eq, label="hover")
    lin = linearize(model, op)
    t_final, dt = float(c["t_final"]), float(c["dt"])
    plant = discretize(lin, dt, "zoh")  # exact for an input held over each sample
    y_eq = np.asarray(model.h(x_eq, u_eq), dtype=float)
    ny = len(model.outputs)
    responses = []
    for size in STEP_SIZES:
        for i, name in enumerate(model.inputs):
            amount = float(c["steps"][size][name])
            du = np.zeros(len(model.inputs))
            du[i] = amount
            u = u_eq + du
            law = StateFeedback(np.zeros((len(u), ny)), u_eq=u, inputs=model.inputs)
            res = simulate(
                model,
                law,
                x0=x_eq,
                t_final=t_final,
                dt_law=dt,
                integrator=RK4(dt=dt / int(c["substeps"])),
                u0=u,
            )
            if not res.outcome.ok:
                raise ParameterError(
                    f"quad_steps.toml: the {size} {name} step of {amount:g} "
                    f"{_INPUT_UNITS[name]} does not complete ({res.outcome.reason}); "
                    "choose a smaller step or a shorter t_final."
                )
            dy = simulate_lti(
                plant.A, plant.B, plant.C, plant.D, np.tile(du, (res.t.size, 1)), np.zeros(12)
            )
            responses.append(
                StepResponse(
                    name,
                    size,
                    amount,
                    np.asarray(res.t, dtype=float),
                    np.asarray(res.y, dtype=float),
                    y_eq + dy,
                    tuple(model.outputs),
                )
            )
    return lin, responses


def steps_report(responses: list[StepResponse]) -> dict[str, Any]:
    """``{size: {input: {"step": amount, "unit": ..., output: summary}}}``."""
    out: dict[str, Any] = {}
    for r in responses:
        out.setdefault(r.size, {})[r.input] = {
            "step": r.amount,
            "unit": _INPUT_UNITS[r.input],
            **r.summary(),
        }
    return out


def _text(report: Mapping[str, Any]) -> str:
    lines = [
        f"scenario: {report['scenario']} (004 figure 2; {report['t_final_s']:g} s from hover, "
        "one input stepped at a time)",
        "size   input  step        output  nonlinear(end)  linear(end)   max |diff|  "
        "rel. to motion",
    ]
    for size, inputs in report["steps"].items():
        for name, row in inputs.items():
            step = f"{row['step']:g} {row['unit']}"
            for out, v in row.items():
                if not isinstance(v, dict):
                    continue
                rel = v.get("relative_difference")
                lines.append(
                    f"{size:<6} {name:<6} {step:<11} {out:<7} {v['final_nonlinear']:<15.6g} "
                    f"{v['final_linear']:<13.6g} {v['max_abs_difference']:<11.3g} "
                    + ("(linear: no motion)" if rel is None else f"{rel:.3g}")
                )
    if "files" in report:
        lines.append("files: " + ", ".join(sorted(report["files"].values())))
    return "\n".join(lines) + "\n"


@dataclass(eq=False)
class QuadStepsScenario:
    """``quad-steps`` for the registry (module docstring)."""

    name: str = "quad-steps"
    description: str = (
        "004 figure 2: open-loop input steps of the linear and nonlinear quadcopter side by side"
    )
    options: tuple[ScenarioOption, ...] = ()

    def text(self, report: Mapping[str, Any]) -> str:
        """One line per stepped input and output that moves."""
        return _text(report)

    def campaign(self, **options: Any) -> CampaignPlan:
        """Refused: a deterministic model comparison (see the message)."""
        check_options(self, options)
        raise CapabilityError(
            "quad-steps compares the linear and nonlinear models on fixed input steps: "
            "nothing is random or drawn; run it with `rotorlab run quad-steps`."
        )

    def flight_law(self, *, seed: int = 0, **options: Any) -> FlightLaw:
        """Refused: an open-loop model comparison has no law to fly."""
        check_options(self, options)
        check_seed(seed)
        raise CapabilityError(
            "quad-steps applies constant inputs (open loop): it has no law to generate as "
            "C; `rotorlab codegen quad-course` generates 004's controllers."
        )

    def run(
        self,
        *,
        seed: int = 0,
        out: Path | None = None,
        plots: bool = True,
        progress: Callable[[str], None] | None = None,
        **options: Any,
    ) -> dict[str, Any]:
        """Run every step; files only under ``out``: report.json, report.txt and
        (``plots``) quad_steps_small.png, quad_steps_large.png."""
        from rotorlab.report import jsonable, write_report

        check_options(self, options)
        seed, out, plots, progress = check_run(seed=seed, out=out, plots=plots, progress=progress)
        if progress is not None:
            progress(f"{self.name}: linearize and step both models")
        cfg = load_config()
        _, responses = step_responses(cfg)
        report: dict[str, Any] = jsonable(
            {
                "scenario": self.name,
                "seed": seed,
                "t_final_s": cfg["t_final"],
                "steps": steps_report(responses),
            }
        )
        if out is not None:
            outp = Path(out)
            outp.mkdir(parents=True, exist_ok=True)
            files: dict[str, str] = {}
            if plots:
                from rotorlab.report.study_figures import step_pair_figure

                for size in STEP_SIZES:
                    path = outp / f"quad_steps_{size}.png"
                    step_pair_figure(
                        path,
                        [r for r in responses if r.size == size],
                        title=f"004 figure 2: {size} input steps from hover "
                        "(solid nonlinear, dashed linear)",
                    )
                    files[f"figure_{size}"] = str(path)
            report = write_report(report, outp, files, text=_text)
        return report


register(QuadStepsScenario())
