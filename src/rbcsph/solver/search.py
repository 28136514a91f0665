"""The run's neighbour search: when the particles are re-sorted by cell, when the Verlet list is rebuilt, and
how wide each particle's skin is (the list itself, cell-linked and sorted by cell: :mod:`rbcsph.solver.neighbours`).

Every pair within the support of its own h_ab = (h_a + h_b) / 2 is listed: the reach of particle a is
support h_a / 2. Which pairs the list carries beyond the support, and when it is rebuilt, never changes a
result; the periodic re-sort uses the build's cell size, so the order of the sums, hence the round-off, moves
with the skin (docs/performance.md).
"""

from __future__ import annotations

import numpy as np

from rbcsph.physics.rates import Neighbours
from rbcsph.solver.neighbours import VerletList, cell_order, speed_skin
from rbcsph.solver.state import ParticleState

#: Particles are re-sorted by cell (memory locality) every this many steps.
REORDER_EVERY = 100
#: A particle's neighbour-list skin lasts about this many steps at its speed at the build (fast particles
#: get a wider skin, so that a few droplets do not force a rebuild every other step) ...
SKIN_LOOKAHEAD = 5
#: ... up to this many initial spacings.
SKIN_MAX = 1.0


def particle_skin(nb: VerletList, st: ParticleState, dt: float, spacing: float) -> np.ndarray:
    """Skin of each particle for the next build: enough for SKIN_LOOKAHEAD steps at its present speed, at
    least the list's smallest skin (``solver.skin``) and at most SKIN_MAX spacings
    (:func:`rbcsph.solver.neighbours.speed_skin`)."""
    skin = st.scratch("skin", st.h)
    smin = nb.skin
    speed_skin(st.vel, dt, SKIN_LOOKAHEAD, smin, max(smin, SKIN_MAX * spacing), skin)
    return skin


def ensure_neighbours(nb: VerletList, st: ParticleState, h: np.ndarray, support: float, dt: float,
                      spacing: float) -> None:
    """Make the list hold every pair within the support of ``h`` (the smoothing lengths the next loop uses:
    they may have moved since the last check), rebuilding it if the skin no longer covers them."""
    reach = st.scratch("reach", st.h)
    np.multiply(h, 0.5 * support, out=reach)
    if nb.needs_rebuild(st.pos, reach=reach):
        nb.update(st.pos, reach=reach, skin=particle_skin(nb, st, dt, spacing))


def refresh_neighbours(nb: VerletList, st: ParticleState, step: int, support: float, dt: float,
                       spacing: float) -> None:
    """The neighbour stage of a step: every REORDER_EVERY steps the particles re-sorted by cell (the build's
    own cell size, so that rows come out sorted without work; the schedule depends on the step number only,
    so that a resumed run re-sorts exactly when the original did), then :func:`ensure_neighbours`."""
    if step % REORDER_EVERY == 0:
        reach = st.scratch("reach", st.h)
        np.multiply(st.h, 0.5 * support, out=reach)
        skin = particle_skin(nb, st, dt, spacing)
        st.permute(cell_order(st.pos, 2.0 * float(np.max(reach + 0.5 * skin))))
        nb.invalidate()
    ensure_neighbours(nb, st, st.h, support, dt, spacing)


def neighbours_covering(nb: VerletList, pos: np.ndarray, h: np.ndarray, support: float) -> Neighbours:
    """The run's list ``nb`` if it holds every pair within the support of ``h`` at ``pos`` (it does inside a
    step), else a fresh one; ``nb`` is not touched."""
    reach = 0.5 * support * h
    if not nb.needs_rebuild(pos, reach=reach):
        return Neighbours(nb.offsets, nb.indices)
    own = VerletList(skin=0.0)
    own.update(pos, reach=reach)
    return Neighbours(own.offsets, own.indices)
