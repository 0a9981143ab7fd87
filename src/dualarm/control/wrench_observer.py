"""Sensorless tool wrenches: a generalized-momentum observer and the tool Jacobians.

With the generalized momentum ``p = M(q) v`` the robot's dynamics read
``p' = tau + C(q, v)^T v - g(q) + tau_ext`` (``M' = C + C^T``), so the residual

    r[k] = K (p[k] - p[0] - sum_j (tau[j] + C^T v - g + r[j-1]) dt)

follows the external joint torque through a first-order lag ``r' = K (tau_ext - r)``, with no
acceleration measured (De Luca's momentum observer). The external torque of two tool wrenches
``F_L``, ``F_R`` on the robot is ``J^T [F_L; F_R]``; the tools exert the opposite on the object:

    w = -(J^T)^+ r        (12,), least squares over the nv joints.

Everything the model leaves out shows up in ``r`` as if it were a tool wrench: the plant's
joint friction, its mass and inertia differences, the torques lost to saturation.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from dualarm.dynamics import Dynamics
from dualarm.errors import ConfigError

if TYPE_CHECKING:
    from dualarm.control.internal_force import ToolKinematics

__all__ = ["MomentumObserver"]


class MomentumObserver:
    """Estimates the wrench each tool exerts on the held object from joint torques.

    Args:
        dynamics: the robot's model (M, C, g, tool Jacobians).
        control_dt_s: the period of :meth:`measure` calls [s] > 0.
        bandwidth_rad_s: the observer gain K [rad/s] > 0.
    """

    def __init__(self, dynamics: Dynamics, control_dt_s: float, bandwidth_rad_s: float) -> None:
        if not (np.isfinite(bandwidth_rad_s) and bandwidth_rad_s > 0):
            raise ConfigError(f"observer bandwidth_rad_s must be > 0, got {bandwidth_rad_s!r}")
        self.dynamics = dynamics
        self.dt = float(control_dt_s)
        self.k = float(bandwidth_rad_s)
        self.reset()

    def reset(self) -> None:
        """Forget the momentum's start and the residual."""
        self._p0: NDArray[np.float64] | None = None
        self._sum = np.zeros(0)
        self.residual = np.zeros(0)

    def measure(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        tau: NDArray[np.float64],
        kinematics: ToolKinematics,
    ) -> NDArray[np.float64]:
        """Both tool wrenches on the object, (2, 6), world frame, about the tool frames.

        Args:
            q: the measured joint positions [rad].
            v: the measured joint velocities [rad/s].
            tau: the torque commanded over the last period [N m].
            kinematics: the tools' kinematics at q (their stacked Jacobian is used).
        """
        dyn = self.dynamics
        p = dyn.mass_matrix(q) @ v
        if self._p0 is None:
            self._p0 = p
            self._sum = np.zeros_like(p)
            self.residual = np.zeros_like(p)
        else:
            beta = dyn.coriolis_matrix(q, v).T @ v - dyn.gravity(q)
            self._sum += (np.asarray(tau, dtype=float) + beta + self.residual) * self.dt
            self.residual = self.k * (p - self._p0 - self._sum)
        on_robot = np.linalg.lstsq(kinematics.jacobian.T, self.residual, rcond=None)[0]
        return -on_robot.reshape(2, 6)
