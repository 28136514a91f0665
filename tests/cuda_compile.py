"""Compile CUDA kernels for a real GPU without one: the check that the simulator cannot make.

Numba's CUDA simulator runs a kernel's Python source, so it does not see what the CUDA target cannot compile
(a heap allocation, an unsupported call). :func:`compile_errors` compiles kernels to PTX for compute capability
9.0 (an H100) with NVVM, which needs the CUDA toolkit's compiler (the ``nvidia-nvvm`` wheel of
``numba-cuda[cu13]``) but no GPU and no driver, in a subprocess with the simulator off. numba-cuda asks the
current device for its compute capability when it compiles a called function; the subprocess answers 9.0.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

_SCRIPT = r'''
import importlib, json, sys, types
import numba.cuda.dispatcher as dispatcher
dispatcher.get_current_device = lambda: types.SimpleNamespace(compute_capability=(9, 0))
from numba import cuda, typeof
try:
    from numba.cuda.cudadrv import nvvm
    nvvm.NVVM()
except Exception as exc:
    print(json.dumps({"__skip__": f"no NVVM: {exc}"}))
    sys.exit(0)
module, name = sys.argv[1].split(":")
examples = getattr(importlib.import_module(module), name)()
out = {}
for key, (kernel, args) in examples.items():
    try:
        cuda.compile_ptx(kernel.py_func, tuple(typeof(a) for a in args), cc=(9, 0))
        out[key] = None
    except Exception as exc:
        out[key] = f"{type(exc).__name__}: {str(exc)[:2000]}"
print(json.dumps(out))
'''


def compile_errors(builder: str, timeout: float = 900) -> dict[str, str | None]:
    """``{kernel name: None, or the compiler's error}`` for the kernels that ``builder`` (``"module:function"``,
    importable from the tests folder; it returns ``{name: (kernel, example NumPy arguments)}``) gives;
    skips the test when NVVM is not installed."""
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="0")
    tests = str(Path(__file__).parent)
    env["PYTHONPATH"] = os.pathsep.join([tests, env.get("PYTHONPATH", "")])
    done = subprocess.run([sys.executable, "-c", _SCRIPT, builder], capture_output=True, text=True, env=env,
                          timeout=timeout)
    if done.returncode != 0:
        raise AssertionError(f"the compile check failed to run:\n{done.stderr[-4000:]}")
    result = json.loads(done.stdout.strip().splitlines()[-1])
    if "__skip__" in result:
        pytest.skip(result["__skip__"])
    return result
