r"""Equation of state: the Tait equation for weakly compressible water.

.. math:: P - P_0 = B\left[\left(\frac{\rho}{\rho_0}\right)^{\gamma} - 1\right],\qquad
          B = \frac{\rho_0 c_0^2}{\gamma},\quad \gamma = 7

(Monaghan 1994; Batchelor 1967). ``c0`` is an artificial speed of sound, chosen at least ten times the
largest expected flow speed so that density fluctuations stay below about 1 % (Monaghan 1994).
Pressures here are gauge pressures, P − P0 (the atmosphere P0 does not enter the forces).
"""

from __future__ import annotations

import math

from rbcsph.jit import njit


def tait_coefficient(rho0: float, c0: float, gamma: float = 7.0) -> float:
    """B = rho0 c0^2 / gamma  [Pa]."""
    return rho0 * c0 * c0 / gamma


def sound_speed_for(max_speed: float, factor: float = 10.0) -> float:
    """c0 = factor × the largest expected speed (default 10, Monaghan 1994)."""
    return factor * max_speed


@njit(inline="always")
def tait_pressure(rho, rho0, b, gamma):
    """Gauge pressure P − P0 = B[(rho/rho0)^gamma − 1]  [Pa]."""
    return b * ((rho / rho0) ** gamma - 1.0)


@njit(inline="always")
def tait_density(p, rho0, b, gamma):
    """Inverse of :func:`tait_pressure`: rho = rho0 (1 + p/B)^(1/gamma)  [kg/m^3]."""
    return rho0 * (1.0 + p / b) ** (1.0 / gamma)


@njit(inline="always")
def local_sound_speed(rho, rho0, c0, gamma):
    """c = c0 (rho/rho0)^((gamma−1)/2), the sound speed of the Tait fluid at density rho  [m/s].

    For the usual gamma = 7 the power is a cube, computed by multiplication (this is evaluated for every
    approaching pair of the artificial viscosity, where a general power costs as much as the rest).
    """
    x = rho / rho0
    if gamma == 7.0:
        return c0 * x * x * x
    return c0 * x ** (0.5 * (gamma - 1.0))


def hydrostatic_density(depth, rho0: float, b: float, g: float, gamma: float = 7.0):
    """Density that makes the Tait pressure hydrostatic, rho0 g depth, at the given depth (array)."""
    import numpy as np

    return rho0 * (1.0 + rho0 * g * np.asarray(depth, dtype=float) / b) ** (1.0 / gamma)


def max_speed_estimate(height: float, g: float = 9.81) -> float:
    """sqrt(2 g H): the largest speed a fluid falling from height H can reach  [m/s]."""
    return math.sqrt(2.0 * g * height)
