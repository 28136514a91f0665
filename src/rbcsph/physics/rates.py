r"""The SPH rates of change: mass and momentum conservation (paper eqs. 2-4).

For every particle *a* and its neighbours *b* (:math:`\mathbf{x}_{ab} = \mathbf{x}_a - \mathbf{x}_b`,
:math:`\mathbf{v}_{ab} = \mathbf{v}_a - \mathbf{v}_b`, :math:`h_{ab} = (h_a + h_b)/2`, :math:`\nabla W` the
gradient with respect to :math:`\mathbf{x}_a`, corrected by :math:`\mathbf{L}_a^{-1}` where asked):

Continuity, eq. (2):
    :math:`\dot\rho_a = \sum_b m_b\,\mathbf{v}_{ab}\cdot\nabla W_{ab}`
    (+ optional delta-SPH diffusion :math:`\delta h_{ab} c_0 \sum_b 2(\rho_b-\rho_a)
    \frac{\mathbf{x}_{ba}\cdot\nabla W_{ab}}{|\mathbf{x}_{ab}|^2 + 0.01h_{ab}^2}\frac{m_b}{\rho_b}`,
    Molteni & Colagrossi 2009, with :math:`\mathbf{x}_{ba} = -\mathbf{x}_{ab}`: since
    :math:`\mathbf{x}_{ab}\cdot\nabla W_{ab} < 0`, a denser neighbour raises :math:`\rho_a`, so density
    diffuses from high to low), or the same operator on the density less its hydrostatic part,
    :math:`\rho - \rho^H` (Fourtakas et al. 2019; ``solver.delta_sph.form``, :mod:`rbcsph.physics.terms`).

Momentum, standard form, eq. (4):
    :math:`\dot{\mathbf{v}}_a = -\sum_b m_b\left(\frac{P_a}{\rho_a^2} + \frac{P_b}{\rho_b^2} + \Pi_{ab}
    + R_{ab}f_{ab}^n\right)\nabla W_{ab} + \sum_b m_b\,\frac{2\nu\,\mathbf{x}_{ab}\cdot\nabla W_{ab}}
    {\rho_b(|\mathbf{x}_{ab}|^2 + 0.01h_{ab}^2)}\,\mathbf{v}_{ab} + \mathbf{g}`
    ('symmetric'), or ('difference') with the pressure term of the particles whose kernel gradient is
    corrected (support truncated by a wall) in the consistent difference form
    :math:`-\frac{1}{\rho_a}\sum_b \frac{m_b}{\rho_b}(P_b - P_a)\tilde\nabla W_{ab}`, which is exact for a
    linear pressure field even where the support is truncated; the other particles keep the symmetric form
    (which conserves momentum and keeps the particles ordered).

Momentum, modified-pressure form, eq. (3) with :math:`P_{mod} = (P-P_0) - \rho g (H - z)` (eq. 1):
    :math:`\dot{\mathbf{v}}_a = -\frac{1}{\rho_a}\sum_b \frac{m_b}{\rho_b}(P_{mod,b} - P_{mod,a})
    \nabla W_{ab} + (\text{viscous term as above})` ('difference', as printed), or with the symmetric
    pressure term of eq. (4) applied to :math:`P_{mod}` ('symmetric', the default: the difference form is not
    the adjoint of the continuity equation's divergence and amplifies round-off, see docs/formulation.md),
    no gravity term (it is absorbed into
    :math:`P_{mod}`). The paper prints this term as :math:`+\frac{1}{\rho_a}\sum_b m_b (P_{mod,b}-P_{mod,a})
    \nabla W`: we add the volume :math:`1/\rho_b` that makes it an acceleration and take the sign for
    :math:`\nabla` with respect to :math:`\mathbf{x}_a` (docs/formulation.md).

Walls, ``solver.wall_model = "boundary-integral"`` (Kulasegaram et al. 2004; Ferrand et al. 2013), with
:math:`\gamma_a` the fraction of the kernel inside the fluid and :math:`\nabla\gamma_a` its gradient, both
from the analytic walls (:mod:`rbcsph.walls.integrals`):
    :math:`\dot\rho_a = \frac{1}{\gamma_a}\left(\sum_b m_b\,\mathbf{v}_{ab}\cdot\nabla W_{ab}
    - 2\rho_a\,\mathbf{v}_a\cdot\nabla\gamma_a\right)` (walls at rest; the factor 2,
    :data:`rbcsph.physics.terms.WALL_CONTINUITY`,
    makes the wall term the work-conjugate of the wall pressure force below, where the kinematic
    :math:`d(\gamma_a\rho_a)/dt = \sum_b m_b \mathbf{v}_{ab}\cdot\nabla W_{ab}` gives 1), and the momentum sums divided by
    :math:`\gamma_a` after the wall pressure term
    :math:`+\sum_w \frac{P_a + P_w}{\rho_a}\nabla\gamma_{a,w}` (symmetric forms;
    :math:`\frac{P_w - P_a}{\rho_a}` in the difference forms) is added, with the wall pressure
    :math:`P_w = P_a + \rho_a\,\mathbf{g}\cdot(\mathbf{x}_w - \mathbf{x}_a)` at the wall point
    :math:`\mathbf{x}_w` nearest to the particle (:math:`P_{mod,w} = P_{mod,a}` in the modified form).
    Gravity is not divided. Free slip: no viscous wall term (the collisions' CF is the wall friction).
    A particle whose kernel gradient is corrected (``solver.kernel_correction = "free-surface"``: the
    free-surface particles held at P = 0) gets neither the wall terms nor the division: its corrected
    gradient :math:`\mathbf{L}_a^{-1}\nabla W` is already exact for a linear field over the support cut by the
    walls and the free surface together, which the wall integrals alone do not see.

Pair dissipation, ``solver.scheme`` (``RateParams.scheme``): ``"artificial-viscosity"`` as above (Monaghan's
:math:`\Pi_{ab}` and the density diffusion), or ``"riemann"``, this project's recipe: the acoustic Riemann
solver's two dissipations instead (:mod:`rbcsph.physics.riemann`, Zhang, Hu & Adams 2017), in continuity
:math:`-\rho_a V_b\,\Delta P_{ab}\,(\mathbf{e}_{ab}\cdot\nabla W_{ab})/(\rho_0 c_0)` with the pressure jump
less its hydrostatic part, in momentum :math:`-m_b\bar\rho\beta(U_L-U_R)/(\rho_a\rho_b)\,\nabla W_{ab}`, and at
the walls the mirrored state's :math:`2\beta_w U_{rel}\nabla\gamma_a` beside the wall pressure; they are
summed under the bits of the artificial viscosity and the density diffusion (the budgets' columns).

Smoothing length, variable (Liu & Liu 2003, sect. 4.5): :math:`\dot h_a = -\frac{h_a}{3\rho_a}\dot\rho_a`.

Each term is one function of :mod:`rbcsph.physics.terms`; this module is the loop that calls them. All in one
gather loop over particles (:func:`rate_sums`): for each particle the correction matrix is summed first
over its neighbours (:func:`correction_matrix`), then the pair terms in a second sweep of the same
neighbours, still in cache, then the per-particle terms (walls, gravity, smoothing length). What depends on one particle only (:math:`P_b/\rho_b^2`,
:math:`c_b`, :math:`R_b`, :math:`1/\rho_b`) is computed once per particle beforehand
(:func:`particle_terms`), and each pair takes two divisions for :math:`1/r` and :math:`1/h_{ab}` and
multiplies by them afterwards (docs/performance.md: divisions set the cost of this loop).

Which momentum terms are summed is ``RateParams.enabled``, a bit set over :data:`TERM_NAMES`: all of them
in a step (:data:`ALL_TERMS`); the force budget (:mod:`rbcsph.diagnostics.budget`) runs the same loop once per term
with only that term's bit set, so its columns are the step's own terms, not a copy of them.

The arrays travel in bundles (:class:`Particles`, :class:`Neighbours`, :class:`RateArrays`,
:class:`PairCache`, :class:`WallFields`): Numba passes named tuples of arrays to the loops at no cost.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from rbcsph.physics.corrections import artificial_pressure_coefficient, invert_correction
from rbcsph.physics.eos import local_sound_speed
from rbcsph.jit import njit, pnjit, prange
from rbcsph.physics.kernels import kernel_f_fast, kernel_shape
from rbcsph.physics.riemann import continuity_dissipation, dissipation_limiter, momentum_dissipation, wall_dissipation
from rbcsph.solver.cells import LISTED_SPANS, neighbour_span
from rbcsph.physics.terms import (WALL_CONTINUITY, add_wall_pressure, artificial_pressure, artificial_viscosity,
                          continuity_pair, difference_pressure, dynamic_density, fourtakas_diffusion,
                          laminar_viscosity, molteni_diffusion, smoothing_length_rate, symmetric_pressure,
                          wall_continuity)

__all__ = ["WALL_CONTINUITY", "compute_rates", "rate_sums", "particle_terms", "RateParams", "Particles",
           "particle_rates", "Neighbours", "RateArrays", "PairCache", "WallFields", "TERM_NAMES", "ALL_TERMS",
           "CONTINUITY_TERM_NAMES", "MOLTENI", "FOURTAKAS"]

STANDARD_SYMMETRIC = 0
STANDARD_DIFFERENCE = 1
MODIFIED = 2
MODIFIED_SYMMETRIC = 3

BOTH = 3
CONTINUITY = 1
MOMENTUM = 2

# pair cache (Euler step): the density sweep stores each pair's F and artificial-pressure factor, the force
# sweep, at the same positions and smoothing lengths, reads them
NO_CACHE = 0
STORE = 1
REUSE = 2

#: The terms of the momentum equation, in the order of their bits (bit k = 1 << k) and of the force
#: budget's columns: the pressure term split by whose pressure it carries (the particle's own, its
#: neighbours'), the artificial pressure, artificial viscosity, laminar viscosity, gravity, and the wall
#: pressure of the boundary-integral model.
TERM_NAMES = ("pressure_own", "pressure_neighbours", "artificial_pressure", "artificial_viscosity",
              "laminar_viscosity", "gravity", "wall_pressure")
PRESSURE_OWN_BIT = 1 << 0
PRESSURE_NEIGHBOURS_BIT = 1 << 1
ARTIFICIAL_PRESSURE_BIT = 1 << 2
ARTIFICIAL_VISCOSITY_BIT = 1 << 3
LAMINAR_VISCOSITY_BIT = 1 << 4
GRAVITY_BIT = 1 << 5
WALL_PRESSURE_BIT = 1 << 6
#: The terms of the continuity equation, with bits after those of :data:`TERM_NAMES` (bit
#: ``1 << (len(TERM_NAMES) + k)``): the pair sum of eq. (2), the density diffusion and the continuity wall
#: term. Used by the energy budget (:mod:`rbcsph.diagnostics.energy`), which runs the density sweep with one of them.
CONTINUITY_TERM_NAMES = ("continuity", "density_diffusion", "wall_continuity")
CONTINUITY_BIT = 1 << len(TERM_NAMES)
DIFFUSION_BIT = 1 << (len(TERM_NAMES) + 1)
WALL_CONTINUITY_BIT = 1 << (len(TERM_NAMES) + 2)
ALL_TERMS = (1 << (len(TERM_NAMES) + len(CONTINUITY_TERM_NAMES))) - 1

# density diffusion forms (RateParams.diffusion; solver.delta_sph.form)
MOLTENI = 0
FOURTAKAS = 1

# the pair terms' dissipation (RateParams.scheme; solver.scheme)
ARTIFICIAL_VISCOSITY = 0  # Monaghan's viscosity and the density diffusion of solver.delta_sph
RIEMANN = 1               # the acoustic Riemann solver's (rbcsph.physics.riemann)

# columns of the per-particle terms (see particle_terms)
P_OVER_RHO2 = 0   # P / rho^2 [m^2/s^2]
SOUND = 1         # sound speed c [m/s]
AP_COEF = 2       # artificial-pressure R [m^2/s^2]
INV_RHO = 3       # 1 / rho [m^3/kg]
NEIGHBOUR_P_OVER_RHO2 = 4  # P / rho^2 as a neighbour's, 0 where the budget has its neighbours' pressure off
DYNAMIC_RHO = 5   # rho - rho^H, the density less its hydrostatic part (Fourtakas diffusion only) [kg/m^3]
N_TERMS = 6

RateParams = namedtuple("RateParams", [
    "kid",          # kernel id (rbcsph.physics.kernels)
    "support",      # kernel support in units of h
    "form",         # STANDARD_SYMMETRIC, STANDARD_DIFFERENCE, MODIFIED (difference) or MODIFIED_SYMMETRIC
    "rho0",         # reference density [kg/m^3]
    "c0",           # reference speed of sound [m/s]
    "gamma",        # Tait exponent
    "nu",           # kinematic viscosity [m^2/s]
    "gx", "gy", "gz",  # gravity [m/s^2] (not used in the modified form)
    "alpha", "beta",   # artificial viscosity
    "ap_epsilon",   # artificial pressure epsilon (0: off)
    "ap_n",         # artificial pressure exponent
    "ap_dp",        # artificial pressure delta p [m]
    "delta",        # delta-SPH coefficient (0: off)
    "variable_h",   # 1: evolve h
    "wall_bi",      # 1: boundary-integral wall terms (solver.wall_model = "boundary-integral"), 0: collisions only
    "diffusion",    # density diffusion form: MOLTENI or FOURTAKAS (solver.delta_sph.form)
    "tait_b",       # Tait coefficient B [Pa] (the hydrostatic density of the Fourtakas form)
    "hydro_gx", "hydro_gy", "hydro_gz",  # gravity of the hydrostatic reference [m/s^2] (0 in the modified form)
    "hydro_ref",    # g . x_s, x_s a point of the initial free surface [m^2/s^2]
    "grad_scale",   # the kernel gradient's factor 1 / M_1^s in the pair sums and the wall terms
                    # (solver.gradient_normalisation = "lattice"; 1: off), not where L^-1 corrects it
    "enabled",      # bit set of the terms summed (TERM_NAMES, CONTINUITY_TERM_NAMES; ALL_TERMS in a step)
    "scheme",       # ARTIFICIAL_VISCOSITY or RIEMANN (solver.scheme)
    "riemann_eta",  # eta of the Riemann solver's dissipation limiter (solver.riemann_limiter)
], defaults=(MOLTENI, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, ALL_TERMS, ARTIFICIAL_VISCOSITY, 3.0))

#: The particle arrays the rates read (internal order): positions (N, 3) [m], velocities (N, 3) [m/s],
#: densities (N,) [kg/m^3], masses (N,) [kg], smoothing lengths (N,) [m], pressures (N,) [Pa] (P_mod in the
#: modified form), and ``correct`` (N,) uint8: 1 where the kernel gradient is to be corrected.
Particles = namedtuple("Particles", ["pos", "vel", "rho", "mass", "h", "p", "correct"])
#: A neighbour list in CSR form: the neighbours of a are ``indices[offsets[a]:offsets[a + 1]]``.
Neighbours = namedtuple("Neighbours", ["offsets", "indices"])
#: Where the rates go: drho (N,) [kg/m^3/s], acc (N, 3) [m/s^2], dh (N,) [m/s], and ``corrected`` (N,)
#: uint8: 1 where the kernel gradient was corrected (asked, and L not singular).
RateArrays = namedtuple("RateArrays", ["drho", "acc", "dh", "corrected"])
#: The Euler step's pair cache: ``mode`` (NO_CACHE, STORE or REUSE) and the kept F and artificial-pressure
#: factor of every neighbour-list entry.
PairCache = namedtuple("PairCache", ["mode", "f", "ap"])
#: The boundary-integral fields of every particle: gamma (N,), grad gamma (N, 3) [1/m], the
#: hydrostatic wall moment (N, 3) [1/s^2] (:func:`rbcsph.walls.fields.wall_fields`), and the flux
#: sum_w v_w . grad gamma_w (N,) [1/s] of walls that move (empty where they do not: the Riemann solver's
#: wall dissipation takes the particle's velocity relative to the walls from it).
WallFields = namedtuple("WallFields", ["gamma", "grad", "hydro", "flux"], defaults=(np.zeros(0),))

_NO_PAIRS = np.empty(0)
_NO_CACHE = PairCache(NO_CACHE, _NO_PAIRS, _NO_PAIRS)
_NO_WALLS = WallFields(np.ones(0), np.zeros((0, 3)), np.zeros((0, 3)))


def compute_rates(part: Particles, nbr, prm: RateParams, out: RateArrays, mode: int = BOTH, *, terms=None,
                  cache: PairCache | None = None, walls: WallFields | None = None, rows=None) -> None:
    """Rates of the particles (see the module docstring for the equations) into ``out``. Gather-style.

    ``nbr``: a :class:`Neighbours` or anything with ``offsets`` and ``indices`` (a
    :class:`~rbcsph.solver.neighbours.VerletList`). ``mode``: BOTH (default), CONTINUITY (only ``drho`` and ``dh``;
    ``acc`` untouched) or MOMENTUM (only ``acc``; ``drho`` and ``dh`` untouched) — the Euler step updates
    the density first, then computes the forces from the new density (see :mod:`rbcsph.solver.integrators`).
    ``terms``: an ``(N, N_TERMS)`` work array for the per-particle terms (allocated here if not given; the
    solver passes one kept between steps, so that a step allocates nothing). ``rows``: the particles
    whose rates are computed (int64 indices; default all, ``np.arange(N)``, allocated here unless given);
    the others' entries of ``out`` are untouched.

    ``cache``: with ``PairCache(STORE, f, ap)`` (``mode`` CONTINUITY) the kernel-gradient factor F and the
    artificial-pressure factor of every listed pair go to ``f[k]``, ``ap[k]`` (arrays at least as long as
    the neighbour list; F = 0 for a pair outside the support); a following call with ``REUSE`` (``mode``
    MOMENTUM) at the *same* positions and smoothing lengths reads them instead of evaluating the kernel
    again (the same numbers if the arrays are float64).

    ``walls``: with ``prm.wall_bi``, the :class:`WallFields` at these positions (see "Walls" in the
    module docstring).
    """
    if not isinstance(nbr, Neighbours):
        nbr = Neighbours(nbr.offsets, nbr.indices)
    if walls is None:
        if prm.wall_bi:
            raise ValueError("the boundary-integral wall model needs walls = WallFields(gamma, grad_gamma, hydro)")
        walls = _NO_WALLS
    if terms is None:
        terms = np.empty((part.rho.shape[0], N_TERMS))
    if mode != CONTINUITY:
        particle_terms(part.rho, part.p, prm, terms)
    if mode != MOMENTUM and prm.delta > 0.0 and prm.diffusion == FOURTAKAS:
        dynamic_densities(part.pos, part.rho, prm, terms)
    if cache is None or cache.mode == NO_CACHE:
        cache = _NO_CACHE
    elif min(len(cache.f), len(cache.ap)) < nbr.offsets[-1]:
        raise ValueError("the pair cache needs f and ap at least as long as the neighbour list")
    elif (cache.mode == STORE) != (mode == CONTINUITY) or mode == BOTH:
        raise ValueError("the pair cache is stored by the CONTINUITY sweep and reused by the MOMENTUM sweep")
    rows = np.arange(part.rho.shape[0]) if rows is None else np.ascontiguousarray(rows, dtype=np.int64)
    rate_sums(rows, part, terms, nbr, prm, mode, cache, walls, out)


@njit(inline="always")
def particle_term_row(a, rho, p, prm, terms):
    """Row ``a`` of :func:`particle_terms` (the body of its loop and of the CUDA kernel, :mod:`rbcsph.gpu.rates`)."""
    inv_rho = 1.0 / rho[a]
    terms[a, P_OVER_RHO2] = p[a] * inv_rho * inv_rho
    terms[a, NEIGHBOUR_P_OVER_RHO2] = terms[a, P_OVER_RHO2] if prm.enabled & PRESSURE_NEIGHBOURS_BIT else 0.0
    terms[a, SOUND] = local_sound_speed(rho[a], prm.rho0, prm.c0, prm.gamma)
    terms[a, AP_COEF] = artificial_pressure_coefficient(p[a], rho[a], prm.ap_epsilon)
    terms[a, INV_RHO] = inv_rho


@pnjit
def particle_terms(rho, p, prm, terms):
    """Per-particle parts of the pair terms, from the density and pressure: P/rho^2, the sound speed
    c = c0 (rho/rho0)^((gamma-1)/2), Monaghan's R (artificial pressure) and 1/rho (columns P_OVER_RHO2,
    SOUND, AP_COEF, INV_RHO), and P/rho^2 again as the symmetric pressure term reads it for a neighbour
    (NEIGHBOUR_P_OVER_RHO2: 0 when ``prm.enabled`` has the neighbours' pressure off, so that the pair loop
    needs no test for it)."""
    for a in prange(rho.shape[0]):
        particle_term_row(a, rho, p, prm, terms)


@pnjit
def dynamic_densities(pos, rho, prm, terms):
    """The density less its hydrostatic part, rho - rho^H(x) (:func:`rbcsph.physics.terms.dynamic_density`), of
    every particle into the column DYNAMIC_RHO: read by the Fourtakas diffusion for a particle and its
    neighbours (one power per particle, not per pair)."""
    for a in prange(rho.shape[0]):
        dynamic_density_row(a, pos, rho, prm, terms)


@njit(inline="always")
def dynamic_density_row(a, pos, rho, prm, terms):
    """Row ``a`` of :func:`dynamic_densities` (its loop's body and the CUDA kernel's)."""
    p_hydro = prm.rho0 * (prm.hydro_gx * pos[a, 0] + prm.hydro_gy * pos[a, 1] + prm.hydro_gz * pos[a, 2]
                          - prm.hydro_ref)
    terms[a, DYNAMIC_RHO] = dynamic_density(rho[a], prm.rho0, prm.tait_b, prm.gamma, p_hydro)


@njit(inline="always")
def artificial_pressure_factor(kid, q, q_dp, n):
    """Monaghan's f_ab^n = (W(r_ab) / W(delta p))^n from q = r/h_ab and q_dp = delta p / h_ab (the kernel
    normalisation cancels); n = 4 by multiplication (a power is slow)."""
    fab = kernel_shape(kid, q) / kernel_shape(kid, q_dp)
    if n == 4.0:
        fab2 = fab * fab
        return fab2 * fab2
    return fab ** n


@njit(inline="always")
def pair_kernel_values(kid, r2, hab, with_ap, ap_dp, ap_n):
    """F = (1/r) dW/dr and, if ``with_ap``, the artificial-pressure factor (W/W(delta p))^n (else 0) of a
    pair at squared distance r2 > 0 inside the support of h_ab: two divisions (1/r, 1/h_ab) per pair."""
    inv_r = 1.0 / math.sqrt(r2)
    inv_h = 1.0 / hab
    q = r2 * inv_r * inv_h
    f = kernel_f_fast(kid, q, inv_r, inv_h)
    fn = artificial_pressure_factor(kid, q, ap_dp * inv_h, ap_n) if with_ap else 0.0
    return f, fn


@njit
def correction_matrix(a, n_spans, offsets, indices, cell_start, cell_of, dims, pos, rho, mass, h, kid, support):
    """L_a^-1 (nine entries, row-major) and a flag (1.0 if L_a was inverted, 0.0 if the identity is used),
    with L_a = sum_b V_b gradW_ab (x) (x_b - x_a) (:func:`rbcsph.physics.corrections.invert_correction`),
    over the neighbour spans of :func:`rbcsph.solver.cells.neighbour_span`."""
    xa = pos[a, 0]
    ya = pos[a, 1]
    za = pos[a, 2]
    ha = h[a]
    l00 = l01 = l02 = l11 = l12 = l22 = 0.0
    listed = dims.shape[0] == 0
    for r in range(n_spans):
        lo, hi = neighbour_span(a, r, offsets, cell_start, cell_of, dims)
        for k in range(lo, hi):
            b = indices[k] if listed else k
            dx = xa - pos[b, 0]
            dy = ya - pos[b, 1]
            dz = za - pos[b, 2]
            r2 = dx * dx + dy * dy + dz * dz
            hab = 0.5 * (ha + h[b])
            if r2 >= (support * hab) ** 2 or r2 == 0.0:
                continue
            # gradW = F x_ab and x_b - x_a = -x_ab, so L = -sum V_b F x_ab x_ab^T (symmetric)
            f = -pair_kernel_values(kid, r2, hab, False, 1.0, 4.0)[0] * mass[b] / rho[b]
            l00 += f * dx * dx
            l01 += f * dx * dy
            l02 += f * dx * dz
            l11 += f * dy * dy
            l12 += f * dy * dz
            l22 += f * dz * dz
    return invert_correction(l00, l01, l02, l01, l11, l12, l02, l12, l22)


@njit(inline="always")
def apply_correction(m, gx, gy, gz):
    """L^-1 grad W where the correction applies (``m``: the nine entries of L^-1 and the flag of
    :func:`correction_matrix`), else grad W unchanged."""
    if m[9] > 0.0:
        return (m[0] * gx + m[1] * gy + m[2] * gz,
                m[3] * gx + m[4] * gy + m[5] * gz,
                m[6] * gx + m[7] * gy + m[8] * gz)
    return gx, gy, gz


@njit(inline="always")
def particle_rates(a, n_spans, offsets, indices, cell_start, cell_of, dims, pos, vel, rho, mass, h, p, correct,
                   terms, prm, mode, cache_mode, cache_f, cache_ap, gamma, grad_gamma, hydro, wall_flux, drho_out,
                   acc_out, dh_out, corrected_out):
    """The rates of particle ``a`` (see :func:`compute_rates` and the module docstring) into its entries of
    ``drho_out``, ``acc_out``, ``dh_out``, ``corrected_out``: 1. its kernel correction, 2. its pair sums over
    its neighbours (the terms of :mod:`rbcsph.physics.terms`), 3. its per-particle terms (the wall terms and
    the division by gamma_a, the smoothing-length rate, gravity). The one body of the CPU loop
    (:func:`rate_sums`) and of the CUDA kernel (:mod:`rbcsph.gpu.rates`): its neighbours are the ``n_spans``
    spans of :func:`rbcsph.solver.cells.neighbour_span` (a neighbour list's row on the CPU, the nine rows of
    cells of particles sorted by cell on the GPU). Arrays and scalars only (inlined into the loop: no call
    per particle)."""
    momentum = mode != CONTINUITY
    continuity = mode != MOMENTUM
    # which terms are on (RateParams.enabled: all in a step, one in a column of the force budget)
    own_on = prm.enabled & PRESSURE_OWN_BIT != 0
    others_on = prm.enabled & PRESSURE_NEIGHBOURS_BIT != 0
    # artificial pressure: standard form only (a case with it enabled in the modified form is refused,
    # rbcsph.config.models.Solver; P_mod is not the pressure whose sign the term needs); its factor is kept by the
    # density sweep for the force sweep
    ap_exists = prm.form < MODIFIED and prm.ap_epsilon > 0.0
    with_ap = ap_exists and (momentum or cache_mode == STORE)
    ap_on = ap_exists and prm.enabled & ARTIFICIAL_PRESSURE_BIT != 0
    av_on = prm.alpha + prm.beta > 0.0 and prm.enabled & ARTIFICIAL_VISCOSITY_BIT != 0
    nu = prm.nu if prm.enabled & LAMINAR_VISCOSITY_BIT != 0 else 0.0  # laminar viscosity switched off: nu = 0
    wall_p_on = prm.enabled & WALL_PRESSURE_BIT != 0
    gravity_on = prm.form < MODIFIED and prm.enabled & GRAVITY_BIT != 0  # inside P_mod in the modified form
    continuity_on = prm.enabled & CONTINUITY_BIT != 0
    diffusion_on = prm.delta > 0.0 and prm.enabled & DIFFUSION_BIT != 0
    fourtakas = prm.diffusion == FOURTAKAS
    wall_continuity_on = prm.enabled & WALL_CONTINUITY_BIT != 0
    # the Riemann solver's dissipation (solver.scheme = "riemann") instead of the artificial viscosity and
    # the density diffusion, under their bits (their columns of the budgets)
    riemann = prm.scheme == RIEMANN
    riemann_p_on = riemann and prm.enabled & ARTIFICIAL_VISCOSITY_BIT != 0
    riemann_u_on = riemann and prm.enabled & DIFFUSION_BIT != 0
    av_on = av_on and not riemann
    diffusion_on = diffusion_on and not riemann
    impedance = prm.rho0 * prm.c0
    moving_walls = wall_flux.shape[0] > 0
    # --- 1. kernel-gradient correction (identity where not asked, or where L is near singular)
    m = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0)
    if correct[a]:
        m = correction_matrix(a, n_spans, offsets, indices, cell_start, cell_of, dims, pos, rho, mass, h,
                              prm.kid, prm.support)
    flag = m[9]
    corrected_out[a] = 1 if flag > 0.0 else 0
    gs = prm.grad_scale if flag == 0.0 else 1.0  # L^-1 normalises a corrected gradient already
    symmetric = (prm.form == STANDARD_SYMMETRIC or prm.form == MODIFIED_SYMMETRIC
                 or (prm.form == STANDARD_DIFFERENCE and flag == 0.0))
    # --- 2. pair sums
    xa = pos[a, 0]
    ya = pos[a, 1]
    za = pos[a, 2]
    ha = h[a]
    rhoa = rho[a]
    vxa = vel[a, 0]
    vya = vel[a, 1]
    vza = vel[a, 2]
    pa = pa_rho2 = ca = ra = inv_rhoa = 0.0
    dyn_a = terms[a, DYNAMIC_RHO] if continuity and diffusion_on and fourtakas else 0.0
    if momentum:
        pa = p[a] if own_on else 0.0
        pa_rho2 = terms[a, P_OVER_RHO2] if own_on else 0.0
        ca = terms[a, SOUND]
        ra = terms[a, AP_COEF]
        inv_rhoa = terms[a, INV_RHO]
    p_own = p[a]
    sdrho = 0.0
    sx = 0.0
    sy = 0.0
    sz = 0.0
    listed = dims.shape[0] == 0
    for r in range(n_spans):
        lo, hi = neighbour_span(a, r, offsets, cell_start, cell_of, dims)
        for k in range(lo, hi):
            b = indices[k] if listed else k
            dx = xa - pos[b, 0]
            dy = ya - pos[b, 1]
            dz = za - pos[b, 2]
            r2 = dx * dx + dy * dy + dz * dz
            hab = 0.5 * (ha + h[b])
            if cache_mode == REUSE:  # the pair cache: F and the factor kept by the density sweep
                f = cache_f[k]
                if f == 0.0:  # outside the support (or coincident): no contribution
                    continue
                fn = cache_ap[k]
            else:
                if r2 >= (prm.support * hab) ** 2 or r2 == 0.0:
                    if cache_mode == STORE:
                        cache_f[k] = 0.0
                    continue
                f, fn = pair_kernel_values(prm.kid, r2, hab, with_ap, prm.ap_dp, prm.ap_n)
                if cache_mode == STORE:
                    cache_f[k] = f
                    cache_ap[k] = fn
            f = f * gs
            gx, gy, gz = apply_correction(m, f * dx, f * dy, f * dz)
            mb = mass[b]
            vbx = vxa - vel[b, 0]
            vby = vya - vel[b, 1]
            vbz = vza - vel[b, 2]
            xdotg = dx * gx + dy * gy + dz * gz
            inv_r = 1.0 / math.sqrt(r2) if riemann else 0.0
            if continuity:
                if continuity_on:
                    sdrho += continuity_pair(mb, vbx, vby, vbz, gx, gy, gz)
                if riemann_u_on:  # the pressure jump less its hydrostatic part
                    dp = (p_own - p[b]) - 0.5 * (rhoa + rho[b]) * (prm.hydro_gx * dx + prm.hydro_gy * dy
                                                                  + prm.hydro_gz * dz)
                    sdrho += continuity_dissipation(rhoa, mb / rho[b], dp, impedance, -xdotg * inv_r)
                if diffusion_on:
                    if fourtakas:
                        sdrho += fourtakas_diffusion(prm.delta, hab, prm.c0, dyn_a, terms[b, DYNAMIC_RHO], mb,
                                                     rho[b], xdotg, r2)
                    else:
                        sdrho += molteni_diffusion(prm.delta, hab, prm.c0, rhoa, rho[b], mb, xdotg, r2)
                if not momentum:
                    continue
            inv_rhob = terms[b, INV_RHO]
            # 1 / (r^2 + eta^2), eta = 0.1 h_ab: shared by the artificial and the laminar viscosity
            inv_den = 1.0 / (r2 + 0.01 * hab * hab)
            if symmetric:
                coef = symmetric_pressure(mb, pa_rho2, terms[b, NEIGHBOUR_P_OVER_RHO2])
            else:  # consistent difference form (standard) or modified pressure, eq. (3)
                coef = difference_pressure(mb, inv_rhob, pa, p[b] if others_on else 0.0, inv_rhoa)
            if av_on:
                coef += artificial_viscosity(mb, hab, vbx * dx + vby * dy + vbz * dz, inv_den,
                                             0.5 * (ca + terms[b, SOUND]), 0.5 * (rhoa + rho[b]), prm.alpha,
                                             prm.beta)
            if riemann_p_on:  # U_L - U_R = (v_a - v_b) . e_ab, e_ab = -x_ab / r
                du = -(vbx * dx + vby * dy + vbz * dz) * inv_r
                coef += momentum_dissipation(mb, 0.5 * (rhoa + rho[b]), dissipation_limiter(du, prm.c0, prm.riemann_eta),
                                             du, inv_rhoa, inv_rhob)
            if ap_on:
                coef += artificial_pressure(mb, ra, terms[b, AP_COEF], fn)
            visc = laminar_viscosity(nu, mb, xdotg, inv_rhob, inv_den)
            sx += coef * gx + visc * vbx
            sy += coef * gy + visc * vby
            sz += coef * gz + visc * vbz
    # --- 3. per-particle terms; a corrected particle (the free surface at P = 0) has its gradient
    # completed by L^-1 instead of the wall terms
    wall_terms = prm.wall_bi and flag == 0.0
    inv_gamma = 1.0 / gamma[a] if wall_terms else 1.0
    if continuity:
        if wall_terms:
            if wall_continuity_on:
                sdrho = sdrho + gs * wall_continuity(rhoa, vxa, vya, vza, grad_gamma[a])
            sdrho = sdrho * inv_gamma
        drho_out[a] = sdrho
        dh_out[a] = smoothing_length_rate(ha, rhoa, sdrho) if prm.variable_h else 0.0
    if not momentum:
        return
    if wall_terms and riemann_p_on:  # the mirrored state's dissipation at the walls
        ggx = grad_gamma[a, 0]
        ggy = grad_gamma[a, 1]
        ggz = grad_gamma[a, 2]
        gg2 = ggx * ggx + ggy * ggy + ggz * ggz
        if gg2 > 0.0:
            v_dot_gg = vxa * ggx + vya * ggy + vza * ggz - (wall_flux[a] if moving_walls else 0.0)
            wd = gs * wall_dissipation(-v_dot_gg / math.sqrt(gg2), prm.c0, prm.riemann_eta)
            sx += wd * ggx
            sy += wd * ggy
            sz += wd * ggz
    if wall_terms:  # the wall pressure (its own term), then every sum of the particle divided by gamma_a
        own = 2.0 * gs * terms[a, P_OVER_RHO2] * rhoa if symmetric and wall_p_on else 0.0
        hyd = gs if prm.form < MODIFIED and wall_p_on else 0.0
        sx = add_wall_pressure(sx, own, grad_gamma[a, 0], hyd, hydro[a, 0]) * inv_gamma
        sy = add_wall_pressure(sy, own, grad_gamma[a, 1], hyd, hydro[a, 1]) * inv_gamma
        sz = add_wall_pressure(sz, own, grad_gamma[a, 2], hyd, hydro[a, 2]) * inv_gamma
    if gravity_on:
        sx += prm.gx
        sy += prm.gy
        sz += prm.gz
    acc_out[a, 0] = sx
    acc_out[a, 1] = sy
    acc_out[a, 2] = sz


@pnjit
def rate_sums(rows, part, terms, nbr, prm, mode, cache, walls, out):
    """The rates of the particles ``rows`` (see :func:`compute_rates`); no allocation. For each particle:
    1. its kernel correction, 2. its pair sums over its neighbours (the terms of :mod:`rbcsph.physics.terms`),
    3. its per-particle terms (the wall terms and the division by gamma_a, the smoothing-length rate,
    gravity).

    The body is :func:`particle_rates`, inlined: a function call per particle that passes the bundles of
    arrays costs reference counts per array and call, and made the step 1.2-1.6 times dearer (measured), so
    the bundles are opened here and the body takes arrays and scalars. The loop runs over ``rows`` even in a step (the solver passes 0..N-1,
    kept): with this body, looping over the particle index itself, ``prange(N)``, was miscompiled by
    Numba 0.68's parfor lowering (wrong rates, found by comparing with the previous version bit for bit).
    """
    # the arrays out of their bundles before the parallel loop: written through a named tuple's field
    # inside a prange body, the writes were lost (Numba 0.68 parfor lowering, measured)
    pos, vel, rho, mass, h, p, correct = part.pos, part.vel, part.rho, part.mass, part.h, part.p, part.correct
    offsets, indices = nbr.offsets, nbr.indices
    cache_mode, cache_f, cache_ap = cache.mode, cache.f, cache.ap
    gamma, grad_gamma, hydro = walls.gamma, walls.grad, walls.hydro
    drho_out, acc_out, dh_out, corrected_out = out.drho, out.acc, out.dh, out.corrected
    wall_flux = walls.flux
    no_cells = np.empty(0, dtype=np.int64)  # a neighbour list, not cells (neighbour_span)
    for i in prange(rows.shape[0]):
        particle_rates(rows[i], LISTED_SPANS, offsets, indices, no_cells, no_cells, no_cells, pos, vel, rho, mass,
                       h, p, correct, terms, prm, mode, cache_mode, cache_f, cache_ap, gamma, grad_gamma, hydro,
                       wall_flux, drho_out, acc_out, dh_out, corrected_out)


def add_wall_flux(out: RateArrays, rho: np.ndarray, h: np.ndarray, gamma: np.ndarray, flux: np.ndarray,
                  grad_scale: float, variable_h: bool) -> None:
    """The continuity wall term of walls that move, in place: the rate loop has
    -2 rho_a v_a . grad gamma_a / gamma_a; the walls' velocities add 2 rho_a sum_w v_w . grad gamma_a,w /
    gamma_a (``flux``, from :meth:`rbcsph.walls.system.WallSystem.fields`; :data:`WALL_CONTINUITY`), so the term
    is that of the velocity relative to each wall, to the particles that got the wall terms (not those whose
    kernel gradient was corrected), times the lattice gradient normalisation ``grad_scale``, and its share of
    dh/dt with a variable h."""
    extra = np.where(out.corrected == 0, grad_scale * WALL_CONTINUITY * rho * flux / gamma, 0.0)
    drho, dh = out.drho, out.dh  # (in place: out is a named tuple)
    drho += extra
    if variable_h:
        dh -= h / (3.0 * rho) * extra
