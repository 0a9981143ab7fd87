"""Multi-joint synchronisation: every joint arrives at the same time.

The paper's "both arms reach delta_m at the same time": ``tm`` is the largest of the joints'
time-optimal durations under ``(v_max, accel_scale * a_max)``; each joint then solves its own
three-phase profile (:mod:`.three_phase`) to arrive exactly at ``tm``. Corresponding left and
right joints therefore arrive together by construction.

Errors: malformed arguments (wrong length, NaN, unknown mode, ``accel_scale`` outside (0, 1])
raise :class:`~dualarm.errors.ConfigError`; well-formed requests the limits cannot meet (a
start or goal outside ``[q_min, q_max]``, a boundary velocity above ``v_max``, a duration below
the minimum, an overshoot out of range) raise :class:`~dualarm.errors.InfeasibleTrajectory`.
Both derive from ``ValueError``. A returned trajectory always satisfies the limits.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.errors import ConfigError, InfeasibleTrajectory
from dualarm.planning.base import Trajectory
from dualarm.planning.three_phase import (
    CHECK_RTOL,
    DurationBounds,
    ThreePhaseProfile,
    _bounds_kernel,
    _explain_infeasible,
    _fixed_kernel,
    _rest_fixed,
    _rest_min,
    _rest_t_min,
    _solve_min,
)
from dualarm.robot.limits import JointLimits

__all__ = ["MODES", "plan_synchronized"]

MODES = ("min_accel", "fixed_accel")
"""Solve modes: least acceleration per joint (default), or acceleration fixed at the bound."""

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
    finite = np.isfinite(arr)
    if not finite.all():
        i = int(np.flatnonzero(~finite)[0])
        raise ConfigError(f"{name}[{i}] (joint {limits.names[i]!r}) must be finite, got {arr[i]}")
    return arr


def _check_in_range(arr: Array, name: str, limits: JointLimits, where: str = "") -> None:
    """InfeasibleTrajectory if a position is outside ``[q_min, q_max]``, naming the joint."""
    bad = (arr < limits.q_min) | (arr > limits.q_max)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InfeasibleTrajectory(
            f"{where}{name}[{i}] (joint {limits.names[i]!r}) = {arr[i]:.9g} is outside its "
            f"range [q_min, q_max] = [{limits.q_min[i]:.9g}, {limits.q_max[i]:.9g}]"
        )


def _check_speed(arr: Array, name: str, limits: JointLimits) -> None:
    """InfeasibleTrajectory if ``|v| > v_max``, naming the joint and the valid range."""
    bad = np.abs(arr) > limits.v_max
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InfeasibleTrajectory(
            f"{name}[{i}] (joint {limits.names[i]!r}) = {arr[i]:.9g} exceeds v_max; valid range "
            f"[-v_max, v_max] = [{-limits.v_max[i]:.9g}, {limits.v_max[i]:.9g}]"
        )


def check_mode(mode: Any) -> str:
    """Return ``mode`` if it is a known solve mode, else raise ConfigError listing them."""
    if not isinstance(mode, str) or mode not in MODES:
        raise ConfigError(f"mode must be one of {', '.join(map(repr, MODES))}; got {mode!r}")
    return mode


def check_accel_scale(accel_scale: Any) -> float:
    """Return ``accel_scale`` as a float in (0, 1], else raise ConfigError."""
    try:
        value = float(accel_scale)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"accel_scale must be a number in (0, 1], got {accel_scale!r}") from exc
    if not (0.0 < value <= 1.0):
        raise ConfigError(f"accel_scale must be in (0, 1], got {accel_scale!r}")
    return value


def _check_duration(duration: Any) -> float | None:
    if duration is None:
        return None
    try:
        value = float(duration)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"duration must be a number of seconds >= 0, got {duration!r}") from exc
    if not math.isfinite(value) or value < 0.0:
        raise ConfigError(f"duration must be a finite number of seconds >= 0, got {duration!r}")
    return value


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

    - ``"min_accel"``: the least ``|phi|`` (the paper's ``t1 = t2`` triangle, or a cruise
      pinned at ``+-v_max`` when the triangle would exceed it); never more than ``fixed_accel``.
    - ``"fixed_accel"``: ``|phi| = accel_scale * a_max``; solve ``t1, t2``.

    The result is checked exactly (analytic extrema of position, the cruise velocity and
    ``|phi|``) against ``[q_min, q_max]``, ``v_max`` and ``accel_scale * a_max``.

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
        The :class:`~dualarm.planning.base.Trajectory`.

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
    requested = _check_duration(duration)
    p0, p1 = _start_goal(q_start, q_goal, limits)
    n = limits.nv
    rest = True
    if v_start is None:
        v0 = np.zeros(n)
    else:
        v0 = _joint_vector(v_start, "v_start", limits)
        _check_speed(v0, "v_start", limits)
        rest = not v0.any()
    if v_goal is None:
        v1 = np.zeros(n)
    else:
        v1 = _joint_vector(v_goal, "v_goal", limits)
        _check_speed(v1, "v_goal", limits)
        rest = rest and not v1.any()
    V = limits.v_max
    A = scale * limits.a_max
    D = p1 - p0

    if rest:
        d_abs = np.abs(D)
        t_min = _rest_t_min(d_abs, A, V)
        bounds = None
    else:
        bounds = DurationBounds(*_bounds_kernel(D, v0, v1, A, V))
        t_min = bounds.t_min
    j_lim = int(t_min.argmax())
    t_req = float(t_min[j_lim])
    if requested is None:
        tm = t_req
    elif requested < t_req * (1.0 - 1e-12):
        shortest = t_req if bounds is None else _shortest_common(bounds, t_req)
        raise InfeasibleTrajectory(
            f"duration={requested:.9g} s is too short: joint {limits.names[j_lim]!r} needs at "
            f"least {t_req:.9g} s (v_max={V[j_lim]:.9g}, accel_scale*a_max={A[j_lim]:.9g}); "
            f"the shortest feasible duration is {shortest:.9g} s"
        )
    else:
        tm = max(requested, t_req)
    T = np.full(n, tm)

    if rest:
        if tm == 0.0:  # every joint stays put
            zero = np.zeros(n)
            profile = ThreePhaseProfile._unchecked(
                p0, v0, zero, zero.copy(), zero.copy(), T, (p1, v1)
            )
            return _trajectory(profile, limits, mode, scale, p1, v1)
        if mode == "fixed_accel":
            phi, t1 = _rest_fixed(D, d_abs, tm, A, V)
        else:
            phi, t1 = _rest_min(D, d_abs, tm, A, V)
        _verify_rest(phi, t1, tm, D, limits, A)
        profile = ThreePhaseProfile._unchecked(p0, v0, phi, t1, tm - t1, T, (p1, v1))
        return _trajectory(profile, limits, mode, scale, p1, v1)

    assert bounds is not None
    blocked = ~bounds.feasible(tm)
    if blocked.any():
        j = int(np.flatnonzero(blocked)[0])
        shortest = _shortest_common(bounds, tm)
        raise InfeasibleTrajectory(
            _explain_infeasible(j, bounds, tm, mode, limits.names)
            + f"; the shortest duration >= {tm:.9g} s that every joint can meet is "
            f"{shortest:.9g} s (pass duration={shortest!r})"
        )
    if mode == "fixed_accel":
        phi, t1, t2, ok = _fixed_kernel(D, v0, v1, T, A, V)
    else:
        phi, t1, t2, ok = _solve_min(D, v0, v1, T, A, V)
    if not ok.all():
        j = int(np.flatnonzero(~ok)[0])
        raise InfeasibleTrajectory(_explain_infeasible(j, bounds, tm, mode, limits.names))
    profile = ThreePhaseProfile._unchecked(p0, v0, phi, t1, t2, T, (p1, v1))
    _verify(profile, p1, v1, limits, A)
    return _trajectory(profile, limits, mode, scale, p1, v1)


def _start_goal(q_start: Any, q_goal: Any, limits: JointLimits) -> tuple[Array, Array]:
    """Validated start and goal vectors (one conversion and one check for both)."""
    n = limits.nv
    try:
        both = np.array((q_start, q_goal), dtype=float)
    except (TypeError, ValueError):
        both = None
    if both is None or both.shape != (2, n) or not np.isfinite(both).all():
        p0 = _joint_vector(q_start, "q_start", limits)
        p1 = _joint_vector(q_goal, "q_goal", limits)
        both = np.stack((p0, p1))
    if ((both < limits.q_min) | (both > limits.q_max)).any():
        _check_in_range(both[0], "q_start", limits)
        _check_in_range(both[1], "q_goal", limits)
    return both[0], both[1]


def _trajectory(
    profile: ThreePhaseProfile,
    limits: JointLimits,
    mode: str,
    scale: float,
    p1: Array,
    v1: Array,
) -> Trajectory:
    p1.setflags(write=False)
    v1.setflags(write=False)
    return Trajectory(
        profile=profile, names=limits.names, mode=mode, accel_scale=scale, q_goal=p1, v_goal=v1
    )


def _verify_rest(phi: Array, t1: Array, tm: float, D: Array, limits: JointLimits, A: Array) -> None:
    """Rest-to-rest check of the solved profile; raise InfeasibleTrajectory on a miss.

    Checks the cruise ``|phi| t1 <= v_max`` and the paper's identity ``D = phi t1 (tm - t1)``
    (eq. 7 with ``t2 = tm - t1``); ``|phi| <= A`` holds exactly (the solvers clamp, and a clamp
    that mattered would break the identity). The velocity keeps the sign of D, so the position
    is monotone and its extrema are the (already checked) ends.
    """
    bad = np.abs(phi * t1) > limits.v_max * (1.0 + CHECK_RTOL)
    bad |= np.abs(phi * t1 * (tm - t1) - D) > CHECK_RTOL * (1.0 + np.abs(D))
    if bad.any():  # only reachable through a numerical failure; never return it
        i = int(np.flatnonzero(bad)[0])
        raise InfeasibleTrajectory(
            f"joint {limits.names[i]!r}: the solved rest-to-rest profile misses its limits or "
            f"goal numerically (phi={phi[i]:.12g}, |phi| bound {A[i]:.12g}, t1={t1[i]:.12g} s, "
            f"tm={tm:.12g} s, displacement {D[i]:.12g})"
        )


def _verify(
    profile: ThreePhaseProfile,
    p1: Array,
    v1: Array,
    limits: JointLimits,
    A: Array,
) -> None:
    """Raise InfeasibleTrajectory unless the profile meets its goal and every limit exactly."""
    names = limits.names
    _verify_range(profile, limits)
    vc = np.abs(profile.cruise_velocity)
    fast = vc > limits.v_max * (1.0 + CHECK_RTOL)
    steep = np.abs(profile.phi) > A * (1.0 + CHECK_RTOL)
    miss_q = np.abs(profile.phi_m - p1) > CHECK_RTOL * (1.0 + np.abs(p1 - profile.phi_0))
    miss_v = np.abs(profile.delta_m - v1) > CHECK_RTOL * (1.0 + limits.v_max)
    bad = fast | steep | miss_q | miss_v
    if bad.any():  # only reachable through a numerical failure; never return it
        i = int(np.flatnonzero(bad)[0])
        raise InfeasibleTrajectory(
            f"joint {names[i]!r}: the solved profile misses its limits or goal numerically "
            f"(cruise {vc[i]:.9g} vs v_max {limits.v_max[i]:.9g}, |phi| "
            f"{abs(float(profile.phi[i])):.9g} vs {A[i]:.9g}, end q {profile.phi_m[i]:.12g} vs "
            f"{p1[i]:.12g}, end v {profile.delta_m[i]:.12g} vs {v1[i]:.12g})"
        )


def _verify_range(profile: ThreePhaseProfile, limits: JointLimits) -> None:
    """Raise InfeasibleTrajectory if the exact position extrema leave ``[q_min, q_max]``."""
    names = limits.names
    lo, hi = profile.position_extrema()
    qtol = CHECK_RTOL * (1.0 + (limits.q_max - limits.q_min))
    out = (lo < limits.q_min - qtol) | (hi > limits.q_max + qtol)
    if out.any():
        i = int(np.flatnonzero(out)[0])
        reach = lo[i] if lo[i] < limits.q_min[i] - qtol[i] else hi[i]
        raise InfeasibleTrajectory(
            f"joint {names[i]!r} would reach q={reach:.9g}, outside its range [q_min, q_max] = "
            f"[{limits.q_min[i]:.9g}, {limits.q_max[i]:.9g}], because its boundary velocities "
            f"carry it past the range within tm={float(profile.tm[i]):.9g} s; choose another "
            "duration or boundary velocity"
        )
