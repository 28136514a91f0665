"""Benchmark of the collision engine: ``collide_particles`` for N particles in a closed tank, one step.

Particles are uniform in the valid region of the unit tank (centres at least r = 0.005 m from the walls),
velocities Gaussian (1 m/s per component), and the step dt = 0.0125 s is small (|V| dt is about 1 % of
the tank) so that a few per cent of the particles hit a wall in the step, as near the walls of an SPH
run. Each repeat starts from the same positions and velocities (the copy is not timed).

    python benchmarks/bench_collisions.py [--n 1000000] [--repeats 7] [--threads 1,all]

Prints the median (min, max) time in ns per particle per step for each thread count.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

from rbcsph.jit import set_threads
from rbcsph.walls.collisions import MAX_PASSES, collide_particles, tank_planes


def setup(n: int, seed: int = 12345, radius: float = 0.005, dt: float = 0.0125):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(radius, 1.0 - radius, size=(n, 3))
    vel = rng.normal(0.0, 1.0, size=(n, 3))
    return pos, vel, dict(dt=dt, radius=radius, planes=tank_planes(1.0, 1.0, 1.0),
                          boxes=np.zeros((0, 6)), cr=0.9, cf=0.1)


def time_steps(pos0, vel0, params, repeats: int) -> tuple[list[float], np.ndarray]:
    n = pos0.shape[0]
    ncoll = np.zeros(n, dtype=np.int32)
    pos, vel = pos0.copy(), vel0.copy()
    collide_particles(pos, vel, params["dt"], params["radius"], params["planes"], params["boxes"],
                      params["cr"], params["cf"], MAX_PASSES, ncoll)  # compile / load from cache, warm up
    times = []
    for _ in range(repeats):
        np.copyto(pos, pos0)
        np.copyto(vel, vel0)
        t0 = time.perf_counter()
        bad = collide_particles(pos, vel, params["dt"], params["radius"], params["planes"],
                                params["boxes"], params["cr"], params["cf"], MAX_PASSES, ncoll)
        times.append(time.perf_counter() - t0)
        assert bad == -1
    return times, ncoll


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1_000_000, help="number of particles")
    parser.add_argument("--repeats", type=int, default=7, help="timed repeats per thread count")
    parser.add_argument("--threads", default="1,all",
                        help="comma-separated thread counts; 'all' = every Numba thread")
    args = parser.parse_args(argv)

    import numba

    all_threads = numba.config.NUMBA_NUM_THREADS
    counts = [all_threads if t.strip() == "all" else int(t) for t in args.threads.split(",")]
    pos0, vel0, params = setup(args.n)
    print(f"collide_particles: N = {args.n}, 6 walls, r = {params['radius']} m, dt = {params['dt']} s, "
          f"{args.repeats} repeats; {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPUs, numba {numba.__version__}")
    for nt in counts:
        set_threads(nt)
        times, ncoll = time_steps(pos0, vel0, params, args.repeats)
        ns = [t / args.n * 1e9 for t in times]
        frac = np.count_nonzero(ncoll) / args.n
        print(f"threads = {nt:2d}: {statistics.median(ns):6.2f} ns/particle/step "
              f"(min {min(ns):.2f}, max {max(ns):.2f}); {100 * frac:.2f} % of particles collided "
              f"(max {ncoll.max()} collisions)")


if __name__ == "__main__":
    main()
