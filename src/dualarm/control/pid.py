"""Independent-joint PID: the "traditional PID" the paper compares against."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.control.base import (
    ControlInfo,
    Controller,
    ControllerParams,
    DynamicsModel,
    SearchRange,
    per_joint,
)
from dualarm.errors import ConfigError
from dualarm.robot.model import RobotModel

__all__ = ["PID", "PIDParams"]


@dataclass(frozen=True)
class PIDParams(ControllerParams):
    """PID gains, per joint or one for all.

    Gains not given are set from the model's diagonal inertia at the robot's "ready" (else
    "home") pose, as an engineer tunes a decentralised loop: ``kp = m_ii omega_n^2``,
    ``kd = 2 zeta omega_n m_ii``, ``ki = kp / t_i``.

    Attributes:
        kp: proportional gain [N m/rad]; None: from omega_n.
        ki: integral gain [N m/(rad s)]; None: kp / t_i.
        kd: derivative gain [N m s/rad]; None: from omega_n and zeta.
        omega_n: closed-loop natural frequency for the automatic gains [rad/s].
        zeta: damping ratio for the automatic gains.
        t_i: integral time for the automatic ki [s].
        integral_limit: anti-windup clamp of the integral action, as a fraction of tau_max.

    Search space (``dualarm tune``): the three numbers an engineer tunes a decentralised loop
    by, ``omega_n``, ``zeta`` and ``t_i``, which set every joint's kp, kd and ki.
    """

    SEARCH_SPACE: ClassVar[dict[str, SearchRange]] = {
        "omega_n": SearchRange(5.0, 80.0, log=True),
        "zeta": SearchRange(0.4, 2.0),
        "t_i": SearchRange(0.05, 5.0, log=True),
    }

    kp: float | ArrayLike | None = None
    ki: float | ArrayLike | None = None
    kd: float | ArrayLike | None = None
    omega_n: float = 30.0
    zeta: float = 1.0
    t_i: float = 0.5
    integral_limit: float = 0.5

    def __post_init__(self) -> None:
        for key in ("omega_n", "zeta", "t_i", "integral_limit"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"PID {key} must be > 0, got {value!r}")


class PID(Controller):
    """Independent-joint PID with anti-windup, no model and no feedforward.

        e = q - q_d,   tau = -(kp e + ki integral(e) dt + kd e')

    with ``q``, ``v`` the measured state and ``q_d``, ``v_d`` the reference (``a_d`` unused).

    Anti-windup: the integral is frozen on joints whose torque saturated in the last step,
    and its action is clamped to ``integral_limit * tau_max``.
    """

    name = "pid"
    Params = PIDParams

    def __init__(
        self, robot: RobotModel, dt: float, model: DynamicsModel | None, params: PIDParams
    ) -> None:
        super().__init__(robot, dt, model, params)
        nv = robot.nv
        pose = robot.poses.get("ready", robot.poses["home"])
        m_ii = np.diag(model.mass_matrix(pose)) if model is not None else np.ones(nv)
        w, z = params.omega_n, params.zeta
        kp_auto = m_ii * w**2
        self.kp = per_joint(kp_auto if params.kp is None else params.kp, "kp", nv)
        self.kd = per_joint(2 * z * w * m_ii if params.kd is None else params.kd, "kd", nv)
        ki = self.kp / params.t_i if params.ki is None else params.ki
        self.ki = per_joint(ki, "ki", nv, allow_zero=True)
        self._i_max = params.integral_limit * np.asarray(robot.limits.tau_max)
        self._integral = np.zeros(nv)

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
        de = v - v_d
        grow = ~self.info.saturated  # anti-windup: the last step's saturation
        self._integral[grow] += e[grow] * self.control_dt_s
        i_term = np.clip(self.ki * self._integral, -self._i_max, self._i_max)
        return self._limited(-(self.kp * e + i_term + self.kd * de))

    def describe(self) -> dict[str, Any]:
        """Parameters plus the gains in use."""
        out = super().describe()
        out["gains"] = {"kp": self.kp.tolist(), "ki": self.ki.tolist(), "kd": self.kd.tolist()}
        return out
