"""What the GPU step takes, refused at set-up with one line each: :func:`check_device_support`.

The device path (``solver.device = "cuda"``, :class:`rbcsph.gpu.simulation.CudaSimulation`) runs the step of
the recipe "rbcsph" for walls at rest: the symplectic kick-drift-kick with the adaptive dt, the wall integrals
with their lattice terms, the Riemann pair terms, a live free surface with the tension floor, variable h, the
Shepard filter of the dynamic density and the collisions with walls at rest. A case asking for a stage it
does not have is refused when it is loaded (:func:`rbcsph.config.checks.validate_case`), before anything is
built, rather than run with that stage left out. Each refusal names the key and its value, and says to set
the recipe's value or to run on the CPU. The one table of them is :data:`DEVICE_VALUES`; a stage ported to the
GPU (and tested against the CPU's, docs/architecture.md "The GPU path") leaves it.

The force budget (``rbcsph budget``) runs the force sweep term by term on the CPU's stages: it refuses the
device itself (:func:`refuse_device`). The force on an obstacle is recorded only for moving boxes, which are
refused here with every moving wall.
"""

from __future__ import annotations

from typing import NamedTuple

from rbcsph.config.messages import fmt
from rbcsph.config.recipes import recipe_value
from rbcsph.errors import InputError


class DeviceValue(NamedTuple):
    """A solver key the GPU step takes at one value only: the key (below ``solver``), that value and what the
    other values would need."""

    key: str
    value: object
    why: str


#: The solver keys the GPU step takes at one value only (the recipe "rbcsph"'s and the standard form), in the
#: order they are checked.
DEVICE_VALUES: tuple[DeviceValue, ...] = (
    DeviceValue("integrator", "symplectic", "the GPU step is the symplectic kick-drift-kick (the Euler step of "
                "the paper's recipe runs on the CPU only)"),
    DeviceValue("time_step", "adaptive", "the GPU step chooses dt each step (solver/time_step.py); the fixed "
                "step runs on the CPU only"),
    DeviceValue("wall_model", "boundary-integral", "the GPU step has the wall integrals and the collisions; the "
                "collisions alone (the paper's walls) run on the CPU only"),
    DeviceValue("wall_gradient", "lattice", "the GPU's wall fields are the lattice terms"),
    DeviceValue("wall_moment", "lattice", "the GPU's wall fields are the lattice terms"),
    DeviceValue("scheme", "riemann", "the GPU step was tested with the Riemann pair terms only"),
    DeviceValue("formulation", "standard", "the GPU step was tested in the standard form only"),
    DeviceValue("kernel_correction", "off", "the kernel-gradient correction L^-1 is not ported to the GPU"),
    DeviceValue("free_surface_zero_pressure", False, "the GPU step has a live free surface (no particle held "
                "at P = 0)"),
    DeviceValue("shifting.enabled", False, "particle shifting is not ported to the GPU"),
)

_DEVICE = 'solver.device = "cuda"'
_CPU = 'solver.device = "cpu" (the default)'


def check_device_support(case) -> None:
    """Refuse, with one :class:`InputError` line naming the key and its value, what a case on the GPU asks for
    and the GPU step does not take: a solver key of :data:`DEVICE_VALUES` at another value, a moving wall
    (``tank.motion``, ``obstacles[k].motion``, ``planes[k].motion``), the energy budget (``output.energy``: it
    hooks into the CPU step's stages). Nothing is checked for ``solver.device = "cpu"``."""
    s = case.solver
    if s.device != "cuda":
        return
    for key, value, why in DEVICE_VALUES:
        given = recipe_value(s, key)
        if given != value:
            fix = ('solver.recipe = "rbcsph"' if key in s.from_recipe else
                   f"solver.{key} = {fmt(value)}")
            raise InputError(f"solver.{key} = {fmt(given)}{s.recipe_note(key)} with {_DEVICE}: {why}; set "
                             f"{fix}, or {_CPU}")
    for key, motion in _wall_motions(case):
        if motion is not None:
            raise InputError(f"{key} = {{kind = {fmt(motion.kind)}, ...}} with {_DEVICE}: the GPU step is for "
                             f"walls at rest (moving walls run on the CPU only); remove {key}, or set {_CPU}")
    if case.output.energy:
        raise InputError(f"output.energy = true with {_DEVICE}: the energy budget hooks into the CPU step's "
                         "stages (rbcsph.diagnostics.energy); set output.energy = false (the GPU's default when "
                         f"the key is left out), or {_CPU}")


def refuse_device(case, what: str) -> None:
    """Refuse ``what`` (a command or diagnostic that runs on the CPU's stages only, e.g. ``"rbcsph budget"``)
    for a case with ``solver.device = "cuda"``: one :class:`InputError` line."""
    if case.solver.device == "cuda":
        raise InputError(f"{what} with {_DEVICE}: it runs on the CPU's stages only; set {_CPU} "
                         "(--device cpu, or leave the key out)")


def _wall_motions(case):
    """``(key, motion table or None)`` of every wall: the tank, each obstacle, each extra plane."""
    yield "tank.motion", case.tank.motion
    for k, obstacle in enumerate(case.obstacles):
        yield f"obstacles[{k}].motion", obstacle.motion
    for k, plane in enumerate(case.planes):
        yield f"planes[{k}].motion", plane.motion
