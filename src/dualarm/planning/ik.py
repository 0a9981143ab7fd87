"""Dual-arm inverse kinematics with mink: both tool frames hold the same box.

For each box pose ``T_world_box`` the tool targets are ``T_world_box @ T_box_tool`` for the
left and right grasp offsets. mink solves the differential IK as a QP (joint limits as
inequalities) on a MuJoCo model of the same description; each waypoint is seeded from the
previous solution, with a light posture task toward that seed so that redundant joints stay
continuous. A last refinement without the posture task drives the residual to the solver's
precision. Carrier joints, when present, are frozen at the seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import mink
import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from dualarm._validation import as_finite_vector
from dualarm.errors import ConfigError, UnreachablePose
from dualarm.robot.model import RobotModel

__all__ = [
    "DualArmIK",
    "IKResult",
    "as_pose",
    "check_carrier_range",
    "mirror_grasp",
    "pose_from_xyzrpy",
    "pose_to_xyzrpy",
]

_S = np.diag([1.0, -1.0, 1.0])  # reflection through the robot's x-z plane


def pose_from_xyzrpy(xyzrpy: ArrayLike) -> NDArray[np.float64]:
    """4x4 pose from ``[x, y, z, roll, pitch, yaw]`` [m, rad]; R = Rz(yaw) Ry(pitch) Rx(roll)."""
    v = as_finite_vector(xyzrpy, "pose [x, y, z, roll, pitch, yaw]", size=6, error=ConfigError)
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_euler("xyz", v[3:]).as_matrix()
    pose[:3, 3] = v[:3]
    return pose


def as_pose(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """A 4x4 pose from a 4x4 matrix or ``[x, y, z, roll, pitch, yaw]``; ``name`` is for errors."""
    pose = np.asarray(value, dtype=float)
    if pose.shape == (6,):
        return pose_from_xyzrpy(pose)
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise ConfigError(f"{name} must be a finite 4x4 pose or [x, y, z, r, p, y]")
    return pose


def pose_to_xyzrpy(pose: ArrayLike) -> NDArray[np.float64]:
    """``[x, y, z, roll, pitch, yaw]`` of a 4x4 pose (inverse of :func:`pose_from_xyzrpy`)."""
    p = np.asarray(pose, dtype=float)
    return np.concatenate([p[:3, 3], Rotation.from_matrix(p[:3, :3]).as_euler("xyz")])


def pose_error(target: NDArray[np.float64], actual: NDArray[np.float64]) -> tuple[float, float]:
    """Position error [m] and rotation angle error [rad] between two 4x4 poses."""
    dp = float(np.linalg.norm(target[:3, 3] - actual[:3, 3]))
    rel = target[:3, :3].T @ actual[:3, :3]
    angle = float(np.arccos(np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0)))
    return dp, angle


def mirror_grasp(
    grasp_left: ArrayLike, tool_left_home: ArrayLike, tool_right_home: ArrayLike
) -> NDArray[np.float64]:
    """The right grasp that mirrors a left grasp through the box's x-z plane.

    Tool frames of a mirror-built robot are not always mirror images of each other (the
    SDA10's right tool is the mirrored left tool turned 180 deg about z). With C the rotation
    from the mirrored left home orientation to the right one, ``C = (S R_L0 S)^T R_R0``, the
    right grasp is ``[S R_GL S C, S p_GL]``; then mirror-image joint angles hold a box that is
    symmetric about its x-z plane.

    Args:
        grasp_left: 4x4 pose of the left tool in the box frame.
        tool_left_home: 4x4 world pose of the left tool at q = 0.
        tool_right_home: 4x4 world pose of the right tool at q = 0.
    """
    g = np.asarray(grasp_left, dtype=float)
    r_l0 = np.asarray(tool_left_home, dtype=float)[:3, :3]
    r_r0 = np.asarray(tool_right_home, dtype=float)[:3, :3]
    correction = (_S @ r_l0 @ _S).T @ r_r0
    out = np.eye(4)
    out[:3, :3] = _S @ g[:3, :3] @ _S @ correction
    out[:3, 3] = _S @ g[:3, 3]
    return out


@dataclass(frozen=True)
class IKResult:
    """Joint waypoints and their residuals.

    Attributes:
        q: joint configurations, shape (K, nv), in controller order.
        position_error_m: worst of both tools per waypoint, shape (K,) [m].
        orientation_error_rad: worst of both tools per waypoint, shape (K,) [rad].
    """

    q: NDArray[np.float64]
    position_error_m: NDArray[np.float64]
    orientation_error_rad: NDArray[np.float64]


def check_carrier_range(values: NDArray[np.float64], robot: RobotModel, name: str) -> None:
    """Raise unless every row of carrier values (K, n_carrier) is within the carrier's range.

    The columns are in the order of ``robot.groups["carrier"]``; ``name`` is how the message
    names the rows (``name[k]: joint = value is outside its range [lo, hi]``).
    """
    lim = robot.limits
    for col, i in enumerate(robot.groups["carrier"]):
        bad = np.flatnonzero((values[:, col] < lim.q_min[i]) | (values[:, col] > lim.q_max[i]))
        if bad.size:
            k = int(bad[0])
            raise ConfigError(
                f"{name}[{k}]: {robot.joint_names[i]} = {values[k, col]:.4g} is outside its "
                f"range [{lim.q_min[i]:.4g}, {lim.q_max[i]:.4g}]"
            )


class DualArmIK:
    """Joint configurations for which both tool frames hold one box.

    Args:
        robot: the robot (its tool frames are the grasp points).
        grasp_left: 4x4 pose of the left tool frame in the box frame.
        grasp_right: 4x4 pose of the right tool frame in the box frame; None mirrors the left
            grasp (:func:`mirror_grasp`).
        tol_position_m: accepted residual per tool [m] (default 0.05 mm).
        tol_orientation_rad: accepted residual per tool [rad] (default 0.01 deg).
        limit_margin_rad: keep this far inside each position limit [rad or m].
        max_iterations: Gauss-Newton iterations per waypoint.
        restarts: extra attempts from scattered seeds when the seeded solve stalls.
    """

    def __init__(
        self,
        robot: RobotModel,
        grasp_left: ArrayLike,
        grasp_right: ArrayLike | None = None,
        tol_position_m: float = 5e-5,
        tol_orientation_rad: float = np.deg2rad(0.01),
        limit_margin_rad: float = 0.02,
        max_iterations: int = 300,
        restarts: int = 8,
    ) -> None:
        self.robot = robot
        self.tol_position_m = float(tol_position_m)
        self.tol_orientation_rad = float(tol_orientation_rad)
        self.max_iterations = int(max_iterations)
        self.restarts = int(restarts)
        spec = robot.build_mjspec()
        lim = robot.limits
        margin = float(limit_margin_rad)
        for joint in spec.joints:
            if joint.name in robot.joint_names:
                i = robot.index(joint.name)
                joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
                joint.range = [lim.q_min[i] + margin, lim.q_max[i] - margin]
        self.model = spec.compile()
        self._qadr = np.array([self.model.joint(n).qposadr[0] for n in robot.joint_names])
        self._dofadr = np.array([self.model.joint(n).dofadr[0] for n in robot.joint_names])
        self._q_lo = lim.q_min + margin
        self._q_hi = lim.q_max - margin
        self._mink = mink
        self.configuration = mink.Configuration(self.model)
        self.tasks = {
            side: mink.FrameTask(
                robot.tool_frames[side],
                "body",
                position_cost=1.0,
                orientation_cost=1.0,
                lm_damping=1e-6,
            )
            for side in ("left", "right")
        }
        left = as_pose(grasp_left, "grasp_left")
        if grasp_right is None:
            home = self.home_tool_poses()
            right = mirror_grasp(left, home["left"], home["right"])
        else:
            right = as_pose(grasp_right, "grasp_right")
        self.grasp = {"left": left, "right": right}
        self.posture = mink.PostureTask(self.model, cost=1e-2)
        self.limits = [mink.ConfigurationLimit(self.model, gain=0.5)]
        carrier = robot.groups.get("carrier", ())
        self.freeze = (
            [mink.DofFreezingTask(self.model, [int(self._dofadr[i]) for i in carrier])]
            if carrier
            else []
        )
        self._point_tasks: dict[str, Any] | None = None  # reach_points' tasks, made once
        self._point_posture: Any = None

    def _to_mujoco(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        qpos = self.model.qpos0.copy()
        qpos[self._qadr] = q
        return qpos

    def tool_targets(self, box_pose: ArrayLike) -> dict[str, NDArray[np.float64]]:
        """World poses of both tool frames for a box pose (4x4 or xyzrpy)."""
        box = as_pose(box_pose, "box pose")
        return {side: box @ self.grasp[side] for side in ("left", "right")}

    def _residual(self, targets: dict[str, NDArray[np.float64]]) -> tuple[float, float]:
        worst_p, worst_r = 0.0, 0.0
        for side, target in targets.items():
            name = self.robot.tool_frames[side]
            actual = self.configuration.get_transform_frame_to_world(name, "body").as_matrix()
            dp, dr = pose_error(target, actual)
            worst_p, worst_r = max(worst_p, dp), max(worst_r, dr)
        return worst_p, worst_r

    def _converge(self, targets: dict[str, NDArray[np.float64]], use_posture: bool) -> None:
        tasks = list(self.tasks.values()) + ([self.posture] if use_posture else [])
        for _ in range(self.max_iterations):
            dp, dr = self._residual(targets)
            if dp <= 0.2 * self.tol_position_m and dr <= 0.2 * self.tol_orientation_rad:
                return
            vel = self._mink.solve_ik(
                self.configuration,
                tasks,
                1.0,
                "daqp",
                damping=1e-9,
                limits=self.limits,
                constraints=self.freeze,
            )
            self.configuration.integrate_inplace(vel, 1.0)
            if float(np.linalg.norm(vel)) < 1e-12:
                return

    def home_tool_poses(self) -> dict[str, NDArray[np.float64]]:
        """World poses of both tool frames at q = 0."""
        self.configuration.update(self._to_mujoco(np.zeros(self.robot.nv)))
        return {
            side: self.configuration.get_transform_frame_to_world(
                self.robot.tool_frames[side], "body"
            ).as_matrix()
            for side in ("left", "right")
        }

    def reach_points(
        self, points: dict[str, NDArray[np.float64]], q_seed: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], float]:
        """Position-only IK: both tool frames' origins at ``points`` ("left"/"right" -> [m]).

        No box and no orientation: what a robot's comfortable pose is found with. Starts at
        ``q_seed`` with a light posture task toward it, within the limits less the margin and
        the carrier frozen; 400 iterations at most.

        Returns:
            ``(q, worst)``: the configuration and the larger tool point's distance from its
            target [m] (the caller decides what is close enough).
        """
        if self._point_tasks is None:
            self._point_tasks = {
                side: self._mink.FrameTask(
                    self.robot.tool_frames[side],
                    "body",
                    position_cost=1.0,
                    orientation_cost=0.0,
                    lm_damping=1e-6,
                )
                for side in ("left", "right")
            }
            self._point_posture = self._mink.PostureTask(self.model, cost=1e-3)
        conf = self.configuration
        conf.update(self._to_mujoco(q_seed))
        self._point_posture.set_target(self._to_mujoco(q_seed))
        for side, point in points.items():
            pose = np.eye(4)
            pose[:3, 3] = point
            self._point_tasks[side].set_target(self._mink.SE3.from_matrix(pose))
        tasks = [*self._point_tasks.values(), self._point_posture]
        for _ in range(400):
            vel = self._mink.solve_ik(
                conf, tasks, 1.0, "daqp", damping=1e-9, limits=self.limits, constraints=self.freeze
            )
            conf.integrate_inplace(vel, 1.0)
            if float(np.linalg.norm(vel)) < 1e-10:
                break
        q = conf.q[self._qadr].copy()
        worst = 0.0
        for side, point in points.items():
            actual = conf.get_transform_frame_to_world(self.robot.tool_frames[side], "body")
            worst = max(worst, float(np.linalg.norm(actual.translation() - point)))
        return q, worst

    def _carrier_values(
        self, carrier: ArrayLike | None, n_poses: int
    ) -> NDArray[np.float64] | None:
        """``carrier`` checked: shape (n_poses, n_carrier), finite, within the joint limits."""
        if carrier is None:
            return None
        idx = list(self.robot.groups.get("carrier", ()))
        if not idx:
            raise ConfigError(
                f"carrier values were given, but robot {self.robot.name!r} has no carrier "
                "(load it with carrier='planar')"
            )
        values = np.asarray(carrier, dtype=float)
        if values.shape != (n_poses, len(idx)) or not np.all(np.isfinite(values)):
            raise ConfigError(
                f"carrier must be finite with shape ({n_poses}, {len(idx)}) (one row per box "
                f"pose, one column per carrier joint), got shape {values.shape}"
            )
        check_carrier_range(values, self.robot, "carrier")
        return values

    def _ok(self, dp: float, dr: float) -> bool:
        return dp <= self.tol_position_m and dr <= self.tol_orientation_rad

    def _solve_from(
        self, q: NDArray[np.float64], targets: dict[str, NDArray[np.float64]]
    ) -> tuple[NDArray[np.float64], tuple[float, float]]:
        self.configuration.update(self._to_mujoco(q))
        self.posture.set_target(self._to_mujoco(q))
        self._converge(targets, use_posture=True)
        self._converge(targets, use_posture=False)
        return self.configuration.q[self._qadr].copy(), self._residual(targets)

    def solve(
        self,
        box_poses: Sequence[ArrayLike],
        q_seed: ArrayLike,
        labels: Sequence[str] | None = None,
        carrier: ArrayLike | None = None,
    ) -> IKResult:
        """Joint waypoints for a sequence of box poses, each seeded from the previous one.

        The carrier's joints (if the robot has one) are never moved by the IK: they keep the
        seed's values, or with ``carrier`` the values given for each pose, so that the arms
        and torso hold the box's *world* pose wherever the carrier stands.

        Args:
            box_poses: K box poses, each 4x4 or ``[x, y, z, roll, pitch, yaw]`` [m, rad].
            q_seed: joint configuration to start from, shape (nv,).
            labels: how errors name each pose (default "box waypoint K").
            carrier: the carrier's joint values at each pose, shape (K, n_carrier) in the
                order of ``robot.groups["carrier"]`` [m, m, rad]; None: held at the seed's.

        Raises:
            UnreachablePose: a waypoint cannot be reached within the limits; the message
                names the waypoint and the residual in mm and deg.
            ConfigError: a malformed seed or carrier array, or a carrier value outside its
                joint limits (or on a robot without a carrier).
        """
        seed = as_finite_vector(q_seed, "q_seed", size=self.robot.nv, error=ConfigError)
        fixed = self._carrier_values(carrier, len(box_poses))
        lo, hi = self._q_lo, self._q_hi
        outside = np.flatnonzero(
            (seed < self.robot.limits.q_min) | (seed > self.robot.limits.q_max)
        )
        if outside.size:
            i = int(outside[0])
            raise ConfigError(
                f"q_seed[{i}] ({self.robot.joint_names[i]}) = {seed[i]:.4g} is outside "
                f"[{self.robot.limits.q_min[i]:.4g}, {self.robot.limits.q_max[i]:.4g}]"
            )
        q = np.clip(seed, lo, hi)
        out, errs_p, errs_r = [], [], []
        restarts = np.random.default_rng(0)
        carrier_idx = list(self.robot.groups.get("carrier", ()))
        for k, box_pose in enumerate(box_poses):
            targets = self.tool_targets(box_pose)
            for side, target in targets.items():
                self.tasks[side].set_target(self._mink.SE3.from_matrix(target))
            if fixed is not None:
                q = q.copy()
                q[carrier_idx] = fixed[k]
            q_try, (dp, dr) = self._solve_from(q, targets)
            # a local minimum (typically against a joint limit): restart from scattered seeds
            for _ in range(self.restarts if not self._ok(dp, dr) else 0):
                seed_k = restarts.uniform(0.6 * lo + 0.4 * q, 0.6 * hi + 0.4 * q)
                seed_k[carrier_idx] = q[carrier_idx]  # the carrier stays where it stands
                cand, (cp, cr) = self._solve_from(seed_k, targets)
                if cp + 0.1 * cr < dp + 0.1 * dr:
                    q_try, dp, dr = cand, cp, cr
                if self._ok(dp, dr):
                    break
            # the frozen carrier drifts by rounding only (~1e-14): keep it exactly in place
            q_try[carrier_idx] = q[carrier_idx]
            q = q_try
            if not self._ok(dp, dr):
                box_xyzrpy = np.round(pose_to_xyzrpy(as_pose(box_pose, "box pose")), 4)
                label = labels[k] if labels is not None else f"box waypoint {k}"
                raise UnreachablePose(
                    f"{label} {box_xyzrpy.tolist()} is unreachable: residual "
                    f"{dp * 1e3:.2f} mm and {np.rad2deg(dr):.3f} deg (tolerance "
                    f"{self.tol_position_m * 1e3:.2f} mm, "
                    f"{np.rad2deg(self.tol_orientation_rad):.3f} deg) within the joint limits"
                )
            out.append(q)
            errs_p.append(dp)
            errs_r.append(dr)
        return IKResult(np.array(out), np.array(errs_p), np.array(errs_r))
