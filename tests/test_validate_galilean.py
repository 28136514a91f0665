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


def test_the_moving_wall_checks_sample_in_simulated_time_with_the_adaptive_step():
    """The Galilean and the uniform-acceleration checks sample at the multiples of their interval in
    simulated time, on which the adaptive steps land, and end at t_end, with steps shorter than solver.dt
    (the flow's limit: here solver.dt is above it)."""
    import numpy as np

    from rbcsph.config.case_files import load_case
    from rbcsph.validation import galilean, uniform_acceleration

    expected = [0.0, 0.01, 0.02, 0.03]
    case = load_case("galilean-tank", ["fluid[0].spacing=0.05", "solver.t_end=0.03", "solver.dt=0.003"])
    assert case.solver.time_step == "adaptive"
    result = galilean.run_check(case, sample_every=0.01, chunk=5)
    for label in ("at rest", "moving"):
        assert np.allclose(result["series"][label]["t"], expected, rtol=0, atol=1e-12)
        assert result["steps"][label] > 0.03 / 0.003
    assert result["max_relative_speed_m_s"]["moving"] < galilean.SPEED_TARGET
    case = load_case("uniform-acceleration", ["fluid[0].spacing=0.04", "solver.t_end=0.03", "solver.dt=0.003",
                                              "tank.motion.ramp=0.01"])
    result = uniform_acceleration.run_check(case, sample_every=0.01)
    assert np.allclose(result["series"]["t"], expected, rtol=0, atol=1e-12)
    assert result["steps"] > 0.03 / 0.003
