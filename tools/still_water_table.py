"""The columns of the still-water tables of docs/validation.md section 2, from finished runs of
``rbcsph run hydrostatic --formulation standard ... --out RUN`` (seconds: it only reads the run).

For each RUN: particles, end time, RMS pressure error over all particles and over those farther than 2h
from the walls and the surface ("inside"), the largest error (all relative to rho0 g H, H the free-surface
height, as in summary.json), the mean error of the inside particles (the bulk), the largest speed after
0.1 s, the floor probe (a pressure probe named "floor", if the run has one) as the mean of its samples over
the last 0.1 s against rho0 g H, the mean error of the first two layers on the floor at the end (layers
by the particles' lattice index at t = 0), and where the fastest particle at the end started.

    python tools/still_water_table.py runs/hydrostatic-10 runs/hydrostatic-10-paper
"""

from __future__ import annotations

import sys

import numpy as np

from rbcsph.api import Results
from rbcsph.solver.setup import free_surface_height


def row(folder: str) -> str:
    r = Results(folder)
    case = r.case
    checks = r.summary["checks"]["pressure_error"]
    rho0 = case.physics.rho0
    g = float(np.linalg.norm(case.physics.gravity))
    height = free_surface_height(case)
    scale = rho0 * g * height
    first, last = r.snapshot(0), r.snapshot(-1)
    dx = case.spacing
    layer = np.round((first["position"][:, 2] - case.tank.origin[2]) / dx - 0.5).astype(int)
    z = last["position"][:, 2] - case.tank.origin[2]
    err = (last["pressure"] - rho0 * g * (height - z)) / scale
    p = last["position"]
    size = np.asarray(case.tank.size)
    o = np.asarray(case.tank.origin)
    distance = np.min(np.stack([p[:, 0] - o[0], o[0] + size[0] - p[:, 0], p[:, 1] - o[1], o[1] + size[1] - p[:, 1],
                                z, height - z]), axis=0)
    inside = distance > checks["exclude_distance_m"]
    ts = r.timeseries()
    after = ts["t"] > 0.1 + 1e-9
    text = (f"{folder}: {len(err)} particles, t = {float(last['t']):.3f} s; RMS error all / inside "
            f"{checks['all']['rms_rel']:.4f} / {checks['interior']['rms_rel']:.4f}, largest {checks['all']['max_rel']:.3f}; "
            f"inside mean {100 * err[inside].mean():+.1f} %; largest speed after 0.1 s "
            f"{ts['max_speed'][after].max() if after.any() else float('nan'):.3f} m/s; "
            f"floor layers 1 / 2, mean {100 * err[layer == 0].mean():+.1f} / {100 * err[layer == 1].mean():+.1f} %")
    try:
        probes = r.probes()
    except Exception:  # no probes in this run
        probes = {}
    if "floor" in probes:
        t = probes["t"]
        window = t >= t[-1] - 0.1 - 1e-9
        text += f"; floor probe, mean of the last 0.1 s {100 * (np.nanmean(probes['floor'][window]) / scale - 1):+.1f} %"
    fastest = int(np.argmax(last["speed"]))
    site = np.round((first["position"][fastest] - o) / dx - 0.5).astype(int).tolist()
    text += (f"; fastest particle at the end: lattice site {site} (of {np.round(size / dx).astype(int).tolist()}), "
             f"velocity {np.round(last['velocity'][fastest], 3).tolist()} m/s")
    return text + f"; wall time {r.summary['run']['wall_time_s']:.0f} s on {r.summary['run']['threads']} thread(s)"


if __name__ == "__main__":
    for folder in sys.argv[1:]:
        print(row(folder))
