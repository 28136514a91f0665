"""The parallel build of the loops against the serial one (RBCSPH_SERIAL=1), bit for bit.

Every parallel loop is gather-style, so compiling it without threads must give the same numbers. Numba's
parfor lowering has miscompiled loops of this project that were right in serial (writes through a named
tuple's field inside a prange body were lost; a prange over the particle index of the rate loop gave wrong
rates: rbcsph.physics.rates.rate_sums), so this guards against that class of error directly: the coarse dam
break, 25 steps, with this project's recipe and with the paper's, run once in this process (parallel
build, cached) and once in a subprocess with RBCSPH_SERIAL=1 (serial build, no cache), compared exactly.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

STEPS = 25
SCRIPT = """
import json, sys
import numpy as np
from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.solver.simulation import Simulation
out = {}
for name in json.loads(sys.argv[1]):
    sim = Simulation.from_case(with_spacing(load_case(name), 0.0228))
    for _ in range(int(sys.argv[2])):
        sim.step()
    st = sim.state
    o = np.argsort(st.ids)
    for key in ("pos", "vel", "rho", "h", "acc", "drho"):
        out[name + "/" + key] = getattr(st, key)[o]
np.savez(sys.argv[3], **out)
"""

CASES = ["dam-break", "dam-break-paper"]


@pytest.mark.slow
def test_parallel_build_equals_serial_build(tmp_path):
    serial = tmp_path / "serial.npz"
    env = dict(os.environ, RBCSPH_SERIAL="1")
    done = subprocess.run([sys.executable, "-c", SCRIPT, json.dumps(CASES), str(STEPS), str(serial)], env=env,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    parallel = tmp_path / "parallel.npz"
    done = subprocess.run([sys.executable, "-c", SCRIPT, json.dumps(CASES), str(STEPS), str(parallel)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    a, b = np.load(serial), np.load(parallel)
    assert sorted(a.files) == sorted(b.files)
    for key in a.files:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
