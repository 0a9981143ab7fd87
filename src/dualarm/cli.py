"""The ``dualarm`` command. It only wires library calls together."""

from __future__ import annotations

import json
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

import dualarm as da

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


def _console() -> Console:
    return Console()


def _fail(message: str) -> None:
    _console().print(f"[red]error:[/red] {message}")
    raise typer.Exit(code=2)


@app.command()
def models(
    name: Annotated[
        str | None, typer.Argument(help="A built-in robot name or a URDF/MJCF path.")
    ] = None,
    carrier: Annotated[str | None, typer.Option(help="Add a carrier: 'planar'.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of tables.")] = False,
) -> None:
    """List the built-in robots with nv, joint groups and limits."""
    names = [name] if name else list(da.BUILTIN_ROBOTS)
    try:
        robots = [da.load_robot(n, carrier=carrier) for n in names]
    except da.DualArmError as exc:
        _fail(str(exc))
        return
    if as_json:
        typer.echo(json.dumps([r.summary() for r in robots] if not name else robots[0].summary(),
                              indent=2))  # fmt: skip
        return
    console = _console()
    overview = Table(title="dualarm robots")
    for col in ("robot", "nv", "groups", "tools", "locked"):
        overview.add_column(col)
    for robot in robots:
        groups = ", ".join(f"{k} {len(v)}" for k, v in robot.groups.items())
        overview.add_row(
            robot.name,
            str(robot.nv),
            groups,
            f"{robot.tool_frames['left']} / {robot.tool_frames['right']}",
            str(len(robot.locked_joints)),
        )
    console.print(overview)
    for robot in robots:
        lim = robot.limits
        table = Table(title=f"{robot.name}: joint limits")
        for col in ("#", "joint", "group", "q range [deg]", "v_max [deg/s]",
                    "a_max [rad/s^2]", "tau_max [N m]", "armature [kg m^2]"):  # fmt: skip
            table.add_column(col, justify="right" if col != "joint" else "left")
        group_of = {i: g for g, idx in robot.groups.items() for i in idx}
        for i, joint in enumerate(robot.joint_names):
            table.add_row(
                str(i),
                joint,
                group_of.get(i, ""),
                f"{np.rad2deg(lim.q_min[i]):.0f} .. {np.rad2deg(lim.q_max[i]):.0f}",
                f"{np.rad2deg(lim.v_max[i]):.0f}",
                f"{lim.a_max[i]:.2f}",
                f"{lim.tau_max[i]:.1f}",
                f"{robot.armature[i]:.3f}",
            )
        console.print(table)


def main() -> None:
    """Entry point for ``python -m dualarm``."""
    app()
