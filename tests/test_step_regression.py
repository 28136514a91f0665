"""Regression guards for the speed of the step loop that cannot flake (no wall-clock thresholds).

- The neighbour list is reused over several steps (Verlet skin): a dam break at 11.4 mm rebuilds it far
  less often than every step.
- A step makes no Python-level allocation of particle arrays: no block traced by ``tracemalloc`` over
  many steps is near the size of one particle array (numpy reports its allocations to tracemalloc).
"""

from __future__ import annotations

import tracemalloc

from rbcsph.case_files import load_case
from rbcsph.config import with_spacing
from rbcsph.simulation import REORDER_EVERY, Simulation


def coarse_sim() -> Simulation:
    return Simulation.from_case(with_spacing(load_case("dam-break"), 0.0114))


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
