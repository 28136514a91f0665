"""Still water in the standard form: the Shepard filter of the dynamic density
(corrections.shepard_filter_dynamic) keeps the hydrostatic lattice, where the plain filter does not."""

import numpy as np
import pytest

from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.physics.corrections import shepard_density, shepard_filter_dynamic
from rbcsph.solver.simulation import Simulation


def still_water(n, *overrides):
    case = with_spacing(load_case("hydrostatic", ["solver.formulation=standard", *overrides]), 1.0 / n)
    return Simulation.from_case(case)


@pytest.fixture(scope="module")
def lattice():
    return still_water(8)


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
