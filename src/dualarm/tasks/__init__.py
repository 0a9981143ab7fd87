"""Tasks: the Task protocol, the cooperative handling task, free tracking, and scenarios."""

from dualarm.sim.config import (
    DisturbanceSection,
    MismatchSection,
    SafetySection,
    SensingSection,
    TimingSection,
    VibrationSection,
)
from dualarm.tasks.base import MotionSection, Stop, Task, TaskSection
from dualarm.tasks.box import BoxSpec
from dualarm.tasks.free_tracking import FreeTrackingSection, FreeTrackingTask
from dualarm.tasks.handling import (
    HandlingSection,
    HandlingTask,
    build_handling_task,
    controller_model,
)
from dualarm.tasks.registry import TASKS, build_task, task_class
from dualarm.tasks.scenario import (
    GAINS_DIR,
    SCENARIO_DIR,
    Override,
    PlannerSection,
    RobotSection,
    Scenario,
    SuccessSection,
    list_gains,
    list_scenarios,
    load_scenario,
    parse_override,
)

__all__ = [
    "GAINS_DIR",
    "SCENARIO_DIR",
    "TASKS",
    "BoxSpec",
    "DisturbanceSection",
    "FreeTrackingSection",
    "FreeTrackingTask",
    "HandlingSection",
    "HandlingTask",
    "MismatchSection",
    "MotionSection",
    "Override",
    "PlannerSection",
    "RobotSection",
    "SafetySection",
    "Scenario",
    "SensingSection",
    "Stop",
    "SuccessSection",
    "Task",
    "TaskSection",
    "TimingSection",
    "VibrationSection",
    "build_handling_task",
    "build_task",
    "controller_model",
    "list_gains",
    "list_scenarios",
    "load_scenario",
    "parse_override",
    "task_class",
]
