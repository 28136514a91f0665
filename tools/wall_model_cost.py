"""Cost of a step of the 5.7 mm dam break with the paper's walls, the wall integrals alone, and the wall
integrals with the free-surface correction (the built-in dam-break): 100 steps from t = 2 ms, the three
interleaved in one process, three repeats; prints ms per step and the ratios of the medians to the
paper's walls. Usage: python tools/wall_model_cost.py
"""
import time

import numpy as np

from rbcsph.config.case_files import WALL_RECIPES, load_case
from rbcsph.solver.simulation import Simulation

CONFIGS = {"collisions": WALL_RECIPES["collisions"],
           "integrals": (*WALL_RECIPES["boundary-integral"], "solver.kernel_correction=off"),
           "integrals+free-surface": WALL_RECIPES["boundary-integral"]}
sims = {k: Simulation.from_case(load_case("dam-break", v)) for k, v in CONFIGS.items()}
for s in sims.values():
    for _ in range(20):
        s.step()  # compile, warm
times = {k: [] for k in sims}
for rep in range(3):
    for k, s in sims.items():
        t = time.perf_counter()
        for _ in range(100):
            s.step()
        times[k].append((time.perf_counter() - t) / 100)
med = {k: float(np.median(v)) for k, v in times.items()}
print({k: [round(x * 1e3, 2) for x in v] for k, v in times.items()})
print("ratio to collisions:", {k: round(med[k] / med["collisions"], 3) for k in med})
