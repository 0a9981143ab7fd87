"""Computed torque: PD on the error plus inverse dynamics on the controller's model."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.control.base import (
    ControlInfo,
    Controller,
    ControllerParams,
    DynamicsModel,
    per_joint,
    torque_function,
)
from dualarm.errors import ConfigError
from dualarm.robot.model import RobotModel

__all__ = ["ComputedTorque", "ComputedTorqueParams"]


@dataclass(frozen=True)
class ComputedTorqueParams(ControllerParams):
    """Computed-torque gains.

    Attributes:
    omega_n: error-dynamics natural frequency [rad/s] (scalar or per joint).
    zeta: error-dynamics damping ratio (scalar or per joint).
    """

    omega_n: float | ArrayLike = 25.0
    zeta: float | ArrayLike = 1.0


class ComputedTorque(Controller):
    """Computed torque (inverse dynamics) control.

        e = q - q_d,   a_cmd = a_d - kd e' - kp e,   tau = M(q) a_cmd + C(q, v) v + g(q)

    with ``kp = omega_n^2`` and ``kd = 2 zeta omega_n``: on an exact model the error obeys
    ``e'' + kd e' + kp e = 0``.
    """

    name = "computed_torque"
    Params = ComputedTorqueParams

    def __init__(
        self,
        robot: RobotModel,
        dt: float,
        model: DynamicsModel | None,
        params: ComputedTorqueParams,
    ) -> None:
        super().__init__(robot, dt, model, params)
        if model is None:
            raise ConfigError(f"{self.name} needs a dynamics model (e.g. a dualarm.Dynamics)")
        w = per_joint(params.omega_n, "omega_n", robot.nv)
        z = per_joint(params.zeta, "zeta", robot.nv)
        self.kp = w**2
        self.kd = 2.0 * z * w
        self._torque = torque_function(model)

    def _compute(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        a_d: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], ControlInfo]:
        a_cmd = a_d - self.kd * (v - v_d) - self.kp * (q - q_d)
        return self._limited(self._torque(q, v, a_cmd))
