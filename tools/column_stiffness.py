"""The column-sliding stiffness of still water on the initial cubic lattice (docs/validation.md section 22).

Builds the built-in still water (``hydrostatic``, standard form, N^3 particles) with the given overrides,
shifts one lattice column down by ``--shift`` spacings (densities unchanged), and prints, layer by layer,
the change of that column's vertical acceleration. Negative values in the layers above the floor mean the
column is pushed further down: the mode in which whole columns slide past each other grows (a static
instability of the lattice under pressure, whose stiffness is about 2 (P/rho) V sum_b d2W/dz2 over the
neighbours in the other columns), at a rate sqrt(-da/dz).

    python tools/column_stiffness.py 10 solver.wall_moment=lattice
    python tools/column_stiffness.py 10 solver.kernel=wendland-c2 solver.h_factor=1.5
"""

from __future__ import annotations

import argparse

import numpy as np

from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.solver.simulation import Simulation

COLUMNS = [(0, 0), (0, 1), (1, 1), (2, 2), (1, 5), (5, 5)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("n", type=int, help="particles per side")
    parser.add_argument("overrides", nargs="*", help="KEY=VALUE of the case")
    parser.add_argument("--shift", type=float, default=1e-3, help="the column's shift, in spacings")
    parser.add_argument("--layers", type=int, default=8, help="layers printed, from the floor")
    args = parser.parse_args()
    dx = 1.0 / args.n
    case = with_spacing(load_case("hydrostatic", ["solver.formulation=standard", *args.overrides]), dx)
    sim = Simulation.from_case(case)
    base = sim.rates().acceleration[:, 2].copy()
    x0 = sim.state.pos.copy()
    site = np.round(x0 / dx - 0.5).astype(int)
    delta = args.shift * dx
    print(f"{args.n}^3 still water, {' '.join(args.overrides) or 'the recipe'}: a column shifted down by "
          f"{args.shift:g} dx = {delta:.3g} m; change of its vertical acceleration by layer (m/s^2), and the "
          "growth rate sqrt(-da/dz) of its most unstable layer")
    for col in COLUMNS:
        if max(col) >= args.n:
            continue
        inside = (site[:, 0] == col[0]) & (site[:, 1] == col[1])
        sim.state.pos[:] = x0
        sim.state.pos[inside, 2] -= delta
        change = sim.rates().acceleration[inside, 2] - base[inside]
        order = np.argsort(site[inside, 2])
        values = change[order][:args.layers]
        worst = min(values[1:].min(), 0.0)
        print(f"  column {col}: {np.array2string(values, precision=4, max_line_width=200)}; "
              f"growth rate {np.sqrt(-worst / delta):.1f} 1/s")
    sim.state.pos[:] = x0


if __name__ == "__main__":
    main()
