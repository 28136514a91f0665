"""Residual of the boundary-integral wall model on a lattice at rest: a constant pressure near a plane, an
edge and a corner, for several h / dx. Prints the largest |a| of the first-layer particles with the wall
integrals as a percentage of the largest |a| the cut support gives alone (collisions only): the numbers of
docs/formulation.md ("What is left: lattice quadrature") and docs/history.md section 5. The set-up is
that of tests/test_wall_model.py (a lattice of spacing 1 cm filling the corner x, y, z > 0 of a 1 m
tank, P = 5000 Pa everywhere, rho = rho0, no viscosity), with a lattice large enough for each h that the
particles measured have supports clear of its far sides. About a minute at 4 dx on one thread.

    python tools/wall_lattice_residual.py                       # cubic at h = 2, 3, 4 dx
    python tools/wall_lattice_residual.py --kernel wendland-c2 --h-factor 3
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from rbcsph.physics.rates import STANDARD_SYMMETRIC, Particles, RateArrays, RateParams, WallFields, compute_rates
from rbcsph.physics.kernels import KERNELS
from rbcsph.solver.neighbours import VerletList
from rbcsph.walls.integral_walls import WallGeometry
from rbcsph.walls.integrals import wall_tables

RHO0 = 1000.0
DX = 0.01
P = 5000.0


def residuals(name: str, hf: float) -> dict[str, tuple[float, float]]:
    """{"plane"|"edge"|"corner": (largest |a| with the integrals, largest |a| of the cut support)} [m/s^2]."""
    info = KERNELS[name]
    reach = info.support * hf * DX
    side = int(math.ceil(2.0 * reach / DX)) + 2
    ax = DX * (0.5 + np.arange(side))
    pos = np.ascontiguousarray(np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), axis=-1).reshape(-1, 3))
    n = len(pos)
    h = np.full(n, hf * DX)
    vl = VerletList(skin=0.0)
    vl.update(pos, reach)
    geo = WallGeometry((0, 0, 0), (1.0, 1.0, 1.0), True, np.zeros((0, 6)), np.zeros((0, 6)))
    walls = WallFields(np.empty(n), np.empty((n, 3)), np.empty((n, 3)))
    geo.fields(pos, h, wall_tables(info.kid, info.support), (0.0, 0.0, 0.0), *walls[:3])
    acc = {}
    for wall_bi in (0, 1):
        prm = RateParams(kid=info.kid, support=float(info.support), form=STANDARD_SYMMETRIC, rho0=RHO0, c0=20.0,
                         gamma=7.0, nu=0.0, gx=0.0, gy=0.0, gz=0.0, alpha=0.0, beta=0.0, ap_epsilon=0.0,
                         ap_n=4.0, ap_dp=DX, delta=0.0, variable_h=0, wall_bi=wall_bi)
        drho, a, dh = np.empty(n), np.empty((n, 3)), np.empty(n)
        part = Particles(pos, np.zeros((n, 3)), np.full(n, RHO0), np.full(n, RHO0 * DX ** 3), h, np.full(n, P),
                         np.zeros(n, np.uint8))
        compute_rates(part, vl, prm, RateArrays(drho, a, dh, np.zeros(n, np.uint8)),
                      walls=walls if wall_bi else None)
        acc[wall_bi] = np.linalg.norm(a, axis=1)
    first = pos < DX
    far_ok = np.all(pos < side * DX - reach, axis=1)
    n_walls = first.sum(axis=1)
    sets = {"plane": np.all(pos[:, :2] > reach, axis=1) & first[:, 2] & far_ok,
            "edge": (n_walls == 2) & first[:, 2] & far_ok,
            "corner": (n_walls == 3) & far_ok}
    return {k: (float(acc[1][m].max()), float(acc[0][m].max())) for k, m in sets.items() if m.any()}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--kernel", default="cubic", choices=sorted(KERNELS))
    parser.add_argument("--h-factor", type=float, action="append", help="h / dx (repeatable; default 2, 3, 4)")
    args = parser.parse_args(argv)
    for hf in args.h_factor or [2.0, 3.0, 4.0]:
        res = residuals(args.kernel, hf)
        text = ", ".join(f"{k} {100 * w / c:.1f} % ({w:.3g} of {c:.3g} m/s^2)" for k, (w, c) in res.items())
        print(f"{args.kernel}, h = {hf:g} dx: {text}")


if __name__ == "__main__":
    main()
