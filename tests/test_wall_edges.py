"""The wall integrals at edges and corners, against brute-force quadrature on random geometries.

What must hold (docs/formulation.md, "Walls in the SPH sums"): for a fluid at rest, P = P_a + rho g.(y - x_a),
the fluid's share of the pressure term, -(1/rho) int_Omega (P - P_a) grad_x W dy, plus the wall moment
H_a = oint g.(y - x_a) W n dS, is -gamma_a g, so that with gravity the acceleration is 0 at faces, edges
and corners alike. By the divergence theorem that is H_a = -gamma_a g - int_Omega (g.u) f(r) u du
(u = y - x_a, grad_x W = -f u, f = W'(r)/r): a volume integral, which the reference evaluates by tensor
Gauss-Legendre quadrature over the fluid region (the tank less the UNION of the obstacles, whose indicator
is constant on the cells between the faces of all boxes: no inclusion-exclusion, nothing shared with the
tables but the kernel). The residual acceleration (H_a - H_ref)/gamma_a is bounded at 1 % of g (measured:
far below it).

gamma and grad gamma of overlapping and touching obstacles are checked against the same quadrature; an
inclined plane that meets the tank is refused (the integrals superpose it), and a plane normal to an axis,
which clips the tank box, is exact.
"""

import numpy as np
import pytest

from rbcsph.errors import InputError
from rbcsph.jit import njit
from rbcsph.physics.kernels import KERNELS, kernel_shape, kernel_shape_derivative, kernel_sigma
from rbcsph.walls.integral_walls import WallGeometry
from rbcsph.walls.integrals import wall_tables

GL_X, GL_W = np.polynomial.legendre.leggauss(12)
G = 9.81
#: residual acceleration of a fluid at rest, in units of g (the issue's bound)
BALANCE_BOUND = 0.01
#: |gamma - reference| (measured largest 4.6e-6 over these cases; the tables' own error is 1.5e-5 at most,
#: tests/test_wall_integrals.py)
BOUND = 2e-5
#: max |grad gamma - reference| / G_1(0): the reference's own error dominates (12 nodes per cell: up to
#: 1.4e-4 on the cubic's gradient, whose f = W'/r has a kink at r = 1 inside the cells; with 24 nodes the
#: same cases give at most 1.7e-5, measured)
GRAD_BOUND = 2e-4


@njit
def _shapes(kid, r, f, df):
    for i in range(r.size):
        f.flat[i] = kernel_shape(kid, r.flat[i])
        df.flat[i] = kernel_shape_derivative(kid, r.flat[i])


def _axis_nodes(cuts, kappa):
    """Nodes, weights and cell index on [-kappa, kappa], split at 0 and at ``cuts``."""
    pts = np.unique(np.clip(np.concatenate([[-kappa, 0.0, kappa], cuts]), -kappa, kappa))
    xs, ws, mids = [], [], []
    for a, b in zip(pts[:-1], pts[1:]):
        if b > a:
            xs.append(a + (b - a) * 0.5 * (GL_X + 1.0))
            ws.append((b - a) * 0.5 * GL_W)
            mids.append(np.full(GL_X.size, 0.5 * (a + b)))
    return np.concatenate(xs), np.concatenate(ws), np.concatenate(mids)


def reference(kid, kappa, x, tank_lo, tank_hi, boxes=(), gravity=(0.0, 0.0, -G)):
    """gamma, grad gamma and the wall moment H of the particle at ``x`` (h = 1) by quadrature over the tank
    box less the union of the obstacle ``boxes`` ((lo, hi) pairs)."""
    x = np.asarray(x, dtype=float)
    lo_t, hi_t = np.subtract(tank_lo, x), np.subtract(tank_hi, x)
    rel = [(np.subtract(lo, x), np.subtract(hi, x)) for lo, hi in boxes]
    axes = []
    for k in range(3):
        cuts = [lo_t[k], hi_t[k]] + [c for lo, hi in rel for c in (lo[k], hi[k])]
        axes.append(_axis_nodes(np.array(cuts), kappa))
    u, v, w = np.meshgrid(axes[0][0], axes[1][0], axes[2][0], indexing="ij")
    wt = axes[0][1][:, None, None] * axes[1][1][None, :, None] * axes[2][1][None, None, :]
    mid = np.meshgrid(axes[0][2], axes[1][2], axes[2][2], indexing="ij")
    fluid = np.ones(u.shape, dtype=bool)
    for k in range(3):
        fluid &= (mid[k] > lo_t[k]) & (mid[k] < hi_t[k])
    for lo, hi in rel:
        inside = np.ones(u.shape, dtype=bool)
        for k in range(3):
            inside &= (mid[k] > lo[k]) & (mid[k] < hi[k])
        fluid &= ~inside
    wt = wt * fluid
    r = np.sqrt(u * u + v * v + w * w)
    wr, dwr = np.empty_like(r), np.empty_like(r)
    _shapes(kid, r, wr, dwr)
    sig = kernel_sigma(kid)
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(r > 0, sig * dwr / r, 0.0)
    gvec = np.asarray(gravity, dtype=float)
    gamma = float(np.sum(wt * sig * wr))
    grad = -np.array([np.sum(wt * f * c) for c in (u, v, w)])
    gu = gvec[0] * u + gvec[1] * v + gvec[2] * w
    hydro = -gvec * gamma - np.array([np.sum(wt * gu * f * c) for c in (u, v, w)])
    return gamma, grad, hydro


def computed(kid, support, x, tank_lo, tank_hi, boxes=(), planes=None, open_top=False,
             gravity=(0.0, 0.0, -G)):
    tab = wall_tables(kid, support)
    b = np.array([list(lo) + list(hi) for lo, hi in boxes], dtype=float).reshape(-1, 6)
    geo = WallGeometry(tank_lo, tank_hi, open_top, b, np.zeros((0, 6)) if planes is None else planes)
    out = np.empty(1), np.empty((1, 3)), np.empty((1, 3))
    geo.fields(np.array([x], dtype=float), np.ones(1), tab, gravity, *out)
    return out[0][0], out[1][0], out[2][0]


BIG = 20.0


def _random_edge_case(rng, corner: bool):
    """A particle near the floor-wall edge x = 0, z = 0 (or the corner x = y = z = 0), gravity tilted at
    random, up to three obstacles overlapping near it (none holding the particle)."""
    x = [rng.uniform(0.25, 1.8), BIG / 2, rng.uniform(0.25, 1.8)]
    if corner:
        x[1] = rng.uniform(0.25, 1.8)
    tilt = rng.normal(0.0, 0.3, 2) if rng.uniform() < 0.5 else np.zeros(2)
    gravity = (G * tilt[0], G * tilt[1], -G)
    boxes = []
    for _ in range(int(rng.integers(0, 4))):
        for _ in range(100):
            c = np.array(x) + rng.uniform(-2.5, 2.5, 3)
            half = rng.uniform(0.3, 1.5, 3)
            lo, hi = np.maximum(c - half, 0.0), c + half
            if not np.all((lo <= x) & (np.array(x) <= hi)) and np.all(hi > lo):
                boxes.append((tuple(lo), tuple(hi)))
                break
    return x, gravity, boxes


CASES = [("edge", seed) for seed in range(6)] + [("corner", seed) for seed in range(6)]


@pytest.mark.parametrize("kernel", ["cubic", "wendland-c2"])
@pytest.mark.parametrize("where,seed", CASES)
def test_fluid_at_rest_is_balanced_at_edges_and_corners(kernel, where, seed):
    """Random particle near a floor-wall edge or corner, random tilt of g, random overlapping obstacles:
    gamma, grad gamma against quadrature, and the residual acceleration of a fluid at rest,
    |H - H_ref| / gamma, below 1 % of g."""
    info = KERNELS[kernel]
    rng = np.random.default_rng(1000 * seed + (where == "corner"))
    x, gravity, boxes = _random_edge_case(rng, where == "corner")
    lo, hi = (0.0, 0.0, 0.0), (BIG, BIG, BIG)
    gamma, grad, hydro = computed(info.kid, info.support, x, lo, hi, boxes, gravity=gravity)
    r_gamma, r_grad, r_hydro = reference(info.kid, info.support, x, lo, hi, boxes, gravity=gravity)
    scale = wall_tables(info.kid, info.support).g1[0]
    assert r_gamma < 0.99  # the support is cut
    assert abs(gamma - r_gamma) <= BOUND, (gamma, r_gamma)
    assert np.max(np.abs(grad - r_grad)) <= GRAD_BOUND * scale, (grad, r_grad)
    residual = np.abs(hydro - r_hydro) / gamma
    assert np.max(residual) <= BALANCE_BOUND * G, (hydro, r_hydro)


def test_floor_wall_edge_moment_is_not_zero():
    """At a floor-wall edge the vertical wall's share is the pressure's increase with depth over the
    face, which is cut by the floor: H_x is of the order of the floor's H_z (a nearest-point rule gives 0)."""
    info = KERNELS["cubic"]
    x = (0.5, BIG / 2, 0.5)
    _, grad, hydro = computed(info.kid, info.support, x, (0, 0, 0), (BIG,) * 3)
    _, _, r_hydro = reference(info.kid, info.support, x, (0, 0, 0), (BIG,) * 3)
    assert hydro[0] < -0.3 * abs(hydro[2])  # the wall pulls towards itself (less pressure above)
    np.testing.assert_allclose(hydro, r_hydro, atol=BALANCE_BOUND * G * 0.5)


@pytest.mark.parametrize("seed", range(4))
def test_overlapping_obstacles_take_their_union(seed):
    """Two or three boxes overlapping one another (one on the floor): gamma and grad gamma of their
    union, with the particle above the overlap (the issue's 0.579 instead of 0.769)."""
    info = KERNELS["cubic"]
    rng = np.random.default_rng(seed)
    base = np.array([8.0, 8.0, 0.0])
    a = (tuple(base), tuple(base + [4.0, 4.0, 3.0]))
    b_lo = base + [rng.uniform(1.0, 3.0), rng.uniform(1.0, 3.0), 0.0]
    b = (tuple(b_lo), tuple(b_lo + [3.0, 3.0, rng.uniform(2.0, 4.0)]))
    boxes = [a, b]
    if seed % 2:
        c_lo = base + [rng.uniform(0.0, 2.0), rng.uniform(0.0, 2.0), 1.0]
        boxes.append((tuple(c_lo), tuple(c_lo + [2.5, 2.5, 1.5])))
    top = max(bx[1][2] for bx in boxes if bx[0][0] < 11.5 < bx[1][0] and bx[0][1] < 11.5 < bx[1][1])
    x = (11.5, 11.5, top + rng.uniform(0.3, 1.0))
    gamma, grad, hydro = computed(info.kid, info.support, x, (0, 0, 0), (BIG,) * 3, boxes)
    r_gamma, r_grad, r_hydro = reference(info.kid, info.support, x, (0, 0, 0), (BIG,) * 3, boxes)
    scale = wall_tables(info.kid, info.support).g1[0]
    assert abs(gamma - r_gamma) <= BOUND and r_gamma < 0.95
    assert np.max(np.abs(grad - r_grad)) <= GRAD_BOUND * scale
    assert np.max(np.abs(hydro - r_hydro)) / gamma <= BALANCE_BOUND * G


def test_touching_obstacles_are_one_wall():
    """Two boxes sharing a face (and one sharing only an edge): the shared face is no wall; gamma, grad
    gamma and H are those of one box."""
    info = KERNELS["quintic"]
    one = [((8.0, 8.0, 0.0), (12.0, 12.0, 3.0))]
    two = [((8.0, 8.0, 0.0), (10.0, 12.0, 3.0)), ((10.0, 8.0, 0.0), (12.0, 12.0, 3.0))]
    for x in ((10.0, 10.0, 3.6), (10.2, 12.5, 1.0), (12.4, 12.3, 2.7)):
        whole = computed(info.kid, info.support, x, (0, 0, 0), (BIG,) * 3, one)
        split = computed(info.kid, info.support, x, (0, 0, 0), (BIG,) * 3, two)
        for p, q in zip(whole, split):
            np.testing.assert_allclose(p, q, atol=1e-9)
    edge = [((8.0, 8.0, 0.0), (10.0, 10.0, 3.0)), ((10.0, 10.0, 0.0), (12.0, 12.0, 3.0))]
    x = (10.0, 9.0, 3.5)
    got = computed(info.kid, info.support, x, (0, 0, 0), (BIG,) * 3, edge)
    ref = reference(info.kid, info.support, x, (0, 0, 0), (BIG,) * 3, edge)
    assert abs(got[0] - ref[0]) <= BOUND


def test_union_terms_of_disjoint_and_nested_boxes():
    """Inclusion-exclusion: disjoint boxes give themselves; a box inside another adds +inner -inner."""
    from rbcsph.walls.integral_walls import union_terms

    far = np.array([[0, 0, 0, 1, 1, 1], [2, 2, 2, 3, 3, 3]], dtype=float)
    boxes, signs = union_terms(far)
    assert boxes.shape == (2, 6) and np.all(signs == 1.0)
    nested = np.array([[0, 0, 0, 4, 4, 4], [1, 1, 1, 2, 2, 2]], dtype=float)
    boxes, signs = union_terms(nested)
    assert list(signs) == [1.0, -1.0, 1.0]
    np.testing.assert_array_equal(boxes[1], nested[1])


def test_plane_normal_to_an_axis_clips_the_tank():
    """A raised floor z = 1.2 (normal +z) and a side plane x = 17 (normal -x): exact, as a smaller tank."""
    info = KERNELS["cubic"]
    planes = np.array([[5.0, 5.0, 1.2, 0.0, 0.0, 1.0], [17.0, 3.0, 3.0, -1.0, 0.0, 0.0]])
    for x in ((10.0, 10.0, 1.7), (16.4, 10.0, 1.8), (16.5, 0.6, 1.6)):
        got = computed(info.kid, info.support, x, (0, 0, 0), (BIG,) * 3, planes=planes)
        ref = reference(info.kid, info.support, x, (0, 0, 1.2), (17.0, BIG, BIG))
        assert abs(got[0] - ref[0]) <= BOUND
        assert np.max(np.abs(got[2] - ref[2])) / got[0] <= BALANCE_BOUND * G


def test_inclined_plane_meeting_the_tank_is_refused():
    """A ramp from the floor (its toe inside the tank) is refused, naming the plane and the walls it
    meets; a tilted plane that leaves the whole tank on its fluid side is accepted and changes nothing."""
    from rbcsph.walls.integral_walls import plane_refusal

    ramp = np.array([[10.0, 5.0, 0.0, -0.5, 0.0, 1.0]])
    ramp[0, 3:] /= np.linalg.norm(ramp[0, 3:])
    why = plane_refusal((0, 0, 0), (BIG,) * 3, ramp)
    assert "planes[0]" in why and "z = 0" in why and "'collisions'" in why and "\n" not in why
    with pytest.raises(InputError, match="inclined"):
        WallGeometry((0, 0, 0), (BIG,) * 3, False, np.zeros((0, 6)), ramp)
    outside = np.array([[21.0, 5.0, 0.0, -0.6, 0.0, 0.8]])  # 0.6 h beyond the tank's edge x = 20, z = 0
    assert plane_refusal((0, 0, 0), (BIG,) * 3, outside) == ""
    info = KERNELS["cubic"]
    x = (19.5, 10.0, 0.5)
    with_plane = computed(info.kid, info.support, x, (0, 0, 0), (BIG,) * 3, planes=outside)
    without = computed(info.kid, info.support, x, (0, 0, 0), (BIG,) * 3)
    for p, q in zip(with_plane, without):
        np.testing.assert_array_equal(p, q)


def test_case_validation_refuses_a_ramp_with_the_wall_integrals():
    """The beach of examples/custom_case.py with the default recipe: one line naming the plane and the
    floor; with the collisions it is accepted."""
    from rbcsph import Case, FluidBlock, Plane, Solver, Tank
    from rbcsph.config.case_files import validate_case

    def case(wall_model):
        return Case(name="beach", tank=Tank(size=(0.6, 0.1, 0.3)),
                    fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(0.12, 0.1, 0.24), spacing=0.02),),
                    planes=(Plane(point=(0.3, 0.05, 0.0), normal=(-0.5, 0.0, 1.0)),),
                    solver=Solver(dt=1e-4, t_end=0.01, wall_model=wall_model))

    with pytest.raises(InputError) as err:
        validate_case(case("boundary-integral"))
    assert "planes[0]" in str(err.value) and "z = 0" in str(err.value) and "\n" not in str(err.value)
    validate_case(case("collisions"))
