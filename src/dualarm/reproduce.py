"""``dualarm reproduce``: every experiment on the trial engine, the report, the scorecard.

Each experiment of :data:`dualarm.experiments.registry.EXPERIMENTS` that the settings include
(the quick run leaves out E4 and E5 with the friction grasp and the reaching laws) runs its
trials through the trial engine (:mod:`dualarm.trials.engine`) into the trial store of the
output folder (``out_dir/trials/``), in the registry's order; a trial two experiments share
runs once, and a rerun into the same folder runs only what is not finished yet, like a sweep.
Each then gives its outputs, the values its targets read and its rows of ``results.parquet``.
The tuning sections follow (the gains every run used, and the fair-comparison protocol's
record), and the scorecard (:mod:`dualarm.experiments.scorecard`) judges every experiment's
targets on the measured values.
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from dualarm.errors import ConfigError
from dualarm.experiments.ablation import BindingRuns
from dualarm.experiments.base import Context, Experiment, Settings
from dualarm.experiments.grasp import GraspRuns
from dualarm.experiments.paper import SCENARIOS, ExperimentOutput
from dualarm.experiments.randomised_handling import E4_SCENARIO, TrialOutcome
from dualarm.experiments.registry import EXPERIMENTS
from dualarm.experiments.scorecard import Score, scorecard
from dualarm.experiments.stress import E5_SCENARIO, StressOutcome
from dualarm.trials.engine import Backend, TrialRun, WithFailures, open_store
from dualarm.tuning.protocol import ProtocolResult
from dualarm.tuning.record import default_record_file, read_record, tuning_output
from dualarm.tuning.tuned_file import gains_output

__all__ = ["STAGES", "Reproduction", "run_paper_experiments", "tuning_section_of"]

STAGES = tuple(e.stage for e in EXPERIMENTS)
"""The stages :func:`run_paper_experiments` reports progress of, in order: each experiment's
(the quick run leaves some out)."""

_BINDING = ("E1", "E2", "E3", "Ablation")  # the experiments on the binding runs


def _deep_merge(into: dict[str, Any], more: Mapping[str, Any]) -> None:
    """Merge the nested ``more`` into ``into`` (tables key by key)."""
    for key, value in more.items():
        if isinstance(value, Mapping) and isinstance(into.get(key), dict):
            _deep_merge(into[key], value)
        else:
            into[key] = dict(value) if isinstance(value, Mapping) else value


@dataclass
class Reproduction:
    """Everything ``dualarm reproduce`` produced.

    Attributes:
        experiments: every report section, in order: each experiment's outputs, then the
            gains and (when there is a record) the tuning protocol's.
        results: experiment name -> what its run read back (its :meth:`Experiment.run`).
        config: the run's parameters.
        wall_time_s: wall time of the whole call [s].
        trial_runs: stage -> what the engine ran of it, and what it did not run again: the
            trials an earlier stage of this call ran (shared: the same trial id) and those an
            earlier run into ``out_dir`` finished (resumed).
        scores: the scorecard: every experiment's targets judged on these results.
        rows: every experiment's rows of ``results.parquet``.
    """

    experiments: list[ExperimentOutput]
    results: dict[str, Any]
    config: dict[str, Any]
    wall_time_s: float = 0.0
    trial_runs: dict[str, TrialRun] = field(default_factory=dict)
    scores: list[Score] = field(default_factory=list)
    rows: list[dict[str, Any]] = field(default_factory=list)

    @property
    def runs(self) -> BindingRuns:
        """(variant label, scenario) -> the run's result: E1-E3's and the ablation's."""
        out: BindingRuns = {}
        for name in _BINDING:
            out.update(self.results.get(name, {}))
        return out

    @property
    def outcomes(self) -> list[TrialOutcome]:
        """E4's outcomes, trial by trial."""
        return list(self.results.get("E4", []))

    @property
    def stress(self) -> list[StressOutcome]:
        """E5's outcomes, variant by variant and cell by cell."""
        return list(self.results.get("E5", []))

    @property
    def grasp(self) -> GraspRuns | None:
        """The grasp section's runs (None: not run)."""
        found: GraspRuns | None = self.results.get("Grasp")
        return found

    @property
    def friction_outcomes(self) -> list[TrialOutcome]:
        """E4's outcomes with the friction grasp (full run)."""
        return list(self.results.get("E4 friction", []))

    @property
    def friction_stress(self) -> list[StressOutcome]:
        """E5's outcomes with the friction grasp (full run)."""
        return list(self.results.get("E5 friction", []))

    def results_frame(self) -> pd.DataFrame:
        """One row per simulation run, trial outcome and stress cell (for results.parquet).

        The runs of E1-E3 and the ablation are experiment "E1-E3+ablation"; an E4 row's
        ``correct`` is at the scenario's ``[success]`` tolerance, ``correct_strict`` at
        :data:`~dualarm.experiments.randomised_handling.STRICT_TOLERANCE` too (with the
        friction grasp, "E4 friction", both also need the box held). The grasp section's runs
        are experiment "Grasp" (variant: the arm), E5's friction cells "E5 friction".
        """
        return pd.DataFrame(self.rows)


@contextmanager
def _folder(out_dir: str | os.PathLike[str] | None) -> Iterator[Path]:
    if out_dir is not None:
        yield Path(out_dir)
        return
    with tempfile.TemporaryDirectory(prefix="dualarm-reproduce-") as tmp:
        yield Path(tmp)


def _stage_progress(progress: Callable[..., None] | None, name: str) -> Callable[..., None] | None:
    """The reproduction's ``progress(stage, done, total[, failed])`` for one stage."""
    if isinstance(progress, WithFailures):
        report = progress.report
        return WithFailures(lambda d, n, f: report(name, d, n, f))
    return None if progress is None else (lambda d, n: progress(name, d, n))


def _settings(quick: bool, trials: int | None, jobs: int | None, seed: int) -> tuple[Settings, int]:
    n_trials = trials if trials is not None else (20 if quick else 200)
    jobs = jobs or os.cpu_count() or 1
    if jobs < 1:
        raise ConfigError(f"jobs must be >= 1, got {jobs}")
    if n_trials < 1:
        raise ConfigError(f"trials must be >= 1, got {n_trials}")
    return Settings(quick=quick, trials=n_trials, seed=seed), jobs


def run_paper_experiments(  # noqa: PLR0913 - the documented keywords of ``dualarm reproduce``
    quick: bool = False,
    trials: int | None = None,
    jobs: int | None = None,
    seed: int = 0,
    progress: Callable[..., None] | None = None,
    out_dir: str | os.PathLike[str] | None = None,
    tuning: ProtocolResult | None = None,
    experiments: tuple[Experiment, ...] = EXPERIMENTS,
) -> Reproduction:
    """Run every experiment on the trial engine and judge the scorecard.

    Args:
        quick: 20 E4 trials instead of 200, E5's reduced grid (one vibration cell of 9), the
            grasp section on paper-fast-vibration at seed ``seed`` only, no E4 or E5 with the
            friction grasp and no reaching-law comparison (the quick run's time budget).
        trials: override the number of E4 trials.
        jobs: worker processes (default: the number of CPUs).
        seed: seeds the plants' mass factors and noise, and the E4 trial generator.
        progress: called as progress(stage, done, total), stage one of :data:`STAGES`; a
            :class:`~dualarm.trials.engine.WithFailures` is called as
            ``report(stage, done, total, failed)``.
        out_dir: the folder whose trial store keeps every run (``out_dir/trials``); a rerun
            into it runs only the unfinished ones. None: a temporary folder.
        tuning: the fair-comparison protocol just run (``--retune``): its table and Pareto
            figure join the report. Without it, the protocol's shipped record
            (``<robot>-protocol.csv`` beside the gains) gives them, when one ships. The gains
            every run uses are stated either way.
        experiments: the experiments to run, in order (default: the registry's).

    Raises:
        ConfigError: bad jobs or trials; ``out_dir`` in use by another run.
    """
    start = time.perf_counter()
    settings, jobs = _settings(quick, trials, jobs, seed)
    backend = Backend("local", workers=jobs)
    included = [e for e in experiments if e.included(settings)]
    results: dict[str, Any] = {}
    ran: dict[str, TrialRun] = {}
    with _folder(out_dir) as folder, open_store(folder) as (store, _):
        for exp in included:
            ctx = Context(store, backend, settings, _stage_progress(progress, exp.stage))
            results[exp.name], ran[exp.stage] = exp.run(ctx)
    sections: list[ExperimentOutput] = []
    measured: dict[str, Any] = {}
    rows: list[dict[str, Any]] = []
    config: dict[str, Any] = {"quick": quick, "jobs": jobs, "seed": seed}
    for exp in included:
        outputs = exp.outputs(results[exp.name], settings)
        sections += outputs
        _deep_merge(measured, exp.measured(results[exp.name], outputs))
        rows += exp.rows(results[exp.name], settings)
        config.update(exp.config(settings))
    sections.append(gains_output())
    tuning_section = tuning_section_of(tuning, default_record_file("sda10"))
    if tuning_section is not None:
        sections.append(tuning_section)
    config["scenarios"] = list(dict.fromkeys([*SCENARIOS, E4_SCENARIO, E5_SCENARIO]))
    config["experiments"] = [e.name for e in included]
    scores = scorecard(measured, [t for e in included for t in e.targets])
    elapsed = time.perf_counter() - start
    return Reproduction(sections, results, config, elapsed, ran, scores, rows)


def tuning_section_of(tuning: ProtocolResult | None, shipped: Path) -> ExperimentOutput | None:
    """The protocol's section: the run just made, else the ``shipped`` record, else none."""
    if tuning is not None:
        record = tuning.record_file
        where = "run with --retune" + (f", record {record.name}" if record is not None else "")
        return tuning_output(tuning.record, where)
    if not shipped.is_file():
        return None
    return tuning_output(read_record(shipped), f"the shipped record {shipped.name}")
