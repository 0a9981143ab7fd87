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

__all__ = ["JOINT_KINDS", "RobotModel", "mjcf_lock_configuration"]

JOINT_KINDS = ("revolute", "prismatic")


def mjcf_lock_configuration(full: pin.Model) -> NDArray[np.float64]:
    """Where the locked joints of an MJCF model are held: MuJoCo's ``qpos0``.

    A deleted MuJoCo joint leaves its body at the pose the file gives (``qpos0``); Pinocchio's
    MJCF reader keeps that as the reference configuration "qpos0" (for a free joint it holds
    the body's position and orientation, where ``pin.neutral`` would put it at the origin).
    """
    if "qpos0" in full.referenceConfigurations:
        return np.array(full.referenceConfigurations["qpos0"], dtype=float)
    return np.asarray(pin.neutral(full), dtype=float)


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
        poses: named joint configurations (always "home", q = 0).
        joint_kinds: per joint, "revolute" (rad, rad/s, rad/s^2, N m) or "prismatic" (m, m/s,
            m/s^2, N).
        limit_sources: per limit field ("q_min", "q_max", "v_max", "a_max", "tau_max"), per
            joint, where the value came from: "urdf", "mjcf", "sidecar", "estimate",
            "carrier" or "default".
        lock_reasons: locked joint name -> why it is locked.
        decisions: how the groups, tool frames and limits were found, one sentence each.
        warnings: what a user should check (missing inertias, estimated limits, ...).
        payload_kg: rated payload per arm [kg] (the sidecar's ``payload_kg``), or None.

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
    joint_kinds: tuple[str, ...] = ()
    limit_sources: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    lock_reasons: Mapping[str, str] = field(default_factory=dict)
    decisions: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    payload_kg: float | None = None

    def __post_init__(self) -> None:
        nv = len(self.joint_names)
        kinds = tuple(self.joint_kinds) or ("revolute",) * nv
        if len(kinds) != nv or set(kinds) - set(JOINT_KINDS):
            raise ModelError(
                f"joint_kinds must give one of {', '.join(JOINT_KINDS)} per joint ({nv}), "
                f"got {kinds!r}"
            )
        object.__setattr__(self, "joint_kinds", kinds)
        object.__setattr__(self, "limit_sources", MappingProxyType(dict(self.limit_sources)))
        object.__setattr__(self, "lock_reasons", MappingProxyType(dict(self.lock_reasons)))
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
            held = mjcf_lock_configuration(full)
            model = pin.buildReducedModel(full, locked, held) if locked else full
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
            multi_dof = (mujoco.mjtJoint.mjJNT_FREE, mujoco.mjtJoint.mjJNT_BALL)
            for joint in list(spec.joints):
                # locked by name; a free or ball joint (a floating base) is always locked
                if joint.name in self.locked_joints or joint.type in multi_dof:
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

    def group_of(self, index: int) -> str:
        """The group ("left", "right", "torso", "carrier") of joint ``index``, or ""."""
        for group, members in self.groups.items():
            if index in members:
                return group
        return ""

    def describe(self) -> str:
        """Plain text: the groups, tool frames, locked joints, limit sources and why."""
        lines = [
            f"{self.name}: {self.nv} controlled joints ({self.source_format}, "
            f"{self.description_path.name})"
        ]
        for group, members in self.groups.items():
            names = ", ".join(self.joint_names[i] for i in members) or "(none)"
            lines.append(f"  {group} ({len(members)}): {names}")
        lines.append(
            f"  tool frames: left {self.tool_frames['left']!r}, right {self.tool_frames['right']!r}"
        )
        lines.append("how they were found:")
        lines.extend(f"  - {d}" for d in self.decisions)
        lines.append(f"locked joints ({len(self.locked_joints)}, held at q = 0):")
        for joint in self.locked_joints:
            lines.append(f"  - {joint}: {self.lock_reasons.get(joint, 'in no group')}")
        lines.append("limit sources:")
        for key, sources in self.limit_sources.items():
            counts: dict[str, int] = {}
            for source in sources:
                counts[source] = counts.get(source, 0) + 1
            lines.append(f"  {key}: " + ", ".join(f"{s} {n}" for s, n in counts.items()))
        prismatic = [n for n, k in zip(self.joint_names, self.joint_kinds) if k == "prismatic"]
        if prismatic:
            lines.append(f"prismatic joints (m, m/s, m/s^2, N): {', '.join(prismatic)}")
        if self.warnings:
            lines.append("warnings:")
            lines.extend(f"  - {w}" for w in self.warnings)
        return "\n".join(lines)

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
            "joint_kinds": list(self.joint_kinds),
            "limit_sources": {k: list(v) for k, v in self.limit_sources.items()},
            "lock_reasons": dict(self.lock_reasons),
            "decisions": list(self.decisions),
            "warnings": list(self.warnings),
            "payload_kg": self.payload_kg,
        }
