"""The MuJoCo plant of the cooperative handling task.

Built with ``mujoco.MjSpec`` from the same description as the controller's Pinocchio model
(:meth:`RobotModel.build_mjspec`), then:

- a floor and a light (visual only: contacts are disabled; the task has no contact events and
  the two arms and the held box never touch in the shipped scenarios);
- the box, a free rigid body with its own mass, solid-box inertia and a centre of mass offset
  (the uneven load), held by one weld equality to each tool frame: a closed kinematic chain;
- a motor on every controlled joint, ``ctrlrange`` +-tau_max;
- armature from the description, viscous damping and Coulomb friction loss from the scenario;
- link masses and rotational inertias scaled by seeded factors (the plant only);
- base vibration as a time-varying gravity ``g_eff(t) = g - A sin(2 pi f t) d``, exact for a
  translating base (the box is inside the vibrating frame too).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm._validation import as_finite_vector
from dualarm.errors import ConfigError, SimulationDiverged
from dualarm.robot.model import RobotModel

__all__ = ["STANDARD_GRAVITY", "BoxSpec", "Plant", "PlantState", "Vibration"]

STANDARD_GRAVITY = np.array([0.0, 0.0, -9.81])
BOX_BODY = "box"
_BLOWUP_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQPOS,
)


@dataclass(frozen=True)
class BoxSpec:
    """The held object.

    Attributes:
        size_m: full edge lengths (x, y, z) [m].
        mass_kg: mass [kg].
        com_offset_m: centre of mass in the box frame [m] (uneven load).
    """

    size_m: tuple[float, float, float]
    mass_kg: float
    com_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        size = as_finite_vector(self.size_m, "box size_m", size=3, error=ConfigError)
        if np.any(size <= 0):
            raise ConfigError(f"box size_m must be > 0 in every axis, got {size.tolist()}")
        if not (np.isfinite(self.mass_kg) and self.mass_kg > 0):
            raise ConfigError(f"box mass_kg must be > 0, got {self.mass_kg!r}")
        as_finite_vector(self.com_offset_m, "box com_offset_m", size=3, error=ConfigError)

    def inertia_kgm2(self) -> NDArray[np.float64]:
        """Principal moments of a solid box about its centre of mass [kg m^2]."""
        x, y, z = self.size_m
        m = self.mass_kg
        return np.array([m * (y * y + z * z), m * (x * x + z * z), m * (x * x + y * y)]) / 12.0


@dataclass(frozen=True)
class Vibration:
    """Base vibration ``a_base(t) = A sin(2 pi f t) d``.

    Attributes:
        amplitude_mps2: A [m/s^2], >= 0.
        frequency_hz: f [Hz], > 0.
        direction: d, normalised on use.
    """

    amplitude_mps2: float = 0.0
    frequency_hz: float = 5.0
    direction: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.amplitude_mps2) and self.amplitude_mps2 >= 0):
            raise ConfigError(f"vibration amplitude_mps2 must be >= 0, got {self.amplitude_mps2}")
        if not (np.isfinite(self.frequency_hz) and self.frequency_hz > 0):
            raise ConfigError(f"vibration frequency_hz must be > 0, got {self.frequency_hz}")
        d = as_finite_vector(self.direction, "vibration direction", size=3, error=ConfigError)
        if np.linalg.norm(d) == 0:
            raise ConfigError("vibration direction must be a nonzero 3-vector")

    def base_acceleration(self, t: float) -> NDArray[np.float64]:
        """a_base(t) [m/s^2] in the world frame."""
        d = np.asarray(self.direction, dtype=float)
        d = d / np.linalg.norm(d)
        return self.amplitude_mps2 * np.sin(2.0 * np.pi * self.frequency_hz * t) * d


@dataclass(frozen=True)
class PlantState:
    """What the plant recorded after a control period.

    Attributes:
        q, v, a: joint positions [rad], velocities [rad/s], accelerations (MuJoCo qacc) [rad/s^2].
        box_pose: box position [m] and quaternion (w, x, y, z).
        tool_pos_left, tool_pos_right: tool frame positions [m].
        wrench_left, wrench_right: weld wrench each gripper exerts on the box, world frame,
            about the box origin [N, N m].
    """

    q: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    box_pose: NDArray[np.float64]
    tool_pos_left: NDArray[np.float64]
    tool_pos_right: NDArray[np.float64]
    wrench_left: NDArray[np.float64]
    wrench_right: NDArray[np.float64]


def _quat_from_matrix(rot: NDArray[np.float64]) -> NDArray[np.float64]:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot, dtype=float).reshape(9))
    return quat


class Plant:
    """MuJoCo physics of the robot holding a box with both grippers.

    Args:
        robot: the robot.
        box: the held object.
        grasp_left: 4x4 pose of the left tool frame in the box frame.
        grasp_right: 4x4 pose of the right tool frame in the box frame.
        q0: initial joint configuration (both tools on the box), shape (nv,).
        physics_dt_s: physics step [s].
        viscous_damping_nms: joint viscous damping [N m s/rad] (scalar or per joint).
        coulomb_friction_nm: joint Coulomb friction loss [N m] (scalar or per joint).
        mass_scale_range: (low, high) of the seeded link mass/inertia factors; (1, 1): none.
        seed: seed or Generator of the mass factors.
        vibration: base vibration (None: none).
        weld_timeconst_s: weld constraint time constant [s] (MuJoCo solref), >= 2 physics steps.
    """

    def __init__(
        self,
        robot: RobotModel,
        box: BoxSpec,
        grasp_left: ArrayLike,
        grasp_right: ArrayLike,
        q0: ArrayLike,
        physics_dt_s: float = 5e-4,
        viscous_damping_nms: float | ArrayLike = 0.0,
        coulomb_friction_nm: float | ArrayLike = 0.0,
        mass_scale_range: tuple[float, float] = (1.0, 1.0),
        seed: int | np.random.Generator = 0,
        vibration: Vibration | None = None,
        weld_timeconst_s: float = 0.002,
    ) -> None:
        if not (np.isfinite(physics_dt_s) and physics_dt_s > 0):
            raise ConfigError(f"physics_dt_s must be > 0, got {physics_dt_s!r}")
        if weld_timeconst_s < 2 * physics_dt_s:
            raise ConfigError(
                f"weld_timeconst_s = {weld_timeconst_s} must be at least two physics steps "
                f"(2 x {physics_dt_s})"
            )
        self.robot = robot
        self.box = box
        self.vibration = vibration or Vibration()
        self.grasp = {
            "left": np.asarray(grasp_left, float),
            "right": np.asarray(grasp_right, float),
        }
        nv = robot.nv
        q0 = as_finite_vector(q0, "q0", size=nv, error=ConfigError)
        damping = np.broadcast_to(np.asarray(viscous_damping_nms, float), (nv,))
        friction = np.broadcast_to(np.asarray(coulomb_friction_nm, float), (nv,))
        if np.any(damping < 0) or np.any(friction < 0):
            raise ConfigError("viscous_damping_nms and coulomb_friction_nm must be >= 0")

        spec = robot.build_mjspec()
        spec.option.timestep = float(physics_dt_s)
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        spec.option.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        index = {name: i for i, name in enumerate(robot.joint_names)}
        for joint in spec.joints:
            if joint.name in index:
                i = index[joint.name]
                joint.damping = np.full_like(np.atleast_1d(joint.damping), damping[i])
                joint.frictionloss = float(friction[i])
        for name in robot.joint_names:
            i = index[name]
            spec.add_actuator(
                name=f"motor_{name}",
                target=name,
                trntype=mujoco.mjtTrn.mjTRN_JOINT,
                ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
                ctrlrange=[-robot.limits.tau_max[i], robot.limits.tau_max[i]],
                gear=[1.0, 0, 0, 0, 0, 0],
            )
        spec.worldbody.add_geom(
            name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3.0, 3.0, 0.05],
            rgba=[0.85, 0.85, 0.85, 1.0],
        )  # fmt: skip
        spec.worldbody.add_light(name="sun", pos=[0.5, 0.0, 4.0], dir=[0.0, 0.0, -1.0])

        # where the box starts: from the left tool pose at q0 and the left grasp
        kinematic = spec.compile()
        kdata = mujoco.MjData(kinematic)
        self._qadr = np.array([kinematic.joint(n).qposadr[0] for n in robot.joint_names])
        self._dofadr = np.array([kinematic.joint(n).dofadr[0] for n in robot.joint_names])
        kdata.qpos[self._qadr] = q0
        mujoco.mj_kinematics(kinematic, kdata)
        box_pose0 = self._box_on_left_tool(kinematic, kdata)

        body = spec.worldbody.add_body(name=BOX_BODY, pos=box_pose0[:3, 3],
                                       quat=_quat_from_matrix(box_pose0[:3, :3]))  # fmt: skip
        body.add_freejoint(name="box_free")
        body.explicitinertial = True
        body.mass = float(box.mass_kg)
        body.ipos = np.asarray(box.com_offset_m, float)
        body.inertia = box.inertia_kgm2()
        body.add_geom(name="box_geom", type=mujoco.mjtGeom.mjGEOM_BOX,
                      size=0.5 * np.asarray(box.size_m, float), rgba=[0.8, 0.5, 0.2, 1.0],
                      mass=0.0, density=0.0)  # fmt: skip
        for side in ("left", "right"):
            inv = np.linalg.inv(self.grasp[side])  # box pose in the tool frame
            data = np.zeros(12)  # anchor(3), relpos(3), relquat(4), torquescale, unused
            data[3:6] = inv[:3, 3]
            data[6:10] = _quat_from_matrix(inv[:3, :3])
            data[10] = 1.0
            spec.add_equality(
                name=f"weld_{side}",
                type=mujoco.mjtEq.mjEQ_WELD,
                objtype=mujoco.mjtObj.mjOBJ_BODY,
                name1=robot.tool_frames[side],
                name2=BOX_BODY,
                data=data,
                solref=[float(weld_timeconst_s), 1.0],
            )
        self.spec = spec
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self._scale_masses(mass_scale_range, seed)
        self.gravity0 = np.array(self.model.opt.gravity)
        self._box_id = self.model.body(BOX_BODY).id
        self._box_dof = int(self.model.joint("box_free").dofadr[0])
        self._box_qpos = int(self.model.joint("box_free").qposadr[0])
        self._tool_ids = {s: self.model.body(robot.tool_frames[s]).id for s in ("left", "right")}
        self._eq_ids = {s: self.model.equality(f"weld_{s}").id for s in ("left", "right")}
        self._act = np.array([self.model.actuator(f"motor_{n}").id for n in robot.joint_names])
        self._v_limit = 10.0 * np.asarray(robot.limits.v_max)
        self.q0 = q0
        self.reset()

    # ------------------------------------------------------------------------- building
    @staticmethod
    def _body_pose(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> NDArray[np.float64]:
        bid = model.body(name).id
        pose = np.eye(4)
        pose[:3, :3] = data.xmat[bid].reshape(3, 3)
        pose[:3, 3] = data.xpos[bid]
        return pose

    def _box_on_left_tool(self, model: mujoco.MjModel, data: mujoco.MjData) -> NDArray[np.float64]:
        """Where the box is when the left tool holds it by its grasp (kinematics computed)."""
        tool = self._body_pose(model, data, self.robot.tool_frames["left"])
        return tool @ np.linalg.inv(self.grasp["left"])

    def _scale_masses(
        self, mass_scale_range: tuple[float, float], seed: int | np.random.Generator
    ) -> None:
        lo, hi = (float(x) for x in mass_scale_range)
        if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo <= hi):
            raise ConfigError(
                f"mass_scale_range must satisfy 0 < low <= high, got {mass_scale_range}"
            )
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        box_id = self.model.body(BOX_BODY).id
        bodies = [
            b for b in range(1, self.model.nbody) if b != box_id and self.model.body_mass[b] > 0
        ]
        factors = rng.uniform(lo, hi, size=len(bodies))
        for b, k in zip(bodies, factors):
            self.model.body_mass[b] *= k
            self.model.body_inertia[b] *= k
        self.mass_factors = dict(zip((self.model.body(b).name for b in bodies), factors.tolist()))
        mujoco.mj_setConst(self.model, self.data)

    # ------------------------------------------------------------------------- running
    def reset(self) -> None:
        """Back to q0 at rest, box on the grippers, time 0."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._qadr] = self.q0
        mujoco.mj_kinematics(self.model, self.data)
        box = self._box_on_left_tool(self.model, self.data)
        self.data.qpos[self._box_qpos : self._box_qpos + 3] = box[:3, 3]
        self.data.qpos[self._box_qpos + 3 : self._box_qpos + 7] = _quat_from_matrix(box[:3, :3])
        self.model.opt.gravity[:] = self.gravity0
        mujoco.mj_forward(self.model, self.data)

    @property
    def time_s(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    @property
    def q(self) -> NDArray[np.float64]:
        """True joint positions [rad]."""
        return np.array(self.data.qpos[self._qadr])

    @property
    def v(self) -> NDArray[np.float64]:
        """True joint velocities [rad/s]."""
        return np.array(self.data.qvel[self._dofadr])

    def step(self, tau: NDArray[np.float64], n_substeps: int) -> None:
        """Hold ``tau`` [N m] for ``n_substeps`` physics steps.

        Raises:
            SimulationDiverged: NaN, or a joint faster than 10 v_max, naming time and joint.
        """
        self.data.ctrl[self._act] = tau
        vib = self.vibration
        for _ in range(n_substeps):
            if vib.amplitude_mps2 > 0.0:
                self.model.opt.gravity[:] = self.gravity0 - vib.base_acceleration(self.data.time)
            mujoco.mj_step(self.model, self.data)
        warnings = self.data.warning
        for kind in _BLOWUP_WARNINGS:
            if warnings[int(kind)].number > 0:
                raise SimulationDiverged(
                    f"simulation diverged at t = {self.data.time:.4f} s: MuJoCo reported "
                    f"{kind.name} (state reset by MuJoCo), in the step after joint torques "
                    f"{np.round(tau, 3).tolist()}"
                )
        v = self.data.qvel[self._dofadr]
        bad = ~np.isfinite(v) | (np.abs(v) > self._v_limit)
        if bad.any() or not np.isfinite(self.data.qpos).all():
            i = int(np.flatnonzero(bad)[0]) if bad.any() else 0
            raise SimulationDiverged(
                f"simulation diverged at t = {self.data.time:.4f} s: joint "
                f"{self.robot.joint_names[i]!r} velocity {v[i]:.4g} rad/s (limit 10 v_max = "
                f"{self._v_limit[i]:.4g})"
            )

    def _weld_rows(self) -> dict[str, NDArray[np.int_]]:
        """Constraint rows of each weld (recomputed only when the row layout changes)."""
        d = self.data
        key = (int(d.nefc), d.efc_id[: d.nefc].tobytes(), d.efc_type[: d.nefc].tobytes())
        if getattr(self, "_rows_key", None) != key:
            eq_rows = d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
            self._rows = {
                side: np.flatnonzero(eq_rows & (d.efc_id[: d.nefc] == eq))
                for side, eq in self._eq_ids.items()
            }
            self._rows_key = key
        return self._rows

    def weld_wrenches(self) -> dict[str, NDArray[np.float64]]:
        """Wrench each weld exerts on the box, world frame, about the box origin [N, N m].

        The weld's constraint forces mapped through its Jacobian onto the box's free joint:
        linear part in the world frame, angular part (MuJoCo: box frame) rotated to the world.
        """
        d = self.data
        nv = self.model.nv
        rot = d.xmat[self._box_id].reshape(3, 3)
        out = {}
        for side, rows in self._weld_rows().items():
            jac = d.efc_J[: d.nefc * nv].reshape(d.nefc, nv)[
                rows, self._box_dof : self._box_dof + 6
            ]
            gen = jac.T @ d.efc_force[rows]
            out[side] = np.concatenate([gen[:3], rot @ gen[3:]])
        return out

    def state(self) -> PlantState:
        """The recorded state after the last step."""
        d = self.data
        wrench = self.weld_wrenches()
        box = np.concatenate([d.xpos[self._box_id], d.xquat[self._box_id]])
        return PlantState(
            q=self.q,
            v=self.v,
            a=np.array(d.qacc[self._dofadr]),
            box_pose=box,
            tool_pos_left=np.array(d.xpos[self._tool_ids["left"]]),
            tool_pos_right=np.array(d.xpos[self._tool_ids["right"]]),
            wrench_left=wrench["left"],
            wrench_right=wrench["right"],
        )

    def box_pose_matrix(self) -> NDArray[np.float64]:
        """4x4 world pose of the box."""
        return self._body_pose(self.model, self.data, BOX_BODY)

    def tool_pose_matrix(self, side: str) -> NDArray[np.float64]:
        """4x4 world pose of a tool frame ("left" or "right")."""
        return self._body_pose(self.model, self.data, self.robot.tool_frames[side])
