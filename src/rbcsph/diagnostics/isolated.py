"""Isolated particles: the share of the particles with fewer than :data:`FEWER_THAN` = 5 others closer than
:data:`WITHIN` = 2.4 initial spacings dx,

    share = #{a : #{b != a : |x_a - x_b| < 2.4 dx} < 5} / N.

Such a particle is a droplet or a spray particle whose SPH sums (density, pressure gradient) rest on a
handful of pairs. The radius is a fixed multiple of dx (2.4 dx is the support of the cubic spline at
h = 1.2 dx), not the kernel's support, so that runs of different kernels or h/dx are counted alike.

The count runs on a cell grid of cells at least the radius wide (:func:`rbcsph.solver.cells.cell_grid`),
each particle scanning its 27 cells and stopping at the fifth neighbour found, in parallel. Not the step's
neighbour list: its reach depends on h and on each particle's skin, this counts at exactly the fixed radius;
and not a k-d tree, which counts every neighbour (about 56 per particle in the bulk at 2.4 dx) where only
"fewer than 5" is asked. Measured on 2 shared cores: 0.04 s for the 32,000 particles of the dam break and
1.5 s for 10^6 (``scipy.spatial.cKDTree.query_ball_point``: 0.2 s and 14 s), so that the run
samples it at every snapshot (:class:`rbcsph.solver.runner.Recorder`; ``summary.json``,
``"isolated_share"``).
"""

from __future__ import annotations

import numpy as np

from rbcsph.jit import pnjit, prange
from rbcsph.solver.cells import cell_grid

#: a particle with fewer neighbours than this within :data:`WITHIN` is isolated
FEWER_THAN = 5
#: the radius of the count, in initial spacings
WITHIN = 2.4


@pnjit
def _few_neighbours(pos, order, cell_start, origin, inv_size, nx, ny, nz, r2, fewer_than, out):
    """``out[a]`` = 1 where particle a has fewer than ``fewer_than`` others with |x_a - x_b|^2 < r2 (the
    cells, of size >= the radius, hold ``order[cell_start[c]:cell_start[c + 1]]``); it stops counting at
    ``fewer_than``. A gather loop: iteration a writes ``out[a]`` only."""
    for a in prange(pos.shape[0]):
        ix = min(max(int((pos[a, 0] - origin[0]) * inv_size), 0), nx - 1)
        iy = min(max(int((pos[a, 1] - origin[1]) * inv_size), 0), ny - 1)
        iz = min(max(int((pos[a, 2] - origin[2]) * inv_size), 0), nz - 1)
        count = 0
        for i in range(max(ix - 1, 0), min(ix + 2, nx)):
            for j in range(max(iy - 1, 0), min(iy + 2, ny)):
                for k in range(max(iz - 1, 0), min(iz + 2, nz)):
                    c = (i * ny + j) * nz + k
                    for s in range(cell_start[c], cell_start[c + 1]):
                        b = order[s]
                        if b != a:
                            d0 = pos[a, 0] - pos[b, 0]
                            d1 = pos[a, 1] - pos[b, 1]
                            d2 = pos[a, 2] - pos[b, 2]
                            if d0 * d0 + d1 * d1 + d2 * d2 < r2:
                                count += 1
                                if count >= fewer_than:
                                    break
                    if count >= fewer_than:
                        break
                if count >= fewer_than:
                    break
            if count >= fewer_than:
                break
        out[a] = 1 if count < fewer_than else 0


def isolated_flags(pos: np.ndarray, radius: float, fewer_than: int = FEWER_THAN) -> np.ndarray:
    """1 for each particle of ``pos`` (N x 3) with fewer than ``fewer_than`` others closer than ``radius``
    [m], else 0 (uint8)."""
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    out = np.zeros(len(pos), dtype=np.uint8)
    if len(pos) == 0:
        return out
    grid = cell_grid(pos, radius)
    cell = grid.cell_index(pos)
    order = np.argsort(cell, kind="stable")
    cell_start = np.searchsorted(cell[order], np.arange(grid.n_cells + 1)).astype(np.int64)
    nx, ny, nz = grid.shape
    _few_neighbours(pos, order, cell_start, grid.origin, 1.0 / grid.cell_size, nx, ny, nz, radius * radius,
                    fewer_than, out)
    return out


def isolated_share(pos: np.ndarray, spacing: float) -> float:
    """The share of the particles at ``pos`` (N x 3) with fewer than :data:`FEWER_THAN` others closer than
    :data:`WITHIN` x ``spacing`` (the initial particle spacing, m); 0 for no particles."""
    if len(pos) == 0:
        return 0.0
    return float(np.count_nonzero(isolated_flags(pos, WITHIN * spacing))) / len(pos)


def isolated_summary(samples: list[tuple[float, float]]) -> dict | None:
    """The ``"isolated_share"`` entry of ``summary.json`` from ``(t, share)`` samples (one per snapshot, in
    time order): the share at the last, the largest and its time, the largest over the snapshots of
    :data:`LATE_WINDOW` (the dam break's spray after the far wall: the target of the main job), and the
    rule; None without samples."""
    if not samples:
        return None
    t_max, largest = max(samples, key=lambda s: s[1])
    late = [share for t, share in samples if LATE_WINDOW[0] - 1e-9 <= t <= LATE_WINDOW[1] + 1e-9]
    return {"end": samples[-1][1], "largest": largest, "t_largest_s": t_max, "snapshots": len(samples),
            "largest_late": max(late) if late else None, "late_window_s": list(LATE_WINDOW),
            "rule": f"fewer than {FEWER_THAN} other particles within {WITHIN} initial spacings"}


#: The window of ``largest_late`` [s]: 0.4-0.6 s, the dam break's run-up and splash off the far wall.
LATE_WINDOW = (0.4, 0.6)
