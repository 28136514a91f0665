"""The public rates of a state, Simulation.rates(), against the step and the force budget.

Theory checked:

- asking for the rates changes nothing of the run: a run that calls rates() every few steps (Euler with
  the pair cache, symplectic, and this project's recipe with its adaptive step) ends bit for bit where the
  same run without the calls ends;
- the rate modifiers are applied: the free-surface particles held at P = 0 have no density rate, and
  their pressure is 0;
- still water in the modified-pressure form (paper 3.1) has P_mod = 0 and so no acceleration at all;
- the rates are in the particle order of t = 0 (as Simulation.fields), whatever the solver's order.
"""

import numpy as np
import pytest

from rbcsph.config.models import Case, FluidBlock, Solver, Tank
from rbcsph.solver.simulation import Simulation

pytestmark = pytest.mark.usefixtures("one_thread")


def column(**solver) -> Case:
    """A 0.1 x 0.1 x 0.2 m column (spacing 0.02, 250 particles) in a 0.4 x 0.1 x 0.3 tank."""
    opts = dict(dt=2e-4, t_end=1.0)
    opts.update(solver)
    return Case(name="column", kind="dam-break", tank=Tank(size=(0.4, 0.1, 0.3)),
                fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(0.1, 0.1, 0.2), spacing=0.02),),
                solver=Solver(**opts))


@pytest.mark.parametrize("options", [
    dict(wall_model="boundary-integral", kernel_correction="free-surface", tension_limit=1.0,
         free_surface_zero_pressure=True, scheme="artificial-viscosity", integrator="euler", time_step="fixed"),
    dict(wall_model="collisions", kernel_correction="off", integrator="symplectic", time_step="fixed"),
    dict(),  # the recipe: the Riemann scheme, the adaptive step
])
def test_asking_for_the_rates_leaves_the_run_unchanged(options):
    plain = Simulation.from_case(column(**options))
    asked = Simulation.from_case(column(**options))
    for step in range(120):  # across the re-sort at step 100
        plain.step()
        asked.step()
        if step % 7 == 0:
            asked.rates()
    a, b = plain.snapshot_arrays(), asked.snapshot_arrays()
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_held_surface_has_no_density_rate_and_zero_pressure():
    sim = Simulation.from_case(column(wall_model="boundary-integral", kernel_correction="free-surface",
                                      free_surface_zero_pressure=True))
    for _ in range(30):
        sim.step()
    rates = sim.rates()
    held = sim.fields()["free_surface"] == 1
    assert held.sum() > 0 and (~held).sum() > 0
    assert np.all(rates.density_rate[held] == 0.0) and np.all(rates.smoothing_length_rate[held] == 0.0)
    assert np.all(rates.pressure[held] == 0.0)
    assert np.any(rates.density_rate[~held] != 0.0)
    # the held particles get the corrected kernel gradient (the free-surface correction)
    assert np.array_equal(rates.kernel_corrected, held)


def test_still_water_in_the_modified_form_has_no_acceleration():
    case = Case(name="reservoir", kind="hydrostatic", tank=Tank(size=(1.0, 1.0, 1.0), open_top=True),
                fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(1.0, 1.0, 1.0), spacing=0.1),),
                solver=Solver(formulation="modified", dt=1e-4, t_end=1.0))
    rates = Simulation.from_case(case).rates()
    assert np.abs(rates.acceleration).max() < 1e-9
    assert np.abs(rates.pressure).max() < 1e-6


def test_rates_come_in_the_order_of_t0():
    sim = Simulation.from_case(column(wall_model="collisions", kernel_correction="off"))
    for _ in range(101):  # the re-sort by cells at step 100 permutes the internal order
        sim.step()
    assert not np.array_equal(sim.state.ids, np.arange(sim.state.n))
    rates = sim.rates()
    np.testing.assert_array_equal(rates.position, sim.fields()["position"])
