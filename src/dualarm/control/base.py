"""The controller interface, parameter handling and torque clipping shared by every controller.

A controller is a function of state it does not own: each control period it reads the
measured ``(t, q, v)`` and the reference ``(q_d, v_d, a_d)`` and returns joint torques. It
never sees the plant; what it knows of the robot is its model (a :class:`dualarm.Dynamics`,
possibly different from the plant).
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.dynamics import DynamicsModel
from dualarm.errors import ConfigError
from dualarm.robot.model import RobotModel

__all__ = ["Controller", "ControllerParams", "DynamicsModel", "per_joint"]


def per_joint(
    value: float | ArrayLike, name: str, nv: int, positive: bool = True, allow_zero: bool = False
) -> NDArray[np.float64]:
    """Broadcast a scalar or per-joint gain to shape (nv,), validated.

    Raises:
        ConfigError: wrong length, NaN, or not > 0 (>= 0 with ``allow_zero``).
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(nv, float(arr))
    if arr.shape != (nv,):
        raise ConfigError(f"{name} must be a scalar or have length {nv}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr.tolist()}")
    if positive:
        bad = arr < 0 if allow_zero else arr <= 0
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            bound = ">= 0" if allow_zero else "> 0"
            raise ConfigError(f"{name} must be {bound}; entry {i} is {arr[i]:g}")
    arr.setflags(write=False)
    return arr


@dataclasses.dataclass(frozen=True)
class ControllerParams:
    """Base of every controller's parameter dataclass (fields are the valid keywords)."""

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The valid parameter names."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_kwargs(cls, controller: str, **kwargs: Any) -> ControllerParams:
        """Build from keywords, rejecting unknown ones with the list of valid names."""
        valid = cls.field_names()
        unknown = sorted(set(kwargs) - set(valid))
        if unknown:
            raise ConfigError(
                f"unknown parameter(s) {', '.join(map(repr, unknown))} for controller "
                f"{controller!r}; valid: {', '.join(valid)}"
            )
        return cls(**kwargs)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python form (arrays as lists), for logs and reports."""
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out[f.name] = value.tolist() if isinstance(value, np.ndarray) else value
        return out


class Controller(ABC):
    """Base class: ``tau = compute(t, q, v, q_d, v_d, a_d)``, clipped to +-tau_max.

    Args:
        robot: the robot (its limits bound the torques).
        dt: control period [s], > 0.
        model: the dynamics the controller believes in (may differ from the plant).
        params: the controller's parameter dataclass.

    Attributes:
        saturated: per joint, whether the last torque was clipped to +-tau_max.
    """

    name: ClassVar[str] = ""
    Params: ClassVar[type[ControllerParams]] = ControllerParams

    def __init__(
        self,
        robot: RobotModel,
        dt: float,
        model: DynamicsModel | None,
        params: ControllerParams,
    ) -> None:
        if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0):
            raise ConfigError(f"dt must be a finite control period > 0 [s], got {dt!r}")
        self.robot = robot
        self.nv = robot.nv
        self.dt = float(dt)
        self.model = model
        self.params = params
        self.tau_max = np.array(robot.limits.tau_max)
        self._neg_tau_max = -self.tau_max
        self.a_max = np.array(robot.limits.a_max)
        self.saturated = np.zeros(self.nv, dtype=bool)
        self.reset()

    def reset(self) -> None:
        """Restore the initial internal state (integrators, adapted parameters, filters)."""
        self.saturated = np.zeros(self.nv, dtype=bool)
        self._reset()

    def _reset(self) -> None:  # noqa: B027 - optional hook
        """Reset a subclass's own state."""

    def compute(
        self,
        t: float,
        q: ArrayLike,
        v: ArrayLike,
        q_d: ArrayLike,
        v_d: ArrayLike,
        a_d: ArrayLike,
    ) -> NDArray[np.float64]:
        """Joint torques [N m] for the measured state and the reference at time t [s].

        Args:
            t: time [s].
            q: measured joint positions [rad], shape (nv,).
            v: measured joint velocities [rad/s], shape (nv,).
            q_d: reference positions [rad], shape (nv,).
            v_d: reference velocities [rad/s], shape (nv,).
            a_d: reference accelerations [rad/s^2], shape (nv,).

        Raises:
            ConfigError: an input has the wrong shape or is not finite.
        """
        try:
            stack = np.array((q, v, q_d, v_d, a_d), dtype=float)
        except ValueError:
            stack = np.empty(0)
        if stack.shape != (5, self.nv):
            for name, x in zip(("q", "v", "q_d", "v_d", "a_d"), (q, v, q_d, v_d, a_d)):
                shape = np.shape(x)
                if shape != (self.nv,):
                    raise ConfigError(f"{name} must have shape ({self.nv},), got {shape}")
        if not np.isfinite(stack).all():
            k, i = (int(x[0]) for x in np.nonzero(~np.isfinite(stack)))
            name = ("q", "v", "q_d", "v_d", "a_d")[k]
            raise ConfigError(f"{name} must be finite; entry {i} is {stack[k, i]}")
        self._stack = stack
        tau = self._compute(float(t), *stack)
        return self._clip(tau)

    @abstractmethod
    def _compute(
        self,
        t: float,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        a_d: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """Unclipped torques; inputs are validated arrays of shape (nv,)."""

    def _clip(self, tau: NDArray[np.float64]) -> NDArray[np.float64]:
        self.saturated = np.abs(tau) > self.tau_max
        return np.minimum(np.maximum(tau, self._neg_tau_max), self.tau_max)

    def describe(self) -> dict[str, Any]:
        """Name, control period and parameters, for logs and reports."""
        return {"controller": self.name, "dt_s": self.dt, "params": self.params.to_dict()}


def model_torque(
    model: DynamicsModel, q: NDArray[np.float64], v: NDArray[np.float64], a: NDArray[np.float64]
) -> NDArray[np.float64]:
    """M(q) a + C(q, v) v + g(q) with the model's fastest path (Pinocchio RNEA when it has one)."""
    rnea = getattr(model, "rnea", None)
    if rnea is not None:
        return np.asarray(rnea(q, v, a))
    return model.mass_matrix(q) @ a + model.coriolis_matrix(q, v) @ v + model.gravity(q)
