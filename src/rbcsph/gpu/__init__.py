"""The step on an NVIDIA GPU (``solver.device = "cuda"``): the CPU's physics compiled for CUDA by numba-cuda.

The kernels call the same ``@njit`` functions as the CPU loops (:mod:`rbcsph.gpu.target`), so there is one
source of every formula; what the device path takes is checked by :mod:`rbcsph.gpu.support` when a case is
loaded, and :class:`rbcsph.gpu.simulation.CudaSimulation` runs it (docs/architecture.md, "The GPU path").

This module only says whether CUDA can be used: :func:`cuda_ready`, :func:`require_cuda`. It imports
``numba.cuda`` only when asked (importing :mod:`rbcsph` does not: it starts the CUDA target's machinery).
"""

from __future__ import annotations

import importlib.util

#: What to install for the GPU path (pyproject.toml's extra ``cuda``: numba-cuda with the CUDA 13 toolkit).
INSTALL = "pip install 'rbcsph[cuda]'"


def _one_line(text: str) -> str:
    return " ".join(str(text).split()).rstrip(":. ")


def cuda_ready() -> str | None:
    """None when the CUDA kernels can run: a CUDA GPU with its driver, or Numba's CUDA simulator
    (``NUMBA_ENABLE_CUDASIM=1``, the tests without a GPU); else the reason, on one line."""
    if importlib.util.find_spec("numba_cuda") is None:
        return f"numba-cuda is not installed ({INSTALL})"
    from numba import cuda

    if cuda.is_available():
        return None
    try:
        count = len(cuda.list_devices())
    except Exception as exc:  # CudaSupportError: no driver, or it failed to start
        return f"no CUDA GPU found ({_one_line(exc)})"
    if count == 0:
        return "no CUDA GPU found (the driver sees none)"
    return "no usable CUDA GPU found (numba.cuda.is_available() is false; see `numba -s`)"


def require_cuda() -> None:
    """Raise :class:`~rbcsph.errors.InputError` (one line) when :func:`cuda_ready` gives a reason."""
    why = cuda_ready()
    if why is not None:
        from rbcsph.errors import InputError

        raise InputError(f'solver.device = "cuda": {why}; run on the CPU (solver.device = "cpu", the default: '
                         f"--device cpu), or on a machine with an NVIDIA GPU, its driver and {INSTALL}")
