"""The ``dualarm`` Typer app: every command registered from its own module.

The root group (:class:`~dualarm.cli._output.GuardedGroup`) runs every command, so each one
gets the same error handling: a library error is a one-paragraph message and exit code 2,
an unexpected exception a short message with the ``--debug`` hint and exit code 1.

Every command is a :class:`LiteralHelpCommand`: its help texts are shown as written. Typer's
help is rich markup, in which "[rad]" or "[s]" is a style tag and vanishes ("Duration ;
default the least."); the units are escaped, for every command at once.
"""

from __future__ import annotations

from typing import Annotated, Any

import typer
from rich.markup import escape
from typer.core import TyperCommand

from dualarm.cli._output import GuardedGroup
from dualarm.cli.bench import bench
from dualarm.cli.models import models
from dualarm.cli.plan import plan
from dualarm.cli.render import render
from dualarm.cli.reproduce import reproduce
from dualarm.cli.simulate import simulate
from dualarm.cli.sweep import sweep
from dualarm.cli.tune import tune

__all__ = ["LiteralHelpCommand", "app", "main"]


class LiteralHelpCommand(TyperCommand):
    """A command whose help texts (its own and its options' and arguments') are literal text.

    Rich markup would take a unit in brackets for a style tag and drop it; escaped, "[rad]"
    and "[s]" are shown as they are written.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        for item in (self, *self.params):
            for attribute in ("help", "short_help"):
                text = getattr(item, attribute, None)
                if isinstance(text, str):
                    setattr(item, attribute, escape(text))


app = typer.Typer(
    name="dualarm",
    cls=GuardedGroup,
    help="Cooperative control of dual-arm robots under joint angle, velocity and "
    "acceleration limits.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_show_locals=False,
)


@app.callback()
def _root(
    debug: Annotated[
        bool, typer.Option("--debug", help="Show the full traceback of any error.")
    ] = False,
) -> None:
    """Cooperative control of dual-arm robots: plan, control, simulate, measure, report."""


for _command in (models, plan, simulate, reproduce, sweep, tune, render, bench):
    app.command(cls=LiteralHelpCommand)(_command)


def main() -> None:
    """Entry point for ``python -m dualarm``."""
    app()
