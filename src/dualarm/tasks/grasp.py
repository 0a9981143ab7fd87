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
penetration of the soft contact, the depth at which MuJoCo's static contact law gives the
set-point (:meth:`PadProbe.squeeze`, solved in a probe model). Without internal-force
regulation this is the whole squeeze (a fixed inward offset chosen from the set-point); the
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
  the first millimetre): the normal direction is a compliant pad, 1.5e5 N/m beyond that
  millimetre against the 12 kg box (softer within it: :meth:`PadProbe.squeeze` solves the law),
  so the set-point's squeeze is about 1 mm of compression, well above the millimetre-fraction
  errors of joint position control.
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
from typing import Annotated, Any, Literal

import mujoco
import numpy as np
from numpy.typing import NDArray
from pydantic import Field, StrictBool, field_validator, model_validator

from dualarm._schema import NonNegativeReal, PositiveReal, Section, format_value, is_number
from dualarm.errors import ConfigError
from dualarm.robot.model import RobotModel
from dualarm.tasks.box import BOX_GEOM, SIDES, BoxSpec, add_box, quat_from_matrix
from dualarm.tasks.grasp_setpoint import (
    auto_squeeze_n,
    load_share,
    patch_radius_m,
    plan_accel_mps2,
    twist_lever_m,
)

__all__ = [
    "AUTO",
    "GRASP_MODES",
    "NOSLIP_ITERATIONS",
    "PAD_DAMPRATIO",
    "PAD_FRICTION_TIMECONST_S",
    "PAD_SOLIMP",
    "PAD_TIMECONST_S",
    "FrictionGrasp",
    "GraspLimits",
    "GraspSection",
    "add_pads",
    "contact_force_n",
    "face_normal",
    "friction_grasp",
    "PadProbe",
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
            the box under the planned accelerations and the scenario's disturbances, against
            the shear and the twist about the grasp axis (the pads' friction,
            :func:`auto_squeeze_n`), times ``squeeze_margin``.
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
        velocity_projection: weld grasp only: once the grippers hold the box, every
            controller gets the measured joint velocity projected onto the rigid grasp's
            constraint (:mod:`dualarm.control.rigid_grasp`; docs/grasp.md).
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
    velocity_projection: StrictBool = False

    @model_validator(mode="after")
    def _projection_needs_the_weld(self) -> GraspSection:
        if self.velocity_projection and self.mode != "weld":
            raise ValueError(
                "task.grasp.velocity_projection = true needs mode = 'weld' (the tools move as "
                f"one rigid body only when welded to the box); got mode = {self.mode!r}"
            )
        return self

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
            the depth at which the contact's static force is ``squeeze_n``
            (:meth:`PadProbe.squeeze`).
        stiffness_n_per_m: side -> the pad contact's stiffness at that depth, ``df/dr``
            [N/m].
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
            name=pad_geom(side),
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=half,
            pos=in_tool[:3, 3],
            quat=quat_from_matrix(in_tool[:3, :3]),
            rgba=[0.2, 0.2, 0.25, 1.0],
            mass=0.0,
            density=0.0,
        )
        spec.add_sensor(
            name=pad_sensor(side, "force"),
            type=mujoco.mjtSensor.mjSENS_FORCE,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=f"ft_{side}",
        )
        spec.add_sensor(
            name=pad_sensor(side, "torque"),
            type=mujoco.mjtSensor.mjSENS_TORQUE,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=f"ft_{side}",
        )
    spec.option.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.noslip_iterations = NOSLIP_ITERATIONS
    for geom in spec.geoms:
        geom.contype = 0
        geom.conaffinity = 0
    for side in SIDES:
        spec.add_pair(
            name=pad_pair(side),
            geomname1=pad_geom(side),
            geomname2=BOX_GEOM,
            condim=3,
            friction=[mu, mu, 0.0, 0.0, 0.0],
            solref=[PAD_TIMECONST_S, PAD_DAMPRATIO],
            solimp=list(PAD_SOLIMP),
            solreffriction=[PAD_FRICTION_TIMECONST_S, 1.0],
        )


def contact_force_n(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, tuple[float, float]]:
    """Each pad's static normal force [N] on the box and its depth [m], from MuJoCo's own law.

    At rest a soft contact's normal force is ``f = aref / R`` per contact point, with
    ``aref = k d(r) r`` (``k = 1 / (d_max timeconst dampratio)^2``, ``r`` the penetration and
    ``d(r)`` the impedance, which rises from ``solimp[0]`` to ``solimp[1]`` over the first
    ``solimp[2]`` of depth) and ``R = (1 - d) / d * A`` (``A`` MuJoCo's approximate inverse
    inertia of the two bodies, from ``body_invweight0``): ``data`` must hold the contacts
    (``mj_forward`` done). The force is the sum over the pad's contact points, the depth the
    deepest point's. A pad that does not touch the box is left out.
    """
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
    return {s: (sums[s], depth[s]) for s in SIDES if depth[s] > 0}


class PadProbe:
    """A model of the robot at its zero pose, the box and the pads: the box pressed into a pad.

    Reads the contact's static law (:func:`contact_force_n`) at any depth, and solves it for
    the depth of a squeeze (:meth:`squeeze`).
    """

    def __init__(  # noqa: PLR0913 - what the probe world is made from
        self,
        robot: RobotModel,
        box: BoxSpec,
        grasp: Mapping[str, NDArray[np.float64]],
        normal_box: Mapping[str, NDArray[np.float64]],
        section: GraspSection,
        physics_dt_s: float,
    ) -> None:
        spec = robot.build_mjspec()
        spec.option.timestep = float(physics_dt_s)
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        add_box(spec, box, np.eye(4))
        add_pads(spec, robot, grasp, normal_box, section)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self._qadr = self.model.joint("box_free").qposadr[0]
        mujoco.mj_kinematics(self.model, self.data)
        self._tool_pose = {}  # each tool frame's world pose at the zero pose
        for side in SIDES:
            tool = self.model.body(robot.tool_frames[side]).id
            pose = np.eye(4)
            pose[:3, :3] = self.data.xmat[tool].reshape(3, 3)
            pose[:3, 3] = self.data.xpos[tool]
            self._tool_pose[side] = pose
        self.grasp, self.normal_box = grasp, normal_box

    def force_n(self, side: str, depth_m: float) -> float:
        """The pad's normal force [N], the box pressed ``depth_m`` into it (the other clear)."""
        model, data = self.model, self.data
        mujoco.mj_resetData(model, data)
        pressed = squeezed_grasp(self.grasp[side], self.normal_box[side], depth_m)
        pose = self._tool_pose[side] @ np.linalg.inv(pressed)
        q = self._qadr
        data.qpos[q : q + 3] = pose[:3, 3]
        data.qpos[q + 3 : q + 7] = quat_from_matrix(pose[:3, :3])
        mujoco.mj_forward(model, data)
        read = contact_force_n(model, data)
        if side not in read:
            raise RuntimeError(f"the {side} pad does not touch the probe box at {depth_m:g} m")
        return read[side][0]

    def depth_for_m(self, side: str, force_n: float) -> float:
        """The depth [m] where the pad's static force is ``force_n`` [N] > 0 (bisection)."""
        lo, hi = 0.0, _PROBE_DEPTH_M
        while self.force_n(side, hi) < force_n:
            lo, hi = hi, 2.0 * hi
        while hi - lo > _DEPTH_TOL_M:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.force_n(side, mid) < force_n else (lo, mid)
        return 0.5 * (lo + hi)

    def stiffness_n_per_m(self, side: str, depth_m: float) -> float:
        """The contact's slope ``df/dr`` [N/m] at ``depth_m`` (a central difference)."""
        h = min(_STIFFNESS_STEP_M, 0.5 * depth_m)
        return (self.force_n(side, depth_m + h) - self.force_n(side, depth_m - h)) / (2.0 * h)

    def squeeze(self, squeeze_n: float) -> tuple[dict[str, float], dict[str, float]]:
        """Per pad, the depth [m] that squeezes with ``squeeze_n`` [N], and the slope there [N/m].

        Within the impedance's width the law is not linear in the depth, so no single
        stiffness gives the depth: it is solved for. The stiffness is the law's slope at that
        depth (what a change of the squeeze costs in depth). A set-point of 0 gives depth 0
        and the slope at the surface's first step.
        """
        depth, stiffness = {}, {}
        for side in SIDES:
            depth[side] = self.depth_for_m(side, squeeze_n) if squeeze_n > 0 else 0.0
            stiffness[side] = self.stiffness_n_per_m(side, max(depth[side], _STIFFNESS_STEP_M))
        return depth, stiffness


_PROBE_DEPTH_M = 0.0005  # where the depth search starts
_DEPTH_TOL_M = 1e-9
_STIFFNESS_STEP_M = 1e-6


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
            heavy,
            section.friction,
            max(share.values()),
            accel,
            limits.disturbance_mps2,
            section.squeeze_margin,
            twist_lever_m(grasp, box, box_waypoints),
            patch_radius_m(section.pad_size_m),
        )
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
    probe = PadProbe(robot, box, grasp, normal, section, limits.physics_dt_s)
    offset, stiffness = probe.squeeze(squeeze)
    half = {s: _pad_half_sizes(normal[s], section) for s in SIDES}
    return FrictionGrasp(
        friction=float(section.friction),
        squeeze_n=float(squeeze),
        normal_box=normal,
        pad_half_m=half,
        offset_m=offset,
        stiffness_n_per_m=stiffness,
        share=share,
        grasp={s: np.array(grasp[s], dtype=float) for s in SIDES},
        section=section,
        plan_accel_mps2=accel,
    )
