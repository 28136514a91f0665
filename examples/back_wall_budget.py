"""Why the dam-break column stops at the back wall: the force budget of the back-wall layers.

Runs the paper's dam break (built-in case ``dam-break-paper``, the paper's recipe, whose column stays on the
back wall; ``--case dam-break`` for this project's) with a force budget
(``rbcsph.record_budget``) of four selections fixed at t = 0: the layer of particles touching the back wall
x = 0 (centres within one spacing), the next layer, and the parts of both that start above z = 0.1 m
(where the sheet stays). Writes into ``--out``: ``budget.csv``, ``selection.csv``, ``budget.png`` (see
``rbcsph budget``), ``layers.csv`` (column height at the back wall, as ``rbcsph.analysis.column_height``),
``side_views.npz`` (all positions at the side-view times, particle order of t = 0) and ``back_wall_layers.png`` (mean x and z of the layers, the column height, side views); prints the
window means quoted in docs/validation.md.

    python examples/back_wall_budget.py --spacing 0.0057 --t-end 0.25 --out runs/budget-5.7mm

At 5.7 mm (32,000 particles, 2,500 steps) it takes a few minutes on one thread; at 11.4 mm under a minute.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import rbcsph
from rbcsph.analysis import column_height

SHEET_Z = 0.1       # m: the "upper" selections start above this height
VIEWS = (0.1, 0.15, 0.2, 0.25)  # s: side views
WINDOWS = ((0.0, 0.13), (0.13, 0.25))  # s: falling, plateau (the issue's)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="dam-break-paper", help="built-in case or case file (default: the paper's)")
    ap.add_argument("--spacing", type=float, default=0.0114)
    ap.add_argument("--t-end", type=float, default=0.25)
    ap.add_argument("--every", type=float, default=0.0025)
    ap.add_argument("--out", type=Path, default=Path("runs/back-wall-budget"))
    args = ap.parse_args()
    s = args.spacing
    case = rbcsph.load_case(args.case, spacing=s)
    selections = {
        "layer-1": "back-wall-layer",
        "layer-2": "back-wall-layer-2",
        "layer-1-upper": rbcsph.BudgetBox(lo=(0.0, 0.0, SHEET_Z), hi=(s, 1.0, 1.0)),
        "layer-2-upper": rbcsph.BudgetBox(lo=(s, 0.0, SHEET_Z), hi=(2 * s, 1.0, 1.0)),
    }
    heights, views = [], {}
    every = max(1, round(args.every / case.solver.dt))

    def watch(sim):
        if sim.step_count % every == 0:
            pos = sim.state.pos[np.argsort(sim.state.ids)]
            heights.append((sim.time, column_height(pos, s)))
            for tv in VIEWS:
                if abs(sim.time - tv) < 0.5 * sim.dt:
                    views[tv] = pos.copy()

    rec = rbcsph.record_budget(case, args.out, selections, every=args.every, t_end=args.t_end,
                               callbacks=[watch])
    heights = np.array([(0.0, column_height(rbcsph.Simulation.from_case(case).fields()["position"], s))] + heights)
    np.savetxt(args.out / "layers.csv", heights, delimiter=",", header="t,column_height", comments="")
    np.savez_compressed(args.out / "side_views.npz", **{f"t{tv:.2f}": pos for tv, pos in views.items()})
    layer_ids = {k: v for k, v in zip(("layer-1", "layer-2"), _layer_ids(case))}
    figure(rec, heights, views, layer_ids, s, args.out / "back_wall_layers.png")
    report(rec, heights, s)


def _layer_ids(case):
    sim = rbcsph.Simulation.from_case(case)
    x = sim.fields()["position"][:, 0]
    s = case.spacing
    return np.flatnonzero(x < s), np.flatnonzero((x >= s) & (x < 2 * s))


def report(rec, heights, s) -> None:
    print(f"spacing {s * 1e3:g} mm, {len(rec.t)} samples to t = {rec.t[-1]:.4g} s")
    for lo, hi in WINDOWS:
        w = (rec.t >= lo) & (rec.t < hi)
        if not w.any():
            continue
        print(f"window {lo:.2f}-{hi:.2f} s: mean acceleration (m/s^2), x / z")
        for name in rec.selections:
            cells = "  ".join(f"{row} {rec.term(name, row)[w, 0].mean():+7.2f} / {rec.term(name, row)[w, 2].mean():+7.2f}"
                              for row in rec.rows if row not in ("laminar_viscosity", "sph_sum"))
            print(f"  {name}: {cells}")
    print("t (s)  height (m)  mean x (mm) / z (mm) / p (Pa) of: " + ", ".join(rec.selections))
    for i in range(0, len(rec.t), max(1, len(rec.t) // 10)):
        h = np.interp(rec.t[i], heights[:, 0], heights[:, 1])
        cells = "  ".join(f"{m[1] * 1e3:6.2f} / {m[3] * 1e3:6.1f} / {m[7]:7.0f}" for m in rec.motion[i])
        print(f"{rec.t[i]:.4f}  {h:.4f}  {cells}")


def figure(rec, heights, views, layer_ids, s, path) -> None:
    fig = Figure(figsize=(10.0, 6.4))
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, max(3, len(views)))
    ax_x = fig.add_subplot(grid[0, 0])
    ax_z = fig.add_subplot(grid[0, 1])
    ax_h = fig.add_subplot(grid[0, 2])
    colours = {"layer-1": "tab:red", "layer-2": "tab:blue", "layer-1-upper": "tab:orange",
               "layer-2-upper": "tab:cyan"}
    for k, name in enumerate(rec.selections):
        ax_x.plot(rec.t, rec.motion[:, k, 1] / s, color=colours.get(name), label=name)
        ax_z.plot(rec.t, rec.motion[:, k, 3], color=colours.get(name), label=name)
    ax_x.set_ylabel("mean x / spacing")
    ax_z.set_ylabel("mean z (m)")
    ax_h.plot(heights[:, 0], heights[:, 1], color="k")
    ax_h.set_ylabel("column height at x = 0 (m)")
    for ax in (ax_x, ax_z, ax_h):
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    ax_x.legend(fontsize=7)
    for j, tv in enumerate(sorted(views)):
        ax = fig.add_subplot(grid[1, j])
        pos = views[tv]
        near = pos[:, 0] < 8 * s
        ax.scatter(pos[near, 0], pos[near, 2], s=1, color="0.75", lw=0)
        for name, ids in layer_ids.items():
            ax.scatter(pos[ids, 0], pos[ids, 2], s=1.5, color=colours[name], lw=0, label=name)
        ax.set_xlim(0, 8 * s)
        ax.set_ylim(0, 0.24)
        ax.set_title(f"t = {tv:.2f} s", fontsize=9)
        ax.set_xlabel("x (m)")
        if j == 0:
            ax.set_ylabel("z (m)")
    fig.suptitle(f"dam break, {s * 1e3:g} mm: the back-wall layers (side views: x < 8 spacings, all y)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


if __name__ == "__main__":
    main()
