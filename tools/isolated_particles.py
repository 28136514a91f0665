"""Isolated particles of a finished run: in every HDF5 snapshot between two times, the share of the
particles with fewer than K neighbours inside the kernel support (|x_a - x_b| < support h_ab,
h_ab = (h_a + h_b)/2, the pairs the SPH sums see). The issue-16 target for the paper's dam break: below
0.5 % with K = 5 at t = 0.4-0.6 s. Seconds: it only reads snapshots.h5.

    python tools/isolated_particles.py RUN [RUN ...] [--from 0.4] [--to 0.6] [--fewer-than 5]
    python tools/isolated_particles.py RUN RUN --within 2.4     # runs of different kernels or h/dx

``--within S`` counts the neighbours closer than S initial spacings instead (the same radius for every run:
a larger kernel support otherwise counts more neighbours; 2.4 is the support of the cubic spline at 1.2 dx).

Prints, per run, one line per snapshot in the window (time, count, share) and the largest and mean share.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.spatial import cKDTree

from rbcsph.api import Results
from rbcsph.io.hdf5 import read_series
from rbcsph.physics.kernels import kernel_info


def neighbour_counts(pos: np.ndarray, h: np.ndarray, support: float) -> np.ndarray:
    """How many other particles each particle has within support x (h_a + h_b)/2."""
    tree = cKDTree(pos)
    pairs = tree.query_pairs(r=support * float(np.max(h)), output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros(len(pos), dtype=np.int64)
    a, b = pairs[:, 0], pairs[:, 1]
    dist = np.linalg.norm(pos[a] - pos[b], axis=1)
    keep = dist < support * 0.5 * (h[a] + h[b])
    return np.bincount(a[keep], minlength=len(pos)) + np.bincount(b[keep], minlength=len(pos))


def isolated_shares(folder: str, t_from: float, t_to: float, fewer_than: int, within: float | None = None):
    """``[(time, count, share), ...]`` for the snapshots of run ``folder`` with t in [t_from, t_to]; with
    ``within``, the neighbours are counted within that many initial spacings (h_ab replaced by it)."""
    run = Results(folder)
    support = kernel_info(run.case.solver.kernel).support
    if within is not None:
        spacing = min(block.spacing for block in run.case.fluid)
    path = f"{folder}/snapshots.h5"
    times, positions = read_series(path, "pos")
    _, lengths = read_series(path, "h")
    rows = []
    for t, pos, h in zip(times, positions, lengths):
        if t_from - 1e-9 <= t <= t_to + 1e-9:
            if within is not None:  # support x h = within x spacing for every pair
                support, h = 1.0, np.full(len(pos), within * spacing)
            count = int(np.sum(neighbour_counts(pos, h, support) < fewer_than))
            rows.append((float(t), count, count / len(pos)))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--from", dest="t_from", type=float, default=0.4)
    parser.add_argument("--to", dest="t_to", type=float, default=0.6)
    parser.add_argument("--fewer-than", type=int, default=5)
    parser.add_argument("--within", type=float, default=None,
                        help="count neighbours within this many initial spacings (default: the kernel support)")
    args = parser.parse_args()
    for folder in args.runs:
        rows = isolated_shares(folder, args.t_from, args.t_to, args.fewer_than, args.within)
        radius = "in the kernel support" if args.within is None else f"within {args.within:g} spacings"
        print(f"{folder}: particles with fewer than {args.fewer_than} neighbours {radius}, "
              f"t = {args.t_from}-{args.t_to} s")
        for t, count, share in rows:
            print(f"  t = {t:.3f} s: {count} ({100 * share:.2f} %)")
        if rows:
            shares = np.array([r[2] for r in rows])
            print(f"  largest {100 * shares.max():.2f} %, mean {100 * shares.mean():.2f} % over {len(rows)} snapshots")
        else:
            print("  no snapshot in the window")


if __name__ == "__main__":
    main()
