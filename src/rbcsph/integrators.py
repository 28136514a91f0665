"""Time integration: the kicks that update velocity, density and smoothing length.

The drift (the position update) is done by the collision engine, :func:`rbcsph.walls.collide_particles`,
which moves each centre by ``vel * dt`` and reflects it at the walls (paper section 2): positions are never
updated anywhere else, so no particle can cross a wall.

- ``euler`` (the paper's first-order method, default):
  ``v += dt a(t_n);  rho += dt drho(t_n);  h += dt dh(t_n);  x += dt v`` (with reflections).
  The position moves with the updated velocity (semi-implicit Euler): the collision engine needs one
  velocity for the whole step, and this variant is stable for the oscillations of a weakly compressible
  fluid where the fully explicit one is not (Leimkuhler & Reich 2004).
- ``symplectic`` (second order, beyond the paper): kick-drift-kick leapfrog with one rate evaluation per
  step: ``v += dt/2 a_n; x += dt v; (rates at x_{n+1} with v, rho predicted to t_{n+1}); v += dt/2 a_{n+1}``,
  and likewise for rho and h.
"""

from __future__ import annotations

from rbcsph.jit import pnjit, prange


@pnjit
def kick(vel, rho, h, acc, drho, dh, dt):
    """v += dt a, rho += dt drho, h += dt dh (in place; dt may be a half step)."""
    for a in prange(vel.shape[0]):
        vel[a, 0] += dt * acc[a, 0]
        vel[a, 1] += dt * acc[a, 1]
        vel[a, 2] += dt * acc[a, 2]
        rho[a] += dt * drho[a]
        h[a] += dt * dh[a]


@pnjit
def predict(vel, rho, h, acc, drho, dh, dt, vel_out, rho_out, h_out):
    """vel_out = vel + dt a, and likewise rho and h (the predictor of the symplectic scheme)."""
    for a in prange(vel.shape[0]):
        vel_out[a, 0] = vel[a, 0] + dt * acc[a, 0]
        vel_out[a, 1] = vel[a, 1] + dt * acc[a, 1]
        vel_out[a, 2] = vel[a, 2] + dt * acc[a, 2]
        rho_out[a] = rho[a] + dt * drho[a]
        h_out[a] = h[a] + dt * dh[a]
