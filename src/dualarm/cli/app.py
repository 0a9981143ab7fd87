"""The ``dualarm`` Typer app: every command registered from its own module."""

from __future__ import annotations

import typer

from dualarm.cli.bench import bench
from dualarm.cli.models import models
from dualarm.cli.plan import plan
from dualarm.cli.render import render
from dualarm.cli.reproduce import reproduce
from dualarm.cli.simulate import simulate
from dualarm.cli.sweep import sweep
from dualarm.cli.tune import tune

__all__ = ["app", "main"]

app = typer.Typer(
    name="dualarm",
    help="Cooperative control of dual-arm robots under joint angle, velocity and "
    "acceleration limits.",
    no_args_is_help=True,
    add_completion=False,
)


@app.callback()
def _root() -> None:
    """Cooperative control of dual-arm robots: plan, control, simulate, measure, report."""


for _command in (models, plan, simulate, reproduce, sweep, tune, render, bench):
    app.command()(_command)


def main() -> None:
    """Entry point for ``python -m dualarm``."""
    app()
