"""CPU time of a step with the lattice-consistent wall gradient against the exact one, in one process
(``solver.wall_gradient``, docs/validation.md section 21; any other key of two values with ``--key``,
``--values``, several keys as comma-separated lists: ``--key solver.wall_moment,solver.gradient_normalisation
--values exact,off lattice,lattice`` for section 22).

The built-in ``dam-break`` at 8,788 particles (spacing a/13) and the paper's still water at 20^3, each
built twice (``exact``, ``lattice``); after 5 untimed steps each, blocks of 10 steps of each in turn,
``--blocks`` blocks (default 5); ``time.process_time`` per step (it does not count the time the process
waits for a core on a loaded machine). Prints the medians and their ratio. Run with one thread:

    NUMBA_NUM_THREADS=1 python tools/wall_gradient_cost.py
"""

from __future__ import annotations

import argparse
import statistics
import time

from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.solver.simulation import Simulation

CASES = {"dam-break, 8,788 particles": ("dam-break", 0.114 / 13),
         "still water 20^3, standard form": ("hydrostatic", 0.05)}


def _sim(name: str, spacing: float, key: str, value: str) -> Simulation:
    """The case with ``key=value``; several keys and their values as comma-separated lists."""
    overrides = [f"{k}={v}" for k, v in zip(key.split(","), value.split(","), strict=True)]
    if name == "hydrostatic":
        overrides.append("solver.formulation=standard")
    sim = Simulation.from_case(with_spacing(load_case(name, overrides), spacing))
    for _ in range(5):
        sim.step()
    return sim


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blocks", type=int, default=5)
    parser.add_argument("--key", default="solver.wall_gradient", help="the case key compared")
    parser.add_argument("--values", nargs=2, default=["exact", "lattice"], metavar=("BASE", "NEW"),
                        help="its two values, the base first")
    args = parser.parse_args()
    base, new = args.values
    for label, (name, spacing) in CASES.items():
        sims = {g: _sim(name, spacing, args.key, g) for g in (base, new)}
        times = {g: [] for g in sims}
        for _ in range(args.blocks):
            for g, sim in sims.items():
                for _ in range(10):
                    t = time.process_time()
                    sim.step()
                    times[g].append(time.process_time() - t)
        med = {g: statistics.median(v) for g, v in times.items()}
        print(f"{label}: CPU time per step, median of {len(times[base])}: {args.key} = {base} "
              f"{1e3 * med[base]:.1f} ms, {new} {1e3 * med[new]:.1f} ms; ratio {med[new] / med[base]:.3f}")


if __name__ == "__main__":
    main()
