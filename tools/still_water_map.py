"""Where still water in the standard form is not at rest: the acceleration at t = 0 on the lattice (or of
any snapshot of a finished run), by layer and by kind of column, and the part of it that is the lattice
residual of the particle's own pressure at the walls, -2 (P_a/rho_a) (sum_b V_b grad W_ab - grad gamma_a)
/ gamma_a (the pressure of the particle times the difference between the discrete and the analytic
kernel-gradient sums; zero in the continuum limit).

Columns: "inside" (neither x nor y index at a side wall), "face" (one of them at a side wall), "edge" (both:
the four vertical edges). Layers: the lattice index k from the floor (0 = on the floor; the top layer is
the free surface held at P = 0). For each layer and column the mean vertical acceleration and the mean
horizontal component along the outward wall normals (positive: into the side walls), in m/s^2.

    python tools/still_water_map.py 20                              # t = 0, the built-in case's recipe
    python tools/still_water_map.py 20 solver.delta_sph.delta=0     # with overrides (key=value)
    python tools/still_water_map.py --run RUN                       # a finished run's snapshots: error by layer

Seconds at 20^3 (t = 0); the run form only reads the run.
"""

from __future__ import annotations

import sys

import numpy as np

from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.physics.rates import PRESSURE_OWN_BIT, WALL_PRESSURE_BIT, RateArrays, WallFields, compute_rates
from rbcsph.solver.simulation import Simulation


def classify(position: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lattice indices (N, 3), column kind 0 inside / 1 face / 2 edge, outward horizontal normal (N, 2))."""
    i = np.round(position * n - 0.5).astype(int)
    at_x = np.isin(i[:, 0], (0, n - 1))
    at_y = np.isin(i[:, 1], (0, n - 1))
    kind = at_x.astype(int) + at_y.astype(int)
    normal = np.zeros((len(i), 2))
    normal[:, 0] = np.where(i[:, 0] == 0, -1.0, np.where(i[:, 0] == n - 1, 1.0, 0.0))
    normal[:, 1] = np.where(i[:, 1] == 0, -1.0, np.where(i[:, 1] == n - 1, 1.0, 0.0))
    return i, kind, normal


def table(label: str, acc: np.ndarray, i: np.ndarray, kind: np.ndarray, normal: np.ndarray, n: int) -> None:
    print(f"  {label}: mean a_z / mean a into the side walls (m/s^2), columns inside | face | edge")
    for k in list(range(min(4, n))) + [n // 2, n - 2, n - 1]:
        cells = []
        for c in range(3):
            sel = (i[:, 2] == k) & (kind == c)
            if not sel.any():
                cells.append("     -")
                continue
            into = np.sum(acc[sel, :2] * normal[sel], axis=1)
            nn = np.maximum(np.abs(normal[sel]).sum(axis=1), 1)
            cells.append(f"{acc[sel, 2].mean():+7.3f} / {(into / nn).mean():+6.3f}")
        print(f"    layer {k:2d}: " + " | ".join(cells))


def at_start(n: int, overrides: list[str]) -> None:
    case = with_spacing(load_case("hydrostatic", ["solver.formulation=standard", *overrides]), 1.0 / n)
    sim = Simulation.from_case(case)
    sim.settle()
    left = sim.pack()
    rates = sim.rates()
    i, kind, normal = classify(rates.position, n)
    print(f"{n}^3, t = 0, {' '.join(overrides) or 'built-in recipe'}; packing: largest residual left {left:.3f} m/s^2")
    table("acceleration", rates.acceleration, i, kind, normal, n)
    # what the collisions cannot hold: the components into a wall the particle touches removed
    free = rates.acceleration.copy()
    x = rates.position - np.asarray(case.tank.origin)
    size = np.asarray(case.tank.size)
    touch = 1e-9 + sim.const.radius
    for d in range(3):
        free[(x[:, d] < touch) & (free[:, d] < 0), d] = 0.0
        if d < 2 or not case.tank.open_top:
            free[(x[:, d] > size[d] - touch) & (free[:, d] > 0), d] = 0.0
    m = np.linalg.norm(free, axis=1)
    worst = int(np.argmax(m))
    print(f"  largest acceleration not into a wall the particle touches: {m[worst]:.2f} m/s^2 at lattice site "
          f"{i[worst].tolist()}")
    part, nbr, walls = sim.rate_inputs()
    if walls is not None:
        st = sim.state
        out = RateArrays(np.empty(st.n), np.empty((st.n, 3)), np.empty(st.n), np.zeros(st.n, np.uint8))
        no_moment = WallFields(walls.gamma, walls.grad, np.zeros_like(walls.hydro))
        residual = np.zeros((st.n, 3))
        # -(P_a/rho_a^2) sum_b m_b grad W_ab / gamma_a twice (the own part and, for a constant P, the
        # neighbours' part), plus the wall's 2 (P_a/rho_a) grad gamma_a / gamma_a
        for bits, weight in ((PRESSURE_OWN_BIT, 1.0), (PRESSURE_OWN_BIT | WALL_PRESSURE_BIT, 1.0)):
            compute_rates(part, nbr, sim.params._replace(enabled=bits, alpha=0.0, ap_epsilon=0.0), out,
                          walls=no_moment)
            residual += weight * out.acc
        order = np.argsort(st.ids, kind="stable")
        table("own-pressure lattice residual", residual[order], i, kind, normal, n)


def of_run(folder: str) -> None:
    from rbcsph.api import Results
    from rbcsph.solver.setup import free_surface_height
    r = Results(folder)
    case = r.case
    n = int(round(case.tank.size[0] / case.spacing))
    rho0 = case.physics.rho0
    g = float(np.linalg.norm(case.physics.gravity))
    height = free_surface_height(case)
    first = r.snapshot(0)
    i, kind, _ = classify(first["position"] - np.asarray(case.tank.origin), n)
    for s in range(1, len(r.snapshots()) if hasattr(r, "snapshots") else 99):
        try:
            snap = r.snapshot(s)
        except Exception:
            break
        z = snap["position"][:, 2] - case.tank.origin[2]
        err = (snap["pressure"] - rho0 * g * (height - z)) / (rho0 * g * height)
        speed = snap["speed"]
        cells = []
        for k in (0, 1, 2, n // 2, n - 2):
            cells.append(" ".join(f"{100 * err[(i[:, 2] == k) & (kind == c)].mean():+5.1f}" for c in range(3)))
        fast = np.argmax(speed)
        print(f"t = {float(snap['t']):.2f} s: error % by layer (inside face edge) 0: {cells[0]} | 1: {cells[1]} | "
              f"2: {cells[2]} | mid: {cells[3]} | n-2: {cells[4]}; largest speed {speed[fast]:.3f} m/s at "
              f"site {i[fast].tolist()}; sink of the surface layer at the edges "
              f"{1000 * (first['position'][:, 2] - snap['position'][:, 2])[(i[:, 2] == n - 1) & (kind == 2)].mean():.1f} mm")


if __name__ == "__main__":
    if sys.argv[1] == "--run":
        for folder in sys.argv[2:]:
            of_run(folder)
    else:
        at_start(int(sys.argv[1]), sys.argv[2:])
