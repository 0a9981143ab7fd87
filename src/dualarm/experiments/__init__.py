"""Experiments: the paper's E1-E5, ablation and scorecard; sweeps; the trial engine they run on."""

from dualarm.experiments.ablation import ABLATION
from dualarm.experiments.engine import Backend, Trial, TrialOptions, TrialRun, run_trial, run_trials
from dualarm.experiments.handling import TrialOutcome, count_outcomes, make_trials
from dualarm.experiments.paper import PAPER, TARGETS, ExperimentOutput, Target
from dualarm.experiments.reproduce import Reproduction, run_paper_experiments
from dualarm.experiments.scorecard import Score, scorecard
from dualarm.experiments.spec import Sweep
from dualarm.experiments.store import TrialRecord, TrialStore, load_results
from dualarm.experiments.sweep import SweepSummary, run_sweep

__all__ = [
    "ABLATION",
    "PAPER",
    "TARGETS",
    "Backend",
    "ExperimentOutput",
    "Reproduction",
    "Score",
    "Sweep",
    "SweepSummary",
    "Target",
    "Trial",
    "TrialOptions",
    "TrialOutcome",
    "TrialRecord",
    "TrialRun",
    "TrialStore",
    "count_outcomes",
    "load_results",
    "make_trials",
    "run_paper_experiments",
    "run_sweep",
    "run_trial",
    "run_trials",
    "scorecard",
]
