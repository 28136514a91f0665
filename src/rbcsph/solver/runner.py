"""Running a case with its output: ParaView series, HDF5 snapshots, time series, summary, figures.

:func:`run_case` drives a :class:`~rbcsph.solver.simulation.Simulation` and writes into ``out_dir``:

- ``particles.pvd`` + ``particles_NNNNNN.vtu``: ParaView time series (position, velocity, density, pressure,
  modified pressure, smoothing length, ...), every ``output.snapshot_every`` seconds;
- ``snapshots.h5``: the same instants, with every array needed to resume (``--resume``);
- ``timeseries.csv``: every ``output.timeseries_every`` seconds (columns depend on the case kind; with
  ``output.energy``, the energy budget of :mod:`rbcsph.diagnostics.energy`, drawn in ``energy.png``; with the
  adaptive step, ``dt``: the step that ended at the row's time, 0 at t = 0);
- ``probes.csv``: the case's gauges and pressure probes every ``probes.every`` seconds, when it has any
  (see :mod:`rbcsph.diagnostics.probes`);
- ``summary.json``: inputs (every key, resolved), the recipe and which of its keys came from it, the case's
  warnings, steps, wall time, particle-steps per second, the case's checks and, when it has probes, each
  probe's statistics (``probes``: peak, time of peak, impulse, 5 and 10 ms moving averages; see
  :func:`rbcsph.analysis.probes.pressure_summary`), and the share of isolated particles (``isolated_share``:
  fewer than 5 others within 2.4 initial spacings, :mod:`rbcsph.diagnostics.isolated`; at the end, and its
  largest over the snapshots with its time), the steps' dt (smallest, median, largest over this run's steps)
  and, with the adaptive step, how many steps each limit set;
- the figures of the case kind (see :mod:`rbcsph.cases.analysis`).

The schedule: with the fixed step (``solver.time_step = "fixed"``) each output comes every round(interval /
dt) steps; with the adaptive one at every multiple of its interval, on which the steps land
(:meth:`Simulation.run` ``stops``), and the run ends exactly at t_end. A resumed adaptive run starts from the
last snapshot on the schedule (not from an end state written off it, which the run in one go did not stop
at), so that it takes the same steps as the run in one go.

A NaN or a blow-up stops the run with a :class:`~rbcsph.errors.SimulationError` naming the step, the time and
the particle; the snapshots already written (the last good state) stay, and ``summary.json`` records the
error.
"""

from __future__ import annotations

import json
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

from rbcsph import __version__
from rbcsph.config.case_files import case_warnings, check_step_counts, recipe_provenance
from rbcsph.cases.analysis import analysis_for
from rbcsph.config.models import Case
from rbcsph.diagnostics.isolated import isolated_share, isolated_summary
from rbcsph.diagnostics.energy import (ENERGY_COMMENTS, EnergyBudget, energy_columns, energy_summary, plot_energy,
                                       typical_step)
from rbcsph.errors import InputError, RbcsphError
from rbcsph.io import ParaViewSeries, SnapshotFile, TimeSeriesWriter, write_walls_vtk
from rbcsph.io.jsonfile import jsonable
from rbcsph.jit import set_threads
from rbcsph.diagnostics.probes import ProbeSampler
from rbcsph.solver.simulation import Simulation
from rbcsph.solver.time_step import STOP_TOLERANCE, next_stop, reached

SUMMARY = "summary.json"
SNAPSHOTS = "snapshots.h5"
TIMESERIES = "timeseries.csv"
PROBES = "probes.csv"


def _every(interval: float, dt: float) -> int:
    return max(1, int(round(interval / dt)))


@dataclass
class Recorder:
    """Writes a running simulation's output at its scheduled steps (a callback of :meth:`Simulation.run`)."""

    sim: Simulation
    out_dir: Path
    resume: bool = False
    resume_step: int = -1  # the snapshot step a resumed run starts from (already on disk)
    series: ParaViewSeries | None = None
    snapshots: SnapshotFile | None = None
    timeseries: TimeSeriesWriter | None = None
    rows: list[dict] = field(default_factory=list)
    probes: TimeSeriesWriter | None = None
    wall_series: ParaViewSeries | None = None
    energy: EnergyBudget | None = None
    isolated: list[tuple[float, float]] = field(default_factory=list)  # (t, share) at each snapshot
    #: the adaptive step: each output's interval [s] and the next time it is due (fixed: the step counts)
    intervals: dict[str, float] = field(default_factory=dict)
    due: dict[str, float] = field(default_factory=dict)
    last_snapshot_step: int = -1

    def __post_init__(self):
        case = self.sim.case
        self.analysis = analysis_for(case)
        self.snap_every = _every(case.output.snapshot_every, self.sim.dt)
        self.ts_every = _every(case.output.timeseries_every, self.sim.dt)
        t0 = self.sim.time
        self.intervals = {"snapshot": case.output.snapshot_every, "timeseries": case.output.timeseries_every}
        if case.output.vtk:
            self.series = ParaViewSeries(self.out_dir, append=self.resume,
                                         restart_time=t0 if self.resume else None)
            if self.sim.wall_motion is not None:  # the walls move: a series of their own (walls.pvd)
                self.wall_series = ParaViewSeries(self.out_dir, name="walls", append=self.resume,
                                                  restart_time=t0 if self.resume else None)
        if case.output.hdf5 or self.resume:
            self.snapshots = SnapshotFile(self.out_dir / SNAPSHOTS, mode="a" if self.resume else "w")
            if not self.resume:
                self.snapshots.write_metadata({"case": case.model_dump(mode="json"), "version": __version__})
        columns = self.analysis.columns()
        comments = self.analysis.column_comments()
        if case.output.energy:  # the energy budget (rbcsph.diagnostics.energy): its columns, and its stages in the step
            every = case.output.energy_every or case.output.timeseries_every
            self.energy = EnergyBudget(self.sim, _every(every, self._typical_dt())).attach(self.sim)
            self.intervals["energy"] = every
            columns = columns + energy_columns()
            comments = comments + ENERGY_COMMENTS
        if self.sim.adaptive:
            columns = columns + ["dt"]
            comments = comments + ["dt: the step that ended at t [s] (adaptive step; 0 at t = 0)"]
        self.timeseries = TimeSeriesWriter(self.out_dir / TIMESERIES, columns, append=self.resume,
                                           resume_time=t0 if self.resume else None, comments=comments)
        self.probe_sampler = ProbeSampler(case)
        self.probe_every = _every(case.probes.every, self.sim.dt)
        if len(self.probe_sampler):
            self.intervals["probes"] = case.probes.every
            self.probes = TimeSeriesWriter(self.out_dir / PROBES, self.probe_sampler.columns(),
                                           append=self.resume, resume_time=t0 if self.resume else None,
                                           comments=self.probe_sampler.column_comments())
        if self.resume:
            from rbcsph.io import read_timeseries
            data = read_timeseries(self.out_dir / TIMESERIES)
            n = len(data.get("t", []))
            self.rows = [{k: data[k][i] for k in columns} for i in range(n)]
            if self.energy is not None and self.rows:
                self.energy.restore(self.rows[-1])
            if self.snapshots is not None:  # the shares of the snapshots kept from before
                for step in self.snapshots.steps():
                    attrs = self.snapshots.snapshot_attrs(step)
                    if "isolated_share" in attrs:
                        self.isolated.append((attrs["time"], attrs["isolated_share"]))
            if self.series is not None:  # the series keeps entries before t0 only: write t0 again
                fields = self.sim.fields()
                self.series.write(t0, fields.pop("position"), fields)
                self._write_walls(self.sim)
        else:
            t = self.sim.case.tank
            write_walls_vtk(self.out_dir / "tank.vtu", t.origin, tuple(o + s for o, s in zip(t.origin, t.size)),
                            self.sim.boxes if len(self.sim.boxes) else None)
            self(self.sim)  # the initial state

    def _typical_dt(self) -> float:
        """The step the energy budget counts its sampling in (:func:`rbcsph.diagnostics.energy.typical_step`)."""
        return typical_step(self.sim)

    @property
    def stops(self) -> tuple[float, ...]:
        """The outputs' intervals, on whose multiples the adaptive steps land (:meth:`Simulation.run`; an
        interval of 0, every step, is none)."""
        return tuple(every for every in self.intervals.values() if every > 0)

    def _due(self, name: str, t: float) -> bool:
        """The adaptive step: whether output ``name`` is due at ``t`` (then its next time is set)."""
        tol = self.sim.stop_tolerance
        if self.intervals[name] <= 0:  # every step
            return True
        if name not in self.due:  # the first call: t = 0, or after a resume the first step past t0
            self.due[name] = next_stop(self.sim.time, self.intervals[name], tol) if self.resume else 0.0
        if not reached(t, self.due[name], tol):
            return False
        self.due[name] = next_stop(t, self.intervals[name], tol)
        return True

    def __call__(self, sim: Simulation) -> None:
        if sim.adaptive:
            self._adaptive_call(sim)
            return
        step = sim.step_count
        if step % self.ts_every == 0 and not (self.resume and self.rows and step * sim.dt <= self.rows[-1]["t"] + 1e-12):
            row = self.analysis.sample(sim)
            if self.energy is not None:
                row.update(self.energy.row(sim))
            self.rows.append(row)
            self.timeseries.write_row(row)
        if self.probes is not None and step % self.probe_every == 0:  # before the snapshot, as the time series
            self.probes.write_row(self.probe_sampler.sample(sim))
        if step % self.snap_every == 0 and not (self.resume and step == self.resume_step):
            self.write_snapshot(sim)

    def _adaptive_call(self, sim: Simulation) -> None:
        """The outputs due at the present time (the adaptive step, which lands on them)."""
        t = sim.time
        if self._due("timeseries", t):
            row = self.analysis.sample(sim)
            if self.energy is not None:
                row.update(self.energy.row(sim))
            row["dt"] = sim.dt_taken[-1] if sim.dt_taken else 0.0
            self.rows.append(row)
            self.timeseries.write_row(row)
        if self.probes is not None and self._due("probes", t):
            self.probes.write_row(self.probe_sampler.sample(sim))
        if self._due("snapshot", t):
            self.write_snapshot(sim)

    def write_snapshot(self, sim: Simulation) -> None:
        self.last_snapshot_step = sim.step_count
        share = isolated_share(sim.state.pos, sim.const.spacing)
        self.isolated.append((sim.time, share))
        fields = sim.fields()
        if self.series is not None:
            pos = fields.pop("position")
            self.series.write(sim.time, pos, fields)
        self._write_walls(sim)
        if self.snapshots is not None:
            arrays = sim.snapshot_arrays()
            self.snapshots.write_snapshot(sim.step_count, sim.time, arrays, attrs={"isolated_share": share})

    def _write_walls(self, sim: Simulation) -> None:
        """Moving walls: the tank, boxes and extra planes where they are now, into ``walls.pvd``."""
        if self.wall_series is not None:
            extra = sim.planes[len(sim.planes) - len(sim.case.planes):]
            motion = sim.wall_motion
            turned = motion.box_corners(sim.time) if motion.boxes_rotate else None  # (sim.boxes: bounding boxes)
            self.wall_series.write_walls(sim.time, motion.tank_corners(sim.time), sim.boxes, extra,
                                         plane_size=float(max(sim.case.tank.size)), box_corners=turned)

    def close(self) -> None:
        for f in (self.series, self.wall_series, self.snapshots, self.timeseries, self.probes):
            if f is not None:
                f.close()


def _progress_bar(sim: Simulation, n_end: int, enabled: bool, t_end: float | None = None):
    """A rich progress bar with the time left; returns (callback, context manager). With the adaptive step
    (``t_end`` given) the bar counts simulated time, not steps."""
    from contextlib import nullcontext

    if not enabled:
        return None, nullcontext()
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TaskProgressColumn, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)

    count = MofNCompleteColumn() if t_end is None else TaskProgressColumn()
    progress = Progress(TextColumn("[bold]{task.description}"), BarColumn(), count,
                        TextColumn("t = {task.fields[t]:.4f} s"), TimeElapsedColumn(), TextColumn("left"),
                        TimeRemainingColumn())
    if t_end is None:
        task = progress.add_task(sim.case.name, total=n_end, completed=sim.step_count, t=sim.time)
    else:
        task = progress.add_task(sim.case.name, total=t_end, completed=sim.time, t=sim.time)

    def update(s: Simulation) -> None:
        if s.step_count % 20 == 0 or s.step_count == n_end:
            progress.update(task, completed=s.step_count if t_end is None else s.time, t=s.time)

    return update, progress


def run_case(case: Case, out_dir: str | Path, *, t_end: float | None = None, resume: bool = False,
             progress: bool = True, threads: int | None = None,
             callbacks: Iterable[Callable[[Simulation], None]] = (), figures: bool | None = None) -> dict:
    """Run ``case`` (or resume it from ``out_dir``) and write its output; return the summary dict."""
    out_dir = Path(out_dir)
    if t_end is not None:  # the case's own t_end was checked with the case
        check_step_counts(case, t_end)
    n_threads = set_threads(threads)
    t_start = time.perf_counter()
    sim, resume_step = _set_up(case, out_dir, resume)
    out_dir.mkdir(parents=True, exist_ok=True)  # only once the case is set up: a refused one leaves nothing
    t_end = case.solver.t_end if t_end is None else t_end
    n_end = int(round(t_end / sim.dt))
    recorder = Recorder(sim, out_dir, resume=resume, resume_step=resume_step)
    t_setup = time.perf_counter() - t_start
    update, bar = _progress_bar(sim, n_end, progress, t_end if sim.adaptive else None)
    steps_before = sim.step_count
    t_loop = time.perf_counter()
    error = _run(sim, recorder, t_end, [recorder, *callbacks, *([update] if update else [])], bar)
    wall = time.perf_counter() - t_loop
    timing = {"threads": n_threads, "setup_s": t_setup, "wall_time_s": wall}
    summary = _summary(case, sim, recorder, out_dir, resume_step if resume else None,
                       sim.step_count - steps_before, timing, error)
    _add_statistics(summary, case, recorder, out_dir)
    if error is None:
        _add_checks_and_figures(summary, case, sim, recorder, out_dir, figures)
    (out_dir / SUMMARY).write_text(json.dumps(jsonable(summary), indent=2))
    if error is not None:
        from rbcsph.errors import SimulationError
        raise SimulationError(f"{error} (the last good snapshot is kept in {out_dir})")
    return summary


def _set_up(case: Case, out_dir: Path, resume: bool) -> tuple[Simulation, int]:
    """The simulation: set up from ``case``, or resumed from ``out_dir`` (its stored case checked against
    ``case`` first); and the step it resumes from (-1: a fresh run)."""
    if resume:
        check_resume_case(case, stored_case(out_dir), out_dir)
        return _load_for_resume(case, out_dir)
    return Simulation.from_case(case), -1


def _run(sim: Simulation, recorder: Recorder, t_end: float, callbacks: list, bar) -> str | None:
    """Step ``sim`` to ``t_end`` and write the end state if it is off the snapshot schedule; the recorder
    closed in any case. Returns the error that stopped the run, or None."""
    error = None
    try:
        with bar:
            sim.run(t_end=t_end, callbacks=callbacks, stops=recorder.stops)
        if sim.adaptive:
            off_schedule = recorder.last_snapshot_step != sim.step_count
        else:
            off_schedule = sim.step_count % recorder.snap_every != 0
        if off_schedule:  # the end state, when it is off the schedule
            recorder.write_snapshot(sim)
    except RbcsphError as exc:
        error = str(exc)
    finally:
        recorder.close()
    return error


def _summary(case: Case, sim: Simulation, recorder: Recorder, out_dir: Path, resumed_from: int | None,
             steps: int, timing: dict, error: str | None) -> dict:
    """The summary of the run: the case and its recipe, the derived constants, the run's steps and times
    (``timing``: threads, set-up and loop wall time), the isolated particles' share, the error."""
    wall = timing["wall_time_s"]
    steps_dt = sim.dt_taken if sim.adaptive else [sim.dt] * min(steps, 1)
    return {
        "case": case.name, "kind": case.kind, "version": __version__, "inputs": case.model_dump(mode="json"),
        "recipe": recipe_provenance(case), "warnings": case_warnings(case),
        "derived": {"particles": sim.state.n, "spacing_m": sim.const.spacing, "h0_m": sim.const.h0,
                    "radius_m": sim.const.radius, "c0_m_per_s": sim.const.c0, "tait_B_Pa": sim.const.b,
                    "dt_stability_limit_s": sim.const.dt_limit},
        "run": {"t_end_s": sim.time, "steps": sim.step_count, "steps_this_run": steps,
                "resumed_from_step": resumed_from, "threads": timing["threads"],
                "setup_s": timing["setup_s"], "wall_time_s": wall,
                "particle_steps_per_s": sim.state.n * steps / wall if wall > 0 and steps else None,
                "neighbour_builds": sim.neighbours.n_builds, "phase_times_s": sim.timers.as_dict(),
                "time_step": case.solver.time_step,
                "dt_min_s": min(steps_dt) if steps_dt else None,
                "dt_median_s": float(statistics.median(steps_dt)) if steps_dt else None,
                "dt_max_s": max(steps_dt) if steps_dt else None,
                **({"dt_set_by": dict(sim.bound_by)} if sim.adaptive else {})},
        "isolated_share": isolated_summary(recorder.isolated),
        "error": error,
        "probes_csv": str(out_dir / PROBES) if recorder.probes is not None else None,
    }


def _add_statistics(summary: dict, case: Case, recorder: Recorder, out_dir: Path) -> None:
    """The energy budget's summary, and each probe's peak, impulse and moving averages
    (:mod:`rbcsph.analysis.probes`); a failure of the probes' statistics is kept as ``probes_error``."""
    if recorder.energy is not None:
        summary["energy"] = energy_summary(recorder.rows)
    if recorder.probes is not None:  # peak, impulse, moving averages of each probe (rbcsph.analysis.probes)
        from rbcsph.analysis.probes import probes_summary
        try:
            summary["probes"] = probes_summary(case, out_dir / PROBES)
        except Exception as exc:  # the statistics failing must not lose the summary of a run
            summary["probes_error"] = f"{type(exc).__name__}: {exc}"


def _add_checks_and_figures(summary: dict, case: Case, sim: Simulation, recorder: Recorder, out_dir: Path,
                            figures: bool | None) -> None:
    """A finished run: the energy figure and the case's own checks and figures (:mod:`rbcsph.cases.analysis`);
    a figure that fails is kept as ``figures_error`` and the checks made without figures."""
    do_figures = case.output.figures if figures is None else figures
    if recorder.energy is not None and do_figures and len(recorder.rows) > 1:
        try:
            plot_energy(recorder.rows, out_dir / "energy.png")
        except Exception as exc:  # a figure failing must not lose the summary of a finished run
            summary["figures_error"] = f"{type(exc).__name__}: {exc}"
    try:
        summary["checks"] = recorder.analysis.finish(sim, recorder.rows, out_dir, figures=do_figures)
    except Exception as exc:  # a figure failing must not lose the summary of a finished run
        summary["figures_error"] = f"{type(exc).__name__}: {exc}"
        summary["checks"] = recorder.analysis.finish(sim, recorder.rows, out_dir, figures=False)


def _load_for_resume(case: Case, out_dir: Path) -> tuple[Simulation, int]:
    """The run from the last snapshot in ``out_dir`` (the adaptive step: the last one on the snapshot
    schedule; module docstring), the later ones deleted; and its step."""
    path = out_dir / SNAPSHOTS
    if not path.exists():
        raise InputError(f"--resume {out_dir}: no {SNAPSHOTS} there to resume from")
    with SnapshotFile(path, mode="r") as f:
        if not f.steps():
            raise InputError(f"--resume {out_dir}: {SNAPSHOTS} holds no snapshot")
        chosen = _scheduled_snapshot(case, f) if case.solver.time_step == "adaptive" else None
        step, t, arrays = f.read_snapshot(chosen)
    with SnapshotFile(path, mode="a") as f:
        f.truncate_after(step)
    return Simulation.from_snapshot(case, step, arrays, time=t), step


def _scheduled_snapshot(case: Case, snapshots: SnapshotFile) -> int:
    """The step of the last snapshot at a multiple of ``output.snapshot_every`` (t = 0 is one)."""
    every = case.output.snapshot_every
    tol = STOP_TOLERANCE * case.solver.dt
    on = [step for step, t in zip(snapshots.steps(), snapshots.times())
          if abs(t - round(t / every) * every) <= tol]
    return on[-1] if on else snapshots.steps()[0]


def _flatten(value, prefix: str = "") -> dict:
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    if isinstance(value, (list, tuple)) and value and isinstance(value[0], dict):
        out = {}
        for i, v in enumerate(value):
            out.update(_flatten(v, f"{prefix}[{i}]"))
        return out
    return {prefix: value}


def check_resume_case(case: Case, stored: Case, out_dir) -> None:
    """Refuse to resume with a case that differs from the stored one in anything but ``solver.t_end``. The
    resolved values are compared, not ``solver.recipe``, the name of three of them (a run made before the key
    existed stored the values only)."""
    given = _flatten(case.model_dump(mode="json"))
    kept = _flatten(stored.model_dump(mode="json"))
    for key in sorted(set(given) | set(kept)):
        if key in ("solver.t_end", "solver.recipe") or given.get(key) == kept.get(key):
            continue
        raise InputError(f"--resume {out_dir}: the run was made with {key} = {kept.get(key)!r}, not "
                         f"{given.get(key)!r}; give the same case and options (only --t-end may change)")


def stored_case(out_dir: str | Path) -> Case:
    """The case a run directory was made with (from ``snapshots.h5``), for ``--resume``."""
    path = Path(out_dir) / SNAPSHOTS
    if not path.exists():
        raise InputError(f"--resume {out_dir}: no {SNAPSHOTS} there to resume from")
    with SnapshotFile(path, mode="r") as f:
        meta = f.read_metadata()
    return Case.model_validate(meta["case"])

