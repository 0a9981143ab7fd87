"""The Task protocol and the scenario table every task's ``[task]`` section builds on.

A task is what a run does with the robot, in the spirit of dm_control's ``Task``: it adds its
own parts to the MuJoCo world, sets its initial state, supplies the joint reference, records
its own channels each control step, may stop the run with a named reason, and computes its own
metrics. The loop (:mod:`dualarm.sim.loop`) knows no task beyond this protocol, and the plant
is the robot alone.

To add a task: one file with a ``Section`` (a :class:`TaskSection` with its own ``kind``) and a
class implementing :class:`Task`, plus its line in :data:`dualarm.tasks.registry.TASKS`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray
from pydantic import StrictStr, field_validator, model_validator

from dualarm._schema import NonNegativeReal, PositiveReal, Real, Section, format_value, is_number
from dualarm.config.gains import GainsFileBase
from dualarm.config.sections import PlannerSection
from dualarm.errors import ConfigError
from dualarm.sim.config import DisturbanceSection, SafetySection, TimingSection
from dualarm.sim.loop import LoopTask, Stop
from dualarm.sim.plant import Plant
from dualarm.tasks.box import BoxSpec
from dualarm.tasks.grasp import FrictionGrasp

if TYPE_CHECKING:
    from dualarm.dynamics import Dynamics
    from dualarm.robot.model import RobotModel
    from dualarm.sim.result import SimResult

__all__ = [
    "MIN_DURATION",
    "HeldObject",
    "JointValues",
    "MotionSection",
    "Stop",
    "Task",
    "TaskScenario",
    "TaskSection",
    "joint_configuration",
    "named_or_joints",
]

MIN_DURATION = "min"
"""A segment duration that asks for the shortest the planner allows."""

JointValues = StrictStr | tuple[Real, ...]
"""A named robot pose ("ready", "home") or one value per joint [rad or m]."""


class TaskSection(Section):
    """Base of every ``[task]`` table: ``kind`` names the task (a key of the task registry).

    Attributes:
        kind: the task, e.g. "handling" or "free_tracking".
    """

    kind: str


class MotionSection(TaskSection):
    """A task that moves through waypoints, resting at each: the timing fields they share.

    Attributes:
        segment_duration_s: one duration per segment [s], each > 0 or "min" (the shortest the
            planner allows at ``[planner] accel_scale``, so the limiting joint's reference
            reaches ``accel_scale * a_max``, or its velocity limit); a plain "min" means every
            segment; None: every segment as fast as the planner allows, as "min".
        dwell_s: rest [s] >= 0. A number rests that long at every intermediate waypoint (as
            ``plan_path(dwell=...)``); a list gives the rest at every waypoint (entry 0 before
            the first segment, the last entry holds the final pose at the end).
    """

    segment_duration_s: tuple[PositiveReal | Literal["min"], ...] | None = None
    dwell_s: NonNegativeReal | tuple[NonNegativeReal, ...] = 0.5

    @property
    def n_waypoints(self) -> int:
        """How many waypoints the task passes through (a subclass's ``waypoints``)."""
        return len(getattr(self, "waypoints", ()))

    @model_validator(mode="before")
    @classmethod
    def _min_for_every_segment(cls, data: Any) -> Any:
        if isinstance(data, Mapping) and data.get("segment_duration_s") == MIN_DURATION:
            waypoints = data.get("waypoints")
            if isinstance(waypoints, (list, tuple)) and len(waypoints) >= 2:
                data = {**data, "segment_duration_s": [MIN_DURATION] * (len(waypoints) - 1)}
        return data

    @field_validator("segment_duration_s", mode="before")
    @classmethod
    def _numbers_or_min(cls, value: Any) -> Any:
        if isinstance(value, (list, tuple)):
            for i, item in enumerate(value):
                if isinstance(item, str) and item != MIN_DURATION:
                    raise ValueError(
                        f"entry {i} is {item!r}: each entry is a duration [s] > 0 or "
                        f"{MIN_DURATION!r}"
                    )
        elif isinstance(value, str):
            raise ValueError(
                f"must be a list of durations [s] > 0 and/or {MIN_DURATION!r}, or {MIN_DURATION!r} "
                f"for every segment; got {value!r}"
            )
        return value

    @field_validator("dwell_s", mode="before")
    @classmethod
    def _dwell(cls, value: Any) -> float | tuple[float, ...]:
        def ok(v: Any) -> bool:
            return is_number(v) and math.isfinite(v) and v >= 0

        if ok(value):
            return float(value)
        if isinstance(value, (list, tuple)) and all(ok(v) for v in value):
            return tuple(float(v) for v in value)
        raise ValueError(
            "must be a rest time [s] >= 0 or a list of them (one per waypoint); got "
            f"{format_value(value)}"
        )

    @model_validator(mode="after")
    def _lengths_agree(self) -> MotionSection:
        k = self.n_waypoints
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
        k = self.n_waypoints
        if isinstance(self.dwell_s, tuple):
            return self.dwell_s
        return (0.0,) + (float(self.dwell_s),) * (k - 2) + (0.0,)

    @property
    def duration_s(self) -> float | None:
        """Total run time [s]: segment durations plus dwells.

        None when a segment is planned as fast as the limits allow (the length is then known
        only after planning).
        """
        given = self.segment_duration_s
        if given is None or any(isinstance(d, str) for d in given):
            return None
        return float(sum(float(d) for d in given) + sum(self.dwell_per_waypoint_s))

    def planner_durations(self) -> list[float | None] | None:
        """The segment durations as the planners take them: [s], None for "min"."""
        if self.segment_duration_s is None:
            return None
        return [None if isinstance(d, str) else float(d) for d in self.segment_duration_s]


def named_or_joints(value: Any) -> str | tuple[float, ...]:
    """Validate a named pose or a list of joint values (for a ``mode="before"`` validator)."""
    if isinstance(value, str) and value:
        return value
    if (
        isinstance(value, (list, tuple))
        and value
        and all(is_number(v) and math.isfinite(v) for v in value)
    ):
        return tuple(float(v) for v in value)
    raise ValueError(
        "must be a named robot pose (e.g. 'ready', 'home') or a non-empty list of finite "
        f"joint values [rad or m]; got {format_value(value)}"
    )


def joint_configuration(value: str | tuple[float, ...], robot: RobotModel, field: str) -> Any:
    """The joint configuration a named pose or a list of joint values gives, shape (nv,).

    Raises:
        ConfigError: unknown pose name (listing the robot's poses), wrong length, or a value
            outside the joint limits; the message names ``field``.
    """
    if isinstance(value, str):
        if value not in robot.poses:
            raise ConfigError(
                f"{field}: unknown pose {value!r} for robot {robot.name!r}; valid: "
                f"{', '.join(robot.poses)}, or a list of {robot.nv} joint values"
            )
        return np.array(robot.pose(value), dtype=float)
    q = np.array(value, dtype=float)
    if q.shape != (robot.nv,):
        raise ConfigError(
            f"{field} has {q.size} joint values; robot {robot.name!r} has {robot.nv} joints "
            f"({', '.join(robot.joint_names)})"
        )
    lim = robot.limits
    bad = np.flatnonzero((q < lim.q_min) | (q > lim.q_max))
    if bad.size:
        i = int(bad[0])
        raise ConfigError(
            f"{field}[{i}] ({robot.joint_names[i]}) = {q[i]:g} is outside "
            f"[{lim.q_min[i]:g}, {lim.q_max[i]:g}]"
        )
    return q


@dataclass(frozen=True, eq=False)
class HeldObject:
    """The object a task carries (:meth:`Task.held_object`).

    :mod:`dualarm.run` composes the grasp's layers from it; the video and the environments
    draw and observe it.

    Attributes:
        box: the object (size [m], mass [kg], centre of mass in its frame [m]).
        grasp: "left"/"right" -> the 4x4 pose of that tool frame in the object's frame, as
            the reference holds it.
        waypoints: the object's poses at the task's waypoints, shape (K, 4, 4) [m].
        friction: the friction grasp (pads, squeeze set-point, contact stiffness); None: the
            object is welded to both tools. With it, :mod:`dualarm.run` wraps the controller
            in the internal-force layer (unless the controller parameter ``internal_force``
            is false).
        velocity_projection_from_s: with the welds, from when the run feeds the controller
            the measured velocity projected onto the rigid grasp's constraint [s]
            (:class:`~dualarm.control.rigid_grasp.RigidGraspLayer`); None: never.
    """

    box: BoxSpec
    grasp: Mapping[str, NDArray[np.float64]]
    waypoints: NDArray[np.float64]
    friction: FrictionGrasp | None = None
    velocity_projection_from_s: float | None = None


class TaskScenario(Protocol):
    """What a task reads of a scenario (:class:`dualarm.scenario.Scenario` is one).

    A task owns its ``[task]`` table and reads the planner, safety, timing and disturbance
    sections it plans around; it sees no controller table.
    """

    @property
    def task(self) -> TaskSection:
        """The ``[task]`` table (the task's own ``Section``)."""
        ...

    @property
    def planner(self) -> PlannerSection:
        """``[planner]``: the mode and the fraction of a_max the reference may use."""
        ...

    @property
    def safety(self) -> SafetySection:
        """``[safety]``: the stops (the grip force limit, ...)."""
        ...

    @property
    def timing(self) -> TimingSection:
        """``[timing]``: physics and control periods, the settle."""
        ...

    @property
    def disturbance(self) -> DisturbanceSection:
        """``[disturbance]``: what shakes the base or changes the payload."""
        ...

    def load_robot(self) -> RobotModel:
        """The robot of ``[robot]``."""
        ...


@runtime_checkable
class Task(LoopTask, Protocol):
    """What a task provides: the loop's part (:class:`dualarm.sim.loop.LoopTask`) plus these.

    The loop's part: ``build(spec)``, ``initialize(plant, rng)``, ``reference``, ``q0``,
    ``channels``, ``after_step(plant, t_s)``, ``should_stop(plant, t_s)`` and ``info()``.
    Then ``from_scenario``, ``controller_model`` and ``metrics``, and three capabilities
    that :mod:`dualarm.run` and the tools read, each with a default here for a task that
    subclasses :class:`Task` (as the shipped ones do):

    - :meth:`held_object`: the object it carries and how it is held (default None: none);
    - :meth:`object_pose`: where that object is in the plant (default None);
    - :attr:`gains_path` and :meth:`controller_gains`: gains the task derives for its
      robot (default: no gains file, no gains: the scenario's ``[controllers.NAME]``).

    Attributes:
        kind: the registry name, as in the ``[task]`` table's ``kind``.
        Section: the ``[task]`` table this task reads.
        robot: the robot the task is planned for.
    """

    kind: ClassVar[str]
    Section: ClassVar[type[TaskSection]]
    robot: RobotModel

    @classmethod
    def from_scenario(cls, scenario: TaskScenario, robot: RobotModel | None = None) -> Task:
        """Build the task a scenario describes (planning included)."""
        ...

    def controller_model(self, payload_known: bool) -> Dynamics:
        """The dynamics the controller believes in (the task's payload when it is known)."""
        ...

    def metrics(self, result: SimResult) -> Mapping[str, float]:
        """The task's own metrics of a finished run (read from the result only)."""
        ...

    def held_object(self) -> HeldObject | None:
        """The object the task carries and its grasp, or None (this default) for none."""
        return None

    def object_pose(self, plant: Plant) -> NDArray[np.float64] | None:
        """The carried object's 4x4 world pose in the plant now, or None (this default)."""
        return None

    @property
    def gains_path(self) -> Path | None:
        """The robot's gains file the task derives its gains from, or None (this default)."""
        return None

    def controller_gains(self, controller: str, gains: GainsFileBase | None) -> dict[str, Any]:
        """Gains the task derives for ``controller`` from ``gains`` (:attr:`gains_path` read).

        The scenario's ``[controllers.NAME]`` keys and the run's ``controller_params`` go over
        them, key by key. This default derives none: ``{}``.
        """
        return {}
