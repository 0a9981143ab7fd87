"""``load_robot``: built-in robots, or any URDF / MJCF file, as a :class:`RobotModel`.

The two arms, the torso and the tool frames are found from the kinematic tree
(:mod:`dualarm.robot.tree`) unless ``groups`` are given; every other joint is locked at q = 0.
A description may carry a sidecar TOML (``NAME.toml`` for the built-ins, ``FILE.limits.toml``
beside any other file) with what URDF cannot hold: acceleration limits, armature, groups, tool
frames and poses. A path to a shipped description (the same resolved file as a built-in's, e.g.
``robot/descriptions/sda10.urdf``) loads as that built-in: its ``NAME.toml`` with everything it
holds, and a decision that says so. The sidecar's ``[joints]`` table takes, per joint, any of
``q_min q_max v_max a_max tau_max armature``. ``tau_max`` and ``v_max`` come from the URDF's
effort and velocity; where no acceleration limit is given, it is estimated from ``tau_max`` and
the mass matrix at the reference pose (:mod:`dualarm.robot.accel_estimate`), and a warning says
so. Where each limit came from is kept in ``RobotModel.limit_sources``.
"""

from __future__ import annotations

import importlib.metadata
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dualarm.errors import LimitsError, ModelError
from dualarm.robot import structure, tree, urdf_xml
from dualarm.robot.accel_estimate import DEFAULT_SAFETY_FACTOR, estimate_a_max
from dualarm.robot.limits import JointLimits
from dualarm.robot.model import RobotModel, mjcf_lock_configuration

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

__all__ = [
    "BUILTIN_ROBOTS",
    "ReadDescription",
    "assemble",
    "load_robot",
    "read_description",
    "shipped_builtin",
]

DESCRIPTIONS = Path(__file__).resolve().parent / "descriptions"
BUILTIN_ROBOTS = ("sda10", "baxter", "talos", "tiago_pro")
DESCRIPTION_SUFFIXES = (".urdf", ".xml")
"""The file name endings of a description named by path (URDF, MJCF)."""
CARRIERS = ("planar",)
SIDECAR_JOINT_KEYS = frozenset({"q_min", "q_max", "v_max", "a_max", "tau_max", "armature"})
LIMIT_FIELDS = ("q_min", "q_max", "v_max", "a_max", "tau_max")


def load_robot(
    name_or_path: str | Path,
    groups: Mapping[str, Sequence[str]] | None = None,
    carrier: str | None = None,
    tools: Sequence[str] | Mapping[str, str] | None = None,
    base: str | None = None,
) -> RobotModel:
    """Load a built-in robot (:data:`BUILTIN_ROBOTS`) or a URDF / MJCF file.

    Args:
        name_or_path: a built-in name, or a path to a ``.urdf`` or MJCF ``.xml`` file. A path
            to a shipped description (:func:`shipped_builtin`) loads as its built-in name.
        groups: {"left": [...], "right": [...], "torso": [...]} joint names. When not given
            (here or in the sidecar), they are found from the kinematic tree: each arm is the
            chain from the branch body to its tool frame, the torso the joints from the root to
            the branch body. Joints in no group are locked at q = 0.
        carrier: None, or "planar" for x, y and yaw joints in front of the robot (eq. 2).
        tools: (left frame, right frame), or {"left": ..., "right": ...}; found from link names
            when not given.
        base: a body held fixed (every joint from the root to it is locked), or None for the
            description's root. Only when the groups are found from the tree.

    Raises:
        ModelError: unknown name, missing or malformed file, no two arms found (naming the
            links and joints seen), a named tool frame or base body that does not exist.
        LimitsError: limits in the description are inverted, non-positive or NaN, or no
            acceleration limit can be estimated.

    """
    read = read_description(name_or_path, groups, carrier, tools, base)
    return _assemble(read.parsed, read.sidecar, read.sidecar_path)


@dataclass(frozen=True, eq=False)
class ReadDescription:
    """A description read and its structure found, before the limits are assembled.

    Attributes:
        parsed: the structure (groups, tool frames, locked joints and why) and the Pinocchio
            model of the controlled joints.
        sidecar: the sidecar's contents ({} without one).
        sidecar_path: the sidecar file, or None.
    """

    parsed: _Parsed
    sidecar: Mapping[str, Any]
    sidecar_path: Path | None


def read_description(
    name_or_path: str | Path,
    groups: Mapping[str, Sequence[str]] | None = None,
    carrier: str | None = None,
    tools: Sequence[str] | Mapping[str, str] | None = None,
    base: str | None = None,
) -> ReadDescription:
    """The first half of :func:`load_robot`: the file, its sidecar and its structure."""
    if carrier is not None and carrier not in CARRIERS:
        raise ModelError(f"unknown carrier {carrier!r}; valid: None, {', '.join(CARRIERS)}")
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise ModelError(
            f"name_or_path must be a built-in robot name ({', '.join(BUILTIN_ROBOTS)}) or a path "
            f"(str or pathlib.Path) to a .urdf or MJCF .xml file, got {name_or_path!r} "
            f"({type(name_or_path).__name__})"
        )
    sidecar: dict[str, Any] = {}
    sidecar_path: Path | None = None
    text = str(name_or_path)
    shipped = text if text in BUILTIN_ROBOTS else shipped_builtin(name_or_path)
    if shipped is not None:
        sidecar_path = DESCRIPTIONS / f"{shipped}.toml"
        sidecar = _read_toml(sidecar_path)
        path = _builtin_description(str(sidecar["urdf"]))
        name = shipped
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
        if side.is_file():
            sidecar, sidecar_path = _read_toml(side), side
        name = path.stem
    request = _Request(
        groups=groups if groups is not None else sidecar.get("groups"),
        groups_origin="given" if groups is not None else "sidecar",
        tools=_tool_pair(tools if tools is not None else sidecar.get("tools")),
        tools_origin="given" if tools is not None else "sidecar",
        base=base,
        carrier=carrier,
    )
    raw = path.read_text()
    if raw.lstrip().startswith("<?xml"):
        raw_body = raw.split("?>", 1)[1]
    else:
        raw_body = raw
    mjcf = "<mujoco" in raw_body.split(">", 1)[0]
    parse = _parse_mjcf if mjcf else _parse_urdf
    parsed = parse(name, path, raw, request)
    if shipped is not None and text != shipped:
        note = (
            f"{text} is the shipped {shipped} description: its limits from {shipped}.toml "
            f"(its groups, tools and poses too), as load_robot({shipped!r})"
        )
        parsed = replace(parsed, decisions=(note, *parsed.decisions))
    return ReadDescription(parsed, sidecar, sidecar_path)


def shipped_builtin(path: str | os.PathLike[str]) -> str | None:
    """The built-in robot whose description ``path`` is (the same resolved file), or None.

    A copy of a shipped description elsewhere is not one: it is a user's file, read with its
    own sidecar (``FILE.limits.toml``) if it has one.
    """
    candidate = Path(path)
    if candidate.suffix.lower() not in DESCRIPTION_SUFFIXES or not candidate.is_file():
        return None
    resolved = candidate.resolve()
    for name in BUILTIN_ROBOTS:
        try:
            ref = str(_read_toml(DESCRIPTIONS / f"{name}.toml")["urdf"])
        except (ModelError, OSError, KeyError):
            continue
        if Path(ref.split(":", 1)[-1]).name != resolved.name:
            continue  # not this robot's file (and no package lookup for it)
        try:
            description = _builtin_description(ref)
        except ModelError:
            continue  # example-robot-data not installed: no file of it can be given
        if description.resolve() == resolved:
            return name
    return None


@dataclass(frozen=True)
class _Request:
    """What the caller (or the sidecar) asked of the loader."""

    groups: Mapping[str, Sequence[str]] | None
    groups_origin: str
    tools: tuple[str, str] | None
    tools_origin: str
    base: str | None
    carrier: str | None


def _tool_pair(tools: Sequence[str] | Mapping[str, str] | None) -> tuple[str, str] | None:
    """``tools`` as (left, right): from a pair, or from {"left": ..., "right": ...}."""
    if tools is None:
        return None
    if isinstance(tools, Mapping):
        keys = set(tools)
        if keys != {"left", "right"}:
            raise ModelError(f"tools must name 'left' and 'right' frames, got keys {sorted(keys)}")
        return str(tools["left"]), str(tools["right"])
    if isinstance(tools, str) or len(tools) != 2:
        raise ModelError(f"tools must be two frame names (left, right), got {tools!r}")
    return str(tools[0]), str(tools[1])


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
    movable: Sequence[str], groups: Mapping[str, Sequence[str]]
) -> dict[str, list[str]]:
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


@dataclass(frozen=True)
class _Structure:
    """Groups, tool frames and lock reasons, before the model is reduced."""

    found: dict[str, list[str]]
    tools: tuple[str, str] | None
    reasons: dict[str, str]
    decisions: list[str]


def _structure(
    full: pin.Model,
    movable: Sequence[str],
    mimic: Sequence[str],
    request: _Request,
    massless: Sequence[str] = (),
) -> _Structure:
    """The groups and tool frames: as given, or from the kinematic tree of ``full``."""
    if request.groups is not None:
        if request.base is not None:
            raise ModelError(
                f"base={request.base!r} applies only when the groups are found from the tree; "
                "with groups given, leave the joints to lock out of them"
            )
        found = _resolve_groups(movable, request.groups)
        keep = _controlled(found)
        decisions = [
            f"groups {request.groups_origin} ({request.groups_origin} groups win over "
            "the tree analysis)"
        ]
        if request.tools is not None:
            decisions.append(
                f"tool frames {request.tools_origin}: left {request.tools[0]!r}, "
                f"right {request.tools[1]!r}"
            )
        reasons = {
            n: "mimic joint (follows another joint)" if n in mimic else "in no group"
            for n in movable
            if n not in keep
        }
        return _Structure(found, request.tools, reasons, decisions)
    arms = tree.find_arms(
        full, mimic=mimic, tools=request.tools, base=request.base, massless=massless
    )
    found = {"left": list(arms.left), "right": list(arms.right), "torso": list(arms.torso)}
    decisions = ["groups found from the kinematic tree", *arms.decisions]
    if request.tools is not None:
        decisions[1] = (
            f"tool frames {request.tools_origin}: left {request.tools[0]!r}, "
            f"right {request.tools[1]!r}"
        )
    tools = (arms.tools["left"], arms.tools["right"])
    return _Structure(found, tools, dict(arms.locked), decisions)


def _parse_urdf(name: str, path: Path, raw: str, request: _Request) -> _Parsed:
    """The URDF description ``raw`` read into a Pinocchio model of the controlled joints."""
    root = urdf_xml.parse_urdf(raw, str(path))
    mimic = urdf_xml.mimic_joints(root)
    floating = urdf_xml.fix_floating_joints(root)
    movable = [str(j.get("name")) for j in urdf_xml.joint_elements(root)]
    no_limit = urdf_xml.continuous_without_limit(root)
    try:
        full = pin.buildModelFromXML(urdf_xml.to_string(urdf_xml.without_mimic(root)))
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"{path}: Pinocchio cannot build the model ({exc})") from exc
    massless = urdf_xml.massless_links(root)
    found_structure = _structure(full, movable, mimic, request, massless)
    found, reasons = found_structure.found, found_structure.reasons
    decisions = list(found_structure.decisions)
    for joint, child in floating.items():
        decisions.append(
            f"floating base: joint {joint!r} fixed, link {child!r} held at the origin of its parent"
        )
    if mimic:
        decisions.append(
            f"{len(mimic)} mimic joint(s) locked (Pinocchio and MuJoCo are built "
            "without mimic coupling)"
        )
    keep = _controlled(found)
    locked = urdf_xml.lock_joints(root, keep)
    joint_extra: dict[str, dict[str, float]] = {}
    if request.carrier == "planar":
        spec = urdf_xml.CarrierSpec()
        urdf_xml.add_planar_carrier(root, spec)
        found["carrier"] = list(urdf_xml.CARRIER_JOINTS)
        for axis in ("carrier_x", "carrier_y"):
            joint_extra[axis] = {"a_max": spec.a_max_xy, "armature": spec.armature_xy}
        joint_extra["carrier_yaw"] = {"a_max": spec.a_max_yaw, "armature": spec.armature_yaw}
        decisions.append("planar carrier (x, y, yaw) added between the world and the root")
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
    return _Parsed(
        name=name,
        path=path,
        source_format="urdf",
        description=description,
        model=model,
        found=found,
        locked=locked,
        lock_reasons={n: reasons.get(n, "in no group") for n in locked},
        tools=found_structure.tools,
        decisions=tuple(decisions),
        default_limits=tuple(n for n in no_limit if n in keep),
        carrier=request.carrier,
        joint_extra=joint_extra,
    )


def _parse_mjcf(name: str, path: Path, raw: str, request: _Request) -> _Parsed:
    """The MJCF description ``raw`` read into a Pinocchio model of the controlled joints."""
    if request.carrier is not None:
        raise ModelError(
            f"carrier={request.carrier!r} is supported for URDF descriptions only; {path} is MJCF"
        )
    try:
        full = pin.buildModelFromMJCF(str(path))
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"{path}: Pinocchio cannot read this MJCF ({exc})") from exc
    names = [str(n) for n in full.names[1:]]
    floating = [n for n in names if full.joints[full.getJointId(n)].nq != 1]
    movable = [n for n in names if n not in floating]
    found_structure = _structure(full, movable, (), request)
    found = found_structure.found
    found["torso"] = [j for j in found["torso"] if j not in floating]
    keep = _controlled(found)
    reasons = dict(found_structure.reasons)
    decisions = list(found_structure.decisions)
    for joint in floating:
        reasons[joint] = "floating base (a free or ball joint), fixed at the file's pose"
        decisions.append(f"floating base: joint {joint!r} fixed at the pose the file gives")
    locked = [n for n in names if n not in keep]
    ids = [full.getJointId(n) for n in locked]
    held = mjcf_lock_configuration(full)
    model = pin.buildReducedModel(full, ids, held) if ids else full
    return _Parsed(
        name=name,
        path=path,
        source_format="mjcf",
        description=raw,
        model=model,
        found=found,
        locked=locked,
        lock_reasons={n: reasons.get(n, "in no group") for n in locked},
        tools=found_structure.tools,
        decisions=tuple(decisions),
    )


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
        lock_reasons: locked joint name -> why.
        tools: (left, right) tool frames, or None to take each arm's deepest frame.
        decisions: sentences explaining the structure found.
        default_limits: kept continuous joints that had no <limit> (given defaults).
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
    lock_reasons: Mapping[str, str] = field(default_factory=dict)
    tools: tuple[str, str] | None = None
    decisions: tuple[str, ...] = ()
    default_limits: tuple[str, ...] = ()
    carrier: str | None = None
    joint_extra: Mapping[str, Mapping[str, float]] = field(default_factory=dict)


def _per_joint_entries(
    sidecar: Mapping[str, Any],
    joint_names: tuple[str, ...],
) -> dict[str, Any]:
    """The sidecar's ``[joints]`` table, checked against the joints."""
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
    return per_joint


@dataclass(frozen=True, eq=False)
class _Limits:
    limits: JointLimits
    armature: NDArray[np.float64]
    sources: dict[str, tuple[str, ...]]
    warnings: list[str]
    notes: list[str]


def _limits_and_armature(
    parsed: _Parsed,
    sidecar: Mapping[str, Any],
    joint_names: tuple[str, ...],
    reference_pose: NDArray[np.float64],
    reference_name: str,
) -> _Limits:
    """Joint limits (description, then sidecar, then the a_max estimate), armature, sources."""
    model, path = parsed.model, parsed.path
    per_joint = _per_joint_entries(sidecar, joint_names)
    index = {n: i for i, n in enumerate(joint_names)}
    nv = len(joint_names)
    fmt = parsed.source_format
    arrays = {
        "q_min": np.array(model.lowerPositionLimit, dtype=float),
        "q_max": np.array(model.upperPositionLimit, dtype=float),
        "v_max": np.array(model.velocityLimit, dtype=float),
        "tau_max": np.array(model.effortLimit, dtype=float),
        "a_max": np.full(nv, np.nan),
    }
    sources = {key: [fmt] * nv for key in LIMIT_FIELDS}
    sources["a_max"] = ["estimate"] * nv
    for joint in parsed.default_limits:
        for key in ("v_max", "tau_max"):
            sources[key][index[joint]] = "default"
    armature = np.zeros(nv)
    for joint, entry in per_joint.items():
        i = index[joint]
        for key in LIMIT_FIELDS:
            if key in entry:
                arrays[key][i] = float(entry[key])
                sources[key][i] = "sidecar"
        armature[i] = float(entry.get("armature", 0.0))
    for joint, entry in parsed.joint_extra.items():
        i = index[joint]
        for key in LIMIT_FIELDS:
            sources[key][i] = "carrier"
        arrays["a_max"][i] = float(entry["a_max"])
        armature[i] = float(entry["armature"])
    for key in ("q_min", "q_max", "v_max", "tau_max"):
        if arrays[key].shape[0] != nv:
            raise LimitsError(f"{path}: {key} has {arrays[key].shape[0]} entries for {nv} joints")
    _check_description_limits(arrays, sources, joint_names, path, fmt)
    warnings = [
        f"joint {n!r} is continuous with no <limit>: v_max and tau_max are defaults"
        for n in parsed.default_limits
    ]
    notes: list[str] = []
    estimated = np.isnan(arrays["a_max"])
    if estimated.any():
        arrays["a_max"] = _estimate(parsed, arrays, armature, joint_names, reference_pose)
        names = [joint_names[i] for i in np.flatnonzero(estimated)]
        warnings.append(
            f"a_max estimated for {len(names)} joint(s) ({', '.join(names)}) from tau_max and "
            f"M(q) at the {reference_name} pose (safety factor {DEFAULT_SAFETY_FACTOR:g}); "
            f"give a_max in {_sidecar_name(path)} if the data sheet has it"
        )
        notes.append(
            f"a_max estimated at the {reference_name} pose: sum_j |M_ij| a_max_j <= "
            f"{DEFAULT_SAFETY_FACTOR:g} (tau_max_i - |g_i|) for every joint i"
        )
    limits = JointLimits(names=joint_names, **arrays)
    return _Limits(limits, armature, {k: tuple(v) for k, v in sources.items()}, warnings, notes)


def _check_description_limits(
    arrays: Mapping[str, NDArray[np.float64]],
    sources: Mapping[str, Sequence[str]],
    joint_names: tuple[str, ...],
    path: Path,
    fmt: str,
) -> None:
    """A velocity limit must exist, and effort and velocity from the description be > 0."""
    big = np.abs(arrays["v_max"]) > 1e6
    if np.any(big):
        i = int(np.flatnonzero(big)[0])
        raise LimitsError(
            f"{path}: joint {joint_names[i]!r} has no velocity limit; give v_max in the "
            f"description or in {path.stem}.limits.toml"
        )
    for key, attribute in (("tau_max", "effort"), ("v_max", "velocity")):
        bad = [
            i for i in range(len(joint_names)) if arrays[key][i] <= 0.0 and sources[key][i] == fmt
        ]
        if bad:
            i = bad[0]
            raise LimitsError(
                f"{path}: joint {joint_names[i]!r} has {attribute} {arrays[key][i]:g} in the "
                f"description, so {key} must be > 0; give {key} for it in "
                f"{path.stem}.limits.toml"
            )


def _estimate(
    parsed: _Parsed,
    arrays: Mapping[str, NDArray[np.float64]],
    armature: NDArray[np.float64],
    joint_names: tuple[str, ...],
    reference_pose: NDArray[np.float64],
) -> NDArray[np.float64]:
    """``a_max`` with its NaN entries estimated at ``reference_pose`` (accel_estimate rule)."""
    # validate q, v and tau (a_max stand-in 1) before they enter the estimate
    JointLimits(
        arrays["q_min"],
        arrays["q_max"],
        arrays["v_max"],
        np.ones(len(joint_names)),
        arrays["tau_max"],
        joint_names,
    )
    model = parsed.model.copy()
    model.armature = armature.copy()
    data = model.createData()
    mass = np.array(pin.crba(model, data, reference_pose))
    mass = np.triu(mass) + np.triu(mass, 1).T
    gravity = np.array(pin.computeGeneralizedGravity(model, data, reference_pose))
    return estimate_a_max(
        mass,
        gravity,
        arrays["tau_max"],
        arrays["a_max"],
        joint_names,
        where=_sidecar_name(parsed.path),
    )


def _sidecar_name(path: Path) -> str:
    """The sidecar a user would write for ``path``."""
    return (
        f"{path.stem}.limits.toml" if path.parent != DESCRIPTIONS else f"the sidecar of {path.stem}"
    )


def _tool_frames(parsed: _Parsed) -> dict[str, str]:
    """The left and right tool frames: as found or given (checked), or each arm's deepest."""
    model, found = parsed.model, parsed.found
    if parsed.tools is None:
        return {
            "left": structure.find_tool_frame(model, found["left"][-1]),
            "right": structure.find_tool_frame(model, found["right"][-1]),
        }
    tool_frames = {"left": parsed.tools[0], "right": parsed.tools[1]}
    for side, frame in tool_frames.items():
        if not model.existFrame(frame):
            raise ModelError(
                f"tools[{side!r}] = {frame!r} is not a frame of {parsed.path.name}; "
                + tree.valid_links(frame, tree.link_names(model))
            )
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


def _inertia_warnings(model: pin.Model) -> list[str]:
    """A warning per controlled joint whose moving body has no mass."""
    return [
        f"joint {model.names[j]!r} moves a body with no inertia (mass 0 in the description)"
        for j in range(1, model.njoints)
        if model.inertias[j].mass <= 0.0
    ]


def _joint_kinds(model: pin.Model) -> tuple[str, ...]:
    """Per controlled joint, "revolute" or "prismatic" (its units: rad or m)."""
    kinds = []
    for j in range(1, model.njoints):
        short = model.joints[j].shortname()
        kinds.append(
            "prismatic" if "Prismatic" in short or short.startswith("JointModelP") else "revolute"
        )
    return tuple(kinds)


def assemble(read: ReadDescription) -> RobotModel:
    """The second half of :func:`load_robot`: limits, tool frames and poses."""
    return _assemble(read.parsed, read.sidecar, read.sidecar_path)


def _assemble(parsed: _Parsed, sidecar: Mapping[str, Any], sidecar_path: Path | None) -> RobotModel:
    model, found = parsed.model, parsed.found
    joint_names = tuple(str(n) for n in model.names[1:])
    index = {n: i for i, n in enumerate(joint_names)}
    group_idx = {k: tuple(sorted(index[n] for n in v)) for k, v in found.items()}
    if "carrier" not in group_idx:
        group_idx.setdefault("torso", ())
    pairs = structure.pair_joints(
        [index[n] for n in found["left"]], [index[n] for n in found["right"]]
    )
    poses = _sidecar_poses(sidecar, len(joint_names), len(found.get("carrier", ())))
    reference_name = "ready" if "ready" in poses else "home (q = 0)"
    reference = poses.get("ready", np.zeros(len(joint_names)))
    lim = _limits_and_armature(parsed, sidecar, joint_names, reference, reference_name)
    tool_frames = _tool_frames(parsed)
    mirror = structure.mirror_signs(model, pairs, (tool_frames["left"], tool_frames["right"]))
    decisions = list(parsed.decisions)
    if parsed.tools is None:
        decisions.append(
            f"tool frames: the deepest frames on the last arm joints, {tool_frames['left']!r} "
            f"and {tool_frames['right']!r}"
        )
    if sidecar_path is not None:
        decisions.append(f"sidecar {sidecar_path.name} read")
    decisions.extend(lim.notes)
    return RobotModel(
        name=parsed.name,
        description_path=parsed.path,
        source_format=parsed.source_format,
        description=parsed.description,
        joint_names=joint_names,
        groups=group_idx,
        pairs=pairs,
        mirror=mirror,
        limits=lim.limits,
        armature=lim.armature,
        tool_frames=tool_frames,
        locked_joints=tuple(parsed.locked),
        carrier=parsed.carrier,
        poses=poses,
        joint_kinds=_joint_kinds(model),
        limit_sources=lim.sources,
        lock_reasons=dict(parsed.lock_reasons),
        decisions=tuple(decisions),
        warnings=tuple(lim.warnings + _inertia_warnings(model)),
        payload_kg=_payload(sidecar, sidecar_path),
    )


def _payload(sidecar: Mapping[str, Any], sidecar_path: Path | None) -> float | None:
    """The sidecar's rated payload per arm [kg], checked, or None."""
    value = sidecar.get("payload_kg")
    if value is None:
        return None
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not ok or not np.isfinite(value) or value <= 0:
        where = sidecar_path.name if sidecar_path is not None else "sidecar"
        raise ModelError(f"{where}: payload_kg must be a number > 0 [kg per arm], got {value!r}")
    return float(value)
