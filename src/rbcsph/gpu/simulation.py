"""A run whose step runs on a GPU (``solver.device = "cuda"``): the recipe's step, its data kept on the device.

:class:`CudaSimulation` is a :class:`rbcsph.solver.simulation.Simulation` (the same set-up, output, restart and
Python API) whose :meth:`~CudaSimulation.step` runs on the device the stages of the CPU's symplectic step
(:meth:`Simulation._step_symplectic`), each a kernel that calls the CPU loop's own per-particle function
(:mod:`rbcsph.gpu.target`):

1. the adaptive dt from the limits of the present state (:func:`rbcsph.gpu.stages.limits_and_checks`, computed
   at the end of the previous step with the run's checks; the host's :meth:`Simulation._adaptive_step` picks dt);
2. half kick; drift with the collisions (walls at rest; :func:`rbcsph.gpu.stages.collide`);
3. the predicted state; the particles sorted by cell at its smoothing lengths (:class:`rbcsph.gpu.cells.DeviceCells`);
4. pressure (Tait, tension floor), wall fields (:class:`rbcsph.gpu.walls.DeviceWalls`), the rates in one sweep
   (:func:`rbcsph.gpu.rates.device_rates`) and their tension hold;
5. half kick; the dynamic Shepard filter every ``solver.shepard_every`` steps;
6. the limits of the next step and the checks (NaN, blow-up), in one reduction. A step copies back only a few
   numbers: the largest h (the cells' size), the collisions' failure index, these limits and checks. The particles come back to the host only when something reads :attr:`CudaSimulation.state` (the
   output, a probe, a test): the host state is then refreshed, and sent back before the next step.

What the device path does not run (moving walls, the paper's Euler step, shifting, ...) is refused when the
case is checked (:func:`rbcsph.gpu.support.check_device_support`). The sums run over the neighbours in the
cells' order, not the CPU list's, so a run agrees with the CPU's to round-off that grows as the flow mixes, not
bit for bit; two runs on one device are the same (no floating-point atomics).
"""

from __future__ import annotations

import numpy as np

from rbcsph.config.models import Case
from rbcsph.gpu import stages
from rbcsph.gpu.cells import DeviceCells
from rbcsph.gpu.rates import device_rates, hold_at_tension_limit
from rbcsph.gpu.state import DeviceState
from rbcsph.gpu.walls import DeviceWalls
from rbcsph.solver.cells import CELL_MARGIN, CELL_SPANS
from rbcsph.solver.simulation import BLOWUP_SPEED, Simulation
from rbcsph.solver.state import ParticleState


def device_nbytes(obj) -> int:
    """Bytes of the device arrays an object holds in its attributes (in lists, tuples, dicts among them; each
    counted once, views as their own size)."""
    seen, total = set(), 0

    def add(value):
        nonlocal total
        if isinstance(value, (list, tuple)):
            for v in value:
                add(v)
        elif isinstance(value, dict):
            for v in value.values():
                add(v)
        elif hasattr(value, "copy_to_host") and hasattr(value, "nbytes") and id(value) not in seen:  # a device array
            seen.add(id(value))
            total += int(value.nbytes)
    add(list(vars(obj).values()) if obj is not None and hasattr(obj, "__dict__") else [])
    return total


class CudaSimulation(Simulation):
    """A :class:`~rbcsph.solver.simulation.Simulation` stepped on a GPU (see the module docstring)."""

    @classmethod
    def from_case(cls, case: Case) -> "CudaSimulation":
        """Set up ``case`` as the CPU does, then its arrays on the device (refused with one line, before
        anything is built, where CUDA is not there or the case asks for what the device does not run)."""
        from rbcsph.gpu import require_cuda
        from rbcsph.gpu.support import check_device_support

        require_cuda()
        check_device_support(case)
        sim = super().from_case.__func__(cls, case)
        sim._set_up_device()
        return sim

    def _set_up_device(self) -> None:
        host = self.__dict__["_host"]
        self._device = DeviceState(host)
        self._dwalls = DeviceWalls(self.walls)
        # the collisions' walls (the planes of the tank and the case, the boxes), at rest
        self._resting = stages.RestingWalls.to_device(self.walls.planes, self.walls.boxes, self.const.radius)
        lo = np.asarray(self.case.tank.origin, dtype=float)
        self._cells = DeviceCells(host.n, lo, lo + np.asarray(self.case.tank.size, dtype=float))
        self._work = stages.StageWork()
        self._cell_size = 0.0
        self._next_limits = None
        self.__dict__["_host_stale"] = False
        self.__dict__["_device_stale"] = False

    # -- the host's view of the state --------------------------------------------------------------------
    @property
    def state(self) -> ParticleState:
        """The particle state on the host, copied from the device when it has stepped since (in the device's
        order, ``ids`` giving each row's particle). The caller may change it: it goes back to the device
        before the next step."""
        d = self.__dict__
        if d.get("_host_stale"):
            self._device.download(d["_host"])
            d["_host_stale"] = False
            self.neighbours.invalidate()  # the device's order is not the list's
        d["_device_stale"] = True
        return d["_host"]

    @state.setter
    def state(self, value: ParticleState) -> None:
        d = self.__dict__
        d["_host"] = value
        d["_host_stale"] = False
        d["_device_stale"] = True
        if "_device" in d and value.n != d["_device"].n:
            raise ValueError(f"a state of {value.n} particles for a device run of {d['_device'].n}")

    @property
    def device_bytes(self) -> int:
        """Bytes this run holds on the device: the particle arrays, the cells, the walls' tables."""
        return int(self._device.nbytes + device_nbytes(self._cells) + device_nbytes(self._dwalls)
                   + device_nbytes(self._work))

    def _on_device(self) -> DeviceState:
        """The device state, with the host's sent first if it may have changed."""
        d = self.__dict__
        if d.get("_device_stale"):
            self._device.upload(d["_host"])
            d["_device_stale"] = False
            self._next_limits = None
        return self._device

    # -- the stages ------------------------------------------------------------------------------------
    def _sort(self, dev: DeviceState, h) -> None:
        """The particles sorted by cell, cells at least the support of the largest of ``h`` wide."""
        self._cell_size = self.const.support * self._cells.max_of(h) * (1.0 + CELL_MARGIN)
        self._cells.sort(dev.pos, self._cell_size, dev.sorted_arrays())

    def _cover(self, dev: DeviceState, h) -> None:
        """Sort again if the cells are narrower than the support of ``h`` (h grew since the last sort)."""
        if self.const.support * self._cells.max_of(h) > self._cell_size:
            self._sort(dev, h)

    def _device_rates(self, dev: DeviceState, vel, rho, h) -> None:
        """Pressure, wall fields and rates at the present positions with ``vel``, ``rho``, ``h`` (the cells
        sorted), into dev.acc, dev.drho, dev.dh, then the tension hold."""
        s, c = self.case.solver, self.const
        stages.pressure(rho, dev.p_fixed, self.case.physics.rho0, c.b, s.gamma, c.p_min, dev.p)
        self._dwalls.fields(dev.pos, h, dev.gamma, dev.grad, dev.hydro)
        device_rates(self._cells, dev.pos, vel, rho, dev.mass, h, dev.p, dev.correct, dev.terms, self.params,
                     (dev.gamma, dev.grad, dev.hydro, dev.flux), (dev.drho, dev.acc, dev.dh, dev.corrected),
                     dev.no_list)
        hold_at_tension_limit(dev.drho, dev.dh, rho, c.rho_min)

    def _limits_and_checks(self, dev: DeviceState) -> None:
        """The next step's limits, and the checks of the state now (raises as the CPU's :meth:`_check`)."""
        s = self.case.solver
        limits, speed2, bad = stages.limits_and_checks(dev.vel, dev.acc, dev.rho, dev.h, dev.pos,
                                                       self.case.physics.rho0, self.const.c0, s.gamma,
                                                       self.case.physics.nu, s.cfl, self._work)
        self._next_limits = limits
        if bad >= 0 or speed2 > (BLOWUP_SPEED * self.const.c0) ** 2:
            self.__dict__["_host_stale"] = True
            Simulation._check(self)  # on the host copy: the CPU's message

    def _shepard_device(self, dev: DeviceState) -> None:
        every = self.case.solver.shepard_every
        if not (every and self.step_count > 0 and self.step_count % every == 0):
            return
        self._cover(dev, dev.h)
        cells, prm = self._cells, self.params
        stages.shepard_dynamic(dev.pos, dev.rho, dev.mass, dev.h, dev.drho, dev.dh, dev.p_fixed, CELL_SPANS,
                               dev.no_list, dev.no_list, cells.cell_start, cells.cell_of, cells.dims, self.const.kid,
                               self.const.support, prm.rho0, prm.tait_b, prm.gamma, prm.hydro_gx, prm.hydro_gy,
                               prm.hydro_gz, prm.hydro_ref, dev.rho_hydro, dev.rho_filtered)

    def step(self, t_stop: float | None = None) -> None:
        """One symplectic step on the device (the module docstring gives its stages; the CPU's is
        :meth:`Simulation._step_symplectic`)."""
        dev = self._on_device()
        s = self.case.solver
        if not self._rates_fresh:  # first step: the rates of the initial state
            self._sort(dev, dev.h)
            self._device_rates(dev, dev.vel, dev.rho, dev.h)
            self._rates_fresh = True
        if self._next_limits is None:
            self._limits_and_checks(dev)
        dt, t1 = self._adaptive_step(self._next_limits, t_stop)
        stages.kick(dev.vel, dev.rho, dev.h, dev.acc, dev.drho, dev.dh, 0.5 * dt)
        bad = stages.collide(dev.pos, dev.vel, dt, self.const.radius, self._resting, s.cr, s.cf,
                             s.max_collision_passes, dev.ncoll, self._work)
        if bad >= 0:
            self.__dict__["_host_stale"] = True
            raise self._collision_error(bad, t1)
        self.step_count += 1
        self._time = t1
        stages.predict(dev.vel, dev.rho, dev.h, dev.acc, dev.drho, dev.dh, 0.5 * dt, dev.vel_p, dev.rho_p, dev.h_p)
        self._sort(dev, dev.h_p)
        self._device_rates(dev, dev.vel_p, dev.rho_p, dev.h_p)
        stages.kick(dev.vel, dev.rho, dev.h, dev.acc, dev.drho, dev.dh, 0.5 * dt)
        self._shepard_device(dev)
        self.__dict__["_host_stale"] = True
        self._limits_and_checks(dev)
