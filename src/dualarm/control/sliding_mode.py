"""Sliding-mode control (paper eq. 17-22) and its sliding surface, shared with the composite.

    e = q - q_d,   s = e' + Lambda e (+ sync coupling),
    a_cmd = q_d'' - Lambda e' - K sw(s / Phi),   tau = M(q) a_cmd + C(q, v) v + g(q)

``sw`` is ``sign`` (the paper's eq. 22), ``sat`` (boundary layer of half-width Phi, default:
it removes chattering, the paper's own future work) or ``tanh``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.control.base import (
    Controller,
    ControllerParams,
    DynamicsModel,
    model_torque,
    per_joint,
)
from dualarm.errors import ConfigError
from dualarm.robot.model import RobotModel

__all__ = ["SWITCHING", "SlidingMode", "SlidingModeParams", "SlidingSurface", "switch"]

SWITCHING = ("sign", "sat", "tanh")


def switch(kind: str, s: NDArray[np.float64], phi: NDArray[np.float64]) -> NDArray[np.float64]:
    """The switching function sw(s / Phi): sign, saturation or tanh, element-wise."""
    if kind == "sat":
        return np.minimum(np.maximum(s / phi, -1.0), 1.0)
    if kind == "tanh":
        return np.tanh(s / phi)
    return np.sign(s)


class SlidingSurface:
    """``s = e' + Lambda e`` plus an optional left/right coupling on paired joints.

    With ``sync_gain`` kappa > 0, paired joints (l, r) with mirror sign m share the error
    difference ``d = e_l - m e_r`` (zero when both arms are equally off): ``s_l += kappa d``
    and ``s_r -= m kappa d``, and the surface's rate term gains ``kappa d'`` likewise, so the
    sliding dynamics drive each arm's own error and the left/right difference to zero.
    """

    def __init__(self, robot: RobotModel, lam: NDArray[np.float64], sync_gain: float) -> None:
        self.lam = lam
        self.sync_gain = float(sync_gain)
        pairs = np.array(robot.pairs, dtype=int).reshape(-1, 2)
        self._left, self._right = pairs[:, 0], pairs[:, 1]
        self._mirror = np.asarray(robot.mirror, dtype=float)

    def _coupling(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        d = x[self._left] - self._mirror * x[self._right]
        out = np.zeros_like(x)
        out[self._left] = self.sync_gain * d
        out[self._right] = -self._mirror * self.sync_gain * d
        return out

    def compute(
        self, e: NDArray[np.float64], de: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The surface s and its feedback rate term r, with s' = e'' + r.

        Returns:
            (s, r): ``s = e' + Lambda e + coupling(e)``, ``r = Lambda e' + coupling(e')``.
        """
        s = de + self.lam * e
        r = self.lam * de
        if self.sync_gain > 0.0:
            s = s + self._coupling(e)
            r = r + self._coupling(de)
        return s, r


@dataclass(frozen=True)
class SlidingModeParams(ControllerParams):
    """Sliding-mode parameters.

    Attributes:
    lam: surface slope Lambda [1/s] (scalar or per joint).
    k: switching gain K [rad/s^2] (scalar or per joint).
    phi: boundary-layer half-width Phi [rad/s] (used by sat and tanh).
    switching: "sign" (paper eq. 22), "sat" (default) or "tanh".
    sync_gain: left/right coupling kappa [1/s] on paired joints; 0 turns it off.
    """

    lam: float | ArrayLike = 20.0
    k: float | ArrayLike = 4.0
    phi: float | ArrayLike = 0.05
    switching: str = "sat"
    sync_gain: float = 0.0

    def __post_init__(self) -> None:
        if self.switching not in SWITCHING:
            raise ConfigError(
                f"switching must be one of {', '.join(SWITCHING)}; got {self.switching!r}"
            )
        if not (np.isfinite(self.sync_gain) and self.sync_gain >= 0):
            raise ConfigError(f"sync_gain must be >= 0 [1/s], got {self.sync_gain!r}")


class SlidingMode(Controller):
    """Sliding-mode control on the controller's model (paper eq. 17-22).

        s = e' + Lambda e,   a_cmd = a_d - Lambda e' - K sw(s / Phi),
        tau = M(q) a_cmd + C(q, v) v + g(q)

    On an exact model the surface obeys ``s' = -K sw(s / Phi)``.
    """

    name = "smc"
    Params = SlidingModeParams

    def __init__(
        self,
        robot: RobotModel,
        dt: float,
        model: DynamicsModel | None,
        params: SlidingModeParams,
    ) -> None:
        nv = robot.nv
        self.lam = per_joint(params.lam, "lam", nv)
        self.k = per_joint(params.k, "k", nv, allow_zero=True)
        self.phi = per_joint(params.phi, "phi", nv)
        self.surface = SlidingSurface(robot, self.lam, params.sync_gain)
        self.switching = params.switching
        self.s = np.zeros(nv)
        super().__init__(robot, dt, model, params)

    def _reset(self) -> None:
        self.s = np.zeros(self.nv)

    def nominal_acceleration(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        a_d: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """``a_d - r - K sw(s / Phi)``: the acceleration the sliding law asks of the joints."""
        return self._sliding_law(q - q_d, v - v_d, a_d)

    def _sliding_law(
        self, e: NDArray[np.float64], de: NDArray[np.float64], a_d: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        s, r = self.surface.compute(e, de)
        self.s = s
        return a_d - r - self.k * switch(self.switching, s, self.phi)

    def _compute(
        self,
        t: float,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        a_d: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        assert self.model is not None
        return model_torque(self.model, q, v, self.nominal_acceleration(q, v, q_d, v_d, a_d))
