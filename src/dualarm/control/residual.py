"""A residual joint acceleration on top of a controller's: what a learning agent adds.

The wrapped controller computes its torque ``tau`` as usual; the residual adds the torque of
an extra joint acceleration on the controller's own model::

    a_c   = the controller's commanded acceleration (below)
    up    = max(b - a_c, 0),   down = max(b + a_c, 0)       the headroom to +-b per joint
    a_res = f (max(u, 0) up - max(-u, 0) down),              u in [-1, 1]^nv, f in (0, 1]
    tau'  = sat(M_hat(q) (a_model + a_res) + h_hat(q, v))    limited to +-tau_max

where ``M_hat a_model + h_hat`` is the law's own torque before its limit (``a_model``, its
model acceleration, below): ``tau' = tau + M_hat a_res`` wherever nothing saturates. Per
joint, ``a_c + a_res`` stays within ``[-b, b]`` whenever ``a_c`` is (u = +-1 reaches the
bound when f = 1), and where the controller's own command is already beyond it the residual
can only bring it back (``-b <= a_c + a_res <= max(a_c, b)`` and the mirror image). ``b`` is
the controller's own acceleration bound: its governor's ``(1 - margin) a_max - reserve`` for
the composite with a governor, else ``a_max``; either is <= a_max. The bound is on the
*commanded* acceleration (what the controller's model predicts the joints execute), not on
the executed one: the plant differs from the model, and a torque limited at tau_max delivers
less (``info.saturated`` says where).

The controller's commanded acceleration, for the controllers that have one (each law's own,
before its torque is limited):

- ``computed_torque``: ``a_c = a_d - kd e' - kp e`` (``a_model = a_c``);
- ``smc``: the sliding law's ``a_c = a_d - Lambda e' - K sw(s / Phi)`` (``a_model = a_c``);
- ``composite``: what its governor bounds, the acceleration it predicts the joints execute:
  ``a_c = a_gov - theta_hat + delta_hat`` on joints with a disturbance observer, ``a_gov`` on
  the others (``a_model = a_gov - theta_hat``). Its observer is told of
  the residual (:meth:`AccelerationObserver.add_commanded`), or it would take the residual for
  a disturbance and the governor would cancel it.

PID commands a torque with no model acceleration behind it, and Slotine-Li's model is its
adapted parameters: neither has a commanded acceleration, and wrapping them is an error.
While the action is zero the wrapper returns the controller's torque and info untouched (a run
with a zero action is bit-identical to the plain run).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.control.base import (
    ControlInfo,
    Controller,
    ControllerLayer,
    ControllerParams,
    torque_function,
)
from dualarm.control.composite import Composite
from dualarm.control.computed_torque import ComputedTorque
from dualarm.control.sliding_mode import SlidingMode
from dualarm.errors import ConfigError

__all__ = ["RESIDUAL_CONTROLLERS", "ResidualAcceleration", "ResidualParams"]

RESIDUAL_CONTROLLERS = ("composite", "smc", "computed_torque")
"""The registered controllers with a commanded acceleration a residual can be added to."""

Forward = Callable[[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]], Any]


@dataclass(frozen=True)
class ResidualParams(ControllerParams):
    """The residual's parameter.

    Attributes:
        scale: f in (0, 1], the fraction of the headroom that an action of +-1 reaches.
    """

    scale: float = 1.0

    def __post_init__(self) -> None:
        if not (isinstance(self.scale, (int, float)) and 0.0 < self.scale <= 1.0):
            raise ConfigError(
                f"residual_scale must be in (0, 1] (a fraction of the headroom), got {self.scale!r}"
            )


class ResidualAcceleration(ControllerLayer):
    """``inner``'s torque plus the torque of a bounded residual acceleration (module docstring).

    Args:
        inner: the controller to add to (composite, smc or computed_torque).
        scale: f in (0, 1], the fraction of the headroom an action of +-1 reaches.

    Attributes:
        inner: the wrapped controller.
        bound: b [rad/s^2] per joint, the bound the commanded acceleration is kept within.
        action: the action u in [-1, 1] per joint (:meth:`set_action`), shape (nv,).
        commanded_acceleration: ``a_c`` of the last step with a nonzero action [rad/s^2].
        residual_acceleration: ``a_res`` of the last step [rad/s^2] (zero with a zero action).
        inner_torque: ``inner``'s own torque of the last step [N m] (before the residual's).

    Raises:
        ConfigError: ``inner`` has no commanded acceleration (PID, Slotine-Li, or any other
            class), or a bad ``scale``.
    """

    name = "residual"
    Params = ResidualParams

    def __init__(self, inner: Controller, scale: float = 1.0) -> None:
        if not isinstance(inner, (SlidingMode, ComputedTorque)) or inner.model is None:
            raise ConfigError(
                f"a residual acceleration needs a controller that commands an acceleration "
                f"through its model ({', '.join(RESIDUAL_CONTROLLERS)}); got "
                f"{inner.name or type(inner).__name__!r}, which commands a torque only"
            )
        super().__init__(inner, ResidualParams(scale))
        model = inner.model
        self._torque = torque_function(model)
        aba = getattr(model, "aba", None)
        self._aba: Forward | None = aba if callable(aba) else None
        nv = self.nv
        self._zeros = np.zeros(nv)
        self._zeros.setflags(write=False)
        governor = inner.governor if isinstance(inner, Composite) else None
        self.bound = np.array(self.a_max if governor is None else governor.a_max, dtype=float)
        self._scale = float(scale)
        self.action = np.zeros(nv)
        self._active = False
        self.commanded_acceleration = np.zeros(nv)
        self.residual_acceleration = np.zeros(nv)
        self.inner_torque = np.zeros(nv)

    # ------------------------------------------------------------------ the action
    def set_action(self, action: ArrayLike) -> None:
        """Set the action u [-] held from the next :meth:`compute` on.

        Raises:
            ConfigError: not nv finite numbers within [-1, 1].
        """
        u = np.array(action, dtype=np.float64).reshape(-1)
        if u.shape != (self.nv,):
            raise ConfigError(f"action must have {self.nv} entries, got shape {np.shape(action)}")
        bad = ~(np.isfinite(u) & (np.abs(u) <= 1.0))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ConfigError(f"action entries must be in [-1, 1]; entry {i} is {u[i]!r}")
        self.action = u
        self._active = bool(np.count_nonzero(u))

    def _reset(self) -> None:
        super()._reset()
        self.action = np.zeros(self.nv)
        self._active = False
        self.residual_acceleration = self._zeros

    # ------------------------------------------------------------------ the law
    def compute(
        self,
        t: float,
        q: ArrayLike,
        v: ArrayLike,
        q_d: ArrayLike,
        v_d: ArrayLike,
        a_d: ArrayLike,
    ) -> NDArray[np.float64]:
        """``inner``'s torque plus the residual's [N m] (see :meth:`Controller.compute`).

        ``inner`` checks the inputs; with a zero action its torque and info are returned as
        they are.
        """
        inner = self.inner
        self.t_s = float(t)
        tau = inner.compute(t, q, v, q_d, v_d, a_d)
        self.inner_torque = tau
        if not self._active:
            self.info = inner.info
            self.residual_acceleration = self._zeros
            return tau
        x = [np.asarray(a, dtype=np.float64) for a in (q, v, q_d, v_d, a_d)]
        out, self.info = self._add_residual(tau, *x)
        return out

    def _compute(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        a_d: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], ControlInfo]:
        # the base class's path (compute() is overridden so as not to check the inputs twice)
        tau = self.inner.compute(self.t_s, q, v, q_d, v_d, a_d)
        if not self._active:
            return tau, self.inner.info
        return self._add_residual(tau, q, v, q_d, v_d, a_d)

    def commanded(  # noqa: PLR0913 - the state and reference the law saw
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        a_d: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The inner law's ``(a_c, a_model)`` of its last step [rad/s^2].

        ``a_c`` is its commanded acceleration (module docstring), ``a_model`` the model
        acceleration of its torque before the limit (``tau = M_hat a_model + h_hat``). Call it
        right after ``inner.compute`` on the same arguments.
        """
        inner = self.inner
        if isinstance(inner, Composite):
            comp = inner.use_compensation
            a_model = inner.a_gov - inner.theta_hat if comp else inner.a_gov
            observer = inner.observer
            if observer is None:
                return inner.a_gov, a_model
            offset = observer.delta_hat - inner.theta_hat if comp else observer.delta_hat
            return inner.a_gov + np.where(observer.observed, offset, 0.0), a_model
        if isinstance(inner, SlidingMode):
            a_c = inner.nominal_acceleration(q, v, q_d, v_d, a_d)
        else:
            assert isinstance(inner, ComputedTorque)
            a_c = a_d - inner.kd * (v - v_d) - inner.kp * (q - q_d)
        return a_c, a_c

    def _add_residual(  # noqa: PLR0913 - the law's torque, state and reference
        self,
        tau: NDArray[np.float64],
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        a_d: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], ControlInfo]:
        inner = self.inner
        a_c, a_model = self.commanded(q, v, q_d, v_d, a_d)
        u = self.action
        up = np.maximum(self.bound - a_c, 0.0)
        down = np.maximum(self.bound + a_c, 0.0)
        a_res = self._scale * (np.maximum(u, 0.0) * up - np.maximum(-u, 0.0) * down)
        self.commanded_acceleration = a_c
        self.residual_acceleration = a_res
        # the law's torque on its model acceleration plus the residual, limited once
        tau_new = self._torque(q, v, a_model + a_res)
        out, info = self._limited(tau_new, inner.info.s, inner.info.accel_limited)
        if isinstance(inner, Composite) and inner.observer is not None:
            # the observer was told a_model: tell it the rest the torque commands
            a_added = a_res
            if np.count_nonzero(info.saturated):
                a_added = self.model_acceleration(q, v, out) - a_model
            inner.observer.add_commanded(a_added)
        return out, info

    def describe(self) -> dict[str, Any]:
        """The residual's parameters and the wrapped controller's description."""
        out = super().describe()
        out["inner"] = self.inner.describe()
        return out

    def model_acceleration(
        self, q: NDArray[np.float64], v: NDArray[np.float64], tau: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """``M_hat(q)^-1 (tau - C_hat(q, v) v - g_hat(q))`` [rad/s^2] on the controller's model."""
        if self._aba is not None:
            return np.asarray(self._aba(q, v, tau), dtype=float)
        assert self.model is not None  # checked in the constructor
        mass = self.model.mass_matrix(q)
        return np.asarray(
            np.linalg.solve(mass, tau - self._torque(q, v, self._zeros)), dtype=np.float64
        )
