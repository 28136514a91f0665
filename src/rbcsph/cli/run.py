"""``rbcsph run``: run a built-in case by name, or any case file (TOML)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from rbcsph.cli._common import DeviceOption, device_overrides, user_errors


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
        device: DeviceOption = None,
        no_figures: bool = typer.Option(False, "--no-figures", help="skip the figures at the end"),
        quiet: bool = typer.Option(False, "--quiet", help="no progress bar"),
    ) -> None:
        """Run a case and write ParaView files, HDF5 snapshots, timeseries.csv, summary.json and figures.

        Examples: 'rbcsph run dam-break', 'rbcsph run hydrostatic --kernel quintic',
        'rbcsph run my_case.toml --set solver.dt=5e-5', 'rbcsph run dam-break --resume runs/dam-break',
        'rbcsph run dam-break --device cuda' (on an NVIDIA GPU).
        """
        from rbcsph.config.case_files import load_case, respace
        from rbcsph.errors import InputError
        from rbcsph.solver.runner import run_case

        overrides = list(set_) + device_overrides(device)
        if t_end is not None:
            overrides.append(f"solver.t_end={t_end!r}")
        if kernel is not None:
            overrides.append(f"solver.kernel={kernel!r}".replace("'", '"'))
        if formulation is not None:
            overrides.append(f"solver.formulation={formulation!r}".replace("'", '"'))
        loaded = load_case(case, overrides)
        if spacing is not None:
            loaded = respace(loaded, spacing)
        if resume is not None and out is not None and Path(out) != Path(resume):
            raise InputError("--out and --resume name different directories: a resumed run continues in "
                             "its own directory (give only --resume DIR)")
        out_dir = resume if resume is not None else (out or Path("runs") / loaded.name)
        summary = run_case(loaded, out_dir, resume=resume is not None, progress=not quiet, threads=threads,
                           figures=False if no_figures else None)
        _report(summary, out_dir)


def _report(summary: dict, out_dir: Path) -> None:
    from rich.console import Console

    console = Console()
    run = summary["run"]
    pps = run["particle_steps_per_s"]
    speed = f" ({pps:,.0f} particle-steps/s, {run['threads']} threads)" if pps else ""
    console.print(f"[bold]{summary['case']}[/]: {summary['derived']['particles']} particles, "
                  f"{run['steps']} steps to t = {run['t_end_s']:.4g} s in {run['wall_time_s']:.1f} s{speed}")
    if summary.get("figures_error"):
        console.print(f"  [yellow]figures failed[/]: {summary['figures_error']}")
    checks = summary.get("checks", {})
    for key, value in checks.items():
        _print_check(console, key, value, "  ")
    console.print(f"output in {out_dir}/ (open particles.pvd in ParaView; summary.json has everything)")


def _print_check(console, key: str, value, indent: str) -> None:
    """One line per check; a dict of checks as an indented group (one level of nesting per level)."""
    if not isinstance(value, dict):
        console.print(f"{indent}{key}: {_fmt(value)}")
        return
    flat = ", ".join(f"{k} = {_fmt(v)}" for k, v in value.items() if not isinstance(v, dict))
    console.print(f"{indent}{key}: {flat}")
    for k, v in value.items():
        if isinstance(v, dict):
            _print_check(console, k, v, indent + "  ")


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)
