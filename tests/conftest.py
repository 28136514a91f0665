"""Shared fixtures.

The CUDA kernels (rbcsph.gpu) are tested in Numba's CUDA simulator: it is switched on here, before Numba is
imported, unless NUMBA_ENABLE_CUDASIM is set (0 runs them on a real GPU).
"""

import os

os.environ.setdefault("NUMBA_ENABLE_CUDASIM", "1")

import numba  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture
def one_thread():
    """Run a test on one Numba thread (small cases: threads only add noise), then restore the count."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


@pytest.fixture(autouse=True)
def _simulator_switch_interval(request):
    """In the CUDA simulator's tests (test_gpu_*), Python switches threads every 0.1 ms instead of 5 ms: the
    simulator runs each GPU thread as a Python thread and polls them, so a step of the device's run takes 4
    times less (measured: 1.05 -> 0.27 s a step of tests/test_gpu_step.py's column)."""
    if not request.module.__name__.startswith("test_gpu_"):
        yield
        return
    import sys

    before = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)
    yield
    sys.setswitchinterval(before)
