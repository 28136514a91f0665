"""The adaptive time step (solver.time_step = "adaptive", rbcsph.solver.time_step).

Checked:

- the step formula on hand-made particles, each limit binding in turn (acoustic at rest with the local sound
  speed c0 (rho/rho0)^((gamma-1)/2), advective, force, viscous, solver.dt), each against the value computed
  here from the formula; the smallest over the particles is taken, whatever their order;
- landing on an output time: a step that would pass it ends exactly on it, one that would leave a sliver is
  halved, a stop within the tolerance of the present time counts as reached (3 x 0.1 against 0.3);
- a small adaptive run (run_case): its snapshots, time-series rows and probe samples fall on the requested
  times, it ends exactly at t_end, no step is longer than solver.dt, the flow's limit sets the step when
  solver.dt is large (then above the fixed step's stability limit, which the adaptive step may take as a
  cap), and the summary reports the steps' dt;
- a resumed adaptive run is the run in one go, bit for bit (also when the first part ended off the snapshot
  schedule), and so is a Simulation rebuilt from its snapshot arrays and time; the run does not depend on
  the thread count;
- euler with adaptive is refused with one line naming both keys.
"""

import math

import numba
import numpy as np
import pytest

from rbcsph.config.case_files import load_case
from rbcsph.config.checks import validate_case
from rbcsph.config.models import Case, FluidBlock, Output, Probes, PressureProbe, GaugeProbe, Solver, Tank
from rbcsph.errors import InputError
from rbcsph.io import SnapshotFile, read_timeseries
from rbcsph.solver.runner import run_case
from rbcsph.solver.simulation import Simulation
from rbcsph.solver.time_step import StepLimits, adaptive_dt, landed_step, next_stop, reached, step_limits

pytestmark = pytest.mark.usefixtures("one_thread")

RHO0, C0, GAMMA, CFL = 1000.0, 20.0, 7.0, 0.25


def _particles(n=3, h=0.01):
    """n particles at rest, at rho0, with no acceleration, smoothing length h."""
    return np.zeros((n, 3)), np.zeros((n, 3)), np.full(n, RHO0), np.full(n, h)


def _limits(vel, acc, rho, h, nu=0.0):
    return step_limits(vel, acc, rho, h, RHO0, C0, GAMMA, nu, CFL)


# --------------------------------------------------------------------------------------------------
# The formula
# --------------------------------------------------------------------------------------------------
def test_acoustic_limit_binds_at_rest_with_the_local_sound_speed():
    vel, acc, rho, h = _particles()
    lim = _limits(vel, acc, rho, h)
    assert lim.acoustic == CFL * 0.01 / C0
    assert lim.force == math.inf and lim.viscous == math.inf
    rho[1] = 1.1 * RHO0  # compressed by 10 %: c = c0 1.1^3 (gamma = 7), the smallest h / c
    lim = _limits(vel, acc, rho, h)
    assert lim.acoustic == pytest.approx(CFL * 0.01 / (C0 * 1.1 ** 3), rel=1e-14)
    assert adaptive_dt(lim, 1.0) == lim.acoustic


def test_advective_limit_binds_for_a_fast_particle():
    vel, acc, rho, h = _particles()
    vel[2] = (30.0, -40.0, 0.0)  # |v| = 50 m/s
    h[0] = 0.005                 # a smaller h elsewhere, at rest: h / c0 = 2.5e-4 > 0.01 / 70 = 1.43e-4
    lim = _limits(vel, acc, rho, h)
    assert lim.acoustic == pytest.approx(CFL * 0.01 / (C0 + 50.0), rel=1e-14)
    assert adaptive_dt(lim, 1.0) == lim.acoustic


def test_force_limit_binds_for_a_strong_acceleration():
    vel, acc, rho, h = _particles()
    acc[:, 2] = -9.81
    acc[1] = (0.0, 6.0e5, 8.0e5)  # |a| = 1e6 m/s^2: sqrt(h / a) = 1e-4 s < h / c0 = 5e-4 s
    lim = _limits(vel, acc, rho, h)
    assert lim.force == pytest.approx(CFL * math.sqrt(0.01 / 1.0e6), rel=1e-14)
    assert adaptive_dt(lim, 1.0) == lim.force < lim.acoustic


def test_viscous_limit_binds_for_a_large_viscosity():
    vel, acc, rho, h = _particles()
    h[2] = 0.008
    lim = _limits(vel, acc, rho, h, nu=1.0)  # 0.125 h_min^2 / nu = 8e-6 s
    assert lim.viscous == pytest.approx(0.125 * 0.008 ** 2 / 1.0, rel=1e-14)
    assert adaptive_dt(lim, 1.0) == lim.viscous < lim.acoustic


def test_the_largest_step_binds_last():
    vel, acc, rho, h = _particles()
    lim = _limits(vel, acc, rho, h)
    assert adaptive_dt(lim, 1e-6) == 1e-6
    assert adaptive_dt(StepLimits(math.inf, math.inf, math.inf), 2e-4) == 2e-4


def test_the_limits_do_not_depend_on_the_particles_order():
    rng = np.random.default_rng(3)
    n = 1000
    vel, acc = rng.normal(size=(n, 3)), rng.normal(scale=50.0, size=(n, 3))
    rho, h = RHO0 * (1.0 + 0.01 * rng.random(n)), 0.01 * (1.0 + 0.1 * rng.random(n))
    perm = rng.permutation(n)
    a = _limits(vel, acc, rho, h, nu=1e-6)
    b = _limits(vel[perm].copy(), acc[perm].copy(), rho[perm].copy(), h[perm].copy(), nu=1e-6)
    assert a == b
    speed = np.linalg.norm(vel, axis=1)
    c = C0 * (rho / RHO0) ** 3
    assert a.acoustic == pytest.approx(CFL * np.min(h / (c + speed)), rel=1e-14)
    assert a.force == pytest.approx(CFL * np.min(np.sqrt(h / np.linalg.norm(acc, axis=1))), rel=1e-14)


# --------------------------------------------------------------------------------------------------
# Landing on the output times
# --------------------------------------------------------------------------------------------------
def test_a_step_lands_on_the_next_output_time():
    tol = 1e-12
    assert landed_step(0.0095, 1e-3, 0.01, tol) == pytest.approx((0.0005, 0.01)) and \
        landed_step(0.0095, 1e-3, 0.01, tol)[1] == 0.01                     # ends exactly on it
    dt, t1 = landed_step(0.0085, 1e-3, 0.01, tol)                           # would leave 5e-4: halved
    assert dt == pytest.approx(7.5e-4) and t1 == pytest.approx(0.00925)
    assert landed_step(0.0, 1e-3, 0.01, tol) == (1e-3, 1e-3)                # far from it: untouched
    assert next_stop(0.3, 0.1, tol) == pytest.approx(0.4)                   # 3 x 0.1 > 0.3 by 5.6e-17: reached
    assert next_stop(0.0, 0.1, tol) == 0.1 and next_stop(0.05, 0.1, tol) == 0.1
    assert reached(0.30000000000000004, 0.3, tol) and not reached(0.3 - 1e-9, 0.3, tol)


# --------------------------------------------------------------------------------------------------
# Runs
# --------------------------------------------------------------------------------------------------
def column(t_end=0.04, dt=1e-2, **solver) -> Case:
    """A small dam break (a 0.1 x 0.1 x 0.2 m column, spacing 0.02, 250 particles), the paper's walls, the
    symplectic step chosen by the flow; solver.dt = 1e-2 s, 17 times the fixed step's stability limit, so
    that the flow's limits set every step; a gauge and a pressure probe in the water."""
    opts = dict(dt=dt, t_end=t_end, recipe="paper", integrator="symplectic", time_step="adaptive")
    opts.update(solver)
    return Case(name="column", kind="dam-break", tank=Tank(size=(0.4, 0.1, 0.3)),
                fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(0.1, 0.1, 0.2), spacing=0.02),),
                solver=Solver(**opts),
                output=Output(snapshot_every=0.01, timeseries_every=0.004, vtk=False, figures=False),
                probes=Probes(every=0.003, gauges=(GaugeProbe(name="h", x=0.05, y=0.05),),
                              pressure=(PressureProbe(name="p", point=(0.0, 0.05, 0.03)),)))


def _on_grid(times, every, t_end, end=False):
    """The times are k x every, k = 0, 1, ... up to t_end (and t_end with ``end``: the snapshot of the end
    state, when it is off the schedule)."""
    expected = [k * every for k in range(int(math.floor(t_end / every + 1e-9)) + 1)]
    if end and abs(expected[-1] - t_end) > 1e-12:
        expected.append(t_end)
    assert len(times) == len(expected), (times, expected)
    np.testing.assert_allclose(times, expected, rtol=0, atol=1e-15)


@pytest.fixture(scope="module")
def whole_run(tmp_path_factory):
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    out = tmp_path_factory.mktemp("adaptive")
    summary = run_case(column(), out, progress=False, figures=False)
    numba.set_num_threads(before)
    return out, summary


def test_outputs_land_on_the_requested_times(whole_run):
    out, summary = whole_run
    case = column()
    assert case.solver.dt > Simulation.from_case(case).const.dt_limit  # a cap only: accepted ...
    validate_case(case)                                                 # ... by the checks too
    with SnapshotFile(out / "snapshots.h5", "r") as f:
        _on_grid(f.times(), 0.01, 0.04)
    ts = read_timeseries(out / "timeseries.csv")
    _on_grid(ts["t"], 0.004, 0.04)
    probes = read_timeseries(out / "probes.csv")  # 0.039 the last
    _on_grid(probes["t"], 0.003, 0.04)
    assert summary["run"]["t_end_s"] == 0.04
    assert np.all(np.isfinite(probes["p"])) and probes["p"].max() > 0  # the probe is in the water


def test_no_step_is_longer_than_solver_dt_and_the_flow_sets_it(whole_run):
    out, summary = whole_run
    run = summary["run"]
    ts = read_timeseries(out / "timeseries.csv")
    assert ts["dt"][0] == 0.0 and np.all(ts["dt"][1:] > 0) and np.all(ts["dt"] <= 1e-2)
    assert 0 < run["dt_min_s"] <= run["dt_median_s"] <= run["dt_max_s"] < 1e-2
    assert run["time_step"] == "adaptive"
    sim = Simulation.from_case(column())
    h0, c0 = sim.const.h0, sim.const.c0
    assert run["dt_max_s"] <= 0.25 * h0 / c0 * (1 + 1e-12)  # the acoustic limit at rest, at most
    assert run["dt_set_by"]["acoustic"] > 0 and sum(run["dt_set_by"].values()) == run["steps"]
    assert run["steps"] > 0.04 / (0.25 * h0 / c0)


def test_a_resumed_adaptive_run_is_the_run_in_one_go(whole_run, tmp_path):
    """Stopped at 0.025 s (off the snapshot schedule: resumed from the snapshot at 0.02 s, which the run in
    one go also stopped at) and resumed to 0.04 s: the same snapshots, time series and probes, bit for bit."""
    whole, _ = whole_run
    part = tmp_path / "part"
    run_case(column(t_end=0.025), part, progress=False, figures=False)
    with SnapshotFile(part / "snapshots.h5", "r") as f:
        assert f.times()[-1] == 0.025
    run_case(column(), part, resume=True, progress=False, figures=False)
    with SnapshotFile(whole / "snapshots.h5", "r") as a, SnapshotFile(part / "snapshots.h5", "r") as b:
        assert a.steps() == b.steps() and a.times() == b.times()
        for step in a.steps()[-2:]:
            _, _, xa = a.read_snapshot(step)
            _, _, xb = b.read_snapshot(step)
            for key in xa:
                np.testing.assert_array_equal(xa[key], xb[key], err_msg=key)
    for name in ("timeseries.csv", "probes.csv"):
        assert (part / name).read_text() == (whole / name).read_text(), name


def test_a_simulation_from_its_snapshot_and_time_is_the_same_run():
    case = column()
    whole = Simulation.from_case(case)
    whole.run(t_end=0.02, stops=(0.01,))
    first = Simulation.from_case(case)
    first.run(t_end=0.01, stops=(0.01,))
    arrays = {k: v.copy() for k, v in first.snapshot_arrays().items()}
    with pytest.raises(ValueError, match="time"):
        Simulation.from_snapshot(case, first.step_count, arrays)
    resumed = Simulation.from_snapshot(case, first.step_count, arrays, time=first.time)
    resumed.run(t_end=0.02, stops=(0.01,))
    assert resumed.step_count == whole.step_count and resumed.time == whole.time == 0.02
    a, b = whole.snapshot_arrays(), resumed.snapshot_arrays()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_the_adaptive_run_does_not_depend_on_the_thread_count():
    results = []
    for threads in (1, 2):
        numba.set_num_threads(threads)
        sim = Simulation.from_case(column())
        sim.run(t_end=0.01)
        results.append((sim.step_count, list(sim.dt_taken), sim.fields()))
    numba.set_num_threads(1)
    (n1, dt1, f1), (n2, dt2, f2) = results
    assert n1 == n2 and dt1 == dt2
    for key in ("position", "velocity", "density"):
        np.testing.assert_array_equal(f1[key], f2[key], err_msg=key)


def test_the_fixed_step_keeps_its_time_as_step_times_dt():
    sim = Simulation.from_case(column(dt=2e-4, time_step="fixed"))
    sim.run(t_end=0.002)
    assert sim.step_count == 10 and sim.time == 10 * 2e-4 and sim.dt == 2e-4 and len(sim.dt_taken) == 0


def test_euler_with_the_adaptive_step_is_refused():
    with pytest.raises(InputError) as err:
        load_case("dam-break-paper", ["solver.time_step=adaptive"])
    msg = str(err.value)
    assert "\n" not in msg and "solver.time_step" in msg and "solver.integrator" in msg
    with pytest.raises(ValueError, match="solver.integrator"):
        Solver(recipe="paper", integrator="euler", time_step="adaptive")
    Solver(recipe="paper", integrator="symplectic", time_step="adaptive")  # the symplectic step takes it
    with pytest.raises(InputError, match="solver.dt"):  # and the fixed step keeps its stability check
        Simulation.from_case(column(time_step="fixed"))


def test_an_adaptive_run_whose_steps_would_be_too_many_is_refused():
    """The adaptive step is not refused for solver.dt above the stability limit (it is a cap), but a viscosity
    whose limit would take more than MAX_STEPS steps is refused at set-up, naming the key."""
    from rbcsph.config.case_files import load_case
    from rbcsph.config.checks import validate_case
    from rbcsph.errors import InputError

    with pytest.raises(InputError, match="physics.nu"):
        load_case("hydrostatic", ["physics.nu=1e300"])  # (loading a case validates it)
    case = load_case("hydrostatic", ["solver.dt=0.5"])  # a large cap alone is fine
    assert case.solver.time_step == "adaptive"
    validate_case(case)
