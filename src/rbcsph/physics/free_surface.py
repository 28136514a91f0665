"""The free surface held at P = 0 (paper section 3.2): marking its particles at t = 0, holding them, and
their kernel-gradient correction.

- **Marking** (:func:`mark_free_surface`, once, at set-up).
- **Holding** (``solver.free_surface_zero_pressure``): a marked particle's pressure is 0 and its density
  and h do not change (:func:`hold_surface_density`); both are applied in the rate-modifier stage
  (:mod:`rbcsph.physics.modifiers`). The free surface of eq. (1), H, is then the centres of the top layer
  (:func:`free_surface_height`).
- **Detection as it moves** (:func:`detect_free_surface`, every step where particle shifting is on,
  :mod:`rbcsph.physics.shifting`): the smallest eigenvalue lambda of the kernel-gradient renormalisation matrix,
  completed by the walls, and the surface normal. It does not change the marking at t = 0.
- **Correction** (``solver.kernel_correction = "free-surface"``): the marked particles get the corrected
  kernel gradient L^-1 grad W (:func:`surface_correction_flags`). In the symmetric form a particle at
  P = 0 feels only its neighbours' part of the pressure gradient, half of it where the free surface cuts
  its support; corrected, a linear pressure is exact there. With the boundary-integral wall model these
  particles get neither the wall terms nor the division by gamma (their corrected gradient completes the
  support cut by the walls and the surface together; :mod:`rbcsph.physics.rates`). The density sweep needs no
  correction for them: their density rate is held (:func:`density_sweep_needs_correction`).

Marking rule
(for fluid that starts on a lattice of spacing ``dx``): particle *a* is on the free surface if, for at
least one of the 26 lattice directions **e** (faces, edges and corners of the unit cube), the site
**x**_a + dx **e** is empty — no particle within dx/2 of it — and that site is inside the domain, i.e. at
least one particle radius away from every wall and outside every obstacle. A site beyond a wall is not
"empty space": with reflective walls there are no wall particles, so a truncated kernel support next to a
wall must not be mistaken for a free surface. This is done once, with ``scipy.spatial.cKDTree`` (not a hot
loop).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.spatial import cKDTree

from rbcsph.walls.geometry import box_nearest_point, clearance_mask, plane_distance
from rbcsph.jit import njit, pnjit, prange
from rbcsph.physics.kernels import kernel_f


_DIRECTIONS = np.array([d for d in itertools.product((-1, 0, 1), repeat=3) if any(d)], dtype=float)


_TOL = 1e-9  # metres: a site this much closer than the radius to a wall still counts as inside


def _inside_domain(points: np.ndarray, radius: float, planes: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """True where a point is at least ``radius`` (minus a small tolerance) inside every wall."""
    near = np.empty(len(points), dtype=np.bool_)
    clearance_mask(np.ascontiguousarray(points, dtype=np.float64), float(radius),
                   np.ascontiguousarray(planes, dtype=np.float64).reshape(-1, 6),
                   np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 6), _TOL, near)
    return ~near


def mark_free_surface(pos: np.ndarray, spacing: float, radius: float, planes: np.ndarray,
                      boxes: np.ndarray | None = None) -> np.ndarray:
    """Boolean mask of the free-surface particles (see the module docstring for the rule)."""
    pos = np.asarray(pos, dtype=float)
    n = len(pos)
    if n == 0:
        return np.zeros(0, dtype=bool)
    boxes = np.zeros((0, 6)) if boxes is None else np.asarray(boxes, dtype=float)
    tree = cKDTree(pos)
    surface = np.zeros(n, dtype=bool)
    for e in _DIRECTIONS:
        sites = pos + spacing * e
        # only sites inside the domain can make a free surface, and only particles not yet marked need
        # the query (the queries are most of the set-up time of a large case: 13 s at 10^6 particles)
        ask = ~surface & _inside_domain(sites, radius, planes, boxes)
        dist, _ = tree.query(sites[ask], k=1, distance_upper_bound=0.5 * spacing, workers=-1)
        surface[np.flatnonzero(ask)[~np.isfinite(dist)]] = True
    return surface


def surface_correction_flags(p_fixed: np.ndarray, correct: np.ndarray) -> None:
    """``correct[a] = 1`` for the marked free-surface particles (``kernel_correction = "free-surface"``)."""
    np.copyto(correct, p_fixed)


def density_sweep_needs_correction(kernel_correction: str) -> bool:
    """False for ``"free-surface"``: the corrected particles are those held at P = 0, whose density rate
    is then held, so in the density sweep their correction would only cost a neighbour pass (same
    results)."""
    return kernel_correction != "free-surface"


@njit(inline="always")
def hold_particle_density(a, drho, dh, rho, rho_new, p_fixed):
    """Particle a, if marked (``p_fixed[a] == HELD``): no density or h rate, ``rho_new[a] = rho[a]`` (the body
    of :func:`hold_surface_density`)."""
    if p_fixed[a] == HELD:
        drho[a] = 0.0
        dh[a] = 0.0
        rho_new[a] = rho[a]


@pnjit
def hold_surface_density(drho, dh, rho, rho_new, p_fixed):
    """For the marked free-surface particles (pressure held at 0): no density or h rate, and
    ``rho_new`` (e.g. the Shepard-filtered density) replaced by ``rho``; the others untouched.

    A marked particle's density has no restoring force (its pressure does not depend on it), so left to
    the continuity equation it drifts without bound: in the paper's dam break one reached a negative
    density when the jet hit the far wall (t = 0.26 s, measured). It is therefore held at its initial value.
    """
    for a in prange(drho.shape[0]):
        hold_particle_density(a, drho, dh, rho, rho_new, p_fixed)


#: ``p_fixed`` codes: free, held at P = 0
FREE = 0
HELD = 1


def free_surface_height(case) -> float:
    """H of eq. (1): the top of the fluid, or the centres of its top layer when they are held at P = 0 [m]."""
    top = max(block.hi[2] for block in case.fluid)
    return top - 0.5 * case.spacing if case.solver.free_surface_zero_pressure else top



# --------------------------------------------------------------------------------------------------
# Detection as the surface moves (Doring 2005; Marrone et al. 2010; Sun et al. 2017)
# --------------------------------------------------------------------------------------------------
#: Class of a particle by the eigenvalue lambda of its renormalisation matrix (:func:`detect_free_surface`).
INTERIOR = 0
NEAR_SURFACE = 1
SURFACE = 2


@njit(inline="always")
def min_eigenvalue_sym3(a00, a01, a02, a11, a12, a22):
    """The smallest eigenvalue of the symmetric 3 x 3 matrix [[a00, a01, a02], [., a11, a12], [., ., a22]],
    by the trigonometric solution of its characteristic cubic (Smith 1961): with q = tr/3,
    p = sqrt(|A - qI|_F^2 / 6), B = (A - qI)/p, phi = acos(det(B)/2)/3, the eigenvalues are
    q + 2p cos(phi + 2 pi k/3); the smallest is k = 1."""
    off = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    b00 = a00 - q
    b11 = a11 - q
    b22 = a22 - q
    p2 = (b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * off) / 6.0
    if p2 <= 1e-30 * (q * q + 1e-300):
        return q
    p = math.sqrt(p2)
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02))
    half = det / (2.0 * p2 * p)
    half = min(1.0, max(-1.0, half))
    phi = math.acos(half) / 3.0
    return q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)


@njit
def wall_moment(x, y, z, reach, gamma, ggx, ggy, ggz, planes, boxes):
    r"""The walls' part of the renormalisation matrix of a particle at (x, y, z), six entries
    (00, 01, 02, 11, 12, 22) to add to the particles' sum so that a particle at uniform density by a wall
    has the matrix of a full support, I.

    For a plane wall at distance d (unit normal n into the fluid), integrating by parts the continuous
    matrix over the fluid side, :math:`\int_{fluid}(\mathbf{y}-\mathbf{x})\otimes\nabla_x W\,d\mathbf{y}
    = \gamma\mathbf{I} - d\,\mathbf{n}\otimes\nabla\gamma_w` (with :math:`\nabla\gamma_w = G_1(d)\mathbf{n}`
    the wall's part of grad gamma). The missing part is therefore
    :math:`(1-\gamma)\mathbf{I} + \sum_w d_w\,(\mathbf{n}_w\cdot\nabla\gamma)\,\mathbf{n}_w\otimes\mathbf{n}_w`,
    each wall's share of grad gamma taken as its projection on the wall's normal (exact at one wall and at
    right-angled edges and corners, where the normals are orthogonal; approximate where two facing walls
    are both in reach, e.g. a channel narrower than the support, or an inclined plane at its toe). Walls
    farther than ``reach`` are skipped. Box obstacles: the normal from the nearest point of the box.
    """
    one = 1.0 - gamma
    m00 = m11 = m22 = one
    m01 = m02 = m12 = 0.0
    for k in range(planes.shape[0]):
        d = plane_distance(x, y, z, planes, k)
        if d >= reach or d <= 0.0:
            continue
        nx, ny, nz = planes[k, 3], planes[k, 4], planes[k, 5]
        w = d * (nx * ggx + ny * ggy + nz * ggz)
        m00 += w * nx * nx
        m01 += w * nx * ny
        m02 += w * nx * nz
        m11 += w * ny * ny
        m12 += w * ny * nz
        m22 += w * nz * nz
    for j in range(boxes.shape[0]):
        px, py, pz = box_nearest_point(x, y, z, boxes, j)
        ex, ey, ez = x - px, y - py, z - pz
        d = math.sqrt(ex * ex + ey * ey + ez * ez)
        if d >= reach or d <= 0.0:
            continue
        nx, ny, nz = ex / d, ey / d, ez / d
        w = d * (nx * ggx + ny * ggy + nz * ggz)
        m00 += w * nx * nx
        m01 += w * nx * ny
        m02 += w * nx * nz
        m11 += w * ny * ny
        m12 += w * ny * nz
        m22 += w * nz * nz
    return m00, m01, m02, m11, m12, m22


@njit(inline="always")
def surface_normal(l00, l01, l02, l11, l12, l22, cx, cy, cz):
    r"""The outward unit normal :math:`\mathbf{n} = -\mathbf{L}^{-1}\nabla C / |\mathbf{L}^{-1}\nabla C|`
    from the (symmetric, wall-completed) renormalisation matrix L and the gradient of the kernel sum
    :math:`\nabla C = \sum_b V_b\nabla W_{ab}` (less grad gamma with the wall integrals), Sun et al. 2017;
    with L near singular (an isolated particle) :math:`-\nabla C` itself. Zero if :math:`\nabla C = 0`."""
    c00 = l11 * l22 - l12 * l12
    c01 = l02 * l12 - l01 * l22
    c02 = l01 * l12 - l02 * l11
    det = l00 * c00 + l01 * c01 + l02 * c02
    scale = abs(l00) + abs(l11) + abs(l22)
    if abs(det) > 1e-6 * scale * scale * scale and scale > 0.0:
        c11 = l00 * l22 - l02 * l02
        c12 = l01 * l02 - l00 * l12
        c22 = l00 * l11 - l01 * l01
        vx = -(c00 * cx + c01 * cy + c02 * cz) / det
        vy = -(c01 * cx + c11 * cy + c12 * cz) / det
        vz = -(c02 * cx + c12 * cy + c22 * cz) / det
    else:
        vx, vy, vz = -cx, -cy, -cz
    norm = math.sqrt(vx * vx + vy * vy + vz * vz)
    if norm == 0.0:
        return 0.0, 0.0, 0.0
    return vx / norm, vy / norm, vz / norm


@pnjit
def surface_sums(rows, pos, mass, rho, h, offsets, indices, kid, support, wall_bi, gamma, grad_gamma,
                 planes, boxes, lam, normal):
    r"""For the particles ``rows``: lambda_a, the smallest eigenvalue of the renormalisation matrix
    :math:`\mathbf{L}_a = \sum_b V_b (\mathbf{x}_b - \mathbf{x}_a)\otimes\nabla W_{ab}` (+ the walls' part,
    :func:`wall_moment`, with ``wall_bi``), into ``lam``, and the outward normal (:func:`surface_normal`)
    into ``normal``. Gather loop."""
    for i in prange(rows.shape[0]):
        a = rows[i]
        xa, ya, za, ha = pos[a, 0], pos[a, 1], pos[a, 2], h[a]
        l00 = l01 = l02 = l11 = l12 = l22 = 0.0
        cx = cy = cz = 0.0
        for k in range(offsets[a], offsets[a + 1]):
            b = indices[k]
            dx, dy, dz = xa - pos[b, 0], ya - pos[b, 1], za - pos[b, 2]
            r2 = dx * dx + dy * dy + dz * dz
            hab = 0.5 * (ha + h[b])
            if r2 >= (support * hab) ** 2 or r2 == 0.0:
                continue
            f = kernel_f(kid, math.sqrt(r2), hab) * mass[b] / rho[b]
            cx += f * dx
            cy += f * dy
            cz += f * dz
            l00 -= f * dx * dx
            l01 -= f * dx * dy
            l02 -= f * dx * dz
            l11 -= f * dy * dy
            l12 -= f * dy * dz
            l22 -= f * dz * dz
        if wall_bi:
            m = wall_moment(xa, ya, za, support * ha, gamma[a], grad_gamma[a, 0], grad_gamma[a, 1],
                            grad_gamma[a, 2], planes, boxes)
            l00 += m[0]
            l01 += m[1]
            l02 += m[2]
            l11 += m[3]
            l12 += m[4]
            l22 += m[5]
            cx -= grad_gamma[a, 0]
            cy -= grad_gamma[a, 1]
            cz -= grad_gamma[a, 2]
        lam[a] = min_eigenvalue_sym3(l00, l01, l02, l11, l12, l22)
        nx, ny, nz = surface_normal(l00, l01, l02, l11, l12, l22, cx, cy, cz)
        normal[a, 0] = nx
        normal[a, 1] = ny
        normal[a, 2] = nz


def detect_free_surface(pos, mass, rho, h, offsets, indices, kid: int, support: float, walls=None,
                        planes=None, boxes=None, lam_surface: float = 0.55, lam_near: float = 0.9):
    """The free surface as it is now: ``(lam, normal, cls)``, lambda (N,) of every particle (1 inside the
    fluid, about 0.5 or less at a surface, 0 for an isolated particle), its outward normal (N, 3) and its
    class (N,) int8, SURFACE (lambda < ``lam_surface``), NEAR_SURFACE (< ``lam_near``) or INTERIOR.
    Thresholds 0.55 and 0.9 as Sun et al. (2017). ``walls``: the
    :class:`~rbcsph.physics.rates.WallFields` of the boundary-integral wall model at these positions (their
    gamma and grad gamma complete the sums cut by the walls, so that a particle at a wall is not taken
    for a surface one; ``planes``, ``boxes`` the walls); None: the particles' sums alone."""
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    n = len(pos)
    planes = np.zeros((0, 6)) if planes is None else np.ascontiguousarray(planes, dtype=np.float64)
    boxes = np.zeros((0, 6)) if boxes is None else np.ascontiguousarray(boxes, dtype=np.float64)
    if walls is None:
        gamma, grad = np.ones(n), np.zeros((n, 3))
    else:
        gamma, grad = walls.gamma, walls.grad
    lam = np.empty(n)
    normal = np.empty((n, 3))
    surface_sums(np.arange(n, dtype=np.int64), pos, mass, rho, h, offsets, indices, kid, support,
                 walls is not None, gamma, grad, planes, boxes, lam, normal)
    cls = np.where(lam < lam_surface, SURFACE, np.where(lam < lam_near, NEAR_SURFACE, INTERIOR)).astype(np.int8)
    return lam, normal, cls
