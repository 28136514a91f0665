r"""Packing the initial lattice against the wall integrals (``solver.pack_iterations``; beyond the paper).

With the boundary-integral walls a fluid at rest on the cubic lattice is not in equilibrium: the lattice
sum :math:`\mathbf{S}_a = \sum_b V_b \nabla W_{ab}` of a particle within reach of a wall differs from the
analytic :math:`\nabla\gamma_a` by a few per cent (docs/formulation.md, "What is left: lattice
quadrature"), and in the symmetric pressure term that difference is multiplied by the particle's whole
pressure,

.. math:: \mathbf{r}_a = -\frac{2 P_a}{\rho_a}\,\frac{\mathbf{S}_a - \nabla\gamma_a}{\gamma_a}

(the part of the pressure and wall terms that a constant pressure :math:`P_a` gives; zero in the continuum
limit). In still water it is 10-100 times the error of the rest of the pressure term (the hydrostatic
variation, of order :math:`\rho g h`): at 20^3, t = 0, the floor layer is pulled into the floor at
-7 m/s^2, the layer above pushed up at +9 m/s^2, the layers touching a side wall pushed into it at up to
6 m/s^2 (``python tools/still_water_map.py 20``). The collisions hold those particles at one radius from
the wall, so the walls' collisions, not the pressure, carry that part of the weight, and the floor layer's
pressure is low by about that share of the column's weight (-4.4 % at 20^3).

Before t = 0 the particles are therefore moved, with their pressures fixed, until :math:`\mathbf{r}_a`
vanishes (the "packing" of Colagrossi et al. 2012, with the constant background pressure of that method
replaced by each particle's own initial pressure, so that the free surface held at P = 0 and the
particles near it, at small pressure, barely move): a damped pseudo-dynamics
:math:`\mathbf{u} \leftarrow \beta(\mathbf{u} + \tau\mathbf{r}_a)`, :math:`\mathbf{x} \leftarrow \mathbf{x}
+ \tau\mathbf{u}` through the collision engine (CR = CF = 0: every centre stays at least the radius from
every wall), :math:`\tau = 0.25\,h/\sqrt{P_{max}/\rho_0}`, :math:`\beta = 0.8`. The particles held at
P = 0 do not move. Off by default (``solver.pack_iterations = 0``): measured in docs/validation.md section
17, it removes most of the residual in 100 iterations but does not converge (after 300 the lattice starts to
rearrange and the residual grows again), and it spoils the dam break's front (0.32 a against 0.06 a at
22.8 mm). Afterwards the density of each moved particle is set to the Tait density of its
pressure carried hydrostatically to its new place, :math:`P_a + \rho_0\,\mathbf{g}\cdot(\mathbf{x}_a^{new}
- \mathbf{x}_a)` (standard form; in the modified form the density stays :math:`\rho_0`), and the velocities
stay zero.
"""

from __future__ import annotations

import math

import numpy as np

from rbcsph.walls import collisions as walls
from rbcsph.physics.rates import PRESSURE_OWN_BIT, WALL_PRESSURE_BIT, RateArrays, WallFields, compute_rates

__all__ = ["own_pressure_residual", "pack"]

#: pseudo-time step of the packing in units of h / sqrt(P_max / rho0), and the damping per iteration
PACK_STEP = 0.25
PACK_DAMPING = 0.8


def own_pressure_residual(sim) -> np.ndarray:
    """r_a (N, 3) [m/s^2] of the module docstring at the present positions, internal order: the pressure
    term and the wall pressure term of a constant pressure P_a around each particle (its own part twice:
    the neighbours' part of a constant field is the same), without the wall moment."""
    part, nbr, fields = sim.rate_inputs()
    st = sim.state
    no_moment = WallFields(fields.gamma, fields.grad, np.zeros_like(fields.hydro))
    out = RateArrays(np.empty(st.n), np.empty((st.n, 3)), np.empty(st.n), np.zeros(st.n, np.uint8))
    residual = np.zeros((st.n, 3))
    for bits in (PRESSURE_OWN_BIT, PRESSURE_OWN_BIT | WALL_PRESSURE_BIT):
        compute_rates(part, nbr, sim.params._replace(enabled=bits, alpha=0.0, ap_epsilon=0.0), out,
                      walls=no_moment)
        residual += out.acc
    return residual


def pack(sim, iterations: int) -> float:
    """Pack the particles of ``sim`` (at t = 0) for ``iterations`` iterations (see the module docstring);
    returns the largest |r_a| left [m/s^2] of the particles that may move (those touching a wall keep
    the part the collisions hold)."""
    st = sim.state
    if iterations <= 0 or sim.wall_geometry is None:
        return 0.0
    s = sim.case.solver
    rho0 = sim.case.physics.rho0
    p0 = sim.rate_inputs()[0].p.copy()
    p_max = max(float(np.max(np.abs(p0))), 1e-12)
    tau = PACK_STEP * float(np.min(st.h)) / math.sqrt(p_max / rho0)
    free = st.p_fixed == 0
    start = st.pos.copy()
    vel = np.zeros_like(st.pos)
    ncoll = np.zeros(st.n, dtype=np.int32)
    g = np.asarray(sim.case.physics.gravity, dtype=float) if s.formulation == "standard" else np.zeros(3)

    def carry_density():
        p_new = p0 + rho0 * ((st.pos - start) @ g)
        rho = rho0 * np.maximum(1.0 + p_new / sim.const.b, 1e-6) ** (1.0 / s.gamma)
        st.rho[free] = rho[free]

    for _ in range(iterations):
        a = own_pressure_residual(sim)
        a[~free] = 0.0
        vel = PACK_DAMPING * (vel + tau * a)
        walls.collide_particles(st.pos, vel, tau, sim.const.radius, sim.planes, sim.boxes, 0.0, 0.0,
                                s.max_collision_passes, ncoll)
    carry_density()
    left = own_pressure_residual(sim)
    left[~free] = 0.0
    sim.neighbours.invalidate()
    sim._rates_fresh = False
    return float(np.max(np.linalg.norm(left, axis=1))) if st.n else 0.0
