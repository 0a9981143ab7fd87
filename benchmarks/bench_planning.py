"""Planner timings: ``plan_synchronized`` on 15 joints against Ruckig in the same run, sampling.

Run ``python benchmarks/bench_planning.py [--repeats N] [--json out.json]``. Times come from
``time.perf_counter_ns``; the ratio against Ruckig's own ``calculate`` of the same move (same
limits, infinite jerk, time synchronisation) is the number to compare across machines. The
measuring code is :func:`dualarm.bench.bench_planner` (also run by ``dualarm bench``).
"""

from __future__ import annotations

import argparse

from dualarm.bench import PLANNER_JOINTS, bench_planner, write_results

N_JOINTS = PLANNER_JOINTS


def run(n_repeats: int = 2000, seed: int = 0) -> dict[str, dict[str, float]]:
    """Time the planners; returns ``{case: {"median_us": ..., "p99_us": ...}}`` plus ratios."""
    return bench_planner(n_repeats, seed)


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
        write_results(out, args.json)
