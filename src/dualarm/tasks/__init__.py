"""Tasks: the Task protocol, the cooperative handling task and free tracking.

Each task owns its ``[task]`` table (its ``Section``); :mod:`dualarm.scenario` composes those
with the other sections into the scenario.
"""

from dualarm.tasks.base import MotionSection, Stop, Task, TaskScenario, TaskSection
from dualarm.tasks.box import BoxSpec
from dualarm.tasks.free_tracking import FreeTrackingSection, FreeTrackingTask
from dualarm.tasks.handling import (
    HandlingSection,
    HandlingTask,
    build_handling_task,
    controller_model,
)
from dualarm.tasks.registry import TASKS, build_task, task_class

__all__ = [
    "TASKS",
    "BoxSpec",
    "FreeTrackingSection",
    "FreeTrackingTask",
    "HandlingSection",
    "HandlingTask",
    "MotionSection",
    "Stop",
    "Task",
    "TaskScenario",
    "TaskSection",
    "build_handling_task",
    "build_task",
    "controller_model",
    "task_class",
]
