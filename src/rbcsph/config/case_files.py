"""Case files: the built-in cases, loading a TOML case (with ``--set`` overrides) and checking it.

A case file is TOML whose tables mirror the models of :mod:`rbcsph.config.models` (``[tank]``, ``[[fluid]]``,
``[solver]``, ``[solver.artificial_viscosity]``, ...; the reference is ``docs/case-files.md``). Loading
goes in four steps, each failing with a one-line :class:`~rbcsph.errors.InputError` that names the key
path, the value given and the rule broken:

1. read the TOML (a syntax error names the file and the line);
2. apply the overrides ``KEY=VALUE`` in order (``solver.dt=5e-5``, ``tank.open_top=true``,
   ``fluid[0].spacing=0.01``, ``tank.size[2]=0.5``); VALUE is read as a TOML value and, if it is not one,
   taken as a string (``solver.kernel=quintic``); a KEY the models do not have is refused;
3. build the frozen :class:`~rbcsph.config.models.Case` (pydantic, strict types: ``solver.dt="1e-4"`` and
   ``solver.cf=true`` are refused, not converted; each value's range and the simple relations);
4. :func:`validate_case`: the memory the particles need, the geometry (fluid blocks inside the tank,
   clear of obstacles and planes, probes in the tank), finite numbers, and the time step against the
   stability limit of :func:`rbcsph.solver.setup.check_stability`.

:func:`case_to_toml` writes a case back (without comments); reading that text gives the same case.

This module reads, builds and writes; the steps it calls are modules of their own: the ``--set`` parser
(:mod:`rbcsph.config.overrides`), the one-line messages of pydantic's errors (:mod:`rbcsph.config.messages`),
the checks of a whole case (:mod:`rbcsph.config.checks`) and the recipes (:mod:`rbcsph.config.recipes`).
Their public names used with loading (``validate_case``, ``case_warnings``, ``WALL_RECIPES``, ...) can be
imported from here too.
"""

from __future__ import annotations

import difflib
import math
import os
import re
import tomllib
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w
from pydantic import ValidationError

from rbcsph.config.checks import (MAX_PARTICLES, MIN_BYTES_PER_PAIR, MIN_BYTES_PER_PARTICLE, RHO0_PLAUSIBLE,
                                  case_warnings, check_step_counts, machine_memory, particle_count, validate_case)
from rbcsph.config.keypaths import dotted
from rbcsph.config.messages import explain, fmt, spurious
from rbcsph.config.models import Case
from rbcsph.config.overrides import Key, apply_override, parse_override
from rbcsph.config.recipes import (RECIPE_KEYS, RECIPES, UNSET_WORD, WALL_RECIPES, recipe_overrides,
                                   recipe_provenance, recipe_value, wall_recipe)
from rbcsph.errors import InputError

__all__ = ["builtin_cases", "builtin_files", "resolve_builtin", "load_case", "case_from_dict", "respace",
           "case_to_toml",
           # of rbcsph.config.checks, .recipes and .overrides, so that the whole loading of a case is at hand here
           "validate_case", "particle_count", "case_warnings", "check_step_counts", "machine_memory",
           "MAX_PARTICLES", "MIN_BYTES_PER_PAIR", "MIN_BYTES_PER_PARTICLE", "RHO0_PLAUSIBLE", "WALL_RECIPES",
           "wall_recipe", "recipe_overrides", "recipe_provenance", "Key"]


# --------------------------------------------------------------------------------------------------
# Built-in cases
# --------------------------------------------------------------------------------------------------
def builtin_files(package: str) -> dict[str, Path]:
    """The ``.toml`` files shipped in the package ``package`` (``rbcsph.cases``, ``rbcsph.studies``), by
    name (the file name without ``.toml``)."""
    root = resources.files(package)
    found = {Path(entry.name).stem: Path(str(entry)) for entry in root.iterdir()
             if entry.name.endswith(".toml") and entry.is_file()}
    return dict(sorted(found.items()))


def builtin_cases() -> dict[str, Path]:
    """The built-in case files shipped in ``rbcsph/cases/``, by name (the file name without ``.toml``)."""
    return builtin_files("rbcsph.cases")


def resolve_builtin(name_or_path: str | os.PathLike, builtin: dict[str, Path], kind: str, kinds: str) -> Path:
    """The file of a built-in ``kind`` (a name in ``builtin``) or a path to one; else :class:`InputError`
    with the closest built-in name and the list (``kinds``: the plural, for the message)."""
    text = os.fspath(name_or_path)
    is_name = isinstance(name_or_path, str) and "/" not in text and os.sep not in text \
        and not text.endswith(".toml")
    if is_name and text in builtin:
        return builtin[text]
    path = Path(text)
    if path.is_file():
        return path
    hint = ""
    if is_name:
        close = difflib.get_close_matches(text, builtin, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
    raise InputError(f"no built-in {kind} or {kind} file '{text}'{hint}; built-in {kinds}: {', '.join(builtin)}")


def _resolve(name_or_path: str | os.PathLike) -> Path:
    return resolve_builtin(name_or_path, builtin_cases(), "case", "cases")


# --------------------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------------------
def load_case(name_or_path: str | os.PathLike, overrides: Sequence[str] = ()) -> Case:
    """Load a built-in case by name, or a TOML case file by path, apply ``overrides`` and validate it.

    ``overrides`` are ``KEY=VALUE`` strings as given to ``--set`` (see the module docstring). A case file
    without ``name`` is named after the file. Every problem raises :class:`InputError` (one line, naming
    the key, the value and the file).
    """
    path = _resolve(name_or_path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the case file {path}: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: {_toml_error(exc, text)}") from None
    data.setdefault("name", path.stem)
    return case_from_dict(data, overrides, source=path.name)


def case_from_dict(data: Mapping[str, Any], overrides: Sequence[str] = (), source: str | None = None) -> Case:
    """Build and validate a case from TOML-like data (nested dicts and lists), applying ``overrides``.

    ``source`` (a file name) is added to error messages.
    """
    data = _plain(data)
    set_by: dict[str, str] = {}
    for override in overrides:
        key, value = parse_override(override)
        apply_override(data, key, value, override)
        set_by[dotted(key)] = override
    where = f" (in {source})" if source else ""
    try:
        case = Case.model_validate(data)
    except ValidationError as exc:
        messages = [explain(err, set_by) for err in exc.errors() if not spurious(err)]
        raise InputError("; ".join(dict.fromkeys(messages)) + where) from None
    try:
        validate_case(case)
    except InputError as exc:
        raise InputError(f"{exc}{where}") from None
    return case


def _toml_error(exc: tomllib.TOMLDecodeError, source: str) -> str:
    text = str(exc)
    m = re.search(r"\(at line (\d+), column (\d+)\)", text)
    if m:
        return f"line {m.group(1)}, column {m.group(2)}: invalid TOML: {text[:m.start()].strip()}"
    m = re.search(r"\(at end of document\)", text)
    if m:
        lines = source.count("\n") + (0 if source.endswith("\n") else 1)
        return f"line {lines} (end of file): invalid TOML: {text[:m.start()].strip()}"
    return f"invalid TOML: {text}"


def respace(case: Case, spacing, option: str = "--spacing") -> Case:
    """``case`` with every fluid block at ``spacing`` [m], validated (``rbcsph run --spacing``): a spacing that
    is not a finite number > 0 is refused with :class:`InputError`, and so is the case it gives."""
    if isinstance(spacing, bool) or not isinstance(spacing, (int, float)) or not math.isfinite(spacing) \
            or not spacing > 0:
        raise InputError(f"{option} = {fmt(spacing)}: must be a finite number > 0")
    data = case.model_dump()
    for block in data["fluid"]:
        block["spacing"] = float(spacing)
    return case_from_dict(data, source=f"{option} {spacing!r}")


# --------------------------------------------------------------------------------------------------
# Writing a case back
# --------------------------------------------------------------------------------------------------
def case_to_toml(case: Case) -> str:
    """The case as TOML: every key, unset optional keys left out, no comments but one: each key of
    ``solver.recipe`` whose value is the recipe's is written as a comment line with that value and
    ``# from recipe "NAME"`` (so that the file, edited to another recipe, follows it), and one given another
    value is written as a key with ``# overrides recipe "NAME": VALUE`` (a ``tension_limit`` unset against
    its recipe as ``"off"``).

    ``load_case`` of this text, or ``Case.model_validate(tomllib.loads(text))``, gives back ``case``.
    """
    data = _plain(case.model_dump(exclude_none=True))
    solver, s = data["solver"], case.solver
    for key in RECIPE_KEYS:
        value = recipe_value(s, key)
        shown = UNSET_WORD if value is None else value
        table, leaf = solver, key
        if "." in key:  # a key of a sub-table (delta_sph.form): written in that table, in place
            sub, leaf = key.split(".")
            table = solver[sub]
        table.pop(leaf, None)
        table[leaf] = _RecipeValue(shown, s.recipe, key not in s.from_recipe, key)
    # the recipe first, then its keys, then the rest (in the models' order)
    flat = [k for k in RECIPE_KEYS if "." not in k]
    data["solver"] = {"recipe": solver.pop("recipe"), **{k: solver.pop(k) for k in flat}, **solver}
    return _emit_table(data, []).lstrip("\n")


class _RecipeValue:
    """The value of a key of the recipe: its recipe's (written as a comment line) or one that overrides it."""

    def __init__(self, value, recipe: str, overrides: bool, key: str):
        self.value, self.recipe, self.overrides, self.key = value, recipe, overrides, key


def _plain(value):
    """A copy of nested mappings and sequences as plain dicts and lists (as TOML reads them)."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _is_table_array(value) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def _value(value) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + "}"
    return tomli_w.dumps({"v": value})[4:].rstrip("\n")


def _key(name: str) -> str:
    return name if re.fullmatch(r"[A-Za-z0-9_-]+", name) else tomli_w.dumps({name: 0}).split(" = ")[0]


def _emit_table(table: dict, prefix: list[str], header: str | None = None) -> str:
    lines = [] if header is None else ["", header]
    for k, v in table.items():
        if isinstance(v, _RecipeValue) and v.overrides:
            theirs = RECIPES[v.recipe][v.key]
            lines.append(f'{_key(k)} = {_value(v.value)}  # overrides recipe "{v.recipe}": '
                         f"{_value(UNSET_WORD if theirs is None else theirs)}")
        elif isinstance(v, _RecipeValue):
            lines.append(f'# {_key(k)} = {_value(v.value)}  # from recipe "{v.recipe}"')
        elif not isinstance(v, dict) and not _is_table_array(v):
            lines.append(f"{_key(k)} = {_value(v)}")
    text = "\n".join(lines)
    for k, v in table.items():
        path = prefix + [_key(k)]
        if isinstance(v, dict):
            text += "\n" + _emit_table(v, path, f"[{'.'.join(path)}]")
        elif _is_table_array(v):
            for item in v:
                text += "\n" + _emit_table(item, path, f"[[{'.'.join(path)}]]")
    return text
