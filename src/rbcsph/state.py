"""Per-particle arrays of a run (state and work arrays), and the loops that refresh derived fields.

``ParticleState`` groups the arrays so that functions take one object instead of fifteen arrays; the
Numba loops below take the arrays themselves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from rbcsph.eos import limit_tension, tait_pressure
from rbcsph.geometry import nearest_wall_distance
from rbcsph.jit import pnjit, prange

# fields saved in snapshots and restored on resume (in the solver's internal order)
STATE_FIELDS = ("ids", "pos", "vel", "rho", "h", "mass", "p_fixed", "acc", "drho", "dh")


@dataclass
class ParticleState:
    """All per-particle arrays (SI units). Internal order may be re-sorted by cell; ``ids`` maps back."""

    ids: np.ndarray          # (N,) int64: particle number at t = 0
    pos: np.ndarray          # (N, 3) centre of mass [m]
    vel: np.ndarray          # (N, 3) velocity [m/s]
    rho: np.ndarray          # (N,) density [kg/m^3]
    h: np.ndarray            # (N,) smoothing length [m]
    mass: np.ndarray         # (N,) mass [kg]
    p_fixed: np.ndarray      # (N,) uint8: 1 = free-surface particle marked at t = 0, pressure kept at 0
    p: np.ndarray = None     # (N,) gauge pressure used in the forces [Pa] (P_mod in the modified form)
    acc: np.ndarray = None   # (N, 3) acceleration [m/s^2]
    drho: np.ndarray = None  # (N,) density rate [kg/m^3/s]
    dh: np.ndarray = None    # (N,) smoothing-length rate [m/s]
    correct: np.ndarray = None    # (N,) uint8: kernel-gradient correction asked for
    corrected: np.ndarray = None  # (N,) uint8: correction applied (L not singular)
    ncoll: np.ndarray = None      # (N,) int32: wall collisions in the last step
    work: dict = field(default_factory=dict)  # scratch arrays (predictor, Shepard output)

    def __post_init__(self):
        n = len(self.ids)
        for name, shape, dtype in (("p", (n,), float), ("acc", (n, 3), float), ("drho", (n,), float),
                                   ("dh", (n,), float), ("correct", (n,), np.uint8),
                                   ("corrected", (n,), np.uint8), ("ncoll", (n,), np.int32)):
            if getattr(self, name) is None:
                setattr(self, name, np.zeros(shape, dtype=dtype))

    @property
    def n(self) -> int:
        return len(self.ids)

    def scratch(self, name: str, like: np.ndarray, shape: tuple | None = None) -> np.ndarray:
        """A work array kept between steps (allocated once), shaped like ``like`` or ``shape``."""
        arr = self.work.get(name)
        shape = like.shape if shape is None else shape
        if arr is None or arr.shape != shape:
            arr = np.empty(shape, dtype=like.dtype)
            self.work[name] = arr
        return arr

    def permute(self, perm: np.ndarray) -> None:
        """Re-order every per-particle array by ``perm`` (e.g. sorted by cell for memory locality)."""
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                setattr(self, f.name, np.ascontiguousarray(value[perm]))

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays needed to restart, by name (internal order)."""
        return {name: getattr(self, name) for name in STATE_FIELDS}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> "ParticleState":
        return cls(**{name: np.ascontiguousarray(arrays[name]) for name in STATE_FIELDS})


@pnjit
def update_pressure(rho, p_fixed, rho0, b, gamma, p_min, p):
    """p = Tait(rho), not below ``p_min`` (-inf: no floor; :func:`rbcsph.eos.limit_tension`), and 0 for the
    marked free-surface particles (paper 3.2)."""
    for a in prange(rho.shape[0]):
        p[a] = 0.0 if p_fixed[a] else limit_tension(tait_pressure(rho[a], rho0, b, gamma), p_min)


@pnjit
def flag_near_walls(pos, h, support, planes, boxes, mode, correct):
    """correct[a] = 1 where the kernel support of a reaches a wall or obstacle (mode 1) or always (mode 2)."""
    for a in prange(pos.shape[0]):
        if mode == 2:
            correct[a] = 1
            continue
        if mode == 0:
            correct[a] = 0
            continue
        near = nearest_wall_distance(pos[a, 0], pos[a, 1], pos[a, 2], planes, boxes) < support * h[a]
        correct[a] = 1 if near else 0


#: ``solver.kernel_correction`` -> the mode of :func:`correction_flags`.
CORRECTION_MODE = {"off": 0, "walls": 1, "all": 2, "free-surface": 3}


def correction_flags(mode, pos, h, support, planes, boxes, p_fixed, correct) -> None:
    """``correct[a] = 1`` for the particles that get the kernel-gradient correction: none (mode 0), those
    whose support reaches a wall (1), all (2), or the free-surface particles held at P = 0 (3,
    ``p_fixed``: the zero-pressure surface of paper 3.2, marked at t = 0)."""
    if mode == 3:
        np.copyto(correct, p_fixed)
    else:
        flag_near_walls(pos, h, support, planes, boxes, mode, correct)


@pnjit
def first_invalid(pos, vel, rho, h):
    """Index of the first particle with a non-finite value or a non-positive density or h; -1 if none."""
    n = pos.shape[0]
    first = n
    for a in prange(n):
        ok = (math.isfinite(pos[a, 0]) and math.isfinite(pos[a, 1]) and math.isfinite(pos[a, 2])
              and math.isfinite(vel[a, 0]) and math.isfinite(vel[a, 1]) and math.isfinite(vel[a, 2])
              and math.isfinite(rho[a]) and rho[a] > 0.0 and math.isfinite(h[a]) and h[a] > 0.0)
        first = min(first, n if ok else a)
    return -1 if first == n else first


@pnjit
def fastest(vel):
    """Largest speed^2 of all particles (a reduction, no allocation)."""
    best = 0.0
    for a in prange(vel.shape[0]):
        best = max(best, vel[a, 0] * vel[a, 0] + vel[a, 1] * vel[a, 1] + vel[a, 2] * vel[a, 2])
    return best


@pnjit
def freeze_marked_density(drho, dh, rho, rho_new, p_fixed):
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


@pnjit
def hold_at_tension_limit(drho, dh, rho, rho_min):
    """No further stretching at the tension limit: where ``rho <= rho_min`` (the density of the pressure
    floor, ``solver.tension_limit``) and the density is still falling, drho = dh = 0.

    Past its tension limit the fluid separates instead of stretching: the space that opens between the
    particles is void (air), not fluid at a lower density, so the continuity equation's expansion is not
    applied to the particle's density (nor its h). Compression (drho > 0) is untouched. Without this a
    particle that loses its neighbours keeps a density that follows its lost kernel sum down (to 0.46 rho0
    in the dam break); the droplet's equilibrium density rho0 then needs its particles much closer than
    their spacing, and it collapses on itself (docs/formulation.md, "Tension limit").
    """
    for a in prange(drho.shape[0]):
        if rho[a] <= rho_min and drho[a] < 0.0:
            drho[a] = 0.0
            dh[a] = 0.0
