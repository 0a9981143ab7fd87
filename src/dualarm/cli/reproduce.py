"""``dualarm reproduce``: the paper's experiments, every table printed and written."""

from __future__ import annotations

from typing import Annotated

import pandas as pd
import typer
from rich.console import Console

from dualarm.cli._output import console, fail, print_frame, stage_bars
from dualarm.errors import DualArmError
from dualarm.experiments.reproduce import Reproduction, run_paper_experiments
from dualarm.report.outputs import write_reproduction

__all__ = ["header", "print_reproduction", "reproduce"]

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
    "samples_over_a_max": "n > a_max",
    "precision_pct": "precision [%]",
    "completed": "done",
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


def print_reproduction(out: Console, rep: Reproduction) -> None:
    """Every table of every experiment (one per scenario where it has several), and notes.

    A table too wide for the terminal is split by columns; its leading text columns (e.g.
    E5's controller and cell) are repeated in every part.
    """
    for exp in rep.experiments:
        for name, frame in exp.tables.items():
            if "scenario" in frame.columns:  # one table per scenario keeps it readable
                for scenario, part in frame.groupby("scenario", sort=False):
                    rest = part.drop(columns="scenario")
                    print_frame(out, f"{exp.name}: {name}, {scenario}", rest, header,
                                _keys(rest))  # fmt: skip
            else:
                print_frame(out, f"{exp.name}: {name}", frame, header, _keys(frame))
        for note in exp.notes:
            out.print(f"[yellow]{exp.name}:[/yellow] {note}", highlight=False)


def reproduce(
    quick: Annotated[
        bool,
        typer.Option(help="20 E4 trials instead of 200 and a reduced E5 grid (about 3-5 min)."),
    ] = False,
    out: Annotated[
        str, typer.Option(help="Output folder; a rerun into it runs only unfinished trials.")
    ] = "results/reproduce",
    jobs: Annotated[int | None, typer.Option(help="Worker processes (default: CPUs).")] = None,
    trials: Annotated[int | None, typer.Option(help="Number of E4 trials.")] = None,
    seed: Annotated[int, typer.Option(help="Seed of the runs and the E4 trials.")] = 0,
) -> None:
    """Run the paper's experiments E1-E4, the ablation and the E5 stress suite; print all."""
    terminal = console()
    try:
        with stage_bars(terminal) as progress:
            rep = run_paper_experiments(quick=quick, trials=trials, jobs=jobs, seed=seed,
                                        progress=progress, out_dir=out)  # fmt: skip
        paths = write_reproduction(rep, out)
    except DualArmError as exc:
        fail(str(exc))
        return
    print_reproduction(terminal, rep)
    for stage, ran in rep.trial_runs.items():
        terminal.print(f"{stage}: {ran.n_run} run, {ran.n_skipped} already finished",
                       highlight=False)  # fmt: skip
    terminal.print(f"wrote {paths['report.html']} and {len(paths) - 1} more files "
                   f"in {rep.wall_time_s:.0f} s", highlight=False)  # fmt: skip
