"""dualarm: cooperative dual-arm control under joint angle, velocity and acceleration limits.

model -> plan -> control -> simulate -> measure -> report
"""

from dualarm.config import list_scenarios
from dualarm.control import CONTROLLERS, Controller, make_controller, register_controller
from dualarm.dynamics import Dynamics
from dualarm.errors import (
    ConfigError,
    DualArmError,
    ExportError,
    InfeasibleTrajectory,
    LimitsError,
    ModelError,
    OutputError,
    SimulationDiverged,
    UnreachablePose,
    WorkerLost,
)
from dualarm.planning import (
    PathTrajectory,
    Trajectory,
    TrajectorySample,
    plan_path,
    plan_synchronized,
)
from dualarm.planning.export import ExportOptions, ExportReport, export_trajectory
from dualarm.planning.task_path import BoxPathTrajectory, plan_box_path
from dualarm.robot import BUILTIN_ROBOTS, JointLimits, RobotModel, load_robot
from dualarm.run import RunSetup, prepare_run, simulate
from dualarm.scenario import Scenario, load_scenario
from dualarm.sim import Episode, Hook, SimResult, Step, run
from dualarm.tasks.base import HeldObject, Task, TaskSection
from dualarm.tasks.registry import TASKS, register_task

__version__ = "0.1.0"

__all__ = [
    "BUILTIN_ROBOTS",
    "BoxPathTrajectory",
    "CONTROLLERS",
    "ConfigError",
    "Controller",
    "DualArmError",
    "Dynamics",
    "Episode",
    "ExportError",
    "ExportOptions",
    "ExportReport",
    "HeldObject",
    "Hook",
    "InfeasibleTrajectory",
    "JointLimits",
    "LimitsError",
    "ModelError",
    "OutputError",
    "PathTrajectory",
    "RobotModel",
    "RunSetup",
    "Scenario",
    "SimResult",
    "SimulationDiverged",
    "Step",
    "TASKS",
    "Task",
    "TaskSection",
    "Trajectory",
    "TrajectorySample",
    "UnreachablePose",
    "WorkerLost",
    "__version__",
    "export_trajectory",
    "list_scenarios",
    "load_robot",
    "load_scenario",
    "make_controller",
    "plan_box_path",
    "plan_path",
    "plan_synchronized",
    "prepare_run",
    "register_controller",
    "register_task",
    "run",
    "simulate",
]
