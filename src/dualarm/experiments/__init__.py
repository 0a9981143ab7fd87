"""The paper's experiments, each a function from runs to tables and figures.

E1-E5, the grasp section, the ablation, the reaching laws and the scorecard, each giving an
:class:`ExperimentOutput`. They run on the trial engine (:mod:`dualarm.trials`);
:mod:`dualarm.reproduce` runs them all.
"""

from dualarm.experiments.ablation import ABLATION
from dualarm.experiments.paper import PAPER, TARGETS, ExperimentOutput, Target
from dualarm.experiments.randomised_handling import TrialOutcome, count_outcomes, make_trials
from dualarm.experiments.scorecard import Score, scorecard

__all__ = [
    "ABLATION",
    "PAPER",
    "TARGETS",
    "ExperimentOutput",
    "Score",
    "Target",
    "TrialOutcome",
    "count_outcomes",
    "make_trials",
    "scorecard",
]
