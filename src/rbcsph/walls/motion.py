r"""Prescribed rigid motion of the walls: the tank, each box obstacle and each extra plane.

A wall that moves is a rigid body whose pose is a pure function of the time :math:`t`: a translation
:math:`\mathbf d(t)` and a rotation by the angle :math:`\theta(t)` about a fixed unit axis
:math:`\hat{\mathbf k}` through the point :math:`\mathbf c` (which moves with the translation). A point of
the wall at :math:`\mathbf x_0` in the case file (:math:`t = 0` reference) is at

.. math::  \mathbf x(t) = \mathbf c + \mathbf d(t) + R(\theta(t))\,(\mathbf x_0 - \mathbf c),

with :math:`R` the rotation matrix of Rodrigues' formula. With :math:`\mathbf r = \mathbf x - (\mathbf c +
\mathbf d)`, :math:`\boldsymbol\omega = \dot\theta\,\hat{\mathbf k}` and :math:`\boldsymbol\alpha =
\ddot\theta\,\hat{\mathbf k}`, the velocity and acceleration of that point are

.. math::  \mathbf v = \dot{\mathbf d} + \boldsymbol\omega\times\mathbf r, \qquad
           \mathbf a = \ddot{\mathbf d} + \boldsymbol\alpha\times\mathbf r
                       + \boldsymbol\omega\times(\boldsymbol\omega\times\mathbf r)

(tangential and centripetal terms). The displacement and the angle each follow one *profile*
(:class:`SineProfile`, :class:`LinearProfile`, :class:`TableProfile`), which gives the value and its first
two time derivatives, continuous in time, so that the walls' velocity and acceleration are defined at every
instant. Every profile is zero at :math:`t = 0`: the walls start where the case file puts them.

- ``sine``: :math:`f(t) = A\,[S(t)\sin(2\pi t/T + \varphi) - S(0)\sin\varphi]`, with the smooth ramp
  :math:`S` (below) over ``ramp`` seconds (:math:`S \equiv 1` without a ramp);
- ``linear``: :math:`f(t) = V \int_0^t S(\tau)\,d\tau`: constant velocity ``V`` reached smoothly over
  ``ramp`` seconds (at once without a ramp);
- ``acceleration``: :math:`f(t) = A \int_0^t\int_0^\tau S(\sigma)\,d\sigma\,d\tau`: the constant
  acceleration ``A`` reached smoothly over ``ramp`` seconds (at once without a ramp), from rest;
- ``table``: a CSV of time against displacement (and angle), interpolated by a cubic spline (scipy's
  ``CubicSpline``, twice continuously differentiable); before the first and after the last row the wall
  holds the end value at rest.

The ramp is the quintic "smootherstep" :math:`S(s) = 10 s^3 - 15 s^4 + 6 s^5`, :math:`s = t/t_r` clipped to
[0, 1]: :math:`S, S', S''` are 0 at :math:`s = 0` and :math:`S = 1, S' = S'' = 0` at :math:`s = 1`, so a
ramped motion starts from rest with continuous velocity and acceleration.

:class:`WallMotion` gathers the motions of a case and gives the wall arrays of :mod:`rbcsph.walls.geometry`
(planes, boxes) at any time, the tank's corners (for ParaView), and the velocity of the tank at a point.
Plain NumPy: a few walls per step, evaluated once per step outside the hot loops.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rbcsph.errors import InputError

__all__ = ["smooth_ramp", "SineProfile", "LinearProfile", "AccelerationProfile", "TableProfile", "ZeroProfile", "RigidMotion",
           "Pose", "WallMotion", "rotation_matrix", "motion_from_config", "read_motion_table"]

#: The walls must start where the case file puts them: a table's displacement at t = 0 within this [m] ...
TABLE_START_TOL = 1e-9
#: ... and its angle within this [deg].
TABLE_ANGLE_TOL = 1e-9


# --------------------------------------------------------------------------------------------------
# The smooth ramp
# --------------------------------------------------------------------------------------------------
def smooth_ramp(t: float, duration: float) -> tuple[float, float, float]:
    """``(S, dS/dt, d2S/dt2)`` of the quintic ramp ``S(s) = 10 s^3 - 15 s^4 + 6 s^5``, ``s = t/duration``
    clipped to [0, 1]; ``(1, 0, 0)`` for ``duration = 0`` (no ramp)."""
    if duration <= 0.0:
        return 1.0, 0.0, 0.0
    s = t / duration
    if s <= 0.0:
        return 0.0, 0.0, 0.0
    if s >= 1.0:
        return 1.0, 0.0, 0.0
    value = s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
    first = 30.0 * s * s * (1.0 - s) ** 2 / duration
    second = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / duration ** 2
    return value, first, second


def _ramp_integral(t: float, duration: float) -> float:
    """``int_0^t S(tau) dtau`` of :func:`smooth_ramp` (``t`` without a ramp)."""
    if duration <= 0.0:
        return t
    s = t / duration
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 0.5 * duration + (t - duration)
    return duration * s ** 4 * (2.5 + s * (-3.0 + s))


def _ramp_double_integral(t: float, duration: float) -> float:
    """``int_0^t int_0^tau S(sigma) dsigma dtau`` of :func:`smooth_ramp` (``t^2/2`` without a ramp): with
    ``s = t/duration``, ``duration^2 (s^5/2 - s^6/2 + s^7/7)`` during the ramp, then
    ``duration^2/7 + duration (t - duration)/2 + (t - duration)^2/2``."""
    if duration <= 0.0:
        return 0.5 * t * t
    s = t / duration
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        late = t - duration
        return duration * duration / 7.0 + 0.5 * duration * late + 0.5 * late * late
    return duration * duration * s ** 5 * (0.5 + s * (-0.5 + s / 7.0))


# --------------------------------------------------------------------------------------------------
# Profiles: f(t), f'(t), f''(t), arrays of the profile's width (3 for a displacement, 1 for an angle)
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ZeroProfile:
    """No motion: ``f = f' = f'' = 0`` (of ``width`` components)."""

    width: int

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        z = np.zeros(self.width)
        return z, z.copy(), z.copy()

    @property
    def moves(self) -> bool:
        return False


@dataclass(frozen=True)
class SineProfile:
    """``f(t) = A [S(t) sin(w t + phi) - S(0) sin(phi)]``, ``w = 2 pi / period``, ``S`` the smooth ramp over
    ``ramp`` seconds (:func:`smooth_ramp`; ``S(0) = 0`` with a ramp, 1 without)."""

    amplitude: np.ndarray
    period: float
    phase: float = 0.0  # [rad]
    ramp: float = 0.0

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = 2.0 * math.pi / self.period
        s, s1, s2 = smooth_ramp(t, self.ramp)
        s0 = smooth_ramp(0.0, self.ramp)[0]
        sn, cs = math.sin(w * t + self.phase), math.cos(w * t + self.phase)
        a = np.asarray(self.amplitude, dtype=float)
        value = a * (s * sn - s0 * math.sin(self.phase))
        first = a * (s1 * sn + s * w * cs)
        second = a * (s2 * sn + 2.0 * s1 * w * cs - s * w * w * sn)
        return value, first, second

    @property
    def moves(self) -> bool:
        return bool(np.any(np.asarray(self.amplitude) != 0.0))


@dataclass(frozen=True)
class LinearProfile:
    """``f(t) = V int_0^t S``: the constant rate ``V`` reached over ``ramp`` seconds (:func:`smooth_ramp`)."""

    rate: np.ndarray
    ramp: float = 0.0

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s, s1, _ = smooth_ramp(t, self.ramp)
        v = np.asarray(self.rate, dtype=float)
        return v * _ramp_integral(t, self.ramp), v * s, v * s1

    @property
    def moves(self) -> bool:
        return bool(np.any(np.asarray(self.rate) != 0.0))


@dataclass(frozen=True)
class AccelerationProfile:
    """``f(t) = A int_0^t int_0^tau S``: from rest, the constant acceleration ``A`` reached over ``ramp``
    seconds (:func:`smooth_ramp`; at once without a ramp), so ``f' = A int_0^t S`` and ``f'' = A S(t)``."""

    rate: np.ndarray
    ramp: float = 0.0

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = smooth_ramp(t, self.ramp)[0]
        a = np.asarray(self.rate, dtype=float)
        return a * _ramp_double_integral(t, self.ramp), a * _ramp_integral(t, self.ramp), a * s

    @property
    def moves(self) -> bool:
        return bool(np.any(np.asarray(self.rate) != 0.0))


class TableProfile:
    """A cubic spline through ``(times[i], values[i])`` (scipy ``CubicSpline``, not-a-knot ends: twice
    continuously differentiable); outside ``[times[0], times[-1]]`` the end value, at rest."""

    def __init__(self, times, values):
        from scipy.interpolate import CubicSpline

        self.times = np.asarray(times, dtype=float)
        self.values = np.asarray(values, dtype=float).reshape(len(self.times), -1)
        self._spline = CubicSpline(self.times, self.values, axis=0)
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if t <= self.times[0] or t >= self.times[-1]:
            end = self.values[0] if t <= self.times[0] else self.values[-1]
            return end.copy(), np.zeros_like(end), np.zeros_like(end)
        return (np.asarray(self._spline(t), dtype=float), np.asarray(self._d1(t), dtype=float),
                np.asarray(self._d2(t), dtype=float))

    @property
    def moves(self) -> bool:
        return bool(np.any(self.values != self.values[0]))


# --------------------------------------------------------------------------------------------------
# A rigid motion
# --------------------------------------------------------------------------------------------------
def rotation_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: ``R = I + sin(angle) K + (1 - cos(angle)) K^2``, ``K`` the cross-product matrix of the
    unit ``axis``."""
    kx, ky, kz = axis
    k = np.array([[0.0, -kz, ky], [kz, 0.0, -kx], [-ky, kx, 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


@dataclass(frozen=True)
class Pose:
    """A rigid body's state at one time: ``x = origin + R (x0 - centre)`` maps a reference point ``x0`` to
    its present place (``origin = centre + d``); ``velocity``, ``acceleration`` of the point ``origin``;
    ``omega``, ``alpha`` the angular velocity and acceleration [rad/s, rad/s^2] (vectors)."""

    origin: np.ndarray
    centre: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray

    def place(self, x0: np.ndarray) -> np.ndarray:
        """Present positions of reference points ``x0`` (``(N, 3)`` or ``(3,)``)."""
        return self.origin + (np.asarray(x0, dtype=float) - self.centre) @ self.rotation.T

    def turn(self, vectors: np.ndarray) -> np.ndarray:
        """Present directions of reference vectors (normals): ``R n0``."""
        return np.asarray(vectors, dtype=float) @ self.rotation.T

    def point_velocity(self, x: np.ndarray) -> np.ndarray:
        """Velocity of the body's points at present positions ``x``: ``v = v0 + omega x (x - origin)``."""
        r = np.asarray(x, dtype=float) - self.origin
        return self.velocity + np.cross(self.omega, r)

    def point_acceleration(self, x: np.ndarray) -> np.ndarray:
        """``a = a0 + alpha x r + omega x (omega x r)``, ``r = x - origin``."""
        r = np.asarray(x, dtype=float) - self.origin
        return self.acceleration + np.cross(self.alpha, r) + np.cross(self.omega, np.cross(self.omega, r))


@dataclass(frozen=True)
class RigidMotion:
    """A translation profile (width 3, [m]) and a rotation-angle profile (width 1, [rad]) about the unit
    ``axis`` through ``centre`` (a reference point, carried by the translation)."""

    translation: object
    angle: object
    centre: np.ndarray
    axis: np.ndarray

    @property
    def rotates(self) -> bool:
        return bool(self.angle.moves)

    def step_frame(self, t0: float, t1: float) -> np.ndarray:
        """The frame row of this motion over the step ``t0 -> t1`` for the collision engine
        (:data:`rbcsph.walls.collisions_turning.FRAME_COLUMNS` numbers ``[c, k, o(t0), o(t1) - o(t0), theta(t0),
        theta(t1) - theta(t0)]``: the axis point and the angle linear in time over the step)."""
        d0, d1 = self.translation(float(t0))[0], self.translation(float(t1))[0]
        th0, th1 = float(self.angle(float(t0))[0][0]), float(self.angle(float(t1))[0][0])
        c = np.asarray(self.centre, dtype=float)
        return np.concatenate([c, np.asarray(self.axis, dtype=float), c + d0, d1 - d0, [th0, th1 - th0]])

    def pose(self, t: float) -> Pose:
        d, d1, d2 = self.translation(float(t))
        th, th1, th2 = self.angle(float(t))
        k = np.asarray(self.axis, dtype=float)
        c = np.asarray(self.centre, dtype=float)
        rot = rotation_matrix(k, float(th[0])) if self.rotates else np.eye(3)
        return Pose(origin=c + d, centre=c, rotation=rot, velocity=d1, acceleration=d2,
                    omega=float(th1[0]) * k, alpha=float(th2[0]) * k)


# --------------------------------------------------------------------------------------------------
# From the case file
# --------------------------------------------------------------------------------------------------
def read_motion_table(path: str, where: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(times, displacements (N, 3), angles (N,) [deg])`` from a CSV: columns ``t, dx, dy, dz`` and an
    optional fifth ``angle`` [deg]; lines starting with ``#`` and a first line that is not numbers (a
    header) are skipped. ``where`` names the key in the errors."""
    file = Path(path)
    try:
        text = file.read_text()
    except OSError as error:
        raise InputError(f"{where} = {path!r}: cannot read the motion table ({error.strerror})") from None
    rows = []
    for number, line in enumerate(csv.reader(text.splitlines()), start=1):
        if not line or not "".join(line).strip() or line[0].lstrip().startswith("#"):
            continue
        try:
            values = [float(x) for x in line]
        except ValueError:
            if not rows and number == 1:
                continue  # a header
            raise InputError(f"{where} = {path!r}, line {number}: {','.join(line)!r} is not numbers") from None
        if len(values) not in (4, 5) or not all(math.isfinite(v) for v in values):
            raise InputError(f"{where} = {path!r}, line {number}: need 4 or 5 finite numbers "
                             f"(t, dx, dy, dz[, angle]), got {','.join(line)!r}")
        if rows and len(values) != len(rows[0]):
            raise InputError(f"{where} = {path!r}, line {number}: {len(values)} columns, the first row has "
                             f"{len(rows[0])}")
        rows.append(values)
    if len(rows) < 2:
        raise InputError(f"{where} = {path!r}: need at least 2 rows (t, dx, dy, dz[, angle]), got {len(rows)}")
    table = np.array(rows)
    times = table[:, 0]
    if not np.all(np.diff(times) > 0.0):
        k = int(np.argmin(np.diff(times) > 0.0))
        raise InputError(f"{where} = {path!r}: times must increase, row {k + 2} has t = {times[k + 1]:g} "
                         f"after t = {times[k]:g}")
    angles = table[:, 4] if table.shape[1] == 5 else np.zeros(len(times))
    return times, table[:, 1:4], angles


def motion_from_config(cfg, where: str) -> RigidMotion | None:
    """The :class:`RigidMotion` of a ``motion`` table of a case (:class:`rbcsph.config.models.Motion`), or None for
    no motion; ``where`` is its key (``tank.motion``, ``obstacles[0].motion``) for the errors."""
    if cfg is None:
        return None
    axis = np.asarray(cfg.axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    centre = np.asarray(cfg.centre, dtype=float)
    if cfg.kind == "sine":
        phase = math.radians(cfg.phase)
        translation = SineProfile(np.asarray(cfg.amplitude, dtype=float), cfg.period, phase, cfg.ramp)
        angle = SineProfile(np.array([math.radians(cfg.angle_amplitude)]), cfg.period, phase, cfg.ramp)
    elif cfg.kind == "linear":
        translation = LinearProfile(np.asarray(cfg.velocity, dtype=float), cfg.ramp)
        angle = LinearProfile(np.array([math.radians(cfg.angular_velocity)]), cfg.ramp)
    elif cfg.kind == "acceleration":
        translation = AccelerationProfile(np.asarray(cfg.acceleration, dtype=float), cfg.ramp)
        angle = ZeroProfile(1)
    else:
        times, disp, angles = read_motion_table(cfg.table, f"{where}.table")
        translation = TableProfile(times, disp)
        angle = TableProfile(times, np.radians(angles)[:, None])
        d0, th0 = translation(0.0)[0], angle(0.0)[0]
        if np.max(np.abs(d0)) > TABLE_START_TOL or abs(math.degrees(th0[0])) > TABLE_ANGLE_TOL:
            raise InputError(f"{where}.table = {cfg.table!r}: at t = 0 the displacement is "
                             f"{[float(f'{v:.6g}') for v in d0]} m and the angle {math.degrees(th0[0]):.6g} deg; "
                             "both must be 0 (the walls start where the case file puts them)")
    if not angle.moves:
        angle = ZeroProfile(1)
    if not translation.moves:
        translation = ZeroProfile(3)
    if isinstance(translation, ZeroProfile) and isinstance(angle, ZeroProfile):
        return None
    return RigidMotion(translation=translation, angle=angle, centre=centre, axis=axis)


class WallMotion:
    """The moving walls of a case: the reference planes and boxes (as :func:`rbcsph.solver.setup.wall_arrays`) and
    the motion of each (None: at rest). Planes ``0 .. n_tank - 1`` are the tank's, with the tank's motion."""

    def __init__(self, planes0: np.ndarray, boxes0: np.ndarray, plane_motions, box_motions, tank_motion,
                 tank_lo, tank_hi, n_tank: int | None = None):
        #: the number of the tank's planes (the first rows of ``planes0``; all of them by default)
        self.n_tank = len(planes0) if n_tank is None else int(n_tank)
        self.planes0 = np.ascontiguousarray(planes0, dtype=float)
        self.boxes0 = np.ascontiguousarray(boxes0, dtype=float)
        self.plane_motions = list(plane_motions)
        self.box_motions = list(box_motions)
        self.tank = tank_motion
        self.tank_lo = np.asarray(tank_lo, dtype=float)
        self.tank_hi = np.asarray(tank_hi, dtype=float)

    @classmethod
    def from_case(cls, case, planes0: np.ndarray, boxes0: np.ndarray) -> "WallMotion | None":
        """The walls' motion of ``case`` (None if no wall moves); ``planes0``, ``boxes0`` from
        :func:`rbcsph.solver.setup.wall_arrays` (the tank's planes first, then the extra planes, in order)."""
        from rbcsph.walls.refusals import check_motion_support  # (it imports this module)

        check_motion_support(case)
        tank = motion_from_config(case.tank.motion, "tank.motion")
        extra = [motion_from_config(p.motion, f"planes[{k}].motion") for k, p in enumerate(case.planes)]
        boxes = [motion_from_config(o.motion, f"obstacles[{k}].motion") for k, o in enumerate(case.obstacles)]
        n_tank = len(planes0) - len(extra)
        if tank is None and all(m is None for m in extra + boxes):
            return None
        lo = np.asarray(case.tank.origin, dtype=float)
        return cls(planes0, boxes0, [tank] * n_tank + extra, boxes, tank, lo,
                   lo + np.asarray(case.tank.size, dtype=float), n_tank)

    @property
    def rotates(self) -> bool:
        """True if the tank rotates (:attr:`any_rotates`: any wall)."""
        return self.tank is not None and self.tank.rotates

    @property
    def any_rotates(self) -> bool:
        """True if any wall rotates: the tank, an obstacle or an extra plane."""
        return any(m is not None and m.rotates for m in self.plane_motions + self.box_motions)

    @property
    def boxes_rotate(self) -> bool:
        """True if a box obstacle rotates (``walls_at`` then gives its bounding box; its exact place:
        :meth:`box_frame_points`, :meth:`box_corners`)."""
        return any(m is not None and m.rotates for m in self.box_motions)

    def clearance_violations(self, pos: np.ndarray, radius: float, t: float, tol: float = 1e-12) -> np.ndarray:
        """Indices of centres closer than ``radius`` to a wall where the walls are at ``t`` (by more than
        ``tol``), each box in its own frame (:func:`rbcsph.walls.collisions.clearance_violations` otherwise)."""
        from rbcsph.walls.collisions import clearance_violations

        planes, boxes = self.walls_at(t)
        if not self.boxes_rotate:
            return clearance_violations(pos, radius, planes, boxes, tol)
        bad = [clearance_violations(pos, radius, planes, None, tol)]
        for j in range(len(self.boxes0)):
            bad.append(clearance_violations(self.box_frame_points(j, pos, t), radius, np.zeros((0, 6)),
                                            self.boxes0[j:j + 1], tol))
        return np.unique(np.concatenate(bad))

    @property
    def tank_alone_rotates(self) -> bool:
        """True if the tank rotates and is the only wall (no obstacles or extra planes): the collisions then
        take the step in the tank's frame against the engine at rest (:func:`rbcsph.walls.collisions.
        collide_moving_walls`); other rotating walls go through :func:`rbcsph.walls.collisions_turning.collide_rotating`."""
        return self.rotates and len(self.boxes0) == 0 and len(self.plane_motions) == self.n_tank


    def walls_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The planes ``(P, 6)`` and boxes ``(B, 6)`` at time ``t`` (new contiguous arrays)."""
        planes = self.planes0.copy()
        poses: dict[int, Pose] = {}
        for k, motion in enumerate(self.plane_motions):
            if motion is None:
                continue
            pose = poses.get(id(motion))
            if pose is None:
                pose = poses[id(motion)] = motion.pose(t)
            planes[k, :3] = pose.place(self.planes0[k, :3])
            if motion.rotates:
                planes[k, 3:] = pose.turn(self.planes0[k, 3:])
        boxes = self.boxes0.copy()
        for j, motion in enumerate(self.box_motions):
            if motion is None:
                continue
            if motion.rotates:  # its bounding box in the lab (its exact place: box_pose, box_frame_points)
                corners = motion.pose(t).place(_box_corner_points(self.boxes0[j]))
                boxes[j, :3], boxes[j, 3:] = corners.min(axis=0), corners.max(axis=0)
            else:
                d = motion.pose(t).origin - motion.centre
                boxes[j, :3] += d
                boxes[j, 3:] += d
        return np.ascontiguousarray(planes), np.ascontiguousarray(boxes)

    def box_pose(self, j: int, t: float) -> Pose | None:
        """Box ``j``'s pose at ``t`` (None: at rest): its points are ``pose.place(x0)`` of the points ``x0`` of
        its reference box ``boxes0[j]`` (axis-aligned, the case file's)."""
        motion = self.box_motions[j]
        return None if motion is None else motion.pose(t)

    def box_frame_points(self, j: int, x: np.ndarray, t: float) -> np.ndarray:
        """Lab points ``x`` (N, 3) in box ``j``'s own frame at ``t`` (``c + R^T (x - o)``), where it is its
        reference box ``boxes0[j]``, axis-aligned."""
        pose = self.box_pose(j, t)
        x = np.asarray(x, dtype=float)
        return x if pose is None else (x - pose.origin) @ pose.rotation + pose.centre

    def box_corners(self, t: float) -> np.ndarray:
        """``(B, 8, 3)``: each box's corners at ``t`` (VTK hexahedron order; a turned box turned)."""
        out = np.empty((len(self.boxes0), 8, 3))
        for j, box in enumerate(self.boxes0):
            pose = self.box_pose(j, t)
            ref = _box_corner_points(box)
            out[j] = ref if pose is None else pose.place(ref)
        return out

    def step_frames(self, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
        """The frame rows ``(P, 14)``, ``(B, 14)`` of the planes and boxes over the step ``t0 -> t1`` for
        :func:`rbcsph.walls.collisions_turning.collide_rotating_walls` (with the reference shapes ``planes0``, ``boxes0``; a wall
        at rest has the identity row)."""
        from rbcsph.walls.collisions_turning import still_frames

        rows = []
        for motions in (self.plane_motions, self.box_motions):
            out = still_frames(len(motions))
            done: dict[int, np.ndarray] = {}
            for k, motion in enumerate(motions):
                if motion is not None:
                    row = done.get(id(motion))
                    if row is None:
                        row = done[id(motion)] = motion.step_frame(t0, t1)
                    out[k] = row
            rows.append(out)
        return rows[0], rows[1]

    def tank_pose(self, t: float) -> Pose | None:
        """The tank's pose at ``t`` (None: the tank is at rest)."""
        return None if self.tank is None else self.tank.pose(t)

    def tank_velocity(self, x: np.ndarray, t: float) -> np.ndarray:
        """Velocity of the tank's rigid motion at the points ``x`` (N, 3) [m/s] (zeros at rest)."""
        x = np.asarray(x, dtype=float)
        if self.tank is None:
            return np.zeros_like(x)
        return self.tank.pose(t).point_velocity(x)

    def tank_corners(self, t: float) -> np.ndarray:
        """The 8 corners of the tank at ``t`` (VTK hexahedron order, ``(8, 3)``)."""
        ref = _box_corner_points(np.concatenate([self.tank_lo, self.tank_hi]))
        return ref if self.tank is None else self.tank.pose(t).place(ref)


def _box_corner_points(box: np.ndarray) -> np.ndarray:
    """The 8 corners ``(8, 3)`` of ``[xmin, ymin, zmin, xmax, ymax, zmax]`` in VTK hexahedron order."""
    lo, hi = box[:3], box[3:]
    return np.array([[lo[0], lo[1], lo[2]], [hi[0], lo[1], lo[2]], [hi[0], hi[1], lo[2]],
                     [lo[0], hi[1], lo[2]], [lo[0], lo[1], hi[2]], [hi[0], lo[1], hi[2]],
                     [hi[0], hi[1], hi[2]], [lo[0], hi[1], hi[2]]])
