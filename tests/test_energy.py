"""The energy budget (rbcsph.diagnostics.energy).

Theory checked:

- the Tait internal energy e(rho) = int_rho0^rho P/rho'^2 drho' in closed form against quadrature, with the
  tension floor below rho_min (P = p_min there), and de/drho = P/rho^2;
- a lone particle (no SPH neighbour: only gravity and the collisions act) dropped on the floor with CR = 0.5
  loses 3/4 of its impact kinetic energy in the collision stage, and K + V + removed stays at its start
  to the O(dt) error of the step;
- the SPH identity: with the symmetric pressure term (the paper's walls, no kernel correction) the pressure
  terms' work is taken back by the internal energy of the continuity sum, so their column stays a small
  fraction of the kinetic energy of a collapsing column, while the budget as a whole closes.
"""

import numpy as np
import pytest

from rbcsph.config.models import Case, FluidBlock, Solver, Tank
from rbcsph.diagnostics.energy import EnergyBudget, energy_columns, tait_internal_energy
from rbcsph.solver.simulation import Simulation
from rbcsph.physics.tension import tension_floor

pytestmark = pytest.mark.usefixtures("one_thread")


def test_tait_internal_energy_is_the_integral_of_p_over_rho2():
    rho0, c0, gamma = 1000.0, 20.0, 7.0
    b = rho0 * c0 * c0 / gamma
    p_min, rho_min = tension_floor(1.0, rho0, 2.0, b, gamma)
    for rho in (950.0, 990.0, 1000.0, 1004.0, 1030.0):
        grid = np.linspace(rho0, rho, 20001)
        pressure = np.maximum(b * ((grid / rho0) ** gamma - 1.0), p_min)
        f = pressure / grid ** 2
        quad = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(grid)))
        e = float(tait_internal_energy(rho, rho0, b, gamma, p_min, rho_min))
        assert e == pytest.approx(quad, rel=1e-6, abs=1e-12)
    assert float(tait_internal_energy(rho0, rho0, b, gamma)) == 0.0
    # de/drho = P/rho^2 (the internal energy the continuity equation stores)
    rho, d = 1010.0, 1e-4
    slope = (tait_internal_energy(rho + d, rho0, b, gamma) - tait_internal_energy(rho - d, rho0, b, gamma)) / (2 * d)
    assert slope == pytest.approx(b * ((rho / rho0) ** gamma - 1.0) / rho ** 2, rel=1e-7)


def test_collisions_stage_removes_what_restitution_takes():
    """One particle dropped from 0.2 m on the floor, CR = 0.5: the collisions remove 3/4 of its kinetic
    energy at impact; K + V + removed is constant to 1e-3 of m g h."""
    case = Case(name="drop", tank=Tank(size=(0.1, 0.1, 0.3)),
                fluid=(FluidBlock(lo=(0.045, 0.045, 0.2), hi=(0.055, 0.055, 0.21), spacing=0.01),),
                solver=Solver(recipe="paper", cr=0.5, dt=1e-4, t_end=1.0, free_surface_zero_pressure=False,
                              shepard_every=0))
    sim = Simulation.from_case(case)
    budget = EnergyBudget(sim, every=1).attach(sim)
    m = float(sim.state.mass[0])
    start = budget.total(sim)
    k_before = 0.0
    while sim.state.ncoll[0] == 0:
        k_before = budget.kinetic(sim)
        sim.step()
    lost = budget.removed["collisions"]
    assert lost == pytest.approx(0.75 * k_before, rel=0.01)
    for _ in range(200):
        sim.step()
    end = budget.total(sim) + sum(budget.removed.values())
    assert abs(end - start) < 1e-3 * m * 9.81 * 0.2


def test_budget_closes_on_a_collapsing_column():
    """A 0.1 x 0.1 x 0.2 m column (250 particles, the paper's recipe) for 0.1 s with the powers sampled at
    every step: K + V + U + removed drifts by less than 2 % of the potential energy released, and the
    pressure terms' column stays below 5 % of the kinetic energy (the SPH identity)."""
    case = Case(name="column", kind="dam-break", tank=Tank(size=(0.4, 0.1, 0.3)),
                fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(0.1, 0.1, 0.2), spacing=0.02),),
                solver=Solver(recipe="paper", dt=2e-4, t_end=1.0))
    sim = Simulation.from_case(case)
    budget = EnergyBudget(sim, every=1).attach(sim)
    first = budget.row(sim)
    for _ in range(500):
        sim.step()
    row = budget.row(sim)
    assert set(row) == set(energy_columns())
    released = first["potential_energy"] - row["potential_energy"]
    kinetic = budget.kinetic(sim)
    assert released > 0.5 and kinetic > 0.3 * released
    assert abs(row["energy_total"] - first["energy_total"]) < 0.02 * released
    assert abs(row["removed_pressure_terms"]) < 0.05 * kinetic
    assert row["removed_artificial_viscosity"] > 0.0
