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
"""

from __future__ import annotations

import difflib
import math
import os
import re
import tomllib
import types
import typing
import warnings
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any, Union

import numpy as np
import tomli_w
from pydantic import BaseModel, ValidationError

from rbcsph.config.models import MAX_STEPS, RECIPE_KEYS, RECIPES, UNSET_WORD, Case, recipe_value
from rbcsph.errors import CaseWarning, InputError

__all__ = ["builtin_cases", "load_case", "case_from_dict", "validate_case", "case_to_toml", "particle_count",
           "respace"]

_AXES = "xyz"


# --------------------------------------------------------------------------------------------------
# Built-in cases
# --------------------------------------------------------------------------------------------------
def recipe_overrides(recipe: str) -> tuple[str, ...]:
    """The ``--set`` overrides that give any case the recipe ``recipe`` of :data:`rbcsph.config.models.RECIPES`:
    the recipe's name and each of its keys (so that a case which spells a key gets the recipe's value too)."""
    values = RECIPES[recipe]
    return (f"solver.recipe={recipe}",
            *(f"solver.{key}={UNSET_WORD if value is None else value}" for key, value in values.items()))


#: ``--set`` overrides that give a dam-break case one of the two wall recipes, by its wall model: the
#: paper's walls ("collisions": the recipe "paper", as ``dam-break-paper``) or the wall integrals as
#: ``dam-break`` is shipped ("boundary-integral": the recipe "rbcsph", with the free-surface correction and
#: the tension limit). Made from :data:`rbcsph.config.models.RECIPES`; used by ``rbcsph bench --wall-model`` and the
#: tools.
WALL_RECIPES = {values["wall_model"]: recipe_overrides(recipe) for recipe, values in RECIPES.items()}


def wall_recipe(name: str) -> tuple[str, ...]:
    """The overrides of :data:`WALL_RECIPES` for ``name``; a clear error for any other name."""
    if name not in WALL_RECIPES:
        raise InputError(f"wall model {name!r}: choose from {', '.join(WALL_RECIPES)}")
    return WALL_RECIPES[name]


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
    data = _deep_copy(data)
    set_by: dict[str, str] = {}
    for override in overrides:
        key, value = _parse_override(override)
        _apply_override(data, key, value, override)
        set_by[_dotted(key)] = override
    where = f" (in {source})" if source else ""
    try:
        case = Case.model_validate(data)
    except ValidationError as exc:
        messages = [_explain(err, set_by) for err in exc.errors() if not _spurious(err)]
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


def _deep_copy(value):
    if isinstance(value, Mapping):
        return {k: _deep_copy(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_deep_copy(v) for v in value]
    return value


def respace(case: Case, spacing, option: str = "--spacing") -> Case:
    """``case`` with every fluid block at ``spacing`` [m], validated (``rbcsph run --spacing``): a spacing that
    is not a finite number > 0 is refused with :class:`InputError`, and so is the case it gives."""
    if isinstance(spacing, bool) or not isinstance(spacing, (int, float)) or not math.isfinite(spacing) \
            or not spacing > 0:
        raise InputError(f"{option} = {_fmt(spacing)}: must be a finite number > 0")
    data = case.model_dump()
    for block in data["fluid"]:
        block["spacing"] = float(spacing)
    return case_from_dict(data, source=f"{option} {spacing!r}")


# --------------------------------------------------------------------------------------------------
# Overrides
# --------------------------------------------------------------------------------------------------
_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")
_SYNTAX = "expected KEY=VALUE, e.g. solver.dt=5e-5 or fluid[0].spacing=0.01"

Key = tuple[Union[str, int], ...]


def _parse_override(text: str) -> tuple[Key, Any]:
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
    return tuple(parts), _parse_value(right.strip())


def _parse_value(text: str) -> Any:
    """A TOML value (``5e-5``, ``true``, ``[1, 2, 3]``, ``"a b"``, ``{alpha = 0.1}``), else the string."""
    try:
        doc = tomllib.loads(f"v = {text}")
    except tomllib.TOMLDecodeError:
        return text
    return doc["v"] if list(doc) == ["v"] else text


def _apply_override(data: dict, key: Key, value: Any, text: str) -> None:
    """Set ``data`` at ``key`` after checking the key against the models of :mod:`rbcsph.config.models`."""
    model: type[BaseModel] | None = Case
    annotation: Any = None
    node: Any = data
    for depth, part in enumerate(key):
        here = _dotted(key[:depth + 1])
        last = depth == len(key) - 1
        if isinstance(part, str):
            if model is None:
                raise InputError(f"--set {text}: '{_dotted(key[:depth])}' is not a table, it has no key '{part}'")
            if part not in model.model_fields:
                raise InputError(f"--set {text}: {_unknown_key(here, part, model)}")
            annotation = model.model_fields[part].annotation
            if last:
                node[part] = value
                return
            model = _model_of(annotation)
            if part not in node:
                if model is None or _is_sequence(annotation):
                    raise InputError(f"--set {text}: '{here}' is not set in the case, so it has no items; "
                                     f"give the whole value, e.g. {here}=[...]")
                node[part] = {}
            node = node[part]
            if model is not None and not _is_sequence(annotation) and not isinstance(node, dict):
                raise InputError(f"--set {text}: '{here}' is not a table in the case")
        else:
            if not (_is_sequence(annotation) or _fixed_tuple(annotation)):
                raise InputError(f"--set {text}: '{_dotted(key[:depth])}' is not an array, it has no [{part}]")
            if not isinstance(node, list) or part >= len(node):
                size = len(node) if isinstance(node, list) else 0
                raise InputError(f"--set {text}: '{here}' does not exist ('{_dotted(key[:depth])}' has "
                                 f"{size} item(s), from [0])")
            annotation = None
            if last:
                node[part] = value
                return
            node = node[part]
            if model is not None and not isinstance(node, dict):
                raise InputError(f"--set {text}: '{here}' is not a table in the case")


# --------------------------------------------------------------------------------------------------
# Pydantic errors -> one line naming the key, the value and the rule
# --------------------------------------------------------------------------------------------------
_TYPE_RULES = {
    "float_parsing": "must be a number", "float_type": "must be a number",
    "int_parsing": "must be an integer", "int_type": "must be an integer",
    "int_from_float": "must be an integer", "bool_parsing": "must be true or false",
    "bool_type": "must be true or false", "string_type": "must be a string",
    "tuple_type": "must be an array", "list_type": "must be an array",
    "model_type": "must be a table", "dict_type": "must be a table",
    "model_attributes_type": "must be a table", "finite_number": "must be a finite number",
}


def _spurious(err) -> bool:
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


def _explain(err, set_by: Mapping[str, str]) -> str:
    loc = tuple(err["loc"])
    path = _dotted(loc)
    kind = err["type"]
    ctx = err.get("ctx") or {}
    given = err.get("input")
    if kind == "extra_forbidden":
        message = _unknown_key(path, loc[-1], _model_at(loc[:-1]))
    elif kind == "missing" and loc and isinstance(loc[-1], int):
        parent = _dotted(loc[:-1])
        message = f"{parent} = {_fmt(given)}: needs {_tuple_length(loc[:-1]) or 'more'} items"
    elif kind == "missing":
        field = _field_at(loc)
        about = f" ({field.description})" if field is not None and field.description else ""
        message = f"missing key '{path}'{about}"
    elif kind == "value_error":
        text = str(ctx.get("error", err["msg"]))
        if path and not text.startswith(path.split(".")[0] + "."):
            joiner = "." if re.match(r"[a-z_]+(\[\w+\])* = ", text) else ": "
            text = f"{path}{joiner}{text}"
        message = text
    else:
        rule = {"greater_than": lambda: f"must be > {_num(ctx.get('gt'))}",
                "greater_than_equal": lambda: f"must be >= {_num(ctx.get('ge'))}",
                "less_than": lambda: f"must be < {_num(ctx.get('lt'))}",
                "less_than_equal": lambda: f"must be <= {_num(ctx.get('le'))}",
                "too_short": lambda: f"needs at least {ctx.get('min_length')} item(s)",
                "too_long": lambda: f"has {ctx.get('actual_length')} items, at most {ctx.get('max_length')} allowed",
                "literal_error": lambda: _literal_rule(given, ctx.get("expected", "")),
                }.get(kind, lambda: _type_rule(kind, given, _field_at(loc)) or err["msg"])()
        message = f"{path} = {_fmt(given)}: {rule}"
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


def _unknown_key(path: str, key, model: type[BaseModel] | None) -> str:
    known = list(model.model_fields) if model is not None else []
    close = difflib.get_close_matches(str(key), known, n=1)
    if close:
        return f"unknown key '{path}' (did you mean '{close[0]}'?)"
    return f"unknown key '{path}'" + (f" (known keys here: {', '.join(known)})" if known else "")


def _dotted(loc: Sequence) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _num(x) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def _fmt(value, limit: int = 80) -> str:
    """A value as TOML would write it (short)."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, float):
        text = repr(value) if math.isfinite(value) else ("nan" if math.isnan(value) else
                                                        ("inf" if value > 0 else "-inf"))
    elif isinstance(value, str):
        text = tomli_w.dumps({"v": value})[4:].strip()
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(_fmt(v, limit) for v in value) + "]"
    elif isinstance(value, Mapping):
        text = "{" + ", ".join(f"{k} = {_fmt(v, limit)}" for k, v in value.items()) + "}"
    else:
        text = str(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


# --------------------------------------------------------------------------------------------------
# Walking the models by key path
# --------------------------------------------------------------------------------------------------
def _unwrap_optional(annotation):
    origin = typing.get_origin(annotation)
    if origin in (Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return annotation


def _is_sequence(annotation) -> bool:
    """``tuple[X, ...]``: an array of any length."""
    annotation = _unwrap_optional(annotation)
    args = typing.get_args(annotation)
    return typing.get_origin(annotation) is tuple and len(args) == 2 and args[1] is Ellipsis


def _fixed_tuple(annotation) -> int:
    """Length of ``tuple[A, B, C]`` (0 for anything else)."""
    annotation = _unwrap_optional(annotation)
    args = typing.get_args(annotation)
    if typing.get_origin(annotation) is tuple and args and Ellipsis not in args:
        return len(args)
    return 0


def _model_of(annotation) -> type[BaseModel] | None:
    """The model of a field: ``Solver``, or the item model of ``tuple[FluidBlock, ...]``."""
    annotation = _unwrap_optional(annotation)
    if _is_sequence(annotation):
        annotation = typing.get_args(annotation)[0]
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    return None


def _model_at(loc: Sequence) -> type[BaseModel] | None:
    model: type[BaseModel] | None = Case
    for part in loc:
        if isinstance(part, int):
            continue
        if model is None or part not in model.model_fields:
            return None
        model = _model_of(model.model_fields[part].annotation)
    return model


def _field_at(loc: Sequence):
    names = [p for p in loc if isinstance(p, str)]
    if not names:
        return None
    model = _model_at(loc[:max(i for i, p in enumerate(loc) if isinstance(p, str))])
    return model.model_fields.get(names[-1]) if model is not None else None


def _tuple_length(loc: Sequence) -> int:
    field = _field_at(loc)
    return _fixed_tuple(field.annotation) if field is not None else 0


# --------------------------------------------------------------------------------------------------
# Geometric and physical checks
# --------------------------------------------------------------------------------------------------
def _axis_counts(block) -> list[float]:
    """Per axis, the number of particle centres of a block (as :func:`rbcsph.solver.setup.lattice` rounds it), as a
    float that may be huge or infinite (a tiny spacing): nothing is allocated."""
    return [max(1.0, float(round((b - a) / block.spacing))) if math.isfinite((b - a) / block.spacing)
            else math.inf for a, b in zip(block.lo, block.hi)]


def _block_particles(block) -> float:
    return math.prod(_axis_counts(block))


def _lattice_axes(block) -> list[np.ndarray]:
    """Per axis, the particle centres of a block (as :func:`rbcsph.solver.setup.lattice` places them); call only
    after :func:`_check_memory` has bounded their number."""
    return [a + block.spacing * (0.5 + np.arange(int(count)))
            for (a, _), count in zip(zip(block.lo, block.hi), _axis_counts(block))]


def particle_count(case: Case) -> int:
    """Number of fluid particles the case starts with (a validated case: :func:`validate_case` bounds it)."""
    return sum(int(_block_particles(block)) for block in case.fluid)


#: A lower bound of the memory a run takes per particle [bytes], beside its neighbour list: the state arrays
#: (position, velocity, acceleration, density, h, rates, pressure, mass, ids, flags, scratch) and the
#: build workspace (docs/performance.md measures 1,229 B per particle in all with the default options).
MIN_BYTES_PER_PARTICLE = 300
#: ... and per listed pair: its int32 index (the spare capacity, the skin and the pair cache not counted).
MIN_BYTES_PER_PAIR = 4
#: Neighbour indices are int32 (rbcsph.solver.neighbours).
MAX_PARTICLES = 2 ** 31 - 1


def machine_memory() -> int | None:
    """Physical memory of this machine [bytes], or None where the system does not say."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


def _check_memory(case: Case) -> None:
    """Refuse a case whose particles cannot fit: more than the int32 indices allow, or a lower bound of their
    memory above the machine's (before any array is made, so a tiny spacing is refused at once)."""
    from rbcsph.physics.kernels import kernel_info

    counts = [_block_particles(block) for block in case.fluid]
    total = sum(counts)
    j = max(range(len(counts)), key=counts.__getitem__)
    spacing = f"fluid[{j}].spacing = {_num(case.fluid[j].spacing)}"
    if not total <= MAX_PARTICLES:
        raise InputError(f"{spacing}: the fluid blocks would hold {total:.3g} particles, more than the "
                         f"{MAX_PARTICLES:,} the neighbour list can index; use a larger spacing")
    support = kernel_info(case.solver.kernel).support * case.solver.h_factor  # in spacings
    pairs = 4.0 / 3.0 * math.pi * support ** 3
    need = total * (MIN_BYTES_PER_PARTICLE + MIN_BYTES_PER_PAIR * pairs)
    have = machine_memory()
    if have is not None and need > have:
        raise InputError(f"{spacing}: the fluid blocks would hold {total:.4g} particles, which need at least "
                         f"{need / 2 ** 30:.3g} GiB (about {need / total:.0f} B per particle, a lower bound), "
                         f"more than this machine's {have / 2 ** 30:.3g} GiB of memory; use a larger spacing")


def _check_finite(value, path: str) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise InputError(f"{path} = {_fmt(value)}: must be a finite number")
    if isinstance(value, Mapping):
        for k, v in value.items():
            _check_finite(v, f"{path}.{k}" if path else k)
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _check_finite(v, f"{path}[{i}]")


def _overlap(lo1, hi1, lo2, hi2, tol: float) -> bool:
    """Open boxes that share a volume (touching faces do not count)."""
    return all(a_lo < b_hi - tol and b_lo < a_hi - tol for a_lo, a_hi, b_lo, b_hi in zip(lo1, hi1, lo2, hi2))


def validate_case(case: Case) -> None:
    """Geometric and physical checks of a case; raises :class:`InputError` naming the key and value.

    - all numbers finite;
    - the particles fit: fewer than 2^31, and a lower bound of their memory (300 B per particle and 4 B per
      neighbour within the kernel support) within this machine's physical memory;
    - each fluid block and obstacle inside the tank; the particles of each block (spacing/2 from its
      faces) at least the particle radius from the tank walls, the extra planes and the obstacles;
    - no fluid block overlapping an obstacle or another fluid block;
    - probes inside the tank (gauges over its floor), pressure probes not inside an obstacle;
      probe names unique;
    - every span of steps (``solver.t_end``, ``output.snapshot_every``,
      ``output.timeseries_every``, ``probes.every``) at most 1,000,000,000 steps of ``solver.dt``
      (:data:`rbcsph.config.models.MAX_STEPS`: at the cheapest step, 0.19 ms, that is two days);
    - the derived constants (c0, the Tait coefficient B, the stability limit) finite and positive;
    - ``solver.c0``, when set, at least the largest expected speed sqrt(2 g H) (as ``c0_factor`` >= 1);
    - ``solver.artificial_pressure.delta_p``, when set, inside the kernel support at the initial h (the term
      divides by W(delta_p));
    - ``solver.dt`` at most the stability limit (:func:`rbcsph.solver.setup.check_stability`);
    - moving walls (``motion``) only where supported (:func:`rbcsph.walls.refusals.check_motion_support`), each
      motion table readable and at rest at t = 0.

    A case that passes but was measured to fail, or whose physics is far from any fluid, is not refused: each
    line of :func:`case_warnings` is issued as a :class:`~rbcsph.errors.CaseWarning` (the CLI prints it as one
    line ``warning: ...``).
    """
    from rbcsph.walls import geometry  # numerics (Numba); keeps this module light
    from rbcsph.solver.setup import check_stability, derived_constants

    _check_finite(case.model_dump(), "")
    check_step_counts(case)
    _check_memory(case)
    t = case.tank
    lo_t = tuple(t.origin)
    hi_t = tuple(o + s for o, s in zip(t.origin, t.size))
    tol = 1e-9 * max(max(t.size), 1.0)
    tank_walls = geometry.tank_planes(*t.size, open_top=t.open_top, origin=t.origin)
    boxes = geometry.make_boxes([list(o.lo) + list(o.hi) for o in case.obstacles])
    planes = geometry.make_planes([p.point for p in case.planes], [p.normal for p in case.planes]) \
        if case.planes else np.zeros((0, 6))

    def inside(path: str, lo, hi) -> None:
        for corner, values in (("lo", lo), ("hi", hi)):
            for i, v in enumerate(values):
                if not lo_t[i] - tol <= v <= hi_t[i] + tol:
                    where = f"size {_AXES[i]} = {_num(t.size[i])}"
                    if t.origin[i] != 0.0:
                        where += f", origin {_AXES[i]} = {_num(t.origin[i])}"
                    raise InputError(f"{path}.{corner}[{i}] = {_num(v)} is outside the tank ({where})")

    for k, obstacle in enumerate(case.obstacles):
        inside(f"obstacles[{k}]", obstacle.lo, obstacle.hi)

    radius = case.solver.radius if case.solver.radius is not None else 0.5 * case.spacing
    radius_note = "solver.radius" if case.solver.radius is not None else "half the spacing"
    for j, block in enumerate(case.fluid):
        name = f"fluid[{j}]"
        inside(name, block.lo, block.hi)
        axes = _lattice_axes(block)
        for k, obstacle in enumerate(case.obstacles):
            if _overlap(block.lo, block.hi, obstacle.lo, obstacle.hi, tol):
                raise InputError(f"{name} (lo = {_fmt(block.lo)}, hi = {_fmt(block.hi)}) overlaps "
                                 f"obstacles[{k}] (lo = {_fmt(obstacle.lo)}, hi = {_fmt(obstacle.hi)})")
            # the particle deepest in the expanded obstacle: on each axis the centre nearest its middle
            deepest = [float(axis[np.argmin(np.abs(axis - 0.5 * (o_lo + o_hi)))])
                       for axis, o_lo, o_hi in zip(axes, obstacle.lo, obstacle.hi)]
            if geometry.inside_expanded_box(*deepest, boxes, k, radius, tol):
                raise InputError(f"{name}: particles would start closer than the particle radius "
                                 f"{radius:g} m ({radius_note}) to obstacles[{k}] "
                                 f"(lo = {_fmt(obstacle.lo)}, hi = {_fmt(obstacle.hi)})")
        for m, other in enumerate(case.fluid[:j]):
            if _overlap(block.lo, block.hi, other.lo, other.hi, tol):
                raise InputError(f"{name} (lo = {_fmt(block.lo)}, hi = {_fmt(block.hi)}) overlaps "
                                 f"fluid[{m}] (lo = {_fmt(other.lo)}, hi = {_fmt(other.hi)})")
        corners = [(x, y, z) for x in (axes[0][0], axes[0][-1]) for y in (axes[1][0], axes[1][-1])
                   for z in (axes[2][0], axes[2][-1])]

        def gap_to(walls: np.ndarray, k: int) -> float:
            """The smallest distance of the block's particles to plane k (at a corner of the lattice)."""
            return min(float(geometry.plane_distance(x, y, z, walls, k)) for x, y, z in corners)

        # tank walls (rows x-min, x-max, y-min, ...) in the order x-min, y-min, z-min, x-max, y-max, z-max
        for k in sorted(range(len(tank_walls)), key=lambda k: (k % 2, k // 2)):
            i = k // 2
            wall = tank_walls[k, i]
            gap = gap_to(tank_walls, k)
            if gap < radius - tol:
                raise InputError(f"{name}: its particles next to the tank wall {_AXES[i]} = {_num(wall)} "
                                 f"would start {gap:.4g} m from it, less than the particle radius "
                                 f"{radius:g} m ({radius_note}); check {name}.lo, {name}.hi and "
                                 f"{name}.spacing = {_num(block.spacing)}")
        for k, plane in enumerate(case.planes):
            gap = gap_to(planes, k)
            if gap < radius - tol:
                where = (f"{-gap:.4g} m behind it" if gap < 0 else
                         f"{gap:.4g} m from it, less than the particle radius {radius:g} m ({radius_note})")
                raise InputError(f"{name}: some of its particles would start {where}: planes[{k}] "
                                 f"(point = {_fmt(plane.point)}, normal = {_fmt(plane.normal)}); the normal "
                                 "must point into the fluid")

    if case.solver.wall_model == "boundary-integral" and case.planes:
        from rbcsph.walls.integrals import plane_refusal

        why = plane_refusal(lo_t, hi_t, planes, case.solver.recipe_note("wall_model"), t.open_top)
        if why:
            raise InputError(why)

    names: set[str] = set()
    for k, gauge in enumerate(case.probes.gauges):
        for i, v in enumerate((gauge.x, gauge.y)):
            if not lo_t[i] - tol <= v <= hi_t[i] + tol:
                raise InputError(f"probes.gauges[{k}].{_AXES[i]} = {_num(v)} is outside the tank "
                                 f"({_AXES[i]} from {_num(lo_t[i])} to {_num(hi_t[i])})")
    for k, probe in enumerate(case.probes.pressure):
        path = f"probes.pressure[{k}].point"
        for i, v in enumerate(probe.point):
            if not lo_t[i] - tol <= v <= hi_t[i] + tol:
                raise InputError(f"{path}[{i}] = {_num(v)} is outside the tank "
                                 f"({_AXES[i]} from {_num(lo_t[i])} to {_num(hi_t[i])})")
        for m, obstacle in enumerate(case.obstacles):
            if geometry.inside_expanded_box(*probe.point, boxes, m, 0.0, tol):
                raise InputError(f"{path} = {_fmt(probe.point)} is inside obstacles[{m}] "
                                 f"(lo = {_fmt(obstacle.lo)}, hi = {_fmt(obstacle.hi)}); put it on a face")
    for k, probe in [(f"gauges[{k}]", p) for k, p in enumerate(case.probes.gauges)] + \
            [(f"pressure[{k}]", p) for k, p in enumerate(case.probes.pressure)]:
        if probe.name in names:
            raise InputError(f"probes.{k}.name = {_fmt(probe.name)}: another probe has this name")
        names.add(probe.name)

    const = derived_constants(case)
    derived = {"c0": const.c0, "the Tait coefficient B": const.b, "the stability limit of dt": const.dt_limit}
    for what, value in derived.items():
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{what} = {_fmt(float(value))} (derived from physics.rho0 = {_num(case.physics.rho0)}, "
                             f"|physics.gravity| = {const.g:.4g}, solver.c0 or solver.c0_factor, solver.gamma = "
                             f"{_num(case.solver.gamma)}): must be a finite number > 0; check these keys")
    _check_sound_speed(case, const)
    _check_delta_p(case, const)
    check_stability(case, const)
    _check_motion(case)
    for line in case_warnings(case):
        warnings.warn(line, CaseWarning, stacklevel=2)


def _check_motion(case: Case) -> None:
    """Moving walls: refuse what is not yet supported, and read each motion table (its errors now, not at
    the first step); :mod:`rbcsph.walls.motion`."""
    from rbcsph.walls import refusals

    refusals.check_motion_support(case)  # (it reads every motion table)


def check_step_counts(case: Case, t_end: float | None = None) -> None:
    """Refuse a span of more than :data:`~rbcsph.config.models.MAX_STEPS` steps of ``solver.dt``: the run
    (``solver.t_end``, or ``t_end`` when given) and each output interval (whose number of steps
    would otherwise overflow: 1e308 s)."""
    s = case.solver
    run = ("solver.t_end", s.t_end) if t_end is None else ("t_end", t_end)
    spans = [run, ("output.snapshot_every", case.output.snapshot_every),
             ("output.timeseries_every", case.output.timeseries_every), ("probes.every", case.probes.every)]
    for k, (path, span) in enumerate(spans):
        steps = span / s.dt
        if steps <= MAX_STEPS:
            continue
        what = (f"more than the {MAX_STEPS:,} a run can take (the cheapest step takes 0.19 ms: two days); "
                f"use a larger solver.dt or a shorter {path}") if k == 0 else \
            (f"more than the {MAX_STEPS:,} any run can take; an interval longer than solver.t_end = "
             f"{_num(s.t_end)} s writes only the first and the last state")
        raise InputError(f"{path} = {_num(span)} s is {steps:.3g} steps of solver.dt = {_num(s.dt)} s, {what}")


def _check_sound_speed(case: Case, const) -> None:
    """A given ``solver.c0`` below the largest expected speed is refused, as ``c0_factor`` < 1 is."""
    c0 = case.solver.c0
    if c0 is None:
        return
    speed = const.expected_speed  # the speed c0_factor scales
    if c0 < speed:
        raise InputError(
            f"solver.c0 = {_num(c0)} m/s is below the largest expected speed sqrt(2 g H) = {speed:.4g} m/s "
            f"(|physics.gravity| = {const.g:.4g} m/s^2, H = {const.fluid_height:.4g} m): the flow would be faster "
            "than sound, outside the weakly compressible model (c0 = 10 sqrt(2 g H) keeps the density within "
            "about 1 %); give solver.c0 >= that speed, or leave it unset (solver.c0_factor x sqrt(2 g H))")


def _check_delta_p(case: Case, const) -> None:
    """A given ``delta_p`` outside the kernel support would divide the artificial pressure by W = 0."""
    ap = case.solver.artificial_pressure
    support = const.support * const.h0
    if ap.enabled and ap.delta_p is not None and not ap.delta_p < support:
        raise InputError(
            f"solver.artificial_pressure.delta_p = {_num(ap.delta_p)} m is outside the kernel support "
            f"{_num(const.support)} h = {support:.4g} m (h = solver.h_factor x spacing): the term divides by "
            "W(delta_p), which is 0 there; Monaghan (2000) takes the spacing (the default)")


#: Reference densities outside this range [kg/m^3] are far from any fluid (hydrogen gas 0.09, mercury
#: 13,534): a case with one is run, with a warning (a unit slip is the likelier cause).
RHO0_PLAUSIBLE = (0.01, 1.0e5)


def case_warnings(case: Case) -> list[str]:
    """One line for each combination of the case that was measured to fail, and for physics far from any
    fluid; the case is still run (for research), :func:`validate_case` issues each as a warning.

    - a dam break (``kind = "dam-break"``) with ``solver.wall_model = "boundary-integral"``, no
      ``solver.tension_limit`` and no free-surface correction: it blew up on a splash off the far wall
      (t = 0.431 s at 11.4 mm on 2026-12-17; 0.37-0.39 s at 11.4, 7.6 and 5.7 mm with the version of
      2026-12-15; docs/formulation.md, "Droplets"). With the free-surface correction and no limit it ran to
      0.6 s at 11.4 mm (the finer spacings were not run so): not warned of;
    - a dam break with the paper's walls (``"collisions"``), ``solver.kernel_correction = "walls"`` and the
      symmetric pressure term of the standard form: at 11.4 mm it went unstable (18 m/s at t = 0.46 s, blew
      up at 0.462 s on 2026-12-17; 22 m/s at 0.49 s with an earlier version) (docs/formulation.md,
      "Kernel-gradient correction"; ``"all"`` was not measured and is not warned of);
    - ``physics.rho0`` outside [0.01, 1e5] kg/m^3 (:data:`RHO0_PLAUSIBLE`).
    """
    s = case.solver
    lines = []
    dam_break = case.kind == "dam-break"
    if (dam_break and s.wall_model == "boundary-integral" and s.tension_limit is None
            and s.kernel_correction != "free-surface"):
        lines.append(
            f'solver.wall_model = "boundary-integral"{s.recipe_note("wall_model")} with no '
            f'solver.tension_limit and solver.kernel_correction = "{s.kernel_correction}" on a dam break: '
            "measured, it blew up on a splash off the far wall (t = 0.431 s at 11.4 mm; 0.37-0.39 s at 11.4, 7.6 "
            "and 5.7 mm with an earlier version; docs/formulation.md, \"Droplets\"); the recipe "
            f'"rbcsph" has tension_limit = {RECIPES["rbcsph"]["tension_limit"]:g}')
    if (dam_break and s.wall_model == "collisions" and s.kernel_correction == "walls"
            and s.formulation == "standard" and s.pressure_gradient == "symmetric"):
        lines.append(
            f'solver.kernel_correction = "walls" with solver.wall_model = "collisions"{s.recipe_note("wall_model")} '
            "and the symmetric pressure term on a dam break: measured at 11.4 mm, the run went unstable "
            "(largest speed 18 m/s at t = 0.46 s, blew up at 0.462 s; docs/formulation.md, \"Kernel-gradient "
            "correction\"), the "
            'reason the recipe "paper" has kernel_correction = "off"')
    rho0 = case.physics.rho0
    if not RHO0_PLAUSIBLE[0] <= rho0 <= RHO0_PLAUSIBLE[1]:
        lines.append(
            f"physics.rho0 = {_num(rho0)} kg/m^3 is far from the density of any fluid (hydrogen gas 0.09, "
            "mercury 13,534): the flow does not depend on it (it scales the masses and pressures), the pressures "
            "and probes do; check the unit (kg/m^3)")
    return lines


def recipe_provenance(case: Case) -> dict:
    """The recipe of a case and, for each of its keys, the resolved value and where it came from (the
    recipe, or the case): what ``summary.json`` records under ``"recipe"``."""
    s = case.solver
    return {"name": s.recipe,
            "keys": {f"solver.{key}": ({"value": recipe_value(s, key), "from": f'recipe "{s.recipe}"'}
                                       if key in s.from_recipe else
                                       {"value": recipe_value(s, key), "from": "case",
                                        "recipe_value": RECIPES[s.recipe][key]})
                     for key in RECIPE_KEYS}}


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
