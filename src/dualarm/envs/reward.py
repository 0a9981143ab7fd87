"""The handling environment's reward: minus tracking error, acceleration excess and squeeze.

Per control step k (the true state at the step's end against the reference at that time)::

    r_k = - w_track   mean_j |q_j - q_ref_j| / tracking_rad
          - w_accel   sum_j max(|a_j| / a_max_j - 1, 0)
          - w_squeeze |f_int| / squeeze_n

with ``a`` the executed accelerations of the step (each joint's physics substep of largest
magnitude, as the metrics count violations) and ``f_int = 0.5 (f_R - f_L) . u`` the internal
(squeeze) force through the box (:func:`dualarm.tasks.handling_metrics.internal_force_series_n`,
positive squeezing, negative pulling apart). An agent step's reward is the mean of its control
steps' ``r_k``, so its scale does not depend on the action repeat.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError

__all__ = ["RewardTerms", "RewardWeights", "squeeze_force_n"]


@dataclass(frozen=True)
class RewardWeights:
    """The reward's weights and scales (module docstring).

    Attributes:
        tracking: w_track >= 0.
        accel_excess: w_accel >= 0.
        squeeze: w_squeeze >= 0.
        tracking_rad: the tracking error that costs w_track [rad], > 0.
        squeeze_n: the squeeze force that costs w_squeeze [N], > 0.
    """

    tracking: float = 1.0
    accel_excess: float = 10.0
    squeeze: float = 0.1
    tracking_rad: float = 0.01
    squeeze_n: float = 100.0

    def __post_init__(self) -> None:
        for key in self.__dataclass_fields__:
            value = getattr(self, key)
            positive = key.endswith(("_rad", "_n"))
            ok = isinstance(value, (int, float)) and np.isfinite(value)
            if not (ok and (value > 0 if positive else value >= 0)):
                raise ConfigError(
                    f"reward weight {key} must be {'> 0' if positive else '>= 0'}, got {value!r}"
                )

    @classmethod
    def from_mapping(cls, values: Mapping[str, float] | None) -> RewardWeights:
        """From a mapping of field names (None: the defaults); unknown names are an error."""
        values = dict(values or {})
        valid = tuple(cls.__dataclass_fields__)
        unknown = sorted(set(values) - set(valid))
        if unknown:
            raise ConfigError(
                f"unknown reward weight(s) {', '.join(map(repr, unknown))}; valid: "
                f"{', '.join(valid)}"
            )
        return cls(**values)


def squeeze_force_n(channels: Mapping[str, NDArray[np.float64]]) -> float:
    """``f_int`` [N] of one step's handling channels (0 where the grasp points coincide)."""
    axis = channels["tool_pos_left"] - channels["tool_pos_right"]
    dist = float(np.sqrt(axis @ axis))
    if dist <= 0.0:
        return 0.0
    force = channels["wrench_right"][:3] - channels["wrench_left"][:3]
    return 0.5 * float(force @ axis) / dist


class RewardTerms:
    """Sums the reward's three terms over the control steps of one agent step.

    Args:
        weights: the weights and scales.
        a_max: per-joint acceleration limit [rad/s^2], shape (nv,).
    """

    def __init__(self, weights: RewardWeights, a_max: NDArray[np.float64]) -> None:
        self.weights = weights
        self._a_max = np.asarray(a_max, dtype=float)
        self._inv_a_max = 1.0 / self._a_max
        self.clear()

    def clear(self) -> None:
        """Start a new agent step."""
        self.n = 0
        self.tracking_rad = 0.0  # the sums of mean |e| [rad], excess [-] and |f_int| [N]
        self.accel_excess = 0.0
        self.squeeze_n = 0.0

    def add(
        self,
        q_error: NDArray[np.float64],
        a: NDArray[np.float64],
        channels: Mapping[str, NDArray[np.float64]],
    ) -> None:
        """Add one control step: the error ``q - q_ref`` [rad], executed ``a`` [rad/s^2]."""
        self.n += 1
        self.tracking_rad += float(np.abs(q_error).sum()) / q_error.size
        over = np.abs(a) - self._a_max
        if np.count_nonzero(over > 0.0):
            self.accel_excess += float(np.maximum(over, 0.0) @ self._inv_a_max)
        self.squeeze_n += abs(squeeze_force_n(channels))

    def reward(self) -> float:
        """The agent step's reward: the mean of its control steps' (0 with none)."""
        if self.n == 0:
            return 0.0
        w = self.weights
        total = (
            w.tracking * self.tracking_rad / w.tracking_rad
            + w.accel_excess * self.accel_excess
            + w.squeeze * self.squeeze_n / w.squeeze_n
        )
        return -total / self.n

    def means(self) -> dict[str, float]:
        """The mean of each term over the agent step, in its units (for ``info``)."""
        n = max(self.n, 1)
        return {
            "tracking_error_mean_rad": self.tracking_rad / n,
            "accel_excess": self.accel_excess / n,
            "squeeze_abs_mean_n": self.squeeze_n / n,
        }
