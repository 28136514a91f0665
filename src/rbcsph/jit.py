"""The one switch for Numba compilation options (as fbpic keeps its own).

Every hot loop in rbcsph is decorated with :func:`njit` or :func:`pnjit` from this module, never with
``numba.njit`` directly, so that the options live in one place:

- ``njit``: serial, inlined-friendly scalar maths (kernels, equation of state, collision rules),
  ``cache=True`` (except with ``RBCSPH_SERIAL=1``, see below), ``fastmath=False`` (results must be
  reproducible and independent of thread count).
- ``pnjit``: the same with ``parallel=True``, for loops over particles written with ``prange``.
  All such loops are *gather* loops: iteration ``a`` writes only to entries of particle ``a``.

Set the environment variable ``RBCSPH_SERIAL=1`` to compile the ``pnjit`` loops without threading
(useful to debug or to compare results; it also switches Numba's on-disk cache off, see ``_COMMON``), or
``NUMBA_DISABLE_JIT=1`` to run everything as plain Python.
"""

from __future__ import annotations

import os

import numba

PARALLEL = os.environ.get("RBCSPH_SERIAL", "0") not in ("1", "true", "yes")

# Numba's cache does not record whether a function was compiled with parallel=True: a serial run would
# load the parallel build (and the reverse can crash). So the serial switch also switches the cache off.
_COMMON = dict(cache=PARALLEL, nogil=True, error_model="numpy")


def njit(*args, **kwargs):
    """Serial ``numba.njit`` with the project's options (``cache=True`` unless ``RBCSPH_SERIAL=1``)."""
    opts = dict(_COMMON)
    opts.update(kwargs)
    if args and callable(args[0]):
        return numba.njit(**opts)(args[0])
    return numba.njit(*args, **opts)


def pnjit(*args, **kwargs):
    """``numba.njit(parallel=True)`` with the project's options; loops use ``prange``."""
    opts = dict(_COMMON)
    opts["parallel"] = PARALLEL
    opts.update(kwargs)
    if args and callable(args[0]):
        return numba.njit(**opts)(args[0])
    return numba.njit(*args, **opts)


prange = numba.prange


def set_threads(n: int | None) -> int:
    """Set the number of Numba threads (``None`` keeps the default); return the number in use."""
    if n is not None:
        available = numba.config.NUMBA_NUM_THREADS
        if not 1 <= int(n) <= available:
            from rbcsph.errors import InputError

            raise InputError(f"threads = {n}: must be between 1 and {available} (the cores Numba can use)")
        numba.set_num_threads(int(n))
    return numba.get_num_threads()
