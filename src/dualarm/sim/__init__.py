"""Simulation: the MuJoCo plant (the robot alone), sensing, the loop (Episode, hooks), SimResult.

The loop knows no task beyond :class:`~dualarm.sim.loop.LoopTask` and computes no metric.
"""

from dualarm.sim.config import (
    PAYLOAD_BODY,
    DisturbanceSection,
    MismatchSection,
    PayloadStepSection,
    SafetySection,
    SensingSection,
    ShockSection,
    TimingSection,
    VibrationSection,
)
from dualarm.sim.disturbance import Disturbance, PayloadStep, Shock, Vibration
from dualarm.sim.loop import Episode, Hook, LoopTask, ProgressHook, Step, run
from dualarm.sim.plant import STANDARD_GRAVITY, JointDisturbance, Plant, WorldBuilder
from dualarm.sim.result import ResultFiles, SimResult
from dualarm.sim.safety import SafetyLimits, SafetyMonitor
from dualarm.sim.sensing import IdealSensor, Sensor
from dualarm.sim.stop import Stop
from dualarm.sim.timing import Timing, n_substeps

__all__ = [
    "PAYLOAD_BODY",
    "STANDARD_GRAVITY",
    "Disturbance",
    "DisturbanceSection",
    "Episode",
    "JointDisturbance",
    "Hook",
    "IdealSensor",
    "LoopTask",
    "MismatchSection",
    "PayloadStep",
    "PayloadStepSection",
    "Plant",
    "ProgressHook",
    "ResultFiles",
    "SafetyLimits",
    "SafetyMonitor",
    "SafetySection",
    "SensingSection",
    "Sensor",
    "Shock",
    "ShockSection",
    "SimResult",
    "Step",
    "Stop",
    "Timing",
    "TimingSection",
    "Vibration",
    "VibrationSection",
    "WorldBuilder",
    "n_substeps",
    "run",
]
