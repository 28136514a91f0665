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
    if isinstance(study, Plan):
        plan = study if out is None else plan_study(study.study, out)
    else:
        plan = plan_study(study if isinstance(study, StudyFile) else load_study(study), out)
    plan.out_dir.mkdir(parents=True, exist_ok=True)
    table = plan.out_dir / TABLE
    topic = f"rbcsph-study-{uuid.uuid4().hex[:12]}"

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

    def ordered() -> list[dict]:
        return [rows[r.name] for r in plan.runs]

    running: set[str] = set()

    def update() -> None:
        write_table(table, ordered(), plan.parameters, plan.metrics)
        if on_update is not None:
            on_update(ordered(), set(running))

    def on_row(spec: RunSpec, row: dict) -> None:
        rows[spec.name] = row
        running.discard(spec.name)
        update()

    def on_event(event: str, name: str) -> None:
        if event == "started" and rows.get(name, {}).get("status") == "pending":
            running.add(name)
        elif event == "finished":
            running.discard(name)
        if on_update is not None:
            on_update(ordered(), set(running))

    update()
    if todo:
        with dask_client(client, scheduler, scheduler_file, workers, threads_per_run, len(todo)) as c:
            submit_runs(c, todo, on_row, on_event)
    drawn = plot_study(ordered(), plan.parameters, plan.metrics, plan.out_dir / "figures", plan.grid_keys) \
        if figures else []
    return StudyResult(plan, ordered(), len(todo), table, drawn)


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
