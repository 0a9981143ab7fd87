"""Box paths keep the closed chain: both tools stay on the box along the whole motion."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import dualarm as da
from dualarm.planning.ik import DualArmIK, pose_error, pose_from_xyzrpy
from dualarm.planning.path import plan_path
from dualarm.planning.task_path import plan_box_path

WAYPOINTS = [
    [0.85, 0.0, 0.80, 0, 0, 0],
    [0.85, 0.0, 1.05, 0, 0, 0],
    [0.60, 0.60, 1.05, 0, 0, 0.785],
]


@pytest.fixture(scope="module")
def ik(sda10):
    grasp = np.eye(4)
    grasp[:3, :3] = Rotation.from_euler("y", 90, degrees=True).as_matrix()
    grasp[:3, 3] = [0.0, 0.2, 0.0]
    return DualArmIK(sda10, grasp)


def grasp_drift(dyn, ik, q):
    poses = dyn.tool_poses(q)
    rel = np.linalg.inv(poses["left"]) @ poses["right"]
    rel0 = np.linalg.inv(ik.grasp["left"]) @ ik.grasp["right"]
    return pose_error(rel0, rel)


def test_box_path_keeps_the_grasp_where_joint_interpolation_does_not(sda10, ik):
    dyn = da.Dynamics(sda10)
    traj = plan_box_path(ik, WAYPOINTS, sda10.pose("ready"), sda10.limits, dwell=0.5)
    ts = np.linspace(0.0, traj.duration, 301)
    drift = np.array([grasp_drift(dyn, ik, q) for q in traj.sample(ts).q])
    assert drift[:, 0].max() < 5e-5  # 0.05 mm
    assert np.rad2deg(drift[:, 1].max()) < 0.01
    # joint-space interpolation between the same IK solutions breaks the grasp by centimetres
    joint = plan_path(traj.waypoints, sda10.limits, dwell=0.5)
    ts = np.linspace(0.0, joint.duration, 301)
    drift_joint = np.array([grasp_drift(dyn, ik, q) for q in joint.sample(ts).q])
    assert drift_joint[:, 0].max() > 0.01


def test_box_path_limits_endpoints_and_least_duration(sda10, ik):
    lim = sda10.limits
    traj = plan_box_path(ik, WAYPOINTS, sda10.pose("ready"), lim, dwell=0.0, accel_scale=0.8)
    ts = np.linspace(0.0, traj.duration, 20001)
    q, v, a = traj.sample(ts)
    assert np.all(np.abs(v) <= lim.v_max * (1 + 1e-6))
    assert np.all(np.abs(a) <= 0.8 * lim.a_max * (1 + 1e-6))
    # the least duration is tight: some joint reaches its velocity or acceleration bound
    use = np.maximum(np.abs(v).max(0) / lim.v_max, np.abs(a).max(0) / (0.8 * lim.a_max))
    assert use.max() == pytest.approx(1.0, abs=1e-6)
    # rest at the waypoints, exactly on the IK solutions
    for t_end, q_wp in zip(np.cumsum(traj.segment_durations), traj.waypoints[1:]):
        qs, vs, _ = traj.sample(t_end)
        assert qs == pytest.approx(q_wp, abs=1e-12)
        assert np.abs(vs).max() < 1e-12
    # velocity is the derivative of position (finite differences)
    h = 1e-6
    t_mid = 0.3 * traj.segment_durations[0]
    dq = (traj.sample(t_mid + h).q - traj.sample(t_mid - h).q) / (2 * h)
    assert dq == pytest.approx(traj.sample(t_mid).v, abs=1e-6)
    dv = (traj.sample(t_mid + h).v - traj.sample(t_mid - h).v) / (2 * h)
    assert dv == pytest.approx(traj.sample(t_mid).a, abs=1e-5)


def test_box_path_given_duration_too_short(sda10, ik):
    with pytest.raises(
        da.InfeasibleTrajectory,
        match=r"segment 0 .* too short for joint .* shortest feasible duration",
    ):
        plan_box_path(ik, WAYPOINTS[:2], sda10.pose("ready"), sda10.limits, durations=[0.05])


def test_box_path_follows_the_straight_box_line(sda10, ik):
    dyn = da.Dynamics(sda10)
    traj = plan_box_path(ik, WAYPOINTS[:2], sda10.pose("ready"), sda10.limits, durations=[4.0])
    start, goal = pose_from_xyzrpy(WAYPOINTS[0]), pose_from_xyzrpy(WAYPOINTS[1])
    for t in np.linspace(0.0, 4.0, 17):
        box = dyn.tool_poses(traj.sample(t).q)["left"] @ np.linalg.inv(ik.grasp["left"])
        p = box[:3, 3]
        # on the segment between start and goal (a vertical lift here)
        assert p[:2] == pytest.approx(start[:3, 3][:2], abs=5e-5)
        assert start[2, 3] - 5e-5 <= p[2] <= goal[2, 3] + 5e-5
