r"""Analytic wall integrals of the kernel: the fluid fraction :math:`\gamma_a` and its gradient.

For a particle at :math:`\mathbf{x}` with smoothing length :math:`h`, and the fluid region
:math:`\Omega` (the tank less the obstacles),

.. math:: \gamma(\mathbf{x}) = \int_\Omega W(\mathbf{x}-\mathbf{y}, h)\,d\mathbf{y},\qquad
          \nabla\gamma(\mathbf{x}) = \oint_{\partial\Omega} W(\mathbf{x}-\mathbf{y}, h)\,\mathbf{n}\,dS

(:math:`\mathbf{n}` the wall normal into the fluid; Kulasegaram et al. 2004, Ferrand et al. 2013,
eqs. 8-12). They are computed here from the analytic walls (no wall particles, no boundary elements).

**Reduction to three primitives.** In units of h, with :math:`\kappa` the kernel support, every region
used here is an axis-aligned box in the coordinates relative to the particle. The indicator of an interval
is a difference of tails, :math:`1_{\alpha<u<\beta} = 1_{u>\alpha} - 1_{u>\beta}`, and by the reflection
symmetry of W a tail with a negative offset is the whole line less a tail:
:math:`1_{u>\alpha} = 1 - 1_{u>|\alpha|}` for :math:`\alpha<0`. So the integral of W over a box is a
signed sum of the integrals over "orthants" with non-negative offsets,

.. math:: A_0 = 1,\quad A_1(d) = \int_{u>d} W,\quad A_2(d_1,d_2) = \int_{u>d_1,v>d_2} W,\quad
          A_3(d_1,d_2,d_3) = \int_{u>d_1,v>d_2,w>d_3} W

(half-space beyond a wall, the quarter-space beyond an edge, the octant beyond a corner), and the integral
of W over a rectangle of a face at distance t likewise of

.. math:: G_1(t) = \int_{\mathbb{R}^2} W,\quad G_2(t; e) = \int_{v>e} W,\quad
          G_3(t; e_1, e_2) = \int_{v>e_1, w>e_2} W

(a whole plane, a half plane beyond an edge, a quarter plane beyond a corner). :math:`\gamma` is the box
integral over the tank less the box integrals over the obstacles; :math:`\nabla\gamma` has, per axis k,
the face integrals :math:`F(\alpha_k) - F(\beta_k)` of the box's two faces normal to k
(:math:`\partial/\partial x_k` of a box integral). This is exact at faces, edges and corners, and in a
channel narrower than the support (every particle sees both side walls).

**Evaluation.** :math:`A_1, G_1` are 1-D tables; :math:`A_2, G_2` and the half-line integral
:math:`M(s, e) = \int_{w>e} W(\sqrt{s^2+w^2})\,dw` are 2-D tables (bilinear, 257 x 257 nodes on
:math:`[0,\kappa]^2`); :math:`G_3` and :math:`A_3` (only near corners) are Gauss-Legendre quadratures of
M, split at the radii where the kernel polynomial changes piece. The tables are built once per kernel by
Gauss-Legendre quadrature of the kernel, split likewise, so each piece is a smooth integrand. Their error
against brute-force quadrature is tested (``tests/test_wall_integrals.py``: below 1e-5 of the kernel's
integral).

Extra planes (``[[planes]]``, e.g. an inclined floor) enter as half-spaces, :math:`A_1` and
:math:`G_1\mathbf{n}`, superposed: exact for the plane alone, not at its edges with the tank walls.
"""

from __future__ import annotations

import math
from collections import namedtuple
from functools import lru_cache

import numpy as np

from rbcsph.geometry import box_distance, make_planes, plane_distance
from rbcsph.jit import njit, pnjit, prange
from rbcsph.kernels import CUBIC, QUINTIC, WENDLAND_C2, kernel_shape, kernel_sigma

#: nodes of the 1-D tables (A_1, G_1) and per side of the 2-D tables (M, G_2, A_2)
N_1D = 4096
N_2D = 256
#: Gauss-Legendre nodes per piece: table building, and run-time quadrature of G_3, A_3
GL_BUILD = 12
GL_RUN = 6
#: "unbounded" offset (an open tank top), in units of h: anything beyond the support
FAR = 1.0e30

WallTables = namedtuple("WallTables", [
    "kappa",        # kernel support in units of h
    "breaks",       # radii (units of h) where the kernel polynomial changes piece, inside the support
    "a1", "g1",     # (N_1D + 1,) A_1(d), G_1(d) on d = kappa i / N_1D
    "m", "g2", "a2",  # (N_2D + 1, N_2D + 1) M(s, e), G_2(t; e), A_2(d1, d2) on kappa (i, j) / N_2D
    "glx", "glw",   # GL_RUN Gauss-Legendre nodes and weights on [0, 1]
])


def _gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return np.ascontiguousarray(0.5 * (x + 1.0)), np.ascontiguousarray(0.5 * w)


_BREAKS = {CUBIC: (1.0,), WENDLAND_C2: (), QUINTIC: (1.0, 2.0)}


# --------------------------------------------------------------------------------------------------
# Quadrature helpers (units of h)
# --------------------------------------------------------------------------------------------------
@njit(inline="always")
def _w(kid, r):
    """W(r, h = 1) = sigma f(r)."""
    return kernel_sigma(kid) * kernel_shape(kid, r)


@njit
def _pieces(lo, hi, c2, breaks, kappa, out):
    """Split [lo, hi] of a variable v with radius sqrt(c2 + v^2) at the kernel's piece radii and at the
    support; the cut points (sorted, lo and hi included) go to ``out``; returns their count."""
    out[0] = lo
    n = 1
    for i in range(breaks.shape[0] + 1):
        q = breaks[i] if i < breaks.shape[0] else kappa
        if q * q > c2:
            v = math.sqrt(q * q - c2)
            if lo < v < hi:
                out[n] = v
                n += 1
    out[n] = hi
    n += 1
    # insertion sort (at most 4 points)
    for i in range(1, n):
        x = out[i]
        j = i - 1
        while j >= 0 and out[j] > x:
            out[j + 1] = out[j]
            j -= 1
        out[j + 1] = x
    return n


@njit
def half_line_exact(kid, s, e, kappa, breaks, glx, glw):
    """M(s, e) = int_{w > e} W(sqrt(s^2 + w^2)) dw by split Gauss-Legendre quadrature (s, e >= 0)."""
    top2 = kappa * kappa - s * s
    if top2 <= e * e:
        return 0.0
    cuts = np.empty(6)
    n = _pieces(e, math.sqrt(top2), s * s, breaks, kappa, cuts)
    total = 0.0
    for p in range(n - 1):
        a = cuts[p]
        length = cuts[p + 1] - a
        for i in range(glx.shape[0]):
            w = a + length * glx[i]
            total += length * glw[i] * _w(kid, math.sqrt(s * s + w * w))
    return total


@njit
def half_plane_exact(kid, t, e, kappa, breaks, glx, glw):
    """G_2(t; e) = int_{v > e} int W(sqrt(t^2 + v^2 + w^2)) dw dv (t, e >= 0), quadrature of 2 M(., 0)."""
    top2 = kappa * kappa - t * t
    if top2 <= e * e:
        return 0.0
    cuts = np.empty(6)
    n = _pieces(e, math.sqrt(top2), t * t, breaks, kappa, cuts)
    total = 0.0
    for p in range(n - 1):
        a = cuts[p]
        length = cuts[p + 1] - a
        for i in range(glx.shape[0]):
            v = a + length * glx[i]
            total += length * glw[i] * 2.0 * half_line_exact(kid, math.sqrt(t * t + v * v), 0.0, kappa, breaks,
                                                             glx, glw)
    return total


@njit
def quadrant_exact(kid, d1, d2, kappa, breaks, glx, glw):
    """A_2(d1, d2) = int_{u > d1, v > d2} W (d1, d2 >= 0), quadrature of G_2(u; d2) over u."""
    top2 = kappa * kappa - d2 * d2
    if top2 <= d1 * d1:
        return 0.0
    cuts = np.empty(6)
    n = _pieces(d1, math.sqrt(top2), d2 * d2, breaks, kappa, cuts)
    total = 0.0
    for p in range(n - 1):
        a = cuts[p]
        length = cuts[p + 1] - a
        for i in range(glx.shape[0]):
            u = a + length * glx[i]
            total += length * glw[i] * half_plane_exact(kid, u, d2, kappa, breaks, glx, glw)
    return total


@njit
def _plane_exact(kid, t, kappa, breaks, glx, glw):
    """G_1(t) = 2 pi int_t^kappa W(r) r dr (t >= 0)."""
    if t >= kappa:
        return 0.0
    cuts = np.empty(6)
    n = _pieces(t, kappa, 0.0, breaks, kappa, cuts)
    total = 0.0
    for p in range(n - 1):
        a = cuts[p]
        length = cuts[p + 1] - a
        for i in range(glx.shape[0]):
            r = a + length * glx[i]
            total += length * glw[i] * 2.0 * math.pi * _w(kid, r) * r
    return total


@njit
def _halfspace_exact(kid, d, kappa, breaks, glx, glw):
    """A_1(d) = int_d^kappa G_1(t) dt = pi int_d^kappa W(r) r (r - d) ... by quadrature of G_1."""
    if d >= kappa:
        return 0.0
    cuts = np.empty(6)
    n = _pieces(d, kappa, 0.0, breaks, kappa, cuts)
    total = 0.0
    for p in range(n - 1):
        a = cuts[p]
        length = cuts[p + 1] - a
        for i in range(glx.shape[0]):
            # A_1(d) = 2 pi int_d^kappa W(r) r (r - d) dr (swap the order of the two integrals)
            r = a + length * glx[i]
            total += length * glw[i] * 2.0 * math.pi * _w(kid, r) * r * (r - d)
    return total


@pnjit
def _build_2d(kid, kappa, breaks, glx, glw, m, g2, a2):
    n = m.shape[0] - 1
    step = kappa / n
    for i in prange(n + 1):
        for j in range(n + 1):
            x = i * step
            y = j * step
            m[i, j] = half_line_exact(kid, x, y, kappa, breaks, glx, glw)
            g2[i, j] = half_plane_exact(kid, x, y, kappa, breaks, glx, glw)
            a2[i, j] = quadrant_exact(kid, x, y, kappa, breaks, glx, glw) if j >= i else 0.0
    for i in prange(n + 1):  # A_2 is symmetric
        for j in range(i):
            a2[i, j] = a2[j, i]


@pnjit
def _build_1d(kid, kappa, breaks, glx, glw, a1, g1):
    n = a1.shape[0] - 1
    for i in prange(n + 1):
        d = kappa * i / n
        a1[i] = _halfspace_exact(kid, d, kappa, breaks, glx, glw)
        g1[i] = _plane_exact(kid, d, kappa, breaks, glx, glw)


@lru_cache(maxsize=None)
def wall_tables(kid: int, support: float) -> WallTables:
    """The tables of kernel ``kid`` (built once per process: about a second)."""
    breaks = np.array(_BREAKS[kid], dtype=np.float64)
    gx, gw = _gauss(GL_BUILD)
    a1 = np.empty(N_1D + 1)
    g1 = np.empty(N_1D + 1)
    _build_1d(kid, support, breaks, gx, gw, a1, g1)
    m = np.empty((N_2D + 1, N_2D + 1))
    g2 = np.empty_like(m)
    a2 = np.empty_like(m)
    _build_2d(kid, support, breaks, gx, gw, m, g2, a2)
    rx, rw = _gauss(GL_RUN)
    return WallTables(kappa=float(support), breaks=breaks, a1=a1, g1=g1, m=m, g2=g2, a2=a2, glx=rx, glw=rw)


# --------------------------------------------------------------------------------------------------
# Table look-ups (arguments >= 0, units of h)
# --------------------------------------------------------------------------------------------------
@njit(inline="always")
def _lookup_1d(table, kappa, x):
    n = table.shape[0] - 1
    if x >= kappa:
        return 0.0
    s = x * n / kappa
    i = min(int(s), n - 1)
    f = s - i
    return table[i] * (1.0 - f) + table[i + 1] * f


@njit(inline="always")
def _lookup_2d(table, kappa, x, y):
    if x * x + y * y >= kappa * kappa:
        return 0.0
    n = table.shape[0] - 1
    sx = x * n / kappa
    sy = y * n / kappa
    i = min(int(sx), n - 1)
    j = min(int(sy), n - 1)
    fx = sx - i
    fy = sy - j
    return ((table[i, j] * (1.0 - fy) + table[i, j + 1] * fy) * (1.0 - fx)
            + (table[i + 1, j] * (1.0 - fy) + table[i + 1, j + 1] * fy) * fx)


@njit
def quarter_plane(tab, t, e1, e2):
    """G_3(t; e1, e2) = int_{v > e1, w > e2} W(sqrt(t^2 + v^2 + w^2)) (all >= 0): quadrature of M."""
    kappa = tab.kappa
    c2 = t * t + e2 * e2
    top2 = kappa * kappa - c2
    if top2 <= e1 * e1:
        return 0.0
    cuts = np.empty(6)
    n = _pieces(e1, math.sqrt(top2), c2, tab.breaks, kappa, cuts)
    total = 0.0
    for p in range(n - 1):
        a = cuts[p]
        length = cuts[p + 1] - a
        for i in range(tab.glx.shape[0]):
            v = a + length * tab.glx[i]
            total += length * tab.glw[i] * _lookup_2d(tab.m, kappa, math.sqrt(t * t + v * v), e2)
    return total


@njit
def octant(tab, d1, d2, d3):
    """A_3(d1, d2, d3) = int_{u > d1, v > d2, w > d3} W (all >= 0): quadrature of G_3 over u."""
    kappa = tab.kappa
    c2 = d2 * d2 + d3 * d3
    top2 = kappa * kappa - c2
    if top2 <= d1 * d1:
        return 0.0
    cuts = np.empty(6)
    n = _pieces(d1, math.sqrt(top2), c2, tab.breaks, kappa, cuts)
    total = 0.0
    for p in range(n - 1):
        a = cuts[p]
        length = cuts[p + 1] - a
        for i in range(tab.glx.shape[0]):
            u = a + length * tab.glx[i]
            total += length * tab.glw[i] * quarter_plane(tab, u, d2, d3)
    return total


@njit(inline="always")
def tail_volume(tab, count, d1, d2, d3):
    """A_count of the first ``count`` offsets (A_0 = 1)."""
    if count == 0:
        return 1.0
    if count == 1:
        return _lookup_1d(tab.a1, tab.kappa, d1)
    if count == 2:
        return _lookup_2d(tab.a2, tab.kappa, d1, d2)
    return octant(tab, d1, d2, d3)


@njit(inline="always")
def tail_face(tab, t, count, e1, e2):
    """G_(count+1)(t; e1, e2) of the first ``count`` in-plane offsets."""
    if count == 0:
        return _lookup_1d(tab.g1, tab.kappa, t)
    if count == 1:
        return _lookup_2d(tab.g2, tab.kappa, t, e1)
    return quarter_plane(tab, t, e1, e2)


# --------------------------------------------------------------------------------------------------
# Intervals as sums of tails; boxes as sums of orthants
# --------------------------------------------------------------------------------------------------
@njit(inline="always")
def _interval_terms(lo, hi, kappa):
    """1_{lo < u < hi} restricted to |u| < kappa as sum_i coef[i] x (1 if dist[i] < 0 else 1_{u > dist[i]}):
    the tuples ``(coef, dist)`` of the three terms (from lo, from hi, the whole line; coef 0: no term).
    Scalars only, so that the per-particle loops allocate nothing."""
    whole = 0.0
    c_lo = 0.0
    d_lo = -1.0
    if lo <= -kappa:        # + 1_{u > lo}
        whole += 1.0
    elif lo < 0.0:
        whole += 1.0
        c_lo = -1.0
        d_lo = -lo
    elif lo < kappa:
        c_lo = 1.0
        d_lo = lo
    c_hi = 0.0
    d_hi = -1.0
    if hi <= -kappa:        # - 1_{u > hi}
        whole -= 1.0
    elif hi < 0.0:
        whole -= 1.0
        c_hi = 1.0
        d_hi = -hi
    elif hi < kappa:
        c_hi = -1.0
        d_hi = hi
    return (c_lo, c_hi, whole), (d_lo, d_hi, -1.0)


@njit
def box_integral(tab, lo0, lo1, lo2, hi0, hi1, hi2):
    """Integral of W over the box [lo, hi] given relative to the particle, in units of h (lo < hi)."""
    kappa = tab.kappa
    c0, d0 = _interval_terms(lo0, hi0, kappa)
    c1, d1 = _interval_terms(lo1, hi1, kappa)
    c2, d2 = _interval_terms(lo2, hi2, kappa)
    total = 0.0
    for i in range(3):
        if c0[i] == 0.0:
            continue
        for j in range(3):
            if c1[j] == 0.0:
                continue
            for k in range(3):
                if c2[k] == 0.0:
                    continue
                coef = c0[i] * c1[j] * c2[k]
                count = 0
                t0 = t1 = t2 = 0.0
                for d in (d0[i], d1[j], d2[k]):
                    if d >= 0.0:
                        if count == 0:
                            t0 = d
                        elif count == 1:
                            t1 = d
                        else:
                            t2 = d
                        count += 1
                total += coef * tail_volume(tab, count, t0, t1, t2)
    return total


@njit
def rectangle_integral(tab, t, lo1, lo2, hi1, hi2):
    """Integral of W over the rectangle [lo1, hi1] x [lo2, hi2] of a plane at distance |t|, in units of h."""
    kappa = tab.kappa
    at = abs(t)
    if at >= kappa:
        return 0.0
    c1, d1 = _interval_terms(lo1, hi1, kappa)
    c2, d2 = _interval_terms(lo2, hi2, kappa)
    total = 0.0
    for j in range(3):
        if c1[j] == 0.0:
            continue
        for k in range(3):
            if c2[k] == 0.0:
                continue
            coef = c1[j] * c2[k]
            count = 0
            e1 = e2 = 0.0
            for d in (d1[j], d2[k]):
                if d >= 0.0:
                    if count == 0:
                        e1 = d
                    else:
                        e2 = d
                    count += 1
            total += coef * tail_face(tab, at, count, e1, e2)
    return total


# --------------------------------------------------------------------------------------------------
# gamma, grad gamma and the hydrostatic wall moment of every particle
# --------------------------------------------------------------------------------------------------
@njit(inline="always")
def _clamp(x, lo, hi):
    return min(max(x, lo), hi)


@njit
def _box_faces(tab, x, inv_h, lo, hi, sign, gvec, grad, hydro):
    """Add sign x (grad of the integral of W over the box [lo, hi]) [1/m] to ``grad`` (3,) and the
    hydrostatic moment sum_faces g.(x_f - x) grad_f [1/s^2] to ``hydro`` (3,); x_f is the point of the face
    nearest to x (the wall point where the wall pressure is taken)."""
    rl0 = (lo[0] - x[0]) * inv_h
    rl1 = (lo[1] - x[1]) * inv_h
    rl2 = (lo[2] - x[2]) * inv_h
    rh0 = (hi[0] - x[0]) * inv_h
    rh1 = (hi[1] - x[1]) * inv_h
    rh2 = (hi[2] - x[2]) * inv_h
    for k in range(3):
        if k == 0:
            f_lo = rectangle_integral(tab, rl0, rl1, rl2, rh1, rh2)
            f_hi = rectangle_integral(tab, rh0, rl1, rl2, rh1, rh2)
        elif k == 1:
            f_lo = rectangle_integral(tab, rl1, rl0, rl2, rh0, rh2)
            f_hi = rectangle_integral(tab, rh1, rl0, rl2, rh0, rh2)
        else:
            f_lo = rectangle_integral(tab, rl2, rl0, rl1, rh0, rh1)
            f_hi = rectangle_integral(tab, rh2, rl0, rl1, rh0, rh1)
        if f_lo == 0.0 and f_hi == 0.0:
            continue
        # offsets to the two face points nearest to x, other axes clamped into the face
        side = 0.0
        for j in range(3):
            if j != k:
                side += gvec[j] * (_clamp(x[j], lo[j], hi[j]) - x[j])
        g_lo = sign * f_lo * inv_h
        g_hi = -sign * f_hi * inv_h
        grad[k] += g_lo + g_hi
        hydro[k] += g_lo * (gvec[k] * (lo[k] - x[k]) + side) + g_hi * (gvec[k] * (hi[k] - x[k]) + side)


@pnjit
def wall_fields(pos, h, tank, boxes, planes, tab, gvec, gamma, grad, hydro):
    """For every particle: gamma_a, grad gamma_a [1/m] and the hydrostatic wall moment
    H_a = sum_walls g.(x_w - x_a) grad gamma_{a,w} [1/s^2] (x_w the wall point nearest to x_a).

    ``tank`` = [xmin, ymin, zmin, xmax, ymax, zmax] (zmax huge for an open top), ``boxes`` the obstacles
    clipped to the tank, ``planes`` the extra planes (rows point, unit normal into the fluid). The wall
    pressure P_w = P_a + rho_a g.(x_w - x_a) then gives sum_w (P_a + P_w)/rho_a grad gamma_{a,w}
    = 2 P_a/rho_a grad gamma_a + H_a (the symmetric wall term of :mod:`rbcsph.equations`).
    """
    kappa = tab.kappa
    lo_t = tank[0:3]
    hi_t = tank[3:6]
    for a in prange(pos.shape[0]):
        x = pos[a]
        inv_h = 1.0 / h[a]
        reach = kappa * h[a]
        ga = grad[a]    # row views: no allocation in the loop
        ha = hydro[a]
        for k in range(3):
            ga[k] = 0.0
            ha[k] = 0.0
        g = 1.0
        near = False
        for k in range(3):
            if x[k] - lo_t[k] < reach or hi_t[k] - x[k] < reach:
                near = True
        if near:
            g = box_integral(tab, (lo_t[0] - x[0]) * inv_h, (lo_t[1] - x[1]) * inv_h, (lo_t[2] - x[2]) * inv_h,
                             (hi_t[0] - x[0]) * inv_h, (hi_t[1] - x[1]) * inv_h, (hi_t[2] - x[2]) * inv_h)
            _box_faces(tab, x, inv_h, lo_t, hi_t, 1.0, gvec, ga, ha)
        for j in range(boxes.shape[0]):
            lo = boxes[j, 0:3]
            hi = boxes[j, 3:6]
            if box_distance(x[0], x[1], x[2], boxes, j) >= reach:
                continue
            g -= box_integral(tab, (lo[0] - x[0]) * inv_h, (lo[1] - x[1]) * inv_h, (lo[2] - x[2]) * inv_h,
                              (hi[0] - x[0]) * inv_h, (hi[1] - x[1]) * inv_h, (hi[2] - x[2]) * inv_h)
            _box_faces(tab, x, inv_h, lo, hi, -1.0, gvec, ga, ha)
        for j in range(planes.shape[0]):
            d = plane_distance(x[0], x[1], x[2], planes, j)
            if d >= reach:
                continue
            q = max(d, 0.0) * inv_h
            g -= _lookup_1d(tab.a1, kappa, q)
            gn = _lookup_1d(tab.g1, kappa, q) * inv_h
            lever = -d * (gvec[0] * planes[j, 3] + gvec[1] * planes[j, 4] + gvec[2] * planes[j, 5])
            for k in range(3):
                ga[k] += gn * planes[j, 3 + k]
                ha[k] += gn * planes[j, 3 + k] * lever
        gamma[a] = g


class WallGeometry:
    """The walls as the integrals need them: the tank box, the obstacles clipped to it, extra planes."""

    def __init__(self, tank_lo, tank_hi, open_top: bool, boxes: np.ndarray, planes: np.ndarray):
        lo = np.asarray(tank_lo, dtype=float)
        hi = np.asarray(tank_hi, dtype=float).copy()
        if open_top:
            hi[2] = lo[2] + FAR
        self.tank = np.ascontiguousarray(np.concatenate([lo, hi]))
        b = np.asarray(boxes, dtype=float).reshape(-1, 6).copy()
        b[:, 0:3] = np.maximum(b[:, 0:3], lo)
        b[:, 3:6] = np.minimum(b[:, 3:6], hi)
        self.boxes = np.ascontiguousarray(b[np.all(b[:, 0:3] < b[:, 3:6], axis=1)])
        self.planes = np.ascontiguousarray(np.asarray(planes, dtype=float).reshape(-1, 6))

    @classmethod
    def from_case(cls, case) -> "WallGeometry":
        from rbcsph.setup import wall_arrays

        t = case.tank
        lo = np.asarray(t.origin, dtype=float)
        _, boxes = wall_arrays(case)
        extra = np.zeros((0, 6))
        if case.planes:
            extra = make_planes([p.point for p in case.planes], [p.normal for p in case.planes])
        return cls(lo, lo + np.asarray(t.size, dtype=float), t.open_top, boxes, extra)

    def fields(self, pos, h, tab: WallTables, gravity, gamma, grad, hydro) -> None:
        """Fill gamma (N,), grad (N, 3), hydro (N, 3) for the particles at ``pos`` (see :func:`wall_fields`)."""
        wall_fields(pos, h, self.tank, self.boxes, self.planes, tab, np.asarray(gravity, dtype=float),
                    gamma, grad, hydro)

