"""Shared helpers for CLI commands: one-line errors with exit status 2, one-line warnings, the ``--device``
option."""

from __future__ import annotations

import contextlib
import functools
import sys
import warnings
from enum import Enum
from typing import Annotated, Optional

import typer
from typer.core import TyperGroup

from rbcsph.errors import CaseWarning, RbcsphError


class Device(str, Enum):
    """The processors ``--device`` names (the key ``solver.device``)."""

    cpu = "cpu"
    cuda = "cuda"


#: ``--device cpu|cuda`` of every command that runs a case: the same as ``--set solver.device=...``.
DeviceOption = Annotated[Optional[Device], typer.Option(
    "--device", case_sensitive=False,
    help="where the step runs: 'cpu' (Numba's threads on this machine's cores; the default) or 'cuda' (an "
         "NVIDIA GPU, after pip install 'rbcsph\\[cuda]'; it runs the recipe \"rbcsph\" with walls at rest and "
         "refuses, on one line, any option it does not take). The same as --set solver.device=...")]


def device_overrides(device: Optional[Device]) -> list[str]:
    """The ``--set`` override of ``--device`` (none when it is not given: the case's own ``solver.device``)."""
    return [] if device is None else [f'solver.device="{Device(device).value}"']


def _click_exception_types() -> tuple[type[Exception], ...]:
    """click's ``ClickException``: Typer >= 0.2x raises that of its own copy of click, older Typer
    that of click itself; catch both where present."""
    found: list[type[Exception]] = []
    try:
        from typer._click.exceptions import ClickException as typer_click_exception

        found.append(typer_click_exception)
    except ImportError:
        pass
    try:
        import click

        found.append(click.ClickException)
    except ImportError:
        pass
    return tuple(found)


_CLICK_ERRORS = _click_exception_types()


def fail(message: str, code: int = 2) -> None:
    """Print ``error: message`` on one line to stderr and exit with ``code``."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


@contextlib.contextmanager
def one_line_warnings():
    """Print each :class:`~rbcsph.errors.CaseWarning` (a case measured to fail, physics far from any fluid)
    as one line ``warning: ...`` on stderr, once per command (a case checked twice, as ``--spacing`` does,
    warns once); other warnings as Python prints them."""
    with warnings.catch_warnings():
        warnings.simplefilter("always", CaseWarning)
        show = warnings.showwarning
        printed: set[str] = set()

        def one_line(message, category, filename, lineno, file=None, line=None):
            if issubclass(category, CaseWarning):
                if str(message) not in printed:
                    printed.add(str(message))
                    typer.echo(f"warning: {message}", err=True)
            else:
                show(message, category, filename, lineno, file, line)

        warnings.showwarning = one_line
        yield


def user_errors(func):
    """Decorator: turn :class:`RbcsphError` (every user error: :class:`~rbcsph.errors.InputError` from
    validation included) into a one-line error with exit status 2, and print each case warning on one line
    (:func:`one_line_warnings`); anything else is a bug and keeps its traceback."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            with one_line_warnings():
                return func(*args, **kwargs)
        except RbcsphError as exc:
            fail(str(exc))
        except KeyboardInterrupt:
            typer.echo("interrupted", err=True)
            sys.exit(130)

    return wrapper


@contextlib.contextmanager
def _one_line_click_errors():
    try:
        yield
    except _CLICK_ERRORS as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":  # ``rbcsph`` alone: show the help as usual
            raise
        fail(" ".join(exc.format_message().split()), code=exc.exit_code)


class OneLineErrorsGroup(TyperGroup):
    """Top-level command group whose usage errors (a missing option, a non-number, an unknown command)
    print as one line ``error: ...`` on stderr with exit status 2, instead of click's usage text or
    Typer's boxed panel. Errors of sub-commands and sub-groups surface through :meth:`invoke`."""

    def make_context(self, info_name, args, parent=None, **extra):
        with _one_line_click_errors():
            return super().make_context(info_name, args, parent=parent, **extra)

    def invoke(self, ctx):
        with _one_line_click_errors():
            return super().invoke(ctx)
