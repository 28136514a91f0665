"""The edge instability of the kinematic factor 1 in the continuity wall term (docs/formulation.md, "The edge
instability that the factor 2 cures"; docs/validation.md section 5): the dam break with the wall
integrals, run with d rho_a/dt = (sum_b m_b v_ab . grad W_ab - F rho_a v_a . grad gamma_a) / gamma_a for
F = 1 (the kinematic factor) or F = 2 (the code's rbcsph.physics.terms.WALL_CONTINUITY, energy-consistent).

F is a module constant that Numba compiles in, so for F != 2 this sets RBCSPH_SERIAL=1 (Numba's on-disk
cache off, serial loops: the patched constant cannot leak into the cache, and costs a fresh compile) and
patches the constant before anything is compiled. Prints, every `--every` seconds: the pressure of the
particle that starts at the back vertical edge x = y = 0 at mid-height, the number of particles below
-1 kPa, and the largest speed. About 100 ms a step at 5.7 mm on one thread (plus a minute's compile for F = 1).

    python tools/wall_continuity_factor.py --factor 1 --t-end 0.035      # grows from t ~ 0.025 s
    python tools/wall_continuity_factor.py --factor 2 --t-end 0.06       # the built-in dam-break: smooth
    python tools/wall_continuity_factor.py --factor 1 solver.kernel_correction=off solver.tension_limit=off
"""

from __future__ import annotations

import argparse
import os
import sys
import time


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("overrides", nargs="*", help="KEY=VALUE overrides of the dam-break case")
    parser.add_argument("--factor", type=float, default=2.0)
    parser.add_argument("--spacing", type=float, default=0.0057)
    parser.add_argument("--t-end", type=float, default=0.035)
    parser.add_argument("--every", type=float, default=0.005, help="report interval [s]")
    args = parser.parse_args(argv)
    if args.factor != 2.0:
        if "rbcsph" in sys.modules:
            raise SystemExit("import this tool before rbcsph: the factor must be set before Numba compiles")
        os.environ["RBCSPH_SERIAL"] = "1"
    import numpy as np

    import rbcsph.physics.terms as terms
    terms.WALL_CONTINUITY = float(args.factor)
    from rbcsph.api import load_case
    from rbcsph.solver.simulation import Simulation

    case = load_case("dam-break", ["solver.wall_model=boundary-integral", *args.overrides], spacing=args.spacing)
    sim = Simulation.from_case(case)
    dx = case.spacing
    pos0 = sim.fields()["position"]
    i = np.round(pos0 / dx - 0.5).astype(int)
    mid = int(round(0.5 * (case.fluid[0].hi[2] - case.fluid[0].lo[2]) / dx))
    probe = int(np.flatnonzero((i[:, 0] == 0) & (i[:, 1] == 0) & (i[:, 2] == mid))[0])
    print(f"dam-break, {len(pos0)} particles, continuity wall factor {terms.WALL_CONTINUITY:g}, "
          f"wall_model {case.solver.wall_model}, kernel_correction {case.solver.kernel_correction}, "
          f"tension_limit {case.solver.tension_limit}; probe particle {probe} at {np.round(pos0[probe], 4).tolist()}")
    steps = int(round(args.t_end / case.solver.dt))
    every = max(1, int(round(args.every / case.solver.dt)))
    start = time.perf_counter()
    for n in range(1, steps + 1):
        sim.step()
        if n % every == 0 or n == steps:
            f = sim.fields()
            print(f"t = {sim.time:.4f} s: probe P = {f['pressure'][probe] / 1e3:+.2f} kPa, "
                  f"{int(np.sum(f['pressure'] < -1000.0))} particles below -1 kPa, largest speed "
                  f"{f['speed'].max():.2f} m/s  ({time.perf_counter() - start:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
