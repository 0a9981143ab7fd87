"""Matplotlib figures. Each function draws into a new figure and returns it; nothing is shown."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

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


def plot_trajectory(
    traj: TrajectoryBase,
    limits: JointLimits,
    joints: list[int] | None = None,
    n_samples: int = 1000,
) -> Figure:
    """Position, velocity and acceleration of a planned trajectory, with the joint limits.

    Args:
        traj: the trajectory.
        limits: the joint limits, drawn as dashed lines (velocity and acceleration).
        joints: joint indices to draw (default: every joint that moves).
        n_samples: time samples.
    """
    t = np.linspace(0.0, traj.duration, n_samples)
    q, v, a = traj.sample(t)
    if joints is None:
        joints = [j for j in range(q.shape[1]) if np.ptp(q[:, j]) > 1e-9] or [0]
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    colours = plt.get_cmap("tab20")(np.linspace(0.0, 1.0, max(len(joints), 2)))
    for colour, j in zip(colours, joints):
        axes[0].plot(t, q[:, j], color=colour, label=limits.names[j])
        axes[1].plot(t, v[:, j], color=colour)
        axes[2].plot(t, a[:, j], color=colour)
        for ax, lim in ((axes[1], limits.v_max[j]), (axes[2], limits.a_max[j])):
            ax.axhline(lim, color=colour, ls="--", lw=0.8)
            ax.axhline(-lim, color=colour, ls="--", lw=0.8)
    axes[0].set_ylabel("q [rad]")
    axes[1].set_ylabel("v [rad/s]")
    axes[2].set_ylabel("a [rad/s$^2$]")
    axes[2].set_xlabel("t [s]")
    axes[0].legend(fontsize=7, ncol=3, loc="best")
    axes[0].set_title("Synchronised plan (dashed: +-v_max, +-a_max)")
    for ax in axes:
        ax.grid(alpha=0.3)
    return fig
