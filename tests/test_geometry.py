"""The wall shapes (rbcsph.walls.geometry) against brute force with NumPy, at random points.

Theory checked:

- the signed distance to a plane is the distance to the foot of the perpendicular, which lies on the plane,
  with the sign of the side (positive on the normal's side, the fluid);
- the distance to a box is the smallest distance to a dense sample of the box (0 inside), the nearest point
  of the box is in the box and at that distance, and no sampled point of the box is nearer;
- a point is inside the box expanded by r exactly when it is inside on every axis; its depth is the distance
  to the nearest face of the expanded box;
- the nearest wall is the smallest of all plane and box distances; the clearance mask marks the points
  closer than r to a plane or inside an expanded box;
- the fraction of a segment inside a box or behind a plane is the fraction of 4,001 points along it that
  are there; the floor under a vertical line is the highest solid met walking down it;
- the builders check their input, and rbcsph.walls.collisions re-exports them.
"""

import numpy as np
import pytest

from rbcsph.walls import geometry as g
from rbcsph.walls import collisions as walls
from rbcsph.errors import InputError

rng = np.random.default_rng(2026)
N = 400
BOXES = g.make_boxes([[0.2, 0.1, 0.0, 0.5, 0.4, 0.3], [0.6, 0.5, 0.2, 0.7, 0.9, 0.25]])
PLANES = np.vstack([g.tank_planes(1.0, 1.0, 1.0, origin=(-0.1, -0.1, -0.1)),
                    g.make_planes([[0.3, 0.0, 0.1], [0.0, 0.8, 0.0]], [[-0.3, 0.2, 1.0], [0.1, -1.0, 0.4]])])


def points(n=N, lo=-0.3, hi=1.2):
    return rng.uniform(lo, hi, (n, 3))


def box_samples(box, n=41):
    """A dense lattice filling the box (faces included)."""
    axes = [np.linspace(box[i], box[3 + i], n) for i in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def brute_box_distance(x, box):
    return float(np.linalg.norm(x - np.clip(x, box[:3], box[3:])))


def test_plane_signed_distance_is_the_distance_to_the_foot_on_the_plane():
    for k in range(len(PLANES)):
        p, n = PLANES[k, :3], PLANES[k, 3:]
        for x in points(50):
            d = g.plane_distance(x[0], x[1], x[2], PLANES, k)
            assert d == g.plane_signed_distance(*x, *p, *n)
            foot = x - d * n
            assert abs(np.dot(foot - p, n)) < 1e-12                      # the foot is on the plane
            assert np.linalg.norm(x - foot) == pytest.approx(abs(d), abs=1e-12)
        for t in rng.uniform(-1.0, 1.0, 20):                             # sign: the side of the normal
            assert g.plane_distance(*(p + t * n + 0.0), PLANES, k) == pytest.approx(t, abs=1e-12)


def test_box_distance_against_a_dense_sample_of_the_box():
    for j in range(len(BOXES)):
        box = BOXES[j]
        sample = box_samples(box)
        step = np.max(box[3:] - box[:3]) / 40
        for x in points(60):
            d = g.box_distance(x[0], x[1], x[2], BOXES, j)
            assert d == pytest.approx(brute_box_distance(x, box), abs=1e-14)
            nearest_sample = np.min(np.linalg.norm(sample - x, axis=1))
            assert d <= nearest_sample + 1e-12
            assert nearest_sample <= d + step                          # the sample is a step apart
            q = np.array(g.box_nearest_point(x[0], x[1], x[2], BOXES, j))
            assert np.all(q >= box[:3]) and np.all(q <= box[3:])
            assert np.linalg.norm(x - q) == pytest.approx(d, abs=1e-14)
        inside = box[:3] + rng.uniform(0, 1, (50, 3)) * (box[3:] - box[:3])
        for x in inside:
            assert g.box_distance(*x, BOXES, j) == 0.0
            assert g.box_nearest_point(*x, BOXES, j) == tuple(x)


@pytest.mark.parametrize("r", [0.0, 0.02, 0.1])
def test_inside_expanded_box_and_its_depth(r):
    for j in range(len(BOXES)):
        lo, hi = BOXES[j, :3] - r, BOXES[j, 3:] + r
        for x in points():
            expected = bool(np.all((x > lo) & (x < hi)))
            assert g.inside_expanded_box(x[0], x[1], x[2], BOXES, j, r, 0.0) == expected
            depth = g.box_depth(x[0], x[1], x[2], BOXES, j, r)
            assert depth == pytest.approx(np.min(np.minimum(x - lo, hi - x)), abs=1e-14)
            if expected:   # inside: the distance to the nearest face, by sampling the six faces
                faces = [np.abs(x[i] - b[i]) for b in (lo, hi) for i in range(3)]
                assert depth == pytest.approx(min(faces), abs=1e-14)
            # a tolerance shrinks the box: deeper than tol
            assert g.inside_expanded_box(x[0], x[1], x[2], BOXES, j, r, 0.01) == (depth > 0.01)


def test_nearest_wall_distance_is_the_smallest_of_all():
    none = np.zeros((0, 6))
    for x in points():
        d_planes = [(x - row[:3]) @ row[3:] for row in PLANES]
        d_boxes = [brute_box_distance(x, box) for box in BOXES]
        assert g.nearest_wall_distance(*x, PLANES, BOXES) == pytest.approx(min(d_planes + d_boxes), abs=1e-14)
        assert g.nearest_wall_distance(*x, PLANES, none) == pytest.approx(min(d_planes), abs=1e-14)
        assert g.nearest_wall_distance(*x, none, BOXES) == pytest.approx(min(d_boxes), abs=1e-14)
    assert g.nearest_wall_distance(0.0, 0.0, 0.0, none, none) == np.inf


@pytest.mark.parametrize("r, tol", [(0.0, 0.0), (0.05, 0.0), (0.05, 1e-3)])
def test_clearance_mask(r, tol):
    x = points(5000)
    out = np.zeros(len(x), dtype=np.bool_)
    g.clearance_mask(x, r, PLANES, BOXES, tol, out)
    d = x @ PLANES[:, 3:].T - np.sum(PLANES[:, :3] * PLANES[:, 3:], axis=1)
    near_plane = np.any(d - r < -tol, axis=1)
    in_box = np.zeros(len(x), dtype=bool)
    for box in BOXES:
        in_box |= np.all((x > box[:3] - r + tol) & (x < box[3:] + r - tol), axis=1)
    np.testing.assert_array_equal(out, near_plane | in_box)
    assert 0 < out.sum() < len(x)


def fraction(a, b, solid, n=4001):
    t = np.linspace(0.0, 1.0, n)
    return float(np.mean(solid(a + t[:, None] * (b - a))))


def test_segment_in_box_and_behind_plane_against_sampling():
    for _ in range(150):
        a, b = points(2)
        for j, box in enumerate(BOXES):
            f = g.segment_in_box(*a, *b, BOXES, j)
            brute = fraction(a, b, lambda q: np.all((q > box[:3]) & (q < box[3:]), axis=1))
            assert f == pytest.approx(brute, abs=1e-3)
        for k, row in enumerate(PLANES):
            f = g.segment_behind_plane(*a, *b, PLANES, k)
            brute = fraction(a, b, lambda q: (q - row[:3]) @ row[3:] < 0.0)
            assert f == pytest.approx(brute, abs=1e-3)
        blocked = g.segment_blocked(*a, *b, PLANES, BOXES, 1e-9)
        assert blocked == any([g.segment_in_box(*a, *b, BOXES, j) > 1e-9 for j in range(len(BOXES))]
                              + [g.segment_behind_plane(*a, *b, PLANES, k) > 1e-9 for k in range(len(PLANES))])


def test_segment_along_an_axis_beside_a_box_is_not_in_it():
    """Parallel to a slab and outside it: the segment misses the box, whatever the other axes do."""
    box = g.make_boxes([[0.5, 0.0, 0.0, 0.52, 1.0, 1.0]])
    assert g.segment_in_box(0.3, 0.2, 0.5, 0.3, 0.4, 0.5, box, 0) == 0.0
    assert g.segment_in_box(0.51, 0.2, 0.5, 0.51, 0.4, 0.5, box, 0) == pytest.approx(1.0)


def test_floor_height_at_is_the_highest_solid_under_a_vertical_line():
    """Walking down from z = 2 in steps of 1e-4, the first point in a solid (a box, or behind an
    upward-facing plane) is the floor; planes facing down or sideways are not floors."""
    up = g.make_planes([[0.0, 0.0, 0.1], [0.0, 0.0, 0.6]], [[-0.2, 0.1, 1.0], [0.0, 0.3, -1.0]])
    z = np.arange(2.0, -1.0, -1e-4)
    for x, y in rng.uniform(0.0, 1.0, (60, 2)):
        line = np.column_stack([np.full_like(z, x), np.full_like(z, y), z])
        solid = (line - up[0, :3]) @ up[0, 3:] < 0.0
        for box in BOXES:
            solid |= np.all((line >= box[:3]) & (line <= box[3:]), axis=1)
        expected = z[np.argmax(solid)]
        assert g.floor_height_at(x, y, up, BOXES) == pytest.approx(expected, abs=1.5e-4)
    assert g.floor_height_at(0.5, 0.5, np.zeros((0, 6)), np.zeros((0, 6))) == -np.inf


def test_builders_check_their_input_and_walls_re_exports_them():
    p = g.make_planes([[1, 2, 3]], [[0, 0, -5]])
    np.testing.assert_array_equal(p, [[1, 2, 3, 0, 0, -1]])
    with pytest.raises(InputError, match="plane 1: the normal"):
        g.make_planes([[0, 0, 0], [1, 1, 1]], [[1, 0, 0], [0, 0, 0]])
    t = g.tank_planes(2, 3, 4, open_top=True, origin=(1, 0, 0))
    np.testing.assert_array_equal(t[:, 3:], [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]])
    np.testing.assert_array_equal(t[1, :3], [3, 0, 0])
    with pytest.raises(InputError, match="box obstacle 0"):
        g.make_boxes([[0.3, 0.2, 0.2, 0.2, 0.3, 0.3]])
    assert g.make_boxes(None).shape == (0, 6) and g.as_planes(None).shape == (0, 6)
    np.testing.assert_allclose(g.as_planes([[0, 0, 0, 3, 0, 4]]), [[0, 0, 0, 0.6, 0, 0.8]])
    for name in ("make_planes", "tank_planes", "make_boxes"):
        assert getattr(walls, name) is getattr(g, name)
    assert walls._as_planes is g.as_planes
