"""The cooperative handling task set up automatically for any loaded robot (``auto-handling``).

Everything the hand-written handling scenarios state is derived from the robot
(``docs/robots.md`` has the rules with their reasons):

1. Comfortable pose. ``x`` is taken as the robot's forward axis and ``z`` as up (REP 103). With
   the shoulders ``s_L, s_R`` (the first joint of each arm) at the robot's ready pose (else
   q = 0) and the reach ``L`` (the shorter arm's straight distance from shoulder to tool frame
   at q = 0), the tool points are placed ``0.5 L`` in front of the shoulders' midpoint and
   ``0.3 L`` below it, ``w = min(|s_L - s_R|, L)`` apart along the shoulder line; a
   position-only IK (a light posture task toward the ready pose, the joint limits less the
   margin) finds the pose. If the arms cannot get there, other heights are tried (-0.1, -0.5,
   +0.1 L); if none is reached, the robot's arms are too short for any box and
   :class:`~dualarm.errors.UnreachablePose` says so. With a table, heights whose box bottom is
   above z = 0 (the floor a table stands on) are tried first.
2. Box. Its width (y) is the distance between the tool frames at that pose; its depth (x)
   ``0.6 w`` and height (z) ``0.5 w``; the grasps are the tool poses there, in the box frame (the
   box's y axis from the right tool to the left one, z up). Its centre of mass is ``0.1 w``
   toward the left gripper (an uneven load, as the paper's).
3. Mass. ``payload_fraction`` of both arms' rated payload (the sidecar's ``payload_kg``), but
   never more than ``capacity_fraction`` of the static capacity at the comfortable pose (and
   that, without a rated payload): the heaviest box whose weight, shared by the two tools,
   every joint can hold on top of gravity,
   ``2 min_i (tau_max_i - |g_i|) / (|J_Lz,i| + |J_Rz,i|) / 9.81`` [kg]. With the default 0.25,
   the box takes a quarter of the torque left after gravity, the estimated a_max half of it
   (:mod:`dualarm.robot.accel_estimate`), and the feedback keeps a quarter.
4. Waypoints. Pick (the comfortable box pose), lift (``lift_fraction L`` up), carry
   (``carry_fraction L`` toward the left, at least far enough for the lowered box to clear the
   table), place (lowered again). Each is found by the dual-arm IK within the joint limits less
   ``limit_margin``, on the whole straight-line box path; when a path fails the lift and carry
   are halved, twice, before giving up. With a table, when no path clears it (or the box
   would be below the floor), the task is planned again without a table, and a decision
   says so.
5. Timing. Every segment at the shortest duration the planner allows at ``accel_scale``
   ("min"), but never shorter than ``min_segment_s``; or the durations given.
6. Gains. The robot's gains file (``data/gains/<name>-gains.toml``, or ``<stem>-gains.toml``
   beside a description file) for each controller it tunes; otherwise the controller's own
   default rule, scaled by the robot's inertia (PID: ``kp = M_ii omega_n^2``,
   ``kd = 2 zeta omega_n M_ii`` at the ready pose; the model-based laws act through M(q)), with
   a warning in the result's ``info["task"]["warnings"]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from pydantic import StrictBool

from dualarm._schema import NonNegativeReal, PositiveReal
from dualarm.config.gains import GAINS_DIR, GAINS_SUFFIX, GainsFileBase
from dualarm.dynamics import Dynamics
from dualarm.errors import ConfigError, UnreachablePose
from dualarm.planning.ik import DualArmIK
from dualarm.planning.task_path import BoxPathSegment, BoxPathTrajectory, plan_box_path
from dualarm.robot.loader import BUILTIN_ROBOTS
from dualarm.robot.model import RobotModel
from dualarm.tasks.base import MotionSection, TaskScenario
from dualarm.tasks.box import BoxSpec
from dualarm.tasks.handling import HandlingTask
from dualarm.tasks.table import check_clear_of_table, table_under_box

__all__ = [
    "AutoHandlingPlan",
    "AutoHandlingSection",
    "AutoHandlingTask",
    "comfortable_pose",
    "plan_auto_handling",
]

G = 9.81  # [m/s^2]
CENTRE_FORWARD = 0.5  # box centre in front of the shoulders, in reaches
CENTRE_HEIGHTS = (-0.3, -0.1, -0.5, 0.1)  # box centre heights tried, in reaches
DEPTH_PER_WIDTH = 0.6
HEIGHT_PER_WIDTH = 0.5
COM_PER_WIDTH = 0.1  # centre of mass toward the left gripper
TABLE_TOP_PER_FOOTPRINT = 0.3  # a narrow table, so a short carry clears it
CLEARANCE_M = 0.03  # beside the table: the lowered box's near wall this far from its edge
COMFORT_TOL_M = 1e-3
TABLE_FLOOR_M = 0.0  # a table stands on the base frame's z = 0 (see dualarm.tasks.table)
SHRINKS = (1.0, 0.5, 0.25)


class AutoHandlingSection(MotionSection):
    """``[task]`` with ``kind = "auto_handling"``: handling set up from the robot itself.

    Attributes:
        box_mass_kg: the box mass [kg] > 0, or "auto" (payload or capacity rule).
        payload_fraction: with a rated payload, the box weighs this fraction of both arms'.
        capacity_fraction: without one, this fraction of the static capacity.
        lift_fraction: lift height, in reaches of the shorter arm.
        carry_fraction: sideways carry, in reaches (at least what clears the table).
        limit_margin: every IK solution stays this far inside each position limit [rad or m].
        min_segment_s: the shortest segment when planned as fast as allowed [s].
        table: the box starts on a table under the pick pose (see the handling task).
        (segment_duration_s, dwell_s: see :class:`~dualarm.tasks.base.MotionSection`; four
        waypoints: pick, lift, carry, place.)
    """

    kind: Literal["auto_handling"] = "auto_handling"
    box_mass_kg: PositiveReal | Literal["auto"] = "auto"
    payload_fraction: PositiveReal = 0.5
    capacity_fraction: PositiveReal = 0.25
    lift_fraction: PositiveReal = 0.15
    carry_fraction: PositiveReal = 0.25
    limit_margin: NonNegativeReal = 0.05
    min_segment_s: PositiveReal = 1.0
    table: StrictBool = True
    dwell_s: NonNegativeReal | tuple[NonNegativeReal, ...] = (1.0, 0.5, 0.5, 1.0)

    @property
    def n_waypoints(self) -> int:
        """Pick, lift, carry, place."""
        return 4


@dataclass(frozen=True, eq=False)
class AutoHandlingPlan:
    """What :func:`plan_auto_handling` derived for a robot.

    Attributes:
        q_comfort: the comfortable pose (the pick configuration's seed), shape (nv,).
        reach_m: the shorter arm's reach L [m]; shoulder_distance_m: |s_L - s_R| [m].
        box: the box (size from the tool distance, mass from the rule).
        mass_rule: how the mass was chosen, one sentence.
        grasp: "left"/"right" -> 4x4 tool pose in the box frame.
        box_waypoints: pick, lift, carry, place, shape (4, 4, 4).
        trajectory: the planned joint reference through them.
        table: whether the box starts on a table under the pick pose.
        decisions: one sentence per choice.
    """

    q_comfort: NDArray[np.float64]
    reach_m: float
    shoulder_distance_m: float
    box: BoxSpec
    mass_rule: str
    grasp: dict[str, NDArray[np.float64]]
    box_waypoints: NDArray[np.float64]
    trajectory: BoxPathTrajectory
    table: bool
    decisions: list[str] = field(default_factory=list)


def _reference_pose(robot: RobotModel, margin: float) -> NDArray[np.float64]:
    """The ready pose (else q = 0), moved inside the limits less the margin."""
    q = robot.pose("ready") if "ready" in robot.poses else robot.pose("home")
    lim = robot.limits
    mid = 0.5 * (lim.q_min + lim.q_max)
    return np.clip(q, np.minimum(lim.q_min + margin, mid), np.maximum(lim.q_max - margin, mid))


def _shoulders_and_reach(
    robot: RobotModel, q: NDArray[np.float64]
) -> tuple[dict[str, NDArray[np.float64]], float]:
    """The shoulders (first arm joints) at ``q`` [m], and the shorter arm's reach [m].

    The reach is the straight distance from the shoulder to the tool frame at q = 0 (most
    descriptions have their arms stretched there; a folded zero pose gives a smaller, safe
    reach).
    """
    model = Dynamics(robot).model
    data = model.createData()
    shoulders, reaches = {}, []
    for pose, keep in ((np.zeros(robot.nv), False), (q, True)):
        pin.framesForwardKinematics(model, data, pose)
        for side in ("left", "right"):
            first = robot.joint_names[robot.groups[side][0]]
            shoulder = np.array(data.oMi[model.getJointId(first)].translation)
            if keep:
                shoulders[side] = shoulder
            else:
                tool = data.oMf[model.getFrameId(robot.tool_frames[side])].translation
                reaches.append(float(np.linalg.norm(np.asarray(tool) - shoulder)))
    return shoulders, min(reaches)


def comfortable_pose(
    robot: RobotModel, margin: float = 0.05, floor_z_m: float | None = None
) -> tuple[NDArray[np.float64], float, float, list[str]]:
    """The comfortable pose (module rule 1): (q, reach L [m], |s_L - s_R| [m], decisions).

    Args:
        robot: the robot.
        margin: the IK keeps this far inside every position limit [rad or m].
        floor_z_m: prefer box centres whose box bottom (height ``0.5 w``) is above this height
            (where a table can stand); the others are tried after them.

    Raises:
        UnreachablePose: no tried box centre can be reached: the arms are too short for any box
            in front of the robot (the message gives the reach and the shoulder distance).
    """
    q_ref = _reference_pose(robot, margin)
    shoulders, reach = _shoulders_and_reach(robot, q_ref)
    across = shoulders["left"] - shoulders["right"]
    distance = float(np.linalg.norm(across))
    y_axis = np.array([across[0], across[1], 0.0])
    if np.linalg.norm(y_axis) < 1e-9:
        raise UnreachablePose(
            f"auto-handling: robot {robot.name!r} has both shoulders at the same place "
            f"({np.round(shoulders['left'], 3).tolist()}), so no box lies between its arms"
        )
    y_axis /= np.linalg.norm(y_axis)
    x_axis = np.cross(y_axis, [0.0, 0.0, 1.0])
    width = min(distance, reach)
    middle = 0.5 * (shoulders["left"] + shoulders["right"])
    bottom = {h: middle[2] + h * reach - 0.5 * HEIGHT_PER_WIDTH * width for h in CENTRE_HEIGHTS}
    above = [h for h in CENTRE_HEIGHTS if floor_z_m is None or bottom[h] > floor_z_m]
    order = above + [h for h in CENTRE_HEIGHTS if h not in above]
    solver = DualArmIK(robot, np.eye(4), np.eye(4), limit_margin_rad=margin)
    best = math.inf
    for height in order:
        centre = middle + CENTRE_FORWARD * reach * x_axis + height * reach * np.array([0, 0, 1.0])
        targets = {"left": centre + 0.5 * width * y_axis, "right": centre - 0.5 * width * y_axis}
        q, residual = solver.reach_points(targets, q_ref)
        best = min(best, residual)
        if residual <= COMFORT_TOL_M:
            decision = (
                f"comfortable pose: tool points {width:.3g} m apart, {CENTRE_FORWARD * reach:.3g} "
                f"m in front of the shoulders and {height * reach:+.3g} m above them (reach "
                f"{reach:.3g} m, shoulders {distance:.3g} m apart)"
            )
            return q, reach, distance, [decision]
    raise UnreachablePose(
        f"auto-handling: the arms of robot {robot.name!r} are too short for any box: they reach "
        f"{reach:.3g} m from shoulders {distance:.3g} m apart, and no box of width "
        f"{width:.3g} m in front of them can be held within the joint limits (less "
        f"{margin:g}); best residual {best * 1e3:.3g} mm"
    )


def _box_frame(tools: dict[str, NDArray[np.float64]]) -> NDArray[np.float64]:
    p_l, p_r = tools["left"][:3, 3], tools["right"][:3, 3]
    across = p_l - p_r
    y_axis = np.array([across[0], across[1], 0.0])
    y_axis /= np.linalg.norm(y_axis)
    z_axis = np.array([0.0, 0.0, 1.0])
    box = np.eye(4)
    box[:3, :3] = np.column_stack([np.cross(y_axis, z_axis), y_axis, z_axis])
    box[:3, 3] = 0.5 * (p_l + p_r)
    return box


def _static_capacity_kg(robot: RobotModel, q: NDArray[np.float64]) -> float:
    """The heaviest box the two tools can hold at ``q`` on top of gravity [kg] (rule 3)."""
    dyn = Dynamics(robot)
    headroom = np.asarray(robot.limits.tau_max) - np.abs(dyn.gravity(q))
    lever = np.abs(dyn.frame_jacobian(q, "left")[2]) + np.abs(dyn.frame_jacobian(q, "right")[2])
    rows = lever > 1e-9
    force = float(np.min(headroom[rows] / lever[rows]))  # per tool [N]
    return 2.0 * force / G


def _box_mass(
    robot: RobotModel, section: AutoHandlingSection, q: NDArray[np.float64]
) -> tuple[float, str]:
    if section.box_mass_kg != "auto":
        return float(section.box_mass_kg), f"box mass given: {float(section.box_mass_kg):.3g} kg"
    capacity = _static_capacity_kg(robot, q)
    if capacity <= 0.0:
        raise UnreachablePose(
            f"auto-handling: robot {robot.name!r} cannot hold any box at its comfortable pose: "
            "a joint needs all its torque for gravity"
        )
    cap = section.capacity_fraction * capacity
    cap_text = (
        f"{section.capacity_fraction:g} of the static capacity {capacity:.3g} kg at "
        "the comfortable pose"
    )
    if robot.payload_kg is None:
        return cap, f"box mass {cap:.3g} kg: {cap_text} (no rated payload in the sidecar)"
    rated = section.payload_fraction * 2.0 * robot.payload_kg
    rated_text = (
        f"{section.payload_fraction:g} of both arms' rated payload ({robot.payload_kg:g} kg each)"
    )
    if rated <= cap:
        return rated, f"box mass {rated:.3g} kg: {rated_text}"
    return cap, (
        f"box mass {cap:.3g} kg: {cap_text}, less than {rated_text}, {rated:.3g} kg, "
        "which the description's torque limits cannot hold there"
    )


def _waypoints(pick: NDArray[np.float64], lift_m: float, carry_m: float) -> NDArray[np.float64]:
    """Pick, lift, carry (toward the box's +y), place."""
    up, left = pick[:3, 2], pick[:3, 1]
    poses = [pick.copy() for _ in range(4)]
    poses[1][:3, 3] += lift_m * up
    poses[2][:3, 3] += lift_m * up + carry_m * left
    poses[3][:3, 3] += carry_m * left
    return np.array(poses)


def _floored(
    traj: BoxPathTrajectory,
    floor_s: float,
    given: Sequence[float | None] | None,
    dwell: Sequence[float],
) -> BoxPathTrajectory:
    """``traj`` with each "min" segment (None in ``given``) at least ``floor_s`` long."""
    segments, t = [], float(dwell[0])
    for i, seg in enumerate(traj.segments):
        duration = seg.duration
        if given is None or given[i] is None:
            duration = max(duration, floor_s)
        segments.append(BoxPathSegment(t, duration, seg.spline, seg.u_knots, seg.q_knots))
        t += duration + float(dwell[i + 1])
    return BoxPathTrajectory(tuple(segments), traj.waypoints, t, traj.names, traj.accel_scale)


def _check_margin(robot: RobotModel, q_waypoints: NDArray[np.float64], margin: float) -> None:
    lim = robot.limits
    lo, hi = lim.q_min + margin, lim.q_max - margin
    bad = np.argwhere((q_waypoints < lo - 1e-9) | (q_waypoints > hi + 1e-9))
    if bad.size:
        k, i = (int(x) for x in bad[0])
        raise UnreachablePose(
            f"auto-handling: waypoint {k} puts joint {robot.joint_names[i]!r} at "
            f"{q_waypoints[k, i]:.4g}, within {margin:g} of its limits [{lim.q_min[i]:.4g}, "
            f"{lim.q_max[i]:.4g}]"
        )


def plan_auto_handling(
    robot: RobotModel, section: AutoHandlingSection, accel_scale: float = 0.8
) -> AutoHandlingPlan:
    """Derive the box, grasps, mass, waypoints and joint plan for ``robot`` (module rules).

    With ``section.table``, the box starts on a table if some path can lift it off and carry
    it clear within the limits; else the task is planned again without one (from the
    comfortable pose the arms prefer), and a decision says so.

    Raises:
        UnreachablePose: the arms are too short for any box, or no shrunk path can be held
            within the joint limits less the margin.
        InfeasibleTrajectory: a given segment duration is shorter than the limits allow.
    """
    if section.table:
        try:
            return _plan(robot, section, accel_scale, with_table=True, notes=[])
        except _NoTable as exc:
            note = f"no table: {exc}; the box is held from the start"
            return _plan(robot, section, accel_scale, with_table=False, notes=[note])
    return _plan(robot, section, accel_scale, with_table=False, notes=[])


class _NoTable(UnreachablePose):
    """No table can be used (the pick pose is too low, or no path clears it)."""


def _plan(
    robot: RobotModel,
    section: AutoHandlingSection,
    accel_scale: float,
    with_table: bool,
    notes: list[str],
) -> AutoHandlingPlan:
    margin = float(section.limit_margin)
    floor = TABLE_FLOOR_M if with_table else None
    q_c, reach, distance, decisions = comfortable_pose(robot, margin, floor)
    tools = Dynamics(robot).tool_poses(q_c)
    box_pose = _box_frame(tools)
    grasp = {side: np.linalg.inv(box_pose) @ tools[side] for side in ("left", "right")}
    width = float(np.linalg.norm(tools["left"][:3, 3] - tools["right"][:3, 3]))
    mass, mass_rule = _box_mass(robot, section, q_c)
    box = BoxSpec(
        (DEPTH_PER_WIDTH * width, width, HEIGHT_PER_WIDTH * width),
        mass,
        (0.0, COM_PER_WIDTH * width, 0.0),
    )
    decisions.append(
        f"box {box.size_m[0]:.3g} x {box.size_m[1]:.3g} x {box.size_m[2]:.3g} m (width: the "
        "tool distance at the comfortable pose); " + mass_rule
    )
    bottom = float(box_pose[2, 3] - 0.5 * box.size_m[2])
    if with_table and bottom <= TABLE_FLOOR_M:
        raise _NoTable(
            f"the box's bottom at the pick pose (z = {bottom:.3g} m) is not above the base "
            f"frame's z = {TABLE_FLOOR_M:g} m, the floor a table stands on"
        )
    ik = DualArmIK(robot, grasp["left"], grasp["right"], limit_margin_rad=margin)
    path = _PathSearch(robot, section, ik, box, box_pose, reach, q_c, accel_scale)
    failure: Exception | None = None
    for shrink in SHRINKS:
        try:
            traj, waypoints, note = path.plan(with_table, shrink)
        except UnreachablePose as exc:
            failure = exc
            continue
        decisions += [*notes, note]
        return AutoHandlingPlan(
            q_c, reach, distance, box, mass_rule, grasp, waypoints, traj, with_table, decisions
        )
    if with_table:
        raise _NoTable(f"no path that lifts the box off a table and clears it holds ({failure})")
    raise UnreachablePose(
        f"auto-handling: robot {robot.name!r} cannot carry the {box.size_m[1]:.3g} m box along "
        f"any of the tried paths (lift and carry shrunk to {SHRINKS[-1]:g}): {failure}"
    )


@dataclass(frozen=True, eq=False)
class _PathSearch:
    """One try at the waypoints and the joint plan, for a shrink factor of lift and carry."""

    robot: RobotModel
    section: AutoHandlingSection
    ik: DualArmIK
    box: BoxSpec
    box_pose: NDArray[np.float64]
    reach: float
    q_seed: NDArray[np.float64]
    accel_scale: float

    def plan(
        self, with_table: bool, shrink: float
    ) -> tuple[BoxPathTrajectory, NDArray[np.float64], str]:
        section, box = self.section, self.box
        lift = shrink * section.lift_fraction * self.reach
        carry = shrink * section.carry_fraction * self.reach
        table_top = TABLE_TOP_PER_FOOTPRINT * np.asarray(box.size_m[:2])
        if with_table:
            lift = max(lift, 0.05)
            carry = max(carry, 0.5 * (table_top[1] + box.size_m[1]) + CLEARANCE_M)
        waypoints = _waypoints(self.box_pose, lift, carry)
        if with_table:
            table = table_under_box(box, waypoints[0], tuple(table_top))
            check_clear_of_table(table, box, waypoints)
        dwell = section.dwell_per_waypoint_s
        given = section.planner_durations()
        traj = plan_box_path(
            self.ik,
            list(waypoints),
            self.q_seed,
            self.robot.limits,
            dwell=list(dwell),
            accel_scale=self.accel_scale,
            durations=given,
        )
        margin = float(section.limit_margin)
        _check_margin(self.robot, traj.waypoints, margin)
        note = (
            f"waypoints: lift {lift:.3g} m, carry {carry:.3g} m toward the left, place "
            f"(IK within the joint limits less {margin:g})"
        )
        return _floored(traj, section.min_segment_s, given, dwell), waypoints, note


def _gains_file(robot: RobotModel) -> Path | None:
    if robot.name in BUILTIN_ROBOTS:
        path = GAINS_DIR / f"{robot.name}{GAINS_SUFFIX}"
    else:
        path = robot.description_path.with_name(f"{robot.description_path.stem}{GAINS_SUFFIX}")
    return path if path.is_file() else None


class AutoHandlingTask(HandlingTask):
    """The handling task, its box, grasps, mass, waypoints and gains derived from the robot.

    Attributes:
        plan: what was derived (:class:`AutoHandlingPlan`).
        warnings: what the user should know (default gains, the robot's own warnings).
    """

    kind: ClassVar[str] = "auto_handling"
    Section: ClassVar[type[AutoHandlingSection]] = AutoHandlingSection  # type: ignore[assignment]

    def __init__(
        self, robot: RobotModel, plan: AutoHandlingPlan, grip_force_limit_n: float
    ) -> None:
        table_spec = None
        if plan.table:
            top = TABLE_TOP_PER_FOOTPRINT * np.asarray(plan.box.size_m[:2])
            table_spec = table_under_box(plan.box, plan.box_waypoints[0], tuple(top))
        super().__init__(
            robot,
            plan.box,
            plan.grasp,
            plan.box_waypoints,
            plan.trajectory,
            grip_force_limit_n,
            table_spec,
        )
        self.plan = plan
        self.warnings: list[str] = []

    @classmethod
    def from_scenario(
        cls, scenario: TaskScenario, robot: RobotModel | None = None
    ) -> AutoHandlingTask:
        """Derive the task for the scenario's robot (:func:`plan_auto_handling`)."""
        robot = robot or scenario.load_robot()
        section = scenario.task
        if not isinstance(section, AutoHandlingSection):
            raise ConfigError(
                f"AutoHandlingTask needs [task] kind = 'auto_handling', got kind {section.kind!r}"
            )
        plan = plan_auto_handling(robot, section, scenario.planner.accel_scale)
        return cls(robot, plan, scenario.safety.grip_force_limit_n)

    @property
    def gains_path(self) -> Path | None:
        """The robot's gains file, or None when it has none.

        ``data/gains/<name>-gains.toml`` for a built-in robot, ``<stem>-gains.toml`` beside a
        description file.
        """
        return _gains_file(self.robot)

    def controller_gains(self, controller: str, gains: GainsFileBase | None) -> dict[str, Any]:
        """The robot's gains for ``controller``, or {} (the default rule) with a warning.

        ``gains`` is the gains file read from :attr:`gains_path` (None without one).

        Raises:
            ConfigError: the gains file is for another robot.
        """
        path = self.gains_path
        if gains is not None and path is not None:
            mine = gains.robot == self.robot.name or (
                (path.parent / gains.robot).resolve() == self.robot.description_path.resolve()
            )
            if not mine:
                raise ConfigError(
                    f"the gains file given for {path.name} is for robot {gains.robot!r}, not "
                    f"{self.robot.name!r} ({self.robot.description_path.name})"
                )
            table = gains.controllers.get(controller)
            if table:
                return dict(table)
        where = path.name if path is not None else "no gains file"
        warning = (
            f"no tuned {controller} gains for robot {self.robot.name!r} ({where}): the "
            "controller's default rule, scaled by the robot's inertia, is used"
        )
        if warning not in self.warnings:
            self.warnings.append(warning)
        return {}

    def info(self) -> dict[str, Any]:
        """The handling task's constants plus what was derived, and the warnings."""
        box = self.plan.box
        return {
            **super().info(),
            "box_size_m": list(box.size_m),
            "box_mass_kg": box.mass_kg,
            "reach_m": self.plan.reach_m,
            "decisions": list(self.plan.decisions),
            "warnings": list(self.warnings),
        }
