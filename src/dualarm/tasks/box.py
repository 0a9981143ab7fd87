"""The box in the MuJoCo world: a free rigid body, and one weld to each tool frame.

:func:`add_box` adds the body, :func:`add_welds` the two weld equalities (a closed kinematic
chain once they are active), :func:`add_welded_box` both with the box held at ``q0`` (the
handling task without a table). :class:`WeldedBox` reads it back each control step: the box
pose, the grasp points and the wrench each weld exerts on the box, and it closes the grasp
(:meth:`WeldedBox.grasp`): the welds are switched on where the box is, so nothing jumps.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from dualarm._validation import as_finite_vector
from dualarm.errors import ConfigError
from dualarm.robot.model import RobotModel
from dualarm.sim.plant import index_or_slice

__all__ = [
    "BOX_BODY",
    "BOX_GEOM",
    "BoxSpec",
    "WeldedBox",
    "add_box",
    "add_welded_box",
    "add_welds",
    "quat_from_matrix",
]

BOX_BODY = "box"
BOX_GEOM = "box_geom"
SIDES = ("left", "right")


@dataclass(frozen=True)
class BoxSpec:
    """The held object.

    Attributes:
        size_m: full edge lengths (x, y, z) [m].
        mass_kg: mass [kg].
        com_offset_m: centre of mass in the box frame [m] (uneven load).
    """

    size_m: tuple[float, float, float]
    mass_kg: float
    com_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        size = as_finite_vector(self.size_m, "box size_m", size=3, error=ConfigError)
        if np.any(size <= 0):
            raise ConfigError(f"box size_m must be > 0 in every axis, got {size.tolist()}")
        if not (np.isfinite(self.mass_kg) and self.mass_kg > 0):
            raise ConfigError(f"box mass_kg must be > 0, got {self.mass_kg!r}")
        as_finite_vector(self.com_offset_m, "box com_offset_m", size=3, error=ConfigError)

    def inertia_kgm2(self) -> NDArray[np.float64]:
        """Principal moments of a solid box about its centre of mass [kg m^2]."""
        x, y, z = self.size_m
        m = self.mass_kg
        return np.array([m * (y * y + z * z), m * (x * x + z * z), m * (x * x + y * y)]) / 12.0


def quat_from_matrix(rot: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit quaternion (w, x, y, z) of a 3x3 rotation matrix."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot, dtype=float).reshape(9))
    return quat


def _body_pose(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> NDArray[np.float64]:
    return _body_pose_by_id(data, model.body(name).id)


def _body_pose_by_id(data: mujoco.MjData, bid: int) -> NDArray[np.float64]:
    pose = np.eye(4)
    pose[:3, :3] = data.xmat[bid].reshape(3, 3)
    pose[:3, 3] = data.xpos[bid]
    return pose


def box_on_left_tool(
    model: mujoco.MjModel, data: mujoco.MjData, tool: str, grasp_left: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Where the box is when the left tool holds it by its grasp (kinematics computed)."""
    return _body_pose(model, data, tool) @ np.linalg.inv(grasp_left)


def _check_weld_timeconst(spec: mujoco.MjSpec, weld_timeconst_s: float) -> None:
    """Raise ConfigError unless the weld time constant spans at least two physics steps."""
    physics_dt_s = float(spec.option.timestep)
    if weld_timeconst_s < 2 * physics_dt_s:
        raise ConfigError(
            f"weld_timeconst_s = {weld_timeconst_s} must be at least two physics steps "
            f"(2 x {physics_dt_s})"
        )


def add_box(spec: mujoco.MjSpec, box: BoxSpec, pose_world: NDArray[np.float64]) -> None:
    """Add the box as a free body (:data:`BOX_BODY`, geom :data:`BOX_GEOM`) at ``pose_world``.

    Args:
        spec: the plant's spec.
        box: the box (its geom is centred on the body frame; the centre of mass is offset).
        pose_world: 4x4 pose of the box frame in the world [m].
    """
    body = spec.worldbody.add_body(
        name=BOX_BODY, pos=pose_world[:3, 3], quat=quat_from_matrix(pose_world[:3, :3])
    )
    body.add_freejoint(name="box_free")
    body.explicitinertial = True
    body.mass = float(box.mass_kg)
    body.ipos = np.asarray(box.com_offset_m, float)
    body.inertia = box.inertia_kgm2()
    body.add_geom(
        name=BOX_GEOM,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=0.5 * np.asarray(box.size_m, float),
        rgba=[0.8, 0.5, 0.2, 1.0],
        mass=0.0,
        density=0.0,
    )


def add_welds(
    spec: mujoco.MjSpec,
    robot: RobotModel,
    grasp: dict[str, NDArray[np.float64]],
    weld_timeconst_s: float,
    active: bool = True,
) -> None:
    """Add one weld equality per tool (``weld_left``, ``weld_right``) to the box body.

    Args:
        spec: the plant's spec, with the robot and the box in it.
        robot: the robot (its tool frames).
        grasp: "left"/"right" -> 4x4 pose of the tool frame in the box frame.
        weld_timeconst_s: weld constraint time constant [s] (MuJoCo solref), >= 2 physics
            steps.
        active: whether the welds hold from the start (MuJoCo ``eq_active0``); inactive welds
            are closed later by :meth:`WeldedBox.grasp`.

    Raises:
        ConfigError: the weld time constant is shorter than two physics steps.
    """
    _check_weld_timeconst(spec, weld_timeconst_s)
    for side in SIDES:
        inv = np.asarray(np.linalg.inv(grasp[side]), dtype=np.float64)  # box in the tool frame
        spec.add_equality(
            name=f"weld_{side}",
            type=mujoco.mjtEq.mjEQ_WELD,
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            name1=robot.tool_frames[side],
            name2=BOX_BODY,
            data=_weld_data(inv),
            solref=[float(weld_timeconst_s), 1.0],
            active=bool(active),
        )


def _weld_data(box_in_tool: NDArray[np.float64]) -> NDArray[np.float64]:
    """MuJoCo's weld data for a box pose in the tool frame: anchor 0, relpose, torquescale 1."""
    data = np.zeros(mujoco.mjNEQDATA)  # anchor(3), relpos(3), relquat(4), torquescale, unused
    data[3:6] = box_in_tool[:3, 3]
    data[6:10] = quat_from_matrix(box_in_tool[:3, :3])
    data[10] = 1.0
    return data


def add_welded_box(  # noqa: PLR0913 - the box, where it is held, and how stiffly
    spec: mujoco.MjSpec,
    robot: RobotModel,
    box: BoxSpec,
    grasp: dict[str, NDArray[np.float64]],
    q0: NDArray[np.float64],
    weld_timeconst_s: float,
) -> None:
    """Add the box, held at ``q0`` by both tools, and one active weld equality per tool.

    Args:
        spec: the plant's spec (the robot is in it).
        robot: the robot (its tool frames and joint names).
        box: the box.
        grasp: "left"/"right" -> 4x4 pose of the tool frame in the box frame.
        q0: the joint configuration where the left tool holds the box [rad].
        weld_timeconst_s: weld constraint time constant [s] (MuJoCo solref), >= 2 physics
            steps.

    Raises:
        ConfigError: the weld time constant is shorter than two physics steps.
    """
    _check_weld_timeconst(spec, weld_timeconst_s)
    kinematic = spec.compile()
    kdata = mujoco.MjData(kinematic)
    kdata.qpos[[kinematic.joint(n).qposadr[0] for n in robot.joint_names]] = q0
    mujoco.mj_kinematics(kinematic, kdata)
    add_box(spec, box, box_on_left_tool(kinematic, kdata, robot.tool_frames["left"], grasp["left"]))
    add_welds(spec, robot, grasp, weld_timeconst_s, active=True)


class WeldedBox:
    """Reads the welded box of a compiled plant (pose, grasp points, weld wrenches), and grasps.

    Args:
        model: the compiled MuJoCo model (with :func:`add_box` and :func:`add_welds`'s parts).
        robot: the robot (its tool frames).
        grasp_left: 4x4 pose of the left tool frame in the box frame.
    """

    def __init__(
        self, model: mujoco.MjModel, robot: RobotModel, grasp_left: NDArray[np.float64]
    ) -> None:
        self.model = model
        self._tool_left = robot.tool_frames["left"]
        self._grasp_left = grasp_left
        self.body_id = model.body(BOX_BODY).id
        joint = model.joint("box_free")
        self._dof = int(joint.dofadr[0])
        self._qpos = int(joint.qposadr[0])
        self.tool_ids = {s: model.body(robot.tool_frames[s]).id for s in SIDES}
        self._eq_ids = {s: model.equality(f"weld_{s}").id for s in SIDES}
        self._eq_index = np.array([self._eq_ids[s] for s in SIDES], dtype=int)
        self._rows: slice | NDArray[np.int_] = slice(0, 0)
        self._rows_key: int | None = None

    def place_on_left_tool(self, data: mujoco.MjData) -> None:
        """Put the box where the left tool holds it (kinematics of ``data`` computed)."""
        self.place(data, box_on_left_tool(self.model, data, self._tool_left, self._grasp_left))

    def place(self, data: mujoco.MjData, pose_world: NDArray[np.float64]) -> None:
        """Put the box at ``pose_world`` (4x4, world frame), at rest; the welds are untouched."""
        data.qpos[self._qpos : self._qpos + 3] = pose_world[:3, 3]
        data.qpos[self._qpos + 3 : self._qpos + 7] = quat_from_matrix(pose_world[:3, :3])
        data.qvel[self._dof : self._dof + 6] = 0.0

    def holding(self, data: mujoco.MjData) -> bool:
        """Whether both welds are active (the grippers hold the box)."""
        return bool(np.all(data.eq_active[self._eq_index]))

    def release(self, data: mujoco.MjData) -> None:
        """Open both welds (MuJoCo ``eq_active`` off): the box is free of the grippers."""
        data.eq_active[self._eq_index] = 0

    def grasp(self, data: mujoco.MjData) -> None:
        """Close both welds on the box where it is now, so nothing jumps.

        Each weld's relative pose (``model.eq_data``: the box frame in the tool frame) is set
        to the current one, from the kinematics of ``data``, then the weld is switched on
        (``data.eq_active``). The constraint rows appear at the next physics step.
        """
        box = self.pose_matrix(data)
        for side in SIDES:
            tool = _body_pose_by_id(data, self.tool_ids[side])
            self.model.eq_data[self._eq_ids[side]] = _weld_data(np.linalg.inv(tool) @ box)
        data.eq_active[self._eq_index] = 1

    def pose(self, data: mujoco.MjData) -> NDArray[np.float64]:
        """Box position [m] and quaternion (w, x, y, z), shape (7,)."""
        return np.concatenate([data.xpos[self.body_id], data.xquat[self.body_id]])

    def pose_matrix(self, data: mujoco.MjData) -> NDArray[np.float64]:
        """4x4 world pose of the box."""
        return _body_pose(self.model, data, BOX_BODY)

    def _weld_rows(self, data: mujoco.MjData) -> slice | NDArray[np.int_]:
        """The constraint rows of the left weld, then the right's (6 each).

        Found again only when the equality rows change: MuJoCo puts the equality rows first
        in its constraint order, so their count (``data.ne``) is all that can move them. The
        rows are a slice when consecutive.

        Raises:
            RuntimeError: a weld does not have its 6 rows (it is not active).
        """
        key = int(data.ne)
        if self._rows_key != key:
            n = int(data.nefc)
            ids, types = data.efc_id[:n], data.efc_type[:n]
            eq_rows = types == mujoco.mjtConstraint.mjCNSTR_EQUALITY
            rows = [np.flatnonzero(eq_rows & (ids == self._eq_ids[side])) for side in SIDES]
            if any(r.size != 6 for r in rows):
                raise RuntimeError(
                    f"the box welds have {[r.size for r in rows]} constraint rows; each needs 6"
                )
            self._rows = index_or_slice(np.concatenate(rows))
            self._rows_key = key
        return self._rows

    def wrench_pair(self, data: mujoco.MjData) -> NDArray[np.float64]:
        """The wrench each weld exerts on the box: left then right, shape (2, 6).

        World frame, about the box origin [N, N m]: the weld's constraint forces mapped
        through its Jacobian onto the box's free joint, the linear part in the world frame and
        the angular part (MuJoCo: box frame) rotated to the world. Zero while the welds are
        open (:meth:`holding` is False).
        """
        if not self.holding(data):
            return np.zeros((2, 6))
        rows = self._weld_rows(data)
        nv = self.model.nv
        dof = self._dof
        block = data.efc_J[: data.nefc * nv].reshape(-1, nv)[rows, dof : dof + 6]
        force = data.efc_force[rows]
        gen = np.matmul(force.reshape(2, 1, 6), block.reshape(2, 6, 6)).reshape(2, 6)
        gen[:, 3:] = gen[:, 3:] @ data.xmat[self.body_id].reshape(3, 3).T
        return gen
