"""Pressure on the box of ``dam-break-obstacle``: lowest reading and noise, for both wall models.

Runs the built-in case once per wall model (``collisions``, the paper's recipe: no tension limit, no kernel
correction; ``boundary-integral`` with the free-surface correction and the tension limit 1, as the case is
shipped), samples the probe ``p_front`` (the centre of the
box's front face) at every step with both probe rules of :mod:`rbcsph.diagnostics.probes` ("hydrostatic", the default,
and the plain "shepard"), and reports per model and rule, from the first wet sample on
(:func:`rbcsph.analysis.probes.probe_statistics`): the lowest reading over rho0 g a, and the noise, the RMS of
the raw series about its 5 ms moving average. Writes ``probe_series.csv`` (every step, every model and rule),
``probe_stats.json`` and ``probe_front.png`` to ``--out``.

    python tools/obstacle_probes.py [--spacing 0.0114] [--t-end 0.6] [--out runs/obstacle-probes]
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

import rbcsph
from rbcsph.analysis.probes import probe_statistics
from rbcsph.config.case_files import WALL_RECIPES

MODELS = WALL_RECIPES
RULES = ("hydrostatic", "shepard")
A = 0.114  # the column's length [m]: the pressure scale rho0 g a


def run_model(model: str, spacing: float, t_end: float, out: Path, threads: int | None = None) -> dict[str, np.ndarray]:
    """One run; the p_front series under both rules, sampled after every step."""
    overrides = [*MODELS[model], f"solver.t_end={t_end}", "output.vtk=false", "output.snapshot_every=0.05"]
    case = rbcsph.load_case("dam-break-obstacle", overrides, spacing=spacing)
    samplers = {rule: rbcsph.ProbeSampler(case.model_copy(update={"probes": case.probes.model_copy(
        update={"pressure_rule": rule})})) for rule in RULES}
    series = {"t": [], **{rule: [] for rule in RULES}}

    def sample(sim: rbcsph.Simulation) -> None:
        series["t"].append(sim.time)
        for rule, sampler in samplers.items():
            series[rule].append(sampler.sample(sim)["p_front"])

    rbcsph.run(case, out / model, callbacks=[sample], figures=False, threads=threads)
    return {k: np.asarray(v, dtype=float) for k, v in series.items()}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--spacing", type=float, default=0.0114, help="particle spacing [m] (case: 0.0114)")
    parser.add_argument("--t-end", type=float, default=0.6, help="end time [s] (case: 0.6)")
    parser.add_argument("--window", type=float, default=0.005, help="moving-average window [s]")
    parser.add_argument("--out", type=Path, default=Path("runs/obstacle-probes"), help="output folder")
    parser.add_argument("--threads", type=int, default=None, help="Numba threads (default: all cores)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    scale = 1000.0 * 9.81 * A
    series, stats = {}, {}
    for model in MODELS:
        series[model] = run_model(model, args.spacing, args.t_end, args.out, args.threads)
        for rule in RULES:
            s = probe_statistics(series[model]["t"], series[model][rule], window=args.window, scale=scale)
            stats[f"{model}/{rule}"] = s
            print(f"{model:18s} {rule:11s} wet from {s['wet_from_s']} s: lowest {s['lowest']:8.1f} Pa = "
                  f"{s['lowest_over_scale']:+.3f} rho0 g a, highest {s['highest']:8.1f} Pa, noise "
                  f"{s['noise_rms']:7.1f} Pa = {s['noise_rms_over_scale']:.3f} rho0 g a", flush=True)
    with open(args.out / "probe_series.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t"] + [f"{m}/{r}" for m in MODELS for r in RULES])
        t = series["collisions"]["t"]
        for k in range(len(t)):
            w.writerow([f"{t[k]:.6g}"] + [f"{series[m][r][k]:.6g}" if k < len(series[m][r]) else "nan"
                                          for m in MODELS for r in RULES])
    (args.out / "probe_stats.json").write_text(json.dumps({"spacing_m": args.spacing, "t_end_s": args.t_end,
                                                           "rho0_g_a_Pa": scale, "stats": stats}, indent=2))
    plot(series, scale, args.out / "probe_front.png")
    return stats


def plot(series, scale: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(MODELS), 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    for ax, model in zip(axes, MODELS):
        for rule in RULES:
            ax.plot(series[model]["t"], series[model][rule] / scale, lw=0.6, label=f"{rule} rule")
        ax.axhline(-0.1, color="k", lw=0.5, ls="--")
        ax.set_ylabel("p_front / (rho0 g a)")
        ax.set_title(f"wall_model = {model}", fontsize=9)
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
