"""Figure of a recorded force budget (:mod:`rbcsph.diagnostics.budget_recorder`): x and z of each term against time.

matplotlib's object API (``Figure``, Agg), no ``pyplot`` state.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from rbcsph.analysis._figures import save_figure

_STYLE = {
    "pressure_own": dict(color="tab:red"),
    "pressure_neighbours": dict(color="tab:blue"),
    "artificial_pressure": dict(color="tab:purple"),
    "artificial_viscosity": dict(color="tab:green"),
    "laminar_viscosity": dict(color="tab:olive"),
    "gravity": dict(color="tab:gray"),
    "collisions": dict(color="tab:orange"),
    "total": dict(color="black", linestyle="--"),
}


def budget_figure(record, path, title: str = "", selections=None, dpi: int = 100) -> Path:
    """One row per selection (default all of ``record``), columns x and z: each term's mean acceleration
    and the total [m/s^2]."""
    names = tuple(record.selections if selections is None else selections)
    n = len(names)
    fig = Figure(figsize=(9.0, 2.8 * n + 0.6))
    FigureCanvasAgg(fig)
    axes = fig.subplots(n, 2, squeeze=False, sharex=True)
    for s, name in enumerate(names):
        for c, (comp, label) in enumerate(((0, "x"), (2, "z"))):
            ax = axes[s, c]
            for row, style in _STYLE.items():
                ax.plot(record.t, record.term(name, row)[:, comp], label=row.replace("_", " "), lw=1.0, **style)
            ax.axhline(0.0, color="0.8", lw=0.5)
            ax.set_ylabel(f"{label}-acceleration (m/s$^2$)")
            ax.set_title(f"{name}: {label}", fontsize=9)
            ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t (s)")
    axes[-1, 1].set_xlabel("t (s)")
    axes[0, 1].legend(fontsize=7, loc="best")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path, dpi=dpi)
