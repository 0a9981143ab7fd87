"""``load_robot``: built-in robots, or any URDF / MJCF file, as a :class:`RobotModel`.

A description may carry a sidecar TOML (``NAME.toml`` for the built-ins, ``FILE.limits.toml``
beside any other file) with what URDF cannot hold: acceleration limits, armature, groups and
tool frames. Its ``[joints]`` table takes, per joint, any of ``q_min q_max v_max a_max tau_max
armature``. Where no acceleration limit is given, ``a_max = 2 v_max`` (a joint reaches full
speed in half a second), which is written in the model's limits for the user to see and edit.
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dualarm.errors import LimitsError, ModelError
from dualarm.robot import structure, urdf_xml
from dualarm.robot.limits import JointLimits
from dualarm.robot.model import RobotModel

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

__all__ = ["BUILTIN_ROBOTS", "load_robot"]

DESCRIPTIONS = Path(__file__).resolve().parent / "descriptions"
BUILTIN_ROBOTS = ("sda10", "baxter")
DESCRIPTION_SUFFIXES = (".urdf", ".xml")
"""The file name endings of a description named by path (URDF, MJCF)."""
CARRIERS = ("planar",)
SIDECAR_JOINT_KEYS = frozenset({"q_min", "q_max", "v_max", "a_max", "tau_max", "armature"})
DEFAULT_ACCEL_PER_VEL = 2.0  # [1/s]: a_max = 2 v_max where no acceleration limit is given


def load_robot(
    name_or_path: str | Path,
    groups: Mapping[str, Sequence[str]] | None = None,
    carrier: str | None = None,
    tools: Mapping[str, str] | None = None,
) -> RobotModel:
    """Load a built-in robot ("sda10", "baxter") or a URDF / MJCF file.

    Args:
        name_or_path: a built-in name, or a path to a ``.urdf`` or MJCF ``.xml`` file.
        groups: {"left": [...], "right": [...], "torso": [...]} joint names; found from name
            prefixes (``left_``/``right_``, ``l_``/``r_``, ``arm_left_``/``arm_right_``) when
            not given. Joints in no group are locked at zero.
        carrier: None, or "planar" for x, y and yaw joints in front of the robot (eq. 2).
        tools: {"left": frame, "right": frame}; found as each arm's deepest frame when not given.

    Raises:
        ModelError: unknown name, missing or malformed file, no left/right arm found.
        LimitsError: limits in the description are inverted, non-positive or NaN.

    """
    if carrier is not None and carrier not in CARRIERS:
        raise ModelError(f"unknown carrier {carrier!r}; valid: None, {', '.join(CARRIERS)}")
    sidecar: dict[str, Any] = {}
    text = str(name_or_path)
    if text in BUILTIN_ROBOTS:
        sidecar_path = DESCRIPTIONS / f"{text}.toml"
        sidecar = _read_toml(sidecar_path)
        path = _builtin_description(str(sidecar["urdf"]))
        name = text
    else:
        path = Path(name_or_path)
        if path.suffix.lower() not in DESCRIPTION_SUFFIXES:
            raise ModelError(
                f"unknown robot {text!r}; valid built-in names: {', '.join(BUILTIN_ROBOTS)}, "
                "or a path to a .urdf or MJCF .xml file"
            )
        if not path.is_file():
            raise ModelError(f"robot description file not found: {path}")
        side = path.with_name(path.stem + ".limits.toml")
        sidecar = _read_toml(side) if side.is_file() else {}
        name = path.stem
    groups = groups if groups is not None else sidecar.get("groups")
    tools = tools if tools is not None else sidecar.get("tools")
    raw = path.read_text()
    if raw.lstrip().startswith("<?xml"):
        raw_body = raw.split("?>", 1)[1]
    else:
        raw_body = raw
    mjcf = "<mujoco" in raw_body.split(">", 1)[0]
    parse = _parse_mjcf if mjcf else _parse_urdf
    return _assemble(parse(name, path, raw, groups, carrier), tools, sidecar)


def _builtin_description(ref: str) -> Path:
    """Resolve a sidecar's ``urdf`` entry: a file beside it or ``example-robot-data:PATH``."""
    if not ref.startswith("example-robot-data:"):
        return DESCRIPTIONS / ref
    rel = ref.split(":", 1)[1]
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError as exc:
        raise ModelError(
            "this robot's description comes from the example-robot-data package, which is not "
            "installed: pip install example-robot-data"
        ) from exc
    for entry in files:
        if str(entry).endswith(rel):
            return Path(str(entry.locate()))
    raise ModelError(f"example-robot-data has no file ending in {rel!r}")


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{path}: malformed TOML ({exc})") from exc


def _resolve_groups(
    movable: Sequence[str], groups: Mapping[str, Sequence[str]] | None
) -> dict[str, list[str]]:
    if groups is None:
        found = structure.find_groups(movable)
    else:
        unknown_keys = sorted(set(groups) - {"left", "right", "torso"})
        if unknown_keys:
            raise ModelError(f"unknown group(s) {unknown_keys}; valid: left, right, torso")
        found = {k: list(groups.get(k, [])) for k in ("left", "right", "torso")}
        for key in ("left", "right"):
            if not found[key]:
                raise ModelError(f"groups[{key!r}] must name at least one joint")
    for key, names in found.items():
        for joint in names:
            if joint not in movable:
                raise ModelError(
                    f"groups[{key!r}] names {joint!r}, which is not a movable joint; "
                    f"movable joints: {', '.join(movable)}"
                )
    return found


def _controlled(found: Mapping[str, Sequence[str]]) -> set[str]:
    """The joints the robot model keeps: the arms' and the torso's (the rest are locked)."""
    return set(found["left"]) | set(found["right"]) | set(found["torso"])


def _parse_urdf(
    name: str,
    path: Path,
    raw: str,
    groups: Mapping[str, Sequence[str]] | None,
    carrier: str | None,
) -> _Parsed:
    """The URDF description ``raw`` read into a Pinocchio model of the controlled joints."""
    root = urdf_xml.parse_urdf(raw, str(path))
    movable = [str(j.get("name")) for j in urdf_xml.joint_elements(root)]
    found = _resolve_groups(movable, groups)
    keep = _controlled(found)
    locked = urdf_xml.lock_joints(root, keep)
    joint_extra: dict[str, dict[str, float]] = {}
    if carrier == "planar":
        spec = urdf_xml.CarrierSpec()
        urdf_xml.add_planar_carrier(root, spec)
        found["carrier"] = list(urdf_xml.CARRIER_JOINTS)
        for axis in ("carrier_x", "carrier_y"):
            joint_extra[axis] = {"a_max": spec.a_max_xy, "armature": spec.armature_xy}
        joint_extra["carrier_yaw"] = {"a_max": spec.a_max_yaw, "armature": spec.armature_yaw}
    description = urdf_xml.to_string(root)
    try:
        model = pin.buildModelFromXML(description)
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"{path}: Pinocchio cannot build the model ({exc})") from exc
    for jid in range(1, model.njoints):
        if model.joints[jid].nq != 1 or model.joints[jid].nv != 1:
            raise ModelError(
                f"{path}: joint {model.names[jid]!r} has {model.joints[jid].nq} position "
                "coordinates; only 1-DoF revolute and prismatic joints are supported"
            )
    return _Parsed(name, path, "urdf", description, model, found, locked, carrier, joint_extra)


def _parse_mjcf(
    name: str,
    path: Path,
    raw: str,
    groups: Mapping[str, Sequence[str]] | None,
    carrier: str | None,
) -> _Parsed:
    """The MJCF description ``raw`` read into a Pinocchio model of the controlled joints."""
    if carrier is not None:
        raise ModelError(
            f"carrier={carrier!r} is supported for URDF descriptions only; {path} is MJCF"
        )
    try:
        full = pin.buildModelFromMJCF(str(path))
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"{path}: Pinocchio cannot read this MJCF ({exc})") from exc
    movable = [str(n) for n in full.names[1:]]
    found = _resolve_groups(movable, groups)
    keep = _controlled(found)
    locked = [n for n in movable if n not in keep]
    ids = [full.getJointId(n) for n in locked]
    model = pin.buildReducedModel(full, ids, pin.neutral(full)) if ids else full
    return _Parsed(name, path, "mjcf", raw, model, found, locked)


@dataclass(frozen=True, eq=False)
class _Parsed:
    """What a loader read from a description, before limits, tool frames and poses.

    Attributes:
        name: robot name.
        path: the description file.
        source_format: "urdf" or "mjcf".
        description: the processed description text.
        model: the Pinocchio model of the controlled joints.
        found: group name -> joint names ("left", "right", "torso"[, "carrier"]).
        locked: names of the joints locked at zero.
        carrier: None or "planar".
        joint_extra: per-joint sidecar entries the loader adds (the carrier's a_max, armature).
    """

    name: str
    path: Path
    source_format: str
    description: str
    model: Any
    found: Mapping[str, Sequence[str]]
    locked: Sequence[str]
    carrier: str | None = None
    joint_extra: Mapping[str, Mapping[str, float]] = field(default_factory=dict)


def _per_joint_entries(
    sidecar: Mapping[str, Any],
    joint_extra: Mapping[str, Mapping[str, float]],
    joint_names: tuple[str, ...],
) -> dict[str, Any]:
    """The sidecar's ``[joints]`` table, checked against the joints, with the loader's extras."""
    per_joint = dict(sidecar.get("joints", {}))
    for joint, entry in per_joint.items():
        if joint not in joint_names:
            raise ModelError(
                f"sidecar [joints] names {joint!r}, which is not a controlled joint; "
                f"valid: {', '.join(joint_names)}"
            )
        unknown = sorted(set(entry) - SIDECAR_JOINT_KEYS)
        if unknown:
            raise ModelError(
                f"sidecar [joints.{joint}] has unknown key(s) {unknown}; "
                f"valid: {', '.join(sorted(SIDECAR_JOINT_KEYS))}"
            )
    for joint, entry in joint_extra.items():
        per_joint.setdefault(joint, {}).update(entry)
    return per_joint


def _limits_and_armature(
    parsed: _Parsed, per_joint: Mapping[str, Any], joint_names: tuple[str, ...]
) -> tuple[JointLimits, NDArray[np.float64]]:
    """Joint limits (description, overridden by the sidecar; default ``a_max``) and armature."""
    model, path = parsed.model, parsed.path
    index = {n: i for i, n in enumerate(joint_names)}
    nv = len(joint_names)
    arrays = {
        "q_min": np.array(model.lowerPositionLimit, dtype=float),
        "q_max": np.array(model.upperPositionLimit, dtype=float),
        "v_max": np.array(model.velocityLimit, dtype=float),
        "tau_max": np.array(model.effortLimit, dtype=float),
    }
    a_max = np.full(nv, np.nan)
    armature = np.zeros(nv)
    for joint, entry in per_joint.items():
        i = index[joint]
        for key in ("q_min", "q_max", "v_max", "tau_max"):
            if key in entry:
                arrays[key][i] = float(entry[key])
        if "a_max" in entry:
            a_max[i] = float(entry["a_max"])
        armature[i] = float(entry.get("armature", 0.0))
    for key in ("q_min", "q_max", "v_max", "tau_max"):
        if arrays[key].shape[0] != nv:
            raise LimitsError(f"{path}: {key} has {arrays[key].shape[0]} entries for {nv} joints")
    big = np.abs(arrays["v_max"]) > 1e6
    if np.any(big):
        i = int(np.flatnonzero(big)[0])
        raise LimitsError(
            f"{path}: joint {joint_names[i]!r} has no velocity limit; give v_max in the "
            f"description or in {path.stem}.limits.toml"
        )
    missing = np.isnan(a_max)
    a_max[missing] = DEFAULT_ACCEL_PER_VEL * arrays["v_max"][missing]
    return JointLimits(a_max=a_max, names=joint_names, **arrays), armature


def _tool_frames(parsed: _Parsed, tools: Mapping[str, str] | None) -> dict[str, str]:
    """The left and right tool frames: as given (checked), or each arm's deepest frame."""
    model, found = parsed.model, parsed.found
    if tools is None:
        return {
            "left": structure.find_tool_frame(model, found["left"][-1]),
            "right": structure.find_tool_frame(model, found["right"][-1]),
        }
    tool_frames = {"left": str(tools["left"]), "right": str(tools["right"])}
    for side, frame in tool_frames.items():
        if not model.existFrame(frame):
            raise ModelError(f"tools[{side!r}] = {frame!r} is not a frame of {parsed.path.name}")
    return tool_frames


def _sidecar_poses(
    sidecar: Mapping[str, Any], nv: int, n_carrier: int
) -> dict[str, NDArray[np.float64]]:
    """The sidecar's named poses of the robot's joints, padded with zeros for the carrier."""
    poses = {}
    for pose_name, values in dict(sidecar.get("poses", {})).items():
        pose = np.asarray(values, dtype=float)
        n_robot = nv - n_carrier
        if pose.shape != (n_robot,):
            raise ModelError(
                f"sidecar pose {pose_name!r} has {pose.size} values; expected {n_robot}"
            )
        poses[pose_name] = np.concatenate([np.zeros(nv - n_robot), pose])
    return poses


def _assemble(
    parsed: _Parsed, tools: Mapping[str, str] | None, sidecar: Mapping[str, Any]
) -> RobotModel:
    model, found = parsed.model, parsed.found
    joint_names = tuple(str(n) for n in model.names[1:])
    index = {n: i for i, n in enumerate(joint_names)}
    group_idx = {k: tuple(sorted(index[n] for n in v)) for k, v in found.items()}
    if "carrier" not in group_idx:
        group_idx.setdefault("torso", ())
    pairs = structure.pair_joints(
        [index[n] for n in found["left"]], [index[n] for n in found["right"]]
    )
    per_joint = _per_joint_entries(sidecar, parsed.joint_extra, joint_names)
    limits, armature = _limits_and_armature(parsed, per_joint, joint_names)
    tool_frames = _tool_frames(parsed, tools)
    mirror = structure.mirror_signs(model, pairs, (tool_frames["left"], tool_frames["right"]))
    poses = _sidecar_poses(sidecar, len(joint_names), len(found.get("carrier", ())))
    return RobotModel(
        name=parsed.name,
        description_path=parsed.path,
        source_format=parsed.source_format,
        description=parsed.description,
        joint_names=joint_names,
        groups=group_idx,
        pairs=pairs,
        mirror=mirror,
        limits=limits,
        armature=armature,
        tool_frames=tool_frames,
        locked_joints=tuple(parsed.locked),
        carrier=parsed.carrier,
        poses=poses,
    )
