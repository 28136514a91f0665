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
