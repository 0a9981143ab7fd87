import math

import numpy as np
import pytest

import dualarm.metrics as m
import dualarm.tasks.handling_metrics as hm
from dualarm.errors import ConfigError
from dualarm.sim import SimResult
from dualarm.sim.result import POSE_COLUMNS, POSITION_COLUMNS, WRENCH_COLUMNS

HANDLING_CHANNELS = {
    "box_pose": POSE_COLUMNS,
    "tool_pos_left": POSITION_COLUMNS,
    "tool_pos_right": POSITION_COLUMNS,
    "wrench_left": WRENCH_COLUMNS,
    "wrench_right": WRENCH_COLUMNS,
}

NAMES = ("l1", "l2", "r1", "r2", "t1")
A_MAX = np.array([3.0, 4.0, 3.0, 4.0, 1.5])
TAU_MAX = np.array([300.0, 150.0, 300.0, 150.0, 600.0])


def quat_about(axis, angle_rad):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle_rad / 2)], math.sin(angle_rad / 2) * axis])


def quat_mul(a, b):
    w1, v1 = a[0], a[1:]
    w2, v2 = b[0], b[1:]
    return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])


def make_result(n_steps=10, **series):
    """A quiet result (everything zero, box at its target, grippers along y) plus overrides.

    nv=5: left (0, 1), right (2, 3), torso (4,); pairs ((0, 2), (1, 3)), mirror (+1, -1). The
    handling task's channels (box_pose, tool_pos_*, wrench_*) and box_target may be given as
    keywords too; they go into ``channels`` and ``info["task"]`` as the handling task puts them.
    """
    nv = len(NAMES)
    zeros = np.zeros((n_steps, nv))
    target = np.array([0.5, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    kwargs = dict(
        t=np.arange(n_steps) * 0.001,
        q=zeros,
        v=zeros,
        a=zeros,
        tau=zeros,
        tau_saturated=np.zeros((n_steps, nv), dtype=bool),
        accel_limited=np.zeros((n_steps, nv), dtype=bool),
        q_ref=zeros,
        v_ref=zeros,
        a_ref=zeros,
        q_meas=zeros,
        v_meas=zeros,
        compute_time_s=np.full(n_steps, 20e-6),
        joint_names=NAMES,
        groups={"left": (0, 1), "right": (2, 3), "torso": (4,)},
        pairs=((0, 2), (1, 3)),
        mirror=np.array([1.0, -1.0]),
        a_max=A_MAX,
        v_max=np.full(nv, 2.0),
        tau_max=TAU_MAX,
        controller="composite",
        seed=0,
        control_dt_s=0.001,
    )
    channels = {
        "box_pose": np.tile(target, (n_steps, 1)),
        "tool_pos_left": np.tile([0.5, 0.2, 1.0], (n_steps, 1)),
        "tool_pos_right": np.tile([0.5, -0.2, 1.0], (n_steps, 1)),
        "wrench_left": np.zeros((n_steps, 6)),
        "wrench_right": np.zeros((n_steps, 6)),
    }
    for name in HANDLING_CHANNELS:
        if name in series:
            channels[name] = series.pop(name)
    box_target = series.pop("box_target", target)
    kwargs.update(series)
    return SimResult(
        **kwargs,
        channels=channels,
        channel_columns=HANDLING_CHANNELS,
        info={"task": {"kind": "handling", "box_target": list(box_target)}},
    )


# ---------------------------------------------------------------------- tracking


def test_tracking_error_constant_offsets():
    n = 20
    offset = np.array([0.1, -0.2, 0.3, -0.4, 5.0])
    q_ref = np.linspace(0, 1, n)[:, None] * np.ones(5)
    res = make_result(n, q=q_ref + offset, q_ref=q_ref)
    # every joint by default, the torso's 5 rad included
    assert m.tracking_error_mean_rad(res) == pytest.approx((1.0 + 5.0) / 5)
    assert m.tracking_error_max_rad(res) == pytest.approx(5.0)
    assert m.tracking_error_rms_rad(res) == pytest.approx(math.sqrt((0.3 + 25.0) / 5))
    assert m.tracking_error_mean_rad(res, "arm") == pytest.approx(0.25)
    assert m.tracking_error_max_rad(res, "arm") == pytest.approx(0.4)
    assert m.tracking_error_rms_rad(res, "arm") == pytest.approx(math.sqrt(0.075))
    assert m.tracking_error_max_rad(res, "torso") == pytest.approx(5.0)
    assert m.tracking_error_mean_rad(res, "all") == pytest.approx((1.0 + 5.0) / 5)
    assert m.tracking_error_mean_rad(res, "left") == pytest.approx(0.15)
    assert m.tracking_error_mean_rad(res, "right") == pytest.approx(0.35)
    assert m.tracking_error_rms_rad(res, ["l2"]) == pytest.approx(0.2)


def test_tracking_error_sinusoid_rms_is_amplitude_over_sqrt2():
    amp, freq, dt, periods = 0.03, 2.0, 0.001, 3
    n = int(round(periods / freq / dt))
    t = np.arange(n) * dt
    err = amp * np.sin(2 * np.pi * freq * t)
    q_ref = np.tile(np.linspace(-1, 1, 5), (n, 1))
    q = q_ref + err[:, None] * np.array([1.0, 1.0, 1.0, 1.0, 0.0])
    res = make_result(n, t=t, q=q, q_ref=q_ref)
    arm = "arm"  # the torso tracks exactly here
    assert m.tracking_error_rms_rad(res, arm) == pytest.approx(amp / math.sqrt(2), rel=1e-12)
    assert m.tracking_error_max_rad(res, arm) == pytest.approx(amp, rel=1e-6)
    assert m.tracking_error_mean_rad(res, arm) == pytest.approx(
        2 * amp / math.pi, rel=1e-4
    )  # discrete mean of |sin|
    # over every joint the torso's zero error counts in the averages
    assert m.tracking_error_rms_rad(res) == pytest.approx(amp * math.sqrt(4 / 5 / 2), rel=1e-12)
    assert m.tracking_error_max_rad(res) == pytest.approx(amp, rel=1e-6)


# ---------------------------------------------------------------------- acceleration


def test_single_acceleration_spike():
    n = 100
    a = np.zeros((n, 5))
    a[40, 1] = -1.5 * A_MAX[1]  # spike on l2
    a[10, 0] = A_MAX[0]  # exactly at the limit: not a violation (strict)
    a[20, 4] = 10 * A_MAX[4]  # torso: counted by default
    res = make_result(n, a=a)
    assert m.accel_limit_violations(res) == 2
    assert isinstance(m.accel_limit_violations(res), int)
    assert m.accel_peak_ratio(res) == pytest.approx(10.0)
    assert m.accel_limit_violations(res, "arm") == 1
    assert m.accel_peak_ratio(res, "arm") == pytest.approx(1.5)
    assert m.accel_limit_violations(res, "torso") == 1
    assert m.accel_limit_violations(res, "all") == 2
    assert m.accel_peak_ratio(res, "all") == pytest.approx(10.0)
    assert m.accel_limit_violations(res, "right") == 0
    assert m.accel_peak_ratio(res, ["l1"]) == pytest.approx(1.0)


def test_mirrored_accelerations_have_zero_mismatch():
    n = 50
    t = np.arange(n) * 0.01
    left = np.stack([np.sin(3 * t), 2 * np.cos(5 * t)], axis=1)
    mirror = np.array([1.0, -1.0])
    a = np.zeros((n, 5))
    a[:, [0, 1]] = left
    a[:, [2, 3]] = mirror * left  # right = mirror * left, i.e. left = mirror * right
    a[:, 4] = 7.0
    res = make_result(n, t=t, a=a)
    assert m.lr_accel_mismatch_rms(res) == 0.0
    # without the mirror sign the second pair would mismatch by 2 * left / a_max
    res_bad = make_result(n, t=t, a=np.where(np.arange(5) == 3, left[:, [1]], a))
    expected = math.sqrt(np.mean((2 * left[:, 1] / A_MAX[1]) ** 2) / 2)
    assert m.lr_accel_mismatch_rms(res_bad) == pytest.approx(expected)


def test_accel_mismatch_known_value_and_pair_subset():
    n = 8
    a = np.zeros((n, 5))
    a[:, 0] = 1.5  # l1; r1 = 0 -> (1.5 - 0) / 3 = 0.5 on pair 0
    a[:, 1] = 2.0  # l2; r2 = 2, mirror -1 -> (2 + 2) / 4 = 1.0 on pair 1
    a[:, 3] = 2.0
    res = make_result(n, a=a)
    assert m.lr_accel_mismatch_rms(res) == pytest.approx(math.sqrt((0.25 + 1.0) / 2))
    assert m.lr_accel_mismatch_rms(res, ["l1"]) == pytest.approx(0.5)
    assert m.lr_accel_mismatch_rms(res, ["r2"]) == pytest.approx(1.0)
    assert m.lr_accel_mismatch_rms(res, "left") == m.lr_accel_mismatch_rms(res)
    assert m.lr_accel_mismatch_rms(res, "right") == m.lr_accel_mismatch_rms(res)
    assert math.isnan(m.lr_accel_mismatch_rms(res, "torso"))


def test_lr_sync_error():
    n = 12
    q_ref = np.tile([0.1, 0.2, 0.1, -0.2, 0.0], (n, 1))
    e = np.array([0.01, 0.02, 0.01, -0.02, 0.5])  # mirrored errors: synchronised
    res = make_result(n, q=q_ref + e, q_ref=q_ref)
    assert m.lr_sync_error_rms_rad(res) == pytest.approx(0.0, abs=1e-15)
    e2 = np.array([0.03, 0.0, -0.01, 0.04, 0.0])  # pair 0: 0.04, pair 1: 0 + 0.04
    res2 = make_result(n, q=q_ref + e2, q_ref=q_ref)
    assert m.lr_sync_error_rms_rad(res2) == pytest.approx(0.04)
    assert m.lr_sync_error_rms_rad(res2, [0]) == pytest.approx(0.04)


# ---------------------------------------------------------------------- grasp


def test_internal_force_known_squeeze_along_y():
    squeeze = np.array([10.0, 20.0, -30.0, 0.0])
    n = squeeze.size
    weight_share = np.array([0.0, 0.0, 60.0])  # both grippers carry the box: no squeeze
    wl = np.zeros((n, 6))
    wr = np.zeros((n, 6))
    # left gripper at +y pushes the box toward -y, right gripper at -y pushes it toward +y
    wl[:, :3] = weight_share + squeeze[:, None] * np.array([0.0, -1.0, 0.0])
    wr[:, :3] = weight_share + squeeze[:, None] * np.array([0.0, 1.0, 0.0])
    wl[:, 3:] = [1.0, 2.0, 3.0]  # moments do not enter
    wr[:, 5] = 50.0
    # a force across the grasp axis (x) is no squeeze either
    wl[:, 0] += 5.0
    wr[:, 0] -= 5.0
    res = make_result(n, wrench_left=wl, wrench_right=wr)
    np.testing.assert_allclose(hm.internal_force_series_n(res), squeeze)
    assert hm.internal_force_rms_n(res) == pytest.approx(math.sqrt((100 + 400 + 900) / 4))
    assert hm.internal_force_max_n(res) == pytest.approx(30.0)


def test_internal_force_axis_follows_grippers():
    # grippers along a tilted axis, varying with time; equal and opposite push of 40 N
    n = 5
    angle = np.linspace(0, 1.2, n)
    u = np.stack([np.cos(angle), np.sin(angle), 0.3 * np.ones(n)], axis=1)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    centre = np.array([0.4, 0.0, 1.1])
    pl = centre + 0.15 * u
    pr = centre - 0.15 * u
    wl = np.zeros((n, 6))
    wr = np.zeros((n, 6))
    wl[:, :3] = 40.0 * u  # pulling the box apart: negative squeeze
    wr[:, :3] = -40.0 * u
    res = make_result(n, tool_pos_left=pl, tool_pos_right=pr, wrench_left=wl, wrench_right=wr)
    np.testing.assert_allclose(hm.internal_force_series_n(res), -40.0)
    assert hm.internal_force_rms_n(res) == pytest.approx(40.0)
    assert hm.internal_force_max_n(res) == pytest.approx(40.0)


# ---------------------------------------------------------------------- torque


def test_torque_rms_and_saturation():
    n = 10
    tau = np.tile([3.0, -4.0, 0.0, 0.0, 100.0], (n, 1))
    sat = np.zeros((n, 5), dtype=bool)
    sat[:5, 1] = True  # half the samples of l2
    sat[:, 4] = True
    res = make_result(n, tau=tau, tau_saturated=sat)
    assert m.torque_rms_nm(res) == pytest.approx(math.sqrt((9 + 16 + 100**2) / 5))
    assert m.torque_rms_nm(res, "arm") == pytest.approx(math.sqrt((9 + 16) / 4))
    assert m.torque_rms_nm(res, ["l1", "l2"]) == pytest.approx(math.sqrt(12.5))
    assert m.torque_saturation_fraction(res) == pytest.approx((5 + 10) / 50)
    assert m.torque_saturation_fraction(res, "arm") == pytest.approx(5 / 40)
    assert m.torque_saturation_fraction(res, "left") == pytest.approx(0.25)
    assert m.torque_saturation_fraction(res, "torso") == 1.0


def test_chattering_index_alternating_torque():
    n = 11
    tau = np.zeros((n, 5))
    tau[:, 0] = 30.0 * (-1.0) ** np.arange(n)  # |dtau| = 60 every step, tau_max 300
    tau[:, 4] = np.arange(n) * 1000.0  # torso ramps
    res = make_result(n, tau=tau)
    assert m.chattering_index(res) == pytest.approx((60.0 / 300.0 + 1000.0 / 600.0) / 5)
    assert m.chattering_index(res, "arm") == pytest.approx((60.0 / 300.0) / 4)
    assert m.chattering_index(res, ["l1"]) == pytest.approx(0.2)
    assert m.chattering_index(res, "torso") == pytest.approx(1000.0 / 600.0)
    smooth = make_result(n, tau=np.full((n, 5), 50.0))
    assert m.chattering_index(smooth) == 0.0


# ---------------------------------------------------------------------- object placement


def test_final_position_error():
    n = 6
    target = np.array([0.5, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    pose = np.tile(target, (n, 1))
    pose[:-1, :3] += 1.0  # only the last sample counts
    pose[-1, :3] += [0.003, -0.004, 0.0]
    res = make_result(n, box_pose=pose, box_target=target)
    assert hm.object_position_error_final_m(res) == pytest.approx(0.005)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_final_orientation_error_90_deg(sign):
    n = 3
    q_target = quat_about([1.0, 2.0, -0.5], 0.7)
    q_final = sign * quat_mul(q_target, quat_about([0.0, 0.0, 1.0], math.pi / 2))
    target = np.concatenate([[0.5, 0.0, 1.0], q_target])
    pose = np.tile(target, (n, 1))
    pose[-1, 3:] = q_final
    res = make_result(n, box_pose=pose, box_target=target)
    assert hm.object_orientation_error_final_deg(res) == pytest.approx(90.0, abs=1e-9)


def test_final_orientation_error_small_and_identical():
    target = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    pose = np.tile(target, (2, 1))
    res = make_result(2, box_pose=pose, box_target=target)
    assert hm.object_orientation_error_final_deg(res) == 0.0
    pose[-1, 3:] = -quat_about([0.0, 1.0, 0.0], math.radians(0.5))
    res = make_result(2, box_pose=pose, box_target=target)
    assert hm.object_orientation_error_final_deg(res) == pytest.approx(0.5, rel=1e-9)
    pose[-1, 3:] = quat_about([0.0, 1.0, 0.0], math.radians(179.0))
    res = make_result(2, box_pose=pose, box_target=target)
    assert hm.object_orientation_error_final_deg(res) == pytest.approx(179.0, rel=1e-9)


# ---------------------------------------------------------------------- compute time


def test_compute_time_percentiles():
    rng = np.random.default_rng(1)
    times_s = rng.permutation(np.arange(1, 101)) * 1e-6  # 1 .. 100 us
    res = make_result(100, compute_time_s=times_s)
    assert m.control_compute_us_p50(res) == pytest.approx(50.5)
    assert m.control_compute_us_p99(res) == pytest.approx(99.01)
    res = make_result(5, compute_time_s=np.array([10.0, 10.0, 10.0, 10.0, 500.0]) * 1e-6)
    assert m.control_compute_us_p50(res) == pytest.approx(10.0)
    assert m.control_compute_us_p99(res) == pytest.approx(10.0 + 0.96 * 490.0)


# ---------------------------------------------------------------------- registry


def test_metrics_registry_and_compute_all():
    assert m.METRIC_NAMES == (
        "tracking_error_mean_rad",
        "tracking_error_max_rad",
        "tracking_error_rms_rad",
        "accel_limit_violations",
        "accel_peak_ratio",
        "lr_accel_mismatch_rms",
        "lr_sync_error_rms_rad",
        "torque_rms_nm",
        "torque_saturation_fraction",
        "chattering_index",
        "control_compute_us_p50",
        "control_compute_us_p99",
    )
    for name, fn in m.METRICS.items():
        assert fn.__name__ == name
        assert fn.__doc__
    with pytest.raises(TypeError):
        m.METRICS["x"] = m.torque_rms_nm
    n = 30
    a = np.zeros((n, 5))
    a[3, 2] = 4.0  # > 3.0 on r1
    a[4, 3] = -5.0  # > 4.0 on r2
    offset = np.array([0.1, 0.1, 0.1, 0.1, 0.0])
    res = make_result(n, a=a, q=np.tile(offset, (n, 1)))
    out = m.compute_all(res)
    breakdown = [f"{k}_{g}" for k in m.BREAKDOWN_METRICS for g in ("left", "right", "torso")]
    assert list(out) == [*m.METRIC_NAMES, *breakdown]
    assert all(type(v) is float for v in out.values())
    assert out["accel_limit_violations"] == 2.0
    assert out["accel_limit_violations"].is_integer()
    assert out["accel_limit_violations_right"] == 2.0
    assert out["accel_limit_violations_left"] == out["accel_limit_violations_torso"] == 0.0
    assert out["accel_peak_ratio_right"] == pytest.approx(4.0 / 3.0)  # r1: 4 of 3
    assert out["tracking_error_max_rad_left"] == pytest.approx(0.1)
    assert out["tracking_error_max_rad_torso"] == 0.0
    assert out["tracking_error_mean_rad"] == pytest.approx(0.4 / 5)
    assert out["control_compute_us_p50"] == pytest.approx(20.0)
    task = hm.compute_all(res)
    assert list(task) == list(hm.HANDLING_METRICS)
    assert task["object_position_error_final_m"] == 0.0
    assert task["internal_force_max_n"] == 0.0
    for name in m.METRICS:
        value = out[name]
        assert value == m.METRICS[name](res) or (math.isnan(value) and name.startswith("lr"))
    torso = m.compute_all(res, "torso")
    assert torso["accel_limit_violations"] == 0.0
    assert math.isnan(torso["lr_accel_mismatch_rms"])
    # results go straight into the result's metrics
    assert res.with_metrics(out).metrics == out


def test_metrics_are_pure():
    res = make_result(10, a=np.ones((10, 5)))
    before = res.a.copy()
    first = m.compute_all(res)
    second = m.compute_all(res)
    assert first == second
    np.testing.assert_array_equal(res.a, before)


def test_empty_record_gives_nan_without_warnings():
    res = make_result(0)
    assert all(math.isnan(v) for v in hm.compute_all(res).values())
    out = m.compute_all(res)
    assert out["accel_limit_violations"] == 0.0
    counts = [k for k in out if k.startswith("accel_limit_violations")]
    assert all(out[k] == 0.0 for k in counts)
    assert all(math.isnan(v) for k, v in out.items() if k not in counts)
    assert math.isnan(m.chattering_index(make_result(1)))


# ---------------------------------------------------------------------- joint selection


def test_selection_by_group_names_and_indices():
    res = make_result(2)
    assert m.select_joints(res) == (0, 1, 2, 3, 4)
    assert m.select_joints(res, "arm") == (0, 1, 2, 3)
    assert m.select_joints(res, "all") == (0, 1, 2, 3, 4)
    assert m.select_joints(res, "left") == (0, 1)
    assert m.select_joints(res, "right") == (2, 3)
    assert m.select_joints(res, "torso") == (4,)
    assert m.select_joints(res, ["r2", "l1"]) == (3, 0)
    assert m.select_joints(res, (4, 1)) == (4, 1)
    assert m.select_joints(res, np.array([2, 0])) == (2, 0)
    assert m.select_joints(res, ["t1", 0]) == (4, 0)
    assert m.select_joints(res, "r1") == (2,)
    assert m.select_joints(res, 3) == (3,)
    assert m.select_pairs(res, ["l2"]) == (1,)
    assert m.select_pairs(res, "torso") == ()


def test_selection_gives_same_metric_by_name_and_index():
    q = np.tile([0.1, 0.2, 0.3, 0.4, 0.5], (4, 1))
    res = make_result(4, q=q)
    by_name = m.tracking_error_mean_rad(res, ["l2", "r2"])
    by_index = m.tracking_error_mean_rad(res, [1, 3])
    assert by_name == by_index == pytest.approx(0.3)


@pytest.mark.parametrize("metric", list(m.METRICS.values()))
def test_bad_joint_name_lists_valid_options(metric):
    res = make_result(3)
    with pytest.raises(ConfigError) as exc:
        metric(res, "elbow")
    msg = str(exc.value)
    assert "'elbow'" in msg
    for option in ("arm", "all", "left", "right", "torso", *NAMES):
        assert option in msg


@pytest.mark.parametrize(
    ("joints", "needle"),
    [
        (["l1", "wrist"], "unknown joint 'wrist'; valid joints: l1, l2, r1, r2, t1"),
        ([0, 5], "joint index must be in [0, 4], got 5"),
        (-1, "joint index must be in [0, 4], got -1"),
        ([], "selects no joints"),
        ([1.5], "joint must be a name (str) or an index (int)"),
        ([True], "joint must be a name (str) or an index (int)"),
        (2.0, "joints must be None, a group name"),
    ],
)
def test_bad_selections(joints, needle):
    res = make_result(3)
    with pytest.raises(ConfigError) as exc:
        m.tracking_error_mean_rad(res, joints)
    assert needle in str(exc.value)
    with pytest.raises(ConfigError):
        m.compute_all(res, joints)


def test_empty_group_raises():
    res = make_result(3, groups={"left": (0, 1), "right": (2, 3), "torso": ()})
    with pytest.raises(ConfigError, match="selects no joints"):
        m.torque_rms_nm(res, "torso")
