"""The points of an exported goal: adaptive resampling and the checks before writing.

A robot controller does not follow our trajectory: it follows the cubic it rebuilds between
the goal's points from their positions and velocities (:mod:`dualarm.planning.export_cubic`).
:func:`resample` therefore picks the points so that this cubic stays within
``tolerance_rad`` of the trajectory and within the limits, and :func:`check_goal` checks any
set of points (ours or hand-made) against the limits and the controller's rules.

How the error is bounded. The trajectory is sampled on a grid of step ``h <= check_dt_s``
(integer nanoseconds, the goal's time resolution); every point is a grid time. On a segment
the error ``e(t) = cubic(t) - q(t)`` is measured at the grid times inside it, and between
them it cannot exceed the largest measured value by more than ``M h^2 / 8``, where
``M = max |a_cubic| + max |a_traj|`` bounds ``|e''|`` (the linear-interpolation error bound of
a C1 function). The check uses ``measured + M h^2 / 8 <= tolerance_rad``, so the stated error
is a bound, not a sample. (``max |a_traj|`` is taken on the grid; the planners' accelerations
are piecewise smooth with jumps only, so it is their exact peak up to the grid.)

Points are chosen greedily: from each point, the farthest grid time the next point can be at
(found by doubling, then bisection) while the segment passes. The goal starts at t = 0 with
the trajectory's start state and ends at its duration (rounded up to the next nanosecond).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError, ExportError
from dualarm.planning.base import TrajectoryBase
from dualarm.planning.export_cubic import (
    cubic_position_extrema,
    cubic_segments,
    cubic_velocity_extrema,
)
from dualarm.robot.limits import JointLimits

__all__ = [
    "ROBOT_FORMATS",
    "ExportPoints",
    "RobotFormat",
    "check_goal",
    "resample",
]

Array = NDArray[np.float64]
_NS = 1_000_000_000


@dataclass(frozen=True)
class RobotFormat:
    """The rules of one trajectory interface.

    Attributes:
        name: ``"motoros2"`` or ``"jtc"``.
        point_cap: the most points a goal may have (None: no cap).
        summary: one line on what the interface does with a goal.
    """

    name: str
    point_cap: int | None
    summary: str


ROBOT_FORMATS: dict[str, RobotFormat] = {
    "motoros2": RobotFormat(
        "motoros2",
        200,
        "Yaskawa MotoROS2: at most 200 points, every group's joints in one goal, the first "
        "point at the current position, zero final velocity; accelerations ignored (cubic "
        "from positions and velocities)",
    ),
    "jtc": RobotFormat(
        "jtc",
        None,
        "ros2_control JointTrajectoryController: no point cap; positions and velocities give "
        "a cubic (accelerations would switch it to a quintic, so none are written)",
    ),
}
"""The supported interfaces, by name (``--robot-format``)."""


@dataclass(frozen=True, eq=False)
class ExportPoints:
    """The points of a goal, in the robot's joint order.

    Attributes:
        names: joint names, length nv.
        t_ns: ``time_from_start`` of each point [ns], int64, shape (N,).
        q: positions [rad or m], shape (N, nv).
        v: velocities [rad/s or m/s], shape (N, nv).
        error_bound_rad: per joint, the bound on |cubic - trajectory| over the whole goal
            [rad] (None for points that were not resampled from a trajectory).
    """

    names: tuple[str, ...]
    t_ns: NDArray[np.int64]
    q: Array
    v: Array
    error_bound_rad: Array | None = None

    @property
    def t_s(self) -> Array:
        """``time_from_start`` of each point [s], shape (N,)."""
        return self.t_ns.astype(np.float64) / _NS

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])


def _robot_format(name: str) -> RobotFormat:
    if name not in ROBOT_FORMATS:
        raise ConfigError(f"robot_format must be one of {', '.join(ROBOT_FORMATS)}; got {name!r}")
    return ROBOT_FORMATS[name]


def check_max_points(max_points: int, robot_format: str) -> int:
    """``max_points`` if it is an int >= 2 within the format's cap, else ConfigError."""
    rules = _robot_format(robot_format)
    cap = rules.point_cap
    if isinstance(max_points, bool) or not isinstance(max_points, (int, np.integer)):
        raise ConfigError(f"max_points must be an integer >= 2, got {max_points!r}")
    if max_points < 2 or (cap is not None and max_points > cap):
        valid = f"[2, {cap}]" if cap is not None else ">= 2"
        raise ConfigError(
            f"max_points must be in {valid} for robot_format {rules.name!r}, got {max_points}"
        )
    return int(max_points)


class _Grid:
    """The trajectory sampled on the check grid, and the test of one candidate segment."""

    def __init__(self, traj: TrajectoryBase, limits: JointLimits, check_dt_s: float) -> None:
        end_ns = math.ceil(traj.duration * _NS)
        while end_ns / _NS < traj.duration:  # the last point at or after the end
            end_ns += 1
        n = max(math.ceil(end_ns / (check_dt_s * _NS)), 1) + 1
        self.t_ns = np.rint(np.linspace(0.0, float(end_ns), n)).astype(np.int64)
        self.t_ns[-1] = end_ns
        self.t = self.t_ns.astype(np.float64) / _NS
        sample = traj.sample(self.t)
        self.q, self.v = sample.q, sample.v
        self.abs_a = np.abs(sample.a)
        self.limits = limits

    def segment_bound(self, i: int, j: int) -> Array | None:
        """Error bound [rad] per joint of the cubic from grid point i to j.

        None if the cubic leaves the limits (acceleration, velocity or position).
        """
        lim = self.limits
        idx = [i, j]
        seg = cubic_segments(self.t[idx], self.q[idx], self.v[idx])
        peak_a = seg.peak_accel()[0]
        if (peak_a > lim.a_max).any() or (cubic_velocity_extrema(seg)[0] > lim.v_max).any():
            return None
        low, high = cubic_position_extrema(seg)
        if (low[0] < lim.q_min).any() or (high[0] > lim.q_max).any():
            return None
        q_fit = seg.evaluate(0, self.t[i : j + 1])[0]
        measured = np.abs(q_fit - self.q[i : j + 1]).max(axis=0)
        h = float(np.diff(self.t[i : j + 1]).max())
        curvature = peak_a + self.abs_a[i : j + 1].max(axis=0)
        return measured + curvature * h * h / 8.0


def resample(
    traj: TrajectoryBase,
    limits: JointLimits,
    max_points: int,
    tolerance_rad: float,
    check_dt_s: float = 1e-3,
) -> ExportPoints:
    """The fewest points (greedily) whose cubic stays within ``tolerance_rad`` and the limits.

    Args:
        traj: the trajectory (its joints in the robot's order, as ``limits``).
        limits: the joint limits the cubic must respect.
        max_points: the most points allowed (>= 2).
        tolerance_rad: the allowed |cubic - trajectory| [rad], > 0.
        check_dt_s: the check grid's step [s], > 0 (see the module docstring).

    Raises:
        ExportError: more than ``max_points`` points are needed, or no cubic from some grid
            time to the next stays within the limits (the message says where and why).
    """
    grid = _Grid(traj, limits, check_dt_s)
    last = len(grid.t) - 1
    knots, bounds = [0], []
    i = 0
    while i < last:
        j, bound = _farthest(grid, i, tolerance_rad)
        knots.append(j)
        bounds.append(bound)
        if len(knots) > max_points:
            raise ExportError(
                f"the goal needs more than max_points = {max_points} points to stay within "
                f"tolerance_rad = {tolerance_rad:g} rad: {max_points} points reach only "
                f"t = {grid.t[j]:.4g} s of {grid.t[-1]:.4g} s; raise max_points (or the "
                f"tolerance)"
            )
        i = j
    sel = np.array(knots)
    return ExportPoints(
        names=tuple(traj.names),
        t_ns=grid.t_ns[sel].copy(),
        q=grid.q[sel].copy(),
        v=grid.v[sel].copy(),
        error_bound_rad=np.max(bounds, axis=0),
    )


def _farthest(grid: _Grid, i: int, tol: float) -> tuple[int, Array]:
    """The farthest grid index j > i whose segment from i passes, and its error bound."""
    last = len(grid.t) - 1

    def passes(j: int) -> Array | None:
        bound = grid.segment_bound(i, j)
        return bound if bound is not None and (bound <= tol).all() else None

    full = passes(last)
    if full is not None:
        return last, full
    good, best = i + 1, passes(i + 1)
    if best is None:
        raise ExportError(
            f"no cubic from t = {grid.t[i]:.6g} s to the next check time {grid.t[i + 1]:.6g} s "
            f"stays within tolerance_rad = {tol:g} rad and the limits; lower check_dt_s or "
            f"raise the tolerance"
        )
    step, bad = 1, last
    while good + step < bad:
        found = passes(good + step)
        if found is None:
            bad = good + step
            break
        good, best = good + step, found
        step *= 2
    while bad - good > 1:
        mid = (good + bad) // 2
        found = passes(mid)
        if found is None:
            bad = mid
        else:
            good, best = mid, found
    return good, best


def check_goal(
    points: ExportPoints,
    limits: JointLimits,
    robot_format: str,
    q_start: Array,
    v_start: Array | None = None,
) -> None:
    """Check a goal before it is written; raise :class:`ExportError` on the first violation.

    The rules (both formats unless noted): every joint of ``limits`` in its order; at least 2
    points, at most the format's cap (motoros2: 200); ``time_from_start`` 0 at the first
    point and strictly increasing; the first point equal to the start state ``(q_start,
    v_start)``; zero final velocity; every point's position within ``[q_min, q_max]`` and
    velocity within ``v_max``; on every segment, the cubic's peak acceleration within
    ``a_max``, its peak velocity within ``v_max`` and its position within the range (all
    closed form, :mod:`dualarm.planning.export_cubic`).

    Raises:
        ExportError: naming the rule, the point or segment, the joint, the value and the bound.
    """
    rules = _robot_format(robot_format)
    names = limits.names
    if tuple(points.names) != tuple(names):
        raise ExportError(
            f"the goal's joints must be every joint of the robot, in its order {list(names)}; "
            f"got {list(points.names)}"
        )
    n = len(points)
    if n < 2 or (rules.point_cap is not None and n > rules.point_cap):
        valid = "at least 2" if rules.point_cap is None else f"between 2 and {rules.point_cap}"
        raise ExportError(f"a {rules.name} goal must have {valid} points; got {n}")
    t_ns = points.t_ns
    if t_ns[0] != 0:
        raise ExportError(f"the first point's time_from_start must be 0, got {t_ns[0]} ns")
    steps = np.diff(t_ns)
    if (steps <= 0).any():
        k = int(np.flatnonzero(steps <= 0)[0])
        raise ExportError(
            f"time_from_start must be strictly increasing; point {k + 1} is at {t_ns[k + 1]} "
            f"ns, point {k} at {t_ns[k]} ns"
        )
    v_start = np.zeros(len(names)) if v_start is None else np.asarray(v_start, dtype=float)
    for what, got, want in (("position", points.q[0], q_start), ("velocity", points.v[0], v_start)):
        _first_differs(what, got, np.asarray(want, dtype=float), names)
    if (points.v[-1] != 0.0).any():
        j = int(np.flatnonzero(points.v[-1] != 0.0)[0])
        raise ExportError(
            f"the final velocity must be zero; joint {names[j]!r} has {points.v[-1][j]:.6g}"
        )
    _check_points(points, limits)
    _check_segments(points, limits)


def _first_differs(what: str, got: Array, want: Array, names: tuple[str, ...]) -> None:
    bad = np.flatnonzero(got != want)
    if bad.size:
        j = int(bad[0])
        raise ExportError(
            f"the first point must be the start state exactly; joint {names[j]!r} {what} is "
            f"{got[j]:.9g}, the start is {want[j]:.9g}"
        )


def _check_points(points: ExportPoints, limits: JointLimits) -> None:
    names = limits.names
    for what, value, low, high in (
        ("position", points.q, limits.q_min, limits.q_max),
        ("velocity", points.v, -limits.v_max, limits.v_max),
    ):
        bad = np.argwhere((value < low) | (value > high))
        if bad.size:
            k, j = (int(x) for x in bad[0])
            raise ExportError(
                f"point {k}, joint {names[j]!r}: {what} {value[k, j]:.6g} is outside "
                f"[{low[j]:.6g}, {high[j]:.6g}]"
            )


def _check_segments(points: ExportPoints, limits: JointLimits) -> None:
    names = limits.names
    seg = cubic_segments(points.t_s, points.q, points.v)
    low, high = cubic_position_extrema(seg)
    checks = (
        ("peak |acceleration|", seg.peak_accel(), limits.a_max, "a_max"),
        ("peak |velocity|", cubic_velocity_extrema(seg), limits.v_max, "v_max"),
        ("lowest position", -low, -limits.q_min, "q_min"),
        ("highest position", high, limits.q_max, "q_max"),
    )
    for what, value, bound, name in checks:
        bad = np.argwhere(value > bound)
        if bad.size:
            k, j = (int(x) for x in bad[0])
            sign = -1.0 if name == "q_min" else 1.0
            raise ExportError(
                f"segment {k} (points {k} -> {k + 1}, from t = {points.t_s[k]:.6g} s), joint "
                f"{names[j]!r}: the controller's cubic {what} {sign * value[k, j]:.6g} is "
                f"beyond {name} = {sign * bound[j]:.6g}"
            )
