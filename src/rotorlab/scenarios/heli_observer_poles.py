"""``heli-observer-poles``: 001 section 5.2's observer-pole study, with numbers.

001 placed the six poles of the (p, e, lam) observer "evenly distributed along a circle
in the left half plane with radius sigma" with the LQR: sigma = 30 "gave rise to huge
amplifications of noise", 20 worked; with the LQI it placed them in a sector of 45 deg,
sigma = 18 was unsatisfying and 28 best. It prints no noise figure, encoder resolution
or sample rate. Here, for each pattern (circle: :func:`~rotorlab.design.poles_on_arc`
with half-angle 90 deg, with :func:`~rotorlab.scenarios.heli.lqr_law`; sector: 45 deg,
with :func:`~rotorlab.scenarios.heli.lqi_law`) and each sigma of ``[observer_poles]``:

- **noise gain** (linear, exact): the RMS of the observer's rate estimates
  ``(p_dot, e_dot, lam_dot)`` per unit of white measurement noise on each encoder, from
  the discrete Lyapunov equation ``W = F W Fᵀ + L Lᵀ`` of the observer actually run
  (``F = A_d - L_d C``, :func:`~rotorlab.scenarios.heli.observer_from_continuous`), at
  the law period and at ``slow_dt_law``; multiplied by the encoder noise of the data
  (white ``noise_std_deg`` plus one count of quantization, uniform: ``q / sqrt(12)``)
  it is the rate noise in deg/s. The backward difference of the same encoder,
  ``sqrt(2) std / dt``, is the reference point of 001's parts II-III;
- **closed loop** (nonlinear, :meth:`HeliSetup.run`: RK4, quantized noisy encoders,
  the voltage limits): the profile's 20 deg pitch step at ``step_time``; the voltage
  jitter, ``std(diff(v)) / sqrt(2)`` estimated robustly (the median absolute deviation,
  blind to the reference steps' single jumps), the white part of the command (what makes the
  motors "vibrate and make a lot of noise"), the share of samples at a voltage limit,
  the RMS of the rate-estimate errors, and the pitch step's overshoot and settling time.

Sign conventions: observer error dynamics ``A - L C`` (continuous design, ZOH-run);
``u = u* + P r - K x̂`` (docs/conventions.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla

from rotorlab.design import observer_gain, poles_on_arc
from rotorlab.errors import CapabilityError, ParameterError
from rotorlab.metrics import step_info
from rotorlab.scenarios.heli import (
    HeliSetup,
    load_config,
    lqi_law,
    lqr_law,
    observer_from_continuous,
    setup,
)
from rotorlab.scenarios.registry import (
    CampaignPlan,
    FlightLaw,
    ScenarioOption,
    check_options,
    check_run,
    check_seed,
    law_period_dividing,
    register,
)

__all__ = [
    "PATTERNS",
    "HeliObserverPolesScenario",
    "encoder_noise_std",
    "observer_noise_gain",
    "observer_pole_study",
]

#: pattern -> (half-angle in deg, the controller 001 used it with)
PATTERNS = {"circle": (90.0, "lqr"), "sector": (45.0, "lqi")}
_RATES = ("p_dot", "e_dot", "lam_dot")


def encoder_noise_std(S: HeliSetup) -> float:
    """Std of one encoder's reading error (rad): white noise and one count of
    quantization as uniform noise (``q / sqrt(12)``; an approximation that holds while
    the angle moves across counts or the white noise dithers it)."""
    enc = S.config["encoders"]
    q = 2.0 * math.pi / float(enc["counts_per_rev"])
    w = math.radians(float(enc["noise_std_deg"]))
    return math.sqrt(w * w + q * q / 12.0)


def observer_noise_gain(S: HeliSetup, poles: np.ndarray, dt: float) -> dict[str, float]:
    """RMS of each rate estimate per unit white noise (same std on every encoder), in
    (rad/s) per rad, of the observer run at period ``dt`` (module docstring)."""
    obs = observer_from_continuous(S.lin, observer_gain(S.lin, poles), dt)
    af = obs.affine_form()
    F, L = af.FT.T, af.LT.T
    W = sla.solve_discrete_lyapunov(F, L @ L.T)
    states = list(S.lin.states)
    return {r: float(math.sqrt(W[states.index(r), states.index(r)])) for r in _RATES}


def _case(S: HeliSetup, pattern: str, sigma: float, c: Mapping[str, Any]) -> dict[str, Any]:
    half, ctl = PATTERNS[pattern]
    poles = poles_on_arc(6, sigma, math.radians(half))
    noise = encoder_noise_std(S)
    gain = observer_noise_gain(S, poles, S.dt)
    gain_slow = observer_noise_gain(S, poles, float(c["slow_dt_law"]))
    obs = observer_from_continuous(S.lin, observer_gain(S.lin, poles), S.dt)
    law = (lqr_law if ctl == "lqr" else lqi_law)(S, obs)
    res = S.run(law, S.profile().reference(), float(c["duration"]))
    row: dict[str, Any] = {
        "pattern": pattern,
        "controller": ctl,
        "sigma": sigma,
        "min_damping": float(np.min(-poles.real / np.abs(poles))),
        "rate_noise_deg_s": {r: math.degrees(g * noise) for r, g in gain.items()},
        "rate_noise_slow_dt_deg_s": {r: math.degrees(g * noise) for r, g in gain_slow.items()},
        "outcome": res.outcome.status,
    }
    if not res.outcome.ok:
        row["reason"] = res.outcome.reason
        return row
    dv = S.model.to_sum_difference(res.u) - np.array([np.sum(S.u_trim), 0.0])
    # the white part of the command: the spread of its sample-to-sample changes, robustly
    # (1.4826 x the median absolute deviation: the reference steps' single jumps would
    # dominate a standard deviation), / sqrt(2) for the difference of two samples
    ddv = np.diff(dv, axis=0)
    mad = np.median(np.abs(ddv - np.median(ddv, axis=0)), axis=0)
    jit = 1.4826 * mad / math.sqrt(2.0)
    lo, hi = S.limits
    u = np.asarray(res.u)
    at_limit = np.mean(np.any((u <= lo + 1e-9) | (u >= hi - 1e-9), axis=1))
    est = np.asarray(res.estimates)
    x = np.asarray(res.x)
    states = list(S.lin.states)
    rms = {
        r: math.degrees(
            float(np.sqrt(np.mean((x[:, states.index(r)] - est[:, states.index(r)]) ** 2)))
        )
        for r in _RATES
    }
    t = np.asarray(res.t)
    w = t < float(c["step_end"]) - 1e-9
    info = step_info(
        t[w],
        x[w, states.index("p")],
        initial=0.0,
        t_start=float(c["step_time"]),
    )
    row.update(
        {
            "jitter_V_s": float(jit[0]),
            "jitter_V_d": float(jit[1]),
            "share_at_voltage_limit": float(at_limit),
            "rms_rate_error_deg_s": rms,
            "pitch_step": {
                "overshoot_pct": 100.0 * float(info.overshoot),
                "final_deg": math.degrees(float(info.target)),
                "settling_time_s": None
                if info.settling_time is None or not math.isfinite(info.settling_time)
                else float(info.settling_time),
            },
        }
    )
    row["_trace"] = (t, x[:, states.index("p_dot")], est[:, states.index("p_dot")])
    return row


def observer_pole_study(S: HeliSetup | None = None) -> dict[str, Any]:
    """Every pattern and sigma (module docstring); rows in the order circle, sector."""
    S = setup() if S is None else S
    c = S.config["observer_poles"]
    try:
        sigmas = [float(v) for v in c["sigmas"]]
    except (KeyError, TypeError, ValueError) as exc:
        raise ParameterError(f"heli.toml [observer_poles]: bad sigmas ({exc}).") from None
    noise = encoder_noise_std(S)
    rows = [_case(S, p, s, c) for p in PATTERNS for s in sigmas]
    # the growth of the rate noise with sigma: the slope of log(noise) against log(sigma)
    # (white angle noise differentiated and low-passed at sigma: variance ~ sigma^3)
    exponent = {}
    for p in PATTERNS:
        pr = [r for r in rows if r["pattern"] == p]
        x = np.log([r["sigma"] for r in pr])
        y = np.log([r["rate_noise_deg_s"]["p_dot"] for r in pr])
        exponent[p] = float(np.polyfit(x, y, 1)[0]) if len(pr) > 1 else None
    return {
        "p_dot_noise_exponent": exponent,
        "dt_law": S.dt,
        "slow_dt_law": float(c["slow_dt_law"]),
        "encoder_noise_std_deg": math.degrees(noise),
        "backward_difference_noise_deg_s": math.degrees(math.sqrt(2.0) * noise / S.dt),
        "rows": rows,
    }


def _durations() -> dict[str, float]:
    """The run length a ``dt_law`` must divide (heli.toml ``[observer_poles]``)."""
    return {"observer_poles.duration": float(load_config()["observer_poles"]["duration"])}


def _text(report: Mapping[str, Any]) -> str:
    lines = [
        f"scenario: {report['scenario']} (dt_law {report['dt_law']:g} s; encoder noise "
        f"{report['encoder_noise_std_deg']:.4f} deg rms; backward difference of it "
        f"{report['backward_difference_noise_deg_s']:.1f} deg/s)",
        "pattern ctl  sigma  zeta_min  p_dot noise deg/s (dt, slow dt)  jitter V_s/V_d  "
        "at limit  rms p_dot err  overshoot  settling",
    ]
    for r in report["rows"]:
        n, ns = r["rate_noise_deg_s"], r["rate_noise_slow_dt_deg_s"]
        head = (
            f"{r['pattern']:<7} {r['controller']:<4} {r['sigma']:<6g} {r['min_damping']:<9.2f} "
            f"{n['p_dot']:>7.3f} {ns['p_dot']:>7.3f}                  "
        )
        if r["outcome"] != "completed":
            lines.append(head + f"{r['outcome']}: {r.get('reason', '')}")
            continue
        st = r["pitch_step"]["settling_time_s"]
        jit = f"{r['jitter_V_s']:.3f}/{r['jitter_V_d']:.3f}"
        err = r["rms_rate_error_deg_s"]["p_dot"]
        over = r["pitch_step"]["overshoot_pct"]
        settle = "-" if st is None else f"{st:.2f} s"
        lines.append(
            head
            + f"{jit:<15} {r['share_at_voltage_limit']:<9.3f} {err:<14.2f} {over:<10.1f} {settle}"
        )
    if "files" in report:
        lines.append("files: " + ", ".join(sorted(report["files"].values())))
    return "\n".join(lines) + "\n"


@dataclass(eq=False)
class HeliObserverPolesScenario:
    """``heli-observer-poles`` for the registry (module docstring)."""

    name: str = "heli-observer-poles"
    description: str = (
        "001 sect. 5.2: observer poles on the circle and the 45 deg sector, sigma = 18, 20, "
        "28, 30: noise amplification and the pitch step"
    )
    options: tuple[ScenarioOption, ...] = (
        ScenarioOption(
            "dt_law",
            None,
            "law period in s (default the data's run.dt_law, 0.002 s); the noise gains "
            "grow as its square root",
            check=law_period_dividing(_durations),
        ),
    )

    def text(self, report: Mapping[str, Any]) -> str:
        """The table of the study."""
        return _text(report)

    def campaign(self, **options: Any) -> CampaignPlan:
        """Refused: a sweep over the observer poles (see the message)."""
        check_options(self, options)
        raise CapabilityError(
            "heli-observer-poles is a sweep over the observer poles, not a Monte Carlo "
            "campaign; `rotorlab montecarlo heli-observer` spreads the plant under 001's "
            "observer."
        )

    def flight_law(self, *, seed: int = 0, **options: Any) -> FlightLaw:
        """Refused: the study's laws are heli-observer's (see the message)."""
        check_options(self, options)
        check_seed(seed)
        raise CapabilityError(
            "heli-observer-poles compares observer poles; generate 001's observer law with "
            "`rotorlab codegen heli-observer`."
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
        """Run the study; files only under ``out``: report.json, report.txt and
        (``plots``) heli_observer_poles.png. The encoder noise is the data's seed's (the
        ``seed`` is recorded; every heli scenario sees the same noise)."""
        from rotorlab.report import jsonable, write_report

        opts = check_options(self, options)
        seed, out, plots, progress = check_run(seed=seed, out=out, plots=plots, progress=progress)
        dt = None if opts["dt_law"] is None else float(opts["dt_law"])
        if progress is not None:
            progress(f"{self.name}: 2 patterns x 4 sigmas on the nonlinear helicopter")
        study = observer_pole_study(setup(dt=dt))
        traces = [r.pop("_trace", None) for r in study["rows"]]
        report: dict[str, Any] = jsonable({"scenario": self.name, "seed": seed, **study})
        if out is not None:
            outp = Path(out)
            outp.mkdir(parents=True, exist_ok=True)
            files: dict[str, str] = {}
            if plots:
                from rotorlab.report.study_figures import observer_poles_figure

                panels = [
                    {
                        "label": f"{r['pattern']} sigma = {r['sigma']:g}",
                        "t": tr[0],
                        "rate_true": tr[1],
                        "rate_estimate": tr[2],
                    }
                    for r, tr in zip(report["rows"], traces, strict=True)
                    if tr is not None
                ]
                observer_poles_figure(
                    outp / "heli_observer_poles.png",
                    panels,
                    title="001 sect. 5.2: pitch rate, true and estimated, per observer",
                )
                files["figure"] = str(outp / "heli_observer_poles.png")
            report = write_report(report, outp, files, text=_text)
        return report


register(HeliObserverPolesScenario())
