"""Typed, frozen configuration of a run, loaded from TOML case files.

Every field documents its meaning, unit and default (the case-file reference in ``docs/case-files.md`` is
generated from these models, so it cannot drift). Unknown keys are refused. Lengths are metres, times
seconds, densities kg/m^3, pressures Pa. The models only check each value on its own and the simple
relations between them; the geometric checks (a fluid block inside the tank, clear of obstacles) and the
stability limits are in :func:`rbcsph.config.case_files.validate_case`.

Types are strict (pydantic strict mode), in case files, ``--set`` and Python alike: a number is a number
(an integer is accepted where a float is expected, ``dt = 1`` is ``dt = 1.0``), a flag is a boolean, a
name is a string; ``true`` is not 1 and ``"1e-4"`` is not 1e-4. NaN and infinity are refused for every
float. Arrays may be given as lists or tuples (TOML arrays are lists), their items strictly typed.

Three keys of :class:`Solver` only work together: ``wall_model``, ``kernel_correction`` and ``tension_limit``;
with them goes the density diffusion (``delta_sph.form``, ``delta_sph.delta``).
``solver.recipe`` names a measured set of these (:data:`RECIPES`): this project's ("rbcsph", the
default) or the paper's ("paper"); each of these keys left out of a case takes its recipe's value, and
one given in the case overrides it.

This module holds the case and its geometry, physics, output and probes; ``[solver]`` and its tables are in
:mod:`rbcsph.config.solver_models`, the recipes in :mod:`rbcsph.config.recipes`, the base model and the
array types in :mod:`rbcsph.config.base`. Every model, the recipes' table and :data:`MAX_STEPS` can be
imported from here.
"""

from __future__ import annotations

import math
from typing import Literal, Optional

from pydantic import BaseModel, Field, model_validator

from rbcsph.config.base import MAX_STEPS, MAX_STEPS_TEXT, Array, Frozen, Vec3
from rbcsph.config.recipes import (DEFAULT_RECIPE, RECIPE_KEYS, RECIPES, UNSET_WORD, recipe_value,
                                   recipe_values)
from rbcsph.config.solver_models import ArtificialPressure, ArtificialViscosity, DeltaSPH, Shifting, Solver

__all__ = ["Case", "Tank", "Motion", "FluidBlock", "Surface", "BoxObstacle", "Plane", "Physics", "Output",
           "GaugeProbe", "PressureProbe", "Probes", "with_spacing", "SURFACE_MAX_ELEVATION",
           "SURFACE_MAX_SLOPE",
           # of rbcsph.config.solver_models, rbcsph.config.recipes and rbcsph.config.base, so that every model
           # and the recipes' table are at hand here
           "Solver", "ArtificialViscosity", "ArtificialPressure", "DeltaSPH", "Shifting", "RECIPES",
           "DEFAULT_RECIPE", "RECIPE_KEYS", "UNSET_WORD", "recipe_value", "recipe_values", "MAX_STEPS", "Array",
           "Vec3"]


class Motion(Frozen):
    """Prescribed rigid motion of a wall (rbcsph.walls.motion, docs/moving-walls.md): a translation and a rotation by
    an angle about an axis through a point, as a sine, a constant rate (linear) or a table. The wall is where
    the case file puts it at t = 0; keys of another kind are refused."""

    kind: Literal["sine", "linear", "acceleration", "table"] = Field(
        description="'sine': d = amplitude sin(2 pi t / period + phase) (minus its value at t = 0), ramped in "
        "over 'ramp' seconds; 'linear': constant velocity and angular velocity, reached smoothly over 'ramp' "
        "seconds; 'acceleration': from rest, a constant translational acceleration reached smoothly over 'ramp' "
        "seconds; 'table': a CSV of time against displacement and angle, interpolated by a cubic spline")
    amplitude: Vec3 = Field((0.0, 0.0, 0.0), description="sine: translation amplitude (x, y, z) [m]")
    angle_amplitude: float = Field(0.0, description="sine: rotation amplitude about 'axis' [deg]")
    period: Optional[float] = Field(None, gt=0, description="sine: period [s] (required for kind = 'sine')")
    phase: float = Field(0.0, description="sine: phase [deg]")
    velocity: Vec3 = Field((0.0, 0.0, 0.0), description="linear: translation velocity (x, y, z) [m/s]")
    angular_velocity: float = Field(0.0, description="linear: angular velocity about 'axis' [deg/s]")
    acceleration: Vec3 = Field((0.0, 0.0, 0.0), description="acceleration: translational acceleration "
                               "(x, y, z) [m/s^2], from rest")
    ramp: float = Field(0.0, ge=0, description="sine, linear, acceleration: ramp-up time [s] of the smooth start "
                        "10 s^3 - 15 s^4 + 6 s^5 (s = t / ramp), continuous velocity and acceleration; 0: none "
                        "(the motion starts at once, e.g. a tank already moving at t = 0)")
    table: Optional[str] = Field(None, description="table: path of a CSV file (relative to the working "
                                 "directory) with columns t (s), dx, dy, dz (m) and optionally angle (deg) "
                                 "(an optional header line, '#' comments); displacement and angle 0 at t = 0; "
                                 "before the first and after the last row the wall rests at the end value")
    centre: Vec3 = Field((0.0, 0.0, 0.0), description="a point of the rotation axis at t = 0 [m] (carried by "
                         "the translation)")
    axis: Vec3 = Field((0.0, 1.0, 0.0), description="direction of the rotation axis (normalised by the program); "
                       "a positive angle turns by the right-hand rule")

    @model_validator(mode="after")
    def _keys_of_kind(self):
        own = {"sine": {"amplitude", "angle_amplitude", "period", "phase", "ramp"},
               "linear": {"velocity", "angular_velocity", "ramp"}, "acceleration": {"acceleration", "ramp"},
               "table": {"table"}}[self.kind]
        common = {"kind", "centre", "axis"}
        # a key of another kind with a value of its own would be ignored: refused (its default, as a dump of
        # the case writes it, is harmless)
        for key in [k for k in type(self).model_fields if k not in own | common
                    and getattr(self, k) != type(self).model_fields[k].default]:
            raise ValueError(f"{key} = {getattr(self, key)!r} is not used by kind = {self.kind!r} (its keys: "
                             f"{', '.join(sorted(own))}); remove it or change kind")
        if self.kind == "sine" and self.period is None:
            raise ValueError("kind = 'sine' needs period [s]")
        if self.kind == "table" and not self.table:
            raise ValueError("kind = 'table' needs table = 'path/to/motion.csv'")
        if math.hypot(*self.axis) == 0.0:
            raise ValueError("axis = (0, 0, 0) has no direction")
        return self


class Tank(Frozen):
    """The tank: the box [origin, origin + size], its six walls reflective (the top one optional)."""

    size: Vec3 = Field(description="tank lengths (x, y, z) [m]; each > 0")
    origin: Vec3 = Field((0.0, 0.0, 0.0), description="corner of the tank with the smallest coordinates [m]")
    open_top: bool = Field(False, description="true: no wall at the top (z = origin + size_z)")
    motion: Optional[Motion] = Field(None, description="prescribed rigid motion of the tank (its walls move "
                                     "together; the fluid starts at rest relative to the tank); none: at rest")

    @model_validator(mode="after")
    def _positive(self):
        for axis, length in enumerate(self.size):
            if not length > 0:
                raise ValueError(f"tank.size[{axis}] = {length} must be > 0")
        return self


class _Box(Frozen):
    """An axis-aligned box [lo, hi] (lo < hi on every axis)."""

    lo: Vec3 = Field(description="lower corner [m]")
    hi: Vec3 = Field(description="upper corner [m]")

    @model_validator(mode="after")
    def _ordered(self):
        for axis, (a, b) in enumerate(zip(self.lo, self.hi)):
            if not b > a:
                raise ValueError(f"hi[{axis}] = {b} must be > lo[{axis}] = {a}")
        return self


class Surface(Frozen):
    """Initial free-surface elevation eta of a fluid block about its top hi_z, along one horizontal axis s (x or
    y), zero on average over the block: 'cosine', eta = amplitude cos(mode pi (s - lo_s) / (hi_s - lo_s)) (the
    standing mode of that number in a tank whose end walls are the block's ends), or 'slope', eta = slope (s -
    (lo_s + hi_s)/2) (a tilted plane). Each lattice column is stretched vertically from the block's floor to
    its surface hi_z + eta, its particles' masses scaled with it, and the density starts hydrostatic under
    it (rbcsph.solver.setup). Standard form only."""

    kind: Literal["cosine", "slope"] = Field(description="'cosine' (a standing mode) or 'slope' (a tilted plane)")
    axis: Literal["x", "y"] = Field("x", description="the horizontal axis along which the surface varies")
    amplitude: float = Field(0.0, description="cosine: elevation amplitude [m] (at s = lo_s; negative: "
                             "lower there)")
    mode: int = Field(1, ge=1, le=1000, description="cosine: the mode number n (1: the first sloshing mode, "
                      "half a wavelength over the block)")
    slope: float = Field(0.0, description="slope: d eta / d s [-] (positive: higher at hi_s)")

    @model_validator(mode="after")
    def _keys_of_kind(self):
        own = {"cosine": {"amplitude", "mode"}, "slope": {"slope"}}[self.kind]
        for key in [k for k in ("amplitude", "mode", "slope") if k not in own
                    and getattr(self, k) != type(self).model_fields[k].default]:
            raise ValueError(f"{key} = {getattr(self, key)!r} is not used by kind = {self.kind!r} (its keys: "
                             f"{', '.join(sorted(own))}); remove it or change kind")
        return self

    def largest_elevation(self, length: float) -> float:
        """max |eta| over a block of ``length`` along the axis [m]."""
        return abs(self.amplitude) if self.kind == "cosine" else 0.5 * abs(self.slope) * length

    def largest_slope(self, length: float) -> float:
        """max |d eta / d s| over a block of ``length`` along the axis [-]."""
        return abs(self.amplitude) * self.mode * math.pi / length if self.kind == "cosine" else abs(self.slope)


#: The surface of a fluid block may rise or fall by at most this fraction of the block's depth ...
SURFACE_MAX_ELEVATION = 0.25
#: ... and slope by at most this (the stretched lattice columns stay within a quarter spacing of their
#: neighbours, so that the free-surface marking of rbcsph.physics.free_surface finds the top layer only).
SURFACE_MAX_SLOPE = 0.25


class FluidBlock(_Box):
    """A box of fluid filled with particles on a cubic lattice, the first at lo + spacing/2."""

    spacing: float = Field(gt=0, description="distance between neighbouring particles [m]")
    surface: Optional[Surface] = Field(None, description="initial free-surface elevation about hi_z (none: "
                                       "flat at hi_z)")
    velocity: Vec3 = Field((0.0, 0.0, 0.0), description="initial velocity of every particle of the block "
                           "[m/s] (default at rest; e.g. a block of water thrown at a wall, rbcsph validate "
                           "wall-impact)")

    @model_validator(mode="after")
    def _surface_fits(self):
        if self.surface is None:
            return self
        k = "xy".index(self.surface.axis)
        length, depth = self.hi[k] - self.lo[k], self.hi[2] - self.lo[2]
        rise, slope = self.surface.largest_elevation(length), self.surface.largest_slope(length)
        if rise > SURFACE_MAX_ELEVATION * depth:
            raise ValueError(f"surface: the elevation reaches {rise:.4g} m, more than {SURFACE_MAX_ELEVATION:g} "
                             f"of the block's depth hi[2] - lo[2] = {depth:.4g} m; make it smaller")
        if slope > SURFACE_MAX_SLOPE:
            raise ValueError(f"surface: the slope reaches {slope:.4g}, more than {SURFACE_MAX_SLOPE:g}; make it "
                             "smaller")
        if depth < 1.5 * self.spacing:  # fewer than 2 centres in a column (setup.lattice rounds)
            raise ValueError(f"surface: the block is {depth:.4g} m deep, less than 2 spacings of {self.spacing:g} "
                             "m; a surface elevation needs at least 2 particles in each column")
        return self

    @property
    def highest_top(self) -> float:
        """The highest point of the block's free surface, hi_z + max eta [m]."""
        if self.surface is None:
            return self.hi[2]
        k = "xy".index(self.surface.axis)
        return self.hi[2] + self.surface.largest_elevation(self.hi[k] - self.lo[k])


class BoxObstacle(_Box):
    """A solid box inside the tank (fluid flows around it; its faces are reflective walls)."""

    motion: Optional[Motion] = Field(None, description="prescribed motion of the box (translation only: it stays "
                                     "axis-aligned); none: at rest")


class Plane(Frozen):
    """An extra reflective wall plane (e.g. an inclined floor): a point of it and its normal into the fluid.
    With solver.wall_model = 'boundary-integral' a plane must be normal to an axis where it cuts the tank
    (an inclined one is refused there: use 'collisions')."""

    point: Vec3 = Field(description="a point of the plane [m]")
    normal: Vec3 = Field(description="normal pointing into the fluid (normalised by the program)")
    motion: Optional[Motion] = Field(None, description="prescribed motion of the plane (translation only, e.g. "
                                     "a piston wave maker); none: at rest")

    @model_validator(mode="after")
    def _nonzero(self):
        if math.hypot(*self.normal) == 0.0:
            raise ValueError("normal = (0, 0, 0) has no direction")
        return self


class Physics(Frozen):
    """Physical constants of the fluid."""

    rho0: float = Field(1000.0, ge=1e-100, le=1e100, description="reference density [kg/m^3] (water at 20 C). "
                        "The flow does not depend on it (it scales the masses and pressures), but beyond these "
                        "bounds rho^2 in the sums leaves the floating-point range (measured: 1e-200 gives NaN at "
                        "the first step, 1e200 a wrong flow); outside [0.01, 1e5], far from any fluid, a "
                        "warning")
    nu: float = Field(1.0e-6, ge=0, description="kinematic viscosity [m^2/s] (water at 20 C)")
    gravity: Vec3 = Field((0.0, 0.0, -9.81), description="gravitational acceleration [m/s^2]; the initial "
                          "hydrostatic density assumes it along -z, and the modified form requires it there")


class Output(Frozen):
    """What is written and how often."""

    snapshot_every: float = Field(0.02, gt=0, description="interval between snapshots (VTK, HDF5) [s]; one "
                                  "longer than solver.t_end writes the first and the last state only; at most "
                                  f"{MAX_STEPS_TEXT} steps of solver.dt")
    timeseries_every: float = Field(0.005, gt=0, description="interval between time-series rows [s]; at most "
                                    f"{MAX_STEPS_TEXT} steps of solver.dt")
    vtk: bool = Field(True, description="write the ParaView series (.pvd + .vtu)")
    hdf5: bool = Field(True, description="write snapshots.h5 (also used by --resume)")
    figures: bool = Field(True, description="draw the case's figures at the end")
    energy: bool = Field(True, description="the energy budget in timeseries.csv (potential, internal, and the "
                         "energy removed by each numerical term and stage) and energy.png (rbcsph.diagnostics.energy). "
                         "With solver.device = 'cuda' it defaults to false and true is refused (the budget hooks "
                         "into the CPU step's stages)")
    energy_every: Optional[float] = Field(
        None, gt=0, description="interval between evaluations of the powers of the numerical terms [s] (each "
        "costs a few rate sweeps; integrated by the rectangle rule); default timeseries_every; solver.dt: "
        "every step. The collisions and the Shepard filter are counted exactly at every step")
    view_frame: Literal["tank", "lab"] = Field(
        "tank", description="frame of the side views and the animation (GIF) of the case's figures: 'tank' "
        "(the particles relative to the tank, its outline fixed: the water's motion in the tank) or 'lab' (as "
        "they are, the tank's outline drawn where it is at each instant); the same for a tank at rest "
        "(rbcsph.analysis.views, docs/moving-walls.md)")


class GaugeProbe(Frozen):
    """Water-height gauge at (x, y): the free-surface height there."""

    name: str = Field(description="column name in probes.csv")
    x: float = Field(description="x of the gauge [m]")
    y: float = Field(description="y of the gauge [m]")


class PressureProbe(Frozen):
    """Pressure probe at a point (on a wall or obstacle face, or inside the fluid)."""

    name: str = Field(description="column name in probes.csv")
    point: Vec3 = Field(description="position [m]")


class Probes(Frozen):
    """Probes sampled into probes.csv."""

    frame: Literal["tank", "lab"] = Field(
        "tank", description="where the probes are fixed: 'tank' (their coordinates are in the tank's frame, "
        "where the case file puts the tank at t = 0: they move and turn with a moving tank, as sensors mounted "
        "on it; a gauge's line stays vertical in the tank) or 'lab' (fixed points of the lab); the same for a "
        "tank at rest (rbcsph.diagnostics.probes, docs/moving-walls.md)")

    every: float = Field(0.005, ge=0, description="sampling interval [s]; 0: every time step (also any interval "
                         f"up to solver.dt); at most {MAX_STEPS_TEXT} steps of solver.dt")
    gauges: Array[GaugeProbe] = Field((), description="water-height gauges")
    pressure: Array[PressureProbe] = Field((), description="pressure probes")
    pressure_rule: Literal["hydrostatic", "shepard"] = Field(
        "hydrostatic", description="how a pressure probe reads the particles: 'hydrostatic' (each particle's "
        "pressure carried to the probe point by its own weight, P_b + rho_b g.(x - x_b), then Shepard-averaged: "
        "exact for a fluid at rest at any point, on a wall too, where the particles in reach lie on one side; "
        "the wall pressure of wall_model = 'boundary-integral') or 'shepard' (the plain Shepard average of P_b, "
        "which on a wall reads the field about 0.6 spacings inside the fluid); rbcsph.diagnostics.probes")
    gauge_rule: Literal["fluid-fraction", "column"] = Field(
        "fluid-fraction", description="how a gauge reads the water height: 'fluid-fraction' (the highest point "
        "of its vertical line where the kernel-interpolated fluid fraction sum_b (m_b/rho_b) W is at least 0.5, "
        "the convention of common measure tools: under a plunging breaker the top of the water; droplets do not "
        "count) or 'column' (the highest particle within one spacing of the line connected to the floor by gaps "
        "of at most 2 spacings, plus half a spacing; the rule before); rbcsph.diagnostics.probes")


class Case(Frozen):
    """A whole case: geometry, fluid, physics, numerics, output, probes."""

    name: str = Field(description="case name (used in file names and summaries)")
    description: str = Field("", description="one line saying what the case is")
    kind: Literal["generic", "hydrostatic", "dam-break"] = Field(
        "generic", description="which checks and figures to produce at the end")
    tank: Tank
    fluid: Array[FluidBlock] = Field(min_length=1, description="fluid blocks (all with the same spacing)")
    obstacles: Array[BoxObstacle] = Field((), description="solid boxes inside the tank")
    planes: Array[Plane] = Field((), description="extra reflective planes")
    physics: Physics = Physics()
    solver: Solver = Solver()
    output: Output = Output()
    probes: Probes = Probes()

    @model_validator(mode="before")
    @classmethod
    def _energy_default(cls, data):
        """With ``solver.device = "cuda"`` an ``output.energy`` left out is false: the energy budget hooks into
        the CPU step's stages (given true, :func:`rbcsph.gpu.support.check_device_support` refuses it)."""
        if not isinstance(data, dict):
            return data
        solver = data.get("solver", {})
        device = solver.device if isinstance(solver, BaseModel) else \
            solver.get("device") if isinstance(solver, dict) else None
        if device != "cuda":
            return data
        output = data.get("output", {})
        if isinstance(output, BaseModel) and "energy" not in output.model_fields_set:
            return {**data, "output": output.model_copy(update={"energy": False})}
        if isinstance(output, dict) and "energy" not in output:
            return {**data, "output": {**output, "energy": False}}
        return data

    @model_validator(mode="after")
    def _one_spacing(self):
        # mass rho0 spacing^3, h, the particle radius, the free-surface marking, delta_p and the skin are
        # all set from one spacing (rbcsph.solver.setup): blocks of other spacings would get wrong masses
        for j, block in enumerate(self.fluid[1:], start=1):
            if block.spacing != self.fluid[0].spacing:
                raise ValueError(
                    f"fluid[{j}].spacing = {block.spacing!r} differs from fluid[0].spacing = "
                    f"{self.fluid[0].spacing!r}: all fluid blocks must have the same spacing (the particle "
                    "mass, h and the free-surface marking are set from one spacing)")
        return self

    @model_validator(mode="after")
    def _surfaces(self):
        top = self.tank.origin[2] + self.tank.size[2]
        for j, block in enumerate(self.fluid):
            if block.surface is None:
                continue
            if self.solver.formulation == "modified":
                raise ValueError(f'fluid[{j}].surface with solver.formulation = "modified": the modified '
                                 "pressure carries rho0 g (H - z) with a flat free surface H; use "
                                 'solver.formulation = "standard", or remove the surface')
            tol = 1e-9 * max(max(self.tank.size), 1.0)
            if block.hi[2] <= top + tol < block.highest_top:  # hi itself above the top: validate_case says so
                raise ValueError(f"fluid[{j}].surface: the surface reaches z = {block.highest_top:.6g} m, above "
                                 f"the tank's top z = {top:.6g} m")
        return self

    @model_validator(mode="after")
    def _modified_form_gravity(self):
        gx, gy, gz = self.physics.gravity
        if self.solver.formulation == "modified" and not (gx == 0.0 and gy == 0.0 and gz <= 0.0):
            raise ValueError(
                f"physics.gravity = [{gx!r}, {gy!r}, {gz!r}] with solver.formulation = \"modified\": the "
                "modified pressure P_mod = P - rho0 |g| (H - z) carries gravity along -z only; give "
                "gravity = [0, 0, -g], or use solver.formulation = \"standard\"")
        return self

    @property
    def spacing(self) -> float:
        """The initial spacing of the fluid blocks (one for all, see ``_one_spacing``) [m]."""
        return self.fluid[0].spacing


def with_spacing(case: Case, spacing: float) -> Case:
    """A copy of ``case`` with every fluid block at the given particle spacing [m] (``--spacing``)."""
    blocks = tuple(block.model_copy(update={"spacing": float(spacing)}) for block in case.fluid)
    return Case.model_validate({**case.model_dump(), "fluid": [b.model_dump() for b in blocks]})
