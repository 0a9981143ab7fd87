"""Slotine-Li adaptive control on Pinocchio's joint-torque regressor.

    e = q - q_d,   v_r = v_d - Lambda e,   a_r = a_d - Lambda e',   s = v - v_r = e' + Lambda e
    tau = Y(q, v, v_r, a_r) pi_hat + armature * a_r - K_D s
    pi_hat' = -Gamma Y(q, v, v_r, a_r)^T s

``pi_hat`` stacks the 10 inertial parameters of every moving body (mass, first moments,
rotational inertia), starting from the controller's model. ``Y(q, v, v_r, a_r) pi`` is
``M(q) a_r + C(q, v) v_r + g(q)`` with the Christoffel-symbol C (for which dM/dt - 2C is
skew-symmetric). Pinocchio's regressor takes one velocity only, so the mixed term is built by
polarisation of the quadratic velocity term Q(x) = C(q, x) x:

    C(q, v) v_r = (Q(v + v_r) - Q(v - v_r)) / 4,
    Y(q, v, v_r, a_r) = Y(q, 0, a_r) + (Y(q, v + v_r, 0) - Y(q, v - v_r, 0)) / 4

(gravity cancels in the difference); ``q``, ``v`` are the measured state and ``q_d``, ``v_d``,
``a_d`` the reference. With it, ``V = 1/2 s^T M s + 1/2 pi~^T Gamma^-1 pi~``
has ``V' = -s^T K_D s <= 0`` on a plant that the parameters can describe.
"""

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
)
from dualarm.dynamics import RegressorModel
from dualarm.errors import ConfigError
from dualarm.robot.model import RobotModel

__all__ = ["SlotineLi", "SlotineLiParams"]


@dataclass(frozen=True)
class SlotineLiParams(ControllerParams):
    """Slotine-Li parameters.

    Attributes:
    lam: surface slope Lambda [1/s].
    kd: damping K_D on s [N m s/rad] (scalar, per joint, or None: from the diagonal inertia
        at the ready pose times ``kd_omega``).
    kd_omega: with kd None, K_D = m_ii * kd_omega [1/s].
    gamma: adaptation gain; Gamma = gamma * diag((|pi_0| + pi_floor)^2), so each parameter
        adapts at a rate relative to its own size [1/(N m rad/s) per s].
    pi_floor: floor of the parameter scaling [SI units of each parameter].

    Search space (``dualarm tune``): ``lam``, ``kd_omega`` and the adaptation gain ``gamma``
    (the default 0.05 learns slowly; the project's own learning test needs 0.5).
    """

    SEARCH_SPACE: ClassVar[dict[str, SearchRange]] = {
        "lam": SearchRange(2.0, 50.0, log=True),
        "kd_omega": SearchRange(5.0, 150.0, log=True),
        "gamma": SearchRange(1e-3, 10.0, log=True),
    }

    lam: float | ArrayLike = 10.0
    kd: float | ArrayLike | None = None
    kd_omega: float = 40.0
    gamma: float = 0.05
    pi_floor: float = 0.05

    def __post_init__(self) -> None:
        for key in ("kd_omega", "gamma", "pi_floor"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value >= 0):
                raise ConfigError(f"Slotine-Li {key} must be >= 0, got {value!r}")


class SlotineLi(Controller):
    """Slotine-Li adaptive controller (see the module docstring for the law)."""

    name = "slotine_li"
    Params = SlotineLiParams

    def __init__(
        self,
        robot: RobotModel,
        dt: float,
        model: DynamicsModel | None,
        params: SlotineLiParams,
    ) -> None:
        super().__init__(robot, dt, model, params)
        if not isinstance(model, RegressorModel):
            raise ConfigError(
                "slotine_li needs a model with a joint-torque regressor and its inertial "
                "parameters (a dualarm.dynamics.RegressorModel, e.g. a dualarm.Dynamics); got "
                + type(model).__name__
            )
        nv = robot.nv
        self.lam = per_joint(params.lam, "lam", nv)
        pose = robot.poses.get("ready", robot.poses["home"])
        kd: ArrayLike = (
            np.diag(model.mass_matrix(pose)) * params.kd_omega if params.kd is None else params.kd
        )
        self.kd = per_joint(kd, "kd", nv)
        self._regressor = model.regressor
        self.pi_0 = np.asarray(model.inertial_parameters(), dtype=np.float64)
        self.gamma = params.gamma * (np.abs(self.pi_0) + params.pi_floor) ** 2
        self.armature = np.asarray(robot.armature, dtype=float)
        self.pi_hat = self.pi_0.copy()
        self._zeros = np.zeros(nv)

    def _reset(self) -> None:
        self.pi_hat = self.pi_0.copy()

    def reference_regressor(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        v_r: NDArray[np.float64],
        a_r: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """``Y(q, v, v_r, a_r)``, shape (nv, 10 * bodies), by polarisation (module docstring).

        Args:
            q: measured positions [rad], shape (nv,).
            v: measured velocities [rad/s].
            v_r: reference velocity ``v_d - Lambda e`` [rad/s].
            a_r: reference acceleration ``a_d - Lambda e'`` [rad/s^2].
        """
        reg = self._regressor
        z = self._zeros
        return reg(q, z, a_r) + 0.25 * (reg(q, v + v_r, z) - reg(q, v - v_r, z))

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
        s = de + self.lam * e
        v_r = v_d - self.lam * e
        a_r = a_d - self.lam * de
        y = self.reference_regressor(q, v, v_r, a_r)
        tau, info = self._limited(y @ self.pi_hat + self.armature * a_r - self.kd * s, s)
        if not np.count_nonzero(info.saturated):  # adapt only while no torque is limited
            self.pi_hat -= self.control_dt_s * self.gamma * (y.T @ s)
        return tau, info
