"""Cross-check against Ruckig (time-optimal, infinite jerk = acceleration-limited profiles).

What holds, and why:

- Ruckig with ``max_jerk = inf`` plans second-order (acceleration-limited) profiles. Its
  time-synchronised non-limiting joints keep the full acceleration and lower the cruise
  velocity (accelerate at ``a_max`` for ``t1``, cruise, decelerate at ``a_max``): exactly our
  ``fixed_accel`` family. So ``fixed_accel`` with ``accel_scale=1`` matches Ruckig in duration
  *and* in position along the way, for every joint; ``test_ruckig_uses_the_fixed_accel_family``
  checks that shape on Ruckig's own profiles.
- ``min_accel`` is a different family (least acceleration, no cruise): it matches Ruckig's
  duration only (the limiting joint is time-optimal in both), and positions of the limiting
  joint(s); the other joints differ in shape by design, using no more acceleration.
- With boundary velocities (single joint): our time-optimal duration equals Ruckig's, and our
  feasible-duration set (including blocked intervals) agrees with whether Ruckig can meet a
  requested ``minimum_duration`` exactly.
"""

import math

import numpy as np
import pytest
import ruckig

from dualarm import JointLimits
from dualarm.planning import JointMove, duration_bounds, plan_synchronized, solve_min_accel

N_MOVES = 200
N_JOINTS = 15
N_TIMES = 50


def sda10_like_limits(rng, n=N_JOINTS):
    return JointLimits(
        np.full(n, -np.pi),
        np.full(n, np.pi),
        rng.uniform(2.3, 7.0, n),
        rng.uniform(1.5, 8.0, n),
        np.full(n, 100.0),
    )


def ruckig_plan(q0, q1, v_max, a_max, v0=None, v1=None, minimum_duration=None):
    n = len(q0)
    inp = ruckig.InputParameter(n)
    inp.current_position = list(map(float, q0))
    inp.current_velocity = [0.0] * n if v0 is None else list(map(float, v0))
    inp.current_acceleration = [0.0] * n
    inp.target_position = list(map(float, q1))
    inp.target_velocity = [0.0] * n if v1 is None else list(map(float, v1))
    inp.target_acceleration = [0.0] * n
    inp.max_velocity = list(map(float, v_max))
    inp.max_acceleration = list(map(float, a_max))
    inp.max_jerk = [math.inf] * n
    inp.synchronization = ruckig.Synchronization.Time
    if minimum_duration is not None:
        inp.minimum_duration = float(minimum_duration)
    traj = ruckig.Trajectory(n)
    result = ruckig.Ruckig(n).calculate(inp, traj)
    assert result in (ruckig.Result.Working, ruckig.Result.Finished), result
    return traj


@pytest.fixture(scope="module")
def comparisons():
    """Plan 200 random rest-to-rest 15-joint moves with both planners, once."""
    rng = np.random.default_rng(2024)
    rows = []
    for _ in range(N_MOVES):
        limits = sda10_like_limits(rng)
        q0 = rng.uniform(-3.0, 3.0, N_JOINTS)
        q1 = rng.uniform(-3.0, 3.0, N_JOINTS)
        fixed = plan_synchronized(q0, q1, limits, mode="fixed_accel", accel_scale=1.0)
        low = plan_synchronized(q0, q1, limits, mode="min_accel", accel_scale=1.0)
        ref = ruckig_plan(q0, q1, limits.v_max, limits.a_max)
        times = np.linspace(0.0, ref.duration, N_TIMES)
        ref_q = np.array([ref.at_time(float(t))[0] for t in times])
        rows.append((limits, fixed, low, ref, times, ref_q))
    return rows


def test_fixed_accel_matches_ruckig_duration_and_positions(comparisons):
    dur_diff = max(abs(fixed.duration - ref.duration) for _, fixed, _, ref, _, _ in comparisons)
    pos_diff = max(
        float(np.abs(fixed.sample(times).q - ref_q).max())
        for _, fixed, _, _, times, ref_q in comparisons
    )
    print(
        f"\nfixed_accel vs ruckig over {len(comparisons)} moves x {N_JOINTS} joints: "
        f"max |duration diff| = {dur_diff:.3g} s, max |q diff| = {pos_diff:.3g} rad"
    )
    assert dur_diff < 1e-6
    assert pos_diff < 1e-6


def test_min_accel_same_duration_and_no_more_acceleration(comparisons):
    for limits, fixed, low, ref, times, ref_q in comparisons:
        assert abs(low.duration - ref.duration) < 1e-6
        assert np.all(np.abs(low.a_phase) <= np.abs(fixed.a_phase) * (1 + 1e-12) + 1e-15)
        # the limiting joint runs the same time-optimal profile in both families
        j = int(np.argmax(np.abs(low.a_phase) / limits.a_max))
        np.testing.assert_allclose(low.sample(times).q[:, j], ref_q[:, j], atol=1e-6)


def test_ruckig_uses_the_fixed_accel_family(comparisons):
    # Every Ruckig joint profile is accelerate at +-a_max / cruise / decelerate at -+a_max
    # (the later phases are empty), with our phase durations t1, t2 - t1, tm - t2.
    for limits, fixed, _, ref, _, _ in comparisons:
        t1, t2 = fixed.switch_times
        for j, prof in enumerate(ref.profiles[0]):
            acc = np.array(prof.a[:3])
            dts = np.array(prof.t[:3])
            assert np.all(np.array(prof.t[3:]) == 0.0)
            assert acc[1] == 0.0 and acc[0] == -acc[2]
            if dts[0] > 1e-12:
                assert abs(acc[0]) == pytest.approx(limits.a_max[j], rel=1e-12)
                assert np.sign(acc[0]) == np.sign(fixed.a_phase[j])
            if abs(fixed.a_phase[j]) > 0:
                np.testing.assert_allclose(
                    dts, [t1[j], t2[j] - t1[j], fixed.duration - t2[j]], atol=1e-6
                )


def test_time_optimal_duration_with_boundary_velocities_matches_ruckig():
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(300):
        v_max = rng.uniform(0.5, 5.0)
        a_max = rng.uniform(0.5, 8.0)
        v0 = rng.uniform(-v_max, v_max) * (rng.random() < 0.8)
        v1 = rng.uniform(-v_max, v_max) * (rng.random() < 0.8)
        q1 = rng.uniform(-3.0, 3.0)
        b = duration_bounds(JointMove(0.0, q1, a_max, v_max, v_start=v0, v_goal=v1))
        ref = ruckig_plan([0.0], [q1], [v_max], [a_max], [v0], [v1])
        worst = max(worst, abs(float(b.t_min) - ref.duration))
        # the time-optimal profile is unique: positions agree along the way
        prof = solve_min_accel(JointMove(0.0, q1, a_max, v_max, v_start=v0, v_goal=v1), b.t_min)
        times = np.linspace(0.0, ref.duration, 20)
        ref_q = [ref.at_time(float(t))[0][0] for t in times]
        np.testing.assert_allclose(prof.sample(times).q, ref_q, atol=1e-6)
    assert worst < 1e-9


def test_blocked_intervals_agree_with_ruckig():
    rng = np.random.default_rng(8)
    blocked_seen = 0
    for _ in range(300):
        v_max = rng.uniform(0.5, 5.0)
        a_max = rng.uniform(0.5, 8.0)
        v0 = rng.uniform(-v_max, v_max)
        v1 = v0 if rng.random() < 0.5 else rng.uniform(-v_max, v_max)
        q1 = rng.uniform(-1.0, 1.0)
        b = duration_bounds(JointMove(0.0, q1, a_max, v_max, v_start=v0, v_goal=v1))
        candidates = [float(b.t_min) * rng.uniform(1.0, 4.0)]
        if np.isfinite(b.blocked_from):
            blocked_seen += 1
            lo, hi = float(b.blocked_from), float(b.blocked_until)
            candidates += [0.5 * (lo + hi), lo + 0.01 * (hi - lo), hi * 1.001]
        for tm in candidates:
            ref = ruckig_plan([0.0], [q1], [v_max], [a_max], [v0], [v1], minimum_duration=tm)
            ruckig_meets_tm = abs(ref.duration - tm) < 1e-9
            assert bool(b.feasible(tm)) == ruckig_meets_tm, (q1, v0, v1, a_max, v_max, tm)
    assert blocked_seen > 20
