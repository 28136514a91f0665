"""The cell grid of the neighbour search: the particles' bounding box, a grid of cells at least the list
radius wide over it, and the particles sorted by cell (:func:`cell_order`: the solver re-sorts its arrays
with it, so that particles close in space are close in memory). Steps 1-3 of the algorithm in
:mod:`rbcsph.solver.neighbours`, which builds the neighbour list on this grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rbcsph.errors import InputError
from rbcsph.jit import njit, pnjit, prange

__all__ = ["CellGrid", "cell_grid", "cell_order", "CELL_MARGIN", "EXTRA_CELLS", "MAX_AXIS_CELLS", "MAX_PARTICLES"]

#: Relative margin added to the cell size, far above the rounding error of the cell index
#: (about ``3e-16`` times the number of cells along an axis, at most MAX_AXIS_CELLS).
CELL_MARGIN = 1e-8
#: The grid never has more than ``N + EXTRA_CELLS`` cells (memory bound for sparse particles).
EXTRA_CELLS = 1024
#: At most this many cells along one axis (keeps the cell-index rounding error far below CELL_MARGIN).
MAX_AXIS_CELLS = 2**24
#: Largest number of particles (indices are int32).
MAX_PARTICLES = 2**31 - 1


@pnjit
def _bounding_box(pos, lo, hi):
    """Per-axis min and max of ``pos`` into ``lo``, ``hi``; return False if a coordinate is not finite."""
    n = pos.shape[0]
    n_bad = 0
    for d in range(3):
        mn = np.inf
        mx = -np.inf
        for i in prange(n):
            v = pos[i, d]
            mn = min(mn, v)
            mx = max(mx, v)
            if not np.isfinite(v):
                n_bad += 1
        lo[d] = mn
        hi[d] = mx
    return n_bad == 0


@pnjit
def _cell_ids(pos, lo, inv_size, nx, ny, nz, cell):
    """Linear cell index ``(ix * ny + iy) * nz + iz`` of each particle, ``i_d = floor((x_d - lo_d) / s)``."""
    for i in prange(pos.shape[0]):
        ix = min(max(int((pos[i, 0] - lo[0]) * inv_size), 0), nx - 1)  # clamped, for safety
        iy = min(max(int((pos[i, 1] - lo[1]) * inv_size), 0), ny - 1)
        iz = min(max(int((pos[i, 2] - lo[2]) * inv_size), 0), nz - 1)
        cell[i] = (ix * ny + iy) * nz + iz


@njit
def _counting_sort(cell, n_cells, cell_start, order, slot_order):
    """Stable counting sort of the particles by ``cell``: fills ``order`` and ``cell_start`` (size n_cells+1).

    Serial (O(N + n_cells)) so that ties keep index order whatever the thread count. With ``slot_order``
    the array ``cell`` is then overwritten in sorted order (``cell[k]`` = cell of slot ``k``), so that the
    search passes read it sequentially.
    """
    n = cell.shape[0]
    for c in range(n_cells + 1):
        cell_start[c] = 0
    for i in range(n):
        cell_start[cell[i] + 1] += 1
    for c in range(n_cells):
        cell_start[c + 1] += cell_start[c]
    # place particles; cell_start[c] advances to the end of cell c ...
    for i in range(n):
        c = cell[i]
        order[cell_start[c]] = i
        cell_start[c] += 1
    # ... so shift it back by one cell to get the starts again
    for c in range(n_cells, 0, -1):
        cell_start[c] = cell_start[c - 1]
    cell_start[0] = 0
    if slot_order:  # overwrite the cell indices with those of the sorted slots: cell[k] = cell of order[k]
        for c in range(n_cells):
            for k in range(cell_start[c], cell_start[c + 1]):
                cell[k] = c


def _as_positions(pos) -> np.ndarray:
    """``pos`` as a C-contiguous ``(N, 3)`` float64 array (no copy when it already is one)."""
    arr = np.ascontiguousarray(pos, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InputError(f"positions must have shape (N, 3), got {arr.shape}")
    if arr.shape[0] > MAX_PARTICLES:
        raise InputError(f"at most {MAX_PARTICLES} particles are supported, got {arr.shape[0]}")
    return arr


def _check_length(value, name: str) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0.0):
        raise InputError(f"{name} must be a positive finite number, got {value}")
    return value


@dataclass(frozen=True)
class CellGrid:
    """A cell grid over a bounding box: cell ``(ix, iy, iz)`` covers ``origin + s * [i, i + 1)`` per axis.

    ``shape = (nx, ny, nz)``; the linear cell index is ``(ix * ny + iy) * nz + iz``; ``cell_size`` is the
    actual cell size ``s`` (at least the requested size).
    """

    origin: np.ndarray
    cell_size: float
    shape: tuple[int, int, int]

    @property
    def n_cells(self) -> int:
        return self.shape[0] * self.shape[1] * self.shape[2]

    def cell_index(self, pos, out: np.ndarray | None = None) -> np.ndarray:
        """Linear cell index (int32) of each particle of ``pos`` (which must lie in the grid's box)."""
        pos = _as_positions(pos)
        if out is None:
            out = np.empty(pos.shape[0], dtype=np.int32)
        nx, ny, nz = self.shape
        _cell_ids(pos, self.origin, 1.0 / self.cell_size, nx, ny, nz, out)
        return out


def cell_grid(pos, cell_size: float) -> CellGrid:
    """The grid used for ``pos``: bounding box of the particles, cells of size ``>= cell_size``.

    The size is ``cell_size * (1 + CELL_MARGIN)``, enlarged until the grid has at most
    ``N + EXTRA_CELLS`` cells. ``N = 0`` gives a single cell at the origin.
    """
    pos = _as_positions(pos)
    cell_size = _check_length(cell_size, "cell size")
    n = pos.shape[0]
    lo = np.zeros(3)
    hi = np.zeros(3)
    if n > 0 and not _bounding_box(pos, lo, hi):
        raise InputError("positions contain a NaN or an infinite coordinate")
    extent = hi - lo
    if not np.all(np.isfinite(extent)):
        raise InputError(f"the particles span too large a box ({lo} to {hi})")
    size = cell_size * (1.0 + CELL_MARGIN)
    max_cells = min(n + EXTRA_CELLS, 2**31 - 1)  # cell indices are int32
    while True:
        ncell = np.floor(extent / size) + 1.0  # float: no overflow for far-flung particles
        total = float(np.prod(ncell))
        if total <= max_cells and ncell.max() <= MAX_AXIS_CELLS:
            break
        size *= max(1.01, (total / max_cells) ** (1.0 / 3.0), ncell.max() / MAX_AXIS_CELLS)
    shape = (int(ncell[0]), int(ncell[1]), int(ncell[2]))
    return CellGrid(origin=lo, cell_size=float(size), shape=shape)


def cell_order(pos, cell_size: float) -> np.ndarray:
    """Permutation (int64) that sorts the particles by linear cell index, ties in index order (stable).

    Apply it to every per-particle array (``pos = pos[perm]``, ``vel = vel[perm]``, ...) so that particles
    close in space are close in memory; with ``cell_size`` equal to the list radius the next build then
    finds its rows already sorted. Call :meth:`VerletList.invalidate` after permuting.
    """
    pos = _as_positions(pos)
    grid = cell_grid(pos, cell_size)
    cell = grid.cell_index(pos)
    order = np.empty(pos.shape[0], dtype=np.int64)
    cell_start = np.empty(grid.n_cells + 1, dtype=np.int64)
    _counting_sort(cell, grid.n_cells, cell_start, order, False)
    return order


# --------------------------------------------------------------------------------------------------
# The neighbours of a particle as spans of a sorted array: one source for the CPU's list and the GPU's cells
# --------------------------------------------------------------------------------------------------
#: Spans of the neighbours of a particle: a neighbour list has one (its CSR row), a cell grid nine (the rows
#: of three cells along x, ``cell_x - 1 .. cell_x + 1``, contiguous when the particles are sorted by cell id).
LISTED_SPANS = 1
CELL_SPANS = 9


@njit(inline="always")
def neighbour_span(a, r, offsets, cell_start, cell_of, dims):
    """Span ``r`` of the neighbours of particle ``a``, ``(lo, hi)``: the candidates ``b`` are entries
    ``lo <= k < hi`` (``b = indices[k]`` for a list, ``b = k`` for cells). With a neighbour list (``dims``
    empty) span 0 is the CSR row ``offsets[a] .. offsets[a + 1]``. With the particles sorted by cell id
    ``c = ix + nx (iy + ny iz)`` (``dims = [nx, ny, nz]``, ``cell_of[a]`` the cell of ``a``, ``cell_start[c]``
    the first particle of cell c, ``cell_start[nx ny nz]`` = N), span ``r`` in 0..8 is the row of cells
    ``ix - 1 .. ix + 1`` at ``iy + r % 3 - 1``, ``iz + r // 3 - 1`` (empty outside the grid): with cells at least
    the support wide, the nine spans hold every neighbour of ``a``. Pure integer work, for both targets."""
    if dims.shape[0] == 0:
        return offsets[a], offsets[a + 1]
    nx = dims[0]
    ny = dims[1]
    nz = dims[2]
    c = cell_of[a]
    ix = c % nx
    iy = (c // nx) % ny
    iz = c // (nx * ny)
    jy = iy + r % 3 - 1
    jz = iz + r // 3 - 1
    if jy < 0 or jy >= ny or jz < 0 or jz >= nz:
        return 0, 0
    row = nx * (jy + ny * jz)
    return cell_start[row + max(ix - 1, 0)], cell_start[row + min(ix + 1, nx - 1) + 1]
