"""Free-space synchronised tracking: every joint follows one multi-waypoint joint path.

No object: both arms (and the torso, if the robot has one) move together through joint
waypoints, each segment the paper's three-phase profile with every joint arriving at the same
time (:func:`dualarm.plan_path`). The task records both tool positions and reports how far the
tools strayed from where the reference puts them (forward kinematics of ``q_ref`` by
Pinocchio) and the final joint error.

This file is the whole task: its ``[task]`` table and the :class:`~dualarm.tasks.Task`; the
registry line in :mod:`dualarm.tasks.registry` makes it a scenario ``kind``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar, Literal

import mujoco
import numpy as np
from numpy.typing import NDArray
from pydantic import Field, field_validator

from dualarm.dynamics import Dynamics
from dualarm.errors import ConfigError
from dualarm.planning.path import PathTrajectory, plan_path
from dualarm.robot.model import RobotModel
from dualarm.sim.plant import Plant
from dualarm.sim.result import POSITION_COLUMNS, SimResult
from dualarm.tasks.base import (
    JointValues,
    MotionSection,
    Task,
    TaskScenario,
    joint_configuration,
    named_or_joints,
)

__all__ = ["FreeTrackingSection", "FreeTrackingTask"]

SIDES = ("left", "right")


class FreeTrackingSection(MotionSection):
    """``[task]`` with ``kind = "free_tracking"``: follow joint waypoints, no object.

    Attributes:
        waypoints: at least 2 joint configurations, each a named robot pose ("ready",
            "home") or one value per joint [rad or m]; the run starts at the first.
        (segment_duration_s, dwell_s: see :class:`~dualarm.tasks.base.MotionSection`.)
    """

    kind: Literal["free_tracking"] = "free_tracking"
    waypoints: tuple[JointValues, ...] = Field(min_length=2)

    @field_validator("waypoints", mode="before")
    @classmethod
    def _each_named_or_joints(cls, value: Any) -> tuple[str | tuple[float, ...], ...]:
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"must be a list of poses (names or joint lists); got {value!r}")
        return tuple(named_or_joints(v) for v in value)


class FreeTrackingTask(Task):
    """Track a synchronised joint path in free space (the :class:`~dualarm.tasks.Task`).

    Args:
        robot: the robot.
        trajectory: the joint reference.
    """

    kind: ClassVar[str] = "free_tracking"
    Section: ClassVar[type[FreeTrackingSection]] = FreeTrackingSection
    channels: Mapping[str, tuple[str, ...]] = {
        "tool_pos_left": POSITION_COLUMNS,
        "tool_pos_right": POSITION_COLUMNS,
    }

    def __init__(self, robot: RobotModel, trajectory: PathTrajectory) -> None:
        self.robot = robot
        self.trajectory = trajectory
        self._tool_ids: dict[str, int] = {}

    @classmethod
    def from_scenario(
        cls, scenario: TaskScenario, robot: RobotModel | None = None
    ) -> FreeTrackingTask:
        """Plan the scenario's joint waypoints with its planner settings.

        Raises:
            ConfigError: a waypoint names an unknown pose or has the wrong length.
            InfeasibleTrajectory: a waypoint outside the limits, or a segment duration
                shorter than the limits allow.
        """
        robot = robot or scenario.load_robot()
        section = scenario.task
        if not isinstance(section, FreeTrackingSection):
            raise ConfigError(
                f"FreeTrackingTask needs [task] kind = 'free_tracking', got kind {section.kind!r}"
            )
        waypoints = np.array(
            [
                joint_configuration(w, robot, f"task.waypoints[{i}]")
                for i, w in enumerate(section.waypoints)
            ]
        )
        dwell = section.dwell_s
        trajectory = plan_path(
            waypoints,
            robot.limits,
            dwell=dwell if isinstance(dwell, (int, float)) else list(dwell),
            mode=scenario.planner.mode,
            accel_scale=scenario.planner.accel_scale,
            durations=section.planner_durations(),
        )
        return cls(robot, trajectory)

    @property
    def reference(self) -> PathTrajectory:
        """The joint reference."""
        return self.trajectory

    @property
    def q0(self) -> NDArray[np.float64]:
        """The first waypoint."""
        return np.asarray(self.trajectory.sample(0.0).q, dtype=float)

    def info(self) -> dict[str, Any]:
        """The task's constants for the result."""
        return {"kind": self.kind}

    def controller_model(self, payload_known: bool) -> Dynamics:
        """The controller's belief: the robot (there is no payload to know)."""
        del payload_known
        return Dynamics(self.robot)

    def build(self, spec: mujoco.MjSpec) -> None:
        """Nothing to add: the robot moves in free space."""

    def initialize(self, plant: Plant, rng: np.random.Generator) -> None:
        """Find the tool bodies (nothing is drawn)."""
        del rng
        self._tool_ids = {s: plant.model.body(self.robot.tool_frames[s]).id for s in SIDES}

    def after_step(self, plant: Plant, t_s: float) -> dict[str, NDArray[np.float64]]:
        """Both tool positions [m] after the step (world frame, from the plant)."""
        xpos = plant.data.xpos
        return {f"tool_pos_{s}": xpos[self._tool_ids[s]].copy() for s in SIDES}

    def should_stop(self, plant: Plant, t_s: float) -> None:
        """Free tracking has no stop condition of its own."""
        return None

    def metrics(self, result: SimResult) -> dict[str, float]:
        """``tool_position_error_max_m`` and ``final_joint_error_max_rad``.

        ``tool_position_error_max_m``: the largest distance, over time and both tools, between
        a tool's position in the plant and its position at ``q_ref`` (Pinocchio forward
        kinematics) [m]. ``final_joint_error_max_rad``: ``max_j |q_j - q_ref_j|`` at the last
        recorded step [rad].
        """
        if result.n_steps == 0:
            return {
                "tool_position_error_max_m": float("nan"),
                "final_joint_error_max_rad": float("nan"),
            }
        dyn = Dynamics(self.robot)
        worst = 0.0
        for k in range(result.n_steps):
            poses = dyn.tool_poses(result.q_ref[k])
            for side in SIDES:
                actual = result.channels[f"tool_pos_{side}"][k]
                worst = max(worst, float(np.linalg.norm(actual - poses[side][:3, 3])))
        final = float(np.max(np.abs(result.q[-1] - result.q_ref[-1])))
        return {"tool_position_error_max_m": worst, "final_joint_error_max_rad": final}
