"""Time integration: the kicks that update velocity, density and smoothing length.

The drift (the position update) is done by the collision engine, :func:`rbcsph.walls.collisions.collide_particles`,
which moves each centre by ``vel * dt`` and reflects it at the walls (paper section 2): positions are never
updated anywhere else, so no particle can cross a wall.

- ``euler`` (the paper's first-order method, default), in the symplectic-Euler order:
  ``rho += dt drho(x_n, v_n, h_n);  v += dt a(x_n, v_n, rho_{n+1}, h_n);  h += dt dh;  x += dt v_{n+1}``
  (with reflections); with ``solver.pair_cache = "off"`` h is advanced before the forces, which then use
  ``h_{n+1}`` (and cannot reuse the kernel values of the density sweep). Every update is first order and explicit, but each uses the newest values: the
  forces see the updated density and the centres move with the updated velocity (the collision engine
  needs one velocity for the whole step). Updating density and velocity both from the old state (forward
  Euler proper) is unconditionally unstable for sound waves — the amplification factor of an acoustic
  mode is sqrt(1 + (omega dt)^2) > 1 — and was seen to blow the paper's dam break up at t ~ 0.02 s; the
  ordered form is stable for omega dt < 2 (Leimkuhler & Reich 2004).
- ``symplectic`` (second order, beyond the paper): kick-drift-kick leapfrog with one rate evaluation per
  step: ``v += dt/2 a_n; x += dt v; (rates at x_{n+1} with v, rho predicted to t_{n+1}); v += dt/2 a_{n+1}``,
  and likewise for rho and h.
"""

from __future__ import annotations

from rbcsph.jit import njit, pnjit, prange


@njit(inline="always")
def kick_particle(a, vel, rho, h, acc, drho, dh, dt):
    """Particle a: v += dt a, rho += dt drho, h += dt dh (the body of :func:`kick`, and of its CUDA kernel
    :func:`rbcsph.gpu.stages.kick`)."""
    vel[a, 0] += dt * acc[a, 0]
    vel[a, 1] += dt * acc[a, 1]
    vel[a, 2] += dt * acc[a, 2]
    rho[a] += dt * drho[a]
    h[a] += dt * dh[a]


@pnjit
def kick(vel, rho, h, acc, drho, dh, dt):
    """v += dt a, rho += dt drho, h += dt dh (in place; dt may be a half step)."""
    for a in prange(vel.shape[0]):
        kick_particle(a, vel, rho, h, acc, drho, dh, dt)


@njit(inline="always")
def predict_particle(a, vel, rho, h, acc, drho, dh, dt, vel_out, rho_out, h_out):
    """Particle a: vel_out = vel + dt a, and likewise rho and h (the body of :func:`predict`, and of its
    CUDA kernel :func:`rbcsph.gpu.stages.predict`)."""
    vel_out[a, 0] = vel[a, 0] + dt * acc[a, 0]
    vel_out[a, 1] = vel[a, 1] + dt * acc[a, 1]
    vel_out[a, 2] = vel[a, 2] + dt * acc[a, 2]
    rho_out[a] = rho[a] + dt * drho[a]
    h_out[a] = h[a] + dt * dh[a]


@pnjit
def predict(vel, rho, h, acc, drho, dh, dt, vel_out, rho_out, h_out):
    """vel_out = vel + dt a, and likewise rho and h (the predictor of the symplectic scheme)."""
    for a in prange(vel.shape[0]):
        predict_particle(a, vel, rho, h, acc, drho, dh, dt, vel_out, rho_out, h_out)


@pnjit
def kick_velocity(vel, acc, dt):
    """v += dt a (in place)."""
    for a in prange(vel.shape[0]):
        vel[a, 0] += dt * acc[a, 0]
        vel[a, 1] += dt * acc[a, 1]
        vel[a, 2] += dt * acc[a, 2]


@pnjit
def kick_scalar(x, rate, dt):
    """x += dt rate (in place): one per-particle field, e.g. rho or h."""
    for a in prange(x.shape[0]):
        x[a] += dt * rate[a]


@pnjit
def kick_density(rho, h, drho, dh, dt):
    """rho += dt drho, h += dt dh (in place)."""
    for a in prange(rho.shape[0]):
        rho[a] += dt * drho[a]
        h[a] += dt * dh[a]
