"""Matplotlib figures. Each function draws into a new figure and returns it; nothing is shown."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from dualarm._format import num  # noqa: E402
from dualarm._io import atomic_write  # noqa: E402
from dualarm.planning.base import TrajectoryBase  # noqa: E402
from dualarm.robot.limits import JointLimits  # noqa: E402

__all__ = ["plot_trajectory", "save"]


def save(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Write a figure to ``path`` (format by suffix, PNG by default), atomically; close it.

    Raises:
        OutputError: the file cannot be written (see :func:`dualarm._io.atomic_write`).
    """
    out = Path(path)
    fmt = out.suffix.lstrip(".").lower() or "png"
    try:
        atomic_write(out, lambda fh: fig.savefig(fh, dpi=dpi, bbox_inches="tight", format=fmt))
    finally:
        plt.close(fig)
    return out


_GROUP_TITLES = {"torso": "torso", "arm_left": "left arm", "arm_right": "right arm"}
"""The panel title of each joint group (the part of the joint's name before ``_joint``)."""


def _group(name: str) -> tuple[str, str]:
    """A joint's group (``arm_left`` of ``arm_left_joint_1_s``) and its name within it."""
    head, sep, tail = name.partition("_joint")
    if not sep or not head:
        return "joints", name
    return head, f"joint{tail}"


def _joint_groups(names: list[str]) -> dict[str, list[tuple[int, str]]]:
    """Group -> [(position in ``names``, name within the group)], in the order of ``names``."""
    groups: dict[str, list[tuple[int, str]]] = {}
    for k, name in enumerate(names):
        group, short = _group(name)
        groups.setdefault(group, []).append((k, short))
    return groups


def _limit_lines(ax: Axes, bound: float, colour: str, ls: str, label: str) -> None:
    """Horizontal lines at +-``bound``, behind the data, the upper one labelled."""
    for sign in (1, -1):
        ax.axhline(
            sign * bound, color=colour, ls=ls, lw=1.0, zorder=1, label=label if sign == 1 else None
        )


def plot_trajectory(
    traj: TrajectoryBase,
    limits: JointLimits,
    joints: list[int] | None = None,
    n_samples: int = 1000,
) -> Figure:
    """Position, velocity and acceleration of a planned trajectory, with the joint limits.

    One column per joint group (torso, left arm, right arm: the part of the joint's name
    before ``_joint``), one row per quantity: the position [rad], the velocity over the
    joint's ``v_max`` and the acceleration over its ``a_max``, with the limits at +-1 (and the
    plan's ``+-accel_scale`` when it has one). Joints of the same name in different groups
    (``joint_1_s`` of both arms) have the same colour, so that the arms compare at a glance.
    Each column's legend lies below its bottom panel, outside every axes.

    Args:
        traj: the trajectory.
        limits: the joint limits (velocity and acceleration limits drawn at +-1).
        joints: joint indices to draw (default: every joint that moves).
        n_samples: time samples.
    """
    t = np.linspace(0.0, traj.duration, n_samples)
    q, v, a = traj.sample(t)
    if joints is None:
        joints = [j for j in range(q.shape[1]) if np.ptp(q[:, j]) > 1e-9] or [0]
    names = [limits.names[j] if limits.names else f"joint {j}" for j in joints]
    groups = _joint_groups(names)
    fig, axes = plt.subplots(
        3,
        len(groups),
        figsize=(4.6 * len(groups) + 0.6, 8.6),
        sharex=True,
        sharey="row",
        squeeze=False,
        layout="constrained",
    )
    colours = [f"C{k}" for k in range(10)]  # the tab10 cycle: ten distinct colours
    styles = ("-", "--", ":", "-.")
    # one colour (and line style) per name within a group: joint_1_s alike on both arms
    shorts = list(dict.fromkeys(short for members in groups.values() for _, short in members))
    rows = (
        (q, np.ones(q.shape[1]), "position q [rad]"),
        (v, limits.v_max, "velocity v / v_max [-]"),
        (a, limits.a_max, "acceleration a / a_max [-]"),
    )
    for col, (group, members) in enumerate(groups.items()):
        for row, (data, scale, ylabel) in enumerate(rows):
            ax = axes[row, col]
            for k, short in members:
                j, n = joints[k], shorts.index(short)
                ax.plot(
                    t,
                    data[:, j] / scale[j],
                    color=colours[n % len(colours)],
                    ls=styles[(n // len(colours)) % len(styles)],
                    lw=1.6,
                    label=short,
                )
            ax.grid(alpha=0.3)
            if col == 0:
                ax.set_ylabel(ylabel)
        _limit_lines(axes[1, col], 1.0, "tab:red", "--", "limit (+-1)")
        _limit_lines(axes[2, col], 1.0, "tab:red", "--", "limit (+-1)")
        accel_scale = getattr(traj, "accel_scale", None)
        if accel_scale is not None and accel_scale < 1.0:
            _limit_lines(
                axes[2, col], accel_scale, "0.35", ":", f"plan's bound (+-{accel_scale:g})"
            )
        axes[0, col].set_title(_GROUP_TITLES.get(group, group))
        axes[-1, col].set_xlabel("time t [s]")
        axes[-1, col].legend(
            loc="upper center", bbox_to_anchor=(0.5, -0.25), ncol=2, fontsize=9, frameon=False
        )
    fig.suptitle(
        f"Synchronised plan ({num(float(traj.duration))} s): q, v / v_max and "
        "a / a_max of each joint that moves"
    )
    return fig
