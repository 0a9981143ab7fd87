"""The handling environment's observation: one float32 vector, its slices and their scales.

Per joint (nv entries each), what the controller saw and computed at the last control step::

    e / error_rad            position error q_meas - q_d            [rad] / [rad]
    e' / error_rate_rad_s    velocity error v_meas - v_d            [rad/s] / [rad/s]
    v / v_max                measured velocity, per joint's limit   [-]
    s / sliding_rad_s        the controller's sliding variable      [rad/s] / [rad/s]
    theta / a_max            the compensator's estimate theta_hat   [-]

then the box after that step against the pose the reference holds it at (the left tool's pose
at the reference configuration times the inverse of its grasp), in the world frame::

    dp / box_position_m      box position minus the reference's     [m] / [m]
    dr / box_rotation_rad    rotation vector of R_ref^T R           [rad] / [rad]

and the time t / duration in [0, 1]. ``s`` is zero for a controller without a sliding
variable (computed torque), ``theta`` for one without a compensator (every controller but the
composite). The scales make a typical value of order one; every entry is clipped to
+-:data:`OBSERVATION_LIMIT` (a hundred scales: only a run far off its reference reaches it).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError

__all__ = [
    "OBSERVATION_LIMIT",
    "OBSERVATION_SLICES",
    "ObservationScales",
    "observation_size",
    "observation_slices",
    "rotation_vector",
]

OBSERVATION_LIMIT = 100.0
"""Every observation entry is clipped to +- this (the observation space's bounds)."""

OBSERVATION_SLICES = ("e", "de", "v", "s", "theta", "box_position", "box_rotation", "time")
"""The observation's slices, in order (see the module docstring)."""


@dataclass(frozen=True)
class ObservationScales:
    """What each slice is divided by (the per-joint limits scale ``v`` and ``theta``).

    Attributes:
        error_rad: position error scale [rad], > 0.
        error_rate_rad_s: velocity error scale [rad/s], > 0.
        sliding_rad_s: sliding variable scale [rad/s], > 0.
        box_position_m: box position error scale [m], > 0.
        box_rotation_rad: box rotation error scale [rad], > 0.
    """

    error_rad: float = 0.01
    error_rate_rad_s: float = 0.1
    sliding_rad_s: float = 0.1
    box_position_m: float = 0.01
    box_rotation_rad: float = 0.01

    def __post_init__(self) -> None:
        for key in self.__dataclass_fields__:
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ConfigError(f"observation scale {key} must be > 0, got {value!r}")


def observation_slices(nv: int) -> Mapping[str, slice]:
    """Where each slice of :data:`OBSERVATION_SLICES` lies in the vector, for nv joints."""
    sizes = {"box_position": 3, "box_rotation": 3, "time": 1}
    out: dict[str, slice] = {}
    start = 0
    for name in OBSERVATION_SLICES:
        n = sizes.get(name, nv)
        out[name] = slice(start, start + n)
        start += n
    return MappingProxyType(out)


def observation_size(nv: int) -> int:
    """Length of the observation vector for nv joints (5 nv + 7)."""
    return 5 * nv + 7


def rotation_vector(rot: NDArray[np.float64]) -> NDArray[np.float64]:
    """The rotation vector (axis times angle [rad], angle in [0, pi]) of a 3x3 rotation."""
    w = 0.5 * np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    sin = float(np.linalg.norm(w))
    cos = 0.5 * (float(np.trace(rot)) - 1.0)
    angle = float(np.arctan2(sin, cos))
    if cos > -0.99:  # away from pi the skew part gives the axis (angle / sin -> 1 at 0)
        return w * (angle / sin if sin > 1e-12 else 1.0)
    # near pi: the axis from the symmetric part, its sign from the skew part
    sym = 0.5 * (rot + rot.T) - cos * np.eye(3)
    col = int(np.argmax(np.diag(sym)))
    axis = sym[:, col] / np.linalg.norm(sym[:, col])
    if float(axis @ w) < 0.0:
        axis = -axis
    return axis * angle
