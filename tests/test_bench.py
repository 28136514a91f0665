"""The benchmark command runs and reports every field it promises, and ``--compare`` alternates its variants
and gives the ratio of their medians (tiny sizes, few steps; no timing is asserted)."""

from __future__ import annotations

import json
import statistics

import pytest
from typer.testing import CliRunner

from rbcsph.cli.main import app
from rbcsph.solver.bench import split_values

TINY = ["--sizes", "600", "--steps", "2", "--warmup", "1", "--threads", "1"]


def test_bench_reports_every_field(tmp_path):
    out = tmp_path / "bench.json"
    result = CliRunner().invoke(app, ["bench", *TINY, "--no-cold", "--json", str(out)])
    assert result.exit_code == 0, result.output
    assert "particle-steps/s" in result.output and "one build (ms)" in result.output
    data = json.loads(out.read_text())
    (r,) = data["results"]
    assert r["threads"] == 1 and r["steps"] == 2 and 400 <= r["particles"] <= 1000
    assert r["step_min_s"] <= r["step_median_s"] <= r["step_max_s"] and r["step_cpu_median_s"] > 0.0
    assert abs(r["particle_steps_per_s"] - r["particles"] / r["step_median_s"]) < 1e-6 * r["particle_steps_per_s"]
    assert set(r["phase_share"]) == {"neighbours", "rates", "wall_integrals", "collisions", "other"}
    assert 0.0 < sum(r["phase_share"].values()) <= 1.0 + 1e-9
    assert r["neighbour_build_median_s"] > 0.0 and r["peak_memory_MB"] > 0.0
    assert data["cold_start_s"] is None and data["comparisons"] == []


@pytest.mark.slow
def test_compare_alternates_the_values_and_gives_the_ratio_of_medians(tmp_path):
    """Two rounds of A, B: four runs in the order A, B, A, B, each with its value of the key; each variant's
    time is the median of its runs' medians, and B / A the ratio of those (each round's ratio too)."""
    out = tmp_path / "bench.json"
    result = CliRunner().invoke(app, ["bench", *TINY, "--repeat", "2", "--compare",
                                      "solver.pair_cache=float32,float64", "--json", str(out)])
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    assert [r["overrides"] for r in data["results"]] == [["solver.pair_cache=float32"], ["solver.pair_cache=float64"]] * 2
    (c,) = data["comparisons"]
    a, b = c["variants"]
    assert (a["label"], b["label"], c["rounds"]) == ("solver.pair_cache=float32", "solver.pair_cache=float64", 2)
    runs = data["results"]
    assert a["runs_step_median_s"] == [runs[0]["step_median_s"], runs[2]["step_median_s"]]
    assert b["step_median_s"] == statistics.median([runs[1]["step_median_s"], runs[3]["step_median_s"]])
    (q,) = c["ratios"]
    assert q["ratio"] == b["step_median_s"] / a["step_median_s"]
    assert q["round_ratios"] == [runs[1]["step_median_s"] / runs[0]["step_median_s"],
                                 runs[3]["step_median_s"] / runs[2]["step_median_s"]]
    assert f"B / A = {q['ratio']:.3f}" in result.output
    assert data["cold_start_s"] is None  # no cold start with --compare


def test_bench_holds_both_wall_models_and_their_ratio(tmp_path):
    out = tmp_path / "bench.json"
    result = CliRunner().invoke(app, ["bench", *TINY, "--repeat", "1", "--wall-model", "collisions",
                                      "--wall-model", "boundary-integral", "--json", str(out)])
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    assert [r["wall_model"] for r in data["results"]] == ["collisions", "boundary-integral"]
    (c,) = data["comparisons"]
    coll, bi = data["results"]
    assert c["ratios"][0]["ratio"] == bi["step_median_s"] / coll["step_median_s"]
    assert "B / A" in result.output and "A collisions" in result.output


def _one_line_error(args):
    result = CliRunner().invoke(app, ["bench", "--sizes", "600", *args])
    lines = result.output.strip().splitlines()
    assert result.exit_code == 2 and len(lines) == 1 and lines[0].startswith("error: "), result.output
    return lines[0]


def test_compare_refuses_an_unknown_key_a_bad_value_and_a_single_value():
    assert "unknown key 'solver.pair_cash'" in _one_line_error(["--compare", "solver.pair_cash=float32,float64"])
    assert '"float16": must be one of' in _one_line_error(["--compare", "solver.pair_cache=float32,float16"])
    assert "expected KEY=A,B" in _one_line_error(["--compare", "solver.pair_cache=float32"])
    assert "same number of values" in _one_line_error(["--compare", "solver.skin=0.1,0.2",
                                                       "--compare", "solver.pair_cache=float32,float64,off"])


def test_bench_refuses_an_unknown_wall_model():
    assert "'ghosts': choose from boundary-integral, collisions" in _one_line_error(["--wall-model", "ghosts"])


def test_compare_values_split_outside_brackets_and_quotes():
    assert split_values("a,[1, 2],{x = 1, y = [3, 4]},'p,q'") == ["a", "[1, 2]", "{x = 1, y = [3, 4]}", "'p,q'"]
