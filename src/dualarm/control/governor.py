"""Acceleration governor: the joint acceleration asked of the plant stays within +-a_max.

The paper (section 2.2, last paragraph) requires that "the joint angular acceleration output
by the model does not exceed phi_max". The governor limits the acceleration the control law
asks the joints to perform, either joint by joint (``clip``) or by one common factor that
keeps the direction of the acceleration vector (``scale``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError

__all__ = ["GOVERNOR_MODES", "AccelerationGovernor"]

GOVERNOR_MODES = ("clip", "scale")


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
        self.mode = mode

    def apply(self, a: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """``(a_limited, limited)``: the limited accelerations and which joints were limited."""
        magnitude = np.abs(a)
        limited = magnitude > self.a_max
        if not limited.any():
            return a, limited
        if self.mode == "clip":
            return np.minimum(np.maximum(a, -self.a_max), self.a_max), limited
        return a / (magnitude / self.a_max).max(), np.ones_like(limited)
