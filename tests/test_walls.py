"""Unit tests of the collision engine (rbcsph.walls.collisions): the rules on cases worked by hand.

Each case states its hand calculation; r is the radius, "contact plane" the wall plane shifted by r.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rbcsph.errors import CollisionError, InputError
from rbcsph.walls.collisions import (
    MAX_PASSES,
    clearance_violations,
    collide_particles,
    make_boxes,
    make_planes,
    reflect_point,
    reflect_velocity,
    signed_distance,
    step_particle,
    tank_planes,
    trace_step,
)

NO_BOXES = np.zeros((0, 6))


def channel(width=1.0):
    """Two walls x = 0 (normal +x) and x = width (normal -x)."""
    return make_planes([[0, 0, 0], [width, 0, 0]], [[1, 0, 0], [-1, 0, 0]])


# ------------------------------------------------------------------------------------------ maths
def test_signed_distance_is_distance_to_contact_plane():
    # plane z = 1 with normal +z, r = 0.25: the contact plane is z = 1.25
    assert signed_distance(3.0, -2.0, 2.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.25) == pytest.approx(0.75)
    assert signed_distance(0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.25) == pytest.approx(-0.25)


def test_reflect_point_scales_overshoot_and_keeps_tangential_coordinates():
    # 0.3 behind a contact plane with normal +x, CR = 0.5 -> 0.15 in front; y, z unchanged
    x, y, z = reflect_point(0.7, 0.2, -0.4, -0.3, 1.0, 0.0, 0.0, 0.5)
    assert (x, y, z) == pytest.approx((0.7 + 0.45, 0.2, -0.4))


def test_reflect_velocity_restitution_and_friction():
    # normal +z: Vn = -2 -> +CR*2; tangential (3, -1) -> (1 - CF) (3, -1)
    v = reflect_velocity(3.0, -1.0, -2.0, 0.0, 0.0, 1.0, 0.8, 0.25)
    assert v == pytest.approx((2.25, -0.75, 1.6))


# ------------------------------------------------------------------------------- single walls
def test_no_wall_in_reach_is_free_motion():
    c1, cf, vf, n = step_particle([0.25, 0.25, 0.25], [0.1, -0.2, 0.3], 0.5, 0.01, tank_planes(1, 1, 1))
    assert n == 0
    np.testing.assert_array_equal(cf, c1)
    np.testing.assert_array_equal(vf, [0.1, -0.2, 0.3])


def test_tilted_plane_worked_by_hand():
    """Plane through the origin with normal (-1, 0, 1)/sqrt2 (fluid above z = x), r = 0.1.

    C0 = (0, 0, 1), V = (0, 0, -2), dt = 1, CR = 0.5, CF = 0.2: C1 = (0, 0, -1) is
    d = -1/sqrt2 - 0.1 behind the contact plane; reflected it is 0.5 |d| in front, moved along n by
    1.5 |d|: Cf = C1 + 1.5 (1/sqrt2 + 0.1) n = (-0.75 - 0.15/sqrt2, 0, -0.25 + 0.15/sqrt2).
    V.n = -sqrt2: normal part (1, 0, -1), tangential (-1, 0, -1);
    Vf = -0.5 (1, 0, -1) + 0.8 (-1, 0, -1) = (-1.3, 0, -0.3).
    """
    planes = make_planes([[0, 0, 0]], [[-1, 0, 1]])
    c1, cf, vf, n = step_particle([0, 0, 1], [0, 0, -2], 1.0, 0.1, planes, cr=0.5, cf=0.2)
    s = 0.15 / math.sqrt(2.0)
    np.testing.assert_allclose(c1, [0, 0, -1])
    np.testing.assert_allclose(cf, [-0.75 - s, 0.0, -0.25 + s], atol=1e-14)
    np.testing.assert_allclose(vf, [-1.3, 0.0, -0.3], atol=1e-14)
    assert n == 1


def test_start_on_contact_plane_moving_away_is_no_collision():
    # Table VIII step 1 starts on the contact plane x = 0.01 and moves away
    c1, cf, vf, n = step_particle([0.01, 0.25, 0.25], [1.0, 0.0, 0.0], 0.1, 0.01, tank_planes(0.5, 0.5, 0.5))
    assert n == 0 and cf == pytest.approx([0.11, 0.25, 0.25])


def test_start_on_contact_plane_moving_in_collides_at_once():
    # Table IX step 1: on the lid's contact plane z = 0.49 moving up by 0.25 -> 0.49 - CR 0.25
    c1, cf, vf, n = step_particle([0.25, 0.25, 0.49], [0.0, 0.0, 1.0], 0.25, 0.01,
                                  tank_planes(0.5, 0.5, 0.5), cr=0.85, cf=0.15)
    assert n == 1
    np.testing.assert_allclose(cf, [0.25, 0.25, 0.49 - 0.85 * 0.25], atol=1e-15)
    np.testing.assert_allclose(vf, [0.0, 0.0, -0.85], atol=1e-15)


def test_ending_exactly_on_contact_plane_is_no_collision():
    c1, cf, vf, n = step_particle([0.25, 0.25, 0.25], [0.96, 0.0, 0.0], 0.25, 0.01, tank_planes(0.5, 0.5, 0.5))
    assert n == 0 and vf[0] == 0.96


def test_cr_zero_stops_on_contact_plane():
    c1, cf, vf, n = step_particle([0.5, 0.5, 0.5], [0.0, 3.0, -4.0], 0.25, 0.1, tank_planes(1, 1, 1),
                                  cr=0.0, cf=0.5)
    # floor contact plane z = 0.1 is crossed (z: 0.5 -> -0.5); y: 0.5 -> 1.25 crosses y = 0.9 later
    assert cf[2] == pytest.approx(0.1, abs=1e-15) and vf[2] == 0.0
    assert 0.1 <= cf[1] <= 0.9


# ---------------------------------------------------------------------- several bounces, one step
def test_several_bounces_in_one_step_elastic():
    """Channel [0, 1], r = 0.1 (contact planes 0.1 and 0.9), C0 = 0.5, V = 3, dt = 1, CR = 1.

    Unfolding the path of length 3: 0.4 to x = 0.9, then 0.8, 0.8, 0.8 between the contact planes,
    the last 0.2 from x = 0.1 towards +x: Cf = 0.3, V = +3, 4 collisions."""
    c1, cf, vf, n = step_particle([0.5, 0, 0], [3.0, 0, 0], 1.0, 0.1, channel())
    assert n == 4
    assert cf[0] == pytest.approx(0.3, abs=1e-14) and vf[0] == 3.0


def test_several_bounces_in_one_step_inelastic():
    """Same channel, CR = 0.5: end 3.5 is 2.6 beyond 0.9 -> 0.9 - 1.3 = -0.4, V = -1.5; that is 0.5
    beyond 0.1 -> 0.1 + 0.25 = 0.35, V = +0.75: 2 collisions."""
    c1, cf, vf, n = step_particle([0.5, 0, 0], [3.0, 0, 0], 1.0, 0.1, channel(), cr=0.5)
    assert n == 2
    assert cf[0] == pytest.approx(0.35, abs=1e-14) and vf[0] == pytest.approx(0.75)


def test_path_is_recorded():
    path, vf, n = trace_step([0.5, 0, 0], [3.0, 0, 0], 1.0, 0.1, channel(), cr=0.5)
    np.testing.assert_allclose(path[:, 0], [0.5, 0.9, 0.1, 0.35], atol=1e-14)
    assert n == 2 and path.shape == (4, 3)


# ------------------------------------------------------------------------------ edges, corners
def test_edge_hit_counts_once_and_applies_friction_per_wall():
    """Tank 0.5, r = 0.01: from (0.4, 0.4, 0.25) with V = (1, 1, 0.5), dt = 0.1, x and y reach the
    contact planes 0.49 together (s = 0.9): an edge, 1 collision. Each wall in turn: wall x gives
    Vx -> -0.8, Vy, Vz x 0.75; wall y gives Vy -> -0.8 * 0.75, Vx, Vz x 0.75:
    Vf = (-0.6, -0.6, 0.5 * 0.75**2); Cf x, y = 0.49 - 0.8 * 0.01, z = 0.3."""
    c1, cf, vf, n = step_particle([0.4, 0.4, 0.25], [1.0, 1.0, 0.5], 0.1, 0.01,
                                  tank_planes(0.5, 0.5, 0.5), cr=0.8, cf=0.25)
    assert n == 1
    np.testing.assert_allclose(vf, [-0.6, -0.6, 0.28125], atol=1e-14)
    np.testing.assert_allclose(cf, [0.482, 0.482, 0.3], atol=1e-14)


def test_near_edge_is_two_collisions():
    # x reaches 0.49 at s = 0.9, y at s = 0.95: two separate collisions, each with its own friction
    c1, cf, vf, n = step_particle([0.4, 0.395, 0.25], [1.0, 1.0, 0.0], 0.1, 0.01,
                                  tank_planes(0.5, 0.5, 0.5), cr=1.0, cf=0.1)
    assert n == 2
    np.testing.assert_allclose(vf, [-0.9, -0.9, 0.0], atol=1e-14)


def test_corner_hit_counts_once():
    """Corner (0.49, 0.49, 0.49) reached by all three walls together: one collision; each component
    is reversed once (x -CR) and scaled by (1 - CF) twice (the two other walls)."""
    c1, cf, vf, n = step_particle([0.4, 0.4, 0.4], [1.0, 1.0, 1.0], 0.1, 0.01,
                                  tank_planes(0.5, 0.5, 0.5), cr=0.9, cf=0.2)
    assert n == 1
    np.testing.assert_allclose(vf, [-0.9 * 0.64] * 3, atol=1e-14)
    np.testing.assert_allclose(cf, [0.49 - 0.9 * 0.01] * 3, atol=1e-14)


def test_open_top_tank_lets_the_particle_out_of_the_top():
    planes = tank_planes(1, 1, 1, open_top=True)
    assert planes.shape == (5, 6)
    c1, cf, vf, n = step_particle([0.5, 0.5, 0.9], [0.0, 0.0, 1.0], 0.5, 0.05, planes)
    assert n == 0 and cf[2] == pytest.approx(1.4)


def test_tank_origin():
    planes = tank_planes(2, 3, 4, origin=(1, -1, 0.5))
    assert clearance_violations([[1.5, 0.0, 1.0], [0.9, 0.0, 1.0], [2.9, 1.9, 4.4]], 0.1, planes).tolist() == [1]


# ------------------------------------------------------------------------------- box obstacles
OBSTACLE = [[0.2, 0.2, 0.2, 0.3, 0.3, 0.3]]  # expanded by r = 0.01: [0.19, 0.31]^3


def test_box_face_hit():
    # from x = 0.1 towards +x: the expanded face x = 0.19 is crossed, end 0.3 is 0.11 inside -> 0.08
    c1, cf, vf, n = step_particle([0.1, 0.25, 0.25], [1.0, 0.0, 0.0], 0.2, 0.01, tank_planes(0.5, 0.5, 0.5),
                                  OBSTACLE)
    assert n == 1
    np.testing.assert_allclose(cf, [0.08, 0.25, 0.25], atol=1e-14)
    np.testing.assert_allclose(vf, [-1.0, 0.0, 0.0])


def test_box_hit_from_above_with_restitution_and_friction():
    # top face z = 0.31 (normal +z): end z = 0.25 is 0.06 inside -> 0.31 + 0.5 * 0.06
    c1, cf, vf, n = step_particle([0.25, 0.22, 0.4], [0.5, 0.0, -1.5], 0.1, 0.01, tank_planes(0.5, 0.5, 0.5),
                                  OBSTACLE, cr=0.5, cf=0.2)
    assert n == 1
    np.testing.assert_allclose(cf, [0.3, 0.22, 0.34], atol=1e-14)
    np.testing.assert_allclose(vf, [0.4, 0.0, 0.75], atol=1e-14)


def test_box_edge_hit_is_one_collision():
    # from (0.1, 0.1) along (1, 1): faces x = 0.19 and y = 0.19 entered together (an edge of the box)
    c1, cf, vf, n = step_particle([0.1, 0.1, 0.25], [1.0, 1.0, 0.0], 0.2, 0.01, tank_planes(0.5, 0.5, 0.5),
                                  OBSTACLE)
    assert n == 1
    np.testing.assert_allclose(cf, [0.08, 0.08, 0.25], atol=1e-14)
    np.testing.assert_allclose(vf, [-1.0, -1.0, 0.0])


def test_box_corner_is_sharp():
    # a path through the corner region of the expanded box (outside the rounded corner of the
    # true r-neighbourhood, inside the sharp expanded box) still collides: conservative corners
    c1, cf, vf, n = step_particle([0.1, 0.1, 0.1], [1.0, 1.0, 1.0], 0.0925, 0.01, tank_planes(0.5, 0.5, 0.5),
                                  OBSTACLE)
    assert n == 1
    assert np.all(cf < 0.19 + 1e-12)


def test_grazing_a_box_face_is_no_collision():
    c1, cf, vf, n = step_particle([0.1, 0.19, 0.25], [1.0, 0.0, 0.0], 0.3, 0.01, tank_planes(0.5, 0.5, 0.5),
                                  OBSTACLE)
    assert n == 0 and cf[0] == pytest.approx(0.4)


def test_passing_by_a_box_is_no_collision():
    c1, cf, vf, n = step_particle([0.1, 0.1, 0.1], [1.0, 0.0, 0.0], 0.3, 0.01, tank_planes(0.5, 0.5, 0.5),
                                  OBSTACLE)
    assert n == 0


def test_box_then_wall_in_one_step():
    # bounce off the box face x = 0.19 back to the tank wall x = 0.01 and off it again
    c1, cf, vf, n = step_particle([0.15, 0.25, 0.25], [1.0, 0.0, 0.0], 0.3, 0.01, tank_planes(0.5, 0.5, 0.5),
                                  OBSTACLE)
    # path length 0.3: 0.04 to 0.19, 0.18 back to 0.01, the last 0.08 forward -> 0.09
    assert n == 2
    assert cf[0] == pytest.approx(0.09, abs=1e-14) and vf[0] == 1.0


# --------------------------------------------------------------------------------- the SPH loop
def test_collide_particles_in_place_matches_step_particle():
    rng = np.random.default_rng(3)
    planes = tank_planes(1, 1, 1)
    boxes = make_boxes(OBSTACLE)
    pos = rng.uniform(0.02, 0.98, size=(400, 3))
    pos = pos[np.setdiff1d(np.arange(400), clearance_violations(pos, 0.02, planes, boxes))]
    vel = rng.normal(0.0, 2.0, size=pos.shape)
    p, v = pos.copy(), vel.copy()
    ncoll = np.full(len(p), 99, dtype=np.int32)
    assert collide_particles(p, v, 0.05, 0.02, planes, boxes, 0.9, 0.1, MAX_PASSES, ncoll) == -1
    assert np.count_nonzero(ncoll) > 10
    for a in range(0, len(pos), 7):
        c1, cf, vf, n = step_particle(pos[a], vel[a], 0.05, 0.02, planes, boxes, 0.9, 0.1)
        np.testing.assert_array_equal(p[a], cf)
        np.testing.assert_array_equal(v[a], vf)
        assert ncoll[a] == n


def test_collide_particles_independent_of_thread_count():
    import numba

    rng = np.random.default_rng(5)
    planes = tank_planes(1, 1, 1)
    pos = rng.uniform(0.01, 0.99, size=(5000, 3))
    vel = rng.normal(0.0, 1.0, size=pos.shape)
    results = []
    old = numba.get_num_threads()
    try:
        for nt in sorted({1, numba.config.NUMBA_NUM_THREADS}):
            numba.set_num_threads(nt)
            p, v, nc = pos.copy(), vel.copy(), np.zeros(len(pos), dtype=np.int32)
            collide_particles(p, v, 0.05, 0.01, planes, NO_BOXES, 0.8, 0.2, MAX_PASSES, nc)
            results.append((p, v, nc))
    finally:
        numba.set_num_threads(old)
    for p, v, nc in results[1:]:
        np.testing.assert_array_equal(p, results[0][0])
        np.testing.assert_array_equal(v, results[0][1])
        np.testing.assert_array_equal(nc, results[0][2])


def test_pass_bound_reports_the_particle():
    # particle 1 travels 1000 channel widths in one step: it needs about 1250 passes
    pos = np.array([[0.5, 0, 0], [0.5, 0, 0], [0.5, 0, 0]])
    vel = np.array([[0.1, 0, 0], [1000.0, 0, 0], [0.0, 0, 0]])
    ncoll = np.zeros(3, dtype=np.int32)
    bad = collide_particles(pos, vel, 1.0, 0.1, channel(), NO_BOXES, 1.0, 0.0, MAX_PASSES, ncoll)
    assert bad == 1
    assert ncoll.tolist() == [0, -1, 0]


def test_pass_bound_raises_collision_error():
    with pytest.raises(CollisionError, match="particle 0"):
        step_particle([0.5, 0, 0], [1000.0, 0, 0], 1.0, 0.1, channel())


# -------------------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(radius=0.0), "radius"),
        (dict(radius=-0.01), "radius"),
        (dict(dt=0.0), "dt"),
        (dict(dt=-1.0), "dt"),
        (dict(cr=1.5), "CR"),
        (dict(cr=-0.1), "CR"),
        (dict(cf=1.01), "CF"),
        (dict(cf=-0.5), "CF"),
        (dict(c0=[0.005, 0.25, 0.25]), "closer|wall 0"),
        (dict(c0=[0.25, 0.25, 0.6]), "outside"),
        (dict(c0=[0.25, 0.25, 0.25], boxes=[[0.2, 0.2, 0.2, 0.3, 0.3, 0.3]]), "obstacle"),
        (dict(c0=[0.25, 0.25, float("nan")]), "position"),
        (dict(v0=[1.0, 2.0]), "velocity"),
    ],
)
def test_step_particle_rejects_bad_input(kwargs, match):
    args = dict(c0=[0.25, 0.25, 0.25], v0=[1.0, 0.0, 0.0], dt=0.25, radius=0.01,
                planes=tank_planes(0.5, 0.5, 0.5), boxes=None, cr=1.0, cf=0.0)
    args.update(kwargs)
    with pytest.raises(InputError, match=match) as info:
        step_particle(**args)
    assert "\n" not in str(info.value)


def test_make_planes_normalises_and_rejects_zero_normal():
    p = make_planes([[1, 2, 3]], [[0, 0, -5]])
    np.testing.assert_array_equal(p, [[1, 2, 3, 0, 0, -1]])
    with pytest.raises(InputError, match="zero"):
        make_planes([[0, 0, 0], [1, 1, 1]], [[1, 0, 0], [0, 0, 0]])
    with pytest.raises(InputError):
        make_planes([[0, 0, 0]], [[1, 0]])


def test_tank_and_boxes_reject_bad_sizes():
    with pytest.raises(InputError, match="lx"):
        tank_planes(0, 1, 1)
    with pytest.raises(InputError, match="xmin < xmax"):
        make_boxes([[0.3, 0.2, 0.2, 0.2, 0.3, 0.3]])
    with pytest.raises(InputError):
        make_boxes([[0, 0, 0, 1, 1]])


def test_clearance_violations():
    planes = tank_planes(1, 1, 1)
    pos = [[0.5, 0.5, 0.5], [0.05, 0.5, 0.5], [0.1, 0.5, 0.5], [0.5, 0.5, 1.2], [0.25, 0.25, 0.29],
           [0.25, 0.25, 0.31]]
    bad = clearance_violations(pos, 0.1, planes, [[0.2, 0.2, 0.1, 0.3, 0.3, 0.2]])
    assert bad.tolist() == [1, 3, 4]  # 0.1 from a wall is allowed; the box top + r is z = 0.3
