"""Walking the case models by key path: ``('fluid', 0, 'spacing')`` or ``fluid[0].spacing`` to the model, the
field and the annotation there. Used by the ``--set`` parser (:mod:`rbcsph.config.overrides`) to check a key
before it is set, and by the error messages (:mod:`rbcsph.config.messages`) to name a key and say what it
takes."""

from __future__ import annotations

import types
import typing
from collections.abc import Sequence
from typing import Union

from pydantic import BaseModel

from rbcsph.config.models import Case


def dotted(loc: Sequence) -> str:
    """``('fluid', 0, 'spacing')`` -> ``'fluid[0].spacing'``."""
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _unwrap_optional(annotation):
    """``X`` of ``Optional[X]``; any other annotation as it is."""
    origin = typing.get_origin(annotation)
    if origin in (Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return annotation


def is_sequence(annotation) -> bool:
    """``tuple[X, ...]``: an array of any length."""
    annotation = _unwrap_optional(annotation)
    args = typing.get_args(annotation)
    return typing.get_origin(annotation) is tuple and len(args) == 2 and args[1] is Ellipsis


def fixed_tuple(annotation) -> int:
    """Length of ``tuple[A, B, C]`` (0 for anything else)."""
    annotation = _unwrap_optional(annotation)
    args = typing.get_args(annotation)
    if typing.get_origin(annotation) is tuple and args and Ellipsis not in args:
        return len(args)
    return 0


def model_of(annotation) -> type[BaseModel] | None:
    """The model of a field: ``Solver``, or the item model of ``tuple[FluidBlock, ...]``."""
    annotation = _unwrap_optional(annotation)
    if is_sequence(annotation):
        annotation = typing.get_args(annotation)[0]
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    return None


def model_at(loc: Sequence) -> type[BaseModel] | None:
    """The model of the table at key path ``loc`` (``('solver', 'shifting')``: ``Shifting``), None if none."""
    model: type[BaseModel] | None = Case
    for part in loc:
        if isinstance(part, int):
            continue
        if model is None or part not in model.model_fields:
            return None
        model = model_of(model.model_fields[part].annotation)
    return model


def field_at(loc: Sequence):
    """The pydantic field of the key at path ``loc`` (array indices skipped), None if none."""
    names = [p for p in loc if isinstance(p, str)]
    if not names:
        return None
    model = model_at(loc[:max(i for i, p in enumerate(loc) if isinstance(p, str))])
    return model.model_fields.get(names[-1]) if model is not None else None


def tuple_length(loc: Sequence) -> int:
    """The length of the fixed-length array at ``loc`` (``tank.size``: 3), 0 for any other key."""
    field = field_at(loc)
    return fixed_tuple(field.annotation) if field is not None else 0
