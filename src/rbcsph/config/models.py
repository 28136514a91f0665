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
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal, Optional, TypeVar

from pydantic import BaseModel, ConfigDict, Field, Strict, field_validator, model_validator

_T = TypeVar("_T")
#: An array: a TOML array (a list) or a tuple, of strictly typed items (``Strict(False)`` applies to the
#: container only, the items keep the models' strict mode).
Array = Annotated[tuple[_T, ...], Strict(False)]
Vec3 = Annotated[tuple[float, float, float], Strict(False)]


#: The measured recipes ``solver.recipe`` selects, each the value of the keys that only work together
#: (a key given in the case overrides its recipe's value). "rbcsph": the walls in the SPH sums, the
#: free-surface particles' kernel gradient corrected, and a tension limit of rho0 U^2 (the built-in dam-break,
#: dam-break-obstacle and hydrostatic; docs/validation.md, section 5); "paper": the paper's walls, which act
#: only through the collisions, no kernel-gradient correction and no tension limit (dam-break-paper). This is
#: the one table of them: ``rbcsph bench --wall-model`` and the tools use it through
#: :data:`rbcsph.config.case_files.WALL_RECIPES`, the case-file reference prints it.
#: The density diffusion is a recipe key too, by its two keys of ``[solver.delta_sph]`` (named with a dot:
#: each left out of the case's table takes its recipe's value): the Fourtakas form with delta = 0.1 in
#: "rbcsph" (docs/validation.md, last section), off in "paper". So are the kernel and h/dx: the paper's cubic
#: spline at h = 1.2 dx in "paper"; in "rbcsph" the Wendland C2 at 1.4 dx, on which the initial cubic lattice
#: under pressure is a stable equilibrium (at 1.2 dx of the cubic spline its shear modes grow: section 23).
RECIPES: dict[str, dict[str, Any]] = {
    "rbcsph": {"wall_model": "boundary-integral", "wall_gradient": "lattice", "wall_moment": "lattice",
               "gradient_normalisation": "lattice", "kernel_correction": "free-surface",
               "tension_limit": 1.0, "kernel": "wendland-c2", "h_factor": 1.4,
               "delta_sph.form": "fourtakas", "delta_sph.delta": 0.1},
    "paper": {"wall_model": "collisions", "wall_gradient": "exact", "wall_moment": "exact",
              "gradient_normalisation": "off", "kernel_correction": "off",
              "tension_limit": None, "kernel": "cubic", "h_factor": 1.2,
              "delta_sph.form": "molteni", "delta_sph.delta": 0.0},
}
#: The recipe of a case that does not name one: this project's.
DEFAULT_RECIPE = "rbcsph"
#: The keys a recipe sets, in the order of :data:`RECIPES`.
RECIPE_KEYS = tuple(RECIPES[DEFAULT_RECIPE])
#: An unset key of a recipe (``tension_limit`` of "paper") as a case file writes it (TOML has no null).
UNSET_WORD = "off"
#: The most steps a run or an output interval may span (``solver.t_end / solver.dt``, ...;
#: checked by :func:`rbcsph.config.case_files.validate_case`). The cheapest step rbcsph takes (8 particles, one
#: thread) costs 0.19 ms (measured), so 1e9 steps is at least two days; the paper's dam break is 6,000
#: steps. Beyond it a run cannot end, and far beyond (1e308 s) the step count is not even a number.
MAX_STEPS = 10 ** 9
_STEPS = "1e9"  # MAX_STEPS in the field descriptions
#: What each recipe is, for the description of ``solver.recipe``.
def recipe_value(solver, key: str):
    """The value of the recipe key ``key`` of :data:`RECIPES` (``"tension_limit"``, ``"delta_sph.form"``) in
    ``solver``."""
    value = solver
    for part in key.split("."):
        value = getattr(value, part)
    return value


def recipe_values(solver) -> dict[str, Any]:
    """``{key: value}`` of every recipe key in ``solver``, comparable with a table of :data:`RECIPES`."""
    return {key: recipe_value(solver, key) for key in RECIPE_KEYS}


_RECIPE_ABOUT = {"rbcsph": "this project's, closer to hydrostatics and to the experiment, docs/validation.md",
                 "paper": "the paper's"}


def _recipes_text() -> str:
    """``'rbcsph' (this project's...: wall_model = '...', ...) or 'paper' (...)``, from :data:`RECIPES`."""
    def shown(value):
        return repr(UNSET_WORD if value is None else value)
    return " or ".join(f"'{name}' ({_RECIPE_ABOUT[name]}: " + ", ".join(f"{key} = {shown(value)}"
                                                                       for key, value in table.items()) + ")"
                       for name, table in RECIPES.items())


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", validate_default=True, allow_inf_nan=False,
                              strict=True)


class Motion(_Frozen):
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


class Tank(_Frozen):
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


class _Box(_Frozen):
    """An axis-aligned box [lo, hi] (lo < hi on every axis)."""

    lo: Vec3 = Field(description="lower corner [m]")
    hi: Vec3 = Field(description="upper corner [m]")

    @model_validator(mode="after")
    def _ordered(self):
        for axis, (a, b) in enumerate(zip(self.lo, self.hi)):
            if not b > a:
                raise ValueError(f"hi[{axis}] = {b} must be > lo[{axis}] = {a}")
        return self


class Surface(_Frozen):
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


class Plane(_Frozen):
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


class Physics(_Frozen):
    """Physical constants of the fluid."""

    rho0: float = Field(1000.0, ge=1e-100, le=1e100, description="reference density [kg/m^3] (water at 20 C). "
                        "The flow does not depend on it (it scales the masses and pressures), but beyond these "
                        "bounds rho^2 in the sums leaves the floating-point range (measured: 1e-200 gives NaN at "
                        "the first step, 1e200 a wrong flow); outside [0.01, 1e5], far from any fluid, a "
                        "warning")
    nu: float = Field(1.0e-6, ge=0, description="kinematic viscosity [m^2/s] (water at 20 C)")
    gravity: Vec3 = Field((0.0, 0.0, -9.81), description="gravitational acceleration [m/s^2]; the initial "
                          "hydrostatic density assumes it along -z, and the modified form requires it there")


class ArtificialViscosity(_Frozen):
    """Monaghan's artificial viscosity Pi_ab (Monaghan 1992; Liu & Liu 2003 sect. 4.4)."""

    alpha: float = Field(0.04, ge=0, description="linear coefficient alpha_pi (paper: 0.04)")
    beta: float = Field(0.0, ge=0, description="quadratic coefficient beta_pi (paper: 0.0)")


class ArtificialPressure(_Frozen):
    """Monaghan (2000) artificial pressure against the tensile instability."""

    enabled: bool = Field(True, description="apply the term R_ab (W_ab / W(delta_p))^n. Standard form only: "
                          "with solver.formulation = 'modified' it defaults to false and true is refused "
                          "(P_mod is not the pressure whose sign the term needs)")
    epsilon: float = Field(0.1, ge=0, le=1, description="epsilon (paper: 0.1); used only when enabled")
    n: float = Field(4.0, gt=0, description="exponent n (Monaghan 2000: 4); used only when enabled")
    delta_p: Optional[float] = Field(None, gt=0, description="delta p [m]; default: the initial spacing; inside "
                                     "the kernel support (the term divides by W(delta p), 0 beyond it: 1 m gave "
                                     "NaN at the first step); may be set only when enabled")

    @model_validator(mode="after")
    def _delta_p_needs_the_term(self):
        if self.delta_p is not None and not self.enabled:
            raise ValueError(f"delta_p = {self.delta_p!r} is set but enabled = false: the artificial pressure "
                             "is off, so delta_p would be ignored; remove delta_p or set enabled = true")
        return self


class DeltaSPH(_Frozen):
    """Density diffusion, 'delta-SPH' (beyond the paper): Molteni & Colagrossi (2009), or with the hydrostatic
    part of the density taken out (Fourtakas et al. 2019). Each key left out takes the value of
    ``solver.recipe`` ("rbcsph": fourtakas, 0.1; "paper": molteni, 0, off)."""

    form: Optional[Literal["molteni", "fourtakas"]] = Field(
        None, json_schema_extra={"from_recipe": True}, description="'molteni': diffuses rho_b - rho_a, which in a fluid at rest diffuses the "
        "hydrostatic gradient itself: where a wall or the free surface cuts the support that is a net flux (it "
        "drained the wall layer of a narrow tank); 'fourtakas': diffuses the dynamic density rho - rho^H, rho^H "
        "the Tait density of the hydrostatic pressure rho0 g.(x - x_s) (x_s on the initial free surface), so a "
        "fluid at rest gets no flux, at walls too (docs/formulation.md)")
    delta: Optional[float] = Field(None, ge=0, le=1, json_schema_extra={"from_recipe": True},
                                   description="coefficient delta; 0 switches it off (typical 0.1)")


class Shifting(_Frozen):
    """Particle shifting (Lind et al. 2012; the delta+-SPH form of Sun et al. 2017), beyond the paper: each
    step every centre is moved by -C h c0 dt sum_b [1 + R (W_ab/W(dx))^n] V_b grad W_ab (less the walls'
    part, grad gamma), along the free surface only where the surface is detected, at most max_shift x
    spacing, and kept at least the radius from every wall (rbcsph.physics.shifting; docs/formulation.md)."""

    enabled: bool = Field(False, description="shift the particles every step; needs solver.wall_model = "
                          "'boundary-integral' (the walls' part of the sums, grad gamma)")
    coefficient: float = Field(0.4, gt=0, le=10, description="C of the shift -C h c0 dt (...): Sun et al. "
                               "(2017) write CFL Ma (2h)^2, i.e. C = 4 Ma = 0.4 for c0 = 10 U")
    anti_clumping: float = Field(0.2, ge=0, le=1, description="R of the anti-clumping factor "
                                 "1 + R (W_ab/W(dx))^4 (Sun et al. 2017: 0.2; 0: Lind et al.'s Fickian shift)")
    max_shift: float = Field(0.1, gt=0, le=0.5, description="largest shift of a particle in one step, in "
                             "units of the initial spacing")
    lambda_surface: float = Field(0.55, gt=0, lt=1, description="a particle whose renormalisation matrix has "
                                  "its smallest eigenvalue lambda below this is on the free surface (Sun et al. "
                                  "2017: 0.55)")
    lambda_near: float = Field(0.9, gt=0, le=1, description="below this lambda, or with a surface particle in its "
                               "support, a particle is near the surface: it and the surface particles are shifted "
                               "along the surface only, (I - n n) delta r (Sun et al. 2017: 0.9)")

    surface: Literal["marked", "detected"] = Field(
        "marked", description="which particles are held at P = 0 (solver.free_surface_zero_pressure) and get "
        "the free-surface kernel correction: 'marked' (those marked at t = 0, the paper's rule) or 'detected' "
        "(those this step's detection finds on the surface, lambda < lambda_surface, updated every step; "
        "needs solver.free_surface_zero_pressure = true)")

    @model_validator(mode="after")
    def _ordered(self):
        if self.lambda_near < self.lambda_surface:
            raise ValueError(f"lambda_near = {self.lambda_near} must not be below lambda_surface = "
                             f"{self.lambda_surface}")
        return self


class Solver(_Frozen):
    """Numerical options. Defaults are the paper's dam-break settings (section 3.2), but for the keys of
    the recipe (``solver.recipe``, by default this project's: see :data:`RECIPES`)."""

    recipe: Literal[tuple(RECIPES)] = Field(
        DEFAULT_RECIPE, description="the measured set of the keys that only work together (the walls' keys "
        f"below, the kernel and h/dx, the density diffusion): {_recipes_text()}. Each of these keys not given takes its recipe's value; one given overrides it "
        "(a combination measured to fail is allowed, with a warning)")
    wall_model: Literal["collisions", "boundary-integral"] = Field(
        None, json_schema_extra={"from_recipe": True}, description="what the SPH sums know of the walls: "
        "'collisions' (the paper: the walls act only through the reflective collisions, the kernel support is "
        "cut at them), or 'boundary-integral' (the collisions as well, and each particle's sums completed by "
        "the analytic fraction gamma of its kernel inside the fluid and the wall pressure on its gradient; "
        "docs/formulation.md)")
    wall_gradient: Literal["exact", "lattice"] = Field(
        None, json_schema_extra={"from_recipe": True}, description="grad gamma of the wall integrals (only "
        "with wall_model = 'boundary-integral'): 'exact' (the integral over the walls) or 'lattice' (each face's "
        "integral as the particle lattice continued through the wall sums it, so that the initial lattice's own "
        "sum sum_b V_b grad W_ab matches it and the symmetric pressure term's own part "
        "2 P_a/rho_a (sum_b V_b grad W_ab - grad gamma_a) vanishes at faces, edges and corners; "
        "rbcsph.walls.integrals.face_gradient_integral, docs/formulation.md)")
    wall_moment: Literal["exact", "lattice"] = Field(
        None, json_schema_extra={"from_recipe": True}, description="the hydrostatic wall moment H of the wall integrals (only with wall_model = "
        "'boundary-integral' and the standard form): 'exact' (the wall pressure P_a + rho g.(y - x_a) integrated "
        "over the walls) or 'lattice' (the particle lattice continued through the walls sums it, so that every "
        "particle of the initial lattice feels the interior's pressure sum and no circulation is driven along "
        "the walls; rbcsph.walls.integrals.lattice_wall_moment, docs/validation.md section 22)")
    gradient_normalisation: Literal["off", "lattice"] = Field(
        None, json_schema_extra={"from_recipe": True}, description="'lattice': the kernel gradient in the pair sums and the wall terms divided by the "
        "initial lattice's first moment M_1 = sum_b V_b (z_b - z_a) dW_ab/dz_a (0.982 for the cubic kernel at "
        "h = 1.2 dx, 0.991 for the Wendland C2 at 1.4 dx), so that the SPH gradient of a linear field on that lattice is exact (the constant part of "
        "the kernel-gradient correction, derived from the kernel and the spacing; not where L^-1 corrects "
        "it); 'off': the kernel's gradient (docs/validation.md section 22)")
    kernel_correction: Literal["walls", "all", "free-surface", "off"] = Field(
        None, json_schema_extra={"from_recipe": True}, description="kernel-gradient correction L^-1 grad W: "
        "for particles whose support reaches a wall ('walls', as the paper), for all particles ('all'), for "
        "the free-surface particles held at P = 0 ('free-surface': their pressure gradient is then exact for a "
        "linear field where the free surface cuts the support; with wall_model = 'boundary-integral' it "
        "replaces their wall terms; needs free_surface_zero_pressure), or never ('off'; with the symmetric "
        "pressure term the correction near the walls was seen to make the dam break unstable)")
    tension_limit: Optional[float] = Field(
        None, ge=0, json_schema_extra={"or_string": UNSET_WORD, "from_recipe": True},
        description="largest tension (negative gauge pressure) the fluid carries, in units of rho0 U^2 (U = "
        "sqrt(2 g H), H the fluid height): P >= -tension_limit rho0 U^2, and a particle at that limit is not "
        "stretched further (the fluid separates: its density stops falling). \"off\": no limit (the paper), "
        "also where the recipe has one. Beyond about rho0 U^2 a tension is not made by the flow but by "
        "particles that lost their neighbours, and droplets then collapse and blow up; 1 is argued in "
        "docs/formulation.md")
    kernel: Literal["cubic", "wendland-c2", "quintic"] = Field(
        None, json_schema_extra={"from_recipe": True}, description="interpolation function (rbcsph.physics.kernels); "
        "with h_factor a recipe key: the paper's cubic spline at h = 1.2 spacings, or this project's Wendland C2 "
        "at 1.4, the cheapest support on which the initial cubic lattice under pressure is a stable equilibrium "
        "(docs/validation.md section 23; `python tools/lattice_stability.py KERNEL H`)")
    h_factor: float = Field(None, gt=0.5, le=3.0, json_schema_extra={"from_recipe": True},
                            description="initial smoothing length h = h_factor x spacing")
    formulation: Literal["standard", "modified"] = Field(
        "standard", description="momentum equation: 'standard' eq. (4) or 'modified' pressure eq. (3)")
    pressure_gradient: Literal["symmetric", "difference"] = Field(
        "symmetric", description="pressure term: 'symmetric' as eq. (4) (of P, or of P_mod in the modified "
        "form), or the 'difference' form sum (m_b/rho_b)(P_b - P_a) grad W / rho_a (eq. 3 as printed; in the "
        "standard form only where the kernel gradient is corrected). The difference form amplifies "
        "round-off (docs/formulation.md)")
    integrator: Literal["euler", "symplectic"] = Field(
        "euler", description="'euler': first order as the paper; 'symplectic': second-order kick-drift-kick")
    dt: float = Field(1.0e-4, gt=0, description="time step [s]; at most the stability limit, and at least "
                      f"t_end / {_STEPS} (at most {_STEPS} steps)")
    t_end: float = Field(0.6, gt=0, description=f"end time [s]; at most {_STEPS} steps of dt")
    c0: Optional[float] = Field(None, gt=0, description="speed of sound [m/s]; default c0_factor x sqrt(2 g H); "
                                "at least sqrt(2 g H), the largest expected speed, as c0_factor >= 1 (below it "
                                "the flow is faster than sound: c0 = 1e-3 blew the dam break up at the third step)")
    c0_factor: float = Field(10.0, ge=1, description="c0 = c0_factor x the largest expected speed; not used "
                             "when c0 is set")
    gamma: float = Field(7.0, gt=1, le=100, description="Tait exponent (water 7). At most 100: the local sound "
                         "speed c0 (rho/rho0)^((gamma-1)/2), for which the time step is checked at c0, is then "
                         "already 1.6 c0 at a 1 % compression (1e300 gave NaN at the second step)")
    cr: float = Field(1.0, ge=0, le=1, description="coefficient of restitution CR at the walls")
    cf: float = Field(0.0, ge=0, le=1, description="coefficient of friction CF at the walls")
    radius: Optional[float] = Field(None, gt=0, description="particle radius for the walls [m]; default spacing/2")
    variable_h: bool = Field(True, description="evolve h by dh/dt = -(h / (3 rho)) drho/dt (Liu & Liu 2003)")
    free_surface_zero_pressure: bool = Field(
        True, description="mark the free-surface particles at t = 0 and keep their pressure at 0 (paper 3.2)")
    shepard_every: int = Field(30, ge=0, description="Shepard density renormalisation every N steps (0: never)")
    artificial_viscosity: ArtificialViscosity = ArtificialViscosity()
    artificial_pressure: ArtificialPressure = ArtificialPressure()
    delta_sph: DeltaSPH = Field(DeltaSPH.model_construct(form="fourtakas", delta=0.1),
                                description="density diffusion (each key left out: its recipe's)")
    shifting: Shifting = Shifting()
    skin: float = Field(0.2, ge=0, le=2, description="smallest neighbour-list skin, in units of the initial "
                        "spacing (fast particles get a wider one, up to 1 spacing). Which pairs are listed "
                        "does not change a result, but the particles are re-sorted by cells of this size, "
                        "which reorders the sums: results agree to round-off, and in a chaotic flow that "
                        "round-off can grow (docs/validation.md); otherwise it sets only the cost")
    pair_cache: Literal["float32", "float64", "off"] = Field(
        "float32", description="euler integrator only (the symplectic integrator evaluates each rate once "
        "per stage and does not read this key): keep each pair's kernel gradient and artificial-pressure "
        "factor from the density sweep for the force sweep (about 40 % less work in it), stored in float32 "
        "(8 bytes per pair) or float64 (16); the forces then use h at the start of the step. 'off': "
        "recompute them, with h already advanced (docs/performance.md)")
    max_collision_passes: int = Field(64, ge=1, le=1_000_000,
                                      description="bound on collision passes per particle per step")

    @model_validator(mode="after")
    def _times(self):
        if self.dt > self.t_end:
            raise ValueError(f"dt = {self.dt} must not exceed t_end = {self.t_end}")
        if self.wall_model == "boundary-integral" and self.kernel_correction in ("walls", "all"):
            raise ValueError(f"kernel_correction = {self.kernel_correction!r} cannot be combined with "
                             f"wall_model = 'boundary-integral'{self.recipe_note('wall_model')} (the wall "
                             "integrals already complete the support cut by the walls); set kernel_correction = "
                             "'off' or 'free-surface', or wall_model = 'collisions' (as recipe = 'paper')")
        return self

    @model_validator(mode="before")
    @classmethod
    def _from_recipe(cls, data):
        """Each of the keys of :data:`RECIPES` that the data leaves out takes the value of its recipe. A key
        given, even as ``None`` (``tension_limit``: no limit), is kept. With an unknown recipe the default
        recipe's values are filled in, so that the one error is the recipe's name."""
        if isinstance(data, dict):
            name = data.get("recipe", DEFAULT_RECIPE)
            table = RECIPES.get(name, RECIPES[DEFAULT_RECIPE]) if isinstance(name, str) else RECIPES[DEFAULT_RECIPE]
            missing = {key: value for key, value in table.items() if "." not in key and key not in data}
            if missing:
                data = {**data, **missing}
            for key, value in table.items():  # a key of a sub-table (delta_sph.form): filled into the table
                if "." not in key:
                    continue
                sub, leaf = key.split(".")
                given = data.get(sub, {})
                if isinstance(given, BaseModel):  # a model built in Python: the keys it was given
                    given = given.model_dump(exclude_unset=True)
                if isinstance(given, dict) and given.get(leaf) is None:
                    data = {**data, sub: {**given, leaf: value}}
        return data

    @property
    def from_recipe(self) -> tuple[str, ...]:
        """The keys of :data:`RECIPES` whose value is that of ``recipe`` (left to it, or given the same
        value): read from the values, so it survives ``model_dump``, TOML and ``--resume`` round trips."""
        table = RECIPES[self.recipe]
        return tuple(key for key in RECIPE_KEYS if recipe_value(self, key) == table[key])

    @property
    def overridden(self) -> tuple[str, ...]:
        """The keys of :data:`RECIPES` given a value other than their recipe's."""
        return tuple(key for key in RECIPE_KEYS if key not in self.from_recipe)

    def recipe_note(self, key: str) -> str:
        """`` (from solver.recipe = "NAME")`` when ``key`` has its recipe's value, else ``""``: for the
        messages that name a key the user may not have written."""
        return f' (from solver.recipe = "{self.recipe}")' if key in self.from_recipe else ""

    @field_validator("tension_limit", mode="before")
    @classmethod
    def _tension_limit_off(cls, value):
        """``"off"`` is the unset value: a case that sets a limit can be run without one by
        ``--set solver.tension_limit=off`` (TOML has no null)."""
        return None if value == UNSET_WORD else value

    @model_validator(mode="before")
    @classmethod
    def _artificial_pressure_default(cls, data):
        # the modified form has no artificial pressure: there 'enabled' defaults to false (given true, it is
        # refused below); data that is not a plain table is left to the type checks
        if isinstance(data, dict) and data.get("formulation") == "modified":
            ap = data.get("artificial_pressure", {})
            if isinstance(ap, dict) and "enabled" not in ap:
                data = {**data, "artificial_pressure": {**ap, "enabled": False}}
        return data

    @model_validator(mode="after")
    def _no_ignored_combination(self):
        """Combinations that would be accepted and then silently not applied are refused."""
        if self.formulation == "modified" and self.artificial_pressure.enabled:
            raise ValueError(
                'solver.artificial_pressure.enabled = true with solver.formulation = "modified": the modified '
                "form has no artificial pressure (P_mod is not the pressure whose sign the term needs); set "
                'solver.artificial_pressure.enabled = false, or use solver.formulation = "standard"')
        if self.kernel_correction == "free-surface" and not self.free_surface_zero_pressure:
            raise ValueError(
                f'solver.kernel_correction = "free-surface"{self.recipe_note("kernel_correction")} with '
                "solver.free_surface_zero_pressure = false: the correction is for the particles held at P = 0, "
                'and there are none; set solver.free_surface_zero_pressure = true, or solver.kernel_correction '
                '= "off"')
        if self.shifting.enabled and self.wall_model != "boundary-integral":
            raise ValueError(
                f"solver.shifting.enabled = true with solver.wall_model = {self.wall_model!r}"
                f"{self.recipe_note('wall_model')}: the shift needs the walls' part of the kernel sums (grad "
                'gamma of the wall integrals); set solver.wall_model = "boundary-integral", or '
                "solver.shifting.enabled = false")
        if self.shifting.enabled and self.shifting.surface == "detected" and not self.free_surface_zero_pressure:
            raise ValueError(
                'solver.shifting.surface = "detected" with solver.free_surface_zero_pressure = false: the '
                "detected surface is held at P = 0, which that key switches off; set "
                'solver.free_surface_zero_pressure = true, or solver.shifting.surface = "marked"')
        if (self.wall_gradient == "lattice" and self.wall_model != "boundary-integral"
                and "wall_gradient" not in self.from_recipe):  # the recipe's value is not used there
            raise ValueError(
                f'solver.wall_gradient = "lattice" with solver.wall_model = {self.wall_model!r}'
                f'{self.recipe_note("wall_model")}: the wall gradient is a term of the wall integrals, which the '
                'collisions alone do not have; set solver.wall_model = "boundary-integral", or '
                'solver.wall_gradient = "exact"')
        if (self.wall_moment == "lattice" and self.wall_model != "boundary-integral"
                and "wall_moment" not in self.from_recipe):
            raise ValueError(
                f'solver.wall_moment = "lattice" with solver.wall_model = {self.wall_model!r}'
                f'{self.recipe_note("wall_model")}: the wall moment is a term of the wall integrals, which the '
                'collisions alone do not have; set solver.wall_model = "boundary-integral", or '
                'solver.wall_moment = "exact"')
        if (self.formulation == "standard" and self.pressure_gradient == "difference"
                and self.kernel_correction == "off"):
            raise ValueError(
                'solver.pressure_gradient = "difference" with solver.kernel_correction = "off": in the standard '
                "form the difference form applies only to particles whose kernel gradient is corrected, so it "
                'would never be used; set solver.kernel_correction = "walls" or "all", or '
                'solver.pressure_gradient = "symmetric"')
        return self


class Output(_Frozen):
    """What is written and how often."""

    snapshot_every: float = Field(0.02, gt=0, description="interval between snapshots (VTK, HDF5) [s]; one "
                                  "longer than solver.t_end writes the first and the last state only; at most "
                                  f"{_STEPS} steps of solver.dt")
    timeseries_every: float = Field(0.005, gt=0, description="interval between time-series rows [s]; at most "
                                    f"{_STEPS} steps of solver.dt")
    vtk: bool = Field(True, description="write the ParaView series (.pvd + .vtu)")
    hdf5: bool = Field(True, description="write snapshots.h5 (also used by --resume)")
    figures: bool = Field(True, description="draw the case's figures at the end")
    energy: bool = Field(True, description="the energy budget in timeseries.csv (potential, internal, and the "
                         "energy removed by each numerical term and stage) and energy.png (rbcsph.diagnostics.energy)")
    energy_every: Optional[float] = Field(
        None, gt=0, description="interval between evaluations of the powers of the numerical terms [s] (each "
        "costs a few rate sweeps; integrated by the rectangle rule); default timeseries_every; solver.dt: "
        "every step. The collisions and the Shepard filter are counted exactly at every step")
    view_frame: Literal["tank", "lab"] = Field(
        "tank", description="frame of the side views and the animation (GIF) of the case's figures: 'tank' "
        "(the particles relative to the tank, its outline fixed: the water's motion in the tank) or 'lab' (as "
        "they are, the tank's outline drawn where it is at each instant); the same for a tank at rest "
        "(rbcsph.analysis.views, docs/moving-walls.md)")


class GaugeProbe(_Frozen):
    """Water-height gauge at (x, y): the free-surface height there."""

    name: str = Field(description="column name in probes.csv")
    x: float = Field(description="x of the gauge [m]")
    y: float = Field(description="y of the gauge [m]")


class PressureProbe(_Frozen):
    """Pressure probe at a point (on a wall or obstacle face, or inside the fluid)."""

    name: str = Field(description="column name in probes.csv")
    point: Vec3 = Field(description="position [m]")


class Probes(_Frozen):
    """Probes sampled into probes.csv."""

    frame: Literal["tank", "lab"] = Field(
        "tank", description="where the probes are fixed: 'tank' (their coordinates are in the tank's frame, "
        "where the case file puts the tank at t = 0: they move and turn with a moving tank, as sensors mounted "
        "on it; a gauge's line stays vertical in the tank) or 'lab' (fixed points of the lab); the same for a "
        "tank at rest (rbcsph.diagnostics.probes, docs/moving-walls.md)")

    every: float = Field(0.005, ge=0, description="sampling interval [s]; 0: every time step (also any interval "
                         f"up to solver.dt); at most {_STEPS} steps of solver.dt")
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


class Case(_Frozen):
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
