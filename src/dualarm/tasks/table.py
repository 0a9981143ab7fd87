"""The table the box starts on: a fixed box geom under the pick pose, touching the box only.

:func:`table_under_box` derives the table from the box and its pick pose (waypoint 0): its top
is the box's bottom face there, centred under the box and turned with it, and it stands on the
floor (z = 0). :func:`check_clear_of_table` checks that the box path leaves the table and does
not come back to it. :func:`add_table` puts it in the plant's spec with the one contact the
world has, and :class:`TableContact` reads that contact's force on the box.

Contacts: the plant disables them all (``mjDSBL_CONTACT``: its robot meshes would otherwise
collide with each other and with the floor). :func:`add_table` clears that bit, turns every
geom's collision filter off (``contype = conaffinity = 0``, so no two geoms collide by
default), and adds an explicit contact pair between the table and the box geom: MuJoCo checks
explicit pairs whatever the geoms' ``contype`` and ``conaffinity``. Nothing else in the world
touches anything (the grippers pass through the box and the table, as before).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation, Slerp

from dualarm.errors import ConfigError
from dualarm.tasks.box import BOX_GEOM, BoxSpec, quat_from_matrix

__all__ = [
    "CLEARANCE_M",
    "TABLE_GEOM",
    "TABLE_PAIR",
    "TABLE_TOP_FRACTION",
    "TableContact",
    "TableSpec",
    "add_table",
    "check_clear_of_table",
    "table_under_box",
]

TABLE_GEOM = "table"
TABLE_PAIR = "box_on_table"
TABLE_TOP_FRACTION = 0.6
"""Default table top: this fraction of the box's footprint along each of its x and y axes.

Smaller than the box, so the box overhangs on every side: the grippers on its side faces stay
clear of the table, and the place pose of a short carry does not land on it."""
CLEARANCE_M = 0.005
"""How far the box must stay from the table once lifted [m] (above its top or beside it)."""
UPRIGHT_TOL = 1e-6  # 1 - cos(tilt) of the box's z axis at the pick pose (about 0.08 deg)
_SAMPLES_PER_SEGMENT = 33  # box poses checked along each straight-line segment
_CORNER_SIGNS = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)


@dataclass(frozen=True)
class TableSpec:
    """A table: a box geom standing on the floor, its top horizontal.

    Attributes:
        size_m: full edge lengths (x, y, z) in the table frame [m]; z is the top's height.
        center_xy_m: the top's centre in the world (x, y) [m].
        yaw_rad: rotation of the table frame about the world z axis [rad].
    """

    size_m: tuple[float, float, float]
    center_xy_m: tuple[float, float]
    yaw_rad: float

    @property
    def top_z_m(self) -> float:
        """Height of the table top above the floor [m]."""
        return float(self.size_m[2])

    def pose_world(self) -> NDArray[np.float64]:
        """4x4 pose of the table frame (the top's centre) in the world."""
        c, s = np.cos(self.yaw_rad), np.sin(self.yaw_rad)
        pose = np.eye(4)
        pose[:2, :2] = [[c, -s], [s, c]]
        pose[:3, 3] = (self.center_xy_m[0], self.center_xy_m[1], self.top_z_m)
        return pose


def _corners_world(box: BoxSpec, pose_world: NDArray[np.float64]) -> NDArray[np.float64]:
    """The box's 8 corners in the world [m], shape (8, 3)."""
    half = 0.5 * np.asarray(box.size_m, dtype=float)
    return pose_world[:3, 3] + (_CORNER_SIGNS * half) @ pose_world[:3, :3].T


def table_under_box(
    box: BoxSpec,
    pick_pose: NDArray[np.float64],
    top_size_m: Sequence[float] | None = None,
) -> TableSpec:
    """The table the box rests on at its pick pose: top = the box's bottom face there.

    Args:
        box: the box (its geom is centred on the box frame).
        pick_pose: 4x4 world pose of the box at waypoint 0; its z axis must point up.
        top_size_m: edge lengths of the table top along the box's x and y axes [m], each > 0;
            None: :data:`TABLE_TOP_FRACTION` of the box's footprint.

    Raises:
        ConfigError: the box is not upright at the pick pose (roll or pitch not 0), its bottom
            is not above the floor, or its centre of mass is not over the table top (the box
            would tip over).
    """
    pose = np.asarray(pick_pose, dtype=float)
    rot = pose[:3, :3]
    if 1.0 - rot[2, 2] > UPRIGHT_TOL:
        tilt = np.degrees(np.arccos(np.clip(rot[2, 2], -1.0, 1.0)))
        raise ConfigError(
            f"task.waypoints[0]: the box must be upright at the pick pose to rest on the table "
            f"(roll = pitch = 0); its z axis is {tilt:.3g} deg from vertical (or set "
            "task.table = false)"
        )
    half = 0.5 * np.asarray(box.size_m, dtype=float)
    top_z = float(pose[2, 3] - half[2])
    if top_z <= 0.0:
        raise ConfigError(
            f"task.waypoints[0]: the box's bottom is at z = {top_z:.4g} m, not above the floor "
            "(z = 0), so no table can stand under it (or set task.table = false)"
        )
    if top_size_m is None:
        top = TABLE_TOP_FRACTION * np.asarray(box.size_m[:2], dtype=float)
    else:
        top = np.asarray(top_size_m, dtype=float)
    com_xy = np.asarray(box.com_offset_m[:2], dtype=float)
    if np.any(np.abs(com_xy) >= 0.5 * top):
        raise ConfigError(
            f"task.table_top_m = {np.round(top, 4).tolist()}: the box's centre of mass "
            f"(task.box_com_offset_m x, y = {com_xy.tolist()} m) must be over the table top, "
            f"|offset| < half the top's edge on each axis, or the box tips over"
        )
    yaw = float(np.arctan2(rot[1, 0], rot[0, 0]))
    return TableSpec(
        (float(top[0]), float(top[1]), top_z), (float(pose[0, 3]), float(pose[1, 3])), yaw
    )


def _interpolated(
    start: NDArray[np.float64], goal: NDArray[np.float64], n: int
) -> list[NDArray[np.float64]]:
    """Box poses on the straight line (slerp in orientation) from start to goal, n of them."""
    u = np.linspace(0.0, 1.0, n)
    rots = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([start[:3, :3], goal[:3, :3]])))(u)
    poses = []
    for ui, rot in zip(u, rots.as_matrix()):
        pose = np.eye(4)
        pose[:3, :3] = rot
        pose[:3, 3] = (1.0 - ui) * start[:3, 3] + ui * goal[:3, 3]
        poses.append(pose)
    return poses


def _clear(table: TableSpec, corners: NDArray[np.float64], margin_m: float) -> bool:
    """Whether box corners are above the table top, or beside it, by ``margin_m``."""
    if corners[:, 2].min() >= table.top_z_m + margin_m:
        return True
    frame = table.pose_world()
    local_xy = ((corners - frame[:3, 3]) @ frame[:3, :3])[:, :2]
    half = 0.5 * np.asarray(table.size_m[:2]) + margin_m
    return bool(np.any(local_xy.min(axis=0) >= half) or np.any(local_xy.max(axis=0) <= -half))


def check_clear_of_table(
    table: TableSpec, box: BoxSpec, box_waypoints: NDArray[np.float64]
) -> None:
    """Check that the box path lifts the box off the table and keeps it clear afterwards.

    The box moves on straight lines (slerp in orientation) between waypoints, as the box path
    plans it. The first segment must lift it: the box never sinks into the table on the way,
    and at waypoint 1 it is at least :data:`CLEARANCE_M` above the top. From there on it must
    stay :data:`CLEARANCE_M` above the top or beside it (beside: judged on the bounding box of
    the box's corners in the table frame, so a turned box is judged conservatively).

    Raises:
        ConfigError: the first segment does not lift the box, or the box would touch the table
            again, naming the waypoint or segment.
    """
    poses = np.asarray(box_waypoints, dtype=float)
    top = table.top_z_m
    for pose in _interpolated(poses[0], poses[1], _SAMPLES_PER_SEGMENT):
        low = float(_corners_world(box, pose)[:, 2].min())
        if low < top - 1e-9:
            raise ConfigError(
                f"task.waypoints[0] -> [1]: the first segment must lift the box off the table; "
                f"the box's bottom goes to z = {low:.4g} m, below the table top {top:.4g} m"
            )
    low = float(_corners_world(box, poses[1])[:, 2].min())
    if low < top + CLEARANCE_M:
        raise ConfigError(
            f"task.waypoints[1]: the first segment must lift the box off the table; its bottom "
            f"is at z = {low:.4g} m, it must be at least {CLEARANCE_M} m above the table top "
            f"({top:.4g} m)"
        )
    for k in range(2, len(poses)):
        if not _clear(table, _corners_world(box, poses[k]), CLEARANCE_M):
            raise ConfigError(
                f"task.waypoints[{k}]: the box is within {CLEARANCE_M} m of the table (top "
                f"{np.round(table.size_m[:2], 4).tolist()} m at z = {top:.4g} m); lift it "
                "higher, move it aside, or set a smaller task.table_top_m"
            )
    for k in range(1, len(poses) - 1):
        for pose in _interpolated(poses[k], poses[k + 1], _SAMPLES_PER_SEGMENT):
            if not _clear(table, _corners_world(box, pose), CLEARANCE_M):
                raise ConfigError(
                    f"task.waypoints[{k}] -> [{k + 1}]: the box passes within {CLEARANCE_M} m "
                    f"of the table (top at z = {top:.4g} m); move the waypoints or set a "
                    "smaller task.table_top_m"
                )


def add_table(spec: mujoco.MjSpec, table: TableSpec) -> None:
    """Add the table geom and its contact pair with the box geom; turn contacts on for it only.

    The box (:func:`dualarm.tasks.box.add_box`) must already be in ``spec``. Clears the plant's
    ``mjDSBL_CONTACT``, sets ``contype = conaffinity = 0`` on every geom (the table's too), and
    adds the explicit pair :data:`TABLE_PAIR` (table, box): the only contact in the world.
    MuJoCo's default contact parameters (condim 3, friction 1, solref 0.02 s) are kept.
    """
    pose = table.pose_world()
    spec.worldbody.add_geom(
        name=TABLE_GEOM,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=0.5 * np.asarray(table.size_m, dtype=float),
        pos=pose[:3, 3] - [0.0, 0.0, 0.5 * table.top_z_m],
        quat=quat_from_matrix(pose[:3, :3]),
        rgba=[0.55, 0.42, 0.3, 1.0],
    )
    spec.option.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    for geom in spec.geoms:
        geom.contype = 0
        geom.conaffinity = 0
    spec.add_pair(name=TABLE_PAIR, geomname1=TABLE_GEOM, geomname2=BOX_GEOM)


class TableContact:
    """Reads the table's contact force on the box in a compiled plant.

    Args:
        model: the compiled MuJoCo model (with :func:`add_table`'s parts).
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self._geoms = (model.geom(TABLE_GEOM).id, model.geom(BOX_GEOM).id)
        self._force6 = np.zeros(6)

    def force_on_box(self, data: mujoco.MjData) -> NDArray[np.float64]:
        """Force the table exerts on the box, summed over their contacts [N], world frame, (3,).

        Each contact's force (``mujoco.mj_contactForce``: normal, then the two friction
        directions, in the contact frame whose normal points from the table to the box) is
        rotated to the world. Zero when they do not touch.
        """
        total = np.zeros(3)
        table_id, box_id = self._geoms
        force6 = self._force6
        for i in range(int(data.ncon)):
            contact = data.contact[i]
            if contact.geom1 != table_id or contact.geom2 != box_id:
                continue
            mujoco.mj_contactForce(self.model, data, i, force6)
            total += contact.frame.reshape(3, 3).T @ force6[:3]
        return total
