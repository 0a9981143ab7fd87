"""Scenarios: one validated, frozen description of a run, read from a TOML file.

A scenario says which robot, which task (box, grasp, box waypoints, timing of the motion),
which disturbances, how the plant differs from the controller's model, how the joints are
sensed, the physics and control periods, the planner, the safety stops, the success
tolerances, and the tuned gains per controller::

    name = "paper-nominal"
    [robot]                     # name, carrier
    [task]                      # box_size_m, box_mass_kg, ..., waypoints, segment_duration_s
    [disturbance.vibration]     # amplitude_mps2, frequency_hz, direction
    [mismatch]                  # payload_known, mass_scale_range, friction
    [sensing]                   # encoder_noise_rad, velocity_filter_hz, delay_steps
    [timing]                    # physics_dt_s, control_dt_s
    [planner]                   # mode, accel_scale
    [safety]                    # accel_stop_ratio, torque_saturation_stop_s, grip_force_limit_n
    [success]                   # position_tol_m, orientation_tol_deg
    [controllers.composite]     # parameters of make_controller("composite", ...)

:func:`load_scenario` reads a shipped scenario (:func:`list_scenarios`) or any TOML file,
applies dotted-key overrides to the raw table *before* validation (so an override is checked
exactly like the file), and turns every problem into a :class:`~dualarm.errors.ConfigError`
naming the file, the dotted field and the allowed values.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, NamedTuple, Union

from pydantic import (
    BaseModel,
    Field,
    PrivateAttr,
    StrictStr,
    ValidationError,
    field_validator,
    model_validator,
)

from dualarm._schema import (
    PositiveReal,
    Section,
    format_value,
)
from dualarm.control.registry import CONTROLLERS
from dualarm.errors import ConfigError
from dualarm.robot.loader import BUILTIN_ROBOTS
from dualarm.sim.config import (
    DisturbanceSection,
    MismatchSection,
    SafetySection,
    SensingSection,
    TimingSection,
    VibrationSection,
)
from dualarm.tasks.base import TaskSection
from dualarm.tasks.registry import DEFAULT_TASK, TASKS

ParamValue = bool | int | float | str | list[bool | int | float | str]

if TYPE_CHECKING:
    from dualarm.robot.model import RobotModel

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

__all__ = [
    "SCENARIO_DIR",
    "DisturbanceSection",
    "MismatchSection",
    "Override",
    "PlannerSection",
    "RobotSection",
    "SafetySection",
    "Scenario",
    "SensingSection",
    "SuccessSection",
    "TaskSection",
    "TimingSection",
    "VibrationSection",
    "list_scenarios",
    "load_scenario",
    "parse_override",
]

SCENARIO_DIR = Path(__file__).resolve().parent.parent / "scenarios"
"""The folder of the scenarios shipped with the package (``dualarm/scenarios/*.toml``)."""


class RobotSection(Section):
    """``[robot]``: which robot, and whether it stands on a planar carrier.

    Attributes:
        name: a built-in robot ("sda10", "baxter") or a path to a ``.urdf`` / MJCF ``.xml``
            file. In a file, a relative path is resolved against the TOML file's folder; the
            validated value is the absolute path.
        carrier: "none", or "planar" (prismatic x, y and revolute yaw under the base, eq. 2).
    """

    name: StrictStr = "sda10"
    carrier: Literal["none", "planar"] = "none"

    @field_validator("name")
    @classmethod
    def _builtin_or_file(cls, value: str) -> str:
        if value in BUILTIN_ROBOTS:
            return value
        path = Path(value).expanduser()
        if path.suffix.lower() not in (".urdf", ".xml"):
            raise ValueError(
                f"unknown robot {value!r}; valid: {', '.join(BUILTIN_ROBOTS)}, or a path to a "
                ".urdf or MJCF .xml file"
            )
        if not path.is_file():
            raise ValueError(f"robot description file not found: {path.resolve()}")
        return str(path.resolve())

    def load(self) -> RobotModel:
        """The :class:`~dualarm.robot.RobotModel` this section names, with its carrier."""
        from dualarm.robot import load_robot

        return load_robot(self.name, carrier=None if self.carrier == "none" else self.carrier)


class PlannerSection(Section):
    """``[planner]``: the synchronised three-phase planner.

    Attributes:
        mode: "min_accel" (least acceleration that arrives on time) or "fixed_accel".
        accel_scale: fraction of ``a_max`` the reference may use, in (0, 1].
    """

    mode: Literal["min_accel", "fixed_accel"] = "min_accel"
    accel_scale: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1)] = 0.8


class SuccessSection(Section):
    """``[success]``: when a placed box counts as *correct*.

    Attributes:
        position_tol_m: final box position error tolerance [m] > 0.
        orientation_tol_deg: final box orientation error tolerance [deg] > 0.
    """

    position_tol_m: PositiveReal = 0.005
    orientation_tol_deg: PositiveReal = 1.0


def _controller_registry() -> dict[str, Any]:
    return dict(CONTROLLERS)


if TYPE_CHECKING:
    AnyTaskSection = TaskSection
else:
    AnyTaskSection = Annotated[
        Union[tuple(cls.Section for cls in TASKS.values())],  # noqa: UP007 - built at runtime
        Field(discriminator="kind"),
    ]


def _param_value(value: Any) -> bool | int | float | str | None:
    """A TOML scalar as a controller parameter value, or None when it is not one."""
    if isinstance(value, (bool, str, int)):
        return value
    if isinstance(value, float) and math.isfinite(value):
        return value
    return None


class Scenario(Section):
    """A complete, validated scenario (see the module docstring for the TOML layout).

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
            that controller's ``Params``.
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
    controllers: dict[str, dict[str, ParamValue]] = {}

    _source: str | None = PrivateAttr(default=None)

    @model_validator(mode="before")
    @classmethod
    def _default_task_kind(cls, data: Any) -> Any:
        task = data.get("task") if isinstance(data, Mapping) else None
        if isinstance(task, Mapping) and "kind" not in task:
            data = {**data, "task": {"kind": DEFAULT_TASK, **task}}
        return data

    @field_validator("controllers", mode="before")
    @classmethod
    def _known_controllers(cls, value: Any) -> dict[str, dict[str, ParamValue]]:
        if not isinstance(value, Mapping):
            raise ValueError(f"must be a table of controller tables; got {format_value(value)}")
        registry = _controller_registry()
        out: dict[str, dict[str, ParamValue]] = {}
        for ctrl, table in value.items():
            if ctrl not in registry:
                raise ValueError(
                    f"controllers.{ctrl}: unknown controller; valid: {', '.join(registry)}"
                )
            if not isinstance(table, Mapping):
                raise ValueError(
                    f"controllers.{ctrl}: must be a table of parameters; got {format_value(table)}"
                )
            valid = registry[ctrl].Params.field_names()
            params: dict[str, ParamValue] = {}
            for key, item in table.items():
                if key not in valid:
                    raise ValueError(
                        f"controllers.{ctrl}.{key}: unknown parameter of controller {ctrl!r}; "
                        f"valid: {', '.join(valid)}"
                    )
                scalar = _param_value(item)
                if scalar is not None:
                    params[key] = scalar
                    continue
                if isinstance(item, (list, tuple)):
                    entries = [_param_value(v) for v in item]
                    if all(e is not None for e in entries):
                        params[key] = [e for e in entries if e is not None]
                        continue
                raise ValueError(
                    f"controllers.{ctrl}.{key}: must be a finite number, bool, string or a "
                    f"list of them; got {format_value(item)}"
                )
            out[str(ctrl)] = params
        return out

    @classmethod
    def from_dict(
        cls,
        data: Mapping[str, Any],
        source: str | Path | None = None,
        overrides: Mapping[str, Any] | None = None,
    ) -> Scenario:
        """Validate a raw scenario table (as read from TOML), after applying ``overrides``.

        Args:
            data: the raw table; not modified.
            source: the file it came from (used in error messages and kept as
                :attr:`source`).
            overrides: dotted keys to values, as in :func:`load_scenario`.

        Raises:
            ConfigError: every validation problem, one line each, as
                ``<file>: <dotted.field>: <message>``.
        """
        label = Path(source).name if source is not None else "<scenario>"
        raw = _deep_copy(data)
        if not isinstance(raw, dict):
            raise ConfigError(f"{label}: a scenario must be a table, got {format_value(data)}")
        applied = _apply_overrides(raw, overrides or {}, label)
        try:
            scenario = cls.model_validate(raw)
        except ValidationError as exc:
            raise ConfigError(_format_errors(exc, label, applied)) from None
        scenario._source = None if source is None else str(source)
        return scenario

    @property
    def source(self) -> str | None:
        """The file this scenario was read from, or None."""
        return self._source

    @property
    def duration_s(self) -> float | None:
        """Total run time [s] (see :attr:`TaskSection.duration_s`)."""
        return self.task.duration_s

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able plain dict of the resolved scenario (robot path made absolute).

        ``Scenario.from_dict(s.to_dict()) == s``; :attr:`source` is not included.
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
        registry = _controller_registry()
        if name not in registry:
            raise ConfigError(f"unknown controller {name!r}; valid: {', '.join(registry)}")
        return _deep_copy(self.controllers.get(name, {}))

    def load_robot(self) -> RobotModel:
        """The :class:`~dualarm.robot.RobotModel` of ``[robot]``, with its carrier."""
        return self.robot.load()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(json.dumps(self.to_dict(), sort_keys=True))


# --- errors ---------------------------------------------------------------------------------


def _dotted(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _section_at(
    path: tuple[int | str, ...], task_kind: str = DEFAULT_TASK
) -> type[BaseModel] | None:
    """The section model at a location of the scenario table, or None.

    ``task`` resolves to the section of the task ``task_kind`` (the table's ``kind``).
    """
    model: type[BaseModel] = Scenario
    for part in path:
        if model is Scenario and part == "task":
            if task_kind not in TASKS:
                return None
            model = TASKS[task_kind].Section
            continue
        field = model.model_fields.get(str(part)) if isinstance(part, str) else None
        sub = field.annotation if field is not None else None
        if not (isinstance(sub, type) and issubclass(sub, BaseModel)):
            return None
        model = sub
    return model


def _without_task_tag(loc: tuple[int | str, ...]) -> tuple[tuple[int | str, ...], str]:
    """The error location without the task-kind tag pydantic inserts, and that kind."""
    if len(loc) >= 2 and loc[0] == "task" and loc[1] in TASKS:
        return ("task", *loc[2:]), str(loc[1])
    return loc, DEFAULT_TASK


def _related(key: str, where: str) -> bool:
    """Whether the dotted override ``key`` set the location ``where`` or a part of it."""
    if not where:
        return False
    return any(
        a == b or a.startswith(b + ".") or a.startswith(b + "[")
        for a, b in ((key, where), (where, key))
    )


def _format_errors(exc: ValidationError, label: str, applied: tuple[str, ...]) -> str:
    lines = []
    for err in exc.errors():
        loc, task_kind = _without_task_tag(tuple(err["loc"]))
        where = _dotted(loc)
        kind = err["type"]
        if kind == "extra_forbidden":
            section = _section_at(loc[:-1], task_kind)
            valid = ", ".join(section.model_fields) if section is not None else "?"
            table = f"[{_dotted(loc[:-1])}]" if loc[:-1] else "the top level"
            msg = f"unknown field; valid fields of {table}: {valid}"
        elif kind == "missing" and loc and isinstance(loc[-1], int):
            msg = f"missing entry: {_dotted(loc[:-1])} needs more than {loc[-1]} values"
        elif kind == "value_error":
            msg = str(err.get("ctx", {}).get("error", err["msg"]))
        else:
            msg = err["msg"]
            if kind not in ("missing",) and not isinstance(err.get("input"), (dict, Mapping)):
                msg += f" (got {format_value(err.get('input'))})"
        qualified = not where or msg.startswith(where)
        line = f"{label}: {msg}" if qualified else f"{label}: {where}: {msg}"
        hits = [k for k in applied if _related(k, where)]
        if hits:
            line += f" [set by override {', '.join(hits)}]"
        lines.append(line)
    head = f"invalid scenario {label} ({len(lines)} error{'s' if len(lines) != 1 else ''}):"
    return "\n  ".join([head, *lines])


# --- overrides ------------------------------------------------------------------------------


class Override(NamedTuple):
    """One ``--set key=value``: a dotted key and its parsed TOML value."""

    key: str
    value: Any


def parse_override(text: str) -> Override:
    """Parse ``"a.b.c=value"`` (the CLI's ``--set``) into ``(key, value)``.

    The value is read as a TOML value (``1.5``, ``200``, ``true``, ``"text"``, ``[0, 0, 1]``);
    anything that is not valid TOML is taken as a bare string (``robot.name=baxter``).

    Raises:
        ConfigError: no ``=``, an empty key or key part, or a line break in the value.
    """
    if "=" not in text:
        raise ConfigError(f"override {text!r} must be KEY=VALUE, e.g. task.box_mass_kg=5.0")
    key, raw = (s.strip() for s in text.split("=", 1))
    parts = key.split(".")
    if not key or any(not p.strip() for p in parts):
        raise ConfigError(
            f"override {text!r}: the key must be dotted field names, e.g. "
            "disturbance.vibration.amplitude_mps2"
        )
    if "\n" in raw or "\r" in raw:
        raise ConfigError(f"override {key!r}: the value must be on one line")
    key = ".".join(p.strip() for p in parts)
    try:
        value = tomllib.loads(f"value = {raw}")["value"]
    except tomllib.TOMLDecodeError:
        value = raw
    return Override(key, value)


def _valid_children(path: tuple[str, ...], task_kind: str) -> tuple[str, ...] | None:
    """The valid keys below a dotted path of the schema, or None when it is not a table."""
    section = _section_at(path, task_kind)
    if section is not None:
        return tuple(section.model_fields)
    if path == ("controllers",):
        return tuple(_controller_registry())
    if len(path) == 2 and path[0] == "controllers":
        registry = _controller_registry()
        if path[1] in registry:
            return registry[path[1]].Params.field_names()
    return None


def _apply_overrides(
    raw: dict[str, Any], overrides: Mapping[str, Any], label: str
) -> tuple[str, ...]:
    """Set each dotted key of ``overrides`` in ``raw`` (in place), checked against the schema.

    Returns the keys applied.
    """
    if not isinstance(overrides, Mapping):
        raise ConfigError(
            f"overrides must be a mapping of dotted keys to values, got {overrides!r}"
        )
    for key, value in overrides.items():
        if not isinstance(key, str) or not key:
            raise ConfigError(f"override key must be a non-empty dotted string, got {key!r}")
        parts = tuple(key.split("."))
        table = raw
        # an unknown task kind has no schema to check against: validation reports the kind
        unchecked = parts[0] == "task" and _task_kind(raw) not in TASKS
        for depth, part in enumerate(parts):
            valid = (part,) if unchecked else _valid_children(parts[:depth], _task_kind(raw))
            parent = ".".join(parts[:depth])
            if valid is None:
                raise ConfigError(
                    f"{label}: override {key!r}: {parent} is a value, not a table; set "
                    f"{parent!r} itself"
                )
            if part not in valid:
                where = f"[{parent}]" if parent else "the top level"
                raise ConfigError(
                    f"{label}: override {key!r}: unknown key {part!r}; valid keys of {where}: "
                    f"{', '.join(valid)}"
                )
            if depth == len(parts) - 1:
                table[part] = _deep_copy(value)
                break
            child = table.setdefault(part, {})
            if not isinstance(child, dict):
                raise ConfigError(
                    f"{label}: override {key!r}: {'.'.join(parts[: depth + 1])} in the file is "
                    f"{format_value(child)}, not a table"
                )
            table = child
    return tuple(overrides)


def _task_kind(raw: Mapping[str, Any]) -> str:
    task = raw.get("task")
    kind = task.get("kind", DEFAULT_TASK) if isinstance(task, Mapping) else DEFAULT_TASK
    return str(kind)


def _deep_copy(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _deep_copy(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_deep_copy(v) for v in value]
    return value


# --- loading --------------------------------------------------------------------------------


def list_scenarios() -> tuple[str, ...]:
    """Names of the scenarios shipped with the package, sorted."""
    return tuple(sorted(p.stem for p in SCENARIO_DIR.glob("*.toml")))


def _resolve_path(name_or_path: str | Path) -> Path:
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or text.endswith(".toml") or "/" in text or "\\" in text:
        path = Path(name_or_path).expanduser()
        if not path.is_file():
            raise ConfigError(f"scenario file not found: {path}")
        return path
    shipped = list_scenarios()
    if text not in shipped:
        raise ConfigError(
            f"unknown scenario {text!r}; shipped scenarios: {', '.join(shipped)}, or a path to "
            "a .toml file"
        )
    return SCENARIO_DIR / f"{text}.toml"


def load_scenario(name_or_path: str | Path, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Load a shipped scenario by name (see :func:`list_scenarios`) or a TOML file.

    Args:
        name_or_path: "paper-nominal", "paper-vibration", "baxter-handling", or a path to a
            ``.toml`` file.
        overrides: dotted keys to values, e.g. ``{"task.box_mass_kg": 5.0,
            "disturbance.vibration.amplitude_mps2": 0.8, "controllers.composite.gamma": 500.0}``,
            applied to the raw table before validation (use :func:`parse_override` for
            ``key=value`` text). A relative ``robot.name`` path in the file is resolved against
            the file's folder; one given as an override against the working directory.

    Raises:
        ConfigError: unknown name (listing the shipped ones), missing file, malformed TOML
            (file, line and column), an override key that is not a field (listing the valid
            keys at that level), or any invalid field (file, dotted field, allowed values).
    """
    path = _resolve_path(name_or_path)
    label = path.name
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{label}: malformed TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{label}: cannot read the scenario file: {exc}") from None
    robot = raw.get("robot")
    if isinstance(robot, dict) and isinstance(robot.get("name"), str):
        name = robot["name"]
        local = Path(name).expanduser()
        if local.suffix.lower() in (".urdf", ".xml") and not local.is_absolute():
            robot["name"] = str((path.resolve().parent / name).resolve())
    return Scenario.from_dict(raw, source=path, overrides=overrides)
