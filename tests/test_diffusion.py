"""Density diffusion (rbcsph.physics.terms.fourtakas_diffusion, molteni_diffusion) in the rate loop.

Theory checked:

- a fluid at rest whose density is the Tait density of the hydrostatic pressure (the initial state of the
  standard form) gets no density rate from the Fourtakas form, with the wall integrals cutting the
  supports at the floor and the walls and the free surface cutting them at the top: its pair flux is
  (rho_b - rho^H_b) - (rho_a - rho^H_a) = 0 for every pair. The Molteni form diffuses the hydrostatic
  gradient itself and, where the support is cut, does not vanish: of order delta h c0 rho0 g / (B h)
  (the layer at the floor loses density, the surface layer gains);
- the pair flux is antisymmetric: sum_a V_a gamma_a drho_a = 0 (without walls sum_a V_a drho_a = 0) for any
  density field, so the diffusion moves density between particles and creates none;
- a uniform density excess on top of the hydrostatic state diffuses like the Molteni form does (the two
  differ only by the hydrostatic part).
"""

import numpy as np
import pytest

from rbcsph.config.models import Case, DeltaSPH, FluidBlock, Solver, Tank
from rbcsph.physics.rates import CONTINUITY, DIFFUSION_BIT, RateArrays, compute_rates
from rbcsph.solver.simulation import Simulation

pytestmark = pytest.mark.usefixtures("one_thread")


def tank(form: str, delta: float = 0.1, **solver) -> Case:
    """Still water, 0.3 x 0.2 x 0.3 m, full, spacing 0.025 (1,152 particles), this project's recipe with the
    artificial-viscosity scheme, whose density diffusion this is (the Riemann scheme reads none), and the
    given diffusion."""
    opts = dict(dt=1e-4, t_end=1.0, scheme="artificial-viscosity", delta_sph=DeltaSPH(form=form, delta=delta))
    opts.update(solver)
    return Case(name="still", kind="hydrostatic", tank=Tank(size=(0.3, 0.2, 0.3), open_top=True),
                fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(0.3, 0.2, 0.3), spacing=0.025),),
                solver=Solver(**opts))


def diffusion_rate(sim, rho=None):
    """drho/dt of the diffusion alone (the density sweep with only its bit), walls included, internal order;
    no kernel-gradient correction, as in the step's density sweep with kernel_correction = "free-surface"
    (the corrected particles are held at P = 0 and get no density rate)."""
    part, nbr, walls_now = sim.rate_inputs(rho=rho)
    part = part._replace(correct=np.zeros_like(part.correct))
    n = sim.state.n
    out = RateArrays(np.zeros(n), np.zeros((n, 3)), np.zeros(n), np.zeros(n, dtype=np.uint8))
    compute_rates(part, nbr, sim.params._replace(enabled=DIFFUSION_BIT), out, CONTINUITY, walls=walls_now)
    return out.drho, walls_now, part


@pytest.mark.parametrize("wall_model", ["boundary-integral", "collisions"])
def test_fourtakas_keeps_a_hydrostatic_lattice_at_rest(wall_model):
    """Hydrostatic lattice: |drho| of the Fourtakas form below 1e-9 of the Molteni form's largest, which is
    itself of order delta c0 rho0 g/B (here > 0.1 kg/m^3/s)."""
    extra = {} if wall_model == "boundary-integral" else dict(recipe="paper")
    fourtakas, _, _ = diffusion_rate(Simulation.from_case(tank("fourtakas", **extra)))
    molteni, _, _ = diffusion_rate(Simulation.from_case(tank("molteni", **extra)))
    big = np.abs(molteni).max()
    assert big > 0.1
    assert np.abs(fourtakas).max() < 1e-9 * big


def test_diffusion_conserves_mass():
    """A random density field: sum_a (m_a/rho_a) gamma_a D_a = 0 to round-off (antisymmetric pair flux;
    D_a is divided by gamma_a in the loop), both forms, with the wall integrals and without."""
    for extra in ({}, dict(recipe="paper")):
        for form in ("fourtakas", "molteni"):
            sim = Simulation.from_case(tank(form, **extra))
            rng = np.random.default_rng(3)
            rho = sim.state.rho * (1.0 + 0.01 * rng.standard_normal(sim.state.n))
            rate, walls_now, part = diffusion_rate(sim, rho)
            gamma = np.ones(sim.state.n) if walls_now is None else walls_now.gamma
            weighted = part.mass / part.rho * gamma * rate
            assert abs(weighted.sum()) < 1e-12 * np.abs(weighted).sum()
            assert np.abs(rate).max() > 1.0  # the field does diffuse


def test_a_perturbation_diffuses_as_molteni():
    """On top of the hydrostatic state, a density bump at one particle decays: its D_a < 0, its neighbours'
    > 0; with no gravity the two forms are the same numbers."""
    sim = Simulation.from_case(tank("fourtakas"))
    rho = sim.state.rho.copy()
    centre = np.array([0.15, 0.1, 0.15])
    a = int(np.argmin(np.sum((sim.state.pos - centre) ** 2, axis=1)))
    rho[a] += 1.0
    rate, _, _ = diffusion_rate(sim, rho)
    assert rate[a] < -1.0 and np.sum(rate > 0.1) >= 6
    flat = dict(gravity=(0.0, 0.0, 0.0))
    a_case = tank("fourtakas").model_copy(update={"physics": tank("fourtakas").physics.model_copy(update=flat)})
    b_case = a_case.model_copy(update={"solver": tank("molteni").solver})
    ra, _, _ = diffusion_rate(Simulation.from_case(a_case), rho)
    rb, _, _ = diffusion_rate(Simulation.from_case(b_case), rho)
    assert np.allclose(ra, rb, rtol=0, atol=1e-12 * np.abs(rb).max())
