"""The wall fields of walls at rest on the device (rbcsph.gpu.walls) against the CPU's (rbcsph.walls.fields).

The kernel runs the particle body of the CPU loop (``wall_fields_particle``), one thread a particle, so on
the same inputs gamma, grad gamma and the hydrostatic wall moment must be the CPU's bit for bit: here in
Numba's CUDA simulator (tests/conftest.py), for the particles of a small dam break against a box
(dam-break-obstacle at 20 mm) and for points placed at the tank's faces, edges and corners and at the box's
faces, edges and corners, with the recipe's lattice-consistent wall gradient and moment and with the exact
ones. What the simulator cannot see, whether the kernel compiles for a GPU (no allocation, nothing the CUDA
target lacks), is checked by compiling it to PTX (tests/cuda_compile.py).
"""

import numpy as np
import pytest
from numba import cuda

from cuda_compile import compile_errors
from rbcsph.config.case_files import load_case
from rbcsph.gpu.walls import DeviceWalls, wall_fields_kernel
from rbcsph.solver.simulation import Simulation
from rbcsph.walls.geometry import box_distance

SPACING = 0.02  # m: 726 particles in dam-break-obstacle

pytestmark = pytest.mark.usefixtures("one_thread")


def _probe_points(tank, box, reach, rng):
    """Points within ``reach`` of the tank's walls (its top corners: faces, edges, corners) and of the box
    (faces, edges, corners), outside the box: 120 per place, uniform in a cube about the corner."""
    lo_t, hi_t = tank[:3], tank[3:]
    places = [np.array([lo_t[0], hi_t[1], hi_t[2]]), hi_t.copy(),                  # top corners of the tank
              box[:3].copy(), np.array([box[3], box[4], box[5]]),                    # the box's corners
              np.array([box[0], 0.5 * (box[1] + box[4]), 0.5 * box[5]])]             # its front face's centre
    pts = np.concatenate([c + rng.uniform(-reach, reach, size=(120, 3)) for c in places])
    inside_tank = np.all((pts > lo_t + 1e-4) & (pts < hi_t - 1e-4), axis=1)
    outside_box = ~np.all((pts > box[:3]) & (pts < box[3:]), axis=1)
    return np.ascontiguousarray(pts[inside_tank & outside_box])


def _fields_both(overrides=()):
    """The wall fields on the CPU (``sim.walls.fields``) and on the device of the dam break's particles and
    the probe points; also the points and the walls."""
    case = load_case("dam-break-obstacle", [f"fluid.0.spacing={SPACING}", *overrides])
    sim = Simulation.from_case(case)
    walls = sim.walls
    reach = walls.tables.kappa * float(sim.state.h[0])
    geo = walls.geometry
    pts = _probe_points(geo.tank, geo.boxes[0], reach, np.random.default_rng(30))
    pos = np.ascontiguousarray(np.concatenate([sim.state.pos, pts]))
    h = np.ascontiguousarray(np.concatenate([sim.state.h, np.full(len(pts), sim.state.h[0])]))
    n = len(pos)
    cpu = [np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3))]
    assert walls.fields(pos, h, 0, 0.0, cpu, None) is None
    dev = [cuda.to_device(np.full(n, np.nan)), cuda.to_device(np.full((n, 3), np.nan)),
           cuda.to_device(np.full((n, 3), np.nan))]
    DeviceWalls(walls).fields(cuda.to_device(pos), cuda.to_device(h), *dev)
    return cpu, [d.copy_to_host() for d in dev], pos, reach, geo


@pytest.mark.parametrize("overrides", [(), ("solver.wall_gradient=exact", "solver.wall_moment=exact")],
                         ids=["lattice", "exact"])
def test_device_wall_fields_are_the_cpus_bit_for_bit(overrides):
    """gamma, grad gamma and H of the kernel equal the CPU's bit for bit, at faces, edges and corners of the
    tank and of the box (each kind present among the points, counted by the walls within the support)."""
    cpu, dev, pos, reach, geo = _fields_both(overrides)
    lo_t, hi_t = geo.tank[:3], geo.tank[3:]
    walls_near = ((pos - lo_t < reach) | (hi_t - pos < reach)).sum(axis=1)
    near_box = np.array([box_distance(x[0], x[1], x[2], geo.boxes, 0) < reach for x in pos])
    box_corner = np.all((pos < geo.boxes[0, :3]) | (pos > geo.boxes[0, 3:]), axis=1) & near_box
    assert (walls_near == 1).any() and (walls_near == 2).any() and (walls_near == 3).any()
    assert near_box.sum() > 100 and box_corner.sum() > 20
    assert (cpu[0] < 1.0).sum() > len(pos) // 2 and np.abs(cpu[2]).max() > 1.0  # the fields are there
    for name, a, b in zip(("gamma", "grad", "hydro"), cpu, dev):
        np.testing.assert_array_equal(b, a, err_msg=name)


def test_device_walls_refuse_the_papers_walls():
    """Only walls at rest with the boundary-integral model have device fields (the paper's have none)."""
    case = load_case("dam-break-paper", ["fluid.0.spacing=0.0228"])
    with pytest.raises(TypeError, match="paper's walls"):
        DeviceWalls(Simulation.from_case(case).walls)


def ptx_examples():
    """The kernel with example NumPy arguments of its types, for tests/cuda_compile.py."""
    from rbcsph.physics.kernels import KERNELS
    from rbcsph.walls.integrals import wall_tables

    info = KERNELS["wendland-c2"]
    tab = wall_tables(info.kid, float(info.support))
    n = 4
    args = (np.zeros((n, 3)), np.ones(n), np.zeros(3), np.ones(3), np.zeros((2, 6)), np.ones(2), tab,
            np.zeros(3), np.zeros(3), np.zeros((6, 3)), np.zeros((1, 6, 3)), np.zeros(n), np.zeros((n, 3)),
            np.zeros((n, 3)))
    return {"wall_fields": (wall_fields_kernel, args)}


def test_wall_fields_kernel_compiles_for_a_gpu():
    """The kernel compiles to PTX for an H100 (sm_90): nothing in the wall integrals allocates."""
    assert compile_errors("test_gpu_walls:ptx_examples") == {"wall_fields": None}
