"""Probes (rbcsph.diagnostics.probes): gauges and pressure probes against still water, and probes.csv of a run.

Theory checked:

- still water on a cubic lattice, read at t = 0 without stepping (10^3 particles, dx = 0.1 m, a 1 m deep
  block whose free-surface layer is kept at P = 0, so H = 0.95 m): the pressure is hydrostatic,
  P = rho0 g (H - z), and the Shepard interpolation reads a linear field exactly at a point around which
  the lattice is symmetric: inside the fluid and on a side wall (the field does not vary across it) the
  probe gives rho0 g (H - z) to 1e-4;
- on the floor the support is half empty: Shepard's rule reads the linear field at the kernel-weighted mean
  height z_bar of the particles in reach, P = rho0 g (H - z_bar) (to round-off), i.e. 0.59 dx above the
  floor with the cubic spline: 6 % below rho0 g H at 10 particles over the depth;
- the hydrostatic rule (each particle's pressure carried to the point by its weight, the default of
  probes.pressure_rule) reads still water exactly everywhere, the floor, an edge and a corner included;
  the sampler passes the case's gravity and densities only with that rule;
- no particle within the support: NaN (dry);
- a gauge over still water reads the depth D exactly (top centre + dx/2); a droplet above a gap of more
  than 2 dx is not water; a gauge over an obstacle starts from the obstacle's top;
- a probe on a face of a thin obstacle does not read the water behind it, a probe behind a plane reads
  nothing through it, and a particle beside an obstacle, level with the probe, is not hidden by it;
- run_case writes probes.csv (t + one column per probe, every probes.every) and a resumed run writes the
  same file as an uninterrupted one.

The fluid-fraction gauge (probes.gauge_rule = "fluid-fraction", the default):

- over still water it reads the depth D to a few per cent of a spacing (phi falls through 0.5 at the surface);
- a single particle or a small droplet above the water does not count (its phi is below 0.5);
- under a plunging breaker (water on the floor, an air cavity, a sheet of water above) it reads the top of
  the sheet, the column rule the top of the lower water;
- a sparse, disordered column moving under the gauge (a jittered lattice with 30 % of its particles removed,
  their volume given to the others, shifted every sample) never drops: every sample within 1.5 dx of D,
  where the column rule (one spacing around the line) drops below D - 2 dx in some samples of the same
  series (measured: 5 of 300; the test asserts at least one, so that it can tell the rules apart);
- the sampler applies the case's rule; probes.every = 0 samples every step; summary.json holds each
  probe's statistics (rbcsph.analysis.probes.pressure_summary).
"""

import math

import numpy as np
import pytest

from rbcsph.config.case_files import load_case
from rbcsph.config.models import Case, FluidBlock, Solver, Tank, with_spacing
from rbcsph.config.models import GaugeProbe as GaugePoint
from rbcsph.config.models import PressureProbe as PressurePoint
from rbcsph.errors import InputError
from rbcsph.io import read_timeseries
from rbcsph.diagnostics.probes import (ProbeSampler, floor_under, fluid_fraction_height, fluid_fraction_profile,
                           gauge_height, pressure_at)
from rbcsph.solver.runner import run_case
from rbcsph.solver.setup import free_surface_height
from rbcsph.solver.simulation import Simulation
from rbcsph.walls.collisions import make_planes

RHO0, G, DX = 1000.0, 9.81, 0.1


pytestmark = pytest.mark.usefixtures("one_thread")


@pytest.fixture(scope="module")
def still():
    """Still water 1 m deep in a 1 x 1 x 1.5 m open tank, dx = 0.1 m: the state at t = 0 and its volumes."""
    case = Case(name="still", tank=Tank(size=(1.0, 1.0, 1.5), open_top=True),
                fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(1.0, 1.0, 1.0), spacing=DX),),
                solver=Solver(dt=1e-4, t_end=0.01))
    sim = Simulation.from_case(case)
    f = sim.fields()
    volume = sim.state.mass[np.argsort(sim.state.ids)] / f["density"]
    return sim, f, volume, free_surface_height(case)


def probe(still, point, values=None):
    sim, f, volume, _ = still
    return pressure_at(point, f["position"], f["pressure"] if values is None else values, volume,
                       f["smoothing_length"], sim.case.solver.kernel, sim.boxes, sim.planes)


def test_lattice_is_hydrostatic(still):
    sim, f, _, H = still
    assert sim.state.n == 1000 and H == pytest.approx(1.0)  # a live surface: the block's top, dx/2 above
    assert np.allclose(f["pressure"], RHO0 * G * (H - f["position"][:, 2]), rtol=0, atol=1e-6)


@pytest.mark.parametrize("point", [(0.5, 0.5, 0.5), (0.3, 0.6, 0.4), (0.5, 0.5, 0.2), (0.0, 0.5, 0.5)])
def test_pressure_inside_and_on_a_side_wall_is_hydrostatic(still, point):
    expected = RHO0 * G * (still[3] - point[2])
    assert probe(still, point) == pytest.approx(expected, rel=1e-4)


def test_pressure_on_the_floor_is_read_at_the_weighted_mean_height(still):
    H = still[3]
    p_floor = probe(still, (0.5, 0.5, 0.0))
    z_bar = probe(still, (0.5, 0.5, 0.0), values=still[1]["position"][:, 2])
    print(f"floor: {p_floor:.1f} Pa, rho0 g H = {RHO0 * G * H:.1f} Pa, z_bar = {z_bar / DX:.3f} dx")
    assert p_floor == pytest.approx(RHO0 * G * (H - z_bar), rel=1e-9)
    assert 0.55 * DX < z_bar < 0.65 * DX
    assert p_floor == pytest.approx(RHO0 * G * H, rel=0.07)


def hydrostatic_probe(still, point, gravity=(0.0, 0.0, -G)):
    sim, f, volume, _ = still
    return pressure_at(point, f["position"], f["pressure"], volume, f["smoothing_length"], sim.case.solver.kernel,
                       sim.boxes, sim.planes, density=f["density"], gravity=np.array(gravity))


@pytest.mark.parametrize("point", [(0.5, 0.5, 0.0), (0.0, 0.5, 0.0), (0.0, 0.0, 0.0), (0.5, 0.5, 0.5),
                                   (1.0, 0.3, 0.25), (0.31, 0.77, 0.03)])
def test_hydrostatic_rule_reads_still_water_exactly_on_the_floor_edges_and_corners(still, point):
    """The lattice holds P = rho0 g (H - z) while a particle is carried by its own weight rho_b g, and rho_b
    exceeds rho0 by P/(gamma B) (Tait), below 3e-4 here: the reading is exact to that."""
    expected = RHO0 * G * (still[3] - point[2])
    assert hydrostatic_probe(still, point) == pytest.approx(expected, rel=4e-4)


def test_hydrostatic_rule_uses_the_gravity_it_is_given(still):
    """Gravity zero: the plain Shepard reading; gravity doubled: the carried part doubles."""
    floor = (0.5, 0.5, 0.0)
    plain = probe(still, floor)
    assert hydrostatic_probe(still, floor, (0.0, 0.0, 0.0)) == pytest.approx(plain, rel=1e-12)
    carried = hydrostatic_probe(still, floor) - plain
    assert carried > 0.05 * RHO0 * G * still[3]                      # the 0.59 dx the plain rule misses
    assert hydrostatic_probe(still, floor, (0.0, 0.0, -2 * G)) - plain == pytest.approx(2 * carried, rel=1e-9)
    with pytest.raises(ValueError, match="both density and gravity"):
        _, f, volume, _ = still
        pressure_at(floor, f["position"], f["pressure"], volume, f["smoothing_length"], density=f["density"])


@pytest.mark.parametrize("rule", ["hydrostatic", "shepard"])
def test_sampler_applies_the_case_rule(still, rule):
    sim = still[0]
    case = sim.case.model_copy(update={"probes": sim.case.probes.model_copy(update={
        "pressure_rule": rule, "pressure": (PressurePoint(name="floor", point=(0.5, 0.5, 0.0)),)})})
    reading = ProbeSampler(case).sample(sim)["floor"]
    expected = hydrostatic_probe(still, (0.5, 0.5, 0.0)) if rule == "hydrostatic" else probe(still, (0.5, 0.5, 0.0))
    assert reading == pytest.approx(expected, rel=1e-12)


def test_constant_field_is_exact_on_a_wall(still):
    ones = np.full(len(still[1]["pressure"]), 123.0)
    for point in [(0.5, 0.5, 0.0), (0.0, 0.0, 0.0), (1.0, 0.3, 0.7)]:
        assert probe(still, point, values=ones) == pytest.approx(123.0, rel=1e-12)


def test_dry_probe_is_nan(still):
    assert math.isnan(probe(still, (0.5, 0.5, 1.4)))


def test_gauge_reads_the_depth(still):
    pos = still[1]["position"]
    for x, y in [(0.5, 0.5), (0.05, 0.05), (0.37, 0.81)]:
        assert abs(gauge_height(pos, x, y, DX) - 1.0) < 0.5 * DX
    assert gauge_height(pos, 0.5, 0.5, DX) == pytest.approx(1.0, abs=1e-12)


def test_gauge_ignores_droplets_and_reports_dry():
    column = np.array([[0.0, 0.0, 0.05 + 0.1 * k] for k in range(5)])       # water up to 0.5
    droplet = np.array([[0.05, 0.0, 0.75]])                                  # 0.3 above: a gap > 2 dx
    assert gauge_height(np.vstack([column, droplet]), 0.0, 0.0, DX) == pytest.approx(0.5)
    near = np.array([[0.0, 0.0, 0.6]])                                      # 0.15 above: connected
    assert gauge_height(np.vstack([column, near]), 0.0, 0.0, DX) == pytest.approx(0.65)
    assert math.isnan(gauge_height(column, 0.5, 0.5, DX))                   # no particle nearby
    assert math.isnan(gauge_height(droplet, 0.05, 0.0, DX))                 # only a droplet in the air


def test_gauge_over_an_obstacle_starts_from_its_top():
    boxes = np.array([[0.0, 0.0, 0.0, 1.0, 1.0, 0.3]])
    assert floor_under(0.5, 0.5, 0.0, boxes) == 0.3
    assert floor_under(1.5, 0.5, 0.0, boxes) == 0.0
    below = np.array([[0.5, 0.5, 0.05], [0.5, 0.5, 0.15]])                  # under an overhang: ignored
    above = np.array([[0.5, 0.5, 0.35], [0.5, 0.5, 0.45]])
    assert gauge_height(np.vstack([below, above]), 0.5, 0.5, DX, 0.0, boxes) == pytest.approx(0.5)
    assert math.isnan(gauge_height(below, 0.5, 0.5, DX, 0.0, boxes))
    plane = np.array([[0.0, 0.0, 0.0, -1.0, 0.0, 1.0]])                     # z = x, facing up
    assert floor_under(0.2, 0.0, 0.0, planes=plane) == pytest.approx(0.2)


def test_probe_on_a_thin_obstacle_reads_its_own_side_only():
    """A plate 0.02 m thick (x in [0.5, 0.52]), water at 100 Pa in front and 900 Pa behind."""
    g = np.arange(-3, 4) * 0.05
    front = np.array([[0.5 - 0.025 - 0.05 * i, 0.5 + dy, 0.5 + dz] for i in range(4) for dy in g for dz in g])
    back = front * [-1, 1, 1] + [1.02, 0, 0]
    pos = np.vstack([front, back])
    p = np.r_[np.full(len(front), 100.0), np.full(len(back), 900.0)]
    vol, h = np.full(len(pos), 0.05 ** 3), np.full(len(pos), 0.06)
    plate = np.array([[0.5, 0.0, 0.0, 0.52, 1.0, 1.0]])
    assert pressure_at((0.5, 0.5, 0.5), pos, p, vol, h, boxes=plate) == pytest.approx(100.0)
    assert pressure_at((0.52, 0.5, 0.5), pos, p, vol, h, boxes=plate) == pytest.approx(900.0)
    assert 100.0 < pressure_at((0.5, 0.5, 0.5), pos, p, vol, h) < 900.0     # without the plate: both sides


def test_segment_parallel_to_a_box_face_outside_it_is_not_hidden():
    """A particle at the probe's x, beside a plate it does not reach in x, is seen (the slab of the axis
    along which the segment does not move is empty outside the plate)."""
    plate = np.array([[0.5, 0.0, 0.0, 0.52, 1.0, 1.0]])
    pos = np.array([[0.3, 0.25, 0.5]])  # one particle of a large volume: its kernel sum at the probe is above 0.5
    value = pressure_at((0.3, 0.2, 0.5), pos, np.array([500.0]), np.array([1.0]), np.array([0.06]),
                        boxes=plate)
    assert value == pytest.approx(500.0)


def test_probe_behind_a_plane_does_not_read_through_it():
    """An inclined floor z = x (normal (-1, 0, 1)/sqrt 2 into the fluid above it), water at 300 Pa above:
    a probe on the plane reads the water; a probe 0.02 m under the plane (in the solid) reads it only
    if the plane is not given, and NaN with the plane (every segment to the water crosses it). The particles'
    volumes are 4 times their lattice's cell, so that the kernel sum 0.02 m under the plane is above 0.5
    (PROBE_KERNEL_SUM_MIN) when the plane is not given."""
    g = np.arange(-3, 4) * 0.05
    pos = np.array([[0.5 + dx, 0.5 + dy, 0.5 + dx + 0.03 + 0.05 * k] for dx in g for dy in g for k in range(4)])
    p = np.full(len(pos), 300.0)
    vol, h = np.full(len(pos), 4 * 0.05 ** 3), np.full(len(pos), 0.06)
    floor = make_planes([[0.0, 0.0, 0.0]], [[-1.0, 0.0, 1.0]])
    on = (0.5, 0.5, 0.5)
    under = (0.5 + 0.01 * math.sqrt(2), 0.5, 0.5 - 0.01 * math.sqrt(2))  # 0.02 m behind the plane
    assert pressure_at(on, pos, p, vol, h, planes=floor) == pytest.approx(300.0)
    assert pressure_at(under, pos, p, vol, h) == pytest.approx(300.0)      # the plane unknown: reads through
    assert math.isnan(pressure_at(under, pos, p, vol, h, planes=floor))
    assert math.isnan(pressure_at(under, pos, p, vol, h, boxes=np.zeros((0, 6)), planes=floor))


def test_sampler_gives_the_pressure_probes_the_planes(monkeypatch):
    """ProbeSampler passes the run's planes (tank walls and extra planes) to the pressure probes."""
    import rbcsph.diagnostics.probes as probes

    seen = {}

    def spy(point, pos, pressure, volume, h, kernel="cubic", boxes=None, planes=None, density=None, gravity=None):
        seen["planes"], seen["boxes"] = planes, boxes
        return 0.0

    case = tiny_obstacle_case(0.001)
    sim = Simulation.from_case(case)
    monkeypatch.setattr(probes, "pressure_at", spy)
    ProbeSampler(case).sample(sim)
    assert seen["planes"] is sim.planes and seen["boxes"] is sim.boxes


def tiny_obstacle_case(t_end: float):
    """dam-break-obstacle at 22.8 mm (500 particles), probes every 5 steps."""
    return with_spacing(load_case("dam-break-obstacle", [f"solver.t_end={t_end}", "probes.every=5e-4",
                                                         "output.snapshot_every=1e-3", "output.vtk=false"]),
                        0.0228)


def test_run_writes_probes_csv(tmp_path):
    case = tiny_obstacle_case(0.002)
    summary = run_case(case, tmp_path, progress=False, figures=False)
    data = read_timeseries(tmp_path / "probes.csv")
    assert list(data) == ["t", "h_x0.20", "p_front"] == ProbeSampler(case).columns()
    assert np.allclose(data["t"], [0.0, 5e-4, 1e-3, 1.5e-3, 2e-3])
    assert np.all(np.isnan(data["h_x0.20"])) and np.all(np.isnan(data["p_front"]))  # the water is far away
    assert summary["probes_csv"] == str(tmp_path / "probes.csv")


def test_probes_csv_after_resume_is_the_same(tmp_path):
    """Interrupted at 10 steps and resumed to 20: the same probes.csv as an uninterrupted run (a gauge and
    a probe in the water, so that the values are not NaN)."""
    extra = ["probes.gauges[0].x=0.05", "probes.pressure[0].point=[0.0, 0.114, 0.05]"]
    case = with_spacing(load_case("dam-break-obstacle", ["solver.t_end=0.002", "probes.every=5e-4",
                                                         "output.snapshot_every=1e-3", "output.vtk=false",
                                                         *extra]), 0.0228)
    run_case(case, tmp_path / "whole", progress=False, figures=False)
    run_case(case, tmp_path / "parts", t_end=0.001, progress=False, figures=False)
    run_case(case, tmp_path / "parts", resume=True, progress=False, figures=False)
    whole = (tmp_path / "whole" / "probes.csv").read_text()
    assert (tmp_path / "parts" / "probes.csv").read_text() == whole
    data = read_timeseries(tmp_path / "whole" / "probes.csv")
    assert np.all(np.isfinite(data["h_x0.20"])) and np.all(data["p_front"] > 0)
    assert data["h_x0.20"][0] == pytest.approx(0.228, abs=0.05 * 0.0228)  # the fluid-fraction rule


# --------------------------------------------------------------------------------------------------
# Fluid-fraction gauge
# --------------------------------------------------------------------------------------------------
def _fraction_height(pos, x, y, dx=DX, top=1.5, floor=0.0, **walls):
    vol, h = np.full(len(pos), dx ** 3), np.full(len(pos), 1.2 * dx)
    return fluid_fraction_height(pos, vol, h, x, y, dx, floor, top, "cubic", **walls)


def _block(lo, hi, dx=DX):
    axes = [np.arange(a + dx / 2, b - 1e-9, dx) for a, b in zip(lo, hi)]
    return np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)


@pytest.mark.parametrize("x, y", [(0.5, 0.5), (0.37, 0.55), (0.62, 0.41)])
def test_fluid_fraction_gauge_reads_the_depth_of_still_water(still, x, y):
    sim, f, volume, _ = still
    height = fluid_fraction_height(f["position"], volume, f["smoothing_length"], x, y, DX, 0.0, 1.5,
                                   sim.case.solver.kernel)
    assert height == pytest.approx(1.0, abs=0.05 * DX)


def test_fluid_fraction_is_one_inside_and_a_half_at_the_surface():
    pos = _block((-1.0, -1.0, 0.0), (1.0, 1.0, 1.0))
    z, phi = fluid_fraction_profile(pos, np.full(len(pos), DX ** 3), np.full(len(pos), 1.2 * DX), 0.0, 0.0,
                                    0.0, 1.5, 0.25 * DX)
    assert np.allclose(phi[(z > 0.3) & (z < 0.7)], 1.0, atol=0.01)
    assert np.interp(1.0, z, phi) == pytest.approx(0.5, abs=0.02)
    assert np.all(phi[z > 1.0 + 2.4 * DX] == 0.0)


def test_fluid_fraction_gauge_ignores_droplets_and_reports_dry():
    water = _block((-1.0, -1.0, 0.0), (1.0, 1.0, 0.5))
    droplet = np.array([[0.0, 0.0, 0.9]])
    small = _block((-0.1, -0.1, 0.9), (0.1, 0.1, 1.0))           # 4 particles in the air
    base = _fraction_height(water, 0.0, 0.0)
    assert base == pytest.approx(0.5, abs=0.05 * DX)
    assert _fraction_height(np.vstack([water, droplet]), 0.0, 0.0) == pytest.approx(base, abs=1e-12)
    assert _fraction_height(np.vstack([water, small]), 0.0, 0.0) == pytest.approx(base, abs=1e-12)
    assert math.isnan(_fraction_height(droplet, 0.0, 0.0))
    assert math.isnan(_fraction_height(water, 5.0, 5.0))


def test_fluid_fraction_gauge_reads_the_top_of_a_plunging_breaker():
    """Water 0.3 deep on the floor, an air cavity 0.3-0.6, a sheet 0.6-0.9 above: the top of the water is
    0.9 (a wave probe's reading); the column rule stops at the cavity (0.3)."""
    lower = _block((-1.0, -1.0, 0.0), (1.0, 1.0, 0.3))
    sheet = _block((-1.0, -1.0, 0.6), (1.0, 1.0, 0.9))
    pos = np.vstack([lower, sheet])
    assert _fraction_height(pos, 0.0, 0.0) == pytest.approx(0.9, abs=0.05 * DX)
    assert gauge_height(pos, 0.0, 0.0, DX) == pytest.approx(0.3)


def test_fluid_fraction_gauge_over_an_obstacle_starts_from_its_top():
    """A box top at 0.3 under the gauge: the line starts there; particles under an overhang are not seen."""
    boxes = np.array([[-0.2, -0.2, 0.0, 0.2, 0.2, 0.3]])
    water = _block((-1.0, -1.0, 0.0), (1.0, 1.0, 0.6))
    water = water[~((np.abs(water[:, 0]) < 0.2) & (np.abs(water[:, 1]) < 0.2) & (water[:, 2] < 0.3))]
    assert _fraction_height(water, 0.0, 0.0, boxes=boxes) == pytest.approx(0.6, abs=0.05 * DX)
    below = water[water[:, 2] < 0.3]                               # water beside the box only: the line over
    assert math.isnan(_fraction_height(below, 0.0, 0.0, boxes=boxes))   # the box top is dry


def test_sparse_moving_column_does_not_drop():
    dx, depth = 0.05, 0.3
    rng = np.random.default_rng(3)
    lattice = _block((-0.3, -0.3, 0.0), (0.3, 0.3, depth), dx)
    keep_fraction = 0.7
    new, old = [], []
    for k in range(300):
        shift = np.array([0.37 * dx * k, 0.23 * dx * k, 0.0]) % dx          # the column moves under the gauge
        keep = rng.random(len(lattice)) < keep_fraction
        pos = (lattice + shift + rng.uniform(-0.3, 0.3, lattice.shape) * dx)[keep]
        vol, h = np.full(len(pos), dx ** 3 / keep_fraction), np.full(len(pos), 1.2 * dx)
        new.append(fluid_fraction_height(pos, vol, h, 0.0, 0.0, dx, 0.0, 1.0))
        old.append(gauge_height(pos, 0.0, 0.0, dx))
    new, old = np.array(new), np.array(old)
    print(f"fluid fraction: {new.min():.3f}-{new.max():.3f} m; column: {np.nanmin(old):.3f}-{np.nanmax(old):.3f} m, "
          f"{np.sum(~(old >= depth - 2 * dx))} of {len(old)} samples below D - 2 dx")
    assert np.all(np.isfinite(new)) and np.all(np.abs(new - depth) < 1.5 * dx)
    assert np.sum(~(old >= depth - 2 * dx)) >= 1                             # the old rule does drop here


@pytest.mark.parametrize("rule", ["fluid-fraction", "column"])
def test_sampler_applies_the_gauge_rule(still, rule):
    sim, f, volume, _ = still
    case = sim.case.model_copy(update={"probes": sim.case.probes.model_copy(update={
        "gauge_rule": rule, "gauges": (GaugePoint(name="h", x=0.5, y=0.5),)})})
    reading = ProbeSampler(case).sample(sim)["h"]
    expected = (gauge_height(f["position"], 0.5, 0.5, DX) if rule == "column" else
                fluid_fraction_height(f["position"], volume, f["smoothing_length"], 0.5, 0.5, DX, 0.0, 1.5,
                                      sim.case.solver.kernel))
    assert reading == pytest.approx(expected, rel=1e-12)


def test_gauge_rule_is_validated():
    with pytest.raises(InputError, match="probes.gauge_rule"):
        load_case("dam-break-obstacle", ["probes.gauge_rule=highest"])
    with pytest.raises(InputError, match="probes.every"):
        load_case("dam-break-obstacle", ["probes.every=-1"])


def test_every_step_sampling_and_probe_statistics_in_the_summary(tmp_path):
    """probes.every = 0: one row per step; summary.json: peak, impulse, moving averages of each probe."""
    extra = ["probes.gauges[0].x=0.05", "probes.pressure[0].point=[0.0, 0.114, 0.05]", "probes.every=0"]
    case = with_spacing(load_case("dam-break-obstacle", ["solver.t_end=0.001", "output.snapshot_every=1e-3",
                                                         "output.vtk=false", *extra]), 0.0228)
    summary = run_case(case, tmp_path, progress=False, figures=False)
    data = read_timeseries(tmp_path / "probes.csv")
    assert np.allclose(data["t"], np.arange(11) * 1e-4)
    stats = summary["probes"]["p_front"]
    assert stats["peak_Pa"] == pytest.approx(np.max(data["p_front"]))
    assert stats["peak_time_s"] == pytest.approx(data["t"][np.argmax(data["p_front"])])
    assert stats["impulse_Pa_s"] == pytest.approx(np.trapezoid(data["p_front"], data["t"]), rel=1e-9)
    assert set(summary["probes"]["h_x0.20"]) == {"highest_m", "highest_time_s", "wet_from_s"}


# --------------------------------------------------------------------------------------------------
# Pressure statistics (rbcsph.analysis.probes.pressure_summary), against answers worked out by hand
# --------------------------------------------------------------------------------------------------
def _triangle(amplitude=2000.0, t0=0.3, half=0.02, dt=1e-4):
    """p = A (1 - |t - t0| / w) for |t - t0| < w, dry (NaN) elsewhere, on 0..0.6 s."""
    t = np.arange(6001) * dt
    p = amplitude * (1.0 - np.abs(t - t0) / half)
    return t, np.where(np.abs(t - t0) < half - 1e-12, p, np.nan)


def test_peak_and_impulse_of_a_triangle():
    """Peak A at t0; impulse A w (the area of the triangle; the trapezoid rule is exact on a polyline
    sampled at its corners, and the dry ends add nothing), wet for 2 w less one sample at each end."""
    from rbcsph.analysis.probes import pressure_summary

    t, p = _triangle()
    s = pressure_summary(t, p)
    assert s["peak_Pa"] == pytest.approx(2000.0) and s["peak_time_s"] == pytest.approx(0.3)
    # wet samples from t0 - w + dt to t0 + w - dt: the triangle less its two end pieces of width dt
    assert s["impulse_Pa_s"] == pytest.approx(2000.0 * 0.02 - 2 * 0.5 * 1e-4 * (2000.0 * 1e-4 / 0.02), rel=1e-9)
    assert s["wet_time_s"] == pytest.approx(0.04 - 2e-4) and s["wet_from_s"] == pytest.approx(0.2801)
    assert s["lowest_Pa"] == pytest.approx(2000.0 * 1e-4 / 0.02)


def test_moving_average_peaks_of_a_triangle():
    """A centred average over W of a triangle of half-width w peaks at t0 with A (1 - W / (4 w)) (the mean
    of 1 - |s|/w over |s| <= W/2); sampled at dt the discrete mean is A (1 - dt n (n + 1) / ((2n + 1) w))
    with n = W / (2 dt) samples each side."""
    from rbcsph.analysis.probes import pressure_summary

    t, p = _triangle()
    s = pressure_summary(t, p)
    for window, key in ((0.005, "avg_5ms"), (0.010, "avg_10ms")):
        n = round(window / 2e-4)
        discrete = 2000.0 * (1.0 - 1e-4 * n * (n + 1) / ((2 * n + 1) * 0.02))
        assert s[f"{key}_peak_Pa"] == pytest.approx(discrete, rel=1e-9)
        assert s[f"{key}_peak_Pa"] == pytest.approx(2000.0 * (1.0 - window / 0.08), rel=2e-3)
        assert s[f"{key}_peak_time_s"] == pytest.approx(0.3)


def test_moving_average_of_a_sine():
    """sin(omega t) averaged over W is sin(omega t) sin(omega W / 2) / (omega W / 2): at 100 Hz the 5-ms
    average peaks at 2/pi. Ten periods between quiet water (0 Pa) on both sides, so that no window is cut
    by the ends of the series; the 10-ms average (one period) is 0 inside and at most 1/pi where its window
    takes half a period and half the quiet water."""
    from rbcsph.analysis.probes import pressure_summary

    t = np.arange(20001) * 1e-5
    p = np.where((t >= 0.05) & (t <= 0.15), 1000.0 * np.sin(2 * np.pi * 100.0 * (t - 0.05)), 0.0)
    s = pressure_summary(t, p)
    assert s["peak_Pa"] == pytest.approx(1000.0, rel=1e-6)
    # sampled: the mean of 2n + 1 samples of a sine is the sine times sin((2n + 1) x / 2) / ((2n + 1) sin(x / 2)),
    # x = omega dt, n = 250 samples each side of the 5-ms window's centre
    x = 2 * np.pi * 100.0 * 1e-5
    assert s["avg_5ms_peak_Pa"] == pytest.approx(1000.0 * np.sin(501 * x / 2) / (501 * np.sin(x / 2)), rel=1e-6)
    assert s["avg_5ms_peak_Pa"] == pytest.approx(1000.0 * 2 / np.pi, rel=3e-3)
    assert s["avg_10ms_peak_Pa"] == pytest.approx(1000.0 / np.pi, rel=3e-3)
    assert s["impulse_Pa_s"] == pytest.approx(0.0, abs=1e-6)     # whole periods


def test_statistics_of_a_dry_or_coarse_probe():
    from rbcsph.analysis.probes import pressure_summary

    t = np.arange(100) * 1e-3
    dry = pressure_summary(t, np.full(100, np.nan))
    assert math.isnan(dry["peak_Pa"]) and dry["impulse_Pa_s"] == 0.0 and dry["wet_from_s"] is None
    coarse = pressure_summary(np.arange(10) * 0.01, np.ones(10))
    assert coarse["peak_Pa"] == 1.0 and math.isnan(coarse["avg_5ms_peak_Pa"])   # 10 ms samples: no 5 ms average
    assert coarse["impulse_Pa_s"] == pytest.approx(0.09)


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


# --------------------------------------------------------------------------------------------------
# The kernel-sum rule: nothing where sum_b V_b W is below 0.5 of the support's open part
# --------------------------------------------------------------------------------------------------
def test_open_support_of_walls_normal_to_the_axes():
    """The open part of the support (rbcsph.diagnostics.probes.open_support) is 1 away from the walls and,
    by symmetry of the kernel, exactly 1/2 on a wall, 1/4 on an edge, 1/8 in a corner; 0 inside a box."""
    from rbcsph.diagnostics.probes import open_support

    tank = make_planes([[0.0, 0.0, 0.0]] * 3, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    assert open_support((0.5, 0.5, 0.5), 0.1, "cubic", planes=tank) == pytest.approx(1.0, abs=1e-12)
    assert open_support((0.0, 0.5, 0.5), 0.1, "cubic", planes=tank) == pytest.approx(0.5, abs=1e-12)
    assert open_support((0.0, 0.0, 0.5), 0.1, "wendland-c2", planes=tank) == pytest.approx(0.25, abs=1e-12)
    assert open_support((0.0, 0.0, 0.0), 0.1, "cubic", planes=tank) == pytest.approx(0.125, abs=1e-12)
    box = np.array([[0.4, 0.4, 0.4, 0.6, 0.6, 0.6]])
    assert open_support((0.4, 0.5, 0.5), 0.05, "cubic", boxes=box) == pytest.approx(0.5, abs=1e-12)
    assert open_support((0.5, 0.5, 0.5), 0.05, "cubic", boxes=box) == 0.0


def _kernel_sum(still, point):
    from rbcsph.diagnostics.probes import _shepard_sums
    from rbcsph.physics.kernels import kernel_info

    sim, f, volume, _ = still
    info = kernel_info(sim.case.solver.kernel)
    pos = f["position"]
    return _shepard_sums(*point, pos, volume, f["pressure"], f["smoothing_length"], np.arange(len(pos)),
                         info.kid, info.support)[1]


def test_probe_in_the_air_reads_nan():
    """Particles within the support of a probe above the water but their kernel sum below 0.5: NaN (the
    rule before read the few particles in reach). The water of the fixture's tank, 0.35 dx above its free
    surface (the top centres + dx/2): within the support of the top layers, a kernel sum between 0 and 0.5."""
    case = Case(name="still", tank=Tank(size=(1.0, 1.0, 1.5), open_top=True),
                fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(1.0, 1.0, 1.0), spacing=DX),),
                solver=Solver(dt=1e-4, t_end=0.01),
                probes={"pressure": [{"name": "air", "point": (0.5, 0.5, 1.0 + 0.35 * DX)},
                                     {"name": "water", "point": (0.5, 0.5, 0.5)}]})
    sim = Simulation.from_case(case)
    f = sim.fields()
    still = (sim, f, sim.state.mass[np.argsort(sim.state.ids)] / f["density"], free_surface_height(case))
    assert 0.0 < _kernel_sum(still, (0.5, 0.5, 1.0 + 0.35 * DX)) < 0.5
    row = ProbeSampler(case).sample(sim)
    assert math.isnan(row["air"])
    assert row["water"] == pytest.approx(RHO0 * G * (still[3] - 0.5), rel=4e-4)


@pytest.mark.parametrize("point", [(0.5, 0.5, 0.5), (0.5, 0.5, 0.0), (0.0, 0.5, 0.3), (1.0, 0.0, 0.2)])
def test_probe_in_still_water_reads_the_hydrostatic_value(still, point):
    """The sampler's reading (the case's hydrostatic rule, its walls) of still water is rho0 g (H - z) inside,
    on the floor, on a side wall and on an edge, where the kernel sum is only about the open part of the
    support (1/2 on a wall, 1/4 on an edge): the 0.5 rule is taken relative to that part, so the sensors
    on a wall read the water in contact with them."""
    from rbcsph.diagnostics.probes import PROBE_KERNEL_SUM_MIN, open_support

    sim = still[0]
    case = sim.case.model_copy(update={"probes": sim.case.probes.model_copy(update={
        "pressure": (PressurePoint(name="p", point=point),)})})
    reading = ProbeSampler(case).sample(sim)["p"]
    assert reading == pytest.approx(RHO0 * G * (still[3] - point[2]), rel=4e-4)
    open_part = open_support(point, sim.const.h0, sim.case.solver.kernel, sim.boxes, sim.planes)
    assert _kernel_sum(still, point) >= PROBE_KERNEL_SUM_MIN * open_part
    if point[0] in (0.0, 1.0) or point[2] == 0.0:
        assert open_part <= 0.5 + 1e-12


def test_moving_averages_count_a_dry_sample_as_the_air():
    """In the 5- and 10-ms averages of summary.json a dry sample (NaN) is 0 Pa: one wet sample of 1000 Pa
    among dry ones, sampled every 1e-4 s, averages to 1000 / 51 over 5 ms and 1000 / 101 over 10 ms (the
    mean of the wet samples alone would be 1000 Pa); a probe never wet has no average."""
    from rbcsph.analysis.probes import pressure_summary

    t = np.arange(1001) * 1e-4
    p = np.full(len(t), np.nan)
    p[500] = 1000.0
    s = pressure_summary(t, p)
    assert s["peak_Pa"] == 1000.0
    assert s["avg_5ms_peak_Pa"] == pytest.approx(1000.0 / 51, rel=1e-9)
    assert s["avg_10ms_peak_Pa"] == pytest.approx(1000.0 / 101, rel=1e-9)
    assert math.isnan(pressure_summary(t, np.full(len(t), np.nan))["avg_5ms_peak_Pa"])
