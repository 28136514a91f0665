"""Whole-case tests of the 3-D dam break (paper 3.2), coarse enough for CI.

Theory/experiment: Martin & Moyce (1952), column of aspect ratio 2 (shipped in rbcsph/data). At 11.4 mm
spacing (4,000 particles) the front must advance within a band around the experiment up to t = 0.15 s;
no particle may leave the tank and the count must not change; the output files must be written and be
readable; an interrupted run resumed from its last snapshot must end exactly where the uninterrupted one
ends.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from rbcsph.analysis.dam_break import load_reference
from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.io import SnapshotFile, read_pvd, read_timeseries
from rbcsph.solver.runner import run_case

COARSE = 0.0114
pytestmark = pytest.mark.slow  # whole runs of 4,000 particles: 20-70 s each on one loaded core


def coarse_case(t_end: float, snapshot_every: float = 0.01):
    case = with_spacing(load_case("dam-break", [f"solver.t_end={t_end}",
                                                f"output.snapshot_every={snapshot_every}"]), COARSE)
    return case


@pytest.fixture(scope="module")
def coarse_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("dam_break")
    summary = run_case(coarse_case(0.15), out, progress=False, figures=True)
    return out, summary


def test_front_follows_experiment(coarse_run):
    """For t <= 0.15 s the front x(t) is not behind Martin & Moyce by more than 0.1 a (a = 0.114 m; the
    experiment's front is the slower: its gate and the bed's friction hold it, and the live free surface of
    the recipe runs up to 0.31 a ahead of it at 11.4 mm), and never ahead of the shallow-water front of a
    dam break on a dry bed, x = a + 2 sqrt(g H0) t with H0 = 2a (Ritter 1892), which no real column
    outruns."""
    out, summary = coarse_run
    ts = read_timeseries(out / "timeseries.csv")
    ref = load_reference()["front"]
    use = ref["t_s"] <= 0.15
    sim = np.interp(ref["t_s"][use], ts["t"], ts["front"])
    diff = sim - ref["x_m"][use]
    assert use.sum() >= 5
    assert np.all(diff > -0.1 * 0.114), diff
    ritter = 0.114 + 2.0 * np.sqrt(9.81 * 2 * 0.114) * ref["t_s"][use]
    assert np.all(sim < ritter), sim - ritter
    assert ts["front"][-1] > ts["front"][0] + 0.1  # it did advance


def test_particles_stay_inside_and_are_counted(coarse_run):
    out, summary = coarse_run
    ts = read_timeseries(out / "timeseries.csv")
    assert np.all(ts["particles"] == 4000)
    assert np.all(ts["particles_outside"] == 0)
    assert summary["checks"]["particle_count_constant"] is True
    assert summary["error"] is None


def test_files_are_written(coarse_run):
    out, _ = coarse_run
    for name in ("particles.pvd", "snapshots.h5", "timeseries.csv", "summary.json", "dam_break_front.png",
                 "dam_break_height.png", "dam_break_dimensionless.png", "side_views.png", "dam_break.gif"):
        assert (out / name).stat().st_size > 0, name
    entries = read_pvd(out / "particles.pvd")
    assert len(entries) == 16  # t = 0, 0.01, ..., 0.15
    meshio = pytest.importorskip("meshio")
    mesh = meshio.read(out / entries[-1][1])
    assert mesh.points.shape == (4000, 3)
    for field in ("velocity", "density", "pressure", "modified_pressure", "smoothing_length"):
        assert field in mesh.point_data
    summary = json.loads((out / "summary.json").read_text())
    assert summary["checks"]["comparison_with_martin_moyce_1952"]["front_n_points"] >= 5


@pytest.fixture(scope="module")
def whole_run(tmp_path_factory):
    """The coarse dam break to t = 0.05 s in one go (the reference for the resume tests)."""
    whole = tmp_path_factory.mktemp("whole")
    run_case(coarse_case(0.05), whole, progress=False, figures=False)
    return whole


def _assert_same_run(whole, part):
    with SnapshotFile(whole / "snapshots.h5", "r") as a, SnapshotFile(part / "snapshots.h5", "r") as b:
        assert a.steps() == b.steps()
        _, _, xa = a.read_snapshot()
        _, _, xb = b.read_snapshot()
    for key in ("pos", "vel", "rho", "h"):
        np.testing.assert_array_equal(xa[key], xb[key])
    ta = read_timeseries(whole / "timeseries.csv")
    tb = read_timeseries(part / "timeseries.csv")
    np.testing.assert_array_equal(ta["t"], tb["t"])
    np.testing.assert_array_equal(ta["front"], tb["front"])
    assert [t for t, _ in read_pvd(whole / "particles.pvd")] == [t for t, _ in read_pvd(part / "particles.pvd")]


def test_resume_equals_uninterrupted(whole_run, tmp_path):
    """Stop a run after 0.03 s, resume it to 0.05 s: the state equals a run made in one go, bit for bit."""
    part = tmp_path / "part"
    run_case(coarse_case(0.03), part, progress=False, figures=False)
    run_case(coarse_case(0.05), part, resume=True, progress=False, figures=False)
    _assert_same_run(whole_run, part)


def test_resume_after_kill_equals_uninterrupted(whole_run, tmp_path):
    """Kill a run (SIGKILL) part way, resume it: the result equals the uninterrupted run, bit for bit."""
    import os
    import signal
    import subprocess
    import sys
    import time

    part = tmp_path / "killed"
    cmd = [sys.executable, "-m", "rbcsph.cli.main", "run", "dam-break", "--spacing", str(COARSE),
           "--t-end", "0.05", "--set", "output.snapshot_every=0.01", "--out", str(part), "--quiet",
           "--no-figures"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    pvd = part / "particles.pvd"
    deadline = time.time() + 120
    while time.time() < deadline:  # wait for the snapshot at t = 0.02 s, then kill
        if pvd.exists() and len(read_pvd(pvd)) >= 3:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert len(read_pvd(pvd)) < 6, "the run finished before it could be killed"
    run_case(coarse_case(0.05), part, resume=True, progress=False, figures=False)
    _assert_same_run(whole_run, part)
