r"""The collision engine with walls that turn over the step: each plane and box with its own rigid motion
(translation and rotation), a rotating tank with its obstacles, a flap, a turning paddle.

The rules of :mod:`rbcsph.walls.collisions` (paper section 2) applied in each wall's own frame; the model is
below. Used by :class:`rbcsph.walls.system.TurningWalls`.
"""

from __future__ import annotations

import numpy as np

from rbcsph.errors import CollisionError
from rbcsph.jit import njit, pnjit, prange
from rbcsph.walls.collisions import (_NO_CROSSING, DIST_RTOL, MAX_PASSES, SIMULTANEOUS_TOL, _apply_box_faces,
                                     _apply_wall, _box_entry, _end_behind_a_plane, _first_failure, _free_path,
                                     _may_enter_box, _move_freely, _pass_outcome, _row_distance, _store)
from rbcsph.walls.geometry import box_depth

__all__ = ["FRAME_COLUMNS", "particle_step_rotating", "collide_rotating", "collide_rotating_walls", "still_frames",
           "trace_rotating_step"]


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
    d1 = _row_distance(bx, by, bz, planes, k, radius)
    if not d1 < -tol:
        return _NO_CROSSING
    d0 = _row_distance(ax, ay, az, planes, k, radius)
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
    and after (3); pass a ``(0, 10)`` array to record nothing.

    One function on purpose, as :func:`rbcsph.walls.collisions.particle_step`: the body of the collision
    loop of every particle near a turning wall, its state (the current segment, its time fraction, the
    contact point) carried in scalars from pass to pass; its pieces are the inlined helpers above."""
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
        outcome = _pass_outcome(s_min, npass, max_passes)
        if outcome != 0:
            ncoll = -1 if outcome < 0 else ncoll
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
        x0, y0, z0, bx, by, bz = _free_path(pos, vel, a, dt)
        slow = _end_behind_a_plane(bx, by, bz, end_planes)
        for j in range(nbx):
            qax, qay, qaz = _affine(start_map, j, x0, y0, z0)
            qbx, qby, qbz = _affine(end_map, j, bx, by, bz)
            if _may_enter_box(qax, qay, qaz, qbx, qby, qbz, boxes, j, radius):
                slow = True
        if not slow:
            _move_freely(pos, ncoll, a, bx, by, bz)
            continue
        nbad += _store(pos, vel, ncoll, a, particle_step_rotating(
            x0, y0, z0, vel[a, 0], vel[a, 1], vel[a, 2], dt, radius, planes, plane_frames, boxes, box_frames,
            cr, cf, max_passes, no_trace))
    return _first_failure(ncoll, nbad)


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
