"""The cooperative handling task (paper section 4): box waypoints -> joint waypoints -> plan.

Both grippers hold one box. The scenario gives box poses (pick, lift, carry, lower, place);
the dual-arm IK turns each into a joint configuration in which both tool frames hold the same
box, each seeded from the previous one. Between waypoints the box moves on a straight line
(slerp in orientation) with IK on every knot, timed by the three-phase profile of the path
parameter (``plan_box_path``), so the closed chain is respected along the whole motion and all
joints arrive together (see :mod:`dualarm.planning.task_path` for why not ``plan_path``).

In the plant the box is a free body with one weld to each tool frame (:mod:`dualarm.tasks.box`),
or, with ``[task.grasp] mode = "friction"``, held by friction between two contact pads
(:mod:`dualarm.tasks.grasp`, docs/grasp.md): the reference then holds each tool frame a little
inside its face, the pads squeeze the box from the start, and the welds stay open.

The pick (``[task] table = true``, the default). The box starts resting on a table
(:mod:`dualarm.tasks.table`): a fixed geom whose top is the box's bottom face at the pick pose
(waypoint 0), the only contact pair in the world. The grasp is closed when the record starts:

- ``initialize`` puts the box on the table with both welds open; during the unrecorded settle
  (``timing.settle_s``) the robot holds the pick pose, the box settles on the table (about
  0.1 mm into it) and the table carries its whole weight;
- after the first recorded step the welds are switched on at the box's current pose relative
  to each tool (:meth:`WeldedBox.grasp`), so the grasp closes without a jump and carries next
  to nothing: the box stays on the table through the recorded pick dwell (an arm still
  settling, as PID's integrator after a 2 s settle, lifts a percent or two of the weight);
- the first segment lifts it: the load moves from the table to the grippers in the record,
  while the controller (which does not know the box unless ``payload_known``) meets its
  weight. The table holds the box by friction too (MuJoCo's default contact: condim 3,
  friction 1), so an arm that sags sideways under the new load drags on it until the box
  comes off, and that drag lets go at once.

Why not welds active from the start with the box on the table: a weld plus a contact makes the
box statically indeterminate, so how its weight splits between the table and the grippers
would depend on the weld's and the contact's softness and on how the arms sag, not on the
task; and a settle with the welds on lets the grippers take the load unrecorded, which is what
the table is there to show. Opening the welds until the record starts gives the physical
sequence: the box stands on the table, the grippers close on it, the arms lift.

With ``table = false`` the box is welded to both tools from the start (the weight appears in
the unrecorded settle), as before the table.

Each step the task records the box pose, both grasp points, both weld wrenches and, with the
table, the table's force on the box (channel ``table_force``); it stops the run (when the
safety rules say so) if a gripper's force exceeds the grip limit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, ClassVar, Literal

import mujoco
import numpy as np
from numpy.typing import NDArray
from pydantic import Field, StrictBool, field_validator

from dualarm._schema import Pose6, PositiveReal, Vector3
from dualarm.dynamics import Dynamics
from dualarm.errors import ConfigError
from dualarm.planning.ik import DualArmIK, check_carrier_range, pose_from_xyzrpy
from dualarm.planning.task_path import BoxPathTrajectory, plan_box_path
from dualarm.robot.model import RobotModel
from dualarm.sim.plant import Plant
from dualarm.sim.result import (
    POSE_COLUMNS,
    POSITION_COLUMNS,
    WRENCH_COLUMNS,
    SimResult,
)
from dualarm.sim.stop import Stop
from dualarm.tasks import handling_metrics
from dualarm.tasks.base import (
    HeldObject,
    JointValues,
    MotionSection,
    Task,
    TaskScenario,
    joint_configuration,
    named_or_joints,
)
from dualarm.tasks.box import (
    BoxSpec,
    WeldedBox,
    add_box,
    add_welded_box,
    add_welds,
    quat_from_matrix,
)
from dualarm.tasks.grasp import (
    FrictionGrasp,
    GraspLimits,
    GraspSection,
    add_pads,
    friction_grasp,
    squeezed_grasp,
)
from dualarm.tasks.grasp_hold import FRICTION_CHANNELS, FrictionHold
from dualarm.tasks.table import (
    TableContact,
    TableSpec,
    add_table,
    check_clear_of_table,
    table_under_box,
)

__all__ = [
    "BOX_CHANNELS",
    "TABLE_FORCE_COLUMNS",
    "HandlingSection",
    "HandlingTask",
    "box_pose_vector",
    "build_handling_task",
    "controller_model",
]

WELD_TIMECONST_S = 0.002

BOX_CHANNELS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "box_pose": POSE_COLUMNS,
        "tool_pos_left": POSITION_COLUMNS,
        "tool_pos_right": POSITION_COLUMNS,
        "wrench_left": WRENCH_COLUMNS,
        "wrench_right": WRENCH_COLUMNS,
    }
)
"""The channels of every handling run: box pose, grasp points, weld wrenches on the box."""

TABLE_FORCE_COLUMNS = WRENCH_COLUMNS[:3]
"""Columns of ``table_force``: the table's force on the box, world frame [N]."""


class HandlingSection(MotionSection):
    """``[task]`` with ``kind = "handling"`` (the default): the cooperative handling task.

    Attributes:
        box_size_m: box edge lengths along its x, y, z axes [m], each > 0.
        box_mass_kg: box mass [kg], > 0.
        box_com_offset_m: centre of mass in the box frame [m] (+y points toward the left
            gripper, so a positive y loads the left arm more).
        grasp_left: pose of the left tool frame in the box frame, ``[x, y, z, roll, pitch,
            yaw]`` [m, rad] with R = Rz(yaw) Ry(pitch) Rx(roll).
        grasp_right: the same for the right tool; None mirrors the left grasp through the
            box's x-z plane (:func:`dualarm.planning.ik.mirror_grasp`).
        waypoints: box poses ``[x, y, z, roll, pitch, yaw]`` [m, rad] in the world frame, at
            least 2: the first is the pick pose where the run starts, the last the place pose.
        start_pose: a named robot pose ("ready", "home") or joint values [rad or m]: the IK
            seed, so the run starts in this configuration's neighbourhood.
        table: whether the box starts resting on a table under the pick pose, taken by the
            grippers when the record starts (see the module docstring); False: the box is
            welded to both grippers from the start. The pick pose must then be upright, above
            the floor, and the path must lift the box off the table and keep it clear.
        table_top_m: edge lengths of the table top along the box's x and y axes at the pick
            pose [m], each > 0; None: 0.6 of the box's footprint (the box overhangs it, so the
            grippers on its sides stay clear). Its height is the box's bottom at the pick pose.
            Ignored without a table.
        grasp: how the grippers hold the box (``[task.grasp]``: weld or friction,
            :class:`~dualarm.tasks.grasp.GraspSection`).
        carrier_waypoints: with ``[robot] carrier = "planar"``: where the carrier stands at
            each box waypoint, ``[x, y, yaw]`` [m, m, rad] in the world frame, one per
            waypoint; between waypoints it moves on the straight line with the box's path
            parameter while the arms keep the box on its world path
            (:func:`~dualarm.planning.task_path.plan_box_path`). None: the carrier (if any)
            stays at the start pose's.
        (segment_duration_s, dwell_s: see :class:`~dualarm.tasks.base.MotionSection`.)
    """

    kind: Literal["handling"] = "handling"
    start_pose: JointValues = "ready"
    box_size_m: tuple[PositiveReal, PositiveReal, PositiveReal]
    box_mass_kg: PositiveReal
    box_com_offset_m: Vector3
    grasp_left: Pose6
    grasp_right: Pose6 | None = None
    waypoints: tuple[Pose6, ...] = Field(min_length=2)
    table: StrictBool = True
    table_top_m: tuple[PositiveReal, PositiveReal] | None = None
    grasp: GraspSection = GraspSection()
    carrier_waypoints: tuple[Vector3, ...] | None = None

    @field_validator("start_pose", mode="before")
    @classmethod
    def _named_or_joints(cls, value: Any) -> str | tuple[float, ...]:
        return named_or_joints(value)

    def start_configuration(self, robot: RobotModel) -> NDArray[np.float64]:
        """The joint configuration ``start_pose`` names for ``robot``, shape (nv,).

        Raises:
            ConfigError: unknown pose name (listing the robot's poses), wrong length, or a
                value outside the joint limits.
        """
        return joint_configuration(self.start_pose, robot, "task.start_pose")


def _carrier_stands(section: HandlingSection, robot: RobotModel) -> NDArray[np.float64] | None:
    """``task.carrier_waypoints`` checked against the robot and the box waypoints."""
    if section.carrier_waypoints is None:
        return None
    n_carrier = len(robot.groups.get("carrier", ()))
    if n_carrier != 3:
        raise ConfigError(
            "task.carrier_waypoints needs a robot on the planar carrier ([robot] carrier = "
            f"'planar'); robot {robot.name!r} has {n_carrier} carrier joints"
        )
    stands = np.array(section.carrier_waypoints, dtype=float)
    if len(stands) != len(section.waypoints):
        raise ConfigError(
            f"task.carrier_waypoints has {len(stands)} entries; it needs one per box waypoint "
            f"({len(section.waypoints)})"
        )
    check_carrier_range(stands, robot, "task.carrier_waypoints")
    return stands


def box_pose_vector(pose: NDArray[np.float64]) -> NDArray[np.float64]:
    """(x, y, z, qw, qx, qy, qz) of a 4x4 pose."""
    return np.concatenate([pose[:3, 3], quat_from_matrix(pose[:3, :3])])


class HandlingTask(Task):
    """Both grippers carry one box along box waypoints (the :class:`~dualarm.tasks.Task`).

    Args:
        robot: the robot.
        box: the held object.
        grasp: "left"/"right" -> 4x4 tool pose in the box frame.
        box_waypoints: 4x4 box poses, shape (K, 4, 4).
        trajectory: the synchronised joint reference through the IK solutions.
        grip_force_limit_n: a weld force above this is a safety event (the grip would slip).
        table: the table the box starts on, under ``box_waypoints[0]``; None: no table, the
            box is held by both tools from the start.
        friction: the friction grasp (``[task.grasp] mode = "friction"``,
            :mod:`dualarm.tasks.grasp`); None: the welds. With it, ``grasp`` is the squeezed
            grasp the reference holds (each tool frame its offset inside its face).
        velocity_projection: with the welds, feed the controller the measured velocity
            projected onto the rigid grasp's constraint once the box is held
            (``[task.grasp] velocity_projection``, :attr:`velocity_projection_from_s`).

    Attributes:
        channels: :data:`BOX_CHANNELS`, plus ``table_force`` (:data:`TABLE_FORCE_COLUMNS`)
            with a table, plus :data:`~dualarm.tasks.grasp_hold.FRICTION_CHANNELS` with the
            friction grasp (the wrench channels are then the pads' contact wrenches).
    """

    kind: ClassVar[str] = "handling"
    Section: ClassVar[type[HandlingSection]] = HandlingSection

    def __init__(  # noqa: PLR0913 - what the task is made of
        self,
        robot: RobotModel,
        box: BoxSpec,
        grasp: Mapping[str, NDArray[np.float64]],
        box_waypoints: NDArray[np.float64],
        trajectory: BoxPathTrajectory,
        grip_force_limit_n: float,
        table: TableSpec | None = None,
        friction: FrictionGrasp | None = None,
        velocity_projection: bool = False,
    ) -> None:
        if velocity_projection and friction is not None:
            raise ConfigError(
                "velocity_projection needs the weld grasp: with the friction grasp the tools "
                "do not move as one rigid body"
            )
        self.table = table
        self.friction = friction
        self.velocity_projection = bool(velocity_projection)
        channels = dict(BOX_CHANNELS)
        if table is not None:
            channels["table_force"] = TABLE_FORCE_COLUMNS
        if friction is not None:
            channels.update(FRICTION_CHANNELS)
        self.channels: Mapping[str, tuple[str, ...]] = MappingProxyType(channels)
        self.robot = robot
        self.box = box
        self.grasp = {side: np.asarray(grasp[side], dtype=float) for side in ("left", "right")}
        self.box_waypoints = np.asarray(box_waypoints, dtype=float)
        self.trajectory = trajectory
        self.grip_force_limit_n = float(grip_force_limit_n)
        self._grip_limit2 = self.grip_force_limit_n**2
        self.box_target = box_pose_vector(self.box_waypoints[-1])
        self._box: WeldedBox | None = None
        self._table_contact: TableContact | None = None
        self._grasp_pending = False
        self._wrench = np.zeros((2, 6))
        self._hold: FrictionHold | None = None

    # ----------------------------------------------------------------- what it is
    @classmethod
    def from_scenario(cls, scenario: TaskScenario, robot: RobotModel | None = None) -> HandlingTask:
        """IK on the scenario's box waypoints, then the synchronised joint plan.

        Raises:
            UnreachablePose: a box waypoint cannot be held within the joint limits.
            InfeasibleTrajectory: a segment duration is shorter than the limits allow.
            ConfigError: with the table, the pick pose cannot rest on one or the path does
                not clear it (:func:`~dualarm.tasks.table.table_under_box`,
                :func:`~dualarm.tasks.table.check_clear_of_table`).
        """
        robot = robot or scenario.load_robot()
        section = scenario.task
        if not isinstance(section, HandlingSection):
            raise ConfigError(
                f"HandlingTask needs [task] kind = 'handling', got kind {section.kind!r}"
            )
        grasp_left = pose_from_xyzrpy(section.grasp_left)
        grasp_right = None if section.grasp_right is None else pose_from_xyzrpy(section.grasp_right)
        box = BoxSpec(
            _vec3(section.box_size_m), float(section.box_mass_kg), _vec3(section.box_com_offset_m)
        )
        box_waypoints = np.array([pose_from_xyzrpy(w) for w in section.waypoints])
        table = None
        if section.table:
            table = table_under_box(box, box_waypoints[0], section.table_top_m)
            check_clear_of_table(table, box, box_waypoints)
        ik = DualArmIK(robot, grasp_left, grasp_right)
        seed = section.start_configuration(robot)
        carrier = _carrier_stands(section, robot)
        planner = scenario.planner
        dwell = section.dwell_s

        def plan(ik: DualArmIK) -> BoxPathTrajectory:
            return plan_box_path(
                ik,
                [list(w) for w in section.waypoints],
                np.asarray(seed, dtype=float),
                robot.limits,
                dwell=dwell if isinstance(dwell, (int, float)) else list(dwell),
                accel_scale=planner.accel_scale,
                durations=section.planner_durations(),
                carrier=carrier,
            )

        trajectory = plan(ik)
        friction = None
        if section.grasp.mode == "friction":
            friction = friction_grasp(
                robot,
                box,
                ik.grasp,
                section.grasp,
                box_waypoints,
                trajectory.segment_durations,
                _grasp_limits(scenario),
            )
            # the reference holds each tool frame its offset inside the face: the squeeze
            squeezed = {
                s: squeezed_grasp(ik.grasp[s], friction.normal_box[s], friction.offset_m[s])
                for s in ("left", "right")
            }
            trajectory = plan(DualArmIK(robot, squeezed["left"], squeezed["right"]))
            grasp = squeezed
        else:
            grasp = ik.grasp
        return cls(
            robot=robot,
            box=box,
            grasp=grasp,
            box_waypoints=box_waypoints,
            trajectory=trajectory,
            grip_force_limit_n=scenario.safety.grip_force_limit_n,
            table=table,
            friction=friction,
            velocity_projection=section.grasp.velocity_projection,
        )

    @property
    def velocity_projection_from_s(self) -> float | None:
        """When the rigid grasp's velocity projection starts [s]; None when it is off.

        With a table the grippers close on the box at t = 0 (after the first recorded step's
        channels are read); without one the box is held from the start (``-inf``).
        """
        if not self.velocity_projection:
            return None
        return 0.0 if self.table is not None else -math.inf

    def held_object(self) -> HeldObject:
        """The box, its grasp, its waypoints, the friction grasp and the velocity projection."""
        return HeldObject(
            box=self.box,
            grasp=self.grasp,
            waypoints=self.box_waypoints,
            friction=self.friction,
            velocity_projection_from_s=self.velocity_projection_from_s,
        )

    def object_pose(self, plant: Plant) -> NDArray[np.float64]:
        """The box's 4x4 world pose in the plant now (:meth:`box_pose_matrix`)."""
        return self.box_pose_matrix(plant)

    @property
    def reference(self) -> BoxPathTrajectory:
        """The joint reference (the box path's joint trajectory)."""
        return self.trajectory

    @property
    def joint_waypoints(self) -> NDArray[np.float64]:
        """The IK solution at each box waypoint, shape (K, nv)."""
        return self.trajectory.waypoints

    @property
    def q0(self) -> NDArray[np.float64]:
        """The initial joint configuration (the pick pose)."""
        return self.trajectory.waypoints[0]

    @property
    def grasp_left(self) -> NDArray[np.float64]:
        """4x4 pose of the left tool frame in the box frame."""
        return self.grasp["left"]

    @property
    def grasp_right(self) -> NDArray[np.float64]:
        """4x4 pose of the right tool frame in the box frame."""
        return self.grasp["right"]

    def info(self) -> dict[str, Any]:
        """The task's constants for the result: kind, target box pose, the friction grasp's."""
        out: dict[str, Any] = {"kind": self.kind, "box_target": self.box_target.tolist()}
        if self.friction is not None:
            out["grasp"] = self.friction.info()
        return out

    # ----------------------------------------------------------------- in the loop
    def build(self, spec: mujoco.MjSpec) -> None:
        """Add the box and its two welds; with a table, the table and its contact too.

        Without a table the box is held by both tools at the pick pose, the welds active.
        With one, the box is at the pick waypoint on the table, the welds open.
        """
        if self.friction is not None:
            self._build_friction(spec)
            return
        if self.table is None:
            add_welded_box(spec, self.robot, self.box, self.grasp, self.q0, WELD_TIMECONST_S)
            return
        add_box(spec, self.box, self.box_waypoints[0])
        add_welds(spec, self.robot, self.grasp, WELD_TIMECONST_S, active=False)
        add_table(spec, self.table)

    def _build_friction(self, spec: mujoco.MjSpec) -> None:
        """The box, the two pads and their contacts (the welds are there, and stay open)."""
        friction = self.friction
        assert friction is not None
        add_box(spec, self.box, self.box_waypoints[0])
        add_welds(spec, self.robot, self.grasp, WELD_TIMECONST_S, active=False)
        add_pads(spec, self.robot, friction.grasp, friction.normal_box, friction.section)
        if self.table is not None:
            add_table(spec, self.table)

    def initialize(self, plant: Plant, rng: np.random.Generator) -> None:
        """Put the box on the grippers, or on the table with the welds open (robot at q0)."""
        del rng  # the handling task draws nothing at reset
        model, data = plant.model, plant.data
        self._box = WeldedBox(model, self.robot, self.grasp["left"])
        if self.friction is not None:
            self._box.release(data)
            self._hold = FrictionHold(
                model,
                self.friction,
                self.grip_force_limit_n,
                self.friction.section.violation_stop_s,
            )
            if self.table is None:
                self._box.place_on_left_tool(data)
            else:
                self._box.place(data, self.box_waypoints[0])
                self._table_contact = TableContact(model)
            self._grasp_pending = False
            mujoco.mj_forward(model, data)
            self._wrench = np.zeros((2, 6))
            return
        if self.table is None:
            self._box.place_on_left_tool(data)
        else:
            self._box.release(data)
            self._box.place(data, self.box_waypoints[0])
            self._table_contact = TableContact(model)
        self._grasp_pending = self.table is not None
        mujoco.mj_forward(model, data)
        self._wrench = np.zeros((2, 6))

    def _welded(self) -> WeldedBox:
        if self._box is None:
            raise RuntimeError("HandlingTask.initialize(plant, rng) was not called")
        return self._box

    def after_step(self, plant: Plant, t_s: float) -> dict[str, NDArray[np.float64]]:
        """Box pose, grasp points, weld wrenches and table force after the step.

        With a table, the grippers close on the box after the first recorded step (its
        channels are read before: the welds are still open there).
        """
        box = self._welded()
        data = plant.data
        hold = self._hold if self.friction is not None else None
        extra = {} if hold is None else hold.after_step(data, t_s)
        wrench = box.wrench_pair(data) if hold is None else hold.wrench
        self._wrench = wrench
        xpos = data.xpos
        channels = {
            "box_pose": box.pose(data),
            "tool_pos_left": xpos[box.tool_ids["left"]].copy(),
            "tool_pos_right": xpos[box.tool_ids["right"]].copy(),
            "wrench_left": wrench[0],
            "wrench_right": wrench[1],
        }
        if self._table_contact is not None:
            channels["table_force"] = self._table_contact.force_on_box(data)
        channels.update(extra)
        if self._grasp_pending:
            box.grasp(data)
            self._grasp_pending = False
        return channels

    def should_stop(self, plant: Plant, t_s: float) -> Stop | None:
        """A gripper force above the grip limit (the grip would slip), else None.

        With the friction grasp: a drop, or a pad force above the grip limit or a pad at or
        outside its friction cone for longer than ``task.grasp.violation_stop_s``
        (:class:`~dualarm.tasks.grasp_hold.FrictionHold`).
        """
        if self._hold is not None and self.friction is not None:
            return self._hold.should_stop()
        left, right = self._wrench[0, :3], self._wrench[1, :3]
        force2 = (float(left @ left), float(right @ right))
        if max(force2) <= self._grip_limit2:
            return None
        i = 0 if force2[0] > self._grip_limit2 else 1
        return Stop("grip_force", ("left", "right")[i], float(np.sqrt(force2[i])))

    def box_pose_matrix(self, plant: Plant) -> NDArray[np.float64]:
        """4x4 world pose of the box in ``plant``."""
        return self._welded().pose_matrix(plant.data)

    def controller_model(self, payload_known: bool) -> Dynamics:
        """The controller's belief: the robot, plus the box when it is known."""
        return controller_model(self, payload_known)

    # ----------------------------------------------------------------- afterwards
    def metrics(self, result: SimResult) -> dict[str, float]:
        """Squeeze through the box and the final placement errors (see handling_metrics)."""
        return handling_metrics.compute_all(result)


def build_handling_task(scenario: TaskScenario, robot: RobotModel | None = None) -> HandlingTask:
    """The handling task of a scenario (:meth:`HandlingTask.from_scenario`)."""
    return HandlingTask.from_scenario(scenario, robot)


def _grasp_limits(scenario: TaskScenario) -> GraspLimits:
    """What the scenario allows and asks of a friction grasp."""
    dist = scenario.disturbance
    step = dist.payload_step
    return GraspLimits(
        grip_force_limit_n=float(scenario.safety.grip_force_limit_n),
        disturbance_mps2=float(dist.vibration.amplitude_mps2 + dist.shock.peak_mps2),
        mass_factor=float(step.mass_factor) if step.body == "box" else 1.0,
        physics_dt_s=float(scenario.timing.physics_dt_s),
    )


def _vec3(values: Any) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in values)
    return (x, y, z)


def controller_model(task: HandlingTask, payload_known: bool) -> Dynamics:
    """The dynamics the controller believes in: the robot, plus the box when it is known.

    A known box is split between the two tool frames: each carries half its mass at the box's
    centre of mass, expressed in that tool's frame (exact for the static load of a centred box;
    an approximation of the closed chain otherwise).
    """
    dyn = Dynamics(task.robot)
    if not payload_known:
        return dyn
    com_box = np.append(np.asarray(task.box.com_offset_m, float), 1.0)
    for side, grasp in task.grasp.items():
        com_tool = (np.linalg.inv(grasp) @ com_box)[:3]
        dyn = dyn.with_payload(0.5 * task.box.mass_kg, frame=side, com_offset_m=com_tool)
    return dyn
