"""Still water in the standard form (``rbcsph validate hydrostatic``): the reservoir of paper 3.1 must stay at
rest with the hydrostatic pressure.

The built-in case ``hydrostatic`` is run in the standard form (eq. 4: gravity, Tait, the density started
hydrostatic) with a pressure probe ``floor`` at the centre of the floor (of the tank as ``overrides`` leave
it), at ``spacing`` (default 0.05 m: 20^3 particles in the 1 m tank) to ``t_end`` (default 0.5 s). Measured, with ``H`` the free-surface height (the
centres of the top layer) and the hydrostatic pressure ``P_h(z) = rho0 g (H - z)``:

- the RMS of ``(P_a - P_h(z_a)) / (rho0 g H)`` over all particles at the end, and over those farther than 2h
  from every wall and the surface ("inside"); the largest ``|P_a - P_h(z_a)| / (rho0 g H)``;
- the largest particle speed after ``settle`` (0.1 s: the start's acoustic transient is excluded);
- the floor probe (the hydrostatic rule of :mod:`rbcsph.diagnostics.probes`), the mean of its samples over
  the last 0.1 s, as ``mean / (rho0 g H) - 1``.

Targets (docs/validation.md, "Still water"): RMS over all particles <= ``rms_target`` (1 %; 0.5 % for 25^3 at
1 s), the largest speed below 0.01 m/s, the floor probe within 1 %.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rbcsph.config.case_files import load_case
from rbcsph.config.models import Case, with_spacing
from rbcsph.errors import SimulationError
from rbcsph.validation.results import check

#: The largest particle speed allowed after the start's transient [m/s].
SPEED_TARGET = 0.01
#: The floor probe's mean over the last 0.1 s, allowed relative difference from rho0 g H.
FLOOR_TARGET = 0.01
#: The RMS pressure error over all particles / (rho0 g H), default target (20^3 after 0.5 s).
RMS_TARGET = 0.01
#: The start's transient, excluded from the largest speed [s].
SETTLE = 0.1
#: The window of the floor probe's mean, at the end of the run [s].
FLOOR_WINDOW = 0.1


def still_water_case(spacing: float = 0.05, t_end: float = 0.5, overrides: list[str] = ()) -> Case:
    """The built-in ``hydrostatic`` case in the standard form with a floor probe, at ``spacing`` to ``t_end``;
    ``overrides`` (``KEY=VALUE``) are applied last."""
    settings = ["solver.formulation=standard", f"solver.t_end={float(t_end)!r}", "output.vtk=false"]
    tank = load_case("hydrostatic", [*settings, *overrides]).tank
    o, size = np.asarray(tank.origin), np.asarray(tank.size)
    floor = [float(o[0] + size[0] / 2), float(o[1] + size[1] / 2), float(o[2])]
    probe = f"probes.pressure=[{{name = 'floor', point = {floor}}}]"
    return with_spacing(load_case("hydrostatic", [*settings, probe, *overrides]), spacing)


def measure(run_dir: Path | str, settle: float = SETTLE) -> dict:
    """The still-water numbers of a finished run folder of a hydrostatic case (see the module docstring)."""
    from rbcsph.api import Results

    r = Results(run_dir)
    case = r.case
    if r.summary.get("error"):
        raise SimulationError(f"{run_dir}: the run failed: {r.summary['error']}")
    errors = r.summary["checks"]["pressure_error"]
    scale = errors["scale_pa"]
    ts = r.timeseries()
    after = ts["t"] > settle + 1e-9
    out = {"particles": int(r.summary["derived"]["particles"]), "t_end_s": float(r.summary["run"]["t_end_s"]),
           "spacing_m": float(case.spacing), "rms_all": errors["all"]["rms_rel"],
           "rms_inside": errors["interior"]["rms_rel"], "max_error": errors["all"]["max_rel"],
           "max_speed_after_settle_m_s": float(ts["max_speed"][after].max()) if after.any() else None,
           "settle_s": settle, "scale_pa": scale, "wall_time_s": r.summary["run"]["wall_time_s"],
           "threads": r.summary["run"]["threads"], "floor_probe": None}
    probes = r.probes() if r.summary.get("probes_csv") else {}
    if "floor" in probes:
        t = probes["t"]
        window = t >= t[-1] - FLOOR_WINDOW - 1e-9
        out["floor_probe"] = float(np.nanmean(probes["floor"][window]) / scale - 1.0)
    return out


def checks(m: dict, rms_target: float = RMS_TARGET) -> list[dict]:
    """The stored result's rows (:func:`rbcsph.validation.results.check`) of the numbers ``m`` of :func:`measure`."""
    n = round(m["particles"] ** (1 / 3))
    where = f"{n}^3, {m['t_end_s']:g} s" if n ** 3 == m["particles"] else f"{m['particles']} particles, {m['t_end_s']:g} s"
    speed = m["max_speed_after_settle_m_s"]
    floor = m["floor_probe"]
    return [
        check(f"RMS pressure error, all particles / (rho0 g H), {where}", m["rms_all"], "%", 2,
              f"<= {100 * rms_target:g} %", m["rms_all"] <= rms_target),
        check("the same, inside (farther than 2h from walls and surface)", m["rms_inside"], "%", 2),
        check("largest pressure error / (rho0 g H)", m["max_error"], "", 3),
        check(f"largest speed after {m['settle_s']:g} s", speed, "m/s", 3, f"< {SPEED_TARGET:g} m/s",
              None if speed is None else speed < SPEED_TARGET),
        check(f"floor probe, mean of the last {FLOOR_WINDOW:g} s against rho0 g H", floor, "%", 1,
              f"within {100 * FLOOR_TARGET:g} %", None if floor is None else abs(floor) <= FLOOR_TARGET),
    ]


def markdown(m: dict, rows: list[dict]) -> str:
    """A short Markdown table of ``rows`` for the terminal."""
    from rbcsph.validation.results import format_value

    lines = [f"Still water, standard form: {m['particles']} particles, spacing {m['spacing_m']:g} m, "
             f"t = {m['t_end_s']:g} s ({m['wall_time_s']:.0f} s on {m['threads']} thread(s))", "",
             "| quantity | measured | target | met |", "|---|---|---|---|"]
    for row in rows:
        met = {True: "yes", False: "**no**", None: ""}[row["met"]]
        lines.append(f"| {row['quantity']} | {format_value(row)} | {row['target'] or ''} | {met} |")
    return "\n".join(lines) + "\n"


def validate(out: Path | str, *, spacing: float = 0.05, t_end: float = 0.5, overrides: list[str] = (),
             threads: int | None = None, from_run: Path | str | None = None, progress: bool = True) -> tuple[Case, dict]:
    """Run the still-water case into ``out`` (or measure ``from_run``); return the case and its numbers."""
    from rbcsph.solver.runner import run_case

    if from_run is not None:
        from rbcsph.api import Results

        return Results(from_run).case, measure(from_run)
    case = still_water_case(spacing, t_end, list(overrides))
    run_case(case, Path(out), progress=progress, threads=threads, figures=True)  # pressure_vs_depth.png
    return case, measure(out)
