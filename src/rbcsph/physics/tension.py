r"""The tension limit (``solver.tension_limit``): how much tension the fluid carries, and what happens past it.

A fluid particle that loses neighbours (a droplet torn off a jet) keeps, by the continuity equation, a
density that follows the lost kernel sum down, so its Tait pressure tends to :math:`-B` however small the
droplet: far more tension than the flow can make (about :math:`\rho_0 U^2`, Bernoulli, with
:math:`U = \sqrt{2 g H}`). With a limit :math:`\lambda` (in units of :math:`\rho_0 U^2`):

- the pressure has a floor, :math:`P \ge p_{min} = -\lambda\rho_0 U^2` (:func:`limit_tension`);
- a particle at the floor's density :math:`\rho_{min}` is not stretched further: the space that opens
  between the particles is void (air), not fluid at a lower density, so its density stops falling
  (:func:`hold_at_tension_limit`).

Unset ("off", the paper's recipe): no floor (:math:`p_{min} = -\infty`, :math:`\rho_{min} = 0`).
Both holds are applied in the rate-modifier stage (:mod:`rbcsph.physics.modifiers`); docs/formulation.md,
"Tension limit", gives the measurements behind the default of this project's recipe (1).
"""

from __future__ import annotations

import math

from rbcsph.physics.eos import tait_density
from rbcsph.jit import njit, pnjit, prange


def tension_floor(tension_limit: float | None, rho0: float, speed: float, b: float,
                  gamma: float) -> tuple[float, float]:
    """``(p_min, rho_min)``: the pressure floor -tension_limit rho0 speed^2 [Pa] and the Tait density of
    that floor [kg/m^3] (0 where the floor is at or below -B, whose density would be 0 or undefined);
    ``(-inf, 0)`` without a limit."""
    if tension_limit is None:
        return -math.inf, 0.0
    p_min = -tension_limit * rho0 * speed * speed
    rho_min = tait_density(p_min, rho0, b, gamma) if p_min > -b else 0.0
    return p_min, rho_min


@njit(inline="always")
def limit_tension(p, p_min):
    """max(p, p_min): the pressure floor (p_min = -inf: none; a NaN stays NaN)."""
    return p_min if p < p_min else p


@pnjit
def hold_at_tension_limit(drho, dh, rho, rho_min):
    """No further stretching at the tension limit: where ``rho <= rho_min`` and the density is still
    falling, drho = dh = 0. Compression (drho > 0) is untouched. Without this a particle that loses its
    neighbours keeps a density that follows its lost kernel sum down (to 0.46 rho0 in the dam break); the
    droplet's equilibrium density rho0 then needs its particles much closer than their spacing, and it
    collapses on itself (docs/formulation.md, "Tension limit")."""
    for a in prange(drho.shape[0]):
        hold_particle_at_tension_limit(a, drho, dh, rho, rho_min)


@njit(inline="always")
def hold_particle_at_tension_limit(a, drho, dh, rho, rho_min):
    """:func:`hold_at_tension_limit` for particle ``a`` (its loop's body, and the CUDA kernel's:
    :mod:`rbcsph.gpu.rates`)."""
    if rho[a] <= rho_min and drho[a] < 0.0:
        drho[a] = 0.0
        dh[a] = 0.0
