"""Cost of a step of the 5.7 mm paper dam break, wall_model collisions against boundary-integral: 100 steps
from t = 0, the two interleaved in one process, three repeats; prints ms per step and the ratio of medians.
Usage: python tools/wall_model_cost.py
"""
import time, numpy as np
from rbcsph.case_files import load_case
from rbcsph.simulation import Simulation
sims = {m: Simulation.from_case(load_case("dam-break", [f"solver.wall_model={m}"])) for m in ("collisions", "boundary-integral")}
for s in sims.values():
    for _ in range(20): s.step()  # compile, warm
times = {m: [] for m in sims}
for rep in range(3):
    for m, s in sims.items():
        t = time.perf_counter()
        for _ in range(100): s.step()
        times[m].append((time.perf_counter() - t) / 100)
med = {m: float(np.median(v)) for m, v in times.items()}
print({m: [round(x * 1e3, 1) for x in v] for m, v in times.items()}, "ratio", med["boundary-integral"] / med["collisions"])
