"""Real-time factor of paper-nominal per controller, against one bare ``mujoco.mj_step``.

Each controller runs the first 5 s of paper-nominal (the 1 s rest and the 4 s lift, as
scenario overrides; the settle phase before t = 0 as in the scenario) through
``dualarm.simulate`` with a probe hook. Reported per controller: the real-time factor
(simulated s / wall s) of the control loop and of the whole ``simulate`` call, the wall time
per control step [us], and its ratio to the work it must do: the physics of the same motion
alone (the run's recorded torques replayed with ``substeps`` bare ``mj_step`` each on a copy
of the plant, in the same run) plus the controller's ``compute()``; the same from CPU time
(steadier on a loaded machine). The measuring code is
:func:`dualarm.bench.bench_simulation` (also run by ``dualarm bench``).

    python benchmarks/bench_simulation.py [--segments N] [--controllers pid,composite]
                                          [--json out.json]
"""

from __future__ import annotations

import argparse

from dualarm.bench import SIMULATION_CASES, bench_simulation, short_run_overrides, write_results


def run(n_segments: int = 1, cases=SIMULATION_CASES, n_mj_steps: int = 5000, seed: int = 0) -> dict:
    """The simulation benchmark on the first ``n_segments`` moves of paper-nominal."""
    overrides = short_run_overrides("paper-nominal", n_segments)
    return bench_simulation("paper-nominal", cases, overrides, n_mj_steps, seed)


def _table(result: dict) -> str:
    mj = result["mj_step"]
    n_sub = result["substeps"]
    lines = [
        f"bare mujoco.mj_step: median {mj['median_us']:.1f} us, p99 {mj['p99_us']:.1f} us, "
        f"cpu mean {mj['cpu_mean_us']:.1f} us; {n_sub} per control step",
        f"{'case':26s} {'run [s]':>8s} {'RTF':>7s} {'RTF e2e':>8s} {'step [us]':>10s} "
        f"{'ctrl [us]':>10s} {'x work':>7s} {'cpu x':>6s} {'x mj':>6s}",
    ]
    for row in result["rows"]:
        lines.append(
            f"{row['case']:26s} {row['run_s']:8.2f} {row['rtf']:7.2f} {row['rtf_end_to_end']:8.2f}"
            f" {row['step_us']:10.1f} {row['controller_median_us']:10.1f}"
            f" {row['ratio_to_physics_and_control']:7.2f}"
            f" {row['cpu_ratio_to_physics_and_control']:6.2f} {row['ratio_to_mj_step']:6.2f}"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--segments", type=int, default=1, help="task moves to keep (1: 5 s)")
    parser.add_argument(
        "--controllers", default=None, help="comma-separated names (default: all, and fuzzy)"
    )
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    cases = SIMULATION_CASES
    if args.controllers:
        cases = tuple((name, "nominal") for name in args.controllers.split(","))
    result = run(args.segments, cases)
    print(_table(result))
    if args.json:
        write_results(result, args.json)


if __name__ == "__main__":
    main()
