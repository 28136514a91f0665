"""Dam break against a box on the floor, from Python: run, watch, read back, plot.

The built-in case ``dam-break-obstacle`` is the 3-D dam break of Fraga Filho et al. (2019), section 3.2
(a 0.114 x 0.228 x 0.228 m water column against the back wall of a 0.420 x 0.228 x 0.440 m tank), with
a 0.04 x 0.048 x 0.05 m box on the floor whose front face is at x = 0.24 m, a water-height gauge 4 cm in
front of it (``h_x0.20``) and a pressure probe at the centre of its front face (``p_front``); the probe
rules are in ``rbcsph.diagnostics.probes``. This script:

1. loads the case and coarsens it (default 19 mm spacing, 864 particles, to t = 0.4 s: under a minute on
   two cores; ``--spacing 0.0114 --t-end 0.6`` is the case as shipped, a few minutes);
2. runs it with a callback that prints, every 0.05 s of simulated time, the largest speed, the kinetic
   energy and the two probes;
3. reads the output folder back with ``rbcsph.Results``;
4. draws one figure: a side view of the particles at the time of the highest water at the gauge (coloured
   by pressure, the box in grey) and the probes against time. It is saved as ``dam_break_with_obstacle.png``
   in the output folder, next to ``particles.pvd`` (open it in ParaView, see docs/getting-started.md).

    python examples/dam_break_with_obstacle.py [--spacing 0.019] [--t-end 0.4] [--out runs/example-obstacle]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import rbcsph


def main(argv=None) -> rbcsph.Results:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--spacing", type=float, default=0.019, help="particle spacing [m] (case: 0.0114)")
    parser.add_argument("--t-end", type=float, default=0.4, help="end time [s] (case: 0.6)")
    parser.add_argument("--every", type=float, default=0.05, help="print interval [s of simulated time]")
    parser.add_argument("--out", default="runs/example-obstacle", help="output folder")
    args = parser.parse_args(argv)

    case = rbcsph.load_case("dam-break-obstacle", [f"solver.t_end={args.t_end}", "output.snapshot_every=0.005"],
                            spacing=args.spacing)
    probes = rbcsph.ProbeSampler(case)
    every = max(1, round(args.every / case.solver.dt))
    started = time.perf_counter()

    def report(sim: rbcsph.Simulation) -> None:
        """Called after every step; prints a line every ``--every`` seconds of simulated time."""
        if sim.step_count % every:
            return
        v = sim.fields()["velocity"]
        ke = 0.5 * float(np.sum(sim.state.mass * np.einsum("ij,ij->i", v, v)))
        row = probes.sample(sim)
        values = "  ".join(f"{name} = {row[name]:9.4g}" for name in probes.columns()[1:])
        print(f"t = {sim.time:5.3f} s  max speed = {np.sqrt(np.einsum('ij,ij->i', v, v).max()):5.2f} m/s  "
              f"KE = {ke:7.4f} J  {values}  ({time.perf_counter() - started:5.1f} s)", flush=True)

    print(f"{case.name}: spacing {case.spacing} m, t_end {args.t_end} s, output in {args.out}/")
    results = rbcsph.run(case, args.out, callbacks=[report])

    s = results.summary
    print(f"{s['derived']['particles']} particles, {s['run']['steps']} steps in {s['run']['wall_time_s']:.1f} s; "
          f"checks: {s['checks']}")
    data = results.probes()
    gauge, front = data["h_x0.20"], data["p_front"]
    if np.any(np.isfinite(gauge)):
        i = int(np.nanargmax(gauge))
        print(f"highest water at the gauge: {gauge[i]:.4f} m at t = {data['t'][i]:.3f} s")
    if np.any(np.isfinite(front)):
        j = int(np.nanargmax(front))
        print(f"largest pressure on the box's front face: {front[j]:.1f} Pa at t = {data['t'][j]:.3f} s")
    plot(results, results.out_dir / "dam_break_with_obstacle.png")
    return results


def plot(results: rbcsph.Results, path) -> None:
    """Side view at the time of the highest water at the gauge, and the probes against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    case = results.case
    data = results.probes()
    gauge = data["h_x0.20"]
    t_view = data["t"][int(np.nanargmax(gauge))] if np.any(np.isfinite(gauge)) else results.snapshot_times()[-1]
    snap = results.snapshot(time=t_view)

    fig, (ax, ax_t) = plt.subplots(1, 2, figsize=(12, 4.2), gridspec_kw={"width_ratios": [1.3, 1]})
    x, z = snap["position"][:, 0], snap["position"][:, 2]
    order = np.argsort(snap["position"][:, 1])  # draw the far particles first
    lo, hi = np.percentile(snap["pressure"], [2, 98])  # a few outliers would wash the colours out
    dots = ax.scatter(x[order], z[order], c=snap["pressure"][order], s=6, cmap="viridis", vmin=lo, vmax=hi)
    fig.colorbar(dots, ax=ax, label="pressure [Pa]")
    for box in case.obstacles:
        ax.add_patch(Rectangle((box.lo[0], box.lo[2]), box.hi[0] - box.lo[0], box.hi[2] - box.lo[2],
                               color="0.6", zorder=3))
    for g in case.probes.gauges:
        ax.axvline(g.x, color="tab:red", lw=0.8, ls="--")
    for p in case.probes.pressure:
        ax.plot(p.point[0], p.point[2], "s", color="tab:orange", ms=5, zorder=4)
    ax.set(xlim=(0, case.tank.size[0]), ylim=(0, max(0.25, float(z.max()) + 0.01)), aspect="equal",
           xlabel="x [m]", ylabel="z [m]", title=f"side view at t = {float(snap['t']):.3f} s")

    ax_t.plot(data["t"], gauge, color="tab:red", label="water height at the gauge x = 0.2 m")
    ax_t.set(xlabel="t [s]", ylabel="water height [m]")
    ax_p = ax_t.twinx()
    ax_p.plot(data["t"], data["p_front"], color="tab:orange", label="pressure on the box's front face")
    ax_p.set_ylabel("pressure [Pa]")
    lines = ax_t.get_lines() + ax_p.get_lines()
    ax_t.legend(lines, [line.get_label() for line in lines], loc="upper left", fontsize=8)
    ax_t.set_title(f"probes ({case.spacing * 1e3:.1f} mm spacing)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    print(f"figure: {path}")


if __name__ == "__main__":
    main()
