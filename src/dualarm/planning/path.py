"""Waypoint paths: synchronised rest-to-rest segments chained through joint waypoints.

Segment ``i`` moves every joint from waypoint ``i`` to waypoint ``i + 1`` with
:func:`~dualarm.planning.sync.plan_synchronized` (all joints start and stop together, at rest).

Dwell convention: ``dwell[k]`` [s] is held at waypoint ``k`` on arrival, before leaving it. A
scalar dwell is held at every intermediate waypoint only (not before the first segment, not
after the last); a sequence gives one dwell per waypoint, length K, so a nonzero first entry
waits at the start and a nonzero last entry holds the goal at the end (and counts in
``duration``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.errors import ConfigError, InfeasibleTrajectory
from dualarm.planning.base import TrajectoryBase, TrajectorySample
from dualarm.planning.checks import (
    check_accel_scale,
    check_mode,
    dwell_per_waypoint,
    segment_durations,
)
from dualarm.planning.profile import FIELDS, ThreePhaseProfile
from dualarm.planning.sync import plan_synchronized
from dualarm.planning.trajectory import Trajectory
from dualarm.robot.limits import JointLimits

__all__ = ["PathTrajectory", "plan_path"]

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class PathTrajectory(TrajectoryBase):
    """A chain of synchronised rest-to-rest segments with dwells, sampled as one trajectory.

    Segment ``i`` starts at ``segment_start_times[i]`` and lasts ``segments[i].duration``;
    between segments the joints hold the waypoint for its dwell. Sampling follows
    :class:`~dualarm.planning.trajectory.Trajectory`: before the start (the first dwell) and after
    the end the waypoint is held.

    Attributes:
        segments: the K-1 segment trajectories, each in its own time starting at 0.
        segment_start_times: start of each segment on the path's clock [s], shape (K-1,).
        dwell: hold time at each waypoint [s], shape (K,).
        waypoints: the joint waypoints [rad or m], shape (K, nv).
        names: joint names, length nv.
        mode: ``"min_accel"`` or ``"fixed_accel"``.
        accel_scale: fraction of ``a_max`` used, in (0, 1].
        limits: the joint limits it was planned under (what an export checks against).
    """

    segments: tuple[Trajectory, ...]
    segment_start_times: Array
    dwell: Array
    waypoints: Array
    names: tuple[str, ...]
    mode: str
    accel_scale: float
    limits: JointLimits | None = None
    _stacked: ThreePhaseProfile = field(init=False, repr=False)

    def __post_init__(self) -> None:
        profiles = [seg.profile for seg in self.segments]
        q_start, v_start, a_phase, t1, t2, tm = (
            np.stack([getattr(p, key) for p in profiles]) for key in FIELDS
        )
        goals = (
            np.stack([seg.q_goal for seg in self.segments]),
            np.stack([seg.v_goal for seg in self.segments]),
        )
        stacked = ThreePhaseProfile._unchecked((q_start, v_start, a_phase, t1, t2, tm), goals)
        object.__setattr__(self, "_stacked", stacked)

    @property
    def duration(self) -> float:
        """Total duration including every dwell [s]."""
        last = self.segments[-1]
        return float(self.segment_start_times[-1]) + last.duration + float(self.dwell[-1])

    @property
    def q_start(self) -> Array:
        """First waypoint [rad or m], shape (nv,)."""
        return self.waypoints[0]

    @property
    def q_goal(self) -> Array:
        """Last waypoint [rad or m], shape (nv,)."""
        return self.waypoints[-1]

    @property
    def segment_durations(self) -> Array:
        """Duration of each segment's motion [s], shape (K-1,)."""
        return np.array([seg.duration for seg in self.segments])

    @property
    def a_phase(self) -> Array:
        """Signed phase-1 acceleration [rad/s^2] per segment and joint, shape (K-1, nv).

        ``phi`` in the paper; phase 3 of each segment uses ``-a_phase``.
        """
        return self._stacked.a_phase

    @property
    def switch_times(self) -> list[tuple[Array, Array]]:
        """Per segment, ``(t1, t2)`` on the path's clock [s], each of shape (nv,)."""
        return [
            (start + seg.profile.t1, start + seg.profile.t2)
            for start, seg in zip(self.segment_start_times, self.segments)
        ]

    def segment_at(self, t: ArrayLike) -> Any:
        """Index of the segment governing time(s) ``t`` [s].

        Segment ``i`` governs ``[segment_start_times[i], segment_start_times[i + 1])``: its
        motion and the dwell after it. Times before the first segment give 0, times after the
        last give K-2. Returns an ``int`` for a scalar ``t``, else an integer array of
        ``t``'s shape.
        """
        tt = np.asarray(t, dtype=float)
        idx = np.searchsorted(self.segment_start_times, tt, side="right") - 1
        idx = np.clip(idx, 0, len(self.segments) - 1)
        return int(idx) if idx.ndim == 0 else idx

    def sample(self, t: ArrayLike) -> TrajectorySample:
        """Reference ``(q, v, a)`` at time(s) ``t`` [s] on the path's clock.

        Args:
            t: a float, or an array of times of any shape.

        Returns:
            ``TrajectorySample`` with arrays of shape ``t.shape + (nv,)``.
        """
        tt = np.asarray(t, dtype=float)
        if not np.isfinite(tt).all():
            raise ConfigError(f"sample times t must be finite, got {t!r}")
        flat = tt.reshape(-1)
        idx = np.asarray(self.segment_at(flat))
        local = flat - self.segment_start_times[idx]
        q, v, a = self._stacked._sample_rows(local, idx)
        shape = tt.shape + (len(self.names),)
        return TrajectorySample(q.reshape(shape), v.reshape(shape), a.reshape(shape))


def _waypoint_array(waypoints: Any, limits: JointLimits) -> Array:
    """Waypoints as a (K, nv) float array, checked for shape, NaN and range."""
    try:
        wp = np.array(waypoints, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(
            f"waypoints must be an array of shape (K, {limits.nv}) of numbers, got {waypoints!r}"
        ) from exc
    if wp.ndim != 2 or wp.shape[1] != limits.nv or wp.shape[0] < 2:
        raise ConfigError(
            f"waypoints must have shape (K, {limits.nv}) with K >= 2 (one column per joint of "
            f"the limits), got shape {wp.shape}"
        )
    finite = np.isfinite(wp)
    if not finite.all():
        k, j = (int(x) for x in np.argwhere(~finite)[0])
        raise ConfigError(
            f"waypoint {k}, joint {limits.names[j]!r}: value must be finite, got {wp[k, j]}"
        )
    out = (wp < limits.q_min) | (wp > limits.q_max)
    if out.any():
        k, j = (int(x) for x in np.argwhere(out)[0])
        raise InfeasibleTrajectory(
            f"waypoint {k}, joint {limits.names[j]!r}: q={wp[k, j]:.9g} is outside its range "
            f"[q_min, q_max] = [{limits.q_min[j]:.9g}, {limits.q_max[j]:.9g}]"
        )
    return wp


def plan_path(
    waypoints: ArrayLike,
    limits: JointLimits,
    *,
    dwell: float | Sequence[float] = 0.5,
    mode: str = "min_accel",
    accel_scale: float = 0.8,
    durations: Sequence[float | None] | None = None,
) -> PathTrajectory:
    """Plan synchronised rest-to-rest segments through joint waypoints, with dwells.

    Args:
        waypoints: joint waypoints [rad or m], shape (K, nv), K >= 2, inside the limits.
        limits: the joint limits.
        dwell: hold time [s] >= 0. A scalar is held at each intermediate waypoint; a sequence
            of length K gives the hold at every waypoint (entry 0 waits before the first
            segment, entry K-1 holds the goal at the end).
        mode: ``"min_accel"`` (default) or ``"fixed_accel"``, as in ``plan_synchronized``.
        accel_scale: fraction of ``a_max`` the plan may use, in (0, 1].
        durations: optional per-segment durations [s], length K-1; ``None`` entries (or
            ``durations=None``) use each segment's minimum.

    Returns:
        The :class:`PathTrajectory`.

    Raises:
        ConfigError: malformed arguments (shape, NaN, negative dwell, mode, accel_scale).
        InfeasibleTrajectory: a waypoint outside the limits (naming waypoint, joint, value and
            range), or a segment duration below its minimum (naming the segment and joint).
    """
    if not isinstance(limits, JointLimits):
        raise ConfigError(f"limits must be a JointLimits, got {type(limits).__name__}")
    mode = check_mode(mode)
    scale = check_accel_scale(accel_scale)
    wp = _waypoint_array(waypoints, limits)
    k = wp.shape[0]
    dwells = dwell_per_waypoint(dwell, k)
    seg_durations = segment_durations(durations, k - 1)

    segments = []
    for i in range(k - 1):
        try:
            segments.append(
                plan_synchronized(
                    wp[i],
                    wp[i + 1],
                    limits,
                    mode=mode,
                    duration=seg_durations[i],
                    accel_scale=scale,
                )
            )
        except (InfeasibleTrajectory, ConfigError) as exc:
            raise type(exc)(f"segment {i} (waypoint {i} -> {i + 1}): {exc}") from exc
    starts = np.empty(k - 1)
    clock = float(dwells[0])
    for i, seg in enumerate(segments):
        starts[i] = clock
        clock += seg.duration + float(dwells[i + 1])
    for arr in (starts, dwells, wp):
        arr.setflags(write=False)
    return PathTrajectory(
        segments=tuple(segments),
        segment_start_times=starts,
        dwell=dwells,
        waypoints=wp,
        names=limits.names,
        mode=mode,
        accel_scale=scale,
        limits=limits,
    )
