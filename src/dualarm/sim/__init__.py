"""Simulation: the recorded result of a run (the MuJoCo plant and loop join here later)."""

from dualarm.metrics import METRIC_NAMES, METRICS, compute_all
from dualarm.sim.result import ResultFiles, SimResult

__all__ = [
    "METRICS",
    "METRIC_NAMES",
    "ResultFiles",
    "SimResult",
    "compute_all",
]
