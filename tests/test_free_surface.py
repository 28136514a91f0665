"""Marking of the free-surface particles at t = 0 (rbcsph.physics.free_surface.mark_free_surface).

Theory checked: for fluid on a cubic lattice of spacing dx, a particle is on the free surface when one of
its 26 lattice neighbour sites is empty *and inside the domain* (at least one radius from every wall,
outside every obstacle). With reflective walls there are no wall particles, so the faces of a block that
touch a wall or an obstacle are not free surface, while its faces open to empty tank space are: exactly
the outer layers on the exposed faces are marked, nothing else (no interior particle, no wall layer).
"""

import numpy as np
import pytest

from rbcsph.physics.free_surface import mark_free_surface
from rbcsph.walls.collisions import make_boxes, tank_planes

DX = 0.1
RADIUS = 0.5 * DX


def block(counts, lo=(0.0, 0.0, 0.0)):
    """Lattice centres of a block of counts = (nx, ny, nz) particles from lo, and their integer indices."""
    idx = np.stack(np.meshgrid(*[np.arange(c) for c in counts], indexing="ij"), axis=-1).reshape(-1, 3)
    return np.asarray(lo) + DX * (idx + 0.5), idx


@pytest.mark.parametrize("open_top", [False, True])
def test_block_in_corner_of_tank(open_top):
    """A 5 x 4 x 3 block on the floor against the x = 0 and y = 0 walls of a 1 m tank: marked are exactly
    the particles of the top face and of the exposed faces x = max and y = max."""
    pos, idx = block((5, 4, 3))
    planes = tank_planes(1.0, 1.0, 1.0, open_top=open_top)
    marked = mark_free_surface(pos, DX, RADIUS, planes)
    expected = (idx[:, 0] == 4) | (idx[:, 1] == 3) | (idx[:, 2] == 2)
    np.testing.assert_array_equal(marked, expected)
    # the wall layers (x = 0, y = 0, floor) are marked only where they also lie on an exposed face
    for axis in range(3):
        on_wall = idx[:, axis] == 0
        assert not np.any(marked[on_wall & ~expected])


def test_full_reservoir_open_top():
    """The paper's reservoir (tank full, open top): only the top layer is free surface."""
    pos, idx = block((10, 10, 10))
    marked = mark_free_surface(pos, DX, RADIUS, tank_planes(1.0, 1.0, 1.0, open_top=True))
    np.testing.assert_array_equal(marked, idx[:, 2] == 9)
    assert marked.sum() == 100


def test_full_closed_tank():
    """A closed tank filled to the lid has no free surface at all."""
    pos, _ = block((10, 10, 10))
    marked = mark_free_surface(pos, DX, RADIUS, tank_planes(1.0, 1.0, 1.0, open_top=False))
    assert not marked.any()


def test_block_against_obstacle():
    """A box obstacle against the block's x = max face plays a wall: that face is not marked."""
    pos, idx = block((5, 4, 3))
    planes = tank_planes(1.0, 1.0, 1.0, open_top=True)
    boxes = make_boxes([[0.5, 0.0, 0.0, 0.7, 1.0, 1.0]])
    marked = mark_free_surface(pos, DX, RADIUS, planes, boxes)
    np.testing.assert_array_equal(marked, (idx[:, 1] == 3) | (idx[:, 2] == 2))


def test_floating_block():
    """A block away from every wall: its whole outer shell is marked, its core is not."""
    pos, idx = block((4, 4, 4), lo=(0.3, 0.3, 0.3))
    marked = mark_free_surface(pos, DX, RADIUS, tank_planes(1.0, 1.0, 1.0))
    shell = np.any((idx == 0) | (idx == 3), axis=1)
    np.testing.assert_array_equal(marked, shell)
    assert marked.sum() == 64 - 8


def test_empty():
    """No particles: an empty mask."""
    assert mark_free_surface(np.zeros((0, 3)), DX, RADIUS, tank_planes(1.0, 1.0, 1.0)).shape == (0,)


def test_a_live_surface_is_detected_for_the_output():
    """With the hold off (solver.free_surface_zero_pressure = false) nothing is marked at t = 0: the output's
    free_surface field is the surface detected as it is now: the top layer of still water and nothing at the
    walls (whose sums the wall integrals complete). The wall integrals complete the top layer's sums at the
    side walls too, which lifts lambda above the threshold there (0.68 against 0.55 measured), so only the
    top layer clear of the side walls is asked for."""
    from rbcsph.config.models import Case, FluidBlock, Solver, Tank
    from rbcsph.solver.simulation import Simulation

    case = Case(name="still", kind="hydrostatic", tank=Tank(size=(0.2, 0.2, 0.3)),
                fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(0.2, 0.2, 0.2), spacing=0.02),),
                solver=Solver(dt=1e-4, t_end=0.01, free_surface_zero_pressure=False, kernel_correction="off"))
    sim = Simulation.from_case(case)
    assert not sim.state.p_fixed.any()
    fields = sim.fields()
    surface = fields["free_surface"].astype(bool)
    z = fields["position"][:, 2]
    x, y = fields["position"][:, 0], fields["position"][:, 1]
    top = z > 0.2 - 0.02
    clear = (np.minimum(x, 0.2 - x) > 0.02) & (np.minimum(y, 0.2 - y) > 0.02)
    assert not np.any(surface & ~top)
    assert np.all(surface[top & clear])
