"""The collision engine with rotating walls (rbcsph.walls.collisions_turning.collide_rotating: every plane, box and the tank's
planes with its own translation and rotation over the step, contact and response in each wall's frame).

Laws for all inputs (hypothesis): no centre behind a plane or inside a box at the end of any step, where the
walls are at the end of the step (rotating planes in a tank, rotating boxes, a rotating tank with a box of
its own motion); a collision keeps the speed relative to the wall at the contact point with CR = 1, CF = 0
and never grows it otherwise; the contact point is on the wall's contact surface at the contact time. Exact
checks: with translation only the engine is collide_moving's to round-off; a box turning with the tank gives
the tank-frame computation; a particle at rest hit by a flap leaves at the flap's speed there, doubled."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from rbcsph.walls.geometry import make_boxes, tank_planes
from rbcsph.walls.motion import LinearProfile, RigidMotion, SineProfile, ZeroProfile, rotation_matrix
from rbcsph.walls.collisions import clearance_violations
from rbcsph.walls.collisions_moving import collide_moving_walls
from rbcsph.walls.collisions_turning import collide_rotating_walls, still_frames, trace_rotating_step

R = 0.01
DT = 0.02
END_TOL = 1e-9  # metres: the final centre may be this close behind a contact plane (round-off)
NO_BOXES = make_boxes(None)

coord = st.floats(0.05, 0.95)
speed = st.floats(-5.0, 5.0)
unit = st.floats(-1.0, 1.0)
point = st.tuples(st.floats(0.2, 0.8), st.floats(0.2, 0.8), st.floats(0.2, 0.8))
particles = st.lists(st.tuples(coord, coord, coord, speed, speed, speed), min_size=1, max_size=12)


def _axis(a):
    k = np.array(a, dtype=float)
    assume(np.linalg.norm(k) >= 1e-3)  # no axis to turn about: discarded, not passed
    return k / np.linalg.norm(k)


def _motion(axis, centre, rate, amp, vel):
    """A rigid motion: a rotation (a sine of ``amp`` rad, or a constant ``rate`` rad/s) about ``axis`` through
    ``centre``, and a translation at the constant velocity ``vel``."""
    angle = SineProfile(np.array([amp]), 0.9, 0.3, 0.0) if amp > 0 else LinearProfile(np.array([rate]))
    return RigidMotion(translation=LinearProfile(np.array(vel, dtype=float)), angle=angle,
                       centre=np.array(centre, dtype=float), axis=axis)


def _frame_rows(motions, t0, t1):
    return np.array([still_frames(1)[0] if m is None else m.step_frame(t0, t1) for m in motions]).reshape(-1, 14)


def _planes_at(planes_ref, motions, t):
    out = planes_ref.copy()
    for k, m in enumerate(motions):
        if m is not None:
            pose = m.pose(t)
            out[k, :3] = pose.place(planes_ref[k, :3])
            out[k, 3:] = pose.turn(planes_ref[k, 3:])
    return out


def _inside_box_count(pos, box_ref, motion, t):
    """Centres closer than R to a box (its reference ``box_ref``) where ``motion`` puts it at ``t``."""
    local = pos if motion is None else (pos - motion.pose(t).origin) @ motion.pose(t).rotation + motion.centre
    return len(clearance_violations(local, R, np.zeros((0, 6)), box_ref[None, :], tol=END_TOL))


def _run(pos, vel, planes_ref, plane_motions, boxes_ref, box_motions, t0, steps, cr, cf):
    """``steps`` steps from ``t0``; after each, assert the end-of-step guarantee for every wall."""
    t = t0
    for _ in range(steps):
        ncoll = np.zeros(len(pos), dtype=np.int32)
        bad = collide_rotating_walls(pos, vel, DT, R, planes_ref, _frame_rows(plane_motions, t, t + DT), boxes_ref,
                                     _frame_rows(box_motions, t, t + DT), cr, cf, 64, ncoll)
        assert bad == -1 and np.all(ncoll >= 0)
        t += DT
        assert len(clearance_violations(pos, R, _planes_at(planes_ref, plane_motions, t), None, tol=END_TOL)) == 0
        for j, m in enumerate(box_motions):
            assert _inside_box_count(pos, boxes_ref[j], m, t) == 0
    return pos, vel


def _clear(points, planes, boxes):
    return np.setdiff1d(np.arange(len(points)), clearance_violations(points, R, planes, boxes))


@settings(max_examples=50, deadline=None)
@given(pts=particles, axis=st.tuples(unit, unit, unit), centre=point, rate=st.floats(-6.0, 6.0),
       amp=st.floats(0.0, 0.6), vel=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)),
       tilt=st.tuples(unit, unit, unit), t0=st.floats(0.0, 1.0), cr=st.floats(0.0, 1.0), cf=st.floats(0.0, 1.0))
def test_no_centre_behind_a_rotating_plane(pts, axis, centre, rate, amp, vel, tilt, t0, cr, cf):
    """A closed tank at rest and an extra plane (random point and normal) turning about a random axis, a few
    steps: every centre in front of every plane where it is at the end of each step."""
    k = _axis(axis)
    n = _axis(tilt)
    motion = _motion(k, centre, rate, amp, vel)
    extra = np.array([[*centre, *n]])
    planes_ref = np.ascontiguousarray(np.vstack([tank_planes(1.0, 1.0, 1.0), extra]))
    motions = [None] * 6 + [motion]
    data = np.array(pts)
    start = _planes_at(planes_ref, motions, t0)
    keep = _clear(data[:, :3], start, NO_BOXES)
    assume(len(keep) > 0)  # no clear start: discarded, not passed
    _run(data[keep, :3].copy(), data[keep, 3:].copy(), planes_ref, motions, NO_BOXES, [], t0, 4, cr, cf)


@settings(max_examples=50, deadline=None)
@given(pts=particles, axis=st.tuples(unit, unit, unit), rate=st.floats(-8.0, 8.0), amp=st.floats(0.0, 0.8),
       vel=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)),
       lo=st.tuples(st.floats(0.3, 0.45), st.floats(0.3, 0.45), st.floats(0.3, 0.45)),
       t0=st.floats(0.0, 1.0), cr=st.floats(0.0, 1.0), cf=st.floats(0.0, 1.0))
def test_no_centre_inside_a_rotating_box(pts, axis, rate, amp, vel, lo, t0, cr, cf):
    """A closed tank at rest and a box (0.2 x 0.15 x 0.1) turning about a random axis through its centre
    while translating: every centre outside the box where it is at the end of each step."""
    k = _axis(axis)
    box = np.array([lo[0], lo[1], lo[2], lo[0] + 0.2, lo[1] + 0.15, lo[2] + 0.1])
    motion = _motion(k, 0.5 * (box[:3] + box[3:]), rate, amp, vel)
    planes_ref = tank_planes(1.0, 1.0, 1.0)
    boxes_ref = make_boxes([box])
    data = np.array(pts)
    pose = motion.pose(t0)
    keep = np.array([a for a in _clear(data[:, :3], planes_ref, NO_BOXES)
                     if _inside_box_count(data[a:a + 1, :3], box, motion, t0) == 0], dtype=int)
    assume(len(keep) > 0 and pose is not None)
    _run(data[keep, :3].copy(), data[keep, 3:].copy(), planes_ref, [None] * 6, boxes_ref, [motion], t0, 4, cr, cf)


@settings(max_examples=50, deadline=None)
@given(pts=particles, axis=st.tuples(unit, unit, unit), rate=st.floats(-4.0, 4.0), amp=st.floats(0.0, 0.4),
       box_axis=st.tuples(unit, unit, unit), box_rate=st.floats(-8.0, 8.0),
       box_vel=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)),
       t0=st.floats(0.0, 1.0), cr=st.floats(0.0, 1.0), cf=st.floats(0.0, 1.0))
def test_no_centre_outside_a_rotating_tank_or_inside_its_box(pts, axis, rate, amp, box_axis, box_rate, box_vel,
                                                             t0, cr, cf):
    """A tank rocking about a random axis through its centre, and a box in it with a motion of its own: every
    centre inside the tank and outside the box where they are at the end of each step."""
    tank = _motion(_axis(axis), (0.5, 0.5, 0.5), rate, amp, (0.0, 0.0, 0.0))
    box = np.array([0.4, 0.42, 0.45, 0.6, 0.58, 0.55])
    box_motion = _motion(_axis(box_axis), (0.5, 0.5, 0.5), box_rate, 0.0, box_vel)
    planes_ref = tank_planes(1.0, 1.0, 1.0)
    motions = [tank] * 6
    data = np.array(pts)
    start = tank.pose(t0).place(data[:, :3])  # reference points carried into the tank at t0
    keep = np.array([a for a in _clear(data[:, :3], planes_ref, NO_BOXES)
                     if _inside_box_count(start[a:a + 1], box, box_motion, t0) == 0], dtype=int)
    assume(len(keep) > 0)
    _run(start[keep].copy(), data[keep, 3:].copy(), planes_ref, motions, make_boxes([box]), [box_motion], t0, 4,
         cr, cf)


def _wall_state(row, x, tau):
    """Wall velocity ``W(x) = do/dt + (dtheta/dt) k x (x - o(tau))`` and the rotation at ``tau``, from a frame
    row (numpy, independent of the engine's Numba code)."""
    k, o = row[3:6], row[6:9] + tau * row[9:12]
    return row[9:12] / DT + np.cross(row[13] / DT * k, x - o), rotation_matrix(k, row[12] + tau * row[13])


near = st.floats(0.3, 0.7)  # starts near the wall of the next test (most of its particles hit it)


@settings(max_examples=80, deadline=None)
@given(pts=st.lists(st.tuples(near, near, st.floats(0.5, 0.56), speed, speed, speed), min_size=1, max_size=12),
       axis=st.tuples(unit, unit, unit), rate=st.floats(-8.0, 8.0),
       vel=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)), as_box=st.booleans(),
       cr=st.floats(0.0, 1.0), cf=st.floats(0.0, 1.0), elastic=st.booleans())
def test_a_collision_keeps_the_speed_relative_to_the_wall(pts, axis, rate, vel, as_box, cr, cf, elastic):
    """One rotating wall alone (a plane, or a box), so every collision is with it: at each collision the
    contact point is on the wall's contact surface at the contact time, and the speed relative to the wall
    there, |V - W(X)|, is kept with CR = 1, CF = 0 and never grows otherwise."""
    if elastic:
        cr, cf = 1.0, 0.0
    k = _axis(axis)
    centre = np.array([0.5, 0.5, 0.5])
    motion = _motion(k, centre, rate, 0.0, vel)
    if as_box:
        planes_ref, boxes_ref = np.zeros((0, 6)), make_boxes([[0.4, 0.42, 0.45, 0.6, 0.58, 0.55]])
    else:
        planes_ref, boxes_ref = np.array([[0.5, 0.5, 0.5, 0.0, 0.0, 1.0]]), NO_BOXES
    t0 = 0.1
    row = motion.step_frame(t0, t0 + DT)
    pf = row[None, :] if not as_box else np.zeros((0, 14))
    bf = row[None, :] if as_box else np.zeros((0, 14))
    pose = motion.pose(t0)
    data = np.array(pts)
    local = data[:, :3].copy()
    if as_box:  # about the box: its centre's height, and above or below it
        local[:, 2] = 0.5 + np.where(np.arange(len(local)) % 2, 1.0, -1.0) * (local[:, 2] - 0.45)
    keep = _clear(local, planes_ref, boxes_ref)
    assume(len(keep) > 0)
    hits = 0
    for a in keep:
        c0 = pose.place(local[a])
        cfin, vfin, n, rows = trace_rotating_step(c0, data[a, 3:], DT, R, planes_ref, pf, boxes_ref, bf, cr, cf)
        for x, tau, before, after in zip(rows[:, :3], rows[:, 3], rows[:, 4:7], rows[:, 7:10]):
            w, rot = _wall_state(row, x, tau)
            ref = (x - (row[6:9] + tau * row[9:12])) @ rot + row[:3]  # the contact point in the wall's frame
            if as_box:
                gap = np.maximum(np.maximum(boxes_ref[0, :3] - ref, ref - boxes_ref[0, 3:]), 0.0)
                assert abs(np.max(np.abs(gap)) - R) < 1e-9 or np.max(np.abs(gap)) <= R + 1e-9
            else:
                assert abs(ref[2] - 0.5 - R) < 1e-9
            u0, u1 = np.linalg.norm(before - w), np.linalg.norm(after - w)
            if elastic:
                assert math.isclose(u1, u0, rel_tol=1e-12, abs_tol=1e-12)
            else:
                assert u1 <= u0 * (1 + 1e-12) + 1e-12
            hits += 1
        assert n == len(rows)


@settings(max_examples=40, deadline=None)
@given(pts=particles, d_tank=st.tuples(st.floats(-0.03, 0.03), st.floats(-0.03, 0.03), st.floats(-0.03, 0.03)),
       d_box=st.tuples(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(-0.05, 0.05)),
       cr=st.floats(0.0, 1.0), cf=st.floats(0.0, 1.0))
def test_translation_alone_is_the_translating_engine(pts, d_tank, d_box, cr, cf):
    """Frame rows with no rotation give collide_moving's results (the translating engine) to round-off."""
    planes0 = tank_planes(1.0, 1.0, 1.0)
    boxes0 = make_boxes([[0.4, 0.42, 0.45, 0.6, 0.58, 0.55]])
    data = np.array(pts)
    keep = _clear(data[:, :3], planes0, boxes0)
    assume(len(keep) > 0)
    pf, bf = still_frames(6), still_frames(1)
    pf[:, 9:12], bf[:, 9:12] = d_tank, d_box
    planes1 = planes0.copy()
    planes1[:, :3] += d_tank
    boxes1 = boxes0.copy()
    boxes1[:, :3] += d_box
    boxes1[:, 3:] += d_box
    p1, v1 = data[keep, :3].copy(), data[keep, 3:].copy()
    p2, v2 = p1.copy(), v1.copy()
    n1, n2 = np.zeros(len(p1), dtype=np.int32), np.zeros(len(p1), dtype=np.int32)
    collide_rotating_walls(p1, v1, DT, R, planes0, pf, boxes0, bf, cr, cf, 64, n1)
    collide_moving_walls(p2, v2, DT, R, planes0, planes1, boxes0, boxes1, cr, cf, 64, n2)
    np.testing.assert_array_equal(n1, n2)
    np.testing.assert_allclose(p1, p2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(v1, v2, rtol=0, atol=1e-9)


def test_a_box_turning_with_the_tank_is_the_tank_frame_computation():
    """A rotating tank with a box that has the tank's motion, through the rotating engine, against the
    tank-frame computation (collide_moving_walls with the tank's poses: the step in the tank's own frame
    against the engine at rest, the box in it at rest): the same collisions and final positions to
    round-off; the velocities to first order in the step's turn (the tank-frame path reflects the chord's
    velocity relative to the frame, turned by the end pose; the rotating engine the velocity relative to
    the wall at the contact point, turned by the pose at the contact time), within 2 |omega| dt |V|."""
    omega = 5.0
    tank = RigidMotion(translation=LinearProfile(np.array([0.1, 0.0, -0.05])), angle=LinearProfile(
        np.array([omega])), centre=np.array([0.5, 0.5, 0.5]), axis=np.array([0.0, 0.6, 0.8]))
    planes = tank_planes(1.0, 1.0, 1.0)
    boxes = make_boxes([[0.4, 0.42, 0.45, 0.6, 0.58, 0.55]])
    rng = np.random.default_rng(7)
    ref = rng.uniform(0.02, 0.98, (3000, 3))
    ref = ref[_clear(ref, planes, boxes)]
    t0, dt = 0.3, 0.01
    p0, p1 = tank.pose(t0), tank.pose(t0 + dt)
    pos = p0.place(ref)
    vel = p0.point_velocity(pos) + rng.uniform(-2.0, 2.0, pos.shape)
    a_pos, a_vel, a_n = pos.copy(), vel.copy(), np.zeros(len(pos), dtype=np.int32)
    row = tank.step_frame(t0, t0 + dt)
    assert collide_rotating_walls(a_pos, a_vel, dt, R, planes, np.tile(row, (6, 1)), boxes, row[None, :], 1.0,
                                  0.0, 64, a_n) == -1
    b_pos, b_vel, b_n = pos.copy(), vel.copy(), np.zeros(len(pos), dtype=np.int32)
    assert collide_moving_walls(b_pos, b_vel, dt, R, planes, None, boxes, None, 1.0, 0.0, 64, b_n,
                                rotation=(p0, p1)) == -1
    assert np.sum(a_n > 0) > 20
    np.testing.assert_array_equal(a_n, b_n)
    np.testing.assert_allclose(a_pos, b_pos, rtol=0, atol=1e-12)
    bound = 2.0 * omega * dt * np.linalg.norm(vel, axis=1).max()
    assert np.abs(a_vel - b_vel).max() < bound
    np.testing.assert_array_equal(a_vel[a_n == 0], b_vel[b_n == 0])


def test_a_flap_hits_a_particle_at_rest():
    """A flap (the plane x = 0 hinged on the line x = z = 0 along y, fluid at x > 0) turning at omega = 2 rad/s
    into the fluid: a particle at rest at x = 0.02, z = 0.3 is hit within the step (0.06 rad) and, CR = 1,
    leaves with V = 2 (W.n) n, W = omega y x X the flap's velocity at the contact point X and n its normal at
    the contact time: the flap's speed across itself there, doubled. X is on the contact plane at that time,
    and within the chord model's error (|c0| theta^2 / 4) of the particle's place; at the end of the step
    the particle is in front of the flap where it is then."""
    omega, dt = 2.0, 0.03
    axis = np.array([0.0, 1.0, 0.0])  # the top moves to +x
    flap = RigidMotion(translation=ZeroProfile(3), angle=LinearProfile(np.array([omega])), centre=np.zeros(3),
                       axis=axis)
    planes = np.array([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
    row = flap.step_frame(0.0, dt)
    c0 = np.array([0.02, 0.5, 0.3])
    cfin, vfin, n, rows = trace_rotating_step(c0, np.zeros(3), dt, R, planes, row[None, :], NO_BOXES,
                                              np.zeros((0, 14)), 1.0, 0.0)
    assert n == 1
    x, tau = rows[0, :3], rows[0, 3]
    th = omega * tau * dt
    normal = np.array([math.cos(th), 0.0, -math.sin(th)])
    assert abs(x @ normal - R) < 1e-12
    assert np.linalg.norm(x - c0) < np.linalg.norm(c0) * (omega * dt) ** 2 / 4
    w = np.cross(omega * axis, x)
    np.testing.assert_allclose(vfin, 2.0 * (w @ normal) * normal, atol=1e-12)
    assert vfin[0] > 0.5  # flung into the fluid at about 2 omega z = 1.2 m/s
    end_normal = np.array([math.cos(omega * dt), 0.0, -math.sin(omega * dt)])
    assert cfin @ end_normal >= R - 1e-12


def test_rotating_walls_at_rest_move_particles_freely():
    """Identity frame rows (walls at rest) and no wall reached: the free motion, bit for bit."""
    pos = np.array([[0.5, 0.5, 0.5], [0.2, 0.3, 0.4]])
    vel = np.array([[0.1, -0.2, 0.3], [0.0, 0.0, -1.0]])
    p, v, n = pos.copy(), vel.copy(), np.zeros(2, dtype=np.int32)
    collide_rotating_walls(p, v, DT, R, tank_planes(1.0, 1.0, 1.0), still_frames(6), NO_BOXES, still_frames(0),
                           1.0, 0.0, 64, n)
    np.testing.assert_array_equal(p, pos + vel * DT)
    np.testing.assert_array_equal(v, vel)
    assert np.all(n == 0)


@pytest.mark.parametrize("dt", [0.005, 0.02])
def test_a_fast_turning_box_never_has_a_centre_inside(dt):
    """A box spinning at 20 rad/s about its own centre among 2000 particles at rest: 25 steps, no centre
    inside it at the end of any step (its corners sweep 0.06 m per step at dt = 0.02)."""
    box = np.array([0.35, 0.4, 0.45, 0.65, 0.6, 0.55])
    motion = RigidMotion(translation=ZeroProfile(3), angle=LinearProfile(np.array([20.0])),
                         centre=0.5 * (box[:3] + box[3:]), axis=np.array([0.0, 0.0, 1.0]))
    planes = tank_planes(1.0, 1.0, 1.0)
    rng = np.random.default_rng(3)
    pos = rng.uniform(0.02, 0.98, (2000, 3))
    pos = pos[_clear(pos, planes, make_boxes([box]))]
    vel = np.zeros_like(pos)
    t = 0.0
    for _ in range(25):
        ncoll = np.zeros(len(pos), dtype=np.int32)
        assert collide_rotating_walls(pos, vel, dt, R, planes, still_frames(6), make_boxes([box]),
                                      motion.step_frame(t, t + dt)[None, :], 1.0, 0.0, 64, ncoll) == -1
        t += dt
        assert _inside_box_count(pos, box, motion, t) == 0
        assert len(clearance_violations(pos, R, planes, None, tol=END_TOL)) == 0
    assert np.linalg.norm(vel, axis=1).max() > 1.0  # the box has hit (and flung) particles


def _paddle_case(*more):
    """A closed 1 m tank with a 0.3 m column of water 0.5 m deep (spacing 0.1), beside it a box paddle 0.3 x 0.3 x 0.1 m turning at 10 rad/s
    about the vertical axis through its centre (its corners sweep into the water), and a flap plane hinged at the floor of the
    dry end rocking by 20 deg (the paper's walls)."""
    from rbcsph.config.case_files import load_case

    return load_case("hydrostatic", [
        "solver.recipe=paper", "fluid[0].spacing=0.1", "fluid[0].hi=[0.3, 1, 0.5]", "solver.dt=1e-3",
        "solver.formulation=standard", "tank.open_top=false", "output.hdf5=false", "output.figures=false",
        "obstacles=[{lo = [0.35, 0.35, 0.2], hi = [0.65, 0.65, 0.3], motion = {kind = 'linear', "
        "angular_velocity = 573.0, axis = [0, 0, 1], centre = [0.5, 0.5, 0.25]}}]",
        "planes=[{point = [0.9, 0, 0], normal = [-1, 0, 0], motion = {kind = 'sine', angle_amplitude = 20.0, "
        "period = 0.2, axis = [0, 1, 0], centre = [0.9, 0, 0]}}]", *more])


def test_a_turning_paddle_and_a_flap_in_a_run():
    """A run with a turning box and a rocking flap (rbcsph.solver.simulation through walls.collide_rotating_walls):
    at every step no centre within the radius of a wall where the walls then are (the box in its own frame),
    the obstacle's inside counts 0, and the water is stirred."""
    from rbcsph.diagnostics.obstacle_force import ObstacleForce
    from rbcsph.solver.simulation import Simulation

    sim = Simulation.from_case(_paddle_case("solver.t_end=0.06"))
    force = ObstacleForce(1).attach(sim)
    seen = []
    sim.run(callbacks=[lambda s: seen.append(len(s.wall_motion.clearance_violations(
        s.state.pos, s.const.radius, s.time, tol=1e-9)))])
    assert len(seen) == 60 and max(seen) == 0
    assert force.max_inside_run[0] == 0 and force.max_too_close_run[0] == 0
    row = force.row()
    assert np.isfinite(row["obstacle0_fx"]) and np.hypot(row["obstacle0_fx"], row["obstacle0_fy"]) > 0.0
    assert np.linalg.norm(sim.state.vel, axis=1).max() > 0.5  # the paddle (2.1 m/s at its corners) stirs it
    assert not np.allclose(sim.planes[-1, 3:], [-1.0, 0.0, 0.0])  # the flap did turn


def test_a_turned_box_is_drawn_turned(tmp_path):
    """walls.pvd of the paddle: the box's hexahedron has the corners of the box turned by omega t."""
    import meshio

    from rbcsph.io import read_pvd
    from rbcsph.solver.runner import run_case

    run_case(_paddle_case("solver.t_end=0.01", "output.snapshot_every=0.01"), tmp_path, progress=False,
             figures=False)
    t, name = read_pvd(tmp_path / "walls.pvd")[-1]
    mesh = meshio.read(tmp_path / name)
    box = mesh.points[8:16]  # after the tank's 8 corners
    th = math.radians(573.0) * t
    r = np.array([-0.15, -0.15, -0.05])
    turned = np.array([r[0] * math.cos(th) - r[1] * math.sin(th), r[0] * math.sin(th) + r[1] * math.cos(th), r[2]])
    np.testing.assert_allclose(box[0], [0.5, 0.5, 0.25] + turned, atol=1e-9)
    assert t == pytest.approx(0.01)


_SERIAL_SCRIPT = """
import sys
import numpy as np
sys.path.insert(0, sys.argv[2])
from test_rotating_walls import _spin_inputs
from rbcsph.walls.collisions_turning import collide_rotating_walls
args = _spin_inputs()
collide_rotating_walls(*args)
np.savez(sys.argv[1], pos=args[0], vel=args[1], ncoll=args[-1])
"""


def _spin_inputs():
    """A rocking tank with a spinning box in it and a turning plane, 3,000 particles (the arguments of
    collide_rotating_walls, fresh arrays)."""
    rng = np.random.default_rng(11)
    tank = RigidMotion(translation=ZeroProfile(3), angle=LinearProfile(np.array([2.0])),
                       centre=np.array([0.5, 0.5, 0.5]), axis=np.array([1.0, 0.0, 0.0]))
    box = RigidMotion(translation=LinearProfile(np.array([0.3, 0.0, 0.0])), angle=LinearProfile(np.array([-9.0])),
                      centre=np.array([0.5, 0.5, 0.5]), axis=np.array([0.0, 0.0, 1.0]))
    flap = RigidMotion(translation=ZeroProfile(3), angle=LinearProfile(np.array([4.0])),
                       centre=np.array([0.8, 0.0, 0.0]), axis=np.array([0.0, 1.0, 0.0]))
    planes = np.ascontiguousarray(np.vstack([tank_planes(1.0, 1.0, 1.0), [[0.8, 0.0, 0.0, -1.0, 0.0, 0.0]]]))
    boxes = make_boxes([[0.4, 0.42, 0.45, 0.6, 0.58, 0.55]])
    pos = rng.uniform(0.02, 0.78, (3000, 3))
    pos = np.ascontiguousarray(pos[_clear(pos, planes, boxes)])
    vel = rng.uniform(-3.0, 3.0, pos.shape)
    pf = _frame_rows([tank] * 6 + [flap], 0.1, 0.1 + DT)
    bf = _frame_rows([box], 0.1, 0.1 + DT)
    return pos, vel, DT, R, planes, pf, boxes, bf, 0.9, 0.1, 64, np.zeros(len(pos), dtype=np.int32)


def test_the_parallel_build_is_the_serial_one(tmp_path):
    """collide_rotating (a prange gather loop) compiled with threads and without (RBCSPH_SERIAL=1, in a
    subprocess): the same positions, velocities and collision counts, bit for bit."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    args = _spin_inputs()
    assert collide_rotating_walls(*args) == -1
    assert np.sum(args[-1] > 0) > 50
    out = tmp_path / "serial.npz"
    env = {**os.environ, "RBCSPH_SERIAL": "1"}
    subprocess.run([sys.executable, "-c", _SERIAL_SCRIPT, str(out), str(Path(__file__).parent)], check=True,
                   env=env, timeout=600)
    serial = np.load(out)
    np.testing.assert_array_equal(serial["pos"], args[0])
    np.testing.assert_array_equal(serial["vel"], args[1])
    np.testing.assert_array_equal(serial["ncoll"], args[-1])
