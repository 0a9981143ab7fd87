"""Segments at "min": the shortest duration the planner allows, so the reference binds."""

import numpy as np
import pytest

import dualarm as da
from dualarm.scenario import load_scenario
from dualarm.tasks import build_task
from reference_peaks import FINE, at_limit, segment_peaks


@pytest.mark.parametrize("accel_scale", [0.8, 1.0])
def test_min_segments_bring_the_limiting_joint_to_the_limit(accel_scale):
    scn = load_scenario(
        "paper-nominal",
        overrides={"task.segment_duration_s": "min", "planner.accel_scale": accel_scale},
    )
    assert scn.task.segment_duration_s == ("min", "min", "min")
    assert scn.duration_s is None
    task = build_task(scn)
    lim = task.robot.limits
    for seg in task.reference.segments:
        a_lim = accel_scale * np.asarray(lim.a_max)
        accel, vel = segment_peaks(task.reference, seg, a_lim, lim.v_max)
        # the limiting joint sits on its limit, every joint within; on this task the
        # acceleration binds, as the paper's limit is about
        assert at_limit(accel.max()) and vel.max() < 1.0


def test_a_shorter_duration_is_infeasible_and_a_given_one_is_kept():
    base = load_scenario("paper-nominal", overrides={"task.segment_duration_s": "min"})
    t_min = build_task(base).reference.segment_durations
    mixed = base.with_overrides({"task.segment_duration_s": ["min", 6.0, "min"]})
    durations = build_task(mixed).reference.segment_durations
    assert durations[1] == 6.0
    np.testing.assert_allclose(durations[[0, 2]], t_min[[0, 2]], rtol=1e-12)
    short = base.with_overrides({"task.segment_duration_s": [float(t_min[0]) * 0.999, 6.0, "min"]})
    with pytest.raises(da.InfeasibleTrajectory, match=r"segment 0 .* too short for joint"):
        build_task(short)


def test_free_tracking_min_segments_bind_too():
    scn = load_scenario("sda10-free-tracking", overrides={"task.segment_duration_s": "min"})
    task = build_task(scn)
    lim = task.robot.limits
    ref = task.reference
    for start, duration in zip(ref.segment_start_times, ref.segment_durations):
        s = ref.sample(start + duration * np.linspace(0.0, 1.0, FINE))
        accel = np.abs(s.a).max(axis=0) / (0.8 * np.asarray(lim.a_max))
        vel = np.abs(s.v).max(axis=0) / np.asarray(lim.v_max)
        assert max(accel.max(), vel.max()) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize(
    ("value", "match"),
    [
        ("max", r"task.segment_duration_s: must be a list of durations \[s\] > 0 and/or 'min'"),
        (["min", "fast", 1.0], r"entry 1 is 'fast': each entry is a duration \[s\] > 0 or 'min'"),
        (["min", 1.0], r"task.segment_duration_s has 2 entries; it needs one per segment"),
    ],
)
def test_bad_segment_durations_name_the_field(value, match):
    with pytest.raises(da.ConfigError, match=match):
        load_scenario("paper-nominal", overrides={"task.segment_duration_s": value})


def test_the_binding_scenarios_ship():
    for name, scale in (
        ("paper-fast-nominal", 0.8),
        ("paper-fast-vibration", 0.8),
        ("paper-at-limit", 1.0),
    ):
        scn = load_scenario(name)
        assert scn.task.segment_duration_s == ("min", "min", "min")
        assert scn.planner.accel_scale == scale
    assert load_scenario("paper-fast-vibration").disturbance.vibration.amplitude_mps2 == 0.5
