"""The task registry: scenario ``[task] kind`` -> the Task class that reads that table.

Adding a task is one file (its ``Section`` and its class) plus its line here.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from dualarm.errors import ConfigError
from dualarm.tasks.auto_handling import AutoHandlingTask
from dualarm.tasks.free_tracking import FreeTrackingTask
from dualarm.tasks.handling import HandlingTask

if TYPE_CHECKING:
    from dualarm.robot.model import RobotModel
    from dualarm.tasks.base import Task, TaskScenario

__all__ = ["DEFAULT_TASK", "TASKS", "build_task", "task_class"]

TASKS: Mapping[str, Any] = MappingProxyType(
    {cls.kind: cls for cls in (HandlingTask, FreeTrackingTask, AutoHandlingTask)}
)
"""Every task, by its ``kind`` (read-only)."""

DEFAULT_TASK = "handling"
"""The ``kind`` of a ``[task]`` table that does not name one."""


def task_class(kind: str) -> Any:
    """The task class registered as ``kind``.

    Raises:
        ConfigError: unknown kind (the message lists the registered ones).
    """
    if kind not in TASKS:
        raise ConfigError(f"unknown task kind {kind!r}; valid: {', '.join(TASKS)}")
    return TASKS[kind]


def build_task(scenario: TaskScenario, robot: RobotModel | None = None) -> Task:
    """The task a scenario describes, planned (IK and trajectory included)."""
    task: Task = task_class(scenario.task.kind).from_scenario(scenario, robot)
    return task
