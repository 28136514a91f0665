"""The recipes: measured sets of the solver keys that only work together, and how a case uses them.

``solver.recipe`` (:class:`rbcsph.config.solver_models.Solver`) names one of :data:`RECIPES`; each of its
keys that a case leaves out takes the recipe's value, one given in the case overrides it. This module holds
the one table of them, reads a solver's values of their keys, gives the ``--set`` overrides that put any
case on a recipe (:data:`WALL_RECIPES`, for ``rbcsph bench --wall-model`` and the tools), and says where
each key of a case's recipe came from (:func:`recipe_provenance`, for ``summary.json``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rbcsph.errors import InputError

if TYPE_CHECKING:
    from rbcsph.config.models import Case

#: The measured recipes ``solver.recipe`` selects, each the value of the keys that only work together
#: (a key given in the case overrides its recipe's value). This is the one table of them: ``rbcsph bench
#: --wall-model`` and the tools use it through :data:`WALL_RECIPES`, the case-file reference prints it.
#:
#: "rbcsph", this project's: the walls in the SPH sums (wall integrals with the lattice terms, docs/history.md
#: sections 5, 21-22), the Wendland C2 kernel at 1.4 dx (the initial lattice under pressure is a stable
#: equilibrium on it: section 23), a live free surface (every particle's pressure from its density, nothing
#: held at P = 0: no kernel-gradient correction is then needed), a tension limit of rho0 U^2, the pair terms of
#: the acoustic Riemann solver (Zhang, Hu & Adams 2017: rbcsph.physics.riemann; its continuity dissipation
#: replaces the density diffusion, whose keys it does not read), no particle shifting, and the second-order
#: kick-drift-kick step with dt chosen by the flow (solver.dt its largest value). Measured against the
#: alternatives (the held surface; delta-plus-SPH: the artificial viscosity, the Fourtakas diffusion and
#: shifting; the Riemann solver with shifting) in docs/validation.md and docs/history.md section 25.
#:
#: "paper": the paper's walls, which act only through the collisions, its cubic spline at 1.2 dx, its
#: free-surface particles held at P = 0, its artificial viscosity, no kernel-gradient correction, no tension
#: limit, no density diffusion, no shifting, and its fixed forward Euler step (dam-break-paper).
RECIPES: dict[str, dict[str, Any]] = {
    "rbcsph": {"wall_model": "boundary-integral", "wall_gradient": "lattice", "wall_moment": "lattice",
               "gradient_normalisation": "lattice", "kernel_correction": "off",
               "tension_limit": 1.0, "kernel": "wendland-c2", "h_factor": 1.4,
               "delta_sph.form": "fourtakas", "delta_sph.delta": 0.0,
               "scheme": "riemann", "free_surface_zero_pressure": False, "shifting.enabled": False,
               "integrator": "symplectic", "time_step": "adaptive"},
    "paper": {"wall_model": "collisions", "wall_gradient": "exact", "wall_moment": "exact",
              "gradient_normalisation": "off", "kernel_correction": "off",
              "tension_limit": None, "kernel": "cubic", "h_factor": 1.2,
              "delta_sph.form": "molteni", "delta_sph.delta": 0.0,
              "scheme": "artificial-viscosity", "free_surface_zero_pressure": True, "shifting.enabled": False,
              "integrator": "euler", "time_step": "fixed"},
}
#: The recipe of a case that does not name one: this project's.
DEFAULT_RECIPE = "rbcsph"
#: The keys a recipe sets, in the order of :data:`RECIPES`.
RECIPE_KEYS = tuple(RECIPES[DEFAULT_RECIPE])
#: An unset key of a recipe (``tension_limit`` of "paper") as a case file writes it (TOML has no null).
UNSET_WORD = "off"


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


#: What each recipe is, for the description of ``solver.recipe``.
_RECIPE_ABOUT = {"rbcsph": "this project's: a live free surface, the Riemann solver, a step chosen by the flow; "
                           "docs/validation.md",
                 "paper": "the paper's"}


def recipes_text() -> str:
    """``'rbcsph' (this project's...: wall_model = '...', ...) or 'paper' (...)``, from :data:`RECIPES`."""
    def shown(value):
        return repr(UNSET_WORD if value is None else value) if not isinstance(value, bool) else str(value).lower()
    return " or ".join(f"'{name}' ({_RECIPE_ABOUT[name]}: " + ", ".join(f"{key} = {shown(value)}"
                                                                       for key, value in table.items()) + ")"
                       for name, table in RECIPES.items())


def recipe_overrides(recipe: str) -> tuple[str, ...]:
    """The ``--set`` overrides that give any case the recipe ``recipe`` of :data:`RECIPES`: the recipe's
    name and each of its keys (so that a case which spells a key gets the recipe's value too)."""
    def word(value):  # as --set reads it: TOML's booleans, the unset word
        return UNSET_WORD if value is None else str(value).lower() if isinstance(value, bool) else value
    values = RECIPES[recipe]
    return (f"solver.recipe={recipe}", *(f"solver.{key}={word(value)}" for key, value in values.items()))


#: ``--set`` overrides that give a dam-break case one of the two wall recipes, by its wall model: the
#: paper's walls ("collisions": the recipe "paper", as ``dam-break-paper``) or the wall integrals as
#: ``dam-break`` is shipped ("boundary-integral": the recipe "rbcsph", with the free-surface correction and
#: the tension limit). Made from :data:`RECIPES`; used by ``rbcsph bench --wall-model`` and the tools.
WALL_RECIPES = {values["wall_model"]: recipe_overrides(recipe) for recipe, values in RECIPES.items()}


def wall_recipe(name: str) -> tuple[str, ...]:
    """The overrides of :data:`WALL_RECIPES` for ``name``; a clear error for any other name."""
    if name not in WALL_RECIPES:
        raise InputError(f"wall model {name!r}: choose from {', '.join(WALL_RECIPES)}")
    return WALL_RECIPES[name]


def recipe_provenance(case: Case) -> dict:
    """The recipe of a case and, for each of its keys, the resolved value and where it came from (the
    recipe, or the case): what ``summary.json`` records under ``"recipe"``."""
    s = case.solver
    return {"name": s.recipe,
            "keys": {f"solver.{key}": ({"value": recipe_value(s, key), "from": f'recipe "{s.recipe}"'}
                                       if key in s.from_recipe else
                                       {"value": recipe_value(s, key), "from": "case",
                                        "recipe_value": RECIPES[s.recipe][key]})
                     for key in RECIPE_KEYS}}
