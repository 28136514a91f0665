r"""The physics terms of the SPH rates, each written once as a small function (paper eqs. 2-4, and the
terms this project adds).

The neighbour loop of :mod:`rbcsph.physics.rates` calls these for every pair *a*-*b* (or once per particle),
and the force budget (:mod:`rbcsph.diagnostics.budget`) gets its columns from that same loop, with one term switched
on at a time: no term is written twice. Notation: :math:`\mathbf{x}_{ab} = \mathbf{x}_a - \mathbf{x}_b`,
:math:`\mathbf{v}_{ab} = \mathbf{v}_a - \mathbf{v}_b`, :math:`h_{ab} = (h_a + h_b)/2`,
:math:`\eta^2 = 0.01 h_{ab}^2`, :math:`\nabla W_{ab}` the kernel gradient with respect to
:math:`\mathbf{x}_a` (corrected by :math:`\mathbf{L}_a^{-1}` where asked), :math:`\gamma_a` and
:math:`\nabla\gamma_a` the fluid fraction of the kernel and its gradient (:mod:`rbcsph.walls.integrals`).

- Momentum pair terms are returned as the *coefficient of* :math:`\nabla W_{ab}` (the loop adds
  ``coef * gradW``), except the laminar viscosity, a coefficient of :math:`\mathbf{v}_{ab}`.
- Continuity pair terms are returned as their contribution to :math:`\dot\rho_a`.
- Wall terms (``solver.wall_model = "boundary-integral"``) act once per particle, before the particle's
  sums are divided by :math:`\gamma_a`.

The expressions keep the order of their floating-point operations: moving a term here from the loop
changed no bit of a result (the 300-step reference of the paper's recipe is reproduced bit for bit).

Adding a term: write its function here (formula in the docstring, citation), give it a bit in
:data:`rbcsph.physics.rates.TERM_NAMES` if it enters the momentum equation (it becomes a column of the force
budget by itself), and call it in :func:`rbcsph.physics.rates.rate_sums` (in its pair loop, or among the
per-particle terms after it) under that bit. Two rules keep the loop fast and right: a term takes scalars
(an array passed to an inlined function in the pair loop costs a reference count per pair: measured, the
continuity sweep 1.35 times dearer), and after editing this file delete Numba's cache of the modules that
inline it (``find src -name '*.nb[ic]' -delete``: the cache does not see a change in another module).
"""

from __future__ import annotations

from rbcsph.physics.corrections import monaghan_viscosity
from rbcsph.jit import njit

#: Factor of the continuity wall term, 2: the work-conjugate of the wall pressure force
#: :math:`2 P_a/\rho_a\,\nabla\gamma_a/\gamma_a`, so that a particle moving along :math:`\nabla\gamma`
#: exchanges no energy with the wall. The kinematic form :math:`d(\gamma\rho)/dt` (factor 1) gains
#: :math:`(P/\rho)\,\mathbf{v}\cdot\nabla\gamma/\gamma` per unit mass and time and was seen to drive a
#: growing oscillation at the tank's edges and corners at 5.7 mm (docs/formulation.md, "Walls").
WALL_CONTINUITY = 2.0


# ------------------------------------------------------------------------------------------------
# Continuity (eq. 2) and density diffusion
# ------------------------------------------------------------------------------------------------
@njit(inline="always")
def continuity_pair(mb, vx, vy, vz, gx, gy, gz):
    r""":math:`m_b\,\mathbf{v}_{ab}\cdot\nabla W_{ab}`: the pair's share of :math:`\dot\rho_a` (eq. 2)."""
    return mb * (vx * gx + vy * gy + vz * gz)


@njit(inline="always")
def molteni_diffusion(delta, hab, c0, rhoa, rhob, mb, xdotg, r2):
    r"""Density diffusion of delta-SPH (Molteni & Colagrossi 2009), the pair's share of :math:`\dot\rho_a`:

    :math:`\delta\,h_{ab}\,c_0\,2(\rho_b-\rho_a)\,\frac{\mathbf{x}_{ba}\cdot\nabla W_{ab}}
    {|\mathbf{x}_{ab}|^2+\eta^2}\,\frac{m_b}{\rho_b}`, with ``xdotg`` :math:`=\mathbf{x}_{ab}\cdot\nabla
    W_{ab}` (negative): a denser neighbour raises :math:`\rho_a`, so density diffuses from high to low.
    The same operator as :func:`fourtakas_diffusion`, on the density itself.
    """
    return fourtakas_diffusion(delta, hab, c0, rhoa, rhob, mb, rhob, xdotg, r2)


@njit(inline="always")
def fourtakas_diffusion(delta, hab, c0, dyn_a, dyn_b, mb, rhob, xdotg, r2):
    r"""Density diffusion with the hydrostatic part taken out (Fourtakas et al. 2019, the "DDT" of
    DualSPHysics in its per-particle form), the pair's share of :math:`\dot\rho_a`:

    :math:`\delta\,h_{ab}\,c_0\,2(\tilde\rho_b-\tilde\rho_a)\,\frac{\mathbf{x}_{ba}\cdot\nabla W_{ab}}
    {|\mathbf{x}_{ab}|^2+\eta^2}\,\frac{m_b}{\rho_b}`, with the dynamic density
    :math:`\tilde\rho = \rho - \rho^H(\mathbf{x})` (``dyn_a``, ``dyn_b``: :func:`dynamic_density`).
    A fluid whose density is the Tait density of the hydrostatic pressure gets no flux between any two
    particles, whatever part of their supports the walls or the free surface cut: the diffusion sees no
    density jump at a wall (the Molteni form diffuses the hydrostatic gradient itself, which, where a wall
    or the surface cuts the support, is a net flux out of the layer). Antisymmetric in a, b up to the
    volumes :math:`m_b/\rho_b`: :math:`\sum_a \frac{m_a}{\rho_a}\dot\rho_a = 0` (mass conserved).
    """
    return delta * hab * c0 * 2.0 * (dyn_b - dyn_a) * (-xdotg) / (r2 + 0.01 * hab * hab) * mb / rhob


@njit(inline="always")
def dynamic_density(rho, rho0, b, gamma, p_hydro):
    r""":math:`\tilde\rho = \rho - \rho^H`, :math:`\rho^H = \rho_0 (1 + P^H/B)^{1/\gamma}` the Tait density
    of the hydrostatic pressure :math:`P^H = \rho_0\,\mathbf{g}\cdot(\mathbf{x}-\mathbf{x}_s)` (``p_hydro``;
    :math:`\mathbf{x}_s` on the initial free surface, so that the initial state of the standard form, whose
    density is :math:`\rho^H`, has :math:`\tilde\rho = 0`; Fourtakas et al. 2019). Above the surface
    :math:`P^H < 0`; the base is kept positive (:math:`\ge 10^{-6}`)."""
    return rho - rho0 * max(1.0 + p_hydro / b, 1e-6) ** (1.0 / gamma)


@njit(inline="always")
def smoothing_length_rate(h, rho, drho):
    r""":math:`\dot h_a = -\frac{h_a}{3\rho_a}\dot\rho_a` (variable smoothing length, Liu & Liu 2003, 4.5)."""
    return -h / (3.0 * rho) * drho


# ------------------------------------------------------------------------------------------------
# Momentum (eqs. 3 and 4): coefficients of grad W_ab
# ------------------------------------------------------------------------------------------------
@njit(inline="always")
def symmetric_pressure(mb, pa_rho2, pb_rho2):
    r"""Pressure term of eq. (4): :math:`-m_b\left(\frac{P_a}{\rho_a^2}+\frac{P_b}{\rho_b^2}\right)`
    (of :math:`P_{mod}` in the modified form; conserves momentum)."""
    return -mb * (pa_rho2 + pb_rho2)


@njit(inline="always")
def difference_pressure(mb, inv_rhob, pa, pb, inv_rhoa):
    r"""Pressure term in the difference form, eq. (3) with the volume :math:`1/\rho_b`:
    :math:`-\frac{m_b}{\rho_b}\frac{P_b - P_a}{\rho_a}` (exact for a linear field with a corrected
    gradient; docs/formulation.md for the sign and the volume)."""
    return -mb * inv_rhob * (pb - pa) * inv_rhoa


@njit(inline="always")
def artificial_viscosity(mb, hab, vdotx, inv_den, cbar, rhobar, alpha, beta):
    r"""Monaghan's artificial viscosity, :math:`-m_b\Pi_{ab}` (:func:`rbcsph.physics.corrections.monaghan_viscosity`)
    with :math:`\mu_{ab} = h_{ab}\min(\mathbf{v}_{ab}\cdot\mathbf{x}_{ab}, 0)/(|\mathbf{x}_{ab}|^2+\eta^2)`
    (``vdotx`` :math:`=\mathbf{v}_{ab}\cdot\mathbf{x}_{ab}`, ``inv_den`` :math:`=1/(r^2+\eta^2)`;
    a ``min``, not a branch: whether a pair approaches is random in a disordered flow)."""
    mu = hab * min(vdotx, 0.0) * inv_den
    return -(mb * monaghan_viscosity(mu, cbar, rhobar, alpha, beta))


@njit(inline="always")
def artificial_pressure(mb, ra, rb, fn):
    r"""Monaghan's (2000) artificial pressure, :math:`-m_b (R_a + R_b) f_{ab}^n` (``fn`` from
    :func:`rbcsph.physics.rates.pair_kernel_values`, :math:`R` from
    :func:`rbcsph.physics.corrections.artificial_pressure_coefficient`). Standard form only."""
    return -(mb * (ra + rb) * fn)


@njit(inline="always")
def laminar_viscosity(nu, mb, xdotg, inv_rhob, inv_den):
    r"""Laminar viscosity of eqs. (3)-(4), the coefficient of :math:`\mathbf{v}_{ab}`:
    :math:`\frac{2\nu\,m_b\,\mathbf{x}_{ab}\cdot\nabla W_{ab}}{\rho_b(|\mathbf{x}_{ab}|^2+\eta^2)}`."""
    return 2.0 * nu * mb * xdotg * inv_rhob * inv_den


# ------------------------------------------------------------------------------------------------
# Walls (boundary-integral model; Kulasegaram et al. 2004, Ferrand et al. 2013)
# ------------------------------------------------------------------------------------------------
@njit(inline="always")
def wall_continuity(rhoa, vx, vy, vz, grad_gamma):
    r"""Continuity wall term of a wall at rest, energy-consistent form:
    :math:`-2\rho_a\,\mathbf{v}_a\cdot\nabla\gamma_a` (:data:`WALL_CONTINUITY`; the sum
    :math:`\sum_b m_b\mathbf{v}_{ab}\cdot\nabla W_{ab}` plus this is then divided by :math:`\gamma_a`)."""
    return -(WALL_CONTINUITY * rhoa * (vx * grad_gamma[0] + vy * grad_gamma[1] + vz * grad_gamma[2]))


@njit(inline="always")
def add_wall_pressure(s, own_coef, grad_gamma, hydro_coef, hydro):
    r"""One component of the pair sum ``s`` with the wall pressure term added,
    :math:`s + \sum_w \frac{P_a + P_w}{\rho_a}\partial\gamma_{a,w}`. With the wall pressure
    hydrostatic from the particle, :math:`P_w(\mathbf{y}) = P_a + \rho_a\mathbf{g}\cdot
    (\mathbf{y}-\mathbf{x}_a)`, integrated over each face as clipped by the others, that is
    :math:`2\frac{P_a}{\rho_a}\partial\gamma_a + H_a`
    (``own_coef`` :math:`= 2P_a/\rho_a` in the symmetric forms, 0 in the difference forms;
    ``hydro_coef`` 1 in the standard form, 0 in the modified one, where :math:`P_{mod,w} = P_{mod,a}`;
    :math:`H_a` the hydrostatic moment of :func:`rbcsph.walls.fields.wall_fields`)."""
    return s + own_coef * grad_gamma + hydro_coef * hydro
