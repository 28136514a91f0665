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
    diffuses from high to low).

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
from the analytic walls (:mod:`rbcsph.wall_integrals`):
    :math:`\dot\rho_a = \frac{1}{\gamma_a}\left(\sum_b m_b\,\mathbf{v}_{ab}\cdot\nabla W_{ab}
    - 2\rho_a\,\mathbf{v}_a\cdot\nabla\gamma_a\right)` (walls at rest; the factor 2, WALL_CONTINUITY,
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

Smoothing length, variable (Liu & Liu 2003, sect. 4.5): :math:`\dot h_a = -\frac{h_a}{3\rho_a}\dot\rho_a`.

All in one gather loop over particles (:func:`rate_sums`): for each particle the correction matrix is
summed first over its neighbours, then the rates in a second sweep of the same neighbours (still in cache).
What depends on one particle only (:math:`P_b/\rho_b^2`, :math:`c_b`, :math:`R_b`, :math:`1/\rho_b`) is
computed once per particle beforehand (:func:`particle_terms`), and each pair takes two divisions for
:math:`1/r` and :math:`1/h_{ab}` and multiplies by them afterwards (docs/performance.md: divisions set the
cost of this loop).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from rbcsph.corrections import artificial_pressure_coefficient, invert_correction, monaghan_viscosity
from rbcsph.eos import local_sound_speed
from rbcsph.jit import njit, pnjit, prange
from rbcsph.kernels import kernel_f_fast, kernel_shape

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

#: factor of the continuity wall term -rho_a v_a . grad gamma_a / gamma_a of the boundary-integral model:
#: 2 makes it the work-conjugate of the wall pressure force 2 P_a/rho_a grad gamma_a/gamma_a, so that a
#: particle moving along grad gamma exchanges with the wall no energy (the kinematic form d(gamma rho)/dt,
#: factor 1, gains (P/rho) v.grad gamma/gamma per unit mass and time and was seen to drive a growing
#: oscillation at the tank's edges and corners at 5.7 mm; docs/formulation.md)
WALL_CONTINUITY = 2.0

# columns of the per-particle terms (see particle_terms)
P_OVER_RHO2 = 0   # P / rho^2 [m^2/s^2]
SOUND = 1         # sound speed c [m/s]
AP_COEF = 2       # artificial-pressure R [m^2/s^2]
INV_RHO = 3       # 1 / rho [m^3/kg]
N_TERMS = 4

RateParams = namedtuple("RateParams", [
    "kid",          # kernel id (rbcsph.kernels)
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
])


def compute_rates(pos, vel, rho, mass, h, p, correct, offsets, indices, prm, drho, acc, dh, corrected,
                  mode=BOTH, terms=None, pair_f=None, pair_ap=None, cache=NO_CACHE, walls=None):
    """Rates of every particle; see the module docstring for the equations. Gather-style.

    ``mode``: BOTH (default), CONTINUITY (only ``drho`` and ``dh``; ``acc`` untouched) or MOMENTUM (only
    ``acc``; ``drho`` and ``dh`` untouched) — the Euler step updates the density first, then computes the
    forces from the new density (see :mod:`rbcsph.integrators`). ``terms``: an ``(N, N_TERMS)`` work array
    for the per-particle terms (allocated here if not given; the solver passes one kept between steps, so
    that a step allocates nothing).

    Pair cache: with ``cache=STORE`` (``mode`` CONTINUITY) the kernel-gradient factor F and the
    artificial-pressure factor of every listed pair go to ``pair_f[k]``, ``pair_ap[k]`` (arrays at least
    as long as ``indices``; F = 0 for a pair outside the support); a following call with ``cache=REUSE``
    (``mode`` MOMENTUM) at the *same* positions and smoothing lengths reads them instead of evaluating the
    kernel again (the same numbers if the arrays are float64).

    ``walls``: with ``prm.wall_bi``, the tuple ``(gamma, grad_gamma, hydro)`` of
    :func:`rbcsph.wall_integrals.wall_fields` at these positions (see "Walls" in the module docstring).
    """
    if walls is None:
        if prm.wall_bi:
            raise ValueError("the boundary-integral wall model needs walls = (gamma, grad_gamma, hydro)")
        walls = _NO_WALLS
    if terms is None:
        terms = np.empty((rho.shape[0], N_TERMS))
    if mode != CONTINUITY:
        particle_terms(rho, p, prm, terms)
    if cache == NO_CACHE:
        pair_f = pair_ap = _NO_PAIRS
    elif pair_f is None or pair_ap is None or min(len(pair_f), len(pair_ap)) < offsets[-1]:
        raise ValueError("the pair cache needs pair_f and pair_ap at least as long as the neighbour list")
    elif (cache == STORE) != (mode == CONTINUITY) or mode == BOTH:
        raise ValueError("the pair cache is stored by the CONTINUITY sweep and reused by the MOMENTUM sweep")
    rate_sums(pos, vel, rho, mass, h, p, terms, correct, offsets, indices, prm, drho, acc, dh, corrected, mode,
              pair_f, pair_ap, cache, walls[0], walls[1], walls[2])


_NO_PAIRS = np.empty(0)
_NO_WALLS = (np.ones(0), np.zeros((0, 3)), np.zeros((0, 3)))


@pnjit
def particle_terms(rho, p, prm, terms):
    """Per-particle parts of the pair terms, from the density and pressure: P/rho^2, the sound speed
    c = c0 (rho/rho0)^((gamma-1)/2), Monaghan's R (artificial pressure) and 1/rho (columns P_OVER_RHO2,
    SOUND, AP_COEF, INV_RHO)."""
    for a in prange(rho.shape[0]):
        inv_rho = 1.0 / rho[a]
        terms[a, P_OVER_RHO2] = p[a] * inv_rho * inv_rho
        terms[a, SOUND] = local_sound_speed(rho[a], prm.rho0, prm.c0, prm.gamma)
        terms[a, AP_COEF] = artificial_pressure_coefficient(p[a], rho[a], prm.ap_epsilon)
        terms[a, INV_RHO] = inv_rho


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
def correction_matrix(a, pos, rho, mass, h, offsets, indices, kid, support):
    """L_a^-1 (nine entries, row-major) and a flag (1.0 if L_a was inverted, 0.0 if the identity is used),
    with L_a = sum_b V_b gradW_ab (x) (x_b - x_a) (:func:`rbcsph.corrections.invert_correction`)."""
    xa = pos[a, 0]
    ya = pos[a, 1]
    za = pos[a, 2]
    ha = h[a]
    l00 = l01 = l02 = l11 = l12 = l22 = 0.0
    for k in range(offsets[a], offsets[a + 1]):
        b = indices[k]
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


@pnjit
def rate_sums(pos, vel, rho, mass, h, p, terms, correct, offsets, indices, prm, drho, acc, dh, corrected,
              mode, pair_f, pair_ap, cache, gamma, grad_gamma, hydro):
    """The neighbour sums of :func:`compute_rates` (``terms`` filled by :func:`particle_terms` unless
    ``mode`` is CONTINUITY; ``cache`` NO_CACHE, STORE or REUSE, see there); no allocation."""
    n = pos.shape[0]
    kid = prm.kid
    support = prm.support
    symmetric_all = prm.form == STANDARD_SYMMETRIC or prm.form == MODIFIED_SYMMETRIC
    viscous_av = prm.alpha + prm.beta > 0.0
    # artificial pressure: standard form only (a case with it enabled in the modified form is refused,
    # rbcsph.config.Solver; P_mod is not the pressure whose sign the term needs)
    ap_on = prm.form < MODIFIED and prm.ap_epsilon > 0.0
    for a in prange(n):
        xa = pos[a, 0]
        ya = pos[a, 1]
        za = pos[a, 2]
        ha = h[a]
        rhoa = rho[a]
        # --- 1. kernel-gradient correction matrix (identity where not asked)
        m00, m01, m02, m10, m11, m12, m20, m21, m22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        flag = 0.0
        if correct[a]:
            m00, m01, m02, m10, m11, m12, m20, m21, m22, flag = correction_matrix(
                a, pos, rho, mass, h, offsets, indices, kid, support)
        corrected[a] = 1 if flag > 0.0 else 0
        symmetric = symmetric_all or (prm.form == STANDARD_DIFFERENCE and flag == 0.0)
        # --- 2. rates
        vxa = vel[a, 0]
        vya = vel[a, 1]
        vza = vel[a, 2]
        pa = p[a]
        if mode != CONTINUITY:
            pa_rho2 = terms[a, P_OVER_RHO2]
            ca = terms[a, SOUND]
            ra = terms[a, AP_COEF]
            inv_rhoa = terms[a, INV_RHO]
        else:
            pa_rho2 = ca = ra = inv_rhoa = 0.0
        sdrho = 0.0
        sx = 0.0
        sy = 0.0
        sz = 0.0
        for k in range(offsets[a], offsets[a + 1]):
            b = indices[k]
            dx = xa - pos[b, 0]
            dy = ya - pos[b, 1]
            dz = za - pos[b, 2]
            r2 = dx * dx + dy * dy + dz * dz
            hab = 0.5 * (ha + h[b])
            if cache == REUSE:
                f = pair_f[k]
                if f == 0.0:  # outside the support (or coincident): no contribution
                    continue
                fn = pair_ap[k]
            else:
                # beyond the support, or a coincident particle (its gradient is zero): no contribution
                if r2 >= (support * hab) ** 2 or r2 == 0.0:
                    if cache == STORE:
                        pair_f[k] = 0.0
                    continue
                f, fn = pair_kernel_values(kid, r2, hab, ap_on and (mode != CONTINUITY or cache == STORE),
                                           prm.ap_dp, prm.ap_n)
                if cache == STORE:
                    pair_f[k] = f
                    pair_ap[k] = fn
            gx0 = f * dx
            gy0 = f * dy
            gz0 = f * dz
            if flag > 0.0:
                gx = m00 * gx0 + m01 * gy0 + m02 * gz0
                gy = m10 * gx0 + m11 * gy0 + m12 * gz0
                gz = m20 * gx0 + m21 * gy0 + m22 * gz0
            else:
                gx = gx0
                gy = gy0
                gz = gz0
            mb = mass[b]
            vbx = vxa - vel[b, 0]
            vby = vya - vel[b, 1]
            vbz = vza - vel[b, 2]
            xdotg = dx * gx + dy * gy + dz * gz
            if mode != MOMENTUM:
                # continuity, eq. (2)
                sdrho += mb * (vbx * gx + vby * gy + vbz * gz)
                if prm.delta > 0.0:
                    rhob = rho[b]
                    sdrho += (prm.delta * hab * prm.c0 * 2.0 * (rhob - rhoa) * (-xdotg)
                              / (r2 + 0.01 * hab * hab) * mb / rhob)
                if mode == CONTINUITY:
                    continue
            inv_rhob = terms[b, INV_RHO]
            # 1 / (r^2 + eta^2), eta = 0.1 h_ab: shared by the artificial and the laminar viscosity
            inv_den = 1.0 / (r2 + 0.01 * hab * hab)
            # pressure term (coefficient of gradW, with the minus sign of the momentum equation)
            if symmetric:
                coef = -mb * (pa_rho2 + terms[b, P_OVER_RHO2])
            else:  # consistent difference form (standard) or modified pressure, eq. (3)
                coef = -mb * inv_rhob * (p[b] - pa) * inv_rhoa
            if viscous_av:
                # mu_ab = h v_ab.x_ab / (r^2 + eta^2) for approaching pairs, 0 otherwise (min, not a
                # branch: whether a pair approaches is random in a disordered flow)
                mu = hab * min(vbx * dx + vby * dy + vbz * dz, 0.0) * inv_den
                cbar = 0.5 * (ca + terms[b, SOUND])
                coef -= mb * monaghan_viscosity(mu, cbar, 0.5 * (rhoa + rho[b]), prm.alpha, prm.beta)
            if ap_on:
                coef -= mb * (ra + terms[b, AP_COEF]) * fn
            # laminar viscosity of eq. (4): 2 nu m_b (x_ab . gradW) / (rho_b (r^2 + eta^2)) v_ab
            visc = 2.0 * prm.nu * mb * xdotg * inv_rhob * inv_den
            sx += coef * gx + visc * vbx
            sy += coef * gy + visc * vby
            sz += coef * gz + visc * vbz
        inv_gamma = 1.0
        # a corrected particle (the free surface at P = 0) has its gradient completed by L^-1 instead
        wall_terms = prm.wall_bi and flag == 0.0
        if wall_terms:
            inv_gamma = 1.0 / gamma[a]
            if mode != MOMENTUM:
                # wall term of the continuity equation, in the energy-consistent form
                # -WALL_CONTINUITY rho_a v_a . grad gamma_a (see the module docstring)
                sdrho = (sdrho - WALL_CONTINUITY * rhoa * (vxa * grad_gamma[a, 0] + vya * grad_gamma[a, 1]
                                         + vza * grad_gamma[a, 2])) * inv_gamma
        if mode != MOMENTUM:
            drho[a] = sdrho
            dh[a] = -ha / (3.0 * rhoa) * sdrho if prm.variable_h else 0.0
        if mode == CONTINUITY:
            continue
        if wall_terms:
            # wall pressure term: + sum_w (P_a +- P_w)/rho_a grad gamma_w, P_w = P_a + rho_a g.(x_w - x_a)
            # (standard form; in the modified form P_mod,w = P_mod,a): symmetric 2 P_a/rho_a grad gamma + H,
            # difference H; then every sum of the particle is divided by gamma_a
            wcoef = 2.0 * pa_rho2 * rhoa if symmetric else 0.0
            hyd = 1.0 if prm.form < MODIFIED else 0.0
            sx = (sx + wcoef * grad_gamma[a, 0] + hyd * hydro[a, 0]) * inv_gamma
            sy = (sy + wcoef * grad_gamma[a, 1] + hyd * hydro[a, 1]) * inv_gamma
            sz = (sz + wcoef * grad_gamma[a, 2] + hyd * hydro[a, 2]) * inv_gamma
        if prm.form >= MODIFIED:
            acc[a, 0] = sx
            acc[a, 1] = sy
            acc[a, 2] = sz
        else:
            acc[a, 0] = sx + prm.gx
            acc[a, 1] = sy + prm.gy
            acc[a, 2] = sz + prm.gz
