"""Output and restart files: ParaView series read back with meshio, HDF5 snapshots, CSV time series.

Every file is read back with an independent reader (meshio for ``.vtu``, ElementTree for ``.pvd``, h5py, the
csv text) and compared bit for bit with what was written; restart (append/truncate) and a killed writer
(SIGKILL, no close) must leave readable files holding exactly the completed snapshots and rows.
"""

import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET

import h5py
import meshio
import numpy as np
import pytest

from rbcsph.errors import InputError
from rbcsph.io import (
    ParaViewSeries,
    SnapshotFile,
    TimeSeriesWriter,
    read_pvd,
    read_series,
    read_timeseries,
    write_walls_vtk,
)


def _fields(rng, n):
    return {"rho": 1000 + rng.random(n), "vel": rng.standard_normal((n, 3)), "free_surface": rng.random(n) > 0.5}


def _pvd_entries(path):
    """(time, file) of each DataSet of a .pvd, parsed as plain XML."""
    root = ET.parse(path).getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    return [(float(d.get("timestep")), d.get("file")) for d in root.find("Collection")]


# ---------------------------------------------------------------- ParaView


def test_vtu_points_and_fields_read_back_with_meshio(tmp_path):
    rng = np.random.default_rng(1)
    series = ParaViewSeries(tmp_path)
    written = []
    for k, time in enumerate([0.0, 0.01, 0.025]):
        pos = rng.random((50 + k, 3))
        fields = _fields(rng, 50 + k)
        path = series.write(time, pos, fields)
        assert path.name == f"particles_{k:06d}.vtu"
        written.append((path, pos, fields))
    series.close()
    for path, pos, fields in written:
        mesh = meshio.read(path)
        np.testing.assert_array_equal(mesh.points, pos)
        assert mesh.cells[0].type == "vertex" and len(mesh.cells[0].data) == len(pos)
        np.testing.assert_array_equal(mesh.cells[0].data.ravel(), np.arange(len(pos)))
        np.testing.assert_array_equal(mesh.point_data["rho"].ravel(), fields["rho"])
        np.testing.assert_array_equal(mesh.point_data["vel"], fields["vel"])
        np.testing.assert_array_equal(mesh.point_data["free_surface"].ravel(), fields["free_surface"])


def test_pvd_lists_every_snapshot_after_each_write(tmp_path):
    series = ParaViewSeries(tmp_path, name="fluid")
    assert _pvd_entries(tmp_path / "fluid.pvd") == []
    times = [0.0, 1e-4, 0.1 + 0.2, 2.5]
    for k, time in enumerate(times):
        series.write(time, np.zeros((3, 3)), {"p": np.arange(3.0)})
        expected = [(t, f"fluid_{i:06d}.vtu") for i, t in enumerate(times[: k + 1])]
        assert _pvd_entries(tmp_path / "fluid.pvd") == expected  # exact float round trip
    assert read_pvd(tmp_path / "fluid.pvd") == expected
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fluid.pvd"] + [f for _, f in expected]


def test_append_keeps_entries_before_restart_time_and_continues_numbering(tmp_path):
    series = ParaViewSeries(tmp_path)
    for time in [0.0, 0.1, 0.2, 0.3]:
        series.write(time, np.ones((2, 3)) * time)
    resumed = ParaViewSeries(tmp_path, append=True, restart_time=0.2)
    assert resumed.entries == [(0.0, "particles_000000.vtu"), (0.1, "particles_000001.vtu")]
    assert not (tmp_path / "particles_000003.vtu").exists()  # dropped entries' files are removed
    path = resumed.write(0.2, np.full((2, 3), 7.0))
    assert path.name == "particles_000002.vtu"
    np.testing.assert_array_equal(meshio.read(path).points, np.full((2, 3), 7.0))
    assert [t for t, _ in _pvd_entries(tmp_path / "particles.pvd")] == [0.0, 0.1, 0.2]
    everything = ParaViewSeries(tmp_path, append=True)  # no restart time: keep all
    assert everything.write(0.5, np.zeros((1, 3))).name == "particles_000003.vtu"


def test_paraview_rejects_bad_input(tmp_path):
    series = ParaViewSeries(tmp_path)
    with pytest.raises(InputError, match="shape"):
        series.write(0.0, np.zeros((4, 2)))
    with pytest.raises(InputError, match="'rho'"):
        series.write(0.0, np.zeros((4, 3)), {"rho": np.zeros(5)})
    series.write(0.0, np.zeros((4, 3)))
    with pytest.raises(InputError, match="not after"):
        series.write(0.0, np.zeros((4, 3)))
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_empty_snapshot_is_written(tmp_path):
    path = ParaViewSeries(tmp_path).write(0.0, np.zeros((0, 3)), {"rho": np.zeros(0)})
    piece = ET.fromstring(path.read_bytes().split(b"<AppendedData")[0] + b"</VTKFile>").find(".//Piece")
    assert piece.get("NumberOfPoints") == "0" and piece.get("NumberOfCells") == "0"


def test_walls_vtk_has_tank_edges_and_obstacle_hexahedra(tmp_path):
    path = write_walls_vtk(tmp_path / "tank", [0, 0, 0], [1.6, 0.6, 0.6], boxes=[[0.9, 0.24, 0, 1.02, 0.36, 0.45]])
    mesh = meshio.read(path)
    assert [c.type for c in mesh.cells] == ["line", "hexahedron"] and len(mesh.cells[0].data) == 12
    np.testing.assert_array_equal(mesh.points.min(axis=0), [0, 0, 0])
    np.testing.assert_array_equal(mesh.points.max(axis=0), [1.6, 0.6, 0.6])
    hexa = mesh.points[mesh.cells[1].data[0]]
    np.testing.assert_array_equal(hexa.min(axis=0), [0.9, 0.24, 0])
    np.testing.assert_array_equal(hexa.max(axis=0), [1.02, 0.36, 0.45])
    edge_lengths = sorted(np.linalg.norm(np.diff(mesh.points[mesh.cells[0].data], axis=1)[:, 0], axis=1))
    np.testing.assert_allclose(edge_lengths, [0.6] * 8 + [1.6] * 4)
    assert [a.ravel().tolist() for a in mesh.cell_data["part"]] == [[0] * 12, [1]]
    with pytest.raises(InputError, match="lo < hi"):
        write_walls_vtk(tmp_path / "bad", [0, 0, 0], [1, 0, 1])


# ---------------------------------------------------------------- HDF5


def test_hdf5_round_trip_and_metadata(tmp_path):
    rng = np.random.default_rng(2)
    path = tmp_path / "run.h5"
    written = {}
    with SnapshotFile(path, "w", compression=True) as snaps:
        snaps.write_metadata({"case": "dam_break", "dx": np.float64(0.01), "tank": np.array([1.6, 0.6])})
        for step, time in [(0, 0.0), (10, 1e-3), (25, 2.5e-3)]:
            arrays = {"pos": rng.random((3000, 3)), "rho": rng.random(3000), "ids": np.arange(3000)}
            snaps.write_snapshot(step, time, arrays, attrs={"dt": 1e-4, "scheme": "euler"})
            written[step] = (time, arrays)
    with SnapshotFile(path, "r") as snaps:
        assert snaps.steps() == [0, 10, 25] and snaps.times() == [0.0, 1e-3, 2.5e-3]
        assert snaps.read_metadata() == {"case": "dam_break", "dx": 0.01, "tank": [1.6, 0.6]}
        for step, (time, arrays) in written.items():
            got_step, got_time, got = snaps.read_snapshot(step)
            assert (got_step, got_time) == (step, time) and got.keys() == arrays.keys()
            for name in arrays:
                np.testing.assert_array_equal(got[name], arrays[name])
                assert got[name].dtype == arrays[name].dtype
        assert snaps.read_snapshot()[0] == 25
        assert snaps.snapshot_attrs() == {"dt": 1e-4, "scheme": "euler", "step": 25, "time": 2.5e-3}
        with pytest.raises(InputError, match="no step 3"):
            snaps.read_snapshot(3)
    with h5py.File(path, "r") as raw:  # the documented layout
        assert sorted(raw["snapshots"]) == ["000000", "000010", "000025"]
        assert raw["snapshots/000010"].attrs["time"] == 1e-3 and raw["snapshots/000010/pos"].shape == (3000, 3)
    times, series = read_series(path, "rho")
    np.testing.assert_array_equal(times, [0.0, 1e-3, 2.5e-3])
    for (time, arrays), got in zip(written.values(), series):
        np.testing.assert_array_equal(got, arrays["rho"])


def test_hdf5_truncate_after_and_resume(tmp_path):
    path = tmp_path / "run.h5"
    with SnapshotFile(path, "w") as snaps:
        for step in range(0, 50, 10):
            snaps.write_snapshot(step, step * 1e-3, {"x": np.full(4, float(step))})
    with SnapshotFile(path, "a") as snaps:
        assert snaps.truncate_after(20) == [30, 40]
        assert snaps.steps() == [0, 10, 20]
        with pytest.raises(InputError, match="not after"):
            snaps.write_snapshot(20, 0.02, {"x": np.zeros(4)})
        snaps.write_snapshot(21, 0.021, {"x": np.zeros(4)})
    with SnapshotFile(path, "r") as snaps:
        assert snaps.steps() == [0, 10, 20, 21]
        assert snaps.read_snapshot()[:2] == (21, 0.021)


def test_hdf5_errors_are_input_errors(tmp_path):
    with pytest.raises(InputError, match="cannot open"):
        SnapshotFile(tmp_path / "missing.h5", "r")
    with pytest.raises(InputError, match="mode"):
        SnapshotFile(tmp_path / "x.h5", "rw")
    with SnapshotFile(tmp_path / "x.h5", "w") as snaps:
        with pytest.raises(InputError, match="no snapshots"):
            snaps.read_snapshot()
        assert snaps.read_metadata() == {}
        with pytest.raises(InputError, match="metadata"):
            snaps.write_metadata({"f": object()})
    with pytest.raises(InputError, match="no field"):
        with SnapshotFile(tmp_path / "y.h5", "w") as snaps:
            snaps.write_snapshot(0, 0.0, {"pos": np.zeros((1, 3))})
        read_series(tmp_path / "y.h5", "vel")


# ---------------------------------------------------------------- CSV time series


def test_timeseries_round_trip_with_comments(tmp_path):
    path = tmp_path / "ts.csv"
    rows = [(0.0, 0, 0.1 + 0.2), (1e-3, 10, np.float64(-2.5e-17)), (2e-3, 20, float("nan"))]
    with TimeSeriesWriter(path, ["time", "step", "energy"], comments=["time [s], energy [J]", "case: test"]) as ts:
        ts.write_row(rows[0])
        ts.write_row({"energy": rows[1][2], "time": rows[1][0], "step": rows[1][1]})
        ts.write_row(rows[2])
        with pytest.raises(InputError, match="missing columns"):
            ts.write_row({"time": 1.0})
    assert path.read_text().splitlines()[:3] == ["# time [s], energy [J]", "# case: test", "time,step,energy"]
    data = read_timeseries(path)
    assert list(data) == ["time", "step", "energy"] and data["step"].dtype == np.int64
    np.testing.assert_array_equal(data["time"], [0.0, 1e-3, 2e-3])
    np.testing.assert_array_equal(data["energy"], [0.1 + 0.2, -2.5e-17, np.nan])


def test_timeseries_resume_drops_rows_after_resume_time(tmp_path):
    path = tmp_path / "ts.csv"
    with TimeSeriesWriter(path, ["t", "h"], comments=["h [m]"]) as ts:
        for k in range(6):
            ts.write_row([k * 0.1, k])
    with TimeSeriesWriter(path, ["t", "h"], append=True, resume_time=0.3) as ts:
        ts.write_row([0.35, 99])
    data = read_timeseries(path)
    np.testing.assert_array_equal(data["t"], [0.0, 0.1, 0.2, 0.35])
    np.testing.assert_array_equal(data["h"], [0, 1, 2, 99])  # 0.30000000000000004 > 0.3 was dropped
    assert path.read_text().startswith("# h [m]\nt,h\n")
    with TimeSeriesWriter(path, ["t", "h"], append=True) as ts:
        ts.truncate_after(0.1)
        ts.write_row([0.15, 7])
    np.testing.assert_array_equal(read_timeseries(path)["h"], [0, 1, 7])
    with pytest.raises(InputError, match="columns"):
        TimeSeriesWriter(path, ["t", "other"], append=True)


# ---------------------------------------------------------------- killed writer

_KILLED_WRITER = """
import os, signal, sys
import numpy as np
from rbcsph.io import ParaViewSeries, SnapshotFile, TimeSeriesWriter
out = sys.argv[1]
series = ParaViewSeries(out + "/vtk")
snaps = SnapshotFile(out + "/run.h5", "w")
snaps.write_metadata({"case": "killed"})
ts = TimeSeriesWriter(out + "/ts.csv", ["time", "n"])
for step in range(3):
    pos = np.full((5, 3), float(step))
    series.write(step * 0.1, pos, {"rho": np.full(5, 1000.0 + step)})
    snaps.write_snapshot(step, step * 0.1, {"pos": pos})
    ts.write_row([step * 0.1, step])
os.kill(os.getpid(), signal.SIGKILL)  # no close, no interpreter clean-up
"""


def test_killed_writer_leaves_readable_files(tmp_path):
    script = tmp_path / "writer.py"
    script.write_text(textwrap.dedent(_KILLED_WRITER))
    result = subprocess.run([sys.executable, str(script), str(tmp_path)], capture_output=True)
    assert result.returncode == -9, result.stderr.decode()
    assert [t for t, _ in _pvd_entries(tmp_path / "vtk" / "particles.pvd")] == [0.0, 0.1, 0.2]
    np.testing.assert_array_equal(meshio.read(tmp_path / "vtk" / "particles_000002.vtu").points, np.full((5, 3), 2.0))
    with SnapshotFile(tmp_path / "run.h5", "a") as snaps:  # reopens for resume, too
        assert snaps.steps() == [0, 1, 2] and snaps.read_metadata() == {"case": "killed"}
        np.testing.assert_array_equal(snaps.read_snapshot()[2]["pos"], np.full((5, 3), 2.0))
    np.testing.assert_array_equal(read_timeseries(tmp_path / "ts.csv")["n"], [0, 1, 2])


def test_snapshot_interrupted_mid_write_is_not_listed(tmp_path):
    path = tmp_path / "run.h5"
    with SnapshotFile(path, "w") as snaps:
        snaps.write_snapshot(0, 0.0, {"x": np.zeros(2)})
        with pytest.raises(InputError):
            snaps.write_snapshot(1, 0.1, {"x": np.ones(2), "bad/name": np.ones(2)})
        assert snaps.steps() == [0]
    with h5py.File(path, "r") as raw:
        assert "incomplete" in raw  # what a kill during a snapshot leaves
    with SnapshotFile(path, "a") as snaps:
        assert snaps.steps() == [0]
    with h5py.File(path, "r") as raw:
        assert "incomplete" not in raw  # removed on the next writable open


def test_partial_last_csv_line_is_ignored(tmp_path):
    path = tmp_path / "ts.csv"
    path.write_text("time,a,b\n0.0,1,2\n0.1,3")
    np.testing.assert_array_equal(read_timeseries(path)["a"], [1])
    with TimeSeriesWriter(path, ["time", "a", "b"], append=True) as ts:
        ts.write_row([0.1, 5, 6])
    np.testing.assert_array_equal(read_timeseries(path)["a"], [1, 5])
