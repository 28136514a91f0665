"""The adaptive time step (``solver.time_step = "adaptive"``, symplectic integrator only): each step as long
as the flow allows, at most ``solver.dt``, shortened to end on the next output time.

At the start of every step (the state x_n, v_n, rho_n, h_n and its rates a_n, known then) the step is

    dt = min( dt_max,                                                    solver.dt, the largest step
              cfl min_a h_a / (c_a + |v_a|),                             acoustic and advective
              cfl min_a sqrt(h_a / |a_a|),                               force
              0.125 min_a h_a^2 / nu )                                   viscous (nu > 0 only)

with the local sound speed of the Tait equation c_a = c0 (rho_a / rho0)^((gamma - 1) / 2) (c^2 = dP/drho)
and cfl = ``solver.cfl``. The first two are the criteria of Monaghan (1989, J. Comput. Phys. 82; 1992,
Annu. Rev. Astron. Astrophys. 30: dt <= 0.25 h / c and 0.25 sqrt(h / |f|)), the viscous one that of Morris,
Fox & Zhu (1997, J. Comput. Phys. 136: dt <= 0.125 h^2 / nu); taking the particle's own c + |v| in the
acoustic limit, rather than c0 and the largest speed apart, is the acoustic criterion of SPHinXsys's dual
criteria (Zhang, Rezavand & Hu 2020, "Dual-criteria time stepping for weakly compressible SPH", J. Comput.
Phys. 404, 109135: the acoustic step h / (c + |v|)_max inside the advection step h / |v|_max); here one step
takes the smallest of them all.

The limits are per-particle values (:func:`particle_limits`, a gather loop that writes only particle a's
entries) reduced by ``np.min``: a minimum is exact whatever the order, so the step does not depend on the
thread count, nor on the particles' order, and a resumed run (the state and its rates are in the snapshot)
takes the same steps as the run in one go.

Landing on the output times (:func:`next_stop`, :func:`landed_step`): a step that would end past the next
requested time (a snapshot, a time-series row, a probe sample, an energy sample, t_end: each at k x its
interval) ends at it; one that would leave less than a step to it is cut to half the way, so that no step
is much shorter than its neighbours.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from rbcsph.jit import njit, pnjit, prange
from rbcsph.physics.eos import local_sound_speed
from rbcsph.solver.state import row_norm2

#: A stop closer than this fraction of solver.dt to the present time counts as reached (the times k x
#: interval of two outputs can differ by a rounding: 3 x 0.1 against 0.3).
STOP_TOLERANCE = 1e-6
#: The viscous limit dt <= VISCOUS_FACTOR h^2 / nu (Morris et al. 1997).
VISCOUS_FACTOR = 0.125


class StepLimits(NamedTuple):
    """The limits of one step [s] (inf where a limit does not apply: no force, no viscosity)."""

    acoustic: float  # cfl min_a h_a / (c_a + |v_a|)
    force: float     # cfl min_a sqrt(h_a / |a_a|)
    viscous: float   # 0.125 min_a h_a^2 / nu

    def smallest(self) -> float:
        return min(self.acoustic, self.force, self.viscous)


@njit(inline="always")
def acoustic_time(h, c, speed):
    """h / (c + |v|): the time sound carried by the flow takes to cross h."""
    return h / (c + speed)


@njit(inline="always")
def force_time(h, acc_norm):
    """sqrt(h / |a|): the time a particle starting at rest takes to move about h under a (inf for a = 0)."""
    if acc_norm > 0.0:
        return math.sqrt(h / acc_norm)
    return math.inf


@njit(inline="always")
def particle_times(a, vel, acc, rho, h, rho0, c0, gamma):
    """Particle a's ``(acoustic, force)`` times h / (c + |v|) and sqrt(h / |a|) (the body of
    :func:`particle_limits` and of the device's :func:`rbcsph.gpu.stages.limits_and_checks`)."""
    speed = math.sqrt(row_norm2(vel, a))
    acc_norm = math.sqrt(row_norm2(acc, a))
    return (acoustic_time(h[a], local_sound_speed(rho[a], rho0, c0, gamma), speed),
            force_time(h[a], acc_norm))


@pnjit
def particle_limits(vel, acc, rho, h, rho0, c0, gamma, acoustic, force):
    """Each particle's acoustic time h / (c + |v|) and force time sqrt(h / |a|), into ``acoustic`` and
    ``force`` (gather: iteration a writes only entry a)."""
    for a in prange(h.shape[0]):
        acoustic[a], force[a] = particle_times(a, vel, acc, rho, h, rho0, c0, gamma)


def limits_of(acoustic_min: float, force_min: float, h_min: float, nu: float, cfl: float) -> StepLimits:
    """The limits from the smallest acoustic time, force time and h of the particles (module docstring):
    the first two times ``cfl``, the viscous one 0.125 h_min^2 / nu (inf for nu = 0)."""
    viscous = VISCOUS_FACTOR * h_min ** 2 / nu if nu > 0.0 else math.inf
    return StepLimits(cfl * acoustic_min, cfl * force_min, viscous)


def step_limits(vel: np.ndarray, acc: np.ndarray, rho: np.ndarray, h: np.ndarray, rho0: float, c0: float,
                gamma: float, nu: float, cfl: float, work: tuple[np.ndarray, np.ndarray] | None = None) -> StepLimits:
    """The acoustic, force and viscous limits of the state (module docstring), the first two times
    ``cfl``. ``work``: two ``(N,)`` float64 arrays to use (else new ones)."""
    n = len(h)
    if n == 0:
        return StepLimits(math.inf, math.inf, math.inf)
    acoustic, force = work if work is not None else (np.empty(n), np.empty(n))
    particle_limits(vel, acc, rho, h, rho0, c0, gamma, acoustic, force)
    return limits_of(float(np.min(acoustic)), float(np.min(force)), float(np.min(h)), nu, cfl)


def adaptive_dt(limits: StepLimits, dt_max: float) -> float:
    """The step the limits allow, at most ``dt_max`` (solver.dt)."""
    return min(dt_max, limits.smallest())


def next_stop(t: float, interval: float, tol: float) -> float:
    """The first output time k x ``interval`` (k integer) later than ``t`` by more than ``tol``."""
    k = math.floor(t / interval)
    while k * interval <= t + tol:
        k += 1
    return k * interval


def reached(t: float, stop: float, tol: float) -> bool:
    """Whether time ``t`` is at (within ``tol``) or past the output time ``stop``."""
    return t >= stop - tol


def landed_step(t0: float, dt: float, stop: float, tol: float) -> tuple[float, float]:
    """``(dt, t1)``: the step from ``t0`` of at most ``dt`` that does not pass ``stop``: it ends exactly at
    ``stop`` (t1 = stop) when ``t0 + dt`` would reach it, at half the way when it would leave less than
    ``dt`` to it, else at ``t0 + dt``."""
    left = stop - t0
    if dt >= left - tol:
        return left, stop
    if dt > 0.5 * left:  # one full step would leave a sliver: two equal ones instead
        dt = 0.5 * left
    return dt, t0 + dt
