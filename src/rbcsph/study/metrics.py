"""The metrics of one run, from its usual outputs (``timeseries.csv``, ``probes.csv``, ``summary.json``).

Nothing here measures anything new: each metric is read from what the run writes, with the analysis the
run itself uses (:func:`rbcsph.analysis.dam_break.compare_with_experiment` for the dam break).

Named metrics (:data:`METRICS`; those of a kind are its default, :func:`default_metrics`):

- ``front_rms_over_a``, ``front_max_over_a``: RMS and largest difference of the surge front from Martin &
  Moyce (1952), over the column width a, until the front reaches the far wall (kind ``dam-break``);
- ``height_rms_over_a``, ``height_max_over_a``: the same for the residual column height, t <= 0.3 s;
- ``front_t_far_wall_s``: when the front reached the far wall [s] (empty: it did not);
- ``max_speed_m_per_s``: the largest particle speed of the time series [m/s];
- ``particles_lost``: the most particles missing or closer than their radius to a wall at any sample (0 in
  a sound run);
- ``kinetic_energy_final_J``: the kinetic energy at the end [J]; every other energy column of the time
  series (a column whose name holds ``energy``) gives ``<column>_final`` the same way;
- ``run_time_s``: wall time of the time loop of the last attempt [s] (``summary.json``);
  ``particle_steps_per_s``: its speed;
- ``probe_rms_error.NAME``, ``probe_max_error.NAME``: RMS and largest difference of probe NAME
  (``probes.csv``) from the study's reference CSV (``probe_reference``: a column ``t`` [s] and one column
  per probe, in the probe's unit), the simulated series interpolated linearly at the reference times inside
  the simulated span, dry (NaN) samples left out. ``probe_rms_error`` alone stands for every reference column.

Any other column or check: ``timeseries.COLUMN.STAT`` (STAT: final, max, min, mean) and ``checks.PATH``
(a number in ``summary.json``'s ``checks``, e.g. ``checks.pressure_error.rms_over_rho0_g_H``).
"""

from __future__ import annotations

import difflib
import json
import math
from pathlib import Path

import numpy as np

from rbcsph.config.models import Case
from rbcsph.errors import InputError

DAM_BREAK = ("dam-break",)

#: name -> (kinds it applies to or None for every kind, what it is)
METRICS: dict[str, tuple[tuple[str, ...] | None, str]] = {
    "front_rms_over_a": (DAM_BREAK, "RMS of front - Martin & Moyce, over a"),
    "front_max_over_a": (DAM_BREAK, "largest |front - Martin & Moyce|, over a"),
    "height_rms_over_a": (DAM_BREAK, "RMS of height - Martin & Moyce (t <= 0.3 s), over a"),
    "height_max_over_a": (DAM_BREAK, "largest |height - Martin & Moyce| (t <= 0.3 s), over a"),
    "front_t_far_wall_s": (DAM_BREAK, "time the front reached the far wall [s]"),
    "max_speed_m_per_s": (None, "largest particle speed [m/s]"),
    "particles_lost": (None, "most particles missing or outside the walls at a sample"),
    "kinetic_energy_final_J": (None, "kinetic energy at the end [J]"),
    "run_time_s": (None, "wall time of the time loop [s]"),
    "particle_steps_per_s": (None, "particle-steps per second of the time loop"),
}
PROBE_FAMILIES = ("probe_rms_error", "probe_max_error")
STATS = ("final", "max", "min", "mean")


def check_metric_names(names) -> None:
    """Refuse a name that is no metric (one line, with the nearest name)."""
    for name in names:
        if not isinstance(name, str):
            raise InputError(f"metrics: {name!r} is not a metric name (a string)")
        if name in METRICS or name in PROBE_FAMILIES:
            continue
        head, _, rest = name.partition(".")
        if head in PROBE_FAMILIES and rest:
            continue
        if head == "checks" and rest:
            continue
        if head == "timeseries":
            column, _, stat = rest.rpartition(".")
            if column and stat in STATS:
                continue
            raise InputError(f"metrics: '{name}': write timeseries.COLUMN.STAT with STAT one of {', '.join(STATS)}")
        known = [*METRICS, *PROBE_FAMILIES]
        close = difflib.get_close_matches(name, known, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise InputError(f"metrics: unknown metric '{name}'{hint}; known: {', '.join(known)}, "
                         "timeseries.COLUMN.STAT, checks.PATH")


def check_metrics_for(names, case: Case, reference: dict | None) -> None:
    """Refuse metrics the base case cannot give: a dam-break metric on another kind, a probe metric with no
    ``probe_reference``, a reference column that is no probe of the case, a time series column it lacks."""
    from rbcsph.cases.analysis import analysis_for

    probes = {p.name for p in (*case.probes.gauges, *case.probes.pressure)}
    columns = analysis_for(case).columns()
    for name in names:
        kinds = METRICS.get(name, (None,))[0]
        if kinds is not None and case.kind not in kinds:
            raise InputError(f"metrics: '{name}' needs a case of kind {' or '.join(kinds)}, and "
                             f"case '{case.name}' is of kind '{case.kind}'")
        head, _, rest = name.partition(".")
        if head in PROBE_FAMILIES:
            if reference is None:
                raise InputError(f"metrics: '{name}' needs probe_reference = \"REFERENCE.csv\" in the study file")
            wanted = [rest] if rest else [c for c in reference if c != "t"]
            for probe in wanted:
                if probe not in reference:
                    raise InputError(f"metrics: '{name}': the reference CSV has no column '{probe}'")
        if head == "timeseries":
            column = rest.rpartition(".")[0]
            if column not in columns:
                raise InputError(f"metrics: '{name}': timeseries.csv of a '{case.kind}' case has no column "
                                 f"'{column}' (it has {', '.join(columns)})")
    if reference is not None:
        for column in reference:
            if column != "t" and column not in probes:
                raise InputError(f"probe_reference: column '{column}' is no probe of case '{case.name}' "
                                 f"(its probes: {', '.join(sorted(probes)) or 'none'})")


def default_metrics(case: Case, reference: dict | None) -> tuple[str, ...]:
    """Every named metric of the case's kind, and the probe errors when there is a reference."""
    names = [n for n, (kinds, _) in METRICS.items() if kinds is None or case.kind in kinds]
    if reference is not None:
        names += list(PROBE_FAMILIES)
    return tuple(names)


def load_reference(path: Path) -> dict[str, np.ndarray]:
    """A probe reference CSV: ``t`` [s] and one column per probe (``#`` comment lines allowed)."""
    from rbcsph.io import read_timeseries

    if not Path(path).is_file():
        raise InputError(f"probe_reference = \"{path}\": no such file")
    data = read_timeseries(path)
    if "t" not in data:
        raise InputError(f"probe_reference = \"{path}\": needs a column 't' (time [s]); it has {', '.join(data)}")
    if len(data) < 2 or len(data["t"]) < 1:
        raise InputError(f"probe_reference = \"{path}\": needs rows and at least one probe column besides 't'")
    out = {}
    for name, values in data.items():
        if values.dtype.kind not in "fi":
            raise InputError(f"probe_reference = \"{path}\": column '{name}' is not numbers")
        out[name] = values.astype(float)
    return out


# --------------------------------------------------------------------------------------------------
# Computing
# --------------------------------------------------------------------------------------------------
def compute_metrics(names, run_dir: str | Path, case: Case, summary: dict | None,
                    reference: dict | None) -> dict[str, float | None]:
    """The metrics ``names`` of the run in ``run_dir`` (None where the run does not give one)."""
    from rbcsph.io import read_timeseries

    run_dir = Path(run_dir)
    ts_path = run_dir / "timeseries.csv"
    ts = read_timeseries(ts_path) if ts_path.exists() else {}
    out: dict[str, float | None] = {}
    for name in names:
        head, _, rest = name.partition(".")
        if head in PROBE_FAMILIES:
            out.update(_probe_errors(head, rest, run_dir, reference))
        elif head == "timeseries":
            column, _, stat = rest.rpartition(".")
            out[name] = _stat(ts.get(column), stat)
        elif head == "checks":
            out[name] = _number(_dig((summary or {}).get("checks", {}), rest.split(".")))
        elif name == "kinetic_energy_final_J":
            out[name] = _stat(ts.get("kinetic_energy"), "final")
            for column in ts:  # an energy budget's columns, where the time series has them
                if "energy" in column and column != "kinetic_energy":
                    out[f"{column}_final"] = _stat(ts[column], "final")
        else:
            out[name] = _named(name, ts, case, summary)
    return out


def _named(name: str, ts: dict, case: Case, summary: dict | None):
    if name.startswith(("front_", "height_")):
        return _dam_break(ts, case).get(name)
    if name == "max_speed_m_per_s":
        return _stat(ts.get("max_speed"), "max")
    if name == "particles_lost":
        if "particles" not in ts or not len(ts["particles"]):
            return None
        n = np.asarray(ts["particles"], dtype=float)
        outside = np.asarray(ts.get("particles_outside", np.zeros_like(n)), dtype=float)
        return int(np.max(n[0] - n + outside))
    run = (summary or {}).get("run", {})
    if name == "run_time_s":
        return _number(run.get("wall_time_s"))
    if name == "particle_steps_per_s":
        return _number(run.get("particle_steps_per_s"))
    raise AssertionError(name)


def _dam_break(ts: dict, case: Case) -> dict:
    from rbcsph.analysis.dam_break import compare_with_experiment

    if "front" not in ts or not len(ts["front"]):
        return {}
    block = case.fluid[0]
    return compare_with_experiment(ts["t"], ts["front"], ts["height"], a=block.hi[0] - block.lo[0],
                                   tank_length=case.tank.size[0])


def _probe_errors(family: str, probe: str, run_dir: Path, reference: dict | None) -> dict:
    from rbcsph.io import read_timeseries

    names = [probe] if probe else [c for c in (reference or {}) if c != "t"]
    path = run_dir / "probes.csv"
    sim = read_timeseries(path) if path.exists() else {}
    out = {}
    for name in names:
        rms, largest = probe_error(sim.get("t"), sim.get(name), reference["t"], reference[name])
        out[f"{family}.{name}"] = rms if family == "probe_rms_error" else largest
    return out


def probe_error(t_sim, v_sim, t_ref, v_ref) -> tuple[float | None, float | None]:
    """RMS and largest |simulated - reference| at the reference times inside the simulated span; samples
    where either is NaN (a dry probe) are left out; (None, None) when no sample is left."""
    if t_sim is None or v_sim is None or len(t_sim) < 2:
        return None, None
    t_sim, v_sim = np.asarray(t_sim, float), np.asarray(v_sim, float)
    t_ref, v_ref = np.asarray(t_ref, float), np.asarray(v_ref, float)
    inside = (t_ref >= t_sim[0]) & (t_ref <= t_sim[-1])
    t_ref, v_ref = t_ref[inside], v_ref[inside]
    # linear interpolation between the bracketing samples; NaN if either of them is NaN
    j = np.clip(np.searchsorted(t_sim, t_ref, side="right") - 1, 0, len(t_sim) - 2)
    w = (t_ref - t_sim[j]) / (t_sim[j + 1] - t_sim[j])
    left, right = v_sim[j], v_sim[j + 1]
    at = np.where(w == 0.0, left, np.where(w == 1.0, right, left + w * (right - left)))
    diff = at - v_ref
    diff = diff[np.isfinite(diff)]
    if not diff.size:
        return None, None
    return float(np.sqrt(np.mean(diff**2))), float(np.max(np.abs(diff)))


def _stat(values, stat: str):
    if values is None or not len(values):
        return None
    v = np.asarray(values, dtype=float)
    if stat == "final":
        return _number(v[-1])
    v = v[np.isfinite(v)]
    if not v.size:
        return None
    return _number({"max": np.max, "min": np.min, "mean": np.mean}[stat](v))


def _dig(tree, parts):
    for part in parts:
        if not isinstance(tree, dict) or part not in tree:
            return None
        tree = tree[part]
    return tree


def _number(value):
    if isinstance(value, bool) or value is None:
        return None if value is None else int(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return None


def read_summary(run_dir: Path) -> dict | None:
    """``summary.json`` of a run directory, or None."""
    path = Path(run_dir) / "summary.json"
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None
