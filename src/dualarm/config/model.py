"""The scenario model's machinery: validate a raw table, overrides, equality, the robot.

:class:`ScenarioModel` holds the sections this layer owns (``[robot]``, ``[planner]``,
``[success]``) and everything a scenario does with its table. The sections of the other layers
(the ``[task]`` of each task, the simulation's, the controllers' tables) are added by the
subclass that composes them, :class:`dualarm.scenario.Scenario`, which is what
:func:`dualarm.load_scenario` returns. :meth:`ScenarioModel.from_dict` validates a raw, fully
resolved table (no ``extends``, no ``gains``: reading files is :mod:`.loading`'s) after
applying overrides.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, ClassVar, TypeVar

from pydantic import Field, PrivateAttr, StrictStr, ValidationError, model_validator

from dualarm._schema import format_value
from dualarm.config.gains import GainsFileBase, TunedFileBase
from dualarm.config.messages import format_errors
from dualarm.config.overrides import apply_overrides
from dualarm.config.paths import ConfigRoot
from dualarm.config.sections import PlannerSection, RobotSection, SuccessSection
from dualarm.config.tables import deep_copy
from dualarm.errors import ConfigError
from dualarm.robot.model import RobotModel

__all__ = ["ScenarioModel"]

SelfT = TypeVar("SelfT", bound="ScenarioModel")


class ScenarioModel(ConfigRoot):
    """A validated scenario's own sections and what every scenario does with its table.

    Equality and hashing compare the contents only, not :attr:`source`.

    Attributes:
        name: the scenario's name.
        description: free text.
        robot, planner, success: the sections.
        gains_model, tuned_model: how the gains file a scenario names, and its tuned file,
            are validated (class attributes; the composed scenario checks their controllers).
    """

    gains_model: ClassVar[type[GainsFileBase]] = GainsFileBase
    tuned_model: ClassVar[type[TunedFileBase]] = TunedFileBase

    name: Annotated[StrictStr, Field(min_length=1)]
    description: StrictStr = ""
    robot: RobotSection = RobotSection()
    planner: PlannerSection = PlannerSection()
    success: SuccessSection = SuccessSection()

    _source: str | None = PrivateAttr(default=None)

    @model_validator(mode="before")
    @classmethod
    def _default_task_kind(cls, data: Any) -> Any:
        task = data.get("task") if isinstance(data, Mapping) else None
        if isinstance(task, Mapping) and "kind" not in task and cls.default_task():
            data = {**data, "task": {"kind": cls.default_task(), **task}}
        return data

    @classmethod
    def from_dict(
        cls: type[SelfT],
        data: Mapping[str, Any],
        source: str | Path | None = None,
        overrides: Mapping[str, Any] | None = None,
    ) -> SelfT:
        """Validate a raw scenario table (as read from TOML), after applying ``overrides``.

        Args:
            data: the raw, resolved table (``extends`` and ``gains`` are file directives,
                resolved by :func:`~dualarm.config.loading.load_scenario_file`); not modified.
            source: the file it came from (used in error messages and kept as
                :attr:`source`).
            overrides: dotted keys to values, as in :func:`dualarm.load_scenario`.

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

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able plain dict of the resolved scenario (robot path made absolute).

        ``Scenario.from_dict(s.to_dict()) == s``; :attr:`source` is not included, nor the
        file directives ``extends`` and ``gains`` (their tables are merged in).
        """
        return self.model_dump(mode="json")

    def with_overrides(self: SelfT, overrides: Mapping[str, Any]) -> SelfT:
        """A new scenario with dotted-key overrides applied and validated.

        See :func:`dualarm.load_scenario` for the keys; the new scenario keeps :attr:`source`.
        """
        return type(self).from_dict(self.to_dict(), source=self._source, overrides=overrides)

    def load_robot(self) -> RobotModel:
        """The :class:`~dualarm.robot.RobotModel` of ``[robot]``, with its carrier."""
        return self.robot.load()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ScenarioModel):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(json.dumps(self.to_dict(), sort_keys=True))
