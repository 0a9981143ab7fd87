"""The mobile carrier in use (paper eq. 2): the base drives and turns while the arms carry.

Known answers: the IK keeps the carrier exactly where it is told and holds the box's world
pose; the planned carrier joints move on the straight line between their stands with the
box's path parameter (a cubic spline through collinear knots is that line); in simulation the
box follows its world-frame line over the carry and the carrier joints are in every metric.
"""

import numpy as np
import pytest

import dualarm as da
from dualarm.planning.ik import DualArmIK, pose_error, pose_from_xyzrpy
from dualarm.scenario import load_scenario
from dualarm.tasks import build_handling_task

SCENARIO = "sda10-mobile"
CARRY_TOL_M = 1e-3  # the box's distance from its world-frame line over the carry
CARRY_SEGMENT = 1  # segments: lift, carry, lower


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(SCENARIO)


@pytest.fixture(scope="module")
def task(scenario):
    return build_handling_task(scenario)


def test_ik_holds_the_world_pose_with_the_carrier_where_it_is_told(scenario):
    robot = scenario.load_robot()
    section = scenario.task
    ik = DualArmIK(robot, pose_from_xyzrpy(section.grasp_left))
    carrier = robot.groups["carrier"]
    box = pose_from_xyzrpy(section.waypoints[1])
    stands = np.array([[0.0, 0.0, 0.0], [0.2, -0.1, 0.15]])
    seed = section.start_configuration(robot)
    result = ik.solve([box, box], seed, carrier=stands)
    np.testing.assert_array_equal(result.q[:, list(carrier)], stands)
    # the second solution moved the arms to make up for the base: same world pose of the box
    assert np.abs(result.q[1] - result.q[0]).max() > 0.05
    ik.configuration.update(ik._to_mujoco(result.q[1]))
    for side, target in ik.tool_targets(box).items():
        frame = robot.tool_frames[side]
        actual = ik.configuration.get_transform_frame_to_world(frame, "body").as_matrix()
        dp, dr = pose_error(target, actual)
        assert dp < 1e-4
        assert dr < np.deg2rad(0.01)


def test_planned_carrier_moves_on_its_line_with_the_path_parameter(scenario, task):
    idx = list(scenario.load_robot().groups["carrier"])
    stands = np.array(scenario.task.carrier_waypoints)
    ref = task.reference
    np.testing.assert_allclose(ref.waypoints[:, idx], stands, atol=1e-12)
    seg = ref.segments[CARRY_SEGMENT]
    tau = np.linspace(0.0, seg.duration, 41)
    u, _, _ = seg.path_parameter(tau)
    q = ref.sample(seg.t_start + tau).q[:, idx]
    line = np.outer(1.0 - u, stands[CARRY_SEGMENT]) + np.outer(u, stands[CARRY_SEGMENT + 1])
    np.testing.assert_allclose(q, line, atol=1e-12)
    # the carrier is planned within its limits like any joint (here another joint binds the
    # carry's duration: the carrier's reference peaks at 0.55 of its scaled a_max)
    a = ref.sample(seg.t_start + np.linspace(0.0, seg.duration, 2001)).a[:, idx]
    ratio = np.abs(a).max(axis=0) / (scenario.planner.accel_scale * ref.limits.a_max[idx])
    assert 0.3 < ratio.max() <= 1.0 + 1e-9


def test_bad_carrier_waypoints_are_config_errors():
    with pytest.raises(da.ConfigError, match="task.carrier_waypoints has 2 entries"):
        build_handling_task(
            load_scenario(SCENARIO, overrides={"task.carrier_waypoints": [[0, 0, 0], [0, 0, 0]]})
        )
    without = load_scenario(SCENARIO, overrides={"robot.carrier": "none"})
    with pytest.raises(da.ConfigError, match="task.carrier_waypoints needs a robot on the planar"):
        build_handling_task(without)
    far = [[0, 0, 0], [0, 0, 0], [9.0, 0, 0], [9.0, 0, 0]]
    message = r"task.carrier_waypoints\[2\]: carrier_x = 9 is outside its range \[-5, 5\]"
    with pytest.raises(da.ConfigError, match=message):
        build_handling_task(load_scenario(SCENARIO, overrides={"task.carrier_waypoints": far}))


@pytest.mark.slow
def test_box_follows_its_world_path_while_the_carrier_moves(scenario, task):
    res = da.simulate(scenario, controller="composite", seed=0)
    assert res.info.get("stop") is None
    seg = task.reference.segments[CARRY_SEGMENT]
    moving = (res.t >= seg.t_start) & (res.t <= seg.t_start + seg.duration)
    u, _, _ = seg.path_parameter(res.t[moving] - seg.t_start)
    w = np.array(scenario.task.waypoints)[:, :3]
    line = np.outer(1.0 - u, w[CARRY_SEGMENT]) + np.outer(u, w[CARRY_SEGMENT + 1])
    box = res.channels["box_pose"][moving, :3]
    assert np.linalg.norm(box - line, axis=1).max() < CARRY_TOL_M
    # the base did move under it: the carrier's executed travel over the carry
    idx = list(res.groups["carrier"])
    assert np.abs(res.q[moving][-1, idx] - res.q[moving][0, idx]).max() > 0.3
    # the carrier joints count in every metric, and have their own breakdown
    m = res.metrics
    for metric in ("tracking_error_max_rad", "accel_peak_ratio", "accel_limit_violations"):
        assert f"{metric}_carrier" in m
    assert m["accel_peak_ratio"] >= m["accel_peak_ratio_carrier"] > 0.5
    parts = sum(m[f"accel_limit_violations_{g}"] for g in res.groups)
    assert m["accel_limit_violations"] == parts


def test_per_group_gains_expand_on_the_robots_groups():
    from dualarm.control.base import per_group

    table = {"carrier": 1.0, "torso": 2.0, "left": 3.0, "right": 4.0}
    fixed = da.load_robot("sda10")
    assert per_group(table, "g", fixed) == [2.0] + [3.0] * 7 + [4.0] * 7
    mobile = da.load_robot("sda10", carrier="planar")
    assert per_group(table, "g", mobile) == [1.0] * 3 + [2.0] + [3.0] * 7 + [4.0] * 7
    with pytest.raises(da.ConfigError, match=r"g: robot 'sda10' has group\(s\) carrier not given"):
        per_group({"torso": 2.0, "left": 3.0, "right": 4.0}, "g", mobile)
    with pytest.raises(da.ConfigError, match=r"g: unknown group\(s\) 'wrist'; valid: carrier"):
        per_group({**table, "wrist": 1.0}, "g", fixed)
    with pytest.raises(da.ConfigError, match=r"g.left must be a finite number, got nan"):
        per_group({**table, "left": float("nan")}, "g", fixed)
    # through make_controller: the table is the per-joint vector it names
    by_group = da.make_controller("composite", mobile, 0.001, observer_bandwidth=table)
    by_joint = da.make_controller(
        "composite", mobile, 0.001, observer_bandwidth=per_group(table, "g", mobile)
    )
    q = np.zeros(mobile.nv)
    np.testing.assert_array_equal(
        by_group.compute(0.0, q, q, q + 0.01, q, q), by_joint.compute(0.0, q, q, q + 0.01, q, q)
    )
