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
    assert set(r["phase_share"]) == {"neighbours", "rates", "wall_integrals", "collisions", "other"}
    assert 0.0 < sum(r["phase_share"].values()) <= 1.0 + 1e-9
    assert r["neighbour_build_median_s"] > 0.0 and r["peak_memory_MB"] > 0.0
    assert data["cold_start_s"] is None


def test_bench_holds_both_wall_models_and_their_ratio(tmp_path):
    out = tmp_path / "bench.json"
    result = CliRunner().invoke(app, ["bench", "--sizes", "600", "--steps", "2", "--warmup", "1", "--threads", "1",
                                      "--no-cold", "--wall-model", "collisions", "--wall-model",
                                      "boundary-integral", "--json", str(out)])
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    assert [r["wall_model"] for r in data["results"]] == ["collisions", "boundary-integral"]
    (q,) = data["wall_model_ratios"]
    coll, bi = data["results"]
    assert q["ratio"] == bi["step_median_s"] / coll["step_median_s"] == q["repeat_ratios"][0]
    assert "boundary-integral / collisions" in result.output


def test_bench_refuses_an_unknown_wall_model():
    result = CliRunner().invoke(app, ["bench", "--sizes", "600", "--wall-model", "ghosts"])
    assert result.exit_code == 2 and "'ghosts': choose from boundary-integral, collisions" in result.output
