"""The cell-linked neighbour search on the device: the particles sorted by cell, no neighbour list stored.

:class:`DeviceCells` keeps a grid of cells over a fixed box (the tank) and, at each :meth:`DeviceCells.sort`,
sorts the particles by cell id ``c = ix + nx (iy + ny iz)`` and permutes the particle arrays in place. The
rate kernels then walk the nine spans of :func:`rbcsph.solver.cells.neighbour_span` (``b = k``) with the
``cell_start``, ``cell_of`` and ``dims`` kept here. The sort is a counting sort, every pass on the device:

1. bin: the cell of each particle, ``i_d = floor((x_d - lo_d) / s_d)`` clamped to ``[0, n_d - 1]`` (so that
   particles outside the box, above an open top, sit in the edge cells: clamping is 1-Lipschitz, so two
   particles closer than a cell still lie in neighbouring cells), counted per cell with an atomic add whose
   returned old count is the particle's slot in its cell;
2. scan: ``cell_start`` = exclusive prefix sum of the counts (a block scan per tile of :data:`SCAN_TILE` cells,
   the tile totals scanned the same way, level by level, then added back), ``cell_start[n_cells] = N``;
3. scatter: ``order[cell_start[c] + slot] = i``; the slots depend on the atomics' order, so
4. each cell's few entries of ``order`` are then sorted by index (insertion sort, one thread a cell): the
   result is the stable sort, ``order = argsort(cell, kind="stable")``, whatever the scheduling;
5. gather: ``cell_of[k] = cell[order[k]]`` and every particle array ``x[k] <- x[order[k]]`` (through a
   scratch array, copied back).

The cost is ``O(N + n_cells)`` plus ``sum_c k_c^2`` for step 4 (``k_c`` particles in cell ``c``: some tens).
Scratch arrays are kept between calls; ``cell_start`` and the scan's tile sums are reallocated only when the
grid grows. :func:`max_of` (the cell size from the largest smoothing length) is a block reduction with one
atomic max per block.
"""

from __future__ import annotations

import math

import numpy as np
from numba import cuda, float64, int64

from rbcsph.errors import InputError
from rbcsph.gpu.target import BLOCK, blocks
from rbcsph.solver.cells import CELL_MARGIN

__all__ = ["DeviceCells", "max_of", "grid_shape"]

#: Entries of a tile of the scan (the threads of its block).
SCAN_TILE = BLOCK
#: Blocks of the reduction of :func:`max_of` at most (each thread first reduces a grid-strided share).
MAX_REDUCE_BLOCKS = 1024


# --------------------------------------------------------------------------------------------------
# Kernels
# --------------------------------------------------------------------------------------------------
@cuda.jit(device=True)
def _axis_cell(x, lo, width, n):
    """``floor((x - lo) / width)`` clamped to ``[0, n - 1]`` (a NaN goes to cell 0)."""
    f = (x - lo) / width
    if not f >= 0.0:
        return 0
    if f >= n:
        return n - 1
    return min(int(f), n - 1)


@cuda.jit
def _fill(x, value):
    """``x[:] = value`` (1-D)."""
    for i in range(cuda.grid(1), x.shape[0], cuda.gridsize(1)):
        x[i] = value


@cuda.jit
def _bin(pos, lox, loy, loz, sx, sy, sz, nx, ny, nz, cell, slot, counts):
    """Cell id of each particle into ``cell``; ``counts[c] += 1`` (atomic), the old count into ``slot``."""
    for i in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        ix = _axis_cell(pos[i, 0], lox, sx, nx)
        iy = _axis_cell(pos[i, 1], loy, sy, ny)
        iz = _axis_cell(pos[i, 2], loz, sz, nz)
        c = ix + nx * (iy + ny * iz)
        cell[i] = c
        slot[i] = cuda.atomic.add(counts, c, 1)


@cuda.jit
def _scan_tiles(x, out, tile_sums):
    """Exclusive prefix sum of each tile of ``SCAN_TILE`` entries of ``x`` into ``out`` (may be ``x``), the tile's
    total into ``tile_sums[tile]`` (Hillis-Steele scan in shared memory, one block a tile)."""
    s = cuda.shared.array(SCAN_TILE, int64)
    t = cuda.threadIdx.x
    n_tiles = (x.shape[0] + SCAN_TILE - 1) // SCAN_TILE
    for tile in range(cuda.blockIdx.x, n_tiles, cuda.gridDim.x):  # the same count for every thread of a block
        i = tile * SCAN_TILE + t
        v = x[i] if i < x.shape[0] else 0
        s[t] = v
        cuda.syncthreads()
        d = 1
        while d < SCAN_TILE:
            w = s[t - d] if t >= d else 0
            cuda.syncthreads()
            s[t] += w
            cuda.syncthreads()
            d *= 2
        if i < x.shape[0]:
            out[i] = s[t] - v
        if t == SCAN_TILE - 1:
            tile_sums[tile] = s[t]
        cuda.syncthreads()


@cuda.jit
def _add_tile_offsets(out, tile_offsets):
    """``out[i] += tile_offsets[i // SCAN_TILE]``: the tiles' exclusive scans made global."""
    for i in range(cuda.grid(1), out.shape[0], cuda.gridsize(1)):
        out[i] += tile_offsets[i // SCAN_TILE]


@cuda.jit
def _scatter(cell, slot, cell_start, order):
    """``order[cell_start[cell[i]] + slot[i]] = i``."""
    for i in range(cuda.grid(1), cell.shape[0], cuda.gridsize(1)):
        order[cell_start[cell[i]] + slot[i]] = i


@cuda.jit
def _sort_cells(cell_start, n_cells, order):
    """Sort each cell's entries ``order[cell_start[c]:cell_start[c + 1]]`` ascending (insertion sort, one
    thread a cell): the atomic slots made deterministic, the stable order."""
    for c in range(cuda.grid(1), n_cells, cuda.gridsize(1)):
        first = cell_start[c]
        last = cell_start[c + 1]
        for k in range(first + 1, last):
            v = order[k]
            j = k - 1
            while j >= first and order[j] > v:
                order[j + 1] = order[j]
                j -= 1
            order[j + 1] = v


@cuda.jit
def _gather(src, order, dst):
    """``dst[k] = src[order[k]]`` (1-D)."""
    for k in range(cuda.grid(1), dst.shape[0], cuda.gridsize(1)):
        dst[k] = src[order[k]]


@cuda.jit
def _gather_rows(src, order, dst):
    """``dst[k, :] = src[order[k], :]`` (2-D)."""
    for k in range(cuda.grid(1), dst.shape[0], cuda.gridsize(1)):
        b = order[k]
        for j in range(dst.shape[1]):
            dst[k, j] = src[b, j]


@cuda.jit
def _block_max(x, result):
    """``result[0] = max(result[0], max(x))``: a grid-strided share per thread, a tree in shared memory per
    block, one atomic max per block (NaN entries are skipped)."""
    s = cuda.shared.array(BLOCK, float64)
    t = cuda.threadIdx.x
    m = -math.inf
    i = cuda.grid(1)
    stride = cuda.gridsize(1)
    while i < x.shape[0]:
        v = x[i]
        if v > m:
            m = v
        i += stride
    s[t] = m
    cuda.syncthreads()
    step = BLOCK // 2
    while step > 0:
        if t < step and s[t + step] > s[t]:
            s[t] = s[t + step]
        cuda.syncthreads()
        step //= 2
    if t == 0:
        cuda.atomic.max(result, 0, s[0])


# --------------------------------------------------------------------------------------------------
# Host side
# --------------------------------------------------------------------------------------------------
def grid_shape(lo, hi, cell_size: float) -> tuple[tuple[int, int, int], tuple[float, float, float]]:
    """``((nx, ny, nz), (sx, sy, sz))``: ``n_d = max(1, floor((hi_d - lo_d) / (cell_size (1 + CELL_MARGIN))))``
    cells along axis d, each ``s_d = (hi_d - lo_d) / n_d`` wide (at least ``cell_size``; the margin, as on the
    CPU, is far above the rounding of the cell index)."""
    cell_size = float(cell_size)
    if not (math.isfinite(cell_size) and cell_size > 0.0):
        raise InputError(f"cell size must be a positive finite number, got {cell_size}")
    size = cell_size * (1.0 + CELL_MARGIN)
    shape = []
    width = []
    for a, b in zip(lo, hi):
        extent = float(b) - float(a)
        n = max(1, int(math.floor(extent / size)))
        shape.append(n)
        width.append(extent / n)
    return (shape[0], shape[1], shape[2]), (width[0], width[1], width[2])


def _scan_levels(size: int) -> list[int]:
    """Lengths of the tile sums of each level of the scan of ``size`` entries (down to one tile)."""
    levels = []
    while size > 1:
        size = (size + SCAN_TILE - 1) // SCAN_TILE
        levels.append(size)
    return levels or [1]


def max_of(d_x, result=None) -> float:
    """The largest entry of the 1-D float64 device array ``d_x`` (``-inf`` when empty; NaN entries skipped).

    ``result`` is a one-entry float64 device array to reduce into (allocated when not given).
    """
    if result is None:
        result = cuda.device_array(1, dtype=np.float64)
    _fill[1, 1](result, -math.inf)
    n = d_x.shape[0]
    if n > 0:
        _block_max[min(blocks(n), MAX_REDUCE_BLOCKS), BLOCK](d_x, result)
    return float(result.copy_to_host()[0])


class DeviceCells:
    """The particles sorted by cell on the device, over the fixed box ``[lo, hi]`` (see the module docstring).

    After :meth:`sort`: ``cell_start`` (int64, ``n_cells + 1``: the first sorted particle of each cell,
    ``cell_start[n_cells] = N``), ``cell_of`` (int64, N: the cell of each sorted particle), ``dims`` (int64
    device array ``[nx, ny, nz]``) and ``order`` (int64, N: the permutation applied, new index -> old index)
    are device arrays; ``shape`` and ``width`` are the grid's cells per axis and cell widths on the host.
    """

    def __init__(self, n: int, lo, hi):
        self.n = int(n)
        self.lo = tuple(float(v) for v in lo)
        self.hi = tuple(float(v) for v in hi)
        if len(self.lo) != 3 or len(self.hi) != 3:
            raise InputError(f"the grid's box needs three coordinates per corner, got {lo} and {hi}")
        if not all(math.isfinite(a) and math.isfinite(b) and b > a for a, b in zip(self.lo, self.hi)):
            raise InputError(f"the grid's box must be finite and not flat, got {self.lo} to {self.hi}")
        n_alloc = max(self.n, 1)
        self.order = cuda.device_array(n_alloc, dtype=np.int64)[: self.n]
        self.cell_of = cuda.device_array(n_alloc, dtype=np.int64)[: self.n]
        self.dims = cuda.to_device(np.zeros(3, dtype=np.int64))
        self._cell = cuda.device_array(n_alloc, dtype=np.int64)[: self.n]
        self._slot = cuda.device_array(n_alloc, dtype=np.int64)[: self.n]
        self._max = cuda.device_array(1, dtype=np.float64)
        self._scratch: dict = {}
        self._capacity = 0
        self.shape: tuple[int, int, int] = (0, 0, 0)
        self.width: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.cell_start = None

    @property
    def n_cells(self) -> int:
        return self.shape[0] * self.shape[1] * self.shape[2]

    def max_of(self, d_x) -> float:
        """:func:`max_of` with this object's one-entry scratch (no allocation)."""
        return max_of(d_x, self._max)

    def _set_grid(self, cell_size: float) -> None:
        """The grid for ``cell_size``: shape, widths, ``dims`` on the device; buffers grown when needed."""
        shape, self.width = grid_shape(self.lo, self.hi, cell_size)
        if shape != self.shape:
            self.shape = shape
            self.dims.copy_to_device(np.array(shape, dtype=np.int64))
        size = self.n_cells + 1
        if size > self._capacity:
            self._capacity = size
            self._start_buffer = cuda.device_array(size, dtype=np.int64)
            self._count_buffer = cuda.device_array(size, dtype=np.int64)
            self._tile_buffers = [cuda.device_array(m, dtype=np.int64) for m in _scan_levels(size)]
        self.cell_start = self._start_buffer[:size]
        self._counts = self._count_buffer[:size]
        self._tiles = [b[:m] for b, m in zip(self._tile_buffers, _scan_levels(size))]

    def _exclusive_scan(self) -> None:
        """``cell_start`` = exclusive prefix sum of ``_counts`` (tiles, then the tile sums level by level)."""
        data = [self._counts] + self._tiles  # level k's entries; level k + 1 its tile sums
        outs = [self.cell_start] + self._tiles
        top = 0
        while True:  # up: scan each tile of the level, its totals are the next level
            m = data[top].shape[0]
            _scan_tiles[blocks(m, SCAN_TILE), SCAN_TILE](data[top], outs[top], self._tiles[top])
            if m <= SCAN_TILE:  # one tile: this level's scan is complete
                break
            top += 1
        for k in range(top - 1, -1, -1):  # down: each level's scanned tile sums added back to the level below
            _add_tile_offsets[blocks(outs[k].shape[0]), BLOCK](outs[k], self._tiles[k])  # any block size

    def _scratch_like(self, x):
        key = (x.dtype.str, x.shape)
        buf = self._scratch.get(key)
        if buf is None:
            buf = self._scratch[key] = cuda.device_array(x.shape, dtype=x.dtype)
        return buf

    def sort(self, d_pos, cell_size: float, arrays) -> None:
        """Sort the particles by cell (cells at least ``cell_size`` wide), stably, and permute every device
        array of ``arrays`` (first dimension N, 1-D or 2-D; ``d_pos`` among them) in place."""
        if d_pos.shape[0] != self.n:
            raise InputError(f"the positions have {d_pos.shape[0]} rows, the cells were made for {self.n}")
        self._set_grid(cell_size)
        n, (nx, ny, nz), (sx, sy, sz) = self.n, self.shape, self.width
        _fill[blocks(self._counts.shape[0]), BLOCK](self._counts, 0)
        if n == 0:
            _fill[blocks(self.cell_start.shape[0]), BLOCK](self.cell_start, 0)
            return
        _bin[blocks(n), BLOCK](d_pos, self.lo[0], self.lo[1], self.lo[2], sx, sy, sz, nx, ny, nz,
                               self._cell, self._slot, self._counts)
        self._exclusive_scan()
        _scatter[blocks(n), BLOCK](self._cell, self._slot, self.cell_start, self.order)
        _sort_cells[blocks(self.n_cells), BLOCK](self.cell_start, self.n_cells, self.order)
        _gather[blocks(n), BLOCK](self._cell, self.order, self.cell_of)
        for x in arrays:
            if x.shape[0] != n:
                raise InputError(f"an array to sort has {x.shape[0]} rows, not {n}")
            tmp = self._scratch_like(x)
            if x.ndim == 1:
                _gather[blocks(n), BLOCK](x, self.order, tmp)
            else:
                _gather_rows[blocks(n), BLOCK](x, self.order, tmp)
            x.copy_to_device(tmp)
