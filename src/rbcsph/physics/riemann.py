r"""The linearised acoustic Riemann problem between two particles, and between a particle and a wall
(``solver.scheme = "riemann"``; Zhang, Hu & Adams 2017, J. Comput. Phys. 335, 605-620).

Between particles *a* (left) and *b* (right), along :math:`\mathbf{e}_{ab} = (\mathbf{x}_b - \mathbf{x}_a)/r`,
the states are :math:`U_L = \mathbf{v}_a\cdot\mathbf{e}_{ab}`, :math:`U_R = \mathbf{v}_b\cdot\mathbf{e}_{ab}`,
:math:`P_L = P_a`, :math:`P_R = P_b`. The linearised (acoustic) Riemann problem has the star state

.. math:: U^* = \frac{U_L + U_R}{2} + \frac{P_L - P_R}{2\rho c}, \qquad
          P^* = \frac{P_L + P_R}{2} + \frac{\rho\,\beta}{2}(U_L - U_R),

exact for linear acoustics with :math:`\beta = c` (:func:`acoustic_star_state`). Zhang et al.'s low-dissipation
limiter takes :math:`\beta = \min(\eta\,\max(U_L - U_R, 0),\ c)`, :math:`\eta = 3`
(``solver.riemann_limiter``; :func:`dissipation_limiter`): no dissipation where the pair separates, a
quadratic one, :math:`\rho\eta(U_L-U_R)^2/2`, for a slow approach, and the acoustic impedance
:math:`\rho c (U_L - U_R)/2` of a full Riemann solver at most.

The SPH equations with the star state (Zhang et al. 2017, eqs. 11-12),
:math:`\dot\rho_a = 2\rho_a\sum_b V_b(\mathbf{v}_a - \mathbf{v}^*)\cdot\nabla W_{ab}` and
:math:`\dot{\mathbf{v}}_a = -2\sum_b m_b \frac{P^*}{\rho_a\rho_b}\nabla W_{ab}`, are the central terms and a
dissipation each: :math:`\rho_a\sum_b V_b\,\mathbf{v}_{ab}\cdot\nabla W_{ab}` and
:math:`-\sum_b m_b\frac{P_a + P_b}{\rho_a\rho_b}\nabla W_{ab}`, which to :math:`O(\delta\rho/\rho)` are the
continuity and symmetric momentum equations this code already sums (eqs. 2 and 4, whose walls and lattice
terms are built for them: they are kept), and

- in continuity, the pressure jump (:func:`continuity_dissipation`),
  :math:`-\rho_a\sum_b V_b \frac{\Delta P_{ab}}{\rho_0 c_0}\,\mathbf{e}_{ab}\cdot\nabla W_{ab}`;
- in momentum, the velocity jump (:func:`momentum_dissipation`),
  :math:`-\sum_b m_b \frac{\bar\rho_{ab}\,\beta\,(U_L - U_R)}{\rho_a\rho_b}\nabla W_{ab}`.

They replace the artificial viscosity and the density diffusion. The pressure jump is taken less its
hydrostatic part, :math:`\Delta P_{ab} = P_a - P_b - \bar\rho_{ab}\,\mathbf{g}\cdot\mathbf{x}_{ab}`: the same
split as the Fourtakas density diffusion and as the mirrored wall state below, so that water at rest under
gravity has no flux where the free surface or a wall cuts the support (the plain jump diffuses the
hydrostatic gradient itself there). The impedance is the reference one, :math:`\rho_0 c_0` (as SPHinXsys
takes it), and :math:`\beta \le c_0`.

**At a wall** (the wall integrals, :mod:`rbcsph.walls.integrals`) the right state is the particle mirrored in
the wall: :math:`U_R = 2u_w - U_L`, :math:`P_R = P_L + \rho\,\mathbf{g}\cdot\mathbf{r}_{aw}`. Then
:math:`U^* = u_w`: the continuity flux through the wall is :math:`-2\rho_a(\mathbf{v}_a - \mathbf{u}_w)\cdot
\nabla\gamma_a`, which is the wall continuity term the code has (:data:`rbcsph.physics.terms.WALL_CONTINUITY`
= 2 is the mirrored state's Riemann flux), and :math:`P^* = (P_a + P_w)/2 + \rho_a\beta_w U_{rel}` with the
approach speed :math:`U_{rel} = (\mathbf{v}_a - \mathbf{u}_w)\cdot(-\nabla\gamma_a)/|\nabla\gamma_a|` and
:math:`\beta_w = \min(2\eta\max(U_{rel},0),c_0)`: the wall pressure term the code has plus
:math:`2\beta_w U_{rel}\nabla\gamma_a` (:func:`wall_dissipation`).
"""

from __future__ import annotations

from rbcsph.jit import njit


@njit(inline="always")
def dissipation_limiter(du, c, eta):
    r""":math:`\beta = \min(\eta\max(\Delta U, 0), c)` (Zhang, Hu & Adams 2017, eq. 20), ``du``
    :math:`= U_L - U_R`, positive where the two states approach."""
    return min(eta * max(du, 0.0), c)


@njit(inline="always")
def star_state(ul, ur, pl, pr, rho, c, beta):
    r"""The star state :math:`(U^*, P^*)` of the linearised Riemann problem (module docstring) with the
    dissipation coefficient ``beta`` (:math:`\beta = c`: the exact acoustic solution)."""
    u_star = 0.5 * (ul + ur) + 0.5 * (pl - pr) / (rho * c)
    p_star = 0.5 * (pl + pr) + 0.5 * rho * beta * (ul - ur)
    return u_star, p_star


@njit(inline="always")
def acoustic_star_state(ul, ur, pl, pr, rho, c):
    r"""The exact solution of the linear acoustic Riemann problem between two uniform states (impedance
    :math:`\rho c`): the interface velocity and pressure, :func:`star_state` with :math:`\beta = c`."""
    return star_state(ul, ur, pl, pr, rho, c, c)


@njit(inline="always")
def momentum_dissipation(mb, rhobar, beta, du, inv_rhoa, inv_rhob):
    r"""The Riemann solver's momentum dissipation, the coefficient of :math:`\nabla W_{ab}`:
    :math:`-m_b\,\bar\rho_{ab}\,\beta\,(U_L - U_R)/(\rho_a\rho_b)`."""
    return -(mb * rhobar * beta * du * inv_rhoa * inv_rhob)


@njit(inline="always")
def continuity_dissipation(rhoa, vol_b, dp, impedance, e_dot_grad):
    r"""The Riemann solver's continuity dissipation, the pair's share of :math:`\dot\rho_a`:
    :math:`-\rho_a V_b\,\Delta P_{ab}\,(\mathbf{e}_{ab}\cdot\nabla W_{ab})/(\rho_0 c_0)` (``dp`` the
    pressure jump less its hydrostatic part; a particle at the higher pressure loses density)."""
    return -(rhoa * vol_b * dp * e_dot_grad / impedance)


@njit(inline="always")
def wall_dissipation(approach, c, eta):
    r"""The coefficient of :math:`\nabla\gamma_a` the mirrored state adds to the wall pressure term,
    :math:`2\beta_w U_{rel}`, :math:`\beta_w = \min(\eta\max(2U_{rel}, 0), c)` (``approach``
    :math:`= U_{rel}`, positive toward the wall): 0 for a particle moving away from the wall."""
    return 2.0 * dissipation_limiter(2.0 * approach, c, eta) * approach
