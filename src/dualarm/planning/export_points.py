"""The points of an exported goal: adaptive resampling and the checks before writing.

A robot controller does not follow our trajectory: it follows the cubic it rebuilds between
the goal's points from their positions and velocities (:mod:`dualarm.planning.export_cubic`).
:func:`resample` therefore picks the points so that this cubic stays within
``tolerance_rad`` of the trajectory and within the limits, and :func:`check_goal` checks any
set of points (ours or hand-made) against the limits and the controller's rules.

How the error is bounded. The trajectory is sampled on a grid of step ``h <= check_dt_s``
(integer nanoseconds, the goal's time resolution), plus the first nanosecond after each of
its acceleration jumps (found by bisection), so that a point can sit at a switch of the
three-phase profile; every point is a grid time. On a segment the error
``e(t) = cubic(t) - q(t)`` is measured at the grid times inside it, and between them it
cannot exceed the largest measured value by more than ``M h^2 / 8``, where
``M = max |a_cubic| + max |a_traj|`` bounds ``|e''|`` (the linear-interpolation error bound of
a C1 function). The check uses ``measured + M h^2 / 8 <= tolerance_rad``, so the stated error
is a bound, not a sample. (``max |a_traj|`` is taken on the grid; the planners' accelerations
are piecewise smooth with jumps only, so it is their exact peak up to the grid.)

Limits are compared with a relative allowance of :data:`ROUNDING` (1e-9), for floating-point
rounding only: a plan that uses a limit fully (``accel_scale = 1``) still fails, as a cubic
through nanosecond-rounded points cannot stay exactly on it.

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
    CubicSegments,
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
    "check_max_points",
    "resample",
]

Array = NDArray[np.float64]
_NS = 1_000_000_000

ROUNDING = 1e-9
"""Relative allowance on every limit comparison [-], for floating-point rounding only."""

JUMP_FRACTION = 1e-2
"""A change of acceleration within one grid cell above this fraction of a_max is a jump."""

MIN_GAP_NS = 1000
"""No grid time closer than this to a jump time [ns] (1 us)."""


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

    def __post_init__(self) -> None:
        names = tuple(self.names)
        t_ns = np.asarray(self.t_ns)
        if t_ns.ndim != 1 or not np.issubdtype(t_ns.dtype, np.integer):
            raise ConfigError(f"t_ns must be integer nanoseconds of shape (N,), got {t_ns!r}")
        shape = (t_ns.shape[0], len(names))
        for key in ("q", "v"):
            arr = np.asarray(getattr(self, key), dtype=float)
            if arr.shape != shape or not np.isfinite(arr).all():
                raise ConfigError(
                    f"{key} must be finite with shape (N, nv) = {shape}, got shape {arr.shape}"
                )
            object.__setattr__(self, key, arr)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "t_ns", t_ns.astype(np.int64))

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
    valid = f"an integer in [2, {cap}]" if cap is not None else "an integer >= 2"
    is_int = isinstance(max_points, (int, np.integer)) and not isinstance(max_points, bool)
    if not is_int or max_points < 2 or (cap is not None and max_points > cap):
        raise ConfigError(
            f"max_points must be {valid} for robot_format {rules.name!r}, got {max_points!r}"
        )
    return int(max_points)


class _Limits:
    """The limits as compared, with the rounding allowance :data:`ROUNDING`."""

    def __init__(self, limits: JointLimits) -> None:
        slack = 1.0 + ROUNDING
        span = ROUNDING * (limits.q_max - limits.q_min)
        self.a_max, self.v_max = limits.a_max * slack, limits.v_max * slack
        self.q_min, self.q_max = limits.q_min - span, limits.q_max + span
        self.names = limits.names

    def cubic_breaks(self, seg: CubicSegments) -> tuple[int, str] | None:
        """The first segment whose cubic leaves the limits and why, or None."""
        low, high = cubic_position_extrema(seg)
        checks = (
            ("peak |acceleration|", seg.peak_accel(), self.a_max, "a_max"),
            ("peak |velocity|", cubic_velocity_extrema(seg), self.v_max, "v_max"),
            ("lowest position", -low, -self.q_min, "q_min"),
            ("highest position", high, self.q_max, "q_max"),
        )
        for what, value, bound, name in checks:
            bad = np.argwhere(value > bound)
            if bad.size:
                k, j = (int(x) for x in bad[0])
                sign = -1.0 if name == "q_min" else 1.0
                return k, (
                    f"joint {self.names[j]!r}: the cubic's {what} {sign * value[k, j]:.6g} is "
                    f"beyond {name} = {sign * bound[j]:.6g}"
                )
        return None

    def point_breaks(self, q: Array, v: Array) -> str:
        """Why a point (row of q, v) is outside the limits, or ""."""
        for what, value, low, high in (
            ("position", q, self.q_min, self.q_max),
            ("velocity", v, -self.v_max, self.v_max),
        ):
            bad = np.argwhere((value < low) | (value > high))
            if bad.size:
                k, j = (int(x) for x in bad[0])
                return (
                    f"point {k}, joint {self.names[j]!r}: {what} {value[k, j]:.6g} is outside "
                    f"[{low[j]:.6g}, {high[j]:.6g}]"
                )
        return ""


def _jump_times_ns(
    traj: TrajectoryBase, t_ns: NDArray[np.int64], a: Array, a_max: Array
) -> NDArray[np.int64]:
    """The first nanosecond at or after each acceleration jump of the trajectory.

    A grid cell whose acceleration changes by more than :data:`JUMP_FRACTION` of a_max on a
    joint holds a jump (or a fast change); the time is found by bisection on that joint, to
    the nanosecond. A point there makes the cubics on both sides fit pieces that are smooth.
    """
    rel = np.abs(np.diff(a, axis=0)) / a_max
    cells, joints = np.nonzero(rel > JUMP_FRACTION)
    lo, hi = t_ns[cells].copy(), t_ns[cells + 1].copy()
    a_lo, a_hi = a[cells, joints], a[cells + 1, joints]
    rows = np.arange(cells.size)
    while cells.size and (hi - lo > 1).any():
        mid = (lo + hi) // 2
        a_mid = traj.sample(mid.astype(np.float64) / _NS).a[rows, joints]
        left = (np.abs(a_mid - a_lo) <= np.abs(a_mid - a_hi)) & (hi - lo > 1)
        right = ~left & (hi - lo > 1)
        lo, hi = np.where(left, mid, lo), np.where(right, mid, hi)
    return np.unique(hi)


class _Grid:
    """The trajectory sampled on the check grid, and the test of one candidate segment.

    The grid: every ``check_dt_s`` (in whole nanoseconds), plus the time of every
    acceleration jump (grid times within :data:`MIN_GAP_NS` of a jump are dropped, so no
    cell is too short for the cubic's coefficients to be computed accurately).
    """

    def __init__(self, traj: TrajectoryBase, limits: JointLimits, check_dt_s: float) -> None:
        end_ns = math.ceil(traj.duration * _NS)
        while end_ns / _NS < traj.duration:  # the last point at or after the end
            end_ns += 1
        n = max(math.ceil(end_ns / (check_dt_s * _NS)), 1) + 1
        t_ns = np.rint(np.linspace(0.0, float(end_ns), n)).astype(np.int64)
        t_ns[-1] = end_ns
        jumps = _jump_times_ns(traj, t_ns, traj.sample(t_ns / _NS).a, limits.a_max)
        jumps = jumps[(jumps > MIN_GAP_NS) & (jumps < end_ns - MIN_GAP_NS)]
        if jumps.size:
            near = np.searchsorted(jumps, t_ns)
            gap = np.minimum(
                np.abs(t_ns - jumps[np.clip(near, 0, jumps.size - 1)]),
                np.abs(t_ns - jumps[np.clip(near - 1, 0, jumps.size - 1)]),
            )
            keep = gap >= MIN_GAP_NS
            keep[[0, -1]] = True
            t_ns = np.union1d(t_ns[keep], jumps)
        self.t_ns = t_ns
        self.t = t_ns.astype(np.float64) / _NS
        sample = traj.sample(self.t)
        self.q, self.v = sample.q, sample.v
        self.abs_a = np.abs(sample.a)
        self.limits = _Limits(limits)

    def segment_bound(self, i: int, j: int) -> Array | str:
        """Error bound [rad] per joint of the cubic from grid point i to j.

        If the cubic leaves the limits (acceleration, velocity or position): why, as text.
        """
        idx = [i, j]
        seg = cubic_segments(self.t[idx], self.q[idx], self.v[idx])
        broken = self.limits.cubic_breaks(seg)
        if broken is not None:
            return broken[1]
        q_fit = seg.evaluate(0, self.t[i : j + 1])[0]
        measured = np.abs(q_fit - self.q[i : j + 1]).max(axis=0)
        h = float(np.diff(self.t[i : j + 1]).max())
        curvature = seg.peak_accel()[0] + self.abs_a[i : j + 1].max(axis=0)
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
            time to the next stays within the tolerance and the limits (the message says
            where and why).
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
        return None if isinstance(bound, str) or (bound > tol).any() else bound

    full = passes(last)
    if full is not None:
        return last, full
    good, best = i + 1, passes(i + 1)
    if best is None:
        why = grid.segment_bound(i, i + 1)
        if isinstance(why, str):
            why += (
                " (a plan that uses a limit fully leaves no room for the controller's cubic: "
                "plan at a lower accel_scale)"
            )
        else:
            why = f"error bound {why.max():.3g} rad; lower check_dt_s or raise the tolerance"
        raise ExportError(
            f"no cubic from t = {grid.t[i]:.6g} s to the next check time {grid.t[i + 1]:.6g} s "
            f"stays within tolerance_rad = {tol:g} rad and the limits: {why}"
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
    lim = _Limits(limits)
    broken_point = lim.point_breaks(points.q, points.v)
    if broken_point:
        raise ExportError(broken_point)
    broken = lim.cubic_breaks(cubic_segments(points.t_s, points.q, points.v))
    if broken is not None:
        k, why = broken
        raise ExportError(
            f"segment {k} (points {k} -> {k + 1}, from t = {points.t_s[k]:.6g} s): {why}, "
            f"where the controller interpolates it"
        )


def _first_differs(what: str, got: Array, want: Array, names: tuple[str, ...]) -> None:
    bad = np.flatnonzero(got != want)
    if bad.size:
        j = int(bad[0])
        raise ExportError(
            f"the first point must be the start state exactly; joint {names[j]!r} {what} is "
            f"{got[j]:.9g}, the start is {want[j]:.9g}"
        )
