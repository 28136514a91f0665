"""Tests of the neighbour search (``rbcsph.solver.neighbours``).

The reference is an independent search: ``scipy.spatial.cKDTree`` (pairs with ``d <= r``, so the inputs
avoid distances exactly equal to the cutoff) or a brute-force numpy evaluation of the same float64 test
``dx*dx + dy*dy + dz*dz < r*r`` (which must then agree exactly, ties included).
"""

from __future__ import annotations

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from rbcsph.solver import neighbours
from rbcsph.errors import InputError
from rbcsph.solver.neighbours import (
    NeighbourBuffers,
    VerletList,
    build_neighbour_list,
    cell_grid,
    cell_order,
)


# ----------------------------------------------------------------------------------------------------
# references
# ----------------------------------------------------------------------------------------------------
def csr_from_rows(rows: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    offsets = np.zeros(len(rows) + 1, dtype=np.int64)
    offsets[1:] = np.cumsum([len(r) for r in rows])
    indices = np.concatenate(rows).astype(np.int32) if rows else np.empty(0, dtype=np.int32)
    return offsets, indices


def kdtree_csr(pos: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Neighbours within ``r`` (``<=``) by cKDTree.query_ball_point, self removed, rows sorted."""
    if len(pos) == 0:
        return np.zeros(1, dtype=np.int64), np.empty(0, dtype=np.int32)
    balls = cKDTree(pos).query_ball_point(pos, r)
    rows = [np.array(sorted(set(b) - {a}), dtype=np.int64) for a, b in enumerate(balls)]
    return csr_from_rows(rows)


def kdtree_pairs(pos: np.ndarray, r: float) -> set[tuple[int, int]]:
    return {(int(i), int(j)) for i, j in cKDTree(pos).query_pairs(r, output_type="ndarray")}


def brute_csr(pos: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Brute force with exactly the module's float64 test ``dx*dx + dy*dy + dz*dz < r*r``."""
    n = len(pos)
    rows = []
    for a in range(n):
        d = pos - pos[a]
        d2 = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2]
        mask = d2 < r * r
        mask[a] = False
        rows.append(np.flatnonzero(mask))
    return csr_from_rows(rows)


def pairs_of(offsets: np.ndarray, indices: np.ndarray) -> set[tuple[int, int]]:
    a = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    keep = a < indices
    return set(zip(a[keep].tolist(), indices[keep].tolist()))


def assert_valid_csr(offsets: np.ndarray, indices: np.ndarray, n: int) -> None:
    assert offsets.dtype == np.int64 and indices.dtype == np.int32
    assert offsets.shape == (n + 1,) and offsets[0] == 0 and offsets[-1] == len(indices)
    assert np.all(np.diff(offsets) >= 0)
    for a in range(n):
        row = indices[offsets[a] : offsets[a + 1]]
        assert np.all(np.diff(row) > 0), f"row {a} not strictly ascending"
        assert a not in row


def assert_same(got, expected) -> None:
    np.testing.assert_array_equal(got[0], expected[0])
    np.testing.assert_array_equal(got[1], expected[1])


def clustered(rng: np.random.Generator, n: int, n_blobs: int = 5, sigma: float = 0.3) -> np.ndarray:
    centres = rng.uniform(-10.0, 10.0, (n_blobs, 3))
    pos = centres[rng.integers(0, n_blobs, n)] + rng.normal(0.0, sigma, (n, 3))
    pos[: n // 20] = pos[n // 20 : 2 * (n // 20)]  # some exact duplicates (distance 0 is a neighbour)
    return pos[rng.permutation(n)]


def lattice(side: int, spacing: float = 1.0, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    g = np.arange(side, dtype=np.float64) * spacing
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    return np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1) + np.asarray(origin)


# ----------------------------------------------------------------------------------------------------
# build_neighbour_list against scipy
# ----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n, cutoff", [(2, 5.0), (50, 0.9), (2000, 0.7), (5000, 1.3)])
def test_uniform_matches_kdtree(n, cutoff):
    rng = np.random.default_rng(n)
    pos = rng.uniform(-3.0, 5.0, (n, 3))
    got = build_neighbour_list(pos, cutoff)
    assert_valid_csr(*got, n)
    assert_same(got, kdtree_csr(pos, cutoff))
    assert pairs_of(*got) == kdtree_pairs(pos, cutoff)


@pytest.mark.parametrize("n, cutoff", [(3000, 0.25), (1500, 3.0)])
def test_clustered_matches_kdtree(n, cutoff):
    """Dense blobs, duplicates, shuffled order (rows need sorting; cutoff 3 gives rows of ~hundreds)."""
    pos = clustered(np.random.default_rng(7), n)
    got = build_neighbour_list(pos, cutoff)
    assert_valid_csr(*got, n)
    assert_same(got, kdtree_csr(pos, cutoff))
    assert pairs_of(*got) == kdtree_pairs(pos, cutoff)


def test_all_particles_in_one_cell():
    """Every particle is a neighbour of every other: rows of N - 1 (quicksort fallback on shuffled rows)."""
    pos = np.random.default_rng(3).uniform(0.0, 1.0, (600, 3))
    offsets, indices = build_neighbour_list(pos, 10.0)
    assert np.all(np.diff(offsets) == 599)
    for a in (0, 17, 599):
        np.testing.assert_array_equal(indices[offsets[a] : offsets[a + 1]], np.delete(np.arange(600), a))


@pytest.mark.parametrize("m, shuffle", [(0, 0), (1, 0), (90, 0), (90, 3), (90, 90), (2000, 2000)])
def test_row_sort_paths(m, shuffle):
    """The in-place row sort: sorted (a check), nearly sorted (insertion), shuffled (quicksort fallback)."""
    from rbcsph.solver.neighbours import _sort_row

    rng = np.random.default_rng(m + shuffle)
    row = np.sort(rng.choice(10**6, m, replace=False)).astype(np.int32)
    expected = row.copy()
    for _ in range(shuffle):  # random transpositions
        i, j = rng.integers(0, m, 2)
        row[i], row[j] = row[j], row[i]
    _sort_row(row)
    np.testing.assert_array_equal(row, expected)


# lattice distances are sqrt(k): k = 1, 2, 3, 4, 5, 6, 8, 9 (sqrt 7 does not occur)
@pytest.mark.parametrize("k", [1, 2, 3, 4, 5, 6, 8, 9])
@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_lattice_cutoff_just_off_lattice_distances(k, side):
    """Spacing 0.1 around a negative origin; cutoff = sqrt(k) * 0.1 * (1 +- 1e-6), off every distance."""
    pos = lattice(9, spacing=0.1, origin=(-3.7, -0.05, 12.3))
    cutoff = np.sqrt(k) * 0.1 * (1.0 + side * 1e-6)
    got = build_neighbour_list(pos, cutoff)
    assert_same(got, kdtree_csr(pos, cutoff))


@pytest.mark.parametrize("cutoff", [1.0, 2.0, 3.0])
def test_lattice_cutoff_exactly_at_lattice_distance_is_excluded(cutoff):
    """Integer lattice: distances are exact, and a pair at exactly the cutoff is not a neighbour (``<``).

    (The test is ``d^2 < cutoff * cutoff`` in float64: for cutoff = sqrt(2), ``cutoff * cutoff`` rounds to
    2.0000000000000004 and the pairs at distance sqrt(2) are in; integer cutoffs are exact.)
    """
    pos = lattice(8)
    got = build_neighbour_list(pos, cutoff)
    assert_same(got, kdtree_csr(pos, cutoff - 1e-9))
    assert_same(got, brute_csr(pos, cutoff))


def test_interior_lattice_neighbour_count():
    """Spacing 1, radius 2.8: an interior particle has the 80 lattice points with 0 < |k|^2 <= 7."""
    pos = lattice(12)
    offsets, _ = build_neighbour_list(pos, 2.8)
    expected = sum(
        1
        for i in range(-2, 3)
        for j in range(-2, 3)
        for k in range(-2, 3)
        if 0 < i * i + j * j + k * k < 7.84
    )
    centre = (6 * 12 + 6) * 12 + 6
    assert offsets[centre + 1] - offsets[centre] == expected == 80


@settings(max_examples=50, deadline=None)
@given(
    n=st.integers(0, 120),
    scale=st.floats(0.01, 100.0),
    shift=st.floats(-1e6, 1e6),
    cutoff_fraction=st.floats(0.001, 2.0),
    snap=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_property_matches_brute_force(n, scale, shift, cutoff_fraction, snap, seed):
    """Any cloud, anywhere, any cutoff: exactly the brute-force list (ties decided by the same test)."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.0, scale, (n, 3)) + shift
    if snap:  # coarse grid: many equal distances, some equal to the cutoff
        pos = np.round(pos / (scale / 4.0)) * (scale / 4.0)
    cutoff = cutoff_fraction * scale
    got = build_neighbour_list(pos, cutoff)
    assert_valid_csr(*got, n)
    assert_same(got, brute_csr(pos, cutoff))


# ----------------------------------------------------------------------------------------------------
# edge cases, buffers, errors, threads
# ----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [0, 1])
def test_zero_and_one_particle(n):
    offsets, indices = build_neighbour_list(np.zeros((n, 3)) - 5.0, 1.0)
    np.testing.assert_array_equal(offsets, np.zeros(n + 1))
    assert len(indices) == 0 and indices.dtype == np.int32
    assert len(cell_order(np.zeros((n, 3)), 1.0)) == n


def test_far_flung_particles_cap_the_grid():
    """Particles 1e6 apart with cutoff 1 would need 1e18 cells: the grid is capped and stays correct."""
    rng = np.random.default_rng(5)
    pos = np.concatenate([rng.uniform(-1e6, 1e6, (50, 3)), rng.uniform(0.0, 2.0, (50, 3))])
    grid = cell_grid(pos, 1.0)
    assert grid.n_cells <= len(pos) + 1024 and grid.cell_size >= 1.0
    assert_same(build_neighbour_list(pos, 1.0), kdtree_csr(pos, 1.0))


def test_buffers_are_reused_and_results_unchanged():
    rng = np.random.default_rng(11)
    buffers = NeighbourBuffers()
    pos = rng.uniform(0.0, 10.0, (3000, 3))
    first = [a.copy() for a in build_neighbour_list(pos, 0.8, buffers)]
    ids = (id(buffers.indices), id(buffers.offsets), id(buffers.spos))
    again = build_neighbour_list(pos + 1e-3 * rng.standard_normal(pos.shape), 0.8, buffers)
    assert (id(buffers.indices), id(buffers.offsets), id(buffers.spos)) == ids  # no reallocation
    assert abs(len(again[1]) - len(first[1])) < 0.05 * len(first[1])
    # a smaller then a larger problem with the same buffers
    small = rng.uniform(0.0, 3.0, (100, 3))
    assert_same(build_neighbour_list(small, 0.8, buffers), kdtree_csr(small, 0.8))
    assert_same(build_neighbour_list(pos, 0.8, buffers), first)


def test_accepts_non_contiguous_and_float32_input():
    pos = np.random.default_rng(2).uniform(0.0, 4.0, (400, 6))[:, ::2]  # strided view
    assert_same(build_neighbour_list(pos, 0.9), kdtree_csr(np.ascontiguousarray(pos), 0.9))
    pos32 = pos.astype(np.float32)
    assert_same(build_neighbour_list(pos32, 0.9), kdtree_csr(pos32.astype(np.float64), 0.9))


@pytest.mark.parametrize(
    "pos, cutoff",
    [
        (np.zeros((4, 2)), 1.0),
        (np.array([[0.0, 0.0, np.nan], [1.0, 1.0, 1.0]]), 1.0),
        (np.array([[0.0, 0.0, np.inf], [1.0, 1.0, 1.0]]), 1.0),
        (np.zeros((4, 3)), 0.0),
        (np.zeros((4, 3)), -1.0),
        (np.zeros((4, 3)), np.nan),
        (np.zeros((4, 3)), 1e-200),
    ],
)
def test_bad_input_raises_input_error(pos, cutoff):
    with pytest.raises(InputError):
        build_neighbour_list(pos, cutoff)


def test_bad_skin_raises_input_error():
    with pytest.raises(InputError):
        VerletList(-0.1)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 Numba threads")
def test_thread_count_does_not_change_the_result():
    rng = np.random.default_rng(13)
    pos = np.concatenate([clustered(rng, 4000), rng.uniform(-10.0, 10.0, (4000, 3))])
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = [a.copy() for a in build_neighbour_list(pos, 0.6)]
        perm_one = cell_order(pos, 0.6)
        numba.set_num_threads(2)
        two = build_neighbour_list(pos, 0.6)
        perm_two = cell_order(pos, 0.6)
    finally:
        numba.set_num_threads(before)
    assert_same(two, one)
    np.testing.assert_array_equal(perm_one, perm_two)


# ----------------------------------------------------------------------------------------------------
# cell_order
# ----------------------------------------------------------------------------------------------------
def test_cell_order_groups_particles_by_cell_stably():
    rng = np.random.default_rng(17)
    pos = np.concatenate([clustered(rng, 2000), rng.uniform(-12.0, 12.0, (2000, 3))])
    size = 1.7  # (24 / 1.7)^3 cells: fewer than N + 1024, so the grid is not enlarged
    perm = cell_order(pos, size)
    assert perm.dtype == np.int64
    np.testing.assert_array_equal(np.sort(perm), np.arange(len(pos)))
    grid = cell_grid(pos, size)
    np.testing.assert_array_equal(grid.origin, pos.min(axis=0))  # the box is the particles' box
    assert np.all(grid.origin + grid.cell_size * np.array(grid.shape) > pos.max(axis=0))
    # the grid's cell index, checked against an independent numpy evaluation
    ijk = np.minimum(np.floor((pos - grid.origin) * (1.0 / grid.cell_size)).astype(np.int64),
                     np.array(grid.shape) - 1)
    linear = (ijk[:, 0] * grid.shape[1] + ijk[:, 1]) * grid.shape[2] + ijk[:, 2]
    np.testing.assert_array_equal(grid.cell_index(pos), linear)
    assert grid.cell_size >= size and grid.cell_size < size * 1.001
    sorted_cells = linear[perm]
    assert np.all(np.diff(sorted_cells) >= 0)  # grouped by cell, in linear order
    same = np.diff(sorted_cells) == 0
    assert np.all(np.diff(perm)[same] > 0)  # stable: index order within a cell
    np.testing.assert_array_equal(perm, np.argsort(linear, kind="stable"))


def test_sorted_particles_give_the_same_pairs_relabelled():
    """After ``pos = pos[perm]`` the list is the old one relabelled (and rows come out already sorted)."""
    rng = np.random.default_rng(19)
    pos = rng.uniform(0.0, 10.0, (3000, 3))
    radius = 0.9
    perm = cell_order(pos, radius)
    old = pairs_of(*build_neighbour_list(pos, radius))
    new = pairs_of(*build_neighbour_list(pos[perm], radius))
    relabelled = {tuple(sorted((int(perm[i]), int(perm[j])))) for i, j in new}
    assert relabelled == old


# ----------------------------------------------------------------------------------------------------
# VerletList
# ----------------------------------------------------------------------------------------------------
def assert_complete(verlet: VerletList, pos: np.ndarray, cutoff: float) -> None:
    """The list holds every pair closer than ``cutoff`` and no pair at ``radius`` or more (at the build)."""
    listed = pairs_of(verlet.offsets, verlet.indices)
    assert kdtree_pairs(pos, cutoff * (1 - 1e-12)) <= listed


@pytest.mark.parametrize("serial_below", [0, 10**9])
def test_verlet_skin_logic(serial_below, monkeypatch):
    """Rebuild exactly when some displacement exceeds (radius - cutoff) / 2, or cutoff > radius."""
    monkeypatch.setattr(neighbours, "SERIAL_CHECK_BELOW", serial_below)  # parallel and serial checks
    rng = np.random.default_rng(23)
    pos = lattice(10) + rng.uniform(-0.05, 0.05, (1000, 3))
    cutoff, skin = 2.6, 0.2
    v = VerletList(skin)
    assert v.update(pos, cutoff) and v.n_builds == 1 and v.radius == pytest.approx(2.8)
    assert_same((v.offsets, v.indices), kdtree_csr(pos, 2.8))

    moved = pos + rng.uniform(-1.0, 1.0, pos.shape) * 0.05  # |d| < 0.05 * sqrt(3) < skin / 2
    assert not v.update(moved, cutoff) and v.n_builds == 1
    assert_complete(v, moved, cutoff)

    one = pos.copy()
    one[123, 0] += 0.099  # just under skin / 2: still valid
    assert not v.update(one, cutoff)
    one[123, 0] += 0.002  # 0.101 > skin / 2
    assert v.update(one, cutoff) and v.n_builds == 2
    assert_same((v.offsets, v.indices), kdtree_csr(one, 2.8))

    # a cutoff growing within the skin budget (R - c) / 2 needs no rebuild, and the list stays complete
    assert not v.update(one, cutoff + 0.1) and v.n_builds == 2
    assert_complete(v, one, cutoff + 0.1)
    shifted = one.copy()
    shifted[5, 2] += 0.06  # 0.06 > (2.8 - 2.7) / 2
    assert v.update(shifted, cutoff + 0.1) and v.n_builds == 3
    assert v.radius == pytest.approx(2.9)

    assert v.update(shifted, 3.0) and v.n_builds == 4  # cutoff > radius
    assert not v.update(shifted, 3.0)
    assert not v.update(shifted, 2.0)  # a smaller cutoff is served by the same list

    v.invalidate()
    assert v.update(shifted, 3.0) and v.n_builds == 5
    assert v.update(shifted[:-1], 3.0) and v.n_builds == 6  # particle count changed
    assert v.n_updates == 11


def test_verlet_list_is_complete_along_a_random_walk():
    rng = np.random.default_rng(29)
    pos = rng.uniform(0.0, 8.0, (1500, 3))
    vel = rng.normal(0.0, 1.0, pos.shape)
    v = VerletList(0.3)
    cutoff = 1.0
    for step in range(40):
        cutoff *= 1.002  # a growing smoothing length
        v.update(pos, cutoff)
        assert_complete(v, pos, cutoff)
        pos = pos + 0.01 * vel
    assert 1 < v.n_builds < 40 and v.n_updates == 40


def test_verlet_reorder_then_invalidate():
    rng = np.random.default_rng(31)
    pos = rng.uniform(0.0, 6.0, (2000, 3))
    v = VerletList(0.2)
    v.update(pos, 0.8)
    perm = cell_order(pos, v.radius)
    pos = pos[perm]
    v.invalidate()
    assert v.update(pos, 0.8)
    assert_same((v.offsets, v.indices), kdtree_csr(pos, v.radius))


@pytest.mark.parametrize("n", [0, 1])
def test_verlet_with_zero_and_one_particle(n):
    v = VerletList(0.1)
    pos = np.full((n, 3), -2.0)
    assert v.update(pos, 1.0)
    assert not v.update(pos, 1.0)
    assert len(v.offsets) == n + 1 and len(v.indices) == 0


# ----------------------------------------------------------------------------------------------------
# per-particle reach (variable smoothing length): pairs with |x_a - x_b| < r_a + r_b
# ----------------------------------------------------------------------------------------------------
def brute_reach_csr(pos: np.ndarray, reach: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Brute force with the module's float64 test ``d2 < (r_a + r_b)^2``."""
    rows = []
    for a in range(len(pos)):
        d = pos - pos[a]
        d2 = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2]
        rab = reach[a] + reach
        mask = d2 < rab * rab
        mask[a] = False
        rows.append(np.flatnonzero(mask))
    return csr_from_rows(rows)


@settings(max_examples=30, deadline=None)
@given(n=st.integers(2, 400), spread=st.floats(0.0, 1.0), seed=st.integers(0, 2**32 - 1))
def test_reach_build_matches_brute_force(n, spread, seed):
    """Property: with a reach per particle the list is exactly the pairs d^2 < (r_a + r_b)^2, rows
    sorted, whatever the spread of the reaches (0: uniform)."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.0, 5.0, (n, 3))
    reach = 0.4 * (1.0 + spread * rng.uniform(-0.9, 1.0, n))
    got = build_neighbour_list(pos, None, reach=reach)
    assert_valid_csr(*got, n)
    assert_same(got, brute_reach_csr(pos, reach))


def test_uniform_reach_is_exactly_the_uniform_cutoff():
    """reach = cutoff / 2 gives the same list as the cutoff, ties at lattice distances included."""
    pos = lattice(8)
    for cutoff in (1.0, np.sqrt(2.0), 2.0):
        assert_same(build_neighbour_list(pos, None, reach=np.full(len(pos), 0.5 * cutoff)),
                    build_neighbour_list(pos, cutoff))


def test_reach_input_errors():
    pos = lattice(3)
    with pytest.raises(InputError, match="either a cutoff or"):
        build_neighbour_list(pos, 1.0, reach=np.ones(len(pos)))
    with pytest.raises(InputError, match="shape"):
        build_neighbour_list(pos, None, reach=np.ones(3))
    with pytest.raises(InputError, match="positive"):
        build_neighbour_list(pos, None, reach=np.zeros(len(pos)))
    with pytest.raises(InputError, match="positive"):
        VerletList(0.1).update(pos, reach=-np.ones(len(pos)))


def assert_complete_reach(verlet, pos, reach):
    listed = pairs_of(verlet.offsets, verlet.indices)
    need = {(a, b) for a, b in pairs_of(*brute_reach_csr(pos, reach))}
    assert need <= listed


@pytest.mark.parametrize("serial_below", [0, 10**9])
def test_verlet_reach_skin_budget(serial_below, monkeypatch):
    """A particle may move skin/2 minus the growth of its own reach; a shrinking reach gives room back."""
    monkeypatch.setattr(neighbours, "SERIAL_CHECK_BELOW", serial_below)
    rng = np.random.default_rng(41)
    pos = lattice(10) + rng.uniform(-0.05, 0.05, (1000, 3))
    reach = 1.2 + 0.1 * rng.uniform(0.0, 1.0, 1000)
    skin = 0.2
    v = VerletList(skin)
    assert v.update(pos, reach=reach)
    assert_same((v.offsets, v.indices), brute_reach_csr(pos, reach + 0.5 * skin))
    grown = reach.copy()
    grown[7] += 0.04
    moved = pos.copy()
    moved[7, 1] += 0.059  # 0.059 + 0.04 < skin / 2: still complete
    assert not v.update(moved, reach=grown)
    assert_complete_reach(v, moved, grown)
    moved[7, 1] += 0.002  # 0.061 + 0.04 > skin / 2
    assert v.update(moved, reach=grown) and v.n_builds == 2
    shrunk = grown.copy()
    shrunk[9] -= 0.05
    moved2 = moved.copy()
    moved2[9, 0] += 0.14  # 0.14 - 0.05 < skin / 2
    assert not v.update(moved2, reach=shrunk)
    assert_complete_reach(v, moved2, shrunk)


def test_verlet_reach_complete_along_a_random_walk():
    """Property along a walk with reaches that grow and shrink at random: never a missing pair."""
    rng = np.random.default_rng(43)
    pos = rng.uniform(0.0, 6.0, (1200, 3))
    vel = rng.normal(0.0, 1.0, pos.shape)
    reach = rng.uniform(0.4, 0.6, 1200)
    v = VerletList(0.3)
    for step in range(40):
        reach = reach * (1.0 + 0.01 * rng.uniform(-1.0, 1.0, reach.shape))
        v.update(pos, reach=reach)
        assert_complete_reach(v, pos, reach)
        pos = pos + 0.01 * vel
    assert 1 < v.n_builds < 40


# ----------------------------------------------------------------------------------------------------
# per-particle skin (wider for fast particles)
# ----------------------------------------------------------------------------------------------------
def test_speed_skin_is_clamped_and_proportional_to_speed():
    vel = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [0.0, 0.0, -100.0], [0.1, 0.0, 0.0]])
    out = np.empty(4)
    neighbours.speed_skin(vel, 0.01, 2.0, 0.1, 1.0, out)  # 2 * lookahead * |v| * dt = 0.04 |v|
    np.testing.assert_allclose(out, [0.1, 0.2, 1.0, 0.1])


def test_verlet_particle_skin_budget_and_completeness():
    """A particle built with a wider skin may move half of it; the others keep the uniform budget; along a
    random walk with speed-dependent skins no pair is ever missing."""
    rng = np.random.default_rng(47)
    pos = lattice(10) + rng.uniform(-0.05, 0.05, (1000, 3))
    reach = np.full(1000, 1.3)
    v = VerletList(0.2)
    skin = np.full(1000, 0.2)
    skin[11] = 0.6
    assert v.update(pos, reach=reach, skin=skin)
    assert_same((v.offsets, v.indices), brute_reach_csr(pos, reach + 0.5 * skin))
    moved = pos.copy()
    moved[11, 0] += 0.29  # < 0.6 / 2
    assert not v.update(moved, reach=reach)
    assert_complete_reach(v, moved, reach)
    moved[12, 0] += 0.11  # > 0.2 / 2
    assert v.update(moved, reach=reach)  # rebuilt with the uniform skin (none given)
    with pytest.raises(InputError, match="at least"):
        v.invalidate()
        v.update(moved, reach=reach, skin=np.full(1000, 0.1))

    pos = rng.uniform(0.0, 6.0, (1200, 3))
    vel = rng.normal(0.0, 1.0, pos.shape) * rng.uniform(0.1, 3.0, (1200, 1))
    reach = np.full(1200, 0.5)
    v = VerletList(0.1)
    out = np.empty(1200)
    for step in range(40):
        if v.needs_rebuild(pos, reach=reach):
            neighbours.speed_skin(vel, 0.01, 4.0, 0.1, 0.6, out)
            assert v.update(pos, reach=reach, skin=out)
        assert_complete_reach(v, pos, reach)
        pos = pos + 0.01 * vel
    assert 1 < v.n_builds < 40
