"""``rbcsph budget CASE``: run a case and record the force budget of a set of particles."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from rbcsph.cli._common import user_errors


def register(app: typer.Typer) -> None:
    @app.command("budget")
    @user_errors
    def budget(
        case: str = typer.Argument(..., help="built-in case name (see 'rbcsph cases') or a case file CASE.toml"),
        out: Path = typer.Option(..., "--out", help="output directory (budget.csv, selection.csv, budget.png)"),
        spacing: Optional[float] = typer.Option(None, "--spacing", help="particle spacing in m for every fluid block"),
        t_end: Optional[float] = typer.Option(None, "--t-end", help="end time in s (default: solver.t_end)"),
        every: float = typer.Option(0.005, "--every", help="averaging window in s (the budget is evaluated at every step)"),
        select: list[str] = typer.Option(
            [], "--select", help="back-wall-layer (centres within one spacing of the wall x = tank origin at "
                                 "t = 0) | back-wall-layer-K (the K-th layer) | all; repeatable"),
        select_box: Optional[tuple[float, float, float, float, float, float]] = typer.Option(
            None, "--select-box", help="XMIN YMIN ZMIN XMAX YMAX ZMAX [m]: the particles in this box at t = 0"),
        set_: list[str] = typer.Option([], "--set", help="override any key, e.g. --set solver.dt=5e-5 (repeatable)"),
        threads: Optional[int] = typer.Option(None, "--threads", help="number of threads (default: all cores)"),
        quiet: bool = typer.Option(False, "--quiet", help="no progress bar"),
    ) -> None:
        """Run a case and write the mean acceleration of the selected particles split by term (pressure:
        own and neighbours' part; artificial pressure; artificial and laminar viscosity; gravity; the
        collisions), their mean position and velocity, and a figure.

        Example: 'rbcsph budget dam-break --t-end 0.25 --select back-wall-layer --out runs/budget'.
        """
        from rbcsph.api import load_case
        from rbcsph.diagnostics.budget_recorder import Box, record_budget
        from rbcsph.gpu.support import refuse_device

        selections: dict = {name: name for name in select}
        if select_box is not None:
            selections["box"] = Box(lo=tuple(select_box[:3]), hi=tuple(select_box[3:]))
        loaded = load_case(case, set_, spacing=spacing)
        refuse_device(loaded, "rbcsph budget (the force sweep term by term)")
        record = record_budget(loaded, out, selections or None, every=every, t_end=t_end, threads=threads,
                               progress=not quiet)
        _report(record, out)


def _report(record, out: Path) -> None:
    from rich.console import Console

    console = Console()
    console.print(f"force budget: {len(record.t)} samples to t = {record.t[-1]:.4g} s, "
                  f"selections {', '.join(record.selections)}")
    for s, name in enumerate(record.selections):
        n = int(record.motion[-1, s, 0])
        console.print(f"  {name} ({n} particles), mean over the samples (m/s^2):")
        for r, row in enumerate(record.rows):
            x, y, z = record.mean[:, s, r].mean(axis=0)
            console.print(f"    {row:22s} x {x:9.3f}  y {y:9.3f}  z {z:9.3f}")
    console.print(f"output in {out}/ (budget.csv, selection.csv, budget.png)")
