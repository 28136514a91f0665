r"""The wall system of a run: one interface, one implementation per wall-motion regime, chosen at set-up.

A step asks its walls four things, whatever they do (:class:`WallSystem`):

- :meth:`~WallSystem.frame`: the frame the rates are taken in at time t, the rate constants there (a
  moving tank's effective gravity g - a_w in the hydrostatic reference of the density diffusion) and the
  velocity the particles' velocities are taken relative to (None: the lab's);
- :meth:`~WallSystem.fields`: with the boundary-integral wall model, the wall fields of every particle
  (gamma, grad gamma, the hydrostatic wall moment; :mod:`rbcsph.walls.integrals`) at time t, and the wall
  flux sum_w v_w . grad gamma_w of walls that move (None where they do not);
- :meth:`~WallSystem.collide`: the drift over dt with the reflective boundary conditions (paper section 2:
  :mod:`rbcsph.walls.collisions`), the walls going from their place at t to t + dt;
- :attr:`~WallSystem.planes`, :attr:`~WallSystem.boxes` and :meth:`~WallSystem.move_to`: where the walls
  are now (correction flags, probes, output) and at a given time (a resumed run).

The regimes (:func:`wall_system` picks one from the case, once):

============================ ============================== ================================== =============
regime                       collisions                     wall fields                        rate frame
============================ ============================== ================================== =============
:class:`WallsAtRest`         :func:`collide_particles`      :func:`wall_fields`                lab
:class:`MovingTank`          translating walls              the walls at rest, moved by d(t),  the tank's
                             (:func:`collide_moving_walls`) under g - a_w(t)
:class:`MovingWalls`         translating walls              each face with its own wall's      lab
                                                            motion (:func:`wall_fields_moving`)
:class:`TurningWalls`        each wall in its own turning   a turning tank in its own frame
                             frame (:func:`collide_rotating (:func:`rigid_body_fields`), or
                             _walls`; the tank alone: in    :class:`MovingWalls`' fields plus
                             its frame)                     each box turning on its own
============================ ============================== ================================== =============

With the paper's walls (``solver.wall_model = "collisions"``) there are no wall fields and the rates are
the lab's in every regime. What the wall integrals cannot take exactly is refused before any of this
(:func:`rbcsph.walls.refusals.check_motion_support`, called by :meth:`WallMotion.from_case`).

A new regime is one subclass here (its collisions, its fields, its frame) and one line in
:func:`wall_system`; a new wall shape is added in :mod:`rbcsph.walls.geometry` and the engines.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from rbcsph.physics.free_surface import free_surface_height
from rbcsph.walls import collisions
from rbcsph.walls.collisions_moving import collide_moving_walls
from rbcsph.walls.collisions_turning import collide_rotating_walls
from rbcsph.walls.fields import lattice_moment_correction, rigid_body_fields, wall_fields_moving
from rbcsph.walls.integral_walls import WallGeometry, moving_wall_arrays
from rbcsph.walls.integrals import FAR, lattice_tables, wall_tables
from rbcsph.walls.motion import WallMotion

#: ``alloc(name, like, shape=None)``: a work array (the run's kept scratch array of that name, or a new one)
Alloc = Callable[..., np.ndarray]


class Frame(NamedTuple):
    """The frame the rates are taken in at one time: the rate constants there (None: the run's own, those of
    the lab) and the velocity that the particles' velocities are taken relative to (None: the lab's)."""
    params: object
    velocity: np.ndarray | None


class WallSystem:
    """The walls of a run (the interface; see the module docstring). ``planes``, ``boxes``: the walls now."""

    def __init__(self, case, const, planes: np.ndarray, boxes: np.ndarray, params, motion: WallMotion | None,
                 geometry: WallGeometry | None):
        self.case = case
        self.const = const
        self.planes = planes
        self.boxes = boxes
        #: the rate constants of the case in the lab (the frame of walls at rest)
        self.params_rest = params
        #: the walls' prescribed motion (None: all at rest)
        self.motion = motion
        #: the walls as the integrals take them (None: the paper's walls, collisions only)
        self.geometry = geometry
        self.gravity = np.asarray(case.physics.gravity, dtype=float)
        self.tables = self._tables() if geometry is not None else None

    @property
    def integrals(self) -> bool:
        """True with the boundary-integral wall model: the walls are in the SPH sums."""
        return self.geometry is not None

    def _tables(self):
        """The kernel's wall tables (:func:`rbcsph.walls.integrals.wall_tables`), with the particle spacing and
        the lattice sums where the wall gradient or the hydrostatic moment is the lattice-consistent one
        (``solver.wall_gradient``, ``solver.wall_moment`` = "lattice")."""
        s, c = self.case.solver, self.const
        gradient, moment = s.wall_gradient == "lattice", s.wall_moment == "lattice"
        if gradient or moment:
            return lattice_tables(c.kid, c.support, c.spacing / c.h0, gradient, moment)
        return wall_tables(c.kid, c.support)

    # -- the interface ----------------------------------------------------------------------------------
    def frame(self, step: int, t: float) -> Frame:
        """The rates' frame at step ``step`` (time ``t``): the lab's, with the run's constants."""
        return Frame(None, None)

    def fields(self, pos, h, step: int, t: float, out, alloc: Alloc) -> np.ndarray | None:
        """The wall fields ``out`` (gamma, grad gamma, hydrostatic moment) of the particles at ``pos`` with
        ``h`` at step ``step`` (time ``t``; :meth:`frame` of that step taken first); returns the wall flux of
        moving walls (None: the walls are at rest)."""
        self.geometry.fields(pos, h, self.tables, self.gravity, *out[:3])
        return None

    def collide(self, pos, vel, dt: float, t0: float, t1: float, ncoll) -> int:
        """The drift over ``dt`` from ``t0`` to ``t1`` with the collision rules, in place; the walls then at
        ``t1``. Returns -1, or the index of a particle that needed more than ``solver.max_collision_passes``."""
        s = self.case.solver
        return collisions.collide_particles(pos, vel, dt, self.const.radius, self.planes, self.boxes, s.cr, s.cf,
                                            s.max_collision_passes, ncoll)

    def move_to(self, t: float) -> None:
        """Put the walls where they are at ``t`` (a resumed run)."""


class WallsAtRest(WallSystem):
    """Walls at rest: the paper's engine (:func:`rbcsph.walls.collisions.collide_particles`) and the wall
    fields of :func:`rbcsph.walls.fields.wall_fields` (the interface's defaults)."""


class _Moving(WallSystem):
    """What the moving regimes share: the walls at t + dt after each drift, and the frame of a tank that
    translates (its displacement d, velocity v_w and the effective gravity g - a_w of its frame), from which
    the hydrostatic reference of the Fourtakas diffusion is taken, P^H = rho0 (g - a_w).(x - d - x_s), x_s on
    the initial free surface above the tank's centre: it tilts with the tank's acceleration."""

    def __init__(self, *args):
        super().__init__(*args)
        self._frame_step = -1
        self._frame: Frame | None = None
        self._shift = np.zeros(3)
        self._gravity = self.gravity

    def move_to(self, t: float) -> None:
        self.planes, self.boxes = self.motion.walls_at(t)

    def _tank_frame(self, step: int, t: float) -> Frame:
        """The tank's frame at ``t`` (computed once a step): its velocity, and the rate constants with its
        effective gravity in the Fourtakas reference (the lab's constants for a tank at rest)."""
        if self._frame_step != step:
            tank = self.motion.tank
            d, v_w, a_w = tank.translation(t) if tank is not None else (np.zeros(3),) * 3
            self._shift = np.asarray(d, dtype=float)
            self._gravity = self.gravity - a_w
            params = self.params_rest
            if self.case.solver.formulation == "standard" and tank is not None:
                g = self._gravity
                lo = np.asarray(self.case.tank.origin, dtype=float)
                ref = np.array([lo[0] + 0.5 * self.case.tank.size[0], lo[1] + 0.5 * self.case.tank.size[1],
                                free_surface_height(self.case)]) + self._shift
                params = params._replace(hydro_gx=float(g[0]), hydro_gy=float(g[1]), hydro_gz=float(g[2]),
                                         hydro_ref=float(g @ ref))
            self._frame = Frame(params, np.asarray(v_w, dtype=float))
            self._frame_step = step
        return self._frame

    def frame(self, step: int, t: float) -> Frame:
        """With the wall integrals: the lab's velocities, the rate constants of the tank's frame at ``t``;
        with collisions only, the lab's frame and constants."""
        if not self.integrals:
            return Frame(None, None)
        return Frame(self._tank_frame(step, t).params, None)

    def collide(self, pos, vel, dt: float, t0: float, t1: float, ncoll) -> int:
        """Walls that translate from their place at ``t0`` to that at ``t1``
        (:func:`rbcsph.walls.collisions_moving.collide_moving_walls`)."""
        s = self.case.solver
        planes1, boxes1 = self.motion.walls_at(t1)
        bad = collide_moving_walls(pos, vel, dt, self.const.radius, self.planes, planes1, self.boxes, boxes1,
                                              s.cr, s.cf, s.max_collision_passes, ncoll)
        self.planes, self.boxes = planes1, boxes1
        return bad


class MovingTank(_Moving):
    """A tank that translates with every wall (each obstacle and extra plane given the tank's motion): with
    the wall integrals the rates are taken in the tank's frame, the velocities relative to it (the pair terms
    see only differences; the continuity wall term then has v_a - v_w), the wall fields of the walls at rest
    moved by d(t), the wall pressure P_w = P_a + rho (g - a_w).(x_w - x_a). The gravity term stays g: the lab
    acceleration is the tank frame's, g - a_w plus the pair and wall terms, with a_w added back."""

    def frame(self, step: int, t: float) -> Frame:
        return self._tank_frame(step, t) if self.integrals else Frame(None, None)

    def fields(self, pos, h, step: int, t: float, out, alloc: Alloc) -> None:
        self.geometry.fields(pos, h, self.tables, self._gravity, *out[:3], shift=self._shift)
        return None


class MovingWalls(_Moving):
    """Walls that translate one by one (a piston, a towed box): each face of the wall fields with its own
    wall's velocity and effective gravity g - a_w (:func:`rbcsph.walls.fields.wall_fields_moving`), the tank
    box where the tank is, clipped by the extra planes normal to an axis, and the obstacles' union; the
    continuity wall term then with the wall flux sum_w v_w . grad gamma_w (the flux returned); the lattice
    hydrostatic moment for the gravity g - a_tank that all faces share."""

    #: the obstacles that rotate on their own (:class:`TurningWalls`): not among the translating faces
    turning_boxes: tuple = ()

    def __init__(self, *args):
        super().__init__(*args)
        self._arrays_step = -1
        self._arrays: tuple | None = None

    def _face_arrays(self, step: int, t: float) -> tuple:
        """The walls as :func:`rbcsph.walls.fields.wall_fields_moving` takes them at ``t`` (once a step;
        :func:`rbcsph.walls.integral_walls.moving_wall_arrays`)."""
        if self._arrays_step != step:
            m, case = self.motion, self.case
            zero = np.zeros(3)

            def rates_of(motion):
                if motion is None:
                    return zero, zero
                pose = motion.pose(t)
                return pose.velocity, pose.acceleration

            tank_v, tank_a = rates_of(m.tank)
            shift = np.zeros(3) if m.tank is None else m.tank.pose(t).origin - m.tank.centre
            n_tank = len(m.planes0) - len(case.planes)
            plane_rates = [rates_of(m.plane_motions[n_tank + k]) for k in range(len(case.planes))]
            kept = [j for j in range(len(m.box_motions)) if j not in self.turning_boxes]
            box_rates = [rates_of(m.box_motions[j]) for j in kept]

            def stacked(rates, k):
                return np.array([r[k] for r in rates]).reshape(-1, 3)

            self._arrays = moving_wall_arrays(
                m.tank_lo + shift, m.tank_hi + shift, case.tank.open_top, tank_v, tank_a, self.planes[n_tank:],
                stacked(plane_rates, 0), stacked(plane_rates, 1), self.boxes[kept].reshape(-1, 6),
                stacked(box_rates, 0), stacked(box_rates, 1), case.physics.gravity)
            self._moment_gravity = self.gravity - np.asarray(tank_a, dtype=float)
            self._arrays_step = step
        return self._arrays

    def fields(self, pos, h, step: int, t: float, out, alloc: Alloc) -> np.ndarray:
        flux = alloc("wall_flux", out[0])
        arrays = self._face_arrays(step, t)
        tab = self.tables
        wall_fields_moving(pos, h, *arrays, tab, *out[:3], flux)
        if tab.moment_s > 0.0:  # the lattice moment for the gravity all faces share
            lattice_moment_correction(pos, h, arrays[0], arrays[3], arrays[4], tab, self._moment_gravity, out[0],
                                      alloc("wall_moment_work", pos, shape=(len(pos), 9)), out[2])
        return flux


class TurningWalls(MovingWalls):
    """Walls that turn: a rotating tank with its obstacles and planes turning with it, an obstacle or a plane
    (a flap) that rotates on its own.

    Collisions: each wall in its own turning frame (:func:`rbcsph.walls.collisions_turning.collide_rotating_walls`);
    a rotating tank that is the only wall, in its frame against the engine at rest
    (:func:`rbcsph.walls.collisions_moving.collide_moving_walls` with its poses).

    Wall fields: a rotating tank's walls in its own frame, each particle taken into it, x' = R^T (x - o) + c,
    with its effective gravity g - a_w(x_a) turned in, grad gamma and the moment turned back, the flux of the
    rigid motion exact (:func:`rbcsph.walls.fields.rigid_body_fields`; the wall pressure takes the wall's
    acceleration at the particle, which differs from that at each wall point by a term of order
    rho omega^2 (kappa h)^2 only). Else the translating walls' fields (:class:`MovingWalls`) plus the part of
    each obstacle that rotates on its own, in its own frame, added to them: exact where no particle's support
    meets both, which the case was checked for over its motion
    (:func:`rbcsph.walls.refusals.rotating_obstacle_refusal`)."""

    def __init__(self, *args):
        super().__init__(*args)
        m = self.motion
        self._tank_turns = m.rotates
        if not self._tank_turns:
            self.turning_boxes = tuple(j for j, b in enumerate(m.box_motions) if b is not None and b.rotates)

    def fields(self, pos, h, step: int, t: float, out, alloc: Alloc) -> np.ndarray:
        work = alloc("wall_rigid_work", pos, shape=(len(pos), 12))
        if self._tank_turns:
            pose = self.motion.tank_pose(t)
            g = self.geometry
            flux = alloc("wall_flux", out[0])
            rigid_body_fields(pos, h, g.tank, g.union_boxes, g.union_signs, pose.origin, pose.centre, pose.rotation,
                              pose.velocity, pose.omega, pose.acceleration, pose.alpha, self.gravity, self.tables, 0,
                              work, *out[:3], flux)
            return flux
        flux = super().fields(pos, h, step, t, out, alloc)
        free = np.array([-FAR, -FAR, -FAR, FAR, FAR, FAR])
        for j in self.turning_boxes:
            pose = self.motion.box_motions[j].pose(t)
            rigid_body_fields(pos, h, free, np.ascontiguousarray(self.motion.boxes0[j:j + 1]), np.ones(1),
                              pose.origin, pose.centre, pose.rotation, pose.velocity, pose.omega, pose.acceleration,
                              pose.alpha, self.gravity, self.tables, 1, work, *out[:3], flux)
        return flux

    def collide(self, pos, vel, dt: float, t0: float, t1: float, ncoll) -> int:
        s, m = self.case.solver, self.motion
        planes1, boxes1 = m.walls_at(t1)
        if m.tank_alone_rotates:
            bad = collide_moving_walls(pos, vel, dt, self.const.radius, m.planes0, planes1, m.boxes0,
                                                  boxes1, s.cr, s.cf, s.max_collision_passes, ncoll,
                                                  rotation=(m.tank_pose(t0), m.tank_pose(t1)))
        else:
            plane_frames, box_frames = m.step_frames(t0, t1)
            bad = collide_rotating_walls(pos, vel, dt, self.const.radius, m.planes0, plane_frames, m.boxes0,
                                                    box_frames, s.cr, s.cf, s.max_collision_passes, ncoll)
        self.planes, self.boxes = planes1, boxes1
        return bad


def _every_wall_with_the_tank(case) -> bool:
    """True if the tank moves and each obstacle and extra plane is given the tank's own motion table."""
    tank = case.tank.motion
    return tank is not None and all(w.motion == tank for w in (*case.obstacles, *case.planes))


def wall_system(case, const, planes: np.ndarray, boxes: np.ndarray, params) -> WallSystem:
    """The wall system of ``case``, its regime chosen once (the module docstring's table); ``planes``, ``boxes``
    the walls at t = 0 (:func:`rbcsph.solver.setup.wall_arrays`), ``params`` the case's rate constants. Refuses
    (:class:`~rbcsph.errors.InputError`, one line) the moving walls this version cannot take
    (:func:`rbcsph.walls.refusals.check_motion_support`)."""
    geometry = WallGeometry.from_case(case) if case.solver.wall_model == "boundary-integral" else None
    motion = WallMotion.from_case(case, planes, boxes)
    args = (case, const, planes, boxes, params, motion, geometry)
    if motion is None:
        return WallsAtRest(*args)
    if motion.any_rotates:
        return TurningWalls(*args)
    return MovingTank(*args) if _every_wall_with_the_tank(case) else MovingWalls(*args)
