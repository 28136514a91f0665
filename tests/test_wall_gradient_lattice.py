"""The lattice-consistent wall gradient (``solver.wall_gradient = "lattice"``,
:func:`rbcsph.walls.integrals.face_gradient_integral`): on the initial lattice it equals the fluid's own
sum sum_b V_b grad W_ab at planes, edges and corners, so the symmetric pressure term's own-pressure
residual 2 P_a/rho_a (sum_b V_b grad W_ab - grad gamma_a) vanishes there; and still water starts in balance.
"""

from __future__ import annotations

import numpy as np
import pytest

from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.physics.kernels import KERNELS, kernel_f
from rbcsph.solver.simulation import Simulation
from rbcsph.walls.integral_walls import WallGeometry
from rbcsph.walls.integrals import lattice_tables, wall_tables

DX = 0.01
SIDE = 9  # lattice sites per side in the corner x, y, z > 0


def _corner_lattice():
    ax = DX * (0.5 + np.arange(SIDE))
    return np.ascontiguousarray(np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), axis=-1).reshape(-1, 3))


def _lattice_sum(kid, support, h, pos, a):
    """sum_b V_b grad_a W_ab over the lattice sites ``pos`` (brute force)."""
    d = pos[a] - pos
    r = np.sqrt(np.sum(d * d, axis=1))
    inside = (r > 0) & (r < support * h)
    f = np.array([kernel_f(kid, float(x), h) for x in r[inside]])
    return DX ** 3 * np.sum(f[:, None] * d[inside], axis=0)


def _fields(tab, pos, h):
    n = len(pos)
    geo = WallGeometry((0, 0, 0), (1.0, 1.0, 1.0), True, np.zeros((0, 6)), np.zeros((0, 6)))
    gamma, grad, hydro = np.empty(n), np.empty((n, 3)), np.empty((n, 3))
    geo.fields(pos, np.full(n, h), tab, (0.0, 0.0, -9.81), gamma, grad, hydro)
    return gamma, grad, hydro


@pytest.mark.parametrize("name, h_factor", [("cubic", 1.2), ("wendland-c2", 1.3), ("quintic", 1.0)])
def test_lattice_gradient_is_the_lattice_own_sum_at_planes_edges_and_corners(name, h_factor):
    info = KERNELS[name]
    h = h_factor * DX
    pos = _corner_lattice()
    exact = _fields(wall_tables(info.kid, info.support), pos, h)
    lattice = _fields(lattice_tables(info.kid, info.support, 1.0 / h_factor), pos, h)
    # gamma and the wall moment are the exact integrals either way
    np.testing.assert_array_equal(lattice[0], exact[0])
    np.testing.assert_array_equal(lattice[2], exact[2])
    reach = info.support * h
    scale = np.abs(exact[1]).max()
    worst_lattice = worst_exact = 0.0
    # every site whose support stays clear of the lattice's far sides (which are not walls): the first
    # layers at the three walls, their edges and the corner
    for a in np.flatnonzero(np.all(pos < SIDE * DX - reach, axis=1)):
        own = _lattice_sum(info.kid, info.support, h, pos, a)
        worst_lattice = max(worst_lattice, np.abs(lattice[1][a] - own).max())
        worst_exact = max(worst_exact, np.abs(exact[1][a] - own).max())
    assert worst_exact > 0.02 * scale  # the exact integral is not the lattice's sum (so this can fail)
    assert worst_lattice < 2e-3 * scale, (worst_lattice, worst_exact, scale)


@pytest.mark.parametrize("name", ["cubic", "wendland-c2"])
def test_lattice_sums_converge_to_the_exact_integrals_as_the_spacing_falls(name):
    """The lattice sums are midpoint rules of the exact face integrals: their largest difference from G_1
    and G_2 over the whole table falls about fourfold each time the spacing halves (second order)."""
    info = KERNELS[name]
    errors = []
    for s in (0.8, 0.4, 0.2):
        tab = lattice_tables(info.kid, info.support, s)
        errors.append(max(np.abs(tab.g1s - tab.g1).max(), np.abs(tab.g2s - tab.g2).max()))
    assert errors[0] > 1e-2  # the lattice differs from the integral at the spacings SPH uses
    for coarse, fine in zip(errors, errors[1:]):
        assert fine < coarse / 3.0, errors


def _start(n, gradient):
    case = with_spacing(load_case("hydrostatic", ["solver.formulation=standard",
                                                  f"solver.wall_gradient={gradient}"]), 1.0 / n)
    sim = Simulation.from_case(case)
    rates = sim.rates()
    x = rates.position - np.asarray(case.tank.origin)
    free = rates.acceleration.copy()
    touch = 1e-9 + sim.const.radius
    size = np.asarray(case.tank.size)
    for d in range(3):  # the components into a wall the particle touches are the collisions' to hold
        free[(x[:, d] < touch) & (free[:, d] < 0), d] = 0.0
        if d < 2:
            free[(x[:, d] > size[d] - touch) & (free[:, d] > 0), d] = 0.0
    return np.abs(rates.acceleration[:, 2]), np.linalg.norm(free, axis=1)


def test_still_water_starts_in_balance_at_the_walls_with_the_lattice_gradient():
    """10^3 hydrostatic lattice, standard form, the recipe: with the exact gradient the floor layer is
    pushed into the floor at several m/s^2 (the lattice residual that the collisions carry, docs/validation.md
    section 20); with the lattice gradient every particle is within 1 m/s^2 of balance."""
    vertical_exact, free_exact = _start(10, "exact")
    vertical, free = _start(10, "lattice")
    assert vertical_exact.max() > 5.0
    assert vertical.max() < 1.0, vertical.max()
    assert free.max() < 1.0 and free.max() < 0.25 * free_exact.max(), (free.max(), free_exact.max())


def test_lattice_gradient_needs_the_wall_integrals():
    with pytest.raises(Exception, match="wall_gradient"):
        load_case("hydrostatic", ["solver.recipe=paper", "solver.wall_gradient=lattice"])
    # this project's recipe sets it; with the collisions pinned (flap-wavemaker) it is simply not used
    assert load_case("hydrostatic", ["solver.wall_model=collisions", "solver.kernel_correction=off"]
                     ).solver.wall_gradient == "lattice"


def test_the_recipes_choose_the_wall_gradient():
    assert load_case("dam-break").solver.wall_gradient == "lattice"
    assert load_case("dam-break-paper").solver.wall_gradient == "exact"
