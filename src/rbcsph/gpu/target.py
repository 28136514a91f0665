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

#: Threads per block of every kernel: 128 on a GPU. Every kernel is a grid-stride loop (thread ``i`` takes
#: particles ``i, i + threads, ...``), launched with a thread a particle on a GPU; in the simulator, which runs
#: each thread as a Python thread, blocks of 8 and at most :data:`SIMULATED_BLOCKS` of them, whose threads stride
#: over every particle (the block reductions and scans hold for any power of two).
BLOCK = 8 if SIMULATED else 128
#: The simulator's blocks a launch at most (two: what crosses blocks, atomics and scans, is exercised too).
SIMULATED_BLOCKS = 2


def blocks(n: int, block: int = BLOCK) -> int:
    """The number of blocks of a launch over ``n`` items: enough for a thread an item (at least one), at most
    :data:`SIMULATED_BLOCKS` in the simulator."""
    count = max(1, (int(n) + block - 1) // block)
    return min(count, SIMULATED_BLOCKS) if SIMULATED else count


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


def _lock_simulator_shared_arrays() -> None:
    """Make the simulator's ``cuda.shared.array`` safe for the threads of a block: numba-cuda 0.30's
    ``FakeCUDAShared.array`` looks the block's array up by source line and creates it when missing, without a
    lock, so two threads reaching the line together could each get an array of their own, and a block
    reduction or scan then read the other thread's entries of an array that was never written (seen as a
    wrong cell size, and a scan's garbage index, about once in a hundred steps with Python switching threads
    every 0.1 ms). A GPU has one shared array a block; so has the simulator with this lock."""
    import sys
    import threading

    import numpy as np
    from numba.core import types
    from numba.cuda.simulator import kernelapi
    from numba.np import numpy_support

    shared_array = kernelapi.FakeCUDAShared.array
    if getattr(shared_array, "_rbcsph_locked", False):
        return
    lock = threading.Lock()

    def array(self, shape, dtype, alignment=None):
        if shape == 0 or alignment is not None:  # dynamic shared memory, alignment: the simulator's own answer
            return shared_array(self, shape, dtype, alignment)
        if isinstance(dtype, types.Type):
            dtype = numpy_support.as_dtype(dtype)
        frame = sys._getframe(1)  # the kernel's line: the array's key, as the simulator's
        caller = (frame.f_code.co_filename, frame.f_lineno)
        with lock:
            res = self._allocations.get(caller)
            if res is None:
                res = self._allocations[caller] = np.empty(shape, dtype)
        return res

    array._rbcsph_locked = True
    kernelapi.FakeCUDAShared.array = array


if SIMULATED:
    _lock_simulator_shared_arrays()
