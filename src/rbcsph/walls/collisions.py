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
           "particle_step", "collide_particles", "clearance_violations", "step_particle", "trace_step",
           "make_planes", "tank_planes", "make_boxes", "particle_step_moving", "collide_moving",
           "collide_moving_walls", "FRAME_COLUMNS", "particle_step_rotating", "collide_rotating",
           "collide_rotating_walls", "still_frames", "trace_rotating_step"]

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


@njit
def _plane_crossing(ax, ay, az, bx, by, bz, planes, k, radius, tol):
    """Crossing parameter ``s`` in [0, 1] of segment A -> B with contact plane ``k``, else > 1."""
    px, py, pz = planes[k, 0], planes[k, 1], planes[k, 2]
    nx, ny, nz = planes[k, 3], planes[k, 4], planes[k, 5]
    d1 = signed_distance(bx, by, bz, px, py, pz, nx, ny, nz, radius)
    if not d1 < -tol:
        return _NO_CROSSING
    d0 = signed_distance(ax, ay, az, px, py, pz, nx, ny, nz, radius)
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
        if s_min > 1.0:
            break
        if npass == max_passes:
            ncoll = -1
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
@njit
def _may_enter_box(ax, ay, az, bx, by, bz, boxes, j, radius):
    """Quick rejection: False if the segment's bounding box misses expanded box ``j``."""
    return not (max(ax, bx) <= boxes[j, 0] - radius or min(ax, bx) >= boxes[j, 3] + radius
                or max(ay, by) <= boxes[j, 1] - radius or min(ay, by) >= boxes[j, 4] + radius
                or max(az, bz) <= boxes[j, 2] - radius or min(az, bz) >= boxes[j, 5] + radius)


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
    npl = planes.shape[0]
    nbx = boxes.shape[0]
    offset = np.empty(npl, dtype=np.float64)  # d(X) = X.n - (P.n + r)
    for k in range(npl):
        offset[k] = (planes[k, 0] * planes[k, 3] + planes[k, 1] * planes[k, 4]
                     + planes[k, 2] * planes[k, 5] + radius)
    # pass 1, a tight loop: free motion for the particles that cannot hit anything; mark the others
    for a in prange(n):
        x0, y0, z0 = pos[a, 0], pos[a, 1], pos[a, 2]
        bx, by, bz = x0 + vel[a, 0] * dt, y0 + vel[a, 1] * dt, z0 + vel[a, 2] * dt
        d_min = np.inf
        for k in range(npl):
            d = bx * planes[k, 3] + by * planes[k, 4] + bz * planes[k, 5] - offset[k]
            if d < d_min:
                d_min = d
        slow = d_min < 0.0  # (NaN positions stay NaN, on either path)
        for j in range(nbx):
            if _may_enter_box(x0, y0, z0, bx, by, bz, boxes, j, radius):
                slow = True
        if slow:
            ncoll[a] = _PENDING
        else:
            pos[a, 0] = bx
            pos[a, 1] = by
            pos[a, 2] = bz
            ncoll[a] = 0
    # pass 2: the collision rules for the marked particles
    no_path = np.empty((0, 3), dtype=np.float64)
    nbad = 0
    for a in prange(n):
        if ncoll[a] != _PENDING:
            continue
        xf, yf, zf, vxf, vyf, vzf, c = particle_step(
            pos[a, 0], pos[a, 1], pos[a, 2], vel[a, 0], vel[a, 1], vel[a, 2], dt, radius,
            planes, boxes, cr, cf, max_passes, no_path)
        pos[a, 0] = xf
        pos[a, 1] = yf
        pos[a, 2] = zf
        vel[a, 0] = vxf
        vel[a, 1] = vyf
        vel[a, 2] = vzf
        ncoll[a] = c
        if c < 0:
            nbad += 1
    if nbad == 0:
        return -1
    for a in range(n):
        if ncoll[a] < 0:
            return a
    return -1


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


# --------------------------------------------------------------------------------------------------
# Moving walls (translation over the step): contact and response in each wall's frame
# --------------------------------------------------------------------------------------------------
# Each wall (a plane, a box) is given at the start of the step and with its displacement ``D`` over the
# step; it moves at the constant velocity ``W = D / dt`` during the step (the engine's wall path is a
# straight line in time, as the particle's). The current segment A -> B of the path runs from the time
# fraction ``tau`` of the step (A) to its end (B); in the frame of a wall it is A - tau D -> B - D, with the
# wall at its start position, and both are parametrised by the same s in [0, 1]. So the rules of the module
# docstring apply unchanged in each wall's frame: the crossing test (rule 2) on the relative segment, the
# position rule (4) on the end point in the wall's frame at the end of the step (E - D), the velocity rule
# (4) on the relative velocity V - W. The contact point X = A + s (B - A) is at the time fraction
# tau + s (1 - tau). With D = 0 this is the engine of the walls at rest (up to the sign of a zero), but that
# engine is kept as it is (collide_particles) and runs whenever no wall moves.
@njit
def _apply_moving_wall(ex, ey, ez, vx, vy, vz, px, py, pz, nx, ny, nz, sx, sy, sz, dt, radius, cr, cf):
    """Rule 4 in the frame of a wall displaced by ``(sx, sy, sz)`` over the step (velocity ``S / dt``)."""
    wx, wy, wz = sx / dt, sy / dt, sz / dt
    ex, ey, ez, vx, vy, vz = _apply_wall(ex - sx, ey - sy, ez - sz, vx - wx, vy - wy, vz - wz,
                                         px, py, pz, nx, ny, nz, radius, cr, cf)
    return ex + sx, ey + sy, ez + sz, vx + wx, vy + wy, vz + wz


@njit
def particle_step_moving(x0, y0, z0, vx, vy, vz, dt, radius, planes, boxes, plane_shift, box_shift,
                         cr, cf, max_passes):
    """:func:`particle_step` with walls that translate over the step: plane ``k`` (at the start of the step
    in ``planes``) moves by ``plane_shift[k]``, box ``j`` by ``box_shift[j]``. Returns
    ``(xf, yf, zf, vxf, vyf, vzf, ncoll)``; the final position is checked against the walls at the end of
    the step."""
    npl = planes.shape[0]
    nbx = boxes.shape[0]
    ax, ay, az = x0, y0, z0
    bx, by, bz = x0 + vx * dt, y0 + vy * dt, z0 + vz * dt
    tol = DIST_RTOL * (radius + abs(x0) + abs(y0) + abs(z0)
                       + abs(bx - x0) + abs(by - y0) + abs(bz - z0))
    tau = 0.0  # time fraction of the step at A
    ncoll = 0
    for npass in range(max_passes + 1):
        s_min = _NO_CROSSING
        for k in range(npl):
            sx, sy, sz = plane_shift[k, 0], plane_shift[k, 1], plane_shift[k, 2]
            s = _plane_crossing(ax - tau * sx, ay - tau * sy, az - tau * sz, bx - sx, by - sy, bz - sz,
                                planes, k, radius, tol)
            if s < s_min:
                s_min = s
        for j in range(nbx):
            sx, sy, sz = box_shift[j, 0], box_shift[j, 1], box_shift[j, 2]
            t_in, tx, ty, tz = _box_entry(ax - tau * sx, ay - tau * sy, az - tau * sz, bx - sx, by - sy,
                                          bz - sz, boxes, j, radius, tol)
            t_in = max(t_in, 0.0)
            if t_in < s_min:
                s_min = t_in
        if s_min > 1.0:
            break
        if npass == max_passes:
            ncoll = -1
            break
        lim = s_min + SIMULTANEOUS_TOL
        ex, ey, ez = bx, by, bz
        for k in range(npl):
            sx, sy, sz = plane_shift[k, 0], plane_shift[k, 1], plane_shift[k, 2]
            s = _plane_crossing(ax - tau * sx, ay - tau * sy, az - tau * sz, bx - sx, by - sy, bz - sz,
                                planes, k, radius, tol)
            if s <= lim:
                ex, ey, ez, vx, vy, vz = _apply_moving_wall(
                    ex, ey, ez, vx, vy, vz, planes[k, 0], planes[k, 1], planes[k, 2],
                    planes[k, 3], planes[k, 4], planes[k, 5], sx, sy, sz, dt, radius, cr, cf)
        for j in range(nbx):
            sx, sy, sz = box_shift[j, 0], box_shift[j, 1], box_shift[j, 2]
            rax, ray, raz = ax - tau * sx, ay - tau * sy, az - tau * sz
            rbx, rby, rbz = bx - sx, by - sy, bz - sz
            t_in, tx, ty, tz = _box_entry(rax, ray, raz, rbx, rby, rbz, boxes, j, radius, tol)
            if max(t_in, 0.0) <= lim:
                wx, wy, wz = sx / dt, sy / dt, sz / dt
                ex, ey, ez, vx, vy, vz = _apply_box_faces(
                    ex - sx, ey - sy, ez - sz, vx - wx, vy - wy, vz - wz, rax, ray, raz, rbx, rby, rbz,
                    boxes, j, t_in, tx, ty, tz, radius, cr, cf)
                ex, ey, ez, vx, vy, vz = ex + sx, ey + sy, ez + sz, vx + wx, vy + wy, vz + wz
        ncoll += 1
        ax, ay, az = ax + s_min * (bx - ax), ay + s_min * (by - ay), az + s_min * (bz - az)
        tau = tau + s_min * (1.0 - tau)
        bx, by, bz = ex, ey, ez
    return bx, by, bz, vx, vy, vz, ncoll


@pnjit
def collide_moving(pos, vel, dt, radius, planes, boxes, plane_shift, box_shift, cr, cf, max_passes, ncoll):
    """:func:`collide_particles` with walls that translate over the step (:func:`particle_step_moving`):
    ``planes``, ``boxes`` at the start of the step, ``plane_shift`` ``(P, 3)`` and ``box_shift`` ``(B, 3)``
    their displacements over it. Same outputs and return value; gather loop, one pass: a particle whose
    free end point is in front of every plane at the end of the step and whose path relative to each box
    misses it moves freely."""
    n = pos.shape[0]
    npl = planes.shape[0]
    nbx = boxes.shape[0]
    offset = np.empty(npl, dtype=np.float64)  # d(X) = X.n - (P_end.n + r)
    for k in range(npl):
        offset[k] = ((planes[k, 0] + plane_shift[k, 0]) * planes[k, 3]
                     + (planes[k, 1] + plane_shift[k, 1]) * planes[k, 4]
                     + (planes[k, 2] + plane_shift[k, 2]) * planes[k, 5] + radius)
    nbad = 0
    for a in prange(n):
        x0, y0, z0 = pos[a, 0], pos[a, 1], pos[a, 2]
        bx, by, bz = x0 + vel[a, 0] * dt, y0 + vel[a, 1] * dt, z0 + vel[a, 2] * dt
        slow = False
        for k in range(npl):
            d = bx * planes[k, 3] + by * planes[k, 4] + bz * planes[k, 5] - offset[k]
            if not d >= 0.0:
                slow = True
        for j in range(nbx):
            if _may_enter_box(x0, y0, z0, bx - box_shift[j, 0], by - box_shift[j, 1], bz - box_shift[j, 2],
                              boxes, j, radius):
                slow = True
        if not slow:
            pos[a, 0] = bx
            pos[a, 1] = by
            pos[a, 2] = bz
            ncoll[a] = 0
            continue
        xf, yf, zf, vxf, vyf, vzf, c = particle_step_moving(
            x0, y0, z0, vel[a, 0], vel[a, 1], vel[a, 2], dt, radius, planes, boxes, plane_shift, box_shift,
            cr, cf, max_passes)
        pos[a, 0] = xf
        pos[a, 1] = yf
        pos[a, 2] = zf
        vel[a, 0] = vxf
        vel[a, 1] = vyf
        vel[a, 2] = vzf
        ncoll[a] = c
        if c < 0:
            nbad += 1
    if nbad == 0:
        return -1
    for a in range(n):
        if ncoll[a] < 0:
            return a
    return -1


def collide_moving_walls(pos, vel, dt: float, radius: float, planes0, planes1, boxes0, boxes1, cr: float,
                         cf: float, max_passes: int, ncoll, rotation=None) -> int:
    """Move all particles one step (in place, as :func:`collide_particles`) with walls that move from
    ``planes0``, ``boxes0`` at the start of the step to ``planes1``, ``boxes1`` at its end.

    Translation: every normal unchanged (boxes stay axis-aligned); each wall moves at the constant velocity
    of its displacement over the step (:func:`collide_moving`).

    Rotation (the tank alone, no obstacles and extra planes: :func:`rbcsph.walls.motion.check_motion_support`):
    ``rotation = (pose0, pose1)``, the tank's :class:`~rbcsph.walls.motion.Pose` at the start and end of the step,
    ``planes0`` then being the tank's reference planes (the case file's). The step is taken in the tank's
    own frame: the start ``C0`` is carried into it by the pose at the start, the free end ``C1 = C0 + V dt``
    by the pose at the end, the particle runs the straight segment between them there (with its velocity
    relative to the tank's frame, ``(C1' - C0') / dt``) against the tank at rest (:func:`collide_particles`),
    and the final position is carried back by the pose at the end; the velocity change of the collisions,
    turned to the lab by the end pose, is added to ``V``. So the final centre is inside the tank at the end
    of the step, exactly as in the engine at rest, and with CR = 1, CF = 0 the collisions keep the speed
    relative to the tank's frame.
    """
    if rotation is None:
        shift_p = np.ascontiguousarray(planes1[:, :3] - planes0[:, :3])
        shift_b = np.ascontiguousarray(boxes1[:, :3] - boxes0[:, :3])
        return collide_moving(pos, vel, dt, radius, planes0, boxes0, shift_p, shift_b, cr, cf, max_passes, ncoll)
    pose0, pose1 = rotation
    c0 = pose0.centre
    start = (pos - pose0.origin) @ pose0.rotation + c0         # R0^T (C0 - o0) + c
    end = (pos + vel * dt - pose1.origin) @ pose1.rotation + c0  # R1^T (C1 - o1) + c
    rel = (end - start) / dt
    body_pos = np.ascontiguousarray(start)
    body_vel = rel.copy()  # (a copy: the engine overwrites it, rel is needed for the change)
    bad = collide_particles(body_pos, body_vel, dt, radius, planes0, boxes0, cr, cf, max_passes, ncoll)
    hit = ncoll != 0
    pos[:] = pos + vel * dt
    if np.any(hit):
        pos[hit] = (body_pos[hit] - c0) @ pose1.rotation.T + pose1.origin
        vel[hit] += (body_vel[hit] - rel[hit]) @ pose1.rotation.T
    return bad


# --------------------------------------------------------------------------------------------------
# Rotating walls: each wall (plane, box) with its own rigid motion, translation and rotation, over the step
# --------------------------------------------------------------------------------------------------
# A wall w is given by its *reference* shape (the case file's: a plane's point and normal, a box axis-aligned)
# and, for the step, a *frame row* (FRAME_COLUMNS numbers: ``[c(3), k(3), o0(3), do(3), theta0, dtheta]``):
# over the step the wall's pose is the translation of its axis point ``o(tau) = o0 + tau do`` and the angle
# ``theta(tau) = theta0 + tau dtheta`` about the fixed unit axis ``k`` (a screw motion, linear in the time
# fraction ``tau`` of the step, as the translating engine's straight wall path), so that a lab point ``x`` is
# at the reference point ``F_tau(x) = c + R(theta(tau))^T (x - o(tau))`` of the wall (``R`` Rodrigues'), and
# the wall's velocity at a lab point is ``W(x) = do/dt + (dtheta/dt) k x (x - o(tau))``.
#
# The rules of the module docstring are applied in each wall's own frame, where it is at rest (a box axis-
# aligned): the current segment A -> B of the lab path (A at the time fraction tau, B at the end of the step)
# is, for wall w, the straight segment F_tau(A) -> F_1(B) between its exact ends (the path relative to a
# turning wall is in truth slightly curved; the chord between the exact ends is the engine's model of it, as
# the straight C0 -> C1 is for walls at rest); its crossing parameter s gives the contact time
# tau + s (1 - tau). The contact point X is the point of the chord of the first wall hit, carried back to the
# lab by that wall's frame at the contact time (so X is on that wall's contact surface at that instant). Each
# wall of the group then applies rule 4 in its own frame: the position rule on the end point carried by the
# frame at the end of the step, F_1(E); the velocity rule on the velocity relative to the wall at the
# contact point, R(theta_c)^T (V - W(X)), turned back by R(theta_c) and W(X) added. So with CR = 1, CF = 0 a
# collision keeps the speed relative to the wall at the contact point, |V - W(X)|.
#
# The end of the step is exact: a crossing is any segment whose end is behind a contact plane (``d(F_1(B)) <
# -tol``, even from a start behind it, which the curved relative path may give near a turning wall), or
# inside an expanded box (then pushed out through the face nearest to it if the slab test finds no entry); so
# the final centre is in front of every plane and outside every box where the walls are at the end of the
# step, as in the engine at rest. For walls that only translate, this is the engine of collide_moving up to
# round-off (which is kept for them: it runs whenever no wall rotates).
FRAME_COLUMNS = 14


@njit
def _rotate(vx, vy, vz, kx, ky, kz, angle):
    """Rodrigues: ``R(angle) v = v cos + (k x v) sin + k (k.v)(1 - cos)`` about the unit axis ``k``."""
    if angle == 0.0:
        return vx, vy, vz
    c, s = np.cos(angle), np.sin(angle)
    kv = (kx * vx + ky * vy + kz * vz) * (1.0 - c)
    return (vx * c + (ky * vz - kz * vy) * s + kx * kv, vy * c + (kz * vx - kx * vz) * s + ky * kv,
            vz * c + (kx * vy - ky * vx) * s + kz * kv)


@njit
def _to_wall_frame(x, y, z, frames, w, tau):
    """``F_tau(x) = c + R(theta0 + tau dtheta)^T (x - o0 - tau do)``: a lab point in wall ``w``'s frame."""
    rx, ry, rz = _rotate(x - (frames[w, 6] + tau * frames[w, 9]), y - (frames[w, 7] + tau * frames[w, 10]),
                         z - (frames[w, 8] + tau * frames[w, 11]), frames[w, 3], frames[w, 4], frames[w, 5],
                         -(frames[w, 12] + tau * frames[w, 13]))
    return frames[w, 0] + rx, frames[w, 1] + ry, frames[w, 2] + rz


@njit
def _from_wall_frame(x, y, z, frames, w, tau):
    """The inverse of :func:`_to_wall_frame`: ``o(tau) + R(theta(tau)) (x - c)``."""
    rx, ry, rz = _rotate(x - frames[w, 0], y - frames[w, 1], z - frames[w, 2], frames[w, 3], frames[w, 4],
                         frames[w, 5], frames[w, 12] + tau * frames[w, 13])
    return (frames[w, 6] + tau * frames[w, 9] + rx, frames[w, 7] + tau * frames[w, 10] + ry,
            frames[w, 8] + tau * frames[w, 11] + rz)


@njit
def _wall_velocity(x, y, z, frames, w, tau, dt):
    """Velocity of wall ``w``'s rigid motion at the lab point ``x`` at ``tau``:
    ``W = do/dt + (dtheta/dt) k x (x - o(tau))``."""
    om = frames[w, 13] / dt
    kx, ky, kz = om * frames[w, 3], om * frames[w, 4], om * frames[w, 5]
    rx, ry, rz = x - (frames[w, 6] + tau * frames[w, 9]), y - (frames[w, 7] + tau * frames[w, 10]), \
        z - (frames[w, 8] + tau * frames[w, 11])
    return (frames[w, 9] / dt + ky * rz - kz * ry, frames[w, 10] / dt + kz * rx - kx * rz,
            frames[w, 11] / dt + kx * ry - ky * rx)


@njit
def _plane_crossing_end(ax, ay, az, bx, by, bz, planes, k, radius, tol):
    """Crossing parameter of the segment A -> B (in the plane's frame) with contact plane ``k``: any end
    behind it (``d(B) < -tol``) crosses, at ``s = 0`` from a start on or behind it; else > 1."""
    px, py, pz = planes[k, 0], planes[k, 1], planes[k, 2]
    nx, ny, nz = planes[k, 3], planes[k, 4], planes[k, 5]
    d1 = signed_distance(bx, by, bz, px, py, pz, nx, ny, nz, radius)
    if not d1 < -tol:
        return _NO_CROSSING
    d0 = signed_distance(ax, ay, az, px, py, pz, nx, ny, nz, radius)
    if d0 <= 0.0:
        return 0.0
    return d0 / (d0 - d1)


@njit
def _box_entry_end(ax, ay, az, bx, by, bz, boxes, j, radius, tol):
    """:func:`_box_entry` (in the box's frame), and an end inside the expanded box deeper than ``tol`` that
    the slab test lets through (a start inside it) counts as a crossing at ``s = 0`` (``forced``: the end
    is pushed out through its nearest face, :func:`_push_out_of_box`). ``(t_in, tx, ty, tz, forced)``."""
    t_in, tx, ty, tz = _box_entry(ax, ay, az, bx, by, bz, boxes, j, radius, tol)
    if t_in > 1.0 and box_depth(bx, by, bz, boxes, j, radius) > tol:
        return 0.0, tx, ty, tz, True
    return t_in, tx, ty, tz, False


@njit
def _push_out_of_box(ex, ey, ez, vx, vy, vz, boxes, j, radius, cr, cf):
    """Rule 4 with the face of expanded box ``j`` nearest to the end point ``E`` inside it."""
    lox, loy, loz = boxes[j, 0] - radius, boxes[j, 1] - radius, boxes[j, 2] - radius
    hix, hiy, hiz = boxes[j, 3] + radius, boxes[j, 4] + radius, boxes[j, 5] + radius
    depth = box_depth(ex, ey, ez, boxes, j, radius)
    if ex - lox == depth:
        return _apply_wall(ex, ey, ez, vx, vy, vz, boxes[j, 0], 0.0, 0.0, -1.0, 0.0, 0.0, radius, cr, cf)
    if hix - ex == depth:
        return _apply_wall(ex, ey, ez, vx, vy, vz, boxes[j, 3], 0.0, 0.0, 1.0, 0.0, 0.0, radius, cr, cf)
    if ey - loy == depth:
        return _apply_wall(ex, ey, ez, vx, vy, vz, 0.0, boxes[j, 1], 0.0, 0.0, -1.0, 0.0, radius, cr, cf)
    if hiy - ey == depth:
        return _apply_wall(ex, ey, ez, vx, vy, vz, 0.0, boxes[j, 4], 0.0, 0.0, 1.0, 0.0, radius, cr, cf)
    if ez - loz == depth:
        return _apply_wall(ex, ey, ez, vx, vy, vz, 0.0, 0.0, boxes[j, 2], 0.0, 0.0, -1.0, radius, cr, cf)
    return _apply_wall(ex, ey, ez, vx, vy, vz, 0.0, 0.0, boxes[j, 5], 0.0, 0.0, 1.0, radius, cr, cf)


@njit
def particle_step_rotating(x0, y0, z0, vx, vy, vz, dt, radius, planes, plane_frames, boxes, box_frames,
                           cr, cf, max_passes, trace):
    """:func:`particle_step` with walls that translate and rotate over the step, each in its own frame (the
    model above): ``planes``, ``boxes`` the reference shapes, ``plane_frames`` ``(P, FRAME_COLUMNS)`` and
    ``box_frames`` ``(B, FRAME_COLUMNS)`` their motion over the step. Returns
    ``(xf, yf, zf, vxf, vyf, vzf, ncoll)``. If ``trace`` has ``max_passes`` rows (10 columns), row ``i``
    receives collision ``i``: the contact point X (3), the contact time fraction, the velocity before (3)
    and after (3); pass a ``(0, 10)`` array to record nothing."""
    npl = planes.shape[0]
    nbx = boxes.shape[0]
    record = trace.shape[0] >= max_passes
    ax, ay, az = x0, y0, z0
    bx, by, bz = x0 + vx * dt, y0 + vy * dt, z0 + vz * dt
    tol = DIST_RTOL * (radius + abs(x0) + abs(y0) + abs(z0)
                       + abs(bx - x0) + abs(by - y0) + abs(bz - z0))
    tau = 0.0
    ncoll = 0
    for npass in range(max_passes + 1):
        s_min = _NO_CROSSING
        first_box = False
        first = -1
        for k in range(npl):
            pax, pay, paz = _to_wall_frame(ax, ay, az, plane_frames, k, tau)
            pbx, pby, pbz = _to_wall_frame(bx, by, bz, plane_frames, k, 1.0)
            s = _plane_crossing_end(pax, pay, paz, pbx, pby, pbz, planes, k, radius, tol)
            if s < s_min:
                s_min, first, first_box = s, k, False
        for j in range(nbx):
            qax, qay, qaz = _to_wall_frame(ax, ay, az, box_frames, j, tau)
            qbx, qby, qbz = _to_wall_frame(bx, by, bz, box_frames, j, 1.0)
            t_in, tx, ty, tz, forced = _box_entry_end(qax, qay, qaz, qbx, qby, qbz, boxes, j, radius, tol)
            t_in = max(t_in, 0.0)
            if t_in < s_min:
                s_min, first, first_box = t_in, j, True
        if s_min > 1.0:
            break
        if npass == max_passes:
            ncoll = -1
            break
        lim = s_min + SIMULTANEOUS_TOL
        tc = tau + s_min * (1.0 - tau)
        # the contact point: on the chord of the first wall hit, carried back to the lab at the contact time
        frames = box_frames if first_box else plane_frames
        fax, fay, faz = _to_wall_frame(ax, ay, az, frames, first, tau)
        fbx, fby, fbz = _to_wall_frame(bx, by, bz, frames, first, 1.0)
        cx, cy, cz = _from_wall_frame(fax + s_min * (fbx - fax), fay + s_min * (fby - fay),
                                      faz + s_min * (fbz - faz), frames, first, tc)
        v0x, v0y, v0z = vx, vy, vz
        ex, ey, ez = bx, by, bz
        for k in range(npl):
            pax, pay, paz = _to_wall_frame(ax, ay, az, plane_frames, k, tau)
            pbx, pby, pbz = _to_wall_frame(bx, by, bz, plane_frames, k, 1.0)
            s = _plane_crossing_end(pax, pay, paz, pbx, pby, pbz, planes, k, radius, tol)
            if s <= lim:
                wx, wy, wz = _wall_velocity(cx, cy, cz, plane_frames, k, tc, dt)
                kx, ky, kz = plane_frames[k, 3], plane_frames[k, 4], plane_frames[k, 5]
                th = plane_frames[k, 12] + tc * plane_frames[k, 13]
                ux, uy, uz = _rotate(vx - wx, vy - wy, vz - wz, kx, ky, kz, -th)
                fex, fey, fez = _to_wall_frame(ex, ey, ez, plane_frames, k, 1.0)
                fex, fey, fez, ux, uy, uz = _apply_wall(fex, fey, fez, ux, uy, uz, planes[k, 0], planes[k, 1],
                                                        planes[k, 2], planes[k, 3], planes[k, 4], planes[k, 5],
                                                        radius, cr, cf)
                ex, ey, ez = _from_wall_frame(fex, fey, fez, plane_frames, k, 1.0)
                ux, uy, uz = _rotate(ux, uy, uz, kx, ky, kz, th)
                vx, vy, vz = wx + ux, wy + uy, wz + uz
        for j in range(nbx):
            qax, qay, qaz = _to_wall_frame(ax, ay, az, box_frames, j, tau)
            qbx, qby, qbz = _to_wall_frame(bx, by, bz, box_frames, j, 1.0)
            t_in, tx, ty, tz, forced = _box_entry_end(qax, qay, qaz, qbx, qby, qbz, boxes, j, radius, tol)
            if max(t_in, 0.0) <= lim:
                wx, wy, wz = _wall_velocity(cx, cy, cz, box_frames, j, tc, dt)
                kx, ky, kz = box_frames[j, 3], box_frames[j, 4], box_frames[j, 5]
                th = box_frames[j, 12] + tc * box_frames[j, 13]
                ux, uy, uz = _rotate(vx - wx, vy - wy, vz - wz, kx, ky, kz, -th)
                fex, fey, fez = _to_wall_frame(ex, ey, ez, box_frames, j, 1.0)
                if forced:
                    fex, fey, fez, ux, uy, uz = _push_out_of_box(fex, fey, fez, ux, uy, uz, boxes, j, radius,
                                                                 cr, cf)
                else:
                    fex, fey, fez, ux, uy, uz = _apply_box_faces(fex, fey, fez, ux, uy, uz, qax, qay, qaz, qbx,
                                                                 qby, qbz, boxes, j, t_in, tx, ty, tz, radius,
                                                                 cr, cf)
                ex, ey, ez = _from_wall_frame(fex, fey, fez, box_frames, j, 1.0)
                ux, uy, uz = _rotate(ux, uy, uz, kx, ky, kz, th)
                vx, vy, vz = wx + ux, wy + uy, wz + uz
        if record:
            trace[ncoll, 0], trace[ncoll, 1], trace[ncoll, 2], trace[ncoll, 3] = cx, cy, cz, tc
            trace[ncoll, 4], trace[ncoll, 5], trace[ncoll, 6] = v0x, v0y, v0z
            trace[ncoll, 7], trace[ncoll, 8], trace[ncoll, 9] = vx, vy, vz
        ncoll += 1
        ax, ay, az = cx, cy, cz
        tau = tc
        bx, by, bz = ex, ey, ez
    return bx, by, bz, vx, vy, vz, ncoll


@njit
def _affine_frames(frames, tau):
    """``(W, 12)``: wall ``w``'s frame at ``tau`` as an affine map, ``F(x) = M x + b``, rows
    ``[M (row-major, 9), b (3)]`` (for the fast path of :func:`collide_rotating`)."""
    out = np.empty((frames.shape[0], 12))
    for w in range(frames.shape[0]):
        bx, by, bz = _to_wall_frame(0.0, 0.0, 0.0, frames, w, tau)
        for i in range(3):
            ex = 1.0 if i == 0 else 0.0
            ey = 1.0 if i == 1 else 0.0
            ez = 1.0 if i == 2 else 0.0
            fx, fy, fz = _to_wall_frame(ex, ey, ez, frames, w, tau)
            out[w, i] = fx - bx
            out[w, 3 + i] = fy - by
            out[w, 6 + i] = fz - bz
        out[w, 9], out[w, 10], out[w, 11] = bx, by, bz
    return out


@njit
def _affine(m, w, x, y, z):
    return (m[w, 0] * x + m[w, 1] * y + m[w, 2] * z + m[w, 9], m[w, 3] * x + m[w, 4] * y + m[w, 5] * z + m[w, 10],
            m[w, 6] * x + m[w, 7] * y + m[w, 8] * z + m[w, 11])


@pnjit
def collide_rotating(pos, vel, dt, radius, planes, plane_frames, boxes, box_frames, cr, cf, max_passes, ncoll):
    """:func:`collide_particles` with walls that translate and rotate over the step
    (:func:`particle_step_rotating`): ``planes``, ``boxes`` the reference shapes, ``plane_frames``,
    ``box_frames`` their motion over the step. Same outputs and return value; gather loop, one pass: a
    particle whose free end is in front of every plane where it is at the end of the step, and whose path
    relative to each box (:func:`_affine_frames`) cannot reach it, moves freely (the rules give the same)."""
    n = pos.shape[0]
    npl = planes.shape[0]
    nbx = boxes.shape[0]
    end_planes = np.empty((npl, 4))  # the contact planes at the end of the step: d(X) = X.n - offset
    for k in range(npl):
        px, py, pz = _from_wall_frame(planes[k, 0], planes[k, 1], planes[k, 2], plane_frames, k, 1.0)
        nx, ny, nz = _rotate(planes[k, 3], planes[k, 4], planes[k, 5], plane_frames[k, 3], plane_frames[k, 4],
                             plane_frames[k, 5], plane_frames[k, 12] + plane_frames[k, 13])
        end_planes[k, 0], end_planes[k, 1], end_planes[k, 2] = nx, ny, nz
        end_planes[k, 3] = px * nx + py * ny + pz * nz + radius
    start_map = _affine_frames(box_frames, 0.0)
    end_map = _affine_frames(box_frames, 1.0)
    no_trace = np.empty((0, 10))
    nbad = 0
    for a in prange(n):
        x0, y0, z0 = pos[a, 0], pos[a, 1], pos[a, 2]
        bx, by, bz = x0 + vel[a, 0] * dt, y0 + vel[a, 1] * dt, z0 + vel[a, 2] * dt
        slow = False
        for k in range(npl):
            d = bx * end_planes[k, 0] + by * end_planes[k, 1] + bz * end_planes[k, 2] - end_planes[k, 3]
            if not d >= 0.0:
                slow = True
        for j in range(nbx):
            qax, qay, qaz = _affine(start_map, j, x0, y0, z0)
            qbx, qby, qbz = _affine(end_map, j, bx, by, bz)
            if _may_enter_box(qax, qay, qaz, qbx, qby, qbz, boxes, j, radius):
                slow = True
        if not slow:
            pos[a, 0] = bx
            pos[a, 1] = by
            pos[a, 2] = bz
            ncoll[a] = 0
            continue
        xf, yf, zf, vxf, vyf, vzf, c = particle_step_rotating(
            x0, y0, z0, vel[a, 0], vel[a, 1], vel[a, 2], dt, radius, planes, plane_frames, boxes, box_frames,
            cr, cf, max_passes, no_trace)
        pos[a, 0] = xf
        pos[a, 1] = yf
        pos[a, 2] = zf
        vel[a, 0] = vxf
        vel[a, 1] = vyf
        vel[a, 2] = vzf
        ncoll[a] = c
        if c < 0:
            nbad += 1
    if nbad == 0:
        return -1
    for a in range(n):
        if ncoll[a] < 0:
            return a
    return -1


def still_frames(n: int) -> np.ndarray:
    """``(n, FRAME_COLUMNS)`` frame rows of walls at rest (the identity: ``F_tau(x) = x``)."""
    out = np.zeros((int(n), FRAME_COLUMNS))
    out[:, 5] = 1.0
    return out


def collide_rotating_walls(pos, vel, dt: float, radius: float, planes, plane_frames, boxes, box_frames,
                           cr: float, cf: float, max_passes: int, ncoll) -> int:
    """Move all particles one step (in place, as :func:`collide_particles`) with walls that translate and
    rotate, each with its own motion (:func:`collide_rotating`): ``planes``, ``boxes`` their reference
    shapes (the case file's), ``plane_frames``, ``box_frames`` their frame rows for this step
    (:meth:`rbcsph.walls.motion.WallMotion.step_frames`)."""
    return collide_rotating(pos, vel, float(dt), float(radius), np.ascontiguousarray(planes, dtype=np.float64),
                            np.ascontiguousarray(plane_frames, dtype=np.float64),
                            np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 6),
                            np.ascontiguousarray(box_frames, dtype=np.float64).reshape(-1, FRAME_COLUMNS),
                            float(cr), float(cf), int(max_passes), ncoll)


def trace_rotating_step(c0, v0, dt: float, radius: float, planes, plane_frames, boxes, box_frames,
                        cr: float = 1.0, cf: float = 0.0, max_passes: int = MAX_PASSES):
    """One particle, one step with rotating walls (:func:`particle_step_rotating`): ``(cf_pos, vf, ncoll,
    collisions)``, ``collisions`` ``(ncoll, 10)``: per collision the contact point (3), the contact time
    fraction of the step, the velocity before (3) and after (3)."""
    c = np.asarray(c0, dtype=np.float64).reshape(3)
    v = np.asarray(v0, dtype=np.float64).reshape(3)
    rows = np.zeros((int(max_passes), 10))
    out = particle_step_rotating(c[0], c[1], c[2], v[0], v[1], v[2], float(dt), float(radius),
                                 np.ascontiguousarray(planes, dtype=np.float64),
                                 np.ascontiguousarray(plane_frames, dtype=np.float64),
                                 np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 6),
                                 np.ascontiguousarray(box_frames, dtype=np.float64).reshape(-1, FRAME_COLUMNS),
                                 float(cr), float(cf), int(max_passes), rows)
    n = int(out[6])
    if n < 0:
        raise CollisionError(f"particle 0: still crossing a wall after {max_passes} collision passes")
    return np.array(out[:3]), np.array(out[3:6]), n, rows[:n].copy()
