"""The time loop: one SPH step in the paper's order, and a run with callbacks.

One step of the paper's scheme (:meth:`Simulation.step`, integrator ``euler``):

1. neighbour list (cell-linked list; rebuilt only when a particle has used up its skin);
2. Shepard density renormalisation, every ``shepard_every`` steps (the held free surface keeps its
   density: :mod:`rbcsph.physics.modifiers`);
3. which particles get the kernel-gradient correction (``solver.kernel_correction``); no pressure yet,
   the continuity sweep does not use it;
4. with ``solver.wall_model = "boundary-integral"``: the wall fields gamma, grad gamma and the hydrostatic
   wall moment of every particle at its present position (:mod:`rbcsph.walls.integrals`), used by both
   sweeps; with a moving tank (it translates, every wall with it: :func:`rbcsph.walls.motion.tank_frame_motion`)
   the rates are taken in the tank's frame (:meth:`Simulation._tank_frame_now`): the wall fields of the
   positions relative to the tank, the velocities relative to it, the wall pressure and the hydrostatic
   reference of the density diffusion with the effective gravity g - a_w; with walls that move relative to
   each other (a piston, a towed box; ``PER_WALL``) each face of the wall fields with its own wall's
   velocity and acceleration (:func:`rbcsph.walls.integrals.wall_fields_moving`), the continuity wall term
   then with the wall flux sum_w v_w . grad gamma_w (:meth:`Simulation._add_wall_flux`); a rotating tank's
   walls, and the part of an obstacle that rotates on its own, in their own frame
   (:func:`rbcsph.walls.integrals.rigid_body_fields`);
5. continuity and smoothing-length rates (a gather loop, which keeps each pair's kernel gradient and
   artificial-pressure factor: ``solver.pair_cache``), then the rate modifiers (free-surface hold, tension
   hold: :mod:`rbcsph.physics.modifiers`); rho advanced by dt;
6. pressure of the new density from the Tait equation with its holds (zero for the free-surface particles
   marked at t = 0, the tension floor); momentum rates (standard or modified form, a second gather loop
   over the same pairs, reading the kept kernel values; :mod:`rbcsph.physics.rates`);
7. kick: v advanced by dt; then h (with ``pair_cache = "off"``, h is advanced in 5 and the second loop
   evaluates the kernel again with the new h);
8. with ``solver.shifting.enabled`` (beyond the paper): particle shifting, a position correction computed
   at the step's positions with its wall fields (:mod:`rbcsph.physics.shifting`, :meth:`Simulation._shift`); then
   the drift with the reflective boundary conditions: the collision engine moves every centre and reflects
   it at the walls (paper section 2); moving walls (:mod:`rbcsph.walls.motion`) go from their place at t_n to
   t_n+1 in it, the rules applied in each wall's frame;
9. checks: no NaN, no blow-up; the time advances.

The ``symplectic`` integrator splits 7 into two half kicks around 8 (see :mod:`rbcsph.solver.integrators`) and
evaluates both rates in one sweep; its shift comes last, at the positions where those rates were
evaluated. :meth:`Simulation.rates` gives the rates of a state without stepping.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import Callable, Iterable

import numpy as np

from rbcsph.walls import collisions as walls
from rbcsph.config.models import Case
from rbcsph.physics.corrections import (CORRECTION_MODE, correction_flags, hydrostatic_densities, shepard_filter,
                               shepard_filter_dynamic)
from rbcsph.physics.rates import (BOTH, CONTINUITY, FOURTAKAS, MODIFIED, MODIFIED_SYMMETRIC, MOLTENI, MOMENTUM,
                              N_TERMS, NO_CACHE, REUSE, STANDARD_DIFFERENCE, STANDARD_SYMMETRIC, STORE, Neighbours, PairCache,
                              WALL_CONTINUITY, Particles, RateArrays, RateParams, WallFields, compute_rates)
from rbcsph.errors import CollisionError, SimulationError
from rbcsph.physics.free_surface import density_sweep_needs_correction, free_surface_height
from rbcsph.solver.integrators import kick, kick_density, kick_scalar, kick_velocity, predict
from rbcsph.physics.modifiers import modify_filtered_density, modify_rates, update_pressure
from rbcsph.walls.motion import PER_WALL, TANK_FRAME, WallMotion, wall_integral_mode
from rbcsph.solver.neighbours import VerletList, cell_order, speed_skin
from rbcsph.physics.shifting import shift_particles, shift_work
from rbcsph.solver.setup import Constants, check_stability, derived_constants, initial_particles, wall_arrays
from rbcsph.solver.state import ParticleState, fastest, first_invalid
from rbcsph.walls.integrals import (FAR, WallGeometry, lattice_first_moment, lattice_moment_correction, lattice_tables,
                                   moving_wall_arrays, rigid_body_fields, wall_fields_moving, wall_tables)

#: Particles are re-sorted by cell (memory locality) every this many steps.
REORDER_EVERY = 100
#: A particle's neighbour-list skin lasts about this many steps at its speed at the build (fast particles
#: get a wider skin, so that a few droplets do not force a rebuild every other step; which pairs are listed
#: never changes a result, but the periodic re-sort uses the build's cell size, so the order of the sums,
#: hence the round-off, moves with the skin: docs/performance.md) ...
SKIN_LOOKAHEAD = 5
#: ... up to this many initial spacings.
SKIN_MAX = 1.0
#: A particle faster than this many times c0 means the run has blown up.
BLOWUP_SPEED = 2.0


def rate_params(case: Case, const: Constants) -> RateParams:
    """The constants of the rate loop, from the case."""
    s = case.solver
    if s.formulation == "modified":
        form = MODIFIED if s.pressure_gradient == "difference" else MODIFIED_SYMMETRIC
    elif s.pressure_gradient == "difference":
        form = STANDARD_DIFFERENCE
    else:
        form = STANDARD_SYMMETRIC
    ap = s.artificial_pressure
    gx, gy, gz = case.physics.gravity
    return RateParams(
        kid=const.kid, support=const.support, form=form, rho0=case.physics.rho0, c0=const.c0,
        gamma=s.gamma, nu=case.physics.nu, gx=gx, gy=gy, gz=gz,
        alpha=s.artificial_viscosity.alpha, beta=s.artificial_viscosity.beta,
        ap_epsilon=ap.epsilon if ap.enabled else 0.0, ap_n=ap.n,
        ap_dp=ap.delta_p if ap.delta_p is not None else const.spacing,
        delta=s.delta_sph.delta, variable_h=1 if s.variable_h else 0,
        wall_bi=1 if s.wall_model == "boundary-integral" else 0,
        diffusion=FOURTAKAS if s.delta_sph.form == "fourtakas" else MOLTENI, tait_b=const.b,
        # the hydrostatic reference of the Fourtakas form: P^H = rho0 g.(x - x_s), x_s on the initial free
        # surface; none in the modified form, whose density carries no hydrostatic part (it starts at rho0)
        hydro_gx=gx if s.formulation == "standard" else 0.0, hydro_gy=gy if s.formulation == "standard" else 0.0,
        hydro_gz=gz if s.formulation == "standard" else 0.0,
        hydro_ref=gz * free_surface_height(case) if s.formulation == "standard" else 0.0,
        grad_scale=(1.0 / lattice_first_moment(const.kid, const.support, const.spacing / const.h0)
                    if s.gradient_normalisation == "lattice" else 1.0))


@dataclass
class StepTimers:
    """Wall time spent in each phase of the step [s] (for the benchmark): the neighbour search, the
    neighbour loops of the rates (with the equation of state and the rate modifiers), the wall integrals
    of the boundary-integral model, the collisions (the drift with the reflective walls), the rest."""

    neighbours: float = 0.0
    rates: float = 0.0
    wall_integrals: float = 0.0
    collisions: float = 0.0
    other: float = 0.0

    def as_dict(self) -> dict:
        return dict(neighbours=self.neighbours, rates=self.rates, wall_integrals=self.wall_integrals,
                    collisions=self.collisions, other=self.other)


@dataclass(frozen=True)
class Rates:
    """The rates of change of a state (:meth:`Simulation.rates`), per particle in the order of t = 0 (as
    :meth:`Simulation.fields`), SI units: ``acceleration`` (N, 3) [m/s^2], ``density_rate`` (N,)
    [kg/m^3/s], ``smoothing_length_rate`` (N,) [m/s], ``pressure`` (N,) [Pa] the forces used (P_mod in the
    modified form), ``kernel_corrected`` (N,) bool (the kernel gradient was corrected), ``position`` (N, 3)
    [m] where they were evaluated."""

    acceleration: np.ndarray
    density_rate: np.ndarray
    smoothing_length_rate: np.ndarray
    pressure: np.ndarray
    kernel_corrected: np.ndarray
    position: np.ndarray


@dataclass
class Simulation:
    """A run of one case: the particles, the walls, and the step.

    >>> sim = Simulation.from_case(case)      # doctest: +SKIP
    >>> sim.run(t_end=0.1)                    # doctest: +SKIP
    """

    case: Case
    const: Constants
    planes: np.ndarray
    boxes: np.ndarray
    state: ParticleState
    params: RateParams
    neighbours: VerletList
    step_count: int = 0
    timers: StepTimers = field(default_factory=StepTimers)
    _rates_fresh: bool = False  # symplectic: rates of the current state are in state.acc/drho/dh
    _flags_cleared: int = -1    # correction off: the flags were zeroed (for this many particles)
    _pair_f: np.ndarray | None = None   # pair cache of the Euler step (kernel-gradient factor F) ...
    _pair_ap: np.ndarray | None = None  # ... and artificial-pressure factor, per neighbour-list entry
    _wall_seconds: float = 0.0  # time in the wall integrals since the last step's accounting
    wall_geometry: WallGeometry | None = None  # boundary-integral wall model: the walls for the integrals
    #: the prescribed motion of the walls (None: all at rest); ``planes``, ``boxes`` are then those at
    #: ``time``, moved in the drift of every step (rbcsph.walls.motion, walls.collide_moving_walls)
    wall_motion: WallMotion | None = None
    #: the boundary-integral model with moving walls: the tank's motion (:class:`rbcsph.walls.motion.RigidMotion`;
    #: it translates, every wall moves with it), the rates then taken in its frame (:meth:`_tank_frame_now`)
    tank_frame: object | None = None
    _params_rest: RateParams | None = None  # the rate constants of the tank at rest (tank_frame)
    _frame_step: int = -1   # the step of _frame (tank_frame)
    _frame: tuple | None = None  # (shift d, velocity v_w, effective gravity g - a_w) of the tank at that step
    #: the boundary-integral model with walls that move relative to each other (rbcsph.walls.motion.PER_WALL):
    #: each face of the wall fields with its own wall's motion, in the lab frame (:meth:`_per_wall_arrays`)
    per_wall: bool = False
    _per_wall_step: int = -1
    _per_wall: tuple | None = None
    _per_wall_gravity: np.ndarray | None = None  # g - a of the tank (per_wall): the lattice moment's gravity
    _wall_flux: np.ndarray | None = None  # sum_w v_w . grad gamma_w of the last wall fields (per_wall)
    #: the obstacles that rotate on their own (per_wall, the tank not rotating): their part of the wall
    #: fields in their own frame, added to the other walls' (:meth:`_add_rotating_obstacles`)
    turning_boxes: tuple = ()
    #: called as ``observer(sim, vel, rho, h)`` right after every evaluation of the momentum rates (with
    #: the arrays they used; ``state.acc`` holds the result, ``state.pos`` the positions): diagnostics
    #: such as the force budget (:mod:`rbcsph.diagnostics.budget_recorder`) that must see the forces of the step
    force_observers: list = field(default_factory=list)
    #: objects with ``before_drift(sim)`` and ``after_drift(sim)``, called around the drift of every step
    #: (diagnostics of the collisions, such as the force on an obstacle: :mod:`rbcsph.diagnostics.obstacle_force`)
    drift_observers: list = field(default_factory=list)
    #: the energy budget (:class:`rbcsph.diagnostics.energy.EnergyBudget`) when one is attached: the stages that
    #: change the energy outside the rates (the collisions, the Shepard filter) record it there
    energy: object | None = None

    # ----------------------------------------------------------------------------------------------
    @classmethod
    def from_case(cls, case: Case) -> "Simulation":
        """Set up a case at t = 0 (refusing unstable time steps and particles outside the domain)."""
        const = derived_constants(case)
        check_stability(case, const)
        planes, boxes = wall_arrays(case)
        state = initial_particles(case, const, planes, boxes)
        geometry = WallGeometry.from_case(case) if case.solver.wall_model == "boundary-integral" else None
        motion = WallMotion.from_case(case, planes, boxes)
        if motion is not None:  # the fluid starts at rest relative to the tank
            state.vel[:] = motion.tank_velocity(state.pos, 0.0)
        # the wall integrals with moving walls: a translating tank with all its walls in the tank's frame,
        # else each wall face with its own motion (rbcsph.walls.motion.wall_integral_mode; the rest is refused)
        mode = wall_integral_mode(case) if geometry is not None and motion is not None else None
        frame = motion.tank if mode == TANK_FRAME else None
        params = rate_params(case, const)
        turning = ()
        if mode == PER_WALL and not (motion.tank is not None and motion.tank.rotates):
            turning = tuple(j for j, m in enumerate(motion.box_motions) if m is not None and m.rotates)
        return cls(case=case, const=const, planes=planes, boxes=boxes, state=state, params=params,
                   neighbours=VerletList(skin=case.solver.skin * const.spacing), wall_geometry=geometry,
                   wall_motion=motion, tank_frame=frame, _params_rest=params if mode is not None else None,
                   per_wall=mode == PER_WALL, turning_boxes=turning)

    @classmethod
    def from_snapshot(cls, case: Case, step: int, arrays: dict) -> "Simulation":
        """Rebuild a run from a snapshot written by :meth:`snapshot_arrays` (for ``--resume``)."""
        sim = cls.from_case(case)
        sim.state = ParticleState.from_arrays(arrays)
        sim.step_count = int(step)
        if sim.wall_motion is not None:
            sim.planes, sim.boxes = sim.wall_motion.walls_at(sim.time)
        sim._rates_fresh = sim.case.solver.integrator == "symplectic" and step > 0
        sim.neighbours.invalidate()
        return sim

    # ----------------------------------------------------------------------------------------------
    @property
    def dt(self) -> float:
        return self.case.solver.dt

    @property
    def time(self) -> float:
        """Simulated time t = step × dt [s] (no accumulated round-off)."""
        return self.step_count * self.dt

    def snapshot_arrays(self) -> dict[str, np.ndarray]:
        """Everything needed to resume this run bit for bit (internal order, with ``ids``)."""
        return self.state.arrays()

    # ----------------------------------------------------------------------------------------------
    def _refresh_neighbours(self) -> None:
        st = self.state
        nb = self.neighbours
        # pairs within the support of their own h_ab = (h_a + h_b)/2: reach = support h / 2 per particle
        reach = st.scratch("reach", st.h)
        if self.step_count % REORDER_EVERY == 0:
            # the build's own cell size, so that rows come out sorted without work; the schedule depends
            # on the step number only, so that a resumed run re-sorts exactly when the original did
            np.multiply(st.h, 0.5 * self.const.support, out=reach)
            skin = self._particle_skin()
            st.permute(cell_order(st.pos, 2.0 * float(np.max(reach + 0.5 * skin))))
            nb.invalidate()
        self._ensure_neighbours(st.h)

    def _ensure_neighbours(self, h: np.ndarray) -> None:
        """Make the list hold every pair within the support of ``h`` (the smoothing lengths the next loop
        uses: they may have moved since the last check), rebuilding it if the skin no longer covers them."""
        st = self.state
        reach = st.scratch("reach", st.h)
        np.multiply(h, 0.5 * self.const.support, out=reach)
        if self.neighbours.needs_rebuild(st.pos, reach=reach):
            self.neighbours.update(st.pos, reach=reach, skin=self._particle_skin())

    def _particle_skin(self) -> np.ndarray:
        """Skin of each particle for the next build: enough for SKIN_LOOKAHEAD steps at its present speed,
        at least ``solver.skin`` and at most SKIN_MAX spacings (:func:`rbcsph.solver.neighbours.speed_skin`)."""
        st = self.state
        skin = st.scratch("skin", st.h)
        smin = self.neighbours.skin
        speed_skin(st.vel, self.dt, SKIN_LOOKAHEAD, smin, max(smin, SKIN_MAX * self.const.spacing), skin)
        return skin

    def _pressure(self, rho: np.ndarray, p: np.ndarray | None = None) -> None:
        """Pressure of density ``rho`` by the Tait equation with its holds (:mod:`rbcsph.physics.modifiers`) into
        ``p`` (default the state's)."""
        st = self.state
        update_pressure(rho, st.p_fixed, self.case.physics.rho0, self.const.b, self.case.solver.gamma,
                        self.const.p_min, st.p if p is None else p)

    def _flags(self, h: np.ndarray, correct: np.ndarray | None = None) -> None:
        """Which particles get the kernel-gradient correction, into ``correct`` (default the state's;
        nothing to do when the correction is off)."""
        st = self.state
        mode = CORRECTION_MODE[self.case.solver.kernel_correction]
        if correct is None:
            correct = st.correct
            if mode == 0:
                if self._flags_cleared != st.n:
                    correct[:] = 0
                    self._flags_cleared = st.n
                return
        correction_flags(mode, st.pos, h, self.const.support, self.planes, self.boxes, st.p_fixed, correct)

    def _pressure_and_flags(self, rho: np.ndarray, h: np.ndarray) -> None:
        self._pressure(rho)
        self._flags(h)

    def _all_rows(self) -> np.ndarray:
        """0 .. N-1 (int64), kept: the rows of the rate loop when it computes every particle."""
        rows = self.state.work.get("all_rows")
        if rows is None or len(rows) != self.state.n:
            rows = self.state.work["all_rows"] = np.arange(self.state.n, dtype=np.int64)
        return rows

    def _pair_cache(self, mode: int) -> PairCache | None:
        """The pair cache in ``mode``, its arrays as long as the neighbour list's storage (reallocated only
        when it grew); None for NO_CACHE."""
        if mode == NO_CACHE:
            return None
        need = len(self.neighbours.indices)
        if self._pair_f is None or len(self._pair_f) < need:
            size = max(need, len(self.neighbours.buffers.indices))
            dtype = np.float32 if self.case.solver.pair_cache == "float32" else np.float64
            self._pair_f = np.empty(size, dtype=dtype)
            self._pair_ap = np.empty(size, dtype=dtype)
        return PairCache(mode, self._pair_f, self._pair_ap)

    def _rates(self, vel: np.ndarray, rho: np.ndarray, h: np.ndarray, mode: int = BOTH,
               cache: int = NO_CACHE) -> None:
        """The step's rates into the state's drho, acc, dh (pressure and flags already set), then the rate
        modifiers and the force observers."""
        st = self.state
        s = self.case.solver
        terms = st.scratch("rate_terms", st.acc, shape=(st.n, N_TERMS))
        vel_rates = vel
        if self.tank_frame is not None:  # the velocities relative to the tank
            vel_rates = st.scratch("vel_tank_frame", st.vel)
            np.subtract(vel, self._tank_frame_now()[1], out=vel_rates)
        walls_now = self.wall_terms(h, refresh=mode != MOMENTUM)
        correct = st.correct
        if mode == CONTINUITY and not density_sweep_needs_correction(s.kernel_correction):
            correct = st.scratch("no_correction", st.correct)
            correct[:] = 0
        out = RateArrays(st.drho, st.acc, st.dh, st.corrected)
        compute_rates(Particles(st.pos, vel_rates, rho, st.mass, h, st.p, correct), self.neighbours, self.params,
                      out, mode, terms=terms, cache=self._pair_cache(cache), walls=walls_now,
                      rows=self._all_rows())
        if mode != MOMENTUM:
            if self.per_wall:
                self._add_wall_flux(out, rho, h, walls_now, self._wall_flux)
            modify_rates(st.drho, st.dh, rho, st.p_fixed, s.free_surface_zero_pressure, self.const.rho_min)
        if mode != CONTINUITY:
            for observe in self.force_observers:
                observe(self, vel, rho, h)

    def rates(self, vel: np.ndarray | None = None, rho: np.ndarray | None = None,
              h: np.ndarray | None = None) -> Rates:
        """The rates of change of the present state as a step computes them, without stepping: the
        pressure by the equation of state with its holds, the kernel-correction flags, the wall fields,
        the continuity and momentum sums in one sweep (no pair cache), then the rate modifiers
        (:mod:`rbcsph.physics.modifiers`). ``vel``, ``rho``, ``h``: arrays in the solver's internal order to
        evaluate instead of the state's (as the symplectic step's predictor does).

        Nothing of the run changes (its state, rates, neighbour list and work arrays are left as they
        were), so a run that asks for its rates stays bit-identical. (The Euler step itself evaluates the
        forces at the density advanced by one step, so its ``acc`` differs from this by O(dt).)
        """
        st = self.state
        part, nbr, walls_now = self.rate_inputs(vel, rho, h)
        n = st.n
        out = RateArrays(np.empty(n), np.empty((n, 3)), np.empty(n), np.zeros(n, dtype=np.uint8))
        compute_rates(part, nbr, self.params, out, BOTH, walls=walls_now)
        if self.per_wall:
            self._add_wall_flux(out, part.rho, part.h, walls_now, self._wall_flux)
        modify_rates(out.drho, out.dh, part.rho, st.p_fixed, self.case.solver.free_surface_zero_pressure,
                     self.const.rho_min)
        order = np.argsort(st.ids, kind="stable")
        return Rates(acceleration=out.acc[order], density_rate=out.drho[order],
                     smoothing_length_rate=out.dh[order], pressure=part.p[order],
                     kernel_corrected=out.corrected[order].astype(bool), position=st.pos[order])

    def rate_inputs(self, vel: np.ndarray | None = None, rho: np.ndarray | None = None,
                    h: np.ndarray | None = None) -> tuple[Particles, Neighbours, WallFields | None]:
        """What the rate loop reads for the present positions with ``vel``, ``rho``, ``h`` (internal order;
        default the state's), as a step prepares it, in new arrays (the run's are not touched): the
        :class:`~rbcsph.physics.rates.Particles` with the pressure of ``rho`` (with its holds) and the
        kernel-correction flags, a neighbour list covering ``h``, and the wall fields (None with collisions
        only). Used by :meth:`rates` and the force budget (:mod:`rbcsph.diagnostics.budget`). With a moving tank
        (``tank_frame``) the velocities are those relative to the tank and ``params`` those of its frame now."""
        st = self.state
        vel = st.vel if vel is None else vel
        if self.tank_frame is not None:
            vel = vel - self._tank_frame_now()[1]
        rho = st.rho if rho is None else rho
        h = st.h if h is None else h
        p = np.empty(st.n)
        self._pressure(rho, p)
        correct = np.zeros(st.n, dtype=np.uint8)
        self._flags(h, correct)
        part = Particles(st.pos, vel, rho, st.mass, h, p, correct)
        return part, self.neighbours_covering(h), self.wall_terms(h, own=True)

    def neighbours_covering(self, h: np.ndarray) -> Neighbours:
        """The run's neighbour list if it holds every pair within the support of ``h`` at the present
        positions (it does inside a step), else a fresh one; the run's list is not touched."""
        reach = 0.5 * self.const.support * h
        if not self.neighbours.needs_rebuild(self.state.pos, reach=reach):
            return Neighbours(self.neighbours.offsets, self.neighbours.indices)
        own = VerletList(skin=0.0)
        own.update(self.state.pos, reach=reach)
        return Neighbours(own.offsets, own.indices)

    def wall_terms(self, h: np.ndarray | None = None, refresh: bool = True, own: bool = False):
        """The :class:`~rbcsph.physics.rates.WallFields` (gamma, grad gamma, hydrostatic moment) of every
        particle at the present positions, for the boundary-integral wall model (None with collisions
        only). ``refresh=False`` returns those of the last call (the force sweep of the Euler step, at the
        positions and h of the density sweep); ``own=True`` computes them into new arrays (the run's work
        arrays untouched)."""
        if self.wall_geometry is None:
            return None
        st = self.state
        if own:
            fields = WallFields(np.empty(st.n), np.empty((st.n, 3)), np.empty((st.n, 3)))
        else:
            fields = WallFields(st.scratch("wall_gamma", st.rho), st.scratch("wall_grad", st.acc),
                                st.scratch("wall_hydro", st.acc))
        if refresh or own:
            t0 = _time.perf_counter()
            tank = self.wall_motion.tank if self.wall_motion is not None else None
            if self.per_wall and tank is not None and tank.rotates:  # a rotating tank and its walls, its frame
                self._wall_flux = self._rotating_tank_fields(st.h if h is None else h, fields, own)
            elif self.per_wall:  # each face with its own wall's motion, and the wall flux
                flux = np.empty(st.n) if own else st.scratch("wall_flux", st.rho)
                arrays = self._per_wall_arrays()
                tab = self._wall_tables()
                wall_fields_moving(st.pos, st.h if h is None else h, *arrays, tab, *fields, flux)
                if tab.moment_s > 0.0:  # the lattice moment for the gravity all faces share
                    lattice_moment_correction(st.pos, st.h if h is None else h, arrays[0], arrays[3], arrays[4],
                                              tab, self._per_wall_gravity, fields[0],
                                              np.empty((st.n, 9)) if own else
                                              st.scratch("wall_moment_work", st.acc, shape=(st.n, 9)), fields[2])
                self._add_rotating_obstacles(st.h if h is None else h, fields, flux, own)
                self._wall_flux = flux
            elif self.tank_frame is None:
                self.wall_geometry.fields(st.pos, st.h if h is None else h,
                                          self._wall_tables(),
                                          self.case.physics.gravity, *fields)
            else:  # the walls where the tank is now, the wall pressure with its acceleration
                shift, _, gravity = self._tank_frame_now()
                self.wall_geometry.fields(st.pos, st.h if h is None else h,
                                          self._wall_tables(), gravity, *fields,
                                          shift=shift)
            if not own:
                self._wall_seconds += _time.perf_counter() - t0
        return fields

    def _tank_frame_now(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(d, v_w, g - a_w)``: the tank's displacement, velocity and the effective gravity of its frame at
        the present time (``tank_frame``: a translating tank, every wall moving with it). The rates are taken
        in that frame: the wall fields of the positions relative to the tank (the walls moved by d), the
        velocities relative to it (the pair terms see only differences; the continuity wall term then
        has v_a - v_w), the wall pressure P_w = P_a + rho (g - a_w).(x_w - x_a) (the hydrostatic wall moment
        with g - a_w), and the hydrostatic reference of the Fourtakas diffusion P^H = rho0 (g - a_w).(x - d -
        x_s), x_s at the initial free surface above the tank's centre: it tilts with the tank's
        acceleration. The gravity term stays g: the lab acceleration is the tank frame's, g - a_w plus the
        pair and wall terms, with a_w added back. Also sets ``params`` to those of the frame."""
        if self._frame_step != self.step_count:
            tank = self.wall_motion.tank
            d, v_w, a_w = tank.translation(self.time) if tank is not None else (np.zeros(3),) * 3
            gravity = np.asarray(self.case.physics.gravity, dtype=float) - a_w
            self._frame = (np.asarray(d, dtype=float), np.asarray(v_w, dtype=float), gravity)
            self._frame_step = self.step_count
            base = self._params_rest
            if self.case.solver.formulation == "standard" and tank is not None:
                lo = np.asarray(self.case.tank.origin, dtype=float)
                ref = np.array([lo[0] + 0.5 * self.case.tank.size[0], lo[1] + 0.5 * self.case.tank.size[1],
                                free_surface_height(self.case)]) + d
                self.params = base._replace(hydro_gx=float(gravity[0]), hydro_gy=float(gravity[1]),
                                            hydro_gz=float(gravity[2]), hydro_ref=float(gravity @ ref))
            else:  # the tank at rest; or no hydrostatic reference (the modified form, no acceleration)
                self.params = base
        return self._frame

    def _per_wall_arrays(self) -> tuple:
        """The walls as :func:`rbcsph.walls.integrals.wall_fields_moving` takes them at the present time
        (``per_wall``): the tank box where the tank is, clipped by the extra planes normal to an axis (a
        piston: that face with the plane's motion), the obstacles' union, each face with its wall's velocity
        and effective gravity g - a_w (:func:`rbcsph.walls.integrals.moving_wall_arrays`; computed once a
        step). Also brings ``params`` to the present time (the Fourtakas reference in a moving tank)."""
        if self._per_wall_step != self.step_count:
            self._tank_frame_now()
            m, t, case = self.wall_motion, self.time, self.case
            zero = np.zeros(3)

            def rates_of(motion):
                if motion is None:
                    return zero, zero
                pose = motion.pose(t)
                return pose.velocity, pose.acceleration

            tank_v, tank_a = rates_of(m.tank)
            shift = np.zeros(3) if m.tank is None else m.tank.pose(t).origin - m.tank.centre
            n_tank = len(m.planes0) - len(case.planes)
            planes = self.planes[n_tank:]
            plane_rates = [rates_of(m.plane_motions[n_tank + k]) for k in range(len(case.planes))]
            # (an obstacle that rotates on its own is not among them: _add_rotating_obstacles)
            kept = [j for j in range(len(m.box_motions)) if j not in self.turning_boxes]
            box_rates = [rates_of(m.box_motions[j]) for j in kept]

            def stacked(rates, k):
                return np.array([r[k] for r in rates]).reshape(-1, 3)

            self._per_wall = moving_wall_arrays(
                m.tank_lo + shift, m.tank_hi + shift, case.tank.open_top, tank_v, tank_a, planes,
                stacked(plane_rates, 0), stacked(plane_rates, 1), self.boxes[kept].reshape(-1, 6),
                stacked(box_rates, 0), stacked(box_rates, 1), case.physics.gravity)
            self._per_wall_gravity = np.asarray(case.physics.gravity, dtype=float) - np.asarray(tank_a, dtype=float)
            self._per_wall_step = self.step_count
        return self._per_wall

    def _wall_tables(self):
        """The kernel's wall tables (:func:`rbcsph.walls.integrals.wall_tables`), with the particle spacing
        and the lattice sums where the wall gradient or the hydrostatic wall moment is the lattice-consistent
        one (``solver.wall_gradient``, ``solver.wall_moment`` = "lattice")."""
        gradient = self.case.solver.wall_gradient == "lattice"
        moment = self.case.solver.wall_moment == "lattice"
        if gradient or moment:
            return lattice_tables(self.const.kid, self.const.support, self.const.spacing / self.const.h0,
                                  gradient, moment)
        return wall_tables(self.const.kid, self.const.support)

    def _rigid_work(self, own: bool) -> np.ndarray:
        st = self.state
        return np.empty((st.n, 12)) if own else st.scratch("wall_rigid_work", st.acc, shape=(st.n, 12))

    def _rotating_tank_fields(self, h: np.ndarray, fields: WallFields, own: bool) -> np.ndarray:
        """The wall fields of a rotating tank with its obstacles and extra planes (each given the tank's own
        motion table, so at rest in its frame), into ``fields``, and their wall flux (returned): the walls
        of the case in the tank's own frame (the tank box clipped by the planes normal to an axis, less the
        obstacles' union: :class:`rbcsph.walls.integrals.WallGeometry`, exact there), each particle taken
        into it, x' = R^T (x - o) + c, with its effective gravity g - a_w(x_a) turned in, grad gamma and the
        hydrostatic moment turned back, the flux of the rigid motion oint v_w(y) . n W dS exact
        (:func:`rbcsph.walls.integrals.rigid_body_fields`; the wall pressure takes the wall's acceleration at
        the particle, which differs from that at each wall point by a term of order rho omega^2 (kappa h)^2
        only)."""
        st = self.state
        self._tank_frame_now()  # params of the present time
        pose = self.wall_motion.tank_pose(self.time)
        geometry = self.wall_geometry
        flux = np.empty(st.n) if own else st.scratch("wall_flux", st.rho)
        rigid_body_fields(st.pos, h, geometry.tank, geometry.union_boxes, geometry.union_signs, pose.origin,
                          pose.centre, pose.rotation, pose.velocity, pose.omega, pose.acceleration, pose.alpha,
                          np.asarray(self.case.physics.gravity, dtype=float),
                          self._wall_tables(), 0, self._rigid_work(own), *fields, flux)
        return flux

    def _add_rotating_obstacles(self, h: np.ndarray, fields: WallFields, flux: np.ndarray, own: bool) -> None:
        """Add the part of each obstacle that rotates on its own (``turning_boxes``) to ``fields`` and
        ``flux``: its box as the case gives it, in its own frame (:func:`rbcsph.walls.integrals.
        rigid_body_fields`, the particles within the support of it only). The superposition on the other
        walls' fields is exact where no particle's support meets both, which the case was checked for over
        its motion (:func:`rbcsph.walls.motion.rotating_obstacle_refusal`)."""
        if not self.turning_boxes:
            return
        st = self.state
        m = self.wall_motion
        free = np.array([-FAR, -FAR, -FAR, FAR, FAR, FAR])
        gravity = np.asarray(self.case.physics.gravity, dtype=float)
        tab = self._wall_tables()
        work = self._rigid_work(own)
        for j in self.turning_boxes:
            pose = m.box_motions[j].pose(self.time)
            rigid_body_fields(st.pos, h, free, np.ascontiguousarray(m.boxes0[j:j + 1]), np.ones(1), pose.origin,
                              pose.centre, pose.rotation, pose.velocity, pose.omega, pose.acceleration,
                              pose.alpha, gravity, tab, 1, work, *fields, flux)

    def _add_wall_flux(self, out: RateArrays, rho: np.ndarray, h: np.ndarray, walls: WallFields,
                       flux: np.ndarray) -> None:
        """The continuity wall term of walls that move (``per_wall``): the rate loop has
        -2 rho_a v_a . grad gamma_a / gamma_a; the walls' velocities add 2 rho_a sum_w v_w . grad gamma_a,w /
        gamma_a (``flux``; :data:`rbcsph.physics.rates.WALL_CONTINUITY`), so the term is that of the velocity
        relative to each wall, to the particles that got the wall terms (not those whose kernel gradient was
        corrected), and its share of dh/dt with a variable h."""
        extra = np.where(out.corrected == 0, self.params.grad_scale * WALL_CONTINUITY * rho * flux / walls.gamma, 0.0)
        drho, dh = out.drho, out.dh  # (in place: out is a named tuple)
        drho += extra
        if self.case.solver.variable_h:
            dh -= h / (3.0 * rho) * extra

    def _shepard(self) -> None:
        st = self.state
        every = self.case.solver.shepard_every
        if every and self.step_count > 0 and self.step_count % every == 0:
            out = st.scratch("rho_shepard", st.rho)
            self._ensure_neighbours(st.h)
            nb = self.neighbours
            if self.params.diffusion == FOURTAKAS and self.case.solver.formulation == "standard":
                # the hydrostatic part of the density kept out of the average, as in the Fourtakas diffusion
                prm = self.params
                rho_h = st.scratch("rho_hydrostatic", st.rho)
                hydrostatic_densities(st.pos, prm.rho0, prm.tait_b, prm.gamma, prm.hydro_gx, prm.hydro_gy,
                                      prm.hydro_gz, prm.hydro_ref, rho_h)
                shepard_filter_dynamic(st.pos, st.rho, rho_h, st.mass, st.h, nb.offsets, nb.indices,
                                       self.const.kid, self.const.support, out)
            else:
                shepard_filter(st.pos, st.rho, st.mass, st.h, nb.offsets, nb.indices, self.const.kid,
                               self.const.support, out)
            modify_filtered_density(st.drho, st.dh, st.rho, out, st.p_fixed)
            before = self.energy.internal(self) if self.energy is not None else 0.0
            st.rho[:] = out
            if self.energy is not None:
                self.energy.record_stage("shepard", before, self.energy.internal(self))

    def _shift(self) -> None:
        """The particle-shifting stage (``solver.shifting``; :mod:`rbcsph.physics.shifting`): every centre moved by
        its shift, computed at the present positions with the wall fields of the step's last rates (at
        these positions); velocities, densities and h unchanged. With ``solver.shifting.surface =
        "detected"`` the particles held at P = 0 from the next step on are those detected on the surface
        (lambda < ``lambda_surface``). Nothing when shifting is off."""
        settings = self.case.solver.shifting
        if not settings.enabled:
            return
        st = self.state
        self._ensure_neighbours(st.h)
        before = self.energy.total(self) if self.energy is not None else 0.0
        shift_particles(self._all_rows(), st.pos, st.mass, st.rho, st.h, self.neighbours, self.const.kid,
                        self.const.support, settings, self.const.c0, self.dt, self.const.spacing,
                        self.const.radius, self.wall_terms(refresh=False), self.planes, self.boxes,
                        shift_work(st))
        if self.energy is not None:
            self.energy.record_stage("shifting", before, self.energy.total(self))
        if settings.surface == "detected":
            np.less(st.work["shift_lambda"], settings.lambda_surface, out=st.p_fixed, casting="unsafe")

    def _drift(self) -> None:
        st = self.state
        s = self.case.solver
        if self.energy is not None:
            self.energy.before_drift(self)
        for observer in self.drift_observers:
            observer.before_drift(self)
        if self.wall_motion is not None:
            bad = self._drift_moving()
        else:
            bad = walls.collide_particles(st.pos, st.vel, self.dt, self.const.radius, self.planes, self.boxes,
                                          s.cr, s.cf, s.max_collision_passes, st.ncoll)
        if self.energy is not None:
            self.energy.after_drift(self)
        for observer in self.drift_observers:
            observer.after_drift(self)
        if bad >= 0:
            raise CollisionError(
                f"particle {st.ids[bad]} needed more than {s.max_collision_passes} collision passes in step "
                f"{self.step_count + 1} (t = {self.time + self.dt:.6g} s) at {st.pos[bad].tolist()}: "
                "the step is too long for the domain (reduce solver.dt)")

    def _drift_moving(self) -> int:
        """The drift with moving walls: from their place at t_n to t_n+1 (walls.collide_moving_walls);
        ``planes``, ``boxes`` are then those at t_n+1."""
        st = self.state
        s = self.case.solver
        motion = self.wall_motion
        t1 = (self.step_count + 1) * self.dt
        planes1, boxes1 = motion.walls_at(t1)
        if motion.any_rotates and not motion.tank_alone_rotates:  # each wall in its own turning frame
            plane_frames, box_frames = motion.step_frames(self.time, t1)
            bad = walls.collide_rotating_walls(st.pos, st.vel, self.dt, self.const.radius, motion.planes0,
                                               plane_frames, motion.boxes0, box_frames, s.cr, s.cf,
                                               s.max_collision_passes, st.ncoll)
            self.planes, self.boxes = planes1, boxes1
            return bad
        if motion.rotates:
            turn = (motion.tank_pose(self.time), motion.tank_pose(t1))
            planes0, boxes0 = motion.planes0, motion.boxes0
        else:
            turn, planes0, boxes0 = None, self.planes, self.boxes
        bad = walls.collide_moving_walls(st.pos, st.vel, self.dt, self.const.radius, planes0, planes1, boxes0,
                                         boxes1, s.cr, s.cf, s.max_collision_passes, st.ncoll, rotation=turn)
        self.planes, self.boxes = planes1, boxes1
        return bad

    def _check(self) -> None:
        st = self.state
        bad = first_invalid(st.pos, st.vel, st.rho, st.h)
        if bad < 0:
            speed2 = fastest(st.vel)
            if speed2 <= (BLOWUP_SPEED * self.const.c0) ** 2:
                return
            bad = int(np.argmax(np.einsum("ij,ij->i", st.vel, st.vel)))
            what = f"speed {math.sqrt(speed2):.4g} m/s above {BLOWUP_SPEED} c0 (blow-up)"
        else:
            what = "a non-finite or non-positive value (NaN/inf, density or h <= 0)"
        raise SimulationError(
            f"step {self.step_count} (t = {self.time:.6g} s): particle {st.ids[bad]} has {what}; "
            f"position {st.pos[bad].tolist()}, velocity {st.vel[bad].tolist()}, density {st.rho[bad]:.6g}")

    # ----------------------------------------------------------------------------------------------
    def step(self) -> None:
        """Advance one time step (see the module docstring for the order)."""
        if self.case.solver.integrator == "symplectic":
            self._step_symplectic()
        else:
            self._step_euler()
        self._check()

    def _step_euler(self) -> None:
        st = self.state
        t0 = _time.perf_counter()
        self._refresh_neighbours()
        t1 = _time.perf_counter()
        self._shepard()
        self._flags(st.h)
        t2 = _time.perf_counter()
        if self.case.solver.pair_cache == "off":
            self._rates(st.vel, st.rho, st.h, CONTINUITY)  # drho, dh at t_n (no pressure needed)
            kick_density(st.rho, st.h, st.drho, st.dh, self.dt)
            self._ensure_neighbours(st.h)                # the list must cover h_{n+1} too
            self._pressure_and_flags(st.rho, st.h)       # pressure of the new density
            self._rates(st.vel, st.rho, st.h, MOMENTUM)    # acceleration with rho_{n+1}, h_{n+1}
            t3 = _time.perf_counter()
            kick_velocity(st.vel, st.acc, self.dt)
        else:
            self._rates(st.vel, st.rho, st.h, CONTINUITY, STORE)  # drho, dh at t_n; kernel values kept
            kick_scalar(st.rho, st.drho, self.dt)
            self._pressure_and_flags(st.rho, st.h)       # pressure of the new density
            self._rates(st.vel, st.rho, st.h, MOMENTUM, REUSE)  # acceleration with rho_{n+1}, h_n
            t3 = _time.perf_counter()
            kick_velocity(st.vel, st.acc, self.dt)
            kick_scalar(st.h, st.dh, self.dt)
        self._shift()
        t4 = _time.perf_counter()
        self._drift()
        t5 = _time.perf_counter()
        self.step_count += 1
        self._account(t1 - t0, t3 - t2, t5 - t4, (t2 - t1) + (t4 - t3))

    def _step_symplectic(self) -> None:
        st = self.state
        dt = self.dt
        t0 = _time.perf_counter()
        if not self._rates_fresh:  # first step: rates of the initial state
            self._refresh_neighbours()
            self._pressure_and_flags(st.rho, st.h)
            self._rates(st.vel, st.rho, st.h)
        kick(st.vel, st.rho, st.h, st.acc, st.drho, st.dh, 0.5 * dt)
        t1 = _time.perf_counter()
        self._drift()
        t2 = _time.perf_counter()
        self.step_count += 1
        self._refresh_neighbours()
        t3 = _time.perf_counter()
        vel_p = st.scratch("vel_pred", st.vel)
        rho_p = st.scratch("rho_pred", st.rho)
        h_p = st.scratch("h_pred", st.h)
        predict(st.vel, st.rho, st.h, st.acc, st.drho, st.dh, 0.5 * dt, vel_p, rho_p, h_p)
        self._ensure_neighbours(h_p)  # the rates use the predicted h
        self._pressure_and_flags(rho_p, h_p)
        t4 = _time.perf_counter()
        self._rates(vel_p, rho_p, h_p)
        t5 = _time.perf_counter()
        kick(st.vel, st.rho, st.h, st.acc, st.drho, st.dh, 0.5 * dt)
        self._shepard()
        self._shift()
        self._rates_fresh = True
        t6 = _time.perf_counter()
        self._account(t3 - t2, t5 - t4, t2 - t1, (t1 - t0) + (t4 - t3) + (t6 - t5))

    def _account(self, nb: float, rates: float, collisions: float, other: float) -> None:
        """Add a step's phase times; the wall integrals, timed inside the rates, are taken out of them."""
        wall, self._wall_seconds = self._wall_seconds, 0.0
        self.timers.neighbours += nb
        self.timers.rates += rates - wall
        self.timers.wall_integrals += wall
        self.timers.collisions += collisions
        self.timers.other += other

    # ----------------------------------------------------------------------------------------------
    def run(self, t_end: float | None = None, callbacks: Iterable[Callable[["Simulation"], None]] = (),
            progress: Callable[["Simulation"], None] | None = None) -> None:
        """Step until ``t_end`` (default: the case's), calling each callback after every step."""
        t_end = self.case.solver.t_end if t_end is None else t_end
        n_end = int(round(t_end / self.dt))
        callbacks = list(callbacks)
        while self.step_count < n_end:
            self.step()
            for cb in callbacks:
                cb(self)
            if progress is not None:
                progress(self)

    # ----------------------------------------------------------------------------------------------
    def fields(self) -> dict[str, np.ndarray]:
        """Output fields in the original particle order (``ids`` 0..N-1), SI units."""
        st = self.state
        order = np.argsort(st.ids, kind="stable")
        speed = np.sqrt(np.einsum("ij,ij->i", st.vel, st.vel))
        p = np.empty_like(st.rho)
        update_pressure(st.rho, st.p_fixed, self.case.physics.rho0, self.const.b, self.case.solver.gamma,
                        self.const.p_min, p)
        out = {
            "velocity": st.vel[order], "speed": speed[order], "density": st.rho[order],
            "smoothing_length": st.h[order], "free_surface": st.p_fixed[order].astype(np.int32),
            "collisions": st.ncoll[order], "kernel_corrected": st.corrected[order].astype(np.int32),
        }
        pos = st.pos[order]
        top = free_surface_height(self.case)
        hydro = self.case.physics.rho0 * self.const.g * (top - pos[:, 2])
        if self.case.solver.formulation == "modified":
            out["modified_pressure"] = p[order]
            out["pressure"] = p[order] + hydro
        else:
            out["pressure"] = p[order]
            out["modified_pressure"] = p[order] - hydro
        out["position"] = pos
        return out
