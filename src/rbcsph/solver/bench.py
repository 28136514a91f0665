"""Performance benchmark of the dam-break step loop (``rbcsph bench``).

Each measurement runs in a fresh subprocess, so that its peak memory (``ru_maxrss``) and its start-up are
its own:

- the built-in dam break, as shipped unless ``wall_model`` names one of
  :data:`rbcsph.config.case_files.WALL_RECIPES` ("collisions": the paper's walls of ``dam-break-paper``;
  "boundary-integral": the wall integrals as ``dam-break`` is shipped), at a spacing giving about N particles
  (N = 32,000 at the paper's 5.7 mm), dt = min(1e-4 s, 0.8 x the stability limit);
- ``warmup`` steps, then ``steps`` timed steps: median, min and max time per step, particle-steps per
  second, and the share of the phases (neighbour search, neighbour loops, wall integrals, collisions,
  other; :class:`rbcsph.solver.simulation.StepTimers`); then the time
  of one neighbour-list build on its own (median of 3), since few builds fall into a short timed window;
- memory: peak resident memory, and per particle its increase over a baseline taken after a tiny run
  (interpreter, libraries and compiled code);
- start-up: time from process start to the end of the first step, with the Numba cache warm (the tiny
  run included);
  compile time: the same with an empty cache directory (``NUMBA_CACHE_DIR``), measured once.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

PAPER_SPACING = 0.0057
PAPER_PARTICLES = 32_000


def spacing_for(n: int) -> float:
    """Spacing that fills the paper's water column (0.114 x 0.228 x 0.228 m, 1 x 2 x 2 spacings per
    unit) with about n particles, dividing the column exactly [m]."""
    per_unit = max(1, round(20 * (n / PAPER_PARTICLES) ** (1.0 / 3.0)))  # particles along x
    return 0.114 / per_unit


def _worker(n: int, steps: int, warmup: int, threads: int | None, wall_model: str | None = None) -> dict:
    t_proc = time.perf_counter()
    import resource

    from rbcsph.config.case_files import load_case, wall_recipe
    from rbcsph.config.models import with_spacing
    from rbcsph.jit import set_threads
    from rbcsph.solver.setup import derived_constants
    from rbcsph.solver.simulation import Simulation

    used = set_threads(threads)
    # a tiny run first, so that the compiled code and the interpreter are in the memory baseline
    tiny = Simulation.from_case(with_spacing(load_case("dam-break"), 0.0228))
    tiny.step()
    tiny.step()
    del tiny
    baseline_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    dx = spacing_for(n)
    case = with_spacing(load_case("dam-break", wall_recipe(wall_model) if wall_model else ()), dx)
    limit = derived_constants(case).dt_limit
    dt = min(1e-4, 0.8 * limit)
    case = case.model_copy(update={"solver": case.solver.model_copy(update={"dt": dt})})
    sim = Simulation.from_case(case)
    sim.step()
    startup = time.perf_counter() - t_proc
    for _ in range(max(0, warmup - 1)):
        sim.step()
    before = sim.timers.as_dict()
    builds0 = sim.neighbours.n_builds
    times = []
    for _ in range(steps):
        t0 = time.perf_counter()
        sim.step()
        times.append(time.perf_counter() - t0)
    after = sim.timers.as_dict()
    # one neighbour-list build, timed apart: in a few steps from rest the list is usually reused, so the
    # step shares above hardly show its cost (late in the dam break ~20 % of the steps rebuild it)
    builds = []
    for _ in range(3):
        sim.neighbours.invalidate()
        t0 = time.perf_counter()
        sim._refresh_neighbours()
        builds.append(time.perf_counter() - t0)
    total = sum(times)
    share = {k: (after[k] - before[k]) / total for k in after}
    med = statistics.median(times)
    return {"particles": sim.state.n, "wall_model": case.solver.wall_model, "spacing_m": dx, "dt_s": dt,
            "threads": used, "steps": steps,
            "step_median_s": med, "step_min_s": min(times), "step_max_s": max(times),
            "particle_steps_per_s": sim.state.n / med, "phase_share": share,
            "neighbour_builds": sim.neighbours.n_builds - builds0 - len(builds),
            "neighbour_build_median_s": statistics.median(builds),
            "peak_memory_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            "bytes_per_particle": (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - baseline_kb) * 1024.0
            / sim.state.n,
            "startup_to_first_step_s": startup}


def run_worker(n: int, steps: int, warmup: int, threads: int | None, cache_dir: str | None = None,
               wall_model: str | None = None) -> dict:
    """Run :func:`_worker` in a subprocess and return its result."""
    if wall_model is not None:
        from rbcsph.config.case_files import wall_recipe

        wall_recipe(wall_model)  # a wrong name fails here, not in the subprocess
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    args = json.dumps({"n": n, "steps": steps, "warmup": warmup, "threads": threads, "wall_model": wall_model})
    out = subprocess.run([sys.executable, "-m", "rbcsph.solver.bench", args], env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"benchmark worker failed for n = {n}:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def wall_model_ratios(results: list[dict]) -> list[dict]:
    """For each (particles, threads) measured with both wall models: boundary-integral over collisions, as
    the ratio of the medians of their runs' median step times (``--sizes N --sizes N`` repeats a size, and
    the models alternate within each repeat), with the ratio of every repeat."""
    runs: dict = {}
    for r in results:
        runs.setdefault((r["particles"], r["threads"]), {}).setdefault(r["wall_model"], []).append(r["step_median_s"])
    out = []
    for (n, t), by_model in runs.items():
        coll, bi = by_model.get("collisions"), by_model.get("boundary-integral")
        if coll and bi:
            out.append({"particles": n, "threads": t,
                        "ratio": statistics.median(bi) / statistics.median(coll),
                        "repeat_ratios": [b / c for b, c in zip(bi, coll)]})
    return out


def cold_start(threads: int | None) -> float:
    """Seconds to the end of the first step with an empty Numba cache (compilation included)."""
    with tempfile.TemporaryDirectory() as cache:
        return run_worker(4000, 1, 1, threads, cache_dir=cache)["startup_to_first_step_s"]


if __name__ == "__main__":
    a = json.loads(sys.argv[1])
    print(json.dumps(_worker(a["n"], a["steps"], a["warmup"], a["threads"], a.get("wall_model"))))
