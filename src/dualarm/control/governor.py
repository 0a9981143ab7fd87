"""Acceleration governor: the joint acceleration asked of the plant stays within +-a_max.

The paper (section 2.2, last paragraph) requires that "the joint angular acceleration output
by the model does not exceed phi_max". The governor limits the acceleration the control law
asks the joints to perform, either joint by joint (``clip``) or by one common factor that
keeps the direction of the acceleration vector (``scale``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError

__all__ = ["GOVERNOR_MODES", "AccelerationGovernor", "GovernedAcceleration"]

GOVERNOR_MODES = ("clip", "scale")


class GovernedAcceleration(NamedTuple):
    """What :meth:`AccelerationGovernor.apply` returns.

    Attributes:
        a: the limited accelerations [rad/s^2], shape (nv,) (may be the input array itself
            when nothing was limited: callers read ``any_limited``, never identity).
        limited: per joint, whether the governor changed that joint's acceleration (in
            ``scale`` mode: every joint, when any exceeded its limit).
        any_limited: whether any joint was limited.
    """

    a: NDArray[np.float64]
    limited: NDArray[np.bool_]
    any_limited: bool


class AccelerationGovernor:
    """Limit an acceleration vector to +-a_max.

    Args:
        a_max: per-joint limit [rad/s^2], > 0.
        mode: "clip" (each joint on its own) or "scale" (one factor for all joints).
    """

    def __init__(self, a_max: NDArray[np.float64], mode: str = "clip") -> None:
        if mode not in GOVERNOR_MODES:
            raise ConfigError(
                f"governor mode must be one of {', '.join(GOVERNOR_MODES)}; got {mode!r}"
            )
        self.a_max = np.asarray(a_max, dtype=float)
        self._neg_a_max = -self.a_max
        self.mode = mode

    def apply(self, a: NDArray[np.float64]) -> GovernedAcceleration:
        """``(a_limited, limited, any_limited)`` for the accelerations ``a`` [rad/s^2]."""
        if self.mode == "clip":
            clipped = np.minimum(np.maximum(a, self._neg_a_max), self.a_max)
            limited = clipped != a
            return GovernedAcceleration(clipped, limited, bool(np.count_nonzero(limited)))
        magnitude = np.abs(a)
        limited = magnitude > self.a_max
        if not np.count_nonzero(limited):
            return GovernedAcceleration(a, limited, False)
        return GovernedAcceleration(a / (magnitude / self.a_max).max(), np.ones_like(limited), True)
