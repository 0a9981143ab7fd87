"""Synchronised multi-joint planning: properties over random limits, known answers, bad input."""

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import dualarm.planning as planning
from dualarm import ConfigError, InfeasibleTrajectory, JointLimits
from dualarm.planning import (
    MODES,
    JointMove,
    Trajectory,
    TrajectorySample,
    min_duration,
    plan_synchronized,
)

RTOL = 1e-9


def make_limits(q_min, q_max, v_max, a_max, names=()):
    n = len(q_min)
    return JointLimits(q_min, q_max, v_max, a_max, np.full(n, 100.0), names)


def sda10_like(rng, n=15):
    return make_limits(
        np.full(n, -np.pi),
        np.full(n, np.pi),
        rng.uniform(2.3, 7.0, n),
        rng.uniform(1.5, 8.0, n),
        tuple(f"j{i}" for i in range(n)),
    )


def check_trajectory(tr, limits, q0, q1, v0, v1, scale, dt=1e-3):
    """Assert every limit and endpoint; the duration is common to all joints."""
    q0, q1, v0, v1 = (np.asarray(x, dtype=float) for x in (q0, q1, v0, v1))
    a_lim = scale * limits.a_max * (1 + RTOL)
    v_lim = limits.v_max * (1 + RTOL)
    qtol = RTOL * (1 + limits.q_max - limits.q_min)
    T = tr.duration
    assert np.all(tr.profile.tm == T)
    t = np.append(np.arange(0.0, T, dt), T)
    s = tr.sample(t)
    assert s.q.shape == (t.size, limits.nv)
    assert np.all(np.abs(s.a) <= a_lim)
    assert np.all(np.abs(s.v) <= v_lim)
    assert np.all(s.q >= limits.q_min - qtol) and np.all(s.q <= limits.q_max + qtol)
    lo, hi = tr.position_extrema()
    assert np.all(lo >= limits.q_min - qtol) and np.all(hi <= limits.q_max + qtol)
    # eq. 4-7 in absolute time round to ~1e-16 |a_phase| tm^2
    etol = 1e-12 * (1 + np.abs(tr.a_phase) * T * T)
    assert np.all(lo <= s.q.min(axis=0) + etol) and np.all(hi >= s.q.max(axis=0) - etol)
    assert np.all(np.abs(tr.a_phase) <= a_lim)
    assert np.all(tr.profile.peak_velocity <= v_lim)
    start, end = tr.sample(0.0), tr.sample(T)
    np.testing.assert_allclose(start.q, q0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(start.v, v0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(end.q, q1, rtol=0, atol=1e-9)
    np.testing.assert_allclose(end.v, v1, rtol=0, atol=1e-9)
    # the closed-form end (eq. 7-8) agrees with the requested goal
    np.testing.assert_allclose(tr.profile.q_end, q1, rtol=0, atol=1e-9)
    np.testing.assert_allclose(tr.profile.v_end, v1, rtol=0, atol=1e-9)
    # every joint arrives together: from tm on, all of them are at their goal state
    late = tr.sample(T + 0.25)
    np.testing.assert_allclose(late.q, q1 + 0.25 * v1, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(late.a, 0.0)


@st.composite
def problems(draw, with_velocity):
    n = draw(st.integers(1, 6))
    unit = st.floats(0.0, 1.0)
    q_min = np.array([draw(st.floats(-4.0, -0.1)) for _ in range(n)])
    q_max = q_min + np.array([draw(st.floats(0.3, 6.0)) for _ in range(n)])
    v_max = np.array([draw(st.floats(0.3, 7.0)) for _ in range(n)])
    a_max = np.array([draw(st.floats(0.3, 8.0)) for _ in range(n)])
    q0 = q_min + np.array([draw(unit) for _ in range(n)]) * (q_max - q_min)
    q1 = q_min + np.array([draw(unit) for _ in range(n)]) * (q_max - q_min)
    if with_velocity:
        signed = st.one_of(
            st.just(0.0), st.just(1.0), st.just(-1.0), st.floats(-1.0, 1.0), st.floats(-0.2, 0.2)
        )
        v0 = np.array([draw(signed) for _ in range(n)]) * v_max
        v1 = np.array([draw(signed) for _ in range(n)]) * v_max
    else:
        v0 = v1 = np.zeros(n)
    mode = draw(st.sampled_from(MODES))
    scale = draw(st.floats(0.2, 1.0))
    factor = draw(st.one_of(st.none(), st.floats(0.5, 3.0)))
    return make_limits(q_min, q_max, v_max, a_max), q0, q1, v0, v1, mode, scale, factor


SETTINGS = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(problems(with_velocity=False))
def test_rest_to_rest_always_meets_limits_and_goal(problem):
    limits, q0, q1, v0, v1, mode, scale, factor = problem
    t_req = float(np.max(min_duration(JointMove(q0, q1, scale * limits.a_max, limits.v_max))))
    duration = None if factor is None else factor * t_req
    if duration is not None and factor < 1.0 - 1e-9 and t_req > 0.0:
        with pytest.raises(InfeasibleTrajectory, match="too short"):
            plan_synchronized(q0, q1, limits, mode=mode, accel_scale=scale, duration=duration)
        return
    tr = plan_synchronized(q0, q1, limits, mode=mode, accel_scale=scale, duration=duration)
    assert tr.duration == pytest.approx(t_req if duration is None else duration, rel=1e-12)
    check_trajectory(tr, limits, q0, q1, v0, v1, scale)
    # rest to rest the profile is symmetric: t2 = tm - t1, D = a_phase t1 (tm - t1)
    t1, t2 = tr.switch_times
    np.testing.assert_allclose(t2, tr.duration - t1, atol=1e-12)
    np.testing.assert_allclose(tr.a_phase * t1 * (tr.duration - t1), q1 - q0, atol=1e-9)


@SETTINGS
@given(problems(with_velocity=True))
def test_boundary_velocities_raise_or_meet_everything(problem):
    limits, q0, q1, v0, v1, mode, scale, factor = problem
    kwargs = {"mode": mode, "accel_scale": scale, "v_start": v0, "v_goal": v1}
    if factor is not None:
        move = JointMove(q0, q1, scale * limits.a_max, limits.v_max, v_start=v0, v_goal=v1)
        t_req = float(np.max(min_duration(move)))
        kwargs["duration"] = factor * t_req
    try:
        tr = plan_synchronized(q0, q1, limits, **kwargs)
    except InfeasibleTrajectory as exc:
        assert "joint" in str(exc)
        msg = str(exc)
        kinds = ("too short", "blocked interval", "would reach", "fixed-acceleration family")
        event("raised: " + next((k for k in kinds if k in msg), "other"))
        return
    event("planned")
    check_trajectory(tr, limits, q0, q1, v0, v1, scale)


def test_moderate_boundary_velocities_mostly_plan():
    # The property above is not vacuous: with moderate boundary velocities in a wide range,
    # min_accel plans nearly always, and every plan meets every limit.
    rng = np.random.default_rng(11)
    planned = 0
    for _ in range(200):
        limits = sda10_like(rng, 6)
        limits = limits.replace(q_min=np.full(6, -20.0), q_max=np.full(6, 20.0))
        q0 = rng.uniform(-3, 3, 6)
        q1 = rng.uniform(-3, 3, 6)
        v0 = rng.uniform(-0.2, 0.2, 6) * limits.v_max
        v1 = rng.uniform(-0.2, 0.2, 6) * limits.v_max
        try:
            tr = plan_synchronized(q0, q1, limits, v_start=v0, v_goal=v1)
        except InfeasibleTrajectory:
            continue
        planned += 1
        check_trajectory(tr, limits, q0, q1, v0, v1, 0.8, dt=5e-3)
    assert planned >= 180


def test_min_accel_and_fixed_accel_known_answer():
    # Joint 0 limits (1 rad in 2 s at a = 1); joint 1 moves 0.25 rad in the same 2 s.
    limits = make_limits([-5, -5], [5, 5], [10, 10], [1.25, 1.25], ("lead", "follow"))
    low = plan_synchronized([0, 0], [1, -0.25], limits, accel_scale=0.8)
    assert low.duration == pytest.approx(2.0)
    np.testing.assert_allclose(low.a_phase, [1.0, -4 * 0.25 / 4.0])  # a_phase = 4 D / tm^2
    np.testing.assert_allclose(low.switch_times[0], [1.0, 1.0])
    fixed = plan_synchronized([0, 0], [1, -0.25], limits, mode="fixed_accel", accel_scale=0.8)
    assert fixed.duration == pytest.approx(2.0)
    np.testing.assert_allclose(fixed.a_phase, [1.0, -1.0])
    # 0.25 = t1 (2 - t1) -> t1 = 1 - sqrt(0.75)
    np.testing.assert_allclose(fixed.switch_times[0], [1.0, 1.0 - np.sqrt(0.75)])
    np.testing.assert_allclose(fixed.switch_times[1], [1.0, 1.0 + np.sqrt(0.75)])
    assert np.all(np.abs(low.a_phase) <= np.abs(fixed.a_phase) + 1e-15)


def test_velocity_limited_joint_cruises_at_v_max():
    limits = make_limits([-5], [5], [1.0], [2.0])
    tr = plan_synchronized([-2], [2], limits, accel_scale=1.0)
    assert tr.duration == pytest.approx(4.0 / 1.0 + 1.0 / 2.0)  # D / v + v / a
    np.testing.assert_allclose(tr.cruise_velocity, [1.0])
    np.testing.assert_allclose(tr.a_phase, [2.0])


def test_duration_is_used_as_tm():
    limits = sda10_like(np.random.default_rng(0))
    q0 = np.zeros(15)
    q1 = np.linspace(-1, 1, 15)
    tr = plan_synchronized(q0, q1, limits, duration=7.25)
    assert tr.duration == 7.25
    np.testing.assert_array_equal(tr.profile.tm, 7.25)


def test_zero_move_trajectory():
    limits = sda10_like(np.random.default_rng(1))
    q = np.linspace(-1, 1, 15)
    for mode in MODES:
        tr = plan_synchronized(q, q, limits, mode=mode)
        assert tr.duration == 0.0
        s = tr.sample(np.array([0.0, 1.0]))
        np.testing.assert_array_equal(s.q, [q, q])
        np.testing.assert_array_equal(s.v, 0.0)
        np.testing.assert_array_equal(tr.a_phase, 0.0)


def test_trajectory_interface():
    rng = np.random.default_rng(2)
    limits = sda10_like(rng)
    q0 = rng.uniform(-3, 3, 15)
    q1 = rng.uniform(-3, 3, 15)
    tr = plan_synchronized(q0, q1, limits)
    assert isinstance(tr, Trajectory)
    assert tr.names == limits.names and tr.nv == 15
    assert tr.mode == "min_accel" and tr.accel_scale == 0.8
    np.testing.assert_array_equal(tr.q_start, q0)
    np.testing.assert_array_equal(tr.q_goal, q1)
    t1, t2 = tr.switch_times
    assert t1.shape == t2.shape == tr.a_phase.shape == (15,)
    one = tr.sample(0.5)
    assert isinstance(one, TrajectorySample)
    assert one.q.shape == one.v.shape == one.a.shape == (15,)
    many = tr.sample(np.linspace(0, tr.duration, 20_000))
    assert many.q.shape == (20_000, 15)
    np.testing.assert_array_equal(many.q[0], q0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        tr.mode = "fixed_accel"
    with pytest.raises(ValueError):
        tr.q_goal[0] = 1.0  # read-only arrays


def test_blocked_duration_error_suggests_a_duration_that_works():
    # Joint 'fast' starts at 2 rad/s toward a goal only 0.5 rad ahead and must arrive at
    # 2 rad/s; joint 'slow' needs about 3 s, inside the blocked interval of 'fast'.
    limits = make_limits([-50, -50], [50, 50], [3, 3], [1, 1], ("fast", "slow"))
    kwargs = {"v_start": [2.0, 0.0], "v_goal": [2.0, 0.0], "accel_scale": 1.0}
    with pytest.raises(InfeasibleTrajectory) as info:
        plan_synchronized([0, 0], [0.5, 2.25], limits, **kwargs)
    msg = str(info.value)
    assert "joint 'fast'" in msg and "blocked interval" in msg
    suggested = float(msg.split("pass duration=")[1].rstrip(")"))
    assert suggested == pytest.approx(4 + 2 * np.sqrt(3.5))  # (2 + sqrt(3.5)) / (a / 2)
    tr = plan_synchronized([0, 0], [0.5, 2.25], limits, duration=suggested, **kwargs)
    check_trajectory(tr, limits, [0, 0], [0.5, 2.25], [2, 0], [2, 0], 1.0)


def test_overshoot_out_of_range_raises():
    # 1 rad/s toward q_max = 1 from 0.9 at a = 1: braking needs 0.5 rad, the range has 0.1.
    limits = make_limits([-1], [1], [2], [1], ("wrist",))
    with pytest.raises(InfeasibleTrajectory, match=r"joint 'wrist' would reach q=1\.4"):
        plan_synchronized([0.9], [0.0], limits, v_start=[1.0], accel_scale=1.0)


def test_fixed_accel_gap_names_joint_and_suggests_min_accel():
    limits = make_limits([-50], [50], [5], [1], ("elbow",))
    kwargs = {"v_goal": [1.0], "accel_scale": 1.0, "duration": 2.0}
    with pytest.raises(InfeasibleTrajectory, match=r"joint 'elbow'.*min_accel"):
        plan_synchronized([0], [1.0], limits, mode="fixed_accel", **kwargs)
    tr = plan_synchronized([0], [1.0], limits, mode="min_accel", **kwargs)
    check_trajectory(tr, limits, [0], [1.0], [0], [1.0], 1.0)


# ------------------------------------------------------------------ bad input


@pytest.fixture
def lim3():
    return make_limits([-1, -2, -3], [1, 2, 3], [1, 2, 3], [1, 2, 3], ("s", "l", "e"))


def test_start_or_goal_outside_limits(lim3):
    with pytest.raises(InfeasibleTrajectory, match=r"q_goal\[1\] \(joint 'l'\) = 2\.5 .*\[-2, 2\]"):
        plan_synchronized([0, 0, 0], [0, 2.5, 0], lim3)
    with pytest.raises(InfeasibleTrajectory, match=r"q_start\[0\] \(joint 's'\) = -1\.5"):
        plan_synchronized([-1.5, 0, 0], [0, 0, 0], lim3)


def test_boundary_velocity_above_v_max(lim3):
    with pytest.raises(
        InfeasibleTrajectory, match=r"v_goal\[2\] \(joint 'e'\) = 3\.5 exceeds v_max.*\[-3, 3\]"
    ):
        plan_synchronized([0, 0, 0], [0, 0, 1], lim3, v_goal=[0, 0, 3.5])
    with pytest.raises(InfeasibleTrajectory, match=r"v_start\[0\] \(joint 's'\)"):
        plan_synchronized([0, 0, 0], [0, 0, 1], lim3, v_start=[-1.01, 0, 0])


def test_mismatched_length(lim3):
    with pytest.raises(ConfigError, match=r"q_goal must have shape \(3,\).*got shape \(2,\)"):
        plan_synchronized([0, 0, 0], [0, 0], lim3)
    with pytest.raises(ConfigError, match=r"v_start must have shape \(3,\)"):
        plan_synchronized([0, 0, 0], [0, 0, 0], lim3, v_start=[0, 0, 0, 0])


def test_nan_input(lim3):
    with pytest.raises(ConfigError, match=r"q_start\[1\] \(joint 'l'\) must be finite"):
        plan_synchronized([0, np.nan, 0], [0, 0, 0], lim3)
    with pytest.raises(ConfigError, match=r"v_goal\[2\] \(joint 'e'\) must be finite"):
        plan_synchronized([0, 0, 0], [0, 0, 0], lim3, v_goal=[0, 0, np.inf])
    with pytest.raises(ConfigError, match="duration must be a finite"):
        plan_synchronized([0, 0, 0], [0, 0, 1], lim3, duration=float("nan"))


def test_bad_mode_lists_options(lim3):
    with pytest.raises(ConfigError, match=r"mode must be one of 'min_accel', 'fixed_accel'.*'x'"):
        plan_synchronized([0, 0, 0], [0, 0, 1], lim3, mode="x")


@pytest.mark.parametrize("scale", [0.0, -0.5, 1.01, float("nan")])
def test_bad_accel_scale(lim3, scale):
    with pytest.raises(ConfigError, match=r"accel_scale must be in \(0, 1\]"):
        plan_synchronized([0, 0, 0], [0, 0, 1], lim3, accel_scale=scale)


def test_duration_too_short_names_joint_and_shortest(lim3):
    # joint 'e': 3 rad at a = 3 * 0.8: 2 sqrt(3 / 2.4) = 2.2361 s; joint 's': 0.5 rad -> 1.58 s
    with pytest.raises(InfeasibleTrajectory) as info:
        plan_synchronized([0, 0, -1.5], [0.5, 0, 1.5], lim3, duration=1.0)
    msg = str(info.value)
    assert "duration=1 s is too short" in msg
    assert "joint 'e'" in msg
    assert "shortest feasible duration is 2.23606798 s" in msg


def test_unknown_keyword_and_wrong_limits(lim3):
    with pytest.raises(TypeError):
        plan_synchronized([0, 0, 0], [0, 0, 1], lim3, speed=2.0)
    with pytest.raises(ConfigError, match="limits must be a JointLimits"):
        plan_synchronized([0, 0, 0], [0, 0, 1], {"v_max": 1})


def test_every_planning_name_imports():
    for name in planning.__all__:
        assert getattr(planning, name) is not None, name
