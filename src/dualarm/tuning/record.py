"""The fair-comparison protocol's record: every trial of every study, its table and its figure.

The protocol (:mod:`dualarm.tuning.protocol`) takes hours; its studies live in an
Optuna storage the package does not ship. What the report needs of them is small: per trial
its variant, study, objective, peak ``|a| / a_max``, executed violations, feasibility and
whether a safety condition stopped it. That is the *record*, one row per finished trial
(:data:`RECORD_COLUMNS`), written as CSV beside the robot's tuned gains
(``<robot>-protocol.csv``, :func:`default_record_file`) when the protocol runs, and read back
by ``dualarm reproduce``, which shows the protocol's table and Pareto figure from it without
rerunning anything. The table (:func:`record_table`) and the figure (:func:`pareto_figure`)
are computed from the record alone, so the shipped record and a fresh ``--retune`` give the
same section.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from dualarm._io import atomic_write_bytes
from dualarm.config.gains import GAINS_DIR
from dualarm.errors import ConfigError
from dualarm.experiments.paper import ExperimentOutput
from dualarm.tuning.storage import INTERRUPTED
from dualarm.tuning.study import TuneSpec, open_study, pareto_front

__all__ = [
    "RECORD_COLUMNS",
    "RECORD_SUFFIX",
    "TrialPoint",
    "default_record_file",
    "pareto_figure",
    "read_record",
    "record_points",
    "record_table",
    "study_record",
    "trial_points",
    "tuning_output",
    "write_record",
]

RECORD_SUFFIX = "-protocol.csv"
"""The record's file name after the robot's name, beside its gains."""

RECORD_COLUMNS = (
    "variant",
    "study",
    "study_seed",
    "number",
    "state",
    "error_mean_rad",
    "peak_ratio",
    "violations",
    "feasible",
    "stopped",
    "trial_s",
    "commit",
    "params",
)
"""One row per finished trial: ``state`` COMPLETE or FAIL (a failed trial has no measures);
``violations`` its executed joint-samples over a_max summed over its runs; ``stopped`` a run
of it ended on a safety condition; ``trial_s`` its wall time [s]; ``commit`` the project's
commit that ran the protocol; ``params`` the trial's searched parameters as JSON (with the
study's fixed ones, :func:`~dualarm.tuning.protocol.protocol_specs`, they rerun
it)."""


class TrialPoint(NamedTuple):
    """One complete trial of a study, as the Pareto figure shows it.

    Attributes:
        number: the trial's number.
        error_mean_rad: its objective, the mean tracking error [rad].
        peak_ratio: its largest executed ``|a| / a_max``.
        feasible: whether it met every constraint.
        stopped: a run stopped on a safety condition (its error covers the record until then).
        violations: its executed joint-samples over a_max, summed over its runs.
    """

    number: int
    error_mean_rad: float
    peak_ratio: float
    feasible: bool
    stopped: bool = False
    violations: float = math.nan


def default_record_file(robot: str, folder: Path = GAINS_DIR) -> Path:
    """Where the robot's protocol record ships: ``<folder>/<robot>-protocol.csv``."""
    return folder / f"{robot}{RECORD_SUFFIX}"


def _trial_row(label: str, spec: TuneSpec, trial: Any, commit: str) -> dict[str, Any] | None:
    attrs = trial.user_attrs
    state = trial.state.name
    if state not in ("COMPLETE", "FAIL") or attrs.get(INTERRUPTED):
        return None  # running, or queued again after a killed run: not finished
    seconds = math.nan
    if trial.datetime_start is not None and trial.datetime_complete is not None:
        seconds = (trial.datetime_complete - trial.datetime_start).total_seconds()
    measured = state == "COMPLETE" and "error_mean_rad" in attrs
    constraints = attrs.get("constraints", [])
    return {
        "variant": label,
        "study": spec.study,
        "study_seed": int(spec.sampler_seed),
        "number": int(trial.number),
        "state": "COMPLETE" if measured else "FAIL",  # a complete trial without measures failed
        "error_mean_rad": float(attrs["error_mean_rad"]) if measured else math.nan,
        "peak_ratio": float(attrs["peak_ratio"]) if measured else math.nan,
        "violations": float(constraints[0]) if measured and constraints else math.nan,
        "feasible": bool(attrs.get("feasible", False)) if measured else False,
        "stopped": measured and any(r["safety_stop"] is not None for r in attrs["runs"]),
        "trial_s": seconds,
        "commit": commit,
        "params": json.dumps(dict(sorted(trial.params.items()))),
    }


def study_record(label: str, spec: TuneSpec, commit: str = "unknown") -> pd.DataFrame:
    """The record rows of one stored study (variant ``label``), by trial number."""
    study = open_study(spec)
    rows = [_trial_row(label, spec, t, commit) for t in study.get_trials(deepcopy=False)]
    return pd.DataFrame([r for r in rows if r is not None], columns=list(RECORD_COLUMNS))


def trial_points(spec: TuneSpec) -> list[TrialPoint]:
    """The complete trials of a stored study (failed ones have no measurements)."""
    return record_points(study_record(spec.study, spec)).get(spec.study, [])


def record_points(record: pd.DataFrame) -> dict[str, list[TrialPoint]]:
    """Variant label -> its complete trials, in the record's order."""
    out: dict[str, list[TrialPoint]] = {}
    for row in record.itertuples(index=False):
        out.setdefault(str(row.variant), [])
        if row.state == "COMPLETE":
            out[str(row.variant)].append(
                TrialPoint(
                    int(row.number),
                    float(row.error_mean_rad),
                    float(row.peak_ratio),
                    bool(row.feasible),
                    bool(row.stopped),
                    float(row.violations),
                )
            )
    return out


def _median_best(bests: Mapping[str, float]) -> str | None:
    """The study whose best feasible value is the median (lower median for an even count).

    The protocol ships this study's gains (:func:`~dualarm.tuning.protocol.run_protocol`
    reads it from :func:`record_table`).
    """
    ranked = sorted(bests, key=lambda s: bests[s])
    return ranked[(len(ranked) - 1) // 2] if ranked else None


def record_table(record: pd.DataFrame) -> pd.DataFrame:
    """Per variant: studies, trials, how many ran to the end and were feasible, the best error.

    Columns: ``studies``, ``trials`` (finished), ``failed``, ``ran_to_end`` (complete, no run
    stopped), ``feasible``; the best feasible error per study as its median, min and max
    [rad]; among the trials that ran to the end, the ``fewest_violations`` and that trial's
    ``its_error_mean_rad`` and ``its_peak_ratio`` (how near the constraint the variant came:
    it is not a best, which is feasible by definition); the untuned start beside it, trial 0
    of the first study (the protocol enqueues the shipped gains first): ``start_violations``,
    ``start_error_mean_rad``, ``start_stopped``; ``compute_s`` (trial wall time) and
    ``shipped_study``, the study whose best is the median ("none feasible" without one).
    """
    rows = []
    for label, trials in record.groupby("variant", sort=False):
        complete = trials[trials["state"] == "COMPLETE"]
        ran = complete[~complete["stopped"].astype(bool)]
        feasible = complete[complete["feasible"].astype(bool)]
        bests = feasible.groupby("study")["error_mean_rad"].min().to_dict()
        best = np.array(sorted(bests.values()), dtype=float)
        closest = ran.sort_values(["violations", "error_mean_rad"]).head(1)
        start = complete[complete["number"] == 0].head(1)  # the shipped gains, trial 0
        rows.append(
            {
                "variant": label,
                "studies": trials["study"].nunique(),
                "trials": len(trials),
                "failed": int((trials["state"] == "FAIL").sum()),
                "ran_to_end": len(ran),
                "feasible": len(feasible),
                "best_error_median_rad": float(np.median(best)) if best.size else np.nan,
                "best_error_min_rad": float(best.min()) if best.size else np.nan,
                "best_error_max_rad": float(best.max()) if best.size else np.nan,
                "fewest_violations": (
                    float(closest["violations"].iloc[0]) if len(closest) else np.nan
                ),
                "its_error_mean_rad": (
                    float(closest["error_mean_rad"].iloc[0]) if len(closest) else np.nan
                ),
                "its_peak_ratio": float(closest["peak_ratio"].iloc[0]) if len(closest) else np.nan,
                "start_violations": float(start["violations"].iloc[0]) if len(start) else np.nan,
                "start_error_mean_rad": (
                    float(start["error_mean_rad"].iloc[0]) if len(start) else np.nan
                ),
                "start_stopped": bool(start["stopped"].iloc[0]) if len(start) else False,
                "compute_s": float(np.nansum(trials["trial_s"].to_numpy(dtype=float))),
                "shipped_study": _median_best(bests) or "none feasible",
            }
        )
    return pd.DataFrame(rows)


def write_record(record: pd.DataFrame, path: str | Path) -> Path:
    """Write the record as CSV (atomically); returns the path."""
    out = Path(path)
    atomic_write_bytes(out, record.to_csv(index=False).encode())
    return out


def read_record(path: str | Path) -> pd.DataFrame:
    """Read a record written by :func:`write_record`.

    Raises:
        ConfigError: the file is missing or lacks a column of :data:`RECORD_COLUMNS`.
    """
    src = Path(path)
    if not src.is_file():
        raise ConfigError(f"protocol record {src} does not exist")
    record = pd.read_csv(src)
    missing = [c for c in RECORD_COLUMNS if c not in record.columns]
    if missing:
        raise ConfigError(f"protocol record {src} lacks the columns {', '.join(missing)}")
    for column in ("feasible", "stopped"):
        record[column] = record[column].astype(bool)
    return record


def pareto_figure(points: Mapping[str, Sequence[TrialPoint]]) -> Figure:
    """Error against peak ``|a| / a_max`` of every trial, one colour per variant.

    Feasible trials are filled circles, infeasible ones that ran to the end hollow circles,
    trials a safety condition stopped crosses (their error covers the record until the stop,
    so it is not comparable); the line joins each variant's non-dominated trials among those
    that ran to the end; the dashed line is a_max.
    """
    fig = Figure(figsize=(8, 5.5))
    ax = fig.subplots()
    for k, (label, pts) in enumerate(points.items()):
        colour = f"C{k % 10}"
        kinds: tuple[tuple[str, Callable[[TrialPoint], bool], dict[str, Any]], ...] = (
            ("feasible", lambda p: p.feasible, {"color": colour}),
            (
                "infeasible",
                lambda p: not p.feasible and not p.stopped,
                {"facecolors": "none", "edgecolors": colour},
            ),
            ("stopped", lambda p: p.stopped, {"color": colour, "marker": "x"}),
        )
        for name, pick, style in kinds:
            chosen = [p for p in pts if pick(p)]
            if chosen:
                ax.scatter(
                    [p.peak_ratio for p in chosen],
                    [p.error_mean_rad for p in chosen],
                    s=18,
                    label=f"{label} ({name})",
                    **style,
                )
        ran = [p for p in pts if not p.stopped]
        front = pareto_front([(p.peak_ratio, p.error_mean_rad) for p in ran])
        if len(front) > 1:
            ax.plot(
                [ran[i].peak_ratio for i in front],
                [ran[i].error_mean_rad for i in front],
                color=colour,
                lw=1.0,
            )
    ax.axvline(1.0, color="tab:red", ls="--", lw=1.0, label="$a_{max}$")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("peak executed |a| / a_max")
    ax.set_ylabel("mean tracking error [rad]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("Tuning trials: error against peak acceleration")
    fig.tight_layout()
    return fig


_FEASIBILITY_COLUMNS = (
    "studies",
    "trials",
    "failed",
    "ran_to_end",
    "feasible",
    "best_error_median_rad",
    "best_error_min_rad",
    "best_error_max_rad",
    "shipped_study",
)
_NEAREST_COLUMNS = (
    "fewest_violations",
    "its_error_mean_rad",
    "its_peak_ratio",
    "start_violations",
    "start_error_mean_rad",
    "start_stopped",
    "compute_s",
)


def tuning_output(record: pd.DataFrame, source: str) -> ExperimentOutput:
    """The protocol as an experiment of the report: its tables, the Pareto figure, the compute.

    The tables are :func:`record_table` in two parts, both by variant: "tuning" (trials,
    feasibility, the best errors, the shipped study) and "tuning_nearest" (the nearest to
    feasible, the untuned start, the compute).

    ``source`` says where the record comes from (the shipped file, or the run just made).
    """
    out = ExperimentOutput("Tuning")
    table = record_table(record)
    # two tables of :func:`record_table`'s columns, so each fits the report's page
    out.tables["tuning"] = table[["variant", *_FEASIBILITY_COLUMNS]]
    out.tables["tuning_nearest"] = table[["variant", *_NEAREST_COLUMNS]]
    out.figures["tuning_pareto"] = pareto_figure(record_points(record))
    total = float(table["compute_s"].sum()) if len(table) else 0.0
    out.summary["tuning_compute_s"] = total
    studies = int(table["studies"].sum()) if len(table) else 0
    none = [
        str(v)
        for v, s in zip(table["variant"], table["shipped_study"], strict=True)
        if s == "none feasible"
    ]
    commits = sorted({str(c) for c in record["commit"]})
    out.notes.append(
        f"The fair-comparison protocol ({source}; commit {', '.join(commits) or 'unknown'}): "
        f"every variant tuned with TPE on the same budget, seeds and scenarios; {studies} "
        f"studies, {len(record)} trials, {total:.0f} s of trial wall time."
    )
    if none:
        out.notes.append(
            "No feasible trial (0 executed violations over every scenario and seed, no safety "
            f"stop) for: {', '.join(none)}. Those variants run their hand-set gains; "
            "'fewest_violations' is how near the constraint their trials came."
        )
    return out
