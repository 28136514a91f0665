"""``rbcsph validate ...``: the paper's validations.

- ``rbcsph validate collisions [--out DIR]``: Tables I-IX and Figures 1-9 (section 2), the collision
  engine against the printed results; exit status 0 if every value and collision count matches.
- ``rbcsph validate hydrostatic [--spacing DX] [--t-end T] [--set KEY=VALUE]``: still water in the standard form,
  the pressure against rho0 g (H - z), the largest speed and the floor probe
  (:mod:`rbcsph.validation.hydrostatic`).
- ``rbcsph validate galilean [--set KEY=VALUE] [--out DIR]``: moving walls, still water in a tank at constant velocity against
  the tank at rest.
- ``rbcsph validate uniform-acceleration [--spacing DX] [--set KEY=VALUE] [--out DIR]``: moving walls, a tank accelerated
  horizontally at 0.2 g; the tilt of the free surface against tan(theta) = a/g.
- ``rbcsph validate dam-break [--cases ...] [--spacings ...] [--out DIR]``: resolution study of the dam
  break against Martin & Moyce (1952), for one or more option sets.
- ``rbcsph validate sloshing-decay``, ``rbcsph validate sloshing-forced``: sloshing in a rectangular tank, the
  first mode's period against linear theory, and surge near resonance (:mod:`rbcsph.validation.sloshing`).
- ``rbcsph validate dam-break-obstacle [--spacing DX] [--t-end T] [--set KEY=VALUE]``: the dam break against a
  box on the floor, the box probe's lowest reading and noise (:mod:`rbcsph.validation.dam_break_obstacle`).
- ``rbcsph validate spheric-test2 [--spacing DX] [--from-run DIR] [--out DIR] [--strict]``: SPHERIC test 2,
  the MARIN dam break against a box, against the experiment (:mod:`rbcsph.validation.spheric_test2`).
- ``rbcsph validate piston-wavemaker``, ``flap-wavemaker``, ``towed-box``: moving walls
  (:mod:`rbcsph.validation.wavemaker`, :mod:`rbcsph.validation.towed_box`).
- ``rbcsph validate wall-impact [--spacing DX] [--set KEY=VALUE] [--out DIR]``: a block of water thrown at a wall,
  the wall pressure against the water hammer rho0 c0 U, its release and the energy budget; in 3-D the
  stagnation pressure (:mod:`rbcsph.validation.wall_impact`).

The validations of walls at rest (``dam-break``, ``dam-break-obstacle``, ``hydrostatic``, ``spheric-test2``) take
``--device cpu|cuda``: where the step runs (``solver.device``; the GPU's runs have no energy budget). Every
command takes ``--json PATH``: the stored result, the numbers against their targets with the commit,
recipe, machine, date and command line (:mod:`rbcsph.validation.results`); docs/results/ keeps them and
``rbcsph report`` builds the README's and docs/validation.md's tables from them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from rbcsph.cli._common import DeviceOption, device_overrides, user_errors

validate_app = typer.Typer(
    name="validate",
    help="Reproduce the paper's validations (collision tables I-IX, ...).",
    no_args_is_help=True,
)


def _vec(v, decimals: int = 2) -> str:
    width = decimals + 3
    return " ".join(f"{x:{width}.{decimals}f}" for x in v)


#: The ``--json PATH`` option of every validate command.
JsonOption = Annotated[Path | None, typer.Option(
    "--json", help="Also write the stored result (the numbers against their targets, with the commit, recipe, "
    "machine, date and command line) to this file, e.g. docs/results/NAME.json.")]


def _store(path: Path | None, name: str, rows: list[dict], passed: bool, case=None, threads: int | None = None,
           title: str = "", numbers: dict | None = None) -> None:
    """Write the stored result of ``name`` to ``path`` (:func:`rbcsph.validation.results.store`), if given."""
    if path is None:
        return
    from rbcsph.validation.results import store

    store(path, name, rows, passed=passed, case=case, threads=threads, title=title, numbers=numbers)
    _console().print(f"stored result: {path}", markup=False, highlight=False)


def _console():
    from rich.console import Console

    console = Console()
    if not console.is_terminal and console.width < 160:
        console = Console(width=160)
    return console


@validate_app.command("collisions")
@user_errors
def collisions(
    out: Annotated[Path, typer.Option("--out", help="Directory for the figures fig01..fig09.")] = Path(
        "runs/validation/collisions"),
    json_out: JsonOption = None,
) -> None:
    """Tables I-IX and Figures 1-9: one particle (r = 0.01 m) in a 0.5 m box, dt = 0.25 s, 5 steps."""
    from rich.markup import escape
    from rich.table import Table

    from rbcsph.validation.collisions import MATCH_TOL, QUANTITIES, run_all, stored_checks, write_figures

    results = run_all()
    console = _console()
    for res in results:
        table = Table(title=(f"Table {res.table}: C0 = ({_vec(res.c0)}), V0 = ({_vec(res.v0)}), "
                             f"CR = {res.cr:.2f}, CF = {res.cf:.2f}"), title_justify="left")
        for name in ("t [s]", "", "V0", "C0", "C1", "Cf", "Vf", "coll.", "max |diff|", ""):
            table.add_column(escape(name), justify="right", no_wrap=True)
        for s in res.steps:
            mark = "[green]ok[/]" if s.ok else "[bold red]DIFFERS[/]"
            table.add_row(f"{s.t:.2f}", "rbcsph", *(_vec(s.computed[q], 3) for q in QUANTITIES),
                          str(s.collisions), f"{s.max_diff:.4f}", mark)
            table.add_row("", "[dim]paper[/]", *(f"[dim]{_vec(s.printed[q])}[/]" for q in QUANTITIES),
                          f"[dim]{s.printed_collisions}[/]", "", "", end_section=True)
        console.print(table)
    figures = write_figures(results, out)
    n_ok = sum(r.ok for r in results)
    worst = max(r.max_diff for r in results)
    console.print(f"largest difference over all tables: {worst:.4f} (match if <= {MATCH_TOL:.3f}); "
                  f"collision counts: {sum(s.collisions_match for r in results for s in r.steps)}"
                  f"/{sum(len(r.steps) for r in results)} steps as in the paper")
    console.print(f"figures: {len(figures)} PNG files in {out}")
    _store(json_out, "collisions", stored_checks(results), n_ok == len(results), threads=1,
           title="the collision engine against the paper's Tables I-IX")
    if n_ok == len(results):
        console.print(f"[green]all {len(results)} tables reproduced[/]")
        return
    bad = ", ".join(r.table for r in results if not r.ok)
    console.print(f"[bold red]{len(results) - n_ok} of {len(results)} tables differ: {bad}[/]")
    raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    """Add the ``validate`` command group to the main app."""
    app.add_typer(validate_app, name="validate")


@validate_app.command("dam-break")
@user_errors
def dam_break(
    cases: Annotated[list[str], typer.Option("--cases", help="Option sets (built-in case names), repeatable.")] = [
        "dam-break", "dam-break-paper", "dam-break-modern"],
    spacings: Annotated[list[float], typer.Option("--spacings", help="Particle spacings in m, repeatable.")] = [
        0.0114, 0.0076, 0.0057],
    out: Annotated[Path, typer.Option("--out", help="Output directory.")] = Path("runs/validation/dam-break"),
    t_end: Annotated[float | None, typer.Option("--t-end", help="End time in s (default: the case's).")] = None,
    reuse: Annotated[bool, typer.Option("--reuse/--no-reuse", help="Keep finished runs with the same inputs.")] = True,
    device: DeviceOption = None,
    json_out: JsonOption = None,
) -> None:
    """Resolution study of the dam break against Martin & Moyce (1952): runs, table, figures."""
    from rbcsph.config.case_files import load_case
    from rbcsph.validation.dam_break_study import resolution_study, stored_checks

    overrides = device_overrides(device)
    results = resolution_study(list(cases), list(spacings), out, t_end=t_end, reuse=reuse, overrides=overrides)
    _console().print((out / "study.md").read_text())
    _console().print(f"figures and study.json in {out}/")
    rows = stored_checks(results)
    _store(json_out, "dam-break", rows, all(r["met"] is not False for r in rows), case=load_case(cases[0], overrides),
           title="the dam break against Martin & Moyce (1952)",
           numbers={"runs": [{k: r[k] for k in ("case", "spacing", "particles", "wall_time_s")} for r in results]})
    if not all(r["finished"] for r in results):
        raise typer.Exit(1)


@validate_app.command("dam-break-obstacle")
@user_errors
def dam_break_obstacle(
    out: Annotated[Path, typer.Option("--out", help="Output directory (figure, dam_break_obstacle.json, .md; the "
                                      "run in OUT/run-<mm>mm).")] = Path("runs/validation/dam-break-obstacle"),
    spacing: Annotated[float | None, typer.Option("--spacing", help="Particle spacing in m (default: the case's, "
                                                  "11.4 mm).")] = None,
    t_end: Annotated[float | None, typer.Option("--t-end", help="End time in s (default: the case's, 0.6 s).")] = None,
    set_: Annotated[list[str], typer.Option("--set", help="Override a key of the case (repeatable).")] = [],
    reuse: Annotated[bool, typer.Option("--reuse/--no-reuse", help="Keep a finished run of the same case.")] = True,
    threads: Annotated[int | None, typer.Option("--threads", help="Number of threads (default: 1).")] = 1,
    device: DeviceOption = None,
    json_out: JsonOption = None,
) -> None:
    """The dam break against a box on the floor (case dam-break-obstacle, probes every 0.5 ms): the box probe
    p_front's lowest reading once wet (>= -0.1 rho0 g a) and noise about its 5-ms average (<= 0.2 rho0 g a),
    none lost, the energy drift (<= 1 %); exit status 1 if a target is missed."""
    from rbcsph.validation.dam_break_obstacle import markdown, obstacle_case, stored_checks, targets_met, validate

    set_ = list(set_) + device_overrides(device)
    result = validate(out, spacing=spacing, t_end=t_end, overrides=set_, reuse=reuse, threads=threads)
    rows = stored_checks(result)
    _console().print(markdown(result, rows), markup=False, highlight=False)
    _console().print(f"figure and dam_break_obstacle.json in {out}/", markup=False, highlight=False)
    passed = targets_met(rows)
    m = result["probe"]
    _store(json_out, "dam-break-obstacle", rows, passed, case=obstacle_case(spacing, t_end, list(set_)),
           threads=result["threads"], title="the dam break against a box: the box probe's lowest reading and noise",
           numbers={"particles": result["particles"], "spacing_m": result["spacing_m"], "t_end_s": result["t_end_s"],
                    "wall_time_s": result["wall_time_s"], "scale_Pa": m["scale_Pa"],
                    "probe_every_s": m["sampled_every_s"], "lowest_Pa": m["lowest_Pa"],
                    "noise_rms_Pa": m["noise_rms_Pa"], "highest_average_Pa": m["highest_average_Pa"]})
    if not passed:
        raise typer.Exit(1)


@validate_app.command("galilean")
@user_errors
def galilean(
    out: Annotated[Path, typer.Option("--out", help="Output directory.")] = Path("runs/validation/galilean"),
    t_end: Annotated[float | None, typer.Option("--t-end", help="End time in s (default: the case's, 1 s).")] = None,
    spacing: Annotated[float | None, typer.Option("--spacing", help="Particle spacing in m (default: the case's).")] = None,
    formulation: Annotated[str | None, typer.Option("--formulation", help="'modified' (the case's) or 'standard'.")] = None,
    set_: Annotated[list[str], typer.Option("--set", help="KEY=VALUE override of the case, repeatable (e.g. --set "
                                            "solver.wall_moment=exact).")] = [],
    json_out: JsonOption = None,
) -> None:
    """Moving walls, the Galilean check: still water in a tank moving at constant velocity (case galilean-tank)
    against the same tank at rest; exit status 1 if the largest speed relative to the tank reaches 0.01 m/s."""
    from rbcsph.config.case_files import load_case
    from rbcsph.config.models import with_spacing
    from rbcsph.validation.galilean import run_check, stored_checks, write_outputs

    case = load_case("galilean-tank", ([f"solver.formulation={formulation}"] if formulation else []) + list(set_))
    if spacing is not None:
        case = with_spacing(case, spacing)
    result = run_check(case, t_end=t_end)
    write_outputs(result, out)
    _console().print((out / "galilean.md").read_text(), markup=False)
    _console().print(f"figure and galilean.json in {out}/", markup=False)
    _store(json_out, "galilean", stored_checks(result), result["speed_target_met"], case=case,
           title="still water in a tank moving at constant velocity against the tank at rest",
           numbers={"particles": result["particles"], "t_end_s": result["t_end_s"],
                    "step_cost_ratio": result["step_cost_ratio"]})
    if not result["speed_target_met"]:
        raise typer.Exit(1)


@validate_app.command("uniform-acceleration")
@user_errors
def uniform_acceleration(
    out: Annotated[Path, typer.Option("--out", help="Output directory.")] = Path("runs/validation/uniform-acceleration"),
    spacing: Annotated[float | None, typer.Option("--spacing", help="Particle spacing in m (default: the case's, "
                                                  "0.02); the time step is scaled with it.")] = None,
    set_: Annotated[list[str], typer.Option("--set", help="override a key of the case, e.g. --set "
                                            "solver.shifting.enabled=false (repeatable)")] = [],
    json_out: JsonOption = None,
) -> None:
    """Moving walls: a closed tank accelerated horizontally at 0.2 g (case uniform-acceleration); the free
    surface's tilt, a plane fit in the tank's frame averaged over whole sloshing periods, against
    tan(theta) = a/g; exit status 1 if the angle is off by more than 2 %."""
    from rbcsph.config.case_files import load_case
    from rbcsph.config.models import with_spacing
    from rbcsph.validation.uniform_acceleration import run_check, stored_checks, write_outputs

    case = load_case("uniform-acceleration", list(set_))
    if spacing is not None:
        dt = case.solver.dt * spacing / case.spacing
        case = with_spacing(load_case("uniform-acceleration", [f"solver.dt={dt!r}", *set_]), spacing)
    result = run_check(case)
    write_outputs(result, out)
    _console().print((out / "uniform_acceleration.md").read_text(), markup=False)
    _console().print(f"figure and uniform_acceleration.json in {out}/", markup=False)
    _store(json_out, "uniform-acceleration", stored_checks(result), result["target_met"], case=case,
           title="the free surface of a tank accelerated at 0.2 g against tan(theta) = a/g",
           numbers={"particles": result["particles"], "spacing_m": result["spacing_m"]})
    if not result["target_met"]:
        raise typer.Exit(1)


@validate_app.command("spheric-test2")
@user_errors
def spheric_test2(
    spacing: Annotated[float, typer.Option("--spacing", help="Particle spacing in m (0.025 default; 0.02, "
                                           "0.015 for the convergence).")] = 0.025,
    out: Annotated[Path, typer.Option("--out", help="Output directory (figures, spheric_test2.json; the run "
                                      "in OUT/run-<mm>mm).")] = Path("runs/validation/spheric-test2"),
    from_run: Annotated[Path | None, typer.Option("--from-run", help="Compare an existing run folder of the "
                                                  "case (its probes.csv; also a run still going) instead of "
                                                  "running it.")] = None,
    t_end: Annotated[float | None, typer.Option("--t-end", help="End time in s (default: the case's, 2 s).")] = None,
    overrides: Annotated[list[str], typer.Option("--set", help="KEY=VALUE override of the case, repeatable "
                                                 "(e.g. --set solver.wall_gradient=exact).")] = [],
    threads: Annotated[int | None, typer.Option("--threads", help="Number of threads (default: all cores).")] = None,
    strict: Annotated[bool, typer.Option("--strict", help="Exit 1 when a target is missed (default: only a "
                                         "failed run exits non-zero).")] = False,
    device: DeviceOption = None,
    json_out: JsonOption = None,
) -> None:
    """SPHERIC test 2 (MARIN dam break against a box): run, figures of H and P1-P4 against the experiment,
    errors against the targets."""
    from rbcsph.config.case_files import load_case
    from rbcsph.validation.spheric_test2 import report_lines, stored_checks, validate

    overrides = list(overrides) + device_overrides(device)

    result = validate(out, spacing=spacing, from_run=from_run, t_end=t_end, threads=threads, overrides=overrides)
    console = _console()
    for line in report_lines(result):
        console.print(line, highlight=False, markup=False)
    console.print(f"figures and spheric_test2.json in {out}/", highlight=False, markup=False)
    if not result["run_error"]:
        rows = stored_checks(result)
        _store(json_out, "spheric-test2", rows, all(r["met"] for r in rows),
               case=load_case("spheric-test2", list(overrides)), threads=threads,
               title=f"SPHERIC test 2 at {1e3 * spacing:g} mm against the MARIN experiment")
    if result["run_error"]:
        console.print(f"the run failed: {result['run_error']}", highlight=False, markup=False)
        raise typer.Exit(1)
    if strict and not all(c["pass"] for c in result["checks"].values()):
        raise typer.Exit(1)


def _store_wavemaker(path: Path | None, name: str, result: dict, overrides: list[str], threads: int | None) -> None:
    from rbcsph.config.case_files import load_case
    from rbcsph.validation.wavemaker import stored_checks, targets_met

    _store(path, name, stored_checks(result), targets_met(result), case=load_case(name, list(overrides)),
           threads=threads, title=f"the {name.split('-')[0]} wave maker against the linear transfer function",
           numbers={"particles": result["particles"], "spacing_m": result["spacing_m"]})


@validate_app.command("piston-wavemaker")
@user_errors
def piston_wavemaker(
    spacing: Annotated[float | None, typer.Option("--spacing", help="Particle spacing in m (default: the case's, "
                                                  "10 mm); dt scales with it, the flume keeps its layers across.")] = None,
    out: Annotated[Path, typer.Option("--out", help="Output directory (figure, wavemaker.json; the run in "
                                      "OUT/run-<mm>mm).")] = Path("runs/validation/piston-wavemaker"),
    from_run: Annotated[Path | None, typer.Option("--from-run", help="Measure an existing run folder of the "
                                                  "case instead of running it.")] = None,
    overrides: Annotated[list[str], typer.Option("--set", help="KEY=VALUE override of the case, repeatable.")] = [],
    threads: Annotated[int | None, typer.Option("--threads", help="Number of threads (default: all cores).")] = None,
    json_out: JsonOption = None,
) -> None:
    """Moving walls: a piston wave maker (case piston-wavemaker); the wave height and period at the gauge against
    the linear transfer function H/S = 2 (cosh 2kd - 1) / (sinh 2kd + 2kd); exit 1 if a target is missed."""
    from rbcsph.validation.wavemaker import markdown, targets_met, validate

    result = validate(out, spacing=spacing, from_run=from_run, overrides=overrides, threads=threads)
    _console().print(markdown(result), markup=False, highlight=False)
    _console().print(f"figure and wavemaker.json in {out}/", markup=False, highlight=False)
    _store_wavemaker(json_out, "piston-wavemaker", result, overrides, threads)
    if not targets_met(result):
        raise typer.Exit(1)


@validate_app.command("flap-wavemaker")
@user_errors
def flap_wavemaker(
    spacing: Annotated[float | None, typer.Option("--spacing", help="Particle spacing in m (default: the case's, "
                                                  "10 mm); dt scales with it, the flume keeps its layers across.")] = None,
    out: Annotated[Path, typer.Option("--out", help="Output directory (figure, wavemaker.json; the run in "
                                      "OUT/run-<mm>mm).")] = Path("runs/validation/flap-wavemaker"),
    from_run: Annotated[Path | None, typer.Option("--from-run", help="Measure an existing run folder of the "
                                                  "case instead of running it.")] = None,
    overrides: Annotated[list[str], typer.Option("--set", help="KEY=VALUE override of the case, repeatable.")] = [],
    threads: Annotated[int | None, typer.Option("--threads", help="Number of threads (default: all cores).")] = None,
    json_out: JsonOption = None,
) -> None:
    """Moving walls: a flap wave maker hinged at the floor (case flap-wavemaker); the wave height and period at
    the gauge against the linear transfer function H/S = 4 (sinh kd / kd)(kd sinh kd - cosh kd + 1) /
    (sinh 2kd + 2kd), S the stroke at the still water level; exit 1 if a target is missed."""
    from rbcsph.validation.wavemaker import markdown, targets_met, validate

    result = validate(out, spacing=spacing, from_run=from_run, overrides=overrides, threads=threads,
                      case_name="flap-wavemaker")
    _console().print(markdown(result), markup=False, highlight=False)
    _console().print(f"figure and wavemaker.json in {out}/", markup=False, highlight=False)
    _store_wavemaker(json_out, "flap-wavemaker", result, overrides, threads)
    if not targets_met(result):
        raise typer.Exit(1)


@validate_app.command("towed-box")
@user_errors
def towed_box(
    spacings: Annotated[list[float], typer.Option("--spacings", help="Particle spacings in m, repeatable "
                                                  "(dt scales with each).")] = [0.03, 0.02],
    out: Annotated[Path, typer.Option("--out", help="Output directory (figure, towed_box.json; the runs in "
                                      "OUT/run-<mm>mm).")] = Path("runs/validation/towed-box"),
    overrides: Annotated[list[str], typer.Option("--set", help="KEY=VALUE override of the case, repeatable.")] = [],
    threads: Annotated[int | None, typer.Option("--threads", help="Number of threads (default: all cores).")] = None,
    reuse: Annotated[bool, typer.Option("--reuse/--no-reuse", help="Keep finished runs in OUT.")] = False,
    json_out: JsonOption = None,
) -> None:
    """Moving walls: a box towed through still water (case towed-box); the drag coefficient against the spacing
    (no target) and the hard check that no particle centre is inside the box at any step (exit 1 if one is,
    or a run failed)."""
    from rbcsph.config.case_files import load_case
    from rbcsph.validation.towed_box import markdown, stored_checks, validate

    result = validate(out, spacings=list(spacings), overrides=overrides, threads=threads, reuse=reuse)
    _console().print(markdown(result), markup=False, highlight=False)
    _console().print(f"figure and towed_box.json in {out}/", markup=False, highlight=False)
    _store(json_out, "towed-box", stored_checks(result), result["inside_ok"] and result["runs_ok"],
           case=load_case("towed-box", list(overrides)), threads=threads,
           title="a box towed through still water: drag, and no particle inside the box")
    if not (result["inside_ok"] and result["runs_ok"]):
        raise typer.Exit(1)


@validate_app.command("sloshing-decay")
@user_errors
def sloshing_decay(
    out: Annotated[Path, typer.Option("--out", help="Output directory (the run in OUT/run-<mm>mm).")] = Path(
        "runs/validation/sloshing-decay"),
    spacing: Annotated[float | None, typer.Option("--spacing", help="Particle spacing in m (default: the case's).")] = None,
    t_end: Annotated[float | None, typer.Option("--t-end", help="End time in s (default: the case's).")] = None,
    set_: Annotated[list[str], typer.Option("--set", help="Override a key of the case (repeatable).")] = [],
    reuse: Annotated[bool, typer.Option("--reuse/--no-reuse", help="Keep a finished run of the same case.")] = True,
    threads: Annotated[int | None, typer.Option("--threads", help="Number of threads (default: 1).")] = 1,
    json_out: JsonOption = None,
) -> None:
    """Sloshing free decay (case sloshing-decay): period and damping of the first mode from the end-wall gauges;
    exit status 1 if the period is not within 2 % of the linear 2 pi / sqrt(g k tanh(k d))."""
    from rbcsph.validation.sloshing import decay_case, decay_checks, decay_markdown, validate_decay

    result = validate_decay(out, spacing=spacing, t_end=t_end, overrides=list(set_), reuse=reuse, threads=threads)
    _console().print(decay_markdown(result), markup=False, highlight=False)
    _console().print(f"figures and sloshing_decay.json in {out}/", markup=False)
    _store(json_out, "sloshing-decay", decay_checks(result), result["period_target_met"],
           case=decay_case(spacing, list(set_)), threads=threads,
           title="free sloshing: the first mode's period against linear theory")
    if not result["period_target_met"]:
        raise typer.Exit(1)


@validate_app.command("sloshing-forced")
@user_errors
def sloshing_forced(
    out: Annotated[Path, typer.Option("--out", help="Output directory (the runs in OUT/run-r<ratio>-a<mm>mm).")] = Path(
        "runs/validation/sloshing-forced"),
    ratios: Annotated[list[float], typer.Option("--ratio", help="Forcing frequency / first natural frequency "
                                                "(repeatable; default 0.9 and 1.1).")] = [0.9, 1.1],
    amplitude: Annotated[float, typer.Option("--amplitude", help="Tank amplitude along x in m.")] = 0.002,
    large: Annotated[float, typer.Option("--large", help="The larger amplitude in m, at 0.9 (figure only; 0: "
                                         "none).")] = 0.01,
    zeta: Annotated[float | None, typer.Option("--zeta", help="A damping ratio for a damped linear theory shown "
                                               "beside (e.g. the free decay's).")] = None,
    spacing: Annotated[float | None, typer.Option("--spacing", help="Particle spacing in m (default: the case's).")] = None,
    set_: Annotated[list[str], typer.Option("--set", help="Override a key of the case (repeatable).")] = [],
    reuse: Annotated[bool, typer.Option("--reuse/--no-reuse", help="Keep finished runs of the same case.")] = True,
    threads: Annotated[int | None, typer.Option("--threads", help="Number of threads (default: 1).")] = 1,
    partial: Annotated[bool, typer.Option("--partial", help="Run nothing: compare the runs in OUT as far as they "
                                          "got (runs still going or stopped early).")] = False,
    json_out: JsonOption = None,
) -> None:
    """Forced sloshing near resonance (case sloshing-forced): surge at 0.9 and 1.1 times the first natural
    frequency against linear potential-flow theory from rest; exit status 1 if the largest period amplitude at a
    gauge is not within 15 % of the theory's."""
    from rbcsph.validation.sloshing import forced_case, forced_checks, forced_markdown, validate_forced

    result = validate_forced(out, ratios=tuple(ratios), amplitude=amplitude, large_amplitude=large or None,
                             spacing=spacing, overrides=list(set_), reuse=reuse, threads=threads, zeta=zeta,
                             partial=partial)
    _console().print(forced_markdown(result), markup=False, highlight=False)
    _console().print(f"figures and sloshing_forced.json in {out}/", markup=False)
    _store(json_out, "sloshing-forced", forced_checks(result), result["target_met"],
           case=forced_case(ratios[0], amplitude, spacing, list(set_)), threads=threads,
           title="forced sloshing near resonance against linear theory from rest")
    if not result["target_met"]:
        raise typer.Exit(1)


@validate_app.command("hydrostatic")
@user_errors
def hydrostatic(
    spacing: Annotated[float, typer.Option("--spacing", help="Particle spacing in m (0.05: 20^3 particles in the "
                                           "1 m tank; 0.04: 25^3; 0.1: 10^3).")] = 0.05,
    t_end: Annotated[float, typer.Option("--t-end", help="End time in s.")] = 0.5,
    rms_target: Annotated[float, typer.Option("--rms-target", help="Target of the RMS pressure error over all "
                                              "particles / (rho0 g H) (0.005 for 25^3 at 1 s).")] = 0.01,
    out: Annotated[Path, typer.Option("--out", help="The run's folder.")] = Path("runs/validation/hydrostatic"),
    from_run: Annotated[Path | None, typer.Option("--from-run", help="Measure an existing run folder of the case "
                                                  "instead of running it.")] = None,
    overrides: Annotated[list[str], typer.Option("--set", help="KEY=VALUE override of the case, repeatable.")] = [],
    threads: Annotated[int | None, typer.Option("--threads", help="Number of threads (default: all cores).")] = None,
    device: DeviceOption = None,
    json_out: JsonOption = None,
) -> None:
    """Still water in the standard form (case hydrostatic, eq. 4, with a floor probe): the RMS pressure error
    over all particles / (rho0 g H), the largest speed after 0.1 s and the floor probe against their targets
    (1 %, 0.01 m/s, 1 %); exit status 1 if one is missed."""
    from rbcsph.validation.hydrostatic import checks, markdown, validate

    overrides = list(overrides) + device_overrides(device)
    case, numbers = validate(out, spacing=spacing, t_end=t_end, overrides=overrides, threads=threads,
                             from_run=from_run)
    rows = checks(numbers, rms_target)
    _console().print(markdown(numbers, rows), markup=False, highlight=False)
    passed = all(r["met"] is not False for r in rows)
    _store(json_out, "hydrostatic", rows, passed, case=case, threads=numbers["threads"],
           title="still water in the standard form: hydrostatic pressure, nothing moves",
           numbers={k: numbers[k] for k in ("particles", "spacing_m", "t_end_s", "wall_time_s")})
    if not passed:
        raise typer.Exit(1)


@validate_app.command("wall-impact")
@user_errors
def wall_impact(
    spacing: Annotated[float, typer.Option("--spacing", help="Particle spacing of the 1-D impact in m (default "
                                           "0.0025: 40 particles along the block); dt scales with it.")] = 0.0025,
    spacing_3d: Annotated[float | None, typer.Option("--spacing-3d", help="Particle spacing of the 3-D impact in m "
                                                     "(default 0.005).")] = None,
    stagnation: Annotated[bool, typer.Option("--stagnation/--no-stagnation", help="Also run the 3-D impact (the "
                                             "stagnation pressure; not yet meaningful: the water leaves the "
                                             "centre of the wall after the acoustic phase).")] = False,
    out: Annotated[Path, typer.Option("--out", help="Output directory (figure, wall_impact.json, .md).")] = Path(
        "runs/validation/wall-impact"),
    overrides: Annotated[list[str], typer.Option("--set", help="KEY=VALUE override of the case, repeatable (e.g. "
                                                 "--set solver.recipe=paper).")] = [],
    json_out: JsonOption = None,
) -> None:
    """A block of water (0.1 m, 1 m/s, c0 = 20 m/s, no gravity) thrown at a wall: the wall pressure over the
    acoustic time 2L/c0 against rho0 c0 U, its release and the energy budget; with --stagnation a narrower block
    in 3-D, the stagnation pressure against rho0 U^2 / 2; exit status 1 if the plateau is outside its band."""
    from rbcsph.validation.wall_impact import impact_case, markdown, stored_checks, validate

    result = validate(out, spacing=spacing, overrides=list(overrides), stagnation=stagnation, spacing_3d=spacing_3d)
    _console().print(markdown(result), markup=False, highlight=False)
    _console().print(f"figure, wall_impact.json and wall_impact.md in {out}/", markup=False, highlight=False)
    m = result["one_d"]
    _store(json_out, "wall-impact", stored_checks(result), result["plateau_target_met"],
           case=impact_case(spacing, list(overrides)),
           title="a block of water hitting a wall: the water hammer, its release, the energy budget",
           numbers={"particles": m["particles"], "spacing_m": m["spacing_m"], "wall_time_s": m["wall_time_s"],
                    "removed_over_kinetic": m["removed_over_kinetic"],
                    "three_d": result["three_d"]})
    if not result["plateau_target_met"]:
        raise typer.Exit(1)
