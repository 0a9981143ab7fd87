"""Running a sweep: its unfinished trials on the trial engine, then its summary and plots.

:func:`run_sweep` runs a :class:`~dualarm.trials.sweep_spec.Sweep`'s unfinished trials on the
trial engine (:mod:`dualarm.trials.engine`), each worker writing its trial into the
store (:mod:`dualarm.trials.store`), then writes ``summary.csv`` and ``plots/*.png``
(:mod:`dualarm.trials.sweep_summary`).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from dualarm._io import atomic_write_bytes
from dualarm.errors import ConfigError
from dualarm.trials.engine import Backend, TrialOptions, open_store, run_trials
from dualarm.trials.store import load_results
from dualarm.trials.sweep_spec import Sweep
from dualarm.trials.sweep_summary import plot_sweep, summarize

__all__ = ["SweepSummary", "run_sweep"]


@dataclass(frozen=True)
class SweepSummary:
    """What :func:`run_sweep` did, and where it wrote.

    Attributes:
        out_dir: the output folder.
        n_trials: trials in the sweep.
        n_ok: finished trials with status "ok" (completed).
        n_error: finished trials with status "error" (failed), worker deaths included.
        n_skipped: trials already finished before this run (not run again).
        n_run: trials run by this call.
        n_retried: trials this call ran a second time because their Dask worker was lost.
        n_lost: trials of this call recorded as failed because their worker died running
            them (``error_type`` "WorkerLost": the exit code or signal is in the record).
        n_stale_cleaned: temp folders of dead writers removed at the start.
        wall_time_s: wall time of the whole call [s].
        summary_csv: the summary table's file.
        plots: the figures written.
        failed: ids of the trials with status "error".
        table: the summary table (as in ``summary.csv``).
    """

    out_dir: Path
    n_trials: int
    n_ok: int
    n_error: int
    n_skipped: int
    n_run: int
    n_retried: int
    n_lost: int
    n_stale_cleaned: int
    wall_time_s: float
    summary_csv: Path
    plots: tuple[Path, ...]
    failed: tuple[str, ...]
    table: pd.DataFrame = field(repr=False, compare=False)


def run_sweep(
    sweep: Sweep,
    out_dir: str | os.PathLike[str],
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    retry_failed: bool = False,
) -> SweepSummary:
    """Run a sweep's unfinished trials, then write ``summary.csv`` and ``plots/*.png``.

    Finished trials (status ok or error) are skipped, so a rerun (after a kill, or with new
    grid values) runs only what is missing; ``retry_failed=True`` also reruns the trials
    whose status is "error". Each trial is written by the worker that ran it, atomically
    (see :mod:`dualarm.trials.store`). Only one run at a time may write into an
    ``out_dir`` (a lock file enforces it); stale temp folders are removed at the start.

    Args:
        sweep: the sweep.
        out_dir: the output folder (created). With a remote Dask cluster it must be a path
            every worker can write to (a shared filesystem).
        backend: "local" (a ``ProcessPoolExecutor``) or "dask" (``dask.distributed``).
        workers: processes of the local pool or of the LocalCluster the dask backend starts
            (default: ``os.cpu_count()``, at most one per pending trial).
        address: dask only: a running scheduler, ``tcp://HOST:PORT``; None starts (and closes)
            a LocalCluster of ``workers`` single-threaded processes.
        progress: called as ``progress(done, total)`` with finished trials out of all (a
            :class:`~dualarm.trials.engine.WithFailures` also gets the failed ones).
        retry_failed: run again the trials whose record has status "error".

    A worker that dies running a trial (segfault, ``os._exit``, out of memory) makes that
    trial's error record, with the exit code or signal, and is replaced; a Dask worker lost
    mid-trial gets the trial retried once (see :mod:`dualarm.trials.engine`).

    Raises:
        ConfigError: unknown backend, bad workers / address, dask missing (with the install
            hint), or ``out_dir`` in use by another run.
        OutputError: ``out_dir`` cannot be created or written (checked before any trial
            runs), or the disk filled up; the message names the path.
    """
    t0 = time.perf_counter()
    where = Backend(backend, workers, address)
    if not isinstance(sweep, Sweep):
        raise ConfigError(f"sweep must be a Sweep (Sweep.from_toml(path)), got {sweep!r}")
    trials = sweep.trials()
    with open_store(out_dir) as (store, n_stale):
        out = store.root
        atomic_write_bytes(
            out / "sweep.json", (json.dumps(sweep.to_dict(), indent=2) + "\n").encode()
        )
        ran = run_trials(
            store,
            trials,
            {sweep.scenario: sweep.base_scenario},
            where,
            TrialOptions(retry_failed=retry_failed),
            progress,
        )
        results = load_results(out, [t.trial_id for t in trials])
        table = summarize(results, sweep)
        summary_csv = out / "summary.csv"
        atomic_write_bytes(summary_csv, table.to_csv(index=False).encode())
        plots = plot_sweep(results, sweep, out / "plots")
    status = list(results["status"])
    failed = tuple(t for t, s in zip(results["trial_id"], status) if s == "error")
    return SweepSummary(
        out_dir=out,
        n_trials=ran.n_trials,
        n_ok=status.count("ok"),
        n_error=len(failed),
        n_skipped=ran.n_skipped,
        n_run=ran.n_run,
        n_retried=ran.n_retried,
        n_lost=ran.n_lost,
        n_stale_cleaned=n_stale,
        wall_time_s=time.perf_counter() - t0,
        summary_csv=summary_csv,
        plots=tuple(plots),
        failed=failed,
        table=table,
    )
