"""Linear stability of the initial cubic lattice under pressure, for a kernel and h/dx (docs/validation.md
section 23; the analysis and its formulas are rbcsph.physics.lattice_stability).

Scans k over the Brillouin zone and prints, for each h/dx, the most negative eigenvalue lambda of the
lattice's dynamical matrix (times V h^2: dimensionless), its k and polarisation, and the growth rate it
gives at the bottom of 1 m of still water (P / rho = g H) at --n particles per metre.

    python tools/lattice_stability.py cubic 1.2 1.3
    python tools/lattice_stability.py wendland-c2 1.3 1.4 1.45 1.5 --nk 17
"""

from __future__ import annotations

import argparse

import numpy as np

from rbcsph.physics.lattice_stability import least_stable_mode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("kernel", help="cubic | wendland-c2 | quintic")
    parser.add_argument("h_over_dx", type=float, nargs="+", help="h / dx values")
    parser.add_argument("--nk", type=int, default=13, help="k points per axis over [0, pi/dx]")
    parser.add_argument("--n", type=int, default=25, help="particles per metre for the growth rate")
    args = parser.parse_args()
    dx = 1.0 / args.n
    p_over_rho = 9.81 * 1.0
    print(f"{args.kernel}: least stable mode of the cubic lattice under uniform pressure; growth rate at "
          f"P/rho = {p_over_rho:g} m2/s2 (1 m of water), dx = {dx:g} m")
    for ratio in args.h_over_dx:
        mode = least_stable_mode(args.kernel, ratio, args.nk)
        verdict = "stable" if mode.stable else f"unstable, {mode.growth_rate(p_over_rho, dx):.1f} 1/s"
        # lambda (in 1/dx^5) times V h^2 = dx^3 (h/dx)^2 dx^2: dimensionless
        print(f"  h = {ratio:.3f} dx: lambda_min V h^2 = {mode.eigenvalue * ratio ** 2:+.4f} at k dx/pi = "
              f"{np.array2string(mode.k, precision=3)}, polarisation "
              f"{np.array2string(mode.polarisation, precision=2, suppress_small=True)}: {verdict}")


if __name__ == "__main__":
    main()
