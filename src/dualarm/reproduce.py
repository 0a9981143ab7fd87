"""``dualarm reproduce``: every simulation of E1-E5 and the ablation, then every experiment.

All runs go through the trial engine (:mod:`dualarm.trials.engine`) into the trial store
of the output folder (``out_dir/trials/``): the runs of E1-E3 and the ablation on the binding
:data:`~dualarm.experiments.paper.SCENARIOS` with their time series (the figures are drawn
from them), the E4 trials and the E5 stress cells with their metrics only. A rerun into the
same folder runs only what is not finished yet, like a sweep. The scorecard
(:mod:`dualarm.experiments.scorecard`) judges :data:`~dualarm.experiments.paper.TARGETS` on
the results. The grasp section (:mod:`dualarm.experiments.grasp`) runs E1-E3's binding
scenarios with the friction grasp, with their time series: ``paper-fast-vibration`` at seed
``seed`` in the quick run, both scenarios at ``seed`` and ``seed + 1`` in the full run. The
full run (not ``quick``) also runs E4 and E5 with the friction grasp (for ours with and
without the internal-force layer and PID) and compares the reaching laws
(:mod:`dualarm.experiments.reaching`), metrics only, seeds ``seed`` and ``seed + 1``.
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from dualarm.errors import ConfigError
from dualarm.experiments.ablation import COMPOSITE_VARIANTS, ablation, ablation_trials
from dualarm.experiments.grasp import GraspRuns, run_grasp
from dualarm.experiments.grasp_section import experiment_grasp
from dualarm.experiments.paper import NOMINAL, SCENARIOS, VIBRATION, ExperimentOutput
from dualarm.experiments.randomised_handling import (
    E4_FRICTION_CONTROLLERS,
    E4_SCENARIO,
    E4_TIMING,
    TrialOutcome,
    experiment_e4,
    experiment_e4_friction,
    run_e4,
)
from dualarm.experiments.reaching import reaching_comparison, run_reaching
from dualarm.experiments.scorecard import Score, measured_values, scorecard
from dualarm.experiments.stress import (
    E5_FRICTION_VARIANTS,
    E5_SCENARIO,
    StressOutcome,
    experiment_e5,
    run_e5,
)
from dualarm.experiments.tracking import experiment_e1, experiment_e2, experiment_e3
from dualarm.scenario import load_scenario
from dualarm.sim.result import SimResult
from dualarm.trials.engine import (
    Backend,
    TrialOptions,
    TrialRun,
    WithFailures,
    open_store,
    run_trials,
)
from dualarm.trials.store import TrialStore
from dualarm.tuning.protocol import ProtocolResult
from dualarm.tuning.record import default_record_file, read_record, tuning_output
from dualarm.tuning.tuned_file import gains_output

__all__ = ["STAGES", "Reproduction", "run_paper_experiments", "tuning_section_of"]

STAGES = ("simulations", "grasp trials", "E4 trials", "E5 trials", "E4 friction trials",
          "E5 friction trials", "reaching-law trials")  # fmt: skip
"""The stages :func:`run_paper_experiments` reports progress of, in order (the last three in
the full run only)."""

WALL_CLOCK = ("control_compute_us_p50", "control_compute_us_p99")


@dataclass
class Reproduction:
    """Everything ``dualarm reproduce`` produced.

    Attributes:
        experiments: E1, E2, E3, E4, the ablation, E5 and (full run) the reaching laws.
        runs: (variant label, scenario) -> the run's result (E1-E3 and the ablation).
        outcomes: the E4 outcomes, trial by trial.
        config: the run's parameters.
        wall_time_s: wall time of the whole call [s].
        trial_runs: stage -> what the engine ran of it, and what it did not run again: the
            trials an earlier stage of this call ran (shared: the same trial id) and those an
            earlier run into ``out_dir`` finished (resumed).
        stress: the E5 outcomes, variant by variant and cell by cell.
        scores: the scorecard: every target of
            :data:`~dualarm.experiments.paper.TARGETS` judged on these results.
        grasp: the grasp section's runs (None: not run).
        friction_outcomes: the E4 outcomes with the friction grasp (full run).
        friction_stress: the E5 outcomes with the friction grasp (full run).
    """

    experiments: list[ExperimentOutput]
    runs: dict[tuple[str, str], SimResult]
    outcomes: list[TrialOutcome]
    config: dict[str, Any]
    wall_time_s: float = 0.0
    trial_runs: dict[str, TrialRun] = field(default_factory=dict)
    stress: list[StressOutcome] = field(default_factory=list)
    scores: list[Score] = field(default_factory=list)
    grasp: GraspRuns | None = None
    friction_outcomes: list[TrialOutcome] = field(default_factory=list)
    friction_stress: list[StressOutcome] = field(default_factory=list)

    def results_frame(self) -> pd.DataFrame:
        """One row per simulation run, E4 trial outcome and E5 cell (for results.parquet).

        An E4 row's ``correct`` is at the scenario's ``[success]`` tolerance,
        ``correct_strict`` at
        :data:`~dualarm.experiments.randomised_handling.STRICT_TOLERANCE` too (with the
        friction grasp, "E4 friction", both also need the box held). The grasp section's
        runs are experiment "Grasp" (variant: the arm), E5's friction cells "E5 friction".
        """
        rows = []
        for (label, scenario), res in self.runs.items():
            metrics = {k: v for k, v in res.metrics.items() if k not in WALL_CLOCK}
            rows.append({"experiment": "E1-E3+ablation", "variant": label, "scenario": scenario,
                         "controller": res.controller, "seed": res.seed, "trial": -1,
                         **metrics})  # fmt: skip
        for g in self.grasp.outcomes if self.grasp is not None else ():
            arm, scenario, seed = g.key
            row = {"experiment": "Grasp", "variant": arm, "scenario": scenario, "seed": seed,
                   "trial": -1, "error": g.error}  # fmt: skip
            if g.result is not None:
                row["controller"] = g.result.controller
                row.update({k: v for k, v in g.result.metrics.items() if k not in WALL_CLOCK})
            rows.append(row)
        for o in [*self.outcomes, *self.friction_outcomes]:
            experiment = "E4" if o.grasp == "weld" else "E4 friction"
            rows.append({"experiment": experiment, "variant": o.controller,
                         "scenario": E4_SCENARIO,
                         "controller": o.controller, "seed": -1, "trial": o.trial,
                         "placed": o.placed, "correct": o.correct,
                         "correct_strict": o.correct_strict,
                         "object_position_error_final_m": o.position_error_m,
                         "object_orientation_error_final_deg": o.orientation_error_deg,
                         "stop_reason": o.stop_reason,
                         "box_mass_kg": o.params["box_mass_kg"],
                         "vibration": o.params["vibration"], "slip_max_mm": o.slip_mm,
                         "box_dropped": float(o.dropped)})  # fmt: skip
        stress = [("E5", c) for c in self.stress]
        stress += [("E5 friction", c) for c in self.friction_stress]
        for name, c in stress:
            rows.append({"experiment": name, "variant": c.variant, "scenario": E5_SCENARIO,
                         "controller": c.controller, "seed": self.config.get("seed", -1),
                         "trial": -1, "cell": c.cell, "completed": c.completed,
                         "accel_limit_violations": c.violations,
                         "accel_peak_ratio": c.peak_ratio,
                         "tracking_error_mean_rad": c.error_mean_rad,
                         "tracking_error_max_rad": c.error_max_rad,
                         "stop_reason": c.stop_reason, "slip_max_mm": c.slip_mm,
                         "box_dropped": c.dropped})  # fmt: skip
        return pd.DataFrame(rows)


@contextmanager
def _folder(out_dir: str | os.PathLike[str] | None) -> Iterator[Path]:
    if out_dir is not None:
        yield Path(out_dir)
        return
    with tempfile.TemporaryDirectory(prefix="dualarm-reproduce-") as tmp:
        yield Path(tmp)


def _run_simulations(
    store: TrialStore, seed: int, backend: Backend, progress: Callable[[int, int], None] | None
) -> tuple[dict[tuple[str, str], SimResult], TrialRun]:
    """The runs of E1-E3 and the ablation (any failure ends the reproduction)."""
    scenarios = {name: load_scenario(name) for name in SCENARIOS}
    pairs = ablation_trials(seed, scenarios)
    ran = run_trials(store, [t for _, t in pairs], scenarios, backend,
                     TrialOptions(errors=()), progress)  # fmt: skip
    runs = {}
    for key, trial in pairs:
        rec = store.record(trial.trial_id)
        if rec is None or rec.status != "ok":
            raise ConfigError(
                f"run {key[0]!r} on {key[1]} ({trial.trial_id}) has no result in "
                f"{str(store.root)!r}: {rec.error_type if rec else 'unfinished'}; remove its "
                "trial folder and run again"
            )
        runs[key] = SimResult.read(store.path(trial.trial_id))
    return runs, ran


def run_paper_experiments(
    quick: bool = False,
    trials: int | None = None,
    jobs: int | None = None,
    seed: int = 0,
    progress: Callable[[str, int, int], None] | None = None,
    out_dir: str | os.PathLike[str] | None = None,
    tuning: ProtocolResult | None = None,
) -> Reproduction:
    """Run E1-E5 and the ablation on the trial engine.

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

    Raises:
        ConfigError: bad jobs or trials; ``out_dir`` in use by another run.
    """
    start = time.perf_counter()
    n_trials = trials if trials is not None else (20 if quick else 200)
    jobs = jobs or os.cpu_count() or 1
    if jobs < 1:
        raise ConfigError(f"jobs must be >= 1, got {jobs}")
    if n_trials < 1:
        raise ConfigError(f"trials must be >= 1, got {n_trials}")
    backend = Backend("local", workers=jobs)

    def stage(name: str) -> Callable[[int, int], None] | None:
        if isinstance(progress, WithFailures):
            report = progress.report
            return WithFailures(lambda d, n, f: report(name, d, n, f))
        return None if progress is None else (lambda d, n: progress(name, d, n))

    # the quick run's budget: the scorecard's scenario only, one seed (a friction run costs
    # 3-10 weld runs); the full run: both binding scenarios, two seeds
    grasp_seeds = (seed,) if quick else (seed, seed + 1)
    grasp_scenarios = (VIBRATION,) if quick else SCENARIOS
    ran: dict[str, TrialRun] = {}
    friction_e4: list[TrialOutcome] = []
    friction_e5: list[StressOutcome] = []
    with _folder(out_dir) as folder, open_store(folder) as (store, _):
        runs, ran[STAGES[0]] = _run_simulations(store, seed, backend, stage(STAGES[0]))
        grasp, ran[STAGES[1]] = run_grasp(store, grasp_seeds, backend, stage(STAGES[1]),
                                          scenarios=grasp_scenarios)  # fmt: skip
        outcomes, ran[STAGES[2]] = run_e4(store, n_trials, seed, backend, stage(STAGES[2]))
        stress, ran[STAGES[3]] = run_e5(store, quick, seed, backend, stage(STAGES[3]))
        reaching = None
        if not quick:  # the quick run's time budget has no room for these
            friction_e4, ran[STAGES[4]] = run_e4(store, n_trials, seed, backend,
                                                 stage(STAGES[4]), E4_FRICTION_CONTROLLERS,
                                                 grasp="friction")  # fmt: skip
            friction_e5, ran[STAGES[5]] = run_e5(store, False, seed, backend, stage(STAGES[5]),
                                                 E5_FRICTION_VARIANTS,
                                                 grasp="friction")  # fmt: skip
            reaching, ran[STAGES[6]] = run_reaching(store, (seed, seed + 1), backend,
                                                    stage(STAGES[6]))  # fmt: skip
    e4 = experiment_e4(outcomes)
    grasp_out = experiment_grasp(grasp.outcomes, grasp.weld, seed)
    composites = {s: {v: runs[(v, s)] for v in COMPOSITE_VARIANTS} for s in SCENARIOS}
    experiments = [
        experiment_e1(runs[("PID", NOMINAL)], composites[NOMINAL]),
        experiment_e2(composites[NOMINAL]),
        experiment_e3(runs[("PID", VIBRATION)], composites[VIBRATION]),
        grasp_out,
        e4,
        *([experiment_e4_friction(friction_e4)] if friction_e4 else []),
        ablation(runs),
        experiment_e5(stress),
        *([experiment_e5(friction_e5, grasp="friction")] if friction_e5 else []),
        gains_output(),
    ]
    if reaching is not None:
        experiments.append(reaching_comparison(reaching))
    tuning_section = tuning_section_of(tuning, default_record_file("sda10"))
    if tuning_section is not None:
        experiments.append(tuning_section)
    scenarios = list(dict.fromkeys([*SCENARIOS, E4_SCENARIO, E5_SCENARIO]))
    config = {"quick": quick, "trials": n_trials, "jobs": jobs, "seed": seed,
              "scenarios": scenarios, "e4_timing": E4_TIMING,
              "e5_grid": "quick" if quick else "full",
              "grasp_seeds": list(grasp_seeds), "grasp_scenarios": list(grasp_scenarios),
              "friction_e4_e5": not quick,
              "reaching_seeds": [] if quick else [seed, seed + 1]}  # fmt: skip
    scores = scorecard(measured_values(runs, e4.summary, grasp_out.summary))
    return Reproduction(experiments, runs, outcomes, config, time.perf_counter() - start,
                        ran, stress, scores, grasp, friction_e4, friction_e5)  # fmt: skip


def tuning_section_of(tuning: ProtocolResult | None, shipped: Path) -> ExperimentOutput | None:
    """The protocol's section: the run just made, else the ``shipped`` record, else none."""
    if tuning is not None:
        where = "run with --retune" + (f", record {tuning.record_file.name}"
                                       if tuning.record_file is not None else "")  # fmt: skip
        return tuning_output(tuning.record, where)
    if not shipped.is_file():
        return None
    return tuning_output(read_record(shipped), f"the shipped record {shipped.name}")
