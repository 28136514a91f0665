"""The force budget (rbcsph.diagnostics.budget) against the rate loop and the collision engine.

Theory checked:

- the budget's SPH columns are the terms of the momentum equation, each the rate loop with that term alone
  switched on, so for every particle they sum to the acceleration of the rate loop (Simulation.rates, to
  round-off), in the standard
  form (symmetric; difference with the kernel-gradient correction at the walls) and in the modified form
  (symmetric and difference), on a small column in a tank whose walls cut the supports;
- the pressure split: pressure_own = -(P_a/rho_a^2) sum_b m_b gradW_ab, which vanishes for a free-surface
  particle (P = 0) and, for the layer touching a wall in the symmetric form with P > 0, points into the wall;
- the collision column is the velocity change of the collision engine over the drift, / dt: a particle
  driven into a wall with CR = 1, CF = 0 reverses its normal velocity, so the column is -2 v_n n / dt,
  and inside a run of the Euler step it equals the velocity change the solver's own drift made, bit for bit.
"""

import numpy as np
import pytest

from rbcsph.diagnostics.budget import (COLLISIONS, N_SPH_TERMS, PRESSURE_OWN, TERMS, back_wall_layer, box_selection,
                           force_budget)
from rbcsph.config.models import Case, FluidBlock, Solver, Tank
from rbcsph.solver.simulation import Simulation

pytestmark = pytest.mark.usefixtures("one_thread")


def column(**solver) -> Case:
    """A small dam break: a 0.1 x 0.1 x 0.2 m column (spacing 0.02, 250 particles) in a 0.4 x 0.1 x 0.3 tank."""
    opts = dict(dt=2e-4, t_end=1.0, recipe="paper")  # the options below add to the paper's walls
    opts.update(solver)
    return Case(name="column", kind="dam-break", tank=Tank(size=(0.4, 0.1, 0.3)),
                fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(0.1, 0.1, 0.2), spacing=0.02),),
                solver=Solver(**opts))


def rates_acceleration(sim):
    """The rate loop's acceleration at the present state (Simulation.rates: no pair cache), id order."""
    return sim.rates().acceleration


@pytest.mark.parametrize("options", [
    dict(formulation="standard"),
    dict(formulation="standard", pressure_gradient="difference", kernel_correction="walls"),
    dict(formulation="modified"),
    dict(formulation="modified", pressure_gradient="difference"),
    dict(formulation="standard", wall_model="boundary-integral"),
    dict(formulation="modified", wall_model="boundary-integral"),
    dict(formulation="standard", wall_model="boundary-integral", kernel_correction="free-surface"),
    dict(formulation="standard", kernel_correction="free-surface"),
])
def test_terms_sum_to_the_rate_loop(options):
    """Sum of the SPH columns = compute_rates' acceleration for every particle, to round-off (1e-10 of
    the largest term), after 40 steps of a collapsing column (moving, with AV and walls)."""
    sim = Simulation.from_case(column(**options))
    for _ in range(40):
        sim.step()
    rng = np.random.default_rng(1)
    sim.state.vel += rng.normal(0.0, 0.05, sim.state.vel.shape)  # approaching pairs everywhere: AV on
    budget = force_budget(sim, per_particle=True)
    acc = rates_acceleration(sim)
    per = budget.per_particle  # rows in id order (selection None = all ids)
    total = per[:, :N_SPH_TERMS].sum(axis=1)
    scale = np.abs(per).max()
    err = np.abs(total - acc).max()
    print(f"{options}: largest term {scale:.3g} m/s^2, largest |sum - rates| {err:.3g}")
    assert err <= 1e-10 * scale
    used = np.abs(per).max(axis=(0, 2))
    names = dict(zip(TERMS, used))
    assert (names["wall_pressure"] > 0) == (options.get("wall_model") == "boundary-integral")
    assert names["pressure_own"] > 0 and names["pressure_neighbours"] > 0 and names["artificial_viscosity"] > 0
    if options["formulation"] == "standard":
        assert names["gravity"] == pytest.approx(9.81) and names["artificial_pressure"] > 0
    else:
        assert names["gravity"] == 0.0 and names["artificial_pressure"] == 0.0


def test_own_pressure_at_a_wall_points_into_it():
    """t = 0, symmetric standard form: the back-wall layer's own-pressure part points into the wall (-x)
    where its pressure is positive; free-surface particles (P = 0) have none."""
    sim = Simulation.from_case(column())
    ids = back_wall_layer(sim)
    assert len(ids) == 50
    budget = force_budget(sim, ids, per_particle=True)
    own = budget.per_particle[:, PRESSURE_OWN]
    marked = sim.state.p_fixed[np.argsort(sim.state.ids)][ids] == 1
    assert np.all(own[marked] == 0.0)
    assert np.all(own[~marked, 0] < 0.0)
    second = force_budget(sim, back_wall_layer(sim, 2))
    assert second.term("pressure_own")[0] > 0.5 * budget.term("pressure_own")[0]  # smaller cut, smaller push
    assert set(box_selection(sim, (0.0, 0.0, 0.0), (0.02, 0.1, 0.3))) == set(ids)


def test_collision_column_is_the_velocity_change_at_a_wall():
    """One particle moving at -1 m/s into the back wall x = 0, one spacing dt from its contact plane:
    with CR = 1, CF = 0 the drift turns vx to +1 m/s, so the column is +2 / dt in x and 0 elsewhere;
    a particle in the middle gets none."""
    sim = Simulation.from_case(column(artificial_viscosity={"alpha": 0.0}))
    st = sim.state
    ids = np.array([0, 124])  # 0: corner particle at x = 0.01 (radius 0.01: on its contact plane)
    inside = np.argsort(st.ids)[ids]
    st.vel[:] = 0.0
    st.vel[inside[0]] = (-1.0, 0.0, 0.0)
    budget = force_budget(sim, ids, per_particle=True, acc=np.zeros_like(st.vel))
    col = budget.per_particle[:, COLLISIONS]
    np.testing.assert_allclose(col[0], (2.0 / sim.dt, 0.0, 0.0), rtol=1e-12)
    np.testing.assert_array_equal(col[1], 0.0)


def test_collision_column_equals_the_drift_in_a_run():
    """Inside an Euler step (observer after the forces), the collision column of every particle is the
    velocity change the solver's drift then makes, bit for bit."""
    sim = Simulation.from_case(column())
    seen = {}

    def observe(s, vel, rho, h):
        if s.step_count == 30:
            b = force_budget(s, per_particle=True, vel=vel, rho=rho, h=h, acc=s.state.acc)
            seen["kicked"] = (s.state.vel + s.dt * s.state.acc)[np.argsort(s.state.ids)]
            seen["col"] = b.per_particle[:, COLLISIONS]

    sim.force_observers.append(observe)
    for _ in range(31):
        sim.step()
    after = sim.state.vel[np.argsort(sim.state.ids)]
    drift = (after - seen["kicked"]) / sim.dt
    assert np.abs(drift).max() > 0  # some particles hit a wall in that step
    np.testing.assert_array_equal(seen["col"], drift)


def test_cli_writes_the_budget(tmp_path):
    """``rbcsph budget`` on the dam break at 22.8 mm (500 particles) for 0.01 s, with the Euler step and its
    float32 pair cache at the fixed dt (the windows are 50 steps each): budget.csv holds every term of both
    selections at the two sample times, sph_sum equals the solver's acceleration (up to its float32 pair
    cache), total is the sum of the terms; selection.csv and budget.png are written; a bad selection is a
    one-line error."""
    import csv

    from typer.testing import CliRunner

    from rbcsph.cli.main import app

    out = tmp_path / "budget"
    result = CliRunner().invoke(app, ["budget", "dam-break", "--spacing", "0.0228", "--t-end", "0.01",
                                      "--every", "0.005", "--select", "back-wall-layer", "--select-box", "0",
                                      "0", "0.1", "0.0228", "0.228", "0.228", "--out", str(out), "--quiet",
                                      "--threads", "1", "--set", "solver.integrator=euler", "--set",
                                      "solver.time_step=fixed"])
    assert result.exit_code == 0, result.output
    rows = list(csv.DictReader(line for line in open(out / "budget.csv") if not line.startswith("#")))
    times = sorted({float(r["t"]) for r in rows})  # window means: steps 0-49 and 50-99
    assert times == pytest.approx([24.5e-4, 74.5e-4])
    assert {r["selection"] for r in rows} == {"back-wall-layer", "box"}
    assert [r["term"] for r in rows[:len(TERMS) + 3]] == [*TERMS, "sph_sum", "solver_acceleration", "total"]
    t0, t1 = sorted({r["t"] for r in rows}, key=float)
    by = {(r["t"], r["selection"], r["term"]): np.array([float(r[k]) for k in ("ax", "ay", "az")]) for r in rows}
    for sel in ("back-wall-layer", "box"):
        np.testing.assert_allclose(by[t1, sel, "sph_sum"], by[t1, sel, "solver_acceleration"],
                                   rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(sum(by[t1, sel, t] for t in TERMS), by[t1, sel, "total"], atol=1e-9)
    assert by[t0, "back-wall-layer", "pressure_own"][0] < 0  # into the wall at t = 0
    sel_rows = list(csv.DictReader(line for line in open(out / "selection.csv") if not line.startswith("#")))
    assert sel_rows[0]["particles"] == "100" and float(sel_rows[0]["x"]) == pytest.approx(0.0114, abs=1e-5)
    assert (out / "budget.png").stat().st_size > 10_000
    bad = CliRunner().invoke(app, ["budget", "dam-break", "--select", "front-layer", "--out", str(out)])
    assert bad.exit_code == 2 and "error: selection 'front-layer'" in bad.output


def test_a_recorded_run_is_the_same_run():
    """A run with a budget recorder (windows of 10 steps, across the re-sort at step 100) ends bit for bit
    where the same run without one ends; the recorder's sph_sum equals the solver's acceleration (float32
    pair cache: 1e-5 relative); over a window, the mean of the total (SPH terms + collisions) times the
    window's length is the change of the selection's mean velocity (Euler: v_n+1 = v_n + dt (a + coll))."""
    from rbcsph.diagnostics.budget_recorder import BudgetRecorder, resolve_selection

    plain = Simulation.from_case(column())
    plain.run(t_end=120 * plain.dt)
    sim = Simulation.from_case(column())
    wall = resolve_selection(sim, "back-wall-layer")
    rec = BudgetRecorder({"wall": wall, "all": resolve_selection(sim, "all")}, every=10).attach(sim)
    sim.run(t_end=110 * sim.dt)
    v110 = sim.fields()["velocity"][wall].mean(axis=0)
    sim.run(t_end=120 * sim.dt)
    for key in ("position", "velocity", "density", "smoothing_length"):
        np.testing.assert_array_equal(sim.fields()[key], plain.fields()[key])
    record = rec.record()
    assert len(record.t) == 12 and record.t[-1] == pytest.approx(114.5 * sim.dt)
    v120 = sim.fields()["velocity"][wall].mean(axis=0)
    np.testing.assert_allclose(record.term("wall", "total")[-1] * 10 * sim.dt, v120 - v110, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(record.term("all", "sph_sum"), record.term("all", "solver_acceleration"),
                               rtol=1e-5, atol=1e-4)


def test_record_reads_back(tmp_path):
    """BudgetRecord.write then .read gives the same arrays (floats written with repr)."""
    from rbcsph.diagnostics.budget_recorder import BudgetRecord, BudgetRecorder, resolve_selection

    sim = Simulation.from_case(column())
    rec = BudgetRecorder({"wall": resolve_selection(sim, "back-wall-layer")}, every=5).attach(sim)
    sim.run(t_end=12 * sim.dt)
    record = rec.record()
    record.write(tmp_path)
    back = BudgetRecord.read(tmp_path)
    assert back.selections == record.selections and back.rows == record.rows and len(back.t) == 3
    np.testing.assert_array_equal(back.t, record.t)
    np.testing.assert_array_equal(back.mean, record.mean)
    np.testing.assert_array_equal(back.motion, record.motion)
