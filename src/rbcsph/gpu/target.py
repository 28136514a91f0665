"""How the CUDA kernels call the physics: the same ``@njit`` functions the CPU loops call, one source.

Numba's CUDA target compiles a CPU dispatcher (``rbcsph.jit.njit``) called from a kernel as a device function
from the same Python source (numba-cuda: a ``numba.njit`` function called on the device is compiled for it),
so a kernel here is only its thread index and a call of the shared per-particle function. :func:`shared`
gives the function a kernel calls:

- on a GPU: the dispatcher itself (numba-cuda compiles it for the device);
- in Numba's CUDA simulator (``NUMBA_ENABLE_CUDASIM=1``, the tests without a GPU), a wrapper that hands the
  compiled CPU function the NumPy arrays behind the simulator's device arrays. The simulator runs the
  kernels (thread indices, bounds, atomics, launches, copies) in Python; the physics it calls is the compiled
  code of the same source, as on the GPU.
"""

from __future__ import annotations

import functools
import os

#: True when Numba's CUDA simulator stands in for a GPU (``NUMBA_ENABLE_CUDASIM=1`` before Numba is imported).
SIMULATED = os.environ.get("NUMBA_ENABLE_CUDASIM", "0") not in ("0", "", "false", "no")

#: Threads per block of every kernel (one thread a particle).
BLOCK = 128


def blocks(n: int, block: int = BLOCK) -> int:
    """The number of blocks that give ``n`` threads (at least one)."""
    return max(1, (int(n) + block - 1) // block)


def _host(value):
    """The NumPy array behind a simulator device array (within a kernel or not), tuples element-wise."""
    item = getattr(value, "_item", None)  # FakeWithinKernelCUDAArray
    if item is not None:
        value = item
    ary = getattr(value, "_ary", None)    # FakeCUDAArray
    if ary is not None:
        return ary
    if isinstance(value, tuple):
        values = [_host(v) for v in value]
        return type(value)(*values) if hasattr(value, "_fields") else tuple(values)
    return value


def shared(fn):
    """The function a kernel calls for the ``@njit`` function ``fn`` (see the module docstring)."""
    if not SIMULATED:
        return fn

    @functools.wraps(fn)
    def call(*args):
        return fn(*(_host(a) for a in args))
    return call
