"""Parameter studies on Dask (``rbcsph study``, :mod:`rbcsph.study`), with tiny dam breaks.

The runs are the paper's dam break at 22.8 mm (5 x 10 x 10 = 500 particles) for 0.02-0.1 s of 1e-4 s
steps, on a :class:`distributed.LocalCluster` of two worker processes shared by the tests. What must hold:

- a 4-run grid gives 4 rows with their parameters and metrics, and a run inside the study equals the same
  case run alone (:func:`rbcsph.solver.runner.run_case` in this process) bit for bit;
- the same study run again submits nothing and touches no run;
- a worker killed mid-run: the scheduler gives the run to another worker, which resumes it from its last
  snapshot, and the result is still bit for bit the run alone;
- a run that fails (a collision bound broken at step 3) and one whose case is refused are rows with their
  errors; the other runs still run;
- a bad study file is refused with one line naming the key.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from distributed import Client, LocalCluster
from typer.testing import CliRunner

from rbcsph.config.case_files import load_case
from rbcsph.cli.main import app
from rbcsph.errors import InputError
from rbcsph.io import SnapshotFile, read_timeseries
from rbcsph.solver.runner import run_case
from rbcsph.study import plan_study, read_table, run_study, study_from_dict
from rbcsph.study.metrics import probe_error

TINY = ["fluid[0].spacing=0.0228", "solver.t_end=0.02", "output.vtk=false", "output.figures=false",
        "output.snapshot_every=0.005"]


def _final_state(run_dir: Path) -> dict:
    with SnapshotFile(Path(run_dir) / "snapshots.h5", mode="r") as f:
        step, t, arrays = f.read_snapshot()
    return {"step": step, "t": t, **arrays}


def _assert_same_run(a: Path, b: Path) -> None:
    sa, sb = _final_state(a), _final_state(b)
    assert sa.keys() == sb.keys()
    for key in sa:
        assert np.array_equal(sa[key], sb[key]), key
    ta, tb = read_timeseries(a / "timeseries.csv"), read_timeseries(b / "timeseries.csv")
    for key in ta:
        assert np.array_equal(ta[key], tb[key]), key


def _alone(tmp: Path, overrides, name: str) -> Path:
    """The case run alone, in this process, as ``rbcsph run dam-break-paper --set ...`` runs it."""
    out = tmp / name
    run_case(load_case("dam-break-paper", overrides), out, progress=False, threads=1)
    return out


@pytest.fixture(scope="module")
def alone(tmp_path_factory):
    """Direct runs (first, so that Numba's cache is warm before the workers start)."""
    tmp = tmp_path_factory.mktemp("alone")
    return {"short": _alone(tmp, TINY, "short"),
            "long": _alone(tmp, [*TINY, "solver.t_end=0.1", "output.snapshot_every=0.01",
                                 "output.timeseries_every=0.002"], "long")}


@pytest.fixture(scope="module")
def client(alone):
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.CRITICAL) as cluster, Client(cluster) as c:
        yield c


def _study(tmp_path: Path, **keys):
    return study_from_dict({"name": "t", "case": "dam-break-paper", "set": TINY, **keys}, source=tmp_path)


@pytest.mark.slow
def test_four_runs_match_the_run_alone_and_a_rerun_does_nothing(tmp_path, client, alone):
    study = _study(tmp_path, grid={"solver.cr": [0.5, 1.0], "solver.artificial_viscosity.alpha": [0.04, 0.1]})
    out = tmp_path / "out"
    result = run_study(plan_study(study, out), client=client)
    assert result.submitted == 4
    assert [r["status"] for r in result.rows] == ["ok"] * 4, [r["error"] for r in result.rows]
    table = read_table(out / "study.csv")
    assert [(float(r["solver.cr"]), float(r["solver.artificial_viscosity.alpha"])) for r in table] == \
        [(0.5, 0.04), (0.5, 0.1), (1.0, 0.04), (1.0, 0.1)]
    for row in table:
        assert float(row["max_speed_m_per_s"]) > 0 and int(row["particles_lost"]) == 0
        assert float(row["t_reached_s"]) == pytest.approx(0.02) and float(row["wall_time_s"]) > 0
    assert (out / "figures" / "max_speed_m_per_s_heatmap.png").exists()
    summary = json.loads((out / "runs" / "cr-0.5_alpha-0.1" / "summary.json").read_text())
    assert summary["run"]["threads"] == 1  # the Numba threads of the run, set in the worker
    # cr = 1, alpha = 0.04 are the paper's values: this run is the base case run alone, bit for bit
    _assert_same_run(out / "runs" / "cr-1.0_alpha-0.04", alone["short"])

    stamps = {p: p.stat().st_mtime_ns for p in out.glob("runs/*/*")}
    again = run_study(plan_study(study, out), client=None)  # no cluster is started when nothing is to do
    assert again.submitted == 0
    assert again.rows == result.rows
    assert {p: p.stat().st_mtime_ns for p in out.glob("runs/*/*")} == stamps


def test_failed_and_invalid_runs_are_rows_and_the_study_goes_on(tmp_path, client):
    study = _study(tmp_path, runs=[{"set": ["solver.max_collision_passes=1"]},
                                   {"name": "bad", "set": ["solver.cr=1.5"]},
                                   {"name": "good", "set": ["solver.cr=0.8"]}])
    out = tmp_path / "out"
    result = run_study(plan_study(study, out), client=client)
    rows = {r["run"]: r for r in read_table(out / "study.csv")}
    assert list(rows) == ["max_collision_passes-1", "bad", "good"]
    assert rows["max_collision_passes-1"]["status"] == "failed"
    assert "more than 1 collision passes in step 3" in rows["max_collision_passes-1"]["error"]
    assert rows["bad"]["status"] == "invalid" and "solver.cr = 1.5: must be <= 1" in rows["bad"]["error"]
    assert rows["good"]["status"] == "ok" and rows["good"]["error"] == ""
    assert result.submitted == 2
    # a failed run is kept as failed; --retry-failed runs it again
    assert run_study(plan_study(study, out), client=client).submitted == 0
    assert run_study(plan_study(study, out), client=client, retry_failed=True).submitted == 1


def test_a_worker_killed_mid_run_and_the_run_resumes_elsewhere(tmp_path, client, alone):
    long = ["solver.t_end=0.1", "output.snapshot_every=0.01", "output.timeseries_every=0.002"]
    study = _study(tmp_path, runs=[{"name": "long", "set": long}])
    out = tmp_path / "out"
    run_dir = out / "runs" / "long"
    killed = []

    def kill_mid_run():
        """Kill the worker once the run is past t = 0.024 s: between the snapshots of 0.02 and 0.03 s."""
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                t = read_timeseries(run_dir / "timeseries.csv")["t"]
                if len(t) and t[-1] >= 0.024:
                    pid = json.loads((run_dir / "study_attempts.json").read_text())[0]["pid"]
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
                    return
            except (OSError, ValueError, KeyError, InputError):
                pass
            time.sleep(0.01)

    killer = threading.Thread(target=kill_mid_run)
    killer.start()
    result = run_study(plan_study(study, out), client=client)
    killer.join()
    assert killed, "the run finished before it could be killed"
    (row,) = result.rows
    assert row["status"] == "ok", row["error"]
    attempts = json.loads((run_dir / "study_attempts.json").read_text())
    assert len(attempts) == 2 and attempts[1]["pid"] != killed[0]
    # killed past t = 0.024 s: resumed from the snapshot of 0.02 s (or a later one, on a slow machine)
    assert row["resumed_from_step"] >= 200 and row["resumed_from_step"] % 100 == 0
    _assert_same_run(run_dir, alone["long"])


@pytest.mark.parametrize("data, message", [
    ({"case": "dam-break-paper", "grid": {"solver.cr": [1.0]}, "outt": "x"}, "unknown key 'outt' (did you mean 'out'?)"),
    ({"case": "dam-break-paper", "grid": {"solver.crr": [1.0]}}, "grid.solver.crr: solver.crr=1.0: unknown key 'solver.crr'"),
    ({"case": "dam-break-paper", "grid": {"solver": {"cr": 0.5}}}, "grid.solver.cr = 0.5: must be an array"),
    ({"case": "dam-break-paper", "grid": {"solver.cr": []}}, "grid.solver.cr = []: needs at least one value"),
    ({"case": "dam-break-paper"}, "has no runs"),
    ({"case": "dam-brake", "grid": {"solver.cr": [1.0]}}, "case = \"dam-brake\": no built-in case"),
    ({"case": "dam-break-paper", "runs": [{"set": ["fluid[3].spacing=0.01"]}]}, "runs[0].set: fluid[3].spacing=0.01"),
    ({"case": "dam-break-paper", "runs": [{"set": ["solver.cr"]}]}, "runs[0].set: bad override 'solver.cr'"),
    ({"case": "dam-break-paper", "grid": {"solver.cr": [1.0]}, "metrics": ["frnt_rms_over_a"]},
     "unknown metric 'frnt_rms_over_a' (did you mean 'front_rms_over_a'?)"),
    ({"case": "hydrostatic", "grid": {"solver.cr": [1.0]}, "metrics": ["front_rms_over_a"]},
     "'front_rms_over_a' needs a case of kind dam-break"),
])
def test_a_bad_study_file_is_refused_with_one_line(tmp_path, data, message):
    with pytest.raises(InputError) as err:
        plan_study(study_from_dict({"name": "bad", **data}, source=tmp_path), tmp_path / "out")
    assert message in str(err.value) and "\n" not in str(err.value)
    assert not (tmp_path / "out").exists()


def test_the_command_refuses_a_bad_file_in_one_line_and_lists_the_shipped_study(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('case = "dam-break-paper"\n[grid]\n"solver.cf" = [0.0]\nworkers = 3\n')
    result = CliRunner().invoke(app, ["study", str(bad), "--dry-run"])
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == [
        "error: grid.workers = 3: must be an array of the values to run, e.g. [3] (in bad.toml)"]
    listed = CliRunner().invoke(app, ["study", "paper-future-work", "--dry-run", "--out", str(tmp_path / "o")])
    assert listed.exit_code == 0, listed.output
    assert "54 runs of dam-break-paper.toml" in listed.output
    assert "recipe-rbcsph_cr-1.0_cf-0.3_alpha-0.1: to do" in listed.output


def test_probe_error_against_a_reference_series():
    """Linear interpolation of the run's series at the reference times inside its span, dry samples out."""
    t = np.linspace(0.0, 1.0, 11)
    v = 2.0 * t
    assert probe_error(t, v, t, v) == (0.0, 0.0)
    t_ref = np.array([0.05, 0.5, 0.95, 1.5])  # 1.5 s is past the run: not used
    rms, largest = probe_error(t, v, t_ref, 2.0 * t_ref + np.array([0.1, -0.2, 0.2, 9.0]))
    assert rms == pytest.approx(np.sqrt((0.01 + 0.04 + 0.04) / 3)) and largest == pytest.approx(0.2)
    wet = np.where(t < 0.3, np.nan, v)  # dry until 0.3 s: the reference times next to NaN samples are left out
    rms, largest = probe_error(t, wet, t_ref, 2.0 * t_ref + 0.1)
    assert rms == pytest.approx(0.1) and largest == pytest.approx(0.1)
    assert probe_error(t, np.full_like(t, np.nan), t_ref, t_ref) == (None, None)
