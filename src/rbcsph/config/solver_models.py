"""The numerical options of a case, ``[solver]`` and its tables (pydantic, strict, frozen as every case model).

:class:`Solver` holds the time step, the integrator, the formulation, the walls' model and the corrections;
its tables are the artificial viscosity and pressure, the density diffusion and the particle shifting. The
keys of ``solver.recipe`` (:mod:`rbcsph.config.recipes`) that a case leaves out are filled in from its
recipe before the fields are checked, and the combinations that would be accepted and then silently not
applied are refused here, each with a one-line message naming both keys.
"""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import BaseModel, Field, field_validator, model_validator

from rbcsph.config.base import MAX_STEPS_TEXT, Frozen
from rbcsph.config.recipes import DEFAULT_RECIPE, RECIPE_KEYS, RECIPES, UNSET_WORD, recipe_value, recipes_text


class ArtificialViscosity(Frozen):
    """Monaghan's artificial viscosity Pi_ab (Monaghan 1992; Liu & Liu 2003 sect. 4.4)."""

    alpha: float = Field(0.04, ge=0, description="linear coefficient alpha_pi (paper: 0.04)")
    beta: float = Field(0.0, ge=0, description="quadratic coefficient beta_pi (paper: 0.0)")


class ArtificialPressure(Frozen):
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


class DeltaSPH(Frozen):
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


class Shifting(Frozen):
    """Particle shifting (Lind et al. 2012; the delta+-SPH form of Sun et al. 2017), beyond the paper: each
    step every centre is moved by -C h c0 dt sum_b [1 + R (W_ab/W(dx))^n] V_b grad W_ab (less the walls'
    part, grad gamma), along the free surface only where the surface is detected, at most max_shift x
    spacing, and kept at least the radius from every wall (rbcsph.physics.shifting; docs/formulation.md)."""

    enabled: bool = Field(None, json_schema_extra={"from_recipe": True},
                                    description="shift the particles every step; needs solver.wall_model = "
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

    @model_validator(mode="after")
    def _ordered(self):
        if self.lambda_near < self.lambda_surface:
            raise ValueError(f"lambda_near = {self.lambda_near} must not be below lambda_surface = "
                             f"{self.lambda_surface}")
        return self


class Solver(Frozen):
    """Numerical options. Defaults are the paper's dam-break settings (section 3.2), but for the keys of
    the recipe (``solver.recipe``, by default this project's: see :data:`RECIPES`)."""

    recipe: Literal[tuple(RECIPES)] = Field(
        DEFAULT_RECIPE, description="the measured set of the keys that only work together (the walls' keys "
        f"below, the kernel and h/dx, the density diffusion, the pair terms' scheme, the free-surface hold, the "
        f"shifting, the integrator and the time step): {recipes_text()}. Each of these keys not given takes its recipe's value; one given overrides it "
        "(a combination measured to fail is allowed, with a warning)")
    device: Literal["cpu", "cuda"] = Field(
        "cpu", description="which processor runs the step: 'cpu' (Numba's threads, every option of this "
        "file) or 'cuda' (an NVIDIA GPU through numba-cuda, the package's extra 'cuda': the recipe \"rbcsph\"'s "
        "step for walls at rest, the particles kept on the GPU between steps; the options it does not take "
        "are refused when the case is loaded, and output.energy defaults to false there; "
        "rbcsph.gpu, docs/architecture.md)")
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
        "the walls; rbcsph.walls.integrals.lattice_wall_moment, docs/history.md section 22)")
    gradient_normalisation: Literal["off", "lattice"] = Field(
        None, json_schema_extra={"from_recipe": True}, description="'lattice': the kernel gradient in the pair sums and the wall terms divided by the "
        "initial lattice's first moment M_1 = sum_b V_b (z_b - z_a) dW_ab/dz_a (0.982 for the cubic kernel at "
        "h = 1.2 dx, 0.991 for the Wendland C2 at 1.4 dx), so that the SPH gradient of a linear field on that lattice is exact (the constant part of "
        "the kernel-gradient correction, derived from the kernel and the spacing; not where L^-1 corrects "
        "it); 'off': the kernel's gradient (docs/history.md section 22)")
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
        "(docs/history.md section 23; `python tools/lattice_stability.py KERNEL H`)")
    h_factor: float = Field(None, gt=0.5, le=3.0, json_schema_extra={"from_recipe": True},
                            description="initial smoothing length h = h_factor x spacing")
    formulation: Literal["standard", "modified"] = Field(
        "standard", description="momentum equation: 'standard' eq. (4) or 'modified' pressure eq. (3)")
    pressure_gradient: Literal["symmetric", "difference"] = Field(
        "symmetric", description="pressure term: 'symmetric' as eq. (4) (of P, or of P_mod in the modified "
        "form), or the 'difference' form sum (m_b/rho_b)(P_b - P_a) grad W / rho_a (eq. 3 as printed; in the "
        "standard form only where the kernel gradient is corrected). The difference form amplifies "
        "round-off (docs/formulation.md)")
    scheme: Literal["artificial-viscosity", "riemann"] = Field(
        None, json_schema_extra={"from_recipe": True}, description="the pair terms of continuity and momentum: "
        "'artificial-viscosity' (eqs. 2 and 4 with Monaghan's viscosity and the density diffusion of "
        "solver.delta_sph, the paper's and delta-plus-SPH's), or 'riemann' (the linearised acoustic Riemann "
        "problem between each pair and, with the wall integrals, with each particle's mirrored state at the walls: "
        "Zhang, Hu & Adams 2017; its dissipation replaces the artificial viscosity and the density diffusion; "
        "rbcsph.physics.riemann)")
    riemann_limiter: float = Field(3.0, gt=0, le=100, description="eta of the Riemann solver's dissipation "
                                   "limiter beta = min(eta max(U_L - U_R, 0), c) (Zhang, Hu & Adams 2017: 3); "
                                   "read only with scheme = 'riemann'")
    integrator: Literal["euler", "symplectic"] = Field(
        None, json_schema_extra={"from_recipe": True},
        description="'euler': first order as the paper; 'symplectic': second-order kick-drift-kick")
    time_step: Literal["fixed", "adaptive"] = Field(
        None, json_schema_extra={"from_recipe": True}, description="'fixed': every step is dt (the paper); "
        "'adaptive': each step the largest the acoustic, advective, force and viscous limits allow (with the "
        "factor cfl), at most dt, shortened to land on the output times (symplectic integrator only)")
    cfl: float = Field(0.25, gt=0, le=1, description="Courant factor of the adaptive step (time_step = "
                       "'adaptive'): dt = cfl x min(h / (c + |v|), sqrt(h / |a|)), and at most 0.125 h^2 / nu")
    dt: float = Field(1.0e-4, gt=0, description="time step [s] (with time_step = 'adaptive': the largest "
                      "step); at most the stability limit, and at least "
                      f"t_end / {MAX_STEPS_TEXT} (at most {MAX_STEPS_TEXT} steps)")
    t_end: float = Field(0.6, gt=0, description=f"end time [s]; at most {MAX_STEPS_TEXT} steps of dt")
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
        None, json_schema_extra={"from_recipe": True},
        description="mark the free-surface particles at t = 0 and keep their pressure at 0 (paper 3.2); false: "
        "every particle's pressure from its density, the surface free to move")
    shepard_every: int = Field(30, ge=0, description="Shepard density renormalisation every N steps (0: never)")
    artificial_viscosity: ArtificialViscosity = ArtificialViscosity()
    artificial_pressure: ArtificialPressure = ArtificialPressure()
    delta_sph: DeltaSPH = Field(DeltaSPH.model_construct(form="fourtakas", delta=0.1),
                                description="density diffusion (each key left out: its recipe's)")
    shifting: Shifting = Field(Shifting.model_construct(enabled=False),
                               description="particle shifting (enabled: its recipe's, when left out)")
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
        if self.time_step == "adaptive" and self.integrator != "symplectic":
            raise ValueError(
                f'solver.time_step = "adaptive"{self.recipe_note("time_step")} with solver.integrator = '
                f'{self.integrator!r}{self.recipe_note("integrator")}: the adaptive step is built on the '
                'symplectic kick-drift-kick (the Euler step keeps a fixed dt); set solver.integrator = '
                '"symplectic", or solver.time_step = "fixed"')
        return self
