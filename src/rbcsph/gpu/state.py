"""The particle arrays of a run on the GPU: the state, the predictor's, the wall fields and the rates' work.

The layout and dtypes are those of :class:`rbcsph.solver.state.ParticleState` (``pos``, ``vel`` (N, 3) float64,
``ids`` int64, ...), in the device's order (sorted by cell, :mod:`rbcsph.gpu.cells`): the host state is a copy
of them in the same order, ``ids`` saying which particle each row is, as on the CPU after a re-sort. Every
array is allocated once, when the run is set up; :attr:`DeviceState.nbytes` is what the run holds on the device.
"""

from __future__ import annotations

import numpy as np
from numba import cuda

from rbcsph.physics.rates import N_TERMS
from rbcsph.solver.state import ParticleState

#: The host state's arrays that the device keeps and copies back for output (its restart set, the pressure,
#: the collisions of the last step).
HOST_FIELDS = ("ids", "pos", "vel", "rho", "h", "mass", "p_fixed", "acc", "drho", "dh", "p", "ncoll")
#: The arrays a sort by cell carries along: everything that lives from one step to the next, and the
#: predicted state (the sort comes after the prediction, so its h sets the cells).
SORTED_FIELDS = ("ids", "pos", "vel", "rho", "h", "mass", "p_fixed", "acc", "drho", "dh", "ncoll",
                 "vel_p", "rho_p", "h_p")


class DeviceState:
    """The device arrays of one run (see the module docstring): those of :data:`HOST_FIELDS` by the same
    names, the predicted ``vel_p``, ``rho_p``, ``h_p``, the wall fields ``gamma``, ``grad``, ``hydro`` (and an
    empty ``flux``: walls at rest), the per-particle terms ``terms`` (N, N_TERMS), ``correct`` and
    ``corrected`` (uint8; no kernel-gradient correction on the device), ``rho_filtered`` and ``rho_hydro`` (the
    Shepard filter's) and ``no_list`` (an empty int64 array for the neighbour-list arguments of the shared
    functions)."""

    def __init__(self, state: ParticleState):
        n = state.n
        self.n = n
        self.arrays: dict[str, object] = {}
        for name in HOST_FIELDS:
            self._alloc(name, getattr(state, name).shape, getattr(state, name).dtype)
        for name, like in (("vel_p", "vel"), ("rho_p", "rho"), ("h_p", "h"), ("rho_filtered", "rho"),
                           ("rho_hydro", "rho"), ("gamma", "rho"), ("grad", "vel"), ("hydro", "vel")):
            self._alloc(name, self.arrays[like].shape, np.float64)
        self._alloc("terms", (n, N_TERMS), np.float64)
        self._alloc("correct", (n,), np.uint8)
        self._alloc("corrected", (n,), np.uint8)
        self.arrays["correct"].copy_to_device(np.zeros(n, dtype=np.uint8))
        self.arrays["flux"] = cuda.to_device(np.zeros(0))
        self.arrays["no_list"] = cuda.to_device(np.zeros(0, dtype=np.int64))
        self.upload(state)

    def _alloc(self, name: str, shape, dtype) -> None:
        self.arrays[name] = cuda.device_array(shape, dtype=dtype)

    def __getattr__(self, name: str):
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    @property
    def nbytes(self) -> int:
        """Bytes of particle arrays this run holds on the device (without the cells' and the kernels' own)."""
        return int(sum(a.nbytes for a in self.arrays.values()))

    def upload(self, state: ParticleState) -> None:
        """Copy the host state (its :data:`HOST_FIELDS`) to the device."""
        for name in HOST_FIELDS:
            self.arrays[name].copy_to_device(np.ascontiguousarray(getattr(state, name)))

    def download(self, state: ParticleState) -> None:
        """Copy the device's :data:`HOST_FIELDS` into the host state (new arrays in the device's order)."""
        for name in HOST_FIELDS:
            setattr(state, name, self.arrays[name].copy_to_host())

    def sorted_arrays(self) -> list:
        """The arrays a sort by cell permutes (:data:`SORTED_FIELDS`)."""
        return [self.arrays[name] for name in SORTED_FIELDS]
