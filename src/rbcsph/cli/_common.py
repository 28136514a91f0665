"""Shared helpers for CLI commands: one-line errors with exit status 2."""

from __future__ import annotations

import functools
import sys

import typer

from rbcsph.errors import RbcsphError


def fail(message: str, code: int = 2) -> None:
    """Print ``error: message`` on one line to stderr and exit with ``code``."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


def user_errors(func):
    """Decorator: turn :class:`RbcsphError` (and ``ValueError`` from validation) into a one-line error."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except RbcsphError as exc:
            fail(str(exc))
        except KeyboardInterrupt:
            typer.echo("interrupted", err=True)
            sys.exit(130)

    return wrapper
