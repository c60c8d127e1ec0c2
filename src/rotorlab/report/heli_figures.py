"""Figures of the 3-DOF helicopter scenarios (reference 001's plots), matplotlib Agg.

:func:`write` is called by :mod:`rotorlab.scenarios.heli` only when an output directory
is given; it never shows a window and returns the paths it wrote (PNG files):

- step responses with their references (001 fig. 2-7: pitch, elevation rate, travel rate);
- estimates against measurements and true states (001 fig. 8, 10, 11);
- pole plots of the controller and observer eigenvalues (001 fig. 9);
- the noise-amplification sweep (RMS voltage jitter against the observer radius).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rotorlab.errors import InvalidOptionError
from rotorlab.report.pyplot import agg_pyplot, save_figure

__all__ = ["write"]

_STATE_LABELS = ("p", "p_dot", "e", "e_dot", "lam", "lam_dot")


def _pitch_steps(runs: Mapping[str, Any], path: Path, written: list[str]) -> None:
    plt = agg_pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for i, (label, res) in enumerate(runs.items()):
        line = ax.plot(res.t, np.degrees(res.x[:, 0]), label=label)[0]
        if i == 0 or label.split(",")[0] != list(runs)[i - 1].split(",")[0]:
            ax.plot(res.t, np.degrees(res.r[:, 0]), "--", color=line.get_color(), lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("pitch p [deg]")
    ax.set_title("PD pitch steps (001 eq. 21, table 1); dashed: reference")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    save_figure(fig, path, written)


def _travel(runs: Mapping[str, Any], path: Path, written: list[str]) -> None:
    plt = agg_pyplot()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for label, res in runs.items():
        line = a1.plot(res.t, np.degrees(res.x[:, 5]), label=label)[0]
        a2.plot(res.t, np.degrees(res.x[:, 0]), color=line.get_color())
    res0 = next(iter(runs.values()))
    a1.plot(res0.t, np.degrees(res0.r[:, 0]), "k--", lw=0.8, label="reference")
    a1.set_ylabel("travel rate [deg/s]")
    a2.set_ylabel("pitch p [deg]")
    a2.set_xlabel("t [s]")
    a1.set_title("P travel-rate loop (001 eq. 27) for each K_rp")
    a1.legend(fontsize=7)
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
    save_figure(fig, path, written)


def _tracking(runs: Mapping[str, Any], path: Path, written: list[str], title: str) -> None:
    plt = agg_pyplot()
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    for label, res in runs.items():
        line = a1.plot(res.t, np.degrees(res.x[:, 0]), label=label)[0]
        a2.plot(res.t, np.degrees(res.x[:, 3]), color=line.get_color())
        # one colour per run; V_f solid, V_b dashed (two styles, both legible at lw 1)
        a3.plot(res.t, res.u[:, 0], color=line.get_color(), lw=1.0, ls="-")
        a3.plot(res.t, res.u[:, 1], color=line.get_color(), lw=1.0, ls="--")
    res0 = next(iter(runs.values()))
    a1.plot(res0.t, np.degrees(res0.r[:, 0]), "k--", lw=0.8, label="reference")
    a2.plot(res0.t, np.degrees(res0.r[:, 1]), "k--", lw=0.8)
    a1.set_ylabel("pitch [deg]")
    a2.set_ylabel("elevation rate [deg/s]")
    a3.plot([], [], "k-", lw=1.0, label="V_f (front)")
    a3.plot([], [], "k--", lw=1.0, label="V_b (back)")
    a3.legend(fontsize=7, loc="best")
    a3.set_ylabel("motor voltage [V]")
    a3.set_xlabel("t [s]")
    a1.set_title(title)
    a1.legend(fontsize=7)
    for a in (a1, a2, a3):
        a.grid(True, alpha=0.3)
    save_figure(fig, path, written)


def _estimates(
    res: Any, path: Path, written: list[str], title: str, used: Sequence[str] | None = None
) -> None:
    """True state, estimate and, for the encoders the estimator reads (``used``, default
    all of the result's measurements), the measurement."""
    if res.estimates is None:
        return
    plt = agg_pyplot()
    fig, axes = plt.subplots(3, 2, figsize=(9, 7), sharex=True)
    # state index -> measurement column, by name: only the encoders the estimator reads
    # are drawn as "measured" (heli-observer-2's (e, lam) loop has no pitch measurement)
    measured = tuple(getattr(res, "measurements", ()))
    read = measured if used is None else tuple(used)
    meas = {
        k: measured.index(n) for k, n in enumerate(_STATE_LABELS) if n in measured and n in read
    }
    for i, ax in enumerate(axes.T.ravel()):
        k = [0, 2, 4, 1, 3, 5][i]
        ax.plot(res.t, np.degrees(res.x[:, k]), "k", lw=0.8, label="true")
        if k in meas:
            ax.plot(res.t, np.degrees(res.y[:, meas[k]]), color="0.6", lw=0.6, label="measured")
        ax.plot(res.t, np.degrees(res.estimates[:, k]), "r", lw=0.8, label="estimate")
        unit = "deg/s" if k % 2 else "deg"
        ax.set_ylabel(f"{_STATE_LABELS[k]} [{unit}]")
        ax.grid(True, alpha=0.3)
    for ax in axes.ravel():  # each panel says which traces it has
        ax.legend(fontsize=6, loc="best")
    axes[0, 0].set_title(title)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    save_figure(fig, path, written)


def _poles(poles: Mapping[str, Any], path: Path, written: list[str]) -> None:
    plt = agg_pyplot()
    fig, ax = plt.subplots(figsize=(5, 5))
    markers = "xo+sd^"
    for i, (label, p) in enumerate(poles.items()):
        p = np.asarray(p, dtype=complex)
        ax.plot(p.real, p.imag, markers[i % len(markers)], label=label, mfc="none")
    ax.axvline(0.0, color="k", lw=0.6)
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("Re [rad/s]")
    ax.set_ylabel("Im [rad/s]")
    ax.set_title("closed-loop and observer eigenvalues (001 fig. 9)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    save_figure(fig, path, written)


def _sweep(sweep: Sequence[Mapping[str, float]], path: Path, written: list[str]) -> None:
    plt = agg_pyplot()
    fig, a1 = plt.subplots(figsize=(6, 4))
    s = [r["sigma"] for r in sweep]
    a1.plot(s, [r["jitter_V_s"] for r in sweep], "o-", label="V_s jitter")
    a1.plot(s, [r["jitter_V_d"] for r in sweep], "s-", label="V_d jitter")
    a1.set_xlabel("observer radius sigma [rad/s]")
    a1.set_ylabel("RMS voltage jitter [V]")
    a2 = a1.twinx()
    a2.plot(s, [r["rms_p_dot_error_deg_s"] for r in sweep], "k^--", label="p_dot error")
    a2.set_ylabel("RMS pitch-rate estimate error [deg/s]")
    a1.set_title("noise amplification as the observer gets faster")
    a1.legend(loc="upper left", fontsize=7)
    a2.legend(loc="lower right", fontsize=7)
    a1.grid(True, alpha=0.3)
    save_figure(fig, path, written)


def write(kind: str, outdir: Path, **data: Any) -> list[str]:
    """Write the figures of one helicopter scenario into ``outdir``; returns the paths.

    ``kind`` is ``"pd"`` (``steps``, ``travel``), ``"lqr"``/``"lqi"`` (``runs``,
    ``poles``), ``"observer"`` (``runs``, ``poles``, ``sweep``) or ``"observer2"``
    (``runs``, ``poles``, optional ``measured``: label -> the encoders that observer
    reads); the values are the scenario's SimResults by label.
    """
    outdir = Path(outdir)
    written: list[str] = []
    if kind == "pd":
        _pitch_steps(data["steps"], outdir / "pitch_steps.png", written)
        _travel(data["travel"], outdir / "travel_rate.png", written)
    elif kind in ("lqr", "lqi"):
        title = "LQR u = P r - K x" if kind == "lqr" else "LQR vs LQI (integral action)"
        _tracking(data["runs"], outdir / "tracking.png", written, title)
        _poles(data["poles"], outdir / "poles.png", written)
    elif kind == "observer":
        for label, res in data["runs"].items():
            _estimates(res, outdir / f"estimates_{label}.png", written, f"observer ({label})")
        _tracking(data["runs"], outdir / "tracking.png", written, "LQR / LQI with observer")
        _poles(data["poles"], outdir / "poles.png", written)
        _sweep(data["sweep"], outdir / "noise_sweep.png", written)
    elif kind == "observer2":
        for label, res in data["runs"].items():
            name = label.replace(" ", "_")
            used = data.get("measured", {}).get(label)
            _estimates(res, outdir / f"estimates_{name}.png", written, f"observer, {label}", used)
        _poles(data["poles"], outdir / "poles.png", written)
    else:
        raise InvalidOptionError(
            f"unknown helicopter figure kind {kind!r}; use pd, lqr, lqi, observer or observer2."
        )
    return written
