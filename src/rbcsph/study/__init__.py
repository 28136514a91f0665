"""Parameter studies: many runs of one case with different overrides, on Dask (``rbcsph study``).

::

    import rbcsph.study as study

    plan = study.plan_study(study.load_study("paper-future-work"))    # checked before anything runs
    result = study.run_study(plan)                                     # a local Dask cluster
    result = study.run_study(plan, scheduler="tcp://10.0.0.1:8786")    # an existing one
    print(result.table)                                                # OUT/study.csv

- :mod:`rbcsph.study.config`: the study file (TOML: a base case, a grid and/or listed runs, metrics, out);
- :mod:`rbcsph.study.plan`: the runs, every override checked with the parser of ``--set``;
- :mod:`rbcsph.study.execute`: the runs as Dask tasks; resuming, retries, Numba threads per run;
- :mod:`rbcsph.study.metrics`: each run's metrics from its outputs;
- :mod:`rbcsph.study.results`: ``study.csv`` and the figures.

The output folder holds ``study.csv``, ``figures/`` and ``runs/NAME/``, one folder per run with its usual
outputs (``rbcsph run``'s), its ``study_row.json`` (its row, once done) and ``study_attempts.json``.
"""

from __future__ import annotations

import os
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from rbcsph.study.config import StudyFile, builtin_studies, load_study, study_from_dict
from rbcsph.study.execute import RunSpec, base_row, dask_client, read_row, submit_runs
from rbcsph.study.plan import Plan, PlannedRun, plan_study
from rbcsph.study.results import TABLE, plot_study, read_table, write_table

__all__ = ["StudyFile", "Plan", "PlannedRun", "StudyResult", "builtin_studies", "load_study", "study_from_dict",
           "plan_study", "run_study", "read_table"]


@dataclass
class StudyResult:
    """What a study did: its plan, one row per run (in the plan's order), how many runs it submitted to
    Dask this time (0: everything was done already), the table and the figures it wrote."""

    plan: Plan
    rows: list[dict]
    submitted: int
    table: Path
    figures: list[Path] = field(default_factory=list)

    def count(self, status: str) -> int:
        return sum(1 for r in self.rows if r["status"] == status)


def run_study(study: Plan | StudyFile | str | os.PathLike, *, out: str | Path | None = None, client=None,
              scheduler: str | None = None, scheduler_file: str | os.PathLike | None = None,
              workers: int | None = None, threads_per_run: int = 1, retry_failed: bool = False,
              figures: bool = True, on_update=None) -> StudyResult:
    """Run every run of ``study`` not done yet, on Dask, and write ``study.csv`` and the figures.

    ``study``: a :class:`Plan`, a :class:`StudyFile`, or a study's name or file. ``client`` /
    ``scheduler`` / ``scheduler_file``: where the runs go (default: a local cluster of ``workers`` processes,
    ``workers x threads_per_run <= cores``; :mod:`rbcsph.study.execute`). ``retry_failed`` runs failed
    runs again (from their last snapshot). ``on_update(rows, running)`` is called as runs start and finish
    (the command line's progress display).
    """
    plan = _plan(study, out)
    plan.out_dir.mkdir(parents=True, exist_ok=True)
    topic = f"rbcsph-study-{uuid.uuid4().hex[:12]}"
    rows, todo = _rows_and_todo(plan, retry_failed, threads_per_run, topic)
    progress = _Progress(plan, rows, plan.out_dir / TABLE, on_update)
    progress.update()
    if todo:
        with dask_client(client, scheduler, scheduler_file, workers, threads_per_run, len(todo)) as c:
            submit_runs(c, todo, progress.on_row, progress.on_event)
    drawn = plot_study(progress.ordered(), plan.parameters, plan.metrics, plan.out_dir / "figures",
                       plan.grid_keys) if figures else []
    return StudyResult(plan, progress.ordered(), len(todo), progress.table, drawn)


def _plan(study: Plan | StudyFile | str | os.PathLike, out: str | Path | None) -> Plan:
    """``study`` as a plan, into ``out`` if given (a plan given with ``out`` is planned again there)."""
    if isinstance(study, Plan):
        return study if out is None else plan_study(study.study, out)
    return plan_study(study if isinstance(study, StudyFile) else load_study(study), out)


def _rows_and_todo(plan: Plan, retry_failed: bool, threads_per_run: int,
                   topic: str) -> tuple[dict[str, dict], list[RunSpec]]:
    """Each run's row as it stands (invalid, stored, or pending) and the runs to submit: those not done,
    and the failed ones with ``retry_failed``; a pending run's folder is checked first
    (:func:`_check_folder`)."""
    rows: dict[str, dict] = {}
    todo: list[RunSpec] = []
    for run in plan.runs:
        run_dir = plan.run_dir(run)
        if run.case is None:
            rows[run.name] = base_row(run.name, run.parameters, "invalid", run.error)
            continue
        stored = read_row(run_dir, run.case_hash)
        if stored is not None and (stored["status"] == "ok" or not retry_failed):
            rows[run.name] = stored
            continue
        _check_folder(run_dir, run)
        rows[run.name] = base_row(run.name, run.parameters, "pending", None, str(run_dir))
        todo.append(RunSpec(run.name, run.case, run.case_hash, str(run_dir), threads_per_run, run.parameters,
                            plan.metrics, plan.reference, topic))
    return rows, todo


class _Progress:
    """The rows as the runs start and finish: ``study.csv`` rewritten at each row, ``on_update(rows,
    running)`` called at each row and each event."""

    def __init__(self, plan: Plan, rows: dict[str, dict], table: Path, on_update):
        self.plan, self.rows, self.table, self.on_update = plan, rows, table, on_update
        self.running: set[str] = set()

    def ordered(self) -> list[dict]:
        """The rows in the plan's order."""
        return [self.rows[r.name] for r in self.plan.runs]

    def update(self) -> None:
        """Rewrite the table and tell ``on_update``."""
        write_table(self.table, self.ordered(), self.plan.parameters, self.plan.metrics)
        if self.on_update is not None:
            self.on_update(self.ordered(), set(self.running))

    def on_row(self, spec: RunSpec, row: dict) -> None:
        """A run's row came back."""
        self.rows[spec.name] = row
        self.running.discard(spec.name)
        self.update()

    def on_event(self, event: str, name: str) -> None:
        """A run started or finished."""
        if event == "started" and self.rows.get(name, {}).get("status") == "pending":
            self.running.add(name)
        elif event == "finished":
            self.running.discard(name)
        if self.on_update is not None:
            self.on_update(self.ordered(), set(self.running))


def _check_folder(run_dir: Path, run: PlannedRun) -> None:
    """Refuse, before anything runs, a run folder that holds another case's run (it is not overwritten)."""
    from rbcsph.errors import InputError, RbcsphError
    from rbcsph.solver.runner import check_resume_case, stored_case

    if not (run_dir / "snapshots.h5").exists():
        return
    try:
        stored = stored_case(run_dir)
    except (RbcsphError, OSError, KeyError, ValueError):
        return  # unreadable: the run starts afresh
    try:
        check_resume_case(run.case, stored, run_dir)
    except InputError as exc:
        raise InputError(f"run {run.name}: {run_dir} holds another run: "
                         f"{str(exc).split(': ', 1)[1].split(';')[0]}; give another --out or move it away") from None
