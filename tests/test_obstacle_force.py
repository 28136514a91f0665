"""The force on a moving box obstacle and the particles inside it (rbcsph.diagnostics.obstacle_force), and the towed-box
case's time series: momentum balance of one collision, the wall a collision is counted for, the counter."""

import numpy as np
import pytest

from rbcsph.walls import collisions as walls
from rbcsph.walls.collisions_moving import collide_moving_walls
from rbcsph.config.case_files import load_case
from rbcsph.cases.analysis import GenericAnalysis
from rbcsph.config.models import with_spacing
from rbcsph.diagnostics.obstacle_force import ObstacleForce, collision_impulse, inside_counts
from rbcsph.validation.towed_box import drag_from_series, tow_parameters

BOX0 = np.array([[0.4, 0.4, 0.4, 0.6, 0.6, 0.6]])
PLANES = walls.tank_planes(1.0, 1.0, 1.0)


def _step(pos, vel, shift, dt=0.01, radius=0.01, cr=1.0):
    """One drift of particles (``pos``, ``vel``, mass 2) with BOX0 moving by ``shift``; returns what the
    observer needs."""
    pos, vel = np.array(pos, dtype=float), np.array(vel, dtype=float)
    before = vel.copy()
    boxes1 = BOX0 + np.concatenate([shift, shift])[None, :]
    ncoll = np.zeros(len(pos), dtype=np.int32)
    bad = collide_moving_walls(pos, vel, dt, radius, PLANES, PLANES, BOX0.copy(), boxes1, cr, 0.0, 64, ncoll)
    assert bad < 0
    mass = np.full(len(pos), 2.0)
    return mass, before, vel, pos, ncoll, boxes1


def test_one_collision_momentum_balance():
    """A box moving at W = 1 m/s along x meets a particle at rest: with CR = 1 the particle leaves at 2 W
    (its velocity relative to the box reversed); the box receives exactly the opposite momentum."""
    dt, w = 0.01, 1.0
    mass, before, after, pos, ncoll, boxes1 = _step([[0.6 + 0.01 + 0.005, 0.5, 0.5]], [[0.0, 0.0, 0.0]],
                                                    np.array([w * dt, 0.0, 0.0]), dt=dt)
    assert ncoll[0] == 1
    assert after[0] == pytest.approx([2 * w, 0.0, 0.0])
    impulse = collision_impulse(mass, before, after, pos, ncoll, PLANES, boxes1)
    fluid = (mass[:, None] * (after - before)).sum(axis=0)
    assert impulse[0] == pytest.approx(fluid)            # the box gave the fluid all of its momentum change
    assert impulse[0] == pytest.approx([2.0 * 2 * w, 0.0, 0.0])
    assert pos[0, 0] >= boxes1[0, 3] + 0.01 - 1e-12       # and the centre is outside the moved box


def test_oblique_collision_with_restitution():
    """CR = 0.5, a particle moving into the box's -x face: only the normal component changes, by
    (1 + CR) (W - V).n; that is the box's impulse."""
    dt = 0.01
    v = np.array([[3.0, 0.7, -0.2]])
    mass, before, after, pos, ncoll, boxes1 = _step([[0.4 - 0.01 - 0.01, 0.5, 0.5]], v, np.zeros(3), dt=dt, cr=0.5)
    assert ncoll[0] == 1
    impulse = collision_impulse(mass, before, after, pos, ncoll, PLANES, boxes1)
    assert impulse[0] == pytest.approx([2.0 * (1.5) * (0.0 - 3.0), 0.0, 0.0])


def test_collision_with_a_tank_wall_is_not_the_box():
    mass, before, after, pos, ncoll, boxes1 = _step([[0.5, 0.5, 0.015]], [[0.0, 0.0, -1.0]],
                                                    np.array([0.01, 0.0, 0.0]))
    assert ncoll[0] == 1 and after[0, 2] == pytest.approx(1.0)
    assert np.all(collision_impulse(mass, before, after, pos, ncoll, PLANES, boxes1) == 0.0)


def test_inside_counter():
    boxes = BOX0
    pts = np.array([[0.5, 0.5, 0.5],          # inside
                    [0.605, 0.5, 0.5],        # outside, closer than the radius 0.01
                    [0.62, 0.5, 0.5],         # clear
                    [0.6, 0.5, 0.5]])         # on the face: not strictly inside, but closer than r
    inside, close = inside_counts(pts, boxes, 0.01)
    assert inside.tolist() == [1] and close.tolist() == [3]
    assert inside_counts(pts[2:3], boxes, 0.01)[0].tolist() == [0]


def test_towed_box_run_counts_every_step_and_writes_the_force():
    """A short run of the built-in towed-box at 30 mm: the time series has the force columns, no centre is
    ever inside the box; a centre planted inside it is counted."""
    from rbcsph.solver.simulation import Simulation

    case = with_spacing(load_case("towed-box"), 0.03)
    case = case.model_copy(update={"solver": case.solver.model_copy(update={"dt": 6e-4})})
    analysis = GenericAnalysis(case)
    assert {"obstacle0_fx", "obstacle0_inside", "obstacle0_closer_than_radius"} <= set(analysis.columns())
    sim = Simulation.from_case(case)
    rows = [analysis.sample(sim)]
    for _ in range(3):
        for _ in range(10):
            sim.step()
        rows.append(analysis.sample(sim))
    assert analysis.obstacle_force.steps == 30
    assert all(r["obstacle0_inside"] == 0 for r in rows)
    assert np.isfinite(rows[-1]["obstacle0_fx"])
    checks = analysis.finish(sim, rows, "/tmp", figures=False)
    assert checks["max_particles_inside_obstacles"] == [0]
    # the counter can fail: a centre put inside the box after a drift
    observer = analysis.obstacle_force
    box = sim.boxes[0]
    sim.state.pos[0] = 0.5 * (box[:3] + box[3:])
    observer.before_drift(sim)
    observer.after_drift(sim)
    assert observer.row()["obstacle0_inside"] == 1 and observer.max_inside_run.tolist() == [1]


def test_drag_from_series():
    case = load_case("towed-box")
    tow = tow_parameters(case)
    assert tow["frontal_area_m2"] == pytest.approx(0.0036) and tow["speed_m_s"] == 0.5
    t = np.arange(0.0, 1.0001, 0.005)
    q = 0.5 * 1000.0 * 0.25 * 0.0036
    series = {"t": t, "obstacle0_fx": np.where(t > 0.3, -1.2 * q, 0.0), "obstacle0_fz": np.zeros_like(t),
              "obstacle0_inside": np.zeros_like(t)}
    d = drag_from_series(series, tow)
    assert d["ok"] and d["cd"] == pytest.approx(1.2) and d["max_inside_rows"] == 0


def test_obstacle_force_refuses_the_wall_integrals():
    from rbcsph.errors import InputError

    class _Sim:
        class case:
            class solver:
                wall_model = "boundary-integral"
    with pytest.raises(InputError, match="collisions"):
        ObstacleForce(1).attach(_Sim())
