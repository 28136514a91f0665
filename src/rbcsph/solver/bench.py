"""Performance benchmark of the step loop (``rbcsph bench``), and the cost of one value of a case key against
another (``rbcsph bench --compare KEY=A,B``).

Each measurement runs in a fresh subprocess, so that its peak memory (``ru_maxrss``), its start-up and its
compiled code are its own (:func:`run_worker`):

- the case: the built-in dam break unless another is named, with the ``--set`` overrides and those of the
  variant applied; then either respaced to about N particles (the dam break only, :func:`spacing_for`:
  N = 32,000 at the paper's 5.7 mm, dt = min(the case's dt, 0.8 x the stability limit)), or respaced to a
  given spacing (every fluid block), or as the case gives it;
- ``warmup`` steps, then ``steps`` timed steps: median, min and max wall-clock time per step, the median CPU
  time per step (``time.process_time``: it leaves out the time the process waits for a core on a shared
  machine, and adds up the threads), particle-steps per second, and the share of the phases (neighbour
  search, neighbour loops, wall integrals, collisions, other;
  :class:`rbcsph.solver.timers.StepTimers`); then the time of one neighbour-list build on its own
  (median of 3), since few builds fall into a short timed window;
- the cost to solution: the simulated time the timed steps covered, hence the steps per simulated second
  and the cost of a simulated second, ``steps_per_simulated_s x step_median_s`` (with the adaptive step,
  ``solver.time_step = "adaptive"``, the steps are as long as the flow allows at that moment of the run: a
  few steps from rest say little of a whole run's; ``rbcsph run``'s summary gives the steps' dt over a run);
- memory: peak resident memory, and per particle its increase over a baseline taken after a tiny run
  (interpreter, libraries and compiled code);
- start-up: time from process start to the end of the first step, with the Numba cache warm (the tiny
  run included); compile time: the same with an empty cache directory (``NUMBA_CACHE_DIR``), measured once.

On the GPU (``solver.device = "cuda"``, ``rbcsph bench --device cuda``) the same steps are timed; the wall time
of a step is the device's, since :meth:`rbcsph.gpu.simulation.CudaSimulation.step` ends with a small
device-to-host copy (a synchronisation). The memory per particle is then the device memory the simulation
allocated (``device_bytes / N``), the phases and the neighbour-list builds (CPU stages) are not measured, and
no CPU memory baseline is taken. The particle counts of the issue's GPU figures are ``--sizes 1000000 4000000
16000000`` (:func:`spacing_for`: 1,000,188, 4,000,000 and 16,078,716 particles).

Comparing (:func:`parse_compare`, :func:`comparison`): the variants A, B, ... (each a set of ``--set``
overrides) run alternately, A, B, A, B, ..., ``repeat`` rounds, so that a change of the machine's load
falls on all of them alike. Each run gives its median step time m; a variant's time is the median of its
runs' m, and the cost of B against A is the ratio of those medians,

    ratio(B / A) = median_i m_B,i / median_i m_A,i,

given with each round's m_B,i / m_A,i (the spread is the noise of the machine) and the same ratio of the
CPU times.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass

from rbcsph.errors import InputError

PAPER_SPACING = 0.0057
PAPER_PARTICLES = 32_000
#: the case ``rbcsph bench`` times unless told otherwise, and the one ``--sizes`` respaces
BENCH_CASE = "dam-break"
_COMPARE_SYNTAX = "expected KEY=A,B (a case key and two or more values), e.g. solver.pair_cache=float32,float64"


def spacing_for(n: int) -> float:
    """Spacing that fills the paper's water column (0.114 x 0.228 x 0.228 m, 1 x 2 x 2 spacings per
    unit) with about n particles, dividing the column exactly [m]."""
    per_unit = max(1, round(20 * (n / PAPER_PARTICLES) ** (1.0 / 3.0)))  # particles along x
    return 0.114 / per_unit


# --------------------------------------------------------------------------------------------------
# Variants
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Variant:
    """One set-up of a comparison: its label (``KEY=VALUE``, or a wall model's name) and its overrides."""

    label: str
    overrides: tuple[str, ...]


def split_values(text: str) -> list[str]:
    """``'a,[1, 2],{x = 1, y = 2}'`` -> ``['a', '[1, 2]', '{x = 1, y = 2}']``: split at the commas outside
    brackets, braces and quotes, so that a value may be any TOML value."""
    values, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(text):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            values.append(text[start:i].strip())
            start = i + 1
    values.append(text[start:].strip())
    return values


def parse_compare(specs: list[str]) -> list[Variant]:
    """The variants of ``--compare KEY=A,B[,C...]`` (repeatable: the i-th variant sets every key to its
    i-th value, so ``--compare k1=a,b --compare k2=c,d`` compares {k1=a, k2=c} with {k1=b, k2=d}).
    A malformed option raises :class:`InputError` (one line); the keys and values themselves are checked
    against the case by :func:`check_variants`."""
    columns = []
    for spec in specs:
        key, eq, rest = spec.partition("=")
        values = split_values(rest) if eq else []
        if not key.strip() or len(values) < 2 or not all(values):
            raise InputError(f"--compare {spec!r}: {_COMPARE_SYNTAX}")
        columns.append([f"{key.strip()}={value}" for value in values])
    counts = {len(c) for c in columns}
    if len(counts) > 1:
        raise InputError(f"--compare: every option needs the same number of values (given {sorted(counts)}): "
                         "the i-th values of all of them make the i-th variant")
    return [Variant("; ".join(row), tuple(row)) for row in zip(*columns)]


def wall_model_variants(models: list[str]) -> list[Variant]:
    """``--wall-model NAME`` (repeatable): one variant per wall model, with the overrides of its recipe
    (:data:`rbcsph.config.case_files.WALL_RECIPES`); an unknown name raises :class:`InputError`."""
    from rbcsph.config.case_files import wall_recipe

    return [Variant(model, wall_recipe(model)) for model in models]


def check_variants(case: str, settings: list[str], variants: list[Variant], spacing: float | None = None) -> None:
    """Load ``case`` with ``settings`` and each variant's overrides, so that an unknown key or a wrong value
    fails here, on one line, before anything is measured."""
    from rbcsph.config.case_files import load_case, respace

    for variant in variants or [Variant("", ())]:
        loaded = load_case(case, [*settings, *variant.overrides])
        if spacing is not None:
            respace(loaded, spacing)


# --------------------------------------------------------------------------------------------------
# One measurement (in its own process)
# --------------------------------------------------------------------------------------------------
def _worker(n: int | None, steps: int, warmup: int, threads: int | None, case_name: str = BENCH_CASE,
            overrides: tuple[str, ...] = (), spacing: float | None = None) -> dict:
    """One measurement, in this process (the module docstring says what): the memory baseline, the case set
    up and its first step (the start-up, from this call on, imports included), ``warmup - 1`` more steps,
    ``steps`` timed ones and three neighbour-list builds."""
    t_proc = time.perf_counter()
    import resource

    from rbcsph.jit import set_threads
    from rbcsph.solver.simulation import Simulation

    used = set_threads(threads)
    case = _bench_case(case_name, overrides, n, spacing)
    on_gpu = case.solver.device == "cuda"
    baseline_kb = None if on_gpu else _memory_baseline()
    sim = Simulation.from_case(case)
    sim.step()
    startup = time.perf_counter() - t_proc
    for _ in range(max(0, warmup - 1)):
        sim.step()
    before = None if on_gpu else sim.timers.as_dict()
    builds0 = None if on_gpu else sim.neighbours.n_builds
    t_sim = sim.time
    # on the GPU each step ends with a device-to-host copy (CudaSimulation.step), so its wall time is the
    # device's: no further synchronisation is needed here
    times, cpu = _timed_steps(sim, steps)
    simulated = sim.time - t_sim
    med = statistics.median(times)
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    n_sim = sim.state.n
    if on_gpu:  # the CPU stages' timers and neighbour list are not the GPU's
        share, builds, builds_done = None, None, None
        device_bytes = getattr(sim, "device_bytes", None)
        per_particle = device_bytes / n_sim if device_bytes is not None else None
    else:
        after = sim.timers.as_dict()
        builds = _timed_builds(sim)
        builds_done = sim.neighbours.n_builds - builds0 - len(builds)
        share = {k: (after[k] - before[k]) / sum(times) for k in after}
        per_particle = (peak_kb - baseline_kb) * 1024.0 / n_sim
    return {"case": case_name, "overrides": list(overrides), "particles": n_sim, "device": case.solver.device,
            "wall_model": case.solver.wall_model, "spacing_m": sim.const.spacing, "dt_s": sim.dt,
            "threads": used, "steps": steps,
            "step_median_s": med, "step_min_s": min(times), "step_max_s": max(times),
            "step_cpu_median_s": statistics.median(cpu),
            "particle_steps_per_s": n_sim / med, "phase_share": share,
            "time_step": case.solver.time_step, "simulated_s": simulated,
            "steps_per_simulated_s": steps / simulated if simulated > 0 else None,
            "cost_per_simulated_s": med * steps / simulated if simulated > 0 else None,
            "neighbour_builds": builds_done,
            "neighbour_build_median_s": statistics.median(builds) if builds else None,
            "peak_memory_MB": peak_kb / 1024.0, "bytes_per_particle": per_particle,
            "memory": "device" if on_gpu else "host",
            "startup_to_first_step_s": startup}


def _memory_baseline() -> int:
    """Peak resident memory [kB] after a tiny run, so that the compiled code and the interpreter are in it."""
    import resource

    from rbcsph.config.case_files import load_case
    from rbcsph.config.models import with_spacing
    from rbcsph.solver.simulation import Simulation

    tiny = Simulation.from_case(with_spacing(load_case(BENCH_CASE), 0.0228))
    tiny.step()
    tiny.step()
    del tiny
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def _bench_case(case_name: str, overrides: tuple[str, ...], n: int | None, spacing: float | None):
    """``case_name`` with ``overrides``, respaced to about ``n`` particles (the dam break; dt at most 0.8 of its
    stability limit) or to ``spacing``, or as it is when both are None."""
    from rbcsph.config.case_files import load_case, respace
    from rbcsph.config.models import with_spacing
    from rbcsph.solver.setup import derived_constants

    case = load_case(case_name, overrides)
    if n is not None:
        case = with_spacing(case, spacing_for(n))
        dt = min(case.solver.dt, 0.8 * derived_constants(case).dt_limit)
        case = case.model_copy(update={"solver": case.solver.model_copy(update={"dt": dt})})
    elif spacing is not None:
        case = respace(case, spacing)
    return case


def _timed_steps(sim, steps: int) -> tuple[list[float], list[float]]:
    """Wall-clock and CPU seconds of each of ``steps`` steps."""
    times, cpu = [], []
    for _ in range(steps):
        t0, c0 = time.perf_counter(), time.process_time()
        sim.step()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return times, cpu


def _timed_builds(sim, count: int = 3) -> list[float]:
    """Seconds of ``count`` neighbour-list builds, timed apart: in a few steps from rest the list is usually
    reused, so the step shares hardly show its cost (late in the dam break ~20 % of the steps rebuild it)."""
    builds = []
    for _ in range(count):
        sim.neighbours.invalidate()
        t0 = time.perf_counter()
        sim._refresh_neighbours()
        builds.append(time.perf_counter() - t0)
    return builds


def run_worker(n: int | None, steps: int, warmup: int, threads: int | None, cache_dir: str | None = None,
               case: str = BENCH_CASE, overrides: tuple[str, ...] = (), spacing: float | None = None) -> dict:
    """Run :func:`_worker` in a subprocess and return its result: ``case`` with ``overrides`` (``--set``
    strings), respaced to about ``n`` particles (the dam break) or to ``spacing``, or as it is when both are
    None."""
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    args = json.dumps({"n": n, "steps": steps, "warmup": warmup, "threads": threads, "case": case,
                       "overrides": list(overrides), "spacing": spacing})
    out = subprocess.run([sys.executable, "-m", "rbcsph.solver.bench", args], env=env, capture_output=True, text=True)
    if out.returncode != 0:
        what = f"{n} particles" if n is not None else f"{case}"
        raise RuntimeError(f"benchmark worker failed for {what} {' '.join(overrides)}:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def comparison(runs: list[list[dict]], variants: list[Variant]) -> dict:
    """The comparison of ``variants`` from their runs (``runs[v]``: the results of variant v, one per round):
    each variant's median over its runs of their median step time (wall clock and CPU), and the ratio of
    each variant's to the first's, with the ratio of every round (see the module docstring)."""
    rows = []
    for variant, results in zip(variants, runs):
        wall = [r["step_median_s"] for r in results]
        cpu = [r["step_cpu_median_s"] for r in results]
        solution = [r.get("cost_per_simulated_s") for r in results]
        solution = statistics.median(solution) if solution and None not in solution else None
        rows.append({"label": variant.label, "overrides": list(variant.overrides), "runs_step_median_s": wall,
                     "step_median_s": statistics.median(wall), "step_cpu_median_s": statistics.median(cpu),
                     "cost_per_simulated_s": solution})
    base, base_runs = rows[0], runs[0]
    ratios = [{"label": row["label"], "ratio": row["step_median_s"] / base["step_median_s"],
               "cpu_ratio": row["step_cpu_median_s"] / base["step_cpu_median_s"],
               "solution_ratio": (row["cost_per_simulated_s"] / base["cost_per_simulated_s"]
                                  if row["cost_per_simulated_s"] and base["cost_per_simulated_s"] else None),
               "round_ratios": [r["step_median_s"] / b["step_median_s"] for r, b in zip(results, base_runs)]}
              for row, results in zip(rows[1:], runs[1:])]
    first = runs[0][0]
    return {"case": first["case"], "particles": first["particles"], "threads": first["threads"],
            "rounds": len(base_runs), "variants": rows, "ratios": ratios}


def cold_start(threads: int | None) -> float:
    """Seconds to the end of the first step with an empty Numba cache (compilation included)."""
    with tempfile.TemporaryDirectory() as cache:
        return run_worker(4000, 1, 1, threads, cache_dir=cache)["startup_to_first_step_s"]


if __name__ == "__main__":
    a = json.loads(sys.argv[1])
    print(json.dumps(_worker(a["n"], a["steps"], a["warmup"], a["threads"], a["case"], tuple(a["overrides"]),
                             a["spacing"])))
