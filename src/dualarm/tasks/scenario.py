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
from typing import TYPE_CHECKING, Annotated, Any, Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    StrictBool,
    StrictInt,
    StrictStr,
    ValidationError,
    field_validator,
    model_validator,
)

from dualarm.errors import ConfigError
from dualarm.robot.loader import BUILTIN_ROBOTS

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

_DT_MULTIPLE_RTOL = 1e-9

# Scalar types. Strict: a TOML string or bool is never silently read as a number. Ints are
# accepted where floats are expected (TOML ``5`` for ``5.0``); NaN and infinity are rejected.
Real = Annotated[float, Field(strict=True, allow_inf_nan=False)]
PositiveReal = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0)]
NonNegativeReal = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]
Vector3 = tuple[Real, Real, Real]
Pose6 = tuple[Real, Real, Real, Real, Real, Real]
ParamValue = bool | int | float | str | list[bool | int | float | str]


class _Section(BaseModel):
    """Base of every scenario table: unknown keys are errors, instances are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _fmt(value: Any) -> str:
    """A short, readable rendering of an input value for error messages."""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return repr(value)


class RobotSection(_Section):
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


class TaskSection(_Section):
    """``[task]``: the cooperative handling task (paper section 4).

    Attributes:
        box_size_m: box edge lengths along its x, y, z axes [m], each > 0.
        box_mass_kg: box mass [kg], > 0.
        box_com_offset_m: centre of mass in the box frame [m] (+y points toward the left
            gripper, so a positive y loads the left arm more).
        grasp_left: pose of the left tool frame in the box frame, ``[x, y, z, roll, pitch,
            yaw]`` [m, rad] with R = Rz(yaw) Ry(pitch) Rx(roll).
        grasp_right: the same for the right tool; None mirrors the left grasp through the
            box's x-z plane (:func:`dualarm.planning.ik.mirror_grasp`).
        start_pose: a named robot pose ("ready", "home") or joint values [rad or m]: the IK
            seed, so the run starts in this configuration's neighbourhood.
        waypoints: box poses ``[x, y, z, roll, pitch, yaw]`` [m, rad] in the world frame, at
            least 2: the first is the pick pose where the run starts, the last the place pose.
        segment_duration_s: one duration per segment [s], each > 0; None: each segment as fast
            as the planner allows.
        dwell_s: rest [s] >= 0. A number rests that long at every intermediate waypoint (as
            ``plan_path(dwell=...)``); a list gives the rest at every waypoint (entry 0 before
            the first segment, the last entry holds the place pose at the end).
    """

    box_size_m: tuple[PositiveReal, PositiveReal, PositiveReal]
    box_mass_kg: PositiveReal
    box_com_offset_m: Vector3
    grasp_left: Pose6
    grasp_right: Pose6 | None = None
    start_pose: StrictStr | tuple[Real, ...] = "ready"
    waypoints: tuple[Pose6, ...] = Field(min_length=2)
    segment_duration_s: tuple[PositiveReal, ...] | None = None
    dwell_s: NonNegativeReal | tuple[NonNegativeReal, ...] = 0.5

    @field_validator("start_pose", mode="before")
    @classmethod
    def _named_or_joints(cls, value: Any) -> str | tuple[float, ...]:
        if isinstance(value, str) and value:
            return value
        if (
            isinstance(value, (list, tuple))
            and value
            and all(_is_number(v) and math.isfinite(v) for v in value)
        ):
            return tuple(float(v) for v in value)
        raise ValueError(
            "must be a named robot pose (e.g. 'ready', 'home') or a non-empty list of finite "
            f"joint values [rad or m]; got {_fmt(value)}"
        )

    @field_validator("dwell_s", mode="before")
    @classmethod
    def _dwell(cls, value: Any) -> float | tuple[float, ...]:
        def ok(v: Any) -> bool:
            return _is_number(v) and math.isfinite(v) and v >= 0

        if ok(value):
            return float(value)
        if isinstance(value, (list, tuple)) and all(ok(v) for v in value):
            return tuple(float(v) for v in value)
        raise ValueError(
            f"must be a rest time [s] >= 0 or a list of them (one per waypoint); got {_fmt(value)}"
        )

    @model_validator(mode="after")
    def _lengths_agree(self) -> TaskSection:
        k = len(self.waypoints)
        if self.segment_duration_s is not None and len(self.segment_duration_s) != k - 1:
            raise ValueError(
                f"task.segment_duration_s has {len(self.segment_duration_s)} entries; it needs "
                f"one per segment: len(task.waypoints) - 1 = {k - 1}"
            )
        if isinstance(self.dwell_s, tuple) and len(self.dwell_s) != k:
            raise ValueError(
                f"task.dwell_s has {len(self.dwell_s)} entries; a list needs one per waypoint: "
                f"len(task.waypoints) = {k} (or give one number for every intermediate "
                "waypoint)"
            )
        return self

    @property
    def dwell_per_waypoint_s(self) -> tuple[float, ...]:
        """Rest at each waypoint [s], one entry per waypoint.

        A single number rests at the intermediate waypoints only, as ``plan_path`` does.
        """
        k = len(self.waypoints)
        if isinstance(self.dwell_s, tuple):
            return self.dwell_s
        return (0.0,) + (float(self.dwell_s),) * (k - 2) + (0.0,)

    @property
    def duration_s(self) -> float | None:
        """Total run time [s]: segment durations plus dwells.

        None when the segments are planned as fast as the limits allow (the length is then
        known only after planning).
        """
        if self.segment_duration_s is None:
            return None
        return float(sum(self.segment_duration_s) + sum(self.dwell_per_waypoint_s))

    def start_configuration(self, robot: RobotModel) -> NDArray[np.float64]:
        """The joint configuration ``start_pose`` names for ``robot``, shape (nv,).

        Raises:
            ConfigError: unknown pose name (listing the robot's poses), wrong length, or a
                value outside the joint limits.
        """
        if isinstance(self.start_pose, str):
            if self.start_pose not in robot.poses:
                raise ConfigError(
                    f"task.start_pose: unknown pose {self.start_pose!r} for robot "
                    f"{robot.name!r}; valid: {', '.join(robot.poses)}, or a list of "
                    f"{robot.nv} joint values"
                )
            return np.array(robot.pose(self.start_pose), dtype=float)
        q = np.array(self.start_pose, dtype=float)
        if q.shape != (robot.nv,):
            raise ConfigError(
                f"task.start_pose has {q.size} joint values; robot {robot.name!r} has "
                f"{robot.nv} joints ({', '.join(robot.joint_names)})"
            )
        lim = robot.limits
        bad = np.flatnonzero((q < lim.q_min) | (q > lim.q_max))
        if bad.size:
            i = int(bad[0])
            raise ConfigError(
                f"task.start_pose[{i}] ({robot.joint_names[i]}) = {q[i]:g} is outside "
                f"[{lim.q_min[i]:g}, {lim.q_max[i]:g}]"
            )
        return q


class VibrationSection(_Section):
    """``[disturbance.vibration]``: base vibration ``a_base(t) = A sin(2 pi f t) d``.

    Attributes:
        amplitude_mps2: A [m/s^2] >= 0 (0 switches the vibration off).
        frequency_hz: f [Hz] > 0.
        direction: d in the world frame, any nonzero length (normalised when used, kept as
            given here; see :attr:`unit_direction`).
    """

    amplitude_mps2: NonNegativeReal = 0.0
    frequency_hz: PositiveReal = 5.0
    direction: Vector3 = (0.0, 0.0, 1.0)

    @field_validator("direction")
    @classmethod
    def _nonzero(cls, value: tuple[float, float, float]) -> tuple[float, float, float]:
        if math.hypot(*value) <= 1e-12:
            raise ValueError(f"must have a nonzero length; got {_fmt(value)}")
        return value

    @property
    def unit_direction(self) -> tuple[float, float, float]:
        """``direction`` scaled to unit length."""
        n = math.hypot(*self.direction)
        x, y, z = (c / n for c in self.direction)
        return (x, y, z)


class DisturbanceSection(_Section):
    """``[disturbance]``: disturbances acting on the plant (only ``vibration`` so far)."""

    vibration: VibrationSection = VibrationSection()


class MismatchSection(_Section):
    """``[mismatch]``: how the plant differs from the controller's model.

    Attributes:
        payload_known: whether the controller's model includes the box.
        mass_scale_range: (low, high), 0 < low <= high: the plant's link masses and inertias
            are scaled by seeded random factors drawn from this range.
        viscous_damping_nms: viscous joint friction in the plant [N m s/rad] >= 0.
        coulomb_friction_nm: Coulomb joint friction in the plant [N m] >= 0.
    """

    payload_known: StrictBool = False
    mass_scale_range: tuple[PositiveReal, PositiveReal] = (0.9, 1.1)
    viscous_damping_nms: NonNegativeReal = 0.0
    coulomb_friction_nm: NonNegativeReal = 0.0

    @field_validator("mass_scale_range")
    @classmethod
    def _ordered(cls, value: tuple[float, float]) -> tuple[float, float]:
        if value[0] > value[1]:
            raise ValueError(f"must be (low, high) with 0 < low <= high; got {_fmt(value)}")
        return value


class SensingSection(_Section):
    """``[sensing]``: what the controller measures.

    Attributes:
        encoder_noise_rad: standard deviation of the joint angle noise [rad] >= 0.
        velocity_filter_hz: cutoff [Hz] > 0 of the first-order low-pass filter on the
            finite-difference velocity.
        delay_steps: measurement delay in control periods, >= 0.
    """

    encoder_noise_rad: NonNegativeReal = 1e-5
    velocity_filter_hz: PositiveReal = 50.0
    delay_steps: Annotated[StrictInt, Field(ge=0)] = 0


class TimingSection(_Section):
    """``[timing]``: physics step and control period (a whole number of physics steps).

    Attributes:
        physics_dt_s: MuJoCo time step [s] > 0.
        control_dt_s: control period [s] > 0, an integer multiple of ``physics_dt_s``.
        settle_s: the controller holds the start pose this long before t = 0 [s] >= 0,
            simulated but not recorded: the run starts from the robot holding the box at
            rest, as the paper's task does, not from the instant its weight appears.
    """

    physics_dt_s: PositiveReal = 0.0005
    control_dt_s: PositiveReal = 0.001
    settle_s: NonNegativeReal = 2.0

    @model_validator(mode="after")
    def _control_spans_whole_steps(self) -> TimingSection:
        n = round(self.control_dt_s / self.physics_dt_s)
        if n < 1 or abs(self.control_dt_s - n * self.physics_dt_s) > (
            _DT_MULTIPLE_RTOL * self.control_dt_s
        ):
            raise ValueError(
                f"timing.control_dt_s = {self.control_dt_s:g} is not a multiple of "
                f"timing.physics_dt_s = {self.physics_dt_s:g} (ratio "
                f"{self.control_dt_s / self.physics_dt_s:.6g}); the control period must be a "
                "whole number (>= 1) of physics steps"
            )
        return self

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.control_dt_s / self.physics_dt_s)


class PlannerSection(_Section):
    """``[planner]``: the synchronised three-phase planner.

    Attributes:
        mode: "min_accel" (least acceleration that arrives on time) or "fixed_accel".
        accel_scale: fraction of ``a_max`` the reference may use, in (0, 1].
    """

    mode: Literal["min_accel", "fixed_accel"] = "min_accel"
    accel_scale: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1)] = 0.8


class SafetySection(_Section):
    """``[safety]``: conditions that stop a run (a trial that stops is not *placed*).

    Attributes:
        accel_stop_ratio: stop when a measured |a| exceeds this times ``a_max``; > 1.
        torque_saturation_stop_s: stop when a joint torque stays saturated this long [s] > 0.
        grip_force_limit_n: stop when a gripper force exceeds this slip limit [N] > 0.
    """

    accel_stop_ratio: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=1)] = 1.5
    torque_saturation_stop_s: PositiveReal = 0.1
    grip_force_limit_n: PositiveReal = 200.0


class SuccessSection(_Section):
    """``[success]``: when a placed box counts as *correct*.

    Attributes:
        position_tol_m: final box position error tolerance [m] > 0.
        orientation_tol_deg: final box orientation error tolerance [deg] > 0.
    """

    position_tol_m: PositiveReal = 0.005
    orientation_tol_deg: PositiveReal = 1.0


def _controller_registry() -> dict[str, Any]:
    from dualarm.control import CONTROLLERS

    return dict(CONTROLLERS)


def _param_value(value: Any) -> bool | int | float | str | None:
    """A TOML scalar as a controller parameter value, or None when it is not one."""
    if isinstance(value, (bool, str, int)):
        return value
    if isinstance(value, float) and math.isfinite(value):
        return value
    return None


class Scenario(_Section):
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
    task: TaskSection
    disturbance: DisturbanceSection = DisturbanceSection()
    mismatch: MismatchSection = MismatchSection()
    sensing: SensingSection = SensingSection()
    timing: TimingSection = TimingSection()
    planner: PlannerSection = PlannerSection()
    safety: SafetySection = SafetySection()
    success: SuccessSection = SuccessSection()
    controllers: dict[str, dict[str, ParamValue]] = {}

    _source: str | None = PrivateAttr(default=None)

    @field_validator("controllers", mode="before")
    @classmethod
    def _known_controllers(cls, value: Any) -> dict[str, dict[str, ParamValue]]:
        if not isinstance(value, Mapping):
            raise ValueError(f"must be a table of controller tables; got {_fmt(value)}")
        registry = _controller_registry()
        out: dict[str, dict[str, ParamValue]] = {}
        for ctrl, table in value.items():
            if ctrl not in registry:
                raise ValueError(
                    f"controllers.{ctrl}: unknown controller; valid: {', '.join(registry)}"
                )
            if not isinstance(table, Mapping):
                raise ValueError(
                    f"controllers.{ctrl}: must be a table of parameters; got {_fmt(table)}"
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
                    f"list of them; got {_fmt(item)}"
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
            raise ConfigError(f"{label}: a scenario must be a table, got {_fmt(data)}")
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


def _section_at(path: tuple[int | str, ...]) -> type[BaseModel] | None:
    """The section model at a location of the scenario table, or None."""
    model: type[BaseModel] = Scenario
    for part in path:
        field = model.model_fields.get(str(part)) if isinstance(part, str) else None
        sub = field.annotation if field is not None else None
        if not (isinstance(sub, type) and issubclass(sub, BaseModel)):
            return None
        model = sub
    return model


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
        loc = tuple(err["loc"])
        where = _dotted(loc)
        kind = err["type"]
        if kind == "extra_forbidden":
            section = _section_at(loc[:-1])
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
                msg += f" (got {_fmt(err.get('input'))})"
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


def _valid_children(path: tuple[str, ...]) -> tuple[str, ...] | None:
    """The valid keys below a dotted path of the schema, or None when it is not a table."""
    section = _section_at(path)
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
        for depth, part in enumerate(parts):
            valid = _valid_children(parts[:depth])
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
                    f"{_fmt(child)}, not a table"
                )
            table = child
    return tuple(overrides)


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
