r"""The rate-modifier stage: every override of a computed pressure, rate or filtered density, in one place
and in the order it applies.

The SPH sums (:mod:`rbcsph.physics.rates`) and the equation of state (:mod:`rbcsph.physics.eos`) compute; this stage
then overrides, for the particles a rule holds:

1. **Pressure**, after the Tait equation (:func:`update_pressure`):

   a. free-surface hold: the particles marked on the free surface at t = 0 have P = 0 (paper 3.2;
      :mod:`rbcsph.physics.free_surface`);
   b. tension floor: P >= p_min (``solver.tension_limit``; :mod:`rbcsph.physics.tension`).

2. **Rates**, after the neighbour sums (:func:`modify_rates`):

   a. free-surface hold: the marked particles' density and h do not change (their pressure does not depend
      on their density, so nothing would restore it: :func:`rbcsph.physics.free_surface.hold_surface_density`);
   b. tension hold: a particle at the floor's density is not stretched further
      (:func:`rbcsph.physics.tension.hold_at_tension_limit`).

3. **Shepard filter** (:func:`modify_filtered_density`): the marked particles keep their density.

The kernel-gradient correction of the free surface (``solver.kernel_correction = "free-surface"``) is not an
override but an input of the sums: its flags are set in :func:`rbcsph.physics.corrections.correction_flags`.
A new override (e.g. a shifting or a density clamp) belongs here, in its place in this list.
"""

from __future__ import annotations

from rbcsph.physics.eos import tait_pressure
from rbcsph.physics.free_surface import hold_particle_density, hold_surface_density
from rbcsph.jit import njit, pnjit, prange
from rbcsph.physics.tension import hold_at_tension_limit, limit_tension


@njit(inline="always")
def particle_pressure(a, rho, p_fixed, rho0, b, gamma, p_min, p):
    """Particle a's pressure into ``p[a]``: Tait(rho_a), then 1a: 0 if it is a held free-surface particle
    (``p_fixed[a] == 1``; none with ``solver.free_surface_zero_pressure`` off, where ``p_fixed`` is all 0),
    1b: not below ``p_min`` (the body of :func:`update_pressure` and of its CUDA kernel
    :func:`rbcsph.gpu.stages.pressure`)."""
    if p_fixed[a] == 1:
        p[a] = 0.0
    else:
        p[a] = limit_tension(tait_pressure(rho[a], rho0, b, gamma), p_min)


@pnjit
def update_pressure(rho, p_fixed, rho0, b, gamma, p_min, p):
    """p = Tait(rho) (:func:`rbcsph.physics.eos.tait_pressure`), then 1a: 0 for the held free-surface particles,
    1b: not below ``p_min`` (-inf: no floor)."""
    for a in prange(rho.shape[0]):
        particle_pressure(a, rho, p_fixed, rho0, b, gamma, p_min, p)


def modify_rates(drho, dh, rho, p_fixed, hold_surface: bool, rho_min: float) -> None:
    """Overrides 2a (``hold_surface``: ``solver.free_surface_zero_pressure``) and 2b (``rho_min > 0``: a
    tension limit is set) of the density and smoothing-length rates computed at density ``rho``."""
    if hold_surface:
        hold_surface_density(drho, dh, rho, rho, p_fixed)
    if rho_min > 0.0:
        hold_at_tension_limit(drho, dh, rho, rho_min)


def modify_filtered_density(drho, dh, rho, rho_filtered, p_fixed) -> None:
    """Override 3: the marked free-surface particles keep ``rho`` in ``rho_filtered`` (and no rates)."""
    hold_surface_density(drho, dh, rho, rho_filtered, p_fixed)


@njit(inline="always")
def modify_filtered_particle(a, drho, dh, rho, rho_filtered, p_fixed):
    """Override 3 for particle a (what :func:`modify_filtered_density` does to each; the device's Shepard
    kernel, :func:`rbcsph.gpu.stages.shepard_dynamic`, calls it)."""
    hold_particle_density(a, drho, dh, rho, rho_filtered, p_fixed)
