"""The collision engine with moving walls (rbcsph.walls.collisions_moving.collide_moving_walls): contact and response in the
wall's frame. Laws for all inputs (hypothesis): no centre behind a wall or inside a box at the end of any
step, for translating planes and boxes and a rotating tank; the speed relative to the walls does not grow
(CR = 1, CF = 0 keeps it); with walls at rest the moving engine is the engine at rest, bit for bit.
Exact cases: a piston overtaking a particle, a box pushing one, a tank moving at constant velocity."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from rbcsph.walls.geometry import make_boxes, tank_planes
from rbcsph.walls.motion import LinearProfile, RigidMotion, SineProfile, ZeroProfile
from rbcsph.walls.collisions import clearance_violations, collide_particles
from rbcsph.walls.collisions_moving import collide_moving_walls

R = 0.01
DT = 0.05
END_TOL = 1e-9  # metres: the final centre may be this close behind a contact plane (round-off)

coord = st.floats(0.05, 0.95)
speed = st.floats(-6.0, 6.0)
shift = st.floats(-0.04, 0.04)


def _step(pos, vel, planes0, planes1, boxes0, boxes1, cr=1.0, cf=0.0, rotation=None, passes=64):
    p, v = np.array(pos, dtype=float), np.array(vel, dtype=float)  # copies: the engine moves them in place
    ncoll = np.zeros(len(p), dtype=np.int32)
    bad = collide_moving_walls(p, v, DT, R, planes0, planes1, boxes0, boxes1, cr, cf, passes, ncoll,
                               rotation=rotation)
    assert bad == -1
    return p, v, ncoll


def _shifted_planes(planes, d):
    out = planes.copy()
    out[:, :3] += d
    return np.ascontiguousarray(out)


def _shifted_boxes(boxes, d):
    out = boxes.copy()
    out[:, :3] += d
    out[:, 3:] += d
    return np.ascontiguousarray(out)


def _box(lo):
    """The obstacle of these tests: a 0.2 x 0.15 x 0.1 box with its low corner at ``lo``."""
    return make_boxes([[lo[0], lo[1], lo[2], lo[0] + 0.2, lo[1] + 0.15, lo[2] + 0.1]])


def _clear_start(points, planes, boxes):
    return np.setdiff1d(np.arange(len(points)), clearance_violations(points, R, planes, boxes))


@settings(max_examples=60, deadline=None)
@given(pts=st.lists(st.tuples(coord, coord, coord, speed, speed, speed), min_size=1, max_size=12),
       tank_moves=st.lists(st.tuples(shift, shift, shift), min_size=1, max_size=5),
       box_moves=st.lists(st.tuples(shift, shift, shift), min_size=5, max_size=5),
       lo=st.tuples(st.floats(0.3, 0.5), st.floats(0.3, 0.5), st.floats(0.3, 0.5)),
       cr=st.floats(0.0, 1.0), cf=st.floats(0.0, 1.0))
def test_no_centre_behind_a_moving_wall_or_inside_a_moving_box(pts, tank_moves, box_moves, lo, cr, cf):
    """A closed tank and a box, each translating by its own random displacement every step (a few steps):
    every centre ends every step at least r from every wall where the walls are at the end of the step."""
    planes = tank_planes(1.0, 1.0, 1.0)
    boxes = _box(lo)
    data = np.array(pts)
    keep = _clear_start(data[:, :3], planes, boxes)
    assume(len(keep) > 0)  # an example with no clear start is discarded, not passed
    pos, vel = data[keep, :3], data[keep, 3:]
    for step, d_tank in enumerate(tank_moves):
        planes1 = _shifted_planes(planes, np.array(d_tank))
        boxes1 = _shifted_boxes(boxes, np.array(box_moves[step]))
        pos, vel, ncoll = _step(pos, vel, planes, planes1, boxes, boxes1, cr, cf)
        assert np.all(ncoll >= 0)
        assert len(clearance_violations(pos, R, planes1, boxes1, tol=END_TOL)) == 0
        planes, boxes = planes1, boxes1


@settings(max_examples=80, deadline=None)
@given(pts=st.lists(st.tuples(coord, coord, coord, speed, speed, speed), min_size=1, max_size=12),
       d=st.tuples(shift, shift, shift), lo=st.tuples(st.floats(0.3, 0.5), st.floats(0.3, 0.5),
                                                      st.floats(0.3, 0.5)),
       cr=st.floats(0.0, 1.0), cf=st.floats(0.0, 1.0))
def test_speed_relative_to_the_walls_does_not_grow(pts, d, lo, cr, cf):
    """Tank and box moving together at W = D / dt: |V - W| after the step <= before, and kept (to
    round-off) with CR = 1, CF = 0, as for walls at rest (the rules act on the velocity relative to the
    wall)."""
    planes = tank_planes(1.0, 1.0, 1.0)
    boxes = _box(lo)
    data = np.array(pts)
    keep = _clear_start(data[:, :3], planes, boxes)
    assume(len(keep) > 0)  # an example with no clear start is discarded, not passed
    w = np.array(d) / DT
    d = np.array(d)
    before = np.linalg.norm(data[keep, 3:] - w, axis=1)
    for c_r, c_f in ((1.0, 0.0), (cr, cf)):
        _, vel, ncoll = _step(data[keep, :3], data[keep, 3:], planes, _shifted_planes(planes, d), boxes,
                              _shifted_boxes(boxes, d), c_r, c_f)
        after = np.linalg.norm(vel - w, axis=1)
        assert np.all(after <= before * (1 + 1e-12) + 1e-12)
        if (c_r, c_f) == (1.0, 0.0):
            np.testing.assert_allclose(after, before, rtol=1e-12, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(pts=st.lists(st.tuples(coord, coord, coord, speed, speed, speed), min_size=1, max_size=12),
       lo=st.tuples(st.floats(0.3, 0.5), st.floats(0.3, 0.5), st.floats(0.3, 0.5)),
       cr=st.floats(0.0, 1.0), cf=st.floats(0.0, 1.0))
def test_walls_at_rest_give_the_engine_at_rest_bit_for_bit(pts, lo, cr, cf):
    planes = np.vstack([tank_planes(1.0, 1.0, 1.0), [[0.0, 0.0, 0.1, 0.2, 0.0, 1.0]]])
    planes[-1, 3:] /= np.linalg.norm(planes[-1, 3:])
    boxes = _box(lo)
    data = np.array(pts)
    keep = _clear_start(data[:, :3], planes, boxes)
    assume(len(keep) > 0)  # an example with no clear start is discarded, not passed
    p_ref, v_ref = data[keep, :3].copy(), data[keep, 3:].copy()
    n_ref = np.zeros(len(keep), dtype=np.int32)
    collide_particles(p_ref, v_ref, DT, R, planes, boxes, cr, cf, 64, n_ref)
    p, v, n = _step(data[keep, :3], data[keep, 3:], planes, planes.copy(), boxes, boxes.copy(), cr, cf)
    np.testing.assert_array_equal(p, p_ref)
    np.testing.assert_array_equal(v, v_ref)
    np.testing.assert_array_equal(n, n_ref)


unit = st.floats(-1.0, 1.0)


@settings(max_examples=60, deadline=None)
@given(pts=st.lists(st.tuples(coord, coord, coord, speed, speed, speed), min_size=1, max_size=12),
       axis=st.tuples(unit, unit, unit), rate=st.floats(-3.0, 3.0), amp=st.floats(0.0, 0.5),
       vel_t=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)), t0=st.floats(0.0, 2.0),
       cr=st.floats(0.0, 1.0), cf=st.floats(0.0, 1.0))
def test_no_centre_outside_a_rotating_tank(pts, axis, rate, amp, vel_t, t0, cr, cf):
    """A closed tank turning about a random axis through its centre (a sine and a constant rate of rotation,
    while translating): a few steps, every centre inside the tank where it is at the end of each step."""
    k = np.array(axis)
    assume(np.linalg.norm(k) >= 1e-3)  # no axis to turn about: discarded, not passed
    k = k / np.linalg.norm(k)
    motion = RigidMotion(translation=LinearProfile(np.array(vel_t)),
                         angle=SineProfile(np.array([amp]), 1.3, 0.0, 0.0) if amp > 0 else LinearProfile(
                             np.array([rate])), centre=np.array([0.5, 0.5, 0.5]), axis=k)
    planes_ref = tank_planes(1.0, 1.0, 1.0)
    no_boxes = make_boxes(None)
    pose = motion.pose(t0)
    data = np.array(pts)
    start = pose.place(data[:, :3])  # reference points inside the tank, carried to its place at t0
    keep = _clear_start(data[:, :3], planes_ref, no_boxes)
    assume(len(keep) > 0)  # an example with no clear start is discarded, not passed
    pos, vel = start[keep], data[keep, 3:]
    t = t0
    for _ in range(4):
        pose0, pose1 = motion.pose(t), motion.pose(t + DT)
        pos, vel, ncoll = _step(pos, vel, planes_ref, None, no_boxes, None, cr, cf, rotation=(pose0, pose1))
        assert np.all(ncoll >= 0)
        planes1 = planes_ref.copy()
        planes1[:, :3] = pose1.place(planes_ref[:, :3])
        planes1[:, 3:] = pose1.turn(planes_ref[:, 3:])
        assert len(clearance_violations(pos, R, planes1, no_boxes, tol=END_TOL)) == 0
        t += DT


def test_a_piston_overtakes_a_particle_at_rest():
    """Piston x = W t, W = 1 m/s; a particle at rest at x = 0.05 (r = 0.01) is hit at t = 0.04 and leaves at
    2 W (elastic bounce off a wall of infinite mass): at t = 0.1 it is at 0.05 + 2 (0.1 - 0.04) = 0.17."""
    planes0 = np.array([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
    planes1 = _shifted_planes(planes0, np.array([0.1, 0.0, 0.0]))
    p = np.array([[0.05, 0.3, 0.3]])
    v = np.zeros((1, 3))
    ncoll = np.zeros(1, dtype=np.int32)
    collide_moving_walls(p, v, 0.1, R, planes0, planes1, make_boxes(None), make_boxes(None), 1.0, 0.0, 64, ncoll)
    np.testing.assert_allclose(p[0], [0.17, 0.3, 0.3], atol=1e-14)
    np.testing.assert_allclose(v[0], [2.0, 0.0, 0.0], atol=1e-14)
    assert ncoll[0] == 1
    # CR = 0: it stays on the piston's face and moves with it
    p, v = np.array([[0.05, 0.3, 0.3]]), np.zeros((1, 3))
    collide_moving_walls(p, v, 0.1, R, planes0, planes1, make_boxes(None), make_boxes(None), 0.0, 0.0, 64, ncoll)
    np.testing.assert_allclose(p[0], [0.11, 0.3, 0.3], atol=1e-14)
    np.testing.assert_allclose(v[0], [1.0, 0.0, 0.0], atol=1e-14)


def test_a_fast_box_pushes_a_particle_and_friction_drags_it():
    """A box moving at 2 m/s along x hits a particle moving at (0, 0.5, 0): with CF = 1 the tangential
    velocity relative to the box is removed (the particle takes the box's tangential velocity, 0), the
    normal one reversed: V = W + (-CR (V - W).n n) = (4, 0, 0) for CR = 1."""
    boxes0 = make_boxes([[0.0, 0.0, 0.0, 0.1, 1.0, 1.0]])
    boxes1 = _shifted_boxes(boxes0, np.array([0.2, 0.0, 0.0]))
    p, v = np.array([[0.15, 0.5, 0.5]]), np.array([[0.0, 0.5, 0.0]])
    ncoll = np.zeros(1, dtype=np.int32)
    collide_moving_walls(p, v, 0.1, R, np.zeros((0, 6)), np.zeros((0, 6)), boxes0, boxes1, 1.0, 1.0, 64, ncoll)
    np.testing.assert_allclose(v[0], [4.0, 0.0, 0.0], atol=1e-14)
    assert p[0, 0] >= boxes1[0, 3] + R - 1e-12 and ncoll[0] == 1


def test_a_tank_at_constant_velocity_carries_its_particles_exactly():
    """Particles at rest relative to a tank moving at constant velocity never touch a wall: they move freely,
    bit for bit the free motion."""
    planes0 = tank_planes(1.0, 1.0, 1.0)
    w = np.array([0.3, -0.2, 0.1])
    pos = np.array([[0.011, 0.5, 0.5], [0.5, 0.989, 0.011], [0.5, 0.5, 0.5]])
    vel = np.tile(w, (3, 1))
    expected = pos + vel * DT
    p, v, ncoll = _step(pos, vel, planes0, _shifted_planes(planes0, w * DT), make_boxes(None), make_boxes(None))
    np.testing.assert_array_equal(p, expected)
    np.testing.assert_array_equal(v, vel)
    assert np.all(ncoll == 0)


def test_rotation_without_collisions_is_the_free_motion():
    motion = RigidMotion(translation=ZeroProfile(3), angle=LinearProfile(np.array([0.5])),
                         centre=np.array([0.5, 0.5, 0.5]), axis=np.array([0.0, 0.0, 1.0]))
    pos, vel = np.array([[0.5, 0.5, 0.5]]), np.array([[0.1, 0.0, 0.0]])
    p, v, n = _step(pos, vel, tank_planes(1.0, 1.0, 1.0), None, make_boxes(None), None,
                    rotation=(motion.pose(0.0), motion.pose(DT)))
    np.testing.assert_array_equal(p, pos + vel * DT)
    np.testing.assert_array_equal(v, vel)
    assert math.isclose(float(p[0, 0]), 0.505) and n[0] == 0


def test_a_run_with_a_moving_tank_writes_its_walls_at_every_snapshot(tmp_path):
    """A tiny run (125 particles) in a tank moving at 0.5 m/s: walls.pvd lists one walls file per snapshot,
    read back with meshio, the tank's corners displaced by 0.5 t; the water moves with the tank."""
    import meshio

    from rbcsph.config.case_files import load_case
    from rbcsph.io import read_pvd
    from rbcsph.solver.runner import run_case

    case = load_case("hydrostatic", ["solver.recipe=paper", "fluid[0].spacing=0.2", "solver.dt=1e-3",
                                     "solver.t_end=0.01", "output.snapshot_every=0.005", "output.hdf5=false",
                                     "output.figures=false", "tank.motion={kind='linear', velocity=[0.5, 0, 0]}"])
    run_case(case, tmp_path, progress=False, figures=False)
    entries = read_pvd(tmp_path / "walls.pvd")
    assert [t for t, _ in entries] == pytest.approx([0.0, 0.005, 0.01])
    for t, name in entries:
        mesh = meshio.read(tmp_path / name)
        np.testing.assert_allclose(mesh.points[:8].min(axis=0), [0.5 * t, 0.0, 0.0], atol=1e-12)
    last = meshio.read(tmp_path / read_pvd(tmp_path / "particles.pvd")[-1][1])
    np.testing.assert_allclose(last.point_data["velocity"], np.tile([0.5, 0.0, 0.0], (len(last.points), 1)),
                               atol=1e-9)


def _tiny(motion: str, *more):
    from rbcsph.config.case_files import load_case

    return load_case("hydrostatic", ["solver.recipe=paper", "fluid[0].spacing=0.2", "solver.dt=1e-3",
                                     "solver.formulation=standard", "output.hdf5=true", "output.vtk=false",
                                     "output.figures=false", f"tank.motion={motion}", *more])


def test_a_resumed_run_with_moving_walls_ends_where_the_whole_run_ends(tmp_path):
    """The walls are put back where they are at the snapshot's time (Simulation.from_snapshot): a run
    stopped at 0.01 s and resumed to 0.02 s ends bit for bit as the run to 0.02 s, in a sloshing tank."""
    from rbcsph.io import SnapshotFile
    from rbcsph.solver.runner import run_case

    motion = "{kind='sine', amplitude=[0.05, 0.02, 0], period=0.05}"
    whole, part = tmp_path / "whole", tmp_path / "part"
    run_case(_tiny(motion, "solver.t_end=0.02", "output.snapshot_every=0.01"), whole, progress=False, figures=False)
    run_case(_tiny(motion, "solver.t_end=0.01", "output.snapshot_every=0.01"), part, progress=False, figures=False)
    run_case(_tiny(motion, "solver.t_end=0.02", "output.snapshot_every=0.01"), part, resume=True, progress=False,
             figures=False)
    with SnapshotFile(whole / "snapshots.h5", mode="r") as a, SnapshotFile(part / "snapshots.h5", mode="r") as b:
        step_a, _, arrays_a = a.read_snapshot()
        step_b, _, arrays_b = b.read_snapshot()
    assert step_a == step_b == 20
    for key in ("pos", "vel", "rho"):
        np.testing.assert_array_equal(arrays_a[key], arrays_b[key])


def test_a_rotating_tank_keeps_its_water_inside():
    """A closed tank rocking about y through its centre (+-20 deg, period 0.1 s): the water starts with the
    tank's velocity omega x r, and after 60 steps every centre is inside the tank where it then is."""
    from rbcsph.solver.simulation import Simulation

    case = _tiny("{kind='sine', angle_amplitude=20.0, period=0.1, centre=[0.5, 0.5, 0.5], "
                 "axis=[0, 1, 0]}", "solver.t_end=0.06", "tank.open_top=false")
    sim = Simulation.from_case(case)
    omega = 2 * math.pi / 0.1 * math.radians(20.0)  # d/dt of 20 deg sin(2 pi t / 0.1) at t = 0
    r = sim.state.pos - [0.5, 0.5, 0.5]
    np.testing.assert_allclose(sim.state.vel, np.cross([0.0, omega, 0.0], r), atol=1e-12)
    sim.run()
    assert sim.step_count == 60
    assert len(clearance_violations(sim.state.pos, sim.const.radius, sim.planes, sim.boxes, tol=1e-9)) == 0
    np.testing.assert_allclose(sim.planes[4, 3:], sim.wall_motion.tank_pose(sim.time).turn([0.0, 0.0, 1.0]))
    assert not np.allclose(sim.planes[4, 3:], [0.0, 0.0, 1.0])  # it did turn


def test_a_piston_and_a_towed_box_never_have_a_centre_behind_or_inside():
    """A run with a piston plane pushed into the water (ramped in to 1 m/s) and a box driven into it from the
    dry end of the tank at 2 m/s the other way: at every step, every centre is in front of the piston and outside the box (with
    the clearance r), where they then are."""
    from rbcsph.config.case_files import load_case
    from rbcsph.solver.simulation import Simulation

    case = load_case("hydrostatic", [
        "solver.recipe=paper", "fluid[0].spacing=0.1", "fluid[0].lo=[0.2, 0, 0]", "fluid[0].hi=[0.7, 1, 0.5]",
        "solver.dt=1e-3", "solver.t_end=0.08", "solver.formulation=standard",
        "planes=[{point = [0.1, 0, 0], normal = [1, 0, 0], motion = {kind = 'linear', velocity = [1, 0, 0], "
        "ramp = 0.02}}]",
        "obstacles=[{lo = [0.75, 0.4, 0.1], hi = [0.85, 0.6, 0.3], motion = {kind = 'linear', "
        "velocity = [-2, 0, 0]}}]"])
    sim = Simulation.from_case(case)
    seen, hits = [], []

    def count(s):
        seen.append(len(clearance_violations(s.state.pos, s.const.radius, s.planes, s.boxes, tol=1e-9)))
        hits.append(int(np.sum(s.state.ncoll > 0)))

    sim.run(callbacks=[count])
    assert len(seen) == 80 and max(seen) == 0
    assert sum(hits) > 50  # the walls did hit the water
    assert sim.planes[-1, 0] == pytest.approx(0.1 + 0.01 + (0.08 - 0.02))  # the ramp's half plus the rest
    assert sim.boxes[0, 0] == pytest.approx(0.75 - 0.16)
