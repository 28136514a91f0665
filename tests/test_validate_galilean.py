"""``rbcsph validate galilean`` (the Galilean check of moving walls, :mod:`rbcsph.validation.galilean`): its
``--set`` overrides, and a run too short to time."""

from __future__ import annotations


def test_validate_galilean_takes_set_and_names_a_bad_key(tmp_path):
    """``rbcsph validate galilean --set``: a bad value is refused naming the key, before any run; a good one
    reaches the case (a run of 40 steps at a coarse spacing: too short to time, which it says)."""
    import json

    from typer.testing import CliRunner

    from rbcsph.cli.main import app

    bad = CliRunner().invoke(app, ["validate", "galilean", "--set", "solver.wall_moment=nope", "--out",
                                   str(tmp_path / "bad")])
    assert bad.exit_code != 0 and "wall_moment" in bad.output
    out = tmp_path / "good"
    done = CliRunner().invoke(app, ["validate", "galilean", "--spacing", "0.05", "--t-end", "0.002", "--set",
                                    "solver.dt=5e-5", "--out", str(out)])
    assert (out / "galilean.json").exists(), (done.output, done.exception)
    assert json.loads((out / "galilean.json").read_text())["dt_s"] == 5e-5
    # too short to time (the first chunk compiles): said so, not a division by zero
    assert "not measured" in (out / "galilean.md").read_text()
