"""The friction grasp in the loop: the pads' contact wrenches, slip, drops and the limits.

:class:`PadContacts` reads the pads' contact forces on the box from MuJoCo's contacts;
:class:`FrictionHold` turns them, each control step, into the friction grasp's channels
(:data:`FRICTION_CHANNELS`) and its safety events. The pure functions (:func:`friction_margin`,
:func:`slip_m`) are shared with the metrics (:mod:`dualarm.tasks.handling_metrics`).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

import mujoco
import numpy as np
from numpy.typing import NDArray

from dualarm.sim.result import POSE_COLUMNS
from dualarm.sim.stop import Stop
from dualarm.tasks.box import BOX_BODY, BOX_GEOM, SIDES, quat_from_matrix
from dualarm.tasks.grasp import FrictionGrasp, pad_body, pad_geom

__all__ = [
    "CONE_TOL",
    "DROP_SLIP_M",
    "FRICTION_CHANNELS",
    "FrictionHold",
    "PadContacts",
    "friction_margin",
    "pad_face_corners",
    "pad_squeeze_n",
    "quat_rows_to_matrices",
    "slip_m",
]


class PadContacts:
    """Reads the pads' contact with the box in a compiled plant.

    Args:
        model: the compiled MuJoCo model (with :func:`add_pads`' parts).
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self._pad = {model.geom(pad_geom(s)).id: k for k, s in enumerate(SIDES)}
        self._box = model.geom(BOX_GEOM).id
        self._box_body = model.body(BOX_BODY).id
        self._force6 = np.zeros(6)

    def wrenches(self, data: mujoco.MjData) -> tuple[NDArray[np.float64], NDArray[np.int_]]:
        """The wrench each pad exerts on the box and its contact count.

        Returns:
            (2, 6): left then right, force [N] and moment [N m] about the box origin, world
            frame; (2,): contact points per pad.
        """
        out = np.zeros((2, 6))
        count = np.zeros(2, dtype=int)
        origin = data.xpos[self._box_body]
        force6 = self._force6
        for i in range(int(data.ncon)):
            c = data.contact[i]
            k = self._pad.get(int(c.geom1))
            if k is None or c.geom2 != self._box:
                continue
            mujoco.mj_contactForce(self.model, data, i, force6)
            frame = c.frame.reshape(3, 3)
            f = frame.T @ force6[:3]  # on geom2 (the box), world frame
            out[k, :3] += f
            out[k, 3:] += np.cross(c.pos - origin, f)
            count[k] += 1
        return out, count


FRICTION_CHANNELS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "pad_pose_left": POSE_COLUMNS,
        "pad_pose_right": POSE_COLUMNS,
        "pad_contacts": SIDES,
    }
)
"""The friction grasp's channels: each pad's pose in the box frame, its contact points."""

DROP_SLIP_M = 0.02
"""A pad that has slid this far over the box [m] has dropped it; so has a pad without contact
for longer than ``violation_stop_s``."""
CONE_TOL = 0.01
"""A pad whose friction margin is below 1 + this is at (sliding) or outside its cone."""


def pad_squeeze_n(
    force_n: NDArray[np.float64], normal_world: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Each pad's push into its face, ``N = -f . n`` [N], per row (negative: pulling away).

    Args:
        force_n: forces the pads exert on the box [N], shape (..., 3), world frame.
        normal_world: the faces' outward normals, shape (..., 3), unit, world frame.
    """
    return np.asarray(-np.einsum("...i,...i->...", force_n, normal_world), dtype=float)


def friction_margin(
    force_n: NDArray[np.float64], normal_world: NDArray[np.float64], friction: float
) -> NDArray[np.float64]:
    """Available over needed friction, ``mu N / |T|``, per row (inf when |T| = 0).

    Args:
        force_n: forces the pads exert on the box [N], shape (..., 3), world frame.
        normal_world: the faces' outward normals, shape (..., 3), unit, world frame.
        friction: mu.

    The pad pushes into its face: ``N = -f . n``, ``T = f + N n``. Without a normal force
    (N <= 0: the pad is off the box) no friction is available and the margin is 0.
    """
    normal = pad_squeeze_n(force_n, normal_world)
    tangent = force_n + normal[..., None] * normal_world
    t_norm = np.linalg.norm(tangent, axis=-1)
    avail = friction * np.maximum(normal, 0.0)
    ratio = np.where(t_norm > 0.0, avail / np.where(t_norm > 0.0, t_norm, 1.0), np.inf)
    return np.asarray(np.where(normal > 0.0, ratio, 0.0), dtype=float)


def pad_face_corners(
    half_m: NDArray[np.float64], normal_box: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The 4 corners of a face's pad patch, centred on the face centre's axis, box axes (4, 3).

    Offsets from the pad's centre point on the face, in the face plane (normal component 0).
    """
    axis = int(np.argmax(np.abs(normal_box)))
    others = [i for i in range(3) if i != axis]
    out = np.zeros((4, 3))
    for k, (a, b) in enumerate(((-1, -1), (-1, 1), (1, -1), (1, 1))):
        out[k, others[0]] = a * half_m[others[0]]
        out[k, others[1]] = b * half_m[others[1]]
    return out


def slip_m(
    pad_pose_box: NDArray[np.float64],
    corners: NDArray[np.float64],
    normal_box: NDArray[np.float64],
) -> NDArray[np.float64]:
    """How far the pad's patch corners have moved over the box face since the first row [m].

    Args:
        pad_pose_box: the pad frame in the box frame, rows (x, y, z, qw, qx, qy, qz), (T, 7).
        corners: the patch corners relative to the pad frame's origin at the first row, in
            the box axes, (4, 3) (:func:`pad_face_corners`).
        normal_box: the face's outward normal (box frame): its component is left out (that is
            the contact's compression, not slip).

    Returns:
        (T,): the largest tangential corner displacement at each row.
    """
    pose = np.asarray(pad_pose_box, dtype=float)
    if pose.shape[0] == 0:
        return np.zeros(0)
    rot = quat_rows_to_matrices(pose[:, 3:])
    r0 = rot[0]
    local = corners @ r0  # the corners in the pad frame (fixed on the pad)
    pts = pose[:, None, :3] + np.einsum("tij,kj->tki", rot, local)  # (T, 4, 3) box frame
    disp = pts - pts[0]
    n = np.asarray(normal_box, dtype=float)
    disp = disp - np.einsum("tki,i->tk", disp, n)[..., None] * n
    return np.asarray(np.linalg.norm(disp, axis=-1).max(axis=1), dtype=float)


def quat_rows_to_matrices(quat: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrices of unit quaternion rows (w, x, y, z), (T, 4) -> (T, 3, 3)."""
    q = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


class FrictionHold:
    """Watches the friction grasp each control step: pad wrenches, slip, drops, the limits.

    Args:
        model: the compiled plant model (with :func:`add_pads`' parts).
        grasp: the friction grasp's constants.
        grip_force_limit_n: a pad force above this is a violation [N].
        violation_stop_s: how long a violation may last before it is a safety event [s].
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        grasp: FrictionGrasp,
        grip_force_limit_n: float,
        violation_stop_s: float,
    ) -> None:
        self.grasp = grasp
        self.contacts = PadContacts(model)
        self._pad_ids = [model.body(pad_body(s)).id for s in SIDES]
        self._box_id = model.body(BOX_BODY).id
        self._limit = float(grip_force_limit_n)
        self._stop_s = float(violation_stop_s)
        self._corners = [pad_face_corners(grasp.pad_half_m[s], grasp.normal_box[s]) for s in SIDES]
        self._normals = np.array([grasp.normal_box[s] for s in SIDES])
        self.reset()

    def reset(self) -> None:
        """Forget the first pose and the violation clocks."""
        self._first: list[NDArray[np.float64]] | None = None
        self._since: dict[str, float | None] = {
            "dropped": None,
            "grip_force": None,
            "friction_cone": None,
        }
        self._stop: Stop | None = None
        self.wrench = np.zeros((2, 6))

    def _pad_in_box(self, data: mujoco.MjData) -> list[NDArray[np.float64]]:
        box_rot = data.xmat[self._box_id].reshape(3, 3)
        box_pos = data.xpos[self._box_id]
        out = []
        for bid in self._pad_ids:
            rot = box_rot.T @ data.xmat[bid].reshape(3, 3)
            pos = box_rot.T @ (data.xpos[bid] - box_pos)
            out.append(np.concatenate([pos, quat_from_matrix(rot)]))
        return out

    def after_step(self, data: mujoco.MjData, t_s: float) -> dict[str, NDArray[np.float64]]:
        """The channels of this step (:data:`FRICTION_CHANNELS`); updates the stop checks."""
        wrench, count = self.contacts.wrenches(data)
        self.wrench = wrench
        poses = self._pad_in_box(data)
        if self._first is None:
            self._first = poses
        box_rot = data.xmat[self._box_id].reshape(3, 3)
        normals_w = self._normals @ box_rot.T
        margin = friction_margin(wrench[:, :3], normals_w, self.grasp.friction)
        # the grip force is each pad's squeeze, its push along the face normal (the shear it
        # carries is friction's): what the set-point and its grip-limit check are
        force = np.maximum(pad_squeeze_n(wrench[:, :3], normals_w), 0.0)
        if self._stop is None:
            self._check(poses, count, margin, force, t_s)
        return {
            "pad_pose_left": poses[0],
            "pad_pose_right": poses[1],
            "pad_contacts": count.astype(float),
        }

    def _check(  # noqa: PLR0913 - one step's readings
        self,
        poses: list[NDArray[np.float64]],
        count: NDArray[np.int_],
        margin: NDArray[np.float64],
        force: NDArray[np.float64],
        t_s: float,
    ) -> None:
        assert self._first is not None
        slip = np.array(
            [
                slip_m(np.stack([self._first[k], poses[k]]), self._corners[k], self._normals[k])[-1]
                for k in range(2)
            ]
        )
        if (slip > DROP_SLIP_M).any():
            k = int(np.argmax(slip))
            self._stop = Stop("dropped", SIDES[k], float(slip[k] * 1e3))
            return
        for reason, bad, value in (
            ("dropped", count == 0, 1e3 * slip),
            ("grip_force", force > self._limit, force),
            ("friction_cone", margin < 1.0 + CONE_TOL, margin),
        ):
            if not bad.any():
                self._since[reason] = None
                continue
            start = self._since[reason]
            if start is None:
                self._since[reason] = t_s
            elif t_s - start > self._stop_s:
                k = int(np.flatnonzero(bad)[0])
                self._stop = Stop(reason, SIDES[k], float(value[k]))
                return

    def should_stop(self) -> Stop | None:
        """The first grasp event, else None.

        "dropped": a pad slid more than :data:`DROP_SLIP_M` over the box, or had no contact
        with it for longer than ``violation_stop_s``; "grip_force": a pad's squeeze (its force
        along the face normal) above the grip limit, "friction_cone": a pad's friction margin
        below ``1 + CONE_TOL``, each for longer than ``violation_stop_s``.
        """
        return self._stop
