"""Plan export: the cubic a controller rebuilds, the goal's checks, and the three file formats.

Read back with the libraries a ROS user has: the YAML goal is built into a real
FollowJointTrajectory goal message (rosbags' typestore, the control_msgs definitions below,
unknown fields rejected as ``ros2 action send_goal`` rejects them) and serialised; the MCAP
file is read with rosbags' reader. The controller's cubic is rebuilt independently with
scipy's CubicHermiteSpline.
"""

import csv
import dataclasses
import sys

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import Nodetype
from scipy.interpolate import CubicHermiteSpline

import dualarm as da
from dualarm.planning.export import PLAN_TOPIC, goal_dict
from dualarm.planning.export_cubic import (
    cubic_position_extrema,
    cubic_segments,
    cubic_velocity_extrema,
)
from dualarm.planning.export_points import ExportPoints, check_goal
from dualarm.tasks.registry import build_task

# control_msgs (Jazzy) definitions of the goal and its tolerances, as the action server has them
CONTROL_MSGS = {
    "control_msgs/msg/JointTolerance": (
        "string name\nfloat64 position\nfloat64 velocity\nfloat64 acceleration\n"
    ),
    "control_msgs/msg/JointComponentTolerance": (
        "string joint_name\nuint16 component\nfloat64 position\nfloat64 velocity\n"
        "float64 acceleration\n"
    ),
    "control_msgs/action/FollowJointTrajectory_Goal": (
        "trajectory_msgs/JointTrajectory trajectory\n"
        "trajectory_msgs/MultiDOFJointTrajectory multi_dof_trajectory\n"
        "control_msgs/JointTolerance[] path_tolerance\n"
        "control_msgs/JointComponentTolerance[] component_path_tolerance\n"
        "control_msgs/JointTolerance[] goal_tolerance\n"
        "control_msgs/JointComponentTolerance[] component_goal_tolerance\n"
        "builtin_interfaces/Duration goal_time_tolerance\n"
    ),
}
GOAL = "control_msgs/action/FollowJointTrajectory_Goal"


@pytest.fixture(scope="module")
def store():
    ts = get_typestore(Stores.ROS2_HUMBLE)
    for name, text in CONTROL_MSGS.items():
        ts.register(get_types_from_msg(text, name))
    return ts


def _build(ts, msgtype, data):
    """``data`` (YAML) as a message of ``msgtype``: every key must be a field (strict)."""
    fields = dict(ts.fielddefs[msgtype][1])
    unknown = set(data) - set(fields)
    assert not unknown, f"{msgtype} has no field(s) {unknown}"
    cls = ts.types[msgtype]
    values = {}
    for name, (kind, detail) in fields.items():
        if name not in data:
            values[name] = _default(ts, kind, detail)
        elif kind == Nodetype.NAME:
            values[name] = _build(ts, detail, data[name])
        elif kind == Nodetype.SEQUENCE and detail[0][0] == Nodetype.NAME:
            values[name] = [_build(ts, detail[0][1], item) for item in data[name]]
        elif kind == Nodetype.SEQUENCE and detail[0][1][0] == "float64":
            assert all(isinstance(x, float) for x in data[name]), name
            values[name] = np.array(data[name], dtype=np.float64)
        else:
            values[name] = data[name]
    return cls(**values)


def _default(ts, kind, detail):
    if kind == Nodetype.NAME:
        return _build(ts, detail, {})
    if kind == Nodetype.SEQUENCE:
        return np.zeros(0) if detail[0][0] == Nodetype.BASE and detail[0][1][0] == "float64" else []
    return {"string": ""}.get(detail[0], 0) if kind == Nodetype.BASE else 0


@pytest.fixture(scope="module")
def sda10():
    return da.load_robot("sda10")


@pytest.fixture(scope="module")
def handling_reference():
    """The SDA10 handling scenario's planned path (paper-fast-nominal's reference)."""
    return build_task(da.load_scenario("paper-fast-nominal")).reference


def _ns(duration):
    return duration.sec * 1_000_000_000 + duration.nanosec


def _assert_points_equal(names, times_ns, q, v, points):
    assert tuple(names) == points.names
    np.testing.assert_array_equal(times_ns, points.t_ns)
    np.testing.assert_array_equal(q, points.q)
    np.testing.assert_array_equal(v, points.v)


def test_yaml_goal_is_a_follow_joint_trajectory_goal_equal_to_the_resampled_points(
    tmp_path, store, sda10, handling_reference
):
    rep = da.export_trajectory(
        handling_reference,
        tmp_path / "plan.yaml",
        goal_tolerance_rad=0.02,
        goal_time_tolerance_s=1.25,
    )
    data = yaml.safe_load((tmp_path / "plan.yaml").read_text())
    goal = _build(store, GOAL, data)
    # a complete message: it serialises and reads back
    goal = store.deserialize_cdr(store.serialize_cdr(goal, GOAL), GOAL)
    traj = goal.trajectory
    assert tuple(traj.joint_names) == sda10.joint_names  # every joint of every group, in order
    _assert_points_equal(
        traj.joint_names,
        [_ns(p.time_from_start) for p in traj.points],
        [p.positions for p in traj.points],
        [p.velocities for p in traj.points],
        rep.points,
    )
    assert all(p.accelerations.size == 0 for p in traj.points)  # the controller's cubic
    assert [t.name for t in goal.goal_tolerance] == list(sda10.joint_names)
    assert {t.position for t in goal.goal_tolerance} == {0.02}
    assert _ns(goal.goal_time_tolerance) == 1_250_000_000
    assert goal.path_tolerance == []


def test_mcap_holds_the_plan_as_one_joint_trajectory(tmp_path, store, handling_reference):
    rep = da.export_trajectory(handling_reference, tmp_path / "plan.mcap", robot_format="jtc")
    with Reader(tmp_path / "plan.mcap") as reader:
        assert [(c.topic, c.msgtype, c.msgcount) for c in reader.connections] == [
            (PLAN_TOPIC, "trajectory_msgs/msg/JointTrajectory", 1)
        ]
        ((conn, stamp, raw),) = list(reader.messages())
    msg = store.deserialize_cdr(raw, conn.msgtype)
    assert stamp == 0
    _assert_points_equal(
        msg.joint_names,
        [_ns(p.time_from_start) for p in msg.points],
        [p.positions for p in msg.points],
        [p.velocities for p in msg.points],
        rep.points,
    )
    assert list(tmp_path.iterdir()) == [tmp_path / "plan.mcap"]  # no temporary folder left


def test_csv_has_one_row_per_point(tmp_path, sda10):
    traj = da.plan_synchronized(sda10.pose("home"), sda10.pose("ready"), sda10.limits)
    rep = da.export_trajectory(traj, tmp_path / "plan.csv")
    with open(tmp_path / "plan.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    names = sda10.joint_names
    assert rows[0] == [
        "time_from_start_s",
        *(f"q__{n}" for n in names),
        *(f"v__{n}" for n in names),
    ]
    values = np.array(rows[1:], dtype=float)
    assert values.shape == (len(rep.points), 1 + 2 * len(names))
    np.testing.assert_array_equal(np.rint(values[:, 0] * 1e9).astype(np.int64), rep.points.t_ns)
    np.testing.assert_array_equal(values[:, 1 : 1 + len(names)], rep.points.q)
    np.testing.assert_array_equal(values[:, 1 + len(names) :], rep.points.v)


def test_a_bang_bang_move_needs_three_points(sda10, tmp_path):
    # min_accel rest to rest is +a then -a: two quadratics, each a cubic Hermite exactly; the
    # middle point is put at the acceleration's jump (to the nanosecond), so the fit is exact
    traj = da.plan_synchronized(sda10.pose("home"), sda10.pose("ready"), sda10.limits)
    rep = da.export_trajectory(traj, tmp_path / "p.yaml")
    assert len(rep.points) == 3
    t1 = traj.switch_times[0].max()
    assert 0 <= rep.points.t_ns[1] - t1 * 1e9 <= 1.0  # the first nanosecond at or after it
    t = np.linspace(0.0, traj.duration, 20001)
    spline = CubicHermiteSpline(rep.points.t_s, rep.points.q, rep.points.v)
    err = np.abs(spline(t) - traj.sample(t).q).max(axis=0)
    # what is left is the time resolution: the last point is up to 1 ns after the plan's end
    # (where it holds the goal), which stretches the second cubic by ~1e-9 s of 0.68 s
    assert (err <= rep.error_bound_rad).all() and err.max() < 2e-9


@pytest.mark.parametrize("mode", ["min_accel", "fixed_accel"])
def test_plans_near_a_max_export_with_points_at_the_switches(sda10, tmp_path, mode):
    # a cubic across an acceleration jump from +0.99 a_max to -0.99 a_max overshoots a_max;
    # with a point at every switch time each cubic fits one constant-acceleration piece
    lim = sda10.limits
    traj = da.plan_synchronized(
        sda10.pose("home"), sda10.pose("ready"), lim, mode=mode, accel_scale=0.99
    )
    rep = da.export_trajectory(traj, tmp_path / "p.csv")
    assert (rep.peak_accel_ratio <= 1.0).all()
    t = np.linspace(0.0, traj.duration, 20001)
    spline = CubicHermiteSpline(rep.points.t_s, rep.points.q, rep.points.v)
    assert (np.abs(spline(t) - traj.sample(t).q).max(axis=0) <= rep.error_bound_rad).all()
    # at the limit itself there is no room: a clear error, not a clamp
    full = da.plan_synchronized(
        sda10.pose("home"), sda10.pose("ready"), lim, mode=mode, accel_scale=1.0
    )
    with pytest.raises(da.ExportError, match="beyond a_max.*plan at a lower accel_scale"):
        da.export_trajectory(full, tmp_path / "f.csv")


def test_the_handling_path_export_stays_within_the_stated_error(tmp_path, handling_reference):
    traj, lim = handling_reference, handling_reference.limits
    t = np.linspace(0.0, traj.duration, int(traj.duration / 1e-4) + 1)  # 0.1 ms, 10x the check
    q = traj.sample(t).q
    for tol in (1e-4, 1e-5):
        rep = da.export_trajectory(traj, tmp_path / "h.yaml", max_points=200, tolerance_rad=tol)
        pts = rep.points
        assert 2 <= len(pts) <= 200
        spline = CubicHermiteSpline(pts.t_s, pts.q, pts.v)  # what the controller interpolates
        err = np.abs(spline(t) - q).max(axis=0)
        assert (err <= rep.error_bound_rad).all() and (rep.error_bound_rad <= tol).all()
        accel = spline(pts.t_s, 2)
        accel_left = spline(pts.t_s[1:] - 1e-12, 2)  # the end of each segment
        peak = np.maximum(np.abs(accel).max(axis=0), np.abs(accel_left).max(axis=0))
        assert (peak <= lim.a_max * (1 + 1e-6)).all()
        np.testing.assert_allclose(peak / lim.a_max, rep.peak_accel_ratio, rtol=1e-6)
        assert (np.abs(spline(t, 1)).max(axis=0) <= lim.v_max).all()
    assert pts.t_s[-1] >= traj.duration and (pts.v[-1] == 0.0).all()
    np.testing.assert_array_equal(pts.q[0], traj.sample(0.0).q)


def test_cubic_closed_forms_match_dense_sampling():
    rng = np.random.default_rng(4)
    t = np.cumsum(np.r_[0.0, rng.uniform(0.1, 1.0, 6)])
    q, v = rng.normal(size=(7, 3)), rng.normal(size=(7, 3)) * 2
    seg = cubic_segments(t, q, v)
    spline = CubicHermiteSpline(t, q, v)
    for k in range(6):
        tau = np.linspace(t[k], t[k + 1], 20001)
        qs, vs, as_ = seg.evaluate(k, tau)
        np.testing.assert_allclose(qs, spline(tau), atol=1e-12)
        np.testing.assert_allclose(vs, spline(tau, 1), atol=1e-10)
        # at the segment's end scipy takes the next segment's (the acceleration jumps there)
        np.testing.assert_allclose(as_[:-1], spline(tau[:-1], 2), atol=1e-9)
        np.testing.assert_allclose(seg.accel_end[k], spline(t[k + 1] - 1e-12, 2), atol=1e-6)
        np.testing.assert_allclose(seg.peak_accel()[k], np.abs(as_).max(axis=0), rtol=1e-12)
        np.testing.assert_allclose(
            cubic_velocity_extrema(seg)[k], np.abs(vs).max(axis=0), rtol=1e-6
        )
        low, high = cubic_position_extrema(seg)
        np.testing.assert_allclose(low[k], qs.min(axis=0), atol=1e-8)
        np.testing.assert_allclose(high[k], qs.max(axis=0), atol=1e-8)


def _hand_made_goal(sda10, duration_s):
    """Rest to rest, 0.1 rad on the left S axis (a_max 3 rad/s^2) in ``duration_s``."""
    q1 = np.zeros(sda10.nv)
    j = sda10.joint_names.index("arm_left_joint_1_s")
    q1[j] = 0.1
    return ExportPoints(
        names=sda10.joint_names,
        t_ns=np.array([0, round(duration_s * 1e9)], dtype=np.int64),
        q=np.stack([np.zeros(sda10.nv), q1]),
        v=np.zeros((2, sda10.nv)),
    ), j


def test_the_cubic_check_catches_a_hand_made_goal_that_breaks_a_max(sda10):
    # rest to rest over T: the cubic's peak |a| is 6 dq / T^2 (at both ends)
    lim = sda10.limits
    ok, j = _hand_made_goal(sda10, 0.5)  # 6 * 0.1 / 0.25 = 2.4 <= 3
    check_goal(ok, lim, "motoros2", ok.q[0])
    bad, _ = _hand_made_goal(sda10, 0.4)  # 6 * 0.1 / 0.16 = 3.75 > 3
    assert 6 * 0.1 / 0.4**2 > lim.a_max[j]
    with pytest.raises(da.ExportError, match=r"arm_left_joint_1_s.*3\.75 is beyond a_max = 3"):
        check_goal(bad, lim, "motoros2", bad.q[0])
    # each point's velocity is zero and within v_max: only the cubic between them breaks a_max
    assert (np.abs(bad.v) <= lim.v_max).all()


def test_goal_rules(sda10):
    lim = sda10.limits
    goal, j = _hand_made_goal(sda10, 0.5)
    moved = goal.q[0].copy()
    moved[j] += 1e-6
    with pytest.raises(da.ExportError, match="first point must be the start state"):
        check_goal(goal, lim, "motoros2", moved)
    v_end = goal.v.copy()
    v_end[-1, j] = 0.1
    moving = dataclasses.replace(goal, v=v_end)
    with pytest.raises(da.ExportError, match="final velocity must be zero"):
        check_goal(moving, lim, "jtc", moving.q[0])
    late = dataclasses.replace(goal, t_ns=np.array([5, 500_000_000]))
    with pytest.raises(da.ExportError, match="time_from_start must be 0"):
        check_goal(late, lim, "motoros2", late.q[0])
    partial = dataclasses.replace(goal, names=goal.names[:-1], q=goal.q[:, :-1], v=goal.v[:, :-1])
    with pytest.raises(da.ExportError, match="every joint of the robot"):
        check_goal(partial, lim, "motoros2", partial.q[0])
    many = ExportPoints(
        goal.names,
        np.arange(201, dtype=np.int64) * 10**9,
        np.zeros((201, sda10.nv)),
        np.zeros((201, sda10.nv)),
    )
    with pytest.raises(da.ExportError, match="between 2 and 200 points; got 201"):
        check_goal(many, lim, "motoros2", many.q[0])
    check_goal(many, lim, "jtc", many.q[0])  # no cap on a JTC


def test_export_errors_name_the_problem(tmp_path, sda10, handling_reference):
    traj = da.plan_synchronized(sda10.pose("home"), sda10.pose("ready"), sda10.limits)
    with pytest.raises(da.ConfigError, match=r"max_points must be an integer in \[2, 200\].*201"):
        da.export_trajectory(traj, tmp_path / "p.yaml", max_points=201)
    with pytest.raises(da.ConfigError, match="robot_format must be one of motoros2, jtc"):
        da.export_trajectory(traj, tmp_path / "p.yaml", robot_format="kuka")
    with pytest.raises(da.ConfigError, match=r"unknown export option\(s\) \['points'\]"):
        da.export_trajectory(traj, tmp_path / "p.yaml", points=3)
    with pytest.raises(da.ConfigError, match=r"must end in \.yaml .*\.mcap or \.csv.*p\.json'"):
        da.export_trajectory(traj, tmp_path / "p.json")
    with pytest.raises(da.ConfigError, match="tolerance_rad must be a finite number > 0"):
        da.export_trajectory(traj, tmp_path / "p.yaml", tolerance_rad=0.0)
    with pytest.raises(da.ConfigError, match="pass limits=robot.limits"):
        da.export_trajectory(dataclasses.replace(traj, limits=None), tmp_path / "p.yaml")
    with pytest.raises(da.ExportError, match="more than max_points = 5 points"):
        da.export_trajectory(handling_reference, tmp_path / "h.yaml", max_points=5)
    still = da.plan_synchronized(sda10.pose("ready"), sda10.pose("ready"), sda10.limits)
    with pytest.raises(da.ConfigError, match="a goal needs a duration > 0"):
        da.export_trajectory(still, tmp_path / "s.yaml")
    moving = da.plan_synchronized(
        sda10.pose("home"), sda10.pose("ready"), sda10.limits, v_goal=np.full(sda10.nv, 0.1)
    )
    with pytest.raises(da.ExportError, match="final velocity must be zero"):
        da.export_trajectory(moving, tmp_path / "m.yaml", robot_format="jtc")
    assert not list(tmp_path.iterdir())  # nothing written


def test_a_missing_ros_extra_names_the_install_command(tmp_path, sda10, monkeypatch):
    traj = da.plan_synchronized(sda10.pose("home"), sda10.pose("ready"), sda10.limits)
    monkeypatch.setitem(sys.modules, "yaml", None)
    with pytest.raises(da.ConfigError, match=r'pip install "dualarm\[ros\]"'):
        da.export_trajectory(traj, tmp_path / "p.yaml")
    monkeypatch.setitem(sys.modules, "rosbags.typesys", None)
    with pytest.raises(da.ConfigError, match=r'pip install "dualarm\[ros\]"'):
        da.export_trajectory(traj, tmp_path / "p.mcap")
    da.export_trajectory(traj, tmp_path / "p.csv")  # CSV needs neither


def test_goal_dict_tolerances_per_joint(sda10):
    goal, _ = _hand_made_goal(sda10, 0.5)
    data = goal_dict(goal, da.ExportOptions(goal_tolerance_rad=0.0, goal_time_tolerance_s=0.0))
    assert [t["name"] for t in data["goal_tolerance"]] == list(sda10.joint_names)
    assert data["goal_time_tolerance"] == {"sec": 0, "nanosec": 0}
    assert data["trajectory"]["points"][1]["time_from_start"] == {"sec": 0, "nanosec": 500000000}


def test_plan_cli_exports(tmp_path):
    from typer.testing import CliRunner

    from dualarm.cli import app

    out = tmp_path / "plan.yaml"
    result = CliRunner().invoke(app, ["plan", "--to", "ready", "--export", str(out)])
    assert result.exit_code == 0, result.output
    assert "3 points" in result.output and out.exists()
    result = CliRunner().invoke(
        app, ["plan", "--to", "ready", "--export", str(out), "--max-points", "300"]
    )
    assert result.exit_code == 2
    assert "--max-points: max_points must be an integer in [2, 200]" in result.output


def test_a_waypoint_path_with_dwells_exports_within_the_error(tmp_path, sda10):
    home, ready = sda10.pose("home"), sda10.pose("ready")
    path = da.plan_path([home, ready, home], sda10.limits, dwell=[0.3, 0.5, 0.2])
    rep = da.export_trajectory(path, tmp_path / "p.mcap", tolerance_rad=1e-5)
    pts = rep.points
    t = np.linspace(0.0, path.duration, int(path.duration / 1e-4) + 1)
    err = np.abs(CubicHermiteSpline(pts.t_s, pts.q, pts.v)(t) - path.sample(t).q).max(axis=0)
    assert (err <= rep.error_bound_rad).all() and (rep.error_bound_rad <= 1e-5).all()
    assert pts.t_s[-1] >= path.duration and (pts.v[-1] == 0.0).all()


def test_export_points_check_their_shapes(sda10):
    with pytest.raises(da.ConfigError, match=r"q must be finite with shape \(N, nv\) = \(2, 15\)"):
        ExportPoints(sda10.joint_names, np.array([0, 10]), np.zeros((2, 14)), np.zeros((2, 15)))
    with pytest.raises(da.ConfigError, match="t_ns must be integer nanoseconds"):
        ExportPoints(sda10.joint_names, np.array([0.0, 0.5]), np.zeros((2, 15)), np.zeros((2, 15)))
