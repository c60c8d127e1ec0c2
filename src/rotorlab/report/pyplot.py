"""The pyplot figure helpers shared by the scenario figure modules (Agg, never shown)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["agg_pyplot", "save_figure"]


def agg_pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend (no window; imported on first use)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: Path, written: list[str]) -> None:
    """Save ``fig`` as a PNG at ``path`` (creating its folder), close it, record the path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    agg_pyplot().close(fig)
    written.append(str(path))
