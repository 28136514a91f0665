"""The stability of the initial cubic lattice under pressure (rbcsph.physics.lattice_stability; docs/formulation.md,
"Which kernel keeps the initial lattice still"; docs/history.md section 23): the dynamical matrix
against the kernel's own pair forces, the recipes' kernels, and the solver's response to a shifted column."""

from __future__ import annotations

import numpy as np
import pytest

from rbcsph.config.case_files import load_case
from rbcsph.config.models import RECIPES, with_spacing
from rbcsph.physics.kernels import kernel_dw, kernel_info
from rbcsph.physics.lattice_stability import dynamical_matrix, kernel_hessians, lattice_sites, least_stable_mode
from rbcsph.solver.simulation import Simulation


def _pair_force_sum(kid, sites, h, u, k):
    """sum_b grad W(x_0 - x_b) with every site displaced by u cos(k.x_b): the pair forces themselves."""
    disp = u[None, :] * np.cos(sites @ k)[:, None]
    sep = (u - disp) - sites  # x_0 + u_0 - (x_b + u_b), x_0 = 0, u_0 = u
    r = np.linalg.norm(sep, axis=1)
    return np.sum(np.array([kernel_dw(kid, x, h) for x in r])[:, None] * sep / r[:, None], axis=0)


@pytest.mark.parametrize("kernel,h", [("cubic", 1.2), ("wendland-c2", 1.4), ("quintic", 1.0)])
def test_dynamical_matrix_is_the_linearised_pair_force(kernel, h):
    """D(k) u equals the sum of the kernel gradients of a lattice displaced by a small wave u cos(k.x), to
    second order in the amplitude, for several k and polarisations: the Hessians and the lattice sum are
    the pair forces'."""
    info = kernel_info(kernel)
    sites = lattice_sites(info.support * h + 0.1)  # a little beyond the support: the displaced pairs
    hessians = kernel_hessians(info.kid, sites, h)
    rng = np.random.default_rng(3)
    for _ in range(4):
        k = rng.uniform(0, np.pi, 3)
        u = rng.normal(size=3)
        u *= 1e-5 / np.linalg.norm(u)
        direct = _pair_force_sum(info.kid, sites, h, u, k)
        predicted = dynamical_matrix(k, sites, hessians) @ u
        assert np.allclose(direct, predicted, rtol=1e-3, atol=1e-3 * np.abs(predicted).max()), (k, u)


def test_recipes_kernels_on_the_lattice():
    """This project's recipe's kernel and h keep the lattice stable; the paper's (cubic spline, 1.2 dx) do
    not, with a growth rate above 10 /s at the bottom of 1 m of water at 25 particles per metre. The
    stable window of the Wendland C2 is narrow: 1.3 dx and 1.5 dx are unstable."""
    ours = RECIPES["rbcsph"]
    assert least_stable_mode(ours["kernel"], ours["h_factor"]).stable
    paper = least_stable_mode(RECIPES["paper"]["kernel"], RECIPES["paper"]["h_factor"])
    assert not paper.stable and paper.growth_rate(9.81, 0.04) > 10.0
    assert not least_stable_mode("wendland-c2", 1.3).stable
    assert not least_stable_mode("wendland-c2", 1.5).stable


def _column_response(overrides):
    """Change of the vertical acceleration of an interior column of 10^3 still water (standard form) shifted
    down by 1e-3 dx, layer by layer from the floor."""
    dx = 0.1
    case = with_spacing(load_case("hydrostatic", ["solver.formulation=standard", *overrides]), dx)
    sim = Simulation.from_case(case)
    base = sim.rates().acceleration[:, 2].copy()
    site = np.round(sim.state.pos / dx - 0.5).astype(int)
    column = (site[:, 0] == 4) & (site[:, 1] == 5)
    sim.state.pos[column, 2] -= 1e-3 * dx
    change = sim.rates().acceleration[column, 2] - base[column]
    return change[np.argsort(site[column, 2])]


def test_solver_pushes_a_shifted_column_back_with_the_recipe():
    """The solver agrees with the analysis: with this project's recipe a column shifted down is pushed back
    up in every layer under pressure (the analysis is of the lattice under pressure: the layers 0-7, below
    the two the live free surface reaches, of which the second from the top measured -1.4e-3 m/s^2, the
    layers below +8e-5 to +2.9e-2); with the paper's kernel and h it is pushed further down in the layers under
    pressure (above the floor layers, which the walls hold)."""
    assert np.all(_column_response([])[:8] > 0.0)
    paper = _column_response(["solver.kernel=cubic", "solver.h_factor=1.2"])
    assert np.all(paper[2:8] < 0.0)
