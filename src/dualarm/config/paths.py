"""Dotted locations in a schema (``task.box_mass_kg``, ``controllers.pid.omega_n``).

Shared by the override checks (:mod:`.overrides`) and the error messages (:mod:`.messages`).
The schema is a root model (a :class:`ConfigRoot`: the scenario, or a gains file) whose fields
are sections; a root field ``task`` resolves to the section of the task its table names, and
``controllers`` to the controllers' parameters. The root says what those are
(:meth:`ConfigRoot.task_sections`, :meth:`ConfigRoot.controller_keys`): this package knows no
task and no controller.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel

from dualarm._schema import Section

__all__ = [
    "ConfigRoot",
    "dotted",
    "section_at",
    "task_kind",
    "valid_children",
    "without_task_tag",
]


class ConfigRoot(Section):
    """A top-level configuration table (a scenario, a gains file) and what its keys mean.

    The layers that own a part of the table say what it holds, through the subclass that
    composes them (:class:`dualarm.scenario.Scenario`): the ``[task]`` sections by kind and the
    controllers' parameter names. The defaults here know none.
    """

    @classmethod
    def task_sections(cls) -> Mapping[str, type[BaseModel]]:
        """The ``[task]`` section of each task kind."""
        return {}

    @classmethod
    def default_task(cls) -> str:
        """The kind of a ``[task]`` table that names none."""
        return ""

    @classmethod
    def controller_keys(cls) -> Mapping[str, tuple[str, ...]]:
        """The valid keys of each ``[controllers.NAME]`` table, by controller."""
        return {}


def dotted(loc: tuple[int | str, ...]) -> str:
    """A location as text: ``("task", "waypoints", 1)`` -> ``"task.waypoints[1]"``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def task_kind(root: type[ConfigRoot], raw: Mapping[str, Any]) -> str:
    """The ``kind`` of a raw table's ``[task]`` (the default task when it names none)."""
    task = raw.get("task")
    default = root.default_task()
    kind = task.get("kind", default) if isinstance(task, Mapping) else default
    return str(kind)


def without_task_tag(
    root: type[ConfigRoot], loc: tuple[int | str, ...]
) -> tuple[tuple[int | str, ...], str]:
    """A pydantic error location without the task-kind tag it inserts, and that kind."""
    if len(loc) >= 2 and loc[0] == "task" and loc[1] in root.task_sections():
        return ("task", *loc[2:]), str(loc[1])
    return loc, root.default_task()


def section_at(
    root: type[ConfigRoot], path: tuple[int | str, ...], kind: str | None = None
) -> type[BaseModel] | None:
    """The section model at a location below ``root``, or None when it is not a section.

    ``task`` (a field of ``root``) resolves to the section of the task ``kind`` (default: the
    root's default task).
    """
    model: type[BaseModel] = root
    tasks = root.task_sections()
    kind = root.default_task() if kind is None else kind
    for depth, part in enumerate(path):
        if depth == 0 and part == "task" and "task" in root.model_fields:
            if kind not in tasks:
                return None
            model = tasks[kind]
            continue
        field = model.model_fields.get(part) if isinstance(part, str) else None
        sub = field.annotation if field is not None else None
        if not (isinstance(sub, type) and issubclass(sub, BaseModel)):
            return None
        model = sub
    return model


def valid_children(
    root: type[ConfigRoot], path: tuple[str, ...], kind: str
) -> tuple[str, ...] | None:
    """The valid keys below a dotted path of ``root``, or None when it is not a table."""
    section = section_at(root, path, kind)
    if section is not None:
        return tuple(section.model_fields)
    controllers = root.controller_keys()
    if path == ("controllers",):
        return tuple(controllers)
    if len(path) == 2 and path[0] == "controllers" and path[1] in controllers:
        return controllers[path[1]]
    return None
