"""``dualarm sweep``: a sweep file run with a progress bar, then its summary table."""

from __future__ import annotations

import math
import os
from typing import Annotated

import pandas as pd
import typer
from rich.console import Console

from dualarm.cli._output import (
    EXIT_TRIALS_FAILED,
    console,
    fail,
    num,
    print_rows,
    stage_bars,
)
from dualarm.errors import DualArmError
from dualarm.trials.engine import Backend, WithFailures
from dualarm.trials.store import TrialStore
from dualarm.trials.sweep import SweepSummary, run_sweep
from dualarm.trials.sweep_spec import Sweep

__all__ = ["failed_line", "summary_rows", "sweep", "sweep_main"]

_HEADERS = {
    "tracking_error_max_rad": "track err max [rad]",
    "accel_peak_ratio": "accel peak / a_max",
    "accel_limit_violations": "accel violations",
}


def summary_rows(sweep: Sweep, table: pd.DataFrame) -> tuple[list[str], list[list[str]]]:
    """The summary table's headers and cells: grid keys by their last part, mean +- std."""
    tails = [key.rsplit(".", 1)[-1] for key in sweep.grid]
    headers = ["controller"] + [t if tails.count(t) == 1 else k for k, t in zip(sweep.grid, tails)]
    headers.append("ok")
    shown = [m for m in _HEADERS if f"{m}_mean" in table.columns]
    headers += [_HEADERS[m] for m in shown]
    rows = []
    for _, row in table.iterrows():
        cells = [str(row["controller"]), *(num(row[k]) for k in sweep.grid)]
        cells.append(f"{row['n_ok']}/{row['n_trials']}")
        for metric in shown:
            mean, std = float(row[f"{metric}_mean"]), float(row[f"{metric}_std"])
            cells.append(
                "-"
                if math.isnan(mean)
                else num(mean) + ("" if math.isnan(std) else f" +- {num(std)}")
            )
        rows.append(cells)
    return headers, rows


def _print_summary(out: Console, sweep: Sweep, summary: SweepSummary) -> None:
    headers, rows = summary_rows(sweep, summary.table)
    print_rows(
        out, f"{sweep.name}: mean +- std over seeds", headers, rows, keys=1 + len(sweep.grid)
    )
    if summary.failed:
        out.print(f"[yellow]{summary.n_error} trial(s) failed:[/yellow]")
        store = TrialStore(summary.out_dir)
        for trial_id in summary.failed:
            rec = store.record(trial_id)
            message = (rec.error or "").splitlines()[0] if rec is not None else ""
            kind = rec.error_type if rec is not None else "?"
            out.print(f"  {trial_id}: {kind}: {message}", highlight=False, markup=False)
    plots = f" and {len(summary.plots)} plots in {summary.plots[0].parent}" if summary.plots else ""
    lost = f" ({summary.n_lost} by a worker's death)" if summary.n_lost else ""
    out.print(
        f"{summary.n_run} run, {summary.n_skipped} already finished, {summary.n_ok} ok, "
        f"{summary.n_error} failed{lost}, {summary.n_retried} retried in "
        f"{summary.wall_time_s:.1f} s; wrote {summary.summary_csv}" + plots,
        highlight=False,
        markup=False,
    )


def sweep_main(
    sweep_file: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    backend: Backend | None = None,
    retry_failed: bool = False,
    terminal: Console | None = None,
) -> SweepSummary:
    """Run a sweep file with a progress bar, then print its summary table and failures.

    Output that is not a terminal (a log file) gets plain progress lines instead of the bar:
    the start, every tenth of the trials, the end (:class:`~dualarm.cli._output.ProgressLines`).

    Raises:
        ConfigError: a bad sweep file or run option (see :func:`run_sweep`).
    """
    out = terminal or console()
    where = backend or Backend()
    sweep = Sweep.from_toml(sweep_file)
    n = len(sweep.trials())
    pool = where.address or (
        f"LocalCluster of {where.n_workers}" if where.kind == "dask" else f"{where.n_workers}"
    )
    pool += " workers" if where.address is None else ""
    out.print(
        f"sweep [bold]{sweep.name}[/bold]: {len(sweep.controllers)} controllers x "
        f"{n // (len(sweep.controllers) * len(sweep.seeds))} grid points x "
        f"{len(sweep.seeds)} seeds = {n} trials on {where.kind} ({pool}) -> {out_dir}",
        highlight=False,
    )
    with stage_bars(out, transient=False) as progress:

        def trials(done: int, total: int, failed: int | None) -> None:
            progress("trials", done, total, failed)

        summary = run_sweep(
            sweep,
            out_dir,
            backend=where.kind,
            workers=where.workers,
            address=where.address,
            retry_failed=retry_failed,
            progress=WithFailures(trials),
        )
    _print_summary(out, sweep, summary)
    return summary


def sweep(
    sweep_file: Annotated[
        str, typer.Argument(help="A sweep TOML file: controllers x grid x seeds.")
    ],
    out: Annotated[str, typer.Option(help="Output folder; a rerun into it resumes the sweep.")],
    backend: Annotated[str, typer.Option(help="local (a process pool) or dask.")] = "local",
    address: Annotated[
        str | None,
        typer.Option(help="Dask scheduler tcp://HOST:PORT (dask only); default: a LocalCluster."),
    ] = None,
    workers: Annotated[int | None, typer.Option(help="Worker processes (default: CPUs).")] = None,
    retry_failed: Annotated[
        bool, typer.Option("--retry-failed", help="Run again the trials that ended in an error.")
    ] = False,
) -> None:
    """Run a sweep (resumable), then print a summary table and write summary.csv and plots.

    Exit code 0 when every trial of the sweep is ok; 3 when the sweep ran to its end but
    some trials failed (this run's or earlier ones'; the summary is written all the same);
    2 on bad input or an output that cannot be written.
    """
    try:
        summary = sweep_main(sweep_file, out, Backend(backend, workers, address), retry_failed)
    except DualArmError as exc:
        fail(str(exc))
    if summary.n_error:
        console().print(failed_line(summary), highlight=False, markup=False)
        raise typer.Exit(code=EXIT_TRIALS_FAILED)


def failed_line(summary: SweepSummary) -> str:
    """The last line of a sweep with failed trials: how many, and what to do."""
    return (
        f"failed: {summary.n_error} of {summary.n_trials} trials ended in an error (listed "
        f"above; their records are in {TrialStore(summary.out_dir).trials_dir}); exit code "
        f"{EXIT_TRIALS_FAILED}. Fix the cause and run again with --retry-failed to rerun them"
    )
