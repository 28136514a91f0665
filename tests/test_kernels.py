"""SPH kernels W(r, h) in 3-D and their radial derivatives (rbcsph.physics.kernels).

Theory checked, for every kernel of ``KERNELS`` (cubic B-spline, Wendland C2, quintic spline):

- normalisation: the integral of W over space, 4 pi int_0^{kappa h} r^2 W(r, h) dr, is 1 for every h;
- second moment: int r^2 W dV = M2 h^2, with the exact value M2 of the piecewise polynomial
  (integrated by hand: 9/10 cubic, 4/5 Wendland C2, 7/5 quintic);
- the discrete counterparts on a lattice of spacing dx with h = 1.2 dx (and 1.5 dx): the partition of
  unity sum_b dx^3 W(x - x_b) = 1 and sum_b dx^3 grad W(x - x_b) = 0 at points in the bulk, to the accuracy
  of the lattice quadrature;
- dW/dr (kernel_dw) is the derivative of W (kernel_w): central finite differences at many q, including
  on both sides of the branch points q = 1, 2 (and 3) where the pieces join;
- W >= 0, dW/dr <= 0, and W = dW/dr = 0 at and beyond the support kappa h;
- F = (1/r) dW/dr (kernel_f) is 0 at r = 0 and equals kernel_dw / r elsewhere;
- kernel_info rejects unknown names with InputError.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from rbcsph.errors import InputError
from rbcsph.physics.kernels import KERNELS, kernel_dw, kernel_f, kernel_info, kernel_w

NAMES = list(KERNELS)
# int r^2 W dV / h^2, exact (pieces of f(q) times 4 pi sigma q^4 integrated as polynomials)
SECOND_MOMENT = {"cubic": 9.0 / 10.0, "wendland-c2": 4.0 / 5.0, "quintic": 7.0 / 5.0}


def _branch_points(info, h):
    return [k * h for k in range(1, int(round(info.support)) + 1)]


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("h", [1.0, 0.037, 2.9])
def test_normalisation(name, h):
    """4 pi int_0^{kappa h} r^2 W(r, h) dr = 1 (the kernel is a unit-mass approximation of delta)."""
    info = KERNELS[name]
    integral, err = quad(lambda r: 4.0 * math.pi * r * r * kernel_w(info.kid, r, h), 0.0, info.support * h,
                         points=_branch_points(info, h)[:-1], epsabs=0.0, epsrel=1e-13, limit=200)
    assert integral == pytest.approx(1.0, rel=1e-12, abs=0.0)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("h", [1.0, 0.25])
def test_second_moment(name, h):
    """int r^2 W dV = M2 h^2 with the exact M2 (finite, and scaling as h^2: the O(h^2) smoothing error)."""
    info = KERNELS[name]
    m2, _ = quad(lambda r: 4.0 * math.pi * r ** 4 * kernel_w(info.kid, r, h), 0.0, info.support * h,
                 points=_branch_points(info, h)[:-1], epsabs=0.0, epsrel=1e-13, limit=200)
    assert np.isfinite(m2)
    assert m2 / h ** 2 == pytest.approx(SECOND_MOMENT[name], rel=1e-12)


def _lattice_sums(kid, support, h_over_dx, x):
    """sum_b dx^3 W(x - x_b) and sum_b dx^3 grad W(x - x_b) for the unit lattice (dx = 1) around x."""
    reach = int(math.ceil(support * h_over_dx)) + 1
    ax = np.arange(-reach, reach + 1, dtype=float)
    grid = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), axis=-1).reshape(-1, 3)
    s = 0.0
    g = np.zeros(3)
    for xb in grid:
        d = x - xb
        r = math.sqrt(float(d @ d))
        s += kernel_w(kid, r, h_over_dx)
        g += kernel_f(kid, r, h_over_dx) * d
    return s, g


# worst error measured over the sample points below (printed by the test), tolerance ~2.5x that:
#   cubic 1.2: 5.6e-3, 2.4e-2;  1.5: 1.8e-3, 8.4e-3      wendland-c2 1.2: 1.8e-2, 6.0e-2;  1.5: 3.1e-3, 1.3e-2
#   quintic 1.2: 1.4e-4, 5.8e-4;  1.5: 7.7e-5, 3.6e-4   (the quintic, wider and smoother, sums best)
LATTICE_TOL = {  # (|sum V W - 1|, h |sum V grad W|) per (kernel, h/dx)
    ("cubic", 1.2): (1.5e-2, 6e-2), ("cubic", 1.5): (5e-3, 2.5e-2),
    ("wendland-c2", 1.2): (4e-2, 1.5e-1), ("wendland-c2", 1.5): (1e-2, 4e-2),
    ("quintic", 1.2): (5e-4, 2e-3), ("quintic", 1.5): (3e-4, 1e-3),
}


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("h_over_dx", [1.2, 1.5])
def test_lattice_partition_of_unity(name, h_over_dx):
    """In the bulk of a lattice, sum_b V_b W(x - x_b) ~ 1 and sum_b V_b grad W(x - x_b) ~ 0 (V_b = dx^3),
    at lattice sites (where the gradient sum vanishes by symmetry) and at points between them."""
    info = KERNELS[name]
    rng = np.random.default_rng(7)
    points = np.vstack([np.zeros((1, 3)), [[0.5, 0.5, 0.5], [0.5, 0.0, 0.0]], rng.random((6, 3))])
    worst_w = worst_g = 0.0
    for x in points:
        s, g = _lattice_sums(info.kid, info.support, h_over_dx, x)
        worst_w = max(worst_w, abs(s - 1.0))
        worst_g = max(worst_g, float(np.linalg.norm(g)) * h_over_dx)
    print(f"{name} h/dx={h_over_dx}: max |sum V W - 1| = {worst_w:.3g}, max h |sum V gradW| = {worst_g:.3g}")
    tol_w, tol_g = LATTICE_TOL[(name, h_over_dx)]
    assert worst_w < tol_w
    assert worst_g < tol_g
    s0, g0 = _lattice_sums(info.kid, info.support, h_over_dx, np.zeros(3))
    assert np.abs(g0).max() < 1e-14  # exact cancellation at a lattice site


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("h", [1.0, 0.03])
def test_dw_is_derivative_of_w(name, h):
    """kernel_dw(r) = d/dr kernel_w(r) (central differences, step 1e-6 h; error O(step^2 W''')),
    on a grid of q and on both sides of each branch point q = 1, 2, 3."""
    info = KERNELS[name]
    kid = info.kid
    qs = list(np.linspace(0.0, info.support + 0.5, 301)[1:])
    for qb in range(1, int(round(info.support)) + 1):
        qs += [qb - 1e-3, qb - 1e-5, qb + 1e-5, qb + 1e-3]
    step = 1e-6 * h
    scale = max(abs(kernel_dw(kid, q * h, h)) for q in np.linspace(0.0, info.support, 200))
    worst = 0.0
    for q in qs:
        r = q * h
        fd = (kernel_w(kid, r + step, h) - kernel_w(kid, r - step, h)) / (2.0 * step)
        worst = max(worst, abs(fd - kernel_dw(kid, r, h)) / scale)
    assert worst < 1e-7


@pytest.mark.parametrize("name", NAMES)
def test_sign_and_compact_support(name):
    """W >= 0 and dW/dr <= 0 inside the support; W and dW/dr are 0 at r = kappa h and beyond;
    W is continuous at the branch points."""
    info = KERNELS[name]
    kid, h = info.kid, 0.75  # binary-exact, so (kappa h) / h == kappa
    for q in np.linspace(0.0, info.support, 1001):
        assert kernel_w(kid, q * h, h) >= 0.0
        assert kernel_dw(kid, q * h, h) <= 0.0
    assert kernel_w(kid, 0.0, h) > 0.0
    for q in (info.support, info.support * (1 + 1e-15), info.support + 1e-9, info.support + 0.5, 10.0, 1e6):
        assert kernel_w(kid, q * h, h) == 0.0
        assert kernel_dw(kid, q * h, h) == 0.0
        assert kernel_f(kid, q * h, h) == 0.0
    for qb in range(1, int(round(info.support))):
        below = kernel_w(kid, (qb - 1e-12) * h, h)
        above = kernel_w(kid, (qb + 1e-12) * h, h)
        assert abs(below - above) <= 1e-10 * kernel_w(kid, 0.0, h)


@pytest.mark.parametrize("name", NAMES)
def test_kernel_f(name):
    """F = (1/r) dW/dr: exactly 0 at r = 0 (grad W vanishes at the centre), finite as r -> 0, and
    equal to kernel_dw / r elsewhere."""
    info = KERNELS[name]
    kid, h = info.kid, 0.4
    assert kernel_f(kid, 0.0, h) == 0.0
    small = kernel_f(kid, 1e-9 * h, h)
    assert np.isfinite(small) and small <= 0.0
    for q in np.linspace(0.01, info.support - 0.01, 50):
        assert kernel_f(kid, q * h, h) == pytest.approx(kernel_dw(kid, q * h, h) / (q * h), rel=1e-14)


def test_kernel_info():
    """Known names give their id and support; an unknown name raises InputError naming the choices."""
    assert kernel_info("cubic").support == 2.0
    assert kernel_info("wendland-c2").support == 2.0
    assert kernel_info("quintic").support == 3.0
    assert len({info.kid for info in KERNELS.values()}) == len(KERNELS)
    with pytest.raises(InputError, match="nope") as exc:
        kernel_info("nope")
    for name in KERNELS:
        assert name in str(exc.value)
