"""The tension limit (``solver.tension_limit``): droplets torn off the fluid must not run away.

Theory checked:

- the pressure floor: P = max(Tait(rho), -P_t), P_t = tension_limit rho0 U^2 with U = sqrt(2 g H); a NaN
  stays NaN (so that a broken state is still caught); unset, no floor at all;
- past the limit the fluid separates instead of stretching: a particle at or below rho_t = Tait^-1(-P_t)
  gets no further density decrease (nor h increase) from the continuity equation;
- a small droplet torn apart (27 or 8 particles, uniform expansion at 100 or 300 1/s, the modern
  dam-break numerics: Wendland C2, symplectic, delta-SPH, no artificial pressure) can then gain at most
  the speed that a pressure difference P_t gives, sqrt(2 P_t / rho_t) (Bernoulli), over the speed it
  started with. Without the limit the same droplets keep the density of their lost neighbours (down to
  0.3 rho0), pull themselves together at up to -B and reach 8-25 m/s or blow up (measured, asserted
  below as the failure this key removes; the dam break at 5.7 mm stopped that way at t = 0.453 s).
"""

import math

import numpy as np
import pytest

from rbcsph.config.models import (ArtificialPressure, ArtificialViscosity, Case, DeltaSPH, FluidBlock, Solver,
                           Tank)
from rbcsph.physics.eos import tait_density, tait_pressure
from rbcsph.errors import SimulationError
from rbcsph.solver.setup import derived_constants
from rbcsph.solver.simulation import Simulation
from rbcsph.physics.tension import hold_at_tension_limit, limit_tension

pytestmark = pytest.mark.usefixtures("one_thread")

DX = 0.0057
STEPS = 600


def droplet_case(n: int, tension_limit: float | None) -> Case:
    """An n^3 droplet (spacing 5.7 mm) high in a closed tank, with the modern dam-break numerics (the
    paper's walls)."""
    lo = (0.1, 0.1, 0.3)
    solver = Solver(recipe="paper", kernel="wendland-c2", h_factor=1.3, integrator="symplectic",
                    free_surface_zero_pressure=False, shepard_every=0,
                    artificial_viscosity=ArtificialViscosity(alpha=0.02),
                    artificial_pressure=ArtificialPressure(enabled=False), delta_sph=DeltaSPH(delta=0.1),
                    tension_limit=tension_limit)
    return Case(name="droplet", tank=Tank(size=(0.2, 0.2, 0.44)),
                fluid=(FluidBlock(lo=lo, hi=tuple(c + n * DX for c in lo), spacing=DX),), solver=solver)


def tear(n: int, rate: float, tension_limit: float | None) -> tuple[float, float, Simulation]:
    """Tear an n^3 droplet apart (v = rate (x - x_centre), density rho0) and run STEPS steps; return the
    initial and the largest speed relative to the droplet's mean velocity, and the simulation."""
    sim = Simulation.from_case(droplet_case(n, tension_limit))
    st = sim.state
    st.rho[:] = sim.case.physics.rho0
    st.vel[:] = rate * (st.pos - st.pos.mean(axis=0))
    v0 = float(np.sqrt((st.vel ** 2).sum(axis=1)).max())
    vmax = v0
    for _ in range(STEPS):
        sim.step()
        vmax = max(vmax, float(np.sqrt(((st.vel - st.vel.mean(axis=0)) ** 2).sum(axis=1)).max()))
    return v0, vmax, sim


def test_floor_and_nan():
    assert limit_tension(-5000.0, -4000.0) == -4000.0
    assert limit_tension(-3000.0, -4000.0) == -3000.0
    assert limit_tension(2.0e5, -4000.0) == 2.0e5
    assert limit_tension(-6.0e4, -math.inf) == -6.0e4
    assert math.isnan(limit_tension(math.nan, -4000.0))


def test_derived_floor():
    """P_t = tension_limit rho0 U^2, U = sqrt(2 g H); rho_t its Tait density; unset: no floor."""
    const = derived_constants(droplet_case(3, 1.0))
    height = 0.3 + 3 * DX
    assert const.p_min == pytest.approx(-1000.0 * 2 * 9.81 * height, rel=1e-12)
    assert tait_pressure(const.rho_min, 1000.0, const.b, 7.0) == pytest.approx(const.p_min, rel=1e-9)
    off = derived_constants(droplet_case(3, None))
    assert off.p_min == -math.inf and off.rho_min == 0.0
    # a limit beyond B (the Tait pressure at rho = 0) never binds
    assert derived_constants(droplet_case(3, 100.0)).rho_min == 0.0


def test_off_unsets_the_limit_from_a_case_that_sets_it():
    """``--set solver.tension_limit=off`` gives a case without a limit (TOML has no null); any other string is
    refused with a message that names the key and the choice."""
    from rbcsph.config.case_files import load_case
    from rbcsph.errors import InputError

    assert load_case("dam-break-modern").solver.tension_limit == 1.0
    assert load_case("dam-break-modern", ["solver.tension_limit=off"]).solver.tension_limit is None
    assert Solver(recipe="paper", tension_limit="off") == Solver(recipe="paper")
    assert Solver(tension_limit="off").tension_limit is None and Solver().tension_limit == 1.0
    with pytest.raises(InputError, match=r'solver.tension_limit = "none": must be a number or "off"'):
        load_case("dam-break-modern", ["solver.tension_limit=none"])


def test_hold_at_tension_limit():
    rho = np.array([980.0, 980.0, 995.0, 995.0])
    drho = np.array([-5.0, 5.0, -5.0, 5.0])
    dh = np.array([1e-3, -1e-3, 1e-3, -1e-3])
    hold_at_tension_limit(drho, dh, rho, tait_density(-4000.0, 1000.0, 6.4e4, 7.0))  # rho_t = 990.9
    np.testing.assert_array_equal(drho, [0.0, 5.0, -5.0, 5.0])
    np.testing.assert_array_equal(dh, [0.0, -1e-3, 1e-3, -1e-3])


@pytest.mark.parametrize("n, rate", [(2, 100.0), (2, 300.0), (3, 100.0), (3, 300.0)])
def test_torn_droplet_stays_bounded(n, rate):
    v0, vmax, sim = tear(n, rate, 1.0)
    p_t = -sim.const.p_min
    bound = v0 + math.sqrt(2.0 * p_t / sim.const.rho_min)
    print(f"{n}^3 droplet torn at {rate} 1/s: speed {v0:.3f} -> largest {vmax:.3f} m/s (bound {bound:.3f}); "
          f"density {sim.state.rho.min():.1f}..{sim.state.rho.max():.1f}")
    assert vmax <= bound
    assert sim.state.rho.min() > 0.9 * sim.case.physics.rho0


@pytest.mark.parametrize("n, rate", [(2, 100.0), (3, 100.0), (3, 300.0)])
def test_torn_droplet_runs_away_without_the_limit(n, rate):
    """The failure the limit removes (measured: 8.4 m/s, a blow-up at step 494, 25 m/s)."""
    with_limit = derived_constants(droplet_case(n, 1.0))
    try:
        v0, vmax, _ = tear(n, rate, None)
    except SimulationError:
        return  # blew up
    assert vmax > v0 + math.sqrt(2.0 * -with_limit.p_min / with_limit.rho_min)
