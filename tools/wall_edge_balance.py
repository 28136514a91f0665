"""A fluid at rest at the tank's edges and corners and by overlapping obstacles: what the wall integrals
leave unbalanced, against brute-force quadrature (the reference of tests/test_wall_edges.py).

For a particle in the first lattice layer (dx/2 from each wall, h = 1.2 dx: 0.417 h) at a floor-wall
edge, at a corner of the floor, and above the overlap of two obstacles, prints gamma and the residual
acceleration of a fluid at rest, (H - H_ref)/gamma [m/s^2], H the code's hydrostatic wall moment and H_ref
= -gamma g - int_Omega (g.u) f u du by quadrature (docs/formulation.md, "Walls in the SPH sums"), and the
reference gamma. Cubic spline, h = 1 (the residual does not depend on h: H is g times a dimensionless
integral). Seconds.

    python tools/wall_edge_balance.py
    PYTHONPATH=OLD/src python tools/wall_edge_balance.py   # another version of rbcsph (same API)
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import test_wall_edges as ref  # noqa: E402  (the quadrature reference)

import rbcsph  # noqa: E402
from rbcsph.physics.kernels import KERNELS  # noqa: E402

BIG = 20.0
d = 0.5 / 1.2  # first lattice layer, in units of h
POINTS = {
    "floor (far from the side walls)": ((10.0, 10.0, d), []),
    "floor-wall edge x = 0, z = 0": ((d, 10.0, d), []),
    "floor corner x = y = z = 0": ((d, d, d), []),
    "side wall x = 0 at mid-depth": ((d, 10.0, 10.0), []),
    "above two overlapping obstacles": ((10.0, 10.0, 3.0 + d), [((7.0, 7.0, 0.0), (10.5, 13.0, 3.0)),
                                                               ((9.5, 7.0, 0.0), (13.0, 13.0, 3.0))]),
}


def main() -> None:
    info = KERNELS["cubic"]
    print(f"rbcsph from {Path(rbcsph.__file__).parent}; cubic, h = 1, first layer {d:.3f} h from each wall")
    print(f"{'where':34s} {'gamma':>7s} {'ref':>7s}   residual (H - H_ref)/gamma [m/s^2]")
    for name, (x, boxes) in POINTS.items():
        gamma, _, hydro = ref.computed(info.kid, info.support, x, (0, 0, 0), (BIG,) * 3, boxes)
        r_gamma, _, r_hydro = ref.reference(info.kid, info.support, x, (0, 0, 0), (BIG,) * 3, boxes)
        res = (hydro - r_hydro) / gamma
        print(f"{name:34s} {gamma:7.4f} {r_gamma:7.4f}   [{res[0]:+.4f}, {res[1]:+.4f}, {res[2]:+.4f}]"
              f"   (H_ref/gamma [{r_hydro[0] / r_gamma:+.3f}, {r_hydro[1] / r_gamma:+.3f}, "
              f"{r_hydro[2] / r_gamma:+.3f}])")


if __name__ == "__main__":
    main()
