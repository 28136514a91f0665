r"""Probes: water-height gauges and pressure probes, sampled from the particles into ``probes.csv``.

A probe reads the particles of one instant, every ``probes.every`` seconds (``probes.every = 0``: every time
step). Each probe first keeps, in one vectorised NumPy pass over the particles, those within the kernel
support of it (of its point, or horizontally of its vertical line), and then sums over these few in a small
Numba loop: a handful of probes costs a few such passes per sample, less than building a k-d tree of all the
particles would (measured at the 43,120 particles of ``spheric-test2`` on a loaded 2-core machine:
``scipy.spatial.cKDTree`` 49 ms, one pass 0.6 ms; the whole sample of its 12 probes 11 ms, about 2 % of a
step), and the neighbour lists of the step are for particle pairs, not for points.

**Water-height gauge** at ``(x, y)``, two rules (``probes.gauge_rule``):

``"fluid-fraction"`` (the default; :func:`fluid_fraction_height`), the convention of the common measure
tools (DualSPHysics' MeasureTool and GaugeSystem: the kernel-interpolated mass along the line against half a
particle's mass; PySPH's gauges likewise): the kernel-interpolated fluid fraction (Shepard sum)

.. math:: \phi(z) = \sum_b \frac{m_b}{\rho_b}\, W\big((x, y, z) - \mathbf{x}_b,\ h_b\big)

is sampled on the vertical line from the floor under the gauge (below) to the tank's top at a step of
``GAUGE_STEP`` = 1/4 spacing, each particle adding only to the samples inside its support; the reading is
the highest point where phi >= ``GAUGE_FRACTION`` = 0.5 (refined by linear interpolation between the last
sample at or above 0.5 and the first above it below 0.5), given as a height above the tank floor
``z = tank.origin[2]`` [m]; **NaN** when phi < 0.5 everywhere on the line (dry). Inside the water phi = 1,
and at a flat free surface it falls through 0.5 at the surface itself (half the support in the water), so a
still block of depth D reads D to a small fraction of a spacing. One isolated particle gives at most
V W(0, h) = 1/(pi 1.2^3) = 0.18 (cubic spline, h = 1.2 dx): droplets and spray do not count. A thin sheet
falling over an air cavity (a plunging breaker) counts where it is thick enough to hold phi >= 0.5: the
reading is the top of the water, as a wave probe sees it. The support (two smoothing lengths, about 2.4
spacings, around the line) holds tens of particles per layer, so a sparse or moving column does not drop
to the floor between samples. At the floor the walls cut the support (phi of deep water is 0.5 there), so a
film thinner than about one spacing reads dry.

``"column"`` (the rule before; :func:`gauge_height`):

1. the *column*: the particles whose centre is within a horizontal distance of one spacing ``dx`` (the
   smallest initial spacing of the case) of ``(x, y)``, sorted by height;
2. the *floor* under the gauge: the highest solid surface at ``(x, y)``: the tank floor, the top face of a
   box obstacle whose footprint covers ``(x, y)``, or an extra plane facing up (normal with a positive z
   component) at that point; particles below the floor (under an overhanging obstacle) are ignored;
3. walking up from the floor, a particle belongs to the water connected to the floor while its centre is at
   most ``2 dx`` above the previous one (the first: above the floor); the first gap larger than ``2 dx``
   ends the water, so droplets and splashes above it do not count;
4. the reading is the highest connected centre plus ``dx/2`` (the top of its particle), given as a height
   above the tank floor ``z = tank.origin[2]`` [m]; **NaN** when no particle is connected to the floor
   (dry gauge). For the lattice of a still block of depth D this gives D exactly.

**Pressure probe** at a point (inside the fluid, or on a tank wall or an obstacle face)
(:func:`pressure_at`): a Shepard-normalised SPH interpolation of the particles' gauge pressure, each
particle's pressure first carried to the probe point by its own weight (``probes.pressure_rule =
"hydrostatic"``, the default),

.. math:: P(\mathbf{x}) = \frac{\sum_b (m_b/\rho_b)\, \left[P_b + \rho_b\, \mathbf{g}\cdot(\mathbf{x} - \mathbf{x}_b)\right]
                              W(\mathbf{x} - \mathbf{x}_b, h_b)}{\sum_b (m_b/\rho_b)\, W(\mathbf{x} - \mathbf{x}_b, h_b)}

with the run's kernel and each particle's own smoothing length. The carried value is the wall pressure of
the boundary-integral wall model (``solver.wall_model``, :mod:`rbcsph.physics.rates`): on a wall the support is
half empty (there are no wall particles in this method) and the particles in reach all lie on the fluid
side, so the plain average (``pressure_rule = "shepard"``, the bracket without the gravity term) reads a
linear field exactly but at the kernel-weighted mean position of the particles in reach, inside the fluid:
measured on the still-water lattice with h = 1.2 dx, 0.59 dx from the floor with the cubic spline, 0.57 dx
with Wendland C2, 0.70 dx with the quintic, so a hydrostatic floor reading is low by ``rho0 g`` times that
distance (6 % of ``rho0 g H`` with 10 particles over the depth H, 1.5 % with 40). Carried by its weight each
particle brings the hydrostatic part of the field with it, and a fluid at rest is read exactly at any point;
what the carrying does not know is the dynamic part of the gradient (an impact), which both rules read at the
particles' mean position. A pressure carried above the particle's own hydrostatic surface stops at 0 (the
carried value is max(P_b + rho_b g.(x - x_b), min(P_b, 0))): a probe above the water reads the air, not a
tension the particles do not have. Both rules make a constant field exact. Particles hidden from the point by a wall
(more than 1e-9 of the segment from the point to the particle runs through a solid: the inside of a box
obstacle or the far side of a plane, tank walls included; :func:`rbcsph.walls.geometry.segment_blocked`) are left
out, so a probe on one face of a thin obstacle does not read the water behind it, and a probe put behind a
plane (inside the solid) reads nothing through it. **NaN** (dry) where the fluid's kernel sum
:math:`\sum_b (m_b/\rho_b) W` at the point is below ``PROBE_KERNEL_SUM_MIN`` = 0.5 of the *open* part of the
support, the share of the kernel's integral not behind a wall as seen from the point (:func:`open_support`:
1 in the fluid, 1/2 on a flat wall, 1/4 on an edge): the measure tools' rule (DualSPHysics' MeasureTool
reads nothing below a kernel sum of 0.5), taken relative to the open part because a sensor of the wall
integrals sits on the wall face, where the water in full contact gives a kernel sum of about 1/2 (measured
on the still-water lattice of tests/test_probes.py: just below 0.5 on a side wall, so the plain rule would
read a wet wall as dry). A probe in spray, a film or the air above the water reads nothing, not the few
particles in reach.
Pressures are the gauge pressure of :meth:`rbcsph.solver.simulation.Simulation.fields` (``pressure``, Pa), so 0 at
the free surface.

**Frame** (``probes.frame``): with ``"tank"`` (the default) the probes' coordinates are in the tank's frame,
where the case file puts the tank at t = 0, so in a moving tank they move and turn with it, as sensors mounted
on the tank: the particles and the walls are first carried into that frame (:func:`tank_frame_view`), a
gauge's line is vertical in the tank, its height above the tank's floor, and the hydrostatic rule carries the
pressures by the gravity felt in the tank, ``g - a_w`` (:func:`effective_gravity`). With ``"lab"`` they are
fixed points of the lab. For a tank at rest both are the same.

:class:`ProbeSampler` samples every probe of a case into one row: ``t`` then one column per probe, named by
the probe's ``name``, in the order gauges then pressure probes of the case file.
"""

from __future__ import annotations

import math

import numpy as np

from rbcsph.config.models import Case
from rbcsph.walls.geometry import floor_height_at, nearest_wall_distance, segment_blocked
from rbcsph.jit import njit
from rbcsph.physics.kernels import kernel_info, kernel_w
from rbcsph.physics.modifiers import update_pressure
from rbcsph.solver.setup import hydrostatic_reference

#: A gap in a gauge's column larger than this many spacings ends the water connected to the floor.
GAUGE_GAP = 2.0
#: Horizontal radius of a gauge's column, in spacings.
GAUGE_RADIUS = 1.0


# --------------------------------------------------------------------------------------------------
# Water-height gauge
# --------------------------------------------------------------------------------------------------
def floor_under(x: float, y: float, floor_z: float, boxes: np.ndarray | None = None,
                planes: np.ndarray | None = None) -> float:
    """The highest solid surface at ``(x, y)``: ``floor_z``, the top of a box covering the point, or an
    upward-facing plane (rows ``[px, py, pz, nx, ny, nz]`` with ``nz > 0``) there [m]
    (:func:`rbcsph.walls.geometry.floor_height_at`)."""
    return max(float(floor_z), float(floor_height_at(float(x), float(y), _rows(planes), _rows(boxes))))


def gauge_height(pos: np.ndarray, x: float, y: float, spacing: float, floor_z: float = 0.0,
                 boxes: np.ndarray | None = None, planes: np.ndarray | None = None) -> float:
    """Free-surface height at ``(x, y)`` above ``floor_z`` (the tank floor) [m]; NaN if dry.

    The rule is in the module docstring: the highest centre within one ``spacing`` horizontally that is
    connected to the floor under the gauge (:func:`floor_under`) by gaps of at most 2 spacings, plus
    ``spacing/2``.
    """
    pos = np.asarray(pos, dtype=float)
    near = (pos[:, 0] - x) ** 2 + (pos[:, 1] - y) ** 2 <= (GAUGE_RADIUS * spacing) ** 2
    floor = floor_under(x, y, floor_z, boxes, planes)
    z = np.sort(pos[near, 2])
    z = z[z >= floor]
    if len(z) == 0:
        return math.nan
    steps = np.diff(np.concatenate(([floor], z)))
    gaps = np.flatnonzero(steps > GAUGE_GAP * spacing)
    top = len(z) if len(gaps) == 0 else gaps[0]  # number of connected centres
    if top == 0:
        return math.nan
    return float(z[top - 1] + 0.5 * spacing - floor_z)


#: Sampling step of the fluid-fraction gauge along its vertical line, in spacings.
GAUGE_STEP = 0.25
#: The fluid-fraction gauge reads the highest point where the fluid fraction is at least this.
GAUGE_FRACTION = 0.5


@njit
def _fluid_fraction_on_line(px, py, z0, dz, phi, pos, vol, h, idx, kid, support):
    """Add sum_b V_b W((px, py, z0 + j dz) - x_b, h_b) over the candidates ``idx`` to ``phi[j]``; each
    particle visits only the samples inside its support."""
    nz = phi.shape[0]
    for k in range(idx.shape[0]):
        b = idx[k]
        ex = px - pos[b, 0]
        ey = py - pos[b, 1]
        r2h = ex * ex + ey * ey
        cut = support * h[b]
        if r2h >= cut * cut:
            continue
        half = math.sqrt(cut * cut - r2h)
        lo = max(0, int(math.ceil((pos[b, 2] - half - z0) / dz)))
        hi = min(nz - 1, int(math.floor((pos[b, 2] + half - z0) / dz)))
        for j in range(lo, hi + 1):
            ez = z0 + j * dz - pos[b, 2]
            phi[j] += vol[b] * kernel_w(kid, math.sqrt(r2h + ez * ez), h[b])


def fluid_fraction_profile(pos: np.ndarray, volume: np.ndarray, h: np.ndarray, x: float, y: float,
                           z_lo: float, z_hi: float, dz: float, kernel: str = "cubic"):
    """``(z, phi)``: the kernel-interpolated fluid fraction phi = sum_b V_b W(.) on the vertical line at
    ``(x, y)``, sampled from ``z_lo`` to ``z_hi`` at a step of at most ``dz`` (module docstring)."""
    info = kernel_info(kernel)
    n = max(2, int(math.ceil((z_hi - z_lo) / dz)) + 1)
    step = (z_hi - z_lo) / (n - 1)
    phi = np.zeros(n)
    pos = np.asarray(pos, dtype=float)
    h = np.asarray(h, dtype=float)
    if len(pos):
        reach = info.support * float(np.max(h))
        idx = np.flatnonzero((pos[:, 0] - x) ** 2 + (pos[:, 1] - y) ** 2 < reach * reach)
        _fluid_fraction_on_line(float(x), float(y), float(z_lo), step, phi, np.ascontiguousarray(pos),
                                np.ascontiguousarray(volume, dtype=float), np.ascontiguousarray(h),
                                idx.astype(np.int64), info.kid, info.support)
    return z_lo + step * np.arange(n), phi


def fluid_fraction_height(pos: np.ndarray, volume: np.ndarray, h: np.ndarray, x: float, y: float,
                          spacing: float, floor_z: float, top_z: float, kernel: str = "cubic",
                          boxes: np.ndarray | None = None, planes: np.ndarray | None = None) -> float:
    """Free-surface height at ``(x, y)`` above ``floor_z`` (the tank floor) [m] by the fluid-fraction rule;
    NaN if dry.

    The highest point of the line from the floor under the gauge (:func:`floor_under`) to ``top_z`` where
    the fluid fraction sum_b V_b W (``volume`` = m_b/rho_b, smoothing lengths ``h``) is at least
    :data:`GAUGE_FRACTION`, sampled every :data:`GAUGE_STEP` spacings and refined linearly between samples
    (module docstring).
    """
    floor = floor_under(x, y, floor_z, boxes, planes)
    if not top_z > floor:
        return math.nan
    z, phi = fluid_fraction_profile(pos, volume, h, x, y, floor, top_z, GAUGE_STEP * spacing, kernel)
    wet = np.flatnonzero(phi >= GAUGE_FRACTION)
    if len(wet) == 0:
        return math.nan
    j = wet[-1]
    if j == len(z) - 1:
        return float(z[j] - floor_z)
    crossing = z[j] + (z[j + 1] - z[j]) * (phi[j] - GAUGE_FRACTION) / (phi[j] - phi[j + 1])
    return float(crossing - floor_z)


# --------------------------------------------------------------------------------------------------
# Pressure probe
# --------------------------------------------------------------------------------------------------
@njit
def _shepard_sums(px, py, pz, pos, vol, p, h, idx, kid, support):
    """(sum V_b P_b W_b, sum V_b W_b) over the candidate particles ``idx``."""
    num = 0.0
    den = 0.0
    for k in range(idx.shape[0]):
        b = idx[k]
        dx = px - pos[b, 0]
        dy = py - pos[b, 1]
        dz = pz - pos[b, 2]
        r2 = dx * dx + dy * dy + dz * dz
        cut = support * h[b]
        if r2 < cut * cut:
            w = vol[b] * kernel_w(kid, math.sqrt(r2), h[b])
            num += w * p[b]
            den += w
    return num, den


#: A particle is hidden from a probe when more than this fraction of the segment between them is in a solid.
HIDDEN_FRACTION = 1e-9


def _rows(walls) -> np.ndarray:
    """Planes or boxes as a contiguous ``(K, 6)`` float64 array (``None``: no rows)."""
    if walls is None:
        return np.zeros((0, 6))
    return np.ascontiguousarray(np.asarray(walls, dtype=np.float64).reshape(-1, 6))


#: A pressure probe reads nothing (NaN) where the fluid's kernel sum sum_b V_b W is below this share of the
#: support's open part (the part of the support not behind a wall, :func:`open_support`; 1 in the fluid, 1/2
#: on a flat wall): 0.5, the measure tools' rule (DualSPHysics' MeasureTool, ``-kclimit``), taken relative to
#: the open part so that a sensor on the wall face of the wall integrals reads the water in contact with it.
PROBE_KERNEL_SUM_MIN = 0.5
#: Points per axis of the midpoint quadrature of :func:`open_support` (an even number: a point on a flat wall
#: gets exactly 1/2).
OPEN_SUPPORT_POINTS = 16


@njit
def _open_support(px, py, pz, h, kid, support, planes, boxes, n):
    """The kernel's share over the points of the support seen from ``(px, py, pz)`` (no wall between them:
    :func:`rbcsph.walls.geometry.segment_blocked`), by the midpoint rule on ``n^3`` cells, normalised by the
    same rule over the whole support."""
    cut = support * h
    step = 2.0 * cut / n
    total = 0.0
    seen = 0.0
    for i in range(n):
        qx = px - cut + (i + 0.5) * step
        for j in range(n):
            qy = py - cut + (j + 0.5) * step
            for k in range(n):
                qz = pz - cut + (k + 0.5) * step
                r = math.sqrt((qx - px) ** 2 + (qy - py) ** 2 + (qz - pz) ** 2)
                if r >= cut:
                    continue
                w = kernel_w(kid, r, h)
                total += w
                if not segment_blocked(px, py, pz, qx, qy, qz, planes, boxes, HIDDEN_FRACTION):
                    # a point on a wall's surface (a cell centre on the plane through the probe) is half open
                    on_wall = abs(nearest_wall_distance(qx, qy, qz, planes, boxes)) < 1e-9 * cut
                    seen += 0.5 * w if on_wall else w
    return seen / total if total > 0.0 else 0.0


def open_support(point, h: float, kernel: str = "cubic", boxes: np.ndarray | None = None,
                 planes: np.ndarray | None = None) -> float:
    """The share of the kernel's support at ``point`` (smoothing length ``h``) that is open to the fluid, not
    behind a wall (``boxes``, ``planes`` as :func:`pressure_at`): int_open W / int W, 1 away from the walls,
    1/2 on a flat wall, 1/4 on an edge, 1/8 in a corner (the midpoint rule on :data:`OPEN_SUPPORT_POINTS`^3
    cells, a cell centre on a wall's surface counted half: exact on a wall normal to an axis, within a few
    per cent on an inclined one, enough for the threshold it serves)."""
    info = kernel_info(kernel)
    point = np.asarray(point, dtype=float)
    return float(_open_support(float(point[0]), float(point[1]), float(point[2]), float(h), info.kid,
                               info.support, _rows(planes), _rows(boxes), OPEN_SUPPORT_POINTS))


@njit
def _visible(px, py, pz, pos, idx, planes, boxes):
    """The candidates ``idx`` whose segment to the point ``(px, py, pz)`` no wall blocks."""
    keep = np.zeros(idx.shape[0], dtype=np.bool_)
    for k in range(idx.shape[0]):
        b = idx[k]
        keep[k] = not segment_blocked(px, py, pz, pos[b, 0], pos[b, 1], pos[b, 2], planes, boxes,
                                      HIDDEN_FRACTION)
    return idx[keep]


def pressure_at(point, pos: np.ndarray, pressure: np.ndarray, volume: np.ndarray, h: np.ndarray,
                kernel: str = "cubic", boxes: np.ndarray | None = None,
                planes: np.ndarray | None = None, density: np.ndarray | None = None,
                gravity=None) -> float:
    """Shepard-normalised SPH interpolation of ``pressure`` at ``point`` [Pa]; NaN where the kernel sum is below
    :data:`PROBE_KERNEL_SUM_MIN` of the support's open part (:func:`open_support`; the module docstring).

    ``volume`` is m_b / rho_b per particle, ``h`` the smoothing lengths, ``kernel`` a name of
    :data:`rbcsph.physics.kernels.KERNELS`; particles hidden from the point by a wall, one of ``boxes`` (rows
    ``[xmin, ymin, zmin, xmax, ymax, zmax]``) or ``planes`` (rows ``[px, py, pz, nx, ny, nz]``, unit normal
    into the fluid), are left out. With ``density`` and ``gravity`` (m/s^2) given, each pressure is first
    carried to the point by the particle's weight, P_b + rho_b g.(x - x_b) (the "hydrostatic" rule; without
    them the plain "shepard" rule; module docstring).
    """
    info = kernel_info(kernel)
    point = np.asarray(point, dtype=float)
    pos = np.asarray(pos, dtype=float)
    if len(pos) == 0:
        return math.nan
    if (density is None) != (gravity is None):
        raise ValueError("pressure_at: give both density and gravity (the hydrostatic rule) or neither")
    reach = info.support * float(np.max(h))
    idx = np.flatnonzero(np.einsum("ij,ij->i", pos - point, pos - point) < reach * reach)
    boxes, planes = _rows(boxes), _rows(planes)
    if (len(boxes) or len(planes)) and len(idx):
        idx = _visible(float(point[0]), float(point[1]), float(point[2]), np.ascontiguousarray(pos),
                       idx.astype(np.int64), planes, boxes)
    values = np.array(pressure, dtype=float)
    if gravity is not None:
        # carried by its weight, a particle's pressure falls to 0 at its own hydrostatic surface and not
        # below: a point above that surface is in the air (P = 0), not in fluid under tension (a wet probe,
        # below the fluid's top, is not changed; measured on SPHERIC test 2, docs/history.md section 16)
        own = values[idx]
        carried = own + np.asarray(density, dtype=float)[idx] * ((point - pos[idx]) @ np.asarray(gravity, float))
        values[idx] = np.maximum(carried, np.minimum(own, 0.0))
    num, den = _shepard_sums(point[0], point[1], point[2], np.ascontiguousarray(pos),
                             np.ascontiguousarray(volume, dtype=float), values,
                             np.ascontiguousarray(h, dtype=float), idx.astype(np.int64), info.kid, info.support)
    if not den > 0.0:
        return math.nan
    if den < PROBE_KERNEL_SUM_MIN:  # dry unless the walls take enough of the support (open_support < 1)
        h_here = float(np.median(np.asarray(h, dtype=float)[idx]))
        if den < PROBE_KERNEL_SUM_MIN * open_support(point, h_here, kernel, boxes, planes):
            return math.nan
    return float(num / den)


# --------------------------------------------------------------------------------------------------
# The tank's frame
# --------------------------------------------------------------------------------------------------
def to_tank_frame(pose, x: np.ndarray) -> np.ndarray:
    """Lab positions ``x`` (``(N, 3)`` or ``(3,)``) in the tank's reference frame, where the case file puts the
    tank at t = 0: ``x0 = c + R^T (x - o)``, the inverse of :meth:`rbcsph.walls.motion.Pose.place` (``o`` the
    pose's origin, ``c`` its centre, ``R`` its rotation); ``pose`` None: ``x`` itself."""
    if pose is None:
        return np.asarray(x, dtype=float)
    return pose.centre + (np.asarray(x, dtype=float) - pose.origin) @ pose.rotation


def tank_frame_view(pose, pos: np.ndarray, planes: np.ndarray, boxes: np.ndarray):
    """``(pos, planes, boxes)`` in the tank's reference frame (:func:`to_tank_frame`): each plane's point
    carried back and its normal turned back (``R^T n``), each box moved back by the tank's translation (a
    rotating tank has no boxes: :func:`rbcsph.walls.refusals.check_motion_support`); ``pose`` None: unchanged."""
    if pose is None:
        return pos, planes, boxes
    pos_t = np.ascontiguousarray(to_tank_frame(pose, pos))
    planes = _rows(planes).copy()
    if len(planes):
        planes[:, :3] = to_tank_frame(pose, planes[:, :3])
        planes[:, 3:] = planes[:, 3:] @ pose.rotation
    boxes = _rows(boxes).copy()
    if len(boxes):
        shift = pose.origin - pose.centre
        boxes[:, :3] -= shift
        boxes[:, 3:] -= shift
    return pos_t, np.ascontiguousarray(planes), np.ascontiguousarray(boxes)


def effective_gravity(pose, gravity, point) -> np.ndarray:
    """The gravity a fluid at rest in the tank feels at the tank point ``point`` (reference frame), in the tank's
    axes: ``R^T (g - a_w)``, ``a_w`` the acceleration of the tank's point there (:meth:`rbcsph.walls.motion.Pose.
    point_acceleration`): in a tank accelerating at ``a_w`` the hydrostatic pressure gradient is
    ``rho (g - a_w)``, which the "hydrostatic" rule of :func:`pressure_at` carries each particle's pressure by."""
    lab = pose.place(np.asarray(point, dtype=float))
    return (np.asarray(gravity, dtype=float) - pose.point_acceleration(lab)) @ pose.rotation


# --------------------------------------------------------------------------------------------------
# Sampling all probes of a case
# --------------------------------------------------------------------------------------------------
class ProbeSampler:
    """Samples every probe of a case (gauges, then pressure probes) into one row of ``probes.csv``.

    >>> sampler = ProbeSampler(case)          # doctest: +SKIP
    >>> sampler.sample(sim)                   # doctest: +SKIP
    {'t': 0.0, 'h_x0.20': nan, 'p_front': nan}
    """

    def __init__(self, case: Case):
        self.case = case
        self.gauges = case.probes.gauges
        self.pressure_probes = case.probes.pressure

    def __len__(self) -> int:
        return len(self.gauges) + len(self.pressure_probes)

    def columns(self) -> list[str]:
        """``t`` then the probe names."""
        return ["t"] + [g.name for g in self.gauges] + [p.name for p in self.pressure_probes]

    def column_comments(self) -> list[str]:
        """Units and rules, for the comment lines of ``probes.csv``."""
        lines = ["t [s]; gauges: free-surface height above the tank floor [m], NaN if dry; pressure probes: "
                 f"gauge pressure [Pa], Shepard-interpolated ({self.case.probes.pressure_rule} rule), NaN if dry "
                 "(rules in rbcsph.diagnostics.probes)"]
        if self._moving_tank():
            lines.append(f"probes.frame = {self.case.probes.frame!r}: the coordinates below are "
                         + ("in the tank's frame (fixed to the moving tank, as at t = 0)" if self.case.probes.frame
                            == "tank" else "fixed points of the lab"))
        lines += [f"{g.name}: gauge at x = {g.x:g}, y = {g.y:g} m" for g in self.gauges]
        lines += [f"{p.name}: pressure at ({', '.join(f'{v:g}' for v in p.point)}) m" for p in self.pressure_probes]
        return lines

    def sample(self, sim) -> dict:
        """One row: ``{"t": sim.time, name: value, ...}`` (heights in m, pressures in Pa).

        Reads the state directly (no full :meth:`~rbcsph.solver.simulation.Simulation.fields`, whose sort of all
        particles would cost more than the probes): each probe keeps the particles within its reach, in
        the order of their ids (so that a resumed run sums in the same order), and the pressure is
        computed for those alone (Tait, the free-surface particles at 0, the tension limit; in the
        modified form plus rho0 g (H - z), as ``fields``).
        """
        st = sim.state
        pose = self.tank_pose(sim)
        pos, planes, boxes = tank_frame_view(pose, st.pos, sim.planes, sim.boxes)
        row = {"t": sim.time}
        spacing = sim.const.spacing
        floor_z = self.case.tank.origin[2]
        top_z = self.case.tank.origin[2] + self.case.tank.size[2]
        kernel = self.case.solver.kernel
        info = kernel_info(kernel)
        reach = info.support * float(np.max(st.h)) if st.n else 0.0
        column = self.case.probes.gauge_rule == "column"
        for g in self.gauges:
            if column:
                row[g.name] = gauge_height(pos, g.x, g.y, spacing, floor_z, boxes, planes)
                continue
            idx = self._by_id(st, np.flatnonzero((pos[:, 0] - g.x) ** 2 + (pos[:, 1] - g.y) ** 2 < reach * reach))
            row[g.name] = fluid_fraction_height(pos[idx], st.mass[idx] / st.rho[idx], st.h[idx], g.x, g.y,
                                                spacing, floor_z, top_z, kernel, boxes, planes)
        if self.pressure_probes:
            points = np.array([p.point for p in self.pressure_probes], dtype=float)
            lo, hi = points.min(axis=0) - reach, points.max(axis=0) + reach
            idx = self._by_id(st, np.flatnonzero(np.all((pos >= lo) & (pos <= hi), axis=1)))
            sub_pos, rho = pos[idx], st.rho[idx]
            p = np.empty_like(rho)
            update_pressure(rho, st.p_fixed[idx], self.case.physics.rho0, sim.const.b, self.case.solver.gamma,
                            sim.const.p_min, p)
            if self.case.solver.formulation == "modified":
                p = p + hydrostatic_reference(self.case, st.pos[idx], sim.const)  # rho0 g (H - z) in the lab
            volume = st.mass[idx] / rho
            hydrostatic = self.case.probes.pressure_rule == "hydrostatic"
            density = rho if hydrostatic else None
            gravity = np.asarray(self.case.physics.gravity, dtype=float) if hydrostatic else None
            for probe in self.pressure_probes:
                g_probe = gravity
                if hydrostatic and pose is not None:
                    g_probe = effective_gravity(pose, gravity, probe.point)
                row[probe.name] = pressure_at(probe.point, sub_pos, p, volume, st.h[idx], kernel, boxes,
                                              planes, density, g_probe)
        return row

    def _moving_tank(self) -> bool:
        return self.case.tank.motion is not None

    def tank_pose(self, sim):
        """The tank's pose at ``sim.time`` when the probes are read in a moving tank's frame
        (``probes.frame = "tank"``), else None (the lab's frame: the same for a tank at rest)."""
        motion = getattr(sim, "wall_motion", None)
        if self.case.probes.frame != "tank" or motion is None or motion.tank is None:
            return None
        return motion.tank_pose(sim.time)

    @staticmethod
    def _by_id(st, idx: np.ndarray) -> np.ndarray:
        """``idx`` ordered by particle id."""
        return idx[np.argsort(st.ids[idx], kind="stable")]
