"""Still water in the standard form: the packing of the initial lattice against the wall integrals
(rbcsph.solver.packing) and the Shepard filter of the dynamic density (corrections.shepard_filter_dynamic)."""

import numpy as np
import pytest

from rbcsph.walls import collisions as walls
from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.physics.corrections import shepard_density, shepard_filter_dynamic
from rbcsph.solver.packing import own_pressure_residual
from rbcsph.solver.simulation import Simulation


def still_water(n, *overrides):
    case = with_spacing(load_case("hydrostatic", ["solver.formulation=standard", *overrides]), 1.0 / n)
    return Simulation.from_case(case)


@pytest.fixture(scope="module")
def lattice():
    return still_water(8, "solver.pack_iterations=0")


def hydrostatic_density(sim):
    prm = sim.params
    p_hydro = prm.rho0 * (sim.state.pos @ np.array([prm.hydro_gx, prm.hydro_gy, prm.hydro_gz]) - prm.hydro_ref)
    return prm.rho0 * (1.0 + p_hydro / prm.tait_b) ** (1.0 / prm.gamma)


def test_shepard_of_the_dynamic_density_keeps_a_hydrostatic_lattice(lattice):
    st = lattice.state
    nb = lattice.neighbours
    nb.update(st.pos, reach=0.5 * lattice.const.support * st.h)
    rho_h = hydrostatic_density(lattice)
    free = st.p_fixed == 0
    assert np.allclose(st.rho[free], rho_h[free], rtol=1e-12)  # the lattice starts hydrostatic
    out = np.empty(st.n)
    shepard_filter_dynamic(st.pos, st.rho, rho_h, st.mass, st.h, nb.offsets, nb.indices, lattice.const.kid,
                           lattice.const.support, out)
    assert np.max(np.abs(out[free] - st.rho[free])) < 1e-9 * lattice.params.rho0
    # the plain filter averages the hydrostatic gradient: the floor layer loses density (its pressure drops)
    plain = shepard_density(st.pos, st.rho, st.mass, st.h, nb.offsets, nb.indices, lattice.const.kid,
                            lattice.const.support)
    floor = free & (st.pos[:, 2] < lattice.const.spacing)
    drop = lattice.const.b * lattice.case.solver.gamma / lattice.params.rho0 * (st.rho[floor] - plain[floor])
    assert drop.mean() > 0.1 * lattice.params.rho0 * 9.81 * lattice.const.spacing


def test_shepard_of_the_dynamic_density_is_the_plain_filter_at_rho0(lattice):
    st = lattice.state
    nb = lattice.neighbours
    nb.update(st.pos, reach=0.5 * lattice.const.support * st.h)
    rng = np.random.default_rng(3)
    rho = 1000.0 * (1.0 + 0.01 * rng.random(st.n))
    out = np.empty(st.n)
    shepard_filter_dynamic(st.pos, rho, np.full(st.n, 1000.0), st.mass, st.h, nb.offsets, nb.indices,
                           lattice.const.kid, lattice.const.support, out)
    plain = shepard_density(st.pos, rho, st.mass, st.h, nb.offsets, nb.indices, lattice.const.kid,
                            lattice.const.support)
    assert np.allclose(out, plain, rtol=1e-12)


def test_packing_reduces_the_wall_residual_and_keeps_clearance():
    sim = still_water(6, "solver.pack_iterations=0")
    free = sim.state.p_fixed == 0
    before = np.linalg.norm(own_pressure_residual(sim)[free], axis=1)
    held = sim.state.pos[~free].copy()
    sim.pack(40)
    after = np.linalg.norm(own_pressure_residual(sim)[free], axis=1)
    assert np.sqrt(np.mean(after ** 2)) < 0.5 * np.sqrt(np.mean(before ** 2))
    assert np.array_equal(sim.state.pos[~free], held)  # the particles held at P = 0 stay
    assert len(walls.clearance_violations(sim.state.pos, sim.const.radius * (1 - 1e-9), sim.planes, sim.boxes)) == 0
    # the density follows the pressure carried hydrostatically to the new place
    rho_h = hydrostatic_density(sim)
    assert np.allclose(sim.state.rho[free], rho_h[free], rtol=1e-9)
    assert np.all(sim.state.vel == 0.0)


def test_no_packing_with_the_papers_walls():
    sim = still_water(6, "solver.recipe=paper")
    pos = sim.state.pos.copy()
    assert sim.pack(50) == 0.0
    assert np.array_equal(sim.state.pos, pos)
