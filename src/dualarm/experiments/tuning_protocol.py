"""The fair-comparison protocol: every controller tuned with the same effort, then compared.

Every variant of :data:`PROTOCOL_VARIANTS` (the three composites and the four baselines of
the ablation) is tuned by :func:`dualarm.experiments.tuning.run_study` with the same sampler
(TPE), the same budget (:data:`PROTOCOL_TRIALS` finished trials, the first the shipped
gains), the same seeds (:data:`PROTOCOL_SEEDS` per scenario) on the same binding scenarios
(:data:`~dualarm.experiments.paper.SCENARIOS`), each over the same study seeds
(:data:`PROTOCOL_STUDY_SEEDS`). Per variant the best feasible objective of each study seed
gives a median and a spread; the gains shipped are those of the study whose best is the
median (not the luckiest), written into the robot's tuned file
(:mod:`dualarm.experiments.tuned_gains`). Every study is named by its variant and study
seed (:func:`study_name`), so a rerun continues where a killed one stopped.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from dualarm.experiments.ablation import ABLATION, FIXED_VARIANT, PAPER_VARIANT, RIGID_VARIANT
from dualarm.experiments.paper import SCENARIOS, ExperimentOutput
from dualarm.experiments.tuned_gains import write_best_gains
from dualarm.experiments.tuning import (
    DEFAULT_STORAGE,
    StudyResult,
    TuneSpec,
    open_study,
    pareto_front,
    run_study,
)

__all__ = [
    "PROTOCOL_SEEDS",
    "PROTOCOL_STUDY_SEEDS",
    "PROTOCOL_TRIALS",
    "PROTOCOL_VARIANTS",
    "ProtocolResult",
    "TrialPoint",
    "pareto_figure",
    "protocol_specs",
    "protocol_table",
    "run_protocol",
    "study_name",
    "trial_points",
    "tuning_output",
]

PROTOCOL_TRIALS = 48
"""Finished trials per study (the first is the shipped gains)."""

PROTOCOL_SEEDS = 2
"""Runs per scenario in each trial (seeds 0 and 1)."""

PROTOCOL_STUDY_SEEDS = (0, 1, 2)
"""The sampler seeds every variant is tuned with (median and spread over them)."""

PROTOCOL_VARIANTS = (RIGID_VARIANT, PAPER_VARIANT, FIXED_VARIANT, "sliding mode alone",
                     "computed torque", "Slotine-Li", "PID")  # fmt: skip
"""The ablation's variants that are tuned: the three composites and the four baselines."""

_DEFAULT_TABLE = {RIGID_VARIANT, "sliding mode alone", "computed torque", "Slotine-Li", "PID"}
"""Variants whose gains are their controller's own table (the others: a variant table)."""


def study_name(label: str, study_seed: int) -> str:
    """``protocol-<variant slug>-s<seed>``, e.g. ``protocol-pid-s0``."""
    slug = re.sub(r"[^a-z0-9]+", "-", label.lower()).strip("-")
    return f"protocol-{slug}-s{study_seed}"


def protocol_specs(  # noqa: PLR0913 - the protocol's documented knobs
    storage: str = DEFAULT_STORAGE,
    study_seeds: Sequence[int] = PROTOCOL_STUDY_SEEDS,
    trials: int = PROTOCOL_TRIALS,
    seeds: int = PROTOCOL_SEEDS,
    scenarios: Sequence[str] = SCENARIOS,
    overrides: Mapping[str, Any] | None = None,
    jobs: int = 1,
    variants: Sequence[str] = PROTOCOL_VARIANTS,
) -> list[tuple[str, TuneSpec]]:
    """The protocol's studies as (variant label, spec), variant by variant, seed by seed.

    ``overrides`` (scenario overrides on every study) exist for tests on a cheap task; the
    protocol itself has none.
    """
    out = []
    for label in variants:
        controller, params, model = ABLATION[label]
        fixed = {f"controllers.{controller}.{k}": v for k, v in sorted(params.items())}
        for seed in study_seeds:
            spec = TuneSpec(controller, tuple(scenarios), trials, seeds, study_name(label, seed),
                            storage=storage, overrides={**(overrides or {}), **fixed},
                            model=model, sampler="tpe", sampler_seed=int(seed),
                            jobs=jobs)  # fmt: skip
            out.append((label, spec))
    return out


class TrialPoint(NamedTuple):
    """One finished trial of a study, as the Pareto figure shows it.

    Attributes:
        number: the trial's number.
        error_mean_rad: its objective, the mean tracking error [rad].
        peak_ratio: its largest executed ``|a| / a_max``.
        feasible: whether it met every constraint.
        stopped: a run stopped on a safety condition (its error covers the record until then).
    """

    number: int
    error_mean_rad: float
    peak_ratio: float
    feasible: bool
    stopped: bool = False


def trial_points(spec: TuneSpec) -> list[TrialPoint]:
    """The complete trials of a stored study (failed ones have no measurements)."""
    study = open_study(spec)
    out = []
    for t in study.get_trials(deepcopy=False):
        if "error_mean_rad" in t.user_attrs and t.state.name == "COMPLETE":
            stopped = any(r["safety_stop"] is not None for r in t.user_attrs["runs"])
            out.append(TrialPoint(t.number, float(t.user_attrs["error_mean_rad"]),
                                  float(t.user_attrs["peak_ratio"]),
                                  bool(t.user_attrs["feasible"]), stopped))  # fmt: skip
    return out


def _trial_seconds(spec: TuneSpec) -> float:
    """Wall time of every finished trial of a study, summed [s] (resumed runs included)."""
    total = 0.0
    for t in open_study(spec).get_trials(deepcopy=False):
        if t.datetime_start is not None and t.datetime_complete is not None:
            total += (t.datetime_complete - t.datetime_start).total_seconds()
    return total


@dataclass
class ProtocolResult:
    """What the protocol produced.

    Attributes:
        studies: (variant label, study result), in the order run.
        points: variant label -> the complete trials of all its studies.
        compute_s: variant label -> wall time of all its finished trials [s].
        shipped: variant label -> the study whose gains were written (None: none feasible).
        written: the tuned files written.
    """

    studies: list[tuple[str, StudyResult]]
    points: dict[str, list[TrialPoint]] = field(default_factory=dict)
    compute_s: dict[str, float] = field(default_factory=dict)
    shipped: dict[str, str | None] = field(default_factory=dict)
    written: list[Path] = field(default_factory=list)


def _median_study(results: Sequence[StudyResult]) -> StudyResult | None:
    """The study whose best feasible value is the median (lower median for an even count)."""
    ok = sorted((r for r in results if r.best_value is not None), key=lambda r: r.best_value or 0)
    return ok[(len(ok) - 1) // 2] if ok else None


def run_protocol(  # noqa: PLR0913 - the protocol's documented knobs
    storage: str = DEFAULT_STORAGE,
    study_seeds: Sequence[int] = PROTOCOL_STUDY_SEEDS,
    trials: int = PROTOCOL_TRIALS,
    seeds: int = PROTOCOL_SEEDS,
    jobs: int | None = None,
    gains_out: str | os.PathLike[str] | None = None,
    progress: Callable[[str, int, int], None] | None = None,
    overrides: Mapping[str, Any] | None = None,
    scenarios: Sequence[str] = SCENARIOS,
    variants: Sequence[str] = PROTOCOL_VARIANTS,
) -> ProtocolResult:
    """Run (or continue) every study of the protocol, then write the shipped gains.

    Args:
        storage: the studies' storage (one for all).
        study_seeds: sampler seeds per variant.
        trials: finished trials per study.
        seeds: runs per scenario in a trial.
        jobs: processes per study (default 1).
        gains_out: the tuned file to write (default: the robot's, in the package).
        progress: ``progress(study name, finished, trials)``.
        overrides: scenario overrides on every study (tests on a cheap task).
        scenarios: the scenarios (default: the binding ones).
        variants: the variants tuned (default: all of :data:`PROTOCOL_VARIANTS`).
    """
    specs = protocol_specs(storage, study_seeds, trials, seeds, scenarios, overrides, jobs or 1,
                           variants)  # fmt: skip
    out = ProtocolResult([])
    for label, spec in specs:
        stage = None if progress is None else (lambda d, n, s=spec.study: progress(s, d, n))
        out.studies.append((label, run_study(spec, stage)))
        out.points.setdefault(label, []).extend(trial_points(spec))
        out.compute_s[label] = out.compute_s.get(label, 0.0) + _trial_seconds(spec)
    for label in variants:
        chosen = _median_study([r for lab, r in out.studies if lab == label])
        out.shipped[label] = None if chosen is None else chosen.spec.study
        if chosen is not None:
            path = write_best_gains(chosen, gains_out,
                                    None if label in _DEFAULT_TABLE else label)  # fmt: skip
            if path is not None and path not in out.written:
                out.written.append(path)
    return out


def protocol_table(result: ProtocolResult) -> pd.DataFrame:
    """Per variant: studies, trials, feasible ones, the best error's median and spread."""
    rows = []
    labels = list(dict.fromkeys(label for label, _ in result.studies))
    for label in labels:
        runs = [r for lab, r in result.studies if lab == label]
        best = np.array([r.best_value for r in runs if r.best_value is not None], dtype=float)
        rows.append({
            "variant": label,
            "studies": len(runs),
            "trials": sum(r.n_finished for r in runs),
            "feasible": sum(r.n_feasible for r in runs),
            "failed": sum(r.n_failed for r in runs),
            "best_error_median_rad": float(np.median(best)) if best.size else np.nan,
            "best_error_min_rad": float(best.min()) if best.size else np.nan,
            "best_error_max_rad": float(best.max()) if best.size else np.nan,
            "compute_s": result.compute_s.get(label, np.nan),
            "shipped_study": result.shipped.get(label) or "none feasible",
        })  # fmt: skip
    return pd.DataFrame(rows)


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
                 ("infeasible", lambda p: not p.feasible and not p.stopped,
                  {"facecolors": "none", "edgecolors": colour}),
                 ("stopped", lambda p: p.stopped, {"color": colour, "marker": "x"}))  # fmt: skip
        for name, pick, style in kinds:
            chosen = [p for p in pts if pick(p)]
            if chosen:
                ax.scatter([p.peak_ratio for p in chosen], [p.error_mean_rad for p in chosen],
                           s=18, label=f"{label} ({name})", **style)  # fmt: skip
        ran = [p for p in pts if not p.stopped]
        front = pareto_front([(p.peak_ratio, p.error_mean_rad) for p in ran])
        if len(front) > 1:
            ax.plot([ran[i].peak_ratio for i in front], [ran[i].error_mean_rad for i in front],
                    color=colour, lw=1.0)  # fmt: skip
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


def tuning_output(result: ProtocolResult) -> ExperimentOutput:
    """The protocol as an experiment of the report: its table and the Pareto figure."""
    out = ExperimentOutput("Tuning")
    out.tables["tuning"] = protocol_table(result)
    out.figures["tuning_pareto"] = pareto_figure(result.points)
    total = sum(result.compute_s.values())
    out.summary["tuning_compute_s"] = total
    out.notes.append(
        f"Every variant tuned with TPE, {result.studies[0][1].spec.trials if result.studies else 0}"
        f" trials per study, the same seeds and scenarios; {len(result.studies)} studies took "
        f"{total:.0f} s of trial wall time. The gains used are the tuned ones (the study of "
        "the median best per variant)."
    )
    return out
