"""The vertical velocity and displacement of every lattice column of a still-water run, at one layer
(docs/validation.md section 22): the circulation up the walls and down the middle, or a column that slides.

    python tools/still_water_columns.py RUN [--layer K] [--snapshot I]

RUN: the output folder of ``rbcsph run hydrostatic`` (its snapshots.h5); the lattice from the first
snapshot (the spacing from the particle count of a cube), the state from snapshot I (default: the last).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import h5py
import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--layer", type=int, default=None, help="lattice layer (default: the middle one)")
    parser.add_argument("--snapshot", type=int, default=-1, help="snapshot index (default: the last)")
    args = parser.parse_args()
    with h5py.File(args.run / "snapshots.h5", "r") as f:
        group = f["snapshots"]
        keys = sorted(group)
        first, now = group[keys[0]], group[keys[args.snapshot]]
        order0 = np.argsort(first["ids"][:])
        order1 = np.argsort(now["ids"][:])
        x0 = first["pos"][:][order0]
        x1 = now["pos"][:][order1]
        v1 = now["vel"][:][order1]
        step = keys[args.snapshot]
    n = round(len(x0) ** (1.0 / 3.0))
    lo = x0.min(axis=0)
    dx = (x0[:, 0].max() - lo[0]) / (n - 1)
    site = np.round((x0 - lo) / dx).astype(int)
    layer = n // 2 if args.layer is None else args.layer
    vz = np.zeros((n, n))
    dz = np.zeros((n, n))
    for k in np.flatnonzero(site[:, 2] == layer):
        vz[site[k, 0], site[k, 1]] = 1e3 * v1[k, 2]
        dz[site[k, 0], site[k, 1]] = 1e3 * (x1[k, 2] - x0[k, 2])
    print(f"{args.run}: step {step}, layer {layer} of {n}; vertical velocity (mm/s) by column (x down, y across)")
    print(np.array2string(vz, precision=0, suppress_small=True, max_line_width=250))
    print("vertical displacement since t = 0 (mm)")
    print(np.array2string(dz, precision=2, suppress_small=True, max_line_width=250))


if __name__ == "__main__":
    main()
