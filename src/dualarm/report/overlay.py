"""What a video draws on top of the physics, and where its camera looks.

For the handling task: the reference box pose as a green wireframe ghost (the box pose the
joint reference puts between the two tool frames: forward kinematics of ``q_ref(t)`` and the
left grasp) and the whole reference box path as a thin blue line. For any other task: the
reference path of both tool points as thin blue lines.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from dualarm.dynamics import Dynamics
from dualarm.robot.model import RobotModel
from dualarm.sim.plant import Plant
from dualarm.tasks.base import Task

__all__ = ["ReferenceOverlay", "task_camera"]

GHOST_RGBA = (0.1, 0.9, 0.2, 1.0)
GHOST_SCALE = 1.02  # edges drawn just outside the box, so that they stay visible
PATH_RGBA = (0.2, 0.6, 1.0, 1.0)
PATH_POINTS = 120  # segments of each drawn reference path
SIDES = ("left", "right")

_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
_EDGES = tuple(
    (i, j)
    for i in range(8)
    for j in range(i + 1, 8)
    if np.count_nonzero(_CORNERS[i] != _CORNERS[j]) == 1
)


class _Kinematics:
    """Forward kinematics of the plant's robot on a private MjData (the run is not touched)."""

    def __init__(self, plant: Plant, robot: RobotModel) -> None:
        model = plant.model
        self._model = model
        self._data = mujoco.MjData(model)
        self._qadr = np.array([model.joint(n).qposadr[0] for n in robot.joint_names])
        self._tools = {s: model.body(robot.tool_frames[s]).id for s in SIDES}

    def tool_poses(self, q: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        """4x4 world pose of each tool frame at joints ``q``."""
        self._data.qpos[self._qadr] = q
        mujoco.mj_kinematics(self._model, self._data)
        out = {}
        for side, bid in self._tools.items():
            pose = np.eye(4)
            pose[:3, :3] = self._data.xmat[bid].reshape(3, 3)
            pose[:3, 3] = self._data.xpos[bid]
            out[side] = pose
        return out


class ReferenceOverlay:
    """Where the reference says the task should be, as scene user geoms.

    Args:
        plant: the run's plant (its model gives the kinematics).
        task: the task (a handling task gets the box ghost).
    """

    def __init__(self, plant: Plant, task: Task) -> None:
        self._kin = _Kinematics(plant, task.robot)
        self._box: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        held = task.held_object()
        if held is not None:
            half_size = 0.5 * GHOST_SCALE * np.asarray(held.box.size_m, dtype=float)
            self._box = (np.linalg.inv(held.grasp["left"]).astype(np.float64), half_size)
        ref = task.reference
        q_path = ref.sample(np.linspace(0.0, ref.duration, PATH_POINTS + 1)).q
        self.paths = self._reference_paths(q_path)

    def _reference_paths(self, q_path: NDArray[np.float64]) -> list[NDArray[np.float64]]:
        if self._box is not None:
            return [np.array([self.box_pose(q)[:3, 3] for q in q_path])]
        poses = [self._kin.tool_poses(q) for q in q_path]
        return [np.array([p[side][:3, 3] for p in poses]) for side in SIDES]

    def box_pose(self, q_ref: NDArray[np.float64]) -> NDArray[np.float64]:
        """4x4 world pose of the box held at the reference joints ``q_ref`` (handling only)."""
        if self._box is None:
            raise TypeError("only a handling task has a reference box")
        return self._kin.tool_poses(q_ref)["left"] @ self._box[0]

    def draw(self, scene: mujoco.MjvScene, q_ref: NDArray[np.float64]) -> None:
        """Append the ghost's edges and the path lines to ``scene`` (as far as it has room)."""
        if self._box is not None:
            pose = self.box_pose(q_ref)
            corners = pose[:3, 3] + (_CORNERS * self._box[1]) @ pose[:3, :3].T
            for i, j in _EDGES:
                _add_line(scene, corners[i], corners[j], GHOST_RGBA, 2.5)
        for path in self.paths:
            for a, b in zip(path[:-1], path[1:]):
                _add_line(scene, a, b, PATH_RGBA, 2.0)


def task_camera(
    task: Task,
    distance_m: float = 2.1,
    azimuth_deg: float = 205.0,
    elevation_deg: float = -20.0,
) -> mujoco.MjvCamera:
    """A free camera on the middle of the task's path, in front of the robot, a little left.

    Args:
        task: the task (a handling task's box waypoints, else the reference tool positions,
            give the point looked at).
        distance_m: camera distance from that point [m].
        azimuth_deg: MuJoCo azimuth [deg]; 180 looks along -x (from the robot's front).
        elevation_deg: MuJoCo elevation [deg]; negative looks down.
    """
    positions = _looked_at(task)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    lookat = 0.5 * (positions.min(axis=0) + positions.max(axis=0))
    lookat[2] -= 0.1
    cam.lookat[:] = lookat
    cam.distance = float(distance_m)
    cam.azimuth = float(azimuth_deg)
    cam.elevation = float(elevation_deg)
    return cam


def _looked_at(task: Task) -> NDArray[np.float64]:
    held = task.held_object()
    if held is not None:
        return np.asarray(held.waypoints)[:, :3, 3]
    dyn = Dynamics(task.robot)
    ref = task.reference
    q_path = ref.sample(np.linspace(0.0, ref.duration, 20)).q
    return np.array([dyn.tool_poses(q)[s][:3, 3] for q in q_path for s in SIDES])


def _add_line(
    scene: mujoco.MjvScene,
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    rgba: tuple[float, ...],
    width_px: float,
) -> None:
    """Append a line from ``a`` to ``b`` [m] to ``scene`` if it has room and length."""
    if scene.ngeom >= scene.maxgeom or np.linalg.norm(b - a) < 1e-6:
        return
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        geom,
        mujoco.mjtGeom.mjGEOM_LINE.value,
        np.zeros(3),
        np.zeros(3),
        np.eye(3).reshape(9),
        np.asarray(rgba, np.float32),
    )
    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE.value, width_px, a, b)
    scene.ngeom += 1
