"""Acceleration disturbance observer: what the joints do beyond what the controller commanded.

The controller commands a model acceleration ``a_cmd`` (its torque is ``M_hat a_cmd + h_hat``);
the plant executes ``a = a_cmd + delta``, where ``delta`` lumps everything the model misses (an
unknown payload, friction, mass errors, base vibration). The observer estimates ``delta`` from
the measured velocity alone, without differentiating it::

    delta_hat = omega (v - z),        z' = a_cmd + delta_hat

so that, for a noise-free v, ``delta_hat' = omega (delta - delta_hat)``: ``delta_hat`` is
``delta`` through a first-order low-pass filter of bandwidth ``omega`` [rad/s]. Each period
``delta_hat`` is read before the command (:meth:`AccelerationObserver.estimate`), and the
command advances ``z`` (:meth:`AccelerationObserver.commanded`, forward Euler). The bandwidth
trades lag against noise: the measured velocity's noise reaches ``delta_hat`` scaled by
``omega``. A joint with bandwidth 0 is not observed (its estimate stays 0).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.errors import ConfigError

__all__ = ["AccelerationObserver"]


class AccelerationObserver:
    """First-order velocity-based disturbance observer, per joint (see the module docstring).

    Args:
        nv: number of joints.
        bandwidth_rad_s: omega per joint [rad/s] (one value or nv), each in [0, 1 / dt_s),
            at least one > 0; 0 leaves that joint unobserved.
        dt_s: control period [s], > 0.

    Raises:
        ConfigError: a bandwidth out of range, or none > 0.
    """

    def __init__(self, nv: int, bandwidth_rad_s: ArrayLike, dt_s: float) -> None:
        w = np.broadcast_to(np.asarray(bandwidth_rad_s, dtype=float), (nv,)).copy()
        limit = 1.0 / float(dt_s)
        if not (np.all(np.isfinite(w)) and np.all(w >= 0.0) and np.any(w > 0.0)):
            raise ConfigError(
                f"observer bandwidth must be >= 0 [rad/s] per joint, some > 0; got {w.tolist()}"
            )
        if np.any(w >= limit):
            raise ConfigError(
                f"observer bandwidth {w.max():g} rad/s is too high for the control period "
                f"{dt_s:g} s: bandwidth * dt must be < 1 (bandwidth < {limit:g} rad/s)"
            )
        self.bandwidth_rad_s = w
        self.observed = w > 0.0
        self._dt = np.full(nv, float(dt_s))
        self._z = np.zeros(nv)
        self.delta_hat = np.zeros(nv)
        self._started = False

    def reset(self) -> None:
        """Forget the estimate; the next :meth:`estimate` starts from its velocity."""
        self._z[:] = 0.0
        self.delta_hat = np.zeros_like(self._z)
        self._started = False

    def estimate(self, v: NDArray[np.float64]) -> NDArray[np.float64]:
        """``delta_hat`` [rad/s^2] for the measured velocity ``v`` [rad/s] of this step."""
        if not self._started:
            self._z[:] = v
            self._started = True
        delta = v - self._z
        delta *= self.bandwidth_rad_s
        self.delta_hat = delta
        return delta

    def commanded(self, a_cmd: NDArray[np.float64]) -> None:
        """Advance the observer by one period with this step's commanded acceleration."""
        step = a_cmd + self.delta_hat
        step *= self._dt
        self._z += step

    def add_commanded(self, a_extra: NDArray[np.float64]) -> None:
        """Count ``a_extra`` [rad/s^2] as commanded too this period (after :meth:`commanded`).

        For a command added outside the controller that fed the observer (a learning agent's
        residual, :mod:`dualarm.control.residual`): without it the observer would take the
        added acceleration for a disturbance of the plant.
        """
        self._z += a_extra * self._dt
