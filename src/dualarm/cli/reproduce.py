"""``dualarm reproduce``: the paper's experiments; a compact summary printed, everything written."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated

import pandas as pd
import typer
from rich.console import Console
from rich.markup import escape

from dualarm._io import output_dir
from dualarm.cli._output import console, fail, num, print_frame, print_rows, stage_bars
from dualarm.errors import DualArmError
from dualarm.experiments.scorecard import SCORECARD_NOTES
from dualarm.report.brief import brief_tables, scorecard_brief
from dualarm.report.outputs import write_reproduction
from dualarm.reproduce import Reproduction, run_paper_experiments
from dualarm.trials.engine import TrialRun, WithFailures
from dualarm.tuning.protocol import ProtocolResult, run_protocol

__all__ = ["header", "print_reproduction", "reproduce", "stage_lines"]

_SHORT = {
    "tracking_error_mean_rad": "e mean [rad]",
    "tracking_error_max_rad": "e max [rad]",
    "accel_limit_violations": "|a|>a_max",
    "accel_peak_ratio": "peak |a|/a_max",
    "lr_accel_mismatch_rms": "L/R accel",
    "internal_force_max_n": "squeeze [N]",
    "torque_saturation_fraction": "tau sat",
    "chattering_index": "chatter",
    "object_position_error_final_m": "box err [m]",
    "peak_abs_accel_rad_s2": "peak |a| [rad/s^2]",
    "peak_ratio": "peak |a|/a_max",
    "samples_over_a_max": "n > a_max",
    "cells_over_a_max": "cells > a_max",
    "worst_peak_ratio": "worst |a|/a_max",
    "precision_pct": "precision [%]",
    "completed": "done",
    "slip_max_mm": "slip [mm]",
    "box_dropped": "dropped",
    "squeeze_error_rms_over_setpoint": "sq RMS/set",
    "squeeze_peak_over_setpoint": "sq peak/set",
    "tracking_error_mean_rad_over_weld": "e mean/weld",
    "tracking_error_max_rad_over_weld": "e max/weld",
    "slip_over_1mm": "slip>1mm",
}
_UNITS = (("_pct", " [%]"), ("_rad_s2", " [rad/s^2]"), ("_rad", " [rad]"))


def header(column: str) -> str:
    """A reproduce table's column as a header: long metric names shortened, units kept."""
    name = _SHORT.get(column)
    if name is not None:
        return name
    name = column
    for word, short in (("left_", "L "), ("right_", "R "), ("upper", "up"), ("lower", "low")):
        name = name.replace(word, short)
    for suffix, unit in _UNITS:
        if name.endswith(suffix):
            return name[: -len(suffix)] + unit
    return name


def _keys(frame: pd.DataFrame) -> int:
    """How many leading text columns name a row (repeated in every part of a split table)."""
    n = 0
    for column in frame.columns:
        if pd.api.types.is_numeric_dtype(frame[column]):
            break
        n += 1
    return max(n, 1)


def print_reproduction(out: Console, rep: Reproduction, out_dir: str | Path | None = None) -> None:
    """The compact summary, in 80 columns: the scorecard, then one small table per experiment.

    The full tables, the notes and the figures are in the report and ``tables/*.csv`` of
    ``out_dir`` (named at the end when given).
    """
    if rep.scores:
        card = scorecard_brief(rep)
        left = [not c.startswith(("ours", "target", "paper")) for c in card.frame.columns]
        out.print(f"[bold]{escape(card.title)}[/bold]")
        print_rows(out, "", list(card.frame.columns), card.frame.values.tolist(), left)
        for note in SCORECARD_NOTES:
            out.print(note, highlight=False)
    for table in brief_tables(rep):
        out.print(f"[bold]{escape(table.title)}[/bold]")
        print_frame(out, "", table.frame, header, _keys(table.frame))
    if out_dir is not None:
        folder = Path(out_dir)
        out.print(
            f"Every table in full: {folder / 'tables'}/*.csv; with the figures and the "
            f"notes: {folder / 'report.html'}",
            highlight=False,
        )


def reproduce(
    quick: Annotated[
        bool,
        typer.Option(
            help="20 E4 trials instead of 200, a reduced E5 grid, the friction grasp on one "
            "scenario and no E4/E5 with it (about 3-5 min)."
        ),
    ] = False,
    out: Annotated[
        str, typer.Option(help="Output folder; a rerun into it runs only unfinished trials.")
    ] = "results/reproduce",
    jobs: Annotated[int | None, typer.Option(help="Worker processes (default: CPUs).")] = None,
    trials: Annotated[int | None, typer.Option(help="Number of E4 trials.")] = None,
    seed: Annotated[int, typer.Option(help="Seed of the runs and the E4 trials.")] = 0,
    retune: Annotated[
        bool,
        typer.Option(
            "--retune",
            help="First redo the fair-comparison tuning of every controller (hours; resumable) "
            "and write the tuned gains the runs then use.",
        ),
    ] = False,
    tune_storage: Annotated[
        str | None,
        typer.Option(help="--retune: the studies' storage (default: sqlite in --out)."),
    ] = None,
) -> None:
    """Run the paper's experiments E1-E4, the grasp section, the ablation and E5.

    Prints the scorecard and one small table per experiment; writes the report, figures,
    every table, the results and the metrics (with the scorecard) into ``--out``. The runs
    use the gains that ship (tuned where the robot's tuned file says so); ``--retune`` first
    tunes every controller with equal effort (docs/tuning.md) and ships the result.
    """
    terminal = console()
    try:
        output_dir(out, "folder of --out")  # before hours of runs
        with stage_bars(terminal) as progress:
            tuning: ProtocolResult | None = None
            if retune:
                Path(out).mkdir(parents=True, exist_ok=True)
                storage = tune_storage or f"sqlite:///{Path(out) / 'tuning.db'}"
                tuning = run_protocol(storage, jobs=jobs, progress=progress)
            rep = run_paper_experiments(
                quick=quick,
                trials=trials,
                jobs=jobs,
                seed=seed,
                progress=WithFailures(progress),
                out_dir=out,
                tuning=tuning,
            )
        paths = write_reproduction(rep, out)
    except DualArmError as exc:
        fail(str(exc))
        return
    print_reproduction(terminal, rep, out)
    for line in stage_lines(rep.trial_runs):
        terminal.print(line, highlight=False, markup=False)
    terminal.print(
        f"wrote {paths['report.html']} and {len(paths) - 1} more files in {num(rep.wall_time_s)} s",
        highlight=False,
    )


def stage_lines(trial_runs: Mapping[str, TrialRun]) -> list[str]:
    """One line per stage: its trials run, shared with earlier stages, resumed, failed.

    A trial shared with an earlier stage (the same trial id; the store ran it once) is named
    with that stage, e.g. ``grasp trials: 3 run, 2 shared with simulations, 0 failed, 0
    retried``; one finished by an earlier run into the same folder is resumed, e.g. ``E4
    trials: 0 run, 40 finished in an earlier run (resumed), 0 failed, 0 retried``.
    """
    lines = []
    earlier: list[tuple[str, TrialRun]] = []
    for stage, ran in trial_runs.items():
        parts = [f"{ran.n_run} run"]
        if ran.n_shared:
            parts.append(f"{ran.n_shared} shared with {_sharers(ran, earlier)}")
        if ran.n_resumed:
            parts.append(f"{ran.n_resumed} finished in an earlier run (resumed)")
        parts += [f"{ran.n_failed} failed", f"{ran.n_retried} retried"]
        lines.append(f"{stage}: {', '.join(parts)}")
        earlier.append((stage, ran))
    return lines


def _sharers(ran: TrialRun, earlier: Sequence[tuple[str, TrialRun]]) -> str:
    """The earlier stages that ran ``ran``'s shared trials: "simulations", or with counts."""
    counts: dict[str, int] = {}
    for trial_id in ran.shared_ids:
        stage = next((s for s, r in earlier if trial_id in r.ran_ids), "an earlier stage")
        counts[stage] = counts.get(stage, 0) + 1
    if len(counts) == 1:
        return next(iter(counts))
    order = {stage: k for k, (stage, _) in enumerate(earlier)}
    named = sorted(counts.items(), key=lambda kv: order.get(kv[0], len(order)))
    return "earlier stages (" + ", ".join(f"{s} {n}" for s, n in named) + ")"
