"""The ``rbcsph collide`` and ``rbcsph validate collisions`` commands."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from rbcsph.cli.main import app
from rbcsph.walls.collisions import step_particle, tank_planes

runner = CliRunner()

TEST_VI = ["collide", "--radius", "0.01", "--dt", "0.25", "--steps", "5", "--position", "0.01", "0.01", "0.01",
           "--velocity", "1.5", "1", "1", "--cr", "1", "--cf", "0.1", "--box", "0.5", "0.5", "0.5"]
KEYS = {"step", "t", "v_start", "c_start", "c_free", "c_final", "v_final", "collisions"}


def _json_lines(result):
    assert result.exit_code == 0, result.output
    return [json.loads(line) for line in result.stdout.splitlines()]


def test_json_output_is_test_vi_at_full_precision():
    records = _json_lines(runner.invoke(app, [*TEST_VI, "--json"]))
    assert len(records) == 5
    assert all(set(r) == KEYS for r in records)
    assert [r["collisions"] for r in records] == [0, 2, 1, 0, 2]
    np.testing.assert_allclose(records[1]["v_final"], [-1.22, -0.81, -0.81], atol=0.005 + 1e-9)
    # full precision: the same floats as the engine, and each step starts where the last ended
    c1, cf, vf, n = step_particle([0.01, 0.01, 0.01], [1.5, 1, 1], 0.25, 0.01, tank_planes(0.5, 0.5, 0.5),
                                  cr=1.0, cf=0.1)
    assert records[0]["c_free"] == c1.tolist() and records[0]["c_final"] == cf.tolist()
    for a, b in zip(records, records[1:]):
        assert b["c_start"] == a["c_final"] and b["v_start"] == a["v_final"]
    assert records[4]["t"] == pytest.approx(1.25)


def test_table_output():
    result = runner.invoke(app, TEST_VI)
    assert result.exit_code == 0, result.output
    assert "Cf" in result.stdout and "-1.2150" in result.stdout


def test_planes_and_obstacles():
    args = ["collide", "--radius", "0.1", "--dt", "1", "--position", "0.5", "0", "0", "--velocity", "3", "0", "0",
            "--plane", "0", "0", "0", "1", "0", "0", "--plane", "1", "0", "0", "-2", "0", "0", "--json"]
    (rec,) = _json_lines(runner.invoke(app, args))
    assert rec["collisions"] == 4 and rec["c_final"][0] == pytest.approx(0.3)
    args = ["collide", "--radius", "0.01", "--dt", "0.2", "--position", "0.1", "0.25", "0.25", "--velocity", "1", "0",
            "0", "--box", "0.5", "0.5", "0.5", "--obstacle", "0.2", "0.2", "0.2", "0.3", "0.3", "0.3", "--json"]
    (rec,) = _json_lines(runner.invoke(app, args))
    assert rec["collisions"] == 1 and rec["c_final"][0] == pytest.approx(0.08)


BASE = dict(radius="0.01", dt="0.25", position=("0.25", "0.25", "0.25"), velocity=("1", "0", "0"),
            box=("0.5", "0.5", "0.5"))


def _args(**change):
    opts = dict(BASE)
    opts.update(change)
    out = ["collide"]
    for key, value in opts.items():
        if value is None:
            continue
        flag = f"--{key}"
        if isinstance(value, list):  # repeated option
            for v in value:
                out += [flag, *v]
        else:
            out += [flag, *(value if isinstance(value, tuple) else (value,))]
    return out


@pytest.mark.parametrize(
    "change, words",
    [
        (dict(radius="0"), "radius"),
        (dict(radius="-0.01"), "radius"),
        (dict(dt="0"), "dt"),
        (dict(dt="-0.25"), "dt"),
        (dict(cr="1.2"), "CR"),
        (dict(cr="-0.5"), "CR"),
        (dict(cf="2"), "CF"),
        (dict(cf="-0.1"), "CF"),
        (dict(box=None, plane=[("0", "0", "0", "0", "0", "0")]), "zero"),
        (dict(position=("0.005", "0.25", "0.25")), "wall"),
        (dict(position=("0.25", "0.25", "0.75")), "outside"),
        (dict(obstacle=[("0.2", "0.2", "0.2", "0.3", "0.3", "0.3")]), "obstacle"),
        (dict(radius="abc"), "--radius"),
        (dict(velocity=("1", "x", "0")), "--velocity"),
        (dict(box=None, plane=[("0", "0", "0", "1", "0", "oops")]), "--plane"),
        (dict(radius=None), "Missing option '--radius'"),
        (dict(position=None), "--position"),
        (dict(box=None), "no walls"),
    ],
)
def test_bad_input_is_one_line_error_with_status_2(change, words):
    result = runner.invoke(app, _args(**change))
    assert result.exit_code == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert words in lines[0]
    assert "Traceback" not in result.stderr + result.stdout and "╭" not in result.stderr + result.stdout


def test_real_command_prints_one_line_error():
    proc = subprocess.run([sys.executable, "-m", "rbcsph.cli.main", *_args(dt="nope")], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("error: ") and "--dt" in proc.stderr


def test_validate_collisions_writes_nine_figures(tmp_path):
    out = tmp_path / "figs"
    result = runner.invoke(app, ["validate", "collisions", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "all 9 tables reproduced" in result.stdout
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == [f"fig{k:02d}_collision_test.png" for k in range(1, 10)]
    assert all((out / p).stat().st_size > 10_000 for p in pngs)
