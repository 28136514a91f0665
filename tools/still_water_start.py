"""Still water in the standard form (gravity, Tait, density started hydrostatic) at t = 0 on the lattice:
the vertical acceleration, layer by layer, of the built-in hydrostatic case's walls (or any overrides).
The numbers of docs/validation.md section 2 ("At t = 0 on the lattice ..."). Seconds at 10^3 and 25^3.

Prints the mean vertical acceleration of the two layers on the floor and of the top (surface) layer, and,
in the four columns at the tank's vertical edges, the largest |a| of the surface particles and the largest
horizontal component (towards the walls) of the layers below them, 1 to 5 layers down.

    python tools/still_water_start.py 10                     # 10^3, built-in walls (integrals + free-surface correction)
    python tools/still_water_start.py 25 solver.kernel_correction=off
"""

from __future__ import annotations

import sys

import numpy as np

from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.solver.simulation import Simulation


def main(argv: list[str]) -> None:
    n = int(argv[0])
    case = with_spacing(load_case("hydrostatic", ["solver.formulation=standard", *argv[1:]]), 1.0 / n)
    sim = Simulation.from_case(case)
    rates = sim.rates()
    i = np.round(rates.position * n - 0.5).astype(int)
    az = rates.acceleration[:, 2]
    s = case.solver
    print(f"{n}^3, standard form, wall_model = {s.wall_model}, kernel_correction = {s.kernel_correction}: "
          "mean vertical acceleration at t = 0 (m/s^2)")
    for k, label in ((0, "layer 1 (on the floor)"), (1, "layer 2"), (n - 1, "top layer (held at P = 0)")):
        print(f"  {label}: {az[i[:, 2] == k].mean():+.3f}")
    edge = np.isin(i[:, 0], (0, n - 1)) & np.isin(i[:, 1], (0, n - 1))
    a = np.linalg.norm(rates.acceleration, axis=1)
    print(f"  vertical edges, surface particles: largest |a| {a[edge & (i[:, 2] == n - 1)].max():.3f}")
    ah = np.abs(rates.acceleration[:, :2]).max(axis=1)
    below = ", ".join(f"{ah[edge & (i[:, 2] == n - 1 - d)].max():.2f}" for d in range(1, 6))
    print(f"  vertical edges, 1 to 5 layers below the surface: largest horizontal component {below}")


if __name__ == "__main__":
    main(sys.argv[1:])
