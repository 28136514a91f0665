"""The per-particle stages of the recipe's step on the GPU, each a kernel around the ``@njit`` function its CPU
loop calls (one source, :mod:`rbcsph.gpu.target`): grid-stride loops over the particles, the iteration of
particle ``a`` writing only particle ``a``'s entries.

===========================  ==================================================  ====================================
device function              per-particle body (the CPU loop that calls it)      writes
===========================  ==================================================  ====================================
:func:`kick`                 ``integrators.kick_particle`` (``kick``)            vel, rho, h
:func:`predict`              ``integrators.predict_particle`` (``predict``)      vel_out, rho_out, h_out
:func:`pressure`             ``modifiers.particle_pressure``                     p
                             (``update_pressure``: Tait, surface hold, p_min)
:func:`limits_and_checks`    ``time_step.particle_times``, ``state.row_norm2``,  a :class:`StageWork` (a few
                             ``state.particle_valid`` (``particle_limits``,      numbers), reduced per block
                             ``fastest``, ``first_invalid``)
:func:`shepard_dynamic`      ``corrections.hydrostatic_density``,                rho_h, rho_out, then rho; drho,
                             ``corrections.shepard_dynamic_density``,            dh of the held particles
                             ``modifiers.modify_filtered_particle``
:func:`collide`              ``collisions.collide_particle`` (the two passes     pos, vel, ncoll
                             of ``collide_particles`` for one particle)
===========================  ==================================================  ====================================

Each function here takes device arrays (the layout and dtypes of :class:`rbcsph.solver.state.ParticleState`)
and scalars, launches its kernels and allocates nothing: the few numbers a reduction returns go through a
:class:`StageWork` made once, the walls' arrays through a :class:`RestingWalls` made once.

Reductions (:func:`limits_and_checks`, :func:`collide`): each block reduces its threads' values in shared
memory and one thread of the block makes one atomic min or max; a min or max is exact in any order, so the
results are those of the CPU's reductions whatever the launch. NaN: the minima propagate a NaN as ``np.min``
does (a block that found one raises a flag, the host returns NaN), so the :class:`StepLimits` are the CPU's.

On a GPU the physics is compiled by NVVM, which contracts ``a * b + c`` into fused multiply-adds and has
its own ``pow``; the simulator's results are the CPU's bit for bit (what the tests check), a GPU's may differ
by rounding.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import cuda, float64, int64

from rbcsph.gpu.target import BLOCK, blocks, shared
from rbcsph.physics.corrections import hydrostatic_density, shepard_dynamic_density
from rbcsph.physics.modifiers import modify_filtered_particle, particle_pressure
from rbcsph.solver.integrators import kick_particle, predict_particle
from rbcsph.solver.state import particle_valid, row_norm2
from rbcsph.solver.time_step import StepLimits, limits_of, particle_times
from rbcsph.walls.collisions import collide_particle, contact_offsets

__all__ = ["StageWork", "RestingWalls", "kick", "predict", "pressure", "limits_and_checks", "shepard_dynamic",
           "collide"]

_kick = shared(kick_particle)
_predict = shared(predict_particle)
_pressure = shared(particle_pressure)
_times = shared(particle_times)
_norm2 = shared(row_norm2)
_valid = shared(particle_valid)
_hydrostatic = shared(hydrostatic_density)
_shepard = shared(shepard_dynamic_density)
_hold = shared(modify_filtered_particle)
_collide = shared(collide_particle)

# slots of StageWork.d_real / d_int
_ACOUSTIC, _FORCE, _H, _SPEED2 = 0, 1, 2, 3        # minima (3) and a maximum
_FIRST, _NAN_ACOUSTIC, _NAN_FORCE, _NAN_H = 0, 1, 2, 3  # a smallest index, NaN flags of the minima


class StageWork:
    """The few numbers a reduction kernel returns: ``d_real`` (4,) float64 and ``d_int`` (4,) int64 on the
    device and their host copies ``real``, ``ints`` (made once, used by every step)."""

    def __init__(self):
        self.real = np.zeros(4)
        self.ints = np.zeros(4, dtype=np.int64)
        self.d_real = cuda.to_device(self.real)
        self.d_int = cuda.to_device(self.ints)

    def fetch(self) -> None:
        """Copy the device's numbers into ``real`` and ``ints``."""
        self.d_real.copy_to_host(self.real)
        self.d_int.copy_to_host(self.ints)


class RestingWalls(NamedTuple):
    """Walls at rest on the device: ``planes`` (P, 6), their contact offsets ``P.n + r``
    (:func:`rbcsph.walls.collisions.contact_offsets`, computed once on the host by the same function as the
    CPU's collisions), ``boxes`` (B, 6) and an empty ``(0, 3)`` path (no path recorded)."""

    planes: object
    offsets: object
    boxes: object
    no_path: object

    @classmethod
    def to_device(cls, planes: np.ndarray, boxes: np.ndarray, radius: float) -> "RestingWalls":
        planes = np.ascontiguousarray(planes, dtype=np.float64).reshape(-1, 6)
        boxes = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 6)
        offsets = np.empty(planes.shape[0])
        contact_offsets(planes, float(radius), offsets)
        return cls(cuda.to_device(planes), cuda.to_device(offsets), cuda.to_device(boxes),
                   cuda.to_device(np.empty((0, 3))))


# --------------------------------------------------------------------------------------------------
# Integrators and pressure
# --------------------------------------------------------------------------------------------------
@cuda.jit
def _kick_kernel(vel, rho, h, acc, drho, dh, dt):
    for a in range(cuda.grid(1), vel.shape[0], cuda.gridsize(1)):
        _kick(a, vel, rho, h, acc, drho, dh, dt)


@cuda.jit
def _predict_kernel(vel, rho, h, acc, drho, dh, dt, vel_out, rho_out, h_out):
    for a in range(cuda.grid(1), vel.shape[0], cuda.gridsize(1)):
        _predict(a, vel, rho, h, acc, drho, dh, dt, vel_out, rho_out, h_out)


@cuda.jit
def _pressure_kernel(rho, p_fixed, rho0, b, gamma, p_min, p):
    for a in range(cuda.grid(1), rho.shape[0], cuda.gridsize(1)):
        _pressure(a, rho, p_fixed, rho0, b, gamma, p_min, p)


def kick(d_vel, d_rho, d_h, d_acc, d_drho, d_dh, dt: float) -> None:
    """v += dt a, rho += dt drho, h += dt dh on the device (:func:`rbcsph.solver.integrators.kick`)."""
    n = d_vel.shape[0]
    _kick_kernel[blocks(n), BLOCK](d_vel, d_rho, d_h, d_acc, d_drho, d_dh, float(dt))


def predict(d_vel, d_rho, d_h, d_acc, d_drho, d_dh, dt: float, d_vel_out, d_rho_out, d_h_out) -> None:
    """vel_out = vel + dt a, likewise rho and h, on the device (:func:`rbcsph.solver.integrators.predict`)."""
    n = d_vel.shape[0]
    _predict_kernel[blocks(n), BLOCK](d_vel, d_rho, d_h, d_acc, d_drho, d_dh, float(dt), d_vel_out, d_rho_out,
                                      d_h_out)


def pressure(d_rho, d_p_fixed, rho0: float, b: float, gamma: float, p_min: float, d_p) -> None:
    """p = Tait(rho) with the held surface (``p_fixed``, uint8, all 0 without ``free_surface_zero_pressure``)
    and the floor ``p_min`` (-inf: none), on the device (:func:`rbcsph.physics.modifiers.update_pressure`)."""
    n = d_rho.shape[0]
    _pressure_kernel[blocks(n), BLOCK](d_rho, d_p_fixed, float(rho0), float(b), float(gamma), float(p_min), d_p)


# --------------------------------------------------------------------------------------------------
# The step's limits and the state's checks: one kernel, block reductions
# --------------------------------------------------------------------------------------------------
@cuda.jit(device=True)
def _min_nan(x, y):
    """min(x, y), NaN if either is NaN (as np.min)."""
    if x != x or x < y:
        return x
    return y


@cuda.jit
def _reset_limits(real, ints, n):
    real[_ACOUSTIC] = math.inf
    real[_FORCE] = math.inf
    real[_H] = math.inf
    real[_SPEED2] = 0.0
    ints[_FIRST] = n
    ints[_NAN_ACOUSTIC] = 0
    ints[_NAN_FORCE] = 0
    ints[_NAN_H] = 0


@cuda.jit
def _limits_kernel(vel, acc, rho, h, pos, rho0, c0, gamma, real, ints):
    s_acoustic = cuda.shared.array(BLOCK, float64)
    s_force = cuda.shared.array(BLOCK, float64)
    s_h = cuda.shared.array(BLOCK, float64)
    s_speed2 = cuda.shared.array(BLOCK, float64)
    s_first = cuda.shared.array(BLOCK, int64)
    t = cuda.threadIdx.x
    n = h.shape[0]
    # each thread's share (grid-strided), then a tree per block
    m_acoustic = math.inf
    m_force = math.inf
    m_h = math.inf
    m_speed2 = 0.0
    m_first = n
    for a in range(cuda.grid(1), n, cuda.gridsize(1)):
        acoustic, force = _times(a, vel, acc, rho, h, rho0, c0, gamma)
        m_acoustic = _min_nan(m_acoustic, acoustic)
        m_force = _min_nan(m_force, force)
        m_h = _min_nan(m_h, h[a])
        m_speed2 = max(m_speed2, _norm2(vel, a))
        if m_first == n and not _valid(a, pos, vel, rho, h):
            m_first = a  # the first invalid of this thread's share (its indices ascend)
    s_acoustic[t] = m_acoustic
    s_force[t] = m_force
    s_h[t] = m_h
    s_speed2[t] = m_speed2
    s_first[t] = m_first
    cuda.syncthreads()
    half = BLOCK // 2
    while half > 0:
        if t < half:
            s_acoustic[t] = _min_nan(s_acoustic[t], s_acoustic[t + half])
            s_force[t] = _min_nan(s_force[t], s_force[t + half])
            s_h[t] = _min_nan(s_h[t], s_h[t + half])
            s_speed2[t] = max(s_speed2[t], s_speed2[t + half])
            s_first[t] = min(s_first[t], s_first[t + half])
        cuda.syncthreads()
        half //= 2
    if t == 0:
        if s_acoustic[0] != s_acoustic[0]:
            cuda.atomic.max(ints, _NAN_ACOUSTIC, 1)
        else:
            cuda.atomic.min(real, _ACOUSTIC, s_acoustic[0])
        if s_force[0] != s_force[0]:
            cuda.atomic.max(ints, _NAN_FORCE, 1)
        else:
            cuda.atomic.min(real, _FORCE, s_force[0])
        if s_h[0] != s_h[0]:
            cuda.atomic.max(ints, _NAN_H, 1)
        else:
            cuda.atomic.min(real, _H, s_h[0])
        cuda.atomic.max(real, _SPEED2, s_speed2[0])
        cuda.atomic.min(ints, _FIRST, s_first[0])


def limits_and_checks(d_vel, d_acc, d_rho, d_h, d_pos, rho0: float, c0: float, gamma: float, nu: float,
                      cfl: float, work: StageWork) -> tuple[StepLimits, float, int]:
    """``(limits, speed2_max, first_invalid)`` of the state on the device, in one kernel: the step's limits
    as :func:`rbcsph.solver.time_step.step_limits` gives them (the same :class:`StepLimits`, for the host's
    ``adaptive_dt``), the largest speed^2 (:func:`rbcsph.solver.state.fastest`; meaningful when no particle
    is invalid) and the smallest index of a particle with a NaN/inf or a density or h <= 0, -1 if none
    (:func:`rbcsph.solver.state.first_invalid`)."""
    n = d_h.shape[0]
    if n == 0:
        return StepLimits(math.inf, math.inf, math.inf), 0.0, -1
    _reset_limits[1, 1](work.d_real, work.d_int, n)
    _limits_kernel[blocks(n), BLOCK](d_vel, d_acc, d_rho, d_h, d_pos, float(rho0), float(c0), float(gamma),
                                     work.d_real, work.d_int)
    work.fetch()
    real, ints = work.real, work.ints
    acoustic = math.nan if ints[_NAN_ACOUSTIC] else float(real[_ACOUSTIC])
    force = math.nan if ints[_NAN_FORCE] else float(real[_FORCE])
    h_min = math.nan if ints[_NAN_H] else float(real[_H])
    first = int(ints[_FIRST])
    return limits_of(acoustic, force, h_min, nu, cfl), float(real[_SPEED2]), -1 if first == n else first


# --------------------------------------------------------------------------------------------------
# The dynamic Shepard filter
# --------------------------------------------------------------------------------------------------
@cuda.jit
def _hydrostatic_kernel(pos, rho0, b, gamma, gx, gy, gz, g_dot_xs, rho_h):
    for a in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        rho_h[a] = _hydrostatic(a, pos, rho0, b, gamma, gx, gy, gz, g_dot_xs)


@cuda.jit
def _shepard_kernel(pos, rho, rho_h, mass, h, n_spans, offsets, indices, cell_start, cell_of, dims, kid,
                    support, drho, dh, p_fixed, rho_out):
    for a in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        rho_out[a] = _shepard(a, pos, rho, rho_h, mass, h, n_spans, offsets, indices, cell_start, cell_of, dims,
                              kid, support)
        _hold(a, drho, dh, rho, rho_out, p_fixed)


def shepard_dynamic(d_pos, d_rho, d_mass, d_h, d_drho, d_dh, d_p_fixed, n_spans: int, d_offsets, d_indices,
                    d_cell_start, d_cell_of, d_dims, kid: int, support: float, rho0: float, b: float,
                    gamma: float, gx: float, gy: float, gz: float, g_dot_xs: float, d_rho_h, d_rho_out) -> None:
    """The dynamic Shepard filter on the device, as the CPU's stage does it: the hydrostatic densities
    (:func:`rbcsph.physics.corrections.hydrostatic_densities`) into ``d_rho_h``, the filter
    (:func:`rbcsph.physics.corrections.shepard_filter_dynamic`) into ``d_rho_out`` with override 3
    (:func:`rbcsph.physics.modifiers.modify_filtered_density`: held particles keep rho, no rates), then
    ``rho = rho_out``. Neighbours: the spans of :func:`rbcsph.solver.cells.neighbour_span` (``n_spans``,
    ``offsets``, ``indices``, ``cell_start``, ``cell_of``, ``dims``: cells, CELL_SPANS, with ``offsets`` and
    ``indices`` empty; or a CSR list, LISTED_SPANS, ``dims`` empty). ``gx, gy, gz, g_dot_xs``: the
    hydrostatic reference of the rates (``RateParams.hydro_*``)."""
    n = d_pos.shape[0]
    grid = blocks(n)
    _hydrostatic_kernel[grid, BLOCK](d_pos, float(rho0), float(b), float(gamma), float(gx), float(gy), float(gz),
                                     float(g_dot_xs), d_rho_h)
    _shepard_kernel[grid, BLOCK](d_pos, d_rho, d_rho_h, d_mass, d_h, int(n_spans), d_offsets, d_indices,
                                 d_cell_start, d_cell_of, d_dims, int(kid), float(support), d_drho, d_dh,
                                 d_p_fixed, d_rho_out)
    d_rho.copy_to_device(d_rho_out)


# --------------------------------------------------------------------------------------------------
# Collisions with walls at rest
# --------------------------------------------------------------------------------------------------
@cuda.jit
def _reset_first(ints, n):
    ints[_FIRST] = n


@cuda.jit
def _collide_kernel(pos, vel, dt, radius, planes, offsets, boxes, cr, cf, max_passes, ncoll, no_path, ints):
    for a in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        if _collide(a, pos, vel, dt, radius, planes, offsets, boxes, cr, cf, max_passes, ncoll, no_path) != 0:
            cuda.atomic.min(ints, _FIRST, int64(a))


def collide(d_pos, d_vel, dt: float, radius: float, walls: RestingWalls, cr: float, cf: float, max_passes: int,
            d_ncoll, work: StageWork) -> int:
    """The drift with the collision rules on the device (:func:`rbcsph.walls.collisions.collide_particles`,
    walls at rest): pos, vel and ncoll (int32) of every particle; -1, or the smallest index of a particle
    still crossing a wall after ``max_passes`` passes (``ncoll = -1``)."""
    n = d_pos.shape[0]
    if n == 0:
        return -1
    _reset_first[1, 1](work.d_int, n)
    _collide_kernel[blocks(n), BLOCK](d_pos, d_vel, float(dt), float(radius), walls.planes, walls.offsets,
                                      walls.boxes, float(cr), float(cf), int(max_passes), d_ncoll, walls.no_path,
                                      work.d_int)
    work.d_int.copy_to_host(work.ints)
    first = int(work.ints[_FIRST])
    return -1 if first == n else first
