"""Export a plan for a real robot: a FollowJointTrajectory goal (YAML), a ROS 2 bag (MCAP), CSV.

:func:`export_trajectory` resamples the trajectory (:func:`~dualarm.planning.export_points.
resample`), checks the points against the limits and the robot interface's rules
(:func:`~dualarm.planning.export_points.check_goal`) and only then writes the file, atomically:

- ``.yaml``: a ``control_msgs/action/FollowJointTrajectory`` goal, as ``ros2 action send_goal``
  reads it: ``trajectory`` (every joint, in the robot's order; positions and velocities, no
  accelerations), ``goal_tolerance`` (one entry per joint) and ``goal_time_tolerance``.
- ``.mcap``: a ROS 2 bag with the same ``trajectory`` as one ``trajectory_msgs/msg/
  JointTrajectory`` message on ``/dualarm/plan`` (the ``ros`` extra, via rosbags).
- ``.csv``: one row per point: ``time_from_start_s``, then ``q__<joint>`` [rad or m] and
  ``v__<joint>`` [rad/s or m/s] for every joint.

The ROS messages come from :mod:`dualarm._ros`, shared with the run bag.
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from dualarm._io import atomic_write_bytes
from dualarm._ros import INSTALL_HINT, McapBag, RosMessages
from dualarm.errors import ConfigError
from dualarm.planning.base import TrajectoryBase
from dualarm.planning.export_cubic import cubic_segments, cubic_velocity_extrema
from dualarm.planning.export_points import (
    ROBOT_FORMATS,
    ExportPoints,
    check_goal,
    check_max_points,
    resample,
)
from dualarm.robot.limits import JointLimits

__all__ = ["FORMATS", "PLAN_TOPIC", "ExportOptions", "ExportReport", "export_trajectory"]

FORMATS = ("yaml", "mcap", "csv")
"""File formats, chosen by the path's suffix or ``format=``."""

PLAN_TOPIC = "/dualarm/plan"
"""The topic of the plan in an exported ``.mcap``."""


@dataclass(frozen=True)
class ExportOptions:
    """How a plan is exported; every field checked on construction.

    Attributes:
        robot_format: ``"motoros2"`` (default) or ``"jtc"``: the rule set.
        max_points: the most points in the goal (default 200; motoros2 allows 2 to 200).
        tolerance_rad: the allowed |controller's cubic - plan| per joint [rad] (1e-4).
        goal_tolerance_rad: ``goal_tolerance`` position per joint [rad] (0.01); 0 leaves it
            to the controller's default.
        goal_time_tolerance_s: ``goal_time_tolerance`` [s] (0.5).
        check_dt_s: the step of the error check's grid [s] (1e-3).
    """

    robot_format: str = "motoros2"
    max_points: int = 200
    tolerance_rad: float = 1e-4
    goal_tolerance_rad: float = 0.01
    goal_time_tolerance_s: float = 0.5
    check_dt_s: float = 1e-3

    def __post_init__(self) -> None:
        check_max_points(self.max_points, self.robot_format)
        for name, low_open in (
            ("tolerance_rad", True),
            ("goal_tolerance_rad", False),
            ("goal_time_tolerance_s", False),
            ("check_dt_s", True),
        ):
            value = getattr(self, name)
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
            ok = ok and math.isfinite(value) and (value > 0 if low_open else value >= 0)
            if not ok:
                bound = "> 0" if low_open else ">= 0"
                raise ConfigError(f"{name} must be a finite number {bound}, got {value!r}")


@dataclass(frozen=True, eq=False)
class ExportReport:
    """What was written, and what was checked.

    Attributes:
        path: the file written.
        format: ``"yaml"``, ``"mcap"`` or ``"csv"``.
        options: the export options.
        points: the goal's points.
        error_bound_rad: per joint, the bound on |controller's cubic - plan| [rad].
        peak_accel_ratio: per joint, the cubic's peak |a| / a_max.
        peak_velocity_ratio: per joint, the cubic's peak |v| / v_max.
    """

    path: Path
    format: str
    options: ExportOptions
    points: ExportPoints
    error_bound_rad: np.ndarray
    peak_accel_ratio: np.ndarray
    peak_velocity_ratio: np.ndarray


def _format(path: Path, format: str | None) -> str:
    """The format of ``path``: ``format`` if given (it must agree with a known suffix)."""
    suffix = path.suffix.lstrip(".").lower()
    format = "yaml" if format == "yml" else format
    from_suffix = "yaml" if suffix == "yml" else suffix
    if format is not None and (not isinstance(format, str) or format not in FORMATS):
        raise ConfigError(
            f"format must be one of {', '.join(FORMATS)} (or None: from the "
            f"file's suffix); got {format!r}"
        )
    if format is None and from_suffix not in FORMATS:
        raise ConfigError(
            f"export path must end in .yaml (or .yml), .mcap or .csv (or give format=, one of "
            f"{', '.join(FORMATS)}); got {str(path)!r}"
        )
    fmt = format if format is not None else from_suffix
    if from_suffix in FORMATS and from_suffix != fmt:
        raise ConfigError(
            f"format={fmt!r} contradicts the suffix of {str(path)!r} ({from_suffix}); give a "
            f"path ending in .{fmt} or format={from_suffix!r}"
        )
    if fmt == "mcap" and from_suffix != "mcap":
        raise ConfigError(f"an mcap export's path must end in .mcap, got {str(path)!r}")
    return fmt


def _options(options: ExportOptions | None, overrides: dict[str, Any]) -> ExportOptions:
    valid = [f.name for f in fields(ExportOptions)]
    unknown = sorted(set(overrides) - set(valid))
    if unknown:
        raise ConfigError(f"unknown export option(s) {unknown}; valid: {', '.join(valid)}")
    if options is not None and not isinstance(options, ExportOptions):
        raise ConfigError(
            f"options must be an ExportOptions (dualarm.ExportOptions(...)) or None, got "
            f"{type(options).__name__}; option values go as keywords (max_points=100)"
        )
    return replace(options or ExportOptions(), **overrides)


def _limits(traj: TrajectoryBase, limits: JointLimits | None) -> JointLimits:
    """The limits to check against: ``limits``, else those the plan carries."""
    if limits is not None and not isinstance(limits, JointLimits):
        raise ConfigError(
            f"limits must be a JointLimits (robot.limits) or None (the plan's own), got "
            f"{type(limits).__name__}"
        )
    lim = limits if limits is not None else getattr(traj, "limits", None)
    if not isinstance(lim, JointLimits):
        raise ConfigError(
            "export needs the joint limits: the trajectory carries none, pass limits=robot.limits"
        )
    if tuple(lim.names) != tuple(traj.names):
        raise ConfigError(
            f"limits are for joints {list(lim.names)}, the trajectory's are {list(traj.names)}"
        )
    return lim


def export_trajectory(
    traj: TrajectoryBase,
    path: str | Path,
    format: str | None = None,
    *,
    limits: JointLimits | None = None,
    options: ExportOptions | None = None,
    **option_values: Any,
) -> ExportReport:
    """Resample, check and write a plan as a FollowJointTrajectory goal, a bag or a CSV.

    Args:
        traj: the plan (``plan_synchronized``, ``plan_path`` or ``plan_box_path``), its joints
            in the robot's order.
        path: the file; its suffix picks the format unless ``format`` is given.
        format: ``"yaml"``, ``"mcap"`` or ``"csv"``.
        limits: the limits to check against; default the ones the plan was made under.
        options: an :class:`ExportOptions`; keyword arguments (``robot_format="jtc"``,
            ``max_points=500``, ...) override its fields.
        **option_values: :class:`ExportOptions` fields by name (unknown names are an error).

    Returns:
        The :class:`ExportReport`.

    Raises:
        ConfigError: unknown format or option, a ``format`` that contradicts the path's
            suffix, a bad option value, no limits, or a missing ``ros`` extra (with the
            install hint).
        ExportError: the plan cannot be exported within the rules (too many points needed,
            a limit broken by the controller's cubic, a nonzero final velocity, ...).
        OutputError: the file cannot be written (naming the path and why); nothing partial
            is left and an existing file is untouched.
    """
    if not isinstance(traj, TrajectoryBase):
        raise ConfigError(f"traj must be a planned trajectory, got {type(traj).__name__}")
    if not isinstance(path, (str, os.PathLike)):
        raise ConfigError(
            f"path must be a file path (str or pathlib.Path) ending in .yaml, .mcap or .csv, "
            f"got {type(path).__name__}"
        )
    target = Path(path).expanduser()
    fmt = _format(target, format)
    opts = _options(options, option_values)
    lim = _limits(traj, limits)
    if not traj.duration > 0.0:
        raise ConfigError(
            f"the trajectory lasts {traj.duration} s: a goal needs a duration > 0 (start and "
            f"goal are the same)"
        )
    points = resample(traj, lim, opts.max_points, opts.tolerance_rad, opts.check_dt_s)
    start = traj.sample(0.0)
    check_goal(points, lim, opts.robot_format, start.q, start.v)
    writers = {"yaml": _write_yaml, "mcap": _write_mcap, "csv": _write_csv}
    writers[fmt](target, points, opts)
    seg = cubic_segments(points.t_s, points.q, points.v)
    assert points.error_bound_rad is not None
    return ExportReport(
        path=target,
        format=fmt,
        options=opts,
        points=points,
        error_bound_rad=points.error_bound_rad,
        peak_accel_ratio=seg.peak_accel().max(axis=0) / lim.a_max,
        peak_velocity_ratio=cubic_velocity_extrema(seg).max(axis=0) / lim.v_max,
    )


def _duration(t_ns: int) -> dict[str, int]:
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    return {"sec": sec, "nanosec": nanosec}


def goal_dict(points: ExportPoints, options: ExportOptions) -> dict[str, Any]:
    """The FollowJointTrajectory goal as YAML data (what ``ros2 action send_goal`` reads)."""
    names = list(points.names)
    return {
        "trajectory": {
            "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
            "joint_names": names,
            "points": [
                {
                    "positions": [float(x) for x in points.q[k]],
                    "velocities": [float(x) for x in points.v[k]],
                    "accelerations": [],
                    "effort": [],
                    "time_from_start": _duration(int(points.t_ns[k])),
                }
                for k in range(len(points))
            ],
        },
        "goal_tolerance": [
            {
                "name": name,
                "position": float(options.goal_tolerance_rad),
                "velocity": 0.0,
                "acceleration": 0.0,
            }
            for name in names
        ],
        "goal_time_tolerance": _duration(round(options.goal_time_tolerance_s * 1e9)),
    }


def _write_yaml(target: Path, points: ExportPoints, options: ExportOptions) -> None:
    try:
        import yaml  # noqa: PLC0415 - the ros extra
    except ImportError as exc:
        raise ConfigError(f"writing a .yaml goal needs pyyaml: {INSTALL_HINT}") from exc
    rules = ROBOT_FORMATS[options.robot_format]
    head = (
        f"# control_msgs/action/FollowJointTrajectory goal for {rules.name}, written by "
        f"dualarm\n# {len(points)} points, positions and velocities (the controller "
        f"interpolates a cubic)\n"
    )
    text = yaml.safe_dump(
        goal_dict(points, options), default_flow_style=None, sort_keys=False, width=100
    )
    atomic_write_bytes(target, (head + text).encode())


def _write_mcap(target: Path, points: ExportPoints, options: ExportOptions) -> None:
    del options  # the bag holds the trajectory only (tolerances are not part of it)
    msgs = RosMessages()
    trajectory = msgs.joint_trajectory(
        0,
        points.names,
        [msgs.trajectory_point(int(t), q, v) for t, q, v in zip(points.t_ns, points.q, points.v)],
    )
    with McapBag(target, msgs) as bag:
        bag.add_topic(PLAN_TOPIC, "trajectory_msgs/msg/JointTrajectory")
        bag.write(PLAN_TOPIC, 0, trajectory)


def _write_csv(target: Path, points: ExportPoints, options: ExportOptions) -> None:
    del options
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(
        ["time_from_start_s"]
        + [f"q__{n}" for n in points.names]
        + [f"v__{n}" for n in points.names]
    )
    for t, q, v in zip(points.t_s, points.q, points.v):
        writer.writerow(
            [repr(float(t))] + [repr(float(x)) for x in q] + [repr(float(x)) for x in v]
        )
    atomic_write_bytes(target, out.getvalue().encode())
