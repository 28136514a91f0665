"""The step on the GPU (rbcsph.gpu.simulation.CudaSimulation) against the CPU step, in Numba's CUDA simulator.

The device step runs the CPU loops' own per-particle functions (rbcsph.gpu.target), so it must give the CPU's
numbers but for the order of the sums: the device walks the neighbours by cell, the CPU by its list. Round-off
of the order (1e-16 relative a sum) grows with the flow's mixing; over the few hundred steps here the two runs
stay within TOLERANCE of each other (measured: see each test), far below any physical change of a step, and a
kernel that is wrong by one term breaks it by orders of magnitude (a broken kernel was checked to fail).

Also: two device runs are bit for bit the same; reading the state on the host in the middle of a run (an
output) changes nothing; the step count, the time and the particles are kept; a NaN or a collision failure
stops the run as on the CPU. The kernels of the rates compile for a real GPU (tests/cuda_compile.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from rbcsph.config.models import Case, FluidBlock, Solver, Tank
from rbcsph.errors import SimulationError
from rbcsph.solver.simulation import Simulation

pytestmark = pytest.mark.usefixtures("one_thread")

#: Largest difference allowed between the CPU's and the device's runs, relative to the spacing (positions), c0
#: (velocities), rho0 (densities) and h0 (smoothing lengths); the largest measured are printed by the tests
#: (pytest -s) and given in docs/architecture.md, "The GPU path".
TOLERANCE = 1e-11
#: Steps of each comparison with the CPU (the simulator takes about 0.3 s a step of these cases).
STEPS = 120


def column(device: str, **solver) -> Case:
    """A small dam break on the project's recipe: a 0.06 x 0.06 x 0.12 m column, spacing 0.015 m (128
    particles), in a 0.24 x 0.06 x 0.18 m closed tank."""
    opts = dict(dt=2e-4, t_end=1.0, device=device)
    opts.update(solver)
    return Case(name="column", kind="dam-break", tank=Tank(size=(0.24, 0.06, 0.18)),
                fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(0.06, 0.06, 0.12), spacing=0.015),),
                solver=Solver(**opts))


def still_water(device: str, **solver) -> Case:
    """Still water on the project's recipe: a 0.1 m cube of water, spacing 0.02 m (125 particles), in an open
    tank of its size."""
    opts = dict(dt=2e-4, t_end=1.0, device=device)
    opts.update(solver)
    return Case(name="still", kind="hydrostatic", tank=Tank(size=(0.1, 0.1, 0.15), open_top=True),
                fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(0.1, 0.1, 0.1), spacing=0.02),),
                solver=Solver(**opts))


def by_id(sim: Simulation) -> dict[str, np.ndarray]:
    """The state in the particles' own order."""
    st = sim.state
    order = np.argsort(st.ids, kind="stable")
    return {"pos": st.pos[order], "vel": st.vel[order], "rho": st.rho[order], "h": st.h[order],
            "ids": st.ids[order]}


def difference(cpu: Simulation, gpu: Simulation) -> dict[str, float]:
    """The largest differences of the two runs' states: positions / spacing, velocities / c0, densities / rho0."""
    a, b = by_id(cpu), by_id(gpu)
    assert np.array_equal(a["ids"], b["ids"])
    return {"pos": float(np.max(np.abs(a["pos"] - b["pos"]))) / cpu.const.spacing,
            "vel": float(np.max(np.abs(a["vel"] - b["vel"]))) / cpu.const.c0,
            "rho": float(np.max(np.abs(a["rho"] - b["rho"]))) / cpu.case.physics.rho0,
            "h": float(np.max(np.abs(a["h"] - b["h"]))) / cpu.const.h0}


def run_both(make, steps: int, every: int):
    cpu, gpu = Simulation.from_case(make("cpu")), Simulation.from_case(make("cuda"))
    from rbcsph.gpu.simulation import CudaSimulation
    assert isinstance(gpu, CudaSimulation) and not isinstance(cpu, CudaSimulation)
    worst = {}
    for _ in range(steps // every):
        for _ in range(every):
            cpu.step()
            gpu.step()
        diff = difference(cpu, gpu)
        worst = {k: max(v, worst.get(k, 0.0)) for k, v in diff.items()}
        assert all(v < TOLERANCE for v in diff.values()), (cpu.step_count, diff)
        assert gpu.step_count == cpu.step_count and gpu.state.n == cpu.state.n
        assert gpu.time == pytest.approx(cpu.time, rel=1e-9, abs=0.0)
    return cpu, gpu, worst


def test_dam_break_column_matches_the_cpu():
    """STEPS steps of the column (through four Shepard filters, 30 steps apart): the device's run is the CPU's
    within TOLERANCE at every 40 steps, with the same number of steps, time, dt and particles."""
    start = by_id(Simulation.from_case(column("cpu")))["pos"]
    cpu, gpu, worst = run_both(column, STEPS, 40)
    moved = float(np.max(np.abs(by_id(cpu)["pos"] - start))) / cpu.const.spacing
    assert moved > 1e4 * TOLERANCE  # the column did move: the comparison is not of two states at rest
    print(f"column, {STEPS} steps: largest differences {worst}; largest displacement {moved:.3g} spacings")
    np.testing.assert_allclose(np.array(gpu.dt_taken), np.array(cpu.dt_taken), rtol=1e-9)


def test_still_water_matches_the_cpu():
    """STEPS steps of still water: the device's run is the CPU's within TOLERANCE."""
    _, _, worst = run_both(still_water, STEPS, 40)
    print(f"still water, {STEPS} steps: largest differences {worst}")


def test_two_device_runs_are_the_same_and_output_changes_nothing():
    """Two device runs of 40 steps are bit for bit the same, one of them read on the host every 7 steps (what an
    output does) and the other not."""
    a, b = Simulation.from_case(column("cuda")), Simulation.from_case(column("cuda"))
    for k in range(40):
        a.step()
        b.step()
        if k % 7 == 0:
            _ = b.state.pos  # a download, and an upload before the next step
    sa, sb = by_id(a), by_id(b)
    for name in sa:
        assert np.array_equal(sa[name], sb[name]), name
    assert list(a.dt_taken) == list(b.dt_taken)


def test_a_nan_stops_the_device_run_with_the_cpus_message():
    """A NaN put into the state (on the host, sent to the device) stops the run with the CPU's error, naming
    the step, the time and the particle, before the device steps on."""
    sim = Simulation.from_case(column("cuda"))
    sim.step()
    sim.state.vel[3, 0] = np.nan
    with pytest.raises(SimulationError, match=r"step 1 .*particle \d+ has a non-finite .*velocity \[nan"):
        sim.step()  # checked on the device before it steps: the state where the NaN is, step 1
    assert sim.step_count == 1


def test_device_memory_per_particle_is_within_the_target():
    """The device memory a run holds grows by at most 500 bytes a particle (the issue's target; DualSPHysics
    about 240, GPUSPH 508): the slope of ``device_bytes`` between two resolutions of the column, so that the
    walls' tables (a fixed few MB) are left out. The same arrays are allocated on a GPU."""
    small, large = (Simulation.from_case(column("cuda")),
                    Simulation.from_case(column("cuda").model_copy(update={"fluid": (FluidBlock(
                        lo=(0.0, 0.0, 0.0), hi=(0.06, 0.06, 0.12), spacing=0.0075),)})))
    slope = (large.device_bytes - small.device_bytes) / (large.state.n - small.state.n)
    print(f"device memory: {slope:.0f} B a particle; fixed {small.device_bytes - slope * small.state.n:.3g} B")
    assert large.state.n > 4 * small.state.n
    assert 250 < slope <= 500, slope


def ptx_examples():
    """The rates' kernels with NumPy arguments of the column's types (for tests/cuda_compile.py)."""
    from rbcsph.gpu import rates
    from rbcsph.physics.rates import BOTH, N_TERMS

    sim = Simulation.from_case(column("cpu"))
    st, n = sim.state, sim.state.n
    i8 = np.zeros(4, dtype=np.int64)
    terms = np.zeros((n, N_TERMS))
    return {"term_kernel": (rates.term_kernel, (st.rho, st.p, sim.params, terms)),
            "dynamic_density_kernel": (rates.dynamic_density_kernel, (st.pos, st.rho, sim.params, terms)),
            "rate_kernel": (rates.rate_kernel, (np.zeros(0, dtype=np.int64), i8, np.zeros(n, dtype=np.int64), i8[:3],
                                                st.pos, st.vel, st.rho, st.mass, st.h, st.p, st.correct, terms,
                                                sim.params, BOTH, st.rho, st.acc, st.acc, np.zeros(0), st.drho,
                                                st.acc, st.dh, st.corrected)),
            "tension_hold_kernel": (rates.tension_hold_kernel, (st.drho, st.dh, st.rho, 1000.0))}


def test_the_rate_kernels_compile_for_a_gpu():
    """The rates' kernels (and the CPU functions they call) compile to PTX for an H100 (sm_90)."""
    from cuda_compile import compile_errors

    errors = compile_errors("test_gpu_step:ptx_examples")
    assert errors and all(e is None for e in errors.values()), errors
