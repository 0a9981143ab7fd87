"""Multi-joint synchronisation: every joint arrives at the same time.

The paper's "both arms reach delta_m at the same time" (``delta_m``: the goal velocity
``v_goal``): ``tm`` is the largest of the joints' time-optimal durations under
``(v_max, accel_scale * a_max)``; each joint then solves its own three-phase profile
(:mod:`.three_phase`) to arrive exactly at ``tm``. Corresponding left and right joints
therefore arrive together by construction.

Errors: malformed arguments (wrong length, NaN, unknown mode, ``accel_scale`` outside (0, 1])
raise :class:`~dualarm.errors.ConfigError`; well-formed requests the limits cannot meet (a
start or goal outside ``[q_min, q_max]``, a boundary velocity above ``v_max``, a duration below
the minimum, an overshoot out of range) raise :class:`~dualarm.errors.InfeasibleTrajectory`.
Both derive from ``ValueError``. A returned trajectory always satisfies the limits.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.errors import ConfigError, InfeasibleTrajectory
from dualarm.planning.checks import MODES, check_accel_scale, check_mode, first_true, seconds
from dualarm.planning.closed_form import (
    CHECK_RTOL,
    KERNELS,
    REST_KERNELS,
    bounds_kernel,
    rest_t_min,
)
from dualarm.planning.profile import ThreePhaseProfile
from dualarm.planning.three_phase import DurationBounds, explain_infeasible
from dualarm.planning.trajectory import Trajectory
from dualarm.robot.limits import JointLimits

__all__ = ["MODES", "plan_synchronized"]

Array = NDArray[np.float64]


def _joint_vector(value: Any, name: str, limits: JointLimits) -> Array:
    """``value`` as a float vector of length ``limits.nv``, or ConfigError naming the joint."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name} must be a vector of numbers, got {value!r}") from exc
    n = limits.nv
    if arr.ndim == 0 and n == 1:
        arr = arr.reshape(1)
    if arr.shape != (n,):
        raise ConfigError(
            f"{name} must have shape ({n},), one entry per joint of the limits, got shape "
            f"{arr.shape}"
        )
    i = first_true(~np.isfinite(arr))
    if i is not None:
        raise ConfigError(f"{name}[{i}] (joint {limits.names[i]!r}) must be finite, got {arr[i]}")
    return arr


def _check_in_range(arr: Array, name: str, limits: JointLimits) -> None:
    """InfeasibleTrajectory if a position is outside ``[q_min, q_max]``, naming the joint."""
    i = first_true((arr < limits.q_min) | (arr > limits.q_max))
    if i is not None:
        raise InfeasibleTrajectory(
            f"{name}[{i}] (joint {limits.names[i]!r}) = {arr[i]:.9g} is outside its "
            f"range [q_min, q_max] = [{limits.q_min[i]:.9g}, {limits.q_max[i]:.9g}]"
        )


def _boundary_velocity(value: Any, name: str, limits: JointLimits) -> Array:
    """Start or goal velocity [rad/s], zeros when None; InfeasibleTrajectory if above v_max."""
    if value is None:
        return np.zeros(limits.nv)
    arr = _joint_vector(value, name, limits)
    i = first_true(np.abs(arr) > limits.v_max)
    if i is not None:
        raise InfeasibleTrajectory(
            f"{name}[{i}] (joint {limits.names[i]!r}) = {arr[i]:.9g} exceeds v_max; valid range "
            f"[-v_max, v_max] = [{-limits.v_max[i]:.9g}, {limits.v_max[i]:.9g}]"
        )
    return arr


def _start_goal(q_start: Any, q_goal: Any, limits: JointLimits) -> tuple[Array, Array]:
    """Validated start and goal vectors (one conversion and one check for both)."""
    n = limits.nv
    try:
        both = np.array((q_start, q_goal), dtype=float)
    except (TypeError, ValueError):
        both = None
    if both is None or both.shape != (2, n) or not np.isfinite(both).all():
        q0 = _joint_vector(q_start, "q_start", limits)
        q1 = _joint_vector(q_goal, "q_goal", limits)
        both = np.stack((q0, q1))
    if ((both < limits.q_min) | (both > limits.q_max)).any():
        _check_in_range(both[0], "q_start", limits)
        _check_in_range(both[1], "q_goal", limits)
    return both[0], both[1]


def _shortest_common(bounds: DurationBounds, t_start: float) -> float:
    """Smallest duration >= ``t_start`` [s] outside every joint's blocked interval."""
    lo = bounds.blocked_from
    hi = bounds.blocked_until
    t = t_start
    for _ in range(lo.size + 1):
        inside = np.isfinite(lo) & (lo < t) & (t < hi)
        if not inside.any():
            break
        t = float(hi[inside].max())
    return t


@dataclass(frozen=True, eq=False)
class _Request:
    """A checked :func:`plan_synchronized` request.

    Attributes:
        q_start, q_goal: start and goal position [rad or m], shape (nv,), inside the range.
        v_start, v_goal: start and goal velocity [rad/s or m/s], shape (nv,), within v_max.
        limits: the joint limits.
        a_bound: the acceleration the plan may use, ``accel_scale * a_max`` [rad/s^2].
        mode: ``"min_accel"`` or ``"fixed_accel"``.
        duration: the requested arrival time [s], or None for the least.
    """

    q_start: Array
    q_goal: Array
    v_start: Array
    v_goal: Array
    limits: JointLimits
    a_bound: Array
    mode: str
    duration: float | None

    @property
    def displacement(self) -> Array:
        """``q_goal - q_start`` [rad or m]."""
        return self.q_goal - self.q_start

    def profile(self, fields: tuple[Array, Array, Array], tm: Array) -> ThreePhaseProfile:
        """The profile of ``fields = (a_phase, t1, t2)``, continuing from the requested goal."""
        a_phase, t1, t2 = fields
        return ThreePhaseProfile._unchecked(
            (self.q_start, self.v_start, a_phase, t1, t2, tm), (self.q_goal, self.v_goal)
        )


def plan_synchronized(
    q_start: ArrayLike,
    q_goal: ArrayLike,
    limits: JointLimits,
    *,
    mode: str = "min_accel",
    duration: float | None = None,
    accel_scale: float = 0.8,
    v_start: ArrayLike | None = None,
    v_goal: ArrayLike | None = None,
) -> Trajectory:
    """Plan a synchronised three-phase move of every joint from ``q_start`` to ``q_goal``.

    ``tm = max_j t_min_j``: the largest per-joint time-optimal duration under ``|v| <= v_max``
    and ``|a| <= accel_scale * a_max`` (or ``duration`` when given). Each joint then solves its
    own profile to arrive at ``(q_goal, v_goal)`` exactly at ``tm``:

    - ``"min_accel"``: the least ``|a_phase|`` (``|phi|`` in the paper: its ``t1 = t2``
      triangle, or a cruise pinned at ``+-v_max`` when the triangle would exceed it); never
      more than ``fixed_accel``.
    - ``"fixed_accel"``: ``|a_phase| = accel_scale * a_max``; solve ``t1, t2``.

    The result is checked exactly (analytic extrema of position, the cruise velocity and
    ``|a_phase|``) against ``[q_min, q_max]``, ``v_max`` and ``accel_scale * a_max``.

    Args:
        q_start: start position [rad or m], shape (nv,), inside ``[q_min, q_max]``.
        q_goal: goal position [rad or m], shape (nv,), inside ``[q_min, q_max]``.
        limits: the joint limits (``limits.names`` name joints in errors).
        mode: ``"min_accel"`` (default) or ``"fixed_accel"``.
        duration: arrival time [s] to use instead of the minimum; must be >= the minimum.
        accel_scale: fraction of ``a_max`` the plan may use, in (0, 1]; default 0.8 leaves
            authority for feedback.
        v_start: start velocity [rad/s or m/s], shape (nv,), default zeros; ``|v| <= v_max``.
        v_goal: goal velocity [rad/s or m/s], shape (nv,), default zeros; ``|v| <= v_max``.

    Returns:
        The :class:`~dualarm.planning.trajectory.Trajectory`.

    Raises:
        ConfigError: malformed arguments (shape, NaN, mode, accel_scale, duration).
        InfeasibleTrajectory: the limits cannot be met: positions outside the range,
            velocities above ``v_max``, ``duration`` shorter than the minimum (the message names
            the limiting joint and the shortest feasible duration), a joint that cannot arrive
            at ``tm`` with its boundary velocities, or an overshoot out of ``[q_min, q_max]``.
    """
    if not isinstance(limits, JointLimits):
        raise ConfigError(f"limits must be a JointLimits, got {type(limits).__name__}")
    mode = check_mode(mode)
    scale = check_accel_scale(accel_scale)
    requested = None if duration is None else seconds(duration, "duration")
    q0, q1 = _start_goal(q_start, q_goal, limits)
    v0 = _boundary_velocity(v_start, "v_start", limits)
    v1 = _boundary_velocity(v_goal, "v_goal", limits)
    req = _Request(q0, q1, v0, v1, limits, scale * limits.a_max, mode, requested)
    rest = not (v0.any() or v1.any())
    profile = _plan_rest(req) if rest else _plan_moving(req)
    q1.setflags(write=False)
    v1.setflags(write=False)
    return Trajectory(
        profile=profile,
        names=limits.names,
        mode=mode,
        accel_scale=scale,
        q_goal=q1,
        v_goal=v1,
        limits=limits,
    )


def _arrival_time(req: _Request, t_min: Array, bounds: DurationBounds | None) -> float:
    """The common arrival time ``tm`` [s]: the largest ``t_min``, or the requested duration.

    Raises InfeasibleTrajectory for a requested duration below the minimum, naming the limiting
    joint and the shortest duration every joint can meet (``bounds``: None rest to rest, where
    no duration above the minimum is blocked).
    """
    j_lim = int(t_min.argmax())
    t_req = float(t_min[j_lim])
    if req.duration is None:
        return t_req
    if req.duration < t_req * (1.0 - 1e-12):
        shortest = t_req if bounds is None else _shortest_common(bounds, t_req)
        raise InfeasibleTrajectory(
            f"duration={req.duration:.9g} s is too short: joint {req.limits.names[j_lim]!r} "
            f"needs at least {t_req:.9g} s (v_max={req.limits.v_max[j_lim]:.9g}, "
            f"accel_scale*a_max={req.a_bound[j_lim]:.9g}); the shortest feasible duration is "
            f"{shortest:.9g} s"
        )
    return max(req.duration, t_req)


def _plan_rest(req: _Request) -> ThreePhaseProfile:
    """Rest to rest: the closed forms of :data:`~.closed_form.REST_KERNELS`, then a check."""
    D = req.displacement
    d_abs = np.abs(D)
    A, V = req.a_bound, req.limits.v_max
    tm = _arrival_time(req, rest_t_min(d_abs, A, V), None)
    T = np.full(req.limits.nv, tm)
    if tm == 0.0:  # every joint stays put
        zero = np.zeros(req.limits.nv)
        return req.profile((zero, zero.copy(), zero.copy()), T)
    a_phase, t1 = REST_KERNELS[req.mode](D, d_abs, tm, A, V)
    _verify_rest(req, a_phase, t1, tm)
    return req.profile((a_phase, t1, tm - t1), T)


def _plan_moving(req: _Request) -> ThreePhaseProfile:
    """Nonzero boundary velocities: blocked intervals, the general kernels, then a check."""
    D = req.displacement
    v0, v1 = req.v_start, req.v_goal
    A, V = req.a_bound, req.limits.v_max
    names = req.limits.names
    bounds = DurationBounds(*bounds_kernel(D, v0, v1, A, V))
    tm = _arrival_time(req, bounds.t_min, bounds)
    j = first_true(~bounds.feasible(tm))
    if j is not None:
        shortest = _shortest_common(bounds, tm)
        raise InfeasibleTrajectory(
            explain_infeasible(j, bounds, tm, req.mode, names)
            + f"; the shortest duration >= {tm:.9g} s that every joint can meet is "
            f"{shortest:.9g} s (pass duration={shortest!r})"
        )
    T = np.full(req.limits.nv, tm)
    a_phase, t1, t2, ok = KERNELS[req.mode](D, v0, v1, T, A, V)
    j = first_true(~ok)
    if j is not None:
        raise InfeasibleTrajectory(explain_infeasible(j, bounds, tm, req.mode, names))
    profile = req.profile((a_phase, t1, t2), T)
    _verify(req, profile)
    return profile


def _verify_rest(req: _Request, a_phase: Array, t1: Array, tm: float) -> None:
    """Rest-to-rest check of the solved profile; raise InfeasibleTrajectory on a miss.

    Checks the cruise ``|a_phase| t1 <= v_max`` and the paper's identity
    ``D = a_phase t1 (tm - t1)`` (eq. 7 with ``t2 = tm - t1``); ``|a_phase| <= A`` holds exactly
    (the solvers clamp, and a clamp that mattered would break the identity). The velocity keeps
    the sign of D, so the position is monotone and its extrema are the (already checked) ends.
    """
    D = req.displacement
    bad = np.abs(a_phase * t1) > req.limits.v_max * (1.0 + CHECK_RTOL)
    bad |= np.abs(a_phase * t1 * (tm - t1) - D) > CHECK_RTOL * (1.0 + np.abs(D))
    i = first_true(bad)
    if i is not None:  # only reachable through a numerical failure; never return it
        raise InfeasibleTrajectory(
            f"joint {req.limits.names[i]!r}: the solved rest-to-rest profile misses its limits "
            f"or goal numerically (a_phase={a_phase[i]:.12g}, |a_phase| bound "
            f"{req.a_bound[i]:.12g}, t1={t1[i]:.12g} s, tm={tm:.12g} s, displacement {D[i]:.12g})"
        )


def _verify(req: _Request, profile: ThreePhaseProfile) -> None:
    """Raise InfeasibleTrajectory unless the profile meets its goal and every limit exactly."""
    limits, q1, v1 = req.limits, req.q_goal, req.v_goal
    _verify_range(profile, limits)
    vc = np.abs(profile.cruise_velocity)
    fast = vc > limits.v_max * (1.0 + CHECK_RTOL)
    steep = np.abs(profile.a_phase) > req.a_bound * (1.0 + CHECK_RTOL)
    miss_q = np.abs(profile.q_end - q1) > CHECK_RTOL * (1.0 + np.abs(q1 - profile.q_start))
    miss_v = np.abs(profile.v_end - v1) > CHECK_RTOL * (1.0 + limits.v_max)
    i = first_true(fast | steep | miss_q | miss_v)
    if i is not None:  # only reachable through a numerical failure; never return it
        raise InfeasibleTrajectory(
            f"joint {limits.names[i]!r}: the solved profile misses its limits or goal "
            f"numerically (cruise {vc[i]:.9g} vs v_max {limits.v_max[i]:.9g}, |a_phase| "
            f"{abs(float(profile.a_phase[i])):.9g} vs {req.a_bound[i]:.9g}, end q "
            f"{profile.q_end[i]:.12g} vs {q1[i]:.12g}, end v {profile.v_end[i]:.12g} vs "
            f"{v1[i]:.12g})"
        )


def _verify_range(profile: ThreePhaseProfile, limits: JointLimits) -> None:
    """Raise InfeasibleTrajectory if the exact position extrema leave ``[q_min, q_max]``."""
    lo, hi = profile.position_extrema()
    qtol = CHECK_RTOL * (1.0 + (limits.q_max - limits.q_min))
    i = first_true((lo < limits.q_min - qtol) | (hi > limits.q_max + qtol))
    if i is not None:
        reach = lo[i] if lo[i] < limits.q_min[i] - qtol[i] else hi[i]
        raise InfeasibleTrajectory(
            f"joint {limits.names[i]!r} would reach q={reach:.9g}, outside its range "
            f"[q_min, q_max] = [{limits.q_min[i]:.9g}, {limits.q_max[i]:.9g}], because its "
            f"boundary velocities carry it past the range within tm={float(profile.tm[i]):.9g} "
            "s; choose another duration or boundary velocity"
        )
