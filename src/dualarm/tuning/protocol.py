"""The fair-comparison protocol: every controller tuned with the same effort, then compared.

Every variant of :data:`PROTOCOL_VARIANTS` (the three composites and the four baselines of
the ablation) is tuned by :func:`dualarm.tuning.study.run_study` with the same sampler
(TPE), the same budget (:data:`PROTOCOL_TRIALS` finished trials, the first the shipped
gains), the same seeds (:data:`PROTOCOL_SEEDS` per scenario) on the same binding scenarios
(:data:`~dualarm.experiments.paper.SCENARIOS`), each over the same study seeds
(:data:`PROTOCOL_STUDY_SEEDS`). Per variant the best feasible objective of each study seed
gives a median and a spread; the gains shipped are those of the study whose best is the
median (not the luckiest), written into the robot's tuned file
(:mod:`dualarm.tuning.tuned_file`). Every study is named by its variant and study
seed (:func:`study_name`), so a rerun continues where a killed one stopped.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from dualarm.config.gains import TUNED_SUFFIX
from dualarm.experiments.ablation import ABLATION, RIGID_VARIANT
from dualarm.experiments.labels import (
    COMPUTED_TORQUE,
    FIXED_VARIANT,
    PAPER_VARIANT,
    PID,
    SLOTINE_LI,
    SMC_ALONE,
)
from dualarm.experiments.paper import SCENARIOS
from dualarm.tuning.record import (
    RECORD_COLUMNS,
    RECORD_SUFFIX,
    record_table,
    study_record,
    write_record,
)
from dualarm.tuning.study import DEFAULT_STORAGE, StudyResult, TuneSpec, run_study
from dualarm.tuning.tuned_file import default_tuned_file, project_commit, write_best_gains

__all__ = [
    "PROTOCOL_SEEDS",
    "PROTOCOL_STUDY_SEEDS",
    "PROTOCOL_TRIALS",
    "PROTOCOL_VARIANTS",
    "ProtocolResult",
    "protocol_record",
    "protocol_specs",
    "protocol_table",
    "run_protocol",
    "study_name",
]

PROTOCOL_TRIALS = 48
"""Finished trials per study (the first is the shipped gains)."""

PROTOCOL_SEEDS = 2
"""Runs per scenario in each trial (seeds 0 and 1)."""

PROTOCOL_STUDY_SEEDS = (0, 1, 2)
"""The sampler seeds every variant is tuned with (median and spread over them)."""

PROTOCOL_VARIANTS = (
    RIGID_VARIANT,
    PAPER_VARIANT,
    FIXED_VARIANT,
    SMC_ALONE,
    COMPUTED_TORQUE,
    SLOTINE_LI,
    PID,
)
"""The ablation's variants that are tuned: the three composites and the four baselines."""

_DEFAULT_TABLE = {RIGID_VARIANT, SMC_ALONE, COMPUTED_TORQUE, SLOTINE_LI, PID}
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
            spec = TuneSpec(
                controller,
                tuple(scenarios),
                trials,
                seeds,
                study_name(label, seed),
                storage=storage,
                overrides={**(overrides or {}), **fixed},
                model=model,
                sampler="tpe",
                sampler_seed=int(seed),
                jobs=jobs,
            )
            out.append((label, spec))
    return out


@dataclass
class ProtocolResult:
    """What the protocol produced.

    Attributes:
        studies: (variant label, study result), in the order run.
        shipped: variant label -> the study whose gains were written (None: none feasible).
        written: the tuned files written.
        record: every finished trial (:mod:`dualarm.tuning.record`).
        record_file: where the record was written (None: not written).
    """

    studies: list[tuple[str, StudyResult]]
    shipped: dict[str, str | None] = field(default_factory=dict)
    written: list[Path] = field(default_factory=list)
    record: pd.DataFrame = field(default_factory=lambda: pd.DataFrame(columns=RECORD_COLUMNS))
    record_file: Path | None = None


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
    record_out: str | os.PathLike[str] | None = None,
) -> ProtocolResult:
    """Run (or continue) every study of the protocol, then write the gains and the record.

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
        record_out: the record's CSV (default: beside the tuned file, ``<robot>-protocol.csv``),
            which ``dualarm reproduce`` shows when it ships.
    """
    specs = protocol_specs(
        storage, study_seeds, trials, seeds, scenarios, overrides, jobs or 1, variants
    )
    out = ProtocolResult([])
    for label, spec in specs:
        stage = None if progress is None else (lambda d, n, s=spec.study: progress(s, d, n))
        out.studies.append((label, run_study(spec, stage)))
    out.record = protocol_record(out, project_commit())
    # the shipped study of each variant by the record's own rule (its table's shipped_study)
    table = record_table(out.record)
    shipped = dict(zip(table["variant"], table["shipped_study"], strict=True)) if len(table) else {}
    by_study = {r.spec.study: r for _, r in out.studies}
    for label in variants:
        chosen = by_study.get(shipped.get(label, ""))
        out.shipped[label] = None if chosen is None else chosen.spec.study
        if chosen is not None:
            path = write_best_gains(chosen, gains_out, None if label in _DEFAULT_TABLE else label)
            if path is not None and path not in out.written:
                out.written.append(path)
    if specs:
        out.record_file = write_record(out.record, _record_path(specs[0][1], gains_out, record_out))
    return out


def _record_path(
    spec: TuneSpec,
    gains_out: str | os.PathLike[str] | None,
    record_out: str | os.PathLike[str] | None,
) -> Path:
    """``record_out``, else the tuned file's name with the record's suffix."""
    if record_out is not None:
        return Path(record_out)
    tuned = Path(gains_out) if gains_out is not None else default_tuned_file(spec)
    name = tuned.name.removesuffix(TUNED_SUFFIX).removesuffix(".toml")
    return tuned.with_name(name + RECORD_SUFFIX)


def protocol_record(result: ProtocolResult, commit: str = "unknown") -> pd.DataFrame:
    """The record (:data:`~dualarm.tuning.record.RECORD_COLUMNS`) of every study."""
    parts = [study_record(label, r.spec, commit) for label, r in result.studies]
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=RECORD_COLUMNS)


def protocol_table(result: ProtocolResult) -> pd.DataFrame:
    """:func:`~dualarm.tuning.record.record_table` of the protocol's record."""
    return record_table(protocol_record(result))
