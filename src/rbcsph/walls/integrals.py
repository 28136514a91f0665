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

**The obstacles' union.** Overlapping or touching obstacles are one solid: its indicator is the signed
sum of the boxes of the inclusion-exclusion formula (:func:`rbcsph.walls.integral_walls.union_terms`; intersections of boxes are boxes,
those of zero volume are dropped), and gamma, grad gamma and H, all linear in the fluid's indicator, take
the same signed sum of box terms.

**The hydrostatic wall moment** :math:`\mathbf{H} = \oint \mathbf{g}\cdot(\mathbf{y}-\mathbf{x})\,
W\,\mathbf{n}\,dS` (the wall pressure :math:`P_w = P_a + \rho\,\mathbf{g}\cdot(\mathbf{y}-\mathbf{x})`
integrated over the walls) is, per face, the face integral times the normal part of
:math:`\mathbf{g}\cdot(\mathbf{y}-\mathbf{x})` plus the in-plane components of g times the first moments
of W over the face's rectangle (:func:`rectangle_moment`): along one in-plane axis the moment is exact,
:math:`\int_{lo}^{hi} v\,W(\sqrt{c^2+v^2})\,dv = \Phi(\sqrt{c^2+lo^2}) - \Phi(\sqrt{c^2+hi^2})`,
:math:`\Phi(r) = \int_r^\kappa W(s)\,s\,ds`, and along the other a signed sum of tails of the 2-D table
:math:`N(s, e) = \int_{w>e}\Phi(\sqrt{s^2+w^2})\,dw`. So each face is integrated as clipped by its
neighbours, and a fluid at rest is balanced at edges and corners (``tests/test_wall_edges.py``).

Extra planes (``[[planes]]``): one normal to an axis clips the tank box (exact); an inclined one that cuts
the tank is refused (:func:`rbcsph.walls.integral_walls.plane_refusal`): the tank less a half-space is no longer a sum of axis-aligned
orthants, and a half-space superposed on the box is wrong where the plane meets a wall (gamma 0.538
instead of 0.704 at a ramp's toe).

**Where things are.** This module holds the integrals themselves: the exact 1-D and 2-D quadratures, their
tables and look-ups, the orthant algebra of boxes and faces, and the lattice sums of the lattice-consistent
wall gradient and moment. It is the one module of the package over 600 lines: these pieces only make sense
together (each table is read by the orthant algebra, each lattice sum mirrors an exact integral). The
particle loops that use them are :mod:`rbcsph.walls.fields`; the walls as those loops take them,
:mod:`rbcsph.walls.integral_walls`.
"""

from __future__ import annotations

import math
from collections import namedtuple
from functools import lru_cache

import numpy as np

from rbcsph.jit import njit, pnjit, prange
from rbcsph.walls.geometry import box_distance
from rbcsph.physics.kernels import CUBIC, QUINTIC, WENDLAND_C2, kernel_shape, kernel_shape_derivative, kernel_sigma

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
    "n",            # (N_2D + 1, N_2D + 1) N(s, e) = int_{w > e} Phi(sqrt(s^2 + w^2)) dw (face moments)
    "glx", "glw",   # GL_RUN Gauss-Legendre nodes and weights on [0, 1]
    "kid",          # the kernel's id (rbcsph.physics.kernels)
    "lattice",      # the particle spacing in units of h0 for the lattice-consistent wall gradient (0: the
                    # exact integral; lattice_tables, solver.wall_gradient)
    "g1s",          # (N_1D + 1,) its plane sums G_1^s(t) on the nodes of g1 (empty when lattice = 0)
    "g2s",          # (N_2D + 1, N_2D + 1) its half-plane sums G_2^s(t; e) on the nodes of g2 (empty: off)
    "moment_s",     # the particle spacing in units of h0 for the lattice-consistent hydrostatic wall moment
                    # (0: the exact moment; lattice_wall_moment, solver.wall_moment)
    "m1s",          # the lattice's first moment M_1^s at that spacing (lattice_first_moment)
    "mom1",         # (2, N_1D + 1) its half-space moment sums A^s(t), B^s(t) (lattice_moment_sums; empty: off)
    "mom2",         # (3, N_2D + 1, N_2D + 1) its quarter-space sums C^s, D^s, E^s (empty when off)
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


@njit(inline="always")
def _piece_end(p, lo, hi, c2, breaks, kappa):
    """End point of piece ``p`` of [lo, hi] of a variable v with radius sqrt(c2 + v^2), [lo, hi] split at
    the kernel's piece radii ``breaks`` (ascending, below the support) and at the support ``kappa``:
    ``(True, v)`` for p <= len(breaks) where the radius breaks[p] (kappa for p = len(breaks)) falls inside,
    v = sqrt(q^2 - c2) with lo < v < hi, ``(False, hi)`` where it does not, and ``(True, hi)`` for
    p = len(breaks) + 1. The cut points come in ascending order (v grows with q), so a quadrature walks the
    pieces as ``a = lo``, then for each p with ``(True, b)`` the piece [a, b] and ``a = b``: scalars only
    (no work array), for the per-particle loops of both targets."""
    nb = breaks.shape[0]
    if p <= nb:
        q = breaks[p] if p < nb else kappa
        if q * q > c2:
            v = math.sqrt(q * q - c2)
            if lo < v < hi:
                return True, v
        return False, hi
    return True, hi


@njit
def half_line_exact(kid, s, e, kappa, breaks, glx, glw):
    """M(s, e) = int_{w > e} W(sqrt(s^2 + w^2)) dw by split Gauss-Legendre quadrature (s, e >= 0)."""
    top2 = kappa * kappa - s * s
    if top2 <= e * e:
        return 0.0
    top = math.sqrt(top2)
    total = 0.0
    a = e
    for p in range(breaks.shape[0] + 2):
        cut, b = _piece_end(p, e, top, s * s, breaks, kappa)
        if not cut:
            continue
        length = b - a
        for i in range(glx.shape[0]):
            w = a + length * glx[i]
            total += length * glw[i] * _w(kid, math.sqrt(s * s + w * w))
        a = b
    return total


@njit
def half_plane_exact(kid, t, e, kappa, breaks, glx, glw):
    """G_2(t; e) = int_{v > e} int W(sqrt(t^2 + v^2 + w^2)) dw dv (t, e >= 0), quadrature of 2 M(., 0)."""
    top2 = kappa * kappa - t * t
    if top2 <= e * e:
        return 0.0
    top = math.sqrt(top2)
    total = 0.0
    a = e
    for p in range(breaks.shape[0] + 2):
        cut, b = _piece_end(p, e, top, t * t, breaks, kappa)
        if not cut:
            continue
        length = b - a
        for i in range(glx.shape[0]):
            v = a + length * glx[i]
            total += length * glw[i] * 2.0 * half_line_exact(kid, math.sqrt(t * t + v * v), 0.0, kappa, breaks,
                                                             glx, glw)
        a = b
    return total


@njit
def quadrant_exact(kid, d1, d2, kappa, breaks, glx, glw):
    """A_2(d1, d2) = int_{u > d1, v > d2} W (d1, d2 >= 0), quadrature of G_2(u; d2) over u."""
    top2 = kappa * kappa - d2 * d2
    if top2 <= d1 * d1:
        return 0.0
    top = math.sqrt(top2)
    total = 0.0
    a = d1
    for p in range(breaks.shape[0] + 2):
        cut, b = _piece_end(p, d1, top, d2 * d2, breaks, kappa)
        if not cut:
            continue
        length = b - a
        for i in range(glx.shape[0]):
            u = a + length * glx[i]
            total += length * glw[i] * half_plane_exact(kid, u, d2, kappa, breaks, glx, glw)
        a = b
    return total


@njit
def _plane_exact(kid, t, kappa, breaks, glx, glw):
    """G_1(t) = 2 pi int_t^kappa W(r) r dr (t >= 0)."""
    if t >= kappa:
        return 0.0
    total = 0.0
    a = t
    for p in range(breaks.shape[0] + 2):
        cut, b = _piece_end(p, t, kappa, 0.0, breaks, kappa)
        if not cut:
            continue
        length = b - a
        for i in range(glx.shape[0]):
            r = a + length * glx[i]
            total += length * glw[i] * 2.0 * math.pi * _w(kid, r) * r
        a = b
    return total


@njit
def radial_moment_exact(kid, r, kappa, breaks, glx, glw):
    """Phi(r) = int_r^kappa W(s) s ds (r >= 0): the first moment of W along a line, since
    int_lo^hi v W(sqrt(c^2 + v^2)) dv = Phi(sqrt(c^2 + lo^2)) - Phi(sqrt(c^2 + hi^2)) for any lo, hi."""
    if r >= kappa:
        return 0.0
    total = 0.0
    a = r
    for p in range(breaks.shape[0] + 2):
        cut, b = _piece_end(p, r, kappa, 0.0, breaks, kappa)
        if not cut:
            continue
        length = b - a
        for i in range(glx.shape[0]):
            q = a + length * glx[i]
            total += length * glw[i] * _w(kid, q) * q
        a = b
    return total


@njit
def moment_line_exact(kid, s, e, kappa, breaks, glx, glw):
    """N(s, e) = int_{w > e} Phi(sqrt(s^2 + w^2)) dw (s, e >= 0), split Gauss-Legendre quadrature."""
    top2 = kappa * kappa - s * s
    if top2 <= e * e:
        return 0.0
    top = math.sqrt(top2)
    total = 0.0
    a = e
    for p in range(breaks.shape[0] + 2):
        cut, b = _piece_end(p, e, top, s * s, breaks, kappa)
        if not cut:
            continue
        length = b - a
        for i in range(glx.shape[0]):
            w = a + length * glx[i]
            total += length * glw[i] * radial_moment_exact(kid, math.sqrt(s * s + w * w), kappa, breaks, glx, glw)
        a = b
    return total


@njit
def _halfspace_exact(kid, d, kappa, breaks, glx, glw):
    """A_1(d) = int_d^kappa G_1(t) dt = pi int_d^kappa W(r) r (r - d) ... by quadrature of G_1."""
    if d >= kappa:
        return 0.0
    total = 0.0
    a = d
    for p in range(breaks.shape[0] + 2):
        cut, b = _piece_end(p, d, kappa, 0.0, breaks, kappa)
        if not cut:
            continue
        length = b - a
        for i in range(glx.shape[0]):
            # A_1(d) = 2 pi int_d^kappa W(r) r (r - d) dr (swap the order of the two integrals)
            r = a + length * glx[i]
            total += length * glw[i] * 2.0 * math.pi * _w(kid, r) * r * (r - d)
        a = b
    return total


@pnjit
def _build_2d(kid, kappa, breaks, glx, glw, m, g2, a2, nm):
    n = m.shape[0] - 1
    step = kappa / n
    for i in prange(n + 1):
        for j in range(n + 1):
            x = i * step
            y = j * step
            m[i, j] = half_line_exact(kid, x, y, kappa, breaks, glx, glw)
            nm[i, j] = moment_line_exact(kid, x, y, kappa, breaks, glx, glw)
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
    nm = np.empty_like(m)
    _build_2d(kid, support, breaks, gx, gw, m, g2, a2, nm)
    rx, rw = _gauss(GL_RUN)
    return WallTables(kappa=float(support), breaks=breaks, a1=a1, g1=g1, m=m, g2=g2, a2=a2, n=nm, glx=rx,
                      glw=rw, kid=int(kid), lattice=0.0, g1s=np.zeros(0),
                      g2s=np.zeros((0, 0)), moment_s=0.0, m1s=0.0,
                      mom1=np.zeros((0, 0)), mom2=np.zeros((0, 0, 0)))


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
    top = math.sqrt(top2)
    total = 0.0
    a = e1
    for p in range(tab.breaks.shape[0] + 2):
        cut, b = _piece_end(p, e1, top, c2, tab.breaks, kappa)
        if not cut:
            continue
        length = b - a
        for i in range(tab.glx.shape[0]):
            v = a + length * tab.glx[i]
            total += length * tab.glw[i] * _lookup_2d(tab.m, kappa, math.sqrt(t * t + v * v), e2)
        a = b
    return total


@njit
def octant(tab, d1, d2, d3):
    """A_3(d1, d2, d3) = int_{u > d1, v > d2, w > d3} W (all >= 0): quadrature of G_3 over u."""
    kappa = tab.kappa
    c2 = d2 * d2 + d3 * d3
    top2 = kappa * kappa - c2
    if top2 <= d1 * d1:
        return 0.0
    top = math.sqrt(top2)
    total = 0.0
    a = d1
    for p in range(tab.breaks.shape[0] + 2):
        cut, b = _piece_end(p, d1, top, c2, tab.breaks, kappa)
        if not cut:
            continue
        length = b - a
        for i in range(tab.glx.shape[0]):
            u = a + length * tab.glx[i]
            total += length * tab.glw[i] * quarter_plane(tab, u, d2, d3)
        a = b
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
def _interval_tails(lo, hi, kappa):
    """:func:`_interval_terms` with the side of each tail: 1_{lo < u < hi} within |u| < kappa as
    sum_i coef[i] x (the whole line if dist[i] < 0, else the tail of the points beyond dist[i] on side
    side[i] = +1 (u > dist) or -1 (u < -dist)). Scalars only (no allocation in the loops)."""
    whole = 0.0
    c_lo = 0.0
    d_lo = -1.0
    s_lo = 1.0
    if lo <= -kappa:
        whole += 1.0
    elif lo < 0.0:          # 1_{u > lo} = 1 - 1_{u < lo}
        whole += 1.0
        c_lo = -1.0
        d_lo = -lo
        s_lo = -1.0
    elif lo < kappa:
        c_lo = 1.0
        d_lo = lo
    c_hi = 0.0
    d_hi = -1.0
    s_hi = 1.0
    if hi <= -kappa:
        whole -= 1.0
    elif hi < 0.0:          # -1_{u > hi} = -1 + 1_{u < hi}
        whole -= 1.0
        c_hi = 1.0
        d_hi = -hi
        s_hi = -1.0
    elif hi < kappa:
        c_hi = -1.0
        d_hi = hi
    return (c_lo, c_hi, whole), (d_lo, d_hi, -1.0), (s_lo, s_hi, 1.0)


@njit(inline="always")
def _interval_terms(lo, hi, kappa):
    """1_{lo < u < hi} restricted to |u| < kappa as sum_i coef[i] x (1 if dist[i] < 0 else 1_{u > dist[i]}):
    the tuples ``(coef, dist)`` of the three terms (from lo, from hi, the whole line; coef 0: no term), by
    the reflection symmetry of W each tail on whichever side (:func:`_interval_tails`, which keeps the side).
    Scalars only, so that the per-particle loops allocate nothing."""
    coef, dist, _ = _interval_tails(lo, hi, kappa)
    return coef, dist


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
    return _rectangle(tab, t, lo1, lo2, hi1, hi2, False)


@njit
def face_gradient_integral(tab, t, lo1, lo2, hi1, hi2, f):
    """The face integral ``f`` (:func:`rectangle_integral`) as the wall gradient takes it: ``f`` itself, or
    with ``tab.lattice`` > 0 its lattice counterpart (:func:`lattice_plane_sums`), the face's rectangle
    decomposed into the same tails beyond its edges, each tail the sum over the lattice continued beyond the
    edge (the tank's lattice is aligned with its walls)."""
    if tab.lattice <= 0.0 or f == 0.0:
        return f
    return _rectangle(tab, t, lo1, lo2, hi1, hi2, True)


@njit
def _rectangle(tab, t, lo1, lo2, hi1, hi2, lattice):
    """:func:`rectangle_integral` (``lattice`` False) or its lattice sum (True, :func:`tail_face_lattice`)."""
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
            if lattice:
                total += coef * tail_face_lattice(tab, at, count, e1, e2)
            else:
                total += coef * tail_face(tab, at, count, e1, e2)
    return total


@njit
def rectangle_moment(tab, t, lo_v, hi_v, lo_w, hi_w):
    """First moment int v W dS over the rectangle [lo_v, hi_v] x [lo_w, hi_w] of a plane at distance |t|
    (v, w in-plane coordinates relative to the particle's foot, units of h):
    int_{lo_w}^{hi_w} [Phi(sqrt(s_lo^2 + w^2)) - Phi(sqrt(s_hi^2 + w^2))] dw, s^2 = t^2 + lo_v^2 (hi_v^2),
    the w-integral a signed sum of tails N(s, e) as in :func:`rectangle_integral` (the whole line 2 N(s, 0))."""
    kappa = tab.kappa
    at = abs(t)
    if at >= kappa:
        return 0.0
    c, d = _interval_terms(lo_w, hi_w, kappa)
    s_lo = math.sqrt(at * at + min(lo_v * lo_v, kappa * kappa))
    s_hi = math.sqrt(at * at + min(hi_v * hi_v, kappa * kappa))
    total = 0.0
    for k in range(3):
        if c[k] == 0.0:
            continue
        if d[k] >= 0.0:
            total += c[k] * (_lookup_2d(tab.n, kappa, s_lo, d[k]) - _lookup_2d(tab.n, kappa, s_hi, d[k]))
        else:
            total += 2.0 * c[k] * (_lookup_2d(tab.n, kappa, s_lo, 0.0) - _lookup_2d(tab.n, kappa, s_hi, 0.0))
    return total


@njit(inline="always")
def _lattice_row(i, beyond, e, s):
    """Offset (units of h) of row ``i`` of the lattice along an in-plane axis: beyond an edge at ``e`` the
    rows (i + 1/2) s past it (i >= 0), along a free axis i s (all i)."""
    return e + (i + 0.5) * s if beyond else i * s


@njit
def _lattice_tail(kid, kappa, s, t, e1, e2, count):
    r"""Minus the sum of :math:`s^3\,\partial_n W` over the lattice sites beyond a plane at distance t and
    beyond ``count`` of its in-plane edges at e1, e2 (units of h), seen from a site: layers at
    :math:`u_j = t + (j+\frac12)s`, in-plane rows at :math:`e + (m+\frac12)s` beyond an edge, :math:`ls`
    (all l) along a free in-plane axis (:func:`_lattice_row`)."""
    reach = int(kappa / s) + 1
    total = 0.0
    u = t + 0.5 * s
    while u < kappa:
        for m in range(0 if count >= 1 else -reach, reach + 1):
            v = _lattice_row(m, count >= 1, e1, s)
            for l in range(0 if count >= 2 else -reach, reach + 1):
                w = _lattice_row(l, count >= 2, e2, s)
                r = math.sqrt(u * u + v * v + w * w)
                if r < kappa:
                    total -= s * s * s * u * kernel_sigma(kid) * kernel_shape_derivative(kid, r) / r
        u += s
    return total


@njit(inline="always")
def tail_face_lattice(tab, t, count, e1, e2):
    """The lattice counterpart of :func:`tail_face`: G_1^s, G_2^s from their tables, G_3^s (only near
    corners) summed directly."""
    if count == 0:
        return _lookup_1d(tab.g1s, tab.kappa, t)
    if count == 1:
        return _lookup_2d(tab.g2s, tab.kappa, t, e1)
    return _lattice_tail(tab.kid, tab.kappa, tab.lattice, t, e1, e2, 2)


@pnjit
def lattice_plane_sums(kid, kappa, s, out, out2):
    r"""The lattice plane sums :math:`G_1^s(t)` on ``t = kappa i / (len(out) - 1)`` (units of h; ``s`` the
    particle spacing in units of h): minus the sum of :math:`V\,\partial_n W` over the cubic lattice of
    spacing s continued through a plane wall, seen from a lattice site at distance t from the wall,

    .. math:: G_1^s(t) = \sum_{j\ge 0}\sum_{m,l\in\mathbb{Z}} s^3\,u_j\,
              \frac{-W'(r)}{r},\qquad u_j = t + (j + \tfrac12)s,\quad r^2 = u_j^2 + (m^2 + l^2)s^2

    (the layers of the lattice beyond the wall at (j + 1/2) s, the first fluid layer being s/2 in front of
    it). Its exact counterpart is :math:`G_1(t) = \int_{\mathbb{R}^2} W` (the gradient of the fluid
    fraction of a half-space, :math:`\partial\gamma/\partial t`). On the initial lattice the fluid's own
    sum :math:`\sum_b V_b\nabla W_{ab}` is :math:`G_1^s`, not :math:`G_1`, by the symmetry of the whole
    lattice about a site (cubic, h = 1.2 s, wall-normal, units of 1/h: 0.564 and 0.025 in the first two
    layers against the exact 0.545 and 0.055; ``python tools/lattice_quadrature.py``), and the symmetric
    pressure term multiplies the difference by :math:`2P_a/\rho_a`, pushing the first layer into the wall
    (docs/formulation.md, "What is left: lattice quadrature").

    Into ``out`` (N + 1,), :math:`G_1^s(t)` on t = kappa i / N; into ``out2`` (M + 1, M + 1) the half-plane
    sums :math:`G_2^s(t; e)` on kappa (i, j) / M, the in-plane rows beyond an edge at e
    (:func:`_lattice_tail`)."""
    n = out.shape[0] - 1
    for i in prange(n + 1):
        out[i] = _lattice_tail(kid, kappa, s, kappa * i / n, 0.0, 0.0, 0)
    m = out2.shape[0] - 1
    for i in prange(m + 1):
        for j in range(m + 1):
            out2[i, j] = _lattice_tail(kid, kappa, s, kappa * i / m, kappa * j / m, 0.0, 1)


@lru_cache(maxsize=16)
def lattice_tables(kid: int, support: float, spacing_over_h: float, gradient: bool = True,
                   moment: bool = False) -> WallTables:
    """The wall tables of kernel ``kid`` with the lattice-consistent wall gradient (``gradient``,
    :func:`face_gradient_integral`) and hydrostatic wall moment (``moment``, :func:`lattice_wall_moment`)
    for a particle spacing of ``spacing_over_h`` smoothing lengths."""
    tab = wall_tables(kid, support)
    if gradient:
        g1s = np.empty(N_1D + 1)
        g2s = np.empty((N_2D + 1, N_2D + 1))
        lattice_plane_sums(kid, float(support), float(spacing_over_h), g1s, g2s)
        tab = tab._replace(lattice=float(spacing_over_h), g1s=g1s, g2s=g2s)
    if moment:
        mom1 = np.empty((2, N_1D + 1))
        mom2 = np.empty((3, N_2D + 1, N_2D + 1))
        lattice_moment_sums(kid, float(support), float(spacing_over_h), mom1, mom2)
        tab = tab._replace(moment_s=float(spacing_over_h),
                           m1s=lattice_first_moment(kid, float(support), float(spacing_over_h)),
                           mom1=mom1, mom2=mom2)
    return tab


# --------------------------------------------------------------------------------------------------
# The lattice-consistent hydrostatic wall moment
# --------------------------------------------------------------------------------------------------
@njit(inline="always")
def _lattice_range(dist, s, reach):
    """The row indices of one axis of a lattice orthant: beyond ``dist`` >= 0 the rows i >= 0 at
    dist + (i + 1/2) s, the whole line (dist < 0) the rows |i| <= reach at i s."""
    if dist < 0.0:
        return -reach, reach + 1
    return 0, reach + 1


@njit(inline="always")
def _lattice_coord(i, dist, side, s):
    """Offset (units of h) of row ``i`` of one axis (:func:`_lattice_range`)."""
    if dist < 0.0:
        return i * s
    return side * (dist + (i + 0.5) * s)


@njit
def lattice_orthant_moment(kid, kappa, s, d0, s0, d1, s1, d2, s2, g0, g1, g2):
    r"""The lattice's first-moment sum over one orthant, applied to g:
    :math:`\sum_b s^3\,\sigma\,(-w'(q_b)/q_b)\,\mathbf{d}_b\,(\mathbf{d}_b\cdot\mathbf{g})` over the lattice
    sites :math:`\mathbf{d}_b` (units of h) of the orthant: along axis k the rows beyond ``d_k`` >= 0 on side
    ``s_k`` (:func:`_lattice_coord`), or the whole line (``d_k`` < 0), rows i s through the particle.
    On a lattice site this is :math:`\sum_b V_b\,\mathbf{g}\cdot(\mathbf{x}_b-\mathbf{x}_a)
abla_aW_{ab}`
    over those sites (:func:`lattice_wall_moment`). Returns the three components."""
    reach = int(kappa / s) + 1
    sig = kernel_sigma(kid)
    lo0, hi0 = _lattice_range(d0, s, reach)
    lo1, hi1 = _lattice_range(d1, s, reach)
    lo2, hi2 = _lattice_range(d2, s, reach)
    k2 = kappa * kappa
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
    for i in range(lo0, hi0):
        u = _lattice_coord(i, d0, s0, s)
        if u * u >= k2:
            continue
        for j in range(lo1, hi1):
            v = _lattice_coord(j, d1, s1, s)
            uv = u * u + v * v
            if uv >= k2:
                continue
            for k in range(lo2, hi2):
                w = _lattice_coord(k, d2, s2, s)
                q2 = uv + w * w
                if q2 >= k2 or q2 == 0.0:
                    continue
                q = math.sqrt(q2)
                c = -s * s * s * sig * kernel_shape_derivative(kid, q) / q * (u * g0 + v * g1 + w * g2)
                r0 += c * u
                r1 += c * v
                r2 += c * w
    return r0, r1, r2


@pnjit
def lattice_moment_sums(kid, kappa, s, mom1, mom2):
    r"""The tables of :func:`lattice_orthant_moment` (``c_b`` = :math:`s^3\sigma(-w'(q_b)/q_b)`):
    beyond one plane at distance t (rows :math:`u = t + (i+rac12)s`) the normal and in-plane sums
    :math:`A^s(t) = \sum c_b u^2`, :math:`B^s(t) = \sum c_b v^2` into ``mom1`` on t = kappa i / N; beyond two
    planes at distances (a, b) (rows u, v beyond them, w free) :math:`C^s(a, b) = \sum c_b u^2`,
    :math:`D^s(a, b) = \sum c_b w^2`, :math:`E^s(a, b) = \sum c_b u v` into ``mom2`` on kappa (i, j) / M.
    The mixed sums of a free axis vanish by its symmetry."""
    n = mom1.shape[1] - 1
    for i in prange(n + 1):
        t = kappa * i / n
        mom1[0, i] = lattice_orthant_moment(kid, kappa, s, t, 1.0, -1.0, 1.0, -1.0, 1.0, 1.0, 0.0, 0.0)[0]
        mom1[1, i] = lattice_orthant_moment(kid, kappa, s, t, 1.0, -1.0, 1.0, -1.0, 1.0, 0.0, 1.0, 0.0)[1]
    m = mom2.shape[1] - 1
    for i in prange(m + 1):
        a = kappa * i / m
        for j in range(m + 1):
            b = kappa * j / m
            c, e, _ = lattice_orthant_moment(kid, kappa, s, a, 1.0, b, 1.0, -1.0, 1.0, 1.0, 0.0, 0.0)
            mom2[0, i, j] = c
            mom2[2, i, j] = e
            mom2[1, i, j] = lattice_orthant_moment(kid, kappa, s, a, 1.0, b, 1.0, -1.0, 1.0, 0.0, 0.0, 1.0)[2]


@njit(inline="always")
def _orthant_moment(tab, e0, f0, e1, f1, e2, f2, g0, g1, g2):
    """:func:`lattice_orthant_moment` from the tables (one or two tail axes) or summed (three, corners)."""
    kappa = tab.kappa
    n_tails = (e0 >= 0.0) + (e1 >= 0.0) + (e2 >= 0.0)
    if n_tails == 1:
        t = e0 if e0 >= 0.0 else (e1 if e1 >= 0.0 else e2)
        a = _lookup_1d(tab.mom1[0], kappa, t)
        b = _lookup_1d(tab.mom1[1], kappa, t)
        return (a if e0 >= 0.0 else b) * g0, (a if e1 >= 0.0 else b) * g1, (a if e2 >= 0.0 else b) * g2
    if n_tails == 2:
        if e2 < 0.0:        # tails along 0, 1; 2 free
            c01 = _lookup_2d(tab.mom2[0], kappa, e0, e1)
            c10 = _lookup_2d(tab.mom2[0], kappa, e1, e0)
            e = _lookup_2d(tab.mom2[2], kappa, e0, e1) * f0 * f1
            return c01 * g0 + e * g1, c10 * g1 + e * g0, _lookup_2d(tab.mom2[1], kappa, e0, e1) * g2
        if e1 < 0.0:        # tails along 0, 2; 1 free
            c02 = _lookup_2d(tab.mom2[0], kappa, e0, e2)
            c20 = _lookup_2d(tab.mom2[0], kappa, e2, e0)
            e = _lookup_2d(tab.mom2[2], kappa, e0, e2) * f0 * f2
            return c02 * g0 + e * g2, _lookup_2d(tab.mom2[1], kappa, e0, e2) * g1, c20 * g2 + e * g0
        c12 = _lookup_2d(tab.mom2[0], kappa, e1, e2)    # tails along 1, 2; 0 free
        c21 = _lookup_2d(tab.mom2[0], kappa, e2, e1)
        e = _lookup_2d(tab.mom2[2], kappa, e1, e2) * f1 * f2
        return _lookup_2d(tab.mom2[1], kappa, e1, e2) * g0, c12 * g1 + e * g2, c21 * g2 + e * g1
    return lattice_orthant_moment(tab.kid, kappa, tab.moment_s, e0, f0, e1, f1, e2, f2, g0, g1, g2)


@lru_cache(maxsize=64)
def lattice_first_moment(kid: int, support: float, spacing_over_h: float) -> float:
    r""":math:`M_1^s = \sum_b s^3\sigma(-w'(q_b)/q_b)\,z_b^2` over the whole cubic lattice of spacing s
    (units of h) about a site: the SPH gradient of a linear field on that lattice is :math:`M_1^s` times
    the true one (exact: 1; cubic at h = 1.2 dx: 0.982)."""
    return float(lattice_orthant_moment(kid, float(support), float(spacing_over_h), -1.0, 1.0, -1.0, 1.0,
                                        -1.0, 1.0, 0.0, 0.0, 1.0)[2])


@njit
def lattice_box_moment(tab, lo0, lo1, lo2, hi0, hi1, hi2, g0, g1, g2):
    """:func:`lattice_orthant_moment` over the box [lo, hi] (relative to the particle, units of h) as a
    signed sum of orthants (:func:`_interval_tails`), the lattice anchored at each face (rows at
    (i + 1/2) s beyond it) and through the particle along a whole line. Returns the three components."""
    kappa = tab.kappa
    c0, e0, f0 = _interval_tails(lo0, hi0, kappa)
    c1, e1, f1 = _interval_tails(lo1, hi1, kappa)
    c2, e2, f2 = _interval_tails(lo2, hi2, kappa)
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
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
                if e0[i] < 0.0 and e1[j] < 0.0 and e2[k] < 0.0:   # the whole lattice: M_1^s g
                    r0 += coef * tab.m1s * g0
                    r1 += coef * tab.m1s * g1
                    r2 += coef * tab.m1s * g2
                    continue
                t0, t1, t2 = _orthant_moment(tab, e0[i], f0[i], e1[j], f1[j], e2[k], f2[k], g0, g1, g2)
                r0 += coef * t0
                r1 += coef * t1
                r2 += coef * t2
    return r0, r1, r2


@njit
def lattice_wall_moment(tab, x, inv_h, lo_t, hi_t, boxes, signs, reach, gamma_a, gvec, hydro):
    r"""The lattice-consistent hydrostatic wall moment into ``hydro`` (3,) [m/s^2] (``solver.wall_moment =
    "lattice"``): :math:`\mathbf{H}^s_a = \mathbf{T}^s_a\mathbf{g} - \gamma_a M_1^s\mathbf{g}`, with
    :math:`\mathbf{T}^s_a\mathbf{g} = \sum_{b\in\Omega} V_b\,\mathbf{g}\cdot(\mathbf{x}_b-\mathbf{x}_a)\,
    
abla_aW_{ab}` summed over the lattice sites of the fluid region (the tank less the obstacles,
    :func:`lattice_box_moment`) and :math:`M_1^s` the whole lattice's first moment.

    Why: for a fluid at rest, :math:`P_b = P_a + 
ho\,\mathbf{g}\cdot(\mathbf{x}_b - \mathbf{x}_a)`, the
    symmetric pressure sum of an interior particle is :math:`-M_1^s\mathbf{g}` (0.982 g for the cubic kernel at
    h = 1.2 dx), not -g. The exact moment (:func:`_box_faces`) completes a wall particle's sum to
    :math:`-\gamma_a\mathbf{g}` instead, so that after the division by gamma the wall layers are balanced
    and the interior is not: the difference, (1 - M_1^s) g = 0.18 m/s^2 up along the walls, drives a
    circulation (docs/history.md, section 22). With :math:`\mathbf{H}^s` every particle of the initial
    lattice feels the interior's :math:`-M_1^s\mathbf{g}`, and the remaining uniform deficit is taken up by a
    uniform compression. As :math:`s	o0`, :math:`\mathbf{H}^s` tends to the exact moment."""
    m0, m1, m2 = lattice_box_moment(tab, (lo_t[0] - x[0]) * inv_h, (lo_t[1] - x[1]) * inv_h,
                                    (lo_t[2] - x[2]) * inv_h, (hi_t[0] - x[0]) * inv_h,
                                    (hi_t[1] - x[1]) * inv_h, (hi_t[2] - x[2]) * inv_h,
                                    gvec[0], gvec[1], gvec[2])
    for j in range(boxes.shape[0]):
        if box_distance(x[0], x[1], x[2], boxes, j) >= reach:
            continue
        lo = boxes[j, 0:3]
        hi = boxes[j, 3:6]
        b0, b1, b2 = lattice_box_moment(tab, (lo[0] - x[0]) * inv_h, (lo[1] - x[1]) * inv_h,
                                        (lo[2] - x[2]) * inv_h, (hi[0] - x[0]) * inv_h,
                                        (hi[1] - x[1]) * inv_h, (hi[2] - x[2]) * inv_h,
                                        gvec[0], gvec[1], gvec[2])
        m0 -= signs[j] * b0
        m1 -= signs[j] * b1
        m2 -= signs[j] * b2
    hydro[0] = m0 - gamma_a * tab.m1s * gvec[0]
    hydro[1] = m1 - gamma_a * tab.m1s * gvec[1]
    hydro[2] = m2 - gamma_a * tab.m1s * gvec[2]
