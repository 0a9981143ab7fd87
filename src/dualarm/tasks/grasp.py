"""The friction grasp: a contact pad on each tool, the box held by MuJoCo contact friction.

``[task.grasp] mode = "friction"`` replaces the two welds of :mod:`dualarm.tasks.box` by two
pads and two explicit contact pairs (pad, box), like the table's (:mod:`dualarm.tasks.table`).
Nothing else in the world collides.

Geometry. Each grasp pose must put its tool frame on a face of the box: the face whose
outward normal ``n`` (box frame) the tool's position points along. The pad is a thin box geom
on its own body, fixed to the tool body at the tool frame (no joint, no mass: the F/T sensor
site sits on it), its inner face at the tool frame's origin, parallel to the box face. The
reference holds each tool frame ``offset_m`` inside the face (:func:`squeezed_grasp`), so
the position-controlled pads press into the box: the squeeze of the grasp comes from that
penetration of the soft contact, ``f = k offset`` with ``k`` the contact's stiffness
(:func:`contact_stiffness`, MuJoCo's own). Without internal-force regulation this is the
whole squeeze (a fixed inward offset chosen from the set-point and the stiffness); the
regulation layer (:mod:`dualarm.control.internal_force`) corrects it from the measured
wrenches.

Contact model, chosen and why:

- ``condim = 3`` (normal + two tangential friction directions per contact point) with an
  elliptic cone (``opt.cone``): the friction cone as Coulomb's law has it, not its pyramidal
  approximation. A pad is a box against a face of the box: MuJoCo's box-box collision puts up
  to 8 contact points over the overlap (the pad's corners), so the patch resists a twist
  about the grasp axis and a tilt by the spread of its points' normal and friction forces;
  per-point torsional friction (condim 4/6) would add a made-up torsion coefficient, and
  rolling friction has no meaning for two flat faces.
- ``solref = (PAD_TIMECONST_S, 1)`` with ``solimp = PAD_SOLIMP`` (impedance 0.9 -> 0.95 over
  the first millimetre): the normal direction is a compliant pad, about 1e5 N/m against the
  12 kg box (:func:`contact_stiffness` reads the exact figure), so the set-point's squeeze is
  about 1.5 mm of compression, well above the millimetre-fraction errors of joint position
  control.
- ``solreffriction = (PAD_FRICTION_TIMECONST_S, 1)``: the friction rows get their own, short
  time constant (2 physics steps). MuJoCo drives a contact's slip velocity to zero with the
  reference ``-b v``, ``b = 2 / (d_max timeconst)``; with the normal's 0.05 s the box crept
  5 mm over the pads during the lift of paper-fast-nominal inside the friction cone (margin
  >= 1.18), 2.0 mm at 0.02 s, 0.97 mm at 0.01 s; with its own 0.001 s, 0.05 mm.
- ``opt.noslip_iterations = NOSLIP_ITERATIONS``: the regularised friction force of a soft
  contact lets a friction-held object creep even inside the cone; the noslip post-solver
  removes that on the friction rows only (the normal force and the cone are unchanged): the
  same lift crept 0.20 mm without it, 0.05 mm with it; a box hanging at rest with 1.25 times
  the needed squeeze crept 15.5 mm over a 2 s record with neither fix, 0.02 mm with noslip.

The friction coefficient ``[task.grasp] friction`` is the pair's sliding friction (both
tangential directions). The table keeps its default contact.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Annotated, Any, Literal

import mujoco
import numpy as np
from numpy.typing import NDArray
from pydantic import Field, field_validator

from dualarm._schema import NonNegativeReal, PositiveReal, Section, format_value, is_number
from dualarm.errors import ConfigError
from dualarm.robot.model import RobotModel
from dualarm.sim.result import POSE_COLUMNS
from dualarm.sim.stop import Stop
from dualarm.tasks.box import BOX_BODY, BOX_GEOM, SIDES, BoxSpec, add_box, quat_from_matrix

__all__ = [
    "AUTO",
    "GRASP_MODES",
    "NOSLIP_ITERATIONS",
    "PAD_DAMPRATIO",
    "PAD_SOLIMP",
    "PAD_TIMECONST_S",
    "FrictionGrasp",
    "GraspSection",
    "CONE_TOL",
    "DROP_SLIP_M",
    "FRICTION_CHANNELS",
    "FrictionHold",
    "GraspLimits",
    "PadContacts",
    "friction_grasp",
    "friction_margin",
    "load_share",
    "measure_stiffness",
    "pad_face_corners",
    "plan_accel_mps2",
    "quat_rows_to_matrices",
    "slip_m",
    "add_pads",
    "auto_squeeze_n",
    "contact_stiffness",
    "face_normal",
    "needed_friction_n",
    "pad_body",
    "pad_geom",
    "pad_pair",
    "pad_sensor",
    "squeezed_grasp",
]

AUTO = "auto"
GRASP_MODES = ("weld", "friction")
PAD_TIMECONST_S = 0.05
PAD_DAMPRATIO = 1.0
PAD_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)
PAD_FRICTION_TIMECONST_S = 0.001
NOSLIP_ITERATIONS = 20
_FACE_TOL_M = 1e-6  # how far a grasp point may be from the box face it holds


def pad_body(side: str) -> str:
    """Name of the pad body on a tool ("left"/"right")."""
    return f"pad_{side}"


def pad_geom(side: str) -> str:
    """Name of the pad geom."""
    return f"pad_{side}_geom"


def pad_pair(side: str) -> str:
    """Name of the pad's contact pair with the box."""
    return f"pad_{side}_box"


def pad_sensor(side: str, kind: str) -> str:
    """Name of a pad's F/T sensor, ``kind`` "force" or "torque"."""
    return f"ft_{side}_{kind}"


class GraspSection(Section):
    """``[task.grasp]``: how the grippers hold the box.

    Attributes:
        mode: "weld" (two weld equalities, the box cannot slip; the default) or "friction"
            (contact pads; the box is held by friction and can slip or fall).
        friction: the pads' sliding friction coefficient mu [-] > 0 (friction mode).
        squeeze_n: the squeeze set-point [N] >= 0, or "auto": the smallest squeeze that holds
            the box under the planned accelerations and the scenario's disturbances (friction
            cone, :func:`auto_squeeze_n`) times ``squeeze_margin``.
        squeeze_margin: the safety factor of "auto" [-] >= 1.
        pad_size_m: the pad's edge lengths in the face plane [m] > 0 (along the face's two
            box axes, in x, y, z order).
        pad_thickness_m: the pad's thickness along the grasp normal [m] > 0.
        sensing: how the internal-force layer measures the tool wrenches: "ft" (wrist
            force/torque sensors) or "sensorless" (joint torques and the model).
        ft_noise_n: standard deviation of the F/T force noise [N] >= 0.
        ft_noise_nm: standard deviation of the F/T torque noise [N m] >= 0.
        ft_filter_hz: cutoff of the F/T sensors' first-order low-pass [Hz] > 0.
        violation_stop_s: a grip force above ``[safety] grip_force_limit_n``, or a pad outside
            its friction cone, for longer than this is a safety event [s] > 0.
    """

    mode: Literal["weld", "friction"] = "weld"
    friction: float = 0.8
    squeeze_n: float | Literal["auto"] = "auto"
    squeeze_margin: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=1)] = 1.25
    pad_size_m: tuple[PositiveReal, PositiveReal] = (0.08, 0.08)
    pad_thickness_m: PositiveReal = 0.01
    sensing: Literal["ft", "sensorless"] = "ft"
    ft_noise_n: NonNegativeReal = 0.2
    ft_noise_nm: NonNegativeReal = 0.02
    ft_filter_hz: PositiveReal = 100.0
    violation_stop_s: PositiveReal = 0.05

    @field_validator("friction", mode="before")
    @classmethod
    def _friction(cls, value: Any) -> float:
        if not (is_number(value) and math.isfinite(value) and value > 0):
            raise ValueError(
                f"the pads' friction coefficient must be a finite number > 0; got "
                f"{format_value(value)}"
            )
        return float(value)

    @field_validator("squeeze_n", mode="before")
    @classmethod
    def _squeeze(cls, value: Any) -> float | str:
        if value == AUTO:
            return AUTO
        if not (is_number(value) and math.isfinite(value) and value >= 0):
            raise ValueError(
                f"the squeeze set-point must be a force [N] >= 0 or {AUTO!r}; got "
                f"{format_value(value)}"
            )
        return float(value)


def face_normal(grasp: NDArray[np.float64], box: BoxSpec, side: str) -> NDArray[np.float64]:
    """The outward normal (box frame) of the box face a grasp's tool frame is on, shape (3,).

    Raises:
        ConfigError: the tool frame is not on a face of the box (friction mode needs it there).
    """
    p = np.asarray(grasp, dtype=float)[:3, 3]
    half = 0.5 * np.asarray(box.size_m, dtype=float)
    axis = int(np.argmax(np.abs(p) / half))
    if abs(abs(p[axis]) - half[axis]) > _FACE_TOL_M or np.any(
        np.abs(np.delete(p, axis)) > np.delete(half, axis)
    ):
        raise ConfigError(
            f"task.grasp_{side}: a friction grasp needs the tool frame on a face of the box; "
            f"its position {np.round(p, 6).tolist()} m is not on a face of the "
            f"{list(box.size_m)} m box (task.grasp.mode = 'friction')"
        )
    normal = np.zeros(3)
    normal[axis] = np.sign(p[axis])
    return normal


def squeezed_grasp(
    grasp: NDArray[np.float64], normal_box: NDArray[np.float64], offset_m: float
) -> NDArray[np.float64]:
    """The grasp pose with the tool frame ``offset_m`` inside the face (along ``-normal``)."""
    out = np.array(grasp, dtype=float)
    out[:3, 3] = out[:3, 3] - offset_m * np.asarray(normal_box, dtype=float)
    return out


def _pad_half_sizes(normal_box: NDArray[np.float64], section: GraspSection) -> NDArray[np.float64]:
    """Half edge lengths of the pad geom along the box axes (thickness on the normal's)."""
    axis = int(np.argmax(np.abs(normal_box)))
    half = np.empty(3)
    half[axis] = 0.5 * section.pad_thickness_m
    half[[i for i in range(3) if i != axis]] = 0.5 * np.asarray(section.pad_size_m, dtype=float)
    return half


@dataclass(frozen=True)
class FrictionGrasp:
    """The friction grasp's constants (built by the handling task).

    Attributes:
        friction: mu [-].
        squeeze_n: the squeeze set-point [N].
        normal_box: side -> outward face normal in the box frame, (3,).
        pad_half_m: side -> the pad geom's half sizes along the box axes [m], (3,).
        offset_m: side -> how far the reference holds that tool frame inside its face [m]:
            ``squeeze_n / stiffness``.
        stiffness_n_per_m: side -> the pad contact's static stiffness [N/m].
        share: side -> the fraction of the box's net wrench that pad carries (lever rule on
            the centre of mass), summing to 1.
        grasp: side -> the unsqueezed grasp pose (tool frame in the box frame, on the face).
        section: the ``[task.grasp]`` table it was built from.
        plan_accel_mps2: the box path's largest acceleration the set-point was computed with
            [m/s^2] (:func:`plan_accel_mps2`, on the plan with the unsqueezed grasp).
    """

    friction: float
    squeeze_n: float
    normal_box: Mapping[str, NDArray[np.float64]]
    pad_half_m: Mapping[str, NDArray[np.float64]]
    offset_m: Mapping[str, float]
    stiffness_n_per_m: Mapping[str, float]
    share: Mapping[str, float]
    grasp: Mapping[str, NDArray[np.float64]]
    section: GraspSection
    plan_accel_mps2: float = 0.0

    def info(self) -> dict[str, Any]:
        """The constants the metrics read, as JSON data."""
        return {
            "mode": "friction",
            "friction": self.friction,
            "squeeze_setpoint_n": self.squeeze_n,
            "offset_m": dict(self.offset_m),
            "normal_box": {s: self.normal_box[s].tolist() for s in SIDES},
            "pad_half_m": {s: self.pad_half_m[s].tolist() for s in SIDES},
            "share": dict(self.share),
            "violation_stop_s": float(self.section.violation_stop_s),
        }


def load_share(grasp: Mapping[str, NDArray[np.float64]], box: BoxSpec) -> dict[str, float]:
    """Lever rule: the left pad's share is where the centre of mass lies between the pads.

    With ``p_L``, ``p_R`` the grasp points and ``c`` the centre of mass (box frame), the left
    share is ``s = (c - p_R) . (p_L - p_R) / |p_L - p_R|^2`` clipped to [0, 1], the right's
    ``1 - s``: the two shares of the weight then make no moment about the centre of mass's
    projection on the grasp axis.
    """
    p_l, p_r = grasp["left"][:3, 3], grasp["right"][:3, 3]
    axis = p_l - p_r
    c = np.asarray(box.com_offset_m, dtype=float)
    s = float(np.clip((c - p_r) @ axis / (axis @ axis), 0.0, 1.0))
    return {"left": s, "right": 1.0 - s}


def needed_friction_n(
    box: BoxSpec, friction: float, share: float, accel_mps2: float, gravity_mps2: float = 9.81
) -> float:
    """The least squeeze that holds the box: ``share m (g + a) / mu`` [N].

    The pad that carries ``share`` of the box's load ``m (g + a)`` must hold it by friction,
    ``mu N >= share m (g + a)``, with the squeeze N the same on both pads. For an even
    share (1/2) it is ``m (g + a) / (2 mu)``: 65.4 N for 12 kg at mu = 0.9 and a = 0.
    """
    return share * box.mass_kg * (gravity_mps2 + accel_mps2) / friction


def auto_squeeze_n(  # noqa: PLR0913 - the friction cone's inputs
    box: BoxSpec,
    friction: float,
    share: float,
    plan_accel_mps2: float,
    disturbance_mps2: float,
    margin: float,
) -> float:
    """The "auto" set-point: :func:`needed_friction_n` at the worst acceleration, times margin.

    Args:
        box: the box.
        friction: mu [-].
        share: the larger pad's share of the load [-].
        plan_accel_mps2: the largest planned acceleration of the box [m/s^2].
        disturbance_mps2: the largest base acceleration of the scenario (vibration amplitude
            plus shock peak) [m/s^2].
        margin: the safety factor [-] >= 1.
    """
    accel = plan_accel_mps2 + disturbance_mps2
    return margin * needed_friction_n(box, friction, share, accel)


def add_pads(  # noqa: PLR0913 - the pads, where they sit, and their contact
    spec: mujoco.MjSpec,
    robot: RobotModel,
    grasp: Mapping[str, NDArray[np.float64]],
    normal_box: Mapping[str, NDArray[np.float64]],
    section: GraspSection,
) -> None:
    """Add a pad body, geom, F/T sensors and contact pair with the box on each tool.

    The box (:func:`dualarm.tasks.box.add_box`) must be in ``spec``. Turns contacts on (the
    plant disables them), every geom's collision filter off, the elliptic cone and the noslip
    solver on (see the module docstring).

    Args:
        spec: the plant's spec.
        robot: the robot (its tool frames).
        grasp: side -> the unsqueezed grasp pose (the tool frame on the face).
        normal_box: side -> outward face normal in the box frame.
        section: the ``[task.grasp]`` table (friction, pad size).
    """
    tools = {body.name: body for body in spec.bodies}
    mu = float(section.friction)
    for side in SIDES:
        tool = tools[robot.tool_frames[side]]
        pad = tool.add_body(name=pad_body(side))
        pad.add_site(name=f"ft_{side}", size=[0.005, 0.005, 0.005])
        half = _pad_half_sizes(normal_box[side], section)
        # the pad geom in the box axes, its inner face at the tool origin
        in_box = np.eye(4)
        in_box[:3, 3] = grasp[side][:3, 3] + half * np.asarray(normal_box[side])
        in_tool = np.linalg.inv(grasp[side]) @ in_box
        pad.add_geom(
            name=pad_geom(side), type=mujoco.mjtGeom.mjGEOM_BOX, size=half,
            pos=in_tool[:3, 3], quat=quat_from_matrix(in_tool[:3, :3]),
            rgba=[0.2, 0.2, 0.25, 1.0], mass=0.0, density=0.0,
        )  # fmt: skip
        spec.add_sensor(name=pad_sensor(side, "force"), type=mujoco.mjtSensor.mjSENS_FORCE,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"ft_{side}")  # fmt: skip
        spec.add_sensor(name=pad_sensor(side, "torque"), type=mujoco.mjtSensor.mjSENS_TORQUE,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"ft_{side}")  # fmt: skip
    spec.option.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.noslip_iterations = NOSLIP_ITERATIONS
    for geom in spec.geoms:
        geom.contype = 0
        geom.conaffinity = 0
    for side in SIDES:
        spec.add_pair(
            name=pad_pair(side), geomname1=pad_geom(side), geomname2=BOX_GEOM, condim=3,
            friction=[mu, mu, 0.0, 0.0, 0.0], solref=[PAD_TIMECONST_S, PAD_DAMPRATIO],
            solimp=list(PAD_SOLIMP), solreffriction=[PAD_FRICTION_TIMECONST_S, 1.0],
        )  # fmt: skip


def contact_stiffness(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
    """Each pad contact's static stiffness [N/m], from MuJoCo's own constraint parameters.

    At rest a soft contact's normal force is ``f = aref / R`` per contact point, with
    ``aref = k d r`` (``k = 1 / (d_max timeconst dampratio)^2``, ``r`` the penetration) and
    ``R = (1 - d) / d * A`` (``A`` MuJoCo's approximate inverse inertia of the two bodies,
    from ``body_invweight0``). ``data`` must hold the pads pressed into the box beyond the
    impedance's width (``mj_forward`` done): the stiffness is then ``sum(f) / r`` over the
    pad's contact points, linear in r. A pad that does not touch the box is left out.
    """
    out = {}
    pair_geoms = {model.geom(pad_geom(s)).id: s for s in SIDES}
    box = model.geom(BOX_GEOM).id
    sums = {s: 0.0 for s in SIDES}
    depth = {s: 0.0 for s in SIDES}
    for i in range(int(data.ncon)):
        c = data.contact[i]
        side = pair_geoms.get(int(c.geom1)) if c.geom2 == box else None
        if side is None or c.efc_address < 0:
            continue
        row = int(c.efc_address)
        sums[side] += float(data.efc_aref[row] / data.efc_R[row])
        depth[side] = max(depth[side], -float(c.dist))
    for side in SIDES:
        if depth[side] > 0:
            out[side] = sums[side] / depth[side]
    return out


class PadContacts:
    """Reads the pads' contact with the box in a compiled plant.

    Args:
        model: the compiled MuJoCo model (with :func:`add_pads`' parts).
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self._pad = {model.geom(pad_geom(s)).id: k for k, s in enumerate(SIDES)}
        self._box = model.geom(BOX_GEOM).id
        self._box_body = model.body(BOX_BODY).id
        self._force6 = np.zeros(6)

    def wrenches(self, data: mujoco.MjData) -> tuple[NDArray[np.float64], NDArray[np.int_]]:
        """The wrench each pad exerts on the box and its contact count.

        Returns:
            (2, 6): left then right, force [N] and moment [N m] about the box origin, world
            frame; (2,): contact points per pad.
        """
        out = np.zeros((2, 6))
        count = np.zeros(2, dtype=int)
        origin = data.xpos[self._box_body]
        force6 = self._force6
        for i in range(int(data.ncon)):
            c = data.contact[i]
            k = self._pad.get(int(c.geom1))
            if k is None or c.geom2 != self._box:
                continue
            mujoco.mj_contactForce(self.model, data, i, force6)
            frame = c.frame.reshape(3, 3)
            f = frame.T @ force6[:3]  # on geom2 (the box), world frame
            out[k, :3] += f
            out[k, 3:] += np.cross(c.pos - origin, f)
            count[k] += 1
        return out, count


def plan_accel_mps2(
    box: BoxSpec,
    box_waypoints: NDArray[np.float64],
    durations_s: NDArray[np.float64],
) -> float:
    """The largest acceleration the box path asks of the grasp [m/s^2].

    Each segment moves the box on a straight line (slerp in orientation) with a triangular
    path acceleration ``u'' = +-4 / T^2``: the linear acceleration is ``|dp| 4 / T^2`` and
    the angular ``|dtheta| 4 / T^2``. The rotation is counted as the linear acceleration it
    gives at the box's largest radius of gyration ``rho = sqrt(I_max / m)``.
    """
    rho = float(np.sqrt(np.max(box.inertia_kgm2()) / box.mass_kg))
    worst = 0.0
    for k, big_t in enumerate(np.asarray(durations_s, dtype=float)):
        a, b = box_waypoints[k], box_waypoints[k + 1]
        rel = a[:3, :3].T @ b[:3, :3]
        angle = float(np.arccos(np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0)))
        dp = float(np.linalg.norm(b[:3, 3] - a[:3, 3]))
        worst = max(worst, (dp + rho * angle) * 4.0 / big_t**2)
    return worst


def measure_stiffness(
    robot: RobotModel,
    box: BoxSpec,
    grasp: Mapping[str, NDArray[np.float64]],
    normal_box: Mapping[str, NDArray[np.float64]],
    section: GraspSection,
    physics_dt_s: float,
) -> dict[str, float]:
    """Each pad's contact stiffness [N/m] in a model of the robot, the box and the pads.

    The box is put on each tool in turn, pressed ``_PROBE_DEPTH_M`` into that pad, and
    :func:`contact_stiffness` reads MuJoCo's constraint parameters there.
    """
    spec = robot.build_mjspec()
    spec.option.timestep = float(physics_dt_s)
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    add_box(spec, box, np.eye(4))
    add_pads(spec, robot, grasp, normal_box, section)
    model = spec.compile()
    data = mujoco.MjData(model)
    qadr = model.joint("box_free").qposadr[0]
    out = {}
    for side in SIDES:
        mujoco.mj_resetData(model, data)
        mujoco.mj_kinematics(model, data)
        pressed = squeezed_grasp(grasp[side], normal_box[side], _PROBE_DEPTH_M)
        tool = model.body(robot.tool_frames[side]).id
        tool_pose = np.eye(4)
        tool_pose[:3, :3] = data.xmat[tool].reshape(3, 3)
        tool_pose[:3, 3] = data.xpos[tool]
        pose = tool_pose @ np.linalg.inv(pressed)
        data.qpos[qadr : qadr + 3] = pose[:3, 3]
        data.qpos[qadr + 3 : qadr + 7] = quat_from_matrix(pose[:3, :3])
        mujoco.mj_forward(model, data)
        read = contact_stiffness(model, data)
        if side not in read:
            raise RuntimeError(f"the {side} pad does not touch the probe box")
        out[side] = read[side]
    return out


_PROBE_DEPTH_M = 0.0005


@dataclass(frozen=True)
class GraspLimits:
    """What the scenario allows and asks of the grasp (for the set-point and its checks).

    Attributes:
        grip_force_limit_n: ``[safety] grip_force_limit_n`` [N].
        disturbance_mps2: the largest base acceleration (vibration amplitude + shock peak)
            [m/s^2].
        mass_factor: the payload step's factor on the box's mass when it steps the box
            (else 1).
        physics_dt_s: the physics step [s] (the contact's stiffness depends on it).
    """

    grip_force_limit_n: float
    disturbance_mps2: float
    mass_factor: float
    physics_dt_s: float


def friction_grasp(  # noqa: PLR0913 - what the grasp is made from
    robot: RobotModel,
    box: BoxSpec,
    grasp: Mapping[str, NDArray[np.float64]],
    section: GraspSection,
    box_waypoints: NDArray[np.float64],
    durations_s: NDArray[np.float64],
    limits: GraspLimits,
) -> FrictionGrasp:
    """The friction grasp's constants: set-point, stiffness and the reference's inward offset.

    Raises:
        ConfigError: a grasp is not on a box face, or the set-point exceeds the grip-force
            limit (naming ``task.grasp.squeeze_n``).
    """
    normal = {s: face_normal(grasp[s], box, s) for s in SIDES}
    share = load_share(grasp, box)
    heavy = BoxSpec(box.size_m, box.mass_kg * max(1.0, limits.mass_factor), box.com_offset_m)
    accel = plan_accel_mps2(box, box_waypoints, durations_s)
    if section.squeeze_n == AUTO:
        squeeze = auto_squeeze_n(
            heavy, section.friction, max(share.values()), accel, limits.disturbance_mps2,
            section.squeeze_margin,
        )  # fmt: skip
        if squeeze > limits.grip_force_limit_n:
            raise ConfigError(
                f"task.grasp.squeeze_n = 'auto' asks for {squeeze:.4g} N (friction "
                f"{section.friction:g}, margin {section.squeeze_margin:g}), above "
                f"safety.grip_force_limit_n = {limits.grip_force_limit_n:g} N; valid: an auto "
                "set-point <= the grip-force limit (raise task.grasp.friction, lower the box "
                "mass or the accelerations, or give task.grasp.squeeze_n)"
            )
    else:
        squeeze = float(section.squeeze_n)
    stiffness = measure_stiffness(robot, box, grasp, normal, section, limits.physics_dt_s)
    half = {s: _pad_half_sizes(normal[s], section) for s in SIDES}
    return FrictionGrasp(
        friction=float(section.friction),
        squeeze_n=float(squeeze),
        normal_box=normal,
        pad_half_m=half,
        offset_m={s: squeeze / stiffness[s] for s in SIDES},
        stiffness_n_per_m=stiffness,
        share=share,
        grasp={s: np.array(grasp[s], dtype=float) for s in SIDES},
        section=section,
        plan_accel_mps2=accel,
    )


# ------------------------------------------------------------------------------ in the loop
FRICTION_CHANNELS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "pad_pose_left": POSE_COLUMNS,
        "pad_pose_right": POSE_COLUMNS,
        "pad_contacts": SIDES,
    }
)
"""The friction grasp's channels: each pad's pose in the box frame, its contact points."""

DROP_SLIP_M = 0.02
"""A pad that has slid this far over the box [m] has dropped it; so has a pad without contact
for longer than ``violation_stop_s``."""
CONE_TOL = 0.01
"""A pad whose friction margin is below 1 + this is at (sliding) or outside its cone."""


def friction_margin(
    force_n: NDArray[np.float64], normal_world: NDArray[np.float64], friction: float
) -> NDArray[np.float64]:
    """Available over needed friction, ``mu N / |T|``, per row (inf when |T| = 0).

    Args:
        force_n: forces the pads exert on the box [N], shape (..., 3), world frame.
        normal_world: the faces' outward normals, shape (..., 3), unit, world frame.
        friction: mu.

    The pad pushes into its face: ``N = -f . n``, ``T = f + N n``. Without a normal force
    (N <= 0: the pad is off the box) no friction is available and the margin is 0.
    """
    normal = -np.einsum("...i,...i->...", force_n, normal_world)
    tangent = force_n + normal[..., None] * normal_world
    t_norm = np.linalg.norm(tangent, axis=-1)
    avail = friction * np.maximum(normal, 0.0)
    ratio = np.where(t_norm > 0.0, avail / np.where(t_norm > 0.0, t_norm, 1.0), np.inf)
    return np.asarray(np.where(normal > 0.0, ratio, 0.0), dtype=float)


def pad_face_corners(
    half_m: NDArray[np.float64], normal_box: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The 4 corners of a face's pad patch, centred on the face centre's axis, box axes (4, 3).

    Offsets from the pad's centre point on the face, in the face plane (normal component 0).
    """
    axis = int(np.argmax(np.abs(normal_box)))
    others = [i for i in range(3) if i != axis]
    out = np.zeros((4, 3))
    for k, (a, b) in enumerate(((-1, -1), (-1, 1), (1, -1), (1, 1))):
        out[k, others[0]] = a * half_m[others[0]]
        out[k, others[1]] = b * half_m[others[1]]
    return out


def slip_m(
    pad_pose_box: NDArray[np.float64],
    corners: NDArray[np.float64],
    normal_box: NDArray[np.float64],
) -> NDArray[np.float64]:
    """How far the pad's patch corners have moved over the box face since the first row [m].

    Args:
        pad_pose_box: the pad frame in the box frame, rows (x, y, z, qw, qx, qy, qz), (T, 7).
        corners: the patch corners relative to the pad frame's origin at the first row, in
            the box axes, (4, 3) (:func:`pad_face_corners`).
        normal_box: the face's outward normal (box frame): its component is left out (that is
            the contact's compression, not slip).

    Returns:
        (T,): the largest tangential corner displacement at each row.
    """
    pose = np.asarray(pad_pose_box, dtype=float)
    if pose.shape[0] == 0:
        return np.zeros(0)
    rot = quat_rows_to_matrices(pose[:, 3:])
    r0 = rot[0]
    local = corners @ r0  # the corners in the pad frame (fixed on the pad)
    pts = pose[:, None, :3] + np.einsum("tij,kj->tki", rot, local)  # (T, 4, 3) box frame
    disp = pts - pts[0]
    n = np.asarray(normal_box, dtype=float)
    disp = disp - np.einsum("tki,i->tk", disp, n)[..., None] * n
    return np.asarray(np.linalg.norm(disp, axis=-1).max(axis=1), dtype=float)


def quat_rows_to_matrices(quat: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrices of unit quaternion rows (w, x, y, z), (T, 4) -> (T, 3, 3)."""
    q = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


class FrictionHold:
    """Watches the friction grasp each control step: pad wrenches, slip, drops, the limits.

    Args:
        model: the compiled plant model (with :func:`add_pads`' parts).
        grasp: the friction grasp's constants.
        grip_force_limit_n: a pad force above this is a violation [N].
        violation_stop_s: how long a violation may last before it is a safety event [s].
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        grasp: FrictionGrasp,
        grip_force_limit_n: float,
        violation_stop_s: float,
    ) -> None:
        self.grasp = grasp
        self.contacts = PadContacts(model)
        self._pad_ids = [model.body(pad_body(s)).id for s in SIDES]
        self._box_id = model.body(BOX_BODY).id
        self._limit = float(grip_force_limit_n)
        self._stop_s = float(violation_stop_s)
        self._corners = [pad_face_corners(grasp.pad_half_m[s], grasp.normal_box[s]) for s in SIDES]
        self._normals = np.array([grasp.normal_box[s] for s in SIDES])
        self.reset()

    def reset(self) -> None:
        """Forget the first pose and the violation clocks."""
        self._first: list[NDArray[np.float64]] | None = None
        self._since: dict[str, float | None] = {
            "dropped": None, "grip_force": None, "friction_cone": None,
        }  # fmt: skip
        self._stop: Stop | None = None
        self.wrench = np.zeros((2, 6))

    def _pad_in_box(self, data: mujoco.MjData) -> list[NDArray[np.float64]]:
        box_rot = data.xmat[self._box_id].reshape(3, 3)
        box_pos = data.xpos[self._box_id]
        out = []
        for bid in self._pad_ids:
            rot = box_rot.T @ data.xmat[bid].reshape(3, 3)
            pos = box_rot.T @ (data.xpos[bid] - box_pos)
            out.append(np.concatenate([pos, quat_from_matrix(rot)]))
        return out

    def after_step(self, data: mujoco.MjData, t_s: float) -> dict[str, NDArray[np.float64]]:
        """The channels of this step (:data:`FRICTION_CHANNELS`); updates the stop checks."""
        wrench, count = self.contacts.wrenches(data)
        self.wrench = wrench
        poses = self._pad_in_box(data)
        if self._first is None:
            self._first = poses
        box_rot = data.xmat[self._box_id].reshape(3, 3)
        normals_w = self._normals @ box_rot.T
        margin = friction_margin(wrench[:, :3], normals_w, self.grasp.friction)
        force = np.linalg.norm(wrench[:, :3], axis=1)
        if self._stop is None:
            self._check(poses, count, margin, force, t_s)
        return {
            "pad_pose_left": poses[0],
            "pad_pose_right": poses[1],
            "pad_contacts": count.astype(float),
        }

    def _check(  # noqa: PLR0913 - one step's readings
        self,
        poses: list[NDArray[np.float64]],
        count: NDArray[np.int_],
        margin: NDArray[np.float64],
        force: NDArray[np.float64],
        t_s: float,
    ) -> None:
        assert self._first is not None
        slip = np.array([
            slip_m(np.stack([self._first[k], poses[k]]), self._corners[k], self._normals[k])[-1]
            for k in range(2)
        ])  # fmt: skip
        if (slip > DROP_SLIP_M).any():
            k = int(np.argmax(slip))
            self._stop = Stop("dropped", SIDES[k], float(slip[k] * 1e3))
            return
        for reason, bad, value in (
            ("dropped", count == 0, 1e3 * slip),
            ("grip_force", force > self._limit, force),
            ("friction_cone", margin < 1.0 + CONE_TOL, margin),
        ):
            if not bad.any():
                self._since[reason] = None
                continue
            start = self._since[reason]
            if start is None:
                self._since[reason] = t_s
            elif t_s - start > self._stop_s:
                k = int(np.flatnonzero(bad)[0])
                self._stop = Stop(reason, SIDES[k], float(value[k]))
                return

    def should_stop(self) -> Stop | None:
        """The first grasp event, else None.

        "dropped": a pad slid more than :data:`DROP_SLIP_M` over the box, or had no contact
        with it for longer than ``violation_stop_s``; "grip_force": a pad force above the grip
        limit, "friction_cone": a pad's friction margin below ``1 + CONE_TOL``, each for
        longer than ``violation_stop_s``.
        """
        return self._stop
