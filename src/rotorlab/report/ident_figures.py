"""Figures of an identification: measured vs simulated outputs, residual autocorrelation."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rotorlab.report.pyplot import agg_pyplot, save_figure

__all__ = ["comparison_figure", "residual_figure"]


def comparison_figure(
    path: str | Path, comparisons: Sequence[Any], *, title: str = "", units: Any = None
) -> list[str]:
    """One row per experiment, one column per output: measured and simulated, fit % in
    the legend (MATLAB ``compare``'s layout), from :class:`~rotorlab.ident.Comparison`."""
    plt = agg_pyplot()
    rows = max(len(comparisons), 1)
    cols = max(len(comparisons[0].outputs), 1) if comparisons else 1
    fig, axes = plt.subplots(rows, cols, figsize=(5.0 * cols, 1.9 * rows + 0.6), squeeze=False)
    for i, c in enumerate(comparisons):
        for j, name in enumerate(c.outputs):
            ax = axes[i][j]
            unit = (units or {}).get(name, "")
            ax.plot(c.t, c.y[:, j], color="0.55", lw=1.0, label="measured")
            ax.plot(c.t, c.y_hat[:, j], color="C0", lw=1.0, label=f"model: {c.fit[j]:.1f} %")
            ax.set_ylabel(f"{name}" + (f" [{unit}]" if unit else ""))
            ax.set_title(f"{c.name}: {name}", fontsize=9)
            ax.legend(fontsize=7, loc="upper right")
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    written: list[str] = []
    save_figure(fig, Path(path), written)
    return written


def residual_figure(
    path: str | Path, comparisons: Sequence[Any], *, max_lag: int = 50, title: str = ""
) -> list[str]:
    """Normalized autocorrelation of the residuals per output, pooled over experiments
    (mean of each experiment's), with the ±1.96/sqrt(K) band of white residuals."""
    from rotorlab.ident.validation import autocorrelation

    plt = agg_pyplot()
    outputs = comparisons[0].outputs if comparisons else ()
    fig, axes = plt.subplots(1, max(len(outputs), 1), figsize=(5.0 * max(len(outputs), 1), 3.0))
    axes = np.atleast_1d(axes)
    for j, name in enumerate(outputs):
        ax = axes[j]
        lags = np.arange(max_lag + 1)
        for c in comparisons:
            lag = min(max_lag, c.residual.shape[0] - 1)
            ax.plot(lags[: lag + 1], autocorrelation(c.residual[:, j], lag), lw=0.9, label=c.name)
        k = min(c.residual.shape[0] for c in comparisons)
        band = 1.96 / np.sqrt(k)
        ax.axhspan(-band, band, color="0.85", zorder=0)
        ax.set_xlabel("lag [samples]")
        ax.set_ylabel(f"autocorrelation of {name} residual")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=2)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    written: list[str] = []
    save_figure(fig, Path(path), written)
    return written
