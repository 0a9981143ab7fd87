"""The benchmark suite of ``dualarm bench``: every section, its ratios and its targets."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from dualarm.bench.controllers import CONTROLLER_CASES, bench_controllers
from dualarm.bench.env import HANDLING_ID, bench_env
from dualarm.bench.machine import load_average, machine_info
from dualarm.bench.planner import PLAN_CASE, RUCKIG_RATIO, bench_planner
from dualarm.bench.simulation import SIMULATION_CASES, bench_simulation, tiny_run_overrides
from dualarm.bench.sweep_throughput import bench_sweep

__all__ = ["SECTIONS", "TARGETS", "run_benchmarks"]

SECTIONS = ("controllers", "planner", "simulation", "sweep", "env")
"""The suite's sections, in the order they run."""

TARGETS: tuple[tuple[str, str, str, float], ...] = (
    ("composite (nominal) median / rnea", "x", "<=", 10.0),
    ("composite (fuzzy) median / rnea", "x", "<=", 20.0),
    ("composite (nominal) median", "us", "<=", 60.0),
    ("composite (nominal) p99", "us", "<=", 200.0),
    ("composite (fuzzy) median", "us", "<=", 300.0),
    ("plan_synchronized median", "us", "<=", 100.0),
    ("pid (nominal) step / (physics + control)", "x", "<=", 1.5),
    ("composite (nominal) step / (physics + control)", "x", "<=", 1.5),
    ("sweep 2-worker / 1-worker throughput", "x", ">=", 1.7),
    ("env control steps/s / plain loop's (random residual)", "x", ">=", 0.8),
    ("env 2-process / 1-process steps/s", "x", ">=", 1.7),
)
"""(what, unit, comparison, limit): the performance targets the report checks."""


_NOMINAL_CASES = tuple(c for c in CONTROLLER_CASES if c[1] == "nominal")


@dataclass(frozen=True)
class _Suite:
    """Counts and run lengths of one benchmark suite."""

    n_calls: int
    n_repeats: int
    controller_cases: tuple[tuple[str, str], ...]
    sim_cases: tuple[tuple[str, str], ...]
    n_mj_steps: int
    tiny: bool  # simulation and sweep on tiny_run_overrides
    sweep_trials: int
    env_duration_s: float  # the environment's episode, its timed agent steps and rounds
    env_steps: int
    env_rounds: int


# quick: no fuzzy cases (fitting a FuzzyDynamics to the SDA10 alone takes seconds), tiny runs
_QUICK = _Suite(
    300,
    100,
    _NOMINAL_CASES,
    (("pid", "nominal"), ("composite", "nominal")),
    500,
    True,
    2,
    0.3,
    20,
    1,
)
# full: simulation on the first 5 s of paper-nominal, sweeps of whole paper-nominal trials
_FULL = _Suite(5000, 2000, CONTROLLER_CASES, SIMULATION_CASES, 5000, False, 8, 1.5, 100, 7)


def _row(rows: Sequence[Mapping[str, Any]], case: str) -> Mapping[str, Any] | None:
    return next((r for r in rows if r.get("case") == case), None)


def _targets(results: Mapping[str, Any]) -> list[dict[str, Any]]:
    ctrl = results["controllers"]["rows"]
    nominal, fuzzy = _row(ctrl, "composite (nominal)"), _row(ctrl, "composite (fuzzy)")
    sweep_rows = results["sweep"]["rows"]
    sim = results["simulation"]["rows"]
    pid_step, comp_step = _row(sim, "pid (nominal)"), _row(sim, "composite (nominal)")
    env = results["env"]
    env_rows = env.get("rows", [])
    random_residual = _row(env_rows, "env, random residual")
    vector = env.get("vector", [])
    values = {
        "composite (nominal) median / rnea": nominal["ratio_to_rnea"] if nominal else None,
        "composite (fuzzy) median / rnea": fuzzy["ratio_to_rnea"] if fuzzy else None,
        "composite (nominal) median": nominal["median_us"] if nominal else None,
        "composite (nominal) p99": nominal["p99_us"] if nominal else None,
        "composite (fuzzy) median": fuzzy["median_us"] if fuzzy else None,
        "plan_synchronized median": results["planner"][PLAN_CASE]["median_us"],
        "pid (nominal) step / (physics + control)": (
            pid_step["ratio_to_physics_and_control"] if pid_step else None
        ),
        "composite (nominal) step / (physics + control)": (
            comp_step["ratio_to_physics_and_control"] if comp_step else None
        ),
        "sweep 2-worker / 1-worker throughput": next(
            (r["ratio_to_1_worker"] for r in sweep_rows if r["workers"] == 2), None
        ),
        "env control steps/s / plain loop's (random residual)": (
            random_residual["ratio_to_plain"] if random_residual else None
        ),
        "env 2-process / 1-process steps/s": next(
            (r["ratio_to_first"] for r in vector if r["workers"] == 2), None
        ),
    }
    out = []
    for what, unit, op, limit in TARGETS:
        value = values[what]
        met = None if value is None else (value <= limit if op == "<=" else value >= limit)
        out.append(
            {"target": what, "unit": unit, "op": op, "limit": limit, "value": value, "met": met}
        )
    return out


def _ratios(results: Mapping[str, Any]) -> dict[str, float]:
    out: dict[str, float] = {}
    for row in results["controllers"]["rows"][1:]:
        out[f"controller {row['case']} / rnea"] = row["ratio_to_rnea"]
    for row in results["simulation"]["rows"]:
        step = f"control step {row['case']}"
        out[f"{step} / (physics + control)"] = row["ratio_to_physics_and_control"]
        out[f"{step} / (physics + control) (cpu)"] = row["cpu_ratio_to_physics_and_control"]
        out[f"{step} / physics"] = row["ratio_to_mj_step"]
        out[f"real-time factor {row['case']}, loop"] = row["rtf"]
        out[f"real-time factor {row['case']}, end to end"] = row["rtf_end_to_end"]
    planner = results["planner"]
    if RUCKIG_RATIO in planner:
        out["plan_synchronized / ruckig"] = planner[RUCKIG_RATIO]["ratio"]
    for row in results["sweep"]["rows"][1:]:
        out[f"sweep {row['workers']}-worker / {results['sweep']['rows'][0]['workers']}-worker"] = (
            row["ratio_to_1_worker"]
        )
    env = results["env"]
    for row in env.get("rows", [])[1:]:
        out[f"{row['case']} / plain loop, control steps/s"] = row["ratio_to_plain"]
        out[f"{row['case']} / plain loop, control steps/s (cpu)"] = row["cpu_ratio_to_plain"]
    for row in env.get("vector", [])[1:]:
        out[f"env {row['workers']}-process / {env['vector'][0]['workers']}-process steps/s"] = row[
            "ratio_to_first"
        ]
    return out


def run_benchmarks(
    quick: bool = False, progress: Callable[[str], None] | None = None
) -> dict[str, Any]:
    """Every benchmark section, its in-run baselines and ratios, the targets, the machine.

    Args:
        quick: small counts and short runs (seconds; numbers only indicative), for tests
            and smoke checks. The full run takes a few minutes.
        progress: called with each section's name as it starts.

    Returns:
        ``{"quick", "machine", "controllers", "planner", "simulation", "sweep", "env",
        "ratios", "targets", "total_wall_s"}``: the sections as their ``bench_*`` functions
        return them (``env`` only says "skipped" without gymnasium), ``ratios`` (name ->
        ratio to its baseline) and ``targets`` (value, limit, met).
    """
    suite = _QUICK if quick else _FULL
    note = progress or (lambda _name: None)
    t0 = time.perf_counter()
    results: dict[str, Any] = {"quick": bool(quick), "machine": machine_info()}
    note("controllers")
    results["controllers"] = bench_controllers(suite.n_calls, cases=suite.controller_cases)
    note("planner")
    results["planner"] = bench_planner(suite.n_repeats)
    note("simulation")
    tiny = tiny_run_overrides("paper-nominal") if suite.tiny else None
    results["simulation"] = bench_simulation(
        cases=suite.sim_cases, overrides=tiny, n_mj_steps=suite.n_mj_steps
    )
    note("sweep")
    sweep_overrides = tiny or {}
    results["sweep"] = bench_sweep((1, 2), suite.sweep_trials, overrides=sweep_overrides)
    note("env")
    results["env"] = (
        bench_env(suite.env_duration_s, suite.env_steps, rounds=suite.env_rounds)
        if HANDLING_ID
        else {"benchmark": "env", "skipped": "gymnasium missing: pip install 'dualarm[gym]'"}
    )
    results["ratios"] = _ratios(results)
    results["targets"] = _targets(results)
    results["machine"]["load_average_end_1_5_15min"] = load_average()
    results["total_wall_s"] = time.perf_counter() - t0
    return results
