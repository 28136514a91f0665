"""The per-particle stages on the device (rbcsph.gpu.stages) against the CPU loops they share their code with.

Each kernel runs in Numba's CUDA simulator (tests/conftest.py) on a real state: the built-in dam break
("dam-break", the recipe "rbcsph") at 25 mm (405 particles, four blocks of 128 threads) after a few CPU steps.
Theory: a kernel calls the compiled ``@njit`` body of its CPU loop for each particle, so its results are the
CPU's bit for bit; the reductions (min, max, smallest index) are exact in any order, so they are bit for bit
too. The Shepard filter on cells sums the same neighbours in the same order as the CPU on a list sorted by
index when the particles are sorted by cell id (the nine spans come in increasing index; candidates beyond
the support add nothing), so it is bit for bit as well. ``ptx_examples`` gives every kernel to the PTX
compile check (tests/cuda_compile.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import cuda

from cuda_compile import compile_errors
from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.gpu import stages
from rbcsph.gpu.stages import RestingWalls, StageWork
from rbcsph.physics.corrections import hydrostatic_densities, shepard_filter_dynamic
from rbcsph.physics.modifiers import modify_filtered_density, update_pressure
from rbcsph.solver.cells import CELL_SPANS, LISTED_SPANS
from rbcsph.solver.integrators import kick, predict
from rbcsph.solver.simulation import Simulation
from rbcsph.solver.state import fastest, first_invalid
from rbcsph.solver.time_step import step_limits
from rbcsph.walls.collisions import collide_particles, make_boxes

pytestmark = pytest.mark.usefixtures("one_thread")

NO_INT = np.empty(0, dtype=np.int64)


@pytest.fixture(scope="module")
def sim() -> Simulation:
    """The dam break at 25 mm (405 particles) after 4 CPU steps: rates, h and densities of a real flow."""
    sim = Simulation.from_case(with_spacing(load_case("dam-break"), 0.025))
    for _ in range(4):
        sim.step()
    return sim


def dev(*arrays):
    return tuple(cuda.to_device(np.ascontiguousarray(x)) for x in arrays)


def host(*d_arrays):
    return tuple(d.copy_to_host() for d in d_arrays)


def equal(a, b):
    """Bit for bit (NaN equal to NaN)."""
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


# --------------------------------------------------------------------------------------------------
def test_kick_and_predict(sim):
    st, dt = sim.state, 0.5 * sim.dt
    cpu = [x.copy() for x in (st.vel, st.rho, st.h)]
    kick(*cpu, st.acc, st.drho, st.dh, dt)
    d = dev(st.vel, st.rho, st.h, st.acc, st.drho, st.dh)
    stages.kick(*d, dt)
    for c, g in zip(cpu, host(*d[:3])):
        equal(c, g)

    out_cpu = [np.empty_like(x) for x in (st.vel, st.rho, st.h)]
    predict(st.vel, st.rho, st.h, st.acc, st.drho, st.dh, dt, *out_cpu)
    d = dev(st.vel, st.rho, st.h, st.acc, st.drho, st.dh)
    d_out = dev(*[np.zeros_like(x) for x in out_cpu])
    stages.predict(*d, dt, *d_out)
    for c, g in zip(out_cpu, host(*d_out)):
        equal(c, g)
    assert not np.array_equal(out_cpu[0], st.vel)  # the step did something


def test_pressure_with_the_floor_and_the_hold(sim):
    """The recipe's p_fixed (all 0: no surface hold) and a few held particles; densities low enough for the
    tension floor p_min to act on some."""
    st, prm = sim.state, sim.params
    assert not st.p_fixed.any()  # the recipe "rbcsph": nothing held
    rho = st.rho * np.where(np.arange(st.n) % 7 == 0, 0.985, 1.0)
    for p_fixed in (st.p_fixed, (np.arange(st.n) % 11 == 3).astype(np.uint8)):
        p_cpu = np.empty_like(rho)
        update_pressure(rho, p_fixed, prm.rho0, sim.const.b, prm.gamma, sim.const.p_min, p_cpu)
        assert (p_cpu == sim.const.p_min).any() and (p_cpu > 0).any()
        d_rho, d_fixed, d_p = dev(rho, p_fixed, np.zeros_like(rho))
        stages.pressure(d_rho, d_fixed, prm.rho0, sim.const.b, prm.gamma, sim.const.p_min, d_p)
        equal(p_cpu, d_p.copy_to_host())


# --------------------------------------------------------------------------------------------------
def _limits_cpu(sim, vel, acc, rho, h, pos):
    s = sim.case.solver
    lim = step_limits(vel, acc, rho, h, sim.case.physics.rho0, sim.const.c0, s.gamma, sim.case.physics.nu, s.cfl)
    return lim, fastest(vel), first_invalid(pos, vel, rho, h)


def _limits_gpu(sim, vel, acc, rho, h, pos, work):
    s = sim.case.solver
    return stages.limits_and_checks(*dev(vel, acc, rho, h, pos), sim.case.physics.rho0, sim.const.c0, s.gamma,
                                    sim.case.physics.nu, s.cfl, work)


def _same_limits(a, b):
    assert len(a) == len(b) == 3
    equal(np.array(a[0]), np.array(b[0]))  # every field of StepLimits (NaN equal NaN)
    assert a[1] == b[1] and a[2] == b[2], (a, b)


def test_limits_and_checks(sim):
    st, work = sim.state, StageWork()
    arrays = [x.copy() for x in (st.vel, st.acc, st.rho, st.h, st.pos)]
    ref = _limits_cpu(sim, *arrays)
    assert ref[2] == -1 and np.isfinite(ref[0].smallest())
    _same_limits(ref, _limits_gpu(sim, *arrays, work))
    # the extremes in other blocks (a fast particle in the last, a short h in the second, a large force in
    # the third) and invalid particles in the third and fourth: the smallest index
    vel, acc, rho, h, pos = arrays
    vel[400] *= 30.0
    acc[260] *= 50.0
    h[150] *= 0.5
    rho[390] = -1.0
    pos[300, 1] = np.inf
    h[330] = 0.0
    ref = _limits_cpu(sim, vel, acc, rho, h, pos)
    assert ref[2] == 300
    _same_limits(ref, _limits_gpu(sim, vel, acc, rho, h, pos, work))
    # NaNs propagate to the limits as np.min propagates them
    h[10] = np.nan
    ref = _limits_cpu(sim, vel, acc, rho, h, pos)
    assert ref[2] == 10 and all(math.isnan(x) for x in ref[0])
    _same_limits(ref, _limits_gpu(sim, vel, acc, rho, h, pos, work))


# --------------------------------------------------------------------------------------------------
def _cells(pos, size):
    """Particles sorted by cell id c = ix + nx (iy + ny iz) (cells of ``size``, clamped), in the layout of
    :func:`rbcsph.solver.cells.neighbour_span`: ``(order, cell_start, cell_of, dims)``."""
    lo = pos.min(axis=0)
    dims = np.maximum(np.ceil((pos.max(axis=0) - lo) / size).astype(np.int64), 1)
    ijk = np.minimum(np.floor((pos - lo) / size).astype(np.int64), dims - 1)
    cell = ijk[:, 0] + dims[0] * (ijk[:, 1] + dims[1] * ijk[:, 2])
    order = np.argsort(cell, kind="stable")
    counts = np.bincount(cell, minlength=int(np.prod(dims)))
    cell_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return order, cell_start, cell[order].astype(np.int64), dims


def _all_pairs(pos):
    """The CSR list of every b != a, sorted by b (what a Verlet list holds, and more)."""
    n = len(pos)
    indices = np.array([b for a in range(n) for b in range(n) if b != a], dtype=np.int32)
    offsets = np.arange(0, n * (n - 1) + 1, n - 1, dtype=np.int64)
    return offsets, indices


def test_dynamic_shepard_on_cells_and_on_a_list(sim):
    st, prm, const = sim.state, sim.params, sim.const
    assert sim.case.solver.shepard_every == 30 and sim.case.solver.formulation == "standard"
    order, cell_start, cell_of, dims = _cells(st.pos, const.support * st.h.max())
    assert (dims >= 2).all() and dims.prod() > 9  # neighbours in several cells along each axis
    pos, rho, mass, h, drho, dh = (np.ascontiguousarray(x[order]) for x in (st.pos, st.rho, st.mass, st.h,
                                                                          st.drho, st.dh))
    p_fixed = (np.arange(st.n) % 13 == 5).astype(np.uint8)  # a few held particles (override 3)
    hydro = (prm.rho0, prm.tait_b, prm.gamma, prm.hydro_gx, prm.hydro_gy, prm.hydro_gz, prm.hydro_ref)
    offsets, indices = _all_pairs(pos)
    # the CPU stage (simulation._shepard)
    rho_h = np.empty_like(rho)
    hydrostatic_densities(pos, *hydro, rho_h)
    out, drho_c, dh_c = np.empty_like(rho), drho.copy(), dh.copy()
    shepard_filter_dynamic(pos, rho, rho_h, mass, h, offsets, indices, const.kid, const.support, out)
    modify_filtered_density(drho_c, dh_c, rho, out, p_fixed)
    assert np.abs(out / rho - 1).max() > 1e-6  # the filter changed something
    for spans in ((CELL_SPANS, NO_INT, NO_INT, cell_start, cell_of, dims),
                  (LISTED_SPANS, offsets, indices, NO_INT, NO_INT, NO_INT)):
        d = dev(pos, rho, mass, h, drho, dh, p_fixed)
        d_rho_h, d_out = dev(np.zeros_like(rho), np.zeros_like(rho))
        stages.shepard_dynamic(*d, spans[0], *dev(*spans[1:]), const.kid, const.support, *hydro, d_rho_h, d_out)
        rho_g, drho_g, dh_g, rho_h_g = host(d[1], d[4], d[5], d_rho_h)
        equal(rho_h, rho_h_g)
        equal(out, rho_g)
        equal(drho_c, drho_g)
        equal(dh_c, dh_g)


# --------------------------------------------------------------------------------------------------
def _wall_hits(sim):
    """The state with many particles thrown at the walls and at a box obstacle beside the column, and the
    box: ``(pos, vel, dt, boxes)``."""
    st, rng = sim.state, np.random.default_rng(3)
    pos, vel = st.pos.copy(), st.vel.copy()
    boxes = make_boxes([[0.16, 0.05, 0.0, 0.26, 0.18, 0.12]])
    dt = 0.01
    front = pos[:, 0] > 0.08
    vel[front] = [12.0, 0.0, 0.0] + rng.normal(0.0, 2.0, (front.sum(), 3))
    wild = np.arange(st.n) % 5 == 0
    vel[wild] = rng.normal(0.0, 8.0, (wild.sum(), 3))
    return pos, vel, dt, boxes


def _collide_both(sim, pos, vel, dt, boxes, max_passes):
    r, cr, cf = sim.const.radius, 0.9, 0.05  # some restitution and friction (the case has 1 and 0)
    pos_c, vel_c, ncoll_c = pos.copy(), vel.copy(), np.zeros(len(pos), dtype=np.int32)
    bad_c = collide_particles(pos_c, vel_c, dt, r, sim.planes, boxes, cr, cf, max_passes, ncoll_c)
    d_pos, d_vel, d_ncoll = dev(pos, vel, np.zeros(len(pos), dtype=np.int32))
    walls = RestingWalls.to_device(sim.planes, boxes, r)
    bad_g = stages.collide(d_pos, d_vel, dt, r, walls, cr, cf, max_passes, d_ncoll, StageWork())
    return (pos_c, vel_c, ncoll_c, bad_c), (*host(d_pos, d_vel, d_ncoll), bad_g)


def test_collisions_with_walls_and_a_box(sim):
    pos, vel, dt, boxes = _wall_hits(sim)
    cpu, gpu = _collide_both(sim, pos, vel, dt, boxes, sim.case.solver.max_collision_passes)
    for c, g in zip(cpu[:3], gpu[:3]):
        equal(c, g)
    assert cpu[3] == gpu[3] == -1
    ncoll = cpu[2]
    assert (ncoll == 0).sum() > 50 and (ncoll >= 1).sum() > 50 and (ncoll >= 2).any()
    lo, hi = boxes[0, :3] - sim.const.radius, boxes[0, 3:] + sim.const.radius
    crossed = ((pos >= lo) & (pos <= hi)).all(axis=1) | ((pos + vel * dt >= lo) & (pos + vel * dt <= hi)).all(axis=1)
    assert crossed.sum() > 20  # the box was in the way of many
    assert not ((cpu[0] > lo) & (cpu[0] < hi)).all(axis=1).any()


def test_collision_failures_give_the_smallest_index(sim):
    pos, vel, dt, boxes = _wall_hits(sim)
    vel[:150] = 0.0  # the first failures in the second block
    cpu, gpu = _collide_both(sim, pos, vel, dt, boxes, 1)
    for c, g in zip(cpu[:3], gpu[:3]):
        equal(c, g)
    assert cpu[3] == gpu[3] == int(np.flatnonzero(cpu[2] < 0)[0]) >= 150
    assert (cpu[2] < 0).sum() > 1


# --------------------------------------------------------------------------------------------------
def ptx_examples():
    """Every kernel of rbcsph.gpu.stages with example arguments (the PTX compile check)."""
    n, f, i8 = 4, np.float64, np.int64
    v3, s1 = np.zeros((n, 3)), np.ones(n)
    fixed, ncoll = np.zeros(n, dtype=np.uint8), np.zeros(n, dtype=np.int32)
    real, ints = np.zeros(4), np.zeros(4, dtype=i8)
    planes, boxes, offs, no_path = np.zeros((6, 6)), np.zeros((1, 6)), np.zeros(6), np.zeros((0, 3))
    cells = (np.zeros(5, dtype=i8), np.zeros(n, dtype=i8), np.ones(3, dtype=i8))
    listed = (np.zeros(n + 1, dtype=i8), np.zeros(3, dtype=np.int32))
    x = f(0.5)
    return {
        "kick": (stages._kick_kernel, (v3, s1, s1, v3, s1, s1, x)),
        "predict": (stages._predict_kernel, (v3, s1, s1, v3, s1, s1, x, v3, s1, s1)),
        "pressure": (stages._pressure_kernel, (s1, fixed, x, x, x, x, s1)),
        "reset_limits": (stages._reset_limits, (real, ints, i8(n))),
        "limits": (stages._limits_kernel, (v3, v3, s1, s1, v3, x, x, x, real, ints)),
        "hydrostatic": (stages._hydrostatic_kernel, (v3, x, x, x, x, x, x, x, s1)),
        "shepard_cells": (stages._shepard_kernel, (v3, s1, s1, s1, s1, i8(CELL_SPANS), NO_INT,
                                                   np.zeros(0, dtype=np.int32), *cells, i8(1), x, s1, s1, fixed,
                                                   s1)),
        "shepard_listed": (stages._shepard_kernel, (v3, s1, s1, s1, s1, i8(LISTED_SPANS), *listed, NO_INT, NO_INT,
                                                    NO_INT, i8(1), x, s1, s1, fixed, s1)),
        "reset_first": (stages._reset_first, (ints, i8(n))),
        "collide": (stages._collide_kernel, (v3, v3, x, x, planes, offs, boxes, x, x, i8(64), ncoll, no_path,
                                             ints)),
    }


def test_kernels_compile_for_a_gpu():
    errors = compile_errors("test_gpu_stages:ptx_examples")
    assert set(errors) == set(ptx_examples())
    assert all(e is None for e in errors.values()), {k: e for k, e in errors.items() if e}
