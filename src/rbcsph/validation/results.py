"""Stored validation results: the small JSON that ``rbcsph validate NAME --json PATH`` writes.

Every validation command writes its result through :func:`store`, the one place that adds where the numbers
were measured. A stored result is a JSON object::

    {"validation": NAME,                  # "collisions", "hydrostatic", ...
     "case": the built-in case run (or null), "title": what the validation checks, in a few words,
     "checks": [{"quantity": text, "value": number or null, "unit": "%" | "m/s" | ... | "",
                 "digits": decimals shown, "target": text or null, "met": true | false | null}, ...],
     "numbers": {name: number, ...},      # the other numbers the report needs (no time series)
     "passed": true | false,              # the command's exit status was 0
     "commit": git rev-parse --short HEAD of the package's checkout (null outside a checkout),
     "dirty": whether tracked files differed from that commit, "version": rbcsph.__version__,
     "recipe": {"name": solver.recipe, "keys": the ten resolved keys of RECIPES},
     "machine": {"platform", "python", "cpus", "threads"},
     "date": UTC, ISO 8601, "command": the exact command line}

A check's ``value`` is shown as ``value x 100`` when ``unit`` is ``"%"``, else as it is, with ``digits``
decimals (:func:`format_value`). ``target`` is text because a target may be a bound ("<= 1 %") or an
experiment's value ("Martin & Moyce 1952"); ``met`` is ``null`` where there is no target. docs/results/ keeps
one such file per validation; ``rbcsph report`` builds the tables of the README and of docs/validation.md
from them.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import shlex
import subprocess
import sys
from pathlib import Path

from rbcsph import __version__
from rbcsph.errors import InputError
from rbcsph.io.jsonfile import jsonable


def check(quantity: str, value, unit: str = "", digits: int = 3, target: str | None = None,
          met: bool | None = None) -> dict:
    """One row of a stored result: ``quantity`` measured as ``value`` [``unit``] against ``target``."""
    return {"quantity": quantity, "value": None if value is None else float(value), "unit": unit,
            "digits": int(digits), "target": target, "met": None if met is None else bool(met)}


def format_value(row: dict) -> str:
    """A check's value as the report prints it: ``0.0019`` with unit ``%`` and 2 digits is ``0.19 %``; a value
    that its digits would round to 0 is shown in exponent form (``2.8e-14 m/s``)."""
    value = row["value"]
    if value is None:
        return "-"
    unit = row.get("unit") or ""
    digits = int(row.get("digits", 3))
    shown = 100.0 * value if unit == "%" else value
    text = f"{shown:.1e}" if shown != 0 and abs(shown) < 0.5 * 10.0 ** -digits else f"{shown:.{digits}f}"
    return f"{text} {unit}".strip()


def _git(args: list[str]) -> str | None:
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", *args], cwd=here, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def provenance(case=None, threads: int | None = None, argv: list[str] | None = None) -> dict:
    """Where and how a result was measured: commit, recipe of ``case``, machine, date, command line."""
    from rbcsph.config.recipes import recipe_values

    commit = _git(["rev-parse", "--short", "HEAD"])
    dirty = None
    if commit is not None:
        status = _git(["status", "--porcelain", "--untracked-files=no", "--", "."])
        dirty = bool(status) if status is not None else None
    if threads is None:
        import numba

        threads = numba.get_num_threads()
    recipe = None
    if case is not None:
        recipe = {"name": case.solver.recipe, "keys": recipe_values(case.solver)}
    argv = sys.argv if argv is None else argv
    command = shlex.join(["rbcsph", *argv[1:]] if argv and Path(argv[0]).name in ("rbcsph", "__main__.py")
                         else argv)
    return {"commit": commit, "dirty": dirty, "version": __version__, "recipe": recipe,
            "machine": {"platform": platform.platform(), "python": platform.python_version(),
                        "cpus": os.cpu_count(), "threads": int(threads)},
            "date": datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat(),
            "command": command}


def store(path: Path | str, name: str, checks: list[dict], *, passed: bool, case=None, title: str = "",
          numbers: dict | None = None, threads: int | None = None) -> dict:
    """Write the stored result of validation ``name`` to ``path`` (see the module docstring); return it."""
    result = {"validation": name, "case": None if case is None else case.name, "title": title,
              "checks": list(checks), "numbers": dict(numbers or {}), "passed": bool(passed),
              **provenance(case, threads)}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(jsonable(result), indent=1) + "\n")
    return result


REQUIRED = ("validation", "checks", "passed", "commit", "recipe", "machine", "date", "command")


def load(path: Path | str) -> dict:
    """A stored result, checked for the keys the report reads (:class:`InputError` naming the first missing)."""
    path = Path(path)
    try:
        result = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: not a readable JSON file ({exc})") from None
    missing = [k for k in REQUIRED if k not in result]
    if missing:
        raise InputError(f"{path}: not a stored validation result (no {missing[0]!r})")
    return result
