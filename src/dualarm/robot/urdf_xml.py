"""Rewrites of a URDF document that both the Pinocchio model and the MuJoCo plant build from.

Every rewrite keeps the two libraries in step: locking a joint turns it into a URDF ``fixed``
joint (the pose at q = 0, which is what Pinocchio's neutral configuration and MuJoCo's default
pose both mean), the planar carrier is added as real links and joints, and mesh geometry that
MuJoCo cannot read is dropped for the plant only (it never carries inertia).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

from dualarm.errors import ModelError

__all__ = [
    "CARRIER_JOINTS",
    "CarrierSpec",
    "add_planar_carrier",
    "continuous_without_limit",
    "fix_floating_joints",
    "for_mujoco",
    "joint_elements",
    "lock_joints",
    "massless_links",
    "mimic_joints",
    "parse_urdf",
    "root_link",
    "to_string",
    "without_mimic",
]

MOVABLE = ("revolute", "prismatic", "continuous")
FLOATING = ("floating", "planar")
CARRIER_JOINTS = ("carrier_x", "carrier_y", "carrier_yaw")


@dataclass(frozen=True)
class CarrierSpec:
    """The planar carrier of the paper's eq. 2: prismatic x, prismatic y, revolute yaw.

    Attributes:
        xy_range_m: travel of each prismatic axis, +-[m].
        v_max_xy: [m/s]; a_max_xy: [m/s^2]; force_max_n: [N].
        v_max_yaw: [rad/s]; a_max_yaw: [rad/s^2]; torque_max_nm: [N m].
        platform_mass_kg: mass of the carrier platform that moves with the yaw joint [kg].

    """

    xy_range_m: float = 5.0
    v_max_xy: float = 1.0
    a_max_xy: float = 1.0
    force_max_n: float = 3000.0
    v_max_yaw: float = 1.0
    a_max_yaw: float = 1.0
    torque_max_nm: float = 2000.0
    platform_mass_kg: float = 80.0
    armature_xy: float = 5.0
    armature_yaw: float = 5.0


def parse_urdf(text: str, source: str) -> ET.Element:
    """Parse URDF text, raising ``ModelError`` naming ``source`` when it is not a URDF robot."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"{source}: not valid XML ({exc})") from exc
    if root.tag != "robot":
        raise ModelError(f"{source}: root element is <{root.tag}>, expected <robot> (URDF)")
    return root


def to_string(root: ET.Element) -> str:
    """Serialise a URDF tree."""
    return ET.tostring(root, encoding="unicode")


def joint_elements(root: ET.Element) -> list[ET.Element]:
    """The movable ``<joint>`` elements in document order."""
    return [j for j in root.findall("joint") if j.get("type") in MOVABLE]


def mimic_joints(root: ET.Element) -> list[str]:
    """Names of the movable joints that carry a ``<mimic>`` element."""
    return [str(j.get("name")) for j in joint_elements(root) if j.find("mimic") is not None]


def massless_links(root: ET.Element) -> list[str]:
    """Links with no ``<inertial>`` or a zero mass: pure frames."""
    names = []
    for link in root.findall("link"):
        mass = link.find("inertial/mass")
        if mass is None or float(mass.get("value", "0")) <= 0.0:
            names.append(str(link.get("name")))
    return names


def without_mimic(root: ET.Element) -> ET.Element:
    """A copy with every ``<mimic>`` element removed (each joint modelled on its own)."""
    copy = ET.fromstring(ET.tostring(root))
    for joint in copy.findall("joint"):
        for mimic in joint.findall("mimic"):
            joint.remove(mimic)
    return copy


def continuous_without_limit(root: ET.Element) -> list[str]:
    """Continuous joints with no ``<limit>`` (the loader gives them default limits)."""
    return [
        str(j.get("name"))
        for j in root.findall("joint")
        if j.get("type") == "continuous" and j.find("limit") is None
    ]


def fix_floating_joints(root: ET.Element) -> dict[str, str]:
    """Turn every floating or planar joint into a fixed one; return {joint: child link}.

    A floating base (a humanoid's) is thereby held at the origin of its parent, which is what
    Pinocchio's neutral configuration of a free joint means.
    """
    fixed = {}
    for joint in root.findall("joint"):
        if joint.get("type") in FLOATING:
            joint.set("type", "fixed")
            child = joint.find("child")
            fixed[str(joint.get("name"))] = str(child.get("link")) if child is not None else "?"
    return fixed


def root_link(root: ET.Element) -> str:
    """The link that is no joint's child."""
    children = {j.find("child").get("link") for j in root.findall("joint")}  # type: ignore[union-attr]
    roots = [link.get("name") for link in root.findall("link") if link.get("name") not in children]
    if len(roots) != 1:
        raise ModelError(f"URDF must have exactly one root link, found {roots}")
    return str(roots[0])


def lock_joints(root: ET.Element, keep: set[str]) -> list[str]:
    """Turn every movable joint not in ``keep`` into a fixed joint; return the locked names.

    Continuous joints that are kept become revolute joints with limits +-2 pi, so that every
    joint has a finite position range for planning.
    """
    locked = []
    for joint in root.findall("joint"):
        name = str(joint.get("name"))
        jtype = joint.get("type")
        if jtype not in MOVABLE:
            continue
        for mimic in joint.findall("mimic"):
            joint.remove(mimic)
        if name not in keep:
            joint.set("type", "fixed")
            locked.append(name)
        elif jtype == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ET.SubElement(joint, "limit", effort="100", velocity="2")
            limit.set("lower", f"{-2 * math.pi!r}")
            limit.set("upper", f"{2 * math.pi!r}")
    return locked


def add_planar_carrier(root: ET.Element, spec: CarrierSpec) -> None:
    """Insert world -> x -> y -> yaw -> (old root link) in front of the robot."""
    old_root = root_link(root)
    tiny = 'ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"'
    m = spec.platform_mass_kg
    platform_i = m * 0.6**2 / 4.0  # disc of radius 0.6 m: I_xx = I_yy = m r^2/4, I_zz = m r^2/2
    platform = f'ixx="{platform_i}" ixy="0" ixz="0" iyy="{platform_i}" iyz="0"'
    links = [
        ("carrier_world", None),
        ("carrier_x_link", (0.5, tiny)),
        ("carrier_y_link", (0.5, tiny)),
        ("carrier_platform", (m, f'{platform} izz="{2 * platform_i}"')),
    ]
    for name, inertial in links:
        link = ET.Element("link", name=name)
        if inertial is not None:
            mass, inertia = inertial
            body = ET.SubElement(link, "inertial")
            ET.SubElement(body, "origin", xyz="0 0 0", rpy="0 0 0")
            ET.SubElement(body, "mass", value=f"{mass}")
            body.append(ET.fromstring(f"<inertia {inertia}/>"))
        root.insert(0, link)
    chain = [
        ("carrier_x", "prismatic", "carrier_world", "carrier_x_link", "1 0 0",
         spec.xy_range_m, spec.force_max_n, spec.v_max_xy),
        ("carrier_y", "prismatic", "carrier_x_link", "carrier_y_link", "0 1 0",
         spec.xy_range_m, spec.force_max_n, spec.v_max_xy),
        ("carrier_yaw", "revolute", "carrier_y_link", "carrier_platform", "0 0 1",
         math.pi, spec.torque_max_nm, spec.v_max_yaw),
    ]  # fmt: skip
    for index, (name, jtype, parent, child, axis, rng, effort, vel) in enumerate(chain):
        joint = ET.Element("joint", name=name, type=jtype)
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=child)
        ET.SubElement(joint, "origin", xyz="0 0 0", rpy="0 0 0")
        ET.SubElement(joint, "axis", xyz=axis)
        ET.SubElement(
            joint,
            "limit",
            lower=f"{-rng!r}",
            upper=f"{rng!r}",
            effort=f"{effort}",
            velocity=f"{vel}",
        )
        root.insert(len(links) + index, joint)
    mount = ET.Element("joint", name="carrier_mount", type="fixed")
    ET.SubElement(mount, "parent", link="carrier_platform")
    ET.SubElement(mount, "child", link=old_root)
    ET.SubElement(mount, "origin", xyz="0 0 0", rpy="0 0 0")
    root.insert(len(links) + len(chain), mount)


def for_mujoco(root: ET.Element) -> ET.Element:
    """A copy for MuJoCo's URDF importer: meshes dropped, fixed links kept as bodies."""
    copy = ET.fromstring(ET.tostring(root))
    for link in copy.findall("link"):
        for tag in ("visual", "collision"):
            for geom_el in link.findall(tag):
                geometry = geom_el.find("geometry")
                if geometry is not None and geometry.find("mesh") is not None:
                    link.remove(geom_el)
    for old in copy.findall("mujoco"):
        copy.remove(old)
    hints = ET.SubElement(copy, "mujoco")
    ET.SubElement(
        hints,
        "compiler",
        fusestatic="false",
        discardvisual="false",
        balanceinertia="true",
        strippath="false",
        angle="radian",
    )
    return copy
