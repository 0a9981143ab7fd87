"""The rigid grasp's velocity constraint: with the box welded, both tools move as one body.

While both tools hold one rigid object, the right tool's twist, carried to the left tool's
origin, equals the left tool's::

    A(q) v = 0,   A = [ J_L,lin - J_R,lin + [p_L - p_R]x J_R,ang ]
                      [ J_L,ang - J_R,ang                        ]      (6 x nv)

with ``J_*`` the tools' Jacobians (world-aligned at each tool's origin, [linear; angular])
and ``[r]x`` the cross-product matrix (``omega_R x (p_L - p_R) = -[p_L - p_R]x omega_R``).
A measured velocity ``v_m = v + n`` (encoder noise through the filtered difference) does not
satisfy it. Its projection onto the constraint,

    v_c = v_m - A^T (A A^T)^-1 A v_m,

is the closest velocity that does: the least-squares estimate of ``v`` under the constraint
when every joint's noise has the same variance. It removes the noise in the 6 directions in
which no motion of the held box can be, the part a joint-space controller on each arm would
answer by pushing the arms against each other through the box; the other ``nv - 6``
directions keep theirs (for white noise of variance sigma^2 per joint, the projected noise
has ``(nv - 6) sigma^2`` in all, against ``nv sigma^2``). A true velocity that satisfies the
constraint is unchanged, and nothing is filtered: the estimate adds no lag.

:class:`RigidGraspLayer` feeds any controller the projected velocity from the time the grasp
closes (``[task.grasp] velocity_projection = true``, the weld grasp; docs/grasp.md).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.control.base import ControlInfo, Controller, ControllerLayer, ControllerParams
from dualarm.dynamics import Dynamics
from dualarm.errors import ConfigError

__all__ = ["RigidGraspLayer", "project_velocity", "relative_twist_jacobian"]


def relative_twist_jacobian(dynamics: Dynamics, q: ArrayLike) -> NDArray[np.float64]:
    """``A(q)`` (6, nv): the left tool's twist minus the right tool's, at the left tool.

    Rows: linear velocity [m/s] then angular velocity [rad/s], world axes, per unit joint
    velocity. ``A v = 0`` for every joint velocity that moves the two tools as one rigid body.
    """
    poses, jacobians = dynamics.tool_frames(q)
    right = jacobians["right"]
    out = jacobians["left"] - right
    rx, ry, rz = poses["left"][:3, 3] - poses["right"][:3, 3]
    wx, wy, wz = right[3], right[4], right[5]
    out[0] += ry * wz - rz * wy  # the rows of [r]x J_R,ang, r = p_L - p_R
    out[1] += rz * wx - rx * wz
    out[2] += rx * wy - ry * wx
    return out


def project_velocity(a: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """``v - A^T (A A^T)^-1 A v``: the velocity nearest ``v`` with ``A v = 0``.

    Raises:
        ConfigError: ``A`` has not full row rank (a tool whose Jacobian loses rank: the
            constraint does not fix 6 directions there).
    """
    try:
        y = np.linalg.solve(a @ a.T, a @ v)
    except np.linalg.LinAlgError as exc:
        raise ConfigError(
            "the rigid grasp's constraint Jacobian A(q) is rank-deficient (a singular "
            "arm pose): the velocity cannot be projected"
        ) from exc
    out: NDArray[np.float64] = v - a.T @ y
    return out


class RigidGraspLayer(ControllerLayer):
    """Any controller, fed the measured velocity projected onto the rigid grasp's constraint.

    From ``closed_from_s`` on (the time the grippers hold the box), each step's measured
    velocity goes through :func:`project_velocity` with ``A`` at the measured ``q`` before
    the inner controller sees it; before that, the inner controller gets it as measured.
    The torques, the step's record and the reset are the inner controller's.

    Args:
        inner: the controller.
        dynamics: the robot's Pinocchio model (its tool frames are the grasp's).
        closed_from_s: the time [s] from which both tools hold the box (``-inf``: always).

    Attributes:
        projected: whether the last step's velocity was projected.
    """

    name = "rigid_grasp"
    Params = ControllerParams

    def __init__(self, inner: Controller, dynamics: Dynamics, closed_from_s: float) -> None:
        if np.isnan(closed_from_s):
            raise ConfigError("closed_from_s must be a time [s] or -inf, got nan")
        super().__init__(inner, inner.params)
        self.dynamics = dynamics
        self.closed_from_s = float(closed_from_s)
        self.projected = False

    def _reset(self) -> None:
        super()._reset()
        self.projected = False

    def _compute(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        a_d: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], ControlInfo]:
        self.projected = self.t_s >= self.closed_from_s
        if self.projected:
            v = project_velocity(relative_twist_jacobian(self.dynamics, q), v)
        tau = self.inner.compute(self.t_s, q, v, q_d, v_d, a_d)
        return tau, self.inner.info

    def describe(self) -> dict[str, Any]:
        """The inner controller's description, with the projection's start time."""
        out = self.inner.describe()
        out["velocity_projection"] = {"closed_from_s": self.closed_from_s}
        return out
