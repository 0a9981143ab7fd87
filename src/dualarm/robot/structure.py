"""A dual-arm robot's pairs, mirror signs and fallback tool frames (groups: ``tree``)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dualarm.errors import ModelError

__all__ = ["find_tool_frame", "mirror_signs", "pair_joints"]


def pair_joints(left: Sequence[int], right: Sequence[int]) -> tuple[tuple[int, int], ...]:
    """Pair the k-th left joint with the k-th right joint (both in chain order)."""
    if len(left) != len(right):
        raise ModelError(f"left and right arms differ in size: {len(left)} vs {len(right)} joints")
    return tuple(zip(left, right))


def mirror_signs(
    model: pin.Model, pairs: Sequence[tuple[int, int]], tools: tuple[str, str]
) -> NDArray[np.float64]:
    """Per pair, the sign s with q_left = s * q_right for mirror-image motion.

    At q = 0 (a mirror-symmetric pose for a symmetric robot), reflecting the right tool's
    spatial Jacobian column of joint k through the base's x-z plane (linear part S v, angular
    part -S w, with S = diag(1, -1, 1)) gives +-1 times the left column; s is that sign.
    """
    data = model.createData()
    q0 = pin.neutral(model)
    pin.computeJointJacobians(model, data, q0)
    pin.updateFramePlacements(model, data)
    ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    jac_l = pin.getFrameJacobian(model, data, model.getFrameId(tools[0]), ref)
    jac_r = pin.getFrameJacobian(model, data, model.getFrameId(tools[1]), ref)
    reflect = np.diag([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    signs = np.ones(len(pairs))
    for k, (i, j) in enumerate(pairs):
        dot = float(jac_l[:, i] @ (reflect @ jac_r[:, j]))
        signs[k] = -1.0 if dot < 0 else 1.0
    return signs


def find_tool_frame(model: pin.Model, last_joint: str) -> str:
    """The deepest frame fixed to the last joint of an arm (its tool, if it has one)."""
    joint_id = model.getJointId(last_joint)
    depth: dict[int, int] = {}
    best, best_depth = None, -1
    for fid, frame in enumerate(model.frames):
        if frame.parentJoint != joint_id or fid == 0:
            continue
        d = 0 if frame.parentFrame >= len(model.frames) else depth.get(frame.parentFrame, 0) + 1
        depth[fid] = d
        if d >= best_depth and "joint" not in frame.name:
            best, best_depth = frame.name, d
    if best is None:
        raise ModelError(f"no frame is attached to {last_joint!r} to serve as its tool frame")
    return str(best)
