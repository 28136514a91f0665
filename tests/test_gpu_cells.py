"""The device cell sort (rbcsph.gpu.cells) in Numba's CUDA simulator, against NumPy on the host.

The sort must equal ``np.argsort(cell_id, kind="stable")`` with the cell ids of the grid computed here
independently; the nine spans of ``neighbour_span`` must hold every pair closer than the cell size
(``cKDTree.query_pairs``), particles outside the grid's box included (clamped into the edge cells).
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import cuda
from scipy.spatial import cKDTree

from rbcsph.gpu import cells as gcells
from rbcsph.gpu.cells import DeviceCells, max_of
from rbcsph.solver.cells import CELL_MARGIN, CELL_SPANS, neighbour_span
from cuda_compile import compile_errors

LO = np.array([0.0, 0.0, 0.0])
HI = np.array([1.0, 0.4, 0.6])


def host_cells(pos, lo, hi, cell_size):
    """Shape and cell id ``ix + nx (iy + ny iz)`` of each particle (clamped), computed with NumPy."""
    extent = hi - lo
    shape = np.maximum(1, np.floor(extent / (cell_size * (1.0 + CELL_MARGIN)))).astype(np.int64)
    width = extent / shape
    idx = np.clip(np.floor((pos - lo) / width), 0, shape - 1).astype(np.int64)
    return shape, idx[:, 0] + shape[0] * (idx[:, 1] + shape[1] * idx[:, 2])


def particles(n, rng, outside=True):
    """Positions in the box, some above the open top and past the sides; other per-particle arrays."""
    pos = LO + rng.random((n, 3)) * (HI - LO)
    if outside:
        pos[: n // 10, 2] = HI[2] + rng.random(n // 10) * 0.3   # above the top
        pos[n // 10: n // 5, 0] = -rng.random(n // 10) * 0.2    # past x = 0
        pos[n // 5: n // 4, 1] = HI[1] + rng.random(n // 4 - n // 5) * 0.1
    return {
        "pos": pos,
        "vel": rng.standard_normal((n, 3)),
        "rho": 1000.0 + rng.standard_normal(n),
        "ids": np.arange(n, dtype=np.int64) * 7 + 3,
        "ncoll": rng.integers(0, 5, n).astype(np.int32),
    }


def sort_on_device(host, cell_size, lo=LO, hi=HI):
    """Sort every array of ``host`` on the device; the cells and the sorted arrays on the host."""
    dev = {k: cuda.to_device(v) for k, v in host.items()}
    cells = DeviceCells(len(host["pos"]), lo, hi)
    cells.sort(dev["pos"], cell_size, list(dev.values()))
    return cells, {k: v.copy_to_host() for k, v in dev.items()}


def check_sorted(host, cells, out, cell_size, lo=LO, hi=HI):
    """The permutation is the stable argsort of the host's cell ids; arrays, cell_start, cell_of follow."""
    shape, cell = host_cells(host["pos"], lo, hi, cell_size)
    order = np.argsort(cell, kind="stable")
    assert tuple(shape) == cells.shape
    np.testing.assert_array_equal(cells.dims.copy_to_host(), shape)
    np.testing.assert_array_equal(cells.order.copy_to_host(), order)
    for key, value in host.items():
        np.testing.assert_array_equal(out[key], value[order], err_msg=key)
    n_cells = int(np.prod(shape))
    start = np.concatenate([[0], np.cumsum(np.bincount(cell, minlength=n_cells))])
    np.testing.assert_array_equal(cells.cell_start.copy_to_host(), start)
    np.testing.assert_array_equal(cells.cell_of.copy_to_host(), cell[order])


def missing_pairs(pos, cells, cell_size):
    """Pairs closer than ``cell_size`` (either way round) that the nine spans of ``neighbour_span`` miss."""
    cell_start = cells.cell_start.copy_to_host()
    cell_of = cells.cell_of.copy_to_host()
    dims = cells.dims.copy_to_host()
    offsets = np.zeros(1, dtype=np.int64)
    spans = []
    for a in range(len(pos)):
        found = set()
        for r in range(CELL_SPANS):
            lo, hi = neighbour_span(a, r, offsets, cell_start, cell_of, dims)
            found.update(range(lo, hi))
        spans.append(found)
    pairs = cKDTree(pos).query_pairs(cell_size)
    return [(a, b) for a, b in pairs if b not in spans[a] or a not in spans[b]], len(pairs)


def test_sort_is_the_stable_argsort_and_permutes_the_arrays():
    rng = np.random.default_rng(3)
    host = particles(200, rng)
    cell_size = 0.13
    cells, out = sort_on_device(host, cell_size)
    check_sorted(host, cells, out, cell_size)
    assert cells.shape == (7, 3, 4)  # 1 / 0.13, 0.4 / 0.13, 0.6 / 0.13 rounded down
    assert all(w >= cell_size for w in cells.width)


def test_scan_over_several_levels(monkeypatch):
    """Tiles of 4 cells (the simulator reads the tile size at each launch): 4 levels of tile sums, the same
    code as more than SCAN_TILE**2 cells on a GPU; and two levels or more with the real tile (8 in the
    simulator, rbcsph.gpu.target.BLOCK)."""
    rng = np.random.default_rng(5)
    host = {"pos": particles(120, rng)["pos"]}
    cells, out = sort_on_device(host, 0.1)  # 9 x 3 x 5 = 135 cells (each a bit over 0.1): two levels or more
    assert len(gcells._scan_levels(cells.n_cells + 1)) >= 2
    check_sorted(host, cells, out, 0.1)
    monkeypatch.setattr(gcells, "SCAN_TILE", 4)
    cells, out = sort_on_device(host, 0.1)
    assert gcells._scan_levels(cells.n_cells + 1) == [34, 9, 3, 1]
    check_sorted(host, cells, out, 0.1)


def test_spans_hold_every_pair_within_the_cell_size():
    rng = np.random.default_rng(7)
    host = {"pos": particles(250, rng)["pos"]}
    cell_size = 0.12
    cells, out = sort_on_device(host, cell_size)
    missing, n_pairs = missing_pairs(out["pos"], cells, cell_size)
    assert n_pairs > 300
    assert missing == []


@settings(max_examples=5, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 120), cell_size=st.floats(0.07, 0.8),
       spread=st.floats(0.5, 3.0))
def test_random_positions(seed, n, cell_size, spread):
    """Random positions, inside and outside the box: the stable sort, every close pair in the spans."""
    rng = np.random.default_rng(seed)
    host = {"pos": particles(n, rng, outside=False)["pos"]}
    centre = 0.5 * (LO + HI)
    host["pos"] = centre + (host["pos"] - centre) * spread
    cells, out = sort_on_device(host, cell_size)
    check_sorted(host, cells, out, cell_size)
    assert missing_pairs(out["pos"], cells, cell_size)[0] == []


def test_second_sort_is_the_identity_and_reuses_the_grid():
    rng = np.random.default_rng(11)
    host = particles(150, rng)
    host = {"pos": host["pos"], "ids": host["ids"]}
    dev = {k: cuda.to_device(v) for k, v in host.items()}
    cells = DeviceCells(150, LO, HI)
    cells.sort(dev["pos"], 0.09, list(dev.values()))
    first = {k: v.copy_to_host() for k, v in dev.items()}
    buffer = cells._start_buffer
    cells.sort(dev["pos"], 0.09, list(dev.values()))
    np.testing.assert_array_equal(cells.order.copy_to_host(), np.arange(150))
    for key, value in first.items():
        np.testing.assert_array_equal(dev[key].copy_to_host(), value)
    cells.sort(dev["pos"], 0.2, list(dev.values()))   # a smaller grid: the buffer is kept
    assert cells._start_buffer is buffer
    assert cells.cell_start.shape[0] == cells.n_cells + 1


def test_sort_cells_orders_scrambled_slots():
    """The per-cell sort makes any slot order from the atomics the stable order (the simulator's atomics
    run in thread order, so the sort test above would not see a broken per-cell sort)."""
    rng = np.random.default_rng(13)
    counts = rng.integers(0, 12, 40)
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    order = np.arange(start[-1], dtype=np.int64)
    scrambled = order.copy()
    for c in range(40):
        rng.shuffle(scrambled[start[c]: start[c + 1]])
    assert not np.array_equal(scrambled, order)
    d_order = cuda.to_device(scrambled)
    gcells._sort_cells[gcells.blocks(40), gcells.BLOCK](cuda.to_device(start), 40, d_order)
    np.testing.assert_array_equal(d_order.copy_to_host(), order)


def test_max_of(monkeypatch):
    rng = np.random.default_rng(17)
    x = rng.standard_normal(400)
    x[313] = 9.5
    assert max_of(cuda.to_device(x)) == 9.5
    monkeypatch.setattr(gcells, "MAX_REDUCE_BLOCKS", 2)  # grid-strided shares
    assert max_of(cuda.to_device(x)) == 9.5
    x[313] = np.nan
    assert max_of(cuda.to_device(x)) == np.nanmax(x)
    assert DeviceCells(3, LO, HI).max_of(cuda.to_device(np.array([-2.0, -1.0, -3.0]))) == -1.0
    assert max_of(cuda.to_device(np.zeros(0))) == -math.inf


def test_box_must_not_be_flat():
    from rbcsph.errors import InputError
    with pytest.raises(InputError):
        DeviceCells(10, [0.0, 0.0, 0.0], [1.0, 0.0, 1.0])


def ptx_examples():
    """Every kernel of rbcsph.gpu.cells with example arguments of the types the sort passes."""
    n, n_cells = 64, 30
    pos = np.zeros((n, 3))
    i64 = np.zeros(n, dtype=np.int64)
    start = np.zeros(n_cells + 1, dtype=np.int64)
    return {
        "fill_int": (gcells._fill, (start, 0)),
        "fill_float": (gcells._fill, (np.zeros(1), -math.inf)),
        "bin": (gcells._bin, (pos, 0.0, 0.0, 0.0, 0.1, 0.1, 0.1, 3, 5, 2, i64, i64, start)),
        "scan_tiles": (gcells._scan_tiles, (start, start, np.zeros(1, dtype=np.int64))),
        "add_tile_offsets": (gcells._add_tile_offsets, (start, np.zeros(1, dtype=np.int64))),
        "scatter": (gcells._scatter, (i64, i64, start, i64)),
        "sort_cells": (gcells._sort_cells, (start, n_cells, i64)),
        "gather_f8": (gcells._gather, (np.zeros(n), i64, np.zeros(n))),
        "gather_i8": (gcells._gather, (i64, i64, i64)),
        "gather_i4": (gcells._gather, (np.zeros(n, np.int32), i64, np.zeros(n, np.int32))),
        "gather_rows": (gcells._gather_rows, (pos, i64, pos)),
        "block_max": (gcells._block_max, (np.zeros(n), np.zeros(1))),
    }


def test_kernels_compile_for_the_gpu():
    errors = compile_errors("test_gpu_cells:ptx_examples")
    assert errors == {name: None for name in ptx_examples()}
