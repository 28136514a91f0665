"""The boundary-integral wall model (solver.wall_model = "boundary-integral") in the SPH sums.

- Pressure near a plane, an edge and a corner, on a lattice filling the corner of a large tank: the sums
  over the cut support miss the wall's share; gamma and grad gamma of rbcsph.walls.integrals complete them.
  For a constant and for a hydrostatic pressure the wall-completed acceleration is compared with the exact
  one (0), and its error with that of the truncated sums alone (collisions only). The residual is the
  lattice quadrature error of the sums near the wall (first layer at dx/2 from it; the integrals themselves
  are exact to 1.5e-5, tests/test_wall_integrals.py); it falls as h/dx grows. Measured, constant pressure,
  cubic, largest |a| relative to the truncated sums' (`python tools/wall_lattice_residual.py`, 2026-12-17):
  h = 2 dx: plane 3.6 %, edge 8.5 %, corner 12.2 %; 3 dx: 2.0 %, 4.8 %, 7.0 %; 4 dx: 1.2 %, 3.0 %, 4.5 %.
  Tested at 3 dx (TOLERANCE; the plane's 2.0 % for the cubic, 2.3 % for Wendland C2).
  A relative bound alone cannot see an error of the order of g (the truncated sums give 90-240 m/s^2), so
  each set also has an absolute bound in m/s^2, about 1.15 times the largest |a| measured at 3 dx
  (P = 5000 Pa without gravity; hydrostatic: 0.3 m of water; 2026-12-17, after the wall moment was
  integrated over each face, tests/test_wall_edges.py):
      largest |a|, m/s^2     constant: plane  edge  corner   hydrostatic: plane  edge  corner
      cubic                            4.44   9.37 10.39                  2.62   5.34  5.90
      Wendland C2                      5.57  12.15 13.93                  3.28   6.94  7.93
  (Before, the constant-pressure set was measured with the walls' moment of gravity in it, which the rates
  without gravity should not see: 2.66 / 8.25 / 9.48 and 3.69 / 10.92 / 12.94; and the hydrostatic edges
  and corners, 3.94 / 3.54 and 5.16 / 4.83, had the vertical walls' missing moment, about 2 m/s^2 off the
  walls at 3 dx, partly cancelling the lattice residual, which points into them.)
  A systematic error e added to these is caught whenever |e| > bound + largest |a|: an error of g in any
  direction at the plane sets of the cubic and at the planes of the hydrostatic test; along the residual,
  one of 15 % of it.
- The continuity wall term: fluid translating rigidly towards a wall is compressed at the energy-consistent
  rate -2 rho (d gamma/dt)/gamma, d gamma/dt from a finite difference of gamma itself.
- The paper's recipe (wall_model = "collisions") resumed from a snapshot is the same run, bit for bit.
- Still water in the standard form (gravity, Tait): the coarse reservoir stays closer to hydrostatic
  (RMS error 0.17 % of rho0 g H at 10^3 after 0.15 s, against 23 % with the paper's walls).
- Settling: the clock and velocities start at 0, the temporary walls are gone afterwards.
- The free surface (solver.kernel_correction = "free-surface"): on the still-water lattice at t = 0 the
  layer held at P = 0 feels only half its neighbours' pressure gradient in the symmetric form (it falls at
  about g/2: measured a_z -4.94 m/s^2 on average at 20^3, -4.98 to -4.64); with its kernel gradient corrected
  it is in equilibrium (+0.029 m/s^2 on average, at most 0.049), the bulk is untouched, and the wall terms
  are not applied to it.
"""


import numpy as np
import pytest

from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.physics.rates import STANDARD_SYMMETRIC, Particles, RateArrays, RateParams, WallFields, compute_rates
from rbcsph.physics.kernels import KERNELS
from rbcsph.solver.neighbours import VerletList
from rbcsph.solver.simulation import Simulation
from rbcsph.walls.integral_walls import WallGeometry
from rbcsph.walls.integrals import wall_tables

RHO0 = 1000.0
DX = 0.01
HF = 3.0          # h / dx for the operator tests
SIDE = 16         # lattice of SIDE^3 particles in the corner x, y, z > 0 of a large tank
G = 9.81
# error of the wall-completed sums / error of the truncated sums (measured at 3 dx: see the docstring)
TOLERANCE = {"plane": 0.025, "edge": 0.06, "corner": 0.09}
# largest |a| of the wall-completed sums, m/s^2: about 1.15 times the measured (see the docstring)
ABS_BOUND = {
    ("cubic", "constant"): {"plane": 5.1, "edge": 10.8, "corner": 11.9},
    ("cubic", "hydrostatic"): {"plane": 3.0, "edge": 6.1, "corner": 6.8},
    ("wendland-c2", "constant"): {"plane": 6.4, "edge": 14.0, "corner": 16.0},
    ("wendland-c2", "hydrostatic"): {"plane": 3.8, "edge": 8.0, "corner": 9.1},
}


def params(name, wall_bi, gz=0.0):
    info = KERNELS[name]
    return RateParams(kid=info.kid, support=float(info.support), form=STANDARD_SYMMETRIC, rho0=RHO0, c0=20.0,
                      gamma=7.0, nu=0.0, gx=0.0, gy=0.0, gz=float(gz), alpha=0.0, beta=0.0, ap_epsilon=0.0,
                      ap_n=4.0, ap_dp=DX, delta=0.0, variable_h=0, wall_bi=int(wall_bi))


def corner_lattice(name, gz=-G):
    """The lattice in the corner and its wall fields, for gravity (0, 0, gz) (the wall moment H is g times
    an integral: 0 without gravity)."""
    info = KERNELS[name]
    ax = DX * (0.5 + np.arange(SIDE))
    pos = np.ascontiguousarray(np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), axis=-1).reshape(-1, 3))
    n = len(pos)
    h = np.full(n, HF * DX)
    vl = VerletList(skin=0.0)
    vl.update(pos, info.support * HF * DX)
    geo = WallGeometry((0, 0, 0), (1.0, 1.0, 1.0), True, np.zeros((0, 6)), np.zeros((0, 6)))
    gamma, grad, hydro = np.empty(n), np.empty((n, 3)), np.empty((n, 3))
    geo.fields(pos, h, wall_tables(info.kid, info.support), (0.0, 0.0, gz), gamma, grad, hydro)
    return pos, h, vl, (gamma, grad, hydro)


def accelerations(name, p, rho, wall_bi, vel=None, gz=0.0):
    pos, h, vl, walls = corner_lattice(name, gz)
    n = len(pos)
    drho, acc, dh = np.empty(n), np.empty((n, 3)), np.empty(n)
    vel = np.zeros((n, 3)) if vel is None else vel
    compute_rates(Particles(pos, vel, rho, np.full(n, RHO0 * DX ** 3), h, p, np.zeros(n, np.uint8)), vl,
                  params(name, wall_bi, gz), RateArrays(drho, acc, dh, np.zeros(n, np.uint8)),
                  walls=WallFields(*walls) if wall_bi else None)
    return pos, drho, acc


def probe_sets(pos, name):
    """Particles of the first layer on a face (plane), along an edge and at the corner, whose supports
    stay clear of the lattice's far sides (which are not walls)."""
    reach = KERNELS[name].support * HF * DX
    first = pos < DX
    far_ok = np.all(pos < SIDE * DX - reach, axis=1)
    n_walls = first.sum(axis=1)
    clear = np.all(pos[:, :2] > reach, axis=1) & first[:, 2]
    return {"plane": clear & far_ok, "edge": (n_walls == 2) & first[:, 2] & far_ok,
            "corner": (n_walls == 3) & far_ok}


@pytest.mark.parametrize("name", ["cubic", "wendland-c2"])
def test_constant_pressure_is_in_equilibrium_near_walls(name):
    pos, *_ = corner_lattice(name)
    n = len(pos)
    p = np.full(n, 5000.0)
    rho = np.full(n, RHO0)
    _, _, acc_cut = accelerations(name, p, rho, wall_bi=False)
    _, _, acc_bi = accelerations(name, p, rho, wall_bi=True)
    for where, sel in probe_sets(pos, name).items():
        assert sel.sum() > 0, where
        cut = np.linalg.norm(acc_cut[sel], axis=1).max()
        err = np.linalg.norm(acc_bi[sel], axis=1).max()
        assert cut > 1.0, where             # the truncated sums push the layer into the walls
        assert err <= TOLERANCE[where] * cut, (where, err, cut)
        assert err <= ABS_BOUND[name, "constant"][where], (where, err)


@pytest.mark.parametrize("name", ["cubic", "wendland-c2"])
def test_hydrostatic_pressure_balances_gravity_near_walls(name):
    """P = rho0 g (H - z) with gravity: the exact acceleration is 0."""
    pos, *_ = corner_lattice(name)
    n = len(pos)
    depth = 0.3
    p = RHO0 * G * (depth - pos[:, 2])
    rho = np.full(n, RHO0)
    _, _, acc_cut = accelerations(name, p, rho, wall_bi=False, gz=-G)
    _, _, acc_bi = accelerations(name, p, rho, wall_bi=True, gz=-G)
    for where, sel in probe_sets(pos, name).items():
        cut = np.linalg.norm(acc_cut[sel], axis=1).max()
        err = np.linalg.norm(acc_bi[sel], axis=1).max()
        # plus the lattice error of the linear part, as in the bulk (1.5-1.8 %, tests/test_sph_operators.py)
        assert err <= (TOLERANCE[where] + 0.02) * cut, (where, err, cut)
        assert err <= ABS_BOUND[name, "hydrostatic"][where], (where, err)


# The wall term of the continuity equation is -ENERGY_FACTOR rho_a (d gamma_a/dt) / gamma_a. The kinematics
# of a cut support alone, d(gamma rho)/dt = sum_b m_b v_ab . grad W_ab, would give 1; the wall pressure force
# 2 P_a/rho_a grad gamma_a/gamma_a does the work 2 (P_a/rho_a) v_a . grad gamma_a/gamma_a, which the internal
# energy (du/dt = P/rho^2 drho/dt) takes back only with 2 (docs/formulation.md, "Continuity").
ENERGY_FACTOR = 2.0


def test_rigid_motion_into_a_wall_compresses():
    """v uniform (0.1 m/s) towards the floor: no relative motion, so only the wall term changes the density,
    drho_a/dt = -2 rho_a (d gamma_a/dt) / gamma_a with the energy-consistent factor 2, where d gamma_a/dt is
    taken here independently of the solver's grad gamma: a central difference of gamma itself
    (rbcsph.walls.integrals) at x_a -+ v_a s, s = 1 ms (0.1 mm = h/300, 7 cells of the 1-D table). Measured
    agreement: 3.9e-6 relative at the plane, 2.6e-4 at the edges, 3.1e-4 at the corner (the bilinear 2-D
    tables); bound 1e-3, so the kinematic factor 1 (50 % off) fails. Far from the walls (gamma = 1) it is
    0 exactly, and without the wall model it is 0 everywhere (round-off)."""
    name = "cubic"
    pos, h, _, (gamma, _, _) = corner_lattice(name)
    n = len(pos)
    vel = np.zeros((n, 3))
    vel[:, 2] = -0.1
    rho = np.full(n, RHO0)
    _, drho_bi, _ = accelerations(name, np.zeros(n), rho, wall_bi=True, vel=vel)
    _, drho_cut, _ = accelerations(name, np.zeros(n), rho, wall_bi=False, vel=vel)
    info = KERNELS[name]
    geo = WallGeometry((0, 0, 0), (1.0, 1.0, 1.0), True, np.zeros((0, 6)), np.zeros((0, 6)))

    def gamma_at(x):
        g, grad, hydro = np.empty(n), np.empty((n, 3)), np.empty((n, 3))
        geo.fields(np.ascontiguousarray(x), h, wall_tables(info.kid, info.support), (0.0, 0.0, -G), g, grad, hydro)
        return g

    s = 1e-3
    dgamma_dt = (gamma_at(pos + vel * s) - gamma_at(pos - vel * s)) / (2.0 * s)
    expected = -ENERGY_FACTOR * rho * dgamma_dt / gamma
    np.testing.assert_allclose(drho_cut, 0.0, atol=1e-9)
    for where, sel in probe_sets(pos, name).items():
        assert np.all(drho_bi[sel] > 1000.0), where          # compressed: about 7,300 kg/m^3/s
        np.testing.assert_allclose(drho_bi[sel], expected[sel], rtol=1e-3, err_msg=where)
    bulk = gamma == 1.0
    assert bulk.sum() > 0
    np.testing.assert_array_equal(drho_bi[bulk], 0.0)


def test_paper_recipe_resumed_from_a_snapshot_is_the_same_run():
    """The paper's recipe (dam-break-paper: the walls act through the collisions only; 22.8 mm, 500
    particles): 300 Euler steps in one go, and 150 steps, a new Simulation from their snapshot arrays and
    150 more, end in the same state bit for bit. Two code paths on one machine, so it holds on any machine;
    a change of the results themselves is found by comparing two builds on one machine
    (``python tools/compare_builds.py --ref CHECKOUT``), not by floats stored on another one."""
    case = with_spacing(load_case("dam-break-paper"), 0.0228)
    whole = Simulation.from_case(case)
    for _ in range(300):
        whole.step()
    first = Simulation.from_case(case)
    for _ in range(150):
        first.step()
    arrays = {k: v.copy() for k, v in first.snapshot_arrays().items()}
    resumed = Simulation.from_snapshot(case, first.step_count, arrays)
    for _ in range(150):
        resumed.step()
    a, b = whole.snapshot_arrays(), resumed.snapshot_arrays()
    assert sorted(a) == sorted(b) and resumed.step_count == whole.step_count == 300
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert np.abs(whole.state.vel).max() > 0.1  # it did flow


def _hydro_rms(overrides, t_end, n=10):
    case = with_spacing(load_case("hydrostatic", ["solver.formulation=standard", *overrides]), 1.0 / n)
    sim = Simulation.from_case(case)
    sim.run(t_end=t_end)  # the fixed step: round(t_end / dt) steps; the adaptive one: to t_end
    f = sim.fields()
    from rbcsph.solver.setup import free_surface_height

    err = f["pressure"] - RHO0 * G * (free_surface_height(case) - f["position"][:, 2])
    return float(np.sqrt(np.mean(err ** 2))) / (RHO0 * G * 1.0)


#: the paper's walls (collisions only) with the rest of the recipe measured with them (the surface held, the
#: artificial viscosity and the Fourtakas diffusion, Euler steps; with the live surface, the Riemann scheme
#: and the adaptive step they give 0.102 at 0.15 s)
PAPER_WALLS = ["solver.wall_model=collisions", "solver.kernel_correction=off", "solver.free_surface_zero_pressure=true",
               "solver.scheme=artificial-viscosity", "solver.delta_sph.delta=0.1", "solver.integrator=euler",
               "solver.time_step=fixed"]


@pytest.mark.slow
def test_standard_form_still_water_is_closer_to_hydrostatic():
    """10^3 particles, 0.15 s, RMS pressure error / (rho0 g H), measured 2026-12-25 (the recipe of then, 1
    thread): the built-in case (the wall integrals, the surface held and its free-surface correction)
    0.00168; the held surface without the free-surface correction 0.0666; the paper's walls (collisions
    only) 0.228. The bound on the built-in case, 0.0035, is 2.1 times its measured error then: an error
    grown past that fails (round-off between machines moves it by far less)."""
    ours = _hydro_rms([], 0.15)
    assert ours <= 0.0035, ours
    assert _hydro_rms(["solver.free_surface_zero_pressure=true", "solver.kernel_correction=off"], 0.15) > ours
    assert _hydro_rms(PAPER_WALLS, 0.15) > 0.15


def _surface_start(correction, n=20):
    """Still water, standard form, boundary-integral model, n^3 particles, t = 0 (Simulation.rates, id
    order): (layer index, a_z, kernel-corrected flags, held free-surface flags)."""
    case = with_spacing(load_case("hydrostatic", ["solver.formulation=standard", "solver.wall_model=boundary-integral",
                                                  "solver.free_surface_zero_pressure=true",  # the held surface
                                                  f"solver.kernel_correction={correction}"]), 1.0 / n)
    sim = Simulation.from_case(case)
    rates = sim.rates()
    layer = np.round(rates.position[:, 2] * n - 0.5).astype(int)
    return layer, rates.acceleration[:, 2], rates.kernel_corrected.astype(np.uint8), sim.fields()["free_surface"]


def test_free_surface_correction_puts_the_surface_layer_in_equilibrium():
    """a_z of the surface layer at t = 0 (20^3): measured mean -4.94 m/s^2 without the correction, +0.029
    with it (largest |a_z| 0.049); bounds 0.045 and 0.075."""
    n = 20
    layer, az_off, _, _ = _surface_start("off", n)
    _, az_fs, correct, p_fixed = _surface_start("free-surface", n)
    top = layer == n - 1
    assert np.array_equal(correct, p_fixed) and np.array_equal(top, p_fixed == 1)
    assert -0.52 * G < az_off[top].mean() < -0.48 * G          # half the gradient: falls at about g/2
    assert abs(az_fs[top].mean()) < 0.045, az_fs[top].mean()
    assert np.abs(az_fs[top]).max() < 0.075, np.abs(az_fs[top]).max()
    below = layer < n - 3                                     # beyond the surface layer's support
    np.testing.assert_array_equal(az_fs[below], az_off[below])
