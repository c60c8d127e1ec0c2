"""``pendulum-swingup``: swing the wheel pendulum up to [0 pi 0 0] and balance it (002 sect. 6).

002 names the swing-up as future work. The second (passive) arm is swung up from hanging
down by pumping its energy with the first arm, and the balancing law of ``pendulum-lqr`` /
``pendulum-mpc`` at ``down-up`` (002's Luenberger observer + LQR or MPC) takes over near
the top: the law is :class:`rotorlab.laws.SwingUpLaw` (its module docstring gives the
energy pumping, the partial feedback linearization and the hand-over hysteresis), with
its settings in the ``[swingup]`` table of ``data/pendulum.toml``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import CapabilityError
from rotorlab.laws.swingup import BALANCE, HandoverRule, SwingUpLaw, wrap
from rotorlab.scenarios.pendulum import (
    PendulumSetup,
    build_law,
    load_config,
    pendulum_setup,
)
from rotorlab.scenarios.registry import (
    CampaignPlan,
    FlightLaw,
    ScenarioOption,
    check_options,
    check_run,
    check_seed,
    register,
)
from rotorlab.sim import RK4, ConstantReference, Sensor, SimResult, simulate

__all__ = ["SwingUpRun", "SwingUpScenario", "run_swingup"]


# ============================================================================ runs
@dataclass(frozen=True, eq=False)
class SwingUpRun:
    """One swing-up: result, the law, when the hand-over happened, metrics."""

    controller: str
    setup: PendulumSetup
    law: SwingUpLaw
    result: SimResult
    handover_time: float | None
    switches: int
    metrics: dict[str, Any]
    pulses: tuple[tuple[float, float], ...] = ()

    def report(self) -> dict[str, Any]:
        """JSON-serializable report."""
        return {
            "controller": self.controller,
            "handover_time_s": self.handover_time,
            "mode_switches": self.switches,
            **self.metrics,
            "outcome": self.result.outcome.status,
        }


def _rule(sc: Mapping[str, Any]) -> HandoverRule:
    return HandoverRule(
        float(sc["catch_beta"]),
        float(sc["catch_rate"]),
        float(sc["catch_alpha"]),
        float(sc["release_beta"]),
    )


def swingup_law(controller: str, cfg: Mapping[str, Any]) -> tuple[PendulumSetup, SwingUpLaw]:
    """The down-up setup and the swing-up law handing over to ``controller``."""
    sc = cfg["swingup"]
    setup = pendulum_setup("down-up", cfg)
    balance, _ = build_law(setup, controller, "regulate", estimator="luenberger", cfg=cfg)
    law = SwingUpLaw(
        setup.model,
        balance,
        _rule(sc),
        setup.h,
        float(sc["k_energy"]),
        float(sc["k_p"]),
        float(sc["k_d"]),
        float(sc["accel_max"]),
        setup.u_max,
    )
    return setup, law


def _loop(
    setup: PendulumSetup,
    cfg: Mapping[str, Any],
    *,
    x0: ArrayLike | None = None,
    t_final: float | None = None,
) -> dict[str, Any]:
    """simulate's keyword arguments but model, law and rng: from hanging, the encoders."""
    sc = cfg["swingup"]
    noise = float(cfg["sensor"]["noise_std"])
    sensors = [Sensor(("alpha", "beta"), noise_variance=[noise**2] * 2)] if noise > 0 else None
    return {
        "x0": np.asarray(sc["x0"] if x0 is None else x0, dtype=float),
        "t_final": float(sc["t_final"]) if t_final is None else float(t_final),
        "dt_law": setup.h,
        "integrator": RK4(dt=setup.h / int(cfg["run"]["substeps"])),
        "sensors": sensors,
        "reference": ConstantReference([0.0]),
    }


def swingup_metrics(law: SwingUpLaw, result: SimResult) -> dict[str, float]:
    """captured (0/1), hand-over time (s; absent if none), mode switches, peak |u| and |alpha|."""
    modes, switches = _replay_modes(law, result)
    on = np.flatnonzero(modes == BALANCE)
    x = np.asarray(result.x, dtype=float)
    final = np.array([wrap(x[-1, 0]), wrap(x[-1, 1] - np.pi)], dtype=float)
    out = {
        "captured": float(bool(on.size and modes[-1] == BALANCE and np.max(np.abs(final)) < 0.05)),
        "mode_switches": float(switches),
        "max_abs_u": float(np.max(np.abs(np.asarray(result.u_cmd)[:, 0]))),
        "max_abs_alpha": float(np.max(np.abs(x[:, 0]))),
    }
    if on.size:
        out["handover_time_s"] = float(result.t[on[0]])
    return out


def campaign_scenario(controller: str) -> Any:
    """The swing-up as a :class:`rotorlab.campaign.Scenario` (module-level, picklable)."""
    from functools import partial

    from rotorlab.campaign import Scenario as CampaignScenario

    c = load_config()
    setup, law = swingup_law(controller, c)
    loop = _loop(setup, c)
    return CampaignScenario(
        model=setup.model,
        law=law,
        t_final=loop["t_final"],
        dt_law=loop["dt_law"],
        metrics=partial(swingup_metrics, law),
        integrator=loop["integrator"],
        sensors=loop["sensors"],
        reference=loop["reference"],
    )


def run_swingup(
    controller: str = "lqr",
    *,
    seed: int = 0,
    cfg: Mapping[str, Any] | None = None,
    x0: ArrayLike | None = None,
    t_final: float | None = None,
) -> SwingUpRun:
    """Swing up from hanging (data ``swingup.x0``) and balance at down-up with ``controller``."""
    c = load_config() if cfg is None else cfg
    setup, law = swingup_law(controller, c)
    loop = _loop(setup, c, x0=x0, t_final=t_final)
    result = simulate(setup.model, law, rng=np.random.default_rng(seed), **loop)
    modes, switches = _replay_modes(law, result)
    on = np.flatnonzero(modes == BALANCE)
    t_hand = round(float(result.t[on[0]]), 9) if on.size else None
    x = np.asarray(result.x, dtype=float)
    final = np.array([wrap(x[-1, 0]), wrap(x[-1, 1] - np.pi), x[-1, 2], x[-1, 3]], dtype=float)
    u = np.asarray(result.u_cmd, dtype=float)[:, 0]
    metrics = {
        "final_error": [float(v) for v in final],
        "captured": bool(on.size and modes[-1] == BALANCE and np.max(np.abs(final[:2])) < 0.05),
        "max_abs_u": float(np.max(np.abs(u))),
        "max_abs_alpha": float(np.max(np.abs(x[:, 0]))),
    }
    return SwingUpRun(controller, setup, law, result, t_hand, switches, metrics)


def _replay_modes(law: SwingUpLaw, result: SimResult) -> tuple[np.ndarray, int]:
    """The mode at every sample, replayed on the recorded measurements (the law is pure)."""
    y = np.asarray(result.y, dtype=float)
    r = np.asarray(result.r, dtype=float)
    s = law.init()
    modes = np.empty(y.shape[0], dtype=int)
    for k in range(y.shape[0]):
        _, s = law.step(s, y[k], r[k])
        modes[k] = s.mode
    return modes, s.switches


# ============================================================================ registry
@dataclass(eq=False)
class SwingUpScenario:
    """``pendulum-swingup`` for the registry (not frozen: the protocol's plain attributes)."""

    name: str = "pendulum-swingup"
    description: str = "002 sect. 6: energy swing-up to [0 pi 0 0], hand-over to LQR/MPC"
    options: tuple[ScenarioOption, ...] = (
        ScenarioOption("controller", "lqr", "balancing law after the hand-over", ("lqr", "mpc")),
    )

    def campaign(self, **options: Any) -> CampaignPlan:
        """Monte Carlo of the swing-up: the ``[campaign]`` spread of pendulum.toml, noise
        per run; metrics :func:`swingup_metrics`."""
        from functools import partial

        from rotorlab.campaign import ParameterSpread

        opts = check_options(self, options)
        c = load_config()
        setup = pendulum_setup("down-up", c)
        cc = c["campaign"]
        spread = ParameterSpread.of_model(
            setup.model,
            list(cc["parameters"]),
            float(cc["spread_pct"]),
            x0=list(_loop(setup, c)["x0"]),
        )
        return CampaignPlan(
            scenario_fn=partial(campaign_scenario, opts["controller"]),
            distribution=spread,
            campaign_id=f"{self.name}-{opts['controller']}-{spread.spread_pct:g}",
            varies=f"{', '.join(cc['parameters'])} within ±{spread.spread_pct:g} %, noise per run",
            success="captured",
        )

    def flight_law(self, *, seed: int = 0, **options: Any) -> FlightLaw:
        """Refused: no C emitter for the swing-up law (see the message)."""
        check_options(self, options)
        check_seed(seed)
        raise CapabilityError(
            "pendulum-swingup's law switches between the energy swing-up (which evaluates "
            "the pendulum's nonlinear f for its partial feedback linearization) and the "
            "balancing output feedback; rotorlab has no C emitter for the swing-up law or a "
            "C model of the wheel pendulum. Generate the balancing law with `rotorlab "
            "codegen pendulum-lqr --equilibrium down-up` (or pendulum-mpc)."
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
        """Run the swing-up; files only under ``out``: report.txt, report.json (strict JSON),
        swingup_trajectory.csv and (``plots``) swingup.png."""
        from rotorlab.report import format_report, jsonable, write_json
        from rotorlab.scenarios.pendulum import TRAJECTORY_UNITS

        opts = check_options(self, options)
        seed, out, plots, progress = check_run(seed=seed, out=out, plots=plots, progress=progress)
        if progress is not None:
            progress(f"{self.name}: swinging up, then {opts['controller']}")
        run = run_swingup(opts["controller"], seed=seed)
        report: dict[str, Any] = jsonable({"scenario": self.name, "seed": seed, **run.report()})
        if out is not None:
            outp = Path(out)
            outp.mkdir(parents=True, exist_ok=True)
            files: dict[str, str] = {}
            if plots:
                from rotorlab.report.pendulum_figures import run_figure

                run_figure(outp / "swingup.png", run, title=f"swing-up, then {run.controller}")
                files["figure"] = str(outp / "swingup.png")
            run.result.to_csv(outp / "swingup_trajectory.csv", units=TRAJECTORY_UNITS)
            files["trajectory"] = str(outp / "swingup_trajectory.csv")
            files["report_json"] = str(outp / "report.json")
            files["report_text"] = str(outp / "report.txt")
            report["files"] = files
            write_json(report, outp / "report.json")
            (outp / "report.txt").write_text(format_report(report), encoding="utf-8")
        if progress is not None:
            progress(f"{self.name}: done")
        return report


register(SwingUpScenario())
