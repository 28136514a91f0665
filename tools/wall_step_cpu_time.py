"""CPU time of the dam-break step and of the wall-integral fields alone, one process, for comparing two
versions on a loaded machine (``time.process_time`` does not count the time the process waits for a core,
which wall-clock timings do).

The built-in ``dam-break`` at 8,788 particles (the case of ``rbcsph bench --sizes 8000``): 5 untimed steps,
30 timed steps, then 60 evaluations of the wall fields (gamma, grad gamma, H) at the last positions. Prints
medians and minima in ms. Run it with NUMBA_NUM_THREADS=1, alternating the versions:

    NUMBA_NUM_THREADS=1 PYTHONPATH=OLD/src python tools/wall_step_cpu_time.py
    NUMBA_NUM_THREADS=1 python tools/wall_step_cpu_time.py
"""
import time

import numpy as np

import rbcsph
from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.solver.simulation import Simulation


def main() -> None:
    case = with_spacing(load_case("dam-break"), 0.114 / 13)
    sim = Simulation.from_case(case)
    for _ in range(5):
        sim.step()
    steps = []
    for _ in range(30):
        t = time.process_time()
        sim.step()
        steps.append(time.process_time() - t)
    fields = []
    for _ in range(60):
        t = time.process_time()
        sim.wall_terms(own=True)
        fields.append(time.process_time() - t)
    print(f"rbcsph from {rbcsph.__file__.rsplit('/src', 1)[0]}: {sim.state.n} particles; CPU ms per step "
          f"median {np.median(steps) * 1e3:.2f}, min {min(steps) * 1e3:.2f}; wall fields median "
          f"{np.median(fields) * 1e3:.3f}, min {min(fields) * 1e3:.3f}")


if __name__ == "__main__":
    main()
