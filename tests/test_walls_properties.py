"""Property tests of the collision engine over random domains, paths and coefficients (hypothesis).

Each example draws a domain (a tank of random size, optionally cut by random tilted planes, optionally
with box obstacles), coefficients and a seed; 200 particles with valid starts and random velocities
then take several steps through :func:`collide_particles`, the loop the SPH solver uses.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rbcsph.walls import MAX_PASSES, clearance_violations, collide_particles, make_planes, tank_planes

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
