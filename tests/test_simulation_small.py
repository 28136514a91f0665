"""Whole small runs of rbcsph.solver.simulation.Simulation against theory (each a few hundred steps, ~1000 particles).

Theory checked:

- still water, modified pressure (paper 3.1, eqs. 1 and 3): with P_mod = (P - P0) - rho g (H - z) the
  water at rest has P_mod = 0 everywhere and no force at all, so the particles must not move and P_mod
  must stay zero (to round-off), whatever the kernel;
- still water, standard form (eq. 4, symmetric pressure term): the particles stay inside the tank (the
  reflective walls, paper section 2), none is lost, and the pressure stays near the hydrostatic
  rho0 g (H - z) up to the acoustic transient of a weakly compressible start (bound measured and argued in
  the test);
- a NaN stops the run with a SimulationError naming the step, the time and the particle;
- a time step above the stability limit is refused when the run is set up (InputError);
- every parallel loop is gather-style, so results are bit-for-bit independent of the thread count.

Numba runs on one thread here (except in the thread test): the results do not depend on it (that is
tested) and on two shared cores the thread wake-up of many tiny parallel loops costs more than the work.
"""

import math

import numba
import numpy as np
import pytest

from rbcsph.walls import collisions as walls
from rbcsph.config.models import Case, FluidBlock, Solver, Tank
from rbcsph.errors import InputError, SimulationError
from rbcsph.solver.setup import derived_constants, hydrostatic_reference
from rbcsph.solver.simulation import Simulation

G = 9.81


pytestmark = pytest.mark.usefixtures("one_thread")


def reservoir(**solver) -> Case:
    """Paper 3.1 at 10^3 particles: a 1 m tank, open top, full of water, spacing 0.1 m; the paper's walls
    (the numbers below were measured with them)."""
    opts = dict(dt=1e-4, t_end=1.0, recipe="paper")
    opts.update(solver)
    return Case(name="reservoir", kind="hydrostatic", tank=Tank(size=(1.0, 1.0, 1.0), open_top=True),
                fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(1.0, 1.0, 1.0), spacing=0.1),),
                solver=Solver(**opts))


def column(**solver) -> Case:
    """A small dam break: a 0.1 x 0.1 x 0.2 m column (spacing 0.02, 250 particles) in a 0.4 x 0.1 x 0.3 tank,
    with the paper's walls."""
    opts = dict(dt=2e-4, t_end=1.0, recipe="paper")
    opts.update(solver)
    return Case(name="column", kind="dam-break", tank=Tank(size=(0.4, 0.1, 0.3)),
                fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(0.1, 0.1, 0.2), spacing=0.02),),
                solver=Solver(**opts))


def run(sim: Simulation, steps: int) -> None:
    for _ in range(steps):
        sim.step()


@pytest.mark.parametrize("kernel", ["cubic", "wendland-c2", "quintic"])
def test_still_water_modified_pressure(kernel):
    """Modified form: 200 steps of 1e-4 s leave every particle within 1e-9 m of its start and |P_mod|
    below 1e-6 Pa (P_mod = 0 exactly at t = 0; only Shepard round-off can perturb it)."""
    sim = Simulation.from_case(reservoir(kernel=kernel, formulation="modified"))
    assert sim.state.n == 1000
    start = sim.fields()["position"].copy()
    run(sim, 200)
    out = sim.fields()
    disp = float(np.abs(out["position"] - start).max())
    pmod = float(np.abs(out["modified_pressure"]).max())
    print(f"{kernel}: largest displacement {disp:.3g} m, largest |P_mod| {pmod:.3g} Pa")
    assert disp < 1e-9
    assert pmod < 1e-6
    assert np.abs(out["velocity"]).max() < 1e-9
    # the hydrostatic pressure is carried analytically, P = P_mod + rho0 g (H - z): checked against the
    # still-water pressure computed here from the lattice, H the top layer of centres (z = 0.95 m, its
    # particles marked as the free surface and kept at P = 0), not against the program's own formula
    z = start[:, 2]
    top = z.max()
    assert top == pytest.approx(0.95, abs=1e-12)
    np.testing.assert_allclose(out["pressure"], 1000.0 * G * (top - z), rtol=0, atol=1e-6)
    assert np.all(out["free_surface"][z > top - 1e-9] == 1) and np.all(out["free_surface"][z < top - 1e-9] == 0)
    assert out["pressure"][z < 0.06].min() == pytest.approx(1000.0 * G * 0.9, abs=1e-6)  # the bottom layer


def test_still_water_standard_form():
    """Standard form, symmetric pressure term, no kernel correction, 300 steps (0.03 s).

    The initial hydrostatic density is not an equilibrium of the SPH equations next to the walls (the
    truncated support gives the symmetric term a net push of order P/(rho h) towards the wall, which the
    reflective walls answer with collisions) and at the top (the marked free-surface layer has P = 0 while
    its neighbours below carry rho0 g (1.5 dx)): an acoustic transient follows, with pressure errors of
    order rho0 c0 v (c0 = 44 m/s, the acoustic impedance times the speed). Measured (cubic, 1 thread or 2,
    the run is deterministic): at step 300 the mean |P - rho0 g (H - z)| is 0.107 rho0 g H (1050 Pa; mean
    signed error +920 Pa: the walls compress the fluid), the worst particle 4310 Pa = 0.85 rho0 c0 v_max
    with v_max = 0.114 m/s, density within 0.7 % of rho0. Over the first 600 steps the mean error peaks at
    0.151 rho0 g H (step ~475, the first acoustic half-period 2 H / c0 ~ 0.045 s) and the worst particle at
    1.35 rho0 c0 v_max. Bounds asserted at step 300: mean error < 0.2 rho0 g H (measured 0.153 with the density-first Euler step and the top layer at P = 0; 0.107 before those changes), worst particle
    < 1.5 rho0 c0 v_max, density within 1 % (c0 = 10 sqrt(2 g H), Monaghan 1994).
    """
    sim = Simulation.from_case(reservoir(formulation="standard", pressure_gradient="symmetric",
                                         kernel_correction="off"))
    n0 = sim.state.n
    ids0 = np.sort(sim.state.ids)
    run(sim, 300)
    out = sim.fields()
    pos = out["position"]
    assert sim.state.n == n0
    np.testing.assert_array_equal(np.sort(sim.state.ids), ids0)
    assert len(walls.clearance_violations(pos, sim.const.radius, sim.planes, sim.boxes)) == 0
    assert np.all(np.isfinite(pos))
    err = out["pressure"] - hydrostatic_reference(sim.case, pos, sim.const)
    scale = sim.case.physics.rho0 * G * 1.0  # rho0 g H
    vmax = float(out["speed"].max())
    mean_err = float(np.abs(err).mean())
    drho = float(np.abs(out["density"] / sim.case.physics.rho0 - 1.0).max())
    print(f"standard form, 300 steps: mean |P - rho0 g (H - z)| = {mean_err:.1f} Pa = {mean_err / scale:.3f} "
          f"rho0 g H, mean error {err.mean():.1f} Pa, max {np.abs(err).max():.1f} Pa, v_max {vmax:.3g} m/s, "
          f"rho0 c0 v_max = {sim.case.physics.rho0 * sim.const.c0 * vmax:.0f} Pa, max |rho/rho0 - 1| = {drho:.3g}")
    assert mean_err < 0.2 * scale
    assert np.abs(err).max() < 1.5 * sim.case.physics.rho0 * sim.const.c0 * vmax
    assert drho < 0.01  # weakly compressible: c0 = 10 x sqrt(2 g H) keeps density within ~1 %


FREE_SURFACE_REASON = (
    "setup.initial_particles gives the standard form a hydrostatic density with depth measured from the "
    "block top H (dx/2 above the top centres) but free_surface_zero_pressure pins the top layer at P = 0 "
    "instead of rho0 g dx/2: the exact (corrected, difference) gradient between the top two layers is then "
    "1.5 rho0 g and the top layer starts with acc_z = +g/2 (measured +0.48 g; next layer +0.24 g). Fix: when "
    "free_surface_zero_pressure, measure the depth from the top layer of centres (tops - spacing/2), and use "
    "the same H in hydrostatic_reference / Simulation.fields")


def test_standard_form_initial_equilibrium():
    """Standard form with the consistent difference gradient, corrected everywhere, no artificial pressure:
    at t = 0 a hydrostatic pressure field is linear, so the gradient is exact and every particle should be
    at rest up to the O(rho/rho0 - 1) mismatch of using rho_a in -grad P / rho_a (< 0.5 % of g here)."""
    sim = Simulation.from_case(reservoir(formulation="standard", pressure_gradient="difference",
                                         kernel_correction="all", artificial_pressure=dict(enabled=False)))
    sim.step()  # Euler: state.acc now holds the rates of the initial state
    acc = sim.state.acc
    assert np.all(sim.state.corrected == 1)
    z = sim.state.pos[:, 2]
    worst = {round(float(zz), 2): float(np.abs(acc[np.abs(z - zz) < 0.01, 2]).max() / G)
             for zz in (0.05, 0.85, 0.95)}
    print(f"largest |acc_z| / g by layer: {worst}")
    assert np.abs(acc).max() < 0.01 * G


def test_nan_raises_simulation_error():
    """A NaN in a velocity: the next step raises SimulationError naming the step, the time and the
    particle (the first invalid one; here internal index 0, whose id is known)."""
    sim = Simulation.from_case(reservoir(formulation="standard"))
    sim.step()  # step 1 (the particles are re-sorted at step 0 only)
    victim = int(sim.state.ids[0])
    sim.state.vel[0, 0] = np.nan
    with pytest.raises(SimulationError) as exc:
        sim.step()
    msg = str(exc.value)
    print(msg)
    assert "step 2" in msg
    assert "t = 0.0002 s" in msg
    assert f"particle {victim} " in msg


def test_unstable_dt_refused():
    """dt above min(0.5 h/c0, 0.125 h^2/nu, 0.25 sqrt(h/g)) raises InputError at from_case, naming dt;
    just below the limit is accepted."""
    limit = derived_constants(reservoir()).dt_limit
    assert limit == pytest.approx(0.5 * 0.12 / (10.0 * math.sqrt(2 * G * 1.0)), rel=1e-12)  # Courant rules
    with pytest.raises(InputError, match="solver.dt"):
        Simulation.from_case(reservoir(dt=1.5 * limit))
    Simulation.from_case(reservoir(dt=0.99 * limit))


def test_thread_count_independence():
    """50 steps of a small dam break with 1 and with 2 Numba threads give bit-identical positions,
    velocities and densities (gather-style loops, serial sorts)."""
    results = []
    for threads in (1, 2):
        numba.set_num_threads(threads)
        sim = Simulation.from_case(column())
        run(sim, 50)
        out = sim.fields()
        results.append((out["position"], out["velocity"], out["density"]))
    numba.set_num_threads(1)
    (p1, v1, r1), (p2, v2, r2) = results
    assert np.abs(v1).max() > 1e-3  # the column has started to fall and spread
    np.testing.assert_array_equal(p1, p2)
    np.testing.assert_array_equal(v1, v2)
    np.testing.assert_array_equal(r1, r2)
