"""compute() per call of every controller on the SDA10, against one Pinocchio RNEA call.

Inputs are states along a synchronised move from the ready pose with small errors, so every
call does real work (changing errors, adaptation). Ratios to the RNEA call measured in the same
run are what to compare across machines. The measuring code is
:func:`dualarm.bench.bench_controllers` (also run by ``dualarm bench``).

    python benchmarks/bench_controllers.py [--calls N] [--json out.json]
"""

from __future__ import annotations

import argparse

from dualarm.bench import bench_controllers, write_results


def run(n_calls: int = 5000, seed: int = 0) -> dict:
    """Median and p99 [us] per controller, and the RNEA baseline, measured in one run."""
    return bench_controllers(n_calls, seed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=5000)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    result = run(args.calls)
    print(f"{'case':28s} {'median us':>10s} {'p99 us':>10s} {'x RNEA':>8s}")
    for row in result["rows"]:
        print(f"{row['case']:28s} {row['median_us']:10.1f} {row['p99_us']:10.1f} "
              f"{row['ratio_to_rnea']:8.1f}")  # fmt: skip
    if args.json:
        write_results(result, args.json)


if __name__ == "__main__":
    main()
