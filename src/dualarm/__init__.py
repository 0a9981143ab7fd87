"""dualarm: cooperative control of dual-arm robots under joint angle, velocity and acceleration limits."""

from dualarm.errors import (
    ConfigError,
    DualArmError,
    InfeasibleTrajectory,
    LimitsError,
    ModelError,
    SimulationDiverged,
    UnreachablePose,
)
from dualarm.robot.limits import JointLimits

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "DualArmError",
    "InfeasibleTrajectory",
    "JointLimits",
    "LimitsError",
    "ModelError",
    "SimulationDiverged",
    "UnreachablePose",
    "__version__",
]
