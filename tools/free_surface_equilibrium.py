"""The vertical acceleration of the still-water surface layer at t = 0, without and with the free-surface
correction (docs/formulation.md, "The free surface"; tests/test_wall_model.py).

Still water in a 1 m tank, standard form (gravity, Tait), boundary-integral walls, n^3 particles (20^3 by
default): the top layer is held at P = 0; in the symmetric pressure term it feels half its neighbours'
pressure gradient and falls at about g/2 (kernel_correction = "off"); with its kernel gradient corrected
("free-surface") it is in equilibrium. Prints, for each, the mean, least and largest a_z of that layer, the
mean of the layer under it, and the largest change anywhere below the surface layer's support.

Usage: python tools/free_surface_equilibrium.py [n]
"""
import sys

import numpy as np

from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.solver.simulation import Simulation


def surface_start(correction: str, n: int = 20):
    """(layer index, a_z, kernel-corrected flags, p_fixed flags) of every particle at t = 0 (id order)."""
    case = with_spacing(load_case("hydrostatic", ["solver.formulation=standard", "solver.wall_model=boundary-integral",
                                                  f"solver.kernel_correction={correction}"]), 1.0 / n)
    sim = Simulation.from_case(case)
    rates = sim.rates()
    layer = np.round(rates.position[:, 2] * n - 0.5).astype(int)
    held = sim.fields()["free_surface"]
    return layer, rates.acceleration[:, 2], rates.kernel_corrected.astype(np.uint8), held.astype(np.uint8)


def main(n: int = 20) -> None:
    layer, az_off, _, _ = surface_start("off", n)
    _, az_fs, _, _ = surface_start("free-surface", n)
    top = layer == n - 1
    print(f"still water {n}^3, standard form, boundary integrals, t = 0: a_z of the surface layer "
          f"({int(top.sum())} particles), m/s^2")
    for label, az in (("kernel_correction = off         ", az_off), ("kernel_correction = free-surface", az_fs)):
        sel = az[top]
        print(f"  {label}: mean {sel.mean():+.4f}  least {sel.min():+.4f}  largest {sel.max():+.4f}"
              f"  (layer under it: mean {az[layer == n - 2].mean():+.4f})")
    below = layer < n - 3
    print(f"  largest change below layer {n - 3}: {np.abs(az_fs[below] - az_off[below]).max():.3g} m/s^2")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20)
