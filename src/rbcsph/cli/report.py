"""``rbcsph report [--check] [--root DIR]``: the results tables of README.md and docs/validation.md, rebuilt
from the stored results docs/results/*.json (:mod:`rbcsph.validation.report`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from rbcsph.cli._common import user_errors


@user_errors
def report(
    check: Annotated[bool, typer.Option("--check", help="Change nothing: exit status 1 if a table differs from "
                                        "what its stored result gives.")] = False,
    root: Annotated[Path, typer.Option("--root", help="The repository's root.")] = Path("."),
) -> None:
    """Rebuild the results tables of README.md and docs/validation.md from docs/results/*.json.

    A table is the text between the comments <!-- results:NAME --> and <!-- /results -->, built from
    docs/results/NAME.json (NAME = summary: the README's table of every stored result)."""
    from rbcsph.validation.report import report as rebuild

    stale = rebuild(root, check_only=check)
    for rel, names in stale.items():
        if names:
            verb = "differs from its stored result" if check else "rebuilt"
            typer.echo(f"{rel}: {', '.join(names)}: {verb}")
    if check and any(stale.values()):
        typer.echo("run `rbcsph report` to rebuild the tables from docs/results/", err=True)
        raise typer.Exit(1)
    if not any(stale.values()):
        typer.echo("every results table matches docs/results/")


def register(app: typer.Typer) -> None:
    """Add the ``report`` command to the main app."""
    app.command("report")(report)
