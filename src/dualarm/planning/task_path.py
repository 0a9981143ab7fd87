"""Box paths for a closed chain: both grippers stay on the box along the whole motion.

Interpolating each joint on its own between two IK solutions (``plan_path``) keeps every joint
synchronised but not the grasp: in between waypoints the two tool frames follow different
Cartesian curves. On the SDA10's 0.25 m lift the hands drift 34 mm and 5.9 deg apart, which
the welds of a held box turn into large internal forces. ``plan_box_path`` therefore
interpolates the *box* (straight line in position, slerp in orientation), solves the dual-arm
IK on ``n_knots`` poses per segment (each seeded from the previous one), fits a cubic spline
``Q(u)`` through the joint solutions, and times the path parameter u in [0, 1] with the
paper's three-phase profile (rest to rest, ``t1 = t2``, the least acceleration for the segment
duration: ``u'' = +-4/T^2``):

    q(t) = Q(u(t)),   q' = Q'(u) u',   q'' = Q''(u) u'^2 + Q'(u) u''

All joints share u(t), so both arms arrive together by construction. Because velocities scale
with 1/T and accelerations with 1/T^2, the least duration that keeps
``|q'| <= v_max`` and ``|q''| <= accel_scale a_max`` is exact from one evaluation at T = 1.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, Slerp

from dualarm.errors import ConfigError, InfeasibleTrajectory
from dualarm.planning.base import TrajectoryBase, TrajectorySample
from dualarm.planning.checks import check_accel_scale, dwell_per_waypoint, segment_durations
from dualarm.planning.ik import DualArmIK, as_pose
from dualarm.robot.limits import JointLimits

__all__ = ["BoxPathSegment", "BoxPathTrajectory", "plan_box_path"]

_PEAK_SAMPLES = 2001  # samples of u in [0, 1] for the exact 1/T scaling of the limits


@dataclass(frozen=True, eq=False)
class BoxPathSegment:
    """One rest-to-rest segment: ``q = Q(u(t - t_start))`` with a triangular u'' profile.

    Attributes:
        t_start: when the motion starts [s]; duration: T [s].
        spline: Q(u), u in [0, 1], vector-valued (nv).
        u_knots: the knots of the spline; q_knots: the IK solutions there, shape (n, nv).
    """

    t_start: float
    duration: float
    spline: CubicSpline
    u_knots: NDArray[np.float64]
    q_knots: NDArray[np.float64]

    def path_parameter(
        self, tau: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """u, u', u'' at local times tau in [0, T] (triangle: +4/T^2 then -4/T^2)."""
        return _time_law(tau, self.duration)


def _time_law(
    tau: NDArray[np.float64], big_t: float, left: bool = False
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """u, u', u'' of a segment of duration T at local times tau in [0, T].

    u'' is +4/T^2 before T/2 and -4/T^2 after; at T/2 itself it is the right-hand value
    (-4/T^2), or with ``left`` the left-hand one (+4/T^2).
    """
    h = 0.5 * big_t
    acc = 4.0 / big_t**2
    first = tau <= h if left else tau < h
    u = np.where(first, 0.5 * acc * tau**2, 1.0 - 0.5 * acc * (big_t - tau) ** 2)
    du = np.where(first, acc * tau, acc * (big_t - tau))
    ddu = np.where(first, acc, -acc)
    return u, du, ddu


@dataclass(frozen=True, eq=False)
class BoxPathTrajectory(TrajectoryBase):
    """A joint reference that holds the box: segments of :class:`BoxPathSegment` and dwells.

    Attributes:
        segments: the moving segments in time order.
        waypoints: joint configuration at each box waypoint, shape (K, nv).
        total_duration: motion plus dwells [s].
        names: joint names.
        accel_scale: the fraction of a_max the plan may use.
        limits: the joint limits it was planned under (what an export checks against).
    """

    segments: tuple[BoxPathSegment, ...]
    waypoints: NDArray[np.float64]
    total_duration: float
    names: tuple[str, ...]
    accel_scale: float
    limits: JointLimits | None = None

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return self.total_duration

    @property
    def segment_start_times(self) -> NDArray[np.float64]:
        """Start of each moving segment [s]."""
        return np.array([s.t_start for s in self.segments])

    @property
    def segment_durations(self) -> NDArray[np.float64]:
        """Duration of each moving segment [s]."""
        return np.array([s.duration for s in self.segments])

    def segment_at(self, t: ArrayLike) -> NDArray[np.int_]:
        """Index of the segment that is moving at, or last ended before, time t (-1 before)."""
        starts = self.segment_start_times
        return np.searchsorted(starts, np.asarray(t, dtype=float), side="right") - 1

    def sample(self, t: ArrayLike) -> TrajectorySample:
        """Reference ``(q, v, a)`` at time(s) t [s]; holds the waypoints while dwelling."""
        tt = np.asarray(t, dtype=float)
        flat = np.atleast_1d(tt).ravel()
        nv = len(self.names)
        q = np.repeat(self.waypoints[:1], flat.size, axis=0)
        v = np.zeros((flat.size, nv))
        a = np.zeros((flat.size, nv))
        for k, seg in enumerate(self.segments):
            after = flat >= seg.t_start + seg.duration
            q[after] = self.waypoints[k + 1]
            moving = (flat >= seg.t_start) & ~after
            if moving.any():
                u, du, ddu = seg.path_parameter(flat[moving] - seg.t_start)
                dq, ddq = seg.spline(u, 1), seg.spline(u, 2)
                q[moving] = seg.spline(u)
                v[moving] = dq * du[:, None]
                a[moving] = ddq * (du**2)[:, None] + dq * ddu[:, None]
        shape = tt.shape + (nv,)
        return TrajectorySample(q.reshape(shape), v.reshape(shape), a.reshape(shape))


def _interpolate_box(
    start: NDArray[np.float64], goal: NDArray[np.float64], u: NDArray[np.float64]
) -> list[NDArray[np.float64]]:
    rots = Rotation.from_matrix(np.stack([start[:3, :3], goal[:3, :3]]))
    slerp = Slerp([0.0, 1.0], rots)
    poses = []
    for ui, rot in zip(u, slerp(u).as_matrix()):
        pose = np.eye(4)
        pose[:3, :3] = rot
        pose[:3, 3] = (1.0 - ui) * start[:3, 3] + ui * goal[:3, 3]
        poses.append(pose)
    return poses


def _segment_duration(
    i: int,
    need: NDArray[np.float64],
    given: float | None,
    names: tuple[str, ...],
    accel_scale: float,
) -> float:
    """Duration of segment ``i`` [s]: the least (``max(need)``), or ``given`` if it is feasible.

    ``need`` is the per-joint least duration [s] of the segment (from the T = 1 peaks).
    """
    t_min = float(need.max())
    if given is None:
        return max(t_min, 1e-3)
    seg_t = float(given)
    if not (np.isfinite(seg_t) and seg_t > 0):
        raise ConfigError(f"durations[{i}] must be > 0, got {given!r}")
    if seg_t < t_min * (1.0 - 1e-9):
        j = int(need.argmax())
        raise InfeasibleTrajectory(
            f"segment {i} (box waypoint {i} -> {i + 1}): duration {seg_t:.4g} s is too "
            f"short for joint {names[j]!r}; the shortest feasible duration is "
            f"{t_min:.4g} s at accel_scale {accel_scale}"
        )
    return seg_t


def plan_box_path(  # noqa: PLR0913 - the path, its limits, its timing, where the base stands
    ik: DualArmIK,
    box_waypoints: Sequence[ArrayLike],
    q_seed: ArrayLike,
    limits: JointLimits,
    *,
    dwell: float | Sequence[float] = 0.5,
    accel_scale: float = 0.8,
    durations: Sequence[float | None] | None = None,
    n_knots: int = 21,
    carrier: ArrayLike | None = None,
) -> BoxPathTrajectory:
    """Plan a box path through box waypoints, the closed chain kept along the way.

    Args:
        ik: the dual-arm IK (it carries the robot and the grasps).
        box_waypoints: K >= 2 box poses, 4x4 or [x, y, z, roll, pitch, yaw] [m, rad].
        q_seed: IK seed for the first waypoint, shape (nv,).
        limits: joint limits.
        dwell: rest at each waypoint [s]: a scalar at the intermediate waypoints, or one entry
            per waypoint (entry 0 waits before the first move, the last holds the goal).
        accel_scale: fraction of a_max the reference may use, in (0, 1].
        durations: per-segment durations [s] (None entries: the least feasible).
        n_knots: IK solutions per segment (>= 4).
        carrier: where the robot's carrier stands at each box waypoint, shape (K, n_carrier)
            in the order of ``robot.groups["carrier"]`` (x [m], y [m], yaw [rad] for the
            planar carrier); between two waypoints it moves on the straight line in these
            coordinates with the same path parameter as the box, so the arms hold the box's
            world path while the base moves under them. None: the carrier stays at the seed.

    Accuracy: a least duration ("min", or None) is exact on the limits sampled at 2001 points of
    each segment and on both sides of its switch at half-way: there the limiting joint sits on
    ``accel_scale * a_max`` (or ``v_max``) to the rounding of a square root. Between those
    samples the cubic spline can lift the peak a little higher, by at most 1e-4 of the limit
    (the largest seen: 2.2e-5, a carry of E4's randomised trials).

    Raises:
        UnreachablePose: a pose along the path cannot be held.
        InfeasibleTrajectory: a given duration is shorter than the limits allow (the message
            names the segment, the limiting joint and the shortest duration).
        ConfigError: malformed arguments.
    """
    poses = [as_pose(w, f"box_waypoints[{i}]") for i, w in enumerate(box_waypoints)]
    k = len(poses)
    if k < 2:
        raise ConfigError(f"box_waypoints needs at least 2 poses, got {k}")
    stands = None if carrier is None else np.asarray(carrier, dtype=float)
    if stands is not None and (stands.ndim != 2 or stands.shape[0] != k):
        raise ConfigError(f"carrier needs one row per box waypoint ({k}), got shape {stands.shape}")
    accel_scale = check_accel_scale(accel_scale)
    if n_knots < 4:
        raise ConfigError(f"n_knots must be >= 4, got {n_knots}")
    dwells = dwell_per_waypoint(dwell, k)
    given = segment_durations(durations, k - 1)
    u_knots = np.linspace(0.0, 1.0, n_knots)
    a_lim = accel_scale * np.asarray(limits.a_max)
    v_lim = np.asarray(limits.v_max)
    # the T = 1 profile, sampled in time; u'' switches from +4 to -4 at tau = 1/2, and the
    # acceleration Q'(u) u'' jumps with it, so both sides of the switch are samples
    right = _time_law(np.linspace(0.0, 1.0, _PEAK_SAMPLES), 1.0)
    left = _time_law(np.array([0.5]), 1.0, left=True)
    tu, du1, ddu1 = (np.concatenate(pair) for pair in zip(right, left))
    segments, waypoints = [], []
    q = np.asarray(q_seed, dtype=float)
    t = float(dwells[0])
    for i in range(k - 1):
        path = _interpolate_box(poses[i], poses[i + 1], u_knots)
        labels = [
            f"box waypoint {i + 1}"
            if u == 1.0
            else f"box pose {100 * u:.0f} % of the way from box waypoint {i} to {i + 1}"
            for u in u_knots
        ]
        labels[0] = f"box waypoint {i}"
        on_line = (
            None
            if stands is None
            else np.outer(1.0 - u_knots, stands[i]) + np.outer(u_knots, stands[i + 1])
        )
        q_knots = ik.solve(path, q, labels=labels, carrier=on_line).q
        q = q_knots[-1]
        if i == 0:
            waypoints.append(q_knots[0])
        waypoints.append(q_knots[-1])
        spline = CubicSpline(u_knots, q_knots, axis=0)
        dq, ddq = spline(tu, 1), spline(tu, 2)
        vel1 = np.abs(dq * du1[:, None]).max(axis=0) / v_lim
        acc1 = np.abs(ddq * (du1**2)[:, None] + dq * ddu1[:, None]).max(axis=0) / a_lim
        need = np.maximum(vel1, np.sqrt(acc1))
        seg_t = _segment_duration(i, need, given[i], limits.names, accel_scale)
        segments.append(BoxPathSegment(t, seg_t, spline, u_knots, q_knots))
        t += seg_t + float(dwells[i + 1])
    return BoxPathTrajectory(
        segments=tuple(segments),
        waypoints=np.array(waypoints),
        total_duration=t,
        names=tuple(limits.names),
        accel_scale=accel_scale,
        limits=limits,
    )
