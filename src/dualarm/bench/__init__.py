"""The benchmark suite of ``dualarm bench`` (docs/performance.md), with in-run baselines.

Each section measures a hot path and, in the same run, the baseline it is compared with, since
these machines are noisy (other processes, frequency scaling): ratios travel across machines,
absolute times do not.

========== ======================================================== ===========================
section    measured                                                 baseline (same run)
========== ======================================================== ===========================
controller ``compute()`` per call [us] of each controller on the      one Pinocchio ``rnea``
           SDA10 (median, p99), along a reference with small errors
planner    ``plan_synchronized`` on 15 joints (median, p99 [us]);    Ruckig's ``calculate`` of
           ``Trajectory.sample`` of 20,000 times; ``plan_path``       the same move (if
                                                                    installed)
simulation real-time factor (simulated s / wall s) of a shortened    the same motion's physics
           paper-nominal run per controller; wall time per control   (recorded torques replayed
           step [us]                                                 with bare ``mj_step``) +
                                                                    the run's ``compute()``
sweep      trials per second of a sweep run with 1 and 2 workers     the 1-worker throughput
env        ``dualarm/Handling-v0``: control steps per second in the   the plain loop's control
           environment (zero action, random residual); env steps per  steps per second; the
           second in ``AsyncVectorEnv`` with 1 and 2 processes        1-process rate
fuzzy      the fuzzy bank and FuzzyDynamics (not in the suite)       one ``rnea``, one ufunc
========== ======================================================== ===========================

The ratios reported: controller step / one RNEA; simulated control step / (replayed physics +
control); ours / Ruckig; 2-worker / 1-worker throughput; environment / plain loop control
steps per second, 2-process / 1-process environment steps per second. :data:`TARGETS` are
checked and reported, never asserted (timings are never tests).

Modules: :mod:`~dualarm.bench.timing` (the harness), :mod:`~dualarm.bench.machine`, one module
per section, :mod:`~dualarm.bench.suite` (the suite, ratios, targets) and
:mod:`~dualarm.bench.report` (the results as tables and JSON). ``benchmarks/*.py`` are thin
command-line wrappers around the section functions.
"""

from dualarm.bench.controllers import CONTROLLER_CASES, bench_controllers
from dualarm.bench.env import ENV_SCENARIO, bench_env
from dualarm.bench.fuzzy import bench_fuzzy
from dualarm.bench.machine import machine_info
from dualarm.bench.planner import (
    PLAN_CASE,
    PLANNER_JOINTS,
    RUCKIG_CASE,
    RUCKIG_RATIO,
    bench_planner,
)
from dualarm.bench.report import results_tables, write_results
from dualarm.bench.simulation import (
    SIMULATION_CASES,
    bench_simulation,
    short_run_overrides,
    tiny_run_overrides,
)
from dualarm.bench.suite import SECTIONS, TARGETS, run_benchmarks
from dualarm.bench.sweep_throughput import bench_sweep

__all__ = [
    "CONTROLLER_CASES",
    "ENV_SCENARIO",
    "PLANNER_JOINTS",
    "PLAN_CASE",
    "RUCKIG_CASE",
    "RUCKIG_RATIO",
    "SECTIONS",
    "SIMULATION_CASES",
    "TARGETS",
    "bench_controllers",
    "bench_env",
    "bench_fuzzy",
    "bench_planner",
    "bench_simulation",
    "bench_sweep",
    "machine_info",
    "results_tables",
    "run_benchmarks",
    "short_run_overrides",
    "tiny_run_overrides",
    "write_results",
]
