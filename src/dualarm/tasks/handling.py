"""The cooperative handling task (paper section 4): box waypoints -> joint waypoints -> plan.

Both grippers hold one box. The scenario gives box poses (pick, lift, carry, lower, place);
the dual-arm IK turns each into a joint configuration in which both tool frames hold the same
box, each seeded from the previous one. Between waypoints the box moves on a straight line
(slerp in orientation) with IK on every knot, timed by the three-phase profile of the path
parameter (``plan_box_path``), so the closed chain is respected along the whole motion and all
joints arrive together (see :mod:`dualarm.planning.task_path` for why not ``plan_path``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dualarm.planning.ik import DualArmIK, pose_from_xyzrpy
from dualarm.planning.task_path import BoxPathTrajectory, plan_box_path
from dualarm.robot.model import RobotModel
from dualarm.sim.plant import BoxSpec

if TYPE_CHECKING:
    from dualarm.tasks.scenario import Scenario

__all__ = ["HandlingTask", "box_pose_vector", "build_handling_task", "controller_model"]


def _vec3(values: Any) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in values)
    return (x, y, z)


def box_pose_vector(pose: NDArray[np.float64]) -> NDArray[np.float64]:
    """(x, y, z, qw, qx, qy, qz) of a 4x4 pose."""
    import mujoco

    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(pose[:3, :3]).reshape(9))
    return np.concatenate([pose[:3, 3], quat])


@dataclass(frozen=True, eq=False)
class HandlingTask:
    """Everything the handling run needs that does not depend on the controller.

    Attributes:
        robot: the robot.
        box: the held object.
        grasp_left, grasp_right: 4x4 tool poses in the box frame.
        box_waypoints: 4x4 box poses, shape (K, 4, 4).
        joint_waypoints: IK solutions, shape (K, nv).
        trajectory: the synchronised joint reference.
        box_target: the place pose as (x, y, z, qw, qx, qy, qz).
    """

    robot: RobotModel
    box: BoxSpec
    grasp_left: NDArray[np.float64]
    grasp_right: NDArray[np.float64]
    box_waypoints: NDArray[np.float64]
    joint_waypoints: NDArray[np.float64]
    trajectory: BoxPathTrajectory
    box_target: NDArray[np.float64]

    @property
    def q0(self) -> NDArray[np.float64]:
        """The initial joint configuration (the pick pose)."""
        return self.joint_waypoints[0]


def build_handling_task(scenario: Scenario, robot: RobotModel | None = None) -> HandlingTask:
    """IK on the scenario's box waypoints, then the synchronised joint plan.

    Raises:
        UnreachablePose: a box waypoint cannot be held within the joint limits.
        InfeasibleTrajectory: a segment duration is shorter than the limits allow.
    """
    robot = robot or scenario.load_robot()
    task = scenario.task
    grasp_left = pose_from_xyzrpy(task.grasp_left)
    grasp_right = None if task.grasp_right is None else pose_from_xyzrpy(task.grasp_right)
    ik = DualArmIK(robot, grasp_left, grasp_right)
    seed = task.start_configuration(robot)
    planner = scenario.planner
    trajectory = plan_box_path(
        ik,
        [list(w) for w in task.waypoints],
        np.asarray(seed, dtype=float),
        robot.limits,
        dwell=task.dwell_s if isinstance(task.dwell_s, (int, float)) else list(task.dwell_s),
        accel_scale=planner.accel_scale,
        durations=None if task.segment_duration_s is None else list(task.segment_duration_s),
    )
    box_poses = np.array([pose_from_xyzrpy(w) for w in task.waypoints])
    return HandlingTask(
        robot=robot,
        box=BoxSpec(_vec3(task.box_size_m), float(task.box_mass_kg), _vec3(task.box_com_offset_m)),
        grasp_left=ik.grasp["left"],
        grasp_right=ik.grasp["right"],
        box_waypoints=box_poses,
        joint_waypoints=trajectory.waypoints,
        trajectory=trajectory,
        box_target=box_pose_vector(box_poses[-1]),
    )


def controller_model(task: HandlingTask, payload_known: bool) -> Any:
    """The dynamics the controller believes in: the robot, plus the box when it is known.

    A known box is split between the two tool frames: each carries half its mass at the box's
    centre of mass, expressed in that tool's frame (exact for the static load of a centred box;
    an approximation of the closed chain otherwise).
    """
    from dualarm.dynamics import Dynamics

    dyn = Dynamics(task.robot)
    if not payload_known:
        return dyn
    com_box = np.append(np.asarray(task.box.com_offset_m, float), 1.0)
    for side, grasp in (("left", task.grasp_left), ("right", task.grasp_right)):
        com_tool = (np.linalg.inv(grasp) @ com_box)[:3]
        dyn = dyn.with_payload(0.5 * task.box.mass_kg, frame=side, com_offset_m=com_tool)
    return dyn
