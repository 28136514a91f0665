"""From a :class:`~rbcsph.config.models.Case` to the initial particles, walls and constants of a run.

- Particles fill each fluid block on a cubic lattice, the first centre at ``lo + spacing/2``; mass
  ``rho0 * spacing^3``; smoothing length ``h_factor * spacing``; particle radius (for the walls)
  ``spacing / 2`` unless set.
- A block with a ``surface`` (an initial elevation, :class:`rbcsph.config.models.Surface`) has its lattice columns
  stretched to the surface and their masses with them (:func:`block_lattice`).
- Density starts hydrostatic for the standard form: the Tait density of the pressure ``rho0 g (H - z)``,
  H the top of the particle's block (its free surface, hi_z + eta above the particle), or the centres of its top layer when the
  free-surface particles are kept at P = 0 (so that they are consistent with it). For the modified-pressure form the density starts
  at ``rho0`` and the hydrostatic part is carried analytically (eq. 1), so ``P_mod`` starts at 0.
- ``c0`` defaults to ``c0_factor * sqrt(2 g H_max)``, H_max the largest fluid height above the floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rbcsph.walls import collisions as walls, geometry
from rbcsph.config.models import Case
from rbcsph.physics.eos import hydrostatic_density, max_speed_estimate, sound_speed_for, tait_coefficient
from rbcsph.errors import InputError
from rbcsph.physics.free_surface import free_surface_height, mark_free_surface
from rbcsph.physics.kernels import kernel_info
from rbcsph.solver.state import ParticleState
from rbcsph.physics.rates import (ARTIFICIAL_VISCOSITY, FOURTAKAS, MODIFIED, MODIFIED_SYMMETRIC, MOLTENI, RIEMANN,
                                  STANDARD_DIFFERENCE, STANDARD_SYMMETRIC, RateParams)
from rbcsph.physics.tension import tension_floor
from rbcsph.walls.integrals import lattice_first_moment

# Courant number above which the run is refused: dt <= COURANT_MAX * h / c0 (section "stability" of
# docs/formulation.md: the Euler scheme was seen to blow up above about 0.5 in the dam break).
COURANT_MAX = 0.5
VISCOUS_MAX = 0.125   # dt <= 0.125 h^2 / nu          (Morris et al. 1997)
FORCE_MAX = 0.25      # dt <= 0.25 sqrt(h / |g|)      (Monaghan 1992)


@dataclass(frozen=True)
class Constants:
    """Derived constants of a run."""

    spacing: float        # initial spacing [m]
    h0: float             # initial smoothing length [m]
    radius: float         # particle radius for the walls [m]
    c0: float             # speed of sound [m/s]
    b: float              # Tait coefficient [Pa]
    g: float              # |gravity| [m/s^2]
    support: float        # kernel support in units of h
    kid: int              # kernel id
    fluid_height: float   # largest fluid height above the tank floor [m]
    dt_limit: float       # the largest stable dt by the rules above [s]
    expected_speed: float  # sqrt(2 g H): the largest speed expected, which c0 and the tension limit scale [m/s]
    p_min: float = -math.inf  # pressure floor, -solver.tension_limit rho0 U^2 (-inf: none) [Pa] (rbcsph.physics.tension)
    rho_min: float = 0.0      # density of that floor, below which the fluid is not stretched (0: none) [kg/m^3]


def surface_elevation(surface, lo: float, hi: float, s) -> np.ndarray:
    """eta(s) [m] of a block's ``surface`` (:class:`rbcsph.config.models.Surface`) at the coordinates ``s`` along its
    axis, the block spanning ``[lo, hi]`` there: ``amplitude cos(mode pi (s - lo)/(hi - lo))`` ('cosine') or
    ``slope (s - (lo + hi)/2)`` ('slope'); both average to zero over the block."""
    s = np.asarray(s, dtype=float)
    if surface.kind == "cosine":
        return surface.amplitude * np.cos(surface.mode * math.pi * (s - lo) / (hi - lo))
    return surface.slope * (s - 0.5 * (lo + hi))


def block_lattice(block) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``(centres (N, 3), tops (N,), volumes (N,) or None)`` of a block's lattice.

    The centres are spacing/2 from each face, as many as fit (rounded to nearest); ``tops`` is the free
    surface above each centre, ``hi_z``. With a ``surface`` (:class:`rbcsph.config.models.Surface`) each vertical
    column of ``n`` centres is stretched from the floor to its surface ``top = hi_z + eta(s)``: the centres at
    ``lo_z + dx/2 + j (top - lo_z - dx)/(n - 1)``, j = 0 .. n-1 (the bottom one and the top one half a
    spacing from the floor and the surface, as on the flat lattice), each of volume ``dx^2 (top - lo_z)/n``
    (so each column holds the water under its surface); ``volumes`` is None without a surface (every
    particle ``dx^3``)."""
    axes = []
    for a, b in zip(block.lo, block.hi):
        count = max(1, int(round((b - a) / block.spacing)))
        axes.append(a + block.spacing * (0.5 + np.arange(count)))
    grid = np.meshgrid(*axes, indexing="ij")
    pos = np.stack([g.ravel() for g in grid], axis=1)
    surface = getattr(block, "surface", None)
    if surface is None:
        return pos, np.full(len(pos), float(block.hi[2])), None
    k = "xy".index(surface.axis)
    tops = block.hi[2] + surface_elevation(surface, block.lo[k], block.hi[k], pos[:, k])
    n = len(axes[2])
    dx = block.spacing
    j = np.rint((pos[:, 2] - axes[2][0]) / dx)
    lo = block.lo[2]
    pos[:, 2] = lo + 0.5 * dx + j * (tops - lo - dx) / (n - 1)
    volumes = dx * dx * (tops - lo) / n
    return pos, tops, volumes


def lattice(block) -> np.ndarray:
    """Centres of a block's lattice (:func:`block_lattice`)."""
    return block_lattice(block)[0]


def wall_arrays(case: Case) -> tuple[np.ndarray, np.ndarray]:
    """The planes (tank walls and extra planes) and the obstacle boxes of a case."""
    t = case.tank
    planes = geometry.tank_planes(*t.size, open_top=t.open_top, origin=t.origin)
    if case.planes:
        extra = geometry.make_planes([p.point for p in case.planes], [p.normal for p in case.planes])
        planes = np.vstack([planes, extra])
    boxes = np.array([list(o.lo) + list(o.hi) for o in case.obstacles], dtype=float).reshape(-1, 6)
    return np.ascontiguousarray(planes), np.ascontiguousarray(boxes)


def derived_constants(case: Case) -> Constants:
    """Spacing, h, radius, c0, B and the stability limit of a case."""
    s = case.solver
    spacing = case.spacing
    info = kernel_info(s.kernel)
    g = math.sqrt(sum(c * c for c in case.physics.gravity))
    floor = case.tank.origin[2]
    height = max(block.highest_top for block in case.fluid) - floor
    speed = max_speed_estimate(max(height, spacing), max(g, 1e-12))
    c0 = s.c0 if s.c0 is not None else sound_speed_for(speed, s.c0_factor)
    h0 = s.h_factor * spacing
    limits = [COURANT_MAX * h0 / c0]
    if case.physics.nu > 0:
        limits.append(VISCOUS_MAX * h0 * h0 / case.physics.nu)
    if g > 0:
        limits.append(FORCE_MAX * math.sqrt(h0 / g))
    b = tait_coefficient(case.physics.rho0, c0, s.gamma)
    p_min, rho_min = tension_floor(s.tension_limit, case.physics.rho0, speed, b, s.gamma)
    return Constants(spacing=spacing, h0=h0, radius=s.radius if s.radius is not None else 0.5 * spacing,
                     c0=c0, b=b, g=g,
                     support=info.support, kid=info.kid, fluid_height=height, dt_limit=min(limits),
                     expected_speed=speed,
                     p_min=p_min, rho_min=rho_min)


def check_stability(case: Case, const: Constants) -> None:
    """Refuse a time step above the stability limit, naming the limit that is broken."""
    dt = case.solver.dt
    if dt > const.dt_limit:
        raise InputError(
            f"solver.dt = {dt:g} s is above the stability limit {const.dt_limit:.3g} s "
            f"(Courant: dt <= {COURANT_MAX} h/c0 with h = {const.h0:.4g} m, c0 = {const.c0:.4g} m/s; "
            f"viscous: dt <= {VISCOUS_MAX} h^2/nu; body force: dt <= {FORCE_MAX} sqrt(h/g))")


def initial_particles(case: Case, const: Constants, planes: np.ndarray, boxes: np.ndarray) -> ParticleState:
    """The particles at t = 0 (see the module docstring)."""
    s = case.solver
    rho0 = case.physics.rho0
    blocks = [block_lattice(block) for block in case.fluid]
    pos = np.ascontiguousarray(np.vstack([b[0] for b in blocks]))
    tops = np.concatenate([b[1] for b in blocks])
    if all(b[2] is None for b in blocks):
        mass = np.full(len(pos), rho0 * const.spacing ** 3)
    else:
        mass = rho0 * np.concatenate([b[2] if b[2] is not None else np.full(len(b[0]), const.spacing ** 3)
                                      for b in blocks])
    bad = walls.clearance_violations(pos, const.radius, planes, boxes)
    if len(bad):
        raise InputError(f"{len(bad)} particle(s) start closer than the radius {const.radius:g} m to a wall "
                         f"or inside an obstacle (first: particle {bad[0]} at {pos[bad[0]].tolist()}); "
                         "check the fluid blocks against the tank and obstacles")
    n = len(pos)
    if s.free_surface_zero_pressure:
        # the marked top layer keeps P = 0, so the free surface is at its centres, not dx/2 above them
        tops = tops - 0.5 * const.spacing
    if s.formulation == "standard":
        rho = hydrostatic_density(np.maximum(tops - pos[:, 2], 0.0), rho0, const.b, const.g, s.gamma)
    else:
        rho = np.full(n, rho0)
    if s.free_surface_zero_pressure:
        p_fixed = mark_free_surface(pos, const.spacing, const.radius, planes, boxes).astype(np.uint8)
    else:
        p_fixed = np.zeros(n, dtype=np.uint8)
    vel = np.ascontiguousarray(np.vstack([np.broadcast_to(np.asarray(block.velocity, dtype=float), (len(b[0]), 3))
                                          for block, b in zip(case.fluid, blocks)]))
    return ParticleState(ids=np.arange(n, dtype=np.int64), pos=pos, vel=vel,
                         rho=np.ascontiguousarray(rho, dtype=float), h=np.full(n, const.h0),
                         mass=np.ascontiguousarray(mass), p_fixed=p_fixed)


def hydrostatic_reference(case: Case, pos: np.ndarray, const: Constants) -> np.ndarray:
    """rho0 g (H - z), H from :func:`free_surface_height` [Pa]."""
    return case.physics.rho0 * const.g * (free_surface_height(case) - pos[:, 2])


def rate_params(case: Case, const: Constants) -> RateParams:
    """The constants of the rate loop, from the case."""
    s = case.solver
    if s.formulation == "modified":
        form = MODIFIED if s.pressure_gradient == "difference" else MODIFIED_SYMMETRIC
    elif s.pressure_gradient == "difference":
        form = STANDARD_DIFFERENCE
    else:
        form = STANDARD_SYMMETRIC
    ap = s.artificial_pressure
    gx, gy, gz = case.physics.gravity
    return RateParams(
        kid=const.kid, support=const.support, form=form, rho0=case.physics.rho0, c0=const.c0,
        gamma=s.gamma, nu=case.physics.nu, gx=gx, gy=gy, gz=gz,
        alpha=s.artificial_viscosity.alpha, beta=s.artificial_viscosity.beta,
        ap_epsilon=ap.epsilon if ap.enabled else 0.0, ap_n=ap.n,
        ap_dp=ap.delta_p if ap.delta_p is not None else const.spacing,
        delta=s.delta_sph.delta, variable_h=1 if s.variable_h else 0,
        wall_bi=1 if s.wall_model == "boundary-integral" else 0,
        diffusion=FOURTAKAS if s.delta_sph.form == "fourtakas" else MOLTENI, tait_b=const.b,
        # the hydrostatic reference of the Fourtakas form: P^H = rho0 g.(x - x_s), x_s on the initial free
        # surface; none in the modified form, whose density carries no hydrostatic part (it starts at rho0)
        hydro_gx=gx if s.formulation == "standard" else 0.0, hydro_gy=gy if s.formulation == "standard" else 0.0,
        hydro_gz=gz if s.formulation == "standard" else 0.0,
        hydro_ref=gz * free_surface_height(case) if s.formulation == "standard" else 0.0,
        grad_scale=(1.0 / lattice_first_moment(const.kid, const.support, const.spacing / const.h0)
                    if s.gradient_normalisation == "lattice" else 1.0),
        scheme=RIEMANN if s.scheme == "riemann" else ARTIFICIAL_VISCOSITY, riemann_eta=s.riemann_limiter)
