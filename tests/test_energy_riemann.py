"""The energy budget books the Riemann solver's dissipation (solver.scheme = "riemann") whatever the
coefficients of the terms whose bits it shares: delta_sph.delta = 0 does not switch its continuity part off."""

import pytest

from rbcsph.config.models import Case, FluidBlock, Solver, Tank
from rbcsph.diagnostics.energy import EnergyBudget
from rbcsph.solver.simulation import Simulation

pytestmark = pytest.mark.usefixtures("one_thread")


def test_riemann_dissipation_is_in_the_budget():
    case = Case(name="column", kind="dam-break", tank=Tank(size=(0.4, 0.1, 0.3)),
                fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(0.1, 0.1, 0.2), spacing=0.02),),
                solver=Solver(dt=2e-4, t_end=1.0))  # the project's recipe: Riemann, delta = 0
    assert case.solver.scheme == "riemann" and case.solver.delta_sph.delta == 0.0
    sim = Simulation.from_case(case)
    budget = EnergyBudget(sim, every=1).attach(sim)
    start = budget.total(sim)
    for _ in range(300):
        sim.step()
    removed = budget.removed
    assert removed["density_diffusion"] > 0.0      # the continuity dissipation takes energy out
    assert removed["artificial_viscosity"] > 0.0   # and so does the momentum dissipation
    closed = budget.total(sim) + sum(removed.values()) - start
    open_ = closed - removed["density_diffusion"]
    assert abs(closed) < abs(open_)  # the books close better with the continuity dissipation in them
