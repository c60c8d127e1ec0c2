"""Figures of the reference 003 scenarios (``robust-*``), matplotlib Agg, never shown.

- :func:`flight_figure`: position x, y, z and angles φ, θ, ψ against time with their
  references (003 figures 9-12);
- :func:`controls_figure`: the control signals (thrust, τx, τy, τz) of several
  controllers in one flight each (003 figure 14).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.report.pyplot import agg_pyplot, save_figure

__all__ = ["controls_figure", "flight_figure"]


def flight_figure(
    path: str | Path,
    result: Any,
    *,
    position_reference: ArrayLike,
    attitude_reference: ArrayLike,
    title: str = "",
    events: tuple[float, ...] = (),
) -> list[str]:
    """Two panels: x, y, z (m) and φ, θ, ψ (rad) against t, references dashed.

    ``position_reference`` (3,) (a set point) or (K, 3) (a trajectory, e.g. a quintic
    move), ``attitude_reference`` (K, 3) (the inner loop's held references); ``events``
    are marked by vertical lines (the disturbance steps).
    """
    plt = agg_pyplot()
    t = np.asarray(result.t, dtype=float)
    x = np.asarray(result.x, dtype=float)
    pr = np.asarray(position_reference, dtype=float)
    ar = np.asarray(attitude_reference, dtype=float)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for i, name in enumerate(("x", "y", "z")):
        line = a1.plot(t, x[:, i], label=name)[0]
        if pr.ndim == 1:
            a1.axhline(pr[i], ls="--", lw=0.8, color=line.get_color())
        else:
            a1.plot(t, pr[:, i], "--", lw=0.8, color=line.get_color())
    for i, name in enumerate(("phi", "theta", "psi")):
        line = a2.plot(t, x[:, 6 + i], label=name)[0]
        a2.plot(t, ar[:, i], "--", lw=0.8, color=line.get_color())
    for a in (a1, a2):
        for te in events:
            a.axvline(te, color="0.6", lw=0.6)
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7)
    a1.set_ylabel("position [m]")
    a2.set_ylabel("angle [rad]")
    a2.set_xlabel("t [s]")
    a1.set_title(title)
    written: list[str] = []
    save_figure(fig, Path(path), written)
    return written


def controls_figure(path: str | Path, runs: Mapping[str, Any], *, title: str = "") -> list[str]:
    """Four panels: the applied thrust (N) and torques (N m) of each labelled run."""
    plt = agg_pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
    labels = ("thrust [N]", "tau_x [N m]", "tau_y [N m]", "tau_z [N m]")
    for label, res in runs.items():
        u = np.asarray(res.u, dtype=float)
        for i, a in enumerate(axes):
            a.plot(res.t, u[:, i], lw=0.8, label=label)
    for a, yl in zip(axes, labels, strict=True):
        a.set_ylabel(yl)
        a.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[0].set_title(title)
    axes[-1].set_xlabel("t [s]")
    written: list[str] = []
    save_figure(fig, Path(path), written)
    return written
