"""Planner benchmark: ``plan_synchronized`` on 15 joints against Ruckig, sampling, paths."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from dualarm.bench.timing import check_count, time_us
from dualarm.planning import plan_path, plan_synchronized
from dualarm.robot.limits import JointLimits

__all__ = ["PLANNER_JOINTS", "PLAN_CASE", "RUCKIG_CASE", "RUCKIG_RATIO", "bench_planner"]

PLANNER_JOINTS = 15
"""Joints of the planner benchmark's move (the SDA10's count)."""

PLAN_CASE = "plan_synchronized min_accel (15 joints, rest to rest)"
RUCKIG_CASE = "ruckig calculate (15 joints, same move)"
RUCKIG_RATIO = "ratio ours/ruckig (median)"


def _planner_limits(rng: np.random.Generator) -> JointLimits:

    n = PLANNER_JOINTS
    return JointLimits(
        np.full(n, -np.pi),
        np.full(n, np.pi),
        rng.uniform(2.3, 7.0, n),
        rng.uniform(1.5, 8.0, n),
        np.full(n, 100.0),
    )


def _ruckig_call(
    q0: NDArray[np.float64], q1: NDArray[np.float64], limits: JointLimits
) -> Callable[[], object] | None:
    """Ruckig's ``calculate`` of the same rest-to-rest move (infinite jerk), or None."""
    try:
        import ruckig  # noqa: PLC0415 - optional (the test extra)
    except ImportError:  # optional: the results then have no Ruckig row
        return None
    n = PLANNER_JOINTS
    inp = ruckig.InputParameter(n)
    inp.current_position = q0.tolist()
    inp.current_velocity = [0.0] * n
    inp.current_acceleration = [0.0] * n
    inp.target_position = q1.tolist()
    inp.target_velocity = [0.0] * n
    inp.target_acceleration = [0.0] * n
    inp.max_velocity = limits.v_max.tolist()
    inp.max_acceleration = limits.a_max.tolist()
    inp.max_jerk = [math.inf] * n
    inp.synchronization = ruckig.Synchronization.Time
    otg = ruckig.Ruckig(n)
    traj = ruckig.Trajectory(n)
    return lambda: otg.calculate(inp, traj)


def bench_planner(n_repeats: int = 2000, seed: int = 0) -> dict[str, dict[str, float]]:
    """Planner timings: ``plan_synchronized`` on 15 joints against Ruckig, sampling, paths.

    The ratio against Ruckig's own ``calculate`` of the same move (same limits, infinite jerk,
    time synchronisation; the Ruckig limits are our 0.8 a_max, the acceleration our planner
    uses) is the number to compare across machines. Without ruckig installed those two rows
    are missing.

    Args:
        n_repeats: timed calls of each planning case (sampling cases use fewer).
        seed: seeds the limits and the moves.

    Returns:
        ``{case: {"median_us", "p99_us"}}``, and ``{"ratio ours/ruckig (median)":
        {"ratio": ...}}`` when Ruckig ran.
    """
    n_repeats = check_count("n_repeats", n_repeats)
    rng = np.random.default_rng(seed)
    limits = _planner_limits(rng)
    q0 = rng.uniform(-3.0, 3.0, PLANNER_JOINTS)
    q1 = rng.uniform(-3.0, 3.0, PLANNER_JOINTS)
    v0 = rng.uniform(-0.1, 0.1, PLANNER_JOINTS) * limits.v_max
    results: dict[str, dict[str, float]] = {}
    results[PLAN_CASE] = time_us(lambda: plan_synchronized(q0, q1, limits), n_repeats)
    results["plan_synchronized fixed_accel (15 joints, rest to rest)"] = time_us(
        lambda: plan_synchronized(q0, q1, limits, mode="fixed_accel"), n_repeats
    )
    results["plan_synchronized min_accel (15 joints, v_start != 0)"] = time_us(
        lambda: plan_synchronized(q0, q1, limits, v_start=v0), n_repeats
    )
    call = _ruckig_call(q0, q1, limits.replace(a_max=0.8 * limits.a_max))
    if call is not None:
        ruck = time_us(call, n_repeats)
        results[RUCKIG_CASE] = ruck
        results[RUCKIG_RATIO] = {"ratio": results[PLAN_CASE]["median_us"] / ruck["median_us"]}
    traj = plan_synchronized(q0, q1, limits)
    t = np.linspace(0.0, traj.duration, 20_000)
    results["Trajectory.sample (20000 times x 15 joints)"] = time_us(
        lambda: traj.sample(t), max(20, n_repeats // 40)
    )
    results["Trajectory.sample (one time)"] = time_us(lambda: traj.sample(0.5), n_repeats)
    waypoints = rng.uniform(-3.0, 3.0, (6, PLANNER_JOINTS))
    path = plan_path(waypoints, limits)
    results["plan_path (6 waypoints x 15 joints)"] = time_us(
        lambda: plan_path(waypoints, limits), max(20, n_repeats // 10)
    )
    tp = np.linspace(0.0, path.duration, 20_000)
    results["PathTrajectory.sample (20000 times x 15 joints)"] = time_us(
        lambda: path.sample(tp), max(20, n_repeats // 40)
    )
    return results
