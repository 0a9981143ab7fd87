"""The trial engine: trials with content-derived ids, run locally or on Dask, stored.

The store is resumable; sweeps (a grid of controllers x overrides x seeds) are on top of it.

Every simulation of ``dualarm reproduce``, ``dualarm sweep`` and the tuning protocol runs here.
"""

from dualarm.trials.engine import Backend, Trial, TrialOptions, TrialRun, run_trial, run_trials
from dualarm.trials.store import TrialRecord, TrialStore, load_results
from dualarm.trials.sweep import SweepSummary, run_sweep
from dualarm.trials.sweep_spec import Sweep

__all__ = [
    "Backend",
    "Sweep",
    "SweepSummary",
    "Trial",
    "TrialOptions",
    "TrialRecord",
    "TrialRun",
    "TrialStore",
    "load_results",
    "run_sweep",
    "run_trial",
    "run_trials",
]
