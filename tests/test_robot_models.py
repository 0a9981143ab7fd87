"""Robot descriptions: SDA10 geometry and mass facts, Baxter, generic URDF, carrier, errors."""

import numpy as np
import pinocchio as pin
import pytest

import dualarm as da
from dualarm.robot.descriptions import generate_sda10

S = np.diag([1.0, -1.0, 1.0])  # reflection through the robot's x-z plane


def joint_origin(robot, q, name):
    model = robot.build_pinocchio()
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    return data.oMi[model.getJointId(name)]


def test_generated_files_match_generator(tmp_path):
    urdf, toml = generate_sda10.write(tmp_path)
    here = generate_sda10.HERE
    assert urdf.read_text() == (here / "sda10.urdf").read_text()
    assert toml.read_text() == (here / "sda10.toml").read_text()


def test_sda10_structure(sda10):
    assert sda10.nv == 15
    assert sda10.joint_names[0] == "torso_joint_b1"
    assert len(sda10.groups["left"]) == len(sda10.groups["right"]) == 7
    assert sda10.groups["torso"] == (0,)
    suffixes = ["1_s", "2_l", "3_e", "4_u", "5_r", "6_b", "7_t"]
    assert [sda10.joint_names[i][-3:] for i in sda10.groups["left"]] == suffixes
    for left, right in sda10.pairs:
        assert sda10.joint_names[left].replace("left", "right") == sda10.joint_names[right]
    assert sda10.tool_frames == {"left": "arm_left_tcp", "right": "arm_right_tcp"}
    # data-sheet limits
    i_t = sda10.index("arm_left_joint_7_t")
    assert sda10.limits.v_max[i_t] == pytest.approx(np.deg2rad(400))
    assert sda10.limits.tau_max[i_t] == pytest.approx(31.4)
    assert sda10.limits.q_max[sda10.index("torso_joint_b1")] == pytest.approx(np.deg2rad(170))
    assert sda10.limits.a_max[sda10.index("arm_right_joint_2_l")] == 3.0
    assert np.all(sda10.armature > 0)
    assert sda10.description_path.name == "sda10.urdf"


def test_sda10_geometry(sda10):
    q = np.zeros(sda10.nv)
    for side in ("left", "right"):
        p = {
            j: joint_origin(sda10, q, f"arm_{side}_joint_{j}").translation
            for j in ("2_l", "3_e", "4_u", "5_r", "6_b", "7_t")
        }
        assert np.linalg.norm(p["6_b"] - p["2_l"]) == pytest.approx(0.720, abs=1e-12)
        assert np.linalg.norm(p["3_e"] - p["2_l"]) == pytest.approx(0.360, abs=1e-12)
        assert np.linalg.norm(p["5_r"] - p["4_u"]) == pytest.approx(0.360, abs=1e-12)
        assert np.linalg.norm(p["7_t"] - p["6_b"]) == pytest.approx(0.155, abs=1e-12)
        # straight: L, E, B on one line
        d1 = p["3_e"] - p["2_l"]
        d2 = p["6_b"] - p["2_l"]
        assert np.linalg.norm(np.cross(d1, d2)) == pytest.approx(0.0, abs=1e-12)
    torso = joint_origin(sda10, q, "torso_joint_b1").translation
    assert torso == pytest.approx([0.0, 0.0, 1.2], abs=1e-12)


def test_sda10_arms_are_mirror_images(sda10, rng):
    dyn = da.Dynamics(sda10)
    home = dyn.tool_poses(np.zeros(sda10.nv))
    left, right = np.array(sda10.groups["left"]), np.array(sda10.groups["right"])
    for _ in range(20):
        q = np.zeros(sda10.nv)
        q[left] = rng.uniform(sda10.limits.q_min[left], sda10.limits.q_max[left])
        q[right] = sda10.mirror * q[left]
        poses = dyn.tool_poses(q)
        p_l, p_r = poses["left"][:3, 3], poses["right"][:3, 3]
        assert p_l == pytest.approx(S @ p_r, abs=1e-12)
        rel_l = poses["left"][:3, :3] @ home["left"][:3, :3].T
        rel_r = poses["right"][:3, :3] @ home["right"][:3, :3].T
        assert rel_l == pytest.approx(S @ rel_r @ S, abs=1e-12)


def test_sda10_total_mass(sda10):
    model = sda10.build_pinocchio()
    moving = sum(model.inertias[j].mass for j in range(1, model.njoints))
    fixed = model.inertias[0].mass
    # stated in the generator: arms 2 x 29.5 kg + torso 40 kg move; 121 kg base is fixed
    assert moving == pytest.approx(99.0)
    assert fixed == pytest.approx(121.0)
    assert abs(moving + fixed - 220.0) <= 0.1 * 220.0


def test_baxter(baxter):
    assert baxter.nv == 14
    assert "head_pan" in baxter.locked_joints
    assert sum("finger" in j for j in baxter.locked_joints) == 4
    assert [baxter.joint_names[i] for i in baxter.groups["left"]] == [
        f"left_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
    ]
    assert baxter.groups["torso"] == ()
    assert baxter.limits.tau_max[baxter.index("left_s0")] == pytest.approx(50.0)
    assert baxter.limits.v_max[baxter.index("left_w2")] == pytest.approx(4.0)
    assert set(np.unique(baxter.mirror)) <= {-1.0, 1.0}


def test_baxter_arms_are_mirror_images(baxter, rng):
    dyn = da.Dynamics(baxter)
    left, right = np.array(baxter.groups["left"]), np.array(baxter.groups["right"])
    q = np.zeros(baxter.nv)
    q[left] = rng.uniform(-0.5, 0.5, size=7)
    q[right] = baxter.mirror * q[left]
    poses = dyn.tool_poses(q)
    # Baxter's URDF numbers are rounded per arm: mirror holds to a millimetre, not to 1e-12
    assert poses["left"][:3, 3] == pytest.approx(S @ poses["right"][:3, 3], abs=2e-3)


def test_planar_carrier(sda10_carrier, sda10):
    rob = sda10_carrier
    assert rob.nv == 18
    assert rob.joint_names[:3] == ("carrier_x", "carrier_y", "carrier_yaw")
    assert rob.groups["carrier"] == (0, 1, 2)
    assert rob.carrier == "planar"
    dyn, dyn0 = da.Dynamics(rob), da.Dynamics(sda10)
    q = np.zeros(rob.nv)
    q[0], q[1], q[2] = 0.5, -0.25, np.pi / 2
    p = dyn.tool_poses(q)["left"][:3, 3]
    p0 = dyn0.tool_poses(np.zeros(sda10.nv))["left"][:3, 3]
    rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert p == pytest.approx(rz @ p0 + [0.5, -0.25, 0.0], abs=1e-12)


def test_generic_urdf_groups_from_the_tree_and_locking(tmp_path):
    text = (generate_sda10.HERE / "sda10.urdf").read_text()
    text = text.replace("arm_left_", "l_").replace("arm_right_", "r_")
    path = tmp_path / "renamed.urdf"
    path.write_text(text)
    rob = da.load_robot(path)
    assert rob.nv == 15
    assert rob.joint_names[rob.groups["left"][0]] == "l_joint_1_s"
    assert rob.groups["torso"] == (rob.index("torso_joint_b1"),)
    # the tool frame is the deepest tool-named link on the main chain
    assert rob.tool_frames == {"left": "l_tcp", "right": "r_tcp"}
    # without a sidecar, a_max is estimated (tests/test_robot_limits_estimate.py) and said so
    assert set(rob.limit_sources["a_max"]) == {"estimate"}
    assert any(w.startswith("a_max estimated for 15 joint(s)") for w in rob.warnings)
    # naming only the arms locks the torso
    arms = da.load_robot(
        path,
        groups={
            "left": [rob.joint_names[i] for i in rob.groups["left"]],
            "right": [rob.joint_names[i] for i in rob.groups["right"]],
        },
    )
    assert arms.nv == 14 and arms.locked_joints == ("torso_joint_b1",)


def test_mjcf_robot(tmp_path):
    xml = """<mujoco model="two">
      <compiler angle="radian"/>
      <worldbody>
       <body name="base" pos="0 0 0">
        <body name="left_base" pos="0 0.3 1">
          <joint name="left_j1" type="hinge" axis="0 0 1" range="-2 2"/>
          <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
          <body name="left_tool" pos="0.3 0 0">
            <joint name="left_j2" type="hinge" axis="0 1 0" range="-2 2"/>
            <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" mass="0.5"/>
          </body>
        </body>
        <body name="right_base" pos="0 -0.3 1">
          <joint name="right_j1" type="hinge" axis="0 0 1" range="-2 2"/>
          <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
          <body name="right_tool" pos="0.3 0 0">
            <joint name="right_j2" type="hinge" axis="0 1 0" range="-2 2"/>
            <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" mass="0.5"/>
          </body>
        </body>
       </body>
      </worldbody>
    </mujoco>"""
    path = tmp_path / "two.xml"
    path.write_text(xml)
    (tmp_path / "two.limits.toml").write_text(
        "[joints]\n"
        + "".join(
            f"{n} = {{ v_max = 2.0, tau_max = 10.0 }}\n"
            for n in ("left_j1", "left_j2", "right_j1", "right_j2")
        )
    )
    rob = da.load_robot(path, tools={"left": "left_tool", "right": "right_tool"})
    assert rob.nv == 4 and rob.source_format == "mjcf"
    assert rob.mirror.tolist() == [-1.0, 1.0]
    assert rob.limits.q_max == pytest.approx([2.0] * 4)
    spec = rob.build_mjspec()
    assert spec.compile().nv == 4


# ------------------------------------------------------------------------------ bad input
def test_unknown_robot_lists_valid_names():
    with pytest.raises(da.ModelError, match="sda10.*baxter"):
        da.load_robot("ur5")


def test_missing_file():
    with pytest.raises(da.ModelError, match="not found.*nope.urdf"):
        da.load_robot("nope.urdf")


def test_no_arms_lists_joints(tmp_path):
    text = (generate_sda10.HERE / "sda10.urdf").read_text()
    text = text.replace("arm_left_", "port_").replace("arm_right_", "starboard_")
    path = tmp_path / "ship.urdf"
    path.write_text(text)
    with pytest.raises(
        da.ModelError, match="no two arms found.*port_gripper.*joints seen:.*port_joint_1_s"
    ):
        da.load_robot(path)


def test_unknown_carrier():
    with pytest.raises(da.ModelError, match="unknown carrier 'omni'.*planar"):
        da.load_robot("sda10", carrier="omni")


def test_malformed_urdf(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text("<robot><link name='a'></robot>")
    with pytest.raises(da.ModelError, match="bad.urdf.*not valid XML"):
        da.load_robot(path)


def test_inverted_limits_in_urdf(tmp_path):
    text = (generate_sda10.HERE / "sda10.urdf").read_text()
    old = '<limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="600"'
    assert old in text
    text = text.replace(old, '<limit lower="1" upper="-1" effort="600"')
    path = tmp_path / "inv.urdf"
    path.write_text(text)
    with pytest.raises(da.LimitsError, match="q_min must be < q_max.*torso_joint_b1"):
        da.load_robot(path)


def test_zero_velocity_limit_in_urdf(tmp_path):
    text = (generate_sda10.HERE / "sda10.urdf").read_text()
    text = text.replace('velocity="2.2689280275926285"', 'velocity="0"')
    path = tmp_path / "zero.urdf"
    path.write_text(text)
    with pytest.raises(da.LimitsError, match="torso_joint_b1. has velocity 0.*v_max must be > 0"):
        da.load_robot(path)


def _limits(**changes):
    base = {
        "q_min": [-1.0, -1.0],
        "q_max": [1.0, 1.0],
        "v_max": [1.0, 1.0],
        "a_max": [1.0, 1.0],
        "tau_max": [1.0, 1.0],
        "names": ("a", "b"),
    }
    base.update(changes)
    return da.JointLimits(**base)


def test_limits_ok():
    lim = _limits()
    assert lim.nv == 2
    assert lim.subset([1]).names == ("b",)
    with pytest.raises(ValueError):
        lim.q_min[0] = 5.0  # read-only


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"q_min": [1.0, -1.0]}, r"q_min must be < q_max; joint 'a' has q_min=1 >= q_max=1"),
        ({"v_max": [1.0, 0.0]}, r"v_max must be > 0; joint 'b' has v_max=0"),
        ({"a_max": [-2.0, 1.0]}, r"a_max must be > 0; joint 'a' has a_max=-2"),
        ({"tau_max": [1.0, -1.0]}, r"tau_max must be > 0; joint 'b'"),
        ({"q_max": [1.0, np.nan]}, r"q_max must be finite; entry 1 is nan"),
        ({"a_max": [np.nan, 1.0]}, r"a_max must be finite"),
        ({"v_max": [1.0]}, r"v_max must have length 2, got length 1"),
    ],
)
def test_limits_errors(changes, message):
    with pytest.raises(da.LimitsError, match=message):
        _limits(**changes)
    assert issubclass(da.LimitsError, ValueError)


# ------------------------------------------------------------- a path to a shipped description
SHIPPED_SDA10 = generate_sda10.HERE / "sda10.urdf"


def _same_setup(a, b):
    assert a.name == b.name and a.joint_names == b.joint_names
    for key in ("q_min", "q_max", "v_max", "a_max", "tau_max"):
        np.testing.assert_array_equal(getattr(a.limits, key), getattr(b.limits, key), key)
    np.testing.assert_array_equal(a.armature, b.armature)
    assert dict(a.groups) == dict(b.groups) and dict(a.tool_frames) == dict(b.tool_frames)
    assert set(a.poses) == set(b.poses)
    for pose in a.poses:
        np.testing.assert_array_equal(a.poses[pose], b.poses[pose])
    assert dict(a.limit_sources) == dict(b.limit_sources) and a.payload_kg == b.payload_kg
    assert a.warnings == b.warnings and a.description == b.description


@pytest.mark.parametrize("relative", [False, True])
def test_a_path_to_the_shipped_sda10_is_the_built_in(sda10, relative, monkeypatch):
    path = SHIPPED_SDA10
    if relative:  # as a new user types it, from the folder above
        monkeypatch.chdir(SHIPPED_SDA10.parent.parent)
        path = "descriptions/sda10.urdf"
    robot = da.load_robot(path)
    _same_setup(robot, sda10)
    assert set(robot.limit_sources["a_max"]) == {"sidecar"}  # nothing estimated
    assert robot.limits.a_max.min() == 1.5 and robot.limits.a_max.max() == 8.0
    assert not any("estimated" in w for w in robot.warnings)
    assert robot.decisions[0].startswith(str(path))
    assert "the shipped sda10 description: its limits from sda10.toml" in robot.describe()
    assert da.robot.loader.shipped_builtin(path) == "sda10"
    # arguments still win over the sidecar, as with the built-in name
    tools = ("arm_left_link_7_t", "arm_right_link_7_t")
    assert dict(da.load_robot(path, tools=tools).tool_frames) == dict(zip(("left", "right"), tools))


def test_a_copy_of_the_shipped_sda10_is_a_users_file(tmp_path, sda10):
    copy = tmp_path / "sda10.urdf"
    copy.write_text(SHIPPED_SDA10.read_text())
    assert da.robot.loader.shipped_builtin(copy) is None
    robot = da.load_robot(copy)
    assert set(robot.limit_sources["a_max"]) == {"estimate"}
    estimated = [w for w in robot.warnings if "a_max estimated for 15 joint(s)" in w]
    assert estimated and "give a_max in sda10.limits.toml" in estimated[0]
    assert not any("shipped" in d for d in robot.decisions)
    assert robot.limits.a_max.max() > 100  # the estimate, not the sidecar's 1.5 .. 8
    # with its own sidecar beside it, the sidecar's limits
    (tmp_path / "sda10.limits.toml").write_text(
        "[joints]\n" + "".join(f"{n} = {{ a_max = 2.5 }}\n" for n in robot.joint_names)
    )
    robot = da.load_robot(copy)
    assert set(robot.limit_sources["a_max"]) == {"sidecar"}
    np.testing.assert_array_equal(robot.limits.a_max, np.full(robot.nv, 2.5))
