"""Waypoint paths: chained rest-to-rest segments with dwells, sampled as one trajectory."""

import numpy as np
import pytest

from dualarm import ConfigError, InfeasibleTrajectory, JointLimits
from dualarm.planning import PathTrajectory, Trajectory, plan_path, plan_synchronized

N = 15


@pytest.fixture
def limits():
    rng = np.random.default_rng(0)
    return JointLimits(
        np.full(N, -np.pi),
        np.full(N, np.pi),
        rng.uniform(2.3, 7.0, N),
        rng.uniform(1.5, 8.0, N),
        np.full(N, 100.0),
        tuple(f"j{i}" for i in range(N)),
    )


@pytest.fixture
def waypoints():
    return np.random.default_rng(1).uniform(-3, 3, (5, N))


def test_segments_chain_through_waypoints_with_dwells(limits, waypoints):
    path = plan_path(waypoints, limits, dwell=0.5)
    assert isinstance(path, PathTrajectory)
    assert len(path.segments) == 4 and all(isinstance(s, Trajectory) for s in path.segments)
    np.testing.assert_array_equal(path.dwell, [0.0, 0.5, 0.5, 0.5, 0.0])
    durations = [s.duration for s in path.segments]
    np.testing.assert_allclose(path.segment_durations, durations)
    starts = np.concatenate([[0.0], np.cumsum(np.array(durations[:-1]) + 0.5)])
    np.testing.assert_allclose(path.segment_start_times, starts)
    assert path.duration == pytest.approx(sum(durations) + 3 * 0.5)
    for i, seg in enumerate(path.segments):
        ref = plan_synchronized(waypoints[i], waypoints[i + 1], limits)
        assert seg.duration == ref.duration
        np.testing.assert_allclose(path.sample(starts[i]).q, waypoints[i], atol=1e-12)
        np.testing.assert_allclose(
            path.sample(starts[i] + seg.duration).q, waypoints[i + 1], atol=1e-12
        )
    np.testing.assert_array_equal(path.q_start, waypoints[0])
    np.testing.assert_array_equal(path.q_goal, waypoints[-1])


def test_dwell_holds_the_waypoint_at_rest(limits, waypoints):
    path = plan_path(waypoints, limits, dwell=0.5)
    for i in range(1, 4):
        arrive = path.segment_start_times[i - 1] + path.segments[i - 1].duration
        # strictly inside the dwell: at its end the next segment starts (and arrive itself is
        # rounded on the path clock)
        t = np.linspace(arrive + 1e-9, arrive + 0.5, 11)[:-1]
        s = path.sample(t)
        np.testing.assert_allclose(s.q, np.broadcast_to(waypoints[i], s.q.shape), atol=1e-12)
        np.testing.assert_array_equal(s.v, 0.0)
        np.testing.assert_array_equal(s.a, 0.0)


def test_per_waypoint_dwell_includes_first_and_last(limits, waypoints):
    dwell = [1.0, 0.2, 0.0, 0.3, 2.0]
    path = plan_path(waypoints, limits, dwell=dwell)
    assert path.segment_start_times[0] == 1.0
    total = sum(s.duration for s in path.segments) + sum(dwell)
    assert path.duration == pytest.approx(total)
    s = path.sample(np.array([0.0, 0.5, 1.0]))
    np.testing.assert_array_equal(s.q, np.broadcast_to(waypoints[0], (3, N)))
    np.testing.assert_array_equal(s.v, 0.0)
    end = path.sample(np.array([path.duration - 2.0, path.duration, path.duration + 5.0]))
    np.testing.assert_allclose(end.q, np.broadcast_to(waypoints[-1], (3, N)), atol=1e-12)
    np.testing.assert_array_equal(end.v, 0.0)


def test_sampling_matches_the_segments_and_is_vectorised(limits, waypoints):
    path = plan_path(waypoints, limits, dwell=0.3, mode="fixed_accel")
    t = np.linspace(-0.5, path.duration + 0.5, 20_000)
    s = path.sample(t)
    assert s.q.shape == s.v.shape == s.a.shape == (20_000, N)
    idx = path.segment_at(t)
    assert idx.shape == t.shape and idx.min() == 0 and idx.max() == 3
    for i, seg in enumerate(path.segments):
        sel = idx == i
        local = t[sel] - path.segment_start_times[i]
        ref = seg.sample(local)
        np.testing.assert_allclose(s.q[sel], ref.q, atol=1e-12)
        np.testing.assert_allclose(s.v[sel], ref.v, atol=1e-12)
        off_switch = np.all(
            np.abs(local[:, None] - np.concatenate(seg.switch_times + (seg.profile.tm,))) > 1e-9,
            axis=1,
        )
        np.testing.assert_array_equal(s.a[sel][off_switch], ref.a[off_switch])
    one = path.sample(1.234)
    assert one.q.shape == (N,)
    np.testing.assert_array_equal(one.q, path.sample(np.array([1.234])).q[0])
    grid = path.sample(np.full((2, 3), 1.234))
    assert grid.q.shape == (2, 3, N)


def test_segment_at():
    limits = JointLimits([-5], [5], [1], [1], [10])
    path = plan_path([[0], [1], [2]], limits, dwell=[0.5, 1.0, 0.0], accel_scale=1.0)
    s0, s1 = path.segment_start_times
    assert (s0, s1) == (0.5, 0.5 + 2.0 + 1.0)
    assert path.segment_at(0.0) == 0 and isinstance(path.segment_at(0.0), int)
    np.testing.assert_array_equal(path.segment_at([0.5, 3.49, 3.5, 100.0]), [0, 0, 1, 1])
    # switch times on the path's clock
    (a1, a2), (b1, b2) = path.switch_times
    np.testing.assert_allclose([a1[0], a2[0], b1[0], b2[0]], [1.5, 1.5, 4.5, 4.5])
    assert path.a_phase.shape == (2, 1)


def test_limits_hold_along_the_path(limits, waypoints):
    for mode in ("min_accel", "fixed_accel"):
        path = plan_path(waypoints, limits, dwell=0.25, mode=mode, accel_scale=0.7)
        t = np.arange(0.0, path.duration, 1e-3)
        s = path.sample(t)
        assert np.all(np.abs(s.a) <= 0.7 * limits.a_max * (1 + 1e-9))
        assert np.all(np.abs(s.v) <= limits.v_max * (1 + 1e-9))
        assert np.all((s.q >= limits.q_min) & (s.q <= limits.q_max))
        # continuity of position and velocity across segments and dwells
        dq = np.abs(np.diff(s.q, axis=0))
        assert np.all(dq <= limits.v_max * 1e-3 * (1 + 1e-6))


def test_durations_per_segment(limits, waypoints):
    path = plan_path(waypoints, limits, durations=[None, 6.0, None, 7.5], dwell=0.0)
    assert path.segments[1].duration == 6.0 and path.segments[3].duration == 7.5
    with pytest.raises(InfeasibleTrajectory, match=r"segment 2 \(waypoint 2 -> 3\): .*too short"):
        plan_path(waypoints, limits, durations=[None, None, 0.1, None])
    with pytest.raises(ConfigError, match="one entry per segment"):
        plan_path(waypoints, limits, durations=[1.0, 2.0])


def test_two_waypoints_and_repeated_waypoint(limits, waypoints):
    path = plan_path(waypoints[:2], limits)
    assert len(path.segments) == 1 and path.duration == path.segments[0].duration
    repeated = plan_path(waypoints[[0, 0, 1]], limits, dwell=0.5)
    assert repeated.segments[0].duration == 0.0
    assert repeated.duration == pytest.approx(0.5 + repeated.segments[1].duration)


# ------------------------------------------------------------------ bad input


def test_waypoint_outside_limits_names_waypoint_joint_value_range(limits, waypoints):
    bad = waypoints.copy()
    bad[3, 7] = 3.5
    with pytest.raises(
        InfeasibleTrajectory,
        match=r"waypoint 3, joint 'j7': q=3\.5 is outside its range .*\[-3\.1415\d+, 3\.1415\d+\]",
    ):
        plan_path(bad, limits)


def test_bad_waypoint_arrays(limits, waypoints):
    with pytest.raises(ConfigError, match=r"shape \(K, 15\) with K >= 2.*got shape \(1, 15\)"):
        plan_path(waypoints[:1], limits)
    with pytest.raises(ConfigError, match=r"got shape \(5, 14\)"):
        plan_path(waypoints[:, :14], limits)
    with pytest.raises(ConfigError, match=r"got shape \(15,\)"):
        plan_path(waypoints[0], limits)
    nan = waypoints.copy()
    nan[2, 4] = np.nan
    with pytest.raises(ConfigError, match=r"waypoint 2, joint 'j4': value must be finite"):
        plan_path(nan, limits)


def test_bad_dwell(limits, waypoints):
    with pytest.raises(ConfigError, match="dwell must be a finite number of seconds >= 0"):
        plan_path(waypoints, limits, dwell=-0.1)
    with pytest.raises(ConfigError, match=r"dwell\[2\] must be a finite number of seconds >= 0"):
        plan_path(waypoints, limits, dwell=[0, 0, -1, 0, 0])
    with pytest.raises(ConfigError, match=r"one entry per waypoint, shape \(5,\)"):
        plan_path(waypoints, limits, dwell=[0.1, 0.2])


def test_bad_mode_and_scale(limits, waypoints):
    with pytest.raises(ConfigError, match="mode must be one of 'min_accel', 'fixed_accel'"):
        plan_path(waypoints, limits, mode="bang")
    with pytest.raises(ConfigError, match=r"accel_scale must be in \(0, 1\]"):
        plan_path(waypoints, limits, accel_scale=2.0)
    with pytest.raises(TypeError):
        plan_path(waypoints, limits, dwel=0.5)
