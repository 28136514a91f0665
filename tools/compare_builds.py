"""Two builds of rbcsph on this machine: the same results bit for bit, and the step's cost side by side.

    python tools/compare_builds.py --ref ../base              # a checkout of the reference commit
    python tools/compare_builds.py --ref ../base --time dam-break --repeat 5

Each case runs in a subprocess with ``PYTHONPATH`` set to the build's ``src/`` (this checkout, and the
reference), for ``--steps`` steps at a coarse spacing; the final particle arrays (in the original order)
must be equal bit for bit. ``--time CASE`` then alternates the two builds ``--repeat`` times on that case
at its shipped spacing and prints the median wall and CPU time per step of each and their ratios (the
machine is shared: only ratios of medians measured side by side mean anything; the CPU time of a one-thread
run is the less disturbed by other work).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]

_PADDLE = [
    "fluid[0].spacing=0.1", "fluid[0].hi=[0.3, 1, 0.5]", "solver.dt=1e-3", "solver.formulation=standard",
    "tank.open_top=false", "obstacles=[{lo = [0.35, 0.35, 0.2], hi = [0.65, 0.65, 0.3], motion = {kind = "
    "'linear', angular_velocity = 573.0, axis = [0, 0, 1], centre = [0.5, 0.5, 0.25]}}]",
    "planes=[{point = [0.9, 0, 0], normal = [-1, 0, 0], motion = {kind = 'sine', angle_amplitude = 20.0, "
    "period = 0.2, axis = [0, 1, 0], centre = [0.9, 0, 0]}}]"]

#: name -> (built-in case, spacing or None for the case's own, overrides): every wall regime and both recipes
CASES = {
    "dam-break": ("dam-break", 0.0114, []),
    "dam-break-paper": ("dam-break-paper", 0.0114, []),
    "dam-break-modern": ("dam-break-modern", 0.0114, []),
    "dam-break-obstacle": ("dam-break-obstacle", 0.0114, []),
    "hydrostatic": ("hydrostatic", 0.1, ["solver.formulation=standard"]),
    "sloshing-forced": ("sloshing-forced", 0.02, []),         # a moving tank: the tank's frame
    "uniform-acceleration": ("uniform-acceleration", 0.02, []),
    "piston-wavemaker": ("piston-wavemaker", None, []),       # walls that move one by one
    "towed-box": ("towed-box", None, []),
    "flap-wavemaker": ("flap-wavemaker", None, []),           # a rotating plane
    "paddle-paper": ("hydrostatic", None, ["solver.recipe=paper", *_PADDLE]),  # rotating box and flap
    "paddle": ("hydrostatic", None, [*_PADDLE[:-1], "fluid[0].spacing=0.025", "solver.dt=4e-4"]),  # the wall integrals of a box turning on its own
    "rocking-tank": ("galilean-tank", None, [  # a rotating tank with the wall integrals, in its own frame
        "tank.size=[0.4, 0.2, 0.3]", "fluid[0].hi=[0.4, 0.2, 0.15]", "fluid[0].spacing=0.025", "solver.dt=5e-4",
        "solver.formulation=standard", "solver.artificial_pressure.enabled=true", "tank.motion={kind='sine', "
        "angle_amplitude=5.0, period=0.5, centre=[0.2, 0.1, 0.15], axis=[0, 1, 0]}"]),
}

WORKER = r"""
import json, sys, time
import numpy as np
try:
    from rbcsph.config.case_files import load_case
    from rbcsph.config.models import with_spacing
    from rbcsph.solver.simulation import Simulation
except ImportError:
    from rbcsph.case_files import load_case
    from rbcsph.config import with_spacing
    from rbcsph.simulation import Simulation
import rbcsph
name, spacing, overrides, steps, out, warm = json.loads(sys.argv[1])
case = load_case(name, overrides + ["output.hdf5=false", "output.figures=false", "output.vtk=false"])
if spacing is not None:
    case = with_spacing(case, spacing)
sim = Simulation.from_case(case)
times, cpu = [], []
for k in range(steps):
    t0, c0 = time.perf_counter(), time.process_time()
    sim.step()
    times.append(time.perf_counter() - t0)
    cpu.append(time.process_time() - c0)
arrays = sim.snapshot_arrays()
order = np.argsort(arrays["ids"], kind="stable")
np.savez(out, **{k: v[order] for k, v in arrays.items() if v.shape[:1] == order.shape})
json.dump({"file": rbcsph.__file__, "n": int(sim.state.n), "median": float(np.median(times[warm:])),
           "cpu": float(np.median(cpu[warm:]))},
          open(out + ".json", "w"))
"""


def run(tree: Path, name: str, spacing, overrides, steps: int, out: str, warm: int = 0,
        threads: int | None = None) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree / "src"))
    if threads:
        env["NUMBA_NUM_THREADS"] = str(threads)
    done = subprocess.run([sys.executable, "-c", WORKER, json.dumps([name, spacing, overrides, steps, out, warm])],
                          env=env, capture_output=True, text=True)
    if done.returncode:
        raise RuntimeError(f"{tree}: {name} {overrides}: " + (done.stderr.strip().splitlines() or ["?"])[-1])
    return json.loads(Path(out + ".json").read_text())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ref", type=Path, required=True, help="checkout of the reference build (its src/ is used)")
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated names of " + ", ".join(CASES))
    ap.add_argument("--time", default=None, help="a built-in case to time both builds on (shipped spacing)")
    ap.add_argument("--time-steps", type=int, default=120)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    failed = 0
    with tempfile.TemporaryDirectory() as tmp:
        for key in [c for c in args.cases.split(",") if c]:
            name, spacing, overrides = CASES[key]
            files = {}
            try:
                for label, tree in (("new", HERE), ("ref", args.ref.resolve())):
                    out = os.path.join(tmp, f"{key}-{label}.npz")
                    info = run(tree, name, spacing, overrides, args.steps, out, threads=args.threads)
                    files[label] = (np.load(out), info)
            except RuntimeError as error:
                failed += 1
                print(f"{key:22s} did not run: {error}")
                continue
            (a, ia), (b, ib) = files["new"], files["ref"]
            diff = [k for k in a.files if k not in b.files or not np.array_equal(a[k], b[k])]
            same = not diff and set(a.files) == set(b.files)
            failed += not same
            print(f"{key:22s} {ia['n']:7d} particles {args.steps} steps: "
                  f"{'bit for bit' if same else 'DIFFERENT: ' + ', '.join(diff) or 'fields'}")
        if args.time:
            name = args.time
            medians = {"new": [], "ref": []}
            cpus = {"new": [], "ref": []}
            for _ in range(args.repeat):
                for label, tree in (("new", HERE), ("ref", args.ref.resolve())):
                    out = os.path.join(tmp, f"time-{label}.npz")
                    info = run(tree, name, None, [], args.time_steps, out, warm=20, threads=args.threads)
                    medians[label].append(info["median"])
                    cpus[label].append(info["cpu"])
            for what, runs in (("wall time", medians), ("CPU time", cpus)):
                new, ref = statistics.median(runs["new"]), statistics.median(runs["ref"])
                rounds = statistics.median(a / b for a, b in zip(runs["new"], runs["ref"]))
                print(f"{what} per step, {name}, {args.threads} thread(s), median of {args.repeat}: new "
                      f"{new * 1e3:.2f} ms, ref {ref * 1e3:.2f} ms, ratio new/ref {new / ref:.3f}; median of the "
                      f"rounds' ratios {rounds:.3f}, ratio of the fastest runs "
                      f"{min(runs['new']) / min(runs['ref']):.3f} (runs new "
                      f"{[round(m * 1e3, 2) for m in runs['new']]}, ref {[round(m * 1e3, 2) for m in runs['ref']]})")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
