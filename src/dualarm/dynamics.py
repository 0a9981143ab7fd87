"""Rigid-body dynamics of a robot, backed by Pinocchio (the paper's eq. 1).

    M(q) q'' + C(q, q') q' + g(q) = tau + sum_i J_i(q)^T F_i

``Dynamics`` owns one Pinocchio model and its data; every method is a pure function of its
arguments (plus the gravity vector the object was given). Copies that differ from the robot in
a controlled way (a payload held at a frame) model the mismatch between a plant and a
controller's belief.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from dualarm._validation import as_finite_vector
from dualarm.errors import ConfigError, ModelError
from dualarm.robot.model import RobotModel

__all__ = [
    "STANDARD_GRAVITY",
    "Dynamics",
    "DynamicsModel",
    "InverseDynamicsModel",
    "RegressorModel",
]

STANDARD_GRAVITY = np.array([0.0, 0.0, -9.81])
_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class DynamicsModel(Protocol):
    """What a controller or a fuzzy fit needs of a dynamics model (e.g. :class:`Dynamics`)."""

    @property
    def nv(self) -> int:
        """Number of joints."""
        ...

    def mass_matrix(self, q: Any) -> NDArray[np.float64]:
        """Joint-space inertia matrix ``M(q)``, shape (nv, nv)."""
        ...

    def coriolis_matrix(self, q: Any, v: Any) -> NDArray[np.float64]:
        """Coriolis matrix ``C(q, v)``, shape (nv, nv), with ``C v`` the Coriolis torques."""
        ...

    def gravity(self, q: Any) -> NDArray[np.float64]:
        """Generalised gravity ``g(q)`` [N m or N], shape (nv,)."""
        ...


@runtime_checkable
class InverseDynamicsModel(DynamicsModel, Protocol):
    """A dynamics model with a fast inverse-dynamics path (:class:`Dynamics`, a fuzzy model).

    Controllers use :meth:`rnea` instead of ``M(q) a + C(q, v) v + g(q)`` from the three
    matrices when the model has it.
    """

    def rnea(
        self, q: NDArray[np.float64], v: NDArray[np.float64], a: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Inverse dynamics ``M(q) a + C(q, v) v + g(q)`` [N m], shape (nv,), unchecked.

        The name is Pinocchio's recursive Newton-Euler algorithm; a model may compute it any
        way.

        Args:
            q: measured positions [rad], a validated float array of shape (nv,).
            v: measured velocities [rad/s], likewise.
            a: commanded accelerations [rad/s^2], likewise.
        """
        ...


@runtime_checkable
class RegressorModel(DynamicsModel, Protocol):
    """A dynamics model that is linear in known inertial parameters (what Slotine-Li needs).

    ``inverse dynamics = regressor(q, v, a) @ inertial_parameters()`` (armature excluded), as
    for :class:`Dynamics` (Pinocchio's joint-torque regressor).
    """

    def regressor(self, q: Any, v: Any, a: Any) -> NDArray[np.float64]:
        """Joint-torque regressor ``Y(q, v, a)``, shape (nv, n_parameters)."""
        ...

    def inertial_parameters(self) -> NDArray[np.float64]:
        """The parameters ``pi`` with ``tau = Y(q, v, a) pi``, shape (n_parameters,)."""
        ...


class Dynamics:
    """Pinocchio-backed M, C, g, inverse and forward dynamics, tool poses and Jacobians.

    Args:
        robot: the robot whose description is built.
        gravity: gravity vector in the world frame [m/s^2]; default (0, 0, -9.81).

    """

    def __init__(self, robot: RobotModel, gravity: ArrayLike | None = None) -> None:
        self.robot = robot
        self.model: pin.Model = robot.build_pinocchio()
        self.data: pin.Data = self.model.createData()
        self.nv = int(self.model.nv)
        self._tool_ids = {side: self.model.getFrameId(f) for side, f in robot.tool_frames.items()}
        self.gravity_vector = STANDARD_GRAVITY if gravity is None else gravity

    # ----------------------------------------------------------------------------- gravity
    @property
    def gravity_vector(self) -> NDArray[np.float64]:
        """Gravity in the world frame [m/s^2]."""
        return np.array(self.model.gravity.linear)

    @gravity_vector.setter
    def gravity_vector(self, value: ArrayLike) -> None:
        g = as_finite_vector(value, "gravity", size=3, error=ConfigError)
        self.model.gravity = pin.Motion(g, np.zeros(3))

    # ----------------------------------------------------------------------------- terms
    def _check(self, x: ArrayLike, name: str) -> NDArray[np.float64]:
        return as_finite_vector(x, name, size=self.nv, error=ConfigError)

    def mass_matrix(self, q: ArrayLike) -> NDArray[np.float64]:
        """Joint-space inertia M(q) [kg m^2], symmetric, armature included."""
        pin.crba(self.model, self.data, self._check(q, "q"))
        upper = np.triu(self.data.M)
        return upper + np.triu(upper, 1).T

    def coriolis_matrix(self, q: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
        """Coriolis matrix C(q, v) with dM/dt - 2C skew-symmetric [kg m^2/s]."""
        return np.array(
            pin.computeCoriolisMatrix(
                self.model, self.data, self._check(q, "q"), self._check(v, "v")
            )
        )

    def gravity(self, q: ArrayLike) -> NDArray[np.float64]:
        """Generalised gravity g(q) [N m]."""
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, self._check(q, "q")))

    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
        """C(q, v) v + g(q) [N m]."""
        return np.array(
            pin.nonLinearEffects(self.model, self.data, self._check(q, "q"), self._check(v, "v"))
        )

    def inverse_dynamics(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> NDArray[np.float64]:
        """Tau = M(q) a + C(q, v) v + g(q) [N m] (recursive Newton-Euler)."""
        return np.array(
            pin.rnea(
                self.model,
                self.data,
                self._check(q, "q"),
                self._check(v, "v"),
                self._check(a, "a"),
            )
        )

    def rnea(
        self, q: NDArray[np.float64], v: NDArray[np.float64], a: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """M a + C v + g without input checks: the 1 kHz path for already-validated arrays.

        The result is a fresh array (Pinocchio's bindings return by value).
        """
        tau: NDArray[np.float64] = pin.rnea(self.model, self.data, q, v, a)
        return tau

    def aba(
        self, q: NDArray[np.float64], v: NDArray[np.float64], tau: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """M^-1 (tau - C v - g) without input checks (see :meth:`rnea`), a fresh array."""
        a: NDArray[np.float64] = pin.aba(self.model, self.data, q, v, tau)
        return a

    def forward_dynamics(self, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> NDArray[np.float64]:
        """Q'' = M(q)^-1 (tau - C(q, v) v - g(q)) [rad/s^2] (articulated-body algorithm)."""
        return np.array(
            pin.aba(
                self.model,
                self.data,
                self._check(q, "q"),
                self._check(v, "v"),
                self._check(tau, "tau"),
            )
        )

    def regressor(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> NDArray[np.float64]:
        """Joint-torque regressor Y(q, v, a), tau = Y pi, pi = 10 inertial parameters per body."""
        return np.array(
            pin.computeJointTorqueRegressor(
                self.model,
                self.data,
                self._check(q, "q"),
                self._check(v, "v"),
                self._check(a, "a"),
            )
        )

    def inertial_parameters(self) -> NDArray[np.float64]:
        """The stacked 10-vectors of every body's inertia (the regressor's pi)."""
        return np.concatenate(
            [self.model.inertias[j].toDynamicParameters() for j in range(1, self.model.njoints)]
        )

    # ----------------------------------------------------------------------------- frames
    def _frame_id(self, side_or_frame: str) -> int:
        if side_or_frame in self._tool_ids:
            return self._tool_ids[side_or_frame]
        if self.model.existFrame(side_or_frame):
            return int(self.model.getFrameId(side_or_frame))
        raise ModelError(
            f"unknown frame {side_or_frame!r}; valid: 'left', 'right' or a frame name of "
            f"{self.robot.name}"
        )

    def frame_pose(self, q: ArrayLike, frame: str = "left") -> NDArray[np.float64]:
        """4x4 homogeneous pose of a frame ("left"/"right" tool or any frame) in the world."""
        fid = self._frame_id(frame)
        pin.forwardKinematics(self.model, self.data, self._check(q, "q"))
        return np.array(pin.updateFramePlacement(self.model, self.data, fid).homogeneous)

    def frame_jacobian(self, q: ArrayLike, frame: str = "left") -> NDArray[np.float64]:
        """6 x nv Jacobian [linear; angular] of a frame, world-aligned at the frame's origin."""
        fid = self._frame_id(frame)
        return np.array(
            pin.computeFrameJacobian(self.model, self.data, self._check(q, "q"), fid, _WORLD)
        )

    def tool_frames(
        self, q: ArrayLike
    ) -> tuple[dict[str, NDArray[np.float64]], dict[str, NDArray[np.float64]]]:
        """Both tools' poses (4x4) and Jacobians (6 x nv, as :meth:`frame_jacobian`), one pass.

        Returns ``({"left": pose, "right": pose}, {"left": jacobian, "right": jacobian})``:
        one kinematics pass for both (a 1 kHz loop's cost), the same values as
        :meth:`tool_poses` and :meth:`frame_jacobian`.
        """
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, self._check(q, "q"))
        pin.updateFramePlacements(model, data)
        poses = {s: np.array(data.oMf[f].homogeneous) for s, f in self._tool_ids.items()}
        jacobians = {
            s: np.array(pin.getFrameJacobian(model, data, f, _WORLD))
            for s, f in self._tool_ids.items()
        }
        return poses, jacobians

    def tool_poses(self, q: ArrayLike) -> dict[str, NDArray[np.float64]]:
        """Both tool poses, {"left": 4x4, "right": 4x4}."""
        pin.framesForwardKinematics(self.model, self.data, self._check(q, "q"))
        return {s: np.array(self.data.oMf[f].homogeneous) for s, f in self._tool_ids.items()}

    def total_mass(self) -> float:
        """Mass of everything that moves with the joints [kg] (fixed base bodies excluded)."""
        return float(sum(self.model.inertias[j].mass for j in range(1, self.model.njoints)))

    # ----------------------------------------------------------------------------- copies
    def _copy(self) -> Dynamics:
        new = object.__new__(Dynamics)
        new.robot = self.robot
        new.model = self.model.copy()
        new.data = new.model.createData()
        new.nv = self.nv
        new._tool_ids = dict(self._tool_ids)
        return new

    def with_payload(
        self,
        mass_kg: float,
        frame: str = "left",
        com_offset_m: Sequence[float] = (0.0, 0.0, 0.0),
        inertia_kgm2: ArrayLike | None = None,
    ) -> Dynamics:
        """A copy holding a rigid payload at a frame.

        Args:
            mass_kg: payload mass [kg], > 0.
            frame: "left"/"right" tool or a frame name; the payload is rigidly attached there.
            com_offset_m: the payload's centre of mass in that frame [m].
            inertia_kgm2: 3x3 rotational inertia about the centre of mass [kg m^2]; default 0.

        """
        if not np.isfinite(mass_kg) or mass_kg <= 0:
            raise ConfigError(f"payload mass_kg must be a finite number > 0, got {mass_kg}")
        com = as_finite_vector(com_offset_m, "com_offset_m", size=3, error=ConfigError)
        inertia = np.zeros((3, 3)) if inertia_kgm2 is None else np.asarray(inertia_kgm2, float)
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise ConfigError(f"inertia_kgm2 must be a finite 3x3 matrix, got {inertia!r}")
        new = self._copy()
        fid = new._frame_id(frame)
        fr = new.model.frames[fid]
        body = pin.Inertia(float(mass_kg), com, inertia)
        new.model.inertias[fr.parentJoint] = new.model.inertias[fr.parentJoint] + fr.placement.act(
            body
        )
        return new
