"""Regression guards for the speed of the step loop that cannot flake (no wall-clock thresholds).

- The neighbour list is reused over several steps (Verlet skin): a dam break at 11.4 mm rebuilds it far
  less often than every step.
- A step makes no Python-level allocation of particle arrays: no block traced by ``tracemalloc`` over
  many steps is near the size of one particle array (numpy reports its allocations to tracemalloc).
"""

from __future__ import annotations

import tracemalloc

import pytest

from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.solver.search import REORDER_EVERY
from rbcsph.solver.simulation import Simulation


def coarse_sim(skin: float | None = None) -> Simulation:
    case = with_spacing(load_case("dam-break"), 0.0114)
    if skin is not None:
        case = case.model_copy(update={"solver": case.solver.model_copy(update={"skin": skin})})
    return Simulation.from_case(case)


@pytest.mark.slow
def test_neighbour_list_is_reused():
    sim = coarse_sim()
    steps = 300
    for _ in range(steps):
        sim.step()
    # forced rebuilds: one per re-sort (every REORDER_EVERY steps); the skin must absorb the rest
    forced = steps // REORDER_EVERY + 1
    assert sim.neighbours.n_builds <= forced + steps // 5, sim.neighbours.n_builds


def test_step_allocates_no_particle_arrays():
    """Steps 35..94 (after the first Shepard filter has allocated its work array, before the re-sort at
    step 100) allocate no block of the size of a particle array; the total traced growth (small Python
    objects of the Numba calls) stays below one particle array."""
    sim = coarse_sim()
    for _ in range(35):
        sim.step()
    one_array = sim.state.n * 8  # bytes of one (N,) float64 array
    tracemalloc.start()
    try:
        start, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        for _ in range(REORDER_EVERY - 40):
            sim.step()
        end, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    # a temporary array allocated and freed inside a step raises the peak above the end state
    assert peak - end < one_array / 2, (peak, end)
    # memory kept alive (a per-step cache, a list that grows) raises the end state
    assert end - start < one_array, (start, end)


@pytest.mark.slow
def test_results_do_not_depend_on_the_skin(monkeypatch):
    """The per-particle, speed-dependent skin changes which pairs the list carries beyond the support and
    when it is rebuilt, never a result: the run equals, bit for bit, one with the uniform smallest skin
    (SKIN_LOOKAHEAD = 0), through rebuilds at different steps and a re-sort."""
    import numpy as np

    from rbcsph.solver import search

    steps = 130
    speed_skin = coarse_sim(skin=0.01)  # a thin smallest skin, so that the lists are rebuilt often
    for _ in range(steps):
        speed_skin.step()
    monkeypatch.setattr(search, "SKIN_LOOKAHEAD", 0.0)
    uniform = coarse_sim(skin=0.01)
    for _ in range(steps):
        uniform.step()
    assert speed_skin.neighbours.n_builds < uniform.neighbours.n_builds  # the point of the wider skins
    a, b = speed_skin.snapshot_arrays(), uniform.snapshot_arrays()
    for name in ("ids", "pos", "vel", "rho", "h"):
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.mark.slow
def test_pair_cache_settings_agree_closely():
    """The three pair-cache settings run the same physics: after 60 steps of the coarse dam break the
    positions agree to far below the spacing (float32 against float64: rounding of the kept kernel values;
    "off" against float64: the kernel width of the forces is h_{n+1} instead of h_n)."""
    import numpy as np

    def run(setting: str) -> np.ndarray:
        # the Euler step, whose pair cache this is (the symplectic step does not read it)
        case = with_spacing(load_case("dam-break", ["solver.integrator=euler", "solver.time_step=fixed"]), 0.0114)
        case = case.model_copy(update={"solver": case.solver.model_copy(update={"pair_cache": setting})})
        sim = Simulation.from_case(case)
        for _ in range(60):
            sim.step()
        return sim.fields()["position"]

    ref = run("float64")
    for setting in ("float32", "off"):
        diff = np.abs(run(setting) - ref).max()
        # different numbers, the same motion (spacing 1.1e-2 m; "off" against float64 measured 1.07e-6 m with
        # the lattice wall gradient of the recipe, whose tables are at the initial h, 4.7e-8 m with the exact one)
        assert 0.0 < diff < 3e-6, (setting, diff)
