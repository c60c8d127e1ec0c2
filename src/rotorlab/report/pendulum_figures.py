"""Figures of the wheel-pendulum scenarios (002 figs. 5.1-5.10): alpha, beta, u, reference.

Matplotlib's Agg canvas (no pyplot, no window, no global state). Three panels over time:
alpha with its reference, beta with its equilibrium value, and the commanded and applied
torque with the bound ``|u| <= u_max``; the pushes on the second arm are shaded, and a
swing-up run marks the hand-over to the balancing law.

Runs that diverged or stopped are drawn too, up to their end: non-finite samples (a
diverged state) are left out of the lines, and the outcome is added to the title
(:func:`outcome_title`).
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["compare_figure", "outcome_title", "pendulum_figure", "run_figure"]


def _finite(a: ArrayLike) -> np.ndarray:
    """Float copy of ``a`` with NaN where it is not finite (a gap in the plotted line)."""
    v = np.array(a, dtype=float)
    v[~np.isfinite(v)] = np.nan
    return v


def outcome_title(title: str, outcome: Any) -> str:
    """``title``, plus a line with the outcome (status and reason) unless it completed."""
    status = getattr(outcome, "status", "completed")
    if status == "completed":
        return title
    reason = getattr(outcome, "reason", "")
    line = textwrap.shorten(f"{status}: {reason}" if reason else status, width=110)
    return f"{title}\n{line}" if title else line


def _canvas(rows: int, title: str) -> tuple[Any, Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 8), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots(rows, 1, sharex=True)
    if title:
        fig.suptitle(title)
    return fig, ax


def _shade(ax: Any, pulses: Sequence[tuple[float, float]], handover: float | None) -> None:
    for a in ax:
        for i, (s, d) in enumerate(pulses):
            a.axvspan(s, s + d, color="tab:red", alpha=0.25, label="push" if i == 0 else None)
        if handover is not None:
            a.axvline(handover, color="tab:green", ls="--", lw=1.0, label="hand-over")
        a.grid(True, alpha=0.3)


def pendulum_figure(
    path: str | Path,
    *,
    t: ArrayLike,
    alpha: ArrayLike,
    beta: ArrayLike,
    u_cmd: ArrayLike,
    u: ArrayLike,
    alpha_ref: ArrayLike,
    beta_ref: float,
    u_max: float,
    pulses: Sequence[tuple[float, float]] = (),
    alpha_hat: ArrayLike | None = None,
    beta_hat: ArrayLike | None = None,
    handover: float | None = None,
    title: str = "",
) -> None:
    """Write the three-panel figure of one run as a PNG.

    Parameters
    ----------
    path : str or Path
    t : (K,) array_like
        Time (s).
    alpha, beta : (K,) array_like
        True angles (rad), plotted in rad as in 002.
    u_cmd, u : (K,) array_like
        Commanded and applied torque (N m).
    alpha_ref : (K,) array_like
        Alpha reference (rad).
    beta_ref : float
        Beta of the equilibrium (rad).
    u_max : float
        Torque bound (N m), drawn dashed.
    pulses : sequence of (start, duration)
        Pushes on the second arm (s), shaded.
    alpha_hat, beta_hat : (K,) array_like, optional
        Estimates, drawn dotted.
    handover : float, optional
        Time of the hand-over to the balancing law (swing-up), a vertical line.
    title : str

    Non-finite samples (a diverged run) are gaps in the lines.
    """
    ts = np.asarray(t, dtype=float)
    fig, ax = _canvas(3, title)
    ax[0].plot(ts, _finite(alpha_ref), "k--", lw=1.0, label="reference")
    ax[0].plot(ts, _finite(alpha), lw=1.5, label="α")
    if alpha_hat is not None:
        ax[0].plot(ts, _finite(alpha_hat), ":", lw=1.0, label="α̂")
    ax[0].set_ylabel("α [rad]")
    ax[1].axhline(beta_ref, color="k", ls="--", lw=1.0, label="equilibrium")
    ax[1].plot(ts, _finite(beta), lw=1.5, color="tab:orange", label="β")
    if beta_hat is not None:
        ax[1].plot(ts, _finite(beta_hat), ":", lw=1.0, label="β̂")
    ax[1].set_ylabel("β [rad]")
    ax[2].plot(ts, _finite(u_cmd), lw=1.0, color="tab:gray", label="commanded")
    ax[2].plot(ts, _finite(u), lw=1.3, color="tab:blue", label="applied")
    for sgn in (1.0, -1.0):
        ax[2].axhline(sgn * u_max, color="k", ls="--", lw=0.8, label="bound" if sgn > 0 else None)
    ax[2].set_ylabel("u [N m]")
    ax[2].set_xlabel("t [s]")
    _shade(ax, pulses, handover)
    for a in ax:
        a.legend(loc="upper right", fontsize="small")
    fig.savefig(str(path), dpi=100)


def _branch(beta_eq: float, beta: np.ndarray) -> float:
    """The equilibrium angle on the branch (beta_eq + 2 pi k) where the run ended: at its
    last finite beta (``beta_eq`` if there is none)."""
    ok = np.flatnonzero(np.isfinite(beta))
    if ok.size == 0:
        return beta_eq
    return beta_eq + 2.0 * np.pi * round((float(beta[ok[-1]]) - beta_eq) / (2.0 * np.pi))


def run_figure(path: str | Path, run: Any, *, title: str = "") -> None:
    """:func:`pendulum_figure` of a :class:`~rotorlab.scenarios.pendulum.PendulumRun`.

    Any outcome is drawn: a run that diverged or stopped is plotted up to its end, its
    outcome added to ``title`` (:func:`outcome_title`).
    """
    res = run.result
    x = np.asarray(res.x, dtype=float)
    est = None if res.estimates is None else _finite(res.estimates)
    if est is not None and not np.isfinite(est).any():
        est = None
    dc = getattr(run, "pulses", ())
    pendulum_figure(
        path,
        t=res.t,
        alpha=x[:, 0],
        beta=x[:, 1],
        u_cmd=np.asarray(res.u_cmd, dtype=float)[:, 0],
        u=np.asarray(res.u, dtype=float)[:, 0],
        alpha_ref=np.asarray(res.r, dtype=float)[:, 0],
        beta_ref=_branch(float(run.setup.x_eq[1]), x[:, 1]),
        u_max=float(run.setup.u_max),
        pulses=dc,
        alpha_hat=None if est is None else est[:, 0],
        beta_hat=None if est is None else est[:, 1],
        handover=getattr(run, "handover_time", None),
        title=outcome_title(title, res.outcome),
    )


def compare_figure(path: str | Path, runs: dict[str, Any], *, title: str = "") -> None:
    """Overlay of several runs on the same pushes: alpha, beta and commanded u (PNG).

    Runs of any outcome; one that did not complete is labelled with its status, and its
    outcome is added to the title.
    """
    notes = [
        f"{name} {run.result.outcome.status} at t = {run.result.outcome.t:g} s"
        for name, run in runs.items()
        if run.result.outcome.status != "completed"
    ]
    if notes:
        title = f"{title}\n{'; '.join(notes)}" if title else "; ".join(notes)
    fig, ax = _canvas(3, title)
    first = next(iter(runs.values()))
    res0 = first.result
    ax[0].plot(res0.t, _finite(res0.r)[:, 0], "k--", lw=1.0, label="reference")
    ax[1].axhline(float(first.setup.x_eq[1]), color="k", ls="--", lw=1.0, label="equilibrium")
    for name, run in runs.items():
        res = run.result
        x = _finite(res.x)
        status = res.outcome.status
        label = name if status == "completed" else f"{name} ({status})"
        ax[0].plot(res.t, x[:, 0], lw=1.2, label=label)
        ax[1].plot(res.t, x[:, 1], lw=1.2, label=label)
        ax[2].plot(res.t, _finite(res.u_cmd)[:, 0], lw=1.0, label=f"{label} cmd")
    u_max = float(first.setup.u_max)
    for sgn in (1.0, -1.0):
        ax[2].axhline(sgn * u_max, color="k", ls="--", lw=0.8, label="bound" if sgn > 0 else None)
    ax[0].set_ylabel("α [rad]")
    ax[1].set_ylabel("β [rad]")
    ax[2].set_ylabel("u commanded [N m]")
    ax[2].set_xlabel("t [s]")
    _shade(ax, getattr(first, "pulses", ()), None)
    for a in ax:
        a.legend(loc="upper right", fontsize="small")
    fig.savefig(str(path), dpi=100)
