"""Fuzzy timings: the per-joint compensation bank and FuzzyDynamics against Pinocchio.

Run ``python benchmarks/bench_fuzzy.py [--repeats N] [--json out.json]``. The measuring code
(cases, baselines: one Pinocchio ``rnea`` call and one bare numpy ufunc, both timed in the
same run) is :func:`dualarm.bench.bench_fuzzy`, on the package's timing harness.
"""

from __future__ import annotations

import argparse
from typing import Any

from dualarm.bench import bench_fuzzy, write_results


def run(n_repeats: int = 5000, seed: int = 0) -> dict[str, Any]:
    """Time the bank and FuzzyDynamics; returns ``{case: {"median_us", "p99_us"}}`` and more."""
    return bench_fuzzy(n_repeats, seed)


def _table(results: dict[str, Any]) -> str:
    lines = [f"{'case':<58} {'median [us]':>12} {'p99 [us]':>10}", "-" * 82]
    for case, row in results.items():
        if "ratio" in row:
            lines.append(f"{case:<58} {row['ratio']:>12.2f}")
        elif "median_us" in row:
            lines.append(f"{case:<58} {row['median_us']:>12.1f} {row['p99_us']:>10.1f}")
        else:
            lines.append(case)
            lines.extend(f"    {key:<30} {val:>12.4g}" for key, val in row.items())
    return "\n".join(lines)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", default=None, help="also write the results to this file")
    args = parser.parse_args()
    out = run(args.repeats, args.seed)
    print(_table(out))
    if args.json:
        write_results(out, args.json)
