"""The results tables of README.md and docs/validation.md, built from the stored results (``rbcsph report``).

A table lives in a Markdown file between two marker comments::

    <!-- results:NAME -->
    ... generated, not edited by hand ...
    <!-- /results -->

``NAME`` names a stored result ``docs/results/NAME.json`` (:mod:`rbcsph.validation.results`; the
validation's name, or that name and a suffix: ``hydrostatic-25``). Its table lists every check (quantity,
measured, target, met) under one line saying the command, commit, recipe, machine and date of the
measurement. ``NAME = summary`` is the README's one table: every check that
has a target or an experiment to compare with, of every stored result, each validation's command and commit
on its first row. :func:`rebuild` rewrites the blocks of a text; :func:`stale_blocks` names those whose
content differs from what the stored results give (``rbcsph report --check``).
"""

from __future__ import annotations

import re
from pathlib import Path

from rbcsph.errors import InputError
from rbcsph.validation.results import format_value, load

#: The marker block: ``<!-- results:NAME -->``, the generated text, ``<!-- /results -->``.
BLOCK = re.compile(r"(<!-- results:(?P<name>[a-z0-9-]+) -->\n)(?P<body>.*?)(<!-- /results -->)", re.S)
#: The README's table of every validation.
SUMMARY = "summary"
#: The order of the validations in the summary table (any other stored result follows, by name).
ORDER = ("collisions", "hydrostatic", "dam-break", "dam-break-obstacle", "spheric-test2", "sloshing-decay",
         "sloshing-forced", "uniform-acceleration", "piston-wavemaker", "flap-wavemaker", "towed-box", "galilean")
#: The files whose blocks ``rbcsph report`` rebuilds, relative to the repository root.
FILES = ("README.md", "docs/validation.md")
#: Where the stored results are, relative to the repository root.
RESULTS_DIR = "docs/results"


def load_results(folder: Path | str) -> dict[str, dict]:
    """Every stored result ``folder/*.json`` by its file name (``hydrostatic``, or ``hydrostatic-25`` for a
    second measurement of the same validation), in the order of their validations in :data:`ORDER`."""
    found = {}
    for path in sorted(Path(folder).glob("*.json")):
        result = load(path)
        name = result["validation"]
        if not (path.stem == name or path.stem.startswith(name + "-")):
            raise InputError(f"{path}: holds the result of {name!r}; name it {name}.json or {name}-WHAT.json")
        found[path.stem] = result
    rank = {name: i for i, name in enumerate(ORDER)}
    return dict(sorted(found.items(), key=lambda kv: (rank.get(kv[1]["validation"], len(ORDER)), kv[0])))


def _met(row: dict) -> str:
    return {True: "yes", False: "**no**", None: ""}[row["met"]]


def _cell(text) -> str:
    return "" if text is None else str(text).replace("|", "\\|")


def measured_at(result: dict) -> str:
    """``commit 29ef760`` (``+ local changes`` when the checkout was dirty), or the version outside a checkout."""
    if result.get("commit") is None:
        return f"version {result.get('version')}"
    return f"commit {result['commit']}" + (" + local changes" if result.get("dirty") else "")


def earlier_recipe(result: dict) -> bool:
    """True when the result was measured with recipe keys that differ from those its case resolves to today
    (a built-in case: :func:`rbcsph.config.recipes.recipe_values` of it, its own overrides included; any other:
    the recipe's table, :data:`rbcsph.config.recipes.RECIPES`), or without a key the recipe has now: a number
    of an earlier version of the recipe, not re-measured."""
    from rbcsph.config.case_files import builtin_cases, load_case
    from rbcsph.config.recipes import RECIPES, recipe_values

    recipe = result.get("recipe")
    if not recipe or recipe.get("name") not in RECIPES:
        return False
    case = result.get("case")
    if case in builtin_cases():
        today = recipe_values(load_case(case).solver)
    else:
        today = RECIPES[recipe["name"]]
    return any(key not in recipe["keys"] or recipe["keys"][key] != value for key, value in today.items())


def recipe_words(result: dict) -> str:
    """``recipe "rbcsph"``, with a warning when that was an earlier version of it (:func:`earlier_recipe`)."""
    recipe = result["recipe"]
    if not recipe:
        return "no SPH recipe"
    return f"recipe \"{recipe['name']}\"" + (" **as it was before the recipe changed: not re-measured**"
                                             if earlier_recipe(result) else "")


def provenance_line(result: dict) -> str:
    """One line: the command, where and when it ran, and with which recipe."""
    machine = result["machine"]
    recipe_text = recipe_words(result)
    return (f"*`{result['command']}`: {measured_at(result)}, {result['date'][:10]}, {recipe_text}, "
            f"{machine['threads']} thread(s) on {machine['cpus']} CPUs ({machine['platform']}, Python "
            f"{machine['python']}); passed: {'yes' if result['passed'] else 'no'}.*")


def case_table(result: dict) -> str:
    """The table of one stored result, under its provenance line."""
    lines = [provenance_line(result), "", "| quantity | measured | target | met |", "|---|---|---|---|"]
    for row in result["checks"]:
        lines.append(f"| {_cell(row['quantity'])} | {format_value(row)} | {_cell(row['target'])} | {_met(row)} |")
    return "\n".join(lines) + "\n"


def summary_table(results: dict[str, dict]) -> str:
    """The README's table: each check with a target, each validation's command and commit once."""
    lines = ["| validation | quantity | measured | target | met | command, commit |", "|---|---|---|---|---|---|"]
    for name, result in results.items():
        rows = [r for r in result["checks"] if r["target"] is not None or r["met"] is not None]
        for i, row in enumerate(rows):
            where = (f"`{result['command']}`, {measured_at(result)}"
                     + (", an earlier recipe: not re-measured" if earlier_recipe(result) else "")) if i == 0 else ""
            lines.append(f"| {name if i == 0 else ''} | {_cell(row['quantity'])} | {format_value(row)} | "
                         f"{_cell(row['target'])} | {_met(row)} | {where} |")
    return "\n".join(lines) + "\n"


def block_text(name: str, results: dict[str, dict]) -> str:
    """What the block ``name`` holds, from ``results`` (:class:`InputError` if there is no such result)."""
    if name == SUMMARY:
        return summary_table(results)
    if name not in results:
        raise InputError(f"a results block names {name!r}, but there is no {RESULTS_DIR}/{name}.json")
    return case_table(results[name])


def rebuild(text: str, results: dict[str, dict]) -> str:
    """``text`` with every results block rewritten from ``results``."""
    return BLOCK.sub(lambda m: m.group(1) + block_text(m.group("name"), results) + m.group(4), text)


def stale_blocks(text: str, results: dict[str, dict]) -> list[str]:
    """The names of the blocks of ``text`` whose content is not what ``results`` give."""
    return [m.group("name") for m in BLOCK.finditer(text) if m.group("body") != block_text(m.group("name"), results)]


def report(root: Path | str, check_only: bool = False) -> dict[str, list[str]]:
    """Rebuild (or, with ``check_only``, only compare) the blocks of :data:`FILES` under ``root`` from
    ``root/docs/results``; return ``{file: names of the blocks that differed}``."""
    root = Path(root)
    results = load_results(root / RESULTS_DIR)
    stale, rebuilt = {}, {}
    for rel in FILES:  # every block is built before any file is written: a missing result changes nothing
        path = root / rel
        if not path.exists():
            raise InputError(f"{path}: no such file (run rbcsph report from the repository's root, or give --root)")
        text = path.read_text()
        stale[rel] = stale_blocks(text, results)
        if stale[rel]:
            rebuilt[path] = rebuild(text, results)
    if not check_only:
        for path, text in rebuilt.items():
            path.write_text(text)
    return stale
