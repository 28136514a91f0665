"""rbcsph: 3-D SPH with physical reflective boundary conditions.

Implements Fraga Filho, Peng, Ibne Islam, McCabe, Baig and Prasad, *Physical reflective boundary
conditions applied to Smoothed Particle Hydrodynamics method for solving three-dimensional fluid
dynamics problems*: the 3-D collision detection and response algorithm (walls are planes, particles
are spheres, Newton's restitution law with coefficients CR and CF) and the SPH solver it is used with.
"""

__version__ = "0.1.0"

# The Python interface (rbcsph.api), imported on first use so that 'import rbcsph' stays cheap.
_API = ("load_case", "run", "Results", "Simulation", "ProbeSampler", "force_budget", "ForceBudget",
        "record_budget", "BudgetRecord", "BudgetBox", "BUDGET_TERMS", "Case", "Tank", "FluidBlock",
        "BoxObstacle", "Plane", "Physics", "Solver", "ArtificialViscosity", "ArtificialPressure", "DeltaSPH",
        "Output", "Probes", "GaugeProbe", "PressureProbe", "with_spacing", "builtin_cases", "case_to_toml",
        "validate_case", "RbcsphError", "InputError", "SimulationError", "CollisionError")
__all__ = ["__version__", *_API]


def __getattr__(name):
    if name in _API:
        from rbcsph import api
        return getattr(api, name)
    raise AttributeError(f"module 'rbcsph' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_API))
