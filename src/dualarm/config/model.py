"""The :class:`Scenario`: one validated, frozen description of a run.

It holds the sections (:mod:`.sections`, :mod:`dualarm.sim.config`, the task's own
``[task]`` section) and the tuned parameters per controller. :meth:`Scenario.from_dict`
validates a raw, fully resolved table (no ``extends``, no ``gains``: reading files is
:mod:`.loading`'s) after applying overrides.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Union

from pydantic import Field, PrivateAttr, StrictStr, ValidationError, model_validator

from dualarm._schema import Section, format_value
from dualarm.control.registry import CONTROLLERS
from dualarm.errors import ConfigError
from dualarm.sim.config import (
    DisturbanceSection,
    MismatchSection,
    SafetySection,
    SensingSection,
    TimingSection,
)
from dualarm.tasks.base import TaskSection
from dualarm.tasks.registry import DEFAULT_TASK, TASKS
from dualarm.tasks.scenario.controllers import ControllerTables
from dualarm.tasks.scenario.messages import format_errors
from dualarm.tasks.scenario.overrides import apply_overrides
from dualarm.tasks.scenario.sections import PlannerSection, RobotSection, SuccessSection
from dualarm.tasks.scenario.tables import deep_copy

if TYPE_CHECKING:
    from dualarm.robot.model import RobotModel

__all__ = ["Scenario"]

if TYPE_CHECKING:
    AnyTaskSection = TaskSection
else:
    AnyTaskSection = Annotated[
        Union[tuple(cls.Section for cls in TASKS.values())],  # noqa: UP007 - built at runtime
        Field(discriminator="kind"),
    ]


class Scenario(Section):
    """A complete, validated scenario (see :mod:`dualarm.tasks.scenario` for the TOML layout).

    Build one with :func:`~dualarm.tasks.scenario.load_scenario` (a file or a shipped name)
    or :meth:`Scenario.from_dict`. Equality and hashing compare the contents only, not
    :attr:`source`.

    Attributes:
        name: the scenario's name.
        description: free text.
        robot, task, disturbance, mismatch, sensing, timing, planner, safety, success: the
            sections.
        controllers: tuned parameters per controller, ``{controller: {parameter: value}}``;
            keys are names in :data:`dualarm.control.CONTROLLERS`, parameters are fields of
            that controller's ``Params``. Loaded from a file, these are the robot's gains file
            (``gains``) with the scenario's own ``[controllers.NAME]`` keys over them.
    """

    name: Annotated[StrictStr, Field(min_length=1)]
    description: StrictStr = ""
    robot: RobotSection = RobotSection()
    task: AnyTaskSection
    disturbance: DisturbanceSection = DisturbanceSection()
    mismatch: MismatchSection = MismatchSection()
    sensing: SensingSection = SensingSection()
    timing: TimingSection = TimingSection()
    planner: PlannerSection = PlannerSection()
    safety: SafetySection = SafetySection()
    success: SuccessSection = SuccessSection()
    controllers: ControllerTables = {}

    _source: str | None = PrivateAttr(default=None)

    @model_validator(mode="before")
    @classmethod
    def _default_task_kind(cls, data: Any) -> Any:
        task = data.get("task") if isinstance(data, Mapping) else None
        if isinstance(task, Mapping) and "kind" not in task:
            data = {**data, "task": {"kind": DEFAULT_TASK, **task}}
        return data

    @classmethod
    def from_dict(
        cls,
        data: Mapping[str, Any],
        source: str | Path | None = None,
        overrides: Mapping[str, Any] | None = None,
    ) -> Scenario:
        """Validate a raw scenario table (as read from TOML), after applying ``overrides``.

        Args:
            data: the raw, resolved table (``extends`` and ``gains`` are file directives,
                resolved by :func:`~dualarm.tasks.scenario.load_scenario`); not modified.
            source: the file it came from (used in error messages and kept as
                :attr:`source`).
            overrides: dotted keys to values, as in :func:`load_scenario`.

        Raises:
            ConfigError: every validation problem, one line each, as
                ``<file>: <dotted.field>: <message>``.
        """
        label = Path(source).name if source is not None else "<scenario>"
        raw = deep_copy(data)
        if not isinstance(raw, dict):
            raise ConfigError(f"{label}: a scenario must be a table, got {format_value(data)}")
        applied = apply_overrides(cls, raw, overrides or {}, label)
        try:
            scenario = cls.model_validate(raw)
        except ValidationError as exc:
            raise ConfigError(format_errors(exc, label, cls, applied)) from None
        scenario._source = None if source is None else str(source)
        return scenario

    @property
    def source(self) -> str | None:
        """The file this scenario was read from, or None."""
        return self._source

    @property
    def duration_s(self) -> float | None:
        """Total run time [s] (:attr:`~dualarm.tasks.base.MotionSection.duration_s`).

        None when the task's timing leaves it open, or the task has no such duration.
        """
        duration = getattr(self.task, "duration_s", None)
        return None if duration is None else float(duration)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able plain dict of the resolved scenario (robot path made absolute).

        ``Scenario.from_dict(s.to_dict()) == s``; :attr:`source` is not included, nor the
        file directives ``extends`` and ``gains`` (their tables are merged in).
        """
        return self.model_dump(mode="json")

    def with_overrides(self, overrides: Mapping[str, Any]) -> Scenario:
        """A new scenario with dotted-key overrides applied and validated.

        See :func:`load_scenario` for the keys; the new scenario keeps :attr:`source`.
        """
        return Scenario.from_dict(self.to_dict(), source=self._source, overrides=overrides)

    def controller_params(self, name: str) -> dict[str, Any]:
        """The parameter table of controller ``name`` (a copy), or {} when none is given.

        Raises:
            ConfigError: ``name`` is not a registered controller (the message lists them).
        """
        if name not in CONTROLLERS:
            raise ConfigError(f"unknown controller {name!r}; valid: {', '.join(CONTROLLERS)}")
        params: dict[str, Any] = deep_copy(self.controllers.get(name, {}))
        return params

    def load_robot(self) -> RobotModel:
        """The :class:`~dualarm.robot.RobotModel` of ``[robot]``, with its carrier."""
        return self.robot.load()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(json.dumps(self.to_dict(), sort_keys=True))
