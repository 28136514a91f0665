"""Running a study's runs on Dask (``dask.distributed``): a local cluster by default, or an existing one.

The scheduler is Dask's: each run to do is one task (:func:`execute_run`), submitted with
:meth:`distributed.Client.submit`; nothing here schedules or pools processes. Where the runs go:

- by default a :class:`distributed.LocalCluster` of worker *processes*, one task at a time each
  (``threads_per_worker=1``), as many as the cores allow: ``workers x threads_per_run <= cores``;
- ``scheduler`` (an address, ``tcp://host:8786``) or ``scheduler_file`` (the JSON file a scheduler writes):
  an existing cluster (``docs/studies.md``: starting one on Slurm or PBS with dask-jobqueue);
- ``client``: a :class:`distributed.Client` the caller made (tests, notebooks).

Each run sets its Numba threads itself (``threads_per_run``, :func:`rbcsph.jit.set_threads`, in the
worker's thread that runs it), so that runs side by side do not take more cores than they were given; one
process runs one simulation at a time (a lock), whatever its worker's thread count.

Nothing is lost:

- a run finished (``study_row.json`` in its folder, for the same resolved case) is never run again, so
  rerunning the study resumes it; a failed run is kept as failed (``retry_failed`` runs it again);
- a run interrupted (a killed worker, a study stopped with Ctrl-C) resumes from its last snapshot with the
  runner's own ``--resume`` (:func:`rbcsph.solver.runner.run_case` ``resume=True``), which continues bit for bit;
- a worker that dies mid-run loses its task to the scheduler, which gives it to another worker (Dask's
  resilience: ``distributed.scheduler.allowed-failures`` deaths, 3 by default, before the run is recorded as
  failed); that worker resumes the run from its snapshot;
- a run that fails (a blow-up, an error) is recorded with its error, and the study goes on.

A run inside a study is :func:`rbcsph.solver.runner.run_case` of the case ``rbcsph run BASE --set ...`` builds,
with its threads set, whether the study runs locally or on a cluster: the same code path as the run alone,
so the same result bit for bit (``tests/test_study.py``).
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import shutil
import socket
import threading
import time
import uuid
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from rbcsph.config.models import Case
from rbcsph.errors import InputError, RbcsphError

ROW_FILE = "study_row.json"
ATTEMPTS_FILE = "study_attempts.json"

#: One simulation at a time in a process: Numba's parallel loops are not to be entered from two threads.
_RUN_LOCK = threading.Lock()


@dataclass(frozen=True)
class RunSpec:
    """What a worker needs to do one run (pickled to it)."""

    name: str
    case: Case
    case_hash: str
    run_dir: str
    threads: int
    parameters: dict
    metrics: tuple[str, ...]
    reference: dict | None = None
    topic: str | None = None


def base_row(name: str, parameters: dict, status: str, error: str | None = None, run_dir: str = "") -> dict:
    return {"run": name, "status": status, **parameters, "metrics": {}, "wall_time_s": None,
            "t_reached_s": None, "resumed_from_step": None, "attempts": 0, "error": error, "dir": run_dir}


# --------------------------------------------------------------------------------------------------
# The worker's side: one run
# --------------------------------------------------------------------------------------------------
def execute_run(spec: RunSpec) -> dict:
    """Do one run of a study (or resume it) and return its row; the row is also written to the run's
    folder (``study_row.json``). Every error of the run is caught and recorded in the row."""
    with _RUN_LOCK:
        return _execute(spec)


def _execute(spec: RunSpec) -> dict:
    from rbcsph.solver.runner import run_case
    from rbcsph.study.metrics import compute_metrics, read_summary

    run_dir = Path(spec.run_dir)
    t0 = time.perf_counter()
    status, error, summary = "ok", None, None
    resume_step, attempts = None, 0
    try:
        resume_step = _prepare(run_dir, spec.case)
        attempts = _record_attempt(run_dir, resume_step)
        _announce(spec.topic, "started", spec.name)
        summary = run_case(spec.case, run_dir, resume=resume_step is not None, progress=False,
                           threads=spec.threads)
    except RbcsphError as exc:
        status, error = "failed", str(exc)
    except Exception as exc:  # a bug or the machine: recorded, and the study goes on
        status, error = "failed", f"{type(exc).__name__}: {exc}"
    wall = time.perf_counter() - t0
    summary = summary or read_summary(run_dir)
    row = base_row(spec.name, spec.parameters, status, error, str(run_dir))
    if status == "ok":
        try:
            row["metrics"] = compute_metrics(spec.metrics, run_dir, spec.case, summary, spec.reference)
        except Exception as exc:
            row["status"], row["error"] = "failed", f"metrics: {type(exc).__name__}: {exc}"
    run = (summary or {}).get("run", {})
    row.update(wall_time_s=wall, t_reached_s=run.get("t_end_s"), resumed_from_step=resume_step,
               attempts=attempts)
    if run_dir.is_dir():
        write_json(run_dir / ROW_FILE, {"case_hash": spec.case_hash, "row": row})
    _announce(spec.topic, "finished", spec.name)
    return row


def _prepare(run_dir: Path, case: Case) -> int | None:
    """The snapshot step to resume ``run_dir`` from, or None to start afresh (a folder with no readable
    snapshot is emptied). A folder holding another case's run is refused, not emptied."""
    from rbcsph.io import SnapshotFile
    from rbcsph.solver.runner import SNAPSHOTS, check_resume_case, stored_case

    if not run_dir.exists():
        return None
    (run_dir / ROW_FILE).unlink(missing_ok=True)
    try:
        stored = stored_case(run_dir)
        with SnapshotFile(run_dir / SNAPSHOTS, mode="r") as f:
            steps, times = f.steps(), f.times()
    except Exception:  # no snapshot, or one cut by a kill while it was written: nothing to resume from
        stored, steps, times = None, [], []
    if not steps:
        _empty(run_dir)
        return None
    check_resume_case(case, stored, run_dir)
    if times[-1] > case.solver.t_end + 0.5 * case.solver.dt:
        raise InputError(f"{run_dir} holds a run to t = {times[-1]:g} s, past solver.t_end = "
                         f"{case.solver.t_end:g} s; move it away to run the study")
    return int(steps[-1])


def _empty(run_dir: Path) -> None:
    for entry in run_dir.iterdir():
        if entry.name == ATTEMPTS_FILE:
            continue
        shutil.rmtree(entry) if entry.is_dir() else entry.unlink()


def _record_attempt(run_dir: Path, resume_step: int | None) -> int:
    """Append this attempt (host, process, time, the step it resumes from) to ``study_attempts.json``."""
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / ATTEMPTS_FILE
    try:
        attempts = json.loads(path.read_text())
    except (OSError, ValueError):
        attempts = []
    attempts.append({"host": socket.gethostname(), "pid": os.getpid(),
                     "started": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                     "resumed_from_step": resume_step})
    write_json(path, attempts)
    return len(attempts)


def _announce(topic: str | None, event: str, name: str) -> None:
    """Tell the study's client that a run started or finished (a Dask worker event; nothing outside one)."""
    if topic is None:
        return
    try:
        from distributed import get_worker

        get_worker().log_event(topic, {"event": event, "run": name})
    except Exception:
        pass


def write_json(path: Path, data: Any) -> None:
    """Write JSON whole or not at all (a temporary file renamed over the old one)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=1, default=_plain))
    os.replace(tmp, path)


def _plain(value):
    import numpy as np

    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON: {type(value).__name__}")


def read_row(run_dir: Path, case_hash: str | None) -> dict | None:
    """The row stored in ``run_dir`` for the case of digest ``case_hash``, or None."""
    try:
        data = json.loads((Path(run_dir) / ROW_FILE).read_text())
    except (OSError, ValueError):
        return None
    if data.get("case_hash") != case_hash:
        return None
    return data.get("row")


# --------------------------------------------------------------------------------------------------
# The client's side: where the runs go
# --------------------------------------------------------------------------------------------------
def available_cores() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def local_workers(workers: int | None, threads_per_run: int, runs: int) -> int:
    """The size of the local cluster: ``workers`` (checked: workers x threads_per_run <= cores), else as
    many as fit in the cores, never more than the runs to do."""
    cores = available_cores()
    if isinstance(threads_per_run, bool) or not isinstance(threads_per_run, int) or threads_per_run < 1:
        raise InputError(f"--threads-per-run = {threads_per_run!r}: must be an integer >= 1")
    if threads_per_run > cores:
        raise InputError(f"--threads-per-run = {threads_per_run}: more than the {cores} cores here")
    if workers is None:
        return max(1, min(cores // threads_per_run, runs))
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"--workers = {workers!r}: must be an integer >= 1")
    if workers * threads_per_run > cores:
        raise InputError(f"--workers {workers} x --threads-per-run {threads_per_run} = "
                         f"{workers * threads_per_run} threads: more than the {cores} cores here "
                         "(runs side by side would share cores); give fewer")
    return workers


@contextlib.contextmanager
def dask_client(client=None, scheduler: str | None = None, scheduler_file: str | os.PathLike | None = None,
                workers: int | None = None, threads_per_run: int = 1, runs: int = 1):
    """A Dask client: the caller's, one of an existing cluster, or of a new local cluster (closed after)."""
    if client is not None:
        yield client
        return
    from distributed import Client, LocalCluster

    if scheduler is not None and scheduler_file is not None:
        raise InputError("give --scheduler or --scheduler-file, not both")
    if scheduler is not None or scheduler_file is not None:
        if scheduler_file is not None and not Path(scheduler_file).is_file():
            raise InputError(f"--scheduler-file {scheduler_file}: no such file")
        try:
            c = Client(address=scheduler, scheduler_file=None if scheduler_file is None else str(scheduler_file),
                       timeout="30s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"cannot reach the Dask scheduler {scheduler or scheduler_file}: {exc}") from None
        with c:
            _warn_threads(c)
            yield c
        return
    n = local_workers(workers, threads_per_run, runs)
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as c:
        yield c


def _warn_threads(client) -> None:
    """One line when workers of an existing cluster have several Dask threads: their runs wait in line."""
    import warnings

    from rbcsph.errors import CaseWarning

    threads = {w.get("nthreads", 1) for w in client.scheduler_info().get("workers", {}).values()}
    if any(n > 1 for n in threads):
        warnings.warn(f"workers of the cluster have {max(threads)} Dask threads: each runs one simulation at a "
                      "time, the others wait; start them with --nthreads 1 (docs/studies.md)", CaseWarning)


def submit_runs(client, specs: list[RunSpec], on_row, on_event=None, poll: float = 0.2) -> None:
    """Submit one task per run and call ``on_row(spec, row)`` as each finishes (in the order they finish).
    A task Dask gave up on (its workers died ``allowed-failures`` times) is recorded as a failed row.
    ``on_event(event, name)`` hears "started" and "finished" from the workers."""
    topic = specs[0].topic if specs else None
    if topic is not None and on_event is not None:
        def handler(event):
            msg = event[1] if isinstance(event, tuple) and len(event) == 2 else event
            if isinstance(msg, dict):
                on_event(msg.get("event"), msg.get("run"))
        client.subscribe_topic(topic, handler)
    pending = {}
    try:
        for spec in specs:
            key = f"rbcsph-run-{spec.name}-{uuid.uuid4().hex[:8]}"
            pending[client.submit(execute_run, spec, key=key, pure=False, retries=1)] = spec
        while pending:
            for future in [f for f in pending if f.done()]:
                spec = pending.pop(future)
                try:
                    row = future.result()
                except Exception as exc:  # KilledWorker, or the task could not start at all
                    row = base_row(spec.name, spec.parameters, "failed", f"{type(exc).__name__}: {exc}",
                                   spec.run_dir)
                on_row(spec, row)
            if pending:
                time.sleep(poll)
    finally:
        for future in pending:
            future.cancel()
        if topic is not None and on_event is not None:
            with contextlib.suppress(Exception):
                client.unsubscribe_topic(topic)
