"""The MuJoCo plant: the robot alone, as the scenario says it differs from the controller's model.

Built with ``mujoco.MjSpec`` from the same description as the controller's Pinocchio model
(:meth:`RobotModel.build_mjspec`), then:

- a floor and a light (visual only: contacts are disabled unless a task turns them on);
- a motor on every controlled joint, ``ctrlrange`` +-tau_max;
- armature from the description, viscous damping and Coulomb friction loss from the scenario;
- link masses and rotational inertias scaled by seeded factors (the plant only), drawn anew
  at every :meth:`Plant.reset`;
- the disturbances of ``[disturbance]`` (:mod:`dualarm.sim.disturbance`), evaluated at the
  start of every physics step: base motion (vibration, shock) as a time-varying gravity
  ``g_eff(t) = g - a_base(t)``, exact for a translating base (everything in the world is
  inside the moving frame), and a step in a body's mass and inertia.

The plant's clock (``data.time``) is the record time: :meth:`Plant.reset` sets it, and the
loop starts it at ``-settle_s`` so that t = 0 is the start of the recording.

Whatever a task adds to the world (a held box and its grasp constraints, a table, a payload)
it adds through its ``build(spec)`` hook, before the model is compiled.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm._validation import as_finite_vector
from dualarm.errors import ConfigError, SimulationDiverged
from dualarm.robot.model import RobotModel
from dualarm.sim.config import MismatchSection
from dualarm.sim.disturbance import Disturbance, PayloadStep, Vibration

__all__ = [
    "STANDARD_GRAVITY",
    "JointDisturbance",
    "Plant",
    "WorldBuilder",
    "index_or_slice",
]

STANDARD_GRAVITY = np.array([0.0, 0.0, -9.81])
_BLOWUP_WARNINGS = tuple(
    int(w)
    for w in (
        mujoco.mjtWarning.mjWARN_BADQACC,
        mujoco.mjtWarning.mjWARN_BADQVEL,
        mujoco.mjtWarning.mjWARN_BADQPOS,
    )
)


JointDisturbance = Callable[[float, NDArray[np.float64], NDArray[np.float64]], ArrayLike]
"""``d(t_s, q, v)``: a joint torque [N m] added to the plant's, shape (nv,)."""


class WorldBuilder(Protocol):
    """Anything that adds parts to the plant's MuJoCo spec before it is compiled (a task)."""

    def build(self, spec: mujoco.MjSpec) -> None:
        """Add bodies, constraints or options to ``spec`` (the robot is already in it)."""
        ...


def index_or_slice(addresses: ArrayLike) -> slice | NDArray[np.int_]:
    """The addresses as a slice when consecutive (indexing gives a view), else an index array."""
    arr = np.asarray(addresses, dtype=int)
    if arr.size and np.array_equal(arr, np.arange(arr[0], arr[0] + arr.size)):
        return slice(int(arr[0]), int(arr[0]) + int(arr.size))
    return arr


class Plant:
    """MuJoCo physics of the robot, with whatever a task adds to its world.

    Args:
        robot: the robot.
        physics_dt_s: physics step [s].
        mismatch: the plant's friction, damping and mass scaling (``[mismatch]``).
        disturbance: base motion and payload step (``[disturbance]``; None: none).
        world: adds the task's parts to the spec (None: the robot alone).

    Attributes:
        disturbance: what disturbs the plant.
        joint_disturbance: an extra joint torque ``d(t_s, q, v)`` [N m], evaluated on the true
            state at the start of every physics step (None: none); for disturbance studies.

    Raises:
        ConfigError: an active payload step names a body the model does not have, or one
            without mass (the message lists the bodies it may name).
    """

    def __init__(
        self,
        robot: RobotModel,
        physics_dt_s: float,
        mismatch: MismatchSection,
        disturbance: Disturbance | None = None,
        world: WorldBuilder | None = None,
    ) -> None:
        self.robot = robot
        self.disturbance = disturbance or Disturbance.none()
        self._mass_scale_range = (
            float(mismatch.mass_scale_range[0]),
            float(mismatch.mass_scale_range[1]),
        )
        spec = self._robot_spec(robot, physics_dt_s, mismatch)
        robot_bodies = {body.name for body in spec.bodies}
        if world is not None:
            world.build(spec)
        self.spec = spec
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        model = self.model
        self._qadr = index_or_slice([model.joint(n).qposadr[0] for n in robot.joint_names])
        self._dofadr = index_or_slice([model.joint(n).dofadr[0] for n in robot.joint_names])
        self._act = index_or_slice([model.actuator(f"motor_{n}").id for n in robot.joint_names])
        self._scaled_bodies = np.array(
            [
                b
                for b in range(1, model.nbody)
                if model.body(b).name in robot_bodies and model.body_mass[b] > 0
            ],
            dtype=int,
        )
        self._mass0 = model.body_mass[self._scaled_bodies].copy()
        self._inertia0 = model.body_inertia[self._scaled_bodies].copy()
        self._payload = _PayloadBody(model, self.disturbance.payload_step)
        self.gravity0 = np.array(model.opt.gravity)
        self._v_limit = 10.0 * np.asarray(robot.limits.v_max)
        # MjData's arrays are allocated once, so views of consecutive joints stay valid
        consecutive = isinstance(self._qadr, slice) and isinstance(self._dofadr, slice)
        self._views = (
            (self.data.qpos[self._qadr], self.data.qvel[self._dofadr], self.data.qacc[self._dofadr])
            if consecutive
            else None
        )
        self._inv_dt = 1.0 / float(model.opt.timestep)
        # the executed acceleration of the last step() call, and its per-substep work arrays
        self._a_peak = np.zeros(robot.nv)
        self._v_before = np.zeros(robot.nv)
        self._a_sub = np.zeros(robot.nv)
        self._larger = np.zeros(robot.nv, dtype=bool)
        self.mass_factors: dict[str, float] = {}
        self.joint_disturbance: JointDisturbance | None = None
        self.reset(np.zeros(robot.nv))

    @staticmethod
    def _robot_spec(
        robot: RobotModel, physics_dt_s: float, mismatch: MismatchSection
    ) -> mujoco.MjSpec:
        nv = robot.nv
        damping = np.broadcast_to(np.asarray(mismatch.viscous_damping_nms, float), (nv,))
        friction = np.broadcast_to(np.asarray(mismatch.coulomb_friction_nm, float), (nv,))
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
        for i, name in enumerate(robot.joint_names):
            spec.add_actuator(
                name=f"motor_{name}",
                target=name,
                trntype=mujoco.mjtTrn.mjTRN_JOINT,
                ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
                ctrlrange=[-robot.limits.tau_max[i], robot.limits.tau_max[i]],
                gear=[1.0, 0, 0, 0, 0, 0],
            )
        spec.worldbody.add_geom(
            name="floor",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[3.0, 3.0, 0.05],
            rgba=[0.85, 0.85, 0.85, 1.0],
        )
        spec.worldbody.add_light(name="sun", pos=[0.5, 0.0, 4.0], dir=[0.0, 0.0, -1.0])
        return spec

    # ------------------------------------------------------------------------- running
    def reset(
        self, q0: ArrayLike, rng: np.random.Generator | None = None, time_s: float = 0.0
    ) -> None:
        """Back to ``q0`` at rest at ``time_s``; new link mass factors drawn from ``rng``.

        The payload step's body gets its built mass and inertia back (the step is due again).

        Args:
            q0: joint configuration [rad or m], shape (nv,).
            rng: draws the mass and inertia factors from ``[mismatch] mass_scale_range``
                (None: the nominal masses).
            time_s: the clock's start, a record time [s] (the loop gives ``-settle_s``).

        The task then puts its own parts in place (``Task.initialize``).
        """
        q0 = as_finite_vector(q0, "q0", size=self.robot.nv, error=ConfigError)
        if not np.isfinite(time_s):
            raise ConfigError(f"time_s must be finite [s], got {time_s!r}")
        model = self.model
        self._payload.restore()
        lo, hi = self._mass_scale_range
        factors = (
            np.ones(len(self._scaled_bodies))
            if rng is None
            else rng.uniform(lo, hi, size=len(self._scaled_bodies))
        )
        model.body_mass[self._scaled_bodies] = self._mass0 * factors
        model.body_inertia[self._scaled_bodies] = self._inertia0 * factors[:, None]
        self.mass_factors = {
            model.body(int(b)).name: float(k) for b, k in zip(self._scaled_bodies, factors)
        }
        mujoco.mj_setConst(model, self.data)
        mujoco.mj_resetData(model, self.data)
        self.data.time = float(time_s)
        self.data.qpos[self._qadr] = q0
        model.opt.gravity[:] = self.gravity0
        mujoco.mj_forward(model, self.data)
        self._a_peak[:] = 0.0

    @property
    def actuators(self) -> slice | NDArray[np.int_]:
        """Where the robot's joint torques go in ``data.ctrl``, in joint order."""
        return self._act

    @property
    def time_s(self) -> float:
        """Simulated time [s], a record time (negative while the loop settles)."""
        return float(self.data.time)

    @property
    def vibration(self) -> Vibration:
        """The base vibration (``disturbance.vibration``)."""
        return self.disturbance.vibration

    @property
    def payload_stepped(self) -> bool:
        """Whether the payload step has changed its body's mass since the last reset."""
        return self._payload.applied

    @property
    def q(self) -> NDArray[np.float64]:
        """True joint positions [rad or m], a copy."""
        return np.array(self.data.qpos[self._qadr])

    @property
    def v(self) -> NDArray[np.float64]:
        """True joint velocities [rad/s or m/s], a copy."""
        return np.array(self.data.qvel[self._dofadr])

    @property
    def a(self) -> NDArray[np.float64]:
        """The executed joint accelerations of the last :meth:`step` [rad/s^2], a copy.

        Per joint, the physics substep of largest magnitude, with its sign: the velocity change
        of that substep over the physics step, ``(v[n+1] - v[n]) / dt``, which is what the
        integrator did (MuJoCo's ``qacc`` leaves out the implicit damping term). Zero after
        :meth:`reset`.
        """
        return self._a_peak.copy()

    def joint_views(
        self,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The true q, v and executed a (see :attr:`q`, :attr:`v`, :attr:`a`) without copying.

        q and v are views into MuJoCo's state when the robot's joints are consecutive (copies
        otherwise), a the plant's own array: read them before the next :meth:`step`, do not
        keep or change them.
        """
        if self._views is not None:
            return self._views[0], self._views[1], self._a_peak
        data = self.data
        return data.qpos[self._qadr], data.qvel[self._dofadr], self._a_peak

    def step(self, tau: NDArray[np.float64], n_substeps: int) -> None:
        """Hold ``tau`` [N m] for ``n_substeps`` physics steps.

        Raises:
            SimulationDiverged: NaN, or a joint faster than 10 v_max, naming time and joint.
                (A NaN or huge position is MuJoCo's own ``mjWARN_BADQPOS``: it resets the
                state and warns, and that is reported.)
        """
        model, data = self.model, self.data
        data.ctrl[self._act] = tau
        if (
            self.disturbance.moves_base
            or self._payload.pending
            or self.joint_disturbance is not None
        ):
            self._disturbed_substeps(n_substeps)
        else:
            mj_step = mujoco.mj_step
            for i in range(n_substeps):
                self._before_substep()
                mj_step(model, data)
                self._after_substep(i)
        number = data.warning.number
        if (
            number[_BLOWUP_WARNINGS[0]]
            or number[_BLOWUP_WARNINGS[1]]
            or number[_BLOWUP_WARNINGS[2]]
        ):
            self._raise_blowup(tau)
        v = data.qvel[self._dofadr] if self._views is None else self._views[1]
        if not (np.abs(v) <= self._v_limit).all():
            self._raise_fast(v)

    def _disturbed_substeps(self, n_substeps: int) -> None:
        """Physics steps with the disturbances applied, each evaluated at the step's start.

        The base motion sets the gravity ``g - a_base(t)``; the payload step changes its
        body's mass in the first step that starts at or after its time; the joint
        disturbance sets ``qfrc_applied``.
        """
        model, data, dist = self.model, self.data, self.disturbance
        moves_base = dist.moves_base
        payload = self._payload
        disturbance = self.joint_disturbance
        for i in range(n_substeps):
            if moves_base:
                model.opt.gravity[:] = self.gravity0 - dist.base_acceleration(data.time)
            if payload.pending and payload.step.is_due(data.time):
                payload.apply()
            if disturbance is not None:
                data.qfrc_applied[self._dofadr] = disturbance(
                    float(data.time), data.qpos[self._qadr], data.qvel[self._dofadr]
                )
            self._before_substep()
            mujoco.mj_step(model, data)
            self._after_substep(i)

    def _before_substep(self) -> None:
        v = self.data.qvel[self._dofadr] if self._views is None else self._views[1]
        self._v_before[:] = v

    def _after_substep(self, i: int) -> None:
        """Fold this substep's executed acceleration into the period's signed peak."""
        v = self.data.qvel[self._dofadr] if self._views is None else self._views[1]
        a = self._a_sub
        np.subtract(v, self._v_before, out=a)
        a *= self._inv_dt
        if i == 0:
            self._a_peak[:] = a
            return
        larger = self._larger
        np.greater(np.abs(a), np.abs(self._a_peak), out=larger)
        np.copyto(self._a_peak, a, where=larger)

    def _raise_blowup(self, tau: NDArray[np.float64]) -> None:
        number = self.data.warning.number
        kind = next(mujoco.mjtWarning(w) for w in _BLOWUP_WARNINGS if number[w] > 0)
        raise SimulationDiverged(
            f"simulation diverged at t = {self.data.time:.4f} s: MuJoCo reported "
            f"{kind.name} (state reset by MuJoCo), in the step after joint torques "
            f"{np.round(tau, 3).tolist()}"
        )

    def _raise_fast(self, v: NDArray[np.float64]) -> None:
        bad = ~np.isfinite(v) | (np.abs(v) > self._v_limit)
        i = int(np.flatnonzero(bad)[0]) if bad.any() else 0
        raise SimulationDiverged(
            f"simulation diverged at t = {self.data.time:.4f} s: joint "
            f"{self.robot.joint_names[i]!r} velocity {v[i]:.4g} rad/s (limit 10 v_max = "
            f"{self._v_limit[i]:.4g})"
        )

    def body_pose(self, name: str) -> NDArray[np.float64]:
        """4x4 world pose of a body (e.g. a tool frame or a task's object)."""
        bid = self.model.body(name).id
        pose = np.eye(4)
        pose[:3, :3] = self.data.xmat[bid].reshape(3, 3)
        pose[:3, 3] = self.data.xpos[bid]
        return pose

    def tool_pose_matrix(self, side: str) -> NDArray[np.float64]:
        """4x4 world pose of a tool frame ("left" or "right")."""
        return self.body_pose(self.robot.tool_frames[side])


class _PayloadBody:
    """The body of a payload step in a compiled model: its built mass, and the step itself.

    Args:
        model: the plant's compiled model.
        step: the payload step (an inactive one is never due and checks nothing).

    Raises:
        ConfigError: an active step names no body of ``model`` or one without mass.
    """

    def __init__(self, model: mujoco.MjModel, step: PayloadStep) -> None:
        self.model = model
        self.step = step
        self.applied = False
        self._id = -1
        self._mass0 = 0.0
        self._inertia0 = np.zeros(3)
        self._scratch: mujoco.MjData | None = None
        if not step.active:
            return
        massive = [model.body(b).name for b in range(1, model.nbody) if model.body_mass[b] > 0]
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, step.body)
        if bid < 1 or model.body_mass[bid] <= 0:
            what = "has no such body" if bid < 1 else "gives that body no mass"
            raise ConfigError(
                f"disturbance.payload_step.body = {step.body!r}: the plant's model {what}; "
                f"valid: a body with mass > 0: {', '.join(massive)}"
            )
        self._id = int(bid)
        self._mass0 = float(model.body_mass[bid])
        self._inertia0 = model.body_inertia[bid].copy()
        self._scratch = mujoco.MjData(model)

    @property
    def pending(self) -> bool:
        """Whether an active step has not happened yet since the last :meth:`restore`."""
        return self.step.active and not self.applied

    def restore(self) -> None:
        """The body's built mass and inertia back; the step is due again."""
        self.applied = False
        if self._id >= 0:
            self.model.body_mass[self._id] = self._mass0
            self.model.body_inertia[self._id] = self._inertia0

    def apply(self) -> None:
        """Multiply the body's mass and inertia by the factor; MuJoCo's constants follow.

        ``body_mass`` and ``body_inertia`` enter the dynamics at the next step directly (the
        composite inertias are built from them). ``mj_setConst`` recomputes what the compiler
        derived from them (``body_subtreemass``, ``body_invweight0``, which sets the welds'
        constraint regularisation, ``dof_invweight0``, ``dof_M0``), so the model is the one
        compiled with the new mass (but for ``stat.meaninertia``, the compiler's statistic,
        which ``mj_setConst`` leaves as it does after every reset's mass factors). It runs on
        a scratch data of its own: ``mj_setConst`` overwrites the ``qpos`` it is given.
        """
        model, f = self.model, self.step.mass_factor
        model.body_mass[self._id] = model.body_mass[self._id] * f
        model.body_inertia[self._id] = model.body_inertia[self._id] * f
        mujoco.mj_setConst(model, self._scratch)
        self.applied = True
