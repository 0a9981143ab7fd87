"""Arms, torso, tool frames and locked joints found from the kinematic tree (known answers)."""

import mujoco
import numpy as np
import pytest

import dualarm as da
from dualarm.errors import ArmsNotFound

# ------------------------------------------------------------------ small URDFs, written here


def link(name, mass=1.0, com="0 0 0", inertia=0.01):
    """A link; mass None gives a link with no <inertial> (a pure frame)."""
    if mass is None:
        return f'<link name="{name}"/>'
    return (
        f'<link name="{name}"><inertial><origin xyz="{com}" rpy="0 0 0"/>'
        f'<mass value="{mass}"/><inertia ixx="{inertia}" ixy="0" ixz="0" iyy="{inertia}" '
        f'iyz="0" izz="{inertia}"/></inertial></link>'
    )


def joint(name, parent, child, xyz="0 0 0", axis="0 0 1", kind="revolute", **limit):
    """A joint; ``limit`` may set lower, upper, effort, velocity and mimic (a joint name)."""
    lower, upper = limit.get("lower", -2.0), limit.get("upper", 2.0)
    effort, velocity = limit.get("effort", 50.0), limit.get("velocity", 2.0)
    mimic = limit.get("mimic")
    if kind == "fixed":
        return (
            f'<joint name="{name}" type="fixed"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="0 0 0"/></joint>'
        )
    if kind == "floating":
        return (
            f'<joint name="{name}" type="floating"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="0 0 0"/></joint>'
        )
    text = (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>'
        f'<limit lower="{lower}" upper="{upper}" effort="{effort}" velocity="{velocity}"/>'
    )
    if mimic is not None:
        text += f'<mimic joint="{mimic}" multiplier="-1" offset="0"/>'
    return text + "</joint>"


def robot(name, parts):
    return f'<robot name="{name}">' + "".join(parts) + "</robot>"


def write(tmp_path, name, text):
    path = tmp_path / f"{name}.urdf"
    path.write_text(text)
    return path


def humanoid_urdf(floating=False, hand_mass=1.0):
    """Pelvis; two 3-joint legs; waist -> chest; two 3-joint arms ending in hands; a neck."""
    parts = [link("pelvis", 5.0), link("chest", 8.0), link("head", 2.0)]
    if floating:
        parts += [
            link("world", None),
            joint("root_joint", "world", "pelvis", "0 0 1", kind="floating"),
        ]
    for side, s in (("left", 1), ("right", -1)):
        parts += [
            link(f"{side}_thigh", 3.0, "0 0 -0.2"),
            link(f"{side}_shin", 2.0, "0 0 -0.2"),
            link(f"{side}_foot", 1.0),
        ]
        parts += [
            joint(f"{side}_hip_joint", "pelvis", f"{side}_thigh", f"0 {0.1 * s} -0.1", "0 1 0"),
            joint(f"{side}_knee_joint", f"{side}_thigh", f"{side}_shin", "0 0 -0.4", "0 1 0"),
            joint(f"{side}_ankle_joint", f"{side}_shin", f"{side}_foot", "0 0 -0.4", "0 1 0"),
        ]
        parts += [
            link(f"{side}_upper_arm", 2.0, "0 0 -0.15"),
            link(f"{side}_forearm", 1.5, "0 0 -0.12"),
            link(f"{side}_hand", hand_mass),
        ]
        parts += [
            joint(
                f"{side}_shoulder_joint", "chest", f"{side}_upper_arm", f"0 {0.2 * s} 0.3", "0 1 0"
            ),
            joint(
                f"{side}_elbow_joint", f"{side}_upper_arm", f"{side}_forearm", "0 0 -0.3", "0 1 0"
            ),
            joint(f"{side}_wrist_joint", f"{side}_forearm", f"{side}_hand", "0 0 -0.25"),
        ]
    parts += [
        joint("waist_joint", "pelvis", "chest", "0 0 0.2"),
        joint("neck_joint", "chest", "head", "0 0 0.4"),
    ]
    return robot("humanoid", parts)


LEGS = {f"{s}_{j}_joint" for s in ("left", "right") for j in ("hip", "knee", "ankle")}


def gripper_urdf():
    """Two l_/r_ arms of 3 joints; each gripper has a finger and a mimic follower."""
    parts = [link("base", 10.0)]
    for p, s in (("l", 1), ("r", -1)):
        parts += [
            link(f"{p}_upper", 2.0, "0.15 0 0"),
            link(f"{p}_fore", 1.5, "0.15 0 0"),
            link(f"{p}_gripper", 0.5),
            link(f"{p}_finger_a", 0.05),
            link(f"{p}_follower", 0.05),
        ]
        parts += [
            joint(f"{p}_shoulder", "base", f"{p}_upper", f"0 {0.3 * s} 1.0"),
            joint(f"{p}_elbow", f"{p}_upper", f"{p}_fore", "0.3 0 0", "0 1 0"),
            joint(f"{p}_wrist", f"{p}_fore", f"{p}_gripper", "0.3 0 0", "1 0 0"),
            joint(
                f"{p}_finger_joint",
                f"{p}_gripper",
                f"{p}_finger_a",
                "0.05 0.02 0",
                "0 1 0",
                kind="prismatic",
                lower=0.0,
                upper=0.04,
            ),
            joint(
                f"{p}_follower_joint",
                f"{p}_gripper",
                f"{p}_follower",
                "0.05 -0.02 0",
                "0 1 0",
                kind="prismatic",
                lower=-0.04,
                upper=0.0,
                mimic=f"{p}_finger_joint",
            ),
        ]
    return robot("grippers", parts)


def numbered_urdf(tool_word="end"):
    """A torso joint, then arms j_arm1_* (at y = -0.3) and j_arm2_* (y = +0.3): no side words."""
    parts = [link("base", 20.0), link("column", 5.0)]
    parts.append(joint("j_torso", "base", "column", "0 0 0.8"))
    for arm, y in ((1, -0.3), (2, 0.3)):
        parts += [
            link(f"arm{arm}_link1", 2.0, "0.1 0 0"),
            link(f"arm{arm}_link2", 1.0, "0.1 0 0"),
            link(f"arm{arm}_{tool_word}", 0.3),
        ]
        parts += [
            joint(f"j_arm{arm}_1", "column", f"arm{arm}_link1", f"0 {y} 0.4", "0 1 0"),
            joint(f"j_arm{arm}_2", f"arm{arm}_link1", f"arm{arm}_link2", "0.3 0 0", "0 1 0"),
            joint(f"j_arm{arm}_3", f"arm{arm}_link2", f"arm{arm}_{tool_word}", "0.3 0 0", "1 0 0"),
        ]
    return robot("numbered", parts)


def one_arm_urdf():
    """A single arm ending in a hand, and a head: no second arm anywhere."""
    parts = [
        link("base", 10.0),
        link("link1", 2.0, "0.1 0 0"),
        link("hand", 0.5),
        link("head", 1.0),
        joint("j1", "base", "link1", "0 0 1", "0 1 0"),
        joint("j2", "link1", "hand", "0.3 0 0", "0 1 0"),
        joint("pan", "base", "head", "0 0 1.3"),
    ]
    return robot("one_arm", parts)


def names(rob, group):
    return tuple(rob.joint_names[i] for i in rob.groups[group])


# ----------------------------------------------------------------------------------- answers
def test_humanoid_legs_are_locked_not_arms(tmp_path):
    rob = da.load_robot(write(tmp_path, "humanoid", humanoid_urdf()))
    assert names(rob, "left") == ("left_shoulder_joint", "left_elbow_joint", "left_wrist_joint")
    assert names(rob, "right") == ("right_shoulder_joint", "right_elbow_joint", "right_wrist_joint")
    assert names(rob, "torso") == ("waist_joint",)
    assert rob.tool_frames == {"left": "left_hand", "right": "right_hand"}
    assert set(rob.locked_joints) == LEGS | {"neck_joint"}
    assert rob.nv == 7
    for leg in LEGS:
        assert "on no path from the root" in rob.lock_reasons[leg]
    assert "branches off the arms or torso" in rob.lock_reasons["neck_joint"]
    text = rob.describe()
    assert "the arms part at body 'chest'" in text
    assert "left_hip_joint: on no path from the root" in text


def test_humanoid_fixed_at_a_named_body(tmp_path):
    path = write(tmp_path, "humanoid", humanoid_urdf())
    rob = da.load_robot(path, base="chest")
    assert rob.groups["torso"] == ()
    assert rob.nv == 6
    assert "waist_joint" in rob.locked_joints
    assert "fixed base body 'chest'" in rob.lock_reasons["waist_joint"]
    assert "the base is fixed at body 'chest'" in rob.describe()
    with pytest.raises(da.ModelError, match="base body 'left_hand' lies on an arm"):
        da.load_robot(path, base="left_hand")
    with pytest.raises(da.ModelError, match="base body 'nowhere' is not a body.*pelvis"):
        da.load_robot(path, base="nowhere")


def test_floating_base_is_fixed(tmp_path):
    rob = da.load_robot(write(tmp_path, "floating", humanoid_urdf(floating=True)))
    assert rob.nv == 7
    assert names(rob, "torso") == ("waist_joint",)
    assert "floating base: joint 'root_joint' fixed" in rob.describe()
    # the pelvis hangs at the floating joint's origin, 1 m up: the waist is at z = 1.2 m
    dyn = da.Dynamics(rob)
    model, data = dyn.model, dyn.model.createData()
    import pinocchio as pin

    pin.forwardKinematics(model, data, np.zeros(rob.nv))
    assert data.oMi[model.getJointId("waist_joint")].translation == pytest.approx([0, 0, 1.2])


def test_gripper_fingers_and_mimic_joints_are_locked(tmp_path):
    rob = da.load_robot(write(tmp_path, "grippers", gripper_urdf()))
    assert names(rob, "left") == ("l_shoulder", "l_elbow", "l_wrist")
    assert names(rob, "right") == ("r_shoulder", "r_elbow", "r_wrist")
    assert rob.groups["torso"] == ()
    assert rob.tool_frames == {"left": "l_gripper", "right": "r_gripper"}
    assert set(rob.locked_joints) == {
        "l_finger_joint",
        "l_follower_joint",
        "r_finger_joint",
        "r_follower_joint",
    }
    assert rob.lock_reasons["l_follower_joint"].startswith("mimic joint")
    assert rob.lock_reasons["r_finger_joint"] == "finger or gripper joint"
    assert "2 mimic joint(s) locked" in rob.describe()


def test_no_side_prefixes_with_tools_given(tmp_path):
    path = write(tmp_path, "numbered", numbered_urdf())
    with pytest.raises(ArmsNotFound, match=r"tool-like links seen: \(none\).*j_arm1_1"):
        da.load_robot(path)
    rob = da.load_robot(path, tools=("arm2_end", "arm1_end"))
    assert names(rob, "left") == ("j_arm2_1", "j_arm2_2", "j_arm2_3")
    assert names(rob, "right") == ("j_arm1_1", "j_arm1_2", "j_arm1_3")
    assert names(rob, "torso") == ("j_torso",)
    assert rob.locked_joints == ()
    assert rob.tool_frames == {"left": "arm2_end", "right": "arm1_end"}
    assert "tool frames given: left 'arm2_end', right 'arm1_end'" in rob.describe()
    # the mapping form names the same frames
    same = da.load_robot(path, tools={"left": "arm2_end", "right": "arm1_end"})
    assert same.joint_names == rob.joint_names and same.groups == rob.groups
    with pytest.raises(da.ModelError, match="tools right frame 'arm3_end' is not a frame.*arm1"):
        da.load_robot(path, tools=("arm2_end", "arm3_end"))
    with pytest.raises(ArmsNotFound, match="not on two branches"):
        da.load_robot(path, tools=("arm2_link1", "arm2_end"))
    with pytest.raises(da.ModelError, match="tools must be two frame names"):
        da.load_robot(path, tools=("arm2_end",))


def test_numbered_arms_paired_by_1_2_and_sided_by_geometry(tmp_path):
    rob = da.load_robot(write(tmp_path, "numbered", numbered_urdf("flange")))
    # arm2 is at y = +0.3 m: it is the left arm
    assert rob.tool_frames == {"left": "arm2_flange", "right": "arm1_flange"}
    assert names(rob, "left") == ("j_arm2_1", "j_arm2_2", "j_arm2_3")
    assert "paired by their 1/2 names" in rob.describe()


def test_explicit_groups_still_win(tmp_path):
    path = write(tmp_path, "humanoid", humanoid_urdf())
    rob = da.load_robot(
        path,
        groups={
            "left": ["left_shoulder_joint", "left_elbow_joint"],
            "right": ["right_shoulder_joint", "right_elbow_joint"],
            "torso": [],
        },
    )
    assert rob.nv == 4
    assert "waist_joint" in rob.locked_joints and "left_wrist_joint" in rob.locked_joints
    assert rob.lock_reasons["waist_joint"] == "in no group"
    assert "groups given" in rob.describe()
    with pytest.raises(da.ModelError, match="base='chest' applies only when the groups are"):
        da.load_robot(
            path,
            groups={"left": ["left_elbow_joint"], "right": ["right_elbow_joint"]},
            base="chest",
        )


def test_detection_fails_with_a_clear_error(tmp_path):
    path = write(tmp_path, "one_arm", one_arm_urdf())
    with pytest.raises(da.ModelError) as info:
        da.load_robot(path)
    message = str(info.value)
    assert isinstance(info.value, ArmsNotFound)
    assert "no two arms found" in message
    assert "tool-like links seen: hand" in message
    assert "joints seen: j1, j2, pan" in message
    assert "pass tools=(left_frame, right_frame)" in message


# ------------------------------------------------------------------ shipped robots
@pytest.fixture(scope="module")
def talos():
    return da.load_robot("talos")


@pytest.fixture(scope="module")
def tiago_pro():
    return da.load_robot("tiago_pro")


def test_talos_groups(talos):
    assert names(talos, "left") == tuple(f"arm_left_{k}_joint" for k in range(1, 8))
    assert names(talos, "right") == tuple(f"arm_right_{k}_joint" for k in range(1, 8))
    assert names(talos, "torso") == ("torso_1_joint", "torso_2_joint")
    assert talos.nv == 16
    legs = {f"leg_{s}_{k}_joint" for s in ("left", "right") for k in range(1, 7)}
    assert legs <= set(talos.locked_joints)
    assert {"head_1_joint", "head_2_joint", "gripper_left_joint"} <= set(talos.locked_joints)
    assert talos.tool_frames == {
        "left": "gripper_left_base_link",
        "right": "gripper_right_base_link",
    }
    assert set(talos.joint_kinds) == {"revolute"}
    assert set(talos.limit_sources["tau_max"]) == {"urdf"}
    assert set(talos.limit_sources["a_max"]) == {"estimate"}
    assert talos.limits.tau_max[talos.index("arm_left_1_joint")] == pytest.approx(44.64)


def test_tiago_pro_groups(tiago_pro):
    assert names(tiago_pro, "left") == tuple(f"arm_left_{k}_joint" for k in range(1, 8))
    assert names(tiago_pro, "right") == tuple(f"arm_right_{k}_joint" for k in range(1, 8))
    assert names(tiago_pro, "torso") == ("torso_lift_joint",)
    assert tiago_pro.nv == 15
    wheels = {f"wheel_{a}_{b}_joint" for a in ("front", "rear") for b in ("left", "right")}
    assert wheels <= set(tiago_pro.locked_joints)
    assert tiago_pro.lock_reasons["gripper_left_inner_finger_left_joint"].startswith("mimic")
    lift = tiago_pro.index("torso_lift_joint")
    assert tiago_pro.joint_kinds[lift] == "prismatic"
    assert tiago_pro.joint_kinds.count("prismatic") == 1
    # the lift's limits are metres: the URDF's 0 .. 0.35 m travel at 0.035 m/s
    assert tiago_pro.limits.q_max[lift] == pytest.approx(0.35)
    assert tiago_pro.limits.v_max[lift] == pytest.approx(0.035)
    assert "prismatic joints (m, m/s, m/s^2, N): torso_lift_joint" in tiago_pro.describe()


@pytest.mark.parametrize("name", ["talos", "tiago_pro"])
def test_mujoco_plant_matches_pinocchio(name, request, rng):
    rob = request.getfixturevalue(name)
    model = rob.build_mjspec().compile()
    assert model.nv == rob.nv
    assert {model.joint(i).name for i in range(model.njnt)} == set(rob.joint_names)
    data = mujoco.MjData(model)
    dof = np.array([model.joint(n).dofadr[0] for n in rob.joint_names])
    qpos = np.array([model.joint(n).qposadr[0] for n in rob.joint_names])
    dyn = da.Dynamics(rob)
    for _ in range(3):
        q = rng.uniform(rob.limits.q_min, rob.limits.q_max)
        data.qpos[qpos] = q
        mujoco.mj_forward(model, data)
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, full)
        m_mj = full[np.ix_(dof, dof)]
        m_pin = dyn.mass_matrix(q)
        assert np.abs(m_mj - m_pin).max() <= 1e-8 * np.abs(m_pin).max()
        assert data.qfrc_bias[dof] == pytest.approx(dyn.gravity(q), rel=1e-8, abs=1e-8)


FLOATING_MJCF = """<mujoco model="floating">
  <worldbody>
   <body name="base" pos="0 0 1" quat="0.9238795 0 0 0.3826834">
    <freejoint/>
    <geom type="box" size="0.1 0.1 0.1" mass="5"/>
    <body name="left_base" pos="0 0.3 0">
      <joint name="left_j1" type="hinge" axis="0 0 1" range="-2 2"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
      <body name="left_hand" pos="0.3 0 0">
        <joint name="left_j2" type="hinge" axis="0 1 0" range="-2 2"/>
        <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" mass="0.5"/>
      </body>
    </body>
    <body name="right_base" pos="0 -0.3 0">
      <joint name="right_j1" type="hinge" axis="0 0 1" range="-2 2"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
      <body name="right_hand" pos="0.3 0 0">
        <joint name="right_j2" type="hinge" axis="0 1 0" range="-2 2"/>
        <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" mass="0.5"/>
      </body>
    </body>
   </body>
  </worldbody>
</mujoco>"""


def test_mjcf_floating_base_is_fixed_where_the_file_puts_it(tmp_path, rng):
    path = tmp_path / "floating.xml"
    path.write_text(FLOATING_MJCF)
    joints = ("left_j1", "left_j2", "right_j1", "right_j2")
    limits = "".join(f"{n} = {{ v_max = 2.0, tau_max = 10.0 }}\n" for n in joints)
    (tmp_path / "floating.limits.toml").write_text("[joints]\n" + limits)
    rob = da.load_robot(path)
    assert names(rob, "left") == ("left_j1", "left_j2") and rob.groups["torso"] == ()
    assert len(rob.locked_joints) == 1
    assert rob.lock_reasons[rob.locked_joints[0]].startswith("floating base")
    model = rob.build_mjspec().compile()
    assert model.nv == rob.nv == 4
    data = mujoco.MjData(model)
    qpos = np.array([model.joint(n).qposadr[0] for n in rob.joint_names])
    dyn = da.Dynamics(rob)
    q = rng.uniform(-1.0, 1.0, size=rob.nv)
    data.qpos[qpos] = q
    mujoco.mj_forward(model, data)
    # the base sits 1 m up, turned 45 deg about z, in both libraries
    pose = dyn.tool_poses(q)["left"]
    assert pose[:3, 3] == pytest.approx(data.xpos[model.body("left_hand").id], abs=1e-12)
    assert data.xpos[model.body("base").id] == pytest.approx([0.0, 0.0, 1.0])
