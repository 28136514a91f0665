"""Kernel sums of a particle on the initial cubic lattice next to the walls, against the analytic wall
integrals: the numbers of docs/formulation.md ("What is left: lattice quadrature", "Shepard filter",
"Tension limit"). Seconds; no simulation.

For a particle in layer k (centre (k + 1/2) dx from the wall) of a lattice filling the fluid side of a
plane (z > 0), an edge (x, z > 0) or a corner (x, y, z > 0), with V = dx^3 and h = h_factor dx:
  - sum_b V W_ab (self included) against gamma_a (the fraction of the kernel inside the fluid),
  - the wall-normal component of sum_b V grad_a W_ab against grad gamma_a (both in units of 1/h),
and, for the tension limit, the reference kernel sum sum_b V W_ab of a lattice at a face, edge and corner
and of a free cube of 8 particles. Also the time to build the wall tables of a kernel (once per process).

    python tools/lattice_quadrature.py            # cubic, h = 1.2 dx (the paper cases) and Wendland C2,
                                                  # h = 1.3 dx (dam-break-modern)
"""

from __future__ import annotations

import time

import numpy as np

from rbcsph.physics.kernels import KERNELS, kernel_f, kernel_w
from rbcsph.walls.integral_walls import WallGeometry
from rbcsph.walls.integrals import wall_tables

DX = 1.0


def _sums(kid: int, support: float, h: float, centre: np.ndarray, sites: np.ndarray) -> tuple[float, np.ndarray]:
    """sum_b V W_ab and sum_b V grad_a W_ab over ``sites`` (self included in the first, zero in the second)."""
    d = centre[None, :] - sites
    r = np.sqrt(np.sum(d * d, axis=1))
    inside = r < support * h
    w = sum(kernel_w(kid, float(x), h) for x in r[inside])
    grad = sum((kernel_f(kid, float(x), h) * v for x, v in zip(r[inside], d[inside])), np.zeros(3))
    return float(w) * DX ** 3, np.asarray(grad) * DX ** 3


def _lattice(walls: int, reach: int) -> np.ndarray:
    """Sites i dx (free axes) or (i + 1/2) dx, i >= 0 (axes with a wall at 0): the first `walls` axes of (z, x, y)."""
    axes = []
    for axis in range(3):
        walled = (axis == 2 and walls >= 1) or (axis == 0 and walls >= 2) or (axis == 1 and walls >= 3)
        axes.append(DX * (0.5 + np.arange(reach)) if walled else DX * np.arange(-reach, reach + 1))
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([x.ravel() for x in g], axis=1)


def wall_point(walls: int, layer: int) -> np.ndarray:
    """The centre of a particle in the given layer from every wall (0 on the free axes)."""
    c = np.zeros(3)
    c[2] = DX * (0.5 + layer)
    if walls >= 2:
        c[0] = DX * 0.5
    if walls >= 3:
        c[1] = DX * 0.5
    return c


def analytic(kid: int, support: float, h: float, walls: int, centre: np.ndarray) -> tuple[float, np.ndarray]:
    big = 1.0e3
    lo = [-big, -big, 0.0]
    if walls >= 2:
        lo[0] = 0.0
    if walls >= 3:
        lo[1] = 0.0
    geo = WallGeometry(lo, (big, big, big), False, np.zeros((0, 6)), np.zeros((0, 6)))
    gamma, grad, hydro = np.empty(1), np.empty((1, 3)), np.empty((1, 3))
    geo.fields(centre[None, :].copy(), np.array([h]), wall_tables(kid, support), (0.0, 0.0, 0.0),
               gamma, grad, hydro)
    return float(gamma[0]), grad[0].copy()


def report(name: str, h_factor: float) -> None:
    info = KERNELS[name]
    h = h_factor * DX
    reach = int(np.ceil(info.support * h_factor)) + 2
    print(f"{name}, h = {h_factor} dx (grad in units of 1/h: multiply by h)")
    for walls, label in ((1, "plane"), (2, "edge"), (3, "corner")):
        sites = _lattice(walls, reach)
        for layer in (0, 1):
            c = wall_point(walls, layer)
            w, gsum = _sums(info.kid, info.support, h, c, sites)
            gam, ggam = analytic(info.kid, info.support, h, walls, c)
            print(f"  {label:6s} layer {layer + 1}: sum V W = {w:.3f}  gamma = {gam:.3f}   "
                  f"sum V grad W . n = {gsum[2] * h:.3f}  grad gamma . n = {ggam[2] * h:.3f}  (n the floor's normal)")
    cube = DX * np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)
    w, _ = _sums(info.kid, info.support, h, cube[0], cube)
    print(f"  free cube of 8 particles: sum V W = {w:.4f} (1.0 in the bulk)")


def main() -> None:
    for name in ("cubic", "wendland-c2"):
        t = time.perf_counter()
        wall_tables.cache_clear()
        wall_tables(KERNELS[name].kid, KERNELS[name].support)
        print(f"wall tables of {name}: built in {time.perf_counter() - t:.2f} s "
              "(including Numba's start-up on a first call)")
    report("cubic", 1.2)
    report("wendland-c2", 1.3)


if __name__ == "__main__":
    main()
