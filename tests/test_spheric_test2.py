"""SPHERIC test 2 (rbcsph.validation.spheric_test2, case spheric-test2): the case against the experiment
file's header, the lattice fitted at other spacings, and the validate path on synthetic run folders whose
answers are known (the experiment's own series: every error 0; shifted or scaled: the shift or the scale).
"""

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from rbcsph.config.case_files import load_case, particle_count
from rbcsph.io import TimeSeriesWriter
from rbcsph.validation import spheric_test2 as st2

pytestmark = pytest.mark.usefixtures("one_thread")


@pytest.fixture(scope="module")
def experiment():
    return st2.load_experiment()


def test_case_is_the_experiment():
    """Geometry and sensors as the CSV's header states them; the default recipe, 43,120 particles."""
    header = st2.EXPERIMENT_CSV.read_text().split("time_s,")[0]
    assert "closed tank 3.22 x 1.0 x 1.0 m" in header and "x in [1.992, 3.22] m" in header
    case = load_case("spheric-test2")
    assert case.tank.size == (3.22, 1.0, 1.0) and not case.tank.open_top
    assert case.fluid[0].lo == (1.992, 0.0, 0.0) and case.fluid[0].hi == (3.22, 1.0, 0.55)
    assert case.obstacles[0].lo == (0.6635, 0.2955, 0.0) and case.obstacles[0].hi == (0.8245, 0.6985, 0.161)
    assert particle_count(case) == 43120 and case.solver.recipe == "rbcsph" and not case.solver.overridden
    points = {p.name: p.point for p in case.probes.pressure}
    assert [points[f"P{k}"] for k in range(1, 5)] == [(0.8245, 0.471, z) for z in (0.021, 0.061, 0.101, 0.141)]
    assert [points[f"P{k}"] for k in range(5, 9)] == [(x, 0.471, 0.161) for x in (0.8035, 0.7635, 0.7235, 0.6835)]
    assert [(g.name, g.x, g.y) for g in case.probes.gauges] == [
        ("h_x0.496", 0.496, 0.5), ("h_x0.992", 0.992, 0.5), ("h_x1.488", 1.488, 0.5), ("h_x2.638", 2.638, 0.5)]
    assert set(st2.GAUGES.values()) <= set(st2.load_experiment())
    assert case.probes.every == 0.0 and case.probes.gauge_rule == "fluid-fraction"


@pytest.mark.parametrize("spacing, lo, hi", [(0.025, (1.992, 0.0), (3.22, 1.0)), (0.02, (1.992, 0.0), (3.22, 1.0)),
                                             (0.015, (2.005, 0.005), (3.22, 0.995))])
def test_the_column_fits_the_tank_at_every_documented_spacing(spacing, lo, hi):
    case = st2.case_at_spacing(load_case("spheric-test2"), spacing)   # validated: would raise if refused
    block = case.fluid[0]
    assert block.spacing == spacing
    assert block.lo[:2] == pytest.approx(lo) and block.hi[:2] == pytest.approx(hi) and block.hi[2] == 0.55


def test_experiment_first_peak_is_the_published_one(experiment):
    """The CSV header: P1 rises above 500 Pa at 0.393 s and reads 10.6 kPa after a 5 ms moving average at
    its peak (0.415 s raw)."""
    peak, t_peak, arrival = st2.first_peak(experiment["time_s"], experiment["P1_Pa"], 1000 * 9.81 * 0.55)
    assert peak == pytest.approx(10600.0, rel=0.01)
    assert t_peak == pytest.approx(0.416, abs=0.002) and arrival == pytest.approx(0.393, abs=0.002)


def _write_run(folder, t, columns: dict):
    names = ["t", *st2.GAUGES, *[f"P{k}" for k in range(1, 9)]]
    with TimeSeriesWriter(folder / "probes.csv", names) as w:
        for k in range(len(t)):
            w.write_row({"t": t[k], **{n: columns[n][k] for n in names[1:]}})
    (folder / "summary.json").write_text(json.dumps({"error": None, "derived": {"spacing_m": 0.025,
                                                                                "particles": 43120}}))


def _experiment_as_run(experiment, gauge_shift=0.0, p1_scale=1.0):
    keep = experiment["time_s"] <= 2.0
    t = experiment["time_s"][keep]
    columns = {name: experiment[col][keep] + gauge_shift for name, col in st2.GAUGES.items()}
    for k in range(1, 9):
        columns[f"P{k}"] = experiment[f"P{k}_Pa"][keep] * (p1_scale if k == 1 else 1.0)
    return t, columns


def test_the_experiment_against_itself_has_no_error(tmp_path, experiment):
    t, columns = _experiment_as_run(experiment)
    _write_run(tmp_path, t, columns)
    result = st2.validate(tmp_path / "out", from_run=tmp_path)
    assert all(rms < 1e-12 for rms in result["gauge_rms_m"].values())
    assert result["p1_rms_kPa"] < 1e-12
    assert result["p1_first_peak"]["relative_error"] == 0.0 and result["p1_first_peak"]["time_error_s"] == 0.0
    assert result["lowest_raw_kPa"]["P1"] == pytest.approx(np.min(columns["P1"]) / 1e3)
    big = result["p1_largest_average"]
    assert big["simulation_kPa"] == big["experiment_kPa"] and big["simulation_time_s"] == big["experiment_time_s"]
    assert all(c["pass"] for c in result["checks"].values())
    for name in ("spheric_test2_heights.png", "spheric_test2_pressures.png", "spheric_test2.json"):
        assert (tmp_path / "out" / name).stat().st_size > 1000
    assert json.loads((tmp_path / "out" / "spheric_test2.json").read_text())["spacing_m"] == 0.025


def test_a_known_shift_and_scale_are_measured(tmp_path, experiment):
    """Every gauge 0.03 m high: RMS 0.03 (fails); P1 x 1.2: its peak 20 % high at the same time (fails),
    and the RMS of its averages 0.2 x the RMS of the experiment's averages."""
    t, columns = _experiment_as_run(experiment, gauge_shift=0.03, p1_scale=1.2)
    _write_run(tmp_path, t, columns)
    result = st2.validate(tmp_path / "out", from_run=tmp_path)
    assert all(rms == pytest.approx(0.03, rel=1e-9) for rms in result["gauge_rms_m"].values())
    assert result["p1_first_peak"]["relative_error"] == pytest.approx(0.2, rel=1e-9)
    assert result["p1_first_peak"]["time_error_s"] == 0.0
    big = result["p1_largest_average"]
    assert big["simulation_kPa"] == pytest.approx(1.2 * big["experiment_kPa"], rel=1e-9)
    assert big["simulation_time_s"] == big["experiment_time_s"]
    from rbcsph.analysis.probes import moving_average
    avg = moving_average(t, columns["P1"] / 1.2, 0.005)
    assert result["p1_rms_kPa"] == pytest.approx(0.2 * np.sqrt(np.mean(avg ** 2)) / 1e3, rel=1e-9)
    checks = result["checks"]
    assert not checks["gauge_rms_h_x0.496"]["pass"] and not checks["p1_peak"]["pass"] and checks["p1_peak_time"]["pass"]


def test_a_run_in_progress_and_dry_samples(tmp_path, experiment):
    """A run that reached 0.5 s is compared over 0-0.5 s; a dry gauge (NaN) reads 0 depth."""
    t, columns = _experiment_as_run(experiment)
    keep = t <= 0.5
    t = t[keep]
    columns = {k: v[keep] for k, v in columns.items()}
    columns["h_x0.496"] = np.where(columns["h_x0.496"] < 0.01, np.nan, columns["h_x0.496"])
    _write_run(tmp_path, t, columns)
    (tmp_path / "summary.json").unlink()
    result = st2.validate(tmp_path / "out", from_run=tmp_path)
    assert result["compared_over_s"][1] == pytest.approx(t[-1]) and not result["finished"]
    exp = experiment["h_x0.496_m"][experiment["time_s"] <= t[-1]]
    assert result["gauge_rms_m"]["h_x0.496"] == pytest.approx(
        np.sqrt(np.mean(np.where(exp < 0.01, exp, 0.0) ** 2)), rel=1e-9)
    assert math.isnan(result["spacing_m"])


def test_validate_runs_the_case_at_a_tiny_spacing(tmp_path):
    """The whole path: the case at 0.1 m (720 particles) for 5 steps, its probes.csv compared, exit 0."""
    from rbcsph.cli.main import app

    out = tmp_path / "v"
    res = CliRunner().invoke(app, ["validate", "spheric-test2", "--spacing", "0.1", "--t-end", "0.001",
                                   "--out", str(out), "--threads", "1"])
    assert res.exit_code == 0, res.output
    assert "P1 first peak" in res.output and "gauge h_x2.638" in res.output
    result = json.loads((out / "spheric_test2.json").read_text())
    assert result["finished"] and result["particles"] == 720 and result["run_reaches_s"] == pytest.approx(0.001)
    assert (out / "run-100mm" / "probes.csv").exists()
    # --set reaches the run (the stored case), and a bad key is refused by name
    other = tmp_path / "w"
    res = CliRunner().invoke(app, ["validate", "spheric-test2", "--spacing", "0.1", "--t-end", "0.001",
                                   "--set", "solver.wall_gradient=exact", "--out", str(other), "--threads", "1"])
    assert res.exit_code == 0, res.output
    stored = json.loads((other / "run-100mm" / "summary.json").read_text())
    assert stored["inputs"]["solver"]["wall_gradient"] == "exact"
    bad = CliRunner().invoke(app, ["validate", "spheric-test2", "--set", "solver.wall_gradient=nope",
                                   "--out", str(other)])
    assert bad.exit_code != 0 and "wall_gradient" in bad.output
    missing = CliRunner().invoke(app, ["validate", "spheric-test2", "--from-run", str(tmp_path / "none"),
                                       "--out", str(out)])
    assert missing.exit_code == 2 and "no probes.csv" in missing.output


def test_a_thin_surge_before_the_bulk_is_the_first_peak_and_the_bulk_the_largest(tmp_path, experiment):
    """P1 reads a 1 kPa surge from 0.42 s, then the bulk's 8 kPa from 0.60 s: the first peak (the 0.1 s
    after the arrival) is the surge's, the largest average the bulk's, and the report prints both."""
    t, columns = _experiment_as_run(experiment)
    columns["P1"] = np.where(t >= 0.60, 8000.0, np.where(t >= 0.42, 1000.0, 0.0))
    _write_run(tmp_path, t, columns)
    result = st2.validate(tmp_path / "out", from_run=tmp_path)
    peak, big = result["p1_first_peak"], result["p1_largest_average"]
    assert peak["simulation_kPa"] == pytest.approx(1.0) and peak["simulation_arrival_s"] == pytest.approx(0.42, abs=0.003)
    assert big["simulation_kPa"] == pytest.approx(8.0) and big["simulation_time_s"] >= 0.60
    text = "\n".join(st2.report_lines(result))
    assert "P1 arrival" in text and "P1 largest 5 ms average: 8.00 kPa" in text
