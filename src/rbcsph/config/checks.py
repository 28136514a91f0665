"""The checks of a whole case, after its models have checked each value: :func:`validate_case`.

The geometry (the fluid blocks and obstacles inside the tank, the particles clear of the walls, the
obstacles and the planes, the probes in the tank), the memory the particles need (before any array is
made), the spans of steps, the constants derived from the physics and the time step against the
stability limit (:func:`rbcsph.solver.setup.check_stability`). Each refusal is one
:class:`~rbcsph.errors.InputError` naming the key and the value; a case that passes but was measured to
fail is run, with one warning line of :func:`case_warnings`.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from rbcsph.config.base import MAX_STEPS
from rbcsph.config.messages import fmt, num
from rbcsph.config.models import Case
from rbcsph.config.recipes import RECIPES
from rbcsph.errors import CaseWarning, InputError

_AXES = "xyz"


def _axis_counts(block) -> list[float]:
    """Per axis, the number of particle centres of a block (as :func:`rbcsph.solver.setup.lattice` rounds it), as a
    float that may be huge or infinite (a tiny spacing): nothing is allocated."""
    return [max(1.0, float(round((b - a) / block.spacing))) if math.isfinite((b - a) / block.spacing)
            else math.inf for a, b in zip(block.lo, block.hi)]


def _block_particles(block) -> float:
    return math.prod(_axis_counts(block))


def _lattice_axes(block) -> list[np.ndarray]:
    """Per axis, the particle centres of a block (as :func:`rbcsph.solver.setup.lattice` places them); call only
    after :func:`_check_memory` has bounded their number."""
    return [a + block.spacing * (0.5 + np.arange(int(count)))
            for (a, _), count in zip(zip(block.lo, block.hi), _axis_counts(block))]


def particle_count(case: Case) -> int:
    """Number of fluid particles the case starts with (a validated case: :func:`validate_case` bounds it)."""
    return sum(int(_block_particles(block)) for block in case.fluid)


#: A lower bound of the memory a run takes per particle [bytes], beside its neighbour list: the state arrays
#: (position, velocity, acceleration, density, h, rates, pressure, mass, ids, flags, scratch) and the
#: build workspace (docs/performance.md measures 1,229 B per particle in all with the default options).
MIN_BYTES_PER_PARTICLE = 300
#: ... and per listed pair: its int32 index (the spare capacity, the skin and the pair cache not counted).
MIN_BYTES_PER_PAIR = 4
#: Neighbour indices are int32 (rbcsph.solver.neighbours).
MAX_PARTICLES = 2 ** 31 - 1


def machine_memory() -> int | None:
    """Physical memory of this machine [bytes], or None where the system does not say."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


def _check_memory(case: Case) -> None:
    """Refuse a case whose particles cannot fit: more than the int32 indices allow, or a lower bound of their
    memory above the machine's (before any array is made, so a tiny spacing is refused at once)."""
    from rbcsph.physics.kernels import kernel_info

    counts = [_block_particles(block) for block in case.fluid]
    total = sum(counts)
    j = max(range(len(counts)), key=counts.__getitem__)
    spacing = f"fluid[{j}].spacing = {num(case.fluid[j].spacing)}"
    if not total <= MAX_PARTICLES:
        raise InputError(f"{spacing}: the fluid blocks would hold {total:.3g} particles, more than the "
                         f"{MAX_PARTICLES:,} the neighbour list can index; use a larger spacing")
    support = kernel_info(case.solver.kernel).support * case.solver.h_factor  # in spacings
    pairs = 4.0 / 3.0 * math.pi * support ** 3
    need = total * (MIN_BYTES_PER_PARTICLE + MIN_BYTES_PER_PAIR * pairs)
    have = machine_memory()
    if have is not None and need > have:
        raise InputError(f"{spacing}: the fluid blocks would hold {total:.4g} particles, which need at least "
                         f"{need / 2 ** 30:.3g} GiB (about {need / total:.0f} B per particle, a lower bound), "
                         f"more than this machine's {have / 2 ** 30:.3g} GiB of memory; use a larger spacing")


def _check_finite(value, path: str) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise InputError(f"{path} = {fmt(value)}: must be a finite number")
    if isinstance(value, Mapping):
        for k, v in value.items():
            _check_finite(v, f"{path}.{k}" if path else k)
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _check_finite(v, f"{path}[{i}]")


def _overlap(lo1, hi1, lo2, hi2, tol: float) -> bool:
    """Open boxes that share a volume (touching faces do not count)."""
    return all(a_lo < b_hi - tol and b_lo < a_hi - tol for a_lo, a_hi, b_lo, b_hi in zip(lo1, hi1, lo2, hi2))


def validate_case(case: Case) -> None:
    """Geometric and physical checks of a case; raises :class:`InputError` naming the key and value.

    - all numbers finite;
    - the particles fit: fewer than 2^31, and a lower bound of their memory (300 B per particle and 4 B per
      neighbour within the kernel support) within this machine's physical memory;
    - each fluid block and obstacle inside the tank; the particles of each block (spacing/2 from its
      faces) at least the particle radius from the tank walls, the extra planes and the obstacles;
    - no fluid block overlapping an obstacle or another fluid block;
    - probes inside the tank (gauges over its floor), pressure probes not inside an obstacle;
      probe names unique;
    - every span of steps (``solver.t_end``, ``output.snapshot_every``,
      ``output.timeseries_every``, ``probes.every``) at most 1,000,000,000 steps of ``solver.dt``
      (:data:`rbcsph.config.models.MAX_STEPS`: at the cheapest step, 0.19 ms, that is two days);
    - the derived constants (c0, the Tait coefficient B, the stability limit) finite and positive;
    - ``solver.c0``, when set, at least the largest expected speed sqrt(2 g H) (as ``c0_factor`` >= 1);
    - ``solver.artificial_pressure.delta_p``, when set, inside the kernel support at the initial h (the term
      divides by W(delta_p));
    - ``solver.dt`` at most the stability limit (:func:`rbcsph.solver.setup.check_stability`), with the fixed
      step only (``solver.time_step = "adaptive"``: ``solver.dt`` is only the largest step, each step is
      chosen within the limits: :mod:`rbcsph.solver.time_step`);
    - moving walls (``motion``) only where supported (:func:`rbcsph.walls.refusals.check_motion_support`), each
      motion table readable and at rest at t = 0;
    - with ``solver.device = "cuda"``: only what the GPU step takes (the recipe "rbcsph"'s step for walls at
      rest, no energy budget: :func:`rbcsph.gpu.support.check_device_support`), and a CUDA GPU with numba-cuda
      (:func:`rbcsph.gpu.require_cuda`).

    A case that passes but was measured to fail, or whose physics is far from any fluid, is not refused: each
    line of :func:`case_warnings` is issued as a :class:`~rbcsph.errors.CaseWarning` (the CLI prints it as one
    line ``warning: ...``).
    """
    from rbcsph.solver.setup import check_stability, derived_constants

    _check_finite(case.model_dump(), "")
    if case.solver.device == "cuda":
        _check_device(case)
    check_step_counts(case)
    _check_memory(case)
    solids = _solids(case)
    for k, obstacle in enumerate(case.obstacles):
        _check_inside_tank(case, solids, f"obstacles[{k}]", obstacle.lo, obstacle.hi)
    for j in range(len(case.fluid)):
        _check_block(case, solids, j)
    _check_plane_support(case, solids)
    _check_probes(case, solids)
    const = derived_constants(case)
    _check_derived_constants(case, const)
    _check_sound_speed(case, const)
    _check_delta_p(case, const)
    if case.solver.time_step != "adaptive":
        check_stability(case, const)
    else:
        _check_adaptive_steps(case, const)
    _check_motion(case)
    for line in case_warnings(case):
        warnings.warn(line, CaseWarning, stacklevel=2)


def _check_device(case: Case) -> None:
    """``solver.device = "cuda"``: the case's options the GPU step takes, then a GPU to take them (the package
    rbcsph.gpu imports numba.cuda only here)."""
    from rbcsph.gpu import require_cuda
    from rbcsph.gpu.support import check_device_support

    check_device_support(case)
    require_cuda()


def _check_adaptive_steps(case: Case, const) -> None:
    """With the adaptive step, refuse a run whose step at rest (the acoustic limit cfl h0 / c0 and the viscous
    limit 0.125 h0^2 / nu, at most solver.dt: rbcsph.solver.time_step) would take more than MAX_STEPS steps to
    reach t_end: a viscosity or a sound speed that makes every step tiny (nu = 1e300 would need 1e305)."""
    s, nu = case.solver, case.physics.nu
    acoustic = s.cfl * const.h0 / const.c0
    viscous = 0.125 * const.h0 ** 2 / nu if nu > 0 else math.inf
    step = min(s.dt, acoustic, viscous)
    if s.t_end / step <= MAX_STEPS:
        return
    which = ("the viscous limit 0.125 h^2 / nu, physics.nu = " + f"{nu:g}" if viscous <= acoustic and viscous < s.dt
             else "the acoustic limit cfl h / c0, solver.cfl = " + f"{s.cfl:g}")
    raise InputError(f"solver.t_end = {s.t_end:g} s would take {s.t_end / step:.3g} adaptive steps of {step:.3g} s "
                     f"({which}), more than the {MAX_STEPS:,} a run can take; reduce solver.t_end, or check the "
                     "value named")


class _Solids(NamedTuple):
    """The tank, the obstacles and the extra planes of a case as the arrays of :mod:`rbcsph.walls.geometry`,
    with the tank's corners and the tolerance of the checks (1e-9 of the tank's largest side, or of 1 m)."""

    lo: tuple[float, ...]
    hi: tuple[float, ...]
    tol: float
    tank_walls: np.ndarray
    boxes: np.ndarray
    planes: np.ndarray


def _solids(case: Case) -> _Solids:
    from rbcsph.walls import geometry  # numerics (Numba); keeps this module light

    t = case.tank
    planes = geometry.make_planes([p.point for p in case.planes], [p.normal for p in case.planes]) \
        if case.planes else np.zeros((0, 6))
    return _Solids(lo=tuple(t.origin), hi=tuple(o + s for o, s in zip(t.origin, t.size)),
                   tol=1e-9 * max(max(t.size), 1.0),
                   tank_walls=geometry.tank_planes(*t.size, open_top=t.open_top, origin=t.origin),
                   boxes=geometry.make_boxes([list(o.lo) + list(o.hi) for o in case.obstacles]), planes=planes)


def _check_inside_tank(case: Case, solids: _Solids, path: str, lo, hi) -> None:
    """The box [lo, hi] of ``path`` (a fluid block, an obstacle) inside the tank."""
    t = case.tank
    for corner, values in (("lo", lo), ("hi", hi)):
        for i, v in enumerate(values):
            if not solids.lo[i] - solids.tol <= v <= solids.hi[i] + solids.tol:
                where = f"size {_AXES[i]} = {num(t.size[i])}"
                if t.origin[i] != 0.0:
                    where += f", origin {_AXES[i]} = {num(t.origin[i])}"
                raise InputError(f"{path}.{corner}[{i}] = {num(v)} is outside the tank ({where})")


def _particle_radius(case: Case) -> tuple[float, str]:
    """The particle radius of the walls [m] and what it is, for the messages."""
    if case.solver.radius is not None:
        return case.solver.radius, "solver.radius"
    return 0.5 * case.spacing, "half the spacing"


def _check_block(case: Case, solids: _Solids, j: int) -> None:
    """Fluid block ``j`` inside the tank, overlapping no obstacle and no earlier block, and its particles at
    least the particle radius from the obstacles, the tank walls and the planes."""
    block = case.fluid[j]
    _check_inside_tank(case, solids, f"fluid[{j}]", block.lo, block.hi)
    axes = _lattice_axes(block)
    _check_block_clear_of_obstacles(case, solids, j, axes)
    name = f"fluid[{j}]"
    for m, other in enumerate(case.fluid[:j]):
        if _overlap(block.lo, block.hi, other.lo, other.hi, solids.tol):
            raise InputError(f"{name} (lo = {fmt(block.lo)}, hi = {fmt(block.hi)}) overlaps "
                             f"fluid[{m}] (lo = {fmt(other.lo)}, hi = {fmt(other.hi)})")
    _check_block_clear_of_walls(case, solids, j, axes)


def _check_block_clear_of_obstacles(case: Case, solids: _Solids, j: int, axes: list[np.ndarray]) -> None:
    """Block ``j`` (its lattice ``axes``) overlapping no obstacle, its particles at least the particle radius
    from each."""
    from rbcsph.walls import geometry

    block, name = case.fluid[j], f"fluid[{j}]"
    radius, radius_note = _particle_radius(case)
    for k, obstacle in enumerate(case.obstacles):
        if _overlap(block.lo, block.hi, obstacle.lo, obstacle.hi, solids.tol):
            raise InputError(f"{name} (lo = {fmt(block.lo)}, hi = {fmt(block.hi)}) overlaps "
                             f"obstacles[{k}] (lo = {fmt(obstacle.lo)}, hi = {fmt(obstacle.hi)})")
        # the particle deepest in the expanded obstacle: on each axis the centre nearest its middle
        deepest = [float(axis[np.argmin(np.abs(axis - 0.5 * (o_lo + o_hi)))])
                   for axis, o_lo, o_hi in zip(axes, obstacle.lo, obstacle.hi)]
        if geometry.inside_expanded_box(*deepest, solids.boxes, k, radius, solids.tol):
            raise InputError(f"{name}: particles would start closer than the particle radius "
                             f"{radius:g} m ({radius_note}) to obstacles[{k}] "
                             f"(lo = {fmt(obstacle.lo)}, hi = {fmt(obstacle.hi)})")


def _check_block_clear_of_walls(case: Case, solids: _Solids, j: int, axes: list[np.ndarray]) -> None:
    """The particles of block ``j`` (its lattice ``axes``) at least the particle radius from the tank walls
    and from the extra planes, on their fluid side."""
    from rbcsph.walls import geometry

    block, name = case.fluid[j], f"fluid[{j}]"
    radius, radius_note = _particle_radius(case)
    tol, tank_walls = solids.tol, solids.tank_walls
    corners = [(x, y, z) for x in (axes[0][0], axes[0][-1]) for y in (axes[1][0], axes[1][-1])
               for z in (axes[2][0], axes[2][-1])]

    def gap_to(walls: np.ndarray, k: int) -> float:
        """The smallest distance of the block's particles to plane k (at a corner of the lattice)."""
        return min(float(geometry.plane_distance(x, y, z, walls, k)) for x, y, z in corners)

    # tank walls (rows x-min, x-max, y-min, ...) in the order x-min, y-min, z-min, x-max, y-max, z-max
    for k in sorted(range(len(tank_walls)), key=lambda k: (k % 2, k // 2)):
        i = k // 2
        wall = tank_walls[k, i]
        gap = gap_to(tank_walls, k)
        if gap < radius - tol:
            raise InputError(f"{name}: its particles next to the tank wall {_AXES[i]} = {num(wall)} "
                             f"would start {gap:.4g} m from it, less than the particle radius "
                             f"{radius:g} m ({radius_note}); check {name}.lo, {name}.hi and "
                             f"{name}.spacing = {num(block.spacing)}")
    for k, plane in enumerate(case.planes):
        gap = gap_to(solids.planes, k)
        if gap < radius - tol:
            where = (f"{-gap:.4g} m behind it" if gap < 0 else
                     f"{gap:.4g} m from it, less than the particle radius {radius:g} m ({radius_note})")
            raise InputError(f"{name}: some of its particles would start {where}: planes[{k}] "
                             f"(point = {fmt(plane.point)}, normal = {fmt(plane.normal)}); the normal "
                             "must point into the fluid")


def _check_plane_support(case: Case, solids: _Solids) -> None:
    """The extra planes that the wall integrals can take (:func:`rbcsph.walls.integral_walls.plane_refusal`)."""
    if case.solver.wall_model == "boundary-integral" and case.planes:
        from rbcsph.walls.integral_walls import plane_refusal

        why = plane_refusal(solids.lo, solids.hi, solids.planes, case.solver.recipe_note("wall_model"),
                            case.tank.open_top)
        if why:
            raise InputError(why)


def _check_probes(case: Case, solids: _Solids) -> None:
    """Gauges over the tank's floor, pressure probes inside the tank and not inside an obstacle, probe names
    unique."""
    from rbcsph.walls import geometry

    lo_t, hi_t, tol = solids.lo, solids.hi, solids.tol
    for k, gauge in enumerate(case.probes.gauges):
        for i, v in enumerate((gauge.x, gauge.y)):
            if not lo_t[i] - tol <= v <= hi_t[i] + tol:
                raise InputError(f"probes.gauges[{k}].{_AXES[i]} = {num(v)} is outside the tank "
                                 f"({_AXES[i]} from {num(lo_t[i])} to {num(hi_t[i])})")
    for k, probe in enumerate(case.probes.pressure):
        path = f"probes.pressure[{k}].point"
        for i, v in enumerate(probe.point):
            if not lo_t[i] - tol <= v <= hi_t[i] + tol:
                raise InputError(f"{path}[{i}] = {num(v)} is outside the tank "
                                 f"({_AXES[i]} from {num(lo_t[i])} to {num(hi_t[i])})")
        for m, obstacle in enumerate(case.obstacles):
            if geometry.inside_expanded_box(*probe.point, solids.boxes, m, 0.0, tol):
                raise InputError(f"{path} = {fmt(probe.point)} is inside obstacles[{m}] "
                                 f"(lo = {fmt(obstacle.lo)}, hi = {fmt(obstacle.hi)}); put it on a face")
    names: set[str] = set()
    for k, probe in [(f"gauges[{k}]", p) for k, p in enumerate(case.probes.gauges)] + \
            [(f"pressure[{k}]", p) for k, p in enumerate(case.probes.pressure)]:
        if probe.name in names:
            raise InputError(f"probes.{k}.name = {fmt(probe.name)}: another probe has this name")
        names.add(probe.name)


def _check_derived_constants(case: Case, const) -> None:
    """c0, the Tait coefficient B and the stability limit of dt (``const``, from
    :func:`rbcsph.solver.setup.derived_constants`) finite and > 0."""
    derived = {"c0": const.c0, "the Tait coefficient B": const.b, "the stability limit of dt": const.dt_limit}
    for what, value in derived.items():
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{what} = {fmt(float(value))} (derived from physics.rho0 = {num(case.physics.rho0)}, "
                             f"|physics.gravity| = {const.g:.4g}, solver.c0 or solver.c0_factor, solver.gamma = "
                             f"{num(case.solver.gamma)}): must be a finite number > 0; check these keys")


def _check_motion(case: Case) -> None:
    """Moving walls: refuse what is not yet supported, and read each motion table (its errors now, not at
    the first step); :mod:`rbcsph.walls.motion`."""
    from rbcsph.walls import refusals

    refusals.check_motion_support(case)  # (it reads every motion table)


def check_step_counts(case: Case, t_end: float | None = None) -> None:
    """Refuse a span of more than :data:`~rbcsph.config.models.MAX_STEPS` steps of ``solver.dt``: the run
    (``solver.t_end``, or ``t_end`` when given) and each output interval (whose number of steps
    would otherwise overflow: 1e308 s)."""
    s = case.solver
    run = ("solver.t_end", s.t_end) if t_end is None else ("t_end", t_end)
    spans = [run, ("output.snapshot_every", case.output.snapshot_every),
             ("output.timeseries_every", case.output.timeseries_every), ("probes.every", case.probes.every)]
    for k, (path, span) in enumerate(spans):
        steps = span / s.dt
        if steps <= MAX_STEPS:
            continue
        what = (f"more than the {MAX_STEPS:,} a run can take (the cheapest step takes 0.19 ms: two days); "
                f"use a larger solver.dt or a shorter {path}") if k == 0 else \
            (f"more than the {MAX_STEPS:,} any run can take; an interval longer than solver.t_end = "
             f"{num(s.t_end)} s writes only the first and the last state")
        raise InputError(f"{path} = {num(span)} s is {steps:.3g} steps of solver.dt = {num(s.dt)} s, {what}")


def _check_sound_speed(case: Case, const) -> None:
    """A given ``solver.c0`` below the largest expected speed is refused, as ``c0_factor`` < 1 is."""
    c0 = case.solver.c0
    if c0 is None:
        return
    speed = const.expected_speed  # the speed c0_factor scales
    if c0 < speed:
        raise InputError(
            f"solver.c0 = {num(c0)} m/s is below the largest expected speed sqrt(2 g H) = {speed:.4g} m/s "
            f"(|physics.gravity| = {const.g:.4g} m/s^2, H = {const.fluid_height:.4g} m): the flow would be faster "
            "than sound, outside the weakly compressible model (c0 = 10 sqrt(2 g H) keeps the density within "
            "about 1 %); give solver.c0 >= that speed, or leave it unset (solver.c0_factor x sqrt(2 g H))")


def _check_delta_p(case: Case, const) -> None:
    """A given ``delta_p`` outside the kernel support would divide the artificial pressure by W = 0."""
    ap = case.solver.artificial_pressure
    support = const.support * const.h0
    if ap.enabled and ap.delta_p is not None and not ap.delta_p < support:
        raise InputError(
            f"solver.artificial_pressure.delta_p = {num(ap.delta_p)} m is outside the kernel support "
            f"{num(const.support)} h = {support:.4g} m (h = solver.h_factor x spacing): the term divides by "
            "W(delta_p), which is 0 there; Monaghan (2000) takes the spacing (the default)")


#: Reference densities outside this range [kg/m^3] are far from any fluid (hydrogen gas 0.09, mercury
#: 13,534): a case with one is run, with a warning (a unit slip is the likelier cause).
RHO0_PLAUSIBLE = (0.01, 1.0e5)


def case_warnings(case: Case) -> list[str]:
    """One line for each combination of the case that was measured to fail, and for physics far from any
    fluid; the case is still run (for research), :func:`validate_case` issues each as a warning.

    - a dam break (``kind = "dam-break"``) with ``solver.wall_model = "boundary-integral"``, no
      ``solver.tension_limit`` and no free-surface correction: it blew up on a splash off the far wall
      (t = 0.431 s at 11.4 mm on 2026-12-17; 0.37-0.39 s at 11.4, 7.6 and 5.7 mm with the version of
      2026-12-15; docs/formulation.md, "Droplets"). With the free-surface correction and no limit it ran to
      0.6 s at 11.4 mm (the finer spacings were not run so): not warned of;
    - a dam break with the paper's walls (``"collisions"``), ``solver.kernel_correction = "walls"`` and the
      symmetric pressure term of the standard form: at 11.4 mm it went unstable (18 m/s at t = 0.46 s, blew
      up at 0.462 s on 2026-12-17; 22 m/s at 0.49 s with an earlier version) (docs/formulation.md,
      "Kernel-gradient correction"; ``"all"`` was not measured and is not warned of);
    - ``physics.rho0`` outside [0.01, 1e5] kg/m^3 (:data:`RHO0_PLAUSIBLE`).
    """
    s = case.solver
    lines = []
    dam_break = case.kind == "dam-break"
    if (dam_break and s.wall_model == "boundary-integral" and s.tension_limit is None
            and s.kernel_correction != "free-surface"):
        lines.append(
            f'solver.wall_model = "boundary-integral"{s.recipe_note("wall_model")} with no '
            f'solver.tension_limit and solver.kernel_correction = "{s.kernel_correction}" on a dam break: '
            "measured, it blew up on a splash off the far wall (t = 0.431 s at 11.4 mm; 0.37-0.39 s at 11.4, 7.6 "
            "and 5.7 mm with an earlier version; docs/formulation.md, \"Droplets\"); the recipe "
            f'"rbcsph" has tension_limit = {RECIPES["rbcsph"]["tension_limit"]:g}')
    if (dam_break and s.wall_model == "collisions" and s.kernel_correction == "walls"
            and s.formulation == "standard" and s.pressure_gradient == "symmetric"):
        lines.append(
            f'solver.kernel_correction = "walls" with solver.wall_model = "collisions"{s.recipe_note("wall_model")} '
            "and the symmetric pressure term on a dam break: measured at 11.4 mm, the run went unstable "
            "(largest speed 18 m/s at t = 0.46 s, blew up at 0.462 s; docs/formulation.md, \"Kernel-gradient "
            "correction\"), the "
            'reason the recipe "paper" has kernel_correction = "off"')
    rho0 = case.physics.rho0
    if not RHO0_PLAUSIBLE[0] <= rho0 <= RHO0_PLAUSIBLE[1]:
        lines.append(
            f"physics.rho0 = {num(rho0)} kg/m^3 is far from the density of any fluid (hydrogen gas 0.09, "
            "mercury 13,534): the flow does not depend on it (it scales the masses and pressures), the pressures "
            "and probes do; check the unit (kg/m^3)")
    return lines
