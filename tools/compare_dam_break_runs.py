"""Front and column height of several finished dam-break runs against Martin & Moyce (1952), in one figure.

Reads each run's ``timeseries.csv`` (``rbcsph run dam-break ...`` or ``rbcsph run dam-break-paper ...``),
prints the comparison metrics of :func:`rbcsph.analysis.dam_break.compare_with_experiment`, and draws
``dam_break_front.png``, ``dam_break_height.png`` and ``dam_break_dimensionless.png`` into ``--out``
(:func:`rbcsph.analysis.dam_break.plot_front_height`). A run that stopped early is drawn up to its stop.

    python tools/compare_dam_break_runs.py --out docs/figures/compare \\
        "runs/paper-5.7:paper (collisions), 5.7 mm" "runs/dam-break-5.7:boundary integrals, 5.7 mm"
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rbcsph.analysis.dam_break import compare_with_experiment, plot_front_height
from rbcsph.io import read_timeseries


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", help="RUN_DIR:label (the label is shown in the legend)")
    parser.add_argument("--out", type=Path, required=True, help="folder for the three PNG files")
    args = parser.parse_args(argv)
    runs = []
    for spec in args.runs:
        folder, _, label = spec.partition(":")
        data = read_timeseries(Path(folder) / "timeseries.csv")
        metrics = compare_with_experiment(data["t"], data["front"], data["height"])
        print(f"{label or folder}: to t = {data['t'][-1]:.3f} s, front RMS {metrics['front_rms_over_a']:.3f} a, "
              f"height RMS {metrics['height_rms_over_a']:.3f} a, largest speed {data['max_speed'].max():.2f} m/s")
        runs.append({"label": label or folder, "t": data["t"], "front": data["front"], "height": data["height"]})
    args.out.mkdir(parents=True, exist_ok=True)
    for path in plot_front_height(runs, args.out):
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
