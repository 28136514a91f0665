"""Tait equation of state (rbcsph.physics.eos).

Theory checked: P - P0 = B[(rho/rho0)^gamma - 1] with B = rho0 c0^2 / gamma (Monaghan 1994), so

- the gauge pressure is zero at rho = rho0, positive above and negative below;
- tait_density is its inverse (round trip rho -> P -> rho and P -> rho -> P);
- dP/drho at rho0 is c0^2 (the artificial sound speed), and local_sound_speed c0 (rho/rho0)^((gamma-1)/2)
  is sqrt(dP/drho) at any rho;
- hydrostatic_density(depth) makes the Tait pressure hydrostatic: P(rho(d)) = rho0 g d.
"""

import math

import numpy as np
import pytest

from rbcsph.physics.eos import (hydrostatic_density, local_sound_speed, max_speed_estimate, sound_speed_for,
                        tait_coefficient, tait_density, tait_pressure)

RHO0 = 1000.0
C0 = 44.29
GAMMA = 7.0
B = tait_coefficient(RHO0, C0, GAMMA)


def test_coefficient():
    """B = rho0 c0^2 / gamma; c0 = 10 x the largest speed sqrt(2 g H)."""
    assert B == pytest.approx(RHO0 * C0 ** 2 / GAMMA, rel=1e-15)
    assert sound_speed_for(2.0) == 20.0
    assert max_speed_estimate(1.0, 9.81) == pytest.approx(math.sqrt(2 * 9.81), rel=1e-15)


def test_zero_at_reference_density():
    """P(rho0) = 0 exactly; P > 0 under compression and P < 0 under expansion."""
    assert tait_pressure(RHO0, RHO0, B, GAMMA) == 0.0
    assert tait_pressure(1.01 * RHO0, RHO0, B, GAMMA) > 0.0
    assert tait_pressure(0.99 * RHO0, RHO0, B, GAMMA) < 0.0
    assert tait_density(0.0, RHO0, B, GAMMA) == RHO0


@pytest.mark.parametrize("ratio", [0.9, 0.99, 0.999999, 1.0, 1.000001, 1.003, 1.05, 1.3])
def test_round_trip(ratio):
    """tait_density(tait_pressure(rho)) = rho and tait_pressure(tait_density(P)) = P."""
    rho = ratio * RHO0
    p = tait_pressure(rho, RHO0, B, GAMMA)
    assert tait_density(p, RHO0, B, GAMMA) == pytest.approx(rho, rel=1e-14)
    p2 = ratio * 1e4 - 1e4 + 500.0  # a pressure of either sign, above -B
    assert tait_pressure(tait_density(p2, RHO0, B, GAMMA), RHO0, B, GAMMA) == pytest.approx(p2, rel=1e-9,
                                                                                             abs=1e-9)


def test_sound_speed():
    """dP/drho (central difference) = c^2 = (c0 (rho/rho0)^((gamma-1)/2))^2; at rho0 it is c0^2."""
    for ratio in (1.0, 0.98, 1.02):
        rho = ratio * RHO0
        d = 1e-5 * RHO0
        dpdrho = (tait_pressure(rho + d, RHO0, B, GAMMA) - tait_pressure(rho - d, RHO0, B, GAMMA)) / (2 * d)
        c = local_sound_speed(rho, RHO0, C0, GAMMA)
        assert dpdrho == pytest.approx(c * c, rel=1e-8)
    assert local_sound_speed(RHO0, RHO0, C0, GAMMA) == C0


def test_hydrostatic_density():
    """P(hydrostatic_density(d)) = rho0 g d at every depth (the initial state of the standard form)."""
    g = 9.81
    depth = np.linspace(0.0, 1.0, 41)
    rho = hydrostatic_density(depth, RHO0, B, g, GAMMA)
    assert rho.shape == depth.shape
    assert rho[0] == RHO0
    assert np.all(np.diff(rho) > 0)
    p = np.array([tait_pressure(r, RHO0, B, GAMMA) for r in rho])
    np.testing.assert_allclose(p, RHO0 * g * depth, rtol=1e-11, atol=1e-9)
    # with c0 = 10 sqrt(2 g H) the density varies by well under 1 % over the depth H (Monaghan 1994)
    assert rho[-1] / RHO0 - 1.0 < 0.01
