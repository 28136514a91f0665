"""What a run gives out per particle, in the particles' original order: the output fields (ParaView, HDF5,
analyses) and the rates of a state (:meth:`rbcsph.solver.simulation.Simulation.rates`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rbcsph.physics.free_surface import free_surface_height
from rbcsph.physics.modifiers import update_pressure


def particle_fields(st, case, const, surface: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Output fields of the state ``st`` in the original particle order (``ids`` 0..N-1), SI units: position,
    velocity, speed, density, smoothing length, the free-surface mark (``surface``, internal order, where
    given: the surface detected now; else the particles held at P = 0), the collisions of the last step, the
    kernel-correction flag, and both pressures: P and the modified P_mod = P - rho0 g (H - z), H the initial
    free-surface height (the one of them the solver does not carry is derived from the other)."""
    order = np.argsort(st.ids, kind="stable")
    speed = np.sqrt(np.einsum("ij,ij->i", st.vel, st.vel))
    p = np.empty_like(st.rho)
    update_pressure(st.rho, st.p_fixed, case.physics.rho0, const.b, case.solver.gamma, const.p_min, p)
    out = {
        "velocity": st.vel[order], "speed": speed[order], "density": st.rho[order],
        "smoothing_length": st.h[order], "free_surface": (st.p_fixed if surface is None else surface)[order].astype(np.int32),
        "collisions": st.ncoll[order], "kernel_corrected": st.corrected[order].astype(np.int32),
    }
    pos = st.pos[order]
    hydro = case.physics.rho0 * const.g * (free_surface_height(case) - pos[:, 2])
    if case.solver.formulation == "modified":
        out["modified_pressure"] = p[order]
        out["pressure"] = p[order] + hydro
    else:
        out["pressure"] = p[order]
        out["modified_pressure"] = p[order] - hydro
    out["position"] = pos
    return out


@dataclass(frozen=True)
class Rates:
    """The rates of change of a state (:meth:`Simulation.rates`), per particle in the order of t = 0 (as
    :meth:`Simulation.fields`), SI units: ``acceleration`` (N, 3) [m/s^2], ``density_rate`` (N,)
    [kg/m^3/s], ``smoothing_length_rate`` (N,) [m/s], ``pressure`` (N,) [Pa] the forces used (P_mod in the
    modified form), ``kernel_corrected`` (N,) bool (the kernel gradient was corrected), ``position`` (N, 3)
    [m] where they were evaluated."""

    acceleration: np.ndarray
    density_rate: np.ndarray
    smoothing_length_rate: np.ndarray
    pressure: np.ndarray
    kernel_corrected: np.ndarray
    position: np.ndarray
