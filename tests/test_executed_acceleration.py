"""The executed acceleration in the record: the plant's, at every physics substep, every joint.

``res.a`` holds, per control period and joint, the physics substep's velocity change over the
physics step of largest magnitude, with its sign. Checked here against the velocities the
record itself holds, and against a disturbance that breaks a limit in one substep only.
"""

import numpy as np
import pytest

import dualarm as da
from dualarm.metrics import accel_limit_violations, accel_peak_ratio, compute_all
from dualarm.run import prepare_run
from dualarm.scenario import load_scenario
from dualarm.sim.loop import Episode, run

DURATION_S = 0.6


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("sda10-free-tracking").with_overrides(
        {
            "task.waypoints": ["ready", "home"],
            "task.segment_duration_s": [3.0],
            "task.dwell_s": 0.0,
            "timing.settle_s": 0.0,  # so the plant's clock (the disturbance's t_s) is the record's
        }
    )


def _run(scenario, disturbance=None, **overrides):
    setup = prepare_run(scenario.with_overrides(overrides) if overrides else scenario, "pid")
    setup.plant.joint_disturbance = disturbance
    full = setup.episode
    episode = Episode(
        setup.plant, setup.controller, setup.task, full.sensor, full.timing, duration_s=DURATION_S
    )
    return run(episode, seed=0), episode


def test_one_substep_per_period_is_the_velocity_difference(scenario):
    res, episode = _run(scenario, **{"timing.physics_dt_s": 0.001})
    assert episode.n_substeps == 1
    dv_dt = np.diff(res.v, axis=0) / res.control_dt_s
    np.testing.assert_allclose(res.a[1:], dv_dt, rtol=1e-9, atol=1e-9)


def test_the_period_peak_bounds_the_mean_acceleration(scenario):
    res, episode = _run(scenario)
    assert episode.n_substeps == 2
    mean = np.diff(res.v, axis=0) / res.control_dt_s  # the two substeps' mean
    # the larger of |a1|, |a2| is at least |(a1 + a2) / 2|
    assert np.all(np.abs(res.a[1:]) >= np.abs(mean) - 1e-9)
    # ... and not the mean itself: the record keeps the substep, not the average
    assert np.max(np.abs(np.abs(res.a[1:]) - np.abs(mean))) > 1e-6


def test_a_limit_broken_in_one_substep_on_the_torso_is_counted(scenario):
    robot = scenario.load_robot()
    torso = robot.groups["torso"][0]
    dyn = da.Dynamics(robot)
    m_torso = dyn.mass_matrix(robot.pose("ready"))[torso, torso]
    a_max = robot.limits.a_max[torso]
    kick_nm = 8.0 * a_max * m_torso  # about 8 a_max for one physics step (0.5 ms)
    t_kick = 0.3001  # inside the first substep of the control period starting at 0.3 s

    def disturbance(t_s, q, v):
        tau = np.zeros(robot.nv)
        if t_kick - 2.5e-4 <= t_s < t_kick:
            tau[torso] = kick_nm
        return tau

    quiet, _ = _run(scenario)
    kicked, episode = _run(scenario, disturbance)
    physics_dt = episode.timing.physics_dt_s
    row = int(np.flatnonzero(np.isclose(kicked.t, 0.301))[0])  # the period ending at 0.301 s
    # the kick lasts one of the period's two substeps: the period's record is that substep
    assert kicked.a[row, torso] > 5.0 * a_max
    assert abs(quiet.a[row, torso]) < a_max
    # the velocity change over the whole period is the kick's substep plus a quiet one
    dv = kicked.v[row, torso] - kicked.v[row - 1, torso]
    assert dv == pytest.approx(kicked.a[row, torso] * physics_dt, rel=0.2)
    # the start from rest without a settle breaks limits too; the kick adds its own sample
    torso_quiet = accel_limit_violations(quiet, "torso")
    assert accel_limit_violations(kicked, "torso") >= torso_quiet + 1
    assert accel_limit_violations(kicked) >= accel_limit_violations(quiet, "arm") + torso_quiet + 1
    assert accel_peak_ratio(kicked) > 5.0 > accel_peak_ratio(quiet, "torso")
    metrics = compute_all(kicked)
    assert metrics["accel_limit_violations_torso"] == accel_limit_violations(kicked, "torso")
    assert metrics["accel_peak_ratio_torso"] == accel_peak_ratio(kicked)


def test_tracking_error_compares_state_and_reference_at_the_same_time(scenario):
    res, episode = _run(scenario)
    dt = res.control_dt_s
    np.testing.assert_allclose(res.t, (np.arange(res.n_steps) + 1) * dt, rtol=0, atol=1e-12)
    ref = episode.task.reference.sample(res.t)
    np.testing.assert_array_equal(res.q_ref, ref.q)
    np.testing.assert_array_equal(res.a_ref, ref.a)
