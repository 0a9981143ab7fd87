"""``dualarm models``: the built-in robots, their joint groups and limits; ``models check FILE``."""

from __future__ import annotations

import json
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape

from dualarm.cli._output import console, fail, num, print_rows
from dualarm.errors import DualArmError
from dualarm.robot import BUILTIN_ROBOTS, RobotModel, load_robot
from dualarm.robot.check import CheckReport, check_robot

__all__ = ["models"]

UNITS = {"revolute": "rad", "prismatic": "m"}
"""Per joint kind: the unit of q (v_max per s, a_max per s^2; tau_max N m or N)."""


def _overview(robots: list[RobotModel]) -> list[list[str]]:
    rows = []
    for robot in robots:
        groups = ", ".join(f"{k} {len(v)}" for k, v in robot.groups.items())
        tools = f"{robot.tool_frames['left']} / {robot.tool_frames['right']}"
        rows.append([robot.name, str(robot.nv), groups, tools, str(len(robot.locked_joints))])
    return rows


def _limits(robot: RobotModel) -> list[list[str]]:
    lim = robot.limits
    return [
        [
            str(i),
            joint,
            robot.group_of(i),
            UNITS[robot.joint_kinds[i]],
            f"{num(float(lim.q_min[i]))} .. {num(float(lim.q_max[i]))}",
            num(float(lim.v_max[i])),
            num(float(lim.a_max[i])),
            num(float(lim.tau_max[i])),
            num(float(robot.armature[i])),
        ]
        for i, joint in enumerate(robot.joint_names)
    ]


def _print_check(out: Console, report: CheckReport) -> None:
    out.print(f"[bold]{escape(report.path)}[/bold]")
    for group, joints in report.groups.items():
        out.print(f"  {group} ({len(joints)}): {escape(', '.join(joints) or '(none)')}")
    if report.tools:
        out.print(
            f"  tool frames: left {escape(report.tools['left'])}, "
            f"right {escape(report.tools['right'])}"
        )
    if report.decisions:
        out.print("how they were found:")
        for decision in report.decisions:
            out.print(f"  - {escape(decision)}")
    if report.locked:
        out.print(f"locked joints ({len(report.locked)}, held at q = 0):")
        for joint, why in report.locked.items():
            out.print(f"  - {escape(joint)}: {escape(why)}")
    if report.joints:
        rows = [
            [
                j.name,
                j.group,
                num(j.limits["v_max"]),
                j.sources["v_max"],
                num(j.limits["a_max"]),
                j.sources["a_max"],
                num(j.limits["tau_max"]),
                j.sources["tau_max"],
            ]
            for j in report.joints
        ]
        headers = ("joint", "group", "v_max", "from", "a_max", "from", "tau_max", "from")
        print_rows(
            out,
            "limits [rad or m, per s, per s^2; N m or N] and their source",
            headers,
            rows,
            left=(True, True, False, True, False, True, False, True),
        )
        prismatic = [j.name for j in report.joints if j.kind == "prismatic"]
        if prismatic:
            out.print(f"prismatic (m, m/s, m/s^2, N): {escape(', '.join(prismatic))}")
    if report.warnings:
        out.print("[yellow]warnings:[/yellow]")
        for warning in report.warnings:
            out.print(f"  - {escape(warning)}")
    if report.error is not None:
        out.print(f"[red]cannot load:[/red] {escape(report.error)}")


def _check(file: str | None, tools: tuple[str, str] | None, as_json: bool) -> None:
    if file is None:
        raise typer.BadParameter("models check needs a FILE: dualarm models check robot.urdf")
    report = check_robot(file, tools=tools)
    if as_json:
        typer.echo(json.dumps(report.to_dict(), indent=2))
    else:
        _print_check(console(), report)
    if not report.ok:
        raise typer.Exit(code=1)


def models(
    name: Annotated[
        str | None,
        typer.Argument(help="A built-in robot name or a URDF/MJCF path; or 'check'."),
    ] = None,
    file: Annotated[
        str | None, typer.Argument(help="With 'check': the URDF/MJCF file to check.")
    ] = None,
    carrier: Annotated[str | None, typer.Option(help="Add a carrier: 'planar'.")] = None,
    tools: Annotated[
        tuple[str, str] | None,
        typer.Option(help="With 'check': the left and right tool frames, if not found."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of tables.")] = False,
) -> None:
    """List the built-in robots with nv, joint groups and limits.

    `dualarm models check FILE [--tools LEFT RIGHT] [--json]` shows what the loader finds in a
    description: the arms, torso, tool frames and locked joints and why, where each limit came
    from, and warnings; it exits with code 1 when no two arms can be found.
    """
    if name == "check":
        if carrier is not None:
            raise typer.BadParameter("--carrier does not apply to models check")
        _check(file, tools, as_json)
        return
    if file is not None or tools is not None:
        raise typer.BadParameter(
            f"a second argument ({file!r}) and --tools apply only to 'models check FILE'"
            if file is not None
            else "--tools applies only to 'models check FILE'"
        )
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
    print_rows(
        out,
        "dualarm robots",
        ("robot", "nv", "groups", "tools", "locked"),
        _overview(robots),
        left=(True, False, True, True, False),
    )
    headers = ("#", "joint", "group", "unit", "q", "v_max /s", "a_max /s^2", "tau_max", "armature")
    for robot in robots:
        print_rows(
            out,
            f"{robot.name}: joint limits (rad or m; tau_max N m or N)",
            headers,
            _limits(robot),
            left=(False, True, True, True, False, False, False, False, False),
            keys=2,
        )
