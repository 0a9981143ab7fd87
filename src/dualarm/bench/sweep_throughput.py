"""Sweep benchmark: trials per second of one sweep with each worker count."""

from __future__ import annotations

import tempfile
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from dualarm.bench.timing import check_count
from dualarm.errors import ConfigError
from dualarm.trials.store import TrialStore
from dualarm.trials.sweep import run_sweep
from dualarm.trials.sweep_spec import Sweep

__all__ = ["bench_sweep"]


def bench_sweep(
    workers: Sequence[int] = (1, 2),
    n_trials: int = 8,
    scenario: str = "paper-nominal",
    controller: str = "composite",
    overrides: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Sweep throughput (trials per second) with each worker count, on fresh output folders.

    One sweep of ``n_trials`` seeds of one controller (with ``overrides`` on the scenario) is
    run by :func:`dualarm.trials.sweep.run_sweep` (backend "local": a spawned process
    pool) once per worker count, each into its own temporary folder so that nothing is
    skipped. Throughput is counted over the pool phase, from the sweep's first progress call
    (before the pool starts) to its last trial, so it includes starting the worker processes
    but not the summary table and plots written afterwards (``wall_s`` has everything).

    Returns:
        ``{"benchmark": "sweep", ..., "rows": [{"workers", "trials", "trials_per_s",
        "pool_s", "wall_s", "mean_trial_s", "ratio_to_1_worker"}, ...]}``; the ratio is
        against the first worker count's throughput.

    Raises:
        ConfigError: bad worker counts or trial count; a trial failed (its error is given).
    """
    n_trials = check_count("n_trials", n_trials)
    counts = [check_count("workers", w) for w in workers]
    if not counts:
        raise ConfigError("workers must list at least one worker count, e.g. (1, 2)")
    sweep = Sweep.from_dict(
        {
            "name": "bench-sweep",
            "scenario": scenario,
            "controllers": [controller],
            "seeds": n_trials,
            "base": dict(overrides or {}),
        }
    )
    rows: list[dict[str, Any]] = []
    for n_workers in counts:
        marks: list[float] = []

        def mark(done: int, total: int, marks: list[float] = marks) -> None:
            marks.append(time.perf_counter())

        with tempfile.TemporaryDirectory(prefix="dualarm-bench-sweep-") as out:
            summary = run_sweep(sweep, out, backend="local", workers=n_workers, progress=mark)
            store = TrialStore(summary.out_dir)
            if summary.n_error:
                rec = store.record(summary.failed[0])
                raise ConfigError(
                    f"bench_sweep: {summary.n_error} of {n_trials} trials failed; first: "
                    f"{rec.error_type if rec else '?'}: {rec.error if rec else ''}"
                )
            trial_s = [rec.wall_time_s for rec in store.records(t.trial_id for t in sweep.trials())]
        pool_s = marks[-1] - marks[0]
        rows.append(
            {
                "workers": n_workers,
                "trials": summary.n_run,
                "trials_per_s": summary.n_run / pool_s,
                "pool_s": pool_s,
                "wall_s": summary.wall_time_s,
                "mean_trial_s": float(np.mean(trial_s)),
            }
        )
    for row in rows:
        row["ratio_to_1_worker"] = row["trials_per_s"] / rows[0]["trials_per_s"]
    return {
        "benchmark": "sweep",
        "backend": "local",
        "scenario": scenario,
        "controller": controller,
        "overrides": dict(overrides or {}),
        "rows": rows,
    }
