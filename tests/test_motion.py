"""Prescribed rigid motion (rbcsph.walls.motion): velocity and acceleration against finite differences of the
position for every kind of motion, the smooth ramp, the case-file keys and their one-line errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rbcsph.config.case_files import load_case
from rbcsph.config.models import Motion
from rbcsph.errors import InputError
from rbcsph.walls.motion import (AccelerationProfile, LinearProfile, RigidMotion, SineProfile, TableProfile, WallMotion, ZeroProfile,
                           motion_from_config, rotation_matrix, smooth_ramp)

AXIS = np.array([1.0, 2.0, 2.0]) / 3.0
CENTRE = np.array([0.3, -0.2, 0.5])


def _table_csv(tmp_path, rows, header="t,dx,dy,dz,angle"):
    path = tmp_path / "motion.csv"
    path.write_text(header + "\n" + "\n".join(",".join(f"{v:.17g}" for v in r) for r in rows) + "\n")
    return str(path)


def _motions(tmp_path):
    """One rigid motion of each kind, translating and rotating."""
    t = np.linspace(0.0, 2.0, 21)
    rows = np.column_stack([t, 0.05 * np.sin(3 * t), 0.02 * t ** 2, -0.01 * t ** 3, 20.0 * np.sin(2 * t)])
    table = _table_csv(tmp_path, rows)
    return {
        "sine": Motion(kind="sine", amplitude=(0.05, 0.0, 0.02), angle_amplitude=10.0, period=0.7, phase=30.0,
                       centre=tuple(CENTRE), axis=tuple(AXIS)),
        "sine-ramped": Motion(kind="sine", amplitude=(0.05, -0.03, 0.0), angle_amplitude=-8.0, period=0.5,
                              ramp=0.8, centre=tuple(CENTRE), axis=tuple(AXIS)),
        "linear": Motion(kind="linear", velocity=(0.2, 0.0, -0.1), angular_velocity=15.0, centre=tuple(CENTRE),
                         axis=tuple(AXIS)),
        "linear-ramped": Motion(kind="linear", velocity=(0.2, 0.1, 0.0), angular_velocity=-25.0, ramp=0.6,
                                centre=tuple(CENTRE), axis=tuple(AXIS)),
        "table": Motion(kind="table", table=table, centre=tuple(CENTRE), axis=tuple(AXIS)),
        "acceleration": Motion(kind="acceleration", acceleration=(0.5, -0.2, 0.1)),
        "acceleration-ramped": Motion(kind="acceleration", acceleration=(0.5, -0.2, 0.1), ramp=0.5),
    }


@pytest.mark.parametrize("kind", ["sine", "sine-ramped", "linear", "linear-ramped", "table", "acceleration",
                                  "acceleration-ramped"])
def test_point_velocity_and_acceleration_are_derivatives_of_the_position(kind, tmp_path):
    """v(t) = dx/dt and a(t) = d2x/dt2 of x(t) = c + d(t) + R(theta(t)) (x0 - c), by central differences
    (error O(h^2): below 1e-6 of the scale for h = 1e-4 s), at points of a wall away from the axis."""
    motion = motion_from_config(_motions(tmp_path)[kind], "tank.motion")
    x0 = np.array([[1.0, 0.5, -0.3], [-0.4, 0.2, 0.9], [0.3, -0.2, 0.5]])
    h = 1e-4
    for t in (0.05, 0.37, 0.61, 1.23):
        xm, x, xp = (motion.pose(t + dt).place(x0) for dt in (-h, 0.0, h))
        pose = motion.pose(t)
        v_fd = (xp - xm) / (2 * h)
        a_fd = (xp - 2 * x + xm) / h ** 2
        np.testing.assert_allclose(pose.point_velocity(x), v_fd, atol=2e-6)
        np.testing.assert_allclose(pose.point_acceleration(x), a_fd, atol=2e-4)


@pytest.mark.parametrize("kind", ["sine", "sine-ramped", "linear", "linear-ramped", "table", "acceleration",
                                  "acceleration-ramped"])
def test_walls_start_where_the_case_file_puts_them(kind, tmp_path):
    pose = motion_from_config(_motions(tmp_path)[kind], "tank.motion").pose(0.0)
    x0 = np.array([[1.0, 0.5, -0.3], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(pose.place(x0), x0, atol=1e-15)


def test_ramp_is_smooth_and_starts_the_motion_from_rest():
    """S, S', S'' continuous at both ends of the ramp; S' and S'' the derivatives of S (finite differences);
    a ramped sine and a ramped linear motion start at rest with zero acceleration."""
    T = 0.4
    for t in (0.0, T):
        below, above = smooth_ramp(t - 1e-9, T), smooth_ramp(t + 1e-9, T)
        np.testing.assert_allclose(below, above, atol=1e-6)
    h = 1e-5
    for t in (0.05, 0.2, 0.33):
        s_m, s, s_p = (smooth_ramp(t + d, T)[0] for d in (-h, 0.0, h))
        np.testing.assert_allclose(smooth_ramp(t, T)[1], (s_p - s_m) / (2 * h), rtol=1e-7)
        np.testing.assert_allclose(smooth_ramp(t, T)[2], (s_p - 2 * s + s_m) / h ** 2, rtol=1e-4, atol=1e-4)
    for profile in (SineProfile(np.array([0.1, 0, 0]), 0.5, 0.7, T), LinearProfile(np.array([0.3, 0, 0]), T)):
        value, first, second = profile(0.0)
        assert np.all(value == 0.0) and np.all(first == 0.0) and np.all(second == 0.0)
    # after the ramp: the full motion
    v = LinearProfile(np.array([0.3, 0.0, 0.0]), T)(1.0)
    np.testing.assert_allclose(v[0], [0.3 * (1.0 - 0.5 * T), 0, 0], rtol=1e-14)
    np.testing.assert_allclose(v[1], [0.3, 0, 0])
    # a ramped constant acceleration: from rest; after the ramp a = A, v = A (t - T/2), d = A (T^2/7 +
    # T (t - T)/2 + (t - T)^2/2) (the integrals of S), and without a ramp d = A t^2/2
    profile = AccelerationProfile(np.array([2.0, 0.0, 0.0]), T)
    assert all(np.all(x == 0.0) for x in profile(0.0))
    d, v, a = profile(1.0)
    np.testing.assert_allclose([d[0], v[0], a[0]], [2.0 * (T * T / 7 + T * 0.6 / 2 + 0.36 / 2), 2.0 * (1.0 - T / 2),
                                                    2.0], rtol=1e-14)
    np.testing.assert_allclose(AccelerationProfile(np.array([2.0, 0.0, 0.0]))(0.3)[0], [0.09, 0, 0], rtol=1e-14)


def test_table_holds_the_end_values_at_rest(tmp_path):
    rows = [[0.0, 0.0, 0.0, 0.0], [0.5, 0.1, 0.0, 0.0], [1.0, 0.3, 0.0, 0.0]]
    profile = TableProfile(np.array(rows)[:, 0], np.array(rows)[:, 1:])
    value, first, second = profile(2.0)
    np.testing.assert_allclose(value, [0.3, 0.0, 0.0])
    assert np.all(first == 0.0) and np.all(second == 0.0)
    np.testing.assert_allclose(profile(0.5)[0], [0.1, 0.0, 0.0], atol=1e-15)  # through the rows


def test_rotation_matrix_is_a_rotation_about_the_axis():
    rot = rotation_matrix(AXIS, 0.7)
    np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(rot @ AXIS, AXIS, atol=1e-15)
    assert math.isclose(np.linalg.det(rot), 1.0, rel_tol=1e-14)
    np.testing.assert_allclose(rotation_matrix(np.array([0.0, 0.0, 1.0]), math.pi / 2) @ [1, 0, 0], [0, 1, 0],
                               atol=1e-15)


def test_no_motion_is_none():
    assert motion_from_config(None, "tank.motion") is None
    assert motion_from_config(Motion(kind="linear", velocity=(0, 0, 0)), "tank.motion") is None
    m = motion_from_config(Motion(kind="sine", amplitude=(0.1, 0, 0), period=1.0), "tank.motion")
    assert isinstance(m.angle, ZeroProfile) and not m.rotates


def test_wall_arrays_of_a_case_move_with_their_motion():
    """Tank planes carry the tank's motion (points translated, normals turned), a box its own."""
    case = load_case("dam-break-obstacle", ["solver.recipe=paper",
                                            "obstacles[0].motion={kind='linear', velocity=[0.1, 0, 0]}"])
    from rbcsph.solver.setup import wall_arrays

    planes0, boxes0 = wall_arrays(case)
    motion = WallMotion.from_case(case, planes0, boxes0)
    planes, boxes = motion.walls_at(0.5)
    np.testing.assert_array_equal(planes, planes0)
    np.testing.assert_allclose(boxes - boxes0, np.tile([0.05, 0.0, 0.0], (len(boxes0), 2)), atol=1e-15)
    assert WallMotion.from_case(load_case("dam-break-obstacle", ["solver.recipe=paper"]), planes0, boxes0) is None


def test_rotating_tank_walls_turn_about_the_axis():
    case = load_case("hydrostatic", ["solver.recipe=paper", "tank.motion={kind='linear', angular_velocity=90.0, "
                                     "axis=[0, 1, 0], centre=[0.5, 0.5, 0.5]}"])
    from rbcsph.solver.setup import wall_arrays

    planes0, boxes0 = wall_arrays(case)
    motion = WallMotion.from_case(case, planes0, boxes0)
    planes, _ = motion.walls_at(1.0)  # a quarter turn about y: the floor normal +z turns to +x
    np.testing.assert_allclose(planes[4, 3:], [1.0, 0.0, 0.0], atol=1e-14)
    np.testing.assert_allclose(planes[4, :3], [0.0, 0.0, 1.0], atol=1e-14)  # on x = 0
    corners = motion.tank_corners(1.0)
    np.testing.assert_allclose(corners.min(axis=0), [0, 0, 0], atol=1e-14)


# ------------------------------------------------------------------------------------------------------
# Case-file keys: one-line errors naming the key and the value
# ------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("setting, expected", [
    ("tank.motion={kind='sine', amplitude=[0.01, 0, 0]}", "tank.motion.kind = 'sine' needs period"),
    ("tank.motion={kind='linear', velocity=[0.1, 0, 0], phase=3}", "tank.motion.phase = 3.0 is not used by kind"),
    ("tank.motion={kind='linear', speed=3}", "unknown key 'tank.motion.speed'"),
    ("tank.motion={kind='spin'}", 'tank.motion.kind = "spin"'),
    ("tank.motion={kind='sine', amplitude=[0.01, 0, 0], period=-1.0}", "tank.motion.period = -1.0: must be > 0"),
    ("tank.motion={kind='sine', amplitude=[0.01, 0, 0], period=1.0, ramp=-1.0}", "tank.motion.ramp = -1.0"),
    ("tank.motion={kind='table'}", "needs table"),
    ("tank.motion={kind='linear', velocity=[0.1, 0, 0], axis=[0, 0, 0]}", "axis = (0, 0, 0) has no direction"),
    ("tank.motion={kind='linear', velocity=[0.1, 0, 0], amplitude=[1, 0, 0]}", "amplitude = (1.0, 0.0, 0.0)"),
    ("tank.motion={kind='table', table='/nonexistent/motion.csv'}", "tank.motion.table = '/nonexistent"),
    ("tank.motion={kind='linear', velocity=[0.1, 0, 0], ramp=0.5}", 'an accelerating wall (kind = \'linear\')'),
    ("tank.motion={kind='acceleration', acceleration=[0.1, 0, 0], period=1.0}", "tank.motion.period = 1.0 is not used"),
])
def test_motion_key_errors_are_one_line(setting, expected):
    with pytest.raises(InputError) as error:
        load_case("hydrostatic", [setting])
    message = str(error.value)
    assert expected in message and "\n" not in message


@pytest.mark.parametrize("settings, expected", [
    (["tank.motion={kind='sine', amplitude=[0, 0, 0.01], period=1.0}", "solver.formulation=modified",
      "solver.artificial_pressure.enabled=false"],
     "a tank moving vertically"),
])
def test_unsupported_motion_is_refused(settings, expected):
    with pytest.raises(InputError) as error:
        load_case("dam-break-obstacle", ["solver.recipe=paper", *settings])
    assert expected in str(error.value) and "\n" not in str(error.value)


@pytest.mark.parametrize("setting, expected", [
    ("obstacles[0].motion={kind='linear', angular_velocity=10.0}", "obstacles[0].motion: obstacles[0] rotates on its own"),
    ("tank.motion={kind='linear', angular_velocity=10.0}", "tank.motion: a rotating tank with obstacles"),
])
def test_rotating_obstacles_need_the_collisions(setting, expected):
    """The wall integrals (the default recipe) refuse an obstacle that turns on its own next to another wall
    (the box of dam-break-obstacle stands on the floor) and a rotating tank with obstacles that do not move
    with it, in one line naming the key that takes them; the paper's walls (the collisions) take both."""
    with pytest.raises(InputError) as error:
        load_case("dam-break-obstacle", ["solver.wall_model=boundary-integral", setting])
    message = str(error.value)
    assert expected in message and 'solver.wall_model = "collisions"' in message and "\n" not in message
    case = load_case("dam-break-obstacle", ["solver.wall_model=collisions", setting])
    assert case.solver.wall_model == "collisions"


def test_a_turned_box_and_plane_at_any_time():
    """WallMotion of a box turning about z through its centre and a plane turning about a hinge: the plane's
    point and normal turned, the box's corners turned about its centre, its bounding box in walls_at, and a
    point carried into the box's frame is where the reference box has it."""
    from rbcsph.solver.setup import wall_arrays

    still = load_case("dam-break-obstacle", ["solver.wall_model=collisions"])
    box0 = np.array(still.obstacles[0].lo + still.obstacles[0].hi, dtype=float)
    centre = 0.5 * (box0[:3] + box0[3:])
    case = load_case("dam-break-obstacle", [
        "solver.wall_model=collisions",
        f"obstacles[0].motion={{kind='linear', angular_velocity=90.0, axis=[0, 0, 1], centre={centre.tolist()}}}",
        "planes=[{point = [0.5, 0, 0.0], normal = [-1, 0, 0], motion = {kind = 'linear', angular_velocity = 90.0, "
        "axis = [0, 1, 0], centre = [0.5, 0, 0]}}]"])
    planes0, boxes0 = wall_arrays(case)
    motion = WallMotion.from_case(case, planes0, boxes0)
    assert motion.any_rotates and motion.boxes_rotate and not motion.rotates and not motion.tank_alone_rotates
    planes, boxes = motion.walls_at(1.0)  # a quarter turn of each
    np.testing.assert_allclose(planes[-1, 3:], [0.0, 0.0, 1.0], atol=1e-14)  # -x about +y: +z
    np.testing.assert_allclose(planes[-1, :3], [0.5, 0.0, 0.0], atol=1e-14)
    size = box0[3:] - box0[:3]
    np.testing.assert_allclose(boxes[0, 3:] - boxes[0, :3], [size[1], size[0], size[2]], atol=1e-14)
    np.testing.assert_allclose(0.5 * (boxes[0, :3] + boxes[0, 3:]), centre, atol=1e-14)
    corners = motion.box_corners(1.0)[0]
    x0 = box0[:3]  # the low corner turns by 90 deg about z through the centre
    r = x0 - centre
    np.testing.assert_allclose(corners[0], centre + [-r[1], r[0], r[2]], atol=1e-14)
    np.testing.assert_allclose(motion.box_frame_points(0, corners, 1.0),
                               motion.box_corners(0.0)[0], atol=1e-14)


def test_table_errors(tmp_path):
    bad_time = _table_csv(tmp_path, [[0, 0, 0, 0], [1, 0.1, 0, 0], [0.5, 0.2, 0, 0]], header="t,dx,dy,dz")
    with pytest.raises(InputError, match="times must increase"):
        load_case("hydrostatic", ["solver.recipe=paper", f"tank.motion={{kind='table', table='{bad_time}'}}"])
    moved = _table_csv(tmp_path, [[0, 0.1, 0, 0], [1, 0.2, 0, 0]], header="t,dx,dy,dz")
    with pytest.raises(InputError, match="both must be 0"):
        load_case("hydrostatic", ["solver.recipe=paper", f"tank.motion={{kind='table', table='{moved}'}}"])
    short = _table_csv(tmp_path, [[0, 0, 0]], header="t,dx,dy")
    with pytest.raises(InputError, match="need 4 or 5 finite numbers"):
        load_case("hydrostatic", ["solver.recipe=paper", f"tank.motion={{kind='table', table='{short}'}}"])
