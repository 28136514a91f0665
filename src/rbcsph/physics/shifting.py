r"""Particle shifting: a small position correction each step that keeps the particles evenly spread
(Lind et al. 2012; the delta+-SPH form of Sun et al. 2017), with the free surface detected as it moves.

**The shift** of particle *a* (``solver.shifting``; :math:`V_b = m_b/\rho_b`, :math:`\nabla W_{ab}` the
kernel gradient with respect to :math:`\mathbf{x}_a`, :math:`h_{ab} = (h_a + h_b)/2`):

.. math:: \delta\mathbf{r}_a = -C\,h_a c_0\,\Delta t\,\Big(\sum_b \big[1 + R\,(W_{ab}/W(\Delta x))^n\big]
          V_b\nabla W_{ab} \;-\; \nabla\gamma_a \;+\; \mathbf{s}^{wall}_a\Big)

Sun et al. (2017) write the factor as :math:`\mathrm{CFL}\,\mathrm{Ma}\,(2h)^2` with
:math:`\mathrm{CFL} = c_0\Delta t/h` and :math:`\mathrm{Ma} = U/c_0`, i.e. :math:`C = 4\,\mathrm{Ma}`: 0.4
at this project's :math:`c_0 = 10\,U` (``coefficient``); R = 0.2, n = 4 (their anti-clumping term, which
pushes apart pairs closer than the spacing :math:`\Delta x`). The sum is the gradient of the particle
concentration: it pushes particles from where they crowd to where they are sparse (Fick's law, Lind et
al. 2012).

**Walls** (``solver.wall_model = "boundary-integral"``, which shifting needs): the walls cut the sums.
At uniform concentration by a wall :math:`\sum_b V_b\nabla W_{ab} \approx \nabla\gamma_a` (the wall
integrals, :mod:`rbcsph.walls.integrals`), so :math:`\nabla\gamma_a` is subtracted: a particle by a wall is
not pushed onto it. The anti-clumping part has no continuous counterpart (it weighs the nearest neighbours);
the wall stands in for it by the particle's image behind each wall in reach,
:math:`\mathbf{s}^{wall}_a = \sum_w R\,(W(2d_w)/W(\Delta x))^n V_a\nabla W(\mathbf{x}_a - \mathbf{x}_a^{w})`,
:math:`\mathbf{x}_a^{w} = \mathbf{x}_a - 2 d_w\mathbf{n}_w` (a particle half a spacing from the wall then
feels its image at one spacing as it feels a neighbour there).

**Free surface** (:mod:`rbcsph.physics.free_surface`, :func:`~rbcsph.physics.free_surface.surface_sums`): lambda, the
smallest eigenvalue of the renormalisation matrix completed by the walls, and the outward normal
:math:`\mathbf{n} = -\mathbf{L}^{-1}\nabla C/|\cdot|`. A particle with lambda below ``lambda_near``
or with a surface particle (lambda below ``lambda_surface``) in its support is shifted along the surface
only, :math:`(\mathbf{I} -
\mathbf{n}\otimes\mathbf{n})\,\delta\mathbf{r}_a` (Sun et al. 2017): the normal part would push it out of
the fluid, where the concentration gradient always points. A particle near the surface with a wall in its
support (gamma < 1) is not shifted: the wall's grad gamma assumes fluid on the whole wall, the particles'
sum lacks the air side too, and the normal tilts (measured: the shift then made the dam break's column
climb the back wall).

**Limits**: :math:`|\delta\mathbf{r}_a| \le` ``max_shift`` :math:`\Delta x`; then every centre is put back
at least the particle radius from every wall (projected along the wall normal, several passes for edges
and corners; a centre that still is not clear keeps its unshifted position, which the collisions made
clear).

**What is not shifted**: velocities, densities and h are left as they are (no Taylor correction of the
fields, as DualSPHysics does by default): the error is :math:`O(|\delta\mathbf{r}|\,|\nabla\phi|)`, the
shift being a small fraction of the spacing.

Code layout: two gather loops over ``rows``, :func:`shift_sums` (the pair sums, lambda, the normal and
the shift) and :func:`limit_shifts` (the region near the surface, which needs the neighbours' lambda, and
the limits), the scalar helpers above them, and :func:`shift_particles` (the Python entry point the step
calls once: :meth:`rbcsph.solver.simulation.Simulation._shift`).
"""

from __future__ import annotations

import math

import numpy as np

from rbcsph.physics.free_surface import min_eigenvalue_sym3, surface_normal, wall_moment
from rbcsph.walls.geometry import box_depth, box_nearest_point, plane_distance
from rbcsph.jit import njit, pnjit, prange
from rbcsph.physics.kernels import kernel_f, kernel_f_fast, kernel_shape


#: gamma below this: a wall is in the particle's support
WALL_IN_REACH = 1.0 - 1e-9


@njit(inline="always")
def anti_clumping_factor(kid, q, q_dx, r_coef, n):
    """1 + R (W(q)/W(q_dx))^n (Sun et al. 2017; the kernel normalisation cancels); n = 4 by
    multiplication."""
    ratio = kernel_shape(kid, q) / kernel_shape(kid, q_dx)
    if n == 4.0:
        ratio2 = ratio * ratio
        return 1.0 + r_coef * ratio2 * ratio2
    return 1.0 + r_coef * ratio ** n


@njit(inline="always")
def tangential(sx, sy, sz, nx, ny, nz):
    """(I - n n) s: the part of the shift ``s`` along the surface of unit normal ``n``."""
    sn = sx * nx + sy * ny + sz * nz
    return sx - sn * nx, sy - sn * ny, sz - sn * nz


@njit(inline="always")
def clip_length(sx, sy, sz, limit):
    """The vector ``s`` shortened to length ``limit`` if it is longer."""
    length = math.sqrt(sx * sx + sy * sy + sz * sz)
    if length > limit:
        scale = limit / length
        return sx * scale, sy * scale, sz * scale
    return sx, sy, sz


@njit
def wall_images(x, y, z, vol, h, kid, support, q_dx, r_coef, n, planes, boxes):
    """The anti-clumping part of the sum from the particle's images behind the walls in reach (see the
    module docstring): sum_w R (W(2 d_w)/W(dx))^n V_a grad W, at the image 2 d_w behind the wall."""
    sx = sy = sz = 0.0
    reach = 0.5 * support * h
    for k in range(planes.shape[0]):
        d = plane_distance(x, y, z, planes, k)
        if d <= 0.0 or d >= reach:
            continue
        r = 2.0 * d
        w = (anti_clumping_factor(kid, r / h, q_dx, r_coef, n) - 1.0) * vol * kernel_f(kid, r, h) * r
        sx += w * planes[k, 3]
        sy += w * planes[k, 4]
        sz += w * planes[k, 5]
    for j in range(boxes.shape[0]):
        px, py, pz = box_nearest_point(x, y, z, boxes, j)
        ex, ey, ez = x - px, y - py, z - pz
        d = math.sqrt(ex * ex + ey * ey + ez * ez)
        if d <= 0.0 or d >= reach:
            continue
        r = 2.0 * d
        w = (anti_clumping_factor(kid, r / h, q_dx, r_coef, n) - 1.0) * vol * kernel_f(kid, r, h) * 2.0
        sx += w * ex
        sy += w * ey
        sz += w * ez
    return sx, sy, sz


@njit
def keep_clear(x, y, z, x0, y0, z0, radius, planes, boxes):
    """The shifted centre (x, y, z) put back at least ``radius`` from every wall: behind a plane's contact
    plane, moved along its normal onto it; inside a box expanded by ``radius``, moved out through its
    nearest face (:func:`rbcsph.walls.geometry.box_depth`). Four passes (edges, corners, a plane meeting a
    box); if the centre is still not clear, the unshifted centre (x0, y0, z0)."""
    for _ in range(4):
        moved = False
        for k in range(planes.shape[0]):
            d = plane_distance(x, y, z, planes, k) - radius
            if d < 0.0:
                x -= d * planes[k, 3]
                y -= d * planes[k, 4]
                z -= d * planes[k, 5]
                moved = True
        for j in range(boxes.shape[0]):
            depth = box_depth(x, y, z, boxes, j, radius)
            if depth > 0.0:
                moved = True
                if depth == x - (boxes[j, 0] - radius):
                    x = boxes[j, 0] - radius
                elif depth == boxes[j, 3] + radius - x:
                    x = boxes[j, 3] + radius
                elif depth == y - (boxes[j, 1] - radius):
                    y = boxes[j, 1] - radius
                elif depth == boxes[j, 4] + radius - y:
                    y = boxes[j, 4] + radius
                elif depth == z - (boxes[j, 2] - radius):
                    z = boxes[j, 2] - radius
                else:
                    z = boxes[j, 5] + radius
        if not moved:
            return x, y, z
    for k in range(planes.shape[0]):
        if plane_distance(x, y, z, planes, k) - radius < -1e-12 * radius:
            return x0, y0, z0
    for j in range(boxes.shape[0]):
        if box_depth(x, y, z, boxes, j, radius) > 1e-12 * radius:
            return x0, y0, z0
    return x, y, z


@pnjit
def shift_sums(rows, pos, vol, h, offsets, indices, kid, support, factor, dx, r_coef, n_exp, gamma,
               grad_gamma, planes, boxes, raw, normal, lam):
    r"""Pass 1, for the particles ``rows``: the shift before its limits (module docstring) into ``raw``
    (N, 3), the outward surface normal into ``normal`` (N, 3) and lambda into ``lam`` (N,). ``vol``: the
    volumes m/rho (N,). Two divisions per pair (1/r, 1/h_ab) and one for the anti-clumping ratio. ``factor`` =
    C c0 dt (the shift is -factor h_a times the sum); ``gamma``, ``grad_gamma``: the wall fields at
    ``pos``. Gather loop."""
    for i in prange(rows.shape[0]):
        a = rows[i]
        xa, ya, za, ha = pos[a, 0], pos[a, 1], pos[a, 2], h[a]
        l00 = l01 = l02 = l11 = l12 = l22 = 0.0
        cx = cy = cz = 0.0   # sum V_b grad W_ab: the concentration gradient
        sx = sy = sz = 0.0   # the same with the anti-clumping factor
        for k in range(offsets[a], offsets[a + 1]):
            b = indices[k]
            ex, ey, ez = xa - pos[b, 0], ya - pos[b, 1], za - pos[b, 2]
            r2 = ex * ex + ey * ey + ez * ez
            hab = 0.5 * (ha + h[b])
            if r2 >= (support * hab) ** 2 or r2 == 0.0:
                continue
            inv_r = 1.0 / math.sqrt(r2)
            inv_h = 1.0 / hab
            q = r2 * inv_r * inv_h
            f = kernel_f_fast(kid, q, inv_r, inv_h) * vol[b]
            cx += f * ex
            cy += f * ey
            cz += f * ez
            fa = f * anti_clumping_factor(kid, q, dx * inv_h, r_coef, n_exp)
            sx += fa * ex
            sy += fa * ey
            sz += fa * ez
            l00 -= f * ex * ex
            l01 -= f * ex * ey
            l02 -= f * ex * ez
            l11 -= f * ey * ey
            l12 -= f * ey * ez
            l22 -= f * ez * ez
        # the walls' parts: the concentration's, the renormalisation matrix's, the images' anti-clumping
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
        wx, wy, wz = wall_images(xa, ya, za, vol[a], ha, kid, support, dx / ha, r_coef, n_exp,
                                 planes, boxes)
        k_a = -factor * ha
        raw[a, 0] = k_a * (sx + wx - grad_gamma[a, 0])
        raw[a, 1] = k_a * (sy + wy - grad_gamma[a, 1])
        raw[a, 2] = k_a * (sz + wz - grad_gamma[a, 2])
        lam[a] = min_eigenvalue_sym3(l00, l01, l02, l11, l12, l22)
        nx, ny, nz = surface_normal(l00, l01, l02, l11, l12, l22, cx, cy, cz)
        normal[a, 0] = nx
        normal[a, 1] = ny
        normal[a, 2] = nz


@pnjit
def limit_shifts(rows, pos, h, offsets, indices, support, lam_surface, lam_near, max_shift, dx, radius,
                 planes, boxes, gamma, raw, normal, lam, shift):
    r"""Pass 2, for the particles ``rows``: the shift of pass 1 (:func:`shift_sums`) along the surface only,
    :math:`(\mathbf{I} - \mathbf{n}\otimes\mathbf{n})\,\delta\mathbf{r}`, for a particle near the free
    surface (its lambda below ``lam_near``, or a surface particle, lambda below ``lam_surface``, in its
    support: Sun et al. 2017's region near the surface), then at most ``max_shift`` dx long, then kept
    clear of the walls (:func:`keep_clear`), into ``shift`` (the new centre is ``pos + shift``)."""
    for i in prange(rows.shape[0]):
        a = rows[i]
        xa, ya, za, ha = pos[a, 0], pos[a, 1], pos[a, 2], h[a]
        near = lam[a] < lam_near
        if not near:
            for k in range(offsets[a], offsets[a + 1]):
                b = indices[k]
                if lam[b] < lam_surface:
                    ex, ey, ez = xa - pos[b, 0], ya - pos[b, 1], za - pos[b, 2]
                    if ex * ex + ey * ey + ez * ez < (support * 0.5 * (ha + h[b])) ** 2:
                        near = True
                        break
        sx, sy, sz = raw[a, 0], raw[a, 1], raw[a, 2]
        if near:
            if gamma[a] < WALL_IN_REACH:
                # a wall and the free surface both cut the support: grad gamma is the whole wall's, the
                # particles' sum lacks the air side too, and the normal tilts (the shift climbed the wall)
                sx = sy = sz = 0.0
            sx, sy, sz = tangential(sx, sy, sz, normal[a, 0], normal[a, 1], normal[a, 2])
        sx, sy, sz = clip_length(sx, sy, sz, max_shift * dx)
        x1, y1, z1 = keep_clear(xa + sx, ya + sy, za + sz, xa, ya, za, radius, planes, boxes)
        shift[a, 0] = x1 - xa
        shift[a, 1] = y1 - ya
        shift[a, 2] = z1 - za


@pnjit
def apply_shift(pos, shift):
    """pos += shift (after :func:`shift_sums` has computed every particle's shift from the same positions)."""
    for a in prange(pos.shape[0]):
        pos[a, 0] += shift[a, 0]
        pos[a, 1] += shift[a, 1]
        pos[a, 2] += shift[a, 2]


def compute_shifts(rows, pos, mass, rho, h, neighbours, kid: int, support: float, settings, c0: float,
                   dt: float, dx: float, radius: float, walls, planes, boxes, work) -> np.ndarray:
    """Every particle's shift at the present positions (module docstring), limited and clear of the
    walls: the (N, 3) array ``work["shift"]``; lambda in ``work["lambda"]``. ``work``: a dict of (N, 3)
    arrays ``shift``, ``raw``, ``normal`` and (N,) arrays ``lambda``, ``volume``, overwritten
    (:func:`shift_work`)."""
    offsets, indices = neighbours.offsets, neighbours.indices
    vol = work["volume"]
    np.divide(mass, rho, out=vol)
    shift_sums(rows, pos, vol, h, offsets, indices, kid, support, settings.coefficient * c0 * dt, dx,
               settings.anti_clumping, 4.0, walls.gamma, walls.grad, planes, boxes, work["raw"],
               work["normal"], work["lambda"])
    limit_shifts(rows, pos, h, offsets, indices, support, settings.lambda_surface, settings.lambda_near,
                 settings.max_shift, dx, radius, planes, boxes, walls.gamma, work["raw"], work["normal"], work["lambda"],
                 work["shift"])
    return work["shift"]


def shift_particles(rows, pos, mass, rho, h, neighbours, kid: int, support: float, settings, c0: float,
                    dt: float, dx: float, radius: float, walls, planes, boxes, work) -> None:
    """Shift the particles: :func:`compute_shifts` at the present positions, then move ``pos``.
    ``settings``: the case's ``solver.shifting`` (:class:`rbcsph.config.models.Shifting`); ``walls``: the
    :class:`~rbcsph.physics.rates.WallFields` at ``pos``; ``neighbours``: a list holding every pair within the
    support of ``h``."""
    shift = compute_shifts(rows, pos, mass, rho, h, neighbours, kid, support, settings, c0, dt, dx, radius,
                           walls, planes, boxes, work)
    apply_shift(pos, shift)


def shift_work(state) -> dict:
    """The work arrays of :func:`compute_shifts`, kept in ``state`` (a :class:`rbcsph.solver.state.ParticleState`)."""
    return {"shift": state.scratch("shift", state.acc), "raw": state.scratch("shift_raw", state.acc),
            "normal": state.scratch("shift_normal", state.acc), "lambda": state.scratch("shift_lambda", state.rho),
            "volume": state.scratch("shift_volume", state.rho)}


__all__ = ["shift_particles", "compute_shifts", "shift_work", "shift_sums", "limit_shifts", "apply_shift",
           "keep_clear", "wall_images"]
