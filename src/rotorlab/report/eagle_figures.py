"""Figures of the EAGLE attitude scenario (reference 000, sections VIII-IX), matplotlib Agg.

:func:`write` is called by :mod:`rotorlab.scenarios.eagle` only when an output directory
is given; it never shows a window and returns the PNG paths it wrote:

- ``attitude.png``: roll, pitch, yaw and their references (deg), the attitude error angle;
- ``rates_motors.png``: body rates, motor speeds and the relative motor voltages;
- ``estimates.png``: the filter's estimate errors with their ±3σ bands;
- ``poles.png``: the controller and observer poles in the unit disc.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rotorlab.report.pyplot import agg_pyplot, save_figure

__all__ = ["write"]


def _unwrapped_deg(euler: np.ndarray) -> np.ndarray:
    """Euler angles in degrees, yaw unwrapped (a turn through ±180° stays continuous)."""
    out = np.degrees(euler)
    out[:, 2] = np.degrees(np.unwrap(euler[:, 2]))
    return out


def _attitude(
    runs: Mapping[str, Any], refs: Mapping[str, np.ndarray], path: Path, written: list[str]
) -> None:
    from rotorlab.rotation import qconj, qmul, to_euler

    plt = agg_pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    names = ("roll φ", "pitch θ", "yaw ψ")
    for kind, res in runs.items():
        n = len(refs[kind])
        t = np.asarray(res.t)[:n]
        eul = _unwrapped_deg(to_euler(np.asarray(res.x)[:n, 6:10]))
        for i in range(3):
            axes[i].plot(t, eul[:, i], label=kind.upper())
        e = qmul(qconj(refs[kind]), np.asarray(res.x)[:n, 6:10])
        ang = np.degrees(2.0 * np.arctan2(np.linalg.norm(e[:, 1:], axis=1), np.abs(e[:, 0])))
        axes[3].plot(t, ang, label=kind.upper())
    kind0 = next(iter(runs))
    ref = _unwrapped_deg(to_euler(refs[kind0]))
    t0 = np.asarray(runs[kind0].t)[: len(ref)]
    for i in range(3):
        axes[i].plot(t0, ref[:, i], "k--", lw=0.8, label="reference")
        axes[i].set_ylabel(f"{names[i]} [deg]")
        axes[i].grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper right")
    axes[3].set_ylabel("error angle [deg]")
    axes[3].set_yscale("log")
    axes[3].grid(True, alpha=0.3)
    axes[3].set_xlabel("t [s]")
    axes[0].set_title("EAGLE attitude from the RC sticks (000 VIII-IX); dashed: reference")
    save_figure(fig, path, written)


def _rates_motors(res: Any, path: Path, written: list[str]) -> None:
    plt = agg_pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    t = np.asarray(res.t)
    x = np.asarray(res.x)
    for i, name in enumerate(("ω_x", "ω_y", "ω_z")):
        axes[0].plot(t, np.degrees(x[:, 10 + i]), label=name)
    axes[0].set_ylabel("body rates [deg/s]")
    for i in range(4):
        axes[1].plot(t, x[:, 13 + i], label=f"n{i + 1}")
    axes[1].set_ylabel("motor speeds [rev/s]")
    u = np.asarray(res.u)
    tu = t[: len(u)]
    for i in range(4):
        axes[2].plot(tu, u[:, i], lw=0.7, label=f"v{i + 1}")
    axes[2].set_ylabel("relative voltage [1]")
    axes[2].set_xlabel("t [s]")
    for a in axes:
        a.legend(fontsize=7, loc="upper right", ncol=4)
        a.grid(True, alpha=0.3)
    axes[0].set_title("LQI: body rates, motor speeds, motor signals (0 = V_min, 1 = V_max)")
    save_figure(fig, path, written)


def _estimates(errors: Mapping[str, Any], path: Path, written: list[str]) -> None:
    plt = agg_pyplot()
    groups = [k for k in errors if k != "t"]
    t = errors["t"]
    fig, axes = plt.subplots(len(groups), 1, figsize=(8, 2.2 * len(groups)), sharex=True)
    for ax, g in zip(axes, groups, strict=True):
        e, s, unit, scale = errors[g]
        for i, axis in enumerate("xyz"):
            line = ax.plot(t, e[:, i] * scale, lw=0.7, label=axis)[0]
            ax.axhline(3.0 * s[i] * scale, color=line.get_color(), ls="--", lw=0.6)
            ax.axhline(-3.0 * s[i] * scale, color=line.get_color(), ls="--", lw=0.6)
        ax.set_ylabel(f"{g.replace('_', ' ')} [{unit}]", fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper right", ncol=3)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title("Kalman filter estimate errors (x - x̂[k|k-1]); dashed: ±3σ (steady P)")
    save_figure(fig, path, written)


def _poles(poles: Mapping[str, Any], path: Path, written: list[str]) -> None:
    plt = agg_pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    th = np.linspace(0.0, 2.0 * np.pi, 400)
    ax.plot(np.cos(th), np.sin(th), "k", lw=0.6)
    markers = {"lqr": "x", "lqi": "+", "observer": "o"}
    for label, p in poles.items():
        z = np.asarray(p, dtype=float)
        ax.plot(z[:, 0], z[:, 1], markers.get(label, "s"), mfc="none", label=label)
    ax.set_xlabel("Re z")
    ax.set_ylabel("Im z")
    ax.set_aspect("equal")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    ax.set_title("poles of controller and observer (000 IX)")
    inset = ax.inset_axes((0.05, 0.05, 0.4, 0.4))
    for label, p in poles.items():
        z = np.asarray(p, dtype=float)
        inset.plot(z[:, 0], z[:, 1], markers.get(label, "s"), mfc="none")
    inset.set_xlim(0.6, 1.02)
    inset.set_ylim(-0.2, 0.2)
    inset.plot(np.cos(th), np.sin(th), "k", lw=0.6)
    inset.tick_params(labelsize=6)
    inset.set_title("near z = 1", fontsize=7)
    save_figure(fig, path, written)


def write(
    outdir: Path,
    runs: Mapping[str, Any],
    references: Mapping[str, np.ndarray],
    errors: Mapping[str, Any],
    poles: Mapping[str, Any],
) -> list[str]:
    """Write the figures into ``outdir``; returns the paths.

    ``runs``: law name -> SimResult; ``references``: law name -> (T, 4) reference
    quaternions; ``errors``: the LQI run's :func:`rotorlab.scenarios.eagle.estimate_errors`;
    ``poles``: label -> list of ``[re, im]``.
    """
    outdir = Path(outdir)
    written: list[str] = []
    _attitude(runs, references, outdir / "attitude.png", written)
    _rates_motors(runs["lqi"], outdir / "rates_motors.png", written)
    _estimates(errors, outdir / "estimates.png", written)
    _poles(poles, outdir / "poles.png", written)
    return written
