"""Acceleration governor: the joint acceleration the plant will execute stays within +-a_max.

The paper (section 2.2, last paragraph) requires that "the joint angular acceleration output
by the model does not exceed phi_max". The governor limits the acceleration the control law
asks the joints to perform, either joint by joint (``clip``) or by one common factor that
keeps the direction of the acceleration vector (``scale``).

What the joints execute is not what the law asks when the model is wrong: the governor can be
given a per-joint ``offset``, the executed acceleration predicted beyond the asked one (from a
disturbance observer, :mod:`dualarm.control.observer`), and then bounds ``a + offset`` instead
of ``a``, within ``(1 - margin) a_max`` (the margin keeps room for what the prediction misses:
sensor noise and the one-period lag).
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
        margin: fraction of a_max kept free, in [0, 1), one or per joint: the bound is
            ``(1 - margin) a_max``.
    """

    def __init__(
        self,
        a_max: NDArray[np.float64],
        mode: str = "clip",
        margin: float | NDArray[np.float64] = 0.0,
    ) -> None:
        if mode not in GOVERNOR_MODES:
            raise ConfigError(
                f"governor mode must be one of {', '.join(GOVERNOR_MODES)}; got {mode!r}"
            )
        m = np.broadcast_to(np.asarray(margin, dtype=float), np.shape(a_max))
        if not (np.all(np.isfinite(m)) and np.all(m >= 0.0) and np.all(m < 1.0)):
            raise ConfigError(f"governor margin must be in [0, 1) per joint, got {m.tolist()}")
        self.margin = m.copy()
        self.a_max = np.asarray(a_max, dtype=float) * (1.0 - self.margin)
        self.mode = mode

    def apply(
        self,
        a: NDArray[np.float64],
        offset: NDArray[np.float64] | None = None,
        reserve: NDArray[np.float64] | None = None,
    ) -> GovernedAcceleration:
        """``(a_limited, limited, any_limited)`` for the accelerations ``a`` [rad/s^2].

        With ``offset`` [rad/s^2] (the executed acceleration predicted beyond ``a``), the
        bound applies to ``a + offset``: the result keeps ``|a_limited + offset|`` within the
        bound. ``reserve`` [rad/s^2], >= 0 per joint, lowers the bound further, to
        ``max((1 - margin) a_max - reserve, 0)``.
        """
        if offset is not None:
            governed = self.apply(a + offset, reserve=reserve)
            if not governed.any_limited:
                return GovernedAcceleration(a, governed.limited, False)
            return GovernedAcceleration(governed.a - offset, governed.limited, True)
        bound = self.a_max if reserve is None else np.maximum(self.a_max - reserve, 0.0)
        if self.mode == "clip":
            clipped = np.minimum(np.maximum(a, -bound), bound)
            limited = clipped != a
            return GovernedAcceleration(clipped, limited, bool(np.count_nonzero(limited)))
        magnitude = np.abs(a)
        limited = magnitude > bound
        if not np.count_nonzero(limited):
            return GovernedAcceleration(a, limited, False)
        ratio = np.divide(magnitude, bound, out=np.full_like(magnitude, np.inf), where=bound > 0)
        return GovernedAcceleration(a / ratio.max(), np.ones_like(limited), True)
