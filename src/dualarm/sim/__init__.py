"""Simulation: the MuJoCo plant, the sensing model, the control loop and its recorded result."""

from dualarm.metrics import METRIC_NAMES, METRICS, compute_all
from dualarm.sim.loop import SafetyLimits, n_substeps, run_closed_loop
from dualarm.sim.plant import BoxSpec, Plant, PlantState, Vibration
from dualarm.sim.result import ResultFiles, SimResult
from dualarm.sim.sensing import Sensor

__all__ = [
    "METRICS",
    "METRIC_NAMES",
    "BoxSpec",
    "Plant",
    "PlantState",
    "ResultFiles",
    "SafetyLimits",
    "Sensor",
    "SimResult",
    "Vibration",
    "compute_all",
    "n_substeps",
    "run_closed_loop",
]
