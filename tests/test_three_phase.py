"""Single-joint three-phase closed forms (paper eq. 4-8): known answers and exact integration."""

from fractions import Fraction

import numpy as np
import pytest

from dualarm.errors import ConfigError, InfeasibleTrajectory
from dualarm.planning import (
    JointMove,
    ThreePhaseProfile,
    duration_bounds,
    min_duration,
    solve_fixed_accel,
    solve_min_accel,
)


def exact_state(profile_args, t):
    """Reference state at time t by exact rational integration of the piecewise-constant accel.

    Before 0 the start state, after tm constant velocity (the documented convention).
    """
    q_start, v_start, a_phase, t1, t2, tm = (Fraction(float(x)) for x in profile_args)
    t = Fraction(float(t))
    t = max(t, Fraction(0))
    q, v = q_start, v_start
    clock = Fraction(0)
    for end, acc in ((t1, a_phase), (t2, Fraction(0)), (tm, -a_phase), (None, Fraction(0))):
        stop = t if end is None else min(t, end)
        dt = stop - clock
        if dt > 0:
            q += v * dt + acc * dt * dt / 2
            v += acc * dt
            clock = stop
        if end is not None and t < end:
            return float(q), float(v), float(acc)
    return float(q), float(v), 0.0


def random_profile_args(rng):
    tm = rng.uniform(0.1, 5.0)
    t1, t2 = np.sort(rng.uniform(0.0, tm, 2))
    return (rng.uniform(-3, 3), rng.uniform(-4, 4), rng.uniform(-8, 8), t1, t2, tm)


def test_closed_form_matches_exact_piecewise_integration():
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(60):
        args = random_profile_args(rng)
        prof = ThreePhaseProfile(*args)
        times = np.concatenate([[-0.5, 0.0], rng.uniform(-0.2, args[5] + 1.0, 40), [args[5]]])
        s = prof.sample(times)
        for i, t in enumerate(times):
            q, v, a = exact_state(args, t)
            worst = max(worst, abs(s.q[i] - q), abs(s.v[i] - v))
            assert s.a[i] == pytest.approx(a, abs=1e-12)
    assert worst < 1e-12


def test_closed_form_matches_trapezoid_on_grid_through_switch_times():
    # Velocity is piecewise linear and acceleration piecewise constant, so the trapezoid rule
    # is exact on a grid whose steps land on t1, t2, tm.
    rng = np.random.default_rng(2)
    for _ in range(20):
        args = random_profile_args(rng)
        q_start, v_start, a_phase, t1, t2, tm = args
        prof = ThreePhaseProfile(*args)
        knots = [0.0, t1, t2, tm]
        grid = np.unique(
            np.concatenate([np.linspace(a, b, 200) for a, b in zip(knots[:-1], knots[1:])])
        )
        s = prof.sample(grid)
        mid = 0.5 * (grid[1:] + grid[:-1])
        acc_mid = prof.sample(mid).a  # the constant acceleration of each step
        v = v_start + np.concatenate([[0.0], np.cumsum(acc_mid * np.diff(grid))])
        q = q_start + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(grid))])
        np.testing.assert_allclose(s.v, v, rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.q, q, rtol=0, atol=1e-12)


def test_eq7_and_eq8_give_the_end_state():
    rng = np.random.default_rng(3)
    for _ in range(50):
        args = random_profile_args(rng)
        prof = ThreePhaseProfile(*args)
        q, v, _ = exact_state(args, args[5])
        # eq. 7 and 8 as printed, the paper's (phi_0, delta_0, phi) being these three
        q_start, v_start, a_phase, t1, t2, tm = args
        eq7 = q_start - a_phase * (t1**2 + t2**2 + tm**2) / 2 + v_start * tm + a_phase * t1 * tm
        eq7 += a_phase * t2 * tm
        eq8 = a_phase * t1 - a_phase * tm + a_phase * t2 + v_start
        assert float(prof.q_end) == pytest.approx(eq7, abs=1e-12)
        assert float(prof.v_end) == pytest.approx(eq8, abs=1e-12)
        assert float(prof.q_end) == pytest.approx(q, abs=1e-12)
        assert float(prof.v_end) == pytest.approx(v, abs=1e-12)


def test_sampling_convention_outside_the_motion():
    prof = ThreePhaseProfile(0.5, 0.3, 2.0, 0.4, 1.0, 1.5)
    start = prof.sample(0.0)
    before = prof.sample(-3.0)
    assert (before.q, before.v, before.a) == (start.q, start.v, start.a)
    after = prof.sample(1.5 + 2.0)
    assert float(after.v) == pytest.approx(float(prof.v_end), abs=1e-15)
    assert float(after.q) == pytest.approx(float(prof.q_end + 2.0 * prof.v_end), abs=1e-12)
    assert float(after.a) == 0.0


@pytest.mark.parametrize("solver", [solve_fixed_accel, solve_min_accel])
def test_rest_to_rest_paper_identity(solver):
    rng = np.random.default_rng(4)
    n = 40
    a = rng.uniform(1.5, 8, n)
    v = rng.uniform(2.3, 7, n)
    q0 = rng.uniform(-3, 3, n)
    q1 = rng.uniform(-3, 3, n)
    tm = min_duration(JointMove(q0, q1, a, v)) * rng.uniform(1.0, 3.0, n)
    prof = solver(JointMove(q0, q1, a, v), tm)
    np.testing.assert_allclose(prof.t2, prof.tm - prof.t1, atol=1e-12)
    np.testing.assert_allclose(prof.a_phase * prof.t1 * (prof.tm - prof.t1), q1 - q0, atol=1e-12)
    np.testing.assert_allclose(prof.q_end, q1, atol=1e-12)
    np.testing.assert_allclose(prof.v_end, 0.0, atol=1e-12)
    assert np.all(np.abs(prof.a_phase) <= a * (1 + 1e-12))
    assert np.all(np.abs(prof.cruise_velocity) <= v * (1 + 1e-12))


def test_min_accel_rest_triangle_known_answer():
    prof = solve_min_accel(JointMove(0.0, 1.0, 10.0, 10.0), 2.0)
    assert float(prof.a_phase) == pytest.approx(4 * 1.0 / 2.0**2)  # a_phase = 4 D / tm^2 (eq. 7)
    assert float(prof.t1) == float(prof.t2) == pytest.approx(1.0)  # t1 = t2 = tm / 2


def test_min_accel_pins_cruise_at_v_max_when_triangle_too_fast():
    # Triangle peak would be 2 D / tm = 1.6 > v_max = 1: cruise pinned at 1,
    # |a_phase| = V^2 / (V tm - D) = 1 / (2.5 - 2) = 2, ramps of V/a_phase = 0.5 s.
    prof = solve_min_accel(JointMove(0.0, 2.0, 3.0, 1.0), 2.5)
    assert float(prof.cruise_velocity) == pytest.approx(1.0, abs=1e-15)
    assert float(prof.a_phase) == pytest.approx(2.0)
    assert float(prof.t1) == pytest.approx(0.5)
    assert float(prof.t2) == pytest.approx(2.0)
    assert float(prof.q_end) == pytest.approx(2.0, abs=1e-12)


def test_fixed_accel_rest_known_answer():
    # |D| = a t1 (tm - t1): D = 0.75, a = 1, tm = 2 -> t1 = 0.5, cruise 0.5.
    prof = solve_fixed_accel(JointMove(0.0, -0.75, 1.0, 5.0), 2.0)
    assert float(prof.a_phase) == -1.0
    assert float(prof.t1) == pytest.approx(0.5)
    assert float(prof.t2) == pytest.approx(1.5)
    assert float(prof.cruise_velocity) == pytest.approx(-0.5)


def test_min_duration_rest_known_answers():
    # triangle: 2 sqrt(D / a); trapezoid: D / v + v / a
    assert float(min_duration(JointMove(0.0, 2.0, 2.0, 10.0))) == pytest.approx(2.0)
    assert float(min_duration(JointMove(1.0, -3.0, 2.0, 1.0))) == pytest.approx(
        4.0 / 1.0 + 1.0 / 2.0
    )
    assert float(min_duration(JointMove(0.3, 0.3, 2.0, 1.0))) == 0.0


def test_min_duration_with_boundary_velocities_known_answers():
    # Cruising at v_max the whole way.
    assert float(
        min_duration(JointMove(0.0, 3.0, 1.0, 2.0, v_start=2.0, v_goal=2.0))
    ) == pytest.approx(1.5)
    # Straight braking from 1 to 0 at a = 2 covers 1/4 in 1/2 s.
    t = float(min_duration(JointMove(0.0, 0.25, 2.0, 5.0, v_start=1.0)))
    assert t == pytest.approx(0.5)
    # Start moving away from the goal: +a up to the peak vp, vp^2 = a D + (v0^2 + v1^2) / 2,
    # then -a down to rest; duration (2 vp - v0 - v1) / a.
    vp = np.sqrt(1.0 * 2.0 + 0.5 * 1.0)
    t = float(min_duration(JointMove(0.0, 2.0, 1.0, 10.0, v_start=-1.0)))
    assert t == pytest.approx((2 * vp + 1.0) / 1.0)


def test_blocked_interval_known_answer():
    # v0 = v1 = -2, D = -0.5, a = 1, v_max = 3: feasible [0.2426, 0.2583] U [7.7417, inf).
    b = duration_bounds(JointMove(0.0, -0.5, 1.0, 3.0, v_start=-2.0, v_goal=-2.0))
    assert float(b.t_min) == pytest.approx(2 * np.sqrt(4.5) - 4)
    assert float(b.blocked_from) == pytest.approx(4 - 2 * np.sqrt(3.5))
    assert float(b.blocked_until) == pytest.approx(4 + 2 * np.sqrt(3.5))
    assert b.feasible(0.25) and not b.feasible(1.0) and b.feasible(8.0)
    # At tm = 1 even the +a triangle (peak (a tm + v0 + v1)/2 = -1.5) travels
    # (2 (-1.5)^2 - 8) / 2 = -1.75 < -0.5: every profile overshoots.
    with pytest.raises(InfeasibleTrajectory, match=r"blocked interval \(0\.258"):
        solve_min_accel(JointMove(0.0, -0.5, 1.0, 3.0, v_start=-2.0, v_goal=-2.0), 1.0)
    for solver in (solve_min_accel, solve_fixed_accel):
        prof = solver(JointMove(0.0, -0.5, 1.0, 3.0, v_start=-2.0, v_goal=-2.0), 8.0)
        assert float(prof.q_end) == pytest.approx(-0.5, abs=1e-12)
        assert float(prof.v_end) == pytest.approx(-2.0, abs=1e-12)


def test_rest_to_rest_has_no_blocked_interval():
    rng = np.random.default_rng(5)
    b = duration_bounds(JointMove(rng.uniform(-3, 3, 100), rng.uniform(-3, 3, 100), 2.0, 3.0))
    assert np.all(np.isnan(b.blocked_from)) and np.all(np.isnan(b.blocked_until))


def test_general_boundary_velocities_meet_goal_and_limits():
    rng = np.random.default_rng(6)
    n = 400
    a = rng.uniform(0.5, 8, n)
    v = rng.uniform(0.5, 5, n)
    q0 = rng.uniform(-3, 3, n)
    q1 = rng.uniform(-3, 3, n)
    v0 = rng.uniform(-1, 1, n) * v
    v1 = rng.uniform(-1, 1, n) * v
    b = duration_bounds(JointMove(q0, q1, a, v, v_start=v0, v_goal=v1))
    tm = b.t_min * rng.uniform(1.0, 3.0, n)
    ok = b.feasible(tm)
    assert ok.mean() > 0.5
    sl = np.flatnonzero(ok)
    prof = solve_min_accel(
        JointMove(q0[sl], q1[sl], a[sl], v[sl], v_start=v0[sl], v_goal=v1[sl]), tm[sl]
    )
    np.testing.assert_allclose(prof.q_end, q1[sl], atol=1e-9)
    np.testing.assert_allclose(prof.v_end, v1[sl], atol=1e-9)
    assert np.all(np.abs(prof.a_phase) <= a[sl] * (1 + 1e-9))
    assert np.all(prof.peak_velocity <= v[sl] * (1 + 1e-9))
    assert np.all((prof.t1 >= 0) & (prof.t1 <= prof.t2) & (prof.t2 <= prof.tm))
    # The time-optimal duration is met by both modes, with |a_phase| = a.
    for solver in (solve_min_accel, solve_fixed_accel):
        prof = solver(JointMove(q0, q1, a, v, v_start=v0, v_goal=v1), b.t_min)
        np.testing.assert_allclose(prof.q_end, q1, atol=1e-9)
        np.testing.assert_allclose(prof.v_end, v1, atol=1e-9)
        moving = prof.peak_acceleration > 0
        np.testing.assert_allclose(np.abs(prof.a_phase[moving]), a[moving], rtol=1e-9)


def test_min_accel_never_exceeds_fixed_accel():
    rng = np.random.default_rng(7)
    n = 400
    a = rng.uniform(0.5, 8, n)
    v = rng.uniform(0.5, 5, n)
    q0 = rng.uniform(-3, 3, n)
    q1 = rng.uniform(-3, 3, n)
    v0 = rng.uniform(-1, 1, n) * v * (rng.random(n) < 0.5)
    v1 = rng.uniform(-1, 1, n) * v * (rng.random(n) < 0.5)
    b = duration_bounds(JointMove(q0, q1, a, v, v_start=v0, v_goal=v1))
    tm = b.t_min * rng.uniform(1.0, 3.0, n)
    checked = 0
    for i in np.flatnonzero(b.feasible(tm)):
        move = JointMove(q0[i], q1[i], a[i], v[i], v_start=v0[i], v_goal=v1[i])
        low = solve_min_accel(move, tm[i])
        # The |a_phase| = a family misses the open gap between "cruise at min(v0, v1), then ramp"
        # and "ramp, then cruise at max(v0, v1)": D in (min tm + dv^2/2a, max tm - dv^2/2a).
        dv2 = (v1[i] - v0[i]) ** 2 / (2 * a[i])
        gap = (min(v0[i], v1[i]) * tm[i] + dv2, max(v0[i], v1[i]) * tm[i] - dv2)
        in_gap = gap[0] < q1[i] - q0[i] < gap[1]
        try:
            fixed = solve_fixed_accel(move, tm[i])
        except InfeasibleTrajectory as exc:
            assert in_gap and v0[i] != v1[i] and "min_accel" in str(exc)
            continue
        assert not in_gap
        assert low.peak_acceleration <= fixed.peak_acceleration * (1 + 1e-9)
        checked += 1
    assert checked > 200


def test_fixed_accel_gap_raises_and_min_accel_reaches_it():
    # v0 = 0, v1 = 1, a = 1, tm = 2: |a_phase| = 1 covers D <= 0.5 (cruise at 0, then accelerate)
    # and D >= 1.5 (accelerate, cruise at 1); D = 1 (the mean velocity) needs a_phase = 1/2.
    with pytest.raises(InfeasibleTrajectory, match="min_accel"):
        solve_fixed_accel(JointMove(0.0, 1.0, 1.0, 5.0, v_goal=1.0), 2.0)
    prof = solve_min_accel(JointMove(0.0, 1.0, 1.0, 5.0, v_goal=1.0), 2.0)
    # one constant acceleration of 1/2 (as a lone phase 1 or a lone phase 3)
    assert float(prof.peak_acceleration) == pytest.approx(0.5)
    np.testing.assert_allclose(prof.sample([0.1, 1.0, 1.9]).a, 0.5)
    assert float(prof.q_end) == pytest.approx(1.0, abs=1e-12)


def test_zero_move_is_an_all_zero_profile():
    assert float(min_duration(JointMove(0.7, 0.7, 1.0, 1.0))) == 0.0
    for solver in (solve_min_accel, solve_fixed_accel):
        prof = solver(JointMove(0.7, 0.7, 1.0, 1.0), 0.0)
        assert float(prof.a_phase) == float(prof.t1) == float(prof.t2) == float(prof.tm) == 0.0
        s = prof.sample([0.0, 1.0])
        np.testing.assert_array_equal(s.q, [0.7, 0.7])
        np.testing.assert_array_equal(s.v, [0.0, 0.0])
        prof = solver(JointMove(0.7, 0.7, 1.0, 1.0), 2.0)  # stays put for 2 s
        assert float(prof.a_phase) == 0.0 and float(prof.peak_velocity) == 0.0


def test_position_extrema_are_exact():
    rng = np.random.default_rng(8)
    for _ in range(200):
        args = random_profile_args(rng)
        prof = ThreePhaseProfile(*args)
        lo, hi = prof.position_extrema()
        q = prof.sample(np.linspace(0, args[5], 4001)).q
        assert lo <= q.min() + 1e-12 and hi >= q.max() - 1e-12
        # the extrema are attained (dense grid within O(dt^2 * |a_phase|))
        assert lo >= q.min() - 1e-5 and hi <= q.max() + 1e-5


def test_overshoot_extremum_known_answer():
    # Start at 0 moving at -1 rad/s, a_phase = +2: velocity crosses zero at t = 0.5, q = -0.25.
    prof = ThreePhaseProfile(0.0, -1.0, 2.0, 1.0, 1.5, 2.0)
    lo, hi = prof.position_extrema()
    assert float(lo) == pytest.approx(-0.25)
    assert float(hi) == pytest.approx(float(prof.q_end))


def test_vectorised_shapes():
    scalar = ThreePhaseProfile(0.0, 0.0, 1.0, 0.5, 1.0, 1.5)
    assert scalar.sample(0.3).q.shape == ()
    assert scalar.sample(np.zeros(7)).q.shape == (7,)
    many = solve_min_accel(JointMove(np.zeros(4), np.arange(1.0, 5.0), 2.0, 3.0), 3.0)
    assert many.shape == (4,)
    assert many.sample(0.3).q.shape == (4,)
    s = many.sample(np.zeros((2, 3)))
    assert s.q.shape == s.v.shape == s.a.shape == (2, 3, 4)
    t = np.linspace(0, 3, 11)
    full = many.sample(t)
    for j in range(4):
        one = ThreePhaseProfile(many.q_start[j], 0.0, many.a_phase[j], many.t1[j], many.t2[j], 3.0)
        np.testing.assert_array_equal(one.sample(t).q, full.q[:, j])


def test_joint_move_is_checked_once_and_broadcasts_with_tm():
    move = JointMove(0.0, np.array([1.0, 2.0, 3.0]), 2.0, 3.0)
    assert move.shape == (3,)
    assert not move.q_start.flags.writeable
    np.testing.assert_array_equal(move.q_start, np.zeros(3))
    np.testing.assert_array_equal(move.displacement, [1.0, 2.0, 3.0])
    tm = min_duration(move) * 1.5
    for solver in (solve_min_accel, solve_fixed_accel):
        prof = solver(move, tm)
        assert prof.shape == (3,)
        np.testing.assert_allclose(prof.q_end, [1.0, 2.0, 3.0], atol=1e-12)
    one = solve_min_accel(JointMove(0.0, 1.0, 2.0, 3.0), [1.5, 2.0])  # tm sets the shape
    assert one.shape == (2,)
    np.testing.assert_allclose(one.q_end, 1.0, atol=1e-12)


def test_profile_validation():
    with pytest.raises(ConfigError, match="t1 <= t2"):
        ThreePhaseProfile(0.0, 0.0, 1.0, 1.0, 0.5, 2.0)
    with pytest.raises(ConfigError, match="exceeds tm"):
        ThreePhaseProfile(0.0, 0.0, 1.0, 0.5, 2.5, 2.0)
    with pytest.raises(ConfigError, match="a_phase must be finite"):
        ThreePhaseProfile(0.0, 0.0, np.nan, 0.5, 1.0, 2.0)
    with pytest.raises(ConfigError, match="broadcast"):
        ThreePhaseProfile(np.zeros(2), 0.0, np.ones(3), 0.5, 1.0, 2.0)
    prof = ThreePhaseProfile(0.0, 0.0, 1.0, 0.5, 1.0, 2.0)
    with pytest.raises(ConfigError, match="finite"):
        prof.sample(np.nan)
    with pytest.raises(InfeasibleTrajectory, match=r"v_start .*\[-v_max, v_max\] = \[-1, 1\]"):
        solve_min_accel(JointMove(0.0, 1.0, 1.0, 1.0, v_start=1.5), 2.0)
    with pytest.raises(ConfigError, match="a_max must be > 0"):
        min_duration(JointMove(0.0, 1.0, 0.0, 1.0))
    with pytest.raises(ConfigError, match="tm must be >= 0 s; entry 1 is -1"):
        solve_min_accel(JointMove(0.0, 1.0, 1.0, 1.0), [2.0, -1.0])
    with pytest.raises(ConfigError, match=r"broadcast to one shape, got q_start\(2,\)"):
        solve_min_accel(JointMove(np.zeros(2), 1.0, 1.0, 1.0), np.ones(3))
    with pytest.raises(InfeasibleTrajectory, match="joint 'elbow' needs at least 2"):
        solve_fixed_accel(JointMove([0.0], [1.0], 1.0, 5.0), [1.0], names=("elbow",))
