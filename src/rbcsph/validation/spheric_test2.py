r"""SPHERIC benchmark test 2 against the MARIN experiment (``rbcsph validate spheric-test2``).

The built-in case ``spheric-test2`` (Kleefsman et al. 2005: a 0.55 m deep column collapsing onto a box in a
3.22 m tank) is run, or an existing run folder read (``--from-run``: its ``probes.csv``, even of a run that
has not reached the end: the comparison is then over the time it covers), and compared with the measured
series of ``spheric_test2_kleefsman2005.csv`` (beside this module; its header gives the geometry, the
sensors and why the gauges are named by their x position). Written into ``OUT``:

- ``spheric_test2_heights.png``: the water height at the four gauges against the experiment;
- ``spheric_test2_pressures.png``: P1-P4 on the box face, raw and 5-ms averaged, against the experiment;
- ``spheric_test2.json``: the errors and the targets below, with pass/fail.

The errors, every one over the time both series cover within 0-2 s:

- **gauge RMS** [m]: the simulated height (a dry gauge, NaN in ``probes.csv``, reads 0 depth) interpolated
  linearly onto the experiment's sample times, RMS of the difference; target <= 0.02 m at every gauge;
- **P1's first peak**: the largest 5-ms centred moving average (:func:`rbcsph.analysis.probes.moving_average`;
  a dry probe reads 0 gauge pressure) in the 0.1 s after the average first exceeds ``ARRIVAL`` = 10 % of
  rho0 g H (540 Pa), and its time; the experiment's own numbers come from its series by the same code (the
  CSV's header: 10.6 kPa at 0.415 s after a 5-ms average); targets: within 15 % of the experiment's value
  and within 10 ms of its time;
- beside it, reported and not a target: the time of that first arrival, and the largest 5-ms average over
  the run with its time (where the first water to arrive is a thin surge, the bulk's impact comes later);
- **P1 RMS** [kPa] of the 5-ms averages: the simulated average interpolated onto the experiment's times,
  RMS of the difference with the experiment's average; target <= 1.0 kPa;
- **lowest raw reading** of P1-P4 (wet samples): target >= -1 kPa.

The experiment's pressures keep the sensors' offset at t = 0 (about -50 Pa, not removed: it is within
the targets' resolution and removing it would be a choice the data do not document).

The column's lattice: ``--spacing`` sets every fluid block's spacing; along an axis where the column
touches a tank wall and its lattice (a whole number of spacings, rounded to the nearest) would be longer
than the column and so too close to the wall (0.015 m: 82 x 0.015 = 1.23 m of the 1.228 m in x, 67 x 0.015 =
1.005 m of the 1.0 m in y), the column is the largest whole number of spacings that fits, against the wall
it touches (x: the end wall, from 2.005 m at 15 mm) or centred between two (y: 0.005-0.995 m at 15 mm)
(:func:`case_at_spacing`). The top, a free surface, keeps the lattice's rounding (0.555 m at 15 mm). At 25
and 20 mm the case is unchanged.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rbcsph.io.jsonfile import jsonable
from rbcsph.analysis.probes import moving_average
from rbcsph.config.models import Case
from rbcsph.errors import InputError
from rbcsph.io import read_timeseries

EXPERIMENT_CSV = Path(__file__).with_name("spheric_test2_kleefsman2005.csv")
#: Gauges (probes.csv names) and the experiment's columns, in order of x.
GAUGES = {"h_x0.496": "h_x0.496_m", "h_x0.992": "h_x0.992_m", "h_x1.488": "h_x1.488_m", "h_x2.638": "h_x2.638_m"}
#: Pressure sensors on the box face compared in the figures and the lowest-reading target.
FACE_SENSORS = ("P1", "P2", "P3", "P4")
T_COMPARE = 2.0
WINDOW = 0.005
#: The first impact starts when the 5-ms average first exceeds this fraction of rho0 g H ...
ARRIVAL = 0.1
#: ... and its peak is the largest average in this span after that [s].
PEAK_SPAN = 0.1

TARGETS = {"gauge_rms_m": 0.02, "p1_peak_rel": 0.15, "p1_peak_time_s": 0.010, "p1_rms_kPa": 1.0,
           "lowest_raw_kPa": -1.0}


def case_at_spacing(case: Case, spacing: float) -> Case:
    """``case`` with every fluid block at ``spacing`` [m], validated; a block whose lattice would not fit
    between its ``lo`` and ``hi`` along x is shortened to a whole number of spacings from its ``hi`` (module
    docstring)."""
    from rbcsph.config.case_files import case_from_dict

    if isinstance(spacing, bool) or not isinstance(spacing, (int, float)) or not math.isfinite(spacing) \
            or not spacing > 0:
        raise InputError(f"--spacing = {spacing!r}: must be a finite number > 0")
    data = case.model_dump()
    t_lo = list(case.tank.origin)
    t_hi = [o + s for o, s in zip(case.tank.origin, case.tank.size)]
    for block in data["fluid"]:
        block["spacing"] = float(spacing)
        lo, hi = list(block["lo"]), list(block["hi"])
        for i in range(3):
            length = hi[i] - lo[i]
            at_lo, at_hi = abs(lo[i] - t_lo[i]) < 1e-9, abs(hi[i] - t_hi[i]) < 1e-9
            # the lattice starts spacing/2 from lo: only an end at a wall on the hi side can be too close
            if round(length / spacing) * spacing <= length + 1e-9 or not at_hi:
                continue
            excess = length - math.floor(length / spacing + 1e-9) * spacing
            if at_lo:
                lo[i], hi[i] = lo[i] + 0.5 * excess, hi[i] - 0.5 * excess
            else:
                lo[i] += excess
        block["lo"], block["hi"] = lo, hi
    return case_from_dict(data, source=f"--spacing {spacing!r}")


def load_experiment(path: Path = EXPERIMENT_CSV) -> dict[str, np.ndarray]:
    """The measured series: ``time_s``, ``P1_Pa`` .. ``P8_Pa``, ``h_x..._m``."""
    return read_timeseries(path)


def first_peak(t, p, rho_g_h: float) -> tuple[float, float, float]:
    """(peak of the 5-ms average [Pa], its time [s], arrival time [s]) of the first impact (module
    docstring); NaN when the average never exceeds the arrival threshold. NaN samples read 0 (dry)."""
    t = np.asarray(t, dtype=float)
    p = np.nan_to_num(np.asarray(p, dtype=float), nan=0.0)
    avg = moving_average(t, p, WINDOW)
    over = np.flatnonzero(avg > ARRIVAL * rho_g_h)
    if len(over) == 0:
        return math.nan, math.nan, math.nan
    t0 = t[over[0]]
    span = (t >= t0) & (t <= t0 + PEAK_SPAN)
    k = np.flatnonzero(span)[np.argmax(avg[span])]
    return float(avg[k]), float(t[k]), float(t0)


def largest_average(t_sim, avg_sim, t_exp, avg_exp, t_end: float) -> dict:
    """The largest 5-ms average of P1 over 0-``t_end`` and its time, simulated and measured [kPa, s]:
    beside the first peak, it shows where the bulk's impact lies when the first water to arrive is a thin
    surge (docs/history.md, section 24)."""
    def largest(t, avg):
        inside = np.flatnonzero(np.asarray(t) <= t_end)
        k = inside[np.argmax(avg[inside])]
        return float(avg[k]) / 1e3, float(t[k])
    sim_kpa, sim_t = largest(t_sim, avg_sim)
    exp_kpa, exp_t = largest(t_exp, avg_exp)
    return {"simulation_kPa": sim_kpa, "simulation_time_s": sim_t, "experiment_kPa": exp_kpa,
            "experiment_time_s": exp_t}


def _on(t_exp, t_sim, v_sim):
    """The simulated series interpolated onto the experiment's times (NaN: dry, read as 0)."""
    return np.interp(t_exp, t_sim, np.nan_to_num(v_sim, nan=0.0))


def compare(sim: dict, experiment: dict, rho0: float = 1000.0, g: float = 9.81, depth: float = 0.55) -> dict:
    """The errors of a run's ``probes.csv`` columns ``sim`` against the experiment (module docstring)."""
    t_sim = np.asarray(sim["t"], dtype=float)
    if len(t_sim) < 2:
        raise InputError("probes.csv holds fewer than two samples: nothing to compare")
    t_end = min(T_COMPARE, float(t_sim[-1]))
    te = np.asarray(experiment["time_s"], dtype=float)
    span = (te >= 0.0) & (te <= t_end)
    te = te[span]
    out: dict = {"compared_over_s": [0.0, t_end], "run_reaches_s": float(t_sim[-1])}
    gauges = {}
    for name, column in GAUGES.items():
        if name not in sim:
            raise InputError(f"probes.csv has no column {name!r}: not a run of the spheric-test2 case")
        diff = _on(te, t_sim, sim[name]) - experiment[column][span]
        gauges[name] = float(np.sqrt(np.mean(diff ** 2)))
    out["gauge_rms_m"] = gauges
    rho_g_h = rho0 * g * depth
    p1_exp = experiment["P1_Pa"][span]
    peak_e, t_peak_e, arrival_e = first_peak(te, p1_exp, rho_g_h)
    peak_s, t_peak_s, arrival_s = first_peak(t_sim, sim["P1"], rho_g_h)
    out["p1_first_peak"] = {"experiment_kPa": peak_e / 1e3, "experiment_time_s": t_peak_e,
                            "experiment_arrival_s": arrival_e, "simulation_kPa": peak_s / 1e3,
                            "simulation_time_s": t_peak_s, "simulation_arrival_s": arrival_s,
                            "relative_error": (peak_s - peak_e) / peak_e, "time_error_s": t_peak_s - t_peak_e}
    avg_sim = moving_average(t_sim, np.nan_to_num(sim["P1"], nan=0.0), WINDOW)
    avg_exp = moving_average(te, p1_exp, WINDOW)
    out["p1_largest_average"] = largest_average(t_sim, avg_sim, te, avg_exp, t_end)
    out["p1_rms_kPa"] = float(np.sqrt(np.mean((np.interp(te, t_sim, avg_sim) - avg_exp) ** 2))) / 1e3
    lowest = {}
    for name in FACE_SENSORS:
        v = np.asarray(sim[name], dtype=float)[t_sim <= t_end]
        lowest[name] = float(np.nanmin(v)) / 1e3 if np.isfinite(v).any() else math.nan
    out["lowest_raw_kPa"] = lowest
    out["experiment_lowest_raw_kPa"] = {name: float(np.min(experiment[f"{name}_Pa"][span])) / 1e3
                                        for name in FACE_SENSORS}
    out["checks"] = checks(out)
    return out


def checks(errors: dict) -> dict:
    """Each target of the issue: value, target, pass (NaN never passes)."""
    peak = errors["p1_first_peak"]
    rows = {f"gauge_rms_{name}": (rms, f"<= {TARGETS['gauge_rms_m']} m", rms <= TARGETS["gauge_rms_m"])
            for name, rms in errors["gauge_rms_m"].items()}
    rows["p1_peak"] = (peak["relative_error"], f"|rel. error| <= {TARGETS['p1_peak_rel']}",
                       abs(peak["relative_error"]) <= TARGETS["p1_peak_rel"])
    rows["p1_peak_time"] = (peak["time_error_s"], f"|error| <= {TARGETS['p1_peak_time_s']} s",
                            abs(peak["time_error_s"]) <= TARGETS["p1_peak_time_s"])
    rows["p1_rms"] = (errors["p1_rms_kPa"], f"<= {TARGETS['p1_rms_kPa']} kPa",
                      errors["p1_rms_kPa"] <= TARGETS["p1_rms_kPa"])
    low = min((v for v in errors["lowest_raw_kPa"].values() if np.isfinite(v)), default=math.nan)
    rows["lowest_raw_P1_P4"] = (low, f">= {TARGETS['lowest_raw_kPa']} kPa", low >= TARGETS["lowest_raw_kPa"])
    return {key: {"value": float(v), "target": target, "pass": bool(ok)} for key, (v, target, ok) in rows.items()}


def plot(sim: dict, experiment: dict, out: Path, label: str) -> list[Path]:
    """The two figures (module docstring); returns their paths."""
    from matplotlib.figure import Figure

    from rbcsph.analysis._figures import save_figure

    t_sim = np.asarray(sim["t"], dtype=float)
    te = np.asarray(experiment["time_s"], dtype=float)
    keep = te <= T_COMPARE
    paths = []
    fig = Figure(figsize=(10, 7), layout="constrained")
    for k, (name, column) in enumerate(GAUGES.items()):
        ax = fig.add_subplot(2, 2, k + 1)
        ax.plot(te[keep], experiment[column][keep], color="k", lw=1.0, label="experiment (Kleefsman et al. 2005)")
        ax.plot(t_sim, np.nan_to_num(np.asarray(sim[name], float), nan=0.0), color="C0", lw=1.0, label=label)
        ax.set(title=f"gauge at x = {name[3:]} m", xlabel="t [s]", ylabel="H [m]", xlim=(0, T_COMPARE))
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize=8)
    paths.append(save_figure(fig, out / "spheric_test2_heights.png"))
    fig = Figure(figsize=(10, 7), layout="constrained")
    for k, name in enumerate(FACE_SENSORS):
        ax = fig.add_subplot(2, 2, k + 1)
        p_sim = np.nan_to_num(np.asarray(sim[name], float), nan=0.0)
        ax.plot(t_sim, p_sim / 1e3, color="C0", lw=0.4, alpha=0.4, label=f"{label}, raw")
        ax.plot(t_sim, moving_average(t_sim, p_sim, WINDOW) / 1e3, color="C0", lw=1.0, label=f"{label}, 5 ms avg")
        p_exp = experiment[f"{name}_Pa"][keep]
        ax.plot(te[keep], moving_average(te[keep], p_exp, WINDOW) / 1e3, color="k", lw=1.0,
                label="experiment, 5 ms avg")
        ax.set(title=f"{name} (box face, z = {[0.021, 0.061, 0.101, 0.141][k]} m)", xlabel="t [s]",
               ylabel="P [kPa]", xlim=(0, T_COMPARE))
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize=8)
    paths.append(save_figure(fig, out / "spheric_test2_pressures.png"))
    return paths


def validate(out: Path, *, spacing: float = 0.025, from_run: Path | None = None, t_end: float | None = None,
             progress: bool = True, threads: int | None = None, overrides: Sequence[str] = ()) -> dict:
    """Run the case at ``spacing`` into ``OUT/run-<mm>mm`` (or read ``from_run``), compare, write the
    figures and ``spheric_test2.json``; return the result dict (``run_error`` set if the run failed).
    ``overrides``: ``KEY=VALUE`` strings as ``--set`` gives them, applied to the case before the spacing."""
    from rbcsph.config.case_files import load_case
    from rbcsph.errors import RbcsphError
    from rbcsph.solver.runner import PROBES, SUMMARY, run_case

    out = Path(out)
    run_error = None
    if from_run is None:
        case = case_at_spacing(load_case("spheric-test2", list(overrides)), spacing)
        if t_end is not None:
            case = case.model_copy(update={"solver": case.solver.model_copy(update={"t_end": t_end})})
        run_dir = out / f"run-{spacing * 1e3:g}mm"
        try:
            run_case(case, run_dir, progress=progress, threads=threads)
        except RbcsphError as exc:
            run_error = str(exc)
    else:
        run_dir = Path(from_run)
    probes = run_dir / PROBES
    if not probes.exists():
        raise InputError(f"{run_dir}: no {PROBES} there (run the case first, or give the run folder)")
    sim = read_timeseries(probes)
    summary_path = run_dir / SUMMARY
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    if run_error is None and summary.get("error"):
        run_error = summary["error"]
    dx = summary.get("derived", {}).get("spacing_m")
    if dx is None:  # a run still going: its spacing from the case it stored
        try:
            from rbcsph.solver.runner import stored_case
            dx = stored_case(run_dir).spacing
        except Exception:  # noqa: BLE001 - snapshots.h5 of a run in progress may be locked
            dx = math.nan
    experiment = load_experiment()
    result = compare(sim, experiment)
    result.update(run_dir=str(run_dir), spacing_m=dx, particles=summary.get("derived", {}).get("particles"),
                  finished=bool(summary) and not summary.get("error"), run_error=run_error,
                  wall_time_s=summary.get("run", {}).get("wall_time_s"), steps=summary.get("run", {}).get("steps"))
    label = f"rbcsph, dx = {dx * 1e3:g} mm" if np.isfinite(dx) else "rbcsph"
    out.mkdir(parents=True, exist_ok=True)
    result["figures"] = [str(p) for p in plot(sim, experiment, out, label)]
    (out / "spheric_test2.json").write_text(json.dumps(jsonable(result), indent=2))
    return result


def report_lines(result: dict) -> list[str]:
    """The result as plain lines (the command prints them)."""
    dx = result["spacing_m"]
    dx = f"dx = {dx:g} m" if dx is not None and np.isfinite(dx) else "dx unknown (no summary.json yet)"
    lines = [f"run: {result['run_dir']} ({dx}, {result.get('particles')} particles, "
             f"reaches t = {result['run_reaches_s']:.3f} s; compared over {result['compared_over_s'][0]:g}-"
             f"{result['compared_over_s'][1]:.3f} s{'' if result['finished'] else '; the run is not finished'})"]
    for name, rms in result["gauge_rms_m"].items():
        lines.append(f"gauge {name}: RMS {rms:.4f} m")
    pk = result["p1_first_peak"]
    lines.append(f"P1 first peak (5 ms avg): {pk['simulation_kPa']:.2f} kPa at {pk['simulation_time_s']:.4f} s; "
                 f"experiment {pk['experiment_kPa']:.2f} kPa at {pk['experiment_time_s']:.4f} s "
                 f"({100 * pk['relative_error']:+.1f} %, {1e3 * pk['time_error_s']:+.1f} ms)")
    lines.append(f"P1 arrival (5 ms avg above {ARRIVAL:g} rho0 g H): {pk['simulation_arrival_s']:.4f} s; "
                 f"experiment {pk['experiment_arrival_s']:.4f} s")
    big = result["p1_largest_average"]
    lines.append(f"P1 largest 5 ms average: {big['simulation_kPa']:.2f} kPa at {big['simulation_time_s']:.4f} s; "
                 f"experiment {big['experiment_kPa']:.2f} kPa at {big['experiment_time_s']:.4f} s")
    lines.append(f"P1 RMS of the 5 ms averages: {result['p1_rms_kPa']:.3f} kPa")
    lines.append("lowest raw reading: " + ", ".join(f"{k} {v:.2f} kPa" for k, v in result["lowest_raw_kPa"].items())
                 + " (experiment: " + ", ".join(f"{v:.2f}" for v in result["experiment_lowest_raw_kPa"].values())
                 + " kPa)")
    for key, c in result["checks"].items():
        lines.append(f"  {'pass' if c['pass'] else 'FAIL'}  {key}: {c['value']:.4g} (target {c['target']})")
    return lines


def stored_checks(result: dict) -> list[dict]:
    """The rows of the stored result (:mod:`rbcsph.validation.results`) of :func:`validate`'s ``result``: each
    of :func:`checks` with its target."""
    from rbcsph.validation.results import check

    units = {"p1_peak": ("%", 1), "p1_peak_time": ("s", 4), "p1_rms": ("kPa", 2), "lowest_raw_P1_P4": ("kPa", 2)}
    rows = []
    for key, c in result["checks"].items():
        unit, digits = units.get(key, ("m", 3))
        rows.append(check(key.replace("_", " "), c["value"], unit, digits, c["target"], c["pass"]))
    return rows
