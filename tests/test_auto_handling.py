"""The auto-handling task: box, mass, waypoints and gains derived from any loaded robot."""

import numpy as np
import pytest

import dualarm as da
from dualarm.planning.ik import pose_error
from dualarm.run import prepare_run
from dualarm.scenario import read_gains
from dualarm.tasks import build_task
from dualarm.tasks.auto_handling import (
    AutoHandlingSection,
    AutoHandlingTask,
    comfortable_pose,
    plan_auto_handling,
)
from test_robot_tree import joint, link, robot, write

G = 9.81


@pytest.fixture(scope="module")
def plans():
    section = AutoHandlingSection()
    out = {}
    for name in ("sda10", "talos", "tiago_pro"):
        rob = da.load_robot(name)
        out[name] = (rob, plan_auto_handling(rob, section))
    return out


@pytest.mark.parametrize("name", ["sda10", "talos", "tiago_pro"])
def test_waypoints_within_limits_and_grasps_held(plans, name):
    rob, plan = plans[name]
    margin = AutoHandlingSection().limit_margin
    q = plan.trajectory.waypoints
    assert q.shape == (4, rob.nv)
    assert np.all(q >= rob.limits.q_min + margin - 1e-9)
    assert np.all(q <= rob.limits.q_max - margin + 1e-9)
    dyn = da.Dynamics(rob)
    for k in range(4):
        tools = dyn.tool_poses(q[k])
        for side in ("left", "right"):
            target = plan.box_waypoints[k] @ plan.grasp[side]
            dp, dr = pose_error(target, tools[side])
            assert dp <= 1e-4, f"{name} waypoint {k} {side}: {dp * 1e3:.3f} mm"
            assert dr <= np.deg2rad(0.01)


@pytest.mark.parametrize("name", ["sda10", "talos", "tiago_pro"])
def test_box_is_the_tool_distance_at_the_comfortable_pose(plans, name):
    rob, plan = plans[name]
    tools = da.Dynamics(rob).tool_poses(plan.q_comfort)
    width = np.linalg.norm(tools["left"][:3, 3] - tools["right"][:3, 3])
    assert plan.box.size_m == pytest.approx((0.6 * width, width, 0.5 * width), rel=1e-12)
    # the pick waypoint is the comfortable pose's box: the grasps hold there already
    for side in ("left", "right"):
        assert plan.box_waypoints[0] @ plan.grasp[side] == pytest.approx(tools[side], abs=1e-12)
    # lift straight up, carry toward the left (the box's +y), lower again
    lift = plan.box_waypoints[1][:3, 3] - plan.box_waypoints[0][:3, 3]
    carry = plan.box_waypoints[2][:3, 3] - plan.box_waypoints[1][:3, 3]
    assert lift[:2] == pytest.approx([0.0, 0.0], abs=1e-12) and lift[2] > 0.0
    assert carry @ plan.box_waypoints[0][:3, 1] == pytest.approx(np.linalg.norm(carry))
    assert plan.box_waypoints[3][:3, 3] == pytest.approx(plan.box_waypoints[2][:3, 3] - lift)


def capacity_kg(rob, q):
    """The static capacity at q, from its definition: the two tools share the box's weight."""
    dyn = da.Dynamics(rob)
    headroom = rob.limits.tau_max - np.abs(dyn.gravity(q))
    lever = np.abs(dyn.frame_jacobian(q, "left")[2]) + np.abs(dyn.frame_jacobian(q, "right")[2])
    return 2.0 * min(h / c for h, c in zip(headroom, lever) if c > 1e-9) / G, lever


def test_box_mass_from_the_rated_payload(plans):
    rob, _ = plans["sda10"]
    assert rob.payload_kg == 10.0
    plan = plan_auto_handling(rob, AutoHandlingSection(payload_fraction=0.2))
    assert plan.box.mass_kg == pytest.approx(0.2 * 2 * 10.0)
    assert plan.mass_rule == "box mass 4 kg: 0.2 of both arms' rated payload (10 kg each)"


def test_rated_payload_capped_by_what_the_torque_limits_hold(plans):
    rob, plan = plans["talos"]
    capacity, _ = capacity_kg(rob, plan.q_comfort)
    assert 0.25 * capacity < 0.5 * 2 * rob.payload_kg  # Talos's URDF wrist torques are low
    assert plan.box.mass_kg == pytest.approx(0.25 * capacity, rel=1e-12)
    assert "less than 0.5 of both arms' rated payload (6 kg each)" in plan.mass_rule


def test_box_mass_from_the_static_capacity(plans):
    rob, plan = plans["tiago_pro"]
    assert rob.payload_kg is None
    capacity, lever = capacity_kg(rob, plan.q_comfort)
    assert plan.box.mass_kg == pytest.approx(0.25 * capacity, rel=1e-12)
    # holding that box's weight on both tools stays within every joint's torque
    tau = np.abs(da.Dynamics(rob).gravity(plan.q_comfort)) + 0.5 * plan.box.mass_kg * G * lever
    assert np.all(tau <= rob.limits.tau_max)


def test_given_box_mass_is_kept(plans):
    rob, _ = plans["talos"]
    plan = plan_auto_handling(rob, AutoHandlingSection(box_mass_kg=2.5))
    assert plan.box.mass_kg == 2.5


def short_arms_urdf():
    """Two 2-link arms of 0.1 m, their shoulders 2 m apart: no box fits between them."""
    parts = [link("base", 10.0)]
    for side, y in (("left", 1.0), ("right", -1.0)):
        parts += [
            link(f"{side}_l1", 0.5, "0.05 0 0"),
            link(f"{side}_l2", 0.5, "0.05 0 0"),
            link(f"{side}_hand", 0.1),
            joint(f"{side}_j1", "base", f"{side}_l1", f"0 {y} 1", "0 0 1"),
            joint(f"{side}_j2", f"{side}_l1", f"{side}_l2", "0.05 0 0", "0 1 0"),
            joint(f"{side}_j3", f"{side}_l2", f"{side}_hand", "0.05 0 0", "1 0 0"),
        ]
    return robot("short_arms", parts)


def test_arms_too_short_for_any_box(tmp_path):
    rob = da.load_robot(write(tmp_path, "short_arms", short_arms_urdf()))
    with pytest.raises(
        da.UnreachablePose,
        match=r"arms of robot 'short_arms' are too short for "
        r"any box: they reach 0.1 m from shoulders 2 m apart",
    ):
        comfortable_pose(rob)
    with pytest.raises(da.UnreachablePose, match="too short for any box"):
        plan_auto_handling(rob, AutoHandlingSection())


def test_scenario_runs_on_a_urdf_path_and_warns_of_default_gains(plans):
    rob, _ = plans["talos"]
    path = str(rob.description_path)
    scn = da.load_scenario("auto-handling", overrides={"robot.name": path})
    task = build_task(scn)
    assert isinstance(task, AutoHandlingTask)
    # the path of a shipped description loads as that robot: the built-in talos, its sidecar
    assert task.robot.name == "talos"
    np.testing.assert_array_equal(task.robot.limits.a_max, rob.limits.a_max)
    assert task.robot.groups["torso"] and len(task.robot.groups["left"]) == 7
    assert task.gains_path is None
    assert task.controller_gains("pid", None) == {}
    assert task.info()["warnings"] == [
        "no tuned pid gains for robot 'talos' (no gains file): the controller's "
        "default rule, scaled by the robot's inertia, is used"
    ]
    assert task.info()["kind"] == "auto_handling"


def test_gains_come_from_the_robots_gains_file(plans):
    rob, plan = plans["sda10"]
    task = AutoHandlingTask(rob, plan, grip_force_limit_n=1000.0)
    assert task.gains_path.name == "sda10-gains.toml"
    gains_file = read_gains(task.gains_path)
    gains = task.controller_gains("composite", gains_file)
    assert gains == gains_file.controllers["composite"]
    assert gains["lam"] == 20.0 and gains["k"] == 4.0
    assert task.warnings == []
    assert task.controller_gains("slotine_li", gains_file) == {}
    assert "no tuned slotine_li gains for robot 'sda10' (sda10-gains.toml)" in task.warnings[0]
    # run.py merges them under the scenario's own keys and the call's
    setup = prepare_run(
        da.load_scenario("auto-handling"), "composite", task=task, controller_params={"k": 5.0}
    )
    assert setup.controller.params.lam == 20.0 and setup.controller.params.k == 5.0
    other = read_gains(task.gains_path.with_name("baxter-gains.toml"))
    with pytest.raises(da.ConfigError, match="is for robot 'baxter', not 'sda10'"):
        task.controller_gains("composite", other)


def test_unknown_task_key_is_a_config_error():
    with pytest.raises(da.ConfigError, match="task.lift_m"):
        da.load_scenario("auto-handling", overrides={"task.lift_m": 0.2})


@pytest.mark.slow
def test_auto_handling_runs_and_places_the_box_on_talos(plans):
    rob, _ = plans["talos"]
    scn = da.load_scenario("auto-handling", overrides={"robot.name": "talos"})
    res = da.simulate(scn, controller="composite", seed=0)
    assert res.info["completed"]
    assert res.info["task"]["kind"] == "auto_handling"
    assert res.info["task"]["box_mass_kg"] == pytest.approx(plans["talos"][1].box.mass_kg)
    # placed within the scenario's success tolerance, the torque never saturated
    assert res.metrics["object_position_error_final_m"] <= scn.success.position_tol_m
    assert res.metrics["torque_saturation_fraction"] == 0.0
    assert res.q.shape[1] == rob.nv
