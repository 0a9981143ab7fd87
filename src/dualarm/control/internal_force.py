"""Internal-force regulation: a layer around any controller that holds a squeeze set-point.

Two tools hold one object by friction. The layer measures both tool wrenches (wrist F/T
sensors, or sensorless from the joint torques: :mod:`dualarm.control.wrench_observer`),
splits them through the grasp matrix of the two contact frames into the object's net wrench
and the internal wrench (:mod:`dualarm.control.grasp_matrix`, shares by the centre of mass),
and regulates the internal wrench to the pure squeeze of the set-point::

    w_set = s* (-u, 0, +u, 0)                     the set-point's internal wrench
    e     = w_set - w_int                         internal (G e = 0)
    w_cmd = w_set + K_p e + int(K_i e + (K_t - K_i) e_t) dt    internal
    tau   = inner(t, q, v, q_d + dq, v_d, a_d) + J^T w_cmd
    dq    = J^+ [-u ds / k_L, 0, +u ds / k_R, 0],  ds = squeeze(w_cmd) - s*

with ``J`` the two tool Jacobians stacked (12 x nv, world-aligned at the tool frames) and
``k_i`` the contacts' stiffness (their static law's slope at the set-point). ``J^T w_cmd`` is
a joint torque in the null space of the object's motion: a rigid closed chain turns an
internal wrench into contact forces, not motion. Its squeeze part does compress the soft
contacts a little, so the reference the inner controller tracks moves with it (``dq``): the
inner controller does not fight the squeeze (the reference already holds the tools inside the
faces by the depth that gives the set-point itself). Every internal component other than the
squeeze (the shear and the twists between the tools) is regulated to zero: the net wrench is
then carried by the shares of the centre of mass, the paper's "cooperative equalisation" in
force terms.

``e_t`` is the error's twist about the grasp axis (each tool's moment along ``u``), integrated
with its own, faster gain ``K_t``: the pads hold a twist only by the friction at their
corners, the friction that also carries the load, so a twist the two arms' position loops
build against each other must be taken out before it uses that friction up.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, ClassVar, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from dualarm.control.base import ControlInfo, Controller, ControllerLayer, ControllerParams
from dualarm.control.grasp_matrix import (
    grasp_matrix,
    internal_squeeze_wrench,
    share_inverse,
    split_wrenches,
    squeeze_n,
)
from dualarm.dynamics import Dynamics
from dualarm.errors import ConfigError

__all__ = [
    "INTERNAL_FORCE_CHOICES",
    "LAYER_PARAMS",
    "GraspFrames",
    "InternalForceLayer",
    "InternalForceParams",
    "SiteWrenches",
    "ToolKinematics",
    "tool_kinematics",
    "WrenchSource",
    "resolve_internal_force",
]

INTERNAL_FORCE_CHOICES = ("auto", True, False)
LAYER_PARAMS = ("internal_force",)
"""Controller parameters every controller accepts, read by the run (not the controller):
``internal_force`` = "auto" (on with a friction grasp), true or false."""
SIDES = ("left", "right")
_MOMENTS = (slice(3, 6), slice(9, 12))
"""The moment rows of the stacked tool wrenches (left, right)."""


def resolve_internal_force(value: Any, friction_grasp: bool) -> bool:
    """Whether the layer is on: "auto" (the default) follows the grasp, True/False force it.

    Raises:
        ConfigError: any other value, or True without a friction grasp.
    """
    if value == "auto" and not isinstance(value, bool):
        return friction_grasp
    if not isinstance(value, bool):
        raise ConfigError(
            f"internal_force = {value!r}; valid: 'auto' (on with a friction grasp), true, false"
        )
    if value and not friction_grasp:
        raise ConfigError(
            "internal_force = true needs a friction grasp (task.grasp.mode = 'friction'); a "
            "welded box has no squeeze to regulate"
        )
    return value


@dataclasses.dataclass(frozen=True)
class GraspFrames:
    """What the layer knows of the grasp (composed by :mod:`dualarm.run` from the task).

    Attributes:
        grasp_left: 4x4 pose of the left tool frame in the object frame, as the reference
            holds it (the object's pose follows from the left tool's forward kinematics).
        com_object_m: the object's centre of mass in its frame [m], (3,).
        share_left: the left tool's share of the net wrench, in [0, 1].
        squeeze_n: the squeeze set-point s* [N] >= 0.
        stiffness_n_per_m: the left and right contacts' stiffness at the set-point's depth,
            ``df/dr`` [N/m] > 0.
    """

    grasp_left: NDArray[np.float64]
    com_object_m: NDArray[np.float64]
    share_left: float
    squeeze_n: float
    stiffness_n_per_m: tuple[float, float]


class ToolKinematics(NamedTuple):
    """The tools' kinematics at the measured q, computed once per step by the layer.

    Attributes:
        poses: "left"/"right" -> 4x4 world pose of the tool frame.
        jacobian: (12, nv) the tools' Jacobians stacked, left then right, each [linear;
            angular], world-aligned at the tool frame's origin.
    """

    poses: dict[str, NDArray[np.float64]]
    jacobian: NDArray[np.float64]


def tool_kinematics(dynamics: Dynamics, q: NDArray[np.float64]) -> ToolKinematics:
    """Both tools' poses and stacked Jacobians at ``q``."""
    jacobian = np.vstack([dynamics.frame_jacobian(q, side) for side in SIDES])
    return ToolKinematics(dynamics.tool_poses(q), jacobian)


class WrenchSource(Protocol):
    """Measures the wrench each tool exerts on the object: world frame, about the tool frame."""

    def reset(self) -> None:
        """Back to the start of a run."""
        ...

    def measure(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        tau: NDArray[np.float64],
        kinematics: ToolKinematics,
    ) -> NDArray[np.float64]:
        """(2, 6): left then right, force [N] and moment [N m].

        From the measured state, the torque commanded in the last period and the tools'
        kinematics at q (the layer's, so that a source computes none of its own).
        """
        ...


class SiteWrenches:
    """Wrist F/T readings (each in its tool frame) rotated to the world by the kinematics.

    Args:
        read: returns both sensors' filtered wrenches in their frames, (2, 6).
        reset: restarts the sensors.
        dynamics: the model whose tool frames the sensors sit on.
    """

    def __init__(
        self,
        read: Callable[[], NDArray[np.float64]],
        reset: Callable[[], None],
        dynamics: Dynamics,
    ) -> None:
        self._read, self._reset, self.dynamics = read, reset, dynamics

    def reset(self) -> None:
        """Restart the sensors."""
        self._reset()

    def measure(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        tau: NDArray[np.float64],
        kinematics: ToolKinematics,
    ) -> NDArray[np.float64]:
        """Both wrenches in the world frame (see :class:`WrenchSource`)."""
        local = self._read()
        poses = kinematics.poses
        out = np.empty((2, 6))
        for k, side in enumerate(SIDES):
            rot = poses[side][:3, :3]
            out[k, :3] = rot @ local[k, :3]
            out[k, 3:] = rot @ local[k, 3:]
        return out


@dataclasses.dataclass(frozen=True)
class InternalForceParams(ControllerParams):
    """The layer's gains.

    Attributes:
        kp: proportional gain on the internal-wrench error [-] >= 0.
        ki_per_s: integral gain [1/s] >= 0.
        ki_twist_per_s: integral gain of the twist about the grasp axis [1/s] >= 0.
        integral_limit_n: bound on the integral's norm [N] > 0 (anti-windup).
        full_internal: regulate the whole internal wrench (the squeeze to the set-point, the
            shear and twists to zero: the load shared by the centre of mass); False: the
            squeeze alone (for a wrench estimate whose other components are not to be trusted,
            such as the sensorless one).
    """

    kp: float = 0.3
    ki_per_s: float = 20.0
    ki_twist_per_s: float = 100.0
    integral_limit_n: float = 1000.0
    full_internal: bool = True

    def __post_init__(self) -> None:
        for name in ("kp", "ki_per_s", "ki_twist_per_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ConfigError(f"internal_force {name} must be >= 0, got {value!r}")
        if not (np.isfinite(self.integral_limit_n) and self.integral_limit_n > 0):
            raise ConfigError(
                f"internal_force integral_limit_n must be > 0 [N], got {self.integral_limit_n!r}"
            )


class InternalForceLayer(ControllerLayer):
    """Any controller, plus the internal-force regulation (see the module docstring).

    Args:
        inner: the controller whose torques the layer adds to.
        frames: the grasp (contact frames, centre of mass, set-point, stiffness).
        source: the tool wrenches' measurement.
        dynamics: the robot's Pinocchio model (tool poses and Jacobians).
        params: the gains.

    Attributes:
        squeeze_meas_n: the measured internal squeeze of the last step [N].
        squeeze_cmd_n: the commanded squeeze of the last step [N].
    """

    name: ClassVar[str] = "internal_force"
    Params: ClassVar[type[ControllerParams]] = InternalForceParams

    def __init__(
        self,
        inner: Controller,
        frames: GraspFrames,
        source: WrenchSource,
        dynamics: Dynamics,
        params: InternalForceParams | None = None,
    ) -> None:
        params = params or InternalForceParams()
        super().__init__(inner, params)
        self.frames = frames
        self.source = source
        self.dynamics = dynamics
        self._gains = params
        self._box_in_left = np.linalg.inv(np.asarray(frames.grasp_left, dtype=float))
        self._com = np.append(np.asarray(frames.com_object_m, dtype=float), 1.0)
        self._reset()

    def _reset(self) -> None:
        super()._reset()
        self.source.reset()
        self._integral = np.zeros(12)
        self._tau_prev = np.zeros(self.nv)
        self.squeeze_meas_n = float("nan")
        self.squeeze_cmd_n = float("nan")

    def _compute(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        a_d: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], ControlInfo]:
        dyn, frames, gains = self.dynamics, self.frames, self._gains
        kinematics = tool_kinematics(dyn, q)
        wrench = self.source.measure(q, v, self._tau_prev, kinematics)
        poses = kinematics.poses
        p_l, p_r = poses["left"][:3, 3], poses["right"][:3, 3]
        c = (poses["left"] @ self._box_in_left @ self._com)[:3]
        g = grasp_matrix(p_l, p_r, c)
        g_inv = share_inverse(p_l, p_r, c, frames.share_left)
        split = split_wrenches(wrench, g, g_inv)
        w_set = internal_squeeze_wrench(frames.squeeze_n, p_l, p_r)
        self.squeeze_meas_n = squeeze_n(split.internal, p_l, p_r)
        if gains.full_internal:
            error = w_set - split.internal
            error -= g_inv @ (g @ error)  # internal to machine precision
        else:
            error = internal_squeeze_wrench(frames.squeeze_n - self.squeeze_meas_n, p_l, p_r)
        self._integral += gains.ki_per_s * self.control_dt_s * error
        u = (p_l - p_r) / np.linalg.norm(p_l - p_r)
        extra = (gains.ki_twist_per_s - gains.ki_per_s) * self.control_dt_s
        for moment in _MOMENTS:  # the twist about the grasp axis: each tool's moment along u
            self._integral[moment] += extra * ((error[moment] @ u) * u)
        norm = float(np.linalg.norm(self._integral))
        if norm > gains.integral_limit_n:
            self._integral *= gains.integral_limit_n / norm
        w_cmd = w_set + gains.kp * error + self._integral
        s_cmd = squeeze_n(w_cmd, p_l, p_r)
        self.squeeze_cmd_n = s_cmd
        jac = kinematics.jacobian
        ds = s_cmd - frames.squeeze_n
        dx = np.zeros(12)
        dx[0:3] = -u * ds / frames.stiffness_n_per_m[0]
        dx[6:9] = u * ds / frames.stiffness_n_per_m[1]
        dq = np.linalg.lstsq(jac, dx, rcond=None)[0]
        tau_inner = self.inner.compute(self.t_s, q, v, q_d + dq, v_d, a_d)
        inner_info = self.inner.info
        tau, info = self._limited(
            tau_inner + jac.T @ w_cmd, s=inner_info.s, accel_limited=inner_info.accel_limited
        )
        self._tau_prev = tau
        return tau, info

    def describe(self) -> dict[str, Any]:
        """The inner controller's description, with the layer's gains and set-point."""
        out = self.inner.describe()
        out["internal_force"] = {
            **self._gains.to_dict(),
            "squeeze_n": self.frames.squeeze_n,
            "share_left": self.frames.share_left,
        }
        return out
