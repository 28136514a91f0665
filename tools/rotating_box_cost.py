"""CPU time of a step with a box that rotates on its own against the same box translating, in one process
(issue 17, item 3: within 1.2 times), the default recipe (the wall integrals: the rotating box's part of
the wall fields in its own frame, :func:`rbcsph.walls.integrals.rigid_body_fields`, added to the other
walls'; the translating box among them, :func:`rbcsph.walls.integrals.wall_fields_moving`).

The tank of ``galilean-tank`` made 0.6 x 0.4 x 0.4 m, at rest, water 0.12 m deep, a box 0.08 x 0.06 x 0.04 m
just above the water (z from 0.13 m: the top layers of the water have it in their support) turning about
the vertical through its centre at ``--omega`` deg/s, or moving along x at ``--speed`` m/s. After ``--warm``
untimed steps each (Numba compiles), ``--blocks`` blocks of ``--steps`` steps are timed with
``time.process_time``, the two runs taking turns block by block. Prints the median CPU ms per step of each,
the median of the per-block ratios, and the same for the rates alone (the step's two rate sweeps with their
wall fields, ``Simulation._rates``) and for the wall fields alone (``Simulation.wall_terms``), both CPU time
too. Run with one thread:

    NUMBA_NUM_THREADS=1 python tools/rotating_box_cost.py [--spacing 0.01] [--blocks 8] [--steps 20] [--submerged]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from rbcsph.config.case_files import load_case
from rbcsph.solver.simulation import Simulation

BOX = "lo=[0.26, 0.17, 0.13], hi=[0.34, 0.23, 0.17]"
#: --submerged: a box 0.06 m wide in a slot between two water blocks 0.3 m deep, its faces 0.015 m from them
SUBMERGED = "lo=[0.27, 0.17, 0.1], hi=[0.33, 0.23, 0.2]"


def case(spacing: float, dt: float, motion: str, submerged: bool = False):
    water = ["fluid[0].hi=[0.6, 0.4, 0.12]"]
    if submerged:
        water = ["fluid=[{lo=[0, 0, 0], hi=[0.26, 0.4, 0.3], spacing=0.01}, {lo=[0.34, 0, 0], hi=[0.6, 0.4, 0.3], "
                 "spacing=0.01}]"]
    return load_case("galilean-tank", [
        "tank.size=[0.6, 0.4, 0.4]", "tank.motion={kind='linear'}", *water,
        *[f"fluid[{k}].spacing={spacing}" for k in range(2 if submerged else 1)], f"solver.dt={dt}",
        "solver.recipe=rbcsph", "solver.formulation=standard", "solver.artificial_pressure.enabled=true",
        f"obstacles=[{{{SUBMERGED if submerged else BOX}, motion={motion}}}]"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spacing", type=float, default=0.01)
    parser.add_argument("--dt", type=float, default=2e-4)
    parser.add_argument("--omega", type=float, default=90.0, help="the rotating box's angular velocity [deg/s]")
    parser.add_argument("--speed", type=float, default=0.1, help="the translating box's speed [m/s]")
    parser.add_argument("--blocks", type=int, default=8)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--warm", type=int, default=10)
    parser.add_argument("--submerged", action="store_true", help="the box in the water, 0.1 m under the surface, "
                        "in a slot between two blocks of water (which collapse into it): rocking by 10 deg about "
                        "the vertical (period 0.5 s) against sliding along y by 5 mm (the same period)")
    args = parser.parse_args()
    turning = (f"{{kind='linear', angular_velocity={args.omega}, centre=[0.3, 0.2, 0.15], axis=[0, 0, 1]}}")
    towed = f"{{kind='linear', velocity=[{args.speed}, 0, 0]}}"
    if args.submerged:
        turning = "{kind='sine', angle_amplitude=10.0, period=0.5, centre=[0.3, 0.2, 0.15], axis=[0, 0, 1]}"
        towed = "{kind='sine', amplitude=[0.0, 0.005, 0.0], period=0.5}"
    runs = {"translating": Simulation.from_case(case(args.spacing, args.dt, towed, args.submerged)),
            "rotating": Simulation.from_case(case(args.spacing, args.dt, turning, args.submerged))}
    assert runs["rotating"].turning_boxes == (0,) and runs["translating"].turning_boxes == ()
    spent = {name: {"_rates": 0.0, "wall_terms": 0.0} for name in runs}
    for name, sim in runs.items():
        for method in ("_rates", "wall_terms"):
            def timed(*a, _f=getattr(sim, method), _acc=spent[name], _m=method, **k):
                t = time.process_time()
                out = _f(*a, **k)
                _acc[_m] += time.process_time() - t
                return out
            setattr(sim, method, timed)
    for sim in runs.values():
        for _ in range(args.warm):
            sim.step()
    per_block = {name: [] for name in runs}
    rates = {name: [] for name in runs}
    walls = {name: [] for name in runs}
    for _ in range(args.blocks):
        for name, sim in runs.items():
            before = dict(spent[name])
            t = time.process_time()
            for _ in range(args.steps):
                sim.step()
            per_block[name].append((time.process_time() - t) / args.steps)
            rates[name].append((spent[name]["_rates"] - before["_rates"]) / args.steps)
            walls[name].append((spent[name]["wall_terms"] - before["wall_terms"]) / args.steps)
    n = runs["rotating"].state.n
    step_ratio = np.median(np.asarray(per_block["rotating"]) / np.asarray(per_block["translating"]))
    rate_ratio = np.median(np.asarray(rates["rotating"]) / np.asarray(rates["translating"]))
    wall_ratio = np.median(np.asarray(walls["rotating"]) / np.asarray(walls["translating"]))
    near = int(np.sum(_near(runs["rotating"])))
    print(f"{n} particles ({near} within the support of the box), spacing {args.spacing} m, {args.blocks} blocks "
          f"of {args.steps} steps")
    for name in runs:
        print(f"  {name:12s} CPU ms per step: step {1e3 * np.median(per_block[name]):8.2f}, rates with their wall "
              f"fields {1e3 * np.median(rates[name]):8.2f}, wall fields {1e3 * np.median(walls[name]):7.2f}")
    print(f"  ratio rotating / translating: step {step_ratio:.3f}, rates {rate_ratio:.3f}, "
          f"wall fields {wall_ratio:.3f}")


def _near(sim):
    box = sim.wall_motion.boxes0[0]
    gap = np.maximum(np.maximum(box[:3] - sim.state.pos, sim.state.pos - box[3:]), 0.0)
    return np.linalg.norm(gap, axis=1) < sim.const.support * sim.const.h0


if __name__ == "__main__":
    main()
