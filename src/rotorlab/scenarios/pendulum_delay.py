"""``pendulum-delay``: 002's LQR and MPC against a computation delay on the command path.

002 (sect. 6) names "computational delay leading to instability" as why its MPC with a
longer horizon failed at the unstable equilibria, but prints no delay. This study finds,
per law, the smallest delay ``d`` (whole periods of h = 0.01 s) at which the loop of
``pendulum-lqr`` / ``pendulum-mpc`` (002's Luenberger observer, regulation, ``[delay]``
of ``data/pendulum.toml``) loses stability, two ways:

- **linear**: the spectral radius of the closed loop of the ZOH deviation model with
  ``d`` delay states per input (:func:`rotorlab.linear.with_input_delay`), the observer
  (its :meth:`~rotorlab.laws.Observer.affine_form` arrays) and the law's gain ``K``
  (:func:`loop_matrix`). The MPC is linear near the equilibrium where ``|u| <= 1`` is
  inactive: its terminal cost is the DARE solution of its own (Q, R), so its
  unconstrained first move is ``-K dx`` with that LQR gain (checked in the tests on the
  law itself);
- **nonlinear**: the same law on the nonlinear pendulum (:func:`rotorlab.sim.simulate`,
  the scenario's RK4 and encoder noise) with :class:`rotorlab.sim.Delay` between the law
  and the plant, started ``offset`` away from the equilibrium; a run is "held" when it
  completes and the angle errors stay below ``hold_band`` over its last ``hold_window``.

The law does not know the delay: its observer is fed its own (saturated) command, as on
a rig whose controller was designed without it. Sign convention: ``u = -K (x̂ - x_eq)``,
``x̂⁺ = A x̂ + B u + L (y - C x̂)`` (docs/conventions.md).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rotorlab.errors import CapabilityError, ParameterError
from rotorlab.linear import StateSpace, with_input_delay
from rotorlab.scenarios.pendulum import (
    EQUILIBRIA,
    PendulumSetup,
    build_law,
    closed_loop,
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
from rotorlab.sim import Delay, simulate

__all__ = [
    "DELAY_LAWS",
    "DelayRow",
    "PendulumDelayScenario",
    "delay_settings",
    "delay_study",
    "first_unstable",
    "loop_matrix",
]

#: The laws of the study (002's two).
DELAY_LAWS = ("lqr", "mpc")


def delay_settings(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """The ``[delay]`` table, checked (ParameterError naming the entry otherwise)."""
    try:
        dc = cfg["delay"]
        out: dict[str, Any] = {
            "max_samples": int(dc["max_samples"]),
            "t_final": float(dc["t_final"]),
            "offset": np.asarray(dc["offset"], dtype=float),
            "hold_band": float(dc["hold_band"]),
            "hold_window": float(dc["hold_window"]),
        }
    except (KeyError, TypeError, ValueError) as exc:
        raise ParameterError(f"pendulum.toml [delay]: missing or bad entry {exc}.") from None
    if out["max_samples"] < 1 or out["offset"].shape != (4,):
        raise ParameterError(
            "pendulum.toml [delay]: max_samples must be >= 1 and offset have 4 entries."
        )
    if not 0 < out["hold_window"] < out["t_final"] or out["hold_band"] <= 0:
        raise ParameterError(
            "pendulum.toml [delay]: need 0 < hold_window < t_final and hold_band > 0."
        )
    return out


def loop_matrix(sys: StateSpace, K: np.ndarray, estimator: Any, samples: int) -> np.ndarray:
    """The closed-loop matrix of the observer-based law with ``samples`` periods of delay.

    State ``(x, z, x̂)``: plant deviation, pending commands (oldest first), estimator
    state. With the delayed plant ``(A_d, B_d, C_d)`` (:func:`with_input_delay`), the
    estimator's arrays ``F = A - L C``, ``G = B``, ``L`` (predictor) and, for a current
    form, ``x̂[k|k] = (I - M C) x̂ + M y``::

        e = E x̂ + M_y C_d x,   u = -K e
        x_d+ = A_d x_d + B_d u,   x̂+ = F x̂ + G u + L C_d x_d

    The estimator is fed the law's command ``u`` (not the delayed one).
    """
    P = with_input_delay(sys, samples)
    af = estimator.affine_form()
    F, G, L = af.FT.T, af.GT.T, af.LT.T
    ne = F.shape[0]
    E = af.IMCT.T if af.current else np.eye(ne)
    My = af.MT.T if af.current else np.zeros((ne, P.noutputs))
    K = np.atleast_2d(np.asarray(K, dtype=float))
    n = P.nstates
    ux, uh = -K @ My @ P.C, -K @ E
    M = np.zeros((n + ne, n + ne))
    M[:n, :n] = P.A + P.B @ ux
    M[:n, n:] = P.B @ uh
    M[n:, :n] = L @ P.C + G @ ux
    M[n:, n:] = F + G @ uh
    return M


@dataclass(frozen=True)
class DelayRow:
    """One law at one delay: the linear loop's spectral radius, the simulated outcome."""

    law: str
    delay_samples: int
    delay_s: float
    spectral_radius: float
    simulated_stable: bool
    outcome: str
    final_error_rad: float | None

    def report(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "delay_samples": self.delay_samples,
            "delay_s": self.delay_s,
            "spectral_radius": self.spectral_radius,
            "linear_stable": self.spectral_radius < 1.0,
            "simulated_stable": self.simulated_stable,
            "outcome": self.outcome,
            "max_error_last_window_rad": self.final_error_rad,
        }


def _held(res: Any, setup: PendulumSetup, s: Mapping[str, Any]) -> tuple[bool, float | None]:
    if not res.outcome.ok:
        return False, None
    t = np.asarray(res.t)
    x = np.asarray(res.x)
    window = t >= t[-1] - s["hold_window"] - 1e-9
    err = float(np.max(np.abs(x[window, :2] - setup.x_eq[:2])))
    return err < s["hold_band"], err


def delay_study(
    equilibrium: str = "down-up",
    *,
    laws: Sequence[str] = DELAY_LAWS,
    delays: Sequence[int] | None = None,
    seed: int = 0,
    cfg: Mapping[str, Any] | None = None,
) -> tuple[PendulumSetup, list[DelayRow]]:
    """Every law at every delay ``0..max_samples`` (or ``delays``): linear and simulated."""
    c = load_config() if cfg is None else cfg
    s = delay_settings(c)
    setup = pendulum_setup(equilibrium, c)
    ds = list(range(s["max_samples"] + 1)) if delays is None else [int(d) for d in delays]
    rows = []
    for name in laws:
        law, info = build_law(setup, name, "regulate", estimator="luenberger", cfg=c)
        K = np.atleast_2d(info["K"])
        loop = closed_loop(setup, "regulate", "luenberger", c, t_final=s["t_final"])
        loop["x0"] = setup.x_eq + s["offset"]
        loop["disturbances"] = ()
        for d in ds:
            rho = float(
                np.max(np.abs(np.linalg.eigvals(loop_matrix(setup.sys, K, law.estimator, d))))
            )
            res = simulate(law=law, actuators=[Delay(d)], rng=np.random.default_rng(seed), **loop)
            held, err = _held(res, setup, s)
            rows.append(DelayRow(name, d, d * setup.h, rho, held, res.outcome.status, err))
    return setup, rows


def first_unstable(rows: Sequence[DelayRow], law: str, *, linear: bool) -> int | None:
    """The smallest delay (samples) at which ``law`` is unstable (linear: rho >= 1;
    simulated: not held), or None within the delays studied."""
    for r in sorted((r for r in rows if r.law == law), key=lambda r: r.delay_samples):
        if (r.spectral_radius >= 1.0) if linear else (not r.simulated_stable):
            return r.delay_samples
    return None


def delay_report(setup: PendulumSetup, rows: Sequence[DelayRow]) -> dict[str, Any]:
    """Per law: the first unstable delay, linear and simulated, and the rows."""
    out: dict[str, Any] = {}
    for law in dict.fromkeys(r.law for r in rows):
        lin, sim = first_unstable(rows, law, linear=True), first_unstable(rows, law, linear=False)
        out[law] = {
            "first_unstable_delay_linear_samples": lin,
            "first_unstable_delay_simulated_samples": sim,
            "first_unstable_delay_linear_s": None if lin is None else lin * setup.h,
            "first_unstable_delay_simulated_s": None if sim is None else sim * setup.h,
            "rows": [r.report() for r in rows if r.law == law],
        }
    return out


def _text(report: Mapping[str, Any]) -> str:
    lines = [
        f"scenario: {report['scenario']} ({report['equilibrium']}, h = {report['h_s']:g} s, "
        f"seed {report['seed']})"
    ]
    for law in DELAY_LAWS:
        if law not in report["laws"]:
            continue
        r = report["laws"][law]
        lines.append(
            f"{law}: loses stability at a delay of {r['first_unstable_delay_linear_samples']} "
            f"samples (linear loop) / {r['first_unstable_delay_simulated_samples']} samples "
            "(nonlinear simulation)"
        )
        lines.append("  d  delay_s  spectral_radius  simulated (max angle error, last window)")
        for row in r["rows"]:
            err = row["max_error_last_window_rad"]
            lines.append(
                f"  {row['delay_samples']:<2d} {row['delay_s']:<8.3f} "
                f"{row['spectral_radius']:<16.5f} "
                f"{'held' if row['simulated_stable'] else 'lost'} "
                + (f"({err:.4f} rad)" if err is not None else f"({row['outcome']})")
            )
    if "files" in report:
        lines.append("files: " + ", ".join(sorted(report["files"].values())))
    return "\n".join(lines) + "\n"


@dataclass(eq=False)
class PendulumDelayScenario:
    """``pendulum-delay`` for the registry (module docstring)."""

    name: str = "pendulum-delay"
    description: str = (
        "002 sect. 6: LQR and MPC with a computation delay of 0..8 samples: where each "
        "loses stability (linear loop and nonlinear runs)"
    )
    options: tuple[ScenarioOption, ...] = (
        ScenarioOption(
            "equilibrium",
            "down-up",
            "down-down, up-down, down-up or up-up (002's cases 1-4)",
            EQUILIBRIA,
        ),
    )

    def text(self, report: Mapping[str, Any]) -> str:
        """The per-law table."""
        return _text(report)

    def campaign(self, **options: Any) -> CampaignPlan:
        """Refused: the study is a sweep over delays (see the message)."""
        check_options(self, options)
        raise CapabilityError(
            "pendulum-delay is a sweep over the computation delay, not a Monte Carlo "
            "campaign; for the spread of the laws themselves use `rotorlab montecarlo "
            "pendulum-lqr` or pendulum-mpc."
        )

    def flight_law(self, *, seed: int = 0, **options: Any) -> FlightLaw:
        """Refused: the laws are pendulum-lqr's and pendulum-mpc's (see the message)."""
        check_options(self, options)
        check_seed(seed)
        raise CapabilityError(
            "pendulum-delay studies pendulum-lqr's and pendulum-mpc's laws under a delay; "
            "generate them with `rotorlab codegen pendulum-lqr` or pendulum-mpc."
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
        """Run the sweep; files only under ``out``: report.json, report.txt and
        (``plots``) pendulum_delay.png."""
        from rotorlab.report import jsonable, write_report

        opts = check_options(self, options)
        seed, out, plots, progress = check_run(seed=seed, out=out, plots=plots, progress=progress)
        if progress is not None:
            progress(f"{self.name}: {opts['equilibrium']}, delays 0..max_samples")
        setup, rows = delay_study(opts["equilibrium"], seed=seed)
        report: dict[str, Any] = jsonable(
            {
                "scenario": self.name,
                "equilibrium": opts["equilibrium"],
                "seed": seed,
                "h_s": setup.h,
                "laws": delay_report(setup, rows),
            }
        )
        if out is not None:
            outp = Path(out)
            outp.mkdir(parents=True, exist_ok=True)
            files: dict[str, str] = {}
            if plots:
                from rotorlab.report.study_figures import delay_figure

                delay_figure(
                    outp / "pendulum_delay.png",
                    {k: v["rows"] for k, v in report["laws"].items()},
                    title=f"002: computation delay at {opts['equilibrium']} (h = {setup.h:g} s)",
                )
                files["figure"] = str(outp / "pendulum_delay.png")
            report = write_report(report, outp, files, text=_text)
        return report


register(PendulumDelayScenario())
