"""Figures of the documents' side studies (Agg canvas: no pyplot, no window).

- :func:`step_pair_figure`: 004 figure 2, the linear and nonlinear step responses side
  by side (one row per stepped input, positions and angles).
- :func:`delay_figure`: 002's laws against a computation delay (spectral radius of the
  linear loop and the simulated outcome per delay).
- :func:`observer_poles_figure`: 001's observer-pole study (the true and estimated rate
  over the pitch step, per pattern and sigma).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["delay_figure", "observer_poles_figure", "spectrum_figure", "step_pair_figure"]


def _figure(rows: int, cols: int, title: str, size: tuple[float, float]) -> tuple[Any, Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    ax = np.atleast_2d(np.asarray(fig.subplots(rows, cols, squeeze=False), dtype=object))
    if title:
        fig.suptitle(title)
    return fig, ax


def _save(fig: Any, path: str | Path) -> None:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=110)


def step_pair_figure(path: str | Path, responses: Sequence[Any], *, title: str = "") -> None:
    """Write one row per response (a :class:`rotorlab.scenarios.quad_steps.StepResponse`):
    left x, y, z (m), right phi, theta, psi (deg); nonlinear solid, linear dashed."""
    fig, ax = _figure(len(responses), 2, title, (11, 2.4 * len(responses)))
    colors = ("tab:blue", "tab:orange", "tab:green")
    for i, r in enumerate(responses):
        for col, (sl, scale, unit) in enumerate(
            ((slice(0, 3), 1.0, "m"), (slice(3, 6), 180.0 / np.pi, "deg"))
        ):
            a = ax[i, col]
            for c, j in zip(colors, range(sl.start, sl.stop), strict=True):
                a.plot(r.t, r.y_nonlinear[:, j] * scale, color=c, label=r.outputs[j])
                a.plot(r.t, r.y_linear[:, j] * scale, color=c, ls="--")
            a.set_ylabel(unit)
            a.set_title(f"{r.input} step {r.amount:g}", fontsize=9)
            a.grid(True, alpha=0.3)
            a.legend(fontsize=7, loc="upper left")
    for a in ax[-1]:
        a.set_xlabel("t (s)")
    _save(fig, path)


def delay_figure(
    path: str | Path, rows: Mapping[str, Sequence[Mapping[str, Any]]], *, title: str = ""
) -> None:
    """Per law: the linear loop's spectral radius against the delay (in samples), with the
    simulated nonlinear runs marked stable (o) or not (x)."""
    fig, ax = _figure(1, 1, title, (8, 4.5))
    a = ax[0, 0]
    for law, pts in rows.items():
        d = np.array([p["delay_samples"] for p in pts], dtype=float)
        rho = np.array([p["spectral_radius"] for p in pts], dtype=float)
        (line,) = a.plot(d, rho, marker=".", label=f"{law}: linear loop")
        ok = np.array([bool(p["simulated_stable"]) for p in pts])
        a.plot(
            d[ok], rho[ok], "o", mfc="none", color=line.get_color(), label=f"{law}: simulated, held"
        )
        a.plot(d[~ok], rho[~ok], "x", color=line.get_color(), label=f"{law}: simulated, lost")
    a.axhline(1.0, color="k", lw=0.8, ls=":")
    a.set_xlabel("computation delay (samples)")
    a.set_ylabel("spectral radius of the closed loop")
    a.grid(True, alpha=0.3)
    a.legend(fontsize=8)
    _save(fig, path)


def observer_poles_figure(
    path: str | Path,
    studies: Sequence[Mapping[str, Any]],
    *,
    title: str = "",
) -> None:
    """One panel per observer: the true and the estimated rate (deg/s) over the run.
    ``studies``: dicts with ``label``, ``t`` (s), ``rate_true`` and ``rate_estimate``
    (rad/s)."""
    cols = 2
    rows = (len(studies) + cols - 1) // cols
    fig, ax = _figure(rows, cols, title, (11, 2.3 * rows))
    for i, s in enumerate(studies):
        a = ax[i // cols, i % cols]
        a.plot(s["t"], np.degrees(s["rate_estimate"]), color="tab:red", lw=0.6, label="estimate")
        a.plot(s["t"], np.degrees(s["rate_true"]), color="k", lw=1.0, label="true")
        a.set_title(s["label"], fontsize=9)
        a.set_ylabel("deg/s")
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7, loc="upper right")
    for a in ax[-1]:
        a.set_xlabel("t (s)")
    _save(fig, path)


def spectrum_figure(
    path: str | Path,
    traces: Mapping[str, Any],
    *,
    cutoff: float,
    title: str = "",
) -> None:
    """002 fig. 3.2: amplitude spectra of the raw and filtered estimate (log-log) and the
    filters' magnitude responses. ``traces``: ``w`` (rad/s), ``raw``, ``filtered``
    (order -> spectrum), ``response`` (order -> |H|)."""
    fig, ax = _figure(2, 1, title, (9, 7))
    a, b = ax[0, 0], ax[1, 0]
    w = np.asarray(traces["w"])
    keep = w > 0
    a.loglog(w[keep], np.asarray(traces["raw"])[keep], lw=0.7, label="estimate")
    for order, spec in traces["filtered"].items():
        a.loglog(w[keep], np.asarray(spec)[keep], lw=0.7, label=f"filtered, order {order}")
        b.loglog(
            w[keep], np.asarray(traces["response"][order])[keep], label=f"Butterworth order {order}"
        )
    for c in (a, b):
        c.axvline(cutoff, color="k", ls=":", lw=0.8)
        c.grid(True, which="both", alpha=0.3)
        c.legend(fontsize=8)
    a.set_ylabel("|X| (rad/s)")
    b.set_ylabel("|H|")
    b.set_xlabel("ω (rad/s)")
    _save(fig, path)
