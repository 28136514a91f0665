"""The step's phase timers (``rbcsph bench`` reports their shares)."""

from __future__ import annotations

import time as _time
from contextlib import contextmanager
from dataclasses import dataclass


@dataclass
class StepTimers:
    """Wall time spent in each phase of the step [s] (for the benchmark): the neighbour search, the
    neighbour loops of the rates (with the equation of state and the rate modifiers), the wall integrals
    of the boundary-integral model, the collisions (the drift with the reflective walls), the rest."""

    neighbours: float = 0.0
    rates: float = 0.0
    wall_integrals: float = 0.0
    collisions: float = 0.0
    other: float = 0.0

    @contextmanager
    def phase(self, name: str):
        """Time the block into phase ``name``."""
        t0 = _time.perf_counter()
        try:
            yield
        finally:
            setattr(self, name, getattr(self, name) + _time.perf_counter() - t0)

    def as_dict(self) -> dict:
        return dict(neighbours=self.neighbours, rates=self.rates, wall_integrals=self.wall_integrals,
                    collisions=self.collisions, other=self.other)
