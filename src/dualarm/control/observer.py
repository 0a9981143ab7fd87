"""Acceleration disturbance observer: what the joints do beyond what the controller commanded.

The controller commands a model acceleration ``a_cmd`` (its torque is ``M_hat a_cmd + h_hat``);
the plant executes ``a = a_cmd + delta``, where ``delta`` lumps everything the model and the
compensation miss (an unknown payload, friction, mass errors, base vibration). The observer
estimates ``delta`` from the measured velocity alone, without differentiating it::

    delta_hat = omega (v - z),        z' = a_cmd + delta_hat

so ``delta_hat`` is ``delta`` seen through a first-order low-pass filter of bandwidth ``omega``
[rad/s] (``delta_hat' = omega (delta - delta_hat)`` for a noise-free v). ``a_cmd + delta_hat``
then predicts the next executed acceleration; the governor bounds that prediction
(:mod:`dualarm.control.governor`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError

__all__ = ["AccelerationObserver"]


class AccelerationObserver:
    """Ramp-tracking velocity-based disturbance observer, per joint (see the module docstring).

    States: the velocity estimate z, the disturbance estimate d and its rate d'. Each period,
    with the innovation ``eps = v - z``::

        z  += dt (a_cmd + d + 3 omega eps)
        d  += dt (d' + 3 omega^2 eps)
        d' += dt (omega^3 eps)

    (a triple pole at -omega): a disturbance that ramps is tracked without lag, and
    :attr:`delta_hat` is the estimate extrapolated to the coming period, ``d + d' dt``.

    Args:
        nv: number of joints.
        bandwidth_rad_s: omega [rad/s], > 0, with ``3 omega dt < 1``.
        dt_s: control period [s], > 0.
    """

    def __init__(
        self, nv: int, bandwidth_rad_s: float | NDArray[np.float64], dt_s: float, order: int = 2
    ) -> None:
        w = np.broadcast_to(np.asarray(bandwidth_rad_s, dtype=float), (nv,)).copy()
        if not (np.all(np.isfinite(w)) and np.all(w >= 0) and np.any(w > 0)):
            raise ConfigError(
                f"observer bandwidth must be >= 0 [rad/s] per joint, some > 0; got {w.tolist()}"
            )
        if order not in (1, 2):
            raise ConfigError(f"observer order must be 1 or 2, got {order!r}")
        limit = 1.0 / (3.0 * dt_s)
        if np.any(w >= limit):
            raise ConfigError(
                f"observer bandwidth {w.max():g} rad/s is too high for the control period "
                f"{dt_s:g} s: 3 bandwidth dt must be < 1 (bandwidth < {limit:g})"
            )
        self.bandwidth_rad_s = w
        self.observed = w > 0
        self._dt = float(dt_s)
        self.order = order
        self._gains = (3.0 * w * self._dt, 3.0 * w * w * self._dt, w**3 * self._dt)
        self._z = np.zeros(nv)
        self._d = np.zeros(nv)
        self._rate = np.zeros(nv)
        self._eps = np.zeros(nv)
        self.delta_hat = np.zeros(nv)
        self._started = False

    def reset(self) -> None:
        """Forget the estimate; the next :meth:`estimate` starts from its velocity."""
        for x in (self._z, self._d, self._rate, self._eps):
            x[:] = 0.0
        self.delta_hat = np.zeros_like(self._z)
        self._started = False

    def estimate(self, v: NDArray[np.float64]) -> NDArray[np.float64]:
        """``delta_hat`` [rad/s^2] for the coming period, given this step's velocity [rad/s]."""
        if not self._started:
            self._z[:] = v
            self._started = True
        np.subtract(v, self._z, out=self._eps)
        if self.order == 1:
            self.delta_hat = self.bandwidth_rad_s * self._eps
        else:
            self.delta_hat = self._d + self._dt * self._rate
        return self.delta_hat

    def commanded(self, a_cmd: NDArray[np.float64]) -> None:
        """Advance the observer by one period with this step's commanded acceleration."""
        if self.order == 1:
            self._z += self._dt * (a_cmd + self.delta_hat)
            return
        g1, g2, g3 = self._gains
        eps = self._eps
        self._z += self._dt * (a_cmd + self._d) + g1 * eps
        self._d += self._dt * self._rate + g2 * eps
        self._rate += g3 * eps
