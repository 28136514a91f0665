"""The study file: a base case, the runs (a grid and/or a list of overrides), the metrics, the output folder.

A study file is TOML (``docs/studies.md``)::

    name = "cr-alpha"                  # default: the file name without .toml
    description = "CR against alpha"   # one line (default "")
    case = "dam-break-paper"           # built-in case name, or a case file (relative to this file)
    set = ["fluid[0].spacing=0.0114"]  # overrides for every run, in --set syntax (default none)
    metrics = ["front_rms_over_a", "max_speed_m_per_s"]   # default: every metric of the case's kind
    probe_reference = "gauges.csv"     # reference CSV (t and one column per probe) for the probe errors
    out = "runs/cr-alpha"              # output folder (default runs/NAME, relative to where it is run)

    [grid]                             # every combination of these values is a run (first key slowest)
    solver.cr = [0.5, 1.0]
    solver.artificial_viscosity.alpha = [0.01, 0.1]

    [[runs]]                           # and/or listed runs, after the grid's
    name = "small-dt"                  # optional: the run's folder (default made from its overrides)
    set = ["solver.dt=5e-5"]

Loading refuses, with one line :class:`~rbcsph.errors.InputError` naming the key and the value: a key the
study file does not have, a value of the wrong type, a grid key without values, an unknown metric, and a
study with no run. The override keys are checked against the case's models when the study is planned
(:mod:`rbcsph.study.plan`), before anything runs.
"""

from __future__ import annotations

import difflib
import os
import tomllib
from pathlib import Path
from typing import Any, Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from rbcsph.config.case_files import builtin_files, resolve_builtin
from rbcsph.errors import InputError



class _StudyModel(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", populate_by_name=True)


class RunEntry(_StudyModel):
    """One listed run: its overrides, in ``--set`` syntax, applied after the study's ``set``."""

    name: Optional[str] = Field(None, min_length=1, description="the run's folder name (default: from its overrides)")
    overrides: tuple[str, ...] = Field(alias="set", description="overrides KEY=VALUE of this run")


class StudyFile(_StudyModel):
    """A parameter study (module docstring); ``source`` is the folder relative paths are read from."""

    name: str = Field(min_length=1, description="study name (default: the file name)")
    description: str = Field("", description="one line saying what the study is")
    case: str = Field(min_length=1, description="the base case: a built-in case name or a case file")
    overrides: tuple[str, ...] = Field((), alias="set", description="overrides of every run, in --set syntax")
    grid: dict[str, tuple[Any, ...]] = Field({}, description="key -> its values; every combination is a run")
    runs: tuple[RunEntry, ...] = Field((), description="listed runs, after the grid's")
    metrics: Optional[tuple[str, ...]] = Field(None, description="metrics to collect (default: all of the kind)")
    probe_reference: Optional[str] = Field(None, min_length=1,
                                           description="CSV of reference probe series (t and one column per probe)")
    out: Optional[str] = Field(None, min_length=1, description="output folder (default runs/NAME)")
    source: Path = Field(Path("."), exclude=True, description="folder of the study file")

    def resolve(self, path: str) -> Path:
        """A path of the study file, relative to the file's folder."""
        p = Path(os.path.expanduser(path))
        return p if p.is_absolute() else self.source / p


# --------------------------------------------------------------------------------------------------
# Built-in studies and loading
# --------------------------------------------------------------------------------------------------
def builtin_studies() -> dict[str, Path]:
    """The study files shipped in ``rbcsph/studies/``, by name (the file name without ``.toml``)."""
    return builtin_files("rbcsph.studies")


def _resolve_study(name_or_path: str | os.PathLike) -> Path:
    return resolve_builtin(name_or_path, builtin_studies(), "study", "studies")


def load_study(name_or_path: str | os.PathLike, overrides: tuple[str, ...] | list[str] = ()) -> StudyFile:
    """Read a study file (a built-in study's name or a path); ``overrides`` are added to its ``set`` (after
    its own, so they win). Refuses a bad file with one line (module docstring)."""
    path = _resolve_study(name_or_path)
    try:
        text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text)
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the study file {path}: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: invalid TOML: {exc}") from None
    data.setdefault("name", path.stem)
    if overrides and isinstance(data.get("set", []), list):
        data["set"] = list(data.get("set", [])) + list(overrides)
    return study_from_dict(data, source=path.parent, where=path.name)


def study_from_dict(data: dict[str, Any], source: str | os.PathLike = ".", where: str | None = None) -> StudyFile:
    """Build and check a study from TOML-like data (dotted grid keys may be nested tables)."""
    data = dict(data)
    suffix = f" (in {where})" if where else ""
    if "source" in data:  # the folder of the file, not a key of it
        raise InputError(f"unknown key 'source' (known keys: {', '.join(_known(StudyFile))}){suffix}")
    if "grid" in data:
        if not isinstance(data["grid"], dict):
            raise InputError(f"grid = {_short(data['grid'])}: must be a table of key = [values]{suffix}")
        data["grid"] = _flatten_grid(data["grid"], suffix)
    try:
        study = StudyFile.model_validate({**data, "source": Path(source)})
    except ValidationError as exc:
        raise InputError(_explain(exc.errors()[0]) + suffix) from None
    for key, values in study.grid.items():
        if not values:
            raise InputError(f"grid.{key} = []: needs at least one value{suffix}")
    if not study.grid and not study.runs:
        raise InputError(f"study '{study.name}' has no runs: give a [grid] of key = [values] or [[runs]] "
                         f"with set = [...]{suffix}")
    if study.metrics is not None:
        from rbcsph.study.metrics import check_metric_names
        try:
            check_metric_names(study.metrics)
        except InputError as exc:
            raise InputError(f"{exc}{suffix}") from None
    names = [r.name for r in study.runs if r.name is not None]
    for name in names:
        if names.count(name) > 1:
            raise InputError(f"runs: the name {name!r} is given to {names.count(name)} runs{suffix}")
    return study


def _flatten_grid(table: dict, suffix: str, prefix: str = "") -> dict[str, Any]:
    """``{"solver": {"cr": [...]}}`` (TOML's dotted keys) -> ``{"solver.cr": [...]}``."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict):
            out.update(_flatten_grid(value, suffix, path))
        elif not isinstance(value, list):
            raise InputError(f"grid.{path} = {_short(value)}: must be an array of the values to run, e.g. "
                             f"[{_short(value)}]{suffix}")
        else:
            for k, item in enumerate(value):
                if isinstance(item, dict):
                    raise InputError(f"grid.{path}[{k}] = {_short(item)}: a value must be a number, string, "
                                     f"boolean or array, not a table (set a table's keys one by one){suffix}")
            out[path] = value
    return out


def _short(value, limit: int = 60) -> str:
    text = repr(value) if not isinstance(value, str) else f'"{value}"'
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _known(model) -> list[str]:
    return [f.alias or n for n, f in model.model_fields.items() if n != "source"]


def _explain(err: dict) -> str:
    """A pydantic error of the study model as one line naming the key and the value."""
    loc = list(err["loc"])
    path = ""
    for part in loc:
        path += f"[{part}]" if isinstance(part, int) else (f".{part}" if path else str(part))
    kind = err["type"]
    given = err.get("input")
    if kind == "extra_forbidden":
        known = _known(RunEntry if len(loc) > 1 and loc[0] == "runs" else StudyFile)
        close = difflib.get_close_matches(str(loc[-1]), known, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else f" (known keys: {', '.join(known)})"
        return f"unknown key '{path}'{hint}"
    if kind == "missing":
        return f"missing key '{path}'"
    rules = {"string_type": "must be a string (in quotes)", "tuple_type": "must be an array",
             "list_type": "must be an array", "dict_type": "must be a table", "model_type": "must be a table",
             "string_too_short": "must not be empty"}
    rule = rules.get(kind)
    return f"{path} = {_short(given)}: {rule or err['msg']}"
