"""RobotModel: one robot description, its joint groups, pairs, limits and tool frames."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dualarm.errors import ModelError
from dualarm.robot import urdf_xml
from dualarm.robot.limits import JointLimits

__all__ = ["RobotModel"]


@dataclass(frozen=True, eq=False)
class RobotModel:
    """A dual-arm robot as the controller and the plant both see it.

    The joint order (``joint_names``) is Pinocchio's velocity order and is the order of every
    ``q``, ``v``, ``tau`` vector in dualarm. Joints in no group are locked at q = 0.

    Attributes:
        name: robot name ("sda10", "baxter", or the file stem).
        description_path: the file the robot was loaded from.
        source_format: "urdf" or "mjcf".
        description: the processed description text both libraries build from (URDF with the
            locked joints fixed and the carrier added; or the MJCF text).
        joint_names: the nv controlled joints, in controller order.
        groups: {"left", "right", "torso"[, "carrier"]} -> joint index tuples.
        pairs: ((left_i, right_i), ...) corresponding joints, in arm order.
        mirror: per pair, +1 or -1: q_left = mirror * q_right gives the mirror-image pose.
        limits: joint limits in controller order.
        armature: reflected rotor inertia per joint [kg m^2 or kg].
        tool_frames: {"left": frame name, "right": frame name}, the tool centre points.
        locked_joints: names of the joints locked at zero.
        carrier: None or "planar".

    """

    name: str
    description_path: Path
    source_format: str
    description: str = field(repr=False)
    joint_names: tuple[str, ...]
    groups: Mapping[str, tuple[int, ...]]
    pairs: tuple[tuple[int, int], ...]
    mirror: NDArray[np.float64]
    limits: JointLimits
    armature: NDArray[np.float64]
    tool_frames: Mapping[str, str]
    locked_joints: tuple[str, ...] = ()
    carrier: str | None = None
    poses: Mapping[str, NDArray[np.float64]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "groups", MappingProxyType(dict(self.groups)))
        object.__setattr__(self, "tool_frames", MappingProxyType(dict(self.tool_frames)))
        poses = {"home": np.zeros(len(self.joint_names))}
        for key, value in self.poses.items():
            pose = np.array(value, dtype=float)
            pose.setflags(write=False)
            poses[key] = pose
        object.__setattr__(self, "poses", MappingProxyType(poses))
        for key in ("mirror", "armature"):
            arr = np.array(getattr(self, key), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)

    @property
    def nv(self) -> int:
        """Number of controlled joints."""
        return len(self.joint_names)

    @property
    def arm_joints(self) -> tuple[int, ...]:
        """Indices of the left then right arm joints."""
        return tuple(self.groups["left"]) + tuple(self.groups["right"])

    def index(self, joint_name: str) -> int:
        """Controller index of a joint, by name."""
        try:
            return self.joint_names.index(joint_name)
        except ValueError:
            raise ModelError(
                f"unknown joint {joint_name!r}; valid: {', '.join(self.joint_names)}"
            ) from None

    def pose(self, name: str) -> NDArray[np.float64]:
        """A named joint configuration, shape (nv,)."""
        if name not in self.poses:
            raise ModelError(f"unknown pose {name!r}; valid: {', '.join(self.poses)}")
        return np.array(self.poses[name])

    def build_pinocchio(self) -> pin.Model:
        """A fresh Pinocchio model of the controlled joints, armature included."""
        if self.source_format == "urdf":
            model = pin.buildModelFromXML(self.description)
        else:
            full = pin.buildModelFromMJCF(str(self.description_path))
            locked = [full.getJointId(n) for n in self.locked_joints]
            model = pin.buildReducedModel(full, locked, pin.neutral(full)) if locked else full
        names = tuple(model.names[1:])
        if names != self.joint_names:
            raise RuntimeError(f"joint order changed: {names} != {self.joint_names}")
        model.armature = np.array(self.armature, dtype=float)
        return model

    def build_mjspec(self) -> mujoco.MjSpec:
        """A fresh MuJoCo spec of the same robot: meshes dropped, armature set, no damping.

        Joint limits are left out of the spec (``limited`` off) and damping and friction are
        zero; the plant adds what a scenario asks for.
        """
        if self.source_format == "urdf":
            root = urdf_xml.parse_urdf(self.description, str(self.description_path))
            spec = mujoco.MjSpec.from_string(urdf_xml.to_string(urdf_xml.for_mujoco(root)))
        else:
            spec = mujoco.MjSpec.from_string(self.description)
            for joint in list(spec.joints):
                if joint.name in self.locked_joints:
                    spec.delete(joint)
        index = {name: i for i, name in enumerate(self.joint_names)}
        for joint in spec.joints:
            if joint.name not in index:
                continue
            joint.armature = float(self.armature[index[joint.name]])
            joint.damping = np.zeros_like(np.atleast_1d(joint.damping))
            joint.frictionloss = 0.0
            joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        return spec

    def summary(self) -> dict[str, Any]:
        """Plain-Python description for tables and JSON."""
        return {
            "name": self.name,
            "nv": self.nv,
            "description": str(self.description_path.name),
            "carrier": self.carrier,
            "groups": {k: [self.joint_names[i] for i in v] for k, v in self.groups.items()},
            "pairs": [[self.joint_names[a], self.joint_names[b]] for a, b in self.pairs],
            "mirror": self.mirror.tolist(),
            "tool_frames": dict(self.tool_frames),
            "locked_joints": list(self.locked_joints),
            "limits": self.limits.to_dict(),
            "armature": self.armature.tolist(),
            "poses": {k: v.tolist() for k, v in self.poses.items()},
        }
