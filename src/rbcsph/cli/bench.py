"""``rbcsph bench``: the step loop at several sizes and thread counts, and ``--compare KEY=A,B``: the cost of
one value of any case key against another, in alternated runs (the measurement: :mod:`rbcsph.solver.bench`)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import typer

from rbcsph.cli._common import DeviceOption, device_overrides, fail, user_errors

DEFAULT_SIZES = [4000, 32000, 256000, 1000000]
COMPARE_SIZE = 32000  # the paper's dam break


def register(app: typer.Typer) -> None:
    """Add ``rbcsph bench`` to the main app."""
    app.command("bench")(user_errors(bench))


def bench(
    compare: list[str] = typer.Option(
        [], "--compare", metavar="KEY=A,B",
        help="time the case with KEY=A against KEY=B (any --set key; two or more values, split at the "
             "commas outside brackets and quotes), the runs alternated A, B, A, B ...; prints each one's "
             "median time per step and the ratio of medians B/A. Repeatable: the i-th values of all "
             "--compare options make the i-th variant"),
    repeat: Optional[int] = typer.Option(
        None, "--repeat", min=1, help="rounds of alternated runs (default 5 with --compare or --wall-model, "
                                      "else 1)"),
    case: str = typer.Option("dam-break", "--case", help="built-in case or case file to time"),
    set_: list[str] = typer.Option([], "--set", metavar="KEY=VALUE",
                                   help="override a key of the case for every run (repeatable)"),
    sizes: list[int] = typer.Option(
        [], "--sizes", help="particle counts of the dam break (repeatable; default 4000 32000 256000 "
                            "1000000, with --compare 32000); another --case runs at its own spacing"),
    spacing: Optional[float] = typer.Option(None, "--spacing",
                                            help="particle spacing in m for every fluid block, instead of --sizes"),
    steps: int = typer.Option(20, "--steps", min=1, help="timed steps per run"),
    warmup: int = typer.Option(5, "--warmup", min=1, help="untimed steps first"),
    threads: list[int] = typer.Option([], "--threads", help="thread counts to compare (repeatable; default: all)"),
    json_out: Optional[Path] = typer.Option(None, "--json", help="write the results to this JSON file"),
    cold: bool = typer.Option(True, "--cold/--no-cold",
                              help="also measure a start with an empty Numba cache (not with --compare)"),
    wall_models: list[str] = typer.Option(
        [], "--wall-model", help="collisions | boundary-integral: the case with that wall model's recipe "
                                 "(repeatable: two or more are compared as with --compare)"),
    device: DeviceOption = None,
) -> None:
    """Time the step loop: particle-steps per second, phases, memory, start-up.

    \b
    Examples:
      rbcsph bench --sizes 32000 --threads 1
        the built-in dam break, 32,000 particles, one thread
      rbcsph bench --compare solver.pair_cache=float32,float64
        the same with each pair cache, 5 runs of each alternated;
        prints each one's median step and the ratio B/A
      rbcsph bench --case towed-box --compare solver.skin=0.2,0.4
        another case, at its own spacing (or --spacing)
      rbcsph bench --device cuda --sizes 1000000 --sizes 4000000
        on an NVIDIA GPU (pip install 'rbcsph\\[cuda]'); B/particle is then
        the GPU memory the run allocated
      rbcsph bench --sizes 1000000 --compare solver.device=cpu,cuda
        the GPU against this machine's CPU, alternated

    Each run is a fresh process. The machine's load varies: compare
    only what one command measured side by side.
    """
    from rbcsph.solver.bench import cold_start

    set_ = list(set_) + device_overrides(device)
    variants, size_list, rounds = _plan(case, set_, compare, wall_models, sizes, spacing, repeat)
    runs = _Runs(case, tuple(set_), steps, warmup, spacing)
    console = _console()
    comparing = len(variants) > 1
    results, comparisons = [], []
    thread_list = threads or [None]
    for n in size_list:
        for t in thread_list:
            _measure(console, runs, n, t, rounds, variants, results, comparisons)
    if not results:
        fail("no run finished (the failures are above)", code=1)
    on_cpu = all(r.get("device", "cpu") == "cpu" for r in results)  # the cold start is the CPU's compilation
    compile_s = cold_start(thread_list[0]) if cold and not comparing and on_cpu else None
    _report(console, results, comparisons, compile_s, comparing, json_out)


@dataclass(frozen=True)
class _Runs:
    """What every run of one command takes: the case, its --set overrides, the timed and untimed steps and
    the spacing (None: the size's)."""

    case: str
    overrides: tuple[str, ...]
    steps: int
    warmup: int
    spacing: Optional[float]


def _plan(case: str, set_: list[str], compare: list[str], wall_models: list[str], sizes: list[int],
          spacing: Optional[float], repeat: Optional[int]):
    """The variants, the sizes and the rounds, the options refused before any run (a wrong key or value
    too). Returns (variants, sizes (None: the case's own spacing), rounds)."""
    from rbcsph.errors import InputError
    from rbcsph.solver.bench import BENCH_CASE, check_variants, parse_compare, wall_model_variants

    if compare and wall_models:
        raise InputError("give --compare or --wall-model, not both")
    variants = parse_compare(compare) if compare else wall_model_variants(wall_models)
    if spacing is not None and sizes:
        raise InputError("give --sizes (the dam break's particle count) or --spacing, not both")
    if sizes and case != BENCH_CASE:
        raise InputError(f"--sizes sizes the dam break's water column; for --case {case} give --spacing "
                         "or --set fluid[0].spacing=...")
    check_variants(case, set_, variants, spacing)  # a wrong key or value fails here, before any run
    comparing = len(variants) > 1
    size_list: list[Optional[int]]
    if spacing is not None or case != BENCH_CASE:
        size_list = [None]
    else:
        size_list = list(sizes) or ([COMPARE_SIZE] if comparing else DEFAULT_SIZES)
    rounds = repeat if repeat is not None else (5 if comparing else 1)
    return variants, size_list, rounds


def _console():
    """A rich console, 215 columns wide at least when the output is not a terminal (the runs' table)."""
    from rich.console import Console

    console = Console()
    if not console.is_terminal and console.width < 215:
        console = Console(width=215)
    return console


def _measure(console, runs: _Runs, n: Optional[int], t: Optional[int], rounds: int, variants, results: list,
             comparisons: list) -> None:
    """The rounds at ``n`` particles and ``t`` threads, each variant in turn in each round: every run that
    finished appended to ``results``, and with two variants or more their comparison over the rounds in which
    every variant ran to ``comparisons``."""
    from rbcsph.solver.bench import comparison

    comparing = len(variants) > 1
    plan = variants or [None]
    complete = []  # the rounds in which every variant ran
    for k in range(rounds):
        done = []
        for v, variant in enumerate(plan):
            r = _run_one(console, runs, n, t, k, rounds, v, variant)
            if r is not None:
                results.append(r)
                done.append(r)
        if len(done) == len(plan):
            complete.append(done)
    if comparing and complete:
        comparisons.append(comparison([list(col) for col in zip(*complete)], variants))
    if comparing and len(complete) < rounds:
        console.print(f"[red]{rounds - len(complete)} of {rounds} rounds incomplete[/]: compared over "
                      f"the {len(complete)} in which every variant ran")


def _run_one(console, runs: _Runs, n: Optional[int], t: Optional[int], k: int, rounds: int, v: int, variant):
    """One run in a fresh process, announced; its result with its variant, or None (it failed: why is
    printed, the last line of its error)."""
    from rbcsph.solver.bench import run_worker

    what = f"{n:,} particles" if n is not None else runs.case
    label = f", {_letter(v)} {variant.label}" if variant is not None else ""
    console.print(f"measuring {what}, threads = {t or 'all'}{label}"
                  f"{f', round {k + 1} of {rounds}' if rounds > 1 else ''} ...")
    try:
        r = run_worker(n, runs.steps, runs.warmup, t, case=runs.case,
                       overrides=(*runs.overrides, *(variant.overrides if variant else ())), spacing=runs.spacing)
    except RuntimeError as exc:  # keep what was measured; say what failed, and why
        lines = str(exc).strip().splitlines()
        console.print(f"[red]failed[/]: {lines[0]} {lines[-1] if len(lines) > 1 else ''}")
        return None
    r["variant"] = variant.label if variant is not None else None
    r["variant_index"] = v
    return r


def _report(console, results: list, comparisons: list, compile_s: Optional[float], comparing: bool,
            json_out: Optional[Path]) -> None:
    """The runs' table, the comparisons, the cold start, and the JSON file if asked for."""
    from rich.table import Table

    _print_runs(console, Table, results, comparing)
    for c in comparisons:
        _print_comparison(console, c)
    if compile_s is not None:
        console.print(f"first-ever start (empty Numba cache, compilation included): {compile_s:.1f} s")
    if json_out:
        json_out.write_text(json.dumps({"results": results, "comparisons": comparisons,
                                        "cold_start_s": compile_s}, indent=2))


def _letter(k: int) -> str:
    return chr(ord("A") + k) if k < 26 else f"#{k + 1}"


def _print_runs(console, Table, results: list[dict], comparing: bool) -> None:
    table = Table(title=f"rbcsph bench: {results[0]['case'] if results else ''} step loop")
    cols = (["variant"] if comparing else []) + [
        "particles", "device", "wall model", "threads", "step (ms) median (min-max)", "CPU (ms)",
        "particle-steps/s", "neighbours", "loops", "wall integrals", "collisions", "other", "one build (ms)",
        "peak MB", "B/particle", "start-up (s)"]
    for col in cols:
        table.add_column(col, justify="right")
    for r in results:
        s = r["phase_share"] or {}  # none on the GPU: its stages are not the CPU's timers
        row = [_letter(r["variant_index"])] if comparing else []
        row += [f"{r['particles']:,}", r.get("device", "cpu"), r["wall_model"], str(r["threads"]),
                f"{r['step_median_s'] * 1e3:.2f} ({r['step_min_s'] * 1e3:.2f}-{r['step_max_s'] * 1e3:.2f})",
                f"{r['step_cpu_median_s'] * 1e3:.2f}", f"{r['particle_steps_per_s']:,.0f}",
                *(_share(s, k) for k in ("neighbours", "rates", "wall_integrals", "collisions", "other")),
                _number(r["neighbour_build_median_s"], 1e3, ".1f"), f"{r['peak_memory_MB']:.0f}",
                _number(r["bytes_per_particle"], 1.0, ".0f"), f"{r['startup_to_first_step_s']:.1f}"]
        table.add_row(*row)
    console.print(table)
    if any(r.get("memory") == "device" for r in results):
        console.print("device cuda: B/particle is the GPU memory the run allocated per particle (peak MB: the "
                      "host's); the phases and the list build are the CPU step's, not measured on the GPU")
    for r in results:  # the cost to solution: the steps a simulated second takes at the timed steps' dt
        if r.get("cost_per_simulated_s") is not None:
            label = f"{_letter(r['variant_index'])} " if comparing else ""
            console.print(f"{label}{r['particles']:,} particles, {r['threads']} thread(s): "
                          f"{r['steps_per_simulated_s']:,.0f} steps per simulated second ({r['time_step']} step), "
                          f"{r['cost_per_simulated_s']:.3g} s per simulated second")


def _share(shares: dict, key: str) -> str:
    return f"{shares[key]:.0%}" if key in shares else "-"


def _number(value, scale: float, spec: str) -> str:
    return "-" if value is None else format(value * scale, spec)


def _print_comparison(console, c: dict) -> None:
    console.print(f"{c['case']}, {c['particles']:,} particles, {c['threads']} thread(s), {c['rounds']} run(s) of "
                  "each, alternated; median over the runs of each run's median step:")
    for k, v in enumerate(c["variants"]):
        each = ", ".join(f"{m * 1e3:.2f}" for m in v["runs_step_median_s"])
        console.print(f"  {_letter(k)} {v['label']}: {v['step_median_s'] * 1e3:.2f} ms per step "
                      f"(runs {each}; CPU {v['step_cpu_median_s'] * 1e3:.2f} ms)")
    for k, q in enumerate(c["ratios"], start=1):
        each = ", ".join(f"{x:.3f}" for x in q["round_ratios"])
        solution = q.get("solution_ratio")
        to_solution = "" if solution is None else f"; per simulated second {solution:.3f}"
        console.print(f"  {_letter(k)} / A = {q['ratio']:.3f} (each round: {each}; CPU {q['cpu_ratio']:.3f}"
                      f"{to_solution})")
