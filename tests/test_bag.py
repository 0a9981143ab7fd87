"""The run bag: written by a loop hook, read back with rosbags, equal to the SimResult."""

import gc

import numpy as np
import pytest
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

import dualarm as da
from dualarm._ros import McapBag, RosMessages
from dualarm.errors import HookError
from dualarm.scenario import load_scenario
from dualarm.sim.bag import BAG_TOPICS, BagHook
from dualarm.sim.loop import Hook
from dualarm.tasks import build_task

SHORT = {
    "task.waypoints": [[0.85, 0.0, 0.80, 0, 0, 0], [0.85, 0.0, 0.90, 0, 0, 0]],
    "task.dwell_s": [0.2, 0.3],
    "task.segment_duration_s": [2.0],
    "timing.settle_s": 0.2,
}


@pytest.fixture(scope="module")
def short_handling():
    scn = load_scenario("paper-nominal").with_overrides(SHORT)
    return scn, build_task(scn)


@pytest.fixture(scope="module")
def run_and_bag(short_handling, tmp_path_factory):
    scn, task = short_handling
    path = tmp_path_factory.mktemp("bag") / "run.mcap"
    res = da.simulate(scn, "pid", task=task, hooks=[BagHook(path)])
    store = get_typestore(Stores.ROS2_HUMBLE)
    topics, messages = {}, {}
    with Reader(path) as reader:
        for conn in reader.connections:
            topics[conn.topic] = (conn.msgtype, conn.msgcount)
        for conn, stamp, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            messages.setdefault(conn.topic, []).append((stamp, msg))
    return res, topics, messages


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _stamps(items):
    log = np.array([s for s, _ in items])
    header = np.array([_ns(m.header.stamp) for _, m in items])
    np.testing.assert_array_equal(log, header)  # log time = header stamp
    return log


def test_bag_topics_and_counts(run_and_bag):
    res, topics, _ = run_and_bag
    n = len(res.t)
    assert n == 2500  # 2.5 s at 1 kHz
    expected = {f"/dualarm/{k}": (t, n) for k, t in BAG_TOPICS.items()}
    expected |= {
        "/dualarm/box_pose": ("geometry_msgs/msg/PoseStamped", n),
        "/dualarm/tool_pos_left": ("geometry_msgs/msg/PointStamped", n),
        "/dualarm/tool_pos_right": ("geometry_msgs/msg/PointStamped", n),
        "/dualarm/wrench_left": ("geometry_msgs/msg/WrenchStamped", n),
        "/dualarm/wrench_right": ("geometry_msgs/msg/WrenchStamped", n),
        "/dualarm/table_force": ("geometry_msgs/msg/Vector3Stamped", n),
    }
    assert topics == expected
    assert set(res.channels) == {t.rsplit("/", 1)[1] for t in expected} - set(BAG_TOPICS)


def test_bag_stamps_are_simulated_time(run_and_bag):
    res, _, messages = run_and_bag
    end = np.rint(res.t * 1e9).astype(np.int64)  # (k + 1) dt: the state after period k
    start = np.arange(len(res.t), dtype=np.int64) * round(res.control_dt_s * 1e9)  # k dt
    np.testing.assert_array_equal(end - start, round(res.control_dt_s * 1e9))
    for topic, items in messages.items():
        measured_or_commanded = topic in ("/dualarm/joint_states_measured", "/dualarm/torque")
        np.testing.assert_array_equal(_stamps(items), start if measured_or_commanded else end)


def test_bag_joint_values_equal_the_result(run_and_bag):
    res, _, messages = run_and_bag
    names = list(res.joint_names)
    pairs = {
        "joint_states": (("position", res.q), ("velocity", res.v)),
        "joint_states_measured": (("position", res.q_meas), ("velocity", res.v_meas)),
        "torque": (("effort", res.tau),),
    }
    for topic, fields in pairs.items():
        items = messages[f"/dualarm/{topic}"]
        assert all(m.name == names for _, m in items)
        for field, want in fields:
            np.testing.assert_array_equal(np.array([getattr(m, field) for _, m in items]), want)
    ref = [m for _, m in messages["/dualarm/reference"]]
    assert all(m.joint_names == names and len(m.points) == 1 for m in ref)
    for field, want in (
        ("positions", res.q_ref),
        ("velocities", res.v_ref),
        ("accelerations", res.a_ref),
    ):
        np.testing.assert_array_equal(np.array([getattr(m.points[0], field) for m in ref]), want)


def test_bag_channel_values_equal_the_result(run_and_bag):
    res, _, messages = run_and_bag
    pose = [m for _, m in messages["/dualarm/box_pose"]]
    got = np.array(
        [
            [
                p.pose.position.x,
                p.pose.position.y,
                p.pose.position.z,
                p.pose.orientation.w,
                p.pose.orientation.x,
                p.pose.orientation.y,
                p.pose.orientation.z,
            ]
            for p in pose
        ]
    )
    np.testing.assert_array_equal(got, res.channels["box_pose"])
    assert {p.header.frame_id for p in pose} == {"world"}
    for side in ("left", "right"):
        w = [m.wrench for _, m in messages[f"/dualarm/wrench_{side}"]]
        got = np.array(
            [[x.force.x, x.force.y, x.force.z, x.torque.x, x.torque.y, x.torque.z] for x in w]
        )
        np.testing.assert_array_equal(got, res.channels[f"wrench_{side}"])
        pts = [m.point for _, m in messages[f"/dualarm/tool_pos_{side}"]]
        np.testing.assert_array_equal(
            np.array([[p.x, p.y, p.z] for p in pts]), res.channels[f"tool_pos_{side}"]
        )
    force = [m.vector for _, m in messages["/dualarm/table_force"]]
    np.testing.assert_array_equal(
        np.array([[f.x, f.y, f.z] for f in force]), res.channels["table_force"]
    )
    # the lift is in the bag: the grippers take the box's weight off the table
    assert abs(res.channels["table_force"][-1, 2]) < 1e-6 < res.channels["table_force"][0, 2]


class _Boom(Hook):
    def on_step(self, episode, step):
        if step.k == 10:
            raise RuntimeError("boom")


def test_a_run_that_raises_leaves_no_bag(short_handling, tmp_path):
    scn, task = short_handling
    with pytest.raises(HookError, match="boom"):
        da.simulate(scn, "pid", task=task, hooks=[BagHook(tmp_path / "run.mcap"), _Boom()])
    gc.collect()
    assert not list(tmp_path.iterdir())


def test_bag_hook_checks_its_arguments(tmp_path):
    with pytest.raises(da.ConfigError, match="must end in .mcap"):
        BagHook(tmp_path / "run.bag")
    with pytest.raises(da.ConfigError, match="prefix must start with '/'"):
        BagHook(tmp_path / "run.mcap", prefix="dualarm")


def test_simulate_cli_writes_the_bag(tmp_path):
    from typer.testing import CliRunner

    from dualarm.cli import app

    path = tmp_path / "run.mcap"
    sets = [f"{k}={v}" for k, v in SHORT.items()]
    args = ["simulate", "paper-nominal", "--controller", "pid", "--bag", str(path)]
    result = CliRunner().invoke(app, args + [x for s in sets for x in ("--set", s)])
    assert result.exit_code == 0, result.output
    assert f"wrote {path}" in result.output.replace("\n", "")
    with Reader(path) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts["/dualarm/joint_states"] == counts["/dualarm/box_pose"] == 2500


def test_bag_of_a_free_tracking_run(tmp_path):
    # a waypoint path's reference (PathTrajectory) samples as non-contiguous views
    scn = load_scenario("sda10-free-tracking").with_overrides(
        {
            "task.waypoints": ["ready", "home"],
            "task.segment_duration_s": [1.5],
            "task.dwell_s": 0.0,
            "timing.settle_s": 0.1,
        }
    )
    res = da.simulate(scn, "pid", hooks=[BagHook(tmp_path / "ft.mcap")])
    store = get_typestore(Stores.ROS2_HUMBLE)
    with Reader(tmp_path / "ft.mcap") as reader:
        counts = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        ref = [
            store.deserialize_cdr(raw, c.msgtype)
            for c, _, raw in reader.messages()
            if c.topic == "/dualarm/reference"
        ]
    n = len(res.t)
    assert counts["/dualarm/tool_pos_left"] == ("geometry_msgs/msg/PointStamped", n)
    assert set(counts) == {f"/dualarm/{k}" for k in (*BAG_TOPICS, *res.channels)}
    np.testing.assert_array_equal(np.array([m.points[0].positions for m in ref]), res.q_ref)


def test_a_message_on_an_undeclared_topic_is_a_config_error(tmp_path):
    bag = McapBag(tmp_path / "b.mcap", RosMessages()).open()
    bag.add_topic("/a", "sensor_msgs/msg/JointState")
    msg = bag.messages.joint_state(0, ["j"], [0.0], [0.0])
    with pytest.raises(
        da.ConfigError,
        match=r"topic '/nope' is not in the bag; declared: /a \(add_topic first\)",
    ):
        bag.write("/nope", 0, msg)
    bag.abort()
    assert list(tmp_path.iterdir()) == []
