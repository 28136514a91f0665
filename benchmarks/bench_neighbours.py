"""Benchmark of the neighbour search (``rbcsph.solver.neighbours``).

Times, on a cubic lattice of spacing 1 with the list radius 2.6 + skin 0.2 = 2.8 (80 neighbours per interior
particle, as for SPH with h ~ 1.3 spacing and support 2h):

- ``build``: one :func:`build_neighbour_list` with reused buffers, particles in cell order (the solver keeps
  them so), the cost of a Verlet rebuild;
- ``build (drifted)``: particles sorted, then moved by up to 0.3 spacing (some change cell, so rows need
  a little sorting): a rebuild some time after the solver last re-sorted;
- ``build (shuffled)``: the particles randomly permuted (rows need a full sort, memory access is random):
  what a solver that never re-sorts would pay;
- ``check``: one :meth:`VerletList.needs_rebuild` (the per-step skin test) after a small motion;
- ``cell_order``: the permutation that re-sorts drifted particles by cell (the solver then applies it to
  its arrays, and the next build is a ``build``, not a ``build (drifted)``).

Reports the median (and min) of ``--repeats`` runs in ns per particle for each thread count. Usage::

    python benchmarks/bench_neighbours.py               # 32,000 and 1,000,000 particles, 1 and 2 threads
    python benchmarks/bench_neighbours.py --sizes 32000 --repeats 9 --threads 2
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from rbcsph.solver.neighbours import NeighbourBuffers, VerletList, build_neighbour_list, cell_order

CUTOFF = 2.6
SKIN = 0.2


def lattice(n_target: int) -> np.ndarray:
    """About ``n_target`` particles on a cubic lattice of spacing 1 (``round(n^(1/3))^3`` particles)."""
    side = max(1, round(n_target ** (1.0 / 3.0)))
    g = np.arange(side, dtype=np.float64)
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    return np.ascontiguousarray(np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1))


def timed(fn, repeats: int) -> tuple[float, float]:
    """(median, min) wall time of ``fn()`` over ``repeats`` runs after one warm-up run, in seconds."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), float(np.min(times))


def bench(n_target: int, repeats: int, threads: list[int]) -> None:
    pos = lattice(n_target)
    n = pos.shape[0]
    radius = CUTOFF + SKIN
    rng = np.random.default_rng(0)
    pos = np.ascontiguousarray(pos[cell_order(pos, radius)])
    cases = {
        "build": pos,
        "build (drifted)": pos + rng.uniform(-0.3, 0.3, pos.shape),
        "build (shuffled)": np.ascontiguousarray(pos[rng.permutation(n)]),
    }
    buffers = NeighbourBuffers()
    offsets, _ = build_neighbour_list(pos, radius, buffers)
    verlet = VerletList(SKIN)
    verlet.update(pos, CUTOFF)
    moved = pos + 0.01
    print(
        f"N = {n:,} (lattice {round(n ** (1 / 3))}^3, spacing 1), radius {CUTOFF} + {SKIN}, "
        f"{offsets[-1] / n:.1f} neighbours/particle, list + workspace {verlet.nbytes / n:.0f} B/particle"
    )
    print("  ns per particle, median (min) of", repeats, "runs")
    for t in threads:
        numba.set_num_threads(t)
        cols = []
        for name, p in cases.items():
            med, low = timed(lambda p=p: build_neighbour_list(p, radius, buffers), repeats)
            cols.append(f"{name} {1e9 * med / n:7.1f} ({1e9 * low / n:6.1f})")
        med, low = timed(lambda: verlet.needs_rebuild(moved, CUTOFF), max(repeats, 21))
        cols.append(f"check {1e9 * med / n:5.2f} ({1e9 * low / n:5.2f})")
        med, low = timed(lambda: cell_order(cases["build (drifted)"], radius), repeats)
        cols.append(f"cell_order {1e9 * med / n:5.1f} ({1e9 * low / n:5.1f})")
        print(f"  {t} thread(s): " + "   ".join(cols))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[32_000, 1_000_000])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    threads = [t for t in args.threads if t <= numba.config.NUMBA_NUM_THREADS]
    for n in args.sizes:
        bench(n, args.repeats, threads)


if __name__ == "__main__":
    main()
