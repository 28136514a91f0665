"""``rbcsph run``: run a built-in case by name, or any case file (TOML)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from rbcsph.cli._common import user_errors


def register(app: typer.Typer) -> None:
    @app.command("run")
    @user_errors
    def run(
        case: str = typer.Argument(..., help="built-in case name (see 'rbcsph cases') or a case file CASE.toml"),
        out: Optional[Path] = typer.Option(None, "--out", help="output directory (default: runs/CASE-NAME)"),
        t_end: Optional[float] = typer.Option(None, "--t-end", help="end time in s (overrides solver.t_end)"),
        spacing: Optional[float] = typer.Option(None, "--spacing", help="particle spacing in m for every fluid block"),
        kernel: Optional[str] = typer.Option(None, "--kernel", help="cubic | wendland-c2 | quintic"),
        formulation: Optional[str] = typer.Option(None, "--formulation", help="standard | modified"),
        set_: list[str] = typer.Option([], "--set", help="override any key, e.g. --set solver.dt=5e-5 (repeatable)"),
        resume: Optional[Path] = typer.Option(None, "--resume", help="continue the interrupted run in this directory"),
        threads: Optional[int] = typer.Option(None, "--threads", help="number of threads (default: all cores)"),
        no_figures: bool = typer.Option(False, "--no-figures", help="skip the figures at the end"),
        quiet: bool = typer.Option(False, "--quiet", help="no progress bar"),
    ) -> None:
        """Run a case and write ParaView files, HDF5 snapshots, timeseries.csv, summary.json and figures.

        Examples: 'rbcsph run dam-break', 'rbcsph run hydrostatic --kernel quintic',
        'rbcsph run my_case.toml --set solver.dt=5e-5', 'rbcsph run dam-break --resume runs/dam-break'.
        """
        from rbcsph.case_files import load_case
        from rbcsph.config import with_spacing
        from rbcsph.errors import InputError
        from rbcsph.runner import run_case

        overrides = list(set_)
        if t_end is not None:
            overrides.append(f"solver.t_end={t_end!r}")
        if kernel is not None:
            overrides.append(f"solver.kernel={kernel!r}".replace("'", '"'))
        if formulation is not None:
            overrides.append(f"solver.formulation={formulation!r}".replace("'", '"'))
        loaded = load_case(case, overrides)
        if spacing is not None:
            if not spacing > 0:
                raise InputError(f"--spacing = {spacing}: must be > 0")
            loaded = with_spacing(loaded, spacing)
        out_dir = resume if resume is not None else (out or Path("runs") / loaded.name)
        summary = run_case(loaded, out_dir, resume=resume is not None, progress=not quiet, threads=threads,
                           figures=False if no_figures else None)
        _report(summary, out_dir)


def _report(summary: dict, out_dir: Path) -> None:
    from rich.console import Console

    console = Console()
    run = summary["run"]
    pps = run["particle_steps_per_s"]
    console.print(f"[bold]{summary['case']}[/]: {summary['derived']['particles']} particles, "
                  f"{run['steps']} steps to t = {run['t_end_s']:.4g} s in {run['wall_time_s']:.1f} s "
                  f"({pps:,.0f} particle-steps/s, {run['threads']} threads)" if pps else "")
    checks = summary.get("checks", {})
    for key, value in checks.items():
        if isinstance(value, dict):
            flat = ", ".join(f"{k} = {_fmt(v)}" for k, v in value.items() if not isinstance(v, dict))
            console.print(f"  {key}: {flat}")
        else:
            console.print(f"  {key}: {_fmt(value)}")
    console.print(f"output in {out_dir}/ (open particles.pvd in ParaView; summary.json has everything)")


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)
