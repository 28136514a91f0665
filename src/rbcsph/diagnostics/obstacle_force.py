r"""The force of the fluid on a box obstacle, and the particles inside it, at every step.

With the reflective walls of the paper (``solver.wall_model = "collisions"``) a wall acts on the fluid only
through the collisions: in the drift, each particle that hits the wall has its velocity changed from
:math:`\mathbf v^-` (after the kick) to :math:`\mathbf v^+`, so the wall gives the fluid the momentum
:math:`\sum_a m_a (\mathbf v^+_a - \mathbf v^-_a)` in that step, and the fluid pushes on the wall with the
opposite force (Newton's third law)

.. math::  \mathbf F_j = -\frac{1}{\Delta t} \sum_{a \in j} m_a\,(\mathbf v^+_a - \mathbf v^-_a).

That is the whole force of the fluid on box :math:`j` in this wall model: the SPH pressure does not act on
the walls directly, it pushes the particles into them and the collisions give the momentum back. (With
``solver.wall_model = "boundary-integral"`` the wall-pressure term of the momentum equation acts on the
particles near the box too; its reaction is not in :math:`\mathbf F_j`: :class:`ObstacleForce` refuses that
wall model rather than report a part of the force.)

Which wall a particle hit: the collision engine reports how many collisions a particle had in the step
(``state.ncoll``), not with which wall. A particle that collided is counted for box :math:`j` when, at the end
of the step, box :math:`j` is the nearest of all walls to its centre (the distance to the solid box against
the distance to every plane, tank walls included, and to every other box). A particle that hit a tank wall
and the box in the same step is counted for the nearer one only; in a case whose box stays several spacings
from the tank walls (the built-in ``towed-box``) that never happens.

Also counted at the end of every step: the centres inside each box (strictly inside the solid, which the
collisions must never allow) and those inside the box expanded by the particle radius by more than 1e-9 m
(the engine keeps every centre at least one radius from a wall).

:class:`ObstacleForce` is a drift observer of :class:`rbcsph.solver.simulation.Simulation` (``before_drift``,
``after_drift``, called around the drift of every step) and gives, at each time-series row, the mean force
on each box since the previous row [N] and the largest counts of any step since then
(:meth:`ObstacleForce.row`; the columns of :meth:`columns`, in ``timeseries.csv`` of a case with a moving
obstacle: :mod:`rbcsph.cases.analysis`, which attaches it at the run's first time-series row: at t = 0, or
after ``--resume`` at the first row after the restart, whose force columns are then 0).
"""

from __future__ import annotations

import numpy as np

from rbcsph.errors import InputError

#: A centre deeper than this inside a box expanded by the radius counts as "closer than the radius" [m].
CLEARANCE_TOL = 1e-9


def box_distance(pos: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """``(N, B)`` Euclidean distance of each point to each solid box (0 inside)."""
    p = np.asarray(pos, dtype=float)[:, None, :]
    lo, hi = boxes[None, :, :3], boxes[None, :, 3:]
    gap = np.maximum(np.maximum(lo - p, p - hi), 0.0)
    return np.sqrt(np.sum(gap * gap, axis=2))


def inside_counts(pos: np.ndarray, boxes: np.ndarray, radius: float, tol: float = CLEARANCE_TOL):
    """``(inside, too_close)``, arrays of ``B``: per box, the centres strictly inside the solid box, and those
    inside the box expanded by ``radius`` by more than ``tol``."""
    p = np.asarray(pos, dtype=float)[:, None, :]
    lo, hi = boxes[None, :, :3], boxes[None, :, 3:]
    inside = np.all((p > lo) & (p < hi), axis=2).sum(axis=0)
    depth = np.min(np.minimum(p - (lo - radius), (hi + radius) - p), axis=2)
    return inside.astype(np.int64), (depth > tol).sum(axis=0).astype(np.int64)


def turned_box_distance(pos: np.ndarray, motion, t: float) -> np.ndarray:
    """``(N, B)`` like :func:`box_distance` for the boxes of a :class:`rbcsph.walls.motion.WallMotion` at ``t``, each
    in its own frame (a turned box: the distance to its reference box of the points carried into it)."""
    out = np.empty((len(pos), len(motion.boxes0)))
    for j in range(len(motion.boxes0)):
        out[:, j] = box_distance(motion.box_frame_points(j, pos, t), motion.boxes0[j:j + 1])[:, 0]
    return out


def turned_inside_counts(pos: np.ndarray, motion, t: float, radius: float, tol: float = CLEARANCE_TOL):
    """:func:`inside_counts` for the boxes of a :class:`rbcsph.walls.motion.WallMotion` at ``t``, each in its own
    frame."""
    inside = np.zeros(len(motion.boxes0), dtype=np.int64)
    close = np.zeros(len(motion.boxes0), dtype=np.int64)
    for j in range(len(motion.boxes0)):
        a, b = inside_counts(motion.box_frame_points(j, pos, t), motion.boxes0[j:j + 1], radius, tol)
        inside[j], close[j] = a[0], b[0]
    return inside, close


def collision_impulse(mass: np.ndarray, vel_before: np.ndarray, vel_after: np.ndarray, pos: np.ndarray,
                      ncoll: np.ndarray, planes: np.ndarray, boxes: np.ndarray, distance=None) -> np.ndarray:
    """``(B, 3)``: the momentum each box gave the fluid in one drift, ``sum m (v+ - v-)`` over the particles
    that collided and whose nearest wall at the end of the step (``pos``) is that box (module docstring).
    ``distance(points)`` gives the ``(N, B)`` distances to the boxes (default :func:`box_distance` to
    ``boxes``; turned boxes: :func:`turned_box_distance`)."""
    out = np.zeros((len(boxes), 3))
    hit = np.flatnonzero(np.asarray(ncoll) != 0)
    if not len(hit) or not len(boxes):
        return out
    p = pos[hit]
    d_box = box_distance(p, boxes) if distance is None else distance(p)  # (h, B)
    if len(planes):
        d_plane = np.min(np.einsum("hpk,pk->hp", p[:, None, :] - planes[None, :, :3], planes[:, 3:]), axis=1)
    else:
        d_plane = np.full(len(hit), np.inf)
    nearest = np.argmin(d_box, axis=1)
    mine = d_box[np.arange(len(hit)), nearest] < d_plane
    dp = mass[hit, None] * (vel_after[hit] - vel_before[hit])
    for j in range(len(boxes)):
        sel = mine & (nearest == j)
        if np.any(sel):
            out[j] = dp[sel].sum(axis=0)
    return out


class ObstacleForce:
    """Drift observer: the force of the fluid on each box obstacle and the particles inside it, every step
    (module docstring). Attach with :meth:`attach`; :meth:`row` gives the time-series columns."""

    def __init__(self, n_boxes: int):
        self.n_boxes = int(n_boxes)
        self._vel = None
        self._reset()
        self.steps = 0
        self.max_inside_run = np.zeros(self.n_boxes, dtype=np.int64)
        self.max_too_close_run = np.zeros(self.n_boxes, dtype=np.int64)

    def _reset(self) -> None:
        self.impulse = np.zeros((self.n_boxes, 3))
        self.span = 0.0
        self.max_inside = np.zeros(self.n_boxes, dtype=np.int64)
        self.max_too_close = np.zeros(self.n_boxes, dtype=np.int64)

    def attach(self, sim) -> "ObstacleForce":
        if sim.case.solver.wall_model != "collisions":
            raise InputError(f'the obstacle force with solver.wall_model = "{sim.case.solver.wall_model}": only '
                             'the collisions\' share would be counted (rbcsph.diagnostics.obstacle_force); use "collisions"')
        sim.drift_observers.append(self)
        return self

    @staticmethod
    def columns(n_boxes: int) -> list[str]:
        cols = []
        for j in range(n_boxes):
            cols += [f"obstacle{j}_fx", f"obstacle{j}_fy", f"obstacle{j}_fz", f"obstacle{j}_inside",
                     f"obstacle{j}_closer_than_radius"]
        return cols

    @staticmethod
    def comments() -> list[str]:
        return ["obstacleJ_fx/fy/fz [N]: force of the fluid on box obstacle J, mean over the steps since the "
                "previous row (the momentum the collisions exchanged with it: rbcsph.diagnostics.obstacle_force); "
                "obstacleJ_inside: most centres strictly inside box J at the end of any step since the previous "
                "row (must be 0); obstacleJ_closer_than_radius: likewise, inside it expanded by the radius"]

    def before_drift(self, sim) -> None:
        st = sim.state
        if self._vel is None or self._vel.shape != st.vel.shape:
            self._vel = np.empty_like(st.vel)
        self._vel[:] = st.vel

    def after_drift(self, sim) -> None:
        st = sim.state
        motion = getattr(sim, "wall_motion", None)
        if motion is not None and motion.boxes_rotate:  # turned boxes: the distances in each box's frame
            t = sim.time + sim.dt  # (the drift ends the step: the walls are those at t_n+1; sim.dt: this step's)
            distance = lambda p: turned_box_distance(p, motion, t)  # noqa: E731
            inside, close = turned_inside_counts(st.pos, motion, t, sim.const.radius)
        else:
            distance = None
            inside, close = inside_counts(st.pos, sim.boxes, sim.const.radius)
        self.impulse += collision_impulse(st.mass, self._vel, st.vel, st.pos, st.ncoll, sim.planes, sim.boxes,
                                          distance)
        self.span += sim.dt
        np.maximum(self.max_inside, inside, out=self.max_inside)
        np.maximum(self.max_too_close, close, out=self.max_too_close)
        np.maximum(self.max_inside_run, inside, out=self.max_inside_run)
        np.maximum(self.max_too_close_run, close, out=self.max_too_close_run)
        self.steps += 1

    def row(self) -> dict:
        """The columns since the previous row (zeros for the first, at t = 0), then reset."""
        out = {}
        force = -self.impulse / self.span if self.span > 0 else np.zeros((self.n_boxes, 3))
        for j in range(self.n_boxes):
            out[f"obstacle{j}_fx"], out[f"obstacle{j}_fy"], out[f"obstacle{j}_fz"] = (float(v) for v in force[j])
            out[f"obstacle{j}_inside"] = int(self.max_inside[j])
            out[f"obstacle{j}_closer_than_radius"] = int(self.max_too_close[j])
        self._reset()
        return out
