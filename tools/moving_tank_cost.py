"""CPU time of a step with a moving tank against the same tank at rest, in one process (issue 17: within
1.2 times), the wall integrals included (the default recipe).

The built-in ``uniform-acceleration`` (a tank accelerated along x, ramped in; the wall integrals in the
tank's frame) and the same case with ``tank.motion`` removed, both set up at the same spacing; after
``--warm`` untimed steps each (Numba compiles), ``--blocks`` blocks of ``--steps`` steps are timed with
``time.process_time`` (which does not count the time the process waits for a core on a loaded machine),
the two runs taking turns block by block. Prints the median CPU ms per step of each and their ratio
(median of the per-block ratios). Run with one thread:

    NUMBA_NUM_THREADS=1 python tools/moving_tank_cost.py [--spacing 0.01] [--blocks 8] [--steps 20] [--per-wall]
        [--set KEY=VALUE]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from rbcsph.config.case_files import load_case
from rbcsph.config.models import Case, with_spacing
from rbcsph.solver.simulation import Simulation


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default="uniform-acceleration")
    parser.add_argument("--spacing", type=float, default=0.01)
    parser.add_argument("--dt", type=float, default=2e-4)
    parser.add_argument("--blocks", type=int, default=8)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--warm", type=int, default=10)
    parser.add_argument("--set", dest="settings", action="append", default=[],
                        help="override a key of the case, e.g. a rotating tank: --set \"tank.motion={kind='sine', "
                        "angle_amplitude=5.0, period=0.8, centre=[0.2, 0.05, 0.15]}\" (repeatable)")
    parser.add_argument("--per-wall", action="store_true", help="time the moving tank on the path of walls that "
                        "move relative to each other (each face with its own motion, the wall flux) instead of "
                        "the tank's frame: the cost of a piston or a towed box")
    args = parser.parse_args()
    moving = with_spacing(load_case(args.case, [f"solver.dt={args.dt}", *args.settings]), args.spacing)
    rest = Case.model_validate({**moving.model_dump(), "tank": {**moving.tank.model_dump(), "motion": None}})
    runs = {"at rest": Simulation.from_case(rest), "moving": Simulation.from_case(moving)}
    if args.per_wall:
        runs["moving"].tank_frame, runs["moving"].per_wall = None, True
    for sim in runs.values():
        for _ in range(args.warm):
            sim.step()
    per_block = {name: [] for name in runs}
    for _ in range(args.blocks):
        for name, sim in runs.items():
            t = time.process_time()
            for _ in range(args.steps):
                sim.step()
            per_block[name].append((time.process_time() - t) / args.steps)
    rest_ms = 1e3 * np.median(per_block["at rest"])
    moving_ms = 1e3 * np.median(per_block["moving"])
    ratios = np.asarray(per_block["moving"]) / np.asarray(per_block["at rest"])
    sim = runs["moving"]
    path = ("rotating tank" if sim.per_wall and sim.wall_motion.rotates else "per-wall" if sim.per_wall
            else "tank frame" if sim.tank_frame is not None else "collisions")
    print(f"{args.case}: {runs['moving'].state.n} particles, wall model {moving.solver.wall_model} ({path}); CPU ms per "
          f"step (median of {args.blocks} blocks of {args.steps}): at rest {rest_ms:.2f}, moving {moving_ms:.2f}; "
          f"ratio moving / at rest: median {np.median(ratios):.3f} (blocks {ratios.min():.3f} .. {ratios.max():.3f})")


if __name__ == "__main__":
    main()
