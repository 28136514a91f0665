"""The ``--set KEY=VALUE`` overrides of a case: parsing them and setting them in the TOML data.

KEY is the TOML path of a key (``solver.dt``, ``fluid[0].spacing``, ``tank.size[2]``; ``fluid.0.spacing``
too); VALUE is read as a TOML value and, if it is not one, taken as a string (``solver.kernel=quintic``).
The key is checked against the models (:mod:`rbcsph.config.keypaths`) before it is set: a key the models do
not have, an index past the end of an array, or a key below a value that is not a table is refused with a
one-line :class:`~rbcsph.errors.InputError` naming the override. The value is checked later, with the whole
case (:func:`rbcsph.config.case_files.case_from_dict`).
"""

from __future__ import annotations

import re
import tomllib
from typing import Any, Union

from pydantic import BaseModel

from rbcsph.config.keypaths import dotted, fixed_tuple, is_sequence, model_of
from rbcsph.config.messages import unknown_key
from rbcsph.config.models import Case
from rbcsph.errors import InputError

_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")
_SYNTAX = "expected KEY=VALUE, e.g. solver.dt=5e-5 or fluid[0].spacing=0.01"

#: A key path: ``('fluid', 0, 'spacing')``.
Key = tuple[Union[str, int], ...]


def parse_override(text: str) -> tuple[Key, Any]:
    """``'fluid[0].spacing=0.01'`` -> ``(('fluid', 0, 'spacing'), 0.01)``."""
    if not isinstance(text, str) or "=" not in text:
        raise InputError(f"bad override '{text}': {_SYNTAX}")
    left, right = text.split("=", 1)
    parts: list[str | int] = []
    for segment in left.strip().split("."):
        m = _SEGMENT.match(segment.strip())
        if m is None:
            if segment.strip().isdigit() and parts:  # fluid.0.spacing, the dotted form of fluid[0]
                parts.append(int(segment))
                continue
            raise InputError(f"bad override '{text}': '{segment.strip()}' is not a key; {_SYNTAX}")
        parts.append(m.group(1))
        parts.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return tuple(parts), parse_value(right.strip())


def parse_value(text: str) -> Any:
    """A TOML value (``5e-5``, ``true``, ``[1, 2, 3]``, ``"a b"``, ``{alpha = 0.1}``), else the string."""
    try:
        doc = tomllib.loads(f"v = {text}")
    except tomllib.TOMLDecodeError:
        return text
    return doc["v"] if list(doc) == ["v"] else text


def apply_override(data: dict, key: Key, value: Any, text: str) -> None:
    """Set ``data`` at ``key`` after checking the key against the models of :mod:`rbcsph.config.models`."""
    model: type[BaseModel] | None = Case
    annotation: Any = None
    node: Any = data
    for depth, part in enumerate(key):
        here = dotted(key[:depth + 1])
        last = depth == len(key) - 1
        if isinstance(part, str):
            if model is None:
                raise InputError(f"--set {text}: '{dotted(key[:depth])}' is not a table, it has no key '{part}'")
            if part not in model.model_fields:
                raise InputError(f"--set {text}: {unknown_key(here, part, model)}")
            annotation = model.model_fields[part].annotation
            if last:
                node[part] = value
                return
            model = model_of(annotation)
            if part not in node:
                if model is None or is_sequence(annotation):
                    raise InputError(f"--set {text}: '{here}' is not set in the case, so it has no items; "
                                     f"give the whole value, e.g. {here}=[...]")
                node[part] = {}
            node = node[part]
            if model is not None and not is_sequence(annotation) and not isinstance(node, dict):
                raise InputError(f"--set {text}: '{here}' is not a table in the case")
        else:
            if not (is_sequence(annotation) or fixed_tuple(annotation)):
                raise InputError(f"--set {text}: '{dotted(key[:depth])}' is not an array, it has no [{part}]")
            if not isinstance(node, list) or part >= len(node):
                size = len(node) if isinstance(node, list) else 0
                raise InputError(f"--set {text}: '{here}' does not exist ('{dotted(key[:depth])}' has "
                                 f"{size} item(s), from [0])")
            annotation = None
            if last:
                node[part] = value
                return
            node = node[part]
            if model is not None and not isinstance(node, dict):
                raise InputError(f"--set {text}: '{here}' is not a table in the case")
