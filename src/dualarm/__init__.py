"""dualarm: cooperative dual-arm control under joint angle, velocity and acceleration limits.

model -> plan -> control -> simulate -> measure -> report
"""

from dualarm.dynamics import Dynamics
from dualarm.errors import (
    ConfigError,
    DualArmError,
    InfeasibleTrajectory,
    LimitsError,
    ModelError,
    SimulationDiverged,
    UnreachablePose,
)
from dualarm.robot import BUILTIN_ROBOTS, JointLimits, RobotModel, load_robot

__version__ = "0.1.0"

__all__ = [
    "BUILTIN_ROBOTS",
    "ConfigError",
    "DualArmError",
    "Dynamics",
    "InfeasibleTrajectory",
    "JointLimits",
    "LimitsError",
    "ModelError",
    "RobotModel",
    "SimulationDiverged",
    "UnreachablePose",
    "__version__",
    "load_robot",
]
