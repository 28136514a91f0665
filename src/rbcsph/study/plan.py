"""Planning a study: from the study file to the list of runs, each with its overrides and its checked case.

Before anything runs:

1. the base case is found (a built-in name, or a file relative to the study file) and read;
2. every override key (the study's ``set``, the grid's keys, each listed run's ``set``) is checked against
   the case's models with the parser of ``--set`` (:mod:`rbcsph.config.case_files`): an unknown key, a bad index
   or a malformed override refuses the whole study with one line;
3. each run's case is built and validated as ``rbcsph run CASE --set ...`` would build it
   (:func:`rbcsph.config.case_files.load_case`); a run whose values the case refuses (``solver.cr=1.5``, a time
   step above the stability limit) is kept in the plan as *invalid*, with its one-line error, and is
   recorded in ``study.csv`` without being run; the others still run.

The grid's runs come first, in the order of the product (the first key slowest), then the listed runs.
A run's folder is named from its overrides (``cr-0.5_alpha-0.01``: the shortest unique end of each key
and the value), or by its ``name``.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import re
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from rbcsph.config.case_files import builtin_cases, load_case
from rbcsph.config.models import Case
from rbcsph.errors import CaseWarning, InputError
from rbcsph.study.config import StudyFile
from rbcsph.study.metrics import check_metrics_for, default_metrics, load_reference


@dataclass(frozen=True)
class PlannedRun:
    """One run of a study: its name, the overrides that make it (after the study's own), the values of the
    study's parameters in it, and its case (None when the case was refused: ``error`` says why)."""

    name: str
    overrides: tuple[str, ...]
    parameters: dict[str, Any]
    case: Case | None
    error: str | None = None
    warnings: tuple[str, ...] = ()

    @property
    def case_hash(self) -> str | None:
        """A digest of the run's resolved case: a stored run is this run only if its digest is the same."""
        return None if self.case is None else case_digest(self.case)


@dataclass(frozen=True)
class Plan:
    """Everything a study runs: the study, its base case file, the runs, the parameters (the keys that
    vary between runs, in order), the metrics, the probe reference (or None) and the output folder."""

    study: StudyFile
    case_path: Path
    runs: tuple[PlannedRun, ...]
    parameters: tuple[str, ...]
    metrics: tuple[str, ...]
    reference: dict | None
    out_dir: Path
    grid_keys: tuple[str, ...] = field(default=())

    def run_dir(self, run: PlannedRun) -> Path:
        return self.out_dir / "runs" / run.name


def case_digest(case: Case) -> str:
    text = json.dumps(case.model_dump(mode="json"), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def override_text(key: str, value: Any) -> str:
    """``KEY=VALUE`` in ``--set`` syntax, VALUE written as TOML (so it is read back as the same value)."""
    return f"{key}={tomli_w.dumps({'v': value})[4:].strip()}"


def _case_path(study: StudyFile) -> Path:
    cases = builtin_cases()
    text = study.case
    if "/" not in text and not text.endswith(".toml") and text in cases:
        return cases[text]
    path = study.resolve(text)
    if path.is_file():
        return path
    raise InputError(f"case = \"{text}\": no built-in case or case file {path}; built-in cases: "
                     f"{', '.join(cases)}")


def _check_keys(study: StudyFile, case_path: Path) -> None:
    """Every override key of the study against the case's models (the parser of ``--set``)."""
    from rbcsph.config.overrides import apply_override, parse_override  # the parser of --set, not a copy of it

    base = tomllib.loads(case_path.read_text(encoding="utf-8"))
    checks = [("set", o) for o in study.overrides]
    checks += [(f"grid.{key}", override_text(key, values[0])) for key, values in study.grid.items()]
    checks += [(f"runs[{k}].set", o) for k, run in enumerate(study.runs) for o in run.overrides]
    for where, text in checks:
        try:
            key, value = parse_override(text)
            apply_override(copy.deepcopy(base), key, value, text)
        except InputError as exc:
            message = str(exc).removeprefix("--set ")
            raise InputError(f"{where}: {message} (base case {case_path.name})") from None


def _parameter_value(case: Case | None, key: str, fallback: Any) -> Any:
    """The value of ``key`` (a --set key path) in the resolved case, else ``fallback``."""
    if case is None:
        return fallback
    node: Any = case.model_dump(mode="json")
    for part in re.findall(r"[A-Za-z_][A-Za-z0-9_]*|\[\d+\]|(?<=\.)\d+", key):
        index = int(part.strip("[]")) if part[0] in "[0123456789" else None
        try:
            node = node[index] if index is not None else node[part]
        except (KeyError, IndexError, TypeError):
            return fallback
    return node


def _key_of(override: str) -> str:
    return override.split("=", 1)[0].strip()


def _short_names(keys: list[str]) -> dict[str, str]:
    """The shortest unique end of each dotted key: solver.cr -> cr, solver.artificial_viscosity.alpha -> alpha."""
    parts = {k: re.split(r"[.\[\]]+", k.strip(".")) for k in keys}
    parts = {k: [p for p in v if p] for k, v in parts.items()}
    out = {}
    for k, p in parts.items():
        for n in range(1, len(p) + 1):
            tail = p[-n:]
            if sum(1 for q in parts.values() if q[-n:] == tail) == 1 or n == len(p):
                out[k] = ".".join(tail)
                break
    return out


def _slug(overrides: tuple[str, ...], short: dict[str, str]) -> str:
    pieces = []
    for text in overrides:
        key, _, value = text.partition("=")
        value = value.strip().strip('"').strip("'")
        pieces.append(f"{short.get(key.strip(), key.strip())}-{value}")
    name = re.sub(r"[^A-Za-z0-9._=+-]+", "-", "_".join(pieces)).strip("-_.")
    return name[:100] or "run"


def plan_study(study: StudyFile, out: str | Path | None = None) -> Plan:
    """The runs of ``study`` (module docstring); ``out`` replaces the study's output folder."""
    case_path = _case_path(study)
    _check_keys(study, case_path)
    reference = load_reference(study.resolve(study.probe_reference)) if study.probe_reference else None

    entries: list[tuple[str | None, tuple[str, ...]]] = []
    keys = list(study.grid)
    for combo in itertools.product(*study.grid.values()) if keys else ():
        entries.append((None, tuple(override_text(k, v) for k, v in zip(keys, combo))))
    for run in study.runs:
        entries.append((run.name, tuple(run.overrides)))
    own_keys = list(dict.fromkeys(_key_of(o) for _, ovs in entries for o in ovs))
    short = _short_names(own_keys)

    runs: list[PlannedRun] = []
    used: set[str] = set()
    for name, overrides in entries:
        name = name or _slug(overrides, short)
        base, k = name, 2
        while name in used:
            name, k = f"{base}-{k}", k + 1
        used.add(name)
        case, error = None, None
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", CaseWarning)
            try:
                case = load_case(case_path, [*study.overrides, *overrides])
            except InputError as exc:
                error = str(exc)
        notes = tuple(dict.fromkeys(str(w.message) for w in caught if issubclass(w.category, CaseWarning)))
        given = dict(_parse_pairs(overrides))
        params = {key: _parameter_value(case, key, given.get(key)) for key in own_keys}
        runs.append(PlannedRun(name, overrides, params, case, error, notes))

    first = next((r.case for r in runs if r.case is not None), None)
    metrics = study.metrics
    if first is not None:
        metrics = metrics if metrics is not None else default_metrics(first, reference)
        check_metrics_for(metrics, first, reference)
    out_dir = Path(out) if out is not None else Path(study.out) if study.out else Path("runs") / study.name
    return Plan(study, case_path, tuple(runs), tuple(own_keys), tuple(metrics or ()), reference, out_dir,
                tuple(keys))


def _parse_pairs(overrides):
    from rbcsph.config.overrides import parse_value

    for text in overrides:
        key, _, value = text.partition("=")
        yield key.strip(), parse_value(value.strip())
