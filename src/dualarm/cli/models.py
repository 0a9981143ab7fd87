"""``dualarm models``: the built-in robots, their joint groups and limits."""

from __future__ import annotations

import json
from typing import Annotated

import numpy as np
import typer

from dualarm.cli._output import console, fail, num, print_rows
from dualarm.errors import DualArmError
from dualarm.robot import BUILTIN_ROBOTS, RobotModel, load_robot

__all__ = ["models"]


def _overview(robots: list[RobotModel]) -> list[list[str]]:
    rows = []
    for robot in robots:
        groups = ", ".join(f"{k} {len(v)}" for k, v in robot.groups.items())
        tools = f"{robot.tool_frames['left']} / {robot.tool_frames['right']}"
        rows.append([robot.name, str(robot.nv), groups, tools, str(len(robot.locked_joints))])
    return rows


def _limits(robot: RobotModel) -> list[list[str]]:
    lim = robot.limits
    group_of = {i: g for g, idx in robot.groups.items() for i in idx}
    return [
        [
            str(i),
            joint,
            group_of.get(i, ""),
            f"{np.rad2deg(lim.q_min[i]):.0f} .. {np.rad2deg(lim.q_max[i]):.0f}",
            num(float(np.rad2deg(lim.v_max[i]))),
            num(float(lim.a_max[i])),
            num(float(lim.tau_max[i])),
            num(float(robot.armature[i])),
        ]
        for i, joint in enumerate(robot.joint_names)
    ]


def models(
    name: Annotated[
        str | None, typer.Argument(help="A built-in robot name or a URDF/MJCF path.")
    ] = None,
    carrier: Annotated[str | None, typer.Option(help="Add a carrier: 'planar'.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of tables.")] = False,
) -> None:
    """List the built-in robots with nv, joint groups and limits."""
    names = [name] if name else list(BUILTIN_ROBOTS)
    try:
        robots = [load_robot(n, carrier=carrier) for n in names]
    except DualArmError as exc:
        fail(str(exc))
        return
    if as_json:
        data = [r.summary() for r in robots] if not name else robots[0].summary()
        typer.echo(json.dumps(data, indent=2))
        return
    out = console()
    print_rows(out, "dualarm robots", ("robot", "nv", "groups", "tools", "locked"),
               _overview(robots), left=(True, False, True, True, False))  # fmt: skip
    headers = ("#", "joint", "group", "q [deg]", "v_max [deg/s]", "a_max [rad/s^2]",
               "tau_max [N m]", "armature [kg m^2]")  # fmt: skip
    for robot in robots:
        print_rows(out, f"{robot.name}: joint limits", headers, _limits(robot),
                   left=(False, True, True, False, False, False, False, False), keys=2)  # fmt: skip
