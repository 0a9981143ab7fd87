"""Computed torque: PD (optionally PID) on the error plus inverse dynamics on the model."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.control.base import (
    ControlInfo,
    Controller,
    ControllerParams,
    DynamicsModel,
    SearchRange,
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
    ki: integral gain [1/s^3] (scalar or per joint), >= 0; 0 (the default) is plain computed
        torque, bit for bit.
    integral_limit: anti-windup clamp of the integral action ``ki * integral(e)``
        [rad/s^2] (scalar or per joint, > 0), or "auto": ``tau_max_i / M_ii`` at the robot's
        ready (else home) pose, the largest acceleration the joint's torque can give.

    Search space (``dualarm tune``): ``omega_n``, ``zeta`` and ``ki`` (PID computed torque;
    the integral carries what the model misses, e.g. an unknown payload).
    """

    SEARCH_SPACE: ClassVar[dict[str, SearchRange]] = {
        "omega_n": SearchRange(5.0, 80.0, log=True),
        "zeta": SearchRange(0.4, 2.0),
        "ki": SearchRange(1.0, 1e5, log=True),
    }

    omega_n: float | ArrayLike = 25.0
    zeta: float | ArrayLike = 1.0
    ki: float | ArrayLike = 0.0
    integral_limit: float | ArrayLike | str = "auto"


class ComputedTorque(Controller):
    """Computed torque (inverse dynamics) control, with optional integral action.

        e = q - q_d,   a_cmd = a_d - kd e' - kp e - clip(ki integral(e) dt, +-i_max),
        tau = M(q) a_cmd + C(q, v) v + g(q)

    with ``kp = omega_n^2`` and ``kd = 2 zeta omega_n``: on an exact model the error obeys
    ``e'' + kd e' + kp e = 0`` (with ``ki`` > 0: ``e''' + kd e'' + kp e' + ki e = 0``, stable
    for ``ki < kd kp``). Anti-windup: the integral is frozen on joints whose torque saturated
    in the last step, and its action is clamped to ``integral_limit``.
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
        self.ki = per_joint(params.ki, "ki", robot.nv, allow_zero=True)
        self._integral_on = bool(np.any(self.ki > 0))
        limit: float | ArrayLike | str = params.integral_limit
        if isinstance(limit, str):
            if limit != "auto":
                raise ConfigError(
                    f"integral_limit must be a number [rad/s^2] > 0, per-joint numbers or "
                    f"'auto'; got {limit!r}"
                )
            pose = robot.poses.get("ready", robot.poses["home"])
            limit = np.asarray(robot.limits.tau_max) / np.diag(model.mass_matrix(pose))
        self.integral_limit = per_joint(limit, "integral_limit", robot.nv)
        self._integral = np.zeros(robot.nv)
        self._torque = torque_function(model)

    def _reset(self) -> None:
        self._integral = np.zeros(self.nv)

    def _compute(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        a_d: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], ControlInfo]:
        e = q - q_d
        a_cmd = a_d - self.kd * (v - v_d) - self.kp * e
        if self._integral_on:
            grow = ~self.info.saturated  # anti-windup: the last step's saturation
            self._integral[grow] += e[grow] * self.control_dt_s
            lim = self.integral_limit
            a_cmd = a_cmd - np.clip(self.ki * self._integral, -lim, lim)
        return self._limited(self._torque(q, v, a_cmd))
