"""The wall integrals with a moving tank (solver.wall_model = "boundary-integral"; rbcsph.solver.simulation takes
the rates in the tank's frame): a tank at constant velocity gives the fields of the tank at rest, relative to
the tank, to round-off; a uniformly accelerated tank gives the rates of the tank at rest under the effective
gravity g - a (the equivalence principle) to round-off, and its steps follow that tank's to the step's
discretisation error; the static path is untouched; the cases the wall integrals cannot take are refused."""

from __future__ import annotations

import numpy as np
import pytest

from rbcsph.config.case_files import load_case
from rbcsph.config.models import Case
from rbcsph.errors import InputError
from rbcsph.solver.setup import rate_params
from rbcsph.solver.simulation import Simulation
from rbcsph.walls.system import MovingTank, MovingWalls, TurningWalls, WallsAtRest, wall_system

ACC = (1.962, 0.4, 0.0)  # 0.2 g along x, a little along y [m/s^2]
SMALL = ["tank.size=[0.4, 0.2, 0.3]", "fluid[0].hi=[0.4, 0.2, 0.15]", "fluid[0].spacing=0.05", "solver.dt=5e-4",
         "solver.recipe=rbcsph", "solver.formulation=standard", "solver.artificial_pressure.enabled=true"]


def _pair(motion: str, gravity=None, *more):
    """(at rest, moving): the small Galilean tank with ``motion``, and the same at rest (with ``gravity``)."""
    moving = load_case("galilean-tank", SMALL + [f"tank.motion={motion}", *more])
    physics = moving.physics.model_dump()
    if gravity is not None:
        physics["gravity"] = tuple(gravity)
    rest = Case.model_validate({**moving.model_dump(), "tank": {**moving.tank.model_dump(), "motion": None},
                                "physics": physics})
    a, b = Simulation.from_case(rest), Simulation.from_case(moving)
    # the constants that |g| sets (c0, B, the tension floor) and the initial density, those of the moving tank
    a.const = b.const
    a.params = rate_params(rest, b.const)
    a.state.rho[:] = b.state.rho
    return a, b


def _relative(sim):
    """Positions and velocities relative to the tank, density, in the order of t = 0."""
    out = sim.fields()
    pose = sim.wall_motion.tank_pose(sim.time) if sim.wall_motion is not None else None
    d = np.zeros(3) if pose is None else pose.origin - pose.centre
    v = np.zeros(3) if pose is None else pose.velocity
    return out["position"] - d, out["velocity"] - v, out["density"]


def test_a_tank_at_constant_velocity_gives_the_fields_at_rest_to_round_off():
    rest, moving = _pair("{kind='linear', velocity=[0.5, 0.2, 0.0]}")
    assert isinstance(moving.walls, MovingTank) and isinstance(rest.walls, WallsAtRest)
    for _ in range(15):
        rest.step()
        moving.step()
    (x0, v0, r0), (x1, v1, r1) = _relative(rest), _relative(moving)
    assert np.max(np.abs(v0)) > 1e-4  # the tank at rest is not trivially still: something to compare
    np.testing.assert_allclose(x1, x0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(v1, v0, rtol=0, atol=1e-10)
    np.testing.assert_allclose(r1, r0, rtol=0, atol=1e-8)


def _tilted_gravity(sim_rest, sim_moving):
    """The rest tank's Fourtakas reference through the same surface point as the moving tank's frame (the
    tank's centre at the initial free-surface height), so that the two differ by round-off only."""
    sim_moving._frame_now()
    sim_rest.params = sim_rest.params._replace(hydro_ref=sim_moving.params.hydro_ref)


def test_an_accelerated_tank_has_the_rates_of_the_tank_at_rest_under_g_minus_a():
    g = np.array([0.0, 0.0, -9.81])
    rest, moving = _pair(f"{{kind='acceleration', acceleration={list(ACC)}}}", g - ACC)
    _tilted_gravity(rest, moving)
    a, b = rest.rates(), moving.rates()
    assert np.max(np.abs(a.acceleration + g - ACC)) > 0.1  # the walls push the fluid: not only gravity
    np.testing.assert_allclose(b.acceleration - np.array(ACC), a.acceleration, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.density_rate, a.density_rate, rtol=0, atol=1e-7)
    # and not by chance: the wall pressure without the tank's acceleration gives other rates
    moving.walls._gravity = g  # (the frame of this step is kept: its effective gravity replaced)
    c = moving.rates()
    assert np.max(np.abs(c.acceleration - np.array(ACC) - a.acceleration)) > 0.1


def test_an_accelerated_tank_steps_as_the_tank_at_rest_under_g_minus_a():
    """Over 30 steps, the two differ by the step's discretisation of the tank's path (the particles drift
    with v_n+1 dt, the tank by its exact d(t): a shift a dt^2 / 2 per step relative to the tank, which moves
    the contacts with the walls), not by the physics: the median velocity difference is below 1e-3 m/s."""
    g = np.array([0.0, 0.0, -9.81])
    rest, moving = _pair(f"{{kind='acceleration', acceleration={list(ACC)}}}", g - ACC)
    _tilted_gravity(rest, moving)
    n, dt = 30, rest.dt
    for _ in range(n):
        _tilted_gravity(rest, moving)
        rest.step()
        moving.step()
    (x0, v0, _), (x1, v1, _) = _relative(rest), _relative(moving)
    assert np.max(np.abs(x1 - x0)) < 4 * n * np.linalg.norm(ACC) * dt ** 2
    assert np.median(np.linalg.norm(v1 - v0, axis=1)) < 1e-3
    assert np.max(np.linalg.norm(v0, axis=1)) > 1e-2  # it sloshes: the flat surface is not its equilibrium


def test_a_rotating_tank_is_taken_alone_and_in_the_standard_form():
    from rbcsph.walls.refusals import wall_integral_mode

    turn = "tank.motion={kind='sine', angle_amplitude=5.0, period=1.0}"
    assert wall_integral_mode(load_case("dam-break-obstacle", [turn, "obstacles=[]"])) == "per-wall"
    with pytest.raises(InputError) as error:
        load_case("dam-break-obstacle", [turn])
    assert "a rotating tank with obstacles" in str(error.value) and "\n" not in str(error.value)
    with pytest.raises(InputError, match="an accelerating wall"):
        load_case("dam-break-obstacle", [turn, "obstacles=[]", "solver.formulation=modified",
                                         "solver.artificial_pressure.enabled=false"])


@pytest.mark.parametrize("settings, mode", [
    (["tank.motion={kind='linear', velocity=[0.1, 0, 0]}"], "per-wall"),  # the obstacle at rest in the lab
    (["obstacles[0].motion={kind='linear', velocity=[0.1, 0, 0]}"], "per-wall"),
    (["tank.motion={kind='linear', velocity=[0.1, 0, 0]}", "obstacles[0].motion={kind='linear', velocity=[0.1, 0, 0]}"],
     "tank-frame"),
])
def test_how_the_wall_integrals_take_the_moving_walls(settings, mode):
    from rbcsph.walls.refusals import wall_integral_mode

    case = load_case("dam-break-obstacle", settings)
    assert case.solver.wall_model == "boundary-integral" and wall_integral_mode(case) == mode


def test_an_accelerating_tank_in_the_modified_form_is_refused():
    with pytest.raises(InputError, match="an accelerating wall"):
        load_case("hydrostatic", ["tank.motion={kind='linear', velocity=[0.1, 0, 0], ramp=0.5}"])
    assert load_case("hydrostatic", ["tank.motion={kind='linear', velocity=[0.1, 0, 0]}"]).tank.motion


def test_the_surface_fit_of_the_uniform_acceleration_check_finds_a_tilted_plane():
    """The top of a lattice cut by the plane z = 0.15 - 0.2 (x - 0.2) (the highest centre of each column)
    fits a plane of slope -0.2 within a spacing's worth over the tank: |error| < dx / L."""
    from rbcsph.validation.uniform_acceleration import first_mode_period, fit_plane, surface_tops

    dx = 0.01
    x, y, z = np.meshgrid(np.arange(dx / 2, 0.4, dx), np.arange(dx / 2, 0.1, dx), np.arange(dx / 2, 0.3, dx),
                          indexing="ij")
    pts = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    pts = pts[pts[:, 2] < 0.15 - 0.2 * (pts[:, 0] - 0.2)]
    tops = surface_tops(pts, np.zeros(3), dx)
    assert len(tops) == 40 * 10
    _, sx, sy = fit_plane(tops)
    assert abs(sx + 0.2) < dx / 0.4 and abs(sy) < 1e-12
    assert first_mode_period(0.4, 0.16, 9.81) == pytest.approx(0.776, abs=1e-3)


# ------------------------------------------------------------------------------------------------------
# Walls that move relative to each other (rbcsph.walls.refusals.PER_WALL): each face with its own wall's motion
# ------------------------------------------------------------------------------------------------------
def test_the_per_wall_fields_of_a_tank_moving_with_its_box_are_those_of_its_frame():
    """A tank and its obstacle accelerating together: the per-wall path (the lab frame, each face with the
    tank's motion, the wall flux) gives the rates of the tank-frame path to round-off."""
    motion = f"{{kind='acceleration', acceleration={list(ACC)}}}"
    case = load_case("galilean-tank", SMALL + ["fluid[0].hi=[0.2, 0.2, 0.15]", f"tank.motion={motion}",
                                               f"obstacles=[{{lo=[0.225, 0.05, 0.0], hi=[0.3, 0.15, 0.1], "
                                               f"motion={motion}}}]"])
    frame, lab = Simulation.from_case(case), Simulation.from_case(case)
    assert isinstance(frame.walls, MovingTank)
    w = lab.walls  # the same walls taken one by one
    lab.walls = MovingWalls(lab.case, lab.const, w.planes, w.boxes, lab.params, w.motion, w.geometry)
    for sim in (frame, lab):  # somewhere into the run: the walls moved and the water moves
        sim.step_count = 40
        sim.planes, sim.boxes = sim.wall_motion.walls_at(sim.time)
        pose = sim.wall_motion.tank_pose(sim.time)
        sim.state.pos += pose.origin - pose.centre
        sim.state.vel += pose.velocity + 0.05 * np.sin(7.0 * sim.state.pos)
    a, b = frame.rates(), lab.rates()
    assert np.max(np.abs(b.density_rate)) > 10.0
    np.testing.assert_allclose(b.acceleration, a.acceleration, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.density_rate, a.density_rate, rtol=0, atol=1e-7)


def _fields(pos, h, arrays):
    from rbcsph.physics.kernels import kernel_info
    from rbcsph.walls.fields import wall_fields_moving
    from rbcsph.walls.integrals import wall_tables

    info = kernel_info("cubic")
    n = len(pos)
    out = (np.empty(n), np.empty((n, 3)), np.empty((n, 3)), np.empty(n))
    wall_fields_moving(pos, h, *arrays, wall_tables(info.kid, info.support), *out)
    return out


def test_the_wall_flux_is_minus_the_rate_of_gamma_as_the_walls_move():
    """flux_a = sum_w v_w . grad gamma_a,w is -d gamma_a/dt at a fixed point as the walls move (the fluid
    region loses W (v_w . n) dS at each wall): checked by central differences for a piston plane, a box
    towed through a tank at rest, and a second box overlapping it at rest (the inclusion-exclusion terms:
    each face takes the motion of the box it lies on), at points near all of them."""
    from rbcsph.walls.geometry import make_planes
    from rbcsph.walls.integral_walls import moving_wall_arrays

    lo, hi = np.zeros(3), np.array([0.6, 0.3, 0.4])
    v_piston, v_box = np.array([0.3, 0.0, 0.0]), np.array([-0.2, 0.1, 0.05])
    zero = np.zeros(3)

    def arrays(t):
        planes = make_planes([[0.05 + v_piston[0] * t, 0.0, 0.0]], [[1.0, 0.0, 0.0]])
        box = np.array([0.25, 0.1, 0.05, 0.35, 0.2, 0.15]) + np.tile(v_box * t, 2)
        still = np.array([0.3, 0.12, 0.1, 0.45, 0.25, 0.3])
        return moving_wall_arrays(lo, hi, True, zero, zero, planes, v_piston[None], zero[None],
                                  np.vstack([box, still]), np.vstack([v_box, zero]), np.zeros((2, 3)),
                                  np.array([0.0, 0.0, -9.81]))

    rng = np.random.default_rng(3)
    pos = np.vstack([rng.uniform([0.05, 0.0, 0.0], [0.12, 0.3, 0.4], (20, 3)),     # near the piston
                     rng.uniform([0.2, 0.05, 0.0], [0.5, 0.3, 0.35], (200, 3))])   # near the two boxes
    inside = np.all((pos > [0.25, 0.1, 0.05]) & (pos < [0.35, 0.2, 0.15]), axis=1) | \
        np.all((pos > [0.3, 0.12, 0.1]) & (pos < [0.45, 0.25, 0.3]), axis=1)
    pos = np.ascontiguousarray(pos[~inside])
    h = np.full(len(pos), 0.03)
    flux = _fields(pos, h, arrays(0.0))[3]
    dt = 1e-6
    rate = (_fields(pos, h, arrays(dt))[0] - _fields(pos, h, arrays(-dt))[0]) / (2 * dt)
    assert np.max(np.abs(flux)) > 1.0
    np.testing.assert_allclose(flux, -rate, rtol=0, atol=2e-3 * np.max(np.abs(flux)))


def _piston_and_box():
    return load_case("galilean-tank", [
        "solver.formulation=standard", "solver.artificial_pressure.enabled=true", "fluid[0].spacing=0.025",
        "fluid[0].lo=[0.025, 0, 0]", "fluid[0].hi=[0.3, 0.2, 0.15]", "solver.dt=4e-4", "tank.motion={kind='linear'}",
        "planes=[{point = [0.025, 0, 0], normal = [1, 0, 0], motion = {kind = 'linear', velocity = [0.5, 0, 0], "
        "ramp = 0.01}}]",
        "obstacles=[{lo = [0.325, 0.075, 0.0], hi = [0.375, 0.125, 0.1], motion = {kind = 'linear', "
        "velocity = [-1, 0, 0]}}]"])


def test_a_piston_and_a_towed_box_with_the_wall_integrals():
    """The default recipe with a piston plane pushed into the water (ramped in to U = 0.5 m/s over 0.01 s)
    and a box driven into it the other way (1 m/s), 60 steps: no centre ever behind the piston or inside the
    box, and the piston sends a compression wave into the water in front of it, its mean pressure rising to
    more than half the water hammer rho0 c0 U (about 0.7 of it, measured; without the wall flux of the moving
    piston in the continuity wall term, 0.11: the particles' rates then see a wall at rest)."""
    from rbcsph.walls.collisions import clearance_violations

    sim = Simulation.from_case(_piston_and_box())
    assert isinstance(sim.walls, MovingWalls) and sim.wall_motion.tank is None
    first = sim.fields()
    front = (first["position"][:, 0] < 0.1) & (first["position"][:, 2] < 0.1)
    seen, rise = [], []
    for _ in range(60):
        sim.step()
        seen.append(len(clearance_violations(sim.state.pos, sim.const.radius, sim.planes, sim.boxes, tol=1e-9)))
        rise.append(float(np.mean(sim.fields()["pressure"][front] - first["pressure"][front])))
    assert max(seen) == 0
    assert max(rise) > 0.5 * sim.case.physics.rho0 * sim.const.c0 * 0.5


def test_a_rotated_tank_has_the_rates_of_the_tank_at_rest_under_the_rotated_gravity(tmp_path):
    """A tank turned by 10 degrees about y (a table, then held: at rest, turned) has, at every particle, the
    rates of the tank at rest under the gravity R^T g with the particles at R^T (x - o) + c, turned back
    by R: the wall fields of a rotating tank are taken in its own frame (density diffusion off: its
    hydrostatic reference is the lab's)."""
    import math

    t = np.linspace(0.0, 0.5, 11)
    angle = 10.0 * (t / 0.5) ** 2 * (3.0 - 2.0 * t / 0.5)
    table = tmp_path / "turn.csv"
    table.write_text("t,dx,dy,dz,angle\n" + "\n".join(f"{a:.17g},0,0,0,{b:.17g}" for a, b in zip(t, angle)) + "\n")
    motion = f"{{kind='table', table='{table}', centre=[0.2, 0.1, 0.15], axis=[0, 1, 0]}}"
    # the fixed step: the time is step x dt, set below
    rest, moving = _pair(motion, None, "solver.delta_sph.delta=0", "fluid[0].hi=[0.4, 0.2, 0.1]",
                         "solver.time_step=fixed")
    assert isinstance(moving.walls, TurningWalls) and moving.wall_motion.rotates
    moving.step_count = int(round(1.0 / moving.dt))
    moving.planes, moving.boxes = moving.wall_motion.walls_at(moving.time)
    pose = moving.wall_motion.tank_pose(moving.time)
    rot = pose.rotation
    assert math.isclose(math.degrees(math.acos(rot[0, 0])), 10.0, rel_tol=1e-9)
    rest.case = Case.model_validate({**rest.case.model_dump(), "physics": {
        **rest.case.physics.model_dump(), "gravity": tuple(np.array(rest.case.physics.gravity) @ rot)}})
    rest.params = rate_params(rest.case, rest.const)
    rest.walls = wall_system(rest.case, rest.const, rest.planes, rest.boxes, rest.params)  # under that gravity
    rest.state.vel[:] = 0.05 * np.sin(9.0 * rest.state.pos)
    moving.state.pos[:] = pose.place(rest.state.pos)
    moving.state.vel[:] = rest.state.vel @ rot.T
    a, b = rest.rates(), moving.rates()
    assert np.max(np.abs(a.density_rate)) > 10.0
    np.testing.assert_allclose(b.acceleration, a.acceleration @ rot.T, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.density_rate, a.density_rate, rtol=0, atol=1e-7)


def test_a_rocking_tank_with_the_wall_integrals_keeps_its_water_inside_and_with_it():
    """A closed tank rocking about y through its centre (5 deg, period 0.5 s), the default recipe, 100
    steps: every centre inside the tank where it then is, and the speed relative to the tank's rigid motion
    bounded: below half the largest wall speed (measured 0.071 against 0.255 m/s; water without viscosity
    does not turn rigidly with its tank, so it is not 0; the paper's recipe, collisions only, gives 0.57)."""
    from rbcsph.walls.collisions import clearance_violations

    motion = "{kind='sine', angle_amplitude=5.0, period=0.5, centre=[0.2, 0.1, 0.15], axis=[0, 1, 0]}"
    sim = Simulation.from_case(load_case("galilean-tank", SMALL + ["fluid[0].spacing=0.025", f"tank.motion={motion}"]))
    assert isinstance(sim.walls, TurningWalls) and sim.wall_motion.rotates
    wall_speed = 0.0
    for _ in range(100):
        sim.step()
        pose = sim.wall_motion.tank_pose(sim.time)
        wall_speed = max(wall_speed, float(np.max(np.linalg.norm(pose.point_velocity(sim.state.pos), axis=1))))
        assert len(clearance_violations(sim.state.pos, sim.const.radius, sim.planes, sim.boxes, tol=1e-9)) == 0
    rel = np.linalg.norm(sim.state.vel - pose.point_velocity(sim.state.pos), axis=1)
    assert wall_speed > 0.05 and rel.max() < 0.5 * wall_speed


# ------------------------------------------------------------------------------------------------------
# Rotating walls with obstacles (issue 17, item 3): a rotating tank with its box and plane, and a box that
# rotates on its own (rbcsph.walls.fields.rigid_body_fields)
# ------------------------------------------------------------------------------------------------------
def _turn_table(tmp_path, degrees, name="turn.csv"):
    """A table turning by ``degrees`` over 0.5 s (smoothly, from rest), then held."""
    t = np.linspace(0.0, 0.5, 11)
    angle = degrees * (t / 0.5) ** 2 * (3.0 - 2.0 * t / 0.5)
    table = tmp_path / name
    table.write_text("t,dx,dy,dz,angle\n" + "\n".join(f"{a:.17g},0,0,0,{b:.17g}" for a, b in zip(t, angle)) + "\n")
    return table


def _at_rest(case, **physics):
    """``case`` with every wall at rest (and ``physics`` changed)."""
    data = case.model_dump()
    data["tank"]["motion"] = None
    for item in data["obstacles"] + data["planes"]:
        item["motion"] = None
    data["physics"].update(physics)
    return Case.model_validate(data)


def _same_constants(rest, moving):
    rest.const = moving.const
    rest.params = rate_params(rest.case, moving.const)
    rest.state.rho[:] = moving.state.rho


def test_a_rotated_tank_with_its_box_and_plane_has_the_rates_of_the_tank_at_rest_under_the_rotated_gravity(
        tmp_path):
    """A tank, a box on its floor against a plane that clips the tank (x = 0.38), all given the tank's own
    table (turned by 10 degrees about y, then held): at every particle the rates of the same walls at rest
    under the gravity R^T g with the particles at R^T (x - o) + c, turned back by R (the walls of a rotating
    tank are taken in its own frame, exactly; density diffusion off: its hydrostatic reference is the lab's)."""
    motion = (f"{{kind='table', table='{_turn_table(tmp_path, 10.0)}', centre=[0.2, 0.1, 0.15], "
              "axis=[0, 1, 0]}")
    case = load_case("galilean-tank", SMALL + [
        f"tank.motion={motion}", "solver.delta_sph.delta=0", "fluid[0].hi=[0.3, 0.2, 0.1]",
        f"obstacles=[{{lo=[0.31, 0.05, 0.0], hi=[0.38, 0.15, 0.06], motion={motion}}}]",
        f"planes=[{{point=[0.38, 0.0, 0.0], normal=[-1.0, 0.0, 0.0], motion={motion}}}]"])
    moving = Simulation.from_case(case)
    assert isinstance(moving.walls, TurningWalls) and moving.wall_motion.tank.rotates and not moving.walls.turning_boxes
    moving.step_count = int(round(1.0 / moving.dt))
    moving.planes, moving.boxes = moving.wall_motion.walls_at(moving.time)
    pose = moving.wall_motion.tank_pose(moving.time)
    rot = pose.rotation
    rest = Simulation.from_case(_at_rest(case, gravity=tuple(np.array(case.physics.gravity) @ rot)))
    _same_constants(rest, moving)
    rest.state.vel[:] = 0.05 * np.sin(9.0 * rest.state.pos)
    moving.state.pos[:] = pose.place(rest.state.pos)
    moving.state.vel[:] = rest.state.vel @ rot.T
    a, b = rest.rates(), moving.rates()
    near_box = np.linalg.norm(np.maximum(np.maximum([0.31, 0.05, 0.0] - a.position, a.position - [0.38, 0.15, 0.06]),
                                         0.0), axis=1) < 2.0 * moving.const.h0
    assert near_box.sum() > 5 and np.max(np.abs(a.density_rate)) > 10.0
    np.testing.assert_allclose(b.acceleration, a.acceleration @ rot.T, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.density_rate, a.density_rate, rtol=0, atol=1e-7)
    # and the box counts: the same tank turned without it has other rates next to it
    moving.walls.geometry.union_boxes = moving.walls.geometry.union_boxes[:0]
    c = moving.rates()
    assert np.max(np.abs(c.acceleration - b.acceleration)[near_box]) > 0.02  # (1e7 times the tolerance above)


def _cubic(r, h):
    """The 3-D cubic spline W(r, h) and dW/dr (Monaghan 1992), written out for the brute-force sums."""
    q = r / h
    sigma = 1.0 / (np.pi * h ** 3)
    w = np.where(q < 1.0, 1.0 - 1.5 * q ** 2 + 0.75 * q ** 3, np.where(q < 2.0, 0.25 * (2.0 - q) ** 3, 0.0))
    dw = np.where(q < 1.0, -3.0 * q + 2.25 * q ** 2, np.where(q < 2.0, -0.75 * (2.0 - q) ** 2, 0.0))
    return sigma * w, sigma * dw / h


def _brute_force_box(x, h, box0, pose, g_eff, cells=16, order=3):
    """gamma, grad gamma and the hydrostatic moment of the solid box ``box0`` (its own frame) placed by
    ``pose`` for the particle at ``x`` (lab), by composite Gauss-Legendre quadrature over the box, the
    kernel evaluated in the lab: gamma = 1 - int_box W, grad gamma = -int_box grad_x W,
    H = int_box grad_y (g_eff.(y - x) W) (the divergence theorem over the box; n into the fluid is the box's
    outward normal)."""
    x0 = pose.centre + (x - pose.origin) @ pose.rotation
    lo = np.maximum(box0[:3], x0 - 2.0 * h)
    hi = np.minimum(box0[3:], x0 + 2.0 * h)
    if np.any(lo >= hi):
        return 1.0, np.zeros(3), np.zeros(3)
    gx, gw = np.polynomial.legendre.leggauss(order)
    axes, weights = [], []
    for k in range(3):
        edges = np.linspace(lo[k], hi[k], cells + 1)
        half = 0.5 * np.diff(edges)
        axes.append(((edges[:-1] + half)[:, None] + half[:, None] * gx[None, :]).ravel())
        weights.append((half[:, None] * gw[None, :]).ravel())
    y0 = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    wt = np.einsum("i,j,k->ijk", *weights).ravel()
    y = pose.place(y0)
    d = y - x
    r = np.linalg.norm(d, axis=1)
    w, dw = _cubic(r, h)
    unit = d / np.maximum(r, 1e-300)[:, None]
    grad_y = dw[:, None] * unit                      # grad_y W(|y - x|)
    gamma = 1.0 - np.sum(wt * w)
    grad = np.sum(wt[:, None] * grad_y, axis=0)      # -int grad_x W = +int grad_y W
    hydro = np.sum(wt[:, None] * (g_eff[None, :] * w[:, None] + (d @ g_eff)[:, None] * grad_y), axis=0)
    return gamma, grad, hydro


def _turning_box(omega_deg=40.0, velocity=(0.3, -0.1, 0.05), axis=(1.0, 2.0, 0.5)):
    from rbcsph.walls.motion import LinearProfile, RigidMotion

    axis = np.asarray(axis) / np.linalg.norm(axis)
    return RigidMotion(translation=LinearProfile(np.asarray(velocity, dtype=float)),
                       angle=LinearProfile(np.array([np.radians(omega_deg)])), centre=np.array([0.3, 0.2, 0.2]),
                       axis=axis)


def _box_part(pos, h, box0, pose, gravity=(0.0, 0.0, -9.81)):
    """The rotating box's fields alone (no other wall): gamma, grad, hydro, flux."""
    from rbcsph.physics.kernels import kernel_info
    from rbcsph.walls.fields import rigid_body_fields
    from rbcsph.walls.integrals import FAR, wall_tables

    info = kernel_info("cubic")
    n = len(pos)
    out = (np.ones(n), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n))
    rigid_body_fields(pos, h, np.array([-FAR] * 3 + [FAR] * 3), np.ascontiguousarray(box0[None]), np.ones(1),
                      pose.origin, pose.centre, pose.rotation, pose.velocity, pose.omega, pose.acceleration,
                      pose.alpha, np.asarray(gravity, dtype=float), wall_tables(info.kid, info.support), 1,
                      np.empty((n, 12)), *out)
    return out


def _points_near(box0, pose, n, h, rng):
    """Random points within the support of the placed box, outside it."""
    pts = rng.uniform(box0[:3] - 2.0 * h, box0[3:] + 2.0 * h, (4 * n, 3))
    inside = np.all((pts > box0[:3]) & (pts < box0[3:]), axis=1)
    return np.ascontiguousarray(pose.place(pts[~inside][:n]))


def test_the_fields_of_a_rotated_box_match_brute_force_quadrature():
    """gamma, grad gamma and the hydrostatic moment of a box turned about an oblique axis and moving
    (omega 40 deg/s, so the effective gravity g - a_w(x_a) varies with the particle), at 40 random points
    within its support, against composite Gauss-Legendre quadrature of the kernel over the box placed in the
    lab: within 2e-5 (gamma), 5e-5 of the largest |grad gamma| and 1e-4 of the largest |H| (the tables'
    interpolation; measured 2.1e-6, 6.0e-6 of 46.5 1/m, 1.6e-5)."""
    box0 = np.array([0.25, 0.17, 0.18, 0.35, 0.23, 0.22])
    motion = _turning_box()
    pose = motion.pose(0.7)
    assert np.degrees(np.arccos((np.trace(pose.rotation) - 1.0) / 2.0)) > 20.0
    h = 0.012
    rng = np.random.default_rng(11)
    pos = _points_near(box0, pose, 40, h, rng)
    gamma, grad, hydro, _ = _box_part(pos, np.full(len(pos), h), box0, pose)
    g = np.array([0.0, 0.0, -9.81])
    ref = [_brute_force_box(x, h, box0, pose, g - pose.point_acceleration(x)) for x in pos]
    ref_gamma = np.array([r[0] for r in ref])
    ref_grad = np.array([r[1] for r in ref])
    ref_hydro = np.array([r[2] for r in ref])
    assert np.min(ref_gamma) < 0.7 and np.max(np.abs(ref_grad)) > 10.0   # points close to the faces and edges
    np.testing.assert_allclose(gamma, ref_gamma, rtol=0, atol=2e-5)
    np.testing.assert_allclose(grad, ref_grad, rtol=0, atol=5e-5 * np.max(np.abs(ref_grad)))
    np.testing.assert_allclose(hydro, ref_hydro, rtol=0, atol=1e-4 * np.max(np.abs(ref_hydro)))


def test_the_wall_flux_of_a_turning_box_is_minus_the_rate_of_gamma():
    """flux_a = v_w(x_a) . grad gamma_a of a box turning fast (360 deg/s about an oblique axis, its edges at
    up to 0.4 m/s) and drifting slowly (0.05 m/s) is -d gamma_a/dt at a fixed point, by central differences,
    at 200 points near it: within 2e-3 of the largest flux (the tables' interpolation, as for translating
    walls; measured 9.3e-4 of 9.5 1/s). The rigid motion's velocity at the particle is exact here: the
    rotation about the particle adds oint (omega x (y - x)) . n W dS = 0. The translation alone
    (v0 . grad gamma) misses it by 0.91 of the largest flux."""
    box0 = np.array([0.25, 0.17, 0.18, 0.35, 0.23, 0.22])
    motion = _turning_box(omega_deg=360.0, velocity=(0.05, 0.0, 0.0))
    h = 0.012
    rng = np.random.default_rng(5)
    pose = motion.pose(0.7)
    pos = _points_near(box0, pose, 200, h, rng)
    hh = np.full(len(pos), h)
    _, grad, _, flux = _box_part(pos, hh, box0, pose)
    dt = 1e-4
    rate = (_box_part(pos, hh, box0, motion.pose(0.7 + dt))[0] - _box_part(pos, hh, box0, motion.pose(0.7 - dt))[0]) \
        / (2 * dt)
    scale = np.max(np.abs(flux))
    assert scale > 1.0
    np.testing.assert_allclose(flux, -rate, rtol=0, atol=2e-3 * scale)
    translation = grad @ pose.velocity
    assert np.max(np.abs(translation + rate)) > 0.3 * scale


def _paddle_case(tmp_path, degrees=90.0, box="lo=[0.26, 0.17, 0.13], hi=[0.34, 0.23, 0.17]", more=()):
    motion = (f"{{kind='table', table='{_turn_table(tmp_path, degrees, 'paddle.csv')}', centre=[0.3, 0.2, 0.15], "
              "axis=[0, 0, 1]}")
    return load_case("galilean-tank", [
        "tank.size=[0.6, 0.4, 0.4]", "tank.motion={kind='linear'}", "fluid[0].hi=[0.6, 0.4, 0.12]",
        "fluid[0].spacing=0.02", "solver.dt=4e-4", "solver.recipe=rbcsph", "solver.formulation=standard",
        "solver.artificial_pressure.enabled=true", "solver.delta_sph.delta=0",
        # the boxes and the distances checked (2 kappa h0 + a spacing = 0.116 m) are for the cubic at 1.2 dx
        "solver.kernel=cubic", "solver.h_factor=1.2",
        "solver.time_step=fixed",  # the time is step x dt, which the tests set
        f"obstacles=[{{{box}, motion={motion}}}]", *more])


def test_a_box_turned_on_its_own_by_90_degrees_has_the_rates_of_the_box_at_rest_turned(tmp_path):
    """A box above the water, turned on its own by 90 degrees about z (a table, then held), in a tank at rest:
    the rates of every particle are those of the case with the box at rest with its x and y extents
    swapped (its part of the wall fields in its own frame, added to the tank's), to the tables' accuracy: in
    the box's frame the faces' in-plane axes take other roles in the quadrature of the corners' quarter planes
    within 2e-5 of the largest rate, the tables' accuracy (measured with the exact wall gradient: 2.0e-6 of
    6.1 m/s^2, 5.6e-3 of 3927 kg/m^3/s). The exact wall gradient and moment: with the recipe's lattice forms
    the turned box's rates differ by 2.5e-2 of the largest acceleration and 3.4e-3 of the largest density
    rate (measured with the live surface, whose top layer, next to the box, has its pressure and density
    rate; with the surface held at P = 0 and corrected, as the earlier recipe, 1.2e-5)."""
    moving = Simulation.from_case(_paddle_case(tmp_path, more=["solver.wall_gradient=exact",
                                                               "solver.wall_moment=exact"]))
    assert isinstance(moving.walls, TurningWalls) and moving.walls.turning_boxes == (0,)
    moving.step_count = int(round(1.0 / moving.dt))
    data = moving.case.model_dump()
    data["obstacles"][0].update(lo=(0.27, 0.16, 0.13), hi=(0.33, 0.24, 0.17), motion=None)
    rest = Simulation.from_case(Case.model_validate(data))
    _same_constants(rest, moving)
    for sim in (rest, moving):
        sim.state.vel[:] = 0.05 * np.sin(9.0 * sim.state.pos)
    a, b = rest.rates(), moving.rates()
    assert np.max(np.abs(a.density_rate)) > 10.0
    np.testing.assert_allclose(b.acceleration, a.acceleration, rtol=0, atol=2e-5 * np.max(np.abs(a.acceleration)))
    np.testing.assert_allclose(b.density_rate, a.density_rate, rtol=0, atol=2e-5 * np.max(np.abs(a.density_rate)))
    moving.step_count = 0   # and unturned, they differ next to the box
    c = moving.rates()
    assert np.max(np.abs(c.acceleration - a.acceleration)) > 0.02  # (hundreds of times the tolerance above)


def test_a_box_rotating_on_its_own_too_close_to_another_wall_is_refused(tmp_path):
    """The superposition of a rotating box's fields on the other walls' is exact only where no particle's
    support meets both: refused at load, one line naming the obstacle, the wall and the distance, when the
    box comes closer than 2 kappa h0 + a spacing (0.116 m here) over its motion; a box far enough is taken."""
    from rbcsph.walls.refusals import PER_WALL, wall_integral_mode

    assert wall_integral_mode(_paddle_case(tmp_path)) == PER_WALL
    with pytest.raises(InputError) as error:   # 0.1 m from the lid
        _paddle_case(tmp_path, box="lo=[0.26, 0.17, 0.2], hi=[0.34, 0.23, 0.3]")
    text = str(error.value)
    assert "obstacles[0]" in text and "the tank wall z = 0.4" in text and "\n" not in text
    assert "comes 0.099" in text and "0.116 m" in text   # (0.1 m less half a sample's move)
    with pytest.raises(InputError) as error:   # a long paddle turning towards the wall y = 0.4
        _paddle_case(tmp_path, box="lo=[0.1, 0.17, 0.13], hi=[0.5, 0.23, 0.17]")
    assert "the tank wall y = 0.4" in str(error.value)
    with pytest.raises(InputError, match="the shifting and its surface detection take the boxes axis-aligned"):
        _paddle_case(tmp_path, more=["solver.shifting.enabled=true"])
    still = "{lo=[0.4, 0.3, 0.13], hi=[0.45, 0.35, 0.2]}"   # a box at rest that the turning one sweeps near
    with pytest.raises(InputError, match=r"obstacles\[0\] rotates on its own .* from obstacles\[1\]"):
        load_case("galilean-tank", [
            "tank.size=[0.6, 0.4, 0.4]", "tank.motion={kind='linear'}", "fluid[0].hi=[0.6, 0.4, 0.12]",
            "fluid[0].spacing=0.02", "solver.dt=4e-4", "solver.formulation=standard",
            "solver.artificial_pressure.enabled=true", "solver.kernel=cubic", "solver.h_factor=1.2",
            "obstacles=[{lo=[0.2, 0.17, 0.13], hi=[0.4, 0.23, 0.17], motion={kind='linear', angular_velocity=90.0, "
            "centre=[0.3, 0.2, 0.15], axis=[0, 0, 1]}}, " + still + "]"])


def test_rotating_planes_and_walls_apart_from_a_rotating_tank_stay_refused():
    """A flap (a plane that rotates on its own) is refused with the wall integrals, naming why (it meets the
    tank walls, where an inclined plane is not exact) and the collisions; a rotating tank with a box that
    does not move with it, and a rotating box in the modified form, stay refused."""
    flap = ("planes=[{point=[0.05, 0, 0], normal=[1, 0, 0], motion={kind='sine', angle_amplitude=10.0, "
            "period=1.0, centre=[0.05, 0.0, 0.0], axis=[0, 1, 0]}}]")
    with pytest.raises(InputError) as error:
        load_case("galilean-tank", SMALL + ["tank.motion={kind='linear'}", "fluid[0].lo=[0.1, 0, 0]", flap])
    text = str(error.value)
    assert text.startswith("planes[0].motion: a rotating plane") and "meets the tank walls" in text
    assert 'solver.wall_model = "collisions"' in text and "\n" not in text
    turn = "{kind='sine', angle_amplitude=5.0, period=1.0}"
    with pytest.raises(InputError, match=r"a rotating tank with obstacles .*\(obstacles\[0\]\)"):
        load_case("dam-break-obstacle", [f"tank.motion={turn}",
                                         f"obstacles[0].motion={{kind='linear', velocity=[0.1, 0, 0]}}"])
    with pytest.raises(InputError, match="an accelerating wall"):
        load_case("dam-break-obstacle", [f"obstacles[0].motion={turn}", "solver.formulation=modified",
                                         "solver.artificial_pressure.enabled=false"])


@pytest.mark.slow
def test_a_rocking_tank_with_its_box_keeps_its_water_inside_and_out_of_the_box():
    """The rocking tank (5 deg, period 0.5 s, the default recipe) with a box on its floor that moves with it
    (given the tank's own motion table), the water beside it collapsing onto it, 100 steps: in the tank's
    frame (x0 = c + R^T (x - o)) every centre inside the tank and outside the box, and the water's speed
    relative to the tank's rigid motion within that of the same water in the tank at rest plus the largest
    wall speed (measured: 1.081 against 1.079 m/s, the wall speed 0.255 m/s). (The collisions take the step
    in the tank's frame, where the box is at rest; the wall fields are the tank's and the box's in that
    frame.)"""
    from rbcsph.walls.collisions import clearance_violations

    motion = "{kind='sine', angle_amplitude=5.0, period=0.5, centre=[0.2, 0.1, 0.15], axis=[0, 1, 0]}"
    case = load_case("galilean-tank", SMALL + [
        "fluid[0].spacing=0.025", f"tank.motion={motion}", "fluid[0].hi=[0.3, 0.2, 0.15]",
        f"obstacles=[{{lo=[0.3125, 0.05, 0.0], hi=[0.3625, 0.15, 0.05], motion={motion}}}]"])
    sim, rest = Simulation.from_case(case), Simulation.from_case(_at_rest(case))
    assert isinstance(sim.walls, TurningWalls) and sim.wall_motion.tank.rotates and not sim.walls.turning_boxes
    m = sim.wall_motion
    wall_speed = 0.0
    for _ in range(100):
        sim.step()
        rest.step()
        pose = m.tank_pose(sim.time)
        wall_speed = max(wall_speed, float(np.max(np.linalg.norm(pose.point_velocity(sim.state.pos), axis=1))))
        own = np.ascontiguousarray(pose.centre + (sim.state.pos - pose.origin) @ pose.rotation)
        assert len(clearance_violations(own, sim.const.radius, m.planes0, m.boxes0, tol=1e-9)) == 0
    gap = np.linalg.norm(np.maximum(np.maximum(m.boxes0[0, :3] - own, own - m.boxes0[0, 3:]), 0.0), axis=1)
    assert np.sum(gap < 2.0 * sim.const.h0) > 10   # the box is in the support of the water next to it
    rel = np.linalg.norm(sim.state.vel - pose.point_velocity(sim.state.pos), axis=1)
    still = np.linalg.norm(rest.state.vel, axis=1)
    assert wall_speed > 0.05 and still.max() > 0.5 and rel.max() < still.max() + wall_speed


def test_the_distance_between_two_turned_boxes_is_that_of_their_closest_points():
    """rbcsph.walls.geometry.oriented_box_distance (corners to boxes and the 144 edge pairs, the clearance of
    a rotating obstacle) against the least distance between dense samples of the two boxes' surfaces, for
    random pairs of turned boxes: never above it, and within the samples' spacing of it; 0 for boxes that
    overlap."""
    from rbcsph.walls.motion import rotation_matrix
    from rbcsph.walls.geometry import box_corners, oriented_box_distance

    rng = np.random.default_rng(7)

    def surface(box, n=12):
        u = np.linspace(0.0, 1.0, n)
        a, b = np.meshgrid(u, u, indexing="ij")
        pts = []
        for k in range(3):
            j1, j2 = [j for j in range(3) if j != k]
            for side in (0, 1):
                p = np.empty((n * n, 3))
                p[:, k] = box[3 * side + k]
                p[:, j1] = box[j1] + a.ravel() * (box[3 + j1] - box[j1])
                p[:, j2] = box[j2] + b.ravel() * (box[3 + j2] - box[j2])
                pts.append(p)
        return np.vstack(pts)

    seen = overlap = 0
    for _ in range(40):
        boxes, rots, centres, frames, corners, samples = [], [], [], [], [], []
        for _ in range(2):
            lo = rng.uniform(-0.2, 0.2, 3)
            box = np.concatenate([lo, lo + rng.uniform(0.05, 0.3, 3)])
            axis = rng.normal(size=3)
            rot = rotation_matrix(axis / np.linalg.norm(axis), rng.uniform(0.0, np.pi))
            c = 0.5 * (box[:3] + box[3:])
            boxes.append(box)
            corners.append((c + (box_corners(box) - c) @ rot.T)[None])
            frames.append(lambda x, c=c, rot=rot: c + (x - c) @ rot)
            samples.append(c + (surface(box) - c) @ rot.T)
        d = oriented_box_distance(corners[0], frames[0], boxes[0], corners[1], frames[1], boxes[1])[0]
        gaps = np.linalg.norm(samples[0][:, None, :] - samples[1][None, :, :], axis=2).min()
        inside = any(np.any(np.all((f(c) > b[:3]) & (f(c) < b[3:]), axis=-1)) for f, b, c in
                     ((frames[1], boxes[1], samples[0][None]), (frames[0], boxes[0], samples[1][None])))
        if inside:   # a sample of one inside the other: they overlap
            overlap += 1
            assert d == 0.0
            continue
        seen += 1
        assert d <= gaps + 1e-12 and gaps - d < 0.3 / 11 * np.sqrt(2)
    assert seen > 10 and overlap > 3


@pytest.mark.slow
def test_a_box_turning_in_the_water_with_the_wall_integrals_runs():
    """A whole run of the default recipe (the wall integrals) with a submerged box turning on its own about
    the vertical (90 deg/s, ramped in over 0.05 s): its wall fields in its own frame (rigid_body_fields) and
    its collisions in its own frame (walls.collide_rotating) together keep every centre out of the turned box
    and in front of every wall at every step, the box stirs the water, and the density stays near rho0."""
    from rbcsph.solver.simulation import Simulation

    block = "{{lo = {}, hi = {}, spacing = 0.05}}".format
    fluid = "fluid=[" + ", ".join([
        block([0, 0, 0], [1, 1, 0.35]), block([0, 0, 0.35], [0.4, 1, 0.6]), block([0.6, 0, 0.35], [1, 1, 0.6]),
        block([0.4, 0, 0.35], [0.6, 0.4, 0.6]), block([0.4, 0.6, 0.35], [0.6, 1, 0.6])]) + "]"
    case = load_case("hydrostatic", [
        fluid, "solver.dt=5e-4", "solver.t_end=0.1", "solver.formulation=standard", "output.hdf5=false",
        "output.figures=false",
        "obstacles=[{lo = [0.4, 0.4, 0.35], hi = [0.6, 0.6, 0.55], motion = {kind = 'linear', "
        "angular_velocity = 90.0, ramp = 0.05, axis = [0, 0, 1], centre = [0.5, 0.5, 0.45]}}]"])
    assert case.solver.wall_model == "boundary-integral"
    sim = Simulation.from_case(case)
    seen = []
    sim.run(callbacks=[lambda s: seen.append(len(s.wall_motion.clearance_violations(
        s.state.pos, s.const.radius, s.time, tol=1e-9)))])
    assert len(seen) == sim.step_count >= 200 and max(seen) == 0   # dt at most 5e-4 s, up to 0.1 s
    assert abs(sim.time - 0.1) < 1e-12
    speed = np.linalg.norm(sim.state.vel, axis=1)
    assert speed.max() > 0.1            # the corners move at up to 0.22 m/s
    assert np.all(np.isfinite(sim.state.rho)) and np.abs(sim.state.rho / 1000.0 - 1.0).max() < 0.01
