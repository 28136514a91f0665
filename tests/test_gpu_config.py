"""``solver.device`` and ``--device``: the CPU is the default, the GPU step refuses on one line (naming the key and
its value) what it does not take, before anything is built, and says so when no CUDA GPU is found; importing
rbcsph does not start numba.cuda. The tests run in Numba's CUDA simulator (tests/conftest.py), which stands in
for a GPU: :func:`rbcsph.gpu.cuda_ready` accepts it."""

from __future__ import annotations

import subprocess
import sys

import pytest
from typer.testing import CliRunner

from rbcsph.cli.main import app
from rbcsph.config.case_files import load_case
from rbcsph.config.models import Case
from rbcsph.errors import InputError

CUDA = ['solver.device="cuda"']


def _refusal(name: str, overrides: list[str]) -> str:
    with pytest.raises(InputError) as exc:
        load_case(name, overrides)
    message = str(exc.value)
    assert "\n" not in message, message
    return message


def test_the_cpu_is_the_default_and_cuda_loads_in_the_simulator():
    case = load_case("dam-break")
    assert case.solver.device == "cpu" and case.output.energy is True
    gpu = load_case("dam-break", CUDA)
    assert gpu.solver.device == "cuda"
    assert gpu.output.energy is False  # left out: false on the GPU (the budget hooks into the CPU's stages)
    # a round trip through model_dump keeps it (as --resume and with_spacing do)
    assert Case.model_validate(gpu.model_dump()).output.energy is False


def test_a_bad_device_names_key_and_value():
    message = _refusal("dam-break", ['solver.device="gpu"'])
    assert 'solver.device = "gpu"' in message and "'cpu', 'cuda'" in message


@pytest.mark.parametrize("name, overrides, named", [
    ("dam-break", ["solver.recipe=paper"], 'solver.integrator = "euler" (from solver.recipe = "paper")'),
    ("dam-break", ['solver.integrator="euler"', 'solver.time_step="fixed"'], 'solver.integrator = "euler"'),
    ("dam-break", ['solver.time_step="fixed"'], 'solver.time_step = "fixed"'),
    ("dam-break", ['solver.wall_model="collisions"'], 'solver.wall_model = "collisions"'),
    ("dam-break", ['solver.wall_gradient="exact"'], 'solver.wall_gradient = "exact"'),
    ("dam-break", ['solver.wall_moment="exact"'], 'solver.wall_moment = "exact"'),
    ("dam-break", ['solver.scheme="artificial-viscosity"'], 'solver.scheme = "artificial-viscosity"'),
    ("hydrostatic", ['solver.formulation="modified"'], 'solver.formulation = "modified"'),
    ("dam-break", ['solver.kernel_correction="free-surface"', "solver.free_surface_zero_pressure=true"],
     'solver.kernel_correction = "free-surface"'),
    ("dam-break", ["solver.free_surface_zero_pressure=true"], "solver.free_surface_zero_pressure = true"),
    ("dam-break", ["solver.shifting.enabled=true"], "solver.shifting.enabled = true"),
    ("dam-break", ["output.energy=true"], "output.energy = true"),
    ("dam-break", ['tank.motion={kind="linear", velocity=[0.1, 0, 0]}'], 'tank.motion = {kind = "linear", ...}'),
    ("dam-break-obstacle", ['obstacles[0].motion={kind="linear", velocity=[0.1, 0, 0]}'], "obstacles[0].motion"),
])
def test_what_the_gpu_does_not_take_is_refused_on_one_line(name, overrides, named):
    load_case(name, overrides)  # the same case runs on the CPU
    message = _refusal(name, CUDA + overrides)
    assert message.startswith(named) and 'with solver.device = "cuda"' in message, message
    assert 'solver.device = "cpu"' in message  # and says how to run it


def test_the_recipe_keys_refused_on_the_gpu_are_the_recipes_values():
    """The device's table (rbcsph.gpu.support.DEVICE_VALUES) takes the recipe "rbcsph"'s value of each of its
    recipe keys: the default case is never refused."""
    from rbcsph.config.recipes import RECIPES
    from rbcsph.gpu.support import DEVICE_VALUES

    for key, value, _ in DEVICE_VALUES:
        assert RECIPES["rbcsph"].get(key, value) == value, key


def test_without_cuda_the_gpu_is_refused_on_one_line(monkeypatch):
    from numba import cuda

    import rbcsph.gpu as gpu

    def no_driver():
        raise RuntimeError("Error at driver init: \n\nCUDA driver library cannot be found.\n:")

    monkeypatch.setattr(cuda, "is_available", lambda: False)
    monkeypatch.setattr(cuda, "list_devices", no_driver)
    assert gpu.cuda_ready() == "no CUDA GPU found (Error at driver init: CUDA driver library cannot be found)"
    message = _refusal("dam-break", CUDA)
    assert message.startswith('solver.device = "cuda": no CUDA GPU found') and "solver.device = \"cpu\"" in message
    with pytest.raises(InputError, match=r"pip install 'rbcsph\[cuda\]'"):
        gpu.require_cuda()
    monkeypatch.setattr(gpu.importlib.util, "find_spec", lambda name, *a: None)
    assert gpu.cuda_ready() == "numba-cuda is not installed (pip install 'rbcsph[cuda]')"
    load_case("dam-break")  # the CPU does not ask


def test_importing_rbcsph_does_not_import_numba_cuda():
    code = ("import sys, rbcsph, rbcsph.api, rbcsph.cli.main\n"
            "from rbcsph.solver.simulation import Simulation\n"
            "from rbcsph.config.case_files import load_case\n"
            "load_case('hydrostatic')\n"
            "print(sorted(m for m in sys.modules if m.startswith(('numba.cuda', 'numba_cuda', 'rbcsph.gpu'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def _one_line_error(args: list[str]) -> str:
    result = CliRunner().invoke(app, args)
    lines = result.output.strip().splitlines()
    assert result.exit_code == 2 and len(lines) == 1 and lines[0].startswith("error: "), result.output
    return lines[0]


def test_device_option_of_run_is_the_key(monkeypatch, tmp_path):
    import rbcsph.solver.runner as runner

    ran = []

    def fake_run(case, out_dir, **kwargs):
        ran.append(case)
        raise InputError("stop here")  # the case was built and checked: nothing more is needed

    monkeypatch.setattr(runner, "run_case", fake_run)
    for device in ("cuda", "cpu"):
        assert _one_line_error(["run", "dam-break", "--out", str(tmp_path), "--device", device]) \
            == "error: stop here"
    assert [c.solver.device for c in ran] == ["cuda", "cpu"]
    assert "Invalid value for '--device'" in _one_line_error(["run", "hydrostatic", "--device", "gpu"])
    assert _one_line_error(["run", "dam-break-paper", "--device", "cuda"]).startswith(
        'error: solver.integrator = "euler" (from solver.recipe = "paper") with solver.device = "cuda"')
    assert not any(tmp_path.iterdir())


def test_device_option_of_bench_and_validate_refuses_before_running(tmp_path):
    assert 'solver.integrator = "euler" (from solver.recipe = "paper")' in _one_line_error(
        ["bench", "--sizes", "600", "--device", "cuda", "--wall-model", "collisions"])
    assert 'solver.scheme = "artificial-viscosity"' in _one_line_error(
        ["bench", "--sizes", "600", "--compare", 'solver.device=cpu,cuda', "--set",
         'solver.scheme="artificial-viscosity"'])
    assert 'solver.integrator = "euler"' in _one_line_error(
        ["validate", "hydrostatic", "--out", str(tmp_path / "h"), "--device", "cuda",
         "--set", 'solver.integrator="euler"', "--set", 'solver.time_step="fixed"'])
    assert 'solver.integrator = "euler" (from solver.recipe = "paper")' in _one_line_error(
        ["validate", "dam-break", "--cases", "dam-break-paper", "--spacings", "0.0228", "--out",
         str(tmp_path / "d"), "--device", "cuda"])
    for command in (["validate", "dam-break-obstacle"], ["validate", "spheric-test2"]):
        assert "output.energy = true" in _one_line_error(
            [*command, "--out", str(tmp_path / "o"), "--device", "cuda", "--set", "output.energy=true"])
    assert "rbcsph budget" in _one_line_error(
        ["budget", "dam-break", "--out", str(tmp_path / "b"), "--set", 'solver.device="cuda"'])


def test_every_command_that_runs_a_case_on_the_gpu_offers_device():
    runner = CliRunner()
    for command in (["run"], ["bench"], ["validate", "dam-break"], ["validate", "hydrostatic"],
                    ["validate", "dam-break-obstacle"], ["validate", "spheric-test2"]):
        result = runner.invoke(app, [*command, "--help"])
        assert result.exit_code == 0 and "--device" in result.output, command


@pytest.mark.slow
def test_bench_on_the_device_reports_its_memory(tmp_path):
    """``rbcsph bench --device cuda`` in the simulator (its worker process inherits NUMBA_ENABLE_CUDASIM): the
    particle-steps per second and the device bytes per particle, no CPU phases."""
    import json

    pytest.importorskip("rbcsph.gpu.simulation")
    out = tmp_path / "bench.json"
    result = CliRunner().invoke(app, ["bench", "--sizes", "600", "--steps", "2", "--warmup", "1", "--threads", "1",
                                      "--device", "cuda", "--json", str(out)])
    assert result.exit_code == 0, result.output
    (r,) = json.loads(out.read_text())["results"]
    assert r["device"] == "cuda" and r["memory"] == "device" and r["phase_share"] is None
    assert r["particle_steps_per_s"] == pytest.approx(r["particles"] / r["step_median_s"])
    assert r["bytes_per_particle"] > 0  # (at 600 particles mostly the walls' tables, a fixed few MB)
    assert "device cuda: B/particle is the GPU memory" in result.output
