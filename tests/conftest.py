"""Shared fixtures."""

import numba
import pytest


@pytest.fixture
def one_thread():
    """Run a test on one Numba thread (small cases: threads only add noise), then restore the count."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)
