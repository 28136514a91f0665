"""Particle shifting (rbcsph.physics.shifting) and the free surface detected as it moves
(rbcsph.physics.free_surface.detect_free_surface).

Laws tested: a uniform lattice is not shifted (inside: exactly, by symmetry; by the walls of the
boundary-integral model: by less than 15 % of what a free-surface particle gets, 9 % measured, against
more than 20 % without the walls' part); after a shift every
centre is at least the radius from every wall and outside every box (hypothesis, random walls and
shifts), and where the walls are the tank alone the shifted centre is the projection of the target on the
clear box (projected back, not left where it was); the surface of a block is found at its faces and
nowhere inside, and a wall is not taken for a surface; at the surface the shift has no normal part.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from rbcsph.config.case_files import load_case, respace
from rbcsph.physics.rates import WallFields
from rbcsph.physics.free_surface import INTERIOR, NEAR_SURFACE, SURFACE, detect_free_surface
from rbcsph.walls.geometry import clearance_mask, tank_planes
from rbcsph.physics.kernels import kernel_info
from rbcsph.solver.neighbours import VerletList
from rbcsph.physics.shifting import compute_shifts, keep_clear
from rbcsph.solver.simulation import Simulation

CUBIC = kernel_info("cubic")


def _lattice(n, dx, origin=(0.0, 0.0, 0.0)):
    g = (np.arange(n) + 0.5) * dx
    pos = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T
    return np.ascontiguousarray(pos + np.asarray(origin))


def _neighbours(pos, h):
    nb = VerletList(skin=0.0)
    nb.update(pos, reach=0.5 * CUBIC.support * h)
    return nb


def _shifts(sim, lam_surface=None, lam_near=None, pos=None, walls=None, planes=None, boxes=None):
    """The shifts and lambda of every particle of ``sim`` at ``pos`` (default its state's), with its wall
    fields (or ``walls``, ``planes``, ``boxes``), and the wall fields."""
    st = sim.state
    if pos is not None:
        st.pos[:] = pos
    sim.neighbours.invalidate()
    sim._ensure_neighbours(st.h)
    if walls is None:
        walls = sim.wall_terms(st.h, own=True)
    s = sim.case.solver.shifting
    s = s.model_copy(update={"lambda_surface": s.lambda_surface if lam_surface is None else lam_surface,
                             "lambda_near": s.lambda_near if lam_near is None else lam_near})
    n = st.n
    work = {"shift": np.zeros((n, 3)), "raw": np.zeros((n, 3)), "normal": np.zeros((n, 3)), "lambda": np.zeros(n),
            "volume": np.zeros(n)}
    compute_shifts(np.arange(n, dtype=np.int64), st.pos, st.mass, st.rho, st.h, sim.neighbours, sim.const.kid,
                   sim.const.support, s, sim.const.c0, sim.dt, sim.const.spacing, sim.const.radius, walls,
                   sim.planes if planes is None else planes, sim.boxes if boxes is None else boxes, work)
    return work["shift"], work["lambda"], walls


@pytest.fixture(scope="module")
def still_block():
    """The built-in still-water case at 0.1 m (10^3 particles on a lattice, boundary-integral walls on the
    floor and four sides, open top), shifting on."""
    case = respace(load_case("hydrostatic", ["solver.shifting.enabled=true"]), 0.1)
    return Simulation.from_case(case)


def test_uniform_lattice_is_not_shifted(still_block):
    sim = still_block
    dx = sim.const.spacing
    shift, lam, _ = _shifts(sim)
    pos = sim.state.pos
    z = pos[:, 2]
    wall_distance = np.minimum.reduce([pos[:, 0], 1 - pos[:, 0], pos[:, 1], 1 - pos[:, 1], z])
    below_top = z < z.max() - 3 * dx
    inside = below_top & (wall_distance > 3 * dx)
    by_walls = below_top & ~inside
    size = np.linalg.norm(shift, axis=1)
    assert np.all(size[inside] < 1e-12 * dx)
    # scale: the shift a particle of the surface gets before its normal part is removed
    raw, _, _ = _shifts(sim, lam_surface=1e-9, lam_near=1e-9)
    top = z > z.max() - 1e-9
    free = np.linalg.norm(raw[top], axis=1).max()
    assert free > 1e-3 * dx
    # by the walls the lattice's sums differ from the wall integrals by a few per cent: measured 0.089 of
    # the free-surface shift, at 1.5 dx from a face (0.05 on the wall layer)
    assert size[by_walls].max() < 0.15 * free
    # without the walls' part (grad gamma) the particles by the walls would be pushed onto them
    n = sim.state.n
    no_walls = WallFields(np.ones(n), np.zeros((n, 3)), np.zeros((n, 3)))
    cut, _, _ = _shifts(sim, 1e-9, 1e-9, walls=no_walls, planes=np.zeros((0, 6)), boxes=np.zeros((0, 6)))
    assert np.linalg.norm(cut[by_walls], axis=1).max() > 0.2 * free


def test_surface_detected_at_the_faces_of_a_free_block():
    dx, n = 0.01, 8
    pos = _lattice(n, dx)
    h = np.full(len(pos), 1.2 * dx)
    nb = _neighbours(pos, h)
    lam, normal, cls = detect_free_surface(pos, np.full(len(pos), 1000 * dx ** 3), np.full(len(pos), 1000.0), h,
                                           nb.offsets, nb.indices, CUBIC.kid, CUBIC.support)
    index = np.round(pos / dx - 0.5).astype(int)
    layer = np.minimum(index, n - 1 - index).min(axis=1)
    assert np.all(cls[layer == 0] == SURFACE)
    assert np.all(cls[layer > 0] == INTERIOR)
    # the normal of a face particle (not on an edge) points out of the face (within 2.5 degrees: the
    # support of those next to an edge reaches round it)
    face = (layer == 0) & (np.sum((index == 0) | (index == n - 1), axis=1) == 1)
    centre = pos.mean(axis=0)
    axis = np.argmax(np.abs(pos[face] - centre), axis=1)
    outward = np.sign((pos[face] - centre)[np.arange(face.sum()), axis])
    assert np.all(normal[face][np.arange(face.sum()), axis] * outward > np.cos(np.radians(2.5)))


def test_a_wall_is_not_a_surface(still_block):
    sim = still_block
    dx = sim.const.spacing
    _, lam, walls = _shifts(sim)
    st = sim.state
    lam2, _, cls = detect_free_surface(st.pos, st.mass, st.rho, st.h, sim.neighbours.offsets, sim.neighbours.indices,
                                       sim.const.kid, sim.const.support, walls, sim.planes, sim.boxes)
    # the step's detection is this function's (to round-off, which the eigenvalue's acos raises to 2e-9 at
    # the corners, where the eigenvalues are close)
    assert np.allclose(lam, lam2, rtol=0, atol=1e-6)
    z = st.pos[:, 2]
    top = z > z.max() - 1e-9
    assert np.all(cls[top] != INTERIOR)
    assert np.sum(cls[top] == SURFACE) > 0.5 * np.sum(top)
    assert np.all(cls[z < z.max() - 1.5 * dx] != SURFACE)  # floor, sides, edges and corners by the walls
    # without the walls' part the wall layer would be taken for a surface
    _, _, cls_cut = detect_free_surface(st.pos, st.mass, st.rho, st.h, sim.neighbours.offsets,
                                        sim.neighbours.indices, sim.const.kid, sim.const.support)
    assert np.all(cls_cut[z < dx] == SURFACE)  # the floor layer


def test_shift_is_tangent_at_the_surface(still_block):
    sim = still_block
    dx = sim.const.spacing
    rng = np.random.default_rng(3)
    start = sim.state.pos.copy()
    moved = start + rng.uniform(-0.1, 0.1, start.shape) * dx
    moved = np.clip(moved, 0.5 * dx, 1 - 0.5 * dx)  # clear of the walls
    try:
        shift, lam, walls = _shifts(sim, pos=moved)
        st = sim.state
        _, normal, cls = detect_free_surface(st.pos, st.mass, st.rho, st.h, sim.neighbours.offsets,
                                             sim.neighbours.indices, sim.const.kid, sim.const.support, walls,
                                             sim.planes, sim.boxes)
        raw, _, _ = _shifts(sim, lam_surface=1e-9, lam_near=1e-9, pos=moved)
    finally:
        sim.state.pos[:] = start
    near = (cls != INTERIOR) & np.all(np.abs(moved[:, :2] - 0.5) < 0.5 - 2 * dx, axis=1)
    assert near.sum() > 20
    along_normal = np.einsum("ij,ij->i", shift[near], normal[near])
    assert np.all(np.abs(along_normal) < 1e-12 * dx)
    raw_normal = np.einsum("ij,ij->i", raw[near], normal[near])
    assert np.max(np.abs(raw_normal)) > 1e-3 * dx  # there was a normal part to remove
    assert np.max(np.linalg.norm(shift[near], axis=1)) > 1e-4 * dx


_DX = 0.01
_R = 0.5 * _DX
_TANK_LO, _TANK_HI = np.zeros(3), np.array([0.2, 0.1, 0.15])
_TANK = tank_planes(*_TANK_HI)


def _clear(point, planes, boxes):
    bad = np.empty(1, dtype=np.bool_)
    clearance_mask(np.ascontiguousarray(point, dtype=np.float64).reshape(1, 3), _R, planes, boxes,
                   1e-12 * 0.5, bad)
    return not bad[0]


_point = st.tuples(*(st.floats(0.0, 1.0) for _ in range(3)))
_step = st.tuples(*(st.floats(-0.5, 0.5) for _ in range(3)))


@settings(max_examples=300, deadline=None)
@given(start=_point, step=_step, box=st.tuples(_point, _point), tilt=st.tuples(st.floats(-1, 1), st.floats(-1, 1)),
       use_plane=st.booleans(), use_box=st.booleans())
def test_shift_keeps_every_centre_clear_of_the_walls(start, step, box, tilt, use_plane, use_box):
    """Random walls (the tank, an inclined plane, a box obstacle), a random clear start near them and a
    random shift up to half a spacing per axis: the shifted centre is clear of every wall."""
    planes = _TANK
    if use_plane:
        normal = np.array([tilt[0], tilt[1], 1.0])
        normal /= np.linalg.norm(normal)
        planes = np.vstack([planes, np.concatenate([[0.1, 0.05, 0.03], normal])])
    boxes = np.zeros((0, 6))
    if use_box:
        lo = np.array([0.05, 0.02, 0.0]) + np.array(box[0]) * np.array([0.05, 0.03, 0.05])
        boxes = np.concatenate([lo, lo + 0.02 + np.array(box[1]) * 0.03]).reshape(1, 6)
    planes = np.ascontiguousarray(planes)
    # a start near the walls: within two spacings of the tank's faces, and clear
    x0 = _R + np.array(start) * 2 * _DX
    x0 = np.where(np.array(start) > 0.5, _TANK_HI - x0, x0)
    if not _clear(x0, planes, boxes):
        return
    target = x0 + np.array(step) * _DX
    x1 = np.array(keep_clear(*target, *x0, _R, planes, boxes))
    assert _clear(x1, planes, boxes)
    if not use_plane and not use_box:
        # the tank alone: the projection of the target on the clear box, not the unshifted centre
        assert np.allclose(x1, np.clip(target, _TANK_LO + _R, _TANK_HI - _R), rtol=0, atol=1e-15)


def test_shift_of_a_random_cloud_keeps_clearance():
    """End to end (the step's loop, with its wall fields): a random cloud in a tank with an obstacle, a
    coefficient large enough that the limit (0.5 dx) acts: every shifted centre is clear."""
    case = load_case("dam-break-obstacle", ["solver.shifting.enabled=true", "solver.shifting.coefficient=10",
                                            "solver.shifting.max_shift=0.5"])
    case = respace(case, 0.02)
    sim = Simulation.from_case(case)
    rng = np.random.default_rng(7)
    start = sim.state.pos + rng.uniform(-0.2, 0.2, sim.state.pos.shape) * sim.const.spacing
    bad = np.empty(len(start), dtype=np.bool_)
    clearance_mask(start, sim.const.radius, sim.planes, sim.boxes, 0.0, bad)
    start[bad] = sim.state.pos[bad]
    shift, _, _ = _shifts(sim, pos=start)
    assert np.max(np.linalg.norm(shift, axis=1)) > 0.1 * sim.const.spacing
    end = start + shift
    clearance_mask(end, sim.const.radius, sim.planes, sim.boxes, 1e-12 * sim.const.radius, bad)
    assert not bad.any()


def test_shifting_off_by_default_and_needs_the_wall_integrals():
    from rbcsph.config.models import Solver
    from pydantic import ValidationError

    assert not Solver().shifting.enabled
    assert not Solver(recipe="paper").shifting.enabled
    with pytest.raises(ValidationError, match="solver.shifting.enabled = true with solver.wall_model"):
        Solver(recipe="paper", shifting={"enabled": True})
    with pytest.raises(ValidationError, match="lambda_near"):
        Solver(shifting={"lambda_surface": 0.8, "lambda_near": 0.6})


@pytest.mark.parametrize("integrator", ["euler", "symplectic"])
def test_a_step_with_shifting(integrator):
    """The stage in both integrators: a few steps of the still water; every centre clear of the walls."""
    case = respace(load_case("hydrostatic", ["solver.shifting.enabled=true", f"solver.integrator={integrator}"]
                             + (["solver.time_step=fixed"] if integrator == "euler" else [])), 0.1)
    sim = Simulation.from_case(case)
    for _ in range(3):
        sim.step()
    st = sim.state
    bad = np.empty(st.n, dtype=np.bool_)
    clearance_mask(st.pos, sim.const.radius, sim.planes, sim.boxes, 1e-12 * sim.const.radius, bad)
    assert not bad.any()
