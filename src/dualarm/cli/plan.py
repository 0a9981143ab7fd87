"""``dualarm plan``: a synchronised three-phase move, its phases per joint."""

from __future__ import annotations

from dataclasses import replace
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console

from dualarm.cli._output import console, fail, num, print_rows
from dualarm.errors import ConfigError, DualArmError
from dualarm.planning import plan_synchronized
from dualarm.planning.export import ExportOptions, ExportReport, export_trajectory
from dualarm.report.figures import plot_trajectory, save
from dualarm.robot import RobotModel, load_robot

__all__ = ["EXPORT_OPTIONS", "export_options", "parse_joint_target", "plan"]


def parse_joint_target(robot: RobotModel, text: str) -> np.ndarray:
    """A named pose or comma-separated joint values [rad]."""
    if text in robot.poses:
        return robot.pose(text)
    try:
        values = np.array([float(x) for x in text.replace(" ", "").split(",") if x], dtype=float)
    except ValueError:
        raise ConfigError(
            f"--to must be a named pose ({', '.join(robot.poses)}) or {robot.nv} comma-separated "
            f"joint values [rad], got {text!r}"
        ) from None
    if values.shape != (robot.nv,):
        raise ConfigError(f"--to needs {robot.nv} joint values, got {values.size}")
    return values


EXPORT_OPTIONS = {
    "robot_format": "--robot-format",
    "max_points": "--max-points",
    "tolerance_rad": "--tolerance",
    "goal_tolerance_rad": "--goal-tolerance",
    "goal_time_tolerance_s": "--goal-time-tolerance",
}
"""The command-line option of each :class:`ExportOptions` field ``dualarm plan`` sets."""


def export_options(export: str | None, **values: Any) -> ExportOptions:
    """The export's options from the command line, checked before anything is planned.

    Each field is set in the order of :data:`EXPORT_OPTIONS`, so an error names the first bad
    option (``--max-points: max_points must be ...``). An export option given a value other
    than its default without ``--export`` is an error: it would do nothing.

    Raises:
        ConfigError: a bad option value, or an export option without ``--export``.
    """
    options = ExportOptions()
    for field, option in EXPORT_OPTIONS.items():
        try:
            options = replace(options, **{field: values[field]})
        except ConfigError as exc:
            raise ConfigError(f"{option}: {exc}") from None
    if not export:
        given = [
            opt for f, opt in EXPORT_OPTIONS.items() if values[f] != getattr(ExportOptions(), f)
        ]
        if given:
            verb, them = ("applies", "it") if len(given) == 1 else ("apply", "them")
            raise ConfigError(
                f"{', '.join(given)} only {verb} to an export: add --export PATH (.yaml, .mcap "
                f"or .csv) or leave {them} out"
            )
    return options


def plan(  # noqa: PLR0913 - one CLI option per parameter
    to: Annotated[
        str, typer.Option(help="Goal: a named pose or comma-separated joint values [rad].")
    ],
    robot: Annotated[str, typer.Option(help="Robot name or description path.")] = "sda10",
    start: Annotated[
        str, typer.Option("--from", help="Start: a named pose or joint values.")
    ] = "home",
    mode: Annotated[str, typer.Option(help="min_accel or fixed_accel.")] = "min_accel",
    accel_scale: Annotated[float, typer.Option(help="Fraction of a_max the plan may use.")] = 0.8,
    duration: Annotated[float | None, typer.Option(help="Duration [s]; default the least.")] = None,
    plot: Annotated[str | None, typer.Option(help="Write a q/v/a plot to this PNG.")] = None,
    export: Annotated[
        str | None,
        typer.Option(
            help="Write the plan for a robot: .yaml (FollowJointTrajectory goal), "
            ".mcap (ROS 2 bag) or .csv."
        ),
    ] = None,
    robot_format: Annotated[
        str, typer.Option(help="The export's rule set: motoros2 or jtc.")
    ] = "motoros2",
    max_points: Annotated[int, typer.Option(help="The most points in the export.")] = 200,
    tolerance: Annotated[
        float, typer.Option(help="Allowed |controller's cubic - plan| per joint, in rad.")
    ] = 1e-4,
    goal_tolerance: Annotated[
        float, typer.Option(help="The goal's goal_tolerance position per joint, in rad.")
    ] = 0.01,
    goal_time_tolerance: Annotated[
        float, typer.Option(help="The goal's goal_time_tolerance, in s.")
    ] = 0.5,
) -> None:
    """Plan a synchronised three-phase move and print its phases per joint."""
    report = None
    try:
        options = export_options(
            export,
            robot_format=robot_format,
            max_points=max_points,
            tolerance_rad=tolerance,
            goal_tolerance_rad=goal_tolerance,
            goal_time_tolerance_s=goal_time_tolerance,
        )
        rob = load_robot(robot)
        q0, q1 = parse_joint_target(rob, start), parse_joint_target(rob, to)
        traj = plan_synchronized(
            q0, q1, rob.limits, mode=mode, duration=duration, accel_scale=accel_scale
        )
        if export:
            report = export_trajectory(traj, export, options=options)
    except DualArmError as exc:
        fail(str(exc))
        return
    t1, t2 = traj.switch_times
    rows = [
        [
            name,
            num(float(q1[i] - q0[i])),
            num(float(traj.a_phase[i])),
            num(float(t1[i])),
            num(float(t2[i])),
            num(float(traj.cruise_velocity[i])),
            num(float(abs(traj.a_phase[i]) / rob.limits.a_max[i])),
        ]
        for i, name in enumerate(rob.joint_names)
    ]
    out = console()
    headers = (
        "joint",
        "dq [rad]",
        "a_phase [rad/s^2]",
        "t1 [s]",
        "t2 [s]",
        "cruise [rad/s]",
        "|a_phase|/a_max",
    )
    print_rows(out, f"{rob.name}: {mode} plan, tm = {num(float(traj.duration))} s", headers, rows)
    if plot:
        path = save(plot_trajectory(traj, rob.limits), plot)
        out.print(f"wrote {path}", highlight=False)
    if report is not None:
        _print_export(out, report)


def _print_export(out: Console, report: ExportReport) -> None:
    """What the export wrote and checked, in one line each."""
    opts = report.options
    out.print(
        f"wrote {report.path} ({report.format}, {opts.robot_format}): {len(report.points)} "
        f"points, cubic within {num(float(report.error_bound_rad.max()))} rad of the plan "
        f"(tolerance {num(opts.tolerance_rad)}); peak |a|/a_max "
        f"{num(float(report.peak_accel_ratio.max()))}, peak |v|/v_max "
        f"{num(float(report.peak_velocity_ratio.max()))}",
        highlight=False,
    )
