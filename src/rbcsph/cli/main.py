"""The ``rbcsph`` command line.

Each command group lives in its own module of this package and registers itself here, so that
``cli/main.py`` stays a table of contents:

- ``rbcsph collide``            one particle against walls (collision calculator)   -> ``cli/collide.py``
- ``rbcsph validate ...``       the paper's validation (Tables I-IX, Figs. 1-9)      -> ``cli/validate.py``
- ``rbcsph run ...``            run a case (built-in name or TOML file)              -> ``cli/run.py``
- ``rbcsph bench``              performance benchmark                                -> ``cli/bench.py``
- ``rbcsph budget CASE``        force budget of a set of particles during a run     -> ``cli/budget.py``
- ``rbcsph cases`` / ``case``   list and print the built-in case files              -> ``cli/cases.py``
- ``rbcsph study STUDY``        a parameter study on Dask (local or a cluster)      -> ``cli/study.py``
- ``rbcsph report [--check]``   README's and docs/validation.md's results tables     -> ``cli/report.py``
"""

from __future__ import annotations

import typer

from rbcsph.cli._common import OneLineErrorsGroup

app = typer.Typer(
    cls=OneLineErrorsGroup,  # usage errors as one line "error: ..." with exit status 2
    name="rbcsph",
    help=(
        "3-D SPH with physical reflective boundary conditions (Fraga Filho et al.).\n\n"
        "Start with:  rbcsph validate collisions   (the paper's Tables I-IX)\n\n"
        "then:        rbcsph run hydrostatic       (still water, paper 3.1)\n\n"
        "and:         rbcsph run dam-break         (3-D dam break vs experiment, paper 3.2)"
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _register() -> None:
    import importlib

    for name in ("collide", "validate", "run", "bench", "budget", "cases", "study", "report"):
        try:
            module = importlib.import_module(f"rbcsph.cli.{name}")
        except ModuleNotFoundError as exc:  # a command group not written yet
            if exc.name == f"rbcsph.cli.{name}":
                continue
            raise
        module.register(app)


_register()

if __name__ == "__main__":
    app()
