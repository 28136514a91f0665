"""Shared figure helpers of the analysis modules (matplotlib object API, no pyplot state)."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

DPI = 150


def save_figure(fig: Figure, path, dpi: int = DPI) -> Path:
    """Write ``fig`` as a PNG at ``path`` (parents created) and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path
