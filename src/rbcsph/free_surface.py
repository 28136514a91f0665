"""Marking the free-surface particles at t = 0 (paper section 3.2: their pressure is kept at zero).

Rule (for fluid that starts on a lattice of spacing ``dx``): particle *a* is on the free surface if, for at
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
