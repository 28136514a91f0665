"""The acoustic Riemann solver of ``solver.scheme = "riemann"`` (rbcsph.physics.riemann): its star state
against the exact solution of linear acoustics, its limiter, and its terms in the rate loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rbcsph.physics.riemann import acoustic_star_state, dissipation_limiter, star_state, wall_dissipation

speeds = st.floats(-20.0, 20.0)
pressures = st.floats(-1e5, 1e6)


@settings(max_examples=200, deadline=None)
@given(speeds, speeds, pressures, pressures, st.floats(500.0, 2000.0), st.floats(1.0, 100.0))
def test_acoustic_star_state_is_the_exact_linear_solution(ul, ur, pl, pr, rho, c):
    """Linear acoustics (p_t + rho c^2 u_x = 0, u_t + p_x / rho = 0) carries p + rho c u from the left
    state and p - rho c u from the right one into the star region: both invariants hold there."""
    u, p = acoustic_star_state(ul, ur, pl, pr, rho, c)
    scale = abs(pl) + abs(pr) + rho * c * (abs(ul) + abs(ur)) + 1.0
    assert p + rho * c * u == pytest.approx(pl + rho * c * ul, abs=1e-12 * scale)
    assert p - rho * c * u == pytest.approx(pr - rho * c * ur, abs=1e-12 * scale)


def test_a_block_stopped_by_a_wall_gets_the_water_hammer_pressure():
    """The mirrored state of a wall at rest (U_R = -U_L, P_R = P_L): the interface stops, and the pressure
    rises by rho c U (Joukowsky's water hammer)."""
    rho, c, u0, p0 = 1000.0, 20.0, 1.5, 300.0
    u, p = acoustic_star_state(u0, -u0, p0, p0, rho, c)
    assert u == 0.0
    assert p == pytest.approx(p0 + rho * c * u0, rel=1e-14)


@settings(max_examples=200, deadline=None)
@given(st.floats(-50.0, 50.0), st.floats(1.0, 100.0), st.floats(0.1, 10.0))
def test_limiter(du, c, eta):
    """beta = min(eta max(du, 0), c): nothing for states moving apart, at most the acoustic impedance's c,
    so the limited pressure never exceeds the acoustic solver's; beta = eta du for a slow approach."""
    beta = dissipation_limiter(du, c, eta)
    assert 0.0 <= beta <= c
    if du <= 0.0:
        assert beta == 0.0
    elif eta * du < c:
        assert beta == pytest.approx(eta * du)
    _, p_limited = star_state(du, 0.0, 0.0, 0.0, 1000.0, c, beta)
    _, p_acoustic = acoustic_star_state(du, 0.0, 0.0, 0.0, 1000.0, c)
    assert p_limited <= p_acoustic + 1e-9 * abs(p_acoustic) if du > 0 else p_limited == 0.0


def test_wall_dissipation_pushes_back_only_an_approaching_particle():
    assert wall_dissipation(-1.0, 20.0, 3.0) == 0.0
    assert wall_dissipation(0.0, 20.0, 3.0) == 0.0
    assert wall_dissipation(0.5, 20.0, 3.0) == pytest.approx(2.0 * 3.0 * 1.0 * 0.5)
    assert wall_dissipation(10.0, 20.0, 3.0) == pytest.approx(2.0 * 20.0 * 10.0)


# ------------------------------------------------------------------------------------------------
# the terms in the rate loop
# ------------------------------------------------------------------------------------------------
def _lattice(n=7, dx=0.01, h_factor=1.4):
    from rbcsph.physics.kernels import kernel_info
    from rbcsph.physics.rates import Neighbours
    from scipy.spatial import cKDTree

    g = (np.arange(n) - (n - 1) / 2) * dx
    pos = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T.copy()
    h = np.full(len(pos), h_factor * dx)
    kid, support = kernel_info("wendland-c2").kid, kernel_info("wendland-c2").support
    pairs = cKDTree(pos).query_ball_point(pos, support * h[0] * 1.0001)
    offsets = np.zeros(len(pos) + 1, dtype=np.int64)
    offsets[1:] = np.cumsum([len(p) - 1 for p in pairs])
    indices = np.concatenate([[j for j in sorted(p) if j != i] for i, p in enumerate(pairs)]).astype(np.int64)
    return pos, h, kid, support, Neighbours(offsets, indices)


def _rates(pos, vel, rho, p, h, kid, support, nbr, scheme, gz=0.0, delta=0.1):
    from rbcsph.physics.rates import ARTIFICIAL_VISCOSITY, RIEMANN, Particles, RateArrays, RateParams, compute_rates

    n = len(pos)
    prm = RateParams(kid=kid, support=support, form=0, rho0=1000.0, c0=20.0, gamma=7.0, nu=0.0, gx=0.0, gy=0.0,
                     gz=gz, alpha=0.04, beta=0.0, ap_epsilon=0.0, ap_n=4.0, ap_dp=0.01, delta=delta, variable_h=0,
                     wall_bi=0, diffusion=1, tait_b=1000.0 * 400.0 / 7.0, hydro_gz=gz,
                     scheme=RIEMANN if scheme == "riemann" else ARTIFICIAL_VISCOSITY)
    mass = np.full(n, 1000.0 * 0.01 ** 3)
    out = RateArrays(np.zeros(n), np.zeros((n, 3)), np.zeros(n), np.zeros(n, dtype=np.uint8))
    compute_rates(Particles(pos, vel, rho, mass, h, p, np.zeros(n, dtype=np.uint8)), nbr, prm, out)
    return out


def test_riemann_terms_vanish_for_a_rigid_motion_in_hydrostatic_equilibrium():
    """A block translating uniformly, its pressure hydrostatic: no velocity jump, no dynamic pressure jump,
    so the Riemann scheme's rates are those of the central terms alone (which the artificial-viscosity
    scheme gives with its viscosity and diffusion inactive here too)."""
    pos, h, kid, support, nbr = _lattice()
    n = len(pos)
    vel = np.tile([0.3, -0.2, 0.1], (n, 1))
    rho = np.full(n, 1000.0)
    p = 1000.0 * 9.81 * (0.05 - pos[:, 2])  # P = rho g.(x - x_s), g = (0, 0, -9.81)
    riemann = _rates(pos, vel, rho, p, h, kid, support, nbr, "riemann", gz=-9.81)
    central = _rates(pos, vel, rho, p, h, kid, support, nbr, "artificial-viscosity", gz=-9.81, delta=0.0)
    assert np.allclose(riemann.acc, central.acc, rtol=1e-12, atol=1e-9)
    assert np.max(np.abs(riemann.drho)) < 1e-9
    assert np.max(np.abs(central.drho)) < 1e-9
    # the plain pressure jump, its hydrostatic part kept, would diffuse the hydrostatic gradient itself
    plain = _rates(pos, vel, rho, p, h, kid, support, nbr, "riemann", gz=0.0)
    assert np.max(np.abs(plain.drho)) > 1.0


def test_riemann_dissipation_resists_compression_and_diffuses_pressure():
    """Two halves approaching each other: the momentum dissipation decelerates both (it acts only on
    approaching pairs); a pressure bump: the continuity dissipation lowers the density where the pressure
    is high. Both are absent from the central terms."""
    pos, h, kid, support, nbr = _lattice()
    n = len(pos)
    rho = np.full(n, 1000.0)
    p = np.zeros(n)
    vel = np.zeros((n, 3))
    vel[:, 0] = -np.sign(pos[:, 0]) * 1.0  # the halves x < 0 and x > 0 approach at 2 m/s
    out = _rates(pos, vel, rho, p, h, kid, support, nbr, "riemann")
    centre = np.abs(pos[:, 0]) < 0.011  # the planes next to x = 0
    moving = centre & (pos[:, 0] != 0.0)
    assert np.all(out.acc[moving, 0] * vel[moving, 0] < 0.0)  # decelerated
    apart = _rates(pos, -vel, rho, p, h, kid, support, nbr, "riemann")  # moving apart: no dissipation
    assert np.allclose(apart.acc, 0.0, atol=1e-9)
    bump = np.exp(-(pos ** 2).sum(axis=1) / 0.02 ** 2) * 1000.0
    out = _rates(pos, np.zeros((n, 3)), rho, bump, h, kid, support, nbr, "riemann")
    middle = int(np.argmin((pos ** 2).sum(axis=1)))
    assert out.drho[middle] < 0.0
    assert math.isfinite(out.drho.sum())
