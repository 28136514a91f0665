"""Step cost of particle shifting: the built-in dam break with solver.shifting off and on, interleaved in
one process (blocks of steps of each in turn, so that the load of a shared machine falls on both alike),
as ``rbcsph bench`` sets up the case (a spacing for about N particles, dt = min(1e-4 s, 0.8 x the limit)).

    NUMBA_NUM_THREADS=1 python tools/shifting_cost.py [N] [BLOCKS] [STEPS_PER_BLOCK]

Prints the median time per step of each, their ratio (on / off), and the ratio of every block pair.
"""

from __future__ import annotations

import statistics
import sys
import time

from rbcsph.solver.bench import spacing_for
from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.jit import set_threads
from rbcsph.solver.setup import derived_constants
from rbcsph.solver.simulation import Simulation


def simulation(n: int, shifting: bool) -> Simulation:
    case = with_spacing(load_case("dam-break", [f"solver.shifting.enabled={'true' if shifting else 'false'}"]),
                        spacing_for(n))
    dt = min(1e-4, 0.8 * derived_constants(case).dt_limit)
    return Simulation.from_case(case.model_copy(update={"solver": case.solver.model_copy(update={"dt": dt})}))


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 4000
    blocks = int(sys.argv[2]) if len(sys.argv) > 2 else 6
    per_block = int(sys.argv[3]) if len(sys.argv) > 3 else 20
    threads = set_threads(None)
    sims = {"off": simulation(n, False), "on": simulation(n, True)}
    for sim in sims.values():
        for _ in range(5):
            sim.step()
    times = {"off": [], "on": []}
    pairs = []
    for _ in range(blocks):
        block = {}
        for name, sim in sims.items():
            t0 = time.perf_counter()
            for _ in range(per_block):
                sim.step()
            block[name] = (time.perf_counter() - t0) / per_block
            times[name].append(block[name])
        pairs.append(block["on"] / block["off"])
    off, on = statistics.median(times["off"]), statistics.median(times["on"])
    print(f"dam break, {sims['off'].state.n} particles, {threads} thread(s), {blocks} blocks of {per_block} steps")
    print(f"step median: shifting off {1e3 * off:.2f} ms, on {1e3 * on:.2f} ms, ratio {on / off:.3f}")
    print("block ratios: " + ", ".join(f"{r:.3f}" for r in pairs))


if __name__ == "__main__":
    main()
