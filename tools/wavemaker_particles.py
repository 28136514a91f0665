"""The particles of a wave-maker run (``flap-wavemaker``, ``piston-wavemaker``), snapshot by snapshot.

    python tools/wavemaker_particles.py RUN [--every N]

``RUN`` is a run folder (``OUT/run-<mm>mm`` of ``rbcsph validate``). For every ``N``-th snapshot of
``snapshots.h5`` it prints:

- the wave maker's angle [deg] as the case prescribes it (``rbcsph.walls.motion``) and as the plane written in
  ``walls_*.vtu`` has it (0 for a piston);
- the centres behind the wave-maker plane (signed distance < 0), closer to it than the radius, below the
  floor and beyond the far wall (all must be 0), and the nearest centre above mid-depth to the plane [mm]
  (the radius if the water follows the plane);
- the particles held at P = 0 (``p_fixed``: the surface marked at t = 0), how many of them and of the others
  sit in a clump (another centre closer than 0.3 spacings), and the held particles' mean height [mm];
- the mean height of all centres [mm] (half the depth at t = 0: the water's volume, at constant density).

Written for docs/history.md section 18 ("What the flap's deficit is"): the held surface particles carry no
pressure between each other, so nothing keeps them apart; they clump and sink to the floor.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from rbcsph.io.hdf5 import SnapshotFile
from rbcsph.io.vtk import read_pvd
from rbcsph.walls.motion import motion_from_config
from rbcsph.solver.runner import SNAPSHOTS, stored_case


def vtu_points(path: Path) -> np.ndarray:
    """The points of a ``walls_*.vtu`` written by :mod:`rbcsph.io.vtk` (raw appended data, UInt64 header:
    the first block is the points, float64)."""
    raw = path.read_bytes()
    start = raw.index(b'<AppendedData encoding="raw">')
    j = raw.index(b"_", start) + 1
    n = int(np.frombuffer(raw[j:j + 8], dtype=np.uint64)[0])
    return np.frombuffer(raw[j + 8:j + 8 + n], dtype=np.float64).reshape(-1, 3)


def plane_angle(points: np.ndarray) -> float:
    """The angle [deg] about +y of the plane through the last 4 points (the extra plane's square), 0 for the
    normal +x: atan2(-n_z, n_x)."""
    sq = points[-4:]
    n = np.cross(sq[1] - sq[0], sq[3] - sq[0])
    n /= np.linalg.norm(n)
    if n[0] < 0:
        n = -n
    return math.degrees(math.atan2(-n[2], n[0]))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--every", type=int, default=1, help="every N-th snapshot (default 1)")
    args = ap.parse_args(argv)
    case = stored_case(args.run)
    plane = next(p for p in case.planes if p.motion is not None)
    motion = motion_from_config(plane.motion, "planes.motion")
    dx = case.spacing
    radius = case.solver.radius or 0.5 * dx
    floor = case.tank.origin[2]
    far = case.tank.origin[0] + case.tank.size[0]
    depth = max(b.hi[2] for b in case.fluid) - floor
    walls = {round(t, 6): name for t, name in read_pvd(args.run / "walls.pvd")}
    print(f"{args.run}: spacing {dx * 1e3:g} mm, radius {radius * 1e3:g} mm")
    print("   t   angle prescribed / walls.vtu [deg] | behind  <radius  below  beyond | nearest above d/2 [mm] "
          "| held  held in clumps  others in clumps  held mean z [mm] | mean z all [mm]")
    with SnapshotFile(args.run / SNAPSHOTS, mode="r") as f:
        for step in f.steps()[::args.every]:
            _, t, a = f.read_snapshot(step)
            x, held = a["pos"], a["p_fixed"] > 0
            pose = motion.pose(t)
            theta = math.degrees(float(motion.angle(t)[0][0]))
            n = pose.rotation @ np.asarray(plane.normal, dtype=float)
            n /= np.linalg.norm(n)
            p = pose.origin + pose.rotation @ (np.asarray(plane.point, dtype=float) - pose.centre)
            d = (x - p) @ n
            name = walls.get(round(t, 6))
            theta_w = plane_angle(vtu_points(args.run / name)) if name else float("nan")
            upper = x[:, 2] > floor + 0.5 * depth
            nearest = float(np.min(d[upper])) * 1e3 if np.any(upper) else float("nan")
            clumped = np.zeros(len(x), dtype=bool)
            pairs = cKDTree(x).query_pairs(0.3 * dx, output_type="ndarray")
            if len(pairs):
                clumped[pairs.ravel()] = True
            held_z = float(np.mean(x[held, 2] - floor)) * 1e3 if np.any(held) else float("nan")
            print(f"{t:5.2f}   {theta:+8.3f} / {theta_w:+8.3f} | {np.sum(d < 0):5d} {np.sum(d < radius - 1e-9):7d} "
                  f"{np.sum(x[:, 2] < floor):6d} {np.sum(x[:, 0] > far):7d} | {nearest:8.2f} | {held.sum():5d} "
                  f"{np.sum(clumped & held):8d} {np.sum(clumped & ~held):12d} {held_z:14.2f} | "
                  f"{float(np.mean(x[:, 2] - floor)) * 1e3:8.2f}")


if __name__ == "__main__":
    main()
