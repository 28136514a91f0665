r"""Numerical corrections used with the SPH equations (paper section 3.2).

- Artificial viscosity (Monaghan 1992; Liu & Liu 2003, sect. 4.4.2):

  .. math:: \Pi_{ab} = \frac{-\alpha_\pi \bar c_{ab}\mu_{ab} + \beta_\pi \mu_{ab}^2}{\bar\rho_{ab}}
            \ \text{if}\ \mathbf{v}_{ab}\cdot\mathbf{x}_{ab} < 0,\ \text{else } 0,\qquad
            \mu_{ab} = \frac{h_{ab}\,\mathbf{v}_{ab}\cdot\mathbf{x}_{ab}}{|\mathbf{x}_{ab}|^2 + 0.01 h_{ab}^2}.

- Artificial pressure (Monaghan 2000, *SPH without tensile instability*): the pressure term of a pair gains
  :math:`R_{ab} f_{ab}^n`, :math:`f_{ab} = W(r_{ab}) / W(\Delta p)`, :math:`R_{ab} = R_a + R_b` with
  :math:`R_i = \epsilon |P_i| / \rho_i^2` for :math:`P_i < 0` and :math:`R_i = 0.01\,P_i/\rho_i^2` otherwise
  (the small positive-pressure value Monaghan (2000) recommends).

- Shepard density renormalisation (Shepard 1968; Colagrossi & Landrini 2003):
  :math:`\rho_a = \sum_b m_b W_{ab} / \sum_b (m_b/\rho_b) W_{ab}`, the self term included.

- Kernel-gradient correction (Bonet & Lok 1999; Randles & Libersky 1996):
  :math:`\tilde\nabla W_{ab} = \mathbf{L}_a^{-1}\nabla W_{ab}`,
  :math:`\mathbf{L}_a = \sum_b (m_b/\rho_b)\,\nabla W_{ab}\otimes(\mathbf{x}_b - \mathbf{x}_a)`, which makes
  the gradient of a linear field exact where the support is truncated (at walls, without wall particles).
  Where :math:`\mathbf{L}_a` is close to singular (too few or coplanar neighbours) the uncorrected gradient
  is used: see :func:`invert_correction`.
"""

from __future__ import annotations

import math

import numpy as np

from rbcsph.physics.free_surface import surface_correction_flags
from rbcsph.walls.geometry import nearest_wall_distance
from rbcsph.jit import njit, pnjit, prange
from rbcsph.physics.kernels import kernel_w
from rbcsph.solver.cells import LISTED_SPANS, neighbour_span

# L is used only if det(L) / (trace(L)/3)^3 exceeds this (a scale-free measure of how far L is from
# singular: 1 for L proportional to I, 0 for neighbours on a plane) and trace(L)/3 exceeds TRACE_MIN.
SHAPE_MIN = 0.2
TRACE_MIN = 0.1


@njit(inline="always")
def monaghan_viscosity(mu, cbar, rhobar, alpha, beta):
    """Pi_ab = (-alpha cbar mu + beta mu^2) / rhobar, given mu_ab (< 0 for an approaching pair; the rate
    loop passes mu_ab = h v_ab.x_ab / (r^2 + 0.01 h^2) with v_ab.x_ab clipped at 0, so that a separating
    pair gets mu = 0 and Pi = 0)."""
    return (-alpha * cbar * mu + beta * mu * mu) / rhobar


@njit(inline="always")
def artificial_pressure_coefficient(p, rho, epsilon):
    """R_i = epsilon |P_i| / rho_i^2 if P_i < 0, else 0.01 P_i / rho_i^2 (Monaghan 2000)."""
    if p < 0.0:
        return -epsilon * p / (rho * rho)
    return 0.01 * p / (rho * rho)


@njit(inline="always")
def invert_correction(l00, l01, l02, l10, l11, l12, l20, l21, l22):
    """Inverse of the 3x3 correction matrix L (row-major), or the identity where L is near singular.

    Returns the nine entries of L^-1 and a flag (1.0 if corrected, 0.0 if the identity was used).
    """
    det = (l00 * (l11 * l22 - l12 * l21) - l01 * (l10 * l22 - l12 * l20) + l02 * (l10 * l21 - l11 * l20))
    tr3 = (l00 + l11 + l22) / 3.0
    if tr3 < TRACE_MIN or det <= SHAPE_MIN * tr3 * tr3 * tr3:
        return 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0
    inv = 1.0 / det
    return ((l11 * l22 - l12 * l21) * inv, (l02 * l21 - l01 * l22) * inv, (l01 * l12 - l02 * l11) * inv,
            (l12 * l20 - l10 * l22) * inv, (l00 * l22 - l02 * l20) * inv, (l02 * l10 - l00 * l12) * inv,
            (l10 * l21 - l11 * l20) * inv, (l01 * l20 - l00 * l21) * inv, (l00 * l11 - l01 * l10) * inv,
            1.0)


@pnjit
def shepard_filter(pos, rho, mass, h, offsets, indices, kid, support, rho_out):
    """Shepard-renormalised density into ``rho_out`` (gather loop; the self term W(0) included)."""
    n = pos.shape[0]
    for a in prange(n):
        w0 = kernel_w(kid, 0.0, h[a])
        num = mass[a] * w0
        den = mass[a] / rho[a] * w0
        for k in range(offsets[a], offsets[a + 1]):
            b = indices[k]
            dx = pos[a, 0] - pos[b, 0]
            dy = pos[a, 1] - pos[b, 1]
            dz = pos[a, 2] - pos[b, 2]
            r2 = dx * dx + dy * dy + dz * dz
            hab = 0.5 * (h[a] + h[b])
            if r2 >= (support * hab) ** 2:
                continue
            w = kernel_w(kid, math.sqrt(r2), hab)
            num += mass[b] * w
            den += mass[b] / rho[b] * w
        rho_out[a] = num / den


@njit(inline="always")
def hydrostatic_density(a, pos, rho0, b, gamma, gx, gy, gz, g_dot_xs):
    r"""Particle a's :math:`\rho^H_a` (the body of :func:`hydrostatic_densities`)."""
    p_hydro = rho0 * (gx * pos[a, 0] + gy * pos[a, 1] + gz * pos[a, 2] - g_dot_xs)
    return rho0 * max(1.0 + p_hydro / b, 1e-6) ** (1.0 / gamma)


@pnjit
def hydrostatic_densities(pos, rho0, b, gamma, gx, gy, gz, g_dot_xs, rho_h):
    r""":math:`\rho^H_a = \rho_0 (1 + P^H_a/B)^{1/\gamma}`, :math:`P^H_a = \rho_0 (\mathbf{g}\cdot\mathbf{x}_a -
    \mathbf{g}\cdot\mathbf{x}_s)` (the hydrostatic density of the Fourtakas diffusion,
    :func:`rbcsph.physics.terms.dynamic_density`, base kept >= 1e-6) of every particle into ``rho_h``."""
    for a in prange(pos.shape[0]):
        rho_h[a] = hydrostatic_density(a, pos, rho0, b, gamma, gx, gy, gz, g_dot_xs)


@njit(inline="always")
def shepard_dynamic_density(a, pos, rho, rho_h, mass, h, n_spans, offsets, indices, cell_start, cell_of, dims,
                            kid, support):
    r"""Particle a's density by the Shepard filter of its dynamic part (:func:`shepard_filter_dynamic`, the
    loop that calls it; the device's :func:`rbcsph.gpu.stages.shepard_dynamic` too): the neighbours ``b`` are
    those of the ``n_spans`` spans of :func:`rbcsph.solver.cells.neighbour_span` (a CSR list, ``dims`` empty:
    one span, ``b = indices[k]``; cells: nine, ``b = k``), the self term first."""
    listed = dims.shape[0] == 0
    w0 = kernel_w(kid, 0.0, h[a])
    num = mass[a] / rho[a] * w0 * (rho[a] - rho_h[a])
    den = mass[a] / rho[a] * w0
    for r in range(n_spans):
        lo, hi = neighbour_span(a, r, offsets, cell_start, cell_of, dims)
        for k in range(lo, hi):
            b = indices[k] if listed else k
            if b == a:  # (cells hold a itself: its term is the self term above; a list never does)
                continue
            dx = pos[a, 0] - pos[b, 0]
            dy = pos[a, 1] - pos[b, 1]
            dz = pos[a, 2] - pos[b, 2]
            r2 = dx * dx + dy * dy + dz * dz
            hab = 0.5 * (h[a] + h[b])
            if r2 >= (support * hab) ** 2:
                continue
            vw = mass[b] / rho[b] * kernel_w(kid, math.sqrt(r2), hab)
            num += vw * (rho[b] - rho_h[b])
            den += vw
    return rho_h[a] + num / den


@pnjit
def shepard_filter_dynamic(pos, rho, rho_h, mass, h, offsets, indices, kid, support, rho_out):
    r"""Shepard filter of the density less its hydrostatic part into ``rho_out`` (gather loop; self term
    included): :math:`\rho_a = \rho^H_a + \sum_b V_b (\rho_b - \rho^H_b) W_{ab} / \sum_b V_b W_{ab}`,
    :math:`V_b = m_b/\rho_b`, ``rho_h`` the hydrostatic density :math:`\rho^H` of every particle (that of
    the Fourtakas diffusion, :func:`rbcsph.physics.terms.dynamic_density`). The plain filter averages the
    hydrostatic density itself, which is linear in depth and so is biased where a wall or the surface cuts
    the support (the floor layer's average lies above it: its density, and pressure, drop by rho0 g times
    the kernel centroid's offset, about 2 % of rho0 g H at 10^3 every filter); this one smooths only the
    dynamic part, and is the plain filter where rho^H = rho0. ``offsets``, ``indices``: the CSR neighbour
    list (:func:`shepard_dynamic_density` of each particle)."""
    no_cells = np.empty(0, dtype=np.int64)
    for a in prange(pos.shape[0]):
        rho_out[a] = shepard_dynamic_density(a, pos, rho, rho_h, mass, h, LISTED_SPANS, offsets, indices,
                                             no_cells, no_cells, no_cells, kid, support)


def shepard_density(pos, rho, mass, h, offsets, indices, kid, support) -> np.ndarray:
    """Convenience wrapper returning a new array (tests, scripts)."""
    out = np.empty_like(rho)
    shepard_filter(pos, rho, mass, h, offsets, indices, kid, support, out)
    return out


# --------------------------------------------------------------------------------------------------
# Which particles get the kernel-gradient correction
# --------------------------------------------------------------------------------------------------
@pnjit
def flag_near_walls(pos, h, support, planes, boxes, mode, correct):
    """correct[a] = 1 where the kernel support of a reaches a wall or obstacle (mode 1) or always (mode 2)."""
    for a in prange(pos.shape[0]):
        if mode == 2:
            correct[a] = 1
            continue
        if mode == 0:
            correct[a] = 0
            continue
        near = nearest_wall_distance(pos[a, 0], pos[a, 1], pos[a, 2], planes, boxes) < support * h[a]
        correct[a] = 1 if near else 0


#: ``solver.kernel_correction`` -> the mode of :func:`correction_flags`.
CORRECTION_MODE = {"off": 0, "walls": 1, "all": 2, "free-surface": 3}


def correction_flags(mode, pos, h, support, planes, boxes, p_fixed, correct) -> None:
    """``correct[a] = 1`` for the particles that get the kernel-gradient correction: none (mode 0), those
    whose support reaches a wall (1), all (2), or the free-surface particles held at P = 0 (3,
    ``p_fixed``: the zero-pressure surface of paper 3.2, marked at t = 0;
    :func:`rbcsph.physics.free_surface.surface_correction_flags`)."""
    if mode == 3:
        surface_correction_flags(p_fixed, correct)
    else:
        flag_near_walls(pos, h, support, planes, boxes, mode, correct)
