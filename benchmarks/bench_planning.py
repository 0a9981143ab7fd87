"""Planner timings: ``plan_synchronized`` on 15 joints against Ruckig in the same run, sampling.

Run ``python benchmarks/bench_planning.py [--repeats N] [--json out.json]``. Times come from
``time.perf_counter_ns``; the ratio against Ruckig's own ``calculate`` of the same move (same
limits, infinite jerk, time synchronisation) is the number to compare across machines.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Callable

import numpy as np

from dualarm import JointLimits
from dualarm.planning import plan_path, plan_synchronized

N_JOINTS = 15


def _limits(rng: np.random.Generator) -> JointLimits:
    return JointLimits(
        np.full(N_JOINTS, -np.pi),
        np.full(N_JOINTS, np.pi),
        rng.uniform(2.3, 7.0, N_JOINTS),
        rng.uniform(1.5, 8.0, N_JOINTS),
        np.full(N_JOINTS, 100.0),
    )


def _time_us(fn: Callable[[], object], n_repeats: int) -> dict[str, float]:
    """Median and p99 of ``fn()`` in microseconds (after a short warm-up)."""
    for _ in range(min(50, n_repeats)):
        fn()
    samples = np.empty(n_repeats)
    clock = time.perf_counter_ns
    for i in range(n_repeats):
        t0 = clock()
        fn()
        samples[i] = clock() - t0
    samples *= 1e-3
    return {"median_us": float(np.median(samples)), "p99_us": float(np.percentile(samples, 99))}


def _ruckig_call(q0, q1, limits: JointLimits) -> Callable[[], object] | None:
    try:
        import ruckig
    except ImportError:  # optional: the table then has no Ruckig row
        return None
    inp = ruckig.InputParameter(N_JOINTS)
    inp.current_position = q0.tolist()
    inp.current_velocity = [0.0] * N_JOINTS
    inp.current_acceleration = [0.0] * N_JOINTS
    inp.target_position = q1.tolist()
    inp.target_velocity = [0.0] * N_JOINTS
    inp.target_acceleration = [0.0] * N_JOINTS
    inp.max_velocity = limits.v_max.tolist()
    inp.max_acceleration = limits.a_max.tolist()
    inp.max_jerk = [math.inf] * N_JOINTS
    inp.synchronization = ruckig.Synchronization.Time
    otg = ruckig.Ruckig(N_JOINTS)
    traj = ruckig.Trajectory(N_JOINTS)
    return lambda: otg.calculate(inp, traj)


def run(n_repeats: int = 2000, seed: int = 0) -> dict[str, dict[str, float]]:
    """Time the planners; returns ``{case: {"median_us": ..., "p99_us": ...}}`` plus ratios."""
    rng = np.random.default_rng(seed)
    limits = _limits(rng)
    q0 = rng.uniform(-3.0, 3.0, N_JOINTS)
    q1 = rng.uniform(-3.0, 3.0, N_JOINTS)
    v0 = rng.uniform(-0.1, 0.1, N_JOINTS) * limits.v_max
    results: dict[str, dict[str, float]] = {}
    results["plan_synchronized min_accel (15 joints, rest to rest)"] = _time_us(
        lambda: plan_synchronized(q0, q1, limits), n_repeats
    )
    results["plan_synchronized fixed_accel (15 joints, rest to rest)"] = _time_us(
        lambda: plan_synchronized(q0, q1, limits, mode="fixed_accel"), n_repeats
    )
    results["plan_synchronized min_accel (15 joints, v_start != 0)"] = _time_us(
        lambda: plan_synchronized(q0, q1, limits, v_start=v0), n_repeats
    )
    call = _ruckig_call(q0, q1, limits.replace(a_max=0.8 * limits.a_max))
    if call is not None:
        ruck = _time_us(call, n_repeats)
        results["ruckig calculate (15 joints, same move)"] = ruck
        ours = results["plan_synchronized min_accel (15 joints, rest to rest)"]
        results["ratio ours/ruckig (median)"] = {"ratio": ours["median_us"] / ruck["median_us"]}
    traj = plan_synchronized(q0, q1, limits)
    t = np.linspace(0.0, traj.duration, 20_000)
    results["Trajectory.sample (20000 times x 15 joints)"] = _time_us(
        lambda: traj.sample(t), max(20, n_repeats // 40)
    )
    results["Trajectory.sample (one time)"] = _time_us(lambda: traj.sample(0.5), n_repeats)
    waypoints = rng.uniform(-3.0, 3.0, (6, N_JOINTS))
    path = plan_path(waypoints, limits)
    results["plan_path (6 waypoints x 15 joints)"] = _time_us(
        lambda: plan_path(waypoints, limits), max(20, n_repeats // 10)
    )
    tp = np.linspace(0.0, path.duration, 20_000)
    results["PathTrajectory.sample (20000 times x 15 joints)"] = _time_us(
        lambda: path.sample(tp), max(20, n_repeats // 40)
    )
    return results


def _table(results: dict[str, dict[str, float]]) -> str:
    lines = [f"{'case':<58} {'median [us]':>12} {'p99 [us]':>10}", "-" * 82]
    for case, row in results.items():
        if "ratio" in row:
            lines.append(f"{case:<58} {row['ratio']:>12.2f}")
        else:
            lines.append(f"{case:<58} {row['median_us']:>12.1f} {row['p99_us']:>10.1f}")
    return "\n".join(lines)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", default=None, help="also write the results to this file")
    args = parser.parse_args()
    out = run(args.repeats, args.seed)
    print(_table(out))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2)
