r"""The analytic wall shapes: planes and axis-aligned boxes, and the distances that every module needs.

This is the one place where the shapes of the walls are written down; the collision engine
(:mod:`rbcsph.walls.collisions`), the near-wall flags (:mod:`rbcsph.physics.corrections`), the free-surface marking
(:mod:`rbcsph.physics.free_surface`), the probes (:mod:`rbcsph.diagnostics.probes`) and the checks of a case file
(:mod:`rbcsph.config.checks`) all use these functions, so a new wall shape is added here once.

Shapes
------
- ``planes``: ``(P, 6)`` float64 rows ``[px, py, pz, nx, ny, nz]``, a point ``P`` of the wall plane and its
  unit normal ``n`` pointing into the fluid; the solid is the half-space behind it. Signed distance of a
  point ``X``: :math:`d(X) = (X - P)\cdot n` (positive on the fluid side).
- ``boxes``: ``(B, 6)`` float64 rows ``[xmin, ymin, zmin, xmax, ymax, zmax]``, solid inside, fluid outside.
  Distance of a point to a box: the Euclidean distance to its nearest point, 0 inside. The box *expanded
  by r* has every face moved out by ``r`` (sharp edges and corners, as the collisions use it); the *depth*
  of a point in it is the distance to its nearest face, positive inside.

Either array may have zero rows. Scalar maths are small ``@njit`` functions of a point and one row
(``(x, y, z, planes, k)``), which inline into the callers' loops; :func:`clearance_mask` is the one loop
over points. The Python builders (:func:`make_planes`, :func:`tank_planes`, :func:`make_boxes`,
:func:`as_planes`) check user input and raise :class:`rbcsph.errors.InputError`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rbcsph.errors import InputError
from rbcsph.jit import njit, pnjit, prange

#: The smallest upward component of a plane normal for the plane to be a floor under a vertical line.
FLOOR_NZ_MIN = 1e-12

_EMPTY = np.zeros((0, 6), dtype=np.float64)


# --------------------------------------------------------------------------------------------------
# Planes
# --------------------------------------------------------------------------------------------------
@njit
def plane_signed_distance(x, y, z, px, py, pz, nx, ny, nz):
    """Signed distance ``(X - P).n`` of the point ``(x, y, z)`` to the plane through ``P`` with unit
    normal ``n`` (positive on the fluid side)."""
    return (x - px) * nx + (y - py) * ny + (z - pz) * nz


@njit
def plane_distance(x, y, z, planes, k):
    """Signed distance of ``(x, y, z)`` to plane ``k`` (row ``[px, py, pz, nx, ny, nz]``)."""
    return plane_signed_distance(x, y, z, planes[k, 0], planes[k, 1], planes[k, 2],
                                 planes[k, 3], planes[k, 4], planes[k, 5])


@njit
def plane_height_at(x, y, planes, k):
    """Height ``z`` of plane ``k`` above ``(x, y)`` if it faces up (``nz > FLOOR_NZ_MIN``), else ``-inf``."""
    nz = planes[k, 5]
    if not nz > FLOOR_NZ_MIN:
        return -np.inf
    return planes[k, 2] - (planes[k, 3] * (x - planes[k, 0]) + planes[k, 4] * (y - planes[k, 1])) / nz


@njit
def segment_behind_plane(ax, ay, az, bx, by, bz, planes, k):
    """Fraction of the segment ``A -> B`` (in ``[0, 1]``) that lies behind plane ``k`` (in the solid)."""
    d0 = plane_distance(ax, ay, az, planes, k)
    d1 = plane_distance(bx, by, bz, planes, k)
    if d0 >= 0.0 and d1 >= 0.0:
        return 0.0
    if d0 < 0.0 and d1 < 0.0:
        return 1.0
    s = d0 / (d0 - d1)  # the crossing
    return s if d0 < 0.0 else 1.0 - s


# --------------------------------------------------------------------------------------------------
# Boxes
# --------------------------------------------------------------------------------------------------
@njit
def box_distance(x, y, z, boxes, j):
    """Euclidean distance from ``(x, y, z)`` to box ``j`` (0 inside or on it)."""
    ex = max(boxes[j, 0] - x, x - boxes[j, 3], 0.0)
    ey = max(boxes[j, 1] - y, y - boxes[j, 4], 0.0)
    ez = max(boxes[j, 2] - z, z - boxes[j, 5], 0.0)
    return math.sqrt(ex * ex + ey * ey + ez * ez)


@njit
def box_nearest_point(x, y, z, boxes, j):
    """The point of box ``j`` nearest to ``(x, y, z)`` (the point itself inside the box)."""
    return (min(max(x, boxes[j, 0]), boxes[j, 3]), min(max(y, boxes[j, 1]), boxes[j, 4]),
            min(max(z, boxes[j, 2]), boxes[j, 5]))


@njit
def box_depth(x, y, z, boxes, j, r):
    """Depth of ``(x, y, z)`` inside box ``j`` expanded by ``r`` on every side: the distance to its nearest
    face, positive inside, negative outside (then minus the largest distance beyond a face's plane)."""
    lox, loy, loz = boxes[j, 0] - r, boxes[j, 1] - r, boxes[j, 2] - r
    hix, hiy, hiz = boxes[j, 3] + r, boxes[j, 4] + r, boxes[j, 5] + r
    return min(min(x - lox, hix - x), min(min(y - loy, hiy - y), min(z - loz, hiz - z)))


@njit
def inside_expanded_box(x, y, z, boxes, j, r, tol):
    """True if ``(x, y, z)`` is inside box ``j`` expanded by ``r``, deeper than ``tol``."""
    return box_depth(x, y, z, boxes, j, r) > tol


@njit
def box_top_at(x, y, boxes, j):
    """Height of the top face of box ``j`` if its footprint covers ``(x, y)`` (edges included), else ``-inf``."""
    if boxes[j, 0] <= x <= boxes[j, 3] and boxes[j, 1] <= y <= boxes[j, 4]:
        return boxes[j, 5]
    return -np.inf


@njit
def slab(a, b, lo, hi):
    """Entry and exit parameters of segment ``a -> b`` (one axis) through the open slab ``(lo, hi)``:
    ``(-inf, inf)`` for a segment along the slab inside it, ``(inf, -inf)`` (empty) outside it."""
    delta = b - a
    if delta == 0.0:
        if lo < a < hi:
            return -np.inf, np.inf
        return np.inf, -np.inf
    t1 = (lo - a) / delta
    t2 = (hi - a) / delta
    if delta > 0.0:
        return t1, t2
    return t2, t1


@njit
def segment_in_box(ax, ay, az, bx, by, bz, boxes, j):
    """Fraction of the segment ``A -> B`` (in ``[0, 1]``) inside box ``j`` (slab method); 0 if it misses."""
    ex, lx = slab(ax, bx, boxes[j, 0], boxes[j, 3])
    ey, ly = slab(ay, by, boxes[j, 1], boxes[j, 4])
    ez, lz = slab(az, bz, boxes[j, 2], boxes[j, 5])
    t0 = max(max(0.0, ex), max(ey, ez))
    t1 = min(min(1.0, lx), min(ly, lz))
    return max(t1 - t0, 0.0)


# --------------------------------------------------------------------------------------------------
# All walls
# --------------------------------------------------------------------------------------------------
@njit
def nearest_wall_distance(x, y, z, planes, boxes):
    """Distance from ``(x, y, z)`` to the nearest wall: the smallest signed plane distance and box
    distance (negative behind a plane); ``inf`` without walls."""
    best = np.inf
    for k in range(planes.shape[0]):
        d = plane_distance(x, y, z, planes, k)
        if d < best:
            best = d
    for j in range(boxes.shape[0]):
        d = box_distance(x, y, z, boxes, j)
        if d < best:
            best = d
    return best


@njit
def floor_height_at(x, y, planes, boxes):
    """The highest solid surface under a vertical line at ``(x, y)``: the top of a box whose footprint
    covers it, or an upward-facing plane there (:func:`box_top_at`, :func:`plane_height_at`); ``-inf``
    if none."""
    best = -np.inf
    for j in range(boxes.shape[0]):
        best = max(best, box_top_at(x, y, boxes, j))
    for k in range(planes.shape[0]):
        best = max(best, plane_height_at(x, y, planes, k))
    return best


@njit
def segment_blocked(ax, ay, az, bx, by, bz, planes, boxes, tol):
    """True if more than the fraction ``tol`` of the segment ``A -> B`` runs through a solid (behind a
    plane or inside a box): a wall stands between ``A`` and ``B``."""
    for k in range(planes.shape[0]):
        if segment_behind_plane(ax, ay, az, bx, by, bz, planes, k) > tol:
            return True
    for j in range(boxes.shape[0]):
        if segment_in_box(ax, ay, az, bx, by, bz, boxes, j) > tol:
            return True
    return False


@pnjit
def clearance_mask(points, r, planes, boxes, tol, out):
    """``out[a] = True`` where point ``a`` is closer than ``r`` to a plane (``d - r < -tol``, or not a
    number) or inside a box expanded by ``r`` (deeper than ``tol``); False where it is clear of all walls."""
    for a in prange(points.shape[0]):
        x, y, z = points[a, 0], points[a, 1], points[a, 2]
        bad = False
        for k in range(planes.shape[0]):
            if not plane_distance(x, y, z, planes, k) - r >= -tol:
                bad = True
        for j in range(boxes.shape[0]):
            if inside_expanded_box(x, y, z, boxes, j, r, tol):
                bad = True
        out[a] = bad


# --------------------------------------------------------------------------------------------------
# Builders (Python, checked input)
# --------------------------------------------------------------------------------------------------
def make_planes(points, normals) -> np.ndarray:
    """Planes ``(P, 6)`` from points ``(P, 3)`` on the walls and normals ``(P, 3)`` towards the fluid.

    Normals are normalised; a zero (or non-finite) normal raises :class:`InputError`.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    nrm = np.atleast_2d(np.asarray(normals, dtype=np.float64))
    if pts.ndim != 2 or pts.shape[1] != 3 or nrm.shape != pts.shape:
        raise InputError(f"planes need points and normals of shape (P, 3); got {pts.shape} and {nrm.shape}")
    if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(nrm))):
        raise InputError("plane points and normals must be finite numbers")
    length = np.sqrt(np.sum(nrm * nrm, axis=1))
    for k in range(len(length)):
        if not length[k] > 1e-300:
            raise InputError(f"plane {k}: the normal {tuple(float(v) for v in nrm[k])} is zero")
    return np.ascontiguousarray(np.hstack([pts, nrm / length[:, None]]))


def tank_planes(lx: float, ly: float, lz: float, open_top: bool = False,
                origin: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """The walls of the tank ``origin + [0, lx] x [0, ly] x [0, lz]``, normals inwards.

    Rows in the order x-min, x-max, y-min, y-max, z-min (floor), z-max (lid, left out if ``open_top``).
    """
    sizes = (float(lx), float(ly), float(lz))
    for name, value in zip(("lx", "ly", "lz"), sizes):
        if not (np.isfinite(value) and value > 0.0):
            raise InputError(f"tank size {name} must be a positive number, got {value!r}")
    o = np.asarray(origin, dtype=np.float64).reshape(3)
    rows = []
    for axis in range(3):
        lo = o.copy()
        hi = o.copy()
        hi[axis] += sizes[axis]
        n = np.zeros(3)
        n[axis] = 1.0
        rows.append(np.concatenate([lo, n]))
        if axis < 2 or not open_top:
            rows.append(np.concatenate([hi, -n]))
    return np.ascontiguousarray(np.array(rows, dtype=np.float64))


def make_boxes(rows) -> np.ndarray:
    """Box obstacles ``(B, 6)`` ``[xmin, ymin, zmin, xmax, ymax, zmax]``, checked (``min < max``)."""
    if rows is None:
        return _EMPTY.copy()
    b = np.asarray(rows, dtype=np.float64)
    if b.size == 0:
        return _EMPTY.copy()
    b = np.atleast_2d(b)
    if b.ndim != 2 or b.shape[1] != 6:
        raise InputError(f"box obstacles need rows [xmin, ymin, zmin, xmax, ymax, zmax]; got shape {b.shape}")
    if not np.all(np.isfinite(b)):
        raise InputError("box obstacle bounds must be finite numbers")
    for j, row in enumerate(b):
        if not np.all(row[:3] < row[3:]):
            raise InputError(f"box obstacle {j}: need xmin < xmax, ymin < ymax, zmin < zmax; got {row.tolist()}")
    return np.ascontiguousarray(b)


def as_planes(planes) -> np.ndarray:
    """Planes ``(P, 6)`` from rows ``[px, py, pz, nx, ny, nz]`` (or ``None``: no planes), normals normalised."""
    if planes is None:
        return _EMPTY.copy()
    p = np.asarray(planes, dtype=np.float64)
    if p.size == 0:
        return _EMPTY.copy()
    p = np.atleast_2d(p)
    if p.ndim != 2 or p.shape[1] != 6:
        raise InputError(f"planes need rows [px, py, pz, nx, ny, nz]; got shape {p.shape}")
    return make_planes(p[:, :3], p[:, 3:])


# --------------------------------------------------------------------------------------------------
# Boxes placed by a rigid motion: their corners, the distance between two, and a turning box's clearance
# of the other walls over a motion (where the wall integrals may superpose its fields on theirs)
# --------------------------------------------------------------------------------------------------
#: the most times at which a rotating obstacle's clearance is sampled over the run (one per step below it)
CLEARANCE_SAMPLES = 2000
#: the 12 edges of a box as pairs of :func:`box_corners` indices (corner i has bit 0: x, bit 1: y, bit 2: z)
_BOX_EDGES = np.array([(i, i | (1 << k)) for i in range(8) for k in range(3) if not i & (1 << k)])


def box_corners(box) -> np.ndarray:
    """The 8 corners (8, 3) of the box [lo, hi] (6,); corner i takes hi along axis k where bit k of i is 1."""
    box = np.asarray(box, dtype=float)
    return np.array([[box[3 * ((i >> k) & 1) + k] for k in range(3)] for i in range(8)])


def _point_box_distance(points, box) -> np.ndarray:
    """Distance of ``points`` (..., 3) to the box [lo, hi] (0 inside it)."""
    box = np.asarray(box, dtype=float)
    gap = np.maximum(np.maximum(box[:3] - points, points - box[3:]), 0.0)
    return np.sqrt(np.einsum("...i,...i->...", gap, gap))


def segment_distance(p1, q1, p2, q2) -> np.ndarray:
    """Distance between the segments [p1, q1] and [p2, q2] (arrays (..., 3), of positive length): the closest
    points' parameters s, t in [0, 1] (Ericson, Real-Time Collision Detection, 5.1.9), vectorised."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("...i,...i->...", d1, d1)
    e = np.einsum("...i,...i->...", d2, d2)
    b = np.einsum("...i,...i->...", d1, d2)
    c = np.einsum("...i,...i->...", d1, r)
    f = np.einsum("...i,...i->...", d2, r)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-12 * a * e, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = (b * s + f) / e
        s = np.where(t < 0.0, np.clip(-c / a, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / a, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    gap = (p1 + s[..., None] * d1) - (p2 + t[..., None] * d2)
    return np.sqrt(np.einsum("...i,...i->...", gap, gap))


def _edges_meet_box(corners, box) -> np.ndarray:
    """(T,) True where one of the 12 edges of the boxes with ``corners`` (T, 8, 3) (in the frame of ``box``)
    passes through the box [lo, hi] (the slab test: the parameters along the edge inside each slab
    overlap within [0, 1])."""
    p, q = corners[:, _BOX_EDGES[:, 0]], corners[:, _BOX_EDGES[:, 1]]   # (T, 12, 3)
    d = q - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (box[:3] - p) / d
        t2 = (box[3:] - p) / d
    inside = (p >= box[:3]) & (p <= box[3:])   # an edge along a slab: inside it or never
    low = np.where(d != 0.0, np.minimum(t1, t2), np.where(inside, -np.inf, np.inf))
    high = np.where(d != 0.0, np.maximum(t1, t2), np.where(inside, np.inf, -np.inf))
    enter = np.maximum(low.max(axis=2), 0.0)
    leave = np.minimum(high.min(axis=2), 1.0)
    return np.any(enter <= leave, axis=1)


def oriented_box_distance(corners_a, frame_a, box_a, corners_b, frame_b, box_b) -> np.ndarray:
    """Distance between two boxes, each at rest in its own frame and placed in the lab, at T instants:
    ``corners_*`` (T, 8, 3) their lab corners, ``frame_*`` a function taking lab points (T, P, 3) to the box's
    own frame, ``box_*`` (6,) the box there. Exact for convex polyhedra: 0 where they meet (an edge of one
    passes through the other, which includes a corner inside it), else the least of the corners of each to
    the other box and of the 144 edge pairs."""
    in_b, in_a = frame_b(corners_a), frame_a(corners_b)
    d = np.minimum(_point_box_distance(in_b, box_b).min(axis=1), _point_box_distance(in_a, box_a).min(axis=1))
    e1, e2 = _BOX_EDGES[:, None, :], _BOX_EDGES[None, :, :]
    pa, qa = corners_a[:, e1[..., 0]], corners_a[:, e1[..., 1]]   # (T, 12, 1, 3)
    pb, qb = corners_b[:, e2[..., 0]], corners_b[:, e2[..., 1]]   # (T, 1, 12, 3)
    pa, qa, pb, qb = np.broadcast_arrays(pa, qa, pb, qb)
    d = np.minimum(d, segment_distance(pa, qa, pb, qb).reshape(len(d), -1).min(axis=1))
    return np.where(_edges_meet_box(in_b, box_b) | _edges_meet_box(in_a, box_a), 0.0, d)


def rotating_box_clearance(box, motion, times, tank_lo, tank_hi, open_top: bool, tank_motion, planes,
                           plane_motions, boxes, box_motions, box_names=None):
    """How close the obstacle ``box`` (6,), moving by ``motion`` (:class:`rbcsph.walls.motion.RigidMotion`, it
    rotates), comes to every other wall at the instants ``times``: the tank's walls (the box
    [tank_lo, tank_hi] with ``tank_motion``, translating or None; not an open top), the extra ``planes``
    (P, 6) with ``plane_motions`` (translating or None), the other obstacles ``boxes`` (B, 6) with
    ``box_motions`` (any, None at rest; the obstacle itself excluded by the caller), named ``box_names``. Returns
    ``(distance, what, t)``, the least distance [m] (negative: a corner outside the tank or behind a plane;
    0: it meets a box), the wall it is to (``'the tank wall x = 0'``, ``'planes[0]'``, ``'obstacles[1]'``) and
    when; the distance is less the largest move of the walls between two instants (halved), so that it holds
    between them too."""
    times = np.asarray(times, dtype=float)
    corners, frame = _placed(box_corners(box), motion, times)
    own = _largest_move(corners)
    found = _tank_clearances(corners, own, times, tank_lo, tank_hi, open_top, tank_motion)  # (distances (T,), what)
    found += _plane_clearances(corners, own, times, planes, plane_motions)
    found += _box_clearances(corners, frame, box, own, times, boxes, box_motions, box_names)
    best = min(found, key=lambda item: float(item[0].min()))
    k = int(np.argmin(best[0]))
    return float(best[0][k]), best[1], float(times[k])


def _placed(reference, rigid, times):
    """Lab corners (T, 8, 3) of the box of corners ``reference`` moved by ``rigid`` (None: at rest) at
    ``times``, and the function into the body's frame at each instant."""
    n = len(times)
    if rigid is None:
        return np.broadcast_to(reference, (n, 8, 3)).copy(), lambda x: x
    poses = [rigid.pose(t) for t in times]
    origin = np.array([p.origin for p in poses])
    rot = np.array([p.rotation for p in poses])
    centre = np.asarray(rigid.centre, dtype=float)
    lab = origin[:, None, :] + np.einsum("tij,pj->tpi", rot, reference - centre)
    return lab, lambda x: centre + np.einsum("tpi,tij->tpj", x - origin[:, None, :], rot)


def _largest_move(corners) -> float:
    """The largest move of a corner (T, 8, 3) between two instants."""
    if len(corners) < 2:
        return 0.0
    return float(np.max(np.linalg.norm(np.diff(corners, axis=0), axis=2)))


def _shift_of(rigid, times):
    """The translation (T, 3) of a translating wall (None: at rest) and its largest move between two instants."""
    if rigid is None:
        return np.zeros((len(times), 3)), 0.0
    d = np.array([rigid.pose(t).origin - rigid.centre for t in times])
    return d, (float(np.max(np.linalg.norm(np.diff(d, axis=0), axis=1))) if len(d) > 1 else 0.0)


def _tank_clearances(corners, own, times, tank_lo, tank_hi, open_top, tank_motion) -> list:
    """The least signed distance of the corners to each tank wall (not an open top) at each instant, less
    half the two walls' largest moves; with the wall's name."""
    d, moved = _shift_of(tank_motion, times)
    lo = np.asarray(tank_lo, dtype=float)[None, :] + d
    hi = np.asarray(tank_hi, dtype=float)[None, :] + d
    found = []
    for k in range(3):
        found.append(((corners[:, :, k] - lo[:, None, k]).min(axis=1) - 0.5 * (own + moved),
                      f"the tank wall {'xyz'[k]} = {float(tank_lo[k]):.4g}"))
        if not (open_top and k == 2):
            found.append(((hi[:, None, k] - corners[:, :, k]).min(axis=1) - 0.5 * (own + moved),
                          f"the tank wall {'xyz'[k]} = {float(tank_hi[k]):.4g}"))
    return found


def _plane_clearances(corners, own, times, planes, plane_motions) -> list:
    """The least signed distance of the corners to each extra plane at each instant, less half the two
    walls' largest moves; with ``planes[m]``."""
    planes = np.asarray(planes, dtype=float).reshape(-1, 6)
    found = []
    for m in range(planes.shape[0]):
        d, moved = _shift_of(plane_motions[m], times)
        p = planes[m, :3][None, :] + d
        n = planes[m, 3:]
        found.append((np.einsum("tpi,i->tp", corners - p[:, None, :], n).min(axis=1) - 0.5 * (own + moved),
                      f"planes[{m}]"))
    return found


def _box_clearances(corners, frame, box, own, times, boxes, box_motions, box_names) -> list:
    """The distance of the box to each other obstacle at each instant (:func:`oriented_box_distance`), less
    half the two boxes' largest moves; with its name."""
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 6)
    found = []
    for j in range(boxes.shape[0]):
        other, other_frame = _placed(box_corners(boxes[j]), box_motions[j], times)
        found.append((oriented_box_distance(corners, frame, box, other, other_frame, boxes[j])
                      - 0.5 * (own + _largest_move(other)), box_names[j] if box_names else f"obstacles[{j}]"))
    return found
