"""The task registry: scenario ``[task] kind`` -> the Task class that reads that table.

Adding a task is one file (its ``Section`` and its class) plus its line here, or, for a task
kept outside the package, one :func:`register_task` call.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from dualarm.errors import ConfigError
from dualarm.tasks.auto_handling import AutoHandlingTask
from dualarm.tasks.base import Task, TaskSection
from dualarm.tasks.free_tracking import FreeTrackingTask
from dualarm.tasks.handling import HandlingTask

if TYPE_CHECKING:
    from dualarm.robot.model import RobotModel
    from dualarm.tasks.base import TaskScenario

__all__ = ["DEFAULT_TASK", "TASKS", "build_task", "register_task", "task_class"]

_REGISTERED: dict[str, Any] = {
    cls.kind: cls for cls in (HandlingTask, FreeTrackingTask, AutoHandlingTask)
}
TASKS: Mapping[str, Any] = MappingProxyType(_REGISTERED)
"""Every task, by its ``kind`` (a read-only view: :func:`register_task` adds to it)."""

DEFAULT_TASK = "handling"
"""The ``kind`` of a ``[task]`` table that does not name one."""


def register_task(cls: type[Task]) -> type[Task]:
    """Add a task class of one's own to :data:`TASKS` (also as a decorator).

    Then a scenario's ``[task] kind = cls.kind`` builds it, its ``Section`` validates the
    table (errors name ``task.<field>``), overrides ``task.<field>`` work, and
    :func:`dualarm.simulate` runs it. Subclass :class:`~dualarm.tasks.base.Task` to get the
    documented defaults of the optional capabilities. Registering the same class again (a
    module imported twice) does nothing.

    Raises:
        ConfigError: not a subclass of :class:`~dualarm.tasks.base.Task`, no valid
            ``kind``, a ``Section`` that is not a :class:`TaskSection` whose ``kind``
            defaults to that kind, or the kind is taken by another class.
    """
    # a subclass, not only a structural match: it inherits the capabilities' defaults
    if not (isinstance(cls, type) and Task in cls.__mro__):
        raise ConfigError(f"register_task needs a subclass of dualarm.tasks.Task, got {cls!r}")
    kind = getattr(cls, "kind", None)
    if not (isinstance(kind, str) and kind.isidentifier()):
        raise ConfigError(f"{cls.__name__}.kind must be an identifier string, got {kind!r}")
    section = getattr(cls, "Section", None)
    is_section = isinstance(section, type) and issubclass(section, TaskSection)
    field = section.model_fields.get("kind") if is_section and section is not None else None
    if field is None or field.default != kind:
        raise ConfigError(
            f"{cls.__name__}.Section must be a TaskSection whose kind defaults to {kind!r}, "
            f"got {section!r}"
        )
    taken = _REGISTERED.get(kind)
    if taken is not None and taken is not cls:
        raise ConfigError(f"task kind {kind!r} is already registered by {taken.__name__}")
    _REGISTERED[kind] = cls
    return cls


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
