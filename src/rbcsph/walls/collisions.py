r"""The reflective-boundary collision engine (Fraga Filho et al., section 2 "Algorithm Validation").

Physical reflective boundary conditions: a fluid particle is a rigid sphere of radius :math:`r` that
bounces off the walls by Newton's restitution law, with a coefficient of restitution ``CR`` for the
velocity normal to the wall and a coefficient of friction ``CF`` for the velocity parallel to it. No
ghost particles and no repulsive forces: the walls act only through these collisions.

Geometry (the shapes and their distances are in :mod:`rbcsph.walls.geometry`)
-----------------------------------------------------------------------
- ``planes``: ``(P, 6)`` rows ``[px, py, pz, nx, ny, nz]``, a point ``P`` of the wall plane and its unit
  normal ``n`` pointing into the fluid (build them with :func:`make_planes` or :func:`tank_planes`).
- ``boxes``: ``(B, 6)`` rows ``[xmin, ymin, zmin, xmax, ymax, zmax]``, solid axis-aligned obstacles
  (fluid outside). Either array may have zero rows.
- The *contact plane* of a wall is the wall plane shifted by ``r`` along ``n``: the centre touches it when
  the sphere touches the wall. Signed distance of a point ``X`` to it:
  :math:`d(X) = (X - P)\cdot n - r` (``d >= 0``: the sphere is clear of the wall).
- A box obstacle is avoided by keeping the centre outside the box *expanded by r on every side*. Its
  corners and edges are those of the expanded box (sharp, not rounded): a conservative choice, the centre
  stays at least ``r`` from the solid everywhere (slightly more near edges and corners). Each face of the
  expanded box is a contact plane with the outward normal of that face.

Rules, exactly as implemented (one particle, one time step)
-----------------------------------------------------------
1. The velocity ``V`` is constant during the step; free motion takes the centre along the segment
   ``C0 -> C1 = C0 + V dt`` (the paper's :math:`C_0 \to C_1`, "motion without obstacles").
2. A plane is *crossed* by a segment ``A -> B`` if ``d(A) >= -tol`` and ``d(B) < -tol``, at the parameter
   ``s = d(A) / (d(A) - d(B))`` in ``[0, 1]`` (``tol = 1e-12`` times the length scale of the step
   ``r + |C0|_1 + |C1 - C0|_1``, so that roundoff on a contact plane is neither a crossing nor missed).
   A box is *entered* if the segment passes through the inside of its expanded box (slab method, with
   the same tolerance on the depth); ``s`` is the entry parameter and the entry faces are the faces
   whose slab entry parameter equals it (within the tolerance of rule 3).
   Starts that are already too close to a wall are invalid input (reject them with
   :func:`clearance_violations`; :func:`step_particle` does). The engine still does something safe
   with them: a centre behind a contact plane that moves further behind (``d(B) < d(A) < -tol``)
   counts as crossing it at ``s = 0`` and is put back on the fluid side; likewise a centre that starts
   inside an expanded box (deeper than ``tol``) and moves deeper behind the box's nearest face counts as
   crossing that face alone at ``s = 0``, and otherwise ignores that box for the step. (A long step may
   leave a centre up to its ``tol`` inside; a shorter next step has a smaller ``tol``, so such a start
   is reachable from valid ones, and ignoring the box then let the particle run into it.)
3. The earliest crossing ``s_min`` over all planes and boxes is treated first. All walls (planes and box
   faces) crossed with ``s <= s_min + 1e-9`` (``s`` is a fraction of the current segment) are crossed
   *at the same instant* (an edge or a corner) and are treated together: this counts as
   **one collision**.
4. Each wall of that group applies, in turn (planes in row order, then box faces x, y, z), its rule:

   - *position*: if the current end point ``E`` (initially ``B``) is behind its contact plane,
     ``d(E) < 0``, ``E`` is reflected about the contact plane with its overshoot scaled by ``CR``:
     ``d(E) -> CR * |d(E)|`` on the fluid side, tangential coordinates unchanged
     (:func:`reflect_point`);
   - *velocity*: if the particle moves into the wall, ``V.n < 0``, then
     ``V -> -CR (V.n) n + (1 - CF) (V - (V.n) n)`` (:func:`reflect_velocity`).

   At an edge or corner, friction is therefore applied once per wall of the group: hitting the edge of
   walls x and y scales ``Vz`` by ``(1 - CF)**2`` and ``Vx`` by ``-CR (1 - CF)``. This is what the
   paper's tables require: Table VI step 2 (``Vf = (-1.22, -0.81, -0.81)``, 2 collisions: wall x, then
   the y-z edge) and Table VII step 1 (``Vf = (0.73, 1.09, 1.09)``, 2 collisions: the y-z edge, then
   wall x). For orthogonal walls the order within the group does not matter.
5. The path then continues from the contact point ``X = A + s_min (B - A)`` to the reflected end point
   ``E`` and is checked again against every wall (rule 2), until a segment crosses none. Its end is the
   final position ``Cf`` and the velocity is the final ``Vf``.
6. The number of passes is bounded (``max_passes``, default :data:`MAX_PASSES`); a particle still
   crossing a wall after that is reported (only input that breaks the method does it, e.g. a step
   longer than the domain) and the caller raises :class:`rbcsph.errors.CollisionError`.

With these rules the engine reproduces all nine tables of the paper (``r = 0.01`` m, box of 0.50 m,
``dt = 0.25`` s) to their printed two decimals, collision counts included; see
:mod:`rbcsph.validation.collisions` and ``rbcsph validate collisions``.

Code layout (as fbpic does): scalar maths in small ``@njit`` functions (:func:`signed_distance`,
:func:`reflect_point`, :func:`reflect_velocity`, :func:`particle_step`), one ``prange`` gather loop
over particles (:func:`collide_particles`, called by the SPH solver every step), and Python-level
helpers that validate user input (:func:`clearance_violations`, :func:`step_particle`,
:func:`trace_step`). The wall shapes themselves (distances to planes and boxes, the expanded box, the
builders :func:`~rbcsph.walls.geometry.make_planes`, :func:`~rbcsph.walls.geometry.tank_planes` and
:func:`~rbcsph.walls.geometry.make_boxes`, re-exported here) live in :mod:`rbcsph.walls.geometry`.
"""

from __future__ import annotations

import numpy as np

from rbcsph.errors import CollisionError, InputError
from rbcsph.walls.geometry import (as_planes, box_depth, clearance_mask, make_boxes, make_planes, plane_distance,
                             plane_signed_distance, slab, tank_planes)
from rbcsph.jit import njit, pnjit, prange

__all__ = ["MAX_PASSES", "DIST_RTOL", "SIMULTANEOUS_TOL", "signed_distance", "reflect_point", "reflect_velocity",
           "particle_step", "collide_particle", "collide_particles", "contact_offsets", "clearance_violations",
           "step_particle", "trace_step", "make_planes", "tank_planes", "make_boxes"]

MAX_PASSES = 64
"""Default bound on the number of collision passes for one particle in one step."""

DIST_RTOL = 1e-12
"""Relative tolerance on signed distances (times ``r + |C0|_1 + |C1 - C0|_1`` of the step)."""

SIMULTANEOUS_TOL = 1e-9
"""Walls whose crossing parameters differ by at most this are hit at the same instant (edge, corner)."""

_NO_CROSSING = 2.0  # any value > 1: "this segment does not cross that wall"
_PENDING = -2  # ncoll mark, inside collide_particles only: "this particle needs the full rules"


# --------------------------------------------------------------------------------------------------
# Scalar maths (pure functions of scalars)
# --------------------------------------------------------------------------------------------------
@njit
def signed_distance(x, y, z, px, py, pz, nx, ny, nz, radius):
    """Signed distance of the point ``(x, y, z)`` to the contact plane: ``(X - P).n - r``."""
    return plane_signed_distance(x, y, z, px, py, pz, nx, ny, nz) - radius


@njit
def reflect_point(x, y, z, d, nx, ny, nz, cr):
    """Reflect a point at signed distance ``d`` of a contact plane, scaling its overshoot by ``cr``.

    The normal distance becomes ``-cr * d`` (``cr |d|`` on the fluid side when ``d < 0``); the tangential
    coordinates do not change.
    """
    k = (1.0 + cr) * d
    return x - k * nx, y - k * ny, z - k * nz


@njit
def reflect_velocity(vx, vy, vz, nx, ny, nz, cr, cf):
    """Newton's restitution law with friction: ``V -> -cr (V.n) n + (1 - cf) (V - (V.n) n)``."""
    vn = vx * nx + vy * ny + vz * nz
    keep = 1.0 - cf
    k = (keep + cr) * vn
    return keep * vx - k * nx, keep * vy - k * ny, keep * vz - k * nz


@njit
def _apply_wall(ex, ey, ez, vx, vy, vz, px, py, pz, nx, ny, nz, radius, cr, cf):
    """One wall's rule (rule 4): reflect the end point if behind, the velocity if moving into the wall."""
    d = signed_distance(ex, ey, ez, px, py, pz, nx, ny, nz, radius)
    if d < 0.0:
        ex, ey, ez = reflect_point(ex, ey, ez, d, nx, ny, nz, cr)
    if vx * nx + vy * ny + vz * nz < 0.0:
        vx, vy, vz = reflect_velocity(vx, vy, vz, nx, ny, nz, cr, cf)
    return ex, ey, ez, vx, vy, vz


@njit(inline="always")
def _row_distance(x, y, z, planes, k, radius):
    """:func:`signed_distance` of a point to the contact plane of row ``k`` of ``planes``."""
    return signed_distance(x, y, z, planes[k, 0], planes[k, 1], planes[k, 2], planes[k, 3], planes[k, 4],
                           planes[k, 5], radius)


@njit
def _plane_crossing(ax, ay, az, bx, by, bz, planes, k, radius, tol):
    """Crossing parameter ``s`` in [0, 1] of segment A -> B with contact plane ``k``, else > 1."""
    d1 = _row_distance(bx, by, bz, planes, k, radius)
    if not d1 < -tol:
        return _NO_CROSSING
    d0 = _row_distance(ax, ay, az, planes, k, radius)
    if d0 < -tol and not d1 < d0:  # behind the contact plane from the start and not going further in
        return _NO_CROSSING
    if d0 <= 0.0:
        return 0.0
    return d0 / (d0 - d1)


@njit
def _nearest_face_exit(ax, ay, az, bx, by, bz, lox, loy, loz, hix, hiy, hiz, depth0):
    """A start ``depth0`` inside an expanded box (rule 2): ``(0, tx, ty, tz)`` selecting the nearest face
    if the segment goes deeper behind it (a crossing at ``s = 0``, as for a plane), else no crossing."""
    inf = np.inf
    if ax - lox == depth0:
        if bx > ax:
            return 0.0, 0.0, -inf, -inf
    elif hix - ax == depth0:
        if bx < ax:
            return 0.0, 0.0, -inf, -inf
    elif ay - loy == depth0:
        if by > ay:
            return 0.0, -inf, 0.0, -inf
    elif hiy - ay == depth0:
        if by < ay:
            return 0.0, -inf, 0.0, -inf
    elif az - loz == depth0:
        if bz > az:
            return 0.0, -inf, -inf, 0.0
    elif bz < az:
        return 0.0, -inf, -inf, 0.0
    return _NO_CROSSING, -inf, -inf, -inf


@njit
def _box_entry(ax, ay, az, bx, by, bz, boxes, j, radius, tol):
    """Slab test of segment A -> B against expanded box ``j``.

    Returns ``(t_enter, tx, ty, tz)``: ``t_enter`` (may be slightly negative for a start on a face) is
    > 1 if the segment does not pass through the inside; ``tx, ty, tz`` are the per-axis entry
    parameters (the entry faces are the axes where they equal ``t_enter``).
    """
    lox, loy, loz = boxes[j, 0] - radius, boxes[j, 1] - radius, boxes[j, 2] - radius
    hix, hiy, hiz = boxes[j, 3] + radius, boxes[j, 4] + radius, boxes[j, 5] + radius
    tx, fx = slab(ax, bx, lox, hix)
    ty, fy = slab(ay, by, loy, hiy)
    tz, fz = slab(az, bz, loz, hiz)
    t_in = max(tx, max(ty, tz))
    t_out = min(fx, min(fy, fz))
    if not (t_in < t_out and t_in < 1.0 and t_out > 0.0):
        return _NO_CROSSING, tx, ty, tz
    if t_in < 0.0:  # the start is inside or on the surface
        depth0 = min(min(ax - lox, hix - ax), min(min(ay - loy, hiy - ay), min(az - loz, hiz - az)))
        if depth0 > tol:  # invalid start (inside the expanded box): only its nearest face can act
            return _nearest_face_exit(ax, ay, az, bx, by, bz, lox, loy, loz, hix, hiy, hiz, depth0)
    tm = 0.5 * (max(t_in, 0.0) + min(t_out, 1.0))
    mx, my, mz = ax + tm * (bx - ax), ay + tm * (by - ay), az + tm * (bz - az)
    if not box_depth(mx, my, mz, boxes, j, radius) > tol:  # grazing a face, edge or corner: no entry
        return _NO_CROSSING, tx, ty, tz
    return t_in, tx, ty, tz


@njit
def _apply_box_faces(ex, ey, ez, vx, vy, vz, ax, ay, az, bx, by, bz, boxes, j, t_in, tx, ty, tz,
                     radius, cr, cf):
    """Apply the rule of each entry face of box ``j`` (those with entry parameter ~ ``t_in``)."""
    lim = t_in - SIMULTANEOUS_TOL
    if tx >= lim:
        if bx > ax:  # entered through the xmin face, outward normal -x
            ex, ey, ez, vx, vy, vz = _apply_wall(ex, ey, ez, vx, vy, vz, boxes[j, 0], 0.0, 0.0,
                                                 -1.0, 0.0, 0.0, radius, cr, cf)
        else:
            ex, ey, ez, vx, vy, vz = _apply_wall(ex, ey, ez, vx, vy, vz, boxes[j, 3], 0.0, 0.0,
                                                 1.0, 0.0, 0.0, radius, cr, cf)
    if ty >= lim:
        if by > ay:
            ex, ey, ez, vx, vy, vz = _apply_wall(ex, ey, ez, vx, vy, vz, 0.0, boxes[j, 1], 0.0,
                                                 0.0, -1.0, 0.0, radius, cr, cf)
        else:
            ex, ey, ez, vx, vy, vz = _apply_wall(ex, ey, ez, vx, vy, vz, 0.0, boxes[j, 4], 0.0,
                                                 0.0, 1.0, 0.0, radius, cr, cf)
    if tz >= lim:
        if bz > az:
            ex, ey, ez, vx, vy, vz = _apply_wall(ex, ey, ez, vx, vy, vz, 0.0, 0.0, boxes[j, 2],
                                                 0.0, 0.0, -1.0, radius, cr, cf)
        else:
            ex, ey, ez, vx, vy, vz = _apply_wall(ex, ey, ez, vx, vy, vz, 0.0, 0.0, boxes[j, 5],
                                                 0.0, 0.0, 1.0, radius, cr, cf)
    return ex, ey, ez, vx, vy, vz


@njit
def particle_step(x0, y0, z0, vx, vy, vz, dt, radius, planes, boxes, cr, cf, max_passes, path):
    """One particle, one step: free motion from ``C0`` with velocity ``V``, then the collision rules.

    Returns ``(xf, yf, zf, vxf, vyf, vzf, ncoll)`` with ``ncoll`` the number of collisions (walls hit at
    the same instant count as one), or ``-1`` if the particle still crossed a wall after
    ``max_passes`` passes. If ``path`` has rows (shape ``(max_passes + 2, 3)``), the centre's path is
    written into it: ``path[0] = C0``, ``path[1:ncoll + 1]`` the contact points, ``path[ncoll + 1] = Cf``.
    Pass an empty ``(0, 3)`` array to record nothing (the SPH loop does).
    """
    npl = planes.shape[0]
    nbx = boxes.shape[0]
    record = path.shape[0] >= max_passes + 2
    ax, ay, az = x0, y0, z0
    bx, by, bz = x0 + vx * dt, y0 + vy * dt, z0 + vz * dt
    tol = DIST_RTOL * (radius + abs(x0) + abs(y0) + abs(z0)
                       + abs(bx - x0) + abs(by - y0) + abs(bz - z0))
    if record:
        path[0, 0], path[0, 1], path[0, 2] = x0, y0, z0
    ncoll = 0
    for npass in range(max_passes + 1):
        # earliest crossing of the segment A -> B
        s_min = _NO_CROSSING
        for k in range(npl):
            s = _plane_crossing(ax, ay, az, bx, by, bz, planes, k, radius, tol)
            if s < s_min:
                s_min = s
        for j in range(nbx):
            t_in, tx, ty, tz = _box_entry(ax, ay, az, bx, by, bz, boxes, j, radius, tol)
            t_in = max(t_in, 0.0)
            if t_in < s_min:
                s_min = t_in
        outcome = _pass_outcome(s_min, npass, max_passes)
        if outcome != 0:
            ncoll = -1 if outcome < 0 else ncoll
            break
        # every wall crossed at the same instant applies its rule in turn: one collision
        lim = s_min + SIMULTANEOUS_TOL
        ex, ey, ez = bx, by, bz
        for k in range(npl):
            s = _plane_crossing(ax, ay, az, bx, by, bz, planes, k, radius, tol)
            if s <= lim:
                ex, ey, ez, vx, vy, vz = _apply_wall(
                    ex, ey, ez, vx, vy, vz, planes[k, 0], planes[k, 1], planes[k, 2],
                    planes[k, 3], planes[k, 4], planes[k, 5], radius, cr, cf)
        for j in range(nbx):
            t_in, tx, ty, tz = _box_entry(ax, ay, az, bx, by, bz, boxes, j, radius, tol)
            if max(t_in, 0.0) <= lim:
                ex, ey, ez, vx, vy, vz = _apply_box_faces(
                    ex, ey, ez, vx, vy, vz, ax, ay, az, bx, by, bz, boxes, j, t_in, tx, ty, tz,
                    radius, cr, cf)
        ncoll += 1
        # continue from the contact point to the reflected end point
        ax, ay, az = ax + s_min * (bx - ax), ay + s_min * (by - ay), az + s_min * (bz - az)
        bx, by, bz = ex, ey, ez
        if record:
            path[ncoll, 0], path[ncoll, 1], path[ncoll, 2] = ax, ay, az
    if record:
        last = max_passes + 1 if ncoll < 0 else ncoll + 1
        path[last, 0], path[last, 1], path[last, 2] = bx, by, bz
    return bx, by, bz, vx, vy, vz, ncoll


# --------------------------------------------------------------------------------------------------
# The loop over particles (called by the SPH solver every time step)
# --------------------------------------------------------------------------------------------------
@njit(inline="always")
def _store(pos, vel, ncoll, a, out):
    """Write one particle's step ``out = (xf, yf, zf, vxf, vyf, vzf, ncoll)`` into row ``a``; 1 if it failed
    (``ncoll < 0``: still crossing a wall after ``max_passes``), else 0."""
    pos[a, 0], pos[a, 1], pos[a, 2] = out[0], out[1], out[2]
    vel[a, 0], vel[a, 1], vel[a, 2] = out[3], out[4], out[5]
    ncoll[a] = out[6]
    return 1 if out[6] < 0 else 0


@njit(inline="always")
def _free_path(pos, vel, a, dt):
    """Row ``a``'s start ``C0`` and free end point ``C1 = C0 + V dt``: ``(x0, y0, z0, bx, by, bz)``."""
    x0, y0, z0 = pos[a, 0], pos[a, 1], pos[a, 2]
    return x0, y0, z0, x0 + vel[a, 0] * dt, y0 + vel[a, 1] * dt, z0 + vel[a, 2] * dt


@njit(inline="always")
def _end_behind_a_plane(bx, by, bz, end_planes):
    """True if the end point is not in front of every contact plane (or is NaN): ``end_planes`` (P, 4), rows
    ``[n, P.n + r]`` of the planes where they are at the end of the step."""
    behind = False
    for k in range(end_planes.shape[0]):
        d = bx * end_planes[k, 0] + by * end_planes[k, 1] + bz * end_planes[k, 2] - end_planes[k, 3]
        if not d >= 0.0:
            behind = True
    return behind


@njit(inline="always")
def _move_freely(pos, ncoll, a, bx, by, bz):
    """Row ``a`` moves to its free end point ``C1 = (bx, by, bz)``, no collision (the fast path)."""
    pos[a, 0] = bx
    pos[a, 1] = by
    pos[a, 2] = bz
    ncoll[a] = 0


@njit(inline="always")
def _pass_outcome(s_min, npass, max_passes):
    """After the earliest crossing ``s_min`` of a pass: 1 if the segment crosses no wall (the step is done),
    -1 if it still does after ``max_passes`` passes (the step failed), 0 to apply the rules and go on."""
    if s_min > 1.0:
        return 1
    if npass == max_passes:
        return -1
    return 0


@njit
def _first_failure(ncoll, nbad):
    """-1 if no particle failed (``nbad == 0``), else the smallest index with ``ncoll < 0``."""
    if nbad == 0:
        return -1
    for a in range(ncoll.shape[0]):
        if ncoll[a] < 0:
            return a
    return -1


@njit
def _may_enter_box(ax, ay, az, bx, by, bz, boxes, j, radius):
    """Quick rejection: False if the segment's bounding box misses expanded box ``j``."""
    return not (max(ax, bx) <= boxes[j, 0] - radius or min(ax, bx) >= boxes[j, 3] + radius
                or max(ay, by) <= boxes[j, 1] - radius or min(ay, by) >= boxes[j, 4] + radius
                or max(az, bz) <= boxes[j, 2] - radius or min(az, bz) >= boxes[j, 5] + radius)


@njit(inline="always")
def contact_offsets(planes, radius, offset):
    """``offset[k] = P.n + r`` of every plane row ``k``, so that ``d(X) = X.n - offset[k]`` (the planes of
    :func:`collide_particles`, worked out once a step; the device's :class:`rbcsph.gpu.stages.RestingWalls`
    keeps them)."""
    for k in range(planes.shape[0]):
        offset[k] = (planes[k, 0] * planes[k, 3] + planes[k, 1] * planes[k, 4]
                     + planes[k, 2] * planes[k, 5] + radius)


@njit(inline="always")
def _moves_freely(pos, vel, ncoll, a, dt, radius, planes, offset, boxes):
    """The fast path of row ``a`` (pass 1 of :func:`collide_particles`): if its free end point ``C1`` is in
    front of every contact plane and its path cannot reach any expanded box, it moves to ``C1`` with no
    collision and this is True; else nothing changes and it is False (the particle needs the rules)."""
    x0, y0, z0, bx, by, bz = _free_path(pos, vel, a, dt)
    d_min = np.inf
    for k in range(planes.shape[0]):
        d = bx * planes[k, 3] + by * planes[k, 4] + bz * planes[k, 5] - offset[k]
        if d < d_min:
            d_min = d
    slow = d_min < 0.0  # (NaN positions stay NaN, on either path)
    for j in range(boxes.shape[0]):
        if _may_enter_box(x0, y0, z0, bx, by, bz, boxes, j, radius):
            slow = True
    if slow:
        return False
    _move_freely(pos, ncoll, a, bx, by, bz)
    return True


@njit(inline="always")
def _collide_by_rules(pos, vel, ncoll, a, dt, radius, planes, boxes, cr, cf, max_passes, no_path):
    """Row ``a`` through the collision rules (:func:`particle_step`, pass 2 of :func:`collide_particles`),
    stored; 1 if it failed (``ncoll[a] = -1``), else 0. ``no_path``: an empty ``(0, 3)`` array."""
    return _store(pos, vel, ncoll, a, particle_step(
        pos[a, 0], pos[a, 1], pos[a, 2], vel[a, 0], vel[a, 1], vel[a, 2], dt, radius,
        planes, boxes, cr, cf, max_passes, no_path))


@njit
def collide_particle(a, pos, vel, dt, radius, planes, offset, boxes, cr, cf, max_passes, ncoll, no_path):
    """Row ``a``'s step with the collision rules, as :func:`collide_particles` does it (its two passes for
    this one particle; the body of the device's :func:`rbcsph.gpu.stages.collide`): 1 if it failed, else 0.
    ``offset``: :func:`contact_offsets` of ``planes``."""
    if _moves_freely(pos, vel, ncoll, a, dt, radius, planes, offset, boxes):
        return 0
    return _collide_by_rules(pos, vel, ncoll, a, dt, radius, planes, boxes, cr, cf, max_passes, no_path)


@pnjit
def collide_particles(pos, vel, dt, radius, planes, boxes, cr, cf, max_passes, ncoll):
    """Move all particles one step with the collision rules, in place.

    ``pos`` holds the start positions ``C0`` and ``vel`` the velocities during the step (both
    ``(N, 3)``); they are overwritten with the final positions ``Cf`` and velocities ``Vf``.
    ``ncoll[a]`` (``int32``) receives the number of collisions of particle ``a`` in this step, or ``-1``
    if it reached ``max_passes``. Returns ``-1``, or the smallest index of a particle that reached the
    bound (the caller raises :class:`~rbcsph.errors.CollisionError`). Gather loop: iteration ``a``
    writes only particle ``a``; results do not depend on the number of threads.

    Fast path: a particle whose free end point ``C1`` is in front of every contact plane and whose
    path cannot reach any expanded box simply moves to ``C1`` (the rules give the same, bit for bit);
    the others go through :func:`particle_step`.
    """
    n = pos.shape[0]
    offset = np.empty(planes.shape[0], dtype=np.float64)  # d(X) = X.n - (P.n + r)
    contact_offsets(planes, radius, offset)
    # pass 1, a tight loop: free motion for the particles that cannot hit anything; mark the others
    for a in prange(n):
        if not _moves_freely(pos, vel, ncoll, a, dt, radius, planes, offset, boxes):
            ncoll[a] = _PENDING
    # pass 2: the collision rules for the marked particles
    no_path = np.empty((0, 3), dtype=np.float64)
    nbad = 0
    for a in prange(n):
        if ncoll[a] != _PENDING:
            continue
        nbad += _collide_by_rules(pos, vel, ncoll, a, dt, radius, planes, boxes, cr, cf, max_passes, no_path)
    return _first_failure(ncoll, nbad)


# --------------------------------------------------------------------------------------------------
# Python-level helpers: build and check walls, one particle with validated input
# --------------------------------------------------------------------------------------------------
_as_planes = as_planes  # (the name this module used before rbcsph.walls.geometry)


def clearance_violations(pos, radius: float, planes, boxes=None, tol: float = 1e-12) -> np.ndarray:
    """Indices of centres closer than ``radius`` to a wall (by more than ``tol``, in metres) or inside a
    box obstacle expanded by ``radius``. Use it to reject start positions."""
    p = np.ascontiguousarray(np.atleast_2d(np.asarray(pos, dtype=np.float64)))
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(f"positions need shape (N, 3); got {p.shape}")
    out = np.zeros(p.shape[0], dtype=np.bool_)
    clearance_mask(p, float(radius), as_planes(planes), make_boxes(boxes), float(tol), out)
    return np.flatnonzero(out)


def _check_inputs(c0, v0, dt, radius, cr, cf):
    c = np.asarray(c0, dtype=np.float64).reshape(-1)
    v = np.asarray(v0, dtype=np.float64).reshape(-1)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise InputError(f"the start position must be three finite numbers, got {np.asarray(c0).tolist()}")
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InputError(f"the velocity must be three finite numbers, got {np.asarray(v0).tolist()}")
    if not (np.isfinite(radius) and radius > 0.0):
        raise InputError(f"the radius must be > 0, got {radius!r}")
    if not (np.isfinite(dt) and dt > 0.0):
        raise InputError(f"the time step dt must be > 0, got {dt!r}")
    if not 0.0 <= cr <= 1.0:
        raise InputError(f"the coefficient of restitution CR must be in [0, 1], got {cr!r}")
    if not 0.0 <= cf <= 1.0:
        raise InputError(f"the coefficient of friction CF must be in [0, 1], got {cf!r}")
    return c, v


_START_TOL = 1e-12  # metres: a start this close behind a contact plane is still accepted


def _check_start(c, radius, planes, boxes):
    if not len(clearance_violations(c[None, :], radius, planes, boxes, tol=_START_TOL)):
        return
    where = "(" + ", ".join(f"{x:g}" for x in c) + ")"
    for k, row in enumerate(planes):
        gap = float(plane_distance(c[0], c[1], c[2], planes, k))
        if gap - radius < -_START_TOL:
            side = "behind (outside the domain)" if gap < 0.0 else f"at {gap:g} from"
            raise InputError(f"the start position {where} is {side} wall {k} (point {row[:3].tolist()}, "
                             f"normal {row[3:].tolist()}): it must be at least the radius {radius:g} "
                             "inside the domain")
    for j, row in enumerate(boxes):
        if box_depth(c[0], c[1], c[2], boxes, j, radius) > _START_TOL:
            raise InputError(f"the start position {where} is closer than the radius {radius:g} to box "
                             f"obstacle {j} {row.tolist()} (or inside it)")


def step_particle(c0, v0, dt: float, radius: float, planes, boxes=None, cr: float = 1.0,
                  cf: float = 0.0, max_passes: int = MAX_PASSES):
    """One particle, one step, with validated input, through :func:`collide_particles` (the SPH engine).

    Returns ``(c1, cf_pos, vf, ncollisions)``: the free-motion end point ``C1 = C0 + V dt``, the final
    position ``Cf``, the final velocity ``Vf`` (arrays of 3) and the number of collisions. Raises
    :class:`InputError` for bad input and :class:`CollisionError` if the pass bound is reached.
    """
    dt, radius, cr, cf = float(dt), float(radius), float(cr), float(cf)
    c, v = _check_inputs(c0, v0, dt, radius, cr, cf)
    pl, bx = as_planes(planes), make_boxes(boxes)
    _check_start(c, radius, pl, bx)
    pos = c.reshape(1, 3).copy()
    vel = v.reshape(1, 3).copy()
    ncoll = np.zeros(1, dtype=np.int32)
    bad = collide_particles(pos, vel, dt, radius, pl, bx, cr, cf, int(max_passes), ncoll)
    if bad >= 0:
        raise CollisionError(f"particle {bad}: still crossing a wall after {max_passes} collision passes "
                             "in one step (is the step longer than the domain?)")
    return c + v * dt, pos[0].copy(), vel[0].copy(), int(ncoll[0])


def trace_step(c0, v0, dt: float, radius: float, planes, boxes=None, cr: float = 1.0,
               cf: float = 0.0, max_passes: int = MAX_PASSES):
    """Like :func:`step_particle` but returns the centre's path: ``(path, vf, ncollisions)`` with
    ``path`` of shape ``(ncollisions + 2, 3)``: ``C0``, the contact points, ``Cf`` (for figures)."""
    dt, radius, cr, cf = float(dt), float(radius), float(cr), float(cf)
    c, v = _check_inputs(c0, v0, dt, radius, cr, cf)
    pl, bx = as_planes(planes), make_boxes(boxes)
    _check_start(c, radius, pl, bx)
    path = np.zeros((int(max_passes) + 2, 3))
    out = particle_step(c[0], c[1], c[2], v[0], v[1], v[2], dt, radius, pl, bx, cr, cf,
                        int(max_passes), path)
    n = out[6]
    if n < 0:
        raise CollisionError(f"particle 0: still crossing a wall after {max_passes} collision passes")
    return path[: n + 2].copy(), np.array(out[3:6]), int(n)
