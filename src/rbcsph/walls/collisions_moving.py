r"""The collision engine with walls that translate over the step (a moving tank, a piston, a towed box).

The rules of :mod:`rbcsph.walls.collisions` (paper section 2) applied in each wall's frame; the model is
below. Used by :class:`rbcsph.walls.system.MovingTank` and :class:`~rbcsph.walls.system.MovingWalls`, and by
:class:`~rbcsph.walls.system.TurningWalls` for a rotating tank that is the only wall (its step in the tank's
own frame against the engine at rest).
"""

from __future__ import annotations

import numpy as np

from rbcsph.jit import njit, pnjit, prange
from rbcsph.walls.collisions import (_NO_CROSSING, DIST_RTOL, SIMULTANEOUS_TOL, _apply_box_faces, _apply_wall,
                                     _box_entry, _end_behind_a_plane, _first_failure, _free_path, _may_enter_box,
                                     _move_freely, _pass_outcome, _plane_crossing, _store, collide_particles)

__all__ = ["particle_step_moving", "collide_moving", "collide_moving_walls"]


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
        outcome = _pass_outcome(s_min, npass, max_passes)
        if outcome != 0:
            ncoll = -1 if outcome < 0 else ncoll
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
    end_planes = np.empty((npl, 4))  # the contact planes at the end of the step: d(X) = X.n - (P_end.n + r)
    for k in range(npl):
        end_planes[k, 0], end_planes[k, 1], end_planes[k, 2] = planes[k, 3], planes[k, 4], planes[k, 5]
        end_planes[k, 3] = ((planes[k, 0] + plane_shift[k, 0]) * planes[k, 3]
                            + (planes[k, 1] + plane_shift[k, 1]) * planes[k, 4]
                            + (planes[k, 2] + plane_shift[k, 2]) * planes[k, 5] + radius)
    nbad = 0
    for a in prange(n):
        x0, y0, z0, bx, by, bz = _free_path(pos, vel, a, dt)
        slow = _end_behind_a_plane(bx, by, bz, end_planes)
        for j in range(nbx):
            if _may_enter_box(x0, y0, z0, bx - box_shift[j, 0], by - box_shift[j, 1], bz - box_shift[j, 2],
                              boxes, j, radius):
                slow = True
        if not slow:
            _move_freely(pos, ncoll, a, bx, by, bz)
            continue
        nbad += _store(pos, vel, ncoll, a, particle_step_moving(
            x0, y0, z0, vel[a, 0], vel[a, 1], vel[a, 2], dt, radius, planes, boxes, plane_shift, box_shift,
            cr, cf, max_passes))
    return _first_failure(ncoll, nbad)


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
