"""Neighbour search: a cell-linked list, particles sorted by cell, a CSR neighbour list with a skin.

What
----
For particles at positions ``pos`` (``(N, 3)`` float64) and a radius ``r``, the neighbour list holds, for
every particle ``a``, all particles ``b != a`` with

.. math:: |x_a - x_b|^2 < r^2

(strict ``<`` on squared distances computed in float64, so no square root is taken and a pair exactly at
distance ``r`` is *not* a neighbour), or, with a radius per particle (see *Per-particle reach* below),
:math:`|x_a - x_b|^2 < (r_a + r_b)^2`. It is stored in CSR form: the neighbours of ``a`` are
``indices[offsets[a]:offsets[a + 1]]``, sorted by ``b`` ascending.

Algorithm (one build; steps 1-3, the cell grid and the sort by cell, are in :mod:`rbcsph.solver.cells`)
----------------------------------------------------------------------------------------------------
1. *Bounding box* of the particles (a parallel min/max reduction), computed at every build, so particles
   may be anywhere (negative coordinates too) and the grid follows them.
2. *Cell grid* over the box, cell size ``s = r (1 + 1e-8) >= r``. The margin exceeds the rounding error of
   the cell index ``floor((x - lo) / s)`` (about ``3e-16`` times the number of cells along an axis, kept
   below ``2**24``), so two particles that pass the distance test are never two cells apart. ``s`` is
   enlarged if the grid would have more than ``N + 1024`` cells (sparse or far-flung particles), which
   bounds its memory. Cell ``(ix, iy, iz)`` has the linear index ``(ix * ny + iy) * nz + iz``.
3. *Counting sort* of the particles by linear cell index (serial, O(N + cells), stable: ties keep index
   order). It gives ``order`` (particle indices sorted by cell: slot ``k`` holds particle ``order[k]``),
   ``cell_start`` (cell ``c`` holds the slots ``cell_start[c]:cell_start[c + 1]``) and a copy of the
   positions in slot order as three contiguous coordinate arrays.
4. *Count pass* (``prange`` over slots): for particle ``a`` in cell ``(ix, iy, iz)``, scan the 3 x 3
   columns ``(ix + dx, iy + dy)``; in a column the cells ``iz - 1 .. iz + 1`` have consecutive linear
   indices, hence form one contiguous range of slots (about 60 candidates here), which the loop reads
   linearly and Numba vectorises. Count the candidates with ``d^2 < (r_a + r_b)^2``.
5. *Prefix sum* of the counts into ``offsets``.
6. *Fill pass* (``prange`` over slots): the same scan, testing candidates 64 at a time into a bit mask
   (vectorised like the count), then writing the set bits' particles into row ``a`` (so a rejected
   candidate costs no branch).
7. *Row sort* (``prange`` over rows): the 9 ranges are visited in increasing linear cell index and each
   cell lists its particles in increasing index, so every row comes out sorted when the particle indices
   are in cell order, which is what :func:`cell_order` gives the solver. Each row is checked (one
   vectorised pass) and, if needed, sorted in place: insertion sort, quicksort for badly shuffled rows.

Determinism
-----------
Every parallel loop is gather-style: iteration ``a`` writes only ``offsets[a + 1]`` (count pass) or row
``a`` of ``indices`` (fill and sort). The set of neighbours of ``a`` is a pure function of the positions
(the squared-distance test is exact float64 arithmetic, the same whichever thread runs it), and the row is
sorted by ``b``, so the arrays are bit-for-bit independent of the number of threads and of the grid. The
reductions (bounding box, displacement check) are min/max/integer counts, which are exact in any order.

Per-particle reach
------------------
With a variable smoothing length each pair has its own cutoff, :math:`\\kappa h_{ab} = \\kappa (h_a + h_b)/2`.
A uniform list radius (:math:`\\kappa \\max h`) would carry every pair the largest ``h`` could need: late in
the dam break ``h`` spans 1.0-1.4 spacings and 42 % of such a list lay outside the support (each costing a
distance test and, being random, a mispredicted branch). So the search takes a *reach* per particle and
lists the pairs with :math:`|x_a - x_b| < r_a + r_b`; ``r = \\kappa h / 2`` gives exactly the support pairs,
and a uniform cutoff ``c`` is the reach ``c / 2`` (halving and doubling are exact in binary floating point,
so the uniform test is still exactly ``d^2 < c^2``). The cells are as large as the largest pair radius,
``2 max(r)``.

Verlet skin
-----------
:class:`VerletList` builds the list with the reach ``R_a = r_a + s_a / 2``, ``s_a`` the skin of particle
``a`` (uniform by default; :func:`speed_skin` makes it wider for fast particles), and reuses it while it
is provably complete. A pair missing from the list had, at the build, distance
``d0 >= R_a^0 + R_b^0 = r_a^0 + r_b^0 + (s_a + s_b) / 2``; now ``d >= d0 - |dx_a| - |dx_b|``, so it is still
not needed (``d >= r_a + r_b``) while, for every particle,

.. math:: |\\Delta x_a| + (r_a - r_a^0) \\le s_a / 2 .

With an unchanged reach and a uniform skin this is the classic "no particle has moved half the skin"; a
slowly growing smoothing length eats into the skin of its own particle instead of forcing a rebuild, and a
shrinking one gives some back. The check is one parallel pass over the particles, without allocation,
against copies of the positions, reaches and skins kept at the build. The list may hold pairs farther
apart than the cutoff (up to ``R_a + R_b``): the solver's kernels must return zero beyond their support,
as SPH kernels do. Which pairs beyond the cutoff are listed, and when the list is rebuilt, never changes a
result (rows are sorted by index whatever the list radius).

Memory (bytes per particle, ``k`` = neighbours per particle within ``R``)
-------------------------------------------------------------------------
- neighbour list: ``4 k`` (int32 ``indices``; up to 25 % spare capacity after growth) + 8 (``offsets``);
- build workspace: 24 (positions in slot order) + 8 (``order``) + 4 (cell index) + at most 8
  (``cell_start``: at most ``N + 1024`` cells);
- per-particle reach: + 8 (in slot order) + 24 (:class:`VerletList`: reach at the build, with and without
  the skin, and the half skin);
- :class:`VerletList`: + 24 (positions at the build).

On a lattice of spacing 1 with ``R = 2.6 + 0.2`` an interior particle has ``k = 80`` (78 on average over
a 100^3 block): about 390 B/particle, 470 B/particle with the spare capacity. Buffers are reused across
builds and grow by 25 % when too small; they never shrink. Indices are int32, so ``N < 2**31``.
"""

from __future__ import annotations

import math

import numpy as np

from rbcsph.errors import InputError
from rbcsph.jit import njit, pnjit, prange
from rbcsph.solver.cells import (CellGrid, _as_positions, _check_length, _counting_sort, cell_grid,
                                 cell_order)

__all__ = [
    "CellGrid",
    "NeighbourBuffers",
    "VerletList",
    "build_neighbour_list",
    "cell_grid",
    "cell_order",
]

#: Spare capacity factor when a buffer must grow.
GROWTH = 1.25
#: Below this number of particles the Verlet check runs on one thread (a pass costs less than a wake-up).
SERIAL_CHECK_BELOW = 100_000


# ----------------------------------------------------------------------------------------------------
# Numba kernels
# ----------------------------------------------------------------------------------------------------
@pnjit
def _gather_sorted(pos, reach, order, sx, sy, sz, sr):
    """Positions and reaches in cell order, one contiguous array per axis: ``sx[k] = pos[order[k], 0]``,
    ``sr[k] = reach[order[k]]`` etc."""
    for k in prange(order.shape[0]):
        i = order[k]
        sx[k] = pos[i, 0]
        sy[k] = pos[i, 1]
        sz[k] = pos[i, 2]
        sr[k] = reach[i]


@pnjit
def _count_pass(sx, sy, sz, sr, order, cell, cell_start, nx, ny, nz, offsets):
    """``offsets[a + 1]`` = number of ``b != a`` with ``|x_a - x_b|^2 < (r_a + r_b)^2`` (``r`` the reach,
    ``sr`` in slot order; scan of the 27 cells).

    The candidates of one column ``(jx, jy, iz - 1 .. iz + 1)`` are one contiguous slice of the sorted
    coordinates; the loop over a slice (indexed from 0, so Numba needs no negative-index wrap) vectorises.
    """
    n = order.shape[0]
    nyz = ny * nz
    for k in prange(n):
        a = order[k]
        c = cell[k]
        ix = c // nyz
        iy = (c // nz) % ny
        iz = c % nz
        z0 = max(iz - 1, 0)
        z1 = min(iz + 1, nz - 1)
        xa = sx[k]
        ya = sy[k]
        za = sz[k]
        ra = sr[k]
        count = 0
        for jx in range(max(ix - 1, 0), min(ix + 2, nx)):
            for jy in range(max(iy - 1, 0), min(iy + 2, ny)):
                col = (jx * ny + jy) * nz
                j0 = cell_start[col + z0]
                j1 = cell_start[col + z1 + 1]
                xs = sx[j0:j1]
                ys = sy[j0:j1]
                zs = sz[j0:j1]
                rs = sr[j0:j1]
                for t in range(xs.shape[0]):
                    dx = xs[t] - xa
                    dy = ys[t] - ya
                    dz = zs[t] - za
                    rab = ra + rs[t]
                    count += dx * dx + dy * dy + dz * dz < rab * rab
        offsets[a + 1] = count - 1  # the particle itself (d = 0) was counted


@njit
def _prefix_sum(offsets):
    """In place: ``offsets[0] = 0`` and ``offsets[a + 1] += offsets[a]``; return the total."""
    offsets[0] = 0
    for a in range(offsets.shape[0] - 1):
        offsets[a + 1] += offsets[a]
    return offsets[offsets.shape[0] - 1]


def _de_bruijn_table(constant: int) -> np.ndarray:
    """Table ``T`` with ``T[(2**i * constant mod 2**64) >> 58] = i``: the index of an isolated bit."""
    table = np.full(64, -1, dtype=np.int64)
    for i in range(64):
        table[(((1 << i) * constant) & (2**64 - 1)) >> 58] = i
    assert np.all(table >= 0)
    return table


_DE_BRUIJN = 0x022FDD63CC95386D
_BIT_INDEX = _de_bruijn_table(_DE_BRUIJN)
_DE_BRUIJN_U64 = np.uint64(_DE_BRUIJN)


@njit
def _sort_row(row):
    """Sort ``row`` in place: nothing if sorted (a vectorised check), insertion sort if nearly sorted,
    quicksort if badly shuffled."""
    m = row.shape[0]
    if m < 2:
        return
    later = row[1:]
    earlier = row[: m - 1]
    descents = 0
    for i in range(m - 1):
        descents += later[i] < earlier[i]
    if descents == 0:
        return
    moves = 0
    budget = 32 * m  # Numba's quicksort costs ~25 ns per element on rows of ~100: insertion is cheaper
    for i in range(1, m):
        v = row[i]
        j = i - 1
        while j >= 0 and row[j] > v:
            row[j + 1] = row[j]
            j -= 1
        row[j + 1] = v
        moves += i - 1 - j
        if moves > budget:
            row.sort()
            return


@pnjit
def _fill_pass(sx, sy, sz, sr, order, cell, cell_start, nx, ny, nz, offsets, indices):
    """Write the neighbours of each ``a`` into ``indices[offsets[a]:offsets[a + 1]]``, in the order the cells
    are scanned (sorted by index only when the particles are in cell order; :func:`_sort_rows` sorts them
    afterwards).

    Candidates are tested 64 at a time into a bit mask (a vectorised loop, the same float64 test as the
    count pass), then the set bits are extracted with a de Bruijn multiply: the work per rejected
    candidate stays branch-free. Returns the number of rows whose length disagrees with the count pass
    (always 0; checked so that a bug can never write into another row).
    """
    n = order.shape[0]
    nyz = ny * nz
    one = np.uint64(1)
    shift = np.uint64(58)
    n_bad = 0
    for k in prange(n):
        a = order[k]
        c = cell[k]
        ix = c // nyz
        iy = (c // nz) % ny
        iz = c % nz
        z0 = max(iz - 1, 0)
        z1 = min(iz + 1, nz - 1)
        xa = sx[k]
        ya = sy[k]
        za = sz[k]
        ra = sr[k]
        start = offsets[a]
        end = offsets[a + 1]
        p = start
        for jx in range(max(ix - 1, 0), min(ix + 2, nx)):
            for jy in range(max(iy - 1, 0), min(iy + 2, ny)):
                col = (jx * ny + jy) * nz
                j0 = cell_start[col + z0]
                j1 = cell_start[col + z1 + 1]
                for base in range(j0, j1, 64):
                    e = min(base + 64, j1)
                    xs = sx[base:e]
                    ys = sy[base:e]
                    zs = sz[base:e]
                    rs = sr[base:e]
                    bits = np.uint64(0)
                    for t in range(xs.shape[0]):
                        dx = xs[t] - xa
                        dy = ys[t] - ya
                        dz = zs[t] - za
                        rab = ra + rs[t]
                        bits |= np.uint64(dx * dx + dy * dy + dz * dz < rab * rab) << np.uint64(t)
                    if base <= k < e:
                        bits &= ~(one << np.uint64(k - base))  # not a neighbour of itself
                    while bits != 0:
                        low = bits & (~bits + one)
                        if p < end:
                            indices[p] = order[base + _BIT_INDEX[(low * _DE_BRUIJN_U64) >> shift]]
                        p += 1
                        bits ^= low
        if p != end:
            n_bad += 1
    return n_bad


@pnjit
def _sort_rows(offsets, indices):
    """Sort every row of the CSR list in place (rows are usually sorted already: then one cheap check)."""
    for a in prange(offsets.shape[0] - 1):
        _sort_row(indices[offsets[a] : offsets[a + 1]])


@njit
def _moved_in(pos, pos0, reach, reach0, half_skin, start, stop):
    """Number of particles ``i`` in ``start:stop`` that used up their share of the skin:
    ``|x_i - x0_i| > skin_i/2 - (reach_i - reach0_i)`` (or a value not finite)."""
    x = pos[start:stop]  # slices indexed from 0: no negative-index wrap, so the loop vectorises
    x0 = pos0[start:stop]
    r = reach[start:stop]
    r0 = reach0[start:stop]
    hs = half_skin[start:stop]
    n_moved = 0
    for i in range(x.shape[0]):
        dx = x[i, 0] - x0[i, 0]
        dy = x[i, 1] - x0[i, 1]
        dz = x[i, 2] - x0[i, 2]
        lim = hs[i] - (r[i] - r0[i])
        n_moved += not (lim >= 0.0 and dx * dx + dy * dy + dz * dz <= lim * lim)
    return n_moved


@pnjit
def _count_moved(pos, pos0, reach, reach0, half_skin, n_chunks):
    """:func:`_moved_in` over all particles, in ``n_chunks`` parallel chunks (an exact integer sum)."""
    n = pos.shape[0]
    n_moved = 0
    for c in prange(n_chunks):
        n_moved += _moved_in(pos, pos0, reach, reach0, half_skin, c * n // n_chunks, (c + 1) * n // n_chunks)
    return n_moved


@pnjit
def speed_skin(vel, dt, lookahead, skin_min, skin_max, out):
    """Per-particle skin that lasts about ``lookahead`` steps at the particle's present speed:
    ``clamp(2 lookahead |v| dt, skin_min, skin_max)`` into ``out`` (a particle may use half of its
    skin before the list must be rebuilt)."""
    scale = 2.0 * lookahead * dt
    for i in prange(vel.shape[0]):
        speed = math.sqrt(vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1] + vel[i, 2] * vel[i, 2])
        out[i] = min(max(scale * speed, skin_min), skin_max)


# ----------------------------------------------------------------------------------------------------
# Python orchestration
# ----------------------------------------------------------------------------------------------------
def _grown(buf: np.ndarray, n: int) -> np.ndarray:
    """``buf`` if it holds at least ``n`` entries (along axis -1), else a new buffer with 25 % spare."""
    if buf.shape[-1] >= n:
        return buf
    new_n = max(n, int(GROWTH * n))
    return np.empty(buf.shape[:-1] + (new_n,), dtype=buf.dtype)


class NeighbourBuffers:
    """Reusable arrays for :func:`build_neighbour_list` (grown by 25 % when too small, never shrunk).

    The ``offsets`` and ``indices`` returned by a build are views of these buffers: they stay valid
    until the next build that uses the same buffers.
    """

    def __init__(self) -> None:
        self.cell = np.empty(0, dtype=np.int32)
        self.order = np.empty(0, dtype=np.int64)
        self.spos = np.empty((4, 0), dtype=np.float64)  # x, y, z and reach in slot order
        self.cell_start = np.empty(0, dtype=np.int64)
        self.offsets = np.empty(1, dtype=np.int64)
        self.indices = np.empty(0, dtype=np.int32)
        self.uniform = np.empty(0, dtype=np.float64)  # the reach cutoff / 2 of a uniform-cutoff build

    @property
    def nbytes(self) -> int:
        """Bytes held by all buffers."""
        return sum(
            a.nbytes for a in (self.cell, self.order, self.spos, self.cell_start, self.offsets, self.indices,
                               self.uniform)
        )


def build_neighbour_list(
    pos, cutoff: float | None, buffers: NeighbourBuffers | None = None, reach=None
) -> tuple[np.ndarray, np.ndarray]:
    """CSR neighbour list: ``offsets`` (int64, N + 1) and ``indices`` (int32, M).

    Row ``a`` (``indices[offsets[a]:offsets[a + 1]]``) holds every ``b != a`` with
    ``|x_a - x_b|^2 < cutoff^2``, sorted ascending; or, with a per-particle ``reach`` (``(N,)``, positive;
    ``cutoff`` then None), every ``b`` with ``|x_a - x_b|^2 < (reach_a + reach_b)^2`` (SPH with a variable
    smoothing length: ``reach = support h / 2`` gives the pairs within ``support (h_a + h_b) / 2``).
    A uniform cutoff is the reach ``cutoff / 2`` (exactly: halving is exact). With ``buffers`` the
    arrays are views of reused storage (valid until the next build with the same buffers); without, fresh
    arrays are returned.
    """
    pos = _as_positions(pos)
    n = pos.shape[0]
    if reach is None:
        cutoff = _check_length(cutoff, "cutoff")
    else:
        if cutoff is not None:
            raise InputError("give either a cutoff or a per-particle reach, not both")
        reach = np.ascontiguousarray(reach, dtype=np.float64)
        if reach.shape != (n,):
            raise InputError(f"reach must have shape ({n},), got {reach.shape}")
        cutoff = _check_length(2.0 * float(reach.max()) if n else 1.0, "twice the largest reach")
        if not float(reach.min() if n else 1.0) > 0.0:
            raise InputError(f"every reach must be positive, got a smallest of {float(reach.min())}")
    buf = NeighbourBuffers() if buffers is None else buffers
    buf.offsets = _grown(buf.offsets, n + 1)
    offsets = buf.offsets[: n + 1]
    offsets[0] = 0
    if n <= 1:
        offsets[:] = 0
        return offsets, buf.indices[:0]

    grid = cell_grid(pos, cutoff)
    nx, ny, nz = grid.shape
    buf.cell = _grown(buf.cell, n)
    buf.order = _grown(buf.order, n)
    buf.spos = _grown(buf.spos, n)
    buf.cell_start = _grown(buf.cell_start, grid.n_cells + 1)
    cell = grid.cell_index(pos, out=buf.cell[:n])
    order = buf.order[:n]
    cell_start = buf.cell_start[: grid.n_cells + 1]
    sx, sy, sz, sr = buf.spos[0, :n], buf.spos[1, :n], buf.spos[2, :n], buf.spos[3, :n]
    _counting_sort(cell, grid.n_cells, cell_start, order, True)
    if reach is None:
        buf.uniform = _grown(buf.uniform, n)
        reach = buf.uniform[:n]
        reach.fill(0.5 * cutoff)
    _gather_sorted(pos, reach, order, sx, sy, sz, sr)

    # the count pass relies on d = 0 < r_a + r_a for the particle itself
    if not (2.0 * float(reach.min())) ** 2 > 0.0:
        raise InputError(f"cutoff {cutoff} is too small (its square underflows)")
    _count_pass(sx, sy, sz, sr, order, cell, cell_start, nx, ny, nz, offsets)
    m = int(_prefix_sum(offsets))
    buf.indices = _grown(buf.indices, m)
    indices = buf.indices[:m]
    with np.errstate(over="ignore"):  # only matters under NUMBA_DISABLE_JIT: the uint64 product wraps
        n_bad = _fill_pass(sx, sy, sz, sr, order, cell, cell_start, nx, ny, nz, offsets, indices)
    if n_bad:
        raise RuntimeError(f"neighbour search: count and fill passes disagree on {n_bad} rows (a bug)")
    _sort_rows(offsets, indices)
    return offsets, indices


class VerletList:
    """A neighbour list with a skin, rebuilt only when it may have become incomplete.

    ``update(pos, cutoff)`` guarantees that afterwards ``indices[offsets[a]:offsets[a + 1]]`` contains
    every ``b != a`` with ``|x_a - x_b| < cutoff`` (plus some pairs up to ``cutoff + skin``);
    ``update(pos, reach=r)`` every ``b`` with ``|x_a - x_b| < r_a + r_b`` (SPH with a variable smoothing
    length: ``r = support h / 2``; a uniform cutoff is ``r = cutoff / 2``). It builds with the reach
    ``r + skin / 2`` and rebuilds on the first call, after :meth:`invalidate`, when the number of particles
    changed, or when some particle ``a`` has moved more than ``skin / 2 - (r_a - r_a^{build})`` since the
    last build (``skin / 2`` for an unchanged reach); see the module docstring for the proof.

    It never reorders particles: the solver may call :func:`cell_order` (with ``cell_size`` the largest
    pair radius, ``2 max(r) + skin``), permute its arrays, then call :meth:`invalidate`, so that the next
    build finds the particles in its own cell order (``rbcsph.solver.search.refresh_neighbours`` does this every
    ``REORDER_EVERY`` steps).

    Attributes: ``offsets`` (int64, N + 1), ``indices`` (int32), ``radius`` (largest pair radius of the
    last build), ``cutoff`` (largest pair cutoff of the last build), ``n_builds``, ``n_updates`` (calls to
    ``update``).
    """

    def __init__(self, skin: float) -> None:
        skin = float(skin)
        if not (np.isfinite(skin) and skin >= 0.0):
            raise InputError(f"skin must be a non-negative finite number, got {skin}")
        self.skin = skin
        self.buffers = NeighbourBuffers()
        self.offsets = np.zeros(1, dtype=np.int64)
        self.indices = np.empty(0, dtype=np.int32)
        self.radius = 0.0
        self.cutoff = 0.0
        self.n_builds = 0
        self.n_updates = 0
        self._pos0 = np.empty((0, 3), dtype=np.float64)
        self._reach0 = np.empty(0, dtype=np.float64)   # reach at the build (without the skin)
        self._reach_build = np.empty(0, dtype=np.float64)  # reach + skin / 2, as built
        self._half_skin = np.empty(0, dtype=np.float64)  # skin / 2 of each particle, as built
        self._uniform = np.empty(0, dtype=np.float64)  # cutoff / 2 for the uniform-cutoff calls
        self._valid = False

    def invalidate(self) -> None:
        """Force a rebuild at the next :meth:`update` (call it after permuting the particles)."""
        self._valid = False

    def _reach(self, n: int, cutoff, reach) -> np.ndarray:
        """The per-particle reach of an update: ``reach`` as given, or ``cutoff / 2`` (a reused buffer)."""
        if reach is not None:
            if cutoff is not None:
                raise InputError("give either a cutoff or a per-particle reach, not both")
            reach = np.ascontiguousarray(reach, dtype=np.float64)
            if reach.shape != (n,):
                raise InputError(f"reach must have shape ({n},), got {reach.shape}")
            return reach
        cutoff = _check_length(cutoff, "cutoff")
        if self._uniform.shape != (n,):
            self._uniform = np.empty(n)
        self._uniform.fill(0.5 * cutoff)
        return self._uniform

    def needs_rebuild(self, pos, cutoff: float | None = None, reach=None) -> bool:
        """Whether the current list may miss a pair closer than the cutoff (or the sum of the reaches):
        one pass, no allocation."""
        pos = _as_positions(pos)
        if not self._valid or pos.shape != self._pos0.shape:
            return True
        reach = self._reach(pos.shape[0], cutoff, reach)
        n = pos.shape[0]
        half = self._half_skin
        if n < SERIAL_CHECK_BELOW:  # cheaper than waking the threads
            return _moved_in(pos, self._pos0, reach, self._reach0, half, 0, n) > 0
        return _count_moved(pos, self._pos0, reach, self._reach0, half, 64) > 0

    def update(self, pos, cutoff: float | None = None, reach=None, skin=None) -> bool:
        """Make the list valid for ``pos`` and ``cutoff`` (or ``reach``); return True if it was rebuilt.

        ``skin``: a skin per particle (``(N,)``, each at least the list's ``skin``) for this build, e.g.
        larger for fast particles (:func:`speed_skin`), so that a few fast ones do not force a rebuild
        every few steps; default: the uniform ``skin``. It is used only if this call builds.
        """
        self.n_updates += 1
        pos = _as_positions(pos)
        n = pos.shape[0]
        reach = self._reach(n, cutoff, reach)
        if n and not float(reach.min()) > 0.0:
            raise InputError(f"every reach must be positive, got a smallest of {float(reach.min())}")
        if not self.needs_rebuild(pos, reach=reach):
            return False
        if self._pos0.shape != pos.shape:
            self._pos0 = np.empty_like(pos)
            self._reach0 = np.empty(n)
            self._reach_build = np.empty(n)
            self._half_skin = np.empty(n)
        if skin is None:
            self._half_skin.fill(0.5 * self.skin)
        else:
            skin = np.asarray(skin, dtype=np.float64)
            if skin.shape != (n,):
                raise InputError(f"skin must have shape ({n},), got {skin.shape}")
            if n and not float(skin.min()) >= self.skin:
                raise InputError(f"every particle's skin must be at least {self.skin}, got {float(skin.min())}")
            np.multiply(skin, 0.5, out=self._half_skin)
        np.add(reach, self._half_skin, out=self._reach_build)
        self.offsets, self.indices = build_neighbour_list(pos, None, self.buffers, reach=self._reach_build)
        np.copyto(self._pos0, pos)
        np.copyto(self._reach0, reach)
        self.radius = 2.0 * float(self._reach_build.max()) if n else 0.0
        self.cutoff = 2.0 * float(reach.max()) if n else 0.0
        self.n_builds += 1
        self._valid = True
        return True

    @property
    def nbytes(self) -> int:
        """Bytes held (neighbour list, build workspace, positions and reaches at the build)."""
        return (self.buffers.nbytes + self._pos0.nbytes + self._reach0.nbytes + self._reach_build.nbytes
                + self._half_skin.nbytes + self._uniform.nbytes)
