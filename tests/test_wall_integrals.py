"""The analytic wall integrals gamma and grad gamma (rbcsph.walls.integrals) against brute-force quadrature.

The reference integrates W and grad W over the fluid region (tank box less obstacle boxes, relative to the
particle, clipped to the support cube) with tensor Gauss-Legendre rules split at the particle, so that it
shares nothing with the tables but the kernel. Measured largest error over these cases and the three kernels
(64 nodes instead of 48 move it by less than 3e-7): 8.0e-6 of the kernel's integral (1) for gamma, 7.7e-6 of G_1(0) (the whole-plane integral, the scale
of |grad gamma| h) for the gradient, both quintic. Bound: 1.5e-5 for each, about twice that.
"""

import numpy as np
import pytest

from rbcsph.jit import njit
from rbcsph.physics.kernels import KERNELS, kernel_shape, kernel_shape_derivative, kernel_sigma
from rbcsph.walls.integral_walls import WallGeometry
from rbcsph.walls.integrals import box_integral, wall_tables

GL_X, GL_W = np.polynomial.legendre.leggauss(48)
#: bound on |gamma - reference| and on max |grad gamma - reference| / G_1(0) (measured largest 8.0e-6, 7.7e-6)
BOUND = 1.5e-5


def _nodes(lo, hi, kappa):
    """1-D nodes and weights on [lo, hi] clipped to [-kappa, kappa], split at 0."""
    lo, hi = max(lo, -kappa), min(hi, kappa)
    xs, ws = [], []
    for a, b in ((lo, min(hi, 0.0)), (max(lo, 0.0), hi)):
        if b > a:
            xs.append(a + (b - a) * 0.5 * (GL_X + 1.0))
            ws.append((b - a) * 0.5 * GL_W)
    if not xs:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(xs), np.concatenate(ws)


@njit
def _shapes(kid, r, f, df):
    for i in range(r.size):
        f.flat[i] = kernel_shape(kid, r.flat[i])
        df.flat[i] = kernel_shape_derivative(kid, r.flat[i])


def _box_reference(kid, kappa, lo, hi):
    """int W and int grad_x W over the box [lo, hi] given relative to the particle (h = 1)."""
    grids = [_nodes(lo[k], hi[k], kappa) for k in range(3)]
    if any(len(g[0]) == 0 for g in grids):
        return 0.0, np.zeros(3)
    u, v, w = np.meshgrid(grids[0][0], grids[1][0], grids[2][0], indexing="ij")
    wt = (grids[0][1][:, None, None] * grids[1][1][None, :, None] * grids[2][1][None, None, :])
    r = np.sqrt(u * u + v * v + w * w)
    sig = kernel_sigma(kid)
    wr = np.empty_like(r)
    dwr = np.empty_like(r)
    _shapes(kid, r, wr, dwr)
    wr *= sig
    dwr *= sig
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(r > 0, dwr / r, 0.0)
    vol = float(np.sum(wt * wr))
    # grad_x W(x - y) = f (x - y) = -f u
    grad = -np.array([np.sum(wt * f * u), np.sum(wt * f * v), np.sum(wt * f * w)])
    return vol, grad


def _reference(kid, kappa, x, tank_lo, tank_hi, boxes=()):
    vol, grad = _box_reference(kid, kappa, np.subtract(tank_lo, x), np.subtract(tank_hi, x))
    for lo, hi in boxes:
        v, g = _box_reference(kid, kappa, np.subtract(lo, x), np.subtract(hi, x))
        vol -= v
        grad -= g
    return vol, grad


def _computed(info, x, tank_lo, tank_hi, boxes=(), open_top=False):
    tab = wall_tables(info.kid, info.support)
    b = np.array([list(lo) + list(hi) for lo, hi in boxes], dtype=float).reshape(-1, 6)
    geo = WallGeometry(tank_lo, tank_hi, open_top, b, np.zeros((0, 6)))
    gamma = np.empty(1)
    grad = np.empty((1, 3))
    hydro = np.empty((1, 3))
    geo.fields(np.array([x], dtype=float), np.ones(1), tab, (0.0, 0.0, -9.81), gamma, grad, hydro)
    return gamma[0], grad[0], hydro[0]


BIG = 20.0
# name: particle position and the walls it is near (units of h; tank [0, BIG]^3 unless said)
CASES = {
    "plane": dict(x=(10.0, 10.0, 0.45)),
    "plane-far": dict(x=(10.0, 10.0, 1.7)),
    "tank-edge": dict(x=(0.6, 10.0, 0.45)),
    "tank-corner": dict(x=(0.5, 0.7, 0.45)),
    "narrow-channel": dict(x=(10.0, 0.6, 0.8), hi=(BIG, 1.3, BIG)),
    "box-face": dict(x=(10.0, 10.0, 5.6), boxes=[((8.0, 8.0, 2.0), (12.0, 12.0, 5.0))]),
    "box-edge": dict(x=(12.4, 10.0, 5.5), boxes=[((8.0, 8.0, 2.0), (12.0, 12.0, 5.0))]),
    "box-corner": dict(x=(12.3, 12.5, 5.4), boxes=[((8.0, 8.0, 2.0), (12.0, 12.0, 5.0))]),
    "box-on-floor": dict(x=(12.5, 10.0, 0.5), boxes=[((8.0, 8.0, 0.0), (12.0, 12.0, 5.0))]),
    "thin-box": dict(x=(10.0, 10.0, 5.5), boxes=[((9.5, 8.0, 4.0), (10.3, 12.0, 4.9))]),
}


@pytest.mark.parametrize("kernel", list(KERNELS))
@pytest.mark.parametrize("name", list(CASES))
def test_gamma_and_gradient_match_quadrature(kernel, name):
    info = KERNELS[kernel]
    c = CASES[name]
    lo, hi = (0.0, 0.0, 0.0), c.get("hi", (BIG, BIG, BIG))
    boxes = c.get("boxes", ())
    gamma, grad, _ = _computed(info, c["x"], lo, hi, boxes)
    ref_gamma, ref_grad = _reference(info.kid, info.support, c["x"], lo, hi, boxes)
    scale = wall_tables(info.kid, info.support).g1[0]
    assert abs(gamma - ref_gamma) <= BOUND, (gamma, ref_gamma)
    assert np.max(np.abs(grad - ref_grad)) <= BOUND * scale, (grad, ref_grad)
    assert ref_gamma < 0.999 or name == "plane-far"  # the case does test a cut support


def test_far_from_walls_is_whole_kernel():
    info = KERNELS["cubic"]
    gamma, grad, hydro = _computed(info, (10.0, 10.0, 10.0), (0, 0, 0), (BIG,) * 3)
    assert gamma == 1.0 and np.all(grad == 0.0) and np.all(hydro == 0.0)


def test_open_top_has_no_lid():
    info = KERNELS["cubic"]
    closed = _computed(info, (10.0, 10.0, 19.5), (0, 0, 0), (BIG,) * 3)
    open_ = _computed(info, (10.0, 10.0, 19.5), (0, 0, 0), (BIG,) * 3, open_top=True)
    assert closed[0] < 0.99 and open_[0] == 1.0


def test_hydrostatic_moment_at_the_floor():
    """H = g.(x_w - x) grad gamma: at a floor a distance d below, g.(x_w - x) = 9.81 d, along +z."""
    info = KERNELS["cubic"]
    _, grad, hydro = _computed(info, (10.0, 10.0, 0.7), (0, 0, 0), (BIG,) * 3)
    assert grad[2] > 0.1
    np.testing.assert_allclose(hydro, 9.81 * 0.7 * grad, rtol=1e-12, atol=1e-15)


def test_box_integral_is_additive():
    """Splitting a box in two along any axis adds up (the orthant algebra, independent of the tables)."""
    tab = wall_tables(KERNELS["quintic"].kid, 3.0)
    whole = box_integral(tab, -0.7, -1.1, -0.4, 1.3, 0.9, 2.2)
    for axis in range(3):
        lo = [-0.7, -1.1, -0.4]
        hi = [1.3, 0.9, 2.2]
        cut = 0.35
        a_hi = list(hi)
        a_hi[axis] = cut
        b_lo = list(lo)
        b_lo[axis] = cut
        parts = box_integral(tab, *lo, *a_hi) + box_integral(tab, *b_lo, *hi)
        assert abs(parts - whole) < 1e-12
