"""Experiments: the paper's E1-E4 and ablation; sweeps."""

from dualarm.experiments.paper import (
    ABLATION,
    PAPER,
    ExperimentOutput,
    Reproduction,
    TrialOutcome,
    count_outcomes,
    make_trials,
    run_paper_experiments,
)
from dualarm.experiments.store import TrialRecord, TrialStore, load_results
from dualarm.experiments.sweep import (
    Sweep,
    SweepSummary,
    Trial,
    run_sweep,
    run_trial,
    sweep_main,
)

__all__ = [
    "ABLATION",
    "PAPER",
    "ExperimentOutput",
    "Reproduction",
    "TrialOutcome",
    "count_outcomes",
    "make_trials",
    "run_paper_experiments",
    "Sweep",
    "SweepSummary",
    "Trial",
    "TrialRecord",
    "TrialStore",
    "load_results",
    "run_sweep",
    "run_trial",
    "sweep_main",
]
