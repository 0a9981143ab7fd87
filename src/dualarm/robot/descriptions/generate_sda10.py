"""Write the built-in Yaskawa Motoman SDA10 description: ``sda10.urdf`` and ``sda10.toml``.

Run ``python -m dualarm.robot.descriptions.generate_sda10`` to regenerate both files; a test
checks that the committed files equal what this script writes.

Kinematics (public facts)
-------------------------
From the ROS-Industrial ``motoman_sda10f_support`` description, in the revision restructured
"to match standard Yaskawa model": the torso joint ``torso_joint_b1`` turns about z, 1.2 m
above the robot's base link (+-170 deg, 130 deg/s). Two 7-joint arms (S, L, E, U, R, B, T) hang
on the torso link; the joint table below is the SDA10's data sheet, with r = +1 for the left arm and
-1 for the right. With every joint at zero both arms stretch out sideways, horizontally (a
T-pose): the upper arm (L to E/U) and forearm (U to R/B) are 0.360 m each, and B to the T flange
is 0.155 m, so the L axis is 0.720 m from the B axis.

Inertial estimate (no public data; the reasoning)
-------------------------------------------------
The paper's Table 1 gives 220 kg in all and 10 kg payload per arm; Yaskawa's data sheet gives
the same total. Industrial arms of this class weigh roughly three times their payload, so each
arm is taken as ~30 kg, heavier near the shoulder where the large motors and gearboxes sit:

    S 6.0, L 5.5, E 4.5, U 4.0, R 3.5, B 2.5, T 1.5 kg  (27.5 kg)  + a 2.0 kg gripper

Each link is a solid cylinder of aluminium-casting density along the segment it spans, its
radius chosen so the density is ~1,800-2,600 kg/m^3 (cast housing plus motors, not solid
metal), its inertia the closed form of a solid cylinder. Where two joints share an origin
(E at the end of the upper arm, R at the end of the forearm) the segment is split between the
two links so that each carries the mass that actually turns with it. The rotating torso is
taken as 40 kg (a 0.50 m tall, 0.18 m radius cylinder around the torso axis, from 0.35 m below
to 0.15 m above the shoulder line). What is left of 220 kg, 121 kg, is the fixed base and
pedestal (a 1.2 m cylinder), which never moves and does not enter the joint-space dynamics.

    moving: 2 x 29.5 kg arms + 40 kg torso = 99 kg; fixed: 121 kg; total 220 kg.

Armature (reflected rotor inertia, J_rotor N^2): Yaskawa's SDA10 uses Sigma servomotors of
roughly 0.2-0.8 kW with harmonic/RV gearing of ratio ~100-160. A rotor inertia of 0.3-1.5e-4
kg m^2 times N^2 gives the values below: small next to the arm's inertia at the shoulder, but
dominant at the wrist, as on every industrial arm.

Limits
------
Position and velocity limits are the data-sheet values. URDF has no
acceleration limit, so acceleration limits, torque limits (also written into URDF ``effort``)
and armature go in the sidecar ``sda10.toml``. The acceleration and torque limits are defaults
(no fact exists); edit the sidecar to change them.
"""

from __future__ import annotations

import math
from pathlib import Path

__all__ = ["ARM_JOINTS", "render_sidecar", "render_urdf", "write"]

HERE = Path(__file__).resolve().parent

TORSO_HEIGHT_M = 1.2
GRIPPER_MASS_KG = 2.0
GRIPPER_LENGTH_M = 0.12
TCP_OFFSET_M = 0.16  # tool centre point, in front of the T flange along its z axis
BASE_MASS_KG = 121.0
TORSO_MASS_KG = 40.0

# name, xyz (r-scaled entries marked by the factor), rpy [deg], axis factor of r,
# range [deg], v_max [deg/s], a_max [rad/s^2], tau_max [N m], armature [kg m^2], mass [kg]
ARM_JOINTS = (
    # name   xyz            rpy(deg)            axis    range  vmax  amax  tau    arm   mass
    ("1_s", (0.100, 0.265, 0.0), (90.0, 0.0, None), -1, 180.0, 170.0, 3.0, 300.0, 1.00, 6.0),
    ("2_l", (0.0, 0.0, 0.0), (-90.0, 0.0, 0.0), -1, 110.0, 170.0, 3.0, 300.0, 1.00, 5.5),
    ("3_e", (0.0, 0.360, 0.0), (90.0, 0.0, 0.0), -1, 170.0, 170.0, 4.0, 150.0, 0.40, 4.5),
    ("4_u", (0.0, 0.0, 0.0), (-90.0, 0.0, 0.0), 1, 135.0, 170.0, 4.0, 150.0, 0.40, 4.0),
    ("5_r", (0.0, 0.360, 0.0), (90.0, 0.0, 0.0), 1, 180.0, 200.0, 6.0, 60.0, 0.10, 3.5),
    ("6_b", (0.0, 0.0, 0.0), (-90.0, 0.0, 0.0), 1, 110.0, 200.0, 6.0, 60.0, 0.10, 2.5),
    ("7_t", (0.0, 0.155, 0.0), (-90.0, 0.0, 0.0), -1, 180.0, 400.0, 8.0, 31.4, 0.05, 1.5),
)
TORSO_JOINT = ("torso_joint_b1", 170.0, 130.0, 1.5, 600.0, 3.0)  # range, vmax, amax, tau, arm

# Named poses [rad], in joint order torso, left S..T, right S..T. "ready" holds a box between
# the grippers 0.9 m in front of the torso axis at 0.9 m height, gripper axes pointing forward,
# 0.4 m apart; found by dual-arm IK (mink) from scattered mirror-symmetric seeds, keeping the
# solution farthest from every joint limit, then rounded. Left and right are mirror images.
READY_ARM_RAD = (0.8495, 1.1028, -0.4999, -1.2963, -0.913, 0.7107, 1.8235)
NAMED_POSES = {"home": (0.0,) * 15, "ready": (0.0,) + READY_ARM_RAD + READY_ARM_RAD}

# Link geometry: (segment start xyz, segment end xyz, radius [m]) in the link's own frame.
# Frames: 1_s z is the S axis; 2_l y runs along the upper arm; 3_e z runs back up the upper
# arm (toward the shoulder); 4_u y runs along the forearm; 5_r z runs back up the forearm;
# 6_b y runs to the flange.
LINK_SEGMENTS = {
    "1_s": ((0.0, 0.0, -0.08), (0.0, 0.0, 0.08), 0.080),
    "2_l": ((0.0, 0.0, 0.0), (0.0, 0.18, 0.0), 0.070),
    "3_e": ((0.0, 0.0, 0.0), (0.0, 0.0, 0.18), 0.065),
    "4_u": ((0.0, 0.0, 0.0), (0.0, 0.18, 0.0), 0.060),
    "5_r": ((0.0, 0.0, 0.0), (0.0, 0.0, 0.18), 0.055),
    "6_b": ((0.0, 0.0, 0.0), (0.0, 0.155, 0.0), 0.050),
    "7_t": ((0.0, 0.0, 0.0), (0.0, 0.0, 0.04), 0.045),
}


def _fmt(values: tuple[float, ...] | list[float]) -> str:
    return " ".join(f"{v:.17g}" if abs(v) > 1e-15 else "0" for v in values)


def _cylinder_inertial(
    start: tuple[float, float, float], end: tuple[float, float, float], radius: float, mass: float
) -> tuple[list[float], list[float], tuple[float, float, float, float, float, float]]:
    """Centre, rpy and (ixx, ixy, ixz, iyy, iyz, izz) of a solid cylinder from start to end."""
    centre = [(a + b) / 2.0 for a, b in zip(start, end)]
    d = [b - a for a, b in zip(start, end)]
    length = math.sqrt(sum(x * x for x in d))
    i_axial = 0.5 * mass * radius**2
    i_trans = mass * (3.0 * radius**2 + length**2) / 12.0
    axis = max(range(3), key=lambda k: abs(d[k]))
    diag = [i_trans, i_trans, i_trans]
    diag[axis] = i_axial
    return centre, [0.0, 0.0, 0.0], (diag[0], 0.0, 0.0, diag[1], 0.0, diag[2])


def _cylinder_visual(start: tuple[float, ...], end: tuple[float, ...], radius: float) -> str:
    centre = [(a + b) / 2.0 for a, b in zip(start, end)]
    d = [b - a for a, b in zip(start, end)]
    length = max(math.sqrt(sum(x * x for x in d)), 1e-3)
    axis = max(range(3), key=lambda k: abs(d[k]))
    rpy = {0: (0.0, math.pi / 2, 0.0), 1: (-math.pi / 2, 0.0, 0.0), 2: (0.0, 0.0, 0.0)}[axis]
    geom = f'<cylinder radius="{radius:.9g}" length="{length:.9g}"/>'
    body = (
        f'      <origin xyz="{_fmt(centre)}" rpy="{_fmt(rpy)}"/>\n'
        f"      <geometry>{geom}</geometry>\n"
    )
    return f"    <visual>\n{body}    </visual>\n    <collision>\n{body}    </collision>\n"


def _link(name: str, mass: float, segment: tuple | None, pad: float = 0.0) -> str:
    out = [f'  <link name="{name}">\n']
    if mass > 0 and segment is not None:
        start, end, radius = segment
        centre, rpy, (ixx, ixy, ixz, iyy, iyz, izz) = _cylinder_inertial(start, end, radius, mass)
        out.append(
            "    <inertial>\n"
            f'      <origin xyz="{_fmt(centre)}" rpy="{_fmt(rpy)}"/>\n'
            f'      <mass value="{mass:.9g}"/>\n'
            f'      <inertia ixx="{ixx:.9g}" ixy="{ixy:.9g}" ixz="{ixz:.9g}" '
            f'iyy="{iyy:.9g}" iyz="{iyz:.9g}" izz="{izz:.9g}"/>\n'
            "    </inertial>\n"
        )
        out.append(_cylinder_visual(start, end, radius))
    out.append("  </link>\n")
    return "".join(out)


def _joint(
    name: str,
    jtype: str,
    parent: str,
    child: str,
    xyz: tuple[float, ...],
    rpy: tuple[float, ...],
    axis: tuple[float, ...] | None = None,
    limit: tuple[float, float, float, float] | None = None,
) -> str:
    out = [
        f'  <joint name="{name}" type="{jtype}">\n',
        f'    <parent link="{parent}"/>\n',
        f'    <child link="{child}"/>\n',
        f'    <origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/>\n',
    ]
    if axis is not None:
        out.append(f'    <axis xyz="{_fmt(axis)}"/>\n')
    if limit is not None:
        lo, hi, effort, velocity = limit
        out.append(
            f'    <limit lower="{lo:.17g}" upper="{hi:.17g}" effort="{effort:.17g}" '
            f'velocity="{velocity:.17g}"/>\n'
        )
    out.append("  </joint>\n")
    return "".join(out)


def render_urdf() -> str:
    """The SDA10 URDF text."""
    deg = math.pi / 180.0
    parts = [
        '<?xml version="1.0"?>\n',
        "<!-- Generated by generate_sda10.py: do not edit by hand. -->\n",
        '<robot name="motoman_sda10">\n',
        _link("base_link", BASE_MASS_KG, ((0.0, 0.0, 0.0), (0.0, 0.0, 1.05), 0.20)),
    ]
    name, rng, vmax, _amax, tau, _arm = TORSO_JOINT
    parts.append(
        _joint(
            name,
            "revolute",
            "base_link",
            "torso_link_b1",
            (0.0, 0.0, TORSO_HEIGHT_M),
            (0.0, 0.0, 0.0),
            (0.0, 0.0, 1.0),
            (-rng * deg, rng * deg, tau, vmax * deg),
        )
    )
    parts.append(_link("torso_link_b1", TORSO_MASS_KG, ((0.0, 0.0, -0.35), (0.0, 0.0, 0.15), 0.18)))
    for side, r in (("left", 1), ("right", -1)):
        parent = "torso_link_b1"
        for jname, xyz, rpy, axis_r, rng, vmax, _amax, tau, _arm, mass in ARM_JOINTS:
            xyz_r = (xyz[0], xyz[1] * (r if jname == "1_s" else 1), xyz[2])
            yaw = (r - 1) * 90.0 if rpy[2] is None else rpy[2]
            rpy_rad = (rpy[0] * deg, rpy[1] * deg, yaw * deg)
            link = f"arm_{side}_link_{jname}"
            parts.append(
                _joint(
                    f"arm_{side}_joint_{jname}",
                    "revolute",
                    parent,
                    link,
                    xyz_r,
                    rpy_rad,
                    (0.0, 0.0, float(axis_r * r)),
                    (-rng * deg, rng * deg, tau, vmax * deg),
                )
            )
            parts.append(_link(link, mass, LINK_SEGMENTS[jname]))
            parent = link
        tool0 = f"arm_{side}_link_tool0"
        parts.append(
            _joint(
                f"arm_{side}_joint_tool0",
                "fixed",
                parent,
                tool0,
                (0.0, 0.0, 0.0),
                (0.0, 0.0, math.pi),
            )
        )
        parts.append(_link(tool0, 0.0, None))
        gripper = f"arm_{side}_gripper"
        parts.append(
            _joint(f"arm_{side}_joint_gripper", "fixed", tool0, gripper, (0.0, 0.0, 0.0), (0, 0, 0))
        )
        parts.append(
            _link(gripper, GRIPPER_MASS_KG, ((0.0, 0.0, 0.0), (0.0, 0.0, GRIPPER_LENGTH_M), 0.05))
        )
        tcp = f"arm_{side}_tcp"
        parts.append(
            _joint(
                f"arm_{side}_joint_tcp", "fixed", gripper, tcp, (0.0, 0.0, TCP_OFFSET_M), (0, 0, 0)
            )
        )
        parts.append(_link(tcp, 0.0, None))
    parts.append("</robot>\n")
    return "".join(parts)


def render_sidecar() -> str:
    """The sidecar TOML with what URDF cannot hold: a_max, tau_max, armature, groups, tools."""
    lines = [
        "# Generated by generate_sda10.py. Limits URDF cannot express, plus the robot's structure.",
        "# a_max [rad/s^2] and tau_max [N m] are defaults (no public fact); edit freely.",
        "",
        'name = "sda10"',
        'description = "Yaskawa Motoman SDA10: torso + two 7-axis arms (15 axes)"',
        'urdf = "sda10.urdf"',
        "payload_kg = 10.0  # per arm, the paper's Table 1",
        "",
        "[tools]",
        'left = "arm_left_tcp"',
        'right = "arm_right_tcp"',
        "",
        "[groups]",
        'torso = ["torso_joint_b1"]',
        "left = [" + ", ".join(f'"arm_left_joint_{j[0]}"' for j in ARM_JOINTS) + "]",
        "right = [" + ", ".join(f'"arm_right_joint_{j[0]}"' for j in ARM_JOINTS) + "]",
        "",
        "[poses]",
        *(f"{k} = [{', '.join(f'{x:g}' for x in v)}]" for k, v in NAMED_POSES.items()),
        "",
        "[joints]",
    ]
    name, _rng, _vmax, amax, tau, arm = TORSO_JOINT
    lines.append(f"{name} = {{ a_max = {amax:g}, tau_max = {tau:g}, armature = {arm:g} }}")
    for side in ("left", "right"):
        for jname, _xyz, _rpy, _axis, _range, _vmax, a_arm, tau_arm, arm_arm, _mass in ARM_JOINTS:
            lines.append(
                f"arm_{side}_joint_{jname} = "
                f"{{ a_max = {a_arm:g}, tau_max = {tau_arm:g}, armature = {arm_arm:g} }}"
            )
    return "\n".join(lines) + "\n"


def write(folder: Path = HERE) -> tuple[Path, Path]:
    """Write ``sda10.urdf`` and ``sda10.toml`` into ``folder``; return both paths."""
    urdf_path = folder / "sda10.urdf"
    toml_path = folder / "sda10.toml"
    urdf_path.write_text(render_urdf())
    toml_path.write_text(render_sidecar())
    return urdf_path, toml_path


if __name__ == "__main__":
    for path in write():
        print(f"wrote {path.name}")
