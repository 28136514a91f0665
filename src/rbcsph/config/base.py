"""The base of every case model and the field types they share.

:class:`Frozen` models are frozen, refuse unknown keys, validate their defaults, refuse NaN and infinity,
and are strict (a number is a number, a flag a boolean: :mod:`rbcsph.config.models`). An :data:`Array` is
a TOML array (a list) or a tuple of strictly typed items, a :data:`Vec3` one of three floats.
"""

from __future__ import annotations

from typing import Annotated, TypeVar

from pydantic import BaseModel, ConfigDict, Strict

_T = TypeVar("_T")
#: An array: a TOML array (a list) or a tuple, of strictly typed items (``Strict(False)`` applies to the
#: container only, the items keep the models' strict mode).
Array = Annotated[tuple[_T, ...], Strict(False)]
Vec3 = Annotated[tuple[float, float, float], Strict(False)]

#: The most steps a run or an output interval may span (``solver.t_end / solver.dt``, ...;
#: checked by :func:`rbcsph.config.case_files.validate_case`). The cheapest step rbcsph takes (8 particles, one
#: thread) costs 0.19 ms (measured), so 1e9 steps is at least two days; the paper's dam break is 6,000
#: steps. Beyond it a run cannot end, and far beyond (1e308 s) the step count is not even a number.
MAX_STEPS = 10 ** 9
#: :data:`MAX_STEPS` as the field descriptions write it.
MAX_STEPS_TEXT = "1e9"


class Frozen(BaseModel):
    """A case model: frozen, strict, no unknown keys, no NaN or infinity, defaults validated."""

    model_config = ConfigDict(frozen=True, extra="forbid", validate_default=True, allow_inf_nan=False,
                              strict=True)
