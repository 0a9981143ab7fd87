"""The handling environment's reward: minus tracking error, acceleration excess and squeeze.

Per control step k (the true state at the step's end against the reference at that time)::

    r_k = - w_track   mean_j |q_j - q_ref_j| / tracking_rad
          - w_accel   sum_j max(|a_j| / a_max_j - 1, 0)
          - w_squeeze |f_int| / squeeze_n

with ``a`` the executed accelerations of the step (each joint's physics substep of largest
magnitude, as the metrics count violations) and ``f_int = 0.5 (f_R - f_L) . u`` the internal
(squeeze) force through the box, as
:func:`dualarm.tasks.handling_metrics.internal_force_series_n` defines it (positive
squeezing, negative pulling apart; 0 where the grasp points coincide). An agent step's reward
is the mean of its control steps' ``r_k``, so its scale does not depend on the action repeat.

An episode that a safety stop ends (terminated) is charged ``w_stop`` for every agent step it
cut off: every step's reward is negative, so without that charge ending early would pay (a
policy trained without it learns to trip the safety stop).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError

__all__ = ["RewardTerms", "RewardWeights"]


@dataclass(frozen=True)
class RewardWeights:
    """The reward's weights and scales (module docstring).

    Attributes:
        tracking: w_track >= 0.
        accel_excess: w_accel >= 0.
        squeeze: w_squeeze >= 0.
        stop: w_stop >= 0, charged per agent step a safety stop cuts off.
        tracking_rad: the tracking error that costs w_track [rad], > 0.
        squeeze_n: the squeeze force that costs w_squeeze [N], > 0.
    """

    tracking: float = 1.0
    accel_excess: float = 10.0
    squeeze: float = 0.1
    stop: float = 1.0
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


class RewardTerms:
    """Collects the control steps of one agent step; the reward's terms in one pass at its end.

    Args:
        weights: the weights and scales.
        a_max: per-joint acceleration limit [rad/s^2], shape (nv,).
        n_max: control steps per agent step at most (the action repeat).
    """

    def __init__(self, weights: RewardWeights, a_max: NDArray[np.float64], n_max: int) -> None:
        self.weights = weights
        self._a_max = np.asarray(a_max, dtype=float)
        nv = self._a_max.size
        self._q_error = np.zeros((n_max, nv))
        self._a = np.zeros((n_max, nv))
        self._channels: list[Mapping[str, NDArray[np.float64]]] = []
        self.n = 0

    def clear(self) -> None:
        """Start a new agent step."""
        self.n = 0
        self._channels = []

    def add(
        self,
        q: NDArray[np.float64],
        q_ref: NDArray[np.float64],
        a: NDArray[np.float64],
        channels: Mapping[str, NDArray[np.float64]],
    ) -> None:
        """Add one control step: true ``q`` and reference ``q_ref`` [rad], executed ``a``.

        ``a`` [rad/s^2]; ``channels``: the handling task's channels of the step (kept, not
        copied: the task makes them anew each step).
        """
        k = self.n
        np.subtract(q, q_ref, out=self._q_error[k])
        self._a[k] = a
        self._channels.append(channels)
        self.n = k + 1

    def means(self) -> dict[str, float]:
        """The mean of each term over the agent step, in its units (0 with no step)."""
        n = self.n
        if n == 0:
            return {"tracking_error_mean_rad": 0.0, "accel_excess": 0.0, "squeeze_abs_mean_n": 0.0}
        tracking = float(np.abs(self._q_error[:n]).mean())
        excess = np.maximum(np.abs(self._a[:n]) / self._a_max - 1.0, 0.0)
        rows = self._channels
        axis = np.array([c["tool_pos_left"] for c in rows]) - [c["tool_pos_right"] for c in rows]
        dist = np.sqrt(np.einsum("ij,ij->i", axis, axis))
        force = np.array([c["wrench_right"][:3] for c in rows]) - [
            c["wrench_left"][:3] for c in rows
        ]
        along = 0.5 * np.einsum("ij,ij->i", force, axis)
        squeeze = np.divide(np.abs(along), dist, out=np.zeros(n), where=dist > 0.0)
        return {
            "tracking_error_mean_rad": tracking,
            "accel_excess": float(excess.sum()) / n,
            "squeeze_abs_mean_n": float(squeeze.mean()),
        }

    def reward(self, means: Mapping[str, float] | None = None) -> float:
        """The agent step's reward, the mean of its control steps' (from :meth:`means`)."""
        m = self.means() if means is None else means
        w = self.weights
        return -(
            w.tracking * m["tracking_error_mean_rad"] / w.tracking_rad
            + w.accel_excess * m["accel_excess"]
            + w.squeeze * m["squeeze_abs_mean_n"] / w.squeeze_n
        )
