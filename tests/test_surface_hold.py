"""The free-surface hold as the surface moves (``[solver.surface_hold]``, rbcsph.physics.free_surface).

Theory checked: the paper's rule (marked at t = 0, P = 0) is the default in both recipes; with "released"
a marked particle is let go, at its held pressure 0 (density rho0), once its renormalisation matrix
(completed by the walls) has lambda >= lambda_release, and nothing else changes; with "tracked" a free
particle with lambda < lambda_hold is held too; with pressure = "floor" a held particle's pressure is
max(P, 0) and its density is not stretched below rho0 (the tension limit at the surface is 0), while its
compression follows the continuity equation.
"""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from pydantic import ValidationError

from rbcsph.config.case_files import load_case
from rbcsph.config.models import Solver
from rbcsph.physics.eos import tait_pressure
from rbcsph.physics.free_surface import detect_free_surface, follow_surface, hold_surface_floor
from rbcsph.physics.modifiers import update_pressure
from rbcsph.solver.simulation import Simulation

RHO0, B, GAMMA = 1000.0, 1.0e5, 7.0


def test_paper_rule_by_default_and_checks():
    for recipe in ("rbcsph", "paper"):
        rule = Solver(recipe=recipe).surface_hold
        assert (rule.follow, rule.pressure) == ("marked", "zero")
    with pytest.raises(ValidationError, match="lambda_release"):
        Solver(surface_hold={"lambda_hold": 0.8, "lambda_release": 0.6})
    with pytest.raises(ValidationError, match="surface_hold.follow = \"released\" with solver.wall_model"):
        Solver(recipe="paper", surface_hold={"follow": "released"})
    with pytest.raises(ValidationError, match="detected_floor = true with solver.wall_model"):
        Solver(recipe="paper", surface_hold={"detected_floor": True})
    with pytest.raises(ValidationError, match="two rules for the held particles"):
        Solver(surface_hold={"follow": "tracked"}, shifting={"enabled": True, "surface": "detected"})


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 1.2), st.integers(0, 2)), min_size=1, max_size=40),
       st.floats(0.3, 0.6), st.floats(0.0, 0.35), st.booleans(), st.booleans())
def test_follow_surface(particles, lambda_hold, gap, marked_only, floored):
    lam = np.array([p[0] for p in particles])
    held = np.array([p[1] for p in particles], dtype=np.uint8)
    if not floored:
        held[held == 2] = 0  # the floored code exists only with detected_floor
    rho = np.full(len(lam), 1003.0)
    lambda_release = lambda_hold + gap
    before = held.copy()
    released, newly = follow_surface(held, lam, rho, marked_only, lambda_hold, lambda_release, RHO0, floored)
    go = (before == 1) & (lam >= lambda_release)
    come = (before != 1) & (lam < lambda_hold) & (not marked_only)
    expected = np.where(go, 0, np.where(come, 1, before))
    if floored:  # every particle neither held nor newly held: floored on the detected surface, else free
        rest = (before != 1) & ~come
        expected = np.where(rest, np.where(lam < lambda_hold, 2, 0), expected)
    np.testing.assert_array_equal(held, expected)
    assert (released, newly) == (go.sum(), come.sum())
    np.testing.assert_array_equal(rho, np.where(go, RHO0, 1003.0))  # released at the held pressure 0


def test_floor_pressure_and_density():
    rho = np.array([990.0, 1000.0, 1010.0, 990.0, 1010.0])
    held = np.array([1, 1, 1, 0, 0], dtype=np.uint8)
    p = np.empty(5)
    update_pressure(rho, held, RHO0, B, GAMMA, -np.inf, p, True)
    tait = [tait_pressure(r, RHO0, B, GAMMA) for r in rho]
    np.testing.assert_array_equal(p, [0.0, max(tait[1], 0.0), tait[2], tait[3], tait[4]])
    update_pressure(rho, held, RHO0, B, GAMMA, -np.inf, p)  # the paper's hold
    np.testing.assert_array_equal(p, [0.0, 0.0, 0.0, tait[3], tait[4]])
    drho = np.array([-5.0, -5.0, -5.0, -5.0, 5.0])
    dh = np.ones(5)
    hold_surface_floor(drho, dh, rho, held, RHO0)
    np.testing.assert_array_equal(drho, [0.0, 0.0, -5.0, -5.0, 5.0])  # held at or below rho0: not stretched
    np.testing.assert_array_equal(dh, [0.0, 0.0, 1.0, 1.0, 1.0])
    # detected_floor: the floored particles (code 2) get the floor whatever the held particles' rule
    floored = np.array([2, 2, 2, 1, 0], dtype=np.uint8)
    update_pressure(rho, floored, RHO0, B, GAMMA, -np.inf, p)
    np.testing.assert_array_equal(p, [0.0, max(tait[1], 0.0), tait[2], 0.0, tait[4]])
    drho = np.array([-5.0, -5.0, -5.0, -5.0, -5.0])
    hold_surface_floor(drho, np.ones(5), rho, floored, RHO0, 2)
    np.testing.assert_array_equal(drho, [0.0, 0.0, -5.0, -5.0, -5.0])


def _lambda(sim):
    st, nb = sim.state, sim.neighbours
    lam, _, _ = detect_free_surface(st.pos, st.mass, st.rho, st.h, nb.offsets, nb.indices, sim.const.kid,
                                    sim.const.support, sim.wall_terms(st.h, own=True), sim.planes, sim.boxes)
    return lam


def test_still_block_keeps_its_marked_surface():
    """A block at rest: the marked top layer has lambda below the release threshold (0.29-0.68 measured) and
    every other particle above it (0.87 and more), so "released" releases nothing and "tracked" holds no
    more than "marked" at the first detection (and detected_floor floors none)."""
    for follow, floored in (("released", "false"), ("tracked", "false"), ("marked", "true")):
        case = load_case("hydrostatic", [f"solver.surface_hold.follow={follow}", "fluid[0].spacing=0.1",
                                         f"solver.surface_hold.detected_floor={floored}"])
        sim = Simulation.from_case(case)
        marked = sim.state.p_fixed[np.argsort(sim.state.ids)]
        sim.step()
        np.testing.assert_array_equal(sim.state.p_fixed[np.argsort(sim.state.ids)], marked)
        assert marked.sum() == 100


@pytest.mark.parametrize("integrator", ["euler", "symplectic"])
def test_released_in_a_step(integrator):
    """The stage in a dam break (both integrators): a released particle is never held again; at a detection
    the held particles with lambda >= lambda_release (at that detection's positions) are released, at
    density rho0, and the others keep their state."""
    case = load_case("dam-break", ["fluid[0].spacing=0.0228", "solver.surface_hold.follow=released",
                                   "solver.surface_hold.every=1", f"solver.integrator={integrator}"])
    sim = Simulation.from_case(case)
    release = case.solver.surface_hold.lambda_release
    sim._refresh_neighbours()
    inside = np.flatnonzero(_lambda(sim) > 0.95)[:5]
    sim.state.p_fixed[inside] = 1  # held inside the bulk: released at the first detection
    inside_ids = sim.state.ids[inside]
    ever_free = sim.state.p_fixed[np.argsort(sim.state.ids)] == 0
    sim.step()
    assert not np.any(sim.state.p_fixed[np.isin(sim.state.ids, inside_ids)])
    for _ in range(20):
        sim.step()
        now = sim.state.p_fixed[np.argsort(sim.state.ids)]
        assert not np.any(now[ever_free])
        ever_free |= now == 0
        sim._refresh_neighbours()
        before, lam = sim.state.p_fixed.copy(), _lambda(sim)
        sim._follow_surface()
        go = (before == 1) & (lam >= release)
        np.testing.assert_array_equal(sim.state.p_fixed, np.where(go, 0, before))
        assert np.all(sim.state.rho[go] == case.physics.rho0)


def test_probe_above_the_water_reads_the_air():
    """The hydrostatic probe rule carries a particle's pressure to the point by its weight; above the
    particle's own hydrostatic surface (P_b + rho g.(x - x_b) < 0 with P_b >= 0) it reads the air, 0, not a
    tension: a probe just above still water reads 0, one below the top still reads the hydrostatic value,
    and a particle in tension keeps its own (negative) pressure."""
    from rbcsph.diagnostics.probes import pressure_at
    dx, g, rho0 = 0.1, 9.81, 1000.0
    idx = np.stack(np.meshgrid(*[np.arange(6)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    pos = dx * (idx + 0.5)
    top = pos[:, 2].max()
    p = rho0 * g * (top - pos[:, 2])
    vol = np.full(len(pos), dx ** 3)
    h = np.full(len(pos), 1.2 * dx)
    rho = np.full(len(pos), rho0)
    above = pressure_at([0.3, 0.3, top + 0.5 * dx], pos, p, vol, h, "cubic", density=rho, gravity=[0, 0, -g])
    assert above == 0.0
    inside = pressure_at([0.3, 0.3, 0.25], pos, p, vol, h, "cubic", density=rho, gravity=[0, 0, -g])
    assert inside == pytest.approx(rho0 * g * (top - 0.25), rel=1e-9)
    tension = pressure_at([0.3, 0.3, top + 0.5 * dx], pos, p - 5000.0, vol, h, "cubic", density=rho,
                          gravity=[0, 0, -g])
    assert -5000.0 <= tension < -4000.0  # the particles' own tension (the top layers' -5000 Pa), not more
