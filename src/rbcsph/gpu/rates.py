"""The rates of the SPH step on the GPU: the CPU's rate loop body (:func:`rbcsph.physics.rates.particle_rates`), one
thread per particle.

The kernels are the CPU loops' bodies called from a thread: :func:`~rbcsph.physics.rates.particle_term_row`
(P/rho^2, c, R, 1/rho of every particle), :func:`~rbcsph.physics.rates.dynamic_density_row` (rho - rho^H, the
Fourtakas diffusion's) and :func:`~rbcsph.physics.rates.particle_rates` (continuity, momentum, the wall terms and
the smoothing-length rate), which walks the nine rows of cells of :func:`rbcsph.solver.cells.neighbour_span`
over the particles sorted by cell (:mod:`rbcsph.gpu.cells`) instead of a neighbour list. The sums are the same
terms in another order (the neighbours by cell, not by the CPU list's order), so the rates agree with the
CPU's to round-off, not bit for bit; on one device they are the same from run to run (no atomics).
"""

from __future__ import annotations

from numba import cuda

from rbcsph.gpu.target import BLOCK, blocks, shared
from rbcsph.physics.rates import (BOTH, FOURTAKAS, NO_CACHE, dynamic_density_row, particle_rates,
                                  particle_term_row)
from rbcsph.physics.tension import hold_particle_at_tension_limit
from rbcsph.solver.cells import CELL_SPANS

_term_row = shared(particle_term_row)
_dynamic_row = shared(dynamic_density_row)
_particle_rates = shared(particle_rates)
_tension_hold = shared(hold_particle_at_tension_limit)


@cuda.jit
def term_kernel(rho, p, prm, terms):
    """:func:`rbcsph.physics.rates.particle_terms`, grid-strided over the particles."""
    for a in range(cuda.grid(1), rho.shape[0], cuda.gridsize(1)):
        _term_row(a, rho, p, prm, terms)


@cuda.jit
def dynamic_density_kernel(pos, rho, prm, terms):
    """:func:`rbcsph.physics.rates.dynamic_densities`, grid-strided over the particles."""
    for a in range(cuda.grid(1), rho.shape[0], cuda.gridsize(1)):
        _dynamic_row(a, pos, rho, prm, terms)


@cuda.jit
def rate_kernel(no_list, cell_start, cell_of, dims, pos, vel, rho, mass, h, p, correct, terms, prm, mode, gamma,
                grad_gamma, hydro, wall_flux, drho, acc, dh, corrected):
    """:func:`rbcsph.physics.rates.rate_sums` for every particle (``rows`` all), grid-strided, its
    neighbours from the cells (``no_list``: an empty int64 array in place of the list's offsets and indices; no
    pair cache)."""
    for a in range(cuda.grid(1), rho.shape[0], cuda.gridsize(1)):
        _particle_rates(a, CELL_SPANS, no_list, no_list, cell_start, cell_of, dims, pos, vel, rho, mass, h, p,
                        correct, terms, prm, mode, NO_CACHE, drho, drho, gamma, grad_gamma, hydro, wall_flux, drho,
                        acc, dh, corrected)


@cuda.jit
def tension_hold_kernel(drho, dh, rho, rho_min):
    """:func:`rbcsph.physics.tension.hold_at_tension_limit` (the rates' modifier 2b), grid-strided over the particles."""
    for a in range(cuda.grid(1), rho.shape[0], cuda.gridsize(1)):
        _tension_hold(a, drho, dh, rho, rho_min)


def device_rates(cells, pos, vel, rho, mass, h, p, correct, terms, prm, walls, out, no_list, mode=BOTH) -> None:
    """The rates of every particle into ``out`` (device arrays ``drho, acc, dh, corrected``), as
    :func:`rbcsph.physics.rates.compute_rates` with ``mode`` and no pair cache: the per-particle terms into
    ``terms`` (N, N_TERMS), then the sums. ``cells``: a :class:`rbcsph.gpu.cells.DeviceCells` sorted at these
    positions with cells at least the support of every pair wide; ``walls``: device arrays ``(gamma, grad,
    hydro, flux)`` (flux empty: walls at rest; gamma of ones and zeros without wall terms)."""
    n = rho.shape[0]
    grid = blocks(n)
    term_kernel[grid, BLOCK](rho, p, prm, terms)
    if prm.delta > 0.0 and prm.diffusion == FOURTAKAS:
        dynamic_density_kernel[grid, BLOCK](pos, rho, prm, terms)
    gamma, grad, hydro, flux = walls
    drho, acc, dh, corrected = out
    rate_kernel[grid, BLOCK](no_list, cells.cell_start, cells.cell_of, cells.dims, pos, vel, rho, mass, h, p, correct,
                             terms, prm, mode, gamma, grad, hydro, flux, drho, acc, dh, corrected)


def hold_at_tension_limit(drho, dh, rho, rho_min: float) -> None:
    """The rates' modifier 2b on the device (:func:`rbcsph.physics.tension.hold_at_tension_limit`); nothing when
    ``rho_min`` is 0 (no tension limit)."""
    if rho_min > 0.0:
        tension_hold_kernel[blocks(rho.shape[0]), BLOCK](drho, dh, rho, rho_min)
