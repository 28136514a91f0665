"""Tiny random SPH cases: whatever the options, no particle is lost and no centre leaves the domain.

The guarantee of the reflective walls (paper section 2) is that every centre stays at least the radius r
from every wall and outside every obstacle expanded by r; the SPH loop must keep it with any kernel,
integrator, formulation, correction and wall model. Each case here is drawn at random (tank size,
origin and open top; one or two fluid blocks; an obstacle; sometimes a tilted plane; gravity with a
random tilt; the solver's options, CR, CF and a time step below the stability limit; often the fluid
thrown at the walls as a whole), built as a :class:`rbcsph.config.models.Case`, checked with
:func:`rbcsph.validate_case`, and run for STEPS steps with :class:`rbcsph.Simulation` (no output
files; tens to a few hundred particles). After every step the particle count and the set of ids are
unchanged and :func:`rbcsph.walls.collisions.clearance_violations` finds no centre outside, within the round-off
tolerance stated below; or the run stops with a clean :class:`rbcsph.RbcsphError` (a one-line
message), never with an exception of another type.

The seed: RBCSPH_TEST_SEED if set, else a fresh one per run, printed and in each test's failure
message; case ``k`` is drawn from ``numpy.random.default_rng([seed, k])``.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

import rbcsph
from rbcsph.config.models import (ArtificialPressure, BoxObstacle, Case, DeltaSPH, FluidBlock, Physics, Plane, Solver,
                           Tank)
from rbcsph.errors import CollisionError, RbcsphError
from rbcsph.solver.setup import derived_constants, lattice
from rbcsph.walls.collisions import DIST_RTOL, clearance_violations

pytestmark = pytest.mark.usefixtures("one_thread")

CASES = 32
STEPS = 200
MAX_PARTICLES = 300

# The wall models a case may draw.
WALL_MODELS = ("collisions", "boundary-integral")

TOL_FACTOR = 4.0
"""Round-off tolerance of the clearance check, in units of the engine's distance tolerance
``walls.DIST_RTOL * (r + |C|_1 + |V dt|_1)`` (the largest over the particles): see
``TOL_FACTOR`` in test_walls_properties.py."""

_SEED = int(os.environ["RBCSPH_TEST_SEED"]) if os.environ.get("RBCSPH_TEST_SEED") else \
    int(np.random.SeedSequence().entropy % 2**32)


def _unit(v):
    return v / np.linalg.norm(v)


def _pick(rng, options):
    return options[int(rng.integers(len(options)))]


def _cells_overlap(a, b) -> bool:
    """Two boxes of lattice cells, ((i0, j0, k0), (i1, j1, k1)) half-open, share a cell."""
    return all(a[0][i] < b[1][i] and b[0][i] < a[1][i] for i in range(3))


def _cell_box(rng, n, max_ext, floor=False, min_ext=1):
    lo, hi = [], []
    for axis in range(3):
        ext = int(rng.integers(min(min_ext, n[axis]), min(max_ext[axis], n[axis]) + 1))
        start = 0 if (floor and axis == 2) else int(rng.integers(0, n[axis] - ext + 1))
        lo.append(start)
        hi.append(start + ext)
    return tuple(lo), tuple(hi)


def random_case(rng, name: str) -> Case:
    """A random tiny case, valid by construction: blocks and obstacle on a lattice of cells of the
    spacing (so particles start spacing/2, at least the radius, from every face), not overlapping."""
    spacing = float(rng.uniform(0.02, 0.05))
    n = (int(rng.integers(6, 14)), int(rng.integers(3, 7)), int(rng.integers(6, 12)))
    origin = rng.uniform(-1.0, 1.0, size=3)
    while True:
        blocks = [_cell_box(rng, n, (7, 6, 8), floor=True, min_ext=3)]
        if rng.uniform() < 0.5:
            blocks.append(_cell_box(rng, n, (4, 4, 4)))
        obstacle = _cell_box(rng, n, (3, 3, 3), floor=rng.uniform() < 0.5)
        cells = sum(int(np.prod(np.subtract(hi, lo))) for lo, hi in blocks)
        boxes = blocks + [obstacle]
        if cells <= MAX_PARTICLES and not any(_cells_overlap(boxes[i], boxes[j])
                                              for i in range(len(boxes)) for j in range(i)):
            break

    def metres(cell_box):
        lo, hi = cell_box
        return tuple(float(v) for v in origin + spacing * np.array(lo)), \
            tuple(float(v) for v in origin + spacing * np.array(hi))

    size = tuple(float(v) for v in spacing * np.array(n))
    fluid = tuple(FluidBlock(lo=metres(b)[0], hi=metres(b)[1], spacing=spacing) for b in blocks)
    obstacles = (BoxObstacle(lo=metres(obstacle)[0], hi=metres(obstacle)[1]),)
    planes = ()
    if rng.uniform() < 0.5:  # a tilted plane cutting off the top corner x = max, z = max, if clear of the fluid
        corner = origin + np.array(size) * np.array([1.0, 0.5, 1.0])
        normal = _unit(np.array([-1.0, rng.uniform(-0.3, 0.3), -rng.uniform(0.5, 2.0)]))
        point = corner + rng.uniform(0.1, 0.5) * min(size[0], size[2]) * normal
        centres = np.vstack([lattice(block) for block in fluid])
        if np.min((centres - point) @ normal) > spacing:  # (the radius is at most spacing / 2)
            planes = (Plane(point=tuple(float(v) for v in point), normal=tuple(float(v) for v in normal)),)
    tilt = rng.normal(0.0, 0.2, size=2) if rng.uniform() < 0.5 else np.zeros(2)
    gravity = (float(9.81 * tilt[0]), float(9.81 * tilt[1]), -9.81)
    wall_model = _pick(rng, WALL_MODELS)
    opts = dict(
        recipe="paper",  # the wall model and the correction are drawn below; no tension limit, as drawn before
        kernel=_pick(rng, ("cubic", "wendland-c2", "quintic")),
        integrator=_pick(rng, ("euler", "symplectic")),
        formulation=_pick(rng, ("standard", "modified")),
        pressure_gradient=_pick(rng, ("symmetric", "difference")),
        kernel_correction=_pick(rng, ("off", "off", "walls", "all")),  # on: half of tiny cases blow up
        h_factor=float(rng.uniform(1.0, 1.5)),
        variable_h=bool(rng.uniform() < 0.5),
        free_surface_zero_pressure=bool(rng.uniform() < 0.5),
        shepard_every=_pick(rng, (0, 0, 1, 7, 30)),
        artificial_pressure=ArtificialPressure(enabled=bool(rng.uniform() < 0.5)),
        delta_sph=DeltaSPH(delta=_pick(rng, (0.0, 0.1, float(rng.uniform(0.0, 0.3))))),
        pair_cache=_pick(rng, ("float32", "float64", "off")),
        skin=float(rng.uniform(0.0, 0.5)),
        cr=float(_pick(rng, (0.0, 1.0, rng.uniform()))),
        cf=float(_pick(rng, (0.0, 1.0, rng.uniform()))),
        radius=_pick(rng, (None, float(spacing * rng.uniform(0.2, 0.5)))),
    )
    if wall_model != "collisions":
        planes = ()  # an inclined plane that cuts the tank is refused with the wall integrals
        opts["wall_model"] = wall_model
        opts["kernel_correction"] = "off"  # the wall integrals already complete the support (refused with it)
    # combinations the case validation refuses (each has its own message, tests/test_case_fuzz.py)
    if opts["formulation"] == "modified":
        opts["artificial_pressure"] = ArtificialPressure(enabled=False)
        gravity = (0.0, 0.0, -9.81)
    elif opts["kernel_correction"] == "off":
        opts["pressure_gradient"] = "symmetric"
    tank = Tank(size=size, origin=tuple(float(v) for v in origin), open_top=bool(rng.uniform() < 0.3))
    case = Case(name=name, tank=tank, fluid=fluid, obstacles=obstacles, planes=planes,
                physics=Physics(gravity=gravity), solver=Solver(dt=1.0, t_end=1.0, **opts))
    dt = float(rng.uniform(0.3, 1.0)) * derived_constants(case).dt_limit
    solver = case.solver.model_copy(update=dict(dt=dt, t_end=STEPS * dt))
    return case.model_copy(update=dict(solver=solver))


def _describe(case: Case) -> str:
    s = case.solver
    return (f"{len(case.fluid)} block(s), plane: {bool(case.planes)}, open top: {case.tank.open_top}, "
            f"{s.kernel}, {s.integrator}, {s.formulation}/{s.pressure_gradient}, correction {s.kernel_correction}, "
            f"CR {s.cr:.3g}, CF {s.cf:.3g}, dt {s.dt:.3g} s")


def _outside(sim) -> np.ndarray:
    """Internal indices of the centres closer than r to a wall or inside an expanded obstacle, beyond
    the round-off tolerance."""
    st, radius = sim.state, sim.const.radius
    scale = radius + np.abs(st.pos).sum(axis=1).max() + np.abs(st.vel).sum(axis=1).max() * sim.dt
    return clearance_violations(st.pos, radius, sim.planes, sim.boxes, tol=TOL_FACTOR * DIST_RTOL * scale)


def _run_case(k: int) -> tuple[str, int, int, str]:
    """STEPS steps of random case k, checking after every step that the particles stay (same count,
    same ids) and that no centre is outside. Returns (description, particles, wall collisions, how it
    ended: "" for all STEPS steps, else the clean error)."""
    rng = np.random.default_rng([_SEED, k])
    case = random_case(rng, f"random-{k}")
    tag = f"RBCSPH_TEST_SEED={_SEED}, case {k} ({_describe(case)})"
    rbcsph.validate_case(case)  # valid by construction: a refusal here is a bug of the generator or of it
    sim = rbcsph.Simulation.from_case(case)
    if rng.uniform() < 0.6:  # the fluid thrown as a whole (and a little stirred) at the walls: the modified
        # form keeps water at rest exactly, and a column collapsing under gravity reaches few walls
        sim.state.vel[:] = rng.normal(0.0, 0.3, size=3) + rng.normal(0.0, 0.02, size=sim.state.vel.shape)
    n0 = sim.state.n
    ids0 = np.sort(sim.state.ids)
    assert len(_outside(sim)) == 0, f"{tag}: a centre starts outside"
    hits = 0
    try:
        for step in range(1, STEPS + 1):
            sim.step()
            st = sim.state
            hits += int(np.count_nonzero(st.ncoll))
            assert st.n == n0, f"{tag}: step {step}: {st.n} particles, started with {n0}"
            np.testing.assert_array_equal(np.sort(st.ids), ids0, err_msg=f"{tag}: step {step}: ids changed")
            bad = _outside(sim)
            assert len(bad) == 0, (f"{tag}: step {step}: {len(bad)} centre(s) outside the domain, first "
                                   f"particle {st.ids[bad[0]]} at {st.pos[bad[0]].tolist()}")
    except RbcsphError as err:  # a clean stop: a one-line message for the user
        message = str(err)
        assert message and "\n" not in message, f"{tag}: not a one-line message: {message!r}"
        return tag, n0, hits, f"{type(err).__name__} at step {sim.step_count}: {message}"
    return tag, n0, hits, ""


def test_random_cases_keep_every_particle_inside(record_property):
    """CASES random cases of STEPS steps: in each, after every step, the particle count and ids are those
    of t = 0 and no centre is closer than r to a wall or inside an obstacle expanded by r; or the run
    stops with a clean RbcsphError. At least 3/8 of the cases must run all their steps, so that a clean
    error is not a way out (an engine that left centres behind the walls would stop nearly every case
    with a CollisionError: with the position reflection switched off, 7 of 32 ran). Measured over 30
    seeds: 19 to 28 of 32 run all their steps (mean 23, standard deviation 2.3: the bound of 12 is nearly
    5 of them below); the others blow up (SimulationError), most of them with the kernel-gradient
    correction on (half of those cases, against 1 % without it)."""
    record_property("seed", _SEED)
    print(f"\nRBCSPH_TEST_SEED={_SEED}")
    completed = particles = collisions = 0
    for k in range(CASES):
        tag, n, hits, stop = _run_case(k)
        print(f"{tag}: {n} particles, {hits} wall collisions, " + (stop if stop else f"{STEPS} steps"))
        completed += not stop
        particles += n
        collisions += hits
    print(f"{completed} of {CASES} cases ran {STEPS} steps; {particles} particles, {collisions} wall collisions")
    assert completed >= 3 * CASES // 8, f"RBCSPH_TEST_SEED={_SEED}: only {completed} of {CASES} cases ran {STEPS} steps"


def test_random_case_step_beyond_pass_bound_names_the_particle():
    """A particle sent through 10^3 tank lengths in one step (CR = 1, CF = 0, so no bounce shortens it)
    needs more collision passes than solver.max_collision_passes allows: the step stops with a
    CollisionError naming the step and the first particle (internal order) that reached the bound, by
    its id; the victim is one of those (its neighbours may be thrown too, by the forces of that step)."""
    rng = np.random.default_rng([_SEED, 10_000])
    case = random_case(rng, "pass-bound")
    # (constant h: with variable h, the divergence of such a velocity can drive h below zero within the
    # step, and the neighbour search refuses it before the drift is reached)
    solver = case.solver.model_copy(update=dict(cr=1.0, cf=0.0, variable_h=False))
    case = case.model_copy(update=dict(solver=solver))
    sim = rbcsph.Simulation.from_case(case)
    victim = int(rng.integers(sim.state.n))
    victim_id = int(sim.state.ids[victim])
    direction = rng.normal(size=3)
    sim.state.vel[victim] = 1e3 * max(case.tank.size) / sim.dt * direction / np.linalg.norm(direction)
    with pytest.raises(CollisionError) as info:
        sim.step()
    message = str(info.value)
    print(message)
    bad = np.flatnonzero(sim.state.ncoll < 0)  # (internal order: the step may re-sort the particles)
    assert victim_id in sim.state.ids[bad], f"RBCSPH_TEST_SEED={_SEED}: particle {victim_id} did not reach the bound"
    assert f"particle {sim.state.ids[bad[0]]} needed more than {case.solver.max_collision_passes} " \
        f"collision passes in step 1" in message, f"RBCSPH_TEST_SEED={_SEED}: {message}"
    assert "\n" not in message
