"""Pydantic's validation errors as one line that names the key path, the value given and the rule broken,
and values written as TOML writes them (:func:`fmt`, :func:`num`), for every message of the case files.

A misspelt key or choice gets the closest known one (``did you mean 'spacing'?``), a strict type error says
what was given when it is a near miss (a string or a flag where a number is expected), and an error of a
value set with ``--set`` names that override.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping

import tomli_w
from pydantic import BaseModel

from rbcsph.config.keypaths import dotted, field_at, model_at, tuple_length

#: The rule of each strict type error of pydantic, by its type.
_TYPE_RULES = {
    "float_parsing": "must be a number", "float_type": "must be a number",
    "int_parsing": "must be an integer", "int_type": "must be an integer",
    "int_from_float": "must be an integer", "bool_parsing": "must be true or false",
    "bool_type": "must be true or false", "string_type": "must be a string",
    "tuple_type": "must be an array", "list_type": "must be an array",
    "model_type": "must be a table", "dict_type": "must be a table",
    "model_attributes_type": "must be a table", "finite_number": "must be a finite number",
}


def spurious(err) -> bool:
    """Whether a pydantic error repeats another and is left out of the message."""
    # pydantic also reports a too-short tuple when one of its items failed; the item's error says it all
    if err["type"] == "too_short":
        given = err.get("input")
        return isinstance(given, (list, tuple)) and len(given) >= err["ctx"]["min_length"]
    return False


def _type_rule(kind: str, given, field=None) -> str:
    """The rule of a strict type error, saying what was given when it is a near miss (a string or a flag
    where a number is expected). A number key that also takes one word (``json_schema_extra`` "or_string",
    e.g. ``solver.tension_limit = "off"``) says so."""
    rule = _TYPE_RULES.get(kind)
    if rule is None:
        return ""
    word = (field.json_schema_extra or {}).get("or_string") if field is not None else None
    if word and kind in ("float_type", "float_parsing"):
        if isinstance(given, str):
            return f'{rule} or "{word}", not the string {given!r}'
        rule = f'{rule} or "{word}"'
    if kind in ("float_type", "int_type", "float_parsing", "int_parsing"):
        if isinstance(given, bool):
            return f"{rule}, not true/false"
        if isinstance(given, str):
            return f"{rule}, not a string (write it without quotes)"
        if kind == "int_type" and isinstance(given, float):
            return f"{rule} (no decimal point)"
    if kind == "bool_type" and isinstance(given, (int, float, str)):
        return f"{rule} (a TOML boolean, without quotes), not {'a string' if isinstance(given, str) else 'a number'}"
    if kind == "string_type" and not isinstance(given, str):
        return f"{rule} (in quotes)"
    return rule


def explain(err, set_by: Mapping[str, str]) -> str:
    """One pydantic error as ``KEY = VALUE: RULE`` (or the model's own message, prefixed with its key), with
    ``(from --set OVERRIDE)`` when the key is within one of ``set_by`` (``{key path: override}``)."""
    loc = tuple(err["loc"])
    path = dotted(loc)
    kind = err["type"]
    ctx = err.get("ctx") or {}
    given = err.get("input")
    if kind == "extra_forbidden":
        message = unknown_key(path, loc[-1], model_at(loc[:-1]))
    elif kind == "missing" and loc and isinstance(loc[-1], int):
        parent = dotted(loc[:-1])
        message = f"{parent} = {fmt(given)}: needs {tuple_length(loc[:-1]) or 'more'} items"
    elif kind == "missing":
        field = field_at(loc)
        about = f" ({field.description})" if field is not None and field.description else ""
        message = f"missing key '{path}'{about}"
    elif kind == "value_error":
        text = str(ctx.get("error", err["msg"]))
        if path and not text.startswith(path.split(".")[0] + "."):
            joiner = "." if re.match(r"[a-z_]+(\[\w+\])* = ", text) else ": "
            text = f"{path}{joiner}{text}"
        message = text
    else:
        rule = {"greater_than": lambda: f"must be > {num(ctx.get('gt'))}",
                "greater_than_equal": lambda: f"must be >= {num(ctx.get('ge'))}",
                "less_than": lambda: f"must be < {num(ctx.get('lt'))}",
                "less_than_equal": lambda: f"must be <= {num(ctx.get('le'))}",
                "too_short": lambda: f"needs at least {ctx.get('min_length')} item(s)",
                "too_long": lambda: f"has {ctx.get('actual_length')} items, at most {ctx.get('max_length')} allowed",
                "literal_error": lambda: _literal_rule(given, ctx.get("expected", "")),
                }.get(kind, lambda: _type_rule(kind, given, field_at(loc)) or err["msg"])()
        message = f"{path} = {fmt(given)}: {rule}"
    origin = next((o for p, o in set_by.items() if _within(path, p) or _within(p, path)), None)
    return f"{message} (from --set {origin})" if origin else message


def _within(path: str, prefix: str) -> bool:
    """``path`` is ``prefix`` or a key below it (``solver.dt`` is within ``solver``)."""
    return path == prefix or path.startswith(prefix + ".") or path.startswith(prefix + "[")


def _literal_rule(given, expected: str) -> str:
    choices = re.findall(r"'([^']*)'", expected)
    close = difflib.get_close_matches(str(given), choices, n=1) if isinstance(given, str) else []
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    return f"must be one of {', '.join(repr(c) for c in choices)}{hint}"


def unknown_key(path: str, key, model: type[BaseModel] | None) -> str:
    """``unknown key 'PATH'`` with the closest key of ``model`` (or the list of its keys)."""
    known = list(model.model_fields) if model is not None else []
    close = difflib.get_close_matches(str(key), known, n=1)
    if close:
        return f"unknown key '{path}' (did you mean '{close[0]}'?)"
    return f"unknown key '{path}'" + (f" (known keys here: {', '.join(known)})" if known else "")


def num(x) -> str:
    """A number as the messages write it: a float by ``%g``, anything else by ``str``."""
    return f"{x:g}" if isinstance(x, float) else str(x)


def fmt(value, limit: int = 80) -> str:
    """A value as TOML would write it (short)."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, float):
        text = repr(value) if math.isfinite(value) else ("nan" if math.isnan(value) else
                                                        ("inf" if value > 0 else "-inf"))
    elif isinstance(value, str):
        text = tomli_w.dumps({"v": value})[4:].strip()
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(fmt(v, limit) for v in value) + "]"
    elif isinstance(value, Mapping):
        text = "{" + ", ".join(f"{k} = {fmt(v, limit)}" for k, v in value.items()) + "}"
    else:
        text = str(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."
