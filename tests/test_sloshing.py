"""Sloshing (issue 17): the initial free-surface elevation, probes and views in the tank's frame, and the
linear theory and signal tools of rbcsph.validation.sloshing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rbcsph.config.case_files import case_from_dict, load_case
from rbcsph.errors import InputError


def _tank(surface=None, **solver):
    block = {"lo": [0.0, 0.0, 0.0], "hi": [0.6, 0.06, 0.3], "spacing": 0.03}
    if surface is not None:
        block["surface"] = surface
    return {"name": "t", "tank": {"size": [0.6, 0.06, 0.45], "open_top": True}, "fluid": [block],
            "solver": {"dt": 2e-4, "t_end": 0.01, **solver}}


# --------------------------------------------------------------------------------------------------
# [fluid.surface]
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("surface, message", [
    ({"kind": "cosine", "amplitude": 0.01, "slope": 0.1}, "slope = 0.1 is not used by kind = 'cosine'"),
    ({"kind": "slope", "slope": 0.05, "amplitude": 0.01}, "amplitude = 0.01 is not used by kind = 'slope'"),
    ({"kind": "cosine", "amplitude": 0.1}, "elevation reaches 0.1 m, more than 0.25 of the block's depth"),
    ({"kind": "slope", "slope": 0.3}, "elevation reaches 0.09 m"),
    ({"kind": "cosine", "amplitude": 0.05, "mode": 2}, "slope reaches 0.5236"),
    ({"kind": "wave"}, "kind"),
])
def test_surface_bad_keys_are_refused_in_one_line(surface, message):
    with pytest.raises(InputError, match=message) as err:
        case_from_dict(_tank(surface))
    assert "\n" not in str(err.value) and str(err.value).startswith("fluid[0]") and "surface" in str(err.value)


def test_surface_refused_with_the_modified_form_and_above_the_tank():
    with pytest.raises(InputError, match='surface with solver.formulation = "modified"'):
        case_from_dict(_tank({"kind": "cosine", "amplitude": 0.01}, formulation="modified"))
    data = _tank({"kind": "cosine", "amplitude": 0.04})
    data["tank"]["size"][2] = 0.32
    with pytest.raises(InputError, match="surface reaches z = 0.34 m, above the tank's top z = 0.32 m"):
        case_from_dict(data)


@pytest.mark.parametrize("surface", [{"kind": "cosine", "amplitude": 0.02},
                                     {"kind": "cosine", "amplitude": -0.01, "mode": 3},
                                     {"kind": "slope", "slope": 0.1},
                                     {"kind": "slope", "slope": -0.1, "axis": "y"}])
def test_surface_lattice_and_hydrostatic_start(surface):
    """Each column is stretched to its surface: the bottom centre dx/2 above the floor, the top one dx/2 below
    the surface; the columns hold the block's volume; the initial pressure is rho0 g (top - z) with the live
    surface of the recipe (nothing held), and with the surface held (free_surface_zero_pressure = true) the
    marked free surface is the top layer and the pressure rho0 g (top - dx/2 - z) (the top layer at P = 0)."""
    from rbcsph.physics.eos import tait_pressure
    from rbcsph.solver.setup import block_lattice, surface_elevation
    from rbcsph.solver.simulation import Simulation

    case = case_from_dict(_tank(surface))
    block = case.fluid[0]
    dx = block.spacing
    pos, tops, volumes = block_lattice(block)
    k = "xy".index(block.surface.axis)
    expected_top = 0.3 + surface_elevation(block.surface, block.lo[k], block.hi[k], pos[:, k])
    np.testing.assert_allclose(tops, expected_top, rtol=0, atol=1e-15)
    columns = {}
    for a, (x, y, z) in enumerate(pos):
        columns.setdefault((round(x, 9), round(y, 9)), []).append(a)
    for rows in columns.values():
        z = np.sort(pos[rows, 2])
        assert z[0] == pytest.approx(dx / 2, abs=1e-12)
        assert z[-1] == pytest.approx(tops[rows[0]] - dx / 2, abs=1e-12)
        assert np.allclose(np.diff(z), np.diff(z)[0], atol=1e-12)
    assert volumes.sum() == pytest.approx(0.6 * 0.06 * 0.3, rel=1e-12)
    sim = Simulation.from_case(case)
    st = sim.state
    assert np.allclose(st.mass, 1000.0 * volumes)
    assert not case.solver.free_surface_zero_pressure and not st.p_fixed.any()
    p = tait_pressure(st.rho, 1000.0, sim.const.b, case.solver.gamma)
    np.testing.assert_allclose(p, 1000.0 * 9.81 * (tops - st.pos[:, 2]), atol=1e-6 * 1000 * 9.81 * 0.3)
    held = case_from_dict(_tank(surface, free_surface_zero_pressure=True, kernel_correction="free-surface"))
    sim = Simulation.from_case(held)
    st = sim.state
    top_layer = np.isclose(st.pos[:, 2], tops - dx / 2, atol=1e-12)
    assert np.array_equal(st.p_fixed.astype(bool), top_layer)
    p = tait_pressure(st.rho, 1000.0, sim.const.b, held.solver.gamma)
    np.testing.assert_allclose(p, 1000.0 * 9.81 * (tops - dx / 2 - st.pos[:, 2]), atol=1e-6 * 1000 * 9.81 * 0.3)


def test_flat_block_unchanged():
    """Without a surface the lattice, masses and density are those of before (the paper's cases bit for bit)."""
    from rbcsph.solver.setup import block_lattice

    case = load_case("dam-break")
    pos, tops, volumes = block_lattice(case.fluid[0])
    assert volumes is None and np.all(tops == case.fluid[0].hi[2])


# --------------------------------------------------------------------------------------------------
# Probes and views in the tank's frame
# --------------------------------------------------------------------------------------------------
def _probe_case(motion, frame="tank"):
    # the fixed step: the time of a state is step x dt, which _displaced sets
    data = _tank({"kind": "cosine", "amplitude": 0.02}, wall_model="collisions", time_step="fixed")
    data["tank"]["motion"] = motion
    data["probes"] = {"frame": frame, "gauges": [{"name": "h_l", "x": 0.1, "y": 0.03},
                                                  {"name": "h_r", "x": 0.5, "y": 0.03}],
                      "pressure": [{"name": "p_floor", "point": [0.3, 0.03, 0.0]},
                                   {"name": "p_wall", "point": [0.0, 0.03, 0.1]}]}
    return case_from_dict(data)


def _displaced(case, t):
    """A simulation of ``case`` at time ``t`` whose particles are those of t = 0 carried rigidly with the
    tank (the state of the tank at rest, seen in the moving tank)."""
    from rbcsph.solver.simulation import Simulation

    sim = Simulation.from_case(case)
    sim.step_count = int(round(t / case.solver.dt))
    pose = sim.wall_motion.tank_pose(sim.time)
    sim.state.pos[:] = pose.place(sim.state.pos)
    sim.planes, sim.boxes = sim.wall_motion.walls_at(sim.time)
    return sim


@pytest.mark.parametrize("rule", ["fluid-fraction", "column"])
def test_probe_in_a_translating_tank_reads_as_at_rest(rule):
    from rbcsph.diagnostics.probes import ProbeSampler
    from rbcsph.solver.simulation import Simulation

    moving = _probe_case({"kind": "linear", "velocity": [0.3, 0.1, 0.0]})
    moving = moving.model_copy(update={"probes": moving.probes.model_copy(update={"gauge_rule": rule})})
    rest = moving.model_copy(update={"tank": moving.tank.model_copy(update={"motion": None})})
    still = Simulation.from_case(rest)
    sim = _displaced(moving, 0.5)  # the tank has moved 0.15 m along x
    row_rest = ProbeSampler(rest).sample(still)
    row_moving = ProbeSampler(moving).sample(sim)
    for name in ("h_l", "h_r", "p_floor", "p_wall"):
        assert math.isfinite(row_rest[name])
        assert row_moving[name] == pytest.approx(row_rest[name], rel=1e-9, abs=1e-9), name
    lab = moving.model_copy(update={"probes": moving.probes.model_copy(update={"frame": "lab"})})
    row_lab = ProbeSampler(lab).sample(sim)  # the lab point x = 0.1 is now 0.05 m outside the tank
    assert math.isnan(row_lab["h_l"]) and row_lab["h_r"] != pytest.approx(row_rest["h_r"], abs=1e-4)


def test_probe_in_a_rotated_tank_reads_as_at_rest():
    """A turned tank: the gauges' lines turn with it (the particles carried rigidly read the same heights)."""
    from rbcsph.diagnostics.probes import ProbeSampler
    from rbcsph.solver.simulation import Simulation

    moving = _probe_case({"kind": "sine", "angle_amplitude": 5.0, "period": 2.0, "centre": [0.3, 0.03, 0.0]})
    rest = moving.model_copy(update={"tank": moving.tank.model_copy(update={"motion": None})})
    sim = _displaced(moving, 0.5)  # at a quarter period: turned by 5 degrees
    assert sim.wall_motion.tank_pose(sim.time).rotation[0, 2] == pytest.approx(math.sin(math.radians(5.0)))
    row_rest = ProbeSampler(rest).sample(Simulation.from_case(rest))
    row = ProbeSampler(moving).sample(sim)
    for name in ("h_l", "h_r"):
        assert row[name] == pytest.approx(row_rest[name], abs=1e-9), name


def test_effective_gravity_in_an_accelerating_tank():
    from rbcsph.walls.motion import motion_from_config
    from rbcsph.diagnostics.probes import effective_gravity

    case = _probe_case({"kind": "sine", "amplitude": [0.01, 0.0, 0.0], "period": 1.0})
    pose = motion_from_config(case.tank.motion, "tank.motion").pose(0.25)  # at the largest displacement
    a = -0.01 * (2 * math.pi) ** 2
    np.testing.assert_allclose(effective_gravity(pose, [0.0, 0.0, -9.81], [0.3, 0.03, 0.1]), [-a, 0.0, -9.81],
                               atol=1e-12)


def test_views_in_either_frame():
    from rbcsph.analysis.views import view_frames
    from rbcsph.walls.motion import motion_from_config

    case = _probe_case({"kind": "linear", "velocity": [0.2, 0.0, 0.0]})
    pos0 = np.array([[0.1, 0.03, 0.1], [0.5, 0.03, 0.2]])
    shift = np.array([0.2, 0.0, 0.0])
    frames = [(1.0, pos0 + shift, np.tile([0.2, 0.0, 0.05], (2, 1)))]
    (t, pos, speed, outline), = view_frames(case, frames, "tank")
    np.testing.assert_allclose(pos, pos0, atol=1e-12)
    np.testing.assert_allclose(speed, 0.05, atol=1e-12)  # relative to the tank
    assert outline[:, 0].min() == 0.0 and outline[:, 0].max() == 0.6
    (t, pos, speed, outline), = view_frames(case, frames, "lab")
    np.testing.assert_allclose(pos, pos0 + shift)
    assert outline[:, 0].min() == pytest.approx(0.2) and outline[:, 0].max() == pytest.approx(0.8)
    assert motion_from_config(case.tank.motion, "m") is not None


def test_draw_case_views_writes_the_figures(tmp_path):
    from rbcsph.analysis.views import animate, plot_views, view_frames

    case = _probe_case({"kind": "linear", "velocity": [0.2, 0.0, 0.0]}, frame="tank")
    rng = np.random.default_rng(1)
    raw = [(t, rng.uniform([0, 0, 0], [0.6, 0.06, 0.3], (50, 3)) + [0.2 * t, 0, 0], rng.normal(size=(50, 3)))
           for t in (0.0, 0.1, 0.2)]
    for frame in ("tank", "lab"):
        frames = list(view_frames(case, raw, frame))
        assert plot_views(frames, tmp_path / f"{frame}.png", "t", 0.03, frame).stat().st_size > 0
        assert animate(frames, tmp_path / f"{frame}.gif", "t", 0.03, frame).stat().st_size > 0


# --------------------------------------------------------------------------------------------------
# Linear theory and signals
# --------------------------------------------------------------------------------------------------
def test_first_period_of_the_builtin_tank():
    from rbcsph.validation.sloshing import linear_period, tank_geometry

    geo = tank_geometry(load_case("sloshing-decay"))
    assert (geo["length"], geo["depth"]) == (0.6, 0.3)
    k = math.pi / 0.6
    assert linear_period(0.6, 0.3, 9.81) == pytest.approx(2 * math.pi / math.sqrt(9.81 * k * math.tanh(k * 0.3)))
    assert linear_period(0.6, 0.3, 9.81) == pytest.approx(0.91543, abs=1e-5)


def test_forced_theory_quasi_static_and_steady_limits():
    """A constant acceleration reached slowly tilts the surface to the plane -(a/g)(x - L/2); a damped sine
    forcing settles to the steady amplitude of the closed form."""
    from rbcsph.walls.motion import smooth_ramp
    from rbcsph.validation.sloshing import forced_elevation, natural_frequency, steady_amplitude

    L, d, g, a = 0.6, 0.3, 9.81, 0.5
    t = np.linspace(0.0, 40.0, 401)
    x = np.array([0.0, 0.15, 0.6])
    eta = forced_elevation(t, x, L, d, g, lambda s: a * smooth_ramp(s, 30.0)[0], zeta=0.05, modes=40)
    ns = np.arange(1, 80, 2)[:, None]
    series = np.sum(4 * L / (ns * math.pi) ** 2 * a / g * np.cos(ns * math.pi * x / L), axis=0)
    np.testing.assert_allclose(eta[-1], series, rtol=1e-4)
    np.testing.assert_allclose(eta[-1], -(a / g) * (x - L / 2), atol=0.006 * a / g * L)  # 40 modes of the plane
    w = 0.9 * natural_frequency(L, d, g)
    x0 = 0.002
    t = np.linspace(0.0, 60.0, 6001)
    eta = forced_elevation(t, 0.04, L, d, g, lambda s: -x0 * w * w * math.sin(w * s), zeta=0.02)
    tail = eta[t > 50.0]
    amp = 0.5 * (tail.max() - tail.min())
    ns = np.arange(1, 16, 2)
    wn = np.array([natural_frequency(L, d, g, n) for n in ns])
    damped = abs(np.sum(4 * L / (ns * math.pi) ** 2 * wn ** 2 / g * (-x0 * w * w) / (wn ** 2 - w * w + 2j * 0.02 * wn * w)
                        * np.cos(ns * math.pi * 0.04 / L)))
    assert amp == pytest.approx(damped, rel=2e-3)
    assert steady_amplitude(L, d, g, w, x0, 0.04) == pytest.approx(damped, rel=0.025)  # zeta lowers it 1.8 %


def test_fit_decay_recovers_a_damped_oscillation():
    from rbcsph.validation.sloshing import cycle_amplitudes, fit_decay

    t = np.arange(0.0, 4.0, 0.01)
    wn, zeta = 2 * math.pi / 0.9, 0.012
    y = 0.001 + 0.015 * np.exp(-zeta * wn * t) * np.cos(wn * math.sqrt(1 - zeta ** 2) * t + 0.3)
    y += 0.0003 * np.cos(3.3 * wn * t)  # a third mode
    fit = fit_decay(t, y, 0.95)
    assert fit["period_s"] == pytest.approx(0.9 / math.sqrt(1 - zeta ** 2), rel=1e-3)
    assert fit["zeta"] == pytest.approx(zeta, rel=0.05)
    assert fit["crossing_period_s"] == pytest.approx(0.9, rel=5e-3)
    assert fit["log_decrement"] == pytest.approx(2 * math.pi * zeta, rel=0.06)
    centres, amps = cycle_amplitudes(t, np.sin(2 * math.pi * t / 0.5) * 0.01, 0.5, 0.25)
    assert len(centres) == 7 and np.allclose(amps, 0.01, rtol=3e-3)


def test_the_centre_of_mass_reads_the_first_mode_of_the_initial_water():
    """The built-in decay's particles at t = 0 (each column stretched to eta = A cos(pi x / L), its masses with
    it) have their centre of mass where the first mode of amplitude A puts it; a third mode enters at 1/9 and
    a second (even) mode not at all."""
    from rbcsph.solver.setup import derived_constants, initial_particles, wall_arrays
    from rbcsph.validation.sloshing import centre_of_mass_mode

    for mode, expected in ((1, 1.0), (2, 0.0), (3, 1.0 / 9.0)):
        case = load_case("sloshing-decay", ["fluid[0].spacing=0.02", f"fluid[0].surface.mode={mode}"])
        state = initial_particles(case, derived_constants(case), *wall_arrays(case))
        x_cm = np.sum(state.mass * state.pos[:, 0]) / np.sum(state.mass)
        b1 = centre_of_mass_mode(x_cm, 0.6, 0.3)
        assert b1 == pytest.approx(expected * 0.015, abs=2e-3 * 0.015)
