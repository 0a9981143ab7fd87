"""The suite's results as tables (pandas frames, one per section) and as a JSON file."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from dualarm._io import atomic_write_bytes
from dualarm.bench.planner import PLAN_CASE, RUCKIG_CASE, RUCKIG_RATIO

__all__ = ["results_tables", "short_case", "title", "write_results"]

_SHORTER = (
    ("plan_synchronized", "plan_sync"),
    ("(15 joints, ", "("),
    (" x 15 joints)", ")"),
    ("(20000 times)", "(20000 t)"),
    ("(one time)", "(one t)"),
    (" waypoints)", " wp)"),
)


def short_case(case: str) -> str:
    """A planner case's name as a table row (the joint count is in the table's title)."""
    for long, short in _SHORTER:
        case = case.replace(long, short)
    return case


def title(results: Mapping[str, Any]) -> str:
    """One line: the suite, the CPU, how many CPUs and the load when it started."""
    machine = results["machine"]
    return (
        f"dualarm bench{' (quick)' if results.get('quick') else ''}: {machine['cpu']}, "
        f"{machine['cpus_usable']} CPUs, load {machine['load_average_1_5_15min'][0]:.1f}"
    )


def _controllers(section: Mapping[str, Any]) -> pd.DataFrame:
    rows = [
        {
            "case": r["case"],
            "median [us]": r["median_us"],
            "p99 [us]": r["p99_us"],
            "cpu [us]": r["cpu_mean_us"],
            "x rnea": r["ratio_to_rnea"],
        }
        for r in section["rows"]
    ]
    return pd.DataFrame(rows)


def _planner(section: Mapping[str, Any]) -> pd.DataFrame:
    rows = []
    for case, row in section.items():
        if "ratio" in row:
            continue
        ratio = (
            section[RUCKIG_RATIO]["ratio"]
            if case == PLAN_CASE and RUCKIG_RATIO in section
            else None
        )
        rows.append(
            {
                "case": short_case(case),
                "median [us]": row["median_us"],
                "p99 [us]": row["p99_us"],
                "x ruckig": 1.0 if case == RUCKIG_CASE else ratio,
            }
        )
    return pd.DataFrame(rows)


def _simulation(section: Mapping[str, Any]) -> pd.DataFrame:
    mj = section["mj_step"]
    rows: list[dict[str, Any]] = [
        {
            "case": "bare mj_step",
            "step": mj["median_us"],
            "cpu": mj.get("cpu_mean_us"),
            "physics": None,
            "ctrl": None,
            "x work": None,
            "cpu x": None,
            "RTF": None,
            "RTF e2e": None,
        }
    ]
    for r in section["rows"]:
        rows.append(
            {
                "case": r["case"],
                "step": r["step_us"],
                "cpu": r["cpu_step_us"],
                "physics": r["physics_replay_us"],
                "ctrl": r["controller_median_us"],
                "x work": r["ratio_to_physics_and_control"],
                "cpu x": r["cpu_ratio_to_physics_and_control"],
                "RTF": r["rtf"],
                "RTF e2e": r["rtf_end_to_end"],
            }
        )
    return pd.DataFrame(rows)


def _sweep(section: Mapping[str, Any]) -> pd.DataFrame:
    rows = [
        {
            "workers": f"{r['workers']} worker{'s' if r['workers'] > 1 else ''}",
            "trials": r["trials"],
            "trials/s": r["trials_per_s"],
            "trial [s]": r["mean_trial_s"],
            "pool [s]": r["pool_s"],
            "x first": r["ratio_to_1_worker"],
        }
        for r in section["rows"]
    ]
    return pd.DataFrame(rows)


def _env(section: Mapping[str, Any]) -> pd.DataFrame:
    if "skipped" in section:
        return pd.DataFrame([{"case": section["skipped"]}])
    rows = [
        {
            "case": r["case"],
            "ctrl/s": r["control_steps_per_s"],
            "env/s": r["env_steps_per_s"],
            "x plain": r["ratio_to_plain"],
            "cpu x": r["cpu_ratio_to_plain"],
            "x 1 proc": None,
        }
        for r in section["rows"]
    ]
    for r in section["vector"]:
        label = f"AsyncVectorEnv, {r['workers']} process{'es' if r['workers'] > 1 else ''}"
        rows.append(
            {
                "case": label,
                "ctrl/s": r["control_steps_per_s"],
                "env/s": r["env_steps_per_s"],
                "x plain": None,
                "cpu x": None,
                "x 1 proc": r["ratio_to_first"],
            }
        )
    return pd.DataFrame(rows)


def _targets(targets: list[Mapping[str, Any]]) -> pd.DataFrame:
    rows = [
        {
            "target": f"{t['target']} {t['op']} {t['limit']:g} {t['unit']}",
            "value": t["value"],
            "verdict": "n/a" if t["met"] is None else ("met" if t["met"] else "MISSED"),
        }
        for t in targets
    ]
    return pd.DataFrame(rows)


def _env_title(section: Mapping[str, Any]) -> str:
    if "skipped" in section:
        return "environment: skipped"
    return (
        f"environment: dualarm/Handling-v0, {section['action_repeat']} control steps per env step"
    )


def results_tables(results: Mapping[str, Any]) -> dict[str, pd.DataFrame]:
    """The results of :func:`~dualarm.bench.suite.run_benchmarks` as titled tables.

    Returns:
        title -> frame: the controllers (wall-clock median and p99, mean CPU time [us], ratio
        to one RNEA call), the planner (ratio to Ruckig), the simulation (bare ``mj_step``,
        one control step [us] and its ratio to the replayed physics + control, the real-time
        factors of the loop and end to end), the sweep (throughput per worker count), the
        environment (control and env steps per second against the plain loop's, and with 1
        and 2 processes) and the targets.
    """
    sim = results["simulation"]
    sim_title = (
        f"simulation [us]: one control step vs work = physics ({sim['substeps']} mj_step, "
        "replayed) + ctrl"
    )
    return {
        "controllers: compute() per call, SDA10": _controllers(results["controllers"]),
        "planner: 15 joints": _planner(results["planner"]),
        sim_title: _simulation(sim),
        "sweep: throughput": _sweep(results["sweep"]),
        _env_title(results["env"]): _env(results["env"]),
        "targets": _targets(results["targets"]),
    }


def write_results(results: Mapping[str, Any], path: str | os.PathLike[str]) -> Path:
    """Write the results as pretty JSON, atomically (parent folders created); returns the path."""
    out = Path(path)
    atomic_write_bytes(out, (json.dumps(results, indent=2) + "\n").encode())
    return out
