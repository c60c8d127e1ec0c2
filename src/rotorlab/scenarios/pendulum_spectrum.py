"""``pendulum-spectrum``: 002 fig. 3.2, the observer estimate's spectrum and its low-pass filter.

002 (sect. 3.1) found its Luenberger estimates noisy, showed their frequency spectrum
(fig. 3.2) and filtered them with "a cut-off frequency of 15 rad/s", whose "added delay
(of about 0.09 seconds)" it accepted. It does not say which filter. Here the estimate of
a ``pendulum-lqr`` run (down-up, regulation with 002's pushes, the encoder noise of the
data, :func:`~rotorlab.scenarios.pendulum.run_pendulum`) is filtered offline by
Butterworth low-passes of the ``[spectrum]`` orders at that cut-off, built as continuous
:class:`~rotorlab.linear.StateSpace` (``scipy.signal.butter``) and discretized by
:func:`~rotorlab.linear.discretize` (ZOH, h = 0.01 s):

- the delay of each filter: its group delay at DC, ``-dφ/dω`` at ``ω -> 0`` (continuous
  closed forms ``1/ωc`` for order 1, ``sqrt(2)/ωc`` for order 2; the discrete filter's
  from ``scipy.signal.group_delay``), beside 002's 0.09 s;
- the noise: RMS of the estimate errors ``x̂ - x`` of the four states, raw and filtered,
  split into the noise left (the filter applied to the raw error) and the lag error (the
  filter applied to the true state, minus it: what its delay costs during the pushes);
- the spectrum: one-sided amplitude spectra (Hann window) of the estimated ``alpha_dot``
  raw and filtered, the filters' magnitude responses, and the share of the estimate
  error's power above the cut-off.

The filter is not in the loop (the law is pendulum-lqr's): it shows what 002's filter
does to the estimate, not how the loop would respond to its delay (``pendulum-delay``
measures the loop's tolerance to a delay: 5-6 samples, 0.05-0.06 s).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.signal as sps

from rotorlab.errors import CapabilityError, DomainError, ParameterError
from rotorlab.ident.simulation import simulate_lti
from rotorlab.linear import StateSpace, discretize
from rotorlab.scenarios.pendulum import load_config, run_pendulum
from rotorlab.scenarios.registry import (
    CampaignPlan,
    FlightLaw,
    ScenarioOption,
    check_options,
    check_run,
    check_seed,
    register,
)

__all__ = [
    "PendulumSpectrumScenario",
    "amplitude_spectrum",
    "butterworth",
    "dc_group_delay",
    "filter_signal",
    "spectrum_study",
]

_STATES = ("alpha", "beta", "alpha_dot", "beta_dot")


def butterworth(order: int, cutoff: float, dt: float) -> StateSpace:
    """A unit-gain Butterworth low-pass of ``order`` at ``cutoff`` rad/s, ZOH at ``dt``."""
    if order < 1 or not cutoff > 0:
        raise ParameterError(f"need order >= 1 and cutoff > 0 rad/s, got {order}, {cutoff}.")
    b, a = sps.butter(order, cutoff, analog=True)
    A, B, C, D = sps.tf2ss(b, a)
    return discretize(StateSpace(A, B, C, D), dt, "zoh")


def dc_group_delay(filt: StateSpace) -> float:
    """The discrete filter's group delay at DC in s (``scipy.signal.group_delay``)."""
    if filt.dt is None:
        raise DomainError("dc_group_delay needs a discrete filter (butterworth(...) is one).")
    b, a = sps.ss2tf(filt.A, filt.B, filt.C, filt.D)
    _, gd = sps.group_delay((np.ravel(b), np.ravel(a)), w=[1e-6])
    return float(gd[0]) * float(filt.dt)


def filter_signal(filt: StateSpace, u: np.ndarray) -> np.ndarray:
    """``u`` (K,) through the filter, started at rest at ``u[0]`` (no start transient)."""
    n = filt.nstates
    x0 = np.linalg.solve(np.eye(n) - filt.A, filt.B[:, 0] * u[0])
    return simulate_lti(filt.A, filt.B, filt.C, filt.D, u.reshape(-1, 1), x0)[:, 0]


def amplitude_spectrum(x: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum (Hann window, mean removed): (ω in rad/s, |X|)."""
    w = np.hanning(x.size)
    X = np.fft.rfft((x - np.mean(x)) * w) * 2.0 / np.sum(w)
    return 2.0 * np.pi * np.fft.rfftfreq(x.size, dt), np.abs(X)


def _rms(e: np.ndarray) -> dict[str, float]:
    return {s: float(np.sqrt(np.mean(e[:, i] ** 2))) for i, s in enumerate(_STATES)}


def spectrum_study(seed: int = 0, cfg: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The study of the module docstring; arrays for the figure under ``"_traces"``."""
    c = load_config() if cfg is None else cfg
    sc = c["spectrum"]
    wc = float(sc["cutoff"])
    run = run_pendulum("lqr", "down-up", "regulate", seed=seed, cfg=c, latency=False)
    res = run.result
    h = run.setup.h
    x = np.asarray(res.x, dtype=float)
    est = np.asarray(res.estimates, dtype=float)
    err_raw = est - x
    out: dict[str, Any] = {
        "cutoff_rad_s": wc,
        "delay_002_s": float(sc["delay_002"]),
        "rms_estimate_error_raw": {
            s: float(np.sqrt(np.mean(err_raw[:, i] ** 2))) for i, s in enumerate(_STATES)
        },
        "filters": {},
    }
    w_ad, spec_raw = amplitude_spectrum(est[:, 2], h)
    _, spec_err = amplitude_spectrum(err_raw[:, 2], h)
    above = w_ad > wc
    out["alpha_dot_error_power_above_cutoff"] = float(
        np.sum(spec_err[above] ** 2) / np.sum(spec_err**2)
    )
    traces: dict[str, Any] = {"w": w_ad, "raw": spec_raw, "filtered": {}, "response": {}}
    for order in [int(o) for o in sc["orders"]]:
        filt = butterworth(order, wc, h)
        fe = np.column_stack([filter_signal(filt, est[:, i]) for i in range(4)])
        fx = np.column_stack([filter_signal(filt, x[:, i]) for i in range(4)])
        err = fe - x
        noise = fe - fx  # the filter applied to the estimate error: the noise left
        lag = fx - x  # what the filter's delay costs on the true signal
        closed = (1.0 if order == 1 else math.sqrt(2.0)) / wc if order <= 2 else None
        _, spec_f = amplitude_spectrum(fe[:, 2], h)
        b, a = sps.ss2tf(filt.A, filt.B, filt.C, filt.D)
        _, H = sps.freqz(np.ravel(b), np.ravel(a), worN=w_ad * h)
        out["filters"][f"order_{order}"] = {
            "dc_group_delay_s": dc_group_delay(filt),
            "continuous_dc_group_delay_s": closed,
            "rms_estimate_error_filtered": _rms(err),
            "rms_noise_filtered": _rms(noise),
            "rms_lag_error": _rms(lag),
        }
        traces["filtered"][order] = spec_f
        traces["response"][order] = np.abs(H)
    out["_traces"] = traces
    return out


def _text(report: Mapping[str, Any]) -> str:
    raw = report["rms_estimate_error_raw"]
    lines = [
        f"scenario: {report['scenario']} (pendulum-lqr at down-up, cut-off "
        f"{report['cutoff_rad_s']:g} rad/s; 002: delay about {report['delay_002_s']:g} s)",
        "rms estimate error (alpha rad, beta rad, alpha_dot rad/s, beta_dot rad/s): raw "
        + ", ".join(f"{raw[s]:.2e}" for s in _STATES),
        f"alpha_dot error power above the cut-off: "
        f"{100 * report['alpha_dot_error_power_above_cutoff']:.1f} %",
    ]
    for name, f in report["filters"].items():
        cont = f["continuous_dc_group_delay_s"]
        lines.append(
            f"{name}: DC group delay {f['dc_group_delay_s']:.4f} s"
            + ("" if cont is None else f" (continuous {cont:.4f} s)")
        )
        for key in ("rms_noise_filtered", "rms_lag_error", "rms_estimate_error_filtered"):
            e = f[key]
            lines.append(f"  {key}: " + ", ".join(f"{e[s]:.2e}" for s in _STATES))
    if "files" in report:
        lines.append("files: " + ", ".join(sorted(report["files"].values())))
    return "\n".join(lines) + "\n"


@dataclass(eq=False)
class PendulumSpectrumScenario:
    """``pendulum-spectrum`` for the registry (module docstring)."""

    name: str = "pendulum-spectrum"
    description: str = (
        "002 fig. 3.2: the observer estimate's spectrum and 002's 15 rad/s low-pass (its delay)"
    )
    options: tuple[ScenarioOption, ...] = ()

    def text(self, report: Mapping[str, Any]) -> str:
        """The study's lines."""
        return _text(report)

    def campaign(self, **options: Any) -> CampaignPlan:
        """Refused: an analysis of one run (see the message)."""
        check_options(self, options)
        raise CapabilityError(
            "pendulum-spectrum analyses the estimate of one pendulum-lqr run; for a Monte "
            "Carlo of that law use `rotorlab montecarlo pendulum-lqr`."
        )

    def flight_law(self, *, seed: int = 0, **options: Any) -> FlightLaw:
        """Refused: the law is pendulum-lqr's (see the message)."""
        check_options(self, options)
        check_seed(seed)
        raise CapabilityError(
            "pendulum-spectrum filters pendulum-lqr's estimate offline; generate the law "
            "with `rotorlab codegen pendulum-lqr`."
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
        (``plots``) pendulum_spectrum.png. ``seed`` draws the encoder noise."""
        from rotorlab.report import jsonable, write_report

        check_options(self, options)
        seed, out, plots, progress = check_run(seed=seed, out=out, plots=plots, progress=progress)
        if progress is not None:
            progress(f"{self.name}: pendulum-lqr at down-up, then the filters")
        study = spectrum_study(seed)
        traces = study.pop("_traces")
        report: dict[str, Any] = jsonable({"scenario": self.name, "seed": seed, **study})
        if out is not None:
            outp = Path(out)
            outp.mkdir(parents=True, exist_ok=True)
            files: dict[str, str] = {}
            if plots:
                from rotorlab.report.study_figures import spectrum_figure

                spectrum_figure(
                    outp / "pendulum_spectrum.png",
                    traces,
                    cutoff=study["cutoff_rad_s"],
                    title="002 fig. 3.2: spectrum of the estimated alpha_dot, raw and low-passed",
                )
                files["figure"] = str(outp / "pendulum_spectrum.png")
            report = write_report(report, outp, files, text=_text)
        return report


register(PendulumSpectrumScenario())
