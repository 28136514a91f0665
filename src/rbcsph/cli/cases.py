"""``rbcsph cases``, ``rbcsph case show`` and ``rbcsph case reference``: list the built-in cases, print their
TOML files, and print the reference of every case key (docs/case-files.md, :mod:`rbcsph.config.reference`).

The files document themselves (every key with its meaning, unit, default and the paper's value; the keys
a case takes from its recipe, ``solver.recipe``, as comment lines with their value and
``# from recipe "NAME"``), so the way to a new case is::

    rbcsph case show dam-break > my.toml      # edit my.toml, then
    rbcsph run my.toml

``--resolved`` (or any ``--set``) prints instead the case as it is run: every key with its resolved value,
the recipe's keys as comment lines that say so.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console
from rich.table import Table

from rbcsph.config.case_files import builtin_cases, case_to_toml, load_case, particle_count
from rbcsph.cli._common import fail, user_errors
from rbcsph.errors import InputError

case_app = typer.Typer(name="case", help="Show a built-in case file (rbcsph case show NAME > my.toml), or the "
                                        "reference of every case key (rbcsph case reference).",
                       no_args_is_help=True, add_completion=False)


@user_errors
def list_cases() -> None:
    """List the built-in cases: name, kind, number of particles and what each is."""
    table = Table(title="built-in cases  (rbcsph case show NAME > my.toml;  rbcsph run NAME)")
    table.add_column("name", style="bold")
    table.add_column("kind")
    table.add_column("particles", justify="right")
    table.add_column("description")
    for name in builtin_cases():
        case = load_case(name)
        table.add_row(name, case.kind, f"{particle_count(case):,}", case.description)
    Console(width=max(Console().width, 100)).print(table)


@case_app.command("show")
@user_errors
def show(
    name: Annotated[str, typer.Argument(help="Name of a built-in case (see: rbcsph cases).")],
    set_: Annotated[Optional[list[str]], typer.Option(
        "--set", metavar="KEY=VALUE",
        help="Override a key (repeatable), e.g. --set solver.dt=5e-5; the case is then printed as "
             "resolved TOML, without the comments.")] = None,
    resolved: Annotated[bool, typer.Option(
        "--resolved", help="Print the case as it is run (every key with its resolved value; the keys of its "
                           "recipe as comments '# from recipe \"NAME\"'), not the commented file.")] = False,
) -> None:
    """Print a built-in case file verbatim, with its comments (redirect it to a file to edit it); the keys it
    takes from its recipe are comment lines with their value and '# from recipe "NAME"'."""
    cases = builtin_cases()
    if name not in cases:
        import difflib

        close = difflib.get_close_matches(name, cases, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        fail(f"no built-in case '{name}'{hint}; built-in cases: {', '.join(cases)}")
    if set_ or resolved:
        typer.echo(case_to_toml(load_case(name, set_ or ())), nl=False)
        return
    try:
        text = cases[name].read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read the built-in case {name}: {exc}") from None
    typer.echo(text, nl=False)


@case_app.command("reference")
@user_errors
def reference(
    check: Annotated[Optional[Path], typer.Option(
        "--check", metavar="FILE", help="instead of printing it, exit 1 if FILE (docs/case-files.md) differs "
                                        "from it")] = None,
) -> None:
    """Print the case-file reference (Markdown: every key with its type, unit, meaning, default and allowed
    values, the recipes, the built-in cases and the checks across keys), generated from the models:
    'rbcsph case reference > docs/case-files.md' in a source checkout."""
    from rbcsph.config.reference import render

    text = render()
    if check is None:
        typer.echo(text, nl=False)
        return
    if not check.is_file() or check.read_text(encoding="utf-8") != text:
        fail(f"{check} is out of date: run rbcsph case reference > {check}", code=1)


def register(app: typer.Typer) -> None:
    """Add ``rbcsph cases`` and ``rbcsph case show`` to the command line."""
    app.command("cases", help="List the built-in cases (name, kind, particles, description).")(list_cases)
    app.add_typer(case_app, name="case")
