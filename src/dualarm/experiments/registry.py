"""The experiments ``dualarm reproduce`` runs, in the report's order.

Adding an experiment is one file (its :class:`~dualarm.experiments.base.Experiment`) plus its
line here: the reproduction runs it, the report shows its outputs, the scorecard judges its
targets and ``results.parquet`` holds its rows.
"""

from __future__ import annotations

from dualarm.experiments.ablation import Ablation
from dualarm.experiments.base import Experiment
from dualarm.experiments.grasp_section import GraspSection
from dualarm.experiments.randomised_handling import E4, E4Friction
from dualarm.experiments.reaching import ReachingLaws
from dualarm.experiments.stress import E5, E5Friction
from dualarm.experiments.tracking import E1, E2, E3

__all__ = ["EXPERIMENTS"]

EXPERIMENTS: tuple[Experiment, ...] = (
    E1(),
    E2(),
    E3(),
    GraspSection(),
    E4(),
    E4Friction(),
    Ablation(),
    E5(),
    E5Friction(),
    ReachingLaws(),
)
"""Every experiment, in the order they run and the report shows them."""
