"""Single-joint three-phase profiles in closed form (paper Fig. 1, eq. 4-8): the public solvers.

A joint starts at ``q_start`` [rad] (``phi_0`` in the paper) with velocity ``v_start`` [rad/s]
(``delta_0``), accelerates with ``+a_phase`` [rad/s^2] (``phi``) until ``t1``, cruises until
``t2`` and accelerates with ``-a_phase`` until ``tm``, arriving at ``q_goal`` (``phi_m``, eq. 7)
with velocity ``v_goal`` (``delta_m``, eq. 8); see :class:`~.profile.ThreePhaseProfile`.
``a_phase`` is signed: a negative one is the paper's decelerate-cruise-accelerate.

A :class:`JointMove` holds the checked boundary states and limits; every function here takes
one. Two ways to pick ``(a_phase, t1, t2)`` for a given ``tm`` (the paper's two approaches):

- :func:`solve_fixed_accel`: ``|a_phase|`` is fixed (e.g. ``accel_scale * a_max``); solve
  ``t1``, ``t2``. With equal boundary velocities there is always exactly one solution for a
  feasible ``tm``; with different boundary velocities the fixed-``|a_phase|`` family has a gap
  (the goal would need a same-sign accelerate-cruise-accelerate, which is not a three-phase
  profile), and the solver raises there.
- :func:`solve_min_accel`: the least ``|a_phase|`` that meets the goal at ``tm``: the paper's
  ``t1 = t2`` (no cruise) triangle; when its peak velocity would exceed ``v_max`` the cruise
  velocity is pinned at ``+-v_max`` instead (the polygon A1 D1 D2 A3 C2 C1 of Fig. 1).

:func:`duration_bounds` gives the feasible durations of a joint under ``(v_max, a_max)``: the
time-optimal duration (bang-bang, with a cruise at ``+-v_max`` when needed) and, for some
nonzero boundary velocities, one blocked interval of durations that no profile can meet.

Everything here is vectorised: a move's fields (and ``tm``) broadcast against each other
(scalars, or arrays of shape ``(nv,)`` for one value per joint) and the maths runs on numpy
arrays (:mod:`.closed_form`), not per joint.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.errors import ConfigError, InfeasibleTrajectory
from dualarm.planning.checks import broadcast, finite_array, first_true
from dualarm.planning.closed_form import EPS, KERNELS, bounds_kernel
from dualarm.planning.profile import ThreePhaseProfile

__all__ = [
    "DurationBounds",
    "JointMove",
    "ThreePhaseProfile",
    "duration_bounds",
    "explain_infeasible",
    "min_duration",
    "solve_fixed_accel",
    "solve_min_accel",
]

Array = NDArray[np.float64]


class DurationBounds(NamedTuple):
    """Feasible durations of each joint: ``[t_min, blocked_from] U [blocked_until, inf)``.

    Attributes:
        t_min: time-optimal duration [s].
        blocked_from: start of the blocked interval [s], NaN where there is none.
        blocked_until: end of the blocked interval [s] (the next feasible duration), or NaN.
    """

    t_min: Array
    blocked_from: Array
    blocked_until: Array

    def feasible(self, tm: ArrayLike) -> NDArray[np.bool_]:
        """Whether a duration ``tm`` [s] can be met (limits on ``a`` and ``v`` only)."""
        tm = np.asarray(tm, dtype=float)
        slack = EPS * tm  # relative: durations may be tiny
        ok = tm >= self.t_min - slack
        inside = (tm > self.blocked_from + slack) & (tm < self.blocked_until - slack)
        return ok & ~inside


def explain_infeasible(
    index: int,
    bounds: DurationBounds,
    tm: float,
    mode: str,
    names: tuple[str, ...] | None = None,
) -> str:
    """Why joint ``index`` cannot arrive at ``tm`` [s] (for error messages).

    Args:
        index: flat joint index.
        bounds: the joints' :class:`DurationBounds`.
        tm: the requested arrival time [s].
        mode: ``"fixed_accel"`` or ``"min_accel"``.
        names: optional joint names.
    """
    label = f"joint {names[index]!r}" if names else f"joint {index}"
    t_min = float(np.ravel(bounds.t_min)[index])
    lo = float(np.ravel(bounds.blocked_from)[index])
    hi = float(np.ravel(bounds.blocked_until)[index])
    if tm < t_min * (1.0 - EPS):
        return f"{label} needs at least {t_min:.9g} s, more than tm={tm:.9g} s"
    if np.isfinite(lo) and lo < tm < hi:
        return (
            f"{label} cannot arrive at tm={tm:.9g} s: its boundary velocities make every "
            f"duration in the blocked interval ({lo:.9g}, {hi:.9g}) s overshoot the goal"
        )
    if mode == "fixed_accel":
        return (
            f"{label} has no three-phase profile with |a_phase| fixed at the acceleration bound "
            f"that arrives at tm={tm:.9g} s: its start and goal velocities differ and the goal "
            "falls in the gap of the fixed-acceleration family; mode='min_accel' can reach it"
        )
    return f"{label} has no three-phase profile within the limits that arrives at tm={tm:.9g} s"


_MOVE_FIELDS = ("q_start", "q_goal", "a_max", "v_max", "v_start", "v_goal")


@dataclass(frozen=True, eq=False, init=False)
class JointMove:
    """A move of one joint (or of one joint per entry): boundary states and limits, checked.

    The common argument of :func:`duration_bounds`, :func:`min_duration`,
    :func:`solve_fixed_accel` and :func:`solve_min_accel` (bundled like qpsolvers' ``Problem``):
    check a move once, then ask for its durations and solve it for any ``tm``. The arguments
    broadcast against each other (scalars, or arrays of shape ``(nv,)``) and are stored as
    read-only float arrays of that one shape.

    Attributes:
        q_start: start position [rad] (``phi_0`` in the paper).
        q_goal: goal position [rad] (``phi_m``).
        a_max: acceleration bound [rad/s^2], > 0 (e.g. ``accel_scale * limits.a_max``); the
            fixed ``|a_phase|`` of :func:`solve_fixed_accel`.
        v_max: velocity bound [rad/s], > 0; the cruise stays within ``+-v_max``.
        v_start: start velocity [rad/s] (``delta_0``), ``|v_start| <= v_max``; default 0.
        v_goal: goal velocity [rad/s] (``delta_m``), ``|v_goal| <= v_max``; default 0.

    Raises:
        ConfigError: not numbers, not finite, shapes that do not broadcast, or a bound <= 0.
        InfeasibleTrajectory: a boundary velocity outside ``+-v_max``.
    """

    q_start: Array
    q_goal: Array
    a_max: Array
    v_max: Array
    v_start: Array
    v_goal: Array

    def __init__(
        self,
        q_start: ArrayLike,
        q_goal: ArrayLike,
        a_max: ArrayLike,
        v_max: ArrayLike,
        *,
        v_start: ArrayLike = 0.0,
        v_goal: ArrayLike = 0.0,
    ) -> None:
        raw = (q_start, q_goal, a_max, v_max, v_start, v_goal)
        named = {key: finite_array(value, key) for key, value in zip(_MOVE_FIELDS, raw)}
        out = dict(zip(named, broadcast(named, "arguments")))
        for key in ("a_max", "v_max"):
            i = first_true(out[key] <= 0.0)
            if i is not None:
                raise ConfigError(f"{key} must be > 0; entry {i} is {out[key].flat[i]}")
        for key in ("v_start", "v_goal"):
            i = first_true(np.abs(out[key]) > out["v_max"])
            if i is not None:
                bound = float(out["v_max"].flat[i])
                raise InfeasibleTrajectory(
                    f"{key} entry {i} is {out[key].flat[i]:g}, outside the valid range "
                    f"[-v_max, v_max] = [{-bound:g}, {bound:g}]"
                )
        for key, arr in out.items():
            arr = np.array(arr, dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)

    @property
    def shape(self) -> tuple[int, ...]:
        """Common shape of the fields (``()`` or ``(nv,)``)."""
        return tuple(self.q_start.shape)

    @property
    def displacement(self) -> Array:
        """``q_goal - q_start`` [rad]."""
        return self.q_goal - self.q_start


def duration_bounds(move: JointMove) -> DurationBounds:
    """Feasible durations [s] of ``move`` under its ``(v_max, a_max)``.

    Returns:
        :class:`DurationBounds`, of the move's shape; rest to rest there is never a blocked
        interval.
    """
    return DurationBounds(
        *bounds_kernel(move.displacement, move.v_start, move.v_goal, move.a_max, move.v_max)
    )


def min_duration(move: JointMove) -> Array:
    """Time-optimal duration [s] of ``move`` under its ``(v_max, a_max)``.

    Rest to rest this is ``2 sqrt(|D|/a)`` when ``sqrt(|D| a) <= v_max``, else
    ``|D|/v_max + v_max/a`` (bang-cruise-bang), with ``D = q_goal - q_start``.
    """
    return duration_bounds(move).t_min


def _solve(
    move: JointMove, tm: ArrayLike, mode: str, names: tuple[str, ...] | None
) -> ThreePhaseProfile:
    """The ``mode`` profile(s) of ``move`` arriving at ``tm`` [s] (both solvers' body)."""
    arrays = {key: getattr(move, key) for key in _MOVE_FIELDS}
    arrays["tm"] = finite_array(tm, "tm")
    i = first_true(arrays["tm"] < 0.0)
    if i is not None:
        raise ConfigError(f"tm must be >= 0 s; entry {i} is {arrays['tm'].flat[i]}")
    q0, q1, A, V, v0, v1, T = (np.array(a, dtype=float) for a in broadcast(arrays, "move and tm"))
    D = q1 - q0
    a_phase, t1, t2, ok = KERNELS[mode](D, v0, v1, T, A, V)
    i = first_true(~ok)
    if i is not None:
        bounds = DurationBounds(*bounds_kernel(D, v0, v1, A, V))
        raise InfeasibleTrajectory(explain_infeasible(i, bounds, float(T.flat[i]), mode, names))
    return ThreePhaseProfile._unchecked((q0, v0, a_phase, t1, t2, T))


def solve_fixed_accel(
    move: JointMove, tm: ArrayLike, *, names: tuple[str, ...] | None = None
) -> ThreePhaseProfile:
    """Profile(s) with ``|a_phase| = a_max`` arriving at ``(q_goal, v_goal)`` exactly at ``tm``.

    Solves eq. 7-8 for ``t1, t2`` with the acceleration magnitude fixed at the move's
    ``a_max``; the sign of ``a_phase`` (accelerate-cruise-decelerate or the reverse) is chosen
    so that the switch times are ordered. Rest to rest the profile is symmetric,
    ``t2 = tm - t1`` with ``q_goal - q_start = a_phase t1 (tm - t1)``.

    Args:
        move: the checked move.
        tm: arrival time [s], >= 0, broadcasting against the move.
        names: optional joint names for error messages.

    Raises:
        ConfigError: a malformed or negative ``tm``.
        InfeasibleTrajectory: naming the first joint with no such profile (``tm`` too short,
            inside a blocked interval, or in the gap of the fixed-acceleration family).
    """
    return _solve(move, tm, "fixed_accel", names)


def solve_min_accel(
    move: JointMove, tm: ArrayLike, *, names: tuple[str, ...] | None = None
) -> ThreePhaseProfile:
    """Profile(s) with the least ``|a_phase|`` arriving at ``(q_goal, v_goal)`` exactly at ``tm``.

    The paper's ``t1 = t2`` (no cruise) solution; when its peak velocity would exceed
    ``v_max``, the cruise is pinned at ``+-v_max``. Rest to rest without the cap this is
    ``a_phase = 4 (q_goal - q_start) / tm^2`` with ``t1 = t2 = tm / 2``. Whenever ``tm`` is
    feasible (see :func:`duration_bounds`) the result has ``|a_phase| <= a_max``, i.e. never
    more than :func:`solve_fixed_accel` uses; a larger least ``|a_phase|`` raises. Arguments as
    in :func:`solve_fixed_accel`.

    Raises:
        ConfigError: a malformed or negative ``tm``.
        InfeasibleTrajectory: naming the first joint that cannot arrive at ``tm`` within
            ``(v_max, a_max)``.
    """
    return _solve(move, tm, "min_accel", names)
