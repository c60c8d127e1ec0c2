"""Figures of the EAGLE attitude scenario (reference 000, sections VIII-IX), matplotlib Agg.

:func:`write` is called by :mod:`rotorlab.scenarios.eagle` only when an output directory
is given; it never shows a window and returns the PNG paths it wrote:

- ``attitude.png``: roll, pitch, yaw and their references (deg), the attitude error angle;
- ``rates_motors.png``: body rates, motor speeds and the relative motor voltages;
- ``estimates.png``: the filter's estimate errors with their ±3σ bands;
- ``poles.png``: the controller and observer poles in the unit disc.

:func:`write_hover` draws the navigation scenario (:mod:`rotorlab.scenarios.eagle_hover`,
000 section X):

- ``hover_altitude.png``: the altitude of each sonar pipeline, the setpoint, the raw
  sonar readings (outliers at 0 m and 5 m clipped to the axes);
- ``hover_position.png``: the top view of each pipeline's path and x, y against time;
- ``hover_estimates.png``: the navigation filter's errors (position, velocity) with the
  filter's own ±3σ, median + gate pipeline;
- ``hover_motors.png``: the motor voltages of each pipeline.

:func:`write_mission` draws ``eagle-mission``: the mode timeline with every event, the
position against its setpoint, the motor voltages, and the top view with the square.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rotorlab.report.pyplot import agg_pyplot, save_figure

__all__ = ["write", "write_hover", "write_mission"]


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


def _hover_altitude(runs: Mapping[str, Any], setpoint: Any, path: Path, written: list[str]) -> None:
    plt = agg_pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    sp = float(setpoint[2])
    first = next(iter(runs.values()))
    t = np.asarray(first.t)
    y = np.asarray(first.y)[:, 2]
    fresh = np.isfinite(y)
    ax.plot(t[fresh], y[fresh], ".", ms=2, color="0.6", label="sonar range (raw)")
    for name, res in runs.items():
        ax.plot(np.asarray(res.t), np.asarray(res.x)[:, 2], lw=0.9, label=name)
    ax.axhline(sp, color="k", ls="--", lw=0.7, label="setpoint")
    ax.set_ylim(sp - 0.3, sp + 0.3)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("altitude z [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper right", ncol=2)
    ax.set_title("altitude hold with sonar outliers (0 m, 5 m: off the axes)")
    save_figure(fig, path, written)


def _hover_position(runs: Mapping[str, Any], setpoint: Any, path: Path, written: list[str]) -> None:
    plt = agg_pyplot()
    fig = plt.figure(figsize=(10, 5))
    top = fig.add_subplot(1, 2, 1)
    ax_x = fig.add_subplot(2, 2, 2)
    ax_y = fig.add_subplot(2, 2, 4, sharex=ax_x)
    for name, res in runs.items():
        x = np.asarray(res.x)
        t = np.asarray(res.t)
        top.plot(x[:, 0], x[:, 1], lw=0.8, label=name)
        ax_x.plot(t, x[:, 0], lw=0.8, label=name)
        ax_y.plot(t, x[:, 1], lw=0.8, label=name)
    top.plot([setpoint[0]], [setpoint[1]], "k+", ms=12, label="setpoint")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_aspect("equal", adjustable="datalim")
    top.grid(True, alpha=0.3)
    top.legend(fontsize=7)
    top.set_title("loiter: top view")
    ax_x.set_ylabel("x [m]")
    ax_y.set_ylabel("y [m]")
    ax_y.set_xlabel("t [s]")
    for a in (ax_x, ax_y):
        a.grid(True, alpha=0.3)
    save_figure(fig, path, written)


def _hover_estimates(res: Any, trace: Any, path: Path, written: list[str]) -> None:
    plt = agg_pyplot()
    x = np.asarray(res.x)
    n = min(len(x), len(trace.x_pred))
    t = np.asarray(res.t)[:n]
    err = x[:n, 0:6] - trace.x_pred[:n, 0:6]
    sig = trace.sigma_pred[:n, 0:6]
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for g, (ax, unit) in enumerate(zip(axes, ("m", "m/s"), strict=True)):
        for i, axis in enumerate("xyz"):
            j = 3 * g + i
            line = ax.plot(t, err[:, j], lw=0.6, label=axis)[0]
            ax.plot(t, 3.0 * sig[:, j], color=line.get_color(), ls="--", lw=0.6)
            ax.plot(t, -3.0 * sig[:, j], color=line.get_color(), ls="--", lw=0.6)
        ax.set_ylabel(f"{'position' if g == 0 else 'velocity'} error [{unit}]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper right", ncol=3)
        ax.set_ylim(-0.1 if g == 0 else -0.2, 0.1 if g == 0 else 0.2)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title("navigation filter errors x - x̂[k|k-1] (median + gate); dashed: ±3σ of P")
    save_figure(fig, path, written)


def _hover_motors(runs: Mapping[str, Any], path: Path, written: list[str]) -> None:
    plt = agg_pyplot()
    fig, axes = plt.subplots(len(runs), 1, figsize=(8, 2.2 * len(runs)), sharex=True)
    for ax, (name, res) in zip(np.atleast_1d(axes), runs.items(), strict=True):
        u = np.asarray(res.u)
        t = np.asarray(res.t)[: len(u)]
        for i in range(u.shape[1]):
            ax.plot(t, u[:, i], lw=0.5, label=f"v{i + 1}")
        ax.set_ylabel(f"{name} [1]", fontsize=8)
        ax.grid(True, alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize=7, loc="upper right", ncol=4)
    np.atleast_1d(axes)[0].set_title("motor voltages (0 = V_min, 1 = V_max)")
    np.atleast_1d(axes)[-1].set_xlabel("t [s]")
    save_figure(fig, path, written)


def write_hover(
    outdir: Path,
    runs: Mapping[str, Any],
    traces: Mapping[str, Any],
    setpoint: Any,
) -> list[str]:
    """The navigation scenario's figures (module docstring); returns the paths.

    ``runs``: pipeline -> SimResult; ``traces``: pipeline ->
    :class:`rotorlab.laws.AutopilotTrace`; ``setpoint`` ``(x, y, z, psi)``.
    """
    outdir = Path(outdir)
    written: list[str] = []
    _hover_altitude(runs, setpoint, outdir / "hover_altitude.png", written)
    _hover_position(runs, setpoint, outdir / "hover_position.png", written)
    last = list(runs)[-1]
    _hover_estimates(runs[last], traces[last], outdir / "hover_estimates.png", written)
    _hover_motors(runs, outdir / "hover_motors.png", written)
    return written


def _mission_timeline(rec: Any, path: Path, written: list[str]) -> None:
    from rotorlab.laws import FlightEventCode, FlightMode

    plt = agg_pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True, height_ratios=[1.2, 1, 1])
    ax = axes[0]
    ax.step(rec.t, rec.mode, where="post", color="k", lw=1.2)
    ax.set_yticks([int(m) for m in FlightMode], [m.name.lower() for m in FlightMode], fontsize=7)
    skip = (FlightEventCode.MODE_CHANGED,)
    for i, (t, code, _v) in enumerate(e for e in rec.events if e[1] not in skip):
        ax.axvline(t, color="tab:red", lw=0.6, alpha=0.6)
        ax.text(t, 6.4 - 0.9 * (i % 3), FlightEventCode(code).name, fontsize=6, rotation=0)
    ax.set_ylim(-0.5, 7.0)
    ax.set_title("flight mode and events")
    ax.grid(True, alpha=0.3)
    x = rec.x
    for j, (name, k) in enumerate((("x", 0), ("y", 1), ("z", 2))):
        axes[1].plot(rec.t, x[:, k], lw=0.9, color=f"C{j}", label=name)
        axes[1].plot(rec.t, rec.setpoint[:, k], lw=0.6, ls="--", color=f"C{j}")
    axes[1].set_ylabel("position [m]\n(dashed: setpoint)", fontsize=8)
    axes[1].legend(fontsize=7, ncol=3)
    axes[1].grid(True, alpha=0.3)
    for i in range(rec.u.shape[1]):
        axes[2].plot(rec.t, rec.u[:, i], lw=0.5, label=f"v{i + 1}")
    axes[2].set_ylabel("motor voltage [1]", fontsize=8)
    axes[2].set_xlabel("t [s]")
    axes[2].legend(fontsize=7, ncol=4)
    axes[2].grid(True, alpha=0.3)
    save_figure(fig, path, written)


def _mission_top(rec: Any, path: Path, written: list[str]) -> None:
    from rotorlab.laws import FlightMode

    plt = agg_pyplot()
    fig, ax = plt.subplots(figsize=(6, 6))
    armed = rec.mode != FlightMode.DISARMED
    ax.plot(rec.x[armed, 0], rec.x[armed, 1], lw=0.8, color="0.5", label="flown")
    trk = rec.mode == FlightMode.TRACKING
    ax.plot(rec.x[trk, 0], rec.x[trk, 1], lw=1.2, color="tab:blue", label="flown, tracking")
    ax.plot(rec.r[trk, 0], rec.r[trk, 1], lw=0.8, ls="--", color="k", label="square reference")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("top view")
    save_figure(fig, path, written)


def write_mission(outdir: Path, res: Any, record: Any) -> list[str]:
    """The mission's figures: ``mission_timeline.png`` (modes with the events, position
    and setpoint, motor voltages) and ``mission_top.png`` (the path from above with the
    square); ``record`` is :func:`rotorlab.scenarios.eagle_mission.mission_record`."""
    del res
    outdir = Path(outdir)
    written: list[str] = []
    _mission_timeline(record, outdir / "mission_timeline.png", written)
    _mission_top(record, outdir / "mission_top.png", written)
    return written
