"""The benchmark command runs and reports every field it promises (tiny sizes; no timing is asserted)."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from rbcsph.cli.main import app


def test_bench_reports_every_field(tmp_path):
    out = tmp_path / "bench.json"
    result = CliRunner().invoke(app, ["bench", "--sizes", "600", "--steps", "2", "--warmup", "1",
                                      "--threads", "1", "--no-cold", "--json", str(out)])
    assert result.exit_code == 0, result.output
    assert "particle-steps/s" in result.output and "one build (ms)" in result.output
    data = json.loads(out.read_text())
    (r,) = data["results"]
    assert r["threads"] == 1 and r["steps"] == 2 and 400 <= r["particles"] <= 1000
    assert r["step_min_s"] <= r["step_median_s"] <= r["step_max_s"]
    assert abs(r["particle_steps_per_s"] - r["particles"] / r["step_median_s"]) < 1e-6 * r["particle_steps_per_s"]
    assert set(r["phase_share"]) == {"neighbours", "rates", "walls", "other"}
    assert 0.0 < sum(r["phase_share"].values()) <= 1.0 + 1e-9
    assert r["neighbour_build_median_s"] > 0.0 and r["peak_memory_MB"] > 0.0
    assert data["cold_start_s"] is None
