"""The free surface held at P = 0 (paper section 3.2): marking its particles at t = 0, holding them, and
their kernel-gradient correction.

- **Marking** (:func:`mark_free_surface`, once, at set-up).
- **Holding** (``solver.free_surface_zero_pressure``): a marked particle's pressure is 0 and its density
  and h do not change (:func:`hold_surface_density`); both are applied in the rate-modifier stage
  (:mod:`rbcsph.modifiers`). The free surface of eq. (1), H, is then the centres of the top layer
  (:func:`free_surface_height`).
- **Correction** (``solver.kernel_correction = "free-surface"``): the marked particles get the corrected
  kernel gradient L^-1 grad W (:func:`surface_correction_flags`). In the symmetric form a particle at
  P = 0 feels only its neighbours' part of the pressure gradient, half of it where the free surface cuts
  its support; corrected, a linear pressure is exact there. With the boundary-integral wall model these
  particles get neither the wall terms nor the division by gamma (their corrected gradient completes the
  support cut by the walls and the surface together; :mod:`rbcsph.equations`). The density sweep needs no
  correction for them: their density rate is held (:func:`density_sweep_needs_correction`).

Marking rule
(for fluid that starts on a lattice of spacing ``dx``): particle *a* is on the free surface if, for at
least one of the 26 lattice directions **e** (faces, edges and corners of the unit cube), the site
**x**_a + dx **e** is empty — no particle within dx/2 of it — and that site is inside the domain, i.e. at
least one particle radius away from every wall and outside every obstacle. A site beyond a wall is not
"empty space": with reflective walls there are no wall particles, so a truncated kernel support next to a
wall must not be mistaken for a free surface. This is done once, with ``scipy.spatial.cKDTree`` (not a hot
loop).
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.spatial import cKDTree

from rbcsph.geometry import clearance_mask
from rbcsph.jit import pnjit, prange


_DIRECTIONS = np.array([d for d in itertools.product((-1, 0, 1), repeat=3) if any(d)], dtype=float)


_TOL = 1e-9  # metres: a site this much closer than the radius to a wall still counts as inside


def _inside_domain(points: np.ndarray, radius: float, planes: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """True where a point is at least ``radius`` (minus a small tolerance) inside every wall."""
    near = np.empty(len(points), dtype=np.bool_)
    clearance_mask(np.ascontiguousarray(points, dtype=np.float64), float(radius),
                   np.ascontiguousarray(planes, dtype=np.float64).reshape(-1, 6),
                   np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 6), _TOL, near)
    return ~near


def mark_free_surface(pos: np.ndarray, spacing: float, radius: float, planes: np.ndarray,
                      boxes: np.ndarray | None = None) -> np.ndarray:
    """Boolean mask of the free-surface particles (see the module docstring for the rule)."""
    pos = np.asarray(pos, dtype=float)
    n = len(pos)
    if n == 0:
        return np.zeros(0, dtype=bool)
    boxes = np.zeros((0, 6)) if boxes is None else np.asarray(boxes, dtype=float)
    tree = cKDTree(pos)
    surface = np.zeros(n, dtype=bool)
    for e in _DIRECTIONS:
        sites = pos + spacing * e
        # only sites inside the domain can make a free surface, and only particles not yet marked need
        # the query (the queries are most of the set-up time of a large case: 13 s at 10^6 particles)
        ask = ~surface & _inside_domain(sites, radius, planes, boxes)
        dist, _ = tree.query(sites[ask], k=1, distance_upper_bound=0.5 * spacing, workers=-1)
        surface[np.flatnonzero(ask)[~np.isfinite(dist)]] = True
    return surface


def surface_correction_flags(p_fixed: np.ndarray, correct: np.ndarray) -> None:
    """``correct[a] = 1`` for the marked free-surface particles (``kernel_correction = "free-surface"``)."""
    np.copyto(correct, p_fixed)


def density_sweep_needs_correction(kernel_correction: str) -> bool:
    """False for ``"free-surface"``: the corrected particles are those held at P = 0, whose density rate
    is then held, so in the density sweep their correction would only cost a neighbour pass (same
    results)."""
    return kernel_correction != "free-surface"


@pnjit
def hold_surface_density(drho, dh, rho, rho_new, p_fixed):
    """For the marked free-surface particles (pressure held at 0): no density or h rate, and
    ``rho_new`` (e.g. the Shepard-filtered density) replaced by ``rho``; the others untouched.

    A marked particle's density has no restoring force (its pressure does not depend on it), so left to
    the continuity equation it drifts without bound: in the paper's dam break one reached a negative
    density when the jet hit the far wall (t = 0.26 s, measured). It is therefore held at its initial value.
    """
    for a in prange(drho.shape[0]):
        if p_fixed[a]:
            drho[a] = 0.0
            dh[a] = 0.0
            rho_new[a] = rho[a]


def free_surface_height(case) -> float:
    """H of eq. (1): the top of the fluid, or the centres of its top layer when they are held at P = 0 [m]."""
    top = max(block.hi[2] for block in case.fluid)
    return top - 0.5 * case.spacing if case.solver.free_surface_zero_pressure else top
