"""Dual-arm IK with mink, checked by Pinocchio forward kinematics."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import dualarm as da
from dualarm.planning.ik import DualArmIK, pose_error, pose_from_xyzrpy, pose_to_xyzrpy


def forward_grasp(half_width=0.2):
    """Left gripper on the box's +y face, its axis pointing forward (+x of the box)."""
    left = np.eye(4)
    left[:3, :3] = Rotation.from_euler("y", 90, degrees=True).as_matrix()
    left[:3, 3] = [0.0, half_width, 0.0]
    return left


@pytest.fixture(scope="module")
def ik(sda10):
    return DualArmIK(sda10, forward_grasp())


def box_poses_in_front():
    rng = np.random.default_rng(7)
    poses = []
    for _ in range(12):
        x, y, z = rng.uniform([0.75, -0.15, 0.75], [1.0, 0.15, 1.05])
        poses.append([x, y, z, *rng.uniform([-0.15, -0.15, -0.4], [0.15, 0.15, 0.4])])
    return poses


def test_xyzrpy_round_trip():
    v = np.array([0.1, -0.2, 0.3, 0.4, -0.5, 0.6])
    pose = pose_from_xyzrpy(v)
    # URDF convention R = Rz(yaw) Ry(pitch) Rx(roll)
    rz, ry, rx = (
        Rotation.from_euler(a, v[k]).as_matrix() for a, k in (("z", 5), ("y", 4), ("x", 3))
    )
    assert pose[:3, :3] == pytest.approx(rz @ ry @ rx, abs=1e-14)
    assert pose_to_xyzrpy(pose) == pytest.approx(v, abs=1e-12)


def test_ik_round_trip_with_pinocchio_fk(sda10, ik):
    poses = box_poses_in_front()
    result = ik.solve(poses, sda10.pose("ready"))
    dyn = da.Dynamics(sda10)
    lim = sda10.limits
    for q, box in zip(result.q, poses):
        assert np.all(q >= lim.q_min) and np.all(q <= lim.q_max)
        tools = dyn.tool_poses(q)
        box_pose = pose_from_xyzrpy(box)
        for side in ("left", "right"):
            dp, dr = pose_error(box_pose @ ik.grasp[side], tools[side])
            assert dp <= 1e-4, f"{side}: {dp * 1e3:.3f} mm"
            assert np.rad2deg(dr) <= 0.05, f"{side}: {np.rad2deg(dr):.4f} deg"


def test_ik_is_continuous_along_a_path(sda10, ik):
    start = np.array([0.85, 0.0, 0.9, 0.0, 0.0, 0.0])
    path = [start + [0.0, 0.005 * k, 0.002 * k, 0.0, 0.0, 0.01 * k] for k in range(20)]
    result = ik.solve(path, sda10.pose("ready"))
    steps = np.abs(np.diff(result.q, axis=0)).max(axis=1)
    assert steps.max() < 0.1  # rad per 5 mm / 0.6 deg box step: no branch jumps


def test_mirror_grasp_gives_mirror_image_joints(sda10, ik):
    """A box symmetric about the robot's x-z plane is held with mirror-image joint angles."""
    result = ik.solve([[0.85, 0.0, 0.95, 0.0, 0.1, 0.0]], sda10.pose("ready"))
    q = result.q[0]
    left, right = np.array(sda10.groups["left"]), np.array(sda10.groups["right"])
    assert q[right] == pytest.approx(sda10.mirror * q[left], abs=1e-5)
    # the right grasp is the reflected left grasp (turned 180 deg about the SDA10's tool z)
    g_r = ik.grasp["right"]
    assert g_r[:3, 3] == pytest.approx([0.0, -0.2, 0.0])
    assert g_r[:3, 2] == pytest.approx([1.0, 0.0, 0.0], abs=1e-12)


def test_unreachable_pose_names_waypoint_and_residual(sda10, ik):
    poses = [[0.9, 0.0, 0.9, 0, 0, 0], [2.5, 0.0, 1.0, 0, 0, 0]]
    with pytest.raises(
        da.UnreachablePose, match=r"box waypoint 1 .* residual [\d.]+ mm and [\d.]+ deg"
    ):
        ik.solve(poses, sda10.pose("ready"))


def test_bad_seed(sda10, ik):
    seed = np.zeros(sda10.nv)
    seed[0] = 4.0
    with pytest.raises(da.ConfigError, match=r"q_seed\[0\] \(torso_joint_b1\) = 4 is outside"):
        ik.solve([[0.6, 0.0, 1.0, 0, 0, 0]], seed)
    with pytest.raises(da.ConfigError, match="q_seed must have length 15"):
        ik.solve([[0.6, 0.0, 1.0, 0, 0, 0]], np.zeros(3))
    with pytest.raises(da.ConfigError, match="must be finite"):
        ik.solve([[0.6, 0.0, np.nan, 0, 0, 0]], np.zeros(sda10.nv))


def test_carrier_is_frozen(sda10_carrier):
    ik = DualArmIK(sda10_carrier, forward_grasp())
    seed = sda10_carrier.pose("ready")
    seed[:3] = [0.3, -0.2, 0.1]
    result = ik.solve([[1.2, -0.1, 0.9, 0.0, 0.0, 0.1]], seed)
    assert result.q[0, :3] == pytest.approx(seed[:3], abs=1e-9)
    assert result.position_error_m.max() <= 1e-4
