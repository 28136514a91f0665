"""``rbcsph bench``: the dam-break step loop at several sizes and thread counts."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from rbcsph.cli._common import user_errors


def register(app: typer.Typer) -> None:
    @app.command("bench")
    @user_errors
    def bench(
        sizes: list[int] = typer.Option([4000, 32000, 256000, 1000000], "--sizes",
                                        help="particle counts (repeatable)"),
        steps: int = typer.Option(20, "--steps", help="timed steps per size"),
        warmup: int = typer.Option(5, "--warmup", help="untimed steps first"),
        threads: list[int] = typer.Option([], "--threads", help="thread counts to compare (repeatable; default: all)"),
        json_out: Optional[Path] = typer.Option(None, "--json", help="write the results to this JSON file"),
        cold: bool = typer.Option(True, "--cold/--no-cold", help="also measure a start with an empty Numba cache"),
        wall_models: list[str] = typer.Option([], "--wall-model", help="collisions | boundary-integral "
                                              "(repeatable; both: also their cost ratio; default: the case's)"),
    ) -> None:
        """Time the dam-break step (the built-in case's settings) and report particle-steps per second.

        Example: 'rbcsph bench --sizes 32000 --steps 50 --wall-model collisions --wall-model boundary-integral'
        times the paper dam break with both wall models in one run and prints the ratio of their medians.
        """
        from rich.console import Console
        from rich.table import Table

        from rbcsph.solver.bench import cold_start, run_worker, wall_model_ratios
        from rbcsph.config.case_files import wall_recipe

        for model in wall_models:
            wall_recipe(model)  # refuse a wrong name before measuring anything

        console = Console()
        if not console.is_terminal and console.width < 215:
            console = Console(width=215)
        results = []
        thread_list = threads or [None]
        model_list = wall_models or [None]
        for n in sizes:
            for t in thread_list:
                for model in model_list:
                    console.print(f"measuring {n} particles, threads = {t or 'all'}, wall model = "
                                  f"{model or 'as the case'} ...")
                    try:
                        results.append(run_worker(n, steps, warmup, t, wall_model=model))
                    except RuntimeError as exc:  # keep what was measured; say what failed
                        console.print(f"[red]failed[/]: {str(exc).splitlines()[0]}")
        compile_s = cold_start(thread_list[0]) if cold else None
        table = Table(title="rbcsph bench: dam-break step loop")
        for col in ("particles", "wall model", "threads", "step (ms) median (min-max)", "particle-steps/s",
                    "neighbours", "loops", "wall integrals", "collisions", "other", "one build (ms)", "peak MB", "B/particle", "start-up (s)"):
            table.add_column(col, justify="right")
        for r in results:
            s = r["phase_share"]
            table.add_row(f"{r['particles']:,}", r["wall_model"], str(r["threads"]),
                          f"{r['step_median_s'] * 1e3:.2f} ({r['step_min_s'] * 1e3:.2f}-{r['step_max_s'] * 1e3:.2f})",
                          f"{r['particle_steps_per_s']:,.0f}", f"{s['neighbours']:.0%}", f"{s['rates']:.0%}",
                          f"{s['wall_integrals']:.0%}", f"{s['collisions']:.0%}", f"{s['other']:.0%}", f"{r['neighbour_build_median_s'] * 1e3:.1f}",
                          f"{r['peak_memory_MB']:.0f}",
                          f"{r['bytes_per_particle']:.0f}", f"{r['startup_to_first_step_s']:.1f}")
        console.print(table)
        ratios = wall_model_ratios(results)
        for q in ratios:
            each = ", ".join(f"{x:.3f}" for x in q["repeat_ratios"])
            console.print(f"{q['particles']:,} particles, {q['threads']} thread(s): boundary-integral / collisions "
                          f"= {q['ratio']:.3f} (medians of this run's step times; each repeat: {each})")
        if compile_s is not None:
            console.print(f"first-ever start (empty Numba cache, compilation included): {compile_s:.1f} s")
        if json_out:
            json_out.write_text(json.dumps({"results": results, "wall_model_ratios": ratios,
                                            "cold_start_s": compile_s}, indent=2))
