"""Resolution study of the 3-D dam break against Martin & Moyce (1952) (``rbcsph validate dam-break``).

Runs each option set (a built-in case: ``dam-break``, the paper's case with the walls in the SPH sums;
``dam-break-paper``, the paper's recipe exactly; ``dam-break-modern``)
at each spacing, into ``OUT/<case>/dx<spacing in 0.1 mm>/``, then writes into ``OUT``:

- ``study.json``: for every run, the spacing, particle count, wall time, whether it finished, and the
  RMS / largest differences of the front (until it reaches the far wall) and of the height (t <= 0.3 s);
- ``study.md``: the same as a Markdown table;
- ``<case>_front_height*.png``: all spacings of one option set against the experiment;
- ``<case>_resolution.png``: RMS differences against spacing;
- ``compare_front_height*.png``: the finest run of every option set together.

With ``reuse`` a run whose ``summary.json`` exists, finished without error and has the same inputs is not
run again.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Sequence
from pathlib import Path

from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.errors import RbcsphError
from rbcsph.io import read_timeseries
from rbcsph.solver.runner import SUMMARY, run_case

METRICS = ("front_rms_m", "front_max_m", "front_rms_over_a", "height_rms_m", "height_max_m",
           "height_rms_over_a")
#: The target of the column height: its RMS difference from Martin & Moyce (1952) over a.
HEIGHT_TARGET = 0.05
#: The target of the energy budget: the total's largest drift over the potential energy released.
ENERGY_TARGET = 0.01
#: The target of the spray: the share of particles with fewer than 5 others within 2.4 spacings at 0.4-0.6 s.
ISOLATED_TARGET = 0.005


def _run_dir(out: Path, name: str, dx: float) -> Path:
    return out / name / f"dx{dx * 1e4:.0f}"


def _one(name: str, dx: float, out: Path, t_end: float | None, reuse: bool, progress: bool,
         overrides: Sequence[str] = ()) -> dict:
    case = with_spacing(load_case(name, overrides), dx)
    if t_end is not None:
        case = case.model_copy(update={"solver": case.solver.model_copy(update={"t_end": t_end})})
    run_dir = _run_dir(out, name, dx)
    summary_path = run_dir / SUMMARY
    summary = None
    if reuse and summary_path.exists():
        old = json.loads(summary_path.read_text())
        if old.get("error") is None and old.get("inputs") == case.model_dump(mode="json"):
            summary = old
    if summary is None:
        if run_dir.exists():
            shutil.rmtree(run_dir)
        try:
            summary = run_case(case, run_dir, progress=progress, figures=True)
        except RbcsphError as exc:
            summary = json.loads(summary_path.read_text()) if summary_path.exists() else {"error": str(exc)}
    checks = summary.get("checks") or {}
    cmp = checks.get("comparison_with_martin_moyce_1952", {})
    run = summary.get("run", {})
    return {"case": name, "spacing": dx, "particles": summary.get("derived", {}).get("particles"),
            "finished": summary.get("error") is None, "error": summary.get("error"),
            "wall_time_s": run.get("wall_time_s"), "particle_steps_per_s": run.get("particle_steps_per_s"),
            **{k: cmp.get(k) for k in METRICS}, "max_speed_m_s": checks.get("max_speed_m_per_s"),
            "particle_count_constant": checks.get("particle_count_constant"),
            "max_particles_outside": checks.get("max_particles_outside"),
            "energy_drift_over_released": (summary.get("energy") or {}).get("drift_over_released"),
            "isolated_late": (summary.get("isolated_share") or {}).get("largest_late"),
            "dir": str(run_dir)}


def resolution_study(cases: list[str], spacings: list[float], out: Path, *, t_end: float | None = None,
                     reuse: bool = True, progress: bool = True, overrides: Sequence[str] = ()) -> list[dict]:
    """Run the study (see the module docstring) and return one result dict per run; ``overrides`` (``--set``
    strings, e.g. ``solver.device="cuda"``) apply to every option set."""
    from rbcsph.analysis.dam_break import plot_front_height, plot_resolution_study

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = [_one(name, dx, out, t_end, reuse, progress, overrides) for name in cases for dx in spacings]
    (out / "study.json").write_text(json.dumps(results, indent=2))
    (out / "study.md").write_text(_markdown(results))
    finest = []
    for name in cases:
        mine = sorted((r for r in results if r["case"] == name and Path(r["dir"], "timeseries.csv").exists()),
                      key=lambda r: -r["spacing"])
        runs = [_series(r, f"{name}, dx = {r['spacing'] * 1e3:.1f} mm") for r in mine]
        if runs:
            plot_front_height(runs, out / f"{name}_front_height")
            finest.append(runs[-1])  # the smallest spacing
        done = [{"spacing": r["spacing"], "front_rms": r["front_rms_m"], "height_rms": r["height_rms_m"]}
                for r in mine if r["finished"]]
        if done:
            plot_resolution_study(done, out / f"{name}_resolution.png")
    if finest:
        plot_front_height(finest, out / "compare_front_height")
    return results


def _series(result: dict, label: str) -> dict:
    ts = read_timeseries(Path(result["dir"]) / "timeseries.csv")
    return {"label": label, "t": ts["t"], "front": ts["front"], "height": ts["height"]}


def _fmt(v, scale: float = 1.0, digits: int = 1) -> str:
    return "-" if v is None else f"{v * scale:.{digits}f}"


def _markdown(results: list[dict]) -> str:
    lines = ["| option set | spacing (mm) | particles | finished | front RMS (mm) | front max (mm) | "
             "front RMS / a | height RMS (mm) | height max (mm) | height RMS / a | wall time (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(
            f"| {r['case']} | {r['spacing'] * 1e3:.1f} | {r['particles']} | {'yes' if r['finished'] else 'no'} | "
            f"{_fmt(r['front_rms_m'], 1e3)} | {_fmt(r['front_max_m'], 1e3)} | {_fmt(r['front_rms_over_a'], 1, 3)} | "
            f"{_fmt(r['height_rms_m'], 1e3)} | {_fmt(r['height_max_m'], 1e3)} | "
            f"{_fmt(r['height_rms_over_a'], 1, 3)} | {_fmt(r['wall_time_s'], 1, 0)} |")
    return "\n".join(lines) + "\n"


def stored_checks(results: list[dict]) -> list[dict]:
    """The rows of the stored result (:mod:`rbcsph.validation.results`) of :func:`resolution_study`'s ``results``:
    the front and the column height against Martin & Moyce (1952), RMS over the square column's side a."""
    from rbcsph.validation.results import check

    rows = []
    for r in results:
        where = f"{r['case']}, {1e3 * r['spacing']:g} mm, {r['particles']} particles"
        if not r["finished"]:
            rows.append(check(f"{where}: the run failed ({r['error']})", None, "", 3, None, False))
            continue
        rows.append(check(f"surge front, RMS difference / a, {where}", r["front_rms_over_a"], "a", 3,
                          "Martin & Moyce (1952)"))
        rows.append(check(f"column height, RMS difference / a, {where}", r["height_rms_over_a"], "a", 3,
                          f"<= {HEIGHT_TARGET:g} a", r["height_rms_over_a"] <= HEIGHT_TARGET))
        if r.get("energy_drift_over_released") is not None:
            drift = r["energy_drift_over_released"]
            rows.append(check("energy budget: largest drift of the total / potential energy released", drift, "%", 1,
                              f"<= {100 * ENERGY_TARGET:g} %", drift <= ENERGY_TARGET))
        if r.get("isolated_late") is not None:
            rows.append(check("particles with fewer than 5 others within 2.4 spacings, largest share at "
                              "0.4-0.6 s", r["isolated_late"], "%", 2, f"< {100 * ISOLATED_TARGET:g} %",
                              r["isolated_late"] < ISOLATED_TARGET))
        if r.get("max_particles_outside") is not None:
            kept = bool(r["particle_count_constant"])
            rows.append(check("particles outside the tank, largest at any sample (count constant: "
                              f"{'yes' if kept else 'no'})", r["max_particles_outside"], "", 0, "0",
                              kept and r["max_particles_outside"] == 0))
        if r.get("max_speed_m_s") is not None:
            rows.append(check("largest particle speed", r["max_speed_m_s"], "m/s", 2))
    return rows
