r"""The dam break against a box on the floor (``rbcsph validate dam-break-obstacle``): the box probe.

The built-in case ``dam-break-obstacle`` (the paper's 3-D dam break, section 3.2, with a solid box on the
floor whose front face is at x = 0.24 m, a gauge in front of it and the pressure probe ``p_front`` at the
centre of that face) is run into ``OUT/run-<mm>mm`` with the probes sampled every
:data:`PROBE_EVERY` (0.5 ms: the noise below is taken about a 5-ms average, so it needs ten samples per
window and more; the case's own 5 ms would be refused by :func:`rbcsph.analysis.probes.probe_statistics`).
With ``a`` the water column's side along x (0.114 m) and the scale ``rho0 g a`` (1118 Pa), measured on
``p_front`` (:mod:`rbcsph.analysis.probes`):

- **wet from**: the first sample with water at the probe; every statistic below is over the samples from
  there on, the dry ones (NaN) left out;
- **lowest reading** once wet, over ``rho0 g a``: target >= :data:`LOWEST_TARGET` (-0.1): the impact on the
  box must not pull the face into tension (issue 29);
- **noise**: the RMS of the raw series about its centred 5-ms moving average, over ``rho0 g a``: target
  <= :data:`NOISE_TARGET` (0.2): the ringing of the impact, faster than the flow;
- the **highest 5-ms average** and its time (a dry sample counted as 0 Pa, as in ``summary.json``);

and from the run's ``summary.json``: none lost (the particle count constant and no centre outside the walls
at any sample), the energy budget's largest drift of the total over the potential energy released (target
:data:`rbcsph.validation.dam_break_study.ENERGY_TARGET`, 1 %, as the dam break), the largest share of
isolated particles over the snapshots of 0.4-0.6 s (reported, no target here) and the wall time.

Outputs in ``OUT``: ``dam_break_obstacle.json`` (the numbers and the probe series), ``dam_break_obstacle.md``
(the table) and ``dam_break_obstacle.png`` (``p_front / (rho0 g a)`` raw and 5-ms averaged against t).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from rbcsph.analysis.probes import moving_average, pressure_summary, probe_statistics
from rbcsph.config.case_files import load_case
from rbcsph.config.models import Case
from rbcsph.errors import InputError, SimulationError
from rbcsph.io.jsonfile import jsonable
from rbcsph.validation.dam_break_study import ENERGY_TARGET
from rbcsph.validation.results import check, format_value

#: The built-in case.
CASE = "dam-break-obstacle"
#: The pressure probe on the box's front face.
PROBE = "p_front"
#: The probes' sampling interval of the validation run [s].
PROBE_EVERY = 0.0005
#: The moving-average window of the noise and of the highest average [s].
WINDOW = 0.005
#: The lowest reading once wet, over rho0 g a, must be at least this.
LOWEST_TARGET = -0.1
#: The noise (RMS about the 5-ms average), over rho0 g a, must be at most this.
NOISE_TARGET = 0.2


def obstacle_case(spacing: float | None = None, t_end: float | None = None, overrides=()) -> Case:
    """``dam-break-obstacle`` with its probes every :data:`PROBE_EVERY`, at ``spacing`` (every fluid block) and
    ``t_end`` if given, then ``overrides`` (``--set``, applied last)."""
    settings = [f"probes.every={PROBE_EVERY!r}"]
    if spacing is not None:
        settings += [f"fluid[{j}].spacing={float(spacing)!r}" for j in range(len(load_case(CASE).fluid))]
    if t_end is not None:
        settings.append(f"solver.t_end={float(t_end)!r}")
    case = load_case(CASE, [*settings, *overrides])
    if PROBE not in [p.name for p in case.probes.pressure]:
        raise InputError(f"probes.pressure: the validation reads the probe {PROBE!r}, which the case no longer has")
    return case


def pressure_scale(case: Case) -> tuple[float, float]:
    """``(rho0 g a, a)`` [Pa, m]: ``a`` the water column's side along x (the first fluid block's length)."""
    block = case.fluid[0]
    a = float(block.hi[0] - block.lo[0])
    g = float(np.linalg.norm(case.physics.gravity))
    return case.physics.rho0 * g * a, a


def probe_numbers(t, values, scale: float, window: float = WINDOW) -> dict:
    """The box probe's numbers (module docstring) from its series ``t`` [s], ``values`` [Pa] (NaN where dry),
    with ``scale`` = rho0 g a [Pa]; NaN where the probe is never wet. Raises ``ValueError`` for a series
    sampled too coarsely for the ``window`` (:func:`rbcsph.analysis.probes.probe_statistics`)."""
    stats = probe_statistics(t, values, window=window, scale=scale)
    peaks = pressure_summary(t, values, windows=(window,))
    key = f"avg_{window * 1e3:g}ms"
    highest, t_highest = peaks[f"{key}_peak_Pa"], peaks[f"{key}_peak_time_s"]
    return {"scale_Pa": float(scale), "window_s": float(window), "wet_from_s": stats["wet_from_s"],
            "samples_wet": stats["samples_wet"],
            "sampled_every_s": float(np.median(np.diff(t))) if len(t) > 1 else None,
            "lowest_Pa": stats["lowest"], "lowest_over_scale": stats["lowest_over_scale"],
            "noise_rms_Pa": stats["noise_rms"], "noise_over_scale": stats["noise_rms_over_scale"],
            "highest_Pa": stats["highest"], "highest_average_Pa": highest,
            "highest_average_over_scale": highest / scale, "highest_average_time_s": t_highest}


def _finite(x) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _same_run(folder: Path, case: Case) -> bool:
    """A finished run of exactly ``case`` is in ``folder`` (its summary.json)."""
    path = folder / "summary.json"
    if not path.exists():
        return False
    summary = json.loads(path.read_text())
    return summary.get("error") is None and summary.get("inputs") == case.model_dump(mode="json")


def validate(out: Path | str, *, spacing: float | None = None, t_end: float | None = None, overrides=(),
             reuse: bool = True, threads: int | None = 1, progress: bool = True) -> dict:
    """Run (or, with ``reuse``, keep a finished run of the same case in) ``OUT/run-<mm>mm``, measure, write the
    outputs into ``out``; return the result (the case's name, spacing, particles, the probe's numbers, the
    run's checks)."""
    from rbcsph.io import read_timeseries
    from rbcsph.solver.runner import PROBES, SUMMARY, run_case

    case = obstacle_case(spacing, t_end, list(overrides))
    out = Path(out)
    folder = out / f"run-{case.spacing * 1e3:g}mm"
    if not (reuse and _same_run(folder, case)):
        summary = run_case(case, folder, progress=progress, threads=threads, figures=False)
        if summary.get("error"):
            raise SimulationError(f"the run of {case.name} in {folder} failed: {summary['error']}")
    summary = json.loads((folder / SUMMARY).read_text())
    probes = read_timeseries(folder / PROBES)
    t, p = np.asarray(probes["t"], dtype=float), np.asarray(probes[PROBE], dtype=float)
    scale, a = pressure_scale(case)
    checks = summary.get("checks") or {}
    run = summary["run"]
    result = {
        "case": case.name, "spacing_m": case.spacing, "particles": summary["derived"]["particles"],
        "t_end_s": run["t_end_s"], "steps": run["steps"], "threads": run["threads"],
        "wall_time_s": run["wall_time_s"], "recipe": case.solver.recipe, "column_side_m": a,
        "probe_name": PROBE, "probe": probe_numbers(t, p, scale),
        "particle_count_constant": checks.get("particle_count_constant"),
        "max_particles_outside": checks.get("max_particles_outside"),
        "energy_drift_over_released": (summary.get("energy") or {}).get("drift_over_released"),
        "isolated_late": (summary.get("isolated_share") or {}).get("largest_late"),
        "run_folder": str(folder),
        "series": {"t": t.tolist(), PROBE: p.tolist()},
    }
    rows = stored_checks(result)
    result["passed"] = targets_met(rows)
    out.mkdir(parents=True, exist_ok=True)
    (out / "dam_break_obstacle.json").write_text(json.dumps(jsonable(result), indent=1))
    (out / "dam_break_obstacle.md").write_text(markdown(result, rows))
    plot(result, out / "dam_break_obstacle.png")
    return result


def stored_checks(result: dict) -> list[dict]:
    """The rows of the stored result (:mod:`rbcsph.validation.results`) of :func:`validate`'s ``result``; a
    probe never wet misses both of its targets."""
    m = result["probe"]
    lowest, noise = _finite(m["lowest_over_scale"]), _finite(m["noise_over_scale"])
    window = f"{m['window_s'] * 1e3:g}-ms"
    rows = [
        check(f"{PROBE}: lowest reading once wet / (rho0 g a)", lowest, "rho0 g a", 3,
              f">= {LOWEST_TARGET:g} rho0 g a", lowest is not None and lowest >= LOWEST_TARGET),
        check(f"{PROBE}: noise, RMS about the {window} centred average / (rho0 g a)", noise, "rho0 g a", 3,
              f"<= {NOISE_TARGET:g} rho0 g a", noise is not None and noise <= NOISE_TARGET),
        check(f"{PROBE}: highest {window} average / (rho0 g a)", _finite(m["highest_average_over_scale"]),
              "rho0 g a", 3),
        check(f"{PROBE}: time of the highest {window} average", _finite(m["highest_average_time_s"]), "s", 4),
        check(f"{PROBE}: wet from", m["wet_from_s"], "s", 4),
    ]
    if result.get("max_particles_outside") is not None:
        kept = bool(result["particle_count_constant"])
        rows.append(check("particles outside the tank and the box, largest at any sample (count constant: "
                          f"{'yes' if kept else 'no'})", result["max_particles_outside"], "", 0, "0",
                          kept and result["max_particles_outside"] == 0))
    drift = result.get("energy_drift_over_released")
    rows.append(check("energy budget: largest drift of the total / potential energy released", drift, "%", 1,
                      f"<= {100 * ENERGY_TARGET:g} %", None if drift is None else drift <= ENERGY_TARGET))
    rows.append(check("particles with fewer than 5 others within 2.4 spacings, largest share at 0.4-0.6 s",
                      result.get("isolated_late"), "%", 2))
    rows.append(check(f"wall time ({result['particles']} particles, {1e3 * result['spacing_m']:g} mm, "
                      f"{result['threads']} thread(s))", result["wall_time_s"], "s", 0))
    return rows


def targets_met(rows: list[dict]) -> bool:
    """No row of ``rows`` misses its target."""
    return all(row["met"] is not False for row in rows)


def markdown(result: dict, rows: list[dict]) -> str:
    """A short Markdown table of ``rows`` for the terminal."""
    m = result["probe"]
    lines = [f"Dam break on a box ({result['case']}, recipe {result['recipe']}): {result['particles']} particles, "
             f"spacing {1e3 * result['spacing_m']:g} mm, 0-{result['t_end_s']:g} s, probe {PROBE} sampled every "
             f"{1e3 * m['sampled_every_s']:g} ms; rho0 g a = {m['scale_Pa']:.0f} Pa (a = {result['column_side_m']:g} m)",
             "", "| quantity | measured | target | met |", "|---|---|---|---|"]
    for row in rows:
        met = {True: "yes", False: "**no**", None: ""}[row["met"]]
        lines.append(f"| {row['quantity']} | {format_value(row)} | {row['target'] or ''} | {met} |")
    return "\n".join(lines) + "\n"


def plot(result: dict, path: Path) -> None:
    """``p_front / (rho0 g a)`` raw and 5-ms averaged against t, with the lowest-reading target."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = result["probe"]
    t = np.asarray(result["series"]["t"], dtype=float)
    p = np.asarray(result["series"][PROBE], dtype=float) / m["scale_Pa"]
    fig, ax = plt.subplots(figsize=(8, 3.8))
    ax.plot(t, p, lw=0.5, color="0.6", label="raw")
    if np.isfinite(p).any():
        ax.plot(t, moving_average(t, p, m["window_s"]), lw=1.4, color="C0",
                label=f"{m['window_s'] * 1e3:g}-ms centred average")
    ax.axhline(LOWEST_TARGET, color="C3", ls="--", lw=0.8, label=f"lowest target {LOWEST_TARGET:g}")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set(xlabel="t [s]", ylabel=f"{PROBE} / (rho0 g a)",
           title=f"{result['case']}, {1e3 * result['spacing_m']:g} mm: the box's front-face probe")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
