"""Every example in examples/ runs, at its smallest settings, in its own process (as a user runs it)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_example(name: str, *args: str) -> str:
    env = dict(os.environ, NUMBA_NUM_THREADS="1", MPLBACKEND="Agg")
    done = subprocess.run([sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True,
                          env=env, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


@pytest.mark.slow
def test_dam_break_with_obstacle(tmp_path):
    """500 particles to t = 0.15 s: the surge reaches the gauge; the figure is written."""
    out = run_example("dam_break_with_obstacle.py", "--spacing", "0.0228", "--t-end", "0.15",
                      "--out", str(tmp_path))
    assert "highest water at the gauge" in out and "t = 0.100 s" in out
    assert (tmp_path / "dam_break_with_obstacle.png").stat().st_size > 10_000
    assert (tmp_path / "probes.csv").exists() and (tmp_path / "particles.pvd").exists()


def test_custom_case(tmp_path):
    out = run_example("custom_case.py", "--t-end", "0.05", "--out", str(tmp_path))
    assert "h_flat" in out and "p_back" in out
    import rbcsph

    case = rbcsph.load_case(tmp_path / "my_case.toml")  # the TOML it wrote is a valid case file
    assert case.name == "beach" and len(case.planes) == 1 and len(case.probes.gauges) == 2


@pytest.mark.parametrize("path", sorted([*EXAMPLES.glob("*.py"), *EXAMPLES.glob("*.toml")]), ids=lambda p: p.name)
def test_every_example_is_tested(path):
    assert path.stem in {"dam_break_with_obstacle", "custom_case", "back_wall_budget", "minimal_case"}, \
        f"add a test for {path.name}"


def test_minimal_case(tmp_path):
    """A tank and one fluid block with its spacing: it loads, resolves to this project's recipe (as the same
    Case built in Python does), and runs (20 steps, through the command line as a user runs it), with no
    warning."""
    import rbcsph
    from rbcsph.config.models import RECIPE_KEYS, RECIPES, recipe_values

    case = rbcsph.load_case(EXAMPLES / "minimal_case.toml")
    assert case.solver.recipe == "rbcsph" and case.solver.from_recipe == RECIPE_KEYS
    assert recipe_values(case.solver) == RECIPES["rbcsph"]
    built = rbcsph.Case(name="minimal_case", tank=rbcsph.Tank(size=(0.4, 0.1, 0.3)),
                        fluid=(rbcsph.FluidBlock(lo=(0.0, 0.0, 0.0), hi=(0.1, 0.1, 0.2), spacing=0.01),))
    assert built == case
    env = dict(os.environ, NUMBA_NUM_THREADS="1", MPLBACKEND="Agg")
    done = subprocess.run([sys.executable, "-m", "rbcsph.cli.main", "run", str(EXAMPLES / "minimal_case.toml"),
                           "--t-end", "0.002", "--quiet", "--no-figures", "--out", str(tmp_path)],
                          capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0 and done.stderr == "", done.stderr[-3000:]
    assert "2000 particles, 20 steps" in done.stdout, done.stdout


def test_back_wall_budget(tmp_path):
    """500 particles to t = 0.02 s: the budget files and both figures are written, the windows reported."""
    out = run_example("back_wall_budget.py", "--spacing", "0.0228", "--t-end", "0.02", "--every", "0.005",
                      "--out", str(tmp_path))
    assert "window 0.00-0.13 s" in out and "layer-1-upper" in out
    for name in ("budget.csv", "selection.csv", "layers.csv", "budget.png", "back_wall_layers.png"):
        assert (tmp_path / name).exists(), name
