"""The walls as the wall integrals take them: the tank box clipped by the extra planes normal to an axis
(:func:`fold_planes`; an inclined plane that cuts the tank is refused, :func:`plane_refusal`), the union of the
obstacles as a signed sum of boxes (:func:`union_terms`), each face with its own wall's motion
(:func:`moving_wall_arrays`), and :class:`WallGeometry`, which holds them and computes the fields of the walls
at rest (:func:`rbcsph.walls.fields.wall_fields`).
"""

from __future__ import annotations

import numpy as np

from rbcsph.errors import InputError
from rbcsph.walls.fields import wall_fields
from rbcsph.walls.geometry import make_planes
from rbcsph.walls.integrals import FAR, WallTables


#: the most signed boxes of an obstacle union's inclusion-exclusion (:func:`union_terms`)
MAX_UNION_TERMS = 4096
_AXIS_NAMES = "xyz"


def union_terms(boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The indicator of the union of ``boxes`` (K, 6) as a signed sum of boxes (inclusion-exclusion):
    1_(B_1 u ... u B_K) = sum over the non-empty subsets S of (-1)^(|S|+1) 1_(intersection of S), the
    intersection of boxes a box. Only intersections of positive volume are kept (boxes that only touch,
    sharing a face, an edge or a corner, add nothing), and a subset is extended only while its
    intersection is not empty, so K disjoint boxes give K terms. Returns (boxes (M, 6), signs (M,))."""
    terms, signs, _ = _union_with_members(np.asarray(boxes, dtype=float).reshape(-1, 6))
    return (np.ascontiguousarray(np.array(terms, dtype=float).reshape(-1, 6)),
            np.ascontiguousarray(np.array(signs, dtype=float)))


def _fmt(values) -> str:
    return "(" + ", ".join(f"{float(v):.4g}" for v in values) + ")"


def _tank_box(tank_lo, tank_hi, open_top: bool, planes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The tank box (lo, hi) (new arrays; an open top at :data:`FAR`) and the planes as an (P, 6) array, an
    inclined plane that cuts the tank refused (:class:`InputError`, :func:`plane_refusal`)."""
    lo = np.array(tank_lo, dtype=float)
    hi = np.array(tank_hi, dtype=float)
    planes = np.asarray(planes, dtype=float).reshape(-1, 6)
    why = plane_refusal(lo, hi, planes, open_top=open_top)
    if why:
        raise InputError(why)
    if open_top:
        hi[2] = lo[2] + FAR
    return lo, hi, planes


def fold_planes(tank_lo, tank_hi, open_top: bool, planes) -> tuple[np.ndarray, np.ndarray]:
    """The extra planes as the wall integrals take them: a plane normal to an axis clips the tank box
    (the box less a half-space is a box: exact), a plane that leaves the whole tank on its fluid side adds
    nothing; an inclined plane that cuts the tank raises :class:`InputError` (see :func:`plane_refusal`).
    Returns the tank's (lo, hi) so clipped (an open top at :data:`FAR` unless a plane closes it)."""
    lo, hi, planes = _tank_box(tank_lo, tank_hi, open_top, planes)
    for k in range(planes.shape[0]):
        p, n = planes[k, :3], planes[k, 3:]
        axis = int(np.argmax(np.abs(n)))
        if np.count_nonzero(n) == 1:
            if n[axis] > 0.0:
                lo[axis] = max(lo[axis], p[axis])
            else:
                hi[axis] = min(hi[axis], p[axis])
    return lo, hi


def plane_refusal(tank_lo, tank_hi, planes, note: str = "", open_top: bool = False) -> str:
    """Why the wall integrals cannot take these planes ('' if they can): a plane not normal to an axis
    that cuts the tank box meets the tank's walls there, and the integrals superpose half-spaces and boxes,
    which is exact only away from that edge (gamma 0.538 instead of 0.704 at a ramp's toe). The message
    names the plane (planes[k]) and the walls it meets (not an open top); ``note`` follows the wall model's
    name."""
    lo = np.asarray(tank_lo, dtype=float)
    hi = np.asarray(tank_hi, dtype=float)
    planes = np.asarray(planes, dtype=float).reshape(-1, 6)
    size = float(np.max(hi - lo))
    tol = 1e-9 * max(size, 1.0)
    corners = np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]]
                        for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    for m in range(planes.shape[0]):
        p, n = planes[m, :3], planes[m, 3:]
        if np.count_nonzero(n) == 1:
            continue
        d = (corners - p) @ n
        if np.all(d >= -tol) or np.all(d <= tol):
            continue   # no tank on its solid side (or no fluid side: refused elsewhere)
        met = []
        for axis in range(3):
            for value in (lo[axis], hi[axis]):
                if open_top and axis == 2 and value == hi[2]:
                    continue
                on = d[corners[:, axis] == value]
                if on.min() < -tol and on.max() > tol:
                    met.append(f"{_AXIS_NAMES[axis]} = {value:.4g}")
        return (f"planes[{m}] (point = {_fmt(p)}, normal = {_fmt(n)}) is inclined and meets the tank walls "
                f"{', '.join(met)} inside the tank, where the wall integrals of solver.wall_model = "
                f"'boundary-integral'{note} are not exact (a plane's half-space is superposed on the tank's box); "
                "use solver.wall_model = 'collisions', or planes normal to an axis")
    return ""


def moving_wall_arrays(tank_lo, tank_hi, open_top: bool, tank_v, tank_a, planes, plane_v, plane_a, boxes, box_v,
                       box_a, gravity):
    """The arrays of :func:`wall_fields_moving` for walls at their present place with their velocities and
    accelerations (all translating): the tank box ``[tank_lo, tank_hi]`` (``tank_v``, ``tank_a`` (3,)), the
    extra planes (P, 6) with ``plane_v``, ``plane_a`` (P, 3), the obstacles (B, 6) with ``box_v``,
    ``box_a`` (B, 3); ``gravity`` (3,). A plane normal to an axis that clips the tank box is that face of it,
    with its own motion (a piston); an inclined plane that cuts the tank is refused (:func:`plane_refusal`).
    The obstacles' union is split by inclusion-exclusion (:func:`union_terms`) with the members of each term
    kept: each face of a term lies on the face of the member that bounds it (the largest low side, the
    smallest high side), and takes that member's motion, so that the parts of faces that cancel inside the
    union cancel in the flux and the moment too; a face on a tank wall (an obstacle clipped by it) takes the
    tank's motion, so that it cancels the tank's face there. Returns (tank (6,), tank_v (6, 3), tank_g
    (6, 3), boxes (M, 6), signs (M,), boxes_v (M, 6, 3), boxes_g (M, 6, 3)), g = gravity - a per face."""
    gravity = np.asarray(gravity, dtype=float)
    lo, hi, face_v, face_a = _tank_faces(tank_lo, tank_hi, open_top, tank_v, tank_a, planes, plane_v, plane_a)
    b, bv, ba = _obstacles_in_tank(boxes, box_v, box_a, lo, hi)
    terms, signs, members = _union_with_members(b)
    out_v, out_a = _term_face_motions(terms, members, b, bv, ba, lo, hi, face_v, face_a)
    return (np.ascontiguousarray(np.concatenate([lo, hi])), np.ascontiguousarray(face_v),
            np.ascontiguousarray(gravity - face_a), np.ascontiguousarray(np.array(terms).reshape(-1, 6)),
            np.ascontiguousarray(np.array(signs, dtype=float)), np.ascontiguousarray(out_v),
            np.ascontiguousarray(gravity - out_a))


def _tank_faces(tank_lo, tank_hi, open_top: bool, tank_v, tank_a, planes, plane_v, plane_a):
    """The tank box clipped by the planes normal to an axis, each of its six faces (-x, +x, -y, ...) with
    the tank's velocity and acceleration or, where a plane clips it, that plane's (an inclined plane that
    cuts the tank refused, :func:`plane_refusal`). Returns (lo, hi, face_v (6, 3), face_a (6, 3))."""
    lo, hi, planes = _tank_box(tank_lo, tank_hi, open_top, planes)
    face_v = np.tile(np.asarray(tank_v, dtype=float), (6, 1))
    face_a = np.tile(np.asarray(tank_a, dtype=float), (6, 1))
    for k in range(planes.shape[0]):
        p, n = planes[k, :3], planes[k, 3:]
        if np.count_nonzero(n) != 1:
            continue
        axis = int(np.argmax(np.abs(n)))
        if n[axis] > 0.0 and p[axis] > lo[axis]:
            lo[axis] = p[axis]
            face_v[2 * axis], face_a[2 * axis] = plane_v[k], plane_a[k]
        elif n[axis] < 0.0 and p[axis] < hi[axis]:
            hi[axis] = p[axis]
            face_v[2 * axis + 1], face_a[2 * axis + 1] = plane_v[k], plane_a[k]
    return lo, hi, face_v, face_a


def _obstacles_in_tank(boxes, box_v, box_a, lo, hi):
    """The obstacles (B, 6) clipped to the tank box ``[lo, hi]``, those left with no volume dropped, with
    their velocities and accelerations (B, 3)."""
    b = np.asarray(boxes, dtype=float).reshape(-1, 6).copy()
    b[:, 0:3] = np.maximum(b[:, 0:3], lo)
    b[:, 3:6] = np.minimum(b[:, 3:6], hi)
    keep = np.all(b[:, 0:3] < b[:, 3:6], axis=1)
    return (b[keep], np.asarray(box_v, dtype=float).reshape(-1, 3)[keep],
            np.asarray(box_a, dtype=float).reshape(-1, 3)[keep])


def _union_with_members(b: np.ndarray) -> tuple[list, list, list]:
    """The inclusion-exclusion of :func:`union_terms` with the members of each term kept: (terms, signs,
    members), ``members[t]`` the indices into ``b`` whose intersection term ``t`` is."""
    terms, signs, members = [], [], []

    def grow(box, sign, start, who):
        for j in range(start, b.shape[0]):
            both = np.concatenate([np.maximum(box[:3], b[j, :3]), np.minimum(box[3:], b[j, 3:])])
            if np.all(both[:3] < both[3:]):
                terms.append(both)
                signs.append(-sign)
                members.append(who + [j])
                if len(terms) > MAX_UNION_TERMS:
                    raise InputError(f"the obstacles overlap in more than {MAX_UNION_TERMS} ways; the wall "
                                     "integrals need their union as a sum of boxes: merge overlapping obstacles")
                grow(both, -sign, j + 1, who + [j])

    for i in range(b.shape[0]):
        terms.append(b[i].copy())
        signs.append(1.0)
        members.append([i])
        grow(b[i], 1.0, i + 1, [i])
    return terms, signs, members


def _term_face_motions(terms, members, b, bv, ba, lo, hi, face_v, face_a) -> tuple[np.ndarray, np.ndarray]:
    """Each term's six faces' velocity and acceleration (M, 6, 3): the motion of the member that bounds it
    on that side (the largest low side, the smallest high side), or the tank face's where the term lies on
    the tank's wall, so that the two faces cancel."""
    m = len(terms)
    out_v = np.zeros((m, 6, 3))
    out_a = np.zeros((m, 6, 3))
    for t, (box, who) in enumerate(zip(terms, members)):
        for k in range(3):
            low = max(who, key=lambda j: b[j, k])
            high = min(who, key=lambda j: b[j, 3 + k])
            out_v[t, 2 * k], out_a[t, 2 * k] = bv[low], ba[low]
            out_v[t, 2 * k + 1], out_a[t, 2 * k + 1] = bv[high], ba[high]
            if box[k] == lo[k]:  # on the tank's wall: its motion, so that the two faces cancel
                out_v[t, 2 * k], out_a[t, 2 * k] = face_v[2 * k], face_a[2 * k]
            if box[3 + k] == hi[k]:
                out_v[t, 2 * k + 1], out_a[t, 2 * k + 1] = face_v[2 * k + 1], face_a[2 * k + 1]
    return out_v, out_a


class WallGeometry:
    """The walls as the integrals need them: the tank box (clipped by the extra planes normal to an axis),
    and the union of the obstacles clipped to it as signed boxes (:func:`union_terms`). An inclined plane
    that cuts the tank raises :class:`InputError` (:func:`fold_planes`)."""

    def __init__(self, tank_lo, tank_hi, open_top: bool, boxes: np.ndarray, planes: np.ndarray):
        self.planes = np.ascontiguousarray(np.asarray(planes, dtype=float).reshape(-1, 6))
        lo, hi = fold_planes(tank_lo, tank_hi, open_top, self.planes)
        self.tank = np.ascontiguousarray(np.concatenate([lo, hi]))
        b = np.asarray(boxes, dtype=float).reshape(-1, 6).copy()
        b[:, 0:3] = np.maximum(b[:, 0:3], lo)
        b[:, 3:6] = np.minimum(b[:, 3:6], hi)
        #: the obstacles clipped to the tank, as given (the settling walls re-clip them)
        self.boxes = np.ascontiguousarray(b[np.all(b[:, 0:3] < b[:, 3:6], axis=1)])
        #: their union as signed boxes, what the integrals take
        self.union_boxes, self.union_signs = union_terms(self.boxes)

    @classmethod
    def from_case(cls, case) -> "WallGeometry":
        from rbcsph.solver.setup import wall_arrays

        t = case.tank
        lo = np.asarray(t.origin, dtype=float)
        _, boxes = wall_arrays(case)
        extra = np.zeros((0, 6))
        if case.planes:
            extra = make_planes([p.point for p in case.planes], [p.normal for p in case.planes])
        return cls(lo, lo + np.asarray(t.size, dtype=float), t.open_top, boxes, extra)

    def fields(self, pos, h, tab: WallTables, gravity, gamma, grad, hydro, shift=None) -> None:
        """Fill gamma (N,), grad (N, 3), hydro (N, 3) for the particles at ``pos`` (see :func:`wall_fields`);
        ``shift`` (3,): every wall moved by it (a translating tank, its obstacles and planes with it),
        ``gravity`` then the effective gravity of its frame, g - a_w."""
        tank, boxes = self.tank, self.union_boxes
        if shift is not None:
            d = np.asarray(shift, dtype=float)
            both = np.concatenate([d, d])
            tank = np.ascontiguousarray(tank + both)
            boxes = np.ascontiguousarray(boxes + both)
        wall_fields(pos, h, tank, boxes, self.union_signs, tab, np.asarray(gravity, dtype=float),
                    gamma, grad, hydro)
