"""The wall fields of walls at rest on the device: gamma_a, grad gamma_a and the hydrostatic wall moment H_a of
every particle from the analytic wall integrals, grid-strided over the particles.

The kernel calls :func:`rbcsph.walls.fields.wall_fields_particle`, the particle body of the CPU loop
:func:`rbcsph.walls.fields.wall_fields` (through :func:`rbcsph.gpu.target.shared`), so both targets compute
the same integrals from one source; :class:`DeviceWalls` holds on the device what it reads (the tank box, the
obstacles' union as signed boxes, the kernel's wall tables, gravity), copied once.
"""

from __future__ import annotations

import numpy as np
from numba import cuda

from rbcsph.gpu.target import BLOCK, blocks, shared
from rbcsph.walls.fields import face_gravity, wall_fields_particle

_wall_fields_particle = shared(wall_fields_particle)


@cuda.jit
def wall_fields_kernel(pos, h, lo_t, hi_t, boxes, signs, tab, gvec, g_faces, no_face, no_box, gamma, grad, hydro):
    """gamma[a], grad[a], hydro[a] of every particle a (:func:`rbcsph.walls.fields.wall_fields_particle`)."""
    for a in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        _wall_fields_particle(a, pos, h, lo_t, hi_t, boxes, signs, tab, gvec, g_faces, no_face, no_box, gamma,
                              grad, hydro)


class DeviceWalls:
    """The walls at rest of a run (``sim.walls``, a :class:`rbcsph.walls.system.WallsAtRest` with the
    boundary-integral model) on the device: :meth:`fields` gives what ``WallsAtRest.fields`` gives on the CPU
    (:meth:`rbcsph.walls.integral_walls.WallGeometry.fields` without a shift), bit for bit."""

    def __init__(self, walls):
        from rbcsph.walls.system import WallsAtRest

        if type(walls) is not WallsAtRest or walls.geometry is None:
            raise TypeError("the device wall fields are those of walls at rest with the boundary-integral model, "
                            f"not of {type(walls).__name__}"
                            + (" with the paper's walls" if walls.geometry is None else ""))
        geo, tab = walls.geometry, walls.tables
        gvec = np.asarray(walls.gravity, dtype=float)
        self.lo_t = cuda.to_device(np.ascontiguousarray(geo.tank[0:3]))
        self.hi_t = cuda.to_device(np.ascontiguousarray(geo.tank[3:6]))
        self.boxes = cuda.to_device(np.ascontiguousarray(geo.union_boxes))
        self.signs = cuda.to_device(np.ascontiguousarray(geo.union_signs))
        #: the wall tables (:class:`rbcsph.walls.integrals.WallTables`) with their arrays on the device
        self.tables = tab._replace(**{name: cuda.to_device(np.ascontiguousarray(value))
                                      for name, value in tab._asdict().items() if isinstance(value, np.ndarray)})
        self.gvec = cuda.to_device(gvec)
        self.g_faces = cuda.to_device(np.ascontiguousarray(face_gravity(tab, gvec)))
        self.no_face = cuda.to_device(np.zeros((6, 3)))
        self.no_box = cuda.to_device(np.zeros((1, 6, 3)))

    def arguments(self, d_pos, d_h, d_gamma, d_grad, d_hydro) -> tuple:
        """The arguments of :func:`wall_fields_kernel` for these particle arrays."""
        return (d_pos, d_h, self.lo_t, self.hi_t, self.boxes, self.signs, self.tables, self.gvec, self.g_faces,
                self.no_face, self.no_box, d_gamma, d_grad, d_hydro)

    def fields(self, d_pos, d_h, d_gamma, d_grad, d_hydro) -> None:
        """Fill ``d_gamma`` (N,), ``d_grad`` (N, 3) [1/m] and ``d_hydro`` (N, 3) [m/s^2] for the particles at
        ``d_pos`` (N, 3) with smoothing lengths ``d_h`` (N,) (device arrays)."""
        n = d_pos.shape[0]
        wall_fields_kernel[blocks(n), BLOCK](*self.arguments(d_pos, d_h, d_gamma, d_grad, d_hydro))
