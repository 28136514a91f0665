"""The lattice-consistent hydrostatic wall moment (``solver.wall_moment = "lattice"``,
:func:`rbcsph.walls.integrals.lattice_wall_moment`): on the initial lattice a wall particle's pressure sum
completed by it is gamma_a M_1^s g, the interior's M_1^s g times gamma_a, at planes, edges, corners and
beside an obstacle; the tables equal the direct sums; it tends to the exact moment as the spacing falls;
still water starts with no vertical force that differs between the wall columns and the interior; and the
moving walls' path gives the same moment as the walls at rest when the walls do not accelerate.
"""

from __future__ import annotations

import numpy as np
import pytest

from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.physics.kernels import KERNELS, kernel_f, kernel_info
from rbcsph.solver.simulation import Simulation
from rbcsph.walls.fields import lattice_moment_correction, wall_fields_moving
from rbcsph.walls.integral_walls import WallGeometry, moving_wall_arrays
from rbcsph.walls.integrals import _orthant_moment, lattice_orthant_moment, lattice_tables, wall_tables

DX = 0.01
SIDE = 9  # lattice sites per side in the corner x, y, z > 0
GRAVITY = np.array([0.0, 0.0, -9.81])
# an obstacle on the lattice's half planes, beside the corner: its faces are walls too
OBSTACLE = np.array([[0.04, 0.04, 0.0, 0.06, 0.06, 0.03]])


def _corner_lattice(boxes):
    ax = DX * (0.5 + np.arange(SIDE))
    pos = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), axis=-1).reshape(-1, 3)
    for b in boxes:
        pos = pos[~np.all((pos > b[:3]) & (pos < b[3:]), axis=1)]
    return np.ascontiguousarray(pos)


def _lattice_moment(kid, support, h, pos, a):
    """sum_b V_b g.(x_b - x_a) grad_a W_ab over the lattice sites ``pos`` (brute force)."""
    d = pos[a] - pos
    r = np.sqrt(np.sum(d * d, axis=1))
    inside = (r > 0) & (r < support * h)
    f = np.array([kernel_f(kid, float(x), h) for x in r[inside]])
    return DX ** 3 * np.sum((f * (-d[inside] @ GRAVITY))[:, None] * d[inside], axis=0)


def _fields(tab, pos, h, boxes):
    n = len(pos)
    geo = WallGeometry((0, 0, 0), (1.0, 1.0, 1.0), True, boxes, np.zeros((0, 6)))
    gamma, grad, hydro = np.empty(n), np.empty((n, 3)), np.empty((n, 3))
    geo.fields(pos, np.full(n, h), tab, tuple(GRAVITY), gamma, grad, hydro)
    return gamma, grad, hydro


@pytest.mark.parametrize("name, h_factor", [("cubic", 1.2), ("wendland-c2", 1.3), ("quintic", 1.0)])
@pytest.mark.parametrize("with_obstacle", [False, True])
def test_lattice_moment_completes_the_lattice_own_sum_at_planes_edges_corners(name, h_factor, with_obstacle):
    info = KERNELS[name]
    h = h_factor * DX
    boxes = OBSTACLE if with_obstacle else np.zeros((0, 6))
    pos = _corner_lattice(boxes)
    exact = _fields(wall_tables(info.kid, info.support), pos, h, boxes)
    tab = lattice_tables(info.kid, info.support, 1.0 / h_factor, True, True)
    lattice = _fields(tab, pos, h, boxes)
    np.testing.assert_array_equal(lattice[0], exact[0])  # gamma stays exact
    reach = info.support * h
    worst_lattice = worst_exact = 0.0
    # every site whose support stays clear of the lattice's far sides (which are not walls)
    for a in np.flatnonzero(np.all(pos < SIDE * DX - reach, axis=1)):
        own = _lattice_moment(info.kid, info.support, h, pos, a)
        # the fluid's sum less the wall moment: gamma_a M_1^s g (lattice) against gamma_a g (exact)
        worst_lattice = max(worst_lattice, np.abs(own - lattice[2][a] - lattice[0][a] * tab.m1s * GRAVITY).max())
        worst_exact = max(worst_exact, np.abs(own - exact[2][a] - lattice[0][a] * tab.m1s * GRAVITY).max())
    assert worst_exact > 0.02 * 9.81  # the exact moment does not complete the lattice's sum (this can fail)
    assert worst_lattice < 2e-3 * 9.81, (worst_lattice, worst_exact)


@pytest.mark.parametrize("name, h_factor", [("cubic", 1.2), ("wendland-c2", 1.3)])
def test_moment_tables_equal_the_direct_lattice_sums(name, h_factor):
    info = KERNELS[name]
    s = 1.0 / h_factor
    tab = lattice_tables(info.kid, info.support, s, False, True)
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(2000):
        e = rng.uniform(0.0, info.support, 3)
        e[rng.random(3) < 0.4] = -1.0  # a whole line
        if not np.any(e >= 0.0):
            continue
        side = rng.choice([-1.0, 1.0], 3)
        g = rng.normal(size=3)
        direct = lattice_orthant_moment(info.kid, info.support, s, e[0], side[0], e[1], side[1], e[2], side[2], *g)
        table = _orthant_moment(tab, e[0], side[0], e[1], side[1], e[2], side[2], *g)
        worst = max(worst, np.abs(np.subtract(direct, table)).max() / np.linalg.norm(g))
    assert worst < 5e-5, worst


def test_lattice_moment_tends_to_the_exact_moment_as_the_spacing_falls():
    info = KERNELS["cubic"]
    h = 0.05
    pos = np.array([[0.5, 0.5, 0.03], [0.5, 0.5, 0.06], [0.03, 0.5, 0.5], [0.03, 0.5, 0.03], [0.03, 0.03, 0.03],
                    [0.03, 0.04, 0.3], [0.07, 0.02, 0.05]])
    exact = _fields(wall_tables(info.kid, info.support), pos, h, np.zeros((0, 6)))[2]
    errors = [np.abs(_fields(lattice_tables(info.kid, info.support, s, False, True), pos, h,
                             np.zeros((0, 6)))[2] - exact).max() for s in (0.8, 0.2, 0.05)]
    assert errors[0] > 0.1  # at the spacing SPH uses the lattice's moment differs from the integral
    assert errors[1] < errors[0] / 4 and errors[2] < 3e-3, errors


#: the surface held at P = 0 and its free-surface correction, with which these were measured
HELD = ["solver.free_surface_zero_pressure=true", "solver.kernel_correction=free-surface"]


def _vertical_spread(moment):
    """10^3 still water at t = 0, standard form, the recipe with its surface held at P = 0 and corrected (as
    measured; the walls' moment is what is compared): per layer, the largest difference of the vertical
    acceleration between any two particles of that layer (layers 1 to 8: not touching the floor, not the
    held surface)."""
    case = with_spacing(load_case("hydrostatic", ["solver.formulation=standard", *HELD,
                                                  f"solver.wall_moment={moment}"]), 0.1)
    rates = Simulation.from_case(case).rates()
    layer = np.round(rates.position[:, 2] / 0.1 - 0.5).astype(int)
    az = rates.acceleration[:, 2]
    return max(np.ptp(az[layer == k]) for k in range(1, 9))


def test_still_water_starts_with_no_vertical_force_differing_along_the_walls():
    """The exact moment leaves the wall columns 0.3-0.7 m/s^2 more buoyant than the interior (the
    circulation of docs/history.md section 22); the lattice moment gives every column of a layer the
    same vertical force to 0.05 m/s^2."""
    spread_exact = _vertical_spread("exact")
    spread = _vertical_spread("lattice")
    assert spread_exact > 0.25, spread_exact
    assert spread < 0.05, (spread, spread_exact)


def test_moving_walls_that_do_not_accelerate_give_the_moment_of_walls_at_rest():
    info = KERNELS["cubic"]
    h = 1.2 * DX
    tab = lattice_tables(info.kid, info.support, 1.0 / 1.2, True, True)
    pos = _corner_lattice(OBSTACLE)
    n = len(pos)
    rest = _fields(tab, pos, h, OBSTACLE)
    zero = np.zeros((0, 3))
    arrays = moving_wall_arrays(np.zeros(3), np.ones(3), True, np.array([0.1, 0.0, 0.0]), np.zeros(3),
                                np.zeros((0, 6)), zero, zero, OBSTACLE, np.array([[0.1, 0.0, 0.0]]),
                                np.zeros((1, 3)), tuple(GRAVITY))
    gamma, grad, hydro, flux = np.empty(n), np.empty((n, 3)), np.empty((n, 3)), np.empty(n)
    wall_fields_moving(pos, np.full(n, h), *arrays, tab, gamma, grad, hydro, flux)
    lattice_moment_correction(pos, np.full(n, h), arrays[0], arrays[3], arrays[4], tab, GRAVITY, gamma,
                              np.empty((n, 9)), hydro)
    np.testing.assert_allclose(gamma, rest[0], atol=1e-12)
    np.testing.assert_allclose(hydro, rest[2], atol=1e-9)


def test_the_recipes_choose_the_moment_and_the_normalisation():
    rbcsph, paper = load_case("dam-break").solver, load_case("dam-break-paper").solver
    assert (rbcsph.wall_moment, rbcsph.gradient_normalisation) == ("lattice", "lattice")
    assert (paper.wall_moment, paper.gradient_normalisation) == ("exact", "off")
    with pytest.raises(Exception, match="wall_moment"):  # a term of the wall integrals: not with collisions
        load_case("hydrostatic", ["solver.recipe=paper", "solver.wall_moment=lattice"])


def test_the_normalisation_divides_the_pressure_force_by_the_first_moment():
    """A particle of 10^3 still water away from the walls: with the normalisation its pressure force is
    1 / M_1^s times that without (the pair sums' gradient), so that the interior is in balance."""
    forces = {}
    for norm in ("off", "lattice"):
        case = with_spacing(load_case("hydrostatic", ["solver.formulation=standard", *HELD,
                                                      f"solver.gradient_normalisation={norm}"]), 0.1)
        sim = Simulation.from_case(case)
        rates = sim.rates()
        centre = np.argmin(np.linalg.norm(rates.position - [0.45, 0.45, 0.45], axis=1))
        forces[norm] = rates.acceleration[centre, 2] - case.physics.gravity[2]
        m1 = sim.params.grad_scale
    assert forces["lattice"] == pytest.approx(m1 * forces["off"], rel=1e-9)
    # M_1^s by brute force over the lattice, for the recipe's kernel and h: -sum_b V z_b^2 F(r_b), dx = 1
    info = kernel_info(case.solver.kernel)
    grid = np.arange(-4, 5, dtype=float)
    sites = np.array(np.meshgrid(grid, grid, grid, indexing="ij")).reshape(3, -1).T
    brute = -sum(z * z * kernel_f(info.kid, float(np.linalg.norm(x)), case.solver.h_factor)
                 for x, z in zip(sites, sites[:, 2]) if np.any(x != 0))
    assert m1 == pytest.approx(1.0 / brute, rel=1e-6)
    assert abs(forces["lattice"] + case.physics.gravity[2]) < 0.5 * abs(forces["off"] + case.physics.gravity[2])

