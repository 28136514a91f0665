"""Per-particle arrays of a run (state and work arrays), and the checks of a state (NaN, blow-up).

``ParticleState`` groups the arrays so that functions take one object instead of fifteen arrays; the
Numba loops below take the arrays themselves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from rbcsph.jit import njit, pnjit, prange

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


@njit(inline="always")
def row_norm2(x, a):
    """|x_a|^2 = x_a0^2 + x_a1^2 + x_a2^2 of row ``a`` of an (N, 3) array (a speed^2, an acceleration^2)."""
    return x[a, 0] * x[a, 0] + x[a, 1] * x[a, 1] + x[a, 2] * x[a, 2]


@njit(inline="always")
def particle_valid(a, pos, vel, rho, h):
    """Whether particle a's position, velocity, density and h are finite and its density and h positive
    (the test of :func:`first_invalid`, and of the device check :func:`rbcsph.gpu.stages.limits_and_checks`)."""
    return (math.isfinite(pos[a, 0]) and math.isfinite(pos[a, 1]) and math.isfinite(pos[a, 2])
            and math.isfinite(vel[a, 0]) and math.isfinite(vel[a, 1]) and math.isfinite(vel[a, 2])
            and math.isfinite(rho[a]) and rho[a] > 0.0 and math.isfinite(h[a]) and h[a] > 0.0)


@pnjit
def first_invalid(pos, vel, rho, h):
    """Index of the first particle with a non-finite value or a non-positive density or h; -1 if none."""
    n = pos.shape[0]
    first = n
    for a in prange(n):
        first = min(first, n if particle_valid(a, pos, vel, rho, h) else a)
    return -1 if first == n else first


@pnjit
def fastest(vel):
    """Largest speed^2 of all particles (a reduction, no allocation)."""
    best = 0.0
    for a in prange(vel.shape[0]):
        best = max(best, row_norm2(vel, a))
    return best
