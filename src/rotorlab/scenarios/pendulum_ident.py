"""``pendulum-ident``: reference 002's identification pipeline (chapter 2) on simulated data.

A "true" pendulum whose parameters differ from the defaults (:data:`TRUE_SCALE`, with
J1 = m1 L1^2 as 002 identifies) is run open loop through 002's experiments with
002-like encoders (:func:`rotorlab.ident.encoders_002`: 12-bit quantization, white
noise, drift); the logs then go through 002's three steps:

1. drop test (sect. 2.2): beta from 0.5 rad, the reduced model of
   :func:`rotorlab.ident.drop_test_model_002` fitted -> L2, c2/m2 and the period T
   (002: T = 0.595 s, c2/m2 = 0.0038);
2. first arm (sect. 2.5): :func:`rotorlab.ident.first_arm_model_002` on alpha of the
   cosines at 7, 34, 70 rad/s, high-pass filtered -> L1, m1, c1 (002: 0.1187 m,
   0.2936 kg, 0.2377 N m s);
3. all six (sect. 2.6): the nonlinear rig with L1, L2, m1, m2, c1, c2 free (d fixed,
   J1 tied), started from steps 1-2 and m2 = 0.02 kg, on the cosines at 4, 7, 12, 16, 45,
   70 rad/s, validated on 6, 18, 30, 72 rad/s by NRMSE fit;
4. black-box comparison: N4SID (order 4) and ARX(2, 2, 1) from two PRBS experiments
   (002's cosines are too narrow-band for them, see :func:`_blackbox`), their
   validation fits beside the grey box's.

Each step's estimate is reported beside the truth and 002's printed value. The steps
1-2 models are 002's reduced ones, so their estimates are biased on the coupled rig (as
002's were: they are initial guesses only); step 3 is the identification.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rotorlab.errors import CapabilityError
from rotorlab.ident import (
    TIES_002,
    RigGreyBox,
    compare,
    cosine_experiment,
    drop_test,
    drop_test_model_002,
    encoders_002,
    estimate,
    first_arm_model_002,
    highpass_002,
    input_experiment,
    prbs,
    simulate_experiment,
)
from rotorlab.ident.blackbox import arx, n4sid, simulate_discrete
from rotorlab.ident.experiments import measure_log
from rotorlab.ident.identify import Identification, write_identification
from rotorlab.ident.validation import nrmse_fit
from rotorlab.models import WheelPendulum, WheelPendulumParams
from rotorlab.scenarios.registry import (
    ScenarioOption,
    check_options,
    check_run,
    check_seed,
    register,
)

__all__ = ["PendulumIdentScenario", "run_pipeline_002", "true_pendulum"]

#: The "true" rig: the defaults scaled by these factors (J1 = m1 L1^2 recomputed).
TRUE_SCALE: Mapping[str, float] = {
    "L1": 1.04,
    "L2": 0.97,
    "m1": 1.06,
    "m2": 0.92,
    "c1": 1.08,
    "c2": 1.25,
}
SIX = ("L1", "L2", "m1", "m2", "c1", "c2")
#: 002's frequencies in rad/s: first-arm training (sect. 2.5), final training and
#: validation (sect. 2.6).
FIRST_ARM_002 = (7.0, 34.0, 70.0)
TRAIN_002 = (4.0, 7.0, 12.0, 16.0, 45.0, 70.0)
VALIDATE_002 = (6.0, 18.0, 30.0, 72.0)
#: 002's printed results (sect. 2.2 and 2.5) and its m2 guess (sect. 2.6).
PRINTED_002 = {"T": 0.595, "c2_over_m2": 0.0038, "L1": 0.1187, "m1": 0.2936, "c1": 0.2377}
M2_GUESS_002 = 0.02
AMPLITUDE = 0.1  # N m; keeps beta below 0.3 rad at 12 rad/s, near its resonance
T_EXPERIMENT = 10.0  # s
DT = 0.01  # s, 002's h
SUBSTEPS = 4  # RK4 steps per sample of the true plant and of the model
# The true plant's experiments are simulated by the compiled RK4 (simulate_experiment):
# bit-identical to run_experiment with RK4(DT / SUBSTEPS), 20x faster.


def true_pendulum() -> WheelPendulumParams:
    """The defaults scaled by :data:`TRUE_SCALE`, J1 = m1 L1^2."""
    d = WheelPendulumParams()
    v = {k: getattr(d, k) * s for k, s in TRUE_SCALE.items()}
    return d.replace(**v, J1=v["m1"] * v["L1"] ** 2)


def _logs(plant: WheelPendulum, freqs: tuple[float, ...], rng: np.random.Generator) -> list[Any]:
    sensor = encoders_002()
    out = []
    for w in freqs:
        exp = cosine_experiment(plant, w, amplitude=AMPLITUDE, t_final=T_EXPERIMENT, dt=DT)
        exact = simulate_experiment(plant, exp, substeps=SUBSTEPS)
        out.append(measure_log(exact, sensor, rng))
    return out


@dataclass(frozen=True, eq=False)
class PipelineResult:
    """The three steps' estimates and the final identification."""

    truth: WheelPendulumParams
    drop: Any
    first_arm: Any
    final: Identification
    period: float
    blackbox: Mapping[str, Any]

    def report(self) -> dict[str, Any]:
        t = self.truth
        est = self.final.estimate
        lo, hi = est.interval(0.95)
        six = {
            n: {
                "true": getattr(t, n),
                "estimate": float(est.theta[i]),
                "std_error": float(est.std_errors[i]),
                "relative_error": float(est.theta[i] / getattr(t, n) - 1.0),
                "in_ci95": bool(lo[i] <= getattr(t, n) <= hi[i]),
            }
            for i, n in enumerate(est.names)
        }
        return {
            "step1_drop_test": {
                "L2": self.drop.value("L2"),
                "c2_over_m2": self.drop.value("c2_over_m2"),
                "period_s": self.period,
                "true_L2": t.L2,
                "true_c2_over_m2": t.c2 / t.m2,
                "printed_002": {"T_s": PRINTED_002["T"], "c2_over_m2": PRINTED_002["c2_over_m2"]},
            },
            "step2_first_arm": {
                **{n: self.first_arm.value(n) for n in ("L1", "m1", "c1")},
                "true": {"L1": t.L1, "m1": t.m1, "c1": t.c1},
                "printed_002": {n: PRINTED_002[n] for n in ("L1", "m1", "c1")},
            },
            "step3_six_parameters": six,
            "training_fit_percent": [c.to_dict() for c in self.final.training],
            "validation_fit_percent": [c.to_dict() for c in self.final.validation],
            "blackbox_validation_fit_percent": dict(self.blackbox),
        }


def run_pipeline_002(
    seed: int = 0, *, progress: Callable[[str], None] | None = None
) -> PipelineResult:
    """002's three identification steps on simulated experiments (module docstring)."""
    rng = np.random.default_rng(seed)
    truth = true_pendulum()
    plant = WheelPendulum(truth)
    say = progress or (lambda _s: None)
    say("drop test")
    drop_exp = drop_test(plant, [0.0, 0.5, 0.0, 0.0], t_final=5.0, dt=DT)
    drop_log = measure_log(
        simulate_experiment(plant, drop_exp, substeps=SUBSTEPS), encoders_002(), rng
    )
    drop = estimate(drop_test_model_002(), [drop_log], x0="measured")
    sysd = drop_test_model_002().system(drop.theta)
    omega_d = float(np.max(np.abs(np.linalg.eigvals(sysd.A).imag)))
    period = 2.0 * math.pi / omega_d
    say("first arm")
    hp = highpass_002(DT)
    arm = estimate(first_arm_model_002(), _logs(plant, FIRST_ARM_002, rng), prefilter=hp, x0="zero")
    say("six parameters")
    train = _logs(plant, TRAIN_002, rng)
    valid = _logs(plant, VALIDATE_002, rng)
    start = WheelPendulumParams().replace(
        L1=arm.value("L1"),
        m1=arm.value("m1"),
        c1=arm.value("c1"),
        L2=drop.value("L2"),
        m2=M2_GUESS_002,
        c2=drop.value("c2_over_m2") * M2_GUESS_002,
        J1=arm.value("m1") * arm.value("L1") ** 2,
    )
    gb = RigGreyBox(WheelPendulum(start), SIX, ties=TIES_002, substeps=SUBSTEPS)
    est = estimate(gb, train, prefilter=hp, x0="zero")
    val = compare(gb, est.theta, valid, prefilter=hp, x0="zero")
    final = Identification(
        rig="pendulum",
        estimate=est,
        training=est.fits,
        validation=tuple(val),
        prefilter=repr(hp),
        x0="zero",
        units=dict(WheelPendulum.units),
        tied=tuple(TIES_002),
    )
    say("black-box comparison")
    return PipelineResult(truth, drop, arm, final, period, _blackbox(plant, valid, hp, rng))


def _blackbox(
    plant: WheelPendulum, valid: list[Any], hp: Any, rng: np.random.Generator
) -> dict[str, Any]:
    """N4SID (order 4, the grey box's) and ARX(2, 2, 1) from two PRBS experiments.

    002's single-frequency cosines excite two directions each, too few for the subspace
    method's projections (its models from them are unstable), so the black-box path gets
    its own broadband experiments: two 10 s PRBS (±0.05 N m, 9-bit register, 30 ms bits;
    the second reversed and negated). Inputs and outputs are high-pass filtered alike (the
    linear relation is kept); validation is the fit % on the filtered validation logs.
    """
    logs = []
    for k in range(2):
        u = prbs(round(T_EXPERIMENT / DT) + 1, amplitude=0.05, order=9, hold=3)
        u = -u[::-1] if k else u
        exp = input_experiment(plant, u, dt=DT, name=f"prbs{k}")
        exact = simulate_experiment(plant, exp, substeps=SUBSTEPS)
        logs.append(measure_log(exact, encoders_002(), rng))
    filt = [log.replace(u=hp(log.u), y=hp(log.y)) for log in logs]
    vfilt = [log.replace(u=hp(log.u), y=hp(log.y)) for log in valid]
    sub = n4sid(filt, 4, block_rows=10).system
    model = arx(filt, 2, 2, 1)
    out: dict[str, Any] = {}
    for log in vfilt:
        fits = {"n4sid": simulate_discrete(sub, log), "arx": model.simulate(log)}
        out[log.name] = {
            k: dict(zip(log.outputs, map(float, nrmse_fit(log.y, v)), strict=True))
            for k, v in fits.items()
        }
    return out


def _text(report: Mapping[str, Any]) -> str:
    s1, s2, s3 = (
        report["step1_drop_test"],
        report["step2_first_arm"],
        report["step3_six_parameters"],
    )
    lines = [
        f"pendulum-ident: 002 chapter 2 on a simulated 'true' pendulum (seed {report['seed']})",
        f"step 1 drop test: T = {s1['period_s']:.4f} s (002: 0.595 s), L2 = {s1['L2']:.5f} m "
        f"(true {s1['true_L2']:.5f}), c2/m2 = {s1['c2_over_m2']:.3g} (true "
        f"{s1['true_c2_over_m2']:.3g}; 002: 0.0038)",
        f"step 2 first arm: L1 = {s2['L1']:.4f} m, m1 = {s2['m1']:.4f} kg, c1 = {s2['c1']:.4f} "
        f"N m s (true {s2['true']['L1']:.4f}, {s2['true']['m1']:.4f}, {s2['true']['c1']:.4f}; "
        "002: 0.1187, 0.2936, 0.2377)",
        "step 3 all six (true / estimate / std error / relative error / in 95 % interval):",
    ]
    for n, r in s3.items():
        lines.append(
            f"  {n:<3} {r['true']:.6g} / {r['estimate']:.6g} / {r['std_error']:.3g} / "
            f"{100 * r['relative_error']:+.2f} % / {'yes' if r['in_ci95'] else 'no'}"
        )
    for label in ("training_fit_percent", "validation_fit_percent"):
        for c in report[label]:
            fits = ", ".join(f"{k} {v:.1f} %" for k, v in c["fit_percent"].items())
            lines.append(f"fit ({label.split('_')[0]}) {c['name']}: {fits}")
    grey = {c["name"]: c["fit_percent"] for c in report["validation_fit_percent"]}
    for name, bb in report.get("blackbox_validation_fit_percent", {}).items():
        parts = [f"grey box {_pair(grey.get(name, {}))}"] + [
            f"{k} {_pair(v)}" for k, v in bb.items()
        ]
        lines.append(f"validation {name} (alpha/beta %): " + "; ".join(parts))
    return "\n".join(lines) + "\n"


def _pair(f: Mapping[str, float]) -> str:
    return "/".join(f"{v:.1f}" if isinstance(v, (int, float)) else str(v) for v in f.values())


@dataclass(eq=False)
class PendulumIdentScenario:
    """``pendulum-ident`` (registry protocol)."""

    name: str = "pendulum-ident"
    description: str = "002 ch. 2: drop test, first arm, six-parameter PEM on simulated logs"
    options: tuple[ScenarioOption, ...] = ()

    def run(
        self,
        *,
        seed: int = 0,
        out: Path | None = None,
        plots: bool = True,
        progress: Callable[[str], None] | None = None,
        **options: Any,
    ) -> dict[str, Any]:
        """Run the pipeline; the report is JSON-serializable, files only under ``out``."""
        check_options(self, options)
        seed, out, plots, progress = check_run(seed=seed, out=out, plots=plots, progress=progress)
        res = run_pipeline_002(seed, progress=progress)
        from rotorlab.report import jsonable

        report: dict[str, Any] = {"scenario": self.name, "seed": seed, **res.report()}
        if out is not None:
            files = write_identification(res.final, out, plots=plots, logs=[*map(str, TRAIN_002)])
            (Path(out) / "pipeline.json").write_text(
                __import__("json").dumps(jsonable(report), indent=2) + "\n"
            )
            files["pipeline_json"] = str(Path(out) / "pipeline.json")
            report["files"] = files
        return jsonable(report)

    def text(self, report: Mapping[str, Any]) -> str:
        return _text(report)

    def campaign(self, **options: Any) -> Any:
        """No campaign: the seeded coverage study is bench/ident.py."""
        check_options(self, options)
        raise CapabilityError(
            "pendulum-ident has no Monte Carlo campaign; the seeded interval-coverage study "
            "of the identification is bench/ident.py."
        )

    def flight_law(self, *, seed: int = 0, **options: Any) -> Any:
        """No flight law: identification runs offline, on logs."""
        check_options(self, options)
        check_seed(seed)
        raise CapabilityError(
            "pendulum-ident identifies a model offline and has no flight law to generate C "
            "for; fly the identified parameters with pendulum-lqr or pendulum-mpc."
        )


register(PendulumIdentScenario())
