"""Benchmark of the neighbour search (``rbcsph.neighbours``).

Times, on a cubic lattice of spacing 1 with the list radius 2.6 + skin 0.2 = 2.8 (about 91 neighbours per
particle, as for SPH with h ~ 1.3 spacing and support 2h):

- ``build``: one :func:`build_neighbour_list` with reused buffers, particles in cell order (the solver keeps
  them so), the cost of a Verlet rebuild;
- ``build (shuffled)``: the same with the particles randomly permuted (rows need sorting, memory access is
  random): what a solver that never re-sorts would pay;
- ``check``: one :meth:`VerletList.needs_rebuild` (the per-step skin test) after a small motion.

Reports the median of ``--repeats`` runs in ns per particle for each thread count. Usage::

    python benchmarks/bench_neighbours.py                     # 32,000 and 1,000,000 particles, 1 and 2 threads
    python benchmarks/bench_neighbours.py --sizes 32000 --repeats 9 --threads 2
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from rbcsph.neighbours import NeighbourBuffers, VerletList, build_neighbour_list, cell_order

CUTOFF = 2.6
SKIN = 0.2


def lattice(n_target: int) -> np.ndarray:
    """About ``n_target`` particles on a cubic lattice of spacing 1 (``round(n^(1/3))^3`` particles)."""
    side = max(1, round(n_target ** (1.0 / 3.0)))
    g = np.arange(side, dtype=np.float64)
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    return np.ascontiguousarray(np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1))


def median_time(fn, repeats: int) -> float:
    """Median wall time of ``fn()`` over ``repeats`` runs (after one warm-up run), in seconds."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def bench(n_target: int, repeats: int, threads: list[int]) -> None:
    pos = lattice(n_target)
    n = pos.shape[0]
    radius = CUTOFF + SKIN
    pos = np.ascontiguousarray(pos[cell_order(pos, radius)])
    shuffled = np.ascontiguousarray(pos[np.random.default_rng(0).permutation(n)])
    buffers = NeighbourBuffers()
    offsets, _ = build_neighbour_list(pos, radius, buffers)
    k = offsets[-1] / n
    verlet = VerletList(SKIN)
    verlet.update(pos, CUTOFF)
    moved = pos + 0.01
    print(f"N = {n:,} (lattice {round(n ** (1 / 3))}^3), radius {radius}, {k:.1f} neighbours/particle, "
          f"list + workspace {verlet.nbytes / n:.0f} B/particle")
    for t in threads:
        numba.set_num_threads(t)
        t_build = median_time(lambda: build_neighbour_list(pos, radius, buffers), repeats)
        t_shuf = median_time(lambda: build_neighbour_list(shuffled, radius, buffers), repeats)
        t_check = median_time(lambda: verlet.needs_rebuild(moved, CUTOFF), max(repeats, 21))
        print(f"  {t} thread(s): build {1e9 * t_build / n:8.1f} ns/particle   "
              f"build (shuffled) {1e9 * t_shuf / n:8.1f} ns/particle   "
              f"check {1e9 * t_check / n:6.2f} ns/particle")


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
