"""Property tests of the collision engine over random domains, paths and coefficients.

The hypothesis tests: each example draws a domain (a tank of random size, optionally cut by random
tilted planes, optionally with box obstacles), coefficients and a seed; 200 particles with valid starts
and random velocities then take several steps through :func:`collide_particles`, the loop the SPH
solver uses.

The guarantee at scale (:func:`test_wall_guarantee_at_scale`, more than 10^4 paths per run, a few
seconds): features hit head on and grazing, several bounces per step, the pass bound; its seed is
printed and can be set with ``RBCSPH_TEST_SEED``. Then regressions it found.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rbcsph.errors import CollisionError
from rbcsph.jit import njit
from rbcsph.walls.collisions import (DIST_RTOL, MAX_PASSES, clearance_violations, collide_particles, make_boxes,
                          make_planes, particle_step, step_particle, tank_planes)

N = 200
STEPS = 4
SETTINGS = settings(max_examples=60, deadline=None)

coef = st.floats(0.0, 1.0)
seeds = st.integers(0, 2**32 - 1)


def _distances(pos, radius, planes):
    """(N, P) signed distances to the contact planes."""
    return (pos @ planes[:, 3:].T) - np.sum(planes[:, :3] * planes[:, 3:], axis=1) - radius


def _domain(rng, size, radius, n_tilted):
    """Tank [0, size] with ``n_tilted`` planes cutting corners; each keeps the tank centre well inside."""
    planes = [tank_planes(*size)]
    centre = np.asarray(size) / 2
    if n_tilted:
        normals = rng.normal(size=(n_tilted, 3))
        normals /= np.linalg.norm(normals, axis=1)[:, None]
        gaps = rng.uniform(0.3, 0.45, size=n_tilted) * min(size)
        points = centre - (gaps + radius)[:, None] * normals
        planes.append(make_planes(points, normals))
    return np.ascontiguousarray(np.vstack(planes))


def _starts(rng, size, radius, planes, boxes=None, n=N):
    pos = rng.uniform(0.0, 1.0, size=(4 * n, 3)) * np.asarray(size)
    bad = clearance_violations(pos, radius, planes, boxes)
    pos = np.delete(pos, bad, axis=0)[:n]
    return np.ascontiguousarray(pos)


def _run(pos, vel, dt, radius, planes, boxes, cr, cf, check):
    ncoll = np.zeros(len(pos), dtype=np.int32)
    for _ in range(STEPS):
        v_before = vel.copy()
        bad = collide_particles(pos, vel, dt, radius, planes, boxes, cr, cf, MAX_PASSES, ncoll)
        ok = ncoll >= 0  # (a thin wedge could exhaust the pass bound: those particles are reported)
        assert bad == (-1 if ok.all() else int(np.flatnonzero(~ok)[0]))
        check(pos[ok], vel[ok], v_before[ok], ncoll[ok])
        if not ok.all():
            keep = np.flatnonzero(ok)
            pos, vel = np.ascontiguousarray(pos[keep]), np.ascontiguousarray(vel[keep])
            ncoll = ncoll[keep]


sizes = st.tuples(st.floats(0.2, 2.0), st.floats(0.2, 2.0), st.floats(0.2, 2.0))


@SETTINGS
@given(size=sizes, radius_frac=st.floats(0.001, 0.1), n_tilted=st.integers(0, 3), cr=coef, cf=coef,
       speed=st.floats(0.01, 3.0), seed=seeds)
def test_centre_never_ends_closer_than_radius(size, radius_frac, n_tilted, cr, cf, speed, seed):
    """After every step every centre is at least r from every wall (up to 1e-9)."""
    rng = np.random.default_rng(seed)
    radius = radius_frac * min(size)
    planes = _domain(rng, size, radius, n_tilted)
    pos = _starts(rng, size, radius, planes)
    vel = rng.normal(0.0, speed, size=pos.shape)  # |V| dt up to a few times the tank

    def check(p, v, v0, nc):
        assert np.all(_distances(p, radius, planes) >= -1e-9)
        assert np.all(np.isfinite(p)) and np.all(np.isfinite(v))

    _run(pos, vel, 0.5 * min(size), radius, planes, np.zeros((0, 6)), cr, cf, check)


@SETTINGS
@given(size=sizes, n_tilted=st.integers(0, 3), seed=seeds)
def test_elastic_frictionless_conserves_speed(size, n_tilted, seed):
    """CR = 1 and CF = 0: |Vf| = |V0| for every particle, whatever walls it hit."""
    rng = np.random.default_rng(seed)
    radius = 0.02 * min(size)
    planes = _domain(rng, size, radius, n_tilted)
    pos = _starts(rng, size, radius, planes)
    vel = rng.normal(0.0, 1.0, size=pos.shape)

    def check(p, v, v0, nc):
        np.testing.assert_allclose(np.linalg.norm(v, axis=1), np.linalg.norm(v0, axis=1), rtol=1e-12)

    _run(pos, vel, 0.5 * min(size), radius, planes, np.zeros((0, 6)), 1.0, 0.0, check)


def _single_plane(rng):
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    point = rng.uniform(-1.0, 1.0, size=3)
    return make_planes(point[None, :], normal[None, :])


@SETTINGS
@given(cr=coef, seed=seeds)
def test_frictionless_single_plane_keeps_tangential_velocity(cr, seed):
    """CF = 0, one plane: the tangential velocity is unchanged, the normal one is -CR times; at most
    one collision per step."""
    rng = np.random.default_rng(seed)
    planes = _single_plane(rng)
    n = planes[0, 3:]
    radius = 0.05
    pos = planes[0, :3] + rng.uniform(-2.0, 2.0, size=(N, 3))
    pos += np.maximum(0.0, radius - _distances(pos, radius, planes)) * n  # valid starts
    vel = rng.normal(0.0, 2.0, size=pos.shape)

    def check(p, v, v0, nc):
        assert np.all(nc <= 1)
        vn0, vn = v0 @ n, v @ n
        np.testing.assert_allclose(v - np.outer(vn, n), v0 - np.outer(vn0, n), atol=1e-12)
        hit = nc == 1
        np.testing.assert_allclose(vn[hit], -cr * vn0[hit], atol=1e-12)
        np.testing.assert_array_equal(v[~hit], v0[~hit])

    _run(np.ascontiguousarray(pos), vel, 1.0, radius, planes, np.zeros((0, 6)), cr, 0.0, check)


@SETTINGS
@given(cf=coef, seed=seeds)
def test_cr_zero_stops_on_contact_plane(cf, seed):
    """CR = 0, one plane: a particle that hits it ends on the contact plane with no normal velocity;
    its tangential velocity is scaled by (1 - CF)."""
    rng = np.random.default_rng(seed)
    planes = _single_plane(rng)
    n = planes[0, 3:]
    radius = 0.05
    pos = planes[0, :3] + rng.uniform(-2.0, 2.0, size=(N, 3))
    pos += np.maximum(0.0, radius - _distances(pos, radius, planes)) * n
    vel = rng.normal(0.0, 2.0, size=pos.shape)

    def check(p, v, v0, nc):
        hit = nc == 1
        d = _distances(p, radius, planes)[:, 0]
        assert np.all(np.abs(d[hit]) <= 1e-9)
        assert np.all(np.abs(v[hit] @ n) <= 1e-12 * (1.0 + np.linalg.norm(v0[hit], axis=1)))
        vt0 = v0[hit] - np.outer(v0[hit] @ n, n)
        np.testing.assert_allclose(v[hit], (1.0 - cf) * vt0, atol=1e-12)

    _run(np.ascontiguousarray(pos), vel, 1.0, radius, planes, np.zeros((0, 6)), 0.0, cf, check)


@st.composite
def obstacles(draw, size):
    """1 to 3 boxes inside the tank."""
    boxes = []
    for _ in range(draw(st.integers(1, 3))):
        lo = [draw(st.floats(0.1, 0.6)) * s for s in size]
        ext = [draw(st.floats(0.05, 0.3)) * s for s in size]
        boxes.append([*lo, *(a + e for a, e in zip(lo, ext))])
    return np.array(boxes)


@SETTINGS
@given(data=st.data(), size=sizes, cr=coef, cf=coef, speed=st.floats(0.01, 2.0), seed=seeds)
def test_random_paths_never_end_inside_an_obstacle(data, size, cr, cf, speed, seed):
    """Tank with box obstacles: no centre ever ends inside a box expanded by r, nor near a wall."""
    boxes = data.draw(obstacles(size))
    rng = np.random.default_rng(seed)
    radius = 0.01 * min(size)
    planes = tank_planes(*size)
    pos = _starts(rng, size, radius, planes, boxes)
    vel = rng.normal(0.0, speed, size=pos.shape)

    def check(p, v, v0, nc):
        lo, hi = boxes[:, :3] - radius, boxes[:, 3:] + radius
        depth = np.min(np.minimum(p[:, None, :] - lo[None], hi[None] - p[:, None, :]), axis=2)
        assert np.all(depth <= 1e-9)
        assert np.all(_distances(p, radius, planes) >= -1e-9)

    _run(pos, vel, 0.3 * min(size), radius, planes, boxes, cr, cf, check)


# ==================================================================================================
# The wall guarantee at scale: 10^4+ random paths per run, driven through the Numba engine on arrays
# ==================================================================================================
# Each scenario draws a tank (random size and origin, sometimes open at the top), 0 to 3 tilted planes
# cutting its corners, 0 to 3 box obstacles (some thin), a radius, CR and CF in [0, 1] (the ends 0 and 1
# included) and PER_SCENARIO particles: a third from random valid starts in random directions, the rest
# aimed at a feature (a face, an edge or a corner of the tank, of a box, or where two or three planes
# meet), head on or at a grazing angle (exactly parallel, or 1e-15 to 1e-2 rad into the wall), some
# starting exactly on a contact plane. Path lengths |V| dt go up to 4 tank lengths: several bounces in
# one step. Each particle takes STEPS_AT_SCALE steps, each starting where the last one ended.
#
# The seed: RBCSPH_TEST_SEED if set, else a fresh one per run (printed, recorded in the JUnit XML as
# the property "seed", and written into every failure message with the scenario and particle numbers).
# Re-run a failure with RBCSPH_TEST_SEED=<seed>.
SCENARIOS = 160
PER_SCENARIO = 72
STEPS_AT_SCALE = 3
TOL_FACTOR = 4.0
"""Round-off tolerance, in units of the engine's own distance tolerance of each step,
``walls.DIST_RTOL * (r + |C0|_1 + |C1 - C0|_1)``: the engine decides crossings to 1x that; the grazing
test of a box at the midpoint of the inside interval can let a segment reach 2x that deep; the rest is
the round-off of the reflections."""
ENERGY_RTOL = 1e-12
"""|Vf|^2 <= |V0|^2 (1 + ENERGY_RTOL): a few ulps per collision (each component is scaled by at most 1)."""


def _master_seed() -> int:
    env = os.environ.get("RBCSPH_TEST_SEED")
    return int(env) if env else int(np.random.SeedSequence().entropy % 2**32)


@pytest.fixture(scope="module")
def master_seed(request):
    seed = _master_seed()
    print(f"\n{request.module.__name__}: RBCSPH_TEST_SEED={seed}")
    return seed


@njit(cache=False)  # a cached build would keep the walls.particle_step it was compiled with
def _trace_all(pos, vel, dt, radius, planes, boxes, cr, cf, max_passes, pos_out, vel_out, ncoll, paths):
    """walls.particle_step for every particle, with its recorded path (contact points)."""
    path = np.empty((max_passes + 2, 3))
    for a in range(pos.shape[0]):
        path[:] = np.nan
        xf, yf, zf, vxf, vyf, vzf, c = particle_step(pos[a, 0], pos[a, 1], pos[a, 2], vel[a, 0], vel[a, 1],
                                                     vel[a, 2], dt, radius, planes, boxes, cr, cf,
                                                     max_passes, path)
        pos_out[a, 0], pos_out[a, 1], pos_out[a, 2] = xf, yf, zf
        vel_out[a, 0], vel_out[a, 1], vel_out[a, 2] = vxf, vyf, vzf
        ncoll[a] = c
        paths[a] = path


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _coef(rng):
    """CR or CF: uniform in [0, 1], the ends 0 and 1 each with probability 1/8."""
    u = rng.uniform()
    return 0.0 if u < 0.125 else 1.0 if u < 0.25 else float(rng.uniform())


def _scenario(rng):
    size = rng.uniform(0.2, 2.0, size=3)
    origin = rng.uniform(-1.0, 1.0, size=3)
    open_top = bool(rng.uniform() < 0.2)
    radius = float(min(size) * 10.0 ** rng.uniform(-3.0, -1.0))
    planes = [tank_planes(*size, open_top=open_top, origin=origin)]
    centre = origin + size / 2
    n_tilted = int(rng.integers(0, 4))
    if n_tilted:
        normals = _unit(rng.normal(size=(n_tilted, 3)))
        gaps = rng.uniform(0.3, 0.45, size=n_tilted) * min(size)
        planes.append(make_planes(centre - (gaps + radius)[:, None] * normals, normals))
    boxes = []
    for _ in range(int(rng.integers(0, 4))):
        lo = origin + rng.uniform(0.1, 0.7, size=3) * size
        ext = rng.uniform(0.05, 0.3, size=3) * size
        if rng.uniform() < 0.3:  # a thin plate: only the expansion by r makes it thick
            ext[rng.integers(3)] = 1e-3 * min(size)
        boxes.append(np.concatenate([lo, np.minimum(lo + ext, origin + size)]))
    return dict(size=size, origin=origin, open_top=open_top, radius=radius,
                planes=np.ascontiguousarray(np.vstack(planes)), boxes=make_boxes(boxes),
                cr=_coef(rng), cf=_coef(rng))


def _contact_point(planes, rows, radius, near):
    """The point nearest to ``near`` where the contact planes ``rows`` meet (a face, edge or corner)."""
    n = planes[rows, 3:]
    c = np.sum(planes[rows, :3] * n, axis=1) + radius
    # minimise |X - near|^2 subject to n X = c: X = near + n^T (n n^T)^-1 (c - n near)
    lam = np.linalg.solve(n @ n.T, c - n @ near)
    return near + n.T @ lam, _unit(n.sum(axis=0))


def _box_feature(rng, box, radius):
    """A point on a face, edge or corner of the expanded box, and the outward (fluid-side) normal there."""
    lo, hi = box[:3] - radius, box[3:] + radius
    k = int(rng.integers(1, 4))  # 1 face, 2 edge, 3 corner
    axes = rng.permutation(3)[:k]
    point = rng.uniform(lo, hi)
    normal = np.zeros(3)
    for ax in axes:
        side = rng.integers(2)
        point[ax] = hi[ax] if side else lo[ax]
        normal[ax] = 1.0 if side else -1.0
    return point, _unit(normal), axes


def _aimed(rng, sc, n):
    """Starts and unit directions aimed at features of the scenario, head on or grazing."""
    planes, boxes, radius, size = sc["planes"], sc["boxes"], sc["radius"], sc["size"]
    starts, dirs = [], []
    for _ in range(n):
        near = sc["origin"] + rng.uniform(0.1, 0.9, size=3) * size
        if len(boxes) and rng.uniform() < 0.5:
            target, fluid_normal, axes = _box_feature(rng, boxes[rng.integers(len(boxes))], radius)
            free = [ax for ax in range(3) if ax not in axes]
            tangent = np.zeros(3)
            tangent[free] = rng.normal(size=len(free))
        else:
            k = int(rng.integers(1, 4))
            rows = rng.choice(len(planes), size=min(k, len(planes)), replace=False)
            try:
                target, fluid_normal = _contact_point(planes, rows, radius, near)
            except np.linalg.LinAlgError:  # parallel walls meet nowhere
                continue
            n = planes[rows, 3:]
            tangent = rng.normal(size=3)
            tangent -= n.T @ np.linalg.lstsq(n.T, tangent, rcond=None)[0]  # along the face or edge
        if rng.uniform() < 0.5 or np.linalg.norm(tangent) < 1e-9:  # head on, with a jitter
            jitter = rng.choice([0.0, 1e-12, 1e-6, 1e-2, 0.3])
            d = _unit(-fluid_normal + jitter * rng.normal(size=3))
        else:  # grazing: along the face or edge, tilted into the wall by eps
            eps = rng.choice([0.0, 0.0, 1e-15, 1e-9, 1e-4, 1e-2])
            d = _unit(_unit(tangent) - eps * fluid_normal)
        before = rng.choice([0.0, 1e-9, float(rng.uniform(0.0, 0.5))]) * min(size)
        starts.append(target - before * d)
        dirs.append(d)
    return np.reshape(starts, (-1, 3)), np.reshape(dirs, (-1, 3))


def _particles(rng, sc, n=PER_SCENARIO):
    """Valid starts (clear of every wall) and velocities for one scenario (dt = 1 s)."""
    planes, boxes, size = sc["planes"], sc["boxes"], sc["size"]
    free = sc["origin"] + rng.uniform(0.0, 1.0, size=(n, 3)) * size
    free_dir = _unit(rng.normal(size=(n, 3)))
    aim, aim_dir = _aimed(rng, sc, 3 * n // 2)  # (about 55 % of them are valid starts)
    pos = np.vstack([free[: n // 3], aim])
    dirs = np.vstack([free_dir[: n // 3], aim_dir])
    keep = np.setdiff1d(np.arange(len(pos)), clearance_violations(pos, sc["radius"], planes, boxes, tol=0.0))
    pos, dirs = pos[keep][:n], dirs[keep][:n]
    length = max(size) * 10.0 ** rng.uniform(-2.0, np.log10(4.0), size=len(pos))
    return np.ascontiguousarray(pos), np.ascontiguousarray(dirs * length[:, None])


def _scale(c0, c1, radius):
    """The engine's length scale of each step: r + |C0|_1 + |C1 - C0|_1."""
    return radius + np.abs(c0).sum(axis=1) + np.abs(c1 - c0).sum(axis=1)


def _box_depth(p, boxes, radius):
    """(N, B) depth of each point inside each expanded box (<= 0: outside)."""
    lo, hi = boxes[:, :3] - radius, boxes[:, 3:] + radius
    return np.min(np.minimum(p[:, None, :] - lo[None], hi[None] - p[:, None, :]), axis=2)


def _segment_depth(a, b, boxes, radius):
    """(M, B) largest depth inside each expanded box along the segments a -> b (<= 0: they miss it).

    The depth along a segment is concave, the min of linear functions: its maximum over the inside
    interval [t_in, t_out] is found exactly at one of the breakpoints, checked here together with the
    interval's ends and a dense sampling."""
    lo, hi = boxes[:, :3] - radius, boxes[:, 3:] + radius
    t = np.linspace(0.0, 1.0, 65)
    pts = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]  # (M, T, 3)
    out = np.full((len(a), len(boxes)), -np.inf)
    for j in range(len(boxes)):
        depth = np.min(np.minimum(pts - lo[j], hi[j] - pts), axis=2)  # (M, T)
        out[:, j] = depth.max(axis=1)
    return out


def _fold(u, width):
    """Triangle wave: where an elastic particle moving freely by u from one of two walls width apart ends."""
    m = np.mod(u, 2.0 * width)
    return np.where(m <= width, m, 2.0 * width - m), np.floor_divide(u, width)


def _check_step(sc, c0, v0, c1, v1, nc, paths, tol, tag):
    """The guarantees for the particles of one step that did not reach the pass bound (``tol``: each
    particle's round-off tolerance, see _run_scenario)."""
    radius, planes, boxes = sc["radius"], sc["planes"], sc["boxes"]
    if len(c0) == 0:
        return
    d = _distances(c1, radius, planes)
    worst = np.argmin(d.min(axis=1) / tol)
    assert np.all(d >= -tol[:, None]), (
        f"{tag}: particle {worst} ends {-d[worst].min():.3g} m closer than r to plane "
        f"{np.argmin(d[worst])} (tolerance {tol[worst]:.3g} m); start {c0[worst].tolist()}, "
        f"velocity {v0[worst].tolist()}")
    if len(boxes):
        depth = _box_depth(c1, boxes, radius)
        worst = np.argmax(depth.max(axis=1) / tol)
        assert np.all(depth <= tol[:, None]), (
            f"{tag}: particle {worst} ends {depth[worst].max():.3g} m inside expanded box "
            f"{np.argmax(depth[worst])} (tolerance {tol[worst]:.3g} m); start {c0[worst].tolist()}, "
            f"velocity {v0[worst].tolist()}")
        # and no leg of the path goes through a box (an end point outside proves nothing about that)
        legs = [(a, i) for a in range(len(c0)) for i in range(nc[a] + 1)]
        if legs:
            a_idx, i_idx = np.array(legs).T
            depth = _segment_depth(paths[a_idx, i_idx], paths[a_idx, i_idx + 1], boxes, radius)
            bad = np.flatnonzero(depth.max(axis=1) > tol[a_idx])
            assert len(bad) == 0, (
                f"{tag}: particle {a_idx[bad[0]]}, leg {i_idx[bad[0]]} of its path passes "
                f"{depth[bad[0]].max():.3g} m deep through a box; start {c0[a_idx[bad[0]]].tolist()}, "
                f"velocity {v0[a_idx[bad[0]]].tolist()}")
    e0, e1 = np.einsum("ij,ij->i", v0, v0), np.einsum("ij,ij->i", v1, v1)
    worst = np.argmax(e1 - e0)
    assert np.all(e1 <= e0 * (1.0 + ENERGY_RTOL)), (
        f"{tag}: particle {worst} gains kinetic energy: |V|^2 {e0[worst]!r} -> {e1[worst]!r} "
        f"(CR = {sc['cr']}, CF = {sc['cf']}, {nc[worst]} collisions)")
    free = nc == 0
    assert np.array_equal(c1[free], c0[free] + v0[free]) and np.array_equal(v1[free], v0[free]), (
        f"{tag}: a particle with no collision did not move freely")


def _run_scenario(sc, pos, vel, tag):
    """STEPS_AT_SCALE steps; returns the numbers of particle paths checked, of pass-bound reports and of
    checked paths with several collisions, and the most collisions in one of them."""
    radius, planes, boxes, cr, cf = sc["radius"], sc["planes"], sc["boxes"], sc["cr"], sc["cf"]
    checked = reported = several = most = 0
    tol = np.zeros(len(pos))
    for step in range(STEPS_AT_SCALE):
        n = len(pos)
        if n == 0:
            break
        # the tolerance of this step (dt = 1 s), or of an earlier one: a centre left within round-off of
        # a contact plane by a long step stays there if the next step barely moves it
        tol = np.maximum(tol, TOL_FACTOR * DIST_RTOL * _scale(pos, pos + vel, radius))
        c1, v1 = np.empty_like(pos), np.empty_like(vel)
        nc = np.empty(n, dtype=np.int32)
        paths = np.empty((n, MAX_PASSES + 2, 3))
        _trace_all(pos, vel, 1.0, radius, planes, boxes, cr, cf, MAX_PASSES, c1, v1, nc, paths)
        # the SPH loop (fast path included) gives the same, bit for bit, and reports the first bad particle
        p2, w2, nc2 = pos.copy(), vel.copy(), np.empty(n, dtype=np.int32)
        bad = collide_particles(p2, w2, 1.0, radius, planes, boxes, cr, cf, MAX_PASSES, nc2)
        ok = nc >= 0
        assert np.array_equal(nc2, nc), f"{tag}, step {step}: collide_particles counts differ"
        assert np.array_equal(p2[ok], c1[ok]) and np.array_equal(w2[ok], v1[ok]), (
            f"{tag}, step {step}: collide_particles differs from particle_step")
        assert bad == (-1 if ok.all() else int(np.flatnonzero(~ok)[0])), f"{tag}, step {step}: wrong report"
        # a smaller pass bound m reports exactly the particles that need more than m collisions
        m = int(min(max(nc.max(), 1), 1 + np.random.default_rng(n).integers(8)))
        p3, w3, nc3 = pos.copy(), vel.copy(), np.empty(n, dtype=np.int32)
        bad3 = collide_particles(p3, w3, 1.0, radius, planes, boxes, cr, cf, m, nc3)
        over = (nc > m) | (nc < 0)
        assert np.array_equal(nc3 < 0, over), (
            f"{tag}, step {step}: pass bound {m} reported {np.flatnonzero(nc3 < 0).tolist()}, expected "
            f"the particles needing more: {np.flatnonzero(over).tolist()}")
        assert bad3 == (int(np.flatnonzero(over)[0]) if over.any() else -1), (
            f"{tag}, step {step}: pass bound {m}: reported particle {bad3}, not the first one")
        assert np.array_equal(p3[~over], c1[~over]) and np.array_equal(nc3[~over], nc[~over]), (
            f"{tag}, step {step}: pass bound {m} changed the paths that stay within it")
        if over.any() and step == 0:  # the user-facing call stops with the clear error naming the particle
            # (first steps only: the starts are then clear of the walls to the 1e-12 m step_particle asks)
            a = int(np.flatnonzero(over)[0])
            with pytest.raises(CollisionError, match=r"particle 0: still crossing a wall after"):
                step_particle(pos[a], vel[a], 1.0, radius, planes, boxes, cr, cf, max_passes=m)
        _check_step(sc, pos[ok], vel[ok], c1[ok], v1[ok], nc[ok], paths[ok], tol[ok], f"{tag}, step {step}")
        checked += int(ok.sum())
        reported += int((~ok).sum())
        several += int(np.count_nonzero(nc >= 2))
        most = max(most, int(nc.max()))
        pos, vel, tol = np.ascontiguousarray(c1[ok]), np.ascontiguousarray(v1[ok]), tol[ok]
    return checked, reported, several, most


def test_wall_guarantee_at_scale(master_seed, record_property):
    """Over SCENARIOS x PER_SCENARIO x STEPS_AT_SCALE (> 10^4) random paths, every particle that does not
    reach the pass bound ends at least r from every plane and outside every expanded box (within the
    stated round-off, TOL_FACTOR), no leg of its path crosses a box, its kinetic energy does not grow,
    and a particle with no collision moves freely; the SPH loop (collide_particles, with its fast path)
    agrees bit for bit with the rules (particle_step); a smaller pass bound reports exactly the particles
    that need more collisions than it allows, the smallest index first, and step_particle raises
    CollisionError naming the particle."""
    record_property("seed", master_seed)
    checked = reported = several = most = 0
    for k in range(SCENARIOS):
        rng = np.random.default_rng([master_seed, k])
        sc = _scenario(rng)
        pos, vel = _particles(rng, sc)
        tag = f"RBCSPH_TEST_SEED={master_seed}, scenario {k}"
        c, r, s, m = _run_scenario(sc, pos, vel, tag)
        checked += c
        reported += r
        several += s
        most = max(most, m)
    print(f"wall guarantee: {checked} particle steps checked over {SCENARIOS} scenarios ({several} with "
          f"2 to {most} collisions), {reported} reached the pass bound {MAX_PASSES} (reported, as they must be)")
    assert checked >= 10_000
    # the bound is for input that breaks the method: here the sharp wedges between tilted planes and
    # walls with a small CR (measured: 0.1 to 0.2 % of the paths); an engine that left particles behind a
    # wall would reach it on every collision
    assert reported <= 0.01 * (checked + reported), f"{reported} paths reached the pass bound"


def test_elastic_tank_matches_unfolded_path(master_seed):
    """CR = 1, CF = 0 in a tank without obstacles or tilted planes: each axis moves independently between
    its two contact planes, so the end point is the free motion folded back (a triangle wave of period
    twice the gap) and each velocity component is reversed once per fold. An independent oracle for the
    bounces (including edges and corners hit at once) over several reflections per step."""
    worst = 0.0
    for k in range(40):
        rng = np.random.default_rng([master_seed, 10_000 + k])
        sc = _scenario(rng)
        sc.update(planes=tank_planes(*sc["size"], open_top=sc["open_top"], origin=sc["origin"]),
                  boxes=make_boxes(None), cr=1.0, cf=0.0)
        pos, vel = _particles(rng, sc, n=250)
        p, v, nc = pos.copy(), vel.copy(), np.empty(len(pos), dtype=np.int32)
        assert collide_particles(p, v, 1.0, sc["radius"], sc["planes"], sc["boxes"], 1.0, 0.0, MAX_PASSES,
                                 nc) == -1
        lo = sc["origin"] + sc["radius"]
        width = sc["size"] - 2.0 * sc["radius"]
        folded, turns = _fold(pos + vel - lo, width)
        expect = lo + folded
        if sc["open_top"]:  # no lid: z only bounces off the floor
            u = pos[:, 2] + vel[:, 2] - lo[2]
            expect[:, 2], turns[:, 2] = lo[2] + np.abs(u), np.where(u < 0, -1, 0)
        tol = TOL_FACTOR * DIST_RTOL * _scale(pos, pos + vel, sc["radius"]) * (1 + np.abs(turns).sum(axis=1))
        err = np.abs(p - expect).max(axis=1)
        worst = max(worst, float(np.max(err / tol)))
        bad = np.flatnonzero(err > tol)
        assert len(bad) == 0, (f"RBCSPH_TEST_SEED={master_seed}, tank {k}: particle {bad[0]} ends at "
                               f"{p[bad[0]].tolist()}, unfolded {expect[bad[0]].tolist()}")
        # the sign of each component: reversed once per fold, except where the end is on a contact plane
        gap_hi = lo + width - p
        if sc["open_top"]:
            gap_hi[:, 2] = np.inf
        clear = np.min(np.minimum(p - lo, gap_hi), axis=1) > 1e-9 * max(sc["size"])
        sign = np.where(turns % 2 == 0, 1.0, -1.0)
        np.testing.assert_array_equal(v[clear], sign[clear] * vel[clear],
                                      err_msg=f"RBCSPH_TEST_SEED={master_seed}, tank {k}")
    print(f"elastic tanks: largest end-point error {worst:.3g} x the tolerance")


# --------------------------------------------------------------------------------------------------
# Regressions found by the tests at scale
# --------------------------------------------------------------------------------------------------
def test_grazing_end_inside_a_box_does_not_open_it_for_the_next_step():
    """Found by test_wall_guarantee_at_scale (RBCSPH_TEST_SEED=479394762 and 3174853145: a particle
    ended 1.2 cm, six radii, inside an obstacle two steps after a valid start).

    Box [0.4, 0.6]^3, r = 0.01: the expanded top face is z = 0.61. Step 1 glides down onto it and ends
    delta = 1.5 tol below it (tol = DIST_RTOL (r + |C0|_1 + |C1 - C0|_1), the engine's tolerance): the
    depth at the midpoint of the inside interval is delta / 2 < tol, so it is grazing, no collision, and
    the end is within round-off (2 tol) of the face. Step 2 moves straight down by 1 cm from there: the
    start is deeper than tol, which the engine used to treat as an invalid start and ignored the box,
    so the centre went 1 cm into the obstacle. It must instead be reflected at the face (like a centre
    behind a plane that moves further behind)."""
    planes = tank_planes(1.0, 1.0, 1.0)
    boxes = make_boxes([[0.4, 0.4, 0.4, 0.6, 0.6, 0.6]])
    radius, top = 0.01, 0.61
    c0 = np.array([[0.42, 0.5, top + 1e-9]])
    step = np.array([0.16, 0.0, 0.0])
    tol = DIST_RTOL * _scale(c0, c0 + step, radius)[0]
    step[2] = -(1e-9 + 1.5 * tol)
    pos, vel, ncoll = c0.copy(), step[None, :].copy(), np.zeros(1, dtype=np.int32)
    assert collide_particles(pos, vel, 1.0, radius, planes, boxes, 1.0, 0.0, MAX_PASSES, ncoll) == -1
    depth1 = _box_depth(pos, boxes, radius)[0, 0]
    assert ncoll[0] == 0 and tol < depth1 <= 2.0 * tol  # the set-up: grazing, ends just over tol deep
    vel[:] = [0.0, 0.0, -0.01]
    assert collide_particles(pos, vel, 1.0, radius, planes, boxes, 1.0, 0.0, MAX_PASSES, ncoll) == -1
    assert _box_depth(pos, boxes, radius)[0, 0] <= depth1, f"ended inside the obstacle at {pos[0].tolist()}"
    assert ncoll[0] == 1 and vel[0, 2] > 0.0
