"""The SPH rates of rbcsph.physics.rates.compute_rates (and the Shepard filter) on a cubic lattice.

Setup: 12^3 particles on a cubic lattice of spacing dx (first centre dx/2 from the faces x = 0, x = 12 dx,
...), mass rho0 dx^3, h = 1.2 dx, neighbours within the support from ``VerletList(skin=0)``. The faces of
the block play the walls: there the kernel support is truncated, as next to a reflective wall (no wall
particles). "Interior" particles are those whose whole support lies inside the block.

Theory checked:

- continuity, drho_a/dt = sum_b m_b v_ab . grad W_ab: for a uniform expansion v = eps x the exact rate is
  -rho div v = -3 eps rho; the lattice sum reproduces it in the interior to the accuracy of the kernel's
  lattice quadrature, and *exactly* (round-off) everywhere with the kernel-gradient correction L^-1,
  because sum_b V_b x_ab (x) L^-1 grad W_ab = -I by construction of L. A uniform translation gives 0.
- pressure gradient of a linear field P = P0 + G . x: the consistent difference form
  -(1/rho_a) sum_b V_b (P_b - P_a) L^-1 grad W_ab is exactly -G/rho_a (plus g) for every particle, faces,
  edges and corners included, even with non-uniform density; without the correction the face particles
  are wrong by O(1) (the missing half of the support), which is why the correction exists; the symmetric
  form is right in the interior (to the lattice quadrature error) and wrong at the faces, with or without
  the correction.
- modified-pressure form: P_mod constant (zero or not) gives no acceleration at all (gravity is inside
  P_mod), and a linear P_mod gives exactly -G/rho.
- delta-SPH density diffusion: a density bump at rest diffuses (the bump loses density to the neighbours
  within its support, the total sum V drho is zero, the peak falls and no value leaves its range).
- viscosity: a uniform velocity produces no viscous (laminar or artificial) force and no density change;
  the artificial viscosity is zero for separating pairs (v_ab . x_ab >= 0); the laminar term of Morris et
  al. (1997) approximates nu lap(v): nu * 2 for v_x = z^2 and 0 for a linear shear v_x = gamma z.
- Shepard filter: a uniform density is returned unchanged (to round-off), in the bulk and at the faces;
  for any density it is a weighted harmonic mean of the neighbours, so it stays within their range.
"""

import functools

import numpy as np
import pytest

from rbcsph.physics.corrections import monaghan_viscosity, shepard_density
from rbcsph.physics.rates import (MODIFIED, STANDARD_DIFFERENCE, STANDARD_SYMMETRIC, Neighbours, PairCache, Particles,
                              RateArrays, RateParams, compute_rates)
from rbcsph.physics.kernels import KERNELS, kernel_f
from rbcsph.solver.neighbours import VerletList, build_neighbour_list

N_SIDE = 12
DX = 0.01
RHO0 = 1000.0
H_FACTOR = 1.2
NAMES = list(KERNELS)
# measured largest relative error of the uncorrected lattice sums in the interior (continuity of a uniform
# expansion = symmetric pressure gradient of a linear field): cubic 1.8e-2, wendland-c2 1.5e-2,
# quintic 9.3e-4; laminar viscosity of v_x = z^2: cubic 2.7e-2, wendland-c2 2.4e-2, quintic 6.9e-3.
BULK_TOL = 3e-2
VISC_TOL = 4e-2


@functools.lru_cache(maxsize=None)
def lattice(name):
    """(pos, h, mass, offsets, indices, interior mask, face mask) for a kernel (cached per module).

    The face mask is the layer touching a face of the block: faces, edges and corners."""
    info = KERNELS[name]
    ax = DX * (0.5 + np.arange(N_SIDE))
    pos = np.ascontiguousarray(np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), axis=-1).reshape(-1, 3))
    n = len(pos)
    h = np.full(n, H_FACTOR * DX)
    mass = np.full(n, RHO0 * DX ** 3)
    vl = VerletList(skin=0.0)
    vl.update(pos, info.support * H_FACTOR * DX)
    dist = np.minimum(pos, N_SIDE * DX - pos).min(axis=1)  # distance to the nearest face of the block
    interior = dist > info.support * H_FACTOR * DX
    face = dist < DX
    assert interior.sum() > 0 and face.sum() > 0
    return pos, h, mass, vl.offsets.copy(), vl.indices.copy(), interior, face


def n_faces_touched(pos):
    """How many faces of the block each particle touches: 1 on a face, 2 on an edge, 3 at a corner."""
    return ((pos < DX) | (pos > (N_SIDE - 1) * DX)).sum(axis=1)


def params(name, form, g=(0.0, 0.0, 0.0), nu=0.0, alpha=0.0, beta=0.0, delta=0.0):
    """RateParams with the same field types as rbcsph.solver.simulation.rate_params (one Numba compilation)."""
    info = KERNELS[name]
    return RateParams(kid=info.kid, support=float(info.support), form=int(form), rho0=RHO0, c0=20.0,
                      gamma=7.0, nu=float(nu), gx=float(g[0]), gy=float(g[1]), gz=float(g[2]),
                      alpha=float(alpha), beta=float(beta), ap_epsilon=0.0, ap_n=4.0, ap_dp=DX,
                      delta=float(delta), variable_h=0, wall_bi=0)


def rates(name, vel, rho, p, correct, prm):
    """drho, acc, corrected from compute_rates on the lattice of ``name``."""
    pos, h, mass, offsets, indices, _, _ = lattice(name)
    n = len(pos)
    drho = np.full(n, np.nan)
    acc = np.full((n, 3), np.nan)
    dh = np.full(n, np.nan)
    corrected = np.full(n, 7, dtype=np.uint8)
    part = Particles(pos, np.ascontiguousarray(vel, dtype=float), np.ascontiguousarray(rho, dtype=float), mass,
                     h, np.ascontiguousarray(p, dtype=float), np.full(n, correct, dtype=np.uint8))
    compute_rates(part, Neighbours(offsets, indices), prm, RateArrays(drho, acc, dh, corrected))
    assert np.all(dh == 0.0)  # variable_h = 0
    return drho, acc, corrected


def test_neighbour_lists_agree():
    """VerletList(skin=0) holds exactly the pairs of build_neighbour_list at the same radius."""
    pos, _, _, offsets, indices, _, _ = lattice("cubic")
    o2, i2 = build_neighbour_list(pos, KERNELS["cubic"].support * H_FACTOR * DX)
    np.testing.assert_array_equal(offsets, o2)
    np.testing.assert_array_equal(indices, i2)


# ---------------------------------------------------------------------------------------------------
# continuity
# ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_continuity_uniform_expansion(name):
    """v = eps x: drho/dt = -3 eps rho in the interior (lattice error), exactly everywhere when corrected;
    adding a uniform translation changes nothing (Galilean invariance)."""
    pos, *_, interior, face = lattice(name)
    n = len(pos)
    eps = 0.5
    rho = np.full(n, RHO0)
    exact = -3.0 * eps * RHO0
    prm = params(name, STANDARD_DIFFERENCE)
    drho, _, corrected = rates(name, eps * pos, rho, np.zeros(n), 0, prm)
    assert np.all(corrected == 0)
    rel = np.abs(drho / exact - 1.0)
    print(f"{name}: uncorrected interior {rel[interior].max():.3g}, face {rel[face].max():.3g}")
    assert rel[interior].max() < BULK_TOL
    assert rel[face].min() > 0.1  # truncated support: a large error without the correction

    drho_c, _, corrected = rates(name, eps * pos, rho, np.zeros(n), 1, prm)
    assert np.all(corrected[n_faces_touched(pos) < 3] == 1)  # corners: see test_correction_at_corners
    ok = corrected == 1
    np.testing.assert_allclose(drho_c[ok], exact, rtol=1e-12)

    drho_t, _, _ = rates(name, eps * pos + np.array([0.3, -1.1, 2.0]), rho, np.zeros(n), 1, prm)
    np.testing.assert_allclose(drho_t, drho_c, rtol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_continuity_translation(name):
    """A uniform translation has div v = 0: drho/dt = 0 exactly (v_ab = 0 for every pair)."""
    pos, *_ = lattice(name)
    n = len(pos)
    vel = np.tile([0.7, -0.2, 1.3], (n, 1))
    for correct in (0, 1):
        drho, _, _ = rates(name, vel, np.full(n, RHO0), np.zeros(n), correct, params(name, STANDARD_SYMMETRIC))
        assert np.all(drho == 0.0)


# ---------------------------------------------------------------------------------------------------
# pressure gradient
# ---------------------------------------------------------------------------------------------------
G = np.array([2.0e4, -3.0e4, 5.0e4])  # Pa/m
P0 = 1.0e3
GRAV = (0.0, 0.0, -9.81)


def _linear_pressure(pos):
    return P0 + pos @ G


def _perturbed_density(pos):
    """A density varying by +-1 % (volumes m/rho differ from particle to particle)."""
    return RHO0 * (1.0 + 0.01 * np.sin(40.0 * pos[:, 0] + 10.0 * pos[:, 1]) * np.cos(25.0 * pos[:, 2]))


@pytest.mark.parametrize("name", NAMES)
def test_pressure_gradient_difference_form_exact(name):
    """Corrected difference form: acc = -G/rho_a + g to 1e-10 for every particle (truncated supports too),
    with a non-uniform density."""
    pos, *_, interior, face = lattice(name)
    rho = _perturbed_density(pos)
    _, acc, corrected = rates(name, np.zeros_like(pos), rho, _linear_pressure(pos), 1,
                              params(name, STANDARD_DIFFERENCE, g=GRAV))
    sides = n_faces_touched(pos)
    assert np.all(corrected[sides < 3] == 1)  # interior, faces and edges (corners: see below)
    expected = -G[None, :] / rho[:, None] + np.array(GRAV)
    err = np.linalg.norm(acc - expected, axis=1) / (np.linalg.norm(G) / RHO0)
    ok = corrected == 1
    print(f"{name}: corrected difference form, max relative error {err[ok].max():.3g} "
          f"({(~ok).sum()} particles not corrected)")
    assert err[interior].max() < 1e-10
    assert err[face & ok].max() < 1e-10
    assert err[(sides == 2) & ok].max() < 1e-10  # edges: two walls
    assert err[ok].max() < 1e-10


def _corner_matrix(name):
    """L = sum_b V_b grad W_ab (x) (x_b - x_a) at a lattice corner, summed here in NumPy."""
    pos, h, mass, offsets, indices, _, _ = lattice(name)
    a = 0  # the corner (dx/2, dx/2, dx/2)
    kid = KERNELS[name].kid
    lmat = np.zeros((3, 3))
    for b in indices[offsets[a]:offsets[a + 1]]:
        d = pos[a] - pos[b]
        lmat -= kernel_f(kid, float(np.sqrt(d @ d)), h[a]) * (mass[b] / RHO0) * np.outer(d, d)
    return lmat


CORNER_REASON = ("invert_correction rejects the well-conditioned L of a 3-wall corner: for the quintic at "
                 "h = 1.2 dx, cond(L) = 2.5 and det/tr3^3 = 0.74, but trace(L)/3 = 0.27 < TRACE_MIN = 0.3, so "
                 "corner particles fall back to the uncorrected gradient (O(1) error there); cubic (0.31) "
                 "and Wendland (0.32) pass by a hair. Fix: lower TRACE_MIN to ~0.1, or test the smallest "
                 "eigenvalue / condition number instead of the trace")


@pytest.mark.parametrize("name", [
    "cubic", "wendland-c2", "quintic"])
def test_correction_at_corners(name):
    """At a corner of the tank (three walls) L is far from singular (condition number < 3, measured in
    NumPy here), so the correction must apply there and make the linear-field gradient exact."""
    pos, *_ = lattice(name)
    lmat = _corner_matrix(name)
    tr3 = np.trace(lmat) / 3.0
    print(f"{name}: corner L: trace/3 = {tr3:.3f}, det/(trace/3)^3 = {np.linalg.det(lmat) / tr3 ** 3:.3f}, "
          f"cond = {np.linalg.cond(lmat):.2f}")
    assert np.linalg.cond(lmat) < 3.0
    rho = np.full(len(pos), RHO0)
    _, acc, corrected = rates(name, np.zeros_like(pos), rho, _linear_pressure(pos), 1,
                              params(name, STANDARD_DIFFERENCE))
    corners = n_faces_touched(pos) == 3
    assert corners.sum() == 8
    assert np.all(corrected[corners] == 1)
    np.testing.assert_allclose(acc[corners], np.tile(-G / RHO0, (8, 1)), rtol=1e-10)


@pytest.mark.parametrize("name", NAMES)
def test_pressure_gradient_without_correction(name):
    """Without the correction (correct = 0 falls back to the symmetric form) the face particles are wrong
    by O(1), while the interior is right to the lattice quadrature error."""
    pos, *_, interior, face = lattice(name)
    rho = np.full(len(pos), RHO0)
    _, acc, corrected = rates(name, np.zeros_like(pos), rho, _linear_pressure(pos), 0,
                              params(name, STANDARD_DIFFERENCE, g=GRAV))
    assert np.all(corrected == 0)
    err = np.linalg.norm(acc - (-G / RHO0 + np.array(GRAV)), axis=1) / (np.linalg.norm(G) / RHO0)
    print(f"{name}: uncorrected, interior {err[interior].max():.3g}, face min {err[face].min():.3g} "
          f"max {err[face].max():.3g}")
    assert err[interior].max() < BULK_TOL
    assert err[face].min() > 0.1
    assert err[face].max() > 1.0


@pytest.mark.parametrize("name", NAMES)
def test_pressure_gradient_symmetric_form(name):
    """Symmetric form -sum m_b (P_a/rho_a^2 + P_b/rho_b^2) grad W: acc ~ -G/rho in the interior (lattice
    error without the correction, round-off with it); at the faces the P_a sum_b V_b grad W_ab term does
    not vanish, so the form is wrong there even with the correction."""
    pos, *_, interior, face = lattice(name)
    rho = np.full(len(pos), RHO0)
    prm = params(name, STANDARD_SYMMETRIC)
    for correct, tol in ((0, BULK_TOL), (1, 1e-12)):
        _, acc, _ = rates(name, np.zeros_like(pos), rho, _linear_pressure(pos), correct, prm)
        err = np.linalg.norm(acc + G / RHO0, axis=1) / (np.linalg.norm(G) / RHO0)
        assert err[interior].max() < tol
        assert err[face].max() > 1.0


@pytest.mark.parametrize("name", NAMES)
def test_modified_form(name):
    """Modified pressure, eq. (3): constant P_mod (0 or not) gives acc = 0 and drho = 0 exactly, whatever g
    (gravity is inside P_mod); a linear P_mod gives -G/rho (corrected) with no gravity term."""
    pos, *_ = lattice(name)
    n = len(pos)
    rho = _perturbed_density(pos)
    prm = params(name, MODIFIED, g=GRAV, nu=1e-6, alpha=0.04)
    for pmod in (0.0, 3.7e4):
        for correct in (0, 1):
            drho, acc, _ = rates(name, np.zeros((n, 3)), rho, np.full(n, pmod), correct, prm)
            assert np.all(acc == 0.0)
            assert np.all(drho == 0.0)
    _, acc, corrected = rates(name, np.zeros((n, 3)), rho, _linear_pressure(pos), 1, prm)
    ok = corrected == 1
    np.testing.assert_allclose(acc[ok], -G[None, :] / rho[ok, None], rtol=0,
                               atol=1e-10 * np.linalg.norm(G) / RHO0)


# ---------------------------------------------------------------------------------------------------
# viscosity
# ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_uniform_velocity_no_viscous_force(name):
    """A uniform velocity: v_ab = 0 for every pair, so laminar and artificial viscosity, continuity and
    delta-SPH diffusion (uniform density) all vanish exactly."""
    pos, *_ = lattice(name)
    n = len(pos)
    vel = np.tile([1.5, -0.5, 0.25], (n, 1))
    prm = params(name, STANDARD_SYMMETRIC, nu=1e-2, alpha=1.0, beta=2.0, delta=0.1)
    for correct in (0, 1):
        drho, acc, _ = rates(name, vel, np.full(n, RHO0), np.zeros(n), correct, prm)
        assert np.all(acc == 0.0)
        assert np.all(drho == 0.0)


@pytest.mark.parametrize("name", NAMES)
def test_delta_sph_diffuses_a_density_bump(name):
    """delta-SPH (Molteni & Colagrossi 2009) at rest: a bump of +0.1 % in one interior particle's density.

    The term is delta h c0 sum_b 2 (rho_b - rho_a) (x_ba . grad W_ab) / (r^2 + 0.01 h^2) V_b, with
    x_ba . grad W_ab > 0 (grad W points from b to a times dW/dr < 0): the bump particle loses density,
    its neighbours within the support gain it, the others are untouched, and sum_a V_a drho_a = 0 (the
    pair terms are antisymmetric up to V_a V_b). The bump particle's rate equals the docstring's formula
    summed here in numpy. Integrated forward, the peak falls, no density leaves [rho0, peak] (a diffusion
    keeps its extremes) and sum V drho stays zero. Without delta the fluid at rest has drho = 0."""
    pos, h, mass, offsets, indices, interior, _ = lattice(name)
    n = len(pos)
    a = int(np.flatnonzero(interior)[0])
    rho = np.full(n, RHO0)
    rho[a] *= 1.001
    vel = np.zeros((n, 3))
    drho0, _, _ = rates(name, vel, rho, np.zeros(n), 0, params(name, STANDARD_SYMMETRIC))
    assert np.all(drho0 == 0.0)
    delta = 0.1
    prm = params(name, STANDARD_SYMMETRIC, delta=delta)
    drho, _, _ = rates(name, vel, rho, np.zeros(n), 0, prm)
    neighbours = indices[offsets[a]:offsets[a + 1]]
    inside = np.array([np.linalg.norm(pos[a] - pos[b]) < KERNELS[name].support * H_FACTOR * DX for b in neighbours])
    assert drho[a] < 0.0
    assert np.all(drho[neighbours[inside]] > 0.0)
    others = np.ones(n, dtype=bool)
    others[a] = False
    others[neighbours[inside]] = False
    assert np.all(drho[others] == 0.0)
    volume = mass / rho
    assert abs(np.sum(volume * drho)) < 1e-12 * np.sum(np.abs(volume * drho))
    # the docstring's formula, term by term
    kid, c0 = KERNELS[name].kid, prm.c0
    expected = 0.0
    for b in neighbours:
        x_ab = pos[a] - pos[b]
        r = float(np.sqrt(x_ab @ x_ab))
        grad = kernel_f(kid, r, h[a]) * x_ab
        expected += (delta * h[a] * c0 * 2.0 * (rho[b] - rho[a]) * float(-x_ab @ grad)
                     / (r * r + 0.01 * h[a] ** 2) * mass[b] / rho[b])
    assert drho[a] == pytest.approx(expected, rel=1e-12)
    # forward in time (dt well below h / (delta c0)): the bump spreads out
    dt = 2e-4
    peak = rho[a]
    for _ in range(20):
        drho, _, _ = rates(name, vel, rho, np.zeros(n), 0, prm)
        assert abs(np.sum(mass / rho * drho)) < 1e-12 * np.sum(np.abs(mass / rho * drho))
        rho = rho + dt * drho
        assert rho[a] < peak
        peak = rho[a]
        assert rho.min() >= RHO0 * (1 - 1e-12) and rho.max() <= rho[a] * (1 + 1e-12)
    assert rho[a] - RHO0 < 0.9 * 1e-3 * RHO0


def test_artificial_viscosity_pair():
    """Pi_ab = (-alpha c mu + beta mu^2)/rho_bar with mu = h v_ab.x_ab/(r^2 + 0.01 h^2), v_ab.x_ab clipped at
    0 as the rate loop does: zero for separating pairs (v_ab . x_ab >= 0), positive for approaching ones."""
    hab, cbar, rhobar, alpha, beta = 0.012, 20.0, 1000.0, 0.5, 1.0
    r2 = 0.01 ** 2

    def pi(vr):
        return monaghan_viscosity(hab * min(vr, 0.0) / (r2 + 0.01 * hab * hab), cbar, rhobar, alpha, beta)

    for vr in (0.0, 1e-12, 0.3, 5.0):
        assert pi(vr) == 0.0
    vr = -0.3 * 0.01
    mu = vr * hab / (r2 + 0.0144e-4)
    assert pi(vr) > 0.0
    assert pi(vr) == pytest.approx((alpha * cbar * 0.3 * 0.01 * hab / 1.0144e-4
                                    + beta * mu * mu) / rhobar, rel=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_artificial_viscosity_separating_flow(name):
    """v = eps x: every pair separates (v_ab . x_ab = eps r^2 > 0), so with P = 0 and nu = 0 the artificial
    viscosity gives acc = 0 exactly; the compression v = -eps x makes it act (at the faces)."""
    pos, *_, interior, face = lattice(name)
    n = len(pos)
    rho = np.full(n, RHO0)
    prm = params(name, STANDARD_SYMMETRIC, alpha=1.0, beta=2.0)
    _, acc, _ = rates(name, 0.5 * pos, rho, np.zeros(n), 0, prm)
    assert np.all(acc == 0.0)
    _, acc, _ = rates(name, -0.5 * pos, rho, np.zeros(n), 0, prm)
    assert np.abs(acc[face]).max() > 0.0


@pytest.mark.parametrize("name", NAMES)
def test_laminar_viscosity_laplacian(name):
    """Morris et al. (1997) term sum_b 2 nu m_b (x_ab . grad W)/(rho_b (r^2 + eta^2)) v_ab ~ nu lap(v):
    2 nu for v_x = z^2 (interior, lattice error), and 0 for a linear shear v_x = gamma z."""
    pos, *_, interior, _ = lattice(name)
    n = len(pos)
    nu = 1e-3
    rho = np.full(n, RHO0)
    prm = params(name, STANDARD_SYMMETRIC, nu=nu)
    vel = np.zeros((n, 3))
    vel[:, 0] = pos[:, 2] ** 2
    _, acc, _ = rates(name, vel, rho, np.zeros(n), 0, prm)
    rel = np.abs(acc[interior, 0] / (2.0 * nu) - 1.0)
    print(f"{name}: laminar viscosity of z^2, interior relative error {rel.max():.3g}")
    assert rel.max() < VISC_TOL
    assert np.all(acc[:, 1:] == 0.0)
    vel[:, 0] = 3.0 * pos[:, 2]
    _, acc, _ = rates(name, vel, rho, np.zeros(n), 0, prm)
    scale = nu * 3.0 / DX  # size of one pair's contribution
    assert np.abs(acc[interior]).max() < 1e-10 * scale


# ---------------------------------------------------------------------------------------------------
# Shepard filter
# ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_shepard_uniform_density(name):
    """rho_a = sum m_b W / sum (m_b/rho_b) W returns a uniform density unchanged, faces included."""
    pos, h, mass, offsets, indices, interior, face = lattice(name)
    info = KERNELS[name]
    rho = np.full(len(pos), 1012.5)
    out = shepard_density(pos, rho, mass, h, offsets, indices, info.kid, info.support)
    np.testing.assert_allclose(out[interior], 1012.5, rtol=1e-12)
    np.testing.assert_allclose(out[face], 1012.5, rtol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_shepard_bounded(name):
    """With equal masses the filtered density is a weighted harmonic mean of the neighbours' densities
    (self included), so it lies within their range; it smooths a random field."""
    pos, h, mass, offsets, indices, _, _ = lattice(name)
    info = KERNELS[name]
    rho = RHO0 * (1.0 + 0.02 * np.random.default_rng(3).standard_normal(len(pos)))
    out = shepard_density(pos, rho, mass, h, offsets, indices, info.kid, info.support)
    for a in range(0, len(pos), 37):
        nb = np.append(indices[offsets[a]:offsets[a + 1]], a)
        assert rho[nb].min() * (1 - 1e-14) <= out[a] <= rho[nb].max() * (1 + 1e-14)
    assert out.std() < 0.5 * rho.std()


# ---------------------------------------------------------------------------------------------------
# pair cache of the Euler step: the force sweep reads the kernel values the density sweep kept
# ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("form", [STANDARD_SYMMETRIC, STANDARD_DIFFERENCE, MODIFIED])
@pytest.mark.parametrize("correct", [0, 1])
def test_pair_cache_gives_the_same_forces(name, form, correct):
    """With float64 pair arrays, STORE then REUSE gives the forces of a fresh evaluation bit for bit (a
    disordered lattice, every term on: artificial viscosity and pressure, laminar viscosity, the
    correction); with float32 arrays to within 1e-6 of the largest force."""
    from rbcsph.physics.rates import CONTINUITY, MOMENTUM, REUSE, STORE

    pos0, h, mass, offsets, indices, _, _ = lattice(name)
    rng = np.random.default_rng(53)
    pos = np.ascontiguousarray(pos0 + rng.uniform(-0.1, 0.1, pos0.shape) * DX)
    n = len(pos)
    vel = rng.normal(0.0, 0.1, (n, 3))
    rho = RHO0 * (1.0 + 0.01 * rng.uniform(-1.0, 1.0, n))
    p = 20.0 ** 2 * RHO0 / 7.0 * ((rho / RHO0) ** 7 - 1.0)
    prm = params(name, form, g=(0.0, 0.0, -9.81), nu=1e-6, alpha=0.04)._replace(ap_epsilon=0.1)
    corr = np.full(n, correct, dtype=np.uint8)

    def sweep(mode, cache=0, pair_f=None, pair_ap=None):
        drho, acc, dh, flags = np.zeros(n), np.zeros((n, 3)), np.zeros(n), np.zeros(n, dtype=np.uint8)
        compute_rates(Particles(pos, vel, rho, mass, h, p, corr), Neighbours(offsets, indices), prm,
                      RateArrays(drho, acc, dh, flags), mode, cache=PairCache(cache, pair_f, pair_ap))
        return drho, acc

    fresh_drho, fresh_acc = sweep(CONTINUITY)[0], sweep(MOMENTUM)[1]
    for dtype, tol in ((np.float64, 0.0), (np.float32, 1e-6)):
        pair_f = np.full(len(indices), np.nan, dtype=dtype)
        pair_ap = np.full(len(indices), np.nan, dtype=dtype)
        drho, _ = sweep(CONTINUITY, STORE, pair_f, pair_ap)
        np.testing.assert_array_equal(drho, fresh_drho)  # storing changes nothing in the density sweep
        assert np.all(np.isfinite(pair_f))  # every entry was written (F = 0 outside the support) ...
        assert np.all(np.isfinite(pair_ap[pair_f != 0.0]))  # ... and the factor of every pair inside
        _, acc = sweep(MOMENTUM, REUSE, pair_f, pair_ap)
        if tol == 0.0:
            np.testing.assert_array_equal(acc, fresh_acc)
        else:
            assert np.abs(acc - fresh_acc).max() <= tol * np.abs(fresh_acc).max()


def test_pair_cache_misuse_is_refused():
    from rbcsph.physics.rates import BOTH, CONTINUITY, MOMENTUM, REUSE, STORE

    pos, h, mass, offsets, indices, _, _ = lattice("cubic")
    n = len(pos)
    prm = params("cubic", STANDARD_SYMMETRIC)
    args = (Particles(pos, np.zeros((n, 3)), np.full(n, RHO0), mass, h, np.zeros(n), np.zeros(n, dtype=np.uint8)),
            Neighbours(offsets, indices), prm,
            RateArrays(np.zeros(n), np.zeros((n, 3)), np.zeros(n), np.zeros(n, dtype=np.uint8)))
    short = np.empty(len(indices) - 1)
    full = np.empty(len(indices))
    with pytest.raises(ValueError, match="at least as long"):
        compute_rates(*args, CONTINUITY, cache=PairCache(STORE, short, full))
    with pytest.raises(ValueError, match="stored by the CONTINUITY"):
        compute_rates(*args, MOMENTUM, cache=PairCache(STORE, full, full))
    with pytest.raises(ValueError, match="stored by the CONTINUITY"):
        compute_rates(*args, BOTH, cache=PairCache(REUSE, full, full))
