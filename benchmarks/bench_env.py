"""Steps per second of ``dualarm/Handling-v0`` against the plain loop, and with 1 and 2 processes.

The environment (paper-fast-nominal, 10 control steps per agent step, a 0.5 s settle) runs
with a zero action and with random residual actions, alternating with the plain loop
(``dualarm.sim.run`` on the composite's episode) over a few rounds; then in
``gymnasium.vector.AsyncVectorEnv`` with 1 and 2 worker processes. The measuring code is
:func:`dualarm.bench.bench_env` (also run by ``dualarm bench``).

    python benchmarks/bench_env.py [--duration 1.5] [--steps 100] [--rounds 7] [--json out.json]
"""

from __future__ import annotations

import argparse

from dualarm.bench import bench_env, write_results


def _table(result: dict) -> str:
    lines = [
        f"dualarm/Handling-v0 on {result['scenario']}, {result['action_repeat']} control steps "
        "per env step",
        f"{'case':30s} {'ctrl/s':>8s} {'env/s':>7s} {'x plain':>8s} {'cpu x':>6s}",
    ]
    for row in result["rows"]:
        env = row["env_steps_per_s"]
        lines.append(
            f"{row['case']:30s} {row['control_steps_per_s']:8.0f} "
            f"{'' if env is None else f'{env:.0f}':>7s} {row['ratio_to_plain']:8.3f} "
            f"{row['cpu_ratio_to_plain']:6.3f}"
        )
    for row in result["vector"]:
        lines.append(
            f"{'AsyncVectorEnv, ' + str(row['workers']) + ' process(es)':30s} "
            f"{row['control_steps_per_s']:8.0f} {row['env_steps_per_s']:7.0f}   "
            f"x 1 process {row['ratio_to_first']:.3f}"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=1.5, help="episode length [s]")
    parser.add_argument("--steps", type=int, default=100, help="timed agent steps")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    result = bench_env(args.duration, args.steps, rounds=args.rounds)
    print(_table(result))
    if args.json:
        write_results(result, args.json)


if __name__ == "__main__":
    main()
