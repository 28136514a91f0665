"""Make the built-in case files follow the recipes of ``rbcsph.config.recipes.RECIPES`` after a recipe changed.

A case file shows each key of its recipe that it does not override as a comment line
``# key = VALUE  # from recipe "NAME". text`` (tests/test_case_files.py checks it). This tool, for every
built-in case file (src/rbcsph/cases/*.toml) or the files given:

- rewrites VALUE (and NAME) of each such comment line to its recipe's value now, keeping its text and the
  column of its ``#`` where the new value fits;
- turns a key that the file spells with its recipe's value into such a comment line, its comment kept as
  the text (check the text then: a "(default ...)" in it may be stale);
- names each key of the recipe that the file neither spells nor shows (a new recipe key: add its comment
  line where it belongs by hand), and says if the file no longer loads (a key left to its recipe whose new
  value does not fit the case's other keys: spell the value the case needs).

Every other line is left as it is. A key given another value than its recipe's stays spelt: the case
overrides it (tests/test_case_files.py, BUILTIN_RECIPES lists them).

    python tools/recipe_comments.py            # rewrite the files, list what changed
    python tools/recipe_comments.py --check    # rewrite nothing; exit 1 if a file does not follow
"""

from __future__ import annotations

import argparse
import re
import sys
import tomllib
from pathlib import Path

from rbcsph.config.case_files import builtin_cases, case_from_dict
from rbcsph.config.recipes import DEFAULT_RECIPE, RECIPE_KEYS, RECIPES, UNSET_WORD
from rbcsph.errors import InputError

HEADER = re.compile(r"^\[\[?\s*([\w.-]+)\s*\]\]?\s*(#.*)?$")
SHOWN = re.compile(r'^# (\w+) = (.+?)(\s+)# from recipe "([\w-]+)"(.*)$')
SPELT = re.compile(r"^(\w+)\s*=")


def toml_value(value) -> str:
    """A recipe's value as a case file writes it (an unset value as the unset word)."""
    if value is None:
        value = UNSET_WORD
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    return repr(value)


def same(a, b) -> bool:
    """Equal values of the same kind (``true`` is not 1)."""
    return (a is b) if isinstance(a, bool) or isinstance(b, bool) else a == b


def recipe_key(table: str | None, leaf: str) -> str | None:
    """The recipe key of ``leaf`` in the TOML table ``table`` (``delta_sph.form`` in [solver.delta_sph])."""
    if table == "solver":
        key = leaf
    elif table and table.startswith("solver."):
        key = f"{table[len('solver.'):]}.{leaf}"
    else:
        return None
    return key if key in RECIPE_KEYS else None


def parse_value(text: str):
    """``text``, a TOML value, read, or a ValueError."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError as error:
        raise ValueError(text) from error


def split_spelt(line: str) -> tuple[str, str, str] | None:
    """(key, value text, comment after '#' or '') of a one-line ``key = value  # comment``, else None."""
    match = SPELT.match(line)
    if not match:
        return None
    rest = line[match.end():]
    for cut in [i for i, c in enumerate(rest) if c == "#"] + [len(rest)]:
        try:
            parse_value(rest[:cut].strip())
        except ValueError:
            continue
        return match.group(1), rest[:cut].strip(), rest[cut + 1:].strip()
    return None


#: The column of the comments in the case files (their continuation lines start there).
COMMENT_COLUMN = 30


def padded(prefix: str, column: int) -> str:
    """``prefix`` and the spaces up to ``column``, at least two; a column past :data:`COMMENT_COLUMN` (a long
    value's) moves back to it, or to two spaces after ``prefix``."""
    if column > COMMENT_COLUMN:
        column = COMMENT_COLUMN
    return prefix + " " * max(2, column - len(prefix))


def follow(text: str) -> tuple[str, list[str], list[str]]:
    """The file's text following its recipe, what was changed and what is missing (one line each)."""
    recipe = tomllib.loads(text).get("solver", {}).get("recipe", DEFAULT_RECIPE)
    values = RECIPES[recipe]
    lines = text.splitlines(keepends=True)
    notes, seen, table = [], set(), None
    for i, line in enumerate(lines):
        body, end = line.rstrip("\r\n"), line[len(line.rstrip("\r\n")):]
        if header := HEADER.match(body):
            table = header.group(1)
            continue
        if shown := SHOWN.match(body):
            leaf, old, spaces, name, tail = shown.groups()
            if (key := recipe_key(table, leaf)) is None:
                continue
            seen.add(key)
            try:
                unchanged = name == recipe and same(parse_value(old), parse_value(toml_value(values[key])))
            except ValueError:
                unchanged = False
            if unchanged:
                continue
            column = len(f"# {leaf} = {old}") + len(spaces)
            new = padded(f"# {leaf} = {toml_value(values[key])}", column) + f'# from recipe "{recipe}"{tail}'
            lines[i] = new + end
            notes.append(f"solver.{key}: shown as {old} (recipe {name!r}), the recipe's is {toml_value(values[key])}")
        elif (spelt := split_spelt(body)) and (key := recipe_key(table, spelt[0])) is not None:
            seen.add(key)
            leaf, old, comment = spelt
            if not same(parse_value(old), parse_value(toml_value(values[key]))):
                continue  # the case overrides its recipe
            column = body.index("#") if comment else 0
            text_after = f" {comment[:1].upper()}{comment[1:]}" if comment else ""
            lines[i] = padded(f"# {leaf} = {old}", column) + f'# from recipe "{recipe}".{text_after}' + end
            notes.append(f"solver.{key} = {old}: the recipe's value, so a comment line")
    missing = [f"solver.{key}: no line shows it (add '# {key.split('.')[-1]} = {toml_value(values[key])}  "
               f"# from recipe \"{recipe}\". ...' where it belongs)" for key in RECIPE_KEYS if key not in seen]
    return "".join(lines), notes, missing


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("files", nargs="*", type=Path, help="case files (default: every built-in case)")
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 if a file does not follow")
    args = parser.parse_args(argv)
    paths = args.files or sorted(builtin_cases().values())
    status = 0
    for path in paths:
        text = path.read_text(encoding="utf-8")
        new, notes, missing = follow(text)
        try:  # a key left to a recipe whose value changed may no longer fit the case's other keys
            case_from_dict(tomllib.loads(new), source=path.name)
        except InputError as error:
            missing.append(f"does not load now: {error}")
        for note in notes + missing:
            print(f"{path.name}: {note}")
        if new != text and not args.check:
            path.write_text(new, encoding="utf-8")
        status |= int(bool(missing) or (args.check and new != text))
    return status


if __name__ == "__main__":
    sys.exit(main())
