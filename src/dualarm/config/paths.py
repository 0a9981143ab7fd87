"""Dotted locations in a schema (``task.box_mass_kg``, ``controllers.pid.omega_n``).

Shared by the override checks (:mod:`.overrides`) and the error messages (:mod:`.messages`).
The schema is a root model (the scenario, or a gains file) whose fields are sections; a root
field ``task`` resolves to the section of the task its table names, ``controllers`` to the
controller registry.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel

from dualarm.control.internal_force import LAYER_PARAMS
from dualarm.control.registry import CONTROLLERS
from dualarm.tasks.registry import DEFAULT_TASK, TASKS

__all__ = ["dotted", "section_at", "task_kind", "valid_children", "without_task_tag"]


def dotted(loc: tuple[int | str, ...]) -> str:
    """A location as text: ``("task", "waypoints", 1)`` -> ``"task.waypoints[1]"``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def task_kind(raw: Mapping[str, Any]) -> str:
    """The ``kind`` of a raw table's ``[task]`` (the default task when it names none)."""
    task = raw.get("task")
    kind = task.get("kind", DEFAULT_TASK) if isinstance(task, Mapping) else DEFAULT_TASK
    return str(kind)


def without_task_tag(loc: tuple[int | str, ...]) -> tuple[tuple[int | str, ...], str]:
    """A pydantic error location without the task-kind tag it inserts, and that kind."""
    if len(loc) >= 2 and loc[0] == "task" and loc[1] in TASKS:
        return ("task", *loc[2:]), str(loc[1])
    return loc, DEFAULT_TASK


def section_at(
    root: type[BaseModel], path: tuple[int | str, ...], kind: str = DEFAULT_TASK
) -> type[BaseModel] | None:
    """The section model at a location below ``root``, or None when it is not a section.

    ``task`` (a field of ``root``) resolves to the section of the task ``kind``.
    """
    model = root
    for depth, part in enumerate(path):
        if depth == 0 and part == "task" and "task" in root.model_fields:
            if kind not in TASKS:
                return None
            model = TASKS[kind].Section
            continue
        field = model.model_fields.get(part) if isinstance(part, str) else None
        sub = field.annotation if field is not None else None
        if not (isinstance(sub, type) and issubclass(sub, BaseModel)):
            return None
        model = sub
    return model


def valid_children(
    root: type[BaseModel], path: tuple[str, ...], kind: str
) -> tuple[str, ...] | None:
    """The valid keys below a dotted path of ``root``, or None when it is not a table."""
    section = section_at(root, path, kind)
    if section is not None:
        return tuple(section.model_fields)
    if path == ("controllers",):
        return tuple(CONTROLLERS)
    if len(path) == 2 and path[0] == "controllers" and path[1] in CONTROLLERS:
        return (*CONTROLLERS[path[1]].Params.field_names(), *LAYER_PARAMS)
    return None
