"""CPU time of a step with a rotating box against the same box translating, in one process (issue 17: the
cost of rotating walls in the collision engine, rbcsph.walls.collisions.collide_rotating against collide_moving).

The built-in ``towed-box`` (the paper's walls), its box towed along x as in the case (``translating``), and
the same box towed *and* turning about the vertical axis through its centre at ``--omega`` deg/s
(``rotating``: every wall then goes through the rotating engine, the tank's planes with the identity frame).
After ``--warm`` untimed steps each (Numba compiles), ``--blocks`` blocks of ``--steps`` steps are timed with
``time.process_time``, the two runs taking turns block by block; the drift (the collision engine) is timed
alone too. Prints the median CPU ms per step and per drift of each and their ratios (medians of the
per-block ratios). Run with one thread:

    NUMBA_NUM_THREADS=1 python tools/rotating_collision_cost.py [--spacing 0.02] [--omega 30] [--blocks 8] [--steps 20]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.solver.simulation import Simulation


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spacing", type=float, default=0.02)
    parser.add_argument("--omega", type=float, default=30.0, help="the box's rate of turn [deg/s]")
    parser.add_argument("--blocks", type=int, default=8)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--warm", type=int, default=10)
    args = parser.parse_args()
    base = load_case("towed-box")
    box = base.obstacles[0]
    centre = [0.5 * (a + b) for a, b in zip(box.lo, box.hi)]
    turn = (f"obstacles[0].motion={{kind='linear', velocity=[0.5, 0.0, 0.0], ramp=0.2, "
            f"angular_velocity={args.omega}, axis=[0, 0, 1], centre={centre}}}")
    runs = {"translating": Simulation.from_case(with_spacing(base, args.spacing)),
            "rotating": Simulation.from_case(with_spacing(load_case("towed-box", [turn]), args.spacing))}
    assert runs["rotating"].wall_motion.any_rotates and not runs["translating"].wall_motion.any_rotates
    drift = {name: 0.0 for name in runs}
    for name, sim in runs.items():  # time the drift alone (the collision engine) by wrapping it
        inner = sim._drift

        def timed(inner=inner, name=name):
            t = time.process_time()
            inner()
            drift[name] += time.process_time() - t
        sim._drift = timed
        for _ in range(args.warm):
            sim.step()
    step_ms = {name: [] for name in runs}
    drift_ms = {name: [] for name in runs}
    for _ in range(args.blocks):
        for name, sim in runs.items():
            drift[name] = 0.0
            t = time.process_time()
            for _ in range(args.steps):
                sim.step()
            step_ms[name].append(1e3 * (time.process_time() - t) / args.steps)
            drift_ms[name].append(1e3 * drift[name] / args.steps)
    step_ratio = np.asarray(step_ms["rotating"]) / np.asarray(step_ms["translating"])
    drift_ratio = np.asarray(drift_ms["rotating"]) / np.asarray(drift_ms["translating"])
    print(f"towed-box at {args.spacing} m: {runs['rotating'].state.n} particles; CPU ms per step (median of "
          f"{args.blocks} blocks of {args.steps}): translating {np.median(step_ms['translating']):.2f}, rotating "
          f"{np.median(step_ms['rotating']):.2f}, ratio {np.median(step_ratio):.3f} (blocks {step_ratio.min():.3f} .. "
          f"{step_ratio.max():.3f}); the drift alone: translating {np.median(drift_ms['translating']):.3f}, rotating "
          f"{np.median(drift_ms['rotating']):.3f}, ratio {np.median(drift_ratio):.3f}")


if __name__ == "__main__":
    main()
