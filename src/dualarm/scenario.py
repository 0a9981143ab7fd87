"""The scenario, composed: each layer's own section of the TOML in one validated description.

Each layer owns the schema of what it configures, and this module puts them together, as
:mod:`dualarm.run` puts the run together:

- :mod:`dualarm.config`: the file machinery (shipped names, ``extends``, overrides, gains
  files, error messages) and the scenario's own ``[robot]``, ``[planner]``, ``[success]``;
- each task (:data:`dualarm.tasks.registry.TASKS`): its ``[task]`` table, by ``kind``;
- :mod:`dualarm.sim.config`: ``[disturbance]``, ``[mismatch]``, ``[sensing]``, ``[timing]``,
  ``[safety]``;
- :mod:`dualarm.control.tables`: ``[controllers.NAME]``, checked against the registry.

The TOML layout::

    name = "paper-nominal"
    extends = "other"           # optional: a shipped scenario or a path; only what differs
    gains = "sda10"             # optional: the robot's gains file (data/gains/)
    [robot]                     # name, carrier
    [task]                      # kind, box_size_m, box_mass_kg, ..., waypoints, ...
    [disturbance.vibration]     # amplitude_mps2, frequency_hz, direction
    [mismatch]                  # payload_known, mass_scale_range, friction
    [sensing]                   # encoder_noise_rad, velocity_filter_hz, delay_steps
    [timing]                    # physics_dt_s, control_dt_s, settle_s
    [planner]                   # mode, accel_scale
    [safety]                    # accel_stop_ratio, torque_saturation_stop_s, grip_force_limit_n
    [success]                   # position_tol_m, orientation_tol_deg
    [controllers.composite]     # parameters of make_controller("composite", ...), over gains

``extends``: the parent's table is deep-merged under the file's (tables key by key, any other
value, lists included, replaced whole), recursively. ``gains``: the ``[controllers.NAME]``
tables of the gains file (:mod:`dualarm.config.gains`, for the scenario's robot) go under the
scenario's own, key by key. Both are resolved when the file is read: :meth:`Scenario.to_dict`
is the resolved scenario.

:func:`load_scenario` reads a shipped scenario (:func:`list_scenarios`) or any TOML file,
applies dotted-key overrides to the raw table *before* validation (so an override is checked
exactly like the file), and turns every problem into a :class:`~dualarm.errors.ConfigError`
naming the file, the dotted field and the allowed values.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

from pydantic import BaseModel, SerializeAsAny, ValidationError, field_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from dualarm.config.gains import GainsFileBase, TunedFileBase, read_gains_file, read_tuned_file
from dualarm.config.loading import list_scenarios, load_scenario_file
from dualarm.config.model import ScenarioModel
from dualarm.config.tables import deep_copy
from dualarm.control.registry import CONTROLLERS
from dualarm.control.tables import ControllerTables, controller_keys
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

__all__ = [
    "GainsFile",
    "Scenario",
    "TunedFile",
    "list_scenarios",
    "load_scenario",
    "read_gains",
    "read_tuned",
]


def _task_section(value: Any) -> Any:
    """A ``[task]`` table validated by the section of the task its ``kind`` names.

    The registry is read now, so a task registered after import (:func:`register_task`) is
    known. Errors are located as a discriminated union's: ``("task", kind, field, ...)``.
    """
    if not isinstance(value, Mapping):
        return value  # not a table: the field's own type check reports it
    kind = value.get("kind", DEFAULT_TASK)
    if kind not in TASKS:
        tags = ", ".join(repr(k) for k in TASKS)
        raise PydanticCustomError(
            "union_tag_invalid",
            "Input tag {tag!r} found using 'kind' does not match any of the expected tags: "
            "{expected_tags}",
            {"discriminator": "'kind'", "tag": str(kind), "expected_tags": tags},
        )
    try:
        return TASKS[kind].Section.model_validate(value)
    except ValidationError as exc:
        errors = [_tagged(err, str(kind)) for err in exc.errors()]
        raise ValidationError.from_exception_data(exc.title, errors) from None


def _tagged(err: Any, kind: str) -> InitErrorDetails:
    """One error of a task section, its location under the task's kind."""
    out: dict[str, Any] = {"type": err["type"], "loc": (kind, *err["loc"]), "input": err["input"]}
    if "ctx" in err:
        out["ctx"] = err["ctx"]
    if err["type"] == "value_error":  # the message, as the section's validator wrote it
        out["type"] = PydanticCustomError(
            "value_error", "{error}", {"error": str(err["ctx"]["error"])}
        )
    return out  # type: ignore[return-value]


class _KnowsTheLayers:
    """What the dotted keys under ``task`` and ``controllers`` mean, from their owners."""

    @classmethod
    def task_sections(cls) -> Mapping[str, type[BaseModel]]:
        """The ``[task]`` section of each registered task kind."""
        return {kind: task.Section for kind, task in TASKS.items()}

    @classmethod
    def default_task(cls) -> str:
        """The kind of a ``[task]`` table that names none."""
        return DEFAULT_TASK

    @classmethod
    def controller_keys(cls) -> Mapping[str, tuple[str, ...]]:
        """The valid keys of each registered controller's table."""
        return controller_keys()


class GainsFile(_KnowsTheLayers, GainsFileBase):
    """A gains file whose controller tables are checked against the registry."""

    controllers: ControllerTables = {}


class TunedFile(_KnowsTheLayers, TunedFileBase):
    """A tuned file whose controller tables are checked against the registry."""

    controllers: ControllerTables = {}


class Scenario(_KnowsTheLayers, ScenarioModel):
    """A complete, validated scenario (see :mod:`dualarm.scenario` for the TOML layout).

    Build one with :func:`load_scenario` (a file or a shipped name) or
    :meth:`Scenario.from_dict`. Equality and hashing compare the contents only, not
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

    gains_model: ClassVar[type[GainsFileBase]] = GainsFile
    tuned_model: ClassVar[type[TunedFileBase]] = TunedFile

    task: SerializeAsAny[TaskSection]
    disturbance: DisturbanceSection = DisturbanceSection()
    mismatch: MismatchSection = MismatchSection()
    sensing: SensingSection = SensingSection()
    timing: TimingSection = TimingSection()
    safety: SafetySection = SafetySection()
    controllers: ControllerTables = {}

    @field_validator("task", mode="before")
    @classmethod
    def _task_of_its_kind(cls, value: Any) -> Any:
        return _task_section(value)

    @property
    def duration_s(self) -> float | None:
        """Total run time [s] (:attr:`~dualarm.tasks.base.MotionSection.duration_s`).

        None when the task's timing leaves it open, or the task has no such duration.
        """
        duration = getattr(self.task, "duration_s", None)
        return None if duration is None else float(duration)

    def controller_params(self, name: str) -> dict[str, Any]:
        """The parameter table of controller ``name`` (a copy), or {} when none is given.

        Raises:
            ConfigError: ``name`` is not a registered controller (the message lists them).
        """
        if name not in CONTROLLERS:
            raise ConfigError(f"unknown controller {name!r}; valid: {', '.join(CONTROLLERS)}")
        params: dict[str, Any] = deep_copy(self.controllers.get(name, {}))
        return params


def load_scenario(name_or_path: str | Path, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Load a shipped scenario by name (see :func:`list_scenarios`) or a TOML file.

    Args:
        name_or_path: "paper-nominal", "paper-vibration", "baxter-handling", ..., or a path to
            a ``.toml`` file.
        overrides: dotted keys to values, e.g. ``{"task.box_mass_kg": 5.0,
            "disturbance.vibration.amplitude_mps2": 0.8, "controllers.composite.gamma": 500.0}``,
            applied to the resolved table (``extends`` and ``gains`` merged in) before
            validation (use :func:`dualarm.config.parse_override` for ``key=value`` text). A
            relative ``robot.name`` path in a file is resolved against that file's folder; one
            given as an override against the working directory.

    Raises:
        ConfigError: unknown name (listing the shipped ones), missing file, malformed TOML
            (file, line and column), an unknown or missing parent or a circular ``extends``
            chain (naming the chain), an unknown gains name (listing the shipped ones) or a
            gains file for another robot, an override key that is not a field (listing the
            valid keys at that level), or any invalid field (file, dotted field, allowed
            values).
    """
    return load_scenario_file(Scenario, name_or_path, overrides)


def read_gains(path: Path) -> GainsFile:
    """The gains file at ``path``, its controller tables checked against the registry.

    Raises:
        ConfigError: malformed TOML, an unknown field, controller or parameter (file, dotted
            field, valid names), or a bad value.
    """
    return read_gains_file(path, GainsFile)


def read_tuned(path: Path) -> TunedFile:
    """The tuned file at ``path``, its controller tables checked against the registry.

    Raises:
        ConfigError: malformed TOML, an unknown field, controller or parameter, a bad value.
    """
    return read_tuned_file(path, TunedFile)
