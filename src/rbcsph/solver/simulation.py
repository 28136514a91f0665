"""The time loop: one SPH step as a pipeline of stages, and a run with callbacks.

A :class:`Simulation` holds the case, the particle state (:mod:`rbcsph.solver.state`), the neighbour list and
the walls (:mod:`rbcsph.walls.system`: one regime, chosen at set-up). The paper's step
(:meth:`Simulation.step`, integrator ``euler``) is these stages, each a method that names its inputs:

1. **neighbours** (:mod:`rbcsph.solver.search`): the Verlet list, rebuilt only when a particle has used up its
   skin, the particles re-sorted by cell every ``REORDER_EVERY`` steps;
2. **modifiers before the rates**: the Shepard filter every ``shepard_every`` steps (the held free surface
   keeps its density: :mod:`rbcsph.physics.modifiers`); which particles get the kernel-gradient correction;
3. **walls**: the walls' frame at t_n (a moving tank's) and, with the wall integrals, the wall fields gamma,
   grad gamma and the hydrostatic moment of every particle (:meth:`rbcsph.walls.system.WallSystem.fields`);
4. **rates**: the continuity and smoothing-length rates (the gather loop of :mod:`rbcsph.physics.rates`, which
   keeps each pair's kernel gradient: ``solver.pair_cache``) and their modifiers (free-surface hold,
   tension hold); rho advanced by dt; the pressure of the new density from the Tait equation with its holds;
   the momentum rates (a second gather loop over the same pairs);
5. **integration**: v advanced by dt, then h (:mod:`rbcsph.solver.integrators`); particle shifting where
   ``solver.shifting`` asks for it (:mod:`rbcsph.physics.shifting`);
6. **collisions**: the drift with the reflective boundary conditions, the walls going from t_n to t_n+1
   (:meth:`rbcsph.walls.system.WallSystem.collide`; paper section 2);
7. **checks**: no NaN, no blow-up; the time advances. Output is the runner's (:mod:`rbcsph.solver.runner`), from
   :meth:`Simulation.fields`.

The ``symplectic`` integrator splits 5 into two half kicks around 6 and evaluates both rates in one sweep
at the predicted state; its Shepard filter and shift come last. :meth:`Simulation.rates` gives the rates of
a state without stepping.

The time step: with ``solver.time_step = "fixed"`` every step is ``solver.dt`` and the time is step x dt
(no accumulated round-off); with ``"adaptive"`` (symplectic only) each step's dt is chosen at its start from
the state and its rates (:mod:`rbcsph.solver.time_step`: acoustic, advective, force and viscous limits, at
most ``solver.dt``), shortened by :meth:`Simulation.run` to end on the next of its ``stops`` (the output
times), and the time is the sum of the steps, kept (and stored in the snapshots) as a value of its own.
"""

from __future__ import annotations

import math
import time as _time
from array import array
from dataclasses import dataclass, field
from typing import Callable, Iterable

import numpy as np

from rbcsph.config.models import Case
from rbcsph.errors import CollisionError, SimulationError
from rbcsph.physics.corrections import CORRECTION_MODE, correction_flags, hydrostatic_densities, shepard_filter, \
    shepard_filter_dynamic
from rbcsph.physics.free_surface import SURFACE, density_sweep_needs_correction, detect_free_surface
from rbcsph.physics.modifiers import modify_filtered_density, modify_rates, update_pressure
from rbcsph.physics.rates import (BOTH, CONTINUITY, FOURTAKAS, MOMENTUM, N_TERMS, NO_CACHE, REUSE, STORE, Neighbours,
                                  PairCache, Particles, RateArrays, RateParams, WallFields, add_wall_flux,
                                  compute_rates)
from rbcsph.physics.shifting import shift_particles, shift_work
from rbcsph.solver.output import Rates, particle_fields
from rbcsph.solver.timers import StepTimers
from rbcsph.solver.integrators import kick, kick_density, kick_scalar, kick_velocity, predict
from rbcsph.solver.neighbours import VerletList
from rbcsph.solver.search import ensure_neighbours, neighbours_covering, refresh_neighbours
from rbcsph.solver.setup import (Constants, check_stability, derived_constants, initial_particles, rate_params,
                                 wall_arrays)
from rbcsph.solver.state import ParticleState, fastest, first_invalid
from rbcsph.solver.time_step import STOP_TOLERANCE, StepLimits, adaptive_dt, landed_step, next_stop, reached, \
    step_limits
from rbcsph.walls.motion import WallMotion
from rbcsph.walls.system import WallSystem, wall_system


def _new_array(name: str, like: np.ndarray, shape: tuple | None = None) -> np.ndarray:
    """A new work array shaped like ``like`` or ``shape`` (the allocator of :meth:`Simulation.wall_terms`
    with ``own=True``; the run's kept arrays are :meth:`rbcsph.solver.state.ParticleState.scratch`)."""
    return np.empty(like.shape if shape is None else shape, dtype=like.dtype)


#: A particle faster than this many times c0 means the run has blown up.
BLOWUP_SPEED = 2.0


@dataclass
class Simulation:
    """A run of one case: the particles, the walls, and the step.

    >>> sim = Simulation.from_case(case)      # doctest: +SKIP
    >>> sim.run(t_end=0.1)                    # doctest: +SKIP
    """

    case: Case
    const: Constants
    state: ParticleState
    params: RateParams
    neighbours: VerletList
    #: the walls: their regime's collisions, wall fields and frame (:mod:`rbcsph.walls.system`)
    walls: WallSystem
    step_count: int = 0
    timers: StepTimers = field(default_factory=StepTimers)
    _rates_fresh: bool = False  # symplectic: rates of the current state are in state.acc/drho/dh
    _flags_cleared: int = -1    # correction off: the flags were zeroed (for this many particles)
    _pair_f: np.ndarray | None = None   # pair cache of the Euler step (kernel-gradient factor F) ...
    _pair_ap: np.ndarray | None = None  # ... and artificial-pressure factor, per neighbour-list entry
    _wall_seconds: float = 0.0  # time in the wall integrals since the last step's accounting
    _wall_flux: np.ndarray | None = None  # sum_w v_w . grad gamma_w of the last wall fields (moving walls)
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
    #: adaptive time step: the simulated time [s] (the sum of the steps; fixed: step x dt, not this) ...
    _time: float = 0.0
    #: ... the present step's dt (None: fixed, solver.dt) ...
    _dt: float | None = None
    #: ... the dt of every step this object took, the limits of the last one, and how many steps each limit
    #: set ("acoustic", "force", "viscous", "dt_max": solver.dt, "output": shortened to land on an output time)
    dt_taken: array = field(default_factory=lambda: array("d"))  # 8 bytes a step
    limits: StepLimits | None = None
    bound_by: dict = field(default_factory=dict)

    # ----------------------------------------------------------------------------------------------
    @classmethod
    def from_case(cls, case: Case) -> "Simulation":
        """Set up a case at t = 0 (refusing unstable time steps, particles outside the domain and moving walls
        this version cannot take)."""
        if case.solver.device == "cuda" and cls is Simulation:  # the step on a GPU (rbcsph.gpu.simulation)
            from rbcsph.gpu.simulation import CudaSimulation
            return CudaSimulation.from_case(case)
        const = derived_constants(case)
        if case.solver.time_step != "adaptive":  # adaptive: solver.dt is only the largest step
            check_stability(case, const)
        planes, boxes = wall_arrays(case)
        state = initial_particles(case, const, planes, boxes)
        params = rate_params(case, const)
        walls = wall_system(case, const, planes, boxes, params)
        if walls.motion is not None:  # the fluid starts at rest relative to the tank
            state.vel[:] = walls.motion.tank_velocity(state.pos, 0.0)
        return cls(case=case, const=const, state=state, params=params,
                   neighbours=VerletList(skin=case.solver.skin * const.spacing), walls=walls)

    @classmethod
    def from_snapshot(cls, case: Case, step: int, arrays: dict, time: float | None = None) -> "Simulation":
        """Rebuild a run from a snapshot written by :meth:`snapshot_arrays` (for ``--resume``) at step ``step``
        and time ``time`` (needed with the adaptive step, whose time is not step x dt)."""
        sim = cls.from_case(case)
        sim.state = ParticleState.from_arrays(arrays)
        sim.step_count = int(step)
        if sim.adaptive:
            if time is None:
                raise ValueError("Simulation.from_snapshot: an adaptive-step run (solver.time_step = 'adaptive') "
                                 "needs the snapshot's time")
            sim._time = float(time)
        sim.walls.move_to(sim.time)
        sim._rates_fresh = sim.case.solver.integrator == "symplectic" and step > 0
        sim.neighbours.invalidate()
        return sim

    # ----------------------------------------------------------------------------------------------
    @property
    def planes(self) -> np.ndarray:
        """The wall planes where they are now ``(P, 6)`` (:attr:`rbcsph.walls.system.WallSystem.planes`)."""
        return self.walls.planes

    @planes.setter
    def planes(self, value: np.ndarray) -> None:
        self.walls.planes = value

    @property
    def boxes(self) -> np.ndarray:
        """The box obstacles where they are now ``(B, 6)`` (a turning box: its bounding box)."""
        return self.walls.boxes

    @boxes.setter
    def boxes(self, value: np.ndarray) -> None:
        self.walls.boxes = value

    @property
    def wall_motion(self) -> WallMotion | None:
        """The walls' prescribed motion (None: all at rest)."""
        return self.walls.motion

    # ----------------------------------------------------------------------------------------------
    @property
    def adaptive(self) -> bool:
        """Whether the step is chosen by the flow (``solver.time_step = "adaptive"``)."""
        return self.case.solver.time_step == "adaptive"

    @property
    def dt(self) -> float:
        """The step [s]: ``solver.dt``; with the adaptive step, the one being taken (after a step: the last one
        taken; before the first: ``solver.dt``)."""
        return self.case.solver.dt if self._dt is None else self._dt

    @property
    def time(self) -> float:
        """Simulated time [s]: step × dt with the fixed step (no accumulated round-off); the sum of the steps
        with the adaptive one (each landing on an output time set to it exactly)."""
        return self._time if self.adaptive else self.step_count * self.dt

    @property
    def stop_tolerance(self) -> float:
        """An output time closer than this to the present time counts as reached [s]."""
        return STOP_TOLERANCE * self.case.solver.dt

    def snapshot_arrays(self) -> dict[str, np.ndarray]:
        """Everything needed to resume this run bit for bit (internal order, with ``ids``)."""
        return self.state.arrays()

    # ----------------------------------------------------------------------------------------------
    def _refresh_neighbours(self) -> None:
        refresh_neighbours(self.neighbours, self.state, self.step_count, self.const.support, self.dt,
                           self.const.spacing)

    def _ensure_neighbours(self, h: np.ndarray) -> None:
        ensure_neighbours(self.neighbours, self.state, h, self.const.support, self.dt, self.const.spacing)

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
        v_w = self._frame_now()
        if v_w is not None:  # the velocities relative to the tank
            vel_rates = st.scratch("vel_tank_frame", st.vel)
            np.subtract(vel, v_w, out=vel_rates)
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
            if walls_now is not None and self._wall_flux is not None:
                add_wall_flux(out, rho, h, walls_now.gamma, self._wall_flux, self.params.grad_scale,
                              self.case.solver.variable_h)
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
        if walls_now is not None and self._wall_flux is not None:
            add_wall_flux(out, part.rho, part.h, walls_now.gamma, self._wall_flux, self.params.grad_scale,
                          self.case.solver.variable_h)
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
        (:class:`rbcsph.walls.system.MovingTank`) the velocities are those relative to the tank and ``params``
        those of its frame now."""
        st = self.state
        vel = st.vel if vel is None else vel
        v_w = self._frame_now()
        if v_w is not None:
            vel = vel - v_w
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
        return neighbours_covering(self.neighbours, self.state.pos, h, self.const.support)

    def _frame_now(self) -> np.ndarray | None:
        """Bring ``params`` to the walls' frame of the present step (a moving tank's effective gravity in the
        Fourtakas reference: :meth:`rbcsph.walls.system.WallSystem.frame`); returns the velocity the rates take
        the particles' velocities relative to (None: the lab's)."""
        frame = self.walls.frame(self.step_count, self.time)
        if frame.params is not None:
            self.params = frame.params
        return frame.velocity

    def wall_terms(self, h: np.ndarray | None = None, refresh: bool = True, own: bool = False):
        """The :class:`~rbcsph.physics.rates.WallFields` (gamma, grad gamma, hydrostatic moment) of every
        particle at the present positions, for the boundary-integral wall model (None with collisions
        only), from the wall system (:meth:`rbcsph.walls.system.WallSystem.fields`; with moving walls their
        wall flux is kept for the continuity wall term). ``refresh=False`` returns those of the last call (the
        force sweep of the Euler step, at the positions and h of the density sweep); ``own=True`` computes
        them into new arrays (the run's work arrays untouched)."""
        if not self.walls.integrals:
            return None
        st = self.state
        alloc = _new_array if own else st.scratch
        fields = WallFields(alloc("wall_gamma", st.rho), alloc("wall_grad", st.acc), alloc("wall_hydro", st.acc))
        if refresh or own:
            t0 = _time.perf_counter()
            self._frame_now()
            self._wall_flux = self.walls.fields(st.pos, st.h if h is None else h, self.step_count, self.time,
                                                fields, alloc)
            if not own:
                self._wall_seconds += _time.perf_counter() - t0
        if self._wall_flux is not None:  # walls that move: their flux, for the Riemann solver's wall term
            fields = fields._replace(flux=self._wall_flux)
        return fields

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
        these positions); velocities, densities and h unchanged. Nothing when shifting is off."""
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

    def _drift(self, dt: float, t1: float) -> None:
        """The drift over the step of ``dt`` from the present time to ``t1``, with the collisions."""
        st = self.state
        if self.energy is not None:
            self.energy.before_drift(self)
        for observer in self.drift_observers:
            observer.before_drift(self)
        bad = self.walls.collide(st.pos, st.vel, dt, self.time, t1, st.ncoll)
        if self.energy is not None:
            self.energy.after_drift(self)
        for observer in self.drift_observers:
            observer.after_drift(self)
        if bad >= 0:
            raise self._collision_error(bad, t1)

    def _collision_error(self, bad: int, t1: float) -> CollisionError:
        """The error of particle ``bad`` (internal index) that needed too many collision passes in the step
        about to end at ``t1``."""
        st = self.state
        return CollisionError(
            f"particle {st.ids[bad]} needed more than {self.case.solver.max_collision_passes} collision passes in "
            f"step {self.step_count + 1} (t = {t1:.6g} s) at {st.pos[bad].tolist()}: "
            "the step is too long for the domain (reduce solver.dt)")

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
    def step(self, t_stop: float | None = None) -> None:
        """Advance one time step (see the module docstring for the order). ``t_stop``: with the adaptive step,
        a time the step must not pass (it ends exactly there when it would reach it; :meth:`run` gives the
        next output time); not read with the fixed step."""
        if self.case.solver.integrator == "symplectic":
            self._step_symplectic(t_stop)
        else:
            self._step_euler()
        self._check()

    def _next_step(self, t_stop: float | None) -> tuple[float, float]:
        """``(dt, t1)`` of the step about to be taken: ``solver.dt`` and (step + 1) x dt with the fixed step;
        with the adaptive one the step the present state and its rates allow
        (:func:`rbcsph.solver.time_step.step_limits`), at most ``solver.dt``, cut so as not to pass
        ``t_stop``, kept as :attr:`dt` and in :attr:`dt_taken`."""
        s = self.case.solver
        if not self.adaptive:
            return self.dt, (self.step_count + 1) * self.dt
        st = self.state
        work = (st.scratch("dt_acoustic", st.h), st.scratch("dt_force", st.h))
        return self._adaptive_step(step_limits(st.vel, st.acc, st.rho, st.h, self.case.physics.rho0, self.const.c0,
                                               s.gamma, self.case.physics.nu, s.cfl, work), t_stop)

    def _adaptive_step(self, limits: StepLimits, t_stop: float | None) -> tuple[float, float]:
        """``(dt, t1)`` of the adaptive step the present state's ``limits`` allow (:meth:`_next_step`), kept."""
        s = self.case.solver
        self.limits = limits
        dt = adaptive_dt(self.limits, s.dt)
        bound = "dt_max" if dt == s.dt else min(self.limits._fields, key=lambda k: getattr(self.limits, k))
        t0 = self._time
        if t_stop is None:
            t1 = t0 + dt
        else:
            cut, t1 = landed_step(t0, dt, t_stop, self.stop_tolerance)
            bound = "output" if cut < dt else bound
            dt = cut
        self.bound_by[bound] = self.bound_by.get(bound, 0) + 1
        self._dt = dt
        self.dt_taken.append(dt)
        return dt, t1

    def _step_euler(self) -> None:
        """The paper's step (forward Euler; the module docstring gives its stages)."""
        st, dt, phase = self.state, self.dt, self.timers.phase
        with phase("neighbours"):
            self._refresh_neighbours()
        with phase("other"):
            self._shepard()
            self._flags(st.h)
        with phase("rates"):
            if self.case.solver.pair_cache == "off":
                self._rates(st.vel, st.rho, st.h, CONTINUITY)  # drho, dh at t_n (no pressure needed)
                kick_density(st.rho, st.h, st.drho, st.dh, dt)
                self._ensure_neighbours(st.h)                 # the list must cover h_{n+1} too
                self._pressure_and_flags(st.rho, st.h)        # pressure of the new density
                self._rates(st.vel, st.rho, st.h, MOMENTUM)   # acceleration with rho_{n+1}, h_{n+1}
            else:
                self._rates(st.vel, st.rho, st.h, CONTINUITY, STORE)  # drho, dh at t_n; kernel values kept
                kick_scalar(st.rho, st.drho, dt)
                self._pressure_and_flags(st.rho, st.h)        # pressure of the new density
                self._rates(st.vel, st.rho, st.h, MOMENTUM, REUSE)  # acceleration with rho_{n+1}, h_n
        with phase("other"):
            kick_velocity(st.vel, st.acc, dt)
            if self.case.solver.pair_cache != "off":
                kick_scalar(st.h, st.dh, dt)
            self._shift()
        with phase("collisions"):
            self._drift(dt, (self.step_count + 1) * dt)
        self.step_count += 1
        self._account_walls()

    def _step_symplectic(self, t_stop: float | None = None) -> None:
        """The symplectic step: half kick, drift with the collisions, the rates at the predicted state in
        one sweep, half kick, then the Shepard filter and the shift. Its dt (:meth:`_next_step`) is chosen
        once the rates of the present state are known."""
        st, phase = self.state, self.timers.phase
        with phase("other"):
            if not self._rates_fresh:  # first step: rates of the initial state
                self._refresh_neighbours()
                self._pressure_and_flags(st.rho, st.h)
                self._rates(st.vel, st.rho, st.h)
            dt, t1 = self._next_step(t_stop)
            kick(st.vel, st.rho, st.h, st.acc, st.drho, st.dh, 0.5 * dt)
        with phase("collisions"):
            self._drift(dt, t1)
        self.step_count += 1
        self._time = t1
        with phase("neighbours"):
            self._refresh_neighbours()
        with phase("other"):
            vel_p = st.scratch("vel_pred", st.vel)
            rho_p = st.scratch("rho_pred", st.rho)
            h_p = st.scratch("h_pred", st.h)
            predict(st.vel, st.rho, st.h, st.acc, st.drho, st.dh, 0.5 * dt, vel_p, rho_p, h_p)
            self._ensure_neighbours(h_p)  # the rates use the predicted h
            self._pressure_and_flags(rho_p, h_p)
        with phase("rates"):
            self._rates(vel_p, rho_p, h_p)
        with phase("other"):
            kick(st.vel, st.rho, st.h, st.acc, st.drho, st.dh, 0.5 * dt)
            self._shepard()
            self._shift()
        self._rates_fresh = True
        self._account_walls()

    def _account_walls(self) -> None:
        """The wall integrals, timed inside the rates, are taken out of them."""
        wall, self._wall_seconds = self._wall_seconds, 0.0
        self.timers.rates -= wall
        self.timers.wall_integrals += wall

    # ----------------------------------------------------------------------------------------------
    def run(self, t_end: float | None = None, callbacks: Iterable[Callable[["Simulation"], None]] = (),
            progress: Callable[["Simulation"], None] | None = None, stops: Iterable[float] = ()) -> None:
        """Step until ``t_end`` (default: the case's), calling each callback after every step. The fixed step
        takes round(t_end / dt) steps in all; the adaptive one ends exactly at ``t_end``, and every step that
        would pass a multiple of one of the intervals ``stops`` [s] (the output times) ends on it."""
        t_end = self.case.solver.t_end if t_end is None else t_end
        callbacks = list(callbacks) + ([progress] if progress is not None else [])
        if not self.adaptive:
            n_end = int(round(t_end / self.dt))
            while self.step_count < n_end:
                self.step()
                for cb in callbacks:
                    cb(self)
            return
        intervals, tol = tuple(stops), self.stop_tolerance
        while not reached(self._time, t_end, tol):
            self.step(min([t_end, *(next_stop(self._time, every, tol) for every in intervals)]))
            for cb in callbacks:
                cb(self)

    # ----------------------------------------------------------------------------------------------
    def fields(self) -> dict[str, np.ndarray]:
        """Output fields in the original particle order (``ids`` 0..N-1), SI units
        (:func:`rbcsph.solver.output.particle_fields`); the ``free_surface`` mark is the held surface of
        paper 3.2 where it is held, else the surface as it is now (:meth:`detected_surface`)."""
        surface = None if self.case.solver.free_surface_zero_pressure else self.detected_surface()
        return particle_fields(self.state, self.case, self.const, surface)

    def detected_surface(self) -> np.ndarray:
        """1 (uint8, internal order) for the particles on the free surface now: the smallest eigenvalue of
        their renormalisation matrix, completed by the walls, below ``solver.shifting.lambda_surface``
        (:func:`rbcsph.physics.free_surface.detect_free_surface`; Sun et al. 2017). Nothing of the run
        changes."""
        st = self.state
        nbr = self.neighbours_covering(st.h)
        settings = self.case.solver.shifting
        _, _, cls = detect_free_surface(st.pos, st.mass, st.rho, st.h, nbr.offsets, nbr.indices, self.const.kid,
                                        self.const.support, self.wall_terms(own=True), self.planes, self.boxes,
                                        settings.lambda_surface, settings.lambda_near)
        return (cls == SURFACE).astype(np.uint8)
