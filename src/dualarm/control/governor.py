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
    """Limit an acceleration vector to +-bound, ``bound = max((1 - margin) a_max - reserve, 0)``.

    Args:
        a_max: per-joint limit [rad/s^2], > 0.
        mode: "clip" (each joint on its own) or "scale" (one factor for all joints).
        margin: fraction of a_max kept free, in [0, 1), one or per joint.
        reserve: what is kept free besides [rad/s^2], >= 0, one or per joint (for the noise of
            an ``offset``'s prediction).

    Attributes:
        a_max: the bound [rad/s^2] (the limit with the margin and the reserve taken off).
    """

    def __init__(
        self,
        a_max: NDArray[np.float64],
        mode: str = "clip",
        margin: float | NDArray[np.float64] = 0.0,
        reserve: float | NDArray[np.float64] = 0.0,
    ) -> None:
        if mode not in GOVERNOR_MODES:
            raise ConfigError(
                f"governor mode must be one of {', '.join(GOVERNOR_MODES)}; got {mode!r}"
            )
        m = np.broadcast_to(np.asarray(margin, dtype=float), np.shape(a_max))
        if not (np.all(np.isfinite(m)) and np.all(m >= 0.0) and np.all(m < 1.0)):
            raise ConfigError(f"governor margin must be in [0, 1) per joint, got {m.tolist()}")
        r = np.broadcast_to(np.asarray(reserve, dtype=float), np.shape(a_max))
        if not (np.all(np.isfinite(r)) and np.all(r >= 0.0)):
            raise ConfigError(f"governor reserve must be >= 0 [rad/s^2], got {r.tolist()}")
        self.margin = m.copy()
        self.reserve = r.copy()
        self.a_max = np.maximum(np.asarray(a_max, dtype=float) * (1.0 - self.margin) - r, 0.0)
        self._neg_a_max = -self.a_max
        self._a_max_positive = self.a_max > 0.0
        self.mode = mode

    def apply(
        self, a: NDArray[np.float64], offset: NDArray[np.float64] | None = None
    ) -> GovernedAcceleration:
        """``(a_limited, limited, any_limited)`` for the accelerations ``a`` [rad/s^2].

        With ``offset`` [rad/s^2] (the executed acceleration predicted beyond ``a``), the
        bound applies to ``a + offset``: the result keeps ``|a_limited + offset|`` within it.
        """
        if offset is not None:
            governed = self.apply(a + offset)
            if not governed.any_limited:
                return GovernedAcceleration(a, governed.limited, False)
            return GovernedAcceleration(governed.a - offset, governed.limited, True)
        if self.mode == "clip":
            clipped = np.minimum(np.maximum(a, self._neg_a_max), self.a_max)
            limited = clipped != a
            return GovernedAcceleration(clipped, limited, bool(np.count_nonzero(limited)))
        magnitude = np.abs(a)
        limited = magnitude > self.a_max
        if not np.count_nonzero(limited):
            return GovernedAcceleration(a, limited, False)
        ratio = np.divide(
            magnitude, self.a_max, out=np.full_like(magnitude, np.inf), where=self._a_max_positive
        )
        return GovernedAcceleration(a / ratio.max(), np.ones_like(limited), True)
